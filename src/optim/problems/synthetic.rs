//! A scalable synthetic problem for the solver's own cost (`kedopt bench --solver`): the max-min
//! of `m` concave quadratics in `n` variables under a quadratic "mass" cap, with KED's shape
//! (every pose a smooth function, the worst one changing over the box, the cap active at the
//! optimum). Its optimum is not known in closed form; it is a yardstick of time, not of
//! accuracy (the verified problems are [`super::luksan_vlcek`] and [`super::hock_schittkowski`]).
//!
//! Pose i: `f_i(x) = b_i + g_i' x - 0.5 sum_j h_ij (x_j - c_ij)^2`, with `b_i` in [100, 101],
//! `g_i` in [0, 1], `h_ij` in [0.5, 2] and centres `c_ij` in [0.3, 0.9], from a seeded
//! ChaCha8 stream; mass `sum_j x_j^2 <= 0.25 n`; bounds [0, 1]; start 0.2.

use rand::{Rng, SeedableRng};

use crate::optim::problem::{EvalOutcome, Problem};

/// The max-min of `m` quadratics in `n` variables (module docs).
#[derive(Clone, Debug)]
pub struct MaxMinQuadratics {
    n: usize,
    b: Vec<f64>,
    g: Vec<Vec<f64>>,
    h: Vec<Vec<f64>>,
    c: Vec<Vec<f64>>,
}

impl MaxMinQuadratics {
    /// `m` poses in `n` variables from `seed`.
    pub fn new(n: usize, m: usize, seed: u64) -> Self {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let mut vec_in = |lo: f64, hi: f64| -> Vec<f64> {
            (0..n)
                .map(|_| lo + (hi - lo) * rng.random::<f64>())
                .collect()
        };
        let mut b = Vec::with_capacity(m);
        let (mut g, mut h, mut c) = (Vec::new(), Vec::new(), Vec::new());
        for _ in 0..m {
            g.push(vec_in(0.0, 1.0));
            h.push(vec_in(0.5, 2.0));
            c.push(vec_in(0.3, 0.9));
            b.push(100.0 + vec_in(0.0, 1.0)[0]);
        }
        MaxMinQuadratics { n, b, g, h, c }
    }

    /// Pose i's value at x.
    pub fn pose(&self, i: usize, x: &[f64]) -> f64 {
        let mut v = self.b[i];
        for j in 0..self.n {
            let d = x[j] - self.c[i][j];
            v += self.g[i][j] * x[j] - 0.5 * self.h[i][j] * d * d;
        }
        v
    }
}

impl Problem for MaxMinQuadratics {
    fn names(&self) -> Vec<String> {
        (0..self.n).map(|i| format!("x{i}")).collect()
    }
    fn lower(&self) -> Vec<f64> {
        vec![0.0; self.n]
    }
    fn upper(&self) -> Vec<f64> {
        vec![1.0; self.n]
    }
    fn start(&self) -> Vec<f64> {
        vec![0.2; self.n]
    }
    fn mass(&self, x: &[f64]) -> f64 {
        x.iter().map(|v| v * v).sum()
    }
    fn mass_gradient(&self, x: &[f64]) -> Vec<f64> {
        x.iter().map(|v| 2.0 * v).collect()
    }
    fn mass_max(&self) -> f64 {
        0.25 * self.n as f64
    }
    fn evaluate(&self, x: &[f64]) -> EvalOutcome {
        EvalOutcome::values((0..self.b.len()).map(|i| self.pose(i, x)).collect())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Self-consistency: the same seed gives the same problem, and the mass gradient is the
    /// derivative of the mass (central differences, 1e-8).
    #[test]
    fn seeded_and_consistent() {
        let a = MaxMinQuadratics::new(5, 7, 3);
        let b = MaxMinQuadratics::new(5, 7, 3);
        let x = [0.1, 0.4, 0.9, 0.3, 0.5];
        assert_eq!(a.pose(6, &x), b.pose(6, &x));
        assert_ne!(a.pose(6, &x), MaxMinQuadratics::new(5, 7, 4).pose(6, &x));
        let g = a.mass_gradient(&x);
        for j in 0..5 {
            let mut p = x;
            let mut m = x;
            p[j] += 1e-6;
            m[j] -= 1e-6;
            let fd = (a.mass(&p) - a.mass(&m)) / 2e-6;
            assert!((fd - g[j]).abs() < 1e-8, "{fd} vs {}", g[j]);
        }
    }
}
