//! One Lanczos round on the factored operator, `K^-1 M` (Cholesky of K) or
//! `-(K - sigma M)^-1 M` (LDLt of the shifted matrix, see [`super::shifted`]), in the M-inner
//! product with full reorthogonalisation against the basis and the locked vectors; and the
//! convergence tests on its tridiagonal `T_m`: the residual estimate `|beta_m s_m,i|` and, for
//! eigenvalues only, the Kato-Temple bound.

use super::super::{FastEigen, ModalError};
use super::symbolic::{matv, Symbolic};
use super::workspace::Workspace;
use super::SolveStats;
use crate::linalg::skyline::{axpy, dot};
use crate::linalg::small_eigen::tql;

pub(super) struct RoundOut {
    pub(super) m: usize,
    /// The round stopped because the convergence test passed (`ws.td`, `ws.idx`, `ws.zrow`
    /// then hold the eigenvalues of `T_m`, their descending order and bottom components).
    pub(super) converged: bool,
}

/// M-orthogonalise `v` against locked vectors and the first `j` Lanczos
/// vectors (two passes of classical Gram–Schmidt, [`reorth_pass`]). Returns the coefficient on
/// Lanczos vector `j - 1` (for alpha) summed over passes.
#[allow(clippy::too_many_arguments)]
fn reorth(
    ws_q: &[f64],
    ws_p: &[f64],
    ly: &[f64],
    lmy: &[f64],
    nlock: usize,
    j: usize,
    n: usize,
    v: &mut [f64],
    coef: &mut [f64],
) -> f64 {
    let mut last = 0.0;
    for _pass in 0..2 {
        let (c, _) = reorth_pass(ws_q, ws_p, ly, lmy, nlock, j, n, v, coef);
        if j > 0 {
            last += c;
        }
    }
    last
}

/// One classical Gram–Schmidt pass of `v` (M-inner product) against the locked vectors and
/// the first `j` Lanczos vectors. Returns the coefficient on Lanczos vector `j - 1` and the
/// sum of the squared coefficients (the M-norm^2 removed from `v`).
#[allow(clippy::too_many_arguments)]
fn reorth_pass(
    ws_q: &[f64],
    ws_p: &[f64],
    ly: &[f64],
    lmy: &[f64],
    nlock: usize,
    j: usize,
    n: usize,
    v: &mut [f64],
    coef: &mut [f64],
) -> (f64, f64) {
    let mut ss = 0.0;
    for c in 0..nlock {
        let a = dot(&lmy[c * n..(c + 1) * n], v);
        ss += a * a;
        axpy(-a, &ly[c * n..(c + 1) * n], v);
    }
    for i in 0..j {
        let a = dot(&ws_p[i * n..(i + 1) * n], v);
        coef[i] = a;
        ss += a * a;
    }
    for i in 0..j {
        axpy(-coef[i], &ws_q[i * n..(i + 1) * n], v);
    }
    (if j > 0 { coef[j - 1] } else { 0.0 }, ss)
}

/// A second Gram–Schmidt pass is run when the first removed more than this factor (squared
/// M-norms) of what it left: the orthogonality lost in one classical pass is ~ eps times the
/// ratio ||v|| / ||v'||, so below 100 one pass keeps the basis orthogonal to ~1e-13
/// ("twice is enough" with a cheap Pythagorean test in place of an extra M-product).
pub(super) const REORTH_RATIO2: f64 = 1e4;

/// `ws.w` = `ws.start` M-orthogonalised against the locked vectors and the first `j` Lanczos
/// vectors, `ws.pw = M ws.w`; returns its squared M-norm.
pub(super) fn start_direction(sym: &Symbolic, ws: &mut Workspace, nlock: usize, j: usize) -> f64 {
    let n = ws.n;
    ws.w.copy_from_slice(&ws.start);
    reorth(
        &ws.q,
        &ws.p,
        &ws.ly,
        &ws.lmy,
        nlock,
        j,
        n,
        &mut ws.w,
        &mut ws.coef,
    );
    matv(
        &sym.mc, &ws.mval, ws.csr, &sym.env, &ws.menv, &ws.w, &mut ws.pw,
    );
    dot(&ws.w, &ws.pw)
}

/// Lanczos vector `j` = `s ws.w`, and its M-image `s ws.pw`.
fn store_basis(ws: &mut Workspace, j: usize, s: f64) {
    let n = ws.n;
    let (q, p) = (&mut ws.q[j * n..(j + 1) * n], &mut ws.p[j * n..(j + 1) * n]);
    for i in 0..n {
        q[i] = ws.w[i] * s;
        p[i] = ws.pw[i] * s;
    }
}

/// One Lanczos run from `ws.start`, deflated against the `nlock` locked vectors; `values`: the
/// round serves an eigenvalues-only solve (its convergence test is then [`converged_values`]).
pub(super) fn lanczos_round(
    sym: &Symbolic,
    ws: &mut Workspace,
    nlock: usize,
    want_new: usize,
    tol: f64,
    values: bool,
    stats: &mut SolveStats,
) -> Result<RoundOut, ModalError> {
    let env = &sym.env;
    let n = ws.n;
    let cap = ws.cap.min(n - nlock);
    // initial vector
    let mut tries = 0;
    loop {
        let b2 = start_direction(sym, ws, nlock, 0);
        let nn = dot(&ws.w, &ws.w);
        if b2 < 0.0 {
            return Err(ModalError::NotPositiveDefinite {
                matrix: "M",
                pivot: n,
            });
        }
        if b2 > 0.0 && b2.is_finite() && nn > 0.0 {
            store_basis(ws, 0, 1.0 / b2.sqrt());
            break;
        }
        tries += 1;
        if tries > 3 {
            return Err(ModalError::NonFinite("K, M or eigenpairs"));
        }
        ws.random_fill();
    }
    let mut anorm = 0.0f64;
    let mut m = 0;
    let mut next_check = ws.hint.saturating_sub(2).max(want_new + 2).min(cap);
    if ws.hint == 0 {
        // the shifted operator separates the wanted values better: check sooner
        let first = if ws.shift > 0.0 { 6 } else { 8 };
        next_check = (want_new + first).min(cap);
    }
    let mut j = 0;
    while j < cap {
        // w = K^-1 M q_j
        ws.w.copy_from_slice(&ws.p[j * n..(j + 1) * n]);
        if ws.shift > 0.0 {
            env.ldlt_solve(&ws.lenv, &ws.dinv, &mut ws.w);
        } else {
            env.chol_solve(&ws.lenv, &ws.dinv, &mut ws.w);
        }
        stats.lanczos_steps += 1;
        let (mut alpha, ss) = reorth_pass(
            &ws.q,
            &ws.p,
            &ws.ly,
            &ws.lmy,
            nlock,
            j + 1,
            n,
            &mut ws.w,
            &mut ws.coef,
        );
        matv(&sym.mc, &ws.mval, ws.csr, env, &ws.menv, &ws.w, &mut ws.pw);
        let mut b2 = dot(&ws.w, &ws.pw);
        if !(b2 * REORTH_RATIO2 >= ss) {
            let (a2, _) = reorth_pass(
                &ws.q,
                &ws.p,
                &ws.ly,
                &ws.lmy,
                nlock,
                j + 1,
                n,
                &mut ws.w,
                &mut ws.coef,
            );
            alpha += a2;
            matv(&sym.mc, &ws.mval, ws.csr, env, &ws.menv, &ws.w, &mut ws.pw);
            b2 = dot(&ws.w, &ws.pw);
        }
        ws.alpha[j] = alpha;
        anorm = anorm.max(alpha.abs());
        if !b2.is_finite() {
            return Err(ModalError::NonFinite("K, M or eigenpairs"));
        }
        if b2 < -1e-12 * anorm * anorm {
            return Err(ModalError::NotPositiveDefinite {
                matrix: "M",
                pivot: n,
            });
        }
        let beta = b2.max(0.0).sqrt();
        ws.beta[j] = beta;
        m = j + 1;
        if m == cap {
            break;
        }
        let breakdown = beta <= 1e-13 * anorm;
        if breakdown {
            ws.beta[j] = 0.0;
            // fresh random direction
            let mut ok = false;
            for _ in 0..3 {
                ws.random_fill();
                let b2 = start_direction(sym, ws, nlock, m);
                if b2 > 0.0 && b2.is_finite() {
                    store_basis(ws, m, 1.0 / b2.sqrt());
                    ok = true;
                    break;
                }
            }
            if !ok {
                break;
            }
        } else {
            store_basis(ws, m, 1.0 / beta);
        }
        if m >= next_check && m >= want_new {
            stats.checks += 1;
            // `Some(converged)` when the tridiagonal's eigenvalues were found
            let done = if values && nlock == 0 {
                converged_values(ws, m, want_new, tol, ws.shift)
            } else {
                Some(converged_est(ws, m, want_new, tol))
            };
            if done == Some(true) {
                return Ok(RoundOut { m, converged: true });
            }
            if done.is_some()
                && values
                && nlock == 0
                && ws.shift > 0.0
                && beyond_rounding(ws, m, want_new, tol)
            {
                // the shift sits so close to an eigenvalue that the values far below it can
                // never pass the test: stop now (the caller tries another shift) instead of
                // checking at every step up to the Krylov limit (~250 us a pose)
                return Ok(RoundOut {
                    m,
                    converged: false,
                });
            }
            next_check = m + 1;
        }
        j += 1;
    }
    Ok(RoundOut {
        m,
        converged: false,
    })
}

/// Convergence test of [`super::SolveMode::Values`]: the eigenvalue error bound of each
/// wanted Ritz value, `min(r_i, r_i^2 / gap_i)` with `r_i = |beta_m s_m,i|` and `gap_i` the
/// distance to the nearest other Ritz value less that one's `r_j` (Parlett, Thm. 11.7.1,
/// the Kato-Temple form), must be below `VALUES_RTOL theta_i`; the residual itself below
/// `tol_r theta_i` (`tol_r = max(tol, VALUES_RES_FLOOR)`) so that the gap is trusted only for
/// pairs that are already close.
/// `None` when the tridiagonal's eigenvalues could not be found (then `ws.td`, `ws.idx` hold
/// nothing to judge).
pub(super) fn converged_values(
    ws: &mut Workspace,
    m: usize,
    want: usize,
    tol: f64,
    sigma: f64,
) -> Option<bool> {
    if !ritz_bottom(ws, m) {
        return None;
    }
    let bl = ws.beta[m - 1];
    let tol_r = tol.max(VALUES_RES_FLOOR);
    // Shifted operator: no Ritz value is more accurate than the rounding in applying it,
    // ~ eps ||A||, and a shift near an eigenvalue makes ||A|| huge.
    let floor = if sigma > 0.0 {
        let anorm = ws.td[..m].iter().fold(0.0f64, |a, t| a.max(t.abs()));
        SHIFT_ROUNDING * f64::EPSILON * anorm
    } else {
        0.0
    };
    for r in 0..want.min(m) {
        let i = ws.idx[r];
        let th = ws.td[i];
        let ri = (bl * ws.zrow[i]).abs();
        if !(th > 0.0) || ri > tol_r * th {
            return Some(false);
        }
        let mut gap = f64::INFINITY;
        for (q, &j) in ws.idx[..m].iter().enumerate() {
            if q != r {
                gap = gap.min((th - ws.td[j]).abs() - (bl * ws.zrow[j]).abs());
            }
        }
        let bound = if gap > 0.0 { ri.min(ri * ri / gap) } else { ri };
        let bound = bound.max(floor);
        // error of lambda = sigma -+ 1/theta: bound / theta^2 (for sigma = 0 the test reads
        // bound <= VALUES_RTOL theta)
        let lam = lambda_of(th, sigma);
        if !(lam > 0.0) || bound > VALUES_RTOL * lam * th * th {
            return Some(false);
        }
    }
    Some(true)
}

/// A wanted Ritz pair has converged as far as its residual goes (`r_i <= tol_r theta_i`, as
/// in [`converged_values`]) but the shifted operator's rounding floor `SHIFT_ROUNDING eps
/// max|theta|` already exceeds the error allowed it (`VALUES_RTOL lambda theta^2`): the floor
/// only grows with the Krylov dimension, so that value cannot pass. Call right after
/// `converged_values` (it leaves the Ritz values in `ws.td`, their order in `ws.idx` and
/// bottom components in `ws.zrow`). Pairs still far from converged are not judged: their
/// Ritz values can be far below the eigenvalue they approach.
pub(super) fn beyond_rounding(ws: &Workspace, m: usize, want: usize, tol: f64) -> bool {
    let sigma = ws.shift;
    let bl = ws.beta[m - 1];
    let tol_r = tol.max(VALUES_RES_FLOOR);
    let anorm = ws.td[..m].iter().fold(0.0f64, |a, t| a.max(t.abs()));
    let floor = SHIFT_ROUNDING * f64::EPSILON * anorm;
    ws.idx[..want.min(m)].iter().any(|&i| {
        let th = ws.td[i];
        let ri = (bl * ws.zrow[i]).abs();
        let lam = lambda_of(th, sigma);
        th > 0.0 && lam > 0.0 && ri <= tol_r * th && floor > VALUES_RTOL * lam * th * th
    })
}

/// Eigenvalue of (K, M) from a Ritz value `theta` of the operator: `1/theta` for `K^-1 M`,
/// `sigma - 1/theta` for `-(K - sigma M)^-1 M`.
#[inline]
pub(super) fn lambda_of(theta: f64, sigma: f64) -> f64 {
    if sigma > 0.0 {
        sigma - 1.0 / theta
    } else {
        1.0 / theta
    }
}

/// Relative eigenvalue error bound of [`converged_values`] (of theta, hence of lambda):
/// four decades below the 1e-9 agreement with the dense oracle that the tests demand.
const VALUES_RTOL: f64 = 1e-13;
/// Residual a pair must reach before its gap-based bound is trusted.
const VALUES_RES_FLOOR: f64 = 1e-6;

/// Eigenvalues of `T_m` into `ws.td`, their descending order into `ws.idx`, the bottom
/// components of their eigenvectors into `ws.zrow` (QL tracking the last row only). False if
/// the QL iteration did not converge.
pub(super) fn ritz_bottom(ws: &mut Workspace, m: usize) -> bool {
    ws.td[..m].copy_from_slice(&ws.alpha[..m]);
    ws.te[..m - 1].copy_from_slice(&ws.beta[..m - 1]);
    ws.zrow[..m].iter_mut().for_each(|v| *v = 0.0);
    ws.zrow[m - 1] = 1.0;
    if !tql(&mut ws.td, &mut ws.te, m, &mut ws.zrow, 1) {
        return false;
    }
    let idx = &mut ws.idx[..m];
    for (i, v) in idx.iter_mut().enumerate() {
        *v = i;
    }
    let td = &ws.td;
    idx.sort_by(|&a, &b| td[b].total_cmp(&td[a]));
    true
}

/// Cheap convergence test on T_m: QL tracking the last eigenvector row.
fn converged_est(ws: &mut Workspace, m: usize, want: usize, tol: f64) -> bool {
    if !ritz_bottom(ws, m) {
        return false;
    }
    let bl = ws.beta[m - 1];
    for &i in ws.idx[..m].iter().take(want) {
        let th = ws.td[i];
        if !(th > 0.0) || (bl * ws.zrow[i]).abs() > tol * th {
            return false;
        }
    }
    true
}

/// Multiple of `eps ||A||` taken as the shifted operator's rounding floor in the convergence
/// test (tests with shifts 1e-7 and 1e-9 from an eigenvalue lost 1e-9 and 3e-8 of accuracy
/// without it).
const SHIFT_ROUNDING: f64 = 4.0;

/// The values-only result: `lambda` of the Ritz values `ws.idx[r]` for `r` in `ranks` (in that
/// order) from the tridiagonal of a converged `m`-step round, with the Lanczos estimates of
/// their relative error as residuals (`|beta_m s_m,i| / theta` for `K^-1 M`, divided by
/// `theta lambda` for the shifted operator); no vectors (`n x 0`).
pub(super) fn write_values(
    ws: &Workspace,
    n: usize,
    m: usize,
    sigma: f64,
    ranks: impl Iterator<Item = usize>,
    out: &mut FastEigen,
) {
    let bl = ws.beta[m - 1];
    if out.vectors.nrows() != n || out.vectors.ncols() != 0 {
        out.vectors = faer::Mat::zeros(n, 0);
    }
    out.values.clear();
    out.residuals.clear();
    for r in ranks {
        let i = ws.idx[r];
        let th = ws.td[i];
        let lam = lambda_of(th, sigma);
        let res = if sigma > 0.0 {
            (bl * ws.zrow[i]).abs() / (th * th * lam)
        } else {
            (bl * ws.zrow[i]).abs() / th
        };
        out.values.push(lam);
        out.residuals.push(res);
    }
}
