//! Modal analysis of `K - omega^2 M` (paper Eqs. 31-32).
//!
//! * [`dense::dense_eigen`]: the dense oracle (Cholesky of K, eigen of `L^-1 M L^-T`).
//! * [`fast::FastSolver`]: the fast path: RCM ordering + envelope Cholesky + shift-invert
//!   Lanczos with full reorthogonalisation, locking, a final Rayleigh-Ritz and a
//!   Sturm-sequence check; for eigenvalues only, the values straight from the Lanczos
//!   tridiagonal ([`fast::SolveMode::Values`]) or one LDLt of `K - sigma M` whose
//!   inertia is the count check ([`fast::FastSolver::solve_shifted_into`]).

pub mod dense;
pub mod fast;
#[cfg(test)]
pub(crate) mod testgen;

pub use dense::{dense_eigen, Eigen};
pub use fast::{
    FastOptions, FastSolver, LaneShift, Shift, SolveMode, SolveStats, Symbolic, Workspace,
};

use faer::Mat;

/// Numerical breakdown of a modal solve: an error value, never a NaN.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum ModalError {
    #[error("{matrix} is not positive definite (pivot {pivot})")]
    NotPositiveDefinite { matrix: &'static str, pivot: usize },
    #[error("eigen-solve did not converge: {0}")]
    NoConvergence(String),
    #[error("non-finite value in {0}")]
    NonFinite(&'static str),
    /// Inconsistent dimensions, `nev` or sparsity pattern (fast path).
    #[error("invalid input to the modal solver: {0}")]
    InvalidInput(&'static str),
}

/// Lowest eigenpairs of the fast path, eigenvalues ascending (the dense oracle's [`Eigen`]
/// keeps `Vec<Vec<f64>>` vectors for the reports).
#[derive(Clone, Debug)]
pub struct FastEigen {
    /// Eigenvalues lambda = omega^2 (ascending).
    pub values: Vec<f64>,
    /// `n x nev`, column `i` is the M-normalised eigenvector of `values[i]`
    /// (sign fixed so that its largest-magnitude component is positive).
    pub vectors: Mat<f64>,
    /// Relative residuals `||K x - lambda M x|| / (|lambda| ||M x||)` (2-norms).
    pub residuals: Vec<f64>,
}

impl FastEigen {
    /// Empty container (for `FastSolver::solve_into`).
    pub fn empty() -> Self {
        FastEigen {
            values: Vec::new(),
            vectors: Mat::zeros(0, 0),
            residuals: Vec::new(),
        }
    }
    pub fn len(&self) -> usize {
        self.values.len()
    }
    pub fn is_empty(&self) -> bool {
        self.values.is_empty()
    }
    /// Vectors as columns of `Vec`s, the dense oracle's layout.
    pub fn to_eigen(&self) -> Eigen {
        Eigen {
            values: self.values.clone(),
            vectors: (0..self.vectors.ncols())
                .map(|j| self.vectors.col_as_slice(j).to_vec())
                .collect(),
        }
    }
}

/// Relative pivot threshold of the fast path's envelope Cholesky: a pivot
/// `d_i <= PIVOT_RTOL * a_ii` is treated as non-positive.
pub const PIVOT_RTOL: f64 = 1e-13;

/// Make the largest-magnitude entry of `v` positive.
pub(crate) fn fix_sign(v: &mut [f64]) {
    let mut best = 0.0f64;
    let mut sgn = 1.0;
    for &x in v.iter() {
        if x.abs() > best * (1.0 + 1e-12) {
            best = x.abs();
            sgn = if x < 0.0 { -1.0 } else { 1.0 };
        }
    }
    if sgn < 0.0 {
        for x in v.iter_mut() {
            *x = -*x;
        }
    }
}

/// `f = sqrt(lambda) / (2 pi)` [Hz].
pub fn hz(lambda: f64) -> f64 {
    lambda.max(0.0).sqrt() / (2.0 * std::f64::consts::PI)
}
