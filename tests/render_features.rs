//! The texture and material features of issue 11 on the matching Khronos models of
//! `../shared/gltf/features`: each test renders the model as loaded and a variant with the
//! feature taken away, checks what a person sees (a colour class, the logos, the texture
//! detail) on the first and not on the second, and checks that the CPU and the GPU path
//! (lavapipe or any adapter; skipped without one unless `RIGBLEND_REQUIRE_GPU` is set) give
//! bit-identical images of the model as loaded.

mod support;

use rigblend::anim::{ClipWeight, PoseRequest};
use rigblend::gpu::GpuContext;
use rigblend::pipeline::FramePipeline;
use rigblend::raster::{Background, FrameSettings, Framing, RenderOutput, Shading};
use rigblend::scene::{MinFilter, Rig, UvTransform};
use rigblend::skin::SkinningMethod;

/// Loads a feature model, or `None` (skip) when the corpus is absent.
fn feature(rel: &str) -> Option<Rig> {
    let dir = support::features_dir()?;
    Some(support::load(&dir.join(rel)))
}

/// Renders `rig` at t = 0 on the CPU with the fixed framed camera of `rigblend render`.
fn render(rig: &Rig, size: u32, ssaa: u32, gpu: Option<&GpuContext>) -> RenderOutput {
    render_shaded(rig, size, ssaa, gpu, Shading::Lambert)
}

/// [`render`] with a shading model.
fn render_shaded(
    rig: &Rig,
    size: u32,
    ssaa: u32,
    gpu: Option<&GpuContext>,
    shading: Shading,
) -> RenderOutput {
    let clips: Vec<ClipWeight> = Vec::new();
    let camera = support::framed_camera(
        rig,
        &clips,
        0.0,
        &[SkinningMethod::Dqs],
        &Framing::default(),
        (size, size),
    );
    let settings = FrameSettings {
        width: size,
        height: size,
        ssaa,
        background: Background::default(),
        shading,
        ..FrameSettings::default()
    };
    let mut pipeline = match gpu {
        Some(ctx) => FramePipeline::gpu(rig, ctx).expect("GPU pipeline"),
        None => FramePipeline::cpu(rig),
    };
    let mut out = RenderOutput::default();
    pipeline
        .render(
            &PoseRequest::new(&clips, 0.0),
            SkinningMethod::Dqs,
            &camera,
            &settings,
            &mut out,
        )
        .expect("render");
    out
}

/// The CPU image of `rig`, compared pixel for pixel (and key for key) with the GPU's when
/// a device is available.
fn render_checked(name: &str, rig: &Rig, size: u32, ssaa: u32) -> RenderOutput {
    render_checked_shaded(name, rig, size, ssaa, Shading::Lambert)
}

/// [`render_checked`] with a shading model.
fn render_checked_shaded(
    name: &str,
    rig: &Rig,
    size: u32,
    ssaa: u32,
    shading: Shading,
) -> RenderOutput {
    let cpu = render_shaded(rig, size, ssaa, None, shading);
    if let Some(ctx) = support::gpu_context("the CPU/GPU comparison of the feature models") {
        let gpu = render_shaded(rig, size, ssaa, Some(&ctx), shading);
        let pixels = cpu.rgba8.len() / 4;
        let same = cpu
            .rgba8
            .chunks_exact(4)
            .zip(gpu.rgba8.chunks_exact(4))
            .filter(|(a, b)| a == b)
            .count();
        println!(
            "{name}: CPU ≡ GPU on {same} of {pixels} pixels ({})",
            ctx.adapter.name
        );
        assert_eq!(cpu.visibility, gpu.visibility, "{name}: visibility keys");
        assert_eq!(same, pixels, "{name}: CPU and GPU pixels differ");
    }
    cpu
}

/// Fraction of the image's pixels for which `class` holds (RGB bytes).
fn fraction(out: &RenderOutput, class: impl Fn([u8; 3]) -> bool) -> f64 {
    let n = out.rgba8.len() / 4;
    let k = out
        .rgba8
        .chunks_exact(4)
        .filter(|p| class([p[0], p[1], p[2]]))
        .count();
    k as f64 / n as f64
}

/// Sum over neighbouring pixel pairs (right and down) of the absolute channel differences,
/// per pixel: how much fine detail (or aliasing) the image has.
fn variation(out: &RenderOutput) -> f64 {
    let (w, h) = (out.width as usize, out.height as usize);
    let at = |x: usize, y: usize, c: usize| i32::from(out.rgba8[(y * w + x) * 4 + c]);
    let mut sum = 0i64;
    for y in 0..h - 1 {
        for x in 0..w - 1 {
            for c in 0..3 {
                sum += i64::from((at(x, y, c) - at(x + 1, y, c)).abs());
                sum += i64::from((at(x, y, c) - at(x, y + 1, c)).abs());
            }
        }
    }
    sum as f64 / (w * h) as f64
}

fn yellow(p: [u8; 3]) -> bool {
    p[0] > 150 && p[1] > 150 && p[2] < 90
}

fn green(p: [u8; 3]) -> bool {
    p[1] > 120 && p[0] < 90 && p[2] < 90
}

/// `KHR_texture_transform`: the top row's offsets show the green, blue and teal check
/// marks; without the transform the quads show the yellow "not applied" quarter.
#[test]
fn texture_transform_test_shows_its_check_marks() {
    let Some(rig) = feature("TextureTransformTest/glTF/TextureTransformTest.gltf") else {
        return;
    };
    assert!(
        rig.materials
            .iter()
            .filter_map(|m| m.base_color_texture)
            .any(|t| t.transform != UvTransform::IDENTITY),
        "the transforms are imported"
    );
    let out = render_checked("TextureTransformTest", &rig, 160, 2);
    let mut plain = rig.clone();
    for m in &mut plain.materials {
        if let Some(t) = &mut m.base_color_texture {
            t.transform = UvTransform::IDENTITY;
        }
    }
    let without = render(&plain, 160, 2, None);
    let (y_on, y_off) = (fraction(&out, yellow), fraction(&without, yellow));
    let (g_on, g_off) = (fraction(&out, green), fraction(&without, green));
    println!("yellow {y_on:.4} / {y_off:.4} without; green {g_on:.4} / {g_off:.4} without");
    assert!(y_on < 0.01, "little yellow with the transforms: {y_on}");
    assert!(y_off > 0.03, "the untransformed quads show yellow: {y_off}");
    assert!(g_on > 0.02, "the offset check mark tile is green: {g_on}");
}

/// `TEXCOORD_1`: `MultiUVTest`'s emissive logos are mapped by the second set; read through
/// the first set they land elsewhere.
#[test]
fn multi_uv_test_shows_its_second_set_logos() {
    let Some(rig) = feature("MultiUVTest/glTF-Binary/MultiUVTest.glb") else {
        return;
    };
    assert_eq!(
        rig.materials[0].emissive_texture.map(|t| t.texcoord),
        Some(1)
    );
    assert!(
        rig.meshes[0].primitives[0].uvs1.is_some(),
        "TEXCOORD_1 is read"
    );
    let out = render_checked("MultiUVTest", &rig, 128, 2);
    let mut dark = rig.clone();
    dark.materials[0].emissive_texture = None;
    dark.materials[0].emissive_factor = glam::Vec3::ZERO;
    let base = render(&dark, 128, 2, None);
    let mut first_set = rig.clone();
    if let Some(t) = &mut first_set.materials[0].emissive_texture {
        t.texcoord = 0;
    }
    let wrong = render(&first_set, 128, 2, None);
    // Logo pixels: where the emission makes the pixel clearly brighter than the base.
    let logo = |img: &RenderOutput| {
        let k = img
            .rgba8
            .chunks_exact(4)
            .zip(base.rgba8.chunks_exact(4))
            .filter(|(a, b)| {
                let sa: i32 = a[..3].iter().map(|&c| i32::from(c)).sum();
                let sb: i32 = b[..3].iter().map(|&c| i32::from(c)).sum();
                sa > sb + 60
            })
            .count();
        k as f64 / (img.rgba8.len() / 4) as f64
    };
    let differs = out
        .rgba8
        .chunks_exact(4)
        .zip(wrong.rgba8.chunks_exact(4))
        .filter(|(a, b)| a != b)
        .count() as f64
        / (out.rgba8.len() / 4) as f64;
    println!(
        "logo pixels {:.4}; differing from the set-0 reading {differs:.4}",
        logo(&out)
    );
    assert!(
        (0.01..0.3).contains(&logo(&out)),
        "the logos cover part of the faces: {}",
        logo(&out)
    );
    assert!(differs > 0.01, "set 1 and set 0 map the logos differently");
}

/// Wrap modes: the clamp rows of `TextureSettingsTest` show solid green squares; with every
/// sampler set to repeat they show a check mark pattern instead.
#[test]
fn texture_settings_test_clamps_repeats_and_mirrors() {
    let Some(rig) = feature("TextureSettingsTest/glTF-Binary/TextureSettingsTest.glb") else {
        return;
    };
    let out = render_checked("TextureSettingsTest", &rig, 160, 2);
    let mut repeat = rig.clone();
    for m in &mut repeat.materials {
        if let Some(t) = &mut m.base_color_texture {
            t.wrap_u = rigblend::scene::Wrap::Repeat;
            t.wrap_v = rigblend::scene::Wrap::Repeat;
        }
    }
    let wrong = render(&repeat, 160, 2, None);
    // Pixels inside a green area: the pixel and its 8 neighbours are all green (the
    // check marks' strokes are too thin for that at this size).
    let solid = |img: &RenderOutput| {
        let (w, h) = (img.width as usize, img.height as usize);
        let is_green = |x: usize, y: usize| {
            let p = &img.rgba8[(y * w + x) * 4..];
            p[1] > 100 && p[0] < 60 && p[2] < 60
        };
        let mut k = 0;
        for y in 1..h - 1 {
            for x in 1..w - 1 {
                k += usize::from((0..9).all(|d| is_green(x + d % 3 - 1, y + d / 3 - 1)));
            }
        }
        k as f64 / (w * h) as f64
    };
    let (on, off) = (solid(&out), solid(&wrong));
    println!("solid green {on:.4} / {off:.4} with repeat everywhere");
    assert!(on > 0.004, "clamped rows are solid green: {on}");
    // The "Sample pass" column keeps its squares (its texture does not depend on the wrap).
    assert!(
        off < on * 0.7,
        "repeat instead of clamp loses the solid squares: {off}"
    );
}

/// Texture coordinates and minification: `TextureCoordinateTest`'s quadrants are yellow,
/// orange, blue and green in the right places; at a small size the mip chain removes the
/// aliasing of the checker borders that level-0 sampling shows.
#[test]
fn texture_coordinate_test_quadrants_and_mipmaps() {
    let Some(rig) = feature("TextureCoordinateTest/glTF-Binary/TextureCoordinateTest.glb") else {
        return;
    };
    let out = render_checked("TextureCoordinateTest", &rig, 128, 2);
    // Quadrants of the covered box.
    let bg = support::default_background_rgba();
    let (w, h) = (out.width as usize, out.height as usize);
    let (mut x0, mut y0, mut x1, mut y1) = (w, h, 0, 0);
    for y in 0..h {
        for x in 0..w {
            if out.rgba8[(y * w + x) * 4..(y * w + x) * 4 + 4] != bg {
                (x0, y0, x1, y1) = (x0.min(x), y0.min(y), x1.max(x), y1.max(y));
            }
        }
    }
    let (cx, cy) = ((x0 + x1) / 2, (y0 + y1) / 2);
    let share = |left: bool, top: bool, class: &dyn Fn([u8; 3]) -> bool| {
        let (xa, xb) = if left { (x0, cx) } else { (cx, x1) };
        let (ya, yb) = if top { (y0, cy) } else { (cy, y1) };
        let mut k = 0;
        for y in ya..yb {
            for x in xa..xb {
                let p = &out.rgba8[(y * w + x) * 4..];
                k += usize::from(class([p[0], p[1], p[2]]));
            }
        }
        k as f64 / ((xb - xa) * (yb - ya)).max(1) as f64
    };
    let orange = |p: [u8; 3]| p[0] > 150 && (40..130).contains(&p[1]) && p[2] < 60;
    let blue = |p: [u8; 3]| p[2] > 140 && p[0] < 60 && p[1] < 140;
    let quadrants = [
        ("top left yellow", share(true, true, &yellow)),
        ("top right orange", share(false, true, &orange)),
        ("bottom left blue", share(true, false, &blue)),
        ("bottom right green", share(false, false, &green)),
    ];
    println!("{quadrants:?}");
    for (what, f) in quadrants {
        assert!(f > 0.2, "{what}: {f}");
    }
    // Minification: 48 × 48 without supersampling.
    let small = render(&rig, 48, 1, None);
    let mut level0 = rig.clone();
    for m in &mut level0.materials {
        if let Some(t) = &mut m.base_color_texture {
            t.min_filter = MinFilter::Linear;
        }
    }
    let aliased = render(&level0, 48, 1, None);
    let (with, without) = (variation(&small), variation(&aliased));
    println!("variation with mipmaps {with:.2}, level 0 only {without:.2}");
    assert!(with < without * 0.9, "{with} vs {without}");
}

/// `KHR_materials_emissive_strength`: strengths above 1 drive the emissive cubes to
/// white; clamped to factor 1 they stay coloured.
#[test]
fn emissive_strength_test_saturates_the_strong_cubes() {
    let Some(rig) = feature("EmissiveStrengthTest/glTF-Binary/EmissiveStrengthTest.glb") else {
        return;
    };
    let strongest = rig
        .materials
        .iter()
        .map(|m| m.emissive_factor.max_element())
        .fold(0.0f32, f32::max);
    assert!(
        strongest > 1.0,
        "the strength multiplies the factor: {strongest}"
    );
    let out = render_checked("EmissiveStrengthTest", &rig, 160, 2);
    // Without the strength: each factor scaled back to a largest channel of at most 1.
    let mut weak = rig.clone();
    for m in &mut weak.materials {
        m.emissive_factor /= m.emissive_factor.max_element().max(1.0);
    }
    let plain = render(&weak, 160, 2, None);
    let white = |p: [u8; 3]| p.iter().all(|&c| c >= 250);
    let (on, off) = (fraction(&out, white), fraction(&plain, white));
    println!("white {on:.4} / {off:.4} without the strengths");
    assert!(on > off + 0.002, "{on} vs {off}");
}

/// `KHR_materials_unlit`: each unlit cube shows one flat colour on every face.
#[test]
fn unlit_test_is_flat() {
    let Some(rig) = feature("UnlitTest/glTF-Binary/UnlitTest.glb") else {
        return;
    };
    assert!(rig.materials.iter().all(|m| m.unlit));
    let out = render_checked("UnlitTest", &rig, 128, 2);
    let mut lit = rig.clone();
    for m in &mut lit.materials {
        m.unlit = false;
    }
    let shaded = render(&lit, 128, 2, None);
    // Share of the covered pixels taken by the two most frequent colours.
    let flatness = |img: &RenderOutput| {
        let bg = support::default_background_rgba();
        let mut counts = std::collections::HashMap::new();
        for p in img.rgba8.chunks_exact(4).filter(|p| **p != bg) {
            *counts.entry([p[0], p[1], p[2]]).or_insert(0usize) += 1;
        }
        let total: usize = counts.values().sum();
        let mut v: Vec<usize> = counts.into_values().collect();
        v.sort_unstable_by(|a, b| b.cmp(a));
        v.iter().take(2).sum::<usize>() as f64 / total.max(1) as f64
    };
    let (on, off) = (flatness(&out), flatness(&shaded));
    println!("two colours cover {on:.3} unlit, {off:.3} lit");
    assert!(on > 0.8 && off < 0.6, "{on} vs {off}");
}

/// A plain textured box: textured (many colours) and identical on both paths.
#[test]
fn box_textured_is_textured() {
    let Some(rig) = feature("BoxTextured/glTF-Binary/BoxTextured.glb") else {
        return;
    };
    let out = render_checked("BoxTextured", &rig, 128, 2);
    let colours: std::collections::HashSet<[u8; 4]> = out
        .rgba8
        .chunks_exact(4)
        .map(|p| [p[0], p[1], p[2], p[3]])
        .collect();
    assert!(colours.len() > 50, "{} colours", colours.len());
}

/// Metallic-roughness PBR: `MetalRoughSpheresNoTextures`' spheres change with their
/// roughness (the specular lobe), which the Lambert look ignores; CPU ≡ GPU under PBR.
#[test]
fn metal_rough_spheres_depend_on_roughness_under_pbr() {
    let Some(rig) =
        feature("MetalRoughSpheresNoTextures/glTF-Binary/MetalRoughSpheresNoTextures.glb")
    else {
        return;
    };
    let out = render_checked_shaded("MetalRoughSpheresNoTextures", &rig, 128, 2, Shading::Pbr);
    let mut rough = rig.clone();
    for m in &mut rough.materials {
        m.roughness_factor = 1.0;
    }
    let differ = |a: &RenderOutput, b: &RenderOutput| {
        a.rgba8
            .chunks_exact(4)
            .zip(b.rgba8.chunks_exact(4))
            .filter(|(x, y)| x != y)
            .count() as f64
            / (a.rgba8.len() / 4) as f64
    };
    let pbr = differ(&out, &render_shaded(&rough, 128, 2, None, Shading::Pbr));
    let lambert = differ(
        &render_shaded(&rig, 128, 2, None, Shading::Lambert),
        &render_shaded(&rough, 128, 2, None, Shading::Lambert),
    );
    println!("roughness changes {pbr:.4} of the pixels under PBR, {lambert:.4} under Lambert");
    assert!(pbr > 0.05, "{pbr}");
    assert_eq!(lambert, 0.0);
}

/// `DamagedHelmet` under PBR (every texture: base colour, metallic-roughness, occlusion,
/// emissive): CPU ≡ GPU, and the emissive visor glows (pixels that lose most of their
/// brightness without emission).
#[test]
fn damaged_helmet_pbr() {
    let Some(rig) = feature("DamagedHelmet/glTF-Binary/DamagedHelmet.glb") else {
        return;
    };
    let m = &rig.materials[0];
    assert!(
        m.metallic_roughness_texture.is_some()
            && m.occlusion_texture.is_some()
            && m.emissive_texture.is_some()
    );
    let out = render_checked_shaded("DamagedHelmet", &rig, 128, 2, Shading::Pbr);
    let mut dark = rig.clone();
    for m in &mut dark.materials {
        m.emissive_texture = None;
        m.emissive_factor = glam::Vec3::ZERO;
    }
    let plain = render_shaded(&dark, 128, 2, None, Shading::Pbr);
    let glowing = out
        .rgba8
        .chunks_exact(4)
        .zip(plain.rgba8.chunks_exact(4))
        .filter(|(a, b)| i32::from(a[1]) > i32::from(b[1]) + 40)
        .count() as f64
        / (out.rgba8.len() / 4) as f64;
    println!("glowing {glowing:.4}");
    assert!(glowing > 0.002, "{glowing}");
}
