//! Four joints or channels at once, one per SIMD lane, giving bit for bit what glam gives
//! one at a time.
//!
//! The palette split, the two-layer DLB, the two-layer ScLERP at equal weights (its closed
//! form), the world pass's TRS matrices and the slerp of LINEAR rotation keys each run four
//! items as a structure of arrays (`[x, y, z, w]`, one `Vec4` per component, lane `i`
//! holding item `i`). For their results to be the scalar path's bits, every lane must
//! perform glam 0.34's operations in glam's order; the pieces that several of them share
//! live here, so that order is written down once: [`dot`] and [`normalize`] (glam's SSE2
//! `Vec4::dot`/`Quat::normalize` grouping), [`half_translation_product`] (the dual part of
//! `DualQuat::from_rotation_translation`), [`quat_product`] and [`conjugate`] (glam's SSE2
//! `Quat` product and conjugate), [`times`] (a per-lane factor; ±1 is glam's `-q`) and
//! [`sign_flip_mask`] (the canonical sign rule as a lane mask); [`TrsLanes`] moves four nodes'
//! transforms into lanes and back. [`FOUR_WIDE`] says where glam runs that code.

use glam::{BVec4A, Mat4, Quat, Vec4};

use crate::scene::Trs;

/// Whether the four-lane passes run. Their lanes repeat glam's SSE2 code operation for
/// operation, so they are used only where glam runs that code and without fused
/// multiply-adds (which glam would then use and these lanes would not); elsewhere every
/// item takes its one-at-a-time path. (glam's `scalar-math` feature, which this crate does
/// not enable, would also break the match: the bit-for-bit unit tests of the palette, DLB,
/// world and slerp lanes would then fail.)
pub(crate) const FOUR_WIDE: bool = cfg!(all(
    any(target_arch = "x86", target_arch = "x86_64"),
    target_feature = "sse2",
    not(target_feature = "fma")
));

/// The instruction set the animation passes ([`wide`]) are compiled for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum PassIsa {
    /// The target's baseline (SSE2 on x86-64).
    Baseline,
    /// x86-64-v3 (AVX2, entered through `pulp`'s safe run-time dispatch): the same SSE
    /// operations, VEX-encoded with three operands (fewer register copies and spills).
    Avx2,
}

impl PassIsa {
    /// What [`wide`] runs: `RIGBLEND_ANIM_SIMD=baseline` forces the baseline, else AVX2
    /// where the CPU has it. Read once per process; an unknown value is reported once on
    /// stderr and ignored.
    pub(crate) fn current() -> Self {
        static ISA: std::sync::OnceLock<PassIsa> = std::sync::OnceLock::new();
        *ISA.get_or_init(|| {
            let best = if avx2_available() {
                Self::Avx2
            } else {
                Self::Baseline
            };
            match std::env::var("RIGBLEND_ANIM_SIMD").as_deref() {
                Err(_) | Ok("avx2") => best,
                Ok("baseline") => Self::Baseline,
                Ok(other) => {
                    eprintln!(
                        "warning: RIGBLEND_ANIM_SIMD={other:?} is not baseline or avx2; using {best:?}"
                    );
                    best
                }
            }
        })
    }
}

/// Whether this CPU runs x86-64-v3 code (AVX2 and the rest of `pulp`'s `V3` set): the
/// AVX2 build of the animation passes and the 8-lane skinning kernels. Cached by `pulp`.
#[cfg(target_arch = "x86_64")]
pub(crate) fn avx2_available() -> bool {
    pulp::x86::V3::is_available()
}

/// Not x86-64: no AVX2 build.
#[cfg(not(target_arch = "x86_64"))]
pub(crate) fn avx2_available() -> bool {
    false
}

#[cfg(test)]
thread_local! {
    /// Test hook: the ISA [`wide`] uses on this thread instead of [`PassIsa::current`].
    static FORCED: std::cell::Cell<Option<PassIsa>> = const { std::cell::Cell::new(None) };
}

/// Runs `f` with `isa` forced for [`wide`] on this thread (tests compare the two builds).
#[cfg(test)]
pub(crate) fn with_isa<R>(isa: PassIsa, f: impl FnOnce() -> R) -> R {
    let before = FORCED.with(|c| c.replace(Some(isa)));
    let out = f();
    FORCED.with(|c| c.set(before));
    out
}

/// Runs one animation pass (sampling, blending, world pose, palette) compiled for AVX2
/// where [`PassIsa::current`] says so, else for the baseline. Bits do not depend on the
/// choice: the pass's code is the same SSE2 operations either way (glam picks its SSE2
/// code, and whether it uses fused multiply-adds, when the crate is compiled, not per
/// function, and Rust never contracts `a * b + c` by itself), so only their encoding
/// differs. (Measured: about 15% fewer instructions a Fox frame, see docs/performance.md;
/// the unit test `passes_give_the_same_bits_on_every_isa` compares whole frames.)
///
/// `f` must be an `#[inline(always)]` closure over `#[inline(always)]` code: only what is
/// inlined into it is compiled with the wider features.
#[inline(always)]
pub(crate) fn wide<R>(f: impl FnOnce() -> R) -> R {
    #[cfg(test)]
    let isa = FORCED
        .with(std::cell::Cell::get)
        .unwrap_or_else(PassIsa::current);
    #[cfg(not(test))]
    let isa = PassIsa::current();
    #[cfg(target_arch = "x86_64")]
    if isa == PassIsa::Avx2 {
        if let Some(v3) = pulp::x86::V3::try_new() {
            return v3.vectorize(f);
        }
    }
    let _ = isa;
    f()
}

/// Four quaternions (or other 4-vectors) as lanes: `[x, y, z, w]`, lane `i` from item `i`.
pub(crate) type Lanes = [Vec4; 4];

/// The transpose of four columns: four items in, their components as lanes out (and back).
#[inline(always)]
pub(crate) fn transpose(items: [Vec4; 4]) -> Lanes {
    let m = Mat4::from_cols(items[0], items[1], items[2], items[3]).transpose();
    [m.x_axis, m.y_axis, m.z_axis, m.w_axis]
}

/// Four nodes' local transforms as lanes: rotation `[x, y, z, w]`, translation and scale
/// `[x, y, z]`, lane `i` holding node `i`.
#[derive(Clone, Copy)]
pub(crate) struct TrsLanes {
    pub rotation: Lanes,
    pub translation: [Vec4; 3],
    pub scale: [Vec4; 3],
}

impl TrsLanes {
    /// The first four nodes of `nodes`, one per lane.
    #[inline(always)]
    pub(crate) fn load(nodes: &[Trs]) -> Self {
        let rotation = transpose(core::array::from_fn(|i| nodes[i].rotation.into()));
        let [tx, ty, tz, _] = transpose(core::array::from_fn(|i| nodes[i].translation.extend(0.0)));
        let [sx, sy, sz, _] = transpose(core::array::from_fn(|i| nodes[i].scale.extend(0.0)));
        Self {
            rotation,
            translation: [tx, ty, tz],
            scale: [sx, sy, sz],
        }
    }

    /// Writes lane `i` to `nodes[i]`, for the first four nodes (no component is changed on
    /// the way: transposes move bits).
    #[inline(always)]
    pub(crate) fn store(&self, nodes: &mut [Trs]) {
        let rotation = transpose(self.rotation);
        let [tx, ty, tz] = self.translation;
        let translation = transpose([tx, ty, tz, Vec4::ZERO]);
        let [sx, sy, sz] = self.scale;
        let scale = transpose([sx, sy, sz, Vec4::ZERO]);
        for (i, node) in nodes[..4].iter_mut().enumerate() {
            *node = Trs {
                translation: translation[i].truncate(),
                rotation: Quat::from_vec4(rotation[i]),
                scale: scale[i].truncate(),
            };
        }
    }
}

/// glam's SSE2 4-vector dot product per lane: `(x·x' + z·z') + (y·y' + w·w')`.
#[inline(always)]
pub(crate) fn dot(a: &Lanes, b: &Lanes) -> Vec4 {
    (a[0] * b[0] + a[2] * b[2]) + (a[1] * b[1] + a[3] * b[3])
}

/// glam's `Quat::normalize` per lane: `q / sqrt(q · q)`, with [`dot`]'s grouping.
#[inline(always)]
pub(crate) fn normalize(q: &Lanes) -> Lanes {
    let length = dot(q, q).sqrt();
    [q[0] / length, q[1] / length, q[2] / length, q[3] / length]
}

/// The dual part of `DualQuat::from_rotation_translation` per lane: `½ (0, t) ⊗ r` for a
/// unit rotation `r` and translation `t = [x, y, z]`: [`quat_product`] (the zero `w` of
/// `(0, t)` still multiplies, as in glam) and then the halving.
#[inline(always)]
pub(crate) fn half_translation_product(r: &Lanes, t: [Vec4; 3]) -> Lanes {
    let [tx, ty, tz] = t;
    times(
        &quat_product(&[tx, ty, tz, Vec4::ZERO], r),
        Vec4::splat(0.5),
    )
}

/// glam's SSE2 quaternion product `l ⊗ r` per lane (`Quat::mul_quat` without fused
/// multiply-adds: its four partial products, its ±1 sign constants written as negations,
/// which are exact, and its grouping of the sums).
#[inline(always)]
pub(crate) fn quat_product(l: &Lanes, r: &Lanes) -> Lanes {
    let [lx, ly, lz, lw] = *l;
    let [rx, ry, rz, rw] = *r;
    [
        (lx * rw + lw * rx) + (-(lz * ry) + ly * rz),
        (-(lx * rz) + lw * ry) + (lz * rx + ly * rw),
        (lx * ry + lw * rz) + (lz * rw + -(ly * rx)),
        (-(lx * rx) + lw * rw) + (-(lz * rz) + -(ly * ry)),
    ]
}

/// glam's `Quat::conjugate` per lane: `x, y, z` negated (a sign flip, exact).
#[inline(always)]
pub(crate) fn conjugate(q: &Lanes) -> Lanes {
    [-q[0], -q[1], -q[2], q[3]]
}

/// Every component of `q` times `s`, lane by lane (with `s` = ±1 per lane this is glam's
/// `-q`, which is `q * -1.0`, where a lane's `s` is −1).
#[inline(always)]
pub(crate) fn times(q: &Lanes, s: Vec4) -> Lanes {
    [q[0] * s, q[1] * s, q[2] * s, q[3] * s]
}

/// `needs_sign_flip` (`crate::math::canonical`) per lane, as a mask: the first of
/// `w, x, y, z` that is not zero (`-0` counts as zero) is negative. A NaN met before any
/// nonzero component is "not zero and not negative", so no flip, as there.
#[inline(always)]
pub(crate) fn sign_flip_mask(q: &Lanes) -> BVec4A {
    let zero = Vec4::ZERO;
    let [x, y, z, w] = *q;
    let after_y = y.cmplt(zero) | (y.cmpeq(zero) & z.cmplt(zero));
    let after_x = x.cmplt(zero) | (x.cmpeq(zero) & after_y);
    w.cmplt(zero) | (w.cmpeq(zero) & after_x)
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::{Quat, Vec3};

    #[test]
    fn trs_lanes_store_what_they_load() {
        // Every component's bits, NaN payloads and signed zeros included, come back where
        // they were; a fifth node past the four is left alone.
        let mut rng = crate::test_rng::Xorshift::new(0x9e37_79b9_7f4a_7c15);
        let mut v = || Vec3::new(rng.signed(), rng.signed(), rng.signed());
        let mut nodes: Vec<Trs> = (0..5)
            .map(|_| Trs {
                translation: v() * 100.0,
                rotation: Quat::from_vec4(v().extend(0.25)),
                scale: v(),
            })
            .collect();
        nodes[1].translation.y = -0.0;
        nodes[2].scale.z = f32::from_bits(0x7fc0_1234);
        nodes[3].rotation = Quat::from_xyzw(f32::INFINITY, -0.0, f32::NAN, 1.0);
        let bits = crate::anim::test_rigs::trs_bits;
        let before: Vec<Vec<u32>> = nodes.iter().map(bits).collect();
        let mut out = vec![Trs::IDENTITY; 5];
        TrsLanes::load(&nodes).store(&mut out);
        for i in 0..4 {
            assert_eq!(bits(&out[i]), before[i], "node {i}");
        }
        assert_eq!(bits(&out[4]), bits(&Trs::IDENTITY));
    }

    #[test]
    fn lanes_give_glams_bits_one_item_at_a_time() {
        // Unnormalised quaternions over several magnitudes and translations: each lane of
        // `normalize`, `dot` and `half_translation_product` is glam's own result bit for bit
        // (where glam runs the SSE2 code these lanes repeat).
        if !FOUR_WIDE {
            return;
        }
        let mut rng = crate::test_rng::Xorshift::new(0x5851_f42d_4c95_7f2d);
        for round in 0..2000 {
            let scale = [1e-3, 0.7, 1.0, 40.0][round % 4];
            let q: [Vec4; 4] = core::array::from_fn(|_| {
                Vec4::new(rng.signed(), rng.signed(), rng.signed(), rng.signed()) * scale
            });
            let t: [Vec3; 4] =
                core::array::from_fn(|_| Vec3::new(rng.signed(), rng.signed(), rng.signed()) * 9.0);
            let lanes = transpose(q);
            let unit = normalize(&lanes);
            let cos = dot(&lanes, &unit);
            let tl = transpose(core::array::from_fn(|i| t[i].extend(0.0)));
            let dual = transpose(half_translation_product(&unit, [tl[0], tl[1], tl[2]]));
            let unit_items = transpose(unit);
            for i in 0..4 {
                let expected = Quat::from_vec4(q[i]).normalize();
                assert_eq!(
                    Quat::from_vec4(unit_items[i]).to_array().map(f32::to_bits),
                    expected.to_array().map(f32::to_bits),
                    "normalize, round {round} lane {i}"
                );
                assert_eq!(
                    cos.to_array()[i].to_bits(),
                    q[i].dot(expected.into()).to_bits(),
                    "dot, round {round} lane {i}"
                );
                let glam_dual =
                    Vec4::from(Quat::from_xyzw(t[i].x, t[i].y, t[i].z, 0.0) * expected) * 0.5;
                assert_eq!(
                    dual[i].to_array().map(f32::to_bits),
                    glam_dual.to_array().map(f32::to_bits),
                    "dual, round {round} lane {i}"
                );
            }
        }
    }
}
