//! Layout images (feature `render`, on by default; needs `gltf`): `renderLayout`, `renderLayoutRgba` and
//! `defaultRenderOptions`, drawn by the core's tiny-skia renderer.

use js_sys::{Object, Uint8Array};
use wasm_bindgen::prelude::*;

use dreamuv::glam::{Vec2, Vec3};
use dreamuv::io::Asset;
use dreamuv::render::{self, RenderOptions};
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
            let asset = self.asset(files, options)?;
            let layout = asset.mesh.uv_layout(src.uv_set).map_err(js_error)?;
            draw(&asset, &layout, &render).map_err(js_error)
        }
    }
}
