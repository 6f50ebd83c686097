//! Evaluation protocols over meshes: **A** per chart (the paper's table) and **B** whole mesh (the product).
//!
//! Pure core: [`evaluate_mesh`] scores one mesh for several [`Method`]s and returns a [`MeshEval`]; [`summarize`]
//! turns many of them into a [`Table`] (medians, 3D-area-weighted means, robust shares, size buckets) that
//! prints as markdown ([`Table::markdown`]) or JSON ([`Table::to_json`]). The `dreamuv eval` command walks
//! files and runs these on threads; the definitions are those of `docs/METRICS.md`.
//!
//! Protocol A: each edge-connected chart of the mesh's own layout (UV set 0) is one sample; charts with
//! fewer than [`EvalOptions::min_triangles`] triangles (or more than [`EvalOptions::max_triangles`]), closed charts, non-manifold charts, charts with handles
//! and charts without any UV area are skipped and counted by reason. A method flattens the chart alone (the
//! artist's seams) and every metric, plus `artist_rmse`, is computed on the chart alone.
//! Protocol B: the method unwraps the whole mesh ([`crate::unwrap::compare`], packing included) and the
//! metrics judge the whole layout; a row is the mean over meshes. Every layout is also compared with the
//! artist's (UV set 0): seam precision / recall / F1 and the islands ratio ([`metrics::seam_scores`]), and
//! the table splits meshes by size ([`MESH_BUCKETS`]). Another tool's layouts, read from files, are scored
//! the same way as rows of their own ([`evaluate_external`], [`summarize_rows`]).
//!
//! | item | what |
//! |---|---|
//! | [`evaluate_mesh`], [`evaluate_mesh_with`] → [`MeshEval`] of [`Sample`]s | score one mesh, every method |
//! | [`external_layout`], [`evaluate_external`] | another tool's layout of the same mesh (faces matched by position), scored |
//! | [`summarize`], [`summarize_variants`], [`summarize_rows`] → [`Table`] of [`Row`]s | aggregate over meshes |
//! | [`Table::markdown`], [`Table::to_json`], [`Table::document`] | print or write the table |
//! | [`BUCKETS`], [`ARTIST_GROUPS`] (A), [`MESH_BUCKETS`], [`ARTIST_SEAMS_GROUP`] (B) | the groups of the bucket tables |

use std::collections::{BTreeMap, HashMap};

use serde::{Deserialize, Serialize};
use serde_json::{json, Value};

use crate::charts::{self, Connectivity, Topology};
use crate::learned::{Model, SampleOptions};
use crate::metrics::{self, Metrics, SeamScores};
use crate::unwrap::{self, Control, Method, UnwrapOptions};
use crate::{classic, Error, Mesh, Result, UvLayout};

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
    /// Protocol A: largest chart (triangles) that is a sample; larger ones are skipped as `too_large`. Default
    /// `usize::MAX` (no bound).
    pub max_triangles: usize,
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
            max_triangles: usize::MAX,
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
    /// Protocol A: [`metrics::artist_rmse_stretched`], the distance once the layout is stretched along its axes
    /// to the artist's proportions (a diagnostic beside METRICS.md); NaN in protocol B.
    #[serde(default = "nan", deserialize_with = "nan_if_null")]
    pub artist_rmse_stretched: f64,
    /// Protocol A: the factor by which that stretch changes the layout's aspect ratio, `e^(2|s|)` (1: the
    /// method has the artist's proportions); NaN in protocol B.
    #[serde(default = "nan", deserialize_with = "nan_if_null")]
    pub artist_aspect: f64,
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
    /// Protocol B: the layout's seams and islands against the artist's (UV set 0); `None` in protocol A.
    #[serde(default)]
    pub seams: Option<SeamScores>,
    /// The tool whose layout this is, for a layout read from another tool's file ([`evaluate_external`]);
    /// `method` is then [`Method::GT`] and means nothing. Empty for the methods of this crate.
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub external: String,
}

fn nan() -> f64 {
    f64::NAN
}

/// A number, or NaN for JSON's `null` (what serde_json writes for NaN).
fn nan_if_null<'de, D: serde::Deserializer<'de>>(d: D) -> std::result::Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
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
    /// Protocol B: the methods that failed on this mesh, with the error (their rows leave the mesh out; the
    /// other methods' rows keep it, so a row does not depend on which methods ran beside it).
    #[serde(default)]
    pub failed: Vec<(Method, String)>,
}

/// Why protocol A leaves chart `c` out (fewer than `min_triangles` triangles, closed, non-manifold, with
/// handles, no UV area), or `None` for a chart it flattens alone; the `skipped` counts use these names.
pub fn skip_reason(c: &charts::Chart, min_triangles: usize) -> Option<&'static str> {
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
                .filter(|c| {
                    match skip_reason(c, opts.min_triangles)
                        .or((c.len() > opts.max_triangles).then_some("too_large"))
                    {
                        Some(r) => {
                            *out.skipped.entry(r.to_string()).or_default() += 1;
                            false
                        }
                        None => true,
                    }
                })
                .collect();
            // Each learned method flattens the kept charts as the product does (its boundary stage and the
            // sample's validity and distortion checks inside the sampler's loop); the samples are
            // deterministic, so every learned method starts from the same ones.
            let mut learned: Vec<(Method, Vec<Result<(Vec<glam::Vec2>, bool)>>)> = Vec::new();
            for &method in opts.methods.iter().filter(|m| m.is_learned()) {
                let Some((net, sample)) = model else {
                    return Err(crate::Error::InvalidOption {
                        name: "method",
                        reason: "model needs weights (--weights)".into(),
                    });
                };
                if learned.iter().any(|(m, _)| *m == method) {
                    continue;
                }
                let out = unwrap::flatten_charts_model(
                    net,
                    &kept,
                    method,
                    &Default::default(),
                    sample,
                    1,
                    &mut |_, _| Control::Continue,
                )?;
                learned.push((method, out));
            }
            for (ci, c) in kept.iter().enumerate() {
                for &method in &opts.methods {
                    let (flat, prior_used) = match learned.iter().find(|(m, _)| *m == method) {
                        Some((_, out)) => match &out[ci] {
                            Ok((uv, prior)) => (Ok(uv.clone()), *prior),
                            Err(e) => (Err(e.clone()), false),
                        },
                        None => (method.flatten_chart(c), false),
                    };
                    // a fallback: the planar projection of a failed method, or a learned method's LSCM prior
                    let (uv, fallback) = match flat {
                        Ok(uv) => (uv, prior_used),
                        Err(_) => (classic::planar_projection(&c.positions, &c.triangles), true),
                    };
                    let m = metrics::evaluate(&c.positions, &c.triangles, &uv, &c.triangles);
                    let rmse = metrics::artist_rmse(&uv, &c.uv, &c.triangles);
                    let (stretched, st) = metrics::artist_rmse_stretched(&uv, &c.uv, &c.triangles);
                    out.samples.push(Sample {
                        method,
                        chart: c.id,
                        triangles: c.len(),
                        area_3d: c.area_3d,
                        metrics: m,
                        artist_rmse: rmse,
                        artist_rmse_stretched: stretched,
                        artist_aspect: if stretched.is_finite() {
                            (2.0 * st.abs()).exp()
                        } else {
                            f64::NAN
                        },
                        fallback,
                        artist_folded: c.flipped_faces() > 0,
                        variant: String::new(),
                        ms: f64::NAN,
                        seams: None,
                        external: String::new(),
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
                let scored = match r.outcome {
                    Ok(s) => s,
                    Err(e) => {
                        out.failed.push((r.method, e.to_string()));
                        continue;
                    }
                };
                let seams = metrics::seam_scores(mesh, &scored.layout, mesh, &layout);
                out.samples.push(Sample {
                    method: r.method,
                    chart: 0,
                    triangles: mesh.faces.len(),
                    area_3d: area,
                    metrics: scored.metrics,
                    artist_rmse: f64::NAN,
                    artist_rmse_stretched: f64::NAN,
                    artist_aspect: f64::NAN,
                    fallback: scored.fallbacks > 0,
                    artist_folded: false,
                    variant: String::new(),
                    ms: if r.method.is_source() {
                        f64::NAN
                    } else {
                        r.time
                    },
                    seams: Some(seams),
                    external: String::new(),
                });
            }
        }
    }
    Ok(out)
}

/// The layout another tool wrote for the same model, on `mesh`: `external` is that tool's file as loaded (its
/// UV set `set`), which may order faces and vertices differently and split vertices anywhere. Every face of
/// `mesh` is matched with a face of `external` with the same three welded positions (bit for bit, as
/// [`metrics::position_key`]; the one with the same winding first, duplicates one for one), and each corner
/// takes the UV of the corner at the same position. UV vertices are then welded on (vertex, UV coordinates),
/// so vertices the other tool duplicated with equal UVs are one again. Faces `external` lacks are an error;
/// faces only `external` has are ignored.
pub fn external_layout(mesh: &Mesh, external: &Mesh, set: usize) -> Result<UvLayout> {
    let theirs = external.uv_layout(set)?;
    let keys = |m: &Mesh, t: &[u32; 3]| t.map(|i| metrics::position_key(m.positions[i as usize]));
    let sorted = |mut k: [[u32; 3]; 3]| {
        k.sort_unstable();
        k
    };
    let mut by_positions: HashMap<[[u32; 3]; 3], Vec<usize>> = HashMap::new();
    for (g, t) in external.faces.iter().enumerate() {
        by_positions
            .entry(sorted(keys(external, t)))
            .or_default()
            .push(g);
    }
    let mut ids: HashMap<(u32, [u32; 2]), u32> = HashMap::new();
    let mut uv = Vec::new();
    let mut faces = Vec::with_capacity(mesh.faces.len());
    for (f, t) in mesh.faces.iter().enumerate() {
        let k = keys(mesh, t);
        let candidates = by_positions
            .get_mut(&sorted(k))
            .filter(|c| !c.is_empty())
            .ok_or_else(|| {
                Error::Malformed(format!(
                    "the external layout has no face at the positions of face {f} ({:?})",
                    t.map(|i| mesh.positions[i as usize].to_array())
                ))
            })?;
        let same_winding = candidates.iter().position(|&g| {
            let kg = keys(external, &external.faces[g]);
            (0..3).any(|r| (0..3).all(|c| kg[(c + r) % 3] == k[c]))
        });
        let g = candidates.remove(same_winding.unwrap_or(0));
        let kg = keys(external, &external.faces[g]);
        let mut face = [0u32; 3];
        for c in 0..3 {
            let j = kg.iter().position(|x| *x == k[c]).unwrap_or(c);
            let p = theirs
                .faces
                .get(g)
                .and_then(|tf| theirs.uv.get(tf[j] as usize))
                .copied()
                .unwrap_or(glam::Vec2::NAN);
            let key = (t[c], [p.x, p.y].map(|x| (x + 0.0).to_bits()));
            face[c] = *ids.entry(key).or_insert_with(|| {
                uv.push(p);
                (uv.len() - 1) as u32
            });
        }
        faces.push(face);
    }
    Ok(UvLayout { uv, faces })
}

/// Score another tool's layout of `mesh` (protocol B): `external` is that tool's file as loaded, mapped
/// onto `mesh` by [`external_layout`] (UV set 0), then scored like [`evaluate_mesh`]'s layouts, against the
/// artist's (UV set 0 of `mesh`). The sample is labelled `name` ([`Sample::external`]); `ms` is the tool's
/// own time for this mesh (NaN when unknown).
pub fn evaluate_external(mesh: &Mesh, external: &Mesh, name: &str, ms: f64) -> Result<Sample> {
    let artist = mesh.uv_layout(0)?;
    let layout = external_layout(mesh, external, 0)?;
    let m = metrics::evaluate(&mesh.positions, &mesh.faces, &layout.uv, &layout.faces);
    let seams = metrics::seam_scores(mesh, &layout, mesh, &artist);
    Ok(Sample {
        method: Method::GT,
        chart: 0,
        triangles: mesh.faces.len(),
        area_3d: mesh.area_3d(),
        metrics: m,
        artist_rmse: f64::NAN,
        artist_rmse_stretched: f64::NAN,
        artist_aspect: f64::NAN,
        fallback: false,
        artist_folded: false,
        variant: String::new(),
        ms,
        seams: Some(seams),
        external: name.to_string(),
    })
}

/// Chart size buckets of METRICS.md, by triangle count.
pub const BUCKETS: [(&str, usize, usize); 3] =
    [("<16", 0, 16), ("16-39", 16, 40), (">=40", 40, usize::MAX)];

/// Mesh size buckets of protocol B, by triangles per mesh: small props, the middle, and the larger meshes
/// (on the OAD dataset each holds roughly a third of the meshes).
pub const MESH_BUCKETS: [(&str, usize, usize); 3] = [
    ("<200", 0, 200),
    ("200-999", 200, 1000),
    (">=1000", 1000, usize::MAX),
];

/// Protocol B: the group of meshes whose artist's layout has at least one seam (among the edges interior in
/// the mesh), where seam recall is not 1 by default.
pub const ARTIST_SEAMS_GROUP: &str = "artist has seams";

/// Groups by the artist's chart (protocol A): flip-free, or with mirror folds ([`Sample::artist_folded`]); the
/// tables also split each group by [`BUCKETS`] (bucket names `"<group> <size>"`, e.g. `"artist flip-free >=40"`).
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
    /// share of samples with a flip. Protocol B: per [`MESH_BUCKETS`] bucket, samples and medians of
    /// seam_f1, islands_ratio, pack, e_conf and ms; and [`ARTIST_SEAMS_GROUP`] with samples and medians of
    /// seam_p, seam_r, seam_f1, islands_ratio.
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
    /// Files that failed to load or score, with the error, and `file (method)` for a method that failed on a
    /// file (left out of that method's row only).
    pub failed: Vec<(String, String)>,
    /// Rows in method order, labelled by method name (`name@variant` for other weights).
    pub rows: Vec<(String, Row)>,
}

/// Names of the per-sample values a [`Row`] aggregates, in the order [`values`] returns them.
const VALUE_NAMES: [&str; 17] = [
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
    "mirrored",
    "artist_rmse_stretched",
    "artist_aspect",
];

/// The per-sample values a row aggregates (see [`VALUE_NAMES`]).
fn values(s: &Sample) -> [f64; 17] {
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
        m.mirrored,
        s.artist_rmse_stretched,
        s.artist_aspect,
    ]
}

/// Protocol B only: the seam values a row aggregates too (see [`seam_values`]).
const SEAM_NAMES: [&str; 4] = ["seam_p", "seam_r", "seam_f1", "islands_ratio"];

/// `[precision, recall, F1, islands ratio]` of a sample (NaN without seam scores).
fn seam_values(s: &Sample) -> [f64; 4] {
    s.seams.map_or([f64::NAN; 4], |q| {
        [q.precision, q.recall, q.f1, q.islands_ratio]
    })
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
    if protocol == Protocol::B {
        for (k, name) in SEAM_NAMES.iter().enumerate() {
            let v: Vec<f64> = samples.iter().map(|s| seam_values(s)[k]).collect();
            stats.insert(
                name.to_string(),
                (
                    metrics::median(&v),
                    metrics::mean_weighted(&v, &vec![1.0; v.len()]),
                ),
            );
        }
    }
    let mut buckets = BTreeMap::new();
    if protocol == Protocol::B {
        let med = |b: &[&Sample], f: &dyn Fn(&Sample) -> f64| {
            metrics::median(&b.iter().map(|s| f(s)).collect::<Vec<_>>())
        };
        for (name, lo, hi) in MESH_BUCKETS {
            let b: Vec<&Sample> = samples
                .iter()
                .copied()
                .filter(|s| s.triangles >= lo && s.triangles < hi)
                .collect();
            let mut e = BTreeMap::new();
            e.insert("samples".to_string(), b.len() as f64);
            e.insert("seam_f1".to_string(), med(&b, &|s| seam_values(s)[2]));
            e.insert("islands_ratio".to_string(), med(&b, &|s| seam_values(s)[3]));
            e.insert("pack".to_string(), med(&b, &|s| s.metrics.pack));
            e.insert("e_conf".to_string(), med(&b, &|s| s.metrics.e_conf));
            e.insert("ms".to_string(), med(&b, &|s| s.ms));
            buckets.insert(name.to_string(), e);
        }
        let b: Vec<&Sample> = samples
            .iter()
            .copied()
            .filter(|s| s.seams.is_some_and(|q| q.artist_seams > 0))
            .collect();
        let mut e = BTreeMap::new();
        e.insert("samples".to_string(), b.len() as f64);
        for (k, name) in SEAM_NAMES.iter().enumerate() {
            e.insert(name.to_string(), med(&b, &|s| seam_values(s)[k]));
        }
        buckets.insert(ARTIST_SEAMS_GROUP.to_string(), e);
    }
    if protocol == Protocol::A {
        let groups = BUCKETS
            .iter()
            .map(|&(name, lo, hi)| {
                let f: Box<dyn Fn(&Sample) -> bool> =
                    Box::new(move |s| s.triangles >= lo && s.triangles < hi);
                (name.to_string(), f)
            })
            .chain(ARTIST_GROUPS.iter().map(|&(name, folded)| {
                let f: Box<dyn Fn(&Sample) -> bool> = Box::new(move |s| s.artist_folded == folded);
                (name.to_string(), f)
            }))
            .chain(ARTIST_GROUPS.iter().flat_map(|&(group, folded)| {
                BUCKETS.iter().map(move |&(size, lo, hi)| {
                    let f: Box<dyn Fn(&Sample) -> bool> = Box::new(move |s| {
                        s.artist_folded == folded && s.triangles >= lo && s.triangles < hi
                    });
                    (format!("{group} {size}"), f)
                })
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
            e.insert(
                "artist_rmse_stretched".to_string(),
                med(|s| s.artist_rmse_stretched),
            );
            e.insert("artist_aspect".to_string(), med(|s| s.artist_aspect));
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
    summarize_rows(protocol, rows, &[], results)
}

/// [`summarize_variants`], then one row per name of `external`: the samples of other tools' layouts
/// ([`evaluate_external`], [`Sample::external`]), labelled by the name.
pub fn summarize_rows(
    protocol: Protocol,
    rows: &[(Method, String)],
    external: &[String],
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
                for (m, err) in &e.failed {
                    t.failed.push((format!("{name} ({m})"), err.clone()));
                }
            }
            Err(err) => t.failed.push((name.clone(), err.to_string())),
        }
    }
    for (m, v) in rows {
        let s: Vec<&Sample> = all
            .iter()
            .copied()
            .filter(|s| s.method == *m && s.variant == *v && s.external.is_empty())
            .collect();
        let label = if v.is_empty() {
            m.name().to_string()
        } else {
            format!("{}@{v}", m.name())
        };
        t.rows.push((label, row(&s, protocol)));
    }
    for name in external {
        let s: Vec<&Sample> = all
            .iter()
            .copied()
            .filter(|s| s.external == *name)
            .collect();
        t.rows.push((name.clone(), row(&s, protocol)));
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
            Protocol::B => VALUE_NAMES[..7]
                .iter()
                .copied()
                .chain(["ms"])
                .chain(SEAM_NAMES)
                .collect(),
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
            s += &format!(", {} failures", self.failed.len());
        }
        s += "\n\n";
        s += match self.protocol {
            Protocol::A => "Each chart of the artist's layout (edge-connected, >= 4 triangles, a disk or a disk with holes) is flattened alone on the artist's seams; `gt` is the artist's own layout. `artist_rmse`: distance to the artist's layout after centring, unit area, handedness and the best rotation.\n\n",
            Protocol::B => "Each method unwraps the whole mesh on the mesh's own seams (UV set 0), or on new seams with `--reseam`, and packs the islands into [0,1]²; `gt` is the artist's layout as stored (game art stacks and mirrors islands, so its overlap and pack are large). `ms`: wall time of the whole unwrap per mesh on this machine, native, one mesh per worker thread (noisy; compare methods within one table). `seam_p`, `seam_r`, `seam_f1`: precision, recall and F1 of the layout's seams (interior edges whose two faces' UVs differ) against the artist's seams (UV set 0), per mesh, an empty set counting 1; `islands_ratio`: islands / the artist's islands. A row that is not a method of this crate (`--external`) is another tool's layout read from its files and scored the same way; its `ms` is that tool's own time.\n\n",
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
            let tables =
                tables.map(|(t, n)| (t, n.iter().map(|x| x.to_string()).collect::<Vec<_>>()));
            let by_both = (
                "By the artist's chart and size** (medians; judge large charts on the flip-free ones)",
                ARTIST_GROUPS
                    .iter()
                    .flat_map(|g| BUCKETS.iter().map(move |b| format!("{} {}", g.0, b.0)))
                    .collect::<Vec<_>>(),
            );
            for (title, names) in tables.into_iter().chain([by_both]) {
                s += &format!("**{title}\n\n| method | group | charts | pack | artist_rmse | e_conf | s_rect | share with a flip |\n|---|---|---|---|---|---|---|---|\n");
                for (m, r) in &self.rows {
                    for b in &names {
                        if let Some(e) = r.buckets.get(b) {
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
            let groups = ["<16", "16-39", ">=40", "artist flip-free >=40"];
            s += &format!(
                "**The artists' proportions** (medians; `stretched`: artist_rmse once each chart is stretched along its own axes to the proportions closest to the artist's, `metrics::artist_rmse_stretched`; `aspect`: the factor by which that stretch changes its aspect ratio, 1 for none)\n\n| method | artist_rmse | stretched | aspect | {} |\n|---|---|---|---|{}\n",
                groups.map(|g| format!("stretched, {g}")).join(" | "),
                "---|".repeat(groups.len())
            );
            for (m, r) in &self.rows {
                let st = |k: &str| r.stats.get(k).map_or(f64::NAN, |v| v.0);
                let by: Vec<String> = groups
                    .iter()
                    .map(|g| {
                        fmt(r
                            .buckets
                            .get(*g)
                            .and_then(|e| e.get("artist_rmse_stretched"))
                            .copied()
                            .unwrap_or(f64::NAN))
                    })
                    .collect();
                s += &format!(
                    "| {m} | {} | {} | {} | {} |\n",
                    fmt(st("artist_rmse")),
                    fmt(st("artist_rmse_stretched")),
                    fmt(st("artist_aspect")),
                    by.join(" | ")
                );
            }
            s += "\n";
        }
        if self.protocol == Protocol::B {
            let by_size = MESH_BUCKETS.map(|b| b.0);
            let tables: [(&str, &[&str], &[&str]); 2] = [
                (
                    "By mesh size** (medians; triangles per mesh)",
                    &by_size,
                    &["seam_f1", "islands_ratio", "pack", "e_conf", "ms"],
                ),
                (
                    "Meshes whose artist's layout has seams** (medians; the others score recall 1 whatever the method cuts)",
                    &[ARTIST_SEAMS_GROUP],
                    &SEAM_NAMES,
                ),
            ];
            for (title, names, keys) in tables {
                s += &format!(
                    "**{title}\n\n| method | group | meshes | {} |\n|---|---|---|{}\n",
                    keys.join(" | "),
                    "---|".repeat(keys.len())
                );
                for (m, r) in &self.rows {
                    for b in names {
                        if let Some(e) = r.buckets.get(*b) {
                            let g = |k: &str| e.get(k).copied().unwrap_or(f64::NAN);
                            let vals: Vec<String> = keys.iter().map(|k| fmt(g(k))).collect();
                            s += &format!(
                                "| {m} | {b} | {} | {} |\n",
                                g("samples"),
                                vals.join(" | ")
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
    fn protocol_b_scores_seams_and_the_artist_scores_one() {
        let mesh = grid_mesh();
        let methods = [Method::GT, Method::LSCM_ALIGN];
        let opts = EvalOptions {
            methods: methods.to_vec(),
            protocol: Protocol::B,
            reseam: true,
            ..Default::default()
        };
        let e = evaluate_mesh(&mesh, &opts).unwrap();
        let gt = e.samples[0].seams.unwrap();
        assert_eq!(
            (gt.precision, gt.recall, gt.f1, gt.islands_ratio),
            (1.0, 1.0, 1.0, 1.0)
        );
        // the artist's grid has no seam; whatever the method cuts, recall is 1
        assert_eq!(gt.artist_seams, 0);
        let m = e.samples[1].seams.unwrap();
        assert_eq!(m.recall, 1.0);
        assert_eq!(m.islands, e.samples[1].metrics.islands);
        // an external layout equal to the artist's scores like gt, and rows come out in order
        let x = evaluate_external(&mesh, &mesh, "copy", 2.5).unwrap();
        assert_eq!(x.seams, Some(gt));
        assert_eq!(x.metrics.islands, e.samples[0].metrics.islands);
        let mut e2 = e.clone();
        e2.samples.push(x);
        let rows: Vec<(Method, String)> = methods.iter().map(|&m| (m, String::new())).collect();
        let t = summarize_rows(
            Protocol::B,
            &rows,
            &["copy".to_string()],
            &[("grid".into(), Ok(e2))],
        );
        let labels: Vec<&str> = t.rows.iter().map(|r| r.0.as_str()).collect();
        assert_eq!(labels, ["gt", "lscm+align", "copy"]);
        assert_eq!(
            t.rows[0].1.samples, 1,
            "the external sample is not a gt sample"
        );
        assert_eq!(t.rows[2].1.stats["seam_f1"], (1.0, 1.0));
        assert_eq!(t.rows[2].1.stats["ms"], (2.5, 2.5));
        assert_eq!(t.rows[2].1.buckets["<200"]["samples"], 1.0);
        assert_eq!(t.rows[2].1.buckets[ARTIST_SEAMS_GROUP]["samples"], 0.0);
        let md = t.markdown();
        assert!(md.contains("seam_f1 | islands_ratio |"), "{md}");
        assert!(md.contains("| copy | <200 | 1 |"), "{md}");
        let j = t.to_json();
        assert_eq!(j["methods"]["gt"]["seam_f1_median"], 1.0);
        // old samples (no seams field) still read
        let mut v = serde_json::to_value(&e.samples[1]).unwrap();
        v.as_object_mut().unwrap().remove("seams");
        v["artist_rmse"] = Value::from(0.0);
        v["ms"] = Value::from(1.0);
        let back: Sample = serde_json::from_value(v).unwrap();
        assert_eq!((back.seams, back.external.as_str()), (None, ""));
        // protocol B has no stretched distance: NaN, written as null, read back as NaN
        assert!(back.artist_rmse_stretched.is_nan() && back.artist_aspect.is_nan());
    }

    #[test]
    fn a_protocol_b_row_does_not_depend_on_the_methods_beside_it() {
        let mesh = grid_mesh();
        let run = |methods: Vec<Method>| {
            let opts = EvalOptions {
                protocol: Protocol::B,
                methods: methods.clone(),
                ..Default::default()
            };
            // the model method has no weights here: it fails on the mesh, the others keep it
            let e = evaluate_mesh(&mesh, &opts).unwrap();
            summarize(Protocol::B, &methods, &[("grid".into(), Ok(e))])
        };
        let alone = run(vec![Method::LSCM_ALIGN]);
        let beside = run(vec![Method::MODEL, Method::GT, Method::LSCM_ALIGN]);
        let stats = |t: &Table, i: usize| {
            let mut s = t.rows[i].1.stats.clone();
            s.remove("ms");
            format!("{s:?}") // NaN (artist_rmse) equals itself as text
        };
        assert_eq!(beside.rows[2].1.samples, 1);
        assert_eq!(stats(&alone, 0), stats(&beside, 2));
        assert_eq!(beside.rows[0].1.samples, 0);
        assert_eq!(beside.failed.len(), 1, "{:?}", beside.failed);
        assert!(beside.failed[0].0.contains("grid (model)"));
        // the means are compensated sums: the order of the meshes does not change them
        let v: Vec<f64> = (0..1000)
            .map(|i| ((i * 7919) % 1000) as f64 / 1e3 * 10f64.powi(i % 13 - 3))
            .collect();
        let w = vec![1.0; v.len()];
        let mut r = v.clone();
        r.reverse();
        assert_eq!(
            metrics::mean_weighted(&v, &w).to_bits(),
            metrics::mean_weighted(&r, &w).to_bits()
        );
    }

    #[test]
    fn protocol_a_has_no_seam_columns() {
        let e = evaluate_mesh(&grid_mesh(), &EvalOptions::default()).unwrap();
        assert!(e.samples.iter().all(|s| s.seams.is_none()));
        let t = summarize(Protocol::A, &[Method::LSCM], &[("grid".into(), Ok(e))]);
        assert!(!t.rows[0].1.stats.contains_key("seam_f1"));
        assert!(!t.markdown().contains("seam_f1"));
    }

    #[test]
    fn small_and_large_charts_are_skipped_and_counted() {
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
        let n = mesh.faces.len();
        for (max, kept) in [(n - 1, false), (n, true)] {
            let e = evaluate_mesh(
                &mesh,
                &EvalOptions {
                    max_triangles: max,
                    ..Default::default()
                },
            )
            .unwrap();
            assert_eq!(!e.samples.is_empty(), kept, "max_triangles {max} of {n}");
            assert_eq!(e.skipped.get("too_large"), (!kept).then_some(&1));
        }
    }
}
