//! glTF 2.0 in and out.
//!
//! | what | item |
//! |---|---|
//! | read a `.glb`, or a `.gltf` whose buffers are data URIs | [`load`] |
//! | read a `.gltf` with its external buffers and images given as a name → bytes map | [`load_files`] |
//! | which entry of such a map is the model; the external files a `.gltf` names | [`main_file`], [`external_uris`] |
//! | limits (triangles, bytes) | [`LoadOptions`] |
//! | the loaded mesh plus the source document | [`Asset`] |
//! | write the same file back as one GLB with a new UV set | [`export_glb`], [`ExportOptions`], [`UvTarget`] |
//!
//! **Import** walks the default scene (scene 0 when none is marked; every mesh when there are no scenes),
//! applies node world transforms (winding swapped under a negative determinant so faces stay front-facing),
//! and reads every triangle primitive (TRIANGLES, TRIANGLE_STRIP, TRIANGLE_FAN; indexed or not) into one
//! [`Mesh`]: source vertices with their link back to the file, normals (read, or computed), all TEXCOORD sets
//! (v up), and positions welded across primitives (bit-identical positions are one; those of primitives
//! without UVs are first joined where they differ by rounding only, [`crate::indexed::snap_colocal`]). A primitive that cannot be used (no POSITION, indices out
//! of range, non-finite positions, no triangles, points/lines, Draco/meshopt compression, bad accessor
//! bounds) is skipped with a line in [`Mesh::warnings`]; only when nothing is usable does loading fail
//! ([`crate::Error::NoGeometry`]). Every byte range is checked before it is read, and limits are checked
//! from the JSON before anything large is allocated, so no input makes the loader panic.
//!
//! **Export** works on the original JSON, so everything the loader does not understand (extensions, extras,
//! materials, animations, skins, images, ...) is kept. All buffers and embedded images go into the single
//! BIN chunk (external images found by [`load_files`] are embedded on import, `files.rs`); each loaded
//! primitive gets new vertices split along the layout's seams, every attribute (and morph target) copied
//! for them, new indices and the new UV set. The accessors the old primitives used, the buffer views only they
//! read and those bytes are dropped where nothing else refers to them (kept in a document with an extension
//! that might hold references this crate does not know), so unwrapping a file again does not make it grow.
//!
//! ```no_run
//! use dreamuv::io::{export_glb, load, ExportOptions, LoadOptions};
//! let bytes = std::fs::read("model.glb")?;
//! let asset = load(&bytes, &LoadOptions::default())?;
//! for w in &asset.mesh.warnings {
//!     eprintln!("warning: {w}");
//! }
//! let layout = asset.mesh.uv_layout(0)?; // or a new unwrap
//! let glb = export_glb(&asset, &layout, &ExportOptions::default())?;
//! std::fs::write("model.uv.glb", glb)?;
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod access;
mod compact;
mod export;
mod files;
mod glb;
mod import;
#[cfg(test)]
mod tests;

use std::collections::HashMap;

use serde::{Deserialize, Serialize};

use crate::{Mesh, Result, UvLayout};

pub use files::{external_uris, main_file};

/// Limits for loading, checked from the file's JSON before anything large is allocated. A file over a limit
/// fails with [`crate::Error::TooLarge`], which names the limit and the option that raises it.
///
/// [`LoadOptions::default`] suits the CLI (a machine with a few GB to spare); [`LoadOptions::BROWSER`] is what
/// the wasm shell uses unless the page passes its own (`options.load`): small enough that loading,
/// unwrapping and exporting fit in one browser tab's wasm memory (4 GiB at most, often less).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct LoadOptions {
    /// Largest number of triangles accepted over all primitives. Default 2,000,000 (browser 500,000).
    pub max_triangles: usize,
    /// Largest number of vertices accepted over all primitives (as stored, before welding). Default 6,000,000
    /// (browser 1,500,000).
    pub max_vertices: usize,
    /// Largest input accepted, in bytes: the main file, and separately all buffers together. Default 512 MiB
    /// (browser 256 MiB).
    pub max_bytes: usize,
}

impl LoadOptions {
    /// The browser's limits (see the type's docs).
    pub const BROWSER: LoadOptions = LoadOptions {
        max_triangles: 500_000,
        max_vertices: 1_500_000,
        max_bytes: 256 << 20,
    };
}

impl Default for LoadOptions {
    fn default() -> Self {
        LoadOptions {
            max_triangles: 2_000_000,
            max_vertices: 6_000_000,
            max_bytes: 512 << 20,
        }
    }
}

/// How one loaded primitive was read (what export needs to write it back).
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct PrimitiveSource {
    /// The node transform had a negative determinant: the loader swapped each face's last two corners.
    pub flipped: bool,
}

/// A loaded file: the [`Mesh`] the pipeline works on, and the source document kept for export.
#[derive(Debug, Clone)]
pub struct Asset {
    /// The triangles of the default scene.
    pub mesh: Mesh,
    /// The file's JSON, untouched.
    pub(crate) json: serde_json::Value,
    /// Buffer data, one per `json.buffers[i]`, each exactly `byteLength` bytes.
    pub(crate) buffers: Vec<Vec<u8>>,
    /// Per entry of `mesh.primitives`, how it was read.
    pub(crate) sources: Vec<PrimitiveSource>,
}

impl Asset {
    /// The file's glTF JSON as it was loaded.
    pub fn json(&self) -> &serde_json::Value {
        &self.json
    }
}

/// Where the new UVs go on export.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
pub enum UvTarget {
    /// New UVs become TEXCOORD_0; the original sets move up by one (TEXCOORD_0 → TEXCOORD_1, ...), and so
    /// does every `texCoord` of the materials those primitives use, so the original texturing looks the same.
    #[default]
    ReplaceKeepOriginal,
    /// New UVs go into the lowest free TEXCOORD_n of each primitive; existing sets stay where they are.
    NextFree,
    /// New UVs replace TEXCOORD_0 (the old set is dropped); the other sets and the materials stay as they
    /// are. Unwrapping a written file again gives a file of the same size.
    Overwrite,
}

/// Options for [`export_glb`].
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct ExportOptions {
    /// Where the new UV set is written.
    pub target: UvTarget,
}

/// Load a `.glb`, or a self-contained `.gltf` (buffers as data URIs).
///
/// A `.gltf` that names external buffer files fails with [`crate::Error::MissingBuffer`]; use
/// [`load_files`] for those.
pub fn load(bytes: &[u8], opts: &LoadOptions) -> Result<Asset> {
    import::load(bytes, "", None, opts)
}

/// Load `main` from `files`, resolving external buffer and image URIs against the other entries of the map.
///
/// URIs are percent-decoded and taken relative to `main`'s folder (`"scene/a.gltf"` + `"bin/a.bin"` →
/// `"scene/bin/a.bin"`); the bare URI is tried too. The main file itself may be a `.glb` or a `.gltf`; a
/// `.gltf`'s external images found in the map are embedded (as data URIs in [`Asset::json`]), so
/// [`export_glb`] writes a self-contained GLB. [`main_file`] picks `main` from a map; [`external_uris`]
/// lists the files a `.gltf` names, for a caller that reads them from disk.
pub fn load_files(
    main: &str,
    files: &HashMap<String, Vec<u8>>,
    opts: &LoadOptions,
) -> Result<Asset> {
    let bytes = files.get(main).ok_or_else(|| {
        crate::Error::Io(format!(
            "{main:?} is not among the {} files given",
            files.len()
        ))
    })?;
    import::load(bytes, main, Some(files), opts)
}

/// Write `asset` back as GLB with `layout` as a UV set (vertices split along its seams).
///
/// `layout` must cover `asset.mesh` (one UV triangle per mesh face, finite UVs, v up). Primitives that were not
/// loaded are written unchanged.
pub fn export_glb(asset: &Asset, layout: &UvLayout, opts: &ExportOptions) -> Result<Vec<u8>> {
    export::export(asset, layout, opts)
}
