//! Packing: place islands into the unit square `[0,1]²` without overlap, with padding, at one texel density.
//!
//! [`pack`] takes per-island UVs at their final *relative* scale (usually 3D-area preserving, so texel density
//! is uniform), translates each island, and scales the whole set uniformly to fit the square with
//! `padding` texels between islands and borders at `resolution`. The placement is a shelf packer: islands
//! sorted by height, rows filled left to right up to a width chosen from the total area; deterministic.
//! A 90° rotation is applied to islands taller than wide when [`PackOptions::rotate`] is set, so shelves stay
//! flat. Where islands overlap themselves (a bad flattening), packing does not hide it: each island keeps its shape.

use glam::Vec2;
use serde::{Deserialize, Serialize};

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
}

impl Default for PackOptions {
    fn default() -> Self {
        PackOptions {
            padding: 4.0,
            resolution: 1024,
            rotate: true,
        }
    }
}

fn bounds(uv: &[Vec2]) -> (Vec2, Vec2) {
    let finite = uv.iter().copied().filter(|p| p.is_finite());
    finite.fold(
        (Vec2::splat(f32::MAX), Vec2::splat(f32::MIN)),
        |(lo, hi), p| (lo.min(p), hi.max(p)),
    )
}

/// Pack `islands` in place into `[0,1]²`. Non-finite coordinates are set to the island's minimum corner.
pub fn pack(islands: &mut [Vec<Vec2>], opts: &PackOptions) {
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
                *p = Vec2::new(size.y - p.y, p.x);
            }
            size = Vec2::new(size.y, size.x);
        }
        sizes.push(size);
    }
    let total: f32 = sizes.iter().map(|s| s.x * s.y).sum::<f32>().max(1e-30);
    let max_w = sizes.iter().map(|s| s.x).fold(0.0, f32::max);
    let mut order: Vec<usize> = (0..islands.len()).collect();
    order.sort_by(|&a, &b| sizes[b].y.total_cmp(&sizes[a].y).then(a.cmp(&b)));
    // The gap in island units depends on the final scale, which depends on the gap: iterate to a fixed point.
    let mut gap = 0.0f32;
    let mut offsets = vec![Vec2::ZERO; islands.len()];
    let mut scale = 1.0f32;
    for _ in 0..4 {
        let row_w = (total.sqrt() * 1.15).max(max_w);
        let (mut x, mut y, mut row_h, mut width) = (gap, gap, 0.0f32, 0.0f32);
        for &i in &order {
            let s = sizes[i];
            if x > gap && x + s.x + gap > row_w + 2.0 * gap {
                x = gap;
                y += row_h + gap;
                row_h = 0.0;
            }
            offsets[i] = Vec2::new(x, y);
            x += s.x + gap;
            width = width.max(x);
            row_h = row_h.max(s.y);
        }
        let height = y + row_h + gap;
        let extent = width.max(height).max(1e-30);
        scale = 1.0 / extent;
        let new_gap = pad_uv / scale;
        if (new_gap - gap).abs() <= 1e-6 * new_gap.max(1e-30) {
            break;
        }
        gap = new_gap;
    }
    for (isl, off) in islands.iter_mut().zip(&offsets) {
        for p in isl.iter_mut() {
            *p = ((*p + *off) * scale).clamp(Vec2::ZERO, Vec2::ONE);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rect(w: f32, h: f32) -> Vec<Vec2> {
        vec![
            Vec2::ZERO,
            Vec2::new(w, 0.0),
            Vec2::new(w, h),
            Vec2::new(0.0, h),
        ]
    }

    #[test]
    fn islands_land_in_the_unit_square_apart_with_padding() {
        let mut isl = vec![
            rect(2.0, 1.0),
            rect(1.0, 1.0),
            rect(0.5, 3.0),
            rect(0.2, 0.2),
        ];
        let opts = PackOptions {
            padding: 8.0,
            resolution: 256,
            rotate: true,
        };
        pack(&mut isl, &opts);
        let boxes: Vec<(Vec2, Vec2)> = isl.iter().map(|i| bounds(i)).collect();
        let pad = 8.0 / 256.0;
        for (i, a) in boxes.iter().enumerate() {
            assert!(
                a.0.cmpge(Vec2::splat(pad - 1e-4)).all()
                    && a.1.cmple(Vec2::splat(1.0 - pad + 1e-4)).all()
            );
            for b in &boxes[i + 1..] {
                let sep = (b.0.x - a.1.x)
                    .max(a.0.x - b.1.x)
                    .max(b.0.y - a.1.y)
                    .max(a.0.y - b.1.y);
                assert!(
                    sep >= pad - 1e-4,
                    "islands {a:?} and {b:?} closer than the padding"
                );
            }
        }
        // uniform scale: the 2x1 and the 1x1 keep their area ratio
        let area = |b: &(Vec2, Vec2)| (b.1 - b.0).x * (b.1 - b.0).y;
        assert!((area(&boxes[0]) / area(&boxes[1]) - 2.0).abs() < 1e-3);
        // the tall island was turned
        assert!((boxes[2].1 - boxes[2].0).x > (boxes[2].1 - boxes[2].0).y);
    }
}
