//! The `Viewer` class JS sees. The page wires pointer and wheel events to `rotate` / `zoom` and calls
//! `draw` with the canvas's pixel size; everything that can go wrong is a JS `Error`.

use crate::gpu::{Frame, Gpu};
use crate::scene::{Orbit, ViewMesh};
use wasm_bindgen::prelude::*;

fn js(e: String) -> JsError {
    JsError::new(&e)
}

/// A 3D view on one canvas: `await Viewer.create(canvas)`.
#[wasm_bindgen]
pub struct Viewer {
    gpu: Gpu,
    orbit: Orbit,
    mesh: Option<ViewMesh>,
    uv: Option<Vec<f32>>,
    faces: Option<Vec<u8>>,
    /// Seam segments of the current UVs.
    seam_count: u32,
    show_seams: bool,
}

#[wasm_bindgen]
impl Viewer {
    /// Start on `canvas`: WebGPU where the browser has an adapter, else WebGL2. Rejects with the reason
    /// when neither works.
    pub async fn create(canvas: web_sys::HtmlCanvasElement) -> Result<Viewer, JsError> {
        console_error_panic_hook::set_once();
        let gpu = Gpu::new(canvas).await.map_err(js)?;
        Ok(Viewer {
            gpu,
            orbit: Orbit::default(),
            mesh: None,
            uv: None,
            faces: None,
            seam_count: 0,
            show_seams: true,
        })
    }

    /// Which API draws: "WebGPU" or "WebGL2".
    #[wasm_bindgen(getter)]
    pub fn backend(&self) -> String {
        self.gpu.backend().to_string()
    }

    /// New geometry: vertex `positions` (xyz, welded: faces that share an edge share its vertices),
    /// triangle `indices`, per-corner `normals` (xyz per index). Clears the UVs, their seams and the
    /// highlight and frames the mesh.
    #[wasm_bindgen(js_name = setMesh)]
    pub fn set_mesh(
        &mut self,
        positions: &[f32],
        indices: &[u32],
        normals: &[f32],
    ) -> Result<(), JsError> {
        let mesh = ViewMesh::new(positions, indices, normals).map_err(js)?;
        self.orbit.fit(mesh.positions());
        self.mesh = Some(mesh);
        self.uv = None;
        self.faces = None;
        self.set_seams(&[])?;
        self.upload()
    }

    /// UVs per face corner (u, v each, v up), or nothing for an untextured grey mesh. Their seams (the
    /// edges whose two faces do not meet in UV) are drawn on the mesh while `showSeams` is on.
    #[wasm_bindgen(js_name = setUv)]
    pub fn set_uv(&mut self, uv: Option<Vec<f32>>) -> Result<(), JsError> {
        let old = std::mem::replace(&mut self.uv, uv);
        self.upload().inspect_err(|_| self.uv = old)?;
        let seams = match (&self.mesh, &self.uv) {
            (Some(mesh), Some(uv)) => mesh.seams(uv).map_err(js)?,
            _ => Vec::new(),
        };
        self.set_seams(&seams)
    }

    /// Number of seam segments of the current UVs (drawn or not).
    #[wasm_bindgen(getter, js_name = seamCount)]
    pub fn seam_count(&self) -> u32 {
        self.seam_count
    }

    /// Whether the seams are drawn (default on).
    #[wasm_bindgen(getter, js_name = showSeams)]
    pub fn show_seams(&self) -> bool {
        self.show_seams
    }

    /// Draw the seams or not.
    #[wasm_bindgen(setter, js_name = showSeams)]
    pub fn set_show_seams(&mut self, on: bool) {
        self.show_seams = on;
    }

    /// Faces to highlight (non-zero per face, e.g. one UV island), or nothing for none.
    #[wasm_bindgen(js_name = setHighlight)]
    pub fn set_highlight(&mut self, faces: Option<Vec<u8>>) -> Result<(), JsError> {
        let old = std::mem::replace(&mut self.faces, faces);
        self.upload().inspect_err(|_| self.faces = old)
    }

    /// Show nothing.
    pub fn clear(&mut self) -> Result<(), JsError> {
        self.mesh = None;
        self.uv = None;
        self.faces = None;
        self.set_seams(&[])?;
        self.gpu.set_vertices(&[]).map_err(js)
    }

    /// Turn the camera by a drag of (`dx`, `dy`) pixels.
    pub fn rotate(&mut self, dx: f32, dy: f32) {
        self.orbit.rotate(dx, dy);
    }

    /// Move the camera by a wheel step (`deltaY` pixels; negative is closer).
    pub fn zoom(&mut self, delta: f32) {
        self.orbit.zoom(delta);
    }

    /// Draw a frame of `width` × `height` device pixels (the canvas's size).
    pub fn draw(&mut self, width: u32, height: u32) -> Result<(), JsError> {
        let mvp = self
            .orbit
            .view_proj(width.max(1) as f32 / height.max(1) as f32)
            .to_cols_array();
        let frame = Frame {
            mvp,
            eye: self.orbit.eye().to_array(),
            textured: self.uv.is_some(),
            highlight: self.faces.is_some(),
            seams: self.show_seams,
        };
        self.gpu.draw(width, height, &frame).map_err(js)
    }

    fn set_seams(&mut self, bytes: &[u8]) -> Result<(), JsError> {
        self.seam_count = 0;
        self.gpu.set_seams(bytes).map_err(js)?;
        self.seam_count = (bytes.len() / crate::scene::SEAM_BYTES) as u32;
        Ok(())
    }

    fn upload(&mut self) -> Result<(), JsError> {
        let Some(mesh) = &self.mesh else {
            return Ok(());
        };
        let bytes = mesh
            .vertices(self.uv.as_deref(), self.faces.as_deref())
            .map_err(js)?;
        self.gpu.set_vertices(&bytes).map_err(js)
    }
}
