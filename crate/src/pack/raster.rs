//! Placement by shape: every island rasterised conservatively at the texel size, padded, and placed bottom-left
//! into an occupancy grid, so that small islands fill the bays of concave ones and the corners that boxes
//! waste (the skyline of the parent module packs boxes only).
//!
//! The cell is the square the skyline reached divided by the grid's side (up to [`MAX_CELLS`], fewer for few
//! islands); the padding is `padding × side / resolution` cells, rounded up, so a placement that ends smaller
//! than the skyline's square keeps at least the requested padding in texels. A cell is marked when the island
//! touches it (closed cells, grown by 1e-3 cell; triangles are scanned row by row), so islands whose cell
//! sets are `d` empty cells apart are more than `d` cells apart. An island is rasterised once; its quarter
//! turns turn those cells, which cover the turned island with its corner moved by the slack between the
//! cells' box and the island's (the offset returned accounts for it). Then the islands, largest first, each
//! go to their lowest position (then leftmost) over their four quarter turns, in squares a little below the
//! skyline's and then smaller while they fit (at most [`STEPS`] tries and [`WORK`] search steps, a further try
//! only while the earlier ones spent at most [`TRY_WORK`]); the
//! smallest square that held them all is kept. The grid holds the placed islands' padded cells, so a
//! position is tested against an island's own cells (fewer and shorter rows than its padded ones). Searches
//! reuse what earlier ones learned: a shape goes on from
//! where the last search for that shape stopped (the grid only fills up), no search starts below the lowest
//! row where one cell fits, and a smaller square takes the placements of the last square that held
//! everything for as long as they lie inside it (the same positions a search would find there). Islands that
//! fill their boxes are left to the skyline ([`RECTANGLES`]).

use glam::{DVec2, Vec2};

/// The grid's side in cells at most (a texel of `resolution` up to this size, coarser above), raised towards
/// [`MAX_CELLS_WHOLE`] where that makes the padding a whole number of cells. At the default padding (4 texels
/// at 1024) three cells of 768 are exactly the padding, and 768 cells pack the val split within 0.0005 of 1024
/// (a mean of 0.7312 against 0.7317, builds before the boxes' padding fix) in 0.77x the time; a side whose
/// padding is not a whole number of cells wastes the rest (832 and 896 cells pack less than both, and 768 at
/// a padding of 1 texel less than 1024; `dreamuv bench --pack ../shared/datasets/oad --split val --every 4
/// --padding P`).
const MAX_CELLS: usize = 768;

/// The grid's side in cells at most when the padding is not a whole number of cells at [`MAX_CELLS`].
const MAX_CELLS_WHOLE: usize = 1024;

/// The grid's side grows with the square root of the islands' count (few islands are large in cells even
/// on a coarser grid): this many cells per square root of the count, and at least [`MIN_CELLS`].
const CELLS_PER_ISLAND: f64 = 96.0;

/// The grid's side in cells at least (or `resolution` when smaller).
const MIN_CELLS: usize = 384;

/// Islands whose triangles cover this share of their boxes' area are placed by their boxes alone.
const RECTANGLES: f64 = 0.98;

/// The margin by which a cell is grown before it is tested against a triangle, in cells.
const MARGIN: f64 = 1e-3;

/// The work one packing may spend searching (positions and rows tested): past it, the smallest square
/// found so far is kept (or the boxes', when none was), so time stays bounded on meshes with many islands.
const WORK: u64 = 2_000_000;

/// Placements tried per packing, at most.
const STEPS: usize = 3;

/// A further placement is tried only while the tries before it spent at most this much search work (see
/// [`WORK`]): a try is a whole greedy placement, and where it is expensive (many islands) a smaller square
/// gains the pack little. On val (`dreamuv bench --pack ../shared/datasets/oad --split val`, 173 meshes)
/// packing by shape takes 0.75x the time of no bound (1.78-1.90x the boxes' time against 2.43-2.44x, runs
/// of the same build) at a mean pack of 0.7317 against 0.7315; the 10k-vertex temple, whose first try alone
/// spends more than this, packs 0.6593 against 0.6598 in 0.6x the time (`dreamuv bench --pack
/// tests/fixtures/bench`). 40k and 80k packed no tighter in more time (2.89x and 2.90x the boxes' time
/// against 2.63x for 20k, an earlier build).
const TRY_WORK: u64 = 20_000;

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

/// One island at one quarter turn: the cells it touches, row by row (origin at its minimum corner), and the
/// box of its padded footprint (the cells grown by `pad` on every side, so the cells start `pad` cells in).
struct Footprint {
    w: i32,
    h: i32,
    pad: i32,
    cells: Rows,
    /// The padded footprint's cells, in its box, once known (made when the footprint is first placed).
    padded: std::cell::OnceCell<Rows>,
    /// The cells of the padded footprint (the same at every turn).
    area: i64,
    /// The row of the cells holding their longest span, that span's start and length: candidate positions
    /// are where this span lies in a free run of the grid.
    widest: (usize, i32, i32),
    /// Footprints with the same cells share an id (set by [`place`]).
    shape: usize,
    /// The longest span of each row of the cells.
    longest: Vec<i32>,
    turn: u8,
}

/// The x-extent of the triangle `t` within the horizontal band `[y0, y1]`, if they meet.
fn band_extent(t: &[DVec2; 3], y0: f64, y1: f64) -> Option<(f64, f64)> {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for e in 0..3 {
        let (p, q) = (t[e], t[(e + 1) % 3]);
        if (y0..=y1).contains(&p.y) {
            lo = lo.min(p.x);
            hi = hi.max(p.x);
        }
        for y in [y0, y1] {
            if (p.y - y) * (q.y - y) < 0.0 {
                let x = p.x + (y - p.y) * (q.x - p.x) / (q.y - p.y);
                lo = lo.min(x);
                hi = hi.max(x);
            }
        }
    }
    (lo <= hi).then_some((lo, hi))
}

/// The cells an island touches, as spans per row: `w × h` cells, origin at the island's minimum corner.
struct Cells {
    w: i32,
    h: i32,
    rows: Rows,
}

impl Cells {
    /// Rasterise the island `uv` (origin at its minimum corner, extent `size`) with `triangles` at cell size
    /// `cell`: every closed cell, grown by [`MARGIN`], that a triangle meets (row by row: the triangle's
    /// extent within the cell row's band); an island without usable triangles: the cells of its points.
    fn new(uv: &[Vec2], triangles: &[[u32; 3]], size: Vec2, cell: f64) -> Cells {
        let cw = (floor_i(size.x as f64 / cell + MARGIN) + 1).max(1);
        let ch = (floor_i(size.y as f64 / cell + MARGIN) + 1).max(1);
        let at = |p: Vec2| p.as_dvec2() / cell;
        let cells_of = |lo: f64, hi: f64| {
            let i0 = ceil_i(lo - 1.0 - MARGIN).clamp(0, cw - 1);
            let i1 = floor_i(hi + MARGIN).clamp(0, cw - 1);
            (i0, i1 - i0 + 1)
        };
        // the spans of every row, unsorted, tagged with their row
        let mut spans: Vec<(i32, (i32, i32))> = Vec::with_capacity(triangles.len() * 4);
        for tri in triangles {
            let [Some(a), Some(b), Some(c)] = tri.map(|v| uv.get(v as usize).map(|&p| at(p)))
            else {
                continue;
            };
            let t = [a, b, c];
            let ymin = t[0].y.min(t[1].y).min(t[2].y);
            let ymax = t[0].y.max(t[1].y).max(t[2].y);
            let j0 = ceil_i(ymin - 1.0 - MARGIN).clamp(0, ch - 1);
            let j1 = floor_i(ymax + MARGIN).clamp(0, ch - 1);
            for j in j0..=j1 {
                if let Some((lo, hi)) = band_extent(&t, j as f64 - MARGIN, j as f64 + 1.0 + MARGIN)
                {
                    spans.push((j, cells_of(lo, hi)));
                }
            }
        }
        if spans.is_empty() {
            for &p in uv {
                let q = at(p);
                spans.push((floor_i(q.y).clamp(0, ch - 1), cells_of(q.x, q.x)));
            }
        }
        // grouped by row, then each row merged
        let mut by_row = Rows::grouped(&spans, ch as usize);
        let mut rows = Rows::default();
        for j in 0..ch as usize {
            let (a, b) = (by_row.at[j] as usize, by_row.at[j + 1] as usize);
            rows.push_merged(&mut by_row.spans[a..b]);
        }
        Cells { w: cw, h: ch, rows }
    }

    /// Per quarter turn `k`, where the island (extent `size`, rasterised at cell size `cell`) turned by `k`
    /// has its minimum corner within these cells turned by `k`: the turned cells cover the turned island,
    /// moved by the slack between the cells' box and the island's along the axes the turn reverses.
    fn corners(&self, size: DVec2, cell: f64) -> [DVec2; 4] {
        let slack = DVec2::new(self.w as f64, self.h as f64) * cell - size;
        [
            DVec2::ZERO,
            DVec2::new(slack.y, 0.0),
            slack,
            DVec2::new(0.0, slack.x),
        ]
    }
}

/// `x.floor()` as an integer, for values well inside `i32`'s range (saturating outside it), without a libm
/// call.
fn floor_i(x: f64) -> i32 {
    let i = x as i32;
    if (i as f64) > x {
        i.saturating_sub(1)
    } else {
        i
    }
}

/// `x.ceil()` as an integer, as [`floor_i`].
fn ceil_i(x: f64) -> i32 {
    let i = x as i32;
    if (i as f64) < x {
        i.saturating_add(1)
    } else {
        i
    }
}

impl Footprint {
    /// The footprint of `cells` (the island unturned) padded by `pad` cells: a square of `pad` around every
    /// cell, so the padding holds along both axes.
    fn new(cells: &Cells, pad: i32) -> Footprint {
        let padded = dilate(&cells.rows, pad);
        let f = Footprint::of(cells.w, cells.rows.clone(), pad, padded.cells(), 0);
        let _ = f.padded.set(padded);
        f
    }

    /// The footprint of these cells (`cw` wide) padded by `pad`, covering `area` cells padded, the search's
    /// summaries computed.
    fn of(cw: i32, cells: Rows, pad: i32, area: i64, turn: u8) -> Footprint {
        let ch = cells.len();
        let longest: Vec<i32> = (0..ch)
            .map(|r| cells.row(r).iter().map(|s| s.1).max().unwrap_or(0))
            .collect();
        let widest = (0..ch)
            .flat_map(|r| cells.row(r).iter().map(move |&(a, len)| (r, a, len)))
            .max_by_key(|&(r, _, len)| (len, std::cmp::Reverse(r)))
            .unwrap_or((0, 0, 0));
        Footprint {
            w: cw + 2 * pad,
            h: ch as i32 + 2 * pad,
            pad,
            cells,
            padded: std::cell::OnceCell::new(),
            area,
            widest,
            longest,
            shape: 0,
            turn,
        }
    }

    /// This footprint turned by `k` more quarter turns counter-clockwise (its cells turned as [`turn`] turns
    /// points): the padding is a square around every cell, so this is the footprint of the turned cells.
    fn turned(&self, k: u8) -> Footprint {
        let cw = self.w - 2 * self.pad;
        let tw = if k & 1 == 1 {
            self.cells.len() as i32
        } else {
            cw
        };
        Footprint::of(
            tw,
            self.cells.turned(cw, k),
            self.pad,
            self.area,
            (self.turn + k) & 3,
        )
    }

    /// The padded footprint's cells, in its box (the island's own cells start `pad` cells in): made once,
    /// however often the footprint is placed.
    fn padded(&self) -> &Rows {
        self.padded.get_or_init(|| dilate(&self.cells, self.pad))
    }

    /// Cells the island itself touches.
    fn core_area(&self) -> i64 {
        self.cells.cells()
    }
}

/// `cells` grown by a square of `pad` cells around every cell, in a box `2 pad` cells wider and higher (the
/// cells start `pad` cells in).
fn dilate(cells: &Rows, pad: i32) -> Rows {
    let ch = cells.len() as i32;
    if let Some(w) = cells.whole_width() {
        // a whole box grows into the whole larger box
        return Rows::whole(w + 2 * pad, ch + 2 * pad);
    }
    let mut out = Rows::default();
    let mut buf = Row::new();
    for y in 0..ch + 2 * pad {
        // row y holds the grown rows j of the cells with j + pad within pad of y
        buf.clear();
        for j in (y - 2 * pad).max(0)..(y + 1).min(ch) {
            buf.extend(
                cells
                    .row(j as usize)
                    .iter()
                    .map(|&(a, len)| (a, len + 2 * pad)),
            );
        }
        out.push_merged(&mut buf);
    }
    out
}

/// Rows of spans stored flat: row `r` is `spans[at[r]..at[r + 1]]`.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
struct Rows {
    spans: Row,
    at: Vec<u32>,
}

impl Default for Rows {
    fn default() -> Rows {
        Rows {
            spans: Row::new(),
            at: vec![0],
        }
    }
}

impl Rows {
    #[inline]
    fn row(&self, r: usize) -> &[(i32, i32)] {
        &self.spans[self.at[r] as usize..self.at[r + 1] as usize]
    }

    fn len(&self) -> usize {
        self.at.len() - 1
    }

    fn cells(&self) -> i64 {
        self.spans.iter().map(|s| s.1 as i64).sum()
    }

    /// The rows of a whole `w × h` box: one span `(0, w)` each.
    fn whole(w: i32, h: i32) -> Rows {
        Rows {
            spans: vec![(0, w); h.max(0) as usize],
            at: (0..=h.max(0) as u32).collect(),
        }
    }

    /// `Some(w)` when these rows are a whole box `w` cells wide (every row the one span `(0, w)`, `w > 0`).
    fn whole_width(&self) -> Option<i32> {
        let w = self.spans.first()?.1;
        (w > 0 && self.spans.len() == self.len() && self.spans.iter().all(|&s| s == (0, w)))
            .then_some(w)
    }

    fn push_row(&mut self, row: impl IntoIterator<Item = (i32, i32)>) {
        self.spans.extend(row);
        self.at.push(self.spans.len() as u32);
    }

    /// The cells of these rows (`w` cells wide; cell `(i, j)` is column `i` of row `j`) turned by `k` quarter
    /// turns counter-clockwise within their `w × h` box, as [`turn`] turns points: `(i, j)` goes to
    /// `(h - 1 - j, i)` for one turn, `(w - 1 - i, h - 1 - j)` for two, `(j, w - 1 - i)` for three.
    fn turned(&self, w: i32, k: u8) -> Rows {
        let h = self.len() as i32;
        if k & 3 != 0 && self.whole_width() == Some(w) {
            // a whole box (islands that fill theirs: most of them) turns into the whole turned box
            return if k & 1 == 1 {
                Rows::whole(h, w)
            } else {
                Rows::whole(w, h)
            };
        }
        let mut out = Rows::default();
        match k & 3 {
            0 => return self.clone(),
            2 => {
                for j in (0..h as usize).rev() {
                    out.push_row(self.row(j).iter().rev().map(|&(a, len)| (w - a - len, len)));
                }
            }
            k => {
                // column i as a row: the runs of rows j it is marked in, in order of j
                let columns = self.columns(w);
                for r in 0..w.max(0) as usize {
                    let runs = columns.row(if k == 1 { r } else { w as usize - 1 - r });
                    if k == 1 {
                        out.push_row(runs.iter().rev().map(|&(a, len)| (h - a - len, len)));
                    } else {
                        out.push_row(runs.iter().copied());
                    }
                }
            }
        }
        out
    }

    /// The transpose: row `i` of the result holds the runs `(j, len)` of rows in which column `i` is marked.
    /// Rows are swept in order and a column's run opens or closes only where the row's cells differ from the
    /// row below, so the work follows the outline, not the area.
    fn columns(&self, w: i32) -> Rows {
        let h = self.len();
        let mut open = vec![-1i32; w.max(0) as usize];
        let mut runs: Vec<(i32, (i32, i32))> = Vec::new();
        let mut edges: Vec<i32> = Vec::new();
        let empty: &[(i32, i32)] = &[];
        for j in 0..=h {
            let below = if j == 0 { empty } else { self.row(j - 1) };
            let here = if j == h { empty } else { self.row(j) };
            // the boundaries of both rows, merged; a boundary both share cancels
            edges.clear();
            let (mut p, mut q) = (
                below.iter().flat_map(|&(a, len)| [a, a + len]).peekable(),
                here.iter().flat_map(|&(a, len)| [a, a + len]).peekable(),
            );
            loop {
                let e = match (p.peek(), q.peek()) {
                    (Some(&x), Some(&y)) if x <= y => p.next(),
                    (Some(_), None) => p.next(),
                    _ => q.next(),
                };
                let Some(e) = e else { break };
                if edges.last() == Some(&e) {
                    edges.pop();
                } else {
                    edges.push(e);
                }
            }
            for pair in edges.chunks_exact(2) {
                for i in pair[0].max(0)..pair[1].min(w) {
                    let o = &mut open[i as usize];
                    if *o < 0 {
                        *o = j as i32;
                    } else {
                        runs.push((i, (*o, j as i32 - *o)));
                        *o = -1;
                    }
                }
            }
        }
        // grouped by column, each column's runs in the order they closed (which is the order of j)
        Rows::grouped(&runs, w.max(0) as usize)
    }

    /// Spans tagged with their row (in `0..n`) as `n` rows, each in the order given (a counting sort).
    fn grouped(tagged: &[(i32, (i32, i32))], n: usize) -> Rows {
        let mut at = vec![0u32; n + 1];
        for &(r, _) in tagged {
            at[r as usize + 1] += 1;
        }
        for r in 0..n {
            at[r + 1] += at[r];
        }
        let mut spans = vec![(0, 0); tagged.len()];
        let mut fill = at.clone();
        for &(r, span) in tagged {
            spans[fill[r as usize] as usize] = span;
            fill[r as usize] += 1;
        }
        Rows { spans, at }
    }

    /// Push the spans of `buf` (any order, overlapping or adjacent) merged into sorted disjoint ones.
    fn push_merged(&mut self, buf: &mut [(i32, i32)]) {
        crate::sort::sort(buf);
        let start = self.spans.len();
        for &(a, len) in buf.iter() {
            match self.spans[start..].last_mut() {
                Some(last) if a <= last.0 + last.1 => last.1 = last.1.max(a + len - last.0),
                _ => self.spans.push((a, len)),
            }
        }
        self.at.push(self.spans.len() as u32);
    }
}

/// The occupancy grid of one attempt: `side × side` cells, in the coordinates of the footprints' boxes. A cell
/// is taken where it lies within the padding of a placed island's cells, moved `pad` cells down and left (the
/// padded footprints placed, an erosion of the free space), so that testing a position tests the island's own
/// cells only. Per cell the run it starts: `> 0` that many free cells from here on in its row, `<= 0` minus
/// the taken cells from here on. Only the rows that hold a taken cell keep their runs (`dirty`); every cell of
/// another row is free, its runs are not stored.
struct Grid {
    side: i32,
    /// Row `y`'s runs start at `y × stride` (the largest side so far, so a reset writes nothing).
    stride: usize,
    run: Vec<i16>,
    dirty: Vec<bool>,
    /// The longest free run of each row.
    longest: Vec<i32>,
    /// The free runs `(start, len)` of each row.
    free: Vec<Row>,
    /// The work left (see [`WORK`]), for all the tries on this grid together.
    work: std::cell::Cell<u64>,
}

impl Grid {
    fn new() -> Grid {
        Grid {
            side: 0,
            stride: 0,
            run: Vec::new(),
            dirty: Vec::new(),
            longest: Vec::new(),
            free: Vec::new(),
            work: std::cell::Cell::new(WORK),
        }
    }

    /// Empty the grid and make it `side × side` cells (keeping what it allocated before and the work left).
    fn reset(&mut self, side: i32) {
        let n = side as usize;
        self.side = side;
        if n > self.stride {
            self.stride = n;
            self.run = vec![0; n * n];
        }
        self.dirty.clear();
        self.dirty.resize(n, false);
        self.longest.clear();
        self.longest.resize(n, side);
        self.free.resize_with(n, Row::new);
        for row in &mut self.free {
            row.clear();
            row.push((0, side));
        }
    }

    /// Where the footprint fits at `(x, y)`: `Ok`, or `Err(x')`, the first column from which this row of
    /// candidates may fit. The footprint's row `hint` is tested first and then its widest; a row that does
    /// not fit becomes the next `hint` (neighbouring candidates tend to fail on the same row). Every row's
    /// answer is exact, so the order changes the work, not the result.
    fn fits(&self, f: &Footprint, x: i32, y: i32, hint: &mut usize) -> Result<(), i32> {
        debug_assert!(
            x >= 0 && x + f.w <= self.side,
            "a position outside the grid"
        );
        let check = |r: usize| -> Result<(), i32> {
            let yr = (y + r as i32) as usize;
            if !self.dirty[yr] {
                return Ok(()); // every cell free, and the footprint lies inside the grid
            }
            let base = yr * self.stride;
            for &(a, len) in f.cells.row(r) {
                let v = self.run[base + (x + a) as usize] as i32;
                if v < len {
                    return Err(if v <= 0 { x - v } else { x + v + 1 });
                }
            }
            Ok(())
        };
        let first = *hint;
        let mut test = |r: usize| check(r).inspect_err(|_| *hint = r);
        test(first)?;
        if f.widest.0 != first {
            test(f.widest.0)?;
        }
        for r in 0..f.cells.len() {
            if r != f.widest.0 && r != first {
                test(r)?;
            }
        }
        Ok(())
    }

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
        let mut hint = wr;
        // the shortest span any row of the footprint needs: a grid row with no free run that long rules
        // out every position that covers it
        let least = f.longest.iter().copied().min().unwrap_or(0);
        let mut y = from.1 - 1;
        'rows: while y < y_last {
            y += 1;
            let yu = y as usize;
            if self.longest[yu + wr] < wl {
                if self.longest[yu + wr] < least {
                    y += wr as i32;
                }
                continue;
            }
            for (r, &need) in f.longest.iter().enumerate() {
                if self.longest[yu + r] < need {
                    if self.longest[yu + r] < least {
                        y += r as i32;
                    }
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
                    match self.fits(f, x, y, &mut hint) {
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
        let base = y * self.stride;
        if !self.dirty[y] {
            // a free row: the cells right of the new run are free to the row's end (the rest is written below)
            self.dirty[y] = true;
            for (x, v) in self.run[base + e..base + n].iter_mut().enumerate() {
                *v = (n - e - x) as i16;
            }
        }
        let free = &mut self.free[y];
        let k = free.partition_point(|r| r.0 as usize <= s) - 1;
        let (fs, flen) = (free[k].0 as usize, free[k].1 as usize);
        let fe = fs + flen;
        debug_assert!(fs <= s && e <= fe, "occupying cells that are not free");
        let run = &mut self.run[base..base + n];
        let mut next = if e < n && run[e] <= 0 { run[e] } else { 0 };
        for x in (s..e).rev() {
            next -= 1;
            run[x] = next;
        }
        if fs < s {
            for (x, v) in run[fs..s].iter_mut().enumerate() {
                *v = (s - fs - x) as i16;
            }
        } else {
            // the occupied run ending at s - 1 (from the end of the free run before, or the row's start)
            // now goes on to e
            let a = k
                .checked_sub(1)
                .map_or(0, |j| (free[j].0 + free[j].1) as usize);
            let at_s = run[s];
            for (x, v) in run[a..s].iter_mut().enumerate() {
                *v = at_s - (s - a - x) as i16;
            }
        }
        let parts = [(fs, s), (e, fe)].map(|(a, b)| (a < b).then_some((a as i32, (b - a) as i32)));
        free.splice(k..=k, parts.into_iter().flatten());
        self.longest[y] = free.iter().map(|r| r.1).max().unwrap_or(0);
    }

    /// Take the cells of `[s, e)` in row `y` that are still free.
    fn take(&mut self, y: usize, s: usize, e: usize) {
        loop {
            let free = &self.free[y];
            let k = free.partition_point(|r| (r.0 + r.1) as usize <= s);
            let Some(&(fs, flen)) = free.get(k) else {
                break;
            };
            let (fs, fe) = (fs as usize, (fs + flen) as usize);
            if fs >= e {
                break;
            }
            self.occupy(y, s.max(fs), e.min(fe));
        }
    }

    /// Place the footprint `f` with its box's minimum corner at `(x, y)`: take its padded cells moved `pad`
    /// cells down and left (clipped to the grid), so that a later footprint fits where its own cells meet no
    /// taken cell, which is where its padded cells meet no island's cells.
    fn place(&mut self, f: &Footprint, x: i32, y: i32) {
        let padded = f.padded();
        for r in 0..padded.len() {
            let gy = y - f.pad + r as i32;
            if gy < 0 {
                continue;
            }
            for &(a, len) in padded.row(r) {
                let s = (x - f.pad + a).max(0);
                let e = x - f.pad + a + len;
                if s < e {
                    self.take(gy as usize, s as usize, e as usize);
                }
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

/// Place every footprint set (one per island, its quarter turns) in `order` into a `side`-cell square on
/// `grid` (reset here); `square` is the footprint of one cell. `larger` is the placement of an
/// attempt that held every island in a larger square: its islands are taken as they were, in order, for as
/// long as each lies inside this square, since with the same islands before it an island's lowest position
/// over its turns is the same in any square that holds it (a smaller square only removes positions).
fn attempt(
    grid: &mut Grid,
    feet: &[Vec<Footprint>],
    order: &[usize],
    side: i32,
    shapes: usize,
    square: &Footprint,
    larger: Option<&[(i32, i32, usize)]>,
) -> Attempt {
    #[cfg(test)]
    tests::TRIES.with(|t| t.set(t.get() + 1));
    grid.reset(side);
    let mut at = vec![(0, 0, 0); feet.len()];
    let mut used = 0;
    let mut taken = 0;
    if let Some(larger) = larger {
        for &i in order {
            let (x, y, k) = larger[i];
            let f = &feet[i][k];
            if x + f.w > side || y + f.h > side {
                break;
            }
            grid.place(f, x, y);
            at[i] = (x, y, k);
            used = used.max(y + f.h).max(x + f.w);
            taken += 1;
        }
    }
    // per shape, the first position not yet known not to fit: the grid only fills up, so a search for a
    // shape goes on from where the last one for that shape stopped
    let mut from = vec![(0i32, 0i32); shapes];
    // every footprint holds a cell in its lowest row, inside the columns one cell's footprint may take, so
    // no footprint fits lower than the lowest row in which that one cell fits
    let mut floor = (0, 0);
    for &i in &order[taken..] {
        floor = match grid.lowest(square, side, floor) {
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
    // islands that fill their boxes (rectangles) gain nothing from their shapes
    let (mut area, mut boxes) = (0.0f64, 0.0f64);
    for &i in order {
        boxes += sizes[i].x as f64 * sizes[i].y as f64;
        for t in triangles[i] {
            if t.iter().all(|&v| (v as usize) < islands[i].len()) {
                area += crate::signed_area_2d(&islands[i], t).abs();
            }
        }
    }
    if area >= RECTANGLES * boxes {
        return None;
    }
    // the padding in cells of a grid `side` cells wide, rounded up
    let (pad, res) = (pad.max(0.0) as f64, resolution.max(16) as f64);
    let pad_cells_at = |side: f64| (pad * side / res - 1e-9).ceil();
    let cap = match pad_cells_at(MAX_CELLS as f64) {
        whole if pad > 0.0 && whole >= 1.0 => (whole * res / pad).min(MAX_CELLS_WHOLE as f64),
        _ => MAX_CELLS as f64,
    };
    let side = (CELLS_PER_ISLAND * (order.len() as f64).sqrt())
        .max(MIN_CELLS as f64)
        .min(cap.min(resolution.clamp(16, MAX_CELLS_WHOLE as u32) as f64)) as i32;
    let cell = extent as f64 / side as f64;
    let pad_cells = pad_cells_at(side as f64) as i32;
    let mut feet: Vec<Vec<Footprint>> = (0..islands.len()).map(|_| Vec::new()).collect();
    // per island and turn, where the turned island's minimum corner lies in its turned cells (island units)
    let mut shift = vec![[DVec2::ZERO; 4]; islands.len()];
    let mut core_area = 0i64;
    for &i in order {
        // rasterised once; the turns turn the cells
        let cells = Cells::new(&islands[i], triangles[i], sizes[i], cell);
        shift[i] = cells.corners(sizes[i].as_dvec2(), cell);
        let base = Footprint::new(&cells, pad_cells);
        feet[i] = if rotate {
            let (one, two) = (base.turned(1), base.turned(2));
            let three = one.turned(2);
            vec![base, one, two, three]
        } else {
            vec![base]
        };
        core_area += feet[i][0].core_area();
    }
    // shape ids: footprints with the same cells share one
    let mut ids: rustc_hash::FxHashMap<(i32, &Rows), usize> = Default::default();
    let shape_of: Vec<Vec<usize>> = feet
        .iter()
        .map(|fs| {
            fs.iter()
                .map(|f| {
                    let next = ids.len();
                    *ids.entry((f.w, &f.cells)).or_insert(next)
                })
                .collect()
        })
        .collect();
    let shapes = ids.len();
    for (fs, ids) in feet.iter_mut().zip(shape_of) {
        for (f, id) in fs.iter_mut().zip(ids) {
            f.shape = id;
        }
    }
    // largest footprint first (ties by index)
    let mut by_area: Vec<usize> = order.to_vec();
    let areas: Vec<i64> = (0..islands.len())
        .map(|i| feet[i].first().map_or(0, |f| f.area))
        .collect();
    crate::sort::sort_by(&mut by_area, |&a, &b| {
        areas[b].cmp(&areas[a]).then(a.cmp(&b))
    });
    // the side: first a little below the box packing's, then down in steps while the islands fit, and once
    // between the last fit and the first miss
    let floor = ((core_area as f64).sqrt() as i32 - 1).max(0);
    let (mut lo, mut hi) = (floor, side);
    let mut next = (side as f64 * FIRST) as i32;
    let mut step = STEP;
    let mut best: Option<(Vec<(i32, i32, usize)>, i32)> = None;
    let mut grid = Grid::new();
    let square = Footprint::new(
        &Cells {
            w: 1,
            h: 1,
            rows: Rows {
                spans: vec![(0, 1)],
                at: vec![0, 1],
            },
        },
        pad_cells,
    );
    for _ in 0..STEPS {
        if next <= lo || next >= hi || hi - lo <= (hi / 100).max(1) {
            break;
        }
        if best.is_some() && WORK - grid.work.get() > TRY_WORK {
            break;
        }
        let larger = best.as_ref().map(|b| b.0.as_slice());
        match attempt(&mut grid, &feet, &by_area, next, shapes, &square, larger) {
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
        offsets[i] = (DVec2::new((x + pad_cells) as f64, (y + pad_cells) as f64) * cell
            + shift[i][f.turn as usize])
            .as_vec2();
        turned[i] = f.turn;
    }
    Some((offsets, turned, reached as f32))
}

#[cfg(test)]
mod tests {
    use super::*;

    thread_local! {
        /// The placements [`attempt`] made on this thread.
        pub(super) static TRIES: std::cell::Cell<usize> = const { std::cell::Cell::new(0) };
    }

    /// Islands' UVs, their triangles and their sizes.
    type Islands = (Vec<Vec<Vec2>>, Vec<Vec<[u32; 3]>>, Vec<Vec2>);

    /// `n` L-shaped islands of sizes 3..=12 units (a third of each box cut out) and their triangles.
    fn ells(n: usize) -> Islands {
        let mut rng = crate::learned::Rng::new(7);
        let (mut islands, mut tris, mut sizes) = (Vec::new(), Vec::new(), Vec::new());
        for _ in 0..n {
            let (w, h) = (
                3.0 + (rng.next_u64() % 10) as f32,
                3.0 + (rng.next_u64() % 10) as f32,
            );
            let (a, b) = (w / 3.0, h / 3.0);
            islands.push(vec![
                Vec2::ZERO,
                Vec2::new(w, 0.0),
                Vec2::new(w, b),
                Vec2::new(a, b),
                Vec2::new(a, h),
                Vec2::new(0.0, h),
            ]);
            tris.push(vec![[0, 1, 2], [0, 2, 3], [0, 3, 4], [0, 4, 5]]);
            sizes.push(Vec2::new(w, h));
        }
        (islands, tris, sizes)
    }

    /// The placements one packing of `n` L-shapes tried (the box packing's side estimated from their area).
    fn tries_for(n: usize) -> usize {
        let (islands, tris, sizes) = ells(n);
        let tri_refs: Vec<&[[u32; 3]]> = tris.iter().map(Vec::as_slice).collect();
        let order: Vec<usize> = (0..n).collect();
        let area: f32 = sizes.iter().map(|s| s.x * s.y).sum();
        TRIES.with(|t| t.set(0));
        place(
            &islands,
            &tri_refs,
            &sizes,
            &order,
            1.3 * area.sqrt(),
            4.0,
            1024,
            true,
        );
        TRIES.with(|t| t.get())
    }

    #[test]
    fn a_smaller_square_is_tried_only_while_the_tries_before_were_cheap() {
        // a few islands: several squares are tried; many: the first try spends more than TRY_WORK, and it is
        // the only one
        assert!(tries_for(30) >= 2, "{} tries for 30 islands", tries_for(30));
        assert_eq!(tries_for(1500), 1);
    }

    #[test]
    fn a_triangle_marks_the_cells_it_touches_and_no_others() {
        // the lower-left half of a 4x4-cell square, padded by one cell
        let uv = vec![Vec2::ZERO, Vec2::new(4.0, 0.0), Vec2::new(0.0, 4.0)];
        let cells = Cells::new(&uv, &[[0, 1, 2]], Vec2::splat(4.0), 1.0);
        let f = Footprint::new(&cells, 1);
        // the cells: row j covers cells 0..(4 - j) plus the cell the hypotenuse touches at its corner
        let core: Vec<Row> = (0..5).map(|r| f.cells.row(r).to_vec()).collect();
        assert_eq!(core[0], vec![(0, 5)]);
        assert_eq!(core[1], vec![(0, 4)]);
        assert_eq!(core[3], vec![(0, 2)]);
        assert_eq!(core[4], vec![(0, 1)]);
        assert_eq!((f.w, f.h), (7, 7));
        let padded = f.padded();
        assert_eq!(padded.row(0), &[(0, 7)]);
        assert_eq!(padded.row(6), &[(0, 3)]);
        assert_eq!(f.area, padded.cells());
    }

    /// The rows of a `w × h` bitmap (`bits[j][i]`: cell `i` of row `j`).
    fn rows_of(bits: &[Vec<bool>]) -> Rows {
        let mut rows = Rows::default();
        for row in bits {
            let mut spans: Row = Vec::new();
            for (i, _) in row.iter().enumerate().filter(|(_, &b)| b) {
                spans.push((i as i32, 1));
            }
            rows.push_merged(&mut spans);
        }
        rows
    }

    #[test]
    fn padded_cells_are_the_bitmap_grown_by_a_square_around_every_cell() {
        let mut rng = crate::learned::Rng::new(3);
        let mut next = move || rng.next_u64();
        for case in 0..60 {
            let (w, h, pad) = (
                1 + (next() % 8) as usize,
                1 + (next() % 6) as usize,
                (next() % 3) as usize,
            );
            let density = next() % 5; // 4: a whole box
            let bits: Vec<Vec<bool>> = (0..h)
                .map(|_| (0..w).map(|_| next() % 4 < density).collect())
                .collect();
            let mut want = vec![vec![false; w + 2 * pad]; h + 2 * pad];
            for (j, row) in bits.iter().enumerate() {
                for (i, _) in row.iter().enumerate().filter(|(_, &b)| b) {
                    for y in j..=j + 2 * pad {
                        for x in i..=i + 2 * pad {
                            want[y][x] = true;
                        }
                    }
                }
            }
            assert_eq!(
                dilate(&rows_of(&bits), pad as i32),
                rows_of(&want),
                "case {case}, pad {pad}: {bits:?}"
            );
        }
    }

    #[test]
    fn turned_cells_are_the_bitmap_turned_as_points_turn() {
        let mut rng = crate::learned::Rng::new(1);
        let mut next = move || rng.next_u64();
        for case in 0..40 {
            let (w, h) = (1 + (next() % 9) as usize, 1 + (next() % 7) as usize);
            let density = next() % 5; // 4: every cell (a whole box)
            let bits: Vec<Vec<bool>> = (0..h)
                .map(|_| (0..w).map(|_| next() % 4 < density).collect())
                .collect();
            let rows = rows_of(&bits);
            for k in 1..4u8 {
                // the centre of cell (i, j) turned as a point of the w x h box lands in its new cell
                let (tw, th) = if k & 1 == 1 { (h, w) } else { (w, h) };
                let mut want = vec![vec![false; tw]; th];
                for (j, row) in bits.iter().enumerate() {
                    for (i, _) in row.iter().enumerate().filter(|(_, &b)| b) {
                        let c = Vec2::new(i as f32 + 0.5, j as f32 + 0.5);
                        let t = turn(c, Vec2::new(w as f32, h as f32), k);
                        want[t.y as usize][t.x as usize] = true;
                    }
                }
                assert_eq!(
                    rows.turned(w as i32, k),
                    rows_of(&want),
                    "case {case}, turn {k}: {bits:?}"
                );
            }
        }
    }

    #[test]
    fn a_turned_footprint_covers_the_turned_island_at_its_shift() {
        // a thin slanted triangle in a 5.3 x 2.6-cell box: the box is not a whole number of cells
        let size = Vec2::new(5.3, 2.6);
        let uv = vec![Vec2::ZERO, Vec2::new(5.3, 1.9), Vec2::new(0.4, 2.6)];
        let cells = Cells::new(&uv, &[[0, 1, 2]], size, 1.0);
        let shifts = cells.corners(size.as_dvec2(), 1.0).map(|c| c.as_vec2());
        let base = Footprint::new(&cells, 0);
        for k in 0..4u8 {
            let f = base.turned(k);
            // points of the turned triangle, placed at the shift, lie in marked cells
            for a in 0..=20 {
                for b in 0..=(20 - a) {
                    let (s, t) = (a as f32 / 20.0, b as f32 / 20.0);
                    let p = uv[0] + (uv[1] - uv[0]) * s + (uv[2] - uv[0]) * t;
                    let q = turn(p, size, k) + shifts[k as usize];
                    let (i, j) = (
                        q.x.min(f.w as f32 - 1e-3) as i32,
                        q.y.min(f.h as f32 - 1e-3) as i32,
                    );
                    let row = f.cells.row(j as usize);
                    assert!(
                        row.iter().any(|&(x, len)| (x..x + len).contains(&i)),
                        "turn {k}: point {q} in cell ({i}, {j}) not marked: {row:?}"
                    );
                }
            }
        }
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
