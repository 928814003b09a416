// Shading per sample and the box downsample + sRGB encode per output pixel.
// Prepended with the generated preamble and common.wgsl. The f32 expressions follow docs/render-spec.md term by
// term and in glam's evaluation order (dot = (x x + y y) + z z, normalize = v / |v|),
// so the CPU and GPU results differ only where the hardware rounds differently.

// The key per sample as (low word = triangle id, high word = depth).
@group(0) @binding(5) var<storage, read> visibility: array<vec2<u32>>;
// Vertex attributes as f32: UVs (2 per vertex) and colours (4 per vertex) per item.
@group(0) @binding(6) var<storage, read> attributes: array<f32>;
// Lookup tables then texels: [0, 256) sRGB decode (f32 bits), [256, 4352) sRGB encode,
// then every texture's RGBA8 texels, one u32 each.
@group(0) @binding(7) var<storage, read> texels: array<u32>;
// Per output pixel: RGBA8 packed little-endian (R in the low byte).
@group(0) @binding(9) var<storage, read_write> pixels: array<u32>;
// Depth peeling: each sample's compositing so far, premultiplied colour and transmittance.
@group(0) @binding(12) var<storage, read_write> accum: array<vec4<f32>>;

// The shading features of the frame's items (the SHADE_* bits, src/raster/wgsl.rs), set per
// pipeline: the code of a feature no item uses is compiled out, since llvmpipe runs both
// sides of every branch. All bits: the general shader.
override SHADE_FEATURES: u32 = 0xffffffffu;

// Whether this pipeline was built with shading feature `bit`.
// gpu only: pipeline specialisation (the CPU branches per sample).
fn has_feature(bit: u32) -> bool {
    return (SHADE_FEATURES & bit) != 0u;
}

// The f32 dot product in glam's order.
// mirrors: shade::normalize_or_zero
fn dot3(a: vec3<f32>, b: vec3<f32>) -> f32 {
    return a.x * b.x + a.y * b.y + a.z * b.z;
}

// The spec's normalize: 0 for a zero-length or non-finite vector (NaN fails both tests).
// mirrors: shade::normalize_or_zero
fn normalize3(v: vec3<f32>) -> vec3<f32> {
    let len = sqrt(dot3(v, v));
    if len > 0.0 && len <= 3.40282347e38 {
        return v / len;
    }
    return vec3<f32>(0.0, 0.0, 0.0);
}

// glam's cross product, term by term.
// mirrors: shade::face_normal
fn cross3(a: vec3<f32>, b: vec3<f32>) -> vec3<f32> {
    return vec3<f32>(
        a.y * b.z - b.y * a.z,
        a.z * b.x - b.z * a.x,
        a.x * b.y - b.x * a.y,
    );
}

// The spec's 16-bit linear level.
// mirrors: shade::quantize
fn quantise(c: f32) -> u32 {
    // NaN maps to 0 as Rust's `as u32` does.
    if !(c > 0.0) {
        return 0u;
    }
    return u32(floor(min(c, 1.0) * LEVEL_MAX + 0.5));
}

// ((i % p) + p) % p, the remainder in [0, p), for 1 <= p <= 2^15 and any i, without an
// integer division (llvmpipe runs a vector remainder as one scalar division per lane): the
// f32 quotient estimate, clamped into i32, leaves a remainder m1 = i - q1 p of at most a few
// hundred plus p (exact: i32 arithmetic wraps, and the true m1 fits); a second estimate
// on m1, now exact in f32, leaves m2 in [-p, 2p), and one step either way ends in [0, p).
// Each f32 division may be off by a few ulps without changing that.
// mirrors: shade::wrap_index
fn remainder_of(i: i32, p: i32) -> i32 {
    let pf = f32(p);
    let q1 = i32(clamp(floor(f32(i) / pf), -2147483648.0, 2147483520.0));
    let m1 = i - q1 * p;
    let q2 = i32(floor(f32(m1) / pf));
    let m2 = m1 - q2 * p;
    let m3 = select(m2, m2 + p, m2 < 0);
    return select(m3, m3 - p, m3 >= p);
}

// Texel indices i and i + 1 (i < 2^31 - 1) wrapped into [0, n) by mode 0 repeat, 1 mirrored
// repeat, 2 clamp to edge (as `wrap_code` in src/raster/gpu.rs): the spec's wrap of each,
// with one remainder for both: m0 = ((i % p) + p) % p (p = n, or 2n mirrored), and i + 1's
// is m0 + 1 unless that reaches p. Written with selects, since llvmpipe runs both sides of
// every branch under a lane mask.
// mirrors: shade::wrap_index
fn wrap_pair(i: i32, n: i32, mode: u32) -> vec2<i32> {
    let mirrored = mode == 1u;
    let period = select(n, 2 * n, mirrored);
    let m0 = remainder_of(i, period);
    let m1 = select(m0 + 1, 0, m0 + 1 == period);
    let m = vec2<i32>(m0, m1);
    let reflected = select(vec2<i32>(2 * n - 1) - m, m, m < vec2<i32>(n));
    let repeated = select(m, reflected, vec2<bool>(mirrored));
    let clamped = clamp(vec2<i32>(i, i + 1), vec2<i32>(0), vec2<i32>(n - 1));
    return select(repeated, clamped, vec2<bool>(mode == 2u));
}

// The texel index of a floored coordinate, converted as Rust's saturating `as i32` does:
// 2^31 and above to 2147483647, below -2^31 to -2147483648, NaN to 0. Written out because
// WGSL's i32(f32) leaves NaN indeterminate and saturates to 2147483520, and the SPIR-V
// conversion naga emits is undefined out of range (llvmpipe gives -2147483648 for 2^31 and
// above and for NaN, so huge or non-finite UVs picked other texels than the CPU).
// mirrors: shade::texel_coordinate
fn texel_coordinate(x: f32) -> i32 {
    if x >= 2147483648.0 {
        return 2147483647;
    }
    if x >= -2147483648.0 {
        return i32(x);
    }
    if x < -2147483648.0 {
        return -2147483647 - 1;
    }
    // NaN fails every comparison above.
    return 0;
}

// One texture as sampled: level 0's first texel word and size, the number of levels after
// it, wrap codes, whether magnification is nearest, the minification filter code.
struct Tex {
    base: u32,
    width: u32,
    height: u32,
    levels: u32,
    wrap_u: u32,
    wrap_v: u32,
    mag_nearest: bool,
    min_filter: u32,
    // Linear bytes (b / 255) instead of sRGB through the decode table.
    linear: bool,
}

// The base colour texture of an item.
// gpu only: unpacks the item's base colour texture fields.
fn base_tex(item: Item) -> Tex {
    return Tex(item.tex_base, item.tex_width, item.tex_height, item.tex_levels, item.wrap_u,
        item.wrap_v, (item.flags & FLAG_NEAREST) != 0u, item.min_filter, false);
}

// A map's texture from its descriptor words in the texel buffer (`map_slot` in gpu.rs).
// gpu only: unpacks a staged descriptor.
fn load_tex(at: u32, linear: bool) -> Tex {
    return Tex(texels[at], texels[at + 1u], texels[at + 2u], texels[at + 3u], texels[at + 4u],
        texels[at + 5u], texels[at + 6u] != 0u, texels[at + 7u], linear);
}

// One level of a texture: its first texel word and size.
struct Level {
    base: u32,
    width: u32,
    height: u32,
}

// Level k (0 = the image) of a texture: the levels follow each other in the
// texel buffer, each max(1, w / 2) x max(1, h / 2) of the one above (k <= 14).
// mirrors: shade::TexelLevel::of
fn level_of(tex: Tex, k: u32) -> Level {
    var lv = Level(tex.base, tex.width, tex.height);
    for (var i = 0u; i < k; i++) {
        lv.base += lv.width * lv.height;
        lv.width = max(lv.width / 2u, 1u);
        lv.height = max(lv.height / 2u, 1u);
    }
    return lv;
}

// One decoded texel at wrapped indices (ix, iy).
// mirrors: shade::sample_level
fn texel(tex: Tex, lv: Level, ix: i32, iy: i32) -> vec4<f32> {
    let t = texels[lv.base + u32(iy) * lv.width + u32(ix)];
    if tex.linear {
        return vec4<f32>(
            f32(t & 0xffu) / 255.0,
            f32((t >> 8u) & 0xffu) / 255.0,
            f32((t >> 16u) & 0xffu) / 255.0,
            f32(t >> 24u) / 255.0,
        );
    }
    return vec4<f32>(
        bitcast<f32>(texels[t & 0xffu]),
        bitcast<f32>(texels[(t >> 8u) & 0xffu]),
        bitcast<f32>(texels[(t >> 16u) & 0xffu]),
        f32(t >> 24u) / 255.0,
    );
}

// Nearest or bilinear sampling of one level. The nearest texel is fetched by the same
// call as the bilinear footprint's first one (its coordinates chosen by `nearest`), so a
// sample costs four fetches, not five, on devices that run both branches.
// mirrors: shade::sample_level
fn sample_level(tex: Tex, lv: Level, uv: vec2<f32>, nearest: bool) -> vec4<f32> {
    let w = f32(lv.width);
    let h = f32(lv.height);
    let x = uv.x * w - 0.5;
    let y = uv.y * h - 0.5;
    let x0 = floor(x);
    let y0 = floor(y);
    let fx = x - x0;
    let fy = y - y0;
    // At most 2^31 - 2, so that `+ 1` cannot overflow.
    let ix = min(texel_coordinate(x0), 2147483646);
    let iy = min(texel_coordinate(y0), 2147483646);
    // The nearest texel's indices may be 2^31 - 1: then wrap_pair's i + 1 wraps around, but
    // a nearest sample reads only the first index of each pair, which does not depend on it.
    let nx = texel_coordinate(floor(uv.x * w));
    let ny = texel_coordinate(floor(uv.y * h));
    let wx = wrap_pair(select(ix, nx, nearest), i32(lv.width), tex.wrap_u);
    let wy = wrap_pair(select(iy, ny, nearest), i32(lv.height), tex.wrap_v);
    let t00 = texel(tex, lv, wx.x, wy.x);
    if nearest {
        return t00;
    }
    let t10 = texel(tex, lv, wx.y, wy.x);
    let t01 = texel(tex, lv, wx.x, wy.y);
    let t11 = texel(tex, lv, wx.y, wy.y);
    return (t00 * (1.0 - fx) + t10 * fx) * (1.0 - fy) + (t01 * (1.0 - fx) + t11 * fx) * fy;
}

// NaN by its bits (a comparison could be folded away).
// mirrors: shade::log2_approx
fn is_nan_bits(x: f32) -> bool {
    return (bitcast<u32>(x) & 0x7fffffffu) > 0x7f800000u;
}

// The spec's log2 approximation: (exponent - 127) + (mantissa - 1), NaN to 0.
// mirrors: shade::log2_approx
fn log2_approx(x: f32) -> f32 {
    if is_nan_bits(x) {
        return 0.0;
    }
    let bits = bitcast<u32>(x) & 0x7fffffffu;
    let e = i32(bits >> 23u) - 127;
    let m = bitcast<f32>((bits & 0x007fffffu) | 0x3f800000u);
    return f32(e) + (m - 1.0);
}

// The level of detail from the UV differences to the right and lower samples.
// mirrors: shade::texture_lod
fn texture_lod(dx: vec2<f32>, dy: vec2<f32>, width: u32, height: u32) -> f32 {
    let w = f32(width);
    let h = f32(height);
    let ax = dx.x * w;
    let ay = dx.y * h;
    let bx = dy.x * w;
    let by = dy.y * h;
    let rx = ax * ax + ay * ay;
    let ry = bx * bx + by * by;
    var rho2 = ry;
    if is_nan_bits(rx) || is_nan_bits(ry) {
        rho2 = bitcast<f32>(0x7fc00000u);
    } else if rx >= ry {
        rho2 = rx;
    }
    return 0.5 * log2_approx(rho2);
}

// Sampling with a level of detail: magnification, or the minification filter's levels.
// Filter codes as `min_filter_code` in src/raster/gpu.rs.
// mirrors: shade::sample_texture_lod
// The filter picks the level(s) and whether a level is sampled nearest first, so that the
// shader has one `sample_level` call, not five (every branch runs on llvmpipe).
fn sample_texture_lod(tex: Tex, uv: vec2<f32>, lod: f32) -> vec4<f32> {
    let code = tex.min_filter;
    let top = f32(tex.levels);
    // Magnification and NEAREST / LINEAR: level 0; *_MIPMAP_NEAREST: the nearest level;
    // *_MIPMAP_LINEAR: the two levels around the lod, blended by its fraction.
    var first = 0u;
    var second = 0u;
    var f = 0.0;
    var blend = false;
    // NEAREST, NEAREST_MIPMAP_NEAREST, NEAREST_MIPMAP_LINEAR filter nearest in a level.
    var nearest = code == 0u || code == 2u || code == 4u;
    if lod <= 0.0 {
        nearest = tex.mag_nearest;
    } else if code <= 1u {
        // Level 0.
    } else if code <= 3u {
        first = u32(min(floor(lod + 0.5), top));
    } else {
        let c = min(lod, top);
        let d0 = floor(c);
        f = c - d0;
        first = u32(d0);
        second = min(first + 1u, tex.levels);
        blend = true;
    }
    // The level(s) in a loop of one or two passes, not a branch: llvmpipe runs both sides
    // of a branch under a lane mask, but leaves a loop once no lane of its vector has a
    // pass left, so a vector with no blending lane (all magnified, say) samples one level.
    // The sum is the spec's s0 (1 - f) + s1 f (or s0) exactly: it starts from +0, and a
    // level's sample is +0 or above (texels and weights are) or NaN, so 0 + x is x.
    var sum = vec4<f32>(0.0, 0.0, 0.0, 0.0);
    var level = first;
    var weight = select(1.0, 1.0 - f, blend);
    let passes = select(1u, 2u, blend);
    for (var k = 0u; k < passes; k++) {
        sum = sum + sample_level(tex, level_of(tex, level), uv, nearest) * weight;
        level = second;
        weight = f;
    }
    return sum;
}

// gpu only: attribute fetch from the packed attribute buffer.
fn color_of(item: Item, v: u32) -> vec4<f32> {
    let k = item.color_base + 4u * (v - item.vertex_base);
    return vec4<f32>(attributes[k], attributes[k + 1u], attributes[k + 2u], attributes[k + 3u]);
}

// gpu only: attribute fetch from the packed attribute buffer.
fn tangent_of(item: Item, v: u32) -> vec4<f32> {
    let k = item.tangent_base + 4u * (v - item.vertex_base);
    return vec4<f32>(attributes[k], attributes[k + 1u], attributes[k + 2u], attributes[k + 3u]);
}

// The normal-mapped shading normal: Gram-Schmidt tangent, bitangent by the handedness,
// then the texel's tangent-space direction.
// mirrors: shade::perturbed_normal
fn perturbed_normal(n: vec3<f32>, t: vec4<f32>, m: vec4<f32>, scale: f32) -> vec3<f32> {
    let t3 = t.xyz;
    let tangent = normalize3(t3 - n * dot3(n, t3));
    let sign = select(1.0, -1.0, t.w < 0.0);
    let bitangent = cross3(n, tangent) * sign;
    let x = (m.x * 2.0 - 1.0) * scale;
    let y = (m.y * 2.0 - 1.0) * scale;
    let z = m.z * 2.0 - 1.0;
    return normalize3((tangent * x + bitangent * y) + n * z);
}

// The sky/ground environment in direction d.
// mirrors: shade::environment
fn environment(d: vec3<f32>) -> vec3<f32> {
    let t = 0.5 * d.y + 0.5;
    let sky = frame.pbr_sky.xyz;
    let ground = frame.pbr_ground.xyz;
    return ground + (sky - ground) * t;
}

// (1 - x)^5 by multiplications.
// mirrors: shade::one_minus_pow5
fn one_minus_pow5(x: f32) -> f32 {
    let y = 1.0 - x;
    let y2 = y * y;
    return (y2 * y2) * y;
}

// One directional light of the glTF BRDF.
// mirrors: shade::pbr_light
fn pbr_light(n: vec3<f32>, v: vec3<f32>, l: vec3<f32>, irradiance: f32, c_diff: vec3<f32>, f0: vec3<f32>, a2: f32) -> vec3<f32> {
    let n_dot_l = dot3(n, l);
    if n_dot_l <= 0.0 {
        return vec3<f32>(0.0, 0.0, 0.0);
    }
    let n_dot_v = max(dot3(n, v), 0.0);
    let h = normalize3(l + v);
    let n_dot_h = max(dot3(n, h), 0.0);
    let v_dot_h = max(dot3(v, h), 0.0);
    let fresnel = f0 + (vec3<f32>(1.0, 1.0, 1.0) - f0) * one_minus_pow5(v_dot_h);
    let x = n_dot_h * n_dot_h;
    let d = (1.0 - x) + a2 * x;
    let distribution = (a2 * frame.pbr_constants.x) / (d * d);
    let gv = (n_dot_l * n_dot_l) * (1.0 - a2) + a2;
    let gl = (n_dot_v * n_dot_v) * (1.0 - a2) + a2;
    let visibility = 0.5 / (n_dot_l * sqrt(gl) + n_dot_v * sqrt(gv));
    let specular = fresnel * (distribution * visibility);
    let diffuse = (vec3<f32>(1.0, 1.0, 1.0) - fresnel) * (c_diff * frame.pbr_constants.x);
    return (diffuse + specular) * (irradiance * n_dot_l);
}

// The PBR rule (emission not included).
// mirrors: shade::pbr_colour
fn pbr_colour(n: vec3<f32>, v: vec3<f32>, base: vec3<f32>, metallic_in: f32, roughness_in: f32, occlusion: f32) -> vec3<f32> {
    let metallic = clamp(metallic_in, 0.0, 1.0);
    let roughness = clamp(roughness_in, 0.0, 1.0);
    let a = roughness * roughness;
    let a2 = a * a;
    let c_diff = base * (1.0 - metallic);
    let f0 = vec3<f32>(frame.pbr_constants.w * (1.0 - metallic)) + base * metallic;
    let n_dot_v = max(dot3(n, v), 0.0);
    let r = n * (2.0 * n_dot_v) - v;
    let gloss = max(vec3<f32>(1.0 - roughness), f0);
    let f_env = f0 + (gloss - f0) * one_minus_pow5(n_dot_v);
    let env_diffuse = environment(n) * c_diff;
    let env_specular = environment(r) * f_env;
    let key = pbr_light(n, v, frame.light1.xyz, frame.pbr_constants.y, c_diff, f0, a2);
    let fill = pbr_light(n, v, frame.light2.xyz, frame.pbr_constants.z, c_diff, f0, a2);
    return (((env_diffuse + key) + env_specular) + fill) * clamp(occlusion, 0.0, 1.0);
}

// A UV of the set staged at attribute word `base`.
// gpu only: attribute fetch from the packed attribute buffer.
fn uv_from(item: Item, base: u32, v: u32) -> vec2<f32> {
    let k = base + 2u * (v - item.vertex_base);
    return vec2<f32>(attributes[k], attributes[k + 1u]);
}

// The interpolated texture coordinate (the attributes hold the transformed vertex UVs).
// gpu only: attribute interpolation of the staged (already transformed) UVs.
fn uv_at(item: Item, base: u32, s: Setup, bp: vec3<f32>) -> vec2<f32> {
    return uv_from(item, base, s.i0) * bp.x + uv_from(item, base, s.i1) * bp.y
        + uv_from(item, base, s.i2) * bp.z;
}

// A texture's value at the sample: the UVs at the sample and at its right and lower
// neighbours (`SampleWeights`) give the level of detail.
// mirrors: cpu::shade_triangle_sample
fn texture_at(item: Item, tex: Tex, base: u32, s: Setup, w: SampleWeights) -> vec4<f32> {
    let uv = uv_at(item, base, s, vec3<f32>(w.bp0, w.bp1, w.bp2));
    let ux = uv_at(item, base, s, w.right);
    let uy = uv_at(item, base, s, w.below);
    let lod = texture_lod(ux - uv, uy - uv, tex.width, tex.height);
    return sample_texture_lod(tex, uv, lod);
}

// The first sample (i, j) of the `span` x `span` block that lane `lid` of workgroup `tile`
// takes in bin `bin`: the bin's samples cut into (PIXEL_TILE span)-square tiles, row by row,
// (BIN / (PIXEL_TILE span))^2 of them (`shade_tiles`), each lane one block. span is 1 (one
// sample per lane: `shade`) or the frame's ssaa (one output pixel per lane: `shade_pixels`,
// `shade_background`), a power of two up to 4, so the tile index splits by shifts.
// gpu only: the bin -> sample mapping of the shade passes (the CPU shades by rows).
fn bin_block(bin: u32, tile: u32, lid: vec3<u32>, span: u32) -> vec2<u32> {
    // bin / bins_x exactly without an integer division: bin < 2^14 and bins_x <= 128, so
    // the f32 quotient of bin + 1/2 is within 2^-10 of the true one, whose fraction lies
    // in [1/256, 1 - 1/256].
    let by = u32(floor((f32(bin) + 0.5) / f32(frame.bins_x)));
    let bx = bin - by * frame.bins_x;
    // log2 of the tiles per row of a bin.
    let row_shift = countTrailingZeros(u32(BIN)) - countTrailingZeros(PIXEL_TILE * span);
    let tx = tile & ((1u << row_shift) - 1u);
    let ty = tile >> row_shift;
    return vec2<u32>(
        bx * u32(BIN) + (tx * PIXEL_TILE + lid.x) * span,
        by * u32(BIN) + (ty * PIXEL_TILE + lid.y) * span,
    );
}

// The bin that row `row` of a shade dispatch covers: bin `row` (frame.shade_all_bins: a
// tiled frame), or the row-th bin of bin_array(4): those with entries (bin_scan), in a
// further layer of a binned depth-peeled frame those taking part in it (peel_gate_args).
// gpu only: the binned shade pass's dispatch over occupied bins (the CPU shades by rows).
fn shaded_bin(row: u32) -> u32 {
    if frame.shade_all_bins != 0u {
        return row;
    }
    return atomicLoad(&bin_state[bin_array(4u) + row]);
}

// Shading and resolve of one output pixel of a one-layer frame: its ssaa x ssaa samples'
// keys read into a mask of the covered ones, each covered sample shaded in turn (levels of
// the quantised colour, alpha level 65535) and each empty one counted as the background's
// levels (alpha level 0), the sums resolved (`resolve`) into the RGBA8 pixel, with no
// per-sample colour buffer in between. The covered samples are visited by a loop over the
// mask, not a branch per sample: llvmpipe runs both sides of a branch under a lane mask,
// but leaves a loop once no lane of its vector has a pass left, so a vector of background
// pixels shades nothing and one of pixels with one covered sample each shades once (the
// sums are integers, so the order does not matter). One invocation per pixel in
// PIXEL_TILE-square workgroups, a row of `shade_tiles(ssaa)` workgroups per bin: row y
// covers `shaded_bin(y)`. The pixels of an unlisted bin are all background (no raster job
// wrote its keys): `shade_background` writes them. (llvmpipe runs both sides of every
// branch, so only a dispatch can skip them.) Pipelines are built per SHADE_FEATURES set;
// SHADE_TRANSPARENT picks the resolve rule.
// mirrors: cpu::shade_triangle_sample, shade::light_intensity, shade::quantize, shade::resolve_pixel, shade::resolve_pixel_alpha
@compute @workgroup_size(PIXEL_TILE, PIXEL_TILE)
fn shade_pixels(@builtin(workgroup_id) wid: vec3<u32>, @builtin(local_invocation_id) lid: vec3<u32>) {
    let ssaa = frame.ssaa;
    let first = bin_block(shaded_bin(wid.y), wid.x, lid, ssaa);
    if first.x >= frame.sample_width || first.y >= frame.sample_height {
        return;
    }
    let shift = countTrailingZeros(ssaa);
    // Bit sy ssaa + sx: sample (first.x + sx, first.y + sy) has a key (ssaa^2 <= 16 bits).
    var covered = 0u;
    for (var sy = 0u; sy < ssaa; sy++) {
        let j = first.y + sy;
        for (var sx = 0u; sx < ssaa; sx++) {
            let i = first.x + sx;
            if visibility[j * frame.sample_width + i].x != EMPTY {
                covered |= 1u << (sy * ssaa + sx);
            }
        }
    }
    let bg = frame.background;
    var sum = vec3<u32>(bg.x, bg.y, bg.z) * (ssaa * ssaa - countOneBits(covered));
    var alpha_sum = 0u;
    while covered != 0u {
        let k = countTrailingZeros(covered);
        covered &= covered - 1u;
        let i = first.x + (k & (ssaa - 1u));
        let j = first.y + (k >> shift);
        let rgba = shade_sample(visibility[j * frame.sample_width + i].x, i, j);
        sum += vec3<u32>(quantise(rgba.x), quantise(rgba.y), quantise(rgba.z));
        alpha_sum += 0xffffu;
    }
    let pixel = (first.y >> shift) * frame.width + (first.x >> shift);
    pixels[pixel] = resolve(sum, alpha_sum, has_feature(SHADE_TRANSPARENT));
}

// Shading of one sample of a depth-peeled frame (frames with MASK or BLEND materials): one
// peeled layer composited into `accum` (`composite_layer`); after the last layer
// `downsample` resolves the samples' levels per pixel. One invocation per sample in
// PIXEL_TILE-square workgroups, a row of `shade_tiles(1)` workgroups per bin (tiled, every
// bin; binned, the bins with entries in the first layer and in a further one those in
// which the layer before left a sample open).
// mirrors: cpu::shade_triangle_sample, shade::light_intensity
@compute @workgroup_size(PIXEL_TILE, PIXEL_TILE)
fn shade(@builtin(workgroup_id) wid: vec3<u32>, @builtin(local_invocation_id) lid: vec3<u32>) {
    let bin = shaded_bin(wid.y);
    let at = bin_block(bin, wid.x, lid, 1u);
    let i = at.x;
    let j = at.y;
    if i >= frame.sample_width || j >= frame.sample_height {
        return;
    }
    let sample = j * frame.sample_width + i;
    composite_layer(sample, i, j, bin, visibility[sample]);
}

// The front-to-back compositing of one peeled layer of a sample (key: its least key at or
// above the sample's bound): the layer's surface class by the item's alpha mode, the "over"
// step in the spec's operation order, and the bound of the next layer.
// mirrors: shade::surface, shade::Composite::add
fn composite_layer(sample: u32, i: u32, j: u32, bin: u32, key: vec2<u32>) {
    let bound = lower[sample];
    if bound.x == EMPTY && bound.y == EMPTY {
        return;
    }
    // Layer 1 (bound 0) starts from nothing; later layers from what accum holds.
    var c = vec3<f32>(0.0, 0.0, 0.0);
    var t = 1.0;
    if bound.x != 0u || bound.y != 0u {
        let a = accum[sample];
        c = a.xyz;
        t = a.w;
    }
    var closed = true;
    // The layer's surface (if the sample has one) in a loop of zero or one passes, not a
    // branch: llvmpipe runs both sides of a branch under a lane mask, but leaves a loop
    // once no lane of its vector has a pass left, so a vector of samples with no surface in
    // this layer (background, or closed by an earlier layer) shades nothing.
    let passes = select(0u, 1u, key.x != EMPTY);
    for (var k = 0u; k < passes; k++) {
        let rgba = shade_sample(key.x, i, j);
        let item = items[item_of(key.x)];
        if (item.flags & FLAG_BLEND) != 0u {
            let alpha = clamp(rgba.w, 0.0, 1.0);
            c = c + rgba.xyz * (t * alpha);
            t = t * (1.0 - alpha);
            closed = t == 0.0;
        } else if (item.flags & FLAG_MASK) != 0u && rgba.w < item.alpha_cutoff {
            closed = false;
        } else {
            c = c + rgba.xyz * t;
            t = 0.0;
        }
    }
    accum[sample] = vec4<f32>(c, t);
    if closed {
        lower[sample] = vec2<u32>(EMPTY, EMPTY);
    } else {
        // key + 1 as a u64 (the low word is a triangle id, below u32::MAX).
        lower[sample] = vec2<u32>(key.x + 1u, key.y + select(0u, 1u, key.x == EMPTY));
        // The next layer runs in this bin (binned frames, see peel_gate_args).
        bin_left_open(bin);
    }
}

// The levels (red, green, blue, alpha) of a peeled sample once its layers are composited,
// counting it into `unresolved` when it is still open.
// mirrors: shade::Composite::levels
fn peeled_levels(sample: u32) -> vec4<u32> {
    let bound = lower[sample];
    var c = vec3<f32>(0.0, 0.0, 0.0);
    var t = 1.0;
    if bound.x != 0u || bound.y != 0u {
        let a = accum[sample];
        c = a.xyz;
        t = a.w;
    }
    // Open: a bound other than u64::MAX. A bound still 0 after every layer is a sample the
    // shade pass never visited, in a bin without entries of a binned frame (composite_layer
    // leaves every sample it visits closed or with a bound of key + 1 > 0): it has no
    // surface, so it is closed, and its colour is the background's (c = 0, t = 1), what a
    // visit would have composited.
    let never_shaded = bound.x == 0u && bound.y == 0u;
    if (bound.x != EMPTY || bound.y != EMPTY) && !never_shaded {
        atomicAdd(&unresolved[0], 1u);
    }
    var rgb = c;
    var alpha = 0xffffu;
    if frame.transparent == 0u {
        rgb = c + frame.background_linear.xyz * t;
    } else {
        alpha = quantise(1.0 - t);
    }
    return vec4<u32>(quantise(rgb.x), quantise(rgb.y), quantise(rgb.z), alpha);
}

// The shaded linear colour (not clamped) and alpha `base.a` of sample (i, j) of
// triangle `tri`.
// mirrors: cpu::shade_triangle_sample
fn shade_sample(tri: u32, i: u32, j: u32) -> vec4<f32> {
    let item = items[item_of(tri)];
    // Original vertex indices, facing and perspective-correct barycentrics (common.wgsl,
    // with the near-plane clip), and the piece that shades the sample.
    // With no triangle clipped in the frame, the setup bin_setup stored (SHADE_CLIP unset).
    var weights: SampleWeights;
    if has_feature(SHADE_CLIP) {
        weights = sample_weights(tri, item, i, j);
    } else {
        weights = stored_sample_weights(tri, i, j);
    }
    let s = weights.s;
    let bp0 = weights.bp0;
    let bp1 = weights.bp1;
    let bp2 = weights.bp2;

    let v0 = vertices[s.i0];
    let v1 = vertices[s.i1];
    let v2 = vertices[s.i2];
    var n: vec3<f32>;
    if !has_feature(SHADE_FACE_NORMAL) || (item.flags & FLAG_NORMALS) != 0u {
        n = normalize3(v0.normal.xyz * bp0 + v1.normal.xyz * bp1 + v2.normal.xyz * bp2);
    } else {
        n = normalize3(cross3(v1.position.xyz - v0.position.xyz, v2.position.xyz - v0.position.xyz));
        if (item.flags & FLAG_FLIP_WINDING) != 0u {
            n = -n;
        }
    }
    // The normal texture (staged only with normals and tangents).
    if has_feature(SHADE_NORMAL_MAP) && item.normal_tex != 0u && item.normal_uv != 0xffffffffu {
        let m = texture_at(item, load_tex(item.normal_tex, true), item.normal_uv, s, weights);
        let t = tangent_of(item, s.i0) * bp0 + tangent_of(item, s.i1) * bp1
            + tangent_of(item, s.i2) * bp2;
        n = perturbed_normal(n, t, m, item.emissive.w);
    }
    if !s.front {
        n = -n;
    }
    let light = AMBIENT + KEY_WEIGHT * max(dot3(n, frame.light1.xyz), 0.0)
        + FILL_WEIGHT * max(dot3(n, frame.light2.xyz), 0.0);

    var base = item.factor;
    // Without the texture's TEXCOORD set the texture term is 1.
    if has_feature(SHADE_BASE_TEXTURE)
        && (item.flags & (FLAG_TEXTURE | FLAG_UVS)) == (FLAG_TEXTURE | FLAG_UVS) {
        base = base * texture_at(item, base_tex(item), item.uv_base, s, weights);
    }
    if has_feature(SHADE_COLORS) && (item.flags & FLAG_COLORS) != 0u {
        base = base * (color_of(item, s.i0) * bp0 + color_of(item, s.i1) * bp1
            + color_of(item, s.i2) * bp2);
    }
    var emissive = item.emissive.xyz;
    if has_feature(SHADE_EMISSIVE_MAP) && item.emissive_tex != 0u && item.emissive_uv != 0xffffffffu {
        emissive = emissive * texture_at(item, load_tex(item.emissive_tex, false), item.emissive_uv, s, weights).xyz;
    }
    var rgb = base.xyz * light + emissive;
    // KHR_materials_unlit (or unlit shading): the base colour is the colour.
    if item.pbr.w != 0.0 || frame.shading == 2u {
        rgb = base.xyz;
    } else if frame.shading == 3u {
        rgb = n * 0.5 + vec3<f32>(0.5, 0.5, 0.5);
    } else if has_feature(SHADE_PBR) && frame.shading == 1u {
        var metallic = item.pbr.x;
        var roughness = item.pbr.y;
        if has_feature(SHADE_METAL_ROUGH_MAP) && item.metal_rough_tex != 0u
            && item.metal_rough_uv != 0xffffffffu {
            let t = texture_at(item, load_tex(item.metal_rough_tex, true), item.metal_rough_uv, s, weights);
            metallic = metallic * t.z;
            roughness = roughness * t.y;
        }
        var occlusion = 1.0;
        if has_feature(SHADE_OCCLUSION_MAP) && item.occlusion_tex != 0u
            && item.occlusion_uv != 0xffffffffu {
            let t = texture_at(item, load_tex(item.occlusion_tex, true), item.occlusion_uv, s, weights);
            occlusion = 1.0 + item.pbr.z * (t.x - 1.0);
        }
        rgb = pbr_colour(n, frame.viewer.xyz, base.xyz, metallic, roughness, occlusion) + emissive;
    }
    return vec4<f32>(rgb, base.w);
}

// The background pixels of the bins `bin_scan` listed as having no entries (from the end
// of its list, a row of `shade_tiles(ssaa)` PIXEL_TILE-square workgroups per bin, one
// invocation per pixel): the pixel `shade_pixels` resolves from ssaa^2 background samples,
// written without reading their keys, since no raster job wrote any key of such a bin.
// mirrors: shade::resolve_pixel, shade::resolve_pixel_alpha
@compute @workgroup_size(PIXEL_TILE, PIXEL_TILE)
fn shade_background(@builtin(workgroup_id) wid: vec3<u32>, @builtin(local_invocation_id) lid: vec3<u32>) {
    let bin = atomicLoad(&bin_state[bin_array(4u) + frame.bins_x * frame.bins_y - 1u - wid.y]);
    let ssaa = frame.ssaa;
    let first = bin_block(bin, wid.x, lid, ssaa);
    if first.x >= frame.sample_width || first.y >= frame.sample_height {
        return;
    }
    let n = ssaa * ssaa;
    let bg = frame.background;
    let shift = countTrailingZeros(ssaa);
    let pixel = (first.y >> shift) * frame.width + (first.x >> shift);
    pixels[pixel] = resolve(n * bg.xyz, 0u, RESOLVE_TRANSPARENT);
}

// Whether this pipeline resolves over a transparent background (frame.transparent set), for
// `downsample` and `shade_background` (`shade_pixels` takes it from SHADE_TRANSPARENT): the
// opaque variant leaves out the u64 divisions of the transparent rule, which llvmpipe would
// otherwise run for every pixel (both sides of every branch).
override RESOLVE_TRANSPARENT: bool = true;

// The resolve rule of one output pixel from its n = ssaa^2 samples' level sums: `sum` of
// the colour levels (premultiplied over a transparent background, where a background sample
// has zeros) and `alpha_sum` of the alpha levels (65535 covered-opaque, 0 background), then
// the sRGB encode; the RGBA8 pixel packed little-endian. n is 1, 4 or 16 (validate_frame),
// so the opaque rule's division by n is exactly a shift by 2 log2(ssaa).
// mirrors: shade::resolve_pixel, shade::resolve_pixel_alpha
fn resolve(sum: vec3<u32>, alpha_sum: u32, transparent: bool) -> u32 {
    let ssaa = frame.ssaa;
    let n = ssaa * ssaa;
    var avg = vec3<u32>(0u, 0u, 0u);
    var alpha = 255u;
    if !transparent {
        // (sum + n / 2) / n for n = 2^shift.
        let shift = 2u * countTrailingZeros(ssaa);
        avg = (sum + vec3<u32>(n / 2u)) >> vec3<u32>(shift);
    } else {
        let full = 65535lu;
        let a = u64(alpha_sum);
        if alpha_sum > 0u {
            avg = vec3<u32>(
                u32(min((u64(sum.x) * full + a / 2lu) / a, full)),
                u32(min((u64(sum.y) * full + a / 2lu) / a, full)),
                u32(min((u64(sum.z) * full + a / 2lu) / a, full)),
            );
        }
        let whole = u64(n) * full;
        alpha = u32((a * 255lu + whole / 2lu) / whole);
    }
    let r = texels[ENCODE_BASE + (avg.x >> 4u)];
    let g = texels[ENCODE_BASE + (avg.y >> 4u)];
    let b = texels[ENCODE_BASE + (avg.z >> 4u)];
    return r | (g << 8u) | (b << 16u) | (alpha << 24u);
}

// The box downsample and sRGB encode of one output pixel of a depth-peeled frame once its
// layers are composited: each of its samples' levels (peeled_levels, which counts the
// samples left open), summed and resolved, one invocation per pixel over a 2D dispatch of
// PIXEL_TILE-square workgroups (no index division). The sums are integers, so the order of
// the samples does not matter.
// mirrors: shade::Composite::levels, shade::resolve_pixel, shade::resolve_pixel_alpha
@compute @workgroup_size(PIXEL_TILE, PIXEL_TILE)
fn downsample(@builtin(global_invocation_id) gid: vec3<u32>) {
    let px = gid.x;
    let py = gid.y;
    if px >= frame.width || py >= frame.height {
        return;
    }
    let ssaa = frame.ssaa;
    var sum = vec3<u32>(0u, 0u, 0u);
    var alpha_sum = 0u;
    let first = py * ssaa * frame.sample_width + px * ssaa;
    for (var sy = 0u; sy < ssaa; sy++) {
        let row = first + sy * frame.sample_width;
        for (var sx = 0u; sx < ssaa; sx++) {
            let levels = peeled_levels(row + sx);
            sum += levels.xyz;
            alpha_sum += levels.w;
        }
    }
    pixels[py * frame.width + px] = resolve(sum, alpha_sum, RESOLVE_TRANSPARENT);
}
