//! Per-frame animation cost: sample two clips, blend them (ScLERP/DIB or DLB), world pose and
//! skin palette, through `Evaluator::evaluate`. Cases: Fox (24 joints, Walk + Run at
//! 0.5/0.5; skipped with a message when `../shared/gltf` is absent) and a generated
//! 256-joint tree with two synthetic clips; `sclerp_0.3` is ScLERP at 0.7/0.3, where the
//! screw power takes its general path. Throughput is in joints, so ns per joint is the
//! reported time divided by the joint count.
//!
//! Crowd case (`anim_crowd/fox_24_joints/MODE/INSTANCES`): 1, 10, 100 and 1,000 Fox
//! instances, one `Evaluator` each, every instance at its own time (staggered by 1/7 s, so
//! their keys differ), one frame of all of them per iteration; throughput is in instances.
//!
//! Per-stage split (`anim_stage/CASE/STAGE/INSTANCES`): the same frame driven through the
//! public jobs the `Evaluator` runs, one stage per benchmark, for every instance:
//! `sample` (both clips, with key cursors, time advancing as above), `blend_sclerp` and
//! `blend_dlb` (0.5/0.5), `world` (local to world) and `palette` (world × inverse bind,
//! matrix and dual quaternion). Cases: Fox at 1, 10, 100 and 1,000 instances (staggered
//! times) and the generated 256-joint rig at 1. The stages of a case add up to its whole
//! `anim` job less the evaluator's request validation and copies.

// criterion's macros generate undocumented items.
#![allow(missing_docs)]

use std::hint::black_box;
use std::path::PathBuf;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use glam::{Mat4, Quat, Vec3};
use rigblend::anim::{
    BlendJob, BlendMode, ClipBindings, ClipWeight, Evaluator, FramePose, InterpMode, KeyCursors,
    Layer, LocalPose, PaletteJob, PlayMode, PoseRequest, SampleJob, WorldJob,
};
use rigblend::math::DualQuat;
use rigblend::scene::{Channel, Clip, Interpolation, Node, Property, Rig, Scene, Skin, Trs};

/// 16 chains of 16 joints under one root joint's children (256 joints), each link 0.1 m.
fn generated_rig(joints: usize, keys: usize) -> Rig {
    let chain_len = 16;
    let mut nodes: Vec<Node> = Vec::with_capacity(joints);
    for j in 0..joints {
        let parent = if j == 0 {
            None
        } else if j % chain_len == 0 || j < chain_len {
            // Chain heads hang off the root; the first chain continues from the root.
            Some(if j < chain_len { j - 1 } else { 0 })
        } else {
            Some(j - 1)
        };
        nodes.push(Node {
            name: Some(format!("joint{j}")),
            gltf_index: j,
            parent,
            children: Vec::new(),
            rest: Trs {
                translation: if j % chain_len == 0 {
                    Vec3::new((j / chain_len) as f32 * 0.05, 0.0, 0.0)
                } else {
                    Vec3::new(0.0, 0.1, 0.0)
                },
                ..Trs::IDENTITY
            },
            rest_matrix: None,
            mesh: None,
            skin: None,
            camera: None,
            weights: None,
            gpu_instances: Vec::new(),
        });
        if let Some(p) = parent {
            nodes[p].children.push(j);
        }
    }
    let mut world = vec![Mat4::IDENTITY; joints];
    for j in 0..joints {
        let local = nodes[j].rest.to_mat4();
        world[j] = nodes[j].parent.map_or(local, |p| world[p] * local);
    }
    let times: Vec<f32> = (0..keys).map(|k| k as f32 / 30.0).collect();
    let clip = |axis: Vec3, amplitude: f32, phase: f32| {
        let mut channels = Vec::with_capacity(2 * joints);
        for (j, node) in nodes.iter().enumerate() {
            let mut rotation = Vec::with_capacity(4 * keys);
            let mut translation = Vec::with_capacity(3 * keys);
            for &t in &times {
                let a = amplitude * (6.0 * t + phase + j as f32 * 0.1).sin();
                let q = Quat::from_axis_angle(axis, a);
                rotation.extend([q.x, q.y, q.z, q.w]);
                translation.extend((node.rest.translation * (1.0 + 0.1 * a)).to_array());
            }
            for (property, values, components) in [
                (Property::Rotation, rotation, 4),
                (Property::Translation, translation, 3),
            ] {
                channels.push(Channel {
                    node: j,
                    property,
                    interpolation: Interpolation::Linear,
                    times: times.clone(),
                    values,
                    components,
                });
            }
        }
        Clip {
            name: None,
            channels,
            start: 0.0,
            end: *times.last().unwrap(),
        }
    };
    let clips = vec![
        clip(Vec3::new(0.0, 0.0, 1.0), 0.6, 0.0),
        clip(Vec3::new(1.0, 0.3, 0.0).normalize(), 0.9, 1.3),
    ];
    Rig {
        nodes,
        scenes: vec![Scene {
            name: None,
            roots: vec![0],
        }],
        default_scene: Some(0),
        skins: vec![Skin {
            name: None,
            joints: (0..joints).collect(),
            inverse_bind: world.iter().map(|m| m.inverse()).collect(),
            skeleton: Some(0),
        }],
        clips,
        ..Rig::default()
    }
}

fn bench_case(c: &mut Criterion, name: &str, rig: &Rig, clips: [usize; 2]) {
    let joints: usize = rig.skins.iter().map(|s| s.joints.len()).sum();
    let mut group = c.benchmark_group("anim");
    group.throughput(Throughput::Elements(joints as u64));
    // `sclerp_0.3` weighs the clips 0.7/0.3: the screw power then takes its general path
    // (at 0.5/0.5 ScLERP has a closed form; ozz's job is 0.5/0.5).
    for (mode_name, blend, second) in [
        ("sclerp", BlendMode::Sclerp, 0.5),
        ("dlb", BlendMode::Dlb, 0.5),
        ("sclerp_0.3", BlendMode::Sclerp, 0.3),
    ] {
        let weights = [
            ClipWeight {
                clip: clips[0],
                weight: 1.0 - second,
            },
            ClipWeight {
                clip: clips[1],
                weight: second,
            },
        ];
        let mut evaluator = Evaluator::new(rig);
        let mut time = 0.0f32;
        group.bench_function(BenchmarkId::new(name, mode_name), |b| {
            b.iter(|| {
                // Advance time so every iteration samples a new spot between keys.
                time += 1.0 / 60.0;
                let req = PoseRequest {
                    clips: &weights,
                    time: black_box(time),
                    play: PlayMode::Loop,
                    interp: Default::default(),
                    blend,
                    ik: &[],
                    root_motion: None,
                    layers: &[],
                };
                let frame = evaluator.evaluate(rig, &req).expect("valid request");
                black_box(frame.palettes[0][0].rigid);
            });
        });
    }
    group.finish();
}

/// `instances` evaluators of `rig`, each at its own time, all evaluated once per iteration.
fn crowd_case(c: &mut Criterion, name: &str, rig: &Rig, clips: [usize; 2]) {
    let weights = [
        ClipWeight {
            clip: clips[0],
            weight: 0.5,
        },
        ClipWeight {
            clip: clips[1],
            weight: 0.5,
        },
    ];
    let mut group = c.benchmark_group("anim_crowd");
    for (mode_name, blend) in [("sclerp", BlendMode::Sclerp), ("dlb", BlendMode::Dlb)] {
        for instances in [1usize, 10, 100, 1000] {
            group.throughput(Throughput::Elements(instances as u64));
            let mut evaluators = vec![Evaluator::new(rig); instances];
            let mut time = 0.0f32;
            let id = BenchmarkId::new(format!("{name}/{mode_name}"), instances);
            group.bench_function(id, |b| {
                b.iter(|| {
                    time += 1.0 / 60.0;
                    for (i, evaluator) in evaluators.iter_mut().enumerate() {
                        let req = PoseRequest {
                            clips: &weights,
                            time: black_box(time + i as f32 / 7.0),
                            play: PlayMode::Loop,
                            interp: Default::default(),
                            blend,
                            ik: &[],
                            root_motion: None,
                            layers: &[],
                        };
                        let frame = evaluator.evaluate(rig, &req).expect("valid request");
                        black_box(frame.palettes[0][0].rigid);
                    }
                });
            });
        }
    }
    group.finish();
}

/// One instance's buffers for the stage-by-stage frame.
#[derive(Clone)]
struct Stages {
    cursors: [KeyCursors; 2],
    sampled: [LocalPose; 2],
    blended: LocalPose,
    scratch: Vec<(DualQuat, f32)>,
    frame: FramePose,
}

impl Stages {
    fn new(rig: &Rig) -> Self {
        let rest = LocalPose::rest(rig);
        Self {
            cursors: Default::default(),
            sampled: [rest.clone(), rest.clone()],
            blended: rest,
            scratch: Vec::new(),
            frame: FramePose::sized_for(rig),
        }
    }

    fn sample(&mut self, rig: &Rig, bindings: &[ClipBindings; 2], time: f32) {
        for ((b, cursors), output) in bindings
            .iter()
            .zip(&mut self.cursors)
            .zip(&mut self.sampled)
        {
            SampleJob {
                rig,
                bindings: b,
                time,
                play: PlayMode::Loop,
                interp: InterpMode::Spec,
                output,
            }
            .run_with_cursors(cursors)
            .expect("valid sample job");
        }
    }

    fn blend(&mut self, rig: &Rig, rest: &LocalPose, mode: BlendMode) {
        let layers = [
            Layer::new(&self.sampled[0], 0.5),
            Layer::new(&self.sampled[1], 0.5),
        ];
        BlendJob {
            rig,
            layers: &layers,
            mode,
            rest,
            output: &mut self.blended,
            scratch: &mut self.scratch,
        }
        .run()
        .expect("valid blend job");
        self.frame.locals.copy_from_slice(&self.blended.locals);
    }

    fn world(&mut self, rig: &Rig) {
        WorldJob {
            rig,
            locals: &self.frame.locals,
            animated: &self.blended.animated,
            world: &mut self.frame.world,
        }
        .run()
        .expect("valid world job");
    }

    fn palette(&mut self, rig: &Rig) {
        PaletteJob {
            rig,
            world: &self.frame.world,
            palettes: &mut self.frame.palettes,
        }
        .run()
        .expect("valid palette job");
    }
}

/// The per-stage split of one frame for `instances` instances at staggered times.
fn stage_case(c: &mut Criterion, name: &str, rig: &Rig, clips: [usize; 2], counts: &[usize]) {
    let bindings = clips.map(|clip| ClipBindings::new(rig, clip).expect("valid clip"));
    let rest = LocalPose::rest(rig);
    let mut group = c.benchmark_group("anim_stage");
    for &instances in counts {
        group.throughput(Throughput::Elements(instances as u64));
        let mut crowd = vec![Stages::new(rig); instances];
        // Fill every stage's inputs once, so each stage alone sees a real frame.
        for (i, s) in crowd.iter_mut().enumerate() {
            s.sample(rig, &bindings, i as f32 / 7.0);
            s.blend(rig, &rest, BlendMode::Sclerp);
            s.world(rig);
            s.palette(rig);
        }
        let mut time = 0.0f32;
        group.bench_function(BenchmarkId::new(format!("{name}/sample"), instances), |b| {
            b.iter(|| {
                time += 1.0 / 60.0;
                for (i, s) in crowd.iter_mut().enumerate() {
                    s.sample(rig, &bindings, black_box(time + i as f32 / 7.0));
                }
            });
        });
        for (stage, mode) in [
            ("blend_sclerp", BlendMode::Sclerp),
            ("blend_dlb", BlendMode::Dlb),
        ] {
            group.bench_function(
                BenchmarkId::new(format!("{name}/{stage}"), instances),
                |b| {
                    b.iter(|| {
                        for s in &mut crowd {
                            s.blend(rig, &rest, mode);
                            black_box(&s.frame.locals[0]);
                        }
                    });
                },
            );
        }
        group.bench_function(BenchmarkId::new(format!("{name}/world"), instances), |b| {
            b.iter(|| {
                for s in &mut crowd {
                    s.world(rig);
                    black_box(&s.frame.world[0]);
                }
            });
        });
        group.bench_function(
            BenchmarkId::new(format!("{name}/palette"), instances),
            |b| {
                b.iter(|| {
                    for s in &mut crowd {
                        s.palette(rig);
                        black_box(&s.frame.palettes[0][0]);
                    }
                });
            },
        );
    }
    group.finish();
}

fn anim(c: &mut Criterion) {
    let fox = PathBuf::from(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../shared/gltf/samples/Fox/glTF-Binary/Fox.glb"
    ));
    if fox.is_file() {
        let rig = rigblend::import::load(&fox).expect("Fox loads");
        let walk = rig.find_clip("Walk").expect("Fox has Walk");
        let run = rig.find_clip("Run").expect("Fox has Run");
        bench_case(c, "fox_24_joints", &rig, [walk, run]);
        crowd_case(c, "fox_24_joints", &rig, [walk, run]);
        stage_case(c, "fox_24_joints", &rig, [walk, run], &[1, 10, 100, 1000]);
    } else {
        eprintln!("skipping the Fox case: {} not found", fox.display());
    }
    let rig = generated_rig(256, 60);
    bench_case(c, "generated_256_joints", &rig, [0, 1]);
    stage_case(c, "generated_256_joints", &rig, [0, 1], &[1]);
}

criterion_group!(benches, anim);
criterion_main!(benches);
