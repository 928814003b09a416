//! glTF import: the only module that touches the `gltf` crate.
//!
//! The importer is split by glTF object: `glb.rs` (the container, read and written here),
//! `json.rs` (preparation and validation), `uri.rs` (data URIs and files), `importer.rs`
//! (buffers and bounds-checked accessor reads, and the build order), `nodes.rs`,
//! `meshes.rs` (primitives and influences), `skins.rs`, `materials.rs` (and images) and
//! `animations.rs`; `support.rs` says what is implemented and warns about the rest;
//! `error.rs` holds [`ImportError`] and [`ImportWarning`].
//!
//! [`load`] and [`load_slice`] turn a `.glb` or `.gltf` file (external `.bin`/image files or
//! data URIs) into a plain [`Rig`]. The `gltf` crate deserialises and validates the JSON
//! (index references, enum values); required extensions are checked here against
//! [`SUPPORTED_EXTENSIONS`] (a file requiring another is rejected, one using another gets a
//! warning, see `support.rs`); everything that touches bytes is done here, because a declared size in the JSON must never turn into an allocation or a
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
//! What a file may cost and reach is set by [`LoadOptions`]:
//! - [`LoadLimits`] budgets decoded image pixels (per image and in total), vertices and
//!   triangles after instancing, nodes, keyframes and morph targets. Each is checked from
//!   sizes known before decoding, before the memory it guards is reserved, and an
//!   exceedance is an [`ImportError::Limit`] naming the budget, the value and the CLI flag
//!   that raises it. The frame-time budget lives with the renderer
//!   ([`RenderLimits`](crate::raster::RenderLimits)).
//! - External files are confined to the model's folder: a URI that is absolute, climbs out
//!   with `..` or leads out through a symbolic link is an error unless
//!   [`LoadOptions::allow_outside_paths`] is set; only regular files are opened (a FIFO, a
//!   device or a directory is refused before reading), and a buffer is read up to its
//!   declared `byteLength`.
//!
//! Choices worth knowing:
//! - Never silent: an unsupported extension, an undrawn primitive mode (points, lines), a
//!   material feature that is not rendered, a camera no node carries and a dropped image are
//!   each an [`ImportWarning`].
//! - `EXT_mesh_gpu_instancing`: each instance of an unskinned mesh becomes a child node of
//!   the instancing node (rest transform = the instance's TRS, name `<node>#<k>`, appended
//!   after the file's nodes with the instancing node's file index); a node whose mesh is
//!   skinned keeps its mesh and the instance matrices ([`crate::scene::Node::gpu_instances`]),
//!   and each copy is the skinned result moved by its instance transform in the node's
//!   frame ([`crate::scene::Instance`]).
//! - `KHR_mesh_quantization`: when the file uses it, positions and texture coordinates may
//!   be any 8/16-bit integer (normalised or not), morph position deltas signed ones, normals
//!   and normal deltas normalised signed ones.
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

// The child modules below are parts of one importer: they share these imports through
// `use super::*`.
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
    MinFilter, MorphTarget, Node, Primitive, Property, Rig, Scene, Skin, TextureRef, Topology, Trs,
    UvTransform, Wrap,
};

mod accessor;
mod animations;
mod error;
pub(crate) mod glb;
mod importer;
mod json;
mod limits;
mod materials;
mod meshes;
mod nodes;
mod skins;
mod support;
mod tangents;
mod uri;

use accessor::{
    component_name, component_size, decode_f32, decode_u32, dimension_name, element_layout, Allowed,
};
pub use error::{ImportError, ImportWarning, MaterialFeature};
use json::{prepare_json, validate, Prepared};
use limits::check_limit;
pub use limits::{Limit, LoadLimits, LoadOptions};
use meshes::check_joint_ranges;
use nodes::{camera, node_order, node_transform};
use skins::check_skin_scenes;
pub use support::{is_supported_extension, SUPPORTED_EXTENSIONS};
use uri::{read_file, resolve_uri, UriData};

/// Largest accepted image width or height in pixels.
pub const MAX_IMAGE_SIDE: u32 = 16384;

/// Most numbers an accessor without a buffer view (all zeros, possibly sparse) may expand to.
/// Such accessors take no room in the file, so their size needs its own bound.
pub const MAX_ZERO_FILLED_COMPONENTS: usize = 1 << 24;

/// Decoded numbers allowed per byte of input (the model file plus external buffers), on top
/// of [`MAX_ZERO_FILLED_COMPONENTS`]. Accessors may alias the same bytes; this bounds the
/// memory a small file can make the importer use. Real files need 1 to 3.
pub const DECODED_NUMBERS_PER_INPUT_BYTE: usize = 16;

/// Most bytes read from an external image file (larger files are cut there, and fail to
/// decode).
pub const MAX_IMAGE_FILE_BYTES: u64 = 1 << 28;

/// Largest accepted file (model, external buffer or image) in bytes.
pub const MAX_FILE_BYTES: u64 = 1 << 31;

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
    load_with_options(path, &LoadOptions::default())
}

/// Like [`load_with_warnings`], under `options` (budgets, file access). External files are
/// confined to the model's folder unless [`LoadOptions::allow_outside_paths`].
///
/// # Errors
/// As [`load`], and [`ImportError::Limit`] when a budget is exceeded.
pub fn load_with_options(
    path: &Path,
    options: &LoadOptions,
) -> Result<(Rig, Vec<ImportWarning>), ImportError> {
    let bytes = read_file(path, None)?;
    let base_dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    load_slice_with_options(&bytes, Some(base_dir), options)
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
    load_slice_with_options(bytes, base_dir, &LoadOptions::default())
}

/// Like [`load_slice_with_warnings`], under `options`.
///
/// # Errors
/// As [`load_with_options`].
pub fn load_slice_with_options(
    bytes: &[u8],
    base_dir: Option<&Path>,
    options: &LoadOptions,
) -> Result<(Rig, Vec<ImportWarning>), ImportError> {
    let is_glb = bytes.starts_with(&glb::MAGIC.to_le_bytes());
    let (json, blob) = if is_glb {
        glb::split(bytes)?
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
        options: *options,
        image_pixels: 0,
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
    /// Budgets and file access.
    options: LoadOptions,
    /// Pixels of the images decoded so far (see [`LoadLimits::max_total_image_pixels`]).
    image_pixels: u64,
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

#[cfg(test)]
mod tests {
    use super::glb::{CHUNK_BIN, CHUNK_JSON};
    use super::meshes::triangulate;
    use super::*;
    use crate::scene::Topology;

    #[test]
    fn image_members_set_to_null_drop_the_image_instead_of_panicking() {
        // Found by tests/fuzz_structured.rs: `"bufferView": null` made gltf 1.4 unwrap.
        for image in [
            r#"{"bufferView": null, "mimeType": "image/png"}"#,
            r#"{"bufferView": 0, "mimeType": null}"#,
            r#"{"uri": null}"#,
        ] {
            let json = format!(
                r#"{{"asset": {{"version": "2.0"}},
                "buffers": [{{"byteLength": 4, "uri": "data:application/octet-stream;base64,AAAAAA=="}}],
                "bufferViews": [{{"buffer": 0, "byteLength": 4}}],
                "images": [{image}], "textures": [{{"source": 0}}],
                "materials": [{{"pbrMetallicRoughness": {{"baseColorTexture": {{"index": 0}}}}}}]}}"#
            );
            let (rig, warnings) = load_slice_with_warnings(json.as_bytes(), None)
                .unwrap_or_else(|e| panic!("{image}: {e}"));
            assert!(rig.images.is_empty() || rig.materials[0].base_color_texture.is_none());
            assert!(
                !warnings.is_empty(),
                "{image}: the dropped image is reported"
            );
        }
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
