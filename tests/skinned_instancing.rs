//! `EXT_mesh_gpu_instancing` on a skinned mesh: a two-joint strip authored with the crate's
//! own [`GltfBuilder`], instanced four times (moved left, in place, moved right at half
//! size, and mirrored). Each copy is the skinned strip moved by its instance transform (the
//! node sits at the origin, so the copy matrix is the instance's `T · R · S`); the tests
//! check the import, the posed copies against the uninstanced strip, a render where every
//! copy shows in its own place and follows the animation, the mirrored copy's winding, the
//! framing, and CPU ≡ GPU frames.

use glam::{Mat4, Quat, Vec3, Vec4};
use rigblend::anim::{ClipWeight, PoseRequest};
use rigblend::authoring::{
    ChannelSpec, ChannelValues, GltfBuilder, Indices, JointIndices, PrimitiveSpec,
};
#[cfg(feature = "gpu")]
use rigblend::gpu::{gpu_required, GpuContext};
use rigblend::import::load_slice_with_warnings;
use rigblend::pipeline::{CameraSource, FramePipeline};
use rigblend::raster::{Aabb, FrameSettings, Framing, RenderOutput, View};
use rigblend::scene::{Rig, Trs};
#[cfg(feature = "gpu")]
use rigblend::skin::{GpuSkinner, ScenePoser};
use rigblend::skin::{PosedPrimitive, SkinningMethod};

/// Frame size of the renders.
const SIZE: u32 = 160;

/// The four instance transforms.
fn copies() -> [Trs; 4] {
    let at = |x: f32| Vec3::new(x, 0.0, 0.0);
    [
        Trs {
            translation: at(-3.0),
            ..Trs::IDENTITY
        },
        Trs::IDENTITY,
        Trs {
            translation: at(3.0),
            scale: Vec3::splat(0.5),
            ..Trs::IDENTITY
        },
        Trs {
            translation: at(6.0),
            scale: Vec3::new(-1.0, 1.0, 1.0),
            ..Trs::IDENTITY
        },
    ]
}

/// A 1 × 2 strip facing +Z (single-sided default material) bound to joint `root` (bottom
/// row), `tip` (top row) and half each (middle row); `root` rises by 3 over a second while
/// `tip` bends. With `instances`, the strip's node carries them.
fn strip(instances: Option<&[Trs]>) -> Vec<u8> {
    let mut b = GltfBuilder::new();
    let root = b.add_node("root", Trs::IDENTITY).unwrap();
    let tip = b
        .add_node(
            "tip",
            Trs {
                translation: Vec3::Y,
                ..Trs::IDENTITY
            },
        )
        .unwrap();
    b.add_child(root, tip).unwrap();
    let body = b.add_node("body", Trs::IDENTITY).unwrap();
    let skin = b
        .add_skin(
            "strip",
            &[root, tip],
            &[Mat4::IDENTITY, Mat4::from_translation(-Vec3::Y)],
            Some(root),
        )
        .unwrap();
    let positions: Vec<Vec3> = (0..3)
        .flat_map(|row| [-0.5f32, 0.5].map(|x| Vec3::new(x, row as f32, 0.0)))
        .collect();
    let weights: Vec<Vec4> = [0.0f32, 0.5, 1.0]
        .iter()
        .flat_map(|&t| [Vec4::new(1.0 - t, t, 0.0, 0.0); 2])
        .collect();
    let joints = [[0u8, 1, 0, 0]; 6];
    let normals = [Vec3::Z; 6];
    let indices: [u16; 12] = [0, 1, 3, 0, 3, 2, 2, 3, 5, 2, 5, 4];
    let mesh = b
        .add_mesh(
            "strip",
            &[PrimitiveSpec {
                positions: &positions,
                normals: Some(&normals),
                uvs: None,
                colors: None,
                joints: Some(JointIndices::U8(&joints)),
                weights: Some(&weights),
                indices: Indices::U16(&indices),
                material: None,
            }],
        )
        .unwrap();
    b.set_mesh(body, mesh, Some(skin)).unwrap();
    if let Some(instances) = instances {
        b.set_gpu_instances(body, instances).unwrap();
    }
    b.add_animation(
        "lift",
        &[
            ChannelSpec {
                node: root,
                times: &[0.0, 1.0],
                values: ChannelValues::Translation(&[Vec3::ZERO, Vec3::new(0.0, 3.0, 0.0)]),
            },
            ChannelSpec {
                node: tip,
                times: &[0.0, 1.0],
                values: ChannelValues::Rotation(&[Quat::IDENTITY, Quat::from_rotation_z(0.5)]),
            },
        ],
    )
    .unwrap();
    b.set_scene("scene", &[root, body]).unwrap();
    b.to_glb().unwrap()
}

fn load(instances: Option<&[Trs]>) -> Rig {
    let (rig, warnings) = load_slice_with_warnings(&strip(instances), None).expect("loads");
    assert_eq!(warnings, [], "nothing about the file goes unrendered");
    rig
}

const CLIPS: [ClipWeight; 1] = [ClipWeight {
    clip: 0,
    weight: 1.0,
}];

fn posed_at(rig: &Rig, time: f32, method: SkinningMethod) -> Vec<PosedPrimitive> {
    let mut pipeline = FramePipeline::cpu(rig);
    pipeline
        .pose(&PoseRequest::new(&CLIPS, time), method)
        .expect("poses")
        .to_vec()
}

/// The camera of every render: straight down −Z, framed on the whole clip.
fn camera(rig: &Rig) -> (CameraSource, View, Aabb) {
    let mut pipeline = FramePipeline::cpu(rig);
    let bounds = pipeline
        .clip_bounds(
            &PoseRequest::new(&CLIPS, 0.0),
            &[0.0, 0.25, 0.5, 0.75, 1.0],
            &[SkinningMethod::Dqs, SkinningMethod::Lbs],
        )
        .expect("frames");
    let framing = Framing {
        yaw_deg: 0.0,
        pitch_deg: 0.0,
        ..Framing::default()
    };
    let source = CameraSource::framed(&bounds, &framing, SIZE, SIZE).expect("camera");
    let CameraSource::Fixed(view) = source else {
        unreachable!("a framed camera is fixed")
    };
    (source, view, bounds)
}

fn settings() -> FrameSettings {
    FrameSettings {
        width: SIZE,
        height: SIZE,
        ssaa: 1,
        ..FrameSettings::default()
    }
}

/// The pixel a world point projects to (x right, y down), if it is in the frame.
fn pixel(view: &View, p: Vec3) -> Option<(u32, u32)> {
    let clip = view.view_proj * p.extend(1.0);
    let ndc = clip.truncate() / clip.w;
    let x = (ndc.x + 1.0) * 0.5 * SIZE as f32;
    let y = (1.0 - ndc.y) * 0.5 * SIZE as f32;
    let inside = clip.w > 0.0 && (0.0..SIZE as f32).contains(&x) && (0.0..SIZE as f32).contains(&y);
    inside.then_some((x as u32, y as u32))
}

fn covered(out: &RenderOutput, (x, y): (u32, u32)) -> bool {
    out.visibility[(y * out.width + x) as usize] != u64::MAX
}

fn centroid(points: &[Vec3]) -> Vec3 {
    points.iter().copied().sum::<Vec3>() / points.len() as f32
}

fn render(
    pipeline: &mut FramePipeline,
    source: &CameraSource,
    time: f32,
    method: SkinningMethod,
) -> RenderOutput {
    let mut out = RenderOutput::default();
    pipeline
        .render(
            &PoseRequest::new(&CLIPS, time),
            method,
            source,
            &settings(),
            &mut out,
        )
        .expect("renders");
    out
}

#[test]
fn the_import_keeps_the_skinned_mesh_and_one_matrix_per_instance() {
    let rig = load(Some(&copies()));
    let body = rig
        .nodes
        .iter()
        .position(|n| n.name.as_deref() == Some("body"))
        .unwrap();
    assert_eq!(
        rig.nodes.len(),
        3,
        "no node is added for a skinned mesh's copies"
    );
    assert_eq!(rig.nodes[body].mesh, Some(0));
    assert_eq!(rig.nodes[body].skin, Some(0));
    let want: Vec<Mat4> = copies().iter().map(Trs::to_mat4).collect();
    assert_eq!(rig.nodes[body].gpu_instances, want);
    let instances = rig.instances().unwrap();
    assert_eq!(instances.len(), 4);
    for (k, i) in instances.iter().enumerate() {
        assert_eq!((i.node, i.mesh, i.primitive, i.skin), (body, 0, 0, Some(0)));
        assert_eq!(i.copy, Some((k, want[k])));
    }
}

#[test]
fn each_copy_is_the_skinned_strip_moved_by_its_instance_transform() {
    let rig = load(Some(&copies()));
    let plain = load(None);
    for method in [SkinningMethod::Dqs, SkinningMethod::Lbs] {
        for time in [0.0, 0.4, 1.0] {
            let reference = posed_at(&plain, time, method);
            assert_eq!(reference.len(), 1);
            let posed = posed_at(&rig, time, method);
            assert_eq!(posed.len(), 4, "one posed primitive per copy");
            for (k, (p, trs)) in posed.iter().zip(copies()).enumerate() {
                let m = trs.to_mat4();
                assert_eq!(p.copy, Some(k));
                assert!(p.skinned);
                assert_eq!(p.flip_winding, k == 3, "only the mirrored copy flips");
                for (v, (&got, &r)) in p.positions.iter().zip(&reference[0].positions).enumerate() {
                    let want = m.transform_point3(r);
                    assert!(
                        got.abs_diff_eq(want, 1e-5),
                        "{method:?} t={time} copy {k} vertex {v}: {got} vs {want}"
                    );
                }
                let normals = p.normals.as_ref().expect("normals");
                for (&got, &r) in normals.iter().zip(reference[0].normals.as_ref().unwrap()) {
                    // Every copy here keeps the strip facing +Z (the mirror is in X).
                    assert!(got.abs_diff_eq(r, 1e-5), "copy {k} normal {got} vs {r}");
                }
            }
        }
    }
}

#[test]
fn the_framing_holds_every_copy_at_every_time() {
    let rig = load(Some(&copies()));
    let (_, view, bounds) = camera(&rig);
    let plain_bounds = camera(&load(None)).2;
    assert!(
        bounds.min.x < plain_bounds.min.x - 2.5 && bounds.max.x > plain_bounds.max.x + 5.5,
        "the copies widen the framing: {bounds:?} vs the strip's {plain_bounds:?}"
    );
    for method in [SkinningMethod::Dqs, SkinningMethod::Lbs] {
        for time in [0.0, 0.25, 0.5, 0.75, 1.0] {
            for (k, p) in posed_at(&rig, time, method).iter().enumerate() {
                for &v in &p.positions {
                    assert!(
                        pixel(&view, v).is_some(),
                        "{method:?} t={time}: copy {k} vertex {v} is outside the frame"
                    );
                }
            }
        }
    }
}

#[test]
fn every_copy_shows_where_it_is_placed_and_follows_the_animation() {
    let rig = load(Some(&copies()));
    let (source, view, _) = camera(&rig);
    let plain = load(None);
    let mut pipeline = FramePipeline::cpu(&rig);
    let mut centres = Vec::new();
    for time in [0.0, 1.0] {
        let reference = &posed_at(&plain, time, SkinningMethod::Dqs)[0];
        let out = render(&mut pipeline, &source, time, SkinningMethod::Dqs);
        let mut row = Vec::new();
        for (k, trs) in copies().iter().enumerate() {
            let m = trs.to_mat4();
            // The middle of the copy's lower and upper halves, from the uninstanced strip.
            for half in [[0, 1, 2, 3], [2, 3, 4, 5]] {
                let corners: Vec<Vec3> = half
                    .iter()
                    .map(|&v| m.transform_point3(reference.positions[v]))
                    .collect();
                let at = pixel(&view, centroid(&corners)).expect("in the frame");
                assert!(
                    covered(&out, at),
                    "t={time}: copy {k} is not drawn at {at:?}{}",
                    if k == 3 {
                        " (mirrored: its winding must flip)"
                    } else {
                        ""
                    }
                );
            }
            let centre = m.transform_point3(centroid(&reference.positions));
            row.push(pixel(&view, centre).unwrap());
        }
        // Between the copies: background.
        for x in [-1.75f32, 1.25, 4.25] {
            let mid = centroid(&reference.positions);
            let gap = pixel(&view, Vec3::new(x, mid.y, 0.0)).unwrap();
            assert!(!covered(&out, gap), "t={time}: the gap at x={x} is covered");
        }
        centres.push((row, out));
    }
    // The lift moves each copy up by 3 (1.5 for the half-size copy), out of where it
    // stood.
    let ((before, _), (after, late)) = (&centres[0], &centres[1]);
    for (k, (b, a)) in before.iter().zip(after).enumerate() {
        assert!(a.1 + 10 < b.1, "copy {k} rises: {b:?} then {a:?}");
        assert!(!covered(late, *b), "copy {k} left its place at t=0");
    }
}

#[test]
fn a_mirroring_instance_flips_the_winding_of_its_draw_item() {
    let rig = load(Some(&copies()));
    let posed = posed_at(&rig, 0.5, SkinningMethod::Dqs);
    let items = rigblend::raster::draw_items(&rig, &posed);
    let flips: Vec<bool> = items.iter().map(|i| i.flip_winding).collect();
    assert_eq!(flips, [false, false, false, true]);
    // The mirrored copy's triangles wind clockwise on screen seen from +Z, so without the
    // flip a single-sided material would cull it: its area is drawn.
    let (source, view, _) = camera(&rig);
    let out = render(
        &mut FramePipeline::cpu(&rig),
        &source,
        0.5,
        SkinningMethod::Dqs,
    );
    let at = pixel(&view, centroid(&posed[3].positions)).unwrap();
    assert!(covered(&out, at));
    let single_sided = !rig.materials.first().is_some_and(|m| m.double_sided);
    assert!(single_sided, "the strip's material culls back faces");
}

#[cfg(feature = "gpu")]
fn gpu() -> Option<GpuContext> {
    match GpuContext::new_blocking() {
        Ok(ctx) => Some(ctx),
        Err(e) if !gpu_required() => {
            eprintln!("skipping: {e}");
            None
        }
        Err(e) => panic!("RIGBLEND_REQUIRE_GPU=1 but {e}"),
    }
}

#[cfg(feature = "gpu")]
#[test]
fn gpu_skinner_gives_each_copy_its_own_buffer() {
    let Some(ctx) = gpu() else { return };
    let rig = load(Some(&copies()));
    let mut pipeline = FramePipeline::cpu(&rig);
    let mut skinner = GpuSkinner::new(&ctx, &rig).expect("skinner");
    assert_eq!(
        skinner.outputs().len(),
        4,
        "one output per copy, no hidden base"
    );
    let copies_listed: Vec<_> = skinner
        .instances()
        .map(|i| i.copy.map(|(k, _)| k))
        .collect();
    assert_eq!(copies_listed, [Some(0), Some(1), Some(2), Some(3)]);
    let mut compared = 0;
    for method in [SkinningMethod::Dqs, SkinningMethod::Lbs] {
        for time in [0.0, 0.6] {
            let request = PoseRequest::new(&CLIPS, time);
            let frame = pipeline.evaluate(&request).expect("evaluates").clone();
            let mut poser = ScenePoser::new(&rig);
            let posed = poser.pose(&rig, &frame, method).expect("poses");
            skinner.skin(&ctx, &frame, method).expect("GPU skinning");
            let gpu = skinner.read_back(&ctx).expect("read back");
            assert_eq!(gpu.len(), posed.len());
            for (k, (g, c)) in gpu.iter().zip(posed).enumerate() {
                assert_eq!(g.len(), c.positions.len());
                for (gv, cv) in g.iter().zip(&c.positions) {
                    let gp = Vec3::from_slice(&gv.position[..3]);
                    assert!(
                        gp.abs_diff_eq(*cv, 1e-5),
                        "{method:?} t={time} copy {k}: {gp} vs {cv}"
                    );
                    compared += 1;
                }
            }
        }
    }
    assert_eq!(compared, 2 * 2 * 4 * 6);
}

#[cfg(feature = "gpu")]
#[test]
fn cpu_and_gpu_frames_of_the_copies_are_identical() {
    let Some(ctx) = gpu() else { return };
    let rig = load(Some(&copies()));
    let (source, _, _) = camera(&rig);
    let mut cpu = FramePipeline::cpu(&rig);
    let mut gpu = FramePipeline::gpu(&rig, &ctx).expect("GPU pipeline");
    // Lavapipe's raster is slow: three frames, both methods.
    for (method, time) in [
        (SkinningMethod::Dqs, 0.0),
        (SkinningMethod::Dqs, 1.0),
        (SkinningMethod::Lbs, 0.3),
    ] {
        {
            let a = render(&mut cpu, &source, time, method);
            let b = render(&mut gpu, &source, time, method);
            let covered = a.visibility.iter().filter(|&&k| k != u64::MAX).count();
            assert!(
                covered > 500,
                "{method:?} t={time}: {covered} samples covered"
            );
            let keys = a
                .visibility
                .iter()
                .zip(&b.visibility)
                .filter(|(x, y)| x != y)
                .count();
            let bytes = a.rgba8.iter().zip(&b.rgba8).filter(|(x, y)| x != y).count();
            assert_eq!(
                (keys, bytes),
                (0, 0),
                "{method:?} t={time}: differing visibility keys and image bytes"
            );
        }
    }
}
