//! How far a reported frequency can be trusted: the members' slenderness, the workspace
//! minimum of f1 refined off the grid, and (paper study) the other beam theory's frequencies.

use serde::{Deserialize, Serialize};

/// Below this span over larger section side a report warns that the member is a block rather
/// than a beam.
pub const STUBBY_SLENDERNESS: f64 = 2.0;

/// One section group's slenderness at the reported design.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SlendernessRow {
    pub group: String,
    /// Segment length, node to node [m].
    pub span_m: f64,
    /// The larger side of the section [m].
    pub depth_m: f64,
    /// `span_m / depth_m`.
    pub slenderness: f64,
}

impl SlendernessRow {
    /// The member lies below [`STUBBY_SLENDERNESS`].
    pub fn stubby(&self) -> bool {
        self.slenderness < STUBBY_SLENDERNESS
    }
}

/// A pose of the workspace as reports name it.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PoseAt {
    pub theta1_deg: f64,
    pub theta2_deg: f64,
    /// Tool-axis projections (paper Fig. 9).
    pub wx: f64,
    pub wy: f64,
    pub tilt_deg: f64,
}

/// The minimum of f1 over the continuous workspace, refined from the grid: the workspace
/// boundary sampled densely, then local searches from the worst grid and boundary poses.
/// `certified_hz <= grid_hz` always (the grid poses are among those searched).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CertifiedMinimum {
    /// Least f1 over the study's grid [Hz], and where.
    pub grid_hz: f64,
    pub grid_pose: PoseAt,
    /// Least f1 found over the continuous workspace [Hz], and where.
    pub certified_hz: f64,
    pub pose: PoseAt,
    /// The certified minimum lies on the workspace boundary.
    pub on_boundary: bool,
    /// `grid_hz - certified_hz` [Hz] (>= 0).
    pub gap_hz: f64,
    /// The gap in percent of `grid_hz`.
    pub gap_percent: f64,
    /// Poses sampled on the boundary.
    pub boundary_samples: usize,
    /// Local searches run.
    pub starts: usize,
    /// Poses solved in all.
    pub evaluations: usize,
    /// The FE model the frequencies are of, e.g. "Timoshenko beams (shear area 0.833 A), mesh 1".
    #[serde(default)]
    pub model: String,
}

/// One mode at the home pose by both beam theories (paper study).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BeamRow {
    pub mode: usize,
    pub euler_bernoulli_hz: f64,
    pub timoshenko_hz: f64,
    /// `(timoshenko - euler_bernoulli) / euler_bernoulli`, in percent.
    pub difference_percent: f64,
}

/// The home-pose frequencies of the study's design by both beam theories, mode by mode (the
/// k-th lowest of each; a pair may swap where the theories order two modes differently).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BeamComparison {
    /// Shear area factor of the Timoshenko column.
    pub shear_coefficient: f64,
    pub mesh: usize,
    pub rows: Vec<BeamRow>,
}

/// One pair of members' least clearance over the continuous workspace, and where.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ClearanceRow {
    /// "member / member" (docs/model.md Sect. 7).
    pub pair: String,
    /// Least signed clearance [m] (negative: they overlap by that depth).
    pub clearance_m: f64,
    pub pose: PoseAt,
}

/// The members' clearance of one design over the continuous workspace (docs/model.md
/// Sect. 7): every rule pair refined from a dense sweep, the least of them, the artifact pairs
/// (reported, never constrained) and the least clearance at every map pose.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ClearanceReport {
    /// The study's `min_clearance_m` [m].
    pub min_clearance_m: f64,
    /// The least clearance over the rule pairs [m], its pair and pose.
    pub least: ClearanceRow,
    /// Every rule pair, least first.
    pub rules: Vec<ClearanceRow>,
    /// The pairs that overlap even for Table 1, least first.
    pub artifacts: Vec<ClearanceRow>,
    /// The least clearance over the rule pairs at every map pose [m], in the map's order.
    pub map_m: Vec<f64>,
}
