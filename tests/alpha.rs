//! Alpha (issue 11 item 2): `MASK` cut-offs and `BLEND` compositing by depth peeling, on
//! `../shared/gltf/features/AlphaBlendModeTest` (what a person sees) and on synthetic
//! frames (the compositing rule, submission-order independence, layer overflow, a
//! transparent background), each CPU ≡ GPU bit for bit on both GPU visibility paths.
//!
//! Without a usable adapter the GPU halves print why and pass, unless
//! `RIGBLEND_REQUIRE_GPU=1`; without `../shared/gltf/features` the model tests are skipped
//! with a printed reason (failing when `CI` is set).

mod support;

use glam::{Vec3, Vec4};
use rigblend::anim::PoseRequest;

use rigblend::pipeline::{CameraSource, FramePipeline};
use rigblend::raster::{
    render_cpu, Background, DrawItem, FrameSettings, Framing, GpuRenderer, MaterialMaps,
    RenderOutput, Shading, Vertices, View, VisibilityPath,
};
use rigblend::scene::{AlphaMode, Material, Rig};
use rigblend::skin::SkinningMethod;

const MODEL: &str = "AlphaBlendModeTest/glTF-Binary/AlphaBlendModeTest.glb";
const SIZE: (u32, u32) = (320, 120);

fn model() -> Option<Rig> {
    let dir = support::features_dir()?;
    Some(support::load(&dir.join(MODEL)))
}

/// The model straight on (yaw 0, pitch 0), framed tightly on its rest bounds.
fn camera(rig: &Rig) -> CameraSource {
    let clips = support::default_clips(rig);
    let bounds = FramePipeline::cpu(rig)
        .clip_bounds(
            &PoseRequest::new(&clips, 0.0),
            &[0.0],
            &[SkinningMethod::Dqs],
        )
        .unwrap();
    let framing = Framing {
        yaw_deg: 0.0,
        pitch_deg: 0.0,
        distance: Some(5.0),
        ..Framing::default()
    };
    CameraSource::framed(&bounds, &framing, SIZE.0, SIZE.1).unwrap()
}

fn settings(background: Background, ssaa: u32) -> FrameSettings {
    FrameSettings {
        width: SIZE.0,
        height: SIZE.1,
        ssaa,
        background,
        shading: Shading::Pbr,
        ..FrameSettings::default()
    }
}

fn render_with(pipeline: &mut FramePipeline, rig: &Rig, settings: &FrameSettings) -> RenderOutput {
    let clips = support::default_clips(rig);
    let mut out = RenderOutput::default();
    pipeline
        .render(
            &PoseRequest::new(&clips, 0.0),
            SkinningMethod::Dqs,
            &camera(rig),
            settings,
            &mut out,
        )
        .unwrap_or_else(|e| panic!("rendering: {e}"));
    out
}

fn render(rig: &Rig) -> RenderOutput {
    render_with(
        &mut FramePipeline::cpu(rig),
        rig,
        &settings(Background::default(), 1),
    )
}

/// The rig with material `name` changed by `edit`.
fn variant(rig: &Rig, name: &str, edit: impl Fn(&mut Material)) -> Rig {
    let mut rig = rig.clone();
    let m = rig
        .materials
        .iter_mut()
        .find(|m| m.name.as_deref() == Some(name))
        .unwrap_or_else(|| panic!("no material {name}"));
    edit(m);
    rig
}

fn pixel(out: &RenderOutput, k: usize) -> [u8; 3] {
    [out.rgba8[4 * k], out.rgba8[4 * k + 1], out.rgba8[4 * k + 2]]
}

/// Pixels where material `name` is the nearest surface: where it shows pure magenta when
/// made opaque, unlit and magenta.
fn pixels_of(rig: &Rig, name: &str) -> Vec<usize> {
    let marked = render(&variant(rig, name, |m| {
        *m = Material {
            name: m.name.clone(),
            base_color_factor: Vec4::new(1.0, 0.0, 1.0, 1.0),
            unlit: true,
            ..Material::default()
        };
    }));
    let k: Vec<usize> = (0..marked.rgba8.len() / 4)
        .filter(|&k| pixel(&marked, k) == [255, 0, 255])
        .collect();
    assert!(k.len() > 200, "{name} covers only {} pixels", k.len());
    k
}

/// Mean row of pixels `k`.
fn mean_row(k: &[usize]) -> f64 {
    k.iter().map(|&k| (k / SIZE.0 as usize) as f64).sum::<f64>() / k.len() as f64
}

#[test]
fn mask_panels_are_cut_at_their_cutoffs() {
    let Some(rig) = model() else { return };
    let loaded = render(&rig);
    let mut covered_fractions = Vec::new();
    for name in ["MatCutoff25", "MatCutoffDefault", "MatCutoff75"] {
        let panel = pixels_of(&rig, name);
        let drawn = render(&variant(&rig, name, |m| m.alpha_mode = AlphaMode::Opaque));
        // A cutoff above every alpha: the panel is skipped everywhere, what is behind shows.
        let hidden = render(&variant(&rig, name, |m| {
            m.alpha_mode = AlphaMode::Mask(2.0)
        }));
        let distinct: Vec<usize> = panel
            .iter()
            .copied()
            .filter(|&k| pixel(&drawn, k) != pixel(&hidden, k))
            .collect();
        let covered: Vec<usize> = distinct
            .iter()
            .copied()
            .filter(|&k| pixel(&loaded, k) == pixel(&drawn, k))
            .collect();
        let cut: Vec<usize> = distinct
            .iter()
            .copied()
            .filter(|&k| pixel(&loaded, k) == pixel(&hidden, k))
            .collect();
        // Every pixel of the panel is one or the other: MASK never blends.
        let neither = distinct.len() - covered.len() - cut.len();
        println!(
            "{name}: {} panel pixels, {} covered, {} cut, {neither} neither",
            distinct.len(),
            covered.len(),
            cut.len()
        );
        assert!(
            neither * 50 <= distinct.len(),
            "{name}: {neither} of {} pixels neither drawn nor cut",
            distinct.len()
        );
        assert!(covered.len() * 10 > distinct.len() && cut.len() * 10 > distinct.len());
        // The texture's alpha ramps up towards the bottom: the kept part is below the cut.
        assert!(
            mean_row(&covered) > mean_row(&cut),
            "{name}: the covered part is not below the cut part"
        );
        covered_fractions.push(covered.len() as f64 / distinct.len() as f64);
    }
    // A higher cutoff keeps less of the ramp: 0.25 > 0.5 (default) > 0.75.
    assert!(
        covered_fractions[0] > covered_fractions[1] + 0.1
            && covered_fractions[1] > covered_fractions[2] + 0.1,
        "{covered_fractions:?}"
    );
}

#[test]
fn blend_panel_mixes_with_what_is_behind() {
    let Some(rig) = model() else { return };
    let loaded = render(&rig);
    let name = "MatBlend";
    let panel = pixels_of(&rig, name);
    let drawn = render(&variant(&rig, name, |m| m.alpha_mode = AlphaMode::Opaque));
    // Alpha 0 everywhere: only what is behind shows.
    let hidden = render(&variant(&rig, name, |m| m.base_color_factor.w = 0.0));
    let contrast: Vec<usize> = panel
        .iter()
        .copied()
        .filter(|&k| {
            let (a, b) = (pixel(&drawn, k), pixel(&hidden, k));
            (0..3).any(|c| a[c].abs_diff(b[c]) > 24)
        })
        .collect();
    assert!(
        contrast.len() > 200,
        "{} contrasting pixels",
        contrast.len()
    );
    let mixed = contrast
        .iter()
        .filter(|&&k| {
            let (l, a, b) = (pixel(&loaded, k), pixel(&drawn, k), pixel(&hidden, k));
            (0..3).any(|c| l[c].abs_diff(a[c]) > 3) && (0..3).any(|c| l[c].abs_diff(b[c]) > 3)
        })
        .count();
    let between = contrast
        .iter()
        .filter(|&&k| {
            let (l, a, b) = (pixel(&loaded, k), pixel(&drawn, k), pixel(&hidden, k));
            (0..3).all(|c| {
                l[c] >= a[c].min(b[c]).saturating_sub(2) && l[c] <= a[c].max(b[c]).saturating_add(2)
            })
        })
        .count();
    println!(
        "{name}: {} contrasting pixels, {mixed} a mix of both, {between} between the two",
        contrast.len()
    );
    assert!(mixed * 3 > contrast.len(), "too few mixed pixels");
    assert!(
        between * 10 >= contrast.len() * 9,
        "mixes outside the two colours"
    );
}

#[test]
fn alpha_blend_mode_test_is_identical_on_cpu_and_gpu() {
    let Some(rig) = model() else { return };
    let Some(ctx) = support::gpu_context("the GPU half") else {
        return;
    };
    let mut gpu = FramePipeline::gpu(&rig, &ctx).unwrap();
    for background in [Background::default(), Background::Transparent] {
        let s = settings(background, 2);
        let cpu = render_with(&mut FramePipeline::cpu(&rig), &rig, &s);
        let out = render_with(&mut gpu, &rig, &s);
        let same = cpu
            .rgba8
            .chunks_exact(4)
            .zip(out.rgba8.chunks_exact(4))
            .filter(|(a, b)| a == b)
            .count();
        println!(
            "AlphaBlendModeTest {background:?}: {same}/{} pixels identical",
            cpu.rgba8.len() / 4
        );
        assert!(cpu.rgba8 == out.rgba8, "{background:?}: images differ");
        assert!(
            cpu.visibility == out.visibility,
            "{background:?}: keys differ"
        );
        assert_eq!(cpu.unresolved_samples, out.unresolved_samples);
    }
}

/// A synthetic frame: axis-aligned quads facing the camera at distance 4 on +Z.
struct Quad {
    positions: Vec<Vec3>,
    colors: Vec<Vec4>,
    material: Material,
}

const QUAD_INDICES: [u32; 6] = [0, 1, 2, 0, 2, 3];

fn quad(min: (f32, f32), max: (f32, f32), z: f32, colors: [Vec4; 4], mode: AlphaMode) -> Quad {
    Quad {
        positions: vec![
            Vec3::new(min.0, min.1, z),
            Vec3::new(max.0, min.1, z),
            Vec3::new(max.0, max.1, z),
            Vec3::new(min.0, max.1, z),
        ],
        colors: colors.to_vec(),
        material: Material {
            alpha_mode: mode,
            double_sided: true,
            ..Material::default()
        },
    }
}

fn solid(min: (f32, f32), max: (f32, f32), z: f32, c: Vec4, mode: AlphaMode) -> Quad {
    quad(min, max, z, [c; 4], mode)
}

fn items(quads: &[Quad]) -> Vec<DrawItem<'_>> {
    quads
        .iter()
        .map(|q| DrawItem {
            vertices: Vertices::Host {
                positions: &q.positions,
                normals: None,
            },
            uvs: None,
            uvs1: None,
            tangents: None,
            colors: Some(&q.colors),
            indices: &QUAD_INDICES,
            material: &q.material,
            texture: None,
            maps: MaterialMaps::default(),
            flip_winding: false,
        })
        .collect()
}

fn view() -> View {
    let eye = Vec3::new(0.0, 0.0, 4.0);
    let proj = glam::camera::rh::proj::directx::perspective(0.8, 1.0, 0.5, 20.0);
    View {
        view_proj: proj * glam::camera::rh::view::look_at_mat4(eye, Vec3::ZERO, Vec3::Y),
        light_dirs: [Vec3::Z, Vec3::Y],
    }
}

fn synthetic_settings(background: Background) -> FrameSettings {
    FrameSettings {
        width: 64,
        height: 64,
        ssaa: 2,
        background,
        shading: Shading::Unlit,
        ..FrameSettings::default()
    }
}

/// Opaque blue at the back, red and green halves (alpha 0.5) overlapping in front of it,
/// and a MASK quad whose vertex alpha ramps from 0 (left) to 1 (right), cutoff 0.5.
fn scene() -> Vec<Quad> {
    let half = |c: Vec3| c.extend(0.5);
    vec![
        solid(
            (-1.0, -1.0),
            (1.0, 1.0),
            -0.5,
            Vec4::new(0.0, 0.0, 1.0, 1.0),
            AlphaMode::Opaque,
        ),
        solid(
            (-0.8, -0.2),
            (0.4, 0.8),
            0.2,
            half(Vec3::X),
            AlphaMode::Blend,
        ),
        solid(
            (-0.4, -0.6),
            (0.8, 0.4),
            0.0,
            half(Vec3::Y),
            AlphaMode::Blend,
        ),
        quad(
            (-0.9, -0.9),
            (0.9, -0.7),
            0.3,
            [
                Vec4::new(1.0, 1.0, 1.0, 0.0),
                Vec4::ONE,
                Vec4::ONE,
                Vec4::new(1.0, 1.0, 1.0, 0.0),
            ],
            AlphaMode::Mask(0.5),
        ),
    ]
}

/// The RGBA8 pixel at NDC `(x, y)` of a 64 × 64 frame.
fn at(out: &RenderOutput, x: f32, y: f32) -> [u8; 4] {
    let px = (((x * 0.5 + 0.5) * 64.0) as usize).min(63);
    let py = (((0.5 - y * 0.5) * 64.0) as usize).min(63);
    let k = 4 * (py * 64 + px);
    [
        out.rgba8[k],
        out.rgba8[k + 1],
        out.rgba8[k + 2],
        out.rgba8[k + 3],
    ]
}

/// The quads' NDC position: with the camera at 4 and fov 0.8 a point at z = 0 maps to
/// `x / (4 tan 0.4)`.
fn ndc(x: f32, z: f32) -> f32 {
    x / ((4.0 - z) * 0.4f32.tan())
}

#[test]
fn blend_layers_composite_front_to_back_by_the_rule() {
    let quads = scene();
    let out = render_cpu(
        &items(&quads),
        &view(),
        &synthetic_settings(Background::default()),
    )
    .unwrap();
    let encode = |c: f32| rigblend::raster::srgb::encode_table()[(c * 4095.0).round() as usize];
    // Red (front) over green over opaque blue: (0.5, 0.5 · 0.5, 0.25) in linear light.
    let (x, y) = (ndc(0.0, 0.2), ndc(0.1, 0.2));
    assert_eq!(
        &at(&out, x, y)[..3],
        &[encode(0.5), encode(0.25), encode(0.25)],
        "red over green over blue"
    );
    // Green alone over blue.
    assert_eq!(
        &at(&out, ndc(0.6, 0.0), ndc(-0.4, 0.0))[..3],
        &[0, encode(0.5), encode(0.5)]
    );
    // The MASK strip: cut on its left (alpha below 0.5: the blue behind), drawn white on the
    // right.
    let strip_y = ndc(-0.8, 0.3);
    assert_eq!(&at(&out, ndc(-0.6, 0.3), strip_y)[..3], &[0, 0, 255]);
    assert_eq!(&at(&out, ndc(0.6, 0.3), strip_y)[..3], &[255, 255, 255]);
    assert_eq!(out.unresolved_samples, 0);
}

#[test]
fn blend_result_does_not_depend_on_submission_order() {
    let forward = scene();
    let mut reversed = scene();
    reversed.reverse();
    let ctx = support::gpu_context("the GPU half");
    let mut gpu = ctx
        .as_ref()
        .map(|c| GpuRenderer::new(c).expect("pipelines"));
    for background in [Background::default(), Background::Transparent] {
        let s = synthetic_settings(background);
        let a = render_cpu(&items(&forward), &view(), &s).unwrap();
        let b = render_cpu(&items(&reversed), &view(), &s).unwrap();
        assert!(a.rgba8 == b.rgba8, "{background:?}: the two orders differ");
        let (Some(ctx), Some(renderer)) = (ctx.as_ref(), gpu.as_mut()) else {
            continue;
        };
        for path in [VisibilityPath::Atomic64, VisibilityPath::TwoPass32] {
            renderer.set_force_two_pass(path == VisibilityPath::TwoPass32);
            if renderer.visibility_path() != path {
                continue;
            }
            for (label, quads, cpu) in [("forward", &forward, &a), ("reversed", &reversed, &b)] {
                let out = renderer.render(ctx, &items(quads), &view(), &s).unwrap();
                assert!(
                    out.rgba8 == cpu.rgba8 && out.visibility == cpu.visibility,
                    "{background:?} {label} {path:?}: GPU differs from CPU"
                );
                println!("{background:?} {label} {path:?}: 4096/4096 pixels identical");
            }
        }
    }
}

#[test]
fn layers_beyond_the_limit_are_counted() {
    let ctx = support::gpu_context("the GPU half");
    let mut gpu = ctx
        .as_ref()
        .map(|c| GpuRenderer::new(c).expect("pipelines"));
    let stack = |n: usize| -> Vec<Quad> {
        (0..n)
            .map(|k| {
                let c = Vec4::new(1.0, k as f32 / n as f32, 0.0, 0.3);
                solid(
                    (-0.5, -0.5),
                    (0.5, 0.5),
                    0.1 * k as f32,
                    c,
                    AlphaMode::Blend,
                )
            })
            .collect()
    };
    let s = synthetic_settings(Background::default());
    // Three see-through layers and then nothing: every sample closes at the 4th layer.
    let few = render_cpu(&items(&stack(3)), &view(), &s).unwrap();
    assert_eq!(few.unresolved_samples, 0, "3 layers fit");
    let many = render_cpu(&items(&stack(6)), &view(), &s).unwrap();
    // Every sample of the stack is still open after the 4th layer (the 5th and 6th are
    // not composited).
    let covered = few.visibility.iter().filter(|&&k| k != u64::MAX).count() as u64;
    assert!(covered > 100);
    assert_eq!(many.unresolved_samples, covered);
    if let (Some(ctx), Some(renderer)) = (ctx.as_ref(), gpu.as_mut()) {
        for quads in [stack(3), stack(6)] {
            let cpu = render_cpu(&items(&quads), &view(), &s).unwrap();
            let out = renderer.render(ctx, &items(&quads), &view(), &s).unwrap();
            assert!(out.rgba8 == cpu.rgba8, "GPU differs from CPU");
            assert_eq!(out.unresolved_samples, cpu.unresolved_samples);
        }
    }
}

/// A frame of 5 × 3 bins (320 × 192 at ssaa 2) whose bins need different numbers of peeled
/// layers: three see-through quads over an opaque backdrop on the left (4 layers), one in
/// the middle (2), six on the right (more than the limit: unresolved samples) and the
/// backdrop alone elsewhere (1). The GPU rasters and shades a further layer only in the
/// bins a layer before left a sample open; the CPU stops per sample. Both must agree on
/// every pixel, key and count.
#[test]
fn bins_needing_different_layer_counts_match_cpu() {
    let blend = |x: (f32, f32), y: (f32, f32), n: usize| -> Vec<Quad> {
        (0..n)
            .map(|k| {
                let c = Vec4::new(1.0, k as f32 / n as f32, 0.2, 0.4);
                solid((x.0, y.0), (x.1, y.1), 0.1 * k as f32, c, AlphaMode::Blend)
            })
            .collect()
    };
    let mut quads = vec![solid(
        (-3.0, -3.0),
        (3.0, 3.0),
        -0.5,
        Vec4::new(0.0, 0.0, 1.0, 1.0),
        AlphaMode::Opaque,
    )];
    quads.extend(blend((-1.5, -0.6), (-1.0, 1.0), 3));
    quads.extend(blend((-0.3, 0.2), (-0.4, 0.3), 1));
    quads.extend(blend((0.7, 1.4), (0.6, 1.2), 6));
    let s = FrameSettings {
        width: 320,
        height: 192,
        ..synthetic_settings(Background::default())
    };
    let cpu = render_cpu(&items(&quads), &view(), &s).unwrap();
    assert!(
        cpu.unresolved_samples > 100,
        "the six-quad stack runs past the limit"
    );
    let backdrop = [cpu.rgba8[0], cpu.rgba8[1], cpu.rgba8[2]];
    let see_through = cpu
        .rgba8
        .chunks_exact(4)
        .filter(|p| p[..3] != backdrop)
        .count();
    assert!(
        see_through > 1000,
        "{see_through} pixels show a see-through quad"
    );
    let Some(ctx) = support::gpu_context("the GPU half") else {
        return;
    };
    let mut renderer = GpuRenderer::new(&ctx).expect("pipelines");
    for path in [VisibilityPath::Atomic64, VisibilityPath::TwoPass32] {
        renderer.set_force_two_pass(path == VisibilityPath::TwoPass32);
        if renderer.visibility_path() != path {
            continue;
        }
        let out = renderer.render(&ctx, &items(&quads), &view(), &s).unwrap();
        let (differing, keys) = support::differences(&out, &cpu);
        assert_eq!(differing, 0, "{path:?}: pixels differing from the CPU");
        assert_eq!(keys, 0, "{path:?}: visibility differs");
        assert_eq!(out.unresolved_samples, cpu.unresolved_samples, "{path:?}");
        println!(
            "{path:?}: {} pixels identical, {} unresolved samples on both",
            cpu.rgba8.len() / 4,
            cpu.unresolved_samples
        );
    }
}

/// A 5 × 3-bin frame whose see-through quads (a stack of six, past the layer limit, and a
/// MASK quad) cover a few bins and leave the others empty, with no backdrop: the GPU's
/// first layer shades only the bins with entries, so the samples of the empty bins are
/// never visited and must still come out as closed background, over an opaque and over a
/// transparent background. Pixels, keys and the unresolved count against the CPU.
#[test]
fn peeled_frame_with_empty_bins_matches_cpu() {
    let mut quads: Vec<Quad> = (0..6)
        .map(|k| {
            let c = Vec4::new(0.9, k as f32 / 6.0, 0.3, 0.35);
            solid(
                (-0.9, -0.5),
                (-0.4, 0.1),
                0.1 * k as f32,
                c,
                AlphaMode::Blend,
            )
        })
        .collect();
    let ramp = |a: f32| Vec4::new(0.2, 0.8, 0.4, a);
    quads.push(quad(
        (0.1, 0.2),
        (0.5, 0.6),
        0.0,
        [ramp(0.0), ramp(1.0), ramp(1.0), ramp(0.0)],
        AlphaMode::Mask(0.5),
    ));
    let ctx = support::gpu_context("the GPU half");
    let mut renderer = ctx
        .as_ref()
        .map(|c| GpuRenderer::new(c).expect("pipelines"));
    for background in [Background::default(), Background::Transparent] {
        let s = FrameSettings {
            width: 320,
            height: 192,
            ..synthetic_settings(background)
        };
        let cpu = render_cpu(&items(&quads), &view(), &s).unwrap();
        let covered = cpu.visibility.iter().filter(|&&k| k != u64::MAX).count();
        let samples = cpu.visibility.len();
        assert!(
            covered > 1000 && covered < samples / 4,
            "{covered} of {samples} samples covered: most bins empty"
        );
        assert!(
            cpu.unresolved_samples > 100,
            "the stack runs past the limit"
        );
        let (Some(ctx), Some(renderer)) = (ctx.as_ref(), renderer.as_mut()) else {
            continue;
        };
        for path in [VisibilityPath::Atomic64, VisibilityPath::TwoPass32] {
            renderer.set_force_two_pass(path == VisibilityPath::TwoPass32);
            if renderer.visibility_path() != path {
                continue;
            }
            let out = renderer.render(ctx, &items(&quads), &view(), &s).unwrap();
            let (differing, keys) = support::differences(&out, &cpu);
            assert_eq!(differing, 0, "{background:?} {path:?}: pixels differ");
            assert_eq!(keys, 0, "{background:?} {path:?}: visibility differs");
            assert_eq!(
                out.unresolved_samples, cpu.unresolved_samples,
                "{background:?} {path:?}: unresolved samples"
            );
        }
    }
}

#[test]
fn transparent_background_keeps_straight_alpha() {
    let quads = vec![
        solid(
            (-0.9, -0.9),
            (-0.1, 0.9),
            0.0,
            Vec4::new(0.0, 0.0, 1.0, 1.0),
            AlphaMode::Opaque,
        ),
        solid(
            (0.1, -0.9),
            (0.9, 0.9),
            0.0,
            Vec4::new(1.0, 0.0, 0.0, 0.5),
            AlphaMode::Blend,
        ),
    ];
    let out = render_cpu(
        &items(&quads),
        &view(),
        &synthetic_settings(Background::Transparent),
    )
    .unwrap();
    assert_eq!(at(&out, 0.99, 0.99)[3], 0, "nothing: alpha 0");
    assert_eq!(
        at(&out, ndc(-0.5, 0.0), 0.0),
        [0, 0, 255, 255],
        "opaque: alpha 255"
    );
    // Half-transparent red over nothing: straight colour stays pure red, alpha one half.
    assert_eq!(at(&out, ndc(0.5, 0.0), 0.0), [255, 0, 0, 128]);
}
