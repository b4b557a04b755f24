//! A Pareto study: the front of worst-case first frequency against mass.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use super::{ConstraintRow, DesignReport, Provenance, VariableRow};
use crate::optim::Status;

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FrontPoint {
    pub cap_kg: f64,
    pub mass_kg: f64,
    #[serde(with = "crate::results::nullable")]
    pub objective_hz: f64,
    pub design: BTreeMap<String, f64>,
    pub status: Status,
    /// Model evaluations of this cap's run.
    pub evaluations: usize,
    /// The least f1 of this design over the continuous workspace (`objective = "min"`
    /// only; the certified minimum, docs/fidelity.md), never above `objective_hz`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub certified_hz: Option<f64>,
    /// The least clearance of this design's rule pairs over the continuous workspace [m].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub clearance_m: Option<f64>,
    /// With a stiffness floor: this design's least lateral stiffness at the tool over the
    /// poses the floor was imposed at [N/um].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stiffness_min_n_per_um: Option<f64>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CapRun {
    pub cap_kg: f64,
    pub status: Status,
    pub evaluations: usize,
    pub wall_s: f64,
    /// Best feasible F against this run's own evaluations.
    pub convergence: Vec<(usize, f64)>,
    pub best: Option<FrontPoint>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ParetoResults {
    pub kind: String,
    pub provenance: Provenance,
    pub version: String,
    pub seed: u64,
    pub study_sha256: String,
    /// The aggregation of f1 over the poses: `min`, `mean` or `quantile Q`.
    #[serde(default = "crate::results::default_objective")]
    pub objective: String,
    pub solver: String,
    /// The non-dominated set of the caps' optima, ascending in mass.
    pub front: Vec<FrontPoint>,
    /// Model evaluations of the whole sweep (one shared cache: no design twice).
    pub evaluations: usize,
    pub wall_s: f64,
    pub runs: Vec<CapRun>,
    /// (mass, F) of every design evaluated without error, whatever cap it was evaluated for.
    pub cloud: Vec<(f64, f64)>,
    pub baseline: DesignReport,
    /// The front point nearest `[optimise] mass_max_kg` (the reference mass), analysed in full.
    pub chosen: DesignReport,
    /// How many of the `cloud`'s designs broke the cap of the run that evaluated them (`None`
    /// in results.json files written before it was counted).
    #[serde(default)]
    pub cloud_over_cap: Option<usize>,
    /// The free variables: bounds, start, and (as `optimum`) the chosen point's value.
    #[serde(default)]
    pub variables: Vec<VariableRow>,
    /// Every constraint at the baseline and at the chosen point, the mass cap being the
    /// chosen point's.
    #[serde(default)]
    pub constraints: Vec<ConstraintRow>,
    /// Why the baseline is infeasible under the chosen point's cap and the study's other
    /// constraints; empty when it is feasible.
    #[serde(default)]
    pub baseline_violations: Vec<String>,
    /// `[optimise] f1_min_hz` and `stiffness_min_n_per_um`: the floors every cap kept at
    /// every pose (absent: none).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub f1_min_hz: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stiffness_min_n_per_um: Option<f64>,
    /// The tolerances `kedopt check` applies when this file is the baseline (absent in
    /// files written before: check then uses the same built-in rules).
    #[serde(default)]
    pub check_tolerances: Option<super::CheckTolerances>,
}
