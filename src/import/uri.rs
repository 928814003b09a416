//! URIs: data URIs and files next to the model.

use std::io::Read;
use std::path::{Path, PathBuf};

use super::{ImportError, MAX_FILE_BYTES};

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
}
