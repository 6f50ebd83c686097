//! Files on disk: reading an asset (a .glb, or a .gltf with its external files) and listing the inputs a
//! command names (one file, a folder searched recursively, or a dataset folder with a manifest).

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use dreamuv::io::{self, Asset, LoadOptions};
use dreamuv::{Error, Result};

/// Read a .glb, or a .gltf with the external buffers and images it names from beside it; a file larger than
/// `limits.max_bytes` is refused before it is read.
pub fn read_asset(path: &Path, limits: &LoadOptions) -> Result<Asset> {
    let io_error = |e: std::io::Error| Error::Io(format!("{}: {e}", path.display()));
    let size = std::fs::metadata(path).map_err(io_error)?.len();
    if size > limits.max_bytes as u64 {
        return Err(Error::TooLarge {
            what: "file bytes",
            value: usize::try_from(size).unwrap_or(usize::MAX),
            limit: limits.max_bytes,
            option: "max_bytes (--max-mib)",
        });
    }
    let bytes = std::fs::read(path).map_err(io_error)?;
    let uris = io::external_uris(&bytes);
    if uris.is_empty() {
        return io::load(&bytes, limits);
    }
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().to_string())
        .unwrap_or_default();
    let dir = path.parent().unwrap_or(Path::new("."));
    let mut files: HashMap<String, Vec<u8>> = uris
        .into_iter()
        .filter_map(|uri| std::fs::read(dir.join(&uri)).ok().map(|data| (uri, data)))
        .collect();
    files.insert(name.clone(), bytes);
    io::load_files(&name, &files, limits)
}

/// The files a path names, sorted: one file; a dataset folder's manifest.jsonl rows (only those of `split`
/// when given); or every .glb/.gltf under any other folder (following links).
pub fn list_files(path: &Path, split: Option<&str>) -> Result<Vec<PathBuf>> {
    if path.is_file() {
        return Ok(vec![path.to_path_buf()]);
    }
    let manifest = path.join("manifest.jsonl");
    let mut files = Vec::new();
    if manifest.is_file() {
        let text = std::fs::read_to_string(&manifest)?;
        for (i, line) in text
            .lines()
            .enumerate()
            .filter(|(_, l)| !l.trim().is_empty())
        {
            let row: serde_json::Value = serde_json::from_str(line)
                .map_err(|e| Error::Io(format!("{}:{}: {e}", manifest.display(), i + 1)))?;
            if split.is_some_and(|s| row.get("split").and_then(|v| v.as_str()) != Some(s)) {
                continue;
            }
            if let Some(p) = row.get("path").and_then(|v| v.as_str()) {
                files.push(path.join(p));
            }
        }
    } else {
        if split.is_some() {
            return Err(Error::InvalidOption {
                name: "split",
                reason: format!("{} has no manifest.jsonl", path.display()),
            });
        }
        for entry in walkdir::WalkDir::new(path).follow_links(true) {
            let entry = entry.map_err(walk_error)?;
            let p = entry.path();
            if !entry.file_type().is_dir()
                && p.extension().is_some_and(|x| x == "glb" || x == "gltf")
            {
                files.push(p.to_path_buf());
            }
        }
    }
    files.sort();
    Ok(files)
}

/// A failed step of the folder walk as `PATH: REASON`.
fn walk_error(e: walkdir::Error) -> Error {
    match (e.path(), e.io_error()) {
        (Some(p), Some(io)) => Error::Io(format!("{}: {io}", p.display())),
        _ => Error::Io(e.to_string()),
    }
}
