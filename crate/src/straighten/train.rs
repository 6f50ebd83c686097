//! Training and scoring the boundary model (native, `train` feature): the artist charts of a dataset split
//! → one [`BoundarySample`] per mesh (the [`BoundaryGraph`] of every chart on its aligned LSCM layout, the
//! chart as the group, the artist's labels) → [`crate::gnn::train::train`] with selection on val by the
//! pooled F1 of the straight class → f16 weights; and [`evaluate`], the label scores of the model, of the
//! executed layouts and of the classical methods' own choices, measured the same way.
//!
//! Samples are the charts protocol A scores (at least 4 triangles, flattenable), without mirror folds (a
//! folded artist chart has no frame in which its boundary means what it shows).
//!
//! | item | what |
//! |---|---|
//! | [`BoundarySample`], [`load_split`] | a split's charts as training samples (on threads) |
//! | [`train`] | the training run |
//! | [`evaluate`] → [`LabelReport`] | pooled label precision / recall / F1 and label consistency on a split |

use std::collections::HashMap;
use std::path::Path;

use glam::Vec2;
use serde::Serialize;

use super::boundary::{artist_labels, BoundaryGraph, AXIS_TOLERANCE, FEATURES};
use super::{straighten, BoundaryNet, StraightenOptions, CONFIG_KEY};
use crate::charts::{self, Chart, Connectivity};
use crate::gnn::train::{GraphRef, GraphSample, Selection};
pub use crate::gnn::train::{TrainOptions, Trained};
use crate::{Error, Method, Result};

/// One mesh's flip-free artist charts as one graph.
#[derive(Debug, Clone, Default)]
pub struct BoundarySample {
    /// The file (relative to the dataset).
    pub name: String,
    /// `[nodes, FEATURES]`.
    pub features: Vec<f32>,
    /// Neighbours (offset into this sample).
    pub nbrs: Vec<[u32; 4]>,
    /// The chart of each node (0-based within the sample).
    pub groups: Vec<u32>,
    /// The artist's labels.
    pub labels: Vec<Option<bool>>,
    /// Triangles of each chart (by group).
    pub triangles: Vec<usize>,
}

impl GraphSample for BoundarySample {
    fn graph(&self) -> GraphRef<'_> {
        GraphRef {
            x: &self.features,
            nbrs: &self.nbrs,
            groups: &self.groups,
            labels: &self.labels,
        }
    }
}

/// The charts protocol A scores (at least 4 triangles, flattenable, with UV area).
fn scored_charts(mesh: &crate::Mesh) -> Result<Vec<Chart>> {
    let layout = mesh.uv_layout(0)?;
    Ok(charts::from_layout(mesh, &layout, Connectivity::Edge)
        .into_iter()
        .filter(|c| c.len() >= 4 && c.is_flattenable() && c.area_uv > 0.0)
        .collect())
}

/// One chart's graph, features on its aligned LSCM layout, and the artist's labels (`None` when the chart
/// cannot be flattened).
fn chart_graph(c: &Chart) -> Option<(BoundaryGraph, Vec<Vec2>, Vec<f32>, Vec<Option<bool>>)> {
    let uv = Method::LSCM_ALIGN.flatten_chart(c).ok()?;
    let patch = c.patch().ok()?;
    let g = BoundaryGraph::new(&patch);
    let f = g.features(&patch, &uv);
    let l = artist_labels(&g, &c.uv, AXIS_TOLERANCE);
    Some((g, uv, f, l))
}

impl BoundarySample {
    /// The sample of one mesh with UV set 0 (the artist's layout).
    pub fn of_mesh(name: String, mesh: &crate::Mesh) -> Result<BoundarySample> {
        let mut s = BoundarySample {
            name,
            ..Default::default()
        };
        for c in scored_charts(mesh)? {
            if c.flipped_faces() > 0 {
                continue;
            }
            let Some((g, _, f, l)) = chart_graph(&c) else {
                continue;
            };
            let base = s.nbrs.len() as u32;
            let group = s.triangles.len() as u32;
            s.features.extend(f);
            s.nbrs.extend(g.nbrs.iter().map(|nb| nb.map(|o| o + base)));
            s.groups.extend(std::iter::repeat_n(group, g.len()));
            s.labels.extend(l);
            s.triangles.push(c.len());
        }
        Ok(s)
    }
}

/// The manifest rows of `split` as samples (meshes that fail to load or have no UVs are left out and
/// counted in the second value).
pub fn load_split(
    dataset: &Path,
    split: &str,
    threads: usize,
) -> Result<(Vec<BoundarySample>, usize)> {
    let files = crate::learned::train::split_files(dataset, split)?;
    let parts = crate::learned::train::par_map(&files, threads, |f| {
        std::fs::read(dataset.join(f))
            .map_err(Error::from)
            .and_then(|b| crate::io::load(&b, &Default::default()))
            .and_then(|a| BoundarySample::of_mesh(f.clone(), &a.mesh))
    })?;
    let failed = parts.iter().filter(|p| p.is_err()).count();
    Ok((parts.into_iter().filter_map(|p| p.ok()).collect(), failed))
}

/// Thresholds tried on val.
pub const THRESHOLDS: [f32; 11] = [0.25, 0.3, 0.35, 0.4, 0.45, 0.5, 0.55, 0.6, 0.65, 0.7, 0.75];

/// Pooled counts of a binary decision against labels: (both, predicted, labelled positive).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct Counts {
    /// Predicted and labelled straight.
    pub both: usize,
    /// Predicted straight.
    pub predicted: usize,
    /// Labelled straight.
    pub labelled: usize,
}

impl Counts {
    fn add(&mut self, pred: &[bool], labels: &[Option<bool>]) {
        for (p, l) in pred.iter().zip(labels) {
            let Some(l) = *l else { continue };
            self.both += (*p && l) as usize;
            self.predicted += *p as usize;
            self.labelled += l as usize;
        }
    }
    fn merge(&mut self, o: &Counts) {
        self.both += o.both;
        self.predicted += o.predicted;
        self.labelled += o.labelled;
    }
    /// (precision, recall, F1), pooled.
    pub fn prf(&self) -> (f64, f64, f64) {
        crate::metrics::precision_recall_f1(self.both, self.predicted, self.labelled)
    }
}

/// Pooled F1 of `net` on `samples` at each of [`THRESHOLDS`].
pub fn validate(net: &BoundaryNet, samples: &[BoundarySample]) -> Vec<(f32, f64)> {
    let probs: Vec<Vec<f32>> = samples
        .iter()
        .map(|s| {
            net.0
                .probabilities(&s.features, &s.nbrs, Some(&s.groups))
                .unwrap_or_else(|| vec![0.0; s.nbrs.len()])
        })
        .collect();
    THRESHOLDS
        .iter()
        .map(|&t| {
            let mut c = Counts::default();
            for (s, p) in samples.iter().zip(&probs) {
                let pred: Vec<bool> = p.iter().map(|&x| x >= t).collect();
                c.add(&pred, &s.labels);
            }
            (t, c.prf().2)
        })
        .collect()
}

/// Train on `train`, select on `val` (pooled F1 at the best of [`THRESHOLDS`], through the shipped f16
/// inference path); `log` receives each epoch's line, `on_best` each new best epoch's weights.
pub fn train(
    train: &[BoundarySample],
    val: &[BoundarySample],
    opts: &TrainOptions,
    meta: &HashMap<String, String>,
    log: &mut dyn FnMut(&str),
    on_best: &mut dyn FnMut(&[u8]),
) -> Result<Trained> {
    if val.is_empty() {
        return Err(Error::InvalidOption {
            name: "data",
            reason: "boundary training needs train and val meshes".into(),
        });
    }
    let score = |bytes: &[u8]| {
        Ok(crate::gnn::train::best_threshold(&validate(
            &BoundaryNet::from_safetensors(bytes)?,
            val,
        )))
    };
    let select = Selection {
        config_key: CONFIG_KEY,
        score_name: "val_f1_pooled",
        score: &score,
    };
    crate::gnn::train::train(train, FEATURES, opts, &select, meta, log, on_best)
}

/// The label scores of one split ([`evaluate`]): pooled counts per decision maker, over all flip-free charts
/// and over those of at least 40 triangles, and the labels' consistency.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct LabelReport {
    /// Meshes scored and meshes that failed to load.
    pub meshes: usize,
    /// Meshes that failed.
    pub failed: usize,
    /// Flip-free charts scored, and of them at least 40 triangles.
    pub charts: [usize; 2],
    /// Charts where the executor's straightened layout was accepted (all, >= 40).
    pub applied: [usize; 2],
    /// The executor's constrained solves over those charts (all, >= 40).
    pub solves: [usize; 2],
    /// Per decision maker (`model` = thresholded probabilities; `lscm+straighten`, `lscm+rectify`,
    /// `lscm+align` = the edges on an axis in that method's layout, in its best frame): counts over (all,
    /// >= 40-triangle) charts.
    pub counts: Vec<(String, [Counts; 2])>,
    /// Share of labelled edges whose label at 3° is the same at 1.5° and at 6°.
    pub stable_share: f64,
    /// Share of straight-labelled edges with a straight-labelled neighbour along the loop.
    pub coherent_share: f64,
    /// Share of labelled boundary length labelled straight.
    pub straight_length_share: f64,
}

/// Score `net` with the executor (`opts`) on `split` of `dataset` (module docs).
pub fn evaluate(
    dataset: &Path,
    split: &str,
    net: &BoundaryNet,
    opts: &StraightenOptions,
    threads: usize,
) -> Result<LabelReport> {
    const MAKERS: [&str; 4] = ["model", "lscm+straighten", "lscm+rectify", "lscm+align"];
    let threshold = if opts.threshold > 0.0 {
        opts.threshold
    } else {
        net.config().threshold
    };
    #[derive(Default)]
    struct Part {
        charts: [usize; 2],
        applied: [usize; 2],
        solves: [usize; 2],
        counts: [[Counts; 2]; 4],
        stable: [usize; 2],
        coherent: [usize; 2],
        length: [f64; 2],
    }
    let files = crate::learned::train::split_files(dataset, split)?;
    let parts = crate::learned::train::par_map(&files, threads, |f| -> Result<Part> {
        let bytes = std::fs::read(dataset.join(f))?;
        let mesh = crate::io::load(&bytes, &Default::default())?.mesh;
        let mut part = Part::default();
        for c in scored_charts(&mesh)? {
            if c.flipped_faces() > 0 {
                continue;
            }
            let Some((g, lscm, feats, labels)) = chart_graph(&c) else {
                continue;
            };
            let Ok(patch) = c.patch() else { continue };
            let big = usize::from(c.len() >= 40);
            let prob = net.probabilities(&g, &feats, None);
            let mut rect = lscm.clone();
            crate::method::rectify_or_keep(&c, &mut rect);
            let st = straighten(&patch, &lscm, net, opts)?;
            let preds: [Vec<bool>; 4] = [
                prob.iter().map(|&p| p >= threshold).collect(),
                on_axis(&g, &st.uv),
                on_axis(&g, &rect),
                on_axis(&g, &lscm),
            ];
            for b in 0..=big {
                part.charts[b] += 1;
                part.applied[b] += st.applied as usize;
                part.solves[b] += st.solves;
                for (k, p) in preds.iter().enumerate() {
                    part.counts[k][b].add(p, &labels);
                }
            }
            // consistency of the labels
            let fine = artist_labels(&g, &c.uv, AXIS_TOLERANCE / 2.0);
            let coarse = artist_labels(&g, &c.uv, AXIS_TOLERANCE * 2.0);
            for e in 0..g.len() {
                let Some(l) = labels[e] else { continue };
                part.stable[1] += 1;
                part.stable[0] += (fine[e] == Some(l) && coarse[e] == Some(l)) as usize;
                let len =
                    (c.uv[g.edges[e][1] as usize] - c.uv[g.edges[e][0] as usize]).length() as f64;
                part.length[1] += len;
                if l {
                    part.length[0] += len;
                    part.coherent[1] += 1;
                    let nb = g.nbrs[e];
                    part.coherent[0] += [nb[0], nb[1]]
                        .iter()
                        .any(|&o| o as usize != e && labels[o as usize] == Some(true))
                        as usize;
                }
            }
        }
        Ok(part)
    })?;
    let mut r = LabelReport {
        counts: MAKERS
            .iter()
            .map(|m| (m.to_string(), [Counts::default(); 2]))
            .collect(),
        ..Default::default()
    };
    let (mut stable, mut coherent, mut length) = ([0usize; 2], [0usize; 2], [0f64; 2]);
    for p in parts {
        let Ok(p) = p else {
            r.failed += 1;
            continue;
        };
        r.meshes += 1;
        for b in 0..2 {
            r.charts[b] += p.charts[b];
            r.applied[b] += p.applied[b];
            r.solves[b] += p.solves[b];
            for k in 0..4 {
                r.counts[k].1[b].merge(&p.counts[k][b]);
            }
            stable[b] += p.stable[b];
            coherent[b] += p.coherent[b];
            length[b] += p.length[b];
        }
    }
    r.stable_share = stable[0] as f64 / stable[1].max(1) as f64;
    r.coherent_share = coherent[0] as f64 / coherent[1].max(1) as f64;
    r.straight_length_share = length[0] / length[1].max(1e-300);
    Ok(r)
}

/// Per node, whether the layout `uv` has the edge on an axis of its best frame.
fn on_axis(g: &BoundaryGraph, uv: &[Vec2]) -> Vec<bool> {
    artist_labels(g, uv, AXIS_TOLERANCE)
        .into_iter()
        .map(|l| l == Some(true))
        .collect()
}

impl LabelReport {
    /// The report as a markdown table.
    pub fn markdown(&self) -> String {
        let mut s = format!(
            "{} meshes ({} failed), {} flip-free artist charts ({} of >= 40 triangles); the executor straightened {} ({} of >= 40), with {:.2} constrained solves per chart ({:.2} on >= 40).\n\n",
            self.meshes,
            self.failed,
            self.charts[0],
            self.charts[1],
            self.applied[0],
            self.applied[1],
            self.solves[0] as f64 / self.charts[0].max(1) as f64,
            self.solves[1] as f64 / self.charts[1].max(1) as f64
        );
        s += "| straight edges by | P | R | F1 | P >= 40 | R >= 40 | F1 >= 40 |\n|---|---|---|---|---|---|---|\n";
        for (name, c) in &self.counts {
            let (p, r, f) = c[0].prf();
            let (p4, r4, f4) = c[1].prf();
            s += &format!("| {name} | {p:.3} | {r:.3} | {f:.3} | {p4:.3} | {r4:.3} | {f4:.3} |\n");
        }
        s += &format!(
            "\nLabels: {:.1}% of labelled boundary length is straight; {:.1}% of labels are the same at 1.5° and 6° as at 3°; {:.1}% of straight edges have a straight neighbour.\n",
            100.0 * self.straight_length_share,
            100.0 * self.stable_share,
            100.0 * self.coherent_share
        );
        s
    }
}
