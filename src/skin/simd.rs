//! SIMD skinning kernels, bit for bit the scalar kernel (`skin_vertex` in `cpu.rs`) and
//! `shaders/skin/skin.wgsl`.
//!
//! Both read the influences **prepared** ([`PreparedInfluences`], `prepared.rs`): per
//! vertex the normalised weights `w · (1 / total)` (NaN in skipped zero-weight slots), the
//! DQS pivot joint and a validity mask, computed by the scalar kernel's operations once per
//! primitive; a job with raw influences prepares each vertex with the same function
//! (`prepare_vertex`) into local arrays just before blending it (LBS and each DQS lane), so
//! the prepared values stay in registers. So no kernel over prepared influences sums
//! weights, searches a pivot or checks a joint index per frame.
//!
//! - **LBS** runs one vertex at a time with everything in registers (`lbs_vertex`): the
//!   four blended palette columns as `Vec4` sums, then the position `c₀x + c₁y + c₂z + c₃`
//!   and the cofactor normal on `Vec3A` (glam's `Vec3A::cross` forms each component with
//!   the products and subtraction of `Vec3::cross`). Each component is the scalar kernel's
//!   IEEE operations in its order, so the bits are the same, and no value moves between
//!   lanes. This replaced an 8-lane LBS kernel whose per-lane stores into lane arrays, read
//!   back as vectors, stalled on store forwarding (see `docs/performance.md`); an 8-lane
//!   LBS built like the DQS kernel below (rows and transposes) was measured too, 143.4
//!   against 137.0 instructions a vertex with normals, and left out.
//! - **DQS** runs 4 or 8 vertices at once, one per lane, in two stages:
//!   1. *Blend, per lane*: each lane's influence loop is the scalar kernel's (skipped
//!      slots, sign alignment to the pivot), with palette columns and quaternions added
//!      four components at a time through glam's `Vec4` (one IEEE operation per component,
//!      so the same numbers as the scalar `Vec3` sums). The pivot-hemisphere test runs on
//!      four slots at once: their real parts transposed, the products summed in `dot4`'s
//!      order, one comparison and one select give the four signed weights. Each lane's
//!      dual quaternion sum is kept as one row (for 8 lanes one 256-bit register holding
//!      the real and the dual part) and its scale/shear columns as `Vec4` rows; rows move
//!      into lanes by transposes (for 8 lanes an 8×8 one of the dual quaternions, and 4×4
//!      ones on both halves of a 256-bit register at once). The rigid-path sums and the
//!      validity masks of prepared influences are read as lanes from their streams.
//!   2. *Everything after the blend, on all lanes at once*: phase one of DQS, normalising
//!      the blended dual quaternion, rotating, the cofactor normal, normalising the
//!      outputs. A lane value is one register (`F<L>` over a `Reg` type): glam's `Vec4`
//!      for 4 lanes, one 256-bit AVX register (`Lanes8`, through `pulp`'s safe intrinsic
//!      wrappers) for 8. Their packed `+ − × ÷ √` are IEEE-754 operations per lane with one
//!      rounding each (Rust never contracts `a * b + c` into a fused multiply-add), and
//!      every branch of the scalar kernel becomes a per-lane bitwise select between both
//!      sides. A block's bind vertices and results move between the flat vertex streams
//!      and lanes by three vector loads or stores and shuffles per four vertices.
//!
//!   A per-vertex DQS kernel like the LBS one was measured too: fewer instructions (343
//!   against 408 per vertex) but slower (latency-bound), so DQS stays on lanes.
//!
//! So each width gives the scalar kernel's results bit for bit (and the GPU's, which the
//! tests in `tests/gpu_skin.rs` compare with the CPU job); the tests below check every width,
//! with raw and with prepared influences, against the scalar kernel on random and edge
//! inputs.
//!
//! Widths ([`KernelWidth`]): 8 lanes compiled for AVX2 (x86-64-v3) and entered through
//! [`pulp`]'s safe run-time dispatch when the CPU has it; 4 lanes compiled for the target's
//! baseline (SSE2 on x86-64, NEON on aarch64); and the scalar kernel. The default is the
//! widest the CPU runs; the environment variable `RIGBLEND_SKIN_SIMD` (`scalar`, `4`, `8`)
//! forces one, which the benches and tests use.
//!
//! Kernels are monomorphised per method, per presence of normals and per influence count
//! (4 and 8 each have their own kernel with unrolled slot loops; other counts share one).
//! Lane conditions are all-ones/all-zeros `u32` masks, so a select is bitwise.
//!
//! What the SIMD kernels leave to the scalar kernel: for DQS the last `len % N` vertices of
//! a range, and unskinned primitives (`Deform::Matrix`). Morph targets are applied per
//! vertex with the scalar `morph_vertex` first.
//!
//! Palette: the kernels read [`PaletteEntry`] rows as they are (one row per joint, read by
//! the lane that needs it), except DQS over prepared influences whose joints are all
//! below 256, which reads each joint's rigid part from a small stack copy of 256 32-byte
//! rows indexed by the joint's low byte (`SmallRigid`: no bounds check, one-shift
//! addresses, one 32-byte load per slot) and takes each slot's DQS sign from a table of the
//! pivot test `dot4(real_p, real_j) < 0` for every pair of joints the range names, built
//! with the scalar kernel's products and sums, so the same bits. The other per-frame
//! preparation is one scan of the palette for the **rigid fast path**: when every entry's
//! scale/shear part is exactly the identity (what [`PaletteEntry::from_matrix`] snaps rigid
//! joints to), DQS does not read or blend the nine scale/shear entries per influence. Blending identities gives the matrix
//! `[[s, o, o], [o, s, o], [o, o, s]]` with `s = Σ 1·wᵢ` and `o = Σ 0·wᵢ` summed in slot order
//! (the same numbers the general blend computes, including its signed zeros and any NaN), so
//! the fast path takes just `s` and `o` (depending on the weights alone, so prepared once
//! per primitive, `rigid_sums` in `prepared.rs`; summed per lane for raw influences) and
//! then runs the general phase-one formulas: bit for bit the general path's result.

// Lane loops index several lane arrays at once; plain index loops are what the vectoriser
// turns into one vector instruction each.
#![allow(clippy::needless_range_loop)]

use std::cell::RefCell;

use glam::{BVec4A, Vec3, Vec3A, Vec4};

use super::cpu::{morph_vertex, Deform, JobInputs};
use super::prepared::{prepare_vertex, PreparedBlock, PreparedInfluences, SKIPPED};
use super::SkinningMethod;
use crate::anim::PaletteEntry;
use crate::scene::Influences;

/// The kernel width a job runs with.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum KernelWidth {
    /// The scalar reference kernel, one vertex at a time.
    Scalar,
    /// 4 vertices at once, compiled for the target's baseline vector unit (SSE2 on
    /// x86-64, NEON on aarch64).
    Lanes4,
    /// 8 vertices at once, compiled for AVX2 (x86-64 only, chosen when the CPU has it).
    Lanes8,
}

impl KernelWidth {
    /// The width [`super::SkinJob`] uses: `RIGBLEND_SKIN_SIMD` when set to `scalar`, `4` or
    /// `8` (a width the CPU lacks falls back to the next narrower one), else the widest the
    /// CPU runs. Read once per process. An unknown value is reported once on stderr and
    /// ignored.
    #[must_use]
    pub fn current() -> Self {
        static WIDTH: std::sync::OnceLock<KernelWidth> = std::sync::OnceLock::new();
        *WIDTH.get_or_init(|| {
            let best = Self::best_available();
            match std::env::var("RIGBLEND_SKIN_SIMD").as_deref() {
                Err(_) => best,
                Ok("scalar") => Self::Scalar,
                Ok("4") => Self::Lanes4,
                Ok("8") => best,
                Ok(other) => {
                    eprintln!(
                        "warning: RIGBLEND_SKIN_SIMD={other:?} is not scalar, 4 or 8; using {best:?}"
                    );
                    best
                }
            }
        })
    }

    /// The widest kernel this CPU runs.
    #[must_use]
    pub fn best_available() -> Self {
        if lanes8_available() {
            Self::Lanes8
        } else {
            Self::Lanes4
        }
    }

    /// Vertices per kernel call (1 for the scalar kernel).
    #[must_use]
    pub fn lanes(self) -> usize {
        match self {
            Self::Scalar => 1,
            Self::Lanes4 => 4,
            Self::Lanes8 => 8,
        }
    }
}

/// The 8-lane kernels are compiled for x86-64-v3, the animation passes' AVX2 build.
fn lanes8_available() -> bool {
    crate::anim::lanes::avx2_available()
}

/// Skins the first `len − len % N` vertices of `start..start + out_positions.len()` with the
/// `width` kernel (already validated) and returns how many it did (0 for unskinned inputs);
/// the caller finishes the rest with the scalar kernel.
pub(super) fn skin_range(
    width: KernelWidth,
    inputs: &JobInputs<'_>,
    start: usize,
    out_positions: &mut [Vec3],
    out_normals: Option<&mut [Vec3]>,
) -> usize {
    let (influences, prepared, palette, method) = match inputs.deform {
        Deform::Skinned {
            influences,
            palette,
            method,
        } => (influences, None, palette, method),
        Deform::Prepared {
            influences,
            palette,
            method,
        } => (influences.source(), Some(influences), palette, method),
        Deform::Matrix(_) => return 0,
    };
    let kind = match method {
        SkinningMethod::Lbs => Kind::Lbs,
        SkinningMethod::Dqs if is_rigid(palette) => Kind::DqsRigid,
        SkinningMethod::Dqs => Kind::Dqs,
    };
    // DQS over prepared influences naming joints below 256 only (nearly every rig's): the
    // rigid parts as small rows and the pivot test of every pair of joints
    // (see `SmallRigid`), when the range is long enough to repay building them.
    let job = Block {
        inputs,
        influences,
        prepared,
        palette,
        small: None,
        start,
    };
    let joints = prepared
        .and_then(|p| p.max_joint())
        .map(|m| usize::from(m) + 1);
    if let Some(joints) = joints.filter(|&j| {
        kind != Kind::Lbs && j <= 256 && out_positions.len() >= small_rigid_min_vertices(j)
    }) {
        let rows = small_rows(palette);
        // This thread's pair table; were it unavailable (the thread exiting, or borrowed),
        // the range runs without it, with the same bits.
        let mut out_normals = out_normals;
        let with_table = PAIR_SIGNS.try_with(|cell| {
            let mut slot = cell.try_borrow_mut().ok()?;
            let signs = slot.get_or_insert_with(new_pair_signs);
            fill_pair_signs(signs, palette, joints);
            let small = SmallRigid { rows, signs };
            let job = Block {
                small: Some(&small),
                ..job
            };
            Some(run_width(
                width,
                &job,
                kind,
                &mut *out_positions,
                out_normals.as_deref_mut(),
            ))
        });
        return match with_table {
            Ok(Some(done)) => done,
            _ => run_width(width, &job, kind, out_positions, out_normals),
        };
    }
    run_width(width, &job, kind, out_positions, out_normals)
}

/// Runs `job` on the `width` kernel.
fn run_width(
    width: KernelWidth,
    job: &Block<'_, '_>,
    kind: Kind,
    out_positions: &mut [Vec3],
    out_normals: Option<&mut [Vec3]>,
) -> usize {
    match width {
        KernelWidth::Scalar => 0,
        KernelWidth::Lanes4 => job.dispatch::<1, _>(Vec4::ZERO, kind, out_positions, out_normals),
        KernelWidth::Lanes8 => lanes8(job, kind, out_positions, out_normals),
    }
}

#[cfg(target_arch = "x86_64")]
fn lanes8(
    job: &Block<'_, '_>,
    kind: Kind,
    out_positions: &mut [Vec3],
    out_normals: Option<&mut [Vec3]>,
) -> usize {
    match pulp::x86::V3::try_new() {
        // The closure and everything it calls is `#[inline(always)]`, so it is compiled with
        // the AVX2 features `vectorize` enables.
        Some(v3) => v3.vectorize(
            #[inline(always)]
            || job.dispatch::<2, _>(Lanes8::zero(v3), kind, out_positions, out_normals),
        ),
        None => job.dispatch::<1, _>(Vec4::ZERO, kind, out_positions, out_normals),
    }
}

#[cfg(not(target_arch = "x86_64"))]
fn lanes8(
    job: &Block<'_, '_>,
    kind: Kind,
    out_positions: &mut [Vec3],
    out_normals: Option<&mut [Vec3]>,
) -> usize {
    job.dispatch::<1, _>(Vec4::ZERO, kind, out_positions, out_normals)
}

/// Whether every scale/shear part is exactly the identity, bit for bit (`+0.0` off the
/// diagonal, `1.0` on it).
fn is_rigid(palette: &[PaletteEntry]) -> bool {
    palette.iter().all(|e| {
        e.scale_shear
            .to_cols_array()
            .iter()
            .enumerate()
            .all(|(i, v)| v.to_bits() == if i % 4 == 0 { 1f32.to_bits() } else { 0 })
    })
}

/// Which kernel body runs.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Kind {
    Lbs,
    Dqs,
    DqsRigid,
}

/// One register of lanes, one vertex per lane: the operations the DQS vector stage uses.
/// Every implementation performs each `+ − × ÷ √` as the IEEE-754 operation per lane with
/// one rounding (no fused multiply-add), a negation as a sign-bit flip (what `-x` is), a
/// comparison with the predicate of the scalar kernel's operator and a select bitwise, so
/// the lane width never changes a bit.
trait Reg: Copy {
    /// A condition per lane, all ones (true) or all zeros (false).
    type Mask: Copy;
    /// `v` in every lane, built with the instruction set `self` was built with (the
    /// 256-bit lanes carry the proof that the CPU has AVX; a constant needs one too).
    fn splat_like(self, v: f32) -> Self;
    fn add(self, o: Self) -> Self;
    fn sub(self, o: Self) -> Self;
    fn mul(self, o: Self) -> Self;
    fn div(self, o: Self) -> Self;
    fn sqrt(self) -> Self;
    /// A sign-bit flip per lane.
    fn neg(self) -> Self;
    /// `self < o` per lane (false where either is NaN).
    fn lt(self, o: Self) -> Self::Mask;
    /// `self > o` per lane (false where either is NaN).
    fn gt(self, o: Self) -> Self::Mask;
    /// `self != o` per lane (true where either is NaN).
    fn ne(self, o: Self) -> Self::Mask;
    /// `self == o` per lane (false where either is NaN).
    fn eq(self, o: Self) -> Self::Mask;
    fn is_nan(self) -> Self::Mask;
    /// Per lane: `a` where `m` holds, else `b`.
    fn select(m: Self::Mask, a: Self, b: Self) -> Self;
    fn or(a: Self::Mask, b: Self::Mask) -> Self::Mask;
    fn not(m: Self::Mask) -> Self::Mask;
}

/// A register of `4·R` lanes that moves to and from `R` four-lane quads (lane `4r + k` is
/// component `k` of quad `r`), every bit as it is.
trait Quads<const R: usize>: Reg {
    /// The lanes of `q`, built with the instruction set of `self`.
    fn with_quads(self, q: [Vec4; R]) -> Self;
    /// Quad `r`.
    fn quad(self, r: usize) -> Vec4;
    /// The components of `4·R` 4-vectors given as rows (lane `4r + k` in `rows[r][k]`), as
    /// lanes `[x, y, z, w]`: a transpose, every bit moved as it is.
    fn transpose_rows(self, rows: [[Vec4; 4]; R]) -> [Self; 4];

    /// Lane `i` from `v[i]` (`4·R` floats).
    fn load_lanes(self, v: &[f32]) -> Self;
    /// The components of `4·R` vertices given flat (`[x0 y0 z0 x1 …]`, `12·R` floats) as
    /// lanes `[x, y, z]`, every bit as it is.
    fn xyz_lanes(self, flat: &[f32]) -> [Self; 3];
    /// [`Quads::xyz_lanes`] backwards: lanes `x`, `y`, `z` into `flat` (`12·R` floats).
    fn lanes_xyz(x: Self, y: Self, z: Self, flat: &mut [f32]);
    /// The rigid sums `[diagonal, off-diagonal]` of `4·R` vertices (`sums[i]` for lane `i`)
    /// as two lane registers.
    fn sums_lanes(self, sums: &[[f32; 2]]) -> (Self, Self);

    /// One lane's dual quaternion sum while the lane's influences are added, real and dual
    /// part: for 8 lanes the two halves of one 256-bit register, so that a lane's sum is
    /// one store and is read back by one load of the same width (two 128-bit stores read
    /// by a 256-bit load do not forward and stall the load).
    type Dq: Copy;
    /// Four signed weights made ready for [`Quads::dq_add`].
    type Signs: Copy;
    /// `(+0, +0)`.
    fn dq_zero(self) -> Self::Dq;
    /// `w` with the sign bits of the lanes set in `pattern` (bit `k`: lane `k`, below 16)
    /// flipped: `-w` there (what the scalar kernel's negation is), `w` elsewhere.
    fn flip_signs(self, w: Vec4, pattern: usize) -> Vec4;
    /// The weights `signed` of four slots for [`Quads::dq_add`].
    fn dq_signs(self, signed: Vec4) -> Self::Signs;
    /// `acc + (row[0] · s, row[1] · s)` (real and dual part) with `s` the weight of slot `i`
    /// of `signs`, per component one IEEE product and one sum (what `Vec4` arithmetic does).
    fn dq_add(self, acc: Self::Dq, row: [Vec4; 2], signs: Self::Signs, i: usize) -> Self::Dq;
    /// `4·R` lanes' sums (lane `4r + k` in `rows[r][k]`) as lanes: real and dual part.
    fn dq_lanes(self, rows: [[Self::Dq; 4]; R]) -> (V4<Self>, V4<Self>);
}

/// Four lanes: glam's `Vec4` (SSE on x86-64, NEON on aarch64). Its `+ − × ÷` and `sqrt`
/// are the packed IEEE operations, `-v` flips the sign bits, `select` is bitwise, and its
/// comparisons are `_mm_cmplt_ps`-style (ordered; `cmpne` unordered), as the scalar
/// operators.
impl Reg for Vec4 {
    type Mask = BVec4A;
    #[inline(always)]
    fn splat_like(self, v: f32) -> Self {
        Vec4::splat(v)
    }
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        self + o
    }
    #[inline(always)]
    fn sub(self, o: Self) -> Self {
        self - o
    }
    #[inline(always)]
    fn mul(self, o: Self) -> Self {
        self * o
    }
    #[inline(always)]
    fn div(self, o: Self) -> Self {
        self / o
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        Vec4::sqrt(self)
    }
    #[inline(always)]
    fn neg(self) -> Self {
        -self
    }
    #[inline(always)]
    fn lt(self, o: Self) -> BVec4A {
        self.cmplt(o)
    }
    #[inline(always)]
    fn gt(self, o: Self) -> BVec4A {
        self.cmpgt(o)
    }
    #[inline(always)]
    fn ne(self, o: Self) -> BVec4A {
        self.cmpne(o)
    }
    #[inline(always)]
    fn eq(self, o: Self) -> BVec4A {
        self.cmpeq(o)
    }
    #[inline(always)]
    fn is_nan(self) -> BVec4A {
        self.is_nan_mask()
    }
    #[inline(always)]
    fn select(m: BVec4A, a: Self, b: Self) -> Self {
        Vec4::select(m, a, b)
    }
    #[inline(always)]
    fn or(a: BVec4A, b: BVec4A) -> BVec4A {
        a | b
    }
    #[inline(always)]
    fn not(m: BVec4A) -> BVec4A {
        !m
    }
}

impl Quads<1> for Vec4 {
    #[inline(always)]
    fn with_quads(self, q: [Vec4; 1]) -> Self {
        q[0]
    }
    #[inline(always)]
    fn quad(self, _: usize) -> Vec4 {
        self
    }
    #[inline(always)]
    fn transpose_rows(self, rows: [[Vec4; 4]; 1]) -> [Self; 4] {
        crate::anim::lanes::transpose(rows[0])
    }
    #[inline(always)]
    fn load_lanes(self, v: &[f32]) -> Self {
        Vec4::from_slice(v)
    }
    #[inline(always)]
    fn xyz_lanes(self, flat: &[f32]) -> [Self; 3] {
        // `[x0 y0 z0 x1] [y1 z1 x2 y2] [z2 x3 y3 z3]`.
        let f = &flat[..12];
        let (a, b, c) = (
            Vec4::from_slice(&f[0..4]),
            Vec4::from_slice(&f[4..8]),
            Vec4::from_slice(&f[8..12]),
        );
        [
            Vec4::new(a.x, a.w, b.z, c.y),
            Vec4::new(a.y, b.x, b.w, c.z),
            Vec4::new(a.z, b.y, c.x, c.w),
        ]
    }
    #[inline(always)]
    fn lanes_xyz(x: Self, y: Self, z: Self, flat: &mut [f32]) {
        let f = &mut flat[..12];
        Vec4::new(x.x, y.x, z.x, x.y).write_to_slice(&mut f[0..4]);
        Vec4::new(y.y, z.y, x.z, y.z).write_to_slice(&mut f[4..8]);
        Vec4::new(z.z, x.w, y.w, z.w).write_to_slice(&mut f[8..12]);
    }
    #[inline(always)]
    fn sums_lanes(self, s: &[[f32; 2]]) -> (Self, Self) {
        (
            Vec4::new(s[0][0], s[1][0], s[2][0], s[3][0]),
            Vec4::new(s[0][1], s[1][1], s[2][1], s[3][1]),
        )
    }
    type Dq = [Vec4; 2];
    type Signs = Vec4;
    #[inline(always)]
    fn dq_zero(self) -> [Vec4; 2] {
        [Vec4::ZERO; 2]
    }
    #[inline(always)]
    fn flip_signs(self, w: Vec4, pattern: usize) -> Vec4 {
        Vec4::select(OPPOSITE_MASKS[pattern & 15], -w, w)
    }
    #[inline(always)]
    fn dq_signs(self, signed: Vec4) -> Vec4 {
        signed
    }
    #[inline(always)]
    fn dq_add(self, acc: [Vec4; 2], row: [Vec4; 2], signs: Vec4, i: usize) -> [Vec4; 2] {
        let s = Vec4::splat(signs[i]);
        [acc[0] + row[0] * s, acc[1] + row[1] * s]
    }
    #[inline(always)]
    fn dq_lanes(self, rows: [[[Vec4; 2]; 4]; 1]) -> (V4<Self>, V4<Self>) {
        let [a, b, c, d] = rows[0];
        (
            rows_to_lanes(self, [[a[0], b[0], c[0], d[0]]]),
            rows_to_lanes(self, [[a[1], b[1], c[1], d[1]]]),
        )
    }
}

#[cfg(target_arch = "x86_64")]
use avx_lanes::Lanes8;

/// Eight lanes in one 256-bit AVX register, through `pulp`'s safe wrappers of the
/// `core::arch` intrinsics (a value carries the zero-sized proof that the CPU has the
/// x86-64-v3 set, so no `unsafe` is needed). Each operation is the 256-bit form of the
/// SSE instruction glam's `Vec4` uses for the same operation, so lanes 0-3 and 4-7 get the
/// bits two `Vec4`s would.
#[cfg(target_arch = "x86_64")]
mod avx_lanes {
    use core::arch::x86_64::{
        __m256, _CMP_EQ_OQ, _CMP_GT_OS, _CMP_LT_OS, _CMP_NEQ_UQ, _CMP_UNORD_Q,
    };
    use glam::Vec4;
    use pulp::x86::V3;

    use super::{Quads, Reg, F, OPPOSITE_SIGNS, V4};

    /// Eight `f32` lanes, or eight conditions (all-ones or all-zeros lanes).
    #[derive(Clone, Copy)]
    pub(super) struct Lanes8 {
        simd: V3,
        v: __m256,
    }

    impl Lanes8 {
        /// Zeros in every lane.
        #[inline(always)]
        pub(super) fn zero(simd: V3) -> Self {
            Self {
                simd,
                v: simd.avx._mm256_setzero_ps(),
            }
        }

        #[inline(always)]
        fn with(self, v: __m256) -> Self {
            Self { simd: self.simd, v }
        }
    }

    impl Reg for Lanes8 {
        type Mask = Self;
        #[inline(always)]
        fn splat_like(self, v: f32) -> Self {
            self.with(self.simd.avx._mm256_set1_ps(v))
        }
        #[inline(always)]
        fn add(self, o: Self) -> Self {
            self.with(self.simd.avx._mm256_add_ps(self.v, o.v))
        }
        #[inline(always)]
        fn sub(self, o: Self) -> Self {
            self.with(self.simd.avx._mm256_sub_ps(self.v, o.v))
        }
        #[inline(always)]
        fn mul(self, o: Self) -> Self {
            self.with(self.simd.avx._mm256_mul_ps(self.v, o.v))
        }
        #[inline(always)]
        fn div(self, o: Self) -> Self {
            self.with(self.simd.avx._mm256_div_ps(self.v, o.v))
        }
        #[inline(always)]
        fn sqrt(self) -> Self {
            self.with(self.simd.avx._mm256_sqrt_ps(self.v))
        }
        #[inline(always)]
        fn neg(self) -> Self {
            let sign = self.simd.avx._mm256_set1_ps(-0.0);
            self.with(self.simd.avx._mm256_xor_ps(self.v, sign))
        }
        #[inline(always)]
        fn lt(self, o: Self) -> Self {
            self.with(self.simd.avx._mm256_cmp_ps::<_CMP_LT_OS>(self.v, o.v))
        }
        #[inline(always)]
        fn gt(self, o: Self) -> Self {
            self.with(self.simd.avx._mm256_cmp_ps::<_CMP_GT_OS>(self.v, o.v))
        }
        #[inline(always)]
        fn ne(self, o: Self) -> Self {
            self.with(self.simd.avx._mm256_cmp_ps::<_CMP_NEQ_UQ>(self.v, o.v))
        }
        #[inline(always)]
        fn eq(self, o: Self) -> Self {
            self.with(self.simd.avx._mm256_cmp_ps::<_CMP_EQ_OQ>(self.v, o.v))
        }
        #[inline(always)]
        fn is_nan(self) -> Self {
            self.with(self.simd.avx._mm256_cmp_ps::<_CMP_UNORD_Q>(self.v, self.v))
        }
        #[inline(always)]
        fn select(m: Self, a: Self, b: Self) -> Self {
            // A blend by each lane's sign bit: the masks are whole lanes (all ones or all
            // zeros), so it picks what glam's bitwise `Vec4::select` picks, in one instruction
            // instead of three.
            m.with(m.simd.avx._mm256_blendv_ps(b.v, a.v, m.v))
        }
        #[inline(always)]
        fn or(a: Self, b: Self) -> Self {
            a.with(a.simd.avx._mm256_or_ps(a.v, b.v))
        }
        #[inline(always)]
        fn not(m: Self) -> Self {
            // An exclusive or with all ones, as glam's `!BVec4A`.
            let avx = m.simd.avx;
            let ones = avx._mm256_castsi256_ps(avx._mm256_set1_epi32(-1));
            m.with(avx._mm256_xor_ps(m.v, ones))
        }
    }

    impl Quads<2> for Lanes8 {
        #[inline(always)]
        fn with_quads(self, q: [Vec4; 2]) -> Self {
            self.with(self.simd.avx._mm256_set_m128(q[1].into(), q[0].into()))
        }
        #[inline(always)]
        fn quad(self, r: usize) -> Vec4 {
            if r == 0 {
                self.simd.avx._mm256_castps256_ps128(self.v).into()
            } else {
                self.simd.avx._mm256_extractf128_ps::<1>(self.v).into()
            }
        }
        /// Both halves at once: rows `[0][k]` and `[1][k]` share one register (low and high
        /// half), then the usual 4×4 transpose by unpacks runs on the two halves together
        /// (12 instructions for eight lanes instead of two 4×4 transposes and four inserts).
        #[inline(always)]
        fn transpose_rows(self, rows: [[Vec4; 4]; 2]) -> [Self; 4] {
            let avx = self.simd.avx;
            let pair = |k: usize| avx._mm256_set_m128(rows[1][k].into(), rows[0][k].into());
            let (r0, r1, r2, r3) = (pair(0), pair(1), pair(2), pair(3));
            // Per half: `[r0.x r1.x r0.y r1.y]`, `[r2.x r3.x r2.y r3.y]`, and the same of z, w.
            let (t0, t1) = (
                avx._mm256_unpacklo_ps(r0, r1),
                avx._mm256_unpacklo_ps(r2, r3),
            );
            let (t2, t3) = (
                avx._mm256_unpackhi_ps(r0, r1),
                avx._mm256_unpackhi_ps(r2, r3),
            );
            let low = |a: __m256, b: __m256| {
                avx._mm256_castpd_ps(
                    avx._mm256_unpacklo_pd(avx._mm256_castps_pd(a), avx._mm256_castps_pd(b)),
                )
            };
            let high = |a: __m256, b: __m256| {
                avx._mm256_castpd_ps(
                    avx._mm256_unpackhi_pd(avx._mm256_castps_pd(a), avx._mm256_castps_pd(b)),
                )
            };
            [
                self.with(low(t0, t1)),
                self.with(high(t0, t1)),
                self.with(low(t2, t3)),
                self.with(high(t2, t3)),
            ]
        }
        #[inline(always)]
        fn load_lanes(self, v: &[f32]) -> Self {
            self.with_quads([Vec4::from_slice(&v[0..4]), Vec4::from_slice(&v[4..8])])
        }
        /// Three 256-bit rows of two vertex quads each (vertices 0-3 low, 4-7 high), then
        /// five in-half shuffles: 11 instructions for 24 floats, where the generic moves
        /// (`Vec4::new` of picked components) compiled to a scalar load and an insert per
        /// component.
        #[inline(always)]
        fn xyz_lanes(self, flat: &[f32]) -> [Self; 3] {
            let avx = self.simd.avx;
            let f = &flat[..24];
            let row = |at: usize| {
                avx._mm256_set_m128(
                    Vec4::from_slice(&f[at + 12..at + 16]).into(),
                    Vec4::from_slice(&f[at..at + 4]).into(),
                )
            };
            // Per half: `[x0 y0 z0 x1]`, `[y1 z1 x2 y2]`, `[z2 x3 y3 z3]`.
            let (m0, m1, m2) = (row(0), row(4), row(8));
            // `[x2 y2 x3 y3]` and `[y0 z0 y1 z1]`.
            let xy = avx._mm256_shuffle_ps::<0x9E>(m1, m2);
            let yz = avx._mm256_shuffle_ps::<0x49>(m0, m1);
            [
                self.with(avx._mm256_shuffle_ps::<0x8C>(m0, xy)),
                self.with(avx._mm256_shuffle_ps::<0xD8>(yz, xy)),
                self.with(avx._mm256_shuffle_ps::<0xCD>(yz, m2)),
            ]
        }
        /// [`Quads::xyz_lanes`] backwards: six in-half shuffles, then each half's three quads
        /// stored where they belong.
        #[inline(always)]
        fn lanes_xyz(x: Self, y: Self, z: Self, flat: &mut [f32]) {
            let avx = x.simd.avx;
            let f = &mut flat[..24];
            // Per half: `[x0 x2 y0 y2]`, `[y1 y3 z1 z3]`, `[z0 z2 x1 x3]`.
            let t0 = avx._mm256_shuffle_ps::<0x88>(x.v, y.v);
            let t1 = avx._mm256_shuffle_ps::<0xDD>(y.v, z.v);
            let t2 = avx._mm256_shuffle_ps::<0xD8>(z.v, x.v);
            // `[x0 y0 z0 x1]`, `[y1 z1 x2 y2]`, `[z2 x3 y3 z3]`.
            let rows = [
                x.with(avx._mm256_shuffle_ps::<0x88>(t0, t2)),
                x.with(avx._mm256_shuffle_ps::<0xD8>(t1, t0)),
                x.with(avx._mm256_shuffle_ps::<0xDD>(t2, t1)),
            ];
            for (k, row) in rows.into_iter().enumerate() {
                row.quad(0).write_to_slice(&mut f[4 * k..4 * k + 4]);
                row.quad(1).write_to_slice(&mut f[12 + 4 * k..16 + 4 * k]);
            }
        }
        /// `[d0 o0 d1 o1 | d2 o2 d3 o3]` and the next four vertices: even and odd floats of
        /// each half, then the 64-bit pieces in order.
        #[inline(always)]
        fn sums_lanes(self, s: &[[f32; 2]]) -> (Self, Self) {
            let flat = s.as_flattened();
            let (a, b) = (
                self.load_lanes(&flat[0..8]).v,
                self.load_lanes(&flat[8..16]).v,
            );
            let (avx, avx2) = (self.simd.avx, self.simd.avx2);
            // `[d0 d1 d4 d5 | d2 d3 d6 d7]` (and the same of the odd floats) to lane order.
            let order = |v: __m256| {
                avx._mm256_castpd_ps(avx2._mm256_permute4x64_pd::<0xD8>(avx._mm256_castps_pd(v)))
            };
            (
                self.with(order(avx._mm256_shuffle_ps::<0x88>(a, b))),
                self.with(order(avx._mm256_shuffle_ps::<0xDD>(a, b))),
            )
        }
        type Dq = __m256;
        type Signs = __m256;
        #[inline(always)]
        fn dq_zero(self) -> __m256 {
            self.simd.avx._mm256_setzero_ps()
        }
        #[inline(always)]
        fn flip_signs(self, w: Vec4, pattern: usize) -> Vec4 {
            // One exclusive or with the pattern's sign bits, not a select of `-w` and `w`.
            let signs = Vec4::from_array(OPPOSITE_SIGNS[pattern & 15]);
            self.simd.sse._mm_xor_ps(w.into(), signs.into()).into()
        }
        #[inline(always)]
        fn dq_signs(self, signed: Vec4) -> __m256 {
            self.simd.avx._mm256_set_m128(signed.into(), signed.into())
        }
        #[inline(always)]
        fn dq_add(self, acc: __m256, row: [Vec4; 2], signs: __m256, i: usize) -> __m256 {
            let avx = self.simd.avx;
            // Both halves hold the four weights, so an in-half permute spreads slot `i`.
            let s = match i {
                0 => avx._mm256_permute_ps::<0x00>(signs),
                1 => avx._mm256_permute_ps::<0x55>(signs),
                2 => avx._mm256_permute_ps::<0xAA>(signs),
                _ => avx._mm256_permute_ps::<0xFF>(signs),
            };
            // One 256-bit value (a cast, so a row in memory is one 32-byte load).
            let pair: __m256 = bytemuck::cast(row);
            avx._mm256_add_ps(acc, avx._mm256_mul_ps(pair, s))
        }
        /// An 8×8 transpose: unpacks and shuffles within each half give, per half, four
        /// lanes' component `j` (low half) and `j + 4` (high half); the halves of rows 0-3
        /// and 4-7 are then paired.
        #[inline(always)]
        fn dq_lanes(self, rows: [[__m256; 4]; 2]) -> (V4<Self>, V4<Self>) {
            // The unpacks and shuffles written out: a closure holding them was left out of
            // line (and so compiled without AVX), which cost 48 instructions a vertex.
            let avx = self.simd.avx;
            let [[r0, r1, r2, r3], [r4, r5, r6, r7]] = rows;
            let (a0, a1) = (
                avx._mm256_unpacklo_ps(r0, r1),
                avx._mm256_unpackhi_ps(r0, r1),
            );
            let (a2, a3) = (
                avx._mm256_unpacklo_ps(r2, r3),
                avx._mm256_unpackhi_ps(r2, r3),
            );
            let (b0, b1) = (
                avx._mm256_unpacklo_ps(r4, r5),
                avx._mm256_unpackhi_ps(r4, r5),
            );
            let (b2, b3) = (
                avx._mm256_unpacklo_ps(r6, r7),
                avx._mm256_unpackhi_ps(r6, r7),
            );
            // Component j of lanes 0-3 (low half) and j + 4 (high half), and of lanes 4-7.
            let lo = [
                avx._mm256_shuffle_ps::<0x44>(a0, a2),
                avx._mm256_shuffle_ps::<0xEE>(a0, a2),
                avx._mm256_shuffle_ps::<0x44>(a1, a3),
                avx._mm256_shuffle_ps::<0xEE>(a1, a3),
            ];
            let hi = [
                avx._mm256_shuffle_ps::<0x44>(b0, b2),
                avx._mm256_shuffle_ps::<0xEE>(b0, b2),
                avx._mm256_shuffle_ps::<0x44>(b1, b3),
                avx._mm256_shuffle_ps::<0xEE>(b1, b3),
            ];
            let real = |j: usize| F(self.with(avx._mm256_permute2f128_ps::<0x20>(lo[j], hi[j])));
            let dual = |j: usize| F(self.with(avx._mm256_permute2f128_ps::<0x31>(lo[j], hi[j])));
            (
                V4 {
                    v: super::V3 {
                        x: real(0),
                        y: real(1),
                        z: real(2),
                    },
                    w: real(3),
                },
                V4 {
                    v: super::V3 {
                        x: dual(0),
                        y: dual(1),
                        z: dual(2),
                    },
                    w: dual(3),
                },
            )
        }
    }
}

/// Lane values of register type `L`. Each packed `+ − × ÷ √` is the IEEE-754 operation per
/// lane, as the scalar kernel's.
#[derive(Clone, Copy)]
struct F<L>(L);

/// Lane conditions of register type `L`, each all ones (true) or all zeros (false), so that
/// a select is bitwise.
#[derive(Clone, Copy)]
struct M<L: Reg>(L::Mask);

impl<L: Reg> F<L> {
    /// `v` in every lane, built with the instruction set of `self`.
    #[inline(always)]
    fn splat_like(self, v: f32) -> Self {
        Self(self.0.splat_like(v))
    }

    #[inline(always)]
    fn sqrt(self) -> Self {
        Self(self.0.sqrt())
    }

    /// `1 / self`.
    #[inline(always)]
    fn recip(self) -> Self {
        Self(self.0.splat_like(1.0).div(self.0))
    }

    #[inline(always)]
    fn lt(self, o: Self) -> M<L> {
        M(self.0.lt(o.0))
    }

    #[inline(always)]
    fn gt(self, o: Self) -> M<L> {
        M(self.0.gt(o.0))
    }

    #[inline(always)]
    fn ne(self, o: Self) -> M<L> {
        M(self.0.ne(o.0))
    }

    #[inline(always)]
    fn eq(self, o: Self) -> M<L> {
        M(self.0.eq(o.0))
    }

    #[inline(always)]
    fn is_nan(self) -> M<L> {
        M(self.0.is_nan())
    }
}

impl<L: Reg> std::ops::Add for F<L> {
    type Output = Self;
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        Self(self.0.add(o.0))
    }
}

impl<L: Reg> std::ops::Sub for F<L> {
    type Output = Self;
    #[inline(always)]
    fn sub(self, o: Self) -> Self {
        Self(self.0.sub(o.0))
    }
}

impl<L: Reg> std::ops::Mul for F<L> {
    type Output = Self;
    #[inline(always)]
    fn mul(self, o: Self) -> Self {
        Self(self.0.mul(o.0))
    }
}

impl<L: Reg> std::ops::Neg for F<L> {
    type Output = Self;
    /// A sign flip per lane (as `-x` is).
    #[inline(always)]
    fn neg(self) -> Self {
        Self(self.0.neg())
    }
}

impl<L: Reg> M<L> {
    /// Per lane: `a` where the condition holds, else `b`.
    #[inline(always)]
    fn select(self, a: F<L>, b: F<L>) -> F<L> {
        F(L::select(self.0, a.0, b.0))
    }

    #[inline(always)]
    fn select3(self, a: V3<L>, b: V3<L>) -> V3<L> {
        V3 {
            x: self.select(a.x, b.x),
            y: self.select(a.y, b.y),
            z: self.select(a.z, b.z),
        }
    }

    #[inline(always)]
    fn or(self, o: Self) -> Self {
        Self(L::or(self.0, o.0))
    }

    #[inline(always)]
    fn not(self) -> Self {
        Self(L::not(self.0))
    }
}

/// `4·R` 3-vectors, one per lane.
#[derive(Clone, Copy)]
struct V3<L> {
    x: F<L>,
    y: F<L>,
    z: F<L>,
}

impl<L: Reg> V3<L> {
    /// `v` in every lane.
    #[inline(always)]
    fn splat(v: F<L>) -> Self {
        Self { x: v, y: v, z: v }
    }

    /// Lane `i` from `vertices[i]` (`4·R` vertices), built with the instruction set of
    /// `isa`: read as flat `f32`s and moved into lanes by shuffles ([`Quads::xyz_lanes`]),
    /// every bit as it is. (A load per component and a stack copy of each vertex, with a
    /// bounds check per vertex, cost 27 instructions a vertex.)
    #[inline(always)]
    fn load<const R: usize>(isa: L, vertices: &[Vec3]) -> Self
    where
        L: Quads<R>,
    {
        let [x, y, z] = isa.xyz_lanes(bytemuck::cast_slice(&vertices[..4 * R]));
        Self {
            x: F(x),
            y: F(y),
            z: F(z),
        }
    }

    /// Lane `i` into `out[i]` (`4·R` vertices): [`Self::load`] backwards.
    #[inline(always)]
    fn store<const R: usize>(&self, out: &mut [Vec3])
    where
        L: Quads<R>,
    {
        L::lanes_xyz(
            self.x.0,
            self.y.0,
            self.z.0,
            bytemuck::cast_slice_mut(&mut out[..4 * R]),
        );
    }

    #[inline(always)]
    fn add(self, o: Self) -> Self {
        Self {
            x: self.x + o.x,
            y: self.y + o.y,
            z: self.z + o.z,
        }
    }

    #[inline(always)]
    fn sub(self, o: Self) -> Self {
        Self {
            x: self.x - o.x,
            y: self.y - o.y,
            z: self.z - o.z,
        }
    }

    #[inline(always)]
    fn scale(self, s: F<L>) -> Self {
        Self {
            x: self.x * s,
            y: self.y * s,
            z: self.z * s,
        }
    }

    #[inline(always)]
    fn neg(self) -> Self {
        Self {
            x: -self.x,
            y: -self.y,
            z: -self.z,
        }
    }

    /// glam's `Vec3::cross`, term for term.
    #[inline(always)]
    fn cross(self, o: Self) -> Self {
        Self {
            x: self.y * o.z - o.y * self.z,
            y: self.z * o.x - o.z * self.x,
            z: self.x * o.y - o.x * self.y,
        }
    }

    /// glam's `Vec3::dot`: `(xx + yy) + zz`.
    #[inline(always)]
    fn dot(self, o: Self) -> F<L> {
        self.x * o.x + self.y * o.y + self.z * o.z
    }
}

/// `4·R` 4-vectors (quaternions `x, y, z, w`), one per lane.
#[derive(Clone, Copy)]
struct V4<L> {
    v: V3<L>,
    w: F<L>,
}

impl<L: Reg> V4<L> {
    #[inline(always)]
    fn sub(self, o: Self) -> Self {
        Self {
            v: self.v.sub(o.v),
            w: self.w - o.w,
        }
    }

    #[inline(always)]
    fn scale(self, s: F<L>) -> Self {
        Self {
            v: self.v.scale(s),
            w: self.w * s,
        }
    }

    /// `dot4` of `cpu.rs`: `((xx + yy) + zz) + ww`.
    #[inline(always)]
    fn dot4(self, o: Self) -> F<L> {
        self.v.x * o.v.x + self.v.y * o.v.y + self.v.z * o.v.z + self.w * o.w
    }
}

/// `4·R` 4-vectors given as whole registers (row `[r][k]` holds lane `4r + k`) as lanes
/// ([`Quads::transpose_rows`]: a 4×4 transpose, on both halves of a 256-bit register at
/// once for 8 lanes), so every bit is moved as it is.
#[inline(always)]
fn rows_to_lanes<const R: usize, L: Quads<R>>(isa: L, rows: [[Vec4; 4]; R]) -> V4<L> {
    let [x, y, z, w] = isa.transpose_rows(rows);
    V4 {
        v: V3 {
            x: F(x),
            y: F(y),
            z: F(z),
        },
        w: F(w),
    }
}

/// The blended affine transform of `cpu.rs` (`AffineBlend`), per lane.
#[derive(Clone, Copy)]
struct Affine<L> {
    c0: V3<L>,
    c1: V3<L>,
    c2: V3<L>,
}

impl<L: Reg> Affine<L> {
    /// `c0 p.x + c1 p.y + c2 p.z`, summed left to right.
    #[inline(always)]
    fn apply_linear(&self, p: V3<L>) -> V3<L> {
        self.c0
            .scale(p.x)
            .add(self.c1.scale(p.y))
            .add(self.c2.scale(p.z))
    }

    /// `AffineBlend::cofactor_normal`.
    #[inline(always)]
    fn cofactor_normal(&self, n: V3<L>) -> V3<L> {
        let k0 = self.c1.cross(self.c2);
        let k1 = self.c2.cross(self.c0);
        let k2 = self.c0.cross(self.c1);
        let det = self.c0.dot(k0);
        let m = k0.scale(n.x).add(k1.scale(n.y)).add(k2.scale(n.z));
        det.lt(det.splat_like(0.0)).select3(m.neg(), m)
    }
}

/// `normalize_or_zero` of `cpu.rs`.
#[inline(always)]
fn normalize_or_zero<L: Reg>(v: V3<L>) -> V3<L> {
    let len2 = v.dot(v);
    let inv = len2.sqrt().recip();
    let zero = len2.splat_like(0.0);
    len2.gt(zero).select3(
        v.scale(inv),
        V3 {
            x: zero,
            y: zero,
            z: zero,
        },
    )
}

/// `rotate` of `cpu.rs`: `v + (w t + u × t) · 2`, `t = u × v`.
#[inline(always)]
fn rotate<L: Reg>(q: V4<L>, v: V3<L>) -> V3<L> {
    let t = q.v.cross(v);
    v.add(t.scale(q.w).add(q.v.cross(t)).scale(v.x.splat_like(2.0)))
}

/// `a · b` over x, y, z: `(xx + yy) + zz`, as glam's scalar `Vec3::dot`.
#[inline(always)]
fn dot3(a: Vec3A, b: Vec3A) -> f32 {
    let q = a * b;
    q.x + q.y + q.z
}

/// `normalize_or_zero` of `cpu.rs` on one register.
#[inline(always)]
fn normalize3(v: Vec3A) -> Vec3A {
    let len2 = dot3(v, v);
    if len2 > 0.0 {
        v * (1.0 / len2.sqrt())
    } else {
        Vec3A::ZERO
    }
}

/// `AffineBlend::cofactor_normal` of `cpu.rs` on registers.
#[inline(always)]
fn cofactor3(c0: Vec3A, c1: Vec3A, c2: Vec3A, n: Vec3) -> Vec3A {
    let k0 = c1.cross(c2);
    let k1 = c2.cross(c0);
    let k2 = c0.cross(c1);
    let det = dot3(c0, k0);
    let m = k0 * n.x + k1 * n.y + k2 * n.z;
    if det < 0.0 {
        -m
    } else {
        m
    }
}

/// LBS of one prepared vertex (`skin_vertex` of `cpu.rs` for LBS), with the four columns
/// of the blend, the transformed position and the cofactor normal each held in one
/// register: every component is computed by the scalar kernel's operations in its order
/// (glam's `Vec3A::cross` forms each component as `a.y·b.z − b.y·a.z` like `Vec3::cross`),
/// so no lane moves are needed and the results are the scalar kernel's bits.
#[inline(always)]
fn lbs_vertex<const NORMALS: bool>(
    palette: &[PaletteEntry],
    weights: &[f32],
    joints: &[u16],
    valid: bool,
    p: Vec3,
    n: Vec3,
) -> (Vec3, Vec3) {
    if !valid {
        return (
            p,
            if NORMALS {
                normalize3(n.into()).into()
            } else {
                n
            },
        );
    }
    let mut a = [Vec4::ZERO; 4];
    for (&j, &wn) in joints.iter().zip(weights) {
        // A skipped slot holds NaN.
        if !wn.is_nan() {
            let m = &palette[usize::from(j)].matrix;
            a[0] += m.x_axis * wn;
            a[1] += m.y_axis * wn;
            a[2] += m.z_axis * wn;
            a[3] += m.w_axis * wn;
        }
    }
    let [c0, c1, c2, c3] = a.map(Vec3A::from_vec4);
    let out_p = c0 * p.x + c1 * p.y + c2 * p.z + c3;
    if !NORMALS {
        return (out_p.into(), n);
    }
    (out_p.into(), normalize3(cofactor3(c0, c1, c2, n)).into())
}

/// Where a range's bind vertices come from. When no morph target moves any vertex (none
/// has a nonzero weight and something to add), `morph_vertex` returns each bind position
/// and normal as they are, so the kernels read the range's slices directly instead of
/// calling it per vertex (which re-reads the job's fields, checks every index and sets up
/// its loop over the targets: 18 to 25 instructions a vertex of the LBS kernel).
#[derive(Clone, Copy)]
enum BindVertices<'a> {
    /// The range's positions and normals, as they are.
    Plain {
        positions: &'a [Vec3],
        normals: Option<&'a [Vec3]>,
    },
    /// `morph_vertex` per vertex.
    Morphed(&'a JobInputs<'a>),
}

impl<'a> BindVertices<'a> {
    /// The bind vertices of `start..start + len`.
    #[inline(always)]
    fn new(i: &'a JobInputs<'a>, start: usize, len: usize) -> Self {
        let morphs = i.targets.iter().zip(i.morph_weights).any(|(t, &w)| {
            w != 0.0 && (t.positions.is_some() || (i.normals.is_some() && t.normals.is_some()))
        });
        if morphs {
            Self::Morphed(i)
        } else {
            Self::Plain {
                positions: &i.positions[start..start + len],
                normals: i.normals.map(|ns| &ns[start..start + len]),
            }
        }
    }

    /// Vertex `start + k` (`start` the one given to `new`), morphed: `morph_vertex`'s
    /// result.
    #[inline(always)]
    fn get(self, start: usize, k: usize) -> (Vec3, Vec3) {
        match self {
            Self::Plain { positions, normals } => {
                (positions[k], normals.map_or(Vec3::ZERO, |ns| ns[k]))
            }
            Self::Morphed(i) => morph_vertex(
                i.positions,
                i.normals,
                i.targets,
                i.morph_weights,
                start + k,
            ),
        }
    }
}

/// One validated range of a skinned job.
struct Block<'j, 'a> {
    inputs: &'j JobInputs<'a>,
    /// The raw influences (for a prepared job, the ones it was prepared from).
    influences: &'j Influences,
    /// The prepared streams, when the job has them; else each vertex is prepared as the
    /// kernel reaches it.
    prepared: Option<&'j PreparedInfluences>,
    palette: &'j [PaletteEntry],
    /// The palette's rigid parts as [`SmallRigid`] rows, for DQS over prepared
    /// influences whose joints are all below 256.
    small: Option<&'j SmallRigid<'j>>,
    start: usize,
}

/// Where the DQS kernel reads a joint's rigid part, and how it tells which slots lie in the
/// pivot's opposite hemisphere.
trait RigidRows {
    /// Whether these are [`SmallRigid`] rows (read by the low byte of the joint, no bounds
    /// check), which two-phase DQS reads instead of the rigid parts of the palette entries
    /// it reads for their scale/shear parts.
    const SMALL: bool;
    /// What the hemisphere test needs of a lane's pivot, read once per lane.
    type Pivot: Copy;
    /// The real part.
    fn real(&self, joint: u16) -> Vec4;
    /// The real and the dual part.
    fn row(&self, joint: u16) -> [Vec4; 2];
    /// The pivot `joint`'s [`RigidRows::Pivot`].
    fn pivot(&self, joint: u16) -> Self::Pivot;
    /// The weights of a group of four slots (`joints`, their real parts `reals`), each
    /// negated (its sign bit flipped) where `dot4(pivot, real) < 0`, the scalar kernel's
    /// test (`cpu.rs`): the slot's rotation lies in the pivot's opposite hemisphere.
    fn signed<const R: usize, L: Quads<R>>(
        &self,
        isa: L,
        pivot: Self::Pivot,
        joints: [u16; 4],
        reals: [Vec4; 4],
        weights: Vec4,
    ) -> Vec4;
}

/// `dot4(pivot, reals[k]) < 0` for the four slots, one slot per lane, with `pivot` given one
/// component per register: the same products, summed `((x + y) + z) + w` as `dot4` of
/// `cpu.rs`.
#[inline(always)]
fn opposite_by_dots(pivot: [Vec4; 4], reals: [Vec4; 4]) -> BVec4A {
    let [px, py, pz, pw] = pivot;
    let [rx, ry, rz, rw] = crate::anim::lanes::transpose(reals);
    (px * rx + py * ry + pz * rz + pw * rw).cmplt(Vec4::ZERO)
}

impl RigidRows for [PaletteEntry] {
    const SMALL: bool = false;
    /// The pivot's real part, one component splatted per register.
    type Pivot = [Vec4; 4];
    #[inline(always)]
    fn real(&self, joint: u16) -> Vec4 {
        Vec4::from(self[usize::from(joint)].rigid.real)
    }
    #[inline(always)]
    fn row(&self, joint: u16) -> [Vec4; 2] {
        let e = &self[usize::from(joint)].rigid;
        [e.real.into(), e.dual.into()]
    }
    #[inline(always)]
    fn pivot(&self, joint: u16) -> [Vec4; 4] {
        let p = self.real(joint);
        [p.x, p.y, p.z, p.w].map(Vec4::splat)
    }
    #[inline(always)]
    fn signed<const R: usize, L: Quads<R>>(
        &self,
        _: L,
        pivot: [Vec4; 4],
        _: [u16; 4],
        reals: [Vec4; 4],
        weights: Vec4,
    ) -> Vec4 {
        Vec4::select(opposite_by_dots(pivot, reals), -weights, weights)
    }
}

/// For DQS over prepared influences whose joints are all below 256
/// (`PreparedInfluences::max_joint`):
/// - the rigid parts of the palette's first 256 entries (zeros past its end) as 32-byte
///   rows indexed by the joint's low byte, so a read needs no bounds check and its address
///   is one shift (built on the stack per range, 8 KiB);
/// - the pivot test of every pair of joints the range can name ([`PairSigns`]), so a
///   lane's slot signs are four byte loads, three additions and one 16-byte load instead
///   of a transpose and a dot product of its slots' real parts with its pivot's.
struct SmallRigid<'t> {
    rows: [[Vec4; 2]; 256],
    signs: &'t PairSigns,
}

/// `signs[p][j]` is 1 where `dot4(real_p, real_j) < 0` (the DQS pivot test of `cpu.rs`,
/// with its products and sums, so the same answer), else 0, for the joints `p, j` below the
/// count it was last filled for ([`fill_pair_signs`]; the other entries are stale). One byte
/// a pair, so that a lookup is one load at `row + joint`: 64 KiB, kept per thread.
type PairSigns = [[u8; 256]; 256];

thread_local! {
    /// This thread's [`PairSigns`]: allocated by its first long DQS range and reused
    /// by every later one, so warm frames allocate nothing.
    static PAIR_SIGNS: RefCell<Option<Box<PairSigns>>> = const { RefCell::new(None) };
}

/// A zeroed [`PairSigns`] on the heap (not built on the stack first).
fn new_pair_signs() -> Box<PairSigns> {
    vec![[0u8; 256]; 256]
        .into_boxed_slice()
        .try_into()
        .expect("256 rows")
}

/// The shortest range for which DQS builds a [`SmallRigid`]: at least 128 vertices, and
/// `joints² / 2` for `joints` joints, since filling its pair table took about 7.6
/// instructions a pair (31,000 for 64 joints) and it saves about 24 a vertex.
fn small_rigid_min_vertices(joints: usize) -> usize {
    (joints * joints / 2).max(128)
}

/// The 16 patterns of four bits (bit `k` set: lane `k` set) as lane masks.
const OPPOSITE_MASKS: [BVec4A; 16] = {
    let mut m = [BVec4A::new(false, false, false, false); 16];
    let mut i = 0;
    while i < 16 {
        m[i] = BVec4A::new(i & 1 != 0, i & 2 != 0, i & 4 != 0, i & 8 != 0);
        i += 1;
    }
    m
};

/// The same patterns as sign bits: `-0.0` in the lanes set, `+0.0` in the others.
const OPPOSITE_SIGNS: [[f32; 4]; 16] = {
    let mut m = [[0.0; 4]; 16];
    let mut i = 0;
    while i < 16 {
        let mut k = 0;
        while k < 4 {
            m[i][k] = if i & (1 << k) != 0 { -0.0 } else { 0.0 };
            k += 1;
        }
        i += 1;
    }
    m
};

/// The rigid rows of [`SmallRigid`] for `palette`.
fn small_rows(palette: &[PaletteEntry]) -> [[Vec4; 2]; 256] {
    let mut rows = [[Vec4::ZERO; 2]; 256];
    for (row, e) in rows.iter_mut().zip(palette) {
        *row = [e.rigid.real.into(), e.rigid.dual.into()];
    }
    rows
}

/// Fills `signs` for the joints `0..joints` of `palette` (`joints ≤ 256`; at most
/// `palette.len()` are filled), four joints at a time.
fn fill_pair_signs(signs: &mut PairSigns, palette: &[PaletteEntry], joints: usize) {
    let joints = joints.min(256).min(palette.len());
    // The real parts of four joints at a time, one component per register.
    let real = |j: usize| palette.get(j).map_or(Vec4::ZERO, |e| e.rigid.real.into());
    let mut quads = [[Vec4::ZERO; 4]; 64];
    for (g, q) in quads.iter_mut().enumerate().take(joints.div_ceil(4)) {
        *q = crate::anim::lanes::transpose([0, 1, 2, 3].map(|k| real(4 * g + k)));
    }
    for (p, row) in signs.iter_mut().enumerate().take(joints) {
        let r = real(p);
        let [px, py, pz, pw] = [r.x, r.y, r.z, r.w].map(Vec4::splat);
        for (g, q) in quads.iter().enumerate().take(joints.div_ceil(4)) {
            let [qx, qy, qz, qw] = *q;
            let bits = (px * qx + py * qy + pz * qz + pw * qw)
                .cmplt(Vec4::ZERO)
                .bitmask();
            for (k, sign) in row[4 * g..4 * g + 4].iter_mut().enumerate() {
                *sign = ((bits >> k) & 1) as u8;
            }
        }
    }
}

impl RigidRows for SmallRigid<'_> {
    const SMALL: bool = true;
    /// The pivot joint's low byte: its row of the pair table.
    type Pivot = u8;
    #[inline(always)]
    fn real(&self, joint: u16) -> Vec4 {
        // Every joint read is below 256 (see the type), so the low byte is the joint.
        self.rows[usize::from(joint as u8)][0]
    }
    #[inline(always)]
    fn row(&self, joint: u16) -> [Vec4; 2] {
        self.rows[usize::from(joint as u8)]
    }
    #[inline(always)]
    fn pivot(&self, joint: u16) -> u8 {
        joint as u8
    }
    #[inline(always)]
    fn signed<const R: usize, L: Quads<R>>(
        &self,
        isa: L,
        pivot: u8,
        joints: [u16; 4],
        _: [Vec4; 4],
        weights: Vec4,
    ) -> Vec4 {
        let row = &self.signs[usize::from(pivot)];
        let sign = |k: usize| usize::from(row[usize::from(joints[k] as u8)]);
        let pattern = sign(0) + 2 * sign(1) + 4 * sign(2) + 8 * sign(3);
        isa.flip_signs(weights, pattern & 15)
    }
}

/// One skinned lane's influences for the DQS blend, prepared (`prepare_vertex`): the pivot
/// joint, and per slot the normalised weight `w · (1 / total)` and joint, [`SKIPPED`] and 0
/// in skipped slots and in the slots past the count (so the blend reads whole groups of
/// four).
struct LaneInfluences {
    pivot: u16,
    joints: [u16; 8],
    weights: [f32; 8],
    /// `rigid_sums` of the weights when the source has them precomputed
    /// ([`LaneSource::RIGID_SUMS`]), else unused.
    rigid_sums: [f32; 2],
}

/// Where the DQS kernel reads each lane's influences from.
trait LaneSource {
    /// Whether [`LaneInfluences::rigid_sums`] is filled in (else the rigid kernel sums the
    /// weights itself, with the same operations).
    const RIGID_SUMS: bool;

    /// Lane `lane`'s influences (`count` slots; `C` the count when it is a constant, else
    /// 0), `None` for an unskinned lane (weights without a positive finite total).
    fn lane<const C: usize>(&self, lane: usize, count: usize) -> Option<LaneInfluences>;

    /// The block's validity masks and rigid sums as streams when the source has them, read
    /// as lanes at once (else the kernel moves each lane's into lanes with its blend).
    fn block_sums(&self) -> Option<(&[u32], &[[f32; 2]])>;
}

/// A block of a [`PreparedInfluences`]: the streams as they are.
struct PreparedLanes<'a>(PreparedBlock<'a>);

impl LaneSource for PreparedLanes<'_> {
    const RIGID_SUMS: bool = true;

    #[inline(always)]
    fn lane<const C: usize>(&self, lane: usize, count: usize) -> Option<LaneInfluences> {
        let b = &self.0;
        if b.valid[lane] == 0 {
            return None;
        }
        let count = if C == 0 { count } else { C };
        let at = lane * count;
        let mut joints = [0u16; 8];
        let mut weights = [SKIPPED; 8];
        joints[..count].copy_from_slice(&b.joints[at..at + count]);
        weights[..count].copy_from_slice(&b.weights[at..at + count]);
        Some(LaneInfluences {
            pivot: b.pivots[lane],
            joints,
            weights,
            rigid_sums: b.rigid_sums[lane],
        })
    }

    #[inline(always)]
    fn block_sums(&self) -> Option<(&[u32], &[[f32; 2]])> {
        Some((self.0.valid, self.0.rigid_sums))
    }
}

/// A block of raw influences: each lane is prepared (`prepare_vertex`, the scalar kernel's
/// operations) just before the kernel blends it. (Preparing the whole block into a stack
/// buffer first and reading it back cost 6-8% more instructions; see
/// `docs/performance.md`.)
struct RawLanes<'a> {
    joints: &'a [[u16; 8]],
    weights: &'a [[f32; 8]],
}

impl LaneSource for RawLanes<'_> {
    const RIGID_SUMS: bool = false;

    #[inline(always)]
    fn lane<const C: usize>(&self, lane: usize, count: usize) -> Option<LaneInfluences> {
        let count = if C == 0 { count } else { C };
        let mut joints = [0u16; 8];
        let mut weights = [SKIPPED; 8];
        let (pivot, valid) = prepare_vertex::<true>(
            &self.joints[lane],
            &self.weights[lane],
            &mut weights[..count],
            &mut joints[..count],
        );
        (valid != 0).then_some(LaneInfluences {
            pivot,
            joints,
            weights,
            rigid_sums: [0.0; 2],
        })
    }

    #[inline(always)]
    fn block_sums(&self) -> Option<(&[u32], &[[f32; 2]])> {
        None
    }
}

impl Block<'_, '_> {
    /// Picks the monomorphised kernel for `kind`, the presence of normals and the
    /// primitive's influence count.
    #[inline(always)]
    fn dispatch<const R: usize, L: Quads<R>>(
        &self,
        isa: L,
        kind: Kind,
        out_positions: &mut [Vec3],
        out_normals: Option<&mut [Vec3]>,
    ) -> usize {
        match (kind, out_normals) {
            (Kind::Lbs, Some(n)) => self.counted::<R, L, true, 0>(isa, out_positions, n),
            (Kind::Lbs, None) => self.counted::<R, L, false, 0>(isa, out_positions, &mut []),
            (Kind::Dqs, Some(n)) => self.counted::<R, L, true, 1>(isa, out_positions, n),
            (Kind::Dqs, None) => self.counted::<R, L, false, 1>(isa, out_positions, &mut []),
            (Kind::DqsRigid, Some(n)) => self.counted::<R, L, true, 2>(isa, out_positions, n),
            (Kind::DqsRigid, None) => self.counted::<R, L, false, 2>(isa, out_positions, &mut []),
        }
    }

    /// The kernel for the primitive's influence count: the usual counts 4 and 8 get a
    /// kernel of their own (`C` a constant, so the slot loops are unrolled and read the
    /// fixed 8-slot arrays without bounds checks), every other count one kernel that reads
    /// the count at run time (`C = 0`). A kernel for each count 1 to 8 was tried: about
    /// the same instructions per vertex for 4 influences, but 96 kernels instead of 36, and
    /// the crate's release build took 13 minutes instead of 5 on the shared development
    /// machine.
    #[inline(always)]
    fn counted<const R: usize, L: Quads<R>, const NORMALS: bool, const KIND: u8>(
        &self,
        isa: L,
        out_positions: &mut [Vec3],
        out_normals: &mut [Vec3],
    ) -> usize {
        let (p, n) = (out_positions, out_normals);
        match self.influences.count {
            0 => 0,
            4 => self.run::<R, L, NORMALS, KIND, 4>(isa, p, n),
            8 => self.run::<R, L, NORMALS, KIND, 8>(isa, p, n),
            _ => self.run::<R, L, NORMALS, KIND, 0>(isa, p, n),
        }
    }

    /// The kernel loop. `KIND`: 0 LBS, 1 two-phase DQS, 2 rigid DQS; `C` influences per
    /// vertex (0: the primitive's count, read at run time, at most 8 as validated).
    /// Without `NORMALS`, `out_normals` is empty and no normal is computed.
    #[inline(always)]
    fn run<const R: usize, L: Quads<R>, const NORMALS: bool, const KIND: u8, const C: usize>(
        &self,
        isa: L,
        out_positions: &mut [Vec3],
        out_normals: &mut [Vec3],
    ) -> usize {
        if KIND == 0 {
            return self.run_lbs::<NORMALS, C>(out_positions, out_normals);
        }
        match (self.prepared, self.small) {
            (Some(prepared), Some(small)) => self.run_dqs::<R, L, NORMALS, KIND, C, _, _>(
                isa,
                small,
                #[inline(always)]
                |v0| PreparedLanes(prepared.block(v0, 4 * R)),
                out_positions,
                out_normals,
            ),
            (Some(prepared), _) => self.run_dqs::<R, L, NORMALS, KIND, C, _, _>(
                isa,
                self.palette,
                #[inline(always)]
                |v0| PreparedLanes(prepared.block(v0, 4 * R)),
                out_positions,
                out_normals,
            ),
            (None, _) => self.run_dqs::<R, L, NORMALS, KIND, C, _, _>(
                isa,
                self.palette,
                #[inline(always)]
                |v0| RawLanes {
                    joints: &self.influences.joints[v0..v0 + 4 * R],
                    weights: &self.influences.weights[v0..v0 + 4 * R],
                },
                out_positions,
                out_normals,
            ),
        }
    }

    /// The DQS kernel loop over the range's full blocks of `4·R` vertices, each block's
    /// influences read from `lanes(first vertex)`.
    #[inline(always)]
    fn run_dqs<
        const R: usize,
        L: Quads<R>,
        const NORMALS: bool,
        const KIND: u8,
        const C: usize,
        S,
        P,
    >(
        &self,
        isa: L,
        rows: &P,
        lanes: impl Fn(usize) -> S,
        out_positions: &mut [Vec3],
        out_normals: &mut [Vec3],
    ) -> usize
    where
        S: LaneSource,
        P: RigidRows + ?Sized,
    {
        let full = out_positions.len() / (4 * R) * (4 * R);
        let bind = BindVertices::new(self.inputs, self.start, full);
        let zero = V3::splat(F(isa.splat_like(0.0)));
        // Empty without `NORMALS`.
        let mut out_normal_blocks = out_normals.chunks_exact_mut(4 * R);
        for (block, out_p) in out_positions[..full].chunks_exact_mut(4 * R).enumerate() {
            let b = block * 4 * R;
            let (p, n) = match bind {
                BindVertices::Plain { positions, normals } => (
                    V3::load(isa, &positions[b..b + 4 * R]),
                    match normals {
                        Some(ns) if NORMALS => V3::load(isa, &ns[b..b + 4 * R]),
                        _ => zero,
                    },
                ),
                BindVertices::Morphed(_) => {
                    let mut ps = [[Vec3::ZERO; 4]; R];
                    let mut ns = [[Vec3::ZERO; 4]; R];
                    for r in 0..R {
                        for k in 0..4 {
                            (ps[r][k], ns[r][k]) = bind.get(self.start, b + 4 * r + k);
                        }
                    }
                    (
                        V3::load(isa, ps.as_flattened()),
                        V3::load(isa, ns.as_flattened()),
                    )
                }
            };
            let (op, on) = self.vertex::<R, L, NORMALS, KIND, C, S, P>(
                isa,
                rows,
                &lanes(self.start + b),
                p,
                n,
            );
            op.store::<R>(out_p);
            if NORMALS {
                if let Some(out_n) = out_normal_blocks.next() {
                    on.store::<R>(out_n);
                }
            }
        }
        full
    }

    /// The LBS kernel: every vertex of the range (no scalar tail), one at a time, four
    /// components at a time ([`lbs_vertex`]).
    #[inline(always)]
    fn run_lbs<const NORMALS: bool, const C: usize>(
        &self,
        out_positions: &mut [Vec3],
        out_normals: &mut [Vec3],
    ) -> usize {
        let len = out_positions.len();
        let count = if C == 0 { self.influences.count } else { C };
        let bind = BindVertices::new(self.inputs, self.start, len);
        let morph = |k: usize| bind.get(self.start, k);
        match (self.prepared, bind) {
            // The usual case (prepared, nothing morphs): every stream zipped, so no index is
            // computed or bounds-checked per vertex (159 -> 137 instructions a vertex for 4
            // influences with normals, see `docs/performance.md`).
            (Some(prepared), BindVertices::Plain { positions, normals }) => {
                // `validate` requires normals whenever they are skinned, so the zips below
                // run over every vertex.
                debug_assert!(!NORMALS || normals.is_some_and(|n| n.len() == len));
                let b = prepared.block(self.start, len);
                let (weights, joints, valid) = (b.weights, b.joints, b.valid);
                let streams = weights
                    .chunks_exact(count)
                    .zip(joints.chunks_exact(count))
                    .zip(valid);
                let skin = |p: Vec3, n: Vec3, ((w, j), &v): ((&[f32], &[u16]), &u32)| {
                    lbs_vertex::<NORMALS>(self.palette, w, j, v != 0, p, n)
                };
                if NORMALS {
                    let vertices = positions.iter().zip(normals.unwrap_or_default());
                    for (((out_p, out_n), (&p, &n)), s) in out_positions
                        .iter_mut()
                        .zip(out_normals.iter_mut())
                        .zip(vertices)
                        .zip(streams)
                    {
                        (*out_p, *out_n) = skin(p, n, s);
                    }
                } else {
                    for ((out_p, &p), s) in out_positions.iter_mut().zip(positions).zip(streams) {
                        *out_p = skin(p, Vec3::ZERO, s).0;
                    }
                }
            }
            (Some(prepared), _) => {
                let b = prepared.block(self.start, len);
                let (weights, joints, valid) = (b.weights, b.joints, b.valid);
                for (k, out_p) in out_positions.iter_mut().enumerate() {
                    let (p, n) = morph(k);
                    let at = k * count;
                    let (op, on) = lbs_vertex::<NORMALS>(
                        self.palette,
                        &weights[at..at + count],
                        &joints[at..at + count],
                        valid[k] != 0,
                        p,
                        n,
                    );
                    *out_p = op;
                    if NORMALS {
                        out_normals[k] = on;
                    }
                }
            }
            (None, _) => {
                let joints = &self.influences.joints[self.start..self.start + len];
                let weights = &self.influences.weights[self.start..self.start + len];
                for (k, out_p) in out_positions.iter_mut().enumerate() {
                    let (p, n) = morph(k);
                    let (mut ws, mut js) = ([0.0f32; 8], [0u16; 8]);
                    let (_, valid) = prepare_vertex::<false>(
                        &joints[k],
                        &weights[k],
                        &mut ws[..count],
                        &mut js[..count],
                    );
                    let (op, on) = lbs_vertex::<NORMALS>(
                        self.palette,
                        &ws[..count],
                        &js[..count],
                        valid != 0,
                        p,
                        n,
                    );
                    *out_p = op;
                    if NORMALS {
                        out_normals[k] = on;
                    }
                }
            }
        }
        len
    }

    /// `skin_vertex` of `cpu.rs` for DQS (`KIND` 1 or 2) on `4·R` lanes; the normal is left
    /// unnormalised when not `NORMALS` (and then unused).
    ///
    /// The two stages of the module documentation. A lane
    /// whose weights do not sum to a positive finite total keeps zeros through the vector
    /// stage and is replaced by its morphed bind vertex at the end.
    #[inline(always)]
    fn vertex<
        const R: usize,
        L: Quads<R>,
        const NORMALS: bool,
        const KIND: u8,
        const C: usize,
        S: LaneSource,
        P: RigidRows + ?Sized,
    >(
        &self,
        isa: L,
        rows: &P,
        lanes: &S,
        p: V3<L>,
        n: V3<L>,
    ) -> (V3<L>, V3<L>) {
        // Each lane's blend is kept as whole registers (lane `4r + k` in row `[r][k]`) and
        // turned into lanes by transposes: the real and dual parts as one row (for 8 lanes
        // one 256-bit register, so one store per lane, read back by a load of the same
        // width: 162.6 instead of 169.8 instructions a vertex, and no 256-bit load of two
        // 128-bit stores, which does not forward), the scale/shear columns (two-phase DQS)
        // as one `Vec4` row each, and `[diagonal sum, off-diagonal sum, 1, 0]` (the rigid
        // fast path's sums and whether the lane is skinned), read from the prepared streams
        // instead when there are some. Rows of an unskinned lane stay zero. (32-byte rows
        // for the columns and sums too cost 5 more instructions a vertex two-phase, and 2
        // more with raw influences, for no time this machine could tell; storing each
        // component into its lane array took a scalar store and an address computation per
        // component: 208 instructions a vertex, for 4 influences.)
        let mut dq_rows = [[isa.dq_zero(); 4]; R];
        let block_sums = lanes.block_sums();
        let mut sums_rows = [[Vec4::ZERO; 4]; R];
        // The scale/shear columns (two-phase DQS only), one row array per column.
        let mut column_rows = [[[Vec4::ZERO; 4]; R]; 3];
        let count = if C == 0 { self.influences.count } else { C };
        // A local, so that its address and length need not be reloaded through `self`.
        let palette = self.palette;
        for lane in 0..4 * R {
            // An unskinned lane keeps zeros and is replaced by its bind vertex at the end.
            let Some(inf) = lanes.lane::<C>(lane, count) else {
                continue;
            };
            // What the sign tests below need of the pivot.
            let pivot = rows.pivot(inf.pivot);
            // Scale/shear columns (two-phase) or the diagonal and off-diagonal sums (rigid,
            // when the source has not summed them), real and dual parts.
            let mut s = [Vec3::ZERO; 3];
            let mut dg_of = [0.0f32; 2];
            let mut dq = isa.dq_zero();
            for group in 0..count.div_ceil(4) {
                let at = 4 * group;
                // Four slots at once (the slots past the count are skipped, and read joint
                // 0, which a skinned lane's palette has).
                let weights = Vec4::from_slice(&inf.weights[at..at + 4]);
                let joints = [0, 1, 2, 3].map(|i| inf.joints[at + i]);
                // Two-phase only: the slots' palette entries, for their scale/shear parts.
                let entries: Option<[&PaletteEntry; 4]> = (KIND == 1).then(|| {
                    [
                        &palette[usize::from(joints[0])],
                        &palette[usize::from(joints[1])],
                        &palette[usize::from(joints[2])],
                        &palette[usize::from(joints[3])],
                    ]
                });
                // Two-phase reads the rigid parts from the same entries (through `rows` too,
                // LLVM kept a second bounds check per slot).
                let reals = match entries {
                    Some([e0, e1, e2, e3]) if !P::SMALL => {
                        [e0, e1, e2, e3].map(|e| Vec4::from(e.rigid.real))
                    }
                    _ => [
                        rows.real(joints[0]),
                        rows.real(joints[1]),
                        rows.real(joints[2]),
                        rows.real(joints[3]),
                    ],
                };
                // `-wn` where the slot's rotation is in the pivot's opposite hemisphere.
                let signed = isa.dq_signs(rows.signed(isa, pivot, joints, reals, weights));
                let (weight_lanes, weights) = (weights, weights.to_array());
                // One expansion per slot with a constant index (a loop over the four was kept
                // as a loop, reading each lane through memory; a closure called four times was
                // left out of line, and so compiled without AVX, once it held bounds checks).
                macro_rules! add {
                    ($i:literal, $test:literal) => {{
                        let wn = weights[$i];
                        // A skipped slot holds NaN.
                        if !($test && wn.is_nan()) {
                            if let Some(entries) = entries {
                                let e: &PaletteEntry = entries[$i];
                                s[0] += e.scale_shear.x_axis * wn;
                                s[1] += e.scale_shear.y_axis * wn;
                                s[2] += e.scale_shear.z_axis * wn;
                            } else if !S::RIGID_SUMS {
                                // Identity columns: `1 · wn` on the diagonal, `0 · wn` off it
                                // (`rigid_sums` of `prepared.rs`).
                                dg_of[0] += 1.0 * wn;
                                dg_of[1] += 0.0 * wn;
                            }
                            let row = match entries {
                                Some(e) if !P::SMALL => [reals[$i], Vec4::from(e[$i].rigid.dual)],
                                _ => rows.row(joints[$i]),
                            };
                            dq = isa.dq_add(dq, row, signed, $i);
                        }
                    }};
                }
                // The usual group has no skipped slot: one test for the four instead of
                // one per slot (the same additions either way).
                if weight_lanes.is_nan_mask().any() {
                    add!(0, true);
                    add!(1, true);
                    add!(2, true);
                    add!(3, true);
                } else {
                    add!(0, false);
                    add!(1, false);
                    add!(2, false);
                    add!(3, false);
                }
            }
            let [dg, of] = if S::RIGID_SUMS { inf.rigid_sums } else { dg_of };
            // Lane `lane` is row `[lane / 4][lane % 4]`; indexed flat, one address a store
            // (the two indices cost 14 instructions a lane).
            if KIND == 1 {
                for (rows, s) in column_rows.iter_mut().zip(s) {
                    rows.as_flattened_mut()[lane] = s.extend(0.0);
                }
            }
            dq_rows.as_flattened_mut()[lane] = dq;
            if block_sums.is_none() {
                sums_rows.as_flattened_mut()[lane] = Vec4::new(dg, of, 1.0, 0.0);
            }
        }
        let (real, dual) = isa.dq_lanes(dq_rows);
        let zero = F(isa.splat_like(0.0));
        let (diag, off, valid) = match block_sums {
            // All-ones masks read as floats are NaNs, zeros are `+0.0`.
            Some((valid, sums)) => {
                let (diag, off) = isa.sums_lanes(sums);
                let valid = F(isa.load_lanes(bytemuck::cast_slice(valid))).is_nan();
                (F(diag), F(off), valid)
            }
            None => {
                let sums = rows_to_lanes(isa, sums_rows);
                (sums.v.x, sums.v.y, sums.v.z.ne(zero))
            }
        };
        let a = if KIND == 1 {
            // Three calls, not `array::map`, which LLVM may leave out of line (then compiled
            // without the AVX features; measured so for a four-element map).
            let [r0, r1, r2] = column_rows;
            let (c0, c1) = (rows_to_lanes(isa, r0).v, rows_to_lanes(isa, r1).v);
            let c2 = rows_to_lanes(isa, r2).v;
            Affine { c0, c1, c2 }
        } else {
            Affine {
                c0: V3 {
                    x: diag,
                    y: off,
                    z: off,
                },
                c1: V3 {
                    x: off,
                    y: diag,
                    z: off,
                },
                c2: V3 {
                    x: off,
                    y: off,
                    z: diag,
                },
            }
        };
        // Phase 1: scale and shear.
        let ps = a.apply_linear(p);
        let ns = if NORMALS { a.cofactor_normal(n) } else { n };
        // Phase 2: the normalised blended rigid motion.
        let len = real.dot4(real).sqrt();
        let degenerate = len.is_nan().or(len.eq(zero)).or(valid.not());
        let inv_len = len.recip();
        let r = real.scale(inv_len);
        let d0 = dual.scale(inv_len);
        let d = d0.sub(r.scale(r.dot4(d0)));
        // `(r⃗ × d⃗ + w_r d⃗) − w_d r⃗`, then · 2 (the order of `cpu.rs`).
        let t =
            r.v.cross(d.v)
                .add(d.v.scale(r.w))
                .sub(r.v.scale(d.w))
                .scale(zero.splat_like(2.0));
        let moved = rotate(r, ps).add(t);
        let out_p = valid.select3(degenerate.select3(ps, moved), p);
        let out_n = if NORMALS {
            let rotated = degenerate.select3(ns, rotate(r, ns));
            normalize_or_zero(valid.select3(rotated, n))
        } else {
            n
        };
        (out_p, out_n)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::DualQuat;
    use crate::scene::MorphTarget;
    use crate::skin::cpu::validate_influences;
    use crate::skin::Deform;
    use glam::{Mat3, Mat4, Quat};

    use crate::test_rng::Xorshift as Rng;

    fn random_vec3(rng: &mut Rng) -> Vec3 {
        Vec3::new(rng.signed(), rng.signed(), rng.signed())
    }

    fn rigid(rng: &mut Rng) -> PaletteEntry {
        let q = Quat::from_axis_angle(random_vec3(rng).normalize_or(Vec3::Y), rng.unit() * 6.3);
        PaletteEntry::from_matrix(Mat4::from_rotation_translation(q, random_vec3(rng) * 3.0))
    }

    fn scaled(rng: &mut Rng) -> PaletteEntry {
        let q = Quat::from_axis_angle(random_vec3(rng).normalize_or(Vec3::X), rng.unit() * 6.3);
        let s = Vec3::new(0.5 + rng.unit(), 0.5 + rng.unit(), -0.5 - rng.unit());
        PaletteEntry::from_matrix(Mat4::from_scale_rotation_translation(
            s,
            q,
            random_vec3(rng),
        ))
    }

    /// One scenario: a mesh, its influences, a palette, morph targets.
    struct Case {
        positions: Vec<Vec3>,
        normals: Vec<Vec3>,
        influences: Influences,
        palette: Vec<PaletteEntry>,
        targets: Vec<MorphTarget>,
        morph_weights: Vec<f32>,
    }

    /// `vertices` random vertices with `count` slots; edge vertices mixed in: all weights
    /// zero, one nonzero weight, zero-length normals, negative and tiny weights, equal
    /// weights (pivot ties), and joints outside the palette in zero-weight slots.
    fn case(seed: u64, vertices: usize, count: usize, palette: Vec<PaletteEntry>) -> Case {
        let mut rng = Rng::new(seed);
        let joints_len = palette.len() as u16;
        let mut influences = Influences {
            count,
            ..Default::default()
        };
        let mut positions = Vec::new();
        let mut normals = Vec::new();
        for v in 0..vertices {
            positions.push(random_vec3(&mut rng) * 2.0);
            normals.push(if v % 7 == 3 {
                Vec3::ZERO
            } else {
                random_vec3(&mut rng).normalize_or(Vec3::Z)
            });
            let mut j = [0u16; 8];
            let mut w = [0f32; 8];
            for k in 0..count {
                j[k] = (rng.next_u64() % u64::from(joints_len)) as u16;
                w[k] = rng.unit();
            }
            match v % 11 {
                0 => w = [0.0; 8],
                1 => {
                    w = [0.0; 8];
                    w[v % count] = 0.7;
                }
                2 => {
                    w[0] = 0.0;
                    j[0] = u16::MAX;
                }
                3 => w[..count].fill(0.25),
                4 if count > 1 => w[1] = -0.1,
                5 => w[0] = 1e-30,
                6 if count > 1 => w[1] = -0.0,
                _ => {}
            }
            influences.joints.push(j);
            influences.weights.push(w);
        }
        let targets = vec![MorphTarget {
            tangents: None,
            positions: Some((0..vertices).map(|_| random_vec3(&mut rng) * 0.1).collect()),
            normals: Some((0..vertices).map(|_| random_vec3(&mut rng) * 0.1).collect()),
        }];
        Case {
            positions,
            normals,
            influences,
            palette,
            targets,
            morph_weights: vec![0.3],
        }
    }

    /// How a test job gives its influences.
    #[derive(Clone, Copy, Debug, PartialEq)]
    enum Form {
        /// Raw `Influences` (each vertex prepared as the kernel reaches it).
        Raw,
        /// A `PreparedInfluences` built from them.
        Prepared,
    }

    /// Runs `c` with `width` (through `skin_range`, the scalar kernel finishing the tail) and
    /// returns positions and normals (when `with_normals`).
    fn run(
        c: &Case,
        method: SkinningMethod,
        width: KernelWidth,
        with_normals: bool,
        form: Form,
    ) -> (Vec<Vec3>, Vec<Vec3>) {
        let n = c.positions.len();
        let mut out_p = vec![Vec3::splat(f32::NAN); n];
        let mut out_n = vec![Vec3::splat(f32::NAN); n];
        validate_influences(&c.influences, c.palette.len(), n).expect("valid case");
        let prepared = PreparedInfluences::new(c.influences.clone()).expect("prepares");
        prepared.check(c.palette.len(), n).expect("valid case");
        let deform = match form {
            Form::Raw => Deform::Skinned {
                influences: &c.influences,
                palette: &c.palette,
                method,
            },
            Form::Prepared => Deform::Prepared {
                influences: &prepared,
                palette: &c.palette,
                method,
            },
        };
        let inputs = JobInputs {
            positions: &c.positions,
            normals: with_normals.then_some(&c.normals[..]),
            targets: &c.targets,
            morph_weights: &c.morph_weights,
            tangents: None,
            deform,
        };
        inputs.run_range_with(width, 0, &mut out_p, with_normals.then_some(&mut out_n[..]));
        (out_p, out_n)
    }

    fn bits(v: &[Vec3]) -> Vec<[u32; 3]> {
        v.iter()
            .map(|p| [p.x.to_bits(), p.y.to_bits(), p.z.to_bits()])
            .collect()
    }

    fn check_all_widths(c: &Case, label: &str) {
        check_widths(c, label);
        // The same without morphing (zero morph weights), where the kernels read the bind
        // vertices directly instead of through `morph_vertex`.
        let unmorphed = Case {
            positions: c.positions.clone(),
            normals: c.normals.clone(),
            influences: c.influences.clone(),
            palette: c.palette.clone(),
            targets: c.targets.clone(),
            morph_weights: vec![0.0; c.morph_weights.len()],
        };
        check_widths(&unmorphed, &format!("{label}, unmorphed"));
    }

    fn check_widths(c: &Case, label: &str) {
        for method in [SkinningMethod::Dqs, SkinningMethod::Lbs] {
            for with_normals in [true, false] {
                // The reference: the scalar kernel on the raw influences.
                let (rp, rn) = run(c, method, KernelWidth::Scalar, with_normals, Form::Raw);
                let widths = [
                    KernelWidth::Scalar,
                    KernelWidth::Lanes4,
                    KernelWidth::Lanes8,
                ];
                for (width, form) in widths
                    .into_iter()
                    .flat_map(|w| [(w, Form::Raw), (w, Form::Prepared)])
                    .skip(1)
                {
                    let (p, n) = run(c, method, width, with_normals, form);
                    let what =
                        format!("{label} {method:?} {width:?} {form:?} normals={with_normals}");
                    let (rb, b) = (bits(&rp), bits(&p));
                    for v in 0..rb.len() {
                        assert_eq!(rb[v], b[v], "{what}: position of vertex {v}");
                    }
                    if with_normals {
                        let (rb, b) = (bits(&rn), bits(&n));
                        for v in 0..rb.len() {
                            assert_eq!(rb[v], b[v], "{what}: normal of vertex {v}");
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn every_width_matches_the_scalar_kernel_with_rigid_palettes() {
        // Every slot count, not only the common 4 and 8.
        for count in 1..=8 {
            let mut rng = Rng::new(0x51ED + count as u64);
            let palette: Vec<_> = (0..13).map(|_| rigid(&mut rng)).collect();
            assert!(is_rigid(&palette));
            // 203 vertices: full blocks of 4 and 8 and a tail.
            check_all_widths(&case(7 + count as u64, 203, count, palette), "rigid");
        }
    }

    #[test]
    fn every_width_matches_the_scalar_kernel_with_joints_past_255() {
        // Rigid DQS over prepared influences reads the small 256-row palette when every
        // joint named is below 256, even if the palette is longer, and the palette itself
        // otherwise.
        let mut rng = Rng::new(0x2561);
        let palette: Vec<_> = (0..300).map(|_| rigid(&mut rng)).collect();
        let wide = case(41, 203, 4, palette);
        let prepared = PreparedInfluences::new(wide.influences.clone()).expect("prepares");
        assert!(prepared.max_joint().is_some_and(|m| m >= 256));
        check_all_widths(&wide, "joints up to 299");
        let mut narrow = wide;
        for j in narrow.influences.joints.iter_mut().flatten() {
            *j = if *j == u16::MAX { *j } else { *j % 256 };
        }
        let prepared = PreparedInfluences::new(narrow.influences.clone()).expect("prepares");
        assert!(prepared.max_joint().is_some_and(|m| m < 256));
        check_all_widths(&narrow, "joints below 256 of a 300-entry palette");
    }

    #[test]
    fn the_hemisphere_table_is_the_scalar_pivot_test() {
        // Random rotations, each also negated (the same rotation, opposite hemisphere), a
        // zero and a NaN real part, so every bit pattern and both edges of `< 0` occur.
        let mut rng = Rng::new(0x4E15);
        let mut palette: Vec<_> = (0..127).map(|_| rigid(&mut rng)).collect();
        let flipped: Vec<_> = palette
            .iter()
            .map(|e| {
                let mut f = *e;
                f.rigid.real = -e.rigid.real;
                f
            })
            .collect();
        palette.extend(flipped);
        let mut zero = rigid(&mut rng);
        zero.rigid.real = Quat::from_xyzw(0.0, -0.0, 0.0, 0.0);
        let mut nan = rigid(&mut rng);
        nan.rigid.real = Quat::from_xyzw(f32::NAN, 0.0, 0.0, 1.0);
        palette.extend([zero, nan]);
        assert_eq!(palette.len(), 256);
        let dot4 = |a: Vec4, b: Vec4| a.x * b.x + a.y * b.y + a.z * b.z + a.w * b.w;
        // One table refilled for fewer joints each time, as a thread's table is reused.
        let mut signs = new_pair_signs();
        for joints in [256, 200, 65, 64, 13, 1] {
            fill_pair_signs(&mut signs, &palette, joints);
            for p in 0..joints {
                for j in 0..joints {
                    let expected =
                        dot4(palette[p].rigid.real.into(), palette[j].rigid.real.into()) < 0.0;
                    assert_eq!(
                        signs[p][j],
                        u8::from(expected),
                        "pivot {p}, joint {j}, {joints} joints"
                    );
                }
            }
        }
    }

    #[test]
    fn every_width_matches_the_scalar_kernel_through_the_hemisphere_table() {
        // Enough vertices over 256 joints for DQS to build its pair table
        // (`small_rigid_min_vertices`), joints across the whole 256-byte row, and each
        // rotation twice with opposite signs.
        let mut rng = Rng::new(0x7AB1);
        let mut palette: Vec<_> = (0..128).map(|_| rigid(&mut rng)).collect();
        let flipped: Vec<_> = palette
            .iter()
            .map(|e| {
                let mut f = *e;
                f.rigid = DualQuat {
                    real: -e.rigid.real,
                    dual: -e.rigid.dual,
                };
                f
            })
            .collect();
        palette.extend(flipped);
        let vertices = small_rigid_min_vertices(256) + 11;
        check_widths(&case(77, vertices, 4, palette.clone()), "256 joints");
        // Two-phase DQS reads the same table (and the palette for scale and shear).
        for k in [3, 100, 200] {
            palette[k] = scaled(&mut rng);
        }
        assert!(!is_rigid(&palette));
        check_widths(&case(78, vertices, 4, palette), "256 joints, scaled");
    }

    #[test]
    fn every_width_matches_the_scalar_kernel_with_scale_and_shear() {
        for count in [1, 3, 4, 5, 8] {
            let mut rng = Rng::new(0xABCD + count as u64);
            let mut palette: Vec<_> = (0..9).map(|_| rigid(&mut rng)).collect();
            palette.extend((0..4).map(|_| scaled(&mut rng)));
            // A degenerate joint (zero scale) and a sheared one.
            palette.push(PaletteEntry::from_matrix(Mat4::from_scale(Vec3::new(
                0.0, 1.0, 1.0,
            ))));
            palette.push(PaletteEntry::from_matrix(Mat4::from_mat3(Mat3::from_cols(
                Vec3::X,
                Vec3::new(0.5, 1.0, 0.0),
                Vec3::Z,
            ))));
            assert!(!is_rigid(&palette));
            check_all_widths(&case(99 + count as u64, 205, count, palette), "scaled");
        }
    }

    #[test]
    fn every_width_matches_the_scalar_kernel_on_antipodal_quaternions() {
        // Every joint twice, once with its real part negated (the same rotation), and
        // joints about 180° apart, so sign alignment to the pivot decides every blend.
        let mut rng = Rng::new(0xA471);
        let mut palette = Vec::new();
        for _ in 0..6 {
            let e = rigid(&mut rng);
            let mut flipped = e;
            flipped.rigid = DualQuat {
                real: -e.rigid.real,
                dual: -e.rigid.dual,
            };
            palette.push(e);
            palette.push(flipped);
        }
        let half_turn = |axis: Vec3| {
            PaletteEntry::from_matrix(Mat4::from_quat(Quat::from_axis_angle(
                axis,
                std::f32::consts::PI,
            )))
        };
        palette.push(half_turn(Vec3::X));
        palette.push(half_turn(Vec3::Y));
        palette.push(PaletteEntry::from_matrix(Mat4::IDENTITY));
        for count in [1, 4, 8] {
            check_all_widths(
                &case(31 + count as u64, 160, count, palette.clone()),
                "antipodal",
            );
        }
        // A zero real part (hand-built, not from a matrix) under every influence: the
        // blended real part has length 0, the degenerate branch (phase one only).
        let mut c = case(5, 16, 2, palette[..2].to_vec());
        for (j, w) in c
            .influences
            .joints
            .iter_mut()
            .zip(&mut c.influences.weights)
        {
            *j = [1, 1, 0, 0, 0, 0, 0, 0];
            *w = [0.5, 0.5, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
        }
        c.palette[1].rigid = DualQuat {
            real: Quat::from_xyzw(0.0, 0.0, 0.0, 0.0),
            dual: Quat::from_xyzw(0.0, 0.0, 0.0, 0.0),
        };
        check_all_widths(&c, "cancelling");
    }

    #[test]
    fn the_rigid_fast_path_equals_the_general_two_phase_path() {
        let mut rng = Rng::new(0xF00D);
        let palette: Vec<_> = (0..10).map(|_| rigid(&mut rng)).collect();
        let c = case(3, 96, 4, palette);
        let prepared_influences = PreparedInfluences::new(c.influences.clone()).expect("prepares");
        let mut signs = new_pair_signs();
        fill_pair_signs(&mut signs, &c.palette, c.palette.len());
        let rows = SmallRigid {
            rows: small_rows(&c.palette),
            signs: &signs,
        };
        // Raw; prepared with the palette's own rows; prepared with the small rows.
        for (width, prepared, small) in [KernelWidth::Lanes4, KernelWidth::Lanes8]
            .into_iter()
            .flat_map(|w| {
                [
                    (w, None, None),
                    (w, Some(&prepared_influences), None),
                    (w, Some(&prepared_influences), Some(&rows)),
                ]
            })
        {
            let job = Block {
                inputs: &JobInputs {
                    positions: &c.positions,
                    normals: Some(&c.normals),
                    targets: &c.targets,
                    morph_weights: &c.morph_weights,
                    tangents: None,
                    deform: Deform::Matrix(Mat4::IDENTITY),
                },
                influences: &c.influences,
                prepared,
                palette: &c.palette,
                small,
                start: 0,
            };
            let mut fast = (vec![Vec3::ZERO; 96], vec![Vec3::ZERO; 96]);
            let mut general = fast.clone();
            let four = |fast: &mut (Vec<Vec3>, Vec<Vec3>), general: &mut (Vec<Vec3>, Vec<Vec3>)| {
                (
                    job.run::<1, _, true, 2, 4>(Vec4::ZERO, &mut fast.0, &mut fast.1),
                    job.run::<1, _, true, 1, 4>(Vec4::ZERO, &mut general.0, &mut general.1),
                )
            };
            let (a, b) = match width {
                #[cfg(target_arch = "x86_64")]
                KernelWidth::Lanes8 => match pulp::x86::V3::try_new() {
                    Some(v3) => (
                        job.run::<2, _, true, 2, 4>(Lanes8::zero(v3), &mut fast.0, &mut fast.1),
                        job.run::<2, _, true, 1, 4>(
                            Lanes8::zero(v3),
                            &mut general.0,
                            &mut general.1,
                        ),
                    ),
                    None => four(&mut fast, &mut general),
                },
                _ => four(&mut fast, &mut general),
            };
            assert_eq!((a, b), (96, 96));
            assert_eq!(bits(&fast.0), bits(&general.0), "{width:?} positions");
            assert_eq!(bits(&fast.1), bits(&general.1), "{width:?} normals");
        }
    }

    #[test]
    fn a_non_finite_joint_under_a_zero_weight_is_never_read() {
        // A NaN or infinite palette entry named only by zero-weight slots (`+0.0` and
        // `-0.0`) changes nothing on any width, as in the scalar kernel: rigid palettes (the
        // entry's matrix and dual quaternion poisoned) and two-phase ones (its scale/shear
        // too).
        let mut rng = Rng::new(0x0DD);
        let base: Vec<_> = (0..5).map(|_| rigid(&mut rng)).collect();
        let mut poisoned = rigid(&mut rng);
        poisoned.matrix.x_axis = Vec4::splat(f32::NAN);
        poisoned.matrix.w_axis = Vec4::splat(f32::INFINITY);
        poisoned.rigid.real = Quat::from_xyzw(f32::NAN, f32::INFINITY, 0.0, 1.0);
        poisoned.rigid.dual = Quat::from_xyzw(f32::INFINITY, 0.0, f32::NAN, 0.0);
        let mut sheared = poisoned;
        sheared.scale_shear.y_axis = Vec3::splat(f32::NEG_INFINITY);
        for (label, bad, rigid_palette) in [
            ("poisoned", poisoned, true),
            ("poisoned scale", sheared, false),
        ] {
            let mut palette = base.clone();
            palette.push(bad);
            assert_eq!(is_rigid(&palette), rigid_palette);
            let mut c = case(21, 40, 4, palette);
            for (v, (j, w)) in c
                .influences
                .joints
                .iter_mut()
                .zip(&mut c.influences.weights)
                .enumerate()
            {
                // Only zero weights name the poisoned joint 5.
                for s in 0..4 {
                    if j[s] == 5 {
                        j[s] = 0;
                    }
                }
                j[v % 4] = 5;
                w[v % 4] = if v % 3 == 0 { -0.0 } else { 0.0 };
            }
            check_all_widths(&c, label);
        }
    }

    #[test]
    fn non_finite_weights_leave_the_vertex_in_place_on_every_width() {
        let mut rng = Rng::new(0xBAD);
        let palette: Vec<_> = (0..4).map(|_| rigid(&mut rng)).collect();
        let mut c = case(8, 24, 4, palette);
        for (v, (j, w)) in c
            .influences
            .joints
            .iter_mut()
            .zip(&mut c.influences.weights)
            .enumerate()
        {
            *j = [0, 1, 2, 3, 0, 0, 0, 0];
            match v % 4 {
                0 => w[0] = f32::NAN,
                1 => w[1] = f32::INFINITY,
                2 => *w = [f32::MAX, f32::MAX, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
                _ => *w = [-1.0, 0.5, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            }
        }
        check_all_widths(&c, "non-finite");
    }

    #[test]
    fn the_current_width_is_one_the_cpu_runs() {
        let w = KernelWidth::current();
        assert!(w.lanes() <= KernelWidth::best_available().lanes());
        assert!(matches!(
            KernelWidth::best_available(),
            KernelWidth::Lanes4 | KernelWidth::Lanes8
        ));
    }
}
