//! Dense static solves of a frame, `K q = f` on the reduced coordinates of the exact joint
//! elimination (paper Eq. 30 with the external forces and no inertia): loads on an entity at
//! a point rigidly attached to it, the response there, self-weight as the consistent load
//! `T' M_full a`. The reference path for tests and single poses (the sweeps use the envelope
//! factor of the modal fast path).

use nalgebra::{Cholesky, DVector, Dyn, Matrix3, Vector3};

use super::assembly::{assemble, beam_matrices, Assembled};
use super::frame::{Entity, Frame};
use super::FeError;

/// A frame's reduced K, factored once.
pub struct DenseStatics {
    pub assembled: Assembled,
    chol: Cholesky<f64, Dyn>,
}

/// `[f; r x f]`: the generalised force on an entity's 6 DOF of a force `f` at the point
/// `r` from its reference point.
pub fn force_at(r: &Vector3<f64>, f: &Vector3<f64>) -> [f64; 6] {
    let m = r.cross(f);
    [f.x, f.y, f.z, m.x, m.y, m.z]
}

/// The displacement `u + theta x r` of the point `r` from an entity's reference point, from
/// its 6 DOF `[u; theta]`.
pub fn motion_at(full: &[f64; 6], r: &Vector3<f64>) -> Vector3<f64> {
    let u = Vector3::new(full[0], full[1], full[2]);
    let th = Vector3::new(full[3], full[4], full[5]);
    u + th.cross(r)
}

impl DenseStatics {
    /// Assemble and factor K; a K that is not positive definite (a free mechanism) is
    /// [`FeError::Singular`].
    pub fn new(frame: &Frame) -> Result<DenseStatics, FeError> {
        let assembled = assemble(frame)?;
        let k = assembled.k.to_dense();
        let chol = Cholesky::new(k).ok_or(FeError::Singular)?;
        Ok(DenseStatics { assembled, chol })
    }

    /// The reduced load of a generalised force `f6` on entity `e` ([`Frame::entity_index`]).
    fn add_entity_load(&self, e: usize, f6: &[f64; 6], out: &mut DVector<f64>) {
        for (d, &fd) in f6.iter().enumerate() {
            for &(c, v) in &self.assembled.reduction.rows[e][d] {
                out[c] += v * fd;
            }
        }
    }

    /// The entity's 6 full DOF from reduced coordinates.
    fn entity_motion(&self, e: usize, q: &DVector<f64>) -> [f64; 6] {
        self.assembled.reduction.expand(e, q.as_slice())
    }

    /// The 3 x 3 translational compliance [m/N] at the point `r` from entity `e`'s
    /// reference point (global axes): column k is the point's displacement under a unit
    /// force along axis k there.
    pub fn point_compliance(&self, e: usize, r: &Vector3<f64>) -> Matrix3<f64> {
        let n = self.assembled.n();
        let mut c = Matrix3::zeros();
        for k in 0..3 {
            let mut b = DVector::zeros(n);
            self.add_entity_load(e, &force_at(r, &Vector3::ith(k, 1.0)), &mut b);
            let q = self.chol.solve(&b);
            c.set_column(k, &motion_at(&self.entity_motion(e, &q), r));
        }
        c
    }

    /// The consistent load `T' M_full a` of a uniform acceleration `accel` of every node and
    /// body (no rotation): the self-weight for `accel = g`.
    pub fn acceleration_load(
        &self,
        frame: &Frame,
        accel: &Vector3<f64>,
    ) -> Result<DVector<f64>, FeError> {
        let mut b = DVector::zeros(self.assembled.n());
        let mut a12 = [0.0; 12];
        a12[..3].copy_from_slice(accel.as_slice());
        a12[6..9].copy_from_slice(accel.as_slice());
        for (bm, (_, me)) in frame.beams.iter().zip(beam_matrices(frame)?) {
            for (half, node) in [(0, bm.n1), (1, bm.n2)] {
                let mut f6 = [0.0; 6];
                for (d, f) in f6.iter_mut().enumerate() {
                    *f = (0..12).map(|j| me[(6 * half + d, j)] * a12[j]).sum();
                }
                self.add_entity_load(node, &f6, &mut b);
            }
        }
        for (j, body) in frame.bodies.iter().enumerate() {
            let f = accel * body.mass;
            let e = frame.entity_index(Entity::Body(j));
            self.add_entity_load(e, &[f.x, f.y, f.z, 0.0, 0.0, 0.0], &mut b);
        }
        Ok(b)
    }

    /// The displacement of the point `r` from entity `e` under the reduced load `b`.
    pub fn point_displacement(&self, e: usize, r: &Vector3<f64>, b: &DVector<f64>) -> Vector3<f64> {
        let q = self.chol.solve(b);
        motion_at(&self.entity_motion(e, &q), r)
    }

    /// The reduced displacements under the reduced load `b`.
    pub fn solve(&self, b: &DVector<f64>) -> DVector<f64> {
        self.chol.solve(b)
    }
}
