//! Workspace sampling: the tilt cone on an n x n grid in (w_x, w_y) (paper Fig. 9), or a box
//! in (theta1, theta2).

use serde::{Deserialize, Serialize};

use super::Pose;

/// Workspace errors (checked at study load, before any model run).
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum WorkspaceError {
    #[error("the grid has no pose in it")]
    Empty,
    #[error("tilt {0:.3} deg is at or beyond the singular tilt (must be below 85 deg)")]
    Singular(f64),
}

/// A sampled point of the workspace.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Sample {
    pub pose: Pose,
    pub wx: f64,
    pub wy: f64,
    /// Grid position (column, row).
    pub ij: (usize, usize),
}

/// How poses are sampled.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Workspace {
    /// `acos(w_z) <= tilt_max` on an n x n grid over `[-sin tilt_max, sin tilt_max]^2`,
    /// keeping the points inside the disk.
    Cone { tilt_max: f64, n: usize },
    /// A box `theta1 in [lo, hi]`, `theta2 in [lo, hi]` on an n1 x n2 grid.
    Box {
        theta1: (f64, f64),
        theta2: (f64, f64),
        n1: usize,
        n2: usize,
    },
}

/// Largest tilt kept away from the singularity at 90 deg (the Jacobian of Eq. 13 degenerates
/// as cos(theta1) -> 0).
pub const TILT_LIMIT_DEG: f64 = 85.0;

fn lin(lo: f64, hi: f64, n: usize, k: usize) -> f64 {
    if n == 1 {
        0.5 * (lo + hi)
    } else {
        lo + (hi - lo) * k as f64 / (n - 1) as f64
    }
}

impl Workspace {
    pub fn default_cone() -> Self {
        Workspace::Cone {
            tilt_max: 30f64.to_radians(),
            n: 9,
        }
    }

    /// Grid axes in the plotted coordinates: (w_x, w_y) for the cone, (theta1, theta2) for the box.
    pub fn axes(&self) -> (Vec<f64>, Vec<f64>) {
        match *self {
            Workspace::Cone { tilt_max, n } => {
                let s = tilt_max.sin();
                let v: Vec<f64> = (0..n).map(|k| lin(-s, s, n, k)).collect();
                (v.clone(), v)
            }
            Workspace::Box {
                theta1,
                theta2,
                n1,
                n2,
            } => (
                (0..n1).map(|k| lin(theta1.0, theta1.1, n1, k)).collect(),
                (0..n2).map(|k| lin(theta2.0, theta2.1, n2, k)).collect(),
            ),
        }
    }

    /// The sampled poses, row by row (w_y outer, w_x inner).
    pub fn samples(&self) -> Result<Vec<Sample>, WorkspaceError> {
        let (xs, ys) = self.axes();
        let mut out = Vec::new();
        match *self {
            Workspace::Cone { tilt_max, .. } => {
                let s2 = tilt_max.sin().powi(2);
                for (j, &wy) in ys.iter().enumerate() {
                    for (i, &wx) in xs.iter().enumerate() {
                        // Relative tolerance keeps the grid points on the rim (e.g. w_y = 0.5).
                        if wx * wx + wy * wy <= s2 * (1.0 + 1e-12) {
                            let pose =
                                Pose::from_axis(wx, wy).ok_or(WorkspaceError::Singular(90.0))?;
                            out.push(Sample {
                                pose,
                                wx,
                                wy,
                                ij: (i, j),
                            });
                        }
                    }
                }
            }
            Workspace::Box { .. } => {
                for (j, &t2) in ys.iter().enumerate() {
                    for (i, &t1) in xs.iter().enumerate() {
                        let pose = Pose::new(t1, t2);
                        let w = pose.w();
                        out.push(Sample {
                            pose,
                            wx: w.x,
                            wy: w.y,
                            ij: (i, j),
                        });
                    }
                }
            }
        }
        if out.is_empty() {
            return Err(WorkspaceError::Empty);
        }
        for s in &out {
            let t = s.pose.tilt().to_degrees();
            if !(t < TILT_LIMIT_DEG)
                || s.pose.theta1.abs().to_degrees() >= TILT_LIMIT_DEG
                || s.pose.theta2.abs().to_degrees() >= TILT_LIMIT_DEG
            {
                return Err(WorkspaceError::Singular(
                    t.max(s.pose.theta1.abs().to_degrees())
                        .max(s.pose.theta2.abs().to_degrees()),
                ));
            }
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_cone_has_49_poses_symmetric_in_wy() {
        let s = Workspace::default_cone().samples().unwrap();
        assert_eq!(s.len(), 49);
        for p in &s {
            assert!(p.pose.tilt().to_degrees() <= 30.0 + 1e-9);
            assert!(s
                .iter()
                .any(|q| (q.wx - p.wx).abs() < 1e-15 && (q.wy + p.wy).abs() < 1e-15));
        }
        assert!(s
            .iter()
            .any(|p| p.wx.abs() < 1e-15 && (p.wy - 0.5).abs() < 1e-12));
    }

    #[test]
    fn singular_box_is_rejected() {
        let w = Workspace::Box {
            theta1: (-1.6, 1.6),
            theta2: (0.0, 0.0),
            n1: 3,
            n2: 1,
        };
        assert!(matches!(w.samples(), Err(WorkspaceError::Singular(_))));
    }
}

/// The eight poll directions of the workspace searches' compass (axes, then diagonals).
pub const COMPASS_DIRS: [[f64; 2]; 8] = [
    [1.0, 0.0],
    [-1.0, 0.0],
    [0.0, 1.0],
    [0.0, -1.0],
    [1.0, 1.0],
    [-1.0, -1.0],
    [1.0, -1.0],
    [-1.0, 1.0],
];

/// The workspace in the coordinates its continuous searches run in (the certified f1, the
/// least clearance): the cone as the disk of tool-axis projections `(w_x, w_y)`, the box in
/// `(theta1, theta2)`.
#[derive(Clone, Copy, Debug)]
pub enum Space {
    /// `(w_x, w_y)` in the disk of radius `s = sin(tilt_max)`.
    Disk { s: f64, n: usize },
    /// `(theta1, theta2)` in the box.
    Rect {
        lo: [f64; 2],
        hi: [f64; 2],
        n: [usize; 2],
    },
}

impl Space {
    pub fn of(ws: &Workspace) -> Space {
        match *ws {
            Workspace::Cone { tilt_max, n } => Space::Disk {
                s: tilt_max.sin(),
                n,
            },
            Workspace::Box {
                theta1,
                theta2,
                n1,
                n2,
            } => Space::Rect {
                lo: [theta1.0, theta2.0],
                hi: [theta1.1, theta2.1],
                n: [n1, n2],
            },
        }
    }

    pub fn project(&self, u: [f64; 2]) -> [f64; 2] {
        match *self {
            Space::Disk { s, .. } => {
                let r = u[0].hypot(u[1]);
                if r > s {
                    [u[0] * s / r, u[1] * s / r]
                } else {
                    u
                }
            }
            Space::Rect { lo, hi, .. } => [u[0].clamp(lo[0], hi[0]), u[1].clamp(lo[1], hi[1])],
        }
    }

    pub fn pose(&self, u: [f64; 2]) -> Pose {
        match self {
            Space::Disk { .. } => Pose::from_axis(u[0], u[1]).expect("inside the disk"),
            Space::Rect { .. } => Pose::new(u[0], u[1]),
        }
    }

    pub fn coords(&self, s: &Sample) -> [f64; 2] {
        match self {
            Space::Disk { .. } => [s.wx, s.wy],
            Space::Rect { .. } => [s.pose.theta1, s.pose.theta2],
        }
    }

    /// The search coordinates of a pose.
    pub fn coords_of(&self, p: &Pose) -> [f64; 2] {
        match self {
            Space::Disk { .. } => {
                let w = p.w();
                [w.x, w.y]
            }
            Space::Rect { .. } => [p.theta1, p.theta2],
        }
    }

    /// The boundary point at `t` (periodic with period 1).
    pub fn boundary(&self, t: f64) -> [f64; 2] {
        let t = t.rem_euclid(1.0);
        match *self {
            Space::Disk { s, .. } => {
                let phi = std::f64::consts::TAU * t;
                [s * phi.cos(), s * phi.sin()]
            }
            Space::Rect { lo, hi, .. } => {
                // Counter-clockwise from (lo, lo), a quarter of t per side.
                let q = 4.0 * t;
                let side = (q.floor() as usize).min(3);
                let a = q - side as f64;
                let lerp = |k: usize, a: f64| lo[k] + (hi[k] - lo[k]) * a;
                match side {
                    0 => [lerp(0, a), lo[1]],
                    1 => [hi[0], lerp(1, a)],
                    2 => [lerp(0, 1.0 - a), hi[1]],
                    _ => [lo[0], lerp(1, 1.0 - a)],
                }
            }
        }
    }

    pub fn on_boundary(&self, u: [f64; 2]) -> bool {
        match *self {
            Space::Disk { s, .. } => u[0].hypot(u[1]) >= s * (1.0 - 1e-9),
            Space::Rect { lo, hi, .. } => (0..2).any(|k| {
                let tol = 1e-9 * (hi[k] - lo[k]).abs().max(1e-12);
                (u[k] - lo[k]).abs() <= tol || (u[k] - hi[k]).abs() <= tol
            }),
        }
    }

    /// The first compass step: half the grid spacing along each coordinate.
    pub fn step(&self) -> [f64; 2] {
        let sp = |lo: f64, hi: f64, n: usize| {
            if n > 1 {
                (hi - lo) / (n - 1) as f64
            } else {
                (hi - lo) / 2.0
            }
        };
        match *self {
            Space::Disk { s, n } => {
                let h = 0.5 * sp(-s, s, n);
                [h, h]
            }
            Space::Rect { lo, hi, n } => {
                [0.5 * sp(lo[0], hi[0], n[0]), 0.5 * sp(lo[1], hi[1], n[1])]
            }
        }
    }
}
