//! The demo page's 3D view: a mesh with a checker texture mapped by one of its UV sets, that layout's
//! seams drawn on it as lines, orbit and zoom, and one highlighted set of faces (the island under the
//! pointer in the layout view).
//!
//! A module of its own, loaded by the page's main thread, so the engine (`dreamuv`, in a worker) stays
//! free of GPU code and the page free of the model.
//!
//! | module | what it is |
//! |---|---|
//! | [`scene`] | pure: the orbit camera, per-corner vertex data from a mesh, a layout's seam segments, the checker texture with its mip chain |
//! | `gpu` (wasm32) | the wgpu renderer (mesh, then seams as screen-space quads): WebGPU where the browser has an adapter, WebGL2 (wgpu's GLES backend) where not |
//! | `web` (wasm32) | the `Viewer` class that JS sees (wasm-bindgen); errors are JS `Error`s, never panics |
//!
//! Geometry is drawn unindexed, one vertex per face corner, so UVs split at seams as they should.

pub mod scene;

#[cfg(target_arch = "wasm32")]
mod gpu;
#[cfg(target_arch = "wasm32")]
mod web;
