//! One 512 × 512 frame (2 × 2 supersampling, the default) on the CPU renderer and on the GPU
//! renderer, with and without reading the image and visibility buffer back: a synthetic
//! 50k-triangle sphere, and the Fox sample (posed at t = 0.5 s of its first clip) when
//! `../shared/gltf` is present.
//!
//! Run: `cargo bench --bench gpu -- --warm-up-time 1 --measurement-time 3`. Without a GPU
//! adapter the GPU cases are skipped with a printed reason.

// `criterion_group!` generates an undocumented public function.
#![allow(missing_docs)]

use std::hint::black_box;
use std::path::Path;

use criterion::{criterion_group, criterion_main, Criterion};
use glam::{Vec2, Vec3, Vec4};
use rigblend::anim::{ClipWeight, Evaluator, Material, PoseRequest, Rig};
use rigblend::gpu::raster::{GpuDrawItem, GpuRenderer};
use rigblend::gpu::GpuContext;
use rigblend::render::{
    draw_items, Aabb, Camera, CpuRenderer, DrawItem, FrameSettings, Framing, RenderOutput,
};
use rigblend::skin::{PosedPrimitive, ScenePoser, SkinningMethod};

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
    let rig = match rigblend::gltf_import::load(path) {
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
    let mut evaluator = Evaluator::new(&rig);
    let frame = evaluator
        .evaluate(&rig, &PoseRequest::new(&clips, 0.5))
        .ok()?
        .clone();
    let mut poser = ScenePoser::new();
    let posed = poser.pose(&rig, &frame, SkinningMethod::Dqs).ok()?.to_vec();
    Some((rig, posed))
}

fn bench_scene(c: &mut Criterion, name: &str, items: &[DrawItem], gpu: Option<&GpuContext>) {
    let settings = FrameSettings::default();
    let points: Vec<Vec3> = items
        .iter()
        .flat_map(|i| i.positions.iter().copied())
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
        let gpu_items: Vec<GpuDrawItem> = items.iter().map(GpuDrawItem::from).collect();
        let mut renderer = GpuRenderer::new(ctx).expect("GPU pipelines");
        group.bench_function("gpu_with_readback", |b| {
            b.iter(|| {
                renderer
                    .render(ctx, black_box(&gpu_items), &view, &settings)
                    .expect("GPU render")
            });
        });
        group.bench_function("gpu_without_readback", |b| {
            b.iter(|| {
                renderer
                    .render_without_readback(ctx, black_box(&gpu_items), &view, &settings)
                    .expect("GPU render");
            });
        });
        renderer.set_force_two_pass(true);
        group.bench_function("gpu_two_pass_with_readback", |b| {
            b.iter(|| {
                renderer
                    .render(ctx, black_box(&gpu_items), &view, &settings)
                    .expect("GPU render")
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
        positions: &s.positions,
        normals: Some(&s.normals),
        uvs: Some(&s.uvs),
        colors: None,
        indices: &s.indices,
        material: &s.material,
        texture: None,
        flip_winding: false,
    };
    bench_scene(c, "sphere_50k", &[item], ctx.as_ref());
    if let Some((rig, posed)) = fox() {
        let items = draw_items(&rig, &posed);
        bench_scene(c, "fox", &items, ctx.as_ref());
    }
}

criterion_group!(benches, frames);
criterion_main!(benches);
