//! Packing: place islands into the unit square `[0,1]²` without overlap, with padding, at one texel density.
//!
//! [`pack`] takes per-island UVs at their final *relative* scale (usually 3D-area preserving, so texel density
//! is uniform), translates (and turns by quarter turns) each island, and scales the whole set uniformly to fit
//! the square with `padding` texels between islands and borders at `resolution`. Two placements, both
//! deterministic:
//!
//! | placement | how | where |
//! |---|---|---|
//! | by boxes | a skyline (bottom-left) packer over the islands' boxes: each island, in order, goes where its top ends lowest in a strip of a given width; four orders (tallest, widest, largest, longest side first) × 17 strip widths (9 for 300 islands or more placed by shape too) are tried and the placement that fills the square best is kept, at a gap between boxes iterated towards the padding at the scale the square gives (`GapIteration`; the layout kept is the smallest that keeps the whole padding) | here: [`pack`] |
//! | by shapes | every island rasterised at the texel size (conservatively: a cell it touches is its), grown by the padding, and placed bottom-left over its four quarter turns into an occupancy grid, largest first, in the smallest square found; small islands go into the bays and corners of large ones | `raster`, via [`pack_shapes`], kept only when its square is smaller than the boxes' |
//!
//! A 90° rotation is applied to islands taller than wide when [`PackOptions::rotate`] is set, so shelves stay
//! flat; turns are rotations, never reflections, so islands keep their orientation. Where islands overlap
//! themselves (a bad flattening), packing does not hide it: each island keeps its shape.

use glam::Vec2;
use serde::{Deserialize, Serialize};

mod raster;

/// How islands are packed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct PackOptions {
    /// Gap between islands and to the border, in texels at `resolution`. Default 4. Valid: >= 0.
    pub padding: f32,
    /// Texture resolution the padding refers to (square). Default 1024. Valid: >= 16.
    pub resolution: u32,
    /// Turn islands taller than wide by 90° (keeps axis alignment). Default true.
    pub rotate: bool,
    /// Stack identical islands (the same UVs, vertex by vertex, up to a translation: copies of one part
    /// flattened alike) on one place, as game art does to share texels. They then overlap by design, so
    /// `overlap` counts them. Default false.
    pub stack: bool,
    /// Place islands by their shapes where the triangles are known ([`pack_shapes`]): rasterised at the
    /// texel size, small islands go into the bays and corners of large ones; kept only when the square it
    /// reaches is smaller than the boxes'. Default true.
    pub shapes: bool,
}

impl Default for PackOptions {
    fn default() -> Self {
        PackOptions {
            padding: 4.0,
            resolution: 1024,
            rotate: true,
            stack: false,
            shapes: true,
        }
    }
}

/// For every island, the first island it is a copy of (itself when none): the same number of UVs, each
/// within a 1e-4 fraction of the island's size of the other's, after both were moved to the origin.
fn copies(islands: &[Vec<Vec2>], sizes: &[Vec2]) -> Vec<usize> {
    use std::collections::HashMap;
    let mut by_shape: HashMap<(usize, i64, i64), Vec<usize>> = HashMap::new();
    let mut rep: Vec<usize> = (0..islands.len()).collect();
    // bucket by size on a grid coarser than any island's tolerance; neighbouring cells are checked too
    let grid = sizes.iter().map(|s| s.max_element()).fold(0.0f32, f32::max) * 1e-3;
    for (i, isl) in islands.iter().enumerate() {
        let s = sizes[i];
        let ext = s.max_element();
        if isl.is_empty() || !(ext > 0.0) {
            continue;
        }
        let tol = 1e-4 * ext;
        let q = |x: f32| (x / grid).round() as i64;
        let (kx, ky) = (q(s.x), q(s.y));
        let mut found = None;
        'search: for dx in -1..=1 {
            for dy in -1..=1 {
                for &j in by_shape
                    .get(&(isl.len(), kx + dx, ky + dy))
                    .into_iter()
                    .flatten()
                {
                    if islands[j]
                        .iter()
                        .zip(isl)
                        .all(|(a, b)| (*a - *b).abs().max_element() <= tol)
                    {
                        found = Some(j);
                        break 'search;
                    }
                }
            }
        }
        match found {
            Some(j) => rep[i] = j,
            None => by_shape.entry((isl.len(), kx, ky)).or_default().push(i),
        }
    }
    rep
}

fn bounds(uv: &[Vec2]) -> (Vec2, Vec2) {
    let finite = uv.iter().copied().filter(|p| p.is_finite());
    finite.fold(
        (Vec2::splat(f32::MAX), Vec2::splat(f32::MIN)),
        |(lo, hi), p| (lo.min(p), hi.max(p)),
    )
}

/// Strip widths tried per packing (from 0.8 to 2.4 × the square root of the islands' total area).
const ROW_WIDTHS: usize = 17;

/// Strip widths tried when [`MANY_ISLANDS`] or more are also placed by their shapes (the boxes then set the
/// cell size and are the fallback; the skyline's time grows with the islands' count).
const ROW_WIDTHS_WITH_SHAPES: usize = 9;

/// See [`ROW_WIDTHS_WITH_SHAPES`].
const MANY_ISLANDS: usize = 300;

/// Placement orders tried per strip width.
const ORDERS: usize = 4;

/// Box placements tried towards the gap's fixed point (the gap in island units is the padding at the scale
/// the placement gives), the first at no gap.
const GAP_STEPS: usize = 4;

/// Box placements towards the gap's fixed point before placement by shape, from [`MANY_ISLANDS`] on (placement
/// by shape sets its own padding and takes the boxes' square only as its start); the rest of the
/// [`GAP_STEPS`] follow where the boxes' layout is kept.
const GAP_STEPS_SHAPES: usize = 2;

/// Box placements tried at most after [`GAP_STEPS`] while none kept the whole padding (the extent grew with
/// the gap): the gap grows past the fixed point by [`GAP_GROWTH`], doubled at each.
const GAP_STEPS_MORE: usize = 6;

/// See [`GAP_STEPS_MORE`].
const GAP_GROWTH: f32 = 0.01;

/// The iteration of the skyline's gap towards its fixed point (the gap in island units is the padding
/// `pad_uv` at the scale the placement gives): the last placement, and the smallest one that keeps the whole
/// padding.
struct GapIteration {
    pad_uv: f32,
    gap: f32,
    last: Boxes,
    kept: Option<Boxes>,
    /// Placements made.
    placed: usize,
    converged: bool,
}

impl GapIteration {
    /// The first placement, at no gap.
    fn new(pad_uv: f32, boxes: &impl Fn(f32) -> Boxes) -> GapIteration {
        let mut it = GapIteration {
            pad_uv,
            gap: 0.0,
            last: boxes(0.0),
            kept: None,
            placed: 1,
            converged: false,
        };
        it.keep();
        it
    }

    /// Keep the last placement if it keeps the padding and is the smallest that does.
    fn keep(&mut self) {
        let b = &self.last;
        if b.gap >= self.pad_uv * b.extent * (1.0 - 1e-6)
            && self.kept.as_ref().is_none_or(|k| b.extent < k.extent)
        {
            self.kept = Some(b.clone());
        }
    }

    /// Place at the gap the last placement asks for until `n` placements were made or the gap is its
    /// fixed point.
    fn run(&mut self, n: usize, boxes: &impl Fn(f32) -> Boxes) {
        while self.placed < n && !self.converged {
            let gap = self.pad_uv * self.last.extent;
            if (gap - self.gap).abs() <= 1e-6 * gap.max(1e-30) {
                self.converged = true;
                break;
            }
            self.gap = gap;
            self.last = boxes(gap);
            self.placed += 1;
            self.keep();
        }
    }

    /// While no placement kept the whole padding (the extent grew with the gap), place with the gap grown
    /// past the fixed point, by [`GAP_GROWTH`] doubled at each step, [`GAP_STEPS_MORE`] times at most.
    fn grow(&mut self, boxes: &impl Fn(f32) -> Boxes) {
        for more in 1..=GAP_STEPS_MORE {
            if self.kept.is_some() {
                break;
            }
            self.gap = self.pad_uv
                * self.last.extent
                * (1.0 + GAP_GROWTH * (2f32.powi(more as i32) - 1.0));
            self.last = boxes(self.gap);
            self.keep();
        }
    }
}

/// One box placement: the square side reached, the gap it kept, each island's offset and whether it turned.
#[derive(Clone)]
struct Boxes {
    extent: f32,
    gap: f32,
    offsets: Vec<Vec2>,
    turned: Vec<bool>,
}

/// Skyline (bottom-left) placement of `sizes` in `order` into a strip of width `strip_w`, with `gap` between
/// islands and to the borders; each island goes where its top ends lowest (then leftmost), turned by 90° when
/// `rotate` and that fits lower. Returns the offsets, which islands were turned, and the square extent (the
/// larger side of the bounding box); `None` as soon as the extent reaches `bound`, the best extent so far (it
/// only grows, so the placement cannot end below it). Never inlined: it runs many times per packing, and a
/// browser's wasm engine uses the optimised code of a function from its next call on.
#[inline(never)]
fn skyline(
    order: &[usize],
    sizes: &[Vec2],
    gap: f32,
    strip_w: f32,
    rotate: bool,
    bound: Option<f32>,
) -> Option<(Vec<Vec2>, Vec<bool>, f32)> {
    // the skyline: segments (x start, height), sorted by x, covering [0, strip_w + gap)
    let mut sky: Vec<(f32, f32)> = vec![(0.0, 0.0)];
    let right = strip_w + 2.0 * gap;
    let mut offsets = vec![Vec2::ZERO; sizes.len()];
    let mut turned = vec![false; sizes.len()];
    let (mut width, mut height) = (0.0f32, 0.0f32);
    for &i in order {
        let mut best: Option<(f32, f32, usize, bool)> = None; // (top, x, segment, turned)
        for turn in [false, true] {
            if turn && !rotate {
                continue;
            }
            let s = if turn {
                Vec2::new(sizes[i].y, sizes[i].x)
            } else {
                sizes[i]
            };
            let (w, h) = (s.x + gap, s.y + gap);
            for j in 0..sky.len() {
                let x = sky[j].0;
                if x + w + gap > right && j > 0 {
                    break;
                }
                // the base: the highest segment under [x, x + w). The top only rises as the scan goes
                // right, so once the partial top already loses to the best one the candidate is dropped
                // (the same comparison decides: the placements are those of the full scan)
                let wins = |top: f32| {
                    best.is_none_or(|(t, bx, _, _)| top < t - 1e-9 || (top <= t + 1e-9 && x < bx))
                };
                let mut y = 0.0f32;
                let mut lost = false;
                for seg in &sky[j..] {
                    if seg.0 >= x + w {
                        break;
                    }
                    y = y.max(seg.1);
                    if !wins(y + h) {
                        lost = true;
                        break;
                    }
                }
                let top = y + h;
                if !lost && wins(top) {
                    best = Some((top, x, j, turn));
                }
            }
        }
        let (top, x, _, turn) = best.expect("the first segment always fits");
        let s = if turn {
            Vec2::new(sizes[i].y, sizes[i].x)
        } else {
            sizes[i]
        };
        let w = s.x + gap;
        offsets[i] = Vec2::new(x + gap, top - s.y);
        turned[i] = turn;
        width = width.max(x + w + gap);
        height = height.max(top + gap);
        // the extent only grows: once it reaches `bound` this placement cannot be the smaller one
        if bound.is_some_and(|b| width.max(height) >= b) {
            return None;
        }
        // raise the skyline over [x, x + w) to `top`: the segments starting in it give way to one at `top`,
        // and the one reaching past its end goes on from there
        let end = x + w;
        let (a, b) = (
            sky.partition_point(|s| s.0 < x),
            sky.partition_point(|s| s.0 < end),
        );
        let right = (b > 0 && sky.get(b).is_none_or(|s| s.0 > end)).then(|| (end, sky[b - 1].1));
        let added = 1 + right.is_some() as usize;
        sky.splice(a..b, std::iter::once((x, top)).chain(right));
        // merge equal neighbours (the first stays): only next to the new segments can there be any
        let (mut k, mut last) = (a.max(1), a + added);
        while k <= last && k < sky.len() {
            if sky[k].1 == sky[k - 1].1 {
                sky.remove(k);
                last -= 1;
            } else {
                k += 1;
            }
        }
    }
    Some((offsets, turned, width.max(height)))
}

/// Pack `islands` in place into `[0,1]²` by their boxes. Non-finite coordinates are set to the island's
/// minimum corner.
pub fn pack(islands: &mut [Vec<Vec2>], opts: &PackOptions) {
    pack_impl(islands, None, opts)
}

/// [`pack`] with each island's triangles (indices into its UVs), so that with [`PackOptions::shapes`] islands
/// are also placed by their shapes, and that placement is kept where it fills the square better.
pub fn pack_shapes(islands: &mut [Vec<Vec2>], triangles: &[&[[u32; 3]]], opts: &PackOptions) {
    pack_impl(islands, Some(triangles), opts)
}

fn pack_impl(islands: &mut [Vec<Vec2>], triangles: Option<&[&[[u32; 3]]]>, opts: &PackOptions) {
    let res = opts.resolution.max(16) as f32;
    let pad_uv = opts.padding.max(0.0) / res;
    // Normalise each island: rotation, origin at its minimum corner.
    let mut sizes = Vec::with_capacity(islands.len());
    for isl in islands.iter_mut() {
        let (lo, hi) = bounds(isl);
        if lo.x > hi.x {
            isl.iter_mut().for_each(|p| *p = Vec2::ZERO);
            sizes.push(Vec2::ZERO);
            continue;
        }
        for p in isl.iter_mut() {
            *p = if p.is_finite() { *p - lo } else { Vec2::ZERO };
        }
        let mut size = hi - lo;
        if opts.rotate && size.y > size.x * 1.0001 {
            for p in isl.iter_mut() {
                *p = raster::turn(*p, size, 1);
            }
            size = Vec2::new(size.y, size.x);
        }
        sizes.push(size);
    }
    // with stacking, only the first of identical islands is placed; its copies take its place afterwards
    let rep: Vec<usize> = if opts.stack {
        copies(islands, &sizes)
    } else {
        (0..islands.len()).collect()
    };
    let placed = |i: &usize| rep[*i] == *i;
    let total: f32 = (0..islands.len())
        .filter(placed)
        .map(|i| sizes[i].x * sizes[i].y)
        .sum::<f32>()
        .max(1e-30);
    let max_w = sizes.iter().map(|s| s.x).fold(0.0, f32::max);
    // Placement orders tried (each a stable sort, ties by index): tallest, widest, largest area, longest side.
    let key: [fn(Vec2) -> f32; ORDERS] = [|s| s.y, |s| s.x, |s| s.x * s.y, |s| s.x.max(s.y)];
    let orders: Vec<Vec<usize>> = key
        .iter()
        .map(|k| {
            let mut order: Vec<usize> = (0..islands.len()).filter(placed).collect();
            crate::sort::sort_by(&mut order, |&a, &b| {
                k(sizes[b]).total_cmp(&k(sizes[a])).then(a.cmp(&b))
            });
            order
        })
        .collect();
    // The gap in island units depends on the final scale, which depends on the gap: iterate to a fixed point.
    // At each gap, every order at strips of several widths is tried and the smallest square extent kept.
    let shapes = triangles.filter(|t| opts.shapes && t.len() == islands.len());
    let widths = if shapes.is_some() && islands.len() >= MANY_ISLANDS {
        ROW_WIDTHS_WITH_SHAPES
    } else {
        ROW_WIDTHS
    };
    let boxes = |gap: f32| -> Boxes {
        let mut best: Option<Boxes> = None;
        for order in &orders {
            let mut last_w = f32::NAN;
            for k in 0..widths {
                let f = 0.8 + 1.6 * k as f32 / (widths - 1) as f32;
                let strip_w = (total.sqrt() * f).max(max_w);
                // widths clamped to the widest island repeat the same placement: once is enough
                if strip_w == last_w {
                    continue;
                }
                last_w = strip_w;
                let bound = best.as_ref().map(|b| b.extent);
                if let Some((offsets, turned, extent)) =
                    skyline(order, &sizes, gap, strip_w, opts.rotate, bound)
                {
                    if best.as_ref().is_none_or(|b| extent < b.extent) {
                        best = Some(Boxes {
                            extent,
                            gap,
                            offsets,
                            turned,
                        });
                    }
                }
            }
        }
        best.expect("ROW_WIDTHS > 0")
    };
    let mut gaps = GapIteration::new(pad_uv, &boxes);
    // placement by shape starts from the square the boxes reached after a few steps, and has to beat it;
    // the boxes' iteration goes on only where their layout is kept
    let by_shape = shapes.and_then(|tris| {
        gaps.run(
            if islands.len() >= MANY_ISLANDS {
                GAP_STEPS_SHAPES
            } else {
                GAP_STEPS
            },
            &boxes,
        );
        let order: Vec<usize> = (0..islands.len()).filter(placed).collect();
        raster::place(
            islands,
            tris,
            &sizes,
            &order,
            gaps.last.extent,
            opts.padding,
            opts.resolution,
            opts.rotate,
        )
    });
    let (mut offsets, mut turns, scale) = match by_shape {
        Some((offsets, turns, extent)) => (offsets, turns, 1.0 / extent.max(1e-30)),
        None => {
            gaps.run(GAP_STEPS, &boxes);
            gaps.grow(&boxes);
            let b = gaps.kept.unwrap_or(gaps.last);
            let turns = b.turned.iter().map(|&t| t as u8).collect();
            (b.offsets, turns, 1.0 / b.extent.max(1e-30))
        }
    };
    for i in 0..islands.len() {
        offsets[i] = offsets[rep[i]];
        turns[i] = turns[rep[i]];
    }
    for ((isl, off), (&k, &size)) in islands
        .iter_mut()
        .zip(&offsets)
        .zip(turns.iter().zip(&sizes))
    {
        for p in isl.iter_mut() {
            *p = ((raster::turn(*p, size, k) + *off) * scale).clamp(Vec2::ZERO, Vec2::ONE);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every pair of boxes is at least `pad` apart.
    fn assert_apart(boxes: &[(Vec2, Vec2)], pad: f32) {
        for (i, a) in boxes.iter().enumerate() {
            for b in &boxes[i + 1..] {
                let sep = (b.0.x - a.1.x)
                    .max(a.0.x - b.1.x)
                    .max(b.0.y - a.1.y)
                    .max(a.0.y - b.1.y);
                assert!(
                    sep >= pad,
                    "islands {a:?} and {b:?} closer than {pad} ({sep})"
                );
            }
        }
    }

    fn rect(w: f32, h: f32) -> Vec<Vec2> {
        vec![
            Vec2::ZERO,
            Vec2::new(w, 0.0),
            Vec2::new(w, h),
            Vec2::new(0.0, h),
        ]
    }

    /// The boxes of `isl` packed by their boxes alone (turns allowed, no stacking) at `padding` texels of
    /// `resolution`.
    fn packed_by_boxes(isl: &mut [Vec<Vec2>], padding: f32, resolution: u32) -> Vec<(Vec2, Vec2)> {
        let opts = PackOptions {
            padding,
            resolution,
            rotate: true,
            stack: false,
            shapes: false,
        };
        pack(isl, &opts);
        isl.iter().map(|i| bounds(i)).collect()
    }

    #[test]
    fn islands_land_in_the_unit_square_apart_with_padding() {
        let mut isl = vec![
            rect(2.0, 1.0),
            rect(1.0, 1.0),
            rect(0.5, 3.0),
            rect(0.2, 0.2),
        ];
        let boxes = packed_by_boxes(&mut isl, 8.0, 256);
        let pad = 8.0 / 256.0;
        for a in &boxes {
            assert!(
                a.0.cmpge(Vec2::splat(pad - 1e-4)).all()
                    && a.1.cmple(Vec2::splat(1.0 - pad + 1e-4)).all()
            );
        }
        assert_apart(&boxes, pad - 1e-4);
        // uniform scale: the 2x1 and the 1x1 keep their area ratio
        let area = |b: &(Vec2, Vec2)| (b.1 - b.0).x * (b.1 - b.0).y;
        assert!((area(&boxes[0]) / area(&boxes[1]) - 2.0).abs() < 1e-3);
        // the tall island was turned
        assert!((boxes[2].1 - boxes[2].0).x > (boxes[2].1 - boxes[2].0).y);
    }

    /// Uniform numbers in `[0, 1)` from a small LCG seeded with `state` (keeps the tests deterministic).
    fn lcg(mut state: u64) -> impl FnMut() -> f32 {
        move || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((state >> 33) as f32) / (1u64 << 31) as f32
        }
    }

    #[test]
    fn many_islands_never_overlap_keep_their_shape_and_fill_the_square() {
        // 300 rectangles of mixed sizes and aspect ratios (a small LCG keeps the test deterministic)
        let mut r = lcg(7u64);
        let sizes: Vec<Vec2> = (0..300)
            .map(|_| Vec2::new(0.05 + r() * r() * 2.0, 0.05 + r() * r() * 2.0))
            .collect();
        let mut isl: Vec<Vec<Vec2>> = sizes.iter().map(|s| rect(s.x, s.y)).collect();
        let opts = PackOptions {
            padding: 2.0,
            resolution: 4096,
            rotate: true,
            stack: false,
            shapes: false,
        };
        pack(&mut isl, &opts);
        let boxes: Vec<(Vec2, Vec2)> = isl.iter().map(|i| bounds(i)).collect();
        let pad = 2.0 / 4096.0;
        assert_apart(&boxes, pad * 0.99);
        // one uniform scale, shapes kept up to a quarter turn
        let k = (boxes[0].1 - boxes[0].0).max_element() / sizes[0].max_element();
        for (b, s) in boxes.iter().zip(&sizes) {
            let d = b.1 - b.0;
            let (long, short) = (d.max_element(), d.min_element());
            assert!((long / (k * s.max_element()) - 1.0).abs() < 1e-3);
            assert!((short / (k * s.min_element()) - 1.0).abs() < 1e-2);
        }
        let used: f32 = boxes.iter().map(|b| (b.1 - b.0).x * (b.1 - b.0).y).sum();
        assert!(used > 0.75, "the skyline packer fills {used} of the square");
    }

    #[test]
    fn boxes_keep_the_whole_padding_when_it_is_large() {
        // a padding that is a large part of the square: the gap and the scale depend on each other strongly
        for seed in 1..8u64 {
            let mut r = lcg(seed);
            let mut isl: Vec<Vec<Vec2>> = (0..40)
                .map(|_| rect(0.1 + r() * 2.0, 0.1 + r() * 2.0))
                .collect();
            let boxes = packed_by_boxes(&mut isl, 6.0, 256);
            let pad = 6.0 / 256.0;
            assert_apart(&boxes, pad * (1.0 - 1e-4));
            for b in &boxes {
                let (lo, hi) = (b.0.min_element(), b.1.max_element());
                assert!(lo >= pad * (1.0 - 1e-4), "seed {seed}: {b:?} at the border");
                assert!(
                    hi <= 1.0 - pad * (1.0 - 1e-4),
                    "seed {seed}: {b:?} at the border"
                );
            }
        }
    }

    #[test]
    fn the_islands_of_a_dataset_mesh_never_overlap() {
        // the flattened islands of glb/gaia/tree_oak_new_top_c.glb (lscm+rectify, heuristic seams) as packing
        // receives them: 236 near-identical quads, whose ties once let a partly scanned base through
        let json = include_str!("../../../tests/fixtures/pack/tree_oak_new_top_c.islands.json");
        let raw: Vec<Vec<[f32; 2]>> = serde_json::from_str(json).unwrap();
        let mut isl: Vec<Vec<Vec2>> = raw
            .iter()
            .map(|i| i.iter().map(|p| Vec2::from_array(*p)).collect())
            .collect();
        assert_eq!(isl.len(), 236);
        pack(&mut isl, &PackOptions::default());
        let boxes: Vec<(Vec2, Vec2)> = isl.iter().map(|i| bounds(i)).collect();
        assert_apart(&boxes, 4.0 / 1024.0 * 0.99);
    }

    /// The distance between two triangles (0 when they overlap or touch).
    fn tri_distance(a: [Vec2; 3], b: [Vec2; 3]) -> f32 {
        let inside = |p: Vec2, t: [Vec2; 3]| {
            let d = [0, 1, 2].map(|e| (t[(e + 1) % 3] - t[e]).perp_dot(p - t[e]));
            d.iter().all(|&v| v >= 0.0) || d.iter().all(|&v| v <= 0.0)
        };
        if a.iter().any(|&p| inside(p, b)) || b.iter().any(|&p| inside(p, a)) {
            return 0.0;
        }
        let point_seg = |p: Vec2, s: Vec2, e: Vec2| {
            let d = e - s;
            let t = ((p - s).dot(d) / d.length_squared().max(1e-30)).clamp(0.0, 1.0);
            (s + d * t - p).length()
        };
        let cross = |p: Vec2, q: Vec2, r: Vec2, s: Vec2| {
            let o = |a: Vec2, b: Vec2, c: Vec2| (b - a).perp_dot(c - a);
            o(p, q, r) * o(p, q, s) < 0.0 && o(r, s, p) * o(r, s, q) < 0.0
        };
        let mut best = f32::MAX;
        for i in 0..3 {
            let (p, q) = (a[i], a[(i + 1) % 3]);
            for j in 0..3 {
                let (r, s) = (b[j], b[(j + 1) % 3]);
                if cross(p, q, r, s) {
                    return 0.0;
                }
                best = best
                    .min(point_seg(p, r, s))
                    .min(point_seg(q, r, s))
                    .min(point_seg(r, p, q))
                    .min(point_seg(s, p, q));
            }
        }
        best
    }

    /// Every two triangles of different islands are at least `pad` apart, and every UV is `pad` inside the
    /// square.
    fn assert_shapes_apart(isl: &[Vec<Vec2>], tris: &[Vec<[u32; 3]>], pad: f32) {
        for (i, a) in isl.iter().enumerate() {
            for p in a {
                assert!(p.cmpge(Vec2::splat(pad)).all() && p.cmple(Vec2::splat(1.0 - pad)).all());
            }
            let (alo, ahi) = bounds(a);
            for (j, b) in isl.iter().enumerate().skip(i + 1) {
                let (blo, bhi) = bounds(b);
                if (blo - ahi).max(alo - bhi).max_element() >= pad {
                    continue;
                }
                for ta in &tris[i] {
                    for tb in &tris[j] {
                        let d = tri_distance(ta.map(|v| a[v as usize]), tb.map(|v| b[v as usize]));
                        assert!(
                            d >= pad,
                            "islands {i} and {j} are {d} apart (padding {pad})"
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn islands_placed_by_shape_keep_the_padding_and_fill_more_than_their_boxes() {
        // L shapes, triangles and thin diagonal strips (their boxes are mostly empty) at mixed sizes
        let mut r = lcg(11u64);
        let mut isl: Vec<Vec<Vec2>> = Vec::new();
        let mut tris: Vec<Vec<[u32; 3]>> = Vec::new();
        for k in 0..60 {
            let s = 0.2 + 2.0 * r() * r();
            let (pts, t): (Vec<Vec2>, Vec<[u32; 3]>) = match k % 3 {
                0 => (
                    [
                        (0.0, 0.0),
                        (1.0, 0.0),
                        (1.0, 0.3),
                        (0.3, 0.3),
                        (0.3, 1.0),
                        (0.0, 1.0),
                    ]
                    .iter()
                    .map(|&(x, y)| Vec2::new(x, y) * s)
                    .collect(),
                    vec![[0, 1, 2], [0, 2, 3], [0, 3, 4], [0, 4, 5]],
                ),
                1 => (
                    vec![Vec2::ZERO, Vec2::new(s, 0.0), Vec2::new(0.2 * s, 0.9 * s)],
                    vec![[0, 1, 2]],
                ),
                _ => (
                    vec![
                        Vec2::ZERO,
                        Vec2::new(0.15 * s, 0.0),
                        Vec2::new(s, 0.85 * s),
                        Vec2::new(0.85 * s, 0.85 * s),
                    ],
                    vec![[0, 1, 2], [0, 2, 3]],
                ),
            };
            // placed anywhere, turned by any angle: packing starts from the island's own frame
            let (c, sn) = (r() * 6.28).sin_cos();
            let off = Vec2::new(r() * 50.0 - 25.0, r() * 50.0 - 25.0);
            isl.push(
                pts.iter()
                    .map(|p| Vec2::new(p.x * c - p.y * sn, p.x * sn + p.y * c) + off)
                    .collect(),
            );
            tris.push(t);
        }
        let opts = PackOptions {
            padding: 3.0,
            resolution: 512,
            ..Default::default()
        };
        let refs: Vec<&[[u32; 3]]> = tris.iter().map(|t| &t[..]).collect();
        let mut by_shape = isl.clone();
        pack_shapes(&mut by_shape, &refs, &opts);
        assert_shapes_apart(&by_shape, &tris, 3.0 / 512.0 * 0.999);
        let mut by_box = isl.clone();
        pack(&mut by_box, &opts);
        // the same islands at a larger uniform scale: more of the square used
        let area = |isl: &[Vec<Vec2>]| -> f64 {
            isl.iter()
                .zip(&tris)
                .flat_map(|(u, t)| t.iter().map(move |f| crate::signed_area_2d(u, f).abs()))
                .sum()
        };
        assert!(
            area(&by_shape) > 1.1 * area(&by_box),
            "by shape {} vs by box {}",
            area(&by_shape),
            area(&by_box)
        );
        // orientation kept: every triangle keeps the sign of its area
        for (a, b) in isl.iter().zip(&by_shape) {
            let signed = |u: &Vec<Vec2>| (u[1] - u[0]).perp_dot(u[2] - u[0]);
            assert_eq!(signed(a) > 0.0, signed(b) > 0.0);
        }
    }

    #[test]
    fn many_identical_islands_never_overlap() {
        // equal sizes make every placement a tie between candidates: the tie rules must hold exactly
        for (n, w, h) in [(236usize, 1.0f32, 1.0f32), (108, 1.0, 0.5), (150, 0.3, 0.2)] {
            let mut isl: Vec<Vec<Vec2>> = (0..n).map(|_| rect(w, h)).collect();
            isl.extend((0..n / 4).map(|_| rect(2.0 * w, h)));
            pack(&mut isl, &PackOptions::default());
            let boxes: Vec<(Vec2, Vec2)> = isl.iter().map(|i| bounds(i)).collect();
            assert_apart(&boxes, 4.0 / 1024.0 * 0.99);
        }
    }

    #[test]
    fn stacking_puts_identical_islands_on_one_place_and_packs_the_rest_tighter() {
        let tri = |dx: f32| {
            vec![
                Vec2::new(dx, 0.0),
                Vec2::new(dx + 2.0, 0.0),
                Vec2::new(dx + 0.5, 1.0),
            ]
        };
        // three copies of one triangle (at different places), a near copy off by more than the
        // tolerance, and a square
        let mut near = tri(7.0);
        near[2].x += 0.01;
        let mut input = vec![tri(0.0), tri(3.0), rect(1.0, 1.0), tri(-5.0), near];
        input.extend((0..5).map(|k| tri(10.0 + 3.0 * k as f32)));
        let mut plain = input.clone();
        pack(&mut plain, &PackOptions::default());
        let mut stacked = input.clone();
        pack(
            &mut stacked,
            &PackOptions {
                stack: true,
                ..Default::default()
            },
        );
        for k in [1, 3, 5, 6, 7, 8, 9] {
            for (a, b) in stacked[0].iter().zip(&stacked[k]) {
                assert!(
                    (*a - *b).length() < 1e-5,
                    "copy {k} is not on the original: {a} vs {b}"
                );
            }
        }
        let b = |isl: &Vec<Vec2>| bounds(isl);
        assert!(
            (b(&stacked[4]).0 - b(&stacked[0]).0).length() > 1e-3,
            "the near copy was stacked"
        );
        assert_apart(
            &[b(&stacked[0]), b(&stacked[2]), b(&stacked[4])],
            4.0 / 1024.0 - 1e-4,
        );
        // fewer boxes to place: the islands come out larger (higher texel density)
        let size = |isl: &Vec<Vec2>| (b(isl).1 - b(isl).0).x;
        assert!(
            size(&stacked[2]) > size(&plain[2]) * 1.05,
            "{} vs {}",
            size(&stacked[2]),
            size(&plain[2])
        );
        // without stacking, nothing overlaps
        let boxes: Vec<(Vec2, Vec2)> = plain.iter().map(b).collect();
        assert_apart(&boxes, 4.0 / 1024.0 - 1e-4);
    }
}
