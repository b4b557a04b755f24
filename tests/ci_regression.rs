//! The CI regression gate: `studies/ci.toml` is optimised and its optimum compared with the
//! committed baseline `tests/baselines/ci.json` by `kedopt check`. A change that moves the
//! optimum (F, mass or any design value) beyond the tolerance fails `cargo test`.
//! Re-bless on purpose: see README, "CI regression gate".

mod common;
use common::{kedopt, tmp};

use std::path::{Path, PathBuf};

/// Tolerance of the gate: the run is deterministic, so only round-off may differ.
const RTOL: &str = "1e-6";

#[test]
fn ci_optimum_matches_the_committed_baseline_and_a_moved_optimum_fails() {
    let dir = tmp("ci");
    run_study("studies/ci.toml", &dir);
    let ok = kedopt()
        .arg("check")
        .arg(&dir)
        .args(["--baseline", "tests/baselines/ci.json", "--rtol", RTOL])
        .output()
        .unwrap();
    assert_eq!(
        ok.status.code(),
        Some(0),
        "the optimum moved:\n{}",
        String::from_utf8_lossy(&ok.stderr)
    );

    // A perturbed result: F lowered by 0.1 % and one design value moved.
    let text = std::fs::read_to_string(dir.join("results.json")).unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    let f = v["objective_hz"].as_f64().unwrap();
    v["objective_hz"] = serde_json::json!(f * 0.999);
    let w = v["design"]["link.h"].as_f64().unwrap();
    v["design"]["link.h"] = serde_json::json!(w * 1.01);
    let bad = tmp("ci-perturbed");
    std::fs::create_dir_all(&bad).unwrap();
    std::fs::write(bad.join("results.json"), serde_json::to_string(&v).unwrap()).unwrap();
    let out = kedopt()
        .arg("check")
        .arg(&bad)
        .args(["--baseline", "tests/baselines/ci.json", "--rtol", RTOL])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(3));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("F [Hz]") && err.contains("link.h") && err.contains("regression"),
        "{err}"
    );
    assert!(
        !err.contains("a_arm.w "),
        "unchanged values are not listed: {err}"
    );
    // Within a loose tolerance the same perturbation passes.
    let out = kedopt()
        .arg("check")
        .arg(&bad)
        .args(["--baseline", "tests/baselines/ci.json", "--rtol", "0.05"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(0));
}

/// `kedopt report` re-renders every plot and report.md from results.json alone.
#[test]
fn report_rerenders_the_same_files_from_results_json() {
    let dir = tmp("ci-report");
    run_study("studies/ci.toml", &dir);
    let copy = tmp("ci-report-copy");
    std::fs::create_dir_all(&copy).unwrap();
    std::fs::copy(dir.join("results.json"), copy.join("results.json")).unwrap();
    let out = kedopt().arg("report").arg(&copy).output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let mut n = 0;
    for e in std::fs::read_dir(&dir).unwrap() {
        let name = e.unwrap().file_name().into_string().unwrap();
        if name.ends_with(".png") || name.ends_with(".svg") || name == "report.md" {
            let a = std::fs::read(dir.join(&name)).unwrap();
            let b = std::fs::read(copy.join(&name)).unwrap_or_default();
            assert!(a == b, "{name} differs after kedopt report");
            n += 1;
        }
    }
    assert!(n >= 20, "only {n} files compared");
    assert!(
        !copy.join("history.csv").exists(),
        "report must not run the model"
    );
}

fn run_study(study: &str, dir: &Path) {
    let out = kedopt()
        .args(["run", study, "-o"])
        .arg(dir)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{study} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

fn check(dir: &Path, baseline: &str) -> (Option<i32>, String) {
    check_with(dir, baseline, &[])
}

/// [`check`] of a run from another study file (`--allow-other-study`: without it the check
/// refuses to compare).
fn check_other_study(dir: &Path, baseline: &str) -> (Option<i32>, String) {
    check_with(dir, baseline, &["--allow-other-study"])
}

fn check_with(dir: &Path, baseline: &str, flags: &[&str]) -> (Option<i32>, String) {
    let out = kedopt()
        .arg("check")
        .arg(dir)
        .args(["--baseline", baseline])
        .args(flags)
        .output()
        .unwrap();
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// The gate on the real problem (issue 14, item 7): all 17 variables at a small budget. A
/// result 2 % below the baseline's F fails it.
#[test]
fn full_problem_optimum_matches_its_baseline_and_a_2_percent_regression_fails() {
    let dir = tmp("ci-full");
    run_study("studies/ci-full.toml", &dir);
    let (code, err) = check(&dir, "tests/baselines/ci-full.json");
    assert_eq!(code, Some(0), "the 17-variable optimum moved:\n{err}");
    let text = std::fs::read_to_string(dir.join("results.json")).unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(v["design"].as_object().unwrap().len(), 17);
    let f = v["objective_hz"].as_f64().unwrap();
    v["objective_hz"] = serde_json::json!(f * 0.98);
    let bad = tmp("ci-full-2pc");
    std::fs::create_dir_all(&bad).unwrap();
    std::fs::write(bad.join("results.json"), serde_json::to_string(&v).unwrap()).unwrap();
    let (code, err) = check(&bad, "tests/baselines/ci-full.json");
    assert_eq!(code, Some(3), "{err}");
    // the certified F is gated too: the grid F restored, the certified F 2 % lower
    v["objective_hz"] = serde_json::json!(f);
    let c = v["optimum"]["certified"]["certified_hz"].as_f64().unwrap();
    v["optimum"]["certified"]["certified_hz"] = serde_json::json!(c * 0.98);
    let bad = tmp("ci-full-cert");
    std::fs::create_dir_all(&bad).unwrap();
    std::fs::write(bad.join("results.json"), serde_json::to_string(&v).unwrap()).unwrap();
    let (code, err) = check(&bad, "tests/baselines/ci-full.json");
    assert_eq!(code, Some(3), "{err}");
    assert!(err.contains("certified F"), "{err}");
}

/// The gate on a small Pareto sweep: the point at the Table 1 mass through `kedopt check`,
/// and every front point's F, mass and certified F to the check's own tolerance for F (1e-6
/// relative: the sweep is deterministic for its seed).
#[test]
fn small_pareto_sweep_matches_its_baseline() {
    let dir = tmp("ci-pareto");
    run_study("studies/ci-pareto.toml", &dir);
    let (code, err) = check(&dir, "tests/baselines/ci-pareto.json");
    assert_eq!(code, Some(0), "the sweep's chosen point moved:\n{err}");
    let read = |p: &Path| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
    };
    let run = read(&dir.join("results.json"));
    let base = read(Path::new("tests/baselines/ci-pareto.json"));
    let (a, b) = (
        run["front"].as_array().unwrap(),
        base["front"].as_array().unwrap(),
    );
    assert_eq!(a.len(), b.len(), "front size");
    for (p, q) in a.iter().zip(b) {
        assert_eq!(p["cap_kg"], q["cap_kg"], "front point caps");
        for key in ["objective_hz", "mass_kg", "certified_hz"] {
            let (x, y) = (p[key].as_f64().unwrap(), q[key].as_f64().unwrap());
            assert!(
                (x - y).abs() <= 1e-6 * y.abs(),
                "front point at cap {}: {key} {x} vs baseline {y}",
                q["cap_kg"]
            );
        }
    }
    assert_eq!(run["evaluations"], base["evaluations"]);
}

/// Issue 20 item 1: the gate catches a real regression, not only a hand-edited file. The CI
/// study run again with 20 evaluations instead of 60 (its trust region converges in 43)
/// ends about 0.05 % lower, as a solver that converges more slowly would (at 30 it is within
/// 1e-7: converged in all but the count); `kedopt check` against the committed baseline must
/// fail (exit 3) on F. (`--allow-other-study`: the cut study file has another sha256.)
#[test]
fn a_smaller_budget_is_caught_by_the_gate() {
    let src = std::fs::read_to_string("studies/ci.toml").unwrap();
    assert!(
        src.contains("budget = 60\n"),
        "the CI study's budget changed: update this test"
    );
    let dir = tmp("ci-cut");
    std::fs::create_dir_all(&dir).unwrap();
    let study = dir.join("ci-cut.toml");
    std::fs::write(&study, src.replace("budget = 60\n", "budget = 20\n")).unwrap();
    let out_dir = dir.join("report");
    run_study(study.to_str().unwrap(), &out_dir);
    let base: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string("tests/baselines/ci.json").unwrap()).unwrap();
    let run: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out_dir.join("results.json")).unwrap())
            .unwrap();
    let (f0, f1) = (
        base["objective_hz"].as_f64().unwrap(),
        run["objective_hz"].as_f64().unwrap(),
    );
    assert!(
        f1 < f0 * (1.0 - 1e-4),
        "the cut run is not worse: {f1} vs {f0}"
    );
    let (code, err) = check_other_study(&out_dir, "tests/baselines/ci.json");
    assert_eq!(code, Some(3), "{err}");
    assert!(
        err.contains("regression") && err.contains("F [Hz]"),
        "{err}"
    );
}

/// The gate on the head as built (`studies/ci-real.toml`: compliant joints and drives and a
/// spindle, issue 23): its optimum matches its baseline, and the same study with the ball
/// joints twice as stiff (a change to the compliant model) moves the optimum past the gate.
#[test]
fn compliant_model_optimum_matches_its_baseline_and_a_stiffer_joint_fails() {
    let dir = tmp("ci-real");
    run_study("studies/ci-real.toml", &dir);
    let (code, err) = check(&dir, "tests/baselines/ci-real.json");
    assert_eq!(code, Some(0), "the compliant model's optimum moved:\n{err}");
    let text = std::fs::read_to_string("studies/ci-real.toml")
        .unwrap()
        .replace("spherical_n_per_m = 5.0e7", "spherical_n_per_m = 1.0e8");
    let moved = tmp("ci-real-stiffer");
    std::fs::create_dir_all(&moved).unwrap();
    let study = moved.join("ci-real.toml");
    std::fs::write(&study, text).unwrap();
    run_study(study.to_str().unwrap(), &moved.join("out"));
    // (another study file: the check is told so, or it refuses to compare)
    let (code, err) = check_other_study(&moved.join("out"), "tests/baselines/ci-real.json");
    assert_eq!(code, Some(3), "{err}");
    assert!(
        err.contains("F [Hz]") && err.contains("regression"),
        "{err}"
    );
}

/// The CI baseline with `maximise` set as given, written as the results.json of a fresh
/// directory `name`; the directory and the edited results.
fn ci_baseline_as(maximise: &str, name: &str) -> (PathBuf, serde_json::Value) {
    let text = std::fs::read_to_string("tests/baselines/ci.json").unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    v["maximise"] = serde_json::json!(maximise);
    let dir = tmp(name);
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("results.json"), serde_json::to_string(&v).unwrap()).unwrap();
    (dir, v)
}

/// `kedopt check` does not compare a stiffness optimum (`maximise = "stiffness"`, K in N/um)
/// with a frequency baseline (F in Hz), even when told to compare other studies: the numbers
/// are not of one quantity.
#[test]
fn check_refuses_a_stiffness_run_against_a_frequency_baseline() {
    let (dir, _) = ci_baseline_as("stiffness", "ci-as-stiffness");
    let (code, err) = check_other_study(&dir, "tests/baselines/ci.json");
    assert_ne!(code, Some(0), "{err}");
    assert!(err.contains("maximise different quantities"), "{err}");
}

/// A stiffness baseline's tolerance legend names its objective K, not F (the rule is the
/// same relative one); a frequency baseline's names F.
#[test]
fn check_legend_names_the_baselines_objective() {
    for (maximise, want, not) in [
        ("stiffness", "\n  K     ", "\n  F     "),
        ("f1", "\n  F     ", "\n  K     "),
    ] {
        let (dir, v) = ci_baseline_as(maximise, &format!("ci-legend-{maximise}"));
        let base = dir.join("baseline.json");
        std::fs::write(&base, serde_json::to_string(&v).unwrap()).unwrap();
        let (code, err) = check(&dir, base.to_str().unwrap());
        assert_eq!(code, Some(0), "{err}");
        assert!(
            err.contains(want) && !err.contains(not),
            "{maximise}: {err}"
        );
    }
}
