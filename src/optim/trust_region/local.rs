//! One local trust-region run as a state and a step (as argmin's solvers are): [`LocalRun`]
//! holds the interpolation set, the radii and the multipliers between iterations;
//! [`RunState::local_step`] is one iteration (a model step or a geometry step, and the
//! radius updates of `docs/optimiser.md`); [`RunState::local_run`] drives it to the end.

use super::geometry::{self, dist};
use super::model::Kkt;
use super::subproblem::{self, Feasible, StepSettings};
use super::{debug, reduce_rho, Models, RunState, YPoint};
use crate::optim::solver::Status;

/// How a local run ended.
pub(super) struct LocalEnd {
    pub(super) status: Status,
    /// Best feasible F of the run (NEG_INFINITY if none).
    pub(super) f: f64,
    pub(super) u: Option<Vec<f64>>,
}

/// A local run between iterations.
struct LocalRun {
    /// The interpolation set and its centre (the best feasible point).
    y: Vec<YPoint>,
    kopt: usize,
    /// The size the set is kept at.
    npt: usize,
    /// The resolution (reduced towards `rho_end`) and the trust radius (at least `rho`).
    rho: f64,
    rho_end: f64,
    delta: f64,
    /// The previous iteration's models (each model the least-change update of its own).
    old: Option<Models>,
    /// The previous QP's multipliers, summed per pose, and the mass's.
    mult: Vec<f64>,
    mu: f64,
    /// The best F of the run, and the iterations since it last rose.
    best_f: f64,
    stalled_for: usize,
    /// Poisedness repairs made at the current rho (at most n before it is reduced).
    repairs_at_rho: usize,
}

impl LocalRun {
    fn end_of(status: Status, y: &[YPoint]) -> LocalEnd {
        let centre = RunState::center(y);
        LocalEnd {
            status,
            f: centre.map_or(f64::NEG_INFINITY, |k| y[k].f),
            u: centre.map(|k| y[k].u.clone()),
        }
    }

    fn end(&self, status: Status) -> LocalEnd {
        Self::end_of(status, &self.y)
    }

    /// The previous multipliers per pose, onto this iteration's rows (a pair's weight on its
    /// lower branch: the first row of its pose).
    fn previous_multipliers(&self, row_pose: &[usize]) -> Vec<f64> {
        if self.mult.is_empty() {
            return vec![];
        }
        let mut seen = vec![false; self.mult.len()];
        row_pose
            .iter()
            .map(|&p| {
                if p < self.mult.len() && !seen[p] {
                    seen[p] = true;
                    self.mult[p]
                } else {
                    0.0
                }
            })
            .collect()
    }
}

impl RunState<'_, '_> {
    /// A step of `u` from the centre made acceptable: exactly feasible and geometrically
    /// possible (halved towards the centre until it is).
    fn acceptable(&self, uc: &[f64], d: &[f64]) -> Option<Vec<f64>> {
        let feas = self.feas();
        let mut t = 1.0;
        for _ in 0..20 {
            let ut: Vec<f64> = (0..self.n).map(|i| uc[i] + t * d[i]).collect();
            if let Some(u) = feas.restore(&ut) {
                if self.hard_ok(&u) && self.feasible(&u) {
                    return Some(u);
                }
            }
            t *= 0.5;
        }
        None
    }

    /// Evaluate a geometry point for slot `k` (`None`: append) as a probe.
    fn geometry_eval(
        &mut self,
        y: &mut Vec<YPoint>,
        kopt: &mut usize,
        k: Option<usize>,
        u: Vec<f64>,
    ) -> Result<(), Status> {
        let Some(rec) = self.eval_batch(std::slice::from_ref(&u), true).pop() else {
            return Err(self.stop_reason());
        };
        self.geometry_steps += 1;
        if debug() {
            eprintln!(
                "   geometry slot {:?}: F {:?} feasible {}",
                k, rec.objective, rec.feasible
            );
        }
        if let Some(p) = self.ypoint(&u, &rec) {
            let improves = p.feasible && p.f > y[*kopt].f;
            match k {
                Some(k) => y[k] = p,
                None => y.push(p),
            }
            if improves {
                *kopt = k.unwrap_or(y.len() - 1);
            }
        }
        Ok(())
    }

    /// A point to add to a set that is short of npt points: the coordinate step from the
    /// centre (radius r) farthest from every point.
    fn fill_point(&self, y: &[YPoint], kopt: usize, r: f64) -> Option<Vec<f64>> {
        let uc = &y[kopt].u;
        let mut best: Option<(Vec<f64>, f64)> = None;
        for i in 0..self.n {
            for h in [r, -r, 0.5 * r, -0.5 * r] {
                let mut u = uc.clone();
                u[i] = (u[i] + h).clamp(0.0, 1.0);
                let near = y
                    .iter()
                    .map(|p| dist(&p.u, &u))
                    .fold(f64::INFINITY, f64::min);
                if near > 1e-3 * r && self.hard_ok(&u) && best.as_ref().is_none_or(|b| near > b.1) {
                    best = Some((u, near));
                }
            }
        }
        best.map(|b| b.0)
    }

    /// One trust-region run from the feasible unit point u0 with initial radius rho0: the
    /// state from [`Self::local_start`], then [`Self::local_step`] until it ends the run.
    pub(super) fn local_run(&mut self, u0: &[f64], rho0: f64) -> LocalEnd {
        let mut st = match self.local_start(u0, rho0) {
            Ok(st) => st,
            Err(end) => return end,
        };
        loop {
            if let Some(status) = self.local_step(&mut st) {
                return st.end(status);
            }
        }
    }

    /// The state of a run from u0: the initial interpolation set (`Err`: the run is over
    /// before its first iteration).
    fn local_start(&mut self, u0: &[f64], rho0: f64) -> Result<LocalRun, LocalEnd> {
        let n = self.n;
        let qmax = (n + 1) * (n + 2) / 2;
        let npt = if self.s.npt == 0 {
            (2 * n + 1).min(qmax)
        } else {
            self.s.npt.clamp(n + 2, qmax.max(n + 2))
        };
        let rho = rho0.clamp(1e-12, 0.5);
        let rho_end = self.s.rho_end.clamp(1e-15, rho);
        let y = match self.initial_set(u0, rho, npt) {
            Ok(y) => y,
            Err(status) => {
                return Err(LocalEnd {
                    status,
                    f: f64::NEG_INFINITY,
                    u: None,
                })
            }
        };
        let Some(kopt) = Self::center(&y) else {
            self.notes
                .push("no feasible point in the initial set".into());
            return Err(LocalRun::end_of(Status::NoFeasiblePoint, &y));
        };
        let best_f = y[kopt].f;
        Ok(LocalRun {
            y,
            kopt,
            npt,
            rho,
            rho_end,
            delta: rho,
            old: None,
            mult: Vec::new(),
            mu: 0.0,
            best_f,
            stalled_for: 0,
            repairs_at_rho: 0,
        })
    }

    /// One iteration: refill a short set, or a model step (with the radius update and, after
    /// a poor step, a geometry step or the reduction of rho). `Some`: the run ends so.
    fn local_step(&mut self, st: &mut LocalRun) -> Option<Status> {
        let n = self.n;
        if let Some(s) = self.out_of_budget() {
            return Some(s);
        }
        if st.stalled_for >= self.s.stall_iterations.max(1) {
            return Some(Status::Stalled);
        }
        if self.phase1 && st.y[st.kopt].f >= 0.0 {
            return Some(Status::Converged); // a point meets every constraint: phase 1 is done
        }
        self.iterations += 1;
        st.stalled_for += 1;
        // refill a short set first
        if st.y.len() < st.npt {
            let r = st.delta.max(st.rho);
            if let Some(u) = self.fill_point(&st.y, st.kopt, r) {
                return self.geometry_eval(&mut st.y, &mut st.kopt, None, u).err();
            }
        }
        let Some((kkt, models)) = self.build(&mut st.y, &mut st.kopt, st.old.as_ref()) else {
            return Some(Status::Stalled);
        };
        let uc = st.y[st.kopt].u.clone();
        let fopt = st.y[st.kopt].f;
        let (rows, row_pose) = self.rows(&models);
        let cons = models.cons.clone();
        st.old = Some(models);
        let step = subproblem::solve(
            &rows,
            &cons,
            &self.rule(&row_pose),
            &uc,
            st.delta,
            &self.feas(),
            &st.previous_multipliers(&row_pose),
            st.mu,
            StepSettings {
                sqp_iterations: self.s.sqp_iterations,
                ridge: self.s.ridge,
            },
        );
        if let Some(e) = &step.qp_error {
            self.qp_failures += 1;
            let evals = self.ev.evaluations();
            let msg = format!(
                "{}: QP step failed after {evals} evaluations ({e}); radius shrunk",
                self.name
            );
            self.ev.event(&msg);
            self.notes.push(format!("qp: {e}"));
        }
        if step.multipliers.len() == rows.len() {
            let np = row_pose.last().map_or(0, |p| p + 1);
            st.mult = vec![0.0; np];
            for (r, &p) in row_pose.iter().enumerate() {
                st.mult[p] += step.multipliers[r];
            }
            st.mu = step.mass_multiplier;
        }
        let trial = self.acceptable(&uc, &step.d);
        let (dnorm, pred) = match &trial {
            Some(u) => {
                let d: Vec<f64> = (0..n).map(|i| u[i] - uc[i]).collect();
                (dist(u, &uc), self.model_f(&rows, &row_pose, &d) - fopt)
            }
            None => (0.0, 0.0),
        };
        let short_step = dnorm <= 0.5 * st.rho;
        let no_prediction = !(pred > 1e-12 * fopt.abs().max(1e-300));
        if debug() {
            eprintln!(
                "tr it {:4} ev {:4} rho {:.2e} delta {:.2e} F {:.6} pred {:+.3e} |d| {:.3e} qps {} rows {} pairs {} short {} fail {}",
                self.iterations,
                self.ev.evaluations(),
                st.rho,
                st.delta,
                fopt,
                pred,
                dnorm,
                step.qps,
                step.multipliers.iter().filter(|&&m| m > 1e-6).count(),
                rows.len() - row_pose.last().map_or(0, |p| p + 1),
                short_step,
                no_prediction
            );
        }
        // ratio of achieved to predicted gain (-1: no step evaluated); the slot the step took
        let mut ratio = -1.0;
        let mut replaced: Option<usize> = None;
        if short_step || no_prediction {
            st.delta *= 0.1;
            if st.delta <= 1.5 * st.rho {
                st.delta = st.rho;
            }
        } else {
            let u = trial.clone().unwrap();
            let Some(rec) = self.eval_batch(std::slice::from_ref(&u), false).pop() else {
                return Some(self.stop_reason());
            };
            match self.ypoint(&u, &rec) {
                Some(p) if p.feasible => {
                    ratio = (p.f - fopt) / pred;
                    if debug() {
                        eprintln!("   step F {:.6} ratio {:.3}", p.f, ratio);
                    }
                    st.delta = if ratio <= self.s.eta1 {
                        (0.5 * st.delta).min(dnorm)
                    } else if ratio <= self.s.eta2 {
                        (0.5 * st.delta).max(dnorm)
                    } else {
                        (0.5 * st.delta).max(2.0 * dnorm).min(0.5)
                    };
                    if st.delta <= 1.5 * st.rho {
                        st.delta = st.rho;
                    }
                    let improved = p.f > fopt;
                    replaced = slot_for(&kkt, st, &u, improved);
                    if let Some(k) = replaced {
                        st.y[k] = p;
                        if improved {
                            st.kopt = k;
                        }
                    }
                    if st.y[st.kopt].f > st.best_f {
                        st.best_f = st.y[st.kopt].f;
                        st.stalled_for = 0;
                    }
                }
                Some(p) if p.cons.iter().any(|&c| c < 0.0) => {
                    // a step beyond a black-box constraint (its models were wrong there): the
                    // point tells the models where the constraint is, so it joins the set as
                    // a probe does (never the centre); shrink as for a poor step
                    st.delta = (0.5 * st.delta).min(dnorm).max(st.rho);
                    if let Some(k) = slot_for(&kkt, st, &u, false) {
                        st.y[k] = p;
                    }
                    // (not a gain: the step counts as poor below)
                }
                _ => {
                    // the evaluation failed: shrink as for a poor step
                    st.delta = (0.5 * st.delta).min(dnorm).max(st.rho);
                }
            }
        }
        let uc = st.y[st.kopt].u.clone();
        let far =
            st.y.iter()
                .enumerate()
                .map(|(k, p)| (k, dist(&p.u, &uc)))
                .fold((st.kopt, 0.0), |a, b| if b.1 > a.1 { b } else { a });
        let close = far.1 <= st.delta.max(10.0 * st.rho);
        // BOBYQA's two tests: a step too poor to keep the radius, and one that gained nothing
        let poor_step = short_step || no_prediction || ratio <= self.s.eta1 || replaced.is_none();
        let no_gain = short_step || no_prediction || ratio <= 0.0 || replaced.is_none();
        if poor_step && !close {
            let delbar = (0.1 * far.1).min(st.delta).max(st.rho);
            return self
                .geometry_step(&mut st.y, &mut st.kopt, far.0, delbar)
                .err();
        }
        if !(no_gain && close && st.delta.max(dnorm) <= st.rho) {
            return None;
        }
        // Criticality: the model sees no progress at this resolution. Before rho is reduced
        // (or the run ends), the set must be poised in the rho-ball.
        if st.repairs_at_rho < n {
            if let Some(k) = self.poorly_poised(&mut st.y, &mut st.kopt, st.rho) {
                st.repairs_at_rho += 1;
                return self.geometry_step(&mut st.y, &mut st.kopt, k, st.rho).err();
            }
        }
        if st.rho <= st.rho_end {
            // PRIMA's last step: a short step the model still expects to gain from is tried
            // once before the run ends (BOBYQA skips short steps to protect the set, which no
            // longer matters)
            if short_step && !no_prediction && dnorm > 0.1 * st.rho_end {
                if let Some(u) = &trial {
                    let Some(rec) = self.eval_batch(std::slice::from_ref(u), false).pop() else {
                        return Some(self.stop_reason());
                    };
                    if let Some(p) = self.ypoint(u, &rec) {
                        if p.feasible && p.f > st.y[st.kopt].f {
                            let k = geometry::replaced_point(
                                &kkt,
                                &st.y.iter().map(|q| q.u.clone()).collect::<Vec<_>>(),
                                st.kopt,
                                u,
                                true,
                                st.rho,
                            )
                            .unwrap_or(st.kopt);
                            st.y[k] = p;
                        }
                    }
                }
            }
            return Some(Status::Converged);
        }
        let r = reduce_rho(st.rho, st.rho_end);
        st.delta = (0.5 * st.rho).max(r);
        st.rho = r;
        st.repairs_at_rho = 0;
        None
    }

    /// The point whose Lagrange function exceeds `poised_lambda` in the ball of radius rho
    /// about the centre (the worst one), if any.
    fn poorly_poised(&mut self, y: &mut Vec<YPoint>, kopt: &mut usize, rho: f64) -> Option<usize> {
        let kkt = self.kkt_of(y, kopt)?;
        let pts: Vec<Vec<f64>> = y.iter().map(|p| p.u.clone()).collect();
        let mut worst = None;
        let mut wl = self.s.poised_lambda;
        for k in 0..y.len() {
            if k == *kopt {
                continue;
            }
            let (l, _) = geometry::lagrange_max(&kkt, &pts, *kopt, k, rho);
            if l > wl {
                wl = l;
                worst = Some(k);
            }
        }
        worst
    }

    /// Replace point k by a geometry-improving probe in the ball of radius delbar.
    fn geometry_step(
        &mut self,
        y: &mut Vec<YPoint>,
        kopt: &mut usize,
        k: usize,
        delbar: f64,
    ) -> Result<(), Status> {
        let Some(kkt) = self.kkt_of(y, kopt) else {
            return Ok(());
        };
        // `build` may have dropped points: k must still name a non-centre point
        let k = if k < y.len() && k != *kopt {
            k
        } else {
            return Ok(());
        };
        let pts: Vec<Vec<f64>> = y.iter().map(|p| p.u.clone()).collect();
        let ok = |u: &[f64]| self.hard_ok(u);
        let Some(u) = geometry::geometry_point(&kkt, &pts, *kopt, k, delbar, &ok) else {
            // nothing usable: drop a far point rather than keep it
            if dist(&y[k].u, &y[*kopt].u) > 2.0 * delbar && y.len() > self.n + 2 {
                y.remove(k);
                if k < *kopt {
                    *kopt -= 1;
                }
            }
            return Ok(());
        };
        self.geometry_eval(y, kopt, Some(k), u)
    }
}

/// The slot of the set that the evaluated step `u` takes (Powell's choice,
/// [`geometry::replaced_point`]); none where `u` is already a point of the set.
fn slot_for(kkt: &Kkt, st: &LocalRun, u: &[f64], improved: bool) -> Option<usize> {
    if st.y.iter().any(|q| dist(&q.u, u) <= 1e-14) {
        return None;
    }
    let pts: Vec<Vec<f64>> = st.y.iter().map(|q| q.u.clone()).collect();
    geometry::replaced_point(kkt, &pts, st.kopt, u, improved, st.rho)
}
