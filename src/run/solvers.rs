//! A solvers study: every solver from every starting point at equal budget, and the summary
//! of evaluations to 95 % and 99 % of the best F any run found.

use rand::{Rng, SeedableRng};

use super::solve::{convergence, feasible_problem, make_solver, run_solver};
use super::{provenance, Context, Finished, RunError};
use crate::ked::KedProblem;
use crate::optim::{EvalOutcome, Problem};
use crate::results::{Peers, SolverRun, SolverSummary, SolversResults};
use crate::study::Study;

/// Starting point of a seed: the study's start for the study seed; otherwise a uniform
/// perturbation of +-20 % of each bound width around it, pulled toward the lower bounds
/// until the mass fits (so every solver starts feasible).
pub fn start_for(problem: &KedProblem, seed: u64, study_seed: u64) -> Vec<f64> {
    if seed == study_seed {
        return problem.start.clone();
    }
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let x: Vec<f64> = (0..problem.start.len())
        .map(|i| {
            let w = problem.upper[i] - problem.lower[i];
            (problem.start[i] + rng.random_range(-0.2..0.2) * w)
                .clamp(problem.lower[i], problem.upper[i])
        })
        .collect();
    let mut t = 1.0;
    let at = |t: f64| -> Vec<f64> {
        x.iter()
            .zip(&problem.lower)
            .map(|(v, l)| l + t * (v - l))
            .collect()
    };
    while problem.mass(&at(t)) > problem.mass_max && t > 1e-6 {
        t *= 0.95;
    }
    at(t)
}

/// F of the study's start (NaN if it cannot be evaluated).
fn start_objective(problem: &KedProblem) -> f64 {
    let x = &problem.start;
    if problem.geometry_ok(x).is_err() {
        return f64::NAN;
    }
    match problem.evaluate(x) {
        EvalOutcome::Ok { per_pose, .. } => problem.aggregate.apply(&per_pose).unwrap_or(f64::NAN),
        EvalOutcome::Failed { .. } => f64::NAN,
    }
}

/// Run a solvers study.
pub fn run(study: &Study, ctx: &Context) -> Result<Finished<SolversResults>, RunError> {
    let o = study.file.optimise.as_ref().expect("validated");
    let spec = study.file.solvers.as_ref().expect("validated");
    let (base, replayed) = feasible_problem(study, ctx, 0)?;
    let names = base.names();
    let poses = base.poses.len();
    let baseline_hz = start_objective(&base);
    let mut runs = Vec::new();
    let mut k = 0;
    let mut best_of_all: Option<(String, u64, crate::optim::Record)> = None;
    for name in &spec.solvers {
        let solver = make_solver(name, &o.trust_region)?;
        for &seed in &spec.seeds {
            if ctx.interrupted() {
                break;
            }
            let mut problem = base.clone();
            problem.start = start_for(&base, seed, study.file.study.seed);
            let out = run_solver(
                ctx,
                &problem,
                solver.as_ref(),
                seed,
                spec.budget,
                vec![],
                &replayed,
                k,
                &format!("{name} seed {seed}"),
            );
            let best = out.outcome.best.clone();
            if let Some(b) = &best {
                if best_of_all
                    .as_ref()
                    .is_none_or(|(_, _, a)| b.better_than(a))
                {
                    best_of_all = Some((name.clone(), seed, b.clone()));
                }
            }
            ctx.monitor.note(&format!(
                "{name} seed {seed}: F = {:.3} Hz after {} evaluations ({})",
                best.as_ref().and_then(|b| b.objective).unwrap_or(f64::NAN),
                out.outcome.evaluations,
                out.outcome.status
            ));
            runs.push(SolverRun {
                solver: name.clone(),
                seed,
                start: problem.start.clone(),
                status: out.outcome.status,
                final_hz: best.as_ref().and_then(|b| b.objective).unwrap_or(f64::NAN),
                final_mass_kg: best.as_ref().map_or(f64::NAN, |b| b.mass),
                evaluations: out.outcome.evaluations,
                wall_s: out.reported_wall_s(),
                convergence: convergence(&out.history),
            });
            k += 1;
        }
    }
    let interrupted = ctx.interrupted();
    let own = views(&runs, None);
    let best_hz = best_final(&own);
    let summary = summarise(&own, best_hz);
    let results = SolversResults {
        kind: "solvers".into(),
        provenance: provenance(study),
        budget: spec.budget,
        mass_max_kg: base.mass_max,
        variables: names,
        poses,
        best_hz,
        baseline_hz,
        summary,
        runs,
        peers: None,
        best_design: best_of_all.map(|(solver, seed, r)| {
            let d = base.design(&r.x);
            crate::results::BestDesign {
                solver,
                seed,
                objective_hz: r.objective.unwrap_or(f64::NAN),
                design: super::design::design_map(&d),
                slenderness: super::design::slenderness(&d),
            }
        }),
    };
    Ok(Finished {
        results,
        interrupted,
    })
}

pub fn median(v: &mut [f64]) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// What the summary needs of a run, kedopt's or a peer's.
pub struct RunView<'a> {
    pub solver: &'a str,
    pub final_hz: f64,
    pub wall_s: f64,
    pub convergence: &'a [(usize, f64)],
}

impl RunView<'_> {
    fn evaluations_to(&self, target: f64) -> Option<usize> {
        crate::results::solvers::evaluations_to(self.convergence, target)
    }
}

/// The best finite final F of `runs` (NEG_INFINITY if none).
fn best_final(runs: &[RunView]) -> f64 {
    runs.iter()
        .map(|v| v.final_hz)
        .filter(|f| f.is_finite())
        .fold(f64::NEG_INFINITY, f64::max)
}

/// Every run, kedopt's first, then the peers'.
pub fn views<'a>(runs: &'a [SolverRun], peers: Option<&'a Peers>) -> Vec<RunView<'a>> {
    let mut v: Vec<RunView> = runs
        .iter()
        .map(|r| RunView {
            solver: &r.solver,
            final_hz: r.final_hz,
            wall_s: r.wall_s,
            convergence: &r.convergence,
        })
        .collect();
    if let Some(p) = peers {
        v.extend(p.runs.iter().map(|r| RunView {
            solver: &r.solver,
            final_hz: r.final_hz.unwrap_or(f64::NAN),
            wall_s: r.wall_s,
            convergence: &r.convergence,
        }));
    }
    v
}

/// The results with `peers` merged in: the best F and every target are recomputed over
/// kedopt's runs and the peers' alike (pure data, no model).
pub fn with_peers(mut r: SolversResults, peers: Peers) -> SolversResults {
    let all = views(&r.runs, Some(&peers));
    let best = best_final(&all);
    let summary = summarise(&all, best);
    r.best_hz = best;
    r.summary = summary;
    r.peers = Some(peers);
    r
}

/// One optimise study per seed that starts where that seed's runs start: the study's own
/// TOML with `kind = "optimise"`, the `[solvers]` table dropped, `budget` set to the
/// solvers budget and every variable's `start` set. A peer solver driving
/// `kedopt eval` on it starts from the same design as kedopt's runs.
pub fn start_studies(study: &Study) -> Result<Vec<(u64, String)>, RunError> {
    let spec = study.file.solvers.as_ref().expect("validated");
    let base = KedProblem::from_study(study);
    let names = base.names();
    let mut out = Vec::new();
    for &seed in &spec.seeds {
        let x = start_for(&base, seed, study.file.study.seed);
        let mut doc: toml::Table = toml::from_str(&study.source)
            .map_err(|e| RunError::Study(format!("{}: {e}", study.path.display())))?;
        if let Some(toml::Value::Table(t)) = doc.get_mut("study") {
            t.insert("kind".into(), "optimise".into());
            t.insert(
                "name".into(),
                format!("{}-seed-{seed}", study.name()).into(),
            );
            t.insert("seed".into(), (seed as i64).into());
        }
        doc.remove("solvers");
        if let Some(toml::Value::Table(o)) = doc.get_mut("optimise") {
            o.insert("budget".into(), (spec.budget as i64).into());
            if let Some(toml::Value::Table(vars)) = o.get_mut("variables") {
                for (name, v) in names.iter().zip(&x) {
                    if let Some(toml::Value::Table(b)) = vars.get_mut(name) {
                        b.insert("start".into(), (*v).into());
                    }
                }
            }
        }
        let text = format!(
            "# Generated by `kedopt run {}`: the start of seed {seed}, for peer solvers\n# driving `kedopt eval` (tools/peers/compare.py).\n{}",
            study.path.display(),
            toml::to_string(&doc).map_err(|e| RunError::Study(e.to_string()))?
        );
        out.push((seed, text));
    }
    Ok(out)
}

/// Median of "evaluations to target" where a run that never reached it counts as +inf;
/// None when the median is not finite.
fn median_to(runs: &[&RunView], target: f64) -> (Option<f64>, usize) {
    let mut v: Vec<f64> = runs
        .iter()
        .map(|r| r.evaluations_to(target).map_or(f64::INFINITY, |e| e as f64))
        .collect();
    let reached = v.iter().filter(|x| x.is_finite()).count();
    let m = median(&mut v);
    (m.is_finite().then_some(m), reached)
}

pub fn summarise(runs: &[RunView], best: f64) -> Vec<SolverSummary> {
    let mut names: Vec<&str> = Vec::new();
    for r in runs {
        if !names.contains(&r.solver) {
            names.push(r.solver);
        }
    }
    names
        .iter()
        .map(|s| {
            let rs: Vec<&RunView> = runs.iter().filter(|r| r.solver == *s).collect();
            let (m95, r95) = median_to(&rs, 0.95 * best);
            let (m99, r99) = median_to(&rs, 0.99 * best);
            let mut fin: Vec<f64> = rs.iter().map(|r| r.final_hz).collect();
            let mut wall: Vec<f64> = rs.iter().map(|r| r.wall_s).collect();
            SolverSummary {
                solver: s.to_string(),
                runs: rs.len(),
                median_evals_95: m95,
                median_evals_99: m99,
                reached_95: r95,
                reached_99: r99,
                best_final_hz: fin.iter().copied().fold(f64::NEG_INFINITY, f64::max),
                worst_final_hz: fin.iter().copied().fold(f64::INFINITY, f64::min),
                median_final_hz: median(&mut fin),
                median_wall_s: median(&mut wall),
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::optim::Status;
    use crate::results::PeerRun;

    const STUDY: &str = r#"
[study]
name = "s"
kind = "solvers"
seed = 1
[workspace]
type = "cone"
tilt_max_deg = 30.0
grid = 3
[optimise]
mass_max_kg = 22.318
budget = 50
[optimise.variables]
r1 = { lower = 0.042, upper = 0.078 }
"link.h" = { lower = 0.013, upper = 0.052 }
[solvers]
solvers = ["trust-region"]
seeds = [1, 2]
budget = 30
"#;

    /// Self-consistency: each generated start study loads as an optimise study whose start
    /// is the seed's start of the solvers run, with the solvers budget.
    #[test]
    fn start_studies_start_where_the_seed_starts() {
        let study = Study::from_source("s.toml", STUDY).unwrap();
        let base = KedProblem::from_study(&study);
        let starts = start_studies(&study).unwrap();
        assert_eq!(starts.len(), 2);
        for (seed, text) in starts {
            let s = Study::from_source("seed.toml", &text).unwrap();
            assert_eq!(s.file.study.kind, crate::study::Kind::Optimise);
            assert!(s.file.solvers.is_none());
            assert_eq!(s.file.optimise.as_ref().unwrap().budget, 30);
            let p = KedProblem::from_study(&s);
            assert_eq!(p.start, start_for(&base, seed, 1), "seed {seed}");
        }
    }

    /// Issue 13 item 3: the solvers report lists the slenderness of the best design its runs
    /// found, the run named; each group's span over larger side recomputed here from the
    /// design (r1 and link.h free, the rest at Table 1: the links span l_ab = 0.1675 m).
    #[test]
    fn the_best_design_and_its_slenderness_are_kept() {
        let study = Study::from_source("s.toml", STUDY).unwrap();
        let r = super::run(&study, &Context::quiet(crate::exec::Executor::plain()))
            .unwrap()
            .results;
        let b = r.best_design.as_ref().expect("a feasible run");
        let top = r
            .runs
            .iter()
            .map(|x| x.final_hz)
            .fold(f64::NEG_INFINITY, f64::max);
        assert_eq!(b.objective_hz, top);
        assert!(r.runs.iter().any(|x| x.seed == b.seed && x.final_hz == top));
        assert_eq!(b.slenderness.len(), 7);
        let link = b.slenderness.iter().find(|s| s.group == "link").unwrap();
        let side = b.design["link.h"].max(b.design["link.w"]);
        assert!((link.slenderness - 0.1675 / side).abs() < 1e-12, "{link:?}");
        let md =
            String::from_utf8(crate::report::render::solvers(&r).unwrap()[0].1.clone()).unwrap();
        assert!(
            md.contains("## Member slenderness of the best design"),
            "{md}"
        );
    }

    fn run(solver: &str, f: f64, conv: Vec<(usize, f64)>) -> SolverRun {
        SolverRun {
            solver: solver.into(),
            seed: 1,
            start: vec![],
            status: Status::Converged,
            final_hz: f,
            final_mass_kg: 1.0,
            evaluations: 100,
            wall_s: 1.0,
            convergence: conv,
        }
    }

    /// Merging peers moves the target to the best of all runs and counts the peers'
    /// evaluations to it (hand-computed: 99 % of 200 = 198, reached by the peer at 80).
    #[test]
    fn peers_move_the_target_and_are_summarised() {
        let mut r = SolversResults {
            kind: "solvers".into(),
            provenance: provenance(&Study::from_source("s.toml", STUDY).unwrap()),
            budget: 100,
            mass_max_kg: 1.0,
            variables: vec![],
            poses: 1,
            best_hz: 190.0,
            baseline_hz: 100.0,
            runs: vec![run("trust-region", 190.0, vec![(1, 100.0), (50, 190.0)])],
            peers: None,
            best_design: None,
            summary: vec![],
        };
        r.summary = summarise(&views(&r.runs, None), r.best_hz);
        assert_eq!(r.summary[0].median_evals_99, Some(50.0));
        let peers = Peers {
            command: "c".into(),
            tool: "t".into(),
            budget: 100,
            runs: vec![PeerRun {
                solver: "cobyqa".into(),
                seed: 1,
                final_hz: Some(200.0),
                evaluations: 100,
                wall_s: 2.0,
                convergence: vec![(1, 100.0), (80, 199.0), (90, 200.0)],
            }],
        };
        let m = with_peers(r, peers);
        assert_eq!(m.best_hz, 200.0);
        assert_eq!(m.summary.len(), 2);
        assert_eq!(m.summary[0].median_evals_99, None, "190 < 198");
        assert_eq!(m.summary[1].solver, "cobyqa");
        assert_eq!(m.summary[1].median_evals_99, Some(80.0));
        // idempotent: merging again gives the same results
        let again = with_peers(m.clone(), m.peers.clone().unwrap());
        assert_eq!(again, m);
    }
}
