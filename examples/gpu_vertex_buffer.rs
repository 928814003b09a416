//! Embedding example: skin a glTF model on the GPU with [`GpuSkinner`] and draw its output
//! buffers with an ordinary wgpu render pipeline (vertex + fragment shader, depth buffer)
//! into an offscreen texture, then write a PNG.
//!
//! ```text
//! cargo run --example gpu_vertex_buffer -- [MODEL.glb] [OUT.png] [TIME]
//! ```
//!
//! Defaults: `CesiumMan` from `../shared/gltf/samples`, `target/gpu_vertex_buffer.png`, the
//! middle of the first clip. The skinned buffers are bound as vertex buffers as they are:
//! no copy, no readback (the camera framing reads them back once, for the bounds only).

use std::path::PathBuf;

use anyhow::{bail, Context, Result};
use glam::{Mat4, Vec3};
use rigblend::anim::{ClipWeight, Evaluator, PoseRequest};
use rigblend::gpu::GpuContext;
use rigblend::scene::Topology;
use rigblend::skin::SkinningMethod;
use rigblend::skin::{GpuSkinner, SkinnedVertex};
use wgpu::util::DeviceExt;

const WIDTH: u32 = 512;
const HEIGHT: u32 = 512;

/// Lambert shading with one directional light plus ambient; normals may be zero (models
/// without normals) and are then lit by the ambient term only.
const DRAW_WGSL: &str = r"
struct View { view_proj: mat4x4<f32>, light_dir: vec4<f32> }
@group(0) @binding(0) var<uniform> view: View;

struct VsOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) normal: vec3<f32>,
}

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
    if dot(n, n) > 0.0 {
        n = normalize(n);
    }
    if !front {
        n = -n;
    }
    let lambert = max(dot(n, -view.light_dir.xyz), 0.0);
    let c = vec3<f32>(0.8, 0.75, 0.7) * (0.25 + 0.75 * lambert);
    return vec4<f32>(c, 1.0);
}
";

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct ViewUniform {
    view_proj: [f32; 16],
    light_dir: [f32; 4],
}

/// Right-handed perspective projection onto wgpu's depth range `[0, 1]`.
fn perspective(fov_y: f32, aspect: f32, near: f32, far: f32) -> Mat4 {
    let f = 1.0 / (0.5 * fov_y).tan();
    Mat4::from_cols(
        glam::Vec4::new(f / aspect, 0.0, 0.0, 0.0),
        glam::Vec4::new(0.0, f, 0.0, 0.0),
        glam::Vec4::new(0.0, 0.0, far / (near - far), -1.0),
        glam::Vec4::new(0.0, 0.0, near * far / (near - far), 0.0),
    )
}

/// Right-handed view matrix looking from `eye` at `target`.
fn look_at(eye: Vec3, target: Vec3, up: Vec3) -> Mat4 {
    let f = (target - eye).normalize();
    let s = f.cross(up).normalize();
    let u = s.cross(f);
    Mat4::from_cols(
        glam::Vec4::new(s.x, u.x, -f.x, 0.0),
        glam::Vec4::new(s.y, u.y, -f.y, 0.0),
        glam::Vec4::new(s.z, u.z, -f.z, 0.0),
        glam::Vec4::new(-s.dot(eye), -u.dot(eye), f.dot(eye), 1.0),
    )
}

fn main() -> Result<()> {
    let mut args = std::env::args().skip(1);
    let model = args.next().map(PathBuf::from).unwrap_or_else(|| {
        PathBuf::from(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../shared/gltf/samples/CesiumMan/glTF-Binary/CesiumMan.glb"
        ))
    });
    let out_path = args
        .next()
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from("target/gpu_vertex_buffer.png"));
    let time: Option<f32> = args
        .next()
        .map(|t| t.parse().context("TIME must be a number"))
        .transpose()?;

    let rig =
        rigblend::import::load(&model).with_context(|| format!("loading {}", model.display()))?;
    let ctx = GpuContext::new_blocking()?;
    println!("adapter: {}", ctx.adapter.name);

    // Pose on the CPU (animation always is), skin on the GPU.
    let clips: Vec<ClipWeight> = if rig.clips.is_empty() {
        Vec::new()
    } else {
        vec![ClipWeight {
            clip: 0,
            weight: 1.0,
        }]
    };
    let time = time.unwrap_or_else(|| rig.clips.first().map_or(0.0, |c| 0.5 * (c.start + c.end)));
    let mut evaluator = Evaluator::new(&rig);
    let frame = evaluator.evaluate(&rig, &PoseRequest::new(&clips, time))?;
    let mut skinner = GpuSkinner::new(&ctx, &rig)?;
    skinner.skin(&ctx, frame, SkinningMethod::Dqs)?;

    // Frame the camera on the skinned bounds (the one readback of this example).
    let (mut lo, mut hi) = (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN));
    for vertices in skinner.read_back(&ctx)? {
        for v in vertices {
            let p = Vec3::from_slice(&v.position[..3]);
            lo = lo.min(p);
            hi = hi.max(p);
        }
    }
    if lo.x > hi.x {
        bail!("{} has no vertices in its default scene", model.display());
    }
    let center = 0.5 * (lo + hi);
    let radius = (0.5 * (hi - lo).length()).max(1e-3);
    let fov = 40f32.to_radians();
    let distance = radius / (0.5 * fov).sin() * 1.1;
    let eye = center + Vec3::new(0.6, 0.35, 1.0).normalize() * distance;
    let view_proj = perspective(
        fov,
        WIDTH as f32 / HEIGHT as f32,
        distance * 0.05,
        distance * 3.0,
    ) * look_at(eye, center, Vec3::Y);
    let view = ViewUniform {
        view_proj: view_proj.to_cols_array(),
        light_dir: Vec3::new(-0.4, -0.8, -0.5)
            .normalize()
            .extend(0.0)
            .to_array(),
    };

    let device = &ctx.device;
    let view_buffer = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some("example view"),
        contents: bytemuck::bytes_of(&view),
        usage: wgpu::BufferUsages::UNIFORM,
    });
    let bind_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some("example view layout"),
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
        label: Some("example view bind group"),
        layout: &bind_layout,
        entries: &[wgpu::BindGroupEntry {
            binding: 0,
            resource: view_buffer.as_entire_binding(),
        }],
    });
    let shader = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some("example draw shader"),
        source: wgpu::ShaderSource::Wgsl(DRAW_WGSL.into()),
    });
    let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some("example pipeline layout"),
        bind_group_layouts: &[Some(&bind_layout)],
        immediate_size: 0,
    });
    let color_format = wgpu::TextureFormat::Rgba8UnormSrgb;
    let depth_format = wgpu::TextureFormat::Depth32Float;
    let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some("example draw pipeline"),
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
        multisample: Default::default(),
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
        width: WIDTH,
        height: HEIGHT,
        depth_or_array_layers: 1,
    };
    let texture = |label, format, usage| {
        device.create_texture(&wgpu::TextureDescriptor {
            label: Some(label),
            size: extent,
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format,
            usage,
            view_formats: &[],
        })
    };
    let color = texture(
        "example color",
        color_format,
        wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
    );
    let depth = texture(
        "example depth",
        depth_format,
        wgpu::TextureUsages::RENDER_ATTACHMENT,
    );
    let color_view = color.create_view(&Default::default());
    let depth_view = depth.create_view(&Default::default());

    // One index buffer per triangle primitive, in the skinner's output order.
    let index_buffers: Vec<Option<(wgpu::Buffer, u32)>> = skinner
        .outputs()
        .map(|(_, mesh, primitive, _, _)| {
            let prim = &rig.meshes[mesh].primitives[primitive];
            (prim.topology == Topology::Triangles && !prim.indices.is_empty()).then(|| {
                let buffer = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some("example indices"),
                    contents: bytemuck::cast_slice(&prim.indices),
                    usage: wgpu::BufferUsages::INDEX,
                });
                (buffer, prim.indices.len() as u32)
            })
        })
        .collect();

    let padded_row = (WIDTH * 4).next_multiple_of(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT);
    let readback = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("example readback"),
        size: u64::from(padded_row * HEIGHT),
        usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
        mapped_at_creation: false,
    });
    let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
        label: Some("example draw"),
    });
    {
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("example pass"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: &color_view,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(wgpu::Color {
                        r: 0.05,
                        g: 0.06,
                        b: 0.08,
                        a: 1.0,
                    }),
                    store: wgpu::StoreOp::Store,
                },
            })],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: &depth_view,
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
        pass.set_pipeline(&pipeline);
        pass.set_bind_group(0, &bind_group, &[]);
        for ((_, _, _, vertices, _), indices) in skinner.outputs().zip(&index_buffers) {
            let Some((indices, count)) = indices else {
                continue;
            };
            pass.set_vertex_buffer(0, vertices.slice(..));
            pass.set_index_buffer(indices.slice(..), wgpu::IndexFormat::Uint32);
            pass.draw_indexed(0..*count, 0, 0..1);
        }
    }
    encoder.copy_texture_to_buffer(
        wgpu::TexelCopyTextureInfo {
            texture: &color,
            mip_level: 0,
            origin: wgpu::Origin3d::ZERO,
            aspect: wgpu::TextureAspect::All,
        },
        wgpu::TexelCopyBufferInfo {
            buffer: &readback,
            layout: wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(padded_row),
                rows_per_image: Some(HEIGHT),
            },
        },
        extent,
    );
    ctx.queue.submit([encoder.finish()]);
    let (tx, rx) = std::sync::mpsc::channel();
    readback.slice(..).map_async(wgpu::MapMode::Read, move |r| {
        let _ = tx.send(r);
    });
    ctx.wait("drawing the skinned buffers")?;
    rx.recv().context("map callback")??;
    let mut rgba = Vec::with_capacity((WIDTH * HEIGHT * 4) as usize);
    {
        let mapped = readback.slice(..).get_mapped_range()?;
        for row in mapped.chunks(padded_row as usize) {
            rgba.extend_from_slice(&row[..(WIDTH * 4) as usize]);
        }
    }
    readback.unmap();
    if let Some(dir) = out_path.parent() {
        std::fs::create_dir_all(dir).ok();
    }
    image::save_buffer(&out_path, &rgba, WIDTH, HEIGHT, image::ColorType::Rgba8)
        .with_context(|| format!("writing {}", out_path.display()))?;
    println!(
        "skinned {} primitives on the GPU at t = {time:.3}, drew them, wrote {}",
        skinner.outputs().len(),
        out_path.display()
    );
    Ok(())
}
