// Shared declarations of the raster and shade modules (docs/render-spec.md is the contract).
// This text is prepended to raster.wgsl, raster_atomic64.wgsl and shade.wgsl at pipeline
// creation, so every pass sees the same structs, bindings and triangle setup. It is itself
// preceded by the declarations src/raster/wgsl.rs generates from the Rust definitions
// (`Frame`, `Item`, the FLAG_* bits, EMPTY, WORKGROUP, RASTER_TILE and the raster
// constants).
// Each function's comment names the Rust function it mirrors (`mirrors:`) or says why it
// has none (`gpu only:`); src/raster/wgsl.rs lists the same pairs and tests both.


// A snapped vertex: 24.8 fixed-point screen position, 24-bit depth, validity, and its
// clip-space position (the near-plane clip and perspective correction need it).
struct Projected {
    x: i32,
    y: i32,
    z: u32,
    valid: u32,
    clip_w: f32,
    clip_x: f32,
    clip_y: f32,
    clip_z: f32,
}

@group(0) @binding(0) var<uniform> frame: Frame;
@group(0) @binding(1) var<storage, read> vertices: array<SkinnedVertex>;
@group(0) @binding(2) var<storage, read_write> projected: array<Projected>;
@group(0) @binding(3) var<storage, read> indices: array<u32>;
@group(0) @binding(4) var<storage, read> items: array<Item>;
// The frame's raster work as a u64 in two words (low, high): summed by the `raster_work`
// pass for frames with GPU-skinned vertices, zero otherwise (see frame_over_budget).
@group(0) @binding(10) var<storage, read_write> work: array<atomic<u32>, 2>;
// Depth peeling (frames with MASK or BLEND materials, spec "Alpha"): each sample's lower
// key bound for the layer being rasterised, as (low word, high word) of the u64; 0 for
// layer 1, u64::MAX once the sample is closed. Read by the raster passes, written by shade.
@group(0) @binding(11) var<storage, read_write> lower: array<vec2<u32>>;
// The samples still open after the last peeled layer (RenderOutput::unresolved_samples).
@group(0) @binding(13) var<storage, read_write> unresolved: array<atomic<u32>, 1>;
// The dispatches of a binned depth-peeled frame's next further layer, which
// `peel_gate_args` writes: bin_dispatch's 28 words over the bins taking part in the layer,
// then their visibility clear's (clear_bins).
struct PeelGate {
    args: array<u32, 32>,
}
@group(0) @binding(18) var<storage, read_write> peel_gate: PeelGate;

// Whether a covered fragment with this depth and triangle id takes part in the layer
// being rasterised: always in one-layer frames, else when its key >= the sample's bound.
// mirrors: rules::raster_layer
fn above_lower(sample: u32, depth: u32, tri: u32) -> bool {
    if frame.peel == 0u {
        return true;
    }
    let b = lower[sample];
    return depth > b.y || (depth == b.y && tri >= b.x);
}

// Flattens a 2D dispatch (x up to 32768 groups, then rows) of WORKGROUP-wide workgroups.
// gpu only: dispatch indexing.
fn linear_index(gid: vec3<u32>, groups: vec3<u32>) -> u32 {
    return gid.y * groups.x * WORKGROUP + gid.x;
}

// The draw item a global triangle id belongs to: the last item whose range starts at or
// before it (binary search; items are in frame order).
// gpu only: the CPU keeps the item of each triangle record.
fn item_of(tri: u32) -> u32 {
    var lo = 0u;
    var hi = frame.item_count;
    while hi - lo > 1u {
        let mid = (lo + hi) / 2u;
        if items[mid].tri_start <= tri {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    return lo;
}

// A triangle after setup, in rasterisation order (area > 0).
struct Setup {
    keep: bool,
    front: bool,
    swapped: bool,
    x0: i64, y0: i64, z0: i64,
    x1: i64, y1: i64, z1: i64,
    x2: i64, y2: i64, z2: i64,
    area: i64,
    // Original vertex indices (before any swap).
    i0: u32, i1: u32, i2: u32,
}

// The snap of a clip-space position in the spec's order of f32 operations: validity,
// viewport transform, rounding (the project pass applies it to each vertex, the near-plane
// clip to each vertex it creates).
// mirrors: rules::snap_clip
fn snap_clip(c: vec4<f32>) -> Projected {
    var out: Projected;
    out.x = 0;
    out.y = 0;
    out.z = 0u;
    out.valid = 0u;
    out.clip_w = c.w;
    out.clip_x = c.x;
    out.clip_y = c.y;
    out.clip_z = c.z;
    let ndc_x = c.x / c.w;
    let ndc_y = c.y / c.w;
    let ndc_z = c.z / c.w;
    let sx = (ndc_x * 0.5 + 0.5) * f32(frame.sample_width);
    let sy = (0.5 - ndc_y * 0.5) * f32(frame.sample_height);
    let fx = floor(sx * SUBPIXEL_SCALE_F + 0.5);
    let fy = floor(sy * SUBPIXEL_SCALE_F + 0.5);
    // The guard band |X|, |Y| <= 2^22 is tested on the (integral) floats, which also rejects
    // NaN and keeps the i32 conversion exact.
    if c.w > 0.0 && ndc_z >= 0.0 && ndc_z <= 1.0 && abs(fx) <= GUARD_BAND && abs(fy) <= GUARD_BAND {
        out.x = i32(fx);
        out.y = i32(fy);
        // ndc.z = 1 rounds (a tie to even) to 2^24: keep Z within 24 bits.
        out.z = min(u32(floor(ndc_z * DEPTH_SCALE + 0.5)), DEPTH_MAX);
        out.valid = 1u;
    }
    return out;
}

// Triangle setup of the spec for three snapped vertices: drop invalid, degenerate and
// culled triangles, then swap vertices 1 and 2 when the signed area is negative (the
// original indices i0, i1, i2 are the caller's to set).
// mirrors: rules::setup_triangle, rules::signed_area
fn setup_snapped(p0: Projected, p1: Projected, p2: Projected, item: Item) -> Setup {
    var s: Setup;
    s.keep = false;
    if (p0.valid & p1.valid & p2.valid) == 0u {
        return s;
    }
    let x0 = i64(p0.x);
    let y0 = i64(p0.y);
    let x1 = i64(p1.x);
    let y1 = i64(p1.y);
    let x2 = i64(p2.x);
    let y2 = i64(p2.y);
    let area = (x1 - x0) * (y2 - y0) - (y1 - y0) * (x2 - x0);
    if area == 0li {
        return s;
    }
    let flip = (item.flags & FLAG_FLIP_WINDING) != 0u;
    s.front = (area < 0li) != flip;
    if !s.front && (item.flags & FLAG_DOUBLE_SIDED) == 0u {
        return s;
    }
    s.keep = true;
    // Rasterisation order: vertices 1 and 2 swapped when the area is negative.
    s.swapped = area < 0li;
    s.area = select(area, -area, s.swapped);
    var q1 = p1;
    var q2 = p2;
    if s.swapped {
        q1 = p2;
        q2 = p1;
    }
    s.x0 = x0;
    s.y0 = y0;
    s.z0 = i64(p0.z);
    s.x1 = i64(q1.x);
    s.y1 = i64(q1.y);
    s.z1 = i64(q1.z);
    s.x2 = i64(q2.x);
    s.y2 = i64(q2.y);
    s.z2 = i64(q2.z);
    return s;
}

// The setup of triangle `tri` from its projected vertices (before any near-plane clip).
// mirrors: rules::setup_triangle, rules::signed_area
fn setup_triangle(tri: u32, item: Item) -> Setup {
    let i0 = indices[3u * tri];
    let i1 = indices[3u * tri + 1u];
    let i2 = indices[3u * tri + 2u];
    var s = setup_snapped(projected[i0], projected[i1], projected[i2], item);
    s.i0 = i0;
    s.i1 = i1;
    s.i2 = i2;
    return s;
}

// A vertex of a triangle clipped at the near plane: clip-space position and weights on
// the original triangle's vertices.
struct ClipVertex {
    c: vec4<f32>,
    b: vec3<f32>,
}

// Whether a clip-space vertex is behind the near plane (z < 0).
// mirrors: rules::behind_near
fn behind_near(c: vec4<f32>) -> bool {
    return c.z < 0.0;
}

// The near-plane intersection of the edge from `f` (not behind) to `b` (behind), from the
// front vertex, each f32 operation on its own; z = 0 exactly.
// mirrors: rules::near_intersection
fn near_intersection(f: ClipVertex, b: ClipVertex) -> ClipVertex {
    let t = f.c.z / (f.c.z - b.c.z);
    var out: ClipVertex;
    out.c = vec4<f32>(
        f.c.x + t * (b.c.x - f.c.x),
        f.c.y + t * (b.c.y - f.c.y),
        0.0,
        f.c.w + t * (b.c.w - f.c.w),
    );
    out.b = f.b * (1.0 - t) + b.b * t;
    return out;
}

// One piece of a clipped triangle: its setup, and per vertex (fan order, before the setup's
// swap) the clip-space w and the original-vertex weights.
struct Piece {
    s: Setup,
    cw0: f32,
    cw1: f32,
    cw2: f32,
    b0: vec3<f32>,
    b1: vec3<f32>,
    b2: vec3<f32>,
}

// The fan triangle (a, b, c) of a clipped polygon snapped and set up; dropped (keep false)
// when the polygon has no such triangle (`exists` false) or setup drops it.
// mirrors: rules::clip_pieces
fn clip_piece(a: ClipVertex, b: ClipVertex, c: ClipVertex, exists: bool, item: Item) -> Piece {
    var p: Piece;
    p.s = setup_snapped(snap_clip(a.c), snap_clip(b.c), snap_clip(c.c), item);
    p.s.keep = p.s.keep && exists;
    p.cw0 = a.c.w;
    p.cw1 = b.c.w;
    p.cw2 = c.c.w;
    p.b0 = a.b;
    p.b1 = b.b;
    p.b2 = c.b;
    return p;
}

// A triangle after the near-plane clip and setup: the whole triangle (`clipped` false) or
// up to two pieces, both carrying the triangle's id; `whole` holds the original vertex
// indices either way.
struct Triangle {
    clipped: bool,
    whole: Setup,
    p0: Piece,
    p1: Piece,
}

// The spec's near-plane rule: no vertex behind, the triangle as it is; otherwise the
// polygon of edges 0->1, 1->2, 2->0 (each vertex not behind, then each crossing's
// intersection) in fan pieces (0, 1, 2) and (0, 2, 3).
// mirrors: rules::clip_near, rules::clip_pieces
fn triangle_at(tri: u32, item: Item) -> Triangle {
    var t: Triangle;
    t.whole = setup_triangle(tri, item);
    t.clipped = false;
    let ids = array<u32, 3>(t.whole.i0, t.whole.i1, t.whole.i2);
    var v: array<ClipVertex, 3>;
    var behind: array<bool, 3>;
    var any_behind = false;
    for (var k = 0u; k < 3u; k++) {
        let p = projected[ids[k]];
        v[k].c = vec4<f32>(p.clip_x, p.clip_y, p.clip_z, p.clip_w);
        v[k].b = vec3<f32>(f32(k == 0u), f32(k == 1u), f32(k == 2u));
        behind[k] = behind_near(v[k].c);
        any_behind = any_behind || behind[k];
    }
    if !any_behind {
        return t;
    }
    t.clipped = true;
    t.whole.keep = false;
    var poly: array<ClipVertex, 4>;
    var n = 0u;
    for (var k = 0u; k < 3u; k++) {
        let next = (k + 1u) % 3u;
        if !behind[k] {
            poly[n] = v[k];
            n += 1u;
        }
        if behind[k] != behind[next] {
            if behind[k] {
                poly[n] = near_intersection(v[next], v[k]);
            } else {
                poly[n] = near_intersection(v[k], v[next]);
            }
            n += 1u;
        }
    }
    t.p0 = clip_piece(poly[0], poly[1], poly[2], n >= 3u, item);
    t.p1 = clip_piece(poly[0], poly[2], poly[3], n >= 4u, item);
    return t;
}

// Setup k of a triangle to rasterise (k = 0: the whole triangle, 1 and 2: the pieces), with
// keep false where there is none.
// gpu only: the CPU keeps the list of setups in its triangle record.
fn setup_of(t: Triangle, k: u32) -> Setup {
    if k == 0u {
        var s = t.whole;
        s.keep = s.keep && !t.clipped;
        return s;
    }
    if k == 1u {
        return t.p0.s;
    }
    return t.p1.s;
}

// The spec's edge function E_ij(P).
// mirrors: rules::edge_function
fn edge(xi: i64, yi: i64, xj: i64, yj: i64, px: i64, py: i64) -> i64 {
    return (xj - xi) * (py - yi) - (yj - yi) * (px - xi);
}

// The top-left rule for the edge i -> j in rasterisation orientation.
// mirrors: rules::is_top_left
fn top_left(xi: i64, yi: i64, xj: i64, yj: i64) -> bool {
    let dx = xj - xi;
    let dy = yj - yi;
    return dy < 0li || (dy == 0li && dx > 0li);
}

// One edge's part of the coverage test.
// mirrors: rules::covers, rules::edge_weights
fn inside(w: i64, tl: bool) -> bool {
    return w > 0li || (w == 0li && tl);
}

// Edge weights (w0, w1, w2) of the sample (i, j), in rasterisation order.
struct Weights {
    covered: bool,
    w0: i64,
    w1: i64,
    w2: i64,
}

// Edge weights and coverage at the centre of sample (i, j).
// mirrors: rules::covers, rules::edge_weights
fn weights_at(s: Setup, i: u32, j: u32) -> Weights {
    let px = i64(i) * SUBPIXEL_SCALE + HALF_SAMPLE;
    let py = i64(j) * SUBPIXEL_SCALE + HALF_SAMPLE;
    var w: Weights;
    w.w0 = edge(s.x1, s.y1, s.x2, s.y2, px, py);
    w.w1 = edge(s.x2, s.y2, s.x0, s.y0, px, py);
    w.w2 = edge(s.x0, s.y0, s.x1, s.y1, px, py);
    w.covered = inside(w.w0, top_left(s.x1, s.y1, s.x2, s.y2))
        && inside(w.w1, top_left(s.x2, s.y2, s.x0, s.y0))
        && inside(w.w2, top_left(s.x0, s.y0, s.x1, s.y1));
    return w;
}

// The i64 quotient n / d of a covered sample's barycentric (0 <= n <= d << BARYCENTRIC_BITS,
// d > 0), exactly, without an i64 division (which llvmpipe runs as one scalar division per
// lane): the quotient is at most 2^16, so the f32 estimate floor(f32(n) / f32(d)), whose
// roundings (two conversions and a division, even one a few ulps off) move it by less than
// 2^16 * 8 * 2^-24 < 1, is the quotient or one off, and one step on the remainder n - q d
// corrects it. Lanes that are not covered (any n) get
// some value, never used; the clamp keeps their conversion defined.
// mirrors: rules::sample_depth
fn covered_quotient(n: i64, d: i64) -> i64 {
    var q = i64(clamp(floor(f32(n) / f32(d)), -1.0, 131072.0));
    let r = n - q * d;
    q = select(q, q - 1li, r < 0li);
    q = select(q, q + 1li, r >= d);
    return q;
}

// The spec's integer depth of a covered sample.
// mirrors: rules::sample_depth
fn depth_at(s: Setup, w: Weights) -> u32 {
    let b1 = covered_quotient(w.w1 << BARYCENTRIC_BITS, s.area);
    let b2 = covered_quotient(w.w2 << BARYCENTRIC_BITS, s.area);
    var z = s.z0 + ((b1 * (s.z1 - s.z0) + b2 * (s.z2 - s.z0)) >> BARYCENTRIC_BITS);
    z = clamp(z, 0li, DEPTH_MAX_I);
    return u32(z);
}

// Sample-space bounding box of the triangle's sample centres, clamped to the frame:
// (i_min, j_min, i_max, j_max); empty when min > max.
// mirrors: rules::sample_bounds
fn sample_box(s: Setup) -> vec4<i32> {
    let min_x = i32(min(s.x0, min(s.x1, s.x2)));
    let max_x = i32(max(s.x0, max(s.x1, s.x2)));
    let min_y = i32(min(s.y0, min(s.y1, s.y2)));
    let max_y = i32(max(s.y0, max(s.y1, s.y2)));
    // Centre 256 i + 128 >= min_x  <=>  i >= ceil((min_x - 128) / 256).
    let i_min = max((min_x - 128 + 255) >> 8u, 0);
    let j_min = max((min_y - 128 + 255) >> 8u, 0);
    let i_max = min((max_x - 128) >> 8u, i32(frame.sample_width) - 1);
    let j_max = min((max_y - 128) >> 8u, i32(frame.sample_height) - 1);
    return vec4<i32>(i_min, j_min, i_max, j_max);
}

// Tile `tile` of the sample box `bb`, clipped to it: tiles are RASTER_TILE samples square,
// row-major from the box's top-left sample over frame.raster_tiles_x columns (enough for any
// box, which is never wider than the frame); empty (min > max) when the box has no such tile.
// The tiles of a box cover each of its samples exactly once, so cutting it changes nothing
// in the result, only how many loop passes one invocation runs (llvmpipe ends an
// invocation's loops after 65535 back-edges; see RASTER_TILE in src/raster/wgsl.rs).
// gpu only: the CPU visits the whole box in one loop, which has no such limit.
fn tile_box(bb: vec4<i32>, tile: u32) -> vec4<i32> {
    let i0 = bb.x + i32(tile % frame.raster_tiles_x) * RASTER_TILE;
    let j0 = bb.y + i32(tile / frame.raster_tiles_x) * RASTER_TILE;
    return vec4<i32>(i0, j0, min(bb.z, i0 + RASTER_TILE - 1), min(bb.w, j0 + RASTER_TILE - 1));
}

// Whether the frame's summed raster work (`work`) exceeds RenderLimits::max_raster_work
// (frame.work_max_lo/hi): the raster passes then do nothing and the host reports
// RenderError::RasterWork after readback. Always false for frames without GPU-skinned
// vertices, whose work the host counted before submitting (the counter stays 0).
// mirrors: validate::validate_frame
fn frame_over_budget() -> bool {
    if frame.check_work == 0u {
        return false;
    }
    let hi = atomicLoad(&work[1]);
    let lo = atomicLoad(&work[0]);
    return hi > frame.work_max_hi || (hi == frame.work_max_hi && lo > frame.work_max_lo);
}

// The sample box of a setup (sample_box), or an empty one (min > max) when it is dropped.
// mirrors: rules::sample_bounds
fn kept_box(s: Setup) -> vec4<i32> {
    if !s.keep {
        return vec4<i32>(0, 0, -1, -1);
    }
    return sample_box(s);
}

// The smallest box holding two boxes, either of which may be empty (min > max).
// gpu only: the CPU bins each piece's rows.
fn box_union(a: vec4<i32>, b: vec4<i32>) -> vec4<i32> {
    if a.x > a.z || a.y > a.w {
        return b;
    }
    if b.x > b.z || b.y > b.w {
        return a;
    }
    return vec4<i32>(min(a.x, b.x), min(a.y, b.y), max(a.z, b.z), max(a.w, b.w));
}

// The common part of two boxes (empty when min > max).
// gpu only: a setup's part of the invocation's tile.
fn box_meet(a: vec4<i32>, b: vec4<i32>) -> vec4<i32> {
    return vec4<i32>(max(a.x, b.x), max(a.y, b.y), min(a.z, b.z), min(a.w, b.w));
}

// What one raster invocation works on: triangle `tri` after the near-plane clip and setup,
// and the tile this invocation visits of the box holding all its setups (dispatch z is the
// tile); `keep` is false when there is nothing to do (past the last triangle, nothing left
// after clip and setup, or an empty tile). The passes visit each setup (setup_of) in its
// part of the tile: at most two setups have a box (the whole triangle, or two pieces).
struct RasterJob {
    keep: bool,
    tri: u32,
    t: Triangle,
    tile: vec4<i32>,
}

// gpu only: dispatch bookkeeping around rules::raster_triangle (the CPU bins by rows).
fn raster_job(gid: vec3<u32>, groups: vec3<u32>) -> RasterJob {
    var job: RasterJob;
    job.keep = false;
    job.tri = linear_index(gid, groups);
    if job.tri >= frame.triangle_count || frame_over_budget() {
        return job;
    }
    job.t = triangle_at(job.tri, items[item_of(job.tri)]);
    var bb = kept_box(setup_of(job.t, 0u));
    bb = box_union(bb, kept_box(setup_of(job.t, 1u)));
    bb = box_union(bb, kept_box(setup_of(job.t, 2u)));
    if bb.x > bb.z || bb.y > bb.w {
        return job;
    }
    // One RASTER_TILE-square tile of the box per invocation.
    job.tile = tile_box(bb, gid.z);
    job.keep = job.tile.x <= job.tile.z && job.tile.y <= job.tile.w;
    return job;
}

// The part of setup k of a job's triangle inside its tile (empty when dropped).
// gpu only: dispatch bookkeeping around rules::raster_triangle.
fn job_box(job: RasterJob, k: u32) -> vec4<i32> {
    return box_meet(kept_box(setup_of(job.t, k)), job.tile);
}

// Perspective-correct barycentrics of a sample from a setup's edge weights, in the setup's
// own vertex order (its swap undone), with the clip-space w of those vertices.
// mirrors: shade::original_order_weights, shade::perspective_barycentrics
fn perspective_weights(s: Setup, w: Weights, cw0: f32, cw1: f32, cw2: f32) -> vec3<f32> {
    // Back to the original vertex order: the swap exchanged vertices 1 and 2.
    var w1 = w.w1;
    var w2 = w.w2;
    if s.swapped {
        w1 = w.w2;
        w2 = w.w1;
    }
    let area = f32(s.area);
    let b0 = f32(w.w0) / area;
    let b1 = f32(w1) / area;
    let b2 = f32(w2) / area;
    var bp0 = b0 / cw0;
    var bp1 = b1 / cw1;
    var bp2 = b2 / cw2;
    let sum = bp0 + bp1 + bp2;
    bp0 = bp0 / sum;
    bp1 = bp1 / sum;
    bp2 = bp2 / sum;
    return vec3<f32>(bp0, bp1, bp2);
}

// What shading needs of a covered sample: the triangle's original vertex indices and
// facing in `s` (a clipped triangle's facing is that of the piece shading the sample), the
// perspective-correct barycentrics on the original vertices, and those of the right and
// lower neighbouring samples on the same triangle or piece (edge functions extend outside
// it), from which shading takes a texture's level of detail.
struct SampleWeights {
    s: Setup,
    bp0: f32,
    bp1: f32,
    bp2: f32,
    right: vec3<f32>,
    below: vec3<f32>,
}

// Barycentrics on the original vertices at sample (i, j) of clip piece p.
// mirrors: rules::piece_barycentrics
fn piece_weights(p: Piece, i: u32, j: u32) -> vec3<f32> {
    let bp = perspective_weights(p.s, weights_at(p.s, i, j), p.cw0, p.cw1, p.cw2);
    return p.b0 * bp.x + p.b1 * bp.y + p.b2 * bp.z;
}

// Barycentrics at sample (i, j) of an unclipped triangle's setup.
// mirrors: shade::original_order_weights, shade::perspective_barycentrics
fn whole_weights(s: Setup, i: u32, j: u32) -> vec3<f32> {
    return perspective_weights(
        s,
        weights_at(s, i, j),
        projected[s.i0].clip_w,
        projected[s.i1].clip_w,
        projected[s.i2].clip_w,
    );
}

// The barycentrics of sample (i, j) of triangle `tri` and of its neighbours (i + 1, j) and
// (i, j + 1): unclipped, from its setup; clipped, from the first kept piece covering the
// sample (else the first kept piece), mapped to the original vertices through the piece
// vertices' weights.
// mirrors: cpu::shade_triangle_sample, rules::piece_barycentrics, shade::perspective_barycentrics
fn sample_weights(tri: u32, item: Item, i: u32, j: u32) -> SampleWeights {
    let t = triangle_at(tri, item);
    var out: SampleWeights;
    out.s = t.whole;
    if !t.clipped {
        let s = t.whole;
        let bp = whole_weights(s, i, j);
        out.bp0 = bp.x;
        out.bp1 = bp.y;
        out.bp2 = bp.z;
        out.right = whole_weights(s, i + 1u, j);
        out.below = whole_weights(s, i, j + 1u);
        return out;
    }
    var p = t.p0;
    let covers0 = t.p0.s.keep && weights_at(t.p0.s, i, j).covered;
    let covers1 = t.p1.s.keep && weights_at(t.p1.s, i, j).covered;
    if !covers0 && (covers1 || !t.p0.s.keep) {
        p = t.p1;
    }
    let b = piece_weights(p, i, j);
    out.s.front = p.s.front;
    out.bp0 = b.x;
    out.bp1 = b.y;
    out.bp2 = b.z;
    out.right = piece_weights(p, i + 1u, j);
    out.below = piece_weights(p, i, j + 1u);
    return out;
}

// ---- The binned raster (docs/render-spec.md, "GPU implementation note: the binned raster").
//
// `bin_setup` sets up each triangle once and stores up to two rasterisation-order setups
// (slot 2t: the whole triangle or its first clip piece, slot 2t + 1: its second piece),
// counting each live slot into every BIN-square bin its sample box touches; `bin_scan`
// turns the counts into list offsets and job starts (a job is up to BIN_CHUNK entries of one
// bin); `bin_fill` writes each slot into its bins' lists; the raster passes run one
// workgroup per job, each invocation rastering whole entries over their box's part of the
// bin. Bins come in two classes, each rastered by its own pipeline: `bin_setup` flags a bin
// when the box of one of its entries within it has more than BIN_SHARED_AREA samples (the
// shared class, whose pipeline leaves such entries to the whole workgroup after a barrier);
// the other bins with entries (the plain class) run on entry points without the shared list
// and barrier (`_plain`). `bin_state` holds, in u32 words: the header (BIN_TOTAL
// entries, BIN_JOBS jobs, BIN_OVERFLOW, ..., each class's bins and jobs), then BIN_ARRAYS
// arrays `bins_x * bins_y` long (see bin_array).

// A stored setup in rasterisation order (the vertices after any swap); `live` is 0 for a
// slot without a triangle (dropped, culled, an absent piece or an empty box).
struct SetupRecord {
    x0: i32, y0: i32,
    x1: i32, y1: i32,
    x2: i32, y2: i32,
    z0: u32, z1: u32, z2: u32,
    live: u32,
}

@group(0) @binding(14) var<storage, read_write> setups: array<SetupRecord>;
@group(0) @binding(15) var<storage, read_write> bin_state: array<atomic<u32>>;
@group(0) @binding(16) var<storage, read_write> entries: array<u32>;

// Where each per-bin array of `bin_state` starts (`which` 0: counts, 1: offsets, 2: fill
// cursors, 3: the first job (within its class) of each class list position, 4: the bins
// with entries in bin order then the others backwards (for shading), 5: the large-box flags
// bin_setup sets, 6: the class lists, the plain bins in bin order from position 0 and the
// shared bins in bin order after them, 7: binned depth-peeled frames, 1 + the last layer
// (from 0) after which the bin had a sample open, 0 if none; it only grows). In a further
// layer of a binned depth-peeled frame, 3, 4 and 6 list only the bins taking part in it
// (peel_gate_args).
// gpu only: binning bookkeeping.
fn bin_array(which: u32) -> u32 {
    return BIN_HEADER + which * frame.bins_x * frame.bins_y;
}

// Records that a sample of bin `bin` stays open after the layer being peeled.
// gpu only: skipping closed bins' work.
fn bin_left_open(bin: u32) {
    if frame.peel_bins != 0u {
        let layer = atomicLoad(&bin_state[BIN_PEEL_LAYER]);
        atomicMax(&bin_state[bin_array(7u) + bin], layer + 1u);
    }
}

// A stored setup as the raster loops take it (i64 coordinates, area recomputed: positive
// in rasterisation order, the value setup_snapped kept).
// mirrors: rules::signed_area
fn setup_record(r: SetupRecord) -> Setup {
    var s: Setup;
    s.keep = (r.live & SETUP_LIVE) != 0u;
    s.x0 = i64(r.x0);
    s.y0 = i64(r.y0);
    s.x1 = i64(r.x1);
    s.y1 = i64(r.y1);
    s.x2 = i64(r.x2);
    s.y2 = i64(r.y2);
    s.z0 = i64(r.z0);
    s.z1 = i64(r.z1);
    s.z2 = i64(r.z2);
    s.area = (s.x1 - s.x0) * (s.y2 - s.y0) - (s.y1 - s.y0) * (s.x2 - s.x0);
    return s;
}

// The edge weights at the centres of the samples right of and below the one with weights
// `w`: each edge function is linear in the centre, whose coordinates step by SUBPIXEL_SCALE,
// so E(P + (S, 0)) = E(P) - (yj - yi) S and E(P + (0, S)) = E(P) + (xj - xi) S, the exact
// i64 values weights_at computes there, without its products. (`covered` is not computed:
// shading takes only the weights of a neighbour.)
// mirrors: rules::edge_weights
fn neighbour_weights(s: Setup, w: Weights, below: bool) -> Weights {
    var n: Weights;
    n.covered = false;
    if below {
        n.w0 = w.w0 + (s.x2 - s.x1) * SUBPIXEL_SCALE;
        n.w1 = w.w1 + (s.x0 - s.x2) * SUBPIXEL_SCALE;
        n.w2 = w.w2 + (s.x1 - s.x0) * SUBPIXEL_SCALE;
    } else {
        n.w0 = w.w0 - (s.y2 - s.y1) * SUBPIXEL_SCALE;
        n.w1 = w.w1 - (s.y0 - s.y2) * SUBPIXEL_SCALE;
        n.w2 = w.w2 - (s.y1 - s.y0) * SUBPIXEL_SCALE;
    }
    return n;
}

// The shading weights of sample (i, j) of an unclipped triangle `tri` from its stored
// setup (slot 2 tri, written by bin_setup, whose live word keeps the facing and the swap):
// the values sample_weights computes for it, without redoing the setup. Only for frames in
// which bin_setup clipped no triangle (the shade pass's variant without SHADE_CLIP).
// mirrors: shade::original_order_weights, shade::perspective_barycentrics
fn stored_sample_weights(tri: u32, i: u32, j: u32) -> SampleWeights {
    let r = setups[2u * tri];
    var s = setup_record(r);
    s.front = (r.live & SETUP_FRONT) != 0u;
    s.swapped = (r.live & SETUP_SWAPPED) != 0u;
    s.i0 = indices[3u * tri];
    s.i1 = indices[3u * tri + 1u];
    s.i2 = indices[3u * tri + 2u];
    // whole_weights at the three samples, the vertices' clip-space w loaded once.
    let cw0 = projected[s.i0].clip_w;
    let cw1 = projected[s.i1].clip_w;
    let cw2 = projected[s.i2].clip_w;
    var out: SampleWeights;
    out.s = s;
    let w = weights_at(s, i, j);
    let bp = perspective_weights(s, w, cw0, cw1, cw2);
    out.bp0 = bp.x;
    out.bp1 = bp.y;
    out.bp2 = bp.z;
    // The neighbours' edge weights stepped from the sample's (the values at i + 1 and j + 1).
    out.right = perspective_weights(s, neighbour_weights(s, w, false), cw0, cw1, cw2);
    out.below = perspective_weights(s, neighbour_weights(s, w, true), cw0, cw1, cw2);
    return out;
}

// The bins (inclusive bin coordinates) a sample box touches.
// gpu only: binning bookkeeping.
fn bins_of(bb: vec4<i32>) -> vec4<i32> {
    return vec4<i32>(bb.x / BIN, bb.y / BIN, bb.z / BIN, bb.w / BIN);
}

// The samples of bin `b` (row-major over frame.bins_x columns), clipped to the frame.
// gpu only: binning bookkeeping.
fn bin_box(b: u32) -> vec4<i32> {
    let i0 = i32(b % frame.bins_x) * BIN;
    let j0 = i32(b / frame.bins_x) * BIN;
    return vec4<i32>(
        i0,
        j0,
        min(i0 + BIN - 1, i32(frame.sample_width) - 1),
        min(j0 + BIN - 1, i32(frame.sample_height) - 1),
    );
}

// The binned raster's entries whose box within the bin has more than BIN_SHARED_AREA
// samples, collected by the invocations that took them (zero-initialised per workgroup):
// after a barrier the whole workgroup visits each of them (`shared_cell`).
var<workgroup> shared_slots: array<u32, BIN_CHUNK>;
var<workgroup> shared_count: atomic<u32>;

// Whether an entry's box within its bin (`bb`; empty when min > max) has more than
// BIN_SHARED_AREA samples: the test that puts its bin in the shared class (bin_setup) and
// the entry on the workgroup's shared list (share_entry).
// gpu only: raster work distribution (the CPU rasters each triangle whole).
fn box_shared(bb: vec4<i32>) -> bool {
    return max(bb.z - bb.x + 1, 0) * max(bb.w - bb.y + 1, 0) > BIN_SHARED_AREA;
}

// Whether the entry of setup slot `slot` with box `bb` (within the bin; empty when min > max)
// is left to the whole workgroup: then it is appended to `shared_slots`.
// gpu only: raster work distribution (the CPU rasters each triangle whole).
fn share_entry(slot: u32, bb: vec4<i32>) -> bool {
    if box_shared(bb) {
        shared_slots[atomicAdd(&shared_count, 1u)] = slot;
        return true;
    }
    return false;
}

// The sample of each PIXEL_TILE-square cell of a shared entry's box that invocation `lane`
// visits (its offset in the cell): the workgroup's invocations cover each cell once.
// gpu only: raster work distribution (the CPU rasters each triangle whole).
fn shared_cell(lane: u32) -> vec2<i32> {
    return vec2<i32>(i32(lane % PIXEL_TILE), i32(lane / PIXEL_TILE));
}

// One raster workgroup's job: entries [first, end) of bin `bin` (its samples in `area`).
struct BinJob {
    keep: bool,
    first: u32,
    end: u32,
    area: vec4<i32>,
}

// The job of workgroup `wid` (a 2D indirect dispatch, rows of groups.x) among the jobs of
// one class of bins (`shared_class`: the shared class, a bin with an entry whose box in it has more
// than BIN_SHARED_AREA samples, else the plain class; each class has its own raster entry
// points, so that the plain ones carry no workgroup list or barrier, which llvmpipe would run
// in every bin): the bin is the class list's last one whose first job is at or before it
// (binary search over the list's first jobs, which never decrease within a class); nothing
// when past the class's last job, after an overflow or over the budget.
// gpu only: dispatch bookkeeping around rules::raster_triangle.
fn bin_job(wid: vec3<u32>, groups: vec3<u32>, shared_class: bool) -> BinJob {
    var job: BinJob;
    job.keep = false;
    let index = wid.y * groups.x + wid.x;
    let jobs = atomicLoad(&bin_state[select(BIN_PLAIN_JOBS, BIN_SHARED_JOBS, shared_class)]);
    if index >= jobs || frame_over_budget() {
        return job;
    }
    let starts = bin_array(3u);
    var lo = 0u;
    if shared_class {
        lo = atomicLoad(&bin_state[BIN_PLAIN_BINS]);
    }
    var hi = lo + atomicLoad(&bin_state[select(BIN_PLAIN_BINS, BIN_SHARED_BINS, shared_class)]);
    while hi - lo > 1u {
        let mid = (lo + hi) / 2u;
        if atomicLoad(&bin_state[starts + mid]) <= index {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let bin = atomicLoad(&bin_state[bin_array(6u) + lo]);
    let chunk = index - atomicLoad(&bin_state[starts + lo]);
    let offset = atomicLoad(&bin_state[bin_array(1u) + bin]);
    let count = atomicLoad(&bin_state[bin_array(0u) + bin]);
    job.first = offset + chunk * BIN_CHUNK;
    job.end = offset + min(count, (chunk + 1u) * BIN_CHUNK);
    job.area = bin_box(bin);
    job.keep = job.first < job.end;
    return job;
}
