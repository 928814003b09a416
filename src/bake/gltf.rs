//! Writes a baked clip into a copy of its source document, at the JSON level: the source
//! JSON is parsed as a plain `serde_json::Value`, accessors, buffer views and one animation
//! are appended (optionally in place of the animations it was baked from), and the new
//! binary data goes after the GLB binary chunk or into a new buffer. Every other object,
//! extension and extra is carried over as parsed.
//!
//! ```text
//!  GLB source (buffer 0 in the BIN chunk) ──▶ .glb: BIN = old bytes ‖ pad ‖ baked
//!                                          └▶ .gltf: buffer 0 written to BIN_URI, same bytes
//!  glTF source (external buffers)        ──▶ .glb: a new buffer 0 in the BIN chunk (the
//!                                                  others renumbered by one)
//!                                          └▶ .gltf: a new last buffer at BIN_URI
//! ```

use serde_json::{json, Map, Value};

use super::{BakeError, BakedClip};
use crate::import::glb;
use crate::scene::{Property, Rig};

/// The container of the output.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum BakeTarget {
    /// One GLB file.
    Glb,
    /// JSON, with the baked binary data in a file named by `bin_uri` (a relative URI, next
    /// to the JSON).
    Gltf {
        /// The URI the document gives the binary file.
        bin_uri: String,
    },
}

/// The bytes of a baked output.
#[derive(Clone, Debug, PartialEq)]
pub struct BakedFile {
    /// The GLB, or the glTF JSON.
    pub document: Vec<u8>,
    /// For [`BakeTarget::Gltf`]: the binary file to write at its `bin_uri`.
    pub bin: Option<Vec<u8>>,
    /// Relative URIs of external files (buffers, images) the document still refers to, as
    /// written in it: they must sit next to the output as they sat next to the source.
    pub external_uris: Vec<String>,
}

const FLOAT: u32 = 5126;

fn source_error(reason: impl Into<String>) -> BakeError {
    BakeError::Source {
        reason: reason.into(),
    }
}

/// The baked binary data and where it will sit: in buffer `buffer`, from byte `base`.
struct Blob {
    data: Vec<u8>,
    buffer: usize,
    base: usize,
}

impl Blob {
    /// Appends `floats` (4-byte aligned, as floats always are), a buffer view over them and
    /// an accessor of `count` elements of `kind`; returns the accessor index.
    fn push(
        &mut self,
        doc: &mut Map<String, Value>,
        floats: &[f32],
        kind: &str,
        count: usize,
        min_max: bool,
    ) -> usize {
        let offset = self.data.len();
        for f in floats {
            self.data.extend(f.to_le_bytes());
        }
        let views = array(doc, "bufferViews");
        views.push(json!({
            "buffer": self.buffer,
            "byteOffset": self.base + offset,
            "byteLength": floats.len() * 4,
        }));
        let view = views.len() - 1;
        let mut accessor = json!({
            "bufferView": view,
            "componentType": FLOAT,
            "count": count,
            "type": kind,
        });
        if min_max {
            // Input accessors (times) are scalars; their min and max are required. The f32
            // values widen exactly, so the bounds equal the stored numbers.
            let min = floats.iter().copied().fold(f32::INFINITY, f32::min);
            let max = floats.iter().copied().fold(f32::NEG_INFINITY, f32::max);
            accessor["min"] = json!([f64::from(min)]);
            accessor["max"] = json!([f64::from(max)]);
        }
        let accessors = array(doc, "accessors");
        accessors.push(accessor);
        accessors.len() - 1
    }
}

/// `doc[key]` as an array, created when missing.
fn array<'d>(doc: &'d mut Map<String, Value>, key: &str) -> &'d mut Vec<Value> {
    let slot = doc
        .entry(key.to_owned())
        .or_insert_with(|| Value::Array(Vec::new()));
    if !slot.is_array() {
        *slot = Value::Array(Vec::new());
    }
    slot.as_array_mut().expect("just made an array")
}

fn path_name(p: Property) -> &'static str {
    match p {
        Property::Translation => "translation",
        Property::Rotation => "rotation",
        Property::Scale => "scale",
        Property::Weights => "weights",
    }
}

/// The baked document: `source` (GLB or glTF JSON bytes) with `clip` added as an animation
/// called `name`, written for `target`. `replace` lists animations (file indices) to
/// remove; the new animation takes the place of the first of them.
///
/// # Errors
/// [`BakeError::Source`] when the source is not a GLB or a JSON object, or `replace` names
/// an animation it does not have; [`BakeError::NothingMoves`] for a clip without tracks;
/// [`BakeError::MatrixNode`] when a track targets a node
/// whose matrix has shear; [`BakeError::TooLarge`] for a GLB over 4 GiB.
pub fn write_baked(
    source: &[u8],
    rig: &Rig,
    clip: &BakedClip,
    name: &str,
    replace: &[usize],
    target: &BakeTarget,
) -> Result<BakedFile, BakeError> {
    if clip.tracks.is_empty() {
        return Err(BakeError::NothingMoves);
    }
    let is_glb = source.starts_with(&glb::MAGIC.to_le_bytes());
    let (json_bytes, bin_chunk) = if is_glb {
        glb::split(source).map_err(|e| source_error(e.to_string()))?
    } else {
        (source, None)
    };
    let mut root: Value =
        serde_json::from_slice(json_bytes).map_err(|e| source_error(format!("JSON: {e}")))?;
    let doc = root
        .as_object_mut()
        .ok_or_else(|| source_error("the JSON is not an object"))?;

    // Buffer 0 of a GLB source lives in the BIN chunk (it has no uri).
    let buffers_len = doc
        .get("buffers")
        .and_then(Value::as_array)
        .map_or(0, Vec::len);
    let glb_buffer = is_glb
        && doc
            .get("buffers")
            .and_then(|b| b.get(0))
            .is_some_and(|b| b.get("uri").is_none());
    let mut old_bin: Vec<u8> = Vec::new();
    if glb_buffer {
        let declared = doc["buffers"][0]["byteLength"].as_u64().unwrap_or(0) as usize;
        let chunk = bin_chunk.unwrap_or(&[]);
        if chunk.len() < declared {
            return Err(source_error(format!(
                "buffer 0 declares {declared} bytes, the BIN chunk has {}",
                chunk.len()
            )));
        }
        old_bin = chunk[..declared].to_vec();
        old_bin.resize(declared.next_multiple_of(4), 0);
    }
    // Where the baked bytes go: buffer index and the offset they start at.
    let (buffer, base) = match (target, glb_buffer) {
        (_, true) => (0, old_bin.len()),
        (BakeTarget::Glb, false) => {
            // A new buffer 0 for the BIN chunk: every buffer view moves up by one.
            for view in array(doc, "bufferViews").iter_mut() {
                if let Some(b) = view.get("buffer").and_then(Value::as_u64) {
                    view["buffer"] = json!(b + 1);
                }
            }
            array(doc, "buffers").insert(0, json!({ "byteLength": 0 }));
            (0, 0)
        }
        (BakeTarget::Gltf { bin_uri }, false) => {
            array(doc, "buffers").push(json!({ "uri": bin_uri, "byteLength": 0 }));
            (buffers_len, 0)
        }
    };

    // Accessors, buffer views, and the animation.
    let mut blob = Blob {
        data: Vec::new(),
        buffer,
        base,
    };
    let mut inputs: Vec<(Vec<usize>, usize)> = Vec::new();
    let mut samplers = Vec::new();
    let mut channels = Vec::new();
    let mut matrix_nodes = Vec::new();
    for track in &clip.tracks {
        let input = match inputs.iter().find(|(k, _)| *k == track.keys) {
            Some(&(_, a)) => a,
            None => {
                let times: Vec<f32> = track.keys.iter().map(|&k| clip.times[k]).collect();
                let a = blob.push(doc, &times, "SCALAR", times.len(), true);
                inputs.push((track.keys.clone(), a));
                a
            }
        };
        let values: Vec<f32> = track
            .keys
            .iter()
            .flat_map(|&k| track.value(k).iter().copied())
            .collect();
        let (kind, count) = match track.property {
            Property::Translation | Property::Scale => ("VEC3", track.keys.len()),
            Property::Rotation => ("VEC4", track.keys.len()),
            Property::Weights => ("SCALAR", values.len()),
        };
        let output = blob.push(doc, &values, kind, count, false);
        let interpolation = if track.is_constant() {
            "STEP"
        } else {
            "LINEAR"
        };
        samplers.push(json!({ "input": input, "output": output, "interpolation": interpolation }));
        let node = rig.nodes[track.node].gltf_index;
        channels.push(json!({
            "sampler": samplers.len() - 1,
            "target": { "node": node, "path": path_name(track.property) },
        }));
        if track.property != Property::Weights {
            matrix_nodes.push(track.node);
        }
    }
    // Animated nodes must not carry a matrix: write the (exact) TRS instead.
    for node in matrix_nodes {
        let data_node = &rig.nodes[node];
        let gltf = data_node.gltf_index;
        let Some(obj) = doc
            .get_mut("nodes")
            .and_then(|n| n.get_mut(gltf))
            .and_then(Value::as_object_mut)
        else {
            continue;
        };
        if obj.remove("matrix").is_some() {
            if data_node.rest_matrix.is_some() {
                return Err(BakeError::MatrixNode { node: gltf });
            }
            let r = data_node.rest;
            let f = |v: &[f32]| v.iter().map(|&x| f64::from(x)).collect::<Vec<_>>();
            obj.insert("translation".into(), json!(f(&r.translation.to_array())));
            obj.insert("rotation".into(), json!(f(&r.rotation.to_array())));
            obj.insert("scale".into(), json!(f(&r.scale.to_array())));
        }
    }
    let mut animation = json!({ "channels": channels, "samplers": samplers });
    if !name.is_empty() {
        animation["name"] = json!(name);
    }
    let animations = array(doc, "animations");
    let mut remove: Vec<usize> = replace.to_vec();
    remove.sort_unstable();
    remove.dedup();
    if let Some(&bad) = remove.iter().find(|&&a| a >= animations.len()) {
        return Err(source_error(format!(
            "no animation {bad} to replace ({} animations)",
            animations.len()
        )));
    }
    for &a in remove.iter().rev() {
        animations.remove(a);
    }
    let at = remove.first().copied().unwrap_or(animations.len());
    animations.insert(at, animation);

    // The binary data and the buffer's length.
    let mut bin = old_bin;
    bin.extend_from_slice(&blob.data);
    array(doc, "buffers")[buffer]["byteLength"] = json!(bin.len());
    if let (BakeTarget::Gltf { bin_uri }, true) = (target, glb_buffer) {
        array(doc, "buffers")[0]["uri"] = json!(bin_uri);
    }

    let own_uri = match target {
        BakeTarget::Gltf { bin_uri } => Some(bin_uri.as_str()),
        BakeTarget::Glb => None,
    };
    let mut external_uris = Vec::new();
    for key in ["buffers", "images"] {
        for item in doc.get(key).and_then(Value::as_array).into_iter().flatten() {
            if let Some(uri) = item.get("uri").and_then(Value::as_str) {
                if !uri.starts_with("data:") && Some(uri) != own_uri {
                    external_uris.push(uri.to_owned());
                }
            }
        }
    }

    Ok(match target {
        BakeTarget::Glb => {
            let json = serde_json::to_vec(&root).map_err(|e| source_error(e.to_string()))?;
            let document =
                glb::assemble(&json, Some(&bin)).map_err(|bytes| BakeError::TooLarge { bytes })?;
            BakedFile {
                document,
                bin: None,
                external_uris,
            }
        }
        BakeTarget::Gltf { .. } => BakedFile {
            document: serde_json::to_vec_pretty(&root).map_err(|e| source_error(e.to_string()))?,
            bin: Some(bin),
            external_uris,
        },
    })
}
