//! glTF import/export on the fixture files: triangle counts, UV layouts, export → re-import round trips, and the
//! Khronos glTF validator on every export (needs node and `npm ci --prefix tests/js`).

use std::path::PathBuf;

use dreamuv::io::{export_glb, load, Asset, ExportOptions, LoadOptions, UvTarget};
use dreamuv::{Mesh, UvLayout};
use glam::Vec2;

mod common;
use common::{root, validate};

/// (file, triangles from the dataset manifest, UV sets in the file).
const FIXTURES: [(&str, usize, usize); 5] = [
    ("acacia_bush_small_1.glb", 36, 1),
    ("tool_axe.glb", 104, 1),
    ("helmet__hele_corinthian_b.glb", 296, 1),
    ("han_bixie.glb", 1050, 2),
    ("synthetic_rich.gltf", 2, 2),
];

fn load_fixture(name: &str) -> Asset {
    let bytes = std::fs::read(root().join("tests/fixtures").join(name)).unwrap();
    load(&bytes, &LoadOptions::default()).unwrap_or_else(|e| panic!("{name}: {e}"))
}

/// A layout unlike the file's: set 0 squeezed into the lower-left quarter.
fn squeezed(mesh: &Mesh) -> UvLayout {
    let mut l = mesh.uv_layout(0).unwrap();
    for p in &mut l.uv {
        *p = *p * 0.5 + Vec2::new(0.25, 0.125);
    }
    l
}

/// Every face its own UV triangle (seams everywhere): each face splits its vertices.
fn all_seams(mesh: &Mesh) -> UvLayout {
    let n = (mesh.faces.len() as f32).sqrt().ceil();
    let s = 1.0 / n;
    let mut uv = Vec::new();
    let faces = (0..mesh.faces.len())
        .map(|f| {
            let o = Vec2::new((f as f32 % n) * s, (f as f32 / n).floor() * s);
            let b = uv.len() as u32;
            uv.extend([o, o + Vec2::new(0.9 * s, 0.0), o + Vec2::new(0.0, 0.9 * s)]);
            [b, b + 1, b + 2]
        })
        .collect();
    UvLayout { uv, faces }
}

/// UV of face `f` corner `k` in UV set `set` of a mesh.
fn corner_uv(m: &Mesh, set: usize, f: usize, k: usize) -> Vec2 {
    m.uv_sets[set][m.corners[f][k] as usize]
}

fn out_dir() -> PathBuf {
    let d = std::env::temp_dir().join(format!("dreamuv-io-test-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn fixtures_load_with_expected_counts() {
    for (name, tris, sets) in FIXTURES {
        let a = load_fixture(name);
        let m = &a.mesh;
        assert_eq!(m.faces.len(), tris, "{name}");
        assert_eq!(m.corners.len(), tris, "{name}");
        assert_eq!(m.uv_sets.len(), sets, "{name}");
        assert_eq!(m.normals.len(), m.source.len(), "{name}");
        let l = m.uv_layout(0).unwrap();
        assert_eq!(l.faces.len(), tris, "{name}");
        assert!(m.positions.len() <= m.source.len());
        assert!(m.uv_sets[0].iter().all(|u| u.is_finite()), "{name}");
    }
}

/// Export with `layout` and check the re-import; returns the GLB.
fn round_trip(name: &str, a: &Asset, layout: &UvLayout, target: UvTarget) -> Vec<u8> {
    let glb = export_glb(a, layout, &ExportOptions { target }).unwrap();
    let r =
        load(&glb, &LoadOptions::default()).unwrap_or_else(|e| panic!("{name}: re-import: {e}"));
    let (m, m2) = (&a.mesh, &r.mesh);
    assert_eq!(m2.faces.len(), m.faces.len(), "{name}");
    let sets = m.uv_sets.len();
    assert_eq!(m2.uv_sets.len(), sets + 1, "{name}");
    let new_set = match target {
        UvTarget::ReplaceKeepOriginal | UvTarget::Overwrite => 0,
        UvTarget::NextFree => sets,
    };
    for f in 0..m.faces.len() {
        for k in 0..3 {
            let want = layout.uv[layout.faces[f][k] as usize];
            let got = corner_uv(m2, new_set, f, k);
            assert!(
                (got - want).abs().max_element() <= 1e-6,
                "{name} face {f} corner {k}: {got} vs {want}"
            );
            for s in 0..sets {
                let s2 = if new_set == 0 { s + 1 } else { s };
                assert_eq!(
                    corner_uv(m2, s2, f, k),
                    corner_uv(m, s, f, k),
                    "{name} set {s} face {f}"
                );
            }
            let p = |mm: &Mesh| mm.positions[mm.faces[f][k] as usize];
            assert_eq!(p(m2), p(m), "{name} face {f} position");
        }
    }
    // The new vertex count is the number of distinct (source vertex, UV vertex) pairs.
    let mut pairs = std::collections::HashSet::new();
    for f in 0..m.faces.len() {
        for k in 0..3 {
            pairs.insert((m.corners[f][k], layout.faces[f][k]));
        }
    }
    assert_eq!(m2.source.len(), pairs.len(), "{name}");
    let attrs = &r.json()["meshes"][0]["primitives"][0]["attributes"];
    assert!(attrs.get(format!("TEXCOORD_{new_set}")).is_some(), "{name}");
    assert!(
        attrs.get(format!("TEXCOORD_{}", sets + 1)).is_none(),
        "{name}"
    );
    glb
}

#[test]
fn export_round_trips_and_passes_the_khronos_validator() {
    let dir = out_dir();
    let mut written = Vec::new();
    for (name, _, _) in FIXTURES {
        let a = load_fixture(name);
        let stem = name.split('.').next().unwrap_or(name);
        for (lname, layout) in [
            ("squeezed", squeezed(&a.mesh)),
            ("seams", all_seams(&a.mesh)),
        ] {
            for target in [UvTarget::ReplaceKeepOriginal, UvTarget::NextFree] {
                let glb = round_trip(name, &a, &layout, target);
                let path = dir.join(format!("{stem}.{lname}.{target:?}.glb"));
                std::fs::write(&path, glb).unwrap();
                written.push(path);
            }
        }
        // Exporting the file's own layout reproduces its vertex count exactly (no new seams).
        let own = a.mesh.uv_layout(0).unwrap();
        let r = load(
            &export_glb(&a, &own, &ExportOptions::default()).unwrap(),
            &LoadOptions::default(),
        )
        .unwrap();
        assert_eq!(r.mesh.source.len(), a.mesh.source.len(), "{name}");
        let close = r.mesh.uv_sets[0]
            .iter()
            .zip(&r.mesh.uv_sets[1])
            .all(|(x, y)| (*x - *y).abs().max_element() <= 1e-6);
        assert!(close, "{name}");
    }
    validate(&written);
    let _ = std::fs::remove_dir_all(&dir);
}

/// Accessor indices a document refers to (primitives, morph targets, skins, animation samplers).
fn referenced_accessors(json: &serde_json::Value) -> std::collections::BTreeSet<u64> {
    let mut out = std::collections::BTreeSet::new();
    let arr = |v: &serde_json::Value| v.as_array().cloned().unwrap_or_default();
    for mesh in arr(&json["meshes"]) {
        for prim in arr(&mesh["primitives"]) {
            let maps = std::iter::once(prim["attributes"].clone()).chain(arr(&prim["targets"]));
            for m in maps {
                out.extend(
                    m.as_object()
                        .into_iter()
                        .flatten()
                        .filter_map(|(_, a)| a.as_u64()),
                );
            }
            out.extend(prim["indices"].as_u64());
        }
    }
    for skin in arr(&json["skins"]) {
        out.extend(skin["inverseBindMatrices"].as_u64());
    }
    for anim in arr(&json["animations"]) {
        for s in arr(&anim["samplers"]) {
            out.extend(s["input"].as_u64());
            out.extend(s["output"].as_u64());
        }
    }
    out
}

#[test]
fn unwrapping_a_written_file_again_does_not_grow_it_and_leaves_no_accessor_unused() {
    use dreamuv::unwrap::{unwrap_mesh, Method, UnwrapOptions};
    let opts = UnwrapOptions {
        method: Method::LSCM_ALIGN,
        reseam: true,
        ..Default::default()
    };
    let dir = std::env::temp_dir().join(format!("dreamuv-io-again-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut written = Vec::new();
    for (name, _, _) in FIXTURES {
        for target in [UvTarget::Overwrite, UvTarget::ReplaceKeepOriginal] {
            let mut asset = load_fixture(name);
            let unknown_extension = asset.json()["extensionsUsed"]
                .as_array()
                .into_iter()
                .flatten()
                .any(|e| e.as_str().is_some_and(|e| e.starts_with("VENDOR_")));
            let mut sizes = Vec::new();
            let mut set_bytes = 0;
            for round in 0..3 {
                let out = unwrap_mesh(&asset.mesh, &opts).unwrap();
                let glb = export_glb(&asset, &out.layout, &ExportOptions { target }).unwrap();
                asset = load(&glb, &LoadOptions::default()).unwrap();
                let json = asset.json();
                let accessors = json["accessors"].as_array().map_or(0, Vec::len) as u64;
                let used = referenced_accessors(json);
                if unknown_extension {
                    // an extension that may refer to accessors this crate cannot follow: nothing is dropped
                    assert!(used.len() < accessors as usize, "{name}");
                    continue;
                }
                assert_eq!(
                    used,
                    (0..accessors).collect(),
                    "{name} round {round}: accessors nothing refers to"
                );
                sizes.push(glb.len());
                set_bytes = asset.mesh.source.len() * 8 + 256;
                let path = dir.join(format!("{name}.{target:?}.{round}.glb"));
                std::fs::write(&path, &glb).unwrap();
                written.push(path);
            }
            // overwriting: the same size every round (the seams, hence the vertices, are the same); keeping the
            // original: one more UV set per round and nothing else
            if unknown_extension {
                continue;
            }
            let limit = match target {
                UvTarget::Overwrite => sizes[1],
                _ => sizes[1] + set_bytes,
            };
            assert!(
                sizes[2] <= limit,
                "{name} {target:?}: {sizes:?} bytes over three rounds"
            );
        }
    }
    validate(&written);
    let _ = std::fs::remove_dir_all(&dir);
}
