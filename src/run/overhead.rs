//! The solver's own cost (issue 19): an optimise study's main run replayed with every
//! evaluation served from its recorded history, so that what is timed is the solver alone;
//! beside it the model's time for the same evaluations on the same executor.
//!
//! The replay uses the evaluator's resume path ([`Evaluator::replay`]): a deterministic solver
//! asks for the same designs in the same order and gets the recorded records back without a
//! model call. The problem's explicit constraints (the clearance rows the solver linearises)
//! are still computed, since the solver asks for them; their cost is reported separately from
//! the problem's counters. The exact clearance test of each evaluated design is part of the
//! evaluation, not of the solver, and is not made on replay.

use std::time::Instant;

use super::solve::make_solver;
use super::solvers::median;
use super::RunError;
use crate::exec::Executor;
use crate::ked::KedProblem;
use crate::optim::{Evaluator, Problem, Record, Solver, SolverOutcome};
use crate::study::Study;

/// CPU time of the calling thread [s] (less noisy than the wall clock on a shared VM).
fn thread_cpu_s() -> f64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: clock_gettime writes the timespec it is given and nothing else.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    if rc != 0 {
        return f64::NAN;
    }
    ts.tv_sec as f64 + 1e-9 * ts.tv_nsec as f64
}

/// What [`solver_overhead`] measured (seconds unless named).
#[derive(Clone, Debug, serde::Serialize)]
pub struct Overhead {
    pub evaluations: usize,
    pub iterations: usize,
    /// The first, real run: model and solver.
    pub run_s: f64,
    /// Median over the replays: the solver alone (the clearance rows it asks for included).
    pub solver_s: f64,
    /// Median over the replays of the CPU time of the solver's own thread (its serial part).
    pub solver_thread_cpu_s: f64,
    /// Of `solver_s`, the clearance rows (median of the replays' counters).
    pub clearance_rows_s: f64,
    /// Median over repetitions of the model evaluating the run's designs one by one, as the
    /// solver asked for them, on the same executor.
    pub model_s: f64,
    pub replays: usize,
    /// The solver's work in one replay: QPs, their interior-point iterations, branch-sign
    /// fits and their iterations (`optim::work`; deterministic, unlike the times).
    pub qps: u64,
    pub qp_iterations: u64,
    pub sign_fits: u64,
    pub sign_iterations: u64,
    /// The run's best feasible F.
    pub best_f: f64,
    /// Every replay ended on the first run's best F (the replay is faithful).
    pub faithful: bool,
}

impl Overhead {
    pub fn solver_per_evaluation_ms(&self) -> f64 {
        1e3 * self.solver_s / self.evaluations.max(1) as f64
    }
    pub fn model_per_evaluation_ms(&self) -> f64 {
        1e3 * self.model_s / self.evaluations.max(1) as f64
    }
    pub fn solver_per_iteration_ms(&self) -> f64 {
        1e3 * self.solver_s / self.iterations.max(1) as f64
    }
}

/// The best feasible F a solver run reports.
fn best_f(out: &SolverOutcome) -> f64 {
    out.best
        .as_ref()
        .and_then(|r| r.objective)
        .unwrap_or(f64::NEG_INFINITY)
}

/// Run the study's solver once on its problem (its `[optimise]` budget, no refinement rounds
/// or variants), then `replays` times on the recorded history, and time the model on the
/// same designs `replays` times. Call it on the executor's pool ([`Executor::install`]).
pub fn solver_overhead(
    study: &Study,
    exec: &Executor,
    replays: usize,
) -> Result<Overhead, RunError> {
    let o =
        study.file.optimise.as_ref().ok_or_else(|| {
            RunError::Study("the solver benchmark needs an optimise study".into())
        })?;
    let problem = KedProblem::from_study(study).with_executor(exec.clone());
    super::solve::check_feasible(&problem)?;
    let solver = make_solver(&o.solver, &o.trust_region)?;
    let seed = study.file.study.seed;
    let t = Instant::now();
    let fresh = problem.with_fresh_rows();
    let mut ev = Evaluator::new(&fresh).with_budget(o.budget);
    let out = solver.run(&mut ev, seed);
    let run_s = t.elapsed().as_secs_f64();
    let history = ev.history().to_vec();
    drop(ev);
    let f_run = best_f(&out);
    let mut solver_s = Vec::new();
    let mut rows_s = Vec::new();
    let mut cpu_s = Vec::new();
    let mut faithful = true;
    let mut work = [0u64; 4];
    for _ in 0..replays.max(1) {
        let fresh = problem.with_fresh_rows();
        let mut ev = Evaluator::new(&fresh).with_budget(o.budget);
        ev.replay(history.iter().cloned());
        let before = fresh.clearance.cost().rows_s;
        let t = Instant::now();
        let c = thread_cpu_s();
        let w0 = crate::optim::work::snapshot();
        let replayed = solver.run(&mut ev, seed);
        let w1 = crate::optim::work::snapshot();
        cpu_s.push(thread_cpu_s() - c);
        work = std::array::from_fn(|i| w1[i] - w0[i]);
        solver_s.push(t.elapsed().as_secs_f64());
        rows_s.push(fresh.clearance.cost().rows_s - before);
        faithful &= best_f(&replayed) == f_run && ev.replay_left() == 0;
    }
    let designs: Vec<&Record> = history.iter().filter(|r| r.was_evaluated()).collect();
    let mut model_s = Vec::new();
    for _ in 0..replays.max(1) {
        let t = Instant::now();
        for r in &designs {
            std::hint::black_box(problem.evaluate(&r.x));
        }
        model_s.push(t.elapsed().as_secs_f64());
    }
    Ok(Overhead {
        evaluations: designs.len(),
        iterations: out.iterations,
        run_s,
        solver_s: median(&mut solver_s),
        solver_thread_cpu_s: median(&mut cpu_s),
        clearance_rows_s: median(&mut rows_s),
        model_s: median(&mut model_s),
        replays: replays.max(1),
        qps: work[0],
        qp_iterations: work[1],
        sign_fits: work[2],
        sign_iterations: work[3],
        best_f: f_run,
        faithful,
    })
}

/// The solver alone on a synthetic problem of `n` variables and `m` poses
/// ([`crate::optim::problems::synthetic::MaxMinQuadratics`], whose evaluations cost
/// microseconds): median wall time of `reps` runs of `budget` evaluations, and the iterations.
pub fn synthetic_overhead(
    solver: &dyn Solver,
    n: usize,
    m: usize,
    budget: usize,
    reps: usize,
) -> (f64, usize, usize) {
    let p = crate::optim::problems::synthetic::MaxMinQuadratics::new(n, m, 7);
    let mut walls = Vec::new();
    let mut iters = 0;
    let mut evals = 0;
    for _ in 0..reps.max(1) {
        let mut ev = Evaluator::new(&p).with_budget(budget);
        let t = Instant::now();
        let out = solver.run(&mut ev, 1);
        walls.push(t.elapsed().as_secs_f64());
        iters = out.iterations;
        evals = out.evaluations;
    }
    (median(&mut walls), iters, evals)
}
