//! Issue 13, "the frequency a designer is promised must hold": the certified workspace
//! minimum against a dense grid, and the slenderness constraint kept by the optimiser.
//!
//! Independent references: the minimum of f1 over 65 x 65 grids of the same cone, by brute
//! force on the fast path (itself checked against the dense oracle in tests/fast_path.rs),
//! and the slenderness rule worked by hand from the Table 1 dimensions (MODEL.md:
//! h_a = 0.105 m, l_ab = 0.1675 m).
//!
//! Two 65 x 65 grids: the study's own kind (65 x 65 in (w_x, w_y), the disk's points) and a
//! polar one (65 radii from the centre to the rim, 65 azimuths). The Table 1 design's least
//! f1 lies on the rim between the Cartesian grid's few rim points (at theta1 = -29.74 deg,
//! theta2 = -4.79 deg, 80.870 Hz by the dense oracle, `kedopt modes`), 0.13 % below that
//! grid's least (80.976 Hz, the 9 x 9 grid's too): the certified minimum must lie at or below
//! the Cartesian grid's minimum and within 0.05 % of the polar grid's, which samples the rim.

mod common;
use common::polar_min_of;

use std::path::Path;

use kedopt::analysis::workspace_frequencies;
use kedopt::exec::Executor;
use kedopt::ked::KedProblem;
use kedopt::kinematics::{Pose, Workspace};
use kedopt::mechanism::ModelSpec;
use kedopt::optim::Problem;
use kedopt::run::certify::certify_minimum;
use kedopt::run::Context;
use kedopt::study::Study;

fn paper_study() -> Study {
    Study::load(Path::new(env!("CARGO_MANIFEST_DIR")).join("studies/paper.toml")).unwrap()
}

/// Least f1 over an n x n grid of the cone `tilt_max` (poses inside the disk).
fn grid_min(study: &Study, model: ModelSpec, tilt_max: f64, n: usize) -> f64 {
    let ws = Workspace::Cone { tilt_max, n };
    let poses: Vec<Pose> = ws.samples().unwrap().iter().map(|s| s.pose).collect();
    workspace_frequencies(study.design(), &poses, model, 1, true)
        .unwrap()
        .iter()
        .map(|f| f[0])
        .fold(f64::INFINITY, f64::min)
}

/// Least f1 over the polar grid: `n` radii `s i / (n - 1)` times `n` azimuths `2 pi j / n`.
fn polar_min(study: &Study, model: ModelSpec, tilt_max: f64, n: usize) -> f64 {
    polar_min_of(study.design(), model, tilt_max, n)
}

/// The Table 1 design, both beam theories: the certified minimum is never above the study
/// grid's nor the 65 x 65 Cartesian grid's, and lies within 0.05 % of the 65 x 65 polar
/// grid's minimum.
#[test]
fn certified_minimum_of_table1_matches_a_65_by_65_grid() {
    let study = paper_study();
    let Workspace::Cone { tilt_max, .. } = study.workspace else {
        panic!("the paper study samples the cone")
    };
    for model in [ModelSpec::euler_bernoulli(1), ModelSpec::timoshenko(1)] {
        let poses: Vec<Pose> = study.samples.iter().map(|s| s.pose).collect();
        let grid_f1: Vec<f64> = workspace_frequencies(study.design(), &poses, model, 1, false)
            .unwrap()
            .iter()
            .map(|f| f[0])
            .collect();
        let c = certify_minimum(
            study.design(),
            model,
            &study.workspace,
            &study.samples,
            &grid_f1,
            &Executor::plain(),
        )
        .unwrap();
        let grid = grid_f1.iter().copied().fold(f64::INFINITY, f64::min);
        assert_eq!(c.grid_hz, grid);
        assert!(c.certified_hz <= c.grid_hz, "{c:?}");
        assert!(c.gap_hz >= 0.0);
        assert!(c.pose.tilt_deg <= tilt_max.to_degrees() * (1.0 + 1e-9));
        let cartesian = grid_min(&study, model, tilt_max, 65);
        assert!(
            c.certified_hz <= cartesian,
            "{model:?}: certified {} Hz above the 65 x 65 grid's {cartesian} Hz",
            c.certified_hz
        );
        let polar = polar_min(&study, model, tilt_max, 65);
        let rel = (c.certified_hz - polar).abs() / polar;
        assert!(
            rel <= 5e-4,
            "{model:?}: certified {} Hz vs 65 x 65 polar grid {polar} Hz ({rel:e})",
            c.certified_hz
        );
        eprintln!(
            "{model:?}: grid {:.4} Hz, certified {:.4} Hz, 65x65 cartesian {cartesian:.4} Hz, polar {polar:.4} Hz",
            c.grid_hz, c.certified_hz
        );
        // The pose reported is where f1 takes that value.
        let p = Pose::new(
            c.pose.theta1_deg.to_radians(),
            c.pose.theta2_deg.to_radians(),
        );
        let f = workspace_frequencies(study.design(), &[p], model, 1, false).unwrap()[0][0];
        assert!(
            (f - c.certified_hz).abs() <= 1e-9 * f,
            "{f} vs {}",
            c.certified_hz
        );
    }
}

/// A box workspace: the certified minimum also holds against a denser box grid.
#[test]
fn certified_minimum_on_a_box_workspace() {
    let study = paper_study();
    let model = ModelSpec::euler_bernoulli(1);
    let (lo, hi) = (-25f64.to_radians(), 20f64.to_radians());
    let coarse = Workspace::Box {
        theta1: (lo, hi),
        theta2: (lo, hi),
        n1: 5,
        n2: 5,
    };
    let samples = coarse.samples().unwrap();
    let poses: Vec<Pose> = samples.iter().map(|s| s.pose).collect();
    let grid_f1: Vec<f64> = workspace_frequencies(study.design(), &poses, model, 1, false)
        .unwrap()
        .iter()
        .map(|f| f[0])
        .collect();
    let c = certify_minimum(
        study.design(),
        model,
        &coarse,
        &samples,
        &grid_f1,
        &Executor::plain(),
    )
    .unwrap();
    assert!(c.certified_hz <= c.grid_hz);
    let dense = Workspace::Box {
        theta1: (lo, hi),
        theta2: (lo, hi),
        n1: 41,
        n2: 41,
    };
    let dp: Vec<Pose> = dense.samples().unwrap().iter().map(|s| s.pose).collect();
    let dmin = workspace_frequencies(study.design(), &dp, model, 1, true)
        .unwrap()
        .iter()
        .map(|f| f[0])
        .fold(f64::INFINITY, f64::min);
    assert!(
        (c.certified_hz - dmin).abs() <= 5e-4 * dmin,
        "{} vs {dmin}",
        c.certified_hz
    );
}

/// Timoshenko home-pose frequencies of the Table 1 design against the independent frame code
/// tools/frame_check/frame_check.py (`--theory timoshenko --mesh 1` and `--mesh 4`, kappa 5/6,
/// printed to 4 decimals): the issue asks for 0.5 %; they agree to the printed rounding.
#[test]
fn timoshenko_home_frequencies_match_frame_check() {
    let study = paper_study();
    for (mesh, frame_check) in [
        (
            1,
            [85.3257, 108.0226, 115.4126, 122.4036, 127.3076, 246.2366],
        ),
        (
            4,
            [85.3256, 108.0222, 115.4123, 122.4035, 127.3072, 246.2038],
        ),
    ] {
        let f = kedopt::analysis::pose_frequencies_dense(
            study.design(),
            Pose::HOME,
            ModelSpec::timoshenko(mesh),
            6,
        )
        .unwrap();
        for (k, (a, b)) in f.iter().zip(frame_check).enumerate() {
            let rel = (a - b).abs() / b;
            assert!(rel < 5e-3, "mesh {mesh} mode {}: {a} vs {b}", k + 1);
            assert!(rel < 1e-5, "mesh {mesh} mode {}: {a} vs {b}", k + 1);
        }
    }
}

/// The held-out check of issue 13: the refined optimum of `studies/optimise.toml` (design
/// copied from reports/optimise/results.json when this test was written; no kedopt output is
/// the reference) against tools/frame_check/frame_check.py `--theory timoshenko --mesh 1`
/// with the same 17 values, printed to 4 decimals. The issue asks for 0.5 %; they agree to
/// the printed rounding.
#[test]
fn timoshenko_optimum_matches_frame_check() {
    const DESIGN: &[(&str, f64)] = &[
        ("a_arm.h", 0.05655295132638895),
        ("a_arm.w", 0.027999999992019922),
        ("a_base.h", 0.04201261669327877),
        ("a_base.w", 0.04489244820458099),
        ("a_cross.h", 0.041339784545034064),
        ("a_cross.w", 0.05707862904180623),
        ("a_post.h", 0.06739841822623253),
        ("a_post.w", 0.04526073715934515),
        ("b_long.h", 0.03576899940420841),
        ("b_long.w", 0.02510012783533788),
        ("b_short.h", 0.0426916212910471),
        ("b_short.w", 0.010990817247471661),
        ("l_ab", 0.11725),
        ("link.h", 0.05199999999090897),
        ("link.w", 0.010990284178655106),
        ("r1", 0.050821817589935474),
        ("r2", 0.043750000010114885),
    ];
    let frame_check = [197.8964, 210.5848, 235.4260, 255.6359, 356.2503, 377.8991];
    let mut d = paper_study().design().clone();
    for (k, v) in DESIGN {
        d.set(k, *v).unwrap();
    }
    let f = kedopt::analysis::pose_frequencies_dense(&d, Pose::HOME, ModelSpec::timoshenko(1), 6)
        .unwrap();
    for (k, (a, b)) in f.iter().zip(frame_check).enumerate() {
        let rel = (a - b).abs() / b;
        assert!(rel < 5e-3, "mode {}: {a} vs {b}", k + 1);
        assert!(rel < 1e-6, "mode {}: {a} vs {b}", k + 1);
    }
}

const SLENDER_STUDY: &str = r#"
[study]
name = "slender"
kind = "optimise"
seed = 7

[workspace]
type = "cone"
tilt_max_deg = 30.0
grid = 5

[optimise]
mass_max_kg = 22.318
budget = 60
min_slenderness = 6.0

[optimise.variables]
l_ab = { lower = 0.11725, upper = 0.21775 }
"a_arm.w" = { lower = 0.007, upper = 0.028 }
"link.w" = { lower = 0.0095, upper = 0.038 }
"link.h" = { lower = 0.013, upper = 0.052 }
"#;

/// The rules by hand: the links span l_ab (free), so `link.w - l_ab / 6 <= 0` and
/// `link.h - l_ab / 6 <= 0`; A's arms span h_a = 0.105 m (fixed), so `a_arm.w <= 0.0175`;
/// `a_arm.h` is fixed, so no rule; no other member has a free variable.
#[test]
fn min_slenderness_rules_by_hand() {
    let study = Study::from_source("slender.toml", SLENDER_STUDY).unwrap();
    let p = KedProblem::from_study(&study);
    let names = p.names();
    assert_eq!(names, ["l_ab", "a_arm.w", "link.w", "link.h"]);
    // design rules (linear constraints a probe may break), not geometry rules
    assert!(p
        .geometric_constraints()
        .iter()
        .all(|c| !c.name.contains("span")));
    let rules: Vec<_> = p
        .linear_constraints()
        .into_iter()
        .filter(|c| c.name.contains("span"))
        .collect();
    assert_eq!(rules.len(), 3, "{rules:?}");
    let find = |n: &str| rules.iter().find(|c| c.name.starts_with(n)).unwrap();
    let a = find("a_arm span / w");
    assert_eq!(a.a, [0.0, 1.0, 0.0, 0.0]);
    assert!((a.b - 0.105 / 6.0).abs() < 1e-15);
    for (n, j) in [("link span / w", 2), ("link span / h", 3)] {
        let c = find(n);
        let mut want = [-1.0 / 6.0, 0.0, 0.0, 0.0];
        want[j] = 1.0;
        assert_eq!(c.a, want);
        assert!(c.b.abs() < 1e-15);
    }
    // The rule holds at link.h = 0.026 and breaks at 0.03 > 0.1675 / 6 = 0.02792 (a_arm.w:
    // 0.018 > 0.105 / 6 = 0.0175); such designs stay analysable (geometry_ok), the
    // evaluator judges them infeasible.
    let holds = |x: [f64; 4]| {
        rules
            .iter()
            .all(|c| c.a.iter().zip(&x).map(|(a, v)| a * v).sum::<f64>() <= c.b + 1e-12)
    };
    assert!(holds([0.1675, 0.014, 0.019, 0.026]));
    assert!(!holds([0.1675, 0.014, 0.019, 0.030]));
    assert!(!holds([0.1675, 0.018, 0.019, 0.026]));
    assert!(p.geometry_ok(&[0.1675, 0.014, 0.019, 0.030]).is_ok());
    let ev = kedopt::optim::Evaluator::new(&p);
    assert!(ev.violation(&[0.1675, 0.014, 0.019, 0.030]).is_some());
}

/// The optimiser keeps the rule: without it the CI study's optimum has link.h = 0.046 m
/// against l_ab of at most 0.218 m (span / side below 4.8); with min_slenderness = 6 every
/// constrained member ends at 6 or above, and the report lists the slenderness.
#[test]
fn the_optimiser_keeps_min_slenderness() {
    let study = Study::from_source("slender.toml", SLENDER_STUDY).unwrap();
    let r = kedopt::run::optimise::run(&study, &Context::quiet(Executor::plain()))
        .unwrap()
        .results;
    let d = &r.design;
    let tol = 1.0 - 1e-8;
    assert!(d["l_ab"] / d["link.h"] >= 6.0 * tol, "{d:?}");
    assert!(d["l_ab"] / d["link.w"] >= 6.0 * tol, "{d:?}");
    assert!(0.105 / d["a_arm.w"] >= 6.0 * tol, "{d:?}");
    let link = r
        .optimum
        .slenderness
        .iter()
        .find(|s| s.group == "link")
        .unwrap();
    assert!((link.span_m - d["l_ab"]).abs() < 1e-15);
    assert!(link.slenderness >= 6.0 * tol);
    assert_eq!(r.optimum.slenderness.len(), 7);
    let c = r.optimum.certified.as_ref().unwrap();
    assert!(c.certified_hz <= c.grid_hz);
}

/// The exchange method (`refine_poses`, tests/studies/refine.toml: the CI problem on a 5 x 5
/// grid, 13 poses). Reference: the least f1 over the 65 x 65 polar grid of the cone, by brute
/// force. The grid's optimum (round 1) does not hold: its polar minimum lies more than the
/// tolerance below its F. The refined optimum does: its polar minimum is within the tolerance
/// (1e-4) and the 0.05 % of certification accuracy of its F. Bookkeeping checked alongside:
/// every added pose is the previous round's certified worst pose, the pose set grows by one a
/// round, and the evaluation counts add up.
#[test]
fn refine_poses_makes_the_optimum_hold_off_the_grid() {
    let study = Study::load("tests/studies/refine.toml").unwrap();
    let r = kedopt::run::optimise::run(&study, &Context::quiet(Executor::plain()))
        .unwrap()
        .results;
    let rf = r.refinement.as_ref().expect("refine_poses = true");
    assert!(rf.accepted, "{rf:?}");
    assert!(
        rf.rounds.len() >= 2,
        "the coarse grid's optimum needs a pose added"
    );
    let n_grid = study.samples.len();
    for (k, round) in rf.rounds.iter().enumerate() {
        assert_eq!(round.poses, n_grid + k);
        assert_eq!(round.added, k + 1 < rf.rounds.len());
        if round.added {
            assert_eq!(rf.added_poses[k], round.certified.pose);
        }
    }
    assert_eq!(rf.added_poses.len(), rf.rounds.len() - 1);
    assert_eq!(r.f1_hz.len(), n_grid + rf.added_poses.len());
    let sum: usize = rf.rounds.iter().map(|k| k.evaluations).sum();
    assert_eq!(r.evaluations, sum);
    assert_eq!(rf.extra_evaluations, sum - rf.rounds[0].evaluations);
    assert!(rf.rounds[1].reused > 0, "the second round reuses records");

    let tilt = 30f64.to_radians();
    let design_of = |m: &std::collections::BTreeMap<String, f64>| {
        let mut d = study.design().clone();
        for (k, v) in m {
            d.set(k, *v).unwrap();
        }
        d
    };
    // Round 1's optimum: the design the grid alone gives (the CI baseline's, 146.280 Hz).
    let p = KedProblem::from_study(&study);
    let first = &rf.rounds[0];
    let x1: Vec<f64> = {
        // its design is not stored in the round; rerun the grid problem's optimisation
        let mut s1 = study.clone();
        let o = s1.file.optimise.as_mut().unwrap();
        o.refine_poses = false;
        o.refine_rounds = None;
        o.refine_budget = None;
        let r1 = kedopt::run::optimise::run(&s1, &Context::quiet(Executor::plain()))
            .unwrap()
            .results;
        assert_eq!(
            r1.objective_hz, first.objective_hz,
            "round 1 is the plain run"
        );
        p.names().iter().map(|n| r1.design[n]).collect()
    };
    let polar1 = polar_min_of(&p.design(&x1), study.model(), tilt, 65);
    assert!(
        polar1 < (1.0 - rf.tolerance) * first.objective_hz,
        "the grid's optimum holds already ({polar1} vs {}): the test would prove nothing",
        first.objective_hz
    );
    let polar = polar_min_of(&design_of(&r.design), study.model(), tilt, 65);
    assert!(
        polar >= (1.0 - rf.tolerance - 5e-4) * r.objective_hz,
        "refined F {} vs 65 x 65 polar minimum {polar}",
        r.objective_hz
    );
    let c = r.optimum.certified.as_ref().unwrap();
    assert!(c.certified_hz >= (1.0 - rf.tolerance) * r.objective_hz);

    // Self-consistency: on one thread the rounds, the poses added and the optimum are the
    // same, bit for bit.
    let s = kedopt::run::optimise::run(&study, &Context::quiet(Executor::sequential()))
        .unwrap()
        .results;
    assert_eq!(s.refinement, r.refinement);
    assert_eq!(s.design, r.design);
    assert_eq!(s.objective_hz.to_bits(), r.objective_hz.to_bits());
}

/// `compare_slenderness` runs the same problem again with that rule: the variant's members
/// all keep it (those a free variable sizes), and it is reported beside the study's optimum.
#[test]
fn compare_slenderness_reports_the_constrained_optimum() {
    let src = SLENDER_STUDY.replace("min_slenderness = 6.0", "compare_slenderness = 6.0");
    let study = Study::from_source("compare.toml", &src).unwrap();
    let r = kedopt::run::optimise::run(&study, &Context::quiet(Executor::plain()))
        .unwrap()
        .results;
    let v = r.slenderness_variant.as_ref().expect("compare_slenderness");
    assert_eq!(v.min_slenderness, Some(6.0));
    assert_eq!(r.min_slenderness, None);
    let tol = 1.0 - 1e-8;
    assert!(
        v.design["l_ab"] / v.design["link.h"] >= 6.0 * tol,
        "{:?}",
        v.design
    );
    assert!(
        r.design["l_ab"] / r.design["link.h"] < 6.0,
        "the rule binds: {:?}",
        r.design
    );
    assert!(
        v.objective_hz < r.objective_hz,
        "a binding rule costs frequency"
    );
    assert!(v.certified.certified_hz <= v.grid_hz * (1.0 + 1e-12));
    let md = String::from_utf8(kedopt::report::render::optimise(&r).unwrap()[0].1.clone()).unwrap();
    assert!(md.contains("## The slenderness rule"), "{md}");
    assert!(md.contains("`min_slenderness = 6`"), "{md}");
}
