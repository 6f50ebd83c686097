//! The engine's glTF side (feature `gltf`, on by default): files in (`.glb`, `.gltf` with its buffers and
//! textures, as bytes or a map of named files), a GLB out, and what works on a file: `unwrap`, `repack`,
//! `compare`, `evaluate`, `meshData` and `metrics(bytes)`; an `Unwrapper`'s calls on the same bytes parse
//! them once ([`ParseCache`]). The lean engine (`--no-default-features`) leaves it out and takes plain arrays
//! only (`unwrapArrays`).

use std::cell::RefCell;
use std::collections::HashMap;
use std::rc::Rc;

use js_sys::{Array, Float32Array, Function, Object, Reflect, Uint32Array, Uint8Array};
use serde::{Deserialize, Serialize};
use wasm_bindgen::prelude::*;
use wasm_bindgen::JsCast;

use dreamuv::io::{self, Asset, ExportOptions, LoadOptions, UvTarget};
use dreamuv::unwrap::{self, Method, UnwrapOptions};
use dreamuv::UvLayout;

use super::{
    error_value, from_js_or_default, js_error, keep_thrown, rethrow, set, to_js, JsResult,
    Progress, Unwrapper,
};

/// Score the first UV set (TEXCOORD_0) of a `.glb` or self-contained `.gltf` file.
///
/// Returns a plain object with the fields of [`Metrics`](dreamuv::Metrics)
/// (`e_conf`, `e_iso`, `overlap`, `s_rect`, `islands`, `pack`, `flipped`, ...).
/// Throws an `Error` for bytes that are not glTF, a malformed file, or a mesh without UVs.
#[wasm_bindgen]
pub fn metrics(glb_bytes: &[u8]) -> JsResult<JsValue> {
    let asset = io::load(glb_bytes, &LoadOptions::default()).map_err(js_error)?;
    let mesh = &asset.mesh;
    let layout = mesh.uv_layout(0).map_err(js_error)?;
    to_js(&dreamuv::metrics::evaluate(
        &mesh.positions,
        &mesh.faces,
        &layout.uv,
        &layout.faces,
    ))
}

/// Options the shell reads besides [`UnwrapOptions`] (from the same JS object).
#[derive(Debug, Default, Deserialize)]
#[serde(default)]
struct ShellOptions {
    /// Where the new UVs go in the exported GLB.
    uv_target: TargetName,
    /// Leave the GLB and the metrics out of the result (`glb` and `metrics` are `undefined`), so the layout
    /// is back sooner; [`Unwrapper::export_last`] makes them for it afterwards. Default false.
    layout_only: bool,
}

/// How the files are read (from the same JS object as the other options).
#[derive(Debug, Deserialize)]
#[serde(default)]
struct InputOptions {
    /// Which entry of a file map is the model, when it holds several `.glb`/`.gltf` files.
    main: Option<String>,
    /// Caps on the input; default [`LoadOptions::BROWSER`].
    load: LoadOptions,
}

impl Default for InputOptions {
    fn default() -> Self {
        InputOptions {
            main: None,
            load: LoadOptions::BROWSER,
        }
    }
}

#[derive(Debug, Default, Clone, Copy, Deserialize)]
#[serde(rename_all = "kebab-case")]
enum TargetName {
    /// New UVs in TEXCOORD_0, the original sets moved up by one.
    #[default]
    Replace,
    /// New UVs in the lowest free TEXCOORD_n.
    NextFree,
    /// New UVs in TEXCOORD_0, the old TEXCOORD_0 dropped.
    Overwrite,
}

/// What `evaluate` and `renderLayout` read besides [`RenderOptions`] (from the same JS object).
#[derive(Debug, Default, Deserialize)]
#[serde(default)]
pub(crate) struct SourceOptions {
    /// The file's UV set to score or draw. Default 0.
    pub(crate) uv_set: usize,
}

/// One row of [`Unwrapper::compare`].
#[derive(Serialize)]
struct CompareRow {
    method: String,
    metrics: Option<dreamuv::Metrics>,
    error: Option<String>,
    /// Wall time of the unwrap (or of reading the layout, for `gt`), in milliseconds.
    ms: f64,
    charts: usize,
    fallbacks: usize,
}

/// The last unwrap, kept for `renderLayout(null, ...)`.
pub(crate) struct Last {
    pub(crate) asset: Rc<Asset>,
    /// What `renderLayout(null)` draws.
    #[cfg_attr(not(feature = "render"), allow(dead_code))]
    pub(crate) layout: UvLayout,
    /// The flattened islands, packed again by `repack`.
    flat: unwrap::Flattened,
    /// Where the new UVs go in its GLB.
    target: UvTarget,
    /// Its layout as `renderLayout*(null)` last drew it, with the options it was drawn with.
    #[cfg(feature = "render")]
    pub(crate) drawn:
        RefCell<Option<(dreamuv::render::RenderOptions, Rc<dreamuv::render::Pixmap>)>>,
}

#[wasm_bindgen]
impl Unwrapper {
    /// Unwrap `files` with `options` (an `UnwrapOptions` object, any field may be left out, a left-out
    /// `method` being this unwrapper's default as `defaultOptions()` shows it, plus `main` and `uv_target:
    /// "replace" | "next-free" | "overwrite"`).
    ///
    /// `onProgress({ stage, done, total })` is called as the work advances; stages in order: `parse`,
    /// `charts`, `flatten`, `pack`, `export`, `metrics` (the last two not with `layout_only`). An exception
    /// it throws aborts the unwrap and is rethrown.
    ///
    /// Returns `{ glb: Uint8Array, uv: Float32Array (6 per face, v up), charts: [{ id, faces, method,
    /// fallback }], metrics, warnings: [string], method, faces }`; with `options.layout_only`, `glb` and
    /// `metrics` are left out (`exportLast()` makes them).
    pub fn unwrap(
        &mut self,
        files: &JsValue,
        options: &JsValue,
        on_progress: Option<Function>,
    ) -> JsResult<JsValue> {
        let progress = Progress(on_progress.as_ref());
        let opts = self.unwrap_options(options)?;
        let shell: ShellOptions = from_js_or_default(options, "options")?;
        if opts.method == Method::GT {
            return Err(error_value(
                "method gt is the file's own layout; pick a method that unwraps (lscm, lscm+align, harmonic)",
            ));
        }
        progress.report("parse", 0, 1)?;
        let asset = self.asset(files, options)?;
        progress.report("parse", 1, 1)?;
        // a progress callback that throws stops the unwrap; its exception is rethrown
        let mut thrown: Option<JsValue> = None;
        let flat = unwrap::flatten(
            &asset.mesh,
            &opts,
            self.model.as_ref(),
            &mut |stage, done, total| {
                keep_thrown(
                    &mut thrown,
                    progress.report(stage.name(), done as u32, total as u32),
                )
            },
        );
        let flat = rethrow(flat, thrown)?;
        self.last = None;
        self.finish(asset, flat, &opts.pack, shell, &progress)
    }

    /// Pack the last [`Unwrapper::unwrap`] result again with `options.pack` (padding, resolution, rotate, shapes,
    /// stack) and `options.uv_target`, without flattening again; returns what `unwrap` returns.
    /// `onProgress` sees the stages `pack`, `export`, `metrics` (the last two not with `layout_only`). Throws
    /// when nothing was unwrapped yet.
    pub fn repack(
        &mut self,
        options: &JsValue,
        on_progress: Option<Function>,
    ) -> JsResult<JsValue> {
        let progress = Progress(on_progress.as_ref());
        let opts: UnwrapOptions = from_js_or_default(options, "options")?;
        let shell: ShellOptions = from_js_or_default(options, "options")?;
        let last = self
            .last
            .take()
            .ok_or_else(|| error_value("nothing to pack again: call unwrap() first"))?;
        self.finish(last.asset, last.flat, &opts.pack, shell, &progress)
    }

    /// The GLB and the metrics of the last [`Unwrapper::unwrap`] or [`Unwrapper::repack`] result, as that
    /// call returns them without `layout_only`: `{ glb: Uint8Array, metrics }`. A page shows the layout
    /// first and makes these after it. Throws when nothing was unwrapped yet.
    #[wasm_bindgen(js_name = exportLast)]
    pub fn export_last(&self) -> JsResult<JsValue> {
        let last = self
            .last
            .as_ref()
            .ok_or_else(|| error_value("nothing to export: call unwrap() first"))?;
        let result = Object::new();
        set(
            &result,
            "glb",
            &export(&last.asset, &last.layout, last.target)?,
        )?;
        set(&result, "metrics", &score(&last.asset, &last.layout)?)?;
        Ok(result.into())
    }
}

impl Unwrapper {
    /// Pack `flat`, export the GLB and score the layout (unless `shell.layout_only`), keep it as the last
    /// result, and build the object `unwrap` and `repack` return.
    fn finish(
        &mut self,
        asset: Rc<Asset>,
        flat: unwrap::Flattened,
        pack: &dreamuv::pack::PackOptions,
        shell: ShellOptions,
        progress: &Progress<'_>,
    ) -> JsResult<JsValue> {
        let out = flat.pack(pack);
        progress.report("pack", 1, 1)?;
        let mut warnings = asset.mesh.warnings.clone();
        warnings.extend(out.warnings.iter().cloned());
        let target = match shell.uv_target {
            TargetName::Replace => UvTarget::ReplaceKeepOriginal,
            TargetName::NextFree => UvTarget::NextFree,
            TargetName::Overwrite => UvTarget::Overwrite,
        };
        let result = Object::new();
        if !shell.layout_only {
            progress.report("export", 0, 1)?;
            let glb = export(&asset, &out.layout, target)?;
            progress.report("export", 1, 1)?;
            progress.report("metrics", 0, 1)?;
            let metrics = score(&asset, &out.layout)?;
            progress.report("metrics", 1, 1)?;
            set(&result, "glb", &glb)?;
            set(&result, "metrics", &metrics)?;
        }
        set(&result, "uv", &corner_uvs(&out.layout).into())?;
        set(&result, "charts", &to_js(&out.charts)?)?;
        set(&result, "warnings", &to_js(&warnings)?)?;
        set(&result, "method", &JsValue::from_str(&flat.method().name()))?;
        set(
            &result,
            "faces",
            &JsValue::from(asset.mesh.faces.len() as u32),
        )?;
        self.last = Some(Last {
            layout: out.layout,
            asset,
            flat,
            target,
            #[cfg(feature = "render")]
            drawn: RefCell::new(None),
        });
        Ok(result.into())
    }
}

/// The GLB of `asset` with `layout` as its new UVs, as bytes for JS.
fn export(asset: &Asset, layout: &UvLayout, target: UvTarget) -> JsResult<JsValue> {
    let glb = io::export_glb(asset, layout, &ExportOptions { target }).map_err(js_error)?;
    Ok(Uint8Array::from(glb.as_slice()).into())
}

/// The metrics of `layout` on `asset`'s mesh, as a JS object.
fn score(asset: &Asset, layout: &UvLayout) -> JsResult<JsValue> {
    let mesh = &asset.mesh;
    to_js(&dreamuv::metrics::evaluate(
        &mesh.positions,
        &mesh.faces,
        &layout.uv,
        &layout.faces,
    ))
}

#[wasm_bindgen]
impl Unwrapper {
    /// Metrics of the file's own UVs (`gt`) and of every classical method on the same charts.
    ///
    /// Returns `[{ method, metrics, error, ms, charts, fallbacks }]` in [`methods`] order; a method that
    /// fails (for `gt`: a file without UVs) has `metrics: undefined` and the reason in `error`.
    /// `onProgress({ stage: "compare", done, total, method })` is called before each method.
    pub fn compare(
        &self,
        files: &JsValue,
        options: &JsValue,
        on_progress: Option<Function>,
    ) -> JsResult<JsValue> {
        let progress = Progress(on_progress.as_ref());
        let base: UnwrapOptions = from_js_or_default(options, "options")?;
        let asset = self.asset(files, options)?;
        let mesh = &asset.mesh;
        let methods = self.available();
        let total = methods.len() as u32;
        // a progress callback that throws stops the comparison; its exception is rethrown
        let mut thrown: Option<JsValue> = None;
        let compared = unwrap::compare(
            mesh,
            &methods,
            &base,
            self.model.as_ref(),
            &mut now_ms,
            &mut |i, _, method| {
                keep_thrown(
                    &mut thrown,
                    progress.report_method("compare", i as u32, total, &method.name()),
                )
            },
        );
        let compared = rethrow(compared, thrown)?;
        let rows: Vec<CompareRow> = compared
            .into_iter()
            .map(|c| match c.outcome {
                Ok(s) => CompareRow {
                    method: c.method.name(),
                    charts: if c.method.is_source() {
                        s.metrics.islands
                    } else {
                        s.charts
                    },
                    metrics: Some(s.metrics),
                    error: None,
                    ms: c.time,
                    fallbacks: s.fallbacks,
                },
                Err(e) => CompareRow {
                    method: c.method.name(),
                    metrics: None,
                    error: Some(e.to_string()),
                    ms: c.time,
                    charts: 0,
                    fallbacks: 0,
                },
            })
            .collect();
        progress.report_method("compare", total, total, "")?;
        to_js(&rows)
    }

    /// Metrics of the file's own UV set `options.uv_set` (default 0). Throws when the file has no such set.
    pub fn evaluate(&self, files: &JsValue, options: &JsValue) -> JsResult<JsValue> {
        let src: SourceOptions = from_js_or_default(options, "options")?;
        let asset = self.asset(files, options)?;
        let mesh = &asset.mesh;
        let layout = mesh.uv_layout(src.uv_set).map_err(js_error)?;
        to_js(&dreamuv::metrics::evaluate(
            &mesh.positions,
            &mesh.faces,
            &layout.uv,
            &layout.faces,
        ))
    }

    /// The triangles of `files` for a 3D view: `{ positions: Float32Array (3 per welded vertex), indices:
    /// Uint32Array (3 per face), normals: Float32Array (9 per face, per corner), uv: Float32Array (6 per
    /// face, the file's TEXCOORD_0, v up) or null, faces, primitives, warnings }`.
    #[wasm_bindgen(js_name = meshData)]
    pub fn mesh_data(&self, files: &JsValue, options: &JsValue) -> JsResult<JsValue> {
        let asset = self.asset(files, options)?;
        let mesh = &asset.mesh;
        let positions: Vec<f32> = mesh.positions.iter().flat_map(|p| p.to_array()).collect();
        let indices: Vec<u32> = mesh.faces.iter().flatten().copied().collect();
        let normals: Vec<f32> = mesh
            .corners
            .iter()
            .flatten()
            .flat_map(|&v| {
                mesh.normals
                    .get(v as usize)
                    .map_or([0.0, 1.0, 0.0], |n| n.to_array())
            })
            .collect();
        let out = Object::new();
        set(
            &out,
            "positions",
            &Float32Array::from(positions.as_slice()).into(),
        )?;
        set(
            &out,
            "indices",
            &Uint32Array::from(indices.as_slice()).into(),
        )?;
        set(
            &out,
            "normals",
            &Float32Array::from(normals.as_slice()).into(),
        )?;
        let uv = match mesh.uv_layout(0) {
            Ok(layout) => corner_uvs(&layout).into(),
            Err(_) => JsValue::NULL,
        };
        set(&out, "uv", &uv)?;
        set(&out, "faces", &JsValue::from(mesh.faces.len() as u32))?;
        set(
            &out,
            "primitives",
            &JsValue::from(mesh.primitives.len() as u32),
        )?;
        set(&out, "warnings", &to_js(&mesh.warnings)?)?;
        Ok(out.into())
    }
}

/// The bytes a file call was given: one file, or a map of named files.
#[derive(PartialEq)]
enum Input {
    Bytes(Vec<u8>),
    Files(HashMap<String, Vec<u8>>),
}

impl Input {
    fn len(&self) -> usize {
        match self {
            Input::Bytes(b) => b.len(),
            Input::Files(m) => m.values().map(Vec::len).sum(),
        }
    }
}

/// Inputs up to this many bytes are kept with their parsed asset (a larger one is parsed on every call, so
/// its bytes are not held twice).
const CACHED_BYTES: usize = 64 << 20;

/// The last file parsed, with the bytes and options it was parsed from: the calls a page makes on one file
/// (`meshData`, `unwrap`, `renderLayout(files)`, `compare`, `evaluate`) parse it once. A call reuses it only
/// when its bytes (every file's name and content) and its `main` and `load` options are equal to those.
#[derive(Default)]
pub(crate) struct ParseCache(RefCell<Option<Parsed>>);

struct Parsed {
    input: Input,
    main: Option<String>,
    load: LoadOptions,
    asset: Rc<Asset>,
}

impl Unwrapper {
    /// The model in `files` (a `Uint8Array` / `ArrayBuffer`, or a `Map` / object of named files) with the caps
    /// and the main file of `options` ([`InputOptions`]): the last one parsed when the input and those options
    /// are the same ([`ParseCache`]), else parsed now. Bytes over `load.max_bytes` are refused before they
    /// are copied into wasm memory.
    pub(crate) fn asset(&self, files: &JsValue, options: &JsValue) -> JsResult<Rc<Asset>> {
        let InputOptions { main, load } = from_js_or_default(options, "options")?;
        let input = match as_bytes(files, &load)? {
            Some(bytes) => Input::Bytes(bytes),
            None => Input::Files(read_file_map(files, &load)?),
        };
        if let Some(p) = &*self.parsed.0.borrow() {
            if p.input == input && p.main == main && p.load == load {
                return Ok(p.asset.clone());
            }
        }
        // the old asset goes before the new one is parsed
        self.parsed.0.replace(None);
        let asset = Rc::new(
            match &input {
                Input::Bytes(bytes) => io::load(bytes, &load),
                Input::Files(map) => io::main_file(map, main.as_deref())
                    .and_then(|name| io::load_files(name, map, &load)),
            }
            .map_err(js_error)?,
        );
        if input.len() <= CACHED_BYTES {
            self.parsed.0.replace(Some(Parsed {
                input,
                main,
                load,
                asset: asset.clone(),
            }));
        }
        Ok(asset)
    }
}

/// A `Uint8Array` / `ArrayBuffer` as a view (nothing copied yet); `None` for anything else.
fn as_array(v: &JsValue) -> Option<Uint8Array> {
    if let Some(a) = v.dyn_ref::<Uint8Array>() {
        Some(a.clone())
    } else {
        v.dyn_ref::<js_sys::ArrayBuffer>()
            .map(|b| Uint8Array::new(b))
    }
}

/// The bytes of a `Uint8Array` / `ArrayBuffer` (`None` for anything else), refused over `max_bytes` before
/// they are copied into wasm memory.
fn as_bytes(v: &JsValue, opts: &LoadOptions) -> JsResult<Option<Vec<u8>>> {
    let Some(array) = as_array(v) else {
        return Ok(None);
    };
    check_bytes("the file", array.length() as usize, opts)?;
    Ok(Some(array.to_vec()))
}

fn check_bytes(name: &str, len: usize, opts: &LoadOptions) -> JsResult<()> {
    if len > opts.max_bytes {
        return Err(error_value(&format!(
            "{name}: {}",
            dreamuv::Error::TooLarge {
                what: "bytes",
                value: len,
                limit: opts.max_bytes,
                option: "load.max_bytes",
            }
        )));
    }
    Ok(())
}

fn read_file_map(files: &JsValue, opts: &LoadOptions) -> JsResult<HashMap<String, Vec<u8>>> {
    let entries: Array = if let Some(m) = files.dyn_ref::<js_sys::Map>() {
        Array::from(&m.entries())
    } else if files.is_object() && !Array::is_array(files) {
        Object::entries(files.unchecked_ref())
    } else {
        return Err(error_value(
            "files must be a Uint8Array (a .glb or .gltf), or a Map / object from file name to Uint8Array",
        ));
    };
    let mut map = HashMap::new();
    for entry in entries.iter() {
        let pair: Array = entry.unchecked_into();
        let name = pair.get(0).as_string().unwrap_or_default();
        let array = as_array(&pair.get(1)).ok_or_else(|| {
            error_value(&format!(
                "file {name:?}: expected a Uint8Array or ArrayBuffer"
            ))
        })?;
        check_bytes(&format!("file {name:?}"), array.length() as usize, opts)?;
        map.insert(name, array.to_vec());
    }
    if map.is_empty() {
        return Err(error_value("no files given"));
    }
    Ok(map)
}

/// A layout's UVs per face corner: 6 floats per face (u0 v0 u1 v1 u2 v2), v up.
fn corner_uvs(layout: &UvLayout) -> Float32Array {
    let uv: Vec<f32> = layout
        .faces
        .iter()
        .flatten()
        .flat_map(|&i| {
            layout
                .uv
                .get(i as usize)
                .map_or([f32::NAN; 2], |p| p.to_array())
        })
        .collect();
    Float32Array::from(uv.as_slice())
}

/// Milliseconds from `performance.now()` (window or worker), or `Date.now()` where there is none.
fn now_ms() -> f64 {
    Reflect::get(&js_sys::global(), &JsValue::from_str("performance"))
        .ok()
        .filter(|p| p.is_object())
        .and_then(|p| {
            let now = Reflect::get(&p, &JsValue::from_str("now")).ok()?;
            now.dyn_ref::<Function>()?.call0(&p).ok()?.as_f64()
        })
        .unwrap_or_else(js_sys::Date::now)
}
