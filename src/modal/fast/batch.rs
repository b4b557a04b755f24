//! The shifted solve of [`super::shifted`] on [`LANES`] matrix pairs of one pattern at once
//! (the poses of a design): one LDLt of `K - sigma M` per lane and the Lanczos rounds in
//! lockstep, every envelope kernel and vector operation on the lanes together
//! ([`crate::linalg::lanes`]), each lane's tests (inertia, growth, convergence on its own
//! tridiagonal, the checks on its values) by the scalar code on that lane's numbers. Every
//! lane's arithmetic is the scalar solve's, operation for operation, so a lane's values have
//! the bits of [`FastSolver::solve_shifted_prepared`] on its pair; where the scalar round
//! would leave its plain path (a start vector to redraw, a Lanczos breakdown: never seen on
//! the mechanism) the lane says so ([`LaneShift::Scalar`]) and its caller solves it with the
//! scalar solver. What the lanes buy is one instruction for four poses: the scalar kernels'
//! sums are sequential and leave nothing to vectorise within one matrix.

use super::super::{FastEigen, ModalError};
use super::lanczos::{beyond_rounding, converged_values, write_values, REORTH_RATIO2};
use super::shifted::{values_below_shift, SHIFT_GROWTH, SHIFT_PIVOT_RTOL};
use super::symbolic::Symbolic;
use super::workspace::Workspace;
use super::{FastSolver, Shift, SHIFT_EXTRA};
use crate::linalg::lanes::{self, Lanes, Portable, Simd, LANES};

const ZERO: Lanes = [0.0; LANES];

/// Buffers of the batched solve: the lanes' K, M, factor and Krylov bases, interleaved.
#[derive(Clone, Debug, Default)]
pub(crate) struct LaneBuffers {
    k: Vec<Lanes>,
    m: Vec<Lanes>,
    l: Vec<Lanes>,
    dinv: Vec<Lanes>,
    q: Vec<Lanes>,
    p: Vec<Lanes>,
    w: Vec<Lanes>,
    pw: Vec<Lanes>,
    w2: Vec<Lanes>,
    pw2: Vec<Lanes>,
    alpha: Vec<Lanes>,
    beta: Vec<Lanes>,
    coef: Vec<Lanes>,
}

impl LaneBuffers {
    fn ensure(&mut self, e: usize, n: usize, cap: usize) {
        let size = |v: &mut Vec<Lanes>, len: usize| {
            if v.len() != len {
                *v = vec![ZERO; len];
            }
        };
        size(&mut self.k, e);
        size(&mut self.m, e);
        size(&mut self.l, e);
        size(&mut self.dinv, n);
        for v in [&mut self.w, &mut self.pw, &mut self.w2, &mut self.pw2] {
            size(v, n);
        }
        if self.q.len() < n * cap {
            self.q = vec![ZERO; n * cap];
            self.p = vec![ZERO; n * cap];
        }
        for v in [&mut self.alpha, &mut self.beta, &mut self.coef] {
            if v.len() < cap {
                *v = vec![ZERO; cap];
            }
        }
    }
}

/// How one lane of [`FastSolver::solve_shifted_lanes`] ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LaneShift {
    /// No shift was given for this lane.
    Idle,
    /// What [`FastSolver::solve_shifted_prepared`] returns on this lane's pair (the values of
    /// a [`Shift::Solved`] lane are in its `out`).
    Done(Shift),
    /// The scalar round leaves its plain path here (a start vector to redraw, a breakdown):
    /// solve this lane with the scalar solver.
    Scalar,
}

impl FastSolver {
    /// The pair written through [`FastSolver::prepared_buffers`] into lane `lane` of the
    /// batched solve.
    pub fn stash_lane(&mut self, lane: usize) {
        let (n, e, cap) = (self.sym.n, self.sym.env.len(), self.ws.cap);
        let ws = &mut self.ws;
        ws.lanes.ensure(e, n, cap);
        lanes::insert(&ws.kenv, lane, &mut ws.lanes.k);
        lanes::insert(&ws.menv, lane, &mut ws.lanes.m);
    }

    /// The lanes' K and M (envelope order, as [`FastSolver::prepared_buffers`] for `want`
    /// pairs) for an assembly that writes them directly (e.g.
    /// [`crate::fe::plan::AssemblyPlan::assemble_remapped_lanes`]).
    pub fn lane_buffers(&mut self, want: usize) -> (&mut [Lanes], &mut [Lanes]) {
        let _ = self.prepared_buffers(want);
        let (n, e, cap) = (self.sym.n, self.sym.env.len(), self.ws.cap);
        let lb = &mut self.ws.lanes;
        lb.ensure(e, n, cap);
        (&mut lb.k, &mut lb.m)
    }

    /// Lane `lane`'s pair back into the scalar solver's buffers, as
    /// [`FastSolver::prepared_buffers`] for `want` pairs would hold it after its assembly
    /// (for the solves a lane leaves to the scalar path).
    pub fn restore_lane(&mut self, lane: usize, want: usize) {
        let _ = self.prepared_buffers(want);
        let ws = &mut self.ws;
        lanes::extract(&ws.lanes.k, lane, &mut ws.kenv);
        lanes::extract(&ws.lanes.m, lane, &mut ws.menv);
    }

    /// [`FastSolver::solve_shifted_prepared`] on every lane stashed by
    /// [`FastSolver::stash_lane`] whose `sigma` is given, at once; lane `l`'s values into
    /// `out[l]`. The errors are the scalar solve's when any lane would give one (then no lane
    /// is solved: the caller solves them one by one and meets it there).
    pub fn solve_shifted_lanes(
        &mut self,
        nev: usize,
        sigma: [Option<f64>; LANES],
        out: &mut [FastEigen; LANES],
    ) -> Result<[LaneShift; LANES], ModalError> {
        let n = self.sym.n;
        self.stats = Default::default();
        // the scalar solve's Krylov limit: that of `prepared_buffers(nev)`
        let opts = self.opts.clone();
        let want = (nev + SHIFT_EXTRA).min(n).max(1);
        self.ws.ensure(&self.sym, want, &opts);
        self.ws.csr = false;
        if nev == 0 || nev >= n || self.ws.lcap < (nev + SHIFT_EXTRA).min(n) {
            return Err(ModalError::InvalidInput("nev must be in 1..n"));
        }
        if self.ws.lanes.k.len() != self.sym.env.len() {
            return Err(ModalError::InvalidInput("no pair stashed in the lanes"));
        }
        let (e, cap) = (self.sym.env.len(), self.ws.cap);
        self.ws.lanes.ensure(e, n, cap);
        let lb = &self.ws.lanes;
        for (l, s) in sigma.iter().enumerate() {
            if s.is_some() && !lb.k.iter().chain(&lb.m).all(|v| v[l].is_finite()) {
                return Err(ModalError::NonFinite("K, M or eigenpairs"));
            }
        }
        self.lanes_on_cpu(nev, sigma, out, true)
    }

    /// [`FastSolver::solve_shifted_lanes`] after its checks; `avx`: on AVX2 where the CPU has
    /// it (else the portable lanes, which give the same bits).
    fn lanes_on_cpu(
        &mut self,
        nev: usize,
        sigma: [Option<f64>; LANES],
        out: &mut [FastEigen; LANES],
        avx: bool,
    ) -> Result<[LaneShift; LANES], ModalError> {
        let tol = self.opts.tol;
        #[cfg(target_arch = "x86_64")]
        if let Some(avx) = lanes::Avx::detect().filter(|_| avx) {
            // SAFETY: the CPU has AVX2 (`detect`).
            return Ok(unsafe { lanes_avx2(avx, &self.sym, &mut self.ws, nev, sigma, tol, out) });
        }
        Ok(lanes_body(
            Portable,
            &self.sym,
            &mut self.ws,
            nev,
            sigma,
            tol,
            out,
        ))
    }
}

/// [`lanes_body`] compiled for AVX2 (four lanes to one instruction; no FMA, so the bits are
/// the portable build's).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn lanes_avx2(
    avx: lanes::Avx,
    sym: &Symbolic,
    ws: &mut Workspace,
    nev: usize,
    sigma: [Option<f64>; LANES],
    tol: f64,
    out: &mut [FastEigen; LANES],
) -> [LaneShift; LANES] {
    lanes_body(avx, sym, ws, nev, sigma, tol, out)
}

/// Lanes still in the Lanczos round.
type Live = [bool; LANES];

#[inline(always)]
fn lanes_body<S: Simd>(
    s: S,
    sym: &Symbolic,
    ws: &mut Workspace,
    nev: usize,
    sigma: [Option<f64>; LANES],
    tol: f64,
    out: &mut [FastEigen; LANES],
) -> [LaneShift; LANES] {
    let n = sym.n;
    let env = &sym.env;
    let mut res = [LaneShift::Idle; LANES];
    let mut live: Live = [false; LANES];
    let mut sig = [0.0; LANES];
    for l in 0..LANES {
        if let Some(s) = sigma[l] {
            if s > 0.0 && s.is_finite() {
                sig[l] = s;
                live[l] = true;
            } else {
                res[l] = LaneShift::Done(Shift::Refused);
            }
        }
    }
    if !live.iter().any(|&v| v) {
        return res;
    }
    // the scalar solve's start vector (the same for every lane)
    ws.rng = 0x1234_5678_9abc_def0;
    ws.random_fill();
    let lb = &mut ws.lanes;
    for ((a, k), m) in lb.l.iter_mut().zip(&lb.k).zip(&lb.m) {
        for l in 0..LANES {
            a[l] = k[l] - sig[l] * m[l];
        }
    }
    let mut growth = ZERO;
    let inertia = lanes::ldlt_inertia_rtol(
        s,
        env,
        &mut lb.l,
        &mut lb.dinv,
        SHIFT_PIVOT_RTOL,
        &mut growth,
    );
    let mut want = [0usize; LANES];
    for l in 0..LANES {
        if !live[l] {
            continue;
        }
        match inertia[l] {
            Ok(neg)
                if neg >= nev
                    && neg <= nev + SHIFT_EXTRA
                    && neg < n
                    && growth[l] <= SHIFT_GROWTH =>
            {
                want[l] = neg
            }
            Ok(neg) if growth[l] <= SHIFT_GROWTH && (neg < nev || neg > nev + SHIFT_EXTRA) => {
                res[l] = LaneShift::Done(Shift::Count(neg));
                live[l] = false;
            }
            _ => {
                res[l] = LaneShift::Done(Shift::Refused);
                live[l] = false;
            }
        }
    }
    if !live.iter().any(|&v| v) {
        return res;
    }
    for d in lb.dinv.iter_mut() {
        for v in d.iter_mut() {
            *v = -*v;
        }
    }
    // start direction: `start` (nothing to orthogonalise against), its M-image and M-norm
    for w in lb.w.iter_mut().zip(&ws.start) {
        *w.0 = [*w.1; LANES];
    }
    lanes::symv(s, env, &lb.m, &lb.w, &mut lb.pw);
    let b2 = s.get(lanes::dot(s, &lb.w, &lb.pw));
    let nn = crate::linalg::skyline::dot(&ws.start, &ws.start);
    for l in 0..LANES {
        if !live[l] {
            continue;
        }
        if b2[l] < 0.0 {
            // the scalar round's NotPositiveDefinite: the shifted solve refuses
            res[l] = LaneShift::Done(Shift::Refused);
            live[l] = false;
        } else if !(b2[l] > 0.0 && b2[l].is_finite() && nn > 0.0) {
            res[l] = LaneShift::Scalar;
            live[l] = false;
        }
    }
    let s0: Lanes = std::array::from_fn(|l| 1.0 / b2[l].sqrt());
    store_basis(s, lb, n, 0, &s0, &live);
    let cap = ws.cap.min(n);
    let mut anorm = ZERO;
    // the scalar round's first check: from the Krylov-size hint of earlier solves, if any
    // (a session resets it before every pose), else six steps past the wanted count
    let hint = ws.hint;
    let mut next_check: [usize; LANES] = std::array::from_fn(|l| {
        if hint == 0 {
            (want[l] + 6).min(cap)
        } else {
            hint.saturating_sub(2).max(want[l] + 2).min(cap)
        }
    });
    let mut j = 0;
    while j < cap && live.iter().any(|&v| v) {
        let lb = &mut ws.lanes;
        lb.w.copy_from_slice(&lb.p[j * n..(j + 1) * n]);
        lanes::ldlt_solve(s, env, &lb.l, &lb.dinv, &mut lb.w);
        let (mut alpha, ss) = reorth_pass(s, &lb.q, &lb.p, j + 1, n, &mut lb.w, &mut lb.coef);
        lanes::symv(s, env, &lb.m, &lb.w, &mut lb.pw);
        let mut b2 = s.get(lanes::dot(s, &lb.w, &lb.pw));
        let again: Live = std::array::from_fn(|l| live[l] && !(b2[l] * REORTH_RATIO2 >= ss[l]));
        if again.iter().any(|&v| v) {
            lb.w2.copy_from_slice(&lb.w);
            let (a2, _) = reorth_pass(s, &lb.q, &lb.p, j + 1, n, &mut lb.w2, &mut lb.coef);
            lanes::symv(s, env, &lb.m, &lb.w2, &mut lb.pw2);
            let b2b = s.get(lanes::dot(s, &lb.w2, &lb.pw2));
            for l in (0..LANES).filter(|&l| again[l]) {
                for (w, w2) in lb.w.iter_mut().zip(&lb.w2) {
                    w[l] = w2[l];
                }
                for (w, w2) in lb.pw.iter_mut().zip(&lb.pw2) {
                    w[l] = w2[l];
                }
                alpha[l] += a2[l];
                b2[l] = b2b[l];
            }
        }
        let m = j + 1;
        let mut scale = ZERO;
        for l in 0..LANES {
            if !live[l] {
                continue;
            }
            lb.alpha[j][l] = alpha[l];
            anorm[l] = anorm[l].max(alpha[l].abs());
            if !b2[l].is_finite() || b2[l] < -1e-12 * anorm[l] * anorm[l] {
                res[l] = LaneShift::Done(Shift::Refused);
                live[l] = false;
                continue;
            }
            let beta = b2[l].max(0.0).sqrt();
            lb.beta[j][l] = beta;
            if m == cap {
                res[l] = LaneShift::Done(Shift::Refused);
                live[l] = false;
                continue;
            }
            if beta <= 1e-13 * anorm[l] {
                res[l] = LaneShift::Scalar;
                live[l] = false;
                continue;
            }
            scale[l] = 1.0 / beta;
        }
        store_basis(s, lb, n, m, &scale, &live);
        for l in 0..LANES {
            if !live[l] || m < next_check[l] || m < want[l] {
                continue;
            }
            // this lane's tridiagonal into the scalar buffers, tested by the scalar code
            for t in 0..m {
                ws.alpha[t] = ws.lanes.alpha[t][l];
                ws.beta[t] = ws.lanes.beta[t][l];
            }
            ws.shift = sig[l];
            let done = converged_values(ws, m, want[l], tol, sig[l]);
            if done == Some(true) {
                res[l] = LaneShift::Done(finish(ws, n, m, want[l], nev, sig[l], &mut out[l]));
                live[l] = false;
            } else if done.is_some() && beyond_rounding(ws, m, want[l], tol) {
                res[l] = LaneShift::Done(Shift::Refused);
                live[l] = false;
            } else {
                next_check[l] = m + 1;
            }
            ws.shift = 0.0;
        }
        j += 1;
    }
    for l in 0..LANES {
        if live[l] {
            // the Krylov limit without convergence
            res[l] = LaneShift::Done(Shift::Refused);
        }
    }
    ws.shift = 0.0;
    ws.hint = 0;
    res
}

/// The scalar solve's end on a converged lane (its tridiagonal's eigenvalues in `ws`).
fn finish(
    ws: &Workspace,
    n: usize,
    m: usize,
    want: usize,
    nev: usize,
    sigma: f64,
    out: &mut FastEigen,
) -> Shift {
    if m <= want {
        return Shift::Refused;
    }
    write_values(ws, n, m, sigma, (want - nev..want).rev(), out);
    if !values_below_shift(&out.values, sigma) {
        return Shift::Refused;
    }
    Shift::Solved
}

/// Lanczos vector `j` = `scale w`, its M-image `scale pw` (lanes that are not live get
/// values nobody reads).
#[inline(always)]
fn store_basis<S: Simd>(
    s: S,
    lb: &mut LaneBuffers,
    n: usize,
    j: usize,
    scale: &Lanes,
    live: &Live,
) {
    let _ = live;
    let (q, p) = (&mut lb.q[j * n..(j + 1) * n], &mut lb.p[j * n..(j + 1) * n]);
    let c = s.load(scale);
    for i in 0..n {
        s.store(&mut q[i], s.mul(s.load(&lb.w[i]), c));
        s.store(&mut p[i], s.mul(s.load(&lb.pw[i]), c));
    }
}

/// The scalar `reorth_pass` (no locked vectors) on every lane: one classical Gram-Schmidt
/// pass against the first `j` Lanczos vectors; the coefficient on vector `j - 1` and the sum
/// of the squared coefficients.
#[inline(always)]
fn reorth_pass<S: Simd>(
    s: S,
    q: &[Lanes],
    p: &[Lanes],
    j: usize,
    n: usize,
    v: &mut [Lanes],
    coef: &mut [Lanes],
) -> (Lanes, Lanes) {
    let mut ss = s.zero();
    for i in 0..j {
        let a = lanes::dot(s, &p[i * n..(i + 1) * n], v);
        s.store(&mut coef[i], a);
        ss = s.add(ss, s.mul(a, a));
    }
    for i in 0..j {
        let c: Lanes = coef[i].map(|x| -x);
        lanes::axpy(s, s.load(&c), &q[i * n..(i + 1) * n], v);
    }
    (if j > 0 { coef[j - 1] } else { ZERO }, s.get(ss))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::linalg::{SymSparse, TripletMode};
    use crate::modal::testgen::random_frame;
    use crate::modal::SolveMode;

    /// Lane `l`'s pair: `K (1 + 0.15 l)`, `M` (the same pattern, eigenvalues scaled).
    fn stash(s: &mut FastSolver, k: &SymSparse, m: &SymSparse, nev: usize) {
        let sym = s.sym.clone();
        for l in 0..LANES {
            let mut kl = k.clone();
            kl.values_mut()
                .iter_mut()
                .for_each(|v| *v *= 1.0 + 0.15 * l as f64);
            let (kb, mb) = s.prepared_buffers(nev);
            sym.scatter(&kl, &sym.k_rp, &sym.k_ci, &sym.k_map, kb)
                .unwrap();
            sym.scatter(m, &sym.m_rp, &sym.m_ci, &sym.m_map, mb)
                .unwrap();
            s.stash_lane(l);
        }
    }

    /// Each lane ends as the scalar shifted solve does on its pair: the same outcome and, when
    /// solved, the same bits; or it says the scalar solve must take it (`Scalar`). Portable
    /// and AVX2 lanes alike.
    fn lanes_match_scalar(
        s: &mut FastSolver,
        nev: usize,
        sigma: [Option<f64>; LANES],
    ) -> Vec<LaneShift> {
        let mut seen = Vec::new();
        for avx in [false, true] {
            let mut out = std::array::from_fn(|_| FastEigen::empty());
            s.reset_history();
            let res = s.lanes_on_cpu(nev, sigma, &mut out, avx).unwrap();
            for l in 0..LANES {
                let Some(sg) = sigma[l] else {
                    assert_eq!(res[l], LaneShift::Idle);
                    continue;
                };
                s.restore_lane(l, nev);
                s.reset_history();
                let mut o1 = FastEigen::empty();
                let want = s.solve_shifted_prepared(nev, sg, &mut o1).unwrap();
                match res[l] {
                    LaneShift::Done(got) => {
                        assert_eq!(got, want, "lane {l}, avx {avx}");
                        if got == Shift::Solved {
                            let bits =
                                |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                            assert_eq!(bits(&out[l].values), bits(&o1.values), "lane {l}");
                            assert_eq!(bits(&out[l].residuals), bits(&o1.residuals), "lane {l}");
                        }
                    }
                    LaneShift::Scalar => {}
                    LaneShift::Idle => panic!("lane {l} idle with a shift"),
                }
                seen.push(res[l]);
            }
        }
        seen
    }

    /// Self-consistency on random frames (121 coordinates): lanes with one shift and with
    /// their own, solved and declined by the count, idle lanes.
    #[test]
    fn lanes_end_as_the_scalar_shifted_solve() {
        let mut seen = Vec::new();
        for seed in 0..6u64 {
            let (k, m) = random_frame(seed, 22, 3, 1).assemble();
            let mut s =
                FastSolver::with_options(&k, &m, crate::analysis::FastModel::default_options())
                    .unwrap();
            let base = s.solve(&k, &m, 7, SolveMode::Values, None).unwrap().values;
            for nev in [1usize, 2, 4] {
                stash(&mut s, &k, &m, nev);
                let mid = 0.5 * (base[nev - 1] + base[nev]);
                seen.extend(lanes_match_scalar(&mut s, nev, [Some(mid); LANES]));
                let own: [Option<f64>; LANES] =
                    std::array::from_fn(|l| (l != 2).then(|| mid * (1.0 + 0.15 * l as f64)));
                seen.extend(lanes_match_scalar(&mut s, nev, own));
                seen.extend(lanes_match_scalar(
                    &mut s,
                    nev,
                    [Some(base[0] * 0.5), None, Some(-1.0), Some(base[6] * 1.01)],
                ));
            }
        }
        assert!(seen.contains(&LaneShift::Done(Shift::Solved)));
        assert!(seen
            .iter()
            .any(|r| matches!(r, LaneShift::Done(Shift::Count(_)))));
        assert!(seen.contains(&LaneShift::Done(Shift::Refused)));
    }

    /// A Krylov space that closes before the wanted values are found (two distinct
    /// eigenvalues, so it is two-dimensional): the scalar round draws a new direction, which
    /// the lanes leave to it (`Scalar`), on every lane.
    #[test]
    fn a_lanczos_breakdown_is_left_to_the_scalar_solve() {
        let n = 30;
        let diag = |f: &dyn Fn(usize) -> f64| {
            let t: Vec<(usize, usize, f64)> = (0..n).map(|i| (i, i, f(i))).collect();
            SymSparse::from_triplets(n, &t, TripletMode::OneTriangle).unwrap()
        };
        let k = diag(&|i| if i < 2 { 1.0 } else { 3.0 });
        let m = diag(&|_| 1.0);
        let mut s = FastSolver::with_options(&k, &m, crate::analysis::FastModel::default_options())
            .unwrap();
        stash(&mut s, &k, &m, 2);
        let seen = lanes_match_scalar(&mut s, 2, [Some(2.0); LANES]);
        assert!(seen.iter().all(|r| *r == LaneShift::Scalar), "{seen:?}");
    }
}
