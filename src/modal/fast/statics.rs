//! Static solves `K X = B` on the fast path's envelope: one LDLt of the K written through
//! [`FastSolver::prepared_buffers`], in buffers of its own, so the modal solve's factor and
//! results are untouched (the static response of docs/model.md Sect. 8, paper Eq. 30 with
//! the external forces F_s and no inertia).

use super::super::ModalError;
use super::FastSolver;
use crate::modal::PIVOT_RTOL;

impl FastSolver {
    /// The Gram matrix `G = B' K^-1 B` of `m` load columns for the K written through
    /// [`FastSolver::prepared_buffers`] (`b`: the columns one after another, `n` entries each,
    /// original numbering; overwritten): with `K = L D L'`, `G = Z' D^-1 Z` for `Z = L^-1 B`,
    /// so only forward substitutions run, each from its column's first non-zero row. For
    /// the tool point, `B = [J', f]` gives the compliance `J K^-1 J'` and the point's
    /// displacement `J K^-1 f` under a load `f` at once. `gram`: `m x m`, row-major. One
    /// LDLt of K per call, as [`FastSolver::solve_static_prepared`].
    pub fn static_gram_prepared(
        &mut self,
        b: &mut [f64],
        gram: &mut [f64],
    ) -> Result<(), ModalError> {
        let n = self.sym.n;
        if n == 0 || b.len() % n != 0 || gram.len() != (b.len() / n).pow(2) {
            return Err(ModalError::InvalidInput(
                "right-hand sides are not columns of length n, or the Gram matrix is not m x m",
            ));
        }
        if !b.iter().all(|v| v.is_finite()) {
            return Err(ModalError::NonFinite("K or the static load"));
        }
        self.factor_static()?;
        let m = b.len() / n;
        let ws = &mut self.ws;
        let perm = &self.sym.perm;
        for col in b.chunks_exact_mut(n) {
            for (x, &old) in ws.sx.iter_mut().zip(perm) {
                *x = col[old];
            }
            let start = ws.sx.iter().position(|&v| v != 0.0).unwrap_or(n);
            self.sym.env.unit_forward_from(&ws.sfac, &mut ws.sx, start);
            // the column now holds z in the envelope's order (only dot products follow)
            col.copy_from_slice(&ws.sx);
        }
        for i in 0..m {
            for j in i..m {
                let (zi, zj) = (&b[i * n..(i + 1) * n], &b[j * n..(j + 1) * n]);
                let g: f64 = zi
                    .iter()
                    .zip(zj)
                    .zip(&ws.sdinv)
                    .map(|((a, c), d)| a * c * d)
                    .sum();
                gram[i * m + j] = g;
                gram[j * m + i] = g;
            }
        }
        Ok(())
    }

    /// One LDLt of the prepared K into the static buffers; `Err` unless every pivot is
    /// positive.
    fn factor_static(&mut self) -> Result<(), ModalError> {
        let n = self.sym.n;
        if !self.ws.kenv.iter().all(|v| v.is_finite()) {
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
            Ok(0) => Ok(()),
            Ok(_) | Err(_) => {
                let i = match neg {
                    Err(i) => i,
                    // the first negative pivot
                    Ok(_) => ws.sdinv.iter().position(|&d| d < 0.0).unwrap_or(0),
                };
                Err(ModalError::NotPositiveDefinite {
                    matrix: "K",
                    pivot: self.sym.perm[i],
                })
            }
        }
    }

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
        if !b.iter().all(|v| v.is_finite()) {
            return Err(ModalError::NonFinite("K or the static load"));
        }
        self.factor_static()?;
        let ws = &mut self.ws;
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

#[cfg(test)]
mod tests {
    use super::super::FastOptions;
    use super::*;
    use crate::modal::testgen::random_frame;

    /// Against a dense reference (faer's LU of the same K): the solve of
    /// [`FastSolver::solve_static_prepared`] satisfies `K x = b` and the Gram matrix of
    /// [`FastSolver::static_gram_prepared`] is `B' x` for loads on a few coordinates (zero
    /// before them, so the skipped forward rows are exercised) and a full one; random frames.
    #[test]
    fn static_solve_and_gram_match_a_dense_solve() {
        for seed in 0..4u64 {
            let (k, m) = random_frame(seed, 22, 3, 1).assemble();
            let n = k.n();
            let mut s = FastSolver::with_options(&k, &m, FastOptions::default()).unwrap();
            let kd = k.to_dense();
            let mut cols = vec![0.0; 3 * n];
            cols[n - 1] = 1.0; // the last coordinate alone
            cols[n + n / 2] = 2.0;
            cols[n + n / 2 + 1] = -1.0;
            for (i, v) in cols[2 * n..].iter_mut().enumerate() {
                *v = ((i * 7 + 3) % 11) as f64 - 5.0;
            }
            let load = |s: &mut FastSolver| {
                let sym = s.sym.clone();
                let (kb, mb) = s.prepared_buffers(1);
                sym.scatter(&k, &sym.k_rp, &sym.k_ci, &sym.k_map, kb)
                    .unwrap();
                sym.scatter(&m, &sym.m_rp, &sym.m_ci, &sym.m_map, mb)
                    .unwrap();
            };
            load(&mut s);
            let mut x = cols.clone();
            s.solve_static_prepared(&mut x).unwrap();
            for c in 0..3 {
                let (b, xc) = (&cols[c * n..(c + 1) * n], &x[c * n..(c + 1) * n]);
                for i in 0..n {
                    let r: f64 = (0..n).map(|j| kd[(i, j)] * xc[j]).sum::<f64>() - b[i];
                    let size: f64 =
                        (0..n).map(|j| (kd[(i, j)] * xc[j]).abs()).sum::<f64>() + b[i].abs();
                    assert!(
                        r.abs() <= 1e-9 * size,
                        "seed {seed} col {c} row {i}: {r} of {size}"
                    );
                }
            }
            let mut z = cols.clone();
            let mut g = [0.0; 9];
            s.static_gram_prepared(&mut z, &mut g).unwrap();
            for i in 0..3 {
                for j in 0..3 {
                    let want: f64 = (0..n).map(|q| cols[i * n + q] * x[j * n + q]).sum();
                    assert!(
                        (g[i * 3 + j] - want).abs() <= 1e-9 * want.abs().max(1e-30),
                        "seed {seed} ({i}, {j}): {} vs {want}",
                        g[i * 3 + j]
                    );
                }
            }
        }
    }
}
