//! Eigenvalues from one factorization: the LDLt of `K - sigma M` with `sigma` a guess between
//! `lambda_nev` and `lambda_nev+1` (e.g. from a neighbouring design or pose). Sylvester's law of
//! inertia: the number of negative pivots is the number of eigenvalues below `sigma`, so the
//! factorization that makes the operator also certifies the count (no separate Sturm check).

use super::super::{FastEigen, ModalError};
use super::lanczos::{lanczos_round, write_values};
use super::{FastSolver, SolveStats};
use crate::linalg::SymSparse;

/// [`FastSolver::solve_shifted_into`] accepts up to this many eigenvalues more than
/// wanted below the shift (it computes them all and returns the lowest).
pub const SHIFT_EXTRA: usize = 2;

/// Smallest pivot `|D_i| / |a_ii|` the shifted LDLt (no pivoting) may have: a shift this close
/// to singular is refused rather than trusted.
pub(super) const SHIFT_PIVOT_RTOL: f64 = 1e-8;

/// Largest growth `max_i (L |D| L^T)_ii / |a_ii|` of the shifted LDLt that is trusted: its
/// backward error is then within a thousand times that of a Cholesky factorization, 1e-13
/// relative, four orders below the 1e-9 the values are held to (a shift 1e-7 from an
/// eigenvalue, growth far above this, cost 1e-9 of accuracy in a test; the pivot tolerance
/// [`SHIFT_PIVOT_RTOL`] refuses such shifts besides). Was 100: Timoshenko models, whose home
/// gap above mode 4 is narrower (8 % against 10 % for Euler-Bernoulli on Table 1), met growth
/// of 110 to 260 at 8 of the paper grid's 49 poses and factored again at a stepped shift
/// (`tests.rs`, `shifted_solve_near_eigenvalues_matches_dense_or_declines`, checks the
/// accepted solves against the dense oracle at shifts 1e-9 to 1e-3 from an eigenvalue).
pub(super) const SHIFT_GROWTH: f64 = 1000.0;

/// How a shifted solve ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Shift {
    /// The lowest `nev` eigenvalues are in `out`.
    Solved,
    /// Declined for the count: the inertia showed this many eigenvalues below the shift,
    /// outside `nev..=nev + SHIFT_EXTRA` (fewer: the shift is too low; more: too high).
    Count(usize),
    /// Declined for another reason: a pivot too small or element growth (a shift next to an
    /// eigenvalue), a round that did not converge, a shift that is not a positive number.
    Refused,
}

impl FastSolver {
    /// Lowest `nev` eigenvalues by one factorization of `K - sigma M`. Its inertia must show
    /// `nev` to `nev + SHIFT_EXTRA` eigenvalues below `sigma`; Lanczos on
    /// `-(K - sigma M)^-1 M` then has all of them as its positive Ritz values, the largest ones
    /// (the lowest `nev` are returned), and the convergence test is that of
    /// [`super::SolveMode::Values`] on `lambda = sigma - 1/theta`. Declines ([`Shift::Count`],
    /// [`Shift::Refused`]) when the count differs, a pivot is small (`|D_i| <= 1e-8 |a_ii|`:
    /// no pivoting, so a shift close to an eigenvalue or element growth is refused) or one
    /// round does not converge; the caller then tries another shift or runs
    /// [`FastSolver::solve_into`].
    pub fn solve_shifted_into(
        &mut self,
        k: &SymSparse,
        m: &SymSparse,
        nev: usize,
        sigma: f64,
        out: &mut FastEigen,
    ) -> Result<Shift, ModalError> {
        let n = self.sym.n;
        if k.n() != n || m.n() != n {
            return Err(ModalError::InvalidInput(
                "matrix size differs from the Symbolic analysis",
            ));
        }
        self.stats = SolveStats::default();
        if nev == 0 || nev >= n {
            return Err(ModalError::InvalidInput("nev must be in 1..n"));
        }
        if !(sigma > 0.0 && sigma.is_finite()) {
            return Ok(Shift::Refused);
        }
        if !k.all_finite() || !m.all_finite() {
            return Err(ModalError::NonFinite("K, M or eigenpairs"));
        }
        // room for every count accepted below: `ensure` reallocates (and zeroes) on growth
        self.load(k, m, (nev + SHIFT_EXTRA).min(n))?;
        Ok(self.shifted_loaded(nev, sigma, out))
    }

    /// [`FastSolver::solve_shifted_into`] on the matrices written through
    /// [`FastSolver::prepared_buffers`] (which must have been asked for at least `nev`).
    pub fn solve_shifted_prepared(
        &mut self,
        nev: usize,
        sigma: f64,
        out: &mut FastEigen,
    ) -> Result<Shift, ModalError> {
        let n = self.sym.n;
        self.stats = SolveStats::default();
        if nev == 0 || nev >= n || self.ws.lcap < (nev + SHIFT_EXTRA).min(n) {
            return Err(ModalError::InvalidInput("nev must be in 1..n"));
        }
        if !self.prepared_finite() {
            return Err(ModalError::NonFinite("K, M or eigenpairs"));
        }
        if !(sigma > 0.0 && sigma.is_finite()) {
            return Ok(Shift::Refused);
        }
        self.ws.csr = false;
        Ok(self.shifted_loaded(nev, sigma, out))
    }

    /// The shifted solve proper; its callers have reset `stats`.
    fn shifted_loaded(&mut self, nev: usize, sigma: f64, out: &mut FastEigen) -> Shift {
        let n = self.sym.n;
        let tol = self.opts.tol;
        let sym = &self.sym;
        let ws = &mut self.ws;
        ws.rng = 0x1234_5678_9abc_def0;
        ws.shift = 0.0;
        for ((l, &kv), &mv) in ws.lenv.iter_mut().zip(&ws.kenv).zip(&ws.menv) {
            *l = kv - sigma * mv;
        }
        // all `want` eigenvalues below sigma are computed; the lowest nev of them returned
        let mut growth = 0.0;
        let want = match sym.env.ldlt_inertia_rtol(
            &mut ws.lenv,
            &mut ws.dinv,
            SHIFT_PIVOT_RTOL,
            &mut growth,
        ) {
            Ok(neg)
                if neg >= nev && neg <= nev + SHIFT_EXTRA && neg < n && growth <= SHIFT_GROWTH =>
            {
                neg
            }
            Ok(neg) if growth <= SHIFT_GROWTH && (neg < nev || neg > nev + SHIFT_EXTRA) => {
                return Shift::Count(neg);
            }
            _ => return Shift::Refused,
        };

        ws.dinv.iter_mut().for_each(|d| *d = -*d);
        ws.shift = sigma;
        ws.random_fill();
        self.stats.rounds = 1;
        // inputs are finite: a breakdown here is the shift's doing, so fall back
        let ro = lanczos_round(sym, ws, 0, want, tol, true, &mut self.stats);
        ws.shift = 0.0;
        let m = match ro {
            Ok(ro) if ro.converged && ro.m > want => ro.m,
            _ => return Shift::Refused,
        };
        // the wanted theta are the want largest (ws.idx, descending); lambda ascends as
        // theta falls, so walk the lowest nev backwards
        write_values(ws, n, m, sigma, (want - nev..want).rev(), out);
        if !values_below_shift(&out.values, sigma) {
            return Shift::Refused;
        }
        self.stats.values_only = true;
        self.stats.shifted = true;
        self.stats.shift = sigma;
        ws.hint = self.stats.lanczos_steps.max(1);
        Shift::Solved
    }
}

/// The shifted solve's values are usable: finite, positive, below the shift (the inertia
/// counted them there) and ascending. The scalar and the batched solve apply the same test.
pub(super) fn values_below_shift(values: &[f64], sigma: f64) -> bool {
    !values
        .iter()
        .any(|v| !v.is_finite() || !(*v > 0.0 && *v < sigma))
        && !values.windows(2).any(|w| w[1] < w[0])
}
