//! The yardstick for the trust-region solver: the production default
//! `TrustRegion::default()` on the public test problems of `kedopt::optim::problems`, each
//! with a budget of `100 (n + 1)` evaluations, must bring the best feasible objective F
//! within a relative gap `(F* - F) / max(1, |F*|) <= 1e-4` of the published optimum
//! F* = -f*.
//!
//! Sources of every F* (and of the formulas): the doc comment of each problem in
//! `src/optim/problems/` — L. Lukšan and J. Vlček, Technical report V-798, ICS AS CR, 2000,
//! checked against the authors' own code and independent implementations; HS22 from Hock
//! and Schittkowski (1981).
//!
//! The tolerance (`problems::TOLERANCE`): 1e-4 relative reproduces f* to about four
//! significant digits (the report prints eight); it is the middle level of the optimiser's
//! own evaluations-to-tolerance table (1e-4 / 1e-6 / 1e-8), and for most of these problems
//! stricter than Moré and Wild's tau = 1e-3 criterion relative to the initial gap (SIAM J.
//! Optim. 20(1), 2009), whose budget unit of n + 1 evaluations the 100 (n + 1) follows.
//!
//! Measured (the run with `-- --nocapture` prints each problem's evaluations, final gap and
//! evaluations to the tolerance): the previous solver (`tr-diagonal`, diagonal models)
//! fails Wong 2 (relative gap 8.2e-2; it stopped "Converged" after 72 of 1100 evaluations)
//! and passes Polak 6 with little margin (9.96e-5); the present solver ends every problem
//! within 1.6e-5, all but Polak 2 (whose x1 enters only through 1e-8 x1^2) within 1e-7.

use kedopt::optim::problems::{self, hock_schittkowski::Hs22, luksan_vlcek, Benchmark};
use kedopt::optim::trust_region::TrustRegion;
use kedopt::optim::{Evaluator, Record, Solver};

/// The evaluation count at which the best feasible objective first came within `tol` of
/// `f_star` (relative to max(1, |f_star|)); None if it never did.
fn evals_to(history: &[Record], f_star: f64, tol: f64) -> Option<usize> {
    let mut n = 0;
    for r in history {
        if r.was_evaluated() {
            n += 1;
        }
        if r.feasible && r.objective.unwrap() >= f_star - tol * f_star.abs().max(1.0) {
            return Some(n);
        }
    }
    None
}

/// Run the production solver on `p` with the harness budget; assert the gap.
fn check(p: &dyn Benchmark) {
    let r = p.reference();
    let n = p.start().len();
    let budget = 100 * (n + 1);
    let mut ev = Evaluator::new(p.as_problem()).with_budget(budget);
    let out = TrustRegion::default().run(&mut ev, 1);
    let f_star = p.optimum();
    let tol = p.tolerance();
    let best = out.best.as_ref().map(|b| b.objective.unwrap());
    let gap = best.map(|f| (f_star - f) / f_star.abs().max(1.0));
    let hit = evals_to(ev.history(), f_star, tol);
    println!(
        "{:<13} n={n:<2} m={:<2} budget {budget:<5} used {:<5} status {:?}; F = {:?}, F* = {f_star}, \
         gap {:?}, evaluations to {tol:e}: {:?}",
        r.name,
        p.components(&p.start()).len(),
        out.evaluations,
        out.status,
        best,
        gap,
        hit
    );
    assert!(out.evaluations <= budget);
    let gap = gap.unwrap_or_else(|| panic!("{}: no feasible point", r.name));
    assert!(
        gap <= tol,
        "{}: relative gap {gap:.3e} > {tol:e} after {} of {budget} evaluations (F = {:?}, \
         F* = {f_star}, status {:?})",
        r.name,
        out.evaluations,
        best,
        out.status
    );
}

// One test per problem, named after it with its budget 100 (n + 1). Source: the problem's
// doc comment (report problem number given here); tolerance: problems::TOLERANCE = 1e-4.

/// CB2, report 3.3, f* = 1.9522245.
#[test]
fn luksan_vlcek_cb2_within_300_evaluations() {
    check(&luksan_vlcek::Cb2);
}

/// CB3, report 3.4, f* = 2.
#[test]
fn luksan_vlcek_cb3_within_300_evaluations() {
    check(&luksan_vlcek::Cb3);
}

/// DEM, report 3.5, f* = -3.
#[test]
fn luksan_vlcek_dem_within_300_evaluations() {
    check(&luksan_vlcek::Dem);
}

/// QL, report 3.6, f* = 7.2.
#[test]
fn luksan_vlcek_ql_within_300_evaluations() {
    check(&luksan_vlcek::Ql);
}

/// LQ, report 3.7, f* = -sqrt 2.
#[test]
fn luksan_vlcek_lq_within_300_evaluations() {
    check(&luksan_vlcek::Lq);
}

/// Mifflin 1, report 3.8, f* = -1.
#[test]
fn luksan_vlcek_mifflin1_within_300_evaluations() {
    check(&luksan_vlcek::Mifflin1);
}

/// Mifflin 2, report 3.9, f* = -1.
#[test]
fn luksan_vlcek_mifflin2_within_300_evaluations() {
    check(&luksan_vlcek::Mifflin2);
}

/// Rosen-Suzuki, report 2.5 / 3.11, f* = -44.
#[test]
fn luksan_vlcek_rosen_suzuki_within_500_evaluations() {
    check(&luksan_vlcek::RosenSuzuki);
}

/// Shor, report 3.12, f* = 22.600162.
#[test]
fn luksan_vlcek_shor_within_600_evaluations() {
    check(&luksan_vlcek::Shor);
}

/// Maxquad, report 3.16, f* = -0.8414083.
#[test]
fn luksan_vlcek_maxquad_within_1100_evaluations() {
    check(&luksan_vlcek::Maxquad::new());
}

/// Polak 6, report 2.6, f* = -44.
#[test]
fn luksan_vlcek_polak6_within_500_evaluations() {
    check(&luksan_vlcek::Polak6);
}

/// Polak 2, report 2.22, f* = 54.598150.
#[test]
fn luksan_vlcek_polak2_within_1100_evaluations() {
    check(&luksan_vlcek::Polak2);
}

/// Wong 1 (HS100), report 2.19, f* = 680.63006.
#[test]
fn luksan_vlcek_wong1_within_800_evaluations() {
    check(&luksan_vlcek::Wong1);
}

/// Wong 2 (HS113), report 2.20, f* = 24.306209.
#[test]
fn luksan_vlcek_wong2_within_1100_evaluations() {
    check(&luksan_vlcek::Wong2);
}

/// HS22 with its nonlinear constraint as the mass (active at x*), Hock and Schittkowski
/// (1981) problem 22, f* = 1.
#[test]
fn hock_schittkowski_22_within_300_evaluations() {
    check(&Hs22);
}

/// The test names above carry 100 (n + 1) and every problem of the module has a test: a
/// problem added to `problems::all()` without one fails here.
#[test]
fn every_problem_has_a_test_with_its_budget() {
    let names: Vec<(String, usize)> = problems::all()
        .iter()
        .map(|p| (p.reference().name.to_string(), 100 * (p.start().len() + 1)))
        .collect();
    let expected = [
        ("CB2", 300),
        ("CB3", 300),
        ("DEM", 300),
        ("QL", 300),
        ("LQ", 300),
        ("Mifflin1", 300),
        ("Mifflin2", 300),
        ("Rosen-Suzuki", 500),
        ("Shor", 600),
        ("Maxquad", 1100),
        ("Polak6", 500),
        ("Polak2", 1100),
        ("Wong1", 800),
        ("Wong2", 1100),
        ("HS22", 300),
    ];
    let expected: Vec<(String, usize)> =
        expected.iter().map(|(n, b)| (n.to_string(), *b)).collect();
    assert_eq!(names, expected);
    // and each has its test in this file: deleting one fails here
    let source = include_str!("luksan_vlcek.rs");
    for (name, budget) in &expected {
        let f = if name == "HS22" {
            format!("fn hock_schittkowski_22_within_{budget}_evaluations()")
        } else {
            let snake = name.to_lowercase().replace('-', "_");
            format!("fn luksan_vlcek_{snake}_within_{budget}_evaluations()")
        };
        let at = source
            .find(&f)
            .unwrap_or_else(|| panic!("{name}: no `{f}` in this file"));
        // the test is one: `#[test]` right above, a `check` call right below
        let before = &source[..at];
        assert!(
            before.trim_end().ends_with("#[test]"),
            "{name}: `{f}` is not a test"
        );
        let body = &source[at..at + 200.min(source.len() - at)];
        assert!(body.contains("check(&"), "{name}: `{f}` does not check");
    }
}
