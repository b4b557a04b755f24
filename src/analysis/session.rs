//! The model session of one design: the per-design data shared by every pose and thread
//! ([`FastModel`]: the assembly plan, the symbolic analysis, the home-pose shift hints) and a
//! thread's reusable state for solving poses one after another ([`PoseSession`]).

use std::sync::{Arc, Mutex};

use super::shift::ShiftSteps;
use super::stiffness::{ToolLoad, ToolStiffness};
use super::AnalysisError;
use crate::fe::plan::{AssemblyPlan, PlanWorkspace, Remap};
use crate::kinematics::Pose;
use crate::linalg::lanes::LANES;
use crate::linalg::SymSparse;
use crate::mechanism::{build, Design, ModelSpec};
use crate::modal::{hz, FastEigen, FastOptions, FastSolver, LaneShift, Shift, SolveMode, Symbolic};

/// Per-design data of the fast path, computed once and shared (read-only) by all poses and
/// threads: the assembly plan (structure of T, scatter maps, local element matrices) and the
/// symbolic analysis of the reduced pattern (RCM ordering, envelope), which does not change
/// with the pose.
#[derive(Clone, Debug)]
pub struct FastModel {
    design: Design,
    model: ModelSpec,
    plan: AssemblyPlan,
    symbolic: Arc<Symbolic>,
    /// The plan's scatter maps into the solver's envelope arrays.
    remap: Remap,
    opts: FastOptions,
    /// The lowest eigenvalues at the home pose (at most [`SHIFT_HINTS`], see
    /// [`FastModel::for_modes`]): the shifts of [`FastSolver::solve_shifted_into`]
    /// (empty if that solve failed).
    pub(super) home: Vec<f64>,
}

/// Eigenvalues kept from the home pose: shifts for up to `SHIFT_HINTS - 1` wanted modes.
pub const SHIFT_HINTS: usize = 6;

/// Symbolic analyses (RCM ordering, envelope, scatter maps) by sparsity pattern. Every design
/// of the mechanism at one mesh has the same reduced pattern, so an optimisation analyses it
/// once instead of once per design (about 0.2 ms of the 0.45 ms per-design setup); the
/// analysis is a function of the pattern alone, so a cached one gives the same bits.
fn shared_symbolic(k: &SymSparse, m: &SymSparse) -> Result<Arc<Symbolic>, AnalysisError> {
    static CACHE: Mutex<Vec<Arc<Symbolic>>> = Mutex::new(Vec::new());
    /// Patterns kept (one per mesh in practice).
    const KEEP: usize = 8;
    if let Some(s) = CACHE
        .lock()
        .unwrap_or_else(|e| e.into_inner())
        .iter()
        .find(|s| s.matches(k, m))
    {
        return Ok(s.clone());
    }
    let s = Arc::new(Symbolic::new(k, m)?);
    let mut c = CACHE.lock().unwrap_or_else(|e| e.into_inner());
    if c.len() >= KEEP {
        c.remove(0);
    }
    c.push(s.clone());
    Ok(s)
}

impl FastModel {
    /// Analyse a design's topology at the home pose (`model`: the mesh and beam theory; a
    /// bare mesh count is the Euler-Bernoulli model, [`ModelSpec`]).
    pub fn new(design: &Design, model: impl Into<ModelSpec>) -> Result<FastModel, AnalysisError> {
        Self::with_options(design, model, Self::default_options())
    }

    /// [`FastModel::new`] for solves of up to `nev` modes: the home-pose solve then finds
    /// only the `nev + 1` eigenvalues the shifts need (at most [`SHIFT_HINTS`]); for the
    /// optimiser's first mode 2 instead of 6, 10 Lanczos steps instead of 14. A session asked
    /// for more modes than that solves without a shift.
    pub fn for_modes(
        design: &Design,
        model: impl Into<ModelSpec>,
        nev: usize,
    ) -> Result<FastModel, AnalysisError> {
        Self::build_with(
            design,
            model.into(),
            Self::default_options(),
            (nev + 1).min(SHIFT_HINTS),
        )
    }

    /// Options of the frequency path: no inverse-iteration polish of the vectors (the
    /// eigenvalues come from the Rayleigh-Ritz step and already agree with the oracle to
    /// 1e-9; the polish only sharpens vectors), and a looser sanity gate on the true residual,
    /// whose rounding floor `eps ||K|| / lambda` reaches 1e-6 at 8 elements per segment
    /// (convergence itself is governed by the Lanczos tolerance).
    pub fn default_options() -> FastOptions {
        FastOptions {
            polish: false,
            residual_tol: 1e-4,
            ..FastOptions::default()
        }
    }

    pub fn with_options(
        design: &Design,
        model: impl Into<ModelSpec>,
        opts: FastOptions,
    ) -> Result<FastModel, AnalysisError> {
        Self::build_with(design, model.into(), opts, SHIFT_HINTS)
    }

    /// The model with `hints` home-pose eigenvalues for the shifts.
    fn build_with(
        design: &Design,
        model: ModelSpec,
        opts: FastOptions,
        hints: usize,
    ) -> Result<FastModel, AnalysisError> {
        let mech = build(design, Pose::HOME, model)?;
        let plan = AssemblyPlan::new(&mech.frame)?;
        let (k, m) = plan.pattern();
        let symbolic = shared_symbolic(&k, &m)?;
        let check_mass = opts.check_mass;
        let env = symbolic.profile();
        let remap = plan.remap(symbolic.k_positions(), symbolic.m_positions(), env, env)?;
        let spec = model;
        let mut model = FastModel {
            design: design.clone(),
            model: spec,
            plan,
            symbolic,
            remap,
            // M is checked once per design (at the home pose, below) instead of at every
            // pose: the per-pose Lanczos still rejects an indefinite M through negative
            // M-norms, but without the pivot.
            opts: FastOptions {
                check_mass: false,
                ..opts
            },
            home: Vec::new(),
        };
        // One home-pose solve per design, deterministic, so every thread's poses use the
        // same shifts; M is checked on the same assembly.
        let nh = hints.min(model.n().saturating_sub(1));
        let mut s = model.session();
        s.assemble_prepared(&mech.frame, nh.max(1))?;
        if check_mass {
            s.solver.check_mass_prepared()?;
        }
        let home = if nh >= 2 {
            // Hints only (each pose's inertia certifies its own count), so no Sturm check.
            s.solve_values(nh, SolveMode::Hints)
                .ok()
                .map(|_| s.out.values.clone())
        } else {
            None
        };
        drop(s);
        model.home = home.unwrap_or_default();
        Ok(model)
    }

    /// Number of reduced coordinates.
    pub fn n(&self) -> usize {
        self.plan.n()
    }

    /// Buffers for solving poses one after another (one per thread). The buffers of the
    /// thread's last session are reused: allocating and zeroing them cost about half a
    /// pose, once per session, and a design in two threads has several sessions.
    pub fn session(&self) -> PoseSession<'_> {
        let (ws, sws) = SPARE.with(|s| s.borrow_mut().take()).unwrap_or_default();
        PoseSession {
            model: self,
            csr: None,
            ws,
            solver: FastSolver::from_shared_with(self.symbolic.clone(), self.opts.clone(), sws),
            out: FastEigen::empty(),
            prev: FastEigen::empty(),
            have_prev: false,
            rhs: Vec::new(),
            lane_out: std::array::from_fn(|_| FastEigen::empty()),
        }
    }
}

#[cfg(test)]
thread_local! {
    /// Lanes batched, left to the unshifted solve, left to the scalar solve, finished alone on
    /// the scalar shifted solve (this thread).
    static LANE_PATHS: std::cell::RefCell<[usize; 4]> = const { std::cell::RefCell::new([0; 4]) };
}

thread_local! {
    /// Buffers of this thread's last dropped [`PoseSession`].
    static SPARE: std::cell::RefCell<Option<(PlanWorkspace, crate::modal::Workspace)>> =
        const { std::cell::RefCell::new(None) };
}

impl Drop for PoseSession<'_> {
    fn drop(&mut self) {
        // an empty solver in its place allocates nothing
        let empty = FastSolver::from_shared(self.model.symbolic.clone(), FastOptions::default());
        let solver = std::mem::replace(&mut self.solver, empty);
        let spare = (std::mem::take(&mut self.ws), solver.into_workspace());
        // during thread teardown the slot may be gone: then the buffers are just freed
        let _ = SPARE.try_with(|s| *s.borrow_mut() = Some(spare));
    }
}

/// Reusable per-thread state of the fast path: K and M values on the fixed pattern, the
/// assembly and solver workspaces, the last solution (for warm starts).
pub struct PoseSession<'a> {
    model: &'a FastModel,
    /// K and M on the CSR pattern, for the vector path (made on first use).
    csr: Option<(SymSparse, SymSparse)>,
    ws: PlanWorkspace,
    pub(super) solver: FastSolver,
    out: FastEigen,
    prev: FastEigen,
    have_prev: bool,
    /// Load columns of the static solve at the tool (made on first use).
    rhs: Vec<f64>,
    /// The values of a batch's lanes ([`PoseSession::frequencies_batch`]).
    lane_out: [FastEigen; LANES],
}

impl PoseSession<'_> {
    /// Forget the previous pose: the next solve starts cold and gives the same bits as a
    /// fresh session.
    pub fn reset(&mut self) {
        self.have_prev = false;
        self.solver.reset_history();
    }

    /// Assemble and solve one pose (eigenvalues and vectors); `warm`: start Lanczos from the
    /// previous pose's vectors.
    pub fn solve(
        &mut self,
        pose: Pose,
        nev: usize,
        warm: bool,
    ) -> Result<&FastEigen, AnalysisError> {
        let mech = build(&self.model.design, pose, self.model.model)?;
        self.solve_frame(&mech.frame, nev, warm)
    }

    /// Assemble and solve a frame of the model's topology.
    pub fn solve_frame(
        &mut self,
        frame: &crate::fe::Frame,
        nev: usize,
        warm: bool,
    ) -> Result<&FastEigen, AnalysisError> {
        let (k, m) = self.csr.get_or_insert_with(|| self.model.plan.pattern());
        self.model.plan.assemble_into(frame, &mut self.ws, k, m)?;
        std::mem::swap(&mut self.prev, &mut self.out);
        let w = if warm && self.have_prev {
            Some(&self.prev)
        } else {
            None
        };
        self.have_prev = false;
        self.solver
            .solve_into(k, m, nev, SolveMode::Pairs, w, &mut self.out)?;
        self.have_prev = true;
        Ok(&self.out)
    }

    /// Wall time [s] of the three phases of [`PoseSession::frequencies`] (cold start): the
    /// frame at the pose, the assembly with joint elimination, the modal solve (for
    /// `kedopt bench`).
    pub fn phase_times(&mut self, pose: Pose, nev: usize) -> Result<[f64; 3], AnalysisError> {
        use std::time::Instant;
        self.reset();
        let t0 = Instant::now();
        let mech = build(&self.model.design, pose, self.model.model)?;
        let t1 = Instant::now();
        self.assemble_prepared(&mech.frame, nev)?;
        let t2 = Instant::now();
        self.solve_values(nev, SolveMode::Values)?;
        let t3 = Instant::now();
        std::hint::black_box(&self.out);
        Ok([t1 - t0, t2 - t1, t3 - t2].map(|d| d.as_secs_f64()))
    }

    /// Lowest `nev` eigenvalues `omega^2` at one pose, cold start, no vectors: an LDLt of
    /// `K - sigma M` at the design's home-pose shift when there is one, up to two more at
    /// shifts stepped from it where its inertia or Lanczos refuses it
    /// ([`PoseSession::solve_values`]), otherwise Cholesky of K, Lanczos and the Sturm check.
    fn frequency_values(&mut self, pose: Pose, nev: usize) -> Result<Vec<f64>, AnalysisError> {
        self.reset();
        let mech = build(&self.model.design, pose, self.model.model)?;
        self.assemble_prepared(&mech.frame, nev)?;
        self.solve_values(nev, SolveMode::Values)?;
        Ok(self.out.values.clone())
    }

    /// Assemble straight into the solver's envelope arrays (no CSR copy, no scatter).
    fn assemble_prepared(
        &mut self,
        frame: &crate::fe::Frame,
        nev: usize,
    ) -> Result<(), AnalysisError> {
        let (kb, mb) = self.solver.prepared_buffers(nev);
        self.model
            .plan
            .assemble_remapped(frame, &mut self.ws, kb, mb, &self.model.remap)?;
        Ok(())
    }

    /// The modal part of [`PoseSession::frequency_values`] on the K and M written by
    /// [`PoseSession::assemble_prepared`] (into `self.out`).
    fn solve_values(&mut self, nev: usize, mode: SolveMode) -> Result<(), AnalysisError> {
        // the shifts the policy gives, then the unshifted solve
        let mut shifts = ShiftSteps::new(&self.model.home, nev);
        if !self.step_shifts(&mut shifts, nev)? {
            self.solver.solve_prepared_into(nev, mode, &mut self.out)?;
        }
        Ok(())
    }

    /// The shifted solves of `steps` from its current shift on the prepared K and M, each
    /// declined one forgetting the solver's history; `true`: one solved (values in
    /// `self.out`), `false`: the shifts ran out (the unshifted solve is the caller's).
    fn step_shifts(&mut self, steps: &mut ShiftSteps, nev: usize) -> Result<bool, AnalysisError> {
        while let Some(s) = steps.shift() {
            match self.solver.solve_shifted_prepared(nev, s, &mut self.out)? {
                Shift::Solved => return Ok(true),
                declined => {
                    self.solver.reset_history();
                    steps.declined(declined);
                }
            }
        }
        Ok(false)
    }

    /// The static response at the tool at one pose ([`super::stiffness`]): the frame, the
    /// assembly into the solver's envelope, one Cholesky of K (no modal solve).
    pub fn stiffness(
        &mut self,
        pose: Pose,
        load: &ToolLoad,
    ) -> Result<ToolStiffness, AnalysisError> {
        self.reset();
        let mech = build(&self.model.design, pose, self.model.model)?;
        self.assemble_prepared(&mech.frame, 1)?;
        self.tool_response(&mech, load)
    }

    /// The lowest `nev` frequencies [Hz] and the static response at the tool at one pose, on
    /// one assembly (cold start, as [`PoseSession::frequencies`] without `warm`; the
    /// frequencies are the same bits).
    pub fn frequencies_and_stiffness(
        &mut self,
        pose: Pose,
        nev: usize,
        load: &ToolLoad,
    ) -> Result<(Vec<f64>, ToolStiffness), AnalysisError> {
        self.reset();
        let mech = build(&self.model.design, pose, self.model.model)?;
        self.assemble_prepared(&mech.frame, nev)?;
        self.solve_values(nev, SolveMode::Values)?;
        let f = self.out.values.iter().map(|&l| hz(l)).collect();
        Ok((f, self.tool_response(&mech, load)?))
    }

    fn tool_response(
        &mut self,
        mech: &crate::mechanism::Mechanism,
        load: &ToolLoad,
    ) -> Result<ToolStiffness, AnalysisError> {
        super::stiffness::tool_response(
            &self.model.plan,
            &self.ws,
            &mut self.solver,
            &mech.frame,
            &mech.config,
            load,
            &mut self.rhs,
        )
    }

    /// [`PoseSession::frequencies`] (cold start) at each of `poses`, in order, with the same
    /// bits: the poses are assembled one by one and solved [`LANES`] at a time by the
    /// batched shifted solve ([`FastSolver::solve_shifted_lanes`]), each lane through the
    /// shift policy's steps as the scalar solve takes them; a lane the shifts do not solve
    /// gets the unshifted solve on its own, a lane the batch cannot follow the whole scalar
    /// solve, and a batch with any error is solved pose by pose (which meets the error where
    /// the scalar loop does).
    pub fn frequencies_batch(
        &mut self,
        poses: &[Pose],
        nev: usize,
    ) -> Result<Vec<Vec<f64>>, AnalysisError> {
        let mut all = Vec::with_capacity(poses.len());
        for chunk in poses.chunks(LANES) {
            match self.lanes_chunk(chunk, nev) {
                Some(v) => all.extend(v),
                None => {
                    for &p in chunk {
                        all.push(self.frequencies(p, nev, false)?);
                    }
                }
            }
        }
        Ok(all)
    }

    /// One batch of [`PoseSession::frequencies_batch`]; `None`: solve it pose by pose.
    fn lanes_chunk(&mut self, chunk: &[Pose], nev: usize) -> Option<Vec<Vec<f64>>> {
        let first = ShiftSteps::new(&self.model.home, nev);
        if chunk.len() < 2 || chunk.len() > LANES || first.shift().is_none() {
            return None;
        }
        self.reset();
        let mechs = chunk
            .iter()
            .map(|&p| build(&self.model.design, p, self.model.model))
            .collect::<Result<Vec<_>, _>>()
            .ok()?;
        // spare lanes work on a copy of a real pose (no garbage, no slow arithmetic)
        let frames: [&crate::fe::Frame; LANES] =
            std::array::from_fn(|l| &mechs[l.min(chunk.len() - 1)].frame);
        let (kb, mb) = self.solver.lane_buffers(nev);
        let whole = self
            .model
            .plan
            .assemble_remapped_lanes(frames, &mut self.ws, kb, mb, &self.model.remap)
            .ok()?;
        if !whole {
            // a frame the plan's local matrices do not fit: pose by pose
            for (l, f) in frames.iter().enumerate() {
                self.assemble_prepared(f, nev).ok()?;
                self.solver.stash_lane(l);
            }
        }
        let k = chunk.len();
        let mut steps = vec![first; k];
        let mut vals: Vec<Option<Vec<f64>>> = vec![None; k];
        // lanes left to the unshifted solve (shifts exhausted) or the whole scalar solve
        let mut plain = vec![false; k];
        let mut scalar = vec![false; k];
        loop {
            let sigma: [Option<f64>; LANES] = std::array::from_fn(|l| {
                (l < k && vals[l].is_none() && !plain[l] && !scalar[l])
                    .then(|| steps[l].shift())
                    .flatten()
            });
            let active = sigma.iter().filter(|s| s.is_some()).count();
            if active == 0 {
                break;
            }
            if active == 1 {
                // a lane round costs about 2.3 scalar solves whatever the lanes it carries:
                // a lone lane (one whose shift was declined) finishes on the scalar solve,
                // which its lane solve replicates op for op (the same bits)
                let l = sigma.iter().position(Option::is_some)?;
                self.solver.restore_lane(l, nev);
                // its shift was declined: the history forgotten, as `solve_values` does
                self.solver.reset_history();
                if self.step_shifts(&mut steps[l], nev).ok()? {
                    vals[l] = Some(self.out.values.iter().map(|&v| hz(v)).collect());
                } else {
                    plain[l] = true;
                }
                #[cfg(test)]
                LANE_PATHS.with(|c| c.borrow_mut()[3] += 1);
                break;
            }
            let res = self
                .solver
                .solve_shifted_lanes(nev, sigma, &mut self.lane_out)
                .ok()?;
            for l in 0..k {
                match res[l] {
                    LaneShift::Idle => {}
                    LaneShift::Done(Shift::Solved) => {
                        vals[l] = Some(self.lane_out[l].values.iter().map(|&v| hz(v)).collect())
                    }
                    LaneShift::Done(declined) => {
                        steps[l].declined(declined);
                        plain[l] = steps[l].shift().is_none();
                    }
                    LaneShift::Scalar => scalar[l] = true,
                }
            }
        }
        #[cfg(test)]
        LANE_PATHS.with(|c| {
            let mut c = c.borrow_mut();
            c[0] += chunk.len();
            c[1] += plain.iter().filter(|&&v| v).count();
            c[2] += scalar.iter().filter(|&&v| v).count();
        });
        for l in 0..k {
            if plain[l] {
                self.solver.reset_history();
                self.solver.restore_lane(l, nev);
                self.solver
                    .solve_prepared_into(nev, SolveMode::Values, &mut self.out)
                    .ok()?;
                vals[l] = Some(self.out.values.iter().map(|&v| hz(v)).collect());
            } else if scalar[l] {
                vals[l] = Some(self.frequencies(chunk[l], nev, false).ok()?);
            }
        }
        vals.into_iter().collect()
    }

    /// Lowest `nev` frequencies [Hz] at one pose.
    pub fn frequencies(
        &mut self,
        pose: Pose,
        nev: usize,
        warm: bool,
    ) -> Result<Vec<f64>, AnalysisError> {
        if !warm {
            return Ok(self
                .frequency_values(pose, nev)?
                .into_iter()
                .map(hz)
                .collect());
        }
        // a chain: the next pose starts from this one's vectors
        Ok(self
            .solve(pose, nev, warm)?
            .values
            .iter()
            .map(|&l| hz(l))
            .collect())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Self-consistency (the batch is the one-by-one solve reordered, not a new method): the
    /// batched poses have the bits of the poses solved one by one, for the paper's design and
    /// grid, Timoshenko beams, mesh 2, compliant joints and drives, a held-out design, nev 1
    /// to 6 (6: no shift, the batch declines), poses up to 1.2 rad (where the home-pose shift
    /// fails and the lanes step their shifts, some to the unshifted solve), and batches of
    /// one to four poses.
    #[test]
    fn batched_poses_have_the_bits_of_one_by_one() {
        use crate::kinematics::Workspace;
        use crate::mechanism::ModelSpec;
        let grid: Vec<Pose> = Workspace::default_cone()
            .samples()
            .unwrap()
            .iter()
            .map(|s| s.pose)
            .collect();
        let wide: Vec<Pose> = (0..40)
            .map(|i| {
                let a = i as f64 * 0.61;
                let r = 0.05 + 1.15 * (i as f64 / 39.0);
                Pose::new(r * a.cos(), r * a.sin())
            })
            .collect();
        let compliant = crate::mechanism::design::compliant_test_design();
        let mut held_out = Design::default();
        held_out.r1 *= 1.1;
        held_out.l_ab *= 0.9;
        let cases: Vec<(Design, ModelSpec, &[Pose])> = vec![
            (Design::default(), ModelSpec::euler_bernoulli(1), &grid),
            (Design::default(), ModelSpec::euler_bernoulli(1), &wide),
            (Design::default(), ModelSpec::timoshenko(1), &grid),
            (
                Design::default(),
                ModelSpec::euler_bernoulli(2),
                &grid[..13],
            ),
            (compliant, ModelSpec::euler_bernoulli(1), &wide),
            (held_out, ModelSpec::timoshenko(1), &wide),
        ];
        LANE_PATHS.with(|c| *c.borrow_mut() = [0; 4]);
        for (d, spec, poses) in &cases {
            for nev in [1, 2, 4, 6] {
                let model = FastModel::for_modes(d, *spec, nev).unwrap();
                let mut s = model.session();
                let one: Vec<Vec<u64>> = poses
                    .iter()
                    .map(|&p| {
                        let f = s.frequencies(p, nev, false).unwrap();
                        f.iter().map(|v| v.to_bits()).collect()
                    })
                    .collect();
                // every batch size, and the poses cut so that batches of 1 to 4 occur
                for cut in [poses.len(), 3, 2, 1] {
                    let mut got = Vec::new();
                    for c in poses.chunks(cut) {
                        got.extend(s.frequencies_batch(c, nev).unwrap());
                    }
                    let got: Vec<Vec<u64>> = got
                        .iter()
                        .map(|f| f.iter().map(|v| v.to_bits()).collect())
                        .collect();
                    assert_eq!(got, one, "{spec:?} nev {nev} batches of {cut}");
                }
            }
        }
        let [batched, plain, scalar, alone] = LANE_PATHS.with(|c| *c.borrow());
        eprintln!(
            "lanes: {batched} batched, {plain} unshifted, {scalar} scalar, {alone} finished alone"
        );
        // the paths the batch takes besides the plain lanes were taken
        assert!(
            batched > 1000 && plain > 0 && alone > 0,
            "{batched} batched, {plain} unshifted, {alone} finished alone"
        );
    }

    /// A session on buffers left by a bigger solve (a thread's spare) gives the bits of one on
    /// a fresh thread, nev 1 and 4.
    #[test]
    fn reused_session_buffers_give_fresh_bits() {
        let model = FastModel::new(&Design::default(), 1).unwrap();
        let poses = [Pose::HOME, Pose::new(0.3, -0.2), Pose::new(-0.1, 0.45)];
        let run = move |m: &FastModel| -> Vec<u64> {
            let mut s = m.session();
            let mut v = Vec::new();
            for nev in [1, 4] {
                for &p in &poses {
                    v.extend(
                        s.frequencies(p, nev, false)
                            .unwrap()
                            .iter()
                            .map(|f| f.to_bits()),
                    );
                }
            }
            v
        };
        let m2 = model.clone();
        let fresh = std::thread::spawn(move || run(&m2)).join().unwrap();
        {
            // leave this thread's spare buffers sized for 10 pairs with vectors
            let mut s = model.session();
            s.solve(Pose::new(0.2, 0.1), 10, false).unwrap();
        }
        assert_eq!(run(&model), fresh);
    }
}
