//! Static solves `K X = B` on the fast path's envelope: one LDLt of the K written through
//! [`FastSolver::prepared_buffers`], in buffers of its own, so the modal solve's factor and
//! results are untouched (the static response of docs/model.md Sect. 8, paper Eq. 30 with
//! the external forces F_s and no inertia).

use super::super::ModalError;
use super::FastSolver;
use crate::modal::PIVOT_RTOL;

impl FastSolver {
    /// Solve `K X = B` in place for the K written through [`FastSolver::prepared_buffers`]:
    /// `b` holds the right-hand sides column after column (`n` entries each, original
    /// numbering) and receives the solutions. One LDLt of K per call (a Cholesky in all but the
    /// square roots; every pivot must be positive), in the solver's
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
        // The blocked LDLt kernel of the shifted solves (about twice as fast as the plain
        // Cholesky); K is positive definite exactly when no pivot is negative or tiny.
        let mut growth = 0.0;
        let neg =
            self.sym
                .env
                .ldlt_inertia_rtol(&mut ws.sfac, &mut ws.sdinv, PIVOT_RTOL, &mut growth);
        match neg {
            Ok(0) => {}
            Ok(_) | Err(_) => {
                let i = match neg {
                    Err(i) => i,
                    // the first negative pivot
                    Ok(_) => ws.sdinv.iter().position(|&d| d < 0.0).unwrap_or(0),
                };
                return Err(ModalError::NotPositiveDefinite {
                    matrix: "K",
                    pivot: self.sym.perm[i],
                });
            }
        }
        let perm = &self.sym.perm;
        for col in b.chunks_exact_mut(n) {
            for (x, &old) in ws.sx.iter_mut().zip(perm) {
                *x = col[old];
            }
            self.sym.env.ldlt_solve(&ws.sfac, &ws.sdinv, &mut ws.sx);
            for (&x, &old) in ws.sx.iter().zip(perm) {
                col[old] = x;
            }
        }
        Ok(())
    }
}
