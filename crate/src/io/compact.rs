//! What an export leaves unused, dropped: the accessors the rewritten primitives used before that nothing
//! refers to any more, the buffer views only they used, and those views' bytes, so unwrapping a file again
//! does not make it grow.
//!
//! Only references this module knows are followed: primitives' attributes, indices and morph targets, skins'
//! inverse bind matrices, animation samplers' input and output, `EXT_mesh_gpu_instancing` attributes for
//! accessors; accessors (sparse parts included) and images for buffer views. A document using an extension
//! that might hold other references is left as it is (see [`SAFE_EXTENSIONS`]), and so are the buffer views
//! of a document whose views carry extensions (meshopt).

use std::collections::{BTreeSet, HashMap};

use serde_json::{json, Value};

/// Extensions known not to refer to accessors or buffer views other than through the references above.
const SAFE_EXTENSIONS: [&str; 10] = [
    "KHR_texture_transform",
    "KHR_texture_basisu",
    "KHR_lights_punctual",
    "KHR_mesh_quantization",
    "KHR_materials_variants",
    "KHR_xmp_json_ld",
    "KHR_animation_pointer",
    "EXT_texture_webp",
    "EXT_texture_avif",
    "EXT_mesh_gpu_instancing",
];

fn safe(name: &str) -> bool {
    name.starts_with("KHR_materials_") || SAFE_EXTENSIONS.contains(&name)
}

/// Every value in `json` that holds an accessor index, visited mutably.
fn accessor_refs(json: &mut Value, f: &mut dyn FnMut(&mut Value)) {
    let each = |v: Option<&mut Value>, f: &mut dyn FnMut(&mut Value)| {
        for x in v.and_then(Value::as_array_mut).into_iter().flatten() {
            f(x);
        }
    };
    let values = |v: Option<&mut Value>, f: &mut dyn FnMut(&mut Value)| {
        for (_, x) in v.and_then(Value::as_object_mut).into_iter().flatten() {
            f(x);
        }
    };
    for mesh in json
        .get_mut("meshes")
        .and_then(Value::as_array_mut)
        .into_iter()
        .flatten()
    {
        for prim in mesh
            .get_mut("primitives")
            .and_then(Value::as_array_mut)
            .into_iter()
            .flatten()
        {
            values(prim.get_mut("attributes"), f);
            if let Some(i) = prim.get_mut("indices") {
                f(i);
            }
            each(prim.get_mut("targets"), &mut |t| values(Some(t), f));
        }
    }
    for skin in json
        .get_mut("skins")
        .and_then(Value::as_array_mut)
        .into_iter()
        .flatten()
    {
        if let Some(i) = skin.get_mut("inverseBindMatrices") {
            f(i);
        }
    }
    for anim in json
        .get_mut("animations")
        .and_then(Value::as_array_mut)
        .into_iter()
        .flatten()
    {
        each(anim.get_mut("samplers"), &mut |s| {
            for key in ["input", "output"] {
                if let Some(i) = s.get_mut(key) {
                    f(i);
                }
            }
        });
    }
    for node in json
        .get_mut("nodes")
        .and_then(Value::as_array_mut)
        .into_iter()
        .flatten()
    {
        values(
            node.pointer_mut("/extensions/EXT_mesh_gpu_instancing/attributes"),
            f,
        );
    }
}

/// Where an accessor (or an image, the first) names a buffer view.
const VIEW_PATHS: [&str; 3] = [
    "/bufferView",
    "/sparse/indices/bufferView",
    "/sparse/values/bufferView",
];

/// Every value in `json` that holds a buffer view index, visited mutably.
fn view_refs(json: &mut Value, f: &mut dyn FnMut(&mut Value)) {
    for key in ["accessors", "images"] {
        for x in json
            .get_mut(key)
            .and_then(Value::as_array_mut)
            .into_iter()
            .flatten()
        {
            for path in VIEW_PATHS {
                if let Some(v) = x.pointer_mut(path) {
                    f(v);
                }
            }
        }
    }
}

/// Indices visited by `refs`.
fn used(json: &mut Value, refs: fn(&mut Value, &mut dyn FnMut(&mut Value))) -> BTreeSet<usize> {
    let mut out = BTreeSet::new();
    refs(json, &mut |v| {
        if let Some(i) = v.as_u64() {
            out.insert(i as usize);
        }
    });
    out
}

/// Remove the entries `gone` of the array `key` and renumber what `refs` visits.
fn remove(
    json: &mut Value,
    key: &str,
    gone: &BTreeSet<usize>,
    refs: fn(&mut Value, &mut dyn FnMut(&mut Value)),
) {
    let Some(items) = json.get_mut(key).and_then(Value::as_array_mut) else {
        return;
    };
    let mut map = HashMap::new();
    let old = std::mem::take(items);
    for (i, item) in old.into_iter().enumerate() {
        if !gone.contains(&i) {
            map.insert(i, items.len());
            items.push(item);
        }
    }
    refs(json, &mut |v| {
        if let Some(&n) = v.as_u64().and_then(|i| map.get(&(i as usize))) {
            *v = json!(n);
        }
    });
}

/// Drop the accessors of `candidates` (the ones the rewritten primitives used before) that nothing refers to,
/// then the buffer views only they used, and rebuild the single buffer `bin` from the views that stay (each
/// 4-byte aligned). Returns the new buffer; `json`'s `buffers[0].byteLength` is the caller's to set.
pub(crate) fn drop_unused(json: &mut Value, bin: Vec<u8>, candidates: &BTreeSet<usize>) -> Vec<u8> {
    let names = |key: &str| -> Vec<String> {
        json.get(key)
            .and_then(Value::as_array)
            .into_iter()
            .flatten()
            .filter_map(|n| n.as_str().map(str::to_string))
            .collect()
    };
    if !names("extensionsUsed")
        .iter()
        .chain(&names("extensionsRequired"))
        .all(|n| safe(n))
    {
        return bin;
    }
    let in_use = used(json, accessor_refs);
    let gone: BTreeSet<usize> = candidates.difference(&in_use).copied().collect();
    if gone.is_empty() {
        return bin;
    }
    // the views the dropped accessors read
    let mut their_views = BTreeSet::new();
    for &a in &gone {
        for path in VIEW_PATHS {
            if let Some(v) = json
                .pointer(&format!("/accessors/{a}{path}"))
                .and_then(Value::as_u64)
            {
                their_views.insert(v as usize);
            }
        }
    }
    remove(json, "accessors", &gone, accessor_refs);
    let views = json.get("bufferViews").and_then(Value::as_array);
    let range = |v: &Value| {
        let off = v.get("byteOffset").and_then(Value::as_u64).unwrap_or(0) as usize;
        let len = v.get("byteLength").and_then(Value::as_u64).unwrap_or(0) as usize;
        off.checked_add(len)
            .filter(|&end| end <= bin.len())
            .map(|end| off..end)
    };
    if views.is_none_or(|v| {
        v.iter()
            .any(|x| x.get("extensions").is_some() || range(x).is_none())
    }) {
        // compressed views, or one past the buffer: the views and bytes stay as they are
        return bin;
    }
    let still = used(json, view_refs);
    let gone_views: BTreeSet<usize> = their_views.difference(&still).copied().collect();
    remove(json, "bufferViews", &gone_views, view_refs);
    // the buffer again, from the views that stay (each range copied, 4-byte aligned)
    let mut out = Vec::with_capacity(bin.len());
    for v in json
        .get_mut("bufferViews")
        .and_then(Value::as_array_mut)
        .into_iter()
        .flatten()
    {
        let Some(r) = range(v) else { continue };
        out.resize(out.len().div_ceil(4) * 4, 0);
        v["byteOffset"] = json!(out.len());
        out.extend_from_slice(&bin[r]);
    }
    out.resize(out.len().div_ceil(4) * 4, 0);
    out
}
