//! The main solver: a derivative-free trust-region method on quadratic models of EVERY pose
//! (`docs/optimiser.md`).
//!
//! - **Models.** One interpolation set Y (default 2n + 1 points) serves every pose: one KKT
//!   inverse per iteration, a right-hand side per pose, each model the least-change update
//!   of its predecessor with a full Hessian (Powell's minimum Frobenius norm method,
//!   [`model`]).
//! - **Step.** SQP on the models inside a Euclidean trust region: max t with t <= q_p for
//!   the near-active poses, the exact mass (its gradient and Hessian), linear constraints and
//!   bounds; each QP solved by clarabel ([`subproblem`]). Every step is restored to exact
//!   feasibility before it is evaluated; only feasible points become the centre.
//! - **Geometry, two-sided.** Interpolation and geometry points may break the mass cap and
//!   linear constraints (probes: evaluated, counted, marked infeasible in the history) so
//!   the models see both sides of an active constraint; they stay within the bounds and
//!   the geometric feasibility rules. Point replacement by Powell's denominators, BOBYQA's
//!   geometry steps, and a poisedness test before every reduction of rho ([`geometry`]):
//!   the run never reports `Converged` on a badly poised set.
//! - **Global phase.** After a local run converges with budget to spare, a restart from the
//!   best point with the initial radius (its initial set reuses evaluated points where they
//!   fit) looks for a better basin; restarts go on while they pay. A Latin hypercube
//!   screening with several local runs is the other choice. See [`GlobalPhase`].
//!
//! Everything runs in unit variables (bounds mapped to [0, 1]). The method is deterministic:
//! the only parallel work is batches of evaluations, whose records the evaluator appends in
//! input order, so a seed gives the same history for any thread count.

pub mod branches;
pub mod geometry;
pub mod model;
pub mod subproblem;

use super::evaluator::{Evaluator, Record};
use super::problem::Aggregate;
use super::solver::{RunBest, Scaling, Solver, SolverOutcome, Status};
use geometry::dist;
use model::{Kkt, Quadratic};
use subproblem::{Feasible, RowRule, StepSettings};

pub use super::sampling::latin_hypercube;

/// The global phase around the local trust-region runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum GlobalPhase {
    /// One local run from `Problem::start()`.
    None,
    /// After a local run converges, restart from the best point with radius `rho_begin`
    /// while the budget allows (at least `restart_budget` evaluations left), at most
    /// `restarts` times, and only while the previous restart improved the best F by more
    /// than `restart_gain` (relative).
    Restart,
    /// A Latin hypercube of `samples` points (moved into the feasible set) is evaluated as
    /// one parallel batch; local runs start from the start point and the best distinct
    /// samples, `starts` runs in all, sharing the budget; then restarts as for `Restart`.
    Lhs,
}

/// Settings of the trust-region solver, a flat table with documented defaults (`Default`).
/// All lengths are in unit (bound-scaled) variables.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TrSettings {
    /// Interpolation points; 0 means 2n + 1. Others are clamped to [n + 2, (n+1)(n+2)/2].
    pub npt: usize,
    /// Initial trust-region radius and point spacing (default 0.1).
    pub rho_begin: f64,
    /// Final resolution: Converged when rho would drop below it (default 1e-4).
    pub rho_end: f64,
    /// Ratio below which a step is poor (default 0.1).
    pub eta1: f64,
    /// Ratio above which a step is very good and the radius may grow (default 0.7).
    pub eta2: f64,
    /// Poses whose model lies within this fraction of |F| of the model's minimum enter the
    /// step's QP (default 0.03); poses that the step drives down are added as it goes.
    pub active_margin: f64,
    /// Cap on the evaluator's TOTAL evaluation count (0 = only the evaluator's budget).
    pub max_evaluations: usize,
    /// Stop (Stalled) after this many iterations without improvement (default 100).
    pub stall_iterations: usize,
    /// true = model every pose (the structured method); false = model F only (baseline).
    pub per_pose: bool,
    /// Ridge added to the QP curvature (relative to |F|; default 1e-8).
    pub ridge: f64,
    /// SQP iterations on the models per trust-region step (default 8).
    pub sqp_iterations: usize,
    /// Poisedness bound: before rho is reduced, every Lagrange function must stay below
    /// this in the ball of radius rho about the centre, else a geometry step (default 10).
    pub poised_lambda: f64,
    /// Interpolation points may break the mass cap and linear constraints (default true).
    pub two_sided: bool,
    /// Where the problem gives each pose's next value (f2), a pose whose two values lie
    /// within this fraction of each other somewhere in the interpolation set is modelled
    /// as a crossing pair (sum and squared gap, smooth through the crossing) instead of by
    /// its lower value alone (default 0.1; 0 turns pairs off).
    pub mode_gap: f64,
    /// Global phase (default `restart`).
    pub global: GlobalPhase,
    /// Latin hypercube samples for `global = "lhs"` (0 means 10 (n + 1)).
    pub samples: usize,
    /// Local runs for `global = "lhs"` (default 3).
    pub starts: usize,
    /// Most restarts after the local runs (default 3).
    pub restarts: usize,
    /// A restart is made only with at least this many evaluations left (0 means
    /// 4 (n + 1)).
    pub restart_budget: usize,
    /// Restarts go on only while the last one raised the best F by more than this
    /// relative amount (default 1e-3).
    pub restart_gain: f64,
}

impl Default for TrSettings {
    fn default() -> Self {
        TrSettings {
            npt: 0,
            rho_begin: 0.1,
            rho_end: 1e-4,
            eta1: 0.1,
            eta2: 0.7,
            active_margin: 0.03,
            max_evaluations: 0,
            stall_iterations: 100,
            per_pose: true,
            ridge: 1e-8,
            sqp_iterations: 8,
            poised_lambda: 10.0,
            two_sided: true,
            mode_gap: 0.1,
            global: GlobalPhase::Restart,
            samples: 0,
            starts: 3,
            restarts: 3,
            restart_budget: 0,
            restart_gain: 1e-3,
        }
    }
}

#[derive(Clone, Debug, Default)]
pub struct TrustRegion {
    pub settings: TrSettings,
}

impl TrustRegion {
    pub fn new(settings: TrSettings) -> Self {
        TrustRegion { settings }
    }

    /// The baseline: the same solver modelling only F.
    pub fn baseline(mut settings: TrSettings) -> Self {
        settings.per_pose = false;
        TrustRegion { settings }
    }
}

/// One point of the interpolation set.
#[derive(Clone, Debug)]
struct YPoint {
    u: Vec<f64>,
    /// The modelled values (every pose, or F alone).
    vals: Vec<f64>,
    /// The next value above each pose's (empty if unknown or not modelled).
    second: Vec<f64>,
    f: f64,
    feasible: bool,
    id: usize,
}

struct Ctx<'e, 'p> {
    ev: &'e mut Evaluator<'p>,
    s: TrSettings,
    name: &'static str,
    sc: Scaling,
    n: usize,
    agg: Aggregate,
    /// Linear constraints in unit variables: a_u' u <= b_u (the study's, then the
    /// problem's geometric rules, which probes keep too).
    lin: Vec<(Vec<f64>, f64)>,
    limit: usize,
    best: RunBest,
    iterations: usize,
    qp_failures: usize,
    geometry_steps: usize,
    notes: Vec<String>,
}

/// The explicit constraints in unit variables (borrowed from the context).
struct UnitFeasible<'c> {
    ev: &'c Evaluator<'c>,
    sc: &'c Scaling,
    lin: &'c [(Vec<f64>, f64)],
}

impl UnitFeasible<'_> {
    fn x(&self, u: &[f64]) -> Vec<f64> {
        self.sc.from_unit(u)
    }

    fn explicit_ok(&self, u: &[f64]) -> bool {
        self.ev.violation(&self.x(u)).is_none()
            && self.lin.iter().all(|(a, b)| {
                a.iter().zip(u).map(|(x, y)| x * y).sum::<f64>() <= b + 1e-12 * (1.0 + b.abs())
            })
    }
}

impl Feasible for UnitFeasible<'_> {
    fn mass(&self, u: &[f64]) -> f64 {
        self.ev.problem().mass(&self.x(u))
    }

    fn mass_gradient(&self, u: &[f64]) -> Vec<f64> {
        self.sc
            .grad_to_unit(&self.ev.problem().mass_gradient(&self.x(u)))
    }

    fn mass_hessian(&self, u: &[f64]) -> Vec<f64> {
        let n = u.len();
        let mut h = self.ev.problem().mass_hessian(&self.x(u));
        for i in 0..n {
            for j in 0..n {
                h[i * n + j] *= self.sc.width(i) * self.sc.width(j);
            }
        }
        h
    }

    fn mass_max(&self) -> f64 {
        self.ev.mass_max()
    }

    fn linear(&self) -> &[(Vec<f64>, f64)] {
        self.lin
    }

    fn explicit(&self, u: &[f64]) -> Vec<(f64, Vec<f64>)> {
        self.ev
            .problem()
            .explicit_rows(&self.x(u))
            .into_iter()
            .map(|r| (r.value, self.sc.grad_to_unit(&r.gradient)))
            .collect()
    }

    /// Newton-type projection onto {mass <= cap, linear constraints, explicit rows} within
    /// the unit box:
    /// steps along the gradients of the violated constraints, components blocked by a bound
    /// left out. Exact: the result passes the evaluator's own test, else None.
    fn restore(&self, u: &[f64]) -> Option<Vec<f64>> {
        let n = u.len();
        let mut u: Vec<f64> = u.iter().map(|v| v.clamp(0.0, 1.0)).collect();
        let mmax = self.ev.mass_max();
        let target = mmax - 1e-10 * mmax.abs();
        let step_along = |u: &mut Vec<f64>, g: &[f64], excess: f64| -> bool {
            let free: Vec<f64> = (0..n)
                .map(|i| {
                    if (u[i] <= 0.0 && g[i] > 0.0) || (u[i] >= 1.0 && g[i] < 0.0) {
                        0.0
                    } else {
                        g[i]
                    }
                })
                .collect();
            let gg: f64 = free.iter().map(|v| v * v).sum();
            if !(gg > 0.0 && gg.is_finite()) {
                return false;
            }
            let t = excess / gg;
            for i in 0..n {
                u[i] = (u[i] - t * free[i]).clamp(0.0, 1.0);
            }
            true
        };
        for _ in 0..40 {
            if self.explicit_ok(&u) {
                return Some(u);
            }
            let mut moved = false;
            let m = self.mass(&u);
            if m > target {
                let g = self.mass_gradient(&u);
                moved |= step_along(&mut u, &g, m - target);
            }
            for (a, b) in self.lin {
                let v: f64 = a.iter().zip(&u).map(|(x, y)| x * y).sum::<f64>() - b;
                if v > 0.0 {
                    moved |= step_along(&mut u, a, v + 1e-12 * (1.0 + b.abs()));
                }
            }
            for (g, grad) in self.explicit(&u) {
                if g < 0.0 {
                    // along +grad g: step_along descends its argument, so pass -grad
                    let neg: Vec<f64> = grad.iter().map(|v| -v).collect();
                    moved |= step_along(&mut u, &neg, -g + 1e-10);
                }
            }
            if !moved {
                break;
            }
        }
        self.explicit_ok(&u).then_some(u)
    }
}

/// The models of one iteration, all about the centre `base`.
#[derive(Clone, Debug)]
struct Models {
    base: Vec<f64>,
    /// Every pose's value (or F alone).
    f: Vec<Quadratic>,
    /// Per pose (where the problem gives second values): the models of the sum f1 + f2 and
    /// of the signed gap; see [`branches`].
    pair: Vec<Option<(Quadratic, Quadratic)>>,
    /// Poses near a crossing: their step rows are the two branches.
    crossing: Vec<bool>,
}

/// How a local run ended.
struct LocalEnd {
    status: Status,
    /// Best feasible F of the run (NEG_INFINITY if none).
    f: f64,
    u: Option<Vec<f64>>,
}

impl<'e, 'p> Ctx<'e, 'p> {
    fn feas(&self) -> UnitFeasible<'_> {
        UnitFeasible {
            ev: self.ev,
            sc: &self.sc,
            lin: &self.lin,
        }
    }

    fn x(&self, u: &[f64]) -> Vec<f64> {
        self.sc.from_unit(u)
    }

    /// Bounds and geometry (what a probe must satisfy).
    fn hard_ok(&self, u: &[f64]) -> bool {
        self.ev.screen_hard(&self.x(u)).is_ok()
    }

    fn feasible(&self, u: &[f64]) -> bool {
        self.ev.screen(&self.x(u)).is_ok()
    }

    fn out_of_budget(&self) -> Option<Status> {
        if self.ev.is_interrupted() {
            Some(Status::Interrupted)
        } else if self.ev.evaluations() >= self.limit {
            Some(Status::BudgetExhausted)
        } else {
            None
        }
    }

    fn stop_reason(&self) -> Status {
        self.out_of_budget().unwrap_or(Status::BudgetExhausted)
    }

    /// Evaluate designs; probes (two-sided geometry) may break the explicit constraints.
    fn eval_batch(&mut self, us: &[Vec<f64>], probe: bool) -> Vec<Record> {
        let xs: Vec<Vec<f64>> = us.iter().map(|u| self.x(u)).collect();
        let recs = if probe && self.s.two_sided {
            self.ev.evaluate_probes(&xs, self.name, self.limit)
        } else {
            self.ev.evaluate_batch_limited(&xs, self.name, self.limit)
        };
        for r in &recs {
            self.best.see(r);
        }
        recs
    }

    fn ypoint(&self, u: &[f64], r: &Record) -> Option<YPoint> {
        if !r.was_evaluated() || r.error.is_some() {
            return None;
        }
        let f = r.objective?;
        let vals = if self.s.per_pose {
            r.per_pose.clone()
        } else {
            vec![f]
        };
        if vals.is_empty() || vals.iter().any(|v| !v.is_finite()) {
            return None;
        }
        let second = if self.s.per_pose && self.s.mode_gap > 0.0 && r.second.len() == vals.len() {
            r.second.clone()
        } else {
            vec![]
        };
        Some(YPoint {
            u: u.to_vec(),
            vals,
            second,
            f,
            feasible: r.feasible,
            id: r.id,
        })
    }

    /// A feasible start near u0: u0 itself, its exact restoration, or (if that fails) the
    /// farthest feasible point towards the lower bounds.
    fn make_feasible(&self, u0: &[f64]) -> Option<Vec<f64>> {
        if self.feasible(u0) {
            return Some(u0.to_vec());
        }
        if let Some(u) = self.feas().restore(u0) {
            if self.hard_ok(&u) {
                return Some(u);
            }
        }
        super::solver::scale_into_feasible(self.ev, &self.sc, u0)
    }

    fn agg_of(&self, vals: &[f64]) -> f64 {
        if self.s.per_pose {
            self.agg.apply(vals).unwrap_or(f64::NEG_INFINITY)
        } else {
            vals[0]
        }
    }

    fn rule(&self, row_pose: &[usize]) -> RowRule {
        RowRule {
            aggregate: if self.s.per_pose {
                self.agg
            } else {
                Aggregate::Min
            },
            margin: self.s.active_margin,
            pose: row_pose.to_vec(),
        }
    }

    /// The rows of the step problem with the pose each belongs to: the pose models, both
    /// branches of a crossing pair.
    fn rows(&self, m: &Models) -> (Vec<Quadratic>, Vec<usize>) {
        let mut rows = Vec::with_capacity(m.f.len());
        let mut pose = Vec::with_capacity(m.f.len());
        for p in 0..m.f.len() {
            match m.pair[p].as_ref().filter(|_| m.crossing[p]) {
                Some((sum, gap)) => {
                    // the lower branch at the centre first
                    let s = if gap.c >= 0.0 { 0.5 } else { -0.5 };
                    rows.push(Quadratic::combination(&[(sum, 0.5), (gap, -s)]));
                    rows.push(Quadratic::combination(&[(sum, 0.5), (gap, s)]));
                    pose.extend([p, p]);
                }
                None => {
                    rows.push(m.f[p].clone());
                    pose.push(p);
                }
            }
        }
        (rows, pose)
    }

    /// The model of F at d: the aggregate over poses of each pose's lowest row.
    fn model_f(&self, rows: &[Quadratic], pose: &[usize], d: &[f64]) -> f64 {
        if rows.len() == 1 {
            return rows[0].value(d);
        }
        let np = pose.last().map_or(0, |p| p + 1);
        let mut v = vec![f64::INFINITY; np];
        for (r, &p) in rows.iter().zip(pose) {
            v[p] = v[p].min(r.value(d));
        }
        self.agg_of(&v)
    }

    fn center(y: &[YPoint]) -> Option<usize> {
        let mut kc: Option<usize> = None;
        for (k, p) in y.iter().enumerate() {
            if !p.feasible {
                continue;
            }
            if kc.is_none_or(|c| p.f > y[c].f || (p.f == y[c].f && p.id < y[c].id)) {
                kc = Some(k);
            }
        }
        kc
    }

    /// Initial points: planned around u0; evaluated points of earlier runs (the cache, e.g.
    /// a neighbouring cap's or an earlier local run's) stand in for planned ones within
    /// rho / 5 of them.
    fn initial_set(&mut self, u0: &[f64], rho: f64, npt: usize) -> Result<Vec<YPoint>, Status> {
        let ok = |u: &[f64]| self.hard_ok(u);
        let planned = geometry::initial_points(u0, rho, npt, &ok);
        let known: Vec<(Vec<f64>, Record)> = self
            .ev
            .history()
            .iter()
            .filter(|r| r.was_evaluated() && r.error.is_none() && r.objective.is_some())
            .map(|r| (self.sc.to_unit(&r.x), r.clone()))
            .filter(|(u, _)| dist(u, u0) <= 2.0 * rho)
            .collect();
        let mut used = vec![false; known.len()];
        let mut pts: Vec<Vec<f64>> = Vec::with_capacity(planned.len());
        for (k, p) in planned.iter().enumerate() {
            if k == 0 {
                pts.push(p.clone());
                continue;
            }
            let mut pick = None;
            let mut bd = 0.2 * rho;
            for (j, (u, _)) in known.iter().enumerate() {
                let dd = dist(u, p);
                if !used[j] && dd <= bd && dist(u, u0) > 0.5 * rho {
                    bd = dd;
                    pick = Some(j);
                }
            }
            match pick {
                Some(j) => {
                    used[j] = true;
                    // the exact stored design, so the cache serves it
                    pts.push(known[j].0.clone());
                }
                None => pts.push(p.clone()),
            }
        }
        let recs = self.eval_batch(&pts, true);
        if recs.len() < pts.len() {
            return Err(self.stop_reason());
        }
        Ok(pts
            .iter()
            .zip(&recs)
            .filter_map(|(u, r)| self.ypoint(u, r))
            .collect())
    }

    /// Models of every pose about y[kopt], the least-change update of `old`. Drops points
    /// that make the system singular (nearest pairs first).
    fn build(
        &mut self,
        y: &mut Vec<YPoint>,
        kopt: &mut usize,
        old: Option<&Models>,
    ) -> Option<(Kkt, Models)> {
        let kkt = self.kkt_of(y, kopt)?;
        let base = y[*kopt].u.clone();
        Some(self.fit(kkt, y, base, old))
    }

    /// The KKT inverse of the set about y[kopt] (what geometry needs), dropping points
    /// that make it singular.
    fn kkt_of(&mut self, y: &mut Vec<YPoint>, kopt: &mut usize) -> Option<Kkt> {
        loop {
            let pts: Vec<Vec<f64>> = y.iter().map(|p| p.u.clone()).collect();
            let base = y[*kopt].u.clone();
            match Kkt::new(&pts, &base) {
                Ok(kkt) => return Some(kkt),
                Err(_) => {
                    if y.len() <= self.n + 2 {
                        self.notes
                            .push("interpolation set became degenerate".into());
                        return None;
                    }
                    // drop the point nearest to another one (never the centre)
                    let mut worst = None;
                    let mut wd = f64::INFINITY;
                    for i in 0..y.len() {
                        for j in 0..y.len() {
                            if i != j && i != *kopt {
                                let d = dist(&y[i].u, &y[j].u);
                                if d < wd {
                                    wd = d;
                                    worst = Some(i);
                                }
                            }
                        }
                    }
                    let w = worst?;
                    y.remove(w);
                    if w < *kopt {
                        *kopt -= 1;
                    }
                }
            }
        }
    }

    /// Fit the pose models, and for crossing pairs (Min objective, second values at every
    /// point, the two values within `mode_gap` somewhere in the set) the sum and the signed
    /// gap, with one KKT inverse: one right-hand side per modelled quantity.
    fn fit(&self, kkt: Kkt, y: &[YPoint], base: Vec<f64>, old: Option<&Models>) -> (Kkt, Models) {
        let npose = y[0].vals.len();
        let m = y.len();
        let n = self.n;
        let kc = y
            .iter()
            .position(|p| p.u == base)
            .expect("the base is a point of the set");
        let sh: Option<Vec<f64>> = old.map(|o| (0..n).map(|i| base[i] - o.base[i]).collect());
        let can_pair = self.s.per_pose
            && matches!(self.agg, Aggregate::Min | Aggregate::Mean)
            && self.s.mode_gap > 0.0
            && y.iter().all(|p| p.second.len() == npose);
        let delta: Vec<Vec<f64>> = y
            .iter()
            .map(|p| (0..n).map(|i| p.u[i] - base[i]).collect())
            .collect();
        let radius = delta
            .iter()
            .map(|d| d.iter().map(|x| x * x).sum::<f64>().sqrt())
            .fold(0.0f64, f64::max)
            .max(1e-12);
        // per pose: signed gaps at the points, and the old models about this base. Every
        // pose's sum and signed gap are modelled (so that a pose has their curvature in
        // memory when it comes to a crossing); only the candidates' sides are fitted.
        let mut paired: Vec<(usize, Vec<f64>, Option<(Quadratic, Quadratic)>)> = Vec::new();
        let mut crossing = vec![false; npose];
        if can_pair {
            // poses that may decide a step (within mode_gap of F at the centre) whose two
            // values come within mode_gap of each other somewhere in the set
            // (for Mean every pose counts)
            let fc = y[kc].f;
            let mean = self.agg == Aggregate::Mean;
            let cands: Vec<usize> = (0..npose)
                .filter(|&p| mean || y[kc].vals[p] <= fc + self.s.mode_gap * fc.abs())
                .filter(|&p| {
                    y.iter()
                        .any(|q| q.second[p] - q.vals[p] <= self.s.mode_gap * q.vals[p].abs())
                })
                .collect();
            let gaps: Vec<Vec<f64>> = y
                .iter()
                .map(|q| {
                    cands
                        .iter()
                        .map(|&p| (q.second[p] - q.vals[p]).max(0.0))
                        .collect()
                })
                .collect();
            // slopes of the squared gaps at the centre (minimum Frobenius norm models): one
            // hint for the sides of each crossing
            let sq: Vec<Vec<f64>> = gaps
                .iter()
                .map(|g| g.iter().map(|v| v * v).collect())
                .collect();
            let sq_models = if cands.is_empty() {
                vec![]
            } else {
                kkt.fit(&sq, None)
            };
            // independent per pose: in parallel (the results are collected in pose order, so
            // bit for bit the same for any thread count)
            use rayon::prelude::*;
            for &p in &cands {
                crossing[p] = true;
            }
            let slot: Vec<Option<usize>> = (0..npose)
                .map(|p| cands.iter().position(|&c| c == p))
                .collect();
            paired = (0..npose)
                .into_par_iter()
                .map(|p| {
                    let gap: Vec<f64> = y
                        .iter()
                        .map(|q| (q.second[p] - q.vals[p]).max(0.0))
                        .collect();
                    let prev = old.zip(sh.as_ref()).and_then(|(o, sh)| {
                        o.pair[p]
                            .as_ref()
                            .map(|(sq, lq)| (sq.shifted(sh), lq.shifted(sh)))
                    });
                    // the previous signed gap at the points (moved to this centre)
                    let prior: Option<Vec<f64>> = prev
                        .as_ref()
                        .map(|(_, lq)| delta.iter().map(|d| lq.value(d)).collect());
                    let Some(j) = slot[p] else {
                        // far from any crossing: the sides the previous model gave, or all on
                        // the centre's
                        let plus = vec![1.0; m];
                        let signs = match &prior {
                            Some(prior) => branches::keep_prior_sides(prior, &gap, &plus),
                            None => plus,
                        };
                        let signed: Vec<f64> = (0..m).map(|k| signs[k] * gap[k]).collect();
                        return (p, signed, prev);
                    };
                    // warm start: where the previous signed gap (moved to this centre) still
                    // explains every point's gap to within a fifth, its sides are the fit's
                    // answer and no fit is needed
                    if let Some(prior) = &prior {
                        if branches::prior_explains(prior, &gap) {
                            let signed: Vec<f64> = (0..m)
                                .map(|k| if prior[k] < 0.0 { -gap[k] } else { gap[k] })
                                .collect();
                            return (p, signed, prev);
                        }
                    }
                    let mut hints: Vec<Vec<f64>> = Vec::new();
                    if let Some((_, lq)) = &prev {
                        // the fit puts the centre on the positive side
                        let sign = if lq.c < 0.0 { -1.0 } else { 1.0 };
                        hints.push(lq.g.iter().map(|v| sign * v).collect());
                    }
                    if gap[kc] > 0.0 {
                        hints.push(sq_models[j].g.iter().map(|v| v / (2.0 * gap[kc])).collect());
                    }
                    let hr: Vec<&[f64]> = hints.iter().map(|h| &h[..]).collect();
                    let fitted = branches::crossing_signs(&delta, &gap, kc, &hr, radius);
                    // keep the previous model's naming of the branches as a whole (the
                    // centre's side is no guide where the centre sits on the crossing), so
                    // that the least-change update compares like with like. Flipping the set
                    // as a whole, not point by point, keeps the fit's partition of the set:
                    // on the solvers study's five starts, point-by-point sides took a median
                    // 169 evaluations to 99 % of the optimum, the whole-set flip 119.
                    let mut signed: Vec<f64> = (0..m).map(|k| fitted[k] * gap[k]).collect();
                    if let Some(prior) = &prior {
                        let agree: f64 = (0..m).map(|k| prior[k] * signed[k]).sum();
                        if agree < 0.0 {
                            signed.iter_mut().for_each(|v| *v = -*v);
                        }
                    }
                    (p, signed, prev)
                })
                .collect();
        }
        let vals: Vec<Vec<f64>> = (0..m)
            .map(|k| {
                let mut v = y[k].vals.clone();
                for (p, signed, _) in &paired {
                    v.push(y[k].vals[*p] + y[k].second[*p]);
                    v.push(signed[k]);
                }
                v
            })
            .collect();
        let old_all: Option<Vec<Quadratic>> = old.zip(sh.as_ref()).map(|(o, sh)| {
            let mut all: Vec<Quadratic> = o.f.iter().map(|q| q.shifted(sh)).collect();
            for (_, _, prev) in &paired {
                match prev {
                    Some((sq, lq)) => {
                        all.push(sq.clone());
                        all.push(lq.clone());
                    }
                    None => {
                        all.push(Quadratic::zero(n));
                        all.push(Quadratic::zero(n));
                    }
                }
            }
            all
        });
        let mut all = kkt.fit(&vals, old_all.as_deref());
        if all
            .iter()
            .any(|q| !q.c.is_finite() || q.g.iter().any(|v| !v.is_finite()))
        {
            // a least-change update that went bad: rebuild from scratch
            all = kkt.fit(&vals, None);
        }
        let extra = all.split_off(npose);
        let mut pair: Vec<Option<(Quadratic, Quadratic)>> = vec![None; npose];
        for (j, (p, _, _)) in paired.iter().enumerate() {
            pair[*p] = Some((extra[2 * j].clone(), extra[2 * j + 1].clone()));
        }
        (
            kkt,
            Models {
                base,
                f: all,
                pair,
                crossing,
            },
        )
    }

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

    /// One trust-region run from the feasible unit point u0 with initial radius rho0.
    fn local_run(&mut self, u0: &[f64], rho0: f64) -> LocalEnd {
        let n = self.n;
        let end = |status, y: &[YPoint]| {
            let kc = Self::center(y);
            LocalEnd {
                status,
                f: kc.map_or(f64::NEG_INFINITY, |k| y[k].f),
                u: kc.map(|k| y[k].u.clone()),
            }
        };
        let qmax = (n + 1) * (n + 2) / 2;
        let npt = if self.s.npt == 0 {
            (2 * n + 1).min(qmax)
        } else {
            self.s.npt.clamp(n + 2, qmax.max(n + 2))
        };
        let mut rho = rho0.clamp(1e-12, 0.5);
        let rho_end = self.s.rho_end.clamp(1e-15, rho);
        let mut delta = rho;
        let mut y = match self.initial_set(u0, rho, npt) {
            Ok(y) => y,
            Err(s) => {
                return LocalEnd {
                    status: s,
                    f: f64::NEG_INFINITY,
                    u: None,
                }
            }
        };
        let Some(mut kopt) = Self::center(&y) else {
            self.notes
                .push("no feasible point in the initial set".into());
            return end(Status::NoFeasiblePoint, &y);
        };
        let mut old: Option<Models> = None;
        let mut mult: Vec<f64> = Vec::new();
        let mut mu = 0.0;
        let mut best_f = y[kopt].f;
        let mut since = 0usize;
        let mut geo_at_rho = 0usize;
        loop {
            if let Some(s) = self.out_of_budget() {
                return end(s, &y);
            }
            if since >= self.s.stall_iterations.max(1) {
                return end(Status::Stalled, &y);
            }
            self.iterations += 1;
            since += 1;
            // refill a short set first
            if y.len() < npt {
                let r = delta.max(rho);
                if let Some(u) = self.fill_point(&y, kopt, r) {
                    if let Err(s) = self.geometry_eval(&mut y, &mut kopt, None, u) {
                        return end(s, &y);
                    }
                    continue;
                }
            }
            let Some((kkt, models)) = self.build(&mut y, &mut kopt, old.as_ref()) else {
                return end(Status::Stalled, &y);
            };
            let uc = y[kopt].u.clone();
            let fopt = y[kopt].f;
            let (rows, row_pose) = self.rows(&models);
            old = Some(models);
            // the previous multipliers per pose, onto this iteration's rows (a pair's weight
            // on its lower branch)
            let prev: Vec<f64> = if mult.is_empty() {
                vec![]
            } else {
                let mut seen = vec![false; mult.len()];
                row_pose
                    .iter()
                    .map(|&p| {
                        if p < mult.len() && !seen[p] {
                            seen[p] = true;
                            mult[p]
                        } else {
                            0.0
                        }
                    })
                    .collect()
            };
            let step = subproblem::solve(
                &rows,
                &self.rule(&row_pose),
                &uc,
                delta,
                &self.feas(),
                &prev,
                mu,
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
                mult = vec![0.0; np];
                for (r, &p) in row_pose.iter().enumerate() {
                    mult[p] += step.multipliers[r];
                }
                mu = step.mass_multiplier;
            }
            let trial = self.acceptable(&uc, &step.d);
            let (dnorm, pred) = match &trial {
                Some(u) => {
                    let d: Vec<f64> = (0..n).map(|i| u[i] - uc[i]).collect();
                    (dist(u, &uc), self.model_f(&rows, &row_pose, &d) - fopt)
                }
                None => (0.0, 0.0),
            };
            let shortd = dnorm <= 0.5 * rho;
            let trfail = !(pred > 1e-12 * fopt.abs().max(1e-300));
            if debug() {
                eprintln!(
                    "tr it {:4} ev {:4} rho {:.2e} delta {:.2e} F {:.6} pred {:+.3e} |d| {:.3e} qps {} rows {} pairs {} short {} fail {}",
                    self.iterations,
                    self.ev.evaluations(),
                    rho,
                    delta,
                    fopt,
                    pred,
                    dnorm,
                    step.qps,
                    step.multipliers.iter().filter(|&&m| m > 1e-6).count(),
                    rows.len() - row_pose.last().map_or(0, |p| p + 1),
                    shortd,
                    trfail
                );
            }
            let mut ratio = -1.0;
            let mut knew_tr: Option<usize> = None;
            if shortd || trfail {
                delta *= 0.1;
                if delta <= 1.5 * rho {
                    delta = rho;
                }
            } else {
                let u = trial.clone().unwrap();
                let Some(rec) = self.eval_batch(std::slice::from_ref(&u), false).pop() else {
                    return end(self.stop_reason(), &y);
                };
                match self.ypoint(&u, &rec) {
                    Some(p) if p.feasible => {
                        ratio = (p.f - fopt) / pred;
                        if debug() {
                            eprintln!("   step F {:.6} ratio {:.3}", p.f, ratio);
                        }
                        delta = if ratio <= self.s.eta1 {
                            (0.5 * delta).min(dnorm)
                        } else if ratio <= self.s.eta2 {
                            (0.5 * delta).max(dnorm)
                        } else {
                            (0.5 * delta).max(2.0 * dnorm).min(0.5)
                        };
                        if delta <= 1.5 * rho {
                            delta = rho;
                        }
                        let improved = p.f > fopt;
                        let pts: Vec<Vec<f64>> = y.iter().map(|q| q.u.clone()).collect();
                        knew_tr = if y.iter().any(|q| dist(&q.u, &u) <= 1e-14) {
                            None
                        } else {
                            geometry::replaced_point(&kkt, &pts, kopt, &u, improved, rho)
                        };
                        if let Some(k) = knew_tr {
                            y[k] = p;
                            if improved {
                                kopt = k;
                            }
                        }
                        if y[kopt].f > best_f {
                            best_f = y[kopt].f;
                            since = 0;
                        }
                    }
                    _ => {
                        // the evaluation failed: shrink as for a poor step
                        delta = (0.5 * delta).min(dnorm).max(rho);
                    }
                }
            }
            let uc = y[kopt].u.clone();
            let far = y
                .iter()
                .enumerate()
                .map(|(k, p)| (k, dist(&p.u, &uc)))
                .fold((kopt, 0.0), |a, b| if b.1 > a.1 { b } else { a });
            let close = far.1 <= delta.max(10.0 * rho);
            let bad1 = shortd || trfail || ratio <= self.s.eta1 || knew_tr.is_none();
            let bad2 = shortd || trfail || ratio <= 0.0 || knew_tr.is_none();
            let improve_geo = bad1 && !close;
            let reduce = bad2 && close && delta.max(dnorm) <= rho;
            if improve_geo {
                let delbar = (0.1 * far.1).min(delta).max(rho);
                if let Err(s) = self.geometry_step(&mut y, &mut kopt, far.0, delbar) {
                    return end(s, &y);
                }
            } else if reduce {
                // Criticality: the model sees no progress at this resolution. Before rho is
                // reduced (or the run ends), the set must be poised in the rho-ball.
                if geo_at_rho < n {
                    if let Some(k) = self.poorly_poised(&mut y, &mut kopt, rho) {
                        geo_at_rho += 1;
                        if let Err(s) = self.geometry_step(&mut y, &mut kopt, k, rho) {
                            return end(s, &y);
                        }
                        continue;
                    }
                }
                if rho <= rho_end {
                    // PRIMA's last step: a short step the model still expects to gain from is
                    // tried once before the run ends (BOBYQA skips short steps to protect the
                    // set, which no longer matters)
                    if shortd && !trfail && dnorm > 0.1 * rho_end {
                        if let Some(u) = &trial {
                            let Some(rec) = self.eval_batch(std::slice::from_ref(u), false).pop()
                            else {
                                return end(self.stop_reason(), &y);
                            };
                            if let Some(p) = self.ypoint(u, &rec) {
                                if p.feasible && p.f > y[kopt].f {
                                    let k = geometry::replaced_point(
                                        &kkt,
                                        &y.iter().map(|q| q.u.clone()).collect::<Vec<_>>(),
                                        kopt,
                                        u,
                                        true,
                                        rho,
                                    )
                                    .unwrap_or(kopt);
                                    y[k] = p;
                                }
                            }
                        }
                    }
                    return end(Status::Converged, &y);
                }
                let r = reduce_rho(rho, rho_end);
                delta = (0.5 * rho).max(r);
                rho = r;
                geo_at_rho = 0;
            }
        }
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

    /// Global phase: starts, local runs and restarts, sharing the budget.
    fn run_all(&mut self, u_start: &[f64], seed: u64) -> Status {
        let n = self.n;
        let Some(u0) = self.make_feasible(u_start) else {
            self.notes
                .push("start point could not be made feasible".into());
            return Status::NoFeasiblePoint;
        };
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
            let mut order: Vec<usize> = (0..recs.len()).filter(|&i| recs[i].feasible).collect();
            order.sort_by(|&a, &b| {
                let (fa, fb) = (recs[a].objective.unwrap(), recs[b].objective.unwrap());
                fb.total_cmp(&fa).then(recs[a].id.cmp(&recs[b].id))
            });
            starts.clear();
            for i in order {
                if starts.len() >= self.s.starts.max(1) {
                    break;
                }
                if starts
                    .iter()
                    .all(|s| dist(s, &us[i]) > 2.0 * self.s.rho_begin)
                {
                    starts.push(us[i].clone());
                }
            }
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

fn debug() -> bool {
    static D: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    *D.get_or_init(|| std::env::var_os("KEDOPT_TR_DEBUG").is_some())
}

/// BOBYQA's reduction of rho (Powell 2009, Sect. 6).
fn reduce_rho(rho: f64, rho_end: f64) -> f64 {
    let r = rho / rho_end;
    if r <= 16.0 {
        rho_end
    } else if r <= 250.0 {
        r.sqrt() * rho_end
    } else {
        0.1 * rho
    }
}

impl TrustRegion {
    /// The solver's name: "trust-region", or "tr-unstructured" with `per_pose` off.
    fn label(&self) -> &'static str {
        if self.settings.per_pose {
            "trust-region"
        } else {
            "tr-unstructured"
        }
    }
}

impl Solver for TrustRegion {
    fn name(&self) -> &str {
        self.label()
    }

    fn run(&self, ev: &mut Evaluator, seed: u64) -> SolverOutcome {
        let p = ev.problem();
        let sc = Scaling::new(ev.lower(), ev.upper());
        let n = sc.dim();
        let geometric = p.geometric_constraints();
        let lin = sc.unit_rows(ev.linear_constraints().iter().chain(geometric.iter()));
        let limit = super::solver::evaluation_limit(self.settings.max_evaluations);
        let agg = if self.settings.per_pose {
            ev.aggregate()
        } else {
            Aggregate::Min
        };
        let name = self.label();
        let u_start = sc.to_unit(&p.start());
        let mut ctx = Ctx {
            ev,
            s: self.settings.clone(),
            name,
            sc,
            n,
            agg,
            lin,
            limit,
            best: RunBest::default(),
            iterations: 0,
            qp_failures: 0,
            geometry_steps: 0,
            notes: Vec::new(),
        };
        let status = ctx.run_all(&u_start, seed);
        let mut message = format!(
            "{} iterations; {} geometry steps; {} QP failures",
            ctx.iterations, ctx.geometry_steps, ctx.qp_failures
        );
        if let Some(note) = ctx.notes.last() {
            message.push_str(&format!("; last note: {note}"));
        }
        SolverOutcome::finish(
            status,
            ctx.best.best.clone(),
            ctx.ev.evaluations(),
            ctx.iterations,
            ctx.qp_failures,
            message,
        )
    }
}

#[cfg(test)]
mod tests;
