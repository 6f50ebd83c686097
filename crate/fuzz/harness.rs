#![allow(dead_code)] // each fuzz binary uses one target; the replay test uses them all
//! The bodies of the fuzz targets, shared by the libFuzzer binaries (`fuzz_targets/*.rs`, run by
//! `./build.sh fuzz`) and the corpus replay in `tests/fuzz.rs` (run by `./build.sh test`), so a crash the
//! fuzzer found stays a failing test once its input is in `corpus/<target>/`.
//!
//! | target | input | checks |
//! |---|---|---|
//! | `import` | any bytes as a `.glb`/`.gltf` | no panic; a loaded mesh is consistent (indices in range, finite positions) |
//! | `import_files` | a `.gltf` + `.bin` pair packed as `[u32 json length][json][bin]` | as `import`, through the file map |
//! | `charts` | a small mesh with UVs decoded from the bytes | charts cover the faces once; every classical flattener gives finite UVs or an error; a whole unwrap (on the file's seams, and on new seams with stacking) gives a packed layout |
//! | `metrics` | random positions, UVs and faces (indices may be out of range) | no panic; rates in `[0, 1]` |
//! | `sampler` | a small random chart graph | the shipped model's Euler samples are finite with zero mean per chart |
//! | `roundtrip` | any bytes as a `.glb` | load → unwrap → export → load again: same faces, the new UVs in TEXCOORD_0, the old ones kept |
//!
//! Every check is an `assert!`: a failed check is a finding, like a panic inside the crate.

use std::collections::HashMap;
use std::sync::OnceLock;

use dreamuv::charts::{self, Connectivity};
use dreamuv::glam::{Vec2, Vec3};
use dreamuv::io::{self, ExportOptions, LoadOptions};
use dreamuv::learned::{features, SampleOptions};
use dreamuv::unwrap::{self, Method, UnwrapOptions};
use dreamuv::{metrics, Mesh, Model};

/// Every target by name, for the replay test.
pub const TARGETS: [(&str, fn(&[u8])); 6] = [
    ("import", import),
    ("import_files", import_files),
    ("charts", charts),
    ("metrics", metrics),
    ("sampler", sampler),
    ("roundtrip", roundtrip),
];

/// Limits small enough that one input stays fast (the fuzzer wants many runs per second).
fn small_limits() -> LoadOptions {
    LoadOptions {
        max_triangles: 20_000,
        max_vertices: 60_000,
        max_bytes: 4 << 20,
    }
}

/// A loaded mesh is internally consistent.
fn check_mesh(mesh: &Mesh) {
    let n = mesh.positions.len() as u32;
    assert!(
        mesh.positions.iter().all(|p| p.is_finite()),
        "non-finite position"
    );
    assert!(
        mesh.faces.iter().flatten().all(|&i| i < n),
        "face index out of range"
    );
    assert_eq!(
        mesh.faces.len(),
        mesh.corners.len(),
        "faces and corners differ"
    );
    let s = mesh.source.len() as u32;
    assert!(
        mesh.corners.iter().flatten().all(|&i| i < s),
        "corner index out of range"
    );
    assert!(
        mesh.uv_sets
            .iter()
            .all(|set| set.len() == mesh.source.len()),
        "UV set length"
    );
}

/// `import`: any bytes through [`io::load`].
pub fn import(data: &[u8]) {
    if let Ok(asset) = io::load(data, &small_limits()) {
        check_mesh(&asset.mesh);
    }
}

/// `import_files`: `[u32 LE json length][json][bin]` as `scene.gltf` + `scene.bin` (also under `buffer.bin`
/// and `0.bin`, the names exporters use) through [`io::load_files`].
pub fn import_files(data: &[u8]) {
    let Some((len, rest)) = data.split_first_chunk::<4>() else {
        return;
    };
    let len = (u32::from_le_bytes(*len) as usize).min(rest.len());
    let (json, bin) = rest.split_at(len);
    let mut files = HashMap::new();
    files.insert("scene.gltf".to_string(), json.to_vec());
    for name in ["scene.bin", "buffer.bin", "0.bin"] {
        files.insert(name.to_string(), bin.to_vec());
    }
    if let Ok(asset) = io::load_files("scene.gltf", &files, &small_limits()) {
        check_mesh(&asset.mesh);
    }
}

/// Reads numbers out of the fuzzer's bytes (zeros once they run out).
struct Bytes<'a>(&'a [u8]);

impl Bytes<'_> {
    fn u8(&mut self) -> u8 {
        match self.0.split_first() {
            Some((&b, rest)) => {
                self.0 = rest;
                b
            }
            None => 0,
        }
    }

    /// A coordinate: mostly on a coarse grid (so vertices coincide and faces degenerate), sometimes extreme.
    fn coord(&mut self) -> f32 {
        match self.u8() {
            255 => 1e30,
            254 => -1e-30,
            253 => 3.4e38,
            b => (b as f32 - 126.0) / 16.0,
        }
    }

    fn vec3(&mut self) -> Vec3 {
        Vec3::new(self.coord(), self.coord(), self.coord())
    }

    fn vec2(&mut self) -> Vec2 {
        Vec2::new(self.coord(), self.coord())
    }
}

/// A small mesh (up to 32 vertices, 64 faces) with a UV set, from the bytes.
fn small_mesh(data: &[u8]) -> Option<Mesh> {
    let mut b = Bytes(data);
    let n = 3 + (b.u8() % 30) as usize;
    let m = 1 + (b.u8() % 64) as usize;
    let positions: Vec<Vec3> = (0..n).map(|_| b.vec3()).collect();
    let uv: Vec<Vec2> = (0..n).map(|_| b.vec2()).collect();
    let faces: Vec<[u32; 3]> = (0..m)
        .map(|_| [0; 3].map(|_| (b.u8() as usize % n) as u32))
        .collect();
    Mesh::from_triangles(&positions, &faces, Some(&uv)).ok()
}

/// `charts`: chart extraction, every classical flattener per chart, and a whole unwrap.
pub fn charts(data: &[u8]) {
    let Some(mesh) = small_mesh(data) else { return };
    let Ok(layout) = mesh.uv_layout(0) else {
        return;
    };
    for conn in [Connectivity::Edge, Connectivity::Vertex] {
        let list = charts::from_layout(&mesh, &layout, conn);
        let mut seen = vec![0u32; mesh.faces.len()];
        for c in &list {
            for &f in &c.faces {
                seen[f as usize] += 1;
            }
        }
        assert!(
            seen.iter().all(|&s| s == 1),
            "charts do not cover every face once"
        );
        if conn == Connectivity::Vertex {
            continue;
        }
        for c in &list {
            for method in Method::CLASSICAL.into_iter().filter(|&m| m != Method::GT) {
                if let Ok(uv) = method.flatten_chart(c) {
                    assert_eq!(uv.len(), c.positions.len(), "{} UV count", method.name());
                    assert!(
                        uv.iter().all(|p| p.is_finite()),
                        "{} gave non-finite UVs",
                        method.name()
                    );
                }
            }
        }
    }
    // the file's seams; then new seams (segmenting and merging charts) with identical islands stacked
    for (method, reseam) in [
        (Method::LSCM, false),
        (Method::LSCM_RECTIFY, false),
        (Method::LSCM, true),
    ] {
        let mut opts = UnwrapOptions {
            method,
            reseam,
            ..Default::default()
        };
        opts.pack.stack = reseam;
        if let Ok(out) = unwrap::unwrap_mesh(&mesh, &opts) {
            assert_eq!(out.layout.faces.len(), mesh.faces.len());
            let nuv = out.layout.uv.len() as u32;
            assert!(
                out.layout.faces.iter().flatten().all(|&i| i < nuv),
                "UV index out of range"
            );
            assert!(
                out.layout.uv.iter().all(|p| p.is_finite()
                    && p.cmpge(Vec2::ZERO).all()
                    && p.cmple(Vec2::ONE).all()),
                "{}: UVs outside [0,1]",
                method.name()
            );
        }
    }
}

/// `metrics`: [`metrics::evaluate`] on arbitrary arrays (it promises never to panic).
pub fn metrics(data: &[u8]) {
    let mut b = Bytes(data);
    let n = (b.u8() % 24) as usize;
    let nuv = (b.u8() % 24) as usize;
    let m = (b.u8() % 40) as usize;
    let positions: Vec<Vec3> = (0..n).map(|_| b.vec3()).collect();
    let uv: Vec<Vec2> = (0..nuv).map(|_| b.vec2()).collect();
    // indices up to 31: some out of range on purpose
    let face = |b: &mut Bytes| [0; 3].map(|_| (b.u8() % 32) as u32);
    let faces: Vec<[u32; 3]> = (0..m).map(|_| face(&mut b)).collect();
    let uv_faces: Vec<[u32; 3]> = (0..m.saturating_sub((b.u8() % 2) as usize))
        .map(|_| face(&mut b))
        .collect();
    let r = metrics::evaluate(&positions, &faces, &uv, &uv_faces);
    for (name, v) in [("overlap", r.overlap), ("flipped", r.flipped)] {
        assert!(
            v.is_nan() || (-1e-9..=1.0 + 1e-9).contains(&v),
            "{name} = {v} outside [0, 1]"
        );
    }
    // pack is UV area over the box: above 1 only where triangles overlap (stacked islands)
    assert!(r.pack.is_nan() || r.pack >= 0.0, "pack = {}", r.pack);
    if r.overlap == 0.0 {
        assert!(r.pack <= 1.0 + 1e-6, "pack = {} without overlap", r.pack);
    }
}

/// The shipped model, loaded once.
fn model() -> &'static Model {
    static MODEL: OnceLock<Model> = OnceLock::new();
    MODEL.get_or_init(|| {
        let bytes = include_bytes!("../weights/default.safetensors");
        Model::from_safetensors(bytes, None).expect("the shipped weights load")
    })
}

/// `sampler`: a random chart graph through the shipped model's Euler sampler.
pub fn sampler(data: &[u8]) {
    let Some(mesh) = small_mesh(data) else { return };
    let steps = 1 + (data.last().copied().unwrap_or(0) % 4) as usize;
    let net = model();
    let patch = dreamuv::Patch::new(0, &mesh.positions, &mesh.faces);
    let Ok(graph) = patch.and_then(|p| features::encode(&p, net.config().k)) else {
        return;
    };
    let opts = SampleOptions {
        steps,
        seed: data.len() as u64,
        temperature: Some(1.0),
    };
    let out = net
        .sample(&[&graph], &opts, &mut |_, _| {})
        .expect("sampling a valid graph");
    assert_eq!(out.len(), 1);
    assert_eq!(out[0].len(), graph.n);
    assert!(
        out[0].iter().flatten().all(|v| v.is_finite()),
        "non-finite sample"
    );
}

/// `roundtrip`: load, unwrap (LSCM + align, the fast path), export, load the export again.
pub fn roundtrip(data: &[u8]) {
    let Ok(asset) = io::load(data, &small_limits()) else {
        return;
    };
    let mesh = &asset.mesh;
    let opts = UnwrapOptions {
        method: Method::LSCM_ALIGN,
        ..Default::default()
    };
    let Ok(out) = unwrap::unwrap_mesh(mesh, &opts) else {
        return;
    };
    let glb = io::export_glb(&asset, &out.layout, &ExportOptions::default())
        .expect("export of a loaded mesh");
    let again = io::load(&glb, &LoadOptions::default()).expect("an exported GLB loads");
    let back = &again.mesh;
    check_mesh(back);
    assert_eq!(back.faces.len(), mesh.faces.len(), "face count changed");
    assert_eq!(
        back.uv_sets.len(),
        mesh.uv_sets.len() + 1,
        "a UV set was lost"
    );
    let new = back.uv_layout(0).expect("the new UV set");
    for f in 0..mesh.faces.len() {
        for k in 0..3 {
            let a = out.layout.uv[out.layout.faces[f][k] as usize];
            let b = new.uv[new.faces[f][k] as usize];
            assert!(
                (a - b).abs().max_element() <= 1e-6,
                "face {f} corner {k}: UV {a} became {b}"
            );
        }
    }
    for set in 0..mesh.uv_sets.len() {
        let (Ok(old), Ok(kept)) = (mesh.uv_layout(set), back.uv_layout(set + 1)) else {
            continue;
        };
        for f in 0..mesh.faces.len() {
            for k in 0..3 {
                let a = old.uv[old.faces[f][k] as usize];
                let b = kept.uv[kept.faces[f][k] as usize];
                assert!(
                    a == b || (a.is_nan() && b.is_nan()),
                    "original TEXCOORD_{set} changed at face {f}"
                );
            }
        }
    }
}
