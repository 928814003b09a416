// Clear, projection + snap, and the 32-bit two-pass visibility fallback.
// Prepended with the generated preamble and common.wgsl. Needs SHADER_INT64 (i64 arithmetic), not 64-bit atomics.
//
// The visibility buffer holds one little-endian u64 key per sample, seen here as two u32
// words: word 2s is the triangle id (low half), word 2s + 1 the depth (high half). The
// fallback keeps the depth minimum in the high word and then the id minimum at that depth in
// the low word, which is exactly the u64 minimum the 64-bit path computes.

@group(0) @binding(5) var<storage, read_write> visibility: array<atomic<u32>>;

// Every word to u32::MAX, so every key reads u64::MAX (no triangle).
// gpu only: the CPU fills its buffer with EMPTY_KEY.
@compute @workgroup_size(256)
fn clear(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let k = linear_index(gid, groups);
    if k >= 2u * frame.sample_count {
        return;
    }
    atomicStore(&visibility[k], EMPTY);
}

// Projection and snap of one vertex, in the spec's order of f32 operations (the matrix
// product is spelled out column by column as glam's CPU code evaluates it).
// mirrors: rules::project_vertex, rules::snap_clip
@compute @workgroup_size(256)
fn project(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let v = linear_index(gid, groups);
    if v >= frame.vertex_count {
        return;
    }
    let p = vertices[v].position;
    let m = frame.view_proj;
    var c = m[0] * p.x;
    c = c + m[1] * p.y;
    c = c + m[2] * p.z;
    c = c + m[3];
    projected[v] = snap_clip(c);
    // Flags the frame for the bin_setup variant with the near-plane clip (BIN_BEHIND): no
    // flag, no triangle has a vertex behind, so none is clipped.
    if behind_near(c) {
        atomicOr(&bin_state[BIN_BEHIND], 1u);
    }
}

// The raster work of one triangle added to the frame's counter: the samples of its clamped
// sample box when it survives setup, as validate::frame_raster_work counts them on the host.
// A box has at most 16384^2 = 2^28 samples, so one triangle's count fits u32; the counter
// is a u64 in two words, the high word taking the carry of each wrapping add to the low one
// (atomicAdd returns the old value, so exactly one invocation sees each wrap).
// mirrors: validate::frame_raster_work
@compute @workgroup_size(256)
fn raster_work(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let tri = linear_index(gid, groups);
    if tri >= frame.triangle_count {
        return;
    }
    // The whole triangle or, clipped at the near plane, each of its pieces.
    let t = triangle_at(tri, items[item_of(tri)]);
    for (var k = 0u; k < 3u; k++) {
        let bb = kept_box(setup_of(t, k));
        if bb.x <= bb.z && bb.y <= bb.w {
            let n = u32(bb.z - bb.x + 1) * u32(bb.w - bb.y + 1);
            let old = atomicAdd(&work[0], n);
            if old + n < old {
                atomicAdd(&work[1], 1u);
            }
        }
    }
}

// The two-pass fallback's raster loop: pass 1 (`id_pass` false) keeps the minimum depth
// per sample in the key's high word, pass 2 the lowest triangle id at that depth in its low
// word.
// mirrors: rules::raster_triangle, rules::visibility_key
fn raster_two_pass(gid: vec3<u32>, groups: vec3<u32>, id_pass: bool) {
    let job = raster_job(gid, groups);
    if !job.keep {
        return;
    }
    // The whole triangle, or the pieces of a clipped one (both with the triangle's id).
    for (var k = 0u; k < 3u; k++) {
        let s = setup_of(job.t, k);
        let bb = job_box(job, k);
        for (var j = bb.y; j <= bb.w; j++) {
            for (var i = bb.x; i <= bb.z; i++) {
                let w = weights_at(s, u32(i), u32(j));
                if w.covered {
                    let sample = u32(j) * frame.sample_width + u32(i);
                    let depth = depth_at(s, w);
                    if !above_lower(sample, depth, job.tri) {
                        // Below the layer's bound (depth peeling): not this layer's fragment.
                    } else if !id_pass {
                        atomicMin(&visibility[2u * sample + 1u], depth);
                    } else if atomicLoad(&visibility[2u * sample + 1u]) == depth {
                        atomicMin(&visibility[2u * sample], job.tri);
                    }
                }
            }
        }
    }
}

// Fallback pass 1: the minimum depth per sample.
// mirrors: rules::raster_triangle, rules::visibility_key
@compute @workgroup_size(256)
fn raster_depth(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    raster_two_pass(gid, groups, false);
}

// Fallback pass 2: the lowest triangle id among the fragments at the minimum depth.
// mirrors: rules::raster_triangle, rules::visibility_key
@compute @workgroup_size(256)
fn raster_id(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    raster_two_pass(gid, groups, true);
}

// ---- The binned raster's passes (see common.wgsl; the raster loop of the 64-bit path is in
// raster_atomic64.wgsl).

// Stores one setup slot and counts it into the bins its sample box touches, flagging the bins
// in which its box has more than BIN_SHARED_AREA samples (the shared class); on frames with
// GPU-skinned vertices also adds its box to the raster work (this pass replaces
// `raster_work` there). The bin loops run at most (16384 / BIN)^2 passes.
// gpu only: binning bookkeeping (the work count mirrors validate::frame_raster_work in raster_work).
fn bin_slot(slot: u32, s: Setup) {
    var r: SetupRecord;
    r.x0 = i32(s.x0);
    r.y0 = i32(s.y0);
    r.x1 = i32(s.x1);
    r.y1 = i32(s.y1);
    r.x2 = i32(s.x2);
    r.y2 = i32(s.y2);
    r.z0 = u32(s.z0);
    r.z1 = u32(s.z1);
    r.z2 = u32(s.z2);
    // The facing and the swap for the shade pass (stored_sample_weights).
    r.live = select(0u, SETUP_FRONT, s.front) | select(0u, SETUP_SWAPPED, s.swapped);
    let bb = kept_box(s);
    if bb.x <= bb.z && bb.y <= bb.w {
        r.live |= SETUP_LIVE;
        if frame.check_work != 0u {
            let n = u32(bb.z - bb.x + 1) * u32(bb.w - bb.y + 1);
            let old = atomicAdd(&work[0], n);
            if old + n < old {
                atomicAdd(&work[1], 1u);
            }
        }
        let bins = bins_of(bb);
        let counts = bin_array(0u);
        let flags = bin_array(5u);
        // Only a box of more than BIN_SHARED_AREA samples can have that many in one bin.
        let large = box_shared(bb);
        for (var by = bins.y; by <= bins.w; by++) {
            for (var bx = bins.x; bx <= bins.z; bx++) {
                let b = u32(by) * frame.bins_x + u32(bx);
                atomicAdd(&bin_state[counts + b], 1u);
                // The bin goes to the shared class (a store of 1, not a read-modify-write).
                // The box is within the frame, so its part in the bin's square is its part in
                // bin_box(b) (which clips the square to the frame), without a division.
                let square = vec4<i32>(bx * BIN, by * BIN, bx * BIN + BIN - 1, by * BIN + BIN - 1);
                if large && box_shared(box_meet(bb, square)) {
                    atomicStore(&bin_state[flags + b], 1u);
                }
            }
        }
    }
    setups[slot] = r;
}

// Whether bin_setup carries the near-plane clip. The host builds a second pipeline with it
// false and gives that one the frame's workgroups when the project pass flagged no vertex
// behind the near plane (bin_setup_args): llvmpipe runs both sides of every branch under a
// lane mask, so the clip costs every triangle unless it is compiled out.
override BIN_SETUP_CLIP: bool = true;

// Triangle setup once per triangle: the near-plane clip and setup of triangle_at, stored in
// slots 2t (the whole triangle, or the first piece of a clipped one) and 2t + 1 (the second
// piece), each counted into its bins. Without BIN_SETUP_CLIP (no vertex of the frame behind
// the near plane, so triangle_at clips nothing) the setup of the whole triangle and an empty
// second slot: exactly what triangle_at and setup_of give an unclipped triangle.
// gpu only: binning bookkeeping around rules::clip_near and rules::setup_triangle.
@compute @workgroup_size(256)
fn bin_setup(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let tri = linear_index(gid, groups);
    if tri >= frame.triangle_count {
        return;
    }
    if !BIN_SETUP_CLIP {
        bin_slot(2u * tri, setup_triangle(tri, items[item_of(tri)]));
        var none: Setup;
        bin_slot(2u * tri + 1u, none);
        return;
    }
    let t = triangle_at(tri, items[item_of(tri)]);
    if t.clipped {
        // The frame needs the shade pass that redoes the clip (SHADE_CLIP).
        atomicOr(&bin_state[BIN_CLIPPED], 1u);
        bin_slot(2u * tri, setup_of(t, 1u));
    } else {
        bin_slot(2u * tri, setup_of(t, 0u));
    }
    bin_slot(2u * tri + 1u, setup_of(t, 2u));
}

// One workgroup (invocation 0 writes), after the project pass: bin_setup's two indirect dispatches over the
// triangles, in rows of DISPATCH_ROW workgroups as the host dispatches them (words 12-15
// the variant without BIN_SETUP_CLIP, 16-19 the one with it), all the workgroups to the
// variant with the clip when a vertex is behind the near plane (BIN_BEHIND), none otherwise.
// gpu only: dispatch bookkeeping.
@compute @workgroup_size(256)
fn bin_setup_args(@builtin(local_invocation_index) lane: u32) {
    if lane != 0u {
        return;
    }
    let groups = (frame.triangle_count + WORKGROUP - 1u) / WORKGROUP;
    let x = min(groups, DISPATCH_ROW);
    let y = select(0u, (groups + x - 1u) / max(x, 1u), groups > 0u);
    let behind = atomicLoad(&bin_state[BIN_BEHIND]) != 0u;
    bin_dispatch[12] = select(x, 0u, behind);
    bin_dispatch[13] = y;
    bin_dispatch[14] = 1u;
    bin_dispatch[15] = 0u;
    bin_dispatch[16] = select(0u, x, behind);
    bin_dispatch[17] = y;
    bin_dispatch[18] = 1u;
    bin_dispatch[19] = 0u;
}

// a + b, or u32::MAX when the sum does not fit (the scan reports it as an overflow).
// gpu only: binning bookkeeping.
fn add_saturating(a: u32, b: u32) -> u32 {
    let s = a + b;
    return select(s, 0xffffffffu, s < a);
}

var<workgroup> scan_entries: array<u32, WORKGROUP>;
var<workgroup> scan_plain_jobs: array<u32, WORKGROUP>;
var<workgroup> scan_shared_jobs: array<u32, WORKGROUP>;
var<workgroup> scan_busy: array<u32, WORKGROUP>;
var<workgroup> scan_plain: array<u32, WORKGROUP>;

// Indirect dispatches, (x, y, z, unused) each, written by bin_scan: words 0-3 the binned
// raster of the plain class (jobs in rows of x), 4-7 the shade pass without SHADE_CLIP and
// 8-11 the one with it (one of the two gets no workgroups, by the BIN_CLIPPED header word);
// by bin_setup_args: 12-15 bin_setup without BIN_SETUP_CLIP and 16-19 with it (likewise, by
// BIN_BEHIND); by bin_scan again: 20-23 shade_background over the bins without entries and
// 24-27 the binned raster of the shared class. peel_gate_args writes the same layout for a
// further peeled layer into peel_gate (with the layer's clear in words 28-31).
@group(0) @binding(17) var<storage, read_write> bin_dispatch: array<u32, 28>;

// A row-major indirect dispatch of `jobs` workgroups: (x, y, 1, 0).
// gpu only: dispatch bookkeeping.
fn job_words(jobs: u32) -> vec4<u32> {
    let x = min(jobs, DISPATCH_ROW);
    return vec4<u32>(x, select(0u, (jobs + x - 1u) / max(x, 1u), jobs > 0u), 1u, 0u);
}

// A row-major indirect dispatch of `jobs` workgroups at word `at` of bin_dispatch.
// gpu only: dispatch bookkeeping.
fn job_dispatch(at: u32, jobs: u32) {
    let w = job_words(jobs);
    for (var k = 0u; k < 4u; k++) {
        bin_dispatch[at + k] = w[k];
    }
}

// The totals of a scan over the bins (scan_bins): list entries of every bin, then of the
// bins taking part, the jobs of each class, the bins with entries and the plain ones.
struct BinScan {
    entries: u32,
    plain_jobs: u32,
    shared_jobs: u32,
    busy: u32,
    plain: u32,
}

// One workgroup's scan over the bins with entries that take part in peeled layer `layer`
// (from 0; every bin with entries in layer 0, so in every frame's first scan, bin_scan; in a
// later layer of a binned depth-peeled frame, peel_gate_args, the bins in which the layer
// before left a sample open, whose bin_array(7) word reached the layer). Exclusive prefix
// sums of their entry counts (list offsets, layer 0 only), of the bins and of each class's
// bins and jobs (class list positions and first jobs), written into bin_array(1), (3), (4)
// and (6), and the class totals into the header's job view (BIN_PLAIN_BINS to
// BIN_SHARED_JOBS), which bin_job reads. Each invocation sums a run of at most
// (16384 / BIN)^2 / WORKGROUP consecutive bins, then the workgroup scans the runs. Only
// bin_array(0) (counts), (5) (flags) and (7) (layers) are read, none of them written here.
// A bin without entries never takes part in a later layer: its samples have no surface, so
// layer 0 closes them all. The totals are those of the last invocation.
// gpu only: binning bookkeeping.
fn scan_bins(lane: u32, layer: u32) -> BinScan {
    let n = frame.bins_x * frame.bins_y;
    let per = (n + WORKGROUP - 1u) / WORKGROUP;
    let first = min(lane * per, n);
    let last = min(first + per, n);
    let flags = bin_array(5u);
    let full = layer == 0u;
    var e = 0u;
    var pj = 0u;
    var sj = 0u;
    var busy = 0u;
    var plain = 0u;
    for (var b = first; b < last; b++) {
        let c = bin_count_in_layer(b, layer);
        let jobs = (c + BIN_CHUNK - 1u) / BIN_CHUNK;
        let shared_bin = atomicLoad(&bin_state[flags + b]) != 0u;
        e = add_saturating(e, c);
        pj += select(jobs, 0u, shared_bin);
        sj += select(0u, jobs, shared_bin);
        busy += select(0u, 1u, c > 0u);
        plain += select(0u, 1u, c > 0u && !shared_bin);
    }
    scan_entries[lane] = e;
    scan_plain_jobs[lane] = pj;
    scan_shared_jobs[lane] = sj;
    scan_busy[lane] = busy;
    scan_plain[lane] = plain;
    workgroupBarrier();
    // Inclusive scan of the runs (Hillis-Steele: log2(WORKGROUP) steps).
    for (var d = 1u; d < WORKGROUP; d *= 2u) {
        var ae = 0u;
        var apj = 0u;
        var asj = 0u;
        var ab = 0u;
        var ap = 0u;
        if lane >= d {
            ae = scan_entries[lane - d];
            apj = scan_plain_jobs[lane - d];
            asj = scan_shared_jobs[lane - d];
            ab = scan_busy[lane - d];
            ap = scan_plain[lane - d];
        }
        workgroupBarrier();
        scan_entries[lane] = add_saturating(scan_entries[lane], ae);
        scan_plain_jobs[lane] = scan_plain_jobs[lane] + apj;
        scan_shared_jobs[lane] = scan_shared_jobs[lane] + asj;
        scan_busy[lane] = scan_busy[lane] + ab;
        scan_plain[lane] = scan_plain[lane] + ap;
        workgroupBarrier();
    }
    var totals: BinScan;
    totals.entries = scan_entries[WORKGROUP - 1u];
    totals.plain_jobs = scan_plain_jobs[WORKGROUP - 1u];
    totals.shared_jobs = scan_shared_jobs[WORKGROUP - 1u];
    totals.busy = scan_busy[WORKGROUP - 1u];
    totals.plain = scan_plain[WORKGROUP - 1u];
    // This run's exclusive starts, then each bin's.
    var offset = scan_entries[lane] - e;
    var plain_job = scan_plain_jobs[lane] - pj;
    var shared_job = scan_shared_jobs[lane] - sj;
    // The bins with entries, in bin order: the ones the shade pass visits; the others from
    // the end of the list backwards (b - listed of them come before bin b; layer 0 only).
    var listed = scan_busy[lane] - busy;
    // Class list positions: the plain bins from 0, the shared ones after all the plain ones
    // (listed - plain_at of them come before this run's next bin).
    var plain_at = scan_plain[lane] - plain;
    for (var b = first; b < last; b++) {
        let c = bin_count_in_layer(b, layer);
        let jobs = (c + BIN_CHUNK - 1u) / BIN_CHUNK;
        if full {
            atomicStore(&bin_state[bin_array(1u) + b], offset);
        }
        if c > 0u {
            atomicStore(&bin_state[bin_array(4u) + listed], b);
            var at = totals.plain + listed - plain_at;
            var job = shared_job;
            if atomicLoad(&bin_state[flags + b]) != 0u {
                shared_job += jobs;
            } else {
                at = plain_at;
                job = plain_job;
                plain_at += 1u;
                plain_job += jobs;
            }
            atomicStore(&bin_state[bin_array(6u) + at], b);
            atomicStore(&bin_state[bin_array(3u) + at], job);
            listed += 1u;
        } else if full {
            atomicStore(&bin_state[bin_array(4u) + n - 1u - (b - listed)], b);
        }
        offset += c;
    }
    if lane == WORKGROUP - 1u {
        if full && totals.entries > frame.bin_capacity {
            atomicStore(&bin_state[BIN_OVERFLOW], 1u);
        }
        if atomicLoad(&bin_state[BIN_OVERFLOW]) != 0u {
            totals.plain_jobs = 0u;
            totals.shared_jobs = 0u;
        }
        atomicStore(&bin_state[BIN_PLAIN_BINS], totals.plain);
        atomicStore(&bin_state[BIN_PLAIN_JOBS], totals.plain_jobs);
        atomicStore(&bin_state[BIN_SHARED_BINS], totals.busy - totals.plain);
        atomicStore(&bin_state[BIN_SHARED_JOBS], totals.shared_jobs);
    }
    return totals;
}

// The list entries of bin `b` when it takes part in peeled layer `layer` (see scan_bins),
// else 0.
// gpu only: binning bookkeeping.
fn bin_count_in_layer(b: u32, layer: u32) -> u32 {
    let c = atomicLoad(&bin_state[bin_array(0u) + b]);
    if layer == 0u {
        return c;
    }
    return select(0u, c, atomicLoad(&bin_state[bin_array(7u) + b]) >= layer);
}

// The shade pass's two indirect dispatches (words 4-11 of bin_dispatch): a row of
// `tiles` PIXEL_TILE-square workgroups per shaded bin, `rows` bins, all to the variant that
// redoes the clip when a triangle was clipped (BIN_CLIPPED), else all to the other.
// gpu only: dispatch bookkeeping.
fn shade_words(tiles: u32, rows: u32) -> array<vec4<u32>, 2> {
    let clipped = atomicLoad(&bin_state[BIN_CLIPPED]) != 0u;
    return array<vec4<u32>, 2>(
        vec4<u32>(select(tiles, 0u, clipped), rows, 1u, 0u),
        vec4<u32>(select(0u, tiles, clipped), rows, 1u, 0u),
    );
}

// One workgroup: the scan of every bin with entries (scan_bins at layer 0), the totals in
// the header, and the indirect dispatches of the raster's two classes and of the shade
// passes. When the lists would not fit the entry buffer (frame.bin_capacity words) the
// header's BIN_OVERFLOW is set and no job runs: the host reads the total, grows the buffer
// and renders the frame again.
// gpu only: binning bookkeeping.
@compute @workgroup_size(256)
fn bin_scan(@builtin(local_invocation_index) lane: u32) {
    let totals = scan_bins(lane, 0u);
    if lane == WORKGROUP - 1u {
        let n = frame.bins_x * frame.bins_y;
        atomicStore(&bin_state[BIN_TOTAL], totals.entries);
        atomicStore(&bin_state[BIN_JOBS], totals.plain_jobs + totals.shared_jobs);
        atomicStore(&bin_state[BIN_LISTED_PLAIN], totals.plain);
        atomicStore(&bin_state[BIN_LISTED_SHARED], totals.busy - totals.plain);
        job_dispatch(0u, totals.plain_jobs);
        job_dispatch(24u, totals.shared_jobs);
        // The shade pass: a row of PIXEL_TILE-square workgroups per bin (shade_tiles in
        // src/raster/wgsl.rs: one sample per invocation in peeled frames, else one pixel of
        // ssaa^2 samples, ssaa a power of two), over the bins with entries; the variant
        // that redoes the clip only when a triangle was clipped. shade_background takes
        // the other bins' rows in a one-layer frame (in a depth-peeled one the downsample
        // resolves their samples with the others).
        let sx = SHADE_TILES_PER_BIN >> select(2u * countTrailingZeros(frame.ssaa), 0u, frame.peel != 0u);
        let sy = totals.busy;
        let shade = shade_words(sx, sy);
        for (var k = 0u; k < 4u; k++) {
            bin_dispatch[4u + k] = shade[0][k];
            bin_dispatch[8u + k] = shade[1][k];
        }
        bin_dispatch[20] = sx;
        bin_dispatch[21] = select(n - totals.busy, 0u, frame.peel != 0u);
        bin_dispatch[22] = 1u;
        bin_dispatch[23] = 0u;
    }
}

// The layer number a gate's invocations share (peel_gate_args).
var<workgroup> gate_layer: u32;

// Before each further layer of a binned depth-peeled frame (one workgroup): the layer's
// number goes up, and the layer's clear, raster and shade get workgroups over only the bins
// in which the layer before left a sample open (scan_bins narrows the lists that bin_job and
// the shade pass read to them), in peel_gate's copy of the bin_dispatch layout, with the
// clear of those bins' samples (clear_bins) in words 28-31. A closed sample would not change
// in a further layer (its raster admits no key there and its shade returns), so leaving its
// bin out leaves every output as it was; with every sample closed no bin takes part and the
// layer runs no workgroup, where the CPU stops too.
// gpu only: dispatch bookkeeping.
@compute @workgroup_size(256)
fn peel_gate_args(@builtin(local_invocation_index) lane: u32) {
    if lane == 0u {
        gate_layer = atomicAdd(&bin_state[BIN_PEEL_LAYER], 1u) + 1u;
    }
    let layer = workgroupUniformLoad(&gate_layer);
    let totals = scan_bins(lane, layer);
    if lane == WORKGROUP - 1u {
        let rows = totals.busy;
        let shade = shade_words(SHADE_TILES_PER_BIN, rows);
        let plain_jobs = job_words(totals.plain_jobs);
        let shared_jobs = job_words(totals.shared_jobs);
        for (var k = 0u; k < 4u; k++) {
            peel_gate.args[k] = plain_jobs[k];
            peel_gate.args[4u + k] = shade[0][k];
            peel_gate.args[8u + k] = shade[1][k];
            peel_gate.args[12u + k] = 0u;
            peel_gate.args[16u + k] = 0u;
            peel_gate.args[20u + k] = 0u;
            peel_gate.args[24u + k] = shared_jobs[k];
        }
        let clear = vec4<u32>(u32(BIN * BIN) / WORKGROUP, rows, 1u, 0u);
        for (var k = 0u; k < 4u; k++) {
            peel_gate.args[28u + k] = clear[k];
        }
    }
}

// The visibility clear of a further layer of a binned depth-peeled frame: row y of the
// dispatch clears the samples of the y-th bin peel_gate_args listed (those taking part in
// the layer), one sample per invocation. A bin left out keeps an earlier layer's keys,
// which nothing reads any more: no raster job or shade workgroup of a later layer runs in
// it, the downsample reads the compositing state only, and the readback's keys are layer 1's.
// gpu only: the CPU clears its visibility buffer per layer.
@compute @workgroup_size(256)
fn clear_bins(@builtin(workgroup_id) wid: vec3<u32>, @builtin(local_invocation_index) lane: u32) {
    let area = bin_box(atomicLoad(&bin_state[bin_array(4u) + wid.y]));
    let local = wid.x * WORKGROUP + lane;
    let i = area.x + i32(local % u32(BIN));
    let j = area.y + i32(local / u32(BIN));
    if i > area.z || j > area.w {
        return;
    }
    let sample = u32(j) * frame.sample_width + u32(i);
    atomicStore(&visibility[2u * sample], EMPTY);
    atomicStore(&visibility[2u * sample + 1u], EMPTY);
}

// Writes each live slot of triangle `tri` into the lists of the bins it was counted in
// (in any order: the raster keeps the minimum key, whatever the order).
// gpu only: binning bookkeeping.
@compute @workgroup_size(256)
fn bin_fill(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let tri = linear_index(gid, groups);
    if tri >= frame.triangle_count || atomicLoad(&bin_state[BIN_OVERFLOW]) != 0u {
        return;
    }
    let offsets = bin_array(1u);
    let cursors = bin_array(2u);
    for (var k = 0u; k < 2u; k++) {
        let slot = 2u * tri + k;
        let s = setup_record(setups[slot]);
        if !s.keep {
            continue;
        }
        let bins = bins_of(sample_box(s));
        for (var by = bins.y; by <= bins.w; by++) {
            for (var bx = bins.x; bx <= bins.z; bx++) {
                let b = u32(by) * frame.bins_x + u32(bx);
                let at = atomicLoad(&bin_state[offsets + b]) + atomicAdd(&bin_state[cursors + b], 1u);
                entries[at] = slot;
            }
        }
    }
}

// One sample of the two-pass fallback's binned raster: pass 1 keeps the minimum depth,
// pass 2 the lowest triangle id at that depth (the per-sample test of raster_two_pass).
// mirrors: rules::raster_triangle, rules::visibility_key
fn two_pass_sample(s: Setup, tri: u32, i: i32, j: i32, id_pass: bool) {
    let w = weights_at(s, u32(i), u32(j));
    if w.covered {
        let sample = u32(j) * frame.sample_width + u32(i);
        let depth = depth_at(s, w);
        if !above_lower(sample, depth, tri) {
            // Below the layer's bound (depth peeling): not this layer's fragment.
        } else if !id_pass {
            atomicMin(&visibility[2u * sample + 1u], depth);
        } else if atomicLoad(&visibility[2u * sample + 1u]) == depth {
            atomicMin(&visibility[2u * sample], tri);
        }
    }
}

// The binned two-pass raster of the plain class: each invocation takes entries lane,
// lane + WORKGROUP, ... of its workgroup's job and visits each one's sample box within the
// job's bin (as bin_raster_key_plain: no workgroup memory, no barrier).
// mirrors: rules::raster_triangle, rules::visibility_key
fn bin_raster_two_pass_plain(wid: vec3<u32>, groups: vec3<u32>, lane: u32, id_pass: bool) {
    let job = bin_job(wid, groups, false);
    if !job.keep {
        return;
    }
    for (var e = job.first + lane; e < job.end; e += WORKGROUP) {
        let slot = entries[e];
        let s = setup_record(setups[slot]);
        let bb = box_meet(sample_box(s), job.area);
        for (var j = bb.y; j <= bb.w; j++) {
            for (var i = bb.x; i <= bb.z; i++) {
                two_pass_sample(s, slot >> 1u, i, j, id_pass);
            }
        }
    }
}

// The binned two-pass raster of the shared class: as bin_raster_two_pass_plain, but a box of
// more than BIN_SHARED_AREA samples is left to the whole workgroup (as bin_raster_key).
// mirrors: rules::raster_triangle, rules::visibility_key
fn bin_raster_two_pass(wid: vec3<u32>, groups: vec3<u32>, lane: u32, id_pass: bool) {
    let job = bin_job(wid, groups, true);
    if job.keep {
        for (var e = job.first + lane; e < job.end; e += WORKGROUP) {
            let slot = entries[e];
            let s = setup_record(setups[slot]);
            let bb = box_meet(sample_box(s), job.area);
            if share_entry(slot, bb) {
                continue;
            }
            for (var j = bb.y; j <= bb.w; j++) {
                for (var i = bb.x; i <= bb.z; i++) {
                    two_pass_sample(s, slot >> 1u, i, j, id_pass);
                }
            }
        }
    }
    workgroupBarrier();
    let shared_total = atomicLoad(&shared_count);
    let cell = shared_cell(lane);
    for (var k = 0u; k < shared_total; k++) {
        let slot = shared_slots[k];
        let s = setup_record(setups[slot]);
        let bb = box_meet(sample_box(s), job.area);
        for (var j = bb.y + cell.y; j <= bb.w; j += i32(PIXEL_TILE)) {
            for (var i = bb.x + cell.x; i <= bb.z; i += i32(PIXEL_TILE)) {
                two_pass_sample(s, slot >> 1u, i, j, id_pass);
            }
        }
    }
}

// Binned fallback pass 1 of the plain class: the minimum depth per sample.
// mirrors: rules::raster_triangle, rules::visibility_key
@compute @workgroup_size(256)
fn bin_raster_depth_plain(
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) groups: vec3<u32>,
    @builtin(local_invocation_index) lane: u32,
) {
    bin_raster_two_pass_plain(wid, groups, lane, false);
}

// Binned fallback pass 2 of the plain class: the lowest triangle id at the minimum depth.
// mirrors: rules::raster_triangle, rules::visibility_key
@compute @workgroup_size(256)
fn bin_raster_id_plain(
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) groups: vec3<u32>,
    @builtin(local_invocation_index) lane: u32,
) {
    bin_raster_two_pass_plain(wid, groups, lane, true);
}

// Binned fallback pass 1 of the shared class: the minimum depth per sample.
// mirrors: rules::raster_triangle, rules::visibility_key
@compute @workgroup_size(256)
fn bin_raster_depth(
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) groups: vec3<u32>,
    @builtin(local_invocation_index) lane: u32,
) {
    bin_raster_two_pass(wid, groups, lane, false);
}

// Binned fallback pass 2 of the shared class: the lowest triangle id among the fragments at
// the minimum depth.
// mirrors: rules::raster_triangle, rules::visibility_key
@compute @workgroup_size(256)
fn bin_raster_id(
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) groups: vec3<u32>,
    @builtin(local_invocation_index) lane: u32,
) {
    bin_raster_two_pass(wid, groups, lane, true);
}
