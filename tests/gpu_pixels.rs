//! GPU render path against the CPU render path, pixel for pixel, on synthetic scenes, the
//! sample models and the rigs in `assets/` (see `mod models`).
//!
//! Every case renders on both paths and on both GPU visibility paths (64-bit `atomicMin`
//! where the adapter has it, and the forced two-pass 32-bit fallback), reports the fraction
//! of identical pixels, the fraction of identical visibility entries and the largest channel
//! difference, and asserts visibility identical on at least 99.99% of the samples and no
//! channel off by more than 1. A failing case writes `cpu`, `gpu` and `diff` PNGs under
//! `target/gpu-pixels/` and names them.
//!
//! The regression cases of issue 10 (`mod large_triangles`) and of texture coordinates far
//! outside [0, 1] are held to identical images and visibility keys.
//!
//! Without a usable adapter the tests print why and pass, unless `RIGBLEND_REQUIRE_GPU=1`.

mod support;

use std::path::PathBuf;

use glam::{Mat4, Vec2, Vec3, Vec4};
use rigblend::gpu::{GpuContext, GpuError};
use rigblend::raster::{
    frame_raster_work, render_cpu, Background, DrawItem, FrameSettings, GpuRenderer, RasterMode,
    RenderError, RenderOutput, Vertices, View, VisibilityPath,
};
use rigblend::scene::{Filter, Image, Material, MinFilter, TextureRef, UvTransform, Wrap};

/// `perspective_rh(fov_y, aspect, near, far) * look_at_rh(eye, target, +Y)` with depth
/// range [0, 1], written out (both paths receive the same matrix; only it matters).
fn view_proj(eye: Vec3, target: Vec3, fov_y: f32, aspect: f32, near: f32, far: f32) -> Mat4 {
    let f = (target - eye).normalize();
    let s = f.cross(Vec3::Y).normalize();
    let u = s.cross(f);
    let view = Mat4::from_cols(
        Vec4::new(s.x, u.x, -f.x, 0.0),
        Vec4::new(s.y, u.y, -f.y, 0.0),
        Vec4::new(s.z, u.z, -f.z, 0.0),
        Vec4::new(-s.dot(eye), -u.dot(eye), f.dot(eye), 1.0),
    );
    let h = 1.0 / (0.5 * fov_y).tan();
    let r = far / (near - far);
    let proj = Mat4::from_cols(
        Vec4::new(h / aspect, 0.0, 0.0, 0.0),
        Vec4::new(0.0, h, 0.0, 0.0),
        Vec4::new(0.0, 0.0, r, -1.0),
        Vec4::new(0.0, 0.0, r * near, 0.0),
    );
    proj * view
}

/// A view from `eye` towards the origin with the spec's two lights turned into world space.
fn view_from(eye: Vec3, aspect: f32) -> View {
    let f = (-eye).normalize();
    let s = f.cross(Vec3::Y).normalize();
    let u = s.cross(f);
    let to_world = |c: Vec3| (s * c.x + u * c.y - f * c.z).normalize();
    View {
        view_proj: view_proj(eye, Vec3::ZERO, 0.9, aspect, 0.1, 50.0),
        light_dirs: [
            to_world(Vec3::new(0.4, 0.7, 0.6).normalize()),
            to_world(Vec3::new(-0.6, -0.2, 0.5).normalize()),
        ],
    }
}

/// Owned geometry of one draw item.
struct Mesh {
    positions: Vec<Vec3>,
    normals: Option<Vec<Vec3>>,
    uvs: Option<Vec<Vec2>>,
    colors: Option<Vec<Vec4>>,
    indices: Vec<u32>,
    material: Material,
    texture: Option<Image>,
    flip_winding: bool,
}

impl Mesh {
    fn plain(positions: Vec<Vec3>, indices: Vec<u32>) -> Self {
        Self {
            positions,
            normals: None,
            uvs: None,
            colors: None,
            indices,
            material: Material::default(),
            texture: None,
            flip_winding: false,
        }
    }

    fn item(&self) -> DrawItem<'_> {
        DrawItem {
            tangents: None,
            vertices: Vertices::Host {
                positions: &self.positions,
                normals: self.normals.as_deref(),
            },
            uvs: self.uvs.as_deref(),
            uvs1: None,
            colors: self.colors.as_deref(),
            indices: &self.indices,
            material: &self.material,
            texture: self.texture.as_ref(),
            maps: rigblend::raster::MaterialMaps::default(),
            flip_winding: self.flip_winding,
        }
    }
}

/// A UV sphere of `rings × segments` quads (two triangles each), with normals and UVs.
fn sphere(radius: f32, rings: u32, segments: u32, center: Vec3) -> Mesh {
    let mut positions = Vec::new();
    let mut normals = Vec::new();
    let mut uvs = Vec::new();
    for r in 0..=rings {
        let v = r as f32 / rings as f32;
        let theta = v * std::f32::consts::PI;
        for s in 0..=segments {
            let u = s as f32 / segments as f32;
            let phi = u * std::f32::consts::TAU;
            let n = Vec3::new(
                theta.sin() * phi.cos(),
                theta.cos(),
                theta.sin() * phi.sin(),
            );
            positions.push(center + n * radius);
            // Not unit length on purpose: the shader normalises after interpolation.
            normals.push(n * 1.7);
            uvs.push(Vec2::new(u, v));
        }
    }
    let mut indices = Vec::new();
    let row = segments + 1;
    for r in 0..rings {
        for s in 0..segments {
            let a = r * row + s;
            let b = a + row;
            // Counter-clockwise seen from outside.
            indices.extend([a, a + 1, b, b, a + 1, b + 1]);
        }
    }
    let mut mesh = Mesh::plain(positions, indices);
    mesh.normals = Some(normals);
    mesh.uvs = Some(uvs);
    mesh.material.base_color_factor = Vec4::new(0.8, 0.55, 0.3, 1.0);
    mesh
}

/// A quad in the plane z = `z`, counter-clockwise towards +z.
fn quad(min: Vec2, max: Vec2, z: f32, color: Vec4) -> Mesh {
    let mut mesh = Mesh::plain(
        vec![
            Vec3::new(min.x, min.y, z),
            Vec3::new(max.x, min.y, z),
            Vec3::new(max.x, max.y, z),
            Vec3::new(min.x, max.y, z),
        ],
        vec![0, 1, 2, 0, 2, 3],
    );
    mesh.colors = Some(vec![
        color,
        color * Vec4::new(0.5, 1.0, 1.0, 1.0),
        color * Vec4::new(1.0, 0.5, 1.0, 1.0),
        color * Vec4::new(1.0, 1.0, 0.5, 1.0),
    ]);
    mesh
}

/// A `cells × cells` grid of triangles sharing every edge (fans of 4 per cell around a
/// centre vertex, so edges run in many directions), slightly tilted.
fn shared_edge_grid(cells: u32) -> Mesh {
    let mut positions = Vec::new();
    let mut indices = Vec::new();
    let step = 2.0 / cells as f32;
    let corner = |i: u32, j: u32| (i * (cells + 1) + j) as usize;
    for i in 0..=cells {
        for j in 0..=cells {
            let x = -1.0 + j as f32 * step;
            let y = -1.0 + i as f32 * step;
            positions.push(Vec3::new(x, y, 0.15 * x));
        }
    }
    for i in 0..cells {
        for j in 0..cells {
            let c = positions.len() as u32;
            let a = positions[corner(i, j)];
            let d = positions[corner(i + 1, j + 1)];
            positions.push((a + d) * 0.5);
            let v = [
                corner(i, j) as u32,
                corner(i, j + 1) as u32,
                corner(i + 1, j + 1) as u32,
                corner(i + 1, j) as u32,
            ];
            for k in 0..4 {
                indices.extend([v[k], v[(k + 1) % 4], c]);
            }
        }
    }
    let mut mesh = Mesh::plain(positions, indices);
    mesh.material.base_color_factor = Vec4::new(0.3, 0.7, 0.9, 1.0);
    mesh
}

/// A small checkerboard-ish texture with distinct texels (sRGB bytes).
fn test_image(width: u32, height: u32) -> Image {
    let mut rgba8 = Vec::new();
    for y in 0..height {
        for x in 0..width {
            rgba8.extend([
                (x * 255 / (width - 1)) as u8,
                (y * 255 / (height - 1)) as u8,
                if (x + y) % 2 == 0 { 230 } else { 40 },
                255,
            ]);
        }
    }
    Image {
        name: Some("test".into()),
        width,
        height,
        rgba8,
        mips: Vec::new(),
    }
}

/// A textured quad facing the camera with UVs from -1.25 to 2.25 (every wrap mode shows).
fn textured_quad(wrap_u: Wrap, wrap_v: Wrap, filter: Filter) -> Mesh {
    let mut mesh = quad(Vec2::splat(-1.0), Vec2::splat(1.0), 0.0, Vec4::ONE);
    mesh.colors = None;
    mesh.uvs = Some(vec![
        Vec2::new(-1.25, 2.25),
        Vec2::new(2.25, 2.25),
        Vec2::new(2.25, -1.25),
        Vec2::new(-1.25, -1.25),
    ]);
    mesh.material.base_color_texture = Some(TextureRef {
        image: 0,
        texcoord: 0,
        wrap_u,
        wrap_v,
        filter,
        min_filter: match filter {
            Filter::Linear => MinFilter::Linear,
            Filter::Nearest => MinFilter::Nearest,
        },
        transform: UvTransform::IDENTITY,
    });
    mesh.texture = Some(test_image(5, 4));
    mesh
}

/// The comparison figures of one case.
struct Figures {
    identical_pixels: f64,
    identical_visibility: f64,
    /// Fraction of samples with the same triangle id (or both empty), depth ignored.
    identical_ids: f64,
    /// Largest depth difference where both keys name a triangle.
    max_depth_diff: u64,
    max_channel_diff: u8,
}

fn compare(cpu: &RenderOutput, gpu: &RenderOutput) -> Figures {
    assert_eq!((cpu.width, cpu.height), (gpu.width, gpu.height));
    assert_eq!(cpu.rgba8.len(), gpu.rgba8.len(), "image sizes");
    assert_eq!(
        cpu.visibility.len(),
        gpu.visibility.len(),
        "visibility sizes"
    );
    let pixels = cpu.rgba8.len() / 4;
    let same_pixels = cpu
        .rgba8
        .chunks_exact(4)
        .zip(gpu.rgba8.chunks_exact(4))
        .filter(|(a, b)| a == b)
        .count();
    let same_vis = cpu
        .visibility
        .iter()
        .zip(&gpu.visibility)
        .filter(|(a, b)| a == b)
        .count();
    let max_channel_diff = cpu
        .rgba8
        .iter()
        .zip(&gpu.rgba8)
        .map(|(a, b)| a.abs_diff(*b))
        .max()
        .unwrap_or(0);
    let same_ids = cpu
        .visibility
        .iter()
        .zip(&gpu.visibility)
        .filter(|(a, b)| (*a & 0xFFFF_FFFF) == (*b & 0xFFFF_FFFF))
        .count();
    let max_depth_diff = cpu
        .visibility
        .iter()
        .zip(&gpu.visibility)
        .filter(|(a, b)| **a != u64::MAX && **b != u64::MAX)
        .map(|(a, b)| (a >> 32).abs_diff(b >> 32))
        .max()
        .unwrap_or(0);
    Figures {
        identical_ids: same_ids as f64 / cpu.visibility.len().max(1) as f64,
        max_depth_diff,
        identical_pixels: same_pixels as f64 / pixels.max(1) as f64,
        identical_visibility: same_vis as f64 / cpu.visibility.len().max(1) as f64,
        max_channel_diff,
    }
}

fn out_dir() -> PathBuf {
    let target = std::env::var_os("CARGO_TARGET_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/target")));
    target.join("gpu-pixels")
}

/// Writes cpu, gpu and an amplified diff PNG; returns their paths for the failure message.
fn write_failure_images(case: &str, cpu: &RenderOutput, gpu: &RenderOutput) -> String {
    let dir = out_dir();
    if let Err(e) = std::fs::create_dir_all(&dir) {
        return format!("(could not create {}: {e})", dir.display());
    }
    let diff: Vec<u8> = cpu
        .rgba8
        .chunks_exact(4)
        .zip(gpu.rgba8.chunks_exact(4))
        .flat_map(|(a, b)| {
            let d = |k: usize| a[k].abs_diff(b[k]).saturating_mul(64);
            [
                d(0),
                d(1),
                d(2).max(a[3].abs_diff(b[3]).saturating_mul(64)),
                255,
            ]
        })
        .collect();
    let mut names = Vec::new();
    for (suffix, rgba) in [("cpu", &cpu.rgba8), ("gpu", &gpu.rgba8), ("diff", &diff)] {
        let path = dir.join(format!("{case}-{suffix}.png"));
        match image::save_buffer(&path, rgba, cpu.width, cpu.height, image::ColorType::Rgba8) {
            Ok(()) => names.push(path.display().to_string()),
            Err(e) => names.push(format!("({} not written: {e})", path.display())),
        }
    }
    names.join(", ")
}

/// Renders `meshes` on the CPU and on every GPU visibility path at ssaa 1 and 2 and checks
/// the figures.
fn check_case(
    ctx: &GpuContext,
    renderer: &mut GpuRenderer,
    case: &str,
    meshes: &[Mesh],
    eye: Vec3,
    background: Background,
) {
    for ssaa in [1, 2] {
        let settings = FrameSettings {
            width: 96,
            height: 72,
            ssaa,
            background,
            ..FrameSettings::default()
        };
        let view = view_from(eye, 96.0 / 72.0);
        check_frame(
            ctx,
            renderer,
            &format!("{case}-ssaa{ssaa}"),
            meshes,
            &view,
            &settings,
        );
    }
}

/// One frame on the CPU and on every GPU visibility path: prints the figures, asserts the
/// thresholds (writing PNGs on failure) and that the GPU paths agree with each other exactly.
fn check_frame(
    ctx: &GpuContext,
    renderer: &mut GpuRenderer,
    case: &str,
    meshes: &[Mesh],
    view: &View,
    settings: &FrameSettings,
) {
    let items: Vec<DrawItem> = meshes.iter().map(Mesh::item).collect();
    let gpu_items: Vec<DrawItem> = items.clone();
    let covered = check_items(
        ctx,
        renderer,
        case,
        &items,
        &gpu_items,
        (view, settings),
        Keys::Exact,
    );
    assert!(
        covered > 0,
        "{case}: the scene covers nothing, so it tests nothing"
    );
}

/// How strictly the visibility buffers must agree.
#[derive(Clone, Copy, PartialEq)]
enum Keys {
    /// Whole keys (depth and id): both paths received the same vertices.
    Exact,
    /// Triangle ids only: the GPU side drew GPU-skinned vertices, whose f32 rounding moves
    /// the 24-bit depth by a few units without changing what is visible.
    Ids,
}

/// [`check_frame`] on prepared items (the GPU items may draw GPU-skinned buffers); returns
/// the number of covered samples.
fn check_items(
    ctx: &GpuContext,
    renderer: &mut GpuRenderer,
    case: &str,
    items: &[DrawItem],
    gpu_items: &[DrawItem],
    (view, settings): (&View, &FrameSettings),
    keys: Keys,
) -> usize {
    let cpu = render_cpu(items, view, settings).expect("CPU render");
    let mut paths = vec![VisibilityPath::TwoPass32];
    renderer.set_force_two_pass(false);
    if renderer.visibility_path() == VisibilityPath::Atomic64 {
        paths.insert(0, VisibilityPath::Atomic64);
    } else {
        eprintln!("{case}: the adapter has no 64-bit atomics; only the two-pass path runs");
    }
    let mut first_gpu: Option<RenderOutput> = None;
    for path in paths {
        renderer.set_force_two_pass(path == VisibilityPath::TwoPass32);
        assert_eq!(renderer.visibility_path(), path);
        let gpu = renderer
            .render(ctx, gpu_items, view, settings)
            .expect("GPU render");
        let f = compare(&cpu, &gpu);
        let label = format!("{case}-{path:?}");
        let covered = cpu.visibility.iter().filter(|&&k| k != u64::MAX).count();
        eprintln!(
            "{label}: identical pixels {:.4}%, identical visibility {:.4}% (ids {:.4}%, largest depth difference {}; {covered} covered samples), largest channel difference {}",
            100.0 * f.identical_pixels,
            100.0 * f.identical_visibility,
            100.0 * f.identical_ids,
            f.max_depth_diff,
            f.max_channel_diff
        );
        let agreeing = match keys {
            Keys::Exact => f.identical_visibility,
            Keys::Ids => f.identical_ids,
        };
        if agreeing < 0.9999 || f.max_channel_diff > 1 {
            let files = write_failure_images(&label, &cpu, &gpu);
            panic!(
                "{label}: visibility ({}) identical on {:.4}% (need 99.99%), largest channel difference {} (allowed 1); images: {files}",
                if keys == Keys::Exact { "whole keys" } else { "triangle ids" },
                100.0 * agreeing,
                f.max_channel_diff
            );
        }
        if let Some(first) = &first_gpu {
            assert!(
                first == &gpu,
                "{label}: the two GPU visibility paths disagree"
            );
        } else {
            first_gpu = Some(gpu);
        }
    }
    renderer.set_force_two_pass(false);
    cpu.visibility.iter().filter(|&&k| k != u64::MAX).count()
}

/// Prints the figures and fails (writing cpu, gpu and diff PNGs) unless the two frames
/// have identical images and identical visibility keys.
fn assert_identical(label: &str, cpu: &RenderOutput, gpu: &RenderOutput) {
    let (pixels, keys) = support::differences(cpu, gpu);
    let covered = cpu.visibility.iter().filter(|&&k| k != u64::MAX).count();
    eprintln!(
        "{label}: {pixels} of {} pixels and {keys} of {} visibility keys differ ({covered} covered samples)",
        cpu.rgba8.len() / 4,
        cpu.visibility.len()
    );
    if pixels != 0 || keys != 0 {
        let files = write_failure_images(label, cpu, gpu);
        panic!("{label}: {pixels} pixels and {keys} visibility keys differ; images: {files}");
    }
}

/// One frame on the CPU and on every GPU visibility path, each held to identical
/// output; returns the number of covered samples.
fn assert_identical_on_every_path(
    ctx: &GpuContext,
    renderer: &mut GpuRenderer,
    case: &str,
    items: &[DrawItem],
    view: &View,
    settings: &FrameSettings,
) -> usize {
    let cpu = render_cpu(items, view, settings).expect("CPU render");
    renderer.set_force_two_pass(false);
    let mut paths = vec![VisibilityPath::TwoPass32];
    if renderer.visibility_path() == VisibilityPath::Atomic64 {
        paths.insert(0, VisibilityPath::Atomic64);
    } else {
        eprintln!("{case}: the adapter has no 64-bit atomics; only the two-pass path runs");
    }
    for path in paths {
        renderer.set_force_two_pass(path == VisibilityPath::TwoPass32);
        assert_eq!(renderer.visibility_path(), path);
        let gpu = renderer
            .render(ctx, items, view, settings)
            .expect("GPU render");
        assert_identical(&format!("{case}-{path:?}"), &cpu, &gpu);
    }
    renderer.set_force_two_pass(false);
    cpu.visibility.iter().filter(|&&k| k != u64::MAX).count()
}

fn opaque() -> Background {
    Background::Opaque(Vec4::new(0.05, 0.1, 0.2, 1.0))
}

/// A frame of `width × height` pixels at `ssaa` on the opaque test background.
fn opaque_frame(width: u32, height: u32, ssaa: u32) -> FrameSettings {
    FrameSettings {
        width,
        height,
        ssaa,
        background: opaque(),
        ..FrameSettings::default()
    }
}

/// A view whose clip space is the vertices' own coordinates, `z` flipped (so `z < 0` is
/// in front), lit from the viewer and from above.
fn clip_space_view() -> View {
    View {
        view_proj: Mat4::from_cols(Vec4::X, Vec4::Y, -Vec4::Z, Vec4::W),
        light_dirs: [Vec3::Z, Vec3::Y],
    }
}

/// UVs so far outside [0, 1] that `floor(u * w)` leaves i32, and non-finite UVs: the texel
/// index conversion saturates (NaN to 0) on both paths. Before the shader spelled the
/// conversion out, llvmpipe gave -2^31 for 2^31 and above and for NaN, so nearest sampling
/// picked another texel than the CPU (found by `tests/gpu_differential.rs`).
#[test]
fn huge_and_non_finite_uvs_match_cpu_exactly() {
    let Some(ctx) = support::gpu_context("GPU pixel tests") else {
        return;
    };
    let mut renderer = GpuRenderer::new(&ctx).expect("pipelines");
    let view = View {
        view_proj: Mat4::IDENTITY,
        light_dirs: [Vec3::Z, Vec3::new(0.0, 0.6, 0.8)],
    };
    let settings = FrameSettings {
        width: 32,
        height: 32,
        ssaa: 2,
        background: Background::Transparent,
        ..FrameSettings::default()
    };
    // Non-finite coordinates are refused by the shared validation, identically.
    for u in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
        let mut mesh = textured_quad(Wrap::Repeat, Wrap::Repeat, Filter::Nearest);
        mesh.texture = Some(test_image(3, 2));
        for uv in mesh.uvs.as_mut().expect("textured quad UVs") {
            *uv = Vec2::new(u, 0.3);
        }
        let cpu = render_cpu(&[mesh.item()], &view, &settings).expect_err("CPU refuses");
        let gpu = renderer
            .render(&ctx, &[mesh.item()], &view, &settings)
            .expect_err("GPU refuses");
        assert_eq!(cpu.to_string(), gpu.to_string(), "u = {u}");
    }
    let values = [1.0, 7.1e8, 1e9, 1e10, 1e12, -1e10, 1e30, -1e30];
    for u in values {
        for filter in [Filter::Nearest, Filter::Linear] {
            for wrap in [Wrap::Repeat, Wrap::MirroredRepeat, Wrap::ClampToEdge] {
                let mut mesh = textured_quad(wrap, Wrap::Repeat, filter);
                mesh.texture = Some(test_image(3, 2));
                for uv in mesh.uvs.as_mut().expect("textured quad UVs") {
                    *uv = Vec2::new(u, 0.3);
                }
                let case = format!("uv-{u:e}-{filter:?}-{wrap:?}");
                let covered = assert_identical_on_every_path(
                    &ctx,
                    &mut renderer,
                    &case,
                    &[mesh.item()],
                    &view,
                    &settings,
                );
                assert!(covered > 0, "{case}: nothing covered");
            }
        }
    }
}

#[test]
fn sphere_matches_cpu() {
    let Some(ctx) = support::gpu_context("GPU pixel tests") else {
        return;
    };
    let mut renderer = GpuRenderer::new(&ctx).expect("pipelines");
    let meshes = [sphere(1.0, 24, 40, Vec3::ZERO)];
    check_case(
        &ctx,
        &mut renderer,
        "sphere",
        &meshes,
        Vec3::new(0.7, 0.9, 3.2),
        opaque(),
    );
}

#[test]
fn overlapping_and_intersecting_quads_match_cpu() {
    let Some(ctx) = support::gpu_context("GPU pixel tests") else {
        return;
    };
    let mut renderer = GpuRenderer::new(&ctx).expect("pipelines");
    let mut tilted = quad(
        Vec2::new(-0.9, -0.6),
        Vec2::new(0.9, 0.6),
        0.0,
        Vec4::new(0.2, 0.9, 0.3, 1.0),
    );
    for p in &mut tilted.positions {
        p.z = 0.4 * p.x;
    }
    let meshes = [
        quad(
            Vec2::new(-1.0, -1.0),
            Vec2::new(0.5, 0.5),
            0.0,
            Vec4::new(0.9, 0.2, 0.2, 1.0),
        ),
        quad(
            Vec2::new(-0.5, -0.5),
            Vec2::new(1.0, 1.0),
            0.3,
            Vec4::new(0.2, 0.3, 0.9, 1.0),
        ),
        tilted,
        // The same quad twice at the same depth: the lower triangle id must win everywhere.
        quad(
            Vec2::new(-0.2, -1.1),
            Vec2::new(0.2, -0.7),
            0.5,
            Vec4::new(1.0, 1.0, 0.1, 1.0),
        ),
        quad(
            Vec2::new(-0.2, -1.1),
            Vec2::new(0.2, -0.7),
            0.5,
            Vec4::new(0.1, 1.0, 1.0, 1.0),
        ),
    ];
    check_case(
        &ctx,
        &mut renderer,
        "quads",
        &meshes,
        Vec3::new(0.3, 0.4, 3.0),
        opaque(),
    );
}

#[test]
fn shared_edges_match_cpu() {
    let Some(ctx) = support::gpu_context("GPU pixel tests") else {
        return;
    };
    let mut renderer = GpuRenderer::new(&ctx).expect("pipelines");
    let meshes = [shared_edge_grid(9)];
    check_case(
        &ctx,
        &mut renderer,
        "grid",
        &meshes,
        Vec3::new(0.2, 0.1, 2.6),
        Background::Transparent,
    );
}

/// Vertices exactly on sample centres (identity view-projection, a power-of-two grid), so
/// edges in every direction pass through sample centres: the top-left rule decides them.
fn centred_fan_grid(sample_side: u32, cells: u32, step: u32) -> Mesh {
    let ndc = |sample: u32| (2 * sample + 1) as f32 / sample_side as f32 - 1.0;
    let mut grid = shared_edge_grid(cells);
    let origin = sample_side / 2 - cells * step / 2;
    let side = cells + 1;
    for (k, p) in grid.positions.iter_mut().enumerate() {
        let k = k as u32;
        let (i, j) = if k < side * side {
            (k / side, k % side)
        } else {
            // Cell centres: keep them on a sample centre too (step is even).
            let c = k - side * side;
            (c / cells, c % cells)
        };
        let half = if k < side * side { 0 } else { step / 2 };
        let x = origin + j * step + half;
        let y = origin + i * step + half;
        *p = Vec3::new(ndc(x), -ndc(y), 0.25 + 0.01 * (i + j) as f32);
    }
    grid
}

#[test]
fn exact_sample_centre_ties_match_cpu() {
    let Some(ctx) = support::gpu_context("GPU pixel tests") else {
        return;
    };
    let mut renderer = GpuRenderer::new(&ctx).expect("pipelines");
    let view = View {
        view_proj: Mat4::IDENTITY,
        light_dirs: [Vec3::Z, Vec3::new(0.0, 0.6, 0.8)],
    };
    for ssaa in [1, 2] {
        let settings = FrameSettings {
            width: 64,
            height: 64,
            ssaa,
            background: Background::Transparent,
            ..FrameSettings::default()
        };
        let mut front = centred_fan_grid(64 * ssaa, 6, 8 * ssaa);
        front.material.double_sided = true;
        check_frame(
            &ctx,
            &mut renderer,
            &format!("ties-ssaa{ssaa}"),
            &[front],
            &view,
            &settings,
        );
    }
}

#[test]
fn textured_quads_match_cpu_for_each_wrap_mode() {
    let Some(ctx) = support::gpu_context("GPU pixel tests") else {
        return;
    };
    let mut renderer = GpuRenderer::new(&ctx).expect("pipelines");
    for (wrap, name) in [
        (Wrap::Repeat, "repeat"),
        (Wrap::MirroredRepeat, "mirrored"),
        (Wrap::ClampToEdge, "clamp"),
    ] {
        for (filter, fname) in [(Filter::Linear, "linear"), (Filter::Nearest, "nearest")] {
            let meshes = [textured_quad(wrap, wrap, filter)];
            let case = format!("texture-{name}-{fname}");
            check_case(
                &ctx,
                &mut renderer,
                &case,
                &meshes,
                Vec3::new(0.4, -0.3, 2.8),
                opaque(),
            );
        }
    }
    // Mixed axes and a vertex-coloured texture.
    let mut mixed = textured_quad(Wrap::MirroredRepeat, Wrap::ClampToEdge, Filter::Linear);
    mixed.colors = Some(vec![
        Vec4::ONE,
        Vec4::new(1.0, 0.4, 0.4, 1.0),
        Vec4::ONE,
        Vec4::new(0.4, 0.4, 1.0, 1.0),
    ]);
    check_case(
        &ctx,
        &mut renderer,
        "texture-mixed",
        &[mixed],
        Vec3::new(-0.2, 0.5, 2.5),
        Background::Transparent,
    );
}

#[test]
fn double_sided_and_flipped_winding_match_cpu() {
    let Some(ctx) = support::gpu_context("GPU pixel tests") else {
        return;
    };
    let mut renderer = GpuRenderer::new(&ctx).expect("pipelines");
    // Seen from behind (eye at -z): single-sided quads are culled, double-sided ones show
    // their back face with the flipped normal; flip_winding makes the back the front.
    let mut double = quad(
        Vec2::new(-1.0, -1.0),
        Vec2::new(0.0, 1.0),
        0.0,
        Vec4::new(0.9, 0.5, 0.2, 1.0),
    );
    double.material.double_sided = true;
    let culled = quad(Vec2::new(0.0, -1.0), Vec2::new(1.0, 0.0), 0.0, Vec4::ONE);
    let mut flipped = quad(
        Vec2::new(0.0, 0.0),
        Vec2::new(1.0, 1.0),
        0.0,
        Vec4::new(0.3, 0.9, 0.5, 1.0),
    );
    flipped.flip_winding = true;
    let mut open_sphere = sphere(0.5, 10, 16, Vec3::new(0.0, 0.0, 0.8));
    open_sphere.indices.truncate(open_sphere.indices.len() / 2);
    open_sphere.material.double_sided = true;
    let meshes = [double, culled, flipped, open_sphere];
    check_case(
        &ctx,
        &mut renderer,
        "double-sided",
        &meshes,
        Vec3::new(0.5, 0.6, -3.0),
        opaque(),
    );
}

#[test]
fn buffers_are_reused_across_frame_sizes() {
    let Some(ctx) = support::gpu_context("GPU pixel tests") else {
        return;
    };
    let mut renderer = GpuRenderer::new(&ctx).expect("pipelines");
    let big = [sphere(1.0, 16, 24, Vec3::ZERO), shared_edge_grid(4)];
    let small = [quad(Vec2::splat(-0.5), Vec2::splat(0.5), 0.0, Vec4::ONE)];
    let big_items: Vec<DrawItem> = big.iter().map(Mesh::item).collect();
    let small_items: Vec<DrawItem> = small.iter().map(Mesh::item).collect();
    let view = view_from(Vec3::new(0.0, 0.0, 3.0), 1.0);
    let large = opaque_frame(64, 64, 2);
    let tiny = FrameSettings {
        width: 8,
        height: 8,
        ssaa: 1,
        background: Background::Transparent,
        ..FrameSettings::default()
    };
    let first = renderer
        .render(&ctx, &big_items, &view, &large)
        .expect("big frame");
    let small_out = renderer
        .render(&ctx, &small_items, &view, &tiny)
        .expect("small frame");
    assert_eq!(small_out.rgba8.len(), 8 * 8 * 4);
    assert_eq!(small_out.visibility.len(), 8 * 8);
    let small_cpu = render_cpu(&[small[0].item()], &view, &tiny).expect("CPU small");
    assert_eq!(
        small_out.visibility, small_cpu.visibility,
        "a smaller frame after a bigger one"
    );
    let again = renderer
        .render(&ctx, &big_items, &view, &large)
        .expect("big frame again");
    assert!(
        first == again,
        "the same frame twice must give the same output"
    );
}

#[test]
fn invalid_input_is_an_error_not_a_panic() {
    let Some(ctx) = support::gpu_context("GPU pixel tests") else {
        return;
    };
    let mut renderer = GpuRenderer::new(&ctx).expect("pipelines");
    let view = view_from(Vec3::new(0.0, 0.0, 3.0), 1.0);
    let settings = opaque_frame(8, 8, 1);
    let mut bad = quad(Vec2::splat(-0.5), Vec2::splat(0.5), 0.0, Vec4::ONE);
    bad.indices[4] = 9;
    let err = renderer
        .render(&ctx, &[bad.item()], &view, &settings)
        .expect_err("index out of range");
    assert!(matches!(err, GpuError::Input(_)), "got {err}");
    let mut short = quad(Vec2::splat(-0.5), Vec2::splat(0.5), 0.0, Vec4::ONE);
    short.indices.pop();
    let err = renderer
        .render(&ctx, &[short.item()], &view, &settings)
        .expect_err("index count");
    assert!(matches!(err, GpuError::Input(_)), "got {err}");
    let zero = FrameSettings {
        width: 0,
        ..settings
    };
    let err = renderer
        .render(&ctx, &[], &view, &zero)
        .expect_err("empty frame");
    assert!(matches!(err, GpuError::Input(_)), "got {err}");
    // An undersized skinned buffer is refused before any GPU copy.
    let buffer = ctx.device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("too small"),
        size: 64,
        usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
        mapped_at_creation: false,
    });
    let good = quad(Vec2::splat(-0.5), Vec2::splat(0.5), 0.0, Vec4::ONE);
    let mut item = good.item();
    item.vertices = Vertices::Device {
        buffer: &buffer,
        vertex_count: 4,
        has_normals: false,
    };
    let err = renderer
        .render(&ctx, &[item], &view, &settings)
        .expect_err("small buffer");
    assert!(matches!(err, GpuError::OverLimit { .. }), "got {err}");
    // The renderer still works afterwards.
    renderer
        .render(&ctx, &[good.item()], &view, &settings)
        .expect("a valid frame after errors");
}

/// `mesh`'s vertices in a GPU buffer in the GPU skinner's layout (position with w = 1,
/// normal or zero with w = 0), as a skinning pass leaves them.
fn device_vertices(ctx: &GpuContext, mesh: &Mesh) -> wgpu::Buffer {
    let words: Vec<f32> = mesh
        .positions
        .iter()
        .enumerate()
        .flat_map(|(i, p)| {
            let n = mesh.normals.as_ref().map_or(Vec3::ZERO, |n| n[i]);
            [p.x, p.y, p.z, 1.0, n.x, n.y, n.z, 0.0]
        })
        .collect();
    let buffer = ctx.device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("skinned vertices"),
        size: (words.len() * 4) as u64,
        usage: wgpu::BufferUsages::STORAGE
            | wgpu::BufferUsages::VERTEX
            | wgpu::BufferUsages::COPY_SRC
            | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    });
    ctx.queue
        .write_buffer(&buffer, 0, bytemuck::cast_slice(&words));
    buffer
}

/// `mesh`'s draw item drawn from `buffer` (see [`device_vertices`]) instead of the host.
fn on_device<'a>(mesh: &'a Mesh, buffer: &'a wgpu::Buffer) -> DrawItem<'a> {
    let mut item = mesh.item();
    item.vertices = Vertices::Device {
        buffer,
        vertex_count: mesh.positions.len() as u32,
        has_normals: mesh.normals.is_some(),
    };
    item
}

#[test]
fn skinned_buffer_items_render_like_host_items() {
    let Some(ctx) = support::gpu_context("GPU pixel tests") else {
        return;
    };
    let mut renderer = GpuRenderer::new(&ctx).expect("pipelines");
    let mesh = sphere(1.0, 12, 20, Vec3::ZERO);
    let buffer = device_vertices(&ctx, &mesh);
    let host = mesh.item();
    let skinned = on_device(&mesh, &buffer);
    // A host item before the skinned one, so the copy lands at a non-zero vertex offset.
    let other = quad(Vec2::new(-2.0, -2.0), Vec2::new(-1.0, -1.0), 0.0, Vec4::ONE);
    let view = view_from(Vec3::new(0.5, 0.5, 3.0), 1.0);
    let settings = opaque_frame(48, 48, 2);
    let a = renderer
        .render(&ctx, &[other.item(), host], &view, &settings)
        .expect("host");
    let b = renderer
        .render(&ctx, &[other.item(), skinned], &view, &settings)
        .expect("skinned");
    assert!(a.visibility.iter().any(|&k| k != u64::MAX));
    assert!(
        a == b,
        "a skinned-buffer item renders exactly as the same host item"
    );
}

/// Issue 10, near-plane clipping: a camera inside a closed box sees its walls everywhere.
/// The walls are two triangles each, so most visible triangles have a vertex behind the eye
/// and are drawn only as their near-plane pieces (spec: near-plane clipping); without the
/// clip they were dropped whole and most of the frame stayed empty. Both paths, both GPU
/// visibility paths, identical images and keys, at several sizes and view directions.
#[test]
fn camera_inside_a_box_sees_its_walls() {
    let Some(ctx) = support::gpu_context("GPU pixel tests") else {
        return;
    };
    let mut renderer = GpuRenderer::new(&ctx).expect("pipelines");
    let corners = |axis: usize, side: f32| {
        // The four corners of the face `x[axis] = side` of the cube [-1, 1]^3.
        let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
        [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)].map(|(a, b)| {
            let mut p = [0.0; 3];
            p[axis] = side;
            p[u] = a;
            p[v] = b;
            Vec3::from_array(p)
        })
    };
    let colours = [
        Vec4::new(0.9, 0.2, 0.2, 1.0),
        Vec4::new(0.2, 0.9, 0.2, 1.0),
        Vec4::new(0.2, 0.2, 0.9, 1.0),
        Vec4::new(0.9, 0.9, 0.2, 1.0),
        Vec4::new(0.2, 0.9, 0.9, 1.0),
        Vec4::new(0.9, 0.2, 0.9, 1.0),
    ];
    let mut walls = Mesh::plain(Vec::new(), Vec::new());
    let mut colors = Vec::new();
    for (face, colour) in colours.iter().enumerate() {
        let base = walls.positions.len() as u32;
        walls
            .positions
            .extend(corners(face % 3, if face < 3 { -1.0 } else { 1.0 }));
        colors.extend([*colour; 4]);
        walls.indices.extend([0, 1, 2, 0, 2, 3].map(|k| base + k));
    }
    walls.colors = Some(colors);
    walls.material.double_sided = true;
    let eye = Vec3::new(0.1, -0.2, 0.3);
    let mut cases = 0;
    for (target, fov, (width, height)) in [
        (Vec3::new(1.0, 0.4, -0.7), 1.6, (64, 48)),
        (Vec3::new(-0.3, -1.0, 0.2), 2.4, (37, 90)),
        (Vec3::new(1.0, 1.0, 1.0), 0.6, (96, 96)),
    ] {
        let aspect = width as f32 / height as f32;
        let view = View {
            view_proj: view_proj(eye, target, fov, aspect, 0.05, 10.0),
            light_dirs: [Vec3::new(0.3, 0.8, 0.5).normalize(), Vec3::NEG_Y],
        };
        for ssaa in [1, 2] {
            let settings = opaque_frame(width, height, ssaa);
            let items = [walls.item()];
            let case = format!("inside-box-{width}x{height}-ssaa{ssaa}-fov{fov}");
            let covered = assert_identical_on_every_path(
                &ctx,
                &mut renderer,
                &case,
                &items,
                &view,
                &settings,
            );
            // The frame had vertices behind the near plane: setup ran with the clip.
            assert_eq!(renderer.last_setup_clipped(), Some(true), "{case}");
            let samples = (settings.sample_width() * settings.sample_height()) as usize;
            assert_eq!(covered, samples, "{case}: a wall behind every sample");
            let cpu = render_cpu(&items, &view, &settings).expect("CPU render");
            let mut ids: Vec<u64> = cpu.visibility.iter().map(|k| k & 0xFFFF_FFFF).collect();
            ids.sort_unstable();
            ids.dedup();
            assert!(ids.len() >= 3, "{case}: walls seen {ids:?}");
            // Seen through the near-plane clip: a visible triangle has a vertex behind.
            let behind = |id: u64| {
                walls.indices[3 * id as usize..3 * id as usize + 3]
                    .iter()
                    .any(|&v| (view.view_proj * walls.positions[v as usize].extend(1.0)).z < 0.0)
            };
            assert!(ids.iter().any(|&id| behind(id)), "{case}: nothing clipped");
            cases += 1;
        }
    }
    assert_eq!(cases, 6);
    // The same box seen from outside: no vertex behind the near plane, so setup runs the
    // variant compiled without the clip, and the frame is still the CPU's.
    let (width, height) = (80, 60);
    let view = View {
        view_proj: view_proj(
            Vec3::new(2.5, 1.9, 3.7),
            Vec3::ZERO,
            0.9,
            width as f32 / height as f32,
            0.05,
            10.0,
        ),
        light_dirs: [Vec3::new(0.3, 0.8, 0.5).normalize(), Vec3::NEG_Y],
    };
    let settings = opaque_frame(width, height, 2);
    let covered = assert_identical_on_every_path(
        &ctx,
        &mut renderer,
        "outside-box",
        &[walls.item()],
        &view,
        &settings,
    );
    assert!(covered > 0, "outside-box: the box is on screen");
    assert_eq!(renderer.last_setup_clipped(), Some(false), "outside-box");
}

/// The visibility and image of one frame on both GPU visibility paths (the two-pass
/// fallback only where the adapter lacks 64-bit atomics), or the first error.
fn render_every_path(
    ctx: &GpuContext,
    renderer: &mut GpuRenderer,
    items: &[DrawItem],
    view: &View,
    settings: &FrameSettings,
) -> Vec<Result<RenderOutput, GpuError>> {
    renderer.set_force_two_pass(false);
    let mut forced = vec![true];
    if renderer.visibility_path() == VisibilityPath::Atomic64 {
        forced.insert(0, false);
    }
    let outputs = forced
        .into_iter()
        .map(|force| {
            renderer.set_force_two_pass(force);
            renderer.render(ctx, items, view, settings)
        })
        .collect();
    renderer.set_force_two_pass(false);
    outputs
}

/// Issue 14: the raster budget (`RenderLimits::max_raster_work`) holds for GPU-skinned
/// vertices, which the host cannot count before the frame: the GPU sums the work with the
/// host's rules (the exact `frame_raster_work` of the same vertices on the host), the raster
/// passes skip an over-budget frame, and the render ends with `RenderError::RasterWork`.
/// A frame at its budget renders exactly as the same host frame and the CPU.
#[test]
fn raster_budget_holds_for_gpu_skinned_vertices() {
    let Some(ctx) = support::gpu_context("GPU pixel tests") else {
        return;
    };
    let mut renderer = GpuRenderer::new(&ctx).expect("pipelines");
    let view = view_from(Vec3::new(0.3, 0.4, 3.0), 1.0);
    let mut settings = opaque_frame(40, 40, 2);
    // An ordinary frame: exactly at its budget it renders as the host frame and the CPU;
    // one sample less and it is refused with the exact work.
    let mesh = sphere(1.0, 12, 20, Vec3::ZERO);
    let buffer = device_vertices(&ctx, &mesh);
    let work = frame_raster_work(&[mesh.item()], &view, &settings, u64::MAX);
    assert!(work > 0);
    settings.limits.max_raster_work = work;
    let cpu = render_cpu(&[mesh.item()], &view, &settings).expect("CPU at its budget");
    let skinned = [on_device(&mesh, &buffer)];
    for gpu in render_every_path(&ctx, &mut renderer, &skinned, &view, &settings) {
        assert_identical(
            "skinned sphere at its budget",
            &cpu,
            &gpu.expect("at budget"),
        );
    }
    settings.limits.max_raster_work = work - 1;
    for result in render_every_path(&ctx, &mut renderer, &skinned, &view, &settings) {
        let err = result.expect_err("one sample over budget");
        assert!(
            matches!(
                err,
                GpuError::Input(RenderError::RasterWork { work: w, max })
                    if w == work && max == work - 1
            ),
            "{err}"
        );
    }
    // A hostile frame: 1,100 screen-covering triangles at 2048 x 2048 (4.6e9 samples, more
    // than 2^32, so the counter's high word counts too), refused without rastering them.
    let big = quad(Vec2::splat(-5.0), Vec2::splat(5.0), 0.0, Vec4::ONE);
    let mut layers = Mesh::plain(big.positions.clone(), big.indices.repeat(550));
    layers.material.double_sided = true;
    let layers_buffer = device_vertices(&ctx, &layers);
    let hostile = FrameSettings {
        width: 2048,
        height: 2048,
        ssaa: 1,
        ..settings
    };
    let total = frame_raster_work(&[layers.item()], &view, &hostile, u64::MAX);
    assert_eq!(total, 1100 * 2048 * 2048, "every triangle covers the frame");
    let mut limits = hostile.limits;
    for max in [total - 1, 1 << 30] {
        limits.max_raster_work = max;
        let frame = FrameSettings { limits, ..hostile };
        let started = std::time::Instant::now();
        let items = [on_device(&layers, &layers_buffer)];
        for result in render_every_path(&ctx, &mut renderer, &items, &view, &frame) {
            let err = result.expect_err("over budget");
            assert!(
                matches!(
                    err,
                    GpuError::Input(RenderError::RasterWork { work: w, max: m })
                        if w == total && m == max
                ),
                "{err}"
            );
            assert!(err.to_string().contains("max_raster_work"), "{err}");
        }
        eprintln!(
            "hostile skinned frame (work {total}, max {max}): refused in {:?}",
            started.elapsed()
        );
    }
    // The same renderer renders the next ordinary frame as before.
    settings.limits.max_raster_work = work;
    let gpu = renderer
        .render(&ctx, &skinned, &view, &settings)
        .expect("after refusals");
    assert_identical("skinned sphere after refusals", &cpu, &gpu);
}

/// The models: every skinned or animated model of `../shared/gltf/samples` (its first clip)
/// and every rig in `assets/` (each of its clips), posed by the CPU (`skin::ScenePoser`) for
/// the CPU renderer and by `gpu::GpuSkinner` for the GPU renderer (its output buffers are
/// drawn directly), at three times, with DQS and LBS, at ssaa 1 and 2, on both GPU
/// visibility paths.
///
/// GPU-skinned runs are held to whole visibility keys where the skinning is bit-identical
/// to the CPU's (llvmpipe, see `tests/gpu_skin.rs`); on other adapters the skinned vertices
/// may differ in the last bit, which moves the 24-bit depth of some keys, so there only
/// the triangle ids are held to 99.99%.
mod models {
    use super::*;
    use rigblend::anim::{ClipWeight, Evaluator, PoseRequest};
    use rigblend::raster::{draw_items, Aabb, Camera, Framing};
    use rigblend::scene::{Rig, Topology};
    use rigblend::skin::GpuSkinner;
    use rigblend::skin::{PosedPrimitive, ScenePoser, SkinningMethod};
    use std::path::Path;

    /// GPU items in the CPU poser's order, each drawing the skinner's buffer for the same
    /// (node, mesh, primitive); materials and attributes as `raster::draw_items`.
    fn gpu_items<'a>(
        rig: &'a Rig,
        posed: &'a [PosedPrimitive],
        skinner: &'a GpuSkinner,
    ) -> Vec<DrawItem<'a>> {
        assert_eq!(
            posed.len(),
            skinner.outputs().len(),
            "poser and skinner instances"
        );
        posed
            .iter()
            .zip(skinner.outputs())
            .filter_map(|(p, (node, mesh, primitive, buffer, vertex_count))| {
                assert_eq!((p.node, p.mesh, p.primitive), (node, mesh, primitive));
                let topology = rig.meshes[mesh].primitives[primitive].topology;
                if topology != Topology::Triangles {
                    return None;
                }
                let cpu = draw_items(rig, std::slice::from_ref(p));
                let mut item = *cpu.first()?;
                item.vertices = Vertices::Device {
                    buffer,
                    vertex_count,
                    has_normals: p.normals.is_some(),
                };
                Some(item)
            })
            .collect()
    }

    /// The rigs shipped in `assets/` (twist, bend, character).
    fn asset_models() -> Vec<PathBuf> {
        let dir = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/assets"));
        let mut found: Vec<PathBuf> = std::fs::read_dir(dir)
            .into_iter()
            .flatten()
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|x| x == "glb"))
            .collect();
        found.sort();
        found
    }

    /// Which clips of a model are rendered.
    #[derive(Clone, Copy)]
    enum Clips {
        /// The first clip only (the sample models).
        First,
        /// Every clip (rigblend's own rigs).
        All,
    }

    /// How strictly GPU-skinned runs must agree on this adapter.
    fn gpu_skinned_keys(ctx: &GpuContext) -> Keys {
        if ctx.adapter.name.to_lowercase().contains("llvmpipe") {
            Keys::Exact
        } else {
            Keys::Ids
        }
    }

    fn check_model(
        ctx: &GpuContext,
        renderer: &mut GpuRenderer,
        path: &Path,
        which: Clips,
    ) -> Result<(), String> {
        let name = path
            .file_stem()
            .map_or_else(String::new, |s| s.to_string_lossy().into_owned());
        let rig = rigblend::import::load(path).map_err(|e| format!("{name}: {e}"))?;
        let animated = !rig.clips.is_empty();
        let skinned = !rig.skins.is_empty();
        if !animated && !skinned {
            eprintln!("{name}: neither skinned nor animated, not a case here");
            return Ok(());
        }
        let mut evaluator = Evaluator::new(&rig);
        let mut poser = ScenePoser::new(&rig);
        let mut skinner = GpuSkinner::new(ctx, &rig).map_err(|e| format!("{name}: {e}"))?;
        let clip_indices: Vec<Option<usize>> = match (animated, which) {
            (false, _) => vec![None],
            (true, Clips::First) => vec![Some(0)],
            (true, Clips::All) => (0..rig.clips.len()).map(Some).collect(),
        };
        let gpu_keys = gpu_skinned_keys(ctx);
        let (width, height) = (128, 96);
        let mut view: Option<View> = None;
        let mut covered = 0;
        let cases = clip_indices
            .iter()
            .flat_map(|&clip| [0.0, 0.37, 0.81].map(move |fraction| (clip, fraction)));
        for (clip, fraction) in cases {
            let clips: Vec<ClipWeight> = clip
                .map(|clip| ClipWeight { clip, weight: 1.0 })
                .into_iter()
                .collect();
            let (start, end) = clip.map_or((0.0, 0.0), |c| (rig.clips[c].start, rig.clips[c].end));
            let time = start + (end - start) * fraction;
            let clip_name = clip.map_or_else(String::new, |c| {
                let named = rig.clips[c].name.clone();
                format!("-{}", named.unwrap_or_else(|| format!("clip{c}")))
            });
            let frame = evaluator
                .evaluate(&rig, &PoseRequest::new(&clips, time))
                .map_err(|e| format!("{name} at {time}: {e}"))?
                .clone();
            for method in [SkinningMethod::Dqs, SkinningMethod::Lbs] {
                let posed = poser
                    .pose(&rig, &frame, method)
                    .map_err(|e| format!("{name}: {e}"))?;
                if view.is_none() {
                    // Framed once on the first pose so every time shares the camera.
                    let points: Vec<Vec3> = posed
                        .iter()
                        .flat_map(|p| p.positions.iter().copied())
                        .collect();
                    let bounds = Aabb::from_points(&points);
                    let camera = Camera::frame(&bounds, &Framing::default(), width, height)
                        .and_then(|c| c.view(width, height))
                        .map_err(|e| format!("{name}: camera: {e}"))?;
                    view = Some(camera);
                }
                let view = view.ok_or_else(|| format!("{name}: no view"))?;
                skinner
                    .skin(ctx, &frame, method)
                    .map_err(|e| format!("{name}: GPU skinning: {e}"))?;
                let posed = poser.posed();
                let cpu_items = draw_items(&rig, posed);
                let gpu = gpu_items(&rig, posed, &skinner);
                assert_eq!(cpu_items.len(), gpu.len());
                for ssaa in [1, 2] {
                    let settings = opaque_frame(width, height, ssaa);
                    let label = format!("{name}{clip_name}-t{time:.3}-{method:?}-ssaa{ssaa}");
                    // The raster alone: the GPU renderer on the CPU-posed vertices.
                    let host: Vec<DrawItem> = cpu_items.clone();
                    let raster_label = format!("{label}-cpu-skinned");
                    covered += check_items(
                        ctx,
                        renderer,
                        &raster_label,
                        &cpu_items,
                        &host,
                        (&view, &settings),
                        Keys::Exact,
                    );
                    // End to end: GPU skinning feeding the GPU renderer.
                    check_items(
                        ctx,
                        renderer,
                        &format!("{label}-gpu-skinned"),
                        &cpu_items,
                        &gpu,
                        (&view, &settings),
                        gpu_keys,
                    );
                }
            }
        }
        if covered == 0 {
            return Err(format!(
                "{name}: no frame covers a sample (camera framing?)"
            ));
        }
        eprintln!("{name}: {covered} covered samples over all its frames");
        Ok(())
    }

    #[test]
    fn sample_models_match_cpu() {
        let Some(ctx) = support::gpu_context("GPU pixel tests") else {
            return;
        };
        let Some(models) = support::sample_files() else {
            return;
        };
        assert!(!models.is_empty(), "no sample models found");
        let mut renderer = GpuRenderer::new(&ctx).expect("pipelines");
        // Errors of the other stages (import, animation, CPU or GPU skinning) are collected
        // so that one model's failure does not hide the raster figures of the others; a
        // raster mismatch panics at once with its images.
        let mut failures = Vec::new();
        for path in &models {
            if let Err(e) = check_model(&ctx, &mut renderer, path, Clips::First) {
                eprintln!("FAILED before the comparison: {e}");
                failures.push(e);
            }
        }
        assert!(
            failures.is_empty(),
            "{} model(s) failed: {failures:#?}",
            failures.len()
        );
    }

    /// rigblend's own rigs, every clip: these do not depend on the sample corpus.
    #[test]
    fn asset_rigs_match_cpu() {
        let Some(ctx) = support::gpu_context("GPU pixel tests") else {
            return;
        };
        let models = asset_models();
        assert!(
            models.len() >= 3,
            "assets/ should hold twist, bend and character"
        );
        let mut renderer = GpuRenderer::new(&ctx).expect("pipelines");
        for path in &models {
            if let Err(e) = check_model(&ctx, &mut renderer, path, Clips::All) {
                panic!("{e}");
            }
        }
    }
}

/// Issue 10: llvmpipe ends an invocation's loops after 65535 back-edges, which silently
/// dropped the last rows of large triangles from the GPU image while the raster looped over
/// a whole triangle's box in one invocation. These cases are held to identical images and
/// identical visibility keys.
mod large_triangles {
    use super::*;
    use rigblend::pipeline::FramePipeline;
    use rigblend::raster::Framing;
    use rigblend::skin::SkinningMethod;
    use std::path::Path;

    /// One triangle over the lower-left half of a 256 × 256 frame at ssaa 2 (512 × 512
    /// samples): its sample box is the whole grid, 262 144 samples, four times what one
    /// llvmpipe invocation could loop over.
    #[test]
    fn half_frame_triangle_matches_cpu_exactly() {
        let Some(ctx) = support::gpu_context("GPU pixel tests") else {
            return;
        };
        let mut renderer = GpuRenderer::new(&ctx).expect("pipelines");
        // NDC (-1, 1), (-1, -1), (1, -1) at z = 0.5: counter-clockwise, so front-facing.
        let mut triangle = Mesh::plain(
            vec![
                Vec3::new(-1.0, 1.0, 0.5),
                Vec3::new(-1.0, -1.0, 0.5),
                Vec3::new(1.0, -1.0, 0.5),
            ],
            vec![0, 1, 2],
        );
        triangle.material.base_color_factor = Vec4::new(0.9, 0.6, 0.2, 1.0);
        let view = View {
            view_proj: Mat4::IDENTITY,
            light_dirs: [Vec3::Z, Vec3::new(0.0, 0.6, 0.8)],
        };
        let settings = opaque_frame(256, 256, 2);
        let covered = assert_identical_on_every_path(
            &ctx,
            &mut renderer,
            "half-frame-triangle",
            &[triangle.item()],
            &view,
            &settings,
        );
        // Half the grid plus the diagonal's samples (the top-left rule decides it).
        let side = 512;
        assert!(
            (side * (side - 1) / 2..=side * (side + 1) / 2).contains(&covered),
            "the triangle covers {covered} samples, not half of {side}x{side}"
        );
    }

    /// A sample model rendered as `rigblend render` does (default clip, DQS, the camera
    /// framed over the clip) through `FramePipeline::cpu` and `FramePipeline::gpu` with one
    /// camera; images and keys must be identical.
    fn check_pipeline_case(
        case: &str,
        path: &Path,
        time: f32,
        framing: &Framing,
        (width, height, ssaa): (u32, u32, u32),
    ) {
        let Some(ctx) = support::gpu_context("GPU pixel tests") else {
            return;
        };
        let rig = support::load(path);
        let clips = support::default_clips(&rig);
        let method = SkinningMethod::Dqs;
        let camera =
            support::framed_camera(&rig, &clips, time, &[method], framing, (width, height));
        let settings = FrameSettings {
            width,
            height,
            ssaa,
            background: Background::default(),
            ..FrameSettings::default()
        };
        let request = rigblend::anim::PoseRequest::new(&clips, time);
        let mut cpu = RenderOutput::default();
        FramePipeline::cpu(&rig)
            .render(&request, method, &camera, &settings, &mut cpu)
            .unwrap_or_else(|e| panic!("{case}: CPU: {e}"));
        let mut gpu = RenderOutput::default();
        FramePipeline::gpu(&rig, &ctx)
            .unwrap_or_else(|e| panic!("{case}: GPU pipeline: {e}"))
            .render(&request, method, &camera, &settings, &mut gpu)
            .unwrap_or_else(|e| panic!("{case}: GPU: {e}"));
        assert!(
            support::coverage(&cpu) > 0.05,
            "{case}: the model covers too little to test anything"
        );
        assert_identical(case, &cpu, &gpu);
    }

    /// `rigblend render AnimatedMorphCube.glb --time 0 --size 256x256` (5.7% of the pixels
    /// differed before the fix).
    #[test]
    fn animated_morph_cube_matches_cpu_exactly() {
        let Some(dir) = support::samples_dir() else {
            return;
        };
        check_pipeline_case(
            "AnimatedMorphCube-t0-256x256",
            &dir.join("AnimatedMorphCube/glTF-Binary/AnimatedMorphCube.glb"),
            0.0,
            &Framing::default(),
            (256, 256, 2),
        );
    }

    /// `rigblend render BoxTextured.glb --time 0.813 --size 700x99 --ssaa 2 --yaw 84.3
    /// --pitch 26.9 --fov 40 --distance 1.299` (3 383 of 69 300 pixels differed before the
    /// fix): a close camera, so a few triangles cover most of a wide frame.
    #[test]
    fn box_textured_close_up_matches_cpu_exactly() {
        let Some(dir) = support::features_dir() else {
            return;
        };
        check_pipeline_case(
            "BoxTextured-close-700x99",
            &dir.join("BoxTextured/glTF-Binary/BoxTextured.glb"),
            0.813,
            &Framing {
                yaw_deg: 84.3,
                pitch_deg: 26.9,
                fov_y_deg: 40.0,
                distance: Some(1.299),
                ..Framing::default()
            },
            (700, 99, 2),
        );
    }
}

/// Triangles larger than the frame, stacked at a few depths: their bin lists need far more
/// entries than the renderer first makes room for (two per triangle and four per bin), so
/// the binned frame overflows, is rendered again with room for the reported total, and
/// every bin's list spans more than one workgroup's job. The binned frame (both visibility
/// paths, then a second frame that fits at once) and the tiled raster it replaced are each
/// held to the CPU's image and keys.
#[test]
fn binned_lists_that_overflow_render_again_and_match_cpu() {
    let Some(ctx) = support::gpu_context("GPU pixel tests") else {
        return;
    };
    let mut renderer = GpuRenderer::new(&ctx).expect("pipelines");
    let mut positions = Vec::new();
    for k in 0..700 {
        // Depths repeat every 7 triangles: equal keys' depths leave the lowest id.
        let z = -0.3 - 0.1 * (k % 7) as f32;
        let shift = 0.01 * (k % 13) as f32;
        positions.extend([
            Vec3::new(-3.0 + shift, -3.0, z),
            Vec3::new(5.0, -3.0 + shift, z),
            Vec3::new(-3.0, 5.0 - shift, z),
        ]);
    }
    let indices = (0..positions.len() as u32).collect();
    let mut mesh = Mesh::plain(positions, indices);
    mesh.material.double_sided = true;
    let items = [mesh.item()];
    let view = clip_space_view();
    let settings = opaque_frame(300, 200, 2);
    for round in 0..2 {
        let covered = assert_identical_on_every_path(
            &ctx,
            &mut renderer,
            &format!("overflow-binned-{round}"),
            &items,
            &view,
            &settings,
        );
        assert_eq!(covered, 600 * 400);
        // 700 triangles in each of the 5 x 4 bins: the room the overflow asked for.
        assert!(
            renderer.bin_list_room() >= 700 * 20,
            "{}",
            renderer.bin_list_room()
        );
    }
    renderer.set_raster_mode(RasterMode::Tiled);
    assert_identical_on_every_path(
        &ctx,
        &mut renderer,
        "overflow-tiled",
        &items,
        &view,
        &settings,
    );
}

#[test]
fn bins_with_and_without_large_boxes_take_their_own_pipelines_and_match_cpu() {
    let Some(ctx) = support::gpu_context("GPU pixel tests") else {
        return;
    };
    let mut renderer = GpuRenderer::new(&ctx).expect("pipelines");
    // 512 x 256 pixels at ssaa 2: 1024 x 512 samples, 8 x 4 bins of 128. The left half
    // (bin columns 0-3, up to x = 0 in NDC, sample 511) is one quad whose two triangles each
    // have a whole bin of box in every bin there (the shared class), with small triangles in
    // front of it; the right half holds only small triangles (boxes of about 13 x 13
    // samples: the plain class), one grid over x in [0.05, 0.95], y in [-0.9, 0.9] (every bin
    // of columns 4-7).
    let mut positions = vec![
        Vec3::new(-1.0, -1.0, -0.6),
        Vec3::new(0.0, -1.0, -0.6),
        Vec3::new(0.0, 1.0, -0.6),
        Vec3::new(-1.0, 1.0, -0.6),
    ];
    let mut indices = vec![0, 1, 2, 0, 2, 3];
    let mut small = |x: f32, y: f32, z: f32, positions: &mut Vec<Vec3>| {
        let base = positions.len() as u32;
        positions.extend([
            Vec3::new(x, y, z),
            Vec3::new(x + 0.025, y + 0.004, z),
            Vec3::new(x + 0.01, y + 0.05, z - 0.1),
        ]);
        indices.extend([base, base + 1, base + 2]);
    };
    for row in 0..36 {
        for col in 0..36 {
            let (x, y) = (0.05 + 0.025 * col as f32, -0.9 + 0.05 * row as f32);
            // Depths vary so that neighbours overlap at different depths.
            small(x, y, -0.3 - 0.01 * ((row + col) % 5) as f32, &mut positions);
        }
    }
    for k in 0..40 {
        small(
            -0.95 + 0.023 * k as f32,
            -0.8 + 0.04 * k as f32,
            -0.4,
            &mut positions,
        );
    }
    let mut mesh = Mesh::plain(positions, indices);
    mesh.material.double_sided = true;
    let items = [mesh.item()];
    let view = clip_space_view();
    let settings = opaque_frame(512, 256, 2);
    let covered = assert_identical_on_every_path(
        &ctx,
        &mut renderer,
        "bin-classes",
        &items,
        &view,
        &settings,
    );
    assert!(covered > 512 * 512, "{covered}: the left half is covered");
    assert_eq!(renderer.last_bin_classes(), Some((16, 16)));
    // Only large boxes: every bin with entries is shared; only small ones: every one plain.
    let mut quad = Mesh::plain(mesh.positions[..4].to_vec(), vec![0, 1, 2, 0, 2, 3]);
    quad.material.double_sided = true;
    assert_identical_on_every_path(
        &ctx,
        &mut renderer,
        "bin-classes-large",
        &[quad.item()],
        &view,
        &settings,
    );
    assert_eq!(renderer.last_bin_classes(), Some((0, 16)));
    let mut grid = Mesh::plain(
        mesh.positions[4..].to_vec(),
        (0..mesh.indices.len() as u32 - 6).collect(),
    );
    grid.material.double_sided = true;
    assert_identical_on_every_path(
        &ctx,
        &mut renderer,
        "bin-classes-small",
        &[grid.item()],
        &view,
        &settings,
    );
    let (plain, shared) = renderer.last_bin_classes().expect("a binned frame");
    assert_eq!(shared, 0);
    assert!(plain >= 16, "{plain}");
}

/// A textured floor running from just below the eye into the distance, sampled with each
/// mipmapped minification filter: the near samples are magnified (level 0 only), the far
/// ones minified over the mip chain (blended between two levels under `*_MIPMAP_LINEAR`),
/// so SIMD vectors of samples with no blending lane, with every lane blending and with
/// both meet in one frame. The shader samples the one or two levels in a loop that
/// llvmpipe leaves early when no lane blends; the frame must stay identical to the CPU's.
/// That both regimes occur is checked on the CPU: against the same frame sampled from
/// level 0 alone (`MinFilter::Linear`), some covered pixels differ (minified) and some do
/// not (magnified).
#[test]
fn magnified_and_blended_mip_samples_in_one_frame_match_cpu_exactly() {
    let Some(ctx) = support::gpu_context("GPU pixel tests") else {
        return;
    };
    let mut renderer = GpuRenderer::new(&ctx).expect("pipelines");
    let floor = |min_filter: MinFilter| {
        let mut mesh = Mesh::plain(
            vec![
                Vec3::new(-1.5, -0.6, 2.2),
                Vec3::new(1.5, -0.6, 2.2),
                Vec3::new(1.5, -0.6, -30.0),
                Vec3::new(-1.5, -0.6, -30.0),
            ],
            vec![0, 1, 2, 0, 2, 3],
        );
        mesh.uvs = Some(vec![
            Vec2::new(0.0, 0.0),
            Vec2::new(1.0, 0.0),
            Vec2::new(1.0, 16.0),
            Vec2::new(0.0, 16.0),
        ]);
        mesh.material.base_color_texture = Some(TextureRef {
            image: 0,
            texcoord: 0,
            wrap_u: Wrap::Repeat,
            wrap_v: Wrap::MirroredRepeat,
            filter: Filter::Linear,
            min_filter,
            transform: UvTransform::IDENTITY,
        });
        let mut image = test_image(32, 32);
        image.build_mips();
        mesh.texture = Some(image);
        mesh
    };
    let view = view_from(Vec3::new(0.0, 0.1, 2.6), 96.0 / 72.0);
    for ssaa in [1, 2, 4] {
        let settings = opaque_frame(96, 72, ssaa);
        let level0 =
            render_cpu(&[floor(MinFilter::Linear).item()], &view, &settings).expect("CPU render");
        for min_filter in [
            MinFilter::LinearMipmapLinear,
            MinFilter::NearestMipmapLinear,
            MinFilter::LinearMipmapNearest,
        ] {
            let mesh = floor(min_filter);
            let case = format!("mip-floor-{min_filter:?}-ssaa{ssaa}");
            let covered = assert_identical_on_every_path(
                &ctx,
                &mut renderer,
                &case,
                &[mesh.item()],
                &view,
                &settings,
            );
            assert!(covered > 0, "{case}: nothing covered");
            if min_filter == MinFilter::LinearMipmapLinear {
                let cpu = render_cpu(&[mesh.item()], &view, &settings).expect("CPU render");
                let background = render_cpu(&[], &view, &settings).expect("CPU render");
                let (mut minified, mut magnified) = (0, 0);
                for ((a, b), bg) in cpu
                    .rgba8
                    .chunks(4)
                    .zip(level0.rgba8.chunks(4))
                    .zip(background.rgba8.chunks(4))
                {
                    if a == bg {
                        continue;
                    }
                    if a == b {
                        magnified += 1;
                    } else {
                        minified += 1;
                    }
                }
                eprintln!("{case}: {magnified} pixels as level 0, {minified} from the mip chain");
                assert!(
                    magnified > 0 && minified > 0,
                    "{case}: the floor should show both magnified and minified samples"
                );
            }
        }
    }
}
