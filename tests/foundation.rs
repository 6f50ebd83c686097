//! End-to-end tests of the foundation on real meshes (`tests/fixtures`, 0 A.D. art, CC BY-SA 3.0): loading,
//! charts against the dataset manifest's own counts, protocol A scoring, whole-mesh unwraps, export round trips,
//! and the `dreamuv` command line.

use std::path::{Path, PathBuf};
use std::process::Command;

use dreamuv::charts::{self, Connectivity, Topology};
use dreamuv::eval::{self, EvalOptions};
use dreamuv::io::{self, ExportOptions, LoadOptions};
use dreamuv::metrics;
use dreamuv::unwrap::{self, Method, UnwrapOptions};

fn fixtures() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/fixtures")
}

fn load(name: &str) -> io::Asset {
    let bytes = std::fs::read(fixtures().join(name)).unwrap();
    io::load(&bytes, &LoadOptions::default()).unwrap()
}

/// (file, triangles, islands, mirrored islands) as `manifest.jsonl` of the dataset records them.
const MANIFEST: [(&str, usize, usize, usize); 4] = [
    ("acacia_bush_small_1.glb", 36, 18, 9),
    ("tool_axe.glb", 104, 11, 6),
    ("helmet__hele_corinthian_b.glb", 296, 1, 0),
    ("han_bixie.glb", 1050, 10, 0),
];

#[test]
fn charts_match_the_dataset_manifest() {
    for (file, tris, islands, mirrored) in MANIFEST {
        let a = load(file);
        assert_eq!(a.mesh.faces.len(), tris, "{file}: triangles");
        let layout = a.mesh.uv_layout(0).unwrap();
        let cs = charts::from_layout(&a.mesh, &layout, Connectivity::Edge);
        assert_eq!(cs.len(), islands, "{file}: edge-connected UV islands");
        assert_eq!(
            cs.iter().filter(|c| c.mirrored()).count(),
            mirrored,
            "{file}: mirrored islands (v-up convention)"
        );
        let faces: usize = cs.iter().map(|c| c.len()).sum();
        assert_eq!(faces, tris, "{file}: every face in exactly one chart");
        for c in &cs {
            if c.is_flattenable() {
                assert_eq!(
                    c.euler,
                    2 - c.boundary.len() as i64,
                    "{file} chart {}: genus 0",
                    c.id
                );
            }
            if c.topology == Topology::Disk {
                assert_eq!(c.boundary.len(), 1);
            }
        }
    }
}

#[test]
fn protocol_a_on_real_charts() {
    let methods = vec![
        Method::GT,
        Method::LSCM,
        Method::LSCM_ALIGN,
        Method::HARMONIC,
    ];
    let mut results = Vec::new();
    for (file, ..) in MANIFEST {
        let a = load(file);
        let e = eval::evaluate_mesh(
            &a.mesh,
            &EvalOptions {
                methods: methods.clone(),
                ..Default::default()
            },
        )
        .unwrap();
        for s in &e.samples {
            assert!(
                !s.fallback,
                "{file} chart {} {}: the method failed on a disk chart",
                s.chart, s.method
            );
            assert!(
                s.metrics.e_conf.is_finite() && s.metrics.pack.is_finite(),
                "{file} chart {}: {:?}",
                s.chart,
                s.metrics
            );
            if s.method == Method::GT {
                assert!(
                    s.artist_rmse < 1e-6,
                    "the artist's layout is at distance 0 from itself"
                );
            } else {
                assert!(
                    s.artist_rmse > 0.0 && s.artist_rmse.is_finite(),
                    "{file} {}: rmse {}",
                    s.method,
                    s.artist_rmse
                );
            }
            // the distance once the chart has the artist's proportions: never more than without, none for
            // the artist's own layout
            assert!(
                s.artist_rmse_stretched <= s.artist_rmse + 1e-12
                    && s.artist_rmse_stretched >= 0.0
                    && s.artist_aspect >= 1.0,
                "{file} {}: stretched {} aspect {} rmse {}",
                s.method,
                s.artist_rmse_stretched,
                s.artist_aspect,
                s.artist_rmse
            );
            if s.method == Method::GT {
                assert!(s.artist_rmse_stretched < 1e-6 && s.artist_aspect < 1.0 + 1e-3);
            }
        }
        results.push((file.to_string(), Ok(e)));
    }
    let t = eval::summarize(eval::Protocol::A, &methods, &results);
    assert_eq!(t.files, 4);
    let get = |m: &str, k: &str| t.to_json()["methods"][m][k].as_f64().unwrap();
    // LSCM is conformal up to discretisation; alignment packs tighter and changes no distortion.
    assert!(
        get("lscm", "e_conf_median") < 1.05,
        "lscm E_conf median {}",
        get("lscm", "e_conf_median")
    );
    assert!(get("lscm+align", "pack_median") > get("lscm", "pack_median"));
    assert!(
        get("lscm+align", "artist_rmse_stretched_median") < get("lscm+align", "artist_rmse_median")
    );
    assert!(get("lscm+align", "artist_aspect_median") > 1.0);
    assert!((get("lscm+align", "e_conf_median") - get("lscm", "e_conf_median")).abs() < 1e-5);
    assert_eq!(
        get("harmonic", "share_overlap"),
        0.0,
        "a convex boundary harmonic map cannot overlap"
    );
    assert_eq!(t.skipped.get("too_small"), Some(&20));
}

#[test]
fn whole_mesh_unwraps_are_packed_in_the_unit_square_and_export_round_trips() {
    let dir = std::env::temp_dir().join(format!("dreamuv-foundation-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for (file, ..) in MANIFEST {
        let a = load(file);
        for method in [Method::LSCM, Method::LSCM_ALIGN, Method::HARMONIC] {
            let out = unwrap::unwrap_mesh(
                &a.mesh,
                &UnwrapOptions {
                    method,
                    ..Default::default()
                },
            )
            .unwrap();
            assert!(
                out.charts.iter().all(|c| c.fallback.is_none()),
                "{file} {method}: {:?}",
                out.warnings
            );
            let used = out
                .layout
                .faces
                .iter()
                .flatten()
                .map(|&i| out.layout.uv[i as usize]);
            let pad = 4.0 / 1024.0 - 1e-6;
            for p in used {
                assert!(
                    p.x >= pad && p.y >= pad && p.x <= 1.0 - pad && p.y <= 1.0 - pad,
                    "{file} {method}: {p} outside the padded square"
                );
            }
            let m = metrics::evaluate(
                &a.mesh.positions,
                &a.mesh.faces,
                &out.layout.uv,
                &out.layout.faces,
            );
            assert_eq!(
                m.islands,
                out.charts.len(),
                "{file} {method}: packed charts are separate islands"
            );
            if method == Method::HARMONIC {
                assert_eq!(
                    m.overlap, 0.0,
                    "{file}: packed harmonic islands must not overlap"
                );
            }
            let glb = io::export_glb(&a, &out.layout, &ExportOptions::default()).unwrap();
            let back = io::load(&glb, &LoadOptions::default()).unwrap();
            assert_eq!(back.mesh.faces.len(), a.mesh.faces.len());
            let l2 = back.mesh.uv_layout(0).unwrap();
            for (f, t) in out.layout.faces.iter().enumerate() {
                for k in 0..3 {
                    let (p, q) = (out.layout.uv[t[k] as usize], l2.uv[l2.faces[f][k] as usize]);
                    assert!(
                        (p - q).abs().max_element() < 1e-6,
                        "{file}: face {f} corner {k}: {p} vs {q}"
                    );
                }
            }
            // the artist's UVs come back as TEXCOORD_1
            let orig = a.mesh.uv_layout(0).unwrap();
            let kept = back.mesh.uv_layout(1).unwrap();
            for (f, t) in orig.faces.iter().enumerate() {
                assert_eq!(orig.uv[t[0] as usize], kept.uv[kept.faces[f][0] as usize]);
            }
            std::fs::write(
                dir.join(format!(
                    "{}-{}.glb",
                    file.trim_end_matches(".glb"),
                    method.name().replace('+', "_")
                )),
                glb,
            )
            .unwrap();
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

fn dreamuv(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_dreamuv"))
        .args(args)
        .output()
        .unwrap()
}

#[test]
fn cli_output_into_a_closed_pipe_ends_quietly() {
    // the reader goes away before the command prints (`dreamuv bench | head -0`): no panic, status 141
    let mut child = Command::new(env!("CARGO_BIN_EXE_dreamuv"))
        .args(["bench", "--pack", "--reps", "1"])
        .arg(fixtures())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("dreamuv runs");
    drop(child.stdout.take());
    let out = child.wait_with_output().expect("dreamuv ends");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!err.contains("panicked"), "{err}");
    assert_eq!(out.status.code(), Some(141), "{err}");
}

#[test]
fn cli_bench_charts_times_every_method_beside_the_baseline() {
    let dir = fixtures();
    let out = dreamuv(&["bench", "--charts", "--reps", "1", dir.to_str().unwrap()]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    // one row per method and size bucket that has charts; the baseline's own first, at ratio 1
    let rows: Vec<Vec<&str>> = text
        .lines()
        .filter(|l| l.starts_with("| lscm+"))
        .map(|l| l.split('|').map(str::trim).collect())
        .collect();
    for m in ["lscm+align", "lscm+rectify", "lscm+straighten"] {
        let all = rows
            .iter()
            .find(|r| r[1] == m && r[3] == "all")
            .unwrap_or_else(|| panic!("no row for {m} in\n{text}"));
        let charts: usize = all[2].parse().unwrap();
        let us: f64 = all[4].parse().unwrap();
        assert!(charts > 0 && us > 0.0, "{all:?}");
        if m == "lscm+align" {
            assert_eq!((all[5], all[8]), ("1.00", "1.00"), "{all:?}");
        }
    }
    assert_eq!(rows[0][1], "lscm+align", "{text}");
}

#[test]
fn cli_bench_stages_times_each_stage_of_the_default_unwrap() {
    let axe = fixtures().join("tool_axe.glb");
    let out = dreamuv(&["bench", "--stages", "--reps", "1", axe.to_str().unwrap()]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    let row: Vec<&str> = text
        .lines()
        .find(|l| l.starts_with("| tool_axe.glb"))
        .unwrap_or_else(|| panic!("no row for the axe in\n{text}"))
        .split('|')
        .map(str::trim)
        .collect();
    // file, faces, charts, five stages and their sum
    assert_eq!(row[2], "104", "{row:?}");
    assert!(row[3].parse::<usize>().unwrap() > 0, "{row:?}");
    let ms: Vec<f64> = row[4..10].iter().map(|c| c.parse().unwrap()).collect();
    assert!(ms.iter().all(|&t| t >= 0.0 && t.is_finite()), "{row:?}");
    let sum: f64 = ms[..5].iter().sum();
    assert!(
        (sum - ms[5]).abs() <= 0.35,
        "the total is not the stages' sum: {row:?}"
    );
}

#[test]
fn cli_eval_json_has_the_documented_shape() {
    let dir = fixtures();
    let out = dreamuv(&[
        "eval",
        dir.to_str().unwrap(),
        "--json",
        "--method",
        "gt,lscm",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let j: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(j["protocol"], "A");
    // the four GLBs, the synthetic glTF, the benchmark mesh in bench/ and the sail in two-sided/ (folders
    // are walked)
    assert_eq!(j["files"], 7);
    for m in ["gt", "lscm"] {
        for k in [
            "e_conf",
            "e_iso",
            "overlap",
            "s_rect",
            "islands",
            "pack",
            "flipped",
            "e_conf_median",
            "artist_rmse",
        ] {
            assert!(j["methods"][m].get(k).is_some(), "methods.{m}.{k} missing");
        }
    }
    let b = dreamuv(&[
        "eval",
        dir.join("tool_axe.glb").to_str().unwrap(),
        "--protocol",
        "b",
        "--json",
    ]);
    assert!(b.status.success(), "{}", String::from_utf8_lossy(&b.stderr));
    let jb: serde_json::Value = serde_json::from_slice(&b.stdout).unwrap();
    assert_eq!(jb["protocol"], "B");
    // 11 edge-connected charts, some touching at a vertex: 8 islands in the paper's (vertex) sense
    assert_eq!(jb["methods"]["gt"]["islands"], 8.0);
    assert_eq!(
        jb["methods"]["lscm+align"]["islands"], 11.0,
        "the unwrap keeps the artist's charts, packed apart"
    );
}

#[test]
fn cli_eval_external_rows_score_like_the_method_that_wrote_them() {
    // the "other tool" is dreamuv unwrap itself: its file, read back as an external row, scores as the
    // in-process lscm+align row
    let dir = std::env::temp_dir().join(format!("dreamuv-external-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let input = fixtures().join("tool_axe.glb");
    let out = dreamuv(&[
        "unwrap",
        input.to_str().unwrap(),
        "-o",
        dir.join("tool_axe.glb").to_str().unwrap(),
        "--method",
        "lscm+align",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    std::fs::write(dir.join("timings.json"), r#"{"tool_axe.glb": 5.5}"#).unwrap();
    let external = format!("again={}", dir.display());
    let b = dreamuv(&[
        "eval",
        input.to_str().unwrap(),
        "--protocol",
        "b",
        "--method",
        "gt,lscm+align",
        "--external",
        &external,
        "--json",
    ]);
    assert!(b.status.success(), "{}", String::from_utf8_lossy(&b.stderr));
    let j: serde_json::Value = serde_json::from_slice(&b.stdout).unwrap();
    let (ours, again) = (&j["methods"]["lscm+align"], &j["methods"]["again"]);
    assert_eq!(again["samples"], 1);
    assert_eq!(again["ms"], 5.5);
    assert_eq!(j["methods"]["gt"]["seam_f1"], 1.0);
    for k in [
        "islands",
        "seam_p",
        "seam_r",
        "seam_f1",
        "islands_ratio",
        "flipped",
    ] {
        assert_eq!(again[k], ours[k], "{k}");
    }
    for k in ["pack", "e_conf", "e_iso"] {
        let (x, y) = (again[k].as_f64().unwrap(), ours[k].as_f64().unwrap());
        assert!((x - y).abs() < 1e-5, "{k}: {x} vs {y}");
    }
    assert!(again["buckets"]["<200"]["samples"] == 1.0);
    // protocol A has no external rows; a folder without the file fails that file
    let a = dreamuv(&["eval", input.to_str().unwrap(), "--external", &external]);
    assert!(!a.status.success());
    assert!(String::from_utf8_lossy(&a.stderr).contains("--protocol b"));
    let missing = format!("again={}", fixtures().join("bench").display());
    let m = dreamuv(&[
        "eval",
        input.to_str().unwrap(),
        "--protocol",
        "b",
        "--external",
        &missing,
    ]);
    assert!(
        String::from_utf8_lossy(&m.stderr).contains("--external again: no "),
        "{}",
        String::from_utf8_lossy(&m.stderr)
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn cli_unwrap_and_render_write_files_and_bad_input_is_a_clear_error() {
    let dir = std::env::temp_dir().join(format!("dreamuv-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (glb, png) = (dir.join("axe.glb"), dir.join("axe.png"));
    let input = fixtures().join("tool_axe.glb");
    let out = dreamuv(&[
        "unwrap",
        input.to_str().unwrap(),
        "-o",
        glb.to_str().unwrap(),
        "--png",
        png.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let back: io::Asset = io::load(&std::fs::read(&glb).unwrap(), &LoadOptions::default()).unwrap();
    assert_eq!(back.mesh.faces.len(), 104);
    assert_eq!(&std::fs::read(&png).unwrap()[1..4], b"PNG");
    let heat = dir.join("heat.png");
    let r = dreamuv(&[
        "render",
        input.to_str().unwrap(),
        "-o",
        heat.to_str().unwrap(),
        "--heat",
        "conformal",
        "--size",
        "256",
    ]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let garbage = dir.join("garbage.glb");
    std::fs::write(&garbage, b"this is not a mesh").unwrap();
    let bad = dreamuv(&[
        "unwrap",
        garbage.to_str().unwrap(),
        "-o",
        dir.join("x.glb").to_str().unwrap(),
    ]);
    assert!(!bad.status.success());
    let msg = String::from_utf8_lossy(&bad.stderr);
    assert!(msg.contains("not a glTF"), "{msg}");
    assert!(!msg.contains("panicked"), "{msg}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn every_flattened_fixture_chart_is_valid_after_finalize() {
    use dreamuv::post::{self, FinalizeOptions};
    let mut checked = 0usize;
    let mut applied = 0usize;
    for (file, ..) in MANIFEST {
        let a = load(file);
        let layout = a.mesh.uv_layout(0).unwrap();
        for c in charts::from_layout(&a.mesh, &layout, Connectivity::Edge) {
            if !c.is_flattenable() {
                continue;
            }
            for method in [Method::LSCM, Method::LSCM_ALIGN, Method::LSCM_RECTIFY] {
                let mut uv = method.flatten_chart(&c).unwrap();
                if method == Method::LSCM_RECTIFY {
                    let aligned = Method::LSCM_ALIGN.flatten_chart(&c).unwrap();
                    applied += usize::from(uv != aligned);
                }
                let r = post::finalize(&c.patch().unwrap(), &mut uv, &FinalizeOptions::default())
                    .unwrap();
                assert!(r.after.is_valid(), "{file} chart {} {method}: {r:?}", c.id);
                let m = metrics::evaluate(&c.positions, &c.triangles, &uv, &c.triangles);
                assert_eq!(
                    (m.flipped_faces, m.overlap),
                    (0, 0.0),
                    "{file} chart {} {method}: {r:?}",
                    c.id
                );
                checked += 1;
            }
        }
    }
    assert!(checked > 30, "{checked} charts checked");
    assert!(applied > 0, "rectification never applied on the fixtures");
}

#[test]
fn whole_mesh_unwraps_report_validity_per_chart() {
    for (file, ..) in MANIFEST {
        let a = load(file);
        for method in [Method::LSCM_ALIGN, Method::LSCM_RECTIFY] {
            let out = unwrap::unwrap_mesh(
                &a.mesh,
                &UnwrapOptions {
                    method,
                    ..Default::default()
                },
            )
            .unwrap();
            for c in &out.charts {
                if c.fallback.is_some() {
                    continue;
                }
                let v = c.validity.as_ref().expect("validated");
                assert!(v.after.is_valid(), "{file} {method} chart {}: {v:?}", c.id);
                if v.repair != dreamuv::post::Repair::None {
                    let tag = format!("chart {}:", c.id);
                    assert!(
                        out.warnings.iter().any(|w| w.starts_with(&tag)),
                        "{:?}",
                        out.warnings
                    );
                }
            }
            let m = metrics::evaluate(
                &a.mesh.positions,
                &a.mesh.faces,
                &out.layout.uv,
                &out.layout.faces,
            );
            if out.charts.iter().all(|c| c.fallback.is_none()) {
                assert_eq!(m.flipped_faces, 0, "{file} {method}");
                assert_eq!(m.overlap, 0.0, "{file} {method}");
            }
            let off = unwrap::unwrap_mesh(
                &a.mesh,
                &UnwrapOptions {
                    method,
                    validate: false,
                    ..Default::default()
                },
            )
            .unwrap();
            assert!(off.charts.iter().all(|c| c.validity.is_none()));
        }
    }
}
