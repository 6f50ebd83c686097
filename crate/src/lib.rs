//! # dreamuv — artist-like UV unwrapping, native and in the browser
//!
//! A map of the crate, in pipeline order (data flows one way):
//!
//! | stage | module | key items |
//! |---|---|---|
//! | glTF/GLB bytes → [`Mesh`] | [`io`] | [`io::load`], [`io::load_files`], [`io::Asset`] |
//! | mesh + UV seams → charts | [`charts`] | [`Chart`], [`charts::from_layout`] |
//! | a chart's checks, once (what every per-chart stage takes) | [`charts`] | [`Patch`], [`Patch::new`], [`Patch::surface`] |
//! | no UVs (or unflattenable charts) → new seams | [`seams`] | [`seams::segment`], [`seams::seam_layout`] |
//! | classical flatteners | [`classic`] | [`classic::lscm`], [`classic::harmonic`], [`classic::align_to_axes`] |
//! | the learned flattener | [`features`], [`model`], [`flow`], [`infer`] | [`model::FlowNet`], [`flow::sample`], [`infer::Fused`] |
//! | training (native only) | `train` | `train::Trainer` |
//! | straighten a chart's boundary | [`rectify`] | [`rectify::rectify`], [`rectify::RectifyOptions`] |
//! | no flips, no self-overlap | [`post`] | [`post::finalize`], [`post::check`], [`post::disk_map`] |
//! | unwrap a whole mesh | [`unwrap`] | [`Method`], [`UnwrapOptions`], [`unwrap::unwrap_mesh`] |
//! | score a layout | [`metrics`] | [`Metrics`], [`metrics::evaluate`] |
//! | protocols A and B over files | [`eval`] | [`eval::Table`] |
//! | draw a layout | [`render`] | [`render::render_layout`] |
//! | write glTF back | [`io`] | [`io::export_glb`] |
//!
//! Conventions: positions in model units (world space); UV with **v up**, glTF's top-left TEXCOORD origin is
//! converted on import and export. The `dreamuv` binary (`src/bin`) and the wasm shell (`wasm.rs`) are thin
//! layers over these modules.
//!
//! ```no_run
//! let bytes = std::fs::read("model.glb").unwrap();
//! let asset = dreamuv::io::load(&bytes, &dreamuv::io::LoadOptions::default()).unwrap();
//! let layout = asset.mesh.uv_layout(0).unwrap();
//! let m = dreamuv::metrics::evaluate(&asset.mesh.positions, &asset.mesh.faces, &layout.uv, &layout.faces);
//! println!("pack {:.3}", m.pack);
//! ```
#![warn(missing_docs)]

pub mod charts;
pub mod classic;
mod error;
pub mod eval;
pub mod features;
pub mod flow;
pub mod infer;
pub mod io;
mod mesh;
pub mod metrics;
pub mod model;
pub mod pack;
pub mod post;
pub mod rectify;
pub mod render;
pub mod seams;
#[cfg(not(target_arch = "wasm32"))]
pub mod train;
pub mod unwrap;
#[cfg(target_arch = "wasm32")]
mod wasm;

/// The vector types of the API (`Vec2`, `Vec3`), re-exported so callers use the same version.
pub use glam;

pub use charts::{Chart, Patch};
pub use error::{Error, Result};
pub use mesh::{
    boundary_loops, local_frame, signed_area_2d, tri_area_3d, weld_positions, Mesh, PrimitiveInfo,
    SourceVertex, UvLayout,
};
pub use metrics::Metrics;
pub use unwrap::{Method, UnwrapOptions};
