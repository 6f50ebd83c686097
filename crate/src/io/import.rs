//! glTF → [`Mesh`]: container and JSON parsing, buffer resolution, scene traversal, per-primitive reading.
//!
//! The order of work keeps bad input cheap: size limits on the bytes, then the JSON, then buffers (each
//! checked against `byteLength` and `max_bytes`), then a triangle count from accessor counts alone
//! (`max_triangles`), and only then the reading of each primitive, whose failures are collected as
//! warnings instead of failing the file.

use std::collections::{HashMap, HashSet};

use glam::{Mat3, Mat4, Quat, Vec2, Vec3};
use gltf::json;
use gltf::json::mesh::{Mode, Semantic};
use gltf::json::validation::Checked;
use serde_json::Value;

use super::access::{array_len, item, Doc};
use super::files::{decode_data_uri, embed_images, resolve};
use super::{glb, Asset, LoadOptions, PrimitiveSource};
use crate::{tri_area_3d, weld_positions, Error, Mesh, PrimitiveInfo, Result, SourceVertex};

/// A mesh as the default scene instances it (first node only).
struct Instance {
    mesh: usize,
    node: Option<usize>,
    world: Mat4,
}

/// One primitive as read from the file, before welding.
struct Loaded {
    mesh: usize,
    primitive: usize,
    node: Option<usize>,
    material: Option<usize>,
    flipped: bool,
    /// Accessor element of each kept vertex (ascending).
    index: Vec<u32>,
    /// World positions of the kept vertices.
    positions: Vec<Vec3>,
    /// World normals from the file (`None` where missing or unusable).
    normals: Vec<Option<Vec3>>,
    /// TEXCOORD sets, v up, per kept vertex.
    uvs: Vec<Vec<Vec2>>,
    /// Triangles over kept vertices, front-facing in world space.
    tris: Vec<[u32; 3]>,
}

/// Load from bytes; `main` names the file for resolving relative URIs against `files`.
pub(crate) fn load(
    bytes: &[u8],
    main: &str,
    files: Option<&HashMap<String, Vec<u8>>>,
    opts: &LoadOptions,
) -> Result<Asset> {
    if bytes.is_empty() {
        return Err(Error::NotGltf("the input is empty".into()));
    }
    if bytes.len() > opts.max_bytes {
        return Err(Error::TooLarge {
            what: "file bytes",
            value: bytes.len(),
            limit: opts.max_bytes,
            option: "max_bytes",
        });
    }
    let is_glb = glb::is_glb(bytes);
    let (json_bytes, bin) = if is_glb {
        let c = glb::split(bytes)?;
        (c.json, c.bin)
    } else {
        let text = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes);
        if text.iter().find(|b| !b.is_ascii_whitespace()) != Some(&b'{') {
            return Err(Error::NotGltf(
                "neither binary glTF (magic \"glTF\") nor glTF JSON".into(),
            ));
        }
        (text, None)
    };
    let json_bytes = json_bytes
        .strip_prefix(b"\xEF\xBB\xBF")
        .unwrap_or(json_bytes);
    let mut json: Value =
        serde_json::from_slice(json_bytes).map_err(|e| Error::Malformed(format!("JSON: {e}")))?;
    if !json.is_object() {
        return Err(Error::NotGltf("the JSON is not an object".into()));
    }
    match json
        .get("asset")
        .and_then(|a| a.get("version"))
        .and_then(Value::as_str)
    {
        None => return Err(Error::NotGltf("no asset.version".into())),
        Some(v) if !v.starts_with("2.") => {
            return Err(Error::NotGltf(format!(
                "glTF version {v}; only 2.x is supported"
            )))
        }
        Some(_) => {}
    }
    // A `.gltf`'s external images go into the document, so the exported GLB carries them.
    if let (false, Some(files)) = (is_glb, files) {
        embed_images(&mut json, main, files);
    }
    let buffers = load_buffers(&json, bin, main, files, opts)?;
    let doc = Doc {
        json: &json,
        buffers: &buffers,
    };
    let mut warnings = Vec::new();
    let instances = instances(&json, &mut warnings)?;

    // Count triangles from accessor counts, before reading anything.
    let mut plan = Vec::new();
    let mut total = 0usize;
    let mut vertices = 0usize;
    for inst in &instances {
        let n = json
            .get("meshes")
            .and_then(|m| m.get(inst.mesh))
            .and_then(|m| m.get("primitives"))
            .and_then(Value::as_array)
            .map_or(0, Vec::len);
        if n == 0 {
            warnings.push(format!("mesh {} has no primitives", inst.mesh));
        }
        for p in 0..n {
            let (tris, verts) = counts(&json, inst.mesh, p);
            total = total.saturating_add(tris);
            vertices = vertices.saturating_add(verts);
            plan.push((inst, p));
        }
    }
    if total > opts.max_triangles {
        return Err(Error::TooLarge {
            what: "triangles",
            value: total,
            limit: opts.max_triangles,
            option: "max_triangles",
        });
    }
    // Vertices are bounded too (an accessor without a bufferView reads as zeros, from no data).
    if vertices > opts.max_vertices {
        return Err(Error::TooLarge {
            what: "vertices",
            value: vertices,
            limit: opts.max_vertices,
            option: "max_vertices",
        });
    }

    let mut loaded = Vec::new();
    let mut reasons = Vec::new();
    for (inst, p) in plan {
        match read_primitive(&doc, inst, p, opts, &mut warnings) {
            Ok(l) => loaded.push(l),
            Err(reason) => {
                let e = Error::Primitive {
                    mesh: inst.mesh,
                    primitive: p,
                    reason,
                };
                warnings.push(e.to_string());
                reasons.push(e.to_string());
            }
        }
    }
    if loaded.is_empty() {
        let why = if !reasons.is_empty() {
            reasons.join("; ")
        } else if array_len(&json, "meshes") == 0 {
            "the file has no meshes".to_string()
        } else {
            "the default scene instances no mesh primitives".to_string()
        };
        return Err(Error::NoGeometry(why));
    }
    let (mesh, sources) = assemble(loaded, warnings);
    Ok(Asset {
        mesh,
        json,
        buffers,
        sources,
    })
}

/// `count` of accessor `a` (from the JSON alone; 0 when unknown).
fn accessor_count(json: &Value, a: Option<&Value>) -> usize {
    a.and_then(Value::as_u64)
        .and_then(|a| json.get("accessors")?.get(usize::try_from(a).ok()?))
        .and_then(|a| a.get("count"))
        .and_then(Value::as_u64)
        .map_or(0, |c| usize::try_from(c).unwrap_or(usize::MAX))
}

/// Triangles a primitive would give and its vertex count, from accessor counts only (0 when unknown).
fn counts(json: &Value, mesh: usize, p: usize) -> (usize, usize) {
    let Some(prim) = json
        .get("meshes")
        .and_then(|m| m.get(mesh))
        .and_then(|m| m.get("primitives"))
        .and_then(|a| a.get(p))
    else {
        return (0, 0);
    };
    let verts = accessor_count(json, prim.get("attributes").and_then(|a| a.get("POSITION")));
    let count = match prim.get("indices") {
        Some(i) => accessor_count(json, Some(i)),
        None => verts,
    };
    let tris = match prim.get("mode").and_then(Value::as_u64).unwrap_or(4) {
        4 => count / 3,
        5 | 6 => count.saturating_sub(2),
        _ => 0,
    };
    (tris, verts)
}

/// Load every buffer, each cut to exactly its `byteLength`.
fn load_buffers(
    json: &Value,
    bin: Option<&[u8]>,
    main: &str,
    files: Option<&HashMap<String, Vec<u8>>>,
    opts: &LoadOptions,
) -> Result<Vec<Vec<u8>>> {
    let list = match json.get("buffers") {
        None => return Ok(Vec::new()),
        Some(Value::Array(a)) => a,
        Some(_) => return Err(Error::Malformed("buffers is not an array".into())),
    };
    let mut total = 0usize;
    let mut out = Vec::with_capacity(list.len());
    for (i, b) in list.iter().enumerate() {
        let len = b
            .get("byteLength")
            .and_then(Value::as_u64)
            .ok_or_else(|| Error::Malformed(format!("buffers[{i}] has no valid byteLength")))?;
        let len = usize::try_from(len).unwrap_or(usize::MAX);
        total = total.saturating_add(len);
        if total > opts.max_bytes {
            return Err(Error::TooLarge {
                what: "buffer bytes",
                value: total,
                limit: opts.max_bytes,
                option: "max_bytes",
            });
        }
        let uri = b.get("uri").and_then(Value::as_str);
        let fallback = super::access::MESHOPT.iter().any(|n| {
            b.get("extensions")
                .and_then(|e| e.get(*n))
                .and_then(|e| e.get("fallback"))
                .and_then(Value::as_bool)
                == Some(true)
        });
        let mut data = match (uri, bin) {
            (None, Some(bin)) if i == 0 => bin.to_vec(),
            // A meshopt fallback buffer holds no data; views onto it are refused when read.
            (None, _) if fallback || len == 0 => vec![0u8; len],
            (None, _) => {
                return Err(Error::MissingBuffer {
                    index: i,
                    uri: None,
                })
            }
            (Some(u), _) if u.starts_with("data:") => {
                decode_data_uri(u).ok_or_else(|| Error::MissingBuffer {
                    index: i,
                    uri: Some(format!("{}...", u.chars().take(40).collect::<String>())),
                })?
            }
            (Some(u), _) => files
                .and_then(|f| resolve(main, u, f))
                .cloned()
                .ok_or_else(|| Error::MissingBuffer {
                    index: i,
                    uri: Some(u.to_string()),
                })?,
        };
        if data.len() < len {
            return Err(Error::Malformed(format!(
                "buffers[{i}] holds {} bytes but its byteLength is {len}",
                data.len()
            )));
        }
        data.truncate(len);
        out.push(data);
    }
    Ok(out)
}

/// A node's local transform.
fn node_matrix(node: &json::Node) -> Mat4 {
    if let Some(m) = node.matrix {
        return Mat4::from_cols_array(&m);
    }
    let t = Vec3::from(node.translation.unwrap_or([0.0; 3]));
    let s = Vec3::from(node.scale.unwrap_or([1.0; 3]));
    let mut r = node
        .rotation
        .map_or(Quat::IDENTITY, |q| Quat::from_array(q.0));
    if r.length_squared() > 0.0 {
        r = r.normalize();
    }
    Mat4::from_scale_rotation_translation(s, r, t)
}

/// The meshes the default scene instances, each with its first node's world transform.
fn instances(json: &Value, warnings: &mut Vec<String>) -> Result<Vec<Instance>> {
    let nmesh = array_len(json, "meshes");
    let nscenes = array_len(json, "scenes");
    let scene = match json.get("scene") {
        Some(v) => Some(
            v.as_u64()
                .and_then(|s| usize::try_from(s).ok())
                .filter(|&s| s < nscenes)
                .ok_or_else(|| Error::Malformed(format!("scene {v} does not exist")))?,
        ),
        None => (nscenes > 0).then_some(0),
    };
    let Some(s) = scene else {
        return Ok((0..nmesh)
            .map(|mesh| Instance {
                mesh,
                node: None,
                world: Mat4::IDENTITY,
            })
            .collect());
    };
    let sc: json::Scene = item(json, "scenes", s).map_err(Error::Malformed)?;
    let mut stack: Vec<(usize, Mat4)> = sc
        .nodes
        .iter()
        .rev()
        .map(|n| (n.value(), Mat4::IDENTITY))
        .collect();
    let mut visited = HashSet::new();
    let mut first: HashMap<usize, usize> = HashMap::new();
    let mut out = Vec::new();
    while let Some((n, parent)) = stack.pop() {
        if !visited.insert(n) {
            warnings.push(format!(
                "node {n} is reached twice in scene {s} (a cycle or a shared child); it is used once"
            ));
            continue;
        }
        let node: json::Node = item(json, "nodes", n).map_err(Error::Malformed)?;
        let world = parent * node_matrix(&node);
        if let Some(m) = node.mesh.map(|m| m.value()) {
            if m >= nmesh {
                warnings.push(format!("node {n} refers to mesh {m}, which does not exist"));
            } else if let Some(f) = first.get(&m) {
                warnings.push(format!(
                    "mesh {m} is instanced by node {n} too; it is loaded once, with the transform of node {f}"
                ));
            } else {
                first.insert(m, n);
                out.push(Instance {
                    mesh: m,
                    node: Some(n),
                    world,
                });
            }
        }
        for c in node.children.iter().flatten().rev() {
            stack.push((c.value(), world));
        }
    }
    Ok(out)
}

/// The typed primitive `p` of mesh `m`.
pub(crate) fn primitive_item(
    json: &Value,
    m: usize,
    p: usize,
) -> std::result::Result<json::mesh::Primitive, String> {
    let v = json
        .get("meshes")
        .and_then(|a| a.get(m))
        .and_then(|a| a.get("primitives"))
        .and_then(|a| a.get(p))
        .ok_or_else(|| "does not exist".to_string())?;
    serde_json::from_str(&v.to_string()).map_err(|e| format!("is invalid: {e}"))
}

/// Read one primitive; the error string says why it cannot be used.
fn read_primitive(
    doc: &Doc,
    inst: &Instance,
    p: usize,
    opts: &LoadOptions,
    warnings: &mut Vec<String>,
) -> std::result::Result<Loaded, String> {
    let (m, max) = (inst.mesh, opts.max_bytes);
    let note = |w: &mut Vec<String>, reason: String| {
        w.push(
            Error::Primitive {
                mesh: m,
                primitive: p,
                reason,
            }
            .to_string(),
        )
    };
    let draco = doc
        .json
        .get("meshes")
        .and_then(|a| a.get(m))
        .and_then(|a| a.get("primitives"))
        .and_then(|a| a.get(p))
        .and_then(|a| a.get("extensions"))
        .and_then(|e| e.get("KHR_draco_mesh_compression"))
        .is_some();
    if draco {
        return Err("is Draco-compressed (KHR_draco_mesh_compression), which is not supported: export the file uncompressed".into());
    }
    let prim = primitive_item(doc.json, m, p)?;
    let mode = match prim.mode {
        Checked::Valid(mode) => mode,
        Checked::Invalid => return Err("has an invalid mode".into()),
    };
    let mode_name = match mode {
        Mode::Points => "POINTS",
        Mode::Lines => "LINES",
        Mode::LineLoop => "LINE_LOOP",
        Mode::LineStrip => "LINE_STRIP",
        Mode::Triangles | Mode::TriangleStrip | Mode::TriangleFan => "",
    };
    if !mode_name.is_empty() {
        return Err(format!("mode {mode_name} is not triangles; skipped"));
    }
    let pos_acc = prim
        .attributes
        .get(&Checked::Valid(Semantic::Positions))
        .ok_or("has no POSITION attribute")?
        .value();
    let pos = doc
        .dense(pos_acc, max)
        .and_then(|d| d.to_f32::<3>())
        .map_err(|e| format!("POSITION: {e}"))?;
    let n = pos.len();
    let n32 = u32::try_from(n).map_err(|_| format!("{n} vertices is too many"))?;
    let idx: Vec<u32> = match prim.indices {
        Some(a) => doc
            .dense(a.value(), max)
            .and_then(|d| d.to_u32())
            .map_err(|e| format!("indices: {e}"))?,
        None => (0..n32).collect(),
    };
    if let Some(bad) = idx.iter().position(|&i| i >= n32) {
        return Err(format!(
            "index {bad} = {} is out of range ({n} vertices)",
            idx.get(bad).copied().unwrap_or_default()
        ));
    }
    let mut tris: Vec<[u32; 3]> = Vec::new();
    match mode {
        Mode::TriangleStrip | Mode::TriangleFan => {
            let first = idx.first().copied().unwrap_or_default();
            for (i, w) in idx.windows(3).enumerate() {
                let t = match (mode, w) {
                    (Mode::TriangleStrip, &[a, b, c]) if i % 2 == 0 => [a, b, c],
                    (Mode::TriangleStrip, &[a, b, c]) => [a, c, b],
                    (_, &[_, b, c]) => [b, c, first],
                    _ => continue,
                };
                tris.push(t);
            }
            let before = tris.len();
            tris.retain(|t| !crate::mesh::repeats_vertex(t));
            if tris.len() < before {
                note(
                    warnings,
                    format!(
                        "{} degenerate strip/fan triangles (repeated indices) dropped",
                        before - tris.len()
                    ),
                );
            }
        }
        _ => {
            let chunks = idx.chunks_exact(3);
            if !chunks.remainder().is_empty() {
                note(
                    warnings,
                    format!(
                        "{} trailing indices do not make a triangle; ignored",
                        chunks.remainder().len()
                    ),
                );
            }
            tris.extend(chunks.map(|c| [c[0], c[1], c[2]]));
        }
    }
    if tris.is_empty() {
        return Err("has no triangles".into());
    }

    // Keep the referenced vertices, in file order.
    let mut local = vec![u32::MAX; n];
    for t in &tris {
        for &i in t {
            if let Some(l) = local.get_mut(i as usize) {
                *l = 0;
            }
        }
    }
    let mut index = Vec::new();
    for (i, l) in local.iter_mut().enumerate() {
        if *l == 0 {
            *l = index.len() as u32;
            index.push(i as u32);
        }
    }
    let world = inst.world;
    let mut positions = Vec::with_capacity(index.len());
    for &v in &index {
        let q = Vec3::from(pos.get(v as usize).copied().unwrap_or([f32::NAN; 3]));
        if !q.is_finite() {
            return Err(format!("position {v} is not finite ({q})"));
        }
        let w = world.transform_point3(q);
        if !w.is_finite() {
            return Err(format!(
                "position {v} is not finite after the node transform ({w})"
            ));
        }
        positions.push(w);
    }
    let flipped = world.determinant() < 0.0;
    let tris = tris
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|i| local.get(i as usize).copied().unwrap_or_default());
            if flipped {
                [a, c, b]
            } else {
                [a, b, c]
            }
        })
        .collect();

    let mut normals = vec![None; index.len()];
    if let Some(a) = prim.attributes.get(&Checked::Valid(Semantic::Normals)) {
        match doc.dense(a.value(), max).and_then(|d| d.to_f32::<3>()) {
            Ok(nrm) if nrm.len() == n => {
                let nm = Mat3::from_mat4(world).inverse().transpose();
                for (o, &v) in normals.iter_mut().zip(&index) {
                    let w = nm * Vec3::from(nrm.get(v as usize).copied().unwrap_or_default());
                    *o = w.try_normalize();
                }
            }
            Ok(nrm) => note(
                warnings,
                format!(
                    "NORMAL has {} elements for {n} vertices; normals computed",
                    nrm.len()
                ),
            ),
            Err(e) => note(warnings, format!("NORMAL: {e}; normals computed")),
        }
    }

    // Every other attribute and morph target must be readable for export to copy it.
    let raw = doc
        .json
        .pointer(&format!("/meshes/{m}/primitives/{p}"))
        .cloned()
        .unwrap_or_default();
    let targets = raw
        .get("targets")
        .and_then(Value::as_array)
        .cloned()
        .unwrap_or_default();
    let maps = std::iter::once(("", raw.get("attributes").cloned().unwrap_or_default()))
        .chain(targets.into_iter().map(|t| ("morph target ", t)));
    for (what, map) in maps {
        let Some(map) = map.as_object().cloned() else {
            return Err(format!("a {what}attribute map is not an object"));
        };
        for (name, a) in map {
            let a = a
                .as_u64()
                .and_then(|a| usize::try_from(a).ok())
                .ok_or_else(|| format!("{what}attribute {name} is not an accessor index"))?;
            let c = accessor_count(doc.json, Some(&Value::from(a)));
            if c != n {
                return Err(format!(
                    "{what}attribute {name} has {c} elements, POSITION has {n}"
                ));
            }
            doc.dense(a, max)
                .map_err(|e| format!("{what}attribute {name}: {e}"))?;
        }
    }

    let mut uvs = Vec::new();
    while let Some(a) = prim
        .attributes
        .get(&Checked::Valid(Semantic::TexCoords(uvs.len() as u32)))
    {
        let k = uvs.len();
        let t = doc
            .dense(a.value(), max)
            .and_then(|d| d.to_f32::<2>())
            .map_err(|e| format!("TEXCOORD_{k}: {e}"))?;
        if t.len() != n {
            return Err(format!(
                "TEXCOORD_{k} has {} elements, POSITION has {n}",
                t.len()
            ));
        }
        uvs.push(
            index
                .iter()
                .map(|&v| {
                    let [s, t] = t.get(v as usize).copied().unwrap_or([f32::NAN; 2]);
                    Vec2::new(s, 1.0 - t)
                })
                .collect(),
        );
    }
    Ok(Loaded {
        mesh: m,
        primitive: p,
        node: inst.node,
        material: prim.material.map(|x| x.value()),
        flipped,
        index,
        positions,
        normals,
        uvs,
        tris,
    })
}

/// The positions (`all`, the primitives' vertices in order) of the primitives without TEXCOORD sets joined
/// where they differ by rounding only ([`crate::indexed::snap_colocal`], among themselves), before the
/// bit-exact welding: such a primitive gets new seams in any case, and geometry built in code and exported
/// without UVs (a three.js sphere, a torus) repeats its seam column and poles only up to rounding, which
/// left apart is a crack and a hole that the new seams would have to work around. Primitives with UVs keep
/// exact welding (their seams are the file's). The file's own positions are what is written back.
fn join_colocal_without_uvs(loaded: &[Loaded], all: &mut [Vec3]) {
    let mut at = 0;
    let mut bare: Vec<usize> = Vec::new();
    for l in loaded {
        if l.uvs.is_empty() {
            bare.extend(at..at + l.positions.len());
        }
        at += l.positions.len();
    }
    if bare.is_empty() {
        return;
    }
    let mut p: Vec<Vec3> = bare.iter().map(|&i| all[i]).collect();
    crate::indexed::snap_colocal(&mut p);
    for (&i, q) in bare.iter().zip(p) {
        all[i] = q;
    }
}

/// Concatenate the primitives into one welded [`Mesh`].
fn assemble(loaded: Vec<Loaded>, mut warnings: Vec<String>) -> (Mesh, Vec<PrimitiveSource>) {
    let nsets = loaded.iter().map(|l| l.uvs.len()).max().unwrap_or(0);
    let nv: usize = loaded.iter().map(|l| l.index.len()).sum();
    let mut all_pos = Vec::with_capacity(nv);
    let mut source = Vec::with_capacity(nv);
    let mut corners = Vec::new();
    let mut primitives = Vec::with_capacity(loaded.len());
    let mut sources = Vec::with_capacity(loaded.len());
    let mut file_normals = Vec::with_capacity(nv);
    let mut uv_sets: Vec<Vec<Vec2>> = vec![Vec::with_capacity(nv); nsets];
    for (pi, l) in loaded.iter().enumerate() {
        let vbase = source.len();
        let fbase = corners.len();
        for (&index, &p) in l.index.iter().zip(&l.positions) {
            source.push(SourceVertex {
                primitive: pi as u32,
                index,
                position: 0,
            });
            all_pos.push(p);
        }
        file_normals.extend_from_slice(&l.normals);
        corners.extend(l.tris.iter().map(|t| t.map(|i| i + vbase as u32)));
        for (k, set) in uv_sets.iter_mut().enumerate() {
            match l.uvs.get(k) {
                Some(u) => set.extend_from_slice(u),
                None => set.extend(std::iter::repeat_n(Vec2::NAN, l.index.len())),
            }
        }
        primitives.push(PrimitiveInfo {
            mesh: l.mesh,
            primitive: l.primitive,
            node: l.node,
            material: l.material,
            vertices: vbase..source.len(),
            faces: fbase..corners.len(),
            uv_sets: l.uvs.len(),
        });
        sources.push(PrimitiveSource { flipped: l.flipped });
    }
    join_colocal_without_uvs(&loaded, &mut all_pos);
    let (ids, positions) = weld_positions(&all_pos);
    for (s, &id) in source.iter_mut().zip(&ids) {
        s.position = id;
    }
    let faces: Vec<[u32; 3]> = corners
        .iter()
        .map(|c| c.map(|v| ids.get(v as usize).copied().unwrap_or_default()))
        .collect();
    for p in &primitives {
        let zero = faces
            .get(p.faces.clone())
            .unwrap_or_default()
            .iter()
            .filter(|f| tri_area_3d(&positions, f) == 0.0)
            .count();
        if zero > 0 {
            warnings.push(
                Error::Primitive {
                    mesh: p.mesh,
                    primitive: p.primitive,
                    reason: format!(
                        "{zero} of {} triangles have zero area (kept)",
                        p.faces.len()
                    ),
                }
                .to_string(),
            );
        }
    }
    let mut mesh = Mesh {
        positions,
        faces,
        corners,
        source,
        normals: Vec::new(),
        uv_sets,
        primitives,
        warnings,
    };
    let computed = mesh.vertex_normals();
    mesh.normals = computed
        .iter()
        .zip(&file_normals)
        .map(|(c, f)| f.unwrap_or(*c))
        .collect();
    (mesh, sources)
}
