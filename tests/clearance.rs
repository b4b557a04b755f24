//! Clearance of the members over the workspace (issue 24; docs/model.md Sect. 7). Expected
//! values are closed forms of the Table 1 geometry (docs/model.md Sect. 2, 3) or a dense
//! polar grid (an independent, brute-force search); the rule list is derived again here.

use kedopt::kinematics::{Pose, Workspace};
use kedopt::mechanism::clearance::{least, ClearanceSearch};
use kedopt::mechanism::solids::{artifact_pairs, candidate_pairs, pair_name, Solids, MEMBERS};
use kedopt::mechanism::Design;

/// The least clearance over the rule pairs on a polar grid of `n` rings x `4 n` azimuths
/// (rim included) of the 30-degree cone: brute force, independent of the search.
fn polar_grid_least(search: &ClearanceSearch, d: &Design, n: usize) -> (f64, Pose) {
    let solids = Solids::new(d);
    let s = 30f64.to_radians().sin();
    let mut best = (f64::INFINITY, Pose::new(0.0, 0.0));
    for i in 0..=n {
        let r = s * i as f64 / n as f64;
        for k in 0..4 * n {
            let phi = std::f64::consts::TAU * k as f64 / (4 * n) as f64;
            let pose = Pose::from_axis(r * phi.cos(), r * phi.sin()).unwrap();
            let (c, _) = search.least_at(&solids, pose);
            if c < best.0 {
                best = (c, pose);
            }
        }
    }
    best
}

/// The pairs that overlap for Table 1 somewhere in the cone are exactly the listed artifacts;
/// every rule pair keeps clear, the post touching B's long sides at the rim (0.05 mm at
/// theta2 = +-30 deg: the post's corner at x = a_post.h / 2 = 35 mm meets the turned side's
/// corner at r2 cos 30 - (b_long.w cos 30 + b_long.h sin 30) / 2 = 35.05 mm).
#[test]
fn table1_rules_are_the_pairs_it_keeps_clear() {
    let d = Design::default();
    let all =
        ClearanceSearch::for_pairs(&Workspace::default_cone(), candidate_pairs()).all_pairs(&d);
    let mut overlapping: Vec<(usize, usize)> = all
        .iter()
        .filter(|p| p.clearance < 0.0)
        .map(|p| p.pair)
        .collect();
    overlapping.sort();
    let mut art = artifact_pairs();
    art.sort();
    assert_eq!(
        overlapping,
        art,
        "{:?}",
        overlapping
            .iter()
            .map(|&p| pair_name(p))
            .collect::<Vec<_>>()
    );
    let rules = ClearanceSearch::new(&Workspace::default_cone()).all_pairs(&d);
    let l = least(&rules).unwrap();
    let closed = 0.035
        - (d.r2 * 30f64.to_radians().cos()
            - (d.b_long.w * 30f64.to_radians().cos() + d.b_long.h * 30f64.to_radians().sin())
                / 2.0);
    assert!(
        (l.clearance + closed).abs() < 1e-9,
        "{} vs {}",
        l.clearance,
        -closed
    );
    assert!(
        MEMBERS[l.pair.0].starts_with("A post"),
        "{}",
        pair_name(l.pair)
    );
    assert!((l.pose.theta2.abs().to_degrees() - 30.0).abs() < 1e-6);
    // links 1 and 3 against the short sides: c_b - (link.w + b_short.w) / 2 = 9 mm, at every pose
    let link_short = rules
        .iter()
        .find(|p| pair_name(p.pair) == "B short side 24-25 / link 1 lower")
        .unwrap();
    assert!((link_short.clearance - (d.c_b - (d.link.w + d.b_short.w) / 2.0)).abs() < 1e-9);
}

/// The search never reports more clearance than a 48-ring polar grid finds, and the grid
/// finds no pose where the rule pairs come closer than the search says (to 1e-6 m), for
/// Table 1 and for a design with thick sections that collides.
#[test]
fn search_agrees_with_a_dense_polar_grid() {
    let search = ClearanceSearch::new(&Workspace::default_cone());
    let mut thick = Design::default();
    thick.set("a_cross.w", 0.07).unwrap();
    thick.set("a_post.h", 0.09).unwrap();
    thick.set("b_long.w", 0.03).unwrap();
    for d in [Design::default(), thick] {
        let l = least(&search.all_pairs(&d)).unwrap();
        let (g, pose) = polar_grid_least(&search, &d, 48);
        assert!(
            l.clearance <= g + 1e-12,
            "search {} above the grid's {}",
            l.clearance,
            g
        );
        assert!(
            g - l.clearance < 1e-6,
            "grid {} at {:?}, search {}",
            g,
            pose,
            l.clearance
        );
    }
}

/// The least clearance at a pose is symmetric: the mechanism mirrors into itself under
/// y -> -y with theta1 -> -theta1 and under x -> -x with theta2 -> -theta2.
#[test]
fn least_clearance_is_symmetric_in_the_workspace() {
    let search = ClearanceSearch::new(&Workspace::default_cone());
    let mut d = Design::default();
    d.set("a_cross.w", 0.065).unwrap();
    let s = Solids::new(&d);
    for (t1, t2) in [(0.1, 0.3), (-0.4, 0.05), (0.25, -0.2), (0.0, 0.5)] {
        let c = search.least_at(&s, Pose::new(t1, t2)).0;
        for (a, b) in [(-t1, t2), (t1, -t2), (-t1, -t2)] {
            let m = search.least_at(&s, Pose::new(a, b)).0;
            assert!((c - m).abs() < 1e-12, "({t1}, {t2}) {c} vs ({a}, {b}) {m}");
        }
    }
}

/// Continuity in the pose: along a fine sweep of theta2 (and a diagonal) the least clearance
/// changes by at most the members' reach times the step (a rigid motion moves no point of a
/// member farther than that, and the clearance of boxes is 1-Lipschitz in such motions).
#[test]
fn least_clearance_is_continuous_in_the_pose() {
    let search = ClearanceSearch::new(&Workspace::default_cone());
    let d = Design::default();
    let s = Solids::new(&d);
    let bound = 2.0 * s.reach();
    let n = 2000;
    for diag in [false, true] {
        let mut prev: Option<f64> = None;
        for k in 0..=n {
            let t = -0.5 + k as f64 / n as f64;
            let pose = if diag {
                Pose::new(0.6 * t, t)
            } else {
                Pose::new(0.0, t)
            };
            let c = search.least_at(&s, pose).0;
            if let Some(p) = prev {
                let dt = if diag { 1.0f64.hypot(0.6) } else { 1.0 } / n as f64;
                assert!(
                    (c - p).abs() <= bound * dt + 1e-12,
                    "jump at {t}: {p} -> {c}"
                );
            }
            prev = Some(c);
        }
    }
}

/// The committed optima keep `min_clearance_m` for every rule pair at every pose: the
/// optimise studies' optima and every Pareto front point (reports/), and the CI baselines'
/// optima, each against a 48-ring polar grid (brute force, independent of the search).
#[test]
fn committed_optima_keep_their_clearance_on_a_dense_grid() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let search = ClearanceSearch::new(&Workspace::default_cone());
    let design_of = |v: &serde_json::Value| {
        let mut d = Design::default();
        for (k, x) in v.as_object().unwrap() {
            d.set(k, x.as_f64().unwrap()).unwrap();
        }
        d
    };
    let mut checked = 0;
    for file in [
        "reports/optimise/results.json",
        "reports/optimise-stiff/results.json",
        "reports/pareto/results.json",
        "tests/baselines/ci.json",
        "tests/baselines/ci-full.json",
        "tests/baselines/ci-pareto.json",
    ] {
        let r: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(root.join(file)).unwrap()).unwrap();
        let mut designs = Vec::new();
        if let Some(o) = r.get("optimum") {
            designs.push(o["design"].clone());
        }
        if let Some(front) = r.get("front").and_then(|f| f.as_array()) {
            designs.extend(front.iter().map(|p| p["design"].clone()));
        }
        assert!(!designs.is_empty(), "{file}: no optimum");
        for v in designs {
            let d = design_of(&v);
            let (g, pose) = polar_grid_least(&search, &d, 48);
            assert!(
                g >= 0.0,
                "{file}: a rule pair overlaps by {} mm at {pose:?}",
                -g * 1e3
            );
            checked += 1;
        }
    }
    assert!(checked >= 5);
}

/// Self-consistency of the cheap exact test: along a random walk of designs around Table 1
/// (steps from a micrometre to centimetres, every variable, the walk's traces carried from
/// design to design as in a run), `ClearanceSearch::refined` returns exactly, bit for bit, the
/// pairs the plain search refines and their minima, for a floor the Table 1 post touches
/// (0) and one most designs break (5 mm). The trace only decides what need not be swept.
#[test]
fn the_traced_test_refines_what_the_plain_search_refines() {
    use kedopt::mechanism::clearance::SweepTraces;
    use rand::{Rng, SeedableRng};
    let search = ClearanceSearch::new(&Workspace::default_cone());
    let keys = kedopt::mechanism::VARIABLES;
    for (floor, seed) in [(1e-6, 3u64), (0.005, 4)] {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let mut traces = SweepTraces::default();
        let base = Design::default();
        let mut d = base.clone();
        let (mut refined, mut designs) = (0, 0);
        for step in 0..120 {
            // mostly small steps about the walk's point, now and then a jump back to Table 1
            let scale = [1e-6, 1e-4, 1e-3, 5e-3, 2e-2][step % 5];
            if step % 40 == 39 {
                d = base.clone();
            }
            for k in keys {
                let v0 = base.get(k).unwrap();
                let v = d.get(k).unwrap() * (1.0 + scale * rng.random_range(-1.0..1.0));
                d.set(k, v.clamp(0.6 * v0, 1.5 * v0)).unwrap();
            }
            if d.check_geometry().is_err() {
                continue;
            }
            designs += 1;
            let plain: Vec<_> = search
                .search(&d, floor)
                .into_iter()
                .filter(|m| m.refined)
                .collect();
            let traced = search.refined(&d, floor, &mut traces);
            assert_eq!(traced, plain, "step {step}, floor {floor}");
            refined += plain.len();
        }
        assert!(designs > 100, "{designs}");
        assert!(refined > 50, "floor {floor}: {refined} refined pairs");
    }
}
