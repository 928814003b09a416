//! The raster stage: the frame contract both render paths implement, the camera, the
//! fixed-point raster and shading rules, and the CPU and GPU renderers.
//!
//! The frame types ([`DrawItem`] with host or GPU [`Vertices`], [`View`],
//! [`FrameSettings`], [`Background`], [`RenderOutput`]) and their one validation
//! ([`validate_frame`]) are shared by [`CpuRenderer`] and `GpuRenderer` (feature `gpu`), so
//! both give the same error for the same bad input. Files: `cpu.rs` and `gpu.rs` side by
//! side, `rules.rs` (snap, setup, coverage, depth) and `shade.rs` (shading, resolve) the
//! normative steps, `wgsl.rs` the constants and layouts the shaders in `shaders/raster/`
//! share with them. Typical use (or let [`crate::pipeline::FramePipeline`] do all of it):
//!
//! ```text
//!  posed primitives ──draw_items──▶ [DrawItem]          Aabb of all posed vertices
//!                                       │                  │ Camera::frame (or from_gltf)
//!                                       ▼                  ▼
//!                       CpuRenderer::render(items, camera.view(w, h), settings)
//!                                       ▼
//!                       RenderOutput ──▶ output::write_png / AnimationWriter (GIF, APNG, %04d)
//! ```
//!
//! # The raster and shading rules (normative)
//!
//! These are the rules of `docs/render-spec.md`, which both render paths implement; the
//! steps are public functions of [`rules`] and [`shade`]. Everything from the snap to the
//! visibility buffer is integer arithmetic, so the two paths agree exactly once their
//! snapped vertices agree; only f32 rounding before the snap and in shading can differ.
//! Every integer fits in i64/u64.
//!
//! **Frame input.** An ordered list of [`DrawItem`]s, checked by [`validate_frame`]. Triangle ids are global: item 0 has
//! ids `0..n0`, item 1 `n0..n0+n1`, and so on. The frame is rendered at `W × H` samples,
//! `W = width × ssaa`, `H = height × ssaa`, `ssaa ∈ {1, 2, 4}`, `W, H ≤ 16384`.
//!
//! **Camera (f32, CPU only).** `view_proj = perspective_rh(fov_y, W / H, near, far) *
//! look_at_rh(eye, target, up)` (depth [0, 1], NDC y up: in glam 0.34 these are
//! `camera::rh::proj::directx::perspective` and `camera::rh::view::look_at_mat4`;
//! `directx::perspective_infinite` without a far plane), handed to both paths as 16 f32.
//! Orthographic glTF cameras use `directx::orthographic(−h·W/H, h·W/H, −h, h, near, far)`,
//! `h = max(ymag, xmag·H/W)`, so `c.w = 1`. `up` is +Y for framed cameras and the node's +Y
//! for glTF cameras (see [`Camera::from_gltf`]).
//!
//! **Projection and snap (f32).** `c = view_proj * vec4(p, 1)`; a vertex is valid when
//! `c.w > 0` and `0 ≤ c.z / c.w ≤ 1`. `ndc = c.xyz / c.w`, `sx = (ndc.x * 0.5 + 0.5) * W`,
//! `sy = (0.5 - ndc.y * 0.5) * H`, `X = i32(floor(sx * 256 + 0.5))`, likewise `Y`,
//! `Z = min(u32(floor(ndc.z * 16777215 + 0.5)), 2^24 - 1)` (the `min` catches the f32 tie
//! that rounds `ndc.z = 1` up to `2^24`), each product and sum a separate f32 operation (no
//! fused multiply-add). A triangle is dropped when a vertex is invalid or has `|X|` or `|Y|`
//! above `2^22` (tested on the f32 value, before the conversion to i32).
//!
//! **Triangle setup (i64).** `A = (X1 - X0)(Y2 - Y0) - (Y1 - Y0)(X2 - X0)`; `A = 0` is
//! dropped. `front = (A < 0) != flip_winding` (glTF front faces are counter-clockwise in
//! NDC); back faces are dropped unless the material is double-sided. When `A < 0`, vertices
//! 1 and 2 are swapped (rasterisation order, `A > 0`). Edge `i → j` is top-left when
//! `dy < 0 || (dy == 0 && dx > 0)` (`dx = Xj - Xi`, `dy = Yj - Yi`, rasterisation order).
//!
//! **Coverage (i64).** Sample `(i, j)` has centre `(256 i + 128, 256 j + 128)`.
//! `E_ij(P) = (Xj - Xi)(Py - Yi) - (Yj - Yi)(Px - Xi)`, `w0 = E_12`, `w1 = E_20`,
//! `w2 = E_01` (they sum to `A`). Covered when every edge has `w > 0`, or `w == 0` and the
//! edge is top-left. Only samples in the clamped bounding box are visited; the visiting
//! order does not matter.
//!
//! **Depth and visibility (i64).** `b1 = (w1 << 16) / A`, `b2 = (w2 << 16) / A`,
//! `z = clamp(Z0 + ((b1 (Z1 - Z0) + b2 (Z2 - Z0)) >> 16), 0, 2^24 - 1)` (rasterisation
//! order, arithmetic shift), `key = (z << 32) | triangle_id`. Each sample keeps the minimum
//! key; empty is `u64::MAX`. (The GPU may split this into a depth pass and an id pass.)
//!
//! **Shading (f32).** Recompute `w0, w1, w2` and `A` as above, then map the weights back to
//! the original vertex order (when setup swapped 1 and 2: `(w0, w2, w1)`). `b_i = f32(w_i) /
//! f32(A)`, `bp_i = b_i / c_i.w`, `bp_i /= bp_0 + bp_1 + bp_2`. Normals, `TEXCOORD_0` and
//! vertex colours are interpolated with `bp`. `n = normalize(Σ bp_i n_i)`, or without normals
//! the face normal `normalize(cross(p1 - p0, p2 - p0))` (original order, world space),
//! negated when `flip_winding`; a zero-length (or non-finite) vector normalises to 0.
//! A visible back face (double-sided) uses `-n`. `light = 0.30 + 0.75 max(n·L1, 0) +
//! 0.25 max(n·L2, 0)` with `L1, L2 = normalize(0.4, 0.7, 0.6), normalize(-0.6, -0.2, 0.5)`
//! in camera space, turned into world space once per frame ([`View::light_dirs`]).
//! `base = factor × texture(uv, λ) × vertex_colour` (texture 1 without a texture or
//! without the `TEXCOORD` set it names, colour 1 without `COLOR_0`), `rgb = base.rgb ×
//! light`.
//!
//! **Alpha.** `a = base.a`. `OPAQUE`, and `MASK` with `a ≥ alphaCutoff`, hide what is
//! behind; `MASK` below the cutoff is skipped; `BLEND` composites with `clamp(a, 0, 1)`.
//! Frames with such materials are depth peeled by the visibility keys: layer `m + 1` is the
//! least key `> k_m` at a sample still open, up to [`shade::MAX_LAYERS`], composited front
//! to back with "over" in f32 ([`shade::Composite`]); samples open after the last layer are
//! counted in [`RenderOutput::unresolved_samples`]. Frames without them take one layer and
//! no extra pass.
//!
//! **Shading models** ([`FrameSettings::shading`], [`Shading`]): `Lambert` is the rule
//! above plus emission; `Unlit` (and any `KHR_materials_unlit` material) the base colour;
//! `Normals` `n · 0.5 + 0.5`; `Pbr` the glTF BRDF appendix (GGX, height-correlated Smith,
//! Fresnel-Schlick; metallic-roughness and occlusion textures) under the bundled light rig
//! with a per-frame directional viewer ([`View::viewer_direction`]), see
//! [`shade::pbr_colour`] and `docs/render-spec.md`.
//!
//! **Texture coordinates and level of detail.** Each vertex's coordinate of the
//! reference's set (0 or 1) goes through its `KHR_texture_transform` matrix on the CPU
//! ([`crate::scene::UvTransform::apply`]), then is interpolated. `λ` comes from the
//! coordinates at the next sample right and below (same triangle, exact edge functions):
//! `λ = 0.5 · log2a(max(|dx·size|², |dy·size|²))` with the exact chord approximation
//! [`shade::log2_approx`]. `λ ≤ 0` magnifies (level 0, `magFilter`); otherwise `minFilter`
//! picks level 0, the nearest level or two blended levels of the mip chain built at load
//! ([`crate::scene::Image::build_mips`]); see [`shade::sample_texture_lod`].
//!
//! **Texture sampling** (within one level). Texel bytes are decoded through [`srgb::decode_table`] (alpha is
//! `a / 255`). Bilinear: `x = u w - 0.5`, `x0 = floor(x)`, `fx = x - x0` (likewise y), the
//! four texels wrapped per axis, `(t00 (1 - fx) + t10 fx)(1 - fy) + (t01 (1 - fx) + t11 fx)
//! fy`. Nearest: `floor(u w)` wrapped. Floored coordinates become i32 texel indices by a
//! saturating conversion (`≥ 2^31 → 2^31 − 1`, `< −2^31 → −2^31`, NaN → 0;
//! [`shade::texel_coordinate`]), bilinear `x0`, `y0` then at most `2^31 − 2`. Repeat
//! `((i % w) + w) % w`; clamp `clamp(i, 0, w - 1)`; mirrored repeat
//! `m = ((i % 2w) + 2w) % 2w`, then `m < w ? m : 2w - 1 - m`.
//!
//! **Quantisation and resolve (integer).** `L = u32(floor(clamp(c, 0, 1) * 65535 + 0.5))`
//! per channel; background samples take the background colour's `L`. With `n = ssaa²`:
//! opaque background `avg = (Σ L + n / 2) / n`, alpha 255; transparent background
//! `avg = (Σ L + k / 2) / k` over the `k` covered samples (0 when `k = 0`), alpha
//! `(k · 255 + n / 2) / n` (with translucent samples, the alpha-weighted form of
//! [`shade::resolve_pixel_alpha`], equal to it for opaque ones). Output
//! `SRGB_ENCODE[avg >> 4]` ([`srgb::encode_table`]).

use glam::{Mat4, Vec2, Vec3, Vec4};

use crate::scene::{Image, Material};

mod camera;
mod cpu;
mod error;
#[cfg(feature = "gpu")]
mod gpu;
#[cfg(all(test, feature = "gpu"))]
mod gpu_arith;
mod items;
#[doc(hidden)]
pub mod rules;
#[doc(hidden)]
pub mod shade;
pub mod srgb;
mod validate;
#[cfg(feature = "gpu")]
mod wgsl;

pub use camera::{Aabb, Camera, Framing, Projection};
pub use cpu::{render_cpu, CpuRenderer};
#[doc(hidden)]
pub use cpu::{shade_triangle_sample, snapped_vertices, FrameShade};
pub use error::RenderError;
#[cfg(feature = "gpu")]
pub use gpu::{FramePass, FrameUploads, GpuRenderer, GpuSequence, RasterMode, VisibilityPath};
pub(crate) use items::extend_draw_items;
#[cfg(feature = "gpu")]
pub use items::skinned_draw_items;
#[cfg(feature = "gpu")]
pub use items::skinned_draw_items_with_host;
pub use items::{draw_items, material_maps, posed_bounds, primitive_material};
pub use validate::{
    frame_raster_work, validate_frame, MAX_COLOR_MAGNITUDE, MAX_TRIANGLES, MAX_UV_MAGNITUDE,
};

/// Where a draw item's world-space vertices are.
#[derive(Clone, Copy, Debug)]
pub enum Vertices<'a> {
    /// Host slices (the CPU poser's output, or a caller's).
    Host {
        /// World-space positions.
        positions: &'a [Vec3],
        /// World-space normals (need not be unit length); without them shading uses the
        /// face normal.
        normals: Option<&'a [Vec3]>,
    },
    /// A buffer of `skin::SkinnedVertex { position: [f32; 4], normal: [f32; 4] }` written
    /// by the GPU skinner (usage must include `COPY_SRC`); the GPU renderer copies it on the
    /// device, the CPU renderer rejects it.
    #[cfg(feature = "gpu")]
    Device {
        /// The skinner's output buffer.
        buffer: &'a wgpu::Buffer,
        /// Number of vertices in it.
        vertex_count: u32,
        /// Whether its normals are meaningful (the primitive has normals); otherwise the
        /// face normal is used, as on the CPU path.
        has_normals: bool,
    },
}

impl Vertices<'_> {
    /// Number of vertices.
    #[must_use]
    pub fn count(&self) -> usize {
        match self {
            Vertices::Host { positions, .. } => positions.len(),
            #[cfg(feature = "gpu")]
            Vertices::Device { vertex_count, .. } => *vertex_count as usize,
        }
    }

    /// Whether the vertices carry normals.
    #[must_use]
    pub fn has_normals(&self) -> bool {
        match self {
            Vertices::Host { normals, .. } => normals.is_some(),
            #[cfg(feature = "gpu")]
            Vertices::Device { has_normals, .. } => *has_normals,
        }
    }
}

/// One drawable triangle list of a frame: world-space vertices plus what shading needs.
/// Both renderers take the same items; [`validate_frame`] states the rules they check.
///
/// All per-vertex slices that are present have one entry per vertex; `indices` has 3
/// entries per triangle, each below the vertex count.
#[derive(Clone, Copy, Debug)]
pub struct DrawItem<'a> {
    /// World-space positions and normals, on the host or on the GPU.
    pub vertices: Vertices<'a>,
    /// `TEXCOORD_0`.
    pub uvs: Option<&'a [Vec2]>,
    /// `TEXCOORD_1` (read by a texture whose `texcoord` is 1).
    pub uvs1: Option<&'a [Vec2]>,
    /// Linear RGBA vertex colours (`COLOR_0`).
    pub colors: Option<&'a [Vec4]>,
    /// World-space tangents (xyz, w = ±1 the handedness) of a normal-mapped primitive;
    /// the normal texture is applied only with them (and with normals). GPU-skinned items
    /// (`Vertices::Device`, feature `gpu`) carry none yet.
    pub tangents: Option<&'a [Vec4]>,
    /// Triangle list, 3 indices per triangle.
    pub indices: &'a [u32],
    /// Material: base colour factor, sampler of the base colour texture, double-sided flag.
    pub material: &'a Material,
    /// The base colour texture's image (sRGB bytes), sampled as `material`'s
    /// `base_color_texture` says.
    pub texture: Option<&'a Image>,
    /// The images of the material's other textures, sampled as its `emissive_texture`,
    /// `metallic_roughness_texture` and `occlusion_texture` say.
    pub maps: MaterialMaps<'a>,
    /// Reverses which winding is front-facing (an unskinned mesh whose node world matrix
    /// has a negative determinant).
    pub flip_winding: bool,
}

/// The images of a draw item's textures other than the base colour.
#[derive(Clone, Copy, Debug, Default)]
pub struct MaterialMaps<'a> {
    /// Emissive texture (sRGB bytes).
    pub emissive: Option<&'a Image>,
    /// Metallic-roughness texture (linear bytes: roughness green, metallic blue).
    pub metallic_roughness: Option<&'a Image>,
    /// Occlusion texture (linear bytes: red).
    pub occlusion: Option<&'a Image>,
    /// Tangent-space normal texture (linear bytes: xyz = 2 · rgb − 1).
    pub normal: Option<&'a Image>,
}

impl<'a> DrawItem<'a> {
    /// The host positions, or an empty slice for GPU vertices.
    #[must_use]
    pub fn positions(&self) -> &'a [Vec3] {
        match self.vertices {
            Vertices::Host { positions, .. } => positions,
            #[cfg(feature = "gpu")]
            Vertices::Device { .. } => &[],
        }
    }

    /// The host normals, if any (`None` for GPU vertices).
    #[must_use]
    pub fn normals(&self) -> Option<&'a [Vec3]> {
        match self.vertices {
            Vertices::Host { normals, .. } => normals,
            #[cfg(feature = "gpu")]
            Vertices::Device { .. } => None,
        }
    }
}

/// What samples that no triangle covers show.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Background {
    /// An opaque colour, linear RGBA (alpha is ignored: the output alpha is 255).
    Opaque(Vec4),
    /// Transparent: alpha is the covered fraction of each pixel.
    Transparent,
}

impl Default for Background {
    /// An opaque mid-dark grey (linear 0.2).
    fn default() -> Self {
        Background::Opaque(Vec4::new(0.2, 0.2, 0.2, 1.0))
    }
}

/// Size and antialiasing of one frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FrameSettings {
    /// Output width in pixels.
    pub width: u32,
    /// Output height in pixels.
    pub height: u32,
    /// Supersampling factor per axis: 1, 2 or 4 (`ssaa²` samples per pixel).
    pub ssaa: u32,
    /// Background of uncovered samples.
    pub background: Background,
    /// Work budgets of the frame (checked by [`validate_frame`]).
    pub limits: RenderLimits,
    /// The shading model.
    pub shading: Shading,
}

/// The shading model of a frame (`docs/render-spec.md`, "Shading").
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Shading {
    /// Ambient plus two diffuse lights times the base colour, plus emission.
    #[default]
    Lambert,
    /// glTF metallic-roughness (GGX, Smith height-correlated visibility, Fresnel-Schlick)
    /// under the default light rig (sky/ground environment, key and fill lights), times
    /// occlusion, plus emission.
    Pbr,
    /// The base colour alone.
    Unlit,
    /// The shading normal as a colour, `n · 0.5 + 0.5`.
    Normals,
}

impl Shading {
    /// The WGSL code of the mode.
    #[must_use]
    pub fn code(self) -> u32 {
        match self {
            Self::Lambert => 0,
            Self::Pbr => 1,
            Self::Unlit => 2,
            Self::Normals => 3,
        }
    }
}

impl Default for FrameSettings {
    /// 512 × 512, 2 × 2 supersampling, the default background and limits.
    fn default() -> Self {
        Self {
            width: 512,
            height: 512,
            ssaa: 2,
            background: Background::default(),
            limits: RenderLimits::default(),
            shading: Shading::default(),
        }
    }
}

/// Per-frame raster budgets, so that a small file cannot make one frame take unbounded
/// time (a million triangles stacked over the whole frame, say).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RenderLimits {
    /// Most raster work in one frame: the sum, over the triangles that survive setup
    /// (valid vertices, not degenerate, not culled), of the samples in their bounding box
    /// clamped to the frame, which is what both renderers visit. Frames with device
    /// vertices (GPU skinning output, whose positions are not on the host) are counted on
    /// the GPU with the same rules before the raster runs; see
    /// [`frame_raster_work`]. The budget counts one layer: a frame with `MASK` or `BLEND`
    /// materials rasterises up to [`shade::MAX_LAYERS`] layers (each over the same boxes).
    pub max_raster_work: u64,
}

impl RenderLimits {
    /// The default [`RenderLimits::max_raster_work`]: 2³⁰ samples, 64 full layers of a
    /// 2048 × 2048 frame at ssaa 2; every sample and feature model needs far less.
    pub const DEFAULT_MAX_RASTER_WORK: u64 = 1 << 30;

    /// No budget.
    #[must_use]
    pub fn unlimited() -> Self {
        Self {
            max_raster_work: u64::MAX,
        }
    }
}

impl Default for RenderLimits {
    fn default() -> Self {
        Self {
            max_raster_work: Self::DEFAULT_MAX_RASTER_WORK,
        }
    }
}

impl FrameSettings {
    /// Largest sample-grid side (`width * ssaa`, `height * ssaa`): keeps every fixed-point
    /// product of the raster within i64 (see the module docs).
    pub const MAX_SAMPLE_SIDE: u32 = 16384;

    /// Sample-grid width `W = width * ssaa`.
    #[must_use]
    pub fn sample_width(&self) -> u32 {
        self.width.saturating_mul(self.ssaa)
    }

    /// Sample-grid height `H = height * ssaa`.
    #[must_use]
    pub fn sample_height(&self) -> u32 {
        self.height.saturating_mul(self.ssaa)
    }
}

/// The per-frame camera data both render paths receive.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct View {
    /// `projection * look_at_rh(eye, target, up)`, depth range [0, 1]; the projection is
    /// perspective or orthographic ([`Projection`]).
    pub view_proj: Mat4,
    /// The two unit light directions (towards the lights) in world space.
    pub light_dirs: [Vec3; 2],
}

impl View {
    /// The unit world-space direction towards the viewer used by [`Shading::Pbr`]: the
    /// camera's backward axis, `normalize(unproject(0, 0, 0) − unproject(0, 0, 0.5))`
    /// (a directional viewer, the same for every sample), computed once per frame on the
    /// CPU for both paths. Zero when `view_proj` is not invertible.
    #[must_use]
    pub fn viewer_direction(&self) -> Vec3 {
        let inverse = self.view_proj.inverse();
        let near = inverse * Vec4::new(0.0, 0.0, 0.0, 1.0);
        let mid = inverse * Vec4::new(0.0, 0.0, 0.5, 1.0);
        let d = near.truncate() / near.w - mid.truncate() / mid.w;
        shade::normalize_or_zero(d)
    }
}

/// A rendered frame.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RenderOutput {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// `width * height * 4` bytes, rows top to bottom, sRGB colour, straight alpha.
    pub rgba8: Vec<u8>,
    /// Sample-level visibility keys (`W * H = width*ssaa × height*ssaa`, rows top to
    /// bottom): `(depth << 32) | triangle_id`, `u64::MAX` = empty. With translucent
    /// materials this is the nearest layer.
    pub visibility: Vec<u64>,
    /// Samples whose [`shade::MAX_LAYERS`] nearest layers were all see-through (`BLEND`, or
    /// `MASK` below the cutoff): what lies behind them was not composited and the
    /// background shows there instead. 0 for frames without such materials.
    pub unresolved_samples: u64,
}
