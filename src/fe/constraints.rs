//! Exact elimination of joints by a master/slave transformation `u_full = T q`.
//!
//! Every entity (node or body) has six full DOF `[u_x u_y u_z r_x r_y r_z]` in the global
//! frame. Each row of `T` is sparse: a slave's rows are linear combinations of its master's
//! rows plus the coordinates it keeps free. No penalty springs are involved, so the reduced
//! `K = T' K_full T` and `M = T' M_full T` are exact (paper Eqs. 26-30, `U_j = B_j U`).

use nalgebra::{Matrix3, Vector3};

use super::frame::{Entity, Frame, Joint};
use super::rigid::skew;
use super::FeError;

/// A sparse row: `(reduced coordinate, coefficient)`, sorted by coordinate.
pub type Row = Vec<(usize, f64)>;

/// What a reduced coordinate is, for labelling.
#[derive(Clone, Debug, PartialEq)]
pub struct Coordinate {
    /// The entity that introduced it.
    pub entity: Entity,
    /// Which of its DOF: 0..3 translation, 3..6 rotation, or 6 for a joint's free rotation.
    pub kind: usize,
}

/// The transformation from reduced coordinates to the six full DOF of every entity.
#[derive(Clone, Debug)]
pub struct Reduction {
    /// `rows[entity][dof]`.
    pub rows: Vec<[Row; 6]>,
    pub coords: Vec<Coordinate>,
}

impl Reduction {
    pub fn n(&self) -> usize {
        self.coords.len()
    }

    /// Full 6-vector of an entity from reduced coordinates `q`.
    pub fn expand(&self, entity: usize, q: &[f64]) -> [f64; 6] {
        let mut out = [0.0; 6];
        for (d, row) in self.rows[entity].iter().enumerate() {
            out[d] = row.iter().map(|&(c, v)| v * q[c]).sum();
        }
        out
    }
}

/// `sum_j c_j row_j`, merged and sorted; exact zeros dropped.
fn combine(terms: &[(f64, &Row)]) -> Row {
    let mut out: Row = Vec::new();
    for &(c, row) in terms {
        if c == 0.0 {
            continue;
        }
        for &(k, v) in row {
            match out.binary_search_by_key(&k, |e| e.0) {
                Ok(i) => out[i].1 += c * v,
                Err(i) => out.insert(i, (k, c * v)),
            }
        }
    }
    out.retain(|e| e.1 != 0.0);
    out
}

/// `axis` normalised, or an error naming the joint kind `what` if it has no direction.
pub(super) fn unit(axis: &Vector3<f64>, what: &str) -> Result<Vector3<f64>, FeError> {
    let n = axis.norm();
    if !(n > 0.0) || !n.is_finite() {
        return Err(FeError::BadJoint(format!(
            "{what}: axis {axis:?} has no direction"
        )));
    }
    Ok(axis / n)
}

/// Build `T` for a frame. Entities without a joint keep all six DOF.
/// Which joint defines each entity (slave), checking that joints name existing nodes and
/// bodies and that no entity is constrained twice.
pub fn slave_definitions(frame: &Frame) -> Result<Vec<Option<usize>>, FeError> {
    let ne = frame.entities();
    let mut def: Vec<Option<usize>> = vec![None; ne];
    for (ji, j) in frame.joints.iter().enumerate() {
        let s = j.slave();
        let valid = match s {
            Entity::Node(i) => i < frame.nodes.len(),
            Entity::Body(i) => i < frame.bodies.len(),
        };
        let mvalid = match j.master() {
            Some(Entity::Node(i)) => i < frame.nodes.len(),
            Some(Entity::Body(i)) => i < frame.bodies.len(),
            None => true,
        };
        if !valid || !mvalid {
            return Err(FeError::BadJoint(format!(
                "joint {ji} refers to a missing node or body"
            )));
        }
        let si = frame.entity_index(s);
        if let Some(prev) = def[si] {
            return Err(FeError::BadJoint(format!(
                "{s:?} is constrained by joints {prev} and {ji}"
            )));
        }
        def[si] = Some(ji);
    }
    Ok(def)
}

pub fn reduce(frame: &Frame) -> Result<Reduction, FeError> {
    let ne = frame.entities();
    let def = slave_definitions(frame)?;
    let mut rows: Vec<Option<[Row; 6]>> = vec![None; ne];
    let mut coords = Vec::new();
    let mut state = vec![0u8; ne]; // 0 new, 1 visiting, 2 done
    for e in 0..ne {
        resolve(frame, &def, e, &mut rows, &mut coords, &mut state)?;
    }
    Ok(Reduction {
        rows: rows.into_iter().map(|r| r.expect("resolved")).collect(),
        coords,
    })
}

fn entity_of(frame: &Frame, idx: usize) -> Entity {
    if idx < frame.nodes.len() {
        Entity::Node(idx)
    } else {
        Entity::Body(idx - frame.nodes.len())
    }
}

/// Where an entity sits: a node's position or a body's centre.
pub(super) fn position(frame: &Frame, e: Entity) -> Vector3<f64> {
    match e {
        Entity::Node(i) => frame.nodes[i],
        Entity::Body(j) => frame.bodies[j].centre,
    }
}

fn new_coord(coords: &mut Vec<Coordinate>, entity: Entity, kind: usize) -> Row {
    coords.push(Coordinate { entity, kind });
    vec![(coords.len() - 1, 1.0)]
}

/// Rotation rows of a revolute slave: `(E - a a') r_master + a q`.
fn revolute_rotation(m: &[Row; 6], a: &Vector3<f64>, q: &Row) -> [Row; 3] {
    let p = Matrix3::identity() - a * a.transpose();
    std::array::from_fn(|k| {
        let mut terms: Vec<(f64, &Row)> = (0..3).map(|j| (p[(k, j)], &m[3 + j])).collect();
        terms.push((a[k], q));
        combine(&terms)
    })
}

/// Translation rows of a point at offset `d` from a master: `u_m + r_m x d = u_m - S(d) r_m`.
fn offset_translation(m: &[Row; 6], d: &Vector3<f64>) -> [Row; 3] {
    let s = -skew(d);
    std::array::from_fn(|k| {
        let mut terms: Vec<(f64, &Row)> = vec![(1.0, &m[k])];
        terms.extend((0..3).map(|j| (s[(k, j)], &m[3 + j])));
        combine(&terms)
    })
}

fn resolve(
    frame: &Frame,
    def: &[Option<usize>],
    e: usize,
    rows: &mut Vec<Option<[Row; 6]>>,
    coords: &mut Vec<Coordinate>,
    state: &mut [u8],
) -> Result<(), FeError> {
    match state[e] {
        2 => return Ok(()),
        1 => {
            return Err(FeError::BadJoint(format!(
                "joints form a cycle through {:?}",
                entity_of(frame, e)
            )))
        }
        _ => {}
    }
    state[e] = 1;
    let ent = entity_of(frame, e);
    let joint = def[e].map(|j| &frame.joints[j]);
    if let Some(m) = joint.and_then(|j| j.master()) {
        resolve(frame, def, frame.entity_index(m), rows, coords, state)?;
    }
    let master_rows = joint.and_then(|j| j.master()).map(|m| {
        rows[frame.entity_index(m)]
            .clone()
            .expect("master resolved")
    });
    let r: [Row; 6] = match joint {
        None => std::array::from_fn(|k| new_coord(coords, ent, k)),
        Some(Joint::Clamp { .. }) => Default::default(),
        Some(Joint::Bearing { axis, .. }) => {
            let a = unit(axis, "bearing")?;
            let q = new_coord(coords, ent, 6);
            let mut r: [Row; 6] = Default::default();
            for k in 0..3 {
                r[3 + k] = combine(&[(a[k], &q)]);
            }
            r
        }
        Some(Joint::RevoluteNodes { axis, .. }) | Some(Joint::RevoluteBodies { axis, .. }) => {
            let a = unit(axis, "revolute")?;
            let m = master_rows.as_ref().expect("master");
            let master = joint.unwrap().master().unwrap();
            let d = position(frame, ent) - position(frame, master);
            // Nodes of a revolute coincide (d = 0); bodies may have offset centres.
            let t = offset_translation(m, &d);
            let q = new_coord(coords, ent, 6);
            let rot = revolute_rotation(m, &a, &q);
            let [t0, t1, t2] = t;
            let [r0, r1, r2] = rot;
            [t0, t1, t2, r0, r1, r2]
        }
        Some(Joint::Spherical { body, node }) => {
            let m = master_rows.as_ref().expect("master");
            let d = frame.nodes[*node] - frame.bodies[*body].centre;
            let [t0, t1, t2] = offset_translation(m, &d);
            let r3 = new_coord(coords, ent, 3);
            let r4 = new_coord(coords, ent, 4);
            let r5 = new_coord(coords, ent, 5);
            [t0, t1, t2, r3, r4, r5]
        }
        Some(Joint::Weld { body, node }) => {
            let m = master_rows.as_ref().expect("master");
            let d = frame.nodes[*node] - frame.bodies[*body].centre;
            let [t0, t1, t2] = offset_translation(m, &d);
            [t0, t1, t2, m[3].clone(), m[4].clone(), m[5].clone()]
        }
        Some(Joint::Restrain { dofs, .. }) => std::array::from_fn(|k| {
            if dofs[k] {
                Row::new()
            } else {
                new_coord(coords, ent, k)
            }
        }),
    };
    rows[e] = Some(r);
    state[e] = 2;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fe::rigid::RigidBody;

    /// `Restrain` keeps exactly the unmarked DOF, each as its own coordinate.
    #[test]
    fn restrain_fixes_the_marked_dofs() {
        let mut f = Frame::default();
        let n = f.add_node(Vector3::new(1.0, 2.0, 3.0), 0);
        let dofs = [false, false, true, true, true, false];
        f.joints.push(Joint::Restrain { node: n, dofs });
        let r = reduce(&f).unwrap();
        assert_eq!(r.n(), 3);
        let v = r.expand(n, &[1.0, 2.0, 3.0]);
        assert_eq!(v, [1.0, 2.0, 0.0, 0.0, 0.0, 3.0]);
        let kinds: Vec<usize> = r.coords.iter().map(|c| c.kind).collect();
        assert_eq!(kinds, vec![0, 1, 5]);
    }

    /// `Weld`: the node moves as a point of the body, `u = u_b + theta_b x d`, `r = theta_b`,
    /// and adds no coordinate of its own.
    #[test]
    fn weld_moves_the_node_with_the_body() {
        let mut f = Frame::default();
        let c = Vector3::new(0.5, -0.2, 0.1);
        let b = f.add_body(RigidBody::with_principal(
            "b",
            c,
            1.0,
            [1.0, 1.0, 1.0],
            &nalgebra::Matrix3::identity(),
            0,
        ));
        let x = Vector3::new(1.5, 0.3, -0.4);
        let n = f.add_node(x, 0);
        f.joints.push(Joint::Weld { body: b, node: n });
        let r = reduce(&f).unwrap();
        assert_eq!(r.n(), 6);
        let q = [0.1, -0.3, 0.7, 0.02, -0.05, 0.03];
        let ub = Vector3::new(q[0], q[1], q[2]);
        let th = Vector3::new(q[3], q[4], q[5]);
        let want = ub + th.cross(&(x - c));
        let v = r.expand(n, &q);
        for k in 0..3 {
            assert!((v[k] - want[k]).abs() < 1e-15, "{v:?} vs {want:?}");
            assert_eq!(v[3 + k], th[k]);
        }
    }
}
