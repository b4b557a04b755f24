//! `kedopt check`: compare a run's optimum with a committed baseline (CI regression gate).
//! Exit 0 within tolerance; exit 3 with a table of what moved otherwise; exit 2 when the two
//! files do not come from the same study (unless `--allow-other-study`).

use std::path::Path;

use serde_json::Value;

use super::CliError;
use crate::results::{CheckTolerances, Tolerance};
use crate::run::constraints::default_tolerances;

/// `kedopt check --help`.
pub const ABOUT: &str = "\
Compare a run's optimum with a baseline results.json (exit 3 on a regression).

Both files must come from the same study (name and study-file sha256); otherwise check
refuses (exit 2) unless --allow-other-study, which compares with a loud warning.

Quantities and their tolerances:
  F and mass     |run - baseline| / |baseline|            (default 1e-6)
  certified F    the least f1 over the continuous workspace (docs/fidelity.md), as F
  stiffness      the optimum's least lateral stiffness at the tool over the workspace
                 (docs/model.md Sect. 8), as F, where the baseline has it
  Pareto fronts  every front point by its cap: F, certified F, mass; and the front's size
  design values  |run - baseline| / (upper - lower)       (default: the solver's final
                 radius rho_end, e.g. 1e-4; a fixed value: relative to the baseline value)
  status         equal
  evaluations    |run - baseline| <= 0                     (a deterministic run repeats them)
The tolerances, each with its reason, are stored in the baseline (`check_tolerances`, which
every results.json carries); a baseline written before has none and gets the same built-in
rules. --rtol overrides the F, mass and design tolerances.";

/// A results.json of a study that maximised the stiffness at the tool: its objective is K
/// [N/um] where others have F [Hz].
fn maximises_stiffness(v: &Value) -> bool {
    v["maximise"] == "stiffness"
}

/// The optimum of a results.json: (F, mass, design). A Pareto result gives its chosen point.
pub fn optimum(v: &Value) -> Option<(f64, f64, Vec<(String, f64)>)> {
    let (f, m, d) = match v.get("kind")?.as_str()? {
        "pareto" => {
            let c = v.get("chosen")?;
            (
                c.get("objective_hz")?.as_f64()?,
                c.get("mass_kg")?.get("total")?.as_f64()?,
                c.get("design")?,
            )
        }
        _ => (
            v.get("objective_hz")?.as_f64()?,
            v.get("mass_kg")?.as_f64()?,
            v.get("design")?,
        ),
    };
    let d = d
        .as_object()?
        .iter()
        .filter_map(|(k, x)| Some((k.clone(), x.as_f64()?)))
        .collect();
    Some((f, m, d))
}

fn read(path: &Path) -> Result<Value, CliError> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| CliError::Usage(format!("cannot read {}: {e}", path.display())))?;
    serde_json::from_str(&text)
        .map_err(|e| CliError::Usage(format!("{}: not a results.json ({e})", path.display())))
}

/// The certified F of a results.json's optimum (optimise: `optimum`; pareto: `chosen`).
pub fn certified(v: &Value) -> Option<f64> {
    let d = match v.get("kind")?.as_str()? {
        "pareto" => v.get("chosen")?,
        _ => v.get("optimum")?,
    };
    d.get("certified")?.get("certified_hz")?.as_f64()
}

/// The certified least lateral stiffness at the tool [N/um] of a results.json's optimum
/// (docs/model.md Sect. 8), where it has one.
pub fn certified_stiffness(v: &Value) -> Option<f64> {
    let d = match v.get("kind")?.as_str()? {
        "pareto" => v.get("chosen")?,
        _ => v.get("optimum")?,
    };
    d.get("stiffness")?
        .get("lateral_min")?
        .get("certified_n_per_um")?
        .as_f64()
}

/// One compared quantity.
#[derive(Clone, Debug, PartialEq)]
pub struct Row {
    pub quantity: String,
    pub baseline: String,
    pub run: String,
    /// The difference as the tolerance measures it.
    pub diff: f64,
    /// What `diff` is relative to ("baseline value", "variable range [lo, hi]", "absolute",
    /// "equal").
    pub relative_to: String,
    pub tolerance: f64,
    pub ok: bool,
}

/// The tolerances of the baseline (stored, or the built-in ones), and whether they were
/// stored.
pub fn tolerances(base: &Value) -> (CheckTolerances, bool) {
    if let Some(t) = base
        .get("check_tolerances")
        .and_then(|t| serde_json::from_value::<CheckTolerances>(t.clone()).ok())
    {
        return (t, true);
    }
    let solver = base
        .get("solver")
        .and_then(Value::as_str)
        .unwrap_or("trust-region");
    // Files written before stored their radius nowhere: the default rho_end.
    let rho_end = crate::optim::trust_region::TrSettings::default().rho_end;
    (default_tolerances(solver, Some(rho_end)), false)
}

/// The variables' ranges of a results.json (`variables`: name, lower, upper).
fn ranges(v: &Value) -> Vec<(String, f64, f64)> {
    v.get("variables")
        .and_then(Value::as_array)
        .map(|a| {
            a.iter()
                .filter_map(|x| {
                    Some((
                        x.get("name")?.as_str()?.to_string(),
                        x.get("lower")?.as_f64()?,
                        x.get("upper")?.as_f64()?,
                    ))
                })
                .collect()
        })
        .unwrap_or_default()
}

/// Compare `run` with `base` under `tol`.
pub fn compare(run: &Value, base: &Value, tol: &CheckTolerances) -> Result<Vec<Row>, String> {
    let (f1, m1, d1) = optimum(run)
        .ok_or("the run's results.json has no optimum (objective_hz, mass_kg, design)")?;
    let (f0, m0, d0) =
        optimum(base).ok_or("the baseline has no optimum (objective_hz, mass_kg, design)")?;
    let rel = |a: f64, b: f64| {
        if a == b {
            0.0
        } else {
            (a - b).abs() / b.abs()
        }
    };
    let num = |name: &str, b: f64, r: f64, t: &Tolerance| {
        let d = rel(r, b);
        Row {
            quantity: name.into(),
            baseline: format!("{b:.9}"),
            run: format!("{r:.9}"),
            diff: d,
            relative_to: "baseline value".into(),
            tolerance: t.value,
            ok: d <= t.value,
        }
    };
    let stiff = maximises_stiffness;
    if stiff(run) != stiff(base) {
        return Err(
            "the run and the baseline maximise different quantities (`[optimise] maximise`)".into(),
        );
    }
    let objective = if stiff(base) {
        "K (least lateral stiffness) [N/um]"
    } else {
        "F [Hz]"
    };
    let mut rows = vec![
        num(objective, f0, f1, &tol.objective_hz),
        num("mass [kg]", m0, m1, &tol.mass_kg),
    ];
    // The certified F (the least f1 over the continuous workspace, docs/fidelity.md), where
    // the baseline has one: the frequency a designer is promised, gated like F.
    if let Some(c0) = certified(base) {
        let c1 = certified(run).unwrap_or(f64::NAN);
        let mut row = num("certified F [Hz]", c0, c1, &tol.objective_hz);
        row.ok = row.ok && c1.is_finite();
        rows.push(row);
    }
    // The optimum's least lateral stiffness at the tool over the workspace, where the baseline
    // has one: a design change that keeps F but softens the tool is a regression too. It
    // follows the design, so F's relative tolerance applies.
    if let Some(k0) = certified_stiffness(base) {
        let k1 = certified_stiffness(run).unwrap_or(f64::NAN);
        let mut row = num("least lateral stiffness [N/um]", k0, k1, &tol.objective_hz);
        row.ok = row.ok && k1.is_finite();
        rows.push(row);
    }
    let mut vars = ranges(base);
    if vars.is_empty() {
        vars = ranges(run);
    }
    for (k, v0) in &d0 {
        let v1 = d1
            .iter()
            .find(|(k1, _)| k1 == k)
            .map(|x| x.1)
            .unwrap_or(f64::NAN);
        let row = match vars.iter().find(|(n, _, _)| n == k) {
            Some((_, lo, hi)) => {
                let d = if v1 == *v0 {
                    0.0
                } else {
                    (v1 - v0).abs() / (hi - lo)
                };
                Row {
                    quantity: k.clone(),
                    baseline: format!("{v0:.9}"),
                    run: format!("{v1:.9}"),
                    diff: d,
                    relative_to: format!("variable range [{lo}, {hi}]"),
                    tolerance: tol.design.value,
                    ok: d <= tol.design.value,
                }
            }
            // A fixed value: it should not move at all.
            None => num(k, *v0, v1, &tol.objective_hz),
        };
        rows.push(row);
    }
    // A Pareto front: every point, matched by its cap (the chosen one is one of them): F,
    // certified F, mass, and the front's size.
    if let Some(b) = base.get("front").and_then(Value::as_array) {
        let r = run.get("front").and_then(Value::as_array);
        let n1 = r.map_or(0, |r| r.len());
        rows.push(Row {
            quantity: "front points".into(),
            baseline: b.len().to_string(),
            run: n1.to_string(),
            diff: (n1 as f64 - b.len() as f64).abs(),
            relative_to: "absolute".into(),
            tolerance: 0.0,
            ok: n1 == b.len(),
        });
        let num_of = |p: &Value, k: &str| -> f64 {
            match k {
                "certified_hz" => p.get(k).and_then(Value::as_f64),
                "mass_kg" => p
                    .get(k)
                    .and_then(|m| m.get("total").and_then(Value::as_f64).or(m.as_f64())),
                _ => p.get(k).and_then(Value::as_f64),
            }
            .unwrap_or(f64::NAN)
        };
        for q in b {
            let cap = num_of(q, "cap_kg");
            let p = r.and_then(|r| {
                r.iter()
                    .find(|p| (num_of(p, "cap_kg") - cap).abs() <= 1e-9 * cap.abs().max(1.0))
            });
            for (key, label, t) in [
                ("objective_hz", "F [Hz]", &tol.objective_hz),
                ("certified_hz", "certified F [Hz]", &tol.objective_hz),
                ("mass_kg", "mass [kg]", &tol.mass_kg),
            ] {
                let v0 = num_of(q, key);
                if !v0.is_finite() {
                    continue;
                }
                let v1 = p.map_or(f64::NAN, |p| num_of(p, key));
                let mut row = num(&format!("front at {cap:.3} kg: {label}"), v0, v1, t);
                row.ok = row.ok && v1.is_finite();
                rows.push(row);
            }
        }
    }
    if let Some(s0) = base.get("status").and_then(Value::as_str) {
        let s1 = run
            .get("status")
            .and_then(Value::as_str)
            .unwrap_or("(none)");
        rows.push(Row {
            quantity: "status".into(),
            baseline: s0.into(),
            run: s1.into(),
            diff: if s0 == s1 { 0.0 } else { 1.0 },
            relative_to: "equal".into(),
            tolerance: 0.0,
            ok: s0 == s1,
        });
    }
    if let Some(e0) = base.get("evaluations").and_then(Value::as_u64) {
        let e1 = run.get("evaluations").and_then(Value::as_u64);
        let d = e1.map_or(f64::INFINITY, |e1| (e1 as f64 - e0 as f64).abs());
        rows.push(Row {
            quantity: "evaluations".into(),
            baseline: e0.to_string(),
            run: e1.map_or("(none)".into(), |e| e.to_string()),
            diff: d,
            relative_to: "absolute".into(),
            tolerance: tol.evaluations.value,
            ok: d <= tol.evaluations.value,
        });
    }
    Ok(rows)
}

/// The study a results.json comes from: (name, sha256).
fn study_of(v: &Value) -> (Option<String>, Option<String>) {
    let p = v.get("provenance");
    let name = p
        .and_then(|p| p.get("study"))
        .and_then(Value::as_str)
        .map(str::to_string);
    let sha = p
        .and_then(|p| p.get("study_sha256"))
        .or_else(|| v.get("study_sha256"))
        .and_then(Value::as_str)
        .map(str::to_string);
    (name, sha)
}

/// Why the two files do not come from the same study, if they do not.
pub fn other_study(run: &Value, base: &Value) -> Option<String> {
    let (n1, s1) = study_of(run);
    let (n0, s0) = study_of(base);
    if n0 != n1 {
        return Some(format!(
            "the baseline comes from study `{}`, the run from study `{}`",
            n0.as_deref().unwrap_or("(unnamed)"),
            n1.as_deref().unwrap_or("(unnamed)")
        ));
    }
    if s0 != s1 {
        return Some(format!(
            "the study file changed: the baseline was run from sha256 {}, the run from sha256 {}",
            s0.as_deref().unwrap_or("(none)"),
            s1.as_deref().unwrap_or("(none)")
        ));
    }
    None
}

pub fn check(
    dir: &Path,
    baseline: &Path,
    rtol: Option<f64>,
    allow_other_study: bool,
) -> Result<(), CliError> {
    if let Some(r) = rtol {
        if !(r >= 0.0 && r.is_finite()) {
            return Err(CliError::Usage(format!(
                "--rtol {r}: must be a non-negative number"
            )));
        }
    }
    let run_path = if dir.is_dir() {
        dir.join("results.json")
    } else {
        dir.to_path_buf()
    };
    let (run, base) = (read(&run_path)?, read(baseline)?);
    if let Some(why) = other_study(&run, &base) {
        if !allow_other_study {
            return Err(CliError::Usage(format!(
                "{} and {} do not come from the same study: {why}. Comparing them would gate nothing; \
                 re-bless the baseline from this study, or pass --allow-other-study to compare anyway",
                run_path.display(),
                baseline.display()
            )));
        }
        eprintln!("WARNING: {why}; comparing anyway (--allow-other-study): differences may come from the study, not the code");
    }
    let (mut tol, stored) = tolerances(&base);
    if let Some(r) = rtol {
        for t in [&mut tol.objective_hz, &mut tol.mass_kg, &mut tol.design] {
            t.value = r;
            t.why = "--rtol on the command line".into();
        }
    }
    // (a stiffness baseline's objective is K [N/um], compared by the same relative rule)
    let objective = if maximises_stiffness(&base) { "K" } else { "F" };
    eprintln!(
        "tolerances ({}):\n  {objective}     {:e} of the baseline value: {}\n  mass  {:e} of the baseline value: {}\n  design values  {:e} of the variable's range: {}\n  evaluations  {} (absolute): {}\n  status  equal",
        if stored { "stored in the baseline" } else { "built-in: the baseline stores none" },
        tol.objective_hz.value,
        tol.objective_hz.why,
        tol.mass_kg.value,
        tol.mass_kg.why,
        tol.design.value,
        tol.design.why,
        tol.evaluations.value,
        tol.evaluations.why
    );
    let rows = compare(&run, &base, &tol).map_err(CliError::Usage)?;
    let bad: Vec<&Row> = rows.iter().filter(|r| !r.ok).collect();
    if bad.is_empty() {
        println!(
            "ok: {} matches {} within its tolerances ({} quantities)",
            run_path.display(),
            baseline.display(),
            rows.len()
        );
        return Ok(());
    }
    let mut s = format!(
        "regression: {} differs from {} beyond its tolerances:\n\n",
        run_path.display(),
        baseline.display()
    );
    s.push_str(&regression_table(&bad));
    s.push_str(
        "\nIf the change is intended, re-bless the baseline (see README, \"CI regression gate\").",
    );
    Err(CliError::Regression(s))
}

/// The failed rows as a table, the quantity column as wide as its longest name (a fixed
/// width misaligned "certified F [Hz]" and the front points' names).
fn regression_table(bad: &[&Row]) -> String {
    let w = bad
        .iter()
        .map(|r| r.quantity.chars().count())
        .chain(["quantity".len()])
        .max()
        .unwrap_or(8);
    let mut s = format!(
        "  {:<w$} {:>16} {:>16} {:>12} {:>10}  relative to\n",
        "quantity", "baseline", "run", "difference", "tolerance"
    );
    for r in bad {
        s.push_str(&format!(
            "  {:<w$} {:>16} {:>16} {:>12.3e} {:>10.1e}  {}\n",
            r.quantity, r.baseline, r.run, r.diff, r.tolerance, r.relative_to
        ));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    /// Issue 20 item 11: every column of the regression table starts at one place whatever
    /// the quantity's name.
    #[test]
    fn regression_table_columns_align() {
        let row = |q: &str| Row {
            quantity: q.into(),
            baseline: "1.000000000".into(),
            run: "0.980000000".into(),
            diff: 0.02,
            relative_to: "baseline value".into(),
            tolerance: 1e-6,
            ok: false,
        };
        let rows = [
            row("F [Hz]"),
            row("certified F [Hz]"),
            row("30.000 kg: certified F [Hz]"),
        ];
        let refs: Vec<&Row> = rows.iter().collect();
        let t = regression_table(&refs);
        let starts: Vec<usize> = t
            .lines()
            .skip(1)
            .map(|l| l.find("1.000000000").unwrap())
            .collect();
        assert!(starts.windows(2).all(|w| w[0] == w[1]), "{t}");
        let head = t.lines().next().unwrap();
        let base_end = head.find("baseline").unwrap() + "baseline".len();
        assert_eq!(base_end, starts[0] + "1.000000000".len(), "{t}");
    }

    fn result(study: &str, sha: &str, f: f64, w: f64, evals: u64) -> Value {
        json!({
            "kind": "optimise", "provenance": {"study": study, "study_sha256": sha},
            "solver": "trust-region", "status": "Converged", "evaluations": evals,
            "objective_hz": f, "mass_kg": 22.0,
            "design": {"link.w": w, "r1": 0.06},
            "variables": [{"name": "link.w", "lower": 0.0095, "upper": 0.038, "start": 0.019, "optimum": w}],
        })
    }

    /// Design values are measured against the variable's range at the solver's resolution
    /// (rho_end = 1e-4 of 0.0285 m is 2.85e-6 m), not relative to the value at 1e-6.
    #[test]
    fn design_values_are_compared_relative_to_their_range() {
        let base = result("ci", "a", 100.0, 0.02, 40);
        let (tol, stored) = tolerances(&base);
        assert!(!stored);
        assert_eq!(tol.design.value, 1e-4);
        let near = result("ci", "a", 100.0, 0.02 + 2e-6, 40);
        let rows = compare(&near, &base, &tol).unwrap();
        let w = rows.iter().find(|r| r.quantity == "link.w").unwrap();
        assert!(w.ok && w.relative_to.starts_with("variable range"), "{w:?}");
        let far = result("ci", "a", 100.0, 0.02 + 4e-6, 40);
        assert!(
            !compare(&far, &base, &tol)
                .unwrap()
                .iter()
                .find(|r| r.quantity == "link.w")
                .unwrap()
                .ok
        );
        // A fixed value must not move.
        let r1 = rows.iter().find(|r| r.quantity == "r1").unwrap();
        assert!(r1.ok && r1.relative_to == "baseline value");
    }

    /// The optimum's certified least lateral stiffness at the tool is gated where the
    /// baseline has it: 2 % softer fails, and a run that lost it fails.
    #[test]
    fn the_optimum_stiffness_is_compared() {
        let mut base = result("ci", "a", 100.0, 0.02, 40);
        base["optimum"] = json!({"stiffness": {"lateral_min": {"certified_n_per_um": 12.5}}});
        let (tol, _) = tolerances(&base);
        let row = |run: &Value| {
            compare(run, &base, &tol)
                .unwrap()
                .into_iter()
                .find(|r| r.quantity == "least lateral stiffness [N/um]")
                .unwrap()
        };
        assert!(row(&base).ok);
        let mut softer = base.clone();
        softer["optimum"]["stiffness"]["lateral_min"]["certified_n_per_um"] = json!(12.25);
        assert!(!row(&softer).ok);
        let mut lost = base.clone();
        lost["optimum"] = json!({});
        assert!(!row(&lost).ok);
        // a baseline without it gates nothing more
        let plain = result("ci", "a", 100.0, 0.02, 40);
        assert!(compare(&base, &plain, &tol)
            .unwrap()
            .iter()
            .all(|r| r.quantity != "least lateral stiffness [N/um]"));
    }

    #[test]
    fn status_and_evaluation_count_are_compared() {
        let base = result("ci", "a", 100.0, 0.02, 40);
        let (tol, _) = tolerances(&base);
        let mut run = result("ci", "a", 100.0, 0.02, 42);
        run["status"] = json!("BudgetExhausted");
        let rows = compare(&run, &base, &tol).unwrap();
        let bad: Vec<&str> = rows
            .iter()
            .filter(|r| !r.ok)
            .map(|r| r.quantity.as_str())
            .collect();
        assert_eq!(bad, ["status", "evaluations"]);
    }

    #[test]
    fn tolerances_stored_in_the_baseline_are_used() {
        let mut base = result("ci", "a", 100.0, 0.02, 40);
        let mut t = default_tolerances("trust-region", Some(1e-4));
        t.evaluations.value = 5.0;
        base["check_tolerances"] = serde_json::to_value(&t).unwrap();
        let (got, stored) = tolerances(&base);
        assert!(stored && got.evaluations.value == 5.0);
        let run = result("ci", "a", 100.0, 0.02, 42);
        assert!(compare(&run, &base, &got).unwrap().iter().all(|r| r.ok));
    }

    #[test]
    fn a_baseline_from_another_study_is_named() {
        let base = result("ci", "a", 100.0, 0.02, 40);
        assert!(other_study(&result("ci", "a", 1.0, 0.02, 1), &base).is_none());
        let w = other_study(&result("optimise", "a", 1.0, 0.02, 1), &base).unwrap();
        assert!(
            w.contains("study `ci`") && w.contains("study `optimise`"),
            "{w}"
        );
        let w = other_study(&result("ci", "b", 1.0, 0.02, 1), &base).unwrap();
        assert!(w.contains("sha256 a") && w.contains("sha256 b"), "{w}");
    }

    /// A Pareto result is gated point by point, not only at its chosen point: two front
    /// points 2 % lower (the chosen one untouched) fail, a missing point fails, an unchanged
    /// front passes.
    #[test]
    fn every_front_point_is_compared() {
        let point = |cap: f64, f: f64| {
            json!({"cap_kg": cap, "objective_hz": f, "certified_hz": f - 0.5,
                   "mass_kg": {"total": cap}, "design": {"r1": 0.06}})
        };
        let front = |fs: &[f64]| -> Value {
            json!({
                "kind": "pareto",
                "chosen": {"objective_hz": fs[1], "mass_kg": {"total": 22.0}, "design": {"r1": 0.06}},
                "front": [point(14.0, fs[0]), point(22.0, fs[1]), point(30.0, fs[2])],
            })
        };
        let base = front(&[75.0, 180.0, 245.0]);
        let tol = default_tolerances("trust-region", Some(1e-4));
        let bad = |rows: Vec<Row>| rows.into_iter().filter(|r| !r.ok).count();
        assert_eq!(bad(compare(&base, &base, &tol).unwrap()), 0);
        let lower = front(&[75.0 * 0.98, 180.0, 245.0 * 0.98]);
        let rows = compare(&lower, &base, &tol).unwrap();
        let failed: Vec<String> = rows
            .iter()
            .filter(|r| !r.ok)
            .map(|r| r.quantity.clone())
            .collect();
        assert!(
            failed.iter().any(|q| q.contains("14.000 kg: F")),
            "{failed:?}"
        );
        assert!(
            failed.iter().any(|q| q.contains("30.000 kg: certified F")),
            "{failed:?}"
        );
        assert!(!failed.iter().any(|q| q.contains("22.000")), "{failed:?}");
        let mut short = base.clone();
        short["front"].as_array_mut().unwrap().pop();
        let failed: Vec<String> = compare(&short, &base, &tol)
            .unwrap()
            .into_iter()
            .filter(|r| !r.ok)
            .map(|r| r.quantity)
            .collect();
        assert!(failed.contains(&"front points".to_string()), "{failed:?}");
        assert!(
            failed.iter().any(|q| q.contains("30.000 kg: F")),
            "{failed:?}"
        );
    }
}
