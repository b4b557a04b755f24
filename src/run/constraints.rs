//! The study's constraints at a design, for the reports: the mass cap, every
//! `[[optimise.linear]]` constraint and the geometry rules, each as `expression <= upper` in
//! study keys, with its value and slack at the baseline and at the optimum; and the reasons,
//! in words, why a design (the baseline) is infeasible for the study's problem.

use crate::ked::KedProblem;
use crate::mechanism::Design;
use crate::optim::evaluator::{LINEAR_TOL, MASS_RTOL};
use crate::results::ConstraintRow;
use crate::study::Study;

/// One constraint `sum terms * design <= upper` (the mass cap has no terms).
struct Constraint {
    name: String,
    kind: &'static str,
    terms: Vec<(String, f64)>,
    upper: f64,
    strict: bool,
    unit: &'static str,
}

impl Constraint {
    fn value(&self, d: &Design) -> f64 {
        if self.kind == "mass" {
            return d.mass();
        }
        self.terms
            .iter()
            .map(|(k, a)| a * d.get(k).unwrap_or(f64::NAN))
            .sum()
    }

    /// The value breaks the bound (beyond the evaluator's tolerance).
    fn broken(&self, v: f64) -> bool {
        let tol = if self.kind == "mass" {
            MASS_RTOL * self.upper.abs()
        } else {
            LINEAR_TOL * (1.0 + self.upper.abs())
        };
        !(v <= self.upper + tol)
    }

    fn expression(&self) -> String {
        if self.kind == "mass" {
            return "beams + plates".into();
        }
        let mut s = String::new();
        for (i, (k, a)) in self.terms.iter().enumerate() {
            let (sign, m) = if *a < 0.0 { ("-", -a) } else { ("+", *a) };
            if i == 0 {
                if sign == "-" {
                    s.push('-');
                }
            } else {
                s.push_str(&format!(" {sign} "));
            }
            if m != 1.0 {
                s.push_str(&format!("{m} "));
            }
            s.push_str(k);
        }
        s
    }
}

/// The study's constraints with the mass cap `cap`.
fn constraints(study: &Study, cap: f64) -> Vec<Constraint> {
    let mut out = vec![Constraint {
        name: "total mass".into(),
        kind: "mass",
        terms: vec![],
        upper: cap,
        strict: false,
        unit: "kg",
    }];
    if let Some(o) = &study.file.optimise {
        out.extend(o.linear.iter().map(|l| Constraint {
            name: l.name.clone(),
            kind: "linear",
            terms: l.terms.iter().map(|(k, a)| (k.clone(), *a)).collect(),
            upper: l.upper,
            strict: false,
            unit: "m",
        }));
    }
    if study
        .file
        .optimise
        .as_ref()
        .is_some_and(|o| o.min_slenderness.is_some())
    {
        out.extend(
            KedProblem::from_study(study)
                .slenderness_rules()
                .into_iter()
                .map(|(name, terms, upper)| Constraint {
                    name,
                    kind: "slenderness",
                    terms: terms.iter().map(|(k, a)| (k.to_string(), *a)).collect(),
                    upper,
                    strict: false,
                    unit: "m",
                }),
        );
    }
    out.extend(
        study
            .design()
            .geometry_rules()
            .into_iter()
            .map(|(name, terms, upper)| {
                // The rules written `< 0` are stored as `<= -1e-9`.
                let strict = upper < 0.0 && upper > -1e-6;
                Constraint {
                    name: name.to_string(),
                    kind: "geometry",
                    terms: terms.iter().map(|(k, a)| (k.to_string(), *a)).collect(),
                    upper: if strict { 0.0 } else { upper },
                    strict,
                    unit: "m",
                }
            }),
    );
    out
}

/// Every constraint of the study (mass cap `cap`) at `baseline` and at `optimum`.
pub fn constraint_rows(
    study: &Study,
    cap: f64,
    baseline: &Design,
    optimum: &Design,
) -> Vec<ConstraintRow> {
    constraints(study, cap)
        .into_iter()
        .map(|c| {
            let (b, o) = (c.value(baseline), c.value(optimum));
            ConstraintRow {
                expression: c.expression(),
                name: c.name,
                kind: c.kind.to_string(),
                unit: c.unit.to_string(),
                upper: c.upper,
                strict: c.strict,
                baseline_value: b,
                baseline_slack: c.upper - b,
                optimum_value: o,
                optimum_slack: c.upper - o,
            }
        })
        .collect()
}

/// Why `d` is infeasible for `problem` with the mass cap `cap`: each free variable outside
/// its bounds, each broken constraint (with its value and by how much), an impossible
/// geometry. Empty when `d` is feasible.
pub fn violations(study: &Study, problem: &KedProblem, cap: f64, d: &Design) -> Vec<String> {
    let mut out = Vec::new();
    for (i, k) in problem.keys.iter().enumerate() {
        let v = d.get(k).unwrap_or(f64::NAN);
        let (lo, hi) = (problem.lower[i], problem.upper[i]);
        if !(v >= lo && v <= hi) {
            out.push(format!("`{k}` = {v} is outside its bounds [{lo}, {hi}]"));
        }
    }
    for c in constraints(study, cap) {
        let v = c.value(d);
        if c.kind != "geometry" && c.broken(v) {
            out.push(if c.kind == "mass" {
                format!(
                    "total mass {v:.3} kg is over the cap of {:.3} kg (by {:.3} kg)",
                    c.upper,
                    v - c.upper
                )
            } else {
                format!(
                    "`{}`: {} = {v:.6} m is above its bound {} m (by {:.6} m)",
                    c.name,
                    c.expression(),
                    c.upper,
                    v - c.upper
                )
            });
        }
    }
    match d.check_geometry() {
        // the error names itself: "impossible geometry: ..."
        Err(e) => out.push(e.to_string()),
        Ok(()) => {
            let x: Vec<f64> = problem
                .keys
                .iter()
                .map(|k| d.get(k).unwrap_or(f64::NAN))
                .collect();
            if let Err(e) = problem.clearance.check(&x, d) {
                out.push(e);
            }
        }
    }
    out
}

/// The tolerances of `kedopt check` for a run of `study` (see [`default_tolerances`]).
pub fn check_tolerances(study: &Study) -> crate::results::CheckTolerances {
    let o = study.file.optimise.as_ref();
    let solver = o.map_or("trust-region", |o| o.solver.as_str());
    let rho_end = o.map(|o| o.trust_region.rho_end);
    default_tolerances(solver, rho_end)
}

/// The built-in tolerances, each with its reason. Runs are deterministic for their seed, so
/// F and the mass may differ only by round-off between machines and compilers; a design
/// value is resolved only to the solver's final radius (`rho_end`, in variables scaled to
/// [0, 1] by their bounds), so a value within that share of its range is the same optimum;
/// the evaluation count and the status must be equal (a different count is a changed run).
pub fn default_tolerances(solver: &str, rho_end: Option<f64>) -> crate::results::CheckTolerances {
    use crate::results::{CheckTolerances, Tolerance};
    let tr = solver.starts_with("tr") || solver.starts_with("trust");
    let (of_range, why) = match (tr, rho_end) {
        (true, Some(r)) => (
            r,
            format!("the solver's resolution: `{solver}` stops at the trust radius rho_end = {r} in variables scaled to [0, 1] by their bounds"),
        ),
        _ => (
            1e-3,
            format!("`{solver}` has no final radius; 0.1 % of the range is well below any design change that matters and above its last simplex or swarm steps"),
        ),
    };
    CheckTolerances {
        objective_hz: Tolerance {
            value: 1e-6,
            relative_to: "baseline value".into(),
            why: "runs are deterministic for their seed: only round-off (far below 1e-6 of F) may differ between machines".into(),
        },
        mass_kg: Tolerance {
            value: 1e-6,
            relative_to: "baseline value".into(),
            why: "the mass is an explicit function of the design; with the cap active it sits on the cap to the evaluator's tolerance".into(),
        },
        design: Tolerance {
            value: of_range,
            relative_to: "variable range".into(),
            why,
        },
        evaluations: Tolerance {
            value: 0.0,
            relative_to: "absolute".into(),
            why: "a deterministic run repeats its evaluations exactly; another count means the solver took another path".into(),
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn study(extra: &str) -> Study {
        let src = format!(
            "[study]\nname = \"c\"\nkind = \"optimise\"\n[optimise]\nmass_max_kg = 21.0\n\
             [optimise.variables]\n\"link.h\" = {{ lower = 0.013, upper = 0.052 }}\n\
             \"link.w\" = {{ lower = 0.0095, upper = 0.038 }}\n{extra}"
        );
        Study::from_source("c.toml", &src).unwrap()
    }

    /// A linear constraint the Table 1 links break (h - 4 w = 0.026 - 0.076 < 0 holds; h - w
    /// = 0.007 > 0 does not) and a cap below the Table 1 mass (22.318 kg > 20 kg): both are
    /// rows with their values and slacks, and both are reasons the baseline is infeasible.
    #[test]
    fn a_baseline_over_the_cap_and_a_broken_linear_constraint_are_both_reported() {
        let s = study(
            "[[optimise.linear]]\nname = \"square links\"\nterms = { \"link.h\" = 1.0, \"link.w\" = -1.0 }\nupper = 0.0\n",
        );
        let d = s.design().clone();
        let rows = constraint_rows(&s, 20.0, &d, &d);
        let names: Vec<&str> = rows.iter().map(|r| r.name.as_str()).collect();
        assert_eq!(names[..2], ["total mass", "square links"]);
        assert_eq!(rows.len(), 2 + d.geometry_rules().len());
        assert_eq!(rows[1].expression, "link.h - link.w");
        assert!((rows[1].baseline_value - 0.007).abs() < 1e-12);
        assert!((rows[1].baseline_slack + 0.007).abs() < 1e-12);
        assert!((rows[0].baseline_slack - (20.0 - d.mass())).abs() < 1e-12);
        let p = KedProblem::from_study(&s);
        let v = violations(&s, &p, 20.0, &d);
        assert_eq!(v.len(), 2, "{v:?}");
        assert!(
            v[0].contains("22.318 kg is over the cap of 20.000 kg"),
            "{v:?}"
        );
        assert!(
            v[1].contains("`square links`") && v[1].contains("by 0.007"),
            "{v:?}"
        );
        assert!(violations(&s, &p, 25.0, &d.clone()).len() == 1);
    }

    /// The geometry rules read as the user would write them: `0.5 link.w + 0.5 b_short.w <=
    /// c_b`, and the strict ones `< 0`.
    #[test]
    fn geometry_rules_are_written_in_study_keys() {
        let s = study("");
        let d = s.design().clone();
        let rows = constraint_rows(&s, 25.0, &d, &d);
        let g: Vec<&ConstraintRow> = rows.iter().filter(|r| r.kind == "geometry").collect();
        assert_eq!(g[0].expression, "0.5 link.w + 0.5 b_short.w");
        assert_eq!(g[1].expression, "0.5 a_cross.w + 0.5 b_long.w - r2");
        assert!(g[1].strict && g[1].upper == 0.0);
        assert!(g.iter().all(|r| r.baseline_slack > 0.0));
    }
}
