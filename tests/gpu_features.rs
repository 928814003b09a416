//! The feature models of issue 11 (instancing, primitive modes, scenes, cameras, quantized
//! meshes, framing) rendered by the CPU and the GPU frame pipelines: every image byte and
//! every visibility key must be identical. Each case prints its identical-pixel figure.
//!
//! Without a usable adapter the test prints why and passes, unless `RIGBLEND_REQUIRE_GPU=1`;
//! without `../shared/gltf/features` it is skipped with a printed reason (failing when `CI`
//! is set).

mod support;

use rigblend::anim::PoseRequest;
use rigblend::pipeline::{CameraSource, FramePipeline};
use rigblend::raster::{Background, FrameSettings, Framing, RenderOutput};
use rigblend::scene::Rig;
use rigblend::skin::SkinningMethod;

/// One case: a model, the scene to select, and the glTF camera to look through.
struct Case {
    file: &'static str,
    scene: Option<usize>,
    camera: Option<usize>,
    time: f32,
}

const CASES: &[Case] = &[
    Case {
        file: "SimpleInstancing/glTF-Binary/SimpleInstancing.glb",
        scene: None,
        camera: None,
        time: 0.0,
    },
    Case {
        file: "MeshPrimitiveModes/glTF/MeshPrimitiveModes.gltf",
        scene: None,
        camera: None,
        time: 0.0,
    },
    Case {
        file: "MultipleScenes/glTF/MultipleScenes.gltf",
        scene: Some(0),
        camera: None,
        time: 0.0,
    },
    Case {
        file: "MultipleScenes/glTF/MultipleScenes.gltf",
        scene: Some(1),
        camera: None,
        time: 0.0,
    },
    Case {
        file: "Cameras/glTF/Cameras.gltf",
        scene: None,
        camera: Some(0),
        time: 0.0,
    },
    Case {
        file: "Cameras/glTF/Cameras.gltf",
        scene: None,
        camera: Some(1),
        time: 0.0,
    },
    Case {
        file: "Duck/glTF-Quantized/Duck.gltf",
        scene: None,
        camera: None,
        time: 0.0,
    },
    Case {
        file: "AnimatedMorphSphere/glTF-Binary/AnimatedMorphSphere.glb",
        scene: None,
        camera: None,
        time: 0.7,
    },
];

fn render(
    pipeline: &mut FramePipeline,
    clips: &[rigblend::anim::ClipWeight],
    time: f32,
    camera: &CameraSource,
    settings: &FrameSettings,
) -> RenderOutput {
    let mut out = RenderOutput::default();
    pipeline
        .render(
            &PoseRequest::new(clips, time),
            SkinningMethod::Dqs,
            camera,
            settings,
            &mut out,
        )
        .unwrap_or_else(|e| panic!("rendering: {e}"));
    out
}

#[test]
fn feature_models_render_identically_on_cpu_and_gpu() {
    let Some(dir) = support::features_dir() else {
        return;
    };
    let Some(ctx) = support::gpu_context("GPU feature tests") else {
        return;
    };
    let (width, height) = (160, 120);
    let settings = FrameSettings {
        width,
        height,
        ssaa: 2,
        background: Background::default(),
        ..FrameSettings::default()
    };
    let mut failures = Vec::new();
    for case in CASES {
        let mut rig: Rig = support::load(&dir.join(case.file));
        if let Some(s) = case.scene {
            rig.select_scene(s).unwrap();
        }
        let clips = support::default_clips(&rig);
        let camera = match case.camera {
            Some(c) => CameraSource::gltf(&rig, c).unwrap(),
            None => {
                let bounds = FramePipeline::cpu(&rig)
                    .clip_bounds(
                        &PoseRequest::new(&clips, case.time),
                        &[case.time],
                        &[SkinningMethod::Dqs],
                    )
                    .unwrap();
                CameraSource::framed(&bounds, &Framing::default(), width, height).unwrap()
            }
        };
        let cpu = render(
            &mut FramePipeline::cpu(&rig),
            &clips,
            case.time,
            &camera,
            &settings,
        );
        let mut gpu_pipeline = FramePipeline::gpu(&rig, &ctx).unwrap();
        let gpu = render(&mut gpu_pipeline, &clips, case.time, &camera, &settings);
        let same = cpu
            .rgba8
            .chunks_exact(4)
            .zip(gpu.rgba8.chunks_exact(4))
            .filter(|(a, b)| a == b)
            .count();
        let pixels = cpu.rgba8.len() / 4;
        let coverage = support::coverage(&cpu);
        eprintln!(
            "{} scene {:?} camera {:?}: {same}/{pixels} pixels identical, coverage {coverage:.3}",
            case.file, case.scene, case.camera
        );
        assert!(coverage > 0.01, "{}: something is drawn", case.file);
        if cpu.rgba8 != gpu.rgba8 || cpu.visibility != gpu.visibility {
            failures.push(case.file);
        }
    }
    assert!(failures.is_empty(), "CPU and GPU differ on {failures:?}");
}
