//! The `dreamuv` command line: a thin shell over the library (argument parsing, files, progress bars).
//!
//! ```text
//! dreamuv eval ../shared/datasets/oad --split test --out docs/results.md
//! dreamuv unwrap in.glb -o out.glb --method lscm+align
//! dreamuv render in.glb -o layout.png --heat conformal
//! dreamuv bench
//! ```
//!
//! | module | what |
//! |---|---|
//! | `main.rs` | the command enum and its dispatch |
//! | [`eval`], [`unwrap`], [`render`], [`train`], [`train_seams`], [`train_straighten`], [`train_proportions`], [`quantize`], [`bench`] | one subcommand each: its arguments and `run()` |
//! | [`args`] | argument groups several commands share: limits, seams, model weights and sampler |
//! | [`files`] | reading an asset from disk, listing the inputs of `eval` and `bench` |
//! | [`progress`] | progress bars on standard error (drawn only on a terminal) |

/// `println!` for the command's results on standard output, which ends the process quietly (status 141, as
/// a process ended by `SIGPIPE`) when the reader has gone (`dreamuv bench | head`) instead of panicking.
macro_rules! say {
    () => {
        $crate::emit(format_args!("\n"))
    };
    ($($t:tt)*) => {
        $crate::emit(format_args!("{}\n", format_args!($($t)*)))
    };
}

/// `print!` as [`say!`] prints.
macro_rules! say_raw {
    ($($t:tt)*) => {
        $crate::emit(format_args!($($t)*))
    };
}

mod args;
mod bench;
mod eval;
mod files;
mod progress;
mod quantize;
mod render;
mod train;
mod train_proportions;
mod train_seams;
mod train_straighten;
mod unwrap;

use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(
    name = "dreamuv",
    version,
    about = "Artist-like UV unwrapping: evaluate, unwrap, render, benchmark"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Score UV layouts with the METRICS.md metrics (protocol A per chart, B per mesh).
    Eval(eval::EvalArgs),
    /// Unwrap a mesh and write a GLB with the new UVs.
    Unwrap(unwrap::UnwrapArgs),
    /// Draw a UV layout as PNG: the file's own UVs, or a method's unwrap.
    Render(render::RenderArgs),
    /// Train the flow model on a dataset's train split (validating on val), writing runs/<name>.
    Train(train::TrainArgs),
    /// Train the seam model on a dataset's train split (selecting on val), writing f16 weights.
    TrainSeams(train_seams::TrainSeamsArgs),
    /// Train the boundary model (which runs to straighten) on a dataset's train split, writing f16 weights.
    TrainStraighten(train_straighten::TrainStraightenArgs),
    /// Train the proportions model (how far to stretch a chart along its axes) on a dataset's train split, writing f16 weights.
    TrainProportions(train_proportions::TrainProportionsArgs),
    /// Rewrite weights with int8 matrices (a scale per row): how the built-in seam and boundary models ship.
    Quantize(quantize::QuantizeArgs),
    /// Benchmark the unwrap methods on meshes (ms per chart and per 1k vertices).
    Bench(bench::BenchArgs),
}

fn main() {
    let r = match Cli::parse().command {
        Command::Eval(a) => a.run(),
        Command::Unwrap(a) => a.run(),
        Command::Render(a) => a.run(),
        Command::Train(a) => a.run(),
        Command::TrainSeams(a) => a.run(),
        Command::TrainStraighten(a) => a.run(),
        Command::TrainProportions(a) => a.run(),
        Command::Quantize(a) => a.run(),
        Command::Bench(a) => a.run(),
    };
    if let Err(e) = r {
        eprintln!("error: {e}");
        std::process::exit(1);
    }
}

/// Write to standard output for [`say!`]: a closed pipe ends the process quietly, any other write error
/// with a message.
fn emit(args: std::fmt::Arguments) {
    use std::io::Write;
    if let Err(e) = std::io::stdout().lock().write_fmt(args) {
        if e.kind() == std::io::ErrorKind::BrokenPipe {
            std::process::exit(141);
        }
        eprintln!("error: standard output: {e}");
        std::process::exit(1);
    }
}

/// This process's command line as `dreamuv ARGS...`, for the files that record how they were made.
fn command_line() -> String {
    let args: Vec<String> = std::env::args().skip(1).collect();
    format!("dreamuv {}", args.join(" "))
}
