//! Unwrap (placeholder).
/// Method.
#[derive(Debug, Clone, Copy)]
pub enum Method {
    /// LSCM.
    Lscm,
}
/// Options.
#[derive(Debug, Clone, Default)]
pub struct UnwrapOptions;
