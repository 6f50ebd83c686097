//! Evaluation protocols over meshes: **A** per chart (the paper's table) and **B** whole mesh (the product).
//!
//! Pure core: [`evaluate_mesh`] scores one mesh for several [`Method`]s and returns a [`MeshEval`]; [`summarize`]
//! turns many of them into a [`Table`] (medians, 3D-area-weighted means, robust shares, size buckets) that
//! prints as markdown ([`Table::markdown`]) or JSON ([`Table::to_json`]). The `dreamuv eval` command walks
//! files and runs these on threads; the definitions are those of `docs/METRICS.md`.
//!
//! Protocol A: each edge-connected chart of the mesh's own layout (UV set 0) is one sample; charts with
//! fewer than [`EvalOptions::min_triangles`] triangles, closed charts, non-manifold charts, charts with handles
//! and charts without any UV area are skipped and counted by reason. A method flattens the chart alone (the
//! artist's seams) and every metric, plus `artist_rmse`, is computed on the chart alone.
//! Protocol B: the method unwraps the whole mesh ([`crate::unwrap::compare`], packing included) and the
//! metrics judge the whole layout; a row is the mean over meshes.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};
use serde_json::{json, Value};

use crate::charts::{self, Connectivity, Topology};
use crate::learned::{Model, SampleOptions};
use crate::metrics::{self, Metrics};
use crate::unwrap::{self, Control, Method, UnwrapOptions};
use crate::{classic, Mesh, Result};

/// Which protocol.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
pub enum Protocol {
    /// Per chart, on the artist's seams.
    #[default]
    A,
    /// Whole mesh, complete layout.
    B,
}

/// Options for [`evaluate_mesh`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct EvalOptions {
    /// Methods to score, in table order. Default: every classical method ([`Method::CLASSICAL`]: gt, lscm, lscm+align,
    /// harmonic, abf, lscm+rectify).
    pub methods: Vec<Method>,
    /// Protocol A or B. Default A.
    pub protocol: Protocol,
    /// Protocol A: smallest chart (triangles) that is a sample. Default 4.
    pub min_triangles: usize,
    /// Protocol B: ignore the files' seams and cut new ones ([`crate::seams::segment`]), the setting of a user
    /// whose mesh has no UVs. Default false.
    pub reseam: bool,
    /// How new seams are cut (protocol B with `reseam`, and charts that cannot be flattened as they are).
    pub seams: crate::seams::SeamOptions,
}

impl Default for EvalOptions {
    fn default() -> Self {
        EvalOptions {
            methods: Method::CLASSICAL.to_vec(),
            protocol: Protocol::A,
            min_triangles: 4,
            reseam: false,
            seams: Default::default(),
        }
    }
}

/// One scored sample: a chart (protocol A) or a whole mesh (protocol B), for one method.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Sample {
    /// The method.
    pub method: Method,
    /// Chart id (protocol A) or 0 (protocol B).
    pub chart: usize,
    /// Triangles in the sample.
    pub triangles: usize,
    /// 3D area, the weight of area-weighted means.
    pub area_3d: f64,
    /// The layout's metrics.
    pub metrics: Metrics,
    /// Protocol A: distance to the artist's layout (METRICS.md); NaN in protocol B.
    pub artist_rmse: f64,
    /// The method failed and a planar projection was scored instead, or a learned method had no valid
    /// sample and its LSCM prior was scored (counted in the table).
    pub fallback: bool,
    /// Protocol A: the artist's own chart has flipped triangles (a mirror fold), which no flattener
    /// reproduces; the tables report these charts apart as well.
    #[serde(default)]
    pub artist_folded: bool,
    /// Which weights a learned method used, when several are compared ("" for the default ones).
    #[serde(default)]
    pub variant: String,
    /// Protocol B: wall time of the whole unwrap (seams, flattening, validity, packing) in milliseconds; NaN
    /// for `gt` and in protocol A.
    #[serde(default = "nan")]
    pub ms: f64,
}

fn nan() -> f64 {
    f64::NAN
}

/// Everything measured on one mesh.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct MeshEval {
    /// Charts in the artist layout (edge-connected).
    pub charts: usize,
    /// Skipped charts by reason (protocol A).
    pub skipped: BTreeMap<String, usize>,
    /// The samples, every method.
    pub samples: Vec<Sample>,
}

fn skip_reason(c: &charts::Chart, min_triangles: usize) -> Option<&'static str> {
    if c.len() < min_triangles {
        return Some("too_small");
    }
    match c.topology {
        Topology::Closed => Some("closed"),
        Topology::NonManifold(_) => Some("non_manifold"),
        Topology::Handles { .. } => Some("handles"),
        _ if c.area_uv <= 0.0 || !c.area_uv.is_finite() => Some("no_uv_area"),
        _ => None,
    }
}

/// Score one mesh (its UV set 0 is the artist's layout) with every method of `opts`.
pub fn evaluate_mesh(mesh: &Mesh, opts: &EvalOptions) -> Result<MeshEval> {
    evaluate_mesh_with(mesh, opts, None)
}

/// [`evaluate_mesh`] with the learned model (needed when `opts.methods` has a [`Method::is_learned`] method), sampled with
/// `sample`.
pub fn evaluate_mesh_with(
    mesh: &Mesh,
    opts: &EvalOptions,
    model: Option<(&Model, &SampleOptions)>,
) -> Result<MeshEval> {
    let layout = mesh.uv_layout(0)?;
    let all = charts::from_layout(mesh, &layout, Connectivity::Edge);
    let mut out = MeshEval {
        charts: all.len(),
        ..Default::default()
    };
    match opts.protocol {
        Protocol::A => {
            let kept: Vec<&charts::Chart> = all
                .iter()
                .filter(|c| match skip_reason(c, opts.min_triangles) {
                    Some(r) => {
                        *out.skipped.entry(r.to_string()).or_default() += 1;
                        false
                    }
                    None => true,
                })
                .collect();
            // One deterministic set of samples (aligned, not rectified) serves every learned method; a
            // rectifying one rectifies it afterwards.
            let mut learned: Vec<Option<Result<(Vec<glam::Vec2>, bool)>>> = vec![None; kept.len()];
            if opts.methods.iter().any(|m| m.is_learned()) {
                let Some((net, sample)) = model else {
                    return Err(crate::Error::InvalidOption {
                        name: "method",
                        reason: "model needs weights (--weights)".into(),
                    });
                };
                learned = unwrap::flatten_charts_model(
                    net,
                    &kept,
                    Method::MODEL,
                    sample,
                    1,
                    &mut |_, _| Control::Continue,
                )?
                .into_iter()
                .map(Some)
                .collect();
            }
            for (ci, c) in kept.iter().enumerate() {
                for &method in &opts.methods {
                    let (flat, prior_used) = if method.is_learned() {
                        let (mut flat, prior) = match learned[ci].clone() {
                            Some(Ok((uv, prior))) => (Ok(uv), prior),
                            Some(Err(e)) => (Err(e), false),
                            None => (method.flatten_chart(c), false),
                        };
                        if let (true, Ok(uv)) = (method.rectify, flat.as_mut()) {
                            unwrap::rectify_or_keep(c, uv);
                        }
                        (flat, prior)
                    } else {
                        (method.flatten_chart(c), false)
                    };
                    // a fallback: the planar projection of a failed method, or a learned method's LSCM prior
                    let (uv, fallback) = match flat {
                        Ok(uv) => (uv, prior_used),
                        Err(_) => (classic::planar_projection(&c.positions, &c.triangles), true),
                    };
                    let m = metrics::evaluate(&c.positions, &c.triangles, &uv, &c.triangles);
                    let rmse = metrics::artist_rmse(&uv, &c.uv, &c.triangles);
                    out.samples.push(Sample {
                        method,
                        chart: c.id,
                        triangles: c.len(),
                        area_3d: c.area_3d,
                        metrics: m,
                        artist_rmse: rmse,
                        fallback,
                        artist_folded: c.flipped_faces() > 0,
                        variant: String::new(),
                        ms: f64::NAN,
                    });
                }
            }
        }
        Protocol::B => {
            let area = mesh.area_3d();
            let mut base = UnwrapOptions {
                reseam: opts.reseam,
                seams: opts.seams.clone(),
                ..Default::default()
            };
            if let Some((_, sample)) = model {
                base.sample = sample.clone();
            }
            let t0 = std::time::Instant::now();
            let rows = unwrap::compare(
                mesh,
                &opts.methods,
                &base,
                model.map(|m| m.0),
                &mut || t0.elapsed().as_secs_f64() * 1e3,
                &mut |_, _, _| Control::Continue,
            )?;
            for r in rows {
                let scored = r.outcome?;
                out.samples.push(Sample {
                    method: r.method,
                    chart: 0,
                    triangles: mesh.faces.len(),
                    area_3d: area,
                    metrics: scored.metrics,
                    artist_rmse: f64::NAN,
                    fallback: scored.fallbacks > 0,
                    artist_folded: false,
                    variant: String::new(),
                    ms: if r.method.is_source() {
                        f64::NAN
                    } else {
                        r.time
                    },
                });
            }
        }
    }
    Ok(out)
}

/// Chart size buckets of METRICS.md, by triangle count.
pub const BUCKETS: [(&str, usize, usize); 3] =
    [("<16", 0, 16), ("16-39", 16, 40), (">=40", 40, usize::MAX)];

/// Groups by the artist's chart (protocol A): flip-free, or with mirror folds ([`Sample::artist_folded`]).
pub const ARTIST_GROUPS: [(&str, bool); 2] = [("artist flip-free", false), ("artist folded", true)];

/// Aggregates of one method over samples.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct Row {
    /// Samples scored.
    pub samples: usize,
    /// Samples scored on a fallback (see [`Sample::fallback`]).
    pub fallbacks: usize,
    /// Per metric: (median over samples, 3D-area-weighted mean over samples; plain mean in protocol B).
    pub stats: BTreeMap<String, (f64, f64)>,
    /// Share of samples with E_conf > 2.
    pub share_e_conf_gt2: f64,
    /// Share of samples with any flipped face.
    pub share_flipped: f64,
    /// Share of samples with any overlap.
    pub share_overlap: f64,
    /// Per size bucket (protocol A): samples and medians of pack, artist_rmse, e_conf, s_rect, and the
    /// share of samples with a flip.
    pub buckets: BTreeMap<String, BTreeMap<String, f64>>,
}

/// A results table: one [`Row`] per method.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct Table {
    /// The protocol.
    pub protocol: Protocol,
    /// Files evaluated (that loaded).
    pub files: usize,
    /// Charts in those files (protocol A: before skipping).
    pub charts: usize,
    /// Skipped charts by reason.
    pub skipped: BTreeMap<String, usize>,
    /// Files that failed to load or score, with the error.
    pub failed: Vec<(String, String)>,
    /// Rows in method order, labelled by method name (`name@variant` for other weights).
    pub rows: Vec<(String, Row)>,
}

/// Names of the per-sample values a [`Row`] aggregates, in the order [`values`] returns them.
const VALUE_NAMES: [&str; 14] = [
    "e_conf",
    "e_iso",
    "overlap",
    "s_rect",
    "islands",
    "pack",
    "flipped",
    "artist_rmse",
    "e_conf_max",
    "e_iso_max",
    "e_conf_fmedian",
    "e_iso_fmedian",
    "degenerate_uv",
    "ms",
];

/// The per-sample values a row aggregates (see [`VALUE_NAMES`]).
fn values(s: &Sample) -> [f64; 14] {
    let m = &s.metrics;
    [
        m.e_conf,
        m.e_iso,
        m.overlap,
        m.s_rect,
        m.islands as f64,
        m.pack,
        m.flipped,
        s.artist_rmse,
        m.e_conf_max,
        m.e_iso_max,
        m.e_conf_median,
        m.e_iso_median,
        m.degenerate_uv as f64,
        s.ms,
    ]
}

fn share(samples: &[&Sample], f: impl Fn(&Sample) -> bool) -> f64 {
    if samples.is_empty() {
        return f64::NAN;
    }
    samples.iter().filter(|s| f(s)).count() as f64 / samples.len() as f64
}

fn row(samples: &[&Sample], protocol: Protocol) -> Row {
    let mut stats = BTreeMap::new();
    for (k, name) in VALUE_NAMES.iter().enumerate() {
        let v: Vec<f64> = samples.iter().map(|s| values(s)[k]).collect();
        let w: Vec<f64> = samples
            .iter()
            .map(|s| {
                if protocol == Protocol::A {
                    s.area_3d
                } else {
                    1.0
                }
            })
            .collect();
        stats.insert(
            name.to_string(),
            (metrics::median(&v), metrics::mean_weighted(&v, &w)),
        );
    }
    let mut buckets = BTreeMap::new();
    if protocol == Protocol::A {
        let groups = BUCKETS
            .iter()
            .map(|&(name, lo, hi)| {
                let f: Box<dyn Fn(&Sample) -> bool> =
                    Box::new(move |s| s.triangles >= lo && s.triangles < hi);
                (name, f)
            })
            .chain(ARTIST_GROUPS.iter().map(|&(name, folded)| {
                let f: Box<dyn Fn(&Sample) -> bool> = Box::new(move |s| s.artist_folded == folded);
                (name, f)
            }));
        for (name, keep) in groups {
            let b: Vec<&Sample> = samples.iter().copied().filter(|s| keep(s)).collect();
            let med = |f: fn(&Sample) -> f64| {
                metrics::median(&b.iter().map(|s| f(s)).collect::<Vec<_>>())
            };
            let mut e = BTreeMap::new();
            e.insert("samples".to_string(), b.len() as f64);
            e.insert("pack".to_string(), med(|s| s.metrics.pack));
            e.insert("artist_rmse".to_string(), med(|s| s.artist_rmse));
            e.insert("e_conf".to_string(), med(|s| s.metrics.e_conf));
            e.insert("s_rect".to_string(), med(|s| s.metrics.s_rect));
            e.insert(
                "share_flipped".to_string(),
                share(&b, |s| s.metrics.flipped > 0.0),
            );
            buckets.insert(name.to_string(), e);
        }
    }
    Row {
        samples: samples.len(),
        fallbacks: samples.iter().filter(|s| s.fallback).count(),
        stats,
        share_e_conf_gt2: share(samples, |s| s.metrics.e_conf > 2.0),
        share_flipped: share(samples, |s| s.metrics.flipped > 0.0),
        share_overlap: share(samples, |s| s.metrics.overlap > 0.0),
        buckets,
    }
}

/// Aggregate per-mesh results (`Ok` or the file's error) into a table, rows in `methods` order.
pub fn summarize(
    protocol: Protocol,
    methods: &[Method],
    results: &[(String, Result<MeshEval>)],
) -> Table {
    let rows: Vec<(Method, String)> = methods.iter().map(|&m| (m, String::new())).collect();
    summarize_variants(protocol, &rows, results)
}

/// [`summarize`] with rows per (method, [`Sample::variant`]): learned methods sampled with several weights
/// appear once per variant, labelled `method@variant`.
pub fn summarize_variants(
    protocol: Protocol,
    rows: &[(Method, String)],
    results: &[(String, Result<MeshEval>)],
) -> Table {
    let mut t = Table {
        protocol,
        ..Default::default()
    };
    let mut all: Vec<&Sample> = Vec::new();
    for (name, r) in results {
        match r {
            Ok(e) => {
                t.files += 1;
                t.charts += e.charts;
                for (k, v) in &e.skipped {
                    *t.skipped.entry(k.clone()).or_default() += v;
                }
                all.extend(e.samples.iter());
            }
            Err(err) => t.failed.push((name.clone(), err.to_string())),
        }
    }
    for (m, v) in rows {
        let s: Vec<&Sample> = all
            .iter()
            .copied()
            .filter(|s| s.method == *m && s.variant == *v)
            .collect();
        let label = if v.is_empty() {
            m.name().to_string()
        } else {
            format!("{}@{v}", m.name())
        };
        t.rows.push((label, row(&s, protocol)));
    }
    t
}

fn fmt(x: f64) -> String {
    if !x.is_finite() {
        "–".into()
    } else if x != 0.0 && (x.abs() >= 1e4 || x.abs() < 1e-3) {
        format!("{x:.3e}")
    } else {
        format!("{x:.4}")
    }
}

impl Table {
    /// The table as markdown: medians (protocol A) or means (B) first, then area-weighted means, shares and
    /// size buckets.
    pub fn markdown(&self) -> String {
        // the METRICS.md columns: the first eight aggregated values; protocol B has no artist_rmse (the
        // layout is new) and shows the time per mesh instead
        let cols: Vec<&str> = match self.protocol {
            Protocol::A => VALUE_NAMES[..8].to_vec(),
            Protocol::B => VALUE_NAMES[..7].iter().copied().chain(["ms"]).collect(),
        };
        let mut s = String::new();
        let samples_name = if self.protocol == Protocol::A {
            "charts"
        } else {
            "meshes"
        };
        s += &format!(
            "Protocol {:?}: {} files, {} charts",
            self.protocol, self.files, self.charts
        );
        if !self.skipped.is_empty() {
            let sk: Vec<String> = self
                .skipped
                .iter()
                .map(|(k, v)| format!("{k} {v}"))
                .collect();
            s += &format!(" (skipped: {})", sk.join(", "));
        }
        if !self.failed.is_empty() {
            s += &format!(", {} files failed", self.failed.len());
        }
        s += "\n\n";
        s += match self.protocol {
            Protocol::A => "Each chart of the artist's layout (edge-connected, >= 4 triangles, a disk or a disk with holes) is flattened alone on the artist's seams; `gt` is the artist's own layout. `artist_rmse`: distance to the artist's layout after centring, unit area, handedness and the best rotation.\n\n",
            Protocol::B => "Each method unwraps the whole mesh on the mesh's own seams (UV set 0), or on new seams with `--reseam`, and packs the islands into [0,1]²; `gt` is the artist's layout as stored (game art stacks and mirrors islands, so its overlap and pack are large). `ms`: wall time of the whole unwrap per mesh on this machine, native, one mesh per worker thread (noisy; compare methods within one table).\n\n",
        };
        let (first, second) = match self.protocol {
            Protocol::A => ("Medians over charts", "3D-area-weighted means over charts"),
            Protocol::B => ("Means over meshes", "Medians over meshes"),
        };
        for (title, pick) in [(first, 0usize), (second, 1usize)] {
            let pick = if self.protocol == Protocol::B {
                1 - pick
            } else {
                pick
            };
            s += &format!(
                "**{title}**\n\n| method | {samples_name} | {} |\n|---|---|{}\n",
                cols.join(" | "),
                "---|".repeat(cols.len())
            );
            for (m, r) in &self.rows {
                let vals: Vec<String> = cols
                    .iter()
                    .map(|c| {
                        r.stats
                            .get(*c)
                            .map_or("–".into(), |v| fmt(if pick == 0 { v.0 } else { v.1 }))
                    })
                    .collect();
                s += &format!("| {m} | {} | {} |\n", r.samples, vals.join(" | "));
            }
            s += "\n";
        }
        s += &format!("**Robust shares** (fraction of {samples_name})\n\n| method | E_conf > 2 | any flip | any overlap | fallbacks (planar projection; learned: LSCM prior) |\n|---|---|---|---|---|\n");
        for (m, r) in &self.rows {
            s += &format!(
                "| {m} | {} | {} | {} | {} |\n",
                fmt(r.share_e_conf_gt2),
                fmt(r.share_flipped),
                fmt(r.share_overlap),
                r.fallbacks
            );
        }
        s += "\n";
        if self.protocol == Protocol::A {
            let tables = [
                ("By chart size** (medians; triangles per chart)", BUCKETS.map(|b| b.0).to_vec()),
                (
                    "By the artist's chart** (medians; a folded chart has flipped triangles, mirror folds no flattener reproduces)",
                    ARTIST_GROUPS.map(|g| g.0).to_vec(),
                ),
            ];
            for (title, names) in tables {
                s += &format!("**{title}\n\n| method | group | charts | pack | artist_rmse | e_conf | s_rect | share with a flip |\n|---|---|---|---|---|---|---|---|\n");
                for (m, r) in &self.rows {
                    for b in &names {
                        if let Some(e) = r.buckets.get(*b) {
                            let g = |k: &str| e.get(k).copied().unwrap_or(f64::NAN);
                            s += &format!(
                                "| {m} | {b} | {} | {} | {} | {} | {} | {} |\n",
                                g("samples"),
                                fmt(g("pack")),
                                fmt(g("artist_rmse")),
                                fmt(g("e_conf")),
                                fmt(g("s_rect")),
                                fmt(g("share_flipped"))
                            );
                        }
                    }
                }
                s += "\n";
            }
        }
        s
    }

    /// The table as one JSON object: `{"protocol", "files", "charts", "skipped", "failed", "methods": {name:
    /// {"e_conf": mean, "e_conf_median": median, ..., "samples", "fallbacks", "share_*", "buckets"}}}`.
    /// Protocol A: plain keys are 3D-area-weighted means over charts; protocol B: means over meshes.
    pub fn to_json(&self) -> Value {
        let num = |x: f64| if x.is_finite() { json!(x) } else { Value::Null };
        let mut methods = serde_json::Map::new();
        for (m, r) in &self.rows {
            let mut o = serde_json::Map::new();
            for (k, (med, mean)) in &r.stats {
                o.insert(k.clone(), num(*mean));
                o.insert(format!("{k}_median"), num(*med));
            }
            o.insert("samples".into(), json!(r.samples));
            o.insert("fallbacks".into(), json!(r.fallbacks));
            o.insert("share_e_conf_gt2".into(), num(r.share_e_conf_gt2));
            o.insert("share_flipped".into(), num(r.share_flipped));
            o.insert("share_overlap".into(), num(r.share_overlap));
            if !r.buckets.is_empty() {
                let b: serde_json::Map<String, Value> = r
                    .buckets
                    .iter()
                    .map(|(k, e)| {
                        (
                            k.clone(),
                            Value::Object(e.iter().map(|(n, v)| (n.clone(), num(*v))).collect()),
                        )
                    })
                    .collect();
                o.insert("buckets".into(), Value::Object(b));
            }
            methods.insert(m.clone(), Value::Object(o));
        }
        json!({
            "protocol": format!("{:?}", self.protocol),
            "files": self.files,
            "charts": self.charts,
            "skipped": self.skipped,
            "failed": self.failed.iter().map(|(f, e)| json!({"file": f, "error": e})).collect::<Vec<_>>(),
            "methods": methods,
        })
    }

    /// The results document `dreamuv eval --out` writes: a header naming `command` (the command line that made
    /// it, `dreamuv eval ...`), the [`markdown`](Table::markdown) table, then the files that failed.
    pub fn document(&self, command: &str) -> String {
        let mut doc = format!(
            "<!-- generated by `{command}`; do not edit by hand -->\n\n# Results: protocol {:?}\n\nGenerated by:\n\n```sh\n{command}\n```\n\n",
            self.protocol
        );
        doc += &self.markdown();
        if !self.failed.is_empty() {
            doc += "**Files that failed**\n\n";
            for (f, e) in &self.failed {
                doc += &format!("- `{f}`: {e}\n");
            }
        }
        doc
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::{Vec2, Vec3};

    /// A 4x4-quad grid with its UVs equal to its (flat) positions: one disk chart of 32 triangles.
    fn grid_mesh() -> Mesh {
        let n = 5;
        let mut p = Vec::new();
        let mut uv = Vec::new();
        for j in 0..n {
            for i in 0..n {
                p.push(Vec3::new(i as f32, j as f32, 0.0));
                uv.push(Vec2::new(i as f32, j as f32) * 0.1);
            }
        }
        let mut f = Vec::new();
        for j in 0..n - 1 {
            for i in 0..n - 1 {
                let v = (j * n + i) as u32;
                f.push([v, v + 1, v + n as u32 + 1]);
                f.push([v, v + n as u32 + 1, v + n as u32]);
            }
        }
        Mesh::from_triangles(&p, &f, Some(&uv)).unwrap()
    }

    #[test]
    fn protocol_a_scores_a_flat_chart_as_ideal_for_every_method() {
        let mesh = grid_mesh();
        let e = evaluate_mesh(
            &mesh,
            &EvalOptions {
                methods: vec![Method::GT, Method::LSCM],
                ..Default::default()
            },
        )
        .unwrap();
        assert_eq!(e.charts, 1);
        assert_eq!(e.samples.len(), 2);
        for s in &e.samples {
            assert!(
                (s.metrics.e_conf - 1.0).abs() < 1e-4,
                "{:?} e_conf {}",
                s.method,
                s.metrics.e_conf
            );
            assert!(
                s.artist_rmse < 1e-4,
                "{:?} rmse {}",
                s.method,
                s.artist_rmse
            );
            assert!(!s.fallback);
        }
        let t = summarize(
            Protocol::A,
            &[Method::GT, Method::LSCM],
            &[("grid".into(), Ok(e))],
        );
        assert_eq!(t.files, 1);
        let j = t.to_json();
        assert_eq!(j["methods"]["lscm"]["samples"], 1);
        assert!((j["methods"]["gt"]["pack_median"].as_f64().unwrap() - 1.0).abs() < 1e-6);
        assert!(t.markdown().contains("| lscm | 1 |"));
    }

    #[test]
    fn small_charts_are_skipped_and_counted() {
        let mesh = grid_mesh();
        let e = evaluate_mesh(
            &mesh,
            &EvalOptions {
                min_triangles: 33,
                ..Default::default()
            },
        )
        .unwrap();
        assert!(e.samples.is_empty());
        assert_eq!(e.skipped.get("too_small"), Some(&1));
    }
}
