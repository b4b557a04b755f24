//! 3D Euler-Bernoulli beam element: 12 DOF, cubic transverse and linear axial / torsional
//! shape functions (paper Sect. 4, Eqs. 16-19).
//!
//! Local DOF order: `[u1 v1 w1 rx1 ry1 rz1, u2 v2 w2 rx2 ry2 rz2]` with x along the element.

use nalgebra::{Matrix3, SMatrix, Vector3};

use super::section::{Material, SectionProps};

pub type Mat12 = SMatrix<f64, 12, 12>;

/// Local stiffness matrix `k` of Eq. 18 (from the strain energy of Eq. 17: axial EA, bending
/// E I_z in x-y, E I_y in x-z, Saint-Venant torsion G J).
pub fn local_stiffness(mat: &Material, s: &SectionProps, l: f64) -> Mat12 {
    let mut k = Mat12::zeros();
    let ea = mat.e * s.area / l;
    let gj = mat.g * s.j / l;
    let (eiz, eiy) = (mat.e * s.iz, mat.e * s.iy);
    let l2 = l * l;
    let l3 = l2 * l;
    let mut set = |i: usize, j: usize, v: f64| {
        k[(i, j)] += v;
        if i != j {
            k[(j, i)] += v;
        }
    };
    set(0, 0, ea);
    set(6, 6, ea);
    set(0, 6, -ea);
    set(3, 3, gj);
    set(9, 9, gj);
    set(3, 9, -gj);
    // Bending in x-y (v, rz), I_z.
    set(1, 1, 12.0 * eiz / l3);
    set(7, 7, 12.0 * eiz / l3);
    set(1, 7, -12.0 * eiz / l3);
    set(1, 5, 6.0 * eiz / l2);
    set(1, 11, 6.0 * eiz / l2);
    set(5, 7, -6.0 * eiz / l2);
    set(7, 11, -6.0 * eiz / l2);
    set(5, 5, 4.0 * eiz / l);
    set(11, 11, 4.0 * eiz / l);
    set(5, 11, 2.0 * eiz / l);
    // Bending in x-z (w, ry), I_y: dw/dx = -ry.
    set(2, 2, 12.0 * eiy / l3);
    set(8, 8, 12.0 * eiy / l3);
    set(2, 8, -12.0 * eiy / l3);
    set(2, 4, -6.0 * eiy / l2);
    set(2, 10, -6.0 * eiy / l2);
    set(4, 8, 6.0 * eiy / l2);
    set(8, 10, 6.0 * eiy / l2);
    set(4, 4, 4.0 * eiy / l);
    set(10, 10, 4.0 * eiy / l);
    set(4, 10, 2.0 * eiy / l);
    k
}

/// Local consistent mass matrix `m` of Eq. 18 from the kinetic energy of Eq. 16: translational
/// inertia rho A with the same shape functions, torsional inertia rho (I_y + I_z) L / 3 on the
/// diagonal and / 6 off it, and no rotary inertia of bending (Eq. 16 has none).
pub fn local_mass(mat: &Material, s: &SectionProps, l: f64) -> Mat12 {
    let mut m = Mat12::zeros();
    let ml = mat.rho * s.area * l;
    let a = ml / 420.0;
    let ip = mat.rho * (s.iy + s.iz) * l;
    let mut set = |i: usize, j: usize, v: f64| {
        m[(i, j)] += v;
        if i != j {
            m[(j, i)] += v;
        }
    };
    set(0, 0, ml / 3.0);
    set(6, 6, ml / 3.0);
    set(0, 6, ml / 6.0);
    set(3, 3, ip / 3.0);
    set(9, 9, ip / 3.0);
    set(3, 9, ip / 6.0);
    // x-y plane (v, rz)
    set(1, 1, 156.0 * a);
    set(7, 7, 156.0 * a);
    set(1, 7, 54.0 * a);
    set(1, 5, 22.0 * l * a);
    set(1, 11, -13.0 * l * a);
    set(5, 7, 13.0 * l * a);
    set(7, 11, -22.0 * l * a);
    set(5, 5, 4.0 * l * l * a);
    set(11, 11, 4.0 * l * l * a);
    set(5, 11, -3.0 * l * l * a);
    // x-z plane (w, ry): signs of the w-ry couplings flip.
    set(2, 2, 156.0 * a);
    set(8, 8, 156.0 * a);
    set(2, 8, 54.0 * a);
    set(2, 4, -22.0 * l * a);
    set(2, 10, 13.0 * l * a);
    set(4, 8, -13.0 * l * a);
    set(8, 10, 22.0 * l * a);
    set(4, 4, 4.0 * l * l * a);
    set(10, 10, 4.0 * l * l * a);
    set(4, 10, -3.0 * l * l * a);
    m
}

/// Rotation `Re` whose rows are the element's local axes in the global frame: x along
/// `p2 - p1`, y along the component of `y_hint` normal to x, z = x cross y.
/// Returns None when the element has zero length or `y_hint` is parallel to it.
pub fn local_frame(
    p1: &Vector3<f64>,
    p2: &Vector3<f64>,
    y_hint: &Vector3<f64>,
) -> Option<(Matrix3<f64>, f64)> {
    let d = p2 - p1;
    let l = d.norm();
    if !(l > 0.0) || !l.is_finite() {
        return None;
    }
    let ex = d / l;
    let y = y_hint - ex * ex.dot(y_hint);
    let ny = y.norm();
    if !(ny > 1e-9 * y_hint.norm()) {
        return None;
    }
    let ey = y / ny;
    let ez = ex.cross(&ey);
    Some((
        Matrix3::from_rows(&[ex.transpose(), ey.transpose(), ez.transpose()]),
        l,
    ))
}

/// `T' a T` with `T = diag(Re, Re, Re, Re)` (Eq. 19), done block by block, for a symmetric `a`.
pub fn to_global(a: &Mat12, re: &Matrix3<f64>) -> Mat12 {
    let mut out = Mat12::zeros();
    let ret = re.transpose();
    // `a` is symmetric: the blocks above the diagonal, mirrored
    for bi in 0..4 {
        for bj in bi..4 {
            let blk: Matrix3<f64> = a.fixed_view::<3, 3>(3 * bi, 3 * bj).into_owned();
            let g = ret * blk * re;
            out.fixed_view_mut::<3, 3>(3 * bi, 3 * bj).copy_from(&g);
            if bj > bi {
                out.fixed_view_mut::<3, 3>(3 * bj, 3 * bi)
                    .copy_from(&g.transpose());
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fe::section::Rect;
    use nalgebra::{DMatrix, Rotation3};

    fn sample() -> (Material, SectionProps, f64) {
        (Material::default(), Rect::new(0.02, 0.05).props(), 0.3)
    }

    fn sym_eigs(a: &Mat12) -> Vec<f64> {
        let d = DMatrix::from_fn(12, 12, |i, j| a[(i, j)]);
        let mut v: Vec<f64> = d.symmetric_eigen().eigenvalues.iter().copied().collect();
        v.sort_by(|a, b| a.partial_cmp(b).unwrap());
        v
    }

    #[test]
    fn element_matrices_are_symmetric() {
        let (m, s, l) = sample();
        let k = local_stiffness(&m, &s, l);
        let mm = local_mass(&m, &s, l);
        assert!((k - k.transpose()).norm() <= 1e-12 * k.norm());
        assert!((mm - mm.transpose()).norm() <= 1e-12 * mm.norm());
    }

    /// Exactly six rigid-body zero modes: the seventh eigenvalue is far from zero.
    #[test]
    fn stiffness_has_six_rigid_body_modes() {
        let (m, s, l) = sample();
        let ev = sym_eigs(&local_stiffness(&m, &s, l));
        let scale = ev[11];
        for e in &ev[..6] {
            assert!(e.abs() < 1e-9 * scale, "{ev:?}");
        }
        assert!(ev[6] > 1e-6 * scale);
        // Rigid translations and rotations produce no force.
        let k = local_stiffness(&m, &s, l);
        let mut rot = nalgebra::SVector::<f64, 12>::zeros();
        rot[5] = 1.0; // rz at both nodes, v2 = L
        rot[11] = 1.0;
        rot[7] = l;
        assert!((k * rot).norm() < 1e-9 * k.norm());
    }

    /// Mass matrix reproduces the rigid-body mass rho A L for a translation.
    #[test]
    fn mass_matrix_total_mass() {
        let (m, s, l) = sample();
        let mm = local_mass(&m, &s, l);
        for dir in 0..3 {
            let mut u = nalgebra::SVector::<f64, 12>::zeros();
            u[dir] = 1.0;
            u[6 + dir] = 1.0;
            let mass = (u.transpose() * mm * u)[(0, 0)];
            assert!((mass - m.rho * s.area * l).abs() < 1e-12 * mass);
        }
    }

    /// Eigenvalues of the element in global coordinates do not depend on its orientation.
    #[test]
    fn eigenvalues_invariant_under_rotation() {
        let (m, s, l) = sample();
        let k = local_stiffness(&m, &s, l);
        let mm = local_mass(&m, &s, l);
        let e0k = sym_eigs(&k);
        let e0m = sym_eigs(&mm);
        for (ax, ang) in [
            (Vector3::new(1.0, 2.0, 3.0), 0.7),
            (Vector3::new(-1.0, 0.2, 0.1), 2.1),
        ] {
            let r = Rotation3::from_axis_angle(&nalgebra::Unit::new_normalize(ax), ang);
            let re = *r.matrix();
            let ek = sym_eigs(&to_global(&k, &re));
            let em = sym_eigs(&to_global(&mm, &re));
            for i in 0..12 {
                assert!((ek[i] - e0k[i]).abs() <= 1e-9 * e0k[11]);
                assert!((em[i] - e0m[i]).abs() <= 1e-9 * e0m[11]);
            }
        }
    }

    #[test]
    fn local_frame_rejects_degenerate_elements() {
        let p = Vector3::zeros();
        assert!(local_frame(&p, &p, &Vector3::y()).is_none());
        assert!(local_frame(&p, &Vector3::x(), &Vector3::x()).is_none());
        let (re, l) = local_frame(&p, &Vector3::new(0.0, 0.0, 2.0), &Vector3::y()).unwrap();
        assert_eq!(l, 2.0);
        assert!((re * Vector3::z() - Vector3::x()).norm() < 1e-15);
    }
}
