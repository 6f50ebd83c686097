//! Placement by shape: every island rasterised conservatively at the texel size, padded, and placed bottom-left
//! into an occupancy grid, so that small islands fill the bays of concave ones and the corners that boxes
//! waste (the skyline of the parent module packs boxes only).
//!
//! The cell is the texel of the square the skyline reached (its extent over the grid's cells): a placement
//! that ends smaller than that square keeps at least the requested padding in texels. A cell is marked when
//! the island touches it (closed cells, with a margin of 1e-3 cell), so islands whose cell sets are `d` empty
//! cells apart are more than `d` cells apart. The grid's side is found by bisection: the smallest square in
//! which the islands, largest first, each at its lowest position over its quarter turns, all fit.

use glam::{DVec2, Vec2};

/// The grid's side in cells at most (a texel of `resolution` up to this size, coarser above).
const MAX_CELLS: usize = 1024;

/// The margin by which a cell is grown before it is tested against a triangle, in cells.
const MARGIN: f64 = 1e-3;

/// The work one packing may spend searching (positions and rows tested): past it, the smallest square
/// found so far is kept (or the boxes', when none was), so time stays bounded on meshes with many islands.
const WORK: u64 = 12_000_000;

/// Placements tried per packing, at most.
const STEPS: usize = 3;

/// The first side tried, as a fraction of the box packing's.
const FIRST: f64 = 0.95;

/// The first step down after a side that fits, as a fraction of it (doubled after each further fit).
const STEP: f64 = 0.03;

/// `p` (island units, origin at the island's minimum corner, extent `size`) turned by `k` quarter turns
/// counter-clockwise, again with its minimum corner at the origin. A rotation: orientation is kept.
pub(super) fn turn(p: Vec2, size: Vec2, k: u8) -> Vec2 {
    match k & 3 {
        0 => p,
        1 => Vec2::new(size.y - p.y, p.x),
        2 => Vec2::new(size.x - p.x, size.y - p.y),
        _ => Vec2::new(p.y, size.x - p.x),
    }
}

/// Half-open cell spans `(start, len)` of one row.
type Row = Vec<(i32, i32)>;

/// One island at one quarter turn: its padded footprint (the cells it touches, grown by the padding) and its
/// own cells, row by row, in the footprint's coordinates (its own cells start `pad` cells in).
struct Footprint {
    w: i32,
    h: i32,
    padded: Vec<Row>,
    core: Vec<Row>,
    /// The row holding the footprint's longest span, that span's start and length: candidate positions are
    /// where this span lies in a free run of the grid.
    widest: (usize, i32, i32),
    /// Footprints with the same padded cells share an id (set by [`place`]).
    shape: usize,
    /// The longest span of each row.
    longest: Vec<i32>,
    turn: u8,
    /// Where the turned island lies in its cells: `turn(p) + shift`, in island units.
    shift: DVec2,
}

/// Does the triangle `t` (in cells) touch the closed cell `(i, j)` grown by [`MARGIN`]? Separating axes: the
/// cell's two and the triangle's three edge normals.
fn touches(t: &[DVec2; 3], i: i32, j: i32) -> bool {
    let lo = DVec2::new(i as f64 - MARGIN, j as f64 - MARGIN);
    let hi = DVec2::new(i as f64 + 1.0 + MARGIN, j as f64 + 1.0 + MARGIN);
    let corners = [lo, DVec2::new(hi.x, lo.y), hi, DVec2::new(lo.x, hi.y)];
    for e in 0..3 {
        let (a, b, c) = (t[e], t[(e + 1) % 3], t[(e + 2) % 3]);
        let n = DVec2::new(a.y - b.y, b.x - a.x);
        if n == DVec2::ZERO {
            continue;
        }
        let (ta, tc) = (n.dot(a), n.dot(c));
        let (tmin, tmax) = (ta.min(tc), ta.max(tc));
        let proj = corners.map(|q| n.dot(q));
        let (bmin, bmax) = proj
            .iter()
            .fold((f64::MAX, f64::MIN), |(l, h), &v| (l.min(v), h.max(v)));
        if bmax < tmin || bmin > tmax {
            return false;
        }
    }
    true
}

/// Spans of the `true` cells of `row`, shifted by `shift`.
fn spans(row: &[bool], shift: i32) -> Row {
    let mut out = Row::new();
    let mut x = 0;
    while x < row.len() {
        if row[x] {
            let s = x;
            while x < row.len() && row[x] {
                x += 1;
            }
            out.push((s as i32 + shift, (x - s) as i32));
        } else {
            x += 1;
        }
    }
    out
}

/// The cells an island touches: `w × h`, row-major, origin at the island's minimum corner.
struct Cells {
    w: i32,
    h: i32,
    on: Vec<bool>,
}

impl Cells {
    /// Rasterise the island `uv` (origin at its minimum corner, extent `size`) with `triangles` at cell size
    /// `cell`: every cell a triangle touches (an island without usable triangles: the cells of its points).
    fn new(uv: &[Vec2], triangles: &[[u32; 3]], size: Vec2, cell: f64) -> Cells {
        let cw = ((size.x as f64 / cell + MARGIN).floor() as i32 + 1).max(1);
        let ch = ((size.y as f64 / cell + MARGIN).floor() as i32 + 1).max(1);
        let mut on = vec![false; (cw * ch) as usize];
        let at = |p: Vec2| p.as_dvec2() / cell;
        let mut any = false;
        for tri in triangles {
            let Some(t) = tri
                .iter()
                .map(|&v| uv.get(v as usize).map(|&p| at(p)))
                .collect::<Option<Vec<DVec2>>>()
            else {
                continue;
            };
            let t = [t[0], t[1], t[2]];
            let lo = t[0].min(t[1]).min(t[2]);
            let hi = t[0].max(t[1]).max(t[2]);
            let i0 = ((lo.x - MARGIN).floor() as i32 - 1).clamp(0, cw - 1);
            let i1 = ((hi.x + MARGIN).floor() as i32 + 1).clamp(0, cw - 1);
            let j0 = ((lo.y - MARGIN).floor() as i32 - 1).clamp(0, ch - 1);
            let j1 = ((hi.y + MARGIN).floor() as i32 + 1).clamp(0, ch - 1);
            for j in j0..=j1 {
                for i in i0..=i1 {
                    let c = &mut on[(j * cw + i) as usize];
                    if !*c && touches(&t, i, j) {
                        *c = true;
                        any = true;
                    }
                }
            }
        }
        if !any {
            for &p in uv {
                let q = at(p);
                let i = (q.x.floor() as i32).clamp(0, cw - 1);
                let j = (q.y.floor() as i32).clamp(0, ch - 1);
                on[(j * cw + i) as usize] = true;
            }
        }
        Cells { w: cw, h: ch, on }
    }

    /// The cells turned by `k` quarter turns as [`turn`] turns the island, and the shift that puts the turned
    /// island (minimum corner at the origin) into them: `turn(p) + shift` lies in the turned cells.
    fn turned(&self, k: u8, size: Vec2, cell: f64) -> (Cells, DVec2) {
        let (w, h) = (self.w, self.h);
        let (tw, th) = if k & 1 == 1 { (h, w) } else { (w, h) };
        let mut on = vec![false; self.on.len()];
        for j in 0..h {
            for i in 0..w {
                let (ti, tj) = match k & 3 {
                    0 => (i, j),
                    1 => (h - 1 - j, i),
                    2 => (w - 1 - i, h - 1 - j),
                    _ => (j, w - 1 - i),
                };
                on[(tj * tw + ti) as usize] = self.on[(j * w + i) as usize];
            }
        }
        let (gx, gy) = (
            w as f64 * cell - size.x as f64,
            h as f64 * cell - size.y as f64,
        );
        let shift = match k & 3 {
            0 => DVec2::ZERO,
            1 => DVec2::new(gy, 0.0),
            2 => DVec2::new(gx, gy),
            _ => DVec2::new(0.0, gx),
        };
        (Cells { w: tw, h: th, on }, shift)
    }
}

impl Footprint {
    /// The footprint of `cells` padded by `pad` cells; `k` and `shift` as [`Cells::turned`] gave them.
    fn new(cells: &Cells, k: u8, shift: DVec2, pad: i32) -> Footprint {
        let (cw, ch, core) = (cells.w, cells.h, &cells.on);
        // grow by `pad` cells (a square: the padding holds along both axes), row spans first, then columns
        let (w, h) = (cw + 2 * pad, ch + 2 * pad);
        let mut wide = vec![false; (w * ch) as usize];
        for j in 0..ch {
            let row = &core[(j * cw) as usize..((j + 1) * cw) as usize];
            for (s, len) in spans(row, 0) {
                let dst = &mut wide[(j * w) as usize..((j + 1) * w) as usize];
                dst[s as usize..(s + len + 2 * pad) as usize].fill(true);
            }
        }
        let mut padded = Vec::with_capacity(h as usize);
        let mut count = vec![0i32; w as usize];
        let mut grown = vec![false; w as usize];
        for y in 0..h {
            // footprint row y holds the grown rows j of the core with j + pad within pad of y
            let enter = y;
            let leave = y - 2 * pad - 1;
            if enter < ch {
                for x in 0..w as usize {
                    count[x] += wide[(enter * w) as usize + x] as i32;
                }
            }
            if leave >= 0 && leave < ch {
                for x in 0..w as usize {
                    count[x] -= wide[(leave * w) as usize + x] as i32;
                }
            }
            for x in 0..w as usize {
                grown[x] = count[x] > 0;
            }
            padded.push(spans(&grown, 0));
        }
        let mut core_rows = vec![Row::new(); h as usize];
        for j in 0..ch {
            core_rows[(j + pad) as usize] =
                spans(&core[(j * cw) as usize..((j + 1) * cw) as usize], pad);
        }
        let longest: Vec<i32> = padded
            .iter()
            .map(|row| row.iter().map(|s| s.1).max().unwrap_or(0))
            .collect();
        let widest = padded
            .iter()
            .enumerate()
            .flat_map(|(r, row)| row.iter().map(move |&(a, len)| (r, a, len)))
            .max_by_key(|&(r, _, len)| (len, std::cmp::Reverse(r)))
            .unwrap_or((0, 0, 0));
        Footprint {
            w,
            h,
            padded,
            core: core_rows,
            widest,
            longest,
            shape: 0,
            turn: k,
            shift,
        }
    }

    /// Cells the footprint covers (its padded area).
    fn area(&self) -> i64 {
        Self::cells(&self.padded)
    }

    /// Cells the island itself touches.
    fn core_area(&self) -> i64 {
        Self::cells(&self.core)
    }

    fn cells(rows: &[Row]) -> i64 {
        rows.iter().flat_map(|r| r.iter().map(|s| s.1 as i64)).sum()
    }
}

/// The occupancy grid of one attempt: `side × side` cells. Per cell the run it starts: `> 0` that many free
/// cells from here on in its row, `<= 0` minus the occupied cells from here on.
struct Grid {
    side: i32,
    occupied: Vec<bool>,
    run: Vec<i32>,
    /// The longest free run of each row.
    longest: Vec<i32>,
    /// The free runs `(start, len)` of each row.
    free: Vec<Row>,
    /// The work left (see [`WORK`]).
    work: std::cell::Cell<u64>,
}

impl Grid {
    fn new(side: i32) -> Grid {
        let n = side as usize;
        let mut g = Grid {
            side,
            occupied: vec![false; n * n],
            run: vec![0; n * n],
            longest: vec![0; n],
            free: vec![Row::new(); n],
            work: std::cell::Cell::new(0),
        };
        for y in 0..side {
            g.update_row(y);
        }
        g
    }

    fn update_row(&mut self, y: i32) {
        let n = self.side as usize;
        let row = &self.occupied[y as usize * n..(y as usize + 1) * n];
        let run = &mut self.run[y as usize * n..(y as usize + 1) * n];
        let mut longest = 0;
        let free = &mut self.free[y as usize];
        free.clear();
        let mut next = 0i32; // the run starting at x + 1
        for x in (0..n).rev() {
            let v = if row[x] {
                if next <= 0 {
                    next - 1
                } else {
                    -1
                }
            } else if next > 0 {
                next + 1
            } else {
                1
            };
            run[x] = v;
            longest = longest.max(v);
            if v > 0 && (x == 0 || row[x - 1]) {
                free.push((x as i32, v));
            }
            next = v;
        }
        free.reverse();
        self.longest[y as usize] = longest;
    }

    /// Where the footprint fits at `(x, y)`: `Ok`, or `Err(x')`, the first column from which this row of
    /// candidates may fit.
    fn fits(&self, f: &Footprint, x: i32, y: i32) -> Result<(), i32> {
        let n = self.side;
        let check = |r: usize| -> Result<(), i32> {
            let base = ((y + r as i32) * n) as usize;
            for &(a, len) in &f.padded[r] {
                let v = self.run[base + (x + a) as usize];
                if v < len {
                    return Err(if v <= 0 { x - v } else { x + v + 1 });
                }
            }
            Ok(())
        };
        check(f.widest.0)?;
        for r in 0..f.h as usize {
            if r != f.widest.0 {
                check(r)?;
            }
        }
        Ok(())
    }

    /// The lowest position (then leftmost) at which `f` fits with its top at most `top_max`.
    /// The first position from `from` on (rows up, then columns right) at which `f` fits with its top at
    /// most `top_max`: `Ok((x, y))`, or `Err(Some(y))`, the last row searched, or `Err(None)` when the work
    /// ran out.
    fn lowest(
        &self,
        f: &Footprint,
        top_max: i32,
        from: (i32, i32),
    ) -> Result<(i32, i32), Option<i32>> {
        let y_last = top_max.min(self.side) - f.h;
        if f.w > self.side {
            return Err(Some(y_last));
        }
        let (wr, wa, wl) = f.widest;
        'rows: for y in from.1..=y_last {
            let yu = y as usize;
            if self.longest[yu + wr] < wl {
                continue;
            }
            for (r, &need) in f.longest.iter().enumerate() {
                if self.longest[yu + r] < need {
                    continue 'rows;
                }
            }
            let work = self.work.get();
            if work == 0 {
                return Err(None);
            }
            self.work.set(work - 1);
            // the candidates: the widest span inside one free run of its row
            for &(start, len) in &self.free[yu + wr] {
                if len < wl {
                    continue;
                }
                let mut x = (start - wa).max(if y == from.1 { from.0 } else { 0 });
                let last = (start + len - wl - wa).min(self.side - f.w);
                while x <= last {
                    self.work.set(self.work.get().saturating_sub(1));
                    match self.fits(f, x, y) {
                        Ok(()) => return Ok((x, y)),
                        Err(next) => x = next.max(x + 1),
                    }
                }
            }
        }
        Err(Some(y_last))
    }

    /// Occupy the cells `[s, e)` of row `y`, which are free (within one free run), and update the runs.
    fn occupy(&mut self, y: usize, s: usize, e: usize) {
        let n = self.side as usize;
        let base = y * n;
        let free = &mut self.free[y];
        let k = free.partition_point(|r| r.0 as usize <= s) - 1;
        let (fs, flen) = (free[k].0 as usize, free[k].1 as usize);
        let fe = fs + flen;
        debug_assert!(fs <= s && e <= fe, "occupying cells that are not free");
        let occupied = &mut self.occupied[base..base + n];
        let run = &mut self.run[base..base + n];
        let mut next = if e < n && occupied[e] { run[e] } else { 0 };
        for x in (s..e).rev() {
            occupied[x] = true;
            next -= 1;
            run[x] = next;
        }
        if fs < s {
            for (x, v) in run[fs..s].iter_mut().enumerate() {
                *v = (s - fs - x) as i32;
            }
        } else {
            // the occupied run ending at s - 1 now goes on to e
            let mut x = s;
            while x > 0 && occupied[x - 1] {
                run[x - 1] = run[x] - 1;
                x -= 1;
            }
        }
        let parts = [(fs, s), (e, fe)].map(|(a, b)| (a < b).then_some((a as i32, (b - a) as i32)));
        free.splice(k..=k, parts.into_iter().flatten());
        self.longest[y] = free.iter().map(|r| r.1).max().unwrap_or(0);
    }

    fn place(&mut self, f: &Footprint, x: i32, y: i32) {
        for (r, row) in f.core.iter().enumerate() {
            for &(a, len) in row {
                let s = (x + a) as usize;
                self.occupy(y as usize + r, s, s + len as usize);
            }
        }
    }
}

/// How one placement ended.
enum Attempt {
    /// Every island placed: the position and turn of each, and the side used.
    Fit(Vec<(i32, i32, usize)>, i32),
    /// An island did not fit.
    Miss,
    /// The work ran out.
    OutOfWork,
}

/// Place every footprint set (one per island, its quarter turns) in `order` into a `side`-cell square with
/// `*work` to spend (what is left is written back).
fn attempt(
    feet: &[Vec<Footprint>],
    order: &[usize],
    side: i32,
    shapes: usize,
    pad: i32,
    work: &mut u64,
) -> Attempt {
    let mut grid = Grid::new(side);
    grid.work.set(*work);
    let out = attempt_in(&mut grid, feet, order, shapes, pad);
    *work = grid.work.get();
    out
}

fn attempt_in(
    grid: &mut Grid,
    feet: &[Vec<Footprint>],
    order: &[usize],
    shapes: usize,
    pad: i32,
) -> Attempt {
    let side = grid.side;
    let mut at = vec![(0, 0, 0); feet.len()];
    let mut used = 0;
    // per shape, the first position not yet known not to fit: the grid only fills up, so a search for a
    // shape goes on from where the last one for that shape stopped
    let mut from = vec![(0i32, 0i32); shapes];
    // every footprint holds the padded square of one cell in its lowest row, so no footprint fits lower
    // than the lowest row in which that square fits
    let square = Footprint::new(
        &Cells {
            w: 1,
            h: 1,
            on: vec![true],
        },
        0,
        DVec2::ZERO,
        pad,
    );
    let mut floor = (0, 0);
    for &i in order {
        floor = match grid.lowest(&square, side, floor) {
            Ok(p) => p,
            Err(Some(_)) => return Attempt::Miss,
            Err(None) => return Attempt::OutOfWork,
        };
        let mut best: Option<(i32, i32, usize)> = None; // (top, x, turn index), then y follows
        let mut best_y = 0;
        for (k, f) in feet[i].iter().enumerate() {
            if feet[i][..k].iter().any(|g| g.shape == f.shape) {
                continue; // a turn that gives the same cells
            }
            let top_max = best.map_or(side, |b| b.0);
            if from[f.shape].1 < floor.1 {
                from[f.shape] = (0, floor.1);
            }
            match grid.lowest(f, top_max, from[f.shape]) {
                Ok((x, y)) => {
                    from[f.shape] = (x, y);
                    let top = y + f.h;
                    if best.is_none_or(|b| top < b.0 || (top == b.0 && x < b.1)) {
                        best = Some((top, x, k));
                        best_y = y;
                    }
                }
                Err(Some(y_last)) => {
                    if y_last + 1 > from[f.shape].1 {
                        from[f.shape] = (0, y_last + 1);
                    }
                }
                Err(None) => return Attempt::OutOfWork,
            }
        }
        let Some((top, x, k)) = best else {
            return Attempt::Miss;
        };
        let f = &feet[i][k];
        grid.place(f, x, best_y);
        at[i] = (x, best_y, k);
        used = used.max(top).max(x + f.w);
    }
    Attempt::Fit(at, used)
}

/// Pack the islands of `order` (each normalised: origin at its minimum corner, extent `sizes[i]`) by their
/// shapes. `extent` is the square side the box packing reached in island units and `pad` the padding in
/// texels at `resolution`. Returns each island's offset and quarter turn, and the square side reached, when
/// it is below `extent`.
pub(super) fn place(
    islands: &[Vec<Vec2>],
    triangles: &[&[[u32; 3]]],
    sizes: &[Vec2],
    order: &[usize],
    extent: f32,
    pad: f32,
    resolution: u32,
    rotate: bool,
) -> Option<(Vec<Vec2>, Vec<u8>, f32)> {
    if order.len() < 2 || !(extent > 0.0) || !extent.is_finite() {
        return None;
    }
    let side = (resolution as usize).clamp(16, MAX_CELLS) as i32;
    let cell = extent as f64 / side as f64;
    let pad_cells =
        (pad.max(0.0) as f64 * side as f64 / resolution.max(16) as f64 - 1e-9).ceil() as i32;
    let turns: &[u8] = if rotate { &[0, 1, 2, 3] } else { &[0] };
    let mut feet: Vec<Vec<Footprint>> = (0..islands.len()).map(|_| Vec::new()).collect();
    let mut core_area = 0i64;
    for &i in order {
        let cells = Cells::new(&islands[i], triangles[i], sizes[i], cell);
        feet[i] = turns
            .iter()
            .map(|&k| {
                let (c, shift) = cells.turned(k, sizes[i], cell);
                Footprint::new(&c, k, shift, pad_cells)
            })
            .collect();
        core_area += feet[i][0].core_area();
    }
    let mut ids: std::collections::HashMap<(i32, Vec<Row>), usize> = Default::default();
    for f in feet.iter_mut().flatten() {
        let next = ids.len();
        f.shape = *ids.entry((f.w, f.padded.clone())).or_insert(next);
    }
    let shapes = ids.len();
    drop(ids);
    // largest footprint first (ties by index)
    let mut by_area: Vec<usize> = order.to_vec();
    let areas: Vec<i64> = (0..islands.len())
        .map(|i| feet[i].first().map_or(0, Footprint::area))
        .collect();
    by_area.sort_by(|&a, &b| areas[b].cmp(&areas[a]).then(a.cmp(&b)));
    // the side: first a little below the box packing's, then down in steps while the islands fit, and once
    // between the last fit and the first miss
    let floor = ((core_area as f64).sqrt() as i32 - 1).max(0);
    let (mut lo, mut hi) = (floor, side);
    let mut next = (side as f64 * FIRST) as i32;
    let mut step = STEP;
    let mut best: Option<(Vec<(i32, i32, usize)>, i32)> = None;
    let mut work = WORK;
    for _ in 0..STEPS {
        if next <= lo || next >= hi || hi - lo <= (hi / 100).max(1) {
            break;
        }
        match attempt(&feet, &by_area, next, shapes, pad_cells, &mut work) {
            Attempt::Fit(at, used) => {
                hi = used.min(next);
                best = Some((at, used));
                next = hi - ((hi as f64 * step) as i32).max(1);
                step *= 2.0;
                if next <= lo {
                    next = (lo + hi) / 2;
                }
            }
            Attempt::Miss => {
                lo = next;
                next = (lo + hi) / 2;
            }
            Attempt::OutOfWork => break,
        }
    }
    let (at, used) = best?;
    let reached = used as f64 * cell;
    if reached >= extent as f64 {
        return None;
    }
    let mut offsets = vec![Vec2::ZERO; islands.len()];
    let mut turned = vec![0u8; islands.len()];
    for &i in order {
        let (x, y, k) = at[i];
        let f = &feet[i][k];
        offsets[i] =
            (DVec2::new((x + pad_cells) as f64, (y + pad_cells) as f64) * cell + f.shift).as_vec2();
        turned[i] = f.turn;
    }
    Some((offsets, turned, reached as f32))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_triangle_marks_the_cells_it_touches_and_no_others() {
        // the lower-left half of a 4x4-cell square, padded by one cell
        let uv = vec![Vec2::ZERO, Vec2::new(4.0, 0.0), Vec2::new(0.0, 4.0)];
        let cells = Cells::new(&uv, &[[0, 1, 2]], Vec2::splat(4.0), 1.0);
        let f = Footprint::new(&cells, 0, DVec2::ZERO, 1);
        // the core: row j covers cells 0..(4 - j) plus the cell the hypotenuse touches at its corner
        let core: Vec<Row> = f.core[1..6].to_vec();
        assert_eq!(core[0], vec![(1, 5)]);
        assert_eq!(core[1], vec![(1, 4)]);
        assert_eq!(core[3], vec![(1, 2)]);
        assert_eq!(core[4], vec![(1, 1)]);
        assert_eq!((f.w, f.h), (7, 7));
        assert_eq!(f.padded[0], vec![(0, 7)]);
        assert_eq!(f.padded[6], vec![(0, 3)]);
    }

    #[test]
    fn turns_are_rotations_that_keep_the_minimum_corner_at_the_origin() {
        let size = Vec2::new(3.0, 1.0);
        let pts = [Vec2::ZERO, Vec2::new(3.0, 0.0), Vec2::new(0.0, 1.0)];
        for k in 0..4u8 {
            let q: Vec<Vec2> = pts.iter().map(|&p| turn(p, size, k)).collect();
            let area = (q[1] - q[0]).perp_dot(q[2] - q[0]);
            assert!(
                (area - 3.0).abs() < 1e-6,
                "turn {k} changed the orientation"
            );
            let lo = q.iter().fold(Vec2::MAX, |a, &b| a.min(b));
            assert_eq!(lo, Vec2::ZERO);
        }
    }

    #[test]
    fn a_small_island_goes_into_the_bay_of_a_concave_one() {
        // an L of 10x10 with a 6x6 bay, and a 3x3 square: the square fits into the bay
        let l = vec![
            Vec2::new(0.0, 0.0),
            Vec2::new(10.0, 0.0),
            Vec2::new(10.0, 4.0),
            Vec2::new(4.0, 4.0),
            Vec2::new(4.0, 10.0),
            Vec2::new(0.0, 10.0),
        ];
        let lt: Vec<[u32; 3]> = vec![[0, 1, 2], [0, 2, 3], [0, 3, 4], [0, 4, 5]];
        let sq = vec![
            Vec2::ZERO,
            Vec2::new(3.0, 0.0),
            Vec2::new(3.0, 3.0),
            Vec2::new(0.0, 3.0),
        ];
        let st: Vec<[u32; 3]> = vec![[0, 1, 2], [0, 2, 3]];
        let islands = vec![l, sq];
        let tris: Vec<&[[u32; 3]]> = vec![&lt, &st];
        let sizes = vec![Vec2::splat(10.0), Vec2::splat(3.0)];
        // the boxes need a side of 13 plus padding; by shape 10 plus padding is enough
        let (offs, _, reached) =
            place(&islands, &tris, &sizes, &[0, 1], 14.0, 1.0, 140, true).expect("it packs");
        assert!(reached < 11.5, "reached {reached}");
        let (a, b) = (offs[0], offs[1]);
        assert!(
            (b - a).max_element() < 10.0,
            "the square is not in the bay: {a} {b}"
        );
    }
}
