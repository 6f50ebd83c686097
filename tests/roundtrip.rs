//! Nothing lost on export: every fixture is unwrapped, exported, and the output compared with the input
//! accessor by accessor, with a glTF reader written here (independent of the crate's importer).
//!
//! Per triangle primitive and per face corner, every attribute (and every morph target attribute) of the
//! input equals the output's at the same corner, the original UV sets included (moved up by one under
//! `ReplaceKeepOriginal`), and the material a primitive uses still reads the same UV set. Primitives that
//! are not triangles, and everything outside the meshes (nodes, scenes, materials, textures, samplers,
//! skins, animations, cameras, extensions, extras) are unchanged; images keep their bytes.

use base64::Engine as _;
use serde_json::Value;

use dreamuv::io::{export_glb, load, ExportOptions, LoadOptions, UvTarget};
use dreamuv::unwrap::{unwrap_mesh, Method, UnwrapOptions};

mod common;
use common::root;

/// A parsed glTF: its JSON and its buffers' bytes.
struct Gltf {
    json: Value,
    buffers: Vec<Vec<u8>>,
}

impl Gltf {
    fn parse(bytes: &[u8]) -> Gltf {
        if bytes.starts_with(b"glTF") {
            let u32_at =
                |o: usize| u32::from_le_bytes(bytes[o..o + 4].try_into().unwrap()) as usize;
            let (mut json, mut bin) = (None, Vec::new());
            let mut at = 12;
            while at + 8 <= bytes.len() {
                let (len, kind) = (u32_at(at), u32_at(at + 4));
                let data = &bytes[at + 8..at + 8 + len];
                match kind {
                    0x4E4F_534A => json = Some(serde_json::from_slice::<Value>(data).unwrap()),
                    0x004E_4942 => bin = data.to_vec(),
                    _ => {}
                }
                at += 8 + len;
            }
            let json = json.expect("a JSON chunk");
            let buffers = json["buffers"].as_array().map_or(0, Vec::len);
            assert!(buffers <= 1, "a GLB has one buffer");
            return Gltf {
                json,
                buffers: vec![bin; buffers],
            };
        }
        let json: Value = serde_json::from_slice(bytes).unwrap();
        let buffers = json["buffers"]
            .as_array()
            .into_iter()
            .flatten()
            .map(|b| data_uri(b["uri"].as_str().expect("fixtures embed their buffers")))
            .collect();
        Gltf { json, buffers }
    }

    /// Accessor `a` as one `Vec<f64>` per element (normalised integers as their float values).
    fn accessor(&self, a: usize) -> Vec<Vec<f64>> {
        let acc = &self.json["accessors"][a];
        let count = acc["count"].as_u64().unwrap() as usize;
        let comps = match acc["type"].as_str().unwrap() {
            "SCALAR" => 1,
            "VEC2" => 2,
            "VEC3" => 3,
            "VEC4" | "MAT2" => 4,
            "MAT3" => 9,
            "MAT4" => 16,
            t => panic!("type {t}"),
        };
        let ctype = acc["componentType"].as_u64().unwrap();
        let normalized = acc["normalized"].as_bool().unwrap_or(false);
        let mut out = vec![vec![0.0; comps]; count];
        if let Some(v) = acc.get("bufferView") {
            let view = self.view(v.as_u64().unwrap() as usize);
            let stride = self.json["bufferViews"][v.as_u64().unwrap() as usize]["byteStride"]
                .as_u64()
                .map_or(comps * size_of(ctype), |s| s as usize);
            let base = acc["byteOffset"].as_u64().unwrap_or(0) as usize;
            for (i, e) in out.iter_mut().enumerate() {
                for (c, x) in e.iter_mut().enumerate() {
                    *x = component(
                        view,
                        base + i * stride + c * size_of(ctype),
                        ctype,
                        normalized,
                    );
                }
            }
        }
        if let Some(s) = acc.get("sparse") {
            let n = s["count"].as_u64().unwrap() as usize;
            let iv = self.view(s["indices"]["bufferView"].as_u64().unwrap() as usize);
            let ioff = s["indices"]["byteOffset"].as_u64().unwrap_or(0) as usize;
            let ict = s["indices"]["componentType"].as_u64().unwrap();
            let vv = self.view(s["values"]["bufferView"].as_u64().unwrap() as usize);
            let voff = s["values"]["byteOffset"].as_u64().unwrap_or(0) as usize;
            for k in 0..n {
                let i = component(iv, ioff + k * size_of(ict), ict, false) as usize;
                for c in 0..comps {
                    let at = voff + (k * comps + c) * size_of(ctype);
                    out[i][c] = component(vv, at, ctype, normalized);
                }
            }
        }
        out
    }

    fn view(&self, v: usize) -> &[u8] {
        let view = &self.json["bufferViews"][v];
        let buf = &self.buffers[view["buffer"].as_u64().unwrap() as usize];
        let off = view["byteOffset"].as_u64().unwrap_or(0) as usize;
        &buf[off..off + view["byteLength"].as_u64().unwrap() as usize]
    }

    /// The bytes of image `i` (data URI or bufferView).
    fn image(&self, i: usize) -> Vec<u8> {
        let img = &self.json["images"][i];
        match img.get("uri").and_then(Value::as_str) {
            Some(uri) => data_uri(uri),
            None => self
                .view(img["bufferView"].as_u64().unwrap() as usize)
                .to_vec(),
        }
    }

    /// Triangle corners of a primitive (mode 4) as vertex indices.
    fn triangles(&self, prim: &Value) -> Vec<[usize; 3]> {
        assert_eq!(prim["mode"].as_u64().unwrap_or(4), 4, "a triangle list");
        let idx: Vec<usize> = match prim.get("indices") {
            Some(i) => self
                .accessor(i.as_u64().unwrap() as usize)
                .iter()
                .map(|e| e[0] as usize)
                .collect(),
            None => (0..self
                .accessor(prim["attributes"]["POSITION"].as_u64().unwrap() as usize)
                .len())
                .collect(),
        };
        idx.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect()
    }
}

fn data_uri(uri: &str) -> Vec<u8> {
    let data = uri.split_once(";base64,").expect("a base64 data URI").1;
    base64::engine::general_purpose::STANDARD
        .decode(data)
        .unwrap()
}

fn size_of(ctype: u64) -> usize {
    match ctype {
        5120 | 5121 => 1,
        5122 | 5123 => 2,
        5125 | 5126 => 4,
        t => panic!("componentType {t}"),
    }
}

fn component(b: &[u8], at: usize, ctype: u64, normalized: bool) -> f64 {
    let (v, max) = match ctype {
        5120 => (b[at] as i8 as f64, 127.0),
        5121 => (b[at] as f64, 255.0),
        5122 => (i16::from_le_bytes([b[at], b[at + 1]]) as f64, 32767.0),
        5123 => (u16::from_le_bytes([b[at], b[at + 1]]) as f64, 65535.0),
        5125 => (
            u32::from_le_bytes(b[at..at + 4].try_into().unwrap()) as f64,
            1.0,
        ),
        5126 => (
            f32::from_le_bytes(b[at..at + 4].try_into().unwrap()) as f64,
            1.0,
        ),
        t => panic!("componentType {t}"),
    };
    if normalized && ctype != 5126 {
        (v / max).max(-1.0)
    } else {
        v
    }
}

/// `TEXCOORD_n` → `TEXCOORD_{n+1}` (the original sets under `ReplaceKeepOriginal`).
fn moved(name: &str, shift: usize) -> String {
    match name
        .strip_prefix("TEXCOORD_")
        .and_then(|n| n.parse::<usize>().ok())
    {
        Some(n) => format!("TEXCOORD_{}", n + shift),
        None => name.to_string(),
    }
}

/// Every `texCoord` in a material, with its JSON path.
fn tex_coords(v: &Value, path: String, out: &mut Vec<(String, u64)>) {
    match v {
        Value::Object(o) => {
            for (k, x) in o {
                if k == "texCoord" {
                    out.push((path.clone(), x.as_u64().unwrap()));
                } else {
                    tex_coords(x, format!("{path}/{k}"), out);
                }
            }
            // a texture reference without texCoord reads set 0
            if o.contains_key("index") && !o.contains_key("texCoord") {
                out.push((path, 0));
            }
        }
        Value::Array(a) => {
            for (i, x) in a.iter().enumerate() {
                tex_coords(x, format!("{path}/{i}"), out);
            }
        }
        _ => {}
    }
}

/// A material without its `texCoord`s (what must be equal apart from the UV set it reads).
fn without_tex_coords(v: &Value) -> Value {
    match v {
        Value::Object(o) => Value::Object(
            o.iter()
                .filter(|(k, _)| *k != "texCoord")
                .map(|(k, x)| (k.clone(), without_tex_coords(x)))
                .collect(),
        ),
        Value::Array(a) => Value::Array(a.iter().map(without_tex_coords).collect()),
        x => x.clone(),
    }
}

fn compare(name: &str, input: &Gltf, output: &Gltf, target: UvTarget) {
    let (ij, oj) = (&input.json, &output.json);
    for key in [
        "nodes",
        "scenes",
        "scene",
        "textures",
        "samplers",
        "skins",
        "cameras",
        "extensions",
        "extensionsUsed",
        "extensionsRequired",
        "extras",
        "asset",
    ] {
        assert_eq!(ij.get(key), oj.get(key), "{name}: `{key}` changed");
    }
    let images = ij["images"].as_array().map_or(0, Vec::len);
    assert_eq!(
        oj["images"].as_array().map_or(0, Vec::len),
        images,
        "{name}: images"
    );
    for i in 0..images {
        assert_eq!(input.image(i), output.image(i), "{name}: image {i} bytes");
        assert_eq!(
            ij["images"][i].get("name"),
            oj["images"][i].get("name"),
            "{name}: image {i} name"
        );
    }
    // animations: same channels, and the same keyframe data behind every sampler
    let anims = ij["animations"].as_array().cloned().unwrap_or_default();
    assert_eq!(
        oj["animations"].as_array().map_or(0, Vec::len),
        anims.len(),
        "{name}: animations"
    );
    for (a, anim) in anims.iter().enumerate() {
        assert_eq!(
            anim["channels"], oj["animations"][a]["channels"],
            "{name}: animation {a}"
        );
        for (s, smp) in anim["samplers"]
            .as_array()
            .into_iter()
            .flatten()
            .enumerate()
        {
            let out = &oj["animations"][a]["samplers"][s];
            for k in ["input", "output"] {
                let (x, y) = (smp[k].as_u64().unwrap(), out[k].as_u64().unwrap());
                assert_eq!(
                    input.accessor(x as usize),
                    output.accessor(y as usize),
                    "{name}: animation {a} sampler {s} {k}"
                );
            }
        }
    }
    let shift = usize::from(target == UvTarget::ReplaceKeepOriginal);
    let meshes = ij["meshes"].as_array().unwrap();
    assert_eq!(
        oj["meshes"].as_array().unwrap().len(),
        meshes.len(),
        "{name}: meshes"
    );
    for (m, mesh) in meshes.iter().enumerate() {
        let omesh = &oj["meshes"][m];
        assert_eq!(
            mesh.get("weights"),
            omesh.get("weights"),
            "{name}: mesh {m} weights"
        );
        assert_eq!(
            mesh.get("extras"),
            omesh.get("extras"),
            "{name}: mesh {m} extras"
        );
        let prims = mesh["primitives"].as_array().unwrap();
        assert_eq!(
            omesh["primitives"].as_array().unwrap().len(),
            prims.len(),
            "{name}: mesh {m}"
        );
        for (p, prim) in prims.iter().enumerate() {
            let at = format!("{name}: mesh {m} primitive {p}");
            let oprim = &omesh["primitives"][p];
            if prim["mode"].as_u64().unwrap_or(4) != 4 {
                // not loaded: written back as it was, reading the same data
                assert_eq!(prim, oprim, "{at}: a non-triangle primitive changed");
                continue;
            }
            for key in ["extras", "extensions"] {
                assert_eq!(prim.get(key), oprim.get(key), "{at}: `{key}`");
            }
            let sets = (0..)
                .take_while(|n| prim["attributes"].get(format!("TEXCOORD_{n}")).is_some())
                .count();
            let new = if shift == 1 { 0 } else { sets };
            let (tin, tout) = (input.triangles(prim), output.triangles(oprim));
            assert_eq!(tin.len(), tout.len(), "{at}: triangles");
            // attributes, then every morph target's
            let mut pairs = vec![(
                prim["attributes"].clone(),
                oprim["attributes"].clone(),
                "attributes".to_string(),
            )];
            for (t, target) in prim["targets"].as_array().into_iter().flatten().enumerate() {
                pairs.push((
                    target.clone(),
                    oprim["targets"][t].clone(),
                    format!("target {t}"),
                ));
            }
            for (ia, oa, what) in pairs {
                let inames: Vec<String> = ia
                    .as_object()
                    .unwrap()
                    .keys()
                    .map(|k| moved(k, shift))
                    .collect();
                let mut onames: Vec<String> = oa.as_object().unwrap().keys().cloned().collect();
                if what == "attributes" {
                    onames.retain(|k| *k != format!("TEXCOORD_{new}"));
                }
                let mut sorted = inames.clone();
                sorted.sort();
                onames.sort();
                assert_eq!(sorted, onames, "{at} {what}: attribute names");
                for (key, acc) in ia.as_object().unwrap() {
                    let before = input.accessor(acc.as_u64().unwrap() as usize);
                    let after = output.accessor(oa[moved(key, shift)].as_u64().unwrap() as usize);
                    for (f, (a, b)) in tin.iter().zip(&tout).enumerate() {
                        for k in 0..3 {
                            let (x, y) = (&before[a[k]], &after[b[k]]);
                            let same = x
                                .iter()
                                .zip(y)
                                .all(|(x, y)| (x - y).abs() <= 1e-6 * x.abs().max(1.0));
                            assert!(
                                same,
                                "{at} {what} {key}: face {f} corner {k}: {x:?} became {y:?}"
                            );
                        }
                    }
                }
            }
            // the material reads the same (moved) UV set
            if let Some(mi) = prim.get("material") {
                let before = &ij["materials"][mi.as_u64().unwrap() as usize];
                let after =
                    &oj["materials"][oprim["material"].as_u64().expect("a material") as usize];
                assert_eq!(
                    without_tex_coords(before),
                    without_tex_coords(after),
                    "{at}: material"
                );
                let (mut tb, mut ta) = (Vec::new(), Vec::new());
                tex_coords(before, String::new(), &mut tb);
                tex_coords(after, String::new(), &mut ta);
                let tb: Vec<(String, u64)> =
                    tb.into_iter().map(|(p, t)| (p, t + shift as u64)).collect();
                assert_eq!(tb, ta, "{at}: the material's texCoord");
            }
        }
    }
}

#[test]
fn export_keeps_every_accessor_material_node_and_extension() {
    let dir = root().join("tests/fixtures");
    let mut names: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().to_string())
        .filter(|n| n.ends_with(".glb") || n.ends_with(".gltf"))
        .collect();
    names.sort();
    assert!(names.len() >= 5, "{names:?}");
    for name in &names {
        let bytes = std::fs::read(dir.join(name)).unwrap();
        let asset = load(&bytes, &LoadOptions::default()).unwrap();
        let input = Gltf::parse(&bytes);
        let opts = UnwrapOptions {
            method: Method::LSCM_ALIGN,
            reseam: true, // new seams: vertices split where the file had none
            ..Default::default()
        };
        let layout = unwrap_mesh(&asset.mesh, &opts).unwrap().layout;
        for target in [UvTarget::ReplaceKeepOriginal, UvTarget::NextFree] {
            let glb = export_glb(&asset, &layout, &ExportOptions { target }).unwrap();
            compare(
                &format!("{name} ({target:?})"),
                &input,
                &Gltf::parse(&glb),
                target,
            );
        }
    }
}
