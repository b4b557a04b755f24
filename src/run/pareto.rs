//! A Pareto study: the mass cap swept, each cap warm-started from its neighbour's optimum,
//! all caps sharing one evaluation cache; the front, and the front point nearest the study's
//! reference mass analysed beside the study's design.

use super::constraints::{check_tolerances, constraint_rows, violations};
use super::design::{design_map, design_report};
use super::solve::{convergence, make_solver, run_solver};
use super::{objective_name, provenance, Context, Finished, RunError};
use crate::ked::KedProblem;
use crate::optim::{Problem, Record};
use crate::results::{CapRun, FrontPoint, ParetoResults, VariableRow};
use crate::study::Study;

/// Run a Pareto study.
pub fn run(study: &Study, ctx: &Context) -> Result<Finished<ParetoResults>, RunError> {
    let o = study.file.optimise.as_ref().expect("validated");
    let p = study.file.pareto.as_ref().expect("validated");
    let base_problem = KedProblem::from_study(study).with_executor(ctx.executor.clone());
    let caps: Vec<f64> = p
        .caps()
        .into_iter()
        .filter(|&c| c >= base_problem.min_mass())
        .collect();
    if caps.is_empty() {
        return Err(RunError::Study(format!(
            "{}: every mass cap ({:.3} .. {:.3} kg) is below the lightest design the bounds allow ({:.3} kg)",
            study.path.display(),
            p.mass_min_kg,
            p.mass_max_kg,
            base_problem.min_mass()
        )));
    }
    let names = base_problem.names();
    let poses = base_problem.poses.len();
    let replayed = ctx
        .monitor
        .open(&names, poses, base_problem.constraint_count(poses))?;
    let solver = make_solver(&o.solver, &o.trust_region)?;
    ctx.monitor.note(&format!(
        "pareto `{}`: {} caps from {:.2} to {:.2} kg, {} evaluations each, {} variables, {poses} poses",
        study.name(),
        caps.len(),
        caps[0],
        caps[caps.len() - 1],
        p.budget_per_cap,
        names.len()
    ));
    let t0 = std::time::Instant::now();
    let mut all: Vec<Record> = Vec::new();
    let mut runs = Vec::new();
    let mut start = base_problem.start.clone();
    for (k, &cap) in caps.iter().enumerate() {
        if ctx.interrupted() {
            break;
        }
        let mut problem = base_problem.clone();
        problem.mass_max = cap;
        problem.start = start.clone();
        let label = format!("cap {cap:.2} kg ({}/{})", k + 1, caps.len());
        let out = run_solver(
            ctx,
            &problem,
            solver.as_ref(),
            study.file.study.seed,
            p.budget_per_cap,
            all.clone(),
            &replayed,
            k,
            &label,
        );
        // This run's own records: those not already in `all`.
        let own: Vec<Record> = out.history[out.own_from..].to_vec();
        let best = out.outcome.best.clone().map(|b| FrontPoint {
            cap_kg: cap,
            mass_kg: b.mass,
            objective_hz: b.objective.unwrap_or(f64::NAN),
            design: design_map(&problem.design(&b.x)),
            status: out.outcome.status,
            evaluations: own.iter().filter(|r| r.was_evaluated()).count(),
            certified_hz: None,
            clearance_m: None,
            stiffness_min_n_per_um: problem.floors.least_stiffness(&b.constraints),
        });
        if let Some(b) = &out.outcome.best {
            start = b.x.clone();
            ctx.monitor.note(&format!(
                "cap {cap:.2} kg: F = {:.3} Hz at {:.3} kg ({})",
                b.objective.unwrap_or(f64::NAN),
                b.mass,
                out.outcome.status
            ));
        }
        runs.push(CapRun {
            cap_kg: cap,
            status: out.outcome.status,
            evaluations: own.iter().filter(|r| r.was_evaluated()).count(),
            wall_s: out.wall_s,
            convergence: convergence(&own),
            best,
        });
        all.extend(own);
    }
    let interrupted = ctx.interrupted();
    let c = base_problem.clearance.cost();
    ctx.monitor.note(&format!(
        "clearance constraint: {} workspace tests in {:.3} s, {} row evaluations in {:.3} s ({:.1} % of the {:.1} s for all caps; summed over the threads)",
        c.searches,
        c.search_s,
        c.row_calls,
        c.rows_s,
        100.0 * (c.search_s + c.rows_s) / t0.elapsed().as_secs_f64(),
        t0.elapsed().as_secs_f64()
    ));
    let mut front = non_dominated(runs.iter().filter_map(|r| r.best.clone()).collect());
    // The frequency each front point holds over the continuous workspace (for the worst-case
    // objective, whose value the grid can overstate).
    if matches!(base_problem.aggregate, crate::optim::Aggregate::Min) {
        for p in front.iter_mut() {
            // the grid f1 of this design, as its cap's run evaluated it
            let x: Vec<f64> = names.iter().map(|n| p.design[n]).collect();
            let rec = all
                .iter()
                .find(|r| r.x == x)
                .expect("a front point is an evaluated record");
            let (c, _) = super::refine::certify_record(study, &base_problem, rec)
                .map_err(RunError::analysis("a front point cannot be certified"))?;
            p.certified_hz = Some(c.certified_hz);
        }
    }
    // Every front point's least clearance over the continuous workspace, every rule pair
    // refined (as the reports' clearance tables are).
    for p in front.iter_mut() {
        let x: Vec<f64> = names.iter().map(|n| p.design[n]).collect();
        let d = base_problem.design(&x);
        p.clearance_m = d.check_geometry().ok().and_then(|_| {
            crate::mechanism::clearance::least(&base_problem.clearance.search.all_pairs(&d))
                .map(|m| m.clearance)
        });
    }
    let evaluated = || {
        all.iter()
            .filter(|r| r.was_evaluated() && r.error.is_none() && r.objective.is_some())
    };
    let cloud: Vec<(f64, f64)> = evaluated()
        .filter_map(|r| r.objective.map(|f| (r.mass, f)))
        .collect();
    let cloud_over_cap = evaluated().filter(|r| !r.feasible).count();
    let Some(nearest) = front
        .iter()
        .min_by(|a, b| {
            (a.mass_kg - base_problem.mass_max)
                .abs()
                .total_cmp(&(b.mass_kg - base_problem.mass_max).abs())
        })
        .cloned()
    else {
        return Err(if interrupted {
            RunError::Interrupted("no cap finished; ".into())
        } else {
            RunError::Failed("no cap found a feasible design".into())
        });
    };
    let baseline = design_report(study, &base_problem, study.design())
        .map_err(RunError::analysis("the study's design cannot be analysed"))?;
    let mut chosen_design = study.design().clone();
    for (k, v) in &nearest.design {
        chosen_design.set(k, *v).expect("known key");
    }
    let chosen = design_report(study, &base_problem, &chosen_design).map_err(
        RunError::analysis("the chosen optimum cannot be re-analysed"),
    )?;
    let prov = provenance(study);
    let results = ParetoResults {
        kind: "pareto".into(),
        version: prov.version.clone(),
        seed: prov.seed,
        study_sha256: prov.study_sha256.clone(),
        provenance: prov,
        solver: solver.name().to_string(),
        objective: objective_name(study),
        front,
        evaluations: all.iter().filter(|r| r.was_evaluated()).count(),
        wall_s: t0.elapsed().as_secs_f64(),
        runs,
        cloud,
        baseline,
        chosen,
        cloud_over_cap: Some(cloud_over_cap),
        f1_min_hz: base_problem.floors.f1_min_hz,
        stiffness_min_n_per_um: base_problem.floors.stiffness_min_n_per_um,
        variables: names
            .iter()
            .enumerate()
            .map(|(i, n)| VariableRow {
                name: n.clone(),
                lower: base_problem.lower[i],
                upper: base_problem.upper[i],
                start: base_problem.start[i],
                optimum: chosen_design.get(n).unwrap_or(f64::NAN),
            })
            .collect(),
        constraints: constraint_rows(study, nearest.cap_kg, study.design(), &chosen_design),
        baseline_violations: violations(study, &base_problem, nearest.cap_kg, study.design()),
        check_tolerances: Some(check_tolerances(study)),
    };
    Ok(Finished {
        results,
        interrupted,
    })
}

/// Non-dominated subset (maximise F, minimise mass), ascending in mass.
pub fn non_dominated(mut pts: Vec<FrontPoint>) -> Vec<FrontPoint> {
    pts.sort_by(|a, b| {
        a.mass_kg
            .total_cmp(&b.mass_kg)
            .then(b.objective_hz.total_cmp(&a.objective_hz))
    });
    let mut out: Vec<FrontPoint> = Vec::new();
    for p in pts {
        if out.last().is_none_or(|l| p.objective_hz > l.objective_hz) {
            out.push(p);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::optim::Status;
    use std::collections::BTreeMap;

    fn pt(m: f64, f: f64) -> FrontPoint {
        FrontPoint {
            cap_kg: m,
            mass_kg: m,
            objective_hz: f,
            design: BTreeMap::new(),
            status: Status::Converged,
            evaluations: 0,
            certified_hz: None,
            clearance_m: None,
            stiffness_min_n_per_um: None,
        }
    }

    #[test]
    fn dominated_points_are_removed() {
        let f = non_dominated(vec![
            pt(20.0, 100.0),
            pt(18.0, 110.0),
            pt(22.0, 120.0),
            pt(24.0, 119.0),
            pt(16.0, 90.0),
        ]);
        let m: Vec<f64> = f.iter().map(|p| p.mass_kg).collect();
        assert_eq!(m, vec![16.0, 18.0, 22.0]);
    }
}
