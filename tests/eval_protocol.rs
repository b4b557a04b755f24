//! `kedopt eval`: the JSON-lines protocol for external solvers, and its agreement with
//! `kedopt modes` on the Table 1 design (issue: F = 80.976 Hz at w_y = +-0.5, 22.318 kg).

mod common;
use common::{kedopt, tmp};

use std::io::Write;
use std::process::Stdio;

fn eval_lines(input: &str) -> Vec<serde_json::Value> {
    eval_lines_of("studies/optimise.toml", input)
}

fn eval_lines_of(study: &str, input: &str) -> Vec<serde_json::Value> {
    let mut child = kedopt()
        .args(["eval", study])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    child
        .stdin
        .take()
        .unwrap()
        .write_all(input.as_bytes())
        .unwrap();
    let out = child.wait_with_output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}

#[test]
fn describe_lists_the_free_variables_in_order() {
    let out = kedopt()
        .args(["eval", "studies/optimise.toml", "--describe"])
        .output()
        .unwrap();
    assert!(out.status.success());
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["poses"], 49);
    assert_eq!(v["mass_max_kg"], 22.318);
    let vars = v["variables"].as_array().unwrap();
    assert_eq!(vars.len(), 17);
    assert_eq!(vars[0]["name"], "r1");
    assert_eq!(vars[0]["start"], 0.06);
    assert_eq!(vars[16]["name"], "link.h");
}

#[test]
fn table1_design_agrees_with_modes_and_bad_lines_do_not_stop_the_stream() {
    let lines = eval_lines("{\"x\": {}}\nnot json\n{\"x\": {\"r9\": 1}}\n{\"x\": [0.06]}\n{\"x\": {\"link.h\": 0.03}}\n");
    assert_eq!(lines.len(), 5, "one answer per input line");
    let t1 = &lines[0];
    let f = t1["objective"].as_f64().unwrap();
    // Timoshenko beams, the optimise study's default (issue 13): 80.314 Hz, from kedopt's
    // Timoshenko model, whose home-pose frequencies tests/fidelity.rs checks against
    // tools/frame_check/frame_check.py; with Euler-Bernoulli beams it is MODEL.md's 80.976 Hz.
    assert!((f - 80.314).abs() < 5e-3, "F = {f}");
    assert!((t1["mass_kg"].as_f64().unwrap() - 22.318).abs() < 5e-4);
    assert_eq!(t1["feasible"], true);
    assert_eq!(t1["f1_hz"].as_array().unwrap().len(), 49);
    assert!(t1["error"].is_null());
    for bad in &lines[1..4] {
        assert!(bad["error"].is_string(), "{bad}");
        assert_eq!(bad["feasible"], false);
    }
    // Heavier links: over the cap, so infeasible, but still evaluated.
    assert_eq!(lines[4]["feasible"], false);
    assert!(lines[4]["objective"].as_f64().unwrap() > f);

    // The worst pose's f1 equals `kedopt modes` at that pose (w_y = -0.5, w_x = 0: theta1 = 30 deg).
    let out = kedopt()
        .args(["modes", "studies/optimise.toml", "--theta1", "30", "--json"])
        .output()
        .unwrap();
    let m: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let f1 = m["frequencies_hz"][0].as_f64().unwrap();
    assert!((f1 - f).abs() < 1e-9 * f, "modes {f1} vs eval {f}");
    assert_eq!(m["dof"], 121);
}

/// Issue 14 item 8: one line in, one line out (a blank line too); a design that breaks a
/// bound or the mass cap says which in `violation`; the old fields stay.
#[test]
fn blank_lines_get_an_answer_and_violations_are_named() {
    let lines = eval_lines("\n{\"x\": {\"link.h\": 0.03}}\n{\"x\": {\"r1\": 0.2}}\n{\"x\": {}}\n");
    assert_eq!(lines.len(), 4, "one answer per input line: {lines:?}");
    assert!(
        lines[0]["error"].as_str().unwrap().contains("blank line"),
        "{}",
        lines[0]
    );
    for l in &lines {
        for k in [
            "objective",
            "mass_kg",
            "feasible",
            "f1_hz",
            "error",
            "time_s",
            "violation",
        ] {
            assert!(l.get(k).is_some(), "field {k} in {l}");
        }
    }
    let over = lines[1]["violation"].as_str().unwrap();
    assert!(over.contains("over the cap of 22.318 kg"), "{over}");
    let out = lines[2]["violation"].as_str().unwrap();
    assert!(out.contains("`r1` = 0.2 is outside its bounds"), "{out}");
    assert!(lines[3]["violation"].is_null(), "{}", lines[3]);
    assert_eq!(lines[3]["feasible"], true);
}

/// Issue 14 item 8: `--describe` lists the poses in the order of f1_hz; `eval --help`
/// describes the protocol.
#[test]
fn describe_lists_the_poses_and_help_describes_the_protocol() {
    let out = kedopt()
        .args(["eval", "studies/optimise.toml", "--describe"])
        .output()
        .unwrap();
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let poses = v["pose_list"].as_array().unwrap();
    assert_eq!(poses.len(), 49);
    for k in ["index", "theta1_deg", "theta2_deg", "w_x", "w_y"] {
        assert!(poses[0].get(k).is_some(), "{k} in {}", poses[0]);
    }
    let help = kedopt().args(["eval", "--help"]).output().unwrap();
    let h = String::from_utf8_lossy(&help.stdout);
    for s in [
        "{\"x\":",
        "\"violation\"",
        "\"f1_hz\"",
        "exactly one stdout line",
        "--describe",
        "blank line",
    ] {
        assert!(h.contains(s), "`{s}` in eval --help:\n{h}");
    }
}

/// A study with `min_slenderness` gets the same problem through `kedopt eval` as `kedopt run`
/// solves: a design whose links are stubbier than the rule (span l_ab = 0.1675 m over
/// link.h = 0.05 m is 3.35, below 6) is infeasible and the violation names the rule; the
/// Table 1 links (0.1675 / 0.026 = 6.44) keep it.
#[test]
fn eval_keeps_the_slenderness_rule() {
    let dir = tmp("eval-slender");
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("slender.toml");
    std::fs::write(
        &path,
        "[study]\nname = \"s\"\nkind = \"optimise\"\n[workspace]\ngrid = 3\n[optimise]\n\
         mass_max_kg = 30.0\nmin_slenderness = 6.0\n[optimise.variables]\n\
         \"link.h\" = { lower = 0.013, upper = 0.052 }\n",
    )
    .unwrap();
    let lines = eval_lines_of(
        path.to_str().unwrap(),
        "{\"x\": {\"link.h\": 0.05}}\n{\"x\": {}}\n",
    );
    assert_eq!(lines[0]["feasible"], false, "{}", lines[0]);
    let v = lines[0]["violation"].as_str().unwrap_or_default();
    assert!(v.contains("link span / h >= 6"), "{v}");
    assert_eq!(lines[1]["feasible"], true, "{}", lines[1]);
    assert!(lines[1]["violation"].is_null(), "{}", lines[1]);
}

/// Issue 20 item 12: a key given twice is refused (serde_json would keep the last silently),
/// a line without `x` says `x` is missing and names the stray key, a non-object says what it
/// got; the stream goes on after each.
#[test]
fn duplicate_and_stray_keys_are_named() {
    let lines = eval_lines_of(
        "studies/ci.toml",
        "{\"x\": {\"r1\": 0.06, \"r1\": 0.07}}\n{\"y\": 1}\n[1, 2]\n{\"x\": {}}\n",
    );
    assert_eq!(lines.len(), 4);
    let err = |i: usize| lines[i]["error"].as_str().unwrap_or("").to_string();
    assert!(err(0).contains("duplicate key `r1`"), "{}", err(0));
    assert!(
        err(1).contains("unknown key `y`") && err(1).contains("`x` is missing"),
        "{}",
        err(1)
    );
    assert!(err(2).contains("got an array"), "{}", err(2));
    assert!(lines[3]["error"].is_null() && lines[3]["objective"].is_number());
}
