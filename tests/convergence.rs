//! Mesh convergence of the seed-2015 model at the home pose.
//!
//! Every segment is split into n = 1, 2, 4, 8 elements (`pose_modes(.., mesh = n, ..)`). For a
//! conforming Hermite-cubic element the frequencies converge from above, so for each of the
//! first four modes the changes between successive meshes must shrink:
//! |f(1) - f(2)| > |f(2) - f(4)| > |f(4) - f(8)|, and the frequencies must not increase with
//! refinement (up to round-off). The rate is checked too: for consistent-mass cubic Hermite
//! elements the eigenvalue error is O(h^4) (Strang and Fix, An Analysis of the Finite Element
//! Method, 1973, Sect. 6.3: h^(2(k - m)) with k = 4, m = 2), so each halving of h shrinks the
//! change by about 16; measured 7 to 16 (the coarse meshes are not yet asymptotic), and each
//! ratio must be at least 6, which a second-order error (a lumped mass, a linear element:
//! about 4) would not reach. Run with `-- --nocapture` to see the table.

use kedopt::analysis::pose_modes;
use kedopt::kinematics::Pose;
use kedopt::mechanism::Design;

#[test]
fn seed_2015_home_pose_mesh_convergence() {
    let meshes = [1usize, 2, 4, 8];
    let mut table = Vec::new();
    for &n in &meshes {
        let r = pose_modes(&Design::default(), Pose::HOME, n, 6).unwrap();
        table.push((n, r.assembled.n(), r.frequencies_hz()));
    }
    println!("mesh  coords      f1          f2          f3          f4   [Hz]");
    for (n, dof, f) in &table {
        println!(
            "{n:4} {dof:7} {:11.5} {:11.5} {:11.5} {:11.5}",
            f[0], f[1], f[2], f[3]
        );
    }
    for mode in 0..4 {
        let f: Vec<f64> = table.iter().map(|t| t.2[mode]).collect();
        let d: Vec<f64> = f.windows(2).map(|w| (w[0] - w[1]).abs()).collect();
        println!(
            "mode {}: |f(n) - f(2n)| = {:.3e}, {:.3e}, {:.3e}",
            mode + 1,
            d[0],
            d[1],
            d[2]
        );
        for w in d.windows(2) {
            assert!(
                w[1] < w[0],
                "mode {}: differences {d:?} do not shrink",
                mode + 1
            );
            assert!(
                w[0] / w[1] >= 6.0,
                "mode {}: differences {d:?} shrink by {:.1} < 6 per halving (O(h^4) expected)",
                mode + 1,
                w[0] / w[1]
            );
        }
        for w in f.windows(2) {
            assert!(
                w[1] <= w[0] * (1.0 + 1e-9),
                "mode {}: {f:?} increases",
                mode + 1
            );
        }
    }
}
