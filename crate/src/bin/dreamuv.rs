//! The `dreamuv` command line.
fn main() {}
