//! Helpers shared by the integration tests (each test file includes this module with `mod common;`).
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::Command;

/// The repository root.
pub fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// Run `tests/js/validate.mjs` on `files`; fail on any error or warning it reports.
pub fn validate(files: &[PathBuf]) {
    let js = root().join("tests/js");
    let hint =
        "run `npm ci --prefix tests/js` (needs node and npm) to install the Khronos glTF validator";
    let node = Command::new("node").arg("--version").output();
    assert!(
        node.as_ref().is_ok_and(|o| o.status.success()),
        "node is not available: install Node.js, then {hint}"
    );
    assert!(
        js.join("node_modules/gltf-validator").is_dir(),
        "tests/js/node_modules/gltf-validator is missing: {hint}"
    );
    let out = Command::new("node")
        .arg(js.join("validate.mjs"))
        .args(files)
        .output()
        .unwrap();
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    println!("{text}");
    assert!(
        out.status.success(),
        "glTF validator reported problems:\n{text}"
    );
    assert_eq!(
        text.lines()
            .filter(|l| l.contains(": 0 errors, 0 warnings"))
            .count(),
        files.len(),
        "{text}"
    );
}
