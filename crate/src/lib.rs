//! # dreamuv — artist-like UV unwrapping, native and in the browser
//!
//! A map of the crate, in pipeline order (data flows one way):
//!
//! | stage | module | key items |
//! |---|---|---|
//! | glTF/GLB bytes → [`Mesh`] (feature `gltf`) | [`io`] | [`io::load`], [`io::load_files`], [`io::Asset`] |
//! | a glTF's external files (main file, URIs, embedded images) | [`io`] (`files.rs`) | [`io::main_file`], [`io::external_uris`] |
//! | mesh + UV seams → charts | [`charts`] | [`Chart`], [`charts::from_layout`] |
//! | a chart's checks, once (what every per-chart stage takes) | [`charts`] | [`Patch`], [`Patch::new`], [`Patch::surface`] |
//! | no UVs (or unflattenable charts) → new seams: learned (default) or heuristic | [`seams`] | [`seams::cut`], [`seams::SeamNet`], [`seams::cut_layout`], [`seams::segment`] |
//! | classical flatteners | [`classic`] | [`classic::lscm`], [`classic::lscm_straight`], [`classic::harmonic`], [`classic::align_to_axes`] |
//! | the learned flattener (feature `learned`; its options and `features` always) | [`learned`] | [`Model`], [`learned::VelocityField`], [`learned::sample`], [`learned::features::encode`] |
//! | training: the candle network, losses, trainer (feature `train`, native only) | [`learned`] | `learned::FlowNet`, `learned::train::Trainer`, `learned::loss` |
//! | straighten a chart's boundary by fixed rules | [`rectify`] | [`rectify::rectify`], [`rectify::RectifyOptions`] |
//! | straighten the runs an artist would (learned boundary decisions, exact execution) | [`straighten`] | [`straighten::straighten`], [`straighten::BoundaryNet`], [`straighten::BoundaryGraph`] |
//! | the small edge-graph network of the seam and boundary models (training: native, `train`) | [`gnn`] | [`gnn::EdgeNet`], `gnn::train::train` |
//! | no flips, no self-overlap | [`post`] | [`post::finalize`], [`post::check`], [`post::disk_map`] |
//! | what a method is: flattener, align, rectify or straighten | [`method`] | [`Method`], [`Flattener`], [`Method::flatten_chart`] |
//! | independent work (charts, sampling batches) on several threads (feature `parallel`) | [`par`] | [`par::map`], [`par::threads`] |
//! | unwrap a whole mesh: the pipeline's stages, progress, cancellation | [`unwrap`] | [`UnwrapOptions`], [`unwrap::flatten`], [`unwrap::Flattened::pack`], [`unwrap::unwrap_mesh`], [`unwrap::compare`] |
//! | unwrap plain arrays (positions, indices) into new UVs, indices and a vertex map | [`indexed`] | [`indexed::unwrap_arrays`], [`indexed::split`] |
//! | score a layout | [`metrics`] | [`Metrics`], [`metrics::evaluate`] |
//! | a layout's seams against the artist's (protocol B) | [`metrics`] (`seams.rs`) | [`metrics::seam_scores`], [`metrics::SeamScores`], [`metrics::seam_edges`] |
//! | protocols A and B over files (native only, `gltf`) | [`eval`] | [`eval::evaluate_mesh`], [`eval::Table`] |
//! | another tool's layout of the same mesh, scored (native only) | [`eval`] | [`eval::external_layout`], [`eval::evaluate_external`] |
//! | draw a layout (feature `render`) | `render` | `render::render_layout`, `render::render_png` |
//! | write glTF back (feature `gltf`) | [`io`] | [`io::export_glb`] |
//!
//! Where each concept lives (one place each): what a method is — [`method`]; the order of the stages, progress
//! and cancellation, "score every method on one mesh" — [`unwrap`]; a glTF's external files — `io/files.rs`;
//! a chart's input checks — [`Patch`]; the union-find — `mesh::UnionFind`; the network's interface —
//! `learned::VelocityField`, the weights loaded once — [`Model`]; the error type — [`Error`].
//!
//! Cargo features: `learned` (the flow model's inference: the fused path, no candle; what the browser engine
//! builds), `train` (on top of it, candle: the networks that train, the losses, the trainers of the flow, seam
//! and boundary models), `render` (layout images: tiny-skia), `gltf` (glTF / GLB import and export, [`io`],
//! and the protocols over files, `eval`), `parallel` (one unwrap's charts and sampling batches on rayon's
//! pool, [`par`]) and `cli` (the `dreamuv` binary, with `train`, `gltf` and `parallel`: clap, indicatif,
//! walkdir), all on by default; `default-features = false` leaves the classical pipeline on
//! plain arrays alone ([`indexed`]: seams, flatteners, rectify, straighten, validity, packing, metrics; the seam
//! and boundary models run without candle), which is what the browser's lean engine builds with `learned`.
//!
//! Conventions: positions in model units (world space); UV with **v up**, glTF's top-left TEXCOORD origin is
//! converted on import and export. The `dreamuv` binary (`src/bin/dreamuv/`, one module per subcommand) and the browser shell (package
//! `dreamuv-web`, `crate/web`) are thin layers over these modules.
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
mod dense;
mod error;
#[cfg(all(not(target_arch = "wasm32"), feature = "gltf"))]
pub mod eval;
pub mod gnn;
pub mod indexed;
#[cfg(feature = "gltf")]
pub mod io;
pub mod learned;
mod mesh;
pub mod method;
pub mod metrics;
pub mod pack;
pub mod par;
pub mod post;
pub mod proportions;
pub mod rectify;
#[cfg(feature = "render")]
pub mod render;
pub mod seams;
mod sort;
pub mod straighten;
pub mod unwrap;

/// The vector types of the API (`Vec2`, `Vec3`), re-exported so callers use the same version.
pub use glam;

pub use charts::{Chart, Patch};
pub use error::{Error, Result};
pub use learned::Model;
pub use mesh::{
    boundary_loops, local_frame, signed_area_2d, tri_area_3d, weld_positions, Mesh, PrimitiveInfo,
    SourceVertex, UvLayout,
};
pub use method::{Flattener, Method};
pub use metrics::Metrics;
pub use unwrap::UnwrapOptions;
