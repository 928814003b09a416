//! The GLB container (glTF 2.0, section 4.4), read and written in one place: the importer
//! splits files with [`split`], the authoring writer (and anything else that writes GLB)
//! assembles them with [`assemble`].

use super::ImportError;

/// `glTF`, the magic number at the start of every GLB.
pub(crate) const MAGIC: u32 = 0x4654_6C67;
/// The container version this code reads and writes.
pub(crate) const VERSION: u32 = 2;
/// Bytes of the header (magic, version, length).
pub(crate) const HEADER: usize = 12;
/// Chunk type of the JSON chunk.
pub(crate) const CHUNK_JSON: u32 = 0x4E4F_534A;
/// Chunk type of the binary chunk.
pub(crate) const CHUNK_BIN: u32 = 0x004E_4942;

pub(crate) fn le_u32(bytes: &[u8], at: usize) -> Option<u32> {
    let b = bytes.get(at..at.checked_add(4)?)?;
    Some(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
}

/// Splits a GLB into its JSON chunk and optional BIN chunk, checking every length against
/// the bytes actually present.
pub(crate) fn split(bytes: &[u8]) -> Result<(&[u8], Option<&[u8]>), ImportError> {
    let glb = |reason: String| ImportError::Glb { reason };
    let (Some(version), Some(length)) = (le_u32(bytes, 4), le_u32(bytes, 8)) else {
        return Err(glb(format!("header truncated ({} bytes)", bytes.len())));
    };
    if version != VERSION {
        return Err(glb(format!("version {version}, expected {VERSION}")));
    }
    let length = length as usize;
    if length < HEADER || length > bytes.len() {
        return Err(glb(format!(
            "header length {length} but the file has {} bytes",
            bytes.len()
        )));
    }
    let data = &bytes[..length];
    let mut at = HEADER;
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

/// A GLB from a JSON document and an optional binary chunk: the JSON padded with spaces and
/// the binary chunk with zeros to 4-byte boundaries, as the specification requires.
/// `None` when the file would exceed the 4 GiB a GLB header can describe (with its size).
pub(crate) fn assemble(json: &[u8], bin: Option<&[u8]>) -> Result<Vec<u8>, usize> {
    let padded = |len: usize| len.next_multiple_of(4);
    let json_len = padded(json.len());
    let bin_len = bin.map(|b| padded(b.len()));
    let total = HEADER + 8 + json_len + bin_len.map_or(0, |b| 8 + b);
    let fits = |n: usize| u32::try_from(n).map_err(|_| total);
    let mut out = Vec::with_capacity(total);
    for word in [MAGIC, VERSION, fits(total)?, fits(json_len)?, CHUNK_JSON] {
        out.extend(word.to_le_bytes());
    }
    out.extend_from_slice(json);
    out.resize(HEADER + 8 + json_len, b' ');
    if let (Some(bin), Some(bin_len)) = (bin, bin_len) {
        out.extend(fits(bin_len)?.to_le_bytes());
        out.extend(CHUNK_BIN.to_le_bytes());
        out.extend_from_slice(bin);
        out.resize(total, 0);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn glb_lengths_are_checked() {
        let mut glb = b"glTF".to_vec();
        glb.extend_from_slice(&2u32.to_le_bytes());
        glb.extend_from_slice(&8u32.to_le_bytes());
        assert!(matches!(split(&glb), Err(ImportError::Glb { .. })));
        let mut glb = b"glTF".to_vec();
        glb.extend_from_slice(&2u32.to_le_bytes());
        glb.extend_from_slice(&24u32.to_le_bytes());
        glb.extend_from_slice(&1000u32.to_le_bytes());
        glb.extend_from_slice(&CHUNK_JSON.to_le_bytes());
        glb.extend_from_slice(b"{}  ");
        assert!(matches!(split(&glb), Err(ImportError::Glb { .. })));
    }

    #[test]
    fn assembled_files_split_back_and_are_padded() {
        let glb = assemble(b"{}", Some(&[1, 2, 3])).unwrap();
        assert_eq!(glb.len(), 12 + 8 + 4 + 8 + 4);
        assert_eq!(le_u32(&glb, 8), Some(glb.len() as u32));
        let (json, bin) = split(&glb).unwrap();
        assert_eq!(json, b"{}  ");
        assert_eq!(bin, Some(&[1u8, 2, 3, 0][..]));
        let glb = assemble(b"{\"a\":1}", None).unwrap();
        assert_eq!(split(&glb).unwrap(), (&b"{\"a\":1} "[..], None));
    }
}
