//! A `.gltf` with external files exports the same GLB whichever way its files arrive: read from a folder by
//! the CLI, handed over as a name → bytes map (as the page does), or embedded as data URIs.

mod common;

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::process::Command;

use base64::Engine as _;
use dreamuv::io::{self, ExportOptions, LoadOptions};
use dreamuv::unwrap::{self, Method, UnwrapOptions};
use serde_json::Value;

/// The fixture with data URIs, as JSON.
fn rich() -> Value {
    let path = common::root().join("tests/fixtures/synthetic_rich.gltf");
    serde_json::from_slice(&std::fs::read(path).unwrap()).unwrap()
}

fn data_uri_bytes(uri: &str) -> Vec<u8> {
    let (_, b64) = uri.split_once(";base64,").unwrap();
    base64::engine::general_purpose::STANDARD
        .decode(b64)
        .unwrap()
}

/// External files (names with spaces, percent-encoded in the URIs), as written under `scene/` in a folder.
const BIN: &str = "bin data/rich 1.bin";
const IMAGE: &str = "tex/checker 1.png";

/// The fixture rewritten to name its buffer and image as external files: `(gltf, [(name, bytes)])`.
fn external() -> (Vec<u8>, Vec<(&'static str, Vec<u8>)>) {
    let mut doc = rich();
    let bin = data_uri_bytes(doc["buffers"][0]["uri"].as_str().unwrap());
    let png = data_uri_bytes(doc["images"][0]["uri"].as_str().unwrap());
    doc["buffers"][0]["uri"] = Value::from("bin%20data/rich%201.bin");
    doc["images"][0]["uri"] = Value::from("tex/checker%201.png");
    let gltf = serde_json::to_vec_pretty(&doc).unwrap();
    (gltf, vec![(BIN, bin), (IMAGE, png)])
}

/// A fresh folder holding `scene/rich.gltf` and its external files.
fn folder(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("dreamuv-files-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let (gltf, files) = external();
    let scene = dir.join("scene");
    for (n, bytes) in &files {
        let p = scene.join(n);
        std::fs::create_dir_all(p.parent().unwrap()).unwrap();
        std::fs::write(p, bytes).unwrap();
    }
    std::fs::write(scene.join("rich.gltf"), gltf).unwrap();
    dir
}

/// Every file under `dir`, keyed by its path relative to `dir` (as a browser hands over a dropped folder).
fn file_map(dir: &Path) -> HashMap<String, Vec<u8>> {
    fn walk(root: &Path, dir: &Path, out: &mut HashMap<String, Vec<u8>>) {
        for e in std::fs::read_dir(dir).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                walk(root, &p, out);
            } else {
                let key = p
                    .strip_prefix(root)
                    .unwrap()
                    .to_string_lossy()
                    .replace('\\', "/");
                out.insert(key, std::fs::read(&p).unwrap());
            }
        }
    }
    let mut out = HashMap::new();
    walk(dir, dir, &mut out);
    out
}

fn lscm() -> UnwrapOptions {
    UnwrapOptions {
        method: Method::LSCM_ALIGN,
        ..Default::default()
    }
}

/// The GLB of `asset` with its own UVs (`None`) or a `lscm+align` unwrap.
fn export(asset: &io::Asset, unwrap_it: bool) -> Vec<u8> {
    let layout = if unwrap_it {
        unwrap::unwrap_mesh_with(&asset.mesh, &lscm(), None, &mut unwrap::no_progress)
            .unwrap()
            .layout
    } else {
        asset.mesh.uv_layout(0).unwrap()
    };
    io::export_glb(asset, &layout, &ExportOptions::default()).unwrap()
}

#[test]
fn external_uris_lists_the_named_files_percent_decoded() {
    let (gltf, _) = external();
    assert_eq!(io::external_uris(&gltf), vec![BIN, IMAGE]);
    let self_contained = serde_json::to_vec(&rich()).unwrap();
    assert!(io::external_uris(&self_contained).is_empty());
    assert!(io::external_uris(b"glTF\x02\0\0\0").is_empty());
}

#[test]
fn main_file_is_the_one_model_or_the_named_one() {
    let dir = folder("main");
    let mut map = file_map(&dir);
    assert_eq!(io::main_file(&map, None).unwrap(), "scene/rich.gltf");
    assert_eq!(
        io::main_file(&map, Some("scene/rich.gltf")).unwrap(),
        "scene/rich.gltf"
    );
    assert!(io::main_file(&map, Some("rich.gltf")).is_err());
    map.insert("other.glb".into(), Vec::new());
    let e = io::main_file(&map, None).unwrap_err().to_string();
    assert!(
        e.contains("several models") && e.contains("options.main"),
        "{e}"
    );
    map.retain(|k, _| k.ends_with(".bin"));
    assert!(io::main_file(&map, None).is_err());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn folder_file_map_and_data_uris_export_the_same_glb() {
    let dir = folder("same");
    let opts = LoadOptions::default();
    // As the page: every file of the folder, the model found among them.
    let map = file_map(&dir);
    let main = io::main_file(&map, None).unwrap();
    let from_map = io::load_files(main, &map, &opts).unwrap();
    // As the CLI: the .gltf, and the files it names read from beside it.
    let scene = dir.join("scene");
    let mut read = HashMap::new();
    for uri in io::external_uris(&std::fs::read(scene.join("rich.gltf")).unwrap()) {
        read.insert(uri.clone(), std::fs::read(scene.join(&uri)).unwrap());
    }
    read.insert(
        "rich.gltf".into(),
        std::fs::read(scene.join("rich.gltf")).unwrap(),
    );
    let from_folder = io::load_files("rich.gltf", &read, &opts).unwrap();
    // The original, everything in data URIs.
    let embedded = io::load(&serde_json::to_vec(&rich()).unwrap(), &opts).unwrap();

    let glb = export(&from_map, false);
    assert_eq!(glb, export(&from_folder, false));
    assert_eq!(glb, export(&embedded, false));
    assert_eq!(export(&from_map, true), export(&from_folder, true));

    // The image went into the GLB: a buffer view, no URI.
    let back = io::load(&glb, &opts).unwrap();
    let img = &back.json()["images"][0];
    assert!(img.get("uri").is_none(), "{img}");
    assert!(img.get("bufferView").is_some(), "{img}");
    assert_eq!(img["mimeType"], "image/png");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn cli_unwrap_of_a_folder_matches_the_file_map() {
    let dir = folder("cli");
    let out = dir.join("out.glb");
    let run = Command::new(env!("CARGO_BIN_EXE_dreamuv"))
        .arg("unwrap")
        .arg(dir.join("scene/rich.gltf"))
        .arg("-o")
        .arg(&out)
        .args(["--method", &lscm().method.name()])
        .output()
        .unwrap();
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let map = file_map(&dir);
    let asset = io::load_files("scene/rich.gltf", &map, &LoadOptions::default()).unwrap();
    assert_eq!(std::fs::read(&out).unwrap(), export(&asset, true));
    let _ = std::fs::remove_dir_all(&dir);
}
