//! Shading of covered samples, texture sampling, quantisation and the SSAA resolve.
//!
//! Each step is a small public function so that the GPU tests can compare intermediate
//! values with the shader's.

use glam::{Vec2, Vec3, Vec4};

use crate::scene::{AlphaMode, Filter, Image, MinFilter, TextureRef, Wrap};

use super::rules::TriangleSetup;
use super::Background;

/// Ambient term of the light.
pub const AMBIENT: f32 = 0.30;
/// Weight of the key light `L1`.
pub const KEY_WEIGHT: f32 = 0.75;
/// Weight of the fill light `L2`.
pub const FILL_WEIGHT: f32 = 0.25;

/// Unnormalised camera-space direction towards the key light (x right, y up, z towards the
/// viewer).
pub const KEY_LIGHT_CAMERA: Vec3 = Vec3::new(0.4, 0.7, 0.6);
/// Unnormalised camera-space direction towards the fill light.
pub const FILL_LIGHT_CAMERA: Vec3 = Vec3::new(-0.6, -0.2, 0.5);

/// Wraps a texel index into `0..size` (`size > 0`).
#[inline]
#[must_use]
pub fn wrap_index(i: i32, size: i32, wrap: Wrap) -> i32 {
    match wrap {
        Wrap::Repeat => ((i % size) + size) % size,
        Wrap::ClampToEdge => i.clamp(0, size - 1),
        Wrap::MirroredRepeat => {
            let period = 2 * size;
            let m = ((i % period) + period) % period;
            if m < size {
                m
            } else {
                period - 1 - m
            }
        }
    }
}

/// The texel index of a floored texture coordinate (`floor(u * w)`, or the bilinear `x0`):
/// the saturating conversion to i32 of the render spec, Rust's `as i32`. Values of 2^31 and
/// above give `i32::MAX`, values below -2^31 give `i32::MIN` and NaN gives 0, so UVs far
/// outside [0, 1] (or not finite) still pick a defined texel. The shader writes the same
/// rule out (WGSL's own conversion leaves NaN undefined and saturates differently).
#[inline]
#[must_use]
pub fn texel_coordinate(x: f32) -> i32 {
    x as i32
}

/// How a texture is sampled.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct Sampler {
    /// Wrap in u.
    pub wrap_u: Wrap,
    /// Wrap in v.
    pub wrap_v: Wrap,
    /// Magnification filter.
    pub filter: Filter,
    /// Minification filter.
    pub min_filter: MinFilter,
}

impl From<&TextureRef> for Sampler {
    fn from(t: &TextureRef) -> Self {
        Self {
            wrap_u: t.wrap_u,
            wrap_v: t.wrap_v,
            filter: t.filter,
            min_filter: t.min_filter,
        }
    }
}

/// One level of a texture: `width × height` sRGB RGBA8 texels.
#[derive(Clone, Copy, Debug)]
pub struct TexelLevel<'a> {
    /// Width (> 0).
    pub width: u32,
    /// Height (> 0).
    pub height: u32,
    /// `width * height * 4` bytes.
    pub rgba8: &'a [u8],
}

impl<'a> TexelLevel<'a> {
    /// Level `k` of `image` (0 is the image itself; `k` at most `image.mips.len()`).
    #[must_use]
    pub fn of(image: &'a Image, k: usize) -> Self {
        match k.checked_sub(1).and_then(|m| image.mips.get(m)) {
            Some(m) => Self {
                width: m.width,
                height: m.height,
                rgba8: &m.rgba8,
            },
            None => Self {
                width: image.width,
                height: image.height,
                rgba8: &image.rgba8,
            },
        }
    }
}

/// One decoded texel (linear RGB through the decode table, alpha `a / 255`).
#[inline]
fn texel(level: &TexelLevel, x: i32, y: i32, decode: &[f32; 256]) -> Vec4 {
    // x and y are wrapped into range by the caller.
    let at = (y as usize * level.width as usize + x as usize) * 4;
    let px = &level.rgba8[at..at + 4];
    Vec4::new(
        decode[px[0] as usize],
        decode[px[1] as usize],
        decode[px[2] as usize],
        f32::from(px[3]) / 255.0,
    )
}

/// Samples level 0 of `image` at `uv` with the magnification filter. The image must have
/// a non-zero size and `width * height * 4` bytes (the renderer checks this before
/// shading).
#[must_use]
pub fn sample_texture(image: &Image, uv: Vec2, sampler: Sampler, decode: &[f32; 256]) -> Vec4 {
    sample_level(
        &TexelLevel::of(image, 0),
        uv,
        sampler,
        sampler.filter,
        decode,
    )
}

/// Samples one level at `uv` with `filter` and the sampler's wrap modes.
#[must_use]
pub fn sample_level(
    level: &TexelLevel,
    uv: Vec2,
    sampler: Sampler,
    filter: Filter,
    decode: &[f32; 256],
) -> Vec4 {
    let w = level.width as i32;
    let h = level.height as i32;
    match filter {
        Filter::Nearest => {
            // The conversion saturates (and maps NaN to 0), so the wrap never sees overflow.
            let x = wrap_index(
                texel_coordinate((uv.x * w as f32).floor()),
                w,
                sampler.wrap_u,
            );
            let y = wrap_index(
                texel_coordinate((uv.y * h as f32).floor()),
                h,
                sampler.wrap_v,
            );
            texel(level, x, y, decode)
        }
        Filter::Linear => {
            let x = uv.x * w as f32 - 0.5;
            let y = uv.y * h as f32 - 0.5;
            let x0f = x.floor();
            let y0f = y.floor();
            let fx = x - x0f;
            let fy = y - y0f;
            // Saturated to keep `+ 1` from overflowing.
            let x0 = texel_coordinate(x0f).min(i32::MAX - 1);
            let y0 = texel_coordinate(y0f).min(i32::MAX - 1);
            let xa = wrap_index(x0, w, sampler.wrap_u);
            let xb = wrap_index(x0 + 1, w, sampler.wrap_u);
            let ya = wrap_index(y0, h, sampler.wrap_v);
            let yb = wrap_index(y0 + 1, h, sampler.wrap_v);
            let t00 = texel(level, xa, ya, decode);
            let t10 = texel(level, xb, ya, decode);
            let t01 = texel(level, xa, yb, decode);
            let t11 = texel(level, xb, yb, decode);
            (t00 * (1.0 - fx) + t10 * fx) * (1.0 - fy) + (t01 * (1.0 - fx) + t11 * fx) * fy
        }
    }
}

/// The render spec's `log2` approximation, exact in f32 on both paths: for `x ≥ 0` (or
/// +∞) with IEEE exponent field `e` and mantissa `m ∈ [1, 2)` (the fraction bits under
/// exponent 0), `(e − 127) + (m − 1)`; piecewise linear, equal to `log2 x` at powers of
/// two. NaN gives 0. (Subnormals and 0 give values at or below −126.)
#[inline]
#[must_use]
pub fn log2_approx(x: f32) -> f32 {
    if x.is_nan() {
        return 0.0;
    }
    let bits = x.to_bits() & 0x7fff_ffff;
    let e = (bits >> 23) as i32 - 127;
    let m = f32::from_bits((bits & 0x007f_ffff) | 0x3f80_0000);
    e as f32 + (m - 1.0)
}

/// The level of detail of a texture lookup from the texture-coordinate differences to
/// the next sample right (`dx`) and below (`dy`), for a level-0 size of `width × height`:
/// `λ = 0.5 · log2_approx(max(|dx · size|², |dy · size|²))`, squares summed `x·x + y·y`.
/// NaN differences give `λ = 0`.
#[inline]
#[must_use]
pub fn texture_lod(dx: Vec2, dy: Vec2, width: u32, height: u32) -> f32 {
    let (w, h) = (width as f32, height as f32);
    let (ax, ay) = (dx.x * w, dx.y * h);
    let (bx, by) = (dy.x * w, dy.y * h);
    let rx = ax * ax + ay * ay;
    let ry = bx * bx + by * by;
    // NaN in either gives NaN here (`max` would drop it), so λ = 0.
    let rho2 = if rx.is_nan() || ry.is_nan() {
        f32::NAN
    } else if rx >= ry {
        rx
    } else {
        ry
    };
    0.5 * log2_approx(rho2)
}

/// Samples `image` at `uv` with level of detail `lod` (from [`texture_lod`], never NaN): `lod ≤ 0`
/// is magnification (level 0, the magnification filter); otherwise the minification
/// filter chooses: level 0 (`NEAREST`, `LINEAR`), level `min(floor(lod + 0.5), n)`
/// (`*_MIPMAP_NEAREST`) or levels `d = floor(c)` and `min(d + 1, n)` blended
/// `s_d (1 − f) + s_{d+1} f` with `c = min(lod, n)`, `f = c − d` (`*_MIPMAP_LINEAR`),
/// `n = image.mips.len()`.
#[must_use]
pub fn sample_texture_lod(
    image: &Image,
    uv: Vec2,
    lod: f32,
    sampler: Sampler,
    decode: &[f32; 256],
) -> Vec4 {
    if lod <= 0.0 {
        return sample_level(
            &TexelLevel::of(image, 0),
            uv,
            sampler,
            sampler.filter,
            decode,
        );
    }
    let filter = sampler.min_filter.level_filter();
    let top = image.mips.len() as f32;
    if !sampler.min_filter.uses_mipmaps() {
        return sample_level(&TexelLevel::of(image, 0), uv, sampler, filter, decode);
    }
    if !sampler.min_filter.blends_levels() {
        let d = (lod + 0.5).floor().min(top) as usize;
        return sample_level(&TexelLevel::of(image, d), uv, sampler, filter, decode);
    }
    let c = lod.min(top);
    let d0 = c.floor();
    let f = c - d0;
    let d = d0 as usize;
    let d1 = (d + 1).min(image.mips.len());
    let s0 = sample_level(&TexelLevel::of(image, d), uv, sampler, filter, decode);
    let s1 = sample_level(&TexelLevel::of(image, d1), uv, sampler, filter, decode);
    s0 * (1.0 - f) + s1 * f
}

/// The edge weights of a covered sample in the triangle's original vertex order: undoes
/// the 1↔2 swap of triangle setup (`w0` stays, `w1` and `w2` exchange).
#[inline]
#[must_use]
pub fn original_order_weights(tri: &TriangleSetup, w: [i64; 3]) -> [i64; 3] {
    if tri.swapped {
        [w[0], w[2], w[1]]
    } else {
        w
    }
}

/// Perspective-correct barycentrics from original-order edge weights, the triangle's
/// (positive) area and the three clip-space `w`.
#[inline]
#[must_use]
pub fn perspective_barycentrics(w: [i64; 3], area: i64, clip_w: [f32; 3]) -> [f32; 3] {
    let a = area as f32;
    let b = w.map(|wi| wi as f32 / a);
    let bp = [b[0] / clip_w[0], b[1] / clip_w[1], b[2] / clip_w[2]];
    let s = bp[0] + bp[1] + bp[2];
    [bp[0] / s, bp[1] / s, bp[2] / s]
}

/// `v / |v|`, or zero when `v` has zero or non-finite length (then only the ambient term
/// lights the sample).
#[inline]
#[must_use]
pub fn normalize_or_zero(v: Vec3) -> Vec3 {
    let len = v.length();
    if len > 0.0 && len.is_finite() {
        v / len
    } else {
        Vec3::ZERO
    }
}

/// The face normal of a world-space triangle in original vertex order, negated when
/// `flip_winding` (a mirroring transform reversed the cross product's direction).
#[inline]
#[must_use]
pub fn face_normal(p: [Vec3; 3], flip_winding: bool) -> Vec3 {
    let n = normalize_or_zero((p[1] - p[0]).cross(p[2] - p[0]));
    if flip_winding {
        -n
    } else {
        n
    }
}

/// The normal-mapped shading normal of the render spec: with `n` the unit interpolated
/// normal, `t` the interpolated tangent (xyz, w the interpolated handedness) and `m` the
/// normal texture's linear texel,
/// `T = normalize(t − n (n·t))`, `B = cross(n, T) · (w < 0 ? −1 : 1)`,
/// `x = (2 m.r − 1) · scale`, `y = (2 m.g − 1) · scale`, `z = 2 m.b − 1`,
/// `normalize((T x + B y) + n z)` (`normalize` as [`normalize_or_zero`]).
#[inline]
#[must_use]
pub fn perturbed_normal(n: Vec3, t: Vec4, m: Vec4, scale: f32) -> Vec3 {
    let t3 = t.truncate();
    let tangent = normalize_or_zero(t3 - n * n.dot(t3));
    let sign = if t.w < 0.0 { -1.0 } else { 1.0 };
    let bitangent = n.cross(tangent) * sign;
    let x = (m.x * 2.0 - 1.0) * scale;
    let y = (m.y * 2.0 - 1.0) * scale;
    let z = m.z * 2.0 - 1.0;
    normalize_or_zero((tangent * x + bitangent * y) + n * z)
}

/// `0.30 + 0.75 max(n·L1, 0) + 0.25 max(n·L2, 0)`.
#[inline]
#[must_use]
pub fn light_intensity(n: Vec3, light_dirs: &[Vec3; 2]) -> f32 {
    AMBIENT
        + KEY_WEIGHT * n.dot(light_dirs[0]).max(0.0)
        + FILL_WEIGHT * n.dot(light_dirs[1]).max(0.0)
}

/// Irradiance of the key light of the PBR light rig (white, direction `L1`).
pub const PBR_KEY: f32 = 2.4;
/// Irradiance of the fill light of the PBR light rig (white, direction `L2`).
pub const PBR_FILL: f32 = 0.8;
/// Radiance of the PBR environment straight up (+Y, the sky).
pub const PBR_SKY: Vec3 = Vec3::new(0.62, 0.68, 0.78);
/// Radiance of the PBR environment straight down (−Y, the ground).
pub const PBR_GROUND: Vec3 = Vec3::new(0.22, 0.20, 0.18);
/// `1 / π` as f32.
pub const INV_PI: f32 = std::f32::consts::FRAC_1_PI;

/// The specular reflectance at normal incidence of a dielectric (`F0` of the glTF BRDF at
/// metallic 0).
pub const DIELECTRIC_F0: f32 = 0.04;

/// What the PBR rule reads of a material at one sample (all linear).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PbrInputs {
    /// Base colour (RGB).
    pub base: Vec3,
    /// Metallic in [0, 1].
    pub metallic: f32,
    /// Perceptual roughness in [0, 1].
    pub roughness: f32,
    /// Ambient occlusion in [0, 1].
    pub occlusion: f32,
}

/// The sky/ground environment in direction `d`:
/// `ground + (sky − ground) · (0.5 · d.y + 0.5)`.
#[inline]
#[must_use]
pub fn environment(d: Vec3) -> Vec3 {
    let t = 0.5 * d.y + 0.5;
    PBR_GROUND + (PBR_SKY - PBR_GROUND) * t
}

/// `1 − x`, then `x⁵` by multiplications: `((y·y)·(y·y))·y` with `y = 1 − x`.
#[inline]
#[must_use]
pub fn one_minus_pow5(x: f32) -> f32 {
    let y = 1.0 - x;
    let y2 = y * y;
    (y2 * y2) * y
}

/// One directional light's contribution of the glTF BRDF (appendix B of the glTF 2.0
/// specification): `(diffuse + specular) · E · n·l` with Fresnel-Schlick, the GGX
/// distribution and the height-correlated Smith visibility; 0 when `n·l ≤ 0`.
#[must_use]
#[allow(clippy::similar_names)]
pub fn pbr_light(
    n: Vec3,
    v: Vec3,
    l: Vec3,
    irradiance: f32,
    c_diff: Vec3,
    f0: Vec3,
    a2: f32,
) -> Vec3 {
    let n_dot_l = n.dot(l);
    if n_dot_l <= 0.0 {
        return Vec3::ZERO;
    }
    let n_dot_v = n.dot(v).max(0.0);
    let h = normalize_or_zero(l + v);
    let n_dot_h = n.dot(h).max(0.0);
    let v_dot_h = v.dot(h).max(0.0);
    let fresnel = f0 + (Vec3::ONE - f0) * one_minus_pow5(v_dot_h);
    let x = n_dot_h * n_dot_h;
    let d = (1.0 - x) + a2 * x;
    let distribution = (a2 * INV_PI) / (d * d);
    let gv = (n_dot_l * n_dot_l) * (1.0 - a2) + a2;
    let gl = (n_dot_v * n_dot_v) * (1.0 - a2) + a2;
    let visibility = 0.5 / (n_dot_l * gl.sqrt() + n_dot_v * gv.sqrt());
    let specular = fresnel * (distribution * visibility);
    let diffuse = (Vec3::ONE - fresnel) * (c_diff * INV_PI);
    (diffuse + specular) * (irradiance * n_dot_l)
}

/// The PBR rule of the render spec for unit normal `n` and unit viewer direction `v`
/// (emission not included): environment `hemi(n) · c_diff + hemi(r) · F_env` plus the key
/// and fill lights, times occlusion.
#[must_use]
pub fn pbr_colour(n: Vec3, v: Vec3, light_dirs: &[Vec3; 2], m: &PbrInputs) -> Vec3 {
    let metallic = m.metallic.clamp(0.0, 1.0);
    let roughness = m.roughness.clamp(0.0, 1.0);
    let a = roughness * roughness;
    let a2 = a * a;
    let c_diff = m.base * (1.0 - metallic);
    let f0 = Vec3::splat(DIELECTRIC_F0 * (1.0 - metallic)) + m.base * metallic;
    let n_dot_v = n.dot(v).max(0.0);
    // The reflected view direction r = 2 (n·v) n − v.
    let r = n * (2.0 * n_dot_v) - v;
    let gloss = Vec3::splat(1.0 - roughness).max(f0);
    let f_env = f0 + (gloss - f0) * one_minus_pow5(n_dot_v);
    let env_diffuse = environment(n) * c_diff;
    let env_specular = environment(r) * f_env;
    let key = pbr_light(n, v, light_dirs[0], PBR_KEY, c_diff, f0, a2);
    let fill = pbr_light(n, v, light_dirs[1], PBR_FILL, c_diff, f0, a2);
    (((env_diffuse + key) + env_specular) + fill) * m.occlusion.clamp(0.0, 1.0)
}

/// The largest 16-bit level of a quantised linear channel.
pub const LEVEL_MAX: f32 = 65535.0;

/// A linear colour channel as a 16-bit level: `floor(clamp(c, 0, 1) * 65535 + 0.5)`
/// (NaN becomes 0).
#[inline]
#[must_use]
pub fn quantize(c: f32) -> u32 {
    // `clamp` keeps NaN, which the saturating cast then maps to 0.
    (c.clamp(0.0, 1.0) * LEVEL_MAX + 0.5).floor() as u32
}

/// The 16-bit levels of the background colour (zero for a transparent background).
#[must_use]
pub fn background_levels(background: &Background) -> [u32; 3] {
    match background {
        Background::Opaque(c) => [quantize(c.x), quantize(c.y), quantize(c.z)],
        Background::Transparent => [0; 3],
    }
}

/// Resolves one pixel from the sum of its covered samples' 16-bit levels, the number of
/// covered samples and the samples per pixel `n = ssaa²`, then encodes it through the
/// 4096-entry sRGB table.
#[must_use]
pub fn resolve_pixel(
    covered_sum: [u32; 3],
    covered: u32,
    samples: u32,
    background: &Background,
    encode: &[u8],
) -> [u8; 4] {
    let mut out = [0u8; 4];
    match background {
        Background::Opaque(_) => {
            let bg = background_levels(background);
            let empty = samples - covered;
            for ch in 0..3 {
                let sum = covered_sum[ch] + empty * bg[ch];
                out[ch] = encode[(((sum + samples / 2) / samples) >> 4) as usize];
            }
            out[3] = 255;
        }
        Background::Transparent => {
            for ch in 0..3 {
                // No covered sample: colour 0 (the pixel is fully transparent anyway).
                let avg = (covered_sum[ch] + covered / 2)
                    .checked_div(covered)
                    .unwrap_or(0);
                out[ch] = encode[(avg >> 4) as usize];
            }
            out[3] = ((covered * 255 + samples / 2) / samples) as u8;
        }
    }
    out
}

/// Most layers a sample composites (spec: "Alpha"): the nearest surface and up to three
/// behind it. A sample whose `MAX_LAYERS` nearest layers are all see-through shows the
/// background behind the last of them and is counted in
/// [`super::RenderOutput::unresolved_samples`].
pub const MAX_LAYERS: u32 = 4;

/// How a shaded layer of a sample takes part in compositing (spec: "Alpha").
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Surface {
    /// Hides what is behind it: an `OPAQUE` material, or `MASK` at or above its cutoff.
    Opaque,
    /// A `MASK` sample below its cutoff: contributes nothing, what is behind shows.
    Skip,
    /// A `BLEND` sample with its alpha clamped to [0, 1].
    Blend(f32),
}

/// The surface class of a sample of a material with `mode` whose shaded alpha
/// (`base.a = factor.a × texture.a × COLOR_0.a`) is `alpha`.
#[inline]
#[must_use]
pub fn surface(mode: AlphaMode, alpha: f32) -> Surface {
    match mode {
        AlphaMode::Opaque => Surface::Opaque,
        AlphaMode::Mask(cutoff) if alpha < cutoff => Surface::Skip,
        AlphaMode::Mask(_) => Surface::Opaque,
        AlphaMode::Blend => Surface::Blend(alpha.clamp(0.0, 1.0)),
    }
}

/// Front-to-back "over" compositing of one sample's layers in f32: the colour gathered so
/// far (premultiplied) and the transmittance left for what is behind.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Composite {
    /// Premultiplied linear colour of the layers so far.
    pub colour: Vec3,
    /// Fraction of what is behind that still shows (1 before any layer).
    pub transmittance: f32,
}

impl Composite {
    /// No layer yet: black, fully transmissive.
    pub const START: Self = Self {
        colour: Vec3::ZERO,
        transmittance: 1.0,
    };

    /// Adds the next layer (linear colour `rgb`, class `surface`) behind the ones so far;
    /// returns whether the sample is now closed (nothing behind can show: an opaque layer,
    /// or a transmittance of exactly 0). Each line is one f32 operation order:
    /// opaque `C = C + rgb * T; T = 0`; blend `C = C + rgb * (T * a); T = T * (1 - a)`.
    #[inline]
    pub fn add(&mut self, rgb: Vec3, surface: Surface) -> bool {
        match surface {
            Surface::Opaque => {
                self.colour += rgb * self.transmittance;
                self.transmittance = 0.0;
                true
            }
            Surface::Skip => false,
            Surface::Blend(a) => {
                self.colour += rgb * (self.transmittance * a);
                self.transmittance *= 1.0 - a;
                self.transmittance == 0.0
            }
        }
    }

    /// The sample's 16-bit colour levels and alpha level once its layers are composited:
    /// over an opaque background `quantize(C + bg * T)` and alpha 65535; over a
    /// transparent one the premultiplied `quantize(C)` and alpha `quantize(1 - T)`.
    #[must_use]
    pub fn levels(&self, background: &Background) -> ([u32; 3], u32) {
        match background {
            Background::Opaque(bg) => {
                let c = self.colour + bg.truncate() * self.transmittance;
                ([quantize(c.x), quantize(c.y), quantize(c.z)], 65535)
            }
            Background::Transparent => {
                let c = self.colour;
                (
                    [quantize(c.x), quantize(c.y), quantize(c.z)],
                    quantize(1.0 - self.transmittance),
                )
            }
        }
    }
}

/// Resolves one pixel of a frame with translucent samples from the sums over its `n`
/// samples of their colour levels and alpha levels ([`Composite::levels`]; a background
/// sample counts the background's levels over an opaque background, zeros over a
/// transparent one). Opaque background: `avg = (Σ L + n / 2) / n`, alpha 255. Transparent:
/// alpha `(Σ A · 255 + n · 65535 / 2) / (n · 65535)`, straight colour
/// `min((Σ P · 65535 + Σ A / 2) / Σ A, 65535)` (0 when `Σ A = 0`). For samples that are
/// all covered and opaque (`A = 65535`) or empty (`A = 0`) this is exactly
/// [`resolve_pixel`].
#[must_use]
pub fn resolve_pixel_alpha(
    sum: [u32; 3],
    alpha_sum: u32,
    samples: u32,
    background: &Background,
    encode: &[u8],
) -> [u8; 4] {
    let mut out = [0u8; 4];
    let full = u64::from(LEVEL_MAX as u32);
    match background {
        Background::Opaque(_) => {
            for ch in 0..3 {
                out[ch] = encode[(((sum[ch] + samples / 2) / samples) >> 4) as usize];
            }
            out[3] = 255;
        }
        Background::Transparent => {
            let a = u64::from(alpha_sum);
            for ch in 0..3 {
                let avg = (u64::from(sum[ch]) * full + a / 2)
                    .checked_div(a)
                    .unwrap_or(0)
                    .min(full);
                out[ch] = encode[(avg >> 4) as usize];
            }
            let n = u64::from(samples) * full;
            out[3] = ((a * 255 + n / 2) / n) as u8;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::raster::srgb;

    #[test]
    fn wrap_modes() {
        let repeat: Vec<i32> = (-5..6).map(|i| wrap_index(i, 3, Wrap::Repeat)).collect();
        assert_eq!(repeat, [1, 2, 0, 1, 2, 0, 1, 2, 0, 1, 2]);
        let clamp: Vec<i32> = (-2..5)
            .map(|i| wrap_index(i, 3, Wrap::ClampToEdge))
            .collect();
        assert_eq!(clamp, [0, 0, 0, 1, 2, 2, 2]);
        let mirror: Vec<i32> = (-4..8)
            .map(|i| wrap_index(i, 3, Wrap::MirroredRepeat))
            .collect();
        assert_eq!(mirror, [2, 2, 1, 0, 0, 1, 2, 2, 1, 0, 0, 1]);
    }

    fn checker() -> Image {
        // 2×1: black, white.
        Image {
            name: None,
            width: 2,
            height: 1,
            rgba8: vec![0, 0, 0, 255, 255, 255, 255, 255],
            mips: Vec::new(),
        }
    }

    #[test]
    fn nearest_and_bilinear_sampling() {
        let decode = srgb::decode_table();
        let img = checker();
        let nearest = Sampler {
            filter: Filter::Nearest,
            ..Sampler::default()
        };
        assert_eq!(
            sample_texture(&img, Vec2::new(0.2, 0.5), nearest, &decode).x,
            0.0
        );
        assert_eq!(
            sample_texture(&img, Vec2::new(0.7, 0.5), nearest, &decode).x,
            1.0
        );
        // Repeat: u = 1.2 is texel 0 again.
        assert_eq!(
            sample_texture(&img, Vec2::new(1.2, 0.5), nearest, &decode).x,
            0.0
        );
        let linear = Sampler::default();
        // Halfway between the texel centres (u = 0.5) is the average of linear values.
        let mid = sample_texture(&img, Vec2::new(0.5, 0.5), linear, &decode);
        assert_eq!(mid.x, 0.5);
        // At u = 0 with repeat the two neighbours are texel 1 and texel 0 (0.5 each).
        let edge = sample_texture(&img, Vec2::new(0.0, 0.5), linear, &decode);
        assert_eq!(edge.x, 0.5);
        let clamped = Sampler {
            wrap_u: Wrap::ClampToEdge,
            ..Sampler::default()
        };
        assert_eq!(
            sample_texture(&img, Vec2::new(0.0, 0.5), clamped, &decode).x,
            0.0
        );
    }

    #[test]
    fn log2_approx_is_exact_at_powers_of_two_and_linear_between() {
        for e in -126..=127 {
            let x = 2f32.powi(e);
            assert_eq!(log2_approx(x), e as f32, "2^{e}");
        }
        // Halfway between 4 and 8 the mantissa is 1.5: 2 + 0.5.
        assert_eq!(log2_approx(6.0), 2.5);
        assert_eq!(log2_approx(f32::INFINITY), 128.0);
        assert_eq!(log2_approx(f32::NAN), 0.0);
        assert!(log2_approx(0.0) <= -126.0);
        // Never off from log2 by more than 0.09 (the chord's largest gap).
        for k in 1..1000 {
            let x = k as f32 * 0.37;
            assert!((log2_approx(x) - x.log2()).abs() < 0.09, "{x}");
        }
    }

    #[test]
    fn lod_is_the_log_of_the_larger_texel_footprint() {
        // One texel per sample: λ = 0; four texels per sample across: λ = 2.
        let size = (64, 32);
        let one = Vec2::new(1.0 / 64.0, 0.0);
        assert_eq!(texture_lod(one, Vec2::ZERO, size.0, size.1), 0.0);
        let four_down = Vec2::new(0.0, 4.0 / 32.0);
        assert_eq!(texture_lod(one, four_down, size.0, size.1), 2.0);
        assert_eq!(texture_lod(four_down, one, size.0, size.1), 2.0);
        assert_eq!(
            texture_lod(Vec2::new(f32::NAN, 0.0), four_down, size.0, size.1),
            0.0
        );
        // Magnified: negative.
        assert!(texture_lod(one * 0.25, Vec2::ZERO, size.0, size.1) < 0.0);
    }

    /// A 4×4 image, left half black and right half white, with its mip chain.
    fn halves() -> Image {
        let mut rgba8 = Vec::new();
        for _y in 0..4 {
            for x in 0..4 {
                let v = if x < 2 { 0 } else { 255 };
                rgba8.extend([v, v, v, 255]);
            }
        }
        let mut image = Image {
            name: None,
            width: 4,
            height: 4,
            rgba8,
            mips: Vec::new(),
        };
        image.build_mips();
        image
    }

    #[test]
    fn mip_chain_averages_linear_light() {
        let image = halves();
        let sizes: Vec<(u32, u32)> = image.mips.iter().map(|m| (m.width, m.height)).collect();
        assert_eq!(sizes, [(2, 2), (1, 1)]);
        // Level 1 keeps the halves; level 2 is the linear average 0.5, sRGB byte 188.
        assert_eq!(
            &image.mips[0].rgba8[..8],
            &[0, 0, 0, 255, 255, 255, 255, 255]
        );
        assert_eq!(image.mips[1].rgba8, [188, 188, 188, 255]);
        // Odd sizes: 5×1 halves to 2×1, then 1×1; nothing for a 1×1 image.
        let mut odd = Image {
            width: 5,
            height: 1,
            rgba8: vec![255; 20],
            ..Image::default()
        };
        odd.build_mips();
        let sizes: Vec<(u32, u32)> = odd.mips.iter().map(|m| (m.width, m.height)).collect();
        assert_eq!(sizes, [(2, 1), (1, 1)]);
        let mut one = Image {
            width: 1,
            height: 1,
            rgba8: vec![9; 4],
            ..Image::default()
        };
        one.build_mips();
        assert!(one.mips.is_empty());
    }

    #[test]
    fn lod_selects_levels_per_min_filter() {
        let decode = srgb::decode_table();
        let image = halves();
        // u = 0.375 is in the black half of levels 0 and 1; level 2 is grey.
        let uv = Vec2::new(0.375, 0.5);
        let with = |min_filter, lod| {
            let sampler = Sampler {
                filter: Filter::Nearest,
                min_filter,
                ..Sampler::default()
            };
            sample_texture_lod(&image, uv, lod, sampler, &decode).x
        };
        let grey = decode[188];
        // Magnification ignores the min filter.
        assert_eq!(with(MinFilter::LinearMipmapLinear, -1.0), 0.0);
        // Without mipmaps, level 0 whatever the footprint (bilinear: 0.375·4 − 0.5 = 1,
        // exactly on texel 1).
        assert_eq!(with(MinFilter::Linear, 5.0), 0.0);
        assert_eq!(with(MinFilter::NearestMipmapNearest, 1.4), 0.0);
        assert_eq!(with(MinFilter::NearestMipmapNearest, 1.5), grey);
        // Beyond the last level: the last level.
        assert_eq!(with(MinFilter::NearestMipmapNearest, 9.0), grey);
        assert_eq!(with(MinFilter::NearestMipmapLinear, 1.25), grey * 0.25);
        assert_eq!(with(MinFilter::NearestMipmapLinear, 7.0), grey);
        // An image without its chain stays on level 0.
        let bare = Image {
            mips: Vec::new(),
            ..image.clone()
        };
        let sampler = Sampler::default();
        assert_eq!(
            sample_texture_lod(&bare, uv, 3.0, sampler, &decode),
            sample_texture(&bare, uv, sampler, &decode)
        );
    }

    #[test]
    fn texture_transform_is_translation_rotation_scale() {
        use crate::scene::UvTransform;
        assert_eq!(
            UvTransform::IDENTITY.apply(Vec2::new(0.3, 0.7)),
            Vec2::new(0.3, 0.7)
        );
        let t = UvTransform::from_offset_rotation_scale([0.5, -1.0], 0.0, [2.0, 3.0]);
        assert_eq!(t.apply(Vec2::new(1.0, 1.0)), Vec2::new(2.5, 2.0));
        // A quarter turn with the extension's matrix [[cos, sin], [-sin, cos]] takes
        // (1, 0) to (0, -1) and (0, 1) to (1, 0).
        let r = UvTransform::from_offset_rotation_scale(
            [0.0, 0.0],
            std::f32::consts::FRAC_PI_2,
            [1.0, 1.0],
        );
        let a = r.apply(Vec2::X);
        let b = r.apply(Vec2::Y);
        assert!((a - Vec2::new(0.0, -1.0)).length() < 1e-6, "{a}");
        assert!((b - Vec2::new(1.0, 0.0)).length() < 1e-6, "{b}");
    }

    #[test]
    fn quantize_rounds_and_clamps() {
        assert_eq!(quantize(0.0), 0);
        assert_eq!(quantize(1.0), 65535);
        assert_eq!(quantize(2.0), 65535);
        assert_eq!(quantize(-1.0), 0);
        assert_eq!(quantize(f32::NAN), 0);
        assert_eq!(quantize(0.5), 32768);
    }

    #[test]
    fn lighting_terms() {
        let l = [Vec3::Y, Vec3::X];
        assert_eq!(light_intensity(Vec3::Y, &l), AMBIENT + KEY_WEIGHT);
        assert_eq!(light_intensity(-Vec3::Y, &l), AMBIENT);
        assert_eq!(light_intensity(Vec3::ZERO, &l), AMBIENT);
    }

    #[test]
    fn a_flat_normal_map_keeps_the_normal_and_a_tilted_one_leans_along_t_and_b() {
        let n = Vec3::Z;
        let t = Vec4::new(1.0, 0.0, 0.3, 1.0); // not orthogonal: Gram-Schmidt removes z
                                               // (0.5, 0.5, 1) is the flat normal: x = y = 0, z = 1.
        let flat = Vec4::new(0.5, 0.5, 1.0, 1.0);
        assert!((perturbed_normal(n, t, flat, 1.0) - n).length() < 1e-6);
        // Red full: x = 1, z = 0 → along T; green full: along B = cross(N, T) · w.
        let red = Vec4::new(1.0, 0.5, 0.5, 1.0);
        assert!((perturbed_normal(n, t, red, 1.0) - Vec3::X).length() < 1e-6);
        let green = Vec4::new(0.5, 1.0, 0.5, 1.0);
        assert!((perturbed_normal(n, t, green, 1.0) - Vec3::Y).length() < 1e-6);
        let mirrored = Vec4::new(1.0, 0.0, 0.0, -1.0);
        assert!((perturbed_normal(n, mirrored, green, 1.0) + Vec3::Y).length() < 1e-6);
        // Scale 0 drops x and y: a texel with z = 0 leaves a zero normal (ambient only).
        assert_eq!(perturbed_normal(n, t, red, 0.0), Vec3::ZERO);
        let tilted = Vec4::new(0.75, 0.5, 1.0, 1.0);
        let s0 = perturbed_normal(n, t, tilted, 0.0);
        assert!((s0 - n).length() < 1e-6, "{s0}");
    }

    #[test]
    fn face_normal_follows_winding() {
        let p = [Vec3::ZERO, Vec3::X, Vec3::Y];
        assert_eq!(face_normal(p, false), Vec3::Z);
        assert_eq!(face_normal(p, true), -Vec3::Z);
        assert_eq!(face_normal([Vec3::ZERO; 3], false), Vec3::ZERO);
    }
    #[test]
    fn surface_classes_follow_the_alpha_mode() {
        assert_eq!(surface(AlphaMode::Opaque, 0.0), Surface::Opaque);
        assert_eq!(surface(AlphaMode::Mask(0.5), 0.49), Surface::Skip);
        assert_eq!(
            surface(AlphaMode::Mask(0.5), 0.5),
            Surface::Opaque,
            "cutoff is inclusive"
        );
        assert_eq!(surface(AlphaMode::Blend, 1.5), Surface::Blend(1.0));
        assert_eq!(surface(AlphaMode::Blend, -0.5), Surface::Blend(0.0));
    }

    #[test]
    fn compositing_is_front_to_back_over() {
        let mut c = Composite::START;
        assert!(!c.add(Vec3::new(1.0, 0.0, 0.0), Surface::Blend(0.5)));
        assert!(
            !c.add(Vec3::ONE, Surface::Skip),
            "a masked-out layer stays open"
        );
        assert_eq!(c.colour, Vec3::new(0.5, 0.0, 0.0));
        assert_eq!(c.transmittance, 0.5);
        assert!(c.add(Vec3::new(0.0, 0.0, 1.0), Surface::Opaque));
        assert_eq!(c.colour, Vec3::new(0.5, 0.0, 0.5));
        assert_eq!(c.transmittance, 0.0);
        // An opaque first layer is the shaded colour exactly (opaque frames keep bytes).
        let mut first = Composite::START;
        let rgb = Vec3::new(0.123, 0.456, 0.789);
        assert!(first.add(rgb, Surface::Opaque));
        assert_eq!(first.colour, rgb);
        // A fully opaque blend layer closes the sample.
        let mut full = Composite::START;
        assert!(full.add(rgb, Surface::Blend(1.0)));
    }

    #[test]
    fn composite_levels_over_both_backgrounds() {
        let grey = Background::Opaque(Vec4::splat(0.2));
        let mut c = Composite::START;
        assert_eq!(c.levels(&grey), ([quantize(0.2); 3], 65535));
        assert_eq!(c.levels(&Background::Transparent), ([0; 3], 0));
        c.add(Vec3::ONE, Surface::Blend(0.25));
        assert_eq!(c.levels(&grey).0, [quantize(0.25 + 0.2 * 0.75); 3]);
        assert_eq!(c.levels(&Background::Transparent), ([16384; 3], 16384));
    }

    #[test]
    fn alpha_resolve_equals_the_opaque_resolve_for_opaque_samples() {
        let encode = srgb::encode_table();
        for background in [
            Background::Transparent,
            Background::Opaque(Vec4::splat(0.3)),
        ] {
            let bg = background_levels(&background);
            for ssaa in [1u32, 2, 4] {
                let n = ssaa * ssaa;
                for covered in 0..=n {
                    for seed in 0..50u32 {
                        // Covered levels spread over the range, including the ends.
                        let level = |k: u32| (seed * 7919 + k * 104_729) % 65536;
                        let mut sum = [0u32; 3];
                        for k in 0..covered {
                            for (ch, s) in sum.iter_mut().enumerate() {
                                *s += level(k * 3 + ch as u32);
                            }
                        }
                        let old = resolve_pixel(sum, covered, n, &background, &encode);
                        let mut all = sum;
                        for (ch, s) in all.iter_mut().enumerate() {
                            *s += (n - covered) * bg[ch];
                        }
                        let new =
                            resolve_pixel_alpha(all, covered * 65535, n, &background, &encode);
                        assert_eq!(old, new, "n {n}, covered {covered}, sum {sum:?}");
                    }
                }
            }
        }
    }

    #[test]
    fn alpha_resolve_keeps_straight_colour() {
        let encode = srgb::encode_table();
        // One half-transparent white sample of four: straight colour stays white.
        let px = resolve_pixel_alpha([32768; 3], 32768, 4, &Background::Transparent, &encode);
        assert_eq!(px, [255, 255, 255, 32]);
        // A premultiplied level above its alpha (over-bright layer) is clamped, not wrapped.
        let px = resolve_pixel_alpha([65535; 3], 100, 1, &Background::Transparent, &encode);
        assert_eq!(&px[..3], &[255, 255, 255]);
    }
}
