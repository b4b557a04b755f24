//! Static stiffness at the tool (issue 21, docs/model.md Sect. 8): closed-form frames, the
//! whole mechanism against the independent frame code `tools/frame_check`, and the
//! properties of the tool-point compliance (symmetry, positive definiteness, fast path equal
//! to the dense reference path, linearity of the static solve).

mod common;

use kedopt::analysis::{tool_stiffness_dense, FastModel, ToolLoad, ToolStiffness};
use kedopt::fe::statics::DenseStatics;
use kedopt::fe::{BeamTheory, Entity, Frame, Joint, Material, Rect};
use kedopt::kinematics::Pose;
use kedopt::mechanism::{Design, ModelSpec};
use nalgebra::{Matrix3, Vector3};

const MAT: Material = Material {
    rho: 7800.0,
    e: 2.06e11,
    g: 7.94e10,
};

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

/// Largest entry difference of two compliances relative to the largest entry of `want`.
fn matrix_rel(got: &Matrix3<f64>, want: &Matrix3<f64>) -> f64 {
    (got - want).abs().max() / want.abs().max()
}

/// Cantilever tip compliance, Euler-Bernoulli and Timoshenko (Timoshenko & Gere, *Mechanics
/// of Materials*, cantilever with an end load: `delta = P L^3 / (3 E I)`; shear adds
/// `P L / (kappa G A)`, Timoshenko & Goodier Sect. 21): the point compliance at the tip of a
/// clamped beam along x, in both bending planes and axially (`L / (E A)`). One element is
/// exact for both theories under end loads; tolerance 1e-10 (rounding).
#[test]
fn timoshenko_gere_cantilever_tip_compliance() {
    let (l, w, h) = (0.4, 0.02, 0.05);
    for theory in [BeamTheory::EulerBernoulli, BeamTheory::timoshenko()] {
        let mut f = Frame::default();
        let g = f.group("beam");
        let a = f.add_node(Vector3::zeros(), g);
        let b = f.add_node(Vector3::new(l, 0.0, 0.0), g);
        f.add_beam(a, b, Rect::new(w, h), MAT, Vector3::y());
        f.joints.push(Joint::Clamp { node: a });
        let f = f.with_theory(theory);
        let st = DenseStatics::new(&f).unwrap();
        let c = st.point_compliance(f.entity_index(Entity::Node(b)), &Vector3::zeros());
        let area = w * h;
        let (iy, iz) = (w * h.powi(3) / 12.0, h * w.powi(3) / 12.0);
        let shear = match theory {
            BeamTheory::EulerBernoulli => 0.0,
            _ => l / (5.0 / 6.0 * MAT.g * area),
        };
        let want = [
            l / (MAT.e * area),
            l.powi(3) / (3.0 * MAT.e * iz) + shear,
            l.powi(3) / (3.0 * MAT.e * iy) + shear,
        ];
        for k in 0..3 {
            assert!(rel(c[(k, k)], want[k]) < 1e-10, "{theory:?} axis {k}: {c}");
        }
        assert!(c[(0, 1)].abs() < 1e-12 * c[(1, 1)]);
        // a point on a rigid arm 0.1 m beyond the tip (the offset of a tool point)
        if theory == BeamTheory::EulerBernoulli {
            let arm = 0.1;
            let cz = st.point_compliance(
                f.entity_index(Entity::Node(b)),
                &Vector3::new(arm, 0.0, 0.0),
            );
            // force P at x = L + arm on a beam of length L: deflection there is
            // P [L^3/3 + arm L^2 + arm^2 L] / EI (tip deflection, rotation times arm)
            let want_z = (l.powi(3) / 3.0 + arm * l * l + arm * arm * l) / (MAT.e * iy);
            assert!(rel(cz[(2, 2)], want_z) < 1e-10, "{cz}");
        }
    }
}

/// Fixed-base portal frame under a horizontal force at a beam-column joint (slope-deflection
/// method, e.g. Hibbeler, *Structural Analysis*, Sect. 11.5): with `a = E I_c / h` and
/// `b = E I_b / L`, sway `Delta = H h^2 (2a + 3b) / (12 a (a + 6b))` (two cantilevers when
/// `b = 0`, `H h^3 / (24 E I_c)` for a rigid beam). The method ignores axial strain; the
/// members (3 m columns, 4 m beam, 30 and 50 mm deep) keep that effect below the 1e-4
/// tolerance.
#[test]
fn hibbeler_fixed_base_portal_sway() {
    let (h, span) = (3.0, 4.0);
    let col = Rect::new(0.02, 0.03);
    let beam = Rect::new(0.02, 0.05);
    let mut f = Frame::default();
    let g = f.group("portal");
    let a0 = f.add_node(Vector3::zeros(), g);
    let a1 = f.add_node(Vector3::new(0.0, 0.0, h), g);
    let b1 = f.add_node(Vector3::new(span, 0.0, h), g);
    let b0 = f.add_node(Vector3::new(span, 0.0, 0.0), g);
    // in-plane bending (x-z) about the local axis along global y: width along y
    f.add_beam(a0, a1, col, MAT, Vector3::y());
    f.add_beam(a1, b1, beam, MAT, Vector3::y());
    f.add_beam(b0, b1, col, MAT, Vector3::y());
    f.joints.push(Joint::Clamp { node: a0 });
    f.joints.push(Joint::Clamp { node: b0 });
    let st = DenseStatics::new(&f).unwrap();
    let c = st.point_compliance(f.entity_index(Entity::Node(a1)), &Vector3::zeros());
    let ic = col.w * col.h.powi(3) / 12.0;
    let ib = beam.w * beam.h.powi(3) / 12.0;
    let (ea, eb) = (MAT.e * ic / h, MAT.e * ib / span);
    let sway = h * h * (2.0 * ea + 3.0 * eb) / (12.0 * ea * (ea + 6.0 * eb));
    assert!(rel(c[(0, 0)], sway) < 1e-4, "{} vs {sway}", c[(0, 0)]);
}

/// Table 1 at home against `tools/frame_check` (an independent implementation of
/// docs/model.md: element stiffness from the cantilever flexibility, joints by the null space
/// of the constraint matrix, not master/slave elimination), run as
/// `frame_check.py --stiffness [--offset d] [--theory timoshenko] [design overrides]`. The
/// compliance to 1e-6 of its largest entry (the printed 13 digits leave 1e-12; the two codes
/// differ in rounding only), the self-weight sag to 1e-6.
#[test]
fn table1_home_compliance_matches_frame_check() {
    struct Case {
        overrides: &'static [(&'static str, f64)],
        spec: ModelSpec,
        offset: f64,
        diag: [f64; 3],
        sag_um: f64,
    }
    let cases = [
        Case {
            overrides: &[],
            spec: ModelSpec::euler_bernoulli(1),
            offset: 0.0,
            diag: [1.914333537807e-07, 1.592434047885e-07, 1.529552907590e-09],
            sag_um: 0.231126520,
        },
        Case {
            overrides: &[],
            spec: ModelSpec::euler_bernoulli(1),
            offset: 0.1,
            diag: [2.454371066952e-07, 4.841153839684e-07, 1.529552907590e-09],
            sag_um: 0.231126520,
        },
        Case {
            overrides: &[],
            spec: ModelSpec::timoshenko(1),
            offset: -0.08,
            diag: [2.360629790563e-07, 3.741553917259e-07, 1.981220786402e-09],
            sag_um: 0.310569906,
        },
        Case {
            overrides: &[("r1", 0.065), ("link.h", 0.03), ("a_cross.w", 0.03)],
            spec: ModelSpec::euler_bernoulli(1),
            offset: 0.05,
            diag: [1.804776134082e-07, 1.929428861348e-07, 1.609778918856e-09],
            sag_um: 0.243715775,
        },
    ];
    for case in &cases {
        let mut d = Design::default();
        for &(k, v) in case.overrides {
            d.set(k, v).unwrap();
        }
        let load = ToolLoad {
            offset_m: case.offset,
            gravity: true,
        };
        let want = Matrix3::from_diagonal(&Vector3::from(case.diag));
        let model = FastModel::new(&d, case.spec).unwrap();
        let fast = model.session().stiffness(Pose::HOME, &load).unwrap();
        let dense = tool_stiffness_dense(&d, Pose::HOME, case.spec, &load).unwrap();
        for (name, s) in [("fast", &fast), ("dense", &dense)] {
            let e = matrix_rel(&s.compliance(), &want);
            assert!(
                e < 1e-6,
                "{name} {:?}: {e:e}\n{}",
                case.overrides,
                s.compliance()
            );
            let sag = s.gravity_sag_um.unwrap();
            assert!(rel(sag, case.sag_um) < 1e-6, "{name} sag {sag}");
        }
        assert!((fast.tool_point_m[2] - (d.l_ab + case.offset)).abs() < 1e-15);
    }
}

/// Self-consistency (labelled as such): at random poses and designs, both beam theories and
/// meshes 1 and 2, the compliance is symmetric (Maxwell-Betti) and positive definite, the fast
/// path (envelope Cholesky, the plan's T) equals the dense path (triplet assembly, its own
/// elimination) to 1e-9, and the derived stiffnesses are consistent with C_T.
#[test]
fn compliance_symmetric_positive_definite_fast_equals_dense() {
    let mut seed = 0x2545F4914F6CDD1Du64;
    let mut next = move || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    let keys = Design::default();
    for trial in 0..6 {
        let mut d = keys.clone();
        for (k, lo, hi) in [
            ("r1", 0.05, 0.07),
            ("l_ab", 0.12, 0.2),
            ("link.h", 0.02, 0.04),
        ] {
            d.set(k, lo + (hi - lo) * next()).unwrap();
        }
        let pose = Pose::new(0.5 * (next() - 0.5), 0.5 * (next() - 0.5));
        let spec = if trial % 2 == 0 {
            ModelSpec::euler_bernoulli(1 + trial % 3 / 2)
        } else {
            ModelSpec::timoshenko(1 + trial % 3 / 2)
        };
        let load = ToolLoad {
            offset_m: 0.2 * (next() - 0.5),
            gravity: trial % 3 == 0,
        };
        let model = FastModel::new(&d, spec).unwrap();
        let fast = model.session().stiffness(pose, &load).unwrap();
        let dense = tool_stiffness_dense(&d, pose, spec, &load).unwrap();
        let (cf, cd) = (fast.compliance(), dense.compliance());
        assert!(matrix_rel(&cf, &cd) < 1e-9, "trial {trial}\n{cf}\n{cd}");
        let sym = {
            // symmetry before the report symmetrises: the dense path's raw columns
            let mech = kedopt::mechanism::build(&d, pose, spec).unwrap();
            let st = DenseStatics::new(&mech.frame).unwrap();
            let body = mech
                .frame
                .entity_index(Entity::Body(kedopt::mechanism::TOOL_BODY));
            let r = Vector3::from(fast.tool_point_m) - mech.config.p;
            let c = st.point_compliance(body, &r);
            (c - c.transpose()).abs().max() / c.abs().max()
        };
        assert!(sym < 1e-9, "Maxwell-Betti: asymmetry {sym:e}");
        let eig = cf.symmetric_eigen().eigenvalues;
        assert!(eig.min() > 0.0, "{eig}");
        check_derived(&fast);
        if load.gravity {
            let (a, b) = (fast.gravity_sag_um.unwrap(), dense.gravity_sag_um.unwrap());
            assert!(rel(a, b) < 1e-9, "{a} {b}");
        }
    }
}

/// The derived values against C_T: 1/C_ii; along w; the least lateral stiffness no larger
/// than the stiffness along any direction normal to w (sampled) and equal to it at the
/// softest one.
fn check_derived(s: &ToolStiffness) {
    let c = s.compliance();
    let k = s.k_n_per_um;
    for (i, v) in [k.x, k.y, k.z].into_iter().enumerate() {
        assert!(rel(v, 1e-6 / c[(i, i)]) < 1e-12);
    }
    let w = Vector3::from(s.tool_axis);
    assert!(rel(k.axial, 1e-6 / w.dot(&(c * w))) < 1e-12);
    let e1 = w.cross(&Vector3::new(0.3, -0.7, 0.2)).normalize();
    let e2 = w.cross(&e1);
    let mut least = f64::INFINITY;
    for i in 0..3600 {
        let a = i as f64 * std::f64::consts::PI / 3600.0;
        let u = e1 * a.cos() + e2 * a.sin();
        // stiffness along u for a force along u: 1 / (u' C u) >= the least lateral
        least = least.min(1e-6 / u.dot(&(c * u)));
    }
    assert!(k.lateral_min <= least * (1.0 + 1e-12));
    assert!(
        rel(k.lateral_min, least) < 1e-5,
        "{} vs {least}",
        k.lateral_min
    );
}

/// Linearity of the static solve (self-consistency): the tool point's displacement under a
/// force F is C_T F, checked against the dense solve of that load, and twice the force
/// moves it twice as far.
#[test]
fn static_solve_is_linear_in_the_force() {
    let d = Design::default();
    let pose = Pose::new(0.2, -0.3);
    let mech = kedopt::mechanism::build(&d, pose, 1).unwrap();
    let st = DenseStatics::new(&mech.frame).unwrap();
    let body = mech
        .frame
        .entity_index(Entity::Body(kedopt::mechanism::TOOL_BODY));
    let r = mech.config.r.column(2).into_owned() * 0.07;
    let c = st.point_compliance(body, &r);
    let f = Vector3::new(120.0, -40.0, 300.0);
    let full = kedopt::fe::statics::force_at(&r, &f);
    let mut b = nalgebra::DVector::zeros(st.assembled.n());
    for (dof, &fd) in full.iter().enumerate() {
        for &(col, v) in &st.assembled.reduction.rows[body][dof] {
            b[col] += v * fd;
        }
    }
    let u = st.point_displacement(body, &r, &b);
    assert!((u - c * f).norm() < 1e-12 * u.norm());
    let u2 = st.point_displacement(body, &r, &(b * 2.0));
    assert!((u2 - u * 2.0).norm() < 1e-12 * u.norm());
}

/// The certified least stiffness over the continuous workspace (issue 21): the Table 1
/// design and a modified one, both beam theories, a tool offset. Independent reference: brute
/// force over a 65 x 65 polar grid of the same cone (65 radii to the rim, 65 azimuths) on the
/// fast path, itself checked against the dense path above. The certified least lateral and
/// axial stiffness must be at or below the study grid's and within 0.05 % of the polar grid's
/// least (or below it).
#[test]
fn certified_least_stiffness_matches_a_65_by_65_polar_grid() {
    use kedopt::analysis::model_stiffness_on;
    use kedopt::exec::Executor;
    use kedopt::kinematics::Workspace;
    use kedopt::run::design::{modal_summary, stiffness_report};
    use kedopt::study::Study;
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("studies/paper.toml");
    let mut study = Study::load(&path).unwrap();
    let Workspace::Cone { tilt_max, .. } = study.workspace else {
        panic!("the paper study samples the cone")
    };
    let exec = Executor::plain();
    let polar = common::polar_poses(tilt_max, 65);
    for (case, beam) in [(0, "euler-bernoulli"), (1, "timoshenko")] {
        study.file.model.beam = Some(if beam == "timoshenko" {
            kedopt::study::BeamKind::Timoshenko
        } else {
            kedopt::study::BeamKind::EulerBernoulli
        });
        study.file.stiffness.tool_offset_m = [0.0, 0.06][case];
        if case == 1 {
            study.file.design.set("link.h", 0.034).unwrap();
            study.file.design.set("r2", 0.07).unwrap();
        }
        let d = study.file.design.clone();
        let map = modal_summary(&d, &study, 1, &exec).unwrap().map;
        let r = stiffness_report(&d, &study, &map, &exec).unwrap();
        let model = FastModel::new(&d, study.model()).unwrap();
        let brute = model_stiffness_on(&exec, &model, &polar, &study.tool_load()).unwrap();
        for (name, c, pick) in [
            (
                "lateral",
                &r.lateral_min,
                (|s: &ToolStiffness| s.k_n_per_um.lateral_min) as fn(&ToolStiffness) -> f64,
            ),
            ("axial", &r.axial_min, |s: &ToolStiffness| {
                s.k_n_per_um.axial
            }),
        ] {
            let least = brute.iter().map(pick).fold(f64::INFINITY, f64::min);
            assert!(c.certified_n_per_um <= c.grid_n_per_um);
            assert!(
                c.certified_n_per_um <= least * (1.0 + 5e-4),
                "{beam} {name}: certified {} vs polar grid {least}",
                c.certified_n_per_um
            );
            eprintln!(
                "{beam} offset {}: {name} grid {:.5}, certified {:.5}, polar 65x65 {least:.5} N/um",
                study.file.stiffness.tool_offset_m, c.grid_n_per_um, c.certified_n_per_um
            );
            // the pose reported is where the stiffness takes that value
            let p = Pose::new(
                c.pose.theta1_deg.to_radians(),
                c.pose.theta2_deg.to_radians(),
            );
            let at = pick(&model.session().stiffness(p, &study.tool_load()).unwrap());
            assert!(
                rel(at, c.certified_n_per_um) < 1e-9,
                "{at} vs {}",
                c.certified_n_per_um
            );
        }
    }
}

/// Issue 20 item 14 (self-consistency, labelled as such): the fine polar fields the smooth
/// maps are drawn from hold f1..f4 and both stiffnesses on 1 + 24 x 72 poses, and their
/// centre is the home pose: equal to the map's home values and the home stiffness.
#[test]
fn fine_polar_fields_start_at_home() {
    use kedopt::exec::Executor;
    use kedopt::run::design::{modal_summary, stiffness_report};
    use kedopt::study::Study;
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("studies/paper.toml");
    let study = Study::load(&path).unwrap();
    let exec = Executor::plain();
    let map = modal_summary(study.design(), &study, 4, &exec).unwrap().map;
    assert_eq!(map.fine_hz.len(), 4);
    let home = map
        .points
        .iter()
        .find(|p| p.wx == 0.0 && p.wy == 0.0)
        .unwrap();
    for (k, f) in map.fine_hz.iter().enumerate() {
        assert_eq!(f.values.len(), 1 + 24 * 72);
        assert!(
            rel(f.values[0], home.frequencies_hz[k]) < 1e-9,
            "f{}",
            k + 1
        );
    }
    let s = stiffness_report(study.design(), &study, &map, &exec).unwrap();
    assert_eq!(s.fine.len(), 2);
    assert!(rel(s.fine[0].values[0], s.home.k_n_per_um.lateral_min) < 1e-12);
    assert!(rel(s.fine[1].values[0], s.home.k_n_per_um.axial) < 1e-12);
    // the fine grid reaches the rim: its least lateral stiffness is no lower than the
    // certified one by more than the search's tolerance
    let least = s.fine[0]
        .values
        .iter()
        .copied()
        .fold(f64::INFINITY, f64::min);
    assert!(least >= s.lateral_min.certified_n_per_um * (1.0 - 5e-4));
}
