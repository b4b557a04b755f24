//! The fast path against the dense oracle, and its failure modes.

use super::super::testgen::{column, random_frame, table, Frame};
use super::super::{fix_sign, FastEigen, ModalError};
use super::*;
use crate::linalg::SymSparse;
use faer::Mat;
use proptest::prelude::*;

/// kedopt's dense oracle, vectors as a faer matrix (sign fixed like the fast path).
fn dense_eigen(k: &Mat<f64>, m: &Mat<f64>, nev: usize) -> Result<FastEigen, ModalError> {
    let d = super::super::dense::dense_eigen(k, m, nev)?;
    let n = k.nrows();
    let mut v = Mat::from_fn(n, d.values.len(), |i, j| d.vectors[j][i]);
    for j in 0..v.ncols() {
        fix_sign(v.col_as_slice_mut(j));
    }
    Ok(FastEigen {
        residuals: vec![0.0; d.values.len()],
        values: d.values,
        vectors: v,
    })
}

fn mdot(m: &SymSparse, a: &[f64], b: &[f64]) -> f64 {
    let mut t = vec![0.0; a.len()];
    m.matvec(b, &mut t);
    a.iter().zip(&t).map(|(x, y)| x * y).sum()
}

fn col(x: &Mat<f64>, j: usize) -> Vec<f64> {
    (0..x.nrows()).map(|i| x[(i, j)]).collect()
}

/// The first `nev` eigenvalues agree to `tol` relative.
fn values_agree(fast: &[f64], dense: &[f64], nev: usize, tol: f64) -> Result<(), String> {
    for i in 0..nev {
        let rel = (fast[i] - dense[i]).abs() / dense[i].abs();
        if !(rel <= tol) {
            return Err(format!(
                "eig {i}: fast {} dense {} rel {rel:e}\nfast {fast:?}\ndense {dense:?}",
                fast[i], dense[i]
            ));
        }
    }
    Ok(())
}

/// `tol`, or the rounding floor of the relative eigenvalue error where it is larger:
/// `4 eps ||K|| / (lambda_1 ||M||)` (Frobenius norms). A backward-stable solver finds the
/// eigenvalues of a pair within about `eps ||K||` and `eps ||M||` of (K, M), which moves
/// lambda_1 by about `eps (||K|| / ||M|| + lambda_1)` relative to its own size (Golub and
/// Van Loan, Matrix Computations, 4th ed., Sect. 8.7.1, the symmetric-definite pencil's
/// perturbation bound); the oracle and the fast path each err by that much. On the
/// mechanism it is about 1e-14; on some refined random frames (two elements a segment,
/// stiff short members beside heavy nodes) it reaches 1.5e-9, and the two solvers were
/// seen 1.3e-9 apart there (seed 229285, 18 segments, sub 2, nev 1).
fn value_tol(k: &SymSparse, m: &SymSparse, lambda1: f64, tol: f64) -> f64 {
    let (kd, md) = (k.to_dense(), m.to_dense());
    tol.max(4.0 * f64::EPSILON * kd.norm_l2() / (lambda1.abs() * md.norm_l2()))
}

/// Full check of a fast solution against the dense oracle.
fn check(k: &SymSparse, m: &SymSparse, f: &FastEigen, nev: usize, tol: f64) -> Result<(), String> {
    let nd = (nev + 1).min(k.n());
    let d = dense_eigen(&k.to_dense(), &m.to_dense(), nd).map_err(|e| format!("dense {e}"))?;
    if f.values.len() != nev || f.vectors.ncols() != nev || f.vectors.nrows() != k.n() {
        return Err("bad shape".into());
    }
    let vtol = value_tol(k, m, d.values[0], tol);
    values_agree(&f.values, &d.values, nev, vtol)?;
    // M-orthonormality
    for a in 0..nev {
        for b in 0..=a {
            let v = mdot(m, &col(&f.vectors, a), &col(&f.vectors, b));
            let want = if a == b { 1.0 } else { 0.0 };
            if (v - want).abs() > 1e-9 {
                return Err(format!("M-orthonormality ({a},{b}) = {v:e}"));
            }
        }
    }
    // residuals (recomputed here, not trusted from the solver)
    for a in 0..nev {
        let x = col(&f.vectors, a);
        let mut kx = vec![0.0; x.len()];
        let mut mx = vec![0.0; x.len()];
        k.matvec(&x, &mut kx);
        m.matvec(&x, &mut mx);
        let r: f64 = kx
            .iter()
            .zip(&mx)
            .map(|(p, q)| (p - f.values[a] * q).powi(2))
            .sum::<f64>()
            .sqrt();
        let mn: f64 = mx.iter().map(|q| q * q).sum::<f64>().sqrt();
        let rel = r / (f.values[a] * mn);
        // 1e-8: the rounding floor of the true residual, eps ||K|| / lambda, exceeds 1e-9 on
        // some refined random frames (eigenvalues are still checked to 1e-9 above).
        if rel > 1e-8 {
            return Err(format!("residual {a} = {rel:e}"));
        }
    }
    // vectors agree with the oracle (up to sign) where the eigenvalue is
    // well separated
    for a in 0..nev {
        let lo = if a > 0 {
            (d.values[a] - d.values[a - 1]) / d.values[a]
        } else {
            1.0
        };
        let hi = if a + 1 < nd {
            (d.values[a + 1] - d.values[a]) / d.values[a]
        } else {
            1.0
        };
        if lo.min(hi) > 1e-3 {
            let c = mdot(m, &col(&f.vectors, a), &col(&d.vectors, a)).abs();
            if (c - 1.0).abs() > 1e-7 {
                return Err(format!(
                    "vector {a} differs from oracle: |x_f^T M x_d| = {c}"
                ));
            }
        }
    }
    Ok(())
}

fn solve_default(k: &SymSparse, m: &SymSparse, nev: usize) -> FastEigen {
    FastSolver::new(k, m)
        .unwrap()
        .solve(k, m, nev, SolveMode::Pairs, None)
        .unwrap()
}

#[test]
fn paper_size_frames_match_dense() {
    for seed in 0..25u64 {
        let (k, m) = random_frame(seed, 22, 3, 1).assemble();
        assert_eq!(k.n(), 121);
        for nev in [4, 6, 10] {
            let f = solve_default(&k, &m, nev);
            check(&k, &m, &f, nev, 1e-9).unwrap_or_else(|e| panic!("seed {seed} nev {nev}: {e}"));
        }
    }
}

#[test]
fn refined_frames_match_dense() {
    for seed in [3u64, 17] {
        let (k, m) = random_frame(seed, 14, 2, 5).assemble();
        assert!(k.n() > 400);
        let f = solve_default(&k, &m, 6);
        check(&k, &m, &f, 6, 1e-9).unwrap_or_else(|e| panic!("seed {seed}: {e}"));
    }
}

#[test]
fn exactly_repeated_pairs_found() {
    // cantilever with circular section: bending pairs are exactly repeated
    let (k, m) = column(20, 0.0).assemble();
    let f = solve_default(&k, &m, 6);
    check(&k, &m, &f, 6, 1e-9).unwrap();
    assert!(
        (f.values[1] - f.values[0]).abs() <= 1e-9 * f.values[0],
        "{:?}",
        f.values
    );
    // C4-symmetric table
    let (k, m) = table(3).assemble();
    for nev in [4, 8] {
        let f = solve_default(&k, &m, nev);
        check(&k, &m, &f, nev, 1e-9).unwrap();
    }
}

/// Exactly repeated pairs (a cantilever of circular section), seven modes: the first Lanczos
/// round converges with one copy of a pair missing (the next mode in its place). Without the
/// Sturm check ([`SolveMode::Hints`]) those values are returned; with it
/// ([`SolveMode::Values`]) the inertia count refuses them and the full solve finds the
/// partner; [`SolveMode::Pairs`] agrees with the oracle too.
#[test]
fn sturm_check_is_what_finds_the_partner() {
    let (k, m) = column(20, 0.0).assemble();
    let nev = 7;
    let d = dense_eigen(&k.to_dense(), &m.to_dense(), nev).unwrap();
    let mut s = FastSolver::new(&k, &m).unwrap();
    let unchecked = s.solve(&k, &m, nev, SolveMode::Hints, None).unwrap();
    assert!(s.stats().values_only && s.stats().sturm_misses == 0);
    assert!(
        values_agree(&unchecked.values, &d.values, nev, 1e-9).is_err(),
        "without the Sturm check the partner was found anyway: {:?}",
        unchecked.values
    );
    let checked = s.solve(&k, &m, nev, SolveMode::Values, None).unwrap();
    check_values(&k, &m, &checked, nev, 1e-9).unwrap();
    assert!(s.stats().sturm_misses >= 1 && !s.stats().values_only);
    let pairs = s.solve(&k, &m, nev, SolveMode::Pairs, None).unwrap();
    check(&k, &m, &pairs, nev, 1e-9).unwrap();
}

#[test]
fn nearly_repeated_pairs_found() {
    for aniso in [1e-4, 1e-6, 1e-8] {
        let (k, m) = column(24, aniso).assemble();
        let f = solve_default(&k, &m, 6);
        check(&k, &m, &f, 6, 1e-9).unwrap_or_else(|e| panic!("aniso {aniso}: {e}"));
    }
}

fn perturbed(base: &Frame, t: f64) -> (SymSparse, SymSparse) {
    let mut f = base.clone();
    for (i, p) in f.nodes.iter_mut().enumerate() {
        let x = i as f64;
        p[0] += 0.01 * t * (0.7 * x).sin();
        p[1] += 0.01 * t * (1.3 * x).cos();
        p[2] += 0.01 * t * (0.4 * x).sin();
    }
    for l in f.lumps.iter_mut() {
        l.1 *= 1.0 + 0.5 * t;
    }
    f.assemble()
}

#[test]
fn warm_start_pose_sweep() {
    for seed in [5u64, 9] {
        let base = random_frame(seed, 22, 3, 1);
        let (k0, m0) = base.assemble();
        let mut s = FastSolver::new(&k0, &m0).unwrap();
        let mut prev: Option<FastEigen> = None;
        for p in 0..20 {
            let (k, m) = perturbed(&base, p as f64 / 19.0);
            let f = s.solve(&k, &m, 4, SolveMode::Pairs, prev.as_ref()).unwrap();
            check(&k, &m, &f, 4, 1e-9).unwrap_or_else(|e| panic!("seed {seed} pose {p}: {e}"));
            prev = Some(f);
        }
    }
}

#[test]
fn bad_warm_start_still_correct() {
    // warm vectors from an unrelated problem of the same size / from a
    // symmetric problem's subset of modes: the Sturm check must recover
    let (k, m) = random_frame(2, 22, 3, 1).assemble();
    let (k2, m2) = random_frame(8, 22, 3, 1).assemble();
    let other = solve_default(&k2, &m2, 4);
    let mut s = FastSolver::new(&k, &m).unwrap();
    let f = s.solve(&k, &m, 4, SolveMode::Pairs, Some(&other)).unwrap();
    check(&k, &m, &f, 4, 1e-9).unwrap();
    // warm from modes 2..5 (missing mode 1) of the same problem
    let full = solve_default(&k, &m, 6);
    let sub = FastEigen {
        values: full.values[1..5].to_vec(),
        vectors: Mat::from_fn(k.n(), 4, |i, j| full.vectors[(i, j + 1)]),
        residuals: full.residuals[1..5].to_vec(),
    };
    let f = s.solve(&k, &m, 4, SolveMode::Pairs, Some(&sub)).unwrap();
    check(&k, &m, &f, 4, 1e-9).unwrap();
    // exact warm start (same problem)
    let f2 = s.solve(&k, &m, 4, SolveMode::Pairs, Some(&f)).unwrap();
    check(&k, &m, &f2, 4, 1e-9).unwrap();
}

#[test]
fn errors_are_values() {
    let (k, m) = random_frame(4, 10, 1, 1).assemble();
    let n = k.n();
    // indefinite M
    let mut mb = m.clone();
    let p = mb.find(7, 7).unwrap();
    mb.values_mut()[p] = -mb.values()[p] - 1.0;
    let mut s = FastSolver::new(&k, &mb).unwrap();
    assert!(matches!(
        s.solve(&k, &mb, 4, SolveMode::Pairs, None),
        Err(ModalError::NotPositiveDefinite { matrix: "M", .. })
    ));
    assert!(matches!(
        dense_eigen(&k.to_dense(), &mb.to_dense(), 4),
        Err(ModalError::NotPositiveDefinite { matrix: "M", .. })
    ));
    // indefinite M without the mass factorisation: caught by Lanczos M-norms or RR
    let mut o = FastOptions::default();
    o.check_mass = false;
    let mut mneg = m.clone();
    mneg.values_mut().iter_mut().for_each(|v| *v = -*v);
    let mut s = FastSolver::with_options(&k, &mneg, o).unwrap();
    assert!(matches!(
        s.solve(&k, &mneg, 4, SolveMode::Pairs, None),
        Err(ModalError::NotPositiveDefinite { matrix: "M", .. })
    ));
    // singular K: a dof with no stiffness
    let mut kb = k.clone();
    let d = 5;
    for i in 0..n {
        if let Some(p) = kb.find(i, d) {
            kb.values_mut()[p] = 0.0;
        }
    }
    let mut s = FastSolver::new(&kb, &m).unwrap();
    assert_eq!(
        s.solve(&kb, &m, 4, SolveMode::Pairs, None).unwrap_err(),
        ModalError::NotPositiveDefinite {
            matrix: "K",
            pivot: d
        }
    );
    assert!(matches!(
        dense_eigen(&kb.to_dense(), &m.to_dense(), 4),
        Err(ModalError::NotPositiveDefinite { matrix: "K", .. })
    ));
    // singular K: free-free frame (rigid-body modes)
    let mut ff = random_frame(4, 10, 1, 1);
    ff.fixed.clear();
    ff.springs.clear();
    let (kf, mf) = ff.assemble();
    let mut s = FastSolver::new(&kf, &mf).unwrap();
    assert!(matches!(
        s.solve(&kf, &mf, 4, SolveMode::Pairs, None),
        Err(ModalError::NotPositiveDefinite { matrix: "K", .. })
    ));
    assert!(matches!(
        dense_eigen(&kf.to_dense(), &mf.to_dense(), 4),
        Err(ModalError::NotPositiveDefinite { matrix: "K", .. })
    ));
    // non-finite input and bad nev
    let mut kn = k.clone();
    kn.values_mut()[3] = f64::NAN;
    let mut s = FastSolver::new(&k, &m).unwrap();
    assert_eq!(
        s.solve(&kn, &m, 4, SolveMode::Pairs, None).unwrap_err(),
        ModalError::NonFinite("K, M or eigenpairs")
    );
    assert!(matches!(
        s.solve(&k, &m, 0, SolveMode::Pairs, None),
        Err(ModalError::InvalidInput(_))
    ));
    assert!(matches!(
        s.solve(&k, &m, n + 1, SolveMode::Pairs, None),
        Err(ModalError::InvalidInput(_))
    ));
    // still usable after errors
    let f = s.solve(&k, &m, 4, SolveMode::Pairs, None).unwrap();
    check(&k, &m, &f, 4, 1e-9).unwrap();
}

#[test]
fn pattern_handling() {
    let (k, m) = random_frame(6, 12, 2, 1).assemble();
    let mut s = FastSolver::new(&k, &m).unwrap();
    // a sub-pattern (drop explicit zeros is impossible here, so rebuild from
    // dense with a drop tolerance): still inside the envelope
    let kd = SymSparse::from_dense(&k.to_dense(), 1e-300).unwrap();
    let f = s.solve(&kd, &m, 4, SolveMode::Pairs, None).unwrap();
    check(&k, &m, &f, 4, 1e-9).unwrap();
    // an entry outside the analysed envelope is rejected
    let n = k.n();
    let mut t: Vec<(usize, usize, f64)> = Vec::new();
    for i in 0..n {
        for p in k.row_ptr()[i]..k.row_ptr()[i + 1] {
            t.push((i, k.col_idx()[p], k.values()[p]));
        }
    }
    t.push((0, n - 1, 1e-3));
    let kx = SymSparse::from_triplets(n, &t, crate::linalg::TripletMode::OneTriangle).unwrap();
    let sym = s.symbolic();
    let inside = sym.env.pos(sym.iperm[0], sym.iperm[n - 1]).is_some();
    let r = s.solve(&kx, &m, 4, SolveMode::Pairs, None);
    if inside {
        check(&kx, &m, &r.unwrap(), 4, 1e-9).unwrap();
    } else {
        assert!(matches!(r, Err(ModalError::InvalidInput(_))));
    }
}

#[test]
fn tiny_problems() {
    // n smaller than the Krylov capacity; nev = n
    let t = [
        (0, 0, 2.0),
        (0, 1, -1.0),
        (1, 1, 2.0),
        (1, 2, -1.0),
        (2, 2, 2.0),
    ];
    let k = SymSparse::from_triplets(3, &t, crate::linalg::TripletMode::OneTriangle).unwrap();
    let m = SymSparse::from_triplets(
        3,
        &[(0, 0, 1.0), (1, 1, 1.0), (2, 2, 1.0)],
        crate::linalg::TripletMode::OneTriangle,
    )
    .unwrap();
    for nev in 1..=3 {
        let f = solve_default(&k, &m, nev);
        check(&k, &m, &f, nev, 1e-9).unwrap();
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]
    #[test]
    fn prop_fast_matches_dense(seed in 0u64..1_000_000, ns in 5usize..24, loops in 0usize..4, sub in 1usize..3, nev in 1usize..9) {
        let (k, m) = random_frame(seed, ns, loops, sub).assemble();
        let nev = nev.min(k.n());
        let f = solve_default(&k, &m, nev);
        prop_assert!(check(&k, &m, &f, nev, 1e-9).is_ok(), "{}", check(&k, &m, &f, nev, 1e-9).unwrap_err());
        let (f, _) = solve_values(&k, &m, nev);
        let r = check_values(&k, &m, &f, nev, 1e-9);
        prop_assert!(r.is_ok(), "values only: {}", r.unwrap_err());
    }

    /// The shifted solve at any shift either declines or agrees with the oracle.
    #[test]
    fn prop_shifted_declines_or_matches(seed in 0u64..1_000_000, ns in 5usize..24, loops in 0usize..4, nev in 1usize..6, pos in 0.0f64..1.0, near in 0usize..4) {
        let (k, m) = random_frame(seed, ns, loops, 1).assemble();
        let nev = nev.min(k.n() - 1);
        let d = dense_eigen(&k.to_dense(), &m.to_dense(), (nev + 3).min(k.n())).unwrap();
        let l = &d.values;
        // anywhere from below lambda_nev to beyond lambda_nev+2, or right at an eigenvalue
        let sigma = match near {
            0 => l[nev - 1] * (1.0 + 1e-9),
            1 => l[nev] * (1.0 - 1e-7),
            _ => {
                let hi = *l.last().unwrap() * 1.2;
                0.5 * l[nev - 1] + pos * (hi - 0.5 * l[nev - 1])
            }
        };
        let mut s = FastSolver::new(&k, &m).unwrap();
        let mut out = FastEigen::empty();
        if s.solve_shifted_into(&k, &m, nev, sigma, &mut out).unwrap() == Shift::Solved {
            let r = check_values(&k, &m, &out, nev, 1e-9);
            prop_assert!(r.is_ok(), "sigma {sigma:e} (dense {l:?}): {}", r.unwrap_err());
        }
    }
}

#[test]
fn shifted_solve_matches_dense_or_declines() {
    let mut taken = 0;
    let mut cases = 0;
    for seed in 0..25u64 {
        let (k, m) = random_frame(seed, 22, 3, 1).assemble();
        let d = dense_eigen(&k.to_dense(), &m.to_dense(), 10).unwrap();
        let l = &d.values;
        for nev in [1, 2, 4, 6] {
            let mut s = FastSolver::new(&k, &m).unwrap();
            let mut out = FastEigen::empty();
            // halfway to the next eigenvalue: the intended use
            let mid = 0.5 * (l[nev - 1] + l[nev]);
            if s.solve_shifted_into(&k, &m, nev, mid, &mut out).unwrap() == Shift::Solved {
                check_values(&k, &m, &out, nev, 1e-9)
                    .unwrap_or_else(|e| panic!("seed {seed} nev {nev}: {e}"));
                assert!(s.stats().shifted);
                taken += 1;
            }
            cases += 1;
            // one and two extra eigenvalues below the shift: still the lowest nev
            for extra in [1, 2] {
                let sg = 0.5 * (l[nev - 1 + extra] + l[nev + extra]);
                if s.solve_shifted_into(&k, &m, nev, sg, &mut out).unwrap() == Shift::Solved {
                    check_values(&k, &m, &out, nev, 1e-9)
                        .unwrap_or_else(|e| panic!("seed {seed} nev {nev} +{extra}: {e}"));
                }
            }
            // too low (lambda_nev above the shift) or far too high: declined
            let low = 0.5 * (l[nev - 2.min(nev)..].first().copied().unwrap_or(0.0) + l[nev - 1]);
            if nev > 1 {
                assert_ne!(
                    s.solve_shifted_into(&k, &m, nev, low, &mut out).unwrap(),
                    Shift::Solved
                );
            }
            let high = 0.5 * (l[nev + 2] + l[nev + 3]);
            assert_ne!(
                s.solve_shifted_into(&k, &m, nev, high, &mut out).unwrap(),
                Shift::Solved
            );
        }
    }
    // random frames have clustered spectra (then one round at this shift may not converge)
    assert!(
        taken * 3 >= cases * 2,
        "shifted solve taken {taken} of {cases}"
    );
}

/// A shift just above lambda_nev (1e-4 of the gap): the lowest values cannot be resolved
/// below the operator's rounding floor, and the solve must decline within a few steps of
/// its first convergence check, once the pairs have converged as far as their residuals
/// go (`beyond_rounding`), instead of checking at every step up to the Krylov limit (26
/// or more); where it does not decline it agrees with the oracle. On the paper's
/// 13 x 13 grid six poses met this case and took 340 us each instead of ~100.
#[test]
fn shift_next_to_an_eigenvalue_declines_early() {
    let mut early = 0;
    for seed in 0..25u64 {
        let (k, m) = random_frame(seed, 22, 3, 1).assemble();
        let d = dense_eigen(&k.to_dense(), &m.to_dense(), 10).unwrap();
        let l = &d.values;
        for nev in [2, 4] {
            let mut s = FastSolver::new(&k, &m).unwrap();
            let mut out = FastEigen::empty();
            let sg = l[nev - 1] + 1e-4 * (l[nev] - l[nev - 1]);
            let got = s.solve_shifted_into(&k, &m, nev, sg, &mut out).unwrap();
            if got == Shift::Solved {
                check_values(&k, &m, &out, nev, 1e-9)
                    .unwrap_or_else(|e| panic!("seed {seed} nev {nev}: {e}"));
            } else if got == Shift::Refused && s.stats().lanczos_steps > 0 {
                let steps = s.stats().lanczos_steps;
                let first_check = nev + 6;
                assert!(
                    steps <= first_check + 8,
                    "seed {seed} nev {nev}: {steps} steps before declining"
                );
                early += 1;
            }
        }
    }
    assert!(
        early >= 5,
        "only {early} cases declined after Lanczos steps"
    );
}

/// Exactly repeated pairs, the shift halfway to the next eigenvalue for 1 to 9 wanted modes:
/// a shifted solve that is taken agrees with the oracle (the inertia counts both copies of a
/// pair, so a missed copy cannot pass as a solution), at least one is taken (the shift
/// between the second and the third mode: both copies of the first pair found), and after
/// every decline the values solve the caller falls back to agrees too.
#[test]
fn shifted_solve_on_exactly_repeated_pairs_declines_or_matches() {
    let (k, m) = column(20, 0.0).assemble();
    let d = dense_eigen(&k.to_dense(), &m.to_dense(), 10).unwrap();
    let l = &d.values;
    let mut taken = Vec::new();
    for nev in 1..=9 {
        let mut s = FastSolver::new(&k, &m).unwrap();
        let mut out = FastEigen::empty();
        let sg = 0.5 * (l[nev - 1] + l[nev]);
        if s.solve_shifted_into(&k, &m, nev, sg, &mut out).unwrap() == Shift::Solved {
            check_values(&k, &m, &out, nev, 1e-9).unwrap_or_else(|e| panic!("nev {nev}: {e}"));
            taken.push(nev);
        } else {
            let f = s.solve(&k, &m, nev, SolveMode::Values, None).unwrap();
            check_values(&k, &m, &f, nev, 1e-9).unwrap_or_else(|e| panic!("nev {nev}: {e}"));
        }
    }
    assert!(taken.contains(&2), "shifted solves taken for nev {taken:?}");
}

/// [`SolveMode::Values`] solve; also returns whether the shortcut was taken.
fn solve_values(k: &SymSparse, m: &SymSparse, nev: usize) -> (FastEigen, bool) {
    let mut s = FastSolver::new(k, m).unwrap();
    let f = s.solve(k, m, nev, SolveMode::Values, None).unwrap();
    (f, s.stats().values_only)
}

/// Eigenvalues against the oracle; vectors absent exactly when the shortcut was taken.
fn check_values(
    k: &SymSparse,
    m: &SymSparse,
    f: &FastEigen,
    nev: usize,
    tol: f64,
) -> Result<(), String> {
    let d = dense_eigen(&k.to_dense(), &m.to_dense(), nev).map_err(|e| format!("dense {e}"))?;
    if f.values.len() != nev || f.residuals.len() != nev {
        return Err("bad shape".into());
    }
    values_agree(&f.values, &d.values, nev, value_tol(k, m, d.values[0], tol))?;
    Ok(())
}

/// A workspace left large by a bigger solve sets the Krylov dimension from the current
/// call alone, as a fresh one does (the dimension bounds a round, so it changes results).
#[test]
fn reused_workspace_has_the_fresh_krylov_dimension() {
    let (k, m) = random_frame(5, 22, 3, 1).assemble();
    let sym = Symbolic::new(&k, &m).unwrap();
    let opts = FastOptions::default();
    for want in [1, 3, 6] {
        let mut big = Workspace::new(&sym, 12, &opts);
        big.ensure(&sym, want, &opts);
        let fresh = Workspace::new(&sym, want, &opts);
        assert_eq!(big.cap, fresh.cap, "want {want}");
        assert!(big.cap < big.cap_alloc);
    }
}

#[test]
fn values_only_matches_dense() {
    let mut taken = 0;
    let mut cases = 0;
    for seed in 0..25u64 {
        let (k, m) = random_frame(seed, 22, 3, 1).assemble();
        for nev in [1, 4, 6, 10] {
            let (f, short) = solve_values(&k, &m, nev);
            check_values(&k, &m, &f, nev, 1e-9)
                .unwrap_or_else(|e| panic!("seed {seed} nev {nev}: {e}"));
            assert_eq!(f.vectors.ncols(), if short { 0 } else { nev });
            taken += short as usize;
            cases += 1;
        }
    }
    // the shortcut is the normal case on well-separated spectra
    assert!(taken * 10 >= cases * 9, "shortcut taken {taken} of {cases}");
    for seed in [3u64, 17] {
        let (k, m) = random_frame(seed, 14, 2, 5).assemble();
        let (f, _) = solve_values(&k, &m, 6);
        check_values(&k, &m, &f, 6, 1e-9).unwrap_or_else(|e| panic!("seed {seed}: {e}"));
    }
    for aniso in [1e-4, 1e-6, 1e-8] {
        let (k, m) = column(24, aniso).assemble();
        let (f, _) = solve_values(&k, &m, 6);
        check_values(&k, &m, &f, 6, 1e-9).unwrap_or_else(|e| panic!("aniso {aniso}: {e}"));
    }
}

#[test]
fn values_only_falls_back_on_exactly_repeated_pairs() {
    // One Lanczos round finds one copy of each exactly repeated pair; the Sturm count
    // must send the solve down the full path, which finds the partners.
    let (k, m) = column(20, 0.0).assemble();
    let (f, short) = solve_values(&k, &m, 6);
    check_values(&k, &m, &f, 6, 1e-9).unwrap();
    assert!(!short, "the shortcut must not be taken: {:?}", f.values);
    assert!((f.values[1] - f.values[0]).abs() <= 1e-9 * f.values[0]);
    let (k, m) = table(3).assemble();
    for nev in [4, 8] {
        let (f, _) = solve_values(&k, &m, nev);
        check_values(&k, &m, &f, nev, 1e-9).unwrap();
    }
}

/// Oracle: dense generalized eigen (faer) of the same pencil. The shifted solve at shifts 1e-9,
/// 1e-7, 1e-5, 1e-4 and 1e-3 (relative) from an eigenvalue and halfway between two, on 600
/// random frames: every solve it accepts (within the growth and pivot limits,
/// [`super::shifted::SHIFT_GROWTH`]) agrees with the oracle to 1e-9, and it accepts some at
/// every distance above lambda_nev (so the limits are what is tested, not a refusal of all;
/// the shifts just below lambda_nev+1 it declines, measured: all of them).
/// With the growth limit at 1e4 instead of 1e3, 18000 such solves on 3000 frames all agreed.
#[test]
fn shifted_solve_near_eigenvalues_matches_dense_or_declines() {
    let mut solved = [0usize; 6];
    for seed in 0..600u64 {
        let (k, m) =
            random_frame(seed, 5 + (seed % 19) as usize, (seed % 4) as usize, 1).assemble();
        let nev = (1 + (seed % 5) as usize).min(k.n() - 1);
        let d = dense_eigen(&k.to_dense(), &m.to_dense(), (nev + 3).min(k.n())).unwrap();
        let l = &d.values;
        let shifts = [
            l[nev - 1] * (1.0 + 1e-9),
            l[nev] * (1.0 - 1e-7),
            l[nev - 1] * (1.0 + 1e-5),
            l[nev] * (1.0 - 1e-4),
            l[nev - 1] * (1.0 + 1e-3),
            0.5 * (l[nev - 1] + l[nev]),
        ];
        for (near, &sigma) in shifts.iter().enumerate() {
            let mut s = FastSolver::new(&k, &m).unwrap();
            let mut out = FastEigen::empty();
            if s.solve_shifted_into(&k, &m, nev, sigma, &mut out).unwrap() == Shift::Solved {
                solved[near] += 1;
                check_values(&k, &m, &out, nev, 1e-9)
                    .unwrap_or_else(|e| panic!("seed {seed} nev {nev} shift {near}: {e}"));
            }
        }
    }
    assert!(
        [0, 2, 4, 5].iter().all(|&i| solved[i] > 0),
        "accepted per shift: {solved:?}"
    );
}
