//! Verification of the Timoshenko beam element (`kedopt::fe::timoshenko`) against closed-form
//! and tabulated results, and its properties.
//!
//! The element is not yet part of `Frame` / `assemble` (that wiring follows the modal
//! refactor), so the tests build straight 3-D beams of 12-DOF elements here: elements along
//! x (local axes = global axes), supports by removing DOF, and the dense eigen-solve of
//! `common::full_eigen` (faer). Every mode is classified by the DOF family it moves (axial,
//! bending x-y, bending x-z, torsion); the families decouple exactly for a straight beam, so
//! each checked mode must be pure.
//!
//! Notation (Han, Benaroya & Wei 1999, and code_aster V2.04.302): `X = rho A omega^2 L^4 /
//! (E I)` (so `X = (beta L)^4` for Euler-Bernoulli), `g = E I / (kappa G A L^2)` (shear,
//! `= phi / 12` of a one-element beam) and `j = I / (A L^2)` (rotary inertia).
//! Run with `cargo test --release --test timoshenko -- --nocapture` to see the tables.

mod common;

use std::f64::consts::PI;

use common::{full_eigen, rel};
use faer::Mat;
use kedopt::fe::beam::{local_frame, local_mass, local_stiffness, to_global, Mat12};
use kedopt::fe::timoshenko::{
    local_mass_for, local_stiffness_for, timoshenko_mass, timoshenko_stiffness, BeamTheory,
    TimoshenkoTerms,
};
use kedopt::fe::{Material, Rect, SectionProps};
use kedopt::modal::hz;
use nalgebra::{DMatrix, Matrix4, Rotation3, Unit, Vector3};
use proptest::prelude::*;

/// Steel as in the model; `E / (kappa G) = 3.11` with kappa = 5/6.
const MAT: Material = Material {
    rho: 7800.0,
    e: 2.06e11,
    g: 7.94e10,
};
const KAPPA: f64 = 5.0 / 6.0;
/// Non-square section: depth W = 20 mm in the x-y plane (I_z), H = 50 mm in x-z (I_y), so
/// the two planes have different slenderness and different phi.
const W: f64 = 0.02;
const H: f64 = 0.05;

fn props() -> SectionProps {
    Rect::new(W, H).props()
}

/// Local element matrices of one element of length `l`.
type Element<'a> = &'a dyn Fn(f64) -> (Mat12, Mat12);

fn timoshenko(l: f64) -> (Mat12, Mat12) {
    let s = props();
    let t = BeamTheory::timoshenko();
    (
        local_stiffness_for(t, &MAT, &s, l),
        local_mass_for(t, &MAT, &s, l),
    )
}

fn euler_bernoulli(l: f64) -> (Mat12, Mat12) {
    let s = props();
    (local_stiffness(&MAT, &s, l), local_mass(&MAT, &s, l))
}

/// Shear-rigid (phi = 0) with rotary inertia: the Rayleigh beam.
fn rayleigh(l: f64) -> (Mat12, Mat12) {
    let s = props();
    let t = TimoshenkoTerms {
        phi_y: 0.0,
        phi_z: 0.0,
        rotary_inertia: true,
    };
    (
        timoshenko_stiffness(&MAT, &s, l, &t),
        timoshenko_mass(&MAT, &s, l, &t),
    )
}

/// Shear deformation without rotary inertia: the shear beam.
fn shear_only(l: f64) -> (Mat12, Mat12) {
    let s = props();
    let t = TimoshenkoTerms {
        rotary_inertia: false,
        ..TimoshenkoTerms::new(&MAT, &s, l, KAPPA)
    };
    (
        timoshenko_stiffness(&MAT, &s, l, &t),
        timoshenko_mass(&MAT, &s, l, &t),
    )
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Family {
    Axial,
    /// v, r_z: bending in x-y, I_z, depth W.
    BendXY,
    /// w, r_y: bending in x-z, I_y, depth H.
    BendXZ,
    Torsion,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Support {
    /// Hinged at both ends in both planes (v = w = 0, rotations r_y, r_z free), axial fixed
    /// at x = 0, torsion fixed at both ends.
    SimplySupported,
    /// All six DOF fixed at x = 0.
    Cantilever,
}

/// Modes of a straight beam of length `len` along x made of `n` elements, keeping only the
/// local DOF `keep` at every node (e.g. `[1, 5]`: the x-y bending plane; all six: the 3-D
/// beam). Ascending `(frequency [Hz], family, share)`, `share` the dominant family's part of
/// the mode (1 for a pure mode). Modes whose eigenvector is not finite (the top of the
/// spectrum of a shear beam, whose rotations carry almost no inertia) are dropped.
fn beam_modes_dofs(
    len: f64,
    n: usize,
    elem: Element,
    support: Support,
    keep: &[usize],
) -> Vec<(f64, Family, f64)> {
    let nd = 6 * (n + 1);
    let (ke, me) = elem(len / n as f64);
    let mut k = DMatrix::<f64>::zeros(nd, nd);
    let mut m = DMatrix::<f64>::zeros(nd, nd);
    for e in 0..n {
        for i in 0..12 {
            for j in 0..12 {
                k[(6 * e + i, 6 * e + j)] += ke[(i, j)];
                m[(6 * e + i, 6 * e + j)] += me[(i, j)];
            }
        }
    }
    let fixed: Vec<usize> = match support {
        Support::SimplySupported => vec![0, 1, 2, 3, 6 * n + 1, 6 * n + 2, 6 * n + 3],
        Support::Cantilever => (0..6).collect(),
    };
    let free: Vec<usize> = (0..nd)
        .filter(|d| !fixed.contains(d) && keep.contains(&(d % 6)))
        .collect();
    let nf = free.len();
    let kr = Mat::from_fn(nf, nf, |i, j| k[(free[i], free[j])]);
    let mr = Mat::from_fn(nf, nf, |i, j| m[(free[i], free[j])]);
    let (vals, vecs) = full_eigen(&kr, &mr, 0.0);
    vals.iter()
        .zip(&vecs)
        .filter(|(lam, q)| lam.is_finite() && q.iter().all(|x| x.is_finite()))
        .map(|(lam, q)| {
            // Energy-like measure per family, rotations scaled by the length.
            let mut e = [0.0f64; 4];
            for (r, &d) in free.iter().enumerate() {
                let x = q[r] * if d % 6 >= 3 { len } else { 1.0 };
                e[match d % 6 {
                    0 => 0,
                    1 | 5 => 1,
                    2 | 4 => 2,
                    _ => 3,
                }] += x * x;
            }
            let total: f64 = e.iter().sum();
            let (i, max) = e
                .iter()
                .copied()
                .enumerate()
                .max_by(|a, b| a.1.total_cmp(&b.1))
                .unwrap();
            let fam = [
                Family::Axial,
                Family::BendXY,
                Family::BendXZ,
                Family::Torsion,
            ][i];
            (hz(*lam), fam, max / total)
        })
        .collect()
}

/// All six DOF per node: the 3-D beam.
fn beam_modes(len: f64, n: usize, elem: Element, support: Support) -> Vec<(f64, Family, f64)> {
    beam_modes_dofs(len, n, elem, support, &[0, 1, 2, 3, 4, 5])
}

/// The lowest `count` bending frequencies of one plane, from that plane's DOF alone (fine
/// meshes stay small: two DOF per node).
fn plane_hz(
    len: f64,
    n: usize,
    elem: Element,
    support: Support,
    fam: Family,
    count: usize,
) -> Vec<f64> {
    let keep: &[usize] = if fam == Family::BendXY {
        &[1, 5]
    } else {
        &[2, 4]
    };
    family(&beam_modes_dofs(len, n, elem, support, keep), fam, count)
}

/// The lowest `count` frequencies of one family. Every mode up to the last one taken must be
/// pure (share > 0.999): the families decouple exactly for a straight beam, so a mixed mode
/// there would be an error of the element (far above, repeated eigenvalues of different
/// families may mix in the solver, which says nothing about the element).
fn family(modes: &[(f64, Family, f64)], fam: Family, count: usize) -> Vec<f64> {
    let out: Vec<f64> = modes
        .iter()
        .filter(|m| m.1 == fam)
        .take(count)
        .map(|m| m.0)
        .collect();
    let top = out.last().copied().unwrap_or(0.0);
    for m in modes.iter().take_while(|m| m.0 <= top) {
        assert!(
            m.2 > 0.999,
            "impure mode at {} Hz: {:?} share {}",
            m.0,
            m.1,
            m.2
        );
    }
    out
}

/// Bending plane data: (family, I, depth).
fn planes() -> [(Family, f64, f64); 2] {
    let s = props();
    [(Family::BendXY, s.iz, W), (Family::BendXZ, s.iy, H)]
}

/// `g = E I / (kappa G A L^2)`, `j = I / (A L^2)` of a beam of length `len`.
fn g_j(i: f64, len: f64) -> (f64, f64) {
    let a = W * H;
    (
        MAT.e * i / (KAPPA * MAT.g * a * len * len),
        i / (a * len * len),
    )
}

/// Frequency [Hz] of the dimensionless eigenvalue `X = rho A omega^2 L^4 / (E I)`.
fn x_to_hz(x: f64, i: f64, len: f64) -> f64 {
    (x * MAT.e * i / (MAT.rho * W * H * len.powi(4))).sqrt() / (2.0 * PI)
}

/// Simply supported Timoshenko beam, mode number n (`lambda = n pi`): the roots of
/// `g j X^2 - (1 + (g + j) lambda^2) X + lambda^4 = 0` (Han, Benaroya & Wei 1999, Sect. 6
/// hinged-hinged Timoshenko frequency equation; the same expression is code_aster's
/// V2.04.302 reference `Omega_n`). First spectrum `X1 = 2 lambda^4 / (B + sqrt(D))` (the
/// cancellation-free form), second `X2 = (B + sqrt(D)) / (2 g j)`, with `B = 1 + (g + j)
/// lambda^2`, `D = B^2 - 4 g j lambda^4`. With `g j = 0` only X1 exists: `j = 0` is the shear
/// beam `lambda^4 / (1 + g lambda^2)`, `g = 0` the Rayleigh beam `lambda^4 / (1 + j
/// lambda^2)`, both zero Euler-Bernoulli `lambda^4`. n = 0 gives only the second-spectrum
/// root `1 / (g j)` (w = 0, uniform rotation).
fn ss_roots(n: usize, g: f64, j: f64) -> Vec<f64> {
    let l2 = (n as f64 * PI).powi(2);
    let b = 1.0 + (g + j) * l2;
    let d = (b * b - 4.0 * g * j * l2 * l2).sqrt();
    let mut out = Vec::new();
    if n > 0 {
        out.push(2.0 * l2 * l2 / (b + d));
    }
    if g * j > 0.0 {
        out.push((b + d) / (2.0 * g * j));
    }
    out
}

/// The lowest `count` simply supported frequencies [Hz] of both spectra.
fn ss_reference_hz(i: f64, len: f64, g: f64, j: f64, count: usize) -> Vec<f64> {
    let mut x: Vec<f64> = (0..60).flat_map(|n| ss_roots(n, g, j)).collect();
    x.sort_by(|a, b| a.partial_cmp(b).unwrap());
    x.iter().take(count).map(|&x| x_to_hz(x, i, len)).collect()
}

fn report(name: &str, got: &[f64], want: &[f64], tol: f64) -> f64 {
    println!("{name}");
    let mut worst = 0.0f64;
    for (k, (g, w)) in got.iter().zip(want).enumerate() {
        println!(
            "  mode {}: {:14.6} Hz  reference {:14.6} Hz  rel. error {:+.3e}",
            k + 1,
            g,
            w,
            rel(*g, *w)
        );
        worst = worst.max(rel(*g, *w).abs());
    }
    assert!(got.len() >= want.len(), "{name}: only {} modes", got.len());
    assert!(
        worst < tol,
        "{name}: error {worst:e} over tolerance {tol:e}"
    );
    worst
}

/// Frequencies of a plane on meshes of `n` and `2 n` elements, and their Richardson limit
/// `(4 f_2n - f_n) / 3`. With shear the element converges as h^2 (its shear strain is
/// constant in each element, so a varying shear force is caught only in the mean: measured,
/// the error falls by 4.0 per halving of h; shear rigid it falls by 16), so the limit removes
/// the leading error term.
fn plane_hz_and_limit(
    len: f64,
    n: usize,
    elem: Element,
    support: Support,
    fam: Family,
    count: usize,
) -> (Vec<f64>, Vec<f64>) {
    let coarse = plane_hz(len, n, elem, support, fam, count);
    let fine = plane_hz(len, 2 * n, elem, support, fam, count);
    let limit = fine
        .iter()
        .zip(&coarse)
        .map(|(f, c)| (4.0 * f - c) / 3.0)
        .collect();
    (fine, limit)
}

/// Simply supported Timoshenko beam, L/h from 2 to 50, first six bending modes of each plane.
///
/// Source: the closed-form hinged-hinged frequency equation of the Timoshenko beam (shear
/// deformation and rotary inertia), S. M. Han, H. Benaroya & T. Wei, *Dynamics of
/// transversely vibrating beams using four engineering theories*, J. Sound Vib. 225(5) (1999)
/// 935-988 (hinged-hinged Timoshenko model), `ss_roots` above; the six lowest roots of both
/// spectra (at L/h = 2 the second spectrum's uniform-rotation mode n = 0, X = 1/(g j), is the
/// third bending mode). kappa = 5/6, E/G = 2.59.
/// Strong plane x-z: L/H = 2, 3, 5, 10, 20, 50; the weak plane x-y then has L/W = 2.5 times
/// that (5 .. 125).
/// Mesh: 320 elements. The element converges as h^2 with shear (see `plane_hz_and_limit`):
/// measured worst error 1.0e-4 (mode 6 at L/h = 5, where shear is a large share of the
/// strain energy); 1.4e-6 for mode 1 at L/h = 2. Tolerance: 1.2e-4 relative at 320 elements,
/// and 2e-7 for the Richardson limit of 160 and 320 elements (measured worst 3.3e-8), which
/// shows the element converges to the closed form and not merely near it.
#[test]
fn han_benaroya_wei_1999_simply_supported_timoshenko_beam() {
    let (mut worst, mut worst_limit) = (0.0f64, 0.0f64);
    for slender in [2.0, 3.0, 5.0, 10.0, 20.0, 50.0] {
        let len = slender * H;
        for (fam, i, depth) in planes() {
            let (g, j) = g_j(i, len);
            let want = ss_reference_hz(i, len, g, j, 6);
            let (got, limit) =
                plane_hz_and_limit(len, 160, &timoshenko, Support::SimplySupported, fam, 6);
            let name = format!("simply supported, L/h = {}, {fam:?}", len / depth);
            worst = worst.max(report(&name, &got, &want, 1.2e-4));
            worst_limit = worst_limit.max(report(&format!("{name}, limit"), &limit, &want, 2e-7));
        }
    }
    println!("worst relative error {worst:.2e}, of the limit {worst_limit:.2e}");
}

/// Dimensionless Timoshenko beam ODE, state `y = [w/L, psi, M L / (E I), V L^2 / (E I)]`
/// along `xi = x / L`: `w' = psi + g v`, `psi' = m`, `m' = -j X psi - v`, `v' = -X w` (from
/// `kappa G A (w'' - psi') = -rho A omega^2 w`, `E I psi'' + kappa G A (w' - psi) = -rho I
/// omega^2 psi`). Transfer matrix over the beam: `exp(A)`.
fn transfer(x: f64, g: f64, j: f64) -> Matrix4<f64> {
    #[rustfmt::skip]
    let a = Matrix4::new(
        0.0, 1.0, 0.0, g,
        0.0, 0.0, 1.0, 0.0,
        0.0, -j * x, 0.0, -1.0,
        -x, 0.0, 0.0, 0.0,
    );
    a.exp()
}

/// Clamped (w = psi = 0) at 0, free (M = V = 0) at 1.
fn det_clamped_free(x: f64, g: f64, j: f64) -> f64 {
    let t = transfer(x, g, j);
    t[(2, 2)] * t[(3, 3)] - t[(2, 3)] * t[(3, 2)]
}

/// Hinged (w = M = 0) at both ends.
fn det_hinged_hinged(x: f64, g: f64, j: f64) -> f64 {
    let t = transfer(x, g, j);
    t[(0, 1)] * t[(2, 3)] - t[(0, 3)] * t[(2, 1)]
}

/// The lowest `count` roots X of a frequency determinant, by scanning `X^(1/4)` in steps of
/// 1e-3 and bisecting each sign change.
fn det_roots(det: impl Fn(f64) -> f64, count: usize) -> Vec<f64> {
    let mut out = Vec::new();
    let f = |b: f64| det(b.powi(4));
    let (mut b, step) = (0.05, 1e-3);
    let mut fb = f(b);
    while out.len() < count && b < 40.0 {
        let c = b + step;
        let fc = f(c);
        if fb * fc < 0.0 {
            let (mut lo, mut hi) = (b, c);
            for _ in 0..80 {
                let mid = 0.5 * (lo + hi);
                if f(lo) * f(mid) <= 0.0 {
                    hi = mid;
                } else {
                    lo = mid;
                }
            }
            out.push((0.5 * (lo + hi)).powi(4));
        }
        b = c;
        fb = fc;
    }
    out
}

/// Cantilever (clamped-free) Timoshenko beam, L/h = 2 to 20, first four bending modes of
/// each plane.
///
/// Source: the clamped-free frequency equation of Timoshenko beam theory (T. C. Huang, J.
/// Appl. Mech. 28 (1961) 579-584; Han, Benaroya & Wei 1999, clamped-free Timoshenko model,
/// whose tables list its roots). The printed tables were not at hand here; the reference is
/// the root of the same equation, found by `det_roots` from the exact transfer matrix of the
/// Timoshenko equations (`transfer`, matrix exponential). That machinery is checked first on
/// two independent results: with hinged ends it must reproduce the closed form of `ss_roots`
/// (both spectra, to 1e-9), and with g = j = 0 the Euler-Bernoulli cantilever's beta L =
/// 1.87510, 4.69409, 7.85476 (Blevins, *Formulas for Natural Frequency and Mode Shape*,
/// Table 8-1; to 1e-5, its six digits).
/// Mesh: 320 elements of one plane; measured worst error 2.0e-5 (mode 4 at L/h = 5). Tolerance
/// 3e-5, and 5e-8 for the Richardson limit of 160 and 320 elements (measured worst 3.7e-9).
/// The 3-D beam (all six DOF, 40 elements) gives the same bending frequencies as the planar
/// model to 1e-9, every mode pure: the element's planes do not couple to each other or to
/// axial and torsion.
#[test]
fn huang_1961_clamped_free_timoshenko_beam_frequency_equation() {
    // The determinant machinery on known cases.
    for (g, j) in [(0.0649, 0.0208), (0.0052, 0.0017), (0.002, 0.0)] {
        let roots = det_roots(|x| det_hinged_hinged(x, g, j), 5);
        let mut want: Vec<f64> = (0..30).flat_map(|n| ss_roots(n, g, j)).collect();
        want.sort_by(|a, b| a.partial_cmp(b).unwrap());
        for (r, w) in roots.iter().zip(&want) {
            assert!(rel(*r, *w).abs() < 1e-9, "hinged-hinged root {r} vs {w}");
        }
    }
    for (r, b) in det_roots(|x| det_clamped_free(x, 0.0, 0.0), 3)
        .iter()
        .zip([1.87510, 4.69409, 7.85476])
    {
        assert!(
            (r.powf(0.25) - b).abs() < 1e-5,
            "EB cantilever beta L {r} vs {b}"
        );
    }
    let (mut worst, mut worst_limit) = (0.0f64, 0.0f64);
    for slender in [2.0, 5.0, 10.0, 20.0] {
        let len = slender * H;
        let modes_3d = beam_modes(len, 40, &timoshenko, Support::Cantilever);
        for (fam, i, depth) in planes() {
            let (g, j) = g_j(i, len);
            let want: Vec<f64> = det_roots(|x| det_clamped_free(x, g, j), 4)
                .iter()
                .map(|&x| x_to_hz(x, i, len))
                .collect();
            let (got, limit) =
                plane_hz_and_limit(len, 160, &timoshenko, Support::Cantilever, fam, 4);
            let name = format!("cantilever, L/h = {}, {fam:?}", len / depth);
            worst = worst.max(report(&name, &got, &want, 3e-5));
            worst_limit = worst_limit.max(report(&format!("{name}, limit"), &limit, &want, 5e-8));
            let planar = plane_hz(len, 40, &timoshenko, Support::Cantilever, fam, 4);
            for (a, b) in family(&modes_3d, fam, 4).iter().zip(&planar) {
                assert!(rel(*a, *b).abs() < 1e-9, "3-D {a} vs planar {b}");
            }
        }
    }
    println!("worst relative error {worst:.2e}, of the limit {worst_limit:.2e}");
}

/// Convergence to Euler-Bernoulli as the beam gets slender: the ratio of the Timoshenko
/// element's first simply supported frequency to the Euler-Bernoulli closed form
/// (`lambda^4`, Blevins Table 8-1 pinned-pinned, `beta L = pi`) rises monotonically to 1,
/// and its deficit follows the first-order term of the closed form,
/// `1 - f/f_EB = (g + j) pi^2 / 2 = pi^2 (h/L)^2 (1 + E/(kappa G)) / 24`
/// (series of `ss_roots` in g and j; 25 % at L/h = 2, 1.7e-6 at L/h = 1000).
/// Mesh: 320 elements of the x-z plane.
/// Tolerance: the ratio within 2e-6 of the exact closed form (the h^2 discretisation error is
/// 1.4e-6 at L/h = 2 and falls with the shear share), the deficit within 2 % of the first-order
/// term for L/h >= 20 (the next term is 0.5 % there).
#[test]
fn converges_to_euler_bernoulli_as_slenderness_grows() {
    let (_, iy, _) = planes()[1];
    let mut prev = 0.0;
    println!("  L/h   f_T / f_EB     1 - ratio   first-order term");
    for slender in [2.0, 5.0, 10.0, 20.0, 50.0, 100.0, 1000.0] {
        let len = slender * H;
        let f = plane_hz(
            len,
            320,
            &timoshenko,
            Support::SimplySupported,
            Family::BendXZ,
            1,
        )[0];
        let ratio = f / x_to_hz(PI.powi(4), iy, len);
        let (g, j) = g_j(iy, len);
        let exact = (ss_roots(1, g, j)[0] / PI.powi(4)).sqrt();
        let first = (g + j) * PI * PI / 2.0;
        println!("{slender:6} {ratio:.10} {:.4e} {first:.4e}", 1.0 - ratio);
        assert!(ratio > prev && ratio < 1.0, "ratio {ratio} after {prev}");
        assert!(
            rel(ratio, exact).abs() < 2e-6,
            "{ratio} vs closed form {exact}"
        );
        if slender >= 20.0 {
            assert!(
                rel(1.0 - ratio, first).abs() < 0.02,
                "deficit {}",
                1.0 - ratio
            );
        }
        prev = ratio;
    }
    assert!(1.0 - prev < 2e-6);
}

/// No shear locking: at L/h = 1000 a cantilever of one, two or four Timoshenko elements
/// gives the frequency of the same mesh of Euler-Bernoulli elements (the true shear effect,
/// `(g + j)`-sized, is about 1e-6 here). A locking element (equal-order interpolation, full
/// integration) is stiffer by a factor of order (L/h)^2 per element and would miss by orders
/// of magnitude.
/// Source for the EB element on its own: Blevins Table 8-1, clamped-free beta L = 1.87510
/// (one element is 0.5 % high, two 5e-4 high, four 3e-5: the Hermite element's error).
/// Tolerance: 1e-5 relative between the two elements at every mesh, both planes; 1e-4 to
/// Blevins with four elements.
#[test]
fn no_shear_locking_at_slenderness_1000_with_one_element() {
    for (fam, i, depth) in planes() {
        let len = 1000.0 * depth;
        let blevins = x_to_hz(1.87510f64.powi(4), i, len);
        for n in [1, 2, 4] {
            let ft = family(
                &beam_modes(len, n, &timoshenko, Support::Cantilever),
                fam,
                1,
            )[0];
            let fe = family(
                &beam_modes(len, n, &euler_bernoulli, Support::Cantilever),
                fam,
                1,
            )[0];
            println!(
                "{fam:?}, {n} element(s): Timoshenko {ft:.8} Hz, EB element {fe:.8} Hz \
                 ({:+.2e}), Blevins {blevins:.8} Hz ({:+.2e})",
                rel(ft, fe),
                rel(ft, blevins)
            );
            assert!(rel(ft, fe).abs() < 1e-5);
            if n == 4 {
                assert!(rel(ft, blevins).abs() < 1e-4);
            }
        }
    }
}

/// Rotary inertia alone (shear rigid, phi = 0): the simply supported Rayleigh beam.
///
/// Source: Han, Benaroya & Wei 1999, hinged-hinged Rayleigh model:
/// `X = lambda^4 / (1 + j lambda^2)`, `lambda = n pi` (a single spectrum); `ss_roots` with
/// g = 0. L/H = 2, 5, 10, modes 1-6 of both planes.
/// Mesh: 160 elements. Shear rigid, the element converges as h^4 (the Hermite cubic with a
/// consistent rotary inertia): measured worst error 1.3e-7 (mode 6). Tolerance: 3e-7 relative.
/// The effect checked is large: at L/h = 2, mode 6 is 45 % below Euler-Bernoulli.
#[test]
fn han_benaroya_wei_1999_simply_supported_rayleigh_beam() {
    for slender in [2.0, 5.0, 10.0] {
        let len = slender * H;
        for (fam, i, depth) in planes() {
            let (_, j) = g_j(i, len);
            let want = ss_reference_hz(i, len, 0.0, j, 6);
            report(
                &format!("Rayleigh beam, L/h = {}, {fam:?}", len / depth),
                &plane_hz(len, 160, &rayleigh, Support::SimplySupported, fam, 6),
                &want,
                3e-7,
            );
        }
    }
}

/// Shear deformation alone (no rotary inertia): the simply supported shear beam.
///
/// Source: Han, Benaroya & Wei 1999, hinged-hinged shear model:
/// `X = lambda^4 / (1 + g lambda^2)`, `lambda = n pi`; `ss_roots` with j = 0. L/H = 2, 5,
/// 10, modes 1-6 of both planes.
/// Mesh: 320 elements; the element converges as h^2 (see `plane_hz_and_limit`): measured
/// worst error 1.4e-4 (mode 6, L/h = 2). Tolerance: 1.6e-4 relative, and 2e-7 for the
/// Richardson limit of 160 and 320 elements (measured worst 2.2e-8).
#[test]
fn han_benaroya_wei_1999_simply_supported_shear_beam() {
    for slender in [2.0, 5.0, 10.0] {
        let len = slender * H;
        for (fam, i, depth) in planes() {
            let (g, _) = g_j(i, len);
            let want = ss_reference_hz(i, len, g, 0.0, 6);
            let (got, limit) =
                plane_hz_and_limit(len, 160, &shear_only, Support::SimplySupported, fam, 6);
            let name = format!("shear beam, L/h = {}, {fam:?}", len / depth);
            report(&name, &got, &want, 1.6e-4);
            report(&format!("{name}, limit"), &limit, &want, 2e-7);
        }
    }
}

// ------------------------------------------------------------------------------------------
// Properties of the element (proptest, 32 cases each), as tests/properties.rs checks them
// for the Euler-Bernoulli element, here down to stubby elements (L/h from 0.05).
// ------------------------------------------------------------------------------------------

fn config() -> ProptestConfig {
    ProptestConfig {
        cases: 32,
        failure_persistence: None,
        ..ProptestConfig::default()
    }
}

/// Material, section sides 5..100 mm, length 5 mm .. 2 m, kappa 0.5 .. 1.
fn element() -> impl Strategy<Value = (Material, SectionProps, f64, BeamTheory)> {
    (
        1000.0..9000.0f64,
        1e9..3e11f64,
        0.2..0.5f64,
        0.005..0.1f64,
        0.005..0.1f64,
        0.005..2.0f64,
        0.5..1.0f64,
    )
        .prop_map(|(rho, e, r, w, h, l, kappa)| {
            (
                Material { rho, e, g: e * r },
                Rect::new(w, h).props(),
                l,
                BeamTheory::Timoshenko {
                    shear_coefficient: kappa,
                },
            )
        })
}

fn unit_vec() -> impl Strategy<Value = Vector3<f64>> {
    (0.0..std::f64::consts::TAU, -1.0..1.0f64).prop_map(|(phi, z)| {
        let s = (1.0 - z * z).sqrt();
        Vector3::new(s * phi.cos(), s * phi.sin(), z)
    })
}

fn rotation() -> impl Strategy<Value = nalgebra::Matrix3<f64>> {
    (unit_vec(), -3.1..3.1f64)
        .prop_map(|(a, t)| *Rotation3::from_axis_angle(&Unit::new_normalize(a), t).matrix())
}

fn sym_eigs(a: &Mat12) -> Vec<f64> {
    let d = DMatrix::from_fn(12, 12, |i, j| a[(i, j)]);
    let mut v: Vec<f64> = d.symmetric_eigen().eigenvalues.iter().copied().collect();
    v.sort_by(|a, b| a.partial_cmp(b).unwrap());
    v
}

/// `D A D`, `D = diag(1, 1, 1, L, L, L, ...)`: one unit for all entries.
fn scaled(k: &Mat12, l: f64) -> Mat12 {
    Mat12::from_fn(|i, j| {
        let si = if i % 6 >= 3 { l } else { 1.0 };
        let sj = if j % 6 >= 3 { l } else { 1.0 };
        k[(i, j)] * si * sj
    })
}

proptest! {
    #![proptest_config(config())]

    /// K and M are symmetric, locally and after any rotation.
    #[test]
    fn timoshenko_matrices_symmetric((m, s, l, t) in element(), re in rotation()) {
        for a in [local_stiffness_for(t, &m, &s, l), local_mass_for(t, &m, &s, l)] {
            prop_assert!((a - a.transpose()).norm() <= 1e-14 * a.norm());
            let g = to_global(&a, &re);
            prop_assert!((g - g.transpose()).norm() <= 1e-12 * g.norm());
        }
    }

    /// K is positive semi-definite with exactly six zero eigenvalues (the rigid-body modes
    /// of the free element in 3-D); M is positive definite.
    #[test]
    fn timoshenko_stiffness_six_rigid_modes_mass_definite((m, s, l, t) in element()) {
        let ev = sym_eigs(&scaled(&local_stiffness_for(t, &m, &s, l), l));
        let top = ev[11];
        for e in &ev[..6] {
            prop_assert!(e.abs() < 1e-11 * top, "{ev:?}");
        }
        // The seventh is elastic, well clear of the six zeros' rounding. Not a fixed fraction of
        // the largest: a short stubby element's torsion, GJ L in these units, can be 2e-11 of
        // its axial EA / L (l = 5 mm, sides 5 mm, E = 1 GPa, G = 0.2 E), which a bound of
        // 1e-9 * top refused (CI found it at random).
        let zeros = ev[..6].iter().fold(0.0f64, |a, e| a.max(e.abs())).max(1e-16 * top);
        prop_assert!(ev[6] > 1e4 * zeros, "{ev:?}");
        let em = sym_eigs(&scaled(&local_mass_for(t, &m, &s, l), l));
        prop_assert!(em[0] > 1e-10 * em[11], "{em:?}");
    }

    /// Rigid motions of an arbitrarily placed element produce no force: `K_global r = 0`.
    #[test]
    fn timoshenko_rigid_motion_no_force(
        (m, s, l, t) in element(),
        dir in unit_vec(),
        hint in unit_vec(),
        x0 in prop::array::uniform3(-1.0..1.0f64),
        tr in prop::array::uniform3(-1.0..1.0f64),
        th in prop::array::uniform3(-1.0..1.0f64),
    ) {
        prop_assume!(dir.cross(&hint).norm() > 0.1);
        let p1 = Vector3::from(x0);
        let p2 = p1 + dir * l;
        let (re, _) = local_frame(&p1, &p2, &hint).unwrap();
        let k = to_global(&local_stiffness_for(t, &m, &s, l), &re);
        let (tr, th) = (Vector3::from(tr), Vector3::from(th));
        let mut r = nalgebra::SVector::<f64, 12>::zeros();
        for (n, x) in [p1, p2].iter().enumerate() {
            let u = tr + th.cross(x);
            for c in 0..3 {
                r[6 * n + c] = u[c];
                r[6 * n + 3 + c] = th[c];
            }
        }
        prop_assert!((k * r).norm() <= 1e-9 * k.norm() * r.norm(), "{}", (k * r).norm());
    }

    /// The transformed element's eigenvalues do not depend on its orientation.
    #[test]
    fn timoshenko_eigenvalues_rotation_invariant((m, s, l, t) in element(), re in rotation()) {
        for a in [local_stiffness_for(t, &m, &s, l), local_mass_for(t, &m, &s, l)] {
            let a = scaled(&a, l);
            let e0 = sym_eigs(&a);
            let e1 = sym_eigs(&to_global(&a, &re));
            for i in 0..12 {
                prop_assert!((e0[i] - e1[i]).abs() <= 1e-10 * e0[11], "{e0:?} vs {e1:?}");
            }
        }
    }
}
