//! A small glTF 2.0 writer for rigblend's own rigs.
//!
//! [`GltfBuilder`] collects nodes, one or more skins, meshes, materials and LINEAR animation
//! channels, packs every array into one binary buffer and writes a `.glb`. It uses
//! `serde_json` only (the `gltf` crate stays in [`crate::import`]), and the output is
//! deterministic byte for byte: the JSON comes from typed structs in a fixed field order,
//! floats are written with the shortest representation that round-trips `f32`, and the
//! buffer layout depends only on the order of the calls.
//!
//! Layout rules the writer follows (glTF 2.0, sections 3.6 and 4.4):
//! - one buffer view per accessor, every view starting on a 4-byte boundary;
//! - vertex attributes use target `ARRAY_BUFFER`, indices `ELEMENT_ARRAY_BUFFER`,
//!   animation and inverse-bind data have no target;
//! - `POSITION` and every animation input accessor carry `min` and `max`;
//! - the JSON chunk is padded with spaces and the BIN chunk with zeros to 4 bytes.
//!
//! The rigs themselves live in `rigs.rs` ([`rigs::ALL`], used by `examples/make_assets.rs`
//! and the asset tests); `shapes.rs` builds their geometry and weights.

mod error;
#[doc(hidden)]
pub mod rigs;
mod shapes;

pub use error::AuthoringError;

use crate::scene::Trs;
use glam::{Mat4, Quat, Vec2, Vec3, Vec4};
use serde::Serialize;
use std::collections::BTreeMap;

/// `componentType` codes (glTF 2.0, 3.6.2.2).
const COMPONENT_U8: u32 = 5121;
const COMPONENT_U16: u32 = 5123;
const COMPONENT_U32: u32 = 5125;
const COMPONENT_F32: u32 = 5126;
/// `bufferView.target` codes.
const TARGET_ARRAY_BUFFER: u32 = 34962;
const TARGET_ELEMENT_ARRAY_BUFFER: u32 = 34963;
/// How far a quaternion's length may be from 1 before it is rejected rather than normalised.
const UNIT_TOLERANCE: f32 = 1e-3;

/// A material: a constant base colour, fully rough and non-metallic.
#[derive(Clone, Debug, PartialEq)]
pub struct MaterialSpec {
    /// Name written into the file.
    pub name: String,
    /// Linear RGBA base colour factor.
    pub base_color: Vec4,
    /// Whether back faces are shown.
    pub double_sided: bool,
}

/// `JOINTS_0` data in one of the two unsigned component types glTF allows.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum JointIndices<'a> {
    /// Unsigned bytes: up to 256 joints.
    U8(&'a [[u8; 4]]),
    /// Unsigned shorts: up to 65 536 joints.
    U16(&'a [[u16; 4]]),
}

impl JointIndices<'_> {
    fn len(&self) -> usize {
        match self {
            Self::U8(v) => v.len(),
            Self::U16(v) => v.len(),
        }
    }

    /// The largest index that has a non-zero weight, or 0.
    fn max_used(&self, weights: &[Vec4]) -> u16 {
        let mut max = 0u16;
        for i in 0..self.len() {
            let joints: [u16; 4] = match self {
                Self::U8(v) => v[i].map(u16::from),
                Self::U16(v) => v[i],
            };
            let w = weights.get(i).copied().unwrap_or(Vec4::ZERO).to_array();
            for k in 0..4 {
                if w[k] != 0.0 {
                    max = max.max(joints[k]);
                }
            }
        }
        max
    }
}

/// Triangle indices in one of the two component types the rigs use.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Indices<'a> {
    /// Unsigned shorts.
    U16(&'a [u16]),
    /// Unsigned ints.
    U32(&'a [u32]),
}

impl Indices<'_> {
    fn len(&self) -> usize {
        match self {
            Self::U16(v) => v.len(),
            Self::U32(v) => v.len(),
        }
    }

    fn max(&self) -> Option<u32> {
        match self {
            Self::U16(v) => v.iter().copied().max().map(u32::from),
            Self::U32(v) => v.iter().copied().max(),
        }
    }
}

/// One triangle-list primitive. Every present attribute has one item per position.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PrimitiveSpec<'a> {
    /// `POSITION`.
    pub positions: &'a [Vec3],
    /// `NORMAL` (unit length).
    pub normals: Option<&'a [Vec3]>,
    /// `TEXCOORD_0`.
    pub uvs: Option<&'a [Vec2]>,
    /// `COLOR_0`, linear RGBA.
    pub colors: Option<&'a [Vec4]>,
    /// `JOINTS_0`; requires `weights`.
    pub joints: Option<JointIndices<'a>>,
    /// `WEIGHTS_0`; requires `joints`. Each row should sum to 1.
    pub weights: Option<&'a [Vec4]>,
    /// Triangle list indices.
    pub indices: Indices<'a>,
    /// Material index from [`GltfBuilder::add_material`].
    pub material: Option<usize>,
}

/// The keyframe values of one LINEAR channel.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ChannelValues<'a> {
    /// Node translation keys.
    Translation(&'a [Vec3]),
    /// Node rotation keys (unit quaternions; consecutive keys should have a positive dot
    /// product, since glTF readers slerp the short way).
    Rotation(&'a [Quat]),
    /// Node scale keys.
    Scale(&'a [Vec3]),
}

impl ChannelValues<'_> {
    fn len(&self) -> usize {
        match self {
            Self::Translation(v) | Self::Scale(v) => v.len(),
            Self::Rotation(v) => v.len(),
        }
    }
}

/// One animation channel: a node property keyed at `times` with LINEAR interpolation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ChannelSpec<'a> {
    /// Target node index.
    pub node: usize,
    /// Key times in seconds, non-negative and strictly increasing.
    pub times: &'a [f32],
    /// Key values, one per time.
    pub values: ChannelValues<'a>,
}

// ---- JSON document model (field order here is the order in the file) ----

#[derive(Serialize)]
#[serde(rename_all = "camelCase")]
struct DocJson<'a> {
    asset: AssetJson,
    #[serde(skip_serializing_if = "<[_]>::is_empty")]
    extensions_used: &'a [&'static str],
    scene: usize,
    scenes: [&'a SceneJson; 1],
    nodes: &'a [NodeJson],
    #[serde(skip_serializing_if = "<[_]>::is_empty")]
    meshes: &'a [MeshJson],
    #[serde(skip_serializing_if = "<[_]>::is_empty")]
    materials: &'a [MaterialJson],
    #[serde(skip_serializing_if = "<[_]>::is_empty")]
    skins: &'a [SkinJson],
    #[serde(skip_serializing_if = "<[_]>::is_empty")]
    animations: &'a [AnimationJson],
    accessors: &'a [AccessorJson],
    buffer_views: &'a [BufferViewJson],
    buffers: [BufferJson; 1],
}

#[derive(Serialize)]
struct AssetJson {
    version: &'static str,
    generator: &'static str,
}

#[derive(Serialize)]
struct SceneJson {
    name: String,
    nodes: Vec<usize>,
}

#[derive(Serialize)]
struct NodeJson {
    name: String,
    #[serde(skip_serializing_if = "Vec::is_empty")]
    children: Vec<usize>,
    #[serde(skip_serializing_if = "Option::is_none")]
    mesh: Option<usize>,
    #[serde(skip_serializing_if = "Option::is_none")]
    skin: Option<usize>,
    #[serde(skip_serializing_if = "Option::is_none")]
    translation: Option<[f32; 3]>,
    #[serde(skip_serializing_if = "Option::is_none")]
    rotation: Option<[f32; 4]>,
    #[serde(skip_serializing_if = "Option::is_none")]
    scale: Option<[f32; 3]>,
    #[serde(skip_serializing_if = "Option::is_none")]
    extensions: Option<NodeExtensionsJson>,
}

#[derive(Serialize)]
struct NodeExtensionsJson {
    #[serde(rename = "EXT_mesh_gpu_instancing")]
    gpu_instancing: InstancingJson,
}

#[derive(Serialize)]
struct InstancingJson {
    attributes: InstancingAttributesJson,
}

#[derive(Serialize)]
#[serde(rename_all = "UPPERCASE")]
struct InstancingAttributesJson {
    translation: usize,
    rotation: usize,
    scale: usize,
}

#[derive(Serialize)]
struct MeshJson {
    name: String,
    primitives: Vec<PrimitiveJson>,
}

#[derive(Serialize)]
struct PrimitiveJson {
    attributes: BTreeMap<&'static str, usize>,
    indices: usize,
    #[serde(skip_serializing_if = "Option::is_none")]
    material: Option<usize>,
    mode: u32,
}

#[derive(Serialize)]
#[serde(rename_all = "camelCase")]
struct MaterialJson {
    name: String,
    pbr_metallic_roughness: PbrJson,
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    double_sided: bool,
}

#[derive(Serialize)]
#[serde(rename_all = "camelCase")]
struct PbrJson {
    base_color_factor: [f32; 4],
    metallic_factor: f32,
    roughness_factor: f32,
}

#[derive(Serialize)]
#[serde(rename_all = "camelCase")]
struct SkinJson {
    name: String,
    inverse_bind_matrices: usize,
    joints: Vec<usize>,
    #[serde(skip_serializing_if = "Option::is_none")]
    skeleton: Option<usize>,
}

#[derive(Serialize)]
struct AnimationJson {
    name: String,
    channels: Vec<AnimChannelJson>,
    samplers: Vec<SamplerJson>,
}

#[derive(Serialize)]
struct AnimChannelJson {
    sampler: usize,
    target: TargetJson,
}

#[derive(Serialize)]
struct TargetJson {
    node: usize,
    path: &'static str,
}

#[derive(Serialize)]
struct SamplerJson {
    input: usize,
    interpolation: &'static str,
    output: usize,
}

#[derive(Serialize)]
#[serde(rename_all = "camelCase")]
struct AccessorJson {
    buffer_view: usize,
    component_type: u32,
    count: usize,
    #[serde(rename = "type")]
    kind: &'static str,
    #[serde(skip_serializing_if = "Option::is_none")]
    min: Option<Vec<f32>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    max: Option<Vec<f32>>,
}

#[derive(Serialize)]
#[serde(rename_all = "camelCase")]
struct BufferViewJson {
    buffer: usize,
    byte_offset: usize,
    byte_length: usize,
    #[serde(skip_serializing_if = "Option::is_none")]
    target: Option<u32>,
}

#[derive(Serialize)]
#[serde(rename_all = "camelCase")]
struct BufferJson {
    byte_length: usize,
}

/// Collects a glTF document and writes it as a `.glb`.
///
/// Indices returned by the `add_*` methods are the glTF indices in the output file.
#[derive(Default)]
pub struct GltfBuilder {
    nodes: Vec<NodeJson>,
    parents: Vec<Option<usize>>,
    meshes: Vec<MeshJson>,
    /// Per mesh: the largest joint index any of its primitives uses, if skinned.
    mesh_max_joint: Vec<Option<u16>>,
    materials: Vec<MaterialJson>,
    skins: Vec<SkinJson>,
    skin_joint_counts: Vec<usize>,
    animations: Vec<AnimationJson>,
    accessors: Vec<AccessorJson>,
    buffer_views: Vec<BufferViewJson>,
    bin: Vec<u8>,
    scene: Option<SceneJson>,
    /// Animation input accessors by the bit pattern of their times, so channels keyed at
    /// the same times share one accessor.
    shared_inputs: BTreeMap<Vec<u32>, usize>,
}

impl GltfBuilder {
    /// An empty document.
    #[must_use]
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds a node with the given local transform and returns its index.
    ///
    /// Identity parts of the transform are left out of the file.
    pub fn add_node(&mut self, name: &str, trs: Trs) -> Result<usize, AuthoringError> {
        let what = || format!("node {name:?}");
        check_finite(&trs.translation.to_array(), what)?;
        check_finite(&trs.scale.to_array(), what)?;
        let rotation = unit_quat(trs.rotation, what)?;
        self.nodes.push(NodeJson {
            name: name.to_owned(),
            children: Vec::new(),
            mesh: None,
            skin: None,
            translation: (trs.translation != Vec3::ZERO).then(|| trs.translation.to_array()),
            rotation: (rotation != Quat::IDENTITY).then(|| rotation.to_array()),
            scale: (trs.scale != Vec3::ONE).then(|| trs.scale.to_array()),
            extensions: None,
        });
        self.parents.push(None);
        Ok(self.nodes.len() - 1)
    }

    /// Makes `child` a child of `parent`, refusing anything that would not be a tree.
    pub fn add_child(&mut self, parent: usize, child: usize) -> Result<(), AuthoringError> {
        self.check_node(parent)?;
        self.check_node(child)?;
        let refuse = |reason| AuthoringError::Hierarchy {
            parent,
            child,
            reason,
        };
        if parent == child {
            return Err(refuse("a node cannot be its own child"));
        }
        if self.parents[child].is_some() {
            return Err(refuse("the child already has a parent"));
        }
        let mut ancestor = Some(parent);
        while let Some(a) = ancestor {
            if a == child {
                return Err(refuse("the link would make a cycle"));
            }
            ancestor = self.parents[a];
        }
        self.parents[child] = Some(parent);
        self.nodes[parent].children.push(child);
        Ok(())
    }

    /// Attaches a mesh (and optionally a skin) to a node.
    pub fn set_mesh(
        &mut self,
        node: usize,
        mesh: usize,
        skin: Option<usize>,
    ) -> Result<(), AuthoringError> {
        self.check_node(node)?;
        check_index("mesh", mesh, self.meshes.len())?;
        if let Some(skin) = skin {
            check_index("skin", skin, self.skins.len())?;
        }
        self.nodes[node].mesh = Some(mesh);
        self.nodes[node].skin = skin;
        Ok(())
    }

    /// Draws the node's mesh once per instance with `EXT_mesh_gpu_instancing`: each
    /// instance's transform (applied before the node's world transform, as the extension
    /// says) is written as `TRANSLATION`, `ROTATION` and `SCALE` accessors, and the file
    /// lists the extension in `extensionsUsed`. Call after [`GltfBuilder::set_mesh`];
    /// calling again replaces the instances.
    pub fn set_gpu_instances(
        &mut self,
        node: usize,
        instances: &[Trs],
    ) -> Result<(), AuthoringError> {
        self.check_node(node)?;
        let refuse = |reason| AuthoringError::Instancing { node, reason };
        if self.nodes[node].mesh.is_none() {
            return Err(refuse("needs a mesh on the node"));
        }
        if instances.is_empty() {
            return Err(refuse("needs at least one instance"));
        }
        let mut rotations = Vec::with_capacity(instances.len());
        for (k, trs) in instances.iter().enumerate() {
            let what = || format!("node {node} instance {k}");
            check_finite(&trs.translation.to_array(), what)?;
            check_finite(&trs.scale.to_array(), what)?;
            rotations.push(unit_quat(trs.rotation, what)?);
        }
        let translations: Vec<Vec3> = instances.iter().map(|t| t.translation).collect();
        let scales: Vec<Vec3> = instances.iter().map(|t| t.scale).collect();
        let count = instances.len();
        let translation = self.push_accessor(
            &vec3_bytes(&translations),
            None,
            COMPONENT_F32,
            count,
            "VEC3",
            None,
        );
        let rotation = self.push_accessor(
            &floats_bytes(rotations.iter().flat_map(|q| q.to_array())),
            None,
            COMPONENT_F32,
            count,
            "VEC4",
            None,
        );
        let scale = self.push_accessor(
            &vec3_bytes(&scales),
            None,
            COMPONENT_F32,
            count,
            "VEC3",
            None,
        );
        self.nodes[node].extensions = Some(NodeExtensionsJson {
            gpu_instancing: InstancingJson {
                attributes: InstancingAttributesJson {
                    translation,
                    rotation,
                    scale,
                },
            },
        });
        Ok(())
    }

    /// Adds a material and returns its index.
    pub fn add_material(&mut self, material: &MaterialSpec) -> Result<usize, AuthoringError> {
        check_finite(&material.base_color.to_array(), || {
            format!("material {:?}", material.name)
        })?;
        self.materials.push(MaterialJson {
            name: material.name.clone(),
            pbr_metallic_roughness: PbrJson {
                base_color_factor: material.base_color.to_array(),
                metallic_factor: 0.0,
                roughness_factor: 1.0,
            },
            double_sided: material.double_sided,
        });
        Ok(self.materials.len() - 1)
    }

    /// Adds a mesh made of the given triangle-list primitives and returns its index.
    pub fn add_mesh(
        &mut self,
        name: &str,
        primitives: &[PrimitiveSpec],
    ) -> Result<usize, AuthoringError> {
        for (i, p) in primitives.iter().enumerate() {
            self.validate_primitive(name, i, p)?;
        }
        let mut json = Vec::with_capacity(primitives.len());
        let mut max_joint: Option<u16> = None;
        for p in primitives {
            let mut attributes = BTreeMap::new();
            let (min, max) = bounds(p.positions);
            let position = self.push_accessor(
                &vec3_bytes(p.positions),
                Some(TARGET_ARRAY_BUFFER),
                COMPONENT_F32,
                p.positions.len(),
                "VEC3",
                Some((min.to_vec(), max.to_vec())),
            );
            attributes.insert("POSITION", position);
            if let Some(normals) = p.normals {
                let a = self.push_vertex_accessor(&vec3_bytes(normals), COMPONENT_F32, "VEC3");
                attributes.insert("NORMAL", a);
            }
            if let Some(uvs) = p.uvs {
                let bytes = floats_bytes(uvs.iter().flat_map(|v| v.to_array()));
                attributes.insert(
                    "TEXCOORD_0",
                    self.push_vertex_accessor(&bytes, COMPONENT_F32, "VEC2"),
                );
            }
            if let Some(colors) = p.colors {
                let a = self.push_vertex_accessor(&vec4_bytes(colors), COMPONENT_F32, "VEC4");
                attributes.insert("COLOR_0", a);
            }
            if let (Some(joints), Some(weights)) = (p.joints, p.weights) {
                let (bytes, component) = match joints {
                    JointIndices::U8(v) => (v.iter().flatten().copied().collect(), COMPONENT_U8),
                    JointIndices::U16(v) => (
                        v.iter()
                            .flatten()
                            .flat_map(|j| j.to_le_bytes())
                            .collect::<Vec<u8>>(),
                        COMPONENT_U16,
                    ),
                };
                attributes.insert(
                    "JOINTS_0",
                    self.push_vertex_accessor(&bytes, component, "VEC4"),
                );
                let a = self.push_vertex_accessor(&vec4_bytes(weights), COMPONENT_F32, "VEC4");
                attributes.insert("WEIGHTS_0", a);
                let used = joints.max_used(weights);
                max_joint = Some(max_joint.map_or(used, |m| m.max(used)));
            }
            let (bytes, component) = match p.indices {
                Indices::U16(v) => (
                    v.iter().flat_map(|i| i.to_le_bytes()).collect::<Vec<u8>>(),
                    COMPONENT_U16,
                ),
                Indices::U32(v) => (
                    v.iter().flat_map(|i| i.to_le_bytes()).collect(),
                    COMPONENT_U32,
                ),
            };
            let indices = self.push_accessor(
                &bytes,
                Some(TARGET_ELEMENT_ARRAY_BUFFER),
                component,
                p.indices.len(),
                "SCALAR",
                None,
            );
            json.push(PrimitiveJson {
                attributes,
                indices,
                material: p.material,
                // 4 = TRIANGLES
                mode: 4,
            });
        }
        self.meshes.push(MeshJson {
            name: name.to_owned(),
            primitives: json,
        });
        self.mesh_max_joint.push(max_joint);
        Ok(self.meshes.len() - 1)
    }

    /// Adds a skin over existing `joints` with one inverse bind matrix per joint.
    pub fn add_skin(
        &mut self,
        name: &str,
        joints: &[usize],
        inverse_bind: &[Mat4],
        skeleton: Option<usize>,
    ) -> Result<usize, AuthoringError> {
        if joints.is_empty() || joints.len() != inverse_bind.len() {
            return Err(AuthoringError::SkinShape {
                skin: name.to_owned(),
                joints: joints.len(),
                matrices: inverse_bind.len(),
            });
        }
        for &j in joints.iter().chain(skeleton.iter()) {
            self.check_node(j)?;
        }
        let floats: Vec<f32> = inverse_bind
            .iter()
            .flat_map(|m| m.to_cols_array())
            .collect();
        check_finite(&floats, || format!("skin {name:?} inverse bind matrices"))?;
        let accessor = self.push_accessor(
            &floats_bytes(floats.iter().copied()),
            None,
            COMPONENT_F32,
            inverse_bind.len(),
            "MAT4",
            None,
        );
        self.skins.push(SkinJson {
            name: name.to_owned(),
            inverse_bind_matrices: accessor,
            joints: joints.to_vec(),
            skeleton,
        });
        self.skin_joint_counts.push(joints.len());
        Ok(self.skins.len() - 1)
    }

    /// Adds an animation of LINEAR channels and returns its index.
    ///
    /// Channels keyed at identical times share one input accessor.
    pub fn add_animation(
        &mut self,
        name: &str,
        channels: &[ChannelSpec],
    ) -> Result<usize, AuthoringError> {
        let mut normalised: Vec<Vec<f32>> = Vec::with_capacity(channels.len());
        for (i, c) in channels.iter().enumerate() {
            self.check_node(c.node)?;
            let key_error = |reason| AuthoringError::KeyTimes {
                animation: name.to_owned(),
                channel: i,
                reason,
            };
            if c.times.is_empty() {
                return Err(key_error("are empty"));
            }
            check_finite(c.times, || format!("animation {name:?} channel {i} times"))?;
            if c.times[0] < 0.0 {
                return Err(key_error("start before 0"));
            }
            if c.times.windows(2).any(|w| w[1] <= w[0]) {
                return Err(key_error("are not strictly increasing"));
            }
            if c.values.len() != c.times.len() {
                return Err(AuthoringError::KeyCount {
                    animation: name.to_owned(),
                    channel: i,
                    times: c.times.len(),
                    values: c.values.len(),
                });
            }
            let what = || format!("animation {name:?} channel {i} values");
            let floats: Vec<f32> = match c.values {
                ChannelValues::Translation(v) | ChannelValues::Scale(v) => {
                    v.iter().flat_map(|x| x.to_array()).collect()
                }
                ChannelValues::Rotation(v) => {
                    let mut out = Vec::with_capacity(v.len() * 4);
                    for &q in v {
                        out.extend(unit_quat(q, what)?.to_array());
                    }
                    out
                }
            };
            check_finite(&floats, what)?;
            normalised.push(floats);
        }
        let mut channel_json = Vec::with_capacity(channels.len());
        let mut samplers = Vec::with_capacity(channels.len());
        for (c, floats) in channels.iter().zip(normalised) {
            let input = self.animation_input(c.times);
            let (kind, path) = match c.values {
                ChannelValues::Translation(_) => ("VEC3", "translation"),
                ChannelValues::Rotation(_) => ("VEC4", "rotation"),
                ChannelValues::Scale(_) => ("VEC3", "scale"),
            };
            let output = self.push_accessor(
                &floats_bytes(floats.iter().copied()),
                None,
                COMPONENT_F32,
                c.times.len(),
                kind,
                None,
            );
            channel_json.push(AnimChannelJson {
                sampler: samplers.len(),
                target: TargetJson { node: c.node, path },
            });
            samplers.push(SamplerJson {
                input,
                interpolation: "LINEAR",
                output,
            });
        }
        self.animations.push(AnimationJson {
            name: name.to_owned(),
            channels: channel_json,
            samplers,
        });
        Ok(self.animations.len() - 1)
    }

    /// Sets the document's single scene to the given root nodes.
    pub fn set_scene(&mut self, name: &str, roots: &[usize]) -> Result<(), AuthoringError> {
        for &r in roots {
            self.check_node(r)?;
        }
        self.scene = Some(SceneJson {
            name: name.to_owned(),
            nodes: roots.to_vec(),
        });
        Ok(())
    }

    /// Writes the document as GLB bytes.
    pub fn to_glb(&self) -> Result<Vec<u8>, AuthoringError> {
        for (i, node) in self.nodes.iter().enumerate() {
            let Some(mesh) = node.mesh else { continue };
            let Some(max_joint) = self.mesh_max_joint[mesh] else {
                continue;
            };
            let skin = node.skin.ok_or(AuthoringError::MissingSkin { node: i })?;
            let joints = self.skin_joint_counts[skin];
            if usize::from(max_joint) >= joints {
                return Err(AuthoringError::JointIndex {
                    node: i,
                    joint: max_joint,
                    joints,
                });
            }
        }
        let scene = self.scene.as_ref().ok_or(AuthoringError::NoScene)?;
        let mut bin = self.bin.clone();
        pad_to_4(&mut bin, 0);
        let doc = DocJson {
            asset: AssetJson {
                version: "2.0",
                generator: "rigblend authoring",
            },
            extensions_used: if self.nodes.iter().any(|n| n.extensions.is_some()) {
                &["EXT_mesh_gpu_instancing"]
            } else {
                &[]
            },
            scene: 0,
            scenes: [scene],
            nodes: &self.nodes,
            meshes: &self.meshes,
            materials: &self.materials,
            skins: &self.skins,
            animations: &self.animations,
            accessors: &self.accessors,
            buffer_views: &self.buffer_views,
            buffers: [BufferJson {
                byte_length: bin.len(),
            }],
        };
        let json = serde_json::to_vec(&doc)?;
        crate::import::glb::assemble(&json, Some(&bin))
            .map_err(|bytes| AuthoringError::TooLarge { bytes })
    }

    fn check_node(&self, node: usize) -> Result<(), AuthoringError> {
        check_index("node", node, self.nodes.len())
    }

    fn validate_primitive(
        &self,
        mesh: &str,
        primitive: usize,
        p: &PrimitiveSpec,
    ) -> Result<(), AuthoringError> {
        let n = p.positions.len();
        if n == 0 {
            return Err(AuthoringError::EmptyPrimitive {
                mesh: mesh.to_owned(),
                primitive,
            });
        }
        let lengths = [
            ("NORMAL", p.normals.map(<[Vec3]>::len)),
            ("TEXCOORD_0", p.uvs.map(<[Vec2]>::len)),
            ("COLOR_0", p.colors.map(<[Vec4]>::len)),
            ("JOINTS_0", p.joints.map(|j| j.len())),
            ("WEIGHTS_0", p.weights.map(<[Vec4]>::len)),
        ];
        for (attribute, len) in lengths {
            if let Some(actual) = len {
                if actual != n {
                    return Err(AuthoringError::AttributeLength {
                        mesh: mesh.to_owned(),
                        primitive,
                        attribute,
                        expected: n,
                        actual,
                    });
                }
            }
        }
        if p.joints.is_some() != p.weights.is_some() {
            return Err(AuthoringError::UnpairedInfluences {
                mesh: mesh.to_owned(),
                primitive,
            });
        }
        let what = |a: &'static str| move || format!("mesh {mesh:?} primitive {primitive} {a}");
        check_finite(&vec3_floats(p.positions), what("POSITION"))?;
        if let Some(v) = p.normals {
            check_finite(&vec3_floats(v), what("NORMAL"))?;
        }
        if let Some(v) = p.uvs {
            let f: Vec<f32> = v.iter().flat_map(|x| x.to_array()).collect();
            check_finite(&f, what("TEXCOORD_0"))?;
        }
        for (name, v) in [("COLOR_0", p.colors), ("WEIGHTS_0", p.weights)] {
            if let Some(v) = v {
                let f: Vec<f32> = v.iter().flat_map(|x| x.to_array()).collect();
                check_finite(&f, what(name))?;
            }
        }
        if p.indices.len() % 3 != 0 {
            return Err(AuthoringError::IndexCount {
                mesh: mesh.to_owned(),
                primitive,
                count: p.indices.len(),
            });
        }
        if let Some(max) = p.indices.max() {
            if max as usize >= n {
                return Err(AuthoringError::VertexIndex {
                    mesh: mesh.to_owned(),
                    primitive,
                    index: max,
                    vertex_count: n,
                });
            }
        }
        if let Some(m) = p.material {
            check_index("material", m, self.materials.len())?;
        }
        Ok(())
    }

    fn animation_input(&mut self, times: &[f32]) -> usize {
        let key: Vec<u32> = times.iter().map(|t| t.to_bits()).collect();
        if let Some(&a) = self.shared_inputs.get(&key) {
            return a;
        }
        let (first, last) = (times[0], times[times.len() - 1]);
        let a = self.push_accessor(
            &floats_bytes(times.iter().copied()),
            None,
            COMPONENT_F32,
            times.len(),
            "SCALAR",
            Some((vec![first], vec![last])),
        );
        self.shared_inputs.insert(key, a);
        a
    }

    fn push_vertex_accessor(&mut self, bytes: &[u8], component: u32, kind: &'static str) -> usize {
        let size = component_size(component) * kind_components(kind);
        self.push_accessor(
            bytes,
            Some(TARGET_ARRAY_BUFFER),
            component,
            bytes.len() / size,
            kind,
            None,
        )
    }

    fn push_accessor(
        &mut self,
        bytes: &[u8],
        target: Option<u32>,
        component_type: u32,
        count: usize,
        kind: &'static str,
        min_max: Option<(Vec<f32>, Vec<f32>)>,
    ) -> usize {
        // Every view starts on a 4-byte boundary, which satisfies the alignment of every
        // component type and the 4-byte vertex attribute rule.
        pad_to_4(&mut self.bin, 0);
        self.buffer_views.push(BufferViewJson {
            buffer: 0,
            byte_offset: self.bin.len(),
            byte_length: bytes.len(),
            target,
        });
        self.bin.extend_from_slice(bytes);
        let (min, max) = match min_max {
            Some((min, max)) => (Some(min), Some(max)),
            None => (None, None),
        };
        self.accessors.push(AccessorJson {
            buffer_view: self.buffer_views.len() - 1,
            component_type,
            count,
            kind,
            min,
            max,
        });
        self.accessors.len() - 1
    }
}

fn check_index(what: &'static str, index: usize, count: usize) -> Result<(), AuthoringError> {
    if index < count {
        Ok(())
    } else {
        Err(AuthoringError::IndexOutOfRange { what, index, count })
    }
}

fn check_finite(values: &[f32], what: impl Fn() -> String) -> Result<(), AuthoringError> {
    if values.iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(AuthoringError::NonFinite { what: what() })
    }
}

/// Normalises a nearly-unit quaternion; rejects one that is clearly not a rotation.
fn unit_quat(q: Quat, what: impl Fn() -> String) -> Result<Quat, AuthoringError> {
    check_finite(&q.to_array(), &what)?;
    let length = q.length();
    if (length - 1.0).abs() > UNIT_TOLERANCE {
        return Err(AuthoringError::NotUnit {
            what: what(),
            length,
        });
    }
    Ok(q / length)
}

fn component_size(component: u32) -> usize {
    match component {
        COMPONENT_U8 => 1,
        COMPONENT_U16 => 2,
        _ => 4,
    }
}

fn kind_components(kind: &str) -> usize {
    match kind {
        "SCALAR" => 1,
        "VEC2" => 2,
        "VEC3" => 3,
        "VEC4" => 4,
        _ => 16,
    }
}

fn pad_to_4(bytes: &mut Vec<u8>, fill: u8) {
    while bytes.len() % 4 != 0 {
        bytes.push(fill);
    }
}

fn bounds(points: &[Vec3]) -> ([f32; 3], [f32; 3]) {
    let mut min = points[0];
    let mut max = points[0];
    for &p in points {
        min = min.min(p);
        max = max.max(p);
    }
    (min.to_array(), max.to_array())
}

fn vec3_floats(v: &[Vec3]) -> Vec<f32> {
    v.iter().flat_map(|x| x.to_array()).collect()
}

fn floats_bytes(values: impl Iterator<Item = f32>) -> Vec<u8> {
    values.flat_map(f32::to_le_bytes).collect()
}

fn vec3_bytes(v: &[Vec3]) -> Vec<u8> {
    floats_bytes(v.iter().flat_map(|x| x.to_array()))
}

fn vec4_bytes(v: &[Vec4]) -> Vec<u8> {
    floats_bytes(v.iter().flat_map(|x| x.to_array()))
}

#[cfg(test)]
mod tests {
    use super::*;

    const TRIANGLE: [Vec3; 3] = [Vec3::ZERO, Vec3::X, Vec3::Y];

    fn triangle(indices: &[u16]) -> PrimitiveSpec<'_> {
        PrimitiveSpec {
            positions: &TRIANGLE,
            normals: None,
            uvs: None,
            colors: None,
            joints: None,
            weights: None,
            indices: Indices::U16(indices),
            material: None,
        }
    }

    /// The JSON chunk of a GLB, parsed.
    fn json_of(glb: &[u8]) -> serde_json::Value {
        let len = u32::from_le_bytes(glb[12..16].try_into().unwrap()) as usize;
        serde_json::from_slice(&glb[20..20 + len]).unwrap()
    }

    fn one_triangle_document() -> GltfBuilder {
        let mut b = GltfBuilder::new();
        let mesh = b.add_mesh("tri", &[triangle(&[0, 1, 2])]).unwrap();
        let node = b.add_node("n", Trs::IDENTITY).unwrap();
        b.set_mesh(node, mesh, None).unwrap();
        b.set_scene("s", &[node]).unwrap();
        b
    }

    #[test]
    fn minimal_document_has_required_fields_bounds_and_padding() {
        let glb = one_triangle_document().to_glb().unwrap();
        assert_eq!(glb.len() % 4, 0);
        let doc = json_of(&glb);
        assert_eq!(doc["asset"]["version"], "2.0");
        assert_eq!(doc["asset"]["generator"], "rigblend authoring");
        assert_eq!(doc["scene"], 0);
        let position = &doc["accessors"][0];
        assert_eq!(position["min"], serde_json::json!([0.0, 0.0, 0.0]));
        assert_eq!(position["max"], serde_json::json!([1.0, 1.0, 0.0]));
        assert_eq!(doc["bufferViews"][0]["target"], TARGET_ARRAY_BUFFER);
        assert_eq!(doc["bufferViews"][1]["target"], TARGET_ELEMENT_ARRAY_BUFFER);
        // 36 bytes of positions, then 6 bytes of u16 indices padded to 8.
        assert_eq!(doc["bufferViews"][1]["byteOffset"], 36);
        assert_eq!(doc["buffers"][0]["byteLength"], 44);
        assert!(
            doc["nodes"][0].get("translation").is_none(),
            "identity parts left out"
        );
        assert_eq!(
            glb,
            one_triangle_document().to_glb().unwrap(),
            "deterministic"
        );
    }

    #[test]
    fn views_stay_four_byte_aligned_after_odd_sized_data() {
        let mut b = GltfBuilder::new();
        // 3 u16 indices = 6 bytes; the next view must still start on a multiple of 4.
        b.add_mesh("a", &[triangle(&[0, 1, 2]), triangle(&[2, 1, 0])])
            .unwrap();
        let node = b.add_node("n", Trs::IDENTITY).unwrap();
        b.set_scene("s", &[node]).unwrap();
        let doc = json_of(&b.to_glb().unwrap());
        for view in doc["bufferViews"].as_array().unwrap() {
            assert_eq!(view["byteOffset"].as_u64().unwrap() % 4, 0, "{view}");
        }
    }

    #[test]
    fn channels_with_equal_times_share_one_input_accessor() {
        let mut b = GltfBuilder::new();
        let node = b.add_node("n", Trs::IDENTITY).unwrap();
        let times = [0.0, 0.5, 1.0];
        let rotations = [
            Quat::IDENTITY,
            Quat::from_rotation_y(0.5),
            Quat::from_rotation_y(1.0),
        ];
        let translations = [Vec3::ZERO, Vec3::X, Vec3::Y];
        let later = [0.25, 0.5, 1.0];
        b.add_animation(
            "clip",
            &[
                ChannelSpec {
                    node,
                    times: &times,
                    values: ChannelValues::Rotation(&rotations),
                },
                ChannelSpec {
                    node,
                    times: &times,
                    values: ChannelValues::Translation(&translations),
                },
                ChannelSpec {
                    node,
                    times: &later,
                    values: ChannelValues::Scale(&translations),
                },
            ],
        )
        .unwrap();
        b.set_scene("s", &[node]).unwrap();
        let doc = json_of(&b.to_glb().unwrap());
        let samplers = doc["animations"][0]["samplers"].as_array().unwrap();
        assert_eq!(samplers[0]["input"], samplers[1]["input"]);
        assert_ne!(samplers[0]["input"], samplers[2]["input"]);
        let input = &doc["accessors"][samplers[2]["input"].as_u64().unwrap() as usize];
        assert_eq!(input["min"], serde_json::json!([0.25]));
        assert_eq!(input["max"], serde_json::json!([1.0]));
        assert_eq!(
            doc["animations"][0]["channels"][2]["target"]["path"],
            "scale"
        );
    }

    #[test]
    fn invalid_input_is_reported_not_written() {
        let mut b = GltfBuilder::new();
        let a = b.add_node("a", Trs::IDENTITY).unwrap();
        let c = b.add_node("c", Trs::IDENTITY).unwrap();
        b.add_child(a, c).unwrap();
        assert!(
            matches!(b.add_child(c, a), Err(AuthoringError::Hierarchy { .. })),
            "cycle"
        );
        assert!(
            matches!(b.add_child(a, a), Err(AuthoringError::Hierarchy { .. })),
            "self"
        );
        assert!(
            matches!(b.add_child(a, c), Err(AuthoringError::Hierarchy { .. })),
            "parent twice"
        );
        assert!(matches!(
            b.add_child(a, 9),
            Err(AuthoringError::IndexOutOfRange {
                what: "node",
                index: 9,
                count: 2
            })
        ));
        let bad_rotation = Trs {
            rotation: Quat::from_xyzw(0.0, 0.0, 0.0, 2.0),
            ..Trs::IDENTITY
        };
        assert!(matches!(
            b.add_node("q", bad_rotation),
            Err(AuthoringError::NotUnit { .. })
        ));
        let nan = Trs {
            translation: Vec3::new(f32::NAN, 0.0, 0.0),
            ..Trs::IDENTITY
        };
        assert!(matches!(
            b.add_node("nan", nan),
            Err(AuthoringError::NonFinite { .. })
        ));

        let short_normals = [Vec3::Z; 2];
        let p = PrimitiveSpec {
            normals: Some(&short_normals),
            ..triangle(&[0, 1, 2])
        };
        assert!(matches!(
            b.add_mesh("m", &[p]),
            Err(AuthoringError::AttributeLength {
                attribute: "NORMAL",
                expected: 3,
                actual: 2,
                ..
            })
        ));
        assert!(matches!(
            b.add_mesh("m", &[triangle(&[0, 1, 3])]),
            Err(AuthoringError::VertexIndex { index: 3, .. })
        ));
        assert!(matches!(
            b.add_mesh("m", &[triangle(&[0, 1])]),
            Err(AuthoringError::IndexCount { count: 2, .. })
        ));
        let weights = [Vec4::X; 3];
        let p = PrimitiveSpec {
            weights: Some(&weights),
            ..triangle(&[0, 1, 2])
        };
        assert!(matches!(
            b.add_mesh("m", &[p]),
            Err(AuthoringError::UnpairedInfluences { .. })
        ));
        let p = PrimitiveSpec {
            material: Some(0),
            ..triangle(&[0, 1, 2])
        };
        assert!(matches!(
            b.add_mesh("m", &[p]),
            Err(AuthoringError::IndexOutOfRange {
                what: "material",
                ..
            })
        ));
        assert!(matches!(
            b.add_skin("s", &[a, c], &[Mat4::IDENTITY], None),
            Err(AuthoringError::SkinShape {
                joints: 2,
                matrices: 1,
                ..
            })
        ));

        let values = [Vec3::ZERO, Vec3::X];
        let channel = |times: &'static [f32]| ChannelSpec {
            node: a,
            times,
            values: ChannelValues::Translation(&values),
        };
        for (times, reason) in [
            (&[0.5f32, 0.5][..], "are not strictly increasing"),
            (&[-1.0, 0.0][..], "start before 0"),
            (&[][..], "are empty"),
        ] {
            match b.add_animation("clip", &[channel(times)]) {
                Err(AuthoringError::KeyTimes { reason: r, .. }) => assert_eq!(r, reason),
                other => panic!("times {times:?}: {other:?}"),
            }
        }
        assert!(matches!(
            b.add_animation("clip", &[channel(&[0.0, 1.0, 2.0])]),
            Err(AuthoringError::KeyCount {
                times: 3,
                values: 2,
                ..
            })
        ));
        assert!(matches!(b.to_glb(), Err(AuthoringError::NoScene)));
    }

    #[test]
    fn skinned_meshes_need_a_skin_with_enough_joints() {
        let joints = [[0u8, 3, 0, 0]; 3];
        let weights = [Vec4::new(0.5, 0.5, 0.0, 0.0); 3];
        let skinned = PrimitiveSpec {
            joints: Some(JointIndices::U8(&joints)),
            weights: Some(&weights),
            ..triangle(&[0, 1, 2])
        };
        let mut b = GltfBuilder::new();
        let mesh = b.add_mesh("m", &[skinned]).unwrap();
        let j0 = b.add_node("j0", Trs::IDENTITY).unwrap();
        let j1 = b.add_node("j1", Trs::IDENTITY).unwrap();
        let node = b.add_node("n", Trs::IDENTITY).unwrap();
        b.set_scene("s", &[j0, j1, node]).unwrap();
        b.set_mesh(node, mesh, None).unwrap();
        assert!(matches!(
            b.to_glb(),
            Err(AuthoringError::MissingSkin { node: 2 })
        ));
        let skin = b
            .add_skin("s", &[j0, j1], &[Mat4::IDENTITY; 2], None)
            .unwrap();
        b.set_mesh(node, mesh, Some(skin)).unwrap();
        assert!(matches!(
            b.to_glb(),
            Err(AuthoringError::JointIndex {
                node: 2,
                joint: 3,
                joints: 2
            })
        ));
    }
}
