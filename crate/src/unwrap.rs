//! Unwrapping a whole mesh: charts → per-chart flattening → alignment → validation → packing, with per-chart
//! fallbacks.
//!
//! [`unwrap_mesh`] takes a [`Mesh`] and [`UnwrapOptions`] and returns an [`Unwrapped`]: the new
//! [`UvLayout`] (islands packed into `[0,1]²`), a report per chart (method used, fallback taken) and the
//! warnings a user should see. One bad chart never fails the file: a chart the method cannot flatten (closed,
//! non-manifold, solver failure) is projected onto its best-fit plane instead, and the warning names it.
//!
//! Every flattened chart then goes through [`post::finalize`] (unless [`UnwrapOptions::validate`] is off):
//! flipped triangles and self-overlap are repaired there, and each repair is a warning naming the chart.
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

use std::fmt;
use std::str::FromStr;

use glam::Vec2;
use serde::{Deserialize, Serialize};

use crate::charts::{self, Chart, Connectivity, Patch};
use crate::classic;
use crate::features::{self, ChartGraph};
use crate::flow::{self, SampleOptions};
use crate::model::FlowNet;
use crate::pack::{self, PackOptions};
use crate::post::{self, FinalizeOptions, FinalizeReport, Repair};
use crate::rectify::{self, RectifyOptions};
use crate::seams::{self, SeamOptions};
use crate::{metrics, Error, Mesh, Result, UvLayout};

/// How each chart is flattened.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Method {
    /// The file's own UVs (the artist's layout): a reference in evaluation, nothing is computed.
    #[serde(rename = "gt")]
    Gt,
    /// Least-squares conformal map, free boundary.
    Lscm,
    /// LSCM, then each island rotated to its minimum-area bounding box.
    #[default]
    #[serde(rename = "lscm+align")]
    LscmAlign,
    /// Boundary on a circle by arc length, interior harmonic (cotangent, with a mean-value fallback).
    Harmonic,
    /// ABF++ (angle-based flattening, [`classic::abf`]), aligned to the axes: the paper's strongest classical
    /// baseline and Blender's default unwrapper.
    Abf,
    /// LSCM, aligned, then the boundary straightened into axis-aligned runs ([`crate::rectify`]) where that
    /// keeps the chart valid and packs it better.
    #[serde(rename = "lscm+rectify")]
    LscmRectify,
    /// The learned flow model ([`crate::model::FlowNet`]), sampled with the Euler sampler, then aligned; needs
    /// weights ([`unwrap_mesh_with`]).
    Model,
    /// The model's layout, then straightened by [`crate::rectify`] as for `lscm+rectify` (kept only where that
    /// stays valid and packs better); needs weights.
    #[serde(rename = "model+rectify")]
    ModelRectify,
}

impl Method {
    /// Every method, in table order.
    pub const ALL: [Method; 8] = [
        Method::Gt,
        Method::Lscm,
        Method::LscmAlign,
        Method::Harmonic,
        Method::Abf,
        Method::LscmRectify,
        Method::Model,
        Method::ModelRectify,
    ];

    /// The methods that need no weights.
    pub const CLASSICAL: [Method; 6] = [
        Method::Gt,
        Method::Lscm,
        Method::LscmAlign,
        Method::Harmonic,
        Method::Abf,
        Method::LscmRectify,
    ];

    /// The name used on the command line, in JSON and in tables.
    pub fn name(self) -> &'static str {
        match self {
            Method::Gt => "gt",
            Method::Lscm => "lscm",
            Method::LscmAlign => "lscm+align",
            Method::Harmonic => "harmonic",
            Method::Abf => "abf",
            Method::LscmRectify => "lscm+rectify",
            Method::Model => "model",
            Method::ModelRectify => "model+rectify",
        }
    }

    /// Whether the method samples the learned model (and needs weights).
    pub fn is_learned(self) -> bool {
        matches!(self, Method::Model | Method::ModelRectify)
    }

    /// The learned methods.
    pub const LEARNED: [Method; 2] = [Method::Model, Method::ModelRectify];

    /// The method users get when they do not choose: `model+rectify` when model weights are loaded (it is
    /// closer to the artists than every classical method on the val split, docs/results-val.md), else
    /// `lscm+align`. The CLI (`--method auto`) and the page use it.
    pub fn default_for(has_model: bool) -> Method {
        if has_model {
            Method::ModelRectify
        } else {
            Method::LscmAlign
        }
    }
}

impl fmt::Display for Method {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Method {
    type Err = Error;
    fn from_str(s: &str) -> Result<Method> {
        Method::ALL
            .into_iter()
            .find(|m| m.name().eq_ignore_ascii_case(s.trim()))
            .ok_or_else(|| {
                let names: Vec<_> = Method::ALL.iter().map(|m| m.name()).collect();
                Error::InvalidOption {
                    name: "method",
                    reason: format!("unknown method {s:?}; use one of {}", names.join(", ")),
                }
            })
    }
}

/// Options for [`unwrap_mesh`]. The same struct is shown by the CLI, the wasm API and result files.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct UnwrapOptions {
    /// Flattening method. Default [`Method::LscmAlign`], which needs no weights; with weights loaded the CLI
    /// and the page default to [`Method::default_for`]`(true)`, the learned `model+rectify`.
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
    /// Make every flattened chart valid (no flipped triangle, no self-overlap) with [`post::finalize`] before
    /// packing; repairs become warnings. Default true.
    pub validate: bool,
    /// The learned method's sampler: Euler steps and seed.
    pub sample: SampleOptions,
    /// The learned method: layouts drawn per chart (seeds `seed`, `seed + 1`, ...); the flip-free one that packs
    /// best is kept. Default 1. Valid: 1..=64.
    pub samples: usize,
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
            validate: true,
            sample: SampleOptions::default(),
            samples: 1,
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

/// Flatten one chart with `method`, at 3D scale (UV area = 3D area) for the computed methods.
///
/// Errors when the chart is not a disk (with holes) or the solver fails; [`unwrap_mesh`] then falls back.
pub fn flatten_chart(chart: &Chart, method: Method) -> Result<Vec<Vec2>> {
    if method == Method::Gt {
        return Ok(chart.uv.clone());
    }
    if !chart.is_flattenable() {
        return Err(Error::Chart {
            chart: chart.id,
            reason: format!("cannot be flattened: {:?}", chart.topology),
        });
    }
    let flatten: fn(&Patch) -> Result<Vec<Vec2>> = match method {
        Method::Lscm | Method::LscmAlign | Method::LscmRectify => classic::lscm,
        Method::Harmonic => classic::harmonic_disk,
        Method::Abf => classic::abf,
        Method::Gt => unreachable!("handled above"),
        Method::Model | Method::ModelRectify => {
            return Err(Error::InvalidOption {
                name: "method",
                reason: "the model method needs weights (unwrap_mesh_with, or --weights on the command line)".into(),
            })
        }
    };
    let mut uv = flatten(&chart.patch()?)?;
    if uv.iter().any(|p| !p.is_finite()) {
        return Err(Error::Solver(format!("chart {}: non-finite UV", chart.id)));
    }
    classic::scale_to_area(&mut uv, &chart.positions, &chart.triangles);
    if matches!(
        method,
        Method::LscmAlign | Method::LscmRectify | Method::Abf
    ) {
        classic::align_to_axes(&mut uv);
    }
    if method == Method::LscmRectify {
        rectify_or_keep(chart, &mut uv);
    }
    Ok(uv)
}

/// Rectify `uv` in place where [`rectify::rectify`] accepts it; a rejection (or an error) keeps the input, which
/// is the rectifying methods' fallback by design.
pub fn rectify_or_keep(chart: &Chart, uv: &mut Vec<Vec2>) {
    let Ok(patch) = chart.surface() else { return };
    if let Ok(r) = rectify::rectify(&patch, uv, &RectifyOptions::default()) {
        if r.applied {
            *uv = r.uv;
        }
    }
}

/// Vertex budget of one sampling batch (many charts in one graph).
const MODEL_BATCH_VERTICES: usize = 4000;

/// Flatten charts with the learned model: encode each (LSCM prior), sample `samples` layouts per chart in
/// batches, bring them to 3D scale and align them to the axes (and rectify them, with `rectify`); flipped
/// triangles are repaired inside the sample's boundary ([`post::finalize`], interior re-solve only). Per chart
/// the valid layout that packs best is kept; a chart with no valid sample gets its (equally processed) LSCM
/// prior when that is valid (the flag beside the UVs says so). One result per chart (an error for charts that
/// cannot be encoded, e.g. not a disk).
pub fn flatten_charts_model(
    model: &FlowNet,
    charts: &[&Chart],
    sample: &SampleOptions,
    samples: usize,
    rectify: bool,
    progress: &mut dyn FnMut(usize, usize),
) -> Vec<Result<(Vec<Vec2>, bool)>> {
    let encoded: Vec<Result<ChartGraph>> = charts
        .iter()
        .map(|c| {
            if !c.is_flattenable() {
                return Err(Error::Chart {
                    chart: c.id,
                    reason: format!("cannot be flattened: {:?}", c.topology),
                });
            }
            c.patch().and_then(|p| features::encode(&p, model.cfg.k))
        })
        .collect();
    let mut best: Vec<Option<(f64, Vec<Vec2>)>> = vec![None; charts.len()];
    let mut errors: Vec<Option<Error>> =
        encoded.iter().map(|e| e.as_ref().err().cloned()).collect();
    let ok: Vec<usize> = (0..charts.len()).filter(|&i| encoded[i].is_ok()).collect();
    let groups = flow::batches(&ok, |i| charts[i].positions.len(), MODEL_BATCH_VERTICES);
    let samples = samples.clamp(1, 64);
    let total = groups.len() * samples * sample.steps.clamp(1, 256);
    let mut done = 0;
    // Aligned (and rectified) 3D-scale layout of a normalised one, with flips repaired inside a kept
    // boundary; scored flip-free first, then by pack.
    let finish = |c: &Chart, g: &ChartGraph, uv: &[[f32; 2]]| -> Option<(f64, Vec<Vec2>)> {
        let mut uv = g.to_chart_uv(uv);
        if uv.iter().any(|p| !p.is_finite()) {
            return None;
        }
        classic::align_to_axes(&mut uv);
        if rectify {
            rectify_or_keep(c, &mut uv);
        }
        let valid = c
            .surface()
            .and_then(|p| post::finalize(&p, &mut uv, &FinalizeOptions::INTERIOR_ONLY))
            .is_ok_and(|r| r.after.is_valid());
        let m = metrics::evaluate(&c.positions, &c.triangles, &uv, &c.triangles);
        let score = m.pack.min(1.0) - if valid { 0.0 } else { 10.0 };
        Some((score, uv))
    };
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
        for group in &groups {
            let graphs: Vec<&ChartGraph> = group
                .iter()
                .filter_map(|&i| encoded[i].as_ref().ok())
                .collect();
            match flow::sample(model, &graphs, &opts, &mut |_, _| {
                done += 1;
                progress(done, total);
            }) {
                Err(e) => group.iter().for_each(|&i| errors[i] = Some(e.clone())),
                Ok(out) => {
                    for (&i, uv) in group.iter().zip(out) {
                        let Ok(g) = &encoded[i] else { continue };
                        if let Some((score, uv)) = finish(charts[i], g, &uv) {
                            if best[i].as_ref().is_none_or(|(s, _)| score > *s) {
                                best[i] = Some((score, uv));
                            }
                        }
                    }
                }
            }
        }
    }
    // A chart none of whose samples is valid gets its prior (LSCM, aligned and rectified as the samples
    // were) when that one is valid: the model never makes a chart worse than its classical start.
    let mut prior_used = vec![false; charts.len()];
    for &i in &ok {
        if best[i].as_ref().is_some_and(|(s, _)| *s >= 0.0) {
            continue;
        }
        let Ok(g) = &encoded[i] else { continue };
        if let Some((score, uv)) = finish(charts[i], g, &g.prior) {
            if score >= 0.0 {
                best[i] = Some((score, uv));
                prior_used[i] = true;
            }
        }
    }
    (0..charts.len())
        .map(|i| match (best[i].take(), errors[i].take()) {
            (Some((_, uv)), _) => Ok((uv, prior_used[i])),
            (None, Some(e)) => Err(e),
            (None, None) => Err(Error::Solver(format!(
                "chart {}: the model gave no finite layout",
                charts[i].id
            ))),
        })
        .collect()
}

/// The charts [`unwrap_mesh`] flattens: the mesh's seams in `opts.uv_set` if it has that set (and
/// `opts.reseam` is off), else new seams from [`seams::segment`] (a note is added to `warnings`). Charts of
/// the file's seams that cannot be flattened (closed, with handles, non-manifold) are cut into disks by
/// [`seams::segment`] as well, each with a warning, unless `opts.method` is `gt`.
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
        let groups = seams::segment(mesh, &all(), &opts.seams);
        return charts::from_layout(
            mesh,
            &seams::seam_layout(mesh, None, &groups),
            Connectivity::Edge,
        );
    };
    let charts = charts::from_layout(mesh, &base, Connectivity::Edge);
    if opts.method == Method::Gt || charts.iter().all(|c| c.is_flattenable()) {
        return charts;
    }
    let mut recut = Vec::new();
    for c in charts.iter().filter(|c| !c.is_flattenable()) {
        let pieces = seams::segment(mesh, &c.faces, &opts.seams);
        warnings.push(format!(
            "chart {} ({} triangles) cannot be flattened on the file's seams ({:?}); cut into {} charts",
            c.id,
            c.len(),
            c.topology,
            pieces.len()
        ));
        recut.extend(pieces);
    }
    charts::from_layout(
        mesh,
        &seams::seam_layout(mesh, Some(&base), &recut),
        Connectivity::Edge,
    )
}

/// Packing scales and moves every island in f32, which can flip a sliver triangle (one of near-zero area) that
/// was valid before. Re-check each packed chart exactly; repair one that flipped by re-solving its interior in
/// place (its boundary, hence the packing, unchanged), else say so.
fn recheck_after_packing(charts: &[Chart], uvs: &mut [Vec<Vec2>], warnings: &mut Vec<String>) {
    for (chart, uv) in charts.iter().zip(uvs.iter_mut()) {
        let Ok(patch) = chart.surface() else {
            continue;
        };
        let Ok(v) = post::check(&patch, uv) else {
            continue;
        };
        if v.flipped == 0 {
            continue;
        }
        let fixed = post::finalize(&patch, uv, &FinalizeOptions::INTERIOR_ONLY)
            .is_ok_and(|r| r.after.flipped == 0);
        if !fixed {
            warnings.push(format!(
                "chart {}: {} sliver triangle(s) flip when rounded to the packed coordinates",
                chart.id, v.flipped
            ));
        }
    }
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

/// Unwrap a whole mesh: every chart flattened (with a planar fallback per chart), then packed.
pub fn unwrap_mesh(mesh: &Mesh, opts: &UnwrapOptions) -> Result<Unwrapped> {
    unwrap_mesh_with(mesh, opts, None, &mut |_, _, _| {})
}

/// [`unwrap_mesh`] with the learned model (required for the [`Method::is_learned`] methods) and a progress callback
/// `progress(stage, done, total)` with stages "charts", "flatten", "pack".
pub fn unwrap_mesh_with(
    mesh: &Mesh,
    opts: &UnwrapOptions,
    model: Option<&FlowNet>,
    progress: &mut dyn FnMut(&str, usize, usize),
) -> Result<Unwrapped> {
    if mesh.faces.is_empty() {
        return Err(Error::NoGeometry("the mesh has no faces".into()));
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
    progress("charts", charts.len(), charts.len());
    let mut model_uvs: Vec<Option<Result<(Vec<Vec2>, bool)>>> = match (opts.method, model) {
        (method, Some(m)) if method.is_learned() => {
            let refs: Vec<&Chart> = charts.iter().collect();
            let rectify = method == Method::ModelRectify;
            flatten_charts_model(
                m,
                &refs,
                &opts.sample,
                opts.samples,
                rectify,
                &mut |d, t| progress("flatten", d, t),
            )
            .into_iter()
            .map(Some)
            .collect()
        }
        (method, None) if method.is_learned() => {
            return Err(Error::InvalidOption {
                name: "method",
                reason: "the model method needs weights (load them first, or pass --weights)"
                    .into(),
            })
        }
        _ => vec![None; charts.len()],
    };
    let mut reports = Vec::with_capacity(charts.len());
    let mut uvs = Vec::with_capacity(charts.len());
    for (ci, chart) in charts.iter().enumerate() {
        let mut validity = None;
        // a chart of triangles that each repeat a vertex has no area to flatten: its UVs are one point
        if opts.method != Method::Gt && chart.triangles.iter().all(crate::mesh::repeats_vertex) {
            warnings.push(format!(
                "chart {}: {} degenerate triangle(s) (a repeated vertex), mapped to a point",
                chart.id,
                chart.len()
            ));
            reports.push(ChartReport {
                id: chart.id,
                faces: chart.len(),
                method: "point".to_string(),
                fallback: None,
                validity: None,
            });
            uvs.push(vec![Vec2::ZERO; chart.positions.len()]);
            continue;
        }
        // a chart the model cannot take (not encodable) gets the classical flattener of the same family
        let mut substitute = None;
        let (flat, prior_used) = match model_uvs[ci].take() {
            Some(Ok((uv, prior))) => (Ok(uv), prior),
            Some(Err(e)) => {
                let classical = if opts.method == Method::ModelRectify {
                    Method::LscmRectify
                } else {
                    Method::LscmAlign
                };
                match flatten_chart(chart, classical) {
                    Ok(uv) => {
                        substitute = Some((e, classical));
                        (Ok(uv), false)
                    }
                    Err(_) => (Err(e), false),
                }
            }
            None => (flatten_chart(chart, opts.method), false),
        };
        if !opts.method.is_learned() {
            progress("flatten", ci + 1, charts.len());
        }
        let (uv, method, fallback) = match flat {
            Ok(mut uv) => {
                if opts.validate && opts.method != Method::Gt {
                    validity = validate_chart(chart, &mut uv, &mut warnings);
                }
                let note = prior_used.then(|| {
                    let why = "no valid model sample: its LSCM prior was used".to_string();
                    warnings.push(format!("chart {}: {why}", chart.id));
                    why
                });
                match substitute {
                    Some((e, m)) => {
                        warnings.push(format!("{e}; used {m} instead"));
                        (uv, m.name().to_string(), Some(e.to_string()))
                    }
                    None => (uv, opts.method.name().to_string(), note),
                }
            }
            Err(e) => {
                let mut uv = classic::planar_projection(&chart.positions, &chart.triangles);
                classic::scale_to_area(&mut uv, &chart.positions, &chart.triangles);
                warnings.push(format!("{e}; used a planar projection instead"));
                (uv, "planar".to_string(), Some(e.to_string()))
            }
        };
        reports.push(ChartReport {
            id: chart.id,
            faces: chart.len(),
            method,
            fallback,
            validity,
        });
        uvs.push(uv);
    }
    if opts.method != Method::Gt {
        pack::pack(&mut uvs, &opts.pack);
        if opts.validate {
            recheck_after_packing(&charts, &mut uvs, &mut warnings);
        }
    }
    progress("pack", 1, 1);
    Ok(Unwrapped {
        layout: charts::assemble(mesh.faces.len(), &charts, &uvs),
        charts: reports,
        warnings,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn method_names_round_trip() {
        for m in Method::ALL {
            assert_eq!(m.name().parse::<Method>().unwrap(), m);
            let json = serde_json::to_string(&m).unwrap();
            assert_eq!(json, format!("\"{}\"", m.name()));
        }
        let err = "slim".parse::<Method>().unwrap_err().to_string();
        assert!(err.contains("lscm+align"), "{err}");
    }
}
