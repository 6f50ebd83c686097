//! Layout images (feature `render`, on by default; needs `gltf`): `renderLayout`, `renderLayoutRgba` and
//! `defaultRenderOptions`, drawn by the core's tiny-skia renderer.

use js_sys::{Object, Uint8Array};
use wasm_bindgen::prelude::*;

use std::rc::Rc;

use dreamuv::io::Asset;
use dreamuv::render::{self, Pixmap, RenderOptions};
use dreamuv::UvLayout;

use super::files::SourceOptions;
use super::{error_value, from_js_or_default, js_error, set, to_js, JsResult, Unwrapper};

/// `RenderOptions::default()` as a plain object.
#[wasm_bindgen(js_name = defaultRenderOptions)]
pub fn default_render_options() -> JsResult<JsValue> {
    to_js(&RenderOptions::default())
}

#[wasm_bindgen]
impl Unwrapper {
    /// Draw a layout as PNG bytes: the file's own UV set `options.uv_set` when `files` is given, the last
    /// [`Unwrapper::unwrap`] result when it is `null`/`undefined`. `options` are `RenderOptions`
    /// (`size`, `heat: "conformal" | "isometric"`, `heat_max`, `checker`, `seams`, `highlight`).
    #[wasm_bindgen(js_name = renderLayout)]
    pub fn render_layout(&self, files: &JsValue, options: &JsValue) -> JsResult<Uint8Array> {
        let png = render::encode_png(&*self.pixmap(files, options)?);
        Ok(Uint8Array::from(png.as_slice()))
    }

    /// [`Unwrapper::render_layout`] as straight RGBA: `{ width, height, data: Uint8ClampedArray }`, ready
    /// for `new ImageData(data, width, height)`.
    #[wasm_bindgen(js_name = renderLayoutRgba)]
    pub fn render_layout_rgba(&self, files: &JsValue, options: &JsValue) -> JsResult<JsValue> {
        let pm = self.pixmap(files, options)?;
        let out = Object::new();
        set(&out, "width", &JsValue::from(pm.width()))?;
        set(&out, "height", &JsValue::from(pm.height()))?;
        set(
            &out,
            "data",
            &js_sys::Uint8ClampedArray::from(&*render::straight_rgba(&pm)).into(),
        )?;
        Ok(out.into())
    }
}

/// The last result's layout is kept drawn at sizes up to this (a 2048² pixmap is 16 MiB), so that drawing it
/// again with the same options (the page's BMP, then its PNG) does not draw it twice.
const KEPT_SIZE: u32 = 2048;

impl Unwrapper {
    /// The layout `renderLayout*` asks for, drawn: the file's own UV set, drawn now, or the last unwrap's
    /// layout, drawn unless it was last drawn with the same options (then that pixmap, kept with the result).
    fn pixmap(&self, files: &JsValue, options: &JsValue) -> JsResult<Rc<Pixmap>> {
        let render: RenderOptions = from_js_or_default(options, "render options")?;
        let src: SourceOptions = from_js_or_default(options, "render options")?;
        let draw = |asset: &Asset, layout: &UvLayout| {
            let mesh = &asset.mesh;
            render::render_layout(
                &mesh.positions,
                &mesh.faces,
                &layout.uv,
                &layout.faces,
                &render,
            )
            .map(Rc::new)
            .map_err(js_error)
        };
        if files.is_null() || files.is_undefined() {
            let last = self.last.as_ref().ok_or_else(|| {
                error_value(
                    "nothing to draw: call unwrap() first, or pass the file to draw its own UVs",
                )
            })?;
            if let Some((opts, pm)) = &*last.drawn.borrow() {
                if *opts == render {
                    return Ok(pm.clone());
                }
            }
            let pm = draw(&last.asset, &last.layout)?;
            let kept = (render.size <= KEPT_SIZE).then(|| (render.clone(), pm.clone()));
            last.drawn.replace(kept);
            Ok(pm)
        } else {
            let asset = self.asset(files, options)?;
            let layout = asset.mesh.uv_layout(src.uv_set).map_err(js_error)?;
            draw(&asset, &layout)
        }
    }
}
