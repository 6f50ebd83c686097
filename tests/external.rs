//! `dreamuv eval --external`: another tool's layout, written with its own vertex and face order, scores as
//! the same layout scored in process.

use base64::Engine as _;
use dreamuv::eval::{evaluate_external, external_layout};
use dreamuv::io::{load, LoadOptions};
use dreamuv::metrics::{evaluate, seam_scores};
use dreamuv::unwrap::{compare, Control, Method, UnwrapOptions};
use dreamuv::{Mesh, UvLayout};
use serde_json::json;

mod common;

/// A self-contained .gltf of `mesh` with `layout` as TEXCOORD_0 as another tool might write it: every
/// corner its own vertex (vertices split everywhere), the faces in reverse order, each face's corners
/// rotated by one; `drop` faces (of `mesh`'s order) left out.
fn foreign_gltf(mesh: &Mesh, layout: &UvLayout, drop: &[usize]) -> Vec<u8> {
    let (mut pos, mut uv, mut idx) = (Vec::<f32>::new(), Vec::<f32>::new(), Vec::<u32>::new());
    for f in (0..mesh.faces.len()).rev().filter(|f| !drop.contains(f)) {
        for k in [1, 2, 0] {
            let p = mesh.positions[mesh.faces[f][k] as usize];
            let t = layout.uv[layout.faces[f][k] as usize];
            pos.extend(p.to_array());
            uv.extend([t.x, 1.0 - t.y]); // glTF's v points down
            idx.push(idx.len() as u32);
        }
    }
    let n = idx.len();
    let mut bin: Vec<u8> = Vec::new();
    for x in pos.iter().chain(&uv) {
        bin.extend(x.to_le_bytes());
    }
    for i in &idx {
        bin.extend(i.to_le_bytes());
    }
    let (lo, hi) = pos
        .chunks(3)
        .fold(([f32::MAX; 3], [f32::MIN; 3]), |(lo, hi), p| {
            (
                [0, 1, 2].map(|k| lo[k].min(p[k])),
                [0, 1, 2].map(|k| hi[k].max(p[k])),
            )
        });
    let uri = format!(
        "data:application/octet-stream;base64,{}",
        base64::engine::general_purpose::STANDARD.encode(&bin)
    );
    let doc = json!({
        "asset": {"version": "2.0"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0, "TEXCOORD_0": 1}, "indices": 2}]}],
        "buffers": [{"byteLength": bin.len(), "uri": uri}],
        "bufferViews": [
            {"buffer": 0, "byteOffset": 0, "byteLength": n * 12},
            {"buffer": 0, "byteOffset": n * 12, "byteLength": n * 8},
            {"buffer": 0, "byteOffset": n * 20, "byteLength": n * 4},
        ],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": n, "type": "VEC3", "min": lo, "max": hi},
            {"bufferView": 1, "componentType": 5126, "count": n, "type": "VEC2"},
            {"bufferView": 2, "componentType": 5125, "count": n, "type": "SCALAR"},
        ],
    });
    serde_json::to_vec(&doc).unwrap()
}

fn close(a: f64, b: f64, what: &str) {
    assert!(
        (a - b).abs() <= 1e-5 * (1.0 + b.abs()) || (a.is_nan() && b.is_nan()),
        "{what}: external {a}, in process {b}"
    );
}

#[test]
fn an_external_layout_scores_as_the_same_layout_in_process() {
    let bytes = std::fs::read(common::root().join("tests/fixtures/han_bixie.glb")).unwrap();
    let mesh = load(&bytes, &LoadOptions::default()).unwrap().mesh;
    let artist = mesh.uv_layout(0).unwrap();
    let base = UnwrapOptions {
        reseam: true,
        ..Default::default()
    };
    let ours = compare(
        &mesh,
        &[Method::LSCM_RECTIFY],
        &base,
        None,
        &mut || 0.0,
        &mut |_, _, _| Control::Continue,
    )
    .unwrap()
    .remove(0)
    .outcome
    .unwrap();
    let want = seam_scores(&mesh, &ours.layout, &mesh, &artist);
    assert!(
        want.method_seams > 0 && want.artist_seams > 0 && want.f1 < 1.0,
        "{want:?}"
    );

    let text = foreign_gltf(&mesh, &ours.layout, &[]);
    let theirs = load(&text, &LoadOptions::default()).unwrap().mesh;
    assert_eq!(theirs.faces.len(), mesh.faces.len());
    assert!(
        theirs.source.len() > mesh.source.len(),
        "the foreign file splits every vertex"
    );

    let mapped = external_layout(&mesh, &theirs, 0).unwrap();
    assert_eq!(mapped.faces.len(), mesh.faces.len());
    assert_eq!(
        mapped.uv.len(),
        ours.layout.uv.len(),
        "split vertices with equal UVs weld again"
    );
    let s = evaluate_external(&mesh, &theirs, "other", 12.5).unwrap();
    assert_eq!(
        (s.external.as_str(), s.ms, s.triangles),
        ("other", 12.5, mesh.faces.len())
    );
    assert_eq!(s.seams, Some(want));
    let (m, w) = (&s.metrics, &ours.metrics);
    assert_eq!(
        (m.islands, m.faces, m.flipped_faces, m.mirrored_islands),
        (w.islands, w.faces, w.flipped_faces, w.mirrored_islands)
    );
    for (a, b, what) in [
        (m.pack, w.pack, "pack"),
        (m.overlap, w.overlap, "overlap"),
        (m.e_conf, w.e_conf, "e_conf"),
        (m.e_iso, w.e_iso, "e_iso"),
        (m.s_rect, w.s_rect, "s_rect"),
        (m.flipped, w.flipped, "flipped"),
    ] {
        close(a, b, what);
    }
    // the same scores as evaluate on the mapped layout
    let direct = evaluate(&mesh.positions, &mesh.faces, &mapped.uv, &mapped.faces);
    assert_eq!(direct.islands, m.islands);

    // a face the other tool lost is an error
    let lossy = load(
        &foreign_gltf(&mesh, &ours.layout, &[7]),
        &LoadOptions::default(),
    )
    .unwrap()
    .mesh;
    let err = evaluate_external(&mesh, &lossy, "other", 1.0)
        .unwrap_err()
        .to_string();
    assert!(err.contains("face 7"), "{err}");
}
