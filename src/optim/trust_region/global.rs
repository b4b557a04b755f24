//! The global phase around the local runs ([`super::GlobalPhase`]): starts, restarts and
//! the Latin hypercube screening, sharing one budget.

use super::geometry::dist;
use super::{latin_hypercube, GlobalPhase, RunState};
use crate::optim::solver::Status;

impl RunState<'_, '_> {
    /// Global phase: starts, local runs and restarts, sharing the budget.
    pub(super) fn run_all(&mut self, u_start: &[f64], seed: u64) -> Status {
        let n = self.n;
        let Some(mut u0) = self.make_feasible(u_start) else {
            self.notes
                .push("start point could not be made feasible".into());
            return Status::NoFeasiblePoint;
        };
        // Phase 1: a start that breaks a black-box constraint (known only once evaluated) is
        // moved to one that meets them all by a local run on the constraints themselves.
        let Some(r0) = self.eval_batch(std::slice::from_ref(&u0), false).pop() else {
            return self.stop_reason();
        };
        if r0.error.is_none() && r0.constraints.iter().any(|&c| c < 0.0) {
            let least = r0.constraints.iter().copied().fold(f64::INFINITY, f64::min);
            let msg = format!(
                "{}: the start breaks a black-box constraint (least value {least:.4}): phase 1 looks for a design that meets them all",
                self.name
            );
            self.ev.event(&msg);
            self.phase1 = true;
            let e = self.local_run(&u0, self.s.rho_begin);
            self.phase1 = false;
            match e.u {
                Some(u) if e.f >= 0.0 => {
                    let msg = format!(
                        "{}: phase 1 found a design that meets every black-box constraint after {} evaluations",
                        self.name,
                        self.ev.evaluations()
                    );
                    self.ev.event(&msg);
                    u0 = u;
                }
                _ => {
                    self.notes.push(format!(
                        "phase 1 found no design that meets every black-box constraint (best least value {:.4}; {})",
                        e.f, e.status
                    ));
                    return match e.status {
                        Status::BudgetExhausted | Status::Interrupted => e.status,
                        _ => Status::NoFeasiblePoint,
                    };
                }
            }
        }
        let mut starts = vec![u0.clone()];
        if self.s.global == GlobalPhase::Lhs {
            let k = if self.s.samples == 0 {
                10 * (n + 1)
            } else {
                self.s.samples
            };
            let mut us = vec![u0.clone()];
            for u in latin_hypercube(n, k, seed) {
                if let Some(u) = self.make_feasible(&u) {
                    us.push(u);
                }
            }
            let recs = self.eval_batch(&us, false);
            if recs.len() < us.len() {
                return self.stop_reason();
            }
            starts = crate::optim::sampling::distinct_best(
                &us,
                &recs,
                self.s.starts.max(1),
                2.0 * self.s.rho_begin,
                dist,
            );
            if starts.is_empty() {
                starts.push(u0.clone());
            }
        }
        // The status reported is that of the local run that found the best point (a
        // restart that found nothing better does not turn a converged optimum into a
        // stalled one), unless the budget or an interrupt ended the whole run.
        let mut status = Status::NoFeasiblePoint;
        let mut best: Option<(f64, Vec<f64>)> = None;
        for u in &starts {
            let e = self.local_run(u, self.s.rho_begin);
            if let Some(uu) = e.u {
                if best.as_ref().is_none_or(|b| e.f > b.0) {
                    best = Some((e.f, uu));
                    status = e.status;
                }
            } else if best.is_none() {
                status = e.status;
            }
            if matches!(e.status, Status::BudgetExhausted | Status::Interrupted) {
                return e.status;
            }
        }
        if self.s.global == GlobalPhase::None {
            return status;
        }
        let need = if self.s.restart_budget == 0 {
            4 * (n + 1)
        } else {
            self.s.restart_budget
        };
        // Restarts: from the best point while they pay; after one that did not, from the best
        // evaluated feasible point away from every point restarted from so far (another
        // basin, if the history saw one), so that budget left is not left unspent.
        let mut from: Vec<Vec<f64>> = Vec::new();
        let mut elsewhere = false;
        for r in 0..self.s.restarts {
            let Some((fb, ub)) = best.clone() else {
                break;
            };
            let left = self
                .limit
                .min(self.ev.budget())
                .saturating_sub(self.ev.evaluations());
            if left < need {
                break;
            }
            let (u0, fu) = if elsewhere {
                match self.distant_start(&from, &ub) {
                    Some(start) => start,
                    None => break,
                }
            } else {
                (ub.clone(), fb)
            };
            let msg = format!(
                "{}: restart {} from {}F = {fu:.6} with radius {} ({} evaluations left)",
                self.name,
                r + 1,
                if elsewhere { "another basin, " } else { "" },
                self.s.rho_begin,
                left
            );
            self.ev.event(&msg);
            from.push(u0.clone());
            let e = self.local_run(&u0, self.s.rho_begin);
            let gained = e.f > fb + self.s.restart_gain * fb.abs().max(1e-300);
            if e.f > fb {
                best = Some((e.f, e.u.clone().unwrap()));
                status = e.status;
            }
            if matches!(e.status, Status::BudgetExhausted | Status::Interrupted) {
                return e.status;
            }
            if !gained {
                if elsewhere {
                    break;
                }
                elsewhere = true;
            }
        }
        status
    }

    /// The best feasible evaluated point at least twice the initial radius from the best
    /// point `ub` and from every point in `from` (unit variables), with its F, if any.
    fn distant_start(&self, from: &[Vec<f64>], ub: &[f64]) -> Option<(Vec<f64>, f64)> {
        let far = 2.0 * self.s.rho_begin;
        self.ev
            .history()
            .iter()
            .filter(|r| r.feasible && r.objective.is_some())
            .map(|r| {
                (
                    self.sc.to_unit(&r.x),
                    r.objective.unwrap_or(f64::NEG_INFINITY),
                    r.id,
                )
            })
            .filter(|(u, _, _)| dist(u, ub) >= far && from.iter().all(|f| dist(u, f) >= far))
            .max_by(|a, b| a.1.total_cmp(&b.1).then(b.2.cmp(&a.2)))
            .map(|(u, f, _)| (u, f))
    }
}
