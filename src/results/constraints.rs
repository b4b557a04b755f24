//! The study's constraints evaluated at the baseline (the study design) and at the optimum:
//! what a reader needs to see which constraints are active and whether the baseline that the
//! optimum is compared with was itself feasible.

use serde::{Deserialize, Serialize};

/// One constraint `expression <= upper` at the baseline and at the optimum. The slack is
/// `upper - value`: negative where the constraint is broken.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ConstraintRow {
    /// "total mass", a `[[optimise.linear]]` name, or a geometry rule.
    pub name: String,
    /// `mass`, `linear` or `geometry`.
    pub kind: String,
    /// The left-hand side in study keys, e.g. `link.h - 4 link.w`.
    pub expression: String,
    /// Unit of the expression and the bound (`kg` or `m`).
    pub unit: String,
    pub upper: f64,
    /// A strict rule (`expression < upper`; geometry rules whose equality is impossible).
    #[serde(default)]
    pub strict: bool,
    pub baseline_value: f64,
    pub baseline_slack: f64,
    pub optimum_value: f64,
    pub optimum_slack: f64,
}

impl ConstraintRow {
    /// The scale a slack at `value` is judged on: the bound's or the value's, at least 1e-3.
    pub fn scale(&self, value: f64) -> f64 {
        self.upper.abs().max(value.abs()).max(1e-3)
    }
}

/// One tolerance of `kedopt check`: how far the run may be from the baseline, measured as
/// `relative_to` says, and why that much.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Tolerance {
    pub value: f64,
    /// `baseline value` (|run - baseline| / |baseline|), `variable range`
    /// (|run - baseline| / (upper - lower)) or `absolute`.
    pub relative_to: String,
    pub why: String,
}

/// The tolerances a run's results.json carries for `kedopt check`: a blessed copy of it
/// (a baseline) keeps them, so the gate's tolerances are stored with the baseline.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CheckTolerances {
    pub objective_hz: Tolerance,
    pub mass_kg: Tolerance,
    /// Every free design value, as a share of its variable's range.
    pub design: Tolerance,
    /// Model evaluations (absolute); the status must be equal.
    pub evaluations: Tolerance,
}
