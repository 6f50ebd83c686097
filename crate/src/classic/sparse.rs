//! Thin wrappers over faer's sparse solvers: assemble from triplets (duplicates are summed), factor, solve a
//! few right-hand sides at once, and turn every failure into [`Error::Solver`].
//!
//! - [`solve`]: real systems, sparse Cholesky (SPD) or sparse LU (general).
//! - [`solve_hermitian`]: complex Hermitian positive definite systems (LSCM in complex form).
//! - Systems of at most [`DENSE_MAX`] unknowns (most charts of a game mesh are that small) go to faer's dense
//!   Cholesky or LU instead: there the sparse path's ordering and symbolic analysis cost more than the
//!   factorization itself. Same matrix, same right-hand sides; the solution differs by rounding only.
//! - [`solve_preconditioned`]: a non-symmetric system close to a symmetric one (mean-value Laplacians):
//!   BiCGSTAB preconditioned by the Cholesky factor of the symmetric one, with sparse LU as the fallback.

use faer::linalg::solvers::Solve;
use faer::sparse::{SparseColMat, Triplet};
use faer::{c64, Mat, Side};

use crate::{Error, Result};

/// Systems with at most this many unknowns are factorized densely.
pub(crate) const DENSE_MAX: usize = 64;

/// The `n x n` matrix of `triplets` (duplicates summed) as a dense one; with `lower`, only the entries with
/// `row >= col`, as the sparse Cholesky of the lower triangle reads them.
fn dense<T: faer::traits::ComplexField + Copy + std::ops::AddAssign>(
    n: usize,
    triplets: &[Triplet<u32, u32, T>],
    lower: bool,
) -> Result<Mat<T>> {
    let mut a = Mat::<T>::zeros(n, n);
    for t in triplets {
        let (i, j) = (t.row as usize, t.col as usize);
        if i >= n || j >= n {
            return Err(Error::Solver(format!(
                "sparse assembly: entry ({i}, {j}) outside {n} x {n}"
            )));
        }
        if !lower || i >= j {
            a[(i, j)] += t.val;
        }
    }
    Ok(a)
}

/// Which factorization to use.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Factor {
    /// Symmetric positive definite: sparse Cholesky (the lower triangle must be present).
    Cholesky,
    /// General square: sparse LU with partial pivoting.
    Lu,
}

/// Solve `A X = B` for the `n x n` matrix given by `triplets` and the dense `rhs` (`n x k`, column-major
/// columns in `rhs[c]`). Returns the solution columns; fails if the factorization fails or any value of the
/// solution is not finite.
pub(crate) fn solve(
    n: usize,
    triplets: &[Triplet<u32, u32, f64>],
    rhs: &[Vec<f64>],
    factor: Factor,
) -> Result<Vec<Vec<f64>>> {
    if n == 0 {
        return Ok(rhs.iter().map(|_| Vec::new()).collect());
    }
    if rhs.iter().any(|c| c.len() != n) {
        return Err(Error::Internal(
            "sparse solve: right-hand side length".into(),
        ));
    }
    let mut b = Mat::<f64>::from_fn(n, rhs.len(), |i, j| rhs[j][i]);
    if n <= DENSE_MAX {
        match factor {
            Factor::Cholesky => dense(n, triplets, true)?
                .llt(Side::Lower)
                .map_err(|e| Error::Solver(format!("dense Cholesky: {e:?}")))?
                .solve_in_place(b.as_mut()),
            Factor::Lu => dense(n, triplets, false)?
                .partial_piv_lu()
                .solve_in_place(b.as_mut()),
        }
        return finite_columns(&b, rhs.len());
    }
    let a = SparseColMat::<u32, f64>::try_new_from_triplets(n, n, triplets)
        .map_err(|e| Error::Solver(format!("sparse assembly: {e:?}")))?;
    match factor {
        Factor::Cholesky => {
            let llt = a
                .sp_cholesky(Side::Lower)
                .map_err(|e| Error::Solver(format!("sparse Cholesky: {e:?}")))?;
            llt.solve_in_place(b.as_mut());
        }
        Factor::Lu => {
            let lu = a
                .sp_lu()
                .map_err(|e| Error::Solver(format!("sparse LU: {e:?}")))?;
            lu.solve_in_place(b.as_mut());
        }
    }
    finite_columns(&b, rhs.len())
}

/// The `k` columns of `b`, or an error when a value is not finite.
fn finite_columns(b: &Mat<f64>, k: usize) -> Result<Vec<Vec<f64>>> {
    let out: Vec<Vec<f64>> = (0..k)
        .map(|j| (0..b.nrows()).map(|i| b[(i, j)]).collect())
        .collect();
    if out.iter().flatten().any(|x| !x.is_finite()) {
        return Err(Error::Solver(
            "sparse solve produced non-finite values".into(),
        ));
    }
    Ok(out)
}

/// Solve the Hermitian positive definite `A x = b`, `A` given by its lower triangle (`row >= col`).
pub(crate) fn solve_hermitian(
    n: usize,
    lower: &[Triplet<u32, u32, c64>],
    rhs: &[c64],
) -> Result<Vec<c64>> {
    if n == 0 {
        return Ok(Vec::new());
    }
    if rhs.len() != n {
        return Err(Error::Internal(
            "sparse solve: right-hand side length".into(),
        ));
    }
    let mut b = Mat::<c64>::from_fn(n, 1, |i, _| rhs[i]);
    if n <= DENSE_MAX {
        dense(n, lower, true)?
            .llt(Side::Lower)
            .map_err(|e| Error::Solver(format!("dense Cholesky: {e:?}")))?
            .solve_in_place(b.as_mut());
    } else {
        let a = SparseColMat::<u32, c64>::try_new_from_triplets(n, n, lower)
            .map_err(|e| Error::Solver(format!("sparse assembly: {e:?}")))?;
        a.sp_cholesky(Side::Lower)
            .map_err(|e| Error::Solver(format!("sparse Cholesky: {e:?}")))?
            .solve_in_place(b.as_mut());
    }
    let out: Vec<c64> = (0..n).map(|i| b[(i, 0)]).collect();
    if out.iter().any(|z| !z.re.is_finite() || !z.im.is_finite()) {
        return Err(Error::Solver(
            "sparse solve produced non-finite values".into(),
        ));
    }
    Ok(out)
}

/// Compressed sparse rows, for matrix-vector products.
struct Csr {
    ptr: Vec<usize>,
    col: Vec<u32>,
    val: Vec<f64>,
}

impl Csr {
    fn from_triplets(n: usize, t: &[Triplet<u32, u32, f64>]) -> Csr {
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

/// Right-preconditioned BiCGSTAB on all columns of `b` in lockstep (one preconditioner call serves them all);
/// `None` when a column does not reach `tol` (relative residual) in `max_iter` steps or breaks down.
fn bicgstab(
    a: &Csr,
    precond: &dyn Fn(&mut Mat<f64>),
    b: &[Vec<f64>],
    tol: f64,
    max_iter: usize,
) -> Option<Vec<Vec<f64>>> {
    let k = b.len();
    let n = a.ptr.len() - 1;
    let col = |m: &Mat<f64>, c: usize| -> Vec<f64> { (0..n).map(|i| m[(i, c)]).collect() };
    let bnorm: Vec<f64> = b.iter().map(|c| dot(c, c).sqrt()).collect();
    let mut xm = Mat::<f64>::from_fn(n, k, |i, c| b[c][i]);
    precond(&mut xm);
    let mut x: Vec<Vec<f64>> = (0..k).map(|c| col(&xm, c)).collect();
    let mut r: Vec<Vec<f64>> = vec![vec![0.0; n]; k];
    for c in 0..k {
        a.mul(&x[c], &mut r[c]);
        for (ri, bi) in r[c].iter_mut().zip(&b[c]) {
            *ri = bi - *ri;
        }
    }
    let rhat = r.clone();
    let mut rho = vec![1.0f64; k];
    let mut alpha = vec![1.0f64; k];
    let mut omega = vec![1.0f64; k];
    let mut v = vec![vec![0.0; n]; k];
    let mut p = vec![vec![0.0; n]; k];
    let mut s = vec![vec![0.0; n]; k];
    let mut t = vec![0.0; n];
    let done = |r: &[f64], c: usize| dot(r, r).sqrt() <= tol * bnorm[c];
    let mut active: Vec<bool> = (0..k).map(|c| !done(&r[c], c)).collect();
    let mut ym = Mat::<f64>::zeros(n, k);
    for _ in 0..max_iter {
        if active.iter().all(|a| !a) {
            return Some(x);
        }
        let live: Vec<usize> = (0..k).filter(|&c| active[c]).collect();
        for c in live {
            let rho_new = dot(&rhat[c], &r[c]);
            if rho_new == 0.0 || !rho_new.is_finite() {
                return None;
            }
            let beta = (rho_new / rho[c]) * (alpha[c] / omega[c]);
            rho[c] = rho_new;
            for i in 0..n {
                p[c][i] = r[c][i] + beta * (p[c][i] - omega[c] * v[c][i]);
                ym[(i, c)] = p[c][i];
            }
        }
        precond(&mut ym);
        let live: Vec<usize> = (0..k).filter(|&c| active[c]).collect();
        for c in live {
            let y = col(&ym, c);
            a.mul(&y, &mut v[c]);
            let rv = dot(&rhat[c], &v[c]);
            if rv == 0.0 || !rv.is_finite() {
                return None;
            }
            alpha[c] = rho[c] / rv;
            for i in 0..n {
                x[c][i] += alpha[c] * y[i];
                s[c][i] = r[c][i] - alpha[c] * v[c][i];
            }
            if done(&s[c], c) {
                active[c] = false;
            }
            for i in 0..n {
                ym[(i, c)] = s[c][i];
            }
        }
        if active.iter().all(|a| !a) {
            return Some(x);
        }
        precond(&mut ym);
        let live: Vec<usize> = (0..k).filter(|&c| active[c]).collect();
        for c in live {
            let z = col(&ym, c);
            a.mul(&z, &mut t);
            let tt = dot(&t, &t);
            if tt == 0.0 || !tt.is_finite() {
                return None;
            }
            omega[c] = dot(&t, &s[c]) / tt;
            if omega[c] == 0.0 || !omega[c].is_finite() {
                return None;
            }
            for i in 0..n {
                x[c][i] += omega[c] * z[i];
                r[c][i] = s[c][i] - omega[c] * t[i];
            }
            if done(&r[c], c) {
                active[c] = false;
            }
        }
    }
    active.iter().all(|a| !a).then_some(x)
}

/// Solve the non-symmetric `A X = B` (`a`: all entries) with BiCGSTAB preconditioned by the Cholesky factor of
/// the SPD matrix `m` (`m_lower`: its lower triangle), which should be close to `A`. Falls back to sparse LU
/// when the preconditioner cannot be factored or the iteration does not converge to a relative residual of
/// `1e-12` within 200 steps.
pub(crate) fn solve_preconditioned(
    n: usize,
    a: &[Triplet<u32, u32, f64>],
    m_lower: &[Triplet<u32, u32, f64>],
    rhs: &[Vec<f64>],
) -> Result<Vec<Vec<f64>>> {
    if n == 0 {
        return Ok(rhs.iter().map(|_| Vec::new()).collect());
    }
    let iterative = || -> Option<Vec<Vec<f64>>> {
        let m = SparseColMat::<u32, f64>::try_new_from_triplets(n, n, m_lower).ok()?;
        let llt = m.sp_cholesky(Side::Lower).ok()?;
        let csr = Csr::from_triplets(n, a);
        let precond = |x: &mut Mat<f64>| llt.solve_in_place(x.as_mut());
        let out = bicgstab(&csr, &precond, rhs, 1e-12, 200)?;
        out.iter().flatten().all(|v| v.is_finite()).then_some(out)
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
        // [[4,1],[1,3]] x = [1,2] -> x = [1/11, 7/11]
        let t = [
            Triplet::new(0u32, 0u32, 4.0),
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
        let singular = [Triplet::new(0u32, 0u32, 1.0), Triplet::new(1, 1, 0.0)];
        assert!(solve(2, &singular, &[vec![1.0, 1.0]], Factor::Cholesky).is_err());
    }

    #[test]
    fn preconditioned_and_hermitian_solves() {
        // Non-symmetric [[4,1],[2,3]] x = [1,2] -> x = [0.1, 0.6], preconditioned by its symmetric part.
        let a = [
            Triplet::new(0u32, 0u32, 4.0),
            Triplet::new(0, 1, 1.0),
            Triplet::new(1, 0, 2.0),
            Triplet::new(1, 1, 3.0),
        ];
        let m = [
            Triplet::new(0u32, 0u32, 4.0),
            Triplet::new(1, 0, 1.5),
            Triplet::new(1, 1, 3.0),
        ];
        let x = solve_preconditioned(2, &a, &m, &[vec![1.0, 2.0]]).unwrap();
        assert!(
            (x[0][0] - 0.1).abs() < 1e-12 && (x[0][1] - 0.6).abs() < 1e-12,
            "{x:?}"
        );
        // A preconditioner that is not positive definite: the LU fallback answers.
        let bad = [Triplet::new(0u32, 0u32, -1.0), Triplet::new(1, 1, 1.0)];
        let x = solve_preconditioned(2, &a, &bad, &[vec![1.0, 2.0]]).unwrap();
        assert!(
            (x[0][0] - 0.1).abs() < 1e-12 && (x[0][1] - 0.6).abs() < 1e-12,
            "{x:?}"
        );
        // Hermitian [[2, -i],[i, 2]] z = [1, 0] -> z = [2/3, -i/3]
        let h = [
            Triplet::new(0u32, 0u32, c64::new(2.0, 0.0)),
            Triplet::new(1, 0, c64::new(0.0, 1.0)),
            Triplet::new(1, 1, c64::new(2.0, 0.0)),
        ];
        let z = solve_hermitian(2, &h, &[c64::new(1.0, 0.0), c64::new(0.0, 0.0)]).unwrap();
        assert!((z[0] - c64::new(2.0 / 3.0, 0.0)).norm() < 1e-12);
        assert!((z[1] - c64::new(0.0, -1.0 / 3.0)).norm() < 1e-12, "{z:?}");
    }

    /// A tridiagonal system with a known solution, below and above [`DENSE_MAX`] unknowns (the dense and
    /// the sparse path), through every factorization.
    #[test]
    fn both_paths_solve_a_tridiagonal_system() {
        for n in [DENSE_MAX / 2, DENSE_MAX, DENSE_MAX + 1, 3 * DENSE_MAX] {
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
                let got = solve(n, &full, &[b.clone()], f).unwrap();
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
                .map(|t| Triplet::new(t.row, t.col, c64::new(t.val, 0.0)))
                .collect();
            let rhs: Vec<c64> = b.iter().map(|&v| c64::new(v, -v)).collect();
            let z = solve_hermitian(n, &lower, &rhs).unwrap();
            for (zi, &xi) in z.iter().zip(&x) {
                assert!(
                    (zi - c64::new(xi, -xi)).norm() < 1e-10,
                    "n {n}: {zi:?} vs {xi}"
                );
            }
        }
    }
}
