//! GPU against CPU, in one run:
//!
//! - **Skinning throughput** (`skin/<case>`, reported as vertices per second): the
//!   `GpuSkinner` dispatch alone (palettes written, compute pass, wait; results stay on the
//!   GPU, as when its buffers feed a render pass), the same plus reading every skinned vertex
//!   back, and a cold frame that also creates the skinner (pipeline and upload of the static
//!   vertex data), against the CPU path (`SkinJob::run` on one thread and
//!   `SkinJob::run_parallel` on all cores) on the same data. Cases: a synthetic 100k-vertex,
//!   64-joint, 4-influence mesh (as in `benches/skin.rs`, wrapped in a one-skin rig), and the
//!   Fox sample at t = 0.5 s when `../shared/gltf` is present; DQS and LBS.
//! - **One 512 × 512 frame** (2 × 2 supersampling, the default) on the CPU renderer and on
//!   the GPU renderer, with and without reading the image and visibility buffer back: a
//!   synthetic 50k-triangle sphere, and the Fox sample (posed at t = 0.5 s of its first
//!   clip).
//!
//! Run: `cargo bench --bench gpu -- --warm-up-time 1 --measurement-time 3`. Without a GPU
//! adapter the GPU cases are skipped with a printed reason.

// `criterion_group!` generates an undocumented public function.
#![allow(missing_docs)]

mod support;

use std::hint::black_box;
use std::path::Path;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use glam::{Mat4, Vec2, Vec3, Vec4};
use rigblend::anim::{ClipWeight, Evaluator, FramePose, PaletteEntry, PoseRequest};
use rigblend::gpu::GpuContext;
use rigblend::pipeline::FramePipeline;
use rigblend::raster::{
    draw_items, Aabb, Camera, CpuRenderer, DrawItem, FrameSettings, Framing, GpuRenderer,
    RasterMode, RenderOutput, Vertices, View,
};
use rigblend::scene::{
    Influences, Material, Mesh, Node, Primitive, Rig, Scene, Skin, Topology, Trs,
};
use rigblend::skin::{Deform, GpuSkinner, PosedPrimitive, SkinJob, SkinningMethod};

/// A UV sphere of `2 * rings * segments` triangles with normals and UVs.
struct Sphere {
    positions: Vec<Vec3>,
    normals: Vec<Vec3>,
    uvs: Vec<Vec2>,
    indices: Vec<u32>,
    material: Material,
}

fn sphere(rings: u32, segments: u32) -> Sphere {
    let mut s = Sphere {
        positions: Vec::new(),
        normals: Vec::new(),
        uvs: Vec::new(),
        indices: Vec::new(),
        material: Material {
            base_color_factor: Vec4::new(0.8, 0.6, 0.4, 1.0),
            ..Material::default()
        },
    };
    for r in 0..=rings {
        let v = r as f32 / rings as f32;
        let theta = v * std::f32::consts::PI;
        for k in 0..=segments {
            let u = k as f32 / segments as f32;
            let phi = u * std::f32::consts::TAU;
            let n = Vec3::new(
                theta.sin() * phi.cos(),
                theta.cos(),
                theta.sin() * phi.sin(),
            );
            s.positions.push(n);
            s.normals.push(n);
            s.uvs.push(Vec2::new(u, v));
        }
    }
    let row = segments + 1;
    for r in 0..rings {
        for k in 0..segments {
            let a = r * row + k;
            let b = a + row;
            s.indices.extend([a, a + 1, b, b, a + 1, b + 1]);
        }
    }
    s
}

/// The Fox posed once on the CPU, or `None` (with a reason) when the sample is absent.
fn fox() -> Option<(Rig, Vec<PosedPrimitive>)> {
    let path = Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../shared/gltf/samples/Fox/glTF-Binary/Fox.glb"
    ));
    let rig = match rigblend::import::load(path) {
        Ok(rig) => rig,
        Err(e) => {
            eprintln!("skipping the Fox frame: {e}");
            return None;
        }
    };
    let clips = [ClipWeight {
        clip: 0,
        weight: 1.0,
    }];
    let posed = FramePipeline::cpu(&rig)
        .pose(&PoseRequest::new(&clips, 0.5), SkinningMethod::Dqs)
        .ok()?
        .to_vec();
    Some((rig, posed))
}

fn bench_scene(c: &mut Criterion, name: &str, items: &[DrawItem], gpu: Option<&GpuContext>) {
    let settings = FrameSettings::default();
    let points: Vec<Vec3> = items
        .iter()
        .flat_map(|i| i.positions().iter().copied())
        .collect();
    let view = Camera::frame(
        &Aabb::from_points(&points),
        &Framing::default(),
        settings.width,
        settings.height,
    )
    .and_then(|camera| camera.view(settings.width, settings.height))
    .expect("camera");
    let triangles: usize = items.iter().map(|i| i.indices.len() / 3).sum();
    eprintln!("{name}: {triangles} triangles, 512x512, ssaa 2");

    let mut group = c.benchmark_group(format!("frame_512/{name}"));
    group.sample_size(10);
    let mut cpu = CpuRenderer::new();
    let mut out = RenderOutput::default();
    group.bench_function("cpu", |b| {
        b.iter(|| {
            cpu.render(black_box(items), &view, &settings, &mut out)
                .expect("CPU render");
        });
    });
    if let Some(ctx) = gpu {
        let mut renderer = GpuRenderer::new(ctx).expect("GPU pipelines");
        group.bench_function("gpu_with_readback", |b| {
            b.iter(|| {
                renderer
                    .render(ctx, black_box(items), &view, &settings)
                    .expect("GPU render")
            });
        });
        // The raster before binning (one invocation per triangle and tile), same run.
        renderer.set_raster_mode(RasterMode::Tiled);
        group.bench_function("gpu_tiled_with_readback", |b| {
            b.iter(|| {
                renderer
                    .render(ctx, black_box(items), &view, &settings)
                    .expect("GPU render")
            });
        });
        renderer.set_raster_mode(RasterMode::Binned);
        group.bench_function("gpu_without_readback", |b| {
            b.iter(|| {
                renderer
                    .render_without_readback(ctx, black_box(items), &view, &settings)
                    .expect("GPU render");
            });
        });
        renderer.set_force_two_pass(true);
        group.bench_function("gpu_two_pass_with_readback", |b| {
            b.iter(|| {
                renderer
                    .render(ctx, black_box(items), &view, &settings)
                    .expect("GPU render")
            });
        });
    }
    group.finish();
}

/// A view straight down -z onto x, y in [-1, 1] (depth `-z`), as in `benches/render.rs`.
fn ndc_view() -> View {
    View {
        view_proj: Mat4::from_cols(Vec4::X, Vec4::Y, -Vec4::Z, Vec4::W),
        light_dirs: [Vec3::Z, Vec3::Y],
    }
}

/// `count` triangles at one depth, corners within 4 samples of centres scattered over the
/// 1024 x 1024 sample frame (the same LCG and scene as `benches/render.rs`'s overlap case).
fn overlap(count: u32) -> Vec<Vec3> {
    let mut state = 0x0010_0000_u64;
    let mut unit = move || {
        state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (state >> 40) as f32 / (1u64 << 24) as f32
    };
    let reach = 4.0 / 512.0;
    let mut positions = Vec::with_capacity(count as usize * 3);
    for _ in 0..count {
        let (cx, cy) = (unit() * 2.0 - 1.0, unit() * 2.0 - 1.0);
        for _ in 0..3 {
            let x = cx + (unit() * 2.0 - 1.0) * reach;
            let y = cy + (unit() * 2.0 - 1.0) * reach;
            positions.push(Vec3::new(x, y, -0.5));
        }
    }
    positions
}

/// The raster worst cases of `benches/render.rs` (512 x 512, ssaa 2) on the CPU and on the
/// GPU, binned and tiled, with readback.
fn bench_ndc(c: &mut Criterion, name: &str, positions: &[Vec3], ctx: &GpuContext) {
    let indices: Vec<u32> = (0..positions.len() as u32).collect();
    let material = Material {
        double_sided: true,
        ..Material::default()
    };
    let items = [DrawItem {
        vertices: Vertices::Host {
            positions,
            normals: None,
        },
        uvs: None,
        uvs1: None,
        tangents: None,
        colors: None,
        indices: &indices,
        material: &material,
        texture: None,
        maps: rigblend::raster::MaterialMaps::default(),
        flip_winding: false,
    }];
    let view = ndc_view();
    let settings = FrameSettings::default();
    let mut group = c.benchmark_group(format!("frame_512/{name}"));
    group.sample_size(10);
    let mut cpu = CpuRenderer::new();
    let mut out = RenderOutput::default();
    group.bench_function("cpu", |b| {
        b.iter(|| {
            cpu.render(black_box(&items), &view, &settings, &mut out)
                .expect("CPU render");
        });
    });
    let mut renderer = GpuRenderer::new(ctx).expect("GPU pipelines");
    for (label, mode) in [
        ("gpu_with_readback", RasterMode::Binned),
        ("gpu_tiled_with_readback", RasterMode::Tiled),
    ] {
        renderer.set_raster_mode(mode);
        group.bench_function(label, |b| {
            b.iter(|| {
                renderer
                    .render_into(ctx, black_box(&items), &view, &settings, &mut out)
                    .expect("GPU render");
            });
        });
    }
    group.finish();
}

fn frames(c: &mut Criterion) {
    let ctx = match GpuContext::new_blocking() {
        Ok(ctx) => {
            eprintln!("GPU: {}", ctx.adapter.name);
            Some(ctx)
        }
        Err(e) => {
            eprintln!("skipping the GPU cases: {e}");
            None
        }
    };
    // 125 rings × 200 segments × 2 = 50 000 triangles.
    let s = sphere(125, 200);
    let item = DrawItem {
        tangents: None,
        vertices: Vertices::Host {
            positions: &s.positions,
            normals: Some(&s.normals),
        },
        uvs: Some(&s.uvs),
        uvs1: None,
        colors: None,
        indices: &s.indices,
        material: &s.material,
        texture: None,
        maps: rigblend::raster::MaterialMaps::default(),
        flip_winding: false,
    };
    bench_scene(c, "sphere_50k", &[item], ctx.as_ref());
    if let Some((rig, posed)) = fox() {
        let items = draw_items(&rig, &posed);
        bench_scene(c, "fox", &items, ctx.as_ref());
    }
    if let Some(ctx) = ctx.as_ref() {
        let cover = [
            Vec3::new(-1.0, -1.0, -0.5),
            Vec3::new(3.0, -1.0, -0.5),
            Vec3::new(-1.0, 3.0, -0.5),
        ];
        bench_ndc(c, "one_triangle", &cover, ctx);
        bench_ndc(c, "overlap_1e6", &overlap(1_000_000), ctx);
    }
}

/// The mesh of `benches/skin.rs` ([`support::synthetic_skin`]) as a rig with one skinned
/// node, and its frame.
fn synthetic_skin() -> (Rig, FramePose) {
    let support::SyntheticSkin {
        positions,
        normals,
        influences,
        palette,
    } = support::synthetic_skin();
    let node = |mesh, skin| Node {
        name: None,
        gltf_index: 0,
        parent: None,
        children: Vec::new(),
        rest: Trs::IDENTITY,
        rest_matrix: None,
        mesh,
        skin,
        camera: None,
        weights: None,
        gpu_instances: Vec::new(),
    };
    let mut nodes = vec![node(Some(0), Some(0))];
    nodes.extend((0..support::JOINTS).map(|_| node(None, None)));
    let indices = (0..support::VERTICES as u32 / 3 * 3).collect();
    let rig = Rig {
        scenes: vec![Scene {
            name: None,
            roots: (0..nodes.len()).collect(),
        }],
        default_scene: Some(0),
        nodes,
        skins: vec![Skin {
            name: None,
            joints: (1..=support::JOINTS).collect(),
            inverse_bind: vec![Mat4::IDENTITY; support::JOINTS],
            skeleton: None,
        }],
        meshes: vec![Mesh {
            name: None,
            primitives: vec![Primitive {
                tangents: None,
                topology: Topology::Triangles,
                positions,
                normals: Some(normals),
                uvs: None,
                uvs1: None,
                colors: None,
                influences: Some(influences),
                indices,
                targets: Vec::new(),
                material: None,
            }],
            weights: Vec::new(),
        }],
        ..Default::default()
    };
    let frame = FramePose {
        locals: rig.rest_pose(),
        world: vec![Mat4::IDENTITY; rig.nodes.len()],
        morph_weights: vec![Vec::new(); rig.nodes.len()],
        palettes: vec![palette],
    };
    (rig, frame)
}

/// The Fox and its frame at t = 0.5 s of its first clip, or `None` (with a reason).
fn fox_skin() -> Option<(Rig, FramePose)> {
    let path = Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../shared/gltf/samples/Fox/glTF-Binary/Fox.glb"
    ));
    let rig = match rigblend::import::load(path) {
        Ok(rig) => rig,
        Err(e) => {
            eprintln!("skipping the Fox skinning case: {e}");
            return None;
        }
    };
    let clips = [ClipWeight {
        clip: 0,
        weight: 1.0,
    }];
    let frame = Evaluator::new(&rig)
        .evaluate(&rig, &PoseRequest::new(&clips, 0.5))
        .ok()?
        .clone();
    Some((rig, frame))
}

/// One skinned primitive instance of a rig with its frame's palette and output buffers, for
/// running `SkinJob` directly (the CPU side of the comparison, without the poser around it).
struct CpuSkinTarget<'a> {
    primitive: &'a Primitive,
    influences: &'a Influences,
    palette: &'a [PaletteEntry],
    out_positions: Vec<Vec3>,
    out_normals: Option<Vec<Vec3>>,
}

/// Every skinned primitive of every skinned node (morph targets left out: the cases have
/// none that matter for throughput).
fn cpu_targets<'a>(rig: &'a Rig, frame: &'a FramePose) -> Vec<CpuSkinTarget<'a>> {
    let mut targets = Vec::new();
    for node in &rig.nodes {
        let (Some(mesh), Some(skin)) = (node.mesh, node.skin) else {
            continue;
        };
        for primitive in &rig.meshes[mesh].primitives {
            let Some(influences) = primitive.influences.as_ref() else {
                continue;
            };
            let n = primitive.positions.len();
            targets.push(CpuSkinTarget {
                primitive,
                influences,
                palette: &frame.palettes[skin],
                out_positions: vec![Vec3::ZERO; n],
                out_normals: primitive.normals.as_ref().map(|_| vec![Vec3::ZERO; n]),
            });
        }
    }
    targets
}

fn skin_cpu(targets: &mut [CpuSkinTarget], method: SkinningMethod, parallel: bool) {
    for t in targets {
        let mut job = SkinJob {
            out_tangents: None,
            tangents: None,
            positions: &t.primitive.positions,
            normals: t.primitive.normals.as_deref(),
            targets: &[],
            morph_weights: &[],
            deform: Deform::Skinned {
                influences: t.influences,
                palette: t.palette,
                method,
            },
            out_positions: &mut t.out_positions,
            out_normals: t.out_normals.as_deref_mut(),
        };
        if parallel {
            job.run_parallel().expect("valid job");
        } else {
            job.run().expect("valid job");
        }
        black_box(&t.out_positions);
    }
}

fn bench_skinning(
    c: &mut Criterion,
    name: &str,
    rig: &Rig,
    frame: &FramePose,
    gpu: Option<&GpuContext>,
) {
    let mut targets = cpu_targets(rig, frame);
    let cpu_vertices: usize = targets.iter().map(|t| t.out_positions.len()).sum();
    let mut skinner = gpu.map(|ctx| GpuSkinner::new(ctx, rig).expect("GPU skinner"));
    // The GPU skins every mesh instance of the scene; for these cases that is the same set.
    if let Some(s) = &skinner {
        let gpu_vertices: u64 = s.outputs().map(|o| u64::from(o.4)).sum();
        assert_eq!(
            gpu_vertices, cpu_vertices as u64,
            "{name}: both paths skin the same vertices"
        );
    }
    eprintln!("{name}: {cpu_vertices} skinned vertices");
    let mut group = c.benchmark_group(format!("skin/{name}"));
    group.sample_size(10);
    group.throughput(Throughput::Elements(cpu_vertices as u64));
    for (label, method) in [("dqs", SkinningMethod::Dqs), ("lbs", SkinningMethod::Lbs)] {
        group.bench_function(BenchmarkId::new(label, "cpu_one_thread"), |b| {
            b.iter(|| skin_cpu(&mut targets, method, false));
        });
        group.bench_function(BenchmarkId::new(label, "cpu_all_cores"), |b| {
            b.iter(|| skin_cpu(&mut targets, method, true));
        });
        let (Some(ctx), Some(skinner)) = (gpu, skinner.as_mut()) else {
            continue;
        };
        group.bench_function(BenchmarkId::new(label, "gpu_dispatch"), |b| {
            b.iter(|| {
                skinner
                    .skin(ctx, black_box(frame), method)
                    .expect("GPU skinning");
                ctx.wait("bench skinning").expect("GPU wait");
            });
        });
        group.bench_function(BenchmarkId::new(label, "gpu_with_readback"), |b| {
            b.iter(|| {
                skinner
                    .skin(ctx, black_box(frame), method)
                    .expect("GPU skinning");
                skinner.read_back(ctx).expect("readback")
            });
        });
        group.bench_function(
            BenchmarkId::new(label, "gpu_cold_upload_and_readback"),
            |b| {
                b.iter(|| {
                    let mut cold = GpuSkinner::new(ctx, black_box(rig)).expect("GPU skinner");
                    cold.skin(ctx, frame, method).expect("GPU skinning");
                    cold.read_back(ctx).expect("readback")
                });
            },
        );
    }
    group.finish();
}

fn skinning(c: &mut Criterion) {
    let ctx = match GpuContext::new_blocking() {
        Ok(ctx) => {
            eprintln!("GPU: {}", ctx.adapter.name);
            Some(ctx)
        }
        Err(e) => {
            eprintln!("skipping the GPU skinning cases: {e}");
            None
        }
    };
    let (rig, frame) = synthetic_skin();
    bench_skinning(c, "synthetic_100k_v_64_j_4_inf", &rig, &frame, ctx.as_ref());
    if let Some((rig, frame)) = fox_skin() {
        bench_skinning(c, "fox", &rig, &frame, ctx.as_ref());
    }
}

criterion_group!(benches, skinning, frames);
criterion_main!(benches);
