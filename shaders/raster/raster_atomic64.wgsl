// The visibility pass with one 64-bit atomicMin per covered sample.
// Prepended with the generated preamble and common.wgsl. Needs SHADER_INT64 and SHADER_INT64_ATOMIC_MIN_MAX
// (the key's result is not read back in the shader, as that feature requires).

@group(0) @binding(5) var<storage, read_write> visibility: array<atomic<u64>>;

// The spec's visibility pass: the minimum key per covered sample.
// mirrors: rules::raster_triangle, rules::visibility_key
@compute @workgroup_size(256)
fn raster_key(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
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
                    let depth = depth_at(s, w);
                    let sample = u32(j) * frame.sample_width + u32(i);
                    if above_lower(sample, depth, job.tri) {
                        atomicMin(&visibility[sample], (u64(depth) << 32u) | u64(job.tri));
                    }
                }
            }
        }
    }
}

// One sample of the binned raster: coverage, the integer depth and the key's atomicMin (the
// per-sample test of raster_key, kept in one place).
// mirrors: rules::raster_triangle, rules::visibility_key
fn key_sample(s: Setup, tri: u32, i: i32, j: i32) {
    let w = weights_at(s, u32(i), u32(j));
    if w.covered {
        let depth = depth_at(s, w);
        let sample = u32(j) * frame.sample_width + u32(i);
        // Depth peeling: only keys at or above the sample's layer bound.
        if above_lower(sample, depth, tri) {
            atomicMin(&visibility[sample], (u64(depth) << 32u) | u64(tri));
        }
    }
}

// The binned raster of the plain class (common.wgsl): one workgroup per job of one bin none
// of whose entries has more than BIN_SHARED_AREA samples of its box in the bin; each
// invocation takes entries lane, lane + WORKGROUP, ... (at most BIN_CHUNK / WORKGROUP of
// them) and visits each one's sample box within the bin. No workgroup memory, no barrier.
// (The minimum key does not depend on the order.)
// mirrors: rules::raster_triangle, rules::visibility_key
@compute @workgroup_size(256)
fn bin_raster_key_plain(
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) groups: vec3<u32>,
    @builtin(local_invocation_index) lane: u32,
) {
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
                key_sample(s, slot >> 1u, i, j);
            }
        }
    }
}

// The binned raster of the shared class (bins with an entry whose box in the bin has more
// than BIN_SHARED_AREA samples): as bin_raster_key_plain, but an invocation leaves an entry
// with such a box to the whole workgroup, which after a barrier visits each such box one
// sample per invocation in every PIXEL_TILE-square cell.
// mirrors: rules::raster_triangle, rules::visibility_key
@compute @workgroup_size(256)
fn bin_raster_key(
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) groups: vec3<u32>,
    @builtin(local_invocation_index) lane: u32,
) {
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
                    key_sample(s, slot >> 1u, i, j);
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
                key_sample(s, slot >> 1u, i, j);
            }
        }
    }
}
