//! Allocation-free re-assembly of the reduced K and M on a fixed sparsity pattern.
//!
//! The joint structure of a frame (which entity is slave of which, which coordinates each
//! joint keeps) does not change with the pose: only the joint axes, the offsets between
//! bodies and nodes, and the element rotations do. [`AssemblyPlan::new`] resolves the
//! master/slave transformation `u_full = T q` *structurally* once (from the joints' laws in
//! [`super::joints`], as [`super::constraints::reduce`] does, but keeping every coefficient
//! that can be non-zero at some pose), records how each row of `T` is a linear combination of
//! its master's rows, and
//! precomputes the scatter maps of every element into the upper-triangle CSR pattern of the
//! reduced K and M. [`AssemblyPlan::assemble_into`] then refills the values for a frame of the
//! same topology (any pose, any section sizes) without allocating.

use std::sync::{Arc, Mutex};

use super::beam::{local_frame, to_global, Mat12};
use super::frame::{Entity, Frame};
use super::joints::{coordinate_springs, describe, elimination_order, Coef, Law, Src as LawSrc};
use super::timoshenko::BeamTheory;
use super::FeError;
use crate::linalg::{SymSparse, TripletMode};

/// Where a term of a row of `T` comes from.
#[derive(Clone, Copy, Debug)]
enum Src {
    /// Another (already computed) row of `T`, entries mapped by `map[start..]`.
    Row { row: usize, map: usize },
    /// A new coordinate with unit coefficient, at position `pos` of the destination row.
    Coord { pos: usize },
}

/// `T[dst] += coef[slot] * src`.
#[derive(Clone, Copy, Debug)]
struct Op {
    dst: usize,
    slot: usize,
    src: Src,
}

#[derive(Clone, Debug)]
struct ElementPlan {
    /// Reduced coordinates touched, sorted.
    nc: usize,
    /// `(local row, local column, index into T values)`.
    te: Vec<(u8, u16, u32)>,
    /// Upper-triangle positions `(p <= q)` into the CSR values, row-major over p.
    map: Vec<u32>,
    /// When `T_e` selects (each reduced column from exactly one local row, each local row
    /// feeding at most one column: the element's nodes are free or simply renumbered),
    /// `(local row, index into T values)` of each column: the congruence is then a scaled,
    /// permuted copy of the upper triangle instead of two products.
    sel: Option<Vec<(u8, u32)>>,
}

/// Per-design assembly plan; see the module documentation: the structure (shared by every
/// frame of the topology) and the design's local element matrices.
#[derive(Clone, Debug)]
pub struct AssemblyPlan {
    st: Arc<Structure>,
    /// Pose-independent local element matrices (lengths do not change with the pose).
    locals: Vec<Option<Local>>,
}

/// The part of the plan that depends on the topology alone ([`Topology`]).
#[derive(Debug)]
struct Structure {
    nodes: usize,
    bodies: usize,
    beams: usize,
    joints: usize,
    n: usize,
    t_ptr: Vec<usize>,
    /// Column (reduced coordinate) of every entry of `T`.
    t_col: Vec<usize>,
    ops: Vec<Op>,
    op_map: Vec<u32>,
    /// Each joint's law (its kind; checked against the frame at every pose).
    laws: Vec<Law>,
    coef_base: Vec<usize>,
    ncoef: usize,
    beam_plans: Vec<ElementPlan>,
    body_plans: Vec<ElementPlan>,
    /// Grounded springs (K only).
    spring_plans: Vec<ElementPlan>,
    springs: usize,
    /// The compliant joints' springs on their new coordinates: `(joint, K diagonal position
    /// of each spring in [`coordinate_springs`] order)`.
    joint_springs: Vec<(usize, Vec<u32>)>,
    /// Zero-valued K and M with the pattern (upper triangle CSR).
    k0: SymSparse,
    m0: SymSparse,
    max_nc: usize,
}

/// Everything [`Structure`] is built from: entity counts, beam ends, and each joint's
/// entities and law (its kind and fixed DOFs, not its axis or any position). Two frames with
/// equal topologies share one structure.
#[derive(Clone, Debug, PartialEq, Eq)]
struct Topology(Vec<usize>);

impl Topology {
    fn of(frame: &Frame) -> Result<Topology, FeError> {
        let mut v = vec![
            frame.nodes.len(),
            frame.bodies.len(),
            frame.beams.len(),
            frame.joints.len(),
        ];
        for b in &frame.beams {
            v.extend([b.n1, b.n2]);
        }
        for j in &frame.joints {
            let master = j.master().map_or(usize::MAX, |m| frame.entity_index(m));
            let law = describe(Some(j), frame, None)?;
            v.extend([usize::from(law.key), frame.entity_index(j.slave()), master]);
        }
        Ok(Topology(v))
    }
}

/// Structures by topology: every design of a mechanism at one mesh has the same one, so an
/// optimisation resolves it once (it was most of the per-design setup). A function of the
/// topology alone, so a cached one gives the same bits.
fn shared_structure(frame: &Frame) -> Result<Arc<Structure>, FeError> {
    static CACHE: Mutex<Vec<(Topology, Arc<Structure>)>> = Mutex::new(Vec::new());
    /// Topologies kept (one per mesh in practice).
    const KEEP: usize = 8;
    let key = Topology::of(frame)?;
    if let Some((_, s)) = CACHE
        .lock()
        .unwrap_or_else(|e| e.into_inner())
        .iter()
        .find(|(k, _)| *k == key)
    {
        return Ok(s.clone());
    }
    let s = Arc::new(Structure::new(frame)?);
    let mut c = CACHE.lock().unwrap_or_else(|e| e.into_inner());
    // another thread may have resolved the same topology meanwhile: keep one
    if let Some((_, t)) = c.iter().find(|(k, _)| *k == key) {
        return Ok(t.clone());
    }
    if c.len() >= KEEP {
        c.remove(0);
    }
    c.push((key, s.clone()));
    Ok(s)
}

mod lanes;

/// Reusable buffers of [`AssemblyPlan::assemble_into`].
#[derive(Clone, Debug, Default)]
pub struct PlanWorkspace {
    t: Vec<f64>,
    coef: Vec<f64>,
    te: Vec<f64>,
    at: Vec<f64>,
    out: Vec<f64>,
    /// Of [`AssemblyPlan::assemble_remapped_lanes`] (made on first use).
    lanes: lanes::LaneAssembly,
}

impl PlanWorkspace {
    /// Sized for `st` (a thread's spare workspace may come from another structure).
    fn ensure(&mut self, st: &Structure) {
        if self.t.len() != st.t_col.len()
            || self.coef.len() != st.ncoef
            || self.out.len() != st.max_nc * st.max_nc
        {
            self.t = vec![0.0; st.t_col.len()];
            self.coef = vec![0.0; st.ncoef];
            self.te = vec![0.0; 12 * st.max_nc];
            self.at = vec![0.0; 12 * st.max_nc];
            self.out = vec![0.0; st.max_nc * st.max_nc];
        }
    }
}

/// Element scatter maps of one plan composed with target positions
/// ([`AssemblyPlan::remap`]).
#[derive(Clone, Debug)]
pub struct Remap {
    st: Arc<Structure>,
    /// Per beam: K positions, then M positions (upper triangle, row-major, as the plan's maps).
    beams: Vec<Vec<u32>>,
    bodies: Vec<Vec<u32>>,
    /// Per spring: K positions.
    springs: Vec<Vec<u32>>,
    /// Per compliant joint with springs: K positions of its springs.
    joint_springs: Vec<Vec<u32>>,
    klen: usize,
    mlen: usize,
}

/// Local element matrices of a beam at the plan's frame: the length, the section, material
/// and beam theory they were computed for, and `(k, m)`.
type Local = (f64, LocalKey, Mat12, Mat12);

/// What a beam's local matrices depend on besides its length.
type LocalKey = ([f64; 5], BeamTheory);

fn local_key(bm: &super::frame::Beam) -> LocalKey {
    (
        [
            bm.section.w,
            bm.section.h,
            bm.material.rho,
            bm.material.e,
            bm.material.g,
        ],
        bm.theory,
    )
}

/// Structural resolution state.
struct Builder {
    /// Pattern of every full row (entity * 6 + dof).
    pat: Vec<Vec<usize>>,
    /// Pending terms of every row: (slot, source row or new coordinate).
    terms: Vec<Vec<(usize, Result<usize, usize>)>>,
    order: Vec<usize>,
}

impl Builder {
    /// Define row `dst` as `sum coef[slot] * src`.
    fn define(&mut self, dst: usize, terms: Vec<(usize, Result<usize, usize>)>) {
        let mut p: Vec<usize> = Vec::new();
        for &(_, s) in &terms {
            match s {
                Ok(r) => p.extend_from_slice(&self.pat[r]),
                Err(c) => p.push(c),
            }
        }
        p.sort_unstable();
        p.dedup();
        self.pat[dst] = p;
        self.terms[dst] = terms;
        self.order.push(dst);
    }
}

fn element_plan(
    rows: Vec<usize>,
    t_ptr: &[usize],
    t_col: &[usize],
    pattern: &mut Vec<(usize, usize, f64)>,
) -> (ElementPlan, Vec<usize>) {
    let mut cols: Vec<usize> = rows
        .iter()
        .flat_map(|&r| t_col[t_ptr[r]..t_ptr[r + 1]].iter().copied())
        .collect();
    cols.sort_unstable();
    cols.dedup();
    let _ = &rows;
    let mut te = Vec::new();
    for (i, &r) in rows.iter().enumerate() {
        for t in t_ptr[r]..t_ptr[r + 1] {
            let j = cols.binary_search(&t_col[t]).unwrap();
            te.push((i as u8, j as u16, t as u32));
        }
    }
    for p in 0..cols.len() {
        for q in p..cols.len() {
            pattern.push((cols[p], cols[q], 0.0));
        }
    }
    let mut sel = vec![None; cols.len()];
    let mut rows_seen = vec![false; rows.len()];
    let mut selects = te.len() == cols.len();
    for &(i, j, t) in &te {
        let (i, j) = (i as usize, j as usize);
        selects &= sel[j].is_none() && !rows_seen[i];
        sel[j] = Some((i as u8, t));
        rows_seen[i] = true;
    }
    let sel = selects.then(|| sel.into_iter().map(|e| e.expect("every column")).collect());
    (
        ElementPlan {
            nc: cols.len(),
            te,
            map: Vec::new(),
            sel,
        },
        cols,
    )
}

impl Structure {
    /// Resolve the structure of a frame (any pose of the topology).
    fn new(frame: &Frame) -> Result<Structure, FeError> {
        let ne = frame.entities();
        let (def, elimination) = elimination_order(frame)?;
        let mut laws = Vec::with_capacity(frame.joints.len());
        let mut coef_base = Vec::with_capacity(frame.joints.len());
        // slot 0 holds the constant 1
        let mut ncoef = 1;
        for j in frame.joints.iter() {
            let law = describe(Some(j), frame, None)?;
            coef_base.push(ncoef);
            ncoef += law.ncoef;
            laws.push(law);
        }
        let mut b = Builder {
            pat: vec![Vec::new(); 6 * ne],
            terms: vec![Vec::new(); 6 * ne],
            order: Vec::with_capacity(6 * ne),
        };
        let mut n = 0;
        // (joint, reduced coordinate of each spring)
        let mut spring_coords: Vec<(usize, Vec<usize>)> = Vec::new();
        for e in elimination {
            let ji = def[e];
            let law = match ji {
                Some(j) => laws[j],
                None => describe(None, frame, None)?,
            };
            let base = ji.map_or(0, |j| coef_base[j]);
            let master = ji
                .and_then(|j| frame.joints[j].master())
                .map(|m| frame.entity_index(m));
            for k in 0..6 {
                let terms = law.rows[k]
                    .iter()
                    .map(|t| {
                        let slot = match t.coef {
                            Coef::One => 0,
                            Coef::Slot(i) => base + i,
                        };
                        let src = match t.src {
                            LawSrc::Master(d) => Ok(6 * master.expect("a joint with a master") + d),
                            LawSrc::Coord(i) => Err(n + i),
                        };
                        (slot, src)
                    })
                    .collect();
                b.define(6 * e + k, terms);
            }
            if let Some(j) = ji {
                let c: Vec<usize> = coordinate_springs(&frame.joints[j])
                    .map(|(i, _)| n + i)
                    .collect();
                if !c.is_empty() {
                    spring_coords.push((j, c));
                }
            }
            n += law.ncoords();
        }
        let mut t_ptr = vec![0usize; 6 * ne + 1];
        for r in 0..6 * ne {
            t_ptr[r + 1] = t_ptr[r] + b.pat[r].len();
        }
        let t_col: Vec<usize> = b.pat.iter().flatten().copied().collect();
        let mut ops = Vec::new();
        let mut op_map = Vec::new();
        for &dst in &b.order {
            let dp = &b.pat[dst];
            for &(slot, s) in &b.terms[dst] {
                let src = match s {
                    Ok(row) => {
                        let map = op_map.len();
                        for c in &b.pat[row] {
                            op_map.push(dp.binary_search(c).unwrap() as u32);
                        }
                        Src::Row { row, map }
                    }
                    Err(c) => Src::Coord {
                        pos: dp.binary_search(&c).unwrap(),
                    },
                };
                ops.push(Op { dst, slot, src });
            }
        }
        let mut pattern = Vec::new();
        let mut kpat = Vec::new();
        let mut beam_cols = Vec::new();
        let mut beam_plans = Vec::new();
        for bm in &frame.beams {
            let rows: Vec<usize> = (0..6)
                .map(|d| 6 * bm.n1 + d)
                .chain((0..6).map(|d| 6 * bm.n2 + d))
                .collect();
            let (p, cols) = element_plan(rows, &t_ptr, &t_col, &mut pattern);
            beam_plans.push(p);
            beam_cols.push(cols);
        }
        kpat.extend_from_slice(&pattern);
        let mut spring_cols = Vec::new();
        let mut spring_plans = Vec::new();
        for (i, sp) in frame.springs.iter().enumerate() {
            sp.check(i)?;
            let e = frame.entity_index(sp.entity);
            let rows: Vec<usize> = (0..6).map(|d| 6 * e + d).collect();
            let (p, cols) = element_plan(rows, &t_ptr, &t_col, &mut kpat);
            spring_plans.push(p);
            spring_cols.push(cols);
        }
        for (_, cs) in &spring_coords {
            kpat.extend(cs.iter().map(|&c| (c, c, 0.0)));
        }
        let mut body_cols = Vec::new();
        let mut body_plans = Vec::new();
        for j in 0..frame.bodies.len() {
            let e = frame.entity_index(Entity::Body(j));
            let rows: Vec<usize> = (0..6).map(|d| 6 * e + d).collect();
            let (p, cols) = element_plan(rows, &t_ptr, &t_col, &mut pattern);
            body_plans.push(p);
            body_cols.push(cols);
        }
        let bad = |_| FeError::BadJoint("reduced pattern".into());
        let k0 = SymSparse::from_triplets(n, &kpat, TripletMode::OneTriangle).map_err(bad)?;
        let m0 = SymSparse::from_triplets(n, &pattern, TripletMode::OneTriangle).map_err(bad)?;
        let fill = |p: &mut ElementPlan, cols: &[usize], a: &SymSparse| {
            for i in 0..cols.len() {
                for j in i..cols.len() {
                    p.map
                        .push(a.find(cols[i], cols[j]).expect("in pattern") as u32);
                }
            }
        };
        for (p, c) in beam_plans.iter_mut().zip(&beam_cols) {
            fill(p, c, &k0);
        }
        let mut mbeam = beam_plans.clone();
        for (p, c) in mbeam.iter_mut().zip(&beam_cols) {
            p.map.clear();
            fill(p, c, &m0);
        }
        for (p, c) in body_plans.iter_mut().zip(&body_cols) {
            fill(p, c, &m0);
        }
        for (p, c) in spring_plans.iter_mut().zip(&spring_cols) {
            fill(p, c, &k0);
        }
        let joint_springs = spring_coords
            .into_iter()
            .map(|(j, cs)| {
                let pos = cs
                    .iter()
                    .map(|&c| k0.find(c, c).expect("in pattern") as u32)
                    .collect();
                (j, pos)
            })
            .collect();
        // K maps first, M maps second, stored side by side.
        for (p, m) in beam_plans.iter_mut().zip(mbeam) {
            p.map.extend_from_slice(&m.map);
        }
        let max_nc = beam_plans
            .iter()
            .chain(&body_plans)
            .chain(&spring_plans)
            .map(|p| p.nc)
            .max()
            .unwrap_or(0);
        Ok(Structure {
            nodes: frame.nodes.len(),
            bodies: frame.bodies.len(),
            beams: frame.beams.len(),
            joints: frame.joints.len(),
            n,
            t_ptr,
            t_col,
            ops,
            op_map,
            laws,
            coef_base,
            ncoef,
            beam_plans,
            body_plans,
            springs: frame.springs.len(),
            spring_plans,
            joint_springs,
            k0,
            m0,
            max_nc,
        })
    }
}

impl AssemblyPlan {
    /// The plan of a frame (any pose of the topology): the structure, shared with every frame
    /// of the same [`Topology`], and this frame's local element matrices.
    pub fn new(frame: &Frame) -> Result<AssemblyPlan, FeError> {
        let st = shared_structure(frame)?;
        // the structure does not depend on the axes (see `Topology`): they are checked here,
        // for every frame whether its structure was resolved now or cached
        let mut scratch = vec![0.0; st.ncoef];
        joint_coefficients(&st, frame, &mut scratch)?;
        let locals = frame
            .beams
            .iter()
            .map(|bm| {
                let (_, l) = local_frame(&frame.nodes[bm.n1], &frame.nodes[bm.n2], &bm.width_dir)?;
                bm.check(0).ok()?;
                let (k, m) = bm.local_matrices(l);
                Some((l, local_key(bm), k, m))
            })
            .collect();
        Ok(AssemblyPlan { st, locals })
    }

    /// Number of reduced coordinates.
    pub fn n(&self) -> usize {
        self.st.n
    }

    /// `frame` has the plan's entity and joint counts.
    fn fits(&self, frame: &Frame) -> bool {
        frame.nodes.len() == self.st.nodes
            && frame.bodies.len() == self.st.bodies
            && frame.beams.len() == self.st.beams
            && frame.joints.len() == self.st.joints
            && frame.springs.len() == self.st.springs
    }

    /// Zero-valued K and M with the plan's pattern (upper-triangle CSR).
    pub fn pattern(&self) -> (SymSparse, SymSparse) {
        (self.st.k0.clone(), self.st.m0.clone())
    }

    /// Fill the values of `k` and `m` (from [`AssemblyPlan::pattern`]) for `frame`, which must
    /// have the plan's topology (same entities, beams and joint kinds). No allocation once the
    /// workspace is warm.
    pub fn assemble_into(
        &self,
        frame: &Frame,
        ws: &mut PlanWorkspace,
        k: &mut SymSparse,
        m: &mut SymSparse,
    ) -> Result<(), FeError> {
        if !self.fits(frame) || !k.same_pattern(&self.st.k0) || !m.same_pattern(&self.st.m0) {
            return Err(FeError::BadJoint(
                "frame or matrices do not match the assembly plan".into(),
            ));
        }
        self.assemble_values(frame, ws, k.values_mut(), m.values_mut(), None)
    }

    /// The element scatter maps composed with target positions: entry `q` of the CSR pattern
    /// of K ([`AssemblyPlan::pattern`]) goes to `kout[kpos[q]]`, of M to `mout[mpos[q]]`, in
    /// target arrays of `klen` and `mlen` entries (e.g. a solver's envelope, ordered its
    /// way); `kpos` and `mpos` must be injective. Made once per design;
    /// [`AssemblyPlan::assemble_remapped`] then writes through it.
    pub fn remap(
        &self,
        kpos: &[usize],
        mpos: &[usize],
        klen: usize,
        mlen: usize,
    ) -> Result<Remap, FeError> {
        let ok = |pos: &[usize], len: usize, pat: &SymSparse| {
            pos.len() == pat.nnz() && pos.iter().all(|&p| p < len) && len <= u32::MAX as usize
        };
        if !ok(kpos, klen, &self.st.k0) || !ok(mpos, mlen, &self.st.m0) {
            return Err(FeError::BadJoint(
                "target positions do not match the assembly plan".into(),
            ));
        }
        let compose = |map: &[u32], pos: &[usize]| -> Vec<u32> {
            map.iter().map(|&q| pos[q as usize] as u32).collect()
        };
        let beams = self
            .st
            .beam_plans
            .iter()
            .map(|p| {
                let nm = p.map.len() / 2;
                let mut v = compose(&p.map[..nm], kpos);
                v.extend(compose(&p.map[nm..], mpos));
                v
            })
            .collect();
        let bodies = self
            .st
            .body_plans
            .iter()
            .map(|p| compose(&p.map, mpos))
            .collect();
        let springs = self
            .st
            .spring_plans
            .iter()
            .map(|p| compose(&p.map, kpos))
            .collect();
        let joint_springs = self
            .st
            .joint_springs
            .iter()
            .map(|(_, pos)| compose(pos, kpos))
            .collect();
        Ok(Remap {
            st: self.st.clone(),
            beams,
            bodies,
            springs,
            joint_springs,
            klen,
            mlen,
        })
    }

    /// [`AssemblyPlan::assemble_into`] straight into other storage through a [`Remap`] of
    /// this plan: `kout` and `mout` are zeroed and every element adds its entries there.
    pub fn assemble_remapped(
        &self,
        frame: &Frame,
        ws: &mut PlanWorkspace,
        kout: &mut [f64],
        mout: &mut [f64],
        remap: &Remap,
    ) -> Result<(), FeError> {
        if !self.fits(frame)
            || !Arc::ptr_eq(&remap.st, &self.st)
            || kout.len() != remap.klen
            || mout.len() != remap.mlen
        {
            return Err(FeError::BadJoint(
                "frame or target storage do not match the assembly plan".into(),
            ));
        }
        self.assemble_values(frame, ws, kout, mout, Some(remap))
    }

    fn assemble_values(
        &self,
        frame: &Frame,
        ws: &mut PlanWorkspace,
        kv: &mut [f64],
        mv: &mut [f64],
        remap: Option<&Remap>,
    ) -> Result<(), FeError> {
        ws.ensure(&self.st);
        self.fill_t(frame, ws)?;
        let t = &ws.t;
        kv.iter_mut().for_each(|v| *v = 0.0);
        mv.iter_mut().for_each(|v| *v = 0.0);
        for (i, (bm, p)) in frame.beams.iter().zip(&self.st.beam_plans).enumerate() {
            let (p1, p2) = (frame.nodes[bm.n1], frame.nodes[bm.n2]);
            let (re, l) = local_frame(&p1, &p2, &bm.width_dir).ok_or(FeError::DegenerateBeam(i))?;
            bm.check(i)?;
            // The plan's local matrices when the length and section match (the same at every
            // pose, so the result does not depend on which poses were solved before).
            let fresh;
            let (kl, ml) = match &self.locals[i] {
                Some((l0, key, kl, ml))
                    if (l - l0).abs() <= 1e-12 * l0 && *key == local_key(bm) =>
                {
                    (kl, ml)
                }
                _ => {
                    fresh = bm.local_matrices(l);
                    (&fresh.0, &fresh.1)
                }
            };
            let ke = to_global(kl, &re);
            let me = to_global(ml, &re);
            let map = remap.map_or(&p.map[..], |r| &r.beams[i]);
            let nm = map.len() / 2;
            congruence(
                p,
                ke.as_slice(),
                12,
                &self.st.t_ptr,
                t,
                &mut ws.te,
                &mut ws.at,
                &mut ws.out,
            );
            scatter_upper(p.nc, &ws.out, &map[..nm], kv);
            congruence(
                p,
                me.as_slice(),
                12,
                &self.st.t_ptr,
                t,
                &mut ws.te,
                &mut ws.at,
                &mut ws.out,
            );
            scatter_upper(p.nc, &ws.out, &map[nm..], mv);
        }
        for (j, (body, p)) in frame.bodies.iter().zip(&self.st.body_plans).enumerate() {
            let mb = body.mass_matrix();
            let map = remap.map_or(&p.map[..], |r| &r.bodies[j]);
            congruence(
                p,
                mb.as_slice(),
                6,
                &self.st.t_ptr,
                t,
                &mut ws.te,
                &mut ws.at,
                &mut ws.out,
            );
            scatter_upper(p.nc, &ws.out, map, mv);
        }
        for (j, (sp, p)) in frame.springs.iter().zip(&self.st.spring_plans).enumerate() {
            let map = remap.map_or(&p.map[..], |r| &r.springs[j]);
            congruence(
                p,
                sp.k.as_slice(),
                6,
                &self.st.t_ptr,
                t,
                &mut ws.te,
                &mut ws.at,
                &mut ws.out,
            );
            scatter_upper(p.nc, &ws.out, map, kv);
        }
        for (s, (j, pos)) in self.st.joint_springs.iter().enumerate() {
            let pos = remap.map_or(&pos[..], |r| &r.joint_springs[s]);
            for ((_, k), &q) in coordinate_springs(&frame.joints[*j]).zip(pos) {
                kv[q as usize] += k;
            }
        }
        Ok(())
    }

    /// Row `row` (`entity * 6 + dof`, [`Frame::entity_index`]) of `T` at the frame last
    /// assembled with `ws`, as `(reduced coordinate, coefficient)`: how that full DOF moves
    /// with the reduced coordinates (for loads on an entity and the response at a point).
    pub fn t_row<'a>(
        &'a self,
        ws: &'a PlanWorkspace,
        row: usize,
    ) -> impl Iterator<Item = (usize, f64)> + 'a {
        let (a, b) = (self.st.t_ptr[row], self.st.t_ptr[row + 1]);
        self.st.t_col[a..b]
            .iter()
            .copied()
            .zip(ws.t[a..b].iter().copied())
    }

    /// The reduced load `T' M_full a` of a uniform acceleration field `accel` [m/s^2] (every
    /// node and body translating by it, no rotation) at the frame last assembled with `ws`,
    /// into `out` (`n` entries): a body's weight when `accel = g`. With consistent element
    /// masses this is the exact consistent load of a distributed load `rho A accel` on every
    /// beam (the shape functions reproduce a rigid translation), the paper's g term of Eq. 5.
    /// Allocates nothing.
    pub fn consistent_load(
        &self,
        frame: &Frame,
        ws: &PlanWorkspace,
        accel: [f64; 3],
        out: &mut [f64],
    ) -> Result<(), FeError> {
        if !self.fits(frame) || out.len() != self.st.n || ws.t.len() != self.st.t_col.len() {
            return Err(FeError::BadJoint(
                "frame or load vector do not match the assembly plan".into(),
            ));
        }
        out.iter_mut().for_each(|v| *v = 0.0);
        let mut add = |entity: usize, f: &[f64]| {
            for (d, &fd) in f.iter().enumerate() {
                if fd != 0.0 {
                    for (c, t) in self.t_row(ws, entity * 6 + d) {
                        out[c] += t * fd;
                    }
                }
            }
        };
        let mut a12 = [0.0; 12];
        a12[..3].copy_from_slice(&accel);
        a12[6..9].copy_from_slice(&accel);
        for (i, bm) in frame.beams.iter().enumerate() {
            let (p1, p2) = (frame.nodes[bm.n1], frame.nodes[bm.n2]);
            let (re, l) = local_frame(&p1, &p2, &bm.width_dir).ok_or(FeError::DegenerateBeam(i))?;
            bm.check(i)?;
            let me = match &self.locals[i] {
                Some((l0, key, _, ml)) if (l - l0).abs() <= 1e-12 * l0 && *key == local_key(bm) => {
                    to_global(ml, &re)
                }
                _ => to_global(&bm.local_matrices(l).1, &re),
            };
            let mut f = [0.0; 12];
            for (r, fr) in f.iter_mut().enumerate() {
                *fr = (0..12).map(|c| me[(r, c)] * a12[c]).sum();
            }
            add(bm.n1, &f[..6]);
            add(bm.n2, &f[6..]);
        }
        for (j, body) in frame.bodies.iter().enumerate() {
            // the reference point is the centre of mass: no moment
            let f = accel.map(|a| body.mass * a);
            add(frame.entity_index(super::frame::Entity::Body(j)), &f);
        }
        Ok(())
    }

    /// The values of `T` at `frame` into `ws.t` (rows by `t_ptr`, columns `t_col`), from
    /// the joints' coefficient blocks, rows in elimination order (masters first).
    fn fill_t(&self, frame: &Frame, ws: &mut PlanWorkspace) -> Result<(), FeError> {
        joint_coefficients(&self.st, frame, &mut ws.coef)?;
        let t = &mut ws.t;
        t.iter_mut().for_each(|v| *v = 0.0);
        for op in &self.st.ops {
            let c = ws.coef[op.slot];
            let d0 = self.st.t_ptr[op.dst];
            match op.src {
                Src::Coord { pos } => t[d0 + pos] += c,
                Src::Row { row, map } => {
                    let (s0, s1) = (self.st.t_ptr[row], self.st.t_ptr[row + 1]);
                    for (i, s) in (s0..s1).enumerate() {
                        let v = t[s];
                        t[d0 + self.st.op_map[map + i] as usize] += c * v;
                    }
                }
            }
        }
        Ok(())
    }

    /// `T` at `frame` as sparse rows, `rows[entity * 6 + dof]` (for the constraint tests).
    #[cfg(test)]
    pub(crate) fn t_rows(&self, frame: &Frame) -> Result<Vec<Vec<(usize, f64)>>, FeError> {
        let mut ws = PlanWorkspace {
            t: vec![0.0; self.st.t_col.len()],
            coef: vec![0.0; self.st.ncoef],
            ..Default::default()
        };
        self.fill_t(frame, &mut ws)?;
        Ok((0..self.st.t_ptr.len() - 1)
            .map(|r| {
                (self.st.t_ptr[r]..self.st.t_ptr[r + 1])
                    .map(|q| (self.st.t_col[q], ws.t[q]))
                    .collect()
            })
            .collect())
    }
}

/// Every joint's coefficient block at `frame` into `coef` (slot 0 the constant 1), checking
/// that each joint has the structure's law.
fn joint_coefficients(st: &Structure, frame: &Frame, coef: &mut [f64]) -> Result<(), FeError> {
    coef[0] = 1.0;
    for (ji, j) in frame.joints.iter().enumerate() {
        let b = st.coef_base[ji];
        let law = describe(Some(j), frame, Some(&mut coef[b..]))?;
        if law.key != st.laws[ji].key {
            return Err(FeError::BadJoint(format!(
                "joint {ji} differs in kind from the assembly plan"
            )));
        }
    }
    Ok(())
}

/// `out = T_e' A T_e` (dense `nc x nc`, upper triangle valid) for a symmetric `na x na`
/// column-major `a`, with T_e's rows gathered from the global T values.
#[allow(clippy::too_many_arguments)]
#[inline]
fn congruence(
    p: &ElementPlan,
    a: &[f64],
    na: usize,
    _t_ptr: &[usize],
    t: &[f64],
    te: &mut [f64],
    at: &mut [f64],
    out: &mut [f64],
) {
    let nc = p.nc;
    let _ = te;
    if let Some(sel) = &p.sel {
        // out_pq = t_p t_q A[i_q, i_p] (= A[i_p, i_q]: `a` is symmetric, column-major)
        let out = &mut out[..nc * nc];
        for (pp, &(ip, tp)) in sel.iter().enumerate() {
            let vp = t[tp as usize];
            let col = &a[ip as usize * na..(ip as usize + 1) * na];
            let row = &mut out[pp * nc..(pp + 1) * nc];
            for (o, &(iq, tq)) in row[pp..].iter_mut().zip(&sel[pp..]) {
                *o = vp * t[tq as usize] * col[iq as usize];
            }
        }
        return;
    }
    // AT = A T_e (row-major na x nc), through T_e's non-zero entries.
    let at = &mut at[..na * nc];
    at.iter_mut().for_each(|v| *v = 0.0);
    for &(kk, j, ti) in &p.te {
        let v = t[ti as usize];
        if v == 0.0 {
            continue;
        }
        let (kk, j) = (kk as usize, j as usize);
        // Column kk of A (= row kk, symmetric).
        let col = &a[kk * na..(kk + 1) * na];
        for i in 0..na {
            at[i * nc + j] += col[i] * v;
        }
    }
    // out = T_e' AT, rows p of out from rows i of T_e.
    let out = &mut out[..nc * nc];
    out.iter_mut().for_each(|v| *v = 0.0);
    for &(i, pp, ti) in &p.te {
        let v = t[ti as usize];
        if v == 0.0 {
            continue;
        }
        let (i, pp) = (i as usize, pp as usize);
        let src = &at[i * nc + pp..(i + 1) * nc];
        let dst = &mut out[pp * nc + pp..(pp + 1) * nc];
        for (d, s) in dst.iter_mut().zip(src) {
            *d += v * s;
        }
    }
}

/// Add the upper triangle of `out` (`nc x nc`, row-major) at `vals[map[..]]`.
#[inline]
fn scatter_upper(nc: usize, out: &[f64], map: &[u32], vals: &mut [f64]) {
    let mut rest = map;
    for p in 0..nc {
        let row = &out[p * nc + p..(p + 1) * nc];
        let (m, r) = rest.split_at(row.len());
        for (&v, &i) in row.iter().zip(m) {
            vals[i as usize] += v;
        }
        rest = r;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fe::{assemble, Joint};
    use crate::kinematics::Pose;
    use crate::mechanism::{build, Design};
    use nalgebra::Vector3;

    /// One workspace serves plans of different structures in turn (a thread's spare buffers
    /// move between designs): a bearing and a node with three fixed DOF give T the same
    /// number of entries but different coefficient counts and element widths.
    #[test]
    fn workspace_moves_between_structures() {
        use crate::fe::section::{Material, Rect};
        let frame = |j: Joint| {
            let mut f = Frame::default();
            let g = f.group("g");
            let a = f.add_node(Vector3::zeros(), g);
            let b = f.add_node(Vector3::new(0.4, 0.0, 0.0), g);
            f.add_beam(
                a,
                b,
                Rect::new(0.02, 0.03),
                Material::default(),
                Vector3::y(),
            );
            f.joints.push(j);
            f
        };
        let f1 = frame(Joint::Bearing {
            node: 0,
            axis: Vector3::z(),
        });
        let f2 = frame(Joint::Restrain {
            node: 0,
            dofs: [true, true, true, false, false, false],
        });
        let (p1, p2) = (
            AssemblyPlan::new(&f1).unwrap(),
            AssemblyPlan::new(&f2).unwrap(),
        );
        let mut ws = PlanWorkspace::default();
        let (mut k1, mut m1) = p1.pattern();
        p1.assemble_into(&f1, &mut ws, &mut k1, &mut m1).unwrap();
        let (mut k2, mut m2) = p2.pattern();
        p2.assemble_into(&f2, &mut ws, &mut k2, &mut m2).unwrap();
        let (mut k3, mut m3) = p2.pattern();
        p2.assemble_into(&f2, &mut PlanWorkspace::default(), &mut k3, &mut m3)
            .unwrap();
        assert_eq!((k2.values(), m2.values()), (k3.values(), m3.values()));
    }

    /// The structure cache: a design of other dimensions and sections shares the first
    /// one's structure and assembles the same bits as a plan resolved from scratch; another
    /// mesh (another topology) gets its own.
    #[test]
    fn shared_structure_gives_the_bits_of_a_fresh_one() {
        let d1 = Design::default();
        let mut d2 = Design::default();
        d2.r1 *= 1.1;
        d2.l_ab *= 0.9;
        d2.a_arm.w *= 1.3;
        let f1 = build(&d1, Pose::HOME, 1).unwrap().frame;
        let f2 = build(&d2, Pose::new(0.1, 0.2), 1).unwrap().frame;
        let p1 = AssemblyPlan::new(&f1).unwrap();
        let p2 = AssemblyPlan::new(&f2).unwrap();
        assert!(Arc::ptr_eq(&p1.st, &p2.st));
        let fresh = AssemblyPlan {
            st: Arc::new(Structure::new(&f2).unwrap()),
            locals: p2.locals.clone(),
        };
        let mut ws = PlanWorkspace::default();
        let (mut k, mut m) = p2.pattern();
        let (mut k2, mut m2) = fresh.pattern();
        p2.assemble_into(&f2, &mut ws, &mut k, &mut m).unwrap();
        fresh.assemble_into(&f2, &mut ws, &mut k2, &mut m2).unwrap();
        let bits = |a: &SymSparse| a.values().iter().map(|v| v.to_bits()).collect::<Vec<_>>();
        assert_eq!((k.row_ptr(), k.col_idx()), (k2.row_ptr(), k2.col_idx()));
        assert_eq!((bits(&k), bits(&m)), (bits(&k2), bits(&m2)));
        assert!(k.values().iter().any(|&v| v != 0.0));
        let p3 = AssemblyPlan::new(&build(&d1, Pose::HOME, 2).unwrap().frame).unwrap();
        assert!(!Arc::ptr_eq(&p1.st, &p3.st) && p3.n() > p1.n());
        // a frame of the cached topology with a degenerate axis is refused all the same
        let mut bad = f1.clone();
        let j = bad
            .joints
            .iter_mut()
            .find(|j| matches!(j, Joint::Bearing { .. } | Joint::RevoluteNodes { .. }))
            .expect("the mechanism has an axis joint");
        match j {
            Joint::Bearing { axis, .. } | Joint::RevoluteNodes { axis, .. } => *axis *= 0.0,
            _ => unreachable!(),
        }
        assert!(matches!(AssemblyPlan::new(&bad), Err(FeError::BadJoint(_))));
    }

    /// The plan reproduces the triplet assembly (same coordinate numbering) at several poses
    /// and meshes, from one plan per mesh.
    #[test]
    fn remapped_assembly_is_the_csr_values_moved() {
        let d = Design::default();
        let plan = AssemblyPlan::new(&build(&d, Pose::HOME, 1).unwrap().frame).unwrap();
        let (mut k, mut m) = plan.pattern();
        let mut ws = PlanWorkspace::default();
        let f = build(&d, Pose::new(0.2, -0.3), 1).unwrap().frame;
        plan.assemble_into(&f, &mut ws, &mut k, &mut m).unwrap();
        // a reversal with gaps: every entry to its own slot of a larger array
        let (nk, nm) = (k.nnz(), m.nnz());
        let kpos: Vec<usize> = (0..nk).map(|q| 2 * (nk - 1 - q) + 1).collect();
        let mpos: Vec<usize> = (0..nm).map(|q| 3 * q).collect();
        let (mut ko, mut mo) = (vec![7.0; 2 * nk], vec![7.0; 3 * nm]);
        let remap = plan.remap(&kpos, &mpos, 2 * nk, 3 * nm).unwrap();
        plan.assemble_remapped(&f, &mut ws, &mut ko, &mut mo, &remap)
            .unwrap();
        for q in 0..nk {
            assert_eq!(ko[kpos[q]], k.values()[q]);
            assert_eq!(ko[2 * (nk - 1 - q)], 0.0);
        }
        for q in 0..nm {
            assert_eq!(mo[mpos[q]], m.values()[q]);
        }
        // a map that does not fit the target is refused, and so is a target of another size
        assert!(plan.remap(&kpos, &mpos, nk, 3 * nm).is_err());
        assert!(plan
            .assemble_remapped(&f, &mut ws, &mut ko[..nk], &mut mo, &remap)
            .is_err());
    }

    /// Both beam theories; a plan made for Euler-Bernoulli beams also assembles a frame of
    /// Timoshenko beams right (its cached local matrices are keyed by the theory too).
    #[test]
    fn plan_matches_triplet_assembly() {
        use crate::mechanism::ModelSpec;
        let d = Design::default();
        for (plan_spec, spec) in [
            (ModelSpec::from(1), ModelSpec::from(1)),
            (ModelSpec::from(2), ModelSpec::from(2)),
            (ModelSpec::timoshenko(1), ModelSpec::timoshenko(1)),
            (ModelSpec::timoshenko(2), ModelSpec::timoshenko(2)),
            (ModelSpec::from(1), ModelSpec::timoshenko(1)),
        ] {
            let mesh = spec.mesh;
            let plan = AssemblyPlan::new(&build(&d, Pose::HOME, plan_spec).unwrap().frame).unwrap();
            let (mut k, mut m) = plan.pattern();
            let mut ws = PlanWorkspace::default();
            for pose in [Pose::HOME, Pose::new(0.2, -0.3), Pose::new(-0.4, 0.1)] {
                let f = build(&d, pose, spec).unwrap().frame;
                plan.assemble_into(&f, &mut ws, &mut k, &mut m).unwrap();
                let a = assemble(&f).unwrap();
                assert_eq!(a.n(), plan.n());
                for (sp, tr) in [(&k, &a.k), (&m, &a.m)] {
                    let want = tr.to_dense();
                    let got = sp.to_dense();
                    let scale = want.iter().fold(0.0f64, |s, v| s.max(v.abs()));
                    for i in 0..plan.n() {
                        for j in 0..plan.n() {
                            let e = (got[(i, j)] - want[(i, j)]).abs();
                            assert!(e <= 1e-13 * scale, "mesh {mesh} ({i},{j}): {e:e}");
                        }
                    }
                }
            }
        }
    }
}
