//! glTF 2.0 in and out: [`load`] (GLB, or `.gltf` with data URIs), [`load_files`] (`.gltf` + external
//! buffers given as a name → bytes map), and [`export_glb`] (the same file with a new UV set).
//!
//! Placeholder: the interface the rest of the crate builds on; the implementation lands with this module.

use std::collections::HashMap;

use serde::{Deserialize, Serialize};

use crate::{Error, Mesh, Result, UvLayout};

/// Limits and choices for loading.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LoadOptions {
    /// Largest number of triangles accepted over all primitives. Default 2,000,000.
    pub max_triangles: usize,
}

impl Default for LoadOptions {
    fn default() -> Self {
        LoadOptions {
            max_triangles: 2_000_000,
        }
    }
}

/// A loaded file: the [`Mesh`] the pipeline works on, and the source document kept for export.
#[derive(Debug, Clone)]
pub struct Asset {
    /// The triangles of the default scene.
    pub mesh: Mesh,
    #[allow(dead_code)]
    pub(crate) json: serde_json::Value,
    #[allow(dead_code)]
    pub(crate) buffers: Vec<Vec<u8>>,
}

/// Where the new UVs go on export.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
pub enum UvTarget {
    /// New UVs become TEXCOORD_0; the original sets move up by one (TEXCOORD_0 → TEXCOORD_1, ...).
    #[default]
    ReplaceKeepOriginal,
    /// New UVs go into the next free TEXCOORD_n; existing sets stay where they are.
    NextFree,
}

/// Options for [`export_glb`].
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct ExportOptions {
    /// Where the new UV set is written.
    pub target: UvTarget,
}

/// Load a `.glb` or a self-contained `.gltf` (buffers as data URIs).
pub fn load(bytes: &[u8], opts: &LoadOptions) -> Result<Asset> {
    load_files("", &HashMap::from([(String::new(), bytes.to_vec())]), opts)
}

/// Load `main` from `files`, resolving external buffer URIs against the other entries of the map.
pub fn load_files(
    _main: &str,
    _files: &HashMap<String, Vec<u8>>,
    _opts: &LoadOptions,
) -> Result<Asset> {
    Err(Error::Internal("io::load_files is not built yet".into()))
}

/// Write `asset` back as GLB with `layout` as a UV set (vertices split along its seams).
pub fn export_glb(_asset: &Asset, _layout: &UvLayout, _opts: &ExportOptions) -> Result<Vec<u8>> {
    Err(Error::Internal("io::export_glb is not built yet".into()))
}
