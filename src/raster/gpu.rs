//! The GPU render path: raster, shading and downsampling as wgpu compute passes.
//!
//! [`GpuRenderer`] implements `docs/render-spec.md`, the same rules as
//! [`crate::raster::render_cpu`], so the two agree pixel for pixel wherever the f32 rounding
//! before the snap and in shading agrees. One frame is one submission of these passes:
//!
//! ```text
//!  upload (vertices, indices, items, UVs/colours, texels) ─┐   GPU-skinned vertex buffers
//!                                                         ▼   (copied in the same encoder)
//!  clear ─▶ project + snap ─▶ bin setup ─▶ bin scan ─▶ bin fill ─▶ raster ─▶ shade + resolve
//!  (vis = u64::MAX)  per vertex   per triangle  one group   per triangle  per bin job  per pixel
//!                                                                         ─▶ copy to MAP_READ
//! ```
//!
//! One-layer frames shade and resolve in one pass (`shade_pixels`): each invocation takes
//! one output pixel, reads its ssaa² keys into a mask of the covered samples, shades those
//! in a loop over the mask (so a vector of llvmpipe lanes with nothing covered shades
//! nothing) and writes the resolved RGBA8 pixel, with no per-sample colour buffer and no
//! downsample pass.
//!
//! The raster is binned (`docs/render-spec.md`, "the binned raster"): each triangle is
//! clipped and set up once and its setups counted into [`BIN`]-square screen bins, a
//! one-workgroup scan gives each bin's list offset and its jobs of up to 512 entries, a fill
//! pass writes the lists, and one workgroup per job rasters its entries, each within the bin
//! (indirect dispatches the scan writes): an entry with a small box by the invocation that
//! took it, one whose box in the bin has more than `BIN_SHARED_AREA` samples by the whole
//! workgroup after a barrier. The setup pass flags the bins holding such an entry, and the
//! scan lists the two classes of bins apart, each rastered by its own pipeline: the flagged
//! (shared) bins by the one with the workgroup list and barrier, the others (plain) by entry
//! points without them (`bin_raster_key_plain`, ...), whose barrier (and workgroup memory,
//! which wgpu zero-initialises behind a barrier of its own) llvmpipe would otherwise run in
//! every bin. A frame whose lists overflow the entry buffer is
//! rendered again with room for the total its scan reported. [`RasterMode::Tiled`] keeps the
//! raster it replaced: one invocation per (triangle, tile): the triangle's clamped sample
//! bounding box is cut into [`RASTER_TILE`]-square tiles and dispatch z is the tile index,
//! so that no invocation loops long enough for llvmpipe to end its loops early (see
//! [`RASTER_TILE`]); it redoes the clip and setup in each of the frame's tiles, which made
//! it slow once the near-plane clip was added to that setup.
//!
//! The raster keeps the minimum `(depth << 32) | triangle_id` per sample: one 64-bit `atomicMin` where the
//! device has `SHADER_INT64_ATOMIC_MIN_MAX`, otherwise (or when forced with
//! [`GpuRenderer::set_force_two_pass`]) two 32-bit passes over the same buffer (the minimum
//! depth in each key's high word, then the minimum id at that depth in its low word).
//!
//! A frame with GPU-skinned vertices ([`Vertices::Device`]) has its raster work (see
//! [`super::frame_raster_work`]) summed on the GPU by the bin setup pass (tiled: a
//! `raster_work` pass between projection and raster); the raster passes skip the frame
//! when the sum exceeds [`super::RenderLimits::max_raster_work`], and the host, mapping the 8-byte counter in
//! the same wait as the image, returns [`super::RenderError::RasterWork`]. Host-vertex
//! frames were already counted by [`validate_frame`] and skip that pass.
//!
//! The shade pass is built per set of material features the frame's items use
//! (`SHADE_FEATURES`, see `shade_features`; pipelines are made on first use and kept), with
//! the code of the others compiled out: llvmpipe (lavapipe) runs both sides of every branch
//! under a lane mask, so a texture kind no item has cost as much as one every item has. In
//! the binned raster, `bin_setup` stores each triangle's facing and swap with its setup and
//! notes whether it clipped any triangle at the near plane; `bin_scan` then gives the
//! shade pass's workgroups either to the variant that reads the stored setups or, when a
//! triangle was clipped, to the one that redoes the clip and setup per sample (two indirect
//! dispatches, one of them empty), over only the bins whose lists have entries (the scan
//! lists them; the samples of the others are background, and `shade_background` writes
//! their pixels without reading the keys; peeled and tiled frames shade every bin). `bin_setup` itself has
//! a variant without the near-plane
//! clip (`BIN_SETUP_CLIP` false): the project pass flags any vertex behind the near plane,
//! and `bin_setup_args` gives the workgroups to the clipping variant only then. Every
//! variant computes the same values for the samples it shades; only code no sample of the
//! frame reaches is left out.
//!
//! Readback goes through storage buffers, not textures: the image is a tightly packed
//! `array<u32>` of RGBA8 pixels and the visibility buffer an array of u64, so there is no
//! `bytes_per_row` padding to strip (texture copies would need rows padded to
//! `COPY_BYTES_PER_ROW_ALIGNMENT`).
//!
//! A frame with `MASK` or `BLEND` materials is depth peeled (spec "Alpha"): the first
//! submission's passes run with `frame.peel = 1`, so the raster keeps only keys at or above
//! each sample's `lower` bound (0 for layer 1) and `shade` (one invocation per sample)
//! composites the layer into
//! `accum` and sets the next bound; after layer 1 the visibility buffer is copied out, then
//! `clear ─▶ raster ─▶ shade` runs for each further layer up to
//! [`super::shade::MAX_LAYERS`] (binned, behind `peel_gate_args`, which narrows the bin
//! lists to the bins in which the shade before left a sample open and gives the layer's
//! clear (`clear_bins`), raster and shade workgroups over those bins only, none once every
//! sample is closed, where the CPU stops its layers),
//! and the downsample turns each sample's compositing into its levels (counting the samples
//! left open) and resolves them per pixel. Frames without such materials record exactly
//! the passes above.
//!
//! Buffers grow to the largest frame seen and are reused (never shrunk); bind groups are
//! rebuilt only when a buffer grows. What a frame uploads:
//!
//! - host vertices and the frame uniform, every frame (GPU-skinned ranges are copied from
//!   their buffers instead);
//! - indices, item records and attributes (UVs, colours, tangents) only when their staged
//!   bytes differ from the last upload (compared exactly, so never stale);
//! - texels and mips: a plain [`GpuRenderer::render`] uploads each image with its frame,
//!   since its caller may change an image in between; a [`GpuSequence`] (and the frame
//!   pipeline, [`crate::pipeline`]) *pins* an image list, and images of that list are
//!   uploaded once, on first use, and kept resident while it stays pinned (see `Resident`
//!   for the keying: the list is borrowed unchanged for the pin's life, an image's key is its
//!   index in it).
//!
//! A sequence keeps two frames in flight: frame k + 1 is submitted before frame k is waited
//! for ([`GpuContext::wait_for`] its submission only) and copied out, each frame into its own
//! readback slot.

use super::wgsl::{
    self, FrameUniform, ItemUniform, BIN, BIN_ARRAYS, BIN_HEADER, DISPATCH_ROW, FLAG_BLEND,
    FLAG_COLORS, FLAG_DOUBLE_SIDED, FLAG_FLIP_WINDING, FLAG_MASK, FLAG_NEAREST, FLAG_NORMALS,
    FLAG_TEXTURE, FLAG_UVS, LUT_WORDS, PIXEL_TILE, RASTER_TILE, SHADE_BASE_TEXTURE, SHADE_CLIP,
    SHADE_COLORS, SHADE_EMISSIVE_MAP, SHADE_FACE_NORMAL, SHADE_METAL_ROUGH_MAP, SHADE_NORMAL_MAP,
    SHADE_OCCLUSION_MAP, SHADE_PBR, SHADE_PEEL, SHADE_TRANSPARENT, WORKGROUP,
};
use super::{
    srgb, validate_frame, Background, DrawItem, FrameSettings, RenderOutput, Vertices, View,
};
use crate::gpu::{GpuContext, GpuError};
use crate::scene::{AlphaMode, Filter, MinFilter, TextureRef, UvTransform, Wrap};

use super::shade::{Sampler, MAX_LAYERS};

/// Bytes of one vertex in the GPU skinner's layout (`SkinnedVertex`).
pub const SKINNED_VERTEX_BYTES: u64 = 32;
/// Bytes of one snapped vertex (WGSL `Projected`).
const PROJECTED_BYTES: u64 = 32;

/// How the raster keeps the per-sample minimum key.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum VisibilityPath {
    /// One 64-bit `atomicMin` per covered sample (`SHADER_INT64_ATOMIC_MIN_MAX`).
    Atomic64,
    /// Two 32-bit passes: minimum depth, then minimum id at that depth.
    TwoPass32,
}

/// The WGSL minification filter code (`sample_texture_lod` in `shade.wgsl`).
fn min_filter_code(filter: MinFilter) -> u32 {
    match filter {
        MinFilter::Nearest => 0,
        MinFilter::Linear => 1,
        MinFilter::NearestMipmapNearest => 2,
        MinFilter::LinearMipmapNearest => 3,
        MinFilter::NearestMipmapLinear => 4,
        MinFilter::LinearMipmapLinear => 5,
    }
}

/// The WGSL `wrap` mode code.
fn wrap_code(wrap: Wrap) -> u32 {
    match wrap {
        Wrap::Repeat => 0,
        Wrap::MirroredRepeat => 1,
        Wrap::ClampToEdge => 2,
    }
}

/// The spec's 16-bit linear quantisation `u32(floor(clamp(c, 0, 1) * 65535 + 0.5))`.
fn quantise(c: f32) -> u32 {
    (c.clamp(0.0, 1.0) * 65535.0 + 0.5).floor() as u32
}

/// A storage buffer that grows (never shrinks) and remembers its capacity.
struct GrowBuffer {
    label: &'static str,
    usage: wgpu::BufferUsages,
    buffer: wgpu::Buffer,
    capacity: u64,
}

impl GrowBuffer {
    fn new(device: &wgpu::Device, label: &'static str, usage: wgpu::BufferUsages) -> Self {
        let capacity = 256;
        Self {
            label,
            usage,
            buffer: Self::create(device, label, usage, capacity),
            capacity,
        }
    }

    fn create(
        device: &wgpu::Device,
        label: &'static str,
        usage: wgpu::BufferUsages,
        size: u64,
    ) -> wgpu::Buffer {
        device.create_buffer(&wgpu::BufferDescriptor {
            label: Some(label),
            size,
            usage,
            mapped_at_creation: false,
        })
    }

    /// Makes room for `bytes`; `true` when the buffer was replaced (bind groups are stale).
    fn ensure(&mut self, ctx: &GpuContext, bytes: u64) -> Result<bool, GpuError> {
        let bytes = bytes.max(16).next_multiple_of(16);
        if bytes <= self.capacity {
            return Ok(false);
        }
        ctx.check_storage_size(self.label, bytes)?;
        // Grow geometrically so a slowly growing animation does not reallocate every frame
        // (but never past the device limit that `bytes` already fits in).
        let limit = ctx
            .limits
            .max_storage_buffer_binding_size
            .min(ctx.limits.max_buffer_size);
        let grown = (self.capacity.saturating_mul(3) / 2).next_multiple_of(16);
        let size = bytes.max(grown.min(limit));
        self.buffer = Self::create(&ctx.device, self.label, self.usage, size);
        self.capacity = self.buffer.size();
        Ok(true)
    }
}

/// The binding kinds of the shaders' `@group(0)`.
#[derive(Clone, Copy)]
enum Slot {
    Uniform,
    Read,
    ReadWrite,
}

/// A compute pipeline with its explicit bind group layout and binding numbers.
struct Pass {
    pipeline: wgpu::ComputePipeline,
    layout: wgpu::BindGroupLayout,
    bindings: &'static [(u32, Slot)],
    bind_group: Option<wgpu::BindGroup>,
}

const CLEAR_BINDINGS: &[(u32, Slot)] = &[(0, Slot::Uniform), (5, Slot::ReadWrite)];
const PROJECT_BINDINGS: &[(u32, Slot)] = &[
    (0, Slot::Uniform),
    (1, Slot::Read),
    (2, Slot::ReadWrite),
    (15, Slot::ReadWrite),
];
const RASTER_BINDINGS: &[(u32, Slot)] = &[
    (0, Slot::Uniform),
    (2, Slot::ReadWrite),
    (3, Slot::Read),
    (4, Slot::Read),
    (5, Slot::ReadWrite),
    (10, Slot::ReadWrite),
    (11, Slot::ReadWrite),
];
const WORK_BINDINGS: &[(u32, Slot)] = &[
    (0, Slot::Uniform),
    (2, Slot::ReadWrite),
    (3, Slot::Read),
    (4, Slot::Read),
    (10, Slot::ReadWrite),
];
const BIN_SETUP_BINDINGS: &[(u32, Slot)] = &[
    (0, Slot::Uniform),
    (2, Slot::ReadWrite),
    (3, Slot::Read),
    (4, Slot::Read),
    (10, Slot::ReadWrite),
    (14, Slot::ReadWrite),
    (15, Slot::ReadWrite),
];
const BIN_SETUP_ARGS_BINDINGS: &[(u32, Slot)] = &[
    (0, Slot::Uniform),
    (15, Slot::ReadWrite),
    (17, Slot::ReadWrite),
];
const PEEL_GATE_BINDINGS: &[(u32, Slot)] = &[
    (0, Slot::Uniform),
    (15, Slot::ReadWrite),
    (18, Slot::ReadWrite),
];
const CLEAR_BINS_BINDINGS: &[(u32, Slot)] = &[
    (0, Slot::Uniform),
    (5, Slot::ReadWrite),
    (15, Slot::ReadWrite),
];
const BIN_SCAN_BINDINGS: &[(u32, Slot)] = &[
    (0, Slot::Uniform),
    (15, Slot::ReadWrite),
    (17, Slot::ReadWrite),
];
const BIN_FILL_BINDINGS: &[(u32, Slot)] = &[
    (0, Slot::Uniform),
    (14, Slot::ReadWrite),
    (15, Slot::ReadWrite),
    (16, Slot::ReadWrite),
];
const BIN_RASTER_BINDINGS: &[(u32, Slot)] = &[
    (0, Slot::Uniform),
    (5, Slot::ReadWrite),
    (10, Slot::ReadWrite),
    (11, Slot::ReadWrite),
    (14, Slot::ReadWrite),
    (15, Slot::ReadWrite),
    (16, Slot::ReadWrite),
];
/// Bytes of one stored setup (WGSL `SetupRecord`); each triangle has two slots.
const SETUP_RECORD_BYTES: u64 = 40;
/// Bytes of the bin state header copied back to the host (total, jobs, overflow, unused).
const BIN_HEADER_BYTES: u64 = BIN_HEADER as u64 * 4;
/// Bytes of the raster work counter (WGSL `work`, a u64 as two u32 words).
const WORK_BYTES: u64 = 8;
const SHADE_BINDINGS: &[(u32, Slot)] = &[
    (0, Slot::Uniform),
    (1, Slot::Read),
    (2, Slot::ReadWrite),
    (3, Slot::Read),
    (4, Slot::Read),
    (5, Slot::Read),
    (6, Slot::Read),
    (7, Slot::Read),
    (9, Slot::ReadWrite),
    (11, Slot::ReadWrite),
    (12, Slot::ReadWrite),
    (13, Slot::ReadWrite),
    (14, Slot::ReadWrite),
    (15, Slot::ReadWrite),
];
const SHADE_BACKGROUND_BINDINGS: &[(u32, Slot)] = &[
    (0, Slot::Uniform),
    (7, Slot::Read),
    (9, Slot::ReadWrite),
    (15, Slot::ReadWrite),
];
/// Bytes of the unresolved-sample counter (WGSL `unresolved`, one u32).
const UNRESOLVED_BYTES: u64 = 4;
const DOWNSAMPLE_BINDINGS: &[(u32, Slot)] = &[
    (0, Slot::Uniform),
    (7, Slot::Read),
    (9, Slot::ReadWrite),
    (11, Slot::ReadWrite),
    (12, Slot::ReadWrite),
    (13, Slot::ReadWrite),
];

/// Bytes of the indirect dispatch arguments `bin_scan` and `bin_setup_args` write (WGSL
/// `bin_dispatch`): the binned raster's of the plain class, the shade pass's without and with
/// [`SHADE_CLIP`], `bin_setup`'s without and with the near-plane clip, `shade_background`'s,
/// then the binned raster's of the shared class.
const BIN_DISPATCH_BYTES: u64 = 112;
/// Offset in `bin_dispatch` of the binned raster of the plain class (bins none of whose
/// entries has more than `BIN_SHARED_AREA` samples in it).
const PLAIN_RASTER_ARGS: u64 = 0;
/// Offset in `bin_dispatch` of the binned raster of the shared class (the other bins with
/// entries).
const SHARED_RASTER_ARGS: u64 = 96;
/// Offset in `bin_dispatch` of `shade_background` (the bins without entries).
const SHADE_BACKGROUND_ARGS: u64 = 80;
/// Offset in `bin_dispatch` of `bin_setup` without the near-plane clip.
const BIN_SETUP_PLAIN_ARGS: u64 = 48;
/// Offset in `bin_dispatch` of `bin_setup` with the near-plane clip.
const BIN_SETUP_CLIP_ARGS: u64 = 64;
/// Offset in `bin_dispatch` of the shade pass without [`SHADE_CLIP`].
const SHADE_PLAIN_ARGS: u64 = 16;
/// Offset in `bin_dispatch` of the shade pass with [`SHADE_CLIP`].
const SHADE_CLIP_ARGS: u64 = 32;

/// Bytes of the gate of a binned depth-peeled frame's further layers (WGSL `peel_gate`):
/// what `peel_gate_args` writes for the next layer, the dispatches of `bin_dispatch`'s
/// layout (at its offsets from [`GATED_BIN_ARGS`]) over the bins taking part in the layer,
/// then their visibility clear's (`clear_bins`). A buffer of its own, not part of
/// `bin_dispatch` or `bin_state`: a pass may not bind the buffer its indirect dispatch reads.
const PEEL_GATE_BYTES: u64 = BIN_DISPATCH_BYTES + 16;
/// Offset in `peel_gate` of its dispatches in `bin_dispatch`'s layout (raster and shade).
const GATED_BIN_ARGS: u64 = 0;
/// Offset in `peel_gate` of the layer's visibility clear.
const GATED_CLEAR_ARGS: u64 = GATED_BIN_ARGS + BIN_DISPATCH_BYTES;

/// The workgroups (x, y) of a dispatch of `invocations` (x and y, see WGSL `linear_index`),
/// or [`GpuError::OverLimit`] past the device's limit (`layers` is dispatch z).
fn dispatch_size(
    ctx: &GpuContext,
    what: &str,
    invocations: u32,
    layers: u32,
) -> Result<(u32, u32), GpuError> {
    let groups = invocations.div_ceil(WORKGROUP);
    let x = groups.min(DISPATCH_ROW);
    let y = groups.div_ceil(x.max(1));
    let limit = ctx.limits.max_compute_workgroups_per_dimension;
    if x > limit || y > limit || layers > limit {
        return Err(GpuError::OverLimit {
            what: what.to_string(),
            requested: u64::from(x.max(y).max(layers)),
            limit: u64::from(limit),
        });
    }
    Ok((x, y))
}

/// The workgroups (x, y) of a 2D dispatch of [`PIXEL_TILE`]-square workgroups over a
/// `width × height` grid, or [`GpuError::OverLimit`] past the device's limit.
fn tile_groups(
    ctx: &GpuContext,
    what: &str,
    width: u32,
    height: u32,
) -> Result<(u32, u32), GpuError> {
    let x = width.div_ceil(PIXEL_TILE);
    let y = height.div_ceil(PIXEL_TILE);
    let limit = ctx.limits.max_compute_workgroups_per_dimension;
    if x > limit || y > limit {
        return Err(GpuError::OverLimit {
            what: what.to_string(),
            requested: u64::from(x.max(y)),
            limit: u64::from(limit),
        });
    }
    Ok((x, y))
}

/// The workgroups (x, y) of the shade pass over every bin: a row of
/// [`wgsl::shade_tiles`] per bin, one sample per invocation in depth-peeled frames (WGSL
/// `shade`), one pixel per invocation otherwise (`shade_pixels`), or
/// [`GpuError::OverLimit`] past the device's limit.
fn shade_groups(ctx: &GpuContext, frame: &FrameUniform) -> Result<(u32, u32), GpuError> {
    let y = frame.bins_x.saturating_mul(frame.bins_y);
    let x = wgsl::shade_tiles(if frame.peel != 0 { 1 } else { frame.ssaa });
    let limit = ctx.limits.max_compute_workgroups_per_dimension;
    if y > limit || x > limit {
        return Err(GpuError::OverLimit {
            what: "shading".to_string(),
            requested: u64::from(y.max(x)),
            limit: u64::from(limit),
        });
    }
    Ok((x, y))
}

impl Pass {
    fn new(
        device: &wgpu::Device,
        module: &wgpu::ShaderModule,
        entry: &'static str,
        bindings: &'static [(u32, Slot)],
    ) -> Self {
        Self::with_constants(device, module, entry, bindings, &[])
    }

    /// A pass whose pipeline sets the shader's overridable constants to `constants`.
    fn with_constants(
        device: &wgpu::Device,
        module: &wgpu::ShaderModule,
        entry: &'static str,
        bindings: &'static [(u32, Slot)],
        constants: &[(&str, f64)],
    ) -> Self {
        let entries: Vec<wgpu::BindGroupLayoutEntry> = bindings
            .iter()
            .map(|&(binding, slot)| wgpu::BindGroupLayoutEntry {
                binding,
                visibility: wgpu::ShaderStages::COMPUTE,
                ty: wgpu::BindingType::Buffer {
                    ty: match slot {
                        Slot::Uniform => wgpu::BufferBindingType::Uniform,
                        Slot::Read => wgpu::BufferBindingType::Storage { read_only: true },
                        Slot::ReadWrite => wgpu::BufferBindingType::Storage { read_only: false },
                    },
                    has_dynamic_offset: false,
                    min_binding_size: None,
                },
                count: None,
            })
            .collect();
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some(entry),
            entries: &entries,
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some(entry),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some(entry),
            layout: Some(&pipeline_layout),
            module,
            entry_point: Some(entry),
            compilation_options: wgpu::PipelineCompilationOptions {
                constants,
                ..wgpu::PipelineCompilationOptions::default()
            },
            cache: None,
        });
        Self {
            pipeline,
            layout,
            bindings,
            bind_group: None,
        }
    }

    fn bind(&mut self, device: &wgpu::Device, buffers: &FrameBuffers) {
        let entries: Vec<wgpu::BindGroupEntry> = self
            .bindings
            .iter()
            .map(|&(binding, _)| wgpu::BindGroupEntry {
                binding,
                resource: buffers.by_binding(binding).as_entire_binding(),
            })
            .collect();
        self.bind_group = Some(device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: None,
            layout: &self.layout,
            entries: &entries,
        }));
    }

    /// Dispatches `invocations` (x and y, see WGSL `linear_index`) times `layers` (z).
    fn dispatch(
        &self,
        ctx: &GpuContext,
        pass: &mut wgpu::ComputePass<'_>,
        what: &str,
        invocations: u32,
        layers: u32,
    ) -> Result<(), GpuError> {
        if invocations == 0 || layers == 0 {
            return Ok(());
        }
        let (x, y) = dispatch_size(ctx, what, invocations, layers)?;
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, self.bind_group.as_ref(), &[]);
        pass.dispatch_workgroups(x, y, layers);
        Ok(())
    }

    /// Dispatches one invocation per cell of a `width × height` grid in
    /// [`PIXEL_TILE`]-square workgroups (WGSL `@workgroup_size(PIXEL_TILE, PIXEL_TILE)`).
    fn dispatch_tiles(
        &self,
        ctx: &GpuContext,
        pass: &mut wgpu::ComputePass<'_>,
        what: &str,
        width: u32,
        height: u32,
    ) -> Result<(), GpuError> {
        if width == 0 || height == 0 {
            return Ok(());
        }
        let (x, y) = tile_groups(ctx, what, width, height)?;
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, self.bind_group.as_ref(), &[]);
        pass.dispatch_workgroups(x, y, 1);
        Ok(())
    }

    /// Dispatches the shade pass over every bin of the frame ([`shade_groups`]).
    fn dispatch_bins(
        &self,
        ctx: &GpuContext,
        pass: &mut wgpu::ComputePass<'_>,
        frame: &FrameUniform,
    ) -> Result<(), GpuError> {
        let (x, y) = shade_groups(ctx, frame)?;
        if y == 0 {
            return Ok(());
        }
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, self.bind_group.as_ref(), &[]);
        pass.dispatch_workgroups(x, y, 1);
        Ok(())
    }

    /// Dispatches the workgroups an earlier pass wrote into `args` (x, y, z) at `offset`.
    fn dispatch_indirect(
        &self,
        pass: &mut wgpu::ComputePass<'_>,
        args: &wgpu::Buffer,
        offset: u64,
    ) {
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, self.bind_group.as_ref(), &[]);
        pass.dispatch_workgroups_indirect(args, offset);
    }
}

/// Every buffer of a frame, grown on demand.
struct FrameBuffers {
    frame: wgpu::Buffer,
    vertices: GrowBuffer,
    projected: GrowBuffer,
    indices: GrowBuffer,
    items: GrowBuffer,
    visibility: GrowBuffer,
    attributes: GrowBuffer,
    texels: GrowBuffer,
    pixels: GrowBuffer,
    /// Where frames are copied to be read on the host: two, so that a sequence
    /// ([`GpuSequence`]) reads frame k from one while frame k + 1 is copied into the other.
    readbacks: [ReadbackSlot; 2],
    /// Depth peeling: each sample's lower key bound (WGSL `lower`) and compositing
    /// (`accum`); grown only by frames with `MASK` or `BLEND` materials.
    lower: GrowBuffer,
    accum: GrowBuffer,
    /// Samples open after the last peeled layer (WGSL `unresolved`).
    unresolved: wgpu::Buffer,
    /// The frame's raster work counter (WGSL `work`).
    work: wgpu::Buffer,
    /// The binned raster's stored setups (WGSL `setups`, two slots per triangle).
    setups: GrowBuffer,
    /// Bin counts, offsets, cursors and first jobs after a header (WGSL `bin_state`).
    bin_state: GrowBuffer,
    /// The bins' lists of setup slots (WGSL `entries`).
    entries: GrowBuffer,
    /// The binned raster's indirect dispatch arguments (WGSL `bin_dispatch`).
    bin_dispatch: wgpu::Buffer,
    /// The further layers' dispatches of a binned depth-peeled frame (WGSL `peel_gate`).
    peel_gate: wgpu::Buffer,
}

/// The host-readable copies of one frame: the image, visibility and unresolved count, the
/// raster work counter and the bin state header.
struct ReadbackSlot {
    image: GrowBuffer,
    work: wgpu::Buffer,
    bins: wgpu::Buffer,
}

impl ReadbackSlot {
    fn new(device: &wgpu::Device) -> Self {
        use wgpu::BufferUsages as U;
        let mapped = |label, size| {
            device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size,
                usage: U::MAP_READ | U::COPY_DST,
                mapped_at_creation: false,
            })
        };
        Self {
            image: GrowBuffer::new(device, "gpu raster readback", U::MAP_READ | U::COPY_DST),
            work: mapped("gpu raster work readback", WORK_BYTES),
            bins: mapped("gpu raster bin readback", BIN_HEADER_BYTES),
        }
    }
}

impl FrameBuffers {
    fn new(device: &wgpu::Device) -> Self {
        use wgpu::BufferUsages as U;
        let storage_in = U::STORAGE | U::COPY_DST;
        Self {
            frame: device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("gpu raster frame"),
                size: std::mem::size_of::<FrameUniform>() as u64,
                usage: U::UNIFORM | U::COPY_DST,
                mapped_at_creation: false,
            }),
            vertices: GrowBuffer::new(device, "gpu raster vertices", storage_in),
            projected: GrowBuffer::new(device, "gpu raster projected", U::STORAGE),
            indices: GrowBuffer::new(device, "gpu raster indices", storage_in),
            items: GrowBuffer::new(device, "gpu raster items", storage_in),
            visibility: GrowBuffer::new(device, "gpu raster visibility", U::STORAGE | U::COPY_SRC),
            attributes: GrowBuffer::new(device, "gpu raster attributes", storage_in),
            texels: GrowBuffer::new(device, "gpu raster texels", storage_in),
            pixels: GrowBuffer::new(device, "gpu raster pixels", U::STORAGE | U::COPY_SRC),
            readbacks: [ReadbackSlot::new(device), ReadbackSlot::new(device)],
            lower: GrowBuffer::new(device, "gpu raster peel bounds", U::STORAGE | U::COPY_DST),
            accum: GrowBuffer::new(device, "gpu raster peel compositing", U::STORAGE),
            unresolved: device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("gpu raster unresolved samples"),
                size: UNRESOLVED_BYTES,
                usage: U::STORAGE | U::COPY_SRC | U::COPY_DST,
                mapped_at_creation: false,
            }),
            work: device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("gpu raster work"),
                size: WORK_BYTES,
                usage: U::STORAGE | U::COPY_SRC | U::COPY_DST,
                mapped_at_creation: false,
            }),
            setups: GrowBuffer::new(device, "gpu raster setups", U::STORAGE),
            bin_state: GrowBuffer::new(
                device,
                "gpu raster bin state",
                U::STORAGE | U::COPY_DST | U::COPY_SRC,
            ),
            entries: GrowBuffer::new(device, "gpu raster bin entries", U::STORAGE),
            bin_dispatch: device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("gpu raster bin dispatch"),
                size: BIN_DISPATCH_BYTES,
                usage: U::STORAGE | U::INDIRECT,
                mapped_at_creation: false,
            }),
            peel_gate: device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("gpu raster peel gate"),
                size: PEEL_GATE_BYTES,
                usage: U::STORAGE | U::INDIRECT,
                mapped_at_creation: false,
            }),
        }
    }

    fn by_binding(&self, binding: u32) -> &wgpu::Buffer {
        match binding {
            0 => &self.frame,
            1 => &self.vertices.buffer,
            2 => &self.projected.buffer,
            3 => &self.indices.buffer,
            4 => &self.items.buffer,
            5 => &self.visibility.buffer,
            6 => &self.attributes.buffer,
            7 => &self.texels.buffer,
            9 => &self.pixels.buffer,
            10 => &self.work,
            11 => &self.lower.buffer,
            12 => &self.accum.buffer,
            13 => &self.unresolved,
            14 => &self.setups.buffer,
            15 => &self.bin_state.buffer,
            16 => &self.entries.buffer,
            17 => &self.bin_dispatch,
            18 => &self.peel_gate,
            // The binding tables above name no other number.
            _ => unreachable!("no buffer at binding {binding}"),
        }
    }
}

/// Host-side staging reused across frames (no per-frame allocation once warm).
#[derive(Default)]
struct Staging {
    vertices: Vec<[f32; 8]>,
    indices: Vec<u32>,
    items: Vec<ItemUniform>,
    attributes: Vec<f32>,
    /// Per texture of this frame not resident: (image address, first texel word) to upload
    /// each image once.
    textures: Vec<(usize, u32)>,
    /// Texture descriptors of the maps (emissive, metallic-roughness, occlusion): (first
    /// texel word, the words of WGSL `load_tex`).
    descriptors: Vec<(u32, [u32; TEX_DESCRIPTOR_WORDS])>,
    texel_words: usize,
    /// The textures kept in the texel buffer across frames (see [`Resident`]).
    resident: Resident,
}

/// Texel data kept resident in the texel buffer across frames.
///
/// Residency is keyed by a *pinned* image list: a `&[Image]` (a rig's [`Rig::images`]) that
/// the caller guarantees unchanged while it is pinned. A [`GpuSequence`] borrows its list
/// for its whole life, so the borrow checker keeps it unchanged; [`crate::pipeline`]'s
/// frames pin their rig's list, which the pipeline borrows for its whole life. An image is
/// resident when it is an element of the pinned list (its address lies in the list), and
/// its key is its index there: a different list (another rig, or the same one pinned again
/// by a new sequence) starts the residency over, an image of another list or of none is
/// uploaded with its frame as before, and a changed material set only adds the images it
/// had not drawn yet. A plain [`GpuRenderer::render`] pins nothing and forgets the
/// residency, since nothing stops its caller from changing an image between two frames.
///
/// Layout of the texel buffer: the LUTs, then the resident images (appended as they are
/// first drawn, never moved), then the frame's own images and map descriptors.
///
/// [`Rig::images`]: crate::scene::Rig::images
#[derive(Default)]
struct Resident {
    /// The pinned list: (address, length); `None` when nothing is pinned.
    pin: Option<(usize, usize)>,
    /// Per image of the pinned list, its first texel word once it has a place.
    bases: Vec<Option<u32>>,
    /// The first texel word after the resident images.
    end: usize,
    /// Pinned images placed but not uploaded yet (new, or the texel buffer was replaced).
    pending: Vec<usize>,
}

impl Resident {
    /// Pins `images` (or nothing), starting over unless it is the list already pinned.
    fn pin(&mut self, images: Option<&[crate::scene::Image]>) {
        let key = images.map(|list| (list.as_ptr() as usize, list.len()));
        if key.is_none() || key != self.pin {
            self.pin = key;
            self.bases.clear();
            self.bases.resize(key.map_or(0, |(_, len)| len), None);
            self.pending.clear();
            self.end = LUT_WORDS;
        }
    }

    /// The index of `image` in the pinned list `images`, if it is one of its elements.
    fn index_of(images: &[crate::scene::Image], image: &crate::scene::Image) -> Option<usize> {
        let size = std::mem::size_of::<crate::scene::Image>();
        let start = images.as_ptr() as usize;
        let offset = (std::ptr::from_ref(image) as usize).checked_sub(start)?;
        let index = offset / size;
        (offset % size == 0 && index < images.len() && std::ptr::eq(&images[index], image))
            .then_some(index)
    }

    /// Gives `image` (element `index` of the pinned list) a place after the resident ones
    /// if it has none.
    fn place(&mut self, index: usize, image: &crate::scene::Image) {
        if self.bases[index].is_none() {
            self.bases[index] = Some(self.end as u32);
            self.end += image_words(image);
            self.pending.push(index);
        }
    }

    /// The resident place of `image`, when it is an element of the pinned list that
    /// [`Resident::place`] placed.
    fn lookup(&self, image: &crate::scene::Image) -> Option<u32> {
        let (start, len) = self.pin?;
        let size = std::mem::size_of::<crate::scene::Image>();
        let offset = (std::ptr::from_ref(image) as usize).checked_sub(start)?;
        if offset % size != 0 || offset / size >= len {
            return None;
        }
        self.bases[offset / size]
    }

    /// Every placed image is to be uploaded again (the texel buffer was replaced).
    fn invalidate(&mut self) {
        self.pending.clear();
        self.pending
            .extend((0..self.bases.len()).filter(|&k| self.bases[k].is_some()));
    }
}

/// Texel words of an image with its mip levels.
fn image_words(image: &crate::scene::Image) -> usize {
    image.rgba8.len() / 4 + image.mips.iter().map(|m| m.rgba8.len() / 4).sum::<usize>()
}

/// The bytes last uploaded to one of the buffers whose contents are usually the same from
/// frame to frame (indices, items, UVs and colours): a frame whose staged bytes equal them
/// skips the upload. `valid` is cleared when the buffer is replaced.
#[derive(Default)]
struct Mirror {
    bytes: Vec<u8>,
    valid: bool,
}

impl Mirror {
    /// Uploads `staged` into `buffer` unless it holds exactly these bytes already; returns
    /// the bytes written.
    fn upload<T: bytemuck::Pod>(
        &mut self,
        queue: &wgpu::Queue,
        buffer: &wgpu::Buffer,
        staged: &[T],
    ) -> u64 {
        let bytes: &[u8] = bytemuck::cast_slice(staged);
        if self.valid && self.bytes == bytes {
            return 0;
        }
        if !bytes.is_empty() {
            queue.write_buffer(buffer, 0, bytes);
        }
        self.bytes.clear();
        self.bytes.extend_from_slice(bytes);
        self.valid = true;
        bytes.len() as u64
    }
}

/// Bytes the last submitted frame uploaded, by kind (a test hook: resident data is not
/// uploaded again).
#[doc(hidden)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct FrameUploads {
    /// Texture texels and mip levels.
    pub texels: u64,
    /// Indices, item records, UVs, colours and tangents.
    pub statics: u64,
    /// Host vertices.
    pub vertices: u64,
}

/// Words of one texture descriptor in the texel buffer (WGSL `load_tex`).
const TEX_DESCRIPTOR_WORDS: usize = 8;

/// A draw item's images in staging (and upload) order: base colour, emissive,
/// metallic-roughness, occlusion, and the normal texture where it is staged.
fn item_images<'a>(item: &DrawItem<'a>) -> [Option<&'a crate::scene::Image>; 5] {
    [
        item.texture,
        item.maps.emissive,
        item.maps.metallic_roughness,
        item.maps.occlusion,
        item.maps.normal.filter(|_| applies_normal_map(item)),
    ]
}

/// Whether [`GpuRenderer`] stages `item`'s normal texture: with host normals and tangents,
/// as the CPU path applies it.
fn applies_normal_map(item: &DrawItem) -> bool {
    item.tangents.is_some() && item.normals().is_some() && item.maps.normal.is_some()
}

/// The GPU renderer: pipelines built once, buffers reused across frames.
pub struct GpuRenderer {
    clear: Pass,
    project: Pass,
    raster_work: Pass,
    raster_depth: Pass,
    raster_id: Pass,
    raster_key: Option<Pass>,
    /// `bin_setup` with the near-plane clip, and without it (`BIN_SETUP_CLIP` false) for
    /// frames with no vertex behind the near plane; `bin_setup_args` picks one on the GPU.
    bin_setup: Pass,
    bin_setup_plain: Pass,
    bin_setup_args: Pass,
    /// Before each further layer of a binned depth-peeled frame: the bin lists narrowed to
    /// the bins with a sample open and the layer's dispatches over them (none once no
    /// sample is open).
    peel_gate_args: Pass,
    /// The visibility clear of a further layer of a binned depth-peeled frame, over the
    /// bins `peel_gate_args` listed.
    clear_bins: Pass,
    bin_scan: Pass,
    bin_fill: Pass,
    /// The binned raster of the shared class (bins with an entry whose box in the bin has
    /// more than `BIN_SHARED_AREA` samples, shared out to the workgroup after a barrier)
    /// and, `_plain`, of the other bins with entries (entry points with no workgroup list
    /// and no barrier); `bin_scan` gives each its jobs.
    bin_raster_depth: Pass,
    bin_raster_id: Pass,
    bin_raster_key: Option<Pass>,
    bin_raster_depth_plain: Pass,
    bin_raster_id_plain: Pass,
    bin_raster_key_plain: Option<Pass>,
    /// The shade module and its pipelines built so far, one per set of `SHADE_FEATURES`
    /// bits (see `shade_features`).
    shade_module: wgpu::ShaderModule,
    shade: Vec<(u32, Pass)>,
    /// The background pixels of the bins without entries (binned one-layer frames), over an
    /// opaque background (`RESOLVE_TRANSPARENT` false) and over a transparent one.
    shade_background: Pass,
    shade_background_transparent: Pass,
    /// The downsample of depth-peeled frames over an opaque background
    /// (`RESOLVE_TRANSPARENT` false) and over a transparent one.
    downsample: Pass,
    downsample_transparent: Pass,
    buffers: FrameBuffers,
    staging: Staging,
    force_two_pass: bool,
    raster_mode: RasterMode,
    /// Bin list entries to make room for: the largest total a frame reported (a frame
    /// whose lists overflowed is rendered again with this many).
    bin_entries: u64,
    luts_uploaded: bool,
    /// Per-pass profiles: the last pass a one-layer frame records (all of them when `None`).
    stop_after: Option<FramePass>,
    /// Whether the last binned frame's `bin_setup` ran with the near-plane clip (its project
    /// pass flagged a vertex behind the near plane); `None` before any binned frame.
    setup_clip: Option<bool>,
    /// The last binned frame's bins with entries by class: (plain, shared); `None` before
    /// any binned frame.
    bin_classes: Option<(u32, u32)>,
    /// The bytes last uploaded to the index, item and attribute buffers.
    uploaded_indices: Mirror,
    uploaded_items: Mirror,
    uploaded_attributes: Mirror,
    /// What the last submitted frame uploaded.
    uploads: FrameUploads,
}

/// The passes of a one-layer frame in the order they run, for per-pass profiles
/// ([`GpuRenderer::set_stop_after`]): timing the frame cut after each pass in turn gives
/// each pass's cost as the difference of two neighbouring cuts. `BinScan` and `BinFill` run
/// only in the binned raster; the tiled raster's optional `raster_work` counts as `BinSetup`.
#[doc(hidden)]
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum FramePass {
    /// The visibility buffer set to `u64::MAX`.
    Clear,
    /// Projection and snap per vertex.
    Project,
    /// Clip, setup and bin counts per triangle.
    BinSetup,
    /// The one-workgroup prefix sum of the bin counts.
    BinScan,
    /// The bins' lists written.
    BinFill,
    /// The visibility pass (both passes of the 32-bit fallback).
    Raster,
    /// Shading; in one-layer frames also the resolve and sRGB encode per pixel
    /// (`shade_pixels`).
    Shade,
    /// Box downsample and sRGB encode per pixel of depth-peeled frames (nothing in
    /// one-layer frames, whose pixels `Shade` resolved; profiles cut only one-layer frames).
    Downsample,
}

impl FramePass {
    /// Every pass, in the order a frame runs them.
    pub const ALL: [Self; 8] = [
        Self::Clear,
        Self::Project,
        Self::BinSetup,
        Self::BinScan,
        Self::BinFill,
        Self::Raster,
        Self::Shade,
        Self::Downsample,
    ];
}

/// How the GPU raster finds the samples of each triangle.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RasterMode {
    /// Triangles set up once, binned into screen bins, each bin rastered by workgroups
    /// over its own list (the default).
    Binned,
    /// One invocation per (triangle, tile of the sample grid), each setting the triangle up
    /// again: the raster before binning, kept as the fallback for frames whose bin lists do
    /// not fit the device's buffers, and for same-run comparisons.
    Tiled,
}

impl GpuRenderer {
    /// Builds every pipeline for `ctx`'s device.
    ///
    /// # Errors
    /// [`GpuError::MissingFeature`] without `SHADER_INT64`; [`GpuError::Wgpu`] when a shader
    /// or pipeline fails validation on this device.
    pub fn new(ctx: &GpuContext) -> Result<Self, GpuError> {
        if !ctx.features.contains(wgpu::Features::SHADER_INT64) {
            return Err(GpuError::MissingFeature {
                adapter: ctx.adapter.name.clone(),
                feature: "SHADER_INT64",
            });
        }
        ctx.check("before building the raster pipelines")?;
        let device = &ctx.device;
        let common = wgsl::common_source();
        let module = |label: &str, body: &str| {
            device.create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some(label),
                source: wgpu::ShaderSource::Wgsl(format!("{common}\n{body}").into()),
            })
        };
        let raster = module(
            "raster.wgsl",
            include_str!("../../shaders/raster/raster.wgsl"),
        );
        let shade = module(
            "shade.wgsl",
            include_str!("../../shaders/raster/shade.wgsl"),
        );
        let (raster_key, bin_raster_key, bin_raster_key_plain) = if ctx.has_int64_atomics() {
            let atomic = module(
                "raster_atomic64.wgsl",
                include_str!("../../shaders/raster/raster_atomic64.wgsl"),
            );
            (
                Some(Pass::new(device, &atomic, "raster_key", RASTER_BINDINGS)),
                Some(Pass::new(
                    device,
                    &atomic,
                    "bin_raster_key",
                    BIN_RASTER_BINDINGS,
                )),
                Some(Pass::new(
                    device,
                    &atomic,
                    "bin_raster_key_plain",
                    BIN_RASTER_BINDINGS,
                )),
            )
        } else {
            (None, None, None)
        };
        let renderer = Self {
            clear: Pass::new(device, &raster, "clear", CLEAR_BINDINGS),
            project: Pass::new(device, &raster, "project", PROJECT_BINDINGS),
            raster_work: Pass::new(device, &raster, "raster_work", WORK_BINDINGS),
            raster_depth: Pass::new(device, &raster, "raster_depth", RASTER_BINDINGS),
            raster_id: Pass::new(device, &raster, "raster_id", RASTER_BINDINGS),
            raster_key,
            bin_setup: Pass::new(device, &raster, "bin_setup", BIN_SETUP_BINDINGS),
            bin_setup_plain: Pass::with_constants(
                device,
                &raster,
                "bin_setup",
                BIN_SETUP_BINDINGS,
                &[("BIN_SETUP_CLIP", 0.0)],
            ),
            bin_setup_args: Pass::new(device, &raster, "bin_setup_args", BIN_SETUP_ARGS_BINDINGS),
            peel_gate_args: Pass::new(device, &raster, "peel_gate_args", PEEL_GATE_BINDINGS),
            clear_bins: Pass::new(device, &raster, "clear_bins", CLEAR_BINS_BINDINGS),
            bin_scan: Pass::new(device, &raster, "bin_scan", BIN_SCAN_BINDINGS),
            bin_fill: Pass::new(device, &raster, "bin_fill", BIN_FILL_BINDINGS),
            bin_raster_depth: Pass::new(device, &raster, "bin_raster_depth", BIN_RASTER_BINDINGS),
            bin_raster_id: Pass::new(device, &raster, "bin_raster_id", BIN_RASTER_BINDINGS),
            bin_raster_key,
            bin_raster_depth_plain: Pass::new(
                device,
                &raster,
                "bin_raster_depth_plain",
                BIN_RASTER_BINDINGS,
            ),
            bin_raster_id_plain: Pass::new(
                device,
                &raster,
                "bin_raster_id_plain",
                BIN_RASTER_BINDINGS,
            ),
            bin_raster_key_plain,
            shade: Vec::new(),
            shade_background: Pass::with_constants(
                device,
                &shade,
                "shade_background",
                SHADE_BACKGROUND_BINDINGS,
                &[("RESOLVE_TRANSPARENT", 0.0)],
            ),
            shade_background_transparent: Pass::new(
                device,
                &shade,
                "shade_background",
                SHADE_BACKGROUND_BINDINGS,
            ),
            downsample: Pass::with_constants(
                device,
                &shade,
                "downsample",
                DOWNSAMPLE_BINDINGS,
                &[("RESOLVE_TRANSPARENT", 0.0)],
            ),
            downsample_transparent: Pass::new(device, &shade, "downsample", DOWNSAMPLE_BINDINGS),
            shade_module: shade,
            buffers: FrameBuffers::new(device),
            staging: Staging::default(),
            force_two_pass: false,
            raster_mode: RasterMode::Binned,
            bin_entries: 0,
            luts_uploaded: false,
            stop_after: None,
            setup_clip: None,
            bin_classes: None,
            uploaded_indices: Mirror::default(),
            uploaded_items: Mirror::default(),
            uploaded_attributes: Mirror::default(),
            uploads: FrameUploads::default(),
        };
        ctx.check("building the raster pipelines")?;
        let mut renderer = renderer;
        renderer.rebind(device);
        Ok(renderer)
    }

    /// Forces the two-pass 32-bit visibility path even where 64-bit atomics exist (tests
    /// compare both paths on one adapter).
    #[doc(hidden)]
    pub fn set_force_two_pass(&mut self, force: bool) {
        self.force_two_pass = force;
    }

    /// Chooses the binned raster (the default) or the tiled one it replaced (benchmarks
    /// compare both in one run; tests hold both to the CPU).
    #[doc(hidden)]
    pub fn set_raster_mode(&mut self, mode: RasterMode) {
        self.raster_mode = mode;
    }

    /// Records a one-layer frame's passes only up to and including `pass` (every pass when
    /// `None`, the default), for per-pass profiles in benchmarks: the frame's image is then
    /// not meaningful. Depth-peeled frames ignore it.
    #[doc(hidden)]
    pub fn set_stop_after(&mut self, pass: Option<FramePass>) {
        self.stop_after = pass;
    }

    /// Bin list entries the renderer makes room for: the largest total a binned frame's
    /// scan reported after overflowing its lists (0 before any did).
    #[doc(hidden)]
    #[must_use]
    pub fn bin_list_room(&self) -> u64 {
        self.bin_entries
    }

    /// Whether the last binned frame set its triangles up with the `bin_setup` variant that
    /// carries the near-plane clip (`true`: a vertex was behind the near plane) or with the
    /// one compiled without it (`false`); `None` before any binned frame was read back.
    #[doc(hidden)]
    #[must_use]
    pub fn last_setup_clipped(&self) -> Option<bool> {
        self.setup_clip
    }

    /// The bins with entries of the last binned frame read back, by class: those rastered
    /// by the pipeline without the shared list (no entry has more than `BIN_SHARED_AREA`
    /// samples of its box in the bin) and those rastered by the one with it; `None` before
    /// any binned frame was read back. (A frame whose lists overflowed reports the classes
    /// its scan found, though no job ran.)
    #[doc(hidden)]
    #[must_use]
    pub fn last_bin_classes(&self) -> Option<(u32, u32)> {
        self.bin_classes
    }

    /// The bytes the last submitted frame uploaded (a test hook for the resident data).
    #[doc(hidden)]
    #[must_use]
    pub fn last_uploads(&self) -> FrameUploads {
        self.uploads
    }

    /// The visibility path the next frame uses.
    #[must_use]
    pub fn visibility_path(&self) -> VisibilityPath {
        if self.raster_key.is_some() && !self.force_two_pass {
            VisibilityPath::Atomic64
        } else {
            VisibilityPath::TwoPass32
        }
    }

    fn rebind(&mut self, device: &wgpu::Device) {
        let buffers = &self.buffers;
        for pass in [
            &mut self.clear,
            &mut self.project,
            &mut self.raster_work,
            &mut self.raster_depth,
            &mut self.raster_id,
            &mut self.bin_setup,
            &mut self.bin_setup_plain,
            &mut self.bin_setup_args,
            &mut self.peel_gate_args,
            &mut self.clear_bins,
            &mut self.bin_scan,
            &mut self.bin_fill,
            &mut self.bin_raster_depth,
            &mut self.bin_raster_id,
            &mut self.bin_raster_depth_plain,
            &mut self.bin_raster_id_plain,
            &mut self.shade_background,
            &mut self.shade_background_transparent,
            &mut self.downsample,
            &mut self.downsample_transparent,
        ] {
            pass.bind(device, buffers);
        }
        for pass in [
            self.raster_key.as_mut(),
            self.bin_raster_key.as_mut(),
            self.bin_raster_key_plain.as_mut(),
        ]
        .into_iter()
        .flatten()
        .chain(self.shade.iter_mut().map(|(_, pass)| pass))
        {
            pass.bind(device, buffers);
        }
    }

    /// The index in `self.shade` of the shade pipeline for `features`, built (and bound) on
    /// first use.
    fn shade_pass(&mut self, ctx: &GpuContext, features: u32) -> Result<usize, GpuError> {
        if let Some(k) = self.shade.iter().position(|(f, _)| *f == features) {
            return Ok(k);
        }
        ctx.check("before building a shade pipeline")?;
        // Depth-peeled frames composite per sample; the others shade and resolve per pixel.
        let entry = if features & SHADE_PEEL != 0 {
            "shade"
        } else {
            "shade_pixels"
        };
        let mut pass = Pass::with_constants(
            &ctx.device,
            &self.shade_module,
            entry,
            SHADE_BINDINGS,
            &[("SHADE_FEATURES", f64::from(features))],
        );
        ctx.check("building a shade pipeline")?;
        pass.bind(&ctx.device, &self.buffers);
        self.shade.push((features, pass));
        Ok(self.shade.len() - 1)
    }

    /// Renders one frame and reads back the image and the sample-level visibility buffer.
    ///
    /// # Errors
    /// [`GpuError::Input`] for invalid items or settings (the CPU renderer's rules),
    /// [`GpuError::OverLimit`] when a buffer or dispatch exceeds the device's limits,
    /// [`GpuError::DeviceLost`], [`GpuError::Wgpu`] or [`GpuError::Readback`] from the device.
    pub fn render(
        &mut self,
        ctx: &GpuContext,
        items: &[DrawItem],
        view: &View,
        settings: &FrameSettings,
    ) -> Result<RenderOutput, GpuError> {
        let mut out = RenderOutput::default();
        self.render_into(ctx, items, view, settings, &mut out)?;
        Ok(out)
    }

    /// [`GpuRenderer::render`] into a caller-owned output whose vectors are reused (no
    /// allocation once they have reached the frame's size).
    ///
    /// # Errors
    /// As [`GpuRenderer::render`]; on error `out` is left unspecified.
    pub fn render_into(
        &mut self,
        ctx: &GpuContext,
        items: &[DrawItem],
        view: &View,
        settings: &FrameSettings,
        out: &mut RenderOutput,
    ) -> Result<(), GpuError> {
        self.render_frame(ctx, items, view, settings, Some(out), None)
    }

    /// [`GpuRenderer::render_into`] with `images` pinned (see [`Resident`]): the textures
    /// among them stay resident across calls that pin the same list. The caller guarantees
    /// the list is not changed while this renderer may keep it pinned: [`crate::pipeline`]
    /// borrows its rig for the renderer's whole life.
    pub(crate) fn render_into_pinned(
        &mut self,
        ctx: &GpuContext,
        items: &[DrawItem],
        view: &View,
        settings: &FrameSettings,
        out: &mut RenderOutput,
        images: &[crate::scene::Image],
    ) -> Result<(), GpuError> {
        self.render_frame(ctx, items, view, settings, Some(out), Some(images))
    }

    /// A sequence of frames with `images` pinned (their textures uploaded once and kept
    /// resident, see the module docs) and up to two frames in flight: frame k + 1 is
    /// submitted before frame k is waited for and read back. The images drawn need not be
    /// in `images`; those that are not are uploaded with each frame.
    pub fn sequence<'s, 'i>(
        &'s mut self,
        ctx: &'s GpuContext,
        images: &'i [crate::scene::Image],
    ) -> GpuSequence<'s, 'i> {
        // The list may have changed since an earlier pin of the same address.
        self.staging.resident.pin(None);
        GpuSequence::new(self, ctx, images)
    }

    /// [`GpuRenderer::sequence`] keeping the residency of an earlier pin of the same list
    /// (the pipeline's: its rig cannot have changed in between).
    pub(crate) fn sequence_keeping_pin<'s, 'i>(
        &'s mut self,
        ctx: &'s GpuContext,
        images: &'i [crate::scene::Image],
    ) -> GpuSequence<'s, 'i> {
        GpuSequence::new(self, ctx, images)
    }

    /// Submits and finishes one frame (reading it into `out` when given). A binned frame
    /// whose bin lists overflowed the entry buffer is rendered again once the buffer has
    /// room for the total its scan reported, or tiled when no buffer the device allows would.
    fn render_frame(
        &mut self,
        ctx: &GpuContext,
        items: &[DrawItem],
        view: &View,
        settings: &FrameSettings,
        mut out: Option<&mut RenderOutput>,
        pinned: Option<&[crate::scene::Image]>,
    ) -> Result<(), GpuError> {
        let mut binned = self.raster_mode == RasterMode::Binned;
        for _ in 0..3 {
            let how = How {
                copy_out: out.is_some(),
                binned,
                pinned,
                slot: 0,
            };
            let sizes = self.encode_and_submit(ctx, items, view, settings, how)?;
            match self.read_back(ctx, sizes, out.as_deref_mut())? {
                None => return Ok(()),
                Some(total) => {
                    // A second overflow cannot happen with room for the reported total;
                    // should it, the tiled raster needs no lists at all.
                    binned = self.bin_entries < total;
                    self.bin_entries = self.bin_entries.max(total);
                }
            }
        }
        Err(GpuError::Readback {
            what: "GPU render output".to_string(),
            message: "the binned raster overflowed its lists repeatedly".to_string(),
        })
    }

    /// Renders one frame and waits for it without reading anything back (the image stays in
    /// GPU memory; for benchmarks and for measuring the readback's share).
    ///
    /// # Errors
    /// As [`GpuRenderer::render`], without the readback errors.
    pub fn render_without_readback(
        &mut self,
        ctx: &GpuContext,
        items: &[DrawItem],
        view: &View,
        settings: &FrameSettings,
    ) -> Result<(), GpuError> {
        self.render_frame(ctx, items, view, settings, None, None)
    }

    /// Validates, uploads, records all passes (and the readback copy when `copy_out`) and
    /// submits them.
    fn encode_and_submit(
        &mut self,
        ctx: &GpuContext,
        items: &[DrawItem],
        view: &View,
        settings: &FrameSettings,
        how: How,
    ) -> Result<Submitted, GpuError> {
        let How {
            copy_out,
            binned,
            pinned,
            slot,
        } = how;
        validate_frame(items, view, settings)?;
        // Host vertices were counted against the budget by `validate_frame`; a frame with
        // GPU-skinned vertices is counted on the GPU (`raster_work`) and checked after it ran.
        let max_work = settings.limits.max_raster_work;
        let budget = items
            .iter()
            .any(|item| matches!(item.vertices, Vertices::Device { .. }))
            .then_some(max_work);
        for (index, item) in items.iter().enumerate() {
            check_device_vertices(index, item)?;
        }
        ctx.check("before a GPU render")?;
        self.stage(items, pinned)?;
        let sample_width = settings.sample_width();
        let sample_height = settings.sample_height();
        let sample_count = u64::from(sample_width) * u64::from(sample_height);
        let pixel_count = u64::from(settings.width) * u64::from(settings.height);
        let vertex_count = self.staging.vertices.len() as u64;
        let triangle_count = self.staging.indices.len() as u64 / 3;
        let to_u32 = |what: &str, n: u64| {
            u32::try_from(n).map_err(|_| GpuError::OverLimit {
                what: what.to_string(),
                requested: n,
                limit: u64::from(u32::MAX),
            })
        };
        let sample_count32 = to_u32("samples per frame", sample_count)?;
        let vis_bytes = sample_count * 8;
        let pixel_bytes = pixel_count * 4;
        // Depth peeling only for frames with translucent materials (spec "Alpha").
        let peel = items
            .iter()
            .any(|item| item.material.alpha_mode != AlphaMode::Opaque);
        let extra_bytes = if peel { UNRESOLVED_BYTES } else { 0 };
        // The binned raster's buffers: two setup slots per triangle, the bin state, and the
        // lists (room for the largest total seen, at least two entries per triangle and four
        // per bin). Where the device's buffers cannot hold them, the frame is tiled.
        let bins_x = sample_width.div_ceil(BIN);
        let bins_y = sample_height.div_ceil(BIN);
        let bin_count = u64::from(bins_x) * u64::from(bins_y);
        let bin_state_bytes = (u64::from(BIN_HEADER) + u64::from(BIN_ARRAYS) * bin_count) * 4;
        let setup_bytes = 2 * triangle_count * SETUP_RECORD_BYTES;
        let entry_words = self.bin_entries.max(2 * triangle_count + 4 * bin_count);
        let buffer_limit = ctx
            .limits
            .max_storage_buffer_binding_size
            .min(ctx.limits.max_buffer_size);
        let binned = binned
            && triangle_count > 0
            && setup_bytes <= buffer_limit
            && entry_words * 4 <= buffer_limit
            && entry_words < u64::from(u32::MAX);

        let staging = &mut self.staging;
        let b = &mut self.buffers;
        let mut grown = false;
        grown |= b
            .vertices
            .ensure(ctx, vertex_count * SKINNED_VERTEX_BYTES)?;
        grown |= b.projected.ensure(ctx, vertex_count * PROJECTED_BYTES)?;
        // A replaced buffer has lost what was uploaded to it: its mirror (or the resident
        // textures) is invalid from here on, even should this frame fail before uploading.
        if b.indices.ensure(ctx, staging.indices.len() as u64 * 4)? {
            self.uploaded_indices.valid = false;
            grown = true;
        }
        if b.items.ensure(
            ctx,
            (staging.items.len() * std::mem::size_of::<ItemUniform>()) as u64,
        )? {
            self.uploaded_items.valid = false;
            grown = true;
        }
        grown |= b.visibility.ensure(ctx, vis_bytes)?;
        if b.attributes
            .ensure(ctx, staging.attributes.len() as u64 * 4)?
        {
            self.uploaded_attributes.valid = false;
            grown = true;
        }
        let texel_grown = b.texels.ensure(ctx, staging.texel_words as u64 * 4)?;
        if texel_grown {
            staging.resident.invalidate();
        }
        grown |= texel_grown;
        grown |= b.pixels.ensure(ctx, pixel_bytes)?;
        if peel {
            grown |= b.lower.ensure(ctx, sample_count * 8)?;
            grown |= b.accum.ensure(ctx, sample_count * 16)?;
        }
        if copy_out {
            b.readbacks[slot]
                .image
                .ensure(ctx, vis_bytes + pixel_bytes + extra_bytes)?;
        }
        if binned {
            grown |= b.setups.ensure(ctx, setup_bytes)?;
            grown |= b.bin_state.ensure(ctx, bin_state_bytes)?;
            grown |= b.entries.ensure(ctx, entry_words * 4)?;
        }
        let bin_capacity = (b.entries.capacity / 4).min(u64::from(u32::MAX - 1)) as u32;
        if texel_grown || !self.luts_uploaded {
            let mut luts = [0u32; LUT_WORDS];
            for (word, value) in luts.iter_mut().zip(srgb::decode_table()) {
                *word = value.to_bits();
            }
            for (word, value) in luts[256..].iter_mut().zip(srgb::encode_table()) {
                *word = u32::from(value);
            }
            ctx.queue
                .write_buffer(&b.texels.buffer, 0, bytemuck::cast_slice(&luts));
            self.luts_uploaded = true;
        }

        let (background, background_linear, transparent) = match settings.background {
            Background::Opaque(c) => (
                [quantise(c.x), quantise(c.y), quantise(c.z), 65535],
                c.truncate().extend(0.0).to_array(),
                0,
            ),
            Background::Transparent => ([0; 4], [0.0; 4], 1),
        };
        let frame = FrameUniform {
            view_proj: view.view_proj.to_cols_array(),
            light1: view.light_dirs[0].extend(0.0).to_array(),
            light2: view.light_dirs[1].extend(0.0).to_array(),
            viewer: view.viewer_direction().extend(0.0).to_array(),
            background,
            background_linear,
            sample_width,
            sample_height,
            width: settings.width,
            height: settings.height,
            ssaa: settings.ssaa,
            vertex_count: to_u32("vertices per frame", vertex_count)?,
            triangle_count: to_u32("triangles per frame", triangle_count)?,
            item_count: staging.items.len() as u32,
            transparent,
            sample_count: sample_count32,
            pixel_count: to_u32("pixels per frame", pixel_count)?,
            raster_tiles_x: sample_width.div_ceil(RASTER_TILE),
            shading: settings.shading.code(),
            // The low and high words of the u64 budget.
            work_max_lo: max_work as u32,
            work_max_hi: (max_work >> 32) as u32,
            check_work: u32::from(budget.is_some()),
            peel: u32::from(peel),
            shade_all_bins: u32::from(!binned),
            peel_bins: u32::from(peel && binned),
            pad1: 0,
            pad2: 0,
            bins_x,
            bins_y,
            bin_capacity,
            ..FrameUniform::with_pbr_rig()
        };
        // Tiles of the whole sample grid, enough for any triangle's box: at most
        // (16384 / RASTER_TILE)^2, within the z limit of a dispatch (a test checks it).
        let raster_tiles = frame.raster_tiles_x * sample_height.div_ceil(RASTER_TILE);
        let queue = &ctx.queue;
        queue.write_buffer(&b.frame, 0, bytemuck::bytes_of(&frame));
        // Host vertices only: the ranges of GPU-skinned items are copied from their buffers
        // in the encoder below.
        let mut uploads = FrameUploads::default();
        let mut first = 0usize;
        for item in items {
            let count = item.vertices.count();
            if let Vertices::Host { .. } = item.vertices {
                let range = &staging.vertices[first..first + count];
                if !range.is_empty() {
                    let bytes: &[u8] = bytemuck::cast_slice(range);
                    queue.write_buffer(
                        &b.vertices.buffer,
                        first as u64 * SKINNED_VERTEX_BYTES,
                        bytes,
                    );
                    uploads.vertices += bytes.len() as u64;
                }
            }
            first += count;
        }
        // Indices, item records and attributes only when they changed (they rarely do in a
        // sequence: the same primitives with the same materials).
        uploads.statics += self
            .uploaded_indices
            .upload(queue, &b.indices.buffer, &staging.indices);
        uploads.statics += self
            .uploaded_items
            .upload(queue, &b.items.buffer, &staging.items);
        uploads.statics +=
            self.uploaded_attributes
                .upload(queue, &b.attributes.buffer, &staging.attributes);
        // Texels: each distinct image once, its RGBA8 bytes as u32 words (R in the low byte,
        // as the shader unpacks them): level 0, then each mip level right after the one
        // above it.
        let mut upload_image = |image: &crate::scene::Image, base: u32| {
            let mut at = u64::from(base) * 4;
            queue.write_buffer(&b.texels.buffer, at, &image.rgba8);
            at += image.rgba8.len() as u64;
            for mip in &image.mips {
                queue.write_buffer(&b.texels.buffer, at, &mip.rgba8);
                at += mip.rgba8.len() as u64;
            }
            uploads.texels += at - u64::from(base) * 4;
        };
        // Resident images not uploaded yet (placed by `stage`, or all after the buffer was
        // replaced), from the pinned list.
        if let Some(list) = pinned {
            let resident = &mut staging.resident;
            for &k in &resident.pending {
                if let Some(base) = resident.bases[k] {
                    upload_image(&list[k], base);
                }
            }
            resident.pending.clear();
        }
        // The frame's own images: `textures` lists them in order of first appearance, so
        // walking the items again meets each one first exactly when it is the next entry.
        let mut uploaded = 0;
        for image in items.iter().flat_map(item_images).flatten() {
            let address = std::ptr::from_ref(image) as usize;
            if let Some(&(first, base)) = staging.textures.get(uploaded) {
                if first == address {
                    upload_image(image, base);
                    uploaded += 1;
                }
            }
        }
        self.uploads = uploads;

        for (at, words) in &staging.descriptors {
            queue.write_buffer(
                &b.texels.buffer,
                u64::from(*at) * 4,
                bytemuck::cast_slice(words),
            );
        }

        if grown {
            self.rebind(&ctx.device);
        }
        // The shade pipelines for the features of these items: binned, one without the
        // near-plane clip and one with it (bin_scan gives its workgroups to one of them);
        // tiled, the one with it.
        let features = shade_features(&self.staging.items, settings, peel);
        let shade_clip = self.shade_pass(ctx, features | SHADE_CLIP)?;
        let shade_plain = if binned {
            Some(self.shade_pass(ctx, features)?)
        } else {
            None
        };
        // The host-side limit check of the shade dispatch (the indirect one has its size).
        shade_groups(ctx, &frame)?;

        let mut encoder = ctx
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("gpu render frame"),
            });
        // GPU-skinned vertices: copied into the frame's vertex buffer after the host upload
        // above (queue writes land before the submission's commands).
        let mut vertex_base = 0u64;
        for item in items {
            if let Vertices::Device {
                buffer,
                vertex_count,
                ..
            } = item.vertices
            {
                let bytes = u64::from(vertex_count) * SKINNED_VERTEX_BYTES;
                if bytes > 0 {
                    encoder.copy_buffer_to_buffer(
                        buffer,
                        0,
                        &self.buffers.vertices.buffer,
                        vertex_base * SKINNED_VERTEX_BYTES,
                        bytes,
                    );
                }
            }
            vertex_base += item.vertices.count() as u64;
        }
        // Zero work unless `raster_work` (or `bin_setup`) runs: the raster passes compare it
        // with the budget.
        encoder.clear_buffer(&self.buffers.work, 0, None);
        if peel {
            // Layer 1's bound is 0 everywhere (every key takes part).
            encoder.clear_buffer(&self.buffers.lower.buffer, 0, Some(sample_count * 8));
            encoder.clear_buffer(&self.buffers.unresolved, 0, None);
        }
        if binned {
            encoder.clear_buffer(&self.buffers.bin_state.buffer, 0, Some(bin_state_bytes));
        }
        {
            let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("gpu render passes"),
                timestamp_writes: None,
            });
            // wgpu makes each dispatch its own usage scope and orders the passes' buffer
            // accesses with barriers, so one compute pass holds the whole chain.
            // (`runs`: every pass, unless a profile cuts a one-layer frame short.)
            let stop = if peel { None } else { self.stop_after };
            let runs = |p: FramePass| stop.is_none_or(|s| p <= s);
            self.clear
                .dispatch(ctx, &mut pass, "visibility clear", 2 * sample_count32, 1)?;
            if runs(FramePass::Project) {
                self.project.dispatch(
                    ctx,
                    &mut pass,
                    "vertex projection",
                    frame.vertex_count,
                    1,
                )?;
            }
            let tris = frame.triangle_count;
            if !runs(FramePass::BinSetup) {
                // Profile cut: nothing more.
            } else if binned {
                // Setup and count (adding the raster work), scan, fill, then one workgroup
                // per job of a bin's list (an indirect dispatch the scan wrote).
                // Setup without the near-plane clip unless the project pass flagged a
                // vertex behind it: bin_setup_args gives one variant all the workgroups
                // (the size the host would dispatch, checked against the limit here).
                dispatch_size(ctx, "bin setup", tris, 1)?;
                self.bin_setup_args
                    .dispatch(ctx, &mut pass, "bin setup arguments", 1, 1)?;
                let args = &self.buffers.bin_dispatch;
                self.bin_setup_plain
                    .dispatch_indirect(&mut pass, args, BIN_SETUP_PLAIN_ARGS);
                self.bin_setup
                    .dispatch_indirect(&mut pass, args, BIN_SETUP_CLIP_ARGS);
                if runs(FramePass::BinScan) {
                    self.bin_scan
                        .dispatch(ctx, &mut pass, "bin scan", WORKGROUP, 1)?;
                }
                if runs(FramePass::BinFill) {
                    self.bin_fill
                        .dispatch(ctx, &mut pass, "bin fill", tris, 1)?;
                }
            } else if budget.is_some() {
                self.raster_work.dispatch(
                    ctx,
                    &mut pass,
                    "raster work",
                    frame.triangle_count,
                    1,
                )?;
            }
            if runs(FramePass::Raster) {
                self.raster(ctx, &mut pass, tris, raster_tiles, binned, false)?;
            }
            if runs(FramePass::Shade) {
                self.shade_dispatch(ctx, &mut pass, shade_plain, shade_clip, &frame, false)?;
            }
            // One-layer frames: `shade_pixels` resolved the pixels (`Downsample` runs
            // nothing).
        }
        if peel {
            // The readback's visibility is layer 1's; the further layers reuse the buffer.
            if copy_out {
                let b = &self.buffers;
                encoder.copy_buffer_to_buffer(
                    &b.visibility.buffer,
                    0,
                    &b.readbacks[slot].image.buffer,
                    0,
                    vis_bytes,
                );
            }
            let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("gpu render peeled layers"),
                timestamp_writes: None,
            });
            // Binned, each further layer runs over the bins the layer before left a sample
            // open in, and not at all once every sample is closed (where the CPU stops):
            // `peel_gate_args` narrows the bin lists to them and gives the layer's clear,
            // raster and shade their workgroups over them. A closed sample would not change
            // in a further layer. Tiled frames (a baseline) run every layer over every sample.
            for _ in 1..MAX_LAYERS {
                if binned {
                    self.peel_gate_args
                        .dispatch(ctx, &mut pass, "peel gate", 1, 1)?;
                    self.clear_bins.dispatch_indirect(
                        &mut pass,
                        &self.buffers.peel_gate,
                        GATED_CLEAR_ARGS,
                    );
                } else {
                    self.clear.dispatch(
                        ctx,
                        &mut pass,
                        "visibility clear",
                        2 * sample_count32,
                        1,
                    )?;
                }
                let tris = frame.triangle_count;
                self.raster(ctx, &mut pass, tris, raster_tiles, binned, binned)?;
                self.shade_dispatch(ctx, &mut pass, shade_plain, shade_clip, &frame, binned)?;
            }
            // The samples' levels, resolved per pixel (and the open ones counted).
            self.downsample_dispatch(ctx, &mut pass, &frame)?;
        }
        let b = &self.buffers;
        let target = &b.readbacks[slot];
        if budget.is_some() {
            encoder.copy_buffer_to_buffer(&b.work, 0, &target.work, 0, WORK_BYTES);
        }
        if binned {
            encoder.copy_buffer_to_buffer(
                &b.bin_state.buffer,
                0,
                &target.bins,
                0,
                BIN_HEADER_BYTES,
            );
        }
        if copy_out {
            if !peel {
                encoder.copy_buffer_to_buffer(
                    &b.visibility.buffer,
                    0,
                    &target.image.buffer,
                    0,
                    vis_bytes,
                );
            }
            encoder.copy_buffer_to_buffer(
                &b.pixels.buffer,
                0,
                &target.image.buffer,
                vis_bytes,
                pixel_bytes,
            );
            if peel {
                encoder.copy_buffer_to_buffer(
                    &b.unresolved,
                    0,
                    &target.image.buffer,
                    vis_bytes + pixel_bytes,
                    UNRESOLVED_BYTES,
                );
            }
        }
        let index = ctx.queue.submit([encoder.finish()]);
        Ok(Submitted {
            vis_bytes,
            pixel_bytes,
            extra_bytes,
            budget,
            binned,
            copy_out,
            slot,
            index,
            width: settings.width,
            height: settings.height,
        })
    }

    /// The downsample of a frame: its variant for the frame's background, one invocation
    /// per pixel in a 2D dispatch of [`PIXEL_TILE`]-square workgroups.
    fn downsample_dispatch(
        &self,
        ctx: &GpuContext,
        pass: &mut wgpu::ComputePass<'_>,
        frame: &FrameUniform,
    ) -> Result<(), GpuError> {
        let downsample = if frame.transparent != 0 {
            &self.downsample_transparent
        } else {
            &self.downsample
        };
        downsample.dispatch_tiles(ctx, pass, "downsample", frame.width, frame.height)
    }

    /// The shade pass of one layer: binned (`plain` given), both variants indirectly with
    /// the workgroups `bin_scan` gave each (all to one, none to the other); tiled, the variant
    /// with the clip (`clip`) over every sample.
    fn shade_dispatch(
        &self,
        ctx: &GpuContext,
        pass: &mut wgpu::ComputePass<'_>,
        plain: Option<usize>,
        clip: usize,
        frame: &FrameUniform,
        gated: bool,
    ) -> Result<(), GpuError> {
        let (args, base) = self.bin_args(gated);
        match plain {
            Some(plain) => {
                self.shade[plain]
                    .1
                    .dispatch_indirect(pass, args, base + SHADE_PLAIN_ARGS);
                self.shade[clip]
                    .1
                    .dispatch_indirect(pass, args, base + SHADE_CLIP_ARGS);
                let background = if frame.transparent != 0 {
                    &self.shade_background_transparent
                } else {
                    &self.shade_background
                };
                background.dispatch_indirect(pass, args, base + SHADE_BACKGROUND_ARGS);
                Ok(())
            }
            None => self.shade[clip].1.dispatch_bins(ctx, pass, frame),
        }
    }

    /// Where a binned pass finds its indirect dispatch: `bin_dispatch`, or (`gated`, a further
    /// layer of a depth-peeled frame) the gate's copy of it.
    fn bin_args(&self, gated: bool) -> (&wgpu::Buffer, u64) {
        if gated {
            (&self.buffers.peel_gate, GATED_BIN_ARGS)
        } else {
            (&self.buffers.bin_dispatch, 0)
        }
    }

    /// The raster of one layer: binned, one workgroup per job of a bin's list (an indirect
    /// dispatch the scan wrote, or its gated copy; the lists serve every layer of the frame),
    /// or tiled, one invocation per (triangle, tile of its sample box), z the tile; the 64-bit
    /// path or the two 32-bit passes.
    fn raster(
        &self,
        ctx: &GpuContext,
        pass: &mut wgpu::ComputePass<'_>,
        tris: u32,
        raster_tiles: u32,
        binned: bool,
        gated: bool,
    ) -> Result<(), GpuError> {
        if binned {
            // Each class of bins on its own pipeline, with the jobs bin_scan gave it.
            let (args, base) = self.bin_args(gated);
            let (plain_args, shared_args) = (base + PLAIN_RASTER_ARGS, base + SHARED_RASTER_ARGS);
            match (
                &self.bin_raster_key_plain,
                &self.bin_raster_key,
                self.force_two_pass,
            ) {
                (Some(plain), Some(shared), false) => {
                    plain.dispatch_indirect(pass, args, plain_args);
                    shared.dispatch_indirect(pass, args, shared_args);
                }
                _ => {
                    self.bin_raster_depth_plain
                        .dispatch_indirect(pass, args, plain_args);
                    self.bin_raster_depth
                        .dispatch_indirect(pass, args, shared_args);
                    self.bin_raster_id_plain
                        .dispatch_indirect(pass, args, plain_args);
                    self.bin_raster_id
                        .dispatch_indirect(pass, args, shared_args);
                }
            }
            return Ok(());
        }
        match (&self.raster_key, self.force_two_pass) {
            (Some(key), false) => key.dispatch(ctx, pass, "raster", tris, raster_tiles),
            _ => {
                self.raster_depth
                    .dispatch(ctx, pass, "raster depth", tris, raster_tiles)?;
                self.raster_id
                    .dispatch(ctx, pass, "raster id", tris, raster_tiles)
            }
        }
    }

    /// Waits for a submitted frame: checks the GPU-counted raster work against the budget
    /// when the frame has one, then the bin lists' overflow when it was binned, and then (with
    /// `out`) splits the readback buffer into the output image and visibility. `Some(total)`
    /// when the bin lists needed `total` entries, more than the buffer held: nothing was
    /// rastered and the frame is to be rendered again.
    fn read_back(
        &mut self,
        ctx: &GpuContext,
        sizes: Submitted,
        out: Option<&mut RenderOutput>,
    ) -> Result<Option<u64>, GpuError> {
        let Submitted {
            vis_bytes,
            pixel_bytes,
            extra_bytes,
            budget,
            binned,
            copy_out,
            slot,
            index,
            width,
            height,
        } = sizes;
        let total = vis_bytes + pixel_bytes + extra_bytes;
        let target = &self.buffers.readbacks[slot];
        let readback = &target.image.buffer;
        let work_readback = &target.work;
        let bin_readback = &target.bins;
        // Every map completes in the one wait below (no extra round trip for the counters).
        let work = budget
            .is_some()
            .then(|| map_read(work_readback, WORK_BYTES));
        let bins = binned.then(|| map_read(bin_readback, BIN_HEADER_BYTES));
        // A frame submitted without the copy (`render_without_readback`) is only waited for.
        let out = out.filter(|_| copy_out);
        let copied = out.is_some();
        let rx = copied.then(|| map_read(readback, total));
        // Only this frame's submission: a later frame of a sequence may still be running.
        let waited = ctx.wait_for(index, "GPU render");
        // Only after a successful wait has every map callback run.
        let work = work
            .filter(|_| waited.is_ok())
            .map(|rx| finish_map(work_readback, WORK_BYTES, &rx, read_work));
        let bins = bins
            .filter(|_| waited.is_ok())
            .map(|rx| finish_map(bin_readback, BIN_HEADER_BYTES, &rx, read_bin_header));
        if let Some(Ok(header)) = &bins {
            self.setup_clip = Some(header.behind);
            self.bin_classes = Some(header.classes);
        }
        let overflow = match bins {
            Some(Ok(BinHeader {
                total,
                overflow: true,
                ..
            })) => Ok(Some(total)),
            Some(Err(e)) => Err(e),
            _ => Ok(None),
        };
        let result = waited
            .and_then(|()| check_budget(budget, work))
            .and(overflow)
            .and_then(|overflow| {
                let (Some(out), Some(rx), None) = (out, rx.as_ref(), overflow) else {
                    return Ok(overflow);
                };
                finish_map(readback, total, rx, |view| {
                    let (vis, rest) = view.split_at(vis_bytes as usize);
                    let (pixels, extra) = rest.split_at(pixel_bytes as usize);
                    out.unresolved_samples = match extra {
                        [a, b, c, d] => u64::from(u32::from_le_bytes([*a, *b, *c, *d])),
                        _ => 0,
                    };
                    out.width = width;
                    out.height = height;
                    out.rgba8.clear();
                    out.rgba8.extend_from_slice(pixels);
                    // The mapping need not be 8-byte aligned: assemble the keys bytewise.
                    out.visibility.clear();
                    out.visibility.extend(vis.chunks_exact(8).map(|b| {
                        u64::from_le_bytes([b[0], b[1], b[2], b[3], b[4], b[5], b[6], b[7]])
                    }));
                })?;
                Ok(None)
            });
        // Unmapped on every path (this also cancels a pending map after an error), so the
        // next frame can copy into the buffers again.
        if copied {
            readback.unmap();
        }
        if budget.is_some() {
            work_readback.unmap();
        }
        if binned {
            bin_readback.unmap();
        }
        result
    }

    /// Validates the items and fills the host staging buffers; with `pinned`, first gives
    /// each of the items' images in that list its resident place (see [`Resident`]).
    fn stage(
        &mut self,
        items: &[DrawItem],
        pinned: Option<&[crate::scene::Image]>,
    ) -> Result<(), GpuError> {
        let s = &mut self.staging;
        s.vertices.clear();
        s.indices.clear();
        s.items.clear();
        s.attributes.clear();
        s.textures.clear();
        s.descriptors.clear();
        s.resident.pin(pinned);
        if let Some(list) = pinned {
            for image in items.iter().flat_map(item_images).flatten() {
                if let Some(k) = Resident::index_of(list, image) {
                    s.resident.place(k, image);
                }
            }
        }
        // The frame's own images and descriptors follow the resident ones.
        s.texel_words = s.resident.end;
        let mut tri_start: u64 = 0;
        for item in items {
            let vertex_base = s.vertices.len() as u32;
            let mut flags = 0;
            match item.vertices {
                Vertices::Host { positions, normals } => {
                    if let Some(normals) = normals {
                        flags |= FLAG_NORMALS;
                        s.vertices.extend(
                            positions
                                .iter()
                                .zip(normals)
                                .map(|(p, n)| [p.x, p.y, p.z, 1.0, n.x, n.y, n.z, 0.0]),
                        );
                    } else {
                        s.vertices.extend(
                            positions
                                .iter()
                                .map(|p| [p.x, p.y, p.z, 1.0, 0.0, 0.0, 0.0, 0.0]),
                        );
                    }
                }
                Vertices::Device {
                    vertex_count,
                    has_normals,
                    ..
                } => {
                    if has_normals {
                        flags |= FLAG_NORMALS;
                    }
                    // Placeholder range, overwritten on the GPU by the skinned buffer's copy.
                    s.vertices
                        .extend(std::iter::repeat_n([0.0; 8], vertex_count as usize));
                }
            }
            let tri_count = item.indices.len() as u64 / 3;
            s.indices
                .extend(item.indices.iter().map(|&i| i + vertex_base));
            // Only the set the texture reads is staged (no texture reference: set 0).
            let texture_ref = item.material.base_color_texture;
            let uv_set = match texture_ref.map_or(0, |t| t.texcoord) {
                1 => item.uvs1,
                _ => item.uvs,
            };
            // Staged transformed: the texture transform is applied per vertex, on the host
            // (the render spec's rule, and the CPU path's).
            let transform = texture_ref.map_or(UvTransform::IDENTITY, |t| t.transform);
            let mut uv_base = 0;
            if let Some(uvs) = uv_set {
                flags |= FLAG_UVS;
                uv_base = s.attributes.len() as u32;
                s.attributes
                    .extend(uvs.iter().flat_map(|&uv| transform.apply(uv).to_array()));
            }
            let mut color_base = 0;
            if let Some(colors) = item.colors {
                flags |= FLAG_COLORS;
                color_base = s.attributes.len() as u32;
                s.attributes
                    .extend(colors.iter().flat_map(|c| c.to_array()));
            }
            let sampler = texture_ref.map(|t| Sampler::from(&t)).unwrap_or_default();
            if sampler.filter == Filter::Nearest {
                flags |= FLAG_NEAREST;
            }
            let (mut tex_base, mut tex_width, mut tex_height, mut tex_levels) = (0, 0, 0, 0);
            if let Some(image) = item.texture {
                flags |= FLAG_TEXTURE;
                tex_base = s.texture_base(image);
                tex_width = image.width;
                tex_height = image.height;
                // Validated: at most 14 levels (a side is at most 16384).
                tex_levels = image.mips.len() as u32;
            }
            let material = item.material;
            let emissive = s.map_slot(item, item.maps.emissive, material.emissive_texture);
            let metal_rough = s.map_slot(
                item,
                item.maps.metallic_roughness,
                material.metallic_roughness_texture,
            );
            let occlusion = s.map_slot(item, item.maps.occlusion, material.occlusion_texture);
            // The normal texture applies with normals and tangents (host vertices only:
            // GPU-skinned items carry no tangents), as on the CPU.
            let (mut normal, mut tangent_base) = ((0, 0), 0);
            if let (Some(tangents), true) = (item.tangents, applies_normal_map(item)) {
                normal = s.map_slot(item, item.maps.normal, material.normal_texture);
                tangent_base = s.attributes.len() as u32;
                s.attributes
                    .extend(tangents.iter().flat_map(|t| t.to_array()));
            }
            if item.material.double_sided {
                flags |= FLAG_DOUBLE_SIDED;
            }
            if item.flip_winding {
                flags |= FLAG_FLIP_WINDING;
            }
            let alpha_cutoff = match material.alpha_mode {
                AlphaMode::Opaque => 0.0,
                AlphaMode::Mask(cutoff) => {
                    flags |= FLAG_MASK;
                    cutoff
                }
                AlphaMode::Blend => {
                    flags |= FLAG_BLEND;
                    0.0
                }
            };
            s.items.push(ItemUniform {
                factor: item.material.base_color_factor.to_array(),
                emissive: item
                    .material
                    .emissive_factor
                    .extend(material.normal_scale)
                    .to_array(),
                pbr: [
                    material.metallic_factor,
                    material.roughness_factor,
                    material.occlusion_strength,
                    if material.unlit { 1.0 } else { 0.0 },
                ],
                tri_start: tri_start as u32,
                tri_count: tri_count as u32,
                flags,
                vertex_base,
                uv_base,
                color_base,
                tex_base,
                tex_width,
                tex_height,
                wrap_u: wrap_code(sampler.wrap_u),
                wrap_v: wrap_code(sampler.wrap_v),
                min_filter: min_filter_code(sampler.min_filter),
                tex_levels,
                emissive_tex: emissive.0,
                emissive_uv: emissive.1,
                metal_rough_tex: metal_rough.0,
                metal_rough_uv: metal_rough.1,
                occlusion_tex: occlusion.0,
                occlusion_uv: occlusion.1,
                alpha_cutoff,
                normal_tex: normal.0,
                normal_uv: normal.1,
                tangent_base,
                pad: 0,
            });
            // Ids and vertex offsets fit u32: validate_frame checked the frame's counts.
            tri_start += tri_count;
        }
        Ok(())
    }
}

/// Frames of one [`GpuRenderer`] rendered as a sequence ([`GpuRenderer::sequence`]):
/// textures of the pinned image list uploaded once and kept resident, and up to two frames
/// in flight, so that frame k's wait, map and copy to the host overlap frame k + 1's GPU
/// work (and frame k + 2's preparation on the host).
///
/// Frames are finished in the order they were submitted, each into the caller's output:
/// every byte of a finished frame is what [`GpuRenderer::render_into`] gives for it. The
/// two in flight use the two readback slots in turn; every buffer the passes use is shared,
/// which is safe because one queue runs the submissions in order (a later frame's uploads
/// land after an earlier frame's passes). Dropping the sequence waits for the frames still
/// in flight and discards them.
pub struct GpuSequence<'s, 'i> {
    renderer: &'s mut GpuRenderer,
    ctx: &'s GpuContext,
    /// The pinned list: borrowed for the sequence's whole life, so unchanged while pinned.
    images: &'i [crate::scene::Image],
    in_flight: std::collections::VecDeque<Submitted>,
    /// The readback slot of the next submission.
    next_slot: usize,
    /// Whether the next frame is tiled: a binned frame overflowed lists that already had
    /// room for the total it reported (as [`GpuRenderer::render`] falls back).
    tiled_next: bool,
}

impl<'s, 'i> GpuSequence<'s, 'i> {
    fn new(
        renderer: &'s mut GpuRenderer,
        ctx: &'s GpuContext,
        images: &'i [crate::scene::Image],
    ) -> Self {
        Self {
            renderer,
            ctx,
            images,
            in_flight: std::collections::VecDeque::with_capacity(2),
            next_slot: 0,
            tiled_next: false,
        }
    }

    /// Frames submitted and not finished yet (at most two).
    #[must_use]
    pub fn in_flight(&self) -> usize {
        self.in_flight.len()
    }

    /// The renderer's uploads for the last submitted frame (a test hook).
    #[doc(hidden)]
    #[must_use]
    pub fn last_uploads(&self) -> FrameUploads {
        self.renderer.uploads
    }

    /// Validates, uploads and submits one frame without waiting for it. Everything the
    /// items borrow may change once this returns (GPU-skinned buffers too: their copy is
    /// ordered before any later submission).
    ///
    /// # Errors
    /// As [`GpuRenderer::render`] before the wait; [`GpuError::Readback`] when two frames
    /// are in flight already. A failed submission leaves the frames in flight as they were.
    pub fn submit(
        &mut self,
        items: &[DrawItem],
        view: &View,
        settings: &FrameSettings,
    ) -> Result<(), GpuError> {
        if self.in_flight.len() >= 2 {
            return Err(GpuError::Readback {
                what: "GPU sequence".to_string(),
                message: "two frames are in flight: finish one first".to_string(),
            });
        }
        let slot = self.next_slot;
        let how = How {
            copy_out: true,
            binned: self.renderer.raster_mode == RasterMode::Binned && !self.tiled_next,
            pinned: Some(self.images),
            slot,
        };
        let sizes = self
            .renderer
            .encode_and_submit(self.ctx, items, view, settings, how)?;
        self.tiled_next = false;
        self.next_slot = 1 - slot;
        self.in_flight.push_back(sizes);
        Ok(())
    }

    /// Waits for the oldest frame in flight and reads it into `out`: `Ok(true)`. `Ok(false)`
    /// when its binned raster's lists overflowed: nothing was drawn, `out` is unchanged,
    /// the renderer has made room, and the frame is to be submitted again (after finishing
    /// the other one in flight, which was submitted with the same room).
    ///
    /// # Errors
    /// As [`GpuRenderer::render`] after the submission; [`GpuError::Readback`] when no
    /// frame is in flight. The frame's readback slot is released on every path.
    pub fn finish(&mut self, out: &mut RenderOutput) -> Result<bool, GpuError> {
        let Some(sizes) = self.in_flight.pop_front() else {
            return Err(GpuError::Readback {
                what: "GPU sequence".to_string(),
                message: "no frame is in flight".to_string(),
            });
        };
        let renderer = &mut *self.renderer;
        match renderer.read_back(self.ctx, sizes, Some(out))? {
            None => Ok(true),
            Some(total) => {
                self.tiled_next = renderer.bin_entries >= total;
                renderer.bin_entries = renderer.bin_entries.max(total);
                Ok(false)
            }
        }
    }
}

impl Drop for GpuSequence<'_, '_> {
    fn drop(&mut self) {
        // Wait for (and release the slots of) frames nobody finished; their results and
        // errors go with them.
        while let Some(sizes) = self.in_flight.pop_front() {
            let _ = self.renderer.read_back(self.ctx, sizes, None);
        }
    }
}

impl Staging {
    /// The first texel word of `image`: its resident place, or staged once per frame.
    fn texture_base(&mut self, image: &crate::scene::Image) -> u32 {
        if let Some(base) = self.resident.lookup(image) {
            return base;
        }
        let address = std::ptr::from_ref(image) as usize;
        if let Some(&(_, base)) = self.textures.iter().find(|&&(a, _)| a == address) {
            return base;
        }
        let base = self.texel_words as u32;
        self.textures.push((address, base));
        self.texel_words += image_words(image);
        base
    }

    /// Stages one map of `item`: its (transformed) UV set and its descriptor. Returns
    /// (descriptor word, UV base), `(0, 0)` without the map and `(descriptor, u32::MAX)`
    /// when the set it reads is missing (then the map's term is 1, as on the CPU).
    fn map_slot(
        &mut self,
        item: &DrawItem,
        image: Option<&crate::scene::Image>,
        texture: Option<TextureRef>,
    ) -> (u32, u32) {
        let Some(image) = image else {
            return (0, 0);
        };
        let sampler = texture.map(|t| Sampler::from(&t)).unwrap_or_default();
        let transform = texture.map_or(UvTransform::IDENTITY, |t| t.transform);
        let set = match texture.map_or(0, |t| t.texcoord) {
            1 => item.uvs1,
            _ => item.uvs,
        };
        let uv = match set {
            Some(uvs) => {
                let base = self.attributes.len() as u32;
                self.attributes
                    .extend(uvs.iter().flat_map(|&uv| transform.apply(uv).to_array()));
                base
            }
            None => u32::MAX,
        };
        let base = self.texture_base(image);
        let at = self.texel_words as u32;
        self.texel_words += TEX_DESCRIPTOR_WORDS;
        self.descriptors.push((
            at,
            [
                base,
                image.width,
                image.height,
                image.mips.len() as u32,
                wrap_code(sampler.wrap_u),
                wrap_code(sampler.wrap_v),
                u32::from(sampler.filter == Filter::Nearest),
                min_filter_code(sampler.min_filter),
            ],
        ));
        (at, uv)
    }
}

/// The `SHADE_FEATURES` bits (without [`SHADE_CLIP`]) of a frame of `items`: each
/// feature that some item uses (a bit set without need only costs time, so the tests are
/// kept simple: any descriptor or flag the shader's branch tests).
fn shade_features(items: &[ItemUniform], settings: &FrameSettings, peel: bool) -> u32 {
    let mut features = 0;
    let pbr = settings.shading.code() == 1;
    for item in items {
        if item.normal_tex != 0 {
            features |= SHADE_NORMAL_MAP;
        }
        if item.flags & FLAG_TEXTURE != 0 {
            features |= SHADE_BASE_TEXTURE;
        }
        if item.flags & FLAG_COLORS != 0 {
            features |= SHADE_COLORS;
        }
        if item.flags & FLAG_NORMALS == 0 {
            features |= SHADE_FACE_NORMAL;
        }
        if item.emissive_tex != 0 {
            features |= SHADE_EMISSIVE_MAP;
        }
        if item.metal_rough_tex != 0 {
            features |= SHADE_METAL_ROUGH_MAP;
        }
        if item.occlusion_tex != 0 {
            features |= SHADE_OCCLUSION_MAP;
        }
    }
    if pbr {
        features |= SHADE_PBR;
    }
    if peel {
        features |= SHADE_PEEL;
    } else if matches!(settings.background, Background::Transparent) {
        features |= SHADE_TRANSPARENT;
    }
    features
}

/// How [`GpuRenderer::encode_and_submit`] records a frame.
#[derive(Clone, Copy)]
struct How<'p> {
    /// Copy the image and visibility out (else only the counters).
    copy_out: bool,
    /// The binned raster (else the tiled one).
    binned: bool,
    /// The pinned image list (see [`Resident`]).
    pinned: Option<&'p [crate::scene::Image]>,
    /// The readback slot to copy into.
    slot: usize,
}

/// What [`GpuRenderer::encode_and_submit`] submitted: the readback sizes and, for a frame
/// with GPU-skinned vertices, the raster work budget its counter is to be checked against.
struct Submitted {
    vis_bytes: u64,
    pixel_bytes: u64,
    /// The unresolved-sample counter after the pixels (depth-peeled frames), else 0.
    extra_bytes: u64,
    budget: Option<u64>,
    /// Whether the binned raster ran (its bin header is to be read back).
    binned: bool,
    /// Whether the image and visibility were copied out.
    copy_out: bool,
    /// The readback slot they were copied into.
    slot: usize,
    /// The frame's submission, to wait for.
    index: wgpu::SubmissionIndex,
    /// The frame's size in pixels.
    width: u32,
    height: u32,
}

/// The result of mapping a buffer for reading, delivered by its callback.
type MapResult = std::sync::mpsc::Receiver<Result<(), wgpu::BufferAsyncError>>;

/// Starts mapping the first `len` bytes of `buffer` for reading; completes in a device wait.
fn map_read(buffer: &wgpu::Buffer, len: u64) -> MapResult {
    let (tx, rx) = std::sync::mpsc::channel();
    buffer
        .slice(..len)
        .map_async(wgpu::MapMode::Read, move |r| {
            let _ = tx.send(r);
        });
    rx
}

/// After the wait: `read` applied to the mapped bytes of a [`map_read`], or why not.
/// The caller unmaps the buffer.
fn finish_map<T>(
    buffer: &wgpu::Buffer,
    len: u64,
    rx: &MapResult,
    read: impl FnOnce(&[u8]) -> T,
) -> Result<T, GpuError> {
    let failed = |message: String| GpuError::Readback {
        what: "GPU render output".to_string(),
        message,
    };
    match rx.recv() {
        Ok(Ok(())) => {
            let view = buffer
                .slice(..len)
                .get_mapped_range()
                .map_err(|e| failed(e.to_string()))?;
            Ok(read(&view))
        }
        Ok(Err(e)) => Err(failed(e.to_string())),
        Err(_) => Err(failed("the map callback never ran".to_string())),
    }
}

/// The raster work counter's value from its mapped bytes (two little-endian u32 words, low
/// first, i.e. one little-endian u64).
fn read_work(bytes: &[u8]) -> u64 {
    let mut word = [0u8; 8];
    for (w, b) in word.iter_mut().zip(bytes) {
        *w = *b;
    }
    u64::from_le_bytes(word)
}

/// The bin state header from its mapped bytes: (total list entries, whether they overflowed
/// the entry buffer).
/// What the host reads of the bin state header after a binned frame.
struct BinHeader {
    /// Bin list entries the frame needed.
    total: u64,
    /// Whether they did not fit the entry buffer (no job ran).
    overflow: bool,
    /// Whether a vertex was behind the near plane (`bin_setup` ran with the clip).
    behind: bool,
    /// The bins with entries of the plain and of the shared class.
    classes: (u32, u32),
}

fn read_bin_header(bytes: &[u8]) -> BinHeader {
    let word = |k: usize| {
        let mut w = [0u8; 4];
        for (d, b) in w.iter_mut().zip(&bytes[4 * k..]) {
            *d = *b;
        }
        u32::from_le_bytes(w)
    };
    BinHeader {
        total: u64::from(word(0)),
        overflow: word(2) != 0,
        behind: word(4) != 0,
        classes: (word(10), word(11)),
    }
}

/// [`RenderError::RasterWork`](super::RenderError::RasterWork) when the GPU-counted work
/// of the frame exceeds its budget (the CPU's error for the same budget).
fn check_budget(budget: Option<u64>, work: Option<Result<u64, GpuError>>) -> Result<(), GpuError> {
    let (Some(max), Some(work)) = (budget, work) else {
        return Ok(());
    };
    let work = work?;
    if work > max {
        return Err(super::RenderError::RasterWork { work, max }.into());
    }
    Ok(())
}

/// The device-side checks of a GPU vertex buffer (the counts were checked by
/// [`validate_frame`]): it must be copyable and hold every vertex.
fn check_device_vertices(index: usize, item: &DrawItem) -> Result<(), GpuError> {
    let Vertices::Device {
        buffer,
        vertex_count,
        ..
    } = item.vertices
    else {
        return Ok(());
    };
    if !buffer.usage().contains(wgpu::BufferUsages::COPY_SRC) {
        return Err(GpuError::Wgpu {
            during: format!("draw item {index}: reading its skinned vertex buffer"),
            message: "the buffer lacks COPY_SRC usage".to_string(),
        });
    }
    let needed = u64::from(vertex_count) * SKINNED_VERTEX_BYTES;
    if buffer.size() < needed {
        return Err(GpuError::OverLimit {
            what: format!("draw item {index}: skinned vertex buffer read"),
            requested: needed,
            limit: buffer.size(),
        });
    }
    Ok(())
}
