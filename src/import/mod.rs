//! glTF import: the only module that touches the `gltf` crate.
//!
//! [`load`] and [`load_slice`] turn a `.glb` or `.gltf` file (external `.bin`/image files or
//! data URIs) into a plain [`Rig`]. The `gltf` crate deserialises and validates the JSON
//! (index references, enum values, required extensions: none are supported, so a file that
//! requires one is rejected); everything that touches bytes is done here, because a declared size in the JSON must never turn into an allocation or a
//! read beyond what the file really holds:
//!
//! - the GLB container is split here (header length, chunk lengths checked against the data);
//! - buffers are read here (data URIs decoded, external files read up to `byteLength` after
//!   checking their size on disk);
//! - every accessor read is bounds-checked (`offset + stride·(count−1) + element size ≤ view
//!   length ≤ buffer length`, sparse indices and values likewise), and component types are
//!   checked against what the specification allows for each use.
//!
//! ```
//! # fn main() -> Result<(), rigblend::import::ImportError> {
//! let json = br#"{"asset": {"version": "2.0"},
//!     "nodes": [{"name": "hip", "children": [1]}, {"name": "knee", "translation": [0, -0.5, 0]}],
//!     "scenes": [{"nodes": [0]}]}"#;
//! let rig = rigblend::import::load_slice(json, None)?;
//! assert_eq!(rig.nodes[1].name.as_deref(), Some("knee"));
//! assert_eq!(rig.nodes[1].parent, Some(0));
//! assert_eq!(rig.nodes[1].rest.translation.y, -0.5);
//! # Ok(())
//! # }
//! ```
//!
//! Choices worth knowing:
//! - An image that cannot be read or decoded does not fail the load: the texture is dropped
//!   (the material keeps its factor) and a [`ImportWarning`] says so ([`load_with_warnings`]).
//!   Images larger than [`MAX_IMAGE_SIDE`] on either side are treated the same way.
//! - Node rotations are normalised. Rotation keyframes are kept exactly as stored (samplers
//!   renormalise after interpolating); a zero-length STEP or LINEAR keyframe is an error.
//! - A joint index out of range of the skin is an error when its weight is non-zero; with
//!   weight zero it is replaced by 0 (the specification asks writers for 0 there).
//! - Only buffers, images and accessors that the rig uses are read, so a broken object
//!   nothing refers to does not fail the load.
//! - Memory is bounded by the input: besides the bounds checks, all accessor reads together
//!   may produce at most [`DECODED_NUMBERS_PER_INPUT_BYTE`] numbers per input byte (plus
//!   [`MAX_ZERO_FILLED_COMPONENTS`]), so aliasing accessors cannot multiply a small file.
//!
//! Where the `gltf` crate (1.4) is stricter than the specification, the JSON is adjusted
//! before it sees it, or its complaint is ignored and the case handled here (each with a
//! test in `tests/invalid_corpus.rs` via the validator corpus):
//! - accessors without `bufferView` read as zeros (then sparse substitution), capped;
//! - primitives without `POSITION` become empty primitives (nothing to draw);
//! - textures without a core `source` (extension-only images) are treated as untextured;
//! - integral numbers written as floats (`1.0`) are read as integers; `extras` are ignored;
//! - scenes without `nodes` are empty; channels without a target node
//!   (`KHR_animation_pointer`) and channels whose input has no data are skipped with a warning;
//! - a buffer without `uri` in a `.gltf` (data "supplied by other means") reads as zeros with
//!   a warning; in a GLB it must be buffer 0 and the BIN chunk must exist;
//! - what the crate's validation skips or would index unchecked is checked first (a
//!   primitive's `POSITION`, channel target nodes and paths, a texture `source` of
//!   `u32::MAX`); images with neither `uri` nor `bufferView` + `mimeType` are dropped like
//!   undecodable ones. Mutation tests in `tests/invalid_corpus.rs` found these.

use std::borrow::Cow;
use std::cmp::Reverse;
use std::collections::{BinaryHeap, HashMap};
use std::fmt;
use std::io::Cursor;
use std::path::{Path, PathBuf};

use glam::{Mat4, Quat, Vec2, Vec3, Vec4};
use gltf::accessor::{DataType, Dimensions};

use crate::scene::{
    AlphaMode, Camera, Channel, Clip, Filter, Image, Influences, Interpolation, Material, Mesh,
    MorphTarget, Node, Primitive, Property, Rig, Scene, Skin, TextureRef, Topology, Trs, Wrap,
};

mod accessor;
mod container;

use accessor::{
    component_name, component_size, decode_f32, decode_u32, dimension_name, element_layout, Allowed,
};
use container::{prepare_json, read_file, resolve_uri, split_glb, validate, Prepared, UriData};

/// Largest accepted image width or height in pixels.
pub const MAX_IMAGE_SIDE: u32 = 16384;

/// Most numbers an accessor without a buffer view (all zeros, possibly sparse) may expand to.
/// Such accessors take no room in the file, so their size needs its own bound.
pub const MAX_ZERO_FILLED_COMPONENTS: usize = 1 << 24;

/// Decoded numbers allowed per byte of input (the model file plus external buffers), on top
/// of [`MAX_ZERO_FILLED_COMPONENTS`]. Accessors may alias the same bytes; this bounds the
/// memory a small file can make the importer use. Real files need 1 to 3.
pub const DECODED_NUMBERS_PER_INPUT_BYTE: usize = 16;

/// Largest accepted file (model, external buffer or image) in bytes.
pub const MAX_FILE_BYTES: u64 = 1 << 31;

/// Why a glTF file could not be imported. Each variant names what is wrong and where.
#[derive(Debug, thiserror::Error)]
pub enum ImportError {
    /// A file could not be read.
    #[error("cannot read {path}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error (shown by error chains, e.g. `{:#}` in anyhow).
        source: std::io::Error,
    },
    /// The GLB container is malformed.
    #[error("GLB container: {reason}")]
    Glb {
        /// What is wrong.
        reason: String,
    },
    /// The JSON does not parse as glTF.
    #[error("JSON: {reason}")]
    Json {
        /// The parser's message (with line and column).
        reason: String,
    },
    /// The `gltf` crate's validation failed (unresolved index, invalid value, missing field).
    #[error("invalid glTF at {pointer}: {reason}{}", more_suffix(*more))]
    Validation {
        /// JSON pointer of the first problem.
        pointer: String,
        /// What is wrong there.
        reason: String,
        /// How many further problems were found.
        more: usize,
    },
    /// The file requires an extension rigblend does not implement.
    #[error("unsupported required extension {name} (/extensionsRequired/{index})")]
    UnsupportedExtension {
        /// Extension name.
        name: String,
        /// Index in `extensionsRequired`.
        index: usize,
    },
    /// A URI could not be resolved.
    #[error("{pointer}: URI {uri:?}: {reason}")]
    Uri {
        /// JSON pointer of the object holding the URI.
        pointer: String,
        /// The URI (truncated when long).
        uri: String,
        /// What is wrong.
        reason: String,
    },
    /// A buffer's data is missing or shorter than its `byteLength`.
    #[error("/buffers/{buffer}: {reason}")]
    Buffer {
        /// Buffer index.
        buffer: usize,
        /// What is wrong.
        reason: String,
    },
    /// A buffer view lies outside its buffer.
    #[error("/bufferViews/{view}: bytes {start}..{end} outside buffer {buffer} of {len} bytes")]
    ViewOutOfBounds {
        /// Buffer view index.
        view: usize,
        /// Buffer index.
        buffer: usize,
        /// First byte of the view.
        start: u64,
        /// One past the last byte of the view.
        end: u64,
        /// Length of the buffer.
        len: u64,
    },
    /// An accessor reads beyond its buffer view (or sparse view).
    #[error("/accessors/{accessor}: {part} needs bytes up to {end} but its view has {len}")]
    AccessorOutOfBounds {
        /// Accessor index.
        accessor: usize,
        /// `"data"`, `"sparse indices"` or `"sparse values"`.
        part: &'static str,
        /// One past the last byte read.
        end: u64,
        /// Length of the view.
        len: u64,
    },
    /// An accessor is malformed or has a type its use does not allow.
    #[error("/accessors/{accessor} (used as {usage}): {reason}")]
    Accessor {
        /// Accessor index.
        accessor: usize,
        /// What the accessor is used for, e.g. `POSITION` or `animation input`.
        usage: String,
        /// What is wrong.
        reason: String,
    },
    /// An accessor holds a NaN or infinite number.
    #[error("/accessors/{accessor} (used as {usage}): non-finite value at element {element}")]
    NonFinite {
        /// Accessor index.
        accessor: usize,
        /// What the accessor is used for.
        usage: String,
        /// Element index.
        element: usize,
    },
    /// The node hierarchy is not a forest (a loop, or a node with two parents).
    #[error("/nodes/{node}: {reason}")]
    Hierarchy {
        /// Node index (file numbering).
        node: usize,
        /// What is wrong.
        reason: String,
    },
    /// A node's transform is unusable.
    #[error("/nodes/{node}: {reason}")]
    Node {
        /// Node index (file numbering).
        node: usize,
        /// What is wrong.
        reason: String,
    },
    /// A mesh primitive is inconsistent.
    #[error("/meshes/{mesh}/primitives/{primitive}: {reason}")]
    Primitive {
        /// Mesh index.
        mesh: usize,
        /// Primitive index within the mesh.
        primitive: usize,
        /// What is wrong.
        reason: String,
    },
    /// A mesh is inconsistent (morph target counts, default weights).
    #[error("/meshes/{mesh}: {reason}")]
    Mesh {
        /// Mesh index.
        mesh: usize,
        /// What is wrong.
        reason: String,
    },
    /// A vertex refers to a joint the skin does not have.
    #[error(
        "/meshes/{mesh}/primitives/{primitive}: vertex {vertex} uses joint {joint} but skin {skin} has {joint_count} joints"
    )]
    JointOutOfRange {
        /// Mesh index.
        mesh: usize,
        /// Primitive index.
        primitive: usize,
        /// Vertex index.
        vertex: usize,
        /// The joint index found.
        joint: u32,
        /// Skin index.
        skin: usize,
        /// Number of joints of the skin.
        joint_count: usize,
    },
    /// A skin is inconsistent.
    #[error("/skins/{skin}: {reason}")]
    Skin {
        /// Skin index.
        skin: usize,
        /// What is wrong.
        reason: String,
    },
    /// An animation sampler or channel is inconsistent.
    #[error("/animations/{animation}/{part}: {reason}")]
    Animation {
        /// Animation index.
        animation: usize,
        /// `samplers/N` or `channels/N`.
        part: String,
        /// What is wrong.
        reason: String,
    },
}

fn more_suffix(more: usize) -> String {
    if more == 0 {
        String::new()
    } else {
        format!(" (and {more} more)")
    }
}

impl ImportError {
    /// A short stable name of the variant, for tallies and tests.
    #[must_use]
    pub fn kind(&self) -> &'static str {
        match self {
            Self::Io { .. } => "io",
            Self::Glb { .. } => "glb",
            Self::Json { .. } => "json",
            Self::Validation { .. } => "validation",
            Self::UnsupportedExtension { .. } => "unsupported_extension",
            Self::Uri { .. } => "uri",
            Self::Buffer { .. } => "buffer",
            Self::ViewOutOfBounds { .. } => "view_out_of_bounds",
            Self::AccessorOutOfBounds { .. } => "accessor_out_of_bounds",
            Self::Accessor { .. } => "accessor",
            Self::NonFinite { .. } => "non_finite",
            Self::Hierarchy { .. } => "hierarchy",
            Self::Node { .. } => "node",
            Self::Primitive { .. } => "primitive",
            Self::Mesh { .. } => "mesh",
            Self::JointOutOfRange { .. } => "joint_out_of_range",
            Self::Skin { .. } => "skin",
            Self::Animation { .. } => "animation",
        }
    }
}

/// Something the importer left out without failing the load.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum ImportWarning {
    /// An image could not be read or decoded; textures using it were dropped.
    ImageDropped {
        /// Image index in the file.
        image: usize,
        /// Why.
        reason: String,
    },
    /// A buffer without `uri` in a `.gltf` (no data in the file) was read as zeros.
    BufferZeroFilled {
        /// Buffer index.
        buffer: usize,
    },
    /// A channel whose sampler input has no data at all (no buffer view, not sparse) was
    /// skipped: such zero-filled keyframe times carry no animation.
    ChannelWithoutKeyframes {
        /// Animation index.
        animation: usize,
        /// Channel index in the file.
        channel: usize,
    },
    /// Channels without a target node (e.g. `KHR_animation_pointer`) were skipped.
    ChannelsSkipped {
        /// Animation index.
        animation: usize,
        /// How many channels.
        count: usize,
    },
}

impl fmt::Display for ImportWarning {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::BufferZeroFilled { buffer } => {
                write!(f, "/buffers/{buffer}: no uri outside a GLB, read as zeros")
            }
            Self::ChannelWithoutKeyframes { animation, channel } => write!(
                f,
                "/animations/{animation}/channels/{channel}: input has no data, channel skipped"
            ),
            Self::ChannelsSkipped { animation, count } => write!(
                f,
                "/animations/{animation}: {count} channel(s) without a target node skipped"
            ),
            Self::ImageDropped { image, reason } => {
                write!(f, "/images/{image}: texture dropped: {reason}")
            }
        }
    }
}

/// Loads a `.glb` or `.gltf` file; external files are resolved next to it.
///
/// # Errors
/// Any [`ImportError`]: unreadable file, malformed container or JSON, failed validation,
/// out-of-bounds data, or an inconsistent rig (see the module docs).
pub fn load(path: &Path) -> Result<Rig, ImportError> {
    load_with_warnings(path).map(|(rig, _)| rig)
}

/// Like [`load`], also returning what was dropped without failing.
///
/// # Errors
/// As [`load`].
pub fn load_with_warnings(path: &Path) -> Result<(Rig, Vec<ImportWarning>), ImportError> {
    let bytes = read_file(path, None)?;
    let base_dir = path.parent().unwrap_or(Path::new("."));
    load_slice_with_warnings(&bytes, Some(base_dir))
}

/// Loads glTF from memory: GLB when it starts with `glTF`, JSON otherwise. External URIs are
/// resolved against `base_dir`; without one they are an error ([`ImportError::Uri`]).
///
/// # Errors
/// As [`load`].
pub fn load_slice(bytes: &[u8], base_dir: Option<&Path>) -> Result<Rig, ImportError> {
    load_slice_with_warnings(bytes, base_dir).map(|(rig, _)| rig)
}

/// Like [`load_slice`], also returning what was dropped without failing.
///
/// # Errors
/// As [`load`].
pub fn load_slice_with_warnings(
    bytes: &[u8],
    base_dir: Option<&Path>,
) -> Result<(Rig, Vec<ImportWarning>), ImportError> {
    let is_glb = bytes.starts_with(b"glTF");
    let (json, blob) = if is_glb {
        split_glb(bytes)?
    } else {
        (bytes, None)
    };
    let mut value: serde_json::Value =
        serde_json::from_slice(json).map_err(|e| ImportError::Json {
            reason: e.to_string(),
        })?;
    let mut warnings = Vec::new();
    let prepared = prepare_json(&mut value, &mut warnings)?;
    let root: gltf::json::Root = serde_json::from_value(value).map_err(|e| ImportError::Json {
        reason: e.to_string(),
    })?;
    let unreadable_accessors = validate(&root)?;
    let document = gltf::Document::from_json_without_validation(root);
    let mut importer = Importer {
        doc: &document,
        is_glb,
        blob,
        base_dir,
        buffers: HashMap::new(),
        prepared,
        unreadable_accessors,
        decode_budget: MAX_ZERO_FILLED_COMPONENTS
            .saturating_add(bytes.len().saturating_mul(DECODED_NUMBERS_PER_INPUT_BYTE)),
        warnings,
    };
    let rig = importer.build()?;
    Ok((rig, importer.warnings))
}

struct Importer<'a> {
    doc: &'a gltf::Document,
    /// Whether the input was a GLB (then a buffer without uri is its BIN chunk).
    is_glb: bool,
    blob: Option<&'a [u8]>,
    base_dir: Option<&'a Path>,
    /// Buffers read so far, truncated to their declared `byteLength`.
    buffers: HashMap<usize, Cow<'a, [u8]>>,
    /// Textures and images the `gltf` crate must not be asked about.
    prepared: Prepared,
    /// Accessors with an invalid `type` or `componentType`: an error only when read.
    unreadable_accessors: Vec<usize>,
    /// Numbers accessor reads may still produce (see [`DECODED_NUMBERS_PER_INPUT_BYTE`]).
    decode_budget: usize,
    warnings: Vec<ImportWarning>,
}

impl<'a> Importer<'a> {
    fn build(&mut self) -> Result<Rig, ImportError> {
        let doc = self.doc;
        let (order, parent) = node_order(doc)?;
        let mut rig_of = vec![0usize; order.len()];
        for (rig_index, &file_index) in order.iter().enumerate() {
            rig_of[file_index] = rig_index;
        }

        let mut meshes = Vec::with_capacity(doc.meshes().len());
        for mesh in doc.meshes() {
            meshes.push(self.mesh(&mesh)?);
        }

        let file_nodes: Vec<gltf::Node> = doc.nodes().collect();
        let mut nodes = Vec::with_capacity(order.len());
        for &file_index in &order {
            let n = &file_nodes[file_index];
            let (rest, rest_matrix) = node_transform(n)?;
            let weights = n.weights().map(<[f32]>::to_vec);
            if let Some(w) = &weights {
                if let Some(i) = w.iter().position(|x| !x.is_finite()) {
                    return Err(ImportError::Node {
                        node: file_index,
                        reason: format!("weights[{i}] is not finite"),
                    });
                }
                if let Some(m) = n.mesh() {
                    let targets = meshes[m.index()].weights.len();
                    if w.len() != targets {
                        return Err(ImportError::Node {
                            node: file_index,
                            reason: format!(
                                "{} morph weights but mesh {} has {targets} targets",
                                w.len(),
                                m.index()
                            ),
                        });
                    }
                }
            }
            nodes.push(Node {
                name: n.name().map(str::to_string),
                gltf_index: file_index,
                parent: parent[file_index].map(|p| rig_of[p]),
                children: n.children().map(|c| rig_of[c.index()]).collect(),
                rest,
                rest_matrix,
                mesh: n.mesh().map(|m| m.index()),
                skin: n.skin().map(|s| s.index()),
                camera: n.camera().map(|c| c.index()),
                weights,
            });
        }

        let scenes: Vec<Scene> = doc
            .scenes()
            .map(|s| Scene {
                name: s.name().map(str::to_string),
                roots: s.nodes().map(|n| rig_of[n.index()]).collect(),
            })
            .collect();
        for (i, s) in doc.scenes().enumerate() {
            for n in s.nodes() {
                if parent[n.index()].is_some() {
                    return Err(ImportError::Hierarchy {
                        node: n.index(),
                        reason: format!("listed as a root of scene {i} but has a parent"),
                    });
                }
            }
        }
        let default_scene = doc
            .default_scene()
            .map(|s| s.index())
            .or((!scenes.is_empty()).then_some(0));

        let mut skins = Vec::with_capacity(doc.skins().len());
        for skin in doc.skins() {
            skins.push(self.skin(&skin, &rig_of)?);
        }

        let mut rig = Rig {
            nodes,
            scenes,
            default_scene,
            skins,
            meshes,
            materials: Vec::new(),
            images: Vec::new(),
            clips: Vec::new(),
            cameras: doc.cameras().map(|c| camera(&c)).collect(),
        };
        check_skin_scenes(&rig)?;
        check_joint_ranges(&mut rig)?;
        self.materials_and_images(&mut rig)?;
        for animation in doc.animations() {
            let clip = self.clip(&animation, &rig, &rig_of)?;
            rig.clips.push(clip);
        }
        Ok(rig)
    }

    /// The bytes of a buffer, read on first use.
    fn buffer(&mut self, index: usize) -> Result<&[u8], ImportError> {
        if !self.buffers.contains_key(&index) {
            let data = self.load_buffer(index)?;
            self.buffers.insert(index, data);
        }
        Ok(&self.buffers[&index])
    }

    fn load_buffer(&mut self, index: usize) -> Result<Cow<'a, [u8]>, ImportError> {
        let buffer = self
            .doc
            .buffers()
            .nth(index)
            .ok_or_else(|| ImportError::Buffer {
                buffer: index,
                reason: "no such buffer".into(),
            })?;
        let declared = buffer.length();
        let short = |actual: usize| ImportError::Buffer {
            buffer: index,
            reason: format!("byteLength is {declared} but only {actual} bytes are available"),
        };
        let data: Cow<'a, [u8]> = match buffer.source() {
            gltf::buffer::Source::Bin if self.is_glb => {
                if index != 0 {
                    return Err(ImportError::Buffer {
                        buffer: index,
                        reason: "no uri, and only buffer 0 may refer to the GLB BIN chunk".into(),
                    });
                }
                Cow::Borrowed(self.blob.ok_or_else(|| ImportError::Buffer {
                    buffer: index,
                    reason: "no uri and the GLB has no BIN chunk".into(),
                })?)
            }
            gltf::buffer::Source::Bin => {
                // In a .gltf the data is "supplied by other means" that we do not have;
                // read it as zeros, as for an accessor without a buffer view.
                if declared > MAX_ZERO_FILLED_COMPONENTS * 4 {
                    return Err(ImportError::Buffer {
                        buffer: index,
                        reason: format!("no uri, and {declared} bytes are too many to zero-fill"),
                    });
                }
                self.warnings
                    .push(ImportWarning::BufferZeroFilled { buffer: index });
                return Ok(Cow::Owned(vec![0; declared]));
            }
            gltf::buffer::Source::Uri(uri) => {
                let pointer = format!("/buffers/{index}");
                match resolve_uri(uri, self.base_dir, &pointer)? {
                    UriData::Embedded(bytes) => Cow::Owned(bytes),
                    UriData::File(path) => {
                        let bytes = read_file(&path, Some(declared as u64))?;
                        self.decode_budget = self.decode_budget.saturating_add(
                            bytes.len().saturating_mul(DECODED_NUMBERS_PER_INPUT_BYTE),
                        );
                        Cow::Owned(bytes)
                    }
                }
            }
        };
        if data.len() < declared {
            return Err(short(data.len()));
        }
        Ok(match data {
            Cow::Borrowed(b) => Cow::Borrowed(&b[..declared]),
            Cow::Owned(mut v) => {
                v.truncate(declared);
                Cow::Owned(v)
            }
        })
    }

    /// The bytes of a buffer view, bounds-checked against its buffer.
    fn view_bytes(&mut self, view: &gltf::buffer::View) -> Result<&[u8], ImportError> {
        let buffer = view.buffer().index();
        let start = view.offset() as u64;
        let end = start.saturating_add(view.length() as u64);
        let data = self.buffer(buffer)?;
        if end > data.len() as u64 {
            return Err(ImportError::ViewOutOfBounds {
                view: view.index(),
                buffer,
                start,
                end,
                len: data.len() as u64,
            });
        }
        Ok(&data[start as usize..end as usize])
    }

    /// Reads every component of an accessor (dense data, then sparse substitution) through
    /// `decode`, after checking its type against `allowed` and `dims`.
    fn read<T: Copy>(
        &mut self,
        accessor: &gltf::Accessor,
        usage: &str,
        dims: &[Dimensions],
        allowed: Allowed,
        decode: impl Fn(&[u8], DataType, bool) -> T,
    ) -> Result<(Vec<T>, usize), ImportError> {
        let index = accessor.index();
        if self.unreadable_accessors.contains(&index) {
            return Err(ImportError::Accessor {
                accessor: index,
                usage: usage.to_string(),
                reason: "type or componentType is not a valid glTF value".into(),
            });
        }
        let ty = accessor.data_type();
        let normalized = accessor.normalized();
        let dim = accessor.dimensions();
        let bad = |reason: String| ImportError::Accessor {
            accessor: index,
            usage: usage.to_string(),
            reason,
        };
        if !dims.contains(&dim) {
            let names: Vec<_> = dims.iter().map(|&d| dimension_name(d)).collect();
            return Err(bad(format!(
                "type {} but {} is required",
                dimension_name(dim),
                names.join(" or ")
            )));
        }
        if !allowed.accepts(ty, normalized) {
            return Err(bad(format!(
                "component type {}{} but {} is required",
                component_name(ty),
                if normalized { " normalised" } else { "" },
                allowed.describe()
            )));
        }
        let layout = element_layout(dim, ty);
        let cs = component_size(ty);
        let n = layout.offsets.len();
        let count = accessor.count();
        let total = count
            .checked_mul(n)
            .ok_or_else(|| bad(format!("count {count} overflows")))?;

        let mut out: Vec<T>;
        match accessor.view() {
            Some(view) => {
                let stride = view.stride().unwrap_or(layout.size);
                if stride < layout.size {
                    return Err(bad(format!(
                        "byteStride {stride} of view {} is smaller than the element size {}",
                        view.index(),
                        layout.size
                    )));
                }
                let offset = accessor.offset();
                if offset % cs != 0 || (view.stride().is_some() && stride % cs != 0) {
                    return Err(bad(format!(
                        "byteOffset {offset} or byteStride {stride} not a multiple of the component size {cs}"
                    )));
                }
                // Checked against the view's declared length first (no allocation can depend
                // on an unchecked count); `view_bytes` then checks the view against its buffer.
                let view_len = view.length() as u64;
                if count > 0 {
                    let end = (offset as u64)
                        .saturating_add((stride as u64).saturating_mul(count as u64 - 1))
                        .saturating_add(layout.size as u64);
                    if end > view_len {
                        return Err(ImportError::AccessorOutOfBounds {
                            accessor: index,
                            part: "data",
                            end,
                            len: view_len,
                        });
                    }
                }
                self.spend_budget(total, &bad)?;
                let bytes = self.view_bytes(&view)?;
                out = Vec::with_capacity(total);
                for e in 0..count {
                    let base = offset + e * stride;
                    for &o in &layout.offsets {
                        out.push(decode(&bytes[base + o..base + o + cs], ty, normalized));
                    }
                }
            }
            None => {
                if total > MAX_ZERO_FILLED_COMPONENTS {
                    return Err(bad(format!(
                        "{count} elements without a buffer view exceed the limit of {MAX_ZERO_FILLED_COMPONENTS} numbers"
                    )));
                }
                self.spend_budget(total, &bad)?;
                let zero = decode(&[0u8; 4][..cs], ty, normalized);
                out = vec![zero; total];
            }
        }

        if let Some(sparse) = accessor.sparse() {
            let sparse_count = sparse.count();
            if sparse_count > count {
                return Err(bad(format!(
                    "sparse count {sparse_count} exceeds count {count}"
                )));
            }
            let indices = sparse.indices();
            let index_ty = match indices.index_type() {
                gltf::accessor::sparse::IndexType::U8 => DataType::U8,
                gltf::accessor::sparse::IndexType::U16 => DataType::U16,
                gltf::accessor::sparse::IndexType::U32 => DataType::U32,
            };
            let isz = component_size(index_ty);
            let ioffset = indices.offset();
            let ibytes = self.view_bytes(&indices.view())?;
            let iend =
                (ioffset as u64).saturating_add((isz as u64).saturating_mul(sparse_count as u64));
            if iend > ibytes.len() as u64 {
                return Err(ImportError::AccessorOutOfBounds {
                    accessor: index,
                    part: "sparse indices",
                    end: iend,
                    len: ibytes.len() as u64,
                });
            }
            let targets: Vec<u32> = (0..sparse_count)
                .map(|i| {
                    decode_u32(
                        &ibytes[ioffset + i * isz..ioffset + (i + 1) * isz],
                        index_ty,
                    )
                })
                .collect();
            for (i, &t) in targets.iter().enumerate() {
                if t as usize >= count {
                    return Err(bad(format!("sparse index {t} (entry {i}) ≥ count {count}")));
                }
                if i > 0 && t <= targets[i - 1] {
                    return Err(bad(format!(
                        "sparse indices not strictly increasing at entry {i}"
                    )));
                }
            }
            let values = sparse.values();
            let voffset = values.offset();
            let vbytes = self.view_bytes(&values.view())?;
            let vend = (voffset as u64)
                .saturating_add((layout.size as u64).saturating_mul(sparse_count as u64));
            if vend > vbytes.len() as u64 {
                return Err(ImportError::AccessorOutOfBounds {
                    accessor: index,
                    part: "sparse values",
                    end: vend,
                    len: vbytes.len() as u64,
                });
            }
            for (i, &t) in targets.iter().enumerate() {
                let base = voffset + i * layout.size;
                for (c, &o) in layout.offsets.iter().enumerate() {
                    out[t as usize * n + c] =
                        decode(&vbytes[base + o..base + o + cs], ty, normalized);
                }
            }
        }
        Ok((out, n))
    }

    /// Takes `numbers` from the decode budget, or fails when too little is left.
    fn spend_budget(
        &mut self,
        numbers: usize,
        bad: &dyn Fn(String) -> ImportError,
    ) -> Result<(), ImportError> {
        if numbers > self.decode_budget {
            return Err(bad(format!(
                "{numbers} numbers exceed what is left of the decode budget ({}): accessors alias too much data",
                self.decode_budget
            )));
        }
        self.decode_budget -= numbers;
        Ok(())
    }

    /// Reads numbers, rejecting NaN and infinities.
    fn read_f32(
        &mut self,
        accessor: &gltf::Accessor,
        usage: &str,
        dims: &[Dimensions],
        allowed: Allowed,
    ) -> Result<(Vec<f32>, usize), ImportError> {
        let (values, n) = self.read(accessor, usage, dims, allowed, decode_f32)?;
        if let Some(i) = values.iter().position(|v| !v.is_finite()) {
            return Err(ImportError::NonFinite {
                accessor: accessor.index(),
                usage: usage.to_string(),
                element: i / n.max(1),
            });
        }
        Ok((values, n))
    }

    fn read_vec3(
        &mut self,
        accessor: &gltf::Accessor,
        usage: &str,
    ) -> Result<Vec<Vec3>, ImportError> {
        let (v, _) = self.read_f32(accessor, usage, &[Dimensions::Vec3], Allowed::Float)?;
        Ok(v.chunks_exact(3).map(Vec3::from_slice).collect())
    }

    fn mesh(&mut self, mesh: &gltf::Mesh) -> Result<Mesh, ImportError> {
        let mut primitives = Vec::new();
        for p in mesh.primitives() {
            primitives.push(self.primitive(mesh.index(), &p)?);
        }
        let target_count = primitives.first().map_or(0, |p| p.targets.len());
        if let Some((i, p)) = primitives
            .iter()
            .enumerate()
            .find(|(_, p)| p.targets.len() != target_count)
        {
            return Err(ImportError::Mesh {
                mesh: mesh.index(),
                reason: format!(
                    "primitive {i} has {} morph targets, primitive 0 has {target_count}",
                    p.targets.len()
                ),
            });
        }
        let weights = match mesh.weights() {
            Some(w) => {
                if w.len() != target_count {
                    return Err(ImportError::Mesh {
                        mesh: mesh.index(),
                        reason: format!("{} weights for {target_count} morph targets", w.len()),
                    });
                }
                if let Some(i) = w.iter().position(|x| !x.is_finite()) {
                    return Err(ImportError::Mesh {
                        mesh: mesh.index(),
                        reason: format!("weights[{i}] is not finite"),
                    });
                }
                w.to_vec()
            }
            None => vec![0.0; target_count],
        };
        Ok(Mesh {
            name: mesh.name().map(str::to_string),
            primitives,
            weights,
        })
    }

    fn primitive(&mut self, mesh: usize, p: &gltf::Primitive) -> Result<Primitive, ImportError> {
        use gltf::mesh::Semantic;
        let primitive = p.index();
        let err = |reason: String| ImportError::Primitive {
            mesh,
            primitive,
            reason,
        };
        let Some(position_accessor) = p.get(&Semantic::Positions) else {
            // The specification lets clients skip such primitives: keep an empty one so
            // primitive indices still match the file.
            return Ok(Primitive {
                topology: Topology::Triangles,
                positions: Vec::new(),
                normals: None,
                uvs: None,
                colors: None,
                influences: None,
                indices: Vec::new(),
                targets: p.morph_targets().map(|_| MorphTarget::default()).collect(),
                material: p.material().index(),
            });
        };
        let positions = self.read_vec3(&position_accessor, "POSITION")?;
        let n = positions.len();
        let check_count = |what: &str, len: usize| {
            if len == n {
                Ok(())
            } else {
                Err(err(format!(
                    "{what} has {len} elements but POSITION has {n}"
                )))
            }
        };
        let normals = match p.get(&Semantic::Normals) {
            Some(a) => {
                let v = self.read_vec3(&a, "NORMAL")?;
                check_count("NORMAL", v.len())?;
                Some(v)
            }
            None => None,
        };
        let uvs = match p.get(&Semantic::TexCoords(0)) {
            Some(a) => {
                let (v, _) =
                    self.read_f32(&a, "TEXCOORD_0", &[Dimensions::Vec2], Allowed::FloatOrUnorm)?;
                check_count("TEXCOORD_0", v.len() / 2)?;
                Some(v.chunks_exact(2).map(Vec2::from_slice).collect())
            }
            None => None,
        };
        let colors = match p.get(&Semantic::Colors(0)) {
            Some(a) => {
                let (v, k) = self.read_f32(
                    &a,
                    "COLOR_0",
                    &[Dimensions::Vec3, Dimensions::Vec4],
                    Allowed::FloatOrUnorm,
                )?;
                check_count("COLOR_0", v.len() / k)?;
                Some(
                    v.chunks_exact(k)
                        .map(|c| Vec4::new(c[0], c[1], c[2], if k == 4 { c[3] } else { 1.0 }))
                        .collect::<Vec<_>>(),
                )
            }
            None => None,
        };
        let influences = self.influences(p, n, &err)?;

        let raw_indices = match p.indices() {
            Some(a) => {
                let (v, _) = self.read(
                    &a,
                    "indices",
                    &[Dimensions::Scalar],
                    Allowed::Uint,
                    |b, t, _| decode_u32(b, t),
                )?;
                if let Some((i, &bad)) = v.iter().enumerate().find(|(_, &x)| x as usize >= n) {
                    return Err(err(format!("index {bad} at {i} ≥ vertex count {n}")));
                }
                Some(v)
            }
            None => None,
        };
        let (topology, indices) = triangulate(p.mode(), raw_indices, n);

        let mut targets = Vec::new();
        for (t, target) in p.morph_targets().enumerate() {
            let positions = match target.positions() {
                Some(a) => {
                    let v = self.read_vec3(&a, "morph target POSITION")?;
                    check_count(&format!("target {t} POSITION"), v.len())?;
                    Some(v)
                }
                None => None,
            };
            let normals = match target.normals() {
                Some(a) => {
                    let v = self.read_vec3(&a, "morph target NORMAL")?;
                    check_count(&format!("target {t} NORMAL"), v.len())?;
                    Some(v)
                }
                None => None,
            };
            targets.push(MorphTarget { positions, normals });
        }

        Ok(Primitive {
            topology,
            positions,
            normals,
            uvs,
            colors,
            influences,
            indices,
            targets,
            material: p.material().index(),
        })
    }

    fn influences(
        &mut self,
        p: &gltf::Primitive,
        n: usize,
        err: &dyn Fn(String) -> ImportError,
    ) -> Result<Option<Influences>, ImportError> {
        use gltf::mesh::Semantic;
        let mut joints = vec![[0u16; 8]; 0];
        let mut weights = vec![[0f32; 8]; 0];
        let mut count = 0;
        for set in 0..2u32 {
            let (j, w) = (
                p.get(&Semantic::Joints(set)),
                p.get(&Semantic::Weights(set)),
            );
            let (j, w) = match (j, w) {
                (None, None) => break,
                (Some(j), Some(w)) => (j, w),
                _ => {
                    return Err(err(format!(
                        "JOINTS_{set} and WEIGHTS_{set} must come together"
                    )))
                }
            };
            if set == 0 {
                joints = vec![[0u16; 8]; n];
                weights = vec![[0f32; 8]; n];
            }
            let jname = format!("JOINTS_{set}");
            let (jv, _) = self.read(
                &j,
                &jname,
                &[Dimensions::Vec4],
                Allowed::SmallUint,
                |b, t, _| decode_u32(b, t),
            )?;
            let wname = format!("WEIGHTS_{set}");
            let (wv, _) = self.read_f32(&w, &wname, &[Dimensions::Vec4], Allowed::FloatOrUnorm)?;
            if jv.len() != n * 4 || wv.len() != n * 4 {
                return Err(err(format!(
                    "{jname}/{wname} have {}/{} elements but POSITION has {n}",
                    jv.len() / 4,
                    wv.len() / 4
                )));
            }
            let base = set as usize * 4;
            for v in 0..n {
                for c in 0..4 {
                    // JOINTS is at most UNSIGNED_SHORT, so the value fits.
                    joints[v][base + c] = jv[v * 4 + c] as u16;
                    weights[v][base + c] = wv[v * 4 + c];
                }
            }
            count = base + 4;
        }
        if p.get(&Semantic::Joints(2)).is_some() || p.get(&Semantic::Weights(2)).is_some() {
            // More than 8 influences: not representable; refusing beats silently dropping.
            return Err(err(
                "more than two JOINTS_n/WEIGHTS_n sets (max 8 influences)".into(),
            ));
        }
        if count == 0 {
            return Ok(None);
        }
        if let Some(v) = weights.iter().position(|w| w.iter().any(|&x| x < 0.0)) {
            return Err(err(format!("vertex {v} has a negative joint weight")));
        }
        Ok(Some(Influences {
            joints,
            weights,
            count,
        }))
    }

    fn skin(&mut self, skin: &gltf::Skin, rig_of: &[usize]) -> Result<Skin, ImportError> {
        let index = skin.index();
        let joints: Vec<usize> = skin.joints().map(|j| rig_of[j.index()]).collect();
        if joints.is_empty() {
            return Err(ImportError::Skin {
                skin: index,
                reason: "no joints".into(),
            });
        }
        if joints.len() > usize::from(u16::MAX) + 1 {
            return Err(ImportError::Skin {
                skin: index,
                reason: format!(
                    "{} joints exceed the 65536 JOINTS_n can address",
                    joints.len()
                ),
            });
        }
        let inverse_bind = match skin.inverse_bind_matrices() {
            Some(a) => {
                let (v, _) = self.read_f32(
                    &a,
                    "inverseBindMatrices",
                    &[Dimensions::Mat4],
                    Allowed::Float,
                )?;
                let m: Vec<Mat4> = v.chunks_exact(16).map(Mat4::from_cols_slice).collect();
                if m.len() < joints.len() {
                    return Err(ImportError::Skin {
                        skin: index,
                        reason: format!(
                            "{} inverse bind matrices for {} joints",
                            m.len(),
                            joints.len()
                        ),
                    });
                }
                m[..joints.len()].to_vec()
            }
            None => vec![Mat4::IDENTITY; joints.len()],
        };
        Ok(Skin {
            name: skin.name().map(str::to_string),
            joints,
            inverse_bind,
            skeleton: skin.skeleton().map(|s| rig_of[s.index()]),
        })
    }

    fn materials_and_images(&mut self, rig: &mut Rig) -> Result<(), ImportError> {
        let doc = self.doc;
        let mut image_slot: HashMap<usize, Option<usize>> = HashMap::new();
        for m in doc.materials() {
            let pbr = m.pbr_metallic_roughness();
            let factor = Vec4::from_array(pbr.base_color_factor());
            let mut base_color_texture = None;
            if let Some(info) = pbr.base_color_texture().filter(|i| {
                !self
                    .prepared
                    .sourceless_textures
                    .contains(&i.texture().index())
            }) {
                let texture = info.texture();
                let image = texture.source();
                let file_image = image.index();
                let slot = match image_slot.get(&file_image) {
                    Some(&s) => s,
                    None => {
                        let s = match self.decode_image(&image) {
                            Ok(img) => {
                                rig.images.push(img);
                                Some(rig.images.len() - 1)
                            }
                            Err(reason) => {
                                self.warnings.push(ImportWarning::ImageDropped {
                                    image: file_image,
                                    reason,
                                });
                                None
                            }
                        };
                        image_slot.insert(file_image, s);
                        s
                    }
                };
                if let Some(slot) = slot {
                    let sampler = texture.sampler();
                    let wrap = |w| match w {
                        gltf::texture::WrappingMode::ClampToEdge => Wrap::ClampToEdge,
                        gltf::texture::WrappingMode::MirroredRepeat => Wrap::MirroredRepeat,
                        gltf::texture::WrappingMode::Repeat => Wrap::Repeat,
                    };
                    base_color_texture = Some(TextureRef {
                        image: slot,
                        texcoord: info.tex_coord(),
                        wrap_u: wrap(sampler.wrap_s()),
                        wrap_v: wrap(sampler.wrap_t()),
                        filter: match sampler.mag_filter() {
                            Some(gltf::texture::MagFilter::Nearest) => Filter::Nearest,
                            _ => Filter::Linear,
                        },
                    });
                }
            }
            rig.materials.push(Material {
                name: m.name().map(str::to_string),
                base_color_factor: factor,
                base_color_texture,
                double_sided: m.double_sided(),
                alpha_mode: match m.alpha_mode() {
                    gltf::material::AlphaMode::Opaque => AlphaMode::Opaque,
                    gltf::material::AlphaMode::Mask => {
                        AlphaMode::Mask(m.alpha_cutoff().unwrap_or(0.5))
                    }
                    gltf::material::AlphaMode::Blend => AlphaMode::Blend,
                },
            });
        }
        Ok(())
    }

    /// Reads and decodes one image; the error is a reason for the warning.
    fn decode_image(&mut self, image: &gltf::Image) -> Result<Image, String> {
        if self.prepared.malformed_images.contains(&image.index()) {
            return Err("needs a uri, or a bufferView with a mimeType".into());
        }
        let (bytes, name): (Cow<[u8]>, Option<String>) = match image.source() {
            gltf::image::Source::View { view, .. } => (
                Cow::Owned(self.view_bytes(&view).map_err(|e| e.to_string())?.to_vec()),
                image.name().map(str::to_string),
            ),
            gltf::image::Source::Uri { uri, .. } => {
                let pointer = format!("/images/{}", image.index());
                let data =
                    match resolve_uri(uri, self.base_dir, &pointer).map_err(|e| e.to_string())? {
                        UriData::Embedded(b) => b,
                        UriData::File(path) => read_file(&path, None).map_err(|e| e.to_string())?,
                    };
                let name = image
                    .name()
                    .map(str::to_string)
                    .or_else(|| (!uri.starts_with("data:")).then(|| uri.to_string()));
                (Cow::Owned(data), name)
            }
        };
        let mut reader = image::io::Reader::new(Cursor::new(&bytes[..]))
            .with_guessed_format()
            .map_err(|e| e.to_string())?;
        let mut limits = image::io::Limits::default();
        limits.max_image_width = Some(MAX_IMAGE_SIDE);
        limits.max_image_height = Some(MAX_IMAGE_SIDE);
        limits.max_alloc = Some(u64::from(MAX_IMAGE_SIDE) * u64::from(MAX_IMAGE_SIDE) * 4);
        reader.limits(limits);
        let decoded = reader.decode().map_err(|e| e.to_string())?.to_rgba8();
        Ok(Image {
            name,
            width: decoded.width(),
            height: decoded.height(),
            rgba8: decoded.into_raw(),
        })
    }

    fn clip(
        &mut self,
        animation: &gltf::Animation,
        rig: &Rig,
        rig_of: &[usize],
    ) -> Result<Clip, ImportError> {
        let a = animation.index();
        let mut channels = Vec::new();
        // Samplers are shared between channels; read each input once.
        let mut times_of: HashMap<usize, Vec<f32>> = HashMap::new();
        for (c, ch) in animation.channels().enumerate() {
            let err = |part: String, reason: String| ImportError::Animation {
                animation: a,
                part,
                reason,
            };
            let sampler = ch.sampler();
            // The input accessor decides the times, so it keys the cache.
            let input = sampler.input();
            let s = input.index();
            if input.view().is_none() && input.sparse().is_none() {
                self.warnings.push(ImportWarning::ChannelWithoutKeyframes {
                    animation: a,
                    channel: c,
                });
                continue;
            }
            let target = ch.target();
            let file_node = target.node().index();
            let node = rig_of[file_node];
            let interpolation = match sampler.interpolation() {
                gltf::animation::Interpolation::Step => Interpolation::Step,
                gltf::animation::Interpolation::Linear => Interpolation::Linear,
                gltf::animation::Interpolation::CubicSpline => Interpolation::CubicSpline,
            };
            let times = match times_of.entry(s) {
                std::collections::hash_map::Entry::Occupied(e) => e.get().clone(),
                std::collections::hash_map::Entry::Vacant(e) => {
                    let (times, _) = self.read_f32(
                        &input,
                        "animation input",
                        &[Dimensions::Scalar],
                        Allowed::Float,
                    )?;
                    check_times(&times)
                        .map_err(|r| err(format!("channels/{c}/sampler"), format!("input: {r}")))?;
                    e.insert(times).clone()
                }
            };
            let (property, components, dims, allowed) = match target.property() {
                gltf::animation::Property::Translation => {
                    (Property::Translation, 3, Dimensions::Vec3, Allowed::Float)
                }
                gltf::animation::Property::Rotation => (
                    Property::Rotation,
                    4,
                    Dimensions::Vec4,
                    Allowed::FloatOrNorm,
                ),
                gltf::animation::Property::Scale => {
                    (Property::Scale, 3, Dimensions::Vec3, Allowed::Float)
                }
                gltf::animation::Property::MorphTargetWeights => {
                    let targets = rig.nodes[node]
                        .mesh
                        .map_or(0, |m| rig.meshes[m].weights.len());
                    if targets == 0 {
                        return Err(err(
                            format!("channels/{c}"),
                            format!(
                                "animates weights of node {file_node}, which has no morph targets"
                            ),
                        ));
                    }
                    (
                        Property::Weights,
                        targets,
                        Dimensions::Scalar,
                        Allowed::FloatOrNorm,
                    )
                }
            };
            let (values, _) =
                self.read_f32(&sampler.output(), "animation output", &[dims], allowed)?;
            let per_key = if interpolation == Interpolation::CubicSpline {
                3 * components
            } else {
                components
            };
            if values.len() != times.len() * per_key {
                return Err(err(
                    format!("channels/{c}/sampler"),
                    format!(
                        "output has {} numbers, expected {} keyframes × {per_key}",
                        values.len(),
                        times.len()
                    ),
                ));
            }
            if property == Property::Rotation && interpolation != Interpolation::CubicSpline {
                // Kept as stored (samplers renormalise after interpolating), but a
                // zero-length keyframe has no direction to renormalise to.
                if let Some(k) = values
                    .chunks_exact(4)
                    .position(|q| q.iter().map(|x| x * x).sum::<f32>() < 1e-12)
                {
                    return Err(err(
                        format!("channels/{c}/sampler"),
                        format!("rotation keyframe {k} has zero length"),
                    ));
                }
            }
            channels.push(Channel {
                node,
                property,
                interpolation,
                times,
                values,
                components,
            });
        }
        let start = channels
            .iter()
            .filter_map(|c| c.times.first().copied())
            .reduce(f32::min)
            .unwrap_or(0.0);
        let end = channels
            .iter()
            .filter_map(|c| c.times.last().copied())
            .reduce(f32::max)
            .unwrap_or(0.0);
        Ok(Clip {
            name: animation.name().map(str::to_string),
            channels,
            start,
            end,
        })
    }
}

/// Keyframe times: at least one, non-negative, strictly increasing (finiteness is checked
/// when reading).
fn check_times(times: &[f32]) -> Result<(), String> {
    if times.is_empty() {
        return Err("no keyframes".into());
    }
    if times[0] < 0.0 {
        return Err(format!("keyframe time 0 is negative ({})", times[0]));
    }
    for (i, w) in times.windows(2).enumerate() {
        if w[1] <= w[0] {
            return Err(format!(
                "keyframe times not strictly increasing at {}: {} after {}",
                i + 1,
                w[1],
                w[0]
            ));
        }
    }
    Ok(())
}

/// Orders nodes parent before child, keeping the file order where it already is (the
/// smallest ready index goes next). Rejects a node with two parents and node loops.
fn node_order(doc: &gltf::Document) -> Result<(Vec<usize>, Vec<Option<usize>>), ImportError> {
    let count = doc.nodes().len();
    let mut parent: Vec<Option<usize>> = vec![None; count];
    for n in doc.nodes() {
        for c in n.children() {
            let c = c.index();
            if c == n.index() {
                return Err(ImportError::Hierarchy {
                    node: c,
                    reason: "node is its own child".into(),
                });
            }
            if let Some(p) = parent[c] {
                return Err(ImportError::Hierarchy {
                    node: c,
                    reason: format!("child of both node {p} and node {}", n.index()),
                });
            }
            parent[c] = Some(n.index());
        }
    }
    let children: Vec<Vec<usize>> = doc
        .nodes()
        .map(|n| n.children().map(|c| c.index()).collect())
        .collect();
    let mut ready: BinaryHeap<Reverse<usize>> = (0..count)
        .filter(|&i| parent[i].is_none())
        .map(Reverse)
        .collect();
    let mut order = Vec::with_capacity(count);
    while let Some(Reverse(i)) = ready.pop() {
        order.push(i);
        ready.extend(children[i].iter().map(|&c| Reverse(c)));
    }
    if order.len() < count {
        // Every node has at most one parent, so the unreached ones sit on a loop.
        let mut placed = vec![false; count];
        order.iter().for_each(|&i| placed[i] = true);
        let node = placed.iter().position(|&p| !p).unwrap_or(0);
        return Err(ImportError::Hierarchy {
            node,
            reason: "node loop: this node is its own ancestor".into(),
        });
    }
    Ok((order, parent))
}

/// A node's rest TRS, and the matrix when it is not exactly a TRS.
fn node_transform(node: &gltf::Node) -> Result<(Trs, Option<Mat4>), ImportError> {
    let bad = |reason: String| ImportError::Node {
        node: node.index(),
        reason,
    };
    match node.transform() {
        gltf::scene::Transform::Matrix { matrix } => {
            let m = Mat4::from_cols_array_2d(&matrix);
            if !m.is_finite() {
                return Err(bad("matrix has a non-finite entry".into()));
            }
            let (scale, rotation, translation) = m.to_scale_rotation_translation();
            if !(scale.is_finite() && rotation.is_finite() && translation.is_finite()) {
                return Err(bad("matrix cannot be decomposed".into()));
            }
            let rotation = rotation.normalize();
            let trs = Trs {
                translation,
                rotation,
                scale,
            };
            let rebuilt = trs.to_mat4();
            let magnitude = m.to_cols_array().iter().fold(1.0f32, |a, x| a.max(x.abs()));
            let exact = m.row(3) == Vec4::W
                && m.to_cols_array()
                    .iter()
                    .zip(rebuilt.to_cols_array())
                    .all(|(a, b)| (a - b).abs() <= 1e-5 * magnitude);
            Ok((trs, (!exact).then_some(m)))
        }
        gltf::scene::Transform::Decomposed {
            translation,
            rotation,
            scale,
        } => {
            let t = Vec3::from_array(translation);
            let q = Quat::from_array(rotation);
            let s = Vec3::from_array(scale);
            if !(t.is_finite() && q.is_finite() && s.is_finite()) {
                return Err(bad("translation, rotation or scale is not finite".into()));
            }
            if q.length() < 1e-6 {
                return Err(bad("rotation has zero length".into()));
            }
            Ok((
                Trs {
                    translation: t,
                    rotation: q.normalize(),
                    scale: s,
                },
                None,
            ))
        }
    }
}

/// Converts the file's topology; strips and fans become lists as the specification defines
/// them (strip triangle i: `v_i, v_{i+1+i%2}, v_{i+2−i%2}`; fan: `v_{i+1}, v_{i+2}, v_0`).
fn triangulate(
    mode: gltf::mesh::Mode,
    indices: Option<Vec<u32>>,
    n: usize,
) -> (Topology, Vec<u32>) {
    use gltf::mesh::Mode;
    let idx = indices.unwrap_or_else(|| (0..n as u32).collect());
    match mode {
        Mode::Points => (Topology::Points, idx),
        Mode::Lines | Mode::LineLoop | Mode::LineStrip => (Topology::Lines, idx),
        Mode::Triangles => {
            let full = idx.len() / 3 * 3;
            let mut idx = idx;
            idx.truncate(full);
            (Topology::Triangles, idx)
        }
        Mode::TriangleStrip => {
            let tris = idx.len().saturating_sub(2);
            let mut out = Vec::with_capacity(tris * 3);
            for i in 0..tris {
                let odd = i % 2;
                out.extend_from_slice(&[idx[i], idx[i + 1 + odd], idx[i + 2 - odd]]);
            }
            (Topology::Triangles, out)
        }
        Mode::TriangleFan => {
            let tris = idx.len().saturating_sub(2);
            let mut out = Vec::with_capacity(tris * 3);
            for i in 0..tris {
                out.extend_from_slice(&[idx[i + 1], idx[i + 2], idx[0]]);
            }
            (Topology::Triangles, out)
        }
    }
}

fn camera(c: &gltf::Camera) -> Camera {
    match c.projection() {
        gltf::camera::Projection::Perspective(p) => Camera::Perspective {
            yfov: p.yfov(),
            aspect: p.aspect_ratio(),
            znear: p.znear(),
            zfar: p.zfar(),
        },
        gltf::camera::Projection::Orthographic(o) => Camera::Orthographic {
            xmag: o.xmag(),
            ymag: o.ymag(),
            znear: o.znear(),
            zfar: o.zfar(),
        },
    }
}

/// Nodes reachable from each scene's roots.
fn scene_membership(rig: &Rig) -> Vec<Vec<bool>> {
    rig.scenes
        .iter()
        .map(|scene| {
            let mut member = vec![false; rig.nodes.len()];
            let mut stack = scene.roots.clone();
            while let Some(n) = stack.pop() {
                if !member[n] {
                    member[n] = true;
                    stack.extend(rig.nodes[n].children.iter().copied());
                }
            }
            member
        })
        .collect()
}

/// A skinned mesh instance in a scene needs all its skin's joints in that scene.
fn check_skin_scenes(rig: &Rig) -> Result<(), ImportError> {
    for (s, member) in scene_membership(rig).iter().enumerate() {
        for (i, node) in rig.nodes.iter().enumerate() {
            let Some(skin) = node.skin else { continue };
            if !member[i] {
                continue;
            }
            if let Some(&j) = rig.skins[skin].joints.iter().find(|&&j| !member[j]) {
                return Err(ImportError::Skin {
                    skin,
                    reason: format!(
                        "joint node {} is not in scene {s}, which instances the skin at node {}",
                        rig.nodes[j].gltf_index, node.gltf_index
                    ),
                });
            }
        }
    }
    Ok(())
}

/// Joint indices of every skinned instance must lie inside its skin. Out-of-range indices
/// with weight zero are set to 0; with a non-zero weight they are an error.
fn check_joint_ranges(rig: &mut Rig) -> Result<(), ImportError> {
    // The smallest joint count among the skins that bind each mesh.
    let mut limit: Vec<Option<(usize, usize)>> = vec![None; rig.meshes.len()];
    for node in &rig.nodes {
        if let (Some(m), Some(s)) = (node.mesh, node.skin) {
            let count = rig.skins[s].joints.len();
            if limit[m].is_none_or(|(c, _)| count < c) {
                limit[m] = Some((count, s));
            }
        }
    }
    for (m, mesh) in rig.meshes.iter_mut().enumerate() {
        let Some((joint_count, skin)) = limit[m] else {
            continue;
        };
        for (p, prim) in mesh.primitives.iter_mut().enumerate() {
            let Some(inf) = prim.influences.as_mut() else {
                continue;
            };
            for (v, (joints, weights)) in inf.joints.iter_mut().zip(&inf.weights).enumerate() {
                for (j, &w) in joints.iter_mut().zip(weights) {
                    if usize::from(*j) >= joint_count {
                        if w == 0.0 {
                            *j = 0;
                        } else {
                            return Err(ImportError::JointOutOfRange {
                                mesh: m,
                                primitive: p,
                                vertex: v,
                                joint: u32::from(*j),
                                skin,
                                joint_count,
                            });
                        }
                    }
                }
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::container::{CHUNK_BIN, CHUNK_JSON};
    use super::*;

    #[test]
    fn strips_and_fans_follow_the_specification() {
        use gltf::mesh::Mode;
        let (t, i) = triangulate(Mode::TriangleStrip, None, 5);
        assert_eq!(t, Topology::Triangles);
        assert_eq!(i, vec![0, 1, 2, 1, 3, 2, 2, 3, 4]);
        let (_, i) = triangulate(Mode::TriangleFan, None, 4);
        assert_eq!(i, vec![1, 2, 0, 2, 3, 0]);
        let (_, i) = triangulate(Mode::Triangles, None, 4);
        assert_eq!(i, vec![0, 1, 2], "an incomplete last triangle is dropped");
    }

    /// Wraps JSON and a BIN chunk into a GLB.
    fn glb(json: &str, bin: &[u8]) -> Vec<u8> {
        let mut json = json.as_bytes().to_vec();
        while json.len() % 4 != 0 {
            json.push(b' ');
        }
        let mut bin = bin.to_vec();
        while bin.len() % 4 != 0 {
            bin.push(0);
        }
        let total = 12 + 8 + json.len() + 8 + bin.len();
        let mut out = b"glTF".to_vec();
        out.extend_from_slice(&2u32.to_le_bytes());
        out.extend_from_slice(&(total as u32).to_le_bytes());
        out.extend_from_slice(&(json.len() as u32).to_le_bytes());
        out.extend_from_slice(&CHUNK_JSON.to_le_bytes());
        out.extend_from_slice(&json);
        out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
        out.extend_from_slice(&CHUNK_BIN.to_le_bytes());
        out.extend_from_slice(&bin);
        out
    }

    fn f32s(v: &[f32]) -> Vec<u8> {
        v.iter().flat_map(|x| x.to_le_bytes()).collect()
    }

    /// One GLB exercising byteStride, normalised integer attributes, a triangle strip, a
    /// sparse accessor without a buffer view, matrix nodes, a CUBICSPLINE rotation in
    /// normalised shorts and an undecodable image.
    #[test]
    fn glb_with_strides_sparse_normalised_and_cubic_data() {
        let mut bin = Vec::new();
        let positions = [
            [0.0f32, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [1.0, 1.0, 0.0],
        ];
        for p in positions {
            bin.extend(f32s(&p));
            bin.extend(f32s(&[99.0])); // padding inside the 16-byte stride
        }
        assert_eq!(bin.len(), 64);
        bin.extend([255u8, 0, 51, 0, 255, 0, 0, 0, 255, 255, 255, 255]); // COLOR_0 u8 vec3
        for uv in [[0u16, 0], [65535, 0], [0, 65535], [65535, 65535]] {
            bin.extend(uv.iter().flat_map(|x| x.to_le_bytes()));
        }
        assert_eq!(bin.len(), 92);
        bin.extend([2u8, 0, 0, 0]); // sparse index (u8) + padding
        bin.extend(f32s(&[1.0, 2.0, 3.0])); // sparse value
        assert_eq!(bin.len(), 108);
        bin.extend(f32s(&[0.0, 1.0])); // times
        let shorts: [i16; 24] = [
            0, 0, 0, 0, /* */ 0, 0, 0, 32767, /* */ 0, 0, 0,
            0, // key 0: in, value, out
            0, 0, 0, 0, /* */ 0, 23170, 0, 23170, /* */ -32768, 0, 0, 0, // key 1
        ];
        bin.extend(shorts.iter().flat_map(|x| x.to_le_bytes()));
        assert_eq!(bin.len(), 164);
        bin.extend(b"notapng!");
        let json = r#"{"asset":{"version":"2.0"},
          "scene":0,"scenes":[{"nodes":[0,1]}],
          "nodes":[{"mesh":0,"weights":[0.5],"matrix":[1,0,0,0, 0.5,1,0,0, 0,0,1,0, 0,0,0,1]},
                   {"matrix":[2,0,0,0, 0,2,0,0, 0,0,2,0, 1,2,3,1]}],
          "meshes":[{"primitives":[{"mode":5,"material":0,
             "attributes":{"POSITION":0,"COLOR_0":1,"TEXCOORD_0":2},
             "targets":[{"POSITION":3}]}]}],
          "materials":[{"pbrMetallicRoughness":{"baseColorTexture":{"index":0}}}],
          "textures":[{"source":0}],
          "images":[{"bufferView":7,"mimeType":"image/png"}],
          "buffers":[{"byteLength":172}],
          "bufferViews":[{"buffer":0,"byteLength":64,"byteStride":16},
                         {"buffer":0,"byteOffset":64,"byteLength":12},
                         {"buffer":0,"byteOffset":76,"byteLength":16},
                         {"buffer":0,"byteOffset":92,"byteLength":4},
                         {"buffer":0,"byteOffset":96,"byteLength":12},
                         {"buffer":0,"byteOffset":108,"byteLength":8},
                         {"buffer":0,"byteOffset":116,"byteLength":48},
                         {"buffer":0,"byteOffset":164,"byteLength":8}],
          "accessors":[{"bufferView":0,"componentType":5126,"count":4,"type":"VEC3","min":[0,0,0],"max":[1,1,0]},
                       {"bufferView":1,"componentType":5121,"normalized":true,"count":4,"type":"VEC3"},
                       {"bufferView":2,"componentType":5123,"normalized":true,"count":4,"type":"VEC2"},
                       {"componentType":5126,"count":4,"type":"VEC3",
                        "sparse":{"count":1,"indices":{"bufferView":3,"componentType":5121},
                                  "values":{"bufferView":4}}},
                       {"bufferView":5,"componentType":5126,"count":2,"type":"SCALAR","min":[0],"max":[1]},
                       {"bufferView":6,"componentType":5122,"normalized":true,"count":6,"type":"VEC4"}],
          "animations":[{"channels":[{"sampler":0,"target":{"node":1,"path":"rotation"}}],
                         "samplers":[{"input":4,"output":5,"interpolation":"CUBICSPLINE"}]}]}"#;
        let (rig, warnings) = load_slice_with_warnings(&glb(json, &bin), None).unwrap();

        let p = &rig.meshes[0].primitives[0];
        let expected: Vec<Vec3> = positions.iter().map(|&a| Vec3::from_array(a)).collect();
        assert_eq!(p.positions, expected, "byteStride skips the padding");
        let colors = p.colors.as_ref().unwrap();
        assert_eq!(
            colors[0],
            Vec4::new(1.0, 0.0, 0.2, 1.0),
            "u8 normalised, alpha 1"
        );
        assert_eq!(p.uvs.as_ref().unwrap()[3], Vec2::ONE);
        assert_eq!(p.indices, vec![0, 1, 2, 1, 3, 2], "strip → list");
        let target = p.targets[0].positions.as_ref().unwrap();
        assert_eq!(target[2], Vec3::new(1.0, 2.0, 3.0));
        assert_eq!(
            target[0],
            Vec3::ZERO,
            "sparse without a view starts from zeros"
        );
        assert_eq!(rig.meshes[0].weights, vec![0.0]);
        assert_eq!(rig.nodes[0].weights, Some(vec![0.5]));

        assert!(rig.nodes[0].rest_matrix.is_some(), "sheared matrix is kept");
        assert!(rig.nodes[1].rest_matrix.is_none());
        assert_eq!(rig.nodes[1].rest.translation, Vec3::new(1.0, 2.0, 3.0));
        assert!(
            (rig.nodes[1].rest.scale - Vec3::splat(2.0))
                .abs()
                .max_element()
                < 1e-6
        );

        let ch = &rig.clips[0].channels[0];
        assert_eq!(ch.interpolation, Interpolation::CubicSpline);
        assert_eq!(
            (ch.components, ch.values.len()),
            (4, 24),
            "in, value, out per key"
        );
        assert_eq!(ch.values[7], 1.0);
        assert_eq!(ch.values[17], 23170.0 / 32767.0);
        assert_eq!(ch.values[20], -1.0, "-32768 clamps to -1");

        assert!(rig.images.is_empty());
        assert_eq!(rig.materials[0].base_color_texture, None);
        assert!(
            matches!(
                warnings.as_slice(),
                [ImportWarning::ImageDropped { image: 0, .. }]
            ),
            "{warnings:?}"
        );
    }

    #[test]
    fn external_files_resolve_next_to_the_gltf() {
        let dir = std::env::temp_dir().join(format!("rigblend-import-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let bin = f32s(&[0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0]);
        std::fs::write(dir.join("tri angle.bin"), &bin).unwrap();
        let json = r#"{"asset":{"version":"2.0"},"buffers":[{"byteLength":36,"uri":"tri%20angle.bin"}],
            "bufferViews":[{"buffer":0,"byteLength":36}],
            "accessors":[{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3","min":[0,0,0],"max":[1,1,0]}],
            "meshes":[{"primitives":[{"attributes":{"POSITION":0}}]}]}"#;
        std::fs::write(dir.join("tri.gltf"), json).unwrap();
        let rig = load(&dir.join("tri.gltf"));
        std::fs::remove_dir_all(&dir).unwrap();
        let rig = rig.unwrap();
        assert_eq!(rig.meshes[0].primitives[0].positions[1], Vec3::X);
        assert_eq!(
            rig.meshes[0].primitives[0].indices,
            vec![0, 1, 2],
            "generated"
        );
    }

    #[test]
    fn accessor_types_are_checked_against_their_use() {
        // POSITION as normalised u8 is not core glTF (it needs KHR_mesh_quantization).
        let json = r#"{"asset":{"version":"2.0"},"buffers":[{"byteLength":4,"uri":"data:application/octet-stream;base64,AAAAAA=="}],
            "bufferViews":[{"buffer":0,"byteLength":4}],
            "accessors":[{"bufferView":0,"componentType":5121,"normalized":true,"count":1,"type":"VEC3","min":[0,0,0],"max":[0,0,0]}],
            "meshes":[{"primitives":[{"attributes":{"POSITION":0}}]}]}"#;
        let err = load_slice(json.as_bytes(), None).unwrap_err();
        assert!(
            matches!(err, ImportError::Accessor { accessor: 0, .. }),
            "{err}"
        );
    }
}
