// Morph targets, linear blend skinning and two-phase dual-quaternion skinning, one
// invocation per vertex. This repeats src/skin/cpu.rs formula for formula and in the same
// operation order (see the rules in src/skin/mod.rs), so the two agree to f32 rounding.
// The structs (Params, InVertex, Influence, PaletteEntry, SkinnedVertex) and constants are
// generated from src/skin/gpu.rs and prepended; each function names the CPU function it
// mirrors, as the table in src/skin/gpu.rs does.

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<storage, read> vertices: array<InVertex>;
@group(0) @binding(2) var<storage, read> influences: array<Influence>;
// Per target, per vertex: position delta then normal delta.
@group(0) @binding(3) var<storage, read> deltas: array<vec4<f32>>;
@group(0) @binding(4) var<storage, read> morph_weights: array<f32>;
@group(0) @binding(5) var<storage, read> palette: array<PaletteEntry>;
@group(0) @binding(6) var<storage, read_write> out_vertices: array<SkinnedVertex>;

// A blended affine transform as four columns.
struct Affine {
    c0: vec3<f32>,
    c1: vec3<f32>,
    c2: vec3<f32>,
    c3: vec3<f32>,
}

// mirrors: AffineBlend::apply_point
fn apply_point(a: Affine, p: vec3<f32>) -> vec3<f32> {
    return a.c0 * p.x + a.c1 * p.y + a.c2 * p.z + a.c3;
}

// mirrors: AffineBlend::apply_linear
fn apply_linear(a: Affine, p: vec3<f32>) -> vec3<f32> {
    return a.c0 * p.x + a.c1 * p.y + a.c2 * p.z;
}

// sign(det A) * cofactor(A) n: the inverse transpose up to a positive factor.
// mirrors: AffineBlend::cofactor_normal
fn cofactor_normal(a: Affine, n: vec3<f32>) -> vec3<f32> {
    let k0 = cross(a.c1, a.c2);
    let k1 = cross(a.c2, a.c0);
    let k2 = cross(a.c0, a.c1);
    let det = dot(a.c0, k0);
    let m = k0 * n.x + k1 * n.y + k2 * n.z;
    if det < 0.0 {
        return -m;
    }
    return m;
}

// mirrors: normalize_or_zero
fn normalize_or_zero(v: vec3<f32>) -> vec3<f32> {
    let len2 = dot(v, v);
    if len2 > 0.0 {
        return v * (1.0 / sqrt(len2));
    }
    return vec3<f32>(0.0);
}

// a . b summed strictly left to right, ((xx + yy) + zz) + ww, as dot4 in src/skin/cpu.rs:
// the builtin dot's summation order is the driver's choice (and glam's SIMD Vec4::dot pairs
// (xx + zz) + (yy + ww)), which made DQS round differently on the two paths.
// mirrors: dot4
fn dot4(a: vec4<f32>, b: vec4<f32>) -> f32 {
    return a.x * b.x + a.y * b.y + a.z * b.z + a.w * b.w;
}

// Rotates v by the unit quaternion q = (x, y, z, w): v + 2 (w t + u x t), t = u x v. The 2
// multiplies the sum once (see rotate in cpu.rs: NIR would factor a 2 out of 2a + 2b and
// regroup the additions).
// mirrors: rotate
fn rotate(q: vec4<f32>, v: vec3<f32>) -> vec3<f32> {
    let u = q.xyz;
    let t = cross(u, v);
    return v + (t * q.w + cross(u, t)) * 2.0;
}

// mirrors: AffineBlend::add_mat4
fn affine_of_matrix(m: mat4x4<f32>, w: f32, a: Affine) -> Affine {
    return Affine(a.c0 + m[0].xyz * w, a.c1 + m[1].xyz * w, a.c2 + m[2].xyz * w, a.c3 + m[3].xyz * w);
}

const ZERO_AFFINE: Affine = Affine(vec3<f32>(0.0), vec3<f32>(0.0), vec3<f32>(0.0), vec3<f32>(0.0));
const F32_MAX: f32 = 3.40282347e38;

// One vertex: morph, then LBS or two-phase DQS.
// mirrors: morph_vertex, skin_vertex
@compute @workgroup_size(64)
fn skin_main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let v = gid.x;
    if v >= params.vertex_count {
        return;
    }
    let has_normals = params.has_normals != 0u;

    // Morph targets, in target order, skipping zero weights.
    var p = vertices[v].position.xyz;
    var n = vec3<f32>(0.0);
    if has_normals {
        n = vertices[v].normal.xyz;
    }
    for (var t = 0u; t < params.target_count; t++) {
        let w = morph_weights[params.weight_offset + t];
        if w == 0.0 {
            continue;
        }
        let base = (t * params.vertex_count + v) * 2u;
        p = p + deltas[base].xyz * w;
        if has_normals {
            n = n + deltas[base + 1u].xyz * w;
        }
    }

    var out_p: vec3<f32>;
    var out_n: vec3<f32>;
    if params.skinned == 0u {
        let a = affine_of_matrix(palette[params.palette_offset].matrix, 1.0, ZERO_AFFINE);
        out_p = apply_point(a, p);
        out_n = normalize_or_zero(cofactor_normal(a, n));
    } else {
        let inf = influences[v];
        var js: array<u32, 8>;
        var ws: array<f32, 8>;
        for (var k = 0u; k < 4u; k++) {
            let packed = inf.joints[k];
            js[2u * k] = packed & 0xffffu;
            js[2u * k + 1u] = packed >> 16u;
            ws[k] = inf.w0[k];
            ws[k + 4u] = inf.w1[k];
        }
        var total = 0.0;
        var pivot = 8u;
        for (var k = 0u; k < params.influence_count; k++) {
            let w = ws[k];
            if w != 0.0 {
                total += w;
                if pivot == 8u || w > ws[pivot] {
                    pivot = k;
                }
            }
        }
        if !(total > 0.0 && total <= F32_MAX) {
            // Unweighted vertex: stays at its morphed bind position.
            out_p = p;
            out_n = normalize_or_zero(n);
        } else {
            let inv_total = 1.0 / total;
            let base = params.palette_offset;
            if params.method == METHOD_LBS {
                var a = ZERO_AFFINE;
                for (var k = 0u; k < params.influence_count; k++) {
                    let w = ws[k];
                    if w != 0.0 {
                        a = affine_of_matrix(palette[base + js[k]].matrix, w * inv_total, a);
                    }
                }
                out_p = apply_point(a, p);
                out_n = normalize_or_zero(cofactor_normal(a, n));
            } else {
                let pivot_real = palette[base + js[pivot]].real;
                var a = ZERO_AFFINE;
                var real = vec4<f32>(0.0);
                var dual = vec4<f32>(0.0);
                for (var k = 0u; k < params.influence_count; k++) {
                    let w = ws[k];
                    if w == 0.0 {
                        continue;
                    }
                    let e = palette[base + js[k]];
                    let wn = w * inv_total;
                    a.c0 = a.c0 + e.s0.xyz * wn;
                    a.c1 = a.c1 + e.s1.xyz * wn;
                    a.c2 = a.c2 + e.s2.xyz * wn;
                    var s = wn;
                    if dot4(pivot_real, e.real) < 0.0 {
                        s = -wn;
                    }
                    real = real + e.real * s;
                    dual = dual + e.dual * s;
                }
                // Phase 1: scale and shear, linearly blended.
                let ps = apply_linear(a, p);
                let ns = cofactor_normal(a, n);
                // Phase 2: the blended rigid motion, normalised (|r| = 1, r.d = 0).
                let len = sqrt(dot4(real, real));
                if !(len > 0.0) {
                    out_p = ps;
                    out_n = normalize_or_zero(ns);
                } else {
                    let inv_len = 1.0 / len;
                    let r = real * inv_len;
                    let d0 = dual * inv_len;
                    let d = d0 - r * dot4(r, d0);
                    let rv = r.xyz;
                    let dv = d.xyz;
                    // Keep this order (see cpu.rs): NIR would reorder the sum if it
                    // started with two products and ended with a non-product.
                    let tr = (cross(rv, dv) + dv * r.w - rv * d.w) * 2.0;
                    out_p = rotate(r, ps) + tr;
                    out_n = normalize_or_zero(rotate(r, ns));
                }
            }
        }
    }
    out_vertices[v] = SkinnedVertex(vec4<f32>(out_p, 1.0), vec4<f32>(out_n, 0.0));
}
