//! The shaders' f32 arithmetic, run by the GPU's compiler on random inputs and compared bit
//! for bit with the CPU functions it mirrors (tests only).
//!
//! The frame tests see an f32 difference only when it happens to move a quantised level,
//! which for a last-bit difference is rare (one pixel in 10⁵ or so); this test sees every
//! one, over 65 536 random inputs per function, and names the function. It found the three
//! rewrites llvmpipe's compiler applies to the PBR rule (render spec, "Shading arithmetic
//! on llvmpipe"), which the rule is now written around: before, `pbr_light` differed from
//! the CPU on 17 408 inputs and `pbr_colour` on 21 144. Inputs come from memory, as in the
//! shade pass: a probe that folds a literal into the arithmetic tests a different program
//! from the one the renderer runs.
//!
//! Each probe is a small WGSL function over one input `vec4<f32>` appended to the shade
//! module's source (the preamble, `common.wgsl`, `shade.wgsl`), returning four f32 whose
//! bits are compared with the Rust function of the same name applied to the same input.

use glam::{Vec3, Vec4};
use wgpu::util::DeviceExt;

use super::shade;
use super::wgsl;
use crate::gpu::{gpu_required, GpuContext};

/// Inputs per probe: enough that a rewrite rounding differently in one case in a thousand
/// shows.
const INPUTS: usize = 1 << 16;

/// A probe: its WGSL body (input `p`, input index `i`, result `vec4<f32>`), and the CPU
/// reference (given the input and its third vector of extra randoms, `probe_units[3i + 2]`).
struct Probe {
    name: &'static str,
    wgsl: &'static str,
    cpu: fn(Vec4, Vec4) -> Vec4,
}

/// The probes' light directions (the frame uniform's `light1`, `light2`): two unit vectors
/// of no special form.
fn probe_lights() -> [Vec3; 2] {
    [
        shade::normalize_or_zero(Vec3::new(-0.4, 0.8, 0.45)),
        shade::normalize_or_zero(Vec3::new(0.7, 0.2, 0.3)),
    ]
}

/// A unit vector from two angles in `p`'s components.
fn unit(a: f32, b: f32) -> Vec3 {
    let (sa, ca) = (a * 6.0).sin_cos();
    let (sb, cb) = (b * 3.0).sin_cos();
    Vec3::new(ca * sb, cb, sa * sb)
}

const PROBES: &[Probe] = &[
    Probe {
        name: "environment",
        wgsl: "let d = vec3<f32>(p.x, p.y * 2.0 - 1.0, p.z); return vec4<f32>(environment(d), 0.0);",
        cpu: |p, _| shade::environment(Vec3::new(p.x, p.y * 2.0 - 1.0, p.z)).extend(0.0),
    },
    Probe {
        name: "one_minus_pow5",
        wgsl: "return vec4<f32>(one_minus_pow5(p.x), one_minus_pow5(p.y), one_minus_pow5(p.z), one_minus_pow5(p.w));",
        cpu: |p, _| {
            Vec4::new(
                shade::one_minus_pow5(p.x),
                shade::one_minus_pow5(p.y),
                shade::one_minus_pow5(p.z),
                shade::one_minus_pow5(p.w),
            )
        },
    },
    Probe {
        name: "pbr_light",
        // As pbr_colour calls it: n and l from the input's angles, v fixed, c_diff, F0 and
        // the irradiance from memory (no input the compiler can fold), a2 = p.w⁴.
        wgsl: "let n = probe_units[3u * i].xyz; let l = probe_units[3u * i + 1u].xyz;
               let v = normalize3(vec3<f32>(0.3, 0.5, 0.8));
               let a = p.w * p.w;
               return vec4<f32>(pbr_light(n, v, l, frame.pbr_constants.y, p.xyz, probe_units[3u * i + 2u].xyz, a * a), 0.0);",
        cpu: |p, m| {
            let n = unit(p.x, p.y);
            let l = unit(p.z, p.w);
            let v = shade::normalize_or_zero(Vec3::new(0.3, 0.5, 0.8));
            let a = p.w * p.w;
            shade::pbr_light(n, v, l, shade::PBR_KEY, p.truncate(), m.truncate(), a * a)
                .extend(0.0)
        },
    },
    Probe {
        name: "pbr_colour",
        // As the shade pass calls it: every input from memory (normal, viewer, base colour,
        // metallic, roughness, occlusion), the light directions from the frame uniform.
        wgsl: "let n = probe_units[3u * i].xyz; let v = probe_units[3u * i + 1u].xyz;
               let m = probe_units[3u * i + 2u];
               return vec4<f32>(pbr_colour(n, v, p.xyz, m.x, m.y, m.z + 0.5), 0.0);",
        cpu: |p, m| {
            let (n, v) = (unit(p.x, p.y), unit(p.z, p.w));
            let inputs = shade::PbrInputs {
                base: p.truncate(),
                metallic: m.x,
                roughness: m.y,
                occlusion: m.z + 0.5,
            };
            shade::pbr_colour(n, v, &probe_lights(), &inputs).extend(0.0)
        },
    },
    Probe {
        name: "near_intersection",
        // A front vertex (z ≥ 0) and a behind one (z < 0), so t is in [0, 1].
        wgsl: "var f: ClipVertex; var b: ClipVertex;
               f.c = vec4<f32>(p.x * 40.0 - 20.0, p.y * 9.0, p.z + 0.001, p.w * 3.0 + 0.1);
               b.c = vec4<f32>(p.y * 30.0 - 7.0, p.w * 50.0 - 25.0, -p.x - 0.001, p.z * 2.0 - 0.5);
               f.b = vec3<f32>(1.0, 0.0, 0.0); b.b = vec3<f32>(0.0, 1.0, 0.0);
               let o = near_intersection(f, b);
               return vec4<f32>(o.c.x, o.c.y, o.c.w, o.b.x);",
        cpu: |p, _| {
            let f = Vec4::new(p.x * 40.0 - 20.0, p.y * 9.0, p.z + 0.001, p.w * 3.0 + 0.1);
            let b = Vec4::new(
                p.y * 30.0 - 7.0,
                p.w * 50.0 - 25.0,
                -p.x - 0.001,
                p.z * 2.0 - 0.5,
            );
            let (c, t) = super::rules::near_intersection(f, b);
            Vec4::new(c.x, c.y, c.w, 1.0 - t)
        },
    },
    Probe {
        name: "remainder_of",
        // Any i32 (a hash of the input's bits), periods 1 to 2^15 (a texture side, doubled
        // when mirrored): the f32-estimated remainder against Rust's `%`.
        wgsl: "let k = bitcast<i32>((bitcast<u32>(p.x) * 2654435761u) ^ bitcast<u32>(p.y));
               let q = 1 + i32(bitcast<u32>(p.z) % 32768u);
               let small = 1 + i32(bitcast<u32>(p.w) % 7u);
               return vec4<f32>(f32(remainder_of(k, q)), f32(remainder_of(k, small)),
                   f32(remainder_of(2147483647 - i32(bitcast<u32>(p.w) % 3u), q)),
                   f32(remainder_of(-2147483647 - 1 + i32(bitcast<u32>(p.z) % 3u), small)));",
        cpu: |p, _| {
            let i = (p.x.to_bits().wrapping_mul(2_654_435_761) ^ p.y.to_bits()) as i32;
            let q = 1 + (p.z.to_bits() % 32768) as i32;
            let small = 1 + (p.w.to_bits() % 7) as i32;
            let rem = |i: i32, n: i32| ((i % n) + n) % n;
            Vec4::new(
                rem(i, q) as f32,
                rem(i, small) as f32,
                rem(i32::MAX - (p.w.to_bits() % 3) as i32, q) as f32,
                rem(i32::MIN + (p.z.to_bits() % 3) as i32, small) as f32,
            )
        },
    },
    Probe {
        name: "covered_quotient",
        // A covered sample's division: area d in [1, 2^47], edge weight w in [0, d] (w = d
        // and small areas, where the quotient is often exact, on purpose), n = w << 16.
        wgsl: "let a = u64(bitcast<u32>(p.x)) * u64(bitcast<u32>(p.y)) + u64(bitcast<u32>(p.z));
               var d = i64(a % 140737488355328lu) + 1li;
               if p.w < 0.25 { d = i64(bitcast<u32>(p.y) % 255u) + 1li; }
               var w = i64(u64(bitcast<u32>(p.z)) * u64(bitcast<u32>(p.w)) % u64(d + 1li));
               if p.w >= 0.25 && p.w < 0.4 { w = d; }
               let q = covered_quotient(w << BARYCENTRIC_BITS, d);
               return vec4<f32>(f32(q), f32(q - (w << BARYCENTRIC_BITS) / d), 0.0, 0.0);",
        cpu: |p, _| {
            let (x, y, z, w) = (
                u64::from(p.x.to_bits()),
                u64::from(p.y.to_bits()),
                u64::from(p.z.to_bits()),
                u64::from(p.w.to_bits()),
            );
            let a = x.wrapping_mul(y).wrapping_add(z);
            let mut d = (a % (1 << 47)) as i64 + 1;
            if p.w < 0.25 {
                d = (y % 255) as i64 + 1;
            }
            let mut weight = (z.wrapping_mul(w) % (d as u64 + 1)) as i64;
            if (0.25..0.4).contains(&p.w) {
                weight = d;
            }
            let q = (weight << super::rules::BARYCENTRIC_BITS) / d;
            Vec4::new(q as f32, 0.0, 0.0, 0.0)
        },
    },
];

/// The shade module's source with every probe as a function and one entry point that
/// runs probe `which` over the inputs.
fn probe_source() -> String {
    let mut src = format!(
        "{}\n{}\n",
        wgsl::common_source(),
        include_str!("../../shaders/raster/shade.wgsl")
    );
    src.push_str(
        // Bindings above the shade module's own; the probe entry point uses only these, so
        // the derived layout holds only these.
        "@group(0) @binding(20) var<storage, read> probe_in: array<vec4<f32>>;
         @group(0) @binding(21) var<storage, read> probe_units: array<vec4<f32>>;
         @group(0) @binding(22) var<storage, read_write> probe_out: array<vec4<u32>>;
         @group(0) @binding(23) var<uniform> probe_which: vec4<u32>;\n",
    );
    for (k, probe) in PROBES.iter().enumerate() {
        src.push_str(&format!(
            "fn probe_{k}(p: vec4<f32>, i: u32) -> vec4<f32> {{ {} }}\n",
            probe.wgsl
        ));
    }
    src.push_str(
        "@compute @workgroup_size(64)
         fn probe(@builtin(global_invocation_id) gid: vec3<u32>) {
             let i = gid.x;
             if i >= arrayLength(&probe_in) { return; }
             let p = probe_in[i];
             var r = vec4<f32>(0.0);
             switch probe_which.x {\n",
    );
    for k in 0..PROBES.len() {
        src.push_str(&format!(
            "                 case {k}u: {{ r = probe_{k}(p, i); }}\n"
        ));
    }
    src.push_str(
        "                 default: {}
             }
             probe_out[i] = bitcast<vec4<u32>>(r);
         }\n",
    );
    src
}

/// Random inputs in [0, 1) (a fixed xorshift stream), and per input the two unit vectors
/// its angles give, computed once on the CPU for both sides.
fn probe_inputs() -> (Vec<Vec4>, Vec<Vec4>) {
    let mut rng = crate::test_rng::Xorshift::new(0x9e37_79b9_7f4a_7c15);
    let mut next = || rng.unit();
    let inputs: Vec<Vec4> = (0..INPUTS)
        .map(|_| Vec4::new(next(), next(), next(), next()))
        .collect();
    let units = inputs
        .iter()
        .map(|p| {
            [
                unit(p.x, p.y).extend(0.0),
                unit(p.z, p.w).extend(0.0),
                Vec4::new(next(), next(), next(), 0.0),
            ]
        })
        .collect::<Vec<_>>()
        .concat();
    (inputs, units)
}

/// How far apart two f32 are: 0 when their bits agree (or both are zeros), else
/// `|a − b| / max(|a|, |b|, 1)`, infinite when one is NaN.
fn distance(a: f32, b: f32) -> f32 {
    if a.to_bits() == b.to_bits() || (a == 0.0 && b == 0.0) {
        return 0.0;
    }
    if a.is_nan() || b.is_nan() {
        return f32::INFINITY;
    }
    (a - b).abs() / a.abs().max(b.abs()).max(1.0)
}

fn bytes_of(v: &[Vec4]) -> Vec<u8> {
    v.iter()
        .flat_map(|p| p.to_array())
        .flat_map(f32::to_le_bytes)
        .collect()
}

/// The probes' inputs, their unit vectors (three per input) and every probe's GPU results
/// (four f32 per input, in probe order).
struct ProbeRun {
    inputs: Vec<Vec4>,
    units: Vec<Vec4>,
    results: Vec<Vec<[f32; 4]>>,
}

/// Runs every probe on the GPU; `None` (with a printed reason) when there is no GPU and
/// none is required.
fn gpu_results() -> Option<ProbeRun> {
    let ctx = match GpuContext::new_blocking() {
        Ok(ctx) => ctx,
        Err(e) if !gpu_required() => {
            eprintln!("skipping the GPU arithmetic probes: {e}");
            return None;
        }
        Err(e) => panic!("RIGBLEND_REQUIRE_GPU=1 but no usable GPU: {e}"),
    };
    let device = &ctx.device;
    let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some("rigblend arithmetic probes"),
        source: wgpu::ShaderSource::Wgsl(probe_source().into()),
    });
    let pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
        label: Some("rigblend arithmetic probes"),
        layout: None,
        module: &module,
        entry_point: Some("probe"),
        compilation_options: wgpu::PipelineCompilationOptions::default(),
        cache: None,
    });
    let (inputs, units) = probe_inputs();
    let storage = |label, contents: &[u8]| {
        device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some(label),
            contents,
            usage: wgpu::BufferUsages::STORAGE,
        })
    };
    let input_buffer = storage("probe inputs", &bytes_of(&inputs));
    let lights = probe_lights();
    let frame = wgsl::FrameUniform {
        light1: lights[0].extend(0.0).to_array(),
        light2: lights[1].extend(0.0).to_array(),
        ..wgsl::FrameUniform::with_pbr_rig()
    };
    let frame_buffer = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some("probe frame"),
        contents: bytemuck::bytes_of(&frame),
        usage: wgpu::BufferUsages::UNIFORM,
    });
    let unit_buffer = storage("probe unit vectors", &bytes_of(&units));
    let out_size = (INPUTS * 16) as u64;
    let output = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("probe results"),
        size: out_size,
        usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
        mapped_at_creation: false,
    });
    let mut results = Vec::new();
    for k in 0..PROBES.len() {
        let which = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("probe selector"),
            contents: &[k as u32, 0, 0, 0]
                .iter()
                .flat_map(|w| w.to_le_bytes())
                .collect::<Vec<u8>>(),
            usage: wgpu::BufferUsages::UNIFORM,
        });
        let bind = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("probe bindings"),
            layout: &pipeline.get_bind_group_layout(0),
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: frame_buffer.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 20,
                    resource: input_buffer.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 21,
                    resource: unit_buffer.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 22,
                    resource: output.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 23,
                    resource: which.as_entire_binding(),
                },
            ],
        });
        let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
            label: Some("probe"),
        });
        {
            let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor::default());
            pass.set_pipeline(&pipeline);
            pass.set_bind_group(0, &bind, &[]);
            pass.dispatch_workgroups(INPUTS.div_ceil(64) as u32, 1, 1);
        }
        ctx.queue.submit([encoder.finish()]);
        let bytes = ctx
            .read_buffer("probe results", &output, out_size)
            .expect("read the probe results");
        results.push(
            (0..INPUTS)
                .map(|i| {
                    std::array::from_fn(|c| {
                        let o = i * 16 + c * 4;
                        f32::from_le_bytes([bytes[o], bytes[o + 1], bytes[o + 2], bytes[o + 3]])
                    })
                })
                .collect(),
        );
    }
    Some(ProbeRun {
        inputs,
        units,
        results,
    })
}

#[test]
fn shader_arithmetic_is_bit_identical_to_the_cpu() {
    let Some(ProbeRun {
        inputs,
        units,
        results,
    }) = gpu_results()
    else {
        return;
    };
    let mut failures = Vec::new();
    for (probe, gpu) in PROBES.iter().zip(&results) {
        let mut differing = 0usize;
        let mut worst = 0f32;
        let mut first = None;
        for (i, (p, got)) in inputs.iter().zip(gpu).enumerate() {
            let want = (probe.cpu)(*p, units[3 * i + 2]).to_array();
            let far = want
                .iter()
                .zip(got)
                .map(|(a, b)| distance(*a, *b))
                .fold(0.0, f32::max);
            worst = worst.max(far);
            if far > 0.0 {
                differing += 1;
                first.get_or_insert((i, *p, want, *got));
            }
        }
        eprintln!(
            "{}: {differing} of {INPUTS} inputs differ, by at most {worst:e}",
            probe.name
        );
        if let Some((i, p, want, got)) = first {
            failures.push(format!(
                "{}: {differing} of {INPUTS} inputs differ, by at most {worst:e}; first, input {i} = {p:?}: cpu {want:?}, gpu {got:?}",
                probe.name
            ));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
