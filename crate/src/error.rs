//! The crate's one error type.
//!
//! Bad input (a malformed file, a missing attribute, NaN, a degenerate or non-manifold chart) is kept apart
//! from internal failures, and every variant carries enough context (which primitive, which chart, which value)
//! to tell the user what to fix. The wasm shell turns these into JS `Error`s with the same message.

use thiserror::Error;

/// Everything that can go wrong in dreamuv.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum Error {
    /// The bytes are not glTF 2.0 (JSON `.gltf` or binary `.glb`).
    #[error("not a glTF file: {0}")]
    NotGltf(String),
    /// The file is glTF but breaks the format (truncated GLB, bad JSON, accessor out of bounds, ...).
    #[error("malformed glTF: {0}")]
    Malformed(String),
    /// A buffer the file refers to is not available (external `.bin` not supplied, bad data URI).
    #[error(
        "missing buffer {index} (uri {uri:?}): supply it in the file map or embed it in the GLB"
    )]
    MissingBuffer {
        /// Buffer index in the glTF.
        index: usize,
        /// The URI the file names, if any.
        uri: Option<String>,
    },
    /// One primitive could not be used; the rest of the file still loads (see `Mesh::warnings`).
    #[error("mesh {mesh} primitive {primitive}: {reason}")]
    Primitive {
        /// glTF mesh index.
        mesh: usize,
        /// Primitive index within the mesh.
        primitive: usize,
        /// What is wrong with it.
        reason: String,
    },
    /// The file holds no usable triangles at all.
    #[error("no triangle geometry: {0}")]
    NoGeometry(String),
    /// A limit that protects memory and time was exceeded.
    #[error("{what} = {value} exceeds the limit {limit} (raise it in the options: {option})")]
    TooLarge {
        /// What was counted (triangles, vertices, bytes).
        what: &'static str,
        /// The count found.
        value: usize,
        /// The limit in force.
        limit: usize,
        /// The option that sets the limit.
        option: &'static str,
    },
    /// The requested UV set does not exist on a primitive.
    #[error("mesh {mesh} primitive {primitive} has no TEXCOORD_{set}")]
    MissingUv {
        /// glTF mesh index.
        mesh: usize,
        /// Primitive index within the mesh.
        primitive: usize,
        /// The UV set asked for.
        set: usize,
    },
    /// A chart cannot be processed by the requested method (closed, non-manifold, zero area, ...).
    #[error("chart {chart}: {reason}")]
    Chart {
        /// Chart id within its layout.
        chart: usize,
        /// What is wrong with it.
        reason: String,
    },
    /// A numerical solver failed (singular system, no convergence).
    #[error("solver failed: {0}")]
    Solver(String),
    /// An option has an invalid value.
    #[error("invalid option {name}: {reason}")]
    InvalidOption {
        /// Option name.
        name: &'static str,
        /// Why it is invalid.
        reason: String,
    },
    /// Reading or writing a file failed (native only).
    #[error("i/o: {0}")]
    Io(String),
    /// The caller stopped the work (a progress callback answered [`crate::unwrap::Control::Stop`]).
    #[error("cancelled")]
    Cancelled,
    /// A bug: an invariant the code relies on did not hold. Please report it.
    #[error("internal error (please report): {0}")]
    Internal(String),
}

/// `Result` with the crate's [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;

impl Error {
    /// [`Error::Chart`] for chart `chart`.
    pub(crate) fn chart(chart: usize, reason: impl Into<String>) -> Error {
        Error::Chart {
            chart,
            reason: reason.into(),
        }
    }
}

impl From<std::io::Error> for Error {
    fn from(e: std::io::Error) -> Self {
        Error::Io(e.to_string())
    }
}
