//! Thin wrappers over faer's sparse solvers: assemble from triplets (duplicates are summed), factor, solve a
//! few right-hand sides at once, and turn every failure into [`Error::Solver`].

use faer::linalg::solvers::Solve;
use faer::sparse::{SparseColMat, Triplet};
use faer::{Mat, Side};

use crate::{Error, Result};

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
        return Err(Error::Internal("sparse solve: right-hand side length".into()));
    }
    let a = SparseColMat::<u32, f64>::try_new_from_triplets(n, n, triplets)
        .map_err(|e| Error::Solver(format!("sparse assembly: {e:?}")))?;
    let mut b = Mat::<f64>::from_fn(n, rhs.len(), |i, j| rhs[j][i]);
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
    let out: Vec<Vec<f64>> = (0..rhs.len())
        .map(|j| (0..n).map(|i| b[(i, j)]).collect())
        .collect();
    if out.iter().flatten().any(|x| !x.is_finite()) {
        return Err(Error::Solver("sparse solve produced non-finite values".into()));
    }
    Ok(out)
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
}
