//! Known-answer tests on small hand-built glTF files.

use super::access::{FLOAT, UNSIGNED_BYTE, UNSIGNED_SHORT};
use super::*;
use crate::Error;
use base64::Engine as _;
use glam::{Vec2, Vec3};
use serde_json::{json, Value};

/// A tiny glTF builder: all data in one buffer, the JSON shaped by each test.
struct B {
    json: Value,
    bin: Vec<u8>,
}

fn f32_bytes(v: &[f32]) -> Vec<u8> {
    v.iter().flat_map(|x| x.to_le_bytes()).collect()
}

fn merge(a: &mut Value, extra: Value) {
    if let (Some(a), Value::Object(e)) = (a.as_object_mut(), extra) {
        a.extend(e);
    }
}

impl B {
    fn new() -> B {
        B {
            json: json!({
                "asset": {"version": "2.0"},
                "bufferViews": [], "accessors": [], "meshes": [], "nodes": [],
                "scenes": [{"nodes": []}], "scene": 0,
            }),
            bin: Vec::new(),
        }
    }

    fn view(&mut self, bytes: &[u8], extra: Value) -> usize {
        self.bin.resize(self.bin.len().div_ceil(4) * 4, 0);
        let mut v = json!({"buffer": 0, "byteOffset": self.bin.len(), "byteLength": bytes.len()});
        merge(&mut v, extra);
        self.bin.extend_from_slice(bytes);
        let views = self.json["bufferViews"].as_array_mut().unwrap();
        views.push(v);
        views.len() - 1
    }

    fn acc(&mut self, bytes: &[u8], ct: u32, ty: &str, count: usize, extra: Value) -> usize {
        let view = self.view(bytes, json!({}));
        let mut a = json!({"bufferView": view, "componentType": ct, "type": ty, "count": count});
        merge(&mut a, extra);
        let accs = self.json["accessors"].as_array_mut().unwrap();
        accs.push(a);
        accs.len() - 1
    }

    fn floats(&mut self, v: &[f32], ty: &str, comps: usize) -> usize {
        self.acc(&f32_bytes(v), FLOAT, ty, v.len() / comps, json!({}))
    }

    fn pos(&mut self, p: &[[f32; 3]]) -> usize {
        let flat: Vec<f32> = p.iter().flatten().copied().collect();
        let lo = (0..3)
            .map(|k| p.iter().map(|q| q[k]).fold(f32::INFINITY, f32::min))
            .collect::<Vec<_>>();
        let hi = (0..3)
            .map(|k| p.iter().map(|q| q[k]).fold(f32::NEG_INFINITY, f32::max))
            .collect::<Vec<_>>();
        let lo: Vec<Value> = lo
            .iter()
            .map(|x| if x.is_finite() { json!(x) } else { json!(0) })
            .collect();
        let hi: Vec<Value> = hi
            .iter()
            .map(|x| if x.is_finite() { json!(x) } else { json!(0) })
            .collect();
        self.acc(
            &f32_bytes(&flat),
            FLOAT,
            "VEC3",
            p.len(),
            json!({"min": lo, "max": hi}),
        )
    }

    fn idx(&mut self, i: &[u16]) -> usize {
        let b: Vec<u8> = i.iter().flat_map(|x| x.to_le_bytes()).collect();
        self.acc(&b, UNSIGNED_SHORT, "SCALAR", i.len(), json!({}))
    }

    fn mesh(&mut self, prims: Vec<Value>) -> usize {
        let meshes = self.json["meshes"].as_array_mut().unwrap();
        meshes.push(json!({ "primitives": prims }));
        meshes.len() - 1
    }

    /// Add a node; `root` puts it in scene 0.
    fn node(&mut self, node: Value, root: bool) -> usize {
        let nodes = self.json["nodes"].as_array_mut().unwrap();
        nodes.push(node);
        let n = nodes.len() - 1;
        if root {
            self.json["scenes"][0]["nodes"]
                .as_array_mut()
                .unwrap()
                .push(json!(n));
        }
        n
    }

    /// A mesh from primitives, instanced by one root node.
    fn mesh_node(&mut self, prims: Vec<Value>) -> usize {
        let m = self.mesh(prims);
        self.node(json!({ "mesh": m }), true);
        m
    }

    fn finish(&self, uri: Option<String>) -> Value {
        let mut j = self.json.clone();
        let mut b = json!({"byteLength": self.bin.len()});
        if let Some(u) = uri {
            b["uri"] = json!(u);
        }
        j["buffers"] = json!([b]);
        j
    }

    fn glb(&self) -> Vec<u8> {
        glb::write(&serde_json::to_vec(&self.finish(None)).unwrap(), &self.bin)
    }

    fn gltf_data_uri(&self) -> Vec<u8> {
        let b64 = base64::engine::general_purpose::STANDARD.encode(&self.bin);
        serde_json::to_vec(
            &self.finish(Some(format!("data:application/octet-stream;base64,{b64}"))),
        )
        .unwrap()
    }

    fn gltf_external(&self, uri: &str) -> Vec<u8> {
        serde_json::to_vec(&self.finish(Some(uri.into()))).unwrap()
    }
}

const QUAD: [[f32; 3]; 4] = [
    [0.0, 0.0, 0.0],
    [1.0, 0.0, 0.0],
    [1.0, 1.0, 0.0],
    [0.0, 1.0, 0.0],
];
const QUAD_UV: [f32; 8] = [0.0, 1.0, 1.0, 1.0, 1.0, 0.0, 0.0, 0.0]; // glTF (s, t): t down

/// A quad primitive (two triangles) with TEXCOORD_0 and NORMAL.
fn quad_prim(b: &mut B) -> Value {
    let p = b.pos(&QUAD);
    let n = b.floats(&[0.0, 0.0, 1.0].repeat(4), "VEC3", 3);
    let t = b.floats(&QUAD_UV, "VEC2", 2);
    let i = b.idx(&[0, 1, 2, 0, 2, 3]);
    json!({"attributes": {"POSITION": p, "NORMAL": n, "TEXCOORD_0": t}, "indices": i})
}

fn opts() -> LoadOptions {
    LoadOptions::default()
}

fn quad_glb() -> Vec<u8> {
    let mut b = B::new();
    let q = quad_prim(&mut b);
    b.mesh_node(vec![q]);
    b.glb()
}

#[test]
fn quad_loads_with_v_up_uvs_and_normals() {
    let a = load(&quad_glb(), &opts()).unwrap();
    let m = &a.mesh;
    assert_eq!(m.faces, vec![[0, 1, 2], [0, 2, 3]]);
    assert_eq!(m.positions.len(), 4);
    assert_eq!(m.uv_sets.len(), 1);
    // file (0,1) -> v up (0,0); file (1,0) -> (1,1)
    assert_eq!(m.uv_sets[0][0], Vec2::new(0.0, 0.0));
    assert_eq!(m.uv_sets[0][2], Vec2::new(1.0, 1.0));
    assert_eq!(m.normals, vec![Vec3::Z; 4]);
    assert_eq!(m.primitives.len(), 1);
    assert_eq!(m.primitives[0].uv_sets, 1);
    assert!(m.warnings.is_empty(), "{:?}", m.warnings);
    let l = m.uv_layout(0).unwrap();
    assert!(l.signed_area(0) > 0.0);
}

#[test]
fn not_gltf_and_malformed_bytes() {
    assert!(matches!(load(b"", &opts()), Err(Error::NotGltf(_))));
    assert!(matches!(
        load(b"\x89PNG....", &opts()),
        Err(Error::NotGltf(_))
    ));
    assert!(matches!(
        load(b"{\"foo\": 1}", &opts()),
        Err(Error::NotGltf(_))
    ));
    assert!(matches!(
        load(br#"{"asset":{"version":"1.0"}}"#, &opts()),
        Err(Error::NotGltf(_))
    ));
    assert!(matches!(
        load(b"{\"asset\": ", &opts()),
        Err(Error::Malformed(_))
    ));
    let g = quad_glb();
    assert!(
        matches!(load(&g[..g.len() - 8], &opts()), Err(Error::Malformed(_))),
        "truncated"
    );
    assert!(matches!(load(&g[..10], &opts()), Err(Error::Malformed(_))));
    let mut bad = g.clone();
    bad[12..16].copy_from_slice(&9999u32.to_le_bytes()); // JSON chunk length past the end
    assert!(matches!(load(&bad, &opts()), Err(Error::Malformed(_))));
    let mut bad = g.clone();
    bad[8..12].copy_from_slice(&u32::MAX.to_le_bytes());
    assert!(matches!(load(&bad, &opts()), Err(Error::Malformed(_))));
}

#[test]
fn bad_primitives_are_skipped_and_the_rest_loads() {
    let mut b = B::new();
    let good = quad_prim(&mut b);
    let p = b.pos(&QUAD);
    let nan = b.pos(&[[0.0, 0.0, 0.0], [f32::NAN, 0.0, 0.0], [0.0, 1.0, 0.0]]);
    let i_bad = b.idx(&[0, 1, 7]);
    let i_empty = b.acc(&[], UNSIGNED_SHORT, "SCALAR", 0, json!({}));
    let t_bad = b.floats(&[0.0; 6], "VEC2", 2); // 3 UVs for 4 vertices
    let long = b.acc(&f32_bytes(&[0.0; 9]), FLOAT, "VEC3", 4, json!({})); // count past the view
    let prims = vec![
        good,
        json!({"attributes": {"NORMAL": p}}),
        json!({"attributes": {"POSITION": p}, "indices": i_bad}),
        json!({"attributes": {"POSITION": nan}}),
        json!({"attributes": {"POSITION": p}, "indices": i_empty}),
        json!({"attributes": {"POSITION": p}, "mode": 0}),
        json!({"attributes": {"POSITION": p}, "mode": 1}),
        json!({"attributes": {"POSITION": p}, "extensions": {"KHR_draco_mesh_compression": {"bufferView": 0, "attributes": {"POSITION": 0}}}}),
        json!({"attributes": {"POSITION": p, "TEXCOORD_0": t_bad}}),
        json!({"attributes": {"POSITION": long}}),
        json!({"attributes": {"POSITION": 99}}),
    ];
    b.mesh_node(prims);
    let a = load(&b.glb(), &opts()).unwrap();
    assert_eq!(a.mesh.faces.len(), 2);
    assert_eq!(a.mesh.primitives.len(), 1);
    let w = a.mesh.warnings.join("\n");
    for (p, needle) in [
        (1, "no POSITION"),
        (2, "out of range"),
        (3, "not finite"),
        (4, "no triangles"),
        (5, "POINTS"),
        (6, "LINES"),
        (7, "Draco"),
        (8, "TEXCOORD_0 has 3"),
        (9, "runs past"),
        (10, "accessors[99]"),
    ] {
        let line = format!("mesh 0 primitive {p}: ");
        assert!(
            a.mesh
                .warnings
                .iter()
                .any(|l| l.starts_with(&line) && l.contains(needle)),
            "primitive {p} should warn {needle:?}:\n{w}"
        );
    }
}

#[test]
fn no_usable_primitive_is_no_geometry_with_reasons() {
    let mut b = B::new();
    let p = b.pos(&QUAD);
    b.mesh_node(vec![
        json!({"attributes": {"POSITION": p}, "mode": 1}),
        json!({"attributes": {}}),
    ]);
    match load(&b.glb(), &opts()) {
        Err(Error::NoGeometry(msg)) => {
            assert!(
                msg.contains("LINES") && msg.contains("no POSITION"),
                "{msg}"
            )
        }
        other => panic!("{other:?}"),
    }
    let b = B::new();
    assert!(matches!(load(&b.glb(), &opts()), Err(Error::NoGeometry(_))));
}

#[test]
fn limits_are_checked_before_reading() {
    let g = quad_glb();
    let small = LoadOptions {
        max_triangles: 1,
        ..opts()
    };
    assert!(matches!(
        load(&g, &small),
        Err(Error::TooLarge {
            what: "triangles",
            value: 2,
            ..
        })
    ));
    let few = LoadOptions {
        max_vertices: 3,
        ..opts()
    };
    match load(&g, &few) {
        Err(
            e @ Error::TooLarge {
                what: "vertices",
                value: 4,
                limit: 3,
                ..
            },
        ) => {
            assert!(e.to_string().contains("max_vertices"), "{e}")
        }
        other => panic!("{other:?}"),
    }
    let tiny = LoadOptions {
        max_bytes: 100,
        ..opts()
    };
    assert!(matches!(
        load(&g, &tiny),
        Err(Error::TooLarge {
            option: "max_bytes",
            ..
        })
    ));
    // A huge count with no data behind it is refused from the JSON alone.
    let mut b = B::new();
    let p = b.pos(&QUAD);
    let i = b.idx(&[0, 1, 2]);
    b.json["accessors"][i]["count"] = json!(3_000_000_000u64);
    b.mesh_node(vec![json!({"attributes": {"POSITION": p}, "indices": i})]);
    assert!(matches!(
        load(&b.glb(), &opts()),
        Err(Error::TooLarge {
            what: "triangles",
            value: 1_000_000_000,
            ..
        })
    ));
    // A huge POSITION accessor without a bufferView (zeros) is refused before it is allocated.
    let mut b = B::new();
    let i = b.idx(&[0, 1, 2]);
    b.json["accessors"]
        .as_array_mut()
        .unwrap()
        .push(json!({"componentType": FLOAT, "type": "VEC3", "count": 40_000_000}));
    b.mesh_node(vec![
        json!({"attributes": {"POSITION": i + 1}, "indices": i}),
    ]);
    assert!(matches!(
        load(&b.glb(), &opts()),
        Err(Error::TooLarge {
            what: "vertices",
            option: "max_vertices",
            ..
        })
    ));
}

#[test]
fn missing_uv_sets_are_nan_and_other_attributes_are_checked() {
    let mut b = B::new();
    let q = quad_prim(&mut b);
    let p = b.pos(&[[5.0, 0.0, 0.0], [6.0, 0.0, 0.0], [5.0, 1.0, 0.0]]);
    let short = b.floats(&[1.0; 8], "VEC4", 4); // 2 colours for 3 vertices
    let meshopt = b.view(&[0; 12], json!({"extensions": {"EXT_meshopt_compression": {"buffer": 0, "byteLength": 12, "count": 1, "byteStride": 12, "mode": "ATTRIBUTES"}}}));
    let accs = b.json["accessors"].as_array_mut().unwrap();
    accs.push(json!({"bufferView": meshopt, "componentType": FLOAT, "type": "VEC3", "count": 1}));
    let mo = accs.len() - 1;
    b.mesh_node(vec![
        q,
        json!({"attributes": {"POSITION": p}}),
        json!({"attributes": {"POSITION": p, "COLOR_0": short}}),
        json!({"attributes": {"POSITION": mo}}),
    ]);
    let m = load(&b.glb(), &opts()).unwrap().mesh;
    assert_eq!(m.primitives.len(), 2);
    assert_eq!(m.uv_sets.len(), 1);
    assert!(m.uv_sets[0][..4].iter().all(|u| u.is_finite()));
    assert!(m.uv_sets[0][4..].iter().all(|u| u.is_nan()));
    assert!(matches!(
        m.uv_layout(0),
        Err(Error::MissingUv {
            mesh: 0,
            primitive: 1,
            set: 0
        })
    ));
    assert_eq!(m.normals[4], Vec3::Z, "computed from the faces");
    let w = m.warnings.join("\n");
    assert!(
        w.contains("primitive 2: attribute COLOR_0 has 2 elements"),
        "{w}"
    );
    assert!(
        w.contains("primitive 3: POSITION: accessor 6: bufferView 6 is meshopt-compressed"),
        "{w}"
    );
}

#[test]
fn positions_a_rounding_apart_are_joined_only_where_a_primitive_has_no_uvs() {
    // two triangles sharing an edge whose second copy is a rounding off (3e-7 of a unit mesh): without UVs
    // the edge is joined (4 welded positions), with UVs (the file's seams) the copies stay apart (6)
    let p = [
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [1.0 + 3e-7, 0.0, 0.0],
        [1.0, 1.0, 0.0],
        [0.0, 1.0 - 3e-7, 0.0],
    ];
    let welded = |with_uvs: bool| {
        let mut b = B::new();
        let pos = b.pos(&p);
        let i = b.idx(&[0, 1, 2, 3, 4, 5]);
        let mut prim = json!({"attributes": {"POSITION": pos}, "indices": i});
        if with_uvs {
            let t = b.floats(
                &[0.0, 1.0, 1.0, 1.0, 0.0, 0.0, 1.0, 1.0, 1.0, 0.0, 0.0, 0.0],
                "VEC2",
                2,
            );
            prim["attributes"]["TEXCOORD_0"] = json!(t);
        }
        b.mesh_node(vec![prim]);
        load(&b.glb(), &opts()).unwrap().mesh.positions.len()
    };
    assert_eq!(welded(false), 4);
    assert_eq!(welded(true), 6);
}

#[test]
fn export_uses_u32_indices_past_65535_vertices() {
    let n = 22_000usize;
    let mut p = Vec::with_capacity(3 * n);
    for i in 0..n {
        let x = i as f32;
        p.extend([[x, 0.0, 0.0], [x + 1.0, 0.0, 0.0], [x, 1.0, 0.0]]);
    }
    let mut b = B::new();
    let pa = b.pos(&p);
    b.mesh_node(vec![json!({"attributes": {"POSITION": pa}})]);
    let a = load(&b.glb(), &opts()).unwrap();
    assert_eq!(a.mesh.faces.len(), n);
    let uv = (0..3 * n)
        .map(|i| Vec2::new(i as f32 / (3 * n) as f32, 0.5))
        .collect();
    let layout = UvLayout {
        uv,
        faces: (0..n as u32)
            .map(|f| [3 * f, 3 * f + 1, 3 * f + 2])
            .collect(),
    };
    let out = export_glb(&a, &layout, &ExportOptions::default()).unwrap();
    let j = exported_json(&out);
    let ia = j["meshes"][0]["primitives"][0]["indices"].as_u64().unwrap() as usize;
    assert_eq!(
        j["accessors"][ia]["componentType"],
        json!(access::UNSIGNED_INT)
    );
    let r = load(&out, &opts()).unwrap();
    assert_eq!(r.mesh.faces.len(), n);
    assert_eq!(r.mesh.source.len(), 3 * n);
}

#[test]
fn normalized_u8_and_u16_texcoords() {
    let mut b = B::new();
    let p = b.pos(&QUAD[..3]);
    let t8 = b.acc(
        &[0, 255, 255, 0, 51, 102],
        UNSIGNED_BYTE,
        "VEC2",
        3,
        json!({"normalized": true}),
    );
    let t16: Vec<u8> = [0u16, 65535, 65535, 0, 32768, 13107]
        .iter()
        .flat_map(|x| x.to_le_bytes())
        .collect();
    let t16 = b.acc(&t16, UNSIGNED_SHORT, "VEC2", 3, json!({"normalized": true}));
    b.mesh_node(vec![
        json!({"attributes": {"POSITION": p, "TEXCOORD_0": t8, "TEXCOORD_1": t16}}),
    ]);
    let m = load(&b.glb(), &opts()).unwrap().mesh;
    let u8s = &m.uv_sets[0];
    assert_eq!(u8s[0], Vec2::new(0.0, 0.0));
    assert_eq!(u8s[1], Vec2::new(1.0, 1.0));
    assert!((u8s[2] - Vec2::new(0.2, 0.6)).abs().max_element() < 1e-6);
    let u16s = &m.uv_sets[1];
    assert_eq!(u16s[0], Vec2::new(0.0, 0.0));
    assert_eq!(u16s[1], Vec2::new(1.0, 1.0));
    assert!(
        (u16s[2] - Vec2::new(32768.0 / 65535.0, 0.8))
            .abs()
            .max_element()
            < 1e-6
    );
}

#[test]
fn node_transforms_and_negative_determinant() {
    let mut b = B::new();
    let p = b.pos(&QUAD[..3]);
    let n = b.floats(&[0.0, 0.0, 1.0].repeat(3), "VEC3", 3);
    let m = b.mesh(vec![json!({"attributes": {"POSITION": p, "NORMAL": n}})]);
    let child = b.node(json!({"mesh": m, "scale": [-2.0, 2.0, 2.0]}), false);
    b.node(
        json!({"translation": [10.0, 0.0, 0.0], "children": [child]}),
        true,
    );
    // A second instance is ignored with a warning.
    b.node(json!({"mesh": m, "translation": [0.0, 5.0, 0.0]}), true);
    let a = load(&b.glb(), &opts()).unwrap();
    let mesh = &a.mesh;
    assert_eq!(mesh.faces.len(), 1);
    assert_eq!(mesh.primitives[0].node, Some(child));
    // Source vertex 1 is file vertex 1 = (1,0,0) -> (-2,0,0) + (10,0,0).
    let v1 = mesh.source.iter().position(|s| s.index == 1).unwrap();
    assert_eq!(
        mesh.positions[mesh.source[v1].position as usize],
        Vec3::new(8.0, 0.0, 0.0)
    );
    // Winding swapped so the face still faces +Z after the mirror.
    let [a0, b0, c0] = mesh.faces[0].map(|i| mesh.positions[i as usize]);
    assert!((b0 - a0).cross(c0 - a0).z > 0.0);
    assert_eq!(mesh.corners[0], [0, 2, 1]);
    assert!((mesh.normals[0] - Vec3::Z).length() < 1e-6);
    assert!(
        mesh.warnings
            .iter()
            .any(|w| w.contains("instanced by node")),
        "{:?}",
        mesh.warnings
    );
    assert!(a.sources[0].flipped);

    // A matrix node.
    let mut b = B::new();
    let p = b.pos(&QUAD[..3]);
    let m = b.mesh(vec![json!({"attributes": {"POSITION": p}})]);
    let mut mat = [0.0f32; 16];
    mat[0] = 1.0;
    mat[5] = 1.0;
    mat[10] = 1.0;
    mat[15] = 1.0;
    mat[12] = 3.0;
    b.node(json!({"mesh": m, "matrix": mat}), true);
    let mesh = load(&b.glb(), &opts()).unwrap().mesh;
    assert_eq!(mesh.positions[0], Vec3::new(3.0, 0.0, 0.0));
}

#[test]
fn triangle_strip_fan_and_non_indexed() {
    let mut b = B::new();
    let p = b.pos(&QUAD);
    let strip = b.idx(&[0, 1, 3, 2]);
    let fan = b.idx(&[0, 1, 2, 3]);
    let tri6 = b.pos(&[QUAD[0], QUAD[1], QUAD[2], QUAD[0], QUAD[2], QUAD[3]]);
    b.mesh_node(vec![
        json!({"attributes": {"POSITION": p}, "indices": strip, "mode": 5}),
        json!({"attributes": {"POSITION": p}, "indices": fan, "mode": 6}),
        json!({"attributes": {"POSITION": tri6}}),
    ]);
    let m = load(&b.glb(), &opts()).unwrap().mesh;
    let c = |f: usize| m.corners[f].map(|v| m.source[v as usize].index);
    assert_eq!(c(0), [0, 1, 3]);
    assert_eq!(c(1), [1, 2, 3]); // odd strip triangle: (v1, v3, v2) in strip order = (1, 2, 3)
    assert_eq!(c(2), [1, 2, 0]);
    assert_eq!(c(3), [2, 3, 0]);
    assert_eq!(m.primitives[2].faces, 4..6);
    // All face the same way (+Z), and positions weld across primitives.
    for f in &m.faces {
        let [a, b2, c2] = f.map(|i| m.positions[i as usize]);
        assert!((b2 - a).cross(c2 - a).z > 0.0);
    }
    assert_eq!(m.positions.len(), 4);
}

#[test]
fn external_buffers_and_data_uris() {
    let mut b = B::new();
    let q = quad_prim(&mut b);
    b.mesh_node(vec![q]);
    let a = load(&b.gltf_data_uri(), &opts()).unwrap();
    assert_eq!(a.mesh.faces.len(), 2);

    let gltf = b.gltf_external("sub%20dir/quad%201.bin");
    let mut files = HashMap::new();
    files.insert("models/quad.gltf".to_string(), gltf.clone());
    assert!(matches!(
        load_files("models/quad.gltf", &files, &opts()),
        Err(Error::MissingBuffer {
            index: 0,
            uri: Some(_)
        })
    ));
    files.insert("models/sub dir/quad 1.bin".to_string(), b.bin.clone());
    let a = load_files("models/quad.gltf", &files, &opts()).unwrap();
    assert_eq!(a.mesh.faces.len(), 2);
    assert!(matches!(
        load(&gltf, &opts()),
        Err(Error::MissingBuffer { .. })
    ));
    // Buffer data shorter than byteLength.
    files.insert("models/sub dir/quad 1.bin".to_string(), b.bin[..8].to_vec());
    assert!(matches!(
        load_files("models/quad.gltf", &files, &opts()),
        Err(Error::Malformed(_))
    ));
}

#[test]
fn zero_area_triangles_are_kept_and_counted() {
    let mut b = B::new();
    let p = b.pos(&[
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [2.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
    ]);
    let i = b.idx(&[0, 1, 2, 0, 1, 3]);
    b.mesh_node(vec![json!({"attributes": {"POSITION": p}, "indices": i})]);
    let m = load(&b.glb(), &opts()).unwrap().mesh;
    assert_eq!(m.faces.len(), 2);
    assert!(
        m.warnings
            .iter()
            .any(|w| w.contains("1 of 2 triangles have zero area")),
        "{:?}",
        m.warnings
    );
}

#[test]
fn no_scenes_loads_every_mesh() {
    let mut b = B::new();
    let q = quad_prim(&mut b);
    b.mesh(vec![q.clone()]);
    b.mesh(vec![q]);
    let o = b.json.as_object_mut().unwrap();
    o.remove("scene");
    o.remove("scenes");
    let m = load(&b.glb(), &opts()).unwrap().mesh;
    assert_eq!(m.primitives.len(), 2);
    assert_eq!(m.primitives[1].node, None);
}

#[test]
fn no_panic_on_mutated_bytes() {
    let rounds: usize = std::env::var("DREAMUV_FUZZ_ROUNDS")
        .ok()
        .and_then(|r| r.parse().ok())
        .unwrap_or(3000);
    for g in [quad_glb(), rich_file().glb()] {
        mutate(&g, rounds);
    }
}

/// Load (and export, when that works) `rounds` random 4-byte mutations and every prefix of `g`.
fn mutate(g: &[u8], rounds: usize) {
    for n in 0..g.len() {
        let _ = load(&g[..n], &opts());
    }
    let mut seed = 0x2545_f491_4f6c_dd1du64;
    for _ in 0..rounds {
        let mut m = g.to_vec();
        for _ in 0..4 {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            let at = (seed as usize) % m.len();
            m[at] = (seed >> 32) as u8;
        }
        if let Ok(a) = load(&m, &opts()) {
            if let Ok(l) = a.mesh.uv_layout(0) {
                let _ = export_glb(&a, &l, &ExportOptions::default());
            }
        }
    }
}

// ---------------------------------------------------------------- export

/// Attribute `name` of primitive `p` of mesh 0 in an exported file, re-read.
fn exported_json(glb_bytes: &[u8]) -> Value {
    let c = glb::split(glb_bytes).unwrap();
    serde_json::from_slice(c.json).unwrap()
}

/// A file exercising export: a textured quad with strided, sparse, u8 and morph data, a material shared with a
/// points primitive (kept as is), an unknown extension, and extras.
fn rich_file() -> B {
    let mut b = B::new();
    let p = b.pos(&QUAD);
    // Interleaved NORMAL + TEXCOORD_0: 12 + 8 = 20 bytes per vertex.
    let mut inter = Vec::new();
    for k in 0..4 {
        inter.extend(f32_bytes(&[0.0, 0.0, 1.0]));
        inter.extend(f32_bytes(&QUAD_UV[2 * k..2 * k + 2]));
    }
    let view = b.view(&inter, json!({"byteStride": 20}));
    let accs = b.json["accessors"].as_array_mut().unwrap();
    accs.push(json!({"bufferView": view, "componentType": FLOAT, "type": "VEC3", "count": 4}));
    accs.push(json!({"bufferView": view, "byteOffset": 12, "componentType": FLOAT, "type": "VEC2", "count": 4}));
    let (n, t) = (accs.len() - 2, accs.len() - 1);
    let col = b.acc(
        &[255, 0, 0, 255, 0, 255, 0, 255, 0, 0, 255, 255, 9, 9, 9, 9],
        UNSIGNED_BYTE,
        "VEC4",
        4,
        json!({"normalized": true}),
    );
    // u8 VEC2 padded to a 4-byte stride, as vertex attributes must be.
    let t1v = b.view(
        &[0, 0, 0, 0, 255, 0, 0, 0, 255, 255, 0, 0, 0, 255, 0, 0],
        json!({"byteStride": 4}),
    );
    let accs = b.json["accessors"].as_array_mut().unwrap();
    accs.push(json!({"bufferView": t1v, "componentType": UNSIGNED_BYTE, "type": "VEC2", "count": 4, "normalized": true}));
    let t1 = accs.len() - 1;
    // Sparse morph target: vertex 2 moves by +1 z.
    let si = b.view(&[2u8, 0, 0, 0], json!({}));
    let sv = b.view(&f32_bytes(&[0.0, 0.0, 1.0]), json!({}));
    let accs = b.json["accessors"].as_array_mut().unwrap();
    accs.push(json!({"componentType": FLOAT, "type": "VEC3", "count": 4, "min": [0, 0, 0], "max": [0, 0, 1],
        "sparse": {"count": 1, "indices": {"bufferView": si, "componentType": UNSIGNED_BYTE}, "values": {"bufferView": sv}}}));
    let morph = accs.len() - 1;
    let i = b.idx(&[0, 1, 2, 0, 2, 3]);
    b.json["materials"] = json!([{
        "name": "painted",
        "pbrMetallicRoughness": {"baseColorTexture": {"index": 0}},
        "occlusionTexture": {"index": 0, "texCoord": 1, "extensions": {"KHR_texture_transform": {"texCoord": 1, "scale": [2, 2]}}},
        "extensions": {"VENDOR_custom": {"sheenTexture": {"index": 0}}},
    }]);
    b.json["textures"] = json!([{"source": 0}]);
    b.json["images"] = json!([{"uri": "data:image/png;base64,iVBORw0KGgoAAAANSUhEUgAAAAEAAAABCAIAAACQd1PeAAAADElEQVR4nGP438AAAAQBAYDFKhhdAAAAAElFTkSuQmCC"}]);
    b.json["extensionsUsed"] = json!(["KHR_texture_transform", "VENDOR_custom"]);
    b.json["extras"] = json!({"keep": "me"});
    let prim = json!({"attributes": {"POSITION": p, "NORMAL": n, "TEXCOORD_0": t, "TEXCOORD_1": t1, "COLOR_0": col},
        "indices": i, "material": 0, "targets": [{"POSITION": morph}], "extras": {"tag": 1}});
    let pts = json!({"attributes": {"POSITION": p, "TEXCOORD_0": t, "TEXCOORD_1": t1}, "mode": 0, "material": 0, "targets": [{"POSITION": morph}]});
    let m = b.mesh(vec![prim, pts]);
    b.json["meshes"][m]["weights"] = json!([0.0]);
    b.node(json!({"mesh": m, "scale": [-1.0, 1.0, 1.0]}), true);
    b
}

/// Cut the quad along its diagonal: each face gets its own three UV vertices.
fn split_layout(m: &Mesh) -> UvLayout {
    let mut uv = Vec::new();
    let mut faces = Vec::new();
    for (f, _) in m.faces.iter().enumerate() {
        let o = f as f32 * 0.5;
        let base = uv.len() as u32;
        uv.extend([
            Vec2::new(o, 0.0),
            Vec2::new(o + 0.4, 0.0),
            Vec2::new(o, 0.4),
        ]);
        faces.push([base, base + 1, base + 2]);
    }
    UvLayout { uv, faces }
}

#[test]
fn export_replace_keep_original_round_trip() {
    let b = rich_file();
    let a = load(&b.glb(), &opts()).unwrap();
    assert_eq!(a.mesh.primitives.len(), 1);
    assert_eq!(a.mesh.uv_sets.len(), 2);
    let layout = split_layout(&a.mesh);
    let out = export_glb(&a, &layout, &ExportOptions::default()).unwrap();
    let j = exported_json(&out);
    // Nothing unknown is lost.
    assert_eq!(j["extras"], json!({"keep": "me"}));
    assert_eq!(j["meshes"][0]["primitives"][0]["extras"], json!({"tag": 1}));
    assert_eq!(j["meshes"][0]["weights"], json!([0.0]));
    assert_eq!(j["images"][0]["mimeType"], json!("image/png"));
    assert!(
        j["images"][0].get("uri").is_none(),
        "data URI images move into the BIN chunk"
    );
    assert_eq!(j["buffers"].as_array().unwrap().len(), 1);
    // The points primitive is untouched; the material it shares was cloned for the shifted primitive.
    assert_eq!(
        j["meshes"][0]["primitives"][1],
        b.json["meshes"][0]["primitives"][1]
    );
    assert_eq!(j["materials"][0], b.json["materials"][0]);
    assert_eq!(j["meshes"][0]["primitives"][0]["material"], json!(1));
    let mat = &j["materials"][1];
    assert_eq!(
        mat["pbrMetallicRoughness"]["baseColorTexture"]["texCoord"],
        json!(1)
    );
    assert_eq!(mat["occlusionTexture"]["texCoord"], json!(2));
    assert_eq!(
        mat["occlusionTexture"]["extensions"]["KHR_texture_transform"]["texCoord"],
        json!(2)
    );
    assert_eq!(
        mat["extensions"]["VENDOR_custom"]["sheenTexture"]["texCoord"],
        json!(1)
    );
    let prim = &j["meshes"][0]["primitives"][0];
    let mut names: Vec<&String> = prim["attributes"].as_object().unwrap().keys().collect();
    names.sort();
    assert_eq!(
        names,
        [
            "COLOR_0",
            "NORMAL",
            "POSITION",
            "TEXCOORD_0",
            "TEXCOORD_1",
            "TEXCOORD_2"
        ]
    );

    // Re-import: 6 vertices (the diagonal is now a seam), new UVs per corner, old sets shifted.
    let r = load(&out, &opts()).unwrap();
    let m2 = &r.mesh;
    assert_eq!(m2.faces.len(), 2);
    assert_eq!(m2.source.len(), 6);
    assert_eq!(m2.uv_sets.len(), 3);
    for f in 0..2 {
        for k in 0..3 {
            let v2 = m2.corners[f][k] as usize;
            let v1 = a.mesh.corners[f][k] as usize;
            let want = layout.uv[layout.faces[f][k] as usize];
            assert!((m2.uv_sets[0][v2] - want).abs().max_element() < 1e-6);
            assert_eq!(m2.uv_sets[1][v2], a.mesh.uv_sets[0][v1]);
            assert_eq!(m2.uv_sets[2][v2], a.mesh.uv_sets[1][v1]);
            assert_eq!(
                m2.positions[m2.source[v2].position as usize],
                a.mesh.positions[a.mesh.source[v1].position as usize]
            );
            assert_eq!(m2.normals[v2], a.mesh.normals[v1]);
        }
    }
    // Morph target densified and copied: the new vertex for file vertex 2 moved, the others did not.
    let doc = access::Doc {
        json: &r.json,
        buffers: &r.buffers,
    };
    let t = prim["targets"][0]["POSITION"].as_u64().unwrap() as usize;
    let d = doc.dense(t, usize::MAX).unwrap().to_f32::<3>().unwrap();
    let moved: Vec<u32> = m2
        .source
        .iter()
        .filter(|s| d[s.index as usize][2] == 1.0)
        .map(|s| s.index)
        .collect();
    assert_eq!(moved.len(), 2, "file vertex 2 is split in two by the seam");
    // u8 attributes were padded to 4-byte strides and keep their bytes.
    let t1 = prim["attributes"]["TEXCOORD_2"].as_u64().unwrap() as usize;
    let view = j["accessors"][t1]["bufferView"].as_u64().unwrap() as usize;
    assert_eq!(j["bufferViews"][view]["byteStride"], json!(4));
    assert_eq!(j["accessors"][t1]["normalized"], json!(true));
    // POSITION min/max.
    let pa = prim["attributes"]["POSITION"].as_u64().unwrap() as usize;
    assert_eq!(j["accessors"][pa]["min"], json!([0.0, 0.0, 0.0]));
    assert_eq!(j["accessors"][pa]["max"], json!([1.0, 1.0, 0.0]));
}

#[test]
fn export_next_free_keeps_sets() {
    let b = rich_file();
    let a = load(&b.glb(), &opts()).unwrap();
    let layout = split_layout(&a.mesh);
    let out = export_glb(
        &a,
        &layout,
        &ExportOptions {
            target: UvTarget::NextFree,
        },
    )
    .unwrap();
    let j = exported_json(&out);
    assert_eq!(j["materials"], b.json["materials"]);
    let r = load(&out, &opts()).unwrap();
    assert_eq!(r.mesh.uv_sets.len(), 3);
    for f in 0..2 {
        for k in 0..3 {
            let v2 = r.mesh.corners[f][k] as usize;
            let v1 = a.mesh.corners[f][k] as usize;
            assert_eq!(r.mesh.uv_sets[0][v2], a.mesh.uv_sets[0][v1]);
            let want = layout.uv[layout.faces[f][k] as usize];
            assert!((r.mesh.uv_sets[2][v2] - want).abs().max_element() < 1e-6);
        }
    }
}

#[test]
fn export_rejects_a_layout_that_does_not_fit() {
    let a = load(&quad_glb(), &opts()).unwrap();
    let mut l = a.mesh.uv_layout(0).unwrap();
    l.faces.pop();
    assert!(matches!(
        export_glb(&a, &l, &ExportOptions::default()),
        Err(Error::InvalidOption { .. })
    ));
    let mut l = a.mesh.uv_layout(0).unwrap();
    l.faces[0][0] = 99;
    assert!(matches!(
        export_glb(&a, &l, &ExportOptions::default()),
        Err(Error::InvalidOption { .. })
    ));
    let mut l = a.mesh.uv_layout(0).unwrap();
    l.uv[0] = Vec2::NAN;
    assert!(matches!(
        export_glb(&a, &l, &ExportOptions::default()),
        Err(Error::InvalidOption { .. })
    ));
}

#[test]
fn export_of_gltf_with_external_buffer_embeds_it() {
    let mut b = B::new();
    let q = quad_prim(&mut b);
    b.mesh_node(vec![q]);
    let files = HashMap::from([
        ("a.gltf".to_string(), b.gltf_external("a.bin")),
        ("a.bin".to_string(), b.bin.clone()),
    ]);
    let a = load_files("a.gltf", &files, &opts()).unwrap();
    let out = export_glb(&a, &a.mesh.uv_layout(0).unwrap(), &ExportOptions::default()).unwrap();
    let r = load(&out, &opts()).unwrap();
    assert_eq!(r.mesh.faces.len(), 2);
    assert!(r.json["buffers"][0].get("uri").is_none());
}

/// Writes `tests/fixtures/synthetic_rich.gltf` (the file [`rich_file`] builds) for the integration tests:
/// `cargo test -p dreamuv --lib io::tests::write_synthetic_fixture -- --ignored`.
#[test]
#[ignore]
fn write_synthetic_fixture() {
    let b = rich_file();
    let mut j: Value = serde_json::from_slice(&b.gltf_data_uri()).unwrap();
    j["asset"]["generator"] = json!("dreamuv io unit tests (synthetic)");
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../tests/fixtures/synthetic_rich.gltf"
    );
    std::fs::write(path, serde_json::to_string_pretty(&j).unwrap()).unwrap();
}
