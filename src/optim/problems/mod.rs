//! Public, verified test problems for the optimisers: a yardstick that does not depend on the
//! KED model.
//!
//! * [`luksan_vlcek`]: fourteen non-separable minimax problems from L. Lukšan and J. Vlček,
//!   *Test problems for nonsmooth unconstrained and linearly constrained optimization*,
//!   Technical report V-798, ICS AS CR, Prague, 2000. `min_x max_i f_i(x)` becomes the
//!   solvers' `max_x min_i (-f_i(x))`: each component `f_i` is one "pose" and
//!   `per_pose = [-f_1(x), ..., -f_m(x)]`, so the optimum of the maximisation is `-f*`.
//! * [`hock_schittkowski`]: Hock-Schittkowski problem 22, whose nonlinear constraint is the
//!   `mass` constraint and is active at the optimum (with a linear constraint).
//!
//! Every problem carries its published starting point, its published optimal value `f*`
//! (of the minimisation), the published minimiser where a source gives one, and finite
//! bounds (the solvers scale the box to `[0, 1]`). Unless a problem says otherwise the bounds
//! follow one rule, [`bounds_around`]: `x0_i +- max(2, 2 |x0_i - x*_i|)`. They contain the
//! start at their centre and keep the optimum at least `max(|x0_i - x*_i|, 1)` from either
//! bound, so no bound is active at the optimum and the box does not give the answer away.
//!
//! The tests of this module check every formula against the published values (the value at
//! the published minimiser equals `f*` to the digits the minimiser is given to, the value at
//! the start equals the published `f(x0)`); `tests/luksan_vlcek.rs` runs the production
//! solver on each problem.
//!
//! # Example
//!
//! Run the default trust region on CB2 with the harness's budget of `100 (n + 1)`
//! evaluations:
//!
//! ```
//! use kedopt::optim::problems::{luksan_vlcek::Cb2, Benchmark};
//! use kedopt::optim::trust_region::TrustRegion;
//! use kedopt::optim::{Evaluator, Problem, Solver};
//!
//! let p = Cb2;
//! let n = p.start().len();
//! let mut ev = Evaluator::new(&p).with_budget(100 * (n + 1));
//! let out = TrustRegion::default().run(&mut ev, 1);
//!
//! // The solvers maximise F = min_i (-f_i): the start has F = -f(x0) = -5.41.
//! let f_start = -p.f(&p.start());
//! let best = out.best.expect("the start is feasible, so a best record exists");
//! let f_best = best.objective.unwrap();
//! println!(
//!     "{}: F = {f_best:.7} after {} evaluations (optimum {:.7}, start {f_start})",
//!     p.reference().name,
//!     out.evaluations,
//!     p.optimum()
//! );
//! assert!(best.feasible);
//! assert!(out.evaluations <= 100 * (n + 1));
//! // Loose on purpose: any decent solver improves on the start (the 1e-4 gap to the
//! // optimum is the integration tests' business).
//! assert!(f_best > f_start + 1.0);
//! assert!(f_best <= p.optimum() + 1e-6);
//! ```

pub mod hock_schittkowski;
pub mod luksan_vlcek;
pub mod synthetic;

use super::problem::Problem;

/// Relative gap `(F* - F) / max(1, |F*|)` the harness accepts: `f*` reproduced to about four
/// significant digits (the report gives eight). It is the middle criterion of the module's
/// own `evaluations_to_tolerance` table (1e-4 / 1e-6 / 1e-8), and for most of these problems
/// stricter than Moré and Wild's `tau = 1e-3` test relative to the initial gap (Benchmarking
/// derivative-free optimization algorithms, SIAM J. Optim. 20(1), 2009), whose budget
/// unit of `n + 1` evaluations (a "simplex gradient") the harness's `100 (n + 1)` also
/// follows.
pub const TOLERANCE: f64 = 1e-4;

/// What a published source says about a problem.
#[derive(Clone, Debug, PartialEq)]
pub struct Reference {
    /// The name the source uses.
    pub name: &'static str,
    /// Where the definition, the start and `f*` come from, and which sources agree.
    pub source: &'static str,
    /// The published optimal value of the MINIMISATION (`min max f_i`, or the constrained
    /// minimum), as printed.
    pub f_star: f64,
    /// Half a unit in the last digit `f_star` is printed with (0 if it is exact).
    pub f_star_rounding: f64,
    /// The published (or, where stated, analytically derived) minimiser.
    pub x_star: Option<Vec<f64>>,
    /// Half a unit in the last digit of the coarsest coordinate of `x_star` (0 if exact).
    pub x_star_rounding: f64,
    /// The published value at the starting point, if a source gives one.
    pub f_start: Option<f64>,
}

/// A test problem with a published optimum. The solvers see it as a [`Problem`] (to be
/// maximised); `f` and `components` are the published minimisation.
pub trait Benchmark: Problem {
    fn reference(&self) -> Reference;

    /// The component functions `f_i(x)` of the minimisation (one per pose).
    fn components(&self, x: &[f64]) -> Vec<f64>;

    /// The published objective `f(x) = max_i f_i(x)`.
    fn f(&self, x: &[f64]) -> f64 {
        self.components(x)
            .into_iter()
            .fold(f64::NEG_INFINITY, f64::max)
    }

    /// The optimum of the solvers' maximisation: `F* = -f*`.
    fn optimum(&self) -> f64 {
        -self.reference().f_star
    }

    /// Relative gap the harness accepts (see [`TOLERANCE`]).
    fn tolerance(&self) -> f64 {
        TOLERANCE
    }

    /// The same object as a plain [`Problem`] (for an `Evaluator`).
    fn as_problem(&self) -> &dyn Problem;
}

/// The bounds rule: `x0_i +- max(2, 2 |x0_i - x*_i|)` per coordinate.
pub fn bounds_around(x0: &[f64], x_star: &[f64]) -> (Vec<f64>, Vec<f64>) {
    x0.iter()
        .zip(x_star)
        .map(|(a, b)| {
            let h = f64::max(2.0, 2.0 * (a - b).abs());
            (a - h, a + h)
        })
        .unzip()
}

/// Every problem of the module: the Lukšan-Vlček set, then HS22.
pub fn all() -> Vec<Box<dyn Benchmark>> {
    let mut v = luksan_vlcek::all();
    v.push(Box::new(hock_schittkowski::Hs22));
    v
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::optim::{EvalOutcome, Evaluator};

    /// Central-difference gradient of component `i`.
    fn grad(p: &dyn Benchmark, x: &[f64], i: usize) -> Vec<f64> {
        (0..x.len())
            .map(|j| {
                let h = 1e-6 * x[j].abs().max(1.0);
                let (mut a, mut b) = (x.to_vec(), x.to_vec());
                a[j] += h;
                b[j] -= h;
                (p.components(&a)[i] - p.components(&b)[i]) / (2.0 * h)
            })
            .collect()
    }

    /// The value at the published minimiser equals the published f* to the digits both are
    /// printed with. x* rounded by r per coordinate moves a component by at most
    /// ||grad f_i||_1 r to first order, so the allowance is f*'s rounding plus that bound
    /// over the components active at x* (10 % on top for the second-order terms). The value
    /// there may not lie below f* either (f* is the minimum): a formula that is wrong in a
    /// way that lowers the function fails that.
    #[test]
    fn value_at_the_published_minimiser_is_the_published_minimum() {
        for p in all() {
            let r = p.reference();
            let Some(xs) = r.x_star.clone() else {
                panic!("{}: every problem here has a published x*", r.name)
            };
            let c = p.components(&xs);
            let f = p.f(&xs);
            let active_band = 1e-3 * r.f_star.abs().max(1.0);
            let lip = (0..c.len())
                .filter(|&i| c[i] >= f - active_band)
                .map(|i| {
                    grad(p.as_ref(), &xs, i)
                        .iter()
                        .map(|g| g.abs())
                        .sum::<f64>()
                })
                .fold(0.0, f64::max);
            let allow = r.f_star_rounding + 1.1 * lip * r.x_star_rounding + 1e-12 * f.abs();
            println!(
                "{:<13} f(x*) = {f:<20} f* = {:<12} |diff| = {:.2e} allowed {:.2e}",
                r.name,
                r.f_star,
                (f - r.f_star).abs(),
                allow
            );
            assert!(
                (f - r.f_star).abs() <= allow,
                "{}: f(x*) = {f}, f* = {}",
                r.name,
                r.f_star
            );
            assert!(f >= r.f_star - r.f_star_rounding - 1e-12 * f.abs());
        }
    }

    #[test]
    fn value_at_the_start_is_the_published_one() {
        let mut checked = 0;
        for p in all() {
            let r = p.reference();
            if let Some(f0) = r.f_start {
                let f = p.f(&p.start());
                assert!(
                    (f - f0).abs() <= 1e-9 * f0.abs().max(1.0),
                    "{}: {f}",
                    r.name
                );
                checked += 1;
            }
        }
        assert!(
            checked >= 11,
            "only {checked} problems have a published f(x0)"
        );
    }

    /// What the solvers see: F = min of the poses = -f, one pose per component, the start
    /// strictly inside the box, x* at least 0.5 from every bound, and both points feasible.
    #[test]
    fn the_solvers_see_the_negated_minimax() {
        for p in all() {
            let r = p.reference();
            let (lo, hi, x0) = (p.lower(), p.upper(), p.start());
            let xs = r.x_star.clone().unwrap();
            assert_eq!(p.names().len(), x0.len());
            for i in 0..x0.len() {
                assert!(lo[i] < x0[i] && x0[i] < hi[i], "{} start", r.name);
                assert!(
                    lo[i] + 0.5 <= xs[i] && xs[i] <= hi[i] - 0.5,
                    "{}: x*_{i} = {} near a bound [{}, {}]",
                    r.name,
                    xs[i],
                    lo[i],
                    hi[i]
                );
            }
            for x in [&x0, &xs] {
                let EvalOutcome::Ok { per_pose, .. } = p.evaluate(x) else {
                    panic!("{} failed", r.name)
                };
                let c = p.components(x);
                assert_eq!(per_pose.len(), c.len());
                for (v, f) in per_pose.iter().zip(&c) {
                    assert_eq!(*v, -f);
                }
                let ev = Evaluator::new(p.as_problem());
                assert!(ev.screen(x).is_ok(), "{}: {:?}", r.name, ev.screen(x));
                assert_eq!(p.aggregate().apply(&per_pose), Some(-p.f(x)));
            }
        }
    }

    #[test]
    fn bounds_rule() {
        // |x0 - x*| = 0.25 (half-width 2), 2.5 (5), 5 (10); all exact in binary
        let (lo, hi) = bounds_around(&[1.0, 0.5, 0.0], &[1.25, 3.0, -5.0]);
        assert_eq!(lo, vec![-1.0, -4.5, -10.0]);
        assert_eq!(hi, vec![3.0, 5.5, 10.0]);
    }
}
