//! Replays the fuzz corpus through the fuzz targets' bodies (crate/fuzz/harness.rs), so every input the
//! fuzzer ever flagged stays a test: the committed seeds (`crate/fuzz/seeds/<target>/`), the regressions
//! (`crate/fuzz/regressions/<target>/`, one file per finding), the glTF fixtures for the file targets, and a
//! fixed set of byte mutations of all of them (a small deterministic fuzz run on every `cargo test`).
//! `./build.sh fuzz [seconds]` runs the real coverage-guided fuzzer on the same targets.

#[path = "../crate/fuzz/harness.rs"]
mod harness;

use std::path::{Path, PathBuf};

mod common;
use common::root;

/// The files directly inside `dir` (none when it does not exist), sorted.
fn files_in(dir: &Path) -> Vec<PathBuf> {
    let mut out: Vec<PathBuf> = std::fs::read_dir(dir)
        .map(|r| {
            r.flatten()
                .map(|e| e.path())
                .filter(|p| p.is_file())
                .collect()
        })
        .unwrap_or_default();
    out.sort();
    out
}

/// The inputs of one target: seeds, regressions and, for the targets that read files, the fixtures.
fn corpus(target: &str) -> Vec<(String, Vec<u8>)> {
    let fuzz = root().join("crate/fuzz");
    let mut paths = files_in(&fuzz.join("seeds").join(target));
    paths.extend(files_in(&fuzz.join("regressions").join(target)));
    if matches!(target, "import" | "roundtrip") {
        paths.extend(
            files_in(&root().join("tests/fixtures"))
                .into_iter()
                .filter(|p| matches!(p.extension().and_then(|e| e.to_str()), Some("glb" | "gltf"))),
        );
    }
    paths
        .into_iter()
        .map(|p| {
            (
                p.display().to_string(),
                std::fs::read(&p).expect("corpus file"),
            )
        })
        .collect()
}

/// xorshift64*, so the mutations are the same on every run.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }

    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

/// A libFuzzer-like mutation: flip bytes, overwrite with interesting values, cut, or duplicate a span.
fn mutate(data: &[u8], rng: &mut Rng) -> Vec<u8> {
    let mut d = data.to_vec();
    for _ in 0..1 + rng.below(4) {
        if d.is_empty() {
            d.push(rng.next() as u8);
            continue;
        }
        let at = rng.below(d.len());
        match rng.below(5) {
            0 => d[at] ^= 1 << rng.below(8),
            1 => d[at] = [0, 1, 0x7f, 0x80, 0xff][rng.below(5)],
            2 => d.truncate(at.max(1)),
            3 => {
                let end = (at + 1 + rng.below(16)).min(d.len());
                let span = d[at..end].to_vec();
                let to = rng.below(d.len());
                d.splice(to..to, span);
            }
            _ => {
                let v = (rng.next() as u32).to_le_bytes();
                for (k, b) in v.iter().enumerate() {
                    if let Some(x) = d.get_mut(at + k) {
                        *x = *b;
                    }
                }
            }
        }
    }
    d
}

fn replay(target: &str, mutations_per_input: usize) {
    let (_, run) = harness::TARGETS
        .iter()
        .find(|(name, _)| *name == target)
        .expect("a target");
    let inputs = corpus(target);
    assert!(!inputs.is_empty(), "no corpus for {target}");
    let mut rng = Rng(0x9e37_79b9_7f4a_7c15 ^ target.len() as u64);
    for (name, data) in &inputs {
        let r = std::panic::catch_unwind(|| run(data));
        assert!(r.is_ok(), "{target}: {name} fails");
        for i in 0..mutations_per_input {
            let m = mutate(data, &mut rng);
            if std::panic::catch_unwind(|| run(&m)).is_err() {
                let out = root()
                    .join("target")
                    .join(format!("fuzz-replay-{target}-{i}"));
                std::fs::write(&out, &m).ok();
                panic!(
                    "{target}: mutation {i} of {name} fails; input written to {}",
                    out.display()
                );
            }
        }
    }
}

#[test]
fn import() {
    replay("import", 2000);
}

#[test]
fn import_files() {
    replay("import_files", 1000);
}

#[test]
fn charts() {
    replay("charts", 1000);
}

#[test]
fn metrics() {
    replay("metrics", 5000);
}

#[test]
fn sampler() {
    replay("sampler", 400);
}

#[test]
fn roundtrip() {
    replay("roundtrip", 150);
}
