//! The sparse linear solvers of the classical flatteners, written for the sizes and shapes of UV problems
//! (a chart's Laplacian-like system, a few hundred to a few hundred thousand unknowns, one to three
//! right-hand sides): assemble from triplets (duplicates are summed), order, factor, solve, and turn every
//! failure into [`Error::Solver`].
//!
//! - [`solve`]: real systems, sparse Cholesky (SPD, written `L D Lᵀ` with no square roots) or sparse LU
//!   with partial pivoting (general).
//! - [`solve_hermitian`]: complex Hermitian positive definite systems (LSCM in complex form), `L D Lᴴ`.
//! - [`solve_preconditioned`]: a non-symmetric system close to a symmetric one (mean-value Laplacians):
//!   BiCGSTAB preconditioned by the Cholesky factor of the symmetric one, with sparse LU as the fallback.
//!
//! The fill-reducing order is faer's approximate minimum degree (AMD, of `A + Aᵀ`); the factorizations are
//! simplicial: the up-looking `L D Lᴴ` of Davis's LDL and the left-looking LU of Gilbert and Peierls, each a
//! loop over sparse triangular solves. On these systems a supernodal factorization gains little (their
//! dense fronts are small), and the solvers stay a few kilobytes of the browser engine.

use std::ops::{Add, AddAssign, Mul, Neg, Sub, SubAssign};

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::sparse::linalg::amd;
use faer::sparse::SymbolicSparseColMatRef;

use crate::{Error, Result};

/// One entry `(row, col, val)` of a matrix being assembled; entries at the same place are summed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Triplet<T> {
    pub row: u32,
    pub col: u32,
    pub val: T,
}

impl<T> Triplet<T> {
    pub(crate) fn new(row: u32, col: u32, val: T) -> Self {
        Triplet { row, col, val }
    }
}

/// A complex number, as LSCM's complex unknowns need it.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub(crate) struct C64 {
    pub re: f64,
    pub im: f64,
}

impl C64 {
    pub(crate) const fn new(re: f64, im: f64) -> Self {
        C64 { re, im }
    }
    pub(crate) fn conj(self) -> Self {
        C64::new(self.re, -self.im)
    }
}

impl Add for C64 {
    type Output = C64;
    fn add(self, o: C64) -> C64 {
        C64::new(self.re + o.re, self.im + o.im)
    }
}
impl Sub for C64 {
    type Output = C64;
    fn sub(self, o: C64) -> C64 {
        C64::new(self.re - o.re, self.im - o.im)
    }
}
impl Mul for C64 {
    type Output = C64;
    fn mul(self, o: C64) -> C64 {
        C64::new(
            self.re * o.re - self.im * o.im,
            self.re * o.im + self.im * o.re,
        )
    }
}
impl Neg for C64 {
    type Output = C64;
    fn neg(self) -> C64 {
        C64::new(-self.re, -self.im)
    }
}
impl AddAssign for C64 {
    fn add_assign(&mut self, o: C64) {
        *self = *self + o;
    }
}
impl SubAssign for C64 {
    fn sub_assign(&mut self, o: C64) {
        *self = *self - o;
    }
}

/// What the factorizations need of a value: field arithmetic, the conjugate (the identity for reals), the
/// real part and the squared modulus.
pub(crate) trait Scalar:
    Copy
    + Default
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + AddAssign
    + SubAssign
{
    fn conj(self) -> Self;
    fn re(self) -> f64;
    fn abs2(self) -> f64;
    fn scale(self, s: f64) -> Self;
    fn is_finite(self) -> bool;
}

impl Scalar for f64 {
    fn conj(self) -> f64 {
        self
    }
    fn re(self) -> f64 {
        self
    }
    fn abs2(self) -> f64 {
        self * self
    }
    fn scale(self, s: f64) -> f64 {
        self * s
    }
    fn is_finite(self) -> bool {
        f64::is_finite(self)
    }
}

impl Scalar for C64 {
    fn conj(self) -> C64 {
        C64::conj(self)
    }
    fn re(self) -> f64 {
        self.re
    }
    fn abs2(self) -> f64 {
        self.re * self.re + self.im * self.im
    }
    fn scale(self, s: f64) -> C64 {
        C64::new(self.re * s, self.im * s)
    }
    fn is_finite(self) -> bool {
        self.re.is_finite() && self.im.is_finite()
    }
}

/// Marks "none" in the index arrays below.
const NONE: u32 = u32::MAX;

/// The error of an entry `(i, j)` given for an `n x n` matrix it does not fit.
fn outside(i: usize, j: usize, n: usize) -> Error {
    Error::Solver(format!("assembly: entry ({i}, {j}) outside {n} x {n}"))
}

/// Compressed sparse columns: the rows of column `j` are `idx[ptr[j]..ptr[j + 1]]`, ascending, each once.
struct Csc<T> {
    ptr: Vec<usize>,
    idx: Vec<u32>,
    val: Vec<T>,
}

impl<T: Scalar> Csc<T> {
    /// The `n x n` matrix of the entries of `t` that `keep` accepts, duplicates summed.
    fn assemble(n: usize, t: &[Triplet<T>], keep: impl Fn(&Triplet<T>) -> bool) -> Result<Csc<T>> {
        let mut count = vec![0usize; n + 1];
        for e in t.iter().filter(|e| keep(e)) {
            let (i, j) = (e.row as usize, e.col as usize);
            if i >= n || j >= n {
                return Err(outside(i, j, n));
            }
            count[j + 1] += 1;
        }
        for j in 0..n {
            count[j + 1] += count[j];
        }
        let mut fill = count.clone();
        let mut pairs = vec![(0u32, T::default()); count[n]];
        for e in t.iter().filter(|e| keep(e)) {
            let slot = &mut fill[e.col as usize];
            pairs[*slot] = (e.row, e.val);
            *slot += 1;
        }
        let mut out = Csc {
            ptr: Vec::with_capacity(n + 1),
            idx: Vec::with_capacity(pairs.len()),
            val: Vec::with_capacity(pairs.len()),
        };
        out.ptr.push(0);
        for j in 0..n {
            let column = &mut pairs[count[j]..count[j + 1]];
            crate::sort::sort_by_key(column, |p| p.0);
            for &(i, v) in column.iter() {
                if out.idx.len() > out.ptr[j] && out.idx.last() == Some(&i) {
                    *out.val.last_mut().expect("an entry was pushed") += v;
                } else {
                    out.idx.push(i);
                    out.val.push(v);
                }
            }
            out.ptr.push(out.idx.len());
        }
        Ok(out)
    }

    fn column(&self, j: usize) -> std::ops::Range<usize> {
        self.ptr[j]..self.ptr[j + 1]
    }
}

/// Systems with at most this many unknowns keep their own order: on them the fill a minimum-degree order
/// saves costs less than computing it (most charts of a game mesh are that small).
const ORDER_MIN: usize = 32;

/// A fill-reducing order of the pattern of `A + Aᵀ` (either triangle of a symmetric matrix will do):
/// `perm[new] = old` and `inverse[old] = new`.
fn order<T>(n: usize, a: &Csc<T>) -> Result<(Vec<u32>, Vec<u32>)> {
    if n <= ORDER_MIN {
        let identity: Vec<u32> = (0..n as u32).collect();
        return Ok((identity.clone(), identity));
    }
    let fail = |what: String| Error::Solver(format!("fill-reducing order: {what}"));
    let ptr: Vec<u32> = a
        .ptr
        .iter()
        .map(|&p| u32::try_from(p).map_err(|_| fail("too many entries".into())))
        .collect::<Result<_>>()?;
    let pattern = SymbolicSparseColMatRef::new_checked(n, n, &ptr, None, &a.idx);
    let mut perm = vec![0u32; n];
    let mut inverse = vec![0u32; n];
    let mut buffer = MemBuffer::try_new(amd::order_scratch::<u32>(n, a.idx.len()))
        .map_err(|e| fail(format!("{e:?}")))?;
    amd::order(
        &mut perm,
        &mut inverse,
        pattern,
        amd::Control::default(),
        MemStack::new(&mut buffer),
    )
    .map_err(|e| fail(format!("{e:?}")))?;
    Ok((perm, inverse))
}

/// Systems with at most this many unknowns are factored dense: on them the sparse factorization's
/// bookkeeping (elimination tree, patterns, a dozen allocations) costs more than the arithmetic it saves
/// (the charts of a game mesh mostly have a few dozen unknowns).
const DENSE_MAX: usize = 48;

/// `P A Pᵀ = L D Lᴴ` of a Hermitian positive definite `A`: `L` unit lower triangular (its diagonal left
/// out), `D` real and positive.
struct Ldl<T> {
    l: Lower<T>,
    d: Vec<f64>,
}

/// The strictly lower part of `L`, and the order `P`.
enum Lower<T> {
    /// By columns in the fill-reducing order `perm` (`perm[new] = old`): the sparse factorization.
    Sparse { l: Csc<T>, perm: Vec<u32> },
    /// Row-major `n x n`, `L[i][j]` at `i * n + j` for `j < i` (the others unused), in the matrix's own
    /// order.
    Dense(Vec<T>),
}

impl<T: Scalar> Ldl<T> {
    /// Factor the matrix whose lower triangle (the entries with `row >= col`; the others are ignored) is
    /// `t`. Fails when a pivot is not positive (the matrix is not positive definite, or holds NaN).
    // one copy per scalar type, however many solves call it
    #[inline(never)]
    fn factor(n: usize, t: &[Triplet<T>]) -> Result<Ldl<T>> {
        if n <= DENSE_MAX {
            Self::factor_dense(n, t)
        } else {
            Self::factor_sparse(n, t)
        }
    }

    /// [`Ldl::factor`] in a fill-reducing order, sparse.
    fn factor_sparse(n: usize, t: &[Triplet<T>]) -> Result<Ldl<T>> {
        let lower = Csc::assemble(n, t, |e| e.row >= e.col)?;
        let (perm, inverse) = order(n, &lower)?;
        // Row k of the permuted lower triangle, (column, value) with column <= k, in `rows`.
        let mut start = vec![0usize; n + 1];
        let place = |i: usize, j: usize| {
            let (pi, pj) = (inverse[i] as usize, inverse[j] as usize);
            if pi >= pj {
                (pi, pj, false)
            } else {
                (pj, pi, true)
            }
        };
        for j in 0..n {
            for p in lower.column(j) {
                start[place(lower.idx[p] as usize, j).0 + 1] += 1;
            }
        }
        for k in 0..n {
            start[k + 1] += start[k];
        }
        let mut fill = start.clone();
        let mut rows = vec![(0u32, T::default()); start[n]];
        for j in 0..n {
            for p in lower.column(j) {
                let (r, c, mirrored) = place(lower.idx[p] as usize, j);
                let v = lower.val[p];
                rows[fill[r]] = (c as u32, if mirrored { v.conj() } else { v });
                fill[r] += 1;
            }
        }
        // The elimination tree and the number of entries in each column of L.
        let mut parent = vec![NONE; n];
        let mut flag = vec![NONE; n];
        let mut count = vec![0usize; n + 1];
        for k in 0..n {
            flag[k] = k as u32;
            for &(c, _) in &rows[start[k]..start[k + 1]] {
                let mut i = c as usize;
                while flag[i] != k as u32 {
                    if parent[i] == NONE {
                        parent[i] = k as u32;
                    }
                    count[i + 1] += 1;
                    flag[i] = k as u32;
                    i = parent[i] as usize;
                }
            }
        }
        for j in 0..n {
            count[j + 1] += count[j];
        }
        // Row by row: row k of L solves the transposed-conjugate triangular system of rows 0..k.
        let nnz = count[n];
        let mut l = Csc {
            ptr: count,
            idx: vec![0u32; nnz],
            val: vec![T::default(); nnz],
        };
        let mut next = l.ptr[..n].to_vec();
        let mut d = vec![0.0f64; n];
        let mut y = vec![T::default(); n];
        let mut pattern = vec![0u32; n];
        flag.fill(NONE);
        for k in 0..n {
            flag[k] = k as u32;
            let mut top = n;
            let mut dk = 0.0;
            for &(c, v) in &rows[start[k]..start[k + 1]] {
                let mut i = c as usize;
                if i == k {
                    dk += v.re();
                    continue;
                }
                y[i] += v;
                let mut len = 0;
                while flag[i] != k as u32 {
                    pattern[len] = i as u32;
                    len += 1;
                    flag[i] = k as u32;
                    i = parent[i] as usize;
                }
                while len > 0 {
                    top -= 1;
                    len -= 1;
                    pattern[top] = pattern[len];
                }
            }
            for &i in &pattern[top..n] {
                let i = i as usize;
                let yi = std::mem::take(&mut y[i]);
                for p in l.ptr[i]..next[i] {
                    y[l.idx[p] as usize] -= l.val[p].conj() * yi;
                }
                l.idx[next[i]] = k as u32;
                l.val[next[i]] = yi.scale(1.0 / d[i]);
                next[i] += 1;
                dk -= yi.abs2() / d[i];
            }
            if !(dk > 0.0 && dk.is_finite()) {
                return Err(Error::Solver(format!(
                    "sparse Cholesky: the matrix is not positive definite (pivot {k} of {n} is {dk})"
                )));
            }
            d[k] = dk;
        }
        Ok(Ldl {
            l: Lower::Sparse { l, perm },
            d,
        })
    }

    /// [`Ldl::factor`] of a small matrix, dense and in its own order: row `i` of `L` from
    /// `A_ij = sum_k L_ik d_k conj(L_jk)`, the products `L_ik d_k` kept beside the row.
    fn factor_dense(n: usize, t: &[Triplet<T>]) -> Result<Ldl<T>> {
        let mut a = vec![T::default(); n * n];
        for e in t.iter().filter(|e| e.row >= e.col) {
            let (i, j) = (e.row as usize, e.col as usize);
            if i >= n {
                return Err(outside(i, j, n));
            }
            a[i * n + j] += e.val;
        }
        let mut d = vec![0.0f64; n];
        let mut ld = vec![T::default(); n];
        for i in 0..n {
            for j in 0..i {
                let mut s = a[i * n + j];
                for (&t, &lj) in ld[..j].iter().zip(&a[j * n..j * n + j]) {
                    s -= t * lj.conj();
                }
                ld[j] = s;
                a[i * n + j] = s.scale(1.0 / d[j]);
            }
            let mut di = a[i * n + i].re();
            for (&t, &l) in ld[..i].iter().zip(&a[i * n..i * n + i]) {
                di -= (t * l.conj()).re();
            }
            if !(di > 0.0 && di.is_finite()) {
                return Err(Error::Solver(format!(
                    "dense Cholesky: the matrix is not positive definite (pivot {i} of {n} is {di})"
                )));
            }
            d[i] = di;
        }
        Ok(Ldl {
            l: Lower::Dense(a),
            d,
        })
    }

    /// `b <- A⁻¹ b`.
    fn solve_in_place(&self, b: &mut [T]) {
        let n = self.d.len();
        let (l, perm) = match &self.l {
            Lower::Sparse { l, perm } => (l, perm),
            Lower::Dense(a) => {
                // L y = b, D, Lᴴ x = z, in place
                for i in 0..n {
                    let mut s = b[i];
                    for (&lik, &bk) in a[i * n..i * n + i].iter().zip(&b[..i]) {
                        s -= lik * bk;
                    }
                    b[i] = s;
                }
                for (bi, di) in b.iter_mut().zip(&self.d) {
                    *bi = bi.scale(1.0 / di);
                }
                for i in (0..n).rev() {
                    let xi = b[i];
                    for k in 0..i {
                        b[k] -= a[i * n + k].conj() * xi;
                    }
                }
                return;
            }
        };
        let mut x: Vec<T> = perm.iter().map(|&i| b[i as usize]).collect();
        for j in 0..n {
            let xj = x[j];
            for p in l.column(j) {
                x[l.idx[p] as usize] -= l.val[p] * xj;
            }
        }
        for (xj, dj) in x.iter_mut().zip(&self.d) {
            *xj = xj.scale(1.0 / dj);
        }
        for j in (0..n).rev() {
            let mut xj = x[j];
            for p in l.column(j) {
                xj -= l.val[p].conj() * x[l.idx[p] as usize];
            }
            x[j] = xj;
        }
        for (k, &i) in perm.iter().enumerate() {
            b[i as usize] = x[k];
        }
    }
}

/// `P A Q = L U` of a general square `A`, partial pivoting: `L` unit lower (diagonal left out) and `U`
/// upper (its diagonal in `diag`), both by columns with rows in pivot order.
struct Lu {
    /// `q[k]`: the column of `A` eliminated k-th
    q: Vec<u32>,
    /// `pivot[i]`: the step at which row `i` of `A` was the pivot
    pivot: Vec<u32>,
    l: Csc<f64>,
    u: Csc<f64>,
    diag: Vec<f64>,
}

impl Lu {
    /// Of the `n x n` matrix of `t`. Columns in the minimum-degree order of `A + Aᵀ`; in each, the diagonal
    /// is the pivot unless another candidate is ten times larger (which keeps the order's sparsity on the
    /// nearly symmetric systems solved here). Fails when a column has no nonzero candidate (singular).
    // one copy, however many solves call it
    #[inline(never)]
    fn factor(n: usize, t: &[Triplet<f64>]) -> Result<Lu> {
        let a = Csc::assemble(n, t, |_| true)?;
        let (q, _) = order(n, &a)?;
        let mut pivot = vec![NONE; n];
        let empty = || Csc {
            ptr: vec![0usize],
            idx: Vec::new(),
            val: Vec::new(),
        };
        let (mut l, mut u) = (empty(), empty());
        let mut diag = vec![0.0f64; n];
        let mut x = vec![0.0f64; n];
        let mut mark = vec![usize::MAX; n];
        let mut stack: Vec<(u32, usize)> = Vec::new();
        let mut post: Vec<u32> = Vec::new();
        for (k, &col) in q.iter().enumerate() {
            let col = col as usize;
            // The rows reached from this column through L's columns, depth first (post order).
            post.clear();
            let children = |l: &Csc<f64>, pivot: &[u32], i: u32| match pivot[i as usize] {
                NONE => 0..0,
                j => l.column(j as usize),
            };
            for p in a.column(col) {
                let s = a.idx[p];
                if mark[s as usize] == k {
                    continue;
                }
                mark[s as usize] = k;
                stack.push((s, children(&l, &pivot, s).start));
                while let Some(top) = stack.last_mut() {
                    let (node, at) = *top;
                    if at < children(&l, &pivot, node).end {
                        top.1 += 1;
                        let child = l.idx[at];
                        if mark[child as usize] != k {
                            mark[child as usize] = k;
                            stack.push((child, children(&l, &pivot, child).start));
                        }
                    } else {
                        stack.pop();
                        post.push(node);
                    }
                }
            }
            // x = L⁻¹ A[:, col] on those rows, in topological order.
            for p in a.column(col) {
                x[a.idx[p] as usize] = a.val[p];
            }
            for &i in post.iter().rev() {
                let j = pivot[i as usize];
                if j != NONE {
                    let xi = x[i as usize];
                    for p in l.column(j as usize) {
                        x[l.idx[p] as usize] -= l.val[p] * xi;
                    }
                }
            }
            let mut best = NONE;
            let mut largest = 0.0f64;
            for &i in &post {
                match pivot[i as usize] {
                    NONE => {
                        if x[i as usize].abs() > largest {
                            largest = x[i as usize].abs();
                            best = i;
                        }
                    }
                    j => {
                        u.idx.push(j);
                        u.val.push(x[i as usize]);
                    }
                }
            }
            if best == NONE || !largest.is_finite() {
                return Err(Error::Solver(format!(
                    "sparse LU: the matrix is singular (column {col} of {n})"
                )));
            }
            if pivot[col] == NONE && mark[col] == k && x[col].abs() >= 0.1 * largest {
                best = col as u32;
            }
            let p = x[best as usize];
            diag[k] = p;
            pivot[best as usize] = k as u32;
            for &i in &post {
                if pivot[i as usize] == NONE {
                    l.idx.push(i);
                    l.val.push(x[i as usize] / p);
                }
                x[i as usize] = 0.0;
            }
            l.ptr.push(l.idx.len());
            u.ptr.push(u.idx.len());
        }
        for i in l.idx.iter_mut() {
            *i = pivot[*i as usize];
        }
        Ok(Lu {
            q,
            pivot,
            l,
            u,
            diag,
        })
    }

    /// `b <- A⁻¹ b`.
    fn solve_in_place(&self, b: &mut [f64]) {
        let n = self.diag.len();
        let mut y = vec![0.0f64; n];
        for (i, &k) in self.pivot.iter().enumerate() {
            y[k as usize] = b[i];
        }
        for k in 0..n {
            let yk = y[k];
            for p in self.l.column(k) {
                y[self.l.idx[p] as usize] -= self.l.val[p] * yk;
            }
        }
        for k in (0..n).rev() {
            y[k] /= self.diag[k];
            let yk = y[k];
            for p in self.u.column(k) {
                y[self.u.idx[p] as usize] -= self.u.val[p] * yk;
            }
        }
        for (k, &c) in self.q.iter().enumerate() {
            b[c as usize] = y[k];
        }
    }
}

/// Which factorization to use.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Factor {
    /// Symmetric positive definite: sparse Cholesky (the lower triangle must be present; entries above the
    /// diagonal are ignored).
    Cholesky,
    /// General square: sparse LU with partial pivoting (all entries).
    Lu,
}

/// Solve `A X = B` for the `n x n` matrix given by `triplets` and the dense `rhs` (one column of length
/// `n` per right-hand side). Returns the solution columns; fails if the factorization fails or any value of
/// the solution is not finite.
pub(crate) fn solve(
    n: usize,
    triplets: &[Triplet<f64>],
    rhs: &[Vec<f64>],
    factor: Factor,
) -> Result<Vec<Vec<f64>>> {
    check_rhs(n, rhs.iter().map(Vec::len))?;
    let mut x = rhs.to_vec();
    if n > 0 {
        match factor {
            Factor::Cholesky => {
                let ldl = Ldl::factor(n, triplets)?;
                x.iter_mut().for_each(|c| ldl.solve_in_place(c));
            }
            Factor::Lu => {
                let lu = Lu::factor(n, triplets)?;
                x.iter_mut().for_each(|c| lu.solve_in_place(c));
            }
        }
    }
    finite(x)
}

/// Solve the Hermitian positive definite `A x = b`, `A` given by its lower triangle (`row >= col`).
pub(crate) fn solve_hermitian(n: usize, lower: &[Triplet<C64>], rhs: &[C64]) -> Result<Vec<C64>> {
    check_rhs(n, std::iter::once(rhs.len()))?;
    let mut x = rhs.to_vec();
    if n > 0 {
        Ldl::factor(n, lower)?.solve_in_place(&mut x);
    }
    finite(x)
}

fn check_rhs(n: usize, mut lengths: impl Iterator<Item = usize>) -> Result<()> {
    match lengths.all(|len| len == n) {
        true => Ok(()),
        false => Err(Error::Internal(
            "sparse solve: right-hand side length".into(),
        )),
    }
}

/// `x`, or an error when a value is not finite.
fn finite<X: Finite>(x: X) -> Result<X> {
    match x.finite() {
        true => Ok(x),
        false => Err(Error::Solver(
            "sparse solve produced non-finite values".into(),
        )),
    }
}

trait Finite {
    fn finite(&self) -> bool;
}
impl<T: Scalar> Finite for Vec<T> {
    fn finite(&self) -> bool {
        self.iter().all(|v| v.is_finite())
    }
}
impl Finite for Vec<Vec<f64>> {
    fn finite(&self) -> bool {
        self.iter().flatten().all(|v| v.is_finite())
    }
}

/// Compressed sparse rows, for matrix-vector products.
struct Csr {
    ptr: Vec<usize>,
    col: Vec<u32>,
    val: Vec<f64>,
}

impl Csr {
    fn from_triplets(n: usize, t: &[Triplet<f64>]) -> Csr {
        let mut ptr = vec![0usize; n + 1];
        for e in t {
            ptr[e.row as usize + 1] += 1;
        }
        for i in 0..n {
            ptr[i + 1] += ptr[i];
        }
        let mut fill = ptr.clone();
        let mut col = vec![0u32; t.len()];
        let mut val = vec![0.0f64; t.len()];
        for e in t {
            let k = &mut fill[e.row as usize];
            col[*k] = e.col;
            val[*k] = e.val;
            *k += 1;
        }
        Csr { ptr, col, val }
    }

    fn mul(&self, x: &[f64], y: &mut [f64]) {
        for (i, yi) in y.iter_mut().enumerate() {
            let mut s = 0.0;
            for k in self.ptr[i]..self.ptr[i + 1] {
                s += self.val[k] * x[self.col[k] as usize];
            }
            *yi = s;
        }
    }
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// Right-preconditioned BiCGSTAB for one right-hand side `b`; `None` when it does not reach `tol` (relative
/// residual) in `max_iter` steps or breaks down.
fn bicgstab(
    a: &Csr,
    precond: &dyn Fn(&mut [f64]),
    b: &[f64],
    tol: f64,
    max_iter: usize,
) -> Option<Vec<f64>> {
    let n = b.len();
    let bnorm = dot(b, b).sqrt();
    let done = |r: &[f64]| dot(r, r).sqrt() <= tol * bnorm;
    let mut x = b.to_vec();
    precond(&mut x);
    let mut r = vec![0.0; n];
    a.mul(&x, &mut r);
    for (ri, bi) in r.iter_mut().zip(b) {
        *ri = bi - *ri;
    }
    let rhat = r.clone();
    let (mut rho, mut alpha, mut omega) = (1.0f64, 1.0f64, 1.0f64);
    let mut v = vec![0.0; n];
    let mut p = vec![0.0; n];
    let mut s = vec![0.0; n];
    let mut t = vec![0.0; n];
    let mut y = vec![0.0; n];
    for _ in 0..max_iter {
        if done(&r) {
            return Some(x);
        }
        let rho_new = dot(&rhat, &r);
        if rho_new == 0.0 || !rho_new.is_finite() {
            return None;
        }
        let beta = (rho_new / rho) * (alpha / omega);
        rho = rho_new;
        for i in 0..n {
            p[i] = r[i] + beta * (p[i] - omega * v[i]);
        }
        y.copy_from_slice(&p);
        precond(&mut y);
        a.mul(&y, &mut v);
        let rv = dot(&rhat, &v);
        if rv == 0.0 || !rv.is_finite() {
            return None;
        }
        alpha = rho / rv;
        for i in 0..n {
            x[i] += alpha * y[i];
            s[i] = r[i] - alpha * v[i];
        }
        if done(&s) {
            return Some(x);
        }
        y.copy_from_slice(&s);
        precond(&mut y);
        a.mul(&y, &mut t);
        let tt = dot(&t, &t);
        if tt == 0.0 || !tt.is_finite() {
            return None;
        }
        omega = dot(&t, &s) / tt;
        if omega == 0.0 || !omega.is_finite() {
            return None;
        }
        for i in 0..n {
            x[i] += omega * y[i];
            r[i] = s[i] - omega * t[i];
        }
    }
    done(&r).then_some(x)
}

/// Solve the non-symmetric `A X = B` (`a`: all entries) with BiCGSTAB preconditioned by the Cholesky factor of
/// the SPD matrix `m` (`m_lower`: its lower triangle), which should be close to `A`. Falls back to sparse LU
/// when the preconditioner cannot be factored or the iteration does not converge to a relative residual of
/// `1e-12` within 200 steps.
pub(crate) fn solve_preconditioned(
    n: usize,
    a: &[Triplet<f64>],
    m_lower: &[Triplet<f64>],
    rhs: &[Vec<f64>],
) -> Result<Vec<Vec<f64>>> {
    check_rhs(n, rhs.iter().map(Vec::len))?;
    if n == 0 {
        return Ok(rhs.to_vec());
    }
    let iterative = || -> Option<Vec<Vec<f64>>> {
        let ldl = Ldl::factor(n, m_lower).ok()?;
        let csr = Csr::from_triplets(n, a);
        let precond = |x: &mut [f64]| ldl.solve_in_place(x);
        let out = rhs
            .iter()
            .map(|b| bicgstab(&csr, &precond, b, 1e-12, 200))
            .collect::<Option<Vec<_>>>()?;
        out.finite().then_some(out)
    };
    match iterative() {
        Some(x) => Ok(x),
        None => solve(n, a, rhs, Factor::Lu),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn solves_a_small_spd_and_a_general_system() {
        // [[4,1],[1,3]] x = [1,2] -> x = [1/11, 7/11]; Cholesky ignores the entries above the diagonal
        let t = [
            Triplet::new(0, 0, 4.0),
            Triplet::new(1, 0, 1.0),
            Triplet::new(0, 1, 0.5),
            Triplet::new(0, 1, 0.5),
            Triplet::new(1, 1, 3.0),
        ];
        for f in [Factor::Cholesky, Factor::Lu] {
            let x = solve(2, &t, &[vec![1.0, 2.0]], f).unwrap();
            assert!((x[0][0] - 1.0 / 11.0).abs() < 1e-14);
            assert!((x[0][1] - 7.0 / 11.0).abs() < 1e-14);
        }
        let singular = [Triplet::new(0, 0, 1.0), Triplet::new(1, 1, 0.0)];
        for f in [Factor::Cholesky, Factor::Lu] {
            assert!(solve(2, &singular, &[vec![1.0, 1.0]], f).is_err(), "{f:?}");
        }
        let nan = [
            Triplet::new(0, 0, 1.0),
            Triplet::new(1, 0, f64::NAN),
            Triplet::new(1, 1, 1.0),
        ];
        for f in [Factor::Cholesky, Factor::Lu] {
            assert!(solve(2, &nan, &[vec![1.0, 1.0]], f).is_err(), "{f:?}");
        }
        let outside = [Triplet::new(2, 0, 1.0)];
        assert!(matches!(
            solve(2, &outside, &[vec![1.0, 1.0]], Factor::Lu),
            Err(Error::Solver(_))
        ));
        assert!(matches!(
            solve(2, &t, &[vec![1.0]], Factor::Lu),
            Err(Error::Internal(_))
        ));
    }

    #[test]
    fn preconditioned_and_hermitian_solves() {
        // Non-symmetric [[4,1],[2,3]] x = [1,2] -> x = [0.1, 0.6], preconditioned by its symmetric part.
        let a = [
            Triplet::new(0, 0, 4.0),
            Triplet::new(0, 1, 1.0),
            Triplet::new(1, 0, 2.0),
            Triplet::new(1, 1, 3.0),
        ];
        let m = [
            Triplet::new(0, 0, 4.0),
            Triplet::new(1, 0, 1.5),
            Triplet::new(1, 1, 3.0),
        ];
        let x = solve_preconditioned(2, &a, &m, &[vec![1.0, 2.0]]).unwrap();
        assert!(
            (x[0][0] - 0.1).abs() < 1e-12 && (x[0][1] - 0.6).abs() < 1e-12,
            "{x:?}"
        );
        // A preconditioner that is not positive definite: the LU fallback answers.
        let bad = [Triplet::new(0, 0, -1.0), Triplet::new(1, 1, 1.0)];
        let x = solve_preconditioned(2, &a, &bad, &[vec![1.0, 2.0]]).unwrap();
        assert!(
            (x[0][0] - 0.1).abs() < 1e-12 && (x[0][1] - 0.6).abs() < 1e-12,
            "{x:?}"
        );
        // Hermitian [[2, -i],[i, 2]] z = [1, 0] -> z = [2/3, -i/3]
        let h = [
            Triplet::new(0, 0, C64::new(2.0, 0.0)),
            Triplet::new(1, 0, C64::new(0.0, 1.0)),
            Triplet::new(1, 1, C64::new(2.0, 0.0)),
        ];
        let z = solve_hermitian(2, &h, &[C64::new(1.0, 0.0), C64::new(0.0, 0.0)]).unwrap();
        assert!((z[0] - C64::new(2.0 / 3.0, 0.0)).abs2().sqrt() < 1e-12);
        assert!(
            (z[1] - C64::new(0.0, -1.0 / 3.0)).abs2().sqrt() < 1e-12,
            "{z:?}"
        );
    }

    /// A tridiagonal system with a known solution, from one unknown to a few hundred, through every
    /// factorization.
    #[test]
    fn solves_a_tridiagonal_system_of_any_size() {
        for n in [1, 2, 32, 65, 192] {
            let x: Vec<f64> = (0..n).map(|i| 1.0 + i as f64 * 0.25).collect();
            let at = |i: usize| x.get(i).copied().unwrap_or(0.0);
            let b: Vec<f64> = (0..n)
                .map(|i| 3.0 * x[i] - at(i + 1) - i.checked_sub(1).map_or(0.0, at))
                .collect();
            let mut full = Vec::new();
            for i in 0..n {
                full.push(Triplet::new(i as u32, i as u32, 3.0));
                if i + 1 < n {
                    full.push(Triplet::new(i as u32 + 1, i as u32, -1.0));
                    full.push(Triplet::new(i as u32, i as u32 + 1, -1.0));
                }
            }
            for f in [Factor::Cholesky, Factor::Lu] {
                let got = solve(n, &full, std::slice::from_ref(&b), f).unwrap();
                let err = got[0]
                    .iter()
                    .zip(&x)
                    .map(|(g, e)| (g - e).abs())
                    .fold(0.0, f64::max);
                assert!(err < 1e-10, "n {n} {f:?}: {err}");
            }
            let lower: Vec<_> = full
                .iter()
                .filter(|t| t.row >= t.col)
                .map(|t| Triplet::new(t.row, t.col, C64::new(t.val, 0.0)))
                .collect();
            let rhs: Vec<C64> = b.iter().map(|&v| C64::new(v, -v)).collect();
            let z = solve_hermitian(n, &lower, &rhs).unwrap();
            for (zi, &xi) in z.iter().zip(&x) {
                assert!(
                    (*zi - C64::new(xi, -xi)).abs2().sqrt() < 1e-10,
                    "n {n}: {zi:?} vs {xi}"
                );
            }
        }
    }

    /// The crate's seeded generator, as `f64` in `[0, 1)`, for the random systems below.
    struct Random(crate::learned::Rng);
    impl Random {
        fn new(seed: u64) -> Random {
            Random(crate::learned::Rng::new(seed))
        }
        fn next(&mut self) -> f64 {
            self.0.uniform() as f64
        }
    }

    /// The residual `max |A x - b|` of a system given by all its entries.
    fn residual<T: Scalar>(n: usize, full: &[Triplet<T>], x: &[T], b: &[T]) -> f64 {
        let mut ax = vec![T::default(); n];
        for e in full {
            ax[e.row as usize] += e.val * x[e.col as usize];
        }
        ax.iter()
            .zip(b)
            .map(|(&a, &b)| (a - b).abs2().sqrt())
            .fold(0.0, f64::max)
    }

    /// The Laplacian of a random planar-like graph (a grid with random diagonals and weights) plus a small
    /// diagonal shift: SPD, with the fill of a mesh. Every solver answers with a small residual, and the
    /// Hermitian one does with complex weights on the edges.
    #[test]
    fn random_mesh_laplacians() {
        let mut rng = Random::new(7);
        for (w, h) in [(3, 4), (17, 11), (40, 37)] {
            let n = w * h;
            let id = |x: usize, y: usize| (y * w + x) as u32;
            let mut edges = Vec::new();
            for y in 0..h {
                for x in 0..w {
                    if x + 1 < w {
                        edges.push((id(x, y), id(x + 1, y)));
                    }
                    if y + 1 < h {
                        edges.push((id(x, y), id(x, y + 1)));
                    }
                    if x + 1 < w && y + 1 < h {
                        edges.push(match rng.next() < 0.5 {
                            true => (id(x, y), id(x + 1, y + 1)),
                            false => (id(x + 1, y), id(x, y + 1)),
                        });
                    }
                }
            }
            let mut real = Vec::new();
            let mut complex = Vec::new();
            for i in 0..n as u32 {
                real.push(Triplet::new(i, i, 1e-3));
                complex.push(Triplet::new(i, i, C64::new(1e-3, 0.0)));
            }
            for &(i, j) in &edges {
                let wr = 0.1 + rng.next();
                let wc = C64::new(0.1 + rng.next(), rng.next() - 0.5);
                // the Hermitian matrix sum |w|^2-like: a diagonally dominant one with this off-diagonal
                let dominant = wc.abs2().sqrt() + 0.01;
                for (a, b) in [(i, j), (j, i)] {
                    real.push(Triplet::new(a, a, wr));
                    real.push(Triplet::new(a, b, -wr));
                    complex.push(Triplet::new(a, a, C64::new(dominant, 0.0)));
                }
                complex.push(Triplet::new(i, j, -wc));
                complex.push(Triplet::new(j, i, -wc.conj()));
            }
            let b: Vec<f64> = (0..n).map(|_| rng.next() - 0.5).collect();
            for f in [Factor::Cholesky, Factor::Lu] {
                let x = solve(n, &real, std::slice::from_ref(&b), f).unwrap();
                let r = residual(n, &real, &x[0], &b);
                assert!(r < 1e-10, "{w}x{h} {f:?}: residual {r}");
            }
            let bc: Vec<C64> = b.iter().map(|&v| C64::new(v, 0.5 - v)).collect();
            let lower: Vec<_> = complex.iter().copied().filter(|t| t.row >= t.col).collect();
            let z = solve_hermitian(n, &lower, &bc).unwrap();
            let r = residual(n, &complex, &z, &bc);
            assert!(r < 1e-10, "{w}x{h} Hermitian: residual {r}");
        }
    }

    /// The dense factorization of small systems and the sparse one answer alike, on a random Hermitian
    /// matrix with complex entries and on a real one, at the largest size factored dense.
    #[test]
    fn dense_and_sparse_factorizations_agree() {
        let mut rng = Random::new(3);
        let n = DENSE_MAX;
        let mut complex = Vec::new();
        let mut real = Vec::new();
        for i in 0..n as u32 {
            complex.push(Triplet::new(i, i, C64::new(n as f64, 0.0)));
            real.push(Triplet::new(i, i, n as f64));
            for j in 0..i {
                if rng.next() < 0.3 {
                    complex.push(Triplet::new(
                        i,
                        j,
                        C64::new(rng.next() - 0.5, rng.next() - 0.5),
                    ));
                    real.push(Triplet::new(i, j, rng.next() - 0.5));
                }
            }
        }
        let b: Vec<C64> = (0..n).map(|_| C64::new(rng.next(), rng.next())).collect();
        let br: Vec<f64> = (0..n).map(|_| rng.next()).collect();
        let (dense, sparse) = (
            Ldl::factor_dense(n, &complex).unwrap(),
            Ldl::factor_sparse(n, &complex).unwrap(),
        );
        assert!(matches!(dense.l, Lower::Dense(_)) && matches!(sparse.l, Lower::Sparse { .. }));
        let (mut x, mut y) = (b.clone(), b.clone());
        dense.solve_in_place(&mut x);
        sparse.solve_in_place(&mut y);
        let gap = x
            .iter()
            .zip(&y)
            .map(|(a, b)| (*a - *b).abs2())
            .fold(0.0, f64::max);
        assert!(
            gap.sqrt() < 1e-12 && x.iter().any(|v| v.abs2() > 1e-6),
            "{gap}"
        );
        let (mut x, mut y) = (br.clone(), br.clone());
        Ldl::factor_dense(n, &real).unwrap().solve_in_place(&mut x);
        Ldl::factor_sparse(n, &real).unwrap().solve_in_place(&mut y);
        let gap = x
            .iter()
            .zip(&y)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(gap < 1e-12, "{gap}");
        // an entry outside the matrix is refused by both
        let outside = [Triplet::new(n as u32, 0, 1.0)];
        assert!(
            Ldl::factor_dense(n, &outside).is_err() && Ldl::factor_sparse(n, &outside).is_err()
        );
    }

    /// LU pivots where the diagonal cannot: a random sparse matrix whose rows are shuffled, so most diagonal
    /// entries are zero, solved with a small residual; Cholesky refuses an indefinite one.
    #[test]
    fn lu_pivots_off_the_diagonal() {
        let mut rng = Random::new(11);
        let n = 300u32;
        let shuffle: Vec<u32> = {
            let mut s: Vec<u32> = (0..n).collect();
            for i in (1..n as usize).rev() {
                s.swap(i, (rng.next() * (i + 1) as f64) as usize);
            }
            s
        };
        let mut t = Vec::new();
        for i in 0..n {
            t.push(Triplet::new(shuffle[i as usize], i, 4.0 + rng.next()));
            for _ in 0..3 {
                let j = (rng.next() * n as f64) as u32;
                t.push(Triplet::new(shuffle[i as usize], j, rng.next() - 0.5));
            }
        }
        let b: Vec<f64> = (0..n).map(|_| rng.next()).collect();
        let x = solve(n as usize, &t, std::slice::from_ref(&b), Factor::Lu).unwrap();
        let r = residual(n as usize, &t, &x[0], &b);
        assert!(r < 1e-10, "residual {r}");
        let indefinite = [
            Triplet::new(0, 0, 1.0),
            Triplet::new(1, 0, 2.0),
            Triplet::new(1, 1, 1.0),
        ];
        assert!(solve(2, &indefinite, &[vec![1.0, 1.0]], Factor::Cholesky).is_err());
        let mut full = indefinite.to_vec();
        full.push(Triplet::new(0, 1, 2.0));
        let x = solve(2, &full, &[vec![3.0, 3.0]], Factor::Lu).unwrap();
        assert!(
            (x[0][0] - 1.0).abs() < 1e-14 && (x[0][1] - 1.0).abs() < 1e-14,
            "{x:?}"
        );
    }
}
