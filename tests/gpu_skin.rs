//! GPU skinning against the CPU skinning of the same rig and frame: the largest absolute
//! difference of skinned positions must stay within 1e-5 × the model's extent (normals
//! within 1e-5). Skips with a printed reason without a GPU adapter, unless
//! `RIGBLEND_REQUIRE_GPU=1`.

use glam::{Mat3, Mat4, Quat, Vec3};
use rigblend::anim::{
    FramePose, Influences, Mesh, MorphTarget, Node, PaletteEntry, Primitive, Rig, Scene, Skin,
    Topology, Trs,
};
use rigblend::gpu::{gpu_required, GpuContext, GpuSkinner};
use rigblend::math::DualQuat;
use rigblend::skin::{ScenePoser, SkinningMethod};

fn context() -> Option<GpuContext> {
    match GpuContext::new_blocking() {
        Ok(ctx) => Some(ctx),
        Err(e) if !gpu_required() => {
            eprintln!("skipping GPU skinning test: {e}");
            None
        }
        Err(e) => panic!("RIGBLEND_REQUIRE_GPU=1 but no GPU context: {e}"),
    }
}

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
            positions: Some((0..vertices).map(|_| rng.vec3() * 0.1).collect()),
            normals: Some((0..vertices).map(|_| rng.vec3() * 0.1).collect()),
        },
        MorphTarget {
            positions: Some((0..vertices).map(|_| rng.vec3() * 0.1).collect()),
            normals: None,
        },
    ];
    let primitive = |normals: Option<Vec<Vec3>>, influences: Option<Influences>| Primitive {
        topology: Topology::Triangles,
        positions: positions.clone(),
        normals,
        uvs: None,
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

/// Skins `rig` at `frame` on both paths and returns the largest position difference
/// relative to the extent of the CPU result, and the largest normal difference.
fn compare(ctx: &GpuContext, rig: &Rig, frame: &FramePose, method: SkinningMethod) -> (f32, f32) {
    let mut skinner = GpuSkinner::new(ctx, rig).expect("GPU skinner");
    skinner.skin(ctx, frame, method).expect("GPU skinning");
    let gpu = skinner.read_back(ctx).expect("readback");
    let mut poser = ScenePoser::new();
    let cpu = poser.pose(rig, frame, method).expect("CPU skinning");
    assert_eq!(gpu.len(), cpu.len(), "same instances on both paths");
    let (mut lo, mut hi) = (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN));
    for p in cpu.iter().flat_map(|c| &c.positions) {
        lo = lo.min(*p);
        hi = hi.max(*p);
    }
    let extent = (hi - lo).max_element().max(1e-6);
    let (mut dp, mut dn) = (0.0f32, 0.0f32);
    for ((c, g), (node, mesh, primitive, _, count)) in cpu.iter().zip(&gpu).zip(skinner.outputs()) {
        assert_eq!((c.node, c.mesh, c.primitive), (node, mesh, primitive));
        assert_eq!(c.positions.len(), count as usize);
        assert_eq!(g.len(), count as usize);
        for (v, gv) in g.iter().enumerate() {
            let gp = Vec3::from_slice(&gv.position[..3]);
            assert_eq!(gv.position[3], 1.0);
            dp = dp.max((gp - c.positions[v]).abs().max_element());
            let cn = c.normals.as_ref().map_or(Vec3::ZERO, |ns| ns[v]);
            let gn = Vec3::from_slice(&gv.normal[..3]);
            assert_eq!(gv.normal[3], 0.0);
            dn = dn.max((gn - cn).abs().max_element());
        }
    }
    (dp / extent, dn)
}

#[test]
fn gpu_skinning_matches_cpu_on_synthetic_rigs() {
    let Some(ctx) = context() else { return };
    eprintln!("adapter: {}", ctx.adapter.name);
    let mut rng = Stream(0x9e37_79b9_7f4a_7c15);
    for (joints, vertices) in [(1, 5), (7, 1000), (64, 20_000)] {
        let (rig, frame) = synthetic(&mut rng, joints, vertices);
        for method in [SkinningMethod::Dqs, SkinningMethod::Lbs] {
            let (rel, normal) = compare(&ctx, &rig, &frame, method);
            eprintln!(
                "{joints} joints, {vertices} vertices, {method:?}: max |Δp| / extent = {rel:.3e}, max |Δn| = {normal:.3e}"
            );
            assert!(
                rel <= 1e-5,
                "{method:?}: positions differ by {rel:e} of the extent"
            );
            assert!(normal <= 1e-5, "{method:?}: normals differ by {normal:e}");
        }
    }
}

#[test]
fn gpu_skinner_reuses_buffers_across_frames_and_methods() {
    let Some(ctx) = context() else { return };
    let mut rng = Stream(42);
    let (rig, mut frame) = synthetic(&mut rng, 5, 300);
    let mut skinner = GpuSkinner::new(&ctx, &rig).expect("GPU skinner");
    let mut poser = ScenePoser::new();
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
                let d = (Vec3::from_slice(&gv.position[..3]) - c.positions[v]).length();
                assert!(d < 1e-4, "frame {step} {method:?} vertex {v}: off by {d}");
            }
        }
    }
}

#[test]
fn gpu_skinner_reports_bad_frames() {
    let Some(ctx) = context() else { return };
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
