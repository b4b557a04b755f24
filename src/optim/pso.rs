//! Baseline: argmin 0.11 particle swarm on unit variables, seeded with a ChaCha8Rng (argmin
//! draws from the OS RNG unless `with_rng_generator` is used). Each generation is one
//! parallel `Evaluator::evaluate_batch` (argmin's `bulk_cost` is overridden), so the swarm
//! is deterministic for a seed and any thread count. Constraints: extreme barrier as in
//! the Nelder-Mead baseline.

use std::sync::Mutex;

use argmin::core::{CostFunction, Error, Executor, SendAlias, State, SyncAlias};
use argmin::solver::particleswarm::ParticleSwarm;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use super::evaluator::Evaluator;
use super::nelder_mead::Shared;
use super::solver::{barrier_cost, RunBest, Scaling, Solver, SolverOutcome, Status, BARRIER};

#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PsoSettings {
    /// Swarm size; 0 = max(10, 2n).
    pub particles: usize,
    /// Cap on the evaluator's total evaluation count (0 = only the evaluator's budget).
    pub max_evaluations: usize,
    /// Iteration cap (0 = one generation per budgeted evaluation, or 1000 without a budget).
    /// Reaching it gives `Status::Stalled`; PSO has no convergence test.
    pub max_iters: u64,
}

#[derive(Clone, Debug, Default)]
pub struct Pso {
    pub settings: PsoSettings,
}

struct PsoCost<'a, 'e, 'p> {
    inner: &'a Mutex<Shared<'e, 'p>>,
    sc: &'a Scaling,
    limit: usize,
}

impl PsoCost<'_, '_, '_> {
    fn costs(&self, us: &[&Vec<f64>]) -> Result<Vec<f64>, Error> {
        let mut g = self.inner.lock().unwrap();
        g.calls += us.len();
        let mut out = vec![0.0; us.len()];
        let mut xs = Vec::new();
        let mut slots = Vec::new();
        for (k, u) in us.iter().enumerate() {
            let x = self.sc.from_unit(u);
            if g.ev.screen(&x).is_err() {
                out[k] = barrier_cost(g.ev, &x);
            } else {
                slots.push(k);
                xs.push(x);
            }
        }
        let recs = g.ev.evaluate_batch_limited(&xs, "pso", self.limit);
        for (r, &k) in recs.iter().zip(&slots) {
            g.best.see(r);
            out[k] = match r.objective {
                Some(f) if r.feasible => -f,
                _ => BARRIER,
            };
        }
        if recs.len() < xs.len() {
            g.stop = Some(if g.ev.is_interrupted() {
                Status::Interrupted
            } else {
                Status::BudgetExhausted
            });
            return Err(Error::msg("pso: budget spent or interrupted"));
        }
        Ok(out)
    }
}

impl CostFunction for PsoCost<'_, '_, '_> {
    type Param = Vec<f64>;
    type Output = f64;

    fn cost(&self, u: &Vec<f64>) -> Result<f64, Error> {
        Ok(self.costs(&[u])?[0])
    }

    fn bulk_cost<P>(&self, params: &[P]) -> Result<Vec<f64>, Error>
    where
        P: std::borrow::Borrow<Vec<f64>> + SyncAlias,
        f64: SendAlias,
        Self: SyncAlias,
    {
        let us: Vec<&Vec<f64>> = params.iter().map(|p| p.borrow()).collect();
        self.costs(&us)
    }
}

impl Solver for Pso {
    fn name(&self) -> &str {
        "pso"
    }

    fn run(&self, ev: &mut Evaluator, seed: u64) -> SolverOutcome {
        let s = &self.settings;
        let sc = Scaling::new(ev.lower(), ev.upper());
        let n = sc.dim();
        let particles = if s.particles == 0 {
            (2 * n).max(10)
        } else {
            s.particles
        };
        let limit = super::solver::evaluation_limit(s.max_evaluations);
        let cap = limit.min(ev.budget());
        let max_iters = if s.max_iters > 0 {
            s.max_iters
        } else if cap == usize::MAX {
            1000
        } else {
            // generations whose particles are all cache hits cost nothing, so allow up to
            // one generation per budgeted evaluation; the budget stops the run
            cap.min(1_000_000) as u64
        };
        let shared = Mutex::new(Shared {
            ev,
            best: RunBest::default(),
            calls: 0,
            stop: None,
        });
        let cost = PsoCost {
            inner: &shared,
            sc: &sc,
            limit,
        };
        let solver = ParticleSwarm::new((vec![0.0; n], vec![1.0; n]), particles)
            .with_rng_generator(ChaCha8Rng::seed_from_u64(seed));
        let res = Executor::new(cost, solver)
            .configure(|st| st.max_iters(max_iters))
            .run();
        let res = res.map(|r| {
            (
                r.state().get_iter() as usize,
                format!("{:?}", r.state().get_termination_status()),
            )
        });
        let g = shared.into_inner().unwrap();
        let (status, iterations, message) = match (res, g.stop) {
            (_, Some(st)) => (st, 0, String::new()),
            (Ok((it, msg)), None) => (Status::Stalled, it, format!("iteration cap: {msg}")),
            (Err(e), None) => (Status::Stalled, 0, format!("pso: {e}")),
        };
        SolverOutcome::finish(
            status,
            g.best.best,
            g.ev.evaluations(),
            iterations,
            0,
            message,
        )
    }
}
