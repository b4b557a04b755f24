//! Fast path of the modal solve: the lowest eigenvalues (and vectors) of `K x = lambda M x`
//! by shift-invert Lanczos on an envelope factorization, for the sparse, banded matrices of a
//! frame. Every room holds one step:
//!
//! * `symbolic.rs`: the analysis of the sparsity pattern (RCM ordering, envelope, scatter maps,
//!   CSR copies for the products), once per pattern;
//! * `workspace.rs`: the numeric buffers (factor, Krylov basis, locked pairs), reused across
//!   solves so that a solve allocates nothing;
//! * `lanczos.rs`: one Lanczos round on `K^-1 M` (or `-(K - sigma M)^-1 M`) in the M-inner
//!   product with full reorthogonalisation, and its convergence tests on the tridiagonal;
//! * `pairs.rs`: the full solve: restarted rounds with locking, Ritz vectors, Rayleigh-Ritz on
//!   (K, M), the true-residual gate;
//! * `shifted.rs`: eigenvalues from one LDLt of `K - sigma M`, whose inertia counts them;
//! * `statics.rs`: static solves `K X = B` on a Cholesky of the same envelope (the tool-point
//!   compliance);
//! * `sturm.rs`: the Sturm-sequence (inertia) check that no eigenvalue below the returned ones
//!   was missed (exactly repeated pairs, mode crossings with warm starts).
//!
//! What a solve returns is the [`SolveMode`] it is given (or, for the shifted solve, its own
//! method): the solver keeps no mode between calls.

mod batch;
mod lanczos;
mod pairs;
mod shifted;
mod statics;
mod sturm;
mod symbolic;
#[cfg(test)]
mod tests;
mod workspace;

pub use batch::LaneShift;
pub use shifted::{Shift, SHIFT_EXTRA};
pub use symbolic::Symbolic;
pub use workspace::Workspace;

use std::sync::Arc;

use super::{FastEigen, ModalError};
use crate::linalg::SymSparse;

/// What a solve returns and how it is checked.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SolveMode {
    /// The lowest eigenpairs with M-orthonormal vectors: Ritz vectors, Rayleigh-Ritz on (K, M),
    /// the true-residual gate, and the Sturm check that no eigenvalue below them was missed.
    Pairs,
    /// The lowest eigenvalues: when the first Lanczos round converges, `lambda_i = 1/theta_i`
    /// straight from its tridiagonal `T_m`, the count confirmed by the Sturm check, without
    /// forming Ritz vectors. Ritz values of a converged pair are accurate to
    /// `(tol theta)^2 / gap` (Parlett, *The Symmetric Eigenvalue Problem*, Thm. 11.7.1), far
    /// below the 1e-9 the frequency path needs. Any other outcome (no convergence in one
    /// round, a Sturm miss) falls back to the [`SolveMode::Pairs`] solve, whose vectors are
    /// then returned too; otherwise `vectors` is `n x 0` and `residuals` holds the Lanczos
    /// estimates.
    Values,
    /// As [`SolveMode::Values`] without the Sturm check (one LDLt fewer): one copy of an exactly
    /// repeated pair may be missed. Only for guesses that something else certifies (the
    /// home-pose shifts, where each pose's inertia count checks its own solve).
    Hints,
}

impl SolveMode {
    /// Eigenvalues only: vectors need not be formed.
    fn values(self) -> bool {
        self != SolveMode::Pairs
    }
    /// The Sturm check runs.
    fn sturm(self) -> bool {
        self != SolveMode::Hints
    }
}

/// Tuning knobs of the fast solver, fixed when it is made (what a solve returns is its
/// [`SolveMode`] argument).
#[derive(Clone, Debug)]
pub struct FastOptions {
    /// Lanczos convergence: `|beta_m s_m,i| <= tol * theta_i` (relative
    /// residual of the shift-inverted operator, = `||K^-1 r||_M`).
    pub tol: f64,
    /// Sanity gate on the true relative residual
    /// `||K x - lambda M x|| / (lambda ||M x||) <= residual_tol` (its
    /// rounding floor is ~ eps ||K|| / lambda, up to ~1e-8 on refined meshes,
    /// so accuracy is governed by `tol`; the value is reported in
    /// `FastEigen::residuals`).
    pub residual_tol: f64,
    /// Factor M too, to report an indefinite M with its pivot
    /// (otherwise only detected through negative Lanczos M-norms).
    pub check_mass: bool,
    /// Maximum Krylov dimension per round (0: automatic `max(3 nev, nev + 24)`).
    pub max_krylov: usize,
    /// Maximum number of Lanczos rounds (restarts) per solve.
    pub max_rounds: usize,
    /// Final polish: one inverse-iteration step `x <- K^-1 M x` on the
    /// accepted vectors plus Rayleigh–Ritz (damps high-mode error: the true
    /// 2-norm residual drops from ~1e-7 to ~1e-11 on stiff frames).
    pub polish: bool,
}

impl Default for FastOptions {
    fn default() -> Self {
        FastOptions {
            tol: 1e-11,
            residual_tol: 1e-6,
            check_mass: true,
            max_krylov: 0,
            max_rounds: 12,
            polish: true,
        }
    }
}

/// Counters of the last solve.
#[derive(Clone, Copy, Debug, Default)]
pub struct SolveStats {
    /// Lanczos steps (operator applications), all rounds.
    pub lanczos_steps: usize,
    /// Lanczos rounds (1 = no restart).
    pub rounds: usize,
    /// Sturm checks that revealed missed eigenvalues.
    pub sturm_misses: usize,
    /// Convergence checks (tridiagonal QL runs).
    pub checks: usize,
    /// The eigenvalues came from the tridiagonal alone ([`SolveMode::Values`]).
    pub values_only: bool,
    /// ... of the shifted operator ([`FastSolver::solve_shifted_into`]).
    pub shifted: bool,
    /// That operator's shift sigma (0 when not shifted).
    pub shift: f64,
}

/// Fast solver: cached [`Symbolic`] + [`Workspace`].
#[derive(Clone, Debug)]
pub struct FastSolver {
    sym: Arc<Symbolic>,
    ws: Workspace,
    opts: FastOptions,
    stats: SolveStats,
}

impl FastSolver {
    /// Analyse the pattern of (K, M) with default options.
    pub fn new(k: &SymSparse, m: &SymSparse) -> Result<FastSolver, ModalError> {
        Self::with_options(k, m, FastOptions::default())
    }
    /// Analyse the pattern of (K, M).
    pub fn with_options(
        k: &SymSparse,
        m: &SymSparse,
        opts: FastOptions,
    ) -> Result<FastSolver, ModalError> {
        let sym = Symbolic::new(k, m)?;
        Ok(Self::from_symbolic(sym, opts))
    }
    /// Reuse an existing analysis.
    pub fn from_symbolic(sym: Symbolic, opts: FastOptions) -> FastSolver {
        Self::from_shared(Arc::new(sym), opts)
    }
    /// Share an existing analysis (one per design, read by every thread's solver).
    pub fn from_shared(sym: Arc<Symbolic>, opts: FastOptions) -> FastSolver {
        FastSolver {
            sym,
            ws: Workspace::default(),
            opts,
            stats: SolveStats::default(),
        }
    }
    /// [`FastSolver::from_shared`] with buffers of an earlier solver
    /// ([`FastSolver::into_workspace`]): they are resized as needed and every solve writes
    /// what it reads, so the results are those of fresh buffers (the same holds for one
    /// solver's successive solves).
    pub fn from_shared_with(
        sym: Arc<Symbolic>,
        opts: FastOptions,
        mut ws: Workspace,
    ) -> FastSolver {
        ws.hint = 0;
        FastSolver {
            sym,
            ws,
            opts,
            stats: SolveStats::default(),
        }
    }
    /// The solver's buffers, for [`FastSolver::from_shared_with`].
    pub fn into_workspace(self) -> Workspace {
        self.ws
    }
    /// The pattern analysis.
    pub fn symbolic(&self) -> &Symbolic {
        &self.sym
    }
    /// The tuning knobs it was made with.
    pub fn options(&self) -> &FastOptions {
        &self.opts
    }
    /// Counters of the last solve.
    pub fn stats(&self) -> SolveStats {
        self.stats
    }
    /// Forget what earlier solves taught the solver (the Krylov-size hint), so that the next
    /// solve gives the same bits as on a fresh solver.
    pub fn reset_history(&mut self) {
        self.ws.hint = 0;
    }

    /// Lowest `nev` eigenvalues of `K x = lambda M x`, with vectors as `mode` says; `warm`: a
    /// previous solution (e.g. the neighbouring pose) whose vectors seed the Krylov space.
    pub fn solve(
        &mut self,
        k: &SymSparse,
        m: &SymSparse,
        nev: usize,
        mode: SolveMode,
        warm: Option<&FastEigen>,
    ) -> Result<FastEigen, ModalError> {
        let mut out = FastEigen::empty();
        self.solve_into(k, m, nev, mode, warm, &mut out)?;
        Ok(out)
    }

    /// As [`FastSolver::solve`], writing into `out` (reuses its storage:
    /// no heap allocation once `out` and the workspace have the right size).
    pub fn solve_into(
        &mut self,
        k: &SymSparse,
        m: &SymSparse,
        nev: usize,
        mode: SolveMode,
        warm: Option<&FastEigen>,
        out: &mut FastEigen,
    ) -> Result<(), ModalError> {
        let n = self.sym.n;
        if k.n() != n || m.n() != n {
            return Err(ModalError::InvalidInput(
                "matrix size differs from the Symbolic analysis",
            ));
        }
        if nev == 0 || nev > n {
            return Err(ModalError::InvalidInput("nev must be in 1..=n"));
        }
        if !k.all_finite() || !m.all_finite() {
            return Err(ModalError::NonFinite("K, M or eigenpairs"));
        }
        self.load(k, m, nev)?;
        self.solve_loaded(Some(k), nev, mode, warm, out)
    }

    /// Scatter K and M into the envelope workspace (and M into its CSR copy when the pattern
    /// is the analysed one), with room for `want` pairs.
    fn load(&mut self, k: &SymSparse, m: &SymSparse, want: usize) -> Result<(), ModalError> {
        let opts = self.opts.clone();
        self.ws.ensure(&self.sym, want, &opts);
        let sym = &self.sym;
        let ws = &mut self.ws;
        sym.scatter(k, &sym.k_rp, &sym.k_ci, &sym.k_map, &mut ws.kenv)?;
        sym.scatter(m, &sym.m_rp, &sym.m_ci, &sym.m_map, &mut ws.menv)?;
        ws.csr = sym.matches(k, m);
        if ws.csr {
            // K's copy only when Ritz vectors are formed (not on the values-only path)
            sym.mc.fill(m.values(), &mut ws.mval);
        }
        Ok(())
    }

    /// The envelope-ordered value arrays of K and M (lower triangle, positions from
    /// [`Symbolic::k_positions`]), for an assembly that writes them directly; then
    /// [`FastSolver::solve_prepared_into`] or [`FastSolver::solve_shifted_prepared`].
    /// The matrix products then run on the envelope (no CSR copy).
    pub fn prepared_buffers(&mut self, want: usize) -> (&mut [f64], &mut [f64]) {
        let opts = self.opts.clone();
        let want = (want + SHIFT_EXTRA).min(self.sym.n).max(1);
        self.ws.ensure(&self.sym, want, &opts);
        self.ws.csr = false;
        (&mut self.ws.kenv, &mut self.ws.menv)
    }

    /// Cholesky of the M written through [`FastSolver::prepared_buffers`] (into the factor
    /// buffer, M itself is kept): `Err(NotPositiveDefinite)` with the original pivot if M is
    /// not positive definite. (The frequency path checks M once per design with this instead
    /// of at every pose; see [`FastOptions::check_mass`].)
    pub fn check_mass_prepared(&mut self) -> Result<(), ModalError> {
        let ws = &mut self.ws;
        ws.lenv.copy_from_slice(&ws.menv);
        self.sym.cholesky("M", &mut ws.lenv, &mut ws.dinv)
    }

    fn prepared_finite(&self) -> bool {
        self.ws
            .kenv
            .iter()
            .chain(&self.ws.menv)
            .all(|v| v.is_finite())
    }

    /// [`FastSolver::solve_into`] on the matrices written through
    /// [`FastSolver::prepared_buffers`] (cold start).
    pub fn solve_prepared_into(
        &mut self,
        nev: usize,
        mode: SolveMode,
        out: &mut FastEigen,
    ) -> Result<(), ModalError> {
        if nev == 0 || nev > self.sym.n {
            return Err(ModalError::InvalidInput("nev must be in 1..=n"));
        }
        if !self.prepared_finite() {
            return Err(ModalError::NonFinite("K, M or eigenpairs"));
        }
        let opts = self.opts.clone();
        self.ws.ensure(&self.sym, nev, &opts);
        self.ws.csr = false;
        self.solve_loaded(None, nev, mode, None, out)
    }
}
