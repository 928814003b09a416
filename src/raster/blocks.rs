//! The block raster: one triangle's coverage and keys over blocks of `N` samples of a row at
//! once (one sample per lane), by exactly the integer rules of [`super::rules`].
//!
//! Every lane computes what the per-sample rule computes for its sample: the three i64 edge
//! weights, the coverage test with the top-left rule (`w ≥ 1`, or `w ≥ 0` on a top-left
//! edge), the floor quotients `b1 = (w1 << 16) / A` and `b2 = (w2 << 16) / A`, the depth
//! and the key. Nothing is rounded differently: the lanes only replace divisions and
//! multiplications by exact integer steps.
//!
//! - **Edge weights** are linear in the sample: a block's lane `n` has `w + n·dx` (`dx` the
//!   weight's step per column, `−(Yj − Yi)·256`), the next block `w + N·dx`, the next row
//!   `w + dy` (`dy = (Xj − Xi)·256`). i64 throughout, as the rule; a weight in the box is at
//!   most `2^47` in magnitude (vertices within the guard band), so no step overflows.
//! - **Quotients** are kept as `q = ⌊M / A⌋` and `r = M − qA ∈ [0, A)` of the numerator
//!   `M = w << 16`; a step of the numerator by `s` adds `⌊s/A⌋` to `q` and `s mod A` to `r`,
//!   with a carry when `r ≥ A`. Lane `n`'s quotient is the block's plus the precomputed
//!   `⌊n·s/A⌋`, `n·s mod A` and one carry, so a block needs no division; a row of the box
//!   costs none either (its start is stepped from the row above), and a triangle's set-up
//!   costs six (the column and row steps and the quotients at the box's first sample). For
//!   covered samples `w1, w2 ∈ [0, A]`, so `q ∈ [0, 2^16]` is the rule's quotient (floor and
//!   truncation agree there). Samples outside the triangle can have a quotient beyond i64
//!   (`|w| ≤ 2^47` with `A = 1`): those lanes compute with wrapping arithmetic, which is
//!   exact modulo 2^64, so every covered lane, whose true value fits, gets it exactly; their
//!   keys are discarded.
//! - **Depth**: `z0 + ((b1·(z1 − z0) + b2·(z2 − z0)) >> 16)`, clamped, from 32-bit factors
//!   (`b ≤ 2^16`, `|z1 − z0| < 2^24`) with i64 products, as the rule.
//!
//! Two ways through a row, both exact:
//! - **narrow boxes** (fewer than [`MASK_MAX_WIDTH`] samples): every block of the row is
//!   tested lane by lane; a block where no lane passes all three edges is skipped without
//!   computing a key (block rejection), and since a row's covered samples are one run, the
//!   row ends at the first empty block after a covered one;
//! - **wide boxes**: the row's covered run is found by [`super::rules::covered_run`] (one
//!   division per edge), and its blocks are accepted whole (trivial acceptance: every sample
//!   of the run passes every edge), so they compute keys without a coverage test.
//!
//! Widths ([`RasterKernel`]): 8 lanes compiled for AVX2 (entered through [`pulp`]'s safe
//! run-time dispatch when the CPU has it), 4 lanes compiled for the target's baseline, and
//! the scalar path of [`super::rules::raster_triangle`]. `RIGBLEND_RASTER_SIMD=scalar|4|8`
//! forces one. The tests compare every width with the per-sample rule.

// Lane loops index several lane arrays at once; plain index loops are what the vectoriser
// turns into one vector instruction each.
#![allow(clippy::needless_range_loop)]

use super::rules::{
    band_rows, covered_run, edge_weights, sample_center, FloorStep, TriangleSetup,
    BARYCENTRIC_BITS, DEPTH_MAX, SUBPIXEL_SCALE,
};

/// Boxes narrower than this many samples are tested block by block; wider ones find each
/// row's covered run first.
pub const MASK_MAX_WIDTH: u32 = 32;

/// The raster kernel [`super::rules::raster_triangle`] uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum RasterKernel {
    /// The scalar path: per-sample tests on narrow boxes, covered runs with stepped
    /// quotients on wide ones.
    Scalar,
    /// 4 samples at once, compiled for the target's baseline vector unit.
    Lanes4,
    /// 8 samples at once, compiled for AVX2 (x86-64 only, chosen when the CPU has it).
    Lanes8,
}

impl RasterKernel {
    /// `RIGBLEND_RASTER_SIMD` when set to `scalar`, `4` or `8` (8 without AVX2 falls back
    /// to 4), else the widest the CPU runs. Read once per process; an unknown value is
    /// reported once on stderr and ignored.
    #[must_use]
    pub fn current() -> Self {
        static KERNEL: std::sync::OnceLock<RasterKernel> = std::sync::OnceLock::new();
        *KERNEL.get_or_init(|| {
            let best = Self::best_available();
            match std::env::var("RIGBLEND_RASTER_SIMD").as_deref() {
                Err(_) | Ok("8") => best,
                Ok("scalar") => Self::Scalar,
                Ok("4") => Self::Lanes4,
                Ok(other) => {
                    eprintln!(
                        "warning: RIGBLEND_RASTER_SIMD={other:?} is not scalar, 4 or 8; using {best:?}"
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

    /// Every kernel this CPU runs, narrowest first (what the tests compare).
    #[must_use]
    pub fn available() -> Vec<Self> {
        let mut all = vec![Self::Scalar, Self::Lanes4];
        if lanes8_available() {
            all.push(Self::Lanes8);
        }
        all
    }
}

#[cfg(target_arch = "x86_64")]
fn lanes8_available() -> bool {
    pulp::x86::V3::is_available()
}

#[cfg(not(target_arch = "x86_64"))]
fn lanes8_available() -> bool {
    false
}

/// Which keys of a block may be written: all (the visibility buffer) or those at or above
/// the sample's lower bound (a peeled layer; one bound per sample of the band).
#[derive(Clone, Copy)]
pub(super) enum Bound<'a> {
    /// Every key takes part.
    All,
    /// Only keys `≥ lower[at]`.
    Lower(&'a [u64]),
}

/// Rasterises `tri` into `band` (rows `row0..`) with a block kernel; the caller has chosen
/// a width other than [`RasterKernel::Scalar`] (which falls back to 4 lanes here).
pub(super) fn raster(
    kernel: RasterKernel,
    tri: &TriangleSetup,
    triangle_id: u32,
    band: &mut [u64],
    row0: u32,
    sample_width: u32,
    bound: Bound<'_>,
) {
    match kernel {
        RasterKernel::Lanes8 => lanes8(tri, triangle_id, band, row0, sample_width, bound),
        RasterKernel::Scalar | RasterKernel::Lanes4 => {
            raster_n::<4>(tri, triangle_id, band, row0, sample_width, bound);
        }
    }
}

#[cfg(target_arch = "x86_64")]
fn lanes8(
    tri: &TriangleSetup,
    triangle_id: u32,
    band: &mut [u64],
    row0: u32,
    sample_width: u32,
    bound: Bound<'_>,
) {
    match pulp::x86::V3::try_new() {
        Some(v3) => v3.vectorize(Lanes8Call {
            tri,
            triangle_id,
            band,
            row0,
            sample_width,
            bound,
        }),
        None => raster_n::<4>(tri, triangle_id, band, row0, sample_width, bound),
    }
}

/// The 8-lane raster's arguments, called inside [`pulp`]'s AVX2 context. A struct with an
/// `#[inline(always)]` `call` rather than a closure: a closure is entered through its
/// `FnOnce::call_once` shim, which is not inlined, so its body would be compiled without
/// AVX2 (measured: no vector instruction in it).
#[cfg(target_arch = "x86_64")]
struct Lanes8Call<'t, 'b, 'l> {
    tri: &'t TriangleSetup,
    triangle_id: u32,
    band: &'b mut [u64],
    row0: u32,
    sample_width: u32,
    bound: Bound<'l>,
}

#[cfg(target_arch = "x86_64")]
impl pulp::NullaryFnOnce for Lanes8Call<'_, '_, '_> {
    type Output = ();

    #[inline(always)]
    fn call(self) {
        raster_n::<8>(
            self.tri,
            self.triangle_id,
            self.band,
            self.row0,
            self.sample_width,
            self.bound,
        );
    }
}

#[cfg(not(target_arch = "x86_64"))]
fn lanes8(
    tri: &TriangleSetup,
    triangle_id: u32,
    band: &mut [u64],
    row0: u32,
    sample_width: u32,
    bound: Bound<'_>,
) {
    raster_n::<4>(tri, triangle_id, band, row0, sample_width, bound);
}

/// `q = ⌊M / A⌋` (wrapping) and `r = M − qA ∈ [0, A)` of a stepped numerator `M`.
#[derive(Clone, Copy, Debug)]
struct Quotient {
    q: i64,
    r: i64,
}

impl Quotient {
    /// `M += step`.
    #[inline(always)]
    fn advance(&mut self, step: FloorStep, area: i64) {
        self.r += step.r;
        let carry = i64::from(self.r >= area);
        self.q = self.q.wrapping_add(step.q).wrapping_add(carry);
        self.r -= carry * area;
    }

    /// The quotient of `w << 16` for any `|w| ≤ 2^47` (`q` modulo 2^64 where it exceeds
    /// i64): `w = hA + l` with `0 ≤ l < A`, so `⌊2^16 w / A⌋ = 2^16 h + ⌊2^16 l / A⌋`.
    #[inline(always)]
    fn of_weight(w: i64, area: i64) -> Self {
        if w.unsigned_abs() < 1 << 46 {
            let m = w << BARYCENTRIC_BITS;
            return Self {
                q: m.div_euclid(area),
                r: m.rem_euclid(area),
            };
        }
        let (h, l) = (w.div_euclid(area), w.rem_euclid(area));
        let m = l << BARYCENTRIC_BITS;
        Self {
            q: (h << BARYCENTRIC_BITS).wrapping_add(m / area),
            r: m % area,
        }
    }
}

/// `a + b` of two steps by the same `A`.
#[inline(always)]
fn add_steps(a: FloorStep, b: FloorStep, area: i64) -> FloorStep {
    let r = a.r + b.r;
    let carry = i64::from(r >= area);
    FloorStep {
        q: a.q.wrapping_add(b.q).wrapping_add(carry),
        r: r - carry * area,
    }
}

/// A triangle's constants for `N`-lane blocks.
struct Lanes<const N: usize> {
    area: i64,
    key_id: u64,
    z0: i64,
    /// `z1 − z0` and `z2 − z0`: 24-bit depths, so their differences fit i32.
    dz: [i32; 2],
    /// Least passing weight per edge (1, or 0 on a top-left edge).
    least: [i64; 3],
    /// Weight step per column, per edge.
    col: [i64; 3],
    /// `n · col` for lane `n`, per edge.
    lane_w: [[i64; N]; 3],
    /// `⌊n · s / A⌋` and `n · s mod A` of the numerator step `s = col << 16` of `w1`, `w2`.
    lane_q: [[i64; N]; 2],
    lane_r: [[i64; N]; 2],
    /// The numerator steps of `w1`, `w2` for one block of `N` columns.
    block_q: [FloorStep; 2],
}

impl<const N: usize> Lanes<N> {
    #[inline(always)]
    fn new(tri: &TriangleSetup, triangle_id: u32, col: [i64; 3]) -> Self {
        let area = tri.area;
        let col_q = [
            FloorStep::new(col[1] << BARYCENTRIC_BITS, area),
            FloorStep::new(col[2] << BARYCENTRIC_BITS, area),
        ];
        let mut lane_w = [[0i64; N]; 3];
        for k in 0..3 {
            for n in 0..N {
                lane_w[k][n] = col[k] * n as i64;
            }
        }
        let mut lane_q = [[0i64; N]; 2];
        let mut lane_r = [[0i64; N]; 2];
        let mut block_q = [FloorStep { q: 0, r: 0 }; 2];
        for k in 0..2 {
            let mut at = FloorStep { q: 0, r: 0 };
            for n in 0..N {
                lane_q[k][n] = at.q;
                lane_r[k][n] = at.r;
                at = add_steps(at, col_q[k], area);
            }
            block_q[k] = at;
        }
        let (z0, z1, z2) = (
            i64::from(tri.v[0].z),
            i64::from(tri.v[1].z),
            i64::from(tri.v[2].z),
        );
        Self {
            area,
            key_id: u64::from(triangle_id),
            z0,
            dz: [(z1 - z0) as i32, (z2 - z0) as i32],
            least: [
                i64::from(!tri.top_left[0]),
                i64::from(!tri.top_left[1]),
                i64::from(!tri.top_left[2]),
            ],
            col,
            lane_w,
            lane_q,
            lane_r,
            block_q,
        }
    }

    /// Which lanes of the block with weights `w` at lane 0 pass all three edges: all ones
    /// where they do, zero where not (64-bit masks, so every lane operation stays in 64-bit
    /// vector lanes).
    #[inline(always)]
    fn coverage(&self, w: [i64; 3]) -> [u64; N] {
        let mut pass = [u64::MAX; N];
        for k in 0..3 {
            for n in 0..N {
                pass[n] &= mask(w[k].wrapping_add(self.lane_w[k][n]) >= self.least[k]);
            }
        }
        pass
    }

    /// The keys of the block whose lane 0 has quotients `b` (meaningful on covered lanes).
    #[inline(always)]
    fn keys(&self, b: [Quotient; 2]) -> [u64; N] {
        let mut sum = [0i64; N];
        for k in 0..2 {
            for n in 0..N {
                let r = b[k].r + self.lane_r[k][n];
                // The carry as 0 or −1, subtracted.
                let carry = mask(r >= self.area) as i64;
                let q = b[k].q.wrapping_add(self.lane_q[k][n]).wrapping_sub(carry);
                // Covered lanes have q ∈ [0, 2^16]: the i32 factor is exact there.
                // (Both factors sign-extended from 32 bits: one vector multiply.)
                sum[n] = sum[n].wrapping_add(i64::from(q as i32) * i64::from(self.dz[k]));
            }
        }
        let mut keys = [0u64; N];
        for n in 0..N {
            let z = self.z0 + (sum[n] >> BARYCENTRIC_BITS);
            let z = if z < 0 { 0 } else { z };
            let z = if z > i64::from(DEPTH_MAX) {
                i64::from(DEPTH_MAX)
            } else {
                z
            };
            keys[n] = ((z as u64) << 32) | self.key_id;
        }
        keys
    }
}

/// All ones for `true`, zero for `false`.
#[inline(always)]
fn mask(b: bool) -> u64 {
    u64::from(b).wrapping_neg()
}

/// Keeps the least of each slot and its key where `active` (a lane mask, and the bound
/// allows); `slots` starts at band index `at` and holds at most `N` samples.
#[inline(always)]
fn store<const N: usize>(
    slots: &mut [u64],
    at: usize,
    keys: &[u64; N],
    active: [u64; N],
    bound: Bound<'_>,
) {
    let mut take = active;
    if let Bound::Lower(lower) = bound {
        for (n, lower) in lower[at..at + slots.len()].iter().enumerate() {
            take[n] &= mask(keys[n] >= *lower);
        }
    }
    if let Ok(slots) = <&mut [u64; N]>::try_from(&mut *slots) {
        for n in 0..N {
            let t = take[n] & mask(keys[n] < slots[n]);
            slots[n] = (keys[n] & t) | (slots[n] & !t);
        }
        return;
    }
    // A partial block at the end of a row.
    for (n, slot) in slots.iter_mut().enumerate() {
        if take[n] != 0 && keys[n] < *slot {
            *slot = keys[n];
        }
    }
}

/// The `N`-lane raster of one triangle into a band.
#[inline(always)]
fn raster_n<const N: usize>(
    tri: &TriangleSetup,
    triangle_id: u32,
    band: &mut [u64],
    row0: u32,
    sample_width: u32,
    bound: Bound<'_>,
) {
    let Some((y_start, y_end)) = band_rows(tri, band.len(), row0, sample_width) else {
        return;
    };
    let [a, b, c] = tri.v;
    let dy = |from: i32, to: i32| i64::from(to) - i64::from(from);
    // dE/dPx and dE/dPy of each edge function, per sample.
    let col = [
        -dy(b.y, c.y) * SUBPIXEL_SCALE,
        -dy(c.y, a.y) * SUBPIXEL_SCALE,
        -dy(a.y, b.y) * SUBPIXEL_SCALE,
    ];
    let row = [
        dy(b.x, c.x) * SUBPIXEL_SCALE,
        dy(c.x, a.x) * SUBPIXEL_SCALE,
        dy(a.x, b.x) * SUBPIXEL_SCALE,
    ];
    let lanes = Lanes::<N>::new(tri, triangle_id, col);
    let area = tri.area;
    let width = (tri.bounds.x1 - tri.bounds.x0 + 1) as usize;
    let (px, py) = sample_center(tri.bounds.x0, y_start);
    let mut w_row = edge_weights(tri, px, py);
    if width >= MASK_MAX_WIDTH as usize {
        for j in y_start..=y_end {
            let w = w_row;
            for k in 0..3 {
                w_row[k] += row[k];
            }
            let Some((first, last)) = covered_run(w, col, lanes.least, width as i64) else {
                continue;
            };
            let row_at = ((j - row0) * sample_width + tri.bounds.x0) as usize;
            // Covered: w1, w2 ∈ [0, A] at the run's first sample, so `<< 16` fits.
            let quotient = |k: usize| {
                let m = (w[k] + col[k] * first) << BARYCENTRIC_BITS;
                Quotient {
                    q: m.div_euclid(area),
                    r: m.rem_euclid(area),
                }
            };
            let mut b = [quotient(1), quotient(2)];
            let (start, end) = (row_at + first as usize, row_at + last as usize + 1);
            let mut at = start;
            while at < end {
                let len = (end - at).min(N);
                let mut active = [0u64; N];
                for (n, lane) in active.iter_mut().enumerate() {
                    *lane = mask(n < len);
                }
                let keys = lanes.keys(b);
                store(&mut band[at..at + len], at, &keys, active, bound);
                for k in 0..2 {
                    b[k].advance(lanes.block_q[k], area);
                }
                at += N;
            }
        }
        return;
    }
    let row_q = [
        FloorStep::new(row[1] << BARYCENTRIC_BITS, area),
        FloorStep::new(row[2] << BARYCENTRIC_BITS, area),
    ];
    let mut b_row = [
        Quotient::of_weight(w_row[1], area),
        Quotient::of_weight(w_row[2], area),
    ];
    for j in y_start..=y_end {
        let row_at = ((j - row0) * sample_width + tri.bounds.x0) as usize;
        let (mut w, mut b) = (w_row, b_row);
        let mut seen = false;
        let mut done = 0usize;
        while done < width {
            let len = (width - done).min(N);
            let mut active = lanes.coverage(w);
            let mut any = 0u64;
            for (n, lane) in active.iter_mut().enumerate() {
                *lane &= mask(n < len);
                any |= *lane;
            }
            if any != 0 {
                seen = true;
                let keys = lanes.keys(b);
                let at = row_at + done;
                store(&mut band[at..at + len], at, &keys, active, bound);
            } else if seen {
                // Past the row's one covered run.
                break;
            }
            for k in 0..3 {
                w[k] = w[k].wrapping_add(lanes.col[k] * N as i64);
            }
            for k in 0..2 {
                b[k].advance(lanes.block_q[k], area);
            }
            done += N;
        }
        for k in 0..3 {
            w_row[k] = w_row[k].wrapping_add(row[k]);
        }
        for k in 0..2 {
            b_row[k].advance(row_q[k], area);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The quotient of `w << 16` by `A`, modulo 2^64, and its exact remainder, for weights
    /// up to the largest a box can hold, against i128 arithmetic; steps keep them exact.
    #[test]
    fn quotients_of_huge_weights_are_exact_modulo_2_64() {
        let mut state = 0x9e37_79b9_7f4a_7c15_u64;
        let mut next = move || {
            state = state
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            state
        };
        for case in 0..20_000 {
            let w = (next() as i64) >> (16 + case % 40);
            let area = 1 + ((next() >> (18 + case % 46)) as i64);
            let exact = |w: i64| {
                let m = i128::from(w) << 16;
                let a = i128::from(area);
                (m.div_euclid(a) as i64, m.rem_euclid(a) as i64)
            };
            let mut b = Quotient::of_weight(w, area);
            assert_eq!((b.q, b.r), exact(w), "w {w}, A {area}");
            let s = (next() as i64) >> 33;
            let step = FloorStep::new(s << 16, area);
            b.advance(step, area);
            let twice = add_steps(step, step, area);
            let mut c = Quotient::of_weight(w, area);
            c.advance(twice, area);
            assert_eq!((b.q, b.r), exact(w + s), "w {w} + {s}, A {area}");
            b.advance(step, area);
            assert_eq!((b.q, b.r), (c.q, c.r));
            assert_eq!((c.q, c.r), exact(w + 2 * s), "w {w} + 2·{s}, A {area}");
        }
    }
}
