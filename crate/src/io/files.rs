//! A glTF and the files it names: the one place that resolves external URIs.
//!
//! | what | item |
//! |---|---|
//! | which entry of a file map is the model | [`main_file`] |
//! | the external files a `.gltf` names (for a native caller to read from disk) | [`external_uris`] |
//! | an external URI → an entry of the map (relative to the main file's folder, percent-decoded) | [`resolve`] |
//! | external images found in the map → data URIs, so export puts them into the GLB | [`embed_images`] |
//! | `%XX` escapes, `data:` URIs | [`percent_decode`], [`decode_data_uri`] |
//!
//! Both shells go through here: the page hands over the files of a dropped folder as a map, the CLI reads
//! the files [`external_uris`] lists from beside the `.gltf` into the same kind of map, and
//! [`super::load_files`] resolves buffers and embeds images from it, so a `.gltf` exports the same GLB either way.

use std::collections::{BTreeSet, HashMap};

use base64::Engine as _;
use serde_json::Value;

use crate::{Error, Result};

/// The model file of a file map: `main` when given, else the one `.glb`/`.gltf` entry (case-insensitive).
///
/// Fails when `main` is not in the map, when the map holds no model, or when it holds several and `main`
/// does not say which.
pub fn main_file<'a>(files: &'a HashMap<String, Vec<u8>>, main: Option<&str>) -> Result<&'a str> {
    if let Some(m) = main {
        return files
            .get_key_value(m)
            .map(|(k, _)| k.as_str())
            .ok_or_else(|| Error::InvalidOption {
                name: "main",
                reason: format!("{m:?} is not among the files given"),
            });
    }
    let mut models: Vec<&str> = files
        .keys()
        .map(String::as_str)
        .filter(|k| {
            let k = k.to_ascii_lowercase();
            k.ends_with(".glb") || k.ends_with(".gltf")
        })
        .collect();
    models.sort_unstable();
    match models.as_slice() {
        [one] => Ok(one),
        [] => {
            let mut names: Vec<&str> = files.keys().map(String::as_str).collect();
            names.sort_unstable();
            Err(Error::NotGltf(format!(
                "no .glb or .gltf among the files given ({})",
                names.join(", ")
            )))
        }
        many => Err(Error::InvalidOption {
            name: "main",
            reason: format!(
                "several models among the files ({}): choose one with options.main",
                many.join(", ")
            ),
        }),
    }
}

/// The external files a `.gltf` names (buffer and image URIs that are not `data:` URIs), percent-decoded,
/// relative to the `.gltf`'s folder, each once, in order. Empty for a `.glb` or bytes that are not glTF JSON.
///
/// A native caller reads each from beside the `.gltf` into a map keyed by these names (the `.gltf` under its
/// file name) and passes the map to [`super::load_files`].
pub fn external_uris(gltf: &[u8]) -> Vec<String> {
    let Some(doc) = json_document(gltf) else {
        return Vec::new();
    };
    let mut seen = BTreeSet::new();
    let mut out = Vec::new();
    for key in ["buffers", "images"] {
        let list = doc.get(key).and_then(Value::as_array).into_iter().flatten();
        for uri in list.filter_map(|b| b.get("uri").and_then(Value::as_str)) {
            if uri.starts_with("data:") {
                continue;
            }
            let decoded = decode_uri(uri);
            if seen.insert(decoded.clone()) {
                out.push(decoded);
            }
        }
    }
    out
}

/// The JSON of a `.gltf` (a UTF-8 byte-order mark allowed); `None` for a `.glb` or anything that is not a
/// JSON object.
fn json_document(bytes: &[u8]) -> Option<Value> {
    let text = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes);
    if text.iter().find(|b| !b.is_ascii_whitespace()) != Some(&b'{') {
        return None;
    }
    serde_json::from_slice(text).ok()
}

/// A URI's path, percent-decoded (invalid UTF-8 replaced).
fn decode_uri(uri: &str) -> String {
    String::from_utf8_lossy(&percent_decode(uri)).into_owned()
}

/// Find the file `uri` names: relative to `main`'s folder (percent-decoded, `.`/`..` folded), then the
/// decoded URI alone, then the URI as given.
pub(crate) fn resolve<'a>(
    main: &str,
    uri: &str,
    files: &'a HashMap<String, Vec<u8>>,
) -> Option<&'a Vec<u8>> {
    let decoded = decode_uri(uri);
    let main = main.replace('\\', "/");
    let dir = main.rfind('/').map_or("", |i| main.get(..=i).unwrap_or(""));
    let candidates = [
        normalize_path(&format!("{dir}{decoded}")),
        decoded.clone(),
        normalize_path(&decoded),
        uri.to_string(),
    ];
    candidates.iter().find_map(|c| files.get(c))
}

/// Rewrite every external image of `json` that [`resolve`] finds among `files` as a base64 data URI, so that
/// export puts it into the GLB. Images that are not found keep their URI.
pub(crate) fn embed_images(json: &mut Value, main: &str, files: &HashMap<String, Vec<u8>>) {
    let Some(images) = json.get_mut("images").and_then(Value::as_array_mut) else {
        return;
    };
    for img in images {
        let Some(uri) = img.get("uri").and_then(Value::as_str) else {
            continue;
        };
        if uri.starts_with("data:") {
            continue;
        }
        let Some(data) = resolve(main, uri, files) else {
            continue;
        };
        let mime = image_mime(data, &decode_uri(uri));
        let encoded = base64::engine::general_purpose::STANDARD.encode(data);
        img["uri"] = Value::String(format!("data:{mime};base64,{encoded}"));
    }
}

/// The MIME type of an image file, from its magic bytes (the name decides only for KTX2).
fn image_mime(data: &[u8], name: &str) -> &'static str {
    if data.starts_with(b"\x89PNG") {
        "image/png"
    } else if data.starts_with(&[0xff, 0xd8]) {
        "image/jpeg"
    } else if data.get(8..12) == Some(b"WEBP") {
        "image/webp"
    } else if name.to_ascii_lowercase().ends_with(".ktx2") {
        "image/ktx2"
    } else {
        "application/octet-stream"
    }
}

/// Decode `%XX` escapes (invalid escapes are kept as they are).
pub(crate) fn percent_decode(s: &str) -> Vec<u8> {
    let b = s.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while let Some(&c) = b.get(i) {
        if c == b'%' {
            let hex = b
                .get(i + 1..i + 3)
                .and_then(|h| std::str::from_utf8(h).ok())
                .and_then(|h| u8::from_str_radix(h, 16).ok());
            if let Some(v) = hex {
                out.push(v);
                i += 3;
                continue;
            }
        }
        out.push(c);
        i += 1;
    }
    out
}

/// The bytes of a `data:` URI (base64 or percent-encoded), or `None` when it is not one.
pub(crate) fn decode_data_uri(uri: &str) -> Option<Vec<u8>> {
    let rest = uri.strip_prefix("data:")?;
    let (head, payload) = rest.split_once(',')?;
    if head.ends_with(";base64") {
        base64::engine::general_purpose::STANDARD
            .decode(payload.trim())
            .ok()
    } else {
        Some(percent_decode(payload))
    }
}

/// `a/b/../c` → `a/c`; `./x` → `x`.
fn normalize_path(p: &str) -> String {
    let mut parts: Vec<&str> = Vec::new();
    for seg in p.split('/') {
        match seg {
            "" | "." => {}
            ".." => {
                parts.pop();
            }
            s => parts.push(s),
        }
    }
    parts.join("/")
}
