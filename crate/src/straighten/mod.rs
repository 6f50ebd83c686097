//! Learned straightening: which boundary runs of a chart an artist would lay straight along an axis, decided
//! by a small model and executed exactly.
//!
//! Where it sits: after a flattener and alignment (`lscm+straighten` = LSCM → 3D scale → align →
//! [`straighten`], per chart), in place of [`crate::rectify`]'s fixed thresholds. The pipeline, per chart:
//! 0. **Already straight**: a layout whose every boundary edge lies within [`ON_AXIS`] degrees of an axis comes
//!    back as it is (there is nothing to straighten, and no model or solve is run).
//! 1. **Score**: the [`BoundaryGraph`] of the chart (one node per boundary edge, neighbours along the loop, the
//!    chart as the group) with its [`boundary::FEATURES`] measured on the aligned layout and on the surface; the
//!    boundary model ([`BoundaryNet`], the network of [`crate::gnn`]) gives each edge the probability that
//!    the artist has it on an axis.
//! 2. **Runs**: the edges at or above the threshold, split where their direction (a chord over up to two edges
//!    either side, within the stretch of likely edges) changes axis, are runs; a run whose chord is more than
//!    [`MAX_RUN_DEVIATION`] degrees off its axis is dropped, and a run is broken at an *ear* (a vertex whose two
//!    boundary edges belong to one triangle, which a straight line would flatten).
//! 3. **Execute**: [`crate::classic::lscm_straight`], LSCM with each run's vertices tied to one line parallel
//!    to its axis: an exact linear constraint, so a right decision straightens the run whole.
//! 4. **Guard**: the result is kept only if it is valid ([`crate::post::Validity::is_valid`]: no flipped
//!    triangle, boundary loops simple and disjoint, exact tests), has no more zero-area triangles than the
//!    input and its area-weighted mean conformal distortion is at most [`StraightenOptions::max_distortion`];
//!    otherwise the least confident quarter of the runs is dropped and it is solved again, up to
//!    [`StraightenOptions::attempts`] times. When nothing passes, the input comes back with the reason.
//!
//! | item | what |
//! |---|---|
//! | [`boundary`] | [`BoundaryGraph`], features, the artists' labels ([`boundary::artist_labels`]) |
//! | [`BoundaryNet`] | the weights (safetensors, built in with int8 matrices) and the per-edge probabilities |
//! | [`StraightenOptions`], [`straighten`] → [`StraightenOutcome`] | the executor |
//! | `train` | the trainer behind `dreamuv train-straighten` and the label scores (native, `train`) |

use std::collections::HashMap;
use std::sync::OnceLock;

use glam::Vec2;
use serde::{Deserialize, Serialize};

use crate::charts::Patch;
use crate::classic::{self, StraightRun};
use crate::gnn::{EdgeNet, NetConfig};
use crate::{post, Error, Result};

pub mod boundary;
#[cfg(all(feature = "train", not(target_arch = "wasm32")))]
pub mod train;

pub use boundary::BoundaryGraph;

/// A run whose chord is farther than this from its axis (degrees) is not straightened.
pub const MAX_RUN_DEVIATION: f64 = 30.0;

/// A chart whose every boundary edge lies this close to an axis (degrees) is already straight: it comes back
/// as it is, since tying its runs to lines would move no vertex by more than 2e-5 of its edge's length.
pub const ON_AXIS: f64 = 1e-3;

/// The metadata key of the boundary model's [`NetConfig`].
pub const CONFIG_KEY: &str = "boundary_config";

/// The shipped weights (`dreamuv train-straighten`; command and log in `crate/weights/`).
static BUILTIN: &[u8] = include_bytes!("../../weights/boundary.safetensors");

/// Loaded boundary-model weights.
#[derive(Debug, Clone)]
pub struct BoundaryNet(EdgeNet);

impl BoundaryNet {
    /// Read weights written by `dreamuv train-straighten` (f16 or f32, matrices also int8 as `dreamuv
    /// quantize` writes them; the config in the metadata).
    pub fn from_safetensors(bytes: &[u8]) -> Result<BoundaryNet> {
        EdgeNet::from_safetensors(bytes, CONFIG_KEY, boundary::FEATURES, "boundary weights")
            .map(BoundaryNet)
    }

    /// The shipped weights, read once.
    pub fn builtin() -> Result<&'static BoundaryNet> {
        static NET: OnceLock<std::result::Result<BoundaryNet, String>> = OnceLock::new();
        NET.get_or_init(|| BoundaryNet::from_safetensors(BUILTIN).map_err(|e| e.to_string()))
            .as_ref()
            .map_err(|e| Error::Solver(e.clone()))
    }

    /// The configuration (the threshold is the one chosen on val).
    pub fn config(&self) -> &NetConfig {
        self.0.config()
    }

    /// What the training run recorded.
    pub fn metadata(&self) -> &HashMap<String, String> {
        self.0.metadata()
    }

    /// Per node of `graph`, the probability that the artist has the edge on an axis (`features` from
    /// [`BoundaryGraph::features`]; `groups`: the chart of each node when several charts go at once).
    pub fn probabilities(
        &self,
        graph: &BoundaryGraph,
        features: &[f32],
        groups: Option<&[u32]>,
    ) -> Vec<f32> {
        self.0
            .probabilities(features, &graph.nbrs, groups)
            .unwrap_or_else(|| vec![0.0; graph.len()])
    }
}

/// Options of [`straighten`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct StraightenOptions {
    /// Probability at and above which an edge is straightened; 0 takes the model's own (chosen on val).
    /// Valid: [0, 1].
    pub threshold: f32,
    /// Largest accepted area-weighted mean conformal distortion (E_conf) of the result. Default 1.5.
    /// Valid: >= 1.
    pub max_distortion: f64,
    /// Solves before giving up, each with the least confident quarter of the runs dropped. Default 4.
    /// Valid: >= 1.
    pub attempts: usize,
}

impl StraightenOptions {
    /// Refuse options outside their valid ranges ([`Error::InvalidOption`] naming the field).
    pub fn validate(&self) -> Result<()> {
        let bad = |name: &'static str, reason: &str| {
            Err(Error::InvalidOption {
                name,
                reason: reason.into(),
            })
        };
        if !(0.0..=1.0).contains(&self.threshold) {
            return bad("threshold", "must be in [0, 1]");
        }
        if !(self.max_distortion >= 1.0) {
            return bad("max_distortion", "must be at least 1");
        }
        if self.attempts == 0 {
            return bad("attempts", "must be at least 1");
        }
        Ok(())
    }
}

impl Default for StraightenOptions {
    fn default() -> Self {
        StraightenOptions {
            threshold: 0.0,
            max_distortion: 1.5,
            attempts: 4,
        }
    }
}

/// What [`straighten`] did.
#[derive(Debug, Clone, PartialEq)]
pub struct StraightenOutcome {
    /// The straightened UVs at 3D scale, or the input unchanged when not applied.
    pub uv: Vec<Vec2>,
    /// Whether a straightened layout was accepted.
    pub applied: bool,
    /// The runs of the accepted layout (empty when not applied).
    pub runs: Vec<StraightRun>,
    /// Why nothing was accepted (`None` when applied).
    pub reason: Option<String>,
    /// Constrained solves run (0 when the chart was already straight or had no likely run; at most
    /// [`StraightenOptions::attempts`]).
    pub solves: usize,
}

/// One candidate run with its confidence.
struct Scored {
    run: StraightRun,
    confidence: f32,
}

/// The runs of step 2 (module docs) from per-node probabilities.
fn runs(graph: &BoundaryGraph, uv: &[Vec2], prob: &[f32], threshold: f32) -> Vec<Scored> {
    let q = |v: u32| uv[v as usize].as_dvec2();
    let mut out = Vec::new();
    let mut node = 0usize;
    for lp in &graph.loops {
        let m = lp.len();
        let on: Vec<bool> = (0..m).map(|i| prob[node + i] >= threshold).collect();
        // start after an edge that is off (or anywhere when all are on: a run all round has a zero chord,
        // which the deviation rule drops)
        let start = (0..m).find(|&i| !on[i]).map_or(0, |i| (i + 1) % m);
        // per on-edge, its axis by the chord over up to two edges either side within its stretch
        let mut axis = vec![usize::MAX; m];
        let mut k = 0;
        while k < m {
            let i = (start + k) % m;
            if !on[i] {
                k += 1;
                continue;
            }
            let mut len = 0;
            while len < m && on[(i + len) % m] && k + len < m {
                len += 1;
            }
            for s in 0..len {
                let a = s.saturating_sub(2);
                let b = (s + 2).min(len - 1);
                let d = q(lp[(i + b + 1) % m]) - q(lp[(i + a) % m]);
                axis[(i + s) % m] = if d.x.abs() >= d.y.abs() { 0 } else { 1 };
            }
            k += len;
        }
        // maximal same-axis stretches, broken at ears
        let mut k = 0;
        while k < m {
            let i = (start + k) % m;
            if axis[i] == usize::MAX {
                k += 1;
                continue;
            }
            let mut verts = vec![lp[i], lp[(i + 1) % m]];
            let mut conf = prob[node + i];
            let mut len = 1;
            while k + len < m {
                let j = (i + len) % m;
                if axis[j] != axis[i] {
                    break;
                }
                let (prev, here) = (graph.faces[node + (j + m - 1) % m], graph.faces[node + j]);
                if prev.is_some() && prev == here {
                    break; // an ear
                }
                verts.push(lp[(j + 1) % m]);
                conf += prob[node + j];
                len += 1;
            }
            let chord = q(*verts.last().unwrap_or(&lp[i])) - q(verts[0]);
            if boundary::axis_deviation(chord) <= MAX_RUN_DEVIATION
                && (if axis[i] == 0 {
                    chord.x.abs() >= chord.y.abs()
                } else {
                    chord.y.abs() > chord.x.abs()
                })
            {
                out.push(Scored {
                    run: StraightRun {
                        vertices: verts,
                        axis: axis[i],
                    },
                    confidence: conf / len as f32,
                });
            }
            // an ear ends a run and its second edge stays free
            k += len + usize::from(k + len < m && axis[(i + len) % m] == axis[i]);
        }
        node += m;
    }
    out
}

/// Straighten one chart's boundary where the boundary model says the artist would (module docs).
///
/// `chart` is the chart (a [`Patch::surface`] is enough), `uv` its layout at 3D scale aligned to the axes
/// ([`classic::align_to_axes`]). Errors: [`Error::InvalidOption`] for options out of range; [`Error::Chart`]
/// when `uv` does not fit the chart, a used UV is not finite, or the chart is closed. A chart the model
/// leaves free, or whose every attempt fails the guard, is `Ok` with `applied: false` and the reason.
pub fn straighten(
    chart: &Patch,
    uv: &[Vec2],
    net: &BoundaryNet,
    opts: &StraightenOptions,
) -> Result<StraightenOutcome> {
    opts.validate()?;
    chart.require_boundary_uv(uv)?;
    let reject = |reason: String, solves: usize| {
        Ok(StraightenOutcome {
            uv: uv.to_vec(),
            applied: false,
            runs: Vec::new(),
            reason: Some(reason),
            solves,
        })
    };
    let graph = BoundaryGraph::new(chart);
    let q = |v: u32| uv[v as usize].as_dvec2();
    if graph
        .edges
        .iter()
        .all(|e| boundary::axis_deviation(q(e[1]) - q(e[0])) <= ON_AXIS)
    {
        return reject("the boundary already lies on the axes".into(), 0);
    }
    let features = graph.features(chart, uv);
    let prob = net.probabilities(&graph, &features, None);
    let threshold = if opts.threshold > 0.0 {
        opts.threshold
    } else {
        net.config().threshold
    };
    let mut cands = runs(&graph, uv, &prob, threshold);
    if cands.is_empty() {
        return reject("no boundary run is likely straight".into(), 0);
    }
    cands.sort_by(|a, b| b.confidence.total_cmp(&a.confidence));
    let (tris, loops) = (chart.proper(), chart.loops());
    let degenerate_before = post::degenerate_count(uv, tris);
    let mut keep = cands.len();
    let mut last = String::new();
    let mut solves = 0;
    for _ in 0..opts.attempts {
        let active: Vec<StraightRun> = cands[..keep].iter().map(|c| c.run.clone()).collect();
        solves += 1;
        match classic::lscm_straight(chart, uv, &active) {
            Ok(mut out) => {
                classic::scale_to_area(&mut out, chart.positions(), tris);
                let v = post::check_with_loops(&out, tris, loops);
                if !v.is_valid() {
                    last = format!(
                        "the straightened layout is not valid ({} flipped, {} boundary crossings)",
                        v.flipped,
                        v.crossings + v.extra_positive_loops
                    );
                } else if v.degenerate > degenerate_before {
                    last = format!(
                        "{} triangles lose their area",
                        v.degenerate - degenerate_before
                    );
                } else {
                    // the distortion only of a valid layout
                    let e = crate::metrics::mean_distortion(chart.positions(), tris, &out, tris)[0];
                    if e <= opts.max_distortion {
                        return Ok(StraightenOutcome {
                            uv: out,
                            applied: true,
                            runs: active,
                            reason: None,
                            solves,
                        });
                    }
                    last = format!("conformal distortion {e:.3} above {}", opts.max_distortion);
                }
            }
            Err(e) => last = format!("the constrained solve failed: {e}"),
        }
        if keep <= 1 {
            break;
        }
        keep -= keep.div_ceil(4);
    }
    reject(last, solves)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::classic::testmesh;
    use glam::Vec3;

    /// A grid bent into a saddle: LSCM bends its four sides.
    fn saddle(n: usize) -> (Vec<Vec3>, Vec<[u32; 3]>) {
        let (mut p, t) = testmesh::grid(n, n / 2, 0.0);
        for q in &mut p {
            q.y *= 0.5;
            q.z = 0.5 * ((q.x - 0.5).powi(2) - (q.y - 0.25).powi(2));
        }
        (p, t)
    }

    fn aligned_lscm(chart: &Patch, p: &[Vec3], t: &[[u32; 3]]) -> Vec<Vec2> {
        let mut uv = classic::lscm(chart).unwrap();
        classic::scale_to_area(&mut uv, p, t);
        classic::align_to_axes(&mut uv);
        uv
    }

    /// The mesh as one chart, its aligned LSCM layout and what the shipped model with the default options
    /// makes of it.
    fn straighten_default<'a>(
        p: &'a [Vec3],
        t: &'a [[u32; 3]],
    ) -> (Patch<'a>, Vec<Vec2>, StraightenOutcome) {
        let chart = Patch::new(0, p, t).unwrap();
        let uv = aligned_lscm(&chart, p, t);
        let out = straighten(
            &chart,
            &uv,
            BoundaryNet::builtin().unwrap(),
            &Default::default(),
        )
        .unwrap();
        (chart, uv, out)
    }

    #[test]
    fn the_shipped_model_straightens_a_bent_panel_into_a_valid_rectangle() {
        let (p, t) = saddle(10);
        let chart = Patch::new(0, &p, &t).unwrap();
        let uv = aligned_lscm(&chart, &p, &t);
        let net = BoundaryNet::builtin().unwrap();
        let g = BoundaryGraph::new(&chart);
        let prob = net.probabilities(&g, &g.features(&chart, &uv), None);
        assert!(prob.iter().all(|p| (0.0..=1.0).contains(p)));
        let out = straighten(&chart, &uv, net, &StraightenOptions::default()).unwrap();
        assert!(out.applied, "{:?}", out.reason);
        assert!(!out.runs.is_empty());
        assert!((1..=StraightenOptions::default().attempts).contains(&out.solves));
        for r in &out.runs {
            let c = |v: u32| out.uv[v as usize][1 - r.axis];
            assert!(
                r.vertices.iter().all(|&v| c(v) == c(r.vertices[0])),
                "{r:?}"
            );
        }
        let m = crate::metrics::evaluate(&p, &t, &out.uv, &t);
        let m0 = crate::metrics::evaluate(&p, &t, &uv, &t);
        assert_eq!((m.flipped_faces, m.overlap), (0, 0.0));
        assert!(m.pack > m0.pack, "pack {} vs LSCM {}", m.pack, m0.pack);
        assert!(m.e_conf <= StraightenOptions::default().max_distortion);
        // at 3D scale
        assert!(
            (m.area_uv / m.area_3d - 1.0).abs() < 1e-3,
            "{} vs {}",
            m.area_uv,
            m.area_3d
        );
    }

    #[test]
    fn a_layout_already_on_the_axes_comes_back_without_a_solve() {
        // a flat panel: LSCM lays it out as an axis-aligned rectangle already
        let (p, t) = testmesh::grid(6, 3, 0.0);
        let (_, uv, out) = straighten_default(&p, &t);
        assert!(!out.applied);
        assert_eq!((out.uv.as_slice(), out.solves), (uv.as_slice(), 0));
        assert!(out
            .reason
            .as_deref()
            .unwrap()
            .contains("already lies on the axes"));
        // the bent panel is not skipped
        let (p, t) = saddle(10);
        let chart = Patch::new(0, &p, &t).unwrap();
        let uv = aligned_lscm(&chart, &p, &t);
        let g = BoundaryGraph::new(&chart);
        let q = |v: u32| uv[v as usize].as_dvec2();
        assert!(g
            .edges
            .iter()
            .any(|e| boundary::axis_deviation(q(e[1]) - q(e[0])) > ON_AXIS));
    }

    #[test]
    fn a_round_disk_is_left_alone_or_kept_valid() {
        let (p, t) = testmesh::disk(4, 32);
        let (chart, uv, out) = straighten_default(&p, &t);
        if out.applied {
            assert!(crate::post::check(&chart, &out.uv).unwrap().is_valid());
        } else {
            assert_eq!(out.uv, uv, "the input comes back unchanged");
            assert!(out.reason.is_some());
        }
    }

    #[test]
    fn bad_input_is_an_error_and_bad_weights_are_refused() {
        let (p, t) = saddle(4);
        let chart = Patch::new(0, &p, &t).unwrap();
        let uv = aligned_lscm(&chart, &p, &t);
        let net = BoundaryNet::builtin().unwrap();
        assert!(straighten(&chart, &uv[1..], net, &Default::default()).is_err());
        let mut nan = uv.clone();
        nan[3] = Vec2::NAN;
        assert!(straighten(&chart, &nan, net, &Default::default()).is_err());
        for o in [
            StraightenOptions {
                threshold: 1.5,
                ..Default::default()
            },
            StraightenOptions {
                max_distortion: 0.5,
                ..Default::default()
            },
            StraightenOptions {
                attempts: 0,
                ..Default::default()
            },
        ] {
            assert!(matches!(
                straighten(&chart, &uv, net, &o),
                Err(Error::InvalidOption { .. })
            ));
        }
        assert!(BoundaryNet::from_safetensors(b"not weights").is_err());
        // the seam model's weights have another config key and other shapes
        let seams = include_bytes!("../../weights/seams.safetensors");
        assert!(BoundaryNet::from_safetensors(seams).is_err());
    }
}
