//! GPU skinning: the compute shader `shaders/skin/skin.wgsl` runs the CPU skinning rules of
//! [`crate::skin`] (morph targets, LBS, two-phase DQS) and writes one vertex buffer per
//! posed primitive, usable directly as a vertex buffer in a caller's render pass.
//!
//! ```text
//!  new():  per primitive instance: bind vertices, influences, morph deltas (uploaded once),
//!          params, output buffer, bind group; palette and weight buffers sized for the rig
//!  skin(): palettes (matrix + dual quaternion + scale/shear) and morph weights written,
//!          one compute pass, one dispatch per instance, one submission
//! ```
//!
//! Unskinned instances get their node's world matrix as a one-entry palette, applied with
//! the same formulas as LBS with a single influence of weight 1 (what the CPU does too).
//!
//! `EXT_mesh_gpu_instancing` copies of a skinned primitive ([`Instance::copy`]) are skinned
//! once: a hidden base entry skins the primitive into its own buffer (not among
//! [`GpuSkinner::outputs`]), and each copy is one more dispatch of the same shader that
//! reads the base's output as its input vertices and moves them by the copy's
//! [`Instance::copy_matrix`] as a one-entry palette, the unskinned path above; the CPU
//! ([`crate::skin::ScenePoser`]) moves its skinned result by the same matrix with the same
//! formulas. So every copy has its own output buffer, in instance order, like any other
//! posed primitive.
//!
//! The shader's structs and constants are generated from the definitions below. Which WGSL
//! function mirrors which CPU function of `src/skin/cpu.rs` (tagged `// mirrors:` in the
//! shader; a test checks both lists):
//!
//! | WGSL (`shaders/skin/skin.wgsl`) | Rust (`src/skin/cpu.rs`) |
//! |---|---|
//! | `apply_point` | `AffineBlend::apply_point` |
//! | `apply_linear` | `AffineBlend::apply_linear` |
//! | `cofactor_normal` | `AffineBlend::cofactor_normal` |
//! | `normalize_or_zero` | `normalize_or_zero` |
//! | `dot4` | `dot4` |
//! | `rotate` | `rotate` |
//! | `affine_of_matrix` | `AffineBlend::add_mat4` |
//! | `skin_main` | `morph_vertex`, `skin_vertex` |

use bytemuck::{Pod, Zeroable};
use glam::Mat4;
use wgpu::util::DeviceExt;

use crate::anim::FramePose;
use crate::gpu::wgsl::{declare, wgsl_struct, WgslConstants, WgslField, WgslType};
use crate::gpu::{GpuContext, GpuError};
use crate::scene::{Instance, Rig};
use crate::skin::{validate_influences, Attribute, SkinError, SkinningMethod};

/// One skinned vertex as the shader writes it: world-space position (`w = 1`) and unit
/// normal (`w = 0`; all zero when the primitive has no normals).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct SkinnedVertex {
    /// `[x, y, z, 1]`.
    pub position: [f32; 4],
    /// `[nx, ny, nz, 0]`.
    pub normal: [f32; 4],
}

impl SkinnedVertex {
    /// The fields of [`SkinnedVertex`] for its WGSL declaration (the skinner writes it, the
    /// raster reads it); a hand-written `wgsl_struct!`, since the type is public.
    pub(crate) const FIELDS: &'static [WgslField] = &[
        WgslField {
            name: "position",
            wgsl_type: <[f32; 4] as WgslType>::WGSL,
            rust_offset: std::mem::offset_of!(SkinnedVertex, position),
            rust_size: 16,
        },
        WgslField {
            name: "normal",
            wgsl_type: <[f32; 4] as WgslType>::WGSL,
            rust_offset: std::mem::offset_of!(SkinnedVertex, normal),
            rust_size: 16,
        },
    ];

    /// The WGSL declaration of [`SkinnedVertex`].
    pub(crate) fn wgsl() -> String {
        declare("SkinnedVertex", Self::FIELDS)
    }

    /// The vertex buffer layout of [`SkinnedVertex`]: position at shader location 0 and
    /// normal at location 1, both `Float32x4`.
    pub const LAYOUT: wgpu::VertexBufferLayout<'static> = wgpu::VertexBufferLayout {
        array_stride: std::mem::size_of::<SkinnedVertex>() as wgpu::BufferAddress,
        step_mode: wgpu::VertexStepMode::Vertex,
        attributes: &wgpu::vertex_attr_array![0 => Float32x4, 1 => Float32x4],
    };
}

wgsl_struct! {
    /// Per-instance parameters (WGSL `Params`).
    struct GpuParams as Params {
        vertex_count: u32,
        target_count: u32,
        /// Influence slots per vertex (4 or 8).
        influence_count: u32,
        /// 0: two-phase DQS, 1: LBS ([`method_code`]).
        method: u32,
        /// 0: move by `palette[palette_offset].matrix` alone (an unskinned instance).
        skinned: u32,
        has_normals: u32,
        palette_offset: u32,
        weight_offset: u32,
    }
}

wgsl_struct! {
    /// One bind-pose vertex (WGSL `InVertex`).
    struct GpuInVertex as InVertex {
        position: [f32; 4],
        normal: [f32; 4],
    }
}

wgsl_struct! {
    /// Eight joint indices packed two per `u32` (low half first) and eight weights (WGSL
    /// `Influence`).
    struct GpuInfluence as Influence {
        joints: [u32; 4],
        w0: [f32; 4],
        w1: [f32; 4],
    }
}

wgsl_struct! {
    /// One palette entry, 144 bytes (WGSL `PaletteEntry`): the matrix, the rigid part as
    /// real and dual quaternions stored (x, y, z, w), the scale/shear 3×3 as columns.
    struct GpuPaletteEntry as PaletteEntry {
        matrix: [f32; 16],
        real: [f32; 4],
        dual: [f32; 4],
        s0: [f32; 4],
        s1: [f32; 4],
        s2: [f32; 4],
    }
}

/// The generated declarations `shaders/skin/skin.wgsl` starts with.
fn skin_preamble() -> String {
    let constants = WgslConstants::default()
        .u32("SKIN_WORKGROUP", SKIN_WORKGROUP)
        .u32("METHOD_LBS", method_code(SkinningMethod::Lbs))
        .finish();
    format!(
        "// Generated from src/skin/gpu.rs: do not edit in the shader.\n{constants}\n{}\n{}\n{}\n{}\n{}",
        GpuParams::wgsl(),
        GpuInVertex::wgsl(),
        GpuInfluence::wgsl(),
        GpuPaletteEntry::wgsl(),
        SkinnedVertex::wgsl(),
    )
}

/// Invocations per workgroup of the skinning pass.
const SKIN_WORKGROUP: u32 = 64;

impl GpuPaletteEntry {
    fn of(e: &crate::anim::PaletteEntry) -> Self {
        let s = e.scale_shear;
        Self {
            matrix: e.matrix.to_cols_array(),
            real: e.rigid.real.to_array(),
            dual: e.rigid.dual.to_array(),
            s0: s.x_axis.extend(0.0).to_array(),
            s1: s.y_axis.extend(0.0).to_array(),
            s2: s.z_axis.extend(0.0).to_array(),
        }
    }

    fn of_matrix(m: &glam::Mat4) -> Self {
        Self {
            matrix: m.to_cols_array(),
            ..Self::default()
        }
    }
}

/// One posed primitive on the GPU: an entry of the rig's instance list with its buffers.
struct GpuInstance {
    /// Node, mesh, primitive and the skin whose palette drives it (`None`: the node's world
    /// matrix).
    instance: Instance,
    vertex_count: u32,
    target_count: usize,
    params: GpuParams,
    /// Morph weights used when the frame has none for the node.
    default_weights: Vec<f32>,
    /// For a skinned copy: the index (in [`GpuSkinner::instances`]'s storage) of the hidden
    /// base entry whose output it moves by its copy matrix.
    copy_of: Option<usize>,
    /// A base entry skinned for copies only: not a posed primitive, not in the outputs.
    hidden: bool,
    params_buffer: wgpu::Buffer,
    output: wgpu::Buffer,
    bind_group: wgpu::BindGroup,
    /// Static inputs, kept alive for the bind group.
    _inputs: Vec<wgpu::Buffer>,
}

/// Skins every mesh instance of a rig's default scene on the GPU, frame after frame, into
/// vertex buffers of [`SkinnedVertex`] (`STORAGE | VERTEX | COPY_SRC`).
///
/// The pipeline and all buffers are created by [`GpuSkinner::new`]; [`GpuSkinner::skin`]
/// only writes the frame's palettes and morph weights and submits one command buffer.
pub struct GpuSkinner {
    pipeline: wgpu::ComputePipeline,
    instances: Vec<GpuInstance>,
    /// Indices into `instances` of the posed primitives, in instance-list order (every
    /// entry but the hidden bases of instanced copies).
    posed: Vec<usize>,
    /// Palette offset per skin used by some instance, and the skin's joint count.
    skin_slots: Vec<Option<(u32, usize)>>,
    palette_buffer: wgpu::Buffer,
    weights_buffer: wgpu::Buffer,
    palette_staging: Vec<GpuPaletteEntry>,
    weight_staging: Vec<f32>,
    method: Option<SkinningMethod>,
}

fn storage_entry(binding: u32, read_only: bool) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::COMPUTE,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Storage { read_only },
            has_dynamic_offset: false,
            min_binding_size: None,
        },
        count: None,
    }
}

/// Creates a buffer holding `contents` (at least `min_bytes`, zero-padded), after checking
/// its size against the device limits.
fn buffer_with(
    ctx: &GpuContext,
    label: &str,
    contents: &[u8],
    min_bytes: usize,
    usage: wgpu::BufferUsages,
) -> Result<wgpu::Buffer, GpuError> {
    // wgpu rejects zero-sized bindings: at least 16 bytes even when nothing is stored.
    let len = contents.len().max(min_bytes).max(16).next_multiple_of(16);
    ctx.check_storage_size(label, len as u64)?;
    if contents.len() == len {
        return Ok(ctx
            .device
            .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(label),
                contents,
                usage,
            }));
    }
    let mut padded = vec![0u8; len];
    padded[..contents.len()].copy_from_slice(contents);
    Ok(ctx
        .device
        .create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some(label),
            contents: &padded,
            usage,
        }))
}

/// What an entry of the skinner's list is, while it is built.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Entry {
    /// A posed primitive of the instance list, skinned or moved by its matrix.
    Posed,
    /// A skinned primitive with instanced copies, skinned once for them (hidden).
    Base,
    /// A copy: the last base's output moved by the copy's matrix.
    Copy,
}

fn method_code(method: SkinningMethod) -> u32 {
    match method {
        SkinningMethod::Dqs => 0,
        SkinningMethod::Lbs => 1,
    }
}

impl GpuSkinner {
    /// Builds the pipeline and uploads the static vertex data of every primitive instance
    /// of the rig's default scene (the instances and their order are those of
    /// [`crate::skin::ScenePoser`]).
    ///
    /// # Errors
    /// [`GpuError::Skin`] when the rig's data break the skinning rules (lengths, joint
    /// indices outside the skin), [`GpuError::OverLimit`] when a buffer exceeds the device's
    /// limits, [`GpuError::Wgpu`] when wgpu reports an error.
    pub fn new(ctx: &GpuContext, rig: &Rig) -> Result<Self, GpuError> {
        let device = &ctx.device;
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("rigblend skin.wgsl"),
            source: wgpu::ShaderSource::Wgsl(
                format!(
                    "{}\n{}",
                    skin_preamble(),
                    include_str!("../../shaders/skin/skin.wgsl")
                )
                .into(),
            ),
        });
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("rigblend skin bind group layout"),
            entries: &[
                wgpu::BindGroupLayoutEntry {
                    binding: 0,
                    visibility: wgpu::ShaderStages::COMPUTE,
                    ty: wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Uniform,
                        has_dynamic_offset: false,
                        min_binding_size: None,
                    },
                    count: None,
                },
                storage_entry(1, true),
                storage_entry(2, true),
                storage_entry(3, true),
                storage_entry(4, true),
                storage_entry(5, true),
                storage_entry(6, false),
            ],
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("rigblend skin pipeline layout"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some("rigblend skin pipeline"),
            layout: Some(&pipeline_layout),
            module: &module,
            entry_point: Some("skin_main"),
            compilation_options: Default::default(),
            cache: None,
        });

        // The rig's instance list and the static layout of the palette and weight buffers.
        let found = rig.instances().map_err(SkinError::from)?;
        let mut skin_slots: Vec<Option<(u32, usize)>> = vec![None; rig.skins.len()];
        let mut palette_len = 0u32;
        let mut weight_len = 0u32;
        let mut instances = Vec::with_capacity(found.len());
        let mut pending = Vec::with_capacity(found.len());
        for &listed in &found {
            // A skinned copy: its base (the primitive skinned once, hidden) comes first, at
            // copy 0; the copy itself takes a one-entry palette and no morph weights.
            let skinned_copy = listed.is_skinned() && listed.copy.is_some();
            if skinned_copy && listed.copy.is_some_and(|(k, _)| k > 0) {
                palette_len += 1;
                pending.push((listed, palette_len - 1, weight_len, Entry::Copy));
                continue;
            }
            let (instance, entry) = if skinned_copy {
                (
                    Instance {
                        copy: None,
                        ..listed
                    },
                    Entry::Base,
                )
            } else {
                (listed, Entry::Posed)
            };
            let prim = &rig.meshes[instance.mesh].primitives[instance.primitive];
            let palette_offset = match instance.skin {
                Some(s) if s >= rig.skins.len() => {
                    return Err(SkinError::MissingPalette {
                        node: instance.node,
                        skin: s,
                        palettes: rig.skins.len(),
                    }
                    .into())
                }
                Some(s) => match skin_slots[s] {
                    Some((offset, _)) => offset,
                    None => {
                        let offset = palette_len;
                        let joints = rig.skins[s].joints.len();
                        skin_slots[s] = Some((offset, joints));
                        palette_len += joints as u32;
                        offset
                    }
                },
                None => {
                    palette_len += 1;
                    palette_len - 1
                }
            };
            let weight_offset = weight_len;
            weight_len += prim.targets.len() as u32;
            pending.push((instance, palette_offset, weight_offset, entry));
            if entry == Entry::Base {
                palette_len += 1;
                pending.push((listed, palette_len - 1, weight_len, Entry::Copy));
            }
        }
        let palette_buffer = buffer_with(
            ctx,
            "rigblend skin palettes",
            &[],
            palette_len as usize * std::mem::size_of::<GpuPaletteEntry>(),
            wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
        )?;
        let weights_buffer = buffer_with(
            ctx,
            "rigblend skin morph weights",
            &[],
            weight_len as usize * 4,
            wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
        )?;

        let mut base = None;
        for (instance, palette_offset, weight_offset, entry) in pending {
            let prim = &rig.meshes[instance.mesh].primitives[instance.primitive];
            let buffers = (&palette_buffer, &weights_buffer);
            let uploaded = match (entry, base) {
                (Entry::Copy, Some(b)) => Self::upload_copy(
                    ctx,
                    &layout,
                    instance,
                    (b, &instances[b]),
                    palette_offset,
                    buffers,
                ),
                _ => Self::upload_instance(
                    ctx,
                    &layout,
                    rig,
                    instance,
                    (palette_offset, weight_offset),
                    buffers,
                )
                .map(|mut u| {
                    u.hidden = entry == Entry::Base;
                    u
                }),
            }
            .map_err(|e| match e {
                GpuError::Skin(source) => GpuError::Skin(SkinError::InPrimitive {
                    node: instance.node,
                    mesh: instance.mesh,
                    primitive: instance.primitive,
                    error: Box::new(source),
                }),
                other => other,
            })?;
            debug_assert!(entry == Entry::Copy || uploaded.target_count == prim.targets.len());
            if entry == Entry::Base {
                base = Some(instances.len());
            }
            instances.push(uploaded);
        }
        ctx.check("creating the GPU skinner")?;
        let posed = (0..instances.len())
            .filter(|&i| !instances[i].hidden)
            .collect();
        Ok(Self {
            pipeline,
            instances,
            posed,
            skin_slots,
            palette_buffer,
            weights_buffer,
            palette_staging: Vec::with_capacity(palette_len as usize),
            weight_staging: Vec::with_capacity(weight_len as usize),
            method: None,
        })
    }

    fn upload_instance(
        ctx: &GpuContext,
        layout: &wgpu::BindGroupLayout,
        rig: &Rig,
        instance: Instance,
        (palette_offset, weight_offset): (u32, u32),
        (palette_buffer, weights_buffer): (&wgpu::Buffer, &wgpu::Buffer),
    ) -> Result<GpuInstance, GpuError> {
        let Instance {
            node,
            mesh,
            primitive,
            skin,
            ..
        } = instance;
        let prim = &rig.meshes[mesh].primitives[primitive];
        let n = prim.positions.len();
        let vertex_count = u32::try_from(n).map_err(|_| GpuError::OverLimit {
            what: "vertices of one primitive".to_string(),
            requested: n as u64,
            limit: u64::from(u32::MAX),
        })?;
        SkinError::check_morph_targets(prim.targets.len())?;
        if let Some(normals) = &prim.normals {
            SkinError::check_length("input", Attribute::Normals, n, normals.len())?;
        }
        let vertices: Vec<GpuInVertex> = (0..n)
            .map(|v| GpuInVertex {
                position: prim.positions[v].extend(1.0).to_array(),
                normal: prim
                    .normals
                    .as_ref()
                    .map_or([0.0; 4], |ns| ns[v].extend(0.0).to_array()),
            })
            .collect();
        let mut deltas = vec![[0f32; 4]; n * 2 * prim.targets.len()];
        for (t, target) in prim.targets.iter().enumerate() {
            for (slot, (attribute, values)) in [
                (Attribute::Positions, &target.positions),
                (Attribute::Normals, &target.normals),
            ]
            .into_iter()
            .enumerate()
            {
                let Some(values) = values else { continue };
                if values.len() != n {
                    return Err(SkinError::MorphTargetLength {
                        target: t,
                        attribute,
                        expected: n,
                        actual: values.len(),
                    }
                    .into());
                }
                for (v, d) in values.iter().enumerate() {
                    deltas[(t * n + v) * 2 + slot] = d.extend(0.0).to_array();
                }
            }
        }
        let mut influence_count = 0u32;
        let influences: Vec<GpuInfluence> = match (skin, &prim.influences) {
            (Some(s), Some(inf)) => {
                validate_influences(inf, rig.skins[s].joints.len(), n)?;
                influence_count = inf.count as u32;
                inf.joints
                    .iter()
                    .zip(&inf.weights)
                    .map(|(j, w)| GpuInfluence {
                        joints: std::array::from_fn(|k| {
                            u32::from(j[2 * k]) | (u32::from(j[2 * k + 1]) << 16)
                        }),
                        w0: [w[0], w[1], w[2], w[3]],
                        w1: [w[4], w[5], w[6], w[7]],
                    })
                    .collect()
            }
            _ => Vec::new(),
        };
        let storage = wgpu::BufferUsages::STORAGE;
        let label = |what: &str| {
            format!("rigblend skin {what} (node {node} mesh {mesh} primitive {primitive})")
        };
        let vertex_buffer = buffer_with(
            ctx,
            &label("input vertices"),
            bytemuck::cast_slice(&vertices),
            32,
            storage,
        )?;
        let influence_buffer = buffer_with(
            ctx,
            &label("influences"),
            bytemuck::cast_slice(&influences),
            48,
            storage,
        )?;
        let delta_buffer = buffer_with(
            ctx,
            &label("morph deltas"),
            bytemuck::cast_slice(&deltas),
            16,
            storage,
        )?;
        let output_bytes = (n * std::mem::size_of::<SkinnedVertex>()).max(32) as u64;
        ctx.check_storage_size(&label("output"), output_bytes)?;
        let output = ctx.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some(&label("output")),
            size: output_bytes,
            usage: wgpu::BufferUsages::STORAGE
                | wgpu::BufferUsages::VERTEX
                | wgpu::BufferUsages::COPY_SRC,
            mapped_at_creation: false,
        });
        let params = GpuParams {
            vertex_count,
            target_count: prim.targets.len() as u32,
            influence_count,
            method: 0,
            skinned: u32::from(skin.is_some()),
            has_normals: u32::from(prim.normals.is_some()),
            palette_offset,
            weight_offset,
        };
        let params_buffer = ctx
            .device
            .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(&label("params")),
                contents: bytemuck::bytes_of(&params),
                usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            });
        let bind_group = ctx.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some(&label("bind group")),
            layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: params_buffer.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: vertex_buffer.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 2,
                    resource: influence_buffer.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 3,
                    resource: delta_buffer.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 4,
                    resource: weights_buffer.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 5,
                    resource: palette_buffer.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 6,
                    resource: output.as_entire_binding(),
                },
            ],
        });
        Ok(GpuInstance {
            instance,
            vertex_count,
            target_count: prim.targets.len(),
            params,
            default_weights: instance.default_morph_weights(rig).to_vec(),
            copy_of: None,
            hidden: false,
            params_buffer,
            output,
            bind_group,
            _inputs: vec![vertex_buffer, influence_buffer, delta_buffer],
        })
    }

    /// A skinned copy: the base entry's output is its input, its one-entry palette at
    /// `palette_offset` its copy matrix (written each frame), no influences and no morph
    /// targets (the base applied both).
    fn upload_copy(
        ctx: &GpuContext,
        layout: &wgpu::BindGroupLayout,
        instance: Instance,
        (base_index, base): (usize, &GpuInstance),
        palette_offset: u32,
        (palette_buffer, weights_buffer): (&wgpu::Buffer, &wgpu::Buffer),
    ) -> Result<GpuInstance, GpuError> {
        let Instance {
            node,
            mesh,
            primitive,
            ..
        } = instance;
        let copy = instance.copy.map_or(0, |(k, _)| k);
        let label = |what: &str| {
            format!(
                "rigblend skin {what} (node {node} mesh {mesh} primitive {primitive} copy {copy})"
            )
        };
        let storage = wgpu::BufferUsages::STORAGE;
        let influence_buffer = buffer_with(ctx, &label("influences"), &[], 48, storage)?;
        let delta_buffer = buffer_with(ctx, &label("morph deltas"), &[], 16, storage)?;
        let n = base.vertex_count as usize;
        let output_bytes = (n * std::mem::size_of::<SkinnedVertex>()).max(32) as u64;
        ctx.check_storage_size(&label("output"), output_bytes)?;
        let output = ctx.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some(&label("output")),
            size: output_bytes,
            usage: wgpu::BufferUsages::STORAGE
                | wgpu::BufferUsages::VERTEX
                | wgpu::BufferUsages::COPY_SRC,
            mapped_at_creation: false,
        });
        let params = GpuParams {
            vertex_count: base.vertex_count,
            target_count: 0,
            influence_count: 0,
            method: 0,
            skinned: 0,
            has_normals: base.params.has_normals,
            palette_offset,
            weight_offset: 0,
        };
        let params_buffer = ctx
            .device
            .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(&label("params")),
                contents: bytemuck::bytes_of(&params),
                usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            });
        let bind_group = ctx.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some(&label("bind group")),
            layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: params_buffer.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: base.output.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 2,
                    resource: influence_buffer.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 3,
                    resource: delta_buffer.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 4,
                    resource: weights_buffer.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 5,
                    resource: palette_buffer.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 6,
                    resource: output.as_entire_binding(),
                },
            ],
        });
        Ok(GpuInstance {
            instance,
            vertex_count: base.vertex_count,
            target_count: 0,
            params,
            default_weights: Vec::new(),
            copy_of: Some(base_index),
            hidden: false,
            params_buffer,
            output,
            bind_group,
            _inputs: vec![influence_buffer, delta_buffer],
        })
    }

    /// Skins one frame: writes the palettes (matrix, dual quaternion, scale/shear) and morph
    /// weights, then runs one compute pass in one submission. Does not wait for the GPU;
    /// the output buffers can be used by later submissions on the same queue.
    ///
    /// # Errors
    /// [`GpuError::Skin`] when the frame lacks a node's world matrix or a skin's palette, a
    /// palette's length differs from its skin's joint count, or a mesh instance's morph
    /// weights do not match its targets; [`GpuError::Wgpu`] or [`GpuError::DeviceLost`] as
    /// wgpu reports them.
    pub fn skin(
        &mut self,
        ctx: &GpuContext,
        frame: &FramePose,
        method: SkinningMethod,
    ) -> Result<(), GpuError> {
        self.palette_staging.clear();
        self.weight_staging.clear();
        // Palette offsets were assigned in instance order, each skin at its first instance:
        // walking the instances in the same order fills the buffer front to back.
        let mut next_offset = 0u32;
        for gpu_instance in &self.instances {
            let instance = &gpu_instance.instance;
            let offset = gpu_instance.params.palette_offset;
            if offset < next_offset {
                continue; // this instance's skin is already written
            }
            debug_assert_eq!(offset, next_offset);
            let node_world = || {
                frame
                    .world
                    .get(instance.node)
                    .ok_or(SkinError::NodeOutOfFrame {
                        node: instance.node,
                        world_len: frame.world.len(),
                    })
            };
            if gpu_instance.copy_of.is_some() {
                node_world()?;
                let copy = instance.copy_matrix(&frame.world).unwrap_or(Mat4::IDENTITY);
                self.palette_staging.push(GpuPaletteEntry::of_matrix(&copy));
                next_offset += 1;
                continue;
            }
            match instance.skin {
                Some(s) => {
                    let Some((_, joints)) = self.skin_slots[s] else {
                        continue;
                    };
                    let palette = frame.palettes.get(s).ok_or(SkinError::MissingPalette {
                        node: instance.node,
                        skin: s,
                        palettes: frame.palettes.len(),
                    })?;
                    if palette.len() != joints {
                        return Err(SkinError::PaletteLength {
                            skin: s,
                            expected: joints,
                            actual: palette.len(),
                        }
                        .into());
                    }
                    self.palette_staging
                        .extend(palette.iter().map(GpuPaletteEntry::of));
                    next_offset += joints as u32;
                }
                None => {
                    let world = *node_world()?;
                    // The node's world matrix, times the instance transform for a copy.
                    let moved = instance.vertex_matrix(&frame.world).unwrap_or(world);
                    self.palette_staging
                        .push(GpuPaletteEntry::of_matrix(&moved));
                    next_offset += 1;
                }
            }
            debug_assert_eq!(self.palette_staging.len(), next_offset as usize);
        }
        for gpu_instance in &self.instances {
            if gpu_instance.copy_of.is_some() {
                continue; // its base applied the morph weights
            }
            let instance = &gpu_instance.instance;
            let target_count = gpu_instance.target_count;
            let weights = instance.select_morph_weights(
                &frame.morph_weights,
                target_count,
                &gpu_instance.default_weights,
            );
            if weights.len() != target_count {
                return Err(SkinError::InPrimitive {
                    node: instance.node,
                    mesh: instance.mesh,
                    primitive: instance.primitive,
                    error: Box::new(SkinError::MorphWeightCount {
                        expected: target_count,
                        actual: weights.len(),
                    }),
                }
                .into());
            }
            self.weight_staging.extend_from_slice(weights);
        }
        if !self.palette_staging.is_empty() {
            ctx.queue.write_buffer(
                &self.palette_buffer,
                0,
                bytemuck::cast_slice(&self.palette_staging),
            );
        }
        if !self.weight_staging.is_empty() {
            ctx.queue.write_buffer(
                &self.weights_buffer,
                0,
                bytemuck::cast_slice(&self.weight_staging),
            );
        }
        if self.method != Some(method) {
            for instance in &mut self.instances {
                instance.params.method = method_code(method);
                ctx.queue.write_buffer(
                    &instance.params_buffer,
                    0,
                    bytemuck::bytes_of(&instance.params),
                );
            }
            self.method = Some(method);
        }
        let mut encoder = ctx
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("rigblend skin frame"),
            });
        {
            let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("rigblend skin pass"),
                timestamp_writes: None,
            });
            pass.set_pipeline(&self.pipeline);
            for instance in &self.instances {
                if instance.vertex_count == 0 {
                    continue;
                }
                let groups =
                    ctx.workgroups("skinning vertices", instance.vertex_count, SKIN_WORKGROUP)?;
                pass.set_bind_group(0, &instance.bind_group, &[]);
                pass.dispatch_workgroups(groups, 1, 1);
            }
        }
        ctx.queue.submit([encoder.finish()]);
        ctx.check("skinning a frame")
    }

    /// The instance list the skinner was built from ([`Rig::instances`]), in output order
    /// (an instanced skinned copy is one entry per copy; see the module docs).
    pub fn instances(&self) -> impl ExactSizeIterator<Item = &Instance> {
        self.posed_entries().map(|i| &i.instance)
    }

    /// The entries that are posed primitives (not the hidden bases of instanced copies).
    fn posed_entries(&self) -> impl ExactSizeIterator<Item = &GpuInstance> {
        self.posed.iter().map(|&i| &self.instances[i])
    }

    /// Per posed primitive, in [`crate::skin::ScenePoser`] order: `(node, mesh, primitive,
    /// output buffer, vertex count)`. The buffers hold [`SkinnedVertex`] values
    /// ([`SkinnedVertex::LAYOUT`]) and have `STORAGE | VERTEX | COPY_SRC` usage.
    ///
    /// Each `EXT_mesh_gpu_instancing` copy of a skinned primitive has its own buffer (the
    /// skinned primitive moved by the copy's [`Instance::copy_matrix`]); use
    /// [`GpuSkinner::instances`] alongside to tell copies apart.
    pub fn outputs(
        &self,
    ) -> impl ExactSizeIterator<Item = (usize, usize, usize, &wgpu::Buffer, u32)> {
        self.posed_entries().map(|i| {
            let Instance {
                node,
                mesh,
                primitive,
                ..
            } = i.instance;
            (node, mesh, primitive, &i.output, i.vertex_count)
        })
    }

    /// Copies every output buffer back to the CPU (waits for the GPU; for tests and tools).
    ///
    /// # Errors
    /// What [`GpuContext::read_buffer`] reports.
    pub fn read_back(&self, ctx: &GpuContext) -> Result<Vec<Vec<SkinnedVertex>>, GpuError> {
        self.posed_entries()
            .map(|i| {
                if i.vertex_count == 0 {
                    return Ok(Vec::new());
                }
                let bytes = u64::from(i.vertex_count) * std::mem::size_of::<SkinnedVertex>() as u64;
                let raw = ctx.read_buffer("skinned vertices", &i.output, bytes)?;
                Ok(bytemuck::pod_collect_to_vec(&raw))
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gpu::wgsl::{assert_layout_matches, tagged_functions};

    #[test]
    fn shader_structs_match_their_rust_layouts() {
        assert_layout_matches(
            "GpuParams",
            GpuParams::FIELDS,
            std::mem::size_of::<GpuParams>(),
        );
        assert_layout_matches("GpuInVertex", GpuInVertex::FIELDS, size_of::<GpuInVertex>());
        assert_layout_matches(
            "GpuInfluence",
            GpuInfluence::FIELDS,
            size_of::<GpuInfluence>(),
        );
        assert_layout_matches(
            "GpuPaletteEntry",
            GpuPaletteEntry::FIELDS,
            std::mem::size_of::<GpuPaletteEntry>(),
        );
        assert_eq!(std::mem::size_of::<GpuPaletteEntry>(), 144);
        assert_layout_matches(
            "SkinnedVertex",
            SkinnedVertex::FIELDS,
            size_of::<SkinnedVertex>(),
        );
        assert!(SkinnedVertex::wgsl().contains("position: vec4<f32>"));
        assert!(GpuPaletteEntry::wgsl().contains("matrix: mat4x4<f32>,"));
    }

    #[test]
    fn every_skin_shader_function_names_its_cpu_mirror_as_the_docs_do() {
        let shader = include_str!("../../shaders/skin/skin.wgsl");
        let mut tagged: Vec<(String, String)> = tagged_functions(shader)
            .into_iter()
            .map(|(name, tag)| {
                let rust = tag.strip_prefix("mirrors:").unwrap_or_else(|| {
                    panic!("skin.wgsl: fn {name} needs a `// mirrors:` tag, got {tag:?}")
                });
                (name, rust.to_owned())
            })
            .collect();
        let mut documented: Vec<(String, String)> = include_str!("gpu.rs")
            .lines()
            .filter_map(|l| l.strip_prefix("//! | `"))
            .filter(|row| !row.starts_with("--"))
            .filter_map(|row| {
                let mut cells = row.split(" | ");
                let wgsl = cells.next()?.trim_matches('`').to_owned();
                let rust = cells.next()?.trim_end_matches(" |").replace('`', "");
                Some((wgsl, rust))
            })
            .collect();
        tagged.sort();
        documented.sort();
        assert_eq!(
            tagged, documented,
            "skin.wgsl tags vs the table in src/skin/gpu.rs"
        );
        let cpu = include_str!("cpu.rs");
        for (_, rust) in &tagged {
            for path in rust.split(", ") {
                let f = path.rsplit("::").next().unwrap_or(path);
                assert!(
                    cpu.contains(&format!("fn {f}(")),
                    "{path} is not in src/skin/cpu.rs"
                );
            }
        }
    }
}
