//! `dreamuv quantize`: rewrite weights with int8 matrices ([`dreamuv::gnn::quantize`]), recording the source
//! and the command in the metadata.

use std::path::PathBuf;

use dreamuv::Result;

/// Arguments of `dreamuv quantize`.
#[derive(clap::Args)]
pub struct QuantizeArgs {
    /// The weights to read (safetensors, f16 or f32).
    input: PathBuf,
    /// Where to write the int8 weights (default: over the input).
    #[arg(long, short)]
    out: Option<PathBuf>,
}

impl QuantizeArgs {
    pub fn run(self) -> Result<()> {
        let bytes = std::fs::read(&self.input)
            .map_err(|e| dreamuv::Error::Io(format!("{}: {e}", self.input.display())))?;
        let meta = std::collections::HashMap::from([
            ("quantize_command".to_string(), crate::command_line()),
            (
                "quantized_from".to_string(),
                format!(
                    "{} ({} bytes) at git {}",
                    self.input.display(),
                    bytes.len(),
                    dreamuv::learned::train::git_commit()
                ),
            ),
        ]);
        let q = dreamuv::gnn::quantize(&bytes, &meta).map_err(|e| match e {
            dreamuv::Error::Solver(m) => {
                dreamuv::Error::Solver(format!("{m} ({})", self.input.display()))
            }
            e => e,
        })?;
        let out = self.out.unwrap_or(self.input);
        std::fs::write(&out, &q)?;
        eprintln!(
            "{} bytes -> {} bytes: {}",
            bytes.len(),
            q.len(),
            out.display()
        );
        Ok(())
    }
}
