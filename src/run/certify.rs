//! The certified workspace minimum of f1: the study's grid says how low f1 falls at its poses;
//! between them it may fall lower. This refines the minimum over the continuous workspace:
//!
//! 1. the workspace boundary is sampled densely ([`BOUNDARY_SAMPLES`] poses: the cone's rim
//!    every degree of azimuth, or the box's perimeter), in one parallel sweep;
//! 2. from the [`GRID_STARTS`] worst grid poses, a compass search (8 directions, the step
//!    halved [`SHRINKS`] times from half the grid spacing) descends inside the workspace, its
//!    polls projected back onto it; from the [`BOUNDARY_STARTS`] worst boundary samples a
//!    1-D compass search descends along the boundary.
//!
//! The cone is searched in the tool-axis projections `(w_x, w_y)`, where it is a disk (a
//! smooth one-to-one map of `(theta1, theta2)`, [`Pose::from_axis`]); the box in
//! `(theta1, theta2)` themselves. f1 is the least eigenvalue branch, a minimum of smooth
//! functions: its kinks point up, so they do not stop a descent. Every pose the search solves
//! and every grid pose count, so the certified minimum is never above the grid's. It is a
//! refinement, not an interval bound: a dip narrower than the grid spacing away from both the
//! worst grid poses and the boundary could still be missed (tests/certify.rs checks it against
//! a 65 x 65 grid).

use crate::analysis::{init_threads, model_frequencies_on, AnalysisError, FastModel, WARM_CHAIN};
use crate::exec::Executor;
use crate::kinematics::workspace::Sample;
use crate::kinematics::workspace::{Space, COMPASS_DIRS};
use crate::kinematics::{Pose, Workspace};
use crate::mechanism::{Design, ModelSpec};
use crate::results::{CertifiedMinimum, PoseAt};

/// Poses sampled on the workspace boundary.
pub const BOUNDARY_SAMPLES: usize = 360;
/// Local searches from the worst grid poses.
pub const GRID_STARTS: usize = 4;
/// Boundary searches from the worst boundary samples.
pub const BOUNDARY_STARTS: usize = 2;
/// Halvings of the compass step (from half the grid spacing to 1/8192 of it: 1.5e-5 in w on
/// the paper's grid, where f1 is flat to 1e-9 relative about a smooth minimum).
pub const SHRINKS: u32 = 12;
/// Moves at one step length at most (a bound on the cost; never reached in practice).
const MOVES: usize = 50;

pub(crate) fn pose_at(p: Pose) -> PoseAt {
    let w = p.w();
    PoseAt {
        theta1_deg: p.theta1.to_degrees(),
        theta2_deg: p.theta2.to_degrees(),
        wx: w.x,
        wy: w.y,
        tilt_deg: p.tilt().to_degrees(),
    }
}

/// The search's solves of the value (f1, or a stiffness at the tool), with the least found so
/// far. Each compass poll's points are solved together, in parallel by the executor, each
/// pose on its own (no warm start), so the result does not depend on the thread count.
struct Search<'m> {
    space: Space,
    eval: &'m mut dyn FnMut(&[Pose]) -> Result<Vec<f64>, AnalysisError>,
    evaluations: usize,
    best: (f64, [f64; 2]),
}

impl Search<'_> {
    /// The value at every point of `us` (projected onto the workspace), in order.
    fn f1s(&mut self, us: &[[f64; 2]]) -> Result<Vec<f64>, AnalysisError> {
        let us: Vec<[f64; 2]> = us.iter().map(|&u| self.space.project(u)).collect();
        let poses: Vec<Pose> = us.iter().map(|&u| self.space.pose(u)).collect();
        let f = (self.eval)(&poses)?;
        self.evaluations += f.len();
        for (&fv, &u) in f.iter().zip(&us) {
            if fv < self.best.0 {
                self.best = (fv, u);
            }
        }
        Ok(f)
    }

    fn f1(&mut self, u: [f64; 2]) -> Result<f64, AnalysisError> {
        Ok(self.f1s(&[u])?[0])
    }

    /// Compass search inside the workspace from `u` (f1 there `f`).
    fn interior(&mut self, mut u: [f64; 2], mut f: f64) -> Result<(), AnalysisError> {
        let mut h = self.space.step();
        for _ in 0..=SHRINKS {
            for _ in 0..MOVES {
                let polls: Vec<[f64; 2]> = COMPASS_DIRS
                    .iter()
                    .map(|d| self.space.project([u[0] + h[0] * d[0], u[1] + h[1] * d[1]]))
                    .filter(|&v| v != u)
                    .collect();
                let fs = self.f1s(&polls)?;
                let mut next: Option<(f64, [f64; 2])> = None;
                for (&fv, &v) in fs.iter().zip(&polls) {
                    if fv < f && next.is_none_or(|(fb, _)| fv < fb) {
                        next = Some((fv, v));
                    }
                }
                match next {
                    Some((fv, v)) => (f, u) = (fv, v),
                    None => break,
                }
            }
            h = [h[0] / 2.0, h[1] / 2.0];
        }
        Ok(())
    }

    /// Compass search along the boundary from parameter `t` (f1 there `f`).
    fn along_boundary(&mut self, mut t: f64, mut f: f64) -> Result<(), AnalysisError> {
        let mut dt = 1.0 / BOUNDARY_SAMPLES as f64;
        for _ in 0..=SHRINKS {
            for _ in 0..MOVES {
                let ab = self.f1s(&[self.space.boundary(t + dt), self.space.boundary(t - dt)])?;
                let (a, b) = (ab[0], ab[1]);
                if a < f && a <= b {
                    (f, t) = (a, t + dt);
                } else if b < f {
                    (f, t) = (b, t - dt);
                } else {
                    break;
                }
            }
            dt /= 2.0;
        }
        Ok(())
    }
}

/// The least f1 of `design` over the continuous workspace `ws`, refined from the grid
/// `samples` whose f1 is `grid_f1` (one value per sample, as the report's map has it).
pub fn certify_minimum(
    design: &Design,
    model: ModelSpec,
    ws: &Workspace,
    samples: &[Sample],
    grid_f1: &[f64],
    exec: &Executor,
) -> Result<CertifiedMinimum, AnalysisError> {
    certify_worst(design, model, ws, samples, grid_f1, &[], exec).map(|(c, _)| c)
}

/// As [`certify_minimum`], with the pose where the least f1 was found, exactly as solved
/// (the exchange method adds it to the pose set), and a local search from each of `extra`
/// too (the poses an exchange method added: where earlier designs had their minimum).
pub fn certify_worst(
    design: &Design,
    model: ModelSpec,
    ws: &Workspace,
    samples: &[Sample],
    grid_f1: &[f64],
    extra: &[Pose],
    exec: &Executor,
) -> Result<(CertifiedMinimum, Pose), AnalysisError> {
    certify_least(design, model, ws, samples, grid_f1, extra, |fast, poses| {
        Ok(model_frequencies_on(exec, fast, poses, 1, WARM_CHAIN)?
            .iter()
            .map(|f| f[0])
            .collect())
    })
}

/// The search of [`search_least`] on one model of the design (for the sweep and the
/// searches), `per_pose` the value searched at given poses.
fn certify_least(
    design: &Design,
    model: ModelSpec,
    ws: &Workspace,
    samples: &[Sample],
    grid: &[f64],
    extra: &[Pose],
    per_pose: impl Fn(&FastModel, &[Pose]) -> Result<Vec<f64>, AnalysisError>,
) -> Result<(CertifiedMinimum, Pose), AnalysisError> {
    init_threads();
    design.check_geometry()?;
    let fast = FastModel::for_modes(design, model, 1)?;
    let w = search_least(ws, samples, grid, extra, &mut |poses| {
        per_pose(&fast, poses)
    })?;
    Ok(certified_of(&w, model))
}

/// A search's result as the reports' certified minimum, with the pose it was found at.
fn certified_of(w: &Least, model: ModelSpec) -> (CertifiedMinimum, Pose) {
    (
        CertifiedMinimum {
            grid_hz: w.grid,
            grid_pose: pose_at(w.grid_pose),
            certified_hz: w.least,
            pose: pose_at(w.pose),
            on_boundary: w.on_boundary,
            gap_hz: w.grid - w.least,
            gap_percent: 100.0 * (w.grid - w.least) / w.grid,
            boundary_samples: BOUNDARY_SAMPLES,
            starts: w.starts,
            evaluations: w.evaluations,
            model: model_label(model),
        },
        w.pose,
    )
}

/// [`certify_worst`] for the least lateral stiffness at the tool (`maximise = "stiffness"`):
/// the same search over the same workspace, `grid_k` the value at every sample [N/um]; the
/// result's `*_hz` fields then hold N/um.
#[allow(clippy::too_many_arguments)]
pub fn certify_worst_stiffness(
    design: &Design,
    model: ModelSpec,
    ws: &Workspace,
    samples: &[Sample],
    grid_k: &[f64],
    extra: &[Pose],
    load: &crate::analysis::ToolLoad,
    exec: &Executor,
) -> Result<(CertifiedMinimum, Pose), AnalysisError> {
    certify_least(design, model, ws, samples, grid_k, extra, |fast, poses| {
        Ok(
            crate::analysis::model_stiffness_on(exec, fast, poses, load)?
                .iter()
                .map(|s| s.k_n_per_um.lateral_min)
                .collect(),
        )
    })
}

/// What [`search_least`] found.
pub struct Least {
    /// Least value over the grid, and where.
    pub grid: f64,
    pub grid_pose: Pose,
    /// Least value found over the continuous workspace, and where.
    pub least: f64,
    pub pose: Pose,
    pub on_boundary: bool,
    pub starts: usize,
    /// Poses solved.
    pub evaluations: usize,
}

/// The search of the module documentation for any per-pose value that is a minimum of smooth
/// functions (f1; the least lateral stiffness at the tool, 1 / the largest eigenvalue of a
/// compliance): `grid` holds the value at every sample, `eval` solves a batch of poses.
pub fn search_least(
    ws: &Workspace,
    samples: &[Sample],
    grid: &[f64],
    extra: &[Pose],
    eval: &mut dyn FnMut(&[Pose]) -> Result<Vec<f64>, AnalysisError>,
) -> Result<Least, AnalysisError> {
    assert_eq!(samples.len(), grid.len(), "one value per grid sample");
    let space = Space::of(ws);
    let mut order: Vec<usize> = (0..samples.len()).collect();
    order.sort_by(|&a, &b| grid[a].total_cmp(&grid[b]));
    let g0 = *order.first().expect("a workspace has poses");
    let grid_least = grid[g0];

    // 1. The boundary, densely, in one parallel sweep.
    let ts: Vec<f64> = (0..BOUNDARY_SAMPLES)
        .map(|k| k as f64 / BOUNDARY_SAMPLES as f64)
        .collect();
    let rim: Vec<Pose> = ts.iter().map(|&t| space.pose(space.boundary(t))).collect();
    let rim_f1 = eval(&rim)?;

    // 2. Local searches.
    let mut search = Search {
        space,
        eval,
        evaluations: BOUNDARY_SAMPLES,
        best: (grid_least, space.coords(&samples[g0])),
    };
    for (k, &f) in rim_f1.iter().enumerate() {
        if f < search.best.0 {
            search.best = (f, space.boundary(ts[k]));
        }
    }
    let starts = order.len().min(GRID_STARTS);
    for &g in &order[..starts] {
        search.interior(space.coords(&samples[g]), grid[g])?;
    }
    for p in extra {
        let u = space.coords_of(p);
        let f = search.f1(u)?;
        search.interior(u, f)?;
    }
    let mut rim_order: Vec<usize> = (0..rim_f1.len()).collect();
    rim_order.sort_by(|&a, &b| rim_f1[a].total_cmp(&rim_f1[b]));
    for &k in &rim_order[..BOUNDARY_STARTS.min(rim_order.len())] {
        search.along_boundary(ts[k], rim_f1[k])?;
    }
    let (least, u) = search.best;
    Ok(Least {
        grid: grid_least,
        grid_pose: samples[g0].pose,
        least,
        pose: space.pose(u),
        on_boundary: space.on_boundary(u),
        starts: starts + extra.len() + BOUNDARY_STARTS.min(rim_f1.len()),
        evaluations: search.evaluations,
    })
}

/// The FE model as reports name it.
pub fn model_label(model: ModelSpec) -> String {
    let beams = match model.beam {
        crate::fe::BeamTheory::EulerBernoulli => "Euler-Bernoulli beams".to_string(),
        crate::fe::BeamTheory::Timoshenko { shear_coefficient } => {
            format!("Timoshenko beams (shear area {shear_coefficient:.3} A)")
        }
    };
    format!("{beams}, mesh {}", model.mesh)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::study::Study;

    /// Self-consistency: the compass polls solved in parallel give the certified minimum bit
    /// for bit as on one thread (each pose is solved on its own, without warm start).
    #[test]
    fn parallel_certification_equals_sequential_bit_for_bit() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("studies/ci.toml");
        let study = Study::load(&path).unwrap();
        let poses: Vec<Pose> = study.samples.iter().map(|s| s.pose).collect();
        let f1: Vec<f64> = crate::analysis::workspace_frequencies_on(
            &Executor::sequential(),
            study.design(),
            &poses,
            study.model(),
            1,
        )
        .unwrap()
        .iter()
        .map(|f| f[0])
        .collect();
        let run = |exec: &Executor| {
            certify_minimum(
                study.design(),
                study.model(),
                &study.workspace,
                &study.samples,
                &f1,
                exec,
            )
            .unwrap()
        };
        let a = run(&Executor::sequential());
        let b = run(&Executor::plain());
        assert_eq!(a, b);
        assert!(a.certified_hz <= a.grid_hz);
    }
}
