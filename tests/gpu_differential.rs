//! Differential test of the two render paths: seeded random frames of every sample model
//! (`../shared/gltf/samples`), every single-feature model (`../shared/gltf/features`:
//! textures and samplers, vertex colours, two-sided and mirrored meshes, cameras), the rigs
//! in `assets/` and synthetic worst cases, each rendered by the CPU renderer and by the GPU
//! renderer on both visibility paths (64-bit `atomicMin` where the adapter has it, and the
//! forced two-pass 32-bit fallback), and compared whole: every visibility key and every
//! image byte must be identical.
//!
//! A case draws its scene, a frame size (1×1 to 2048×2048, odd sizes, sizes around the GPU
//! raster tile, extreme aspect ratios; the sample grid kept within a budget), ssaa 1, 2 or 4,
//! a background and, for 3D scenes, a camera (any yaw and pitch, field of view 1° to 170°,
//! distances from very close, with the eye inside the model, to far away; sometimes
//! orthographic). Model cases also draw a clip (or a blend of two), a time (slightly outside
//! the clip too), a play mode and DQS or LBS; on llvmpipe, whose GPU skinning is
//! bit-identical to the CPU's, half of them feed the GPU renderer GPU-skinned vertices.
//! The synthetic scenes (identity view-projection, vertices placed in sample space):
//!
//! - `large`: triangles far larger than the frame, up to the guard band;
//! - `slivers`: needles of sub-sample width, some along sample-centre rows and columns;
//! - `overlap`: many small triangles at one depth, some exact duplicates, over several draw
//!   items (lowest id wins every tie);
//! - `guard`: vertices at the guard band `±2^22 / 256` samples, just inside and outside;
//! - `soup`: a textured, vertex-coloured triangle cloud with odd normals (zero, tiny, huge)
//!   and UVs (far outside [0, 1], up to where texel indices leave i32), through a random
//!   camera;
//! - `tiny`: triangles of world size down to 1e-30 scaled up to the frame by the
//!   view-projection, so that face normals and normals come out tiny (subnormal products);
//! - `room`: the camera inside a closed box whose walls are grids of large triangles, so
//!   that most visible triangles cross the near plane and are drawn as their clipped pieces
//!   (random eye, direction, fov 1°–170°, near plane, finite or infinite far plane).
//!
//! Environment (all optional):
//!
//! - `RIGBLEND_DIFF_CASES=N`: cases to run (default [`DEFAULT_CASES`], sized to run in well
//!   under a minute on two cores with lavapipe);
//! - `RIGBLEND_DIFF_SEED=S`: the seed, decimal or `0x` hex (default [`DEFAULT_SEED`]);
//! - `RIGBLEND_DIFF_CASE=K`: run only case `K` of the seed (each case has its own generator,
//!   so this reproduces a failure alone);
//! - `RIGBLEND_DIFF_MAX_SAMPLES=M`: largest sample grid of a case (default
//!   [`DEFAULT_MAX_SAMPLES`]; at most what the device's buffers hold);
//! - `RIGBLEND_DIFF_TRIANGLES=T`: triangles of the `overlap` scene (default
//!   [`DEFAULT_OVERLAP_TRIANGLES`]; `1000000` for the full-size case).
//!
//! A mismatch prints the seed, the case and how to rerun it, writes `cpu`, `gpu`, `diff`
//! (pixels) and `keys` (samples whose keys differ) PNGs under
//! `<target>/tmp/gpu_differential/`, and the test fails after all cases have run.
//!
//! Without a usable adapter the test prints why and passes, unless `RIGBLEND_REQUIRE_GPU=1`;
//! without `../shared/gltf` its models are left out (with a printed reason), unless `CI` is
//! set.

mod support;

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use glam::{Mat4, Vec2, Vec3, Vec4};
use rigblend::anim::{ClipWeight, Evaluator, PlayMode, PoseRequest};
use rigblend::gpu::GpuContext;
use rigblend::pipeline::CameraSource;
use rigblend::raster::{
    draw_items, posed_bounds, skinned_draw_items_with_host, Aabb, Background, Camera, CpuRenderer,
    DrawItem, FrameSettings, Framing, GpuRenderer, Projection, RenderOutput, Shading, Vertices,
    View, VisibilityPath,
};
use rigblend::scene::{
    AlphaMode, Filter, Image, Material, MinFilter, Rig, TextureRef, UvTransform, Wrap,
};
use rigblend::skin::{GpuSkinner, ScenePoser, SkinningMethod};

/// Cases run by default (CI).
const DEFAULT_CASES: usize = 256;
/// The default seed.
const DEFAULT_SEED: u64 = 0x1010_D1FF;
/// Largest sample grid (`W × H`) of a case by default.
const DEFAULT_MAX_SAMPLES: u64 = 1 << 20;
/// Triangles of the `overlap` scene by default.
const DEFAULT_OVERLAP_TRIANGLES: usize = 100_000;
/// Largest output side a case draws.
const MAX_SIDE: u32 = 2048;
/// The guard band in samples: `2^22` fixed-point units of 1/256 sample.
const GUARD_SAMPLES: f64 = (1 << 22) as f64 / 256.0;

/// The `SplitMix64` generator: small, seedable and the same everywhere.
#[derive(Clone)]
struct Rng(u64);

impl Rng {
    /// The generator of case `index` of `seed`: cases do not depend on one another.
    fn for_case(seed: u64, index: usize) -> Self {
        let mut rng = Self(seed ^ (index as u64 + 1).wrapping_mul(0xD1B5_4A32_D192_ED03));
        rng.next_u64();
        rng
    }

    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in `0..n` (`n > 0`; the modulo bias is far below anything that matters here).
    fn below(&mut self, n: usize) -> usize {
        (self.next_u64() % n as u64) as usize
    }

    /// Uniform in [0, 1).
    fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit()
    }

    /// Log-uniform in [lo, hi) (`0 < lo < hi`).
    fn log_uniform(&mut self, lo: f64, hi: f64) -> f64 {
        (lo.ln() + (hi.ln() - lo.ln()) * self.unit()).exp()
    }

    /// An integer in `lo..=hi`, log-uniform (small values as likely as large decades).
    fn int_log(&mut self, lo: u32, hi: u32) -> u32 {
        let v = self.log_uniform(f64::from(lo), f64::from(hi) + 1.0).floor() as u32;
        v.clamp(lo, hi)
    }

    fn chance(&mut self, p: f64) -> bool {
        self.unit() < p
    }

    fn pick<T: Copy>(&mut self, items: &[T]) -> T {
        items[self.below(items.len())]
    }

    /// A random unit vector.
    fn direction(&mut self) -> Vec3 {
        loop {
            let v = Vec3::new(
                self.uniform(-1.0, 1.0) as f32,
                self.uniform(-1.0, 1.0) as f32,
                self.uniform(-1.0, 1.0) as f32,
            );
            let l = v.length();
            if l > 0.1 && l <= 1.0 {
                return v / l;
            }
        }
    }

    fn colour(&mut self) -> Vec4 {
        Vec4::new(
            self.unit() as f32,
            self.unit() as f32,
            self.unit() as f32,
            1.0,
        )
    }
}

/// The run's parameters, from the environment.
struct Config {
    seed: u64,
    cases: usize,
    only: Option<usize>,
    max_samples: u64,
    overlap_triangles: usize,
}

fn env_number(name: &str) -> Option<u64> {
    let text = std::env::var(name).ok()?;
    let text = text.trim().replace('_', "");
    let parsed = match text.strip_prefix("0x").or_else(|| text.strip_prefix("0X")) {
        Some(hex) => u64::from_str_radix(hex, 16),
        None => text.parse(),
    };
    Some(parsed.unwrap_or_else(|e| panic!("{name}={text:?}: {e}")))
}

impl Config {
    fn from_env(ctx: &GpuContext) -> Self {
        // The GPU renderer holds 8 bytes of key and 8 of colour per sample and reads back
        // the keys and the image in one buffer: stay within the device's largest buffer.
        let limit = ctx
            .limits
            .max_buffer_size
            .min(ctx.limits.max_storage_buffer_binding_size);
        let device_samples = limit / 9;
        let max_samples = env_number("RIGBLEND_DIFF_MAX_SAMPLES").unwrap_or(DEFAULT_MAX_SAMPLES);
        Self {
            seed: env_number("RIGBLEND_DIFF_SEED").unwrap_or(DEFAULT_SEED),
            cases: env_number("RIGBLEND_DIFF_CASES").map_or(DEFAULT_CASES, |n| n as usize),
            only: env_number("RIGBLEND_DIFF_CASE").map(|k| k as usize),
            max_samples: max_samples.clamp(1, device_samples),
            overlap_triangles: env_number("RIGBLEND_DIFF_TRIANGLES")
                .map_or(DEFAULT_OVERLAP_TRIANGLES, |n| n as usize),
        }
    }
}

/// A model with what posing it needs, kept across cases.
struct Model {
    name: String,
    rig: Rig,
    evaluator: Evaluator,
    poser: ScenePoser,
    /// Built on first use.
    skinner: Option<GpuSkinner>,
}

/// The first `.gltf`/`.glb` of each `<corpus>/<Name>/<variant>/` (the first variant with
/// one), sorted by name.
fn sample_model_files(dir: &Path) -> Vec<PathBuf> {
    let sorted = |dir: &Path| -> Vec<PathBuf> {
        let mut entries: Vec<PathBuf> = std::fs::read_dir(dir)
            .into_iter()
            .flatten()
            .filter_map(|e| e.ok().map(|e| e.path()))
            .collect();
        entries.sort();
        entries
    };
    sorted(dir)
        .into_iter()
        .filter(|p| p.is_dir())
        .filter_map(|model| {
            sorted(&model)
                .into_iter()
                .filter(|v| v.is_dir())
                .find_map(|variant| {
                    sorted(&variant)
                        .into_iter()
                        .find(|p| p.extension().is_some_and(|x| x == "gltf" || x == "glb"))
                })
        })
        .collect()
}

/// Every sample model, the loadable feature models (some require extensions rigblend
/// refuses by design; those are left out with a printed reason) and the bundled rigs.
fn load_models() -> Vec<Model> {
    // (file, whether an import error is a failure).
    let mut files: Vec<(PathBuf, bool)> = Vec::new();
    for (dir, must_load) in [
        (support::samples_dir(), true),
        (support::features_dir(), false),
    ] {
        let Some(dir) = dir else { continue };
        let found = sample_model_files(&dir);
        assert!(!found.is_empty(), "no models under {}", dir.display());
        files.extend(found.into_iter().map(|f| (f, must_load)));
    }
    let assets = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets");
    let mut rigs: Vec<PathBuf> = std::fs::read_dir(&assets)
        .unwrap_or_else(|e| panic!("{}: {e}", assets.display()))
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "glb"))
        .collect();
    rigs.sort();
    assert!(
        rigs.len() >= 3,
        "assets/ should hold twist, bend and character"
    );
    files.extend(rigs.into_iter().map(|f| (f, true)));
    files
        .iter()
        .filter_map(|(path, must_load)| {
            let rig = match rigblend::import::load(path) {
                Ok(rig) => rig,
                Err(e) if !must_load => {
                    eprintln!("leaving out {}: {e}", path.display());
                    return None;
                }
                Err(e) => panic!("{}: {e}", path.display()),
            };
            Some(Model {
                name: path
                    .file_stem()
                    .map_or_else(String::new, |s| s.to_string_lossy().into_owned()),
                evaluator: Evaluator::new(&rig),
                poser: ScenePoser::new(&rig),
                skinner: None,
                rig,
            })
        })
        .collect()
}

/// The synthetic scenes.
#[derive(Clone, Copy, Debug)]
enum Synthetic {
    Large,
    Slivers,
    Overlap,
    Guard,
    Soup,
    Tiny,
    Room,
}

const SYNTHETIC: [Synthetic; 7] = [
    Synthetic::Large,
    Synthetic::Slivers,
    Synthetic::Overlap,
    Synthetic::Guard,
    Synthetic::Soup,
    Synthetic::Tiny,
    Synthetic::Room,
];

/// Owned geometry of one synthetic draw item.
struct Mesh {
    positions: Vec<Vec3>,
    normals: Option<Vec<Vec3>>,
    uvs: Option<Vec<Vec2>>,
    uvs1: Option<Vec<Vec2>>,
    colors: Option<Vec<Vec4>>,
    indices: Vec<u32>,
    material: Material,
    texture: Option<Image>,
    emissive: Option<Image>,
    metal_rough: Option<Image>,
    occlusion: Option<Image>,
    flip_winding: bool,
}

impl Mesh {
    fn new(material: Material) -> Self {
        Self {
            positions: Vec::new(),
            normals: None,
            uvs: None,
            uvs1: None,
            colors: None,
            indices: Vec::new(),
            material,
            texture: None,
            emissive: None,
            metal_rough: None,
            occlusion: None,
            flip_winding: false,
        }
    }

    fn push_triangle(&mut self, p: [Vec3; 3]) {
        let base = self.positions.len() as u32;
        self.positions.extend(p);
        self.indices.extend([base, base + 1, base + 2]);
    }

    fn item(&self) -> DrawItem<'_> {
        DrawItem {
            tangents: None,
            vertices: Vertices::Host {
                positions: &self.positions,
                normals: self.normals.as_deref(),
            },
            uvs: self.uvs.as_deref(),
            uvs1: self.uvs1.as_deref(),
            colors: self.colors.as_deref(),
            indices: &self.indices,
            material: &self.material,
            texture: self.texture.as_ref(),
            maps: rigblend::raster::MaterialMaps {
                normal: None,
                emissive: self.emissive.as_ref(),
                metallic_roughness: self.metal_rough.as_ref(),
                occlusion: self.occlusion.as_ref(),
            },
            flip_winding: self.flip_winding,
        }
    }
}

/// A random material; `double_sided` with probability `p_double`. One in ten is `MASK`
/// (random cutoff) and one in ten `BLEND`, both with a random factor alpha, so frames
/// with them take the depth-peeling path (render spec, "Alpha").
fn random_material(rng: &mut Rng, p_double: f64) -> Material {
    let mut base_color_factor = rng.colour();
    let double_sided = rng.chance(p_double);
    let alpha_mode = match rng.below(10) {
        0 => AlphaMode::Mask(rng.unit() as f32),
        1 => AlphaMode::Blend,
        _ => AlphaMode::Opaque,
    };
    if alpha_mode != AlphaMode::Opaque {
        base_color_factor.w = rng.unit() as f32;
    }
    Material {
        base_color_factor,
        double_sided,
        alpha_mode,
        ..Material::default()
    }
}

/// Sample-space point (x right, y down, in samples) to the NDC position an identity
/// view-projection maps onto it, at depth `z`.
fn ndc(settings: &FrameSettings, sx: f64, sy: f64, z: f64) -> Vec3 {
    let w = f64::from(settings.sample_width());
    let h = f64::from(settings.sample_height());
    Vec3::new(
        (2.0 * sx / w - 1.0) as f32,
        (1.0 - 2.0 * sy / h) as f32,
        z as f32,
    )
}

/// Vertex colours for every vertex of `mesh`, so that every triangle shades differently.
fn colour_vertices(rng: &mut Rng, mesh: &mut Mesh) {
    mesh.colors = Some((0..mesh.positions.len()).map(|_| rng.colour()).collect());
}

/// Triangles far larger than the frame: each contains a circle around a point of the frame
/// whose radius is up to the guard band.
fn large_triangles(rng: &mut Rng, s: &FrameSettings) -> Vec<Mesh> {
    let (w, h) = (f64::from(s.sample_width()), f64::from(s.sample_height()));
    let mut meshes = Vec::new();
    for _ in 0..1 + rng.below(4) {
        let mut mesh = Mesh::new(random_material(rng, 0.5));
        mesh.flip_winding = rng.chance(0.3);
        let (cx, cy) = (rng.uniform(0.0, w), rng.uniform(0.0, h));
        let reach = GUARD_SAMPLES - cx.max(cy) - 1.0;
        let radius = rng.log_uniform((w + h).min(reach * 0.5).max(1.0), reach);
        let turn = rng.uniform(0.0, std::f64::consts::TAU);
        let mut p = [Vec3::ZERO; 3];
        for (k, v) in p.iter_mut().enumerate() {
            let a = turn + std::f64::consts::TAU * k as f64 / 3.0;
            *v = ndc(s, cx + radius * a.cos(), cy + radius * a.sin(), rng.unit());
        }
        if rng.chance(0.5) {
            p.swap(1, 2);
        }
        mesh.push_triangle(p);
        colour_vertices(rng, &mut mesh);
        meshes.push(mesh);
    }
    meshes
}

/// Needles: two far-apart vertices and a third a sub-sample distance off the line through
/// them; some lie along a row or column of sample centres, where the top-left rule decides.
fn slivers(rng: &mut Rng, s: &FrameSettings) -> Vec<Mesh> {
    let (w, h) = (f64::from(s.sample_width()), f64::from(s.sample_height()));
    let mut mesh = Mesh::new(random_material(rng, 0.8));
    for _ in 0..20 + rng.below(400) {
        let z = [rng.unit(), rng.unit(), rng.unit()];
        let (a, b) = if rng.chance(0.3) {
            // Along a row or column of sample centres.
            let j = rng.below(s.sample_height() as usize) as f64 + 0.5;
            let i = rng.below(s.sample_width() as usize) as f64 + 0.5;
            let (lo, hi) = (rng.uniform(-0.2, 0.5), rng.uniform(0.5, 1.2));
            if rng.chance(0.5) {
                ((lo * w, j), (hi * w, j))
            } else {
                ((i, lo * h), (i, hi * h))
            }
        } else {
            (
                (rng.uniform(-0.2, 1.2) * w, rng.uniform(-0.2, 1.2) * h),
                (rng.uniform(-0.2, 1.2) * w, rng.uniform(-0.2, 1.2) * h),
            )
        };
        let t = rng.unit();
        let (dx, dy) = (b.0 - a.0, b.1 - a.1);
        let length = (dx * dx + dy * dy).sqrt().max(1e-9);
        let offset = if rng.chance(0.1) {
            0.0
        } else {
            rng.log_uniform(1.0 / 512.0, 2.0) * rng.pick(&[-1.0, 1.0])
        };
        let c = (
            a.0 + t * dx - dy / length * offset,
            a.1 + t * dy + dx / length * offset,
        );
        mesh.push_triangle([
            ndc(s, a.0, a.1, z[0]),
            ndc(s, b.0, b.1, z[1]),
            ndc(s, c.0, c.1, z[2]),
        ]);
    }
    colour_vertices(rng, &mut mesh);
    vec![mesh]
}

/// `count` small triangles at one depth over the whole frame, some exact duplicates of
/// earlier ones, split over several draw items, both windings, double-sided.
fn overlapping(rng: &mut Rng, s: &FrameSettings, count: usize) -> Vec<Mesh> {
    let (w, h) = (f64::from(s.sample_width()), f64::from(s.sample_height()));
    let z = if rng.chance(0.2) {
        rng.pick(&[0.0, 0.5, 1.0])
    } else {
        rng.unit()
    };
    // About 16 triangles over each sample.
    let reach = (w * h * 16.0 / count as f64).sqrt().max(0.75);
    let items = 1 + rng.below(32);
    let mut meshes: Vec<Mesh> = (0..items)
        .map(|_| {
            let mut material = random_material(rng, 1.0);
            material.double_sided = true;
            Mesh::new(material)
        })
        .collect();
    let mut placed: Vec<[Vec3; 3]> = Vec::with_capacity(count);
    for k in 0..count {
        let p = if k > 0 && rng.chance(0.25) {
            placed[rng.below(placed.len())]
        } else {
            let (cx, cy) = (rng.uniform(0.0, w), rng.uniform(0.0, h));
            let mut corner = || {
                ndc(
                    s,
                    cx + rng.uniform(-reach, reach),
                    cy + rng.uniform(-reach, reach),
                    z,
                )
            };
            [corner(), corner(), corner()]
        };
        placed.push(p);
        // Items take consecutive id ranges: triangle k goes to item k * items / count.
        meshes[k * items / count].push_triangle(p);
    }
    for mesh in &mut meshes {
        colour_vertices(rng, mesh);
    }
    meshes
}

/// Vertices at the guard band: `|X|` or `|Y|` (1/256 sample units) at `2^22` exactly, a
/// unit or two inside or outside (outside drops the triangle on both paths), with the other
/// vertices in or around the frame or at other corners of the band.
fn guard_band(rng: &mut Rng, s: &FrameSettings) -> Vec<Mesh> {
    let (w, h) = (f64::from(s.sample_width()), f64::from(s.sample_height()));
    let mut mesh = Mesh::new(random_material(rng, 1.0));
    let band = |rng: &mut Rng| {
        let units = (1i64 << 22) + rng.pick(&[-2i64, -1, 0, 0, 0, 1, 2]);
        rng.pick(&[-1.0, 1.0]) * units as f64 / 256.0
    };
    for _ in 0..4 + rng.below(24) {
        let mut p = [Vec3::ZERO; 3];
        for v in &mut p {
            let (x, y) = match rng.below(4) {
                0 => (band(rng), rng.uniform(-0.5, 1.5) * h),
                1 => (rng.uniform(-0.5, 1.5) * w, band(rng)),
                2 => (band(rng), band(rng)),
                _ => (rng.uniform(0.0, w), rng.uniform(0.0, h)),
            };
            *v = ndc(s, x, y, rng.unit());
        }
        mesh.push_triangle(p);
    }
    colour_vertices(rng, &mut mesh);
    vec![mesh]
}

/// A small random texture.
fn random_image(rng: &mut Rng) -> Image {
    let (width, height) = (1 + rng.below(8) as u32, 1 + rng.below(8) as u32);
    let rgba8 = (0..width * height * 4)
        .map(|k| {
            if k % 4 == 3 {
                255
            } else {
                rng.below(256) as u8
            }
        })
        .collect();
    let mut image = Image {
        name: None,
        width,
        height,
        rgba8,
        mips: Vec::new(),
    };
    // Mostly with the mip chain; without it, minification stays on level 0.
    if rng.chance(0.8) {
        image.build_mips();
    }
    image
}

/// Every minification filter.
const MIN_FILTERS: [MinFilter; 6] = [
    MinFilter::Nearest,
    MinFilter::Linear,
    MinFilter::NearestMipmapNearest,
    MinFilter::LinearMipmapNearest,
    MinFilter::NearestMipmapLinear,
    MinFilter::LinearMipmapLinear,
];

/// The identity or a random `KHR_texture_transform` (offset, rotation, scale).
fn random_uv_transform(rng: &mut Rng) -> UvTransform {
    if rng.chance(0.5) {
        return UvTransform::IDENTITY;
    }
    UvTransform::from_offset_rotation_scale(
        [rng.uniform(-2.0, 2.0) as f32, rng.uniform(-2.0, 2.0) as f32],
        rng.uniform(-4.0, 4.0) as f32,
        [rng.uniform(-3.0, 3.0) as f32, rng.uniform(-3.0, 3.0) as f32],
    )
}

/// A triangle cloud in the cube [-1, 1]^3: sizes over three decades, random windings,
/// normals (some zero-length, none unit), UVs outside [0, 1], vertex colours, textures with
/// every wrap and filter, flipped and double-sided items.
fn soup(rng: &mut Rng) -> Vec<Mesh> {
    let mut meshes = Vec::new();
    for _ in 0..1 + rng.below(4) {
        let mut mesh = Mesh::new(random_material(rng, 0.5));
        mesh.flip_winding = rng.chance(0.3);
        for _ in 0..5 + rng.below(300) {
            let centre = Vec3::new(
                rng.uniform(-1.0, 1.0) as f32,
                rng.uniform(-1.0, 1.0) as f32,
                rng.uniform(-1.0, 1.0) as f32,
            );
            let size = rng.log_uniform(0.005, 2.0) as f32;
            let p = [
                centre + rng.direction() * size,
                centre + rng.direction() * size,
                centre + rng.direction() * size,
            ];
            mesh.push_triangle(p);
        }
        decorate(rng, &mut mesh, 1.0);
        meshes.push(mesh);
    }
    meshes
}

/// Random normals (some zero), vertex colours, UVs and a texture for `mesh`; normal
/// magnitudes around `normal_scale`, sometimes spread over many decades.
fn decorate(rng: &mut Rng, mesh: &mut Mesh, normal_scale: f64) {
    let n = mesh.positions.len();
    if rng.chance(0.7) {
        let spread = rng.chance(0.3);
        mesh.normals = Some(
            (0..n)
                .map(|_| {
                    let magnitude = if spread {
                        rng.log_uniform(1e-25, 1e25)
                    } else {
                        normal_scale * rng.uniform(0.1, 3.0)
                    };
                    if rng.chance(0.05) {
                        Vec3::ZERO
                    } else {
                        rng.direction() * magnitude as f32
                    }
                })
                .collect(),
        );
    }
    if rng.chance(0.5) {
        colour_vertices(rng, mesh);
    }
    if rng.chance(0.6) {
        // Mostly a few periods around [0, 1]; sometimes far out, where the texel index
        // `floor(u * width)` no longer fits an i32, and now and then not finite.
        let reach = if rng.chance(0.4) {
            rng.log_uniform(10.0, 1e12)
        } else {
            2.5
        };
        let odd = rng.chance(0.1);
        let coordinate = |rng: &mut Rng| {
            if odd && rng.chance(0.2) {
                rng.pick(&[f32::NAN, f32::INFINITY, f32::NEG_INFINITY])
            } else {
                rng.uniform(-reach, reach) as f32
            }
        };
        mesh.uvs = Some(
            (0..n)
                .map(|_| Vec2::new(coordinate(rng), coordinate(rng)))
                .collect(),
        );
        if rng.chance(0.4) {
            mesh.uvs1 = Some(
                (0..n)
                    .map(|_| Vec2::new(coordinate(rng), coordinate(rng)))
                    .collect(),
            );
        }
        if rng.chance(0.8) {
            let wraps = [Wrap::Repeat, Wrap::MirroredRepeat, Wrap::ClampToEdge];
            mesh.material.base_color_texture = Some(TextureRef {
                image: 0,
                texcoord: rng.pick(&[0, 1]),
                wrap_u: rng.pick(&wraps),
                wrap_v: rng.pick(&wraps),
                filter: rng.pick(&[Filter::Linear, Filter::Nearest]),
                min_filter: rng.pick(&MIN_FILTERS),
                transform: random_uv_transform(rng),
            });
            mesh.texture = Some(random_image(rng));
        }
        mesh.material.unlit = rng.chance(0.1);
        mesh.material.metallic_factor = rng.unit() as f32;
        mesh.material.roughness_factor = rng.unit() as f32;
        mesh.material.occlusion_strength = rng.unit() as f32;
        if rng.chance(0.4) {
            mesh.material.metallic_roughness_texture = Some(TextureRef {
                image: 0,
                texcoord: rng.pick(&[0, 1]),
                wrap_u: Wrap::MirroredRepeat,
                wrap_v: Wrap::Repeat,
                filter: rng.pick(&[Filter::Linear, Filter::Nearest]),
                min_filter: rng.pick(&MIN_FILTERS),
                transform: random_uv_transform(rng),
            });
            mesh.metal_rough = Some(random_image(rng));
        }
        if rng.chance(0.3) {
            mesh.material.occlusion_texture = Some(TextureRef {
                image: 0,
                texcoord: rng.pick(&[0, 1]),
                wrap_u: Wrap::ClampToEdge,
                wrap_v: Wrap::Repeat,
                filter: rng.pick(&[Filter::Linear, Filter::Nearest]),
                min_filter: rng.pick(&MIN_FILTERS),
                transform: random_uv_transform(rng),
            });
            mesh.occlusion = Some(random_image(rng));
        }
        if rng.chance(0.3) {
            mesh.material.emissive_factor = rng.colour().truncate();
            if rng.chance(0.7) {
                mesh.material.emissive_texture = Some(TextureRef {
                    image: 0,
                    texcoord: rng.pick(&[0, 1]),
                    wrap_u: Wrap::Repeat,
                    wrap_v: Wrap::MirroredRepeat,
                    filter: rng.pick(&[Filter::Linear, Filter::Nearest]),
                    min_filter: rng.pick(&MIN_FILTERS),
                    transform: random_uv_transform(rng),
                });
                mesh.emissive = Some(random_image(rng));
            }
        }
    }
}

/// Triangles over the frame in a world of size `scale` (1 down to 1e-30), with the
/// view-projection that scales them up to NDC: face normals (cross products of edges of
/// size `scale`) and the given normals are tiny, their squared lengths often subnormal.
fn tiny(rng: &mut Rng) -> (Vec<Mesh>, View, String) {
    let scale = 10f64.powf(-rng.uniform(0.0, 30.0));
    let mut mesh = Mesh::new(random_material(rng, 0.7));
    for _ in 0..4 + rng.below(60) {
        let centre = Vec2::new(rng.uniform(-1.0, 1.0) as f32, rng.uniform(-1.0, 1.0) as f32);
        let size = rng.log_uniform(0.01, 2.0) as f32;
        let mut corner = || {
            let d = Vec2::new(rng.uniform(-1.0, 1.0) as f32, rng.uniform(-1.0, 1.0) as f32);
            let p = (centre + d * size) * scale as f32;
            Vec3::new(p.x, p.y, rng.unit() as f32)
        };
        let p = [corner(), corner(), corner()];
        mesh.push_triangle(p);
    }
    decorate(rng, &mut mesh, scale * scale);
    let inverse = (1.0 / scale) as f32;
    let view = View {
        view_proj: Mat4::from_scale(Vec3::new(inverse, inverse, 1.0)),
        light_dirs: [rng.direction(), rng.direction()],
    };
    (vec![mesh], view, format!(" world scale {scale:e}"))
}

/// The walls of the box [-1, 1]³, each a grid of 1 to 4 cells a side (two triangles per
/// cell), seen by a random perspective camera inside the box.
fn room(rng: &mut Rng, s: &FrameSettings) -> Result<(Vec<Mesh>, View, String), String> {
    let mut meshes = Vec::new();
    for face in 0..6 {
        let (axis, side) = (face % 3, if face < 3 { -1.0f32 } else { 1.0 });
        let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
        let mut mesh = Mesh::new(random_material(rng, 0.6));
        mesh.flip_winding = rng.chance(0.2);
        let cells = 1 + rng.below(4);
        let at = |i: usize, j: usize| {
            let mut p = [0.0f32; 3];
            p[axis] = side;
            p[u] = -1.0 + 2.0 * i as f32 / cells as f32;
            p[v] = -1.0 + 2.0 * j as f32 / cells as f32;
            Vec3::from_array(p)
        };
        for i in 0..cells {
            for j in 0..cells {
                let (a, b, c, d) = (at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1));
                // Inward- or outward-facing, by the face's side and a coin.
                if (side > 0.0) != rng.chance(0.2) {
                    mesh.push_triangle([a, b, c]);
                    mesh.push_triangle([a, c, d]);
                } else {
                    mesh.push_triangle([a, c, b]);
                    mesh.push_triangle([a, d, c]);
                }
            }
        }
        decorate(rng, &mut mesh, 1.0);
        meshes.push(mesh);
    }
    let eye = Vec3::new(
        rng.uniform(-0.9, 0.9) as f32,
        rng.uniform(-0.9, 0.9) as f32,
        rng.uniform(-0.9, 0.9) as f32,
    );
    let fov = rng.uniform(1.0, 170.0) as f32;
    let near = rng.log_uniform(1e-4, 0.5) as f32;
    let far = rng
        .chance(0.7)
        .then(|| near + rng.log_uniform(1.0, 100.0) as f32);
    let camera = Camera {
        eye,
        target: eye + rng.direction(),
        up: Vec3::Y,
        projection: Projection::Perspective {
            fov_y: fov.to_radians(),
        },
        near,
        far,
    };
    let text = format!(
        " camera inside at {:?} towards {:?} fov {fov} near {near} far {far:?}",
        camera.eye.to_array(),
        camera.target.to_array()
    );
    let view = camera
        .view(s.width, s.height)
        .map_err(|e| format!("{text}: {e}"))?;
    Ok((meshes, view, text))
}

/// A random frame size within the sample budget.
fn random_settings(rng: &mut Rng, max_samples: u64) -> FrameSettings {
    let ssaa = rng.pick(&[1u32, 2, 4]);
    let tile = (128 / ssaa).max(1);
    let near_tiles = |rng: &mut Rng| {
        let base = tile * (1 + rng.below(4) as u32);
        (base + rng.pick(&[0, 1, 2]) - 1).max(1)
    };
    let (mut w, mut h) = match rng.below(6) {
        0 => {
            let side = rng.int_log(1, MAX_SIDE);
            (side, side)
        }
        1 => (rng.int_log(256, MAX_SIDE), rng.int_log(1, 8)),
        2 => (rng.int_log(1, 8), rng.int_log(256, MAX_SIDE)),
        3 => (rng.int_log(1, 4), rng.int_log(1, 4)),
        4 => (rng.int_log(1, MAX_SIDE), rng.int_log(1, MAX_SIDE)),
        _ => (near_tiles(rng), near_tiles(rng)),
    };
    let samples = |w: u32, h: u32| u64::from(w * ssaa) * u64::from(h * ssaa);
    while samples(w, h) > max_samples && (w > 1 || h > 1) {
        if w >= h {
            w = w.div_ceil(2);
        } else {
            h = h.div_ceil(2);
        }
    }
    let background = if rng.chance(0.25) {
        Background::Transparent
    } else {
        Background::Opaque(rng.colour())
    };
    let shading = rng.pick(&[
        Shading::Lambert,
        Shading::Pbr,
        Shading::Pbr,
        Shading::Unlit,
        Shading::Normals,
    ]);
    FrameSettings {
        width: w,
        height: h,
        ssaa,
        background,
        shading,
        ..FrameSettings::default()
    }
}

/// The identity view-projection with random lights (the synthetic scenes in NDC).
fn identity_view(rng: &mut Rng) -> View {
    View {
        view_proj: Mat4::IDENTITY,
        light_dirs: [rng.direction(), rng.direction()],
    }
}

/// A random camera on `bounds`: perspective (yaw, pitch, fov 1°–170°, the fitted distance or
/// 0.01 to 1000 times it) or, sometimes, orthographic.
fn random_view(rng: &mut Rng, bounds: &Aabb, s: &FrameSettings) -> Result<(View, String), String> {
    let (w, h) = (s.width, s.height);
    let yaw = rng.uniform(-180.0, 180.0) as f32;
    let pitch = if rng.chance(0.1) {
        rng.pick(&[-89.0f32, 89.0])
    } else {
        rng.uniform(-89.0, 89.0) as f32
    };
    if rng.chance(0.15) {
        let centre = bounds.center();
        let radius = bounds.radius().max(1e-3);
        let (yr, pr) = (yaw.to_radians(), pitch.to_radians());
        let towards_eye = Vec3::new(pr.cos() * yr.sin(), pr.sin(), pr.cos() * yr.cos());
        let half_height = radius * rng.log_uniform(0.02, 3.0) as f32;
        let camera = Camera {
            eye: centre + towards_eye * (2.0 * radius),
            target: centre,
            up: Vec3::Y,
            projection: Projection::Orthographic { half_height },
            near: 0.0,
            far: Some(4.0 * radius),
        };
        let text = format!("ortho yaw {yaw} pitch {pitch} half-height {half_height}");
        return camera
            .view(w, h)
            .map(|v| (v, text.clone()))
            .map_err(|e| format!("{text}: {e}"));
    }
    let fov = if rng.chance(0.5) {
        rng.uniform(1.0, 170.0)
    } else {
        rng.log_uniform(1.0, 170.0)
    } as f32;
    let mut framing = Framing {
        yaw_deg: yaw,
        pitch_deg: pitch,
        fov_y_deg: fov,
        ..Framing::default()
    };
    if rng.chance(0.7) {
        let fitted = Camera::frame(bounds, &framing, w, h).map_err(|e| e.to_string())?;
        let fit = (fitted.eye - fitted.target).length();
        framing.distance = Some(fit * rng.log_uniform(0.01, 1000.0) as f32);
    }
    let text = format!(
        "yaw {yaw} pitch {pitch} fov {fov} distance {:?}",
        framing.distance
    );
    Camera::frame(bounds, &framing, w, h)
        .and_then(|c| c.view(w, h))
        .map(|v| (v, text.clone()))
        .map_err(|e| format!("{text}: {e}"))
}

/// How two frames differ.
struct Mismatch {
    pixels: usize,
    keys: usize,
    /// The first differing key: (sample index, CPU key, GPU key).
    first_key: Option<(usize, u64, u64)>,
}

fn mismatch(cpu: &RenderOutput, gpu: &RenderOutput) -> Option<Mismatch> {
    if cpu == gpu {
        return None;
    }
    let pixels = cpu
        .rgba8
        .chunks_exact(4)
        .zip(gpu.rgba8.chunks_exact(4))
        .filter(|(a, b)| a != b)
        .count()
        + (cpu.rgba8.len().abs_diff(gpu.rgba8.len()) / 4);
    let mut keys = cpu.visibility.len().abs_diff(gpu.visibility.len());
    let mut first_key = None;
    for (k, (a, b)) in cpu.visibility.iter().zip(&gpu.visibility).enumerate() {
        if a != b {
            keys += 1;
            first_key.get_or_insert((k, *a, *b));
        }
    }
    Some(Mismatch {
        pixels,
        keys,
        first_key,
    })
}

/// Writes cpu, gpu, pixel diff and key diff PNGs of a mismatch; returns what was written.
fn write_mismatch_images(
    dir: &Path,
    label: &str,
    settings: &FrameSettings,
    cpu: &RenderOutput,
    gpu: &RenderOutput,
) -> String {
    let mut written = Vec::new();
    let mut note = |path: PathBuf, result: Result<(), String>| match result {
        Ok(()) => written.push(path.display().to_string()),
        Err(e) => written.push(format!("({} not written: {e})", path.display())),
    };
    for (suffix, out) in [("cpu", cpu), ("gpu", gpu)] {
        let path = dir.join(format!("{label}-{suffix}.png"));
        let result = rigblend::output::write_png(&path, out).map_err(|e| e.to_string());
        note(path, result);
    }
    let path = dir.join(format!("{label}-diff.png"));
    let result = match (cpu.to_rgba_image(), gpu.to_rgba_image()) {
        (Some(a), Some(b)) => rigblend::output::diff_image(&a, &b)
            .map_err(|e| e.to_string())
            .and_then(|(picture, _)| {
                rigblend::output::write_png_rgba(
                    &path,
                    picture.width(),
                    picture.height(),
                    picture.as_raw(),
                )
                .map_err(|e| e.to_string())
            }),
        _ => Err("image sizes do not match the frame".to_owned()),
    };
    note(path, result);
    if cpu.visibility.len() == gpu.visibility.len() {
        // One pixel per sample: red where the keys differ, grey where a triangle covers it.
        let keys: Vec<u8> = cpu
            .visibility
            .iter()
            .zip(&gpu.visibility)
            .flat_map(|(a, b)| match (a == b, *a == u64::MAX) {
                (false, _) => [255, 0, 0, 255],
                (true, false) => [96, 96, 96, 255],
                (true, true) => [0, 0, 0, 255],
            })
            .collect();
        let path = dir.join(format!("{label}-keys.png"));
        let result = rigblend::output::write_png_rgba(
            &path,
            settings.sample_width(),
            settings.sample_height(),
            &keys,
        )
        .map_err(|e| e.to_string());
        note(path, result);
    }
    written.join(", ")
}

/// A scene drawn for one case: its items for each side and what it is.
struct Drawn<'a> {
    cpu_items: Vec<DrawItem<'a>>,
    gpu_items: Vec<DrawItem<'a>>,
    view: View,
    what: String,
}

/// Poses a model for a random clip, time, play mode and method, and picks a camera.
fn draw_model<'a>(
    rng: &mut Rng,
    ctx: &GpuContext,
    model: &'a mut Model,
    settings: &FrameSettings,
    gpu_skinning: bool,
) -> Result<Option<Drawn<'a>>, String> {
    let rig = &model.rig;
    let mut clips = Vec::new();
    if !rig.clips.is_empty() {
        clips.push(ClipWeight {
            clip: rng.below(rig.clips.len()),
            weight: 1.0,
        });
        if rig.clips.len() > 1 && rng.chance(0.2) {
            clips.push(ClipWeight {
                clip: rng.below(rig.clips.len()),
                weight: rng.uniform(0.05, 1.0) as f32,
            });
        }
    }
    let (start, end) = clips.first().map_or((0.0, 1.0), |c| {
        let clip = &rig.clips[c.clip];
        (clip.start, clip.end.max(clip.start + 1e-3))
    });
    let time = start + (end - start) * rng.uniform(-0.1, 1.1) as f32;
    let play = rng.pick(&[PlayMode::Clamp, PlayMode::Loop, PlayMode::PingPong]);
    let method = rng.pick(&[SkinningMethod::Dqs, SkinningMethod::Lbs]);
    let request = PoseRequest {
        play,
        ..PoseRequest::new(&clips, time)
    };
    let frame = model
        .evaluator
        .evaluate(rig, &request)
        .map_err(|e| format!("evaluating t = {time}: {e}"))?;
    let posed = model
        .poser
        .pose(rig, frame, method)
        .map_err(|e| format!("posing: {e}"))?;
    let bounds = posed_bounds(posed);
    if bounds.is_empty() {
        return Ok(None);
    }
    let (view, camera) = if !rig.cameras.is_empty() && rng.chance(0.3) {
        // One of the file's own cameras, placed by its node (as `rigblend render --camera`).
        let index = rng.below(rig.cameras.len());
        let text = format!("glTF camera {index}");
        match CameraSource::gltf(rig, index) {
            Ok(source) => (
                source
                    .view(rig, frame, settings)
                    .map_err(|e| format!("{text}: {e}"))?,
                text,
            ),
            Err(e) => return Err(format!("{text}: {e}")),
        }
    } else {
        random_view(rng, &bounds, settings)?
    };
    let cpu_items = draw_items(rig, posed);
    let gpu_items = if gpu_skinning {
        if model.skinner.is_none() {
            model.skinner =
                Some(GpuSkinner::new(ctx, rig).map_err(|e| format!("GPU skinner: {e}"))?);
        }
        let skinner = model.skinner.as_mut().expect("just built");
        skinner
            .skin(ctx, frame, method)
            .map_err(|e| format!("GPU skinning: {e}"))?;
        let skinner = model.skinner.as_ref().expect("just built");
        // Normal-mapped primitives from the CPU pose (the GPU skinner skins no tangents),
        // as the GPU frame pipeline does.
        skinned_draw_items_with_host(rig, skinner, frame, Some(posed))
    } else {
        cpu_items.clone()
    };
    let mut what = format!(
        "model {} clips {:?} t {time} {play:?} {method:?} camera {camera}",
        model.name,
        clips.iter().map(|c| (c.clip, c.weight)).collect::<Vec<_>>()
    );
    if gpu_skinning {
        what.push_str(" (GPU-skinned)");
    }
    Ok(Some(Drawn {
        cpu_items,
        gpu_items,
        view,
        what,
    }))
}

/// What a run saw, for the closing line.
#[derive(Default)]
struct Tally {
    cases: usize,
    frames: usize,
    covered_cases: usize,
    samples: u64,
    skipped: Vec<String>,
    failures: Vec<String>,
}

/// Renders one frame on the CPU and on every GPU visibility path and records mismatches.
#[allow(clippy::too_many_arguments)]
fn compare_case(
    ctx: &GpuContext,
    cpu_renderer: &mut CpuRenderer,
    renderer: &mut GpuRenderer,
    scratch: &mut Option<PathBuf>,
    label: &str,
    drawn: &Drawn,
    settings: &FrameSettings,
    tally: &mut Tally,
) {
    let mut cpu = RenderOutput::default();
    let cpu_result = cpu_renderer.render(&drawn.cpu_items, &drawn.view, settings, &mut cpu);
    let mut paths = vec![VisibilityPath::TwoPass32];
    renderer.set_force_two_pass(false);
    if renderer.visibility_path() == VisibilityPath::Atomic64 {
        paths.insert(0, VisibilityPath::Atomic64);
    }
    let covered = cpu.visibility.iter().filter(|&&k| k != u64::MAX).count();
    tally.covered_cases += usize::from(covered > 0);
    tally.samples += u64::from(settings.sample_width()) * u64::from(settings.sample_height());
    for path in paths {
        renderer.set_force_two_pass(path == VisibilityPath::TwoPass32);
        let gpu = renderer.render(ctx, &drawn.gpu_items, &drawn.view, settings);
        tally.frames += 1;
        let what = format!("{label} {path:?}: {}", drawn.what);
        match (&cpu_result, gpu) {
            (Ok(()), Ok(gpu)) => {
                let Some(m) = mismatch(&cpu, &gpu) else {
                    continue;
                };
                let dir = scratch.get_or_insert_with(|| support::scratch_dir("gpu_differential"));
                let files =
                    write_mismatch_images(dir, &format!("{label}-{path:?}"), settings, &cpu, &gpu);
                let mut line = format!(
                    "{what}: {} of {} pixels and {} of {} keys differ ({covered} covered samples)",
                    m.pixels,
                    cpu.rgba8.len() / 4,
                    m.keys,
                    cpu.visibility.len()
                );
                if let Some((k, a, b)) = m.first_key {
                    let w = settings.sample_width() as usize;
                    let _ = write!(
                        line,
                        "; first at sample ({}, {}): CPU {a:#018x}, GPU {b:#018x}",
                        k % w,
                        k / w
                    );
                }
                let _ = write!(line, "; images: {files}");
                eprintln!("MISMATCH {line}");
                tally.failures.push(line);
            }
            (Err(a), Err(b)) => tally
                .skipped
                .push(format!("{what}: both refuse it (CPU: {a}; GPU: {b})")),
            (Ok(()), Err(e)) => {
                let line = format!("{what}: the CPU renders it, the GPU fails: {e}");
                eprintln!("MISMATCH {line}");
                tally.failures.push(line);
            }
            (Err(e), Ok(_)) => {
                let line = format!("{what}: the GPU renders it, the CPU fails: {e}");
                eprintln!("MISMATCH {line}");
                tally.failures.push(line);
            }
        }
    }
    renderer.set_force_two_pass(false);
}

#[test]
fn cpu_and_gpu_agree_on_random_frames() {
    let Some(ctx) = support::gpu_context("the GPU differential test") else {
        return;
    };
    let config = Config::from_env(&ctx);
    let started = Instant::now();
    let mut models = load_models();
    let mut renderer = GpuRenderer::new(&ctx).expect("GPU raster pipelines");
    let mut cpu_renderer = CpuRenderer::new();
    let exact_gpu_skinning = ctx.adapter.name.to_lowercase().contains("llvmpipe");
    let scenes = models.len() + SYNTHETIC.len();
    // Scenes are taken in turn (from a seed-dependent start), so every scene is drawn once
    // the run has as many cases as there are scenes.
    let first_scene = (config.seed % scenes as u64) as usize;
    let cases: Vec<usize> = match config.only {
        Some(k) => vec![k],
        None => (0..config.cases).collect(),
    };
    eprintln!(
        "gpu_differential: seed {:#x}, {} case(s), {} scenes ({} models), at most {} samples a case, {} overlapping triangles, on {}",
        config.seed,
        cases.len(),
        scenes,
        models.len(),
        config.max_samples,
        config.overlap_triangles,
        ctx.adapter.name
    );
    let mut tally = Tally::default();
    let mut scratch = None;
    for &k in &cases {
        let mut rng = Rng::for_case(config.seed, k);
        let scene = (first_scene + k) % scenes;
        let mut settings = random_settings(&mut rng, config.max_samples);
        let label = format!("case{k}");
        let rerun = format!(
            "RIGBLEND_DIFF_SEED={:#x} RIGBLEND_DIFF_CASE={k} cargo test --test gpu_differential",
            config.seed
        );
        let case_started = Instant::now();
        let meshes: Vec<Mesh>;
        let drawn = if scene < models.len() {
            let gpu_skinning = exact_gpu_skinning && rng.chance(0.5);
            match draw_model(&mut rng, &ctx, &mut models[scene], &settings, gpu_skinning) {
                Ok(Some(d)) => d,
                Ok(None) => {
                    tally
                        .skipped
                        .push(format!("{label}: {}: nothing posed", models[scene].name));
                    continue;
                }
                Err(e) => {
                    // A camera the framing refuses is not a raster question; anything else
                    // (posing, GPU skinning) fails the run.
                    let line = format!("{label} ({rerun}): {}: {e}", models[scene].name);
                    if e.contains("camera") {
                        tally.skipped.push(line);
                    } else {
                        eprintln!("FAILED {line}");
                        tally.failures.push(line);
                    }
                    continue;
                }
            }
        } else {
            let kind = SYNTHETIC[scene - models.len()];
            if let Synthetic::Overlap = kind {
                // Every triangle is visited once per tile of the frame on the GPU: keep the
                // grid a quarter of the budget.
                settings = random_settings(&mut rng, (config.max_samples / 4).max(1));
            }
            let mut view = identity_view(&mut rng);
            let mut camera = String::new();
            meshes = match kind {
                Synthetic::Large => large_triangles(&mut rng, &settings),
                Synthetic::Slivers => slivers(&mut rng, &settings),
                Synthetic::Overlap => overlapping(&mut rng, &settings, config.overlap_triangles),
                Synthetic::Guard => guard_band(&mut rng, &settings),
                Synthetic::Tiny => {
                    let (meshes, v, text) = tiny(&mut rng);
                    view = v;
                    camera = text;
                    meshes
                }
                Synthetic::Room => match room(&mut rng, &settings) {
                    Ok((meshes, v, text)) => {
                        view = v;
                        camera = text;
                        meshes
                    }
                    Err(e) => {
                        tally.skipped.push(format!("{label}: room: {e}"));
                        continue;
                    }
                },
                Synthetic::Soup => {
                    let meshes = soup(&mut rng);
                    let bounds = Aabb::from_points(&[Vec3::splat(-1.0), Vec3::splat(1.0)]);
                    match random_view(&mut rng, &bounds, &settings) {
                        Ok((v, text)) => {
                            view = v;
                            camera = format!(" camera {text}");
                        }
                        Err(e) => {
                            tally.skipped.push(format!("{label}: soup: {e}"));
                            continue;
                        }
                    }
                    meshes
                }
            };
            let items: Vec<DrawItem> = meshes.iter().map(Mesh::item).collect();
            let triangles: usize = meshes.iter().map(|m| m.indices.len() / 3).sum();
            Drawn {
                gpu_items: items.clone(),
                cpu_items: items,
                view,
                what: format!(
                    "synthetic {kind:?}: {triangles} triangles in {} items{camera}",
                    meshes.len()
                ),
            }
        };
        let background = match settings.background {
            Background::Opaque(c) => format!("opaque {:?}", c.to_array()),
            Background::Transparent => "transparent".to_owned(),
        };
        let drawn = Drawn {
            what: format!(
                "{}x{} ssaa {} {background}, {} (rerun: {rerun})",
                settings.width, settings.height, settings.ssaa, drawn.what
            ),
            ..drawn
        };
        let failures_before = tally.failures.len();
        compare_case(
            &ctx,
            &mut cpu_renderer,
            &mut renderer,
            &mut scratch,
            &label,
            &drawn,
            &settings,
            &mut tally,
        );
        tally.cases += 1;
        eprintln!(
            "{label}: {} in {:.2} s: {}",
            if tally.failures.len() == failures_before {
                "identical"
            } else {
                "MISMATCH"
            },
            case_started.elapsed().as_secs_f64(),
            drawn.what
        );
    }
    for line in &tally.skipped {
        eprintln!("skipped {line}");
    }
    eprintln!(
        "gpu_differential: {} cases run ({} GPU frames, {} samples, {} cases with coverage, {} skipped) in {:.1} s, seed {:#x}: {} mismatch(es)",
        tally.cases,
        tally.frames,
        tally.samples,
        tally.covered_cases,
        tally.skipped.len(),
        started.elapsed().as_secs_f64(),
        config.seed,
        tally.failures.len()
    );
    assert!(
        tally.failures.is_empty(),
        "CPU and GPU disagree (seed {:#x}):\n{}",
        config.seed,
        tally.failures.join("\n")
    );
    if config.only.is_none() && config.cases >= scenes {
        // A run that covers nothing tests nothing.
        assert!(
            tally.covered_cases * 2 >= tally.cases,
            "only {} of {} cases cover a sample",
            tally.covered_cases,
            tally.cases
        );
    }
}
