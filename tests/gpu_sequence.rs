//! GPU sequences (issue 10): textures kept resident across frames and frame k's readback
//! overlapped with frame k + 1. A sequence rendered pipelined must give, frame for frame,
//! every image byte and visibility key that frame-by-frame GPU rendering and the CPU give;
//! resident data must not be uploaded again, and must never be stale.
//!
//! Without a usable adapter the tests print why and pass, unless `RIGBLEND_REQUIRE_GPU=1`;
//! without `../shared/gltf/samples` they are skipped with a printed reason (failing when
//! `CI` is set).

mod support;

use glam::Vec3;
use rigblend::anim::{ClipWeight, PoseRequest};
use rigblend::gpu::GpuError;
use rigblend::pipeline::{CameraSource, FramePipeline, SequenceError, SequenceFrame};
use rigblend::raster::{
    draw_items, render_cpu, Aabb, Camera, DrawItem, FrameSettings, Framing, GpuRenderer,
    RenderOutput, View,
};
use rigblend::scene::Rig;
use rigblend::skin::{PosedPrimitive, SkinningMethod};

fn fox() -> Option<Rig> {
    let path = support::samples_dir()?.join("Fox/glTF-Binary/Fox.glb");
    Some(rigblend::import::load(&path).expect("Fox loads"))
}

/// A small frame (lavapipe is slow), ssaa 2.
fn settings() -> FrameSettings {
    FrameSettings {
        width: 96,
        height: 72,
        ssaa: 2,
        ..FrameSettings::default()
    }
}

/// Staggered times through the Fox's first clip.
const TIMES: [f32; 6] = [0.0, 0.37, 0.81, 1.13, 1.6, 2.05];

fn camera(pipeline: &mut FramePipeline, clips: &[ClipWeight], s: &FrameSettings) -> CameraSource {
    let bounds = pipeline
        .clip_bounds(
            &PoseRequest::new(clips, 0.0),
            &TIMES,
            &[SkinningMethod::Dqs, SkinningMethod::Lbs],
        )
        .expect("bounds");
    CameraSource::framed(&bounds, &Framing::default(), s.width, s.height).expect("framing")
}

/// Frame k of the test sequence: DQS and LBS alternate.
fn frame<'a>(clips: &'a [ClipWeight], camera: &'a CameraSource, k: usize) -> SequenceFrame<'a> {
    SequenceFrame {
        request: PoseRequest::new(clips, TIMES[k]),
        method: if k % 2 == 0 {
            SkinningMethod::Dqs
        } else {
            SkinningMethod::Lbs
        },
        camera,
    }
}

fn by_frame(
    pipeline: &mut FramePipeline,
    clips: &[ClipWeight],
    camera: &CameraSource,
) -> Vec<RenderOutput> {
    let s = settings();
    (0..TIMES.len())
        .map(|k| {
            let f = frame(clips, camera, k);
            let mut out = RenderOutput::default();
            pipeline
                .render(&f.request, f.method, f.camera, &s, &mut out)
                .expect("frame renders");
            out
        })
        .collect()
}

fn sequenced(
    pipeline: &mut FramePipeline,
    clips: &[ClipWeight],
    camera: &CameraSource,
) -> Vec<RenderOutput> {
    let mut frames = Vec::new();
    let mut out = RenderOutput::default();
    pipeline
        .render_sequence(
            TIMES.len(),
            &settings(),
            |k| frame(clips, camera, k),
            &mut out,
            |k, out| {
                assert_eq!(k, frames.len(), "frames are handed over in order");
                frames.push(out.clone());
                Ok::<(), std::convert::Infallible>(())
            },
        )
        .expect("sequence renders");
    frames
}

#[test]
fn a_pipelined_sequence_equals_frame_by_frame_and_the_cpu() {
    let (Some(rig), Some(ctx)) = (fox(), support::gpu_context("GPU sequence tests")) else {
        return;
    };
    let clips = [ClipWeight {
        clip: 0,
        weight: 1.0,
    }];
    let mut cpu = FramePipeline::cpu(&rig);
    let camera = camera(&mut cpu, &clips, &settings());
    let reference = by_frame(&mut cpu, &clips, &camera);
    let cpu_sequence = sequenced(&mut cpu, &clips, &camera);
    let mut gpu = FramePipeline::gpu(&rig, &ctx).expect("GPU pipeline");
    let gpu_frames = by_frame(&mut gpu, &clips, &camera);
    let gpu_sequence = sequenced(&mut gpu, &clips, &camera);
    // Again on the same pipeline (warm, resident), and with residency off.
    let gpu_again = sequenced(&mut gpu, &clips, &camera);
    gpu.set_gpu_resident(false);
    let gpu_uploading = sequenced(&mut gpu, &clips, &camera);
    for (k, cpu_frame) in reference.iter().enumerate() {
        let covered = cpu_frame
            .visibility
            .iter()
            .filter(|&&key| key != u64::MAX)
            .count();
        assert!(
            covered > 100,
            "frame {k}: the Fox is drawn ({covered} samples)"
        );
        for (name, frames) in [
            ("CPU sequence", &cpu_sequence),
            ("GPU frame by frame", &gpu_frames),
            ("GPU sequence", &gpu_sequence),
            ("GPU sequence again", &gpu_again),
            ("GPU sequence uploading textures", &gpu_uploading),
        ] {
            let other = &frames[k];
            let (differing, keys) = support::differences(cpu_frame, other);
            assert!(
                other == cpu_frame,
                "frame {k} ({name}): {differing} pixels and {keys} keys differ from the CPU"
            );
        }
    }
    // Consecutive frames differ (the sequence is not one frame repeated).
    assert!(reference.windows(2).all(|w| w[0].rgba8 != w[1].rgba8));
}

#[test]
fn a_done_error_stops_the_sequence_at_its_frame() {
    let (Some(rig), Some(ctx)) = (fox(), support::gpu_context("GPU sequence tests")) else {
        return;
    };
    let clips = [ClipWeight {
        clip: 0,
        weight: 1.0,
    }];
    let mut gpu = FramePipeline::gpu(&rig, &ctx).expect("GPU pipeline");
    let camera = camera(&mut gpu, &clips, &settings());
    let mut seen = 0;
    let err = gpu
        .render_sequence(
            TIMES.len(),
            &settings(),
            |k| frame(&clips, &camera, k),
            &mut RenderOutput::default(),
            |k, _| {
                seen += 1;
                if k == 2 {
                    Err("disk full")
                } else {
                    Ok(())
                }
            },
        )
        .unwrap_err();
    assert!(
        matches!(
            err,
            SequenceError::Output {
                frame: 2,
                error: "disk full"
            }
        ),
        "{err}"
    );
    assert_eq!(seen, 3);
    // A bad time fails at its frame, after the frames before it were handed over.
    let mut handed = Vec::new();
    let err = gpu
        .render_sequence(
            4,
            &settings(),
            |k| SequenceFrame {
                request: PoseRequest::new(&clips, if k == 2 { f32::NAN } else { TIMES[k] }),
                ..frame(&clips, &camera, k)
            },
            &mut RenderOutput::default(),
            |k, out| {
                handed.push((k, out.clone()));
                Ok::<(), std::convert::Infallible>(())
            },
        )
        .unwrap_err();
    assert!(
        matches!(err, SequenceError::Render { frame: 2, .. }),
        "{err}"
    );
    assert_eq!(handed.iter().map(|(k, _)| *k).collect::<Vec<_>>(), [0, 1]);
    // And the pipeline renders on afterwards, with nothing stale from the failed sequence.
    let frames = sequenced(&mut gpu, &clips, &camera);
    let mut cpu = FramePipeline::cpu(&rig);
    let reference = by_frame(&mut cpu, &clips, &camera);
    assert!(
        frames == reference,
        "a sequence after a failed one matches the CPU"
    );
    assert!(
        handed[1].1 == reference[1],
        "frames before the failure are complete"
    );
}

/// The Fox posed on the CPU at `time`.
fn posed(rig: &Rig, time: f32) -> Vec<PosedPrimitive> {
    let clips = [ClipWeight {
        clip: 0,
        weight: 1.0,
    }];
    FramePipeline::cpu(rig)
        .pose(&PoseRequest::new(&clips, time), SkinningMethod::Dqs)
        .expect("Fox poses")
        .to_vec()
}

fn view_of(posed: &[PosedPrimitive], s: &FrameSettings) -> View {
    let points: Vec<Vec3> = posed
        .iter()
        .flat_map(|p| p.positions.iter().copied())
        .collect();
    Camera::frame(
        &Aabb::from_points(&points),
        &Framing::default(),
        s.width,
        s.height,
    )
    .and_then(|c| c.view(s.width, s.height))
    .expect("view")
}

fn texel_bytes(rig: &Rig) -> u64 {
    rig.images
        .iter()
        .map(|i| (i.rgba8.len() + i.mips.iter().map(|m| m.rgba8.len()).sum::<usize>()) as u64)
        .sum()
}

#[test]
fn resident_textures_are_uploaded_once_and_never_stale() {
    let (Some(mut rig), Some(ctx)) = (fox(), support::gpu_context("GPU sequence tests")) else {
        return;
    };
    let s = settings();
    let (a, b) = (posed(&rig, 0.4), posed(&rig, 1.2));
    let view = view_of(&a, &s);
    let mut renderer = GpuRenderer::new(&ctx).expect("renderer");
    let (expect_a, expect_b) = {
        let items_a = draw_items(&rig, &a);
        let items_b = draw_items(&rig, &b);
        let cpu_a = render_cpu(&items_a, &view, &s).expect("CPU frame");
        let cpu_b = render_cpu(&items_b, &view, &s).expect("CPU frame");
        // Plain frames upload their textures every time.
        let plain_a = renderer
            .render(&ctx, &items_a, &view, &s)
            .expect("GPU frame");
        assert_eq!(renderer.last_uploads().texels, texel_bytes(&rig));
        assert!(plain_a == cpu_a, "plain GPU frame equals the CPU");
        renderer
            .render(&ctx, &items_b, &view, &s)
            .expect("GPU frame");
        assert_eq!(renderer.last_uploads().texels, texel_bytes(&rig));

        let mut sequence = renderer.sequence(&ctx, &rig.images);
        sequence.submit(&items_a, &view, &s).expect("submit");
        let first = sequence.last_uploads();
        assert_eq!(
            first.texels,
            texel_bytes(&rig),
            "the first frame uploads the texture"
        );
        sequence.submit(&items_b, &view, &s).expect("submit");
        let second = sequence.last_uploads();
        assert_eq!(second.texels, 0, "the second frame uploads no texels");
        assert_eq!(second.statics, 0, "nor indices, items or UVs (unchanged)");
        assert!(second.vertices > 0, "host vertices are uploaded per frame");
        assert_eq!(sequence.in_flight(), 2);
        // A third frame waits for a finish.
        assert!(matches!(
            sequence.submit(&items_a, &view, &s),
            Err(GpuError::Readback { .. })
        ));
        let mut out = RenderOutput::default();
        assert!(sequence.finish(&mut out).expect("frame a"));
        assert!(out == cpu_a, "sequence frame a equals the CPU");
        // A frame that fails validation leaves the one in flight alone.
        let mut broken = items_b.clone();
        let bad_indices = [0, 1, u32::MAX];
        broken[0].indices = &bad_indices;
        assert!(sequence.submit(&broken, &view, &s).is_err());
        assert_eq!(sequence.in_flight(), 1);
        sequence.submit(&items_a, &view, &s).expect("submit");
        assert_eq!(sequence.last_uploads().texels, 0);
        assert!(sequence.finish(&mut out).expect("frame b"));
        assert!(out == cpu_b, "sequence frame b equals the CPU");
        assert!(sequence.finish(&mut out).expect("frame a again"));
        assert!(out == cpu_a, "sequence frame a again equals the CPU");
        assert!(matches!(
            sequence.finish(&mut out),
            Err(GpuError::Readback { .. })
        ));
        // An image outside the pinned list is uploaded with its frame.
        let copy = rig.images.clone();
        let mut outside = items_a.clone();
        for item in &mut outside {
            if item.texture.is_some() {
                item.texture = Some(&copy[0]);
            }
        }
        // (The first time the texel buffer grows for it, and the resident image is
        // uploaded again into the new buffer.)
        sequence.submit(&outside, &view, &s).expect("submit");
        assert_eq!(sequence.last_uploads().texels, 2 * texel_bytes(&rig));
        assert!(sequence.finish(&mut out).expect("outside frame"));
        assert!(
            out == cpu_a,
            "the same texels from another list give the same frame"
        );
        sequence.submit(&outside, &view, &s).expect("submit");
        assert_eq!(sequence.last_uploads().texels, texel_bytes(&rig));
        assert!(sequence.finish(&mut out).expect("outside frame"));
        assert!(
            out == cpu_a,
            "the same texels from another list give the same frame"
        );
        (cpu_a, cpu_b)
    };
    // The texture changes between frames (same list, same address): a new sequence and
    // a plain frame both see it.
    for texel in rig.images[0].rgba8.chunks_exact_mut(4) {
        texel[0] = 255 - texel[0];
        texel[1] /= 2;
    }
    rig.images[0].build_mips();
    let items_a = draw_items(&rig, &a);
    let changed = render_cpu(&items_a, &view, &s).expect("CPU frame");
    assert!(changed != expect_a, "the change shows on the CPU");
    let mut out = RenderOutput::default();
    {
        let mut sequence = renderer.sequence(&ctx, &rig.images);
        sequence.submit(&items_a, &view, &s).expect("submit");
        assert_eq!(
            sequence.last_uploads().texels,
            texel_bytes(&rig),
            "uploaded again"
        );
        assert!(sequence.finish(&mut out).expect("changed frame"));
        // Dropped with a frame in flight: discarded, its slot released.
        sequence.submit(&items_a, &view, &s).expect("submit");
    }
    assert!(out == changed, "a new sequence sees the changed texture");
    let plain = renderer
        .render(&ctx, &items_a, &view, &s)
        .expect("GPU frame");
    assert!(plain == changed, "a plain frame sees the changed texture");
    let items_b = draw_items(&rig, &b);
    let plain_b = renderer
        .render(&ctx, &items_b, &view, &s)
        .expect("GPU frame");
    assert!(plain_b != expect_b, "frame b shows the change too");
    assert!(plain_b == render_cpu(&items_b, &view, &s).expect("CPU frame"));
}

/// Frames of different sizes in one sequence (the buffers grow while a frame is in flight).
#[test]
fn a_sequence_grows_its_buffers_between_frames_in_flight() {
    let (Some(rig), Some(ctx)) = (fox(), support::gpu_context("GPU sequence tests")) else {
        return;
    };
    let a = posed(&rig, 0.9);
    let items: Vec<DrawItem> = draw_items(&rig, &a);
    let sizes = [(24, 18, 1), (96, 72, 2), (130, 40, 4), (16, 16, 1)];
    let mut renderer = GpuRenderer::new(&ctx).expect("renderer");
    let mut sequence = renderer.sequence(&ctx, &rig.images);
    let mut expected = Vec::new();
    let mut got = Vec::new();
    for &(width, height, ssaa) in &sizes {
        let s = FrameSettings {
            width,
            height,
            ssaa,
            ..FrameSettings::default()
        };
        let view = view_of(&a, &s);
        expected.push(render_cpu(&items, &view, &s).expect("CPU frame"));
        if sequence.in_flight() == 2 {
            let mut out = RenderOutput::default();
            assert!(sequence.finish(&mut out).expect("frame"));
            got.push(out);
        }
        sequence.submit(&items, &view, &s).expect("submit");
    }
    while sequence.in_flight() > 0 {
        let mut out = RenderOutput::default();
        assert!(sequence.finish(&mut out).expect("frame"));
        got.push(out);
    }
    for (k, (e, g)) in expected.iter().zip(&got).enumerate() {
        assert!(e == g, "frame {k} ({:?}) equals the CPU", sizes[k]);
    }
}

/// 700 triangles, each over the whole frame of [`ndc_view`], at 7 depths: their bin lists
/// overflow the room a renderer starts with.
fn overflowing_triangles() -> Vec<Vec3> {
    let mut positions = Vec::new();
    for k in 0..700 {
        let z = -0.3 - 0.1 * (k % 7) as f32;
        let shift = 0.01 * (k % 13) as f32;
        positions.extend([
            Vec3::new(-3.0 + shift, -3.0, z),
            Vec3::new(5.0, -3.0 + shift, z),
            Vec3::new(-3.0, 5.0 - shift, z),
        ]);
    }
    positions
}

/// Straight down -z onto x, y in [-1, 1].
fn ndc_view() -> View {
    View {
        view_proj: glam::Mat4::from_cols(
            glam::Vec4::X,
            glam::Vec4::Y,
            -glam::Vec4::Z,
            glam::Vec4::W,
        ),
        light_dirs: [Vec3::Z, Vec3::Y],
    }
}

/// The pipeline's sequence submits overflowed frames again by itself: a rig of
/// [`overflowing_triangles`] on a fresh GPU pipeline equals the CPU frame for frame.
#[test]
fn a_pipeline_sequence_recovers_from_overflowing_bin_lists() {
    use rigblend::authoring::{GltfBuilder, Indices, MaterialSpec, PrimitiveSpec};
    let Some(ctx) = support::gpu_context("GPU sequence tests") else {
        return;
    };
    let positions = overflowing_triangles();
    let indices: Vec<u32> = (0..positions.len() as u32).collect();
    let mut gltf = GltfBuilder::new();
    let material = gltf
        .add_material(&MaterialSpec {
            name: "panel".to_string(),
            base_color: glam::Vec4::new(0.8, 0.5, 0.2, 1.0),
            double_sided: true,
        })
        .expect("material");
    let mesh = gltf
        .add_mesh(
            "panels",
            &[PrimitiveSpec {
                positions: &positions,
                normals: None,
                uvs: None,
                colors: None,
                joints: None,
                weights: None,
                indices: Indices::U32(&indices),
                material: Some(material),
            }],
        )
        .expect("mesh");
    let node = gltf
        .add_node("panels", rigblend::scene::Trs::IDENTITY)
        .expect("node");
    gltf.set_mesh(node, mesh, None).expect("set mesh");
    gltf.set_scene("scene", &[node]).expect("scene");
    let rig = rigblend::import::load_slice(&gltf.to_glb().expect("glb"), None).expect("loads");
    let camera = CameraSource::Fixed(ndc_view());
    let s = FrameSettings {
        width: 300,
        height: 200,
        ssaa: 2,
        ..FrameSettings::default()
    };
    let frame = |k: usize| SequenceFrame {
        request: PoseRequest::new(&[], k as f32),
        method: SkinningMethod::Dqs,
        camera: &camera,
    };
    let run = |pipeline: &mut FramePipeline| {
        let mut frames = Vec::new();
        pipeline
            .render_sequence(3, &s, frame, &mut RenderOutput::default(), |_, out| {
                frames.push(out.clone());
                Ok::<(), std::convert::Infallible>(())
            })
            .expect("sequence renders");
        frames
    };
    let cpu = run(&mut FramePipeline::cpu(&rig));
    let gpu = run(&mut FramePipeline::gpu(&rig, &ctx).expect("GPU pipeline"));
    assert_eq!(gpu.len(), 3);
    for (k, (c, g)) in cpu.iter().zip(&gpu).enumerate() {
        assert_eq!(
            c.visibility.iter().filter(|&&key| key != u64::MAX).count(),
            600 * 400
        );
        assert!(c == g, "frame {k} equals the CPU");
    }
}

/// A frame whose bin lists overflow while another is in flight: `finish` reports it, and
/// submitted again it matches the CPU.
#[test]
fn a_sequence_frame_whose_bin_lists_overflow_is_submitted_again() {
    let Some(ctx) = support::gpu_context("GPU sequence tests") else {
        return;
    };
    let positions = overflowing_triangles();
    let indices: Vec<u32> = (0..positions.len() as u32).collect();
    let material = rigblend::scene::Material {
        double_sided: true,
        ..rigblend::scene::Material::default()
    };
    let items = [DrawItem {
        vertices: rigblend::raster::Vertices::Host {
            positions: &positions,
            normals: None,
        },
        uvs: None,
        uvs1: None,
        colors: None,
        tangents: None,
        indices: &indices,
        material: &material,
        texture: None,
        maps: rigblend::raster::MaterialMaps::default(),
        flip_winding: false,
    }];
    let view = ndc_view();
    let s = FrameSettings {
        width: 300,
        height: 200,
        ssaa: 2,
        ..FrameSettings::default()
    };
    let expected = render_cpu(&items, &view, &s).expect("CPU frame");
    let mut renderer = GpuRenderer::new(&ctx).expect("renderer");
    let mut sequence = renderer.sequence(&ctx, &[]);
    let mut out = RenderOutput::default();
    sequence.submit(&items, &view, &s).expect("submit");
    sequence.submit(&items, &view, &s).expect("submit");
    assert!(
        !sequence.finish(&mut out).expect("first"),
        "the lists overflow"
    );
    assert!(
        out.rgba8.is_empty(),
        "nothing is written for an overflowed frame"
    );
    // The second was submitted with the same room.
    assert!(!sequence.finish(&mut out).expect("second"));
    sequence.submit(&items, &view, &s).expect("submit again");
    sequence.submit(&items, &view, &s).expect("submit again");
    for k in 0..2 {
        assert!(
            sequence.finish(&mut out).expect("again"),
            "frame {k} has room now"
        );
        assert!(out == expected, "frame {k} equals the CPU");
    }
}
