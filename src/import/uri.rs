//! URIs: data URIs and files next to the model.

use std::io::Read;
use std::path::{Component, Path, PathBuf};

use super::{ImportError, MAX_FILE_BYTES};

/// Reads a whole regular file, at most `limit` bytes (or [`MAX_FILE_BYTES`]).
///
/// The file's metadata is checked before it is opened: a FIFO, a device, a socket or a
/// directory is refused without being opened (opening a FIFO for reading blocks until a
/// writer appears; `/dev/zero` never ends), and a file over the limit is refused before
/// any byte is read. The opened file is checked again, so a swap between the two checks
/// cannot slip a special file in.
pub(super) fn read_file(path: &Path, limit: Option<u64>) -> Result<Vec<u8>, ImportError> {
    let io = |source| ImportError::Io {
        path: path.to_path_buf(),
        source,
    };
    let limit = limit.unwrap_or(MAX_FILE_BYTES).min(MAX_FILE_BYTES);
    let check = |meta: &std::fs::Metadata| -> Result<u64, ImportError> {
        if !meta.is_file() {
            return Err(io(std::io::Error::other(format!(
                "not a regular file ({})",
                file_kind(meta)
            ))));
        }
        if meta.len() > MAX_FILE_BYTES {
            return Err(io(std::io::Error::other(format!(
                "file of {} bytes exceeds the {MAX_FILE_BYTES}-byte limit",
                meta.len()
            ))));
        }
        Ok(meta.len())
    };
    check(&std::fs::metadata(path).map_err(io)?)?;
    let file = std::fs::File::open(path).map_err(io)?;
    let len = check(&file.metadata().map_err(io)?)?;
    let mut bytes = Vec::new();
    bytes
        .try_reserve_exact(len.min(limit) as usize)
        .map_err(|_| {
            io(std::io::Error::other(format!(
                "cannot allocate {len} bytes"
            )))
        })?;
    file.take(limit).read_to_end(&mut bytes).map_err(io)?;
    Ok(bytes)
}

/// What kind of non-regular file `meta` describes, for error messages.
fn file_kind(meta: &std::fs::Metadata) -> &'static str {
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        let t = meta.file_type();
        if t.is_fifo() {
            return "a FIFO";
        }
        if t.is_char_device() || t.is_block_device() {
            return "a device";
        }
        if t.is_socket() {
            return "a socket";
        }
    }
    if meta.is_dir() {
        "a directory"
    } else {
        "not a plain file"
    }
}

/// The file a relative URI names, confined to the model's folder `base` unless
/// `allow_outside`: the path may not contain `..`, and once symbolic links are resolved
/// (canonicalised) it must still lie inside `base` canonicalised, so neither `../` nor a
/// link pointing away can reach other files. A file that does not exist is an
/// [`ImportError::Io`] naming it.
pub(super) fn confine(
    base: &Path,
    relative: &str,
    allow_outside: bool,
    err: &dyn Fn(&str) -> ImportError,
) -> Result<PathBuf, ImportError> {
    let rel = Path::new(relative);
    if !allow_outside
        && rel
            .components()
            .any(|c| !matches!(c, Component::Normal(_) | Component::CurDir))
    {
        return Err(err(
            "leaves the model's folder (`..` or an absolute path; --allow-outside-paths permits it)",
        ));
    }
    let joined = base.join(rel);
    if allow_outside {
        return Ok(joined);
    }
    let io = |path: &Path| {
        let path = path.to_path_buf();
        move |source| ImportError::Io { path, source }
    };
    let root = base.canonicalize().map_err(io(base))?;
    let real = joined.canonicalize().map_err(io(&joined))?;
    if !real.starts_with(&root) {
        return Err(err(&format!(
            "a symbolic link leads outside the model's folder, to {} (--allow-outside-paths permits it)",
            real.display()
        )));
    }
    Ok(real)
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
    allow_outside: bool,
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
    if !allow_outside && (uri.starts_with('/') || uri.starts_with('\\')) {
        return Err(err("absolute paths are not relative URIs"));
    }
    let base = base_dir.ok_or_else(|| err("external file but no base directory was given"))?;
    let decoded = percent_decode(uri).ok_or_else(|| err("malformed percent-encoding"))?;
    let decoded = decoded.split(['?', '#']).next().unwrap_or_default();
    if decoded.is_empty() {
        return Err(err("empty path"));
    }
    // A backslash is a path separator on Windows; treat it as one everywhere so `..\\`
    // cannot pass for a file name.
    let decoded = decoded.replace('\\', "/");
    if decoded.contains('\0') {
        return Err(err("NUL in the path"));
    }
    Ok(UriData::File(confine(base, &decoded, allow_outside, &err)?))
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
