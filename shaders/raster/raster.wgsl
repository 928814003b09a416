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
// 24-27 the binned raster of the shared class.
@group(0) @binding(17) var<storage, read_write> bin_dispatch: array<u32, 28>;

// A row-major indirect dispatch of `jobs` workgroups at word `at` of bin_dispatch.
// gpu only: dispatch bookkeeping.
fn job_dispatch(at: u32, jobs: u32) {
    let x = min(jobs, DISPATCH_ROW);
    bin_dispatch[at] = x;
    bin_dispatch[at + 1u] = select(0u, (jobs + x - 1u) / max(x, 1u), jobs > 0u);
    bin_dispatch[at + 2u] = 1u;
    bin_dispatch[at + 3u] = 0u;
}

// Before each further layer of a binned depth-peeled frame: the layer's clear, raster and
// shade get the frame's workgroups when a sample stayed open after the layer before, else
// none, and the flag is reset for this layer's shade to set. A layer with every sample
// closed would change nothing (its raster admits no key at a closed sample, its shade
// returns at one), so skipping it leaves every output as it was; the CPU stops there too.
// gpu only: dispatch bookkeeping.
@compute @workgroup_size(256)
fn peel_gate_args(@builtin(local_invocation_index) lane: u32) {
    if lane != 0u {
        return;
    }
    let open = atomicExchange(&unresolved[1], 0u) != 0u;
    atomicAdd(&bin_state[BIN_PEEL_LAYER], 1u);
    for (var w = 0u; w < 28u; w++) {
        peel_gate.args[w] = select(0u, bin_dispatch[w], open);
    }
    for (var w = 0u; w < 4u; w++) {
        peel_gate.args[28u + w] = select(0u, peel_gate.clear[w], open);
    }
}

// One workgroup: exclusive prefix sums of the bins' entry counts (list offsets), of the
// bins with entries and of each class's bins and jobs (class list positions and first jobs),
// the totals in the header, and the raster's two indirect dispatches. Each invocation sums a
// run of at most (16384 / BIN)^2 / WORKGROUP consecutive bins, then the workgroup scans the
// runs. When the lists would not fit the entry buffer (frame.bin_capacity words) the
// header's BIN_OVERFLOW is set and no job runs: the host reads the total, grows the buffer
// and renders the frame again.
// gpu only: binning bookkeeping.
@compute @workgroup_size(256)
fn bin_scan(@builtin(local_invocation_index) lane: u32) {
    let n = frame.bins_x * frame.bins_y;
    let per = (n + WORKGROUP - 1u) / WORKGROUP;
    let first = min(lane * per, n);
    let last = min(first + per, n);
    let counts = bin_array(0u);
    let flags = bin_array(5u);
    var e = 0u;
    var pj = 0u;
    var sj = 0u;
    var busy = 0u;
    var plain = 0u;
    for (var b = first; b < last; b++) {
        let c = atomicLoad(&bin_state[counts + b]);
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
    let all_busy = scan_busy[WORKGROUP - 1u];
    let all_plain = scan_plain[WORKGROUP - 1u];
    // This run's exclusive starts, then each bin's.
    var offset = scan_entries[lane] - e;
    var plain_job = scan_plain_jobs[lane] - pj;
    var shared_job = scan_shared_jobs[lane] - sj;
    // The bins with entries, in bin order: the ones the shade pass visits; the others from
    // the end of the list backwards (b - listed of them come before bin b).
    var listed = scan_busy[lane] - busy;
    // Class list positions: the plain bins from 0, the shared ones after all the plain ones
    // (listed - plain_at of them come before this run's next bin).
    var plain_at = scan_plain[lane] - plain;
    for (var b = first; b < last; b++) {
        let c = atomicLoad(&bin_state[counts + b]);
        let jobs = (c + BIN_CHUNK - 1u) / BIN_CHUNK;
        atomicStore(&bin_state[bin_array(1u) + b], offset);
        if c > 0u {
            atomicStore(&bin_state[bin_array(4u) + listed], b);
            var at = all_plain + listed - plain_at;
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
        } else {
            atomicStore(&bin_state[bin_array(4u) + n - 1u - (b - listed)], b);
        }
        offset += c;
    }
    if lane == WORKGROUP - 1u {
        let total = scan_entries[lane];
        var plain_jobs = scan_plain_jobs[lane];
        var shared_jobs = scan_shared_jobs[lane];
        atomicStore(&bin_state[BIN_TOTAL], total);
        if total > frame.bin_capacity {
            atomicStore(&bin_state[BIN_OVERFLOW], 1u);
            plain_jobs = 0u;
            shared_jobs = 0u;
        }
        atomicStore(&bin_state[BIN_JOBS], plain_jobs + shared_jobs);
        atomicStore(&bin_state[BIN_PLAIN_BINS], all_plain);
        atomicStore(&bin_state[BIN_PLAIN_JOBS], plain_jobs);
        atomicStore(&bin_state[BIN_SHARED_BINS], all_busy - all_plain);
        atomicStore(&bin_state[BIN_SHARED_JOBS], shared_jobs);
        job_dispatch(0u, plain_jobs);
        job_dispatch(24u, shared_jobs);
        // The shade pass: a row of PIXEL_TILE-square workgroups per bin (shade_tiles in
        // src/raster/wgsl.rs: one sample per invocation in peeled frames, else one pixel of
        // ssaa^2 samples, ssaa a power of two), over the listed bins (every bin when
        // frame.shade_all_bins is set); the variant that redoes the clip only when a
        // triangle was clipped. shade_background takes the unlisted bins' rows.
        let sx = SHADE_TILES_PER_BIN >> select(2u * countTrailingZeros(frame.ssaa), 0u, frame.peel != 0u);
        let sy = select(all_busy, frame.bins_x * frame.bins_y, frame.shade_all_bins != 0u);
        let clipped = atomicLoad(&bin_state[BIN_CLIPPED]) != 0u;
        bin_dispatch[4] = select(sx, 0u, clipped);
        bin_dispatch[5] = sy;
        bin_dispatch[6] = 1u;
        bin_dispatch[7] = 0u;
        bin_dispatch[8] = select(0u, sx, clipped);
        bin_dispatch[9] = sy;
        bin_dispatch[10] = 1u;
        bin_dispatch[11] = 0u;
        bin_dispatch[20] = sx;
        bin_dispatch[21] = select(n - all_busy, 0u, frame.shade_all_bins != 0u);
        bin_dispatch[22] = 1u;
        bin_dispatch[23] = 0u;
    }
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
