//! The GLB container: split one into its JSON and BIN chunks ([`split`]), and write one ([`write`]).
//!
//! Layout (glTF 2.0 §4.4): a 12-byte header (`"glTF"`, version 2, total length), then chunks of
//! `(length, type, data)`, each 4-byte aligned; the first is JSON, the optional second is BIN.

use crate::{Error, Result};

/// `"glTF"` as little-endian u32.
const MAGIC: u32 = 0x4654_6C67;
/// Chunk type `"JSON"`.
const JSON: u32 = 0x4E4F_534A;
/// Chunk type `"BIN\0"`.
const BIN: u32 = 0x004E_4942;

/// The chunks of a GLB.
pub(crate) struct Chunks<'a> {
    /// The JSON chunk's bytes.
    pub json: &'a [u8],
    /// The BIN chunk's bytes, if present.
    pub bin: Option<&'a [u8]>,
}

fn u32_at(b: &[u8], at: usize) -> Option<u32> {
    let s = b.get(at..at.checked_add(4)?)?;
    Some(u32::from_le_bytes([s[0], s[1], s[2], s[3]]))
}

/// True when `bytes` start like a GLB.
pub(crate) fn is_glb(bytes: &[u8]) -> bool {
    bytes.starts_with(b"glTF")
}

/// Split a GLB into its chunks, checking every length.
pub(crate) fn split(bytes: &[u8]) -> Result<Chunks<'_>> {
    if u32_at(bytes, 0) != Some(MAGIC) {
        return Err(Error::NotGltf("no GLB magic".into()));
    }
    let version =
        u32_at(bytes, 4).ok_or_else(|| Error::Malformed("GLB header is truncated".into()))?;
    if version != 2 {
        return Err(Error::NotGltf(format!(
            "GLB version {version}; only glTF 2.0 is supported"
        )));
    }
    let length = u32_at(bytes, 8)
        .ok_or_else(|| Error::Malformed("GLB header is truncated".into()))?
        as usize;
    if length > bytes.len() {
        return Err(Error::Malformed(format!(
            "GLB header says {length} bytes but the file has {} (truncated?)",
            bytes.len()
        )));
    }
    let body = bytes.get(..length).unwrap_or_default();
    let mut at = 12usize;
    let mut json = None;
    let mut bin = None;
    let mut index = 0usize;
    while at < body.len() {
        let (Some(len), Some(kind)) = (u32_at(body, at), u32_at(body, at + 4)) else {
            return Err(Error::Malformed(format!(
                "GLB chunk {index} header is truncated"
            )));
        };
        let start = at + 8;
        let data = start
            .checked_add(len as usize)
            .and_then(|end| body.get(start..end))
            .ok_or_else(|| {
                Error::Malformed(format!(
                    "GLB chunk {index} length {len} runs past the end of the file ({} bytes)",
                    body.len()
                ))
            })?;
        match (index, kind) {
            (0, JSON) => json = Some(data),
            (0, _) => return Err(Error::Malformed("the first GLB chunk is not JSON".into())),
            (1, BIN) => bin = Some(data),
            (_, JSON) | (_, BIN) => {
                return Err(Error::Malformed(format!(
                    "GLB chunk {index} repeats a JSON/BIN chunk"
                )))
            }
            _ => {} // unknown chunk types are skipped, as the spec requires
        }
        // Chunks are 4-byte aligned.
        at = start + (len as usize).div_ceil(4) * 4;
        index += 1;
    }
    let json = json.ok_or_else(|| Error::Malformed("GLB has no JSON chunk".into()))?;
    Ok(Chunks { json, bin })
}

/// Write a GLB from JSON text and BIN data (both padded here: JSON with spaces, BIN with zeros).
pub(crate) fn write(json: &[u8], bin: &[u8]) -> Vec<u8> {
    let jlen = json.len().div_ceil(4) * 4;
    let blen = bin.len().div_ceil(4) * 4;
    let total = 12 + 8 + jlen + if bin.is_empty() { 0 } else { 8 + blen };
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(&MAGIC.to_le_bytes());
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&(total as u32).to_le_bytes());
    out.extend_from_slice(&(jlen as u32).to_le_bytes());
    out.extend_from_slice(&JSON.to_le_bytes());
    out.extend_from_slice(json);
    out.resize(20 + jlen, b' ');
    if !bin.is_empty() {
        out.extend_from_slice(&(blen as u32).to_le_bytes());
        out.extend_from_slice(&BIN.to_le_bytes());
        out.extend_from_slice(bin);
        out.resize(total, 0);
    }
    out
}
