//! Test problems shared by the module tests.

use std::sync::atomic::{AtomicUsize, Ordering};

use super::problem::{Aggregate, EvalOutcome, LinearConstraint, Problem};

/// f_p(x) = b - sum_i w_i (x_i - a_i)^2 - kappa (v'(x - a))^2 + wiggle sum_i sin(3 x_i + i)
/// (kappa = wiggle = 0: a separable quadratic, which the diagonal models reproduce exactly).
#[derive(Clone, Debug)]
pub struct Pose {
    pub b: f64,
    pub w: Vec<f64>,
    pub a: Vec<f64>,
    pub v: Vec<f64>,
    pub kappa: f64,
    pub wiggle: f64,
}

impl Pose {
    pub fn quad(b: f64, w: Vec<f64>, a: Vec<f64>) -> Pose {
        let n = a.len();
        Pose {
            b,
            w,
            a,
            v: vec![0.0; n],
            kappa: 0.0,
            wiggle: 0.0,
        }
    }

    pub fn value(&self, x: &[f64]) -> f64 {
        let sep: f64 = x
            .iter()
            .enumerate()
            .map(|(i, xi)| self.w[i] * (xi - self.a[i]).powi(2))
            .sum();
        let proj: f64 = x
            .iter()
            .enumerate()
            .map(|(i, xi)| self.v[i] * (xi - self.a[i]))
            .sum();
        let wig: f64 = x
            .iter()
            .enumerate()
            .map(|(i, xi)| (3.0 * xi + i as f64).sin())
            .sum();
        self.b - sep - self.kappa * proj * proj + self.wiggle * wig
    }
}

#[derive(Clone, Debug)]
pub enum Mass {
    /// 0 (never active)
    Zero,
    /// sum c_i x_i^2
    SumSquares(Vec<f64>),
    /// sum x_i x_{i+1 mod n} (products of sizes)
    Ring,
}

pub struct TestProblem {
    pub lower: Vec<f64>,
    pub upper: Vec<f64>,
    pub start: Vec<f64>,
    pub poses: Vec<Pose>,
    pub mass: Mass,
    pub m_max: f64,
    pub linear: Vec<LinearConstraint>,
    /// evaluation fails when x[i] > v
    pub fail_above: Option<(usize, f64)>,
    pub aggregate: Aggregate,
    pub calls: AtomicUsize,
}

impl TestProblem {
    pub fn n(&self) -> usize {
        self.lower.len()
    }

    pub fn calls(&self) -> usize {
        self.calls.load(Ordering::SeqCst)
    }

    /// Constrained smooth problem: maximise -sum w_i (x_i - a_i)^2 s.t. sum x_i^2 <= m_max.
    /// Returns the problem and the exact optimum (KKT: x_i = w_i a_i / (w_i + lambda)).
    pub fn constrained(n: usize) -> (TestProblem, Vec<f64>) {
        let w: Vec<f64> = (0..n).map(|i| 1.0 + 0.5 * i as f64).collect();
        let a: Vec<f64> = (0..n).map(|i| 1.0 + 0.2 * i as f64).collect();
        let m_max = 0.6 * a.iter().map(|v| v * v).sum::<f64>();
        let x_of = |lam: f64| -> Vec<f64> { (0..n).map(|i| w[i] * a[i] / (w[i] + lam)).collect() };
        let (mut lo, mut hi) = (0.0, 100.0);
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            let m: f64 = x_of(mid).iter().map(|v| v * v).sum();
            if m > m_max {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        let xstar = x_of(0.5 * (lo + hi));
        let p = TestProblem {
            lower: vec![0.0; n],
            upper: vec![2.0; n],
            start: vec![0.3; n],
            poses: vec![Pose::quad(10.0, w, a)],
            mass: Mass::SumSquares(vec![1.0; n]),
            m_max,
            linear: vec![],
            fail_above: None,
            aggregate: Aggregate::Min,
            calls: AtomicUsize::new(0),
        };
        (p, xstar)
    }

    /// Max-min of two weighted paraboloids (+ an inactive third) in 3-D: the optimum lies
    /// on the segment a1 -> a2 where f1 = f2, at s = 2 - sqrt(2).
    pub fn maxmin2() -> (TestProblem, Vec<f64>) {
        let a1 = vec![0.3, 0.4, 0.5];
        let a2 = vec![0.7, 0.5, 0.3];
        let s = 2.0 - 2f64.sqrt();
        let xstar: Vec<f64> = (0..3).map(|i| a1[i] + s * (a2[i] - a1[i])).collect();
        let p = TestProblem {
            lower: vec![0.0; 3],
            upper: vec![1.0; 3],
            start: vec![0.2, 0.8, 0.7],
            poses: vec![
                Pose::quad(10.0, vec![1.0; 3], a1),
                Pose::quad(10.0, vec![2.0; 3], a2),
                Pose::quad(12.0, vec![1.0; 3], xstar.clone()),
            ],
            mass: Mass::Zero,
            m_max: 1.0,
            linear: vec![],
            fail_above: None,
            aggregate: Aggregate::Min,
            calls: AtomicUsize::new(0),
        };
        (p, xstar)
    }

    /// Random max-min problem: `npose` non-separable, non-quadratic smooth concave-ish poses
    /// in n-D, ring mass (products) limited so that it is active, bounds [0, 1].
    pub fn random_maxmin(n: usize, npose: usize, seed: u64) -> TestProblem {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let poses = (0..npose)
            .map(|_| Pose {
                b: 100.0 + 2.0 * rng.random::<f64>(),
                w: (0..n).map(|_| 0.5 + 1.5 * rng.random::<f64>()).collect(),
                a: (0..n).map(|_| 0.2 + 0.6 * rng.random::<f64>()).collect(),
                v: (0..n).map(|_| rng.random::<f64>() - 0.5).collect(),
                kappa: 2.0,
                wiggle: 0.05,
            })
            .collect();
        TestProblem {
            lower: vec![0.0; n],
            upper: vec![1.0; n],
            start: vec![0.2; n],
            poses,
            mass: Mass::Ring,
            m_max: 0.2 * n as f64,
            linear: vec![],
            fail_above: None,
            aggregate: Aggregate::Min,
            calls: AtomicUsize::new(0),
        }
    }
}

impl Problem for TestProblem {
    fn names(&self) -> Vec<String> {
        (0..self.n()).map(|i| format!("x{i}")).collect()
    }
    fn lower(&self) -> Vec<f64> {
        self.lower.clone()
    }
    fn upper(&self) -> Vec<f64> {
        self.upper.clone()
    }
    fn start(&self) -> Vec<f64> {
        self.start.clone()
    }
    fn mass(&self, x: &[f64]) -> f64 {
        match &self.mass {
            Mass::Zero => 0.0,
            Mass::SumSquares(c) => x.iter().zip(c).map(|(v, c)| c * v * v).sum(),
            Mass::Ring => {
                let n = x.len();
                (0..n).map(|i| x[i] * x[(i + 1) % n]).sum()
            }
        }
    }
    fn mass_gradient(&self, x: &[f64]) -> Vec<f64> {
        let n = x.len();
        match &self.mass {
            Mass::Zero => vec![0.0; n],
            Mass::SumSquares(c) => x.iter().zip(c).map(|(v, c)| 2.0 * c * v).collect(),
            Mass::Ring => (0..n)
                .map(|i| x[(i + 1) % n] + x[(i + n - 1) % n])
                .collect(),
        }
    }
    fn mass_max(&self) -> f64 {
        self.m_max
    }
    fn linear_constraints(&self) -> Vec<LinearConstraint> {
        self.linear.clone()
    }
    fn evaluate(&self, x: &[f64]) -> EvalOutcome {
        self.calls.fetch_add(1, Ordering::SeqCst);
        if let Some((i, v)) = self.fail_above {
            if x[i] > v {
                return EvalOutcome::Failed {
                    reason: format!("singular stiffness (x{i} > {v})"),
                };
            }
        }
        EvalOutcome::Ok {
            second: vec![],
            per_pose: self.poses.iter().map(|p| p.value(x)).collect(),
            constraints: vec![],
        }
    }
    fn aggregate(&self) -> Aggregate {
        self.aggregate
    }
}
