//! Charts (placeholder).
/// A chart.
#[derive(Debug, Clone, Default)]
pub struct Chart;
