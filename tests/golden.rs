//! Golden tests: every fixture unwrapped by every method, checked against the layouts and scores recorded in
//! `tests/golden/`.
//!
//! Per fixture and configuration (a method, on the file's own seams or on new ones) the test writes or compares
//! two files:
//! - `tests/golden/<fixture>.<config>.json`: the [`dreamuv::metrics::evaluate`] scores of the layout (every
//!   field), the number of charts, how many charts each method produced, how many fell back, the number of
//!   warnings, and layout statistics (UV vertices and faces, the sums of u and v);
//! - `tests/golden/<fixture>.<config>.png`: the layout drawn by [`dreamuv::render::render_png`] at
//!   [`IMAGE_SIZE`] pixels (the benchmark mesh only with new seams, see [`has_image`]).
//!
//! Fixtures: every file of `tests/fixtures/` and the benchmark mesh `bench/rome_vesta.glb` ([`FIXTURES`]).
//! Configurations ([`CONFIGS`]): each classical method on the file's own seams, the learned `model` and
//! `model+rectify` with the shipped weights (`crate/weights/default.safetensors`, default sampler), and
//! `lscm+rectify` and `model+rectify` on new seams (`reseam-…`).
//!
//! Tolerance: numbers within max([`ABS_TOL`], [`REL_TOL`] × |expected|), integers and strings exact; images
//! decoded and compared per pixel, at most [`MAX_DIFF_SHARE`] of the pixels may differ by more than
//! [`CHANNEL_TOL`] in some channel. On a mismatch the actual files go to `$CARGO_TARGET_DIR/golden-actual/`
//! (default `target/golden-actual/`) and the message names fixture, configuration, field, expected and actual.
//!
//! `./build.sh golden` (`DREAMUV_BLESS=1 cargo test --release --test golden`) records the files again; with
//! `CI` set, blessing is refused.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use dreamuv::render::{render_png, RenderOptions};
use dreamuv::unwrap::{no_progress, unwrap_mesh_with, Unwrapped};
use dreamuv::Model;
use dreamuv::{metrics, Mesh, Method, UnwrapOptions};
use serde_json::{json, Value};
use tiny_skia::Pixmap;

mod common;
use common::root;

/// Absolute tolerance of a number.
const ABS_TOL: f64 = 1e-6;
/// Relative tolerance of a number (of the expected value).
const REL_TOL: f64 = 1e-5;
/// A pixel differs when one of its channels differs by more than this.
const CHANNEL_TOL: u8 = 8;
/// Share of the pixels that may differ.
const MAX_DIFF_SHARE: f64 = 0.001;
/// Width and height of the layout images.
const IMAGE_SIZE: u32 = 256;
/// The environment variable that records the golden files instead of comparing.
const BLESS_VAR: &str = "DREAMUV_BLESS";
/// The command that records them.
const BLESS_COMMAND: &str =
    "./build.sh golden (DREAMUV_BLESS=1 cargo test --release --test golden)";

/// One way to unwrap a fixture.
struct Config {
    /// The name in the golden file names.
    name: &'static str,
    method: Method,
    /// New seams instead of the file's own.
    reseam: bool,
}

const CONFIGS: [Config; 9] = [
    Config {
        name: "lscm",
        method: Method::LSCM,
        reseam: false,
    },
    Config {
        name: "lscm+align",
        method: Method::LSCM_ALIGN,
        reseam: false,
    },
    Config {
        name: "harmonic",
        method: Method::HARMONIC,
        reseam: false,
    },
    Config {
        name: "abf",
        method: Method::ABF,
        reseam: false,
    },
    Config {
        name: "lscm+rectify",
        method: Method::LSCM_RECTIFY,
        reseam: false,
    },
    Config {
        name: "model",
        method: Method::MODEL,
        reseam: false,
    },
    Config {
        name: "model+rectify",
        method: Method::MODEL_RECTIFY,
        reseam: false,
    },
    Config {
        name: "reseam-lscm+rectify",
        method: Method::LSCM_RECTIFY,
        reseam: true,
    },
    Config {
        name: "reseam-model+rectify",
        method: Method::MODEL_RECTIFY,
        reseam: true,
    },
];

/// The fixtures, relative to `tests/fixtures/`.
const FIXTURES: [&str; 6] = [
    "acacia_bush_small_1.glb",
    "tool_axe.glb",
    "helmet__hele_corinthian_b.glb",
    "han_bixie.glb",
    "synthetic_rich.gltf",
    "bench/rome_vesta.glb",
];

/// Whether to record instead of compare, from the values of `DREAMUV_BLESS` and `CI`: only when `DREAMUV_BLESS`
/// is set to something other than empty or `0`, and never in CI (an error there, so nothing is rewritten
/// silently).
fn bless_requested(bless: Option<&str>, ci: Option<&str>) -> Result<bool, String> {
    let bless = bless.is_some_and(|v| !v.is_empty() && v != "0");
    let ci = ci.is_some_and(|v| !v.is_empty() && v != "0" && !v.eq_ignore_ascii_case("false"));
    if bless && ci {
        return Err(format!(
            "{BLESS_VAR} is set in CI (CI is set): golden files are recorded locally with {BLESS_COMMAND} and \
             committed, never rewritten by CI"
        ));
    }
    Ok(bless)
}

/// [`bless_requested`] from the environment.
fn blessing() -> bool {
    let var = |k: &str| std::env::var(k).ok();
    bless_requested(var(BLESS_VAR).as_deref(), var("CI").as_deref())
        .unwrap_or_else(|e| panic!("{e}"))
}

fn golden_dir() -> PathBuf {
    root().join("tests/golden")
}

/// Where the actual files of a mismatch go.
fn actual_dir() -> PathBuf {
    std::env::var_os("CARGO_TARGET_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| root().join("target"))
        .join("golden-actual")
}

/// The shipped weights, loaded once.
fn model() -> &'static Model {
    static MODEL: OnceLock<Model> = OnceLock::new();
    MODEL.get_or_init(|| {
        let path = root().join("crate/weights/default.safetensors");
        let bytes = std::fs::read(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        Model::from_safetensors(&bytes, None).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
    })
}

/// The golden file stem of a fixture: its file name without the extension.
fn stem(fixture: &str) -> &str {
    let name = fixture.rsplit('/').next().unwrap_or(fixture);
    name.rsplit_once('.').map_or(name, |(s, _)| s)
}

/// The recorded facts of one unwrap.
fn summary(fixture: &str, cfg: &Config, mesh: &Mesh, out: &Unwrapped) -> Value {
    let m = metrics::evaluate(
        &mesh.positions,
        &mesh.faces,
        &out.layout.uv,
        &out.layout.faces,
    );
    let mut methods = BTreeMap::new();
    for c in &out.charts {
        *methods.entry(c.method.clone()).or_insert(0usize) += 1;
    }
    let (sum_u, sum_v) = out.layout.uv.iter().fold((0.0f64, 0.0f64), |(u, v), p| {
        (u + p.x as f64, v + p.y as f64)
    });
    json!({
        "fixture": fixture,
        "config": cfg.name,
        "method": cfg.method.name(),
        "reseam": cfg.reseam,
        "charts": out.charts.len(),
        "chart_methods": methods,
        "fallbacks": out.charts.iter().filter(|c| c.fallback.is_some()).count(),
        "warnings": out.warnings.len(),
        "uv_vertices": out.layout.uv.len(),
        "uv_faces": out.layout.faces.len(),
        "sum_u": sum_u,
        "sum_v": sum_v,
        "metrics": m,
    })
}

fn close(expected: f64, actual: f64) -> bool {
    expected == actual || (expected - actual).abs() <= ABS_TOL.max(REL_TOL * expected.abs())
}

/// The path of field `k` of the value at `path`.
fn field(path: &str, k: &str) -> String {
    if path.is_empty() {
        k.to_string()
    } else {
        format!("{path}.{k}")
    }
}

/// Differences between two JSON values, one line each (`path: expected E, actual A`).
fn diff_json(path: &str, expected: &Value, actual: &Value, out: &mut Vec<String>) {
    match (expected, actual) {
        (Value::Number(e), Value::Number(a)) => {
            let float = e.is_f64() || a.is_f64();
            let ok = match (e.as_f64(), a.as_f64()) {
                (Some(x), Some(y)) if float => close(x, y),
                _ => e == a,
            };
            if !ok {
                out.push(format!("{path}: expected {e}, actual {a}"));
            }
        }
        (Value::Object(e), Value::Object(a)) => {
            for (k, ev) in e {
                let p = field(path, k);
                match a.get(k) {
                    Some(av) => diff_json(&p, ev, av, out),
                    None => out.push(format!("{p}: expected {ev}, actual missing")),
                }
            }
            for (k, av) in a {
                if !e.contains_key(k) {
                    let p = field(path, k);
                    out.push(format!("{p}: expected missing, actual {av}"));
                }
            }
        }
        (Value::Array(e), Value::Array(a)) if e.len() == a.len() => {
            for (i, (ev, av)) in e.iter().zip(a).enumerate() {
                diff_json(&format!("{path}[{i}]"), ev, av, out);
            }
        }
        _ => {
            if expected != actual {
                out.push(format!("{path}: expected {expected}, actual {actual}"));
            }
        }
    }
}

/// How two PNG layouts differ, or `None` when they agree within the tolerance.
fn diff_png(expected: &[u8], actual: &[u8]) -> Option<String> {
    let e = match Pixmap::decode_png(expected) {
        Ok(p) => p,
        Err(err) => return Some(format!("the golden PNG does not decode: {err}")),
    };
    let a = match Pixmap::decode_png(actual) {
        Ok(p) => p,
        Err(err) => return Some(format!("the actual PNG does not decode: {err}")),
    };
    if (e.width(), e.height()) != (a.width(), a.height()) {
        return Some(format!(
            "size: expected {}x{}, actual {}x{}",
            e.width(),
            e.height(),
            a.width(),
            a.height()
        ));
    }
    let (mut differing, mut worst) = (0usize, 0u8);
    for (pe, pa) in e.data().chunks_exact(4).zip(a.data().chunks_exact(4)) {
        let d = pe
            .iter()
            .zip(pa)
            .map(|(x, y)| x.abs_diff(*y))
            .max()
            .unwrap_or(0);
        worst = worst.max(d);
        if d > CHANNEL_TOL {
            differing += 1;
        }
    }
    let total = (e.width() * e.height()) as usize;
    let allowed = (MAX_DIFF_SHARE * total as f64).floor() as usize;
    (differing > allowed).then(|| {
        format!(
            "{differing} of {total} pixels differ by more than {CHANNEL_TOL} in a channel (at most {allowed} may; \
             largest difference {worst})"
        )
    })
}

/// Write `bytes` to `dir/name`, creating `dir`.
fn write(dir: &Path, name: &str, bytes: &[u8]) {
    std::fs::create_dir_all(dir).unwrap_or_else(|e| panic!("{}: {e}", dir.display()));
    let path = dir.join(name);
    std::fs::write(&path, bytes).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
}

/// Whether the layout of `fixture` in `cfg` is checked as an image too (its scores always are): the benchmark
/// mesh (10k vertices, about 100 KB per image) only with new seams, to keep `tests/golden` small.
fn has_image(fixture: &str, cfg: &Config) -> bool {
    !fixture.starts_with("bench/") || cfg.reseam
}

/// The message for a golden file that cannot be read.
fn missing(name: &str, e: std::io::Error) -> String {
    format!("{name}: cannot read the golden file ({e}); record it with {BLESS_COMMAND}")
}

/// Unwrap `fixture` in `cfg`: the summary as JSON text and, when [`has_image`], the layout as PNG.
fn run(fixture: &str, mesh: &Mesh, cfg: &Config) -> (String, Option<Vec<u8>>) {
    let opts = UnwrapOptions {
        method: cfg.method,
        reseam: cfg.reseam,
        ..Default::default()
    };
    let net = cfg.method.is_learned().then(model);
    let out = unwrap_mesh_with(mesh, &opts, net, &mut no_progress)
        .unwrap_or_else(|e| panic!("{fixture} {}: unwrap failed: {e}", cfg.name));
    let json = summary(fixture, cfg, mesh, &out);
    let text = serde_json::to_string_pretty(&json).expect("a JSON value serialises") + "\n";
    let png = has_image(fixture, cfg).then(|| {
        let opts = RenderOptions {
            size: IMAGE_SIZE,
            ..Default::default()
        };
        render_png(
            &mesh.positions,
            &mesh.faces,
            &out.layout.uv,
            &out.layout.faces,
            &opts,
        )
        .unwrap_or_else(|e| panic!("{fixture} {}: render failed: {e}", cfg.name))
    });
    (text, png)
}

/// How the actual files `json_name` (text `json`) and `png_name` differ from the golden ones, one line each.
fn compare(json_name: &str, json: &str, png_name: &str, png: Option<&[u8]>) -> Vec<String> {
    let dir = golden_dir();
    let mut problems = Vec::new();
    match std::fs::read_to_string(dir.join(json_name)) {
        Ok(text) => match (
            serde_json::from_str::<Value>(&text),
            serde_json::from_str(json),
        ) {
            (Ok(expected), Ok(actual)) => {
                let mut d = Vec::new();
                diff_json("", &expected, &actual, &mut d);
                problems.extend(d.into_iter().map(|l| format!("{json_name}: {l}")));
            }
            (Err(e), _) | (_, Err(e)) => problems.push(format!("{json_name}: not JSON: {e}")),
        },
        Err(e) => problems.push(missing(json_name, e)),
    }
    if let Some(png) = png {
        match std::fs::read(dir.join(png_name)) {
            Ok(expected) => {
                problems.extend(diff_png(&expected, png).map(|d| format!("{png_name}: {d}")))
            }
            Err(e) => problems.push(missing(png_name, e)),
        }
    }
    problems
}

/// Unwrap `fixture` in every configuration; record the golden files when blessing, else compare with them
/// and fail with every difference found.
fn check_fixture(fixture: &str) {
    let bless = blessing();
    let path = root().join("tests/fixtures").join(fixture);
    let bytes = std::fs::read(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let asset =
        dreamuv::io::load(&bytes, &Default::default()).unwrap_or_else(|e| panic!("{fixture}: {e}"));
    let mut failures = Vec::new();
    for cfg in &CONFIGS {
        let (json, png) = run(fixture, &asset.mesh, cfg);
        let base = format!("{}.{}", stem(fixture), cfg.name);
        let (json_name, png_name) = (format!("{base}.json"), format!("{base}.png"));
        let problems = if bless {
            Vec::new()
        } else {
            compare(&json_name, &json, &png_name, png.as_deref())
        };
        if !bless && problems.is_empty() {
            continue;
        }
        // blessing writes the golden files; a mismatch writes the actual ones for inspection
        let dir = if bless { golden_dir() } else { actual_dir() };
        write(&dir, &json_name, json.as_bytes());
        if let Some(png) = &png {
            write(&dir, &png_name, png);
        }
        if !bless {
            let mut msg = format!("{fixture}, config {}:", cfg.name);
            for p in &problems {
                let _ = write!(msg, "\n  {p}");
            }
            let _ = write!(msg, "\n  actual files: {}.*", dir.join(&base).display());
            failures.push(msg);
        }
    }
    assert!(
        failures.is_empty(),
        "golden mismatch (tolerance: numbers within max({ABS_TOL:e}, {REL_TOL:e} relative), integers exact; \
         at most {:.1}% of pixels off by more than {CHANNEL_TOL}); if the change is intended, record again \
         with {BLESS_COMMAND}\n{}",
        MAX_DIFF_SHARE * 100.0,
        failures.join("\n")
    );
}

macro_rules! golden_tests {
    ($($name:ident => $fixture:expr,)*) => {
        $(
            #[test]
            fn $name() {
                check_fixture($fixture);
            }
        )*

        /// Every fixture has a test above.
        #[test]
        fn every_fixture_has_a_test() {
            let tested = [$($fixture),*];
            assert_eq!(tested, FIXTURES);
        }
    };
}

golden_tests! {
    acacia_bush_small_1 => FIXTURES[0],
    tool_axe => FIXTURES[1],
    helmet_hele_corinthian_b => FIXTURES[2],
    han_bixie => FIXTURES[3],
    synthetic_rich => FIXTURES[4],
    rome_vesta => FIXTURES[5],
}

#[test]
fn blessing_is_off_by_default_and_refused_in_ci() {
    assert_eq!(bless_requested(None, None), Ok(false));
    assert_eq!(bless_requested(Some(""), None), Ok(false));
    assert_eq!(bless_requested(Some("0"), None), Ok(false));
    assert_eq!(bless_requested(None, Some("true")), Ok(false));
    assert_eq!(bless_requested(Some("1"), None), Ok(true));
    assert!(bless_requested(Some("1"), Some("true")).is_err());
    assert!(bless_requested(Some("1"), Some("1")).is_err());
    // CI itself never records
    if std::env::var_os("CI").is_some_and(|v| !v.is_empty()) {
        assert!(
            !bless_requested(std::env::var(BLESS_VAR).ok().as_deref(), Some("1")).unwrap_or(false)
        );
    }
}

#[test]
fn golden_folder_holds_only_known_files() {
    if blessing() {
        // the fixture tests are writing the folder now
        return;
    }
    let known: Vec<String> = FIXTURES
        .iter()
        .flat_map(|f| CONFIGS.iter().map(move |c| (f, c)))
        .flat_map(|(f, c)| {
            let base = format!("{}.{}", stem(f), c.name);
            let png = has_image(f, c).then(|| format!("{base}.png"));
            [Some(format!("{base}.json")), png]
        })
        .flatten()
        .collect();
    let Ok(entries) = std::fs::read_dir(golden_dir()) else {
        panic!(
            "{} is missing: record it with {BLESS_COMMAND}",
            golden_dir().display()
        );
    };
    let mut stray: Vec<String> = entries
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| !known.contains(n))
        .collect();
    stray.sort();
    assert!(
        stray.is_empty(),
        "files in tests/golden that no configuration writes (delete them): {stray:?}"
    );
}

#[test]
fn comparison_catches_a_perturbed_value_and_image() {
    let expected = json!({"charts": 3, "metrics": {"pack": 0.5, "e_conf": null, "islands": 2}});
    let mut d = Vec::new();
    diff_json("", &expected, &expected.clone(), &mut d);
    assert!(d.is_empty(), "{d:?}");
    // within the tolerance
    let near = json!({"charts": 3, "metrics": {"pack": 0.500004, "e_conf": null, "islands": 2}});
    diff_json("", &expected, &near, &mut d);
    assert!(d.is_empty(), "{d:?}");
    // over it, an integer off by one, a NaN that appears
    let far = json!({"charts": 4, "metrics": {"pack": 0.5001, "e_conf": 1.0, "islands": 2}});
    diff_json("", &expected, &far, &mut d);
    assert_eq!(d.len(), 3, "{d:?}");
    assert!(
        d.iter()
            .any(|l| l == "metrics.pack: expected 0.5, actual 0.5001"),
        "{d:?}"
    );

    let mut a = Pixmap::new(100, 100).expect("a pixmap");
    a.fill(tiny_skia::Color::WHITE);
    let pa = a.encode_png().expect("PNG");
    let mut b = a.clone();
    // 10 pixels (0.1%) may differ; 11 may not
    for (i, px) in b.data_mut().chunks_exact_mut(4).take(10).enumerate() {
        px[0] = (i * 3) as u8;
    }
    assert_eq!(diff_png(&pa, &b.encode_png().expect("PNG")), None);
    b.data_mut()[40] = 0;
    assert!(diff_png(&pa, &b.encode_png().expect("PNG")).is_some());
    // small differences everywhere are within the tolerance
    let mut c = a.clone();
    for px in c.data_mut().chunks_exact_mut(4) {
        px[..3].iter_mut().for_each(|v| *v -= CHANNEL_TOL);
    }
    assert_eq!(diff_png(&pa, &c.encode_png().expect("PNG")), None);
}
