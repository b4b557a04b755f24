//! A solvers study: every solver from every starting point at equal budget.

use serde::{Deserialize, Serialize};

use super::Provenance;
use crate::optim::Status;

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SolverRun {
    pub solver: String,
    pub seed: u64,
    pub start: Vec<f64>,
    pub status: Status,
    #[serde(with = "crate::results::nullable")]
    pub final_hz: f64,
    #[serde(with = "crate::results::nullable")]
    pub final_mass_kg: f64,
    pub evaluations: usize,
    pub wall_s: f64,
    /// Best feasible F against this run's evaluations.
    pub convergence: Vec<(usize, f64)>,
}

/// Evaluations until a convergence trace (best feasible F against evaluations) first
/// reached `target`.
pub fn evaluations_to(convergence: &[(usize, f64)], target: f64) -> Option<usize> {
    convergence.iter().find(|p| p.1 >= target).map(|p| p.0)
}

impl SolverRun {
    /// Evaluations until the best feasible F first reached `target`.
    pub fn evaluations_to(&self, target: f64) -> Option<usize> {
        evaluations_to(&self.convergence, target)
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SolverSummary {
    pub solver: String,
    pub runs: usize,
    /// Median evaluations to 95 % / 99 % of the best F any run found (None: not reached by
    /// at least half of the runs).
    pub median_evals_95: Option<f64>,
    pub median_evals_99: Option<f64>,
    pub reached_95: usize,
    pub reached_99: usize,
    #[serde(with = "crate::results::nullable")]
    pub median_final_hz: f64,
    #[serde(with = "crate::results::nullable")]
    pub best_final_hz: f64,
    #[serde(with = "crate::results::nullable")]
    pub worst_final_hz: f64,
    #[serde(with = "crate::results::nullable")]
    pub median_wall_s: f64,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SolversResults {
    pub kind: String,
    pub provenance: Provenance,
    pub budget: usize,
    pub mass_max_kg: f64,
    pub variables: Vec<String>,
    pub poses: usize,
    #[serde(with = "crate::results::nullable")]
    pub best_hz: f64,
    #[serde(with = "crate::results::nullable")]
    pub baseline_hz: f64,
    pub runs: Vec<SolverRun>,
    /// Stock solvers driving `kedopt eval` from the same starts (`tools/peers/compare.py`
    /// writes them to `peers.json`; `kedopt report` merges them in). The summary and
    /// `best_hz` then cover kedopt's runs and the peers' alike.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub peers: Option<Peers>,
    pub summary: Vec<SolverSummary>,
    /// The best design kedopt's own runs found, and its members' slenderness (absent in
    /// files written before).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub best_design: Option<BestDesign>,
}

/// The best design of a solvers study's own runs.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BestDesign {
    pub solver: String,
    pub seed: u64,
    pub objective_hz: f64,
    pub design: std::collections::BTreeMap<String, f64>,
    pub slenderness: Vec<super::SlendernessRow>,
}

/// Peer solvers run through `kedopt eval` as a black box (mass a black-box constraint).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Peers {
    /// The command that produced them, to rerun them.
    pub command: String,
    /// The driver and the solver versions it reported.
    pub tool: String,
    pub budget: usize,
    pub runs: Vec<PeerRun>,
}

/// One peer run from the start of one seed.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PeerRun {
    pub solver: String,
    pub seed: u64,
    /// Best feasible F (None: no feasible evaluation).
    pub final_hz: Option<f64>,
    /// Distinct designs evaluated.
    pub evaluations: usize,
    pub wall_s: f64,
    /// Best feasible F against evaluations, at every improvement.
    pub convergence: Vec<(usize, f64)>,
}

impl PeerRun {
    /// Evaluations until the best feasible F first reached `target`.
    pub fn evaluations_to(&self, target: f64) -> Option<usize> {
        evaluations_to(&self.convergence, target)
    }
}
