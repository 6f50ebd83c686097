//! The browser shell: the only module that knows wasm-bindgen.
//!
//! Converts JS values to and from the pure core and nothing more. Every fallible call returns
//! `Result<_, JsError>`, so bad input reaches JS as a thrown `Error` carrying the crate's
//! [`Error`](crate::Error) message ("not a glTF file: ...", "mesh 0 primitive 1 has no TEXCOORD_0", ...).
//!
//! The wasm profile builds with `panic = "abort"`: a panic cannot be caught here, so it would trap
//! the instance. Panics are bugs, never the answer to bad input; the hook installed by [`start`]
//! prints their message and location to the browser console before the trap surfaces in JS as a
//! `RuntimeError`.
//!
//! Build and use (see `build.sh`):
//! ```text
//! ./build.sh            # www/pkg/dreamuv.js + dreamuv_bg.wasm
//! import init, { metrics, version } from "./pkg/dreamuv.js";
//! await init();
//! const m = metrics(new Uint8Array(await file.arrayBuffer()));  // { pack, e_conf, islands, ... }
//! ```

use wasm_bindgen::prelude::*;

use crate::io::{self, LoadOptions};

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

/// Score the first UV set (TEXCOORD_0) of a `.glb` or self-contained `.gltf` file.
///
/// Returns a plain object with the fields of [`Metrics`](crate::Metrics)
/// (`e_conf`, `e_iso`, `overlap`, `s_rect`, `islands`, `pack`, `flipped`).
/// Throws an `Error` for bytes that are not glTF, a malformed file, or a mesh without UVs.
#[wasm_bindgen]
pub fn metrics(glb_bytes: &[u8]) -> Result<JsValue, JsError> {
    let asset = io::load(glb_bytes, &LoadOptions::default()).map_err(js_error)?;
    let mesh = &asset.mesh;
    let layout = mesh.uv_layout(0).map_err(js_error)?;
    let m = crate::metrics::evaluate(&mesh.positions, &mesh.faces, &layout.uv, &layout.faces);
    serde_wasm_bindgen::to_value(&m).map_err(|e| JsError::new(&e.to_string()))
}

fn js_error(e: crate::Error) -> JsError {
    JsError::new(&e.to_string())
}
