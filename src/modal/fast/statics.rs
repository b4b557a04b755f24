//! Static solves `K X = B` on the fast path's envelope: one Cholesky of the K written through
//! [`FastSolver::prepared_buffers`], in buffers of its own, so the modal solve's factor and
//! results are untouched (the static response of docs/model.md Sect. 9, paper Eq. 30 with
//! the external forces F_s and no inertia).

use super::super::ModalError;
use super::FastSolver;

impl FastSolver {
    /// Solve `K X = B` in place for the K written through [`FastSolver::prepared_buffers`]:
    /// `b` holds the right-hand sides column after column (`n` entries each, original
    /// numbering) and receives the solutions. One Cholesky of K per call, in the solver's
    /// static buffers (allocated on first use, then reused); a K that is not positive definite
    /// (a mechanism that can move freely) is `Err(NotPositiveDefinite)` with the pivot, and a
    /// non-finite K or B is `Err(NonFinite)`.
    pub fn solve_static_prepared(&mut self, b: &mut [f64]) -> Result<(), ModalError> {
        let n = self.sym.n;
        if n == 0 || b.len() % n != 0 {
            return Err(ModalError::InvalidInput(
                "right-hand sides are not columns of length n",
            ));
        }
        if !b.iter().all(|v| v.is_finite()) || !self.ws.kenv.iter().all(|v| v.is_finite()) {
            return Err(ModalError::NonFinite("K or the static load"));
        }
        let ws = &mut self.ws;
        if ws.sfac.len() != ws.kenv.len() || ws.sx.len() != n {
            ws.sfac = vec![0.0; ws.kenv.len()];
            ws.sdinv = vec![0.0; n];
            ws.sx = vec![0.0; n];
        }
        ws.sfac.copy_from_slice(&ws.kenv);
        self.sym.cholesky("K", &mut ws.sfac, &mut ws.sdinv)?;
        let perm = &self.sym.perm;
        for col in b.chunks_exact_mut(n) {
            for (x, &old) in ws.sx.iter_mut().zip(perm) {
                *x = col[old];
            }
            self.sym.env.chol_solve(&ws.sfac, &ws.sdinv, &mut ws.sx);
            for (&x, &old) in ws.sx.iter().zip(perm) {
                col[old] = x;
            }
        }
        Ok(())
    }
}
