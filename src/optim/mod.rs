//! The optimiser module of kedopt: problem interface, evaluator (cache, history, budget,
//! parallel batches, resume), the structured trust-region solver and the baselines.

pub mod diag_model;
pub mod evaluator;
pub mod history;
pub mod nelder_mead;
pub mod problem;
pub mod problems;
pub mod pso;
pub mod qp;
pub mod sampling;
pub mod solver;
#[cfg(test)]
pub(crate) mod test_problems;
pub mod tr_diagonal;
pub mod trust_region;
pub mod work;

pub use evaluator::{Evaluator, Record};
pub use problem::{Aggregate, EvalOutcome, ExplicitRow, LinearConstraint, Problem};
pub use solver::{Solver, SolverOutcome, Status};

/// Cross-solver tests: determinism across thread counts, resume, failures, benchmark.
#[cfg(test)]
mod tests {
    use super::nelder_mead::NelderMeadSolver;
    use super::pso::Pso;
    use super::test_problems::TestProblem;
    use super::trust_region::{TrSettings, TrustRegion};
    use super::*;

    /// History without the wall-clock times.
    fn strip(h: &[Record]) -> Vec<Record> {
        h.iter()
            .cloned()
            .map(|mut r| {
                r.wall_s = 0.0;
                r
            })
            .collect()
    }

    fn run_with_threads(
        threads: usize,
        solver: &(dyn Solver + Sync),
        p: &TestProblem,
        budget: usize,
        seed: u64,
    ) -> (SolverOutcome, Vec<Record>) {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let mut ev = Evaluator::new(p).with_budget(budget);
            let out = solver.run(&mut ev, seed);
            (out, strip(ev.history()))
        })
    }

    #[test]
    fn same_seed_same_history_with_1_and_2_threads() {
        let p = TestProblem::random_maxmin(6, 5, 3);
        let tr = TrustRegion::default();
        let pso = Pso::default();
        let nm = NelderMeadSolver::default();
        let solvers: [&(dyn Solver + Sync); 3] = [&tr, &pso, &nm];
        for s in solvers {
            let (o1, h1) = run_with_threads(1, s, &p, 150, 11);
            let (o2, h2) = run_with_threads(2, s, &p, 150, 11);
            assert_eq!(h1.len(), h2.len(), "{}", s.name());
            assert!(h1 == h2, "{}: histories differ", s.name());
            assert_eq!(
                o1.best.as_ref().map(|r| r.id),
                o2.best.as_ref().map(|r| r.id)
            );
            assert_eq!(o1.evaluations, o2.evaluations);
            assert!(o1.evaluations <= 150);
        }
        // and a different seed changes PSO's history
        let (_, h3) = run_with_threads(2, &pso, &p, 150, 12);
        let (_, h1) = run_with_threads(2, &pso, &p, 150, 11);
        assert!(h1 != h3);
    }

    fn resume_check(solver: &dyn Solver, p1: &TestProblem, p2: &TestProblem, p3: &TestProblem) {
        let (b1, b) = (37, 120);
        let mut full = Evaluator::new(p1).with_budget(b);
        let o_full = solver.run(&mut full, 9);
        let mut part = Evaluator::new(p2).with_budget(b1);
        let o_part = solver.run(&mut part, 9);
        assert_eq!(o_part.status, Status::BudgetExhausted);
        let saved = part.history().to_vec();
        let calls_before = p3.calls();
        let mut resumed = Evaluator::new(p3).with_budget(b);
        resumed.replay(saved);
        let o_res = solver.run(&mut resumed, 9);
        assert_eq!(o_res.evaluations, o_full.evaluations, "{}", solver.name());
        assert_eq!(
            p3.calls() - calls_before,
            o_full.evaluations - b1,
            "{}",
            solver.name()
        );
        println!(
            "{}: resumed {b1} -> {} evaluations, status {:?}",
            solver.name(),
            o_res.evaluations,
            o_res.status
        );
        let (bf, br) = (o_full.best.unwrap(), o_res.best.unwrap());
        assert_eq!(bf.id, br.id, "{}", solver.name());
        assert_eq!(bf.x, br.x);
        assert_eq!(bf.objective, br.objective);
        assert_eq!(o_full.status, o_res.status);
        assert!(
            strip(full.history()) == strip(resumed.history()),
            "{}",
            solver.name()
        );
    }

    #[test]
    fn resume_gives_the_same_result_as_an_uninterrupted_run() {
        let mk = || TestProblem::random_maxmin(5, 4, 1);
        resume_check(&TrustRegion::default(), &mk(), &mk(), &mk());
        resume_check(&Pso::default(), &mk(), &mk(), &mk());
        resume_check(&NelderMeadSolver::default(), &mk(), &mk(), &mk());
    }

    #[test]
    fn failed_evaluations_are_infeasible_and_the_run_continues() {
        let (mut p, xstar) = TestProblem::maxmin2();
        // evaluation fails in a band the start's initial set and early steps cross
        p.fail_above = Some((1, 0.78));
        let mut ev = Evaluator::new(&p).with_budget(1000);
        let s = TrSettings {
            rho_end: 1e-7,
            ..TrSettings::default()
        };
        let out = TrustRegion::new(s).run(&mut ev, 1);
        let failed = ev.history().iter().filter(|r| r.error.is_some()).count();
        println!("failures {failed}; {:?} {}", out.status, out.message);
        assert!(failed >= 1);
        assert!(ev
            .history()
            .iter()
            .filter(|r| r.error.is_some())
            .all(|r| !r.feasible && r.objective.is_none()));
        let best = out.best.unwrap();
        assert!(best.feasible);
        let e = best
            .x
            .iter()
            .zip(&xstar)
            .fold(0.0f64, |a, (x, y)| a.max((x - y).abs()));
        assert!(e < 1e-4, "{:?}", best.x);
        // the baselines from a start outside the failing band
        p.start = vec![0.2, 0.5, 0.7];
        for s in [&Pso::default() as &dyn Solver, &NelderMeadSolver::default()] {
            let mut ev = Evaluator::new(&p).with_budget(200);
            let out = s.run(&mut ev, 1);
            let failed = ev.history().iter().filter(|r| r.error.is_some()).count();
            println!("{}: {failed} failures, {:?}", s.name(), out.status);
            assert!(out.best.unwrap().feasible);
            assert_eq!(out.status, Status::BudgetExhausted, "{}", s.name());
        }
    }

    fn median(mut v: Vec<f64>) -> f64 {
        v.sort_by(|a, b| a.total_cmp(b));
        v[v.len() / 2]
    }

    /// Evaluations until the best feasible objective is within tol of f_star (None: never).
    fn evals_to(h: &[Record], f_star: f64, tol: f64) -> Option<usize> {
        let mut n = 0;
        for r in h {
            if r.was_evaluated() {
                n += 1;
            }
            if r.feasible && r.objective.unwrap() >= f_star - tol * f_star.abs().max(1.0) {
                return Some(n);
            }
        }
        None
    }

    fn all_solvers() -> Vec<Box<dyn Solver>> {
        vec![
            Box::new(TrustRegion::default()),
            Box::new(TrustRegion::baseline(TrSettings::default())),
            Box::new(NelderMeadSolver::default()),
            Box::new(Pso::default()),
        ]
    }

    #[test]
    fn trust_region_beats_nelder_mead_and_pso_on_max_min_10d() {
        let budget = 300;
        let seeds = 0..5u64;
        let mut table: Vec<(String, Vec<f64>, Vec<Option<usize>>)> = Vec::new();
        let mut f_stars = Vec::new();
        for seed in seeds.clone() {
            let p = TestProblem::random_maxmin(10, 8, 100 + seed);
            let mut ev = Evaluator::new(&p).with_budget(5000);
            let s = TrSettings {
                rho_end: 1e-8,
                ..TrSettings::default()
            };
            let r = TrustRegion::new(s).run(&mut ev, seed);
            // the reference is not the trust region's alone: the best of its long run and of
            // long runs of the two other solvers (20000 evaluations each)
            let mut best = r.best.unwrap().objective.unwrap();
            let others: [&(dyn Solver + Sync); 2] = [&NelderMeadSolver::default(), &Pso::default()];
            for o in others {
                let mut ev = Evaluator::new(&p).with_budget(20_000);
                if let Some(b) = o.run(&mut ev, seed).best.and_then(|b| b.objective) {
                    best = best.max(b);
                }
            }
            f_stars.push(best);
        }
        for s in all_solvers() {
            let mut fs = Vec::new();
            let mut hits = Vec::new();
            for (k, seed) in seeds.clone().enumerate() {
                let p = TestProblem::random_maxmin(10, 8, 100 + seed);
                let mut ev = Evaluator::new(&p).with_budget(budget);
                let out = s.run(&mut ev, seed);
                fs.push(
                    out.best
                        .map(|r| r.objective.unwrap())
                        .unwrap_or(f64::NEG_INFINITY),
                );
                hits.push(evals_to(ev.history(), f_stars[k], 1e-6));
            }
            table.push((s.name().to_string(), fs, hits));
        }
        println!(
            "max-min 10-D, 8 poses, ring mass active, budget {budget}; F* per seed {f_stars:?}"
        );
        println!(
            "{:<16} {:>14} {:>12}  evals to 1e-6 rel. per seed",
            "solver", "median F", "median gap"
        );
        for (name, fs, hits) in &table {
            let gaps: Vec<f64> = fs.iter().zip(&f_stars).map(|(f, s)| s - f).collect();
            println!(
                "{:<16} {:>14.8} {:>12.3e}  {:?}",
                name,
                median(fs.clone()),
                median(gaps),
                hits
            );
        }
        let med = |name: &str| median(table.iter().find(|t| t.0 == name).unwrap().1.clone());
        assert!(med("trust-region") > med("nelder-mead"));
        assert!(med("trust-region") > med("pso"));
        // and within the budget it comes close to the reference on every seed
        let tr = &table.iter().find(|t| t.0 == "trust-region").unwrap().1;
        for (f, s) in tr.iter().zip(&f_stars) {
            assert!(
                *f >= s - 1e-6 * s.abs(),
                "trust region {f} vs reference {s}"
            );
        }
    }
}
