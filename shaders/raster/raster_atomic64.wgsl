// The visibility pass with one 64-bit atomicMin per covered sample.
// Prepended with the generated preamble and common.wgsl. Needs SHADER_INT64 and SHADER_INT64_ATOMIC_MIN_MAX
// (the key's result is not read back in the shader, as that feature requires).

@group(0) @binding(5) var<storage, read_write> visibility: array<atomic<u64>>;

// The spec's visibility pass: the minimum key per covered sample.
// mirrors: rules::raster_triangle, rules::visibility_key
@compute @workgroup_size(256)
fn raster_key(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let tri = linear_index(gid, groups);
    if tri >= frame.triangle_count {
        return;
    }
    let s = setup_triangle(tri, items[item_of(tri)]);
    if !s.keep {
        return;
    }
    // One RASTER_TILE-square tile of the box per invocation (dispatch z is the tile).
    let bb = tile_box(sample_box(s), gid.z);
    if bb.x > bb.z || bb.y > bb.w {
        return;
    }
    for (var j = bb.y; j <= bb.w; j++) {
        for (var i = bb.x; i <= bb.z; i++) {
            let w = weights_at(s, u32(i), u32(j));
            if w.covered {
                let sample = u32(j) * frame.sample_width + u32(i);
                let key = (u64(depth_at(s, w)) << 32u) | u64(tri);
                atomicMin(&visibility[sample], key);
            }
        }
    }
}
