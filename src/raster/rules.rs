//! Fixed-point rasterisation: per-vertex projection and snap, triangle setup, coverage with
//! the top-left rule, integer depth and the visibility key.
//!
//! Every function here is one step of the module-level rules and is public so that the GPU
//! tests can compare intermediate values with the shader's.

use glam::{Mat4, Vec3, Vec4};

/// Subpixel bits of the snapped grid: 256 units per sample.
pub const SUBPIXEL_BITS: u32 = 8;
/// Fixed-point units per sample.
pub const SUBPIXEL_SCALE: i64 = 1 << SUBPIXEL_BITS;
/// Largest `|X|` or `|Y|` a vertex may have (the guard band).
pub const GUARD_BAND: i64 = 1 << 22;
/// Largest depth value (24 bits).
pub const DEPTH_MAX: u32 = (1 << 24) - 1;
/// Fraction bits of the integer barycentrics the depth interpolation uses.
pub const BARYCENTRIC_BITS: u32 = 16;
/// The visibility key of a sample no triangle covers.
pub const EMPTY_KEY: u64 = u64::MAX;

/// A vertex after projection and snapping.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SnappedVertex {
    /// Screen x in 1/256 sample units.
    pub x: i32,
    /// Screen y in 1/256 sample units (y grows downwards).
    pub y: i32,
    /// 24-bit depth.
    pub z: u32,
}

/// A projected vertex: the clip-space position (its `w` drives perspective correction) and,
/// when the vertex is valid, its snapped position.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ProjectedVertex {
    /// `view_proj * vec4(p, 1)`.
    pub clip: Vec4,
    /// `None` when the vertex is invalid (behind the eye, outside the depth range, or
    /// outside the guard band): every triangle using it is dropped.
    pub snapped: Option<SnappedVertex>,
}

/// Projects a world-space point and snaps it to the fixed-point grid of a
/// `sample_width × sample_height` frame.
#[inline]
#[must_use]
pub fn project_vertex(
    view_proj: &Mat4,
    p: Vec3,
    sample_width: u32,
    sample_height: u32,
) -> ProjectedVertex {
    let clip = *view_proj * p.extend(1.0);
    ProjectedVertex {
        clip,
        snapped: snap_clip(clip, sample_width, sample_height),
    }
}

/// Snaps a clip-space position (the validity test, the viewport transform and the
/// rounding of the rules), or `None` when the vertex is invalid.
#[inline]
#[must_use]
pub fn snap_clip(clip: Vec4, sample_width: u32, sample_height: u32) -> Option<SnappedVertex> {
    // Every test below also rejects NaN.
    if clip.w.is_nan() || clip.w <= 0.0 {
        return None;
    }
    let ndc_x = clip.x / clip.w;
    let ndc_y = clip.y / clip.w;
    let ndc_z = clip.z / clip.w;
    if !(0.0..=1.0).contains(&ndc_z) {
        return None;
    }
    let sx = (ndc_x * 0.5 + 0.5) * sample_width as f32;
    let sy = (0.5 - ndc_y * 0.5) * sample_height as f32;
    let scale = SUBPIXEL_SCALE as f32;
    let fx = (sx * scale + 0.5).floor();
    let fy = (sy * scale + 0.5).floor();
    // The guard band is tested on the float value, before the conversion could saturate.
    let band = GUARD_BAND as f32;
    if fx.is_nan() || fy.is_nan() || fx.abs() > band || fy.abs() > band {
        return None;
    }
    // Above 0.5 the f32 product is an integer and `+ 0.5` is a tie that rounds to even, so
    // ndc.z = 1 gives 2^24: the clamp keeps Z within 24 bits.
    let fz = (ndc_z * DEPTH_MAX as f32 + 0.5).floor();
    Some(SnappedVertex {
        x: fx as i32,
        y: fy as i32,
        z: (fz as u32).min(DEPTH_MAX),
    })
}

/// An inclusive rectangle of sample indices.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SampleRect {
    /// First column.
    pub x0: u32,
    /// First row.
    pub y0: u32,
    /// Last column (inclusive).
    pub x1: u32,
    /// Last row (inclusive).
    pub y1: u32,
}

/// A triangle ready for coverage, in rasterisation order (`area > 0`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TriangleSetup {
    /// The three snapped vertices in rasterisation order (1 and 2 swapped when `swapped`).
    pub v: [SnappedVertex; 3],
    /// Twice the signed area in rasterisation order: always positive.
    pub area: i64,
    /// Whether the triangle faces the viewer (after `flip_winding`).
    pub front: bool,
    /// Whether vertices 1 and 2 were swapped to make the area positive.
    pub swapped: bool,
    /// Top-left flags of the edges opposite vertex 0, 1, 2 (edges 1→2, 2→0, 0→1), in
    /// rasterisation order.
    pub top_left: [bool; 3],
    /// Samples whose centres lie in the triangle's bounding box, clamped to the frame.
    pub bounds: SampleRect,
}

/// Twice the signed area of a snapped triangle: `(X1 - X0)(Y2 - Y0) - (Y1 - Y0)(X2 - X0)`.
/// Negative for counter-clockwise triangles in NDC (y-down screen space).
#[inline]
#[must_use]
pub fn signed_area(v: &[SnappedVertex; 3]) -> i64 {
    let [a, b, c] = v.map(|s| (i64::from(s.x), i64::from(s.y)));
    (b.0 - a.0) * (c.1 - a.1) - (b.1 - a.1) * (c.0 - a.0)
}

/// Whether the edge `from → to` is a top or left edge of a triangle with positive area.
#[inline]
#[must_use]
pub fn is_top_left(from: SnappedVertex, to: SnappedVertex) -> bool {
    let dx = i64::from(to.x) - i64::from(from.x);
    let dy = i64::from(to.y) - i64::from(from.y);
    dy < 0 || (dy == 0 && dx > 0)
}

/// The samples whose centres `(256 i + 128, 256 j + 128)` lie in the bounding box of `v`,
/// clamped to a `sample_width × sample_height` frame, or `None` when none does.
#[must_use]
pub fn sample_bounds(
    v: &[SnappedVertex; 3],
    sample_width: u32,
    sample_height: u32,
) -> Option<SampleRect> {
    let min_x = v.iter().map(|s| i64::from(s.x)).min()?;
    let max_x = v.iter().map(|s| i64::from(s.x)).max()?;
    let min_y = v.iter().map(|s| i64::from(s.y)).min()?;
    let max_y = v.iter().map(|s| i64::from(s.y)).max()?;
    let half = SUBPIXEL_SCALE / 2;
    // First centre at or after min, last centre at or before max.
    let first = |min: i64| (min - half + SUBPIXEL_SCALE - 1).div_euclid(SUBPIXEL_SCALE);
    let last = |max: i64| (max - half).div_euclid(SUBPIXEL_SCALE);
    let x0 = first(min_x).max(0);
    let y0 = first(min_y).max(0);
    let x1 = last(max_x).min(i64::from(sample_width) - 1);
    let y1 = last(max_y).min(i64::from(sample_height) - 1);
    if x0 > x1 || y0 > y1 {
        return None;
    }
    // All four are within [0, side - 1] here.
    Some(SampleRect {
        x0: x0 as u32,
        y0: y0 as u32,
        x1: x1 as u32,
        y1: y1 as u32,
    })
}

/// Triangle setup: drops degenerate and culled triangles, orients the rest to positive
/// area, flags top-left edges and computes the clamped sample bounds. `None` when the
/// triangle is dropped or covers no sample centre's bounding box.
#[must_use]
pub fn setup_triangle(
    v: [SnappedVertex; 3],
    flip_winding: bool,
    double_sided: bool,
    sample_width: u32,
    sample_height: u32,
) -> Option<TriangleSetup> {
    let area = signed_area(&v);
    if area == 0 {
        return None;
    }
    let front = (area < 0) != flip_winding;
    if !front && !double_sided {
        return None;
    }
    let swapped = area < 0;
    let v = if swapped { [v[0], v[2], v[1]] } else { v };
    let bounds = sample_bounds(&v, sample_width, sample_height)?;
    Some(TriangleSetup {
        v,
        area: area.abs(),
        front,
        swapped,
        top_left: [
            is_top_left(v[1], v[2]),
            is_top_left(v[2], v[0]),
            is_top_left(v[0], v[1]),
        ],
        bounds,
    })
}

/// A vertex of a triangle clipped at the near plane: its clip-space position and its
/// weights on the original triangle's three vertices (clip-space linear, so attributes
/// interpolate with them exactly as along the original edges).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ClipVertex {
    /// Clip-space position; `z = 0` exactly on a vertex the clip created.
    pub clip: Vec4,
    /// Weights on original vertices 0, 1, 2: a unit vector for an original vertex,
    /// `1 − t` and `t` on the edge's front and behind vertex for a new one.
    pub weights: Vec3,
}

/// The polygon left of a triangle by the near-plane clip: `len` (0, 3 or 4) vertices of
/// `v`, in the triangle's winding order.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ClipPolygon {
    /// Number of vertices in use.
    pub len: usize,
    /// The vertices; only the first `len` are meaningful.
    pub v: [ClipVertex; 4],
}

/// Whether a clip-space vertex is behind the near plane (`c.z < 0`) and so clipped.
#[inline]
#[must_use]
pub fn behind_near(clip: Vec4) -> bool {
    clip.z < 0.0
}

/// The near-plane intersection of the edge from `front` (`z ≥ 0`) to `behind` (`z < 0`),
/// always computed from the front vertex (so both triangles sharing an edge get the same
/// vertex), with `weights` on the original vertices `(f, b)`:
///
/// ```text
/// t = f.z / (f.z − b.z)
/// x = f.x + t (b.x − f.x),  y likewise,  w likewise,  z = 0
/// ```
/// each a separate f32 operation (no fused multiply-add).
#[inline]
#[must_use]
pub fn near_intersection(front: Vec4, behind: Vec4) -> (Vec4, f32) {
    let t = front.z / (front.z - behind.z);
    let lerp = |f: f32, b: f32| f + t * (b - f);
    (
        Vec4::new(
            lerp(front.x, behind.x),
            lerp(front.y, behind.y),
            0.0,
            lerp(front.w, behind.w),
        ),
        t,
    )
}

/// Clips a triangle's clip-space vertices against the near plane `z = 0` (the spec's
/// near-plane rule): `None` when no vertex is behind (the triangle is not clipped);
/// otherwise the polygon, walking edges 0→1, 1→2, 2→0 and emitting each vertex that is not
/// behind and, where an edge crosses the plane, its [`near_intersection`]. Empty when all
/// three are behind; 3 vertices when two are, 4 when one is.
#[must_use]
pub fn clip_near(clip: [Vec4; 3]) -> Option<ClipPolygon> {
    let behind = clip.map(behind_near);
    if !behind.contains(&true) {
        return None;
    }
    let unit = [Vec3::X, Vec3::Y, Vec3::Z];
    let mut polygon = ClipPolygon {
        len: 0,
        v: [ClipVertex {
            clip: Vec4::ZERO,
            weights: Vec3::ZERO,
        }; 4],
    };
    let mut emit = |vertex: ClipVertex| {
        polygon.v[polygon.len] = vertex;
        polygon.len += 1;
    };
    for k in 0..3 {
        let next = (k + 1) % 3;
        if !behind[k] {
            emit(ClipVertex {
                clip: clip[k],
                weights: unit[k],
            });
        }
        if behind[k] != behind[next] {
            let (f, b) = if behind[k] { (next, k) } else { (k, next) };
            let (c, t) = near_intersection(clip[f], clip[b]);
            emit(ClipVertex {
                clip: c,
                weights: unit[f] * (1.0 - t) + unit[b] * t,
            });
        }
    }
    Some(polygon)
}

/// The fan triangles of a clipped polygon, as polygon vertex indices: `(0, 1, 2)` and, for
/// four vertices, `(0, 2, 3)`. Piece 0 is the first.
pub const CLIP_PIECES: [[usize; 3]; 2] = [[0, 1, 2], [0, 2, 3]];

/// A piece of a clipped triangle after setup, with what shading needs: the clip-space `w`
/// and the original-vertex weights of its three vertices in the piece's own (fan) order,
/// before any setup swap.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ClipPiece {
    /// The piece's setup (its own area, facing, swap, top-left flags and bounds).
    pub setup: TriangleSetup,
    /// Clip-space `w` of the piece's vertices.
    pub clip_w: [f32; 3],
    /// Original-vertex weights of the piece's vertices.
    pub weights: [Vec3; 3],
}

/// The pieces of a clipped triangle that survive setup: each fan triangle of the polygon
/// snapped ([`snap_clip`]; a piece with an invalid vertex is dropped) and set up as a
/// triangle of its own ([`setup_triangle`]). Both pieces carry the original triangle's id.
#[must_use]
pub fn clip_pieces(
    polygon: &ClipPolygon,
    flip_winding: bool,
    double_sided: bool,
    sample_width: u32,
    sample_height: u32,
) -> [Option<ClipPiece>; 2] {
    CLIP_PIECES.map(|fan| {
        if fan[2] >= polygon.len {
            return None;
        }
        let v = fan.map(|k| polygon.v[k]);
        let snap = |k: usize| snap_clip(v[k].clip, sample_width, sample_height);
        let snapped = [snap(0)?, snap(1)?, snap(2)?];
        let setup = setup_triangle(
            snapped,
            flip_winding,
            double_sided,
            sample_width,
            sample_height,
        )?;
        Some(ClipPiece {
            setup,
            clip_w: v.map(|c| c.clip.w),
            weights: v.map(|c| c.weights),
        })
    })
}

/// The perspective-correct barycentrics on the original triangle's vertices of a sample
/// of a clipped piece, from the piece's edge weights in its own vertex order `w` (setup's
/// swap undone):
///
/// ```text
/// bp = perspective barycentrics of the piece (w, area, clip_w)   // as for any triangle
/// b  = bp_0 β_0 + bp_1 β_1 + bp_2 β_2                           // β_k: the piece vertex
///                                                                // weights, vec3, in order
/// ```
#[must_use]
pub fn piece_barycentrics(piece: &ClipPiece, w: [i64; 3]) -> [f32; 3] {
    let bp = super::shade::perspective_barycentrics(w, piece.setup.area, piece.clip_w);
    let [b0, b1, b2] = piece.weights;
    (b0 * bp[0] + b1 * bp[1] + b2 * bp[2]).to_array()
}

/// The fixed-point centre of sample `(i, j)`.
#[inline]
#[must_use]
pub fn sample_center(i: u32, j: u32) -> (i64, i64) {
    (
        SUBPIXEL_SCALE * i64::from(i) + SUBPIXEL_SCALE / 2,
        SUBPIXEL_SCALE * i64::from(j) + SUBPIXEL_SCALE / 2,
    )
}

/// The edge function `E_ij(P) = (Xj - Xi)(Py - Yi) - (Yj - Yi)(Px - Xi)`.
#[inline]
#[must_use]
pub fn edge_function(from: SnappedVertex, to: SnappedVertex, px: i64, py: i64) -> i64 {
    let (xi, yi) = (i64::from(from.x), i64::from(from.y));
    let (xj, yj) = (i64::from(to.x), i64::from(to.y));
    (xj - xi) * (py - yi) - (yj - yi) * (px - xi)
}

/// `[w0, w1, w2] = [E_12(P), E_20(P), E_01(P)]` in rasterisation order; they sum to `area`.
#[inline]
#[must_use]
pub fn edge_weights(tri: &TriangleSetup, px: i64, py: i64) -> [i64; 3] {
    let [a, b, c] = tri.v;
    [
        edge_function(b, c, px, py),
        edge_function(c, a, px, py),
        edge_function(a, b, px, py),
    ]
}

/// The coverage test of one sample from its edge weights.
#[inline]
#[must_use]
pub fn covers(tri: &TriangleSetup, w: [i64; 3]) -> bool {
    (0..3).all(|k| w[k] > 0 || (w[k] == 0 && tri.top_left[k]))
}

/// The interpolated 24-bit depth of a covered sample from its edge weights.
#[inline]
#[must_use]
pub fn sample_depth(tri: &TriangleSetup, w: [i64; 3]) -> u32 {
    let b1 = (w[1] << BARYCENTRIC_BITS) / tri.area;
    let b2 = (w[2] << BARYCENTRIC_BITS) / tri.area;
    let [z0, z1, z2] = tri.v.map(|s| i64::from(s.z));
    let z = z0 + ((b1 * (z1 - z0) + b2 * (z2 - z0)) >> BARYCENTRIC_BITS);
    z.clamp(0, i64::from(DEPTH_MAX)) as u32
}

/// The visibility key `(z << 32) | triangle_id`.
#[inline]
#[must_use]
pub fn visibility_key(depth: u32, triangle_id: u32) -> u64 {
    (u64::from(depth) << 32) | u64::from(triangle_id)
}

/// Box width (samples) from which [`raster_triangle`] finds each row's covered run instead
/// of testing every sample.
const RUN_MIN_WIDTH: u32 = 16;

/// Rasterises one triangle into the rows `row0 .. row0 + band.len() / sample_width` of a
/// visibility buffer (`band` holds those rows), keeping the minimum key per sample.
///
/// The result is exactly that of testing every sample of the box with [`edge_weights`],
/// [`covers`] and [`sample_depth`] ([`raster_triangle_reference`] does that, and the tests
/// compare the two), computed faster:
/// - each edge weight is linear in the sample index along a row, so the samples a row
///   covers are one run, found per row with one integer division per edge
///   ([`covered_run`]) instead of a test per sample;
/// - (boxes narrower than `RUN_MIN_WIDTH` samples keep the per-sample test, with the edge
///   weights stepped along the row, which costs less there);
/// - along the run, the barycentric quotients `(w << 16) / A` are stepped with their
///   remainders, which gives the same integers as dividing at every
///   sample, without a division per sample.
pub fn raster_triangle(
    tri: &TriangleSetup,
    triangle_id: u32,
    band: &mut [u64],
    row0: u32,
    sample_width: u32,
) {
    raster_triangle_above(tri, triangle_id, band, row0, sample_width, |_, _| true);
}

/// [`raster_triangle`] for a depth-peeling layer (spec: "Alpha"): only keys at or above
/// the sample's `lower` bound (`lower` has one entry per sample of `band`) take part, so
/// the band ends with the least key `≥ lower` per sample. `lower = 0` is the first layer,
/// `EMPTY_KEY` a sample that has no further layer.
pub fn raster_layer(
    tri: &TriangleSetup,
    triangle_id: u32,
    band: &mut [u64],
    lower: &[u64],
    row0: u32,
    sample_width: u32,
) {
    raster_triangle_above(tri, triangle_id, band, row0, sample_width, |at, key| {
        key >= lower[at]
    });
}

/// The raster loop, keeping a key at band index `at` only where `keep(at, key)`: always for
/// the visibility buffer (the closure is inlined away), `key ≥ lower` for a peeled layer.
#[inline(always)]
fn raster_triangle_above(
    tri: &TriangleSetup,
    triangle_id: u32,
    band: &mut [u64],
    row0: u32,
    sample_width: u32,
    keep: impl Fn(usize, u64) -> bool,
) {
    let Some((y_start, y_end)) = band_rows(tri, band.len(), row0, sample_width) else {
        return;
    };
    let [a, b, c] = tri.v;
    // dE/dPx for each edge function: -(Yj - Yi) * 256.
    let step = [
        -(i64::from(c.y) - i64::from(b.y)) * SUBPIXEL_SCALE,
        -(i64::from(a.y) - i64::from(c.y)) * SUBPIXEL_SCALE,
        -(i64::from(b.y) - i64::from(a.y)) * SUBPIXEL_SCALE,
    ];
    if tri.bounds.x1 - tri.bounds.x0 + 1 < RUN_MIN_WIDTH {
        // A narrow box: the per-sample test, edge weights stepped along the row, costs
        // less than finding the run (five divisions a row).
        for j in y_start..=y_end {
            let row_start = ((j - row0) * sample_width) as usize;
            let row =
                &mut band[row_start + tri.bounds.x0 as usize..=row_start + tri.bounds.x1 as usize];
            let (px, py) = sample_center(tri.bounds.x0, j);
            let mut w = edge_weights(tri, px, py);
            let at0 = row_start + tri.bounds.x0 as usize;
            for (at, slot) in (at0..).zip(row) {
                if covers(tri, w) {
                    let key = visibility_key(sample_depth(tri, w), triangle_id);
                    if keep(at, key) {
                        *slot = (*slot).min(key);
                    }
                }
                w[0] += step[0];
                w[1] += step[1];
                w[2] += step[2];
            }
        }
        return;
    }
    // The least passing weight of each edge: > 0, or >= 0 on a top-left edge.
    let least = tri.top_left.map(|tl| i64::from(!tl));
    let [z0, z1, z2] = tri.v.map(|s| i64::from(s.z));
    let (dz1, dz2) = (z1 - z0, z2 - z0);
    let len = i64::from(tri.bounds.x1 - tri.bounds.x0) + 1;
    // The quotient steps of b1 and b2 along a row (the numerators grow by step << 16).
    let step1 = FloorStep::new(step[1] << BARYCENTRIC_BITS, tri.area);
    let step2 = FloorStep::new(step[2] << BARYCENTRIC_BITS, tri.area);
    for j in y_start..=y_end {
        let (px, py) = sample_center(tri.bounds.x0, j);
        let w = edge_weights(tri, px, py);
        let Some((first, last)) = covered_run(w, step, least, len) else {
            continue;
        };
        let row_start = ((j - row0) * sample_width) as usize + tri.bounds.x0 as usize;
        let at0 = row_start + first as usize;
        let row = &mut band[at0..=row_start + last as usize];
        // Covered samples have w1, w2 >= 0, where `/` (the rule) is the floor division.
        let mut b1 = FloorQuotient::new((w[1] + step[1] * first) << BARYCENTRIC_BITS, tri.area);
        let mut b2 = FloorQuotient::new((w[2] + step[2] * first) << BARYCENTRIC_BITS, tri.area);
        for (at, slot) in (at0..).zip(row) {
            let z = z0 + ((b1.q * dz1 + b2.q * dz2) >> BARYCENTRIC_BITS);
            let depth = z.clamp(0, i64::from(DEPTH_MAX)) as u32;
            let key = visibility_key(depth, triangle_id);
            if key < *slot && keep(at, key) {
                *slot = key;
            }
            b1.advance(step1, tri.area);
            b2.advance(step2, tri.area);
        }
    }
}

/// The rows `(first, last)` of the triangle's box inside a band of `band_len` samples
/// starting at row `row0` of a `sample_width`-wide buffer, or `None` when they do not meet.
fn band_rows(
    tri: &TriangleSetup,
    band_len: usize,
    row0: u32,
    sample_width: u32,
) -> Option<(u32, u32)> {
    if sample_width == 0 {
        return None;
    }
    let rows = (band_len / sample_width as usize) as u32;
    let y_start = tri.bounds.y0.max(row0);
    let y_end = tri.bounds.y1.min(row0 + rows.saturating_sub(1));
    (rows > 0 && y_start <= y_end).then_some((y_start, y_end))
}

/// [`raster_triangle`] by the rule's letter: every sample of the box tested with
/// [`edge_weights`], [`covers`] and [`sample_depth`]. The reference the fast path is tested
/// against.
pub fn raster_triangle_reference(
    tri: &TriangleSetup,
    triangle_id: u32,
    band: &mut [u64],
    row0: u32,
    sample_width: u32,
) {
    let Some((y_start, y_end)) = band_rows(tri, band.len(), row0, sample_width) else {
        return;
    };
    for j in y_start..=y_end {
        for i in tri.bounds.x0..=tri.bounds.x1 {
            let (px, py) = sample_center(i, j);
            let w = edge_weights(tri, px, py);
            if covers(tri, w) {
                let slot = &mut band[((j - row0) * sample_width + i) as usize];
                *slot = (*slot).min(visibility_key(sample_depth(tri, w), triangle_id));
            }
        }
    }
}

/// The run `first..=last` of `n ∈ [0, len)` where every edge passes, `w[k] + step[k] · n ≥
/// least[k]` for k = 0, 1, 2, or `None` when it is empty. Each condition is linear in `n`,
/// so the set is an interval: a lower bound from each edge with a positive step, an upper
/// bound from each with a negative one, a whole or empty row from each with none.
#[inline]
#[must_use]
pub fn covered_run(w: [i64; 3], step: [i64; 3], least: [i64; 3], len: i64) -> Option<(i64, i64)> {
    let (mut first, mut last) = (0i64, len - 1);
    for k in 0..3 {
        // w + d n >= t  <=>  d n >= t - w.
        let (d, need) = (step[k], least[k] - w[k]);
        match d.signum() {
            1 => first = first.max(-(-need).div_euclid(d)), // n >= ceil(need / d)
            -1 => last = last.min((-need).div_euclid(-d)),  // n <= floor(-need / -d)
            _ if need > 0 => return None,
            _ => {}
        }
    }
    (first <= last).then_some((first, last))
}

/// The step of a floor quotient `floor(N / A)` when `N` grows by a constant: its quotient
/// and remainder by `A` (`A > 0`).
#[derive(Clone, Copy, Debug)]
struct FloorStep {
    q: i64,
    r: i64,
}

impl FloorStep {
    fn new(step: i64, area: i64) -> Self {
        Self {
            q: step.div_euclid(area),
            r: step.rem_euclid(area),
        }
    }
}

/// `q = floor(N / A)` and `r = N − q A ∈ [0, A)` of a numerator `N` that is stepped.
#[derive(Clone, Copy, Debug)]
struct FloorQuotient {
    q: i64,
    r: i64,
}

impl FloorQuotient {
    fn new(numerator: i64, area: i64) -> Self {
        Self {
            q: numerator.div_euclid(area),
            r: numerator.rem_euclid(area),
        }
    }

    /// `N += step`, keeping `q` and `r` exact.
    #[inline]
    fn advance(&mut self, step: FloorStep, area: i64) {
        // Branch-free: the carry is unpredictable along a row.
        self.r += step.r;
        let carry = i64::from(self.r >= area);
        self.q += step.q + carry;
        self.r -= carry * area;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sv(x: i32, y: i32, z: u32) -> SnappedVertex {
        SnappedVertex { x, y, z }
    }

    #[test]
    fn near_clip_keeps_the_front_part_in_winding_order() {
        let front = |x: f32, y: f32| Vec4::new(x, y, 0.5, 1.0);
        let back = |x: f32, y: f32| Vec4::new(x, y, -1.5, 1.0);
        assert_eq!(
            clip_near([front(0.0, 0.0), front(1.0, 0.0), front(0.0, 1.0)]),
            None
        );
        let none = clip_near([back(0.0, 0.0), back(1.0, 0.0), back(0.0, 1.0)]).unwrap();
        assert_eq!(none.len, 0, "all behind: nothing left");
        // Vertex 1 behind: 0, 0→1, 2→1 (from the front vertex 2), 2; t = 0.5 / 2 = 0.25.
        let quad = clip_near([front(0.0, 0.0), back(4.0, 0.0), front(0.0, 4.0)]).unwrap();
        assert_eq!(quad.len, 4);
        let got: Vec<(Vec4, Vec3)> = quad.v.iter().map(|v| (v.clip, v.weights)).collect();
        assert_eq!(
            got,
            [
                (front(0.0, 0.0), Vec3::X),
                (Vec4::new(1.0, 0.0, 0.0, 1.0), Vec3::new(0.75, 0.25, 0.0)),
                (Vec4::new(1.0, 3.0, 0.0, 1.0), Vec3::new(0.0, 0.25, 0.75)),
                (front(0.0, 4.0), Vec3::Z),
            ]
        );
        // Two behind: 0, 0→1, 0→2.
        let tri = clip_near([front(0.0, 0.0), back(4.0, 0.0), back(0.0, 4.0)]).unwrap();
        assert_eq!(tri.len, 3);
        assert_eq!(tri.v[1].weights, Vec3::new(0.75, 0.25, 0.0));
        assert_eq!(tri.v[2].weights, Vec3::new(0.75, 0.0, 0.25));
        // The intersection is computed from the front vertex either way round.
        let (a, _) = near_intersection(front(0.3, 0.7), back(-2.1, 5.3));
        let other = clip_near([back(-2.1, 5.3), front(0.3, 0.7), front(9.0, 9.0)]).unwrap();
        assert!(other.v.iter().any(|v| v.clip == a));
        // The pieces: two fan triangles, each set up on its own, z = 0 snapping to depth 0.
        let pieces = clip_pieces(&quad, false, true, 64, 64);
        let [Some(p0), Some(p1)] = pieces else {
            panic!("both pieces survive: {pieces:?}");
        };
        assert_eq!(
            p0.weights,
            [quad.v[0].weights, quad.v[1].weights, quad.v[2].weights]
        );
        assert_eq!(
            p1.weights,
            [quad.v[0].weights, quad.v[2].weights, quad.v[3].weights]
        );
        assert!(p0.setup.v.iter().chain(&p1.setup.v).any(|v| v.z == 0));
        // A sample's weights on the original vertices sum to 1.
        let (px, py) = sample_center(p0.setup.bounds.x0, p0.setup.bounds.y0);
        let b = piece_barycentrics(
            &p0,
            super::super::shade::original_order_weights(&p0.setup, edge_weights(&p0.setup, px, py)),
        );
        assert!((b.iter().sum::<f32>() - 1.0).abs() < 1e-5, "{b:?}");
        let p = clip_pieces(&tri, false, true, 64, 64);
        assert!(
            p[0].is_some() && p[1].is_none(),
            "three vertices give one piece"
        );
    }

    #[test]
    fn snap_maps_ndc_corners_to_frame_corners() {
        let w = 8;
        let h = 4;
        let top_left = snap_clip(Vec4::new(-1.0, 1.0, 0.0, 1.0), w, h).unwrap();
        assert_eq!((top_left.x, top_left.y, top_left.z), (0, 0, 0));
        let bottom_right = snap_clip(Vec4::new(2.0, -2.0, 2.0, 2.0), w, h).unwrap();
        assert_eq!(
            (bottom_right.x, bottom_right.y, bottom_right.z),
            (8 * 256, 4 * 256, DEPTH_MAX)
        );
    }

    #[test]
    fn snap_rejects_invalid_vertices() {
        assert_eq!(
            snap_clip(Vec4::new(0.0, 0.0, 0.5, 0.0), 4, 4),
            None,
            "w = 0"
        );
        assert_eq!(
            snap_clip(Vec4::new(0.0, 0.0, 0.5, -1.0), 4, 4),
            None,
            "behind"
        );
        assert_eq!(
            snap_clip(Vec4::new(0.0, 0.0, -0.1, 1.0), 4, 4),
            None,
            "z < 0"
        );
        assert_eq!(
            snap_clip(Vec4::new(0.0, 0.0, 1.1, 1.0), 4, 4),
            None,
            "z > 1"
        );
        assert_eq!(
            snap_clip(Vec4::new(f32::NAN, 0.0, 0.5, 1.0), 4, 4),
            None,
            "NaN"
        );
        assert_eq!(
            snap_clip(Vec4::new(1e9, 0.0, 0.5, 1.0), 4, 4),
            None,
            "guard"
        );
    }

    #[test]
    fn setup_orients_and_culls() {
        // Counter-clockwise in NDC = clockwise-looking in y-down numbers: A < 0.
        let ccw = [sv(0, 0, 0), sv(0, 512, 0), sv(512, 0, 0)];
        assert!(signed_area(&ccw) < 0);
        let t = setup_triangle(ccw, false, false, 4, 4).expect("front face kept");
        assert!(t.front && t.swapped && t.area > 0);
        assert_eq!(signed_area(&t.v), t.area);
        assert_eq!(
            setup_triangle(ccw, true, false, 4, 4),
            None,
            "flipped: culled"
        );
        let back = setup_triangle(ccw, true, true, 4, 4).expect("double-sided kept");
        assert!(!back.front);
        let degenerate = [sv(0, 0, 0), sv(256, 256, 0), sv(512, 512, 0)];
        assert_eq!(setup_triangle(degenerate, false, true, 4, 4), None);
    }

    #[test]
    fn bounds_contain_exactly_the_centres_inside_the_box() {
        let v = [sv(128, 128, 0), sv(383, 128, 0), sv(128, 640, 0)];
        let r = sample_bounds(&v, 10, 10).unwrap();
        assert_eq!(
            r,
            SampleRect {
                x0: 0,
                y0: 0,
                x1: 0,
                y1: 2
            }
        );
        let off = [sv(-900, 0, 0), sv(-300, 0, 0), sv(-300, 500, 0)];
        assert_eq!(sample_bounds(&off, 10, 10), None);
    }

    #[test]
    fn incremental_raster_matches_direct_edge_weights() {
        let v = [sv(37, 20, 100), sv(1500, 300, 9000), sv(400, 1900, 50)];
        let t = setup_triangle(v, true, true, 8, 8).unwrap();
        let mut buf = vec![EMPTY_KEY; 64];
        raster_triangle(&t, 7, &mut buf, 0, 8);
        for j in 0..8 {
            for i in 0..8 {
                let (px, py) = sample_center(i, j);
                let w = edge_weights(&t, px, py);
                let expected = if covers(&t, w) {
                    visibility_key(sample_depth(&t, w), 7)
                } else {
                    EMPTY_KEY
                };
                assert_eq!(buf[(j * 8 + i) as usize], expected, "sample {i},{j}");
            }
        }
        assert!(buf.iter().any(|&k| k != EMPTY_KEY));
    }

    #[test]
    fn depth_interpolates_between_vertices() {
        let v = [sv(0, 0, 0), sv(2560, 0, 1000), sv(0, 2560, 2000)];
        let t = setup_triangle(v, true, true, 10, 10).unwrap();
        // At a vertex the weights are (A, 0, 0) etc.: the vertex depth.
        let w = edge_weights(&t, 0, 0);
        assert_eq!(sample_depth(&t, w), 0);
        let w = edge_weights(&t, 1280, 0);
        assert_eq!(sample_depth(&t, w), 500);
    }
}
