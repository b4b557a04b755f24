//! The problem interface the optimisers work on.
//!
//! A [`Problem`] exposes the free design variables, their bounds, the explicit (cheap,
//! smooth) mass and its gradient, optional linear constraints, a cheap geometric
//! feasibility check, and the expensive black box returning f1 at every workspace pose.

/// Linear constraint a'x <= b in physical (unscaled) variables.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct LinearConstraint {
    pub name: String,
    pub a: Vec<f64>,
    pub b: f64,
}

/// One row of an explicit nonlinear constraint `value >= 0` at a point, with its gradient
/// (physical variables).
#[derive(Clone, Debug, PartialEq)]
pub struct ExplicitRow {
    pub value: f64,
    pub gradient: Vec<f64>,
}

/// How per-pose values become the objective F (to be maximised).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum Aggregate {
    Min,
    Mean,
    /// The q-quantile, q in [0, 1], lower interpolation (element `floor(q (n-1))` of the
    /// sorted values).
    Quantile(f64),
}

impl Aggregate {
    /// Aggregate per-pose values into F. Returns `None` for an empty slice or when any value
    /// is not finite (such an evaluation is treated as failed).
    pub fn apply(&self, values: &[f64]) -> Option<f64> {
        if values.is_empty() || values.iter().any(|v| !v.is_finite()) {
            return None;
        }
        Some(match *self {
            Aggregate::Min => values.iter().cloned().fold(f64::INFINITY, f64::min),
            Aggregate::Mean => values.iter().sum::<f64>() / values.len() as f64,
            Aggregate::Quantile(q) => {
                let mut v = values.to_vec();
                v.sort_by(|a, b| a.total_cmp(b));
                let q = if q.is_finite() {
                    q.clamp(0.0, 1.0)
                } else {
                    0.0
                };
                let k = ((q * (v.len() - 1) as f64).floor() as usize).min(v.len() - 1);
                v[k]
            }
        })
    }
}

/// Result of one expensive evaluation.
pub enum EvalOutcome {
    /// `per_pose`: the modelled value at every pose (f1 for kedopt). `second`: optionally
    /// (empty if the black box does not know it) the next branch above it at every pose
    /// (f2), with `second[p] >= per_pose[p]`. Where the two cross, `per_pose[p]` has a
    /// kink; the pair's symmetric functions do not, which the main solver models.
    ///
    /// `constraints`: the black box's own constraints `c_k(x) >= 0` (empty if none), values
    /// the solver cannot compute apart from the evaluation (kedopt: a frequency or stiffness
    /// floor at every pose, as `value / floor - 1`). A design with any `c_k < 0` is
    /// infeasible; the trust region models each `c_k` as it models a pose (rows of its QP).
    Ok {
        per_pose: Vec<f64>,
        second: Vec<f64>,
        constraints: Vec<f64>,
    },
    Failed {
        reason: String,
    },
}

impl EvalOutcome {
    /// An outcome with pose values only.
    pub fn values(per_pose: Vec<f64>) -> Self {
        EvalOutcome::Ok {
            per_pose,
            second: vec![],
            constraints: vec![],
        }
    }
}

/// The design problem. See the module documentation.
pub trait Problem: Sync {
    /// Free variable names, in order.
    fn names(&self) -> Vec<String>;
    fn lower(&self) -> Vec<f64>;
    fn upper(&self) -> Vec<f64>;
    /// Start point, inside the bounds.
    fn start(&self) -> Vec<f64>;
    /// Explicit, cheap, smooth mass (nonlinear: products of sizes and lengths).
    fn mass(&self, x: &[f64]) -> f64;
    fn mass_gradient(&self, x: &[f64]) -> Vec<f64>;
    /// Hessian of the mass, row-major `n x n`. The default takes central differences of
    /// [`Problem::mass_gradient`] (step 1e-6 of max(1, |x_i|)); override it with the exact
    /// one where it is known.
    fn mass_hessian(&self, x: &[f64]) -> Vec<f64> {
        let n = x.len();
        let mut h = vec![0.0; n * n];
        let mut y = x.to_vec();
        for j in 0..n {
            let s = 1e-6 * x[j].abs().max(1.0);
            y[j] = x[j] + s;
            let gp = self.mass_gradient(&y);
            y[j] = x[j] - s;
            let gm = self.mass_gradient(&y);
            y[j] = x[j];
            for i in 0..n {
                h[i * n + j] = (gp[i] - gm[i]) / (2.0 * s);
            }
        }
        // symmetrise: differences of an exact gradient are symmetric only to rounding
        for i in 0..n {
            for j in 0..i {
                let v = 0.5 * (h[i * n + j] + h[j * n + i]);
                h[i * n + j] = v;
                h[j * n + i] = v;
            }
        }
        h
    }
    fn mass_max(&self) -> f64;
    fn linear_constraints(&self) -> Vec<LinearConstraint> {
        vec![]
    }
    /// Linear rules of geometric feasibility, where `geometry_ok` has such (a design that
    /// breaks one is impossible and never evaluated). Solvers that can keep linear
    /// constraints exactly use them to stay inside; `geometry_ok` still decides.
    fn geometric_constraints(&self) -> Vec<LinearConstraint> {
        vec![]
    }
    /// Cheap geometric feasibility (non-positive sizes, clearances). Err = infeasible, never
    /// sent to evaluate().
    fn geometry_ok(&self, _x: &[f64]) -> Result<(), String> {
        Ok(())
    }
    /// Explicit nonlinear constraints beyond the mass, cheap and exact like it, as rows
    /// `g(x) >= 0` with gradients that solvers linearise (the trust region puts them into its
    /// QPs and its restoration). A semi-infinite constraint (kedopt's clearance over the
    /// continuous workspace) gives its rows at the conditions it has learnt to be critical
    /// ([`Problem::learn`]); rows far from active may be left out. Default: none.
    fn explicit_rows(&self, _x: &[f64]) -> Vec<ExplicitRow> {
        vec![]
    }
    /// The values of [`Problem::explicit_rows`] alone (what feasibility tests need; override
    /// where the gradients cost more than the values).
    fn explicit_values(&self, x: &[f64]) -> Vec<f64> {
        self.explicit_rows(x).into_iter().map(|r| r.value).collect()
    }
    /// The first of the [`Problem::explicit_values`] below `-tol`, if any (what the
    /// evaluator's feasibility test asks; override where telling that a row holds costs less
    /// than its value).
    fn explicit_violation(&self, x: &[f64], tol: f64) -> Option<f64> {
        self.explicit_values(x).into_iter().find(|v| !(*v >= -tol))
    }
    /// The exact test of the explicit constraints over their whole set (for a clearance: the
    /// whole workspace): `Err` says which is broken and by how much. Probes may break it;
    /// a design that does is infeasible. Default: always met.
    fn explicit_check(&self, _x: &[f64]) -> Result<(), String> {
        Ok(())
    }
    /// Called once for every design that enters an evaluator's history, in history order
    /// (fresh or replayed, so a resumed run learns what the first session learnt): a
    /// semi-infinite constraint adds the design's critical conditions to its rows here.
    fn learn(&self, _x: &[f64]) {}
    /// The expensive black box: f1 at every workspace pose (Hz). Thread-safe; called from
    /// rayon workers.
    fn evaluate(&self, x: &[f64]) -> EvalOutcome;
    fn aggregate(&self) -> Aggregate {
        Aggregate::Min
    }
    /// What black-box constraint `k` of [`EvalOutcome::Ok`] is, in words (for a record's
    /// `violation`).
    fn constraint_name(&self, k: usize) -> String {
        format!("black-box constraint {k}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn aggregate_values() {
        let v = [3.0, 1.0, 2.0, 5.0];
        assert_eq!(Aggregate::Min.apply(&v), Some(1.0));
        assert_eq!(Aggregate::Mean.apply(&v), Some(2.75));
        assert_eq!(Aggregate::Quantile(0.0).apply(&v), Some(1.0));
        assert_eq!(Aggregate::Quantile(0.5).apply(&v), Some(2.0));
        assert_eq!(Aggregate::Quantile(1.0).apply(&v), Some(5.0));
        assert_eq!(Aggregate::Min.apply(&[]), None);
        assert_eq!(Aggregate::Min.apply(&[1.0, f64::NAN]), None);
    }

    proptest::proptest! {
        #[test]
        fn quantile_lies_between_min_and_max(v in proptest::collection::vec(-1e3f64..1e3, 1..60), q in 0.0f64..=1.0) {
            let lo = Aggregate::Min.apply(&v).unwrap();
            let hi = v.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
            let f = Aggregate::Quantile(q).apply(&v).unwrap();
            proptest::prop_assert!(lo <= f && f <= hi);
            proptest::prop_assert_eq!(Aggregate::Quantile(0.0).apply(&v).unwrap(), lo);
            let m = Aggregate::Mean.apply(&v).unwrap();
            proptest::prop_assert!(lo <= m + 1e-9 && m <= hi + 1e-9);
        }
    }
}
