//! One solver run on the KED problem, shared by the optimise, pareto and solvers studies:
//! the evaluator with its budget, cache and interrupt flag, records of earlier runs preloaded
//! and of an interrupted attempt replayed, every record reported to the run's monitor.

use std::sync::{Arc, Mutex};
use std::time::Instant;

use super::{Context, RunError};
use crate::ked::KedProblem;
use crate::optim::nelder_mead::NelderMeadSolver;
use crate::optim::pso::Pso;
use crate::optim::tr_diagonal::{DiagonalSettings, DiagonalTrustRegion};
use crate::optim::trust_region::{TrSettings, TrustRegion};
use crate::optim::{Evaluator, Problem, Record, Solver, SolverOutcome};
use crate::study::Study;

/// A solver by its study name (one of [`crate::study::SOLVERS`], which studies are validated
/// against); any other name is an error, never a silent default.
pub fn make_solver(name: &str, tr: &TrSettings) -> Result<Box<dyn Solver>, RunError> {
    Ok(match name {
        "trust-region" => Box::new(TrustRegion::new(tr.clone())),
        "tr-unstructured" => Box::new(TrustRegion::baseline(tr.clone())),
        // The previous main solver, for comparison: its own defaults, with the study's radii.
        "tr-diagonal" => Box::new(DiagonalTrustRegion::new(DiagonalSettings {
            rho_begin: tr.rho_begin,
            rho_end: tr.rho_end,
            max_evaluations: tr.max_evaluations,
            ..DiagonalSettings::default()
        })),
        "nelder-mead" => Box::new(NelderMeadSolver {
            settings: Default::default(),
        }),
        "pso" => Box::new(Pso {
            settings: Default::default(),
        }),
        other => {
            return Err(RunError::Study(format!(
                "`{other}` is not a solver (expected one of: {})",
                crate::study::SOLVERS.join(", ")
            )))
        }
    })
}

/// The study's problem on the context's executor, refused if infeasible ([`check_feasible`]),
/// and the records its history replays (opened only once the study passed that check).
/// The history has a column per pose for `extra_poses` more poses than the study's grid (the
/// exchange method's, [`super::refine`]).
pub fn feasible_problem(
    study: &Study,
    ctx: &Context,
    extra_poses: usize,
) -> Result<(KedProblem, Vec<(usize, Record)>), RunError> {
    let problem = KedProblem::from_study(study).with_executor(ctx.executor.clone());
    check_feasible(&problem)?;
    let poses = problem.poses.len() + extra_poses;
    let replayed = ctx
        .monitor
        .open(&problem.names(), poses, problem.constraint_count(poses))?;
    Ok((problem, replayed))
}

/// Refuse an infeasible study before any evaluation.
pub fn check_feasible(problem: &KedProblem) -> Result<(), RunError> {
    let m = problem.min_mass();
    if m > problem.mass_max() {
        return Err(RunError::Study(format!(
            "the study is infeasible: the lightest design the bounds allow weighs {m:.3} kg, above the cap of {:.3} kg",
            problem.mass_max()
        )));
    }
    Ok(())
}

/// What one solver run produced.
pub struct RunOutput {
    pub outcome: SolverOutcome,
    /// `history[own_from..]` are this run's own records (not preloaded from earlier runs).
    pub own_from: usize,
    /// Every record of this run's evaluator (preloaded ones included), in order.
    pub history: Vec<Record>,
    pub wall_s: f64,
}

impl RunOutput {
    /// The wall time reported for the run: its own, or the longest of its records' if longer.
    pub fn reported_wall_s(&self) -> f64 {
        self.history
            .iter()
            .map(|r| r.wall_s)
            .fold(self.wall_s, f64::max)
    }
}

/// Run `solver` on `problem` with `budget` new evaluations beyond `prior` (records of earlier
/// runs, preloaded and counted), replaying the records of run `run` in `replayed` (from an
/// interrupted attempt, [`super::Monitor::open`]). Every new record goes to the monitor as
/// run `run`.
#[allow(clippy::too_many_arguments)]
pub fn run_solver(
    ctx: &Context,
    problem: &KedProblem,
    solver: &dyn Solver,
    seed: u64,
    budget: usize,
    prior: Vec<Record>,
    replayed: &[(usize, Record)],
    run: usize,
    label: &str,
) -> RunOutput {
    let t = Instant::now();
    // the run's rows of explicit constraints come from its own history (prior records included)
    let fresh = problem.with_fresh_rows();
    let problem = &fresh;
    let base: usize = prior.iter().filter(|r| r.was_evaluated()).count();
    // (a record of this run index evaluated on another pose set cannot be this run's)
    let cached: Vec<Record> = replayed
        .iter()
        .filter(|(k, r)| {
            *k == run && (r.objective.is_none() || r.per_pose.len() == problem.poses.len())
        })
        .map(|(_, r)| refeasible(problem, r.clone()))
        .collect();
    let monitor = Arc::new(Mutex::new(ctx.monitor.start(run, label, budget)));
    let mut ev = Evaluator::new(problem)
        .with_budget(base + budget)
        .with_interrupt(ctx.interrupt.clone());
    // Screened records were judged against another cap: never reuse them, but keep their
    // ids unique.
    let next_id = prior.iter().map(|r| r.id + 1).max().unwrap_or(0);
    ev.preload(
        prior
            .into_iter()
            .filter(|r| r.was_evaluated())
            .map(|r| refeasible(problem, r)),
    );
    ev.reserve_ids(next_id);
    let own_from = ev.history().len();
    // this run's own records come back only as the solver asks for them again
    let replay_evals = cached.iter().filter(|r| r.was_evaluated()).count();
    ev.replay(cached);
    let start_count = ev.evaluations();
    let mut done = start_count.saturating_sub(base) + replay_evals;
    let m = monitor.clone();
    ev.set_observer(Some(Box::new(move |r: &Record| {
        if r.was_evaluated() {
            done += 1;
        }
        m.lock().unwrap().record(done, r);
    })));
    let m = monitor.clone();
    ev.set_event_sink(Some(Box::new(move |msg: &str| {
        m.lock().unwrap().event(msg);
    })));
    let outcome = solver.run(&mut ev, seed);
    monitor.lock().unwrap().finish();
    RunOutput {
        outcome,
        own_from,
        history: ev.history().to_vec(),
        wall_s: t.elapsed().as_secs_f64(),
    }
}

/// A record from another run re-judged against this problem's mass cap and constraints
/// (the geometry and the evaluation itself do not depend on the cap).
pub fn refeasible(problem: &KedProblem, r: Record) -> Record {
    Evaluator::new(problem).judge(r)
}

/// Best feasible F against the evaluation count, one point per improvement.
pub fn convergence(history: &[Record]) -> Vec<(usize, f64)> {
    let mut out = Vec::new();
    let mut best = f64::NEG_INFINITY;
    let mut count = 0;
    for r in history.iter().filter(|r| r.was_evaluated()) {
        count += 1;
        if r.feasible {
            if let Some(o) = r.objective {
                if o > best {
                    best = o;
                    out.push((count, o));
                }
            }
        }
    }
    if let Some(&(_, b)) = out.last() {
        if out.last().unwrap().0 < count {
            out.push((count, b));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// One list of solver names: every name a study may give builds the solver of that name,
    /// and any other name is refused (it used to fall back to the trust region).
    #[test]
    fn every_study_solver_name_builds_that_solver_and_no_other_name_does() {
        let tr = TrSettings::default();
        for name in crate::study::SOLVERS {
            let s = make_solver(name, &tr).unwrap_or_else(|e| panic!("{name}: {e}"));
            assert_eq!(s.name(), name);
        }
        assert!(make_solver("trust_region", &tr).is_err());
        assert!(make_solver("", &tr).is_err());
    }
}
