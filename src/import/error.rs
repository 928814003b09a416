//! The import area's error and warning types.

#[allow(clippy::wildcard_imports)]
use super::*;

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
    /// The file asks for more than a budget of [`LoadLimits`] allows; nothing was
    /// allocated for it.
    #[error("{at}: {value} {limit} exceed the limit of {max} (raise it with {})", limit.flag())]
    Limit {
        /// Which budget.
        limit: Limit,
        /// What the file asks for.
        value: u64,
        /// The budget.
        max: u64,
        /// JSON pointer (or `/`) of what asks for it.
        at: String,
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
            Self::Limit { .. } => "limit",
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
    /// The file uses an extension rigblend does not implement (listed in `extensionsUsed`
    /// or found in an `extensions` object): what it adds is ignored. One warning per name.
    UnsupportedExtension {
        /// Extension name.
        name: String,
    },
    /// A primitive whose mode rigblend does not draw (points and lines): it is kept for
    /// vertex output but neither drawn nor counted in the automatic framing. Drawing them
    /// (one-sample-wide primitives) needs a raster rule in `docs/render-spec.md` that both
    /// render paths implement; until then this warning says so.
    PrimitiveNotDrawn {
        /// Mesh index.
        mesh: usize,
        /// Primitive index within the mesh.
        primitive: usize,
        /// The file's mode name (`POINTS`, `LINES`, `LINE_LOOP`, `LINE_STRIP`).
        mode: &'static str,
    },
    /// A material uses something the renderer does not show yet (see
    /// [`MaterialFeature::is_rendered`]).
    MaterialFeatureIgnored {
        /// Material index.
        material: usize,
        /// What is not rendered.
        feature: MaterialFeature,
    },
    /// A camera no node carries: it has no place in the scene, so `--camera` cannot use it.
    CameraWithoutNode {
        /// Camera index.
        camera: usize,
    },
}

/// A material property that rigblend reads or could read but does not render. Each one a
/// material uses is reported as an [`ImportWarning::MaterialFeatureIgnored`], unless
/// [`MaterialFeature::is_rendered`] says the renderer shows it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum MaterialFeature {
    /// `alphaMode: BLEND` (rendered: depth-peeled layers composited front to back).
    AlphaBlend,
    /// `alphaMode: MASK` (rendered: samples below `alphaCutoff` are not covered).
    AlphaMask,
    /// `pbrMetallicRoughness.metallicRoughnessTexture`.
    MetallicRoughnessTexture,
    /// `normalTexture`.
    NormalTexture,
    /// `occlusionTexture`.
    OcclusionTexture,
    /// `emissiveTexture`.
    EmissiveTexture,
    /// A non-zero `emissiveFactor`.
    Emissive,
    /// A texture read through `TEXCOORD_n` with `n` above 0.
    TexCoordSet {
        /// The texture slot (`baseColorTexture`, ...).
        slot: &'static str,
        /// The `texCoord` set.
        set: u32,
    },
}

impl MaterialFeature {
    /// Whether the renderer shows this feature (then no warning is given). When a feature
    /// becomes supported, its arm moves to `true` here and nothing else changes.
    #[must_use]
    pub fn is_rendered(self) -> bool {
        match self {
            // TEXCOORD_0 and TEXCOORD_1 are imported; the metallic-roughness and occlusion
            // textures are shaded by `--shading pbr` (the CLI default); MASK and BLEND by
            // depth peeling (render spec, "Alpha").
            Self::TexCoordSet { set, .. } => set <= 1,
            Self::MetallicRoughnessTexture
            | Self::OcclusionTexture
            | Self::EmissiveTexture
            | Self::Emissive
            | Self::AlphaBlend
            | Self::AlphaMask
            | Self::NormalTexture => true,
        }
    }
}

impl fmt::Display for MaterialFeature {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::AlphaBlend => f.write_str("alphaMode BLEND"),
            Self::AlphaMask => f.write_str("alphaMode MASK"),
            Self::MetallicRoughnessTexture => f.write_str("metallicRoughnessTexture"),
            Self::NormalTexture => f.write_str("normalTexture"),
            Self::OcclusionTexture => f.write_str("occlusionTexture"),
            Self::EmissiveTexture => f.write_str("emissiveTexture"),
            Self::Emissive => f.write_str("emissiveFactor"),
            Self::TexCoordSet { slot, set } => {
                write!(f, "{slot} on TEXCOORD_{set} (read from TEXCOORD_0)")
            }
        }
    }
}

impl ImportWarning {
    /// A short stable name of the variant, for tallies, tests and `info --json`.
    #[must_use]
    pub fn kind(&self) -> &'static str {
        match self {
            Self::ImageDropped { .. } => "image_dropped",
            Self::BufferZeroFilled { .. } => "buffer_zero_filled",
            Self::ChannelWithoutKeyframes { .. } => "channel_without_keyframes",
            Self::ChannelsSkipped { .. } => "channels_skipped",
            Self::UnsupportedExtension { .. } => "unsupported_extension",
            Self::PrimitiveNotDrawn { .. } => "primitive_not_drawn",
            Self::MaterialFeatureIgnored { .. } => "material_feature_ignored",
            Self::CameraWithoutNode { .. } => "camera_without_node",
        }
    }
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
            Self::UnsupportedExtension { name } => {
                write!(
                    f,
                    "extension {name} is not supported: what it adds is ignored"
                )
            }
            Self::PrimitiveNotDrawn {
                mesh,
                primitive,
                mode,
            } => write!(
                f,
                "/meshes/{mesh}/primitives/{primitive}: mode {mode} is not drawn (nor framed)"
            ),
            Self::MaterialFeatureIgnored { material, feature } => {
                write!(f, "/materials/{material}: {feature} is not rendered")
            }
            Self::CameraWithoutNode { camera } => {
                write!(
                    f,
                    "/cameras/{camera}: no node carries it, so it cannot be used"
                )
            }
        }
    }
}
