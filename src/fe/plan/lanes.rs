//! [`AssemblyPlan::assemble_remapped`] on [`LANES`] frames of the plan's topology at once (the
//! poses of a design): the per-frame geometry (element frames, `T`'s coefficients, the bodies'
//! mass matrices) lane by lane with the scalar code, the arithmetic on the element matrices
//! (the rotation to global axes, the congruence with `T_e`, the scatter) on the lanes
//! together ([`crate::linalg::lanes`]). Each lane's operations are the scalar assembly's, in
//! its order, so each lane's K and M have the scalar assembly's bits (tested).

use super::{local_key, AssemblyPlan, ElementPlan, PlanWorkspace, Remap};
use crate::fe::beam::{local_frame, Mat12};
use crate::fe::frame::Frame;
use crate::fe::joints::coordinate_springs;
use crate::fe::FeError;
use crate::linalg::lanes::{Lanes, Portable, Simd, LANES};
use nalgebra::Matrix3;
use std::sync::Arc;

const ZERO: Lanes = [0.0; LANES];

/// Lane buffers of [`AssemblyPlan::assemble_remapped_lanes`].
#[derive(Clone, Debug, Default)]
pub struct LaneAssembly {
    t: Vec<Lanes>,
    ke: Vec<Lanes>,
    me: Vec<Lanes>,
    at: Vec<Lanes>,
    out: Vec<Lanes>,
}

impl AssemblyPlan {
    /// [`AssemblyPlan::assemble_remapped`] of `frames[l]` into lane `l` of `kout`, `mout`
    /// (each lane's values the bits of the scalar assembly of its frame). `Ok(false)`: a
    /// frame's beam differs in length or section from the plan's (the lanes share the plan's
    /// local matrices); assemble those frames one by one.
    pub fn assemble_remapped_lanes(
        &self,
        frames: [&Frame; LANES],
        ws: &mut PlanWorkspace,
        kout: &mut [Lanes],
        mout: &mut [Lanes],
        remap: &Remap,
    ) -> Result<bool, FeError> {
        if frames.iter().any(|f| !self.fits(f))
            || !Arc::ptr_eq(&remap.st, &self.st)
            || kout.len() != remap.klen
            || mout.len() != remap.mlen
        {
            return Err(FeError::BadJoint(
                "frame or target storage do not match the assembly plan".into(),
            ));
        }
        #[cfg(target_arch = "x86_64")]
        if let Some(avx) = crate::linalg::lanes::Avx::detect() {
            // SAFETY: the CPU has AVX2 (`detect`).
            return unsafe { lanes_avx2(avx, self, frames, ws, kout, mout, remap) };
        }
        lanes_body(Portable, self, frames, ws, kout, mout, remap)
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn lanes_avx2(
    avx: crate::linalg::lanes::Avx,
    plan: &AssemblyPlan,
    frames: [&Frame; LANES],
    ws: &mut PlanWorkspace,
    kout: &mut [Lanes],
    mout: &mut [Lanes],
    remap: &Remap,
) -> Result<bool, FeError> {
    lanes_body(avx, plan, frames, ws, kout, mout, remap)
}

#[inline(always)]
fn lanes_body<S: Simd>(
    s: S,
    plan: &AssemblyPlan,
    frames: [&Frame; LANES],
    ws: &mut PlanWorkspace,
    kv: &mut [Lanes],
    mv: &mut [Lanes],
    remap: &Remap,
) -> Result<bool, FeError> {
    let st = &plan.st;
    ws.ensure(st);
    let nt = st.t_col.len();
    {
        let lw = &mut ws.lanes;
        if lw.t.len() != nt || lw.out.len() != st.max_nc * st.max_nc {
            lw.t = vec![ZERO; nt];
            lw.ke = vec![ZERO; 144];
            lw.me = vec![ZERO; 144];
            lw.at = vec![ZERO; 12 * st.max_nc];
            lw.out = vec![ZERO; st.max_nc * st.max_nc];
        }
    }
    for (l, f) in frames.iter().enumerate() {
        plan.fill_t(f, ws)?;
        for (d, v) in ws.lanes.t.iter_mut().zip(&ws.t) {
            d[l] = *v;
        }
    }
    // the geometry first, lane by lane: the scalar loop's errors, and the shared local
    // matrices' check, before any arithmetic
    for (i, bm) in frames[0].beams.iter().enumerate() {
        let Some((l0, key, _, _)) = &plan.locals[i] else {
            return Ok(false);
        };
        for f in &frames {
            let bm = &f.beams[i];
            let (p1, p2) = (f.nodes[bm.n1], f.nodes[bm.n2]);
            let (_, l) = local_frame(&p1, &p2, &bm.width_dir).ok_or(FeError::DegenerateBeam(i))?;
            bm.check(i)?;
            if !((l - l0).abs() <= 1e-12 * l0 && *key == local_key(bm)) {
                return Ok(false);
            }
        }
        let _ = bm;
    }
    kv.iter_mut().for_each(|v| *v = ZERO);
    mv.iter_mut().for_each(|v| *v = ZERO);
    let lw = &mut ws.lanes;
    for (i, p) in st.beam_plans.iter().enumerate() {
        let Some((_, _, kl, ml)) = &plan.locals[i] else {
            unreachable!("checked above")
        };
        let re: [Matrix3<f64>; LANES] = std::array::from_fn(|l| {
            let bm = &frames[l].beams[i];
            let (p1, p2) = (frames[l].nodes[bm.n1], frames[l].nodes[bm.n2]);
            local_frame(&p1, &p2, &bm.width_dir)
                .expect("checked above")
                .0
        });
        let re4: [Lanes; 9] = std::array::from_fn(|q| std::array::from_fn(|l| re[l][q]));
        to_global(s, kl, &re4, &mut lw.ke);
        to_global(s, ml, &re4, &mut lw.me);
        let map = &remap.beams[i];
        let nm = map.len() / 2;
        congruence(s, p, &lw.ke, 12, &lw.t, &mut lw.at, &mut lw.out);
        scatter_upper(s, p.nc, &lw.out, &map[..nm], kv);
        congruence(s, p, &lw.me, 12, &lw.t, &mut lw.at, &mut lw.out);
        scatter_upper(s, p.nc, &lw.out, &map[nm..], mv);
    }
    for (j, p) in st.body_plans.iter().enumerate() {
        for (l, f) in frames.iter().enumerate() {
            let mb = f.bodies[j].mass_matrix();
            for (d, v) in lw.me.iter_mut().zip(mb.as_slice()) {
                d[l] = *v;
            }
        }
        congruence(s, p, &lw.me, 6, &lw.t, &mut lw.at, &mut lw.out);
        scatter_upper(s, p.nc, &lw.out, &remap.bodies[j], mv);
    }
    for (j, p) in st.spring_plans.iter().enumerate() {
        for (l, f) in frames.iter().enumerate() {
            for (d, v) in lw.ke.iter_mut().zip(f.springs[j].k.as_slice()) {
                d[l] = *v;
            }
        }
        congruence(s, p, &lw.ke, 6, &lw.t, &mut lw.at, &mut lw.out);
        scatter_upper(s, p.nc, &lw.out, &remap.springs[j], kv);
    }
    for (sj, (j, _)) in st.joint_springs.iter().enumerate() {
        let pos = &remap.joint_springs[sj];
        for (l, f) in frames.iter().enumerate() {
            for ((_, k), &q) in coordinate_springs(&f.joints[*j]).zip(pos) {
                kv[q as usize][l] += k;
            }
        }
    }
    Ok(true)
}

/// [`crate::fe::beam::to_global`] on each lane, `out` column-major 12 x 12: block by block
/// `(Re' blk) Re` with nalgebra's sums (`(a0 b0 + a1 b1) + a2 b2`), the blocks below the
/// diagonal mirrored.
#[inline(always)]
fn to_global<S: Simd>(s: S, a: &Mat12, re: &[Lanes; 9], out: &mut [Lanes]) {
    // re[r + 3 c] = Re(r, c) (nalgebra's column-major order)
    let r = |i: usize, j: usize| s.load(&re[i + 3 * j]);
    for bi in 0..4 {
        for bj in bi..4 {
            // g1 = Re' blk: g1(i, j) = sum_k Re(k, i) blk(k, j)
            let mut g1 = [[s.zero(); 3]; 3];
            for (i, row) in g1.iter_mut().enumerate() {
                for (j, g) in row.iter_mut().enumerate() {
                    let b = |k: usize| s.splat(a[(3 * bi + k, 3 * bj + j)]);
                    let p0 = s.mul(r(0, i), b(0));
                    let p1 = s.mul(r(1, i), b(1));
                    let p2 = s.mul(r(2, i), b(2));
                    *g = s.add(s.add(p0, p1), p2);
                }
            }
            for i in 0..3 {
                for j in 0..3 {
                    let p0 = s.mul(g1[i][0], r(0, j));
                    let p1 = s.mul(g1[i][1], r(1, j));
                    let p2 = s.mul(g1[i][2], r(2, j));
                    let g = s.add(s.add(p0, p1), p2);
                    let (gi, gj) = (3 * bi + i, 3 * bj + j);
                    s.store(&mut out[gi + 12 * gj], g);
                    if bj > bi {
                        s.store(&mut out[gj + 12 * gi], g);
                    }
                }
            }
        }
    }
}

/// The scalar `congruence` on each lane: `out = T_e' A T_e` (`nc x nc`, upper triangle).
#[inline(always)]
fn congruence<S: Simd>(
    s: S,
    p: &ElementPlan,
    a: &[Lanes],
    na: usize,
    t: &[Lanes],
    at: &mut [Lanes],
    out: &mut [Lanes],
) {
    let nc = p.nc;
    if let Some(sel) = &p.sel {
        let out = &mut out[..nc * nc];
        for (pp, &(ip, tp)) in sel.iter().enumerate() {
            let vp = s.load(&t[tp as usize]);
            let col = &a[ip as usize * na..(ip as usize + 1) * na];
            let row = &mut out[pp * nc..(pp + 1) * nc];
            for (o, &(iq, tq)) in row[pp..].iter_mut().zip(&sel[pp..]) {
                let v = s.mul(
                    s.mul(vp, s.load(&t[tq as usize])),
                    s.load(&col[iq as usize]),
                );
                s.store(o, v);
            }
        }
        return;
    }
    let at = &mut at[..na * nc];
    at.iter_mut().for_each(|v| *v = ZERO);
    for &(kk, j, ti) in &p.te {
        let tv = t[ti as usize];
        if tv == ZERO {
            continue;
        }
        let v = s.load(&tv);
        let (kk, j) = (kk as usize, j as usize);
        let col = &a[kk * na..(kk + 1) * na];
        for i in 0..na {
            // a lane whose coefficient is zero is skipped by the scalar loop: add +0.0 there
            let x = s.unless_zero(v, s.mul(s.load(&col[i]), v));
            let e = &mut at[i * nc + j];
            let y = s.add(s.load(e), x);
            s.store(e, y);
        }
    }
    let out = &mut out[..nc * nc];
    out.iter_mut().for_each(|v| *v = ZERO);
    for &(i, pp, ti) in &p.te {
        let tv = t[ti as usize];
        if tv == ZERO {
            continue;
        }
        let v = s.load(&tv);
        let (i, pp) = (i as usize, pp as usize);
        let src = &at[i * nc + pp..(i + 1) * nc];
        let dst = &mut out[pp * nc + pp..(pp + 1) * nc];
        for (d, x) in dst.iter_mut().zip(src) {
            let y = s.add(s.load(d), s.unless_zero(v, s.mul(v, s.load(x))));
            s.store(d, y);
        }
    }
}

/// The scalar `scatter_upper` on each lane.
#[inline(always)]
fn scatter_upper<S: Simd>(s: S, nc: usize, out: &[Lanes], map: &[u32], vals: &mut [Lanes]) {
    let mut rest = map;
    for p in 0..nc {
        let row = &out[p * nc + p..(p + 1) * nc];
        let (m, r) = rest.split_at(row.len());
        for (v, &i) in row.iter().zip(m) {
            let e = &mut vals[i as usize];
            let y = s.add(s.load(e), s.load(v));
            s.store(e, y);
        }
        rest = r;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::Pose;
    use crate::mechanism::{build, Design, ModelSpec};

    /// Self-consistency (a reordering of the scalar assembly's loops): every lane of the lane
    /// assembly has the bits of the scalar assembly of its frame, portable and AVX2, on the
    /// paper's design (Euler-Bernoulli and Timoshenko, mesh 1 and 2) and on one with
    /// compliant joints and drives (spring coordinates), at poses up to 1.1 rad.
    #[test]
    fn every_lane_has_the_bits_of_the_scalar_assembly() {
        let compliant = crate::mechanism::design::compliant_test_design();
        let poses = [
            Pose::new(0.2, -0.15),
            Pose::HOME,
            Pose::new(-0.7, 0.4),
            Pose::new(1.1, 0.05),
        ];
        let cases = [
            (Design::default(), ModelSpec::euler_bernoulli(1)),
            (Design::default(), ModelSpec::timoshenko(2)),
            (compliant, ModelSpec::euler_bernoulli(1)),
        ];
        for (d, spec) in &cases {
            let mechs: Vec<_> = poses.iter().map(|&p| build(d, p, *spec).unwrap()).collect();
            let plan = AssemblyPlan::new(&mechs[1].frame).unwrap();
            let (k, m) = plan.pattern();
            let kpos: Vec<usize> = (0..k.nnz()).map(|q| k.nnz() - 1 - q).collect();
            let mpos: Vec<usize> = (0..m.nnz()).collect();
            let remap = plan.remap(&kpos, &mpos, k.nnz(), m.nnz()).unwrap();
            let mut ws = PlanWorkspace::default();
            let scalar: Vec<(Vec<f64>, Vec<f64>)> = mechs
                .iter()
                .map(|mc| {
                    let (mut kv, mut mv) = (vec![0.0; k.nnz()], vec![0.0; m.nnz()]);
                    plan.assemble_remapped(&mc.frame, &mut ws, &mut kv, &mut mv, &remap)
                        .unwrap();
                    (kv, mv)
                })
                .collect();
            let frames: [&Frame; LANES] = std::array::from_fn(|l| &mechs[l].frame);
            let mut runs = Vec::new();
            let (mut k4, mut m4) = (vec![ZERO; k.nnz()], vec![ZERO; m.nnz()]);
            assert!(
                lanes_body(Portable, &plan, frames, &mut ws, &mut k4, &mut m4, &remap).unwrap()
            );
            runs.push((k4.clone(), m4.clone()));
            #[cfg(target_arch = "x86_64")]
            if let Some(avx) = crate::linalg::lanes::Avx::detect() {
                assert!(lanes_body(avx, &plan, frames, &mut ws, &mut k4, &mut m4, &remap).unwrap());
                runs.push((k4.clone(), m4.clone()));
            }
            for (k4, m4) in &runs {
                for (l, (kv, mv)) in scalar.iter().enumerate() {
                    let same = |a: &[f64], b: &[Lanes]| {
                        a.iter().zip(b).all(|(u, v)| u.to_bits() == v[l].to_bits())
                    };
                    assert!(same(kv, k4) && same(mv, m4), "{spec:?} lane {l}");
                }
            }
        }
    }

    /// A frame whose beam is longer than the plan's (the lanes share its local matrices) is
    /// declined, not assembled with the wrong ones.
    #[test]
    fn a_beam_off_the_plans_length_is_declined() {
        let d = Design::default();
        let mech = build(&d, Pose::HOME, 1).unwrap();
        let plan = AssemblyPlan::new(&mech.frame).unwrap();
        let mut longer = Design::default();
        longer.l_ab *= 1.01;
        let other = build(&longer, Pose::HOME, 1).unwrap();
        let (k, m) = plan.pattern();
        let kpos: Vec<usize> = (0..k.nnz()).collect();
        let mpos: Vec<usize> = (0..m.nnz()).collect();
        let remap = plan.remap(&kpos, &mpos, k.nnz(), m.nnz()).unwrap();
        let frames = [&mech.frame, &mech.frame, &other.frame, &mech.frame];
        let (mut k4, mut m4) = (vec![ZERO; k.nnz()], vec![ZERO; m.nnz()]);
        let mut ws = PlanWorkspace::default();
        assert!(!plan
            .assemble_remapped_lanes(frames, &mut ws, &mut k4, &mut m4, &remap)
            .unwrap());
        let frames = [&mech.frame; LANES];
        assert!(plan
            .assemble_remapped_lanes(frames, &mut ws, &mut k4, &mut m4, &remap)
            .unwrap());
    }
}
