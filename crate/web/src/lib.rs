//! `dreamuv-web`, the browser shell of [`dreamuv`]: the only package that knows wasm-bindgen. It builds
//! to `www/pkg/dreamuv.js` + `dreamuv_bg.wasm` (`./build.sh wasm`), the module the page's worker runs; on
//! other targets the library is empty.
//!
//! Converts JS values to and from the pure core and nothing more: options and small results go through
//! serde-wasm-bindgen (so JS sees the same field names and defaults as the CLI and the results files), big
//! arrays as typed arrays. Every fallible call returns an `Err` that JS receives as a thrown `Error` carrying
//! the crate's [`Error`](dreamuv::Error) message ("not a glTF file: ...", "mesh 0 primitive 1 has no
//! TEXCOORD_0", ...).
//!
//! | JS | what |
//! |---|---|
//! | `new Unwrapper(weights?)` | an unwrapper; `weights` (model bytes) is optional and not used by the classical methods |
//! | `u.unwrap(files, options?, onProgress?)` | new UVs: `{ glb, uv, charts, metrics, warnings, method, faces }` |
//! | `u.unwrapArrays({ positions, indices }, options?, onProgress?)` | new UVs for plain arrays, as xatlas: `{ uvs, indices, vertexMap, charts, metrics, warnings, method }` ([`dreamuv::indexed`]) |
//! | `u.repack(options?, onProgress?)` | the last unwrap packed again with `options.pack` (nothing flattened again) |
//! | `u.compare(files, options?, onProgress?)` | metrics of the file's own UVs and of every classical method |
//! | `u.evaluate(files, options?)` | metrics of the file's own UV set (`options.uv_set`, default 0) |
//! | `u.renderLayout(files \| null, options?)` | PNG bytes of a layout: the file's own UVs, or the last unwrap for `null` |
//! | `u.renderLayoutRgba(files \| null, options?)` | the same as `{ width, height, data: Uint8ClampedArray }` |
//! | `u.meshData(files)` | triangles for a 3D view: positions, indices, per-corner normals and UVs |
//! | `u.defaultOptions()`, `u.methods()` | this unwrapper's defaults (`model+rectify` with weights) and method names |
//! | `defaultOptions()`, `defaultRenderOptions()`, `methods()` | `UnwrapOptions::default()`, `RenderOptions::default()`, the classical method names |
//! | `metrics(bytes)`, `version()` | the file's own UV metrics in one call; the crate version |
//!
//! `files` is a `Uint8Array` (a `.glb` or self-contained `.gltf`), or a `Map` / plain object from file name
//! to `Uint8Array` for a `.gltf` with its `.bin` buffers and textures (names relative to one another, as in
//! a dropped folder). The model file among them is the one `.glb`/`.gltf` (or `options.main`,
//! [`io::main_file`]); [`io::load_files`] resolves the rest and embeds the external images found among the
//! files, so the exported GLB is self-contained and the same as the CLI's for the same folder.
//!
//! UVs returned to JS are per face corner (6 floats per face, in the order of the mesh's faces), **v up**
//! as in the rest of the crate (glTF's `1 - v` is applied only inside the exported GLB).
//!
//! The wasm profile builds with `panic = "abort"`: a panic cannot be caught here, so it would trap the
//! instance. Panics are bugs, never the answer to bad input; the hook installed by [`start`] prints their
//! message to the console, and the page's worker reports the trap and starts a fresh instance.
//!
//! Build and use (see `build.sh`):
//! ```text
//! ./build.sh wasm       # www/pkg/dreamuv.js + dreamuv_bg.wasm
//! import init, { Unwrapper } from "./pkg/dreamuv.js";
//! await init();
//! const out = new Unwrapper().unwrap(bytes, { method: "lscm+align" }, (p) => console.log(p.stage));
//! ```
#![cfg(target_arch = "wasm32")]
#![warn(missing_docs)]

use std::collections::HashMap;

use js_sys::{Array, Float32Array, Function, Object, Reflect, Uint32Array, Uint8Array};
use serde::{Deserialize, Serialize};
use wasm_bindgen::prelude::*;
use wasm_bindgen::JsCast;

use dreamuv::glam::{Vec2, Vec3};
use dreamuv::io::{self, Asset, ExportOptions, LoadOptions, UvTarget};
use dreamuv::render::{self, RenderOptions};
use dreamuv::unwrap::{self, Control, Method, UnwrapOptions};
use dreamuv::UvLayout;

/// Errors cross the boundary as JS values: a crate error becomes an `Error`, and an exception thrown by a
/// progress callback passes through untouched.
type JsResult<T> = std::result::Result<T, JsValue>;

/// Runs once when the module is instantiated (`init` / `initSync`): route panic messages to
/// `console.error`, since `panic = "abort"` leaves no other trace of them.
#[wasm_bindgen(start)]
pub fn start() {
    console_error_panic_hook::set_once();
}

/// The crate version, e.g. `"0.1.0"`.
#[wasm_bindgen]
pub fn version() -> String {
    env!("CARGO_PKG_VERSION").to_string()
}

/// `UnwrapOptions::default()` as a plain object (the defaults the CLI shows), plus the shell's own options:
/// `load` (the input caps, `LoadOptions::BROWSER`: `max_triangles`, `max_vertices`, `max_bytes`), `uv_target`.
#[wasm_bindgen(js_name = defaultOptions)]
pub fn default_options() -> JsResult<JsValue> {
    page_options(UnwrapOptions::default())
}

/// `RenderOptions::default()` as a plain object.
#[wasm_bindgen(js_name = defaultRenderOptions)]
pub fn default_render_options() -> JsResult<JsValue> {
    to_js(&RenderOptions::default())
}

/// The method names `options.method` accepts, in table order (`"gt"` is the file's own layout).
#[wasm_bindgen]
pub fn methods() -> Array {
    Method::CLASSICAL
        .iter()
        .map(|m| JsValue::from_str(&m.name()))
        .collect()
}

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

/// What `defaultOptions()` shows: the unwrap options with the shell's own (`load`, `uv_target`).
#[derive(Serialize)]
struct PageOptions {
    #[serde(flatten)]
    unwrap: UnwrapOptions,
    load: LoadOptions,
    uv_target: &'static str,
}

fn page_options(unwrap: UnwrapOptions) -> JsResult<JsValue> {
    to_js(&PageOptions {
        unwrap,
        load: LoadOptions::BROWSER,
        uv_target: "replace",
    })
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
struct SourceOptions {
    /// The file's UV set to score or draw. Default 0.
    uv_set: usize,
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
struct Last {
    asset: Asset,
    layout: UvLayout,
    /// The flattened islands, packed again by `repack`.
    flat: unwrap::Flattened,
}

/// Unwraps glTF files into new UV layouts, scores and draws them.
///
/// Constructed from optional model weights (`new Unwrapper()` or `new Unwrapper(bytes)`); the classical
/// methods need none. Holds the last unwrap so its layout can be drawn again with other options.
#[wasm_bindgen]
pub struct Unwrapper {
    model: Option<dreamuv::learned::Model>,
    last: Option<Last>,
}

#[wasm_bindgen]
impl Unwrapper {
    /// A new unwrapper. `weights` are model weight bytes; `undefined` (or empty) means the classical
    /// methods only.
    /// Throws when the bytes are not weights written by `dreamuv train`.
    #[wasm_bindgen(constructor)]
    pub fn new(weights: Option<Vec<u8>>) -> JsResult<Unwrapper> {
        let model = match weights.filter(|w| !w.is_empty()) {
            Some(w) => Some(dreamuv::learned::Model::from_safetensors(&w, None).map_err(js_error)?),
            None => None,
        };
        Ok(Unwrapper { model, last: None })
    }

    /// Whether model weights were given (the learned methods are available).
    #[wasm_bindgen(getter, js_name = hasWeights)]
    pub fn has_weights(&self) -> bool {
        self.model.is_some()
    }

    /// The defaults for this unwrapper: `defaultOptions()` with the method users get when they do not
    /// choose (`model+rectify` with weights, else `lscm+align`; the CLI's `--method auto`).
    #[wasm_bindgen(js_name = defaultOptions)]
    pub fn default_options(&self) -> JsResult<JsValue> {
        page_options(UnwrapOptions {
            method: Method::default_for(self.model.is_some()),
            ..Default::default()
        })
    }

    /// The method names this unwrapper accepts, in table order: `methods()` plus the learned ones when it has
    /// weights.
    pub fn methods(&self) -> Array {
        self.available()
            .iter()
            .map(|m| JsValue::from_str(&m.name()))
            .collect()
    }

    fn available(&self) -> Vec<Method> {
        Method::CLASSICAL
            .into_iter()
            .chain(self.model.iter().flat_map(|_| Method::LEARNED))
            .collect()
    }

    /// Unwrap `files` with `options` (an `UnwrapOptions` object, any field may be left out, plus `main`
    /// and `uv_target: "replace" | "next-free" | "overwrite"`).
    ///
    /// `onProgress({ stage, done, total })` is called as the work advances; stages in order: `parse`,
    /// `charts`, `flatten`, `pack`, `export`, `metrics`. An exception it throws aborts the unwrap and is
    /// rethrown.
    ///
    /// Returns `{ glb: Uint8Array, uv: Float32Array (6 per face, v up), charts: [{ id, faces, method,
    /// fallback }], metrics, warnings: [string], method, faces }`.
    pub fn unwrap(
        &mut self,
        files: &JsValue,
        options: &JsValue,
        on_progress: Option<Function>,
    ) -> JsResult<JsValue> {
        let progress = Progress(on_progress.as_ref());
        let opts: UnwrapOptions = from_js_or_default(options, "options")?;
        let shell: ShellOptions = from_js_or_default(options, "options")?;
        if opts.method == Method::GT {
            return Err(error_value(
                "method gt is the file's own layout; pick a method that unwraps (lscm, lscm+align, harmonic)",
            ));
        }
        progress.report("parse", 0, 1)?;
        let asset = load_asset(files, options)?;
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
    /// `onProgress` sees the stages `pack`, `export`, `metrics`. Throws when nothing was unwrapped yet.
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
}

impl Unwrapper {
    /// Reads `key` of `obj` as a typed array's values (`Float32Array` / `Uint32Array`, or any array-like of
    /// numbers).
    fn numbers(obj: &JsValue, key: &str) -> JsResult<Option<JsValue>> {
        let v = Reflect::get(obj, &JsValue::from_str(key))
            .map_err(|_| error_value(&format!("mesh.{key} cannot be read")))?;
        Ok((!v.is_undefined() && !v.is_null()).then_some(v))
    }
}

#[wasm_bindgen]
impl Unwrapper {
    /// Unwrap a mesh given as arrays, as xatlas offers it: `mesh` is `{ positions, indices }`
    /// (`Float32Array`, three per vertex; `Uint32Array` / `Uint16Array` or any array of integers, three per
    /// triangle, counter-clockwise; other attributes stay with the caller and follow `vertexMap`), `options`
    /// the `unwrap` options (new seams are always cut). `onProgress` as for `unwrap`, without `parse` and
    /// `export`.
    ///
    /// Returns `{ uvs: Float32Array (2 per new vertex, v up), indices: Uint32Array (3 per triangle, in the
    /// input's order), vertexMap: Uint32Array (new vertex -> input vertex), charts, metrics, warnings, method }`.
    /// Throws naming `positions` or `indices` for arrays of the wrong length, an index past the vertices or a
    /// non-finite coordinate.
    #[wasm_bindgen(js_name = unwrapArrays)]
    pub fn unwrap_arrays(
        &mut self,
        mesh: &JsValue,
        options: &JsValue,
        on_progress: Option<Function>,
    ) -> JsResult<JsValue> {
        let progress = Progress(on_progress.as_ref());
        let opts: UnwrapOptions = from_js_or_default(options, "options")?;
        if opts.method == Method::GT {
            return Err(error_value(
                "method gt is a file's own layout; arrays have none: pick a method that unwraps",
            ));
        }
        if !mesh.is_object() {
            return Err(error_value("unwrapArrays needs { positions, indices }"));
        }
        let positions = Self::numbers(mesh, "positions")?
            .ok_or_else(|| error_value("mesh.positions is missing"))?;
        let indices = Self::numbers(mesh, "indices")?
            .ok_or_else(|| error_value("mesh.indices is missing"))?;
        let positions: Vec<f32> = Float32Array::new(&positions).to_vec();
        let indices: Vec<u32> = match indices.dyn_ref::<Uint32Array>() {
            Some(a) => a.to_vec(),
            None => {
                let all = Array::from(&indices);
                let mut out = Vec::with_capacity(all.length() as usize);
                for v in all.iter() {
                    match v.as_f64() {
                        Some(x) if x >= 0.0 && x.fract() == 0.0 && x <= u32::MAX as f64 => {
                            out.push(x as u32)
                        }
                        _ => {
                            return Err(error_value(
                                "mesh.indices holds a value that is not a vertex index",
                            ))
                        }
                    }
                }
                out
            }
        };
        let mut thrown: Option<JsValue> = None;
        let result = dreamuv::indexed::unwrap_arrays_with(
            &positions,
            &indices,
            &opts,
            self.model.as_ref(),
            &mut |stage, done, total| {
                keep_thrown(
                    &mut thrown,
                    progress.report(stage.name(), done as u32, total as u32),
                )
            },
        );
        let dreamuv::indexed::ArraysUnwrap {
            arrays,
            unwrapped: out,
            metrics: m,
        } = rethrow(result, thrown)?;
        let result = Object::new();
        set(
            &result,
            "uvs",
            &Float32Array::from(arrays.uvs.as_slice()).into(),
        )?;
        set(
            &result,
            "indices",
            &Uint32Array::from(arrays.indices.as_slice()).into(),
        )?;
        set(
            &result,
            "vertexMap",
            &Uint32Array::from(arrays.vertex_map.as_slice()).into(),
        )?;
        set(&result, "charts", &to_js(&out.charts)?)?;
        set(&result, "metrics", &to_js(&m)?)?;
        set(&result, "warnings", &to_js(&out.warnings)?)?;
        set(&result, "method", &JsValue::from_str(&opts.method.name()))?;
        Ok(result.into())
    }
}

impl Unwrapper {
    /// Pack `flat`, export the GLB, score the layout, keep it as the last result, and build the object
    /// `unwrap` and `repack` return.
    fn finish(
        &mut self,
        asset: Asset,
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
        progress.report("export", 0, 1)?;
        let glb =
            io::export_glb(&asset, &out.layout, &ExportOptions { target }).map_err(js_error)?;
        progress.report("export", 1, 1)?;
        progress.report("metrics", 0, 1)?;
        let mesh = &asset.mesh;
        let m = dreamuv::metrics::evaluate(
            &mesh.positions,
            &mesh.faces,
            &out.layout.uv,
            &out.layout.faces,
        );
        progress.report("metrics", 1, 1)?;

        let result = Object::new();
        set(&result, "glb", &Uint8Array::from(glb.as_slice()).into())?;
        set(&result, "uv", &corner_uvs(&out.layout).into())?;
        set(&result, "charts", &to_js(&out.charts)?)?;
        set(&result, "metrics", &to_js(&m)?)?;
        set(&result, "warnings", &to_js(&warnings)?)?;
        set(&result, "method", &JsValue::from_str(&flat.method().name()))?;
        set(&result, "faces", &JsValue::from(mesh.faces.len() as u32))?;
        self.last = Some(Last {
            layout: out.layout,
            asset,
            flat,
        });
        Ok(result.into())
    }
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
        let asset = load_asset(files, options)?;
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
        let asset = load_asset(files, options)?;
        let mesh = &asset.mesh;
        let layout = mesh.uv_layout(src.uv_set).map_err(js_error)?;
        to_js(&dreamuv::metrics::evaluate(
            &mesh.positions,
            &mesh.faces,
            &layout.uv,
            &layout.faces,
        ))
    }

    /// Draw a layout as PNG bytes: the file's own UV set `options.uv_set` when `files` is given, the last
    /// [`Unwrapper::unwrap`] result when it is `null`/`undefined`. `options` are `RenderOptions`
    /// (`size`, `heat: "conformal" | "isometric"`, `heat_max`, `checker`, `seams`, `highlight`).
    #[wasm_bindgen(js_name = renderLayout)]
    pub fn render_layout(&self, files: &JsValue, options: &JsValue) -> JsResult<Uint8Array> {
        let png = self.with_layout(files, options, render::render_png)?;
        Ok(Uint8Array::from(png.as_slice()))
    }

    /// [`Unwrapper::render_layout`] as straight RGBA: `{ width, height, data: Uint8ClampedArray }`, ready
    /// for `new ImageData(data, width, height)`.
    #[wasm_bindgen(js_name = renderLayoutRgba)]
    pub fn render_layout_rgba(&self, files: &JsValue, options: &JsValue) -> JsResult<JsValue> {
        let pm = self.with_layout(files, options, render::render_layout)?;
        let mut data = Vec::with_capacity(pm.data().len());
        for p in pm.pixels() {
            let c = p.demultiply();
            data.extend_from_slice(&[c.red(), c.green(), c.blue(), c.alpha()]);
        }
        let out = Object::new();
        set(&out, "width", &JsValue::from(pm.width()))?;
        set(&out, "height", &JsValue::from(pm.height()))?;
        set(
            &out,
            "data",
            &js_sys::Uint8ClampedArray::from(data.as_slice()).into(),
        )?;
        Ok(out.into())
    }

    /// The triangles of `files` for a 3D view: `{ positions: Float32Array (3 per welded vertex), indices:
    /// Uint32Array (3 per face), normals: Float32Array (9 per face, per corner), uv: Float32Array (6 per
    /// face, the file's TEXCOORD_0, v up) or null, faces, primitives, warnings }`.
    #[wasm_bindgen(js_name = meshData)]
    pub fn mesh_data(&self, files: &JsValue, options: &JsValue) -> JsResult<JsValue> {
        let asset = load_asset(files, options)?;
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

impl Unwrapper {
    /// Run `draw` (a `render` function: positions, faces, UVs, UV faces, options) on the layout
    /// `renderLayout*` asks for.
    fn with_layout<T>(
        &self,
        files: &JsValue,
        options: &JsValue,
        draw: impl FnOnce(
            &[Vec3],
            &[[u32; 3]],
            &[Vec2],
            &[[u32; 3]],
            &RenderOptions,
        ) -> dreamuv::Result<T>,
    ) -> JsResult<T> {
        let draw = |asset: &Asset, layout: &UvLayout, opts: &RenderOptions| {
            let mesh = &asset.mesh;
            draw(
                &mesh.positions,
                &mesh.faces,
                &layout.uv,
                &layout.faces,
                opts,
            )
        };
        let render: RenderOptions = from_js_or_default(options, "render options")?;
        let src: SourceOptions = from_js_or_default(options, "render options")?;
        if files.is_null() || files.is_undefined() {
            let last = self.last.as_ref().ok_or_else(|| {
                error_value(
                    "nothing to draw: call unwrap() first, or pass the file to draw its own UVs",
                )
            })?;
            draw(&last.asset, &last.layout, &render).map_err(js_error)
        } else {
            let asset = load_asset(files, options)?;
            let layout = asset.mesh.uv_layout(src.uv_set).map_err(js_error)?;
            draw(&asset, &layout, &render).map_err(js_error)
        }
    }
}

/// The core's answer to a progress report: go on, or, when the JS callback threw, keep its exception and stop.
fn keep_thrown(thrown: &mut Option<JsValue>, reported: JsResult<()>) -> Control {
    match reported {
        Ok(()) => Control::Continue,
        Err(e) => {
            *thrown = Some(e);
            Control::Stop
        }
    }
}

/// The result of work a progress callback may have stopped: its exception when it threw (the work then ended
/// with `Error::Cancelled`), else the work's own result.
fn rethrow<T>(r: dreamuv::Result<T>, thrown: Option<JsValue>) -> JsResult<T> {
    match thrown {
        Some(e) => Err(e),
        None => r.map_err(js_error),
    }
}

/// Reports progress to an optional JS callback.
struct Progress<'a>(Option<&'a Function>);

impl Progress<'_> {
    fn report(&self, stage: &str, done: u32, total: u32) -> JsResult<()> {
        self.report_method(stage, done, total, "")
    }

    fn report_method(&self, stage: &str, done: u32, total: u32, method: &str) -> JsResult<()> {
        let Some(f) = self.0 else { return Ok(()) };
        let event = Object::new();
        set(&event, "stage", &JsValue::from_str(stage))?;
        set(&event, "done", &JsValue::from(done))?;
        set(&event, "total", &JsValue::from(total))?;
        if !method.is_empty() {
            set(&event, "method", &JsValue::from_str(method))?;
        }
        f.call1(&JsValue::NULL, &event)?;
        Ok(())
    }
}

/// Load the model from a `Uint8Array` / `ArrayBuffer`, or from a `Map` / object of named files, with the caps
/// and the main file of `options` ([`InputOptions`]). Bytes over `load.max_bytes` are refused before they are
/// copied into wasm memory.
fn load_asset(files: &JsValue, options: &JsValue) -> JsResult<Asset> {
    let input: InputOptions = from_js_or_default(options, "options")?;
    let opts = input.load;
    if let Some(bytes) = as_bytes(files, &opts)? {
        return io::load(&bytes, &opts).map_err(js_error);
    }
    let map = read_file_map(files, &opts)?;
    let main = io::main_file(&map, input.main.as_deref()).map_err(js_error)?;
    io::load_files(main, &map, &opts).map_err(js_error)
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

fn from_js_or_default<T: serde::de::DeserializeOwned + Default>(
    v: &JsValue,
    what: &str,
) -> JsResult<T> {
    if v.is_null() || v.is_undefined() {
        return Ok(T::default());
    }
    serde_wasm_bindgen::from_value(v.clone()).map_err(|e| {
        let e = e.to_string();
        error_value(&format!(
            "invalid {what}: {}",
            e.strip_prefix("Error: ").unwrap_or(&e)
        ))
    })
}

fn to_js<T: Serialize + ?Sized>(v: &T) -> JsResult<JsValue> {
    let ser = serde_wasm_bindgen::Serializer::new()
        .serialize_maps_as_objects(true)
        .serialize_missing_as_null(true);
    v.serialize(&ser)
        .map_err(|e| error_value(&format!("internal error: {e}")))
}

fn set(obj: &Object, key: &str, value: &JsValue) -> JsResult<()> {
    Reflect::set(obj, &JsValue::from_str(key), value)?;
    Ok(())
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

fn error_value(message: &str) -> JsValue {
    JsError::new(message).into()
}

fn js_error(e: dreamuv::Error) -> JsValue {
    error_value(&e.to_string())
}
