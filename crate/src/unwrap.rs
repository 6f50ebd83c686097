//! Unwrapping a whole mesh, one pipeline: charts → per-chart flattening → validity → packing, with per-chart
//! fallbacks.
//!
//! What runs is described by data: [`UnwrapOptions`] holds the seams source (`reseam`, `seams`, `uv_set`), the
//! per-chart [`Method`] (flattener, align, rectify), the sampler settings of the learned flattener and the
//! packing. The stages:
//!
//! | stage | item |
//! |---|---|
//! | the charts: the file's seams, or new ones | [`mesh_charts`] |
//! | flatten every chart (with fallbacks) and make it valid | [`flatten`] → [`Flattened`] |
//! | the learned flattener, many charts per batch | [`flatten_charts_model`] |
//! | pack the islands into `[0,1]²` (re-runnable alone) | [`Flattened::pack`] |
//! | all of it | [`unwrap_mesh`], [`unwrap_mesh_with`] |
//! | every method on one mesh, scored (protocol B, the page's table) | [`compare`] |
//! | progress and cancellation | [`Stage`], [`Control`] |
//!
//! One bad chart never fails the file: a chart the method cannot flatten (closed, non-manifold, solver
//! failure) is projected onto its best-fit plane instead, and the warning names it. Every flattened chart then
//! goes through [`post::finalize`] (unless [`UnwrapOptions::validate`] is off): flipped triangles and
//! self-overlap are repaired there, and each repair is a warning naming the chart.
//!
//! Charts come from the mesh's own seams (UV set [`UnwrapOptions::uv_set`]) when it has UVs; a mesh without
//! UVs (or with [`UnwrapOptions::reseam`]) gets new seams from [`seams::segment`], which also cuts any chart of
//! the file's seams that cannot be flattened (closed, with handles, non-manifold) into disks.
//!
//! ```
//! use glam::{Vec2, Vec3};
//! let p = [Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::new(1.0, 1.0, 0.2)];
//! let uv = [Vec2::ZERO, Vec2::X, Vec2::Y, Vec2::ONE];
//! let mesh = dreamuv::Mesh::from_triangles(&p, &[[0, 1, 2], [1, 3, 2]], Some(&uv)).unwrap();
//! let out = dreamuv::unwrap::unwrap_mesh(&mesh, &dreamuv::UnwrapOptions::default()).unwrap();
//! assert_eq!(out.charts.len(), 1);
//! assert!(out.layout.uv.iter().all(|q| q.x >= 0.0 && q.y <= 1.0));
//! ```

use glam::Vec2;
use serde::{Deserialize, Serialize};

use crate::charts::{self, Chart, Connectivity, Patch};
use crate::classic;
#[cfg(feature = "learned")]
use crate::learned;
#[cfg(feature = "learned")]
use crate::learned::features::ChartGraph;
use crate::learned::{Model, SampleOptions};
pub use crate::method::{rectify_or_keep, Flattener, Method};
use crate::metrics::Metrics;
use crate::pack::{self, PackOptions};
use crate::par;
use crate::post::{self, FinalizeOptions, FinalizeReport, Repair};
use crate::seams::{self, SeamOptions};
use crate::straighten::StraightenOptions;
use crate::{metrics, Error, Mesh, Result, UvLayout};

/// A stage of the pipeline, as progress reports name it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Stage {
    /// The charts are known (`done = total =` their number).
    Charts,
    /// Flattening: charts done (classical), or Euler steps done over all batches and samples (learned).
    Flatten,
    /// Packing is done.
    Pack,
}

impl Stage {
    /// The name progress reports use: `charts`, `flatten`, `pack`.
    pub fn name(self) -> &'static str {
        match self {
            Stage::Charts => "charts",
            Stage::Flatten => "flatten",
            Stage::Pack => "pack",
        }
    }
}

/// What a progress callback answers: go on, or stop (the call then returns [`Error::Cancelled`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Control {
    /// Go on.
    #[default]
    Continue,
    /// Stop as soon as possible.
    Stop,
}

/// A progress callback: `(stage, done, total)`, answering whether to go on.
pub type Progress<'a> = dyn FnMut(Stage, usize, usize) -> Control + 'a;

/// A progress callback that never stops.
pub fn no_progress(_: Stage, _: usize, _: usize) -> Control {
    Control::Continue
}

fn go_on(c: Control) -> Result<()> {
    match c {
        Control::Continue => Ok(()),
        Control::Stop => Err(Error::Cancelled),
    }
}

/// Options for [`unwrap_mesh`]. The same struct is shown by the CLI, the wasm API and result files.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct UnwrapOptions {
    /// Flattening method. Default [`Method::LSCM_ALIGN`]; the CLI, the JS engine and the page default to
    /// [`Method::RECOMMENDED`], `lscm+rectify+aspect+proportions`.
    pub method: Method,
    /// The UV set whose seams define the charts when the mesh has one. Default 0.
    pub uv_set: usize,
    /// Packing into `[0,1]²`.
    pub pack: PackOptions,
    /// Cut new seams ([`seams::segment`]) even when the mesh has UVs: the file's seams are ignored. Default
    /// false (the file's seams are kept; a mesh without UVs always gets new seams).
    pub reseam: bool,
    /// Options of the automatic seams.
    pub seams: SeamOptions,
    /// Options of the straightening methods (`lscm+straighten`, `model+straighten`): the boundary model's
    /// threshold, the executor's distortion bound and attempts.
    pub straighten: StraightenOptions,
    /// Make every flattened chart valid (no flipped triangle, no self-overlap) with [`post::finalize`] before
    /// packing; repairs become warnings. Default true.
    pub validate: bool,
    /// The learned method's sampler: Euler steps and seed.
    pub sample: SampleOptions,
    /// The learned method: layouts drawn per chart (seeds `seed`, `seed + 1`, ...); the flip-free one that packs
    /// best is kept. Default 1. Valid: 1..=64.
    pub samples: usize,
    /// The learned method: the smallest chart (in triangles) the model flattens; smaller ones take the
    /// method's classical substitute ([`Method::classical_substitute`]: `lscm` with the same boundary stage),
    /// and their [`ChartReport::method`] says so. Default 4, the smallest chart the model is trained on
    /// (`dreamuv train`'s charts, as protocol A's). New seams leave many quads (two triangles): charts of 1-3
    /// triangles hold 45% of the chart vertices of the Node bench's 49 test meshes (README, "Browser API").
    /// On val's charts of 1-3 triangles the
    /// model ties `lscm+rectify` at the median (artist_rmse 0.1832 against 0.1827; `dreamuv eval --split val
    /// --min-triangles 1 --max-triangles 3`) at its full cost per vertex. 1 runs the model on every chart.
    pub model_min_triangles: usize,
    /// Largest number of charts unwrapped; a mesh (or a new segmentation) with more fails with
    /// [`Error::TooLarge`] before any chart is flattened. Bounds the time of confetti layouts (one island per
    /// triangle). Default 100,000.
    pub max_charts: usize,
}

impl Default for UnwrapOptions {
    fn default() -> Self {
        UnwrapOptions {
            method: Method::default(),
            uv_set: 0,
            pack: PackOptions::default(),
            reseam: false,
            seams: SeamOptions::default(),
            straighten: StraightenOptions::default(),
            validate: true,
            sample: SampleOptions::default(),
            samples: 1,
            model_min_triangles: 4,
            max_charts: 100_000,
        }
    }
}

/// What happened to one chart.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ChartReport {
    /// Chart id (order of first face).
    pub id: usize,
    /// Number of triangles.
    pub faces: usize,
    /// The method that produced the chart's UVs ("planar" for the fallback).
    pub method: String,
    /// Why the requested method was not used, if it was not.
    pub fallback: Option<String>,
    /// What [`post::finalize`] found and did (`None` when it did not run).
    #[serde(default)]
    pub validity: Option<FinalizeReport>,
}

/// The result of [`unwrap_mesh`].
#[derive(Debug, Clone, PartialEq)]
pub struct Unwrapped {
    /// The new layout, one UV face per mesh face, islands packed into `[0,1]²`.
    pub layout: UvLayout,
    /// One report per chart.
    pub charts: Vec<ChartReport>,
    /// Everything the user should know (fallbacks, mesh-level notes), one line each.
    pub warnings: Vec<String>,
}

/// A sample whose mean conformal distortion (area-weighted E_conf) is above this counts as failed, like an
/// invalid one: a flow can land on a valid layout that squashes a few triangles almost flat, and then the
/// chart's prior serves better.
#[cfg(feature = "learned")]
const MAX_SAMPLE_E_CONF: f64 = 4.0;

/// Whether a layout counts: valid, and a mean E_conf not above `bound` (an undefined one, NaN, does not
/// count against it).
#[cfg(feature = "learned")]
fn acceptable(valid: bool, e_conf: f64, bound: f64) -> bool {
    valid && !(e_conf > bound)
}

/// Vertex budget of one sampling batch (many charts in one graph).
#[cfg(feature = "learned")]
const MODEL_BATCH_VERTICES: usize = 4000;

/// Flatten charts with the learned model: encode each ([`crate::learned::Config::encode`]: the LSCM prior, or
/// the straightened one whose runs every sample keeps), sample `samples` layouts per chart in
/// batches, bring them to 3D scale and [`Method::shape`] them with `method` (align, and rectify for
/// `model+rectify`); flipped triangles are repaired inside the sample's boundary ([`post::finalize`], interior
/// re-solve only). Per chart the valid layout that packs best is kept (a sample is valid when it has no flip or
/// boundary crossing and a mean E_conf of at most [`MAX_SAMPLE_E_CONF`]); a chart with no valid sample gets its
/// (equally processed) LSCM prior when that is valid (the flag beside the UVs says so). One result per chart
/// (an error for charts that cannot be encoded, e.g. not a disk).
///
/// `progress(done, total)` counts Euler steps over all batches and samples; [`Control::Stop`] ends the work
/// after the current batch with [`Error::Cancelled`].
#[cfg(feature = "learned")]
pub fn flatten_charts_model(
    model: &Model,
    charts: &[&Chart],
    method: Method,
    straighten: &StraightenOptions,
    sample: &SampleOptions,
    samples: usize,
    progress: &mut dyn FnMut(usize, usize) -> Control,
) -> Result<Vec<Result<(Vec<Vec2>, bool)>>> {
    let encoded: Vec<Result<ChartGraph>> = par::map(charts.to_vec(), |c| {
        if !c.is_flattenable() {
            return Err(Error::Chart {
                chart: c.id,
                reason: format!("cannot be flattened: {:?}", c.topology),
            });
        }
        c.patch().and_then(|p| model.config().encode(&p))
    });
    let mut best: Vec<Option<(f64, Vec<Vec2>)>> = vec![None; charts.len()];
    let mut errors: Vec<Option<Error>> =
        encoded.iter().map(|e| e.as_ref().err().cloned()).collect();
    let ok: Vec<usize> = (0..charts.len()).filter(|&i| encoded[i].is_ok()).collect();
    let groups = learned::batches(&ok, |i| charts[i].positions.len(), MODEL_BATCH_VERTICES);
    let samples = samples.clamp(1, 64);
    let steps = sample.steps.clamp(1, 256);
    let total = groups.len() * samples * steps;
    let mut done = 0;
    // Aligned (and rectified) 3D-scale layout of a normalised one, with flips repaired inside a kept
    // boundary; scored flip-free (and, for a sample, of bounded distortion) first, then by pack.
    let finish =
        |c: &Chart, g: &ChartGraph, uv: &[[f32; 2]], bound: f64| -> Option<(f64, Vec<Vec2>)> {
            let mut uv = uv.to_vec();
            g.keep_runs(&mut uv);
            let mut uv = g.to_chart_uv(&uv);
            if uv.iter().any(|p| !p.is_finite()) {
                return None;
            }
            // the chart's surface once, for the boundary stage and the repair; the prior's runs are
            // axis-parallel already: no rotation there, only the method's boundary stage
            let patch = c.surface();
            match (&patch, g.runs.is_empty()) {
                (Ok(p), true) => method.shape_patch(c, p, &mut uv, straighten),
                (Ok(p), false) => method.boundary_stage(c, p, &mut uv, straighten, false),
                (Err(_), true) => method.align_stage(&mut uv),
                (Err(_), false) => {}
            }
            let valid = patch
                .and_then(|p| post::finalize(&p, &mut uv, &FinalizeOptions::INTERIOR_ONLY))
                .is_ok_and(|r| r.after.is_valid());
            let [e_conf, pack] =
                metrics::e_conf_and_pack(&c.positions, &c.triangles, &uv, &c.triangles);
            let valid = acceptable(valid, e_conf, bound);
            let score = pack.min(1.0) - if valid { 0.0 } else { 10.0 };
            Some((score, uv))
        };
    // the batches in waves on the threads there are (one at a time on one); progress and cancellation
    // between batches, the best sample per chart kept in batch order
    let wave = par::threads();
    for k in 0..samples {
        // Automatic temperature: the first sample is the model's most likely layout, the others explore.
        let temperature = match (sample.temperature, k) {
            (None, 1..) => Some(1.0),
            (t, _) => t,
        };
        let opts = SampleOptions {
            seed: sample.seed.wrapping_add(k as u64),
            temperature,
            ..sample.clone()
        };
        for batch in groups.chunks(wave) {
            let outs: Vec<Result<Vec<Option<(f64, Vec<Vec2>)>>>> =
                par::map(batch.iter().collect(), |group: &Vec<usize>| {
                    let graphs: Vec<&ChartGraph> = group
                        .iter()
                        .filter_map(|&i| encoded[i].as_ref().ok())
                        .collect();
                    let uvs = model.sample(&graphs, &opts, &mut |_, _| {})?;
                    Ok(group
                        .iter()
                        .zip(uvs)
                        .map(|(&i, uv)| {
                            let g = encoded[i].as_ref().ok()?;
                            finish(charts[i], g, &uv, MAX_SAMPLE_E_CONF)
                        })
                        .collect::<Vec<_>>())
                });
            for (group, out) in batch.iter().zip(outs) {
                match out {
                    Err(e) => group.iter().for_each(|&i| errors[i] = Some(e.clone())),
                    Ok(found) => {
                        for (&i, found) in group.iter().zip(found) {
                            let Some((score, uv)) = found else { continue };
                            if best[i].as_ref().is_none_or(|(s, _)| score > *s) {
                                best[i] = Some((score, uv));
                            }
                        }
                    }
                }
                done += steps;
                go_on(progress(done, total))?;
            }
        }
    }
    // A chart none of whose samples is valid gets its prior (LSCM or straightened, processed as the samples
    // were) when that one is valid: the model never makes a chart worse than its classical start.
    let mut prior_used = vec![false; charts.len()];
    for &i in &ok {
        if best[i].as_ref().is_some_and(|(s, _)| *s >= 0.0) {
            continue;
        }
        let Ok(g) = &encoded[i] else { continue };
        if let Some((score, uv)) = finish(charts[i], g, &g.prior, f64::INFINITY) {
            if score >= 0.0 {
                best[i] = Some((score, uv));
                prior_used[i] = true;
            }
        }
    }
    Ok((0..charts.len())
        .map(|i| match (best[i].take(), errors[i].take()) {
            (Some((_, uv)), _) => Ok((uv, prior_used[i])),
            (None, Some(e)) => Err(e),
            (None, None) => Err(Error::Solver(format!(
                "chart {}: the model gave no finite layout",
                charts[i].id
            ))),
        })
        .collect())
}

/// The charts [`unwrap_mesh`] flattens: the mesh's seams in `opts.uv_set` if it has that set (and
/// `opts.reseam` is off), else new seams from [`seams::segment`] (a note is added to `warnings`). Charts of
/// the file's seams that cannot be flattened (closed, with handles, non-manifold) are cut into disks by
/// [`seams::segment`] as well, each with a warning, unless `opts.method` keeps the file's layout (`gt`).
pub fn mesh_charts(mesh: &Mesh, opts: &UnwrapOptions, warnings: &mut Vec<String>) -> Vec<Chart> {
    let all = || (0..mesh.faces.len() as u32).collect::<Vec<_>>();
    let base = if opts.reseam {
        None
    } else {
        match mesh.uv_layout(opts.uv_set) {
            Ok(layout) => Some(layout),
            Err(e) => {
                warnings.push(format!("{e}; new seams were cut"));
                None
            }
        }
    };
    let Some(base) = base else {
        let cut = new_seams(mesh, &all(), &opts.seams, warnings);
        return charts::from_layout(
            mesh,
            &seams::cut_layout(mesh, None, &cut),
            Connectivity::Edge,
        );
    };
    let charts = charts::from_layout(mesh, &base, Connectivity::Edge);
    if opts.method.is_source() || charts.iter().all(|c| c.is_flattenable()) {
        return charts;
    }
    let mut recut = seams::Cut::default();
    for c in charts.iter().filter(|c| !c.is_flattenable()) {
        let pieces = new_seams(mesh, &c.faces, &opts.seams, warnings);
        warnings.push(format!(
            "chart {} ({} triangles) cannot be flattened on the file's seams ({:?}); cut into {} charts",
            c.id,
            c.len(),
            c.topology,
            pieces.charts.len()
        ));
        recut.charts.extend(pieces.charts);
        recut.slits.extend(pieces.slits);
    }
    charts::from_layout(
        mesh,
        &seams::cut_layout(mesh, Some(&base), &recut),
        Connectivity::Edge,
    )
}

/// New seams for `faces` as `opts.mode` says; where the learned seams are not available (weights that do not
/// load), the heuristic ones, with a warning.
fn new_seams(
    mesh: &Mesh,
    faces: &[u32],
    opts: &SeamOptions,
    warnings: &mut Vec<String>,
) -> seams::Cut {
    match seams::cut(mesh, faces, opts) {
        Ok(cut) => cut,
        Err(e) => {
            warnings.push(format!("{e}; the heuristic seams were cut instead"));
            seams::execute::heuristic(mesh, faces, opts)
        }
    }
}

/// Without the `learned` feature there is no [`Model`] to pass, so this is never called.
#[cfg(not(feature = "learned"))]
pub fn flatten_charts_model(
    model: &Model,
    _charts: &[&Chart],
    _method: Method,
    _straighten: &StraightenOptions,
    _sample: &SampleOptions,
    _samples: usize,
    _progress: &mut dyn FnMut(usize, usize) -> Control,
) -> Result<Vec<Result<(Vec<Vec2>, bool)>>> {
    match *model {}
}

/// Reflect a mirrored layout (total signed UV area below zero) across the v axis, so the island's UV winding
/// agrees with its faces' 3D winding; negating u is exact, so validity is kept.
fn orient_positive(uv: &mut [Vec2], tris: &[[u32; 3]]) {
    let signed: f64 = tris
        .iter()
        .filter(|t| t.iter().all(|&i| (i as usize) < uv.len()))
        .map(|t| crate::signed_area_2d(uv, t))
        .filter(|a| a.is_finite())
        .sum();
    if signed < 0.0 {
        uv.iter_mut().for_each(|p| p.x = -p.x);
    }
}

/// The grid the written file's coordinates lie on: multiples of 2⁻²⁴ in `[0,1]`. On it `1 - v` (the glTF
/// file stores v downwards) is exact in f32, and so is every orientation determinant in f64, so what is
/// checked is what is stored, bit for bit.
const STORED_GRID: f64 = (1u32 << 24) as f64;

/// Round packed UVs (in `[0,1]²`) to [`STORED_GRID`] (a move of at most 2⁻²⁵, far below any padding).
fn to_stored_grid(uv: &mut [Vec2]) {
    for p in uv.iter_mut() {
        for x in [&mut p.x, &mut p.y] {
            if x.is_finite() {
                *x = (((*x as f64).clamp(0.0, 1.0) * STORED_GRID).round() / STORED_GRID) as f32;
            }
        }
    }
}

/// Packing scales and moves every island in f32 and the file stores the coordinates on [`STORED_GRID`], which
/// can flip a sliver triangle (one of near-zero area) that was valid before. Re-check each packed chart exactly
/// on the stored grid; repair one that flipped by re-solving its interior in place (its boundary, hence the
/// packing, unchanged) or snapping its slivers, and round again (at most three rounds). What still flips is
/// left to [`detach_flipped`].
fn recheck_after_packing(charts: &[Chart], uvs: &mut [Vec<Vec2>]) {
    for (chart, uv) in charts.iter().zip(uvs.iter_mut()) {
        let (n, tris) = (chart.positions.len(), &chart.triangles);
        let in_range = uv.len() == n && tris.iter().flatten().all(|&v| (v as usize) < n);
        if in_range && post::flipped_count(uv, tris) == 0 {
            continue; // what the first check below finds for most charts, without their surface
        }
        let Ok(patch) = chart.surface() else {
            continue;
        };
        for _ in 0..3 {
            if post::check(&patch, uv).is_ok_and(|v| v.flipped == 0) {
                break;
            }
            let resolved = post::finalize(&patch, uv, &FinalizeOptions::INTERIOR_ONLY)
                .is_ok_and(|r| r.after.flipped == 0);
            if !resolved {
                snap_slivers(&patch, uv);
            }
            to_stored_grid(uv);
        }
    }
}

/// The last guarantee on a packed layout: a face whose stored UV area is negative (against its faces' winding,
/// which every chart is laid out with) gets three UVs of its own at one corner, so it has no UV area and cannot
/// flip or overlap (its texture is one texel); each chart that needed it is named in `warnings`. Exact: the
/// coordinates are on [`STORED_GRID`], where the f64 determinant is exact.
fn detach_flipped(charts: &[Chart], layout: &mut UvLayout, warnings: &mut Vec<String>) {
    for chart in charts {
        let faces: Vec<usize> = chart
            .faces
            .iter()
            .map(|&f| f as usize)
            .filter(|&f| f < layout.faces.len())
            .filter(|&f| {
                layout.faces[f]
                    .iter()
                    .all(|&i| (i as usize) < layout.uv.len())
            })
            .collect();
        // every chart was laid out with its faces' winding (`orient_positive`) and packing only turns
        // islands, so a face with negative area is flipped, even where such faces are the chart's majority (a
        // chart of slivers, rounded): judged by the chart's own total, that chart would stay mirrored
        let mut detached = 0;
        for f in faces {
            if crate::signed_area_2d(&layout.uv, &layout.faces[f]) < 0.0 {
                let at = layout.uv[layout.faces[f][0] as usize];
                let base = layout.uv.len() as u32;
                layout.uv.extend([at; 3]);
                layout.faces[f] = [base, base + 1, base + 2];
                detached += 1;
            }
        }
        if detached > 0 {
            warnings.push(format!(
                "chart {}: {detached} triangle(s) flipped at the stored precision and were given zero UV area",
                chart.id
            ));
        }
    }
}

/// The last resort for triangles that flip when a packed chart is rounded to f32 (slivers, often on the
/// boundary, where re-solving the interior cannot move them): reflect one corner of a flipped triangle across
/// the line through its other two (a move of the order of the sliver's height, far below the padding), kept
/// only where the chart's flips go down and nothing else gets worse. Whether the chart ends with no flip.
fn snap_slivers(patch: &Patch, uv: &mut [Vec2]) -> bool {
    let tris = patch.triangles();
    let area = |uv: &[Vec2], t: &[u32; 3]| -> f64 {
        let [a, b, c] = t.map(|i| uv[i as usize].as_dvec2());
        (b - a).perp_dot(c - a)
    };
    for _ in 0..16 {
        let Ok(before) = post::check(patch, uv) else {
            return false;
        };
        if before.flipped == 0 {
            return true;
        }
        let sign = tris.iter().map(|t| area(uv, t)).sum::<f64>().signum();
        let mut improved = false;
        'faces: for t in tris {
            if area(uv, t) * sign >= 0.0 {
                continue;
            }
            // each corner reflected across the line through the other two, the smallest move (the apex) first
            let mut moves: Vec<(f64, usize, Vec2)> = (0..3)
                .filter_map(|k| {
                    let v = t[k] as usize;
                    let a = uv[t[(k + 1) % 3] as usize].as_dvec2();
                    let b = uv[t[(k + 2) % 3] as usize].as_dvec2();
                    let (p, d) = (uv[v].as_dvec2(), b - a);
                    if d.length_squared() == 0.0 {
                        return None;
                    }
                    let foot = a + d * ((p - a).dot(d) / d.length_squared());
                    Some(((p - foot).length(), v, (2.0 * foot - p).as_vec2()))
                })
                .collect();
            crate::sort::sort_by(&mut moves, |x, y| x.0.total_cmp(&y.0));
            for (_, v, to) in moves {
                let old = uv[v];
                uv[v] = to;
                match post::check(patch, uv) {
                    Ok(after)
                        if after.flipped < before.flipped
                            && after.crossings <= before.crossings
                            && after.non_finite == 0
                            && after.extra_positive_loops <= before.extra_positive_loops =>
                    {
                        improved = true;
                        break 'faces;
                    }
                    _ => uv[v] = old,
                }
            }
        }
        if !improved {
            return false;
        }
    }
    post::check(patch, uv).is_ok_and(|v| v.flipped == 0)
}

/// Run [`post::finalize`] on one flattened chart; a repair or a failure becomes a warning naming the chart.
fn validate_chart(
    chart: &Chart,
    uv: &mut [Vec2],
    warnings: &mut Vec<String>,
) -> Option<FinalizeReport> {
    match chart
        .surface()
        .and_then(|p| post::finalize(&p, uv, &FinalizeOptions::default()))
    {
        Ok(r) => {
            if r.repair != Repair::None || !r.after.is_valid() {
                warnings.push(format!("chart {}: {}", chart.id, r.describe()));
            }
            Some(r)
        }
        Err(e) => {
            warnings.push(format!("chart {}: not validated: {e}", chart.id));
            None
        }
    }
}

/// Every chart flattened and made valid, not yet packed: the islands at 3D scale (UV area = 3D area), each in
/// its own frame. [`Flattened::pack`] places them in `[0,1]²`, as often as the packing options change.
#[derive(Debug, Clone, PartialEq)]
pub struct Flattened {
    /// The charts, in order.
    pub charts: Vec<Chart>,
    /// Each chart's UVs, per local vertex.
    pub uvs: Vec<Vec<Vec2>>,
    /// One report per chart.
    pub reports: Vec<ChartReport>,
    /// Everything the user should know so far, one line each.
    pub warnings: Vec<String>,
    /// Faces of the mesh (the layout has one UV face per mesh face).
    pub faces: usize,
    /// The method, and whether charts are validated (packing re-checks them when they are).
    method: Method,
    validate: bool,
}

impl Flattened {
    /// The method that flattened the charts.
    pub fn method(&self) -> Method {
        self.method
    }

    /// Pack the islands into `[0,1]²` with `opts` (the flattened islands are kept, so this can run again
    /// with other options); the file's own layout (`gt`) is returned as it is.
    pub fn pack(&self, opts: &PackOptions) -> Unwrapped {
        self.packed(
            opts,
            self.uvs.clone(),
            self.reports.clone(),
            self.warnings.clone(),
        )
    }

    /// [`Flattened::pack`], consuming the flattened result (no copy).
    pub fn into_packed(mut self, opts: &PackOptions) -> Unwrapped {
        let uvs = std::mem::take(&mut self.uvs);
        let reports = std::mem::take(&mut self.reports);
        let warnings = std::mem::take(&mut self.warnings);
        self.packed(opts, uvs, reports, warnings)
    }

    /// Pack `uvs` (this result's islands, or a copy) around the charts, which are only read.
    fn packed(
        &self,
        opts: &PackOptions,
        mut uvs: Vec<Vec<Vec2>>,
        reports: Vec<ChartReport>,
        mut warnings: Vec<String>,
    ) -> Unwrapped {
        if self.method.is_source() {
            return Unwrapped {
                layout: charts::assemble(self.faces, &self.charts, &uvs),
                charts: reports,
                warnings,
            };
        }
        let triangles: Vec<&[[u32; 3]]> = self.charts.iter().map(|c| &c.triangles[..]).collect();
        pack::pack_shapes(&mut uvs, &triangles, opts);
        uvs.iter_mut().for_each(|uv| to_stored_grid(uv));
        if self.validate {
            recheck_after_packing(&self.charts, &mut uvs);
        }
        let mut layout = charts::assemble(self.faces, &self.charts, &uvs);
        detach_flipped(&self.charts, &mut layout, &mut warnings);
        Unwrapped {
            layout,
            charts: reports,
            warnings,
        }
    }
}

/// Unwrap a whole mesh: every chart flattened (with a planar fallback per chart), then packed.
pub fn unwrap_mesh(mesh: &Mesh, opts: &UnwrapOptions) -> Result<Unwrapped> {
    unwrap_mesh_with(mesh, opts, None, &mut no_progress)
}

/// [`unwrap_mesh`] with the learned model (required for the [`Method::is_learned`] methods) and a progress
/// callback ([`Stage`]s `charts`, `flatten`, `pack`); the callback's [`Control::Stop`] ends the unwrap with
/// [`Error::Cancelled`].
pub fn unwrap_mesh_with(
    mesh: &Mesh,
    opts: &UnwrapOptions,
    model: Option<&Model>,
    progress: &mut Progress<'_>,
) -> Result<Unwrapped> {
    let out = flatten(mesh, opts, model, progress)?.into_packed(&opts.pack);
    go_on(progress(Stage::Pack, 1, 1))?;
    Ok(out)
}

/// One chart of [`flatten`]: its UVs (the model's `model_uv` when it took the chart, else `method`'s
/// classical flattener, a planar projection when that fails), validated when `opts.validate`, oriented; its
/// report and its warnings.
fn flatten_one(
    chart: &Chart,
    model_uv: Option<Result<(Vec<Vec2>, bool)>>,
    method: Method,
    opts: &UnwrapOptions,
) -> (ChartReport, Vec<Vec2>, Vec<String>) {
    let mut warnings = Vec::new();
    let mut validity = None;
    // a chart of triangles that each repeat a vertex has no area to flatten: its UVs are one point
    if !method.is_source() && chart.triangles.iter().all(crate::mesh::repeats_vertex) {
        warnings.push(format!(
            "chart {}: {} degenerate triangle(s) (a repeated vertex), mapped to a point",
            chart.id,
            chart.len()
        ));
        let report = ChartReport {
            id: chart.id,
            faces: chart.len(),
            method: "point".to_string(),
            fallback: None,
            validity: None,
        };
        return (report, vec![Vec2::ZERO; chart.positions.len()], warnings);
    }
    // a chart the model cannot take (not encodable) gets the classical flattener of the same family
    let mut substitute = None;
    let (flat, prior_used, used) = match model_uv {
        Some(Ok((uv, prior))) => (Ok(uv), prior, method),
        Some(Err(e)) => {
            let classical = method.classical_substitute();
            match classical.flatten_chart_with(chart, &opts.straighten) {
                Ok(uv) => {
                    substitute = Some(e);
                    (Ok(uv), false, classical)
                }
                Err(_) => (Err(e), false, method),
            }
        }
        // below the model's smallest chart: the classical flattener of the same family
        None if method.is_learned() => {
            let classical = method.classical_substitute();
            (
                classical.flatten_chart_with(chart, &opts.straighten),
                false,
                classical,
            )
        }
        None => (
            method.flatten_chart_with(chart, &opts.straighten),
            false,
            method,
        ),
    };
    let (mut uv, method_used, fallback) = match flat {
        Ok(mut uv) => {
            if opts.validate && !method.is_source() {
                validity = validate_chart(chart, &mut uv, &mut warnings);
            }
            let note = prior_used.then(|| {
                let why = "no valid model sample: its LSCM prior was used".to_string();
                warnings.push(format!("chart {}: {why}", chart.id));
                why
            });
            match substitute {
                Some(e) => {
                    warnings.push(format!("{e}; used {used} instead"));
                    (uv, used.name(), Some(e.to_string()))
                }
                None => (uv, used.name(), note),
            }
        }
        Err(e) => {
            let mut uv = classic::planar_projection(&chart.positions, &chart.triangles);
            classic::scale_to_area(&mut uv, &chart.positions, &chart.triangles);
            warnings.push(format!("{e}; used a planar projection instead"));
            (uv, "planar".to_string(), Some(e.to_string()))
        }
    };
    if !method.is_source() {
        orient_positive(&mut uv, &chart.triangles);
    }
    let report = ChartReport {
        id: chart.id,
        faces: chart.len(),
        method: method_used,
        fallback,
        validity,
    };
    (report, uv, warnings)
}

/// The pipeline up to packing: the charts ([`mesh_charts`]), each flattened with `opts.method` (a learned
/// method needs `model`), with its fallbacks and validity repairs.
pub fn flatten(
    mesh: &Mesh,
    opts: &UnwrapOptions,
    model: Option<&Model>,
    progress: &mut Progress<'_>,
) -> Result<Flattened> {
    if mesh.faces.is_empty() {
        return Err(Error::NoGeometry("the mesh has no faces".into()));
    }
    let method = opts.method;
    if method.straighten {
        opts.straighten.validate()?;
    }
    let mut warnings = Vec::new();
    let charts = mesh_charts(mesh, opts, &mut warnings);
    if charts.len() > opts.max_charts {
        return Err(Error::TooLarge {
            what: "charts",
            value: charts.len(),
            limit: opts.max_charts,
            option: "max_charts",
        });
    }
    go_on(progress(Stage::Charts, charts.len(), charts.len()))?;
    let mut model_uvs: Vec<Option<Result<(Vec<Vec2>, bool)>>> = match model {
        Some(m) if method.is_learned() => {
            let taken: Vec<usize> = (0..charts.len())
                .filter(|&i| charts[i].len() >= opts.model_min_triangles)
                .collect();
            let refs: Vec<&Chart> = taken.iter().map(|&i| &charts[i]).collect();
            let out = flatten_charts_model(
                m,
                &refs,
                method,
                &opts.straighten,
                &opts.sample,
                opts.samples,
                &mut |d, t| progress(Stage::Flatten, d, t),
            )?;
            let mut all = vec![None; charts.len()];
            for (i, r) in taken.into_iter().zip(out) {
                all[i] = Some(r);
            }
            all
        }
        None if method.is_learned() => return Err(Error::InvalidOption {
            name: "method",
            reason: if cfg!(feature = "learned") {
                "the model method needs weights (load them first, or pass --weights)"
            } else {
                "this build leaves the learned model out (the dreamuv crate's `learned` feature)"
            }
            .into(),
        }),
        _ => vec![None; charts.len()],
    };
    // the flatten stage's progress counts the model's Euler steps when it flattens any chart, else charts
    let model_steps = model_uvs.iter().any(Option::is_some);
    let mut reports = Vec::with_capacity(charts.len());
    let mut uvs = Vec::with_capacity(charts.len());
    // the charts in waves on the threads there are (one chart at a time on one): progress and cancellation
    // between waves, each chart's warnings in chart order
    let wave = if par::threads() > 1 {
        8 * par::threads()
    } else {
        1
    };
    for (in_wave, model_uvs) in charts.chunks(wave).zip(model_uvs.chunks_mut(wave)) {
        let items: Vec<_> = in_wave
            .iter()
            .zip(model_uvs.iter_mut().map(Option::take))
            .collect();
        for (report, uv, notes) in par::map(items, |(chart, model_uv)| {
            flatten_one(chart, model_uv, method, opts)
        }) {
            warnings.extend(notes);
            reports.push(report);
            uvs.push(uv);
            if !model_steps {
                go_on(progress(Stage::Flatten, uvs.len(), charts.len()))?;
            }
        }
    }
    Ok(Flattened {
        faces: mesh.faces.len(),
        charts,
        uvs,
        reports,
        warnings,
        method,
        validate: opts.validate,
    })
}

/// One method's result on one mesh ([`compare`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Compared {
    /// The method.
    pub method: Method,
    /// The layout and its scores, or why the method failed (for `gt`: the file has no such UV set).
    pub outcome: Result<Scored>,
    /// Time the method took (the unwrap, or reading the file's layout for `gt`), in the units of the clock
    /// given to [`compare`].
    pub time: f64,
}

/// A scored layout of [`compare`].
#[derive(Debug, Clone, PartialEq)]
pub struct Scored {
    /// The whole layout (packed, except for `gt`).
    pub layout: UvLayout,
    /// Its metrics ([`metrics::evaluate`] on the whole mesh).
    pub metrics: Metrics,
    /// Charts unwrapped (0 for `gt`).
    pub charts: usize,
    /// Charts that took a fallback ([`ChartReport::fallback`]).
    pub fallbacks: usize,
}

/// Score every method of `methods` on one mesh: each unwraps the whole mesh with `base` (its method
/// replaced), `gt` is the file's own layout in `base.uv_set`; the layout is scored with [`metrics::evaluate`].
/// Protocol B of `dreamuv eval` and the page's comparison table are this function. `clock()` reads the time
/// (any unit; the shell's own clock, since the core keeps none). `progress(done, total, method)` is called
/// before each method; [`Control::Stop`] ends with [`Error::Cancelled`], the only error returned.
pub fn compare(
    mesh: &Mesh,
    methods: &[Method],
    base: &UnwrapOptions,
    model: Option<&Model>,
    clock: &mut dyn FnMut() -> f64,
    progress: &mut dyn FnMut(usize, usize, Method) -> Control,
) -> Result<Vec<Compared>> {
    let mut out = Vec::with_capacity(methods.len());
    for (i, &method) in methods.iter().enumerate() {
        go_on(progress(i, methods.len(), method))?;
        let t0 = clock();
        let layout = if method.is_source() {
            mesh.uv_layout(base.uv_set).map(|l| (l, 0, 0))
        } else {
            let opts = UnwrapOptions {
                method,
                ..base.clone()
            };
            unwrap_mesh_with(mesh, &opts, model, &mut no_progress).map(|u| {
                let fallbacks = u.charts.iter().filter(|c| c.fallback.is_some()).count();
                (u.layout, u.charts.len(), fallbacks)
            })
        };
        let time = clock() - t0;
        let outcome = layout.map(|(layout, charts, fallbacks)| Scored {
            metrics: metrics::evaluate(&mesh.positions, &mesh.faces, &layout.uv, &layout.faces),
            layout,
            charts,
            fallbacks,
        });
        out.push(Compared {
            method,
            outcome,
            time,
        });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_smooth_torus_without_uvs_unwraps_into_one_rectangle() {
        // new seams open it along a meridian and a longitude (seams::execute), and the default lays the
        // glued sides straight: one island that fills its box
        let (p, t) = crate::classic::testmesh::torus(48, 16, 0.4);
        let mesh = Mesh::from_triangles(&p, &t, None).unwrap();
        let opts = UnwrapOptions {
            method: Method::RECOMMENDED,
            ..Default::default()
        };
        let out = unwrap_mesh(&mesh, &opts).unwrap();
        assert_eq!(out.charts.len(), 1);
        let q = metrics::evaluate(
            &mesh.positions,
            &mesh.faces,
            &out.layout.uv,
            &out.layout.faces,
        );
        assert_eq!(q.flipped_faces, 0);
        assert!(q.pack > 0.99, "pack {}", q.pack);
    }

    #[cfg(feature = "learned")]
    #[test]
    fn a_sample_counts_when_valid_and_not_too_distorted() {
        assert!(acceptable(true, 1.2, MAX_SAMPLE_E_CONF));
        assert!(!acceptable(true, 60_000.0, MAX_SAMPLE_E_CONF));
        assert!(!acceptable(false, 1.0, MAX_SAMPLE_E_CONF));
        // the prior is judged on validity alone, an undefined distortion included
        assert!(acceptable(true, f64::NAN, f64::INFINITY));
        assert!(acceptable(true, 60_000.0, f64::INFINITY));
    }

    #[test]
    fn a_flipped_boundary_sliver_is_snapped_back() {
        // a unit square and a sliver hanging below its bottom edge, every vertex on the boundary (so re-solving
        // the interior cannot move it); in UV the sliver's apex sits just above the edge: flipped
        let p = [
            glam::Vec3::ZERO,
            glam::Vec3::X,
            glam::Vec3::new(1.0, 1.0, 0.0),
            glam::Vec3::Y,
            glam::Vec3::new(0.5, -1e-3, 0.0),
        ];
        let t = [[0, 1, 2], [0, 2, 3], [0, 4, 1]];
        let patch = Patch::new(0, &p, &t).unwrap();
        let mut uv: Vec<Vec2> = p.iter().map(|q| Vec2::new(q.x, q.y)).collect();
        uv[4] = Vec2::new(0.5, 1e-6);
        assert_eq!(post::check(&patch, &uv).unwrap().flipped, 1);
        let interior = post::finalize(&patch, &mut uv.clone(), &FinalizeOptions::INTERIOR_ONLY);
        assert!(!interior.is_ok_and(|r| r.after.flipped == 0));
        assert!(snap_slivers(&patch, &mut uv));
        assert!(post::check(&patch, &uv).unwrap().is_valid());
        assert!((uv[4] - Vec2::new(0.5, -1e-6)).length() < 1e-9);
    }

    #[test]
    fn a_mirrored_island_is_reflected_and_a_face_flipped_at_the_stored_precision_loses_its_area() {
        let p = [
            glam::Vec3::ZERO,
            glam::Vec3::X,
            glam::Vec3::new(1.0, 1.0, 0.0),
            glam::Vec3::Y,
        ];
        let t = [[0u32, 1, 2], [0, 2, 3]];
        let mut uv: Vec<Vec2> = p.iter().map(|q| Vec2::new(-q.x, q.y)).collect();
        let signed = |uv: &[Vec2]| t.iter().map(|f| crate::signed_area_2d(uv, f)).sum::<f64>();
        assert!(signed(&uv) < 0.0);
        orient_positive(&mut uv, &t);
        assert!(signed(&uv) > 0.0);
        assert_eq!(uv[1], Vec2::new(1.0, 0.0), "a reflection, not a rotation");
        // a packed layout whose second face is flipped: it gets three UVs of its own at one point
        let mesh = Mesh::from_triangles(&p, &t, None).unwrap();
        let mut layout = UvLayout {
            uv: vec![
                Vec2::new(0.1, 0.1),
                Vec2::new(0.9, 0.1),
                Vec2::new(0.9, 0.9),
                Vec2::new(0.95, 0.5),
            ],
            faces: vec![[0, 1, 2], [0, 2, 3]],
        };
        let chart = charts::build_chart(&mesh, &layout, 0, vec![0, 1]);
        let before = metrics::evaluate(&mesh.positions, &mesh.faces, &layout.uv, &layout.faces);
        assert_eq!(before.flipped_faces, 1);
        let mut warnings = Vec::new();
        detach_flipped(std::slice::from_ref(&chart), &mut layout, &mut warnings);
        let after = metrics::evaluate(&mesh.positions, &mesh.faces, &layout.uv, &layout.faces);
        assert_eq!((after.flipped_faces, after.degenerate_uv), (0, 1));
        assert_eq!(layout.faces[0], [0, 1, 2], "the good face is untouched");
        assert_eq!(warnings.len(), 1, "{warnings:?}");
    }

    /// A 6x6 grid on a quarter cylinder, with UVs: one chart.
    fn bent_grid() -> Mesh {
        let (p, f) = crate::classic::testmesh::quarter_cylinder(6, 6);
        let uv: Vec<Vec2> = (0..p.len())
            .map(|k| Vec2::new((k % 7) as f32, (k / 7) as f32) * 0.1)
            .collect();
        Mesh::from_triangles(&p, &f, Some(&uv)).unwrap()
    }

    #[test]
    fn packing_again_equals_unwrapping_with_those_options() {
        let mesh = bent_grid();
        let opts = UnwrapOptions {
            method: Method::LSCM_RECTIFY,
            ..Default::default()
        };
        let flat = flatten(&mesh, &opts, None, &mut no_progress).unwrap();
        for padding in [0.0, 0.05] {
            let pack = PackOptions {
                padding,
                ..opts.pack.clone()
            };
            let again = flat.pack(&pack);
            let direct = unwrap_mesh(
                &mesh,
                &UnwrapOptions {
                    pack: pack.clone(),
                    ..opts.clone()
                },
            )
            .unwrap();
            assert_eq!(again, direct);
        }
        assert_ne!(
            flat.pack(&PackOptions {
                padding: 0.0,
                ..opts.pack.clone()
            })
            .layout,
            flat.pack(&PackOptions {
                padding: 0.05,
                ..opts.pack.clone()
            })
            .layout
        );
    }

    #[test]
    fn stop_cancels_at_the_stage_it_is_answered() {
        let mesh = bent_grid();
        let opts = UnwrapOptions::default();
        for stop_at in [Stage::Charts, Stage::Flatten, Stage::Pack] {
            let mut seen = Vec::new();
            let r = unwrap_mesh_with(&mesh, &opts, None, &mut |s, _, _| {
                seen.push(s);
                if s == stop_at {
                    Control::Stop
                } else {
                    Control::Continue
                }
            });
            assert_eq!(r.unwrap_err(), Error::Cancelled, "{stop_at:?}");
            assert_eq!(seen.last(), Some(&stop_at));
            assert_eq!(seen.iter().filter(|&&s| s == stop_at).count(), 1);
        }
        let mut stages = Vec::new();
        unwrap_mesh_with(&mesh, &opts, None, &mut |s, d, t| {
            stages.push((s, d, t));
            Control::Continue
        })
        .unwrap();
        assert_eq!(
            stages,
            [
                (Stage::Charts, 1, 1),
                (Stage::Flatten, 1, 1),
                (Stage::Pack, 1, 1)
            ]
        );
    }

    #[test]
    fn compare_scores_each_method_and_the_file_layout() {
        let mesh = bent_grid();
        let methods = [Method::GT, Method::LSCM_ALIGN, Method::MODEL];
        let mut ticks = 0.0;
        let rows = compare(
            &mesh,
            &methods,
            &UnwrapOptions::default(),
            None,
            &mut || {
                ticks += 1.0;
                ticks
            },
            &mut |_, _, _| Control::Continue,
        )
        .unwrap();
        assert_eq!(rows.iter().map(|r| r.method).collect::<Vec<_>>(), methods);
        let gt = rows[0].outcome.as_ref().unwrap();
        assert_eq!((gt.charts, gt.layout.uv.len()), (0, 49));
        let lscm = rows[1].outcome.as_ref().unwrap();
        let direct = unwrap_mesh(&mesh, &UnwrapOptions::default()).unwrap();
        assert_eq!((lscm.charts, lscm.fallbacks), (1, 0));
        assert_eq!(lscm.layout, direct.layout);
        assert!((lscm.metrics.e_conf - 1.0).abs() < 0.05);
        // without weights the learned method fails alone; the others are scored
        assert!(rows[2].outcome.is_err());
        assert!(rows.iter().all(|r| r.time == 1.0));
        let stopped = compare(
            &mesh,
            &methods,
            &UnwrapOptions::default(),
            None,
            &mut || 0.0,
            &mut |i, _, _| {
                if i == 1 {
                    Control::Stop
                } else {
                    Control::Continue
                }
            },
        );
        assert_eq!(stopped.unwrap_err(), Error::Cancelled);
    }
}
