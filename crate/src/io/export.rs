//! [`Asset`] + [`UvLayout`] → GLB.
//!
//! Steps: every original buffer is copied (4-byte aligned) into one BIN buffer and every bufferView rebased
//! onto it; each loaded primitive is rewritten over new vertices (the unique (source vertex, UV vertex)
//! pairs of its faces), its attributes and morph targets copied element by element, with new indices and
//! the new UV set; with [`UvTarget::ReplaceKeepOriginal`] the materials those primitives use get every
//! `texCoord` shifted by one (cloned first when a primitive that keeps its UVs shares them); the accessors
//! the old primitives used are dropped where nothing else refers to them (`compact.rs`).

use std::collections::{BTreeSet, HashMap, HashSet};

use serde_json::{json, Map, Value};

use super::access::{Dense, Doc, FLOAT, MESHOPT, UNSIGNED_INT, UNSIGNED_SHORT};
use super::{glb, Asset, ExportOptions, UvTarget};
use crate::{Error, Result, UvLayout};

/// `bufferView.target` for vertex data.
const ARRAY_BUFFER: u32 = 34962;
/// `bufferView.target` for indices.
const ELEMENT_ARRAY_BUFFER: u32 = 34963;

/// New data appended after the original buffers.
struct Out {
    bin: Vec<u8>,
    views: Vec<Value>,
    accessors: Vec<Value>,
    view_base: usize,
    accessor_base: usize,
}

impl Out {
    fn align(&mut self) {
        let n = self.bin.len().div_ceil(4) * 4;
        self.bin.resize(n, 0);
    }

    fn view(&mut self, bytes: &[u8], stride: Option<usize>, target: u32) -> usize {
        self.align();
        let mut v = json!({
            "buffer": 0,
            "byteOffset": self.bin.len(),
            "byteLength": bytes.len(),
            "target": target,
        });
        if let Some(s) = stride {
            v["byteStride"] = json!(s);
        }
        self.bin.extend_from_slice(bytes);
        self.views.push(v);
        self.view_base + self.views.len() - 1
    }

    fn accessor(&mut self, a: Value) -> usize {
        self.accessors.push(a);
        self.accessor_base + self.accessors.len() - 1
    }

    /// Copy the elements `verts` of `d` into a new vertex accessor (elements padded to 4 bytes).
    fn attribute(
        &mut self,
        d: &Dense,
        verts: &[u32],
        min_max: bool,
    ) -> std::result::Result<usize, String> {
        let stride = d.elem.div_ceil(4) * 4;
        let mut bytes = Vec::with_capacity(stride * verts.len());
        for &v in verts {
            let e = d
                .element(v as usize)
                .ok_or_else(|| format!("vertex {v} is past the accessor's {} elements", d.count))?;
            bytes.extend_from_slice(e);
            bytes.resize(bytes.len() + stride - d.elem, 0);
        }
        let view = self.view(&bytes, (stride != d.elem).then_some(stride), ARRAY_BUFFER);
        let mut a = json!({
            "bufferView": view,
            "componentType": d.component_type,
            "count": verts.len(),
            "type": d.type_name,
        });
        if d.normalized {
            a["normalized"] = json!(true);
        }
        if min_max {
            let mut lo = vec![f64::INFINITY; d.comps];
            let mut hi = vec![f64::NEG_INFINITY; d.comps];
            for &v in verts {
                for k in 0..d.comps {
                    let x = d.raw(v as usize, k).unwrap_or(0.0);
                    if let (Some(l), Some(h)) = (lo.get_mut(k), hi.get_mut(k)) {
                        *l = l.min(x);
                        *h = h.max(x);
                    }
                }
            }
            a["min"] = json!(lo);
            a["max"] = json!(hi);
        }
        Ok(self.accessor(a))
    }
}

/// `TEXCOORD_k` → `k`.
fn texcoord_set(name: &str) -> Option<u32> {
    name.strip_prefix("TEXCOORD_")?.parse().ok()
}

/// Shift every texture reference's `texCoord` (and KHR_texture_transform's) inside a material by one.
fn shift_texcoords(v: &mut Value, is_texture_info: bool) {
    match v {
        Value::Object(o) => {
            if is_texture_info && o.get("index").is_some_and(Value::is_u64) {
                let tc = o.get("texCoord").and_then(Value::as_u64).unwrap_or(0);
                o.insert("texCoord".into(), json!(tc + 1));
                if let Some(tt) = o
                    .get_mut("extensions")
                    .and_then(|e| e.get_mut("KHR_texture_transform"))
                    .and_then(Value::as_object_mut)
                {
                    if let Some(t) = tt.get("texCoord").and_then(Value::as_u64) {
                        tt.insert("texCoord".into(), json!(t + 1));
                    }
                }
            }
            for (k, c) in o.iter_mut() {
                shift_texcoords(c, k.ends_with("Texture") || k.ends_with("texture"));
            }
        }
        Value::Array(a) => a.iter_mut().for_each(|c| shift_texcoords(c, false)),
        _ => {}
    }
}

/// Material indices a primitive refers to (its material and KHR_materials_variants mappings).
fn material_refs(prim: &Value) -> Vec<usize> {
    let mut out: Vec<usize> = prim
        .get("material")
        .and_then(Value::as_u64)
        .map(|m| m as usize)
        .into_iter()
        .collect();
    if let Some(maps) = prim
        .pointer("/extensions/KHR_materials_variants/mappings")
        .and_then(Value::as_array)
    {
        out.extend(
            maps.iter()
                .filter_map(|m| m.get("material").and_then(Value::as_u64))
                .map(|m| m as usize),
        );
    }
    out
}

/// Point a primitive's material references through `map`.
fn remap_materials(prim: &mut Value, map: &HashMap<usize, usize>) {
    let get = |v: &Value| v.as_u64().and_then(|m| map.get(&(m as usize)).copied());
    if let Some(m) = prim.get("material").and_then(get) {
        prim["material"] = json!(m);
    }
    if let Some(maps) = prim
        .pointer_mut("/extensions/KHR_materials_variants/mappings")
        .and_then(Value::as_array_mut)
    {
        for mp in maps {
            if let Some(m) = mp.get("material").and_then(get) {
                mp["material"] = json!(m);
            }
        }
    }
}

pub(crate) fn export(asset: &Asset, layout: &UvLayout, opts: &ExportOptions) -> Result<Vec<u8>> {
    let mesh = &asset.mesh;
    let bad_layout = |reason: String| Error::InvalidOption {
        name: "layout",
        reason,
    };
    if layout.faces.len() != mesh.faces.len() {
        return Err(bad_layout(format!(
            "{} UV faces for {} mesh faces",
            layout.faces.len(),
            mesh.faces.len()
        )));
    }
    let doc = Doc {
        json: &asset.json,
        buffers: &asset.buffers,
    };
    let mut json = asset.json.clone();

    // 1. All original buffers into one, views rebased.
    let mut bin = Vec::new();
    let mut base = Vec::with_capacity(asset.buffers.len());
    for data in &asset.buffers {
        bin.resize(bin.len().div_ceil(4) * 4, 0);
        base.push(bin.len());
        bin.extend_from_slice(data);
    }
    let rebase = |v: &mut Value, what: &str| -> Result<()> {
        if !v.is_object() {
            return Err(Error::Malformed(format!("{what} is not an object")));
        }
        let b = v.get("buffer").and_then(Value::as_u64).unwrap_or(u64::MAX);
        let off = base.get(b as usize).ok_or_else(|| {
            Error::Malformed(format!("{what} refers to buffer {b}, which does not exist"))
        })?;
        let old = v.get("byteOffset").and_then(Value::as_u64).unwrap_or(0);
        v["buffer"] = json!(0);
        v["byteOffset"] = json!(old + *off as u64);
        Ok(())
    };
    if let Some(views) = json.get_mut("bufferViews").and_then(Value::as_array_mut) {
        for (i, v) in views.iter_mut().enumerate() {
            rebase(v, &format!("bufferView {i}"))?;
            for name in MESHOPT {
                if let Some(e) = v.get_mut("extensions").and_then(|e| e.get_mut(name)) {
                    rebase(e, &format!("bufferView {i} {name}"))?;
                }
            }
        }
    }
    let mut out = Out {
        bin,
        views: Vec::new(),
        accessors: Vec::new(),
        view_base: super::access::array_len(&json, "bufferViews"),
        accessor_base: super::access::array_len(&json, "accessors"),
    };

    // 2. Rewrite each loaded primitive (the accessors it used are candidates to drop afterwards).
    let mut replaced: BTreeSet<usize> = BTreeSet::new();
    let mut cache: HashMap<usize, Dense> = HashMap::new();
    let loaded: HashSet<(usize, usize)> = mesh
        .primitives
        .iter()
        .map(|p| (p.mesh, p.primitive))
        .collect();
    for (pi, info) in mesh.primitives.iter().enumerate() {
        let (m, p) = (info.mesh, info.primitive);
        let perr = |reason: String| Error::Primitive {
            mesh: m,
            primitive: p,
            reason,
        };
        let flipped = asset.sources.get(pi).is_some_and(|s| s.flipped);
        let mut ids: rustc_hash::FxHashMap<(u32, u32), u32> = Default::default();
        let mut verts: Vec<u32> = Vec::new();
        let mut uv: Vec<u8> = Vec::new();
        let mut indices: Vec<u32> = Vec::with_capacity(info.faces.len() * 3);
        for f in info.faces.clone() {
            let (Some(c), Some(l)) = (mesh.corners.get(f), layout.faces.get(f)) else {
                return Err(Error::Internal(format!(
                    "face {f} of primitive {pi} is missing"
                )));
            };
            let mut tri = [0u32; 3];
            for k in 0..3 {
                let s = mesh
                    .source
                    .get(c[k] as usize)
                    .filter(|s| s.primitive as usize == pi)
                    .ok_or_else(|| {
                        Error::Internal(format!("face {f} corner {k} is not in primitive {pi}"))
                    })?;
                let next = verts.len() as u32;
                tri[k] = *ids.entry((s.index, l[k])).or_insert_with(|| next);
                if tri[k] == next {
                    let t = layout
                        .uv
                        .get(l[k] as usize)
                        .copied()
                        .filter(|t| t.is_finite())
                        .ok_or_else(|| {
                            bad_layout(format!(
                                "face {f} uses UV vertex {}, which is missing or not finite",
                                l[k]
                            ))
                        })?;
                    verts.push(s.index);
                    uv.extend_from_slice(&t.x.to_le_bytes());
                    uv.extend_from_slice(&(1.0 - t.y).to_le_bytes());
                }
            }
            if flipped {
                tri.swap(1, 2);
            }
            indices.extend_from_slice(&tri);
        }

        let Some(prim) = json
            .pointer(&format!("/meshes/{m}/primitives/{p}"))
            .cloned()
        else {
            return Err(perr("is missing from the JSON".into()));
        };
        let attribute_maps = prim
            .get("targets")
            .and_then(Value::as_array)
            .into_iter()
            .flatten()
            .chain(prim.get("attributes"));
        replaced.extend(
            attribute_maps
                .filter_map(Value::as_object)
                .flat_map(|a| a.values())
                .chain(prim.get("indices"))
                .filter_map(Value::as_u64)
                .map(|a| a as usize),
        );
        let mut dense = |a: &Value| -> Result<Dense> {
            let a = a
                .as_u64()
                .map(|a| a as usize)
                .ok_or_else(|| perr("an attribute is not an accessor index".into()))?;
            if let Some(d) = cache.get(&a) {
                return Ok(d.clone());
            }
            let d = doc.dense(a, usize::MAX).map_err(perr)?;
            cache.insert(a, d.clone());
            Ok(d)
        };
        let rename = |name: &str| match (opts.target, texcoord_set(name)) {
            (UvTarget::ReplaceKeepOriginal, Some(k)) => format!("TEXCOORD_{}", k + 1),
            _ => name.to_string(),
        };
        let attrs = prim
            .get("attributes")
            .and_then(Value::as_object)
            .cloned()
            .unwrap_or_default();
        let overwritten = |name: &str| opts.target == UvTarget::Overwrite && name == "TEXCOORD_0";
        let mut new_attrs = Map::new();
        for (name, a) in attrs.iter().filter(|(n, _)| !overwritten(n)) {
            let d = dense(a)?;
            let acc = out
                .attribute(&d, &verts, name == "POSITION")
                .map_err(perr)?;
            new_attrs.insert(rename(name), json!(acc));
        }
        let uv_name = match opts.target {
            UvTarget::ReplaceKeepOriginal | UvTarget::Overwrite => "TEXCOORD_0".to_string(),
            UvTarget::NextFree => (0..)
                .map(|k| format!("TEXCOORD_{k}"))
                .find(|n| !attrs.contains_key(n))
                .unwrap_or_default(),
        };
        let uv_view = out.view(&uv, None, ARRAY_BUFFER);
        let uv_acc = out.accessor(json!({
            "bufferView": uv_view,
            "componentType": FLOAT,
            "count": verts.len(),
            "type": "VEC2",
        }));
        new_attrs.insert(uv_name, json!(uv_acc));

        let mut new_targets = Vec::new();
        for t in prim
            .get("targets")
            .and_then(Value::as_array)
            .into_iter()
            .flatten()
        {
            let mut nt = Map::new();
            for (name, a) in t.as_object().into_iter().flatten() {
                if overwritten(name) {
                    continue;
                }
                let d = dense(a)?;
                let acc = out
                    .attribute(&d, &verts, name == "POSITION")
                    .map_err(perr)?;
                nt.insert(rename(name), json!(acc));
            }
            new_targets.push(Value::Object(nt));
        }

        let max = indices.iter().copied().max().unwrap_or(0);
        let (ct, bytes): (u32, Vec<u8>) = if max < u32::from(u16::MAX) {
            (
                UNSIGNED_SHORT,
                indices
                    .iter()
                    .flat_map(|&i| (i as u16).to_le_bytes())
                    .collect(),
            )
        } else {
            (
                UNSIGNED_INT,
                indices.iter().flat_map(|&i| i.to_le_bytes()).collect(),
            )
        };
        let iv = out.view(&bytes, None, ELEMENT_ARRAY_BUFFER);
        let ia = out.accessor(json!({
            "bufferView": iv,
            "componentType": ct,
            "count": indices.len(),
            "type": "SCALAR",
        }));

        if let Some(pj) = json.pointer_mut(&format!("/meshes/{m}/primitives/{p}")) {
            pj["attributes"] = Value::Object(new_attrs);
            pj["indices"] = json!(ia);
            if let Some(o) = pj.as_object_mut() {
                o.remove("mode");
            }
            if !new_targets.is_empty() {
                pj["targets"] = Value::Array(new_targets);
            }
        }
    }

    // 3. Materials follow the shifted sets.
    if opts.target == UvTarget::ReplaceKeepOriginal {
        let mut used_loaded = BTreeSet::new();
        let mut used_other = HashSet::new();
        let nmesh = super::access::array_len(&json, "meshes");
        for m in 0..nmesh {
            let prims = json
                .pointer(&format!("/meshes/{m}/primitives"))
                .and_then(Value::as_array);
            for (p, prim) in prims.into_iter().flatten().enumerate() {
                let refs = material_refs(prim);
                if loaded.contains(&(m, p)) {
                    used_loaded.extend(refs);
                } else {
                    used_other.extend(refs);
                }
            }
        }
        let mut map = HashMap::new();
        if let Some(mats) = json.get_mut("materials").and_then(Value::as_array_mut) {
            for mat in used_loaded {
                if used_other.contains(&mat) {
                    if let Some(mut copy) = mats.get(mat).cloned() {
                        shift_texcoords(&mut copy, false);
                        mats.push(copy);
                        map.insert(mat, mats.len() - 1);
                    }
                } else if let Some(v) = mats.get_mut(mat) {
                    shift_texcoords(v, false);
                }
            }
        }
        if !map.is_empty() {
            for &(m, p) in &loaded {
                if let Some(pj) = json.pointer_mut(&format!("/meshes/{m}/primitives/{p}")) {
                    remap_materials(pj, &map);
                }
            }
        }
    }

    // 4. Images embedded as data URIs move into the BIN chunk (a GLB should not carry data URIs).
    if let Some(images) = json.get_mut("images").and_then(Value::as_array_mut) {
        for img in images.iter_mut() {
            let Some(uri) = img.get("uri").and_then(Value::as_str) else {
                continue;
            };
            let mime = uri
                .strip_prefix("data:")
                .and_then(|r| r.split([';', ',']).next())
                .filter(|m| m.starts_with("image/"))
                .map(str::to_string);
            let (Some(mime), Some(bytes)) = (mime, super::files::decode_data_uri(uri)) else {
                continue;
            };
            let align = out.bin.len().div_ceil(4) * 4;
            out.bin.resize(align, 0);
            let view = json!({"buffer": 0, "byteOffset": out.bin.len(), "byteLength": bytes.len()});
            out.bin.extend_from_slice(&bytes);
            out.views.push(view);
            let v = out.view_base + out.views.len() - 1;
            if let Some(o) = img.as_object_mut() {
                o.remove("uri");
                o.insert("bufferView".into(), json!(v));
                o.insert("mimeType".into(), json!(mime));
            }
        }
    }

    // 5. One buffer, appended views and accessors.
    out.align();
    let Out {
        bin,
        views,
        accessors,
        ..
    } = out;
    for (key, new) in [("bufferViews", views), ("accessors", accessors)] {
        match json.get_mut(key).and_then(Value::as_array_mut) {
            Some(a) => a.extend(new),
            None => json[key] = Value::Array(new),
        }
    }
    let bin = super::compact::drop_unused(&mut json, bin, &replaced);
    json["buffers"] = json!([{ "byteLength": bin.len() }]);
    let text = serde_json::to_vec(&json).map_err(|e| Error::Internal(format!("JSON: {e}")))?;
    let size = text.len() + bin.len() + 32;
    if size > u32::MAX as usize {
        return Err(Error::TooLarge {
            what: "GLB bytes",
            value: size,
            limit: u32::MAX as usize,
            option: "none (the GLB format's 4 GiB limit)",
        });
    }
    Ok(glb::write(&text, &bin))
}
