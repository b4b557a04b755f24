//! Issue 14 item 9: `--help` explains every argument; `validate` and `modes` warn where a
//! study or a pose does not fit what was asked.

mod common;
use common::{kedopt, tmp};

/// The short help (`-h`: one line per argument).
fn help(cmd: &str) -> String {
    let out = kedopt().args([cmd, "-h"]).output().unwrap();
    assert!(out.status.success());
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// Every argument line of every command's help has a description after its name.
#[test]
fn every_argument_has_a_description() {
    for cmd in [
        "modes", "run", "validate", "eval", "check", "report", "bench",
    ] {
        let h = help(cmd);
        let args = h
            .split("Arguments:")
            .nth(1)
            .map(|s| s.split("Options:").next().unwrap_or(""))
            .unwrap_or("");
        for line in args.lines().filter(|l| l.trim_start().starts_with('<')) {
            let rest = line.trim_start().splitn(2, '>').nth(1).unwrap_or("").trim();
            assert!(
                !rest.is_empty(),
                "`kedopt {cmd}`: argument without description: {line:?}\n{h}"
            );
        }
        let opts = h.split("Options:").nth(1).unwrap_or("");
        for line in opts.lines().filter(|l| l.trim_start().starts_with('-')) {
            let t = line.trim();
            let described = t.split("  ").filter(|s| !s.trim().is_empty()).count() > 1;
            assert!(
                described,
                "`kedopt {cmd}`: option without description: {line:?}\n{h}"
            );
        }
    }
}

#[test]
fn theta1_default_is_shown_once() {
    let h = help("modes");
    let line = h.lines().find(|l| l.contains("--theta1")).unwrap();
    assert_eq!(line.matches("default").count(), 1, "{line}");
}

#[test]
fn validate_warns_about_tables_the_kind_does_not_use() {
    let dir = tmp("validate-unused");
    std::fs::create_dir_all(&dir).unwrap();
    let f = dir.join("s.toml");
    std::fs::write(
        &f,
        "[study]\nname = \"x\"\nkind = \"paper\"\ndescription = \"a paper study with stray tables\"\n\
         [pareto]\ncaps = 3\nmass_min_kg = 20.0\nmass_max_kg = 24.0\nbudget_per_cap = 10\n",
    )
    .unwrap();
    let err = stderr_of_success(kedopt().arg("validate").arg(&f));
    assert!(
        err.contains("warning:") && err.contains("[pareto] does not apply to a paper study"),
        "{err}"
    );
    let err = stderr_of_success(kedopt().args(["validate", "studies/paper.toml"]));
    assert!(!err.contains("warning"), "{err}");
}

/// The command's stderr, the command having succeeded (so a check of what stderr lacks
/// cannot pass on a failed run).
fn stderr_of_success(c: &mut std::process::Command) -> String {
    let out = c.output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(out.status.success(), "{err}");
    err
}

#[test]
fn modes_outside_the_workspace_warns() {
    let err = stderr_of_success(kedopt().args(["modes", "studies/paper.toml", "--theta1", "40"]));
    assert!(
        err.contains("warning:") && err.contains("outside the study's workspace"),
        "{err}"
    );
    let err = stderr_of_success(kedopt().args(["modes", "studies/paper.toml", "--theta1", "10"]));
    assert!(!err.contains("outside"), "{err}");
}

/// `description` is documented in the study schema the README shows.
#[test]
fn description_key_is_documented() {
    let readme =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/README.md")).unwrap();
    assert!(
        readme.contains("description ="),
        "README's study schema shows `description`"
    );
}

/// Issue 14 item 6: check refuses a baseline from another study, says what each difference
/// is relative to, and reads the existing baseline format (no stored tolerances).
#[test]
fn check_refuses_another_study_and_says_what_it_compares() {
    let out = kedopt()
        .args([
            "check",
            "tests/baselines/ci.json",
            "--baseline",
            "reports/optimise/results.json",
        ])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("study `optimise`") && err.contains("study `ci`"),
        "{err}"
    );
    let out = kedopt()
        .args([
            "check",
            "tests/baselines/ci.json",
            "--baseline",
            "reports/optimise/results.json",
            "--allow-other-study",
        ])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("WARNING"), "{err}");
    // The committed baseline against itself: its stored tolerances are used.
    let out = kedopt()
        .args([
            "check",
            "tests/baselines/ci.json",
            "--baseline",
            "tests/baselines/ci.json",
        ])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{err}");
    assert!(err.contains("stored in the baseline"), "{err}");
    // A baseline in the old format (no stored tolerances) is read, with built-in ones.
    let mut old: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string("tests/baselines/ci.json").unwrap()).unwrap();
    old.as_object_mut().unwrap().remove("check_tolerances");
    let dir = tmp("check-old");
    std::fs::create_dir_all(&dir).unwrap();
    let old_path = dir.join("ci-old.json");
    std::fs::write(&old_path, serde_json::to_string(&old).unwrap()).unwrap();
    let out = kedopt()
        .args(["check", "tests/baselines/ci.json", "--baseline"])
        .arg(&old_path)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{err}");
    assert!(err.contains("built-in: the baseline stores none"), "{err}");
    assert!(
        err.contains("of the variable's range") && err.contains("of the baseline value"),
        "{err}"
    );
    let h = kedopt().args(["check", "--help"]).output().unwrap();
    let h = String::from_utf8_lossy(&h.stdout);
    assert!(
        h.contains("|run - baseline| / (upper - lower)") && h.contains("sha256"),
        "{h}"
    );
}

/// Issue 20 item 10: the rim pose the docs quote (typed to a thousandth of a degree) is on the
/// workspace, not outside it; a pose clearly outside is named with rounded angles.
#[test]
fn modes_at_the_quoted_rim_pose_does_not_warn() {
    let err = stderr_of_success(kedopt().args([
        "modes",
        "studies/paper.toml",
        "--theta1=-29.737",
        "--theta2=-4.790",
    ]));
    assert!(!err.contains("outside"), "{err}");
    let err = stderr_of_success(kedopt().args(["modes", "studies/paper.toml", "--theta1=-30.1"]));
    assert!(err.contains("theta1 = -30.100 deg"), "{err}");
}

/// Issue 20 item 11: `check --help` names every quantity it gates, `bench --help` its output
/// file with a short flag and the default it overwrites.
#[test]
fn check_and_bench_help_say_what_they_do() {
    let out = kedopt().args(["check", "--help"]).output().unwrap();
    let h = String::from_utf8_lossy(&out.stdout);
    for s in ["certified F", "Pareto fronts", "stiffness"] {
        assert!(h.contains(s), "check --help lacks {s:?}\n{h}");
    }
    let h = help("bench");
    let line = h.lines().find(|l| l.contains("--out")).unwrap();
    assert!(line.contains("-o,"), "{line}");
    assert!(h.contains("reports/performance.md"), "{h}");
}

/// Issue 21: `kedopt modes --json` gives the stiffness at the tool; Table 1 at home,
/// Euler-Bernoulli, T = P: the least lateral stiffness 1 / 0.1914333537807 um/N = 5.22375
/// N/um by `tools/frame_check --stiffness` (an independent code), and the table says it.
#[test]
fn modes_reports_the_stiffness_at_the_tool() {
    let out = kedopt()
        .args(["modes", "studies/paper.toml", "--json"])
        .output()
        .unwrap();
    assert!(out.status.success());
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let s = &v["stiffness"];
    let k = s["k_n_per_um"]["lateral_min"].as_f64().unwrap();
    assert!((k - 1e-6 / 1.914333537807e-07).abs() < 1e-6 * k, "{s}");
    assert_eq!(s["compliance_m_per_n"].as_array().unwrap().len(), 3);
    assert!((s["tool_point_m"][2].as_f64().unwrap() - 0.1675).abs() < 1e-12);
    let out = kedopt()
        .args(["modes", "studies/paper.toml"])
        .output()
        .unwrap();
    let t = String::from_utf8_lossy(&out.stdout);
    assert!(
        t.contains("Static stiffness at the tool point") && t.contains("5.224"),
        "{t}"
    );
}

/// Issue 20 item 9: a key the study's kind does not read is warned about with its line (a
/// Pareto study's `[optimise] budget`: each cap runs `budget_per_cap`), in plain English
/// ("an optimise study", "1 pose"); the shipped studies warn about nothing.
#[test]
fn validate_warns_about_keys_that_do_nothing() {
    let dir = tmp("validate-ignored");
    std::fs::create_dir_all(&dir).unwrap();
    let src = std::fs::read_to_string("studies/ci-pareto.toml").unwrap();
    let f = dir.join("p.toml");
    std::fs::write(
        &f,
        src.replace("[optimise]\n", "[optimise]\nbudget = 300\n"),
    )
    .unwrap();
    let err = stderr_of_success(kedopt().arg("validate").arg(&f));
    assert!(
        err.contains("`budget` does nothing in a pareto study")
            && err.contains("budget_per_cap")
            && err.contains("p.toml:"),
        "{err}"
    );
    let one = dir.join("one.toml");
    std::fs::write(
        &one,
        "[study]\nname = \"x\"\nkind = \"optimise\"\ndescription = \"d\"\n[workspace]\ntype = \"cone\"\ntilt_max_deg = 30.0\ngrid = 1\n\
         [optimise]\nmass_max_kg = 22.318\n[optimise.variables]\nr1 = { lower = 0.05, upper = 0.07 }\n[paper]\n",
    )
    .unwrap();
    let err = stderr_of_success(kedopt().arg("validate").arg(&one));
    assert!(err.contains("(optimise study `x`, 1 pose)"), "{err}");
    assert!(err.contains("does not apply to an optimise study"), "{err}");
    for s in std::fs::read_dir("studies").unwrap() {
        let p = s.unwrap().path();
        if p.extension().is_some_and(|e| e == "toml") {
            let err = stderr_of_success(kedopt().arg("validate").arg(&p));
            assert!(!err.contains("warning"), "{}: {err}", p.display());
        }
    }
}

/// Issue 20 item 13: `kedopt modes REPORT` (or `--design REPORT`) analyses the report's
/// optimum without 17 `--set`s: its f1 at home is the report's own home f1 of the optimum,
/// its design that of results.json; the text gives the design in mm.
#[test]
fn modes_of_a_report_takes_its_optimum() {
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string("reports/optimise/results.json").unwrap())
            .unwrap();
    let home_f1 = r["optimum"]["home_modes"][0]["frequency_hz"]
        .as_f64()
        .unwrap();
    for args in [
        vec!["modes", "reports/optimise", "--json"],
        vec![
            "modes",
            "studies/optimise.toml",
            "--design",
            "reports/optimise/results.json",
            "--json",
        ],
    ] {
        let out = kedopt().args(&args).output().unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        let f1 = v["frequencies_hz"][0].as_f64().unwrap();
        assert!(
            (f1 - home_f1).abs() < 1e-9 * home_f1,
            "{args:?}: {f1} vs {home_f1}"
        );
        assert_eq!(v["design"]["link.h"], r["design"]["link.h"]);
        assert_eq!(v["design_from_report"], true);
    }
    let out = kedopt()
        .args(["modes", "reports/optimise"])
        .output()
        .unwrap();
    let t = String::from_utf8_lossy(&out.stdout);
    let lh = r["design"]["link.h"].as_f64().unwrap() * 1e3;
    assert!(
        t.contains("design (the report's optimum) [mm]") && t.contains(&format!("x {lh:.1}")),
        "{t}"
    );
    // a solvers report has no single optimum: refused, saying so
    let out = kedopt()
        .args(["modes", "reports/solvers"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("has no optimum"));
}

/// Each solvers study writes its headline table beside its report folder, at
/// `reports/<study>.md`, linking its own folder: two solvers studies (`solvers` and
/// `solvers-real`) no longer overwrite each other's `reports/solvers.md` (where the last one
/// run stood, linking the other's folder).
#[test]
fn a_solvers_study_writes_its_own_headline_table() {
    let study = r#"
[study]
name = "tiny-solvers"
kind = "solvers"
seed = 1
[workspace]
type = "cone"
tilt_max_deg = 20.0
grid = 3
[optimise]
mass_max_kg = 22.318
[optimise.variables]
"a_post.w" = { lower = 0.018, upper = 0.072 }
"b_long.h" = { lower = 0.0165, upper = 0.066 }
[solvers]
solvers = ["trust-region", "nelder-mead"]
seeds = [1, 2]
budget = 8
"#;
    let dir = common::run_study_in_place("tiny-solvers", study);
    let md = std::fs::read_to_string(dir.join("reports").join("tiny-solvers.md")).unwrap();
    assert!(md.starts_with("# Solvers on `tiny-solvers`"), "{md}");
    assert!(
        md.contains("[tiny-solvers/report.md](tiny-solvers/report.md)"),
        "{md}"
    );
    assert!(md.contains("| `trust-region` |"), "{md}");
    assert!(!dir.join("reports").join("solvers.md").exists());
}
