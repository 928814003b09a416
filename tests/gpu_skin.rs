//! GPU skinning against the CPU skinning of the same rig and frame: the largest absolute
//! difference of skinned positions must stay within 1e-5 × the model's extent (normals
//! within 1e-5) on any adapter, and on lavapipe (llvmpipe) every output float must be
//! bit-identical (up to the sign of zeros): the shader and the CPU kernels are written so that Mesa's compiler keeps
//! their operation order (see `rotate` in src/skin/cpu.rs). Skips with a printed reason
//! without a GPU adapter, unless `RIGBLEND_REQUIRE_GPU=1`.

mod support;

use glam::{Mat3, Mat4, Quat, Vec3};
use rigblend::anim::{FramePose, PaletteEntry};
use rigblend::gpu::GpuContext;
use rigblend::math::DualQuat;
use rigblend::scene::{
    Influences, Mesh, MorphTarget, Node, Primitive, Rig, Scene, Skin, Topology, Trs,
};
use rigblend::skin::GpuSkinner;
use rigblend::skin::{ScenePoser, SkinningMethod};

/// Deterministic pseudo-random numbers (xorshift).
struct Stream(u64);
impl Stream {
    fn unit(&mut self) -> f32 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        ((self.0 >> 40) as f32) / ((1u64 << 24) as f32)
    }
    fn signed(&mut self) -> f32 {
        self.unit() * 2.0 - 1.0
    }
    fn vec3(&mut self) -> Vec3 {
        Vec3::new(self.signed(), self.signed(), self.signed())
    }
}

/// A palette entry `rigid ∘ scale_shear` with a random rotation, translation and (when
/// `scaled`) a random scale/shear.
fn random_entry(rng: &mut Stream, scaled: bool) -> PaletteEntry {
    let rotation = Quat::from_axis_angle(rng.vec3().normalize_or(Vec3::Y), rng.signed() * 3.0);
    let rigid = DualQuat::from_rotation_translation(rotation, rng.vec3() * 2.0);
    let scale_shear = if scaled {
        Mat3::from_cols(
            Vec3::new(1.0 + 0.5 * rng.signed(), 0.2 * rng.signed(), 0.0),
            Vec3::new(0.1 * rng.signed(), 1.0 + 0.5 * rng.signed(), 0.0),
            Vec3::new(0.0, 0.1 * rng.signed(), 1.0 + 0.5 * rng.signed()),
        )
    } else {
        Mat3::IDENTITY
    };
    PaletteEntry {
        matrix: rigid.to_mat4() * Mat4::from_mat3(scale_shear),
        rigid,
        scale_shear,
    }
}

/// A synthetic rig: a skinned blob with 8 random influences per vertex (some vertices with
/// none), two morph targets (one without normals), a second skinned primitive without
/// normals, and an unskinned mirrored node.
fn synthetic(rng: &mut Stream, joints: usize, vertices: usize) -> (Rig, FramePose) {
    let positions: Vec<Vec3> = (0..vertices).map(|_| rng.vec3()).collect();
    let normals: Vec<Vec3> = (0..vertices)
        .map(|_| rng.vec3().normalize_or(Vec3::Y))
        .collect();
    let mut influences = Influences {
        count: 8,
        ..Default::default()
    };
    for v in 0..vertices {
        let mut j = [0u16; 8];
        let mut w = [0f32; 8];
        if v % 17 != 0 {
            for k in 0..8 {
                j[k] = (rng.unit() * joints as f32) as u16 % joints as u16;
                // Some slots unused, some weights tiny.
                w[k] = if rng.unit() < 0.3 { 0.0 } else { rng.unit() };
            }
        }
        influences.joints.push(j);
        influences.weights.push(w);
    }
    let targets = vec![
        MorphTarget {
            tangents: None,
            positions: Some((0..vertices).map(|_| rng.vec3() * 0.1).collect()),
            normals: Some((0..vertices).map(|_| rng.vec3() * 0.1).collect()),
        },
        MorphTarget {
            tangents: None,
            positions: Some((0..vertices).map(|_| rng.vec3() * 0.1).collect()),
            normals: None,
        },
    ];
    let primitive = |normals: Option<Vec<Vec3>>, influences: Option<Influences>| Primitive {
        tangents: None,
        topology: Topology::Triangles,
        positions: positions.clone(),
        normals,
        uvs: None,
        uvs1: None,
        colors: None,
        influences,
        indices: (0..vertices as u32 / 3 * 3).collect(),
        targets: targets.clone(),
        material: None,
    };
    let node = |mesh, skin, children: Vec<usize>| Node {
        name: None,
        gltf_index: 0,
        parent: None,
        children,
        rest: Trs::IDENTITY,
        rest_matrix: None,
        mesh,
        skin,
        camera: None,
        weights: None,
        gpu_instances: Vec::new(),
    };
    let mut nodes = vec![node(Some(0), Some(0), vec![]), node(Some(1), None, vec![])];
    for _ in 0..joints {
        nodes.push(node(None, None, vec![]));
    }
    let rig = Rig {
        scenes: vec![Scene {
            name: None,
            roots: (0..nodes.len()).collect(),
        }],
        default_scene: Some(0),
        nodes,
        skins: vec![Skin {
            name: None,
            joints: (2..2 + joints).collect(),
            inverse_bind: vec![Mat4::IDENTITY; joints],
            skeleton: None,
        }],
        meshes: vec![
            Mesh {
                name: None,
                primitives: vec![
                    primitive(Some(normals.clone()), Some(influences.clone())),
                    primitive(None, Some(influences.clone())),
                ],
                weights: vec![0.0, 0.0],
            },
            Mesh {
                name: None,
                primitives: vec![primitive(Some(normals.clone()), None)],
                weights: vec![0.3, 0.7],
            },
        ],
        ..Default::default()
    };
    let palette: Vec<PaletteEntry> = (0..joints).map(|i| random_entry(rng, i % 2 == 1)).collect();
    let mut world = vec![Mat4::IDENTITY; rig.nodes.len()];
    world[1] = Mat4::from_scale_rotation_translation(
        Vec3::new(-1.5, 0.5, 2.0),
        Quat::from_rotation_y(0.4),
        Vec3::new(0.0, 1.0, -2.0),
    );
    let mut morph_weights = vec![Vec::new(); rig.nodes.len()];
    morph_weights[0] = vec![0.6, -0.25];
    let frame = FramePose {
        locals: rig.rest_pose(),
        world,
        morph_weights,
        palettes: vec![palette],
    };
    (rig, frame)
}

/// Whether this adapter is expected to reproduce the CPU kernels bit for bit: Mesa's
/// llvmpipe (lavapipe), where that was established. Other drivers may contract or reorder
/// float operations, so they get the 1e-5 × extent bound only.
fn bit_exact_expected(ctx: &GpuContext) -> bool {
    ctx.adapter.name.to_lowercase().contains("llvmpipe")
}

/// How far the GPU result is from the CPU one.
struct Difference {
    /// Largest position difference relative to the extent of the CPU result.
    position: f32,
    /// Largest normal component difference.
    normal: f32,
    /// Output floats (x, y, z of positions and normals) whose bits differ (±0 counted equal).
    differing: usize,
    /// Output floats compared.
    compared: usize,
}

impl Difference {
    /// Asserts the general bound, and bit-identity where `exact`.
    fn check(&self, what: &str, exact: bool) {
        assert!(
            self.position <= 1e-5,
            "{what}: positions differ by {:e} of the extent",
            self.position
        );
        assert!(
            self.normal <= 1e-5,
            "{what}: normals differ by {:e}",
            self.normal
        );
        if exact {
            assert_eq!(
                self.differing, 0,
                "{what}: {} of {} floats differ from the CPU's on llvmpipe, which should be bit-identical",
                self.differing, self.compared
            );
        }
    }
}

/// Skins `rig` at `frame` on both paths and measures the difference.
fn compare(ctx: &GpuContext, rig: &Rig, frame: &FramePose, method: SkinningMethod) -> Difference {
    let mut skinner = GpuSkinner::new(ctx, rig).expect("GPU skinner");
    skinner.skin(ctx, frame, method).expect("GPU skinning");
    let gpu = skinner.read_back(ctx).expect("readback");
    let mut poser = ScenePoser::new(rig);
    let cpu = poser.pose(rig, frame, method).expect("CPU skinning");
    assert_eq!(gpu.len(), cpu.len(), "same instances on both paths");
    assert!(
        cpu.iter().any(|c| !c.positions.is_empty()),
        "nothing to compare"
    );
    let (mut lo, mut hi) = (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN));
    for p in cpu.iter().flat_map(|c| &c.positions) {
        lo = lo.min(*p);
        hi = hi.max(*p);
    }
    let extent = (hi - lo).max_element().max(1e-6);
    let (mut dp, mut dn) = (0.0f32, 0.0f32);
    let (mut differing, mut compared) = (0, 0);
    let mut count_bits = |a: Vec3, b: Vec3| {
        for k in 0..3 {
            compared += 1;
            // Zeros compare by value: NIR folds `x + 0.0` into `x`, which keeps a -0.0 that
            // IEEE addition would turn into +0.0; the sign of a zero changes nothing after.
            if a[k].to_bits() != b[k].to_bits() && !(a[k] == 0.0 && b[k] == 0.0) {
                differing += 1;
            }
        }
    };
    for ((c, g), (node, mesh, primitive, _, count)) in cpu.iter().zip(&gpu).zip(skinner.outputs()) {
        assert_eq!((c.node, c.mesh, c.primitive), (node, mesh, primitive));
        assert_eq!(c.positions.len(), count as usize);
        assert_eq!(g.len(), count as usize);
        for (v, gv) in g.iter().enumerate() {
            let gp = Vec3::from_slice(&gv.position[..3]);
            assert_eq!(gv.position[3], 1.0);
            dp = dp.max((gp - c.positions[v]).abs().max_element());
            count_bits(gp, c.positions[v]);
            let cn = c.normals.as_ref().map_or(Vec3::ZERO, |ns| ns[v]);
            let gn = Vec3::from_slice(&gv.normal[..3]);
            assert_eq!(gv.normal[3], 0.0);
            dn = dn.max((gn - cn).abs().max_element());
            count_bits(gn, cn);
        }
    }
    Difference {
        position: dp / extent,
        normal: dn,
        differing,
        compared,
    }
}

#[test]
fn gpu_skinning_matches_cpu_on_synthetic_rigs() {
    let Some(ctx) = support::gpu_context("GPU skinning test") else {
        return;
    };
    let exact = bit_exact_expected(&ctx);
    eprintln!(
        "adapter: {} (bit-exact expected: {exact})",
        ctx.adapter.name
    );
    let mut rng = Stream(0x9e37_79b9_7f4a_7c15);
    for (joints, vertices) in [(1, 5), (7, 1000), (64, 20_000)] {
        let (rig, frame) = synthetic(&mut rng, joints, vertices);
        for method in [SkinningMethod::Dqs, SkinningMethod::Lbs] {
            let d = compare(&ctx, &rig, &frame, method);
            eprintln!(
                "{joints} joints, {vertices} vertices, {method:?}: max |Δp| / extent = {:.3e}, max |Δn| = {:.3e}, {} of {} floats differ",
                d.position, d.normal, d.differing, d.compared
            );
            d.check(&format!("{joints} joints, {method:?}"), exact);
        }
    }
}

#[test]
fn gpu_skinner_reuses_buffers_across_frames_and_methods() {
    let Some(ctx) = support::gpu_context("GPU skinning test") else {
        return;
    };
    let exact = bit_exact_expected(&ctx);
    let mut rng = Stream(42);
    let (rig, mut frame) = synthetic(&mut rng, 5, 300);
    let mut skinner = GpuSkinner::new(&ctx, &rig).expect("GPU skinner");
    let mut poser = ScenePoser::new(&rig);
    for step in 0..4 {
        let method = if step % 2 == 0 {
            SkinningMethod::Dqs
        } else {
            SkinningMethod::Lbs
        };
        for e in frame.palettes[0].iter_mut() {
            *e = random_entry(&mut rng, true);
        }
        skinner.skin(&ctx, &frame, method).expect("GPU skinning");
        let gpu = skinner.read_back(&ctx).expect("readback");
        let cpu = poser.pose(&rig, &frame, method).expect("CPU");
        for (c, g) in cpu.iter().zip(&gpu) {
            for (v, gv) in g.iter().enumerate() {
                let gp = Vec3::from_slice(&gv.position[..3]);
                let d = (gp - c.positions[v]).length();
                assert!(d < 1e-4, "frame {step} {method:?} vertex {v}: off by {d}");
                if exact {
                    assert_eq!(gp, c.positions[v], "frame {step} {method:?} vertex {v}");
                }
            }
        }
    }
}

#[test]
fn gpu_skinner_reports_bad_frames() {
    let Some(ctx) = support::gpu_context("GPU skinning test") else {
        return;
    };
    let mut rng = Stream(7);
    let (rig, frame) = synthetic(&mut rng, 3, 10);
    let mut skinner = GpuSkinner::new(&ctx, &rig).expect("GPU skinner");
    let mut short = frame.clone();
    short.palettes[0].pop();
    let err = skinner
        .skin(&ctx, &short, SkinningMethod::Dqs)
        .expect_err("short palette");
    assert!(err.to_string().contains("palette"), "{err}");
    let mut no_world = frame.clone();
    no_world.world.truncate(1);
    let err = skinner
        .skin(&ctx, &no_world, SkinningMethod::Dqs)
        .expect_err("missing world matrix");
    assert!(err.to_string().contains("world matrix"), "{err}");
    let mut bad_rig = rig.clone();
    bad_rig.meshes[0].primitives[0]
        .influences
        .as_mut()
        .unwrap()
        .joints[1][0] = 99;
    bad_rig.meshes[0].primitives[0]
        .influences
        .as_mut()
        .unwrap()
        .weights[1][0] = 1.0;
    let err = GpuSkinner::new(&ctx, &bad_rig)
        .err()
        .expect("joint outside the skin");
    assert!(err.to_string().contains("outside the palette"), "{err}");
    // The skinner still works after rejected frames.
    skinner
        .skin(&ctx, &frame, SkinningMethod::Dqs)
        .expect("good frame");
}

/// Every sample model (skinned, morphed or just animated) and every rig in `assets/`, at the start, middle and end of
/// its first clip, both methods.
#[test]
fn gpu_skinning_matches_cpu_on_sample_models() {
    use rigblend::anim::{ClipWeight, Evaluator, PoseRequest};
    let Some(mut files) = support::sample_files() else {
        return;
    };
    let Some(ctx) = support::gpu_context("GPU skinning test") else {
        return;
    };
    let exact = bit_exact_expected(&ctx);
    // rigblend's own rigs (twist, bend, character) as well.
    let assets = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/assets"));
    if let Ok(entries) = std::fs::read_dir(assets) {
        let mut own: Vec<_> = entries
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|x| x == "glb"))
            .collect();
        own.sort();
        files.extend(own);
    }
    for path in files {
        let rig =
            rigblend::import::load(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let mut evaluator = Evaluator::new(&rig);
        let times = match rig.clips.first() {
            Some(c) => vec![c.start, 0.5 * (c.start + c.end), c.end],
            None => vec![0.0],
        };
        let clips: Vec<ClipWeight> = if rig.clips.is_empty() {
            Vec::new()
        } else {
            vec![ClipWeight {
                clip: 0,
                weight: 1.0,
            }]
        };
        for time in times {
            let frame = evaluator
                .evaluate(&rig, &PoseRequest::new(&clips, time))
                .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
                .clone();
            for method in [SkinningMethod::Dqs, SkinningMethod::Lbs] {
                let d = compare(&ctx, &rig, &frame, method);
                let name = path.file_name().unwrap().to_string_lossy();
                eprintln!(
                    "{name} t={time:.3} {method:?}: max |Δp| / extent = {:.2e}, max |Δn| = {:.2e}, {} of {} floats differ",
                    d.position, d.normal, d.differing, d.compared
                );
                d.check(&format!("{} t={time:.3} {method:?}", path.display()), exact);
            }
        }
    }
}
