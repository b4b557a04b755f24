//! The trust-region step: maximise the model of F inside the trust region, subject to the
//! exact mass cap, the linear constraints and the bounds, by SQP on the models (each QP
//! solved by clarabel, see `optim::qp::solve_minimax_qp`). See `docs/optimiser.md`.
//!
//! With pose models q_p about the centre u_c, the model problem is
//!
//! ```text
//! maximise  phi(d) = aggregate_p q_p(d)
//! s.t.      m(u_c + d) <= m_max,  A (u_c + d) <= b,  0 <= u_c + d <= 1,  ||d|| <= Delta
//! ```
//!
//! From an iterate d_k, the QP in the correction e linearises every near-active pose and
//! the mass and takes its curvature from the Lagrangian,
//!
//! ```text
//! maximise t - e' B e / 2   s.t.  t <= q_p(d_k) + grad q_p(d_k)' e   (near-active p)
//!                                 m_k + grad m_k' e <= m_max,  ...,  ||d_k + e|| <= Delta
//! B = PSD part of ( sum_p lambda_p (-H_p) + mu nabla^2 m ),
//! ```
//!
//! with lambda, mu the multipliers of the previous QP (the first QP takes the previous
//! iteration's). The step is accepted along e by backtracking on phi with the exact
//! constraints restored at every trial (the mass is explicit), so every iterate of the
//! SQP, and so the step returned, is feasible.

#![allow(clippy::needless_range_loop)]

use nalgebra::{DMatrix, SymmetricEigen};

use super::model::Quadratic;
use crate::optim::problem::Aggregate;
use crate::optim::qp::{solve_minimax_qp, MinimaxQp, QpLinear, QpRow};

/// What the subproblem needs of the feasible set, in unit variables.
pub trait Feasible {
    fn mass(&self, u: &[f64]) -> f64;
    fn mass_gradient(&self, u: &[f64]) -> Vec<f64>;
    /// Row-major n x n.
    fn mass_hessian(&self, u: &[f64]) -> Vec<f64>;
    fn mass_max(&self) -> f64;
    /// Linear constraints a'u <= b.
    fn linear(&self) -> &[(Vec<f64>, f64)];
    /// The rows of the explicit nonlinear constraints `g(u) >= 0` at u: value and gradient
    /// in unit variables (`Problem::explicit_rows`). Default: none.
    fn explicit(&self, _u: &[f64]) -> Vec<(f64, Vec<f64>)> {
        vec![]
    }
    /// The nearest feasible point found by exact restoration (mass, linear constraints,
    /// bounds), or None.
    fn restore(&self, u: &[f64]) -> Option<Vec<f64>>;
}

/// Newton-type projection onto {mass <= cap, linear constraints, explicit rows} within the
/// unit box (`docs/optimiser.md`, "Explicit nonlinear constraints"): steps along the gradients of the violated
/// constraints, components blocked by a bound left out. Exact: the result passes `holds`
/// (the evaluator's own test), else None. `broken` tells cheaply (values alone) whether some
/// explicit row is violated; the rows' slopes are asked for only then.
pub fn restore<F: Feasible + ?Sized>(
    feas: &F,
    u: &[f64],
    holds: impl Fn(&[f64]) -> bool,
    broken: impl Fn(&[f64]) -> bool,
) -> Option<Vec<f64>> {
    let n = u.len();
    let mut u: Vec<f64> = u.iter().map(|v| v.clamp(0.0, 1.0)).collect();
    let mmax = feas.mass_max();
    let target = mmax - 1e-10 * mmax.abs();
    let step_along = |u: &mut Vec<f64>, g: &[f64], excess: f64| -> bool {
        let free: Vec<f64> = (0..n)
            .map(|i| {
                if (u[i] <= 0.0 && g[i] > 0.0) || (u[i] >= 1.0 && g[i] < 0.0) {
                    0.0
                } else {
                    g[i]
                }
            })
            .collect();
        let gg: f64 = free.iter().map(|v| v * v).sum();
        if !(gg > 0.0 && gg.is_finite()) {
            return false;
        }
        let t = excess / gg;
        for i in 0..n {
            u[i] = (u[i] - t * free[i]).clamp(0.0, 1.0);
        }
        true
    };
    for _ in 0..40 {
        if holds(&u) {
            return Some(u);
        }
        let mut moved = false;
        let m = feas.mass(&u);
        if m > target {
            let g = feas.mass_gradient(&u);
            moved |= step_along(&mut u, &g, m - target);
        }
        for (a, b) in feas.linear() {
            let v: f64 = a.iter().zip(&u).map(|(x, y)| x * y).sum::<f64>() - b;
            if v > 0.0 {
                moved |= step_along(&mut u, a, v + 1e-12 * (1.0 + b.abs()));
            }
        }
        // The rows' slopes only where a row is broken: a pass that fails on the mass
        // alone (most, with the cap active) would throw them away.
        for (g, grad) in if broken(&u) {
            feas.explicit(&u)
        } else {
            vec![]
        } {
            if g < 0.0 {
                // along +grad g: step_along descends its argument, so pass -grad
                let neg: Vec<f64> = grad.iter().map(|v| -v).collect();
                moved |= step_along(&mut u, &neg, -g + 1e-10);
            }
        }
        if !moved {
            break;
        }
    }
    holds(&u).then_some(u)
}

/// The aggregate's view of the rows: a pose's value is the minimum of its rows (one, or
/// both branches of a crossing pair), F the aggregate of the poses' values; which rows
/// enter the QP.
#[derive(Clone, Debug)]
pub struct RowRule {
    pub aggregate: Aggregate,
    /// Rows within this fraction of |phi| of the deciding value enter the QP.
    pub margin: f64,
    /// The pose of each row (poses numbered from 0, rows of a pose adjacent or not).
    pub pose: Vec<usize>,
}

impl RowRule {
    fn poses(&self) -> usize {
        self.pose.iter().max().map_or(0, |p| p + 1)
    }

    /// Each pose's value: the minimum of its rows.
    fn pose_values(&self, vals: &[f64]) -> Vec<f64> {
        let mut v = vec![f64::INFINITY; self.poses()];
        for (r, &p) in self.pose.iter().enumerate() {
            v[p] = v[p].min(vals[r]);
        }
        v
    }

    pub fn value(&self, vals: &[f64]) -> f64 {
        self.aggregate
            .apply(&self.pose_values(vals))
            .unwrap_or(f64::NEG_INFINITY)
    }

    /// Rows in the QP. Min: rows near phi; Mean: in every pose, the rows near its value;
    /// Quantile: the rows of poses near the quantile value, near their pose's value.
    fn rows(&self, vals: &[f64], phi: f64, forced: &[bool]) -> Vec<usize> {
        let tol = self.margin * phi.abs().max(1e-300);
        let pv = self.pose_values(vals);
        (0..vals.len())
            .filter(|&r| {
                let own = pv[self.pose[r]];
                forced[r]
                    || match self.aggregate {
                        Aggregate::Min => vals[r] <= phi + tol,
                        Aggregate::Mean => vals[r] <= own + tol,
                        Aggregate::Quantile(_) => (own - phi).abs() <= tol && vals[r] <= own + tol,
                    }
            })
            .collect()
    }

    /// The QP's epigraph variables: one per pose for Mean (weight 1/poses), one for all.
    fn epigraph(&self, active: &[usize]) -> (Vec<usize>, Vec<f64>) {
        match self.aggregate {
            Aggregate::Mean if self.poses() > 1 => {
                let np = self.poses();
                (
                    active.iter().map(|&r| self.pose[r]).collect(),
                    vec![1.0 / np as f64; np],
                )
            }
            _ => (vec![], vec![]),
        }
    }
}

/// Settings of the step computation.
#[derive(Clone, Copy, Debug)]
pub struct StepSettings {
    pub sqp_iterations: usize,
    /// Ridge added to B, relative to |phi(0)|.
    pub ridge: f64,
}

#[derive(Clone, Debug)]
pub struct Step {
    /// The step (unit variables), feasible.
    pub d: Vec<f64>,
    /// Model value phi(d) and phi(0).
    pub phi: f64,
    pub phi0: f64,
    /// Per-row multipliers of the last QP (0 for rows that were not in it).
    pub multipliers: Vec<f64>,
    /// Multiplier of the mass row, in the QP's units.
    pub mass_multiplier: f64,
    /// QPs solved and whether any failed.
    pub qps: usize,
    pub qp_error: Option<crate::optim::qp::QpError>,
}

/// PSD part of a symmetric matrix (negative eigenvalues set to zero).
pub fn psd_part(n: usize, a: &[f64]) -> Vec<f64> {
    let m = DMatrix::from_fn(n, n, |i, j| 0.5 * (a[i * n + j] + a[j * n + i]));
    let eig = SymmetricEigen::new(m);
    let mut out = vec![0.0; n * n];
    for (k, &lam) in eig.eigenvalues.iter().enumerate() {
        if lam > 0.0 {
            let v = eig.eigenvectors.column(k);
            for i in 0..n {
                for j in 0..n {
                    out[i * n + j] += lam * v[i] * v[j];
                }
            }
        }
    }
    out
}

/// A black-box constraint's model enters the step's QP where its value less twice the
/// region's reach of its gradient is below this (its values are the problem's, kedopt's
/// relative: 2 % of the floor).
pub const CONSTRAINT_BAND: f64 = 0.02;
/// A step is accepted only where every constraint model is at least `-CONSTRAINT_TOL`.
pub const CONSTRAINT_TOL: f64 = 1e-9;

fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

/// Solve the model problem from d = 0. `rows` are the models of the aggregate's rows (the
/// poses, or a single averaged model for Mean), about the centre `uc`; `prev` are the
/// previous multipliers per row (may be empty), `prev_mu` the mass multiplier. `cons` are the
/// models of the black box's own constraints `c_k >= 0` about `uc`: each enters the QP
/// linearised at the iterate, as the mass does, where its first-order change within the
/// region could bring it near zero ([`CONSTRAINT_BAND`]), and a step is accepted only where
/// every model holds.
#[allow(clippy::too_many_arguments)]
pub fn solve(
    rows: &[Quadratic],
    cons: &[Quadratic],
    rule: &RowRule,
    uc: &[f64],
    radius: f64,
    feas: &dyn Feasible,
    prev: &[f64],
    prev_mu: f64,
    set: StepSettings,
) -> Step {
    let n = uc.len();
    let nrow = rows.len();
    let vals0: Vec<f64> = rows.iter().map(|q| q.c).collect();
    let phi0 = rule.value(&vals0);
    let mean = matches!(rule.aggregate, Aggregate::Mean) && rule.poses() > 1;
    let scale = phi0.abs().max(1e-12);
    let mut lam: Vec<f64> = if prev.len() == nrow && prev.iter().sum::<f64>() > 1e-12 {
        let s: f64 = prev.iter().sum();
        prev.iter().map(|v| v / s).collect()
    } else {
        vec![0.0; nrow]
    };
    let mut mu = prev_mu.max(0.0);
    let forced: Vec<bool> = lam.iter().map(|&l| l > 0.0).collect();
    let mut d = vec![0.0; n];
    let mut vals = vals0.clone();
    let mut phi = phi0;
    let mut out_mult = vec![0.0; nrow];
    let mut out_mu = mu;
    let mut qps = 0;
    let mut qp_error = None;
    for _it in 0..set.sqp_iterations.max(1) {
        let u: Vec<f64> = (0..n).map(|i| uc[i] + d[i]).collect();
        let active = rule.rows(&vals, phi, &forced);
        if lam.iter().all(|&l| l == 0.0) {
            // no multipliers yet: weight the rows that decide phi (for Mean: each pose's
            // lowest row, 1 / poses each)
            let tol = 1e-9 * scale;
            let pv = rule.pose_values(&vals);
            let dec: Vec<usize> = active
                .iter()
                .cloned()
                .filter(|&r| {
                    let target = if mean { pv[rule.pose[r]] } else { phi };
                    (vals[r] - target).abs() <= tol || nrow == 1
                })
                .collect();
            let dec = if dec.is_empty() { active.clone() } else { dec };
            for &p in &dec {
                lam[p] = 1.0 / dec.len() as f64;
            }
        }
        // Lagrangian curvature, in the QP's units (F divided by scale)
        let mut lag = vec![0.0; n * n];
        for &p in &active {
            if lam[p] > 0.0 {
                for k in 0..n * n {
                    lag[k] -= lam[p] * rows[p].h[k] / scale;
                }
            }
        }
        if mu > 0.0 {
            let hm = feas.mass_hessian(&u);
            for k in 0..n * n {
                lag[k] += mu * hm[k];
            }
        }
        let mut b = psd_part(n, &lag);
        for i in 0..n {
            b[i * n + i] += set.ridge;
        }
        // each row relative to the value it competes with (phi, or its pose's for Mean)
        let pv = rule.pose_values(&vals);
        let qrows: Vec<QpRow> = active
            .iter()
            .map(|&r| QpRow {
                c: (vals[r] - if mean { pv[rule.pose[r]] } else { phi }) / scale,
                g: rows[r].gradient(&d).iter().map(|v| v / scale).collect(),
            })
            .collect();
        let (groups, weights) = rule.epigraph(&active);
        let gm = feas.mass_gradient(&u);
        let mslack = (feas.mass_max() - feas.mass(&u)).max(0.0);
        let mut linear = vec![QpLinear { a: gm, b: mslack }];
        for (a, bb) in feas.linear() {
            let au: f64 = a.iter().zip(&u).map(|(x, y)| x * y).sum();
            linear.push(QpLinear {
                a: a.clone(),
                b: (bb - au).max(0.0),
            });
        }
        // the black box's constraints, c + grad' e >= 0 (those that may come near zero)
        for q in cons {
            let c = q.value(&d);
            let g = q.gradient(&d);
            if c - 2.0 * radius * norm(&g) < CONSTRAINT_BAND {
                linear.push(QpLinear {
                    a: g.iter().map(|v| -v).collect(),
                    b: c.max(0.0),
                });
            }
        }
        // g + grad' e >= 0, linearised like the mass
        for (g, grad) in feas.explicit(&u) {
            linear.push(QpLinear {
                a: grad.iter().map(|v| -v).collect(),
                b: g.max(0.0),
            });
        }
        let lo: Vec<f64> = u.iter().map(|v| -v).collect();
        let hi: Vec<f64> = u.iter().map(|v| 1.0 - v).collect();
        qps += 1;
        let sol = match solve_minimax_qp(&MinimaxQp {
            rows: &qrows,
            groups: &groups,
            weights: &weights,
            b: &b,
            linear: &linear,
            lo: &lo,
            hi: &hi,
            d0: &d,
            radius,
        }) {
            Ok(s) => s,
            Err(e) => {
                qp_error = Some(e);
                break;
            }
        };
        let mut new_lam = vec![0.0; nrow];
        for (k, &p) in active.iter().enumerate() {
            new_lam[p] = sol.multipliers[k];
        }
        let new_mu = sol.linear_multipliers[0];
        out_mult.clone_from(&new_lam);
        out_mu = new_mu;
        let pred = sol.t * scale; // linearised gain of phi
        let en = norm(&sol.e);
        if !(pred > 1e-13 * scale) || en <= 1e-12 {
            break;
        }
        // backtracking on the model with exact restoration
        let mut alpha = 1.0;
        let mut accepted = None;
        for _ in 0..8 {
            let ut: Vec<f64> = (0..n).map(|i| u[i] + alpha * sol.e[i]).collect();
            if let Some(ur) = feas.restore(&ut) {
                let dt: Vec<f64> = (0..n).map(|i| ur[i] - uc[i]).collect();
                let vt: Vec<f64> = rows.iter().map(|q| q.value(&dt)).collect();
                let pt = rule.value(&vt);
                let holds = cons.iter().all(|q| q.value(&dt) >= -CONSTRAINT_TOL);
                if holds && pt >= phi + 1e-4 * alpha * pred && pt > phi {
                    accepted = Some((dt, vt, pt));
                    break;
                }
            }
            alpha *= 0.5;
        }
        if std::env::var_os("KEDOPT_SQP_DEBUG").is_some() {
            let line: Vec<String> = [1.0, 0.5, 0.25, 0.125, 0.0625]
                .iter()
                .map(|&a| {
                    let dd: Vec<f64> = (0..n).map(|i| d[i] + a * sol.e[i]).collect();
                    let vv: Vec<f64> = rows.iter().map(|q| q.value(&dd)).collect();
                    let arg = (0..nrow)
                        .min_by(|&x, &y| vv[x].total_cmp(&vv[y]))
                        .unwrap_or(0);
                    format!("a={a}: phi {:.4} (row {arg})", rule.value(&vv))
                })
                .collect();
            eprintln!(
                "  sqp: phi {phi:.4} active {active:?} t*scale {:.4e} |e| {:.3e} mu {:.3e} lam {:?} | {}",
                pred,
                en,
                new_mu,
                active.iter().map(|&p| (p, (new_lam[p] * 1000.0).round() / 1000.0)).collect::<Vec<_>>(),
                line.join("; ")
            );
        }
        let Some((dt, vt, pt)) = accepted else {
            break;
        };
        let gain = pt - phi;
        let total = pt - phi0;
        d = dt;
        vals = vt;
        phi = pt;
        lam = new_lam;
        mu = new_mu;
        // converged: the last iteration added little to what the SQP has gained
        if gain <= 1e-10 * scale || gain <= 1e-3 * total {
            break;
        }
    }
    Step {
        d,
        phi,
        phi0,
        multipliers: out_mult,
        mass_multiplier: out_mu,
        qps,
        qp_error,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    struct Disk {
        lin: Vec<(Vec<f64>, f64)>,
        cap: f64,
    }

    /// mass = |u - (0.5, 0.5)|^2 (a disk around the centre of the box)
    impl Feasible for Disk {
        fn mass(&self, u: &[f64]) -> f64 {
            u.iter().map(|v| (v - 0.5).powi(2)).sum()
        }
        fn mass_gradient(&self, u: &[f64]) -> Vec<f64> {
            u.iter().map(|v| 2.0 * (v - 0.5)).collect()
        }
        fn mass_hessian(&self, u: &[f64]) -> Vec<f64> {
            let n = u.len();
            let mut h = vec![0.0; n * n];
            for i in 0..n {
                h[i * n + i] = 2.0;
            }
            h
        }
        fn mass_max(&self) -> f64 {
            self.cap
        }
        fn linear(&self) -> &[(Vec<f64>, f64)] {
            &self.lin
        }
        fn restore(&self, u: &[f64]) -> Option<Vec<f64>> {
            let mut v: Vec<f64> = u.iter().map(|x| x.clamp(0.0, 1.0)).collect();
            let m = self.mass(&v);
            if m > self.cap {
                let s = (self.cap / m).sqrt() * (1.0 - 1e-12);
                v = v.iter().map(|x| 0.5 + (x - 0.5) * s).collect();
            }
            Some(v)
        }
    }

    fn linear_row(c: f64, g: Vec<f64>) -> Quadratic {
        let n = g.len();
        Quadratic {
            c,
            g,
            h: vec![0.0; n * n],
        }
    }

    /// maximise min(u1, u2) on the disk |u - c|^2 <= r^2 from the centre, ball large: the
    /// optimum is on the diagonal at the disk's edge, u = c + r (1, 1)/sqrt 2 (closed form).
    #[test]
    fn max_min_of_two_planes_on_a_curved_constraint() {
        let feas = Disk {
            lin: vec![],
            cap: 0.04,
        };
        let uc = [0.5, 0.5];
        let rows = vec![
            linear_row(0.5, vec![1.0, 0.0]),
            linear_row(0.5, vec![0.0, 1.0]),
        ];
        let rule = RowRule {
            aggregate: Aggregate::Min,
            margin: 0.05,
            pose: vec![0, 1],
        };
        let s = solve(
            &rows,
            &[],
            &rule,
            &uc,
            0.5,
            &feas,
            &[],
            0.0,
            StepSettings {
                sqp_iterations: 20,
                ridge: 1e-8,
            },
        );
        let want = 0.2 / 2f64.sqrt();
        assert!(
            (s.d[0] - want).abs() < 1e-4 && (s.d[1] - want).abs() < 1e-4,
            "{:?}",
            s
        );
        assert!((s.phi - (0.5 + want)).abs() < 1e-4);
        assert!(feas.mass(&[0.5 + s.d[0], 0.5 + s.d[1]]) <= 0.04 * (1.0 + 1e-9));
        assert!(s.mass_multiplier > 0.0);
    }

    /// A concave quadratic row with its maximiser inside the region: SQP with the row's
    /// Hessian as curvature finds the unconstrained maximiser (Newton in one QP).
    #[test]
    fn concave_model_maximiser_inside_the_region() {
        let feas = Disk {
            lin: vec![],
            cap: 0.2,
        };
        let uc = [0.5, 0.5];
        // q(d) = 1 + 0.2 d1 - 0.1 d2 - (d1^2 + d1 d2 + 2 d2^2): H = -[[2,1],[1,4]]
        let q = Quadratic {
            c: 1.0,
            g: vec![0.2, -0.1],
            h: vec![-2.0, -1.0, -1.0, -4.0],
        };
        // maximiser: H d = -g -> [[2,1],[1,4]] d = [0.2,-0.1] -> d = (0.9/7, -0.4/7)
        let s = solve(
            &[q],
            &[],
            &RowRule {
                aggregate: Aggregate::Min,
                margin: 0.05,
                pose: vec![0],
            },
            &uc,
            0.3,
            &feas,
            &[],
            0.0,
            StepSettings {
                sqp_iterations: 20,
                ridge: 1e-10,
            },
        );
        assert!(
            (s.d[0] - 0.9 / 7.0).abs() < 1e-6 && (s.d[1] + 0.4 / 7.0).abs() < 1e-6,
            "{:?}",
            s.d
        );
    }

    #[test]
    fn psd_part_drops_negative_curvature() {
        // [[1, 2], [2, 1]] has eigenvalues 3 and -1, eigenvectors (1,1)/r2, (1,-1)/r2:
        // its PSD part is 3/2 [[1,1],[1,1]].
        let p = psd_part(2, &[1.0, 2.0, 2.0, 1.0]);
        for v in &p {
            assert!((v - 1.5).abs() < 1e-12, "{p:?}");
        }
    }
}
