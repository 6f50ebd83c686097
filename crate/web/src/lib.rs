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
//! | `u.unwrap(files, options?, onProgress?)` (gltf) | new UVs: `{ glb, uv, charts, metrics, warnings, method, faces }` (`options.layout_only`: no `glb`, `metrics`) |
//! | `u.exportLast()` (gltf) | the last unwrap's `{ glb, metrics }`, for a result asked for with `layout_only` |
//! | `u.unwrapArrays({ positions, indices }, options?, onProgress?)` | new UVs for plain arrays, as xatlas: `{ uvs, indices, vertexMap, charts, metrics, warnings, method }` ([`dreamuv::indexed`]; `options.metrics: false`: no `metrics`) |
//! | `u.repack(options?, onProgress?)` (gltf) | the last unwrap packed again with `options.pack` (nothing flattened again) |
//! | `u.compare(files, options?, onProgress?)` (gltf) | metrics of the file's own UVs and of every classical method |
//! | `u.evaluate(files, options?)` (gltf) | metrics of the file's own UV set (`options.uv_set`, default 0) |
//! | `u.renderLayout(files \| null, options?)` (render) | PNG bytes of a layout: the file's own UVs, or the last unwrap for `null` |
//! | `u.renderLayoutRgba(files \| null, options?)` (render) | the same as `{ width, height, data: Uint8ClampedArray }` |
//! | `u.meshData(files)` (gltf) | triangles for a 3D view: positions, indices, per-corner normals and UVs |
//! | `u.defaultOptions()`, `u.methods()` | this unwrapper's defaults (method `lscm+rectify+aspect+proportions`) and method names |
//! | `defaultOptions()`, `defaultRenderOptions()` (render), `methods()` | `UnwrapOptions::default()`, `RenderOptions::default()`, the classical method names |
//! | `metrics(bytes)` (gltf), `version()` | the file's own UV metrics in one call; the crate version |
//!
//! Cargo features, both on by default: `gltf` (the rows marked so: files in, GLB out; `src/files.rs`) and
//! `render` (layout images; `src/render.rs`). Built without them (`--no-default-features`) this is the lean
//! engine the npm package's entry points load (`www/pkg/dreamuv_lean.js`): `Unwrapper` with
//! `unwrapArrays`, `defaultOptions` and `methods`, the same unwrapping and metrics in about 60% of the wasm.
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

use js_sys::{Array, Float32Array, Function, Object, Reflect, Uint32Array};
use serde::Serialize;
use wasm_bindgen::prelude::*;
use wasm_bindgen::JsCast;

use dreamuv::unwrap::{Control, Method, UnwrapOptions};

/// The heap allocator: talc instead of the standard library's dlmalloc. The engine allocates per chart and
/// per island (in a profile of the temple's unwrap in Node a tenth of the time was dlmalloc's); talc is as
/// fast within the noise, gives the same bytes out and makes the lean engine 6 KiB smaller.
#[global_allocator]
static ALLOCATOR: talc::wasm::WasmDynamicTalc = talc::wasm::new_wasm_dynamic_allocator();

#[cfg(feature = "gltf")]
mod files;
#[cfg(feature = "render")]
mod render;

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

/// The method names `options.method` accepts, in table order (`"gt"` is the file's own layout).
#[wasm_bindgen]
pub fn methods() -> Array {
    Method::CLASSICAL
        .iter()
        .map(|m| JsValue::from_str(&m.name()))
        .collect()
}

/// What `defaultOptions()` shows: the unwrap options with the shell's own (`load`, `uv_target`).
#[derive(Serialize)]
struct PageOptions {
    #[serde(flatten)]
    unwrap: UnwrapOptions,
    #[cfg(feature = "gltf")]
    load: dreamuv::io::LoadOptions,
    #[cfg(feature = "gltf")]
    uv_target: &'static str,
}

fn page_options(unwrap: UnwrapOptions) -> JsResult<JsValue> {
    to_js(&PageOptions {
        unwrap,
        #[cfg(feature = "gltf")]
        load: dreamuv::io::LoadOptions::BROWSER,
        #[cfg(feature = "gltf")]
        uv_target: "replace",
    })
}

/// Unwraps glTF files into new UV layouts, scores and draws them.
///
/// Constructed from optional model weights (`new Unwrapper()` or `new Unwrapper(bytes)`); the classical
/// methods need none. Holds the last unwrap so its layout can be drawn again with other options.
#[wasm_bindgen]
pub struct Unwrapper {
    model: Option<dreamuv::learned::Model>,
    #[cfg(feature = "gltf")]
    last: Option<files::Last>,
    #[cfg(feature = "gltf")]
    parsed: files::ParseCache,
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
        Ok(Unwrapper {
            model,
            #[cfg(feature = "gltf")]
            last: None,
            #[cfg(feature = "gltf")]
            parsed: Default::default(),
        })
    }

    /// Whether model weights were given (the learned methods are available).
    #[wasm_bindgen(getter, js_name = hasWeights)]
    pub fn has_weights(&self) -> bool {
        self.model.is_some()
    }

    /// The defaults for this unwrapper: `defaultOptions()` with the method users get when they do not
    /// choose ([`Method::RECOMMENDED`], `lscm+rectify+aspect+proportions`; the CLI's `--method auto`).
    #[wasm_bindgen(js_name = defaultOptions)]
    pub fn default_options(&self) -> JsResult<JsValue> {
        page_options(UnwrapOptions {
            method: Method::RECOMMENDED,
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
}

impl Unwrapper {
    /// `options` as [`UnwrapOptions`] (any field may be left out), a left-out `method` (absent or
    /// `undefined`) being this unwrapper's default, as `u.defaultOptions()` shows it ([`Method::RECOMMENDED`]).
    fn unwrap_options(&self, options: &JsValue) -> JsResult<UnwrapOptions> {
        let mut opts: UnwrapOptions = from_js_or_default(options, "options")?;
        let chosen = options.is_object()
            && Reflect::get(options, &JsValue::from_str("method")).is_ok_and(|m| !m.is_undefined());
        if !chosen {
            opts.method = Method::RECOMMENDED;
        }
        Ok(opts)
    }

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
    /// input's order), vertexMap: Uint32Array (new vertex -> input vertex), charts, metrics, warnings, method }`
    /// (`options.metrics: false`: without `metrics`, which take about a twentieth of a large mesh's time).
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
        let opts = self.unwrap_options(options)?;
        // `options.metrics`: score the layout (default true)
        let scored = !options.is_object()
            || Reflect::get(options, &JsValue::from_str("metrics"))
                .map_or(true, |m| m.as_bool() != Some(false));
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
        let done = rethrow(result, thrown)?;
        let m = scored.then(|| done.metrics());
        let dreamuv::indexed::ArraysUnwrap {
            arrays,
            unwrapped: out,
            ..
        } = done;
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
        if let Some(m) = m {
            set(&result, "metrics", &to_js(&m)?)?;
        }
        set(&result, "warnings", &to_js(&out.warnings)?)?;
        set(&result, "method", &JsValue::from_str(&opts.method.name()))?;
        Ok(result.into())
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

fn from_js_or_default<T: serde::de::DeserializeOwned + Default>(
    v: &JsValue,
    what: &str,
) -> JsResult<T> {
    if v.is_null() || v.is_undefined() {
        return Ok(T::default());
    }
    serde_wasm_bindgen::from_value(without_undefined(v)).map_err(|e| {
        let e = e.to_string();
        error_value(&format!(
            "invalid {what}: {}",
            e.strip_prefix("Error: ").unwrap_or(&e)
        ))
    })
}

/// `v` with the keys whose value is `undefined` left out, in it and in the plain objects it holds (`{ method:
/// undefined }` is `{}`, as JS code that spreads optional values writes it); anything else as it is.
fn without_undefined(v: &JsValue) -> JsValue {
    let plain = |o: &JsValue| {
        o.is_object()
            && !Array::is_array(o)
            && Object::get_prototype_of(o) == Object::get_prototype_of(&Object::new())
    };
    if !plain(v) {
        return v.clone();
    }
    let out = Object::new();
    for entry in Object::entries(Object::unchecked_from_js_ref(v)).iter() {
        let pair = Array::from(&entry);
        let value = pair.get(1);
        if !value.is_undefined() {
            let _ = Reflect::set(&out, &pair.get(0), &without_undefined(&value));
        }
    }
    out.into()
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

fn error_value(message: &str) -> JsValue {
    JsError::new(message).into()
}

fn js_error(e: dreamuv::Error) -> JsValue {
    error_value(&e.to_string())
}
