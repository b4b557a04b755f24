//! The KED design problem: a study's free variables, its workspace and mass cap, as an
//! `optim::Problem` whose black box is the modal analysis at every pose.

use crate::analysis::{workspace_frequencies_on, AnalysisError};
use crate::exec::Executor;
use crate::kinematics::Pose;
use crate::mechanism::{Design, Field, ModelSpec};
use crate::optim::{Aggregate, EvalOutcome, ExplicitRow, LinearConstraint, Problem};

use std::sync::{Arc, Mutex};

use crate::mechanism::clearance::{least, ClearanceSearch, PairMinimum, SweepTraces};
use crate::mechanism::solids::{orbit, pair_name, Solids};

/// A memo keyed by a design's variable bits (`optim::evaluator::cache_key`).
type KeyMap<K, V> = crate::bits::BitsMap<K, V>;
use crate::study::{Objective, Study};

/// A linear rule `sum(coefficient * value of key) <= upper` as `(name, terms, upper)`.
pub type Rule = (String, Vec<(&'static str, f64)>, f64);

/// f1 at every workspace pose of a design; the mass is explicit.
#[derive(Clone, Debug)]
pub struct KedProblem {
    pub base: Design,
    pub keys: Vec<&'static str>,
    pub lower: Vec<f64>,
    pub upper: Vec<f64>,
    pub start: Vec<f64>,
    pub mass_max: f64,
    pub poses: Vec<Pose>,
    /// The FE model every design is analysed with (mesh and beam theory).
    pub model: ModelSpec,
    pub aggregate: Aggregate,
    pub linear: Vec<LinearConstraint>,
    /// `[optimise] min_slenderness`: span over larger section side of every member that a
    /// free variable sizes or spans ([`KedProblem::slenderness_rules`]).
    pub min_slenderness: Option<f64>,
    /// How each design's poses are run: the library's plain executor unless the caller
    /// chooses another ([`KedProblem::with_executor`]; the CLI's spins and pins).
    pub executor: Executor,
    /// `[optimise] min_clearance_m`: the members' clearance over the continuous workspace
    /// (docs/model.md Sect. 7), an explicit constraint of the design.
    pub clearance: Arc<ClearanceConstraint>,
    /// `[optimise] f1_min_hz` and `stiffness_min_n_per_um`: floors at every pose, the
    /// evaluation's black-box constraints ([`Floors`]).
    pub floors: Floors,
    /// `[optimise] maximise`: the per-pose value the objective aggregates, f1 [Hz] or the
    /// least lateral stiffness at the tool [N/um] (`floors.load`'s tool point).
    pub maximise: crate::study::Maximise,
    /// `keys` resolved once ([`Field::of`]), each with the key it was resolved from: a design
    /// is built from its variables thousands of times a run, and parsing the keys each time
    /// cost ten times the build (a key changed since is parsed again).
    fields: (Vec<&'static str>, Vec<Field>),
}

/// Floors at every grid pose, checked by the evaluation itself (black-box constraints,
/// `optim::EvalOutcome::Ok`): a design is feasible only if f1 >= `f1_min_hz` and the least
/// lateral stiffness at the tool >= `stiffness_min_n_per_um` at every pose. Their values are
/// relative, `value / floor - 1`, pose-major: at pose p, the frequency floor's then the
/// stiffness floor's (each where set).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Floors {
    pub f1_min_hz: Option<f64>,
    pub stiffness_min_n_per_um: Option<f64>,
    /// The tool point the stiffness is taken at (`[stiffness]`).
    pub load: crate::analysis::ToolLoad,
}

impl Floors {
    /// Floors per pose (0, 1 or 2).
    pub fn per_pose(&self) -> usize {
        self.f1_min_hz.is_some() as usize + self.stiffness_min_n_per_um.is_some() as usize
    }

    /// The constraint values of a design with f1 `f1[p]` and stiffness `k[p]` at pose p.
    pub fn values(&self, f1: &[f64], k: &[f64]) -> Vec<f64> {
        let mut out = Vec::with_capacity(self.per_pose() * f1.len());
        for p in 0..f1.len() {
            if let Some(f) = self.f1_min_hz {
                out.push(f1[p] / f - 1.0);
            }
            if let (Some(s), Some(kp)) = (self.stiffness_min_n_per_um, k.get(p)) {
                out.push(kp / s - 1.0);
            }
        }
        out
    }

    /// The least lateral stiffness at the tool at every pose [N/um], from a record's constraint
    /// values (`(c + 1) floor`); `None` without a stiffness floor.
    pub fn stiffness_values(&self, constraints: &[f64]) -> Option<Vec<f64>> {
        let s = self.stiffness_min_n_per_um?;
        let per = self.per_pose();
        let j = usize::from(self.f1_min_hz.is_some());
        Some(
            (0..constraints.len() / per)
                .map(|p| (constraints[p * per + j] + 1.0) * s)
                .collect(),
        )
    }

    /// f1 at every pose [Hz], from a record's constraint values (`(c + 1) floor`); `None`
    /// without a frequency floor.
    pub fn f1_values(&self, constraints: &[f64]) -> Option<Vec<f64>> {
        let f = self.f1_min_hz?;
        let per = self.per_pose();
        Some(
            (0..constraints.len() / per)
                .map(|p| (constraints[p * per] + 1.0) * f)
                .collect(),
        )
    }

    /// The least of [`Floors::stiffness_values`] [N/um].
    pub fn least_stiffness(&self, constraints: &[f64]) -> Option<f64> {
        self.stiffness_values(constraints)
            .map(|v| v.into_iter().fold(f64::INFINITY, f64::min))
    }

    /// Which floor and pose constraint value `k` is.
    pub fn name(&self, k: usize, poses: &[Pose]) -> String {
        let n = self.per_pose().max(1);
        let (p, j) = (k / n, k % n);
        let what = if self.f1_min_hz.is_some() && j == 0 {
            format!("f1 floor {} Hz", self.f1_min_hz.unwrap_or(0.0))
        } else {
            format!(
                "stiffness floor {} N/um",
                self.stiffness_min_n_per_um.unwrap_or(0.0)
            )
        };
        match poses.get(p) {
            Some(q) => format!(
                "{what} at pose {p} (theta1 = {:.2} deg, theta2 = {:.2} deg), value / floor - 1",
                q.theta1.to_degrees(),
                q.theta2.to_degrees()
            ),
            None => format!("{what} at pose {p}, value / floor - 1"),
        }
    }
}

/// The clearance over the continuous workspace as an explicit, semi-infinite constraint:
/// `clearance(pair, pose) >= floor` for every rule pair and every pose. Its exact test is the
/// workspace search (`mechanism::clearance`, memoised per design); the rows the solver
/// linearises are the pairs at the poses where evaluated designs had their least clearance
/// (learnt in history order, so a resumed run has the same rows).
#[derive(Debug)]
pub struct ClearanceConstraint {
    /// Least clearance every rule pair must keep [m].
    pub floor: f64,
    pub search: ClearanceSearch,
    /// (pair, pose) rows, in the order learnt.
    critical: Mutex<Arc<Vec<CriticalRow>>>,
    /// Solids of some design whose members the rows replace by their own design's (only the
    /// rows' members are built at each point).
    scratch: Solids,
    /// Per variable (in the order of the fields the rows were last asked with), the members it
    /// can move ([`moved_by`]): the rows' slopes are taken only in the variables that move
    /// one of their members.
    movers: Mutex<Option<Movers>>,
    /// (shared with its fresh copies: a design's search does not depend on what was learnt)
    memo: Arc<Mutex<KeyMap<Vec<u64>, Vec<PairMinimum>>>>,
    /// The exact test's refined pairs per design ([`ClearanceSearch::refined`]), and the
    /// traces of the last sweeps that make it cheap (shared with the fresh copies: neither
    /// depends on what was learnt, and the refined pairs do not depend on the traces).
    verdicts: Arc<Mutex<KeyMap<Vec<u64>, Arc<Vec<PairMinimum>>>>>,
    traces: Arc<Mutex<SweepTraces>>,
    /// The last rows asked for: (x, with gradients, rows learnt then, rows). The solver asks
    /// for the same point's rows several times a step (each SQP iteration from the centre,
    /// each restoration).
    row_memo: Mutex<std::collections::VecDeque<RowMemo>>,
    /// The feasibility tests' scans ([`Self::first_violation`]) per point x, for the rows
    /// learnt so far (the count they hold for): a trust-region step asks the same point again
    /// (its screen and its projection, at two tolerances), about 4 calls in 10 in the
    /// optimise study.
    violations: Mutex<ViolationMemo>,
    /// The rows' members ([`members_of`]) for the rows learnt so far (their count).
    row_members: Mutex<(usize, Arc<Vec<usize>>)>,
    /// The row evaluations' workspace ([`RowScratch`]), kept from call to call.
    row_scratch: Mutex<Option<RowScratch>>,
    /// What the constraint has cost: workspace searches and their nanoseconds, row
    /// evaluations and theirs ([`ClearanceConstraint::cost`]).
    /// (shared with its fresh copies: a study's cost adds up over its runs)
    spent: Arc<[std::sync::atomic::AtomicU64; 4]>,
}

type RowMemo = (Vec<u64>, bool, usize, Vec<ExplicitRow>);

/// What one evaluation of the rows ([`ClearanceConstraint::rows`]) works in, kept from call to
/// call: the solids whose rows' members are set to each design in turn (and a second set for
/// the one-sided steps), and the per-row buffers. Only the members of the rows are ever read
/// from either set, and each call sets them first.
#[derive(Debug)]
struct RowScratch {
    solids: Solids,
    stepped: Solids,
    /// Per row: its value (an image's is its original's), and for an original computed
    /// with slopes, its boxes at the design and where its clearance is realised.
    values: Vec<Option<f64>>,
    found: Vec<
        Option<(
            crate::geometry::Contact,
            crate::geometry::Obb,
            crate::geometry::Obb,
        )>,
    >,
}
/// The violation tests' scans ([`ClearanceConstraint::first_violation`]) for the rows learnt
/// so far.
#[derive(Debug, Default)]
struct ViolationMemo {
    /// Rows learnt when the scans were made.
    learnt: usize,
    /// The originals' members (the ones built at each point).
    members: Arc<Vec<usize>>,
    /// Per point x, how far its scan of the rows went.
    scans: KeyMap<Vec<u64>, Scan>,
    /// Solids whose members `members` are set to each point's design in turn.
    scratch: Option<Solids>,
}

/// One point's scan of the rows, in their order.
#[derive(Clone, Debug, Default)]
struct Scan {
    /// The next row to look at.
    next: usize,
    /// The values below zero of the rows scanned, in order (rare: mostly none or one).
    below: Vec<f64>,
}

/// Points whose scans are kept (then forgotten all at once): a step asks the same point
/// again within a few calls, and a bounded table (about 1 MB) stays in the L2 and L3 caches
/// where the unbounded one grew with the run.
const VIOLATION_MEMO: usize = 4096;
type Movers = (Vec<Field>, Arc<Vec<[bool; 23]>>);

/// A learnt row: a pair at a pose, with the pose's rotations of A and B.
#[derive(Clone, Debug)]
struct CriticalRow {
    pair: (usize, usize),
    pose: Pose,
    turns: (nalgebra::Matrix3<f64>, nalgebra::Matrix3<f64>),
    /// The earlier row this one is a mirror image of (`solids::orbit`): every design is
    /// symmetric, so the two have the same clearance and the same slopes at every design, and
    /// the image takes its original's instead of computing them again.
    image_of: Option<usize>,
}

/// The members of `rows`' pairs, each once, in order (the rows that are mirror images of
/// others left out: they take their originals' values).
fn members_of<'a>(rows: impl Iterator<Item = &'a CriticalRow>) -> Vec<usize> {
    let mut m: Vec<usize> = rows
        .filter(|r| r.image_of.is_none())
        .flat_map(|r| [r.pair.0, r.pair.1])
        .collect();
    m.sort_unstable();
    m.dedup();
    m
}

thread_local! {
    /// Open [`Spending`] guards on this thread (only the outermost one times).
    static SPENDING: std::cell::Cell<u32> = const { std::cell::Cell::new(0) };
}

/// A timing guard of [`ClearanceConstraint::spending`].
pub struct Spending<'a> {
    spent: &'a [std::sync::atomic::AtomicU64; 4],
    k: usize,
    t0: Option<std::time::Instant>,
    /// (not `Send`: the depth it undoes on drop is its own thread's)
    _thread: std::marker::PhantomData<*const ()>,
}

impl Drop for Spending<'_> {
    fn drop(&mut self) {
        SPENDING.with(|d| d.set(d.get() - 1));
        if let Some(t0) = self.t0 {
            self.spent[2 * self.k].fetch_add(
                t0.elapsed().as_nanos() as u64,
                std::sync::atomic::Ordering::Relaxed,
            );
        }
    }
}

/// Rows memoised (the last points asked for).
const ROW_MEMO: usize = 8;

/// What a run's clearance constraint cost.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ClearanceCost {
    pub searches: u64,
    pub search_s: f64,
    pub row_calls: u64,
    pub rows_s: f64,
}

/// Rows whose clearance exceeds the floor by more than this are left out (inactive) [m].
const ROW_BAND: f64 = 0.005;
/// Rows within this of the floor are linearised for the solver (with gradients) [m].
const GRADIENT_BAND: f64 = 0.002;
/// The exact test accepts a design whose least clearance is at least the floor plus this
/// [m]: the search is a refinement, so the optimum keeps a micrometre in hand.
pub const CLEARANCE_SAFETY: f64 = 1e-6;
/// Rows learnt per pair at most: enough for a least clearance that wanders along the rim as
/// the design changes (three stalled the exchange method in two caps of the Pareto study,
/// docs/model.md Sect. 7).
const ROWS_PER_PAIR: usize = 6;

impl ClearanceConstraint {
    pub fn new(floor: f64, search: ClearanceSearch) -> Self {
        ClearanceConstraint {
            floor,
            search,
            critical: Mutex::new(Arc::new(Vec::new())),
            scratch: Solids::new(&Design::default()),
            movers: Mutex::new(None),
            memo: Default::default(),
            verdicts: Default::default(),
            traces: Default::default(),
            row_memo: Mutex::new(Default::default()),
            violations: Mutex::new(Default::default()),
            row_members: Mutex::new(Default::default()),
            row_scratch: Mutex::new(None),
            spent: Default::default(),
        }
    }

    /// The same constraint with nothing learnt (its memo of searched designs kept: a design's
    /// search does not depend on what was learnt). Every run starts from this, so a run's rows
    /// come from its own history alone (and a solvers study's runs do not depend on their
    /// order).
    pub fn fresh(&self) -> Self {
        ClearanceConstraint {
            floor: self.floor,
            search: self.search.clone(),
            critical: Mutex::new(Arc::new(Vec::new())),
            scratch: self.scratch.clone(),
            movers: Mutex::new(None),
            memo: self.memo.clone(),
            verdicts: self.verdicts.clone(),
            traces: self.traces.clone(),
            row_memo: Mutex::new(Default::default()),
            violations: Mutex::new(Default::default()),
            row_members: Mutex::new(Default::default()),
            row_scratch: Mutex::new(None),
            spent: self.spent.clone(),
        }
    }

    /// The same rows with every mirror image computed for itself (tests: the images' copies
    /// against their own values and slopes).
    #[cfg(test)]
    fn without_images(&self) -> Self {
        let c = self.fresh();
        *c.critical.lock().unwrap() = Arc::new(
            self.critical
                .lock()
                .unwrap()
                .iter()
                .map(|r| CriticalRow {
                    image_of: None,
                    ..r.clone()
                })
                .collect(),
        );
        c
    }

    /// Searches and row evaluations so far, with the time they took.
    pub fn cost(&self) -> ClearanceCost {
        let v: Vec<u64> = self
            .spent
            .iter()
            .map(|a| a.load(std::sync::atomic::Ordering::Relaxed))
            .collect();
        ClearanceCost {
            searches: v[1],
            search_s: v[0] as f64 * 1e-9,
            row_calls: v[3],
            rows_s: v[2] as f64 * 1e-9,
        }
    }

    /// Counts one search (`k` = 0) or row evaluation (1) made (a memo's answer is not one).
    fn count(&self, k: usize) {
        self.spent[2 * k + 1].fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    }

    /// Times what the constraint costs the caller from now to the guard's drop into counter
    /// `k` (0: workspace tests, 1: rows): the whole call, its design's construction and its
    /// memo's lookups included. Only the outermost guard on a thread counts (a test that
    /// learns rows is timed once).
    pub fn spending(&self, k: usize) -> Spending<'_> {
        let outer = SPENDING.with(|d| d.replace(d.get() + 1)) == 0;
        Spending {
            spent: &self.spent,
            k,
            t0: outer.then(std::time::Instant::now),
            _thread: std::marker::PhantomData,
        }
    }

    /// The pairs' least clearances of `design` that the exact test needs (refined wherever
    /// they may come below the floor), memoised by the variable vector `x`.
    pub fn minima(&self, x: &[f64], design: &Design) -> Vec<PairMinimum> {
        let _t = self.spending(0);
        let key = crate::optim::evaluator::cache_key(x);
        if let Some(v) = self.memo.lock().expect("memo").get(&key) {
            return v.clone();
        }
        self.count(0);
        let v = self.search.search(design, self.floor + CLEARANCE_SAFETY);
        self.memo.lock().expect("memo").insert(key, v.clone());
        v
    }

    /// The pairs of `design` that may come below the floor, refined (the pairs [`Self::minima`]
    /// refines, the same values), memoised by `x`: the exact test needs no more, and near
    /// designs already searched it sweeps only the pairs their sweeps cannot rule out.
    /// `design` builds `x`'s design (`None`: impossible geometry, no verdict), needed only
    /// where the memo has no answer.
    fn refined(
        &self,
        x: &[f64],
        design: impl FnOnce() -> Option<Design>,
    ) -> Option<Arc<Vec<PairMinimum>>> {
        let key = crate::optim::evaluator::cache_key(x);
        if let Some(v) = self.verdicts.lock().expect("verdicts").get(&key) {
            return Some(Arc::clone(v));
        }
        let design = design()?;
        self.count(0);
        // The traces are updated in place under their lock: the solver thread screens its
        // designs one by one (`Evaluator::screen_hard`), so another test waiting here is rare,
        // and a copy per test (then dropped) cost more than the lock ever did.
        let v = {
            let mut traces = self.traces.lock().expect("traces");
            self.search
                .refined(&design, self.floor + CLEARANCE_SAFETY, &mut traces)
        };
        let v = Arc::new(v);
        self.verdicts
            .lock()
            .expect("verdicts")
            .insert(key, Arc::clone(&v));
        Some(v)
    }

    /// The exact test: the design's least clearance at least the floor (plus
    /// [`CLEARANCE_SAFETY`]); `x` keys the memo.
    pub fn check(&self, x: &[f64], design: &Design) -> Result<(), String> {
        self.check_with(x, || Some(design.clone()))
    }

    /// [`Self::check`] with `x`'s design built only where the memo has no verdict; a design
    /// of impossible geometry (`None`) passes (it is screened as such before this matters).
    fn check_with(&self, x: &[f64], design: impl FnOnce() -> Option<Design>) -> Result<(), String> {
        let Some(m) = self.refined(x, design) else {
            return Ok(());
        };
        let l = least(&m);
        if l.is_some_and(|l| l.clearance < self.floor + CLEARANCE_SAFETY) {
            // A design the rows let through but the workspace test refuses: its worst poses
            // become rows, or the solver would propose it again (the exchange method). The
            // solver calls this in its own deterministic order, also when resumed.
            self.learn_from(&m);
        }
        match l {
            Some(l) if l.clearance < self.floor + CLEARANCE_SAFETY => Err(format!(
                "clearance {:.3} mm < min_clearance_m {:.3} mm: {} at theta1 = {:.3} deg, theta2 = {:.3} deg",
                l.clearance * 1e3,
                self.floor * 1e3,
                pair_name(l.pair),
                l.pose.theta1.to_degrees(),
                l.pose.theta2.to_degrees()
            )),
            _ => Ok(()),
        }
    }

    fn learn(&self, x: &[f64], design: impl FnOnce() -> Option<Design>) {
        if let Some(m) = self.refined(x, design) {
            self.learn_from(&m);
        }
    }

    /// Rows at the refined pairs' minima below the row band (a pair at most
    /// `ROWS_PER_PAIR` poses, none twice).
    fn learn_from(&self, m: &[PairMinimum]) {
        let mut guard = self.critical.lock().expect("rows");
        // (a snapshot held by a row evaluation meanwhile keeps its own copy)
        let crit = Arc::make_mut(&mut guard);
        for p in m
            .iter()
            .filter(|p| p.refined && p.clearance < self.floor + ROW_BAND)
        {
            let same = crit.iter().filter(|r| r.pair == p.pair);
            let mut n = 0;
            let mut near = false;
            for CriticalRow { pose, .. } in same {
                n += 1;
                near |= (pose.theta1 - p.pose.theta1).abs() < 1e-3
                    && (pose.theta2 - p.pose.theta2).abs() < 1e-3;
            }
            if !near && n < ROWS_PER_PAIR {
                // (the search gives a pair's mirror images the exact mirrored poses)
                let image_of = crit.iter().position(|r| {
                    r.image_of.is_none()
                        && orbit(r.pair, r.pose).iter().any(|(q, qp)| {
                            *q == p.pair && qp.theta1 == p.pose.theta1 && qp.theta2 == p.pose.theta2
                        })
                });
                crit.push(CriticalRow {
                    pair: p.pair,
                    pose: p.pose,
                    turns: Solids::rotations(p.pose),
                    image_of,
                });
            }
        }
    }

    /// The members of the learnt rows `crit` ([`members_of`]), found once for each count of
    /// rows (rows are only ever added).
    fn row_members(&self, crit: &[CriticalRow]) -> Arc<Vec<usize>> {
        let mut m = self.row_members.lock().expect("row members");
        if m.0 != crit.len() || m.1.is_empty() {
            *m = (crit.len(), Arc::new(members_of(crit.iter())));
        }
        Arc::clone(&m.1)
    }

    /// The first row (in the order of [`Self::rows`]) whose value is below `-tol`: a row's
    /// exact clearance is computed only where its cheap lower bounds do not show it held.
    /// `design` builds `x`'s design, or `None` where its geometry is impossible (no row then);
    /// a memo's answer needs none.
    fn first_violation(
        &self,
        x: &[f64],
        design: impl FnOnce() -> Option<Design>,
        tol: f64,
    ) -> Option<f64> {
        // (under the lock: a run's rows are its own, and this is short)
        let crit = self.critical.lock().expect("rows");
        if crit.is_empty() {
            return None;
        }
        if !(tol >= 0.0) {
            // (the scans serve tolerances from 0 up; a negative one is computed for itself)
            let design = design()?;
            self.count(1);
            let solids = self
                .scratch
                .with_members_of(&design, &self.row_members(&crit));
            let cut = self.floor + CLEARANCE_SAFETY - tol + 1e-12;
            return crit.iter().filter(|r| r.image_of.is_none()).find_map(|r| {
                let c = solids.pair_clearance_turned(r.pair, &r.turns, cut)?;
                let value = c - self.floor - CLEARANCE_SAFETY;
                (value < ROW_BAND && !(value >= -tol)).then_some(value)
            });
        }
        let mut memo = self.violations.lock().expect("violation memo");
        if memo.learnt != crit.len() {
            // rows learnt since: the scans were of fewer rows
            memo.learnt = crit.len();
            memo.members = self.row_members(&crit);
            memo.scans.clear();
        }
        if memo.scans.len() >= VIOLATION_MEMO {
            memo.scans.clear();
        }
        let key = crate::optim::evaluator::cache_key(x);
        let mut scan = match memo.scans.get(&key) {
            Some(s) => {
                // the rows found below zero so far, in order: the first below -tol answers
                if let Some(&v) = s.below.iter().find(|&&v| !(v >= -tol)) {
                    return Some(v);
                }
                if s.next == crit.len() {
                    return None;
                }
                s.clone()
            }
            None => Scan::default(),
        };
        let design = design()?;
        self.count(1);
        let ViolationMemo {
            members, scratch, ..
        } = &mut *memo;
        let solids = scratch.get_or_insert_with(|| self.scratch.clone());
        solids.set_members_of(&design, members);
        // The scan goes on from where an earlier one at this point stopped, with the cut of
        // tolerance 0: a clearance at least this leaves its row's value above 0 (with room
        // for the rounding of the subtraction). A distance below a tolerance's own (lower)
        // cut is found the same either way, and a row whose value lies between the two is no
        // violation at that tolerance, so every tolerance's answer is the first of the
        // scan's values below -tol: the answer the scan with its own cut gives.
        let cut = self.floor + CLEARANCE_SAFETY + 1e-12;
        let mut answer = None;
        while scan.next < crit.len() {
            let r = &crit[scan.next];
            scan.next += 1;
            // (an image holds where its original does: the same clearance)
            if r.image_of.is_some() {
                continue;
            }
            let Some(c) = solids.pair_clearance_turned(r.pair, &r.turns, cut) else {
                continue;
            };
            let value = c - self.floor - CLEARANCE_SAFETY;
            if !(value >= 0.0) {
                scan.below.push(value);
                if !(value >= -tol) {
                    answer = Some(value);
                    break;
                }
            }
        }
        memo.scans.insert(key, scan);
        answer
    }

    /// The rows at the learnt poses, with one-sided-difference gradients in the variables
    /// `fields` where `gradients`; `design` builds `x`'s design as for
    /// [`Self::first_violation`].
    fn rows(
        &self,
        x: &[f64],
        design: impl FnOnce() -> Option<Design>,
        fields: &[Field],
        gradients: bool,
    ) -> Vec<ExplicitRow> {
        let key = crate::optim::evaluator::cache_key(x);
        // one snapshot of the learnt rows serves the memo's key and the rows themselves
        let crit = Arc::clone(&self.critical.lock().expect("rows"));
        let learnt = crit.len();
        if let Some(hit) = self
            .row_memo
            .lock()
            .expect("row memo")
            .iter()
            .find(|m| m.0 == key && m.1 == gradients && m.2 == learnt)
        {
            return hit.3.clone();
        }
        let Some(design) = design() else {
            return vec![];
        };
        self.count(1);
        let r = self.rows_inner(crit, x, &design, fields, gradients);
        let mut memo = self.row_memo.lock().expect("row memo");
        if memo.len() >= ROW_MEMO {
            memo.pop_front();
        }
        memo.push_back((key, gradients, learnt, r.clone()));
        r
    }
    fn rows_inner(
        &self,
        crit: Arc<Vec<CriticalRow>>,
        x: &[f64],
        design: &Design,
        fields: &[Field],
        gradients: bool,
    ) -> Vec<ExplicitRow> {
        if crit.is_empty() {
            return vec![];
        }
        let mut guard = self.row_scratch.lock().expect("row scratch");
        let RowScratch {
            solids,
            stepped: sp,
            values,
            found,
        } = guard.get_or_insert_with(|| RowScratch {
            solids: self.scratch.clone(),
            stepped: self.scratch.clone(),
            values: Vec::new(),
            found: Vec::new(),
        });
        // only the rows' members are built
        let row_members = self.row_members(&crit);
        solids.set_members_of(design, &row_members);
        let solids = &*solids;
        // the rows near activity: a row's exact value is computed only below the band (an
        // image's is its original's); the solver's linearisation keeps only the rows within
        // the narrower gradient band, so the distances are cut off there
        let band = self.floor + CLEARANCE_SAFETY + if gradients { GRADIENT_BAND } else { ROW_BAND };
        let turned = |s: &Solids, r: &CriticalRow| {
            let (ra, rb) = &r.turns;
            (
                s.member_turned(r.pair.0, ra, rb),
                s.member_turned(r.pair.1, ra, rb),
            )
        };
        values.clear();
        // with slopes, where each original's clearance is realised (geometry::Contact), found
        // with its value: the same distance computation (and the row's boxes, which the
        // slopes start from)
        found.clear();
        found.resize(crit.len(), None);
        for (k, r) in crit.iter().enumerate() {
            let c = match r.image_of {
                Some(i) => values[i],
                None if gradients => {
                    let (a, b) = turned(solids, r);
                    found[k] = crate::geometry::contact_below(&a, &b, band).map(|c| (c, a, b));
                    found[k].map(|(c, ..)| c.distance - self.floor - CLEARANCE_SAFETY)
                }
                None => solids
                    .pair_clearance_turned(r.pair, &r.turns, band)
                    .map(|c| c - self.floor - CLEARANCE_SAFETY),
            };
            values.push(c);
        }
        // (row index, value) of the rows within the band
        let live: Vec<(usize, f64)> = values
            .iter()
            .enumerate()
            .filter_map(|(k, v)| v.filter(|&v| v < ROW_BAND).map(|v| (k, v)))
            .collect();
        if !gradients {
            return live
                .into_iter()
                .map(|(_, value)| ExplicitRow {
                    value,
                    gradient: vec![],
                })
                .collect();
        }
        // the solver's linearisation: the rows near activity (a trust-region step moves a
        // clearance by millimetres at most; the others only need their values)
        let live: Vec<_> = live.into_iter().filter(|r| r.1 < GRADIENT_BAND).collect();
        if live.is_empty() {
            return vec![];
        }
        // The slopes of the originals (an image takes its original's, which is live too: the
        // same value): where each row's clearance is realised, the contact's points carried
        // by the boxes of a one-sided step in each variable (the envelope theorem,
        // geometry::Contact; at a fixed pose the boxes are affine in the lengths and sizes, so
        // the step's change is the slope up to rounding).
        let originals: Vec<usize> = (0..live.len())
            .filter(|&n| crit[live[n].0].image_of.is_none())
            .collect();
        // (with the row's two boxes at the design: a member a variable leaves alone keeps its
        // box, bit for bit)
        type Base = (
            crate::geometry::Contact,
            f64,
            crate::geometry::Obb,
            crate::geometry::Obb,
        );
        let contacts: Vec<Base> = originals
            .iter()
            .map(|&n| {
                let (c, a, b) = found[live[n].0].expect("a live original's contact was found");
                (c, c.gap(&a, &b), a, b)
            })
            .collect();
        let mut grads = vec![vec![0.0; x.len()]; live.len()];
        // only the originals' members are rebuilt for each variable
        let members = members_of(live.iter().map(|&(k, _)| &crit[k]));
        let movers = {
            let mut m = self.movers.lock().expect("movers");
            if m.as_ref().is_none_or(|(f, _)| f.as_slice() != fields) {
                *m = Some((
                    fields.to_vec(),
                    Arc::new(fields.iter().map(|&f| moved_by(f)).collect()),
                ));
            }
            Arc::clone(&m.as_ref().expect("just set").1)
        };
        // one scratch design and the second set of solids serve every variable: a variable's
        // step is undone before the next, and each step rebuilds only the rows' members it
        // moves (the others keep their boxes), put back after
        let mut dp = design.clone();
        sp.copy_members_from(solids, &members);
        let mut stepped: Vec<usize> = Vec::with_capacity(members.len());
        for i in 0..fields.len() {
            stepped.clear();
            stepped.extend(members.iter().copied().filter(|&m| movers[i][m]));
            if stepped.is_empty() {
                continue; // moves none of the rows' members: no slope
            }
            let h = 1e-7;
            let v0 = dp.field(fields[i]);
            dp.set_field(fields[i], x[i] + h);
            sp.set_members_of(&dp, &stepped);
            dp.set_field(fields[i], v0);
            // a variable moves only some members (and the links with their joints): rows of
            // pairs it leaves alone have no slope in it
            let mut moved = [false; 23];
            for &m in &stepped {
                moved[m] = sp.home()[m] != solids.home()[m] || sp.joint_moved(solids, m);
            }
            for (&n, (c, g, a0, b0)) in originals.iter().zip(&contacts) {
                let r = &crit[live[n].0];
                let (ma, mb) = (moved[r.pair.0], moved[r.pair.1]);
                if ma || mb {
                    let (ra, rb) = &r.turns;
                    let a = if ma {
                        sp.member_turned(r.pair.0, ra, rb)
                    } else {
                        *a0
                    };
                    let b = if mb {
                        sp.member_turned(r.pair.1, ra, rb)
                    } else {
                        *b0
                    };
                    grads[n][i] = (c.gap(&a, &b) - g) / h;
                }
            }
            sp.copy_members_from(solids, &stepped);
        }
        // the images' slopes are their originals'
        for n in 0..live.len() {
            if let Some(o) = crit[live[n].0].image_of {
                let m = live
                    .iter()
                    .position(|&(k, _)| k == o)
                    .expect("an image's original is live: the same value");
                grads[n] = grads[m].clone();
            }
        }
        live.into_iter()
            .zip(grads)
            .map(|((_, value), gradient)| ExplicitRow { value, gradient })
            .collect()
    }
}

/// The members (and, for a link, its joint point) that design variable `field` can move: those
/// whose home box changes when the variable does, at Table 1 and at a design with every
/// variable 1.25 times larger. The boxes are affine in the variables (docs/model.md Sect. 2,
/// 7), so a member that moves at all moves at either design; the union guards against a
/// coincidence at one of them.
fn moved_by(field: Field) -> [bool; 23] {
    let mut out = [false; 23];
    let mut big = Design::default();
    for k in crate::mechanism::VARIABLES {
        let v = big.get(k).expect("a variable");
        big.set(k, 1.25 * v).expect("a variable");
    }
    for d in [Design::default(), big] {
        let mut dp = d.clone();
        dp.set_field(field, d.field(field) * (1.0 + 1e-3) + 1e-6);
        let (s, sp) = (Solids::new(&d), Solids::new(&dp));
        for (m, o) in out.iter_mut().enumerate() {
            *o |= sp.home()[m] != s.home()[m] || sp.joint_moved(&s, m);
        }
    }
    out
}

impl KedProblem {
    /// The study's optimisation problem (panics only if called on a study without
    /// `[optimise]`, which validation rules out for optimise/pareto/solvers studies).
    pub fn from_study(study: &Study) -> Self {
        let o = study
            .file
            .optimise
            .as_ref()
            .expect("validated: [optimise] present");
        let vars = study.free_variables();
        let keys: Vec<&'static str> = vars.iter().map(|v| v.0).collect();
        let aggregate = match o.objective {
            Objective::Min => Aggregate::Min,
            Objective::Mean => Aggregate::Mean,
            Objective::Quantile => Aggregate::Quantile(o.quantile.unwrap_or(0.1)),
        };
        let linear = o
            .linear
            .iter()
            .map(|l| LinearConstraint {
                name: l.name.clone(),
                a: keys
                    .iter()
                    .map(|k| l.terms.get(*k).copied().unwrap_or(0.0))
                    .collect(),
                // Terms on fixed variables are constants: move them to the right-hand side.
                b: l.upper
                    - l.terms
                        .iter()
                        .filter(|(k, _)| !keys.contains(&k.as_str()))
                        .map(|(k, a)| a * study.design().get(k).unwrap_or(0.0))
                        .sum::<f64>(),
            })
            .collect();
        let fields = (
            keys.clone(),
            keys.iter()
                .map(|k| Field::of(k).expect("a study's free variables are design keys"))
                .collect(),
        );
        KedProblem {
            base: study.design().clone(),
            lower: vars.iter().map(|v| v.1.lower).collect(),
            upper: vars.iter().map(|v| v.1.upper).collect(),
            start: vars.iter().map(|v| v.1.start.unwrap()).collect(),
            keys,
            mass_max: o.mass_max_kg,
            poses: study.samples.iter().map(|s| s.pose).collect(),
            model: study.model(),
            aggregate,
            linear,
            min_slenderness: o.min_slenderness,
            executor: Executor::plain(),
            clearance: Arc::new(ClearanceConstraint::new(
                o.min_clearance_m,
                ClearanceSearch::new(&study.workspace),
            )),
            floors: Floors {
                f1_min_hz: o.f1_min_hz,
                stiffness_min_n_per_um: o.stiffness_min_n_per_um,
                load: study.tool_load(),
            },
            maximise: o.maximise,
            fields,
        }
    }

    /// f1 and f2 at every pose, and the least lateral stiffness at the tool at every pose when
    /// the objective or a floor needs it (empty otherwise) [N/um].
    pub fn analyse(&self, d: &Design) -> Result<(Vec<Vec<f64>>, Vec<f64>), AnalysisError> {
        // f1 and f2: where the two lowest modes of a pose cross, f1 has a kink that the
        // solver models through the pair (docs/optimiser.md); f2 costs about 3 % more.
        if self.floors.stiffness_min_n_per_um.is_some()
            || self.maximise == crate::study::Maximise::Stiffness
        {
            crate::analysis::workspace_frequencies_and_stiffness_on(
                &self.executor,
                d,
                &self.poses,
                self.model,
                2,
                &self.floors.load,
            )
        } else {
            workspace_frequencies_on(&self.executor, d, &self.poses, self.model, 2)
                .map(|f| (f, vec![]))
        }
    }

    /// The evaluation's outcome of an analysis ([`KedProblem::analyse`]): the per-pose value
    /// `maximise` names (with f2 beside f1 for the crossings), the floors' values.
    pub fn outcome(&self, f: &[Vec<f64>], k: &[f64]) -> EvalOutcome {
        let f1: Vec<f64> = f.iter().map(|v| v[0]).collect();
        let constraints = self.floors.values(&f1, k);
        match self.maximise {
            crate::study::Maximise::F1 => EvalOutcome::Ok {
                constraints,
                second: f.iter().map(|v| v[1]).collect(),
                per_pose: f1,
            },
            // the least lateral stiffness is the lesser of two eigenvalues too, but its
            // crossings are not modelled (no second value)
            crate::study::Maximise::Stiffness => EvalOutcome::Ok {
                constraints,
                second: vec![],
                per_pose: k.to_vec(),
            },
        }
    }

    /// The black-box constraint values of a record of a run with `poses` poses.
    pub fn constraint_count(&self, poses: usize) -> usize {
        self.floors.per_pose() * poses
    }

    /// The problem with a clearance constraint that has learnt nothing yet
    /// ([`ClearanceConstraint::fresh`]).
    pub fn with_fresh_rows(&self) -> Self {
        let mut p = self.clone();
        p.clearance = Arc::new(self.clearance.fresh());
        p
    }

    /// The least clearance of the design at `x` over the continuous workspace, with its pair
    /// and pose (`None`: the geometry is impossible).
    pub fn least_clearance(&self, x: &[f64]) -> Option<PairMinimum> {
        let d = self.design(x);
        d.check_geometry().ok()?;
        least(&self.clearance.minima(x, &d))
    }

    /// The problem with its designs run by `executor`.
    pub fn with_executor(mut self, executor: Executor) -> Self {
        self.executor = executor;
        self
    }

    /// The full design of a variable vector.
    pub fn design(&self, x: &[f64]) -> Design {
        let mut d = self.base.clone();
        for (f, v) in self.key_fields().iter().zip(x) {
            d.set_field(*f, *v);
        }
        d
    }

    /// The fields `keys` name, in their order.
    pub fn key_fields(&self) -> std::borrow::Cow<'_, [Field]> {
        let (keys, fields) = &self.fields;
        let same = keys.len() == self.keys.len()
            && keys
                .iter()
                .zip(&self.keys)
                .all(|(k, key)| std::ptr::eq(*k, *key));
        if same {
            std::borrow::Cow::Borrowed(fields)
        } else {
            std::borrow::Cow::Owned(
                self.keys
                    .iter()
                    .map(|k| Field::of(k).expect("known key"))
                    .collect(),
            )
        }
    }

    /// The design at `x` where its geometry is possible (`Design::check_geometry`).
    fn possible_design(&self, x: &[f64]) -> Option<Design> {
        let d = self.design(x);
        d.check_geometry().is_ok().then_some(d)
    }

    /// All linear constraints hold at `x` (to the evaluator's tolerance): the study's
    /// `[[optimise.linear]]` rows and the slenderness rules ([`Problem::linear_constraints`]).
    pub fn linear_ok(&self, x: &[f64]) -> bool {
        self.linear_constraints().iter().all(|c| {
            c.a.iter().zip(x).map(|(a, v)| a * v).sum::<f64>()
                <= c.b + crate::optim::evaluator::LINEAR_TOL * (1.0 + c.b.abs())
        })
    }

    /// The slenderness rules of `min_slenderness = s` as `(name, terms, upper)` in the form of
    /// [`Design::geometry_rules`]: for each group and each section side, `span / side >= s`,
    /// i.e. `side - key / s <= c / s` with the span `c + key` affine in its length variable
    /// ([`Design::span_terms`]). Only the rules with a free variable in them: a member the
    /// optimiser cannot change is listed and warned about by the report, not constrained.
    /// Rules `sum a_k v_k <= upper` over design keys as rows in the free variables, the
    /// fixed keys' terms moved to the right-hand side.
    fn as_rows(&self, rules: Vec<Rule>) -> Vec<LinearConstraint> {
        rules
            .into_iter()
            .map(|(name, terms, upper)| LinearConstraint {
                name,
                a: self
                    .keys
                    .iter()
                    .map(|k| terms.iter().find(|t| t.0 == *k).map_or(0.0, |t| t.1))
                    .collect(),
                b: upper
                    - terms
                        .iter()
                        .filter(|(k, _)| !self.keys.contains(k))
                        .map(|(k, a)| a * self.base.get(k).unwrap_or(0.0))
                        .sum::<f64>(),
            })
            .collect()
    }

    pub fn slenderness_rules(&self) -> Vec<Rule> {
        let Some(s) = self.min_slenderness else {
            return Vec::new();
        };
        let mut out = Vec::new();
        for (i, g) in crate::mechanism::GROUPS.iter().enumerate() {
            let (c, key) = self.base.span_terms(g).expect("known group");
            for (side, k) in [
                ("w", crate::mechanism::VARIABLES[3 + 2 * i]),
                ("h", crate::mechanism::VARIABLES[4 + 2 * i]),
            ] {
                let mut terms = vec![(k, 1.0)];
                if let Some(lk) = key {
                    terms.push((lk, -1.0 / s));
                }
                if terms.iter().any(|(t, _)| self.keys.contains(t)) {
                    out.push((format!("{g} span / {side} >= {s}"), terms, c / s));
                }
            }
        }
        out
    }

    /// Lightest design the bounds allow (mass increases with every variable).
    pub fn min_mass(&self) -> f64 {
        self.design(&self.lower).mass()
    }
}

impl Problem for KedProblem {
    fn names(&self) -> Vec<String> {
        self.keys.iter().map(|s| s.to_string()).collect()
    }
    fn lower(&self) -> Vec<f64> {
        self.lower.clone()
    }
    fn upper(&self) -> Vec<f64> {
        self.upper.clone()
    }
    fn start(&self) -> Vec<f64> {
        self.start.clone()
    }
    fn mass(&self, x: &[f64]) -> f64 {
        self.design(x).mass()
    }
    fn mass_gradient(&self, x: &[f64]) -> Vec<f64> {
        self.design(x)
            .mass_gradient(&self.keys)
            .expect("known keys")
    }
    fn mass_hessian(&self, x: &[f64]) -> Vec<f64> {
        self.design(x).mass_hessian(&self.keys).expect("known keys")
    }
    fn mass_max(&self) -> f64 {
        self.mass_max
    }
    /// The study's `[[optimise.linear]]` rows and the slenderness rules: design rules that a
    /// probe may break (a stubby member can be analysed; it is only not wanted), unlike
    /// the geometry rules, which say where the model does not exist.
    fn linear_constraints(&self) -> Vec<LinearConstraint> {
        let mut out = self.linear.clone();
        out.extend(self.as_rows(self.slenderness_rules()));
        out
    }
    /// The geometry rules that involve a free variable, with the fixed ones moved to the
    /// right-hand side.
    fn geometric_constraints(&self) -> Vec<LinearConstraint> {
        self.as_rows(
            self.base
                .geometry_rules()
                .into_iter()
                .map(|(name, terms, upper)| (name.to_string(), terms, upper))
                .filter(|(_, terms, _)| terms.iter().any(|(k, _)| self.keys.contains(k)))
                .collect(),
        )
    }
    fn geometry_ok(&self, x: &[f64]) -> Result<(), String> {
        self.design(x).check_geometry().map_err(|e| e.to_string())
    }
    fn explicit_rows(&self, x: &[f64]) -> Vec<ExplicitRow> {
        let _t = self.clearance.spending(1);
        self.clearance
            .rows(x, || self.possible_design(x), &self.key_fields(), true)
    }
    fn explicit_values(&self, x: &[f64]) -> Vec<f64> {
        let _t = self.clearance.spending(1);
        self.clearance
            .rows(x, || self.possible_design(x), &self.key_fields(), false)
            .into_iter()
            .map(|r| r.value)
            .collect()
    }
    fn explicit_violation(&self, x: &[f64], tol: f64) -> Option<f64> {
        let _t = self.clearance.spending(1);
        self.clearance
            .first_violation(x, || self.possible_design(x), tol)
    }
    fn explicit_check(&self, x: &[f64]) -> Result<(), String> {
        let _t = self.clearance.spending(0);
        self.clearance.check_with(x, || self.possible_design(x))
    }
    fn learn(&self, x: &[f64]) {
        let _t = self.clearance.spending(0);
        self.clearance.learn(x, || self.possible_design(x));
    }
    fn evaluate(&self, x: &[f64]) -> EvalOutcome {
        match self.analyse(&self.design(x)) {
            Ok((f, k)) => self.outcome(&f, &k),
            Err(e) => EvalOutcome::Failed {
                reason: e.to_string(),
            },
        }
    }
    fn aggregate(&self) -> Aggregate {
        self.aggregate
    }
    fn constraint_name(&self, k: usize) -> String {
        self.floors.name(k, &self.poses)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A library user's problem runs its designs on the plain executor (no spinning threads
    /// after a design, no pinned workers); the CLI's choice is explicit.
    #[test]
    fn the_library_problem_does_not_spin() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("studies/ci.toml");
        let p = KedProblem::from_study(&Study::load(&path).unwrap());
        assert!(!p.executor.spins());
        assert!(p.with_executor(Executor::tuned()).executor.spins());
    }

    /// The optimise study's problem (the tests' designs are its start moved to bounds).
    fn optimise_problem() -> KedProblem {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("studies/optimise.toml");
        KedProblem::from_study(&Study::load(&path).unwrap())
    }

    /// The study's start with variable `name` at its upper bound.
    fn at_upper(p: &KedProblem, name: &str) -> Vec<f64> {
        let mut x = p.start();
        let k = p.keys.iter().position(|n| *n == name).unwrap();
        x[k] = p.upper()[k];
        x
    }

    /// The feasibility test's memo answers for the rows learnt so far: after more rows are
    /// learnt, a point is tested against them, not answered from before (and the answer is
    /// the first row below the tolerance, as the rows' values give it).
    #[test]
    fn the_violation_memo_follows_the_learnt_rows() {
        let p = optimise_problem();
        // A's base at its deepest runs into B's long sides (by 4 mm); the crossbar at its
        // deepest into B's short sides (by 1 mm), with A's base clear
        let (base, cross) = (at_upper(&p, "a_base.h"), at_upper(&p, "a_cross.h"));
        assert!(
            p.explicit_check(&base).is_err(),
            "the test design must collide"
        );
        // (the exact test learns the refused design's rows: the base's)
        assert_eq!(
            p.explicit_violation(&cross, 1e-9),
            None,
            "the base's rows hold"
        );
        assert!(
            p.explicit_check(&cross).is_err(),
            "the test design must collide"
        );
        let v = p
            .explicit_violation(&cross, 1e-9)
            .expect("a learnt row is broken");
        let first = p.explicit_values(&cross).into_iter().find(|v| *v < -1e-9);
        assert_eq!(Some(v), first);
        assert_eq!(p.explicit_violation(&cross, 1e-9), Some(v), "asked again");
    }

    /// One scan of the rows at a point serves every tolerance (`first_violation` goes on
    /// from where an earlier call at that point stopped): asked at tolerances that take in
    /// more and more of the broken rows, in an order that makes it go on and come back, each
    /// answer is the first row below -tol as the rows' own values give them.
    #[test]
    fn the_violation_scan_answers_every_tolerance() {
        let p = optimise_problem();
        // the crossbar's rows learnt first (broken by about 1 mm), then the base's (4 mm);
        // with both at their deepest, a later row is broken by more than the first
        let (base, cross) = (at_upper(&p, "a_base.h"), at_upper(&p, "a_cross.h"));
        assert!(p.explicit_check(&cross).is_err() && p.explicit_check(&base).is_err());
        let mut both = base.clone();
        let k = p.keys.iter().position(|n| *n == "a_cross.h").unwrap();
        both[k] = cross[k];
        let values = p.explicit_values(&both);
        let first = |tol: f64| values.iter().copied().find(|v| !(*v >= -tol));
        let broken: Vec<f64> = values.iter().copied().filter(|v| *v < 0.0).collect();
        let v0 = first(0.0).expect("a broken row");
        assert!(
            broken.iter().any(|v| *v < v0),
            "the test needs a later row broken by more than the first: {broken:?}"
        );
        // 0 (the first broken row), just past it (the scan goes on), past every row (none),
        // then back to 0 and in between (answered from the scan)
        let deepest = broken.iter().copied().fold(0.0f64, f64::min);
        for tol in [0.0, -v0 + 1e-9, -deepest + 1e-9] {
            assert_eq!(p.explicit_violation(&both, tol), first(tol), "tol {tol}");
        }
        // the whole scan is now known: any tolerance is answered without computing a row
        let before = p.clearance.cost().row_calls;
        for tol in [0.0, 0.5 * (-v0 - deepest), 1.0] {
            assert_eq!(p.explicit_violation(&both, tol), first(tol), "tol {tol}");
        }
        assert_eq!(
            p.clearance.cost().row_calls,
            before,
            "answered from the scan"
        );
    }

    /// The rows of a colliding design (A's base at its deepest into B's long sides), learnt
    /// by the exact test: a few are mirror images, and each image's copied value and slopes
    /// equal its own (computed as an original) to rounding (self-consistency: the mechanism's
    /// mirror symmetry). Then the slopes against central differences of the rows' own values
    /// (step 1e-6 of each variable's range; where both one-sided differences agree, no change
    /// of the closest features within the step), at that design and at the study's start.
    #[test]
    fn clearance_rows_images_and_slopes() {
        let p = optimise_problem();
        let x = at_upper(&p, "a_base.h");
        assert!(
            p.explicit_check(&x).is_err(),
            "the test design must collide"
        );
        let images = p
            .clearance
            .critical
            .lock()
            .unwrap()
            .iter()
            .filter(|r| r.image_of.is_some())
            .count();
        assert!(images > 0, "the learnt rows include mirror images");
        let own = p.clearance.without_images();
        let rows = |c: &ClearanceConstraint, x: &[f64]| {
            c.rows(x, || Some(p.design(x)), &p.key_fields(), true)
        };
        let mut compared = 0;
        for x in [x.clone(), p.start()] {
            let (a, b) = (rows(&p.clearance, &x), rows(&own, &x));
            assert_eq!(a.len(), b.len());
            for (ra, rb) in a.iter().zip(&b) {
                assert!(
                    (ra.value - rb.value).abs() < 1e-12,
                    "{} vs {}",
                    ra.value,
                    rb.value
                );
                for (ga, gb) in ra.gradient.iter().zip(&rb.gradient) {
                    assert!((ga - gb).abs() < 1e-6 * (1.0 + gb.abs()), "{ga} vs {gb}");
                }
            }
            for i in 0..x.len() {
                let h = 1e-6 * (p.upper()[i] - p.lower()[i]);
                let at = |e: f64| {
                    let mut y = x.clone();
                    y[i] += e;
                    rows(&own, &y)
                };
                let (up, down) = (at(h), at(-h));
                if up.len() != a.len() || down.len() != a.len() {
                    continue; // a row crossed a band within the step
                }
                for n in 0..a.len() {
                    let (fwd, bwd) = (
                        (up[n].value - a[n].value) / h,
                        (a[n].value - down[n].value) / h,
                    );
                    if (fwd - bwd).abs() > 1e-4 * (1.0 + fwd.abs()) {
                        continue; // a kink within the step
                    }
                    let g = a[n].gradient[i];
                    assert!(
                        (g - 0.5 * (fwd + bwd)).abs() < 1e-5 * (1.0 + g.abs()),
                        "{}: {g} vs {fwd} / {bwd}",
                        p.keys[i]
                    );
                    compared += 1;
                }
            }
        }
        assert!(compared > 40, "{compared} slopes compared");
    }

    /// Self-consistency: the rows (values and slopes) of a constraint whose workspace
    /// ([`RowScratch`]) is kept from call to call, along a walk of near points as a trust
    /// region takes them, equal bit for bit those of a constraint whose workspace is new at
    /// each point (the kept one holds the members of the points before).
    #[test]
    fn rows_with_a_kept_workspace_equal_rows_computed_afresh() {
        use rand::{Rng, SeedableRng};
        let p = optimise_problem();
        for name in ["a_base.h", "a_cross.h", "r2", "a_post.w"] {
            let _ = p.explicit_check(&at_upper(&p, name));
        }
        let afresh = p.with_fresh_rows();
        let crit = Arc::clone(&p.clearance.critical.lock().unwrap());
        assert!(crit.len() >= 4, "{} rows learnt", crit.len());
        let fields = p.key_fields().into_owned();
        let (lo, hi) = (p.lower(), p.upper());
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let mut x = at_upper(&p, "a_base.h");
        let mut live = 0;
        for step in 0..100 {
            for (i, v) in x.iter_mut().enumerate() {
                let w = 0.01 * (hi[i] - lo[i]);
                *v = (*v + rng.random_range(-w..w)).clamp(lo[i], hi[i]);
            }
            let Some(d) = p.possible_design(&x) else {
                continue;
            };
            for gradients in [true, false] {
                let (keep, fresh) = (&p.clearance, &afresh.clearance);
                *fresh.row_scratch.lock().unwrap() = None;
                let a = keep.rows_inner(Arc::clone(&crit), &x, &d, &fields, gradients);
                let b = fresh.rows_inner(Arc::clone(&crit), &x, &d, &fields, gradients);
                assert_eq!(a.len(), b.len(), "step {step}");
                live += a.len();
                for (ra, rb) in a.iter().zip(&b) {
                    assert_eq!(ra.value.to_bits(), rb.value.to_bits(), "step {step}");
                    assert_eq!(ra.gradient.len(), rb.gradient.len());
                    for (ga, gb) in ra.gradient.iter().zip(&rb.gradient) {
                        assert_eq!(ga.to_bits(), gb.to_bits(), "step {step}");
                    }
                }
            }
        }
        assert!(
            live > 100,
            "{live} live rows compared: the walk stays near activity"
        );
    }
}
