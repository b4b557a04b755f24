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
//!   the run never reports `Converged` on a badly poised set. A local run is a state and a
//!   step (`local.rs`).
//! - **Global phase.** After a local run converges with budget to spare, a restart from the
//!   best point with the initial radius (its initial set reuses evaluated points where they
//!   fit) looks for a better basin; restarts go on while they pay. A Latin hypercube
//!   screening with several local runs is the other choice. See [`GlobalPhase`] and
//!   `global.rs`.
//!
//! Everything runs in unit variables (bounds mapped to [0, 1]). The method is deterministic:
//! the only parallel work is batches of evaluations, whose records the evaluator appends in
//! input order, so a seed gives the same history for any thread count.

pub mod branches;
pub mod geometry;
mod global;
mod local;
pub mod model;
pub mod subproblem;

use super::evaluator::{Evaluator, Record};
use super::problem::Aggregate;
use super::solver::{RunBest, Scaling, Solver, SolverOutcome, Status};
use geometry::dist;
use model::{Kkt, Quadratic};
use subproblem::{Feasible, RowRule};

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
    /// The black box's own constraint values (`Record::constraints`; empty if none).
    cons: Vec<f64>,
    f: f64,
    feasible: bool,
    id: usize,
}

/// One solver run: the evaluator, the settings, the unit scaling and the counters that the
/// local runs and the global phase share.
struct RunState<'e, 'p> {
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
    /// Phase 1: the start breaks a black-box constraint, and the local run maximises the
    /// least of the constraint values instead of F (the same models and steps, the
    /// constraints as the rows), until a point meets them all ([`RunState::run_all`]).
    phase1: bool,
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

    fn restore(&self, u: &[f64]) -> Option<Vec<f64>> {
        let broken = |u: &[f64]| {
            self.ev
                .problem()
                .explicit_violation(&self.x(u), 0.0)
                .is_some()
        };
        subproblem::restore(self, u, |u| self.explicit_ok(u), broken)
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
    /// The black box's constraints `c_k >= 0`, one model each (rows of the step's QP, as
    /// the mass is); empty where the problem has none or the set's points disagree on their
    /// count (an exchange round's older points).
    cons: Vec<Quadratic>,
}

impl<'e, 'p> RunState<'e, 'p> {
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
        if self.phase1 {
            // the constraints are the rows, their least is F; a point is a candidate centre
            // where it meets every other constraint
            r.objective?;
            if r.constraints.is_empty() || r.constraints.iter().any(|v| !v.is_finite()) {
                return None;
            }
            let f = r.constraints.iter().copied().fold(f64::INFINITY, f64::min);
            return Some(YPoint {
                u: u.to_vec(),
                vals: r.constraints.clone(),
                second: vec![],
                cons: vec![],
                f,
                feasible: self.ev.exact_violation(&r.x).is_none(),
                id: r.id,
            });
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
        if r.constraints.iter().any(|v| !v.is_finite()) {
            return None;
        }
        Some(YPoint {
            u: u.to_vec(),
            vals,
            second,
            cons: r.constraints.clone(),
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
        if self.phase1 {
            return Aggregate::Min.apply(vals).unwrap_or(f64::NEG_INFINITY);
        }
        if self.s.per_pose {
            self.agg.apply(vals).unwrap_or(f64::NEG_INFINITY)
        } else {
            vals[0]
        }
    }

    fn rule(&self, row_pose: &[usize]) -> RowRule {
        RowRule {
            aggregate: if self.phase1 {
                Aggregate::Min
            } else if self.s.per_pose {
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
        let mut centre: Option<usize> = None;
        for (k, p) in y.iter().enumerate() {
            if !p.feasible {
                continue;
            }
            if centre.is_none_or(|c| p.f > y[c].f || (p.f == y[c].f && p.id < y[c].id)) {
                centre = Some(k);
            }
        }
        centre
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
        let centre = y
            .iter()
            .position(|p| p.u == base)
            .expect("the base is a point of the set");
        let shift: Option<Vec<f64>> = old.map(|o| (0..n).map(|i| base[i] - o.base[i]).collect());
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
        // the constraints' models, where every point has the same count of them
        let ncons = y[centre].cons.len();
        let ncons = if y.iter().all(|p| p.cons.len() == ncons) {
            ncons
        } else {
            0
        };
        // The old models moved to this base, in the order of the fitted quantities: every
        // pose's value, then (with pairs) every pose's sum and signed gap, then the
        // constraints; and their values at the set's points, in one batch of matrix
        // products (the least-change fit needs them, and the branch sides need the old
        // signed gaps).
        let old_all: Option<Vec<Quadratic>> = old.zip(shift.as_ref()).map(|(o, shift)| {
            let mut all: Vec<Quadratic> = o.f.iter().map(|q| q.shifted(shift)).collect();
            if can_pair {
                for p in 0..npose {
                    match o.pair[p].as_ref() {
                        Some((sq, lq)) => {
                            all.push(sq.shifted(shift));
                            all.push(lq.shifted(shift));
                        }
                        None => {
                            all.push(Quadratic::zero(n));
                            all.push(Quadratic::zero(n));
                        }
                    }
                }
            }
            for k in 0..ncons {
                all.push(match o.cons.get(k) {
                    Some(q) if o.cons.len() == ncons => q.shifted(shift),
                    _ => Quadratic::zero(n),
                });
            }
            all
        });
        let at = old_all.as_deref().map(|o| kkt.values_at_points(o));
        // per pose: signed gaps at the points. Every pose's sum and signed gap are modelled
        // (so that a pose has their curvature in memory when it comes to a crossing); only
        // the candidates' sides are fitted.
        let (paired, crossing) = if can_pair {
            let prev_gap: Vec<Option<branches::PriorGap>> = match (old, &old_all, &at) {
                (Some(o), Some(all), Some(at)) => (0..npose)
                    .map(|p| {
                        let col = npose + 2 * p + 1;
                        o.pair[p].as_ref().map(|_| branches::PriorGap {
                            model: &all[col],
                            at_points: at.column(col).data.into_slice(),
                        })
                    })
                    .collect(),
                _ => vec![None; npose],
            };
            branches::pair_sides(
                y,
                centre,
                &kkt,
                &prev_gap,
                &delta,
                radius,
                self.s.mode_gap,
                self.agg == Aggregate::Mean,
            )
        } else {
            (vec![], vec![false; npose])
        };
        let vals: Vec<Vec<f64>> = (0..m)
            .map(|k| {
                let mut v = y[k].vals.clone();
                for (p, signed) in &paired {
                    v.push(y[k].vals[*p] + y[k].second[*p]);
                    v.push(signed[k]);
                }
                v.extend_from_slice(&y[k].cons[..ncons]);
                v
            })
            .collect();
        let mut all = match (&old_all, &at) {
            (Some(o), Some(at)) => kkt.fit_with_values_at_points(&vals, o, at),
            _ => kkt.fit(&vals, None),
        };
        if all
            .iter()
            .any(|q| !q.c.is_finite() || q.g.iter().any(|v| !v.is_finite()))
        {
            // a least-change update that went bad: rebuild from scratch
            all = kkt.fit(&vals, None);
        }
        let cons = all.split_off(all.len() - ncons);
        let extra = all.split_off(npose);
        let mut pair: Vec<Option<(Quadratic, Quadratic)>> = vec![None; npose];
        for (j, (p, _)) in paired.iter().enumerate() {
            pair[*p] = Some((extra[2 * j].clone(), extra[2 * j + 1].clone()));
        }
        (
            kkt,
            Models {
                base,
                f: all,
                pair,
                crossing,
                cons,
            },
        )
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
        let mut run = RunState {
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
            phase1: false,
        };
        let status = run.run_all(&u_start, seed);
        let mut message = format!(
            "{} iterations; {} geometry steps; {} QP failures",
            run.iterations, run.geometry_steps, run.qp_failures
        );
        if let Some(note) = run.notes.last() {
            message.push_str(&format!("; last note: {note}"));
        }
        SolverOutcome::finish(
            status,
            run.best.best.clone(),
            run.ev.evaluations(),
            run.iterations,
            run.qp_failures,
            message,
        )
    }
}

#[cfg(test)]
mod tests;
