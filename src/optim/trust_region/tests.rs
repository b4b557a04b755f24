//! The trust-region solver on problems with known optima (closed forms in each test).

use std::sync::atomic::{AtomicUsize, Ordering};

use super::*;
use crate::optim::problem::{EvalOutcome, Problem};
use crate::optim::test_problems::TestProblem;

fn tight() -> TrSettings {
    TrSettings {
        rho_end: 1e-7,
        stall_iterations: 200,
        ..TrSettings::default()
    }
}

fn err_inf(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .fold(0.0f64, |acc, (x, y)| acc.max((x - y).abs()))
}

/// Evaluations until the best feasible objective is within `tol` (absolute) of `f`.
fn evals_to(h: &[Record], f: f64, tol: f64) -> Option<usize> {
    let mut n = 0;
    for r in h {
        if r.was_evaluated() {
            n += 1;
        }
        if r.feasible && r.objective.unwrap() >= f - tol {
            return Some(n);
        }
    }
    None
}

/// max -sum w_i (x_i - a_i)^2 s.t. sum x_i^2 <= m: the KKT point x_i = w_i a_i / (w_i +
/// lambda) of the test problem's constructor, with the mass constraint active.
#[test]
fn finds_constrained_optimum_with_active_nonlinear_mass() {
    let (p, xstar) = TestProblem::constrained(4);
    let mut ev = Evaluator::new(&p).with_budget(2000);
    let out = TrustRegion::new(tight()).run(&mut ev, 1);
    let best = out.best.clone().unwrap();
    assert!(
        err_inf(&best.x, &xstar) < 1e-5,
        "x {:?} vs {:?}",
        best.x,
        xstar
    );
    assert!(best.mass <= p.m_max * (1.0 + 1e-12));
    assert!((best.mass - p.m_max).abs() < 1e-6 * p.m_max);
    assert_eq!(ev.best_feasible().unwrap().id, best.id);
    // two-sided geometry: some interpolation points lay beyond the cap, were evaluated,
    // counted and marked, and none of them is the best
    let probes: Vec<&Record> = ev
        .history()
        .iter()
        .filter(|r| r.violation.is_some())
        .collect();
    assert!(!probes.is_empty());
    assert!(probes
        .iter()
        .all(|r| !r.feasible && r.was_evaluated() && r.objective.is_some() && r.mass > p.m_max));
}

/// Two poses equal at the optimum of max min (closed form in `TestProblem::maxmin2`).
#[test]
fn finds_max_min_optimum_where_two_poses_are_equal() {
    let (p, xstar) = TestProblem::maxmin2();
    let mut ev = Evaluator::new(&p).with_budget(2000);
    let out = TrustRegion::new(tight()).run(&mut ev, 1);
    let best = out.best.clone().unwrap();
    // F* = 10 - |x* - a1|^2, both poses equal there (closed form of the constructor).
    let a1 = [0.3, 0.4, 0.5];
    let fstar = 10.0 - (0..3).map(|i| (xstar[i] - a1[i]).powi(2)).sum::<f64>();
    let f = best.objective.unwrap();
    assert!(
        f <= fstar + 1e-12 && fstar - f < 1e-9,
        "F {f} vs {fstar}: {}",
        out.message
    );
    // Along the ridge f1 = f2 the objective is smooth (quadratic), so an objective
    // error of 1e-9 allows x errors of order sqrt(1e-9) ~ 3e-5: x is checked to 1e-4.
    assert!(
        err_inf(&best.x, &xstar) < 1e-4,
        "x {:?} vs {:?}",
        best.x,
        xstar
    );
    assert!((best.per_pose[0] - best.per_pose[1]).abs() < 1e-5);
}

#[test]
fn infeasible_start_is_moved_into_the_feasible_set() {
    let (mut p, xstar) = TestProblem::constrained(3);
    p.start = vec![1.9; 3];
    let mut ev = Evaluator::new(&p).with_budget(2000);
    let out = TrustRegion::new(tight()).run(&mut ev, 1);
    let best = out.best.unwrap();
    assert!(err_inf(&best.x, &xstar) < 1e-5, "{:?}", best.x);
    // only probes may break the cap
    assert!(ev
        .history()
        .iter()
        .filter(|r| r.violation.is_none())
        .all(|r| r.mass <= p.m_max * (1.0 + 1e-12)));
}

#[test]
fn latin_hypercube_phase_runs_several_local_runs() {
    let (p, xstar) = TestProblem::maxmin2();
    let mut ev = Evaluator::new(&p).with_budget(3000);
    let s = TrSettings {
        global: GlobalPhase::Lhs,
        samples: 20,
        starts: 2,
        ..tight()
    };
    let out = TrustRegion::new(s).run(&mut ev, 5);
    let best = out.best.unwrap();
    assert!(err_inf(&best.x, &xstar) < 1e-5, "{:?}", best.x);
    // the 20 samples and the start were one batch
    assert!(ev.history().len() > 21);
}

/// A restart after convergence costs evaluations only while they pay: on a problem with a
/// single optimum the restart from the optimum and the one from elsewhere find nothing
/// better and the phase stops.
#[test]
fn restarts_stop_when_they_do_not_pay() {
    let (p, _) = TestProblem::maxmin2();
    let mut none = Evaluator::new(&p).with_budget(3000);
    let o_none = TrustRegion::new(TrSettings {
        global: GlobalPhase::None,
        ..tight()
    })
    .run(&mut none, 1);
    let mut restart = Evaluator::new(&p).with_budget(3000);
    let events = std::sync::Arc::new(std::sync::Mutex::new(Vec::<String>::new()));
    let sink = events.clone();
    restart.set_event_sink(Some(Box::new(move |m: &str| {
        sink.lock().unwrap().push(m.to_string())
    })));
    let o_restart = TrustRegion::new(tight()).run(&mut restart, 1);
    // one restart from the optimum, which gains nothing; then one from the best evaluated
    // point away from it (another basin, if there were one), which gains nothing either; then
    // the phase stops, although the settings allow three and the budget many more
    let events = events.lock().unwrap().clone();
    let restarts: Vec<&String> = events.iter().filter(|m| m.contains("restart")).collect();
    assert_eq!(restarts.len(), 2, "{events:?}");
    assert!(!restarts[0].contains("another basin"), "{restarts:?}");
    assert!(restarts[1].contains("another basin"), "{restarts:?}");
    assert_eq!(o_none.status, Status::Converged);
    assert_eq!(o_restart.status, Status::Converged);
    assert!(o_restart.evaluations > o_none.evaluations);
    assert!(o_restart.evaluations < 3000);
    // the restart's initial set reuses evaluated points near the optimum, and it ends
    let fb = o_none.best.unwrap().objective.unwrap();
    assert!(o_restart.best.unwrap().objective.unwrap() >= fb - 1e-12);
}

/// A pose whose lower value is the minimum of two crossing branches, seen only as sorted
/// pairs (f1, f2): a = 3 - |x|^2 and b = 1 + g'x, g = (2, 1, -1, 0.5). max min(a, b) lies on
/// the crossing: x = s g with 3 - s^2 |g|^2 = 1 + s |g|^2 (the stationarity of the two
/// active branches), |g|^2 = 6.25, s = (-6.25 + sqrt(6.25^2 + 8 * 6.25)) / 12.5,
/// F* = 1 + 6.25 s.
struct Crossing {
    calls: AtomicUsize,
    pairs: bool,
}

impl Crossing {
    const G: [f64; 4] = [2.0, 1.0, -1.0, 0.5];

    fn optimum() -> f64 {
        let gg = 6.25f64;
        let s = (-gg + (gg * gg + 8.0 * gg).sqrt()) / (2.0 * gg);
        1.0 + gg * s
    }
}

impl Problem for Crossing {
    fn names(&self) -> Vec<String> {
        (0..4).map(|i| format!("x{i}")).collect()
    }
    fn lower(&self) -> Vec<f64> {
        vec![-2.0; 4]
    }
    fn upper(&self) -> Vec<f64> {
        vec![2.0; 4]
    }
    fn start(&self) -> Vec<f64> {
        vec![-0.5, 0.2, 0.3, -0.1]
    }
    fn mass(&self, _x: &[f64]) -> f64 {
        0.0
    }
    fn mass_gradient(&self, x: &[f64]) -> Vec<f64> {
        vec![0.0; x.len()]
    }
    fn mass_max(&self) -> f64 {
        1.0
    }
    fn evaluate(&self, x: &[f64]) -> EvalOutcome {
        self.calls.fetch_add(1, Ordering::SeqCst);
        let a = 3.0 - x.iter().map(|v| v * v).sum::<f64>();
        let b = 1.0 + Self::G.iter().zip(x).map(|(g, v)| g * v).sum::<f64>();
        EvalOutcome::Ok {
            per_pose: vec![a.min(b)],
            second: if self.pairs { vec![a.max(b)] } else { vec![] },
            constraints: vec![],
        }
    }
}

#[test]
fn crossing_pairs_climb_a_mode_crossing_faster_than_the_lower_value_alone() {
    let f_star = Crossing::optimum();
    let run = |pairs: bool| {
        let p = Crossing {
            calls: AtomicUsize::new(0),
            pairs,
        };
        let mut ev = Evaluator::new(&p).with_budget(500);
        let out = TrustRegion::new(TrSettings {
            rho_end: 1e-8,
            global: GlobalPhase::None,
            ..TrSettings::default()
        })
        .run(&mut ev, 1);
        println!(
            "pairs {pairs}: {:?} {} after {}",
            out.status, out.message, out.evaluations
        );
        let best = out.best.unwrap().objective.unwrap();
        (best, evals_to(ev.history(), f_star, 1e-6))
    };
    let (f_pairs, n_pairs) = run(true);
    let (f_plain, n_plain) = run(false);
    println!("F* {f_star}: pairs {f_pairs} after {n_pairs:?}, plain {f_plain} after {n_plain:?}");
    assert!((f_pairs - f_star).abs() < 1e-6, "{f_pairs} vs {f_star}");
    let n_pairs = n_pairs.unwrap();
    assert!(n_pairs <= 100, "{n_pairs}");
    assert!(n_plain.is_none_or(|n| n > n_pairs));
}
