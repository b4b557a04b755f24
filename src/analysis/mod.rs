//! One design at one pose or over the workspace: the model session ([`session`]: the
//! per-design data and a thread's pose solver), the shift policy of the frequency path
//! ([`shift`]), the pose scheduler ([`schedule`]: chains of poses handed to an
//! [`crate::exec::Executor`]) and the dense reference path ([`dense`]).

pub mod dense;
pub mod schedule;
pub mod session;
pub mod shift;
pub mod stiffness;

pub use dense::{
    pose_frequencies_dense, pose_modes, to_faer, workspace_frequencies_dense, PoseModes,
};
pub use schedule::{
    model_frequencies, model_frequencies_on, model_stiffness_on, workspace_frequencies,
    workspace_frequencies_and_stiffness_on, workspace_frequencies_on, WARM_CHAIN,
};
pub use session::{FastModel, PoseSession, SHIFT_HINTS};
pub use stiffness::{tool_stiffness_dense, StiffnessValues, ToolLoad, ToolStiffness};

use crate::fe::FeError;
use crate::kinematics::Pose;
use crate::mechanism::{Design, DesignError, ModelSpec};
use crate::modal::ModalError;

/// Why one pose of one design could not be analysed.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum AnalysisError {
    #[error(transparent)]
    Design(#[from] DesignError),
    #[error(transparent)]
    Fe(#[from] FeError),
    #[error(transparent)]
    Modal(#[from] ModalError),
}

/// faer runs single-threaded inside a pose: the parallelism is across poses (rayon), which
/// keeps results identical whatever the thread count.
pub fn init_threads() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| faer::set_global_parallelism(faer::Par::Seq));
}

/// Lowest `nev` natural frequencies [Hz] at one pose (fast path).
pub fn pose_frequencies(
    design: &Design,
    pose: Pose,
    model: impl Into<ModelSpec>,
    nev: usize,
) -> Result<Vec<f64>, AnalysisError> {
    init_threads();
    FastModel::for_modes(design, model, nev)?
        .session()
        .frequencies(pose, nev, false)
}
