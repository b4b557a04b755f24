//! Crossing pairs: the two lowest values of a pose as two smooth branches.
//!
//! Where two modes of a pose cross, f1 = min(a, b) of two smooth branches a, b and has a
//! kink that no quadratic model of f1 fits. Both f1 + f2 = a + b and the signed gap
//! l = a - b are smooth; the evaluation gives f1 and f2, so |l| = f2 - f1 is known at every
//! point and only its sign (which branch is lower there) is not. Given the signs, the
//! branches a = (s + l) / 2 and b = (s - l) / 2 are modelled like any pose and the step's
//! QP sees the kink as the minimum of two smooth rows (`docs/optimiser.md`).
//!
//! The signs come from fitting the squared gap, which is smooth, by the square of a plane,
//! (alpha + gamma' delta)^2 (Levenberg-Marquardt in n + 1 unknowns, weighted towards the
//! centre; a crossing is a smooth hypersurface, locally a plane): each point's sign is the
//! side of the plane it lies on. The fit starts from the previous iteration's signed gap
//! (its value and slope at the centre) or from the squared gap's own slope there. The
//! centre's gap is positive by convention (the lower branch there is b).

#![allow(clippy::needless_range_loop)]

use super::model::{Kkt, Quadratic};
use super::YPoint;
use nalgebra::{DMatrix, DVector};

/// Weights of points at displacements `delta`: 1 / (1 + (|delta| / radius)^2).
fn weights(delta: &[Vec<f64>], radius: f64) -> Vec<f64> {
    delta
        .iter()
        .map(|d| 1.0 / (1.0 + d.iter().map(|x| x * x).sum::<f64>() / (radius * radius)))
        .collect()
}

/// Weighted least squares for x in J x ~ r with a Levenberg-Marquardt damping mu.
fn damped_solve(j: &DMatrix<f64>, r: &DVector<f64>, w: &[f64], mu: f64) -> Option<DVector<f64>> {
    let p = j.ncols();
    let mut wj = j.clone();
    for k in 0..j.nrows() {
        wj.row_mut(k).scale_mut(w[k]);
    }
    let mut jtj = wj.transpose() * j;
    let jtr = wj.transpose() * r;
    for a in 0..p {
        jtj[(a, a)] += mu * (1.0 + jtj[(a, a)]);
    }
    jtj.cholesky().map(|c| c.solve(&jtr))
}

/// Caller-owned buffers of the Gauss-Newton normal equations in n unknowns (no allocation in
/// the Levenberg-Marquardt loop).
struct Normal {
    n: usize,
    /// J' W J, row-major n x n (the lower triangle only is built and used).
    a: Vec<f64>,
    /// J' W r.
    b: Vec<f64>,
    /// Cholesky factor / solution scratch.
    l: Vec<f64>,
    x: Vec<f64>,
}

impl Normal {
    fn new(n: usize) -> Self {
        Normal {
            n,
            a: vec![0.0; n * n],
            b: vec![0.0; n],
            l: vec![0.0; n * n],
            x: vec![0.0; n],
        }
    }

    fn clear(&mut self) {
        self.a.iter_mut().for_each(|v| *v = 0.0);
        self.b.iter_mut().for_each(|v| *v = 0.0);
    }

    /// Add the weighted row `w (j' x - r)^2` with j = `scale` * `dir` (the lower triangle,
    /// which is all the solve reads; its rows are contiguous and vectorise).
    fn add_row(&mut self, w: f64, scale: f64, dir: &[f64], r: f64) {
        let n = self.n;
        let ws = w * scale;
        for i in 0..n {
            let wi = ws * dir[i];
            self.b[i] += wi * r;
            let wii = wi * scale;
            let row = &mut self.a[i * n..i * n + i + 1];
            for (a, d) in row.iter_mut().zip(dir) {
                *a += wii * d;
            }
        }
    }

    /// Solve (A + mu (1 + diag A)) x = b by Cholesky into `self.x`; false if not positive
    /// definite.
    fn solve(&mut self, mu: f64) -> bool {
        let n = self.n;
        let (a, l) = (&self.a, &mut self.l);
        for i in 0..n {
            for j in 0..=i {
                let mut s = a[i * n + j];
                if i == j {
                    s += mu * (1.0 + s);
                }
                for k in 0..j {
                    s -= l[i * n + k] * l[j * n + k];
                }
                if i == j {
                    if !(s > 0.0) {
                        return false;
                    }
                    l[i * n + i] = s.sqrt();
                } else {
                    l[i * n + j] = s / l[j * n + j];
                }
            }
        }
        let x = &mut self.x;
        for i in 0..n {
            let mut s = self.b[i];
            for k in 0..i {
                s -= l[i * n + k] * x[k];
            }
            x[i] = s / l[i * n + i];
        }
        for i in (0..n).rev() {
            let mut s = x[i];
            for k in i + 1..n {
                s -= l[k * n + i] * x[k];
            }
            x[i] = s / l[i * n + i];
        }
        x.iter().all(|v| v.is_finite())
    }
}

/// Signs s_k (+1 or -1) that make s_k gap_k the values of a smooth signed gap, for points
/// at displacements `delta` from the centre (index `centre`, sign +1). `hints`: slopes of
/// the signed gap at the centre to start the fit from (the previous model's, or the
/// gradient of a model of the squared gap over twice the centre's gap); the squared gap's
/// plane is always tried too, and the best fit wins. `radius` weights the points.
pub fn crossing_signs(
    delta: &[Vec<f64>],
    gap: &[f64],
    centre: usize,
    hints: &[&[f64]],
    radius: f64,
) -> Vec<f64> {
    let m = delta.len();
    let plus = vec![1.0; m];
    let Some(n) = delta.first().map(|d| d.len()) else {
        return plus;
    };
    let gmax = gap.iter().cloned().fold(0.0f64, f64::max);
    if m < n + 2 || !(gmax > 0.0) {
        return plus;
    }
    let w = weights(delta, radius);
    let sq: Vec<f64> = gap.iter().map(|g| g * g).collect();
    let gc = gap[centre];
    let tol = 1e-3 * gmax;
    // starts: alpha = the centre's gap, gamma = each hint, and the squared gap's plane
    // (slope 2 alpha gamma)
    let mut starts: Vec<Vec<f64>> = hints
        .iter()
        .filter(|h| h.len() == n && h.iter().all(|v| v.is_finite()))
        .map(|h| {
            let mut t = vec![gc];
            t.extend_from_slice(h);
            t
        })
        .collect();
    if gc > tol {
        let mut j = DMatrix::<f64>::zeros(m, n + 1);
        let mut r = DVector::<f64>::zeros(m);
        for k in 0..m {
            j[(k, 0)] = 1.0;
            for i in 0..n {
                j[(k, 1 + i)] = delta[k][i];
            }
            r[k] = sq[k];
        }
        if let Some(x) = damped_solve(&j, &r, &w, 1e-12) {
            let mut t = vec![gc];
            t.extend((0..n).map(|i| x[1 + i] / (2.0 * gc)));
            starts.push(t);
        }
    }
    if starts.is_empty() {
        return plus; // at a crossing with no history: nothing to orient by
    }
    // the first start (the previous model's slope, when there is one) already puts every
    // point clearly on the positive side: no crossing in the set, no fit needed
    if !hints.is_empty() {
        let t = &starts[0];
        let clear = (0..m).all(|k| {
            let l = gc + (0..n).map(|i| t[1 + i] * delta[k][i]).sum::<f64>();
            l > 0.0 && (l - gap[k]).abs() <= 0.2 * gap[k]
        });
        if clear {
            return plus;
        }
    }
    // the plane passes through the centre's gap exactly (the centre is a data point): only
    // gamma is fitted
    let plane = |t: &[f64], d: &[f64]| gc + (0..n).map(|i| t[1 + i] * d[i]).sum::<f64>();
    let sides = |t: &[f64]| -> Vec<bool> { (0..m).map(|k| plane(t, &delta[k]) < -tol).collect() };
    // the plane's values at the points, and the weighted cost of its square against the
    // squared gaps from them: each trial values the plane once (for its cost, then its normal
    // equations and its sides)
    let plane_at = |t: &[f64], l: &mut [f64]| {
        for (lk, d) in l.iter_mut().zip(delta) {
            *lk = plane(t, d);
        }
    };
    let cost_of =
        |l: &[f64]| -> f64 { (0..m).map(|k| w[k] * (l[k].powi(2) - sq[k]).powi(2)).sum() };
    let mut normal = Normal::new(n);
    let (mut lc, mut lt) = (vec![0.0; m], vec![0.0; m]);
    let mut fit = |mut theta: Vec<f64>| -> (Vec<f64>, f64) {
        plane_at(&theta, &mut lc);
        let mut c = cost_of(&lc);
        let mut mu = 1e-3;
        let mut last: Vec<bool> = lc.iter().map(|&l| l < -tol).collect();
        let mut same = 0;
        // the normal equations depend on theta only: rebuilt after an accepted step, reused
        // with a larger damping after a refused one
        let mut stale = true;
        let mut trial = theta.clone();
        for _ in 0..30 {
            crate::optim::work::add(crate::optim::work::Work::SignIteration, 1);
            if stale {
                normal.clear();
                for k in 0..m {
                    let l = lc[k];
                    normal.add_row(w[k], 2.0 * l, &delta[k], sq[k] - l * l);
                }
                stale = false;
            }
            if !normal.solve(mu) {
                break;
            }
            trial.copy_from_slice(&theta);
            for i in 0..n {
                trial[1 + i] += normal.x[i];
            }
            plane_at(&trial, &mut lt);
            let ct = cost_of(&lt);
            if ct < c {
                let rel = (c - ct) / c.max(1e-300);
                std::mem::swap(&mut theta, &mut trial);
                std::mem::swap(&mut lc, &mut lt);
                c = ct;
                mu = (mu * 0.3).max(1e-12);
                stale = true;
                // the signs, not the plane, are wanted: stop once they have settled
                let settled = lc.iter().zip(&last).all(|(&l, &s)| (l < -tol) == s);
                same = if settled { same + 1 } else { 0 };
                if !settled {
                    for (s, &l) in last.iter_mut().zip(lc.iter()) {
                        *s = l < -tol;
                    }
                }
                if rel < 1e-10 || (same >= 3 && rel < 1e-4) {
                    break;
                }
            } else {
                mu *= 10.0;
                if mu > 1e8 {
                    break;
                }
            }
        }
        (theta, c)
    };
    // the starts in order (the previous model's slope first); stop at a fit within a
    // thousandth of the squared gaps' size
    let size: f64 = (0..m).map(|k| w[k] * sq[k] * sq[k]).sum();
    let mut theta = Vec::new();
    let mut best = f64::INFINITY;
    for t0 in starts {
        // a start that already puts every point on the side the best fit does is in that
        // fit's basin: fitting it again would only find the same signs
        if !theta.is_empty() && sides(&t0) == sides(&theta) {
            continue;
        }
        crate::optim::work::add(crate::optim::work::Work::SignFit, 1);
        let (t, c) = fit(t0);
        if c < best {
            best = c;
            theta = t;
        }
        if best <= 1e-6 * size {
            break;
        }
    }
    // orient: the centre on the positive side
    let sc = if plane(&theta, &delta[centre]) < 0.0 {
        -1.0
    } else {
        1.0
    };
    (0..m)
        .map(|k| {
            let l = sc * plane(&theta, &delta[k]);
            if k == centre || l >= -tol || gap[k] <= tol {
                1.0
            } else {
                -1.0
            }
        })
        .collect()
}

/// Whether a prior signed gap (the previous iteration's model at the points) explains the
/// gaps: at every point whose gap is not negligible (above a thousandth of the largest) its
/// magnitude is within a fifth of the gap. Its signs are then those a fit would find.
pub fn prior_explains(prior: &[f64], gap: &[f64]) -> bool {
    let gmax = gap.iter().cloned().fold(0.0f64, f64::max);
    if !(gmax > 0.0) {
        return false;
    }
    let tol = 1e-3 * gmax;
    prior
        .iter()
        .zip(gap)
        .all(|(l, g)| *g <= tol || (l.abs() - g).abs() <= 0.2 * g)
}

/// Signs in the previous model's naming of the branches: a point whose previous signed gap
/// is clearly one side (at least a quarter of its gap; every point the previous model
/// interpolated is) keeps that side; the others (new points, or points the old model put on
/// the crossing) take the fitted sides, oriented to agree with the kept ones. Established
/// points are never flipped: the least-change update of the signed gap then only has to
/// absorb the new points.
pub fn keep_prior_sides(prior: &[f64], gap: &[f64], fitted: &[f64]) -> Vec<f64> {
    let gmax = gap.iter().cloned().fold(0.0f64, f64::max);
    let tol = 1e-3 * gmax;
    let clear: Vec<bool> = (0..gap.len())
        .map(|k| gap[k] > tol && prior[k].abs() >= 0.25 * gap[k])
        .collect();
    let agree: f64 = (0..gap.len())
        .filter(|&k| clear[k])
        .map(|k| prior[k].signum() * fitted[k] * gap[k])
        .sum();
    let orient = if agree < 0.0 { -1.0 } else { 1.0 };
    (0..gap.len())
        .map(|k| {
            if clear[k] {
                prior[k].signum()
            } else {
                orient * fitted[k]
            }
        })
        .collect()
}

/// A pose's modelled pair: the pose and its signed gap at the set's points.
pub(super) type PairFit = (usize, Vec<f64>);

/// A pose's previous signed gap, moved to this centre: the model and its values at the
/// set's points (its column of [`Kkt::values_at_points`]).
#[derive(Clone, Debug)]
pub(super) struct PriorGap<'a> {
    pub(super) model: &'a Quadratic,
    pub(super) at_points: &'a [f64],
}

/// The sides of every pose's signed gap at the points of the set `y` about its point `centre`
/// (`delta`: the points less the centre, `radius`: the farthest), for
/// [`super::RunState::fit`]: every pose's sum and signed gap are modelled (so that a pose has
/// their curvature in memory when it comes to a crossing); only the candidates' sides are
/// fitted, the others keep the previous model's sides. `prev`: per pose, its previous signed
/// gap moved to this centre, where it had one. Also which poses are candidates (near a
/// crossing).
#[allow(clippy::too_many_arguments)]
pub(super) fn pair_sides(
    y: &[YPoint],
    centre: usize,
    kkt: &Kkt,
    prev: &[Option<PriorGap>],
    delta: &[Vec<f64>],
    radius: f64,
    mode_gap: f64,
    mean: bool,
) -> (Vec<PairFit>, Vec<bool>) {
    let npose = y[0].vals.len();
    let m = y.len();
    let mut crossing = vec![false; npose];
    // poses that may decide a step (within mode_gap of F at the centre) whose two
    // values come within mode_gap of each other somewhere in the set
    // (for Mean every pose counts)
    let fc = y[centre].f;
    let cands: Vec<usize> = (0..npose)
        .filter(|&p| mean || y[centre].vals[p] <= fc + mode_gap * fc.abs())
        .filter(|&p| {
            y.iter()
                .any(|q| q.second[p] - q.vals[p] <= mode_gap * q.vals[p].abs())
        })
        .collect();
    let gaps: Vec<Vec<f64>> = y
        .iter()
        .map(|q| {
            cands
                .iter()
                .map(|&p| (q.second[p] - q.vals[p]).max(0.0))
                .collect()
        })
        .collect();
    // slopes of the squared gaps at the centre (minimum Frobenius norm models): one
    // hint for the sides of each crossing
    let sq: Vec<Vec<f64>> = gaps
        .iter()
        .map(|g| g.iter().map(|v| v * v).collect())
        .collect();
    let sq_models = if cands.is_empty() {
        vec![]
    } else {
        kkt.fit(&sq, None)
    };
    // independent per pose: in parallel (the results are collected in pose order, so
    // bit for bit the same for any thread count)
    use rayon::prelude::*;
    for &p in &cands {
        crossing[p] = true;
    }
    let slot: Vec<Option<usize>> = (0..npose)
        .map(|p| cands.iter().position(|&c| c == p))
        .collect();
    let paired = (0..npose)
        .into_par_iter()
        .map(|p| {
            let gap: Vec<f64> = y
                .iter()
                .map(|q| (q.second[p] - q.vals[p]).max(0.0))
                .collect();
            // the previous signed gap at the points (moved to this centre)
            let prior: Option<&[f64]> = prev[p].as_ref().map(|g| g.at_points);
            let Some(j) = slot[p] else {
                // far from any crossing: the sides the previous model gave, or all on
                // the centre's
                let plus = vec![1.0; m];
                let signs = match prior {
                    Some(prior) => keep_prior_sides(prior, &gap, &plus),
                    None => plus,
                };
                let signed: Vec<f64> = (0..m).map(|k| signs[k] * gap[k]).collect();
                return (p, signed);
            };
            // warm start: where the previous signed gap (moved to this centre) still
            // explains every point's gap to within a fifth, its sides are the fit's
            // answer and no fit is needed
            if let Some(prior) = prior {
                if prior_explains(prior, &gap) {
                    let signed: Vec<f64> = (0..m)
                        .map(|k| if prior[k] < 0.0 { -gap[k] } else { gap[k] })
                        .collect();
                    return (p, signed);
                }
            }
            let mut hints: Vec<Vec<f64>> = Vec::new();
            if let Some(PriorGap { model: lq, .. }) = &prev[p] {
                // the fit puts the centre on the positive side
                let sign = if lq.c < 0.0 { -1.0 } else { 1.0 };
                hints.push(lq.g.iter().map(|v| sign * v).collect());
            }
            if gap[centre] > 0.0 {
                hints.push(
                    sq_models[j]
                        .g
                        .iter()
                        .map(|v| v / (2.0 * gap[centre]))
                        .collect(),
                );
            }
            let hr: Vec<&[f64]> = hints.iter().map(|h| &h[..]).collect();
            let fitted = crossing_signs(&delta, &gap, centre, &hr, radius);
            // keep the previous model's naming of the branches as a whole (the
            // centre's side is no guide where the centre sits on the crossing), so
            // that the least-change update compares like with like. Flipping the set
            // as a whole, not point by point, keeps the fit's partition of the set:
            // on the solvers study's five starts, point-by-point sides took a median
            // 169 evaluations to 99 % of the optimum, the whole-set flip 119.
            let mut signed: Vec<f64> = (0..m).map(|k| fitted[k] * gap[k]).collect();
            if let Some(prior) = prior {
                let agree: f64 = (0..m).map(|k| prior[k] * signed[k]).sum();
                if agree < 0.0 {
                    signed.iter_mut().for_each(|v| *v = -*v);
                }
            }
            (p, signed)
        })
        .collect();
    (paired, crossing)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// Two smooth branches a = 1 + x1 + 0.2 x3^2, b = 1.05 - x1 + x2 crossing on a curved
    /// surface through the sample: only f1 = min, f2 = max are seen. The recovered signs
    /// must give back b - a (positive at the centre, the convention) at every point whose
    /// gap is not small (above a fifth of the centre's).
    #[test]
    fn signs_recover_the_branch_difference_across_a_crossing() {
        let n = 4;
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let a = |x: &[f64]| 1.0 + x[0] + 0.2 * x[2] * x[2];
        let b = |x: &[f64]| 1.05 - x[0] + x[1];
        for trial in 0..20 {
            let mut delta = vec![vec![0.0; n]];
            for _ in 0..2 * n {
                delta.push((0..n).map(|_| 0.1 * (rng.random::<f64>() - 0.5)).collect());
            }
            let gap: Vec<f64> = delta.iter().map(|d| (a(d) - b(d)).abs()).collect();
            // the centre has a < b (gap 0.05): the signed gap, positive there, is b - a
            // the hint: the gradient of a minimum Frobenius norm model of the squared gap
            let kkt = crate::optim::trust_region::model::Kkt::new(&delta, &vec![0.0; n]).unwrap();
            let sq: Vec<Vec<f64>> = gap.iter().map(|g| vec![g * g]).collect();
            let dq = kkt.fit(&sq, None);
            let hint: Vec<f64> = dq[0].g.iter().map(|v| v / (2.0 * gap[0])).collect();
            let s = crossing_signs(&delta, &gap, 0, &[&hint], 0.05);
            for (k, d) in delta.iter().enumerate() {
                let want = b(d) - a(d);
                // points this close to the crossing may fall on either side of the fitted
                // plane (the true surface is curved); their sign changes the model little
                if want.abs() > 0.01 {
                    assert_eq!(s[k] * gap[k] > 0.0, want > 0.0, "trial {trial} point {k}: want {want} gaps {gap:?} signs {s:?} delta {delta:?}");
                }
            }
        }
    }

    /// No crossing: a gap that stays positive keeps every sign.
    #[test]
    fn a_positive_smooth_gap_keeps_all_signs() {
        let n = 3;
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let mut delta = vec![vec![0.0; n]];
        for _ in 0..2 * n {
            delta.push((0..n).map(|_| 0.2 * (rng.random::<f64>() - 0.5)).collect());
        }
        let gap: Vec<f64> = delta
            .iter()
            .map(|d| 0.3 + d[0] + 2.0 * d[1] * d[1])
            .collect();
        assert!(gap.iter().all(|&g| g > 0.0));
        let s = crossing_signs(&delta, &gap, 0, &[], 0.1);
        assert!(s.iter().all(|&v| v == 1.0), "{s:?}");
    }

    /// Points the previous model put clearly on one side keep it; a new point takes the
    /// fitted side, oriented to agree with the kept ones.
    #[test]
    fn established_sides_are_kept_and_new_points_oriented() {
        let gap = [0.1, 0.2, 0.05, 0.3];
        // previous model: points 0-2 clearly placed (0 and 2 negative), point 3 new (the
        // model put it on the crossing)
        let prior = [-0.1, 0.2, -0.05, 0.01];
        // the fit names the branches the other way round and puts point 3 with point 1
        let fitted = [1.0, -1.0, 1.0, -1.0];
        assert_eq!(
            keep_prior_sides(&prior, &gap, &fitted),
            vec![-1.0, 1.0, -1.0, 1.0]
        );
    }

    /// A prior that is the signed gap itself explains the gaps (its signs are the answer); a
    /// prior off by more than a fifth at one point does not, nor does any prior of gaps that
    /// are all zero. Closed form: l = x1 - 0.5 x2 at five points.
    #[test]
    fn a_prior_explains_the_gaps_only_where_it_matches_them() {
        let l = [0.05, 0.1, -0.1, -0.05, 0.02];
        let gap: Vec<f64> = l.iter().map(|v: &f64| v.abs()).collect();
        assert!(prior_explains(&l, &gap));
        // within a fifth everywhere, signs of either kind
        let close = [0.045, 0.11, -0.09, -0.055, 0.017];
        assert!(prior_explains(&close, &gap));
        let mut off = l;
        off[2] = -0.07; // 30 % short
        assert!(!prior_explains(&off, &gap));
        assert!(!prior_explains(&l, &[0.0; 5]));
        // a negligible gap (below a thousandth of the largest) is not judged
        let mut tiny = gap.clone();
        tiny[4] = 1e-5;
        let mut wild = l;
        wild[4] = 0.5;
        assert!(prior_explains(&wild, &tiny));
    }

    /// At a crossing with a prior (last iteration's signed gap) the prior orients the plane.
    #[test]
    fn the_prior_orients_a_set_centred_on_the_crossing() {
        let delta = vec![
            vec![0.0, 0.0],
            vec![0.1, 0.0],
            vec![-0.1, 0.0],
            vec![0.0, 0.1],
            vec![0.0, -0.1],
        ];
        // signed gap l = x1 - 0.5 x2 through the centre (gap 0 there)
        let l: Vec<f64> = delta.iter().map(|d| d[0] - 0.5 * d[1]).collect();
        let gap: Vec<f64> = l.iter().map(|v| v.abs()).collect();
        assert!(crossing_signs(&delta, &gap, 0, &[], 0.1)
            .iter()
            .all(|&v| v == 1.0));
        // the prior: slope (1, -0.5) at the centre
        let s = crossing_signs(&delta, &gap, 0, &[&[1.0, -0.5]], 0.1);
        for k in 1..5 {
            assert_eq!(s[k], l[k].signum(), "{s:?}");
        }
    }
}
