//! What a method is: a value that says how one chart is flattened.
//!
//! A [`Method`] is data, not code: the [`Flattener`] that solves the chart, then whether the island is
//! rotated to its minimum-area box (`align`) and whether its boundary is straightened, by fixed rules
//! ([`crate::rectify`], `rectify`) or where the boundary model says the artist would ([`crate::straighten`],
//! `straighten`). The named methods of the tables (`lscm+align`, `model+rectify`, ...) are constants of this
//! type ([`Method::ALL`]); any other combination parses from its name too (`abf+rectify`, `harmonic+align`).
//! Everything else that describes a whole unwrap (where the seams come from, sampler settings, packing)
//! sits beside it in [`crate::UnwrapOptions`], and [`crate::unwrap`] runs the stages.
//!
//! | item | what |
//! |---|---|
//! | [`Method`], [`Flattener`] | the value and its parts |
//! | [`Method::flatten_chart`] | one chart with a classical flattener: solve, 3D scale, align, rectify or straighten |
//! | [`Method::shape`], [`Method::straighten_boundary`] | the stages after solving (align, rectify or straighten; the boundary stage alone), shared with the learned flattener |
//! | [`rectify_or_keep`], [`straighten_or_keep`] | those steps, keeping the input where they are refused |
//! | `glued_rectangle` | before either: a chart cut by new seams that is glued to itself side to side (an opened torus) laid out as a rectangle |
//!
//! ```
//! use dreamuv::{Flattener, Method};
//! let m: Method = "abf+rectify".parse().unwrap();
//! assert_eq!((m.flattener, m.align, m.rectify, m.straighten), (Flattener::Abf, true, true, false));
//! assert_eq!("lscm+straighten".parse::<Method>().unwrap(), Method::LSCM_STRAIGHTEN);
//! assert_eq!(Method::LSCM_RECTIFY.name(), "lscm+rectify");
//! assert_eq!("lscm+align".parse::<Method>().unwrap(), Method::LSCM_ALIGN);
//! ```

use std::fmt;
use std::str::FromStr;

use glam::Vec2;
use serde::{Deserialize, Serialize};

use crate::charts::{Chart, Patch};
use crate::classic;
use crate::rectify::{self, RectifyOptions};
use crate::straighten::{self, StraightenOptions};
use crate::{Error, Result};

/// What solves a chart's layout.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Flattener {
    /// The file's own UVs (the artist's layout): a reference in evaluation, nothing is computed.
    Source,
    /// Least-squares conformal map, free boundary ([`classic::lscm`]).
    Lscm,
    /// Boundary on a circle by arc length, interior harmonic ([`classic::harmonic_disk`]).
    Harmonic,
    /// Angle-based flattening, ABF++ ([`classic::abf`]).
    Abf,
    /// The learned flow model, sampled with the Euler sampler; needs weights.
    Model,
}

impl Flattener {
    /// Every flattener.
    pub const ALL: [Flattener; 5] = [
        Flattener::Source,
        Flattener::Lscm,
        Flattener::Harmonic,
        Flattener::Abf,
        Flattener::Model,
    ];

    /// The name, as the first part of a method name.
    pub fn name(self) -> &'static str {
        match self {
            Flattener::Source => "gt",
            Flattener::Lscm => "lscm",
            Flattener::Harmonic => "harmonic",
            Flattener::Abf => "abf",
            Flattener::Model => "model",
        }
    }
}

/// How each chart is flattened: a flattener, then optional alignment and rectification.
///
/// Serialised (JSON, JS, tables) as its name, e.g. `"lscm+rectify"`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(into = "String", try_from = "String")]
pub struct Method {
    /// What solves the chart.
    pub flattener: Flattener,
    /// Rotate the island to its minimum-area bounding box ([`classic::align_to_axes`]).
    pub align: bool,
    /// Straighten the boundary into axis-aligned runs ([`crate::rectify`]) where that keeps the chart valid and
    /// packs it better; implies `align`.
    pub rectify: bool,
    /// Straighten the boundary runs the boundary model picks, exactly ([`crate::straighten`]), where that keeps
    /// the chart valid; implies `align`, excludes `rectify`.
    pub straighten: bool,
    /// After `rectify` or `straighten`, give the layout back the proportions it had before them
    /// ([`keep_proportions`]: a stretch along its axes to the aspect ratio of its bounding box before, area
    /// kept), so straightening decides the chart's outline and not its proportions; needs one of them.
    /// Named `+aspect` (`lscm+rectify+aspect`).
    pub aspect: bool,
    /// Last, stretch the layout along its axes as the proportions model says the artist would
    /// ([`crate::proportions`]: a learned decision, applied exactly: area kept, runs stay on their axes, no
    /// flip); needs `align` (or `rectify` / `straighten`). Named `+proportions`
    /// (`lscm+rectify+aspect+proportions`).
    pub proportions: bool,
}

impl Default for Method {
    fn default() -> Self {
        Method::LSCM_ALIGN
    }
}

const fn method(flattener: Flattener, align: bool, rectify: bool) -> Method {
    Method {
        flattener,
        align,
        rectify,
        straighten: false,
        aspect: false,
        proportions: false,
    }
}

impl Method {
    /// The file's own UVs (the artist's layout): a reference in evaluation, nothing is computed.
    pub const GT: Method = method(Flattener::Source, false, false);
    /// Least-squares conformal map, free boundary.
    pub const LSCM: Method = method(Flattener::Lscm, false, false);
    /// LSCM, then each island rotated to its minimum-area bounding box. The default without weights.
    pub const LSCM_ALIGN: Method = method(Flattener::Lscm, true, false);
    /// Boundary on a circle by arc length, interior harmonic (cotangent, with a mean-value fallback).
    pub const HARMONIC: Method = method(Flattener::Harmonic, false, false);
    /// ABF++ ([`classic::abf`]), aligned to the axes: the paper's strongest classical baseline and Blender's
    /// default unwrapper.
    pub const ABF: Method = method(Flattener::Abf, true, false);
    /// LSCM, aligned, then the boundary straightened into axis-aligned runs ([`crate::rectify`]) where that
    /// keeps the chart valid and packs it better.
    pub const LSCM_RECTIFY: Method = method(Flattener::Lscm, true, true);
    /// The learned flow model ([`crate::learned`]), sampled with the Euler sampler, then aligned; needs weights.
    pub const MODEL: Method = method(Flattener::Model, true, false);
    /// The model's layout, then straightened as for `lscm+rectify` (kept only where that stays valid and packs
    /// better); needs weights.
    pub const MODEL_RECTIFY: Method = method(Flattener::Model, true, true);
    /// `lscm+rectify`, then the proportions LSCM gave the chart restored ([`keep_proportions`]): the default
    /// before the proportions model (docs/results-aspect-val.md).
    pub const LSCM_RECTIFY_ASPECT: Method = Method {
        aspect: true,
        ..method(Flattener::Lscm, true, true)
    };
    /// `lscm+rectify+aspect`, then each chart stretched along its axes as the proportions model says the artist
    /// would ([`crate::proportions`]): the default (the closest to the artists on the val split of the methods
    /// that pack the median chart whole, docs/results-learned-proportions-val.md).
    pub const LSCM_RECTIFY_ASPECT_PROPORTIONS: Method = Method {
        aspect: true,
        proportions: true,
        ..method(Flattener::Lscm, true, true)
    };
    /// LSCM, aligned, then the boundary runs the boundary model picks made straight by LSCM with those runs
    /// as exact constraints ([`crate::straighten`]), kept where the result is valid.
    pub const LSCM_STRAIGHTEN: Method = Method {
        straighten: true,
        ..method(Flattener::Lscm, true, false)
    };

    /// The named methods, in table order.
    pub const ALL: [Method; 11] = [
        Method::GT,
        Method::LSCM,
        Method::LSCM_ALIGN,
        Method::HARMONIC,
        Method::ABF,
        Method::LSCM_RECTIFY,
        Method::LSCM_RECTIFY_ASPECT,
        Method::LSCM_RECTIFY_ASPECT_PROPORTIONS,
        Method::LSCM_STRAIGHTEN,
        Method::MODEL,
        Method::MODEL_RECTIFY,
    ];

    /// The named methods that need no flow-model weights (the boundary model of `lscm+straighten` and the
    /// proportions model are built in).
    pub const CLASSICAL: [Method; 9] = [
        Method::GT,
        Method::LSCM,
        Method::LSCM_ALIGN,
        Method::HARMONIC,
        Method::ABF,
        Method::LSCM_RECTIFY,
        Method::LSCM_RECTIFY_ASPECT,
        Method::LSCM_RECTIFY_ASPECT_PROPORTIONS,
        Method::LSCM_STRAIGHTEN,
    ];

    /// The named learned methods.
    pub const LEARNED: [Method; 2] = [Method::MODEL, Method::MODEL_RECTIFY];

    /// The name used on the command line, in JSON and in tables: the named method's name, else
    /// `flattener[+align|+rectify|+straighten]`.
    pub fn name(self) -> String {
        if let Some(n) = self.preset_name() {
            return n.to_string();
        }
        let mut s = self.flattener.name().to_string();
        if self.straighten {
            s += "+straighten";
        } else if self.rectify {
            s += "+rectify";
        } else if self.align {
            s += "+align";
        }
        if self.aspect {
            s += "+aspect";
        }
        if self.proportions {
            s += "+proportions";
        }
        s
    }

    fn preset_name(self) -> Option<&'static str> {
        Some(match self {
            Method::GT => "gt",
            Method::LSCM => "lscm",
            Method::LSCM_ALIGN => "lscm+align",
            Method::HARMONIC => "harmonic",
            Method::ABF => "abf",
            Method::LSCM_RECTIFY => "lscm+rectify",
            Method::LSCM_RECTIFY_ASPECT => "lscm+rectify+aspect",
            Method::LSCM_RECTIFY_ASPECT_PROPORTIONS => "lscm+rectify+aspect+proportions",
            Method::LSCM_STRAIGHTEN => "lscm+straighten",
            Method::MODEL => "model",
            Method::MODEL_RECTIFY => "model+rectify",
            _ => return None,
        })
    }

    /// Whether the method samples the learned model (and needs weights).
    pub fn is_learned(self) -> bool {
        self.flattener == Flattener::Model
    }

    /// Whether the method keeps the file's own layout (nothing is computed).
    pub fn is_source(self) -> bool {
        self.flattener == Flattener::Source
    }

    /// The method users get when they do not choose, with model weights loaded or not:
    /// `lscm+rectify+aspect+proportions`, the closest to the artists on the val split of the methods that pack
    /// the median chart whole, over all charts and in every chart size, and the tightest whole-mesh pack on
    /// val with new seams (docs/results-learned-proportions-val.md; README, "The artists' proportions,
    /// learned"). The CLI (`--method auto`), the JS engine (a left-out `method`) and the page use it; the
    /// library's own `UnwrapOptions::default()` keeps `lscm+align`.
    pub const RECOMMENDED: Method = Method::LSCM_RECTIFY_ASPECT_PROPORTIONS;

    /// The classical method of the same family, for a chart the learned flattener cannot take:
    /// `lscm` with this method's align and rectify steps.
    pub fn classical_substitute(self) -> Method {
        Method {
            flattener: Flattener::Lscm,
            ..self
        }
    }

    /// The stages after solving, on a layout at 3D scale: align to the axes, then rectify or straighten
    /// (keeping the input where that is refused).
    pub fn shape(self, chart: &Chart, uv: &mut Vec<Vec2>) {
        self.shape_with(chart, uv, &StraightenOptions::default());
    }

    /// [`Method::shape`] with the straightening options `straighten`.
    pub fn shape_with(self, chart: &Chart, uv: &mut Vec<Vec2>, straighten: &StraightenOptions) {
        self.align_stage(uv);
        self.straighten_boundary_with(chart, uv, straighten);
    }

    /// [`Method::shape_with`] on the chart's surface `patch` (made once by the caller).
    pub(crate) fn shape_patch(
        self,
        chart: &Chart,
        patch: &Patch,
        uv: &mut Vec<Vec2>,
        straighten: &StraightenOptions,
    ) {
        self.align_stage(uv);
        self.boundary_stage(chart, patch, uv, straighten, true);
    }

    /// The alignment stage of [`Method::shape`]: every method that aligns, rectifies or straightens.
    pub(crate) fn align_stage(self, uv: &mut [Vec2]) {
        if self.align || self.rectify || self.straighten {
            classic::align_to_axes(uv);
        }
    }

    /// The boundary stage of [`Method::shape`] alone, on an aligned layout at 3D scale: straighten or rectify
    /// (keeping the input where that is refused); nothing for the other methods.
    pub fn straighten_boundary(self, chart: &Chart, uv: &mut Vec<Vec2>) {
        self.straighten_boundary_with(chart, uv, &StraightenOptions::default());
    }

    /// [`Method::straighten_boundary`] with the straightening options `straighten`.
    pub fn straighten_boundary_with(
        self,
        chart: &Chart,
        uv: &mut Vec<Vec2>,
        straighten: &StraightenOptions,
    ) {
        let Ok(patch) = chart.surface() else { return };
        self.boundary_stage(chart, &patch, uv, straighten, true);
    }

    /// The boundary stage on the chart's surface `patch` (made once by the caller); `aligned` when `uv` is
    /// [aligned](classic::align_to_axes) already (rectify then skips its own rotation). A chart cut by new
    /// seams (no UVs of its own) that is glued to itself all round becomes a rectangle first
    /// ([`glued_rectangle`]); a file's own chart keeps its artist's choice of shape.
    pub(crate) fn boundary_stage(
        self,
        chart: &Chart,
        patch: &Patch,
        uv: &mut Vec<Vec2>,
        straighten: &StraightenOptions,
        aligned: bool,
    ) {
        // a chart without UVs of its own (new seams) has all its UVs at zero
        let fresh = || chart.uv.iter().all(|&p| p == Vec2::ZERO);
        if (self.straighten || self.rectify) && fresh() && glued_rectangle(patch, uv) {
            return;
        }
        let before = self.aspect.then(|| box_aspect(patch.triangles(), uv));
        if self.straighten {
            straighten_patch_or_keep(patch, uv, straighten);
        } else if self.rectify {
            rectify_patch_or_keep(patch, uv, !aligned);
        }
        if let Some(Some(a)) = before {
            keep_proportions(patch.triangles(), uv, a);
        }
        if self.proportions {
            crate::proportions::apply(patch, uv);
        }
    }

    /// Flatten one chart with a classical flattener, at 3D scale (UV area = 3D area), then [`Method::shape`];
    /// [`Flattener::Source`] returns the chart's own UVs.
    ///
    /// Errors when the chart is not a disk (with holes), the solver fails, or the method is learned (which
    /// flattens many charts at once: [`crate::unwrap::flatten_charts_model`]); [`crate::unwrap`] then falls back.
    pub fn flatten_chart(self, chart: &Chart) -> Result<Vec<Vec2>> {
        self.flatten_chart_with(chart, &StraightenOptions::default())
    }

    /// [`Method::flatten_chart`] with the straightening options `straighten`.
    pub fn flatten_chart_with(
        self,
        chart: &Chart,
        straighten: &StraightenOptions,
    ) -> Result<Vec<Vec2>> {
        if self.is_source() {
            return Ok(chart.uv.clone());
        }
        if !chart.is_flattenable() {
            return Err(Error::Chart {
                chart: chart.id,
                reason: format!("cannot be flattened: {:?}", chart.topology),
            });
        }
        let flatten: fn(&Patch) -> Result<Vec<Vec2>> = match self.flattener {
            Flattener::Lscm => classic::lscm,
            Flattener::Harmonic => classic::harmonic_disk,
            Flattener::Abf => classic::abf,
            Flattener::Source => unreachable!("handled above"),
            Flattener::Model => {
                return Err(Error::InvalidOption {
                    name: "method",
                    reason: "the model method needs weights (unwrap_mesh_with, or --weights on the command line)".into(),
                })
            }
        };
        let patch = chart.patch()?;
        let mut uv = flatten(&patch)?;
        if uv.iter().any(|p| !p.is_finite()) {
            return Err(Error::Solver(format!("chart {}: non-finite UV", chart.id)));
        }
        classic::scale_to_area(&mut uv, &chart.positions, &chart.triangles);
        self.shape_patch(chart, &patch, &mut uv, straighten);
        Ok(uv)
    }
}

/// Width over height of the bounding box of the UVs the triangles `tris` use (indices past `uv` are
/// skipped); `None` when it is empty, flat or not finite.
fn box_aspect(tris: &[[u32; 3]], uv: &[Vec2]) -> Option<f64> {
    let (lo, hi) = crate::mesh::uv_bounds(tris, uv)?;
    let d = (hi - lo).as_dvec2();
    let a = d.x / d.y;
    (d.x > 0.0 && d.y > 0.0 && a.is_finite()).then_some(a)
}

/// Stretch `uv` along its axes (`u * k`, `v / k`: the area is kept) so that the bounding box of the UVs of
/// `tris` gets the aspect ratio `aspect` (width over height); nothing when the box is flat. A positive
/// scaling of the axes keeps every axis-parallel run on its axis, flips no triangle and crosses no boundary,
/// so a valid straightened layout stays valid; its conformal distortion grows by the stretch.
pub fn keep_proportions(tris: &[[u32; 3]], uv: &mut [Vec2], aspect: f64) {
    let Some(now) = box_aspect(tris, uv) else {
        return;
    };
    let k = (aspect / now).sqrt();
    if !(k.is_finite() && k > 0.0) || (k - 1.0).abs() < 1e-12 {
        return;
    }
    let (ku, kv) = (k as f32, (1.0 / k) as f32);
    for p in uv.iter_mut() {
        *p = Vec2::new(p.x * ku, p.y * kv);
    }
}

/// Rectify `uv` in place where [`rectify::rectify`] accepts it; a rejection (or an error) keeps the input, which
/// is the rectifying methods' fallback by design.
pub fn rectify_or_keep(chart: &Chart, uv: &mut Vec<Vec2>) {
    let Ok(patch) = chart.surface() else { return };
    rectify_patch_or_keep(&patch, uv, true);
}

/// A chart glued to itself all round (a closed surface cut open, such as a torus the seams opened along a
/// meridian and a longitude, `seams::execute`): one boundary loop whose every vertex position comes twice or
/// more, four corners (the positions that come three times or more, where the cuts meet) and the four sides
/// between them glued in pairs (the first to the third, the second to the fourth). Such a chart is a
/// rectangle conformally (a torus of revolution is conformally a flat one): its sides are laid straight,
/// the pairs on one axis each ([`classic::lscm_straight`], in the frame of the aligned `uv`), and the result
/// is kept when it is valid and its mean conformal distortion is at most 1.5. Whether `uv` was replaced.
fn glued_rectangle(patch: &Patch, uv: &mut Vec<Vec2>) -> bool {
    let [lp] = patch.loops() else { return false };
    let p = patch.positions();
    let key = |v: u32| p[v as usize].to_array().map(f32::to_bits);
    let mut count: std::collections::HashMap<[u32; 3], usize> = Default::default();
    for &v in lp {
        *count.entry(key(v)).or_default() += 1;
    }
    if count.values().any(|&c| c < 2) {
        return false;
    }
    let corners: Vec<usize> = (0..lp.len()).filter(|&i| count[&key(lp[i])] >= 3).collect();
    let [c0, ..] = corners[..] else { return false };
    if corners.len() != 4 {
        return false;
    }
    // the sides, corner to corner (both included), starting at the first corner
    let sides: Vec<Vec<u32>> = (0..4)
        .map(|k| {
            let (a, b) = (
                corners[k],
                corners.get(k + 1).copied().unwrap_or(c0 + lp.len()),
            );
            (a..=b).map(|i| lp[i % lp.len()]).collect()
        })
        .collect();
    let glued = |a: &[u32], b: &[u32]| {
        a.len() == b.len()
            && a.iter()
                .zip(b.iter().rev())
                .all(|(&x, &y)| key(x) == key(y))
    };
    if !glued(&sides[0], &sides[2]) || !glued(&sides[1], &sides[3]) {
        return false;
    }
    // the first pair on the axis its chord is nearer to in the aligned layout
    let chord = uv[*sides[0].last().unwrap_or(&0) as usize] - uv[sides[0][0] as usize];
    let first = usize::from(chord.y.abs() > chord.x.abs());
    let runs: Vec<classic::StraightRun> = sides
        .into_iter()
        .enumerate()
        .map(|(k, vertices)| classic::StraightRun {
            vertices,
            axis: (first + k) % 2,
        })
        .collect();
    let Ok(r) = classic::lscm_straight(patch, uv, &runs) else {
        return false;
    };
    if !crate::post::check(patch, &r).is_ok_and(|v| v.is_valid()) {
        return false;
    }
    let [conf, _] = crate::metrics::mean_distortion(p, patch.triangles(), &r, patch.triangles());
    if !(conf <= 1.5) {
        return false;
    }
    *uv = r;
    true
}

/// [`rectify_or_keep`] on the chart's surface; `rotate` as in [`rectify::rectify_from`].
fn rectify_patch_or_keep(patch: &Patch, uv: &mut Vec<Vec2>, rotate: bool) {
    if let Ok(r) = rectify::rectify_from(patch, uv, &RectifyOptions::default(), rotate) {
        if r.applied {
            *uv = r.uv;
        }
    }
}

/// Straighten `uv` (aligned, at 3D scale) in place where [`straighten::straighten`] with the built-in boundary
/// model accepts it; a rejection, an error or missing weights keep the input, the straightening methods'
/// fallback by design.
pub fn straighten_or_keep(chart: &Chart, uv: &mut Vec<Vec2>) {
    straighten_or_keep_with(chart, uv, &StraightenOptions::default());
}

/// [`straighten_or_keep`] with `opts`.
pub fn straighten_or_keep_with(chart: &Chart, uv: &mut Vec<Vec2>, opts: &StraightenOptions) {
    let Ok(patch) = chart.surface() else { return };
    straighten_patch_or_keep(&patch, uv, opts);
}

fn straighten_patch_or_keep(patch: &Patch, uv: &mut Vec<Vec2>, opts: &StraightenOptions) {
    let Ok(net) = straighten::BoundaryNet::builtin() else {
        return;
    };
    if let Ok(r) = straighten::straighten(patch, uv, net, opts) {
        if r.applied {
            *uv = r.uv;
        }
    }
}

impl fmt::Display for Method {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.name())
    }
}

impl From<Method> for String {
    fn from(m: Method) -> String {
        m.name()
    }
}

impl TryFrom<String> for Method {
    type Error = Error;
    fn try_from(s: String) -> Result<Method> {
        s.parse()
    }
}

impl FromStr for Method {
    type Err = Error;
    /// A named method (case-insensitive), or `flattener[+align][+rectify|+straighten]` for any other
    /// combination (`rectify` and `straighten` imply `align`; they exclude each other).
    fn from_str(s: &str) -> Result<Method> {
        let s = s.trim().to_ascii_lowercase();
        if let Some(m) = Method::ALL.into_iter().find(|m| m.name() == s) {
            return Ok(m);
        }
        let unknown = || {
            let names: Vec<_> = Method::ALL.iter().map(|m| m.name()).collect();
            Error::InvalidOption {
                name: "method",
                reason: format!(
                    "unknown method {s:?}; use one of {} (or flattener+align / +rectify / +straighten, the last two optionally +aspect, any of them then optionally +proportions)",
                    names.join(", ")
                ),
            }
        };
        let mut parts = s.split('+');
        let head = parts.next().unwrap_or_default();
        let flattener = Flattener::ALL
            .into_iter()
            .find(|f| f.name() == head && *f != Flattener::Source)
            .ok_or_else(unknown)?;
        let (mut align, mut rectify, mut straighten, mut aspect, mut proportions) =
            (false, false, false, false, false);
        for p in parts {
            let seen = match p {
                "align" => &mut align,
                "rectify" => &mut rectify,
                "straighten" => &mut straighten,
                "aspect" => &mut aspect,
                "proportions" => &mut proportions,
                _ => return Err(unknown()),
            };
            if std::mem::replace(seen, true) {
                return Err(unknown());
            }
        }
        if (rectify && straighten)
            || (aspect && !rectify && !straighten)
            || (proportions && !align && !rectify && !straighten)
        {
            return Err(unknown());
        }
        Ok(Method {
            straighten,
            aspect,
            proportions,
            ..method(flattener, align || rectify || straighten, rectify)
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_torus_cut_open_along_a_meridian_and_a_longitude_becomes_a_rectangle() {
        // an (n + 1) x (m + 1) grid whose last row and column repeat the first's positions: a torus opened
        // into a disk glued to itself all round
        let (n, m, r) = (32usize, 12usize, 0.4f32);
        let mut p = Vec::new();
        for j in 0..=m {
            for i in 0..=n {
                let a = (i % n) as f32 / n as f32 * std::f32::consts::TAU;
                let b = (j % m) as f32 / m as f32 * std::f32::consts::TAU;
                let d = 1.0 + r * b.cos();
                p.push(glam::Vec3::new(d * a.cos(), r * b.sin(), -d * a.sin()));
            }
        }
        let id = |i: usize, j: usize| (j * (n + 1) + i) as u32;
        let mut t = Vec::new();
        for j in 0..m {
            for i in 0..n {
                t.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
                t.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
            }
        }
        classic::testmesh::on(&p, &t, |patch| {
            let mut uv = classic::lscm(patch)?;
            classic::scale_to_area(&mut uv, patch.positions(), patch.triangles());
            assert!(glued_rectangle(patch, &mut uv), "the glued sides are found");
            // every boundary vertex on the box's sides, the corners at its corners
            let (lo, hi) = uv
                .iter()
                .fold((Vec2::MAX, Vec2::MIN), |(a, b), &q| (a.min(q), b.max(q)));
            let tol = 1e-4 * (hi - lo).max_element();
            for &v in &patch.loops()[0] {
                let q = uv[v as usize];
                let on_side = [q.x - lo.x, hi.x - q.x, q.y - lo.y, hi.y - q.y]
                    .iter()
                    .any(|d| d.abs() < tol);
                assert!(
                    on_side,
                    "boundary vertex {v} at {q} is inside the box {lo}..{hi}"
                );
            }
            for c in [id(0, 0), id(n, 0), id(0, m), id(n, m)] {
                let q = uv[c as usize];
                assert!(
                    (q.x - lo.x).abs().min((hi.x - q.x).abs()) < tol
                        && (q.y - lo.y).abs().min((hi.y - q.y).abs()) < tol
                );
            }
            Ok(())
        })
        .unwrap();
        // a disk that is not glued all round (a plain grid) is left to the other stages
        let (p, t) = classic::testmesh::grid(4, 4, 0.0);
        classic::testmesh::on(&p, &t, |patch| {
            let mut uv = classic::lscm(patch)?;
            assert!(!glued_rectangle(patch, &mut uv));
            Ok(())
        })
        .unwrap();
    }

    #[test]
    fn method_names_round_trip() {
        for m in Method::ALL {
            assert_eq!(m.name().parse::<Method>().unwrap(), m);
            let json = serde_json::to_string(&m).unwrap();
            assert_eq!(json, format!("\"{}\"", m.name()));
            assert_eq!(serde_json::from_str::<Method>(&json).unwrap(), m);
        }
        let err = "slim".parse::<Method>().unwrap_err().to_string();
        assert!(err.contains("lscm+align"), "{err}");
        assert!("lscm+align+align".parse::<Method>().is_err());
        assert!("gt+align".parse::<Method>().is_err());
        assert!("lscm+rectify+straighten".parse::<Method>().is_err());
        let s: Method = "abf+straighten".parse().unwrap();
        assert!(s.straighten && s.align && !s.rectify);
        assert_eq!(s.name(), "abf+straighten");
    }

    #[test]
    fn combinations_parse_and_name_themselves() {
        let m: Method = "ABF+rectify".parse().unwrap();
        assert_eq!(m, method(Flattener::Abf, true, true));
        assert_eq!(m.name(), "abf+rectify");
        let h: Method = "harmonic+align".parse().unwrap();
        assert_eq!(h.name(), "harmonic+align");
        assert_eq!(h.name().parse::<Method>().unwrap(), h);
        // a combination that equals a named method takes its name
        assert_eq!(
            "lscm+rectify+align".parse::<Method>(),
            Ok(Method::LSCM_RECTIFY)
        );
        assert_eq!("abf+align".parse::<Method>().unwrap().name(), "abf");
        assert_eq!(
            Method::MODEL_RECTIFY.classical_substitute(),
            Method::LSCM_RECTIFY
        );
        assert_eq!(Method::MODEL.classical_substitute(), Method::LSCM_ALIGN);
    }

    #[test]
    fn aspect_comes_after_rectify_or_straighten_only() {
        for name in [
            "lscm+rectify+aspect",
            "model+rectify+aspect",
            "lscm+straighten+aspect",
        ] {
            let m: Method = name.parse().unwrap();
            assert!(m.aspect && (m.rectify || m.straighten), "{name}");
            assert_eq!(m.name(), name);
            assert_eq!(
                serde_json::from_str::<Method>(&serde_json::to_string(&m).unwrap()).unwrap(),
                m
            );
        }
        assert_eq!(
            "MODEL+rectify+aspect"
                .parse::<Method>()
                .unwrap()
                .classical_substitute()
                .name(),
            "lscm+rectify+aspect"
        );
        for bad in [
            "lscm+aspect",
            "lscm+align+aspect",
            "lscm+rectify+aspect+aspect",
        ] {
            assert!(bad.parse::<Method>().is_err(), "{bad}");
        }
    }

    #[test]
    fn keeping_the_proportions_stretches_along_the_axes_and_keeps_the_area() {
        // a 4 x 1 strip of two triangles, one diagonal, brought to 2 x 2
        let mut uv = vec![
            Vec2::ZERO,
            Vec2::new(4.0, 0.0),
            Vec2::new(4.0, 1.0),
            Vec2::new(0.0, 1.0),
            Vec2::splat(9.0),
        ];
        let tris = [[0, 1, 2], [0, 2, 3]];
        let area = |uv: &[Vec2]| -> f32 {
            tris.iter()
                .map(|t| {
                    0.5 * (uv[t[1] as usize] - uv[t[0] as usize])
                        .perp_dot(uv[t[2] as usize] - uv[t[0] as usize])
                })
                .sum()
        };
        keep_proportions(&tris, &mut uv, 1.0);
        assert!((box_aspect(&tris, &uv).unwrap() - 1.0).abs() < 1e-6);
        assert!((area(&uv) - 4.0).abs() < 1e-5, "area {}", area(&uv));
        assert!(
            (uv[1] - Vec2::new(2.0, 0.0)).length() < 1e-6
                && (uv[3] - Vec2::new(0.0, 2.0)).length() < 1e-6
        );
        // a horizontal edge stays horizontal, no triangle flips
        assert_eq!(uv[0].y, uv[1].y);
        assert!(area(&uv) > 0.0);
        // a flat box, or no triangle: nothing to do
        let mut flat = vec![Vec2::ZERO, Vec2::X, Vec2::new(2.0, 0.0)];
        let before = flat.clone();
        keep_proportions(&[[0, 1, 2]], &mut flat, 3.0);
        assert_eq!(flat, before);
        assert_eq!(box_aspect(&[], &flat), None);
        // indices past the UVs are skipped, not a panic
        assert_eq!(box_aspect(&[[0, 1, 7]], &flat), None);
        keep_proportions(&[[0, 1, 9]], &mut flat, 2.0);
    }

    #[test]
    fn proportions_come_last_after_an_aligning_method() {
        for name in [
            "lscm+rectify+aspect+proportions",
            "lscm+align+proportions",
            "model+rectify+proportions",
            "lscm+straighten+aspect+proportions",
        ] {
            let m: Method = name.parse().unwrap();
            assert!(m.proportions, "{name}");
            assert_eq!(m.name(), name);
            assert_eq!(
                serde_json::from_str::<Method>(&serde_json::to_string(&m).unwrap()).unwrap(),
                m
            );
        }
        for bad in [
            "lscm+proportions",
            "lscm+align+proportions+proportions",
            "gt+proportions",
        ] {
            assert!(bad.parse::<Method>().is_err(), "{bad}");
        }
    }

    #[test]
    fn proportions_stretch_real_charts_along_their_axes_and_keep_them_valid() {
        let with: Method = "lscm+rectify+aspect+proportions".parse().unwrap();
        let (mut stretched, mut charts) = (0, 0);
        for file in [
            "han_bixie.glb",
            "helmet__hele_corinthian_b.glb",
            "tool_axe.glb",
            "bench/rome_vesta.glb",
        ] {
            let path = format!("{}/../tests/fixtures/{file}", env!("CARGO_MANIFEST_DIR"));
            let asset =
                crate::io::load(&std::fs::read(path).unwrap(), &Default::default()).unwrap();
            let Ok(layout) = asset.mesh.uv_layout(0) else {
                continue;
            };
            for c in
                crate::charts::from_layout(&asset.mesh, &layout, crate::charts::Connectivity::Edge)
                    .iter()
                    .filter(|c| c.is_flattenable() && c.len() >= 4)
            {
                let base = Method::LSCM_RECTIFY_ASPECT.flatten_chart(c).unwrap();
                let uv = with.flatten_chart(c).unwrap();
                charts += 1;
                // the same layout stretched by one of the candidates (or not at all)
                let s = crate::proportions::STRETCHES
                    .iter()
                    .copied()
                    .find(|&s| {
                        let mut b = base.clone();
                        crate::proportions::stretch(&mut b, s);
                        b.iter()
                            .zip(&uv)
                            .all(|(p, q)| (*p - *q).length() <= 1e-4 * (1.0 + p.length()))
                    })
                    .unwrap_or_else(|| panic!("chart {}: not a stretch of the base layout", c.id));
                stretched += usize::from(s != 0.0);
                let m = crate::metrics::evaluate(&c.positions, &c.triangles, &uv, &c.triangles);
                let r = crate::metrics::evaluate(&c.positions, &c.triangles, &base, &c.triangles);
                assert_eq!(m.flipped_faces, r.flipped_faces, "chart {}", c.id);
                assert!((m.pack - r.pack).abs() < 1e-4, "chart {}", c.id);
            }
        }
        // the model moves some of these charts and leaves others
        assert!(
            stretched > 0 && stretched < charts,
            "{stretched} of {charts}"
        );
    }

    #[test]
    fn rectify_with_aspect_keeps_the_aligned_layouts_proportions_on_a_real_chart() {
        let bytes = std::fs::read(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../tests/fixtures/han_bixie.glb"
        ))
        .unwrap();
        let asset = crate::io::load(&bytes, &Default::default()).unwrap();
        let layout = asset.mesh.uv_layout(0).unwrap();
        let mut changed = 0;
        for c in crate::charts::from_layout(&asset.mesh, &layout, crate::charts::Connectivity::Edge)
            .iter()
            .filter(|c| c.is_flattenable() && c.len() >= 16)
        {
            let plain = Method::LSCM_ALIGN.flatten_chart(c).unwrap();
            let rect = Method::LSCM_RECTIFY.flatten_chart(c).unwrap();
            let kept = "lscm+rectify+aspect"
                .parse::<Method>()
                .unwrap()
                .flatten_chart(c)
                .unwrap();
            let a = |uv: &[Vec2]| box_aspect(&c.triangles, uv).unwrap();
            assert!(
                (a(&kept) / a(&plain) - 1.0).abs() < 1e-4,
                "chart {}: {} vs {}",
                c.id,
                a(&kept),
                a(&plain)
            );
            let m = crate::metrics::evaluate(&c.positions, &c.triangles, &kept, &c.triangles);
            let r = crate::metrics::evaluate(&c.positions, &c.triangles, &rect, &c.triangles);
            assert_eq!(m.flipped_faces, r.flipped_faces, "chart {}", c.id);
            assert!(
                (m.pack - r.pack).abs() < 1e-4,
                "chart {}: pack {} vs {}",
                c.id,
                m.pack,
                r.pack
            );
            changed += usize::from((a(&rect) / a(&plain) - 1.0).abs() > 1e-3);
        }
        assert!(
            changed > 0,
            "rectify changed no chart's proportions: the test tests nothing"
        );
    }
}
