//! Helpers shared by the integration tests: a dense generalized eigen-solve that keeps every
//! eigenpair (also zero and slightly negative ones), and mode classification.

#![allow(dead_code)]

use faer::{Mat, Side};
use kedopt::analysis::to_faer;
use kedopt::fe::{Assembled, Frame};
use nalgebra::Vector3;

/// All eigenpairs of `K x = lambda M x`, also for a singular K: shifted inverse iteration's
/// dense analogue. `K + sigma M = L L'`, `C = L^-1 M L^-T`, `C y = mu y`,
/// `lambda = 1 / mu - sigma`, `x = L^-T y / sqrt(mu)`. The low modes are the large mu, which
/// the symmetric eigensolver resolves to relative accuracy; rigid-body modes come out as
/// |lambda| of order eps * sigma. `sigma = 0` needs a positive definite K.
/// Returns ascending eigenvalues and M-normalised eigenvectors.
pub fn full_eigen(k: &Mat<f64>, m: &Mat<f64>, sigma: f64) -> (Vec<f64>, Vec<Vec<f64>>) {
    let n = k.nrows();
    let a = Mat::from_fn(n, n, |i, j| k[(i, j)] + sigma * m[(i, j)]);
    let llt = a.llt(Side::Lower).expect("K + sigma M positive definite");
    let l = llt.L();
    let mut x = m.clone();
    l.solve_lower_triangular_in_place(x.as_mut());
    let mut c = x.transpose().to_owned();
    l.solve_lower_triangular_in_place(c.as_mut());
    let c = Mat::from_fn(n, n, |i, j| 0.5 * (c[(i, j)] + c[(j, i)]));
    let evd = c.self_adjoint_eigen(Side::Lower).expect("eigen converged");
    let s = evd.S();
    let u = evd.U();
    let mut v = Mat::from_fn(n, n, |i, q| u[(i, n - 1 - q)] / s[n - 1 - q].sqrt());
    l.transpose().solve_upper_triangular_in_place(v.as_mut());
    let values = (0..n).map(|q| 1.0 / s[n - 1 - q] - sigma).collect();
    let vectors = (0..n)
        .map(|j| (0..n).map(|i| v[(i, j)]).collect())
        .collect();
    (values, vectors)
}

/// `full_eigen` of an assembled frame.
pub fn full_eigen_of(a: &Assembled, sigma: f64) -> (Vec<f64>, Vec<Vec<f64>>) {
    full_eigen(&to_faer(&a.k), &to_faer(&a.m), sigma)
}

/// Deformation family of a straight-beam mode, in the beam's local axes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Family {
    /// Translation along local x.
    Axial,
    /// Bending in the local x-y plane (v, r_z): stiffness E I_z.
    BendY,
    /// Bending in the local x-z plane (w, r_y): stiffness E I_y.
    BendZ,
    /// Rotation about local x.
    Torsion,
}

/// Classify a mode `q` of a frame whose beams all lie along `ex` with local axes `ex, ey, ez`.
/// Rotations are scaled by the length `l` so that all four measures have units of length^2.
/// Returns the dominant family and its share of the total (1 for a pure mode).
pub fn classify(
    frame: &Frame,
    a: &Assembled,
    q: &[f64],
    axes: [Vector3<f64>; 3],
    l: f64,
) -> (Family, f64) {
    let [ex, ey, ez] = axes;
    let mut e = [0.0f64; 4];
    for ent in 0..frame.entities() {
        let v = a.reduction.expand(ent, q);
        let t = Vector3::new(v[0], v[1], v[2]);
        let r = Vector3::new(v[3], v[4], v[5]);
        e[0] += t.dot(&ex).powi(2);
        e[1] += t.dot(&ey).powi(2) + (l * r.dot(&ez)).powi(2);
        e[2] += t.dot(&ez).powi(2) + (l * r.dot(&ey)).powi(2);
        e[3] += (l * r.dot(&ex)).powi(2);
    }
    let total: f64 = e.iter().sum();
    let (i, max) = e
        .iter()
        .copied()
        .enumerate()
        .max_by(|a, b| a.1.partial_cmp(&b.1).unwrap())
        .unwrap();
    let fam = [Family::Axial, Family::BendY, Family::BendZ, Family::Torsion][i];
    (fam, max / total)
}

/// Relative error `(got - want) / want`.
pub fn rel(got: f64, want: f64) -> f64 {
    (got - want) / want
}

/// The built `kedopt` binary, run from the crate root.
pub fn kedopt() -> std::process::Command {
    let mut c = std::process::Command::new(env!("CARGO_BIN_EXE_kedopt"));
    c.current_dir(env!("CARGO_MANIFEST_DIR"));
    c
}

/// A fresh, empty temporary directory named for the test and this process.
pub fn tmp(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("kedopt-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// `toml` written as `<name>.toml` in a fresh temporary folder: the folder and the file.
fn study_in_tmp(name: &str, toml: &str) -> (std::path::PathBuf, std::path::PathBuf) {
    let dir = tmp(name);
    std::fs::create_dir_all(&dir).unwrap();
    let study = dir.join(format!("{name}.toml"));
    std::fs::write(&study, toml).unwrap();
    (dir, study)
}

/// Run `cmd`, which must succeed (its stderr shown if it does not).
fn succeeds(cmd: &mut std::process::Command) {
    let out = cmd.output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// Write `toml` as `<name>.toml` in a fresh temporary folder and `kedopt run` it into `out`
/// there: the folder (the study file's, for more commands) and the report's Markdown.
pub fn run_study_text(name: &str, toml: &str) -> (std::path::PathBuf, String) {
    let (dir, study) = study_in_tmp(name, toml);
    succeeds(
        kedopt()
            .args(["run", study.to_str().unwrap(), "-o"])
            .arg(dir.join("out")),
    );
    let md = std::fs::read_to_string(dir.join("out/report.md")).unwrap();
    (dir, md)
}

/// Write `toml` as `<name>.toml` in a fresh temporary folder and `kedopt run <name>.toml` from
/// there, as a user would, so that the report goes where it does by default
/// (`reports/<study>/` in that folder): the folder.
pub fn run_study_in_place(name: &str, toml: &str) -> std::path::PathBuf {
    let (dir, _) = study_in_tmp(name, toml);
    succeeds(
        kedopt()
            .current_dir(&dir)
            .args(["run", &format!("{name}.toml")]),
    );
    dir
}

/// The study text `src`, as file `bad.toml`, is refused with the file and `key` named.
pub fn assert_refused(src: &str, key: &str) {
    let err = kedopt::study::Study::from_source("bad.toml", src)
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("bad.toml") && err.contains(key),
        "should be refused naming {key}:\n{src}\n{err}"
    );
}

/// The poses of [`polar_min_of`]'s grid: home, then `n - 1` radii `s i / (n - 1)` times `n`
/// azimuths `2 pi j / n` (`s = sin tilt_max`).
pub fn polar_poses(tilt_max: f64, n: usize) -> Vec<kedopt::kinematics::Pose> {
    use kedopt::kinematics::Pose;
    let s = tilt_max.sin();
    let mut poses = vec![Pose::HOME];
    for i in 1..n {
        let r = s * i as f64 / (n - 1) as f64;
        for j in 0..n {
            let phi = std::f64::consts::TAU * j as f64 / n as f64;
            poses.push(Pose::from_axis(r * phi.cos(), r * phi.sin()).unwrap());
        }
    }
    poses
}

/// Least f1 of `design` over a polar grid of the cone `tilt_max`: `n` radii `s i / (n - 1)`
/// (`s = sin tilt_max`) times `n` azimuths `2 pi j / n`, so it samples the rim, where a
/// Cartesian grid has few points (brute force on the fast path, itself checked against the
/// dense oracle in tests/fast_path.rs).
pub fn polar_min_of(
    design: &kedopt::mechanism::Design,
    model: kedopt::mechanism::ModelSpec,
    tilt_max: f64,
    n: usize,
) -> f64 {
    let poses = polar_poses(tilt_max, n);
    kedopt::analysis::workspace_frequencies(design, &poses, model, 1, true)
        .unwrap()
        .iter()
        .map(|f| f[0])
        .fold(f64::INFINITY, f64::min)
}

/// The first natural frequency [Hz] of an Euler-Bernoulli cantilever (length `l`, bending
/// stiffness `ei`, mass per length `rho_a`) whose root is held by a rotational spring `k_r`
/// and free to turn but not to translate: the first root of the 4 x 4 determinant of
/// `w = c1 cosh bx + c2 sinh bx + c3 cos bx + c4 sin bx` under `w(0) = 0`,
/// `EI w''(0) = k_r w'(0)`, `w''(l) = w'''(l) = 0` (Blevins, *Formulas for Natural Frequency
/// and Mode Shape*, 1979, Ch. 8, elastically restrained beams), by a scan and bisection.
pub fn blevins_root_spring_f1(l: f64, ei: f64, rho_a: f64, k_r: f64) -> f64 {
    let det = |b: f64| {
        let bl = b * l;
        let (ch, sh, c, s) = (bl.cosh(), bl.sinh(), bl.cos(), bl.sin());
        // rows: w(0), EI w''(0) - k_r w'(0), w''(l), w'''(l) (common factors of b dropped
        // where they do not change the root)
        nalgebra::Matrix4::new(
            1.0,
            0.0,
            1.0,
            0.0,
            ei * b * b,
            -k_r * b,
            -ei * b * b,
            -k_r * b,
            ch,
            sh,
            -c,
            -s,
            sh,
            ch,
            s,
            -c,
        )
        .determinant()
    };
    let step = 0.01 / l;
    let mut lo = 0.05 / l;
    let mut hi = lo + step;
    while det(lo).signum() == det(hi).signum() {
        lo = hi;
        hi += step;
        assert!(hi * l < 5.0, "no root below bL = 5");
    }
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if det(lo).signum() == det(mid).signum() {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let b = 0.5 * (lo + hi);
    b * b * (ei / rho_a).sqrt() / (2.0 * std::f64::consts::PI)
}

/// A report's sensitivity table (results.json in `dir/out`) has `rows` rows, and each is on
/// the right side of F: a stiffer support or joint never lowers a frequency (a physical
/// property, no closed form), so F(x 0.5) <= F <= F(x 2).
pub fn assert_sensitivity_monotone(dir: &std::path::Path, rows: usize) {
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("out/results.json")).unwrap())
            .unwrap();
    let s = &v["sensitivity"];
    let f = s["f_hz"].as_f64().unwrap();
    let got = s["rows"].as_array().unwrap();
    assert_eq!(got.len(), rows, "each key halved and doubled");
    for r in got {
        let (fr, factor) = (r["f_hz"].as_f64().unwrap(), r["factor"].as_f64().unwrap());
        assert!(if factor < 1.0 { fr <= f } else { fr >= f }, "{r}");
    }
}
