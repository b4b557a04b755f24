//! The KED design problem: a study's free variables, its workspace and mass cap, as an
//! `optim::Problem` whose black box is the modal analysis at every pose.

use crate::analysis::workspace_frequencies_on;
use crate::exec::Executor;
use crate::kinematics::Pose;
use crate::mechanism::{Design, ModelSpec};
use crate::optim::{Aggregate, EvalOutcome, LinearConstraint, Problem};
use crate::study::{Objective, Study};

/// A linear rule `sum(coefficient * value of key) <= upper` as `(name, terms, upper)`.
pub type Rule = (String, Vec<(&'static str, f64)>, f64);

/// f1 at every workspace pose of a design; the mass is explicit.
#[derive(Clone, Debug)]
pub struct KedProblem {
    pub base: Design,
    pub keys: Vec<&'static str>,
    pub lower: Vec<f64>,
    pub upper: Vec<f64>,
    pub start: Vec<f64>,
    pub mass_max: f64,
    pub poses: Vec<Pose>,
    /// The FE model every design is analysed with (mesh and beam theory).
    pub model: ModelSpec,
    pub aggregate: Aggregate,
    pub linear: Vec<LinearConstraint>,
    /// `[optimise] min_slenderness`: span over larger section side of every member that a
    /// free variable sizes or spans ([`KedProblem::slenderness_rules`]).
    pub min_slenderness: Option<f64>,
    /// How each design's poses are run: the library's plain executor unless the caller
    /// chooses another ([`KedProblem::with_executor`]; the CLI's spins and pins).
    pub executor: Executor,
}

impl KedProblem {
    /// The study's optimisation problem (panics only if called on a study without
    /// `[optimise]`, which validation rules out for optimise/pareto/solvers studies).
    pub fn from_study(study: &Study) -> Self {
        let o = study
            .file
            .optimise
            .as_ref()
            .expect("validated: [optimise] present");
        let vars = study.free_variables();
        let keys: Vec<&'static str> = vars.iter().map(|v| v.0).collect();
        let aggregate = match o.objective {
            Objective::Min => Aggregate::Min,
            Objective::Mean => Aggregate::Mean,
            Objective::Quantile => Aggregate::Quantile(o.quantile.unwrap_or(0.1)),
        };
        let linear = o
            .linear
            .iter()
            .map(|l| LinearConstraint {
                name: l.name.clone(),
                a: keys
                    .iter()
                    .map(|k| l.terms.get(*k).copied().unwrap_or(0.0))
                    .collect(),
                // Terms on fixed variables are constants: move them to the right-hand side.
                b: l.upper
                    - l.terms
                        .iter()
                        .filter(|(k, _)| !keys.contains(&k.as_str()))
                        .map(|(k, a)| a * study.design().get(k).unwrap_or(0.0))
                        .sum::<f64>(),
            })
            .collect();
        KedProblem {
            base: study.design().clone(),
            lower: vars.iter().map(|v| v.1.lower).collect(),
            upper: vars.iter().map(|v| v.1.upper).collect(),
            start: vars.iter().map(|v| v.1.start.unwrap()).collect(),
            keys,
            mass_max: o.mass_max_kg,
            poses: study.samples.iter().map(|s| s.pose).collect(),
            model: study.model(),
            aggregate,
            linear,
            min_slenderness: o.min_slenderness,
            executor: Executor::plain(),
        }
    }

    /// The problem with its designs run by `executor`.
    pub fn with_executor(mut self, executor: Executor) -> Self {
        self.executor = executor;
        self
    }

    /// The full design of a variable vector.
    pub fn design(&self, x: &[f64]) -> Design {
        let mut d = self.base.clone();
        for (k, v) in self.keys.iter().zip(x) {
            d.set(k, *v).expect("known key");
        }
        d
    }

    /// All linear constraints hold at `x` (to the evaluator's tolerance): the study's
    /// `[[optimise.linear]]` rows and the slenderness rules ([`Problem::linear_constraints`]).
    pub fn linear_ok(&self, x: &[f64]) -> bool {
        self.linear_constraints().iter().all(|c| {
            c.a.iter().zip(x).map(|(a, v)| a * v).sum::<f64>()
                <= c.b + crate::optim::evaluator::LINEAR_TOL * (1.0 + c.b.abs())
        })
    }

    /// The slenderness rules of `min_slenderness = s` as `(name, terms, upper)` in the form of
    /// [`Design::geometry_rules`]: for each group and each section side, `span / side >= s`,
    /// i.e. `side - key / s <= c / s` with the span `c + key` affine in its length variable
    /// ([`Design::span_terms`]). Only the rules with a free variable in them: a member the
    /// optimiser cannot change is listed and warned about by the report, not constrained.
    /// Rules `sum a_k v_k <= upper` over design keys as rows in the free variables, the
    /// fixed keys' terms moved to the right-hand side.
    fn as_rows(&self, rules: Vec<Rule>) -> Vec<LinearConstraint> {
        rules
            .into_iter()
            .map(|(name, terms, upper)| LinearConstraint {
                name,
                a: self
                    .keys
                    .iter()
                    .map(|k| terms.iter().find(|t| t.0 == *k).map_or(0.0, |t| t.1))
                    .collect(),
                b: upper
                    - terms
                        .iter()
                        .filter(|(k, _)| !self.keys.contains(k))
                        .map(|(k, a)| a * self.base.get(k).unwrap_or(0.0))
                        .sum::<f64>(),
            })
            .collect()
    }

    pub fn slenderness_rules(&self) -> Vec<Rule> {
        let Some(s) = self.min_slenderness else {
            return Vec::new();
        };
        let mut out = Vec::new();
        for (i, g) in crate::mechanism::GROUPS.iter().enumerate() {
            let (c, key) = self.base.span_terms(g).expect("known group");
            for (side, k) in [
                ("w", crate::mechanism::VARIABLES[3 + 2 * i]),
                ("h", crate::mechanism::VARIABLES[4 + 2 * i]),
            ] {
                let mut terms = vec![(k, 1.0)];
                if let Some(lk) = key {
                    terms.push((lk, -1.0 / s));
                }
                if terms.iter().any(|(t, _)| self.keys.contains(t)) {
                    out.push((format!("{g} span / {side} >= {s}"), terms, c / s));
                }
            }
        }
        out
    }

    /// Lightest design the bounds allow (mass increases with every variable).
    pub fn min_mass(&self) -> f64 {
        self.design(&self.lower).mass()
    }
}

impl Problem for KedProblem {
    fn names(&self) -> Vec<String> {
        self.keys.iter().map(|s| s.to_string()).collect()
    }
    fn lower(&self) -> Vec<f64> {
        self.lower.clone()
    }
    fn upper(&self) -> Vec<f64> {
        self.upper.clone()
    }
    fn start(&self) -> Vec<f64> {
        self.start.clone()
    }
    fn mass(&self, x: &[f64]) -> f64 {
        self.design(x).mass()
    }
    fn mass_gradient(&self, x: &[f64]) -> Vec<f64> {
        self.design(x)
            .mass_gradient(&self.keys)
            .expect("known keys")
    }
    fn mass_hessian(&self, x: &[f64]) -> Vec<f64> {
        self.design(x).mass_hessian(&self.keys).expect("known keys")
    }
    fn mass_max(&self) -> f64 {
        self.mass_max
    }
    /// The study's `[[optimise.linear]]` rows and the slenderness rules: design rules that a
    /// probe may break (a stubby member can be analysed; it is only not wanted), unlike
    /// the geometry rules, which say where the model does not exist.
    fn linear_constraints(&self) -> Vec<LinearConstraint> {
        let mut out = self.linear.clone();
        out.extend(self.as_rows(self.slenderness_rules()));
        out
    }
    /// The geometry rules that involve a free variable, with the fixed ones moved to the
    /// right-hand side.
    fn geometric_constraints(&self) -> Vec<LinearConstraint> {
        self.as_rows(
            self.base
                .geometry_rules()
                .into_iter()
                .map(|(name, terms, upper)| (name.to_string(), terms, upper))
                .filter(|(_, terms, _)| terms.iter().any(|(k, _)| self.keys.contains(k)))
                .collect(),
        )
    }
    fn geometry_ok(&self, x: &[f64]) -> Result<(), String> {
        self.design(x).check_geometry().map_err(|e| e.to_string())
    }
    fn evaluate(&self, x: &[f64]) -> EvalOutcome {
        let d = self.design(x);
        // f1 and f2: where the two lowest modes of a pose cross, f1 has a kink that the
        // solver models through the pair (docs/optimiser.md); f2 costs about 3 % more.
        match workspace_frequencies_on(&self.executor, &d, &self.poses, self.model, 2) {
            Ok(f) => EvalOutcome::Ok {
                per_pose: f.iter().map(|v| v[0]).collect(),
                second: f.iter().map(|v| v[1]).collect(),
            },
            Err(e) => EvalOutcome::Failed {
                reason: e.to_string(),
            },
        }
    }
    fn aggregate(&self) -> Aggregate {
        self.aggregate
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A library user's problem runs its designs on the plain executor (no spinning threads
    /// after a design, no pinned workers); the CLI's choice is explicit.
    #[test]
    fn the_library_problem_does_not_spin() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("studies/ci.toml");
        let p = KedProblem::from_study(&Study::load(&path).unwrap());
        assert!(!p.executor.spins());
        assert!(p.with_executor(Executor::tuned()).executor.spins());
    }
}
