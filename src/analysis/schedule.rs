//! The pose scheduler: a design over the workspace. The poses are split into fixed chains of
//! [`WARM_CHAIN`] (each chain starts from a reset session), ordered for the threads to take
//! (`costly_first`), and run by the caller's [`Executor`]; the chains are fixed by the pose
//! order alone, so the bits do not depend on the executor or the thread count.

use super::session::{FastModel, PoseSession};
use super::stiffness::{ToolLoad, ToolStiffness};
use super::{init_threads, AnalysisError};
use crate::exec::Executor;
use crate::kinematics::Pose;
use crate::linalg::lanes::LANES;
use crate::mechanism::{Design, ModelSpec};

/// Poses per warm-start chain in [`workspace_frequencies`]: chains are fixed by the pose
/// order alone, so the bits do not depend on the thread count.
pub const WARM_CHAIN: usize = 1;

/// The library's executor for a `parallel` flag: the current pool, nothing spun or pinned.
fn plain(parallel: bool) -> Executor {
    if parallel {
        Executor::plain()
    } else {
        Executor::sequential()
    }
}

/// Frequencies at every pose, in pose order (fast path: one [`FastModel`] per design).
/// `parallel` spreads fixed chains of [`WARM_CHAIN`] poses over rayon's current pool (no
/// spinning: see [`workspace_frequencies_on`] for the executor the CLI chooses); each chain
/// starts from a reset session, so both give identical bits whatever the thread count.
pub fn workspace_frequencies(
    design: &Design,
    poses: &[Pose],
    model: impl Into<ModelSpec>,
    nev: usize,
    parallel: bool,
) -> Result<Vec<Vec<f64>>, AnalysisError> {
    workspace_frequencies_on(&plain(parallel), design, poses, model, nev)
}

/// [`workspace_frequencies`] run by `exec`: the design's model is built on the calling thread
/// (with a spinning executor, while the pool's other workers are woken), then the poses.
pub fn workspace_frequencies_on(
    exec: &Executor,
    design: &Design,
    poses: &[Pose],
    model: impl Into<ModelSpec>,
    nev: usize,
) -> Result<Vec<Vec<f64>>, AnalysisError> {
    init_threads();
    design.check_geometry()?;
    let model = model.into();
    let setup = || FastModel::for_modes(design, model, nev).map(Model::Owned);
    chains_on(exec, setup, poses, nev, WARM_CHAIN)
}

/// [`workspace_frequencies_on`] and the least lateral stiffness at the tool [N/um] at every
/// pose, on one model: each chain's frequencies as there (the same bits), then each of its
/// poses' static solve (a stiffness floor's values, `[optimise] stiffness_min_n_per_um`).
pub fn workspace_frequencies_and_stiffness_on(
    exec: &Executor,
    design: &Design,
    poses: &[Pose],
    model: impl Into<ModelSpec>,
    nev: usize,
    load: &ToolLoad,
) -> Result<(Vec<Vec<f64>>, Vec<f64>), AnalysisError> {
    init_threads();
    design.check_geometry()?;
    let model = model.into();
    // cold poses in batches, as `lanes_on`, each batch's static solves after its frequencies
    let order = sweep_order(poses);
    let batches = batches(&order);
    let mut run = exec.design(batches.len());
    let fast = FastModel::for_modes(design, model, nev)?;
    run.ready();
    let fast = &fast;
    let items: Vec<usize> = (0..batches.len()).collect();
    let out = run.map(&items, |s: &mut Option<PoseSession>, b| {
        let s = s.get_or_insert_with(|| fast.session());
        let ps: Vec<Pose> = batches[b].iter().map(|&i| poses[i]).collect();
        let f = s.frequencies_batch(&ps, nev)?;
        let k = ps
            .iter()
            .map(|&p| s.stiffness(p, load).map(|t| t.k_n_per_um.lateral_min))
            .collect::<Result<Vec<_>, _>>()?;
        Ok::<_, AnalysisError>((f, k))
    });
    let mut f = vec![Vec::new(); poses.len()];
    let mut k = vec![0.0; poses.len()];
    for (b, res) in batches.iter().zip(out) {
        let (bf, bk) = match res {
            Ok(v) => v,
            Err(e) => {
                // the error the pose-by-pose loop meets first (the batch's, should it find none)
                let mut s = fast.session();
                for &p in poses {
                    s.frequencies(p, nev, false)?;
                    s.stiffness(p, load)?;
                }
                return Err(e);
            }
        };
        for ((&i, fi), ki) in b.iter().zip(bf).zip(bk) {
            f[i] = fi;
            k[i] = ki;
        }
    }
    Ok((f, k))
}

/// As [`workspace_frequencies`] for a prepared model and a chosen chain length (1: no warm
/// start).
pub fn model_frequencies(
    model: &FastModel,
    poses: &[Pose],
    nev: usize,
    parallel: bool,
    chain: usize,
) -> Result<Vec<Vec<f64>>, AnalysisError> {
    model_frequencies_on(&plain(parallel), model, poses, nev, chain)
}

/// [`model_frequencies`] run by `exec`.
pub fn model_frequencies_on(
    exec: &Executor,
    model: &FastModel,
    poses: &[Pose],
    nev: usize,
    chain: usize,
) -> Result<Vec<Vec<f64>>, AnalysisError> {
    chains_on(exec, || Ok(Model::Borrowed(model)), poses, nev, chain)
}

/// The chains of `chain` poses of `model` (from `setup`, run between the start of the design
/// and its poses) by `exec`, results in pose order.
fn chains_on<'m>(
    exec: &Executor,
    setup: impl FnOnce() -> Result<Model<'m>, AnalysisError>,
    poses: &[Pose],
    nev: usize,
    chain: usize,
) -> Result<Vec<Vec<f64>>, AnalysisError> {
    let chain = chain.max(1);
    if chain == 1 {
        return lanes_on(exec, setup, poses, nev);
    }
    let work: Vec<&[Pose]> = poses.chunks(chain).collect();
    let mut run = exec.design(work.len());
    let model = setup()?;
    run.ready();
    let model: &FastModel = &model;
    let chains = run.map(&costly_first(&work), |s: &mut Option<PoseSession>, i| {
        let s = s.get_or_insert_with(|| model.session());
        s.reset();
        work[i]
            .iter()
            .map(|&p| s.frequencies(p, nev, chain > 1))
            .collect::<Result<Vec<_>, _>>()
    });
    let chains: Vec<Vec<Vec<f64>>> = chains.into_iter().collect::<Result<_, _>>()?;
    Ok(chains.into_iter().flatten().collect())
}

/// Cold poses (no warm start) in batches of [`LANES`] ([`PoseSession::frequencies_batch`]):
/// the poses in the threads' order ([`costly_first`], so the poses whose home-pose shift
/// fails share batches and step their shifts together), cut into batches, results in pose
/// order; the bits are those of one pose at a time. A batch with an error: the poses one by
/// one in pose order, so that the error is the one the per-pose loop meets first.
fn lanes_on<'m>(
    exec: &Executor,
    setup: impl FnOnce() -> Result<Model<'m>, AnalysisError>,
    poses: &[Pose],
    nev: usize,
) -> Result<Vec<Vec<f64>>, AnalysisError> {
    let order = sweep_order(poses);
    let batches = batches(&order);
    let mut run = exec.design(batches.len());
    let model = setup()?;
    run.ready();
    let model: &FastModel = &model;
    let items: Vec<usize> = (0..batches.len()).collect();
    let out = run.map(&items, |s: &mut Option<PoseSession>, b| {
        let s = s.get_or_insert_with(|| model.session());
        let ps: Vec<Pose> = batches[b].iter().map(|&i| poses[i]).collect();
        s.frequencies_batch(&ps, nev)
    });
    let mut f = vec![Vec::new(); poses.len()];
    for (b, res) in batches.iter().zip(out) {
        let Ok(v) = res else {
            let mut s = model.session();
            return poses
                .iter()
                .map(|&p| s.frequencies(p, nev, false))
                .collect();
        };
        for (&i, fi) in b.iter().zip(v) {
            f[i] = fi;
        }
    }
    Ok(f)
}

/// The static response at the tool at every pose, in pose order, run by `exec` (each pose on
/// its own: a static solve has no warm start, so the bits do not depend on the threads).
pub fn model_stiffness_on(
    exec: &Executor,
    model: &FastModel,
    poses: &[Pose],
    load: &ToolLoad,
) -> Result<Vec<ToolStiffness>, AnalysisError> {
    let work: Vec<&[Pose]> = poses.chunks(1).collect();
    let mut run = exec.design(work.len());
    run.ready();
    let out = run.map(&costly_first(&work), |s: &mut Option<PoseSession>, i| {
        let s = s.get_or_insert_with(|| model.session());
        s.stiffness(work[i][0], load)
    });
    out.into_iter().collect()
}

/// The poses in the order a design's sweep solves them ([`costly_first`]: largest tilt
/// first, ties in pose order), as indices into `poses`; cut into [`LANES`] they are the
/// sweep's batches (for `kedopt bench`).
pub fn sweep_order(poses: &[Pose]) -> Vec<usize> {
    let singles: Vec<&[Pose]> = poses.chunks(1).collect();
    costly_first(&singles)
}

/// The sweep's batches: [`LANES`] poses each in the threads' order. (The last 5 poses in
/// batches of 2, 2 and 1, so that the threads' last items are short, ran 3 % slower on two
/// threads: a batch of two costs nearly what one of four does.)
pub fn batches(order: &[usize]) -> Vec<&[usize]> {
    order.chunks(LANES).collect()
}

/// A model built for the design or one the caller prepared.
type Model<'a> = std::borrow::Cow<'a, FastModel>;

/// The chains in the order the threads take them: largest tilt first. The poses far from
/// home are the ones whose home-pose shift fails (they factor twice: 58 us instead of 47 us
/// on the paper's grid, all 14 of them at tilts of 0.38 rad or more), and the last items
/// taken decide how long one thread waits for the other: ending on the cheap poses near
/// home halves that wait. Ties keep the pose order, so the order is fixed by the poses.
pub(super) fn costly_first(chains: &[&[Pose]]) -> Vec<usize> {
    let tilt = |c: &[Pose]| {
        c.iter()
            .map(|p| p.theta1 * p.theta1 + p.theta2 * p.theta2)
            .fold(0.0f64, f64::max)
    };
    let mut order: Vec<usize> = (0..chains.len()).collect();
    order.sort_by(|&a, &b| tilt(chains[b]).total_cmp(&tilt(chains[a])));
    order
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::Workspace;

    /// The parallel loop takes the default grid's chains largest tilt first (a permutation,
    /// ties in pose order), so it ends on the poses at and around home; a chain's tilt is its
    /// largest pose's.
    #[test]
    fn costly_first_orders_by_tilt_and_keeps_ties_in_pose_order() {
        let samples = Workspace::default_cone().samples().unwrap();
        let poses: Vec<Pose> = samples.iter().map(|s| s.pose).collect();
        let t2 = |p: &Pose| p.theta1 * p.theta1 + p.theta2 * p.theta2;
        let chains: Vec<&[Pose]> = poses.chunks(1).collect();
        let order = costly_first(&chains);
        let mut seen = order.clone();
        seen.sort();
        assert_eq!(seen, (0..poses.len()).collect::<Vec<_>>());
        for w in order.windows(2) {
            let (a, b) = (t2(&poses[w[0]]), t2(&poses[w[1]]));
            assert!(a > b || (a == b && w[0] < w[1]), "{w:?}");
        }
        assert_eq!(poses[*order.last().unwrap()], Pose::HOME);
        let pairs: Vec<&[Pose]> = poses.chunks(2).collect();
        let order = costly_first(&pairs);
        let worst = |c: &[Pose]| c.iter().map(t2).fold(0.0, f64::max);
        for w in order.windows(2) {
            assert!(worst(pairs[w[0]]) >= worst(pairs[w[1]]));
        }
    }

    /// Issue 3: F = min over the 49 default poses of f1 = 80.976 Hz at w_y = +-0.5, w_x = 0.
    /// Also: parallel equals sequential bit for bit; the f1 map is symmetric about w_y = 0 and
    /// falls as |w_y| grows (paper Fig. 9).
    #[test]
    fn table1_worst_case_and_fig9_trend() {
        let samples = Workspace::default_cone().samples().unwrap();
        let poses: Vec<Pose> = samples.iter().map(|s| s.pose).collect();
        let d = Design::default();
        let par = workspace_frequencies(&d, &poses, 1, 4, true).unwrap();
        let seq = workspace_frequencies(&d, &poses, 1, 4, false).unwrap();
        for (a, b) in par.iter().zip(&seq) {
            for (x, y) in a.iter().zip(b) {
                assert_eq!(x.to_bits(), y.to_bits());
            }
        }
        let (imin, fmin) =
            par.iter()
                .map(|f| f[0])
                .enumerate()
                .fold(
                    (0, f64::INFINITY),
                    |a, (i, f)| if f < a.1 { (i, f) } else { a },
                );
        assert!((fmin - 80.976).abs() < 5e-3, "F = {fmin}");
        assert!(samples[imin].wx.abs() < 1e-12 && (samples[imin].wy.abs() - 0.5).abs() < 1e-12);
        let f1 = |wx: f64, wy: f64| {
            let i = samples
                .iter()
                .position(|s| (s.wx - wx).abs() < 1e-9 && (s.wy - wy).abs() < 1e-9)
                .unwrap();
            par[i][0]
        };
        for k in 0..=4 {
            let wy = 0.125 * k as f64;
            assert!(
                (f1(0.0, wy) - f1(0.0, -wy)).abs() < 1e-6 * f1(0.0, wy),
                "symmetry at w_y = {wy}"
            );
            if k > 0 {
                assert!(f1(0.0, wy) < f1(0.0, wy - 0.125), "f1 falls with |w_y|");
            }
        }
    }
}
