//! The exchange method (`[optimise] refine_poses`, docs/fidelity.md): the worst case over a
//! grid of poses can sit above the worst case over the continuous workspace, and an
//! optimiser pushes exactly there. So, in rounds:
//!
//! 1. optimise on the round's pose set (round 0: the study's grid);
//! 2. certify the round's optimum over the continuous workspace ([`super::certify`]);
//! 3. if its certified minimum lies within `refine_tolerance` of its F, accept; otherwise add
//!    the certified worst pose to the pose set and optimise again from the optimum.
//!
//! Each later round is warm-started: it begins at the last optimum with a tenth of the trust
//! region's first radius ([`WARM_RADIUS`]), and the earlier records within twice that radius
//! of the optimum are solved at the new pose (one pose solve each, not a model
//! evaluation) and preloaded, so the new round's first models reuse them. The method is a
//! semi-infinite programming exchange (Hettich & Kortanek 1993, Sect. 7): the pose set
//! grows by the most violated pose until the continuous constraint holds to the tolerance.
//!
//! Every round is a run of its own in `history.csv` (run index = round) with its own pose
//! count; a resumed run replays round by round, and each round's added pose is recomputed
//! from the replayed records, bit for bit the same.

use rayon::prelude::*;

use super::certify::{certify_worst, pose_at};
use super::solve::{convergence, make_solver, run_solver};
use super::{Context, RunError};
use crate::analysis::{AnalysisError, FastModel};
use crate::ked::KedProblem;
use crate::kinematics::Pose;
use crate::optim::solver::Scaling;
use crate::optim::trust_region::TrSettings;
use crate::optim::{Problem, Record, Status};
use crate::results::{CertifiedMinimum, RefineRound, Refinement};
use crate::study::Study;

/// What an optimisation, refined or not, produced.
pub struct Refined {
    /// The problem on the last round's pose set.
    pub problem: KedProblem,
    pub best: Option<Record>,
    /// How the first round (the optimisation proper) ended; the later rounds' statuses are in
    /// `refinement` (an interrupt anywhere makes the run's status Interrupted).
    pub status: Status,
    pub message: String,
    /// New model evaluations of all rounds.
    pub evaluations: usize,
    pub iterations: usize,
    pub qp_failures: usize,
    pub wall_s: f64,
    /// Best feasible F against evaluations, each round's curve after the last; F drops where
    /// a round adds a pose (the objective then has one pose more).
    pub convergence: Vec<(usize, f64)>,
    pub refinement: Option<Refinement>,
    /// The last round's certified minimum of `best`, when refinement ended with it (accepted
    /// or out of rounds); `None` without refinement or after an interrupt.
    pub certified: Option<CertifiedMinimum>,
}

/// The first trust-region radius of the rounds after the first, as a fraction of
/// `rho_begin` (never below `rho_end`): a round starts at the last optimum, which one added
/// pose moves only a little.
pub const WARM_RADIUS: f64 = 0.1;

/// The first trust-region radius of a round after the first.
fn warm_radius(tr: &TrSettings) -> f64 {
    (WARM_RADIUS * tr.rho_begin).max(tr.rho_end)
}

/// Optimise `problem` (the study's grid) with `budget` evaluations by the study's solver,
/// refined by the exchange method if the study asks for it. Rounds are runs `first_run`,
/// `first_run + 1`, ...
pub fn optimise_refined(
    study: &Study,
    ctx: &Context,
    problem: &KedProblem,
    budget: usize,
    replayed: &[(usize, Record)],
    first_run: usize,
    label: &str,
) -> Result<Refined, RunError> {
    let o = study.file.optimise.as_ref().expect("validated");
    let solver = make_solver(&o.solver, &o.trust_region)?;
    let warm = make_solver(
        &o.solver,
        &TrSettings {
            rho_begin: warm_radius(&o.trust_region),
            ..o.trust_region.clone()
        },
    )?;
    let rounds_max = o.refine_rounds();
    let tolerance = o.refine_tolerance();
    let n_grid = study.samples.len();
    let mut problem = problem.clone();
    let mut prior: Vec<Record> = Vec::new();
    let mut reused = 0;
    let mut rounds: Vec<RefineRound> = Vec::new();
    let mut conv: Vec<(usize, f64)> = Vec::new();
    let (mut evaluations, mut iterations, mut qp_failures, mut wall_s) = (0, 0, 0, 0.0);
    let mut pose_solves = 0;
    let mut extra_evaluations = 0;
    // the first round's message goes with its status
    let mut first_message: Option<String> = None;
    loop {
        let k = rounds.len();
        let round_budget = if k == 0 { budget } else { o.refine_budget() };
        let round_label = if rounds_max == 0 {
            label.to_string()
        } else {
            format!("{label}, round {} ({} poses)", k + 1, problem.poses.len())
        };
        let out = run_solver(
            ctx,
            &problem,
            if k == 0 {
                solver.as_ref()
            } else {
                warm.as_ref()
            },
            study.file.study.seed,
            round_budget,
            std::mem::take(&mut prior),
            replayed,
            first_run + k,
            &round_label,
        );
        let own = &out.history[out.own_from..];
        let new = own.iter().filter(|r| r.was_evaluated()).count();
        conv.extend(
            convergence(own)
                .into_iter()
                .map(|(e, f)| (e + evaluations, f)),
        );
        evaluations += new;
        if k > 0 {
            extra_evaluations += new;
        }
        iterations += out.outcome.iterations;
        qp_failures += out.outcome.qp_failures;
        wall_s += out.reported_wall_s();
        let status = out.outcome.status;
        let first_status = match rounds.first() {
            Some(r) if status != Status::Interrupted => r.status,
            _ => status,
        };
        let best = out.outcome.best.clone();
        let message = first_message
            .get_or_insert_with(|| out.outcome.message.clone())
            .clone();
        // (`rounds` and `pose_solves` as they stand when the run ends)
        let done = |problem: KedProblem,
                    rounds: &[RefineRound],
                    pose_solves: usize,
                    accepted: bool,
                    certified| Refined {
            refinement: (rounds_max > 0).then(|| Refinement {
                tolerance,
                rounds_max,
                budget_per_round: o.refine_budget(),
                accepted,
                added_poses: added(&problem, n_grid),
                rounds: rounds.to_vec(),
                extra_evaluations,
                pose_solves,
            }),
            problem,
            best: best.clone(),
            status: first_status,
            message: message.clone(),
            evaluations,
            iterations,
            qp_failures,
            wall_s,
            convergence: conv.clone(),
            certified,
        };
        let Some(b) = best
            .clone()
            .filter(|_| rounds_max > 0 && !ctx.interrupted())
        else {
            return Ok(done(problem, &rounds, pose_solves, false, None));
        };
        let f = b.objective.expect("a feasible record has its objective");
        let (cert, worst) = certify_record(study, &problem, &b)
            .map_err(RunError::analysis("a round's optimum cannot be certified"))?;
        pose_solves += cert.evaluations;
        let accepted = cert.certified_hz >= (1.0 - tolerance) * f;
        let add = !accepted && k < rounds_max;
        ctx.monitor.note(&format!(
            "round {}: {} on {} poses, certified {} ({:.3} % below){}",
            k + 1,
            super::optimise::objective_words(problem.maximise, f),
            problem.poses.len(),
            super::optimise::value_words(problem.maximise, cert.certified_hz),
            100.0 * (f - cert.certified_hz) / f,
            if accepted {
                ": accepted".to_string()
            } else if add {
                format!(
                    ": its worst pose (theta1 {:.3}, theta2 {:.3} deg) joins the set",
                    worst.theta1.to_degrees(),
                    worst.theta2.to_degrees()
                )
            } else {
                format!(": {rounds_max} poses added, the most allowed")
            }
        ));
        rounds.push(RefineRound {
            round: k,
            poses: problem.poses.len(),
            evaluations: new,
            reused,
            status,
            objective_hz: f,
            mass_kg: b.mass,
            certified: cert.clone(),
            added: add,
        });
        if !add {
            return Ok(done(problem, &rounds, pose_solves, accepted, Some(cert)));
        }
        // The next round: one pose more, from this optimum, with the records near it.
        let near = near_records(
            &problem,
            &out.history,
            &b.x,
            2.0 * warm_radius(&o.trust_region),
        );
        problem.poses.push(worst);
        problem.start = b.x.clone();
        prior = extend_records(&problem, near).map_err(RunError::analysis(
            "a record cannot be solved at the added pose",
        ))?;
        reused = prior.len();
        pose_solves += reused;
    }
}

/// The certified minimum of an evaluated record of `problem` (the study's grid and any added
/// poses, whose f1 it holds in that order), with the pose where it lies.
pub fn certify_record(
    study: &Study,
    problem: &KedProblem,
    r: &Record,
) -> Result<(CertifiedMinimum, Pose), AnalysisError> {
    let n_grid = study.samples.len();
    let (d, grid, extra) = (
        problem.design(&r.x),
        &r.per_pose[..n_grid],
        &problem.poses[n_grid..],
    );
    let (ws, samples, exec) = (&study.workspace, &study.samples, &problem.executor);
    match problem.maximise {
        crate::study::Maximise::F1 => {
            certify_worst(&d, problem.model, ws, samples, grid, extra, exec)
        }
        // the record's per-pose values are the stiffness: its least is certified the same way
        crate::study::Maximise::Stiffness => super::certify::certify_worst_stiffness(
            &d,
            problem.model,
            ws,
            samples,
            grid,
            extra,
            &problem.floors.load,
            exec,
        ),
    }
}

/// The poses beyond the grid's.
fn added(problem: &KedProblem, n_grid: usize) -> Vec<crate::results::PoseAt> {
    problem.poses[n_grid..]
        .iter()
        .map(|&p| pose_at(p))
        .collect()
}

/// Evaluated records (with their objective) within `radius` of `x` in the unit-scaled
/// variables, in history order.
fn near_records(problem: &KedProblem, history: &[Record], x: &[f64], radius: f64) -> Vec<Record> {
    let sc = Scaling::new(&problem.lower(), &problem.upper());
    let u0 = sc.to_unit(x);
    history
        .iter()
        .filter(|r| r.was_evaluated() && r.error.is_none() && r.objective.is_some())
        .filter(|r| {
            let u = sc.to_unit(&r.x);
            u.iter()
                .zip(&u0)
                .map(|(a, b)| (a - b).powi(2))
                .sum::<f64>()
                .sqrt()
                <= radius
        })
        .cloned()
        .collect()
}

/// `records` (evaluated on all of `problem`'s poses but the last) completed with the value
/// `maximise` names (and f2 where the record keeps it) at the last pose (and the floors' values there), their objective recomputed (the run they are preloaded into judges their
/// feasibility, [`run_solver`]). Designs in parallel, each on its own; the order is kept, so
/// the result is the same on any number of threads.
fn extend_records(
    problem: &KedProblem,
    records: Vec<Record>,
) -> Result<Vec<Record>, AnalysisError> {
    let pose = *problem.poses.last().expect("a pose was added");
    let agg = problem.aggregate();
    problem.executor.install(|| {
        records
            .into_par_iter()
            .map(|mut r| {
                let fast = FastModel::for_modes(&problem.design(&r.x), problem.model, 2)?;
                let mut s = fast.session();
                let f = s.frequencies(pose, 2, false)?;
                let floors = &problem.floors;
                let stiff = problem.maximise == crate::study::Maximise::Stiffness;
                let k = if stiff || floors.stiffness_min_n_per_um.is_some() {
                    vec![s.stiffness(pose, &floors.load)?.k_n_per_um.lateral_min]
                } else {
                    vec![]
                };
                r.per_pose.push(if stiff { k[0] } else { f[0] });
                if !r.second.is_empty() {
                    r.second.push(f[1]);
                }
                // the floors at the added pose too (a record judged on fewer would pass them)
                if floors.per_pose() > 0 {
                    r.constraints.extend(floors.values(&f[..1], &k));
                }
                r.objective = agg.apply(&r.per_pose);
                Ok(r)
            })
            .collect()
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::optim::{EvalOutcome, Problem};

    /// A record of `problem` at its start, with the per-pose values evaluate gives.
    fn record(problem: &KedProblem) -> Record {
        let x = problem.start.clone();
        let EvalOutcome::Ok { per_pose, .. } = problem.evaluate(&x) else {
            panic!("the start evaluates");
        };
        Record {
            id: 0,
            solver: "test".into(),
            objective: per_pose.iter().cloned().reduce(f64::min),
            mass: problem.design(&x).mass(),
            feasible: true,
            per_pose,
            x,
            ..Default::default()
        }
    }

    /// The certified least stiffness of a record searches from the poses pose refinement added
    /// as it does for f1: one more local search, from the added pose (here half way from the
    /// grid's least sample towards the workspace centre), with its own pose solves. Dropping
    /// the added poses from the stiffness certification fails both counts.
    #[test]
    fn certified_stiffness_searches_from_the_added_poses() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("studies/ci.toml");
        let study = Study::load(&path).unwrap();
        let mut problem = KedProblem::from_study(&study);
        problem.maximise = crate::study::Maximise::Stiffness;
        let plain = record(&problem);
        let (c0, _) = certify_record(&study, &problem, &plain).unwrap();
        let g0 = plain
            .per_pose
            .iter()
            .enumerate()
            .min_by(|a, b| a.1.total_cmp(b.1))
            .unwrap()
            .0;
        let at = study.samples[g0].pose;
        let added = crate::kinematics::Pose::new(0.5 * at.theta1, 0.5 * at.theta2);
        problem.poses.push(added);
        let with = record(&problem);
        let (c1, _) = certify_record(&study, &problem, &with).unwrap();
        assert_eq!(
            c1.starts,
            c0.starts + 1,
            "one more local search, from the added pose"
        );
        assert!(
            c1.evaluations > c0.evaluations,
            "{} pose solves",
            c1.evaluations
        );
    }
}
