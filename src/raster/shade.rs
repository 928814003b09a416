//! Shading of covered samples, texture sampling, quantisation and the SSAA resolve.
//!
//! Each step is a small public function so that the GPU tests can compare intermediate
//! values with the shader's.

use glam::{Vec2, Vec3, Vec4};

use crate::scene::{Filter, Image, Wrap};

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
    /// Filter.
    pub filter: Filter,
}

/// One decoded texel (linear RGB through the decode table, alpha `a / 255`).
#[inline]
fn texel(image: &Image, x: i32, y: i32, decode: &[f32; 256]) -> Vec4 {
    // x and y are wrapped into range by the caller.
    let at = (y as usize * image.width as usize + x as usize) * 4;
    let px = &image.rgba8[at..at + 4];
    Vec4::new(
        decode[px[0] as usize],
        decode[px[1] as usize],
        decode[px[2] as usize],
        f32::from(px[3]) / 255.0,
    )
}

/// Samples `image` at `uv`. The image must have a non-zero size and `width * height * 4`
/// bytes (the renderer checks this before shading).
#[must_use]
pub fn sample_texture(image: &Image, uv: Vec2, sampler: Sampler, decode: &[f32; 256]) -> Vec4 {
    let w = image.width as i32;
    let h = image.height as i32;
    match sampler.filter {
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
            texel(image, x, y, decode)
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
            let t00 = texel(image, xa, ya, decode);
            let t10 = texel(image, xb, ya, decode);
            let t01 = texel(image, xa, yb, decode);
            let t11 = texel(image, xb, yb, decode);
            (t00 * (1.0 - fx) + t10 * fx) * (1.0 - fy) + (t01 * (1.0 - fx) + t11 * fx) * fy
        }
    }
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

/// `0.30 + 0.75 max(n·L1, 0) + 0.25 max(n·L2, 0)`.
#[inline]
#[must_use]
pub fn light_intensity(n: Vec3, light_dirs: &[Vec3; 2]) -> f32 {
    AMBIENT
        + KEY_WEIGHT * n.dot(light_dirs[0]).max(0.0)
        + FILL_WEIGHT * n.dot(light_dirs[1]).max(0.0)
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
    fn face_normal_follows_winding() {
        let p = [Vec3::ZERO, Vec3::X, Vec3::Y];
        assert_eq!(face_normal(p, false), Vec3::Z);
        assert_eq!(face_normal(p, true), -Vec3::Z);
        assert_eq!(face_normal([Vec3::ZERO; 3], false), Vec3::ZERO);
    }
}
