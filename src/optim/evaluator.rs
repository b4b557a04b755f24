//! The evaluator: the only path from a solver to [`Problem::evaluate`].
//!
//! It screens designs (bounds, geometry, mass, linear constraints), caches every result by the
//! exact bit pattern of the design vector (no design is ever evaluated twice), evaluates
//! batches in parallel with rayon (records are appended in input order, so the history is
//! identical for any thread count), enforces a budget of new evaluations, honours an
//! interrupt flag, streams every new record to an observer, and can be preloaded from a
//! saved history for `--resume`.
//!
//! Screened-out designs (outside the bounds, geometry not ok, mass above `mass_max`, a linear
//! constraint violated) are never sent to `Problem::evaluate`. If a solver passes one to
//! [`Evaluator::evaluate_batch`] anyway, it IS recorded (it gets an id, is cached, goes to the
//! observer) with `error = Some("screened: <reason>")`, `objective = None`,
//! `feasible = false`, empty `per_pose`, `wall_s = 0`, but it does NOT count toward
//! [`Evaluator::evaluations`] or the budget. The solvers in this module screen their
//! proposals with [`Evaluator::screen`] first and so normally never produce such records.
//!
//! A *probe* ([`Evaluator::evaluate_probes`]) relaxes the explicit constraints: a design
//! within the bounds whose geometry is possible is evaluated even if it breaks the mass cap
//! or a linear constraint. Model-based solvers use probes for interpolation and geometry
//! points on both sides of an active constraint (the black box is defined there). Such a
//! record counts as an evaluation, carries its objective and pose values, and is infeasible
//! with the broken constraint in [`Record::violation`]; it can never be a solver's best.

use std::collections::HashMap;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Instant;

use rayon::prelude::*;

use super::problem::{Aggregate, EvalOutcome, LinearConstraint, Problem};

/// Prefix of the error text of a record that was screened out (never evaluated).
pub const SCREENED_PREFIX: &str = "screened: ";

/// Relative tolerance on `mass <= mass_max`.
pub const MASS_RTOL: f64 = 1e-12;
/// Tolerance on linear constraints: `a'x <= b + LINEAR_TOL * (1 + |b|)`.
pub const LINEAR_TOL: f64 = 1e-10;
/// Tolerance on the rows of explicit constraints: `g(x) >= -EXPLICIT_TOL` (for kedopt's
/// clearance, in metres: a nanometre).
pub const EXPLICIT_TOL: f64 = 1e-9;

/// Tolerance on the black box's own constraints ([`EvalOutcome::Ok`]): `c_k >= -BLACK_BOX_TOL`
/// (strict: a floor holds at every pose to the last bit, as the reports state it).
pub const BLACK_BOX_TOL: f64 = 0.0;

/// One design in the history (`Default`: an empty, infeasible record, for fixtures).
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Record {
    pub id: usize,
    pub solver: String,
    pub x: Vec<f64>,
    pub objective: Option<f64>,
    pub mass: f64,
    pub feasible: bool,
    pub per_pose: Vec<f64>,
    pub error: Option<String>,
    pub wall_s: f64,
    /// The next branch above `per_pose` at every pose (f2 for kedopt), if the problem gives
    /// it (see [`EvalOutcome`]); empty otherwise.
    #[serde(default)]
    pub second: Vec<f64>,
    /// For an evaluated design that breaks an explicit constraint (a probe, or a record
    /// re-judged against another cap): which one and by how much. `None` otherwise.
    #[serde(default)]
    pub violation: Option<String>,
    /// Screened out before evaluation (never sent to `Problem::evaluate`); `error` says why,
    /// after [`SCREENED_PREFIX`] (the text history.csv keeps).
    #[serde(default)]
    pub screened: bool,
    /// The black box's own constraint values `c_k >= 0` ([`EvalOutcome::Ok`]), empty if the
    /// problem has none.
    #[serde(default)]
    pub constraints: Vec<f64>,
}

impl Record {
    /// False for a screened-out record (never sent to `Problem::evaluate`).
    pub fn was_evaluated(&self) -> bool {
        !self.screened
    }

    /// True if `self` is a better feasible record than `other` (higher objective; ties:
    /// lower id).
    pub fn better_than(&self, other: &Record) -> bool {
        match (self.feasible, other.feasible) {
            (true, false) => true,
            (false, _) => false,
            (true, true) => {
                let a = self.objective.unwrap_or(f64::NEG_INFINITY);
                let b = other.objective.unwrap_or(f64::NEG_INFINITY);
                a > b || (a == b && self.id < other.id)
            }
        }
    }
}

/// Observer invoked for every new record, in order.
pub type Observer = Box<dyn FnMut(&Record) + Send>;

/// Receives solver events that are not evaluations (e.g. a failed QP step).
pub type EventSink = Box<dyn FnMut(&str) + Send>;

/// Cache key: the exact bit pattern of x.
pub fn cache_key(x: &[f64]) -> Vec<u64> {
    x.iter().map(|v| v.to_bits()).collect()
}

pub struct Evaluator<'a> {
    problem: &'a dyn Problem,
    lower: Vec<f64>,
    upper: Vec<f64>,
    mass_max: f64,
    constraints: Vec<LinearConstraint>,
    aggregate: Aggregate,
    history: Vec<Record>,
    cache: HashMap<Vec<u64>, usize>,
    evaluations: usize,
    budget: usize,
    next_id: usize,
    interrupt: Arc<AtomicBool>,
    observer: Option<Observer>,
    events: Option<EventSink>,
    /// Records of this run's own earlier, interrupted session ([`Evaluator::replay`]): each
    /// serves the request for its design when the resumed solver makes it again.
    replay: HashMap<Vec<u64>, std::collections::VecDeque<Record>>,
}

enum Plan {
    /// Index into history.
    Known(usize),
    /// A record of the interrupted session, served again.
    Replayed(Box<Record>),
    /// The same design as the plan with this index in the batch.
    Same(usize),
    /// Index into the list of designs to evaluate now.
    New(usize),
    Screened(String),
}

impl<'a> Evaluator<'a> {
    /// An evaluator with an unlimited budget, a fresh interrupt flag and no observer.
    pub fn new(problem: &'a dyn Problem) -> Self {
        Evaluator {
            problem,
            lower: problem.lower(),
            upper: problem.upper(),
            mass_max: problem.mass_max(),
            constraints: problem.linear_constraints(),
            aggregate: problem.aggregate(),
            history: Vec::new(),
            cache: HashMap::new(),
            evaluations: 0,
            budget: usize::MAX,
            next_id: 0,
            interrupt: Arc::new(AtomicBool::new(false)),
            observer: None,
            replay: HashMap::new(),
            events: None,
        }
    }

    /// Maximum number of evaluations (preloaded ones included).
    pub fn with_budget(mut self, budget: usize) -> Self {
        self.budget = budget;
        self
    }

    pub fn set_budget(&mut self, budget: usize) {
        self.budget = budget;
    }

    pub fn with_interrupt(mut self, flag: Arc<AtomicBool>) -> Self {
        self.interrupt = flag;
        self
    }

    pub fn with_observer(mut self, observer: Observer) -> Self {
        self.observer = Some(observer);
        self
    }

    pub fn set_observer(&mut self, observer: Option<Observer>) {
        self.observer = observer;
    }

    /// Where solver events go (kedopt writes them into history.csv as comment lines).
    pub fn set_event_sink(&mut self, sink: Option<EventSink>) {
        self.events = sink;
    }

    /// Report a solver event, e.g. "QP step failed: ...".
    pub fn event(&mut self, msg: &str) {
        if let Some(e) = self.events.as_mut() {
            e(msg);
        }
    }

    pub fn problem(&self) -> &'a dyn Problem {
        self.problem
    }

    pub fn lower(&self) -> &[f64] {
        &self.lower
    }

    pub fn upper(&self) -> &[f64] {
        &self.upper
    }

    pub fn mass_max(&self) -> f64 {
        self.mass_max
    }

    pub fn linear_constraints(&self) -> &[LinearConstraint] {
        &self.constraints
    }

    pub fn aggregate(&self) -> Aggregate {
        self.aggregate
    }

    pub fn budget(&self) -> usize {
        self.budget
    }

    /// Number of designs sent to `Problem::evaluate` (plus preloaded evaluated records).
    pub fn evaluations(&self) -> usize {
        self.evaluations
    }

    pub fn remaining(&self) -> usize {
        self.budget.saturating_sub(self.evaluations)
    }

    pub fn interrupt_flag(&self) -> Arc<AtomicBool> {
        self.interrupt.clone()
    }

    pub fn is_interrupted(&self) -> bool {
        self.interrupt.load(Ordering::SeqCst)
    }

    /// All records, preloaded ones first, in id order.
    pub fn history(&self) -> &[Record] {
        &self.history
    }

    pub fn lookup(&self, x: &[f64]) -> Option<&Record> {
        self.cache.get(&cache_key(x)).map(|&i| &self.history[i])
    }

    /// Highest objective among feasible records; ties: lowest id.
    pub fn best_feasible(&self) -> Option<&Record> {
        let mut best: Option<&Record> = None;
        for r in self.history.iter().filter(|r| r.feasible) {
            if best.is_none_or(|b| r.better_than(b)) {
                best = Some(r);
            }
        }
        best
    }

    /// Mass feasibility with the relative tolerance [`MASS_RTOL`].
    pub fn mass_ok(&self, m: f64) -> bool {
        m.is_finite() && m <= self.mass_max + MASS_RTOL * self.mass_max.abs()
    }

    /// Cheap screening: bounds, geometry, mass, linear constraints, and the exact test of
    /// the explicit constraints ([`Problem::explicit_check`]). Err = infeasible.
    pub fn screen(&self, x: &[f64]) -> Result<(), String> {
        self.screen_hard(x)?;
        match self.exact_violation(x) {
            Some(v) => Err(v),
            None => Ok(()),
        }
    }

    /// [`Evaluator::violation`], then the exact test of the explicit constraints over their
    /// whole set: what decides a record's feasibility.
    pub fn exact_violation(&self, x: &[f64]) -> Option<String> {
        self.violation(x)
            .or_else(|| self.problem.explicit_check(x).err())
    }

    /// The explicit constraints a probe may break (mass cap, linear constraints, the rows
    /// of the explicit constraints the problem models, [`Problem::explicit_rows`]): `None`
    /// when all hold, else which one fails and by how much. Cheap: solvers call it in their
    /// inner loops; [`Evaluator::exact_violation`] adds the exact test.
    pub fn violation(&self, x: &[f64]) -> Option<String> {
        let m = self.problem.mass(x);
        if !self.mass_ok(m) {
            return Some(format!("mass {} > mass_max {}", m, self.mass_max));
        }
        for c in &self.constraints {
            let ax: f64 = c.a.iter().zip(x).map(|(a, v)| a * v).sum();
            if ax > c.b + LINEAR_TOL * (1.0 + c.b.abs()) {
                return Some(format!(
                    "linear constraint {} violated: {} > {}",
                    c.name, ax, c.b
                ));
            }
        }
        if let Some(v) = self.problem.explicit_violation(x, EXPLICIT_TOL) {
            return Some(format!("explicit constraint violated: {v} < 0"));
        }
        None
    }

    /// A record re-judged against this evaluator's explicit constraints (e.g. one evaluated
    /// for another mass cap): `feasible` and `violation` set anew. Records that were not
    /// evaluated or failed are returned unchanged.
    pub fn judge(&self, mut r: Record) -> Record {
        if r.was_evaluated() && r.error.is_none() && r.objective.is_some() {
            r.violation = self
                .exact_violation(&r.x)
                .or_else(|| self.black_box_violation(&r.constraints));
            r.feasible = r.violation.is_none();
        }
        r
    }

    /// Screening that probes keep: bounds and geometry.
    pub fn screen_hard(&self, x: &[f64]) -> Result<(), String> {
        if x.len() != self.lower.len() {
            return Err(format!(
                "design has {} variables, expected {}",
                x.len(),
                self.lower.len()
            ));
        }
        for (i, &v) in x.iter().enumerate() {
            if !(v >= self.lower[i] && v <= self.upper[i]) {
                return Err(format!(
                    "variable {} = {} outside [{}, {}]",
                    i, v, self.lower[i], self.upper[i]
                ));
            }
        }
        self.problem.geometry_ok(x)
    }

    /// Insert previously saved records (e.g. a replayed history.csv) into the cache and the
    /// history. They count toward `evaluations()` (screened ones excepted) and are not passed
    /// to the observer. A record whose x is already known is ignored. New ids continue after
    /// the largest preloaded id. The x values must round-trip exactly (bit for bit) through
    /// whatever storage was used, or the cache will not hit.
    pub fn preload<I: IntoIterator<Item = Record>>(&mut self, records: I) {
        for r in records {
            let key = cache_key(&r.x);
            if self.cache.contains_key(&key) {
                continue;
            }
            self.insert_saved(r);
        }
    }

    /// A saved record (preloaded or replayed) enters the history, the cache and the count;
    /// its index in the history.
    fn insert_saved(&mut self, r: Record) -> usize {
        if r.was_evaluated() {
            self.evaluations += 1;
            self.problem.learn(&r.x);
        } else {
            // A screened record: the first session screened it, and the problem may have
            // learnt from that test (`Problem::explicit_check`); screening it again here
            // keeps a resumed run's problem where the first session's was.
            let _ = self.screen(&r.x);
        }
        self.next_id = self.next_id.max(r.id + 1);
        let i = self.history.len();
        self.cache.insert(cache_key(&r.x), i);
        self.history.push(r);
        i
    }

    /// Records of this run's interrupted session, to resume it. Unlike [`Evaluator::preload`]
    /// (records of earlier, finished runs, visible in the history at once), a replayed record
    /// stays out of the history, the cache and the evaluation count until the solver asks
    /// for its design again: it then enters them (with its own id, without reaching the
    /// observer, since it is already written) as if evaluated at that moment. A resumed
    /// deterministic solver thus sees exactly what the uninterrupted run saw, at the same
    /// evaluation counts, and never a record from its own future.
    pub fn replay<I: IntoIterator<Item = Record>>(&mut self, records: I) {
        for r in records {
            // ids stay unique even if a changed solver never asks for some of them
            self.next_id = self.next_id.max(r.id + 1);
            self.replay.entry(cache_key(&r.x)).or_default().push_back(r);
        }
    }

    /// Replayed records not asked for again (yet).
    pub fn replay_left(&self) -> usize {
        self.replay.values().map(|q| q.len()).sum()
    }

    /// New records get ids from `next` on at least (ids of records that were not preloaded,
    /// e.g. screened ones of an earlier run, stay unique).
    pub fn reserve_ids(&mut self, next: usize) {
        self.next_id = self.next_id.max(next);
    }

    /// Evaluate one design. `None` if it is not cached and the budget is spent or the run is
    /// interrupted.
    pub fn evaluate(&mut self, x: &[f64], solver: &str) -> Option<Record> {
        self.evaluate_batch(&[x.to_vec()], solver).pop()
    }

    /// Evaluate a batch: cached designs are returned without evaluation, the uncached ones are
    /// evaluated in parallel (rayon). Records are appended to the history in the order of `xs`
    /// with consecutive ids. Returns the records for the longest prefix of `xs` that could be
    /// served: if the budget runs out (or the interrupt flag is set), the returned vector is
    /// shorter than `xs`.
    pub fn evaluate_batch(&mut self, xs: &[Vec<f64>], solver: &str) -> Vec<Record> {
        self.evaluate_batch_limited(xs, solver, usize::MAX)
    }

    /// As [`Evaluator::evaluate_batch`], with an extra cap `limit` on the total evaluation
    /// count (used by solvers with their own `max_evaluations`).
    pub fn evaluate_batch_limited(
        &mut self,
        xs: &[Vec<f64>],
        solver: &str,
        limit: usize,
    ) -> Vec<Record> {
        self.batch(xs, solver, limit, false)
    }

    /// As [`Evaluator::evaluate_batch_limited`] for probes: designs within the bounds whose
    /// geometry is possible are evaluated even if they break the mass cap or a linear
    /// constraint (see the module documentation). A design cached as screened for such a
    /// constraint is evaluated now.
    pub fn evaluate_probes(&mut self, xs: &[Vec<f64>], solver: &str, limit: usize) -> Vec<Record> {
        self.batch(xs, solver, limit, true)
    }

    fn batch(&mut self, xs: &[Vec<f64>], solver: &str, limit: usize, probe: bool) -> Vec<Record> {
        let cap = self.budget.min(limit);
        let interrupted = self.is_interrupted();
        let mut plans = Vec::with_capacity(xs.len());
        let mut to_eval: Vec<&Vec<f64>> = Vec::new();
        let mut local: HashMap<Vec<u64>, usize> = HashMap::new();
        // designs served from the replay in this batch (plan index), and how many of them
        // count as evaluations (the budget sees them as the first session did)
        let mut replayed: HashMap<Vec<u64>, usize> = HashMap::new();
        let mut replayed_evals = 0;
        for x in xs {
            let key = cache_key(x);
            if let Some(&k) = replayed.get(&key) {
                plans.push(Plan::Same(k));
                continue;
            }
            if let Some(&i) = self.cache.get(&key) {
                // A probe re-requests a design screened out only for an explicit constraint.
                let stale =
                    probe && !self.history[i].was_evaluated() && self.screen_hard(x).is_ok();
                if !stale {
                    plans.push(Plan::Known(i));
                    continue;
                }
            }
            if let Some(&j) = local.get(&key) {
                plans.push(Plan::New(j));
                continue;
            }
            if let Some(r) = self.replay.get_mut(&key).and_then(|q| q.pop_front()) {
                if r.was_evaluated() {
                    replayed_evals += 1;
                }
                replayed.insert(key, plans.len());
                plans.push(Plan::Replayed(Box::new(r)));
                continue;
            }
            let screened = if probe {
                self.screen_hard(x)
            } else {
                self.screen(x)
            };
            match screened {
                Err(e) => plans.push(Plan::Screened(e)),
                Ok(()) => {
                    if interrupted || self.evaluations + replayed_evals + to_eval.len() >= cap {
                        break;
                    }
                    local.insert(key, to_eval.len());
                    plans.push(Plan::New(to_eval.len()));
                    to_eval.push(x);
                }
            }
        }
        let problem = self.problem;
        let results: Vec<(EvalOutcome, f64)> = to_eval
            .par_iter()
            .map(|x| {
                let t = Instant::now();
                let out = problem.evaluate(x);
                (out, t.elapsed().as_secs_f64())
            })
            .collect();
        let mut new_index: Vec<Option<usize>> = vec![None; to_eval.len()];
        let mut results: Vec<Option<(EvalOutcome, f64)>> = results.into_iter().map(Some).collect();
        let mut out = Vec::with_capacity(plans.len());
        let mut idx_of: Vec<usize> = Vec::with_capacity(plans.len());
        for (k, plan) in plans.into_iter().enumerate() {
            let idx = match plan {
                Plan::Known(i) => i,
                Plan::Same(j) => idx_of[j],
                Plan::Replayed(r) => self.insert_saved(*r),
                Plan::New(j) => {
                    if let Some(i) = new_index[j] {
                        i
                    } else {
                        let (outcome, wall) = results[j].take().expect("evaluated once");
                        let rec = self.make_record(&xs[k], solver, outcome, wall);
                        self.evaluations += 1;
                        let i = self.push(rec);
                        new_index[j] = Some(i);
                        i
                    }
                }
                Plan::Screened(e) => {
                    let rec = Record {
                        id: 0,
                        solver: solver.to_string(),
                        x: xs[k].clone(),
                        objective: None,
                        mass: self.problem.mass(&xs[k]),
                        feasible: false,
                        per_pose: vec![],
                        error: Some(format!("{SCREENED_PREFIX}{e}")),
                        wall_s: 0.0,
                        second: vec![],
                        violation: None,
                        screened: true,
                        constraints: vec![],
                    };
                    self.push(rec)
                }
            };
            idx_of.push(idx);
            out.push(self.history[idx].clone());
        }
        out
    }

    fn make_record(&self, x: &[f64], solver: &str, outcome: EvalOutcome, wall: f64) -> Record {
        let mass = self.problem.mass(x);
        let (objective, per_pose, second, constraints, error) = match outcome {
            EvalOutcome::Ok {
                per_pose,
                second,
                constraints,
            } => match self.aggregate.apply(&per_pose) {
                Some(_) if !constraints.iter().all(|v| v.is_finite()) => (
                    None,
                    vec![],
                    vec![],
                    vec![],
                    Some("evaluation returned a non-finite constraint value".to_string()),
                ),
                Some(f)
                    if second.is_empty()
                        || (second.len() == per_pose.len()
                            && second.iter().all(|v| v.is_finite())) =>
                {
                    (Some(f), per_pose, second, constraints, None)
                }
                Some(_) => (
                    None,
                    vec![],
                    vec![],
                    vec![],
                    Some("evaluation returned a malformed second value per pose".to_string()),
                ),
                None => (
                    None,
                    vec![],
                    vec![],
                    vec![],
                    Some(if per_pose.is_empty() {
                        "evaluation returned no pose values".to_string()
                    } else {
                        "evaluation returned a non-finite pose value".to_string()
                    }),
                ),
            },
            EvalOutcome::Failed { reason } => (None, vec![], vec![], vec![], Some(reason)),
        };
        let violation = objective.and_then(|_| {
            self.exact_violation(x)
                .or_else(|| self.black_box_violation(&constraints))
        });
        Record {
            id: 0,
            solver: solver.to_string(),
            x: x.to_vec(),
            objective,
            mass,
            feasible: objective.is_some() && violation.is_none(),
            per_pose,
            error,
            wall_s: wall,
            second,
            violation,
            screened: false,
            constraints,
        }
    }

    /// The first black-box constraint value below `-BLACK_BOX_TOL`, named by the problem.
    pub fn black_box_violation(&self, constraints: &[f64]) -> Option<String> {
        let k = constraints.iter().position(|v| !(*v >= -BLACK_BOX_TOL))?;
        Some(format!(
            "{} = {:.6} < 0",
            self.problem.constraint_name(k),
            constraints[k]
        ))
    }

    fn push(&mut self, mut rec: Record) -> usize {
        if rec.was_evaluated() {
            self.problem.learn(&rec.x);
        }
        rec.id = self.next_id;
        self.next_id += 1;
        let i = self.history.len();
        self.cache.insert(cache_key(&rec.x), i);
        self.history.push(rec);
        if let Some(obs) = self.observer.as_mut() {
            obs(&self.history[i]);
        }
        i
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::optim::test_problems::TestProblem;
    use std::sync::Mutex;

    /// A replayed record is invisible until its design is asked for again; then it is
    /// served (not evaluated, not observed) and counted, with its own id.
    #[test]
    fn replayed_records_appear_only_when_asked_for() {
        let (p, _) = TestProblem::maxmin2();
        let mut first = Evaluator::new(&p);
        first.evaluate_batch(&[vec![0.1, 0.1, 0.1], vec![0.2, 0.2, 0.2]], "t");
        let saved = first.history().to_vec();
        let (p2, _) = TestProblem::maxmin2();
        let seen = std::sync::Arc::new(Mutex::new(0usize));
        let s2 = seen.clone();
        let mut ev = Evaluator::new(&p2)
            .with_observer(Box::new(move |_r: &Record| *s2.lock().unwrap() += 1));
        ev.replay(saved.clone());
        assert!(ev.history().is_empty());
        assert_eq!(ev.evaluations(), 0);
        assert_eq!(ev.replay_left(), 2);
        let r = ev.evaluate(&[0.1, 0.1, 0.1], "t").unwrap();
        assert_eq!(r, saved[0]);
        assert_eq!(
            (ev.evaluations(), ev.history().len(), p2.calls()),
            (1, 1, 0)
        );
        // a new design: evaluated, observed, an id after every replayed one
        let n = ev.evaluate(&[0.3, 0.3, 0.3], "t").unwrap();
        assert_eq!(n.id, saved[1].id + 1);
        assert_eq!((p2.calls(), *seen.lock().unwrap()), (1, 1));
        assert_eq!(ev.replay_left(), 1);
    }

    #[test]
    fn cache_hits_are_not_re_evaluated() {
        let (p, _) = TestProblem::maxmin2();
        let mut ev = Evaluator::new(&p);
        let a = vec![0.1, 0.2, 0.3];
        let b = vec![0.4, 0.5, 0.6];
        let r1 = ev.evaluate_batch(&[a.clone(), b.clone(), a.clone()], "t");
        assert_eq!(p.calls(), 2);
        assert_eq!(ev.evaluations(), 2);
        assert_eq!(r1.len(), 3);
        assert_eq!(r1[0], r1[2]);
        assert_eq!(ev.history().len(), 2);
        let r2 = ev.evaluate(&b, "other").unwrap();
        assert_eq!(p.calls(), 2);
        assert_eq!(ev.evaluations(), 2);
        assert_eq!(r2, r1[1]);
        assert_eq!(r2.solver, "t");
        // -0.0 and 0.0 differ in bits: a different design as far as the cache is concerned
        let c = vec![0.0, 0.2, 0.3];
        let d = vec![-0.0, 0.2, 0.3];
        ev.evaluate_batch(&[c, d], "t");
        // (the key is the bit pattern, as specified; -0.0 >= 0.0 so both are in bounds)
        assert_eq!(p.calls(), 4);
        assert_eq!(ev.history().len(), 4);
    }

    #[test]
    fn batch_order_ids_budget_observer_and_screening() {
        let (p, _) = TestProblem::constrained(2);
        let seen = std::sync::Arc::new(Mutex::new(Vec::new()));
        let seen2 = seen.clone();
        let mut ev = Evaluator::new(&p)
            .with_budget(3)
            .with_observer(Box::new(move |r: &Record| seen2.lock().unwrap().push(r.id)));
        let xs: Vec<Vec<f64>> = (0..5).map(|i| vec![0.1 * i as f64, 0.2]).collect();
        let mut with_bad = xs.clone();
        with_bad.insert(1, vec![2.0, 2.0]); // mass too large: screened, not evaluated
        let recs = ev.evaluate_batch(&with_bad, "t");
        assert_eq!(
            recs.len(),
            4,
            "budget 3: three evaluations plus the screened record"
        );
        assert_eq!(p.calls(), 3);
        assert_eq!(ev.evaluations(), 3);
        assert!(!recs[1].feasible && !recs[1].was_evaluated());
        assert!(recs[1]
            .error
            .as_deref()
            .unwrap()
            .starts_with(SCREENED_PREFIX));
        let ids: Vec<usize> = recs.iter().map(|r| r.id).collect();
        assert_eq!(ids, vec![0, 1, 2, 3]);
        assert_eq!(*seen.lock().unwrap(), vec![0, 1, 2, 3]);
        assert_eq!(recs[2].x, xs[1]);
        assert!(ev.evaluate(&xs[4], "t").is_none());
        // cached ones are still served after the budget is spent
        assert_eq!(ev.evaluate(&xs[0], "t").unwrap().id, 0);
        let best = ev.best_feasible().unwrap();
        assert!(best.feasible);
        assert!(ev
            .history()
            .iter()
            .filter(|r| r.feasible)
            .all(|r| r.objective <= best.objective));
    }

    #[test]
    fn interrupt_stops_new_evaluations() {
        let (p, _) = TestProblem::maxmin2();
        let flag = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
        let mut ev = Evaluator::new(&p).with_interrupt(flag.clone());
        assert!(ev.evaluate(&[0.1, 0.1, 0.1], "t").is_some());
        flag.store(true, Ordering::SeqCst);
        assert!(ev.evaluate(&[0.2, 0.1, 0.1], "t").is_none());
        assert!(ev.evaluate(&[0.1, 0.1, 0.1], "t").is_some());
        assert_eq!(p.calls(), 1);
    }

    #[test]
    fn preload_counts_and_skips_observer() {
        let (p, _) = TestProblem::maxmin2();
        let mut ev = Evaluator::new(&p);
        ev.evaluate_batch(&[vec![0.1, 0.1, 0.1], vec![0.2, 0.2, 0.2]], "t");
        let saved: Vec<Record> = ev.history().to_vec();
        let json = serde_json::to_string(&saved).unwrap();
        let back: Vec<Record> = serde_json::from_str(&json).unwrap();
        let (p2, _) = TestProblem::maxmin2();
        let count = std::sync::Arc::new(Mutex::new(0usize));
        let c2 = count.clone();
        let mut ev2 = Evaluator::new(&p2)
            .with_observer(Box::new(move |_r: &Record| *c2.lock().unwrap() += 1));
        ev2.preload(back);
        assert_eq!(ev2.evaluations(), 2);
        assert_eq!(*count.lock().unwrap(), 0);
        let r = ev2.evaluate(&[0.2, 0.2, 0.2], "t").unwrap();
        assert_eq!(r.id, 1);
        assert_eq!(p2.calls(), 0);
        let r = ev2.evaluate(&[0.3, 0.2, 0.2], "t").unwrap();
        assert_eq!(r.id, 2);
        assert_eq!(*count.lock().unwrap(), 1);
    }

    #[test]
    fn failed_evaluation_is_an_infeasible_record() {
        let (mut p, _) = TestProblem::maxmin2();
        p.fail_above = Some((0, 0.5));
        let mut ev = Evaluator::new(&p);
        let r = ev.evaluate(&[0.6, 0.1, 0.1], "t").unwrap();
        assert!(!r.feasible && r.objective.is_none() && r.per_pose.is_empty());
        assert!(r.was_evaluated());
        assert!(r.error.unwrap().contains("singular"));
        assert!(ev.best_feasible().is_none());
        assert_eq!(ev.evaluations(), 1);
    }
}
