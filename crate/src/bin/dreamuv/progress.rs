//! Progress bars on standard error, on indicatif: drawn only when standard error is a terminal (hidden bars
//! otherwise, so logs and pipes stay clean).

use std::io::IsTerminal;

use indicatif::{ProgressBar, ProgressStyle};

/// Whether standard error is a terminal (bars are drawn, periodic log lines are not needed).
pub fn interactive() -> bool {
    std::io::stderr().is_terminal()
}

/// A bar of `len` steps in `template`'s style, hidden off a terminal.
fn bar(len: usize, template: &str) -> ProgressBar {
    let pb = if interactive() {
        ProgressBar::new(len as u64)
    } else {
        ProgressBar::hidden()
    };
    pb.set_style(
        ProgressStyle::with_template(template)
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    pb
}

/// A bar over `n` items (files), labelled `what`, with the rate and the time left.
pub fn items(n: usize, what: &str) -> ProgressBar {
    let pb = bar(n, "{msg} [{bar:30}] {pos}/{len} {per_sec} eta {eta}");
    pb.set_message(what.to_string());
    pb
}

/// A bar over `total` training steps; its message shows the stage, loss and speed.
pub fn steps(total: usize) -> ProgressBar {
    bar(total, "{msg} [{bar:30}] {pos}/{len} eta {eta}")
}
