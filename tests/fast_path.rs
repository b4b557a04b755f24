//! The fast path (assembly plan + sparse shift-invert Lanczos) against the dense oracle.

use kedopt::analysis::{
    model_frequencies, model_frequencies_on, pose_modes, workspace_frequencies,
    workspace_frequencies_on, AnalysisError, FastModel,
};
use kedopt::exec::Executor;
use kedopt::kinematics::{Pose, Workspace};
use kedopt::mechanism::{Design, ModelSpec, VARIABLES};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A design with every section size scaled by a factor in 0.5..2 of Table 1.
/// (Resampled until the geometry is valid: wide sections can make parts collide.)
fn random_design(rng: &mut ChaCha8Rng) -> Design {
    loop {
        let mut d = Design::default();
        for k in VARIABLES
            .iter()
            .filter(|k| k.ends_with(".w") || k.ends_with(".h"))
        {
            let v = d.get(k).unwrap();
            d.set(k, v * 2f64.powf(rng.random_range(-1.0..1.0)))
                .unwrap();
        }
        if d.check_geometry().is_ok() {
            return d;
        }
    }
}

/// A pose in the 30-degree tilt cone.
fn random_pose(rng: &mut ChaCha8Rng) -> Pose {
    let r = 30f64.to_radians().sin();
    loop {
        let (wx, wy) = (rng.random_range(-r..r), rng.random_range(-r..r));
        if wx * wx + wy * wy <= r * r {
            if let Some(p) = Pose::from_axis(wx, wy) {
                return p;
            }
        }
    }
}

fn check(design: &Design, pose: Pose, spec: ModelSpec, nev: usize, model: &FastModel) {
    let mesh = spec.mesh;
    let dense = pose_modes(design, pose, spec, nev).unwrap().eigen.values;
    let mut s = model.session();
    let fast = s.solve(pose, nev, false).unwrap().values.clone();
    // the frequency path (eigenvalues straight from the Lanczos tridiagonal)
    let hz: Vec<f64> = s.frequencies(pose, nev, false).unwrap();
    let values: Vec<f64> = hz
        .iter()
        .map(|f| (2.0 * std::f64::consts::PI * f).powi(2))
        .collect();
    assert_eq!(fast.len(), nev);
    for (what, got) in [("vectors", &fast), ("values only", &values)] {
        for (i, (a, b)) in got.iter().zip(&dense).enumerate() {
            let rel = (a - b).abs() / b;
            assert!(
                rel <= 1e-9,
                "{what}: mesh {mesh} mode {i}: fast {a} dense {b} rel {rel:e}\n{got:?}\n{dense:?}"
            );
        }
    }
}

#[test]
fn fast_matches_dense_random_designs_and_poses() {
    let mut rng = ChaCha8Rng::seed_from_u64(2015);
    for (mesh, designs, poses) in [(1usize, 16, 5), (2, 5, 3), (4, 2, 2)] {
        for _ in 0..designs {
            let d = random_design(&mut rng);
            let model = FastModel::new(&d, mesh).unwrap();
            for _ in 0..poses {
                let p = random_pose(&mut rng);
                for nev in [1, 2, 4, 6] {
                    check(&d, p, ModelSpec::from(mesh), nev, &model);
                }
            }
        }
    }
}

/// The same with Timoshenko beams (shear area 5/6 A, rotary inertia): the fast path takes
/// the element matrices of the model's beam theory, as the dense oracle does.
#[test]
fn fast_matches_dense_timoshenko() {
    let mut rng = ChaCha8Rng::seed_from_u64(13);
    for (mesh, designs, poses) in [(1usize, 8, 4), (2, 3, 2)] {
        let spec = ModelSpec::timoshenko(mesh);
        for _ in 0..designs {
            let d = random_design(&mut rng);
            let model = FastModel::new(&d, spec).unwrap();
            for _ in 0..poses {
                let p = random_pose(&mut rng);
                for nev in [1, 2, 4] {
                    check(&d, p, spec, nev, &model);
                }
            }
        }
    }
}

/// Warm starts along a chain of neighbouring poses give the oracle's values too.
#[test]
fn warm_started_chain_matches_dense() {
    let d = Design::default();
    let poses: Vec<Pose> = Workspace::default_cone()
        .samples()
        .unwrap()
        .iter()
        .map(|s| s.pose)
        .collect();
    let model = FastModel::new(&d, 1).unwrap();
    let chained = model_frequencies(&model, &poses, 4, false, 7).unwrap();
    for (p, f) in poses.iter().zip(&chained) {
        let dense = pose_modes(&d, *p, 1, 4).unwrap().frequencies_hz();
        for (a, b) in f.iter().zip(&dense) {
            assert!(
                ((a * a) - (b * b)).abs() <= 1e-9 * b * b,
                "{f:?} vs {dense:?}"
            );
        }
    }
}

/// Parallel equals sequential bit for bit, with and without warm-start chains, whatever the
/// pool size, for the library's plain executor and the CLI's tuned one (spinning helpers,
/// pinned pools).
#[test]
fn parallel_equals_sequential_bitwise() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let d = random_design(&mut rng);
    let poses: Vec<Pose> = Workspace::default_cone()
        .samples()
        .unwrap()
        .iter()
        .map(|s| s.pose)
        .collect();
    let bits =
        |f: &Vec<Vec<f64>>| -> Vec<u64> { f.iter().flatten().map(|v| v.to_bits()).collect() };
    let model = FastModel::new(&d, 1).unwrap();
    for exec in [Executor::plain(), Executor::tuned()] {
        for chain in [1, 3, 7] {
            let seq = model_frequencies(&model, &poses, 4, false, chain).unwrap();
            for threads in [1, 2, 3] {
                let pool = exec.pool_builder(threads).build().unwrap();
                let par = pool
                    .install(|| model_frequencies_on(&exec, &model, &poses, 4, chain))
                    .unwrap();
                assert_eq!(
                    bits(&par),
                    bits(&seq),
                    "{exec:?} chain {chain} threads {threads}"
                );
            }
        }
        // the optimiser's path (model setup, wake-up of the other workers, shared pose counter)
        for nev in [1, 2, 4] {
            let seq = workspace_frequencies(&d, &poses, 1, nev, false).unwrap();
            for threads in [2, 3] {
                let pool = exec.pool_builder(threads).build().unwrap();
                let par = pool
                    .install(|| workspace_frequencies_on(&exec, &d, &poses, 1, nev))
                    .unwrap();
                assert_eq!(
                    bits(&par),
                    bits(&seq),
                    "{exec:?} nev {nev} threads {threads}"
                );
            }
        }
    }
}

/// Breakdowns are error values, never NaN frequencies.
#[test]
fn errors_are_values() {
    let mut d = Design::default();
    d.plate1.mass = -5.0;
    d.plate1.inertia = [-0.04, -0.04, -0.06];
    match workspace_frequencies(&d, &[Pose::HOME], 1, 4, false) {
        Err(AnalysisError::Modal(_)) | Err(AnalysisError::Design(_)) => {}
        other => panic!("expected an error, got {other:?}"),
    }
    let mut d = Design::default();
    d.material.e = 0.0;
    assert!(workspace_frequencies(&d, &[Pose::HOME], 1, 4, false).is_err());
}
