//! glTF import: the only module that touches the `gltf` crate.
//!
//! [`load`] and [`load_slice`] turn a `.glb` or `.gltf` file (external `.bin`/image files or
//! data URIs) into a plain [`Rig`]. The `gltf` crate parses and validates the JSON (every
//! index reference, enum value and required extension); everything that touches bytes is
//! done here, because a declared size in the JSON must never turn into an allocation or a
//! read beyond what the file really holds:
//!
//! - the GLB container is split here (header length, chunk lengths checked against the data);
//! - buffers are read here (data URIs decoded, external files read up to `byteLength` after
//!   checking their size on disk);
//! - every accessor read is bounds-checked (`offset + stride·(count−1) + element size ≤ view
//!   length ≤ buffer length`, sparse indices and values likewise), and component types are
//!   checked against what the specification allows for each use.
//!
//! Choices worth knowing:
//! - An image that cannot be read or decoded does not fail the load: the texture is dropped
//!   (the material keeps its factor) and a [`ImportWarning`] says so ([`load_with_warnings`]).
//!   Images larger than [`MAX_IMAGE_SIDE`] on either side are treated the same way.
//! - Node rotations are normalised. Rotation keyframes are kept exactly as stored (samplers
//!   renormalise after interpolating); a zero-length STEP or LINEAR keyframe is an error.
//! - A joint index out of range of the skin is an error when its weight is non-zero; with
//!   weight zero it is replaced by 0 (the specification asks writers for 0 there).
//! - Only buffers, images and accessors that the rig uses are read.

use std::borrow::Cow;
use std::cmp::Reverse;
use std::collections::{BinaryHeap, HashMap};
use std::fmt;
use std::io::{Cursor, Read};
use std::path::{Path, PathBuf};

use glam::{Mat4, Quat, Vec2, Vec3, Vec4};
use gltf::accessor::{DataType, Dimensions};

use crate::anim::rig::{
    AlphaMode, Camera, Channel, Clip, Filter, Image, Influences, Interpolation, Material, Mesh,
    MorphTarget, Node, Primitive, Property, Rig, Scene, Skin, TextureRef, Topology, Trs, Wrap,
};

/// Largest accepted image width or height in pixels.
pub const MAX_IMAGE_SIDE: u32 = 16384;

/// Most numbers an accessor without a buffer view (all zeros, possibly sparse) may expand to.
/// Such accessors take no room in the file, so their size needs its own bound.
pub const MAX_ZERO_FILLED_COMPONENTS: usize = 1 << 24;

/// Largest accepted file (model, external buffer or image) in bytes.
pub const MAX_FILE_BYTES: u64 = 1 << 31;

/// Why a glTF file could not be imported. Each variant names what is wrong and where.
#[derive(Debug, thiserror::Error)]
pub enum ImportError {
    /// A file could not be read.
    #[error("cannot read {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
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
}

impl fmt::Display for ImportWarning {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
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
    let (json, blob) = if bytes.starts_with(b"glTF") {
        split_glb(bytes)?
    } else {
        (bytes, None)
    };
    let root: gltf::json::Root =
        gltf::json::deserialize::from_slice(json).map_err(|e| ImportError::Json {
            reason: e.to_string(),
        })?;
    let required = root.extensions_required.clone();
    let document = gltf::Document::from_json(root).map_err(|e| validation_error(e, &required))?;
    let mut importer = Importer {
        doc: &document,
        blob,
        base_dir,
        buffers: HashMap::new(),
        warnings: Vec::new(),
    };
    let rig = importer.build()?;
    Ok((rig, importer.warnings))
}

// ---------------------------------------------------------------------------------------
// Container, JSON and files

const GLB_HEADER: usize = 12;
const CHUNK_JSON: u32 = 0x4E4F_534A;
const CHUNK_BIN: u32 = 0x004E_4942;

fn le_u32(bytes: &[u8], at: usize) -> Option<u32> {
    let b = bytes.get(at..at.checked_add(4)?)?;
    Some(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
}

/// Splits a GLB into its JSON chunk and optional BIN chunk, checking every length against
/// the bytes actually present.
fn split_glb(bytes: &[u8]) -> Result<(&[u8], Option<&[u8]>), ImportError> {
    let glb = |reason: String| ImportError::Glb { reason };
    let (Some(version), Some(length)) = (le_u32(bytes, 4), le_u32(bytes, 8)) else {
        return Err(glb(format!("header truncated ({} bytes)", bytes.len())));
    };
    if version != 2 {
        return Err(glb(format!("version {version}, expected 2")));
    }
    let length = length as usize;
    if length < GLB_HEADER || length > bytes.len() {
        return Err(glb(format!(
            "header length {length} but the file has {} bytes",
            bytes.len()
        )));
    }
    let data = &bytes[..length];
    let mut at = GLB_HEADER;
    let mut json = None;
    let mut bin = None;
    let mut chunk_index = 0usize;
    while at < data.len() {
        let (Some(chunk_len), Some(kind)) = (le_u32(data, at), le_u32(data, at + 4)) else {
            return Err(glb(format!(
                "chunk {chunk_index}: header truncated at byte {at}"
            )));
        };
        let start = at + 8;
        let end = start
            .checked_add(chunk_len as usize)
            .filter(|&e| e <= data.len())
            .ok_or_else(|| {
                glb(format!(
                    "chunk {chunk_index}: length {chunk_len} at byte {start} runs past the end ({})",
                    data.len()
                ))
            })?;
        let body = &data[start..end];
        match kind {
            CHUNK_JSON if chunk_index == 0 => json = Some(body),
            CHUNK_JSON => return Err(glb(format!("chunk {chunk_index}: second JSON chunk"))),
            CHUNK_BIN if chunk_index == 1 => bin = Some(body),
            CHUNK_BIN => {
                return Err(glb(format!(
                    "chunk {chunk_index}: BIN chunk must be the second chunk, and only one"
                )))
            }
            _ if chunk_index == 0 => {
                return Err(glb("first chunk is not JSON".to_string()));
            }
            // Unknown chunk types are skipped, as the specification asks.
            _ => {}
        }
        at = end;
        chunk_index += 1;
    }
    let json = json.ok_or_else(|| glb("no JSON chunk".to_string()))?;
    Ok((json, bin))
}

fn validation_error(error: gltf::Error, required: &[String]) -> ImportError {
    match error {
        gltf::Error::Validation(list) => {
            let more = list.len().saturating_sub(1);
            let Some((path, kind)) = list.into_iter().next() else {
                return ImportError::Validation {
                    pointer: "/".into(),
                    reason: "validation failed".into(),
                    more: 0,
                };
            };
            let pointer = json_pointer(&path.0);
            if kind == gltf::json::validation::Error::Unsupported {
                if let Some(index) = pointer
                    .strip_prefix("/extensionsRequired/")
                    .and_then(|s| s.parse::<usize>().ok())
                {
                    return ImportError::UnsupportedExtension {
                        name: required.get(index).cloned().unwrap_or_default(),
                        index,
                    };
                }
            }
            let reason = match kind {
                gltf::json::validation::Error::IndexOutOfBounds => "index out of bounds",
                gltf::json::validation::Error::Invalid => "invalid value",
                gltf::json::validation::Error::Missing => "missing required value",
                gltf::json::validation::Error::Oversize => "size or offset too large",
                gltf::json::validation::Error::Unsupported => "unsupported",
            };
            ImportError::Validation {
                pointer,
                reason: reason.into(),
                more,
            }
        }
        other => ImportError::Json {
            reason: other.to_string(),
        },
    }
}

/// Turns the `gltf` crate's path (`meshes[0].primitives[1].indices`) into a JSON pointer.
fn json_pointer(path: &str) -> String {
    let mut out = String::with_capacity(path.len() + 1);
    for part in path.split('.') {
        let mut rest = part;
        if let Some(open) = rest.find('[') {
            out.push('/');
            out.push_str(&rest[..open]);
            rest = &rest[open..];
            while let Some(close) = rest.find(']') {
                out.push('/');
                out.push_str(rest[1..close].trim_matches('"'));
                rest = &rest[close + 1..];
            }
        } else {
            out.push('/');
            out.push_str(rest);
        }
    }
    if out.is_empty() {
        out.push('/');
    }
    out
}

/// Reads a whole file, refusing files over `limit` (or [`MAX_FILE_BYTES`]) before reading.
fn read_file(path: &Path, limit: Option<u64>) -> Result<Vec<u8>, ImportError> {
    let io = |source| ImportError::Io {
        path: path.to_path_buf(),
        source,
    };
    let file = std::fs::File::open(path).map_err(io)?;
    let len = file.metadata().map_err(io)?.len();
    let limit = limit.unwrap_or(MAX_FILE_BYTES).min(MAX_FILE_BYTES);
    if len > MAX_FILE_BYTES {
        return Err(io(std::io::Error::other(format!(
            "file of {len} bytes exceeds the {MAX_FILE_BYTES}-byte limit"
        ))));
    }
    let mut bytes = Vec::with_capacity(len.min(limit) as usize);
    file.take(limit).read_to_end(&mut bytes).map_err(io)?;
    Ok(bytes)
}

fn short_uri(uri: &str) -> String {
    if uri.len() <= 64 {
        uri.to_string()
    } else {
        let cut = (0..=64)
            .rev()
            .find(|&i| uri.is_char_boundary(i))
            .unwrap_or(0);
        format!("{}…", &uri[..cut])
    }
}

/// Decodes standard or URL-safe base64, ignoring ASCII whitespace; `None` when malformed.
fn decode_base64(text: &str) -> Option<Vec<u8>> {
    fn sextet(c: u8) -> Option<u32> {
        Some(match c {
            b'A'..=b'Z' => c - b'A',
            b'a'..=b'z' => c - b'a' + 26,
            b'0'..=b'9' => c - b'0' + 52,
            b'+' | b'-' => 62,
            b'/' | b'_' => 63,
            _ => return None,
        } as u32)
    }
    let body = text.trim_end_matches(|c: char| c == '=' || c.is_ascii_whitespace());
    let mut out = Vec::with_capacity(body.len() / 4 * 3 + 3);
    let mut acc = 0u32;
    let mut bits = 0u32;
    for &c in body.as_bytes() {
        if c.is_ascii_whitespace() {
            continue;
        }
        acc = (acc << 6) | sextet(c)?;
        bits += 6;
        if bits >= 8 {
            bits -= 8;
            out.push((acc >> bits) as u8);
            acc &= (1 << bits) - 1;
        }
    }
    // A single leftover sextet cannot encode a byte.
    (bits < 6).then_some(out)
}

/// Decodes `%XX` escapes of a relative URI into a path string.
fn percent_decode(uri: &str) -> Option<String> {
    let bytes = uri.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i] == b'%' {
            let hex = std::str::from_utf8(bytes.get(i + 1..i + 3)?).ok()?;
            out.push(u8::from_str_radix(hex, 16).ok()?);
            i += 3;
        } else {
            out.push(bytes[i]);
            i += 1;
        }
    }
    String::from_utf8(out).ok()
}

/// What a URI refers to.
enum UriData {
    /// Bytes decoded from a data URI.
    Embedded(Vec<u8>),
    /// A file relative to the base directory.
    File(PathBuf),
}

fn resolve_uri(uri: &str, base_dir: Option<&Path>, pointer: &str) -> Result<UriData, ImportError> {
    let err = |reason: &str| ImportError::Uri {
        pointer: pointer.to_string(),
        uri: short_uri(uri),
        reason: reason.to_string(),
    };
    if let Some(rest) = uri.strip_prefix("data:") {
        let comma = rest
            .find(',')
            .ok_or_else(|| err("data URI without a comma"))?;
        let (meta, payload) = (&rest[..comma], &rest[comma + 1..]);
        if !meta.ends_with(";base64") {
            return Err(err("only base64 data URIs are supported"));
        };
        let bytes = decode_base64(payload).ok_or_else(|| err("malformed base64"))?;
        return Ok(UriData::Embedded(bytes));
    }
    // Anything with a scheme (`http:`, `file:` …) is not a relative reference.
    if let Some(colon) = uri.find(':') {
        let scheme = &uri[..colon];
        if !scheme.is_empty()
            && scheme
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || "+-.".contains(c))
            && !uri[..colon].contains('/')
        {
            return Err(err("only data URIs and relative paths are supported"));
        }
    }
    if uri.starts_with('/') || uri.starts_with('\\') {
        return Err(err("absolute paths are not relative URIs"));
    }
    let base = base_dir.ok_or_else(|| err("external file but no base directory was given"))?;
    let decoded = percent_decode(uri).ok_or_else(|| err("malformed percent-encoding"))?;
    let decoded = decoded.split(['?', '#']).next().unwrap_or_default();
    if decoded.is_empty() {
        return Err(err("empty path"));
    }
    Ok(UriData::File(base.join(decoded)))
}

// ---------------------------------------------------------------------------------------
// Accessors

/// The component types (and normalisation) a use of an accessor allows.
#[derive(Clone, Copy)]
enum Allowed {
    /// `FLOAT` only.
    Float,
    /// `FLOAT`, or normalised `UNSIGNED_BYTE`/`UNSIGNED_SHORT`.
    FloatOrUnorm,
    /// `FLOAT`, or normalised `BYTE`/`UNSIGNED_BYTE`/`SHORT`/`UNSIGNED_SHORT`.
    FloatOrNorm,
    /// Non-normalised `UNSIGNED_BYTE`/`UNSIGNED_SHORT`.
    SmallUint,
    /// Non-normalised `UNSIGNED_BYTE`/`UNSIGNED_SHORT`/`UNSIGNED_INT`.
    Uint,
}

impl Allowed {
    fn accepts(self, ty: DataType, normalized: bool) -> bool {
        use DataType::{F32, I16, I8, U16, U32, U8};
        match self {
            Self::Float => ty == F32 && !normalized,
            Self::FloatOrUnorm => {
                (ty == F32 && !normalized) || (normalized && matches!(ty, U8 | U16))
            }
            Self::FloatOrNorm => {
                (ty == F32 && !normalized) || (normalized && matches!(ty, I8 | U8 | I16 | U16))
            }
            Self::SmallUint => !normalized && matches!(ty, U8 | U16),
            Self::Uint => !normalized && matches!(ty, U8 | U16 | U32),
        }
    }

    fn describe(self) -> &'static str {
        match self {
            Self::Float => "FLOAT",
            Self::FloatOrUnorm => "FLOAT or normalised UNSIGNED_BYTE/UNSIGNED_SHORT",
            Self::FloatOrNorm => "FLOAT or a normalised 8/16-bit integer",
            Self::SmallUint => "UNSIGNED_BYTE or UNSIGNED_SHORT (not normalised)",
            Self::Uint => "UNSIGNED_BYTE, UNSIGNED_SHORT or UNSIGNED_INT (not normalised)",
        }
    }
}

fn component_size(ty: DataType) -> usize {
    match ty {
        DataType::I8 | DataType::U8 => 1,
        DataType::I16 | DataType::U16 => 2,
        DataType::U32 | DataType::F32 => 4,
    }
}

fn dimension_name(d: Dimensions) -> &'static str {
    match d {
        Dimensions::Scalar => "SCALAR",
        Dimensions::Vec2 => "VEC2",
        Dimensions::Vec3 => "VEC3",
        Dimensions::Vec4 => "VEC4",
        Dimensions::Mat2 => "MAT2",
        Dimensions::Mat3 => "MAT3",
        Dimensions::Mat4 => "MAT4",
    }
}

/// Byte layout of one element: where each component starts. Matrix columns of 1- and 2-byte
/// components start on 4-byte boundaries, as the specification requires.
struct ElementLayout {
    offsets: Vec<usize>,
    size: usize,
}

fn element_layout(dims: Dimensions, ty: DataType) -> ElementLayout {
    let cs = component_size(ty);
    let (columns, rows) = match dims {
        Dimensions::Scalar => (1, 1),
        Dimensions::Vec2 => (1, 2),
        Dimensions::Vec3 => (1, 3),
        Dimensions::Vec4 => (1, 4),
        Dimensions::Mat2 => (2, 2),
        Dimensions::Mat3 => (3, 3),
        Dimensions::Mat4 => (4, 4),
    };
    let column_bytes = if columns > 1 {
        (rows * cs).next_multiple_of(4)
    } else {
        rows * cs
    };
    let offsets = (0..columns)
        .flat_map(|c| (0..rows).map(move |r| c * column_bytes + r * cs))
        .collect();
    ElementLayout {
        offsets,
        size: columns * column_bytes,
    }
}

/// Reads one component as a number: normalised integers per the specification
/// (`max(c / 127, −1)` and so on), other integers as their value.
fn decode_f32(bytes: &[u8], ty: DataType, normalized: bool) -> f32 {
    match ty {
        DataType::F32 => f32::from_le_bytes([bytes[0], bytes[1], bytes[2], bytes[3]]),
        DataType::U32 => u32::from_le_bytes([bytes[0], bytes[1], bytes[2], bytes[3]]) as f32,
        DataType::I8 => {
            let v = bytes[0] as i8 as f32;
            if normalized {
                (v / 127.0).max(-1.0)
            } else {
                v
            }
        }
        DataType::U8 => {
            let v = f32::from(bytes[0]);
            if normalized {
                v / 255.0
            } else {
                v
            }
        }
        DataType::I16 => {
            let v = f32::from(i16::from_le_bytes([bytes[0], bytes[1]]));
            if normalized {
                (v / 32767.0).max(-1.0)
            } else {
                v
            }
        }
        DataType::U16 => {
            let v = f32::from(u16::from_le_bytes([bytes[0], bytes[1]]));
            if normalized {
                v / 65535.0
            } else {
                v
            }
        }
    }
}

fn decode_u32(bytes: &[u8], ty: DataType) -> u32 {
    match ty {
        DataType::U8 => u32::from(bytes[0]),
        DataType::U16 => u32::from(u16::from_le_bytes([bytes[0], bytes[1]])),
        DataType::U32 => u32::from_le_bytes([bytes[0], bytes[1], bytes[2], bytes[3]]),
        DataType::I8 => bytes[0] as i8 as u32,
        DataType::I16 => i16::from_le_bytes([bytes[0], bytes[1]]) as u32,
        DataType::F32 => f32::from_le_bytes([bytes[0], bytes[1], bytes[2], bytes[3]]) as u32,
    }
}

// ---------------------------------------------------------------------------------------
// The importer

struct Importer<'a> {
    doc: &'a gltf::Document,
    blob: Option<&'a [u8]>,
    base_dir: Option<&'a Path>,
    /// Buffers read so far, truncated to their declared `byteLength`.
    buffers: HashMap<usize, Cow<'a, [u8]>>,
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

    fn load_buffer(&self, index: usize) -> Result<Cow<'a, [u8]>, ImportError> {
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
            gltf::buffer::Source::Bin => {
                if index != 0 {
                    return Err(ImportError::Buffer {
                        buffer: index,
                        reason: "only buffer 0 may refer to the GLB BIN chunk".into(),
                    });
                }
                let blob = self.blob.ok_or_else(|| ImportError::Buffer {
                    buffer: index,
                    reason: "no uri and no GLB BIN chunk".into(),
                })?;
                Cow::Borrowed(blob)
            }
            gltf::buffer::Source::Uri(uri) => {
                let pointer = format!("/buffers/{index}");
                match resolve_uri(uri, self.base_dir, &pointer)? {
                    UriData::Embedded(bytes) => Cow::Owned(bytes),
                    UriData::File(path) => Cow::Owned(read_file(&path, Some(declared as u64))?),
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
        let end = start + view.length() as u64;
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
                "component type {ty:?}{} but {} is required",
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
                let bytes = self.view_bytes(&view)?;
                if offset % cs != 0 || (view.stride().is_some() && stride % cs != 0) {
                    return Err(bad(format!(
                        "byteOffset {offset} or byteStride {stride} not a multiple of the component size {cs}"
                    )));
                }
                if count > 0 {
                    let end =
                        (offset as u64) + (stride as u64) * (count as u64 - 1) + layout.size as u64;
                    if end > bytes.len() as u64 {
                        return Err(ImportError::AccessorOutOfBounds {
                            accessor: index,
                            part: "data",
                            end,
                            len: bytes.len() as u64,
                        });
                    }
                }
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
            let iend = ioffset as u64 + (isz * sparse_count) as u64;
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
            let vend = voffset as u64 + (layout.size * sparse_count) as u64;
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
        let positions = match p.get(&Semantic::Positions) {
            Some(a) => self.read_vec3(&a, "POSITION")?,
            None => Vec::new(),
        };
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
            if let Some(info) = pbr.base_color_texture() {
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
            let target = ch.target();
            let file_node = target.node().index();
            let node = rig_of[file_node];
            let interpolation = match sampler.interpolation() {
                gltf::animation::Interpolation::Step => Interpolation::Step,
                gltf::animation::Interpolation::Linear => Interpolation::Linear,
                gltf::animation::Interpolation::CubicSpline => Interpolation::CubicSpline,
            };
            if !times_of.contains_key(&s) {
                let (times, _) = self.read_f32(
                    &input,
                    "animation input",
                    &[Dimensions::Scalar],
                    Allowed::Float,
                )?;
                check_times(&times)
                    .map_err(|r| err(format!("channels/{c}/sampler"), format!("input: {r}")))?;
                times_of.insert(s, times);
            }
            let times = times_of[&s].clone();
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
    use super::*;

    #[test]
    fn base64_round_values() {
        assert_eq!(decode_base64("AAECAw==").unwrap(), vec![0, 1, 2, 3]);
        assert_eq!(decode_base64("AAEC").unwrap(), vec![0, 1, 2]);
        assert_eq!(decode_base64("AAE").unwrap(), vec![0, 1]);
        assert!(decode_base64("A").is_none(), "one sextet encodes no byte");
        assert!(decode_base64("AA*A").is_none());
    }

    #[test]
    fn pointer_from_gltf_path() {
        assert_eq!(
            json_pointer("meshes[0].primitives[1].indices"),
            "/meshes/0/primitives/1/indices"
        );
        assert_eq!(
            json_pointer("extensionsRequired[2]"),
            "/extensionsRequired/2"
        );
        assert_eq!(json_pointer("asset"), "/asset");
    }

    #[test]
    fn normalised_integers_follow_the_specification() {
        assert_eq!(decode_f32(&[0x81], DataType::I8, true), -1.0);
        assert_eq!(
            decode_f32(&[0x80], DataType::I8, true),
            -1.0,
            "−128 clamps to −1"
        );
        assert_eq!(decode_f32(&[127], DataType::I8, true), 1.0);
        assert_eq!(decode_f32(&[255], DataType::U8, true), 1.0);
        assert_eq!(decode_f32(&[0xff, 0xff], DataType::U16, true), 1.0);
        assert_eq!(decode_f32(&[0x01, 0x80], DataType::I16, true), -1.0);
        assert_eq!(decode_f32(&[7], DataType::U8, false), 7.0);
    }

    #[test]
    fn matrix_columns_are_padded_for_small_components() {
        let l = element_layout(Dimensions::Mat3, DataType::U8);
        assert_eq!(l.size, 12);
        assert_eq!(l.offsets, vec![0, 1, 2, 4, 5, 6, 8, 9, 10]);
        let l = element_layout(Dimensions::Vec3, DataType::F32);
        assert_eq!((l.size, l.offsets.len()), (12, 3));
    }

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

    #[test]
    fn glb_lengths_are_checked() {
        let mut glb = b"glTF".to_vec();
        glb.extend_from_slice(&2u32.to_le_bytes());
        glb.extend_from_slice(&8u32.to_le_bytes());
        assert!(matches!(split_glb(&glb), Err(ImportError::Glb { .. })));
        let mut glb = b"glTF".to_vec();
        glb.extend_from_slice(&2u32.to_le_bytes());
        glb.extend_from_slice(&24u32.to_le_bytes());
        glb.extend_from_slice(&1000u32.to_le_bytes());
        glb.extend_from_slice(&CHUNK_JSON.to_le_bytes());
        glb.extend_from_slice(b"{}  ");
        assert!(matches!(split_glb(&glb), Err(ImportError::Glb { .. })));
    }
}
