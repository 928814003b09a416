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
//!   clip); `render_pipeline` is the issue's baseline, the same vertex buffers drawn by an
//!   ordinary wgpu render pipeline with as many samples per pixel. `sphere_50k_blend` is the
//!   sphere with a double-sided `BLEND` material at alpha 0.5, a depth-peeled frame (front
//!   and back layers composited; the baseline draws it opaque, and the per-pass profile and
//!   the tiled and two-pass variants are left out, since a peeled frame runs whole);
//!   `sphere_50k_glass` is the opaque sphere behind a small double-sided `BLEND` sphere, a
//!   peeled frame whose further layers matter only in the few bins the small one covers.
//! - **Per-pass profiles** (`passes/<scene>/<k>_<pass>`): the GPU frame cut after each of
//!   its passes in turn (see `GpuRenderer::set_stop_after`); a pass's cost is the difference
//!   between its cut and the one before. The group then prints how many of the frame's bins
//!   with entries the binned raster ran on the plain and on the shared pipeline.
//!
//! - **Sequences** (`sequence_8_interleaved/<size>`): 8 Fox frames at staggered times through
//!   the frame pipeline, as `rigblend render --frames` renders them: on the CPU, on the GPU
//!   frame by frame with the textures uploaded every frame (the renderer before residency)
//!   and kept resident, and as one pipelined `FramePipeline::render_sequence` (resident,
//!   frame k + 1 submitted before frame k is read back). Every sample runs each of the four
//!   once, in a rotating order; the group prints their medians and the median per-round
//!   ratios to the uploading frames, at 512 × 512 ssaa 2 (`fox`) and 128 × 128 ssaa 1
//!   (`fox_128_ssaa1`).
//! - **Frame parts** (`frame_parts/fox/<case>`): a Fox frame cut after its clear pass (so
//!   what remains is staging, uploads, submission, the wait and the readback) with textures
//!   uploaded and resident, and without the readback: the differences give the texture
//!   upload's and the readback's share of a frame.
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
use rigblend::pipeline::{CameraSource, FramePipeline, SequenceFrame};
use rigblend::raster::{
    draw_items, Aabb, Camera, CpuRenderer, DrawItem, FramePass, FrameSettings, Framing,
    GpuRenderer, RasterMode, RenderOutput, Vertices, View,
};
use rigblend::scene::{
    AlphaMode, Influences, Material, Mesh, Node, Primitive, Rig, Scene, Skin, Topology, Trs,
};
use rigblend::skin::{Deform, GpuSkinner, PosedPrimitive, SkinJob, SkinnedVertex, SkinningMethod};
use wgpu::util::DeviceExt;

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

    // Depth-peeled frames run whole (no pass profile) and only binned.
    let peeled = items
        .iter()
        .any(|i| i.material.alpha_mode != AlphaMode::Opaque);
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
        if peeled {
            group.finish();
            bench_render_pipeline(c, name, items, &view, &settings, ctx);
            return;
        }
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
    if let Some(ctx) = gpu {
        bench_render_pipeline(c, name, items, &view, &settings, ctx);
        bench_passes(c, name, items, &view, &settings, ctx);
    }
}

/// The baseline the issue measures both rigblend paths against: the same vertex buffers
/// (already on the device, in the GPU skinner's `SkinnedVertex` layout, as
/// `examples/gpu_vertex_buffer.rs` draws them) drawn by an ordinary wgpu render pipeline
/// (vertex + fragment shader, depth test, Lambert shading) into a `width × height` target
/// with `ssaa²` samples per pixel, resolved and read back (`frame_512/<scene>/render_pipeline`).
struct RenderPipelineBaseline {
    pipeline: wgpu::RenderPipeline,
    bind_group: wgpu::BindGroup,
    draws: Vec<(wgpu::Buffer, wgpu::Buffer, u32)>,
    msaa: wgpu::TextureView,
    depth: wgpu::TextureView,
    resolve: wgpu::Texture,
    resolve_view: wgpu::TextureView,
    readback: wgpu::Buffer,
    padded_row: u32,
    extent: wgpu::Extent3d,
}

/// Lambert with the frame's first light direction plus ambient (the example's shader).
const BASELINE_WGSL: &str = r"
struct View { view_proj: mat4x4<f32>, light_dir: vec4<f32> }
@group(0) @binding(0) var<uniform> view: View;
struct VsOut { @builtin(position) clip: vec4<f32>, @location(0) normal: vec3<f32> }
@vertex
fn vs_main(@location(0) position: vec4<f32>, @location(1) normal: vec4<f32>) -> VsOut {
    var out: VsOut;
    out.clip = view.view_proj * position;
    out.normal = normal.xyz;
    return out;
}
@fragment
fn fs_main(in: VsOut, @builtin(front_facing) front: bool) -> @location(0) vec4<f32> {
    var n = in.normal;
    if dot(n, n) > 0.0 { n = normalize(n); }
    if !front { n = -n; }
    let lambert = max(dot(n, view.light_dir.xyz), 0.0);
    return vec4<f32>(vec3<f32>(0.8, 0.75, 0.7) * (0.25 + 0.75 * lambert), 1.0);
}
";

impl RenderPipelineBaseline {
    fn new(ctx: &GpuContext, items: &[DrawItem], view: &View, settings: &FrameSettings) -> Self {
        let device = &ctx.device;
        let samples = settings.ssaa * settings.ssaa;
        let mut uniform = view.view_proj.to_cols_array().to_vec();
        uniform.extend(view.light_dirs[0].extend(0.0).to_array());
        let view_buffer = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("baseline view"),
            contents: bytemuck::cast_slice(&uniform),
            usage: wgpu::BufferUsages::UNIFORM,
        });
        let bind_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("baseline view layout"),
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
                ty: wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Uniform,
                    has_dynamic_offset: false,
                    min_binding_size: None,
                },
                count: None,
            }],
        });
        let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("baseline view bind group"),
            layout: &bind_layout,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: view_buffer.as_entire_binding(),
            }],
        });
        let shader = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("baseline shader"),
            source: wgpu::ShaderSource::Wgsl(BASELINE_WGSL.into()),
        });
        let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("baseline layout"),
            bind_group_layouts: &[Some(&bind_layout)],
            immediate_size: 0,
        });
        let color_format = wgpu::TextureFormat::Rgba8UnormSrgb;
        let depth_format = wgpu::TextureFormat::Depth32Float;
        let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("baseline pipeline"),
            layout: Some(&layout),
            vertex: wgpu::VertexState {
                module: &shader,
                entry_point: Some("vs_main"),
                compilation_options: Default::default(),
                buffers: &[Some(SkinnedVertex::LAYOUT)],
            },
            primitive: wgpu::PrimitiveState {
                topology: wgpu::PrimitiveTopology::TriangleList,
                cull_mode: None,
                ..Default::default()
            },
            depth_stencil: Some(wgpu::DepthStencilState {
                format: depth_format,
                depth_write_enabled: Some(true),
                depth_compare: Some(wgpu::CompareFunction::Less),
                stencil: Default::default(),
                bias: Default::default(),
            }),
            multisample: wgpu::MultisampleState {
                count: samples,
                ..Default::default()
            },
            fragment: Some(wgpu::FragmentState {
                module: &shader,
                entry_point: Some("fs_main"),
                compilation_options: Default::default(),
                targets: &[Some(wgpu::ColorTargetState {
                    format: color_format,
                    blend: None,
                    write_mask: wgpu::ColorWrites::ALL,
                })],
            }),
            multiview_mask: None,
            cache: None,
        });
        let extent = wgpu::Extent3d {
            width: settings.width,
            height: settings.height,
            depth_or_array_layers: 1,
        };
        let texture = |label, format, usage, sample_count| {
            device.create_texture(&wgpu::TextureDescriptor {
                label: Some(label),
                size: extent,
                mip_level_count: 1,
                sample_count,
                dimension: wgpu::TextureDimension::D2,
                format,
                usage,
                view_formats: &[],
            })
        };
        let attach = wgpu::TextureUsages::RENDER_ATTACHMENT;
        let msaa = texture("baseline msaa", color_format, attach, samples);
        let depth = texture("baseline depth", depth_format, attach, samples);
        let resolve = texture(
            "baseline resolve",
            color_format,
            attach | wgpu::TextureUsages::COPY_SRC,
            1,
        );
        // The vertex buffers as the GPU skinner leaves them (uploaded once, outside the
        // timed frame), and the index buffers.
        let draws = items
            .iter()
            .filter(|item| !item.indices.is_empty())
            .map(|item| {
                let normals = item.normals();
                let vertices: Vec<SkinnedVertex> = item
                    .positions()
                    .iter()
                    .enumerate()
                    .map(|(k, p)| SkinnedVertex {
                        position: p.extend(1.0).to_array(),
                        normal: normals.map_or([0.0; 4], |n| n[k].extend(0.0).to_array()),
                    })
                    .collect();
                let usage = wgpu::BufferUsages::VERTEX;
                let vertex = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some("baseline vertices"),
                    contents: bytemuck::cast_slice(&vertices),
                    usage,
                });
                let index = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some("baseline indices"),
                    contents: bytemuck::cast_slice(item.indices),
                    usage: wgpu::BufferUsages::INDEX,
                });
                (vertex, index, item.indices.len() as u32)
            })
            .collect();
        let padded_row = (settings.width * 4).next_multiple_of(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT);
        let readback = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("baseline readback"),
            size: u64::from(padded_row * settings.height),
            usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
            mapped_at_creation: false,
        });
        Self {
            pipeline,
            bind_group,
            draws,
            msaa: msaa.create_view(&Default::default()),
            depth: depth.create_view(&Default::default()),
            resolve_view: resolve.create_view(&Default::default()),
            resolve,
            readback,
            padded_row,
            extent,
        }
    }

    /// One frame: draw, resolve, copy out, map and wait; the pixels' byte sum.
    fn frame(&self, ctx: &GpuContext) -> u64 {
        let mut encoder = ctx
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("baseline frame"),
            });
        {
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("baseline pass"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: &self.msaa,
                    depth_slice: None,
                    resolve_target: Some(&self.resolve_view),
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Clear(wgpu::Color::BLACK),
                        store: wgpu::StoreOp::Discard,
                    },
                })],
                depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                    view: &self.depth,
                    depth_ops: Some(wgpu::Operations {
                        load: wgpu::LoadOp::Clear(1.0),
                        store: wgpu::StoreOp::Discard,
                    }),
                    stencil_ops: None,
                }),
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            pass.set_pipeline(&self.pipeline);
            pass.set_bind_group(0, &self.bind_group, &[]);
            for (vertices, indices, count) in &self.draws {
                pass.set_vertex_buffer(0, vertices.slice(..));
                pass.set_index_buffer(indices.slice(..), wgpu::IndexFormat::Uint32);
                pass.draw_indexed(0..*count, 0, 0..1);
            }
        }
        encoder.copy_texture_to_buffer(
            wgpu::TexelCopyTextureInfo {
                texture: &self.resolve,
                mip_level: 0,
                origin: wgpu::Origin3d::ZERO,
                aspect: wgpu::TextureAspect::All,
            },
            wgpu::TexelCopyBufferInfo {
                buffer: &self.readback,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(self.padded_row),
                    rows_per_image: Some(self.extent.height),
                },
            },
            self.extent,
        );
        ctx.queue.submit([encoder.finish()]);
        let (tx, rx) = std::sync::mpsc::channel();
        self.readback
            .slice(..)
            .map_async(wgpu::MapMode::Read, move |r| {
                let _ = tx.send(r);
            });
        ctx.wait("baseline frame").expect("GPU wait");
        rx.recv().expect("map callback").expect("map");
        let sum = {
            let mapped = self
                .readback
                .slice(..)
                .get_mapped_range()
                .expect("mapped range");
            mapped.iter().map(|&b| u64::from(b)).sum()
        };
        self.readback.unmap();
        sum
    }
}

/// `frame_512/<scene>/render_pipeline`: [`RenderPipelineBaseline`] for the scene's items.
fn bench_render_pipeline(
    c: &mut Criterion,
    name: &str,
    items: &[DrawItem],
    view: &View,
    settings: &FrameSettings,
    ctx: &GpuContext,
) {
    let baseline = RenderPipelineBaseline::new(ctx, items, view, settings);
    // Something was drawn: the frame is not the opaque black clear colour alone.
    let clear_sum = 255 * u64::from(settings.width) * u64::from(settings.height);
    assert!(
        baseline.frame(ctx) > clear_sum,
        "{name}: the baseline drew nothing"
    );
    let mut group = c.benchmark_group(format!("frame_512/{name}"));
    group.sample_size(10);
    group.bench_function("render_pipeline", |b| b.iter(|| baseline.frame(ctx)));
    group.finish();
}

/// The per-pass profile of a binned frame (`passes/<scene>/<k>_<pass>`): the frame cut after
/// each pass in turn ([`GpuRenderer::set_stop_after`]), without readback, then the whole frame
/// with it. A pass's cost is the difference between its cut and the one before; the last
/// case minus the `downsample` cut is the readback's.
fn bench_passes(
    c: &mut Criterion,
    name: &str,
    items: &[DrawItem],
    view: &View,
    settings: &FrameSettings,
    ctx: &GpuContext,
) {
    let mut group = c.benchmark_group(format!("passes/{name}"));
    group.sample_size(10);
    let mut renderer = GpuRenderer::new(ctx).expect("GPU pipelines");
    for (k, pass) in FramePass::ALL.into_iter().enumerate() {
        renderer.set_stop_after(Some(pass));
        let label = format!("{k}_{pass:?}").to_lowercase();
        group.bench_function(label, |b| {
            b.iter(|| {
                renderer
                    .render_without_readback(ctx, black_box(items), view, settings)
                    .expect("GPU render");
            });
        });
    }
    renderer.set_stop_after(None);
    group.bench_function("8_readback", |b| {
        b.iter(|| {
            renderer
                .render(ctx, black_box(items), view, settings)
                .expect("GPU render")
        });
    });
    group.finish();
    // Which raster pipeline the frame's bins took (after any case of the group ran).
    if let Some((plain, shared)) = renderer.last_bin_classes() {
        eprintln!("passes/{name}: bins with entries: {plain} plain, {shared} shared");
    }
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
    bench_render_pipeline(c, name, &items, &view, &settings, ctx);
    bench_passes(c, name, &items, &view, &settings, ctx);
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
    let blend = Material {
        base_color_factor: Vec4::new(0.8, 0.6, 0.4, 0.5),
        alpha_mode: AlphaMode::Blend,
        double_sided: true,
        ..s.material.clone()
    };
    bench_scene(
        c,
        "sphere_50k_blend",
        &[DrawItem {
            material: &blend,
            ..item
        }],
        ctx.as_ref(),
    );
    // The opaque sphere behind a small see-through one (1,600 triangles, radius 0.3): a
    // peeled frame whose further layer is needed only in the few bins the small one covers.
    let mut glass = sphere(20, 40);
    for p in &mut glass.positions {
        *p = *p * 0.3 + Vec3::new(0.0, 0.0, 1.4);
    }
    bench_scene(
        c,
        "sphere_50k_glass",
        &[
            item,
            DrawItem {
                vertices: Vertices::Host {
                    positions: &glass.positions,
                    normals: Some(&glass.normals),
                },
                uvs: Some(&glass.uvs),
                indices: &glass.indices,
                material: &blend,
                ..item
            },
        ],
        ctx.as_ref(),
    );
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

/// The Fox's first clip at 8 staggered times, through the frame pipeline (see the module
/// docs), and the parts of one frame.
fn sequences(c: &mut Criterion) {
    let ctx = match GpuContext::new_blocking() {
        Ok(ctx) => ctx,
        Err(e) => {
            eprintln!("skipping the sequence cases: {e}");
            return;
        }
    };
    let path = Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../shared/gltf/samples/Fox/glTF-Binary/Fox.glb"
    ));
    let rig = match rigblend::import::load(path) {
        Ok(rig) => rig,
        Err(e) => {
            eprintln!("skipping the sequence cases: {e}");
            return;
        }
    };
    let clips = [ClipWeight {
        clip: 0,
        weight: 1.0,
    }];
    let times: Vec<f32> = (0..8).map(|k| 0.13 + 0.29 * k as f32).collect();
    let settings = FrameSettings::default();
    let method = SkinningMethod::Dqs;
    let mut cpu = FramePipeline::cpu(&rig);
    let bounds = cpu
        .clip_bounds(&PoseRequest::new(&clips, 0.0), &times, &[method])
        .expect("bounds");
    let mut gpu = FramePipeline::gpu(&rig, &ctx).expect("GPU pipeline");
    let mut out = RenderOutput::default();

    // The four cases interleaved: each sample runs all of them once, in an order that
    // rotates from sample to sample, so that load from other processes falls on all four
    // alike (timed one after another, they differed by less than the load moved them);
    // the medians and their ratios are printed after the group. At 512 × 512 ssaa 2 and at
    // 128 × 128 ssaa 1, where a frame's fixed costs weigh more.
    for small in [false, true] {
        let s = if small {
            FrameSettings {
                width: 128,
                height: 128,
                ssaa: 1,
                ..FrameSettings::default()
            }
        } else {
            settings
        };
        let group_name = if small {
            "sequence_8_interleaved/fox_128_ssaa1"
        } else {
            "sequence_8_interleaved/fox"
        };
        let camera =
            CameraSource::framed(&bounds, &Framing::default(), s.width, s.height).expect("camera");
        let frame = |k: usize| SequenceFrame {
            request: PoseRequest::new(&clips, times[k]),
            method,
            camera: &camera,
        };
        let by_frame = |pipeline: &mut FramePipeline, out: &mut RenderOutput| {
            for k in 0..times.len() {
                let f = frame(k);
                pipeline
                    .render(&f.request, f.method, f.camera, &s, out)
                    .expect("frame");
                black_box(&out.rgba8);
            }
        };
        let mut group = c.benchmark_group(group_name);
        group.sample_size(10);
        let mut runs: [Vec<f64>; 4] = Default::default();
        let mut round = 0;
        group.bench_function("all_four", |b| {
            b.iter_custom(|iters| {
                let mut total = std::time::Duration::ZERO;
                for _ in 0..iters {
                    for v in 0..4 {
                        let v = (v + round) % 4;
                        let start = std::time::Instant::now();
                        match v {
                            0 => by_frame(&mut cpu, &mut out),
                            1 | 2 => {
                                gpu.set_gpu_resident(v == 2);
                                by_frame(&mut gpu, &mut out);
                            }
                            _ => {
                                gpu.set_gpu_resident(true);
                                gpu.render_sequence(times.len(), &s, frame, &mut out, |_, out| {
                                    black_box(&out.rgba8);
                                    Ok::<(), std::convert::Infallible>(())
                                })
                                .expect("sequence");
                            }
                        }
                        let took = start.elapsed();
                        runs[v].push(took.as_secs_f64());
                        total += took;
                    }
                    round += 1;
                }
                total
            });
        });
        group.finish();
        let median = |v: &[f64]| {
            let mut v = v.to_vec();
            v.sort_by(f64::total_cmp);
            v.get(v.len() / 2).copied().unwrap_or(f64::NAN)
        };
        let names = [
            "cpu_frames",
            "gpu_frames_uploading",
            "gpu_frames_resident",
            "gpu_sequence",
        ];
        for (name, v) in names.iter().zip(&runs) {
            eprintln!(
                "{group_name}/{name}: median {:.1} ms over {} runs",
                median(v) * 1e3,
                v.len(),
            );
        }
        // Per-round ratios (the same round, so about the same load) to the uploading frames.
        let ratio = |k: usize| {
            let r: Vec<f64> = runs[k].iter().zip(&runs[1]).map(|(a, b)| a / b).collect();
            median(&r)
        };
        eprintln!(
            "{group_name}: median per-round ratio to gpu_frames_uploading: resident {:.3}, \
             sequence {:.3}, cpu {:.3}",
            ratio(2),
            ratio(3),
            ratio(0)
        );
    }

    // One frame's parts, host vertices posed on the CPU.
    let posed = cpu
        .pose(&PoseRequest::new(&clips, 0.5), method)
        .expect("pose")
        .to_vec();
    let items = draw_items(&rig, &posed);
    let points: Vec<Vec3> = posed
        .iter()
        .flat_map(|p| p.positions.iter().copied())
        .collect();
    let view = Camera::frame(
        &Aabb::from_points(&points),
        &Framing::default(),
        settings.width,
        settings.height,
    )
    .and_then(|camera| camera.view(settings.width, settings.height))
    .expect("camera");
    let mut renderer = GpuRenderer::new(&ctx).expect("GPU pipelines");
    let mut group = c.benchmark_group("frame_parts/fox");
    group.sample_size(10);
    for (cut, label) in [(Some(FramePass::Clear), "clear_"), (None, "full_")] {
        renderer.set_stop_after(cut);
        group.bench_function(format!("{label}uploading"), |b| {
            b.iter(|| {
                renderer
                    .render_into(&ctx, black_box(&items), &view, &settings, &mut out)
                    .expect("GPU render");
            });
        });
        group.bench_function(format!("{label}resident"), |b| {
            let mut sequence = renderer.sequence(&ctx, &rig.images);
            b.iter(|| {
                sequence
                    .submit(black_box(&items), &view, &settings)
                    .expect("submit");
                sequence.finish(&mut out).expect("finish")
            });
        });
        group.bench_function(format!("{label}without_readback"), |b| {
            b.iter(|| {
                renderer
                    .render_without_readback(&ctx, black_box(&items), &view, &settings)
                    .expect("GPU render");
            });
        });
    }
    group.finish();
}

criterion_group!(benches, skinning, frames, sequences);
criterion_main!(benches);
