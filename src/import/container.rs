//! The GLB container, JSON preparation and validation, and URIs (data URIs and files).

use std::io::Read;
use std::path::{Path, PathBuf};

use super::{ImportError, ImportWarning, MAX_FILE_BYTES};

pub(super) const GLB_HEADER: usize = 12;
pub(super) const CHUNK_JSON: u32 = 0x4E4F_534A;
pub(super) const CHUNK_BIN: u32 = 0x004E_4942;

pub(super) fn le_u32(bytes: &[u8], at: usize) -> Option<u32> {
    let b = bytes.get(at..at.checked_add(4)?)?;
    Some(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
}

/// Splits a GLB into its JSON chunk and optional BIN chunk, checking every length against
/// the bytes actually present.
pub(super) fn split_glb(bytes: &[u8]) -> Result<(&[u8], Option<&[u8]>), ImportError> {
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

/// Runs the `gltf` crate's validation, ignoring what the specification allows and this
/// importer handles itself: accessors without a buffer view (zeros, maybe sparse),
/// primitives without `POSITION`, textures without a core `source`.
///
/// An accessor whose `type` or `componentType` is not in the specification's list is only
/// an error when something reads it; those accessors are returned.
pub(super) fn validate(root: &gltf::json::Root) -> Result<Vec<usize>, ImportError> {
    use gltf::json::validation::{Error as V, Validate};
    let mut errors: Vec<(String, V)> = Vec::new();
    root.validate(root, gltf::json::Path::new, &mut |path, error| {
        errors.push((json_pointer(&path().0), error));
    });
    let mut unreadable = Vec::new();
    errors.retain(|(pointer, error)| {
        let parts: Vec<&str> = pointer.split('/').collect();
        let tolerated = match (error, parts.as_slice()) {
            (
                V::Missing,
                ["", "accessors", _, "bufferView"]
                | ["", "meshes", _, "primitives", _, "attributes", "POSITION"]
                | ["", "textures", _, "source"],
            ) => true,
            (V::Invalid, ["", "accessors", index, "type" | "componentType"]) => {
                unreadable.extend(index.parse::<usize>().ok());
                true
            }
            _ => false,
        };
        !tolerated
    });
    let more = errors.len().saturating_sub(1);
    let Some((pointer, kind)) = errors.into_iter().next() else {
        return Ok(unreadable);
    };
    if kind == V::Unsupported {
        if let Some(index) = pointer
            .strip_prefix("/extensionsRequired/")
            .and_then(|s| s.parse::<usize>().ok())
        {
            return Err(ImportError::UnsupportedExtension {
                name: root
                    .extensions_required
                    .get(index)
                    .cloned()
                    .unwrap_or_default(),
                index,
            });
        }
    }
    let reason = match kind {
        V::IndexOutOfBounds => "index out of bounds",
        V::Invalid => "invalid value",
        V::Missing => "missing required value",
        V::Oversize => "size or offset too large",
        V::Unsupported => "unsupported",
    };
    Err(ImportError::Validation {
        pointer,
        reason: reason.into(),
        more,
    })
}

/// Objects the JSON pass found that the `gltf` crate must not be asked about.
pub(super) struct Prepared {
    /// Textures without a core `source` (extension-only images): treated as untextured.
    pub(super) sourceless_textures: Vec<usize>,
    /// Images with neither `uri` nor `bufferView`, or a `bufferView` without `mimeType`.
    pub(super) malformed_images: Vec<usize>,
}

/// Prepares the raw JSON for the `gltf` crate, whose schema is stricter than the
/// specification in a few places, and checks what its validation would index unchecked.
/// Returns what the importer must steer around (see [`Prepared`]).
///
/// - integral numbers written as floats (`1.0`) become integers (JSON does not distinguish);
/// - `extras` are dropped (any JSON value is allowed there; rigblend does not use them);
/// - a scene without `nodes` gets an empty list;
/// - channels without a target node (`KHR_animation_pointer`) are dropped with a warning;
/// - a primitive's `POSITION` must name an existing accessor.
pub(super) fn prepare_json(
    value: &mut serde_json::Value,
    warnings: &mut Vec<ImportWarning>,
) -> Result<Prepared, ImportError> {
    use serde_json::Value;
    fn normalise(v: &mut Value) {
        match v {
            Value::Number(n) => {
                if let Some(f) = n.as_f64().filter(|_| !n.is_i64() && !n.is_u64()) {
                    if f.fract() == 0.0 && f.abs() < 9.0e15 {
                        *v = if f < 0.0 {
                            Value::from(f as i64)
                        } else {
                            Value::from(f as u64)
                        };
                    }
                }
            }
            Value::Array(a) => a.iter_mut().for_each(normalise),
            Value::Object(o) => {
                o.remove("extras");
                o.values_mut().for_each(normalise);
            }
            _ => {}
        }
    }
    normalise(value);
    let Some(root) = value.as_object_mut() else {
        return Err(ImportError::Json {
            reason: "top level is not an object".into(),
        });
    };
    if let Some(Value::Array(scenes)) = root.get_mut("scenes") {
        for scene in scenes.iter_mut().filter_map(Value::as_object_mut) {
            scene
                .entry("nodes")
                .or_insert_with(|| Value::Array(Vec::new()));
        }
    }
    let node_count = root
        .get("nodes")
        .and_then(Value::as_array)
        .map_or(0, Vec::len);
    if let Some(Value::Array(animations)) = root.get_mut("animations") {
        for (a, animation) in animations.iter_mut().enumerate() {
            let sampler_count = animation
                .get("samplers")
                .and_then(Value::as_array)
                .map_or(0, Vec::len);
            if let Some(Value::Array(channels)) = animation.get("channels") {
                for (c, channel) in channels.iter().enumerate() {
                    let node = channel.get("target").and_then(|t| t.get("node"));
                    let checks = [
                        ("target/node", node, node_count),
                        ("sampler", channel.get("sampler"), sampler_count),
                    ];
                    // gltf-json 1.4 does not validate channel targets: check the path
                    // here, or the crate would panic on an unknown one.
                    let path = channel.get("target").and_then(|t| t.get("path"));
                    let known = path.and_then(Value::as_str).is_some_and(|p| {
                        matches!(p, "translation" | "rotation" | "scale" | "weights")
                    });
                    if node.is_some() && !known {
                        return Err(ImportError::Validation {
                            pointer: format!("/animations/{a}/channels/{c}/target/path"),
                            reason: "invalid value".into(),
                            more: 0,
                        });
                    }
                    for (field, index, len) in checks {
                        if index.is_some_and(|i| i.as_u64().is_none_or(|i| i as usize >= len)) {
                            return Err(ImportError::Validation {
                                pointer: format!("/animations/{a}/channels/{c}/{field}"),
                                reason: "index out of bounds".into(),
                                more: 0,
                            });
                        }
                    }
                }
            }
            if let Some(Value::Array(channels)) = animation.get_mut("channels") {
                let before = channels.len();
                channels.retain(|c| c.get("target").is_none_or(|t| t.get("node").is_some()));
                if channels.len() < before {
                    warnings.push(ImportWarning::ChannelsSkipped {
                        animation: a,
                        count: before - channels.len(),
                    });
                }
            }
        }
    }
    let accessor_count = root
        .get("accessors")
        .and_then(Value::as_array)
        .map_or(0, Vec::len);
    if let Some(Value::Array(meshes)) = root.get("meshes") {
        for (m, mesh) in meshes.iter().enumerate() {
            let Some(Value::Array(primitives)) = mesh.get("primitives") else {
                continue;
            };
            for (p, primitive) in primitives.iter().enumerate() {
                let Some(position) = primitive.get("attributes").and_then(|a| a.get("POSITION"))
                else {
                    continue;
                };
                if position
                    .as_u64()
                    .is_none_or(|i| i as usize >= accessor_count)
                {
                    return Err(ImportError::Validation {
                        pointer: format!("/meshes/{m}/primitives/{p}/attributes/POSITION"),
                        reason: "index out of bounds".into(),
                        more: 0,
                    });
                }
            }
        }
    }
    let image_count = root
        .get("images")
        .and_then(Value::as_array)
        .map_or(0, Vec::len);
    let mut sourceless = Vec::new();
    if let Some(Value::Array(textures)) = root.get("textures") {
        for (t, texture) in textures.iter().enumerate() {
            match texture.get("source") {
                None => sourceless.push(t),
                // gltf-json reads u32::MAX as "no source" and would skip its check.
                Some(s) if s.as_u64().is_none_or(|i| i as usize >= image_count) => {
                    return Err(ImportError::Validation {
                        pointer: format!("/textures/{t}/source"),
                        reason: "index out of bounds".into(),
                        more: 0,
                    });
                }
                Some(_) => {}
            }
        }
    }
    // gltf 1.4 unwraps these when asked for an image's source; such images are dropped
    // like undecodable ones.
    let mut malformed_images = Vec::new();
    if let Some(Value::Array(images)) = root.get("images") {
        for (i, image) in images.iter().enumerate() {
            let usable = match (image.get("bufferView"), image.get("uri")) {
                (Some(_), _) => image.get("mimeType").is_some(),
                (None, uri) => uri.is_some(),
            };
            if !usable {
                malformed_images.push(i);
            }
        }
    }
    Ok(Prepared {
        sourceless_textures: sourceless,
        malformed_images,
    })
}

/// Turns the `gltf` crate's path (`meshes[0].primitives[1].indices`) into a JSON pointer.
pub(super) fn json_pointer(path: &str) -> String {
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
pub(super) fn read_file(path: &Path, limit: Option<u64>) -> Result<Vec<u8>, ImportError> {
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

pub(super) fn short_uri(uri: &str) -> String {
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
pub(super) fn decode_base64(text: &str) -> Option<Vec<u8>> {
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
pub(super) fn percent_decode(uri: &str) -> Option<String> {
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
pub(super) enum UriData {
    /// Bytes decoded from a data URI.
    Embedded(Vec<u8>),
    /// A file relative to the base directory.
    File(PathBuf),
}

pub(super) fn resolve_uri(
    uri: &str,
    base_dir: Option<&Path>,
    pointer: &str,
) -> Result<UriData, ImportError> {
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
