//! Quadratic models of every pose from ONE interpolation set, by Powell's least-change
//! (minimum Frobenius norm) interpolation (NEWUOA: Powell 2004, "Least Frobenius norm
//! updating of quadratic models that satisfy interpolation conditions", Math. Prog. 100;
//! BOBYQA: Powell 2009, Cambridge report NA2009/06). See `docs/optimiser.md`.
//!
//! Given m points y_k (n + 2 <= m <= (n+1)(n+2)/2) with values f_k and a previous model
//! Q_old, the new model Q = Q_old + D interpolates (Q(y_k) = f_k) and its Hessian change
//! minimises ||nabla^2 D||_F. With s_k = (y_k - base) / scale the correction solves the KKT
//! system (Powell 2004, Eq. 2.7)
//!
//! ```text
//! W [lambda; c; g] = [f - Q_old(y); 0; 0],   W = [A  E'; E  0],
//! A_jk = (s_j' s_k)^2 / 2,   E = [1 ... 1; s_1 ... s_m],
//! D(s) = c + g's + s' (sum_k lambda_k s_k s_k') s / 2.
//! ```
//!
//! W depends only on the points, so one factorisation serves every pose (a right-hand side
//! each). Here W is inverted afresh each iteration (53 x 53 for n = 17, 2n + 1 points: tens
//! of microseconds), so every iteration is the "rebuild" Powell's updating formulas need now
//! and then for numerical safety; the curvature memory lives in Q_old, not in W^-1. The
//! same inverse H = W^-1 gives the Lagrange functions (its columns) and Powell's
//! denominators `sigma_k = alpha_k beta + tau_k^2` used to choose which point a new one
//! replaces (Powell 2004, Eq. 4.12).

#![allow(clippy::needless_range_loop)]

use nalgebra::{DMatrix, DVector};

/// q(u) = c + g'(u - base) + (u - base)' H (u - base) / 2 in unit variables; `h` row-major.
#[derive(Clone, Debug, PartialEq)]
pub struct Quadratic {
    pub c: f64,
    pub g: Vec<f64>,
    pub h: Vec<f64>,
}

impl Quadratic {
    pub fn zero(n: usize) -> Self {
        Quadratic {
            c: 0.0,
            g: vec![0.0; n],
            h: vec![0.0; n * n],
        }
    }

    pub fn dim(&self) -> usize {
        self.g.len()
    }

    /// H d.
    pub fn hess_times(&self, d: &[f64]) -> Vec<f64> {
        let n = self.dim();
        (0..n)
            .map(|i| {
                let row = &self.h[i * n..(i + 1) * n];
                row.iter().zip(d).map(|(a, b)| a * b).sum()
            })
            .collect()
    }

    /// Value at displacement d from the base.
    pub fn value(&self, d: &[f64]) -> f64 {
        // the arithmetic of `c + d'(g + H d / 2)` with `hess_times`, without its vector: the
        // same bits, no allocation (models are valued in the solver's inner loops)
        let n = self.dim();
        let mut v = self.c;
        for i in 0..n {
            let row = &self.h[i * n..(i + 1) * n];
            let hd: f64 = row.iter().zip(d).map(|(a, b)| a * b).sum();
            v += d[i] * (self.g[i] + 0.5 * hd);
        }
        v
    }

    /// Gradient at displacement d from the base.
    pub fn gradient(&self, d: &[f64]) -> Vec<f64> {
        let hd = self.hess_times(d);
        self.g.iter().zip(&hd).map(|(a, b)| a + b).collect()
    }

    /// The same function expressed about `base + shift`.
    pub fn shifted(&self, shift: &[f64]) -> Quadratic {
        Quadratic {
            c: self.value(shift),
            g: self.gradient(shift),
            h: self.h.clone(),
        }
    }

    /// Weighted sum of quadratics (all about the same base).
    pub fn combination(parts: &[(&Quadratic, f64)]) -> Quadratic {
        let n = parts.first().map_or(0, |p| p.0.dim());
        let mut q = Quadratic::zero(n);
        for (p, w) in parts {
            q.c += w * p.c;
            for i in 0..n {
                q.g[i] += w * p.g[i];
            }
            for i in 0..n * n {
                q.h[i] += w * p.h[i];
            }
        }
        q
    }
}

/// The inverse KKT matrix of an interpolation set about a base point.
#[derive(Clone, Debug)]
pub struct Kkt {
    n: usize,
    m: usize,
    base: Vec<f64>,
    scale: f64,
    /// Scaled displacements s_k, one row per point (m x n).
    s: DMatrix<f64>,
    /// H = W^-1, (m + n + 1) square.
    winv: DMatrix<f64>,
    /// vec(s_k s_k') ([`Kkt::outer_products`]) and its upper triangle's columns
    /// ([`Kkt::upper_products`]), made once when a fit or the values at the points first
    /// need them (geometry alone never does).
    products: std::sync::OnceLock<(DMatrix<f64>, DMatrix<f64>)>,
}

/// Why a KKT matrix could not be built.
#[derive(Clone, Debug, PartialEq)]
pub enum KktError {
    /// The points do not determine a model (e.g. two coincide, or all lie in a hyperplane).
    Singular,
}

impl Kkt {
    /// The inverse KKT matrix of `points` (unit variables) about `base`. The displacements
    /// are scaled by the largest one so that W is well scaled whatever the radius.
    pub fn new(points: &[Vec<f64>], base: &[f64]) -> Result<Kkt, KktError> {
        let n = base.len();
        let m = points.len();
        let mut s = DMatrix::<f64>::zeros(m, n);
        let mut scale = 0.0f64;
        for y in points {
            let d: f64 = (0..n).map(|i| (y[i] - base[i]).powi(2)).sum::<f64>().sqrt();
            scale = scale.max(d);
        }
        if scale <= 0.0 || !scale.is_finite() {
            return Err(KktError::Singular);
        }
        for (k, y) in points.iter().enumerate() {
            for i in 0..n {
                s[(k, i)] = (y[i] - base[i]) / scale;
            }
        }
        let dim = m + n + 1;
        let mut w = DMatrix::<f64>::zeros(dim, dim);
        let gram = &s * s.transpose();
        for j in 0..m {
            for k in 0..m {
                w[(j, k)] = 0.5 * gram[(j, k)] * gram[(j, k)];
            }
            w[(j, m)] = 1.0;
            w[(m, j)] = 1.0;
            for i in 0..n {
                w[(j, m + 1 + i)] = s[(j, i)];
                w[(m + 1 + i, j)] = s[(j, i)];
            }
        }
        let winv = w.clone().lu().try_inverse().ok_or(KktError::Singular)?;
        // LU without a rank test can return a useless inverse of a nearly singular W:
        // check the residual of W H = I.
        let resid = (&w * &winv - DMatrix::<f64>::identity(dim, dim)).amax();
        if !resid.is_finite() || resid > 1e-8 {
            return Err(KktError::Singular);
        }
        Ok(Kkt {
            n,
            m,
            base: base.to_vec(),
            scale,
            s,
            winv,
            products: std::sync::OnceLock::new(),
        })
    }

    pub fn base(&self) -> &[f64] {
        &self.base
    }

    pub fn points(&self) -> usize {
        self.m
    }

    /// Powell's w(x): [(s_j' s)^2 / 2; 1; s] for the scaled displacement s of u.
    fn w_vector(&self, u: &[f64]) -> (DVector<f64>, f64) {
        let (n, m) = (self.n, self.m);
        let s: Vec<f64> = (0..n).map(|i| (u[i] - self.base[i]) / self.scale).collect();
        let mut w = DVector::<f64>::zeros(m + n + 1);
        for j in 0..m {
            let dot: f64 = (0..n).map(|i| self.s[(j, i)] * s[i]).sum();
            w[j] = 0.5 * dot * dot;
        }
        w[m] = 1.0;
        for i in 0..n {
            w[m + 1 + i] = s[i];
        }
        let ss: f64 = s.iter().map(|v| v * v).sum();
        (w, ss)
    }

    /// The values at u of all m Lagrange functions (minimum Frobenius norm ones).
    pub fn lagrange_values(&self, u: &[f64]) -> Vec<f64> {
        let (w, _) = self.w_vector(u);
        let hw = &self.winv * w;
        hw.as_slice()[..self.m].to_vec()
    }

    /// Powell's denominators `sigma_k = alpha_k beta + tau_k^2` for replacing point k by u
    /// (Powell 2004, Eq. 4.12; the updated W stays nonsingular iff sigma_k != 0, and a large
    /// |sigma_k| keeps it well conditioned), with the Lagrange values tau.
    pub fn denominators(&self, u: &[f64]) -> (Vec<f64>, Vec<f64>) {
        let (w, ss) = self.w_vector(u);
        let hw = &self.winv * &w;
        let beta = 0.5 * ss * ss - w.dot(&hw);
        let tau: Vec<f64> = hw.as_slice()[..self.m].to_vec();
        let sigma = (0..self.m)
            .map(|k| self.winv[(k, k)] * beta + tau[k] * tau[k])
            .collect();
        (sigma, tau)
    }

    /// Lagrange function k as a quadratic about the base.
    pub fn lagrange(&self, k: usize) -> Quadratic {
        let col: Vec<f64> = (0..self.m + self.n + 1)
            .map(|r| self.winv[(r, k)])
            .collect();
        self.correction(&col)
    }

    /// The quadratic D(s) of a KKT solution [lambda; c; g] (scaled back to unit variables).
    fn correction(&self, sol: &[f64]) -> Quadratic {
        let (n, m) = (self.n, self.m);
        let c = sol[m];
        let g: Vec<f64> = (0..n).map(|i| sol[m + 1 + i] / self.scale).collect();
        // H = S' diag(lambda) S / scale^2
        let sc2 = self.scale * self.scale;
        let mut ls = self.s.clone();
        for k in 0..m {
            ls.row_mut(k).scale_mut(sol[k] / sc2);
        }
        let hm = self.s.transpose() * ls;
        let mut h = vec![0.0; n * n];
        for i in 0..n {
            for j in 0..n {
                h[i * n + j] = hm[(i, j)];
            }
        }
        Quadratic { c, g, h }
    }

    /// Least-change models of every pose: `values[k][p]` is pose p's value at point k;
    /// `old[p]` (about this base) is the previous model, `None` for the minimum Frobenius
    /// norm model itself. Every returned model interpolates its pose's values.
    pub fn fit(&self, values: &[Vec<f64>], old: Option<&[Quadratic]>) -> Vec<Quadratic> {
        let at = old.map(|o| self.values_at_points(o));
        self.fit_given(values, old.zip(at.as_ref()))
    }

    /// [`Kkt::fit`] with the old models' values at the points already known
    /// ([`Kkt::values_at_points`]; the same bits as computing them here).
    pub fn fit_with_values_at_points(
        &self,
        values: &[Vec<f64>],
        old: &[Quadratic],
        at: &DMatrix<f64>,
    ) -> Vec<Quadratic> {
        self.fit_given(values, Some((old, at)))
    }

    /// The outer products and their upper triangle (the field `products`).
    fn products(&self) -> &(DMatrix<f64>, DMatrix<f64>) {
        self.products.get_or_init(|| {
            let ss = self.outer_products();
            let upper = self.upper_products(&ss);
            (ss, upper)
        })
    }

    fn fit_given(
        &self,
        values: &[Vec<f64>],
        old: Option<(&[Quadratic], &DMatrix<f64>)>,
    ) -> Vec<Quadratic> {
        let npose = values.first().map_or(0, |v| v.len());
        let upper = &self.products().1;
        // The poses' models are independent: two halves on two threads. A product's entry
        // sums over the same inner index in the same order whatever the other dimension's
        // extent (matrixmultiply blocks only the inner one by its own size), so the halves
        // have the bits of one product over all poses (tested).
        if npose >= FIT_SPLIT {
            let mid = npose / 2;
            let (mut a, b) = rayon::join(
                || self.fit_poses(upper, values, old, 0..mid),
                || self.fit_poses(upper, values, old, mid..npose),
            );
            a.extend(b);
            a
        } else {
            self.fit_poses(upper, values, old, 0..npose)
        }
    }

    /// The values of the quadratics `q` (about this base) at the set's points, one column
    /// each (m x q.len()): `c + g'd_k + d_k' H d_k / 2` with d_k = scale s_k, as matrix
    /// products over all of them (in two halves on two threads from [`FIT_SPLIT`] columns;
    /// the same bits, as in [`Kkt::fit`]).
    pub fn values_at_points(&self, q: &[Quadratic]) -> DMatrix<f64> {
        let ss = &self.products().0;
        if q.len() >= FIT_SPLIT {
            let mid = q.len() / 2;
            let (a, b) = rayon::join(
                || self.values_of(ss, &q[..mid]),
                || self.values_of(ss, &q[mid..]),
            );
            let mut out = DMatrix::<f64>::zeros(self.m, q.len());
            out.columns_mut(0, mid).copy_from(&a);
            out.columns_mut(mid, q.len() - mid).copy_from(&b);
            out
        } else {
            self.values_of(ss, q)
        }
    }

    fn values_of(&self, ss: &DMatrix<f64>, o: &[Quadratic]) -> DMatrix<f64> {
        let (n, m) = (self.n, self.m);
        let nn = n * n;
        let np = o.len();
        // q(d_k) = c + g'd_k + d_k' H d_k / 2 with d_k = scale s_k
        let sc = self.scale;
        let mut g = DMatrix::<f64>::zeros(n, np);
        let mut h = DMatrix::<f64>::zeros(nn, np);
        for (p, q) in o.iter().enumerate() {
            for i in 0..n {
                g[(i, p)] = q.g[i];
            }
            for (r, v) in q.h.iter().enumerate() {
                h[(r, p)] = *v;
            }
        }
        let lin = &self.s * g * sc;
        let quad = ss * h * (0.5 * sc * sc);
        let mut out = DMatrix::<f64>::zeros(m, np);
        for k in 0..m {
            for p in 0..np {
                out[(k, p)] = o[p].c + lin[(k, p)] + quad[(k, p)];
            }
        }
        out
    }

    /// vec(s_k s_k'), one row per point (the scaled displacements): the old models'
    /// curvature terms at the points and the corrections' Hessians are each one matrix
    /// product with it over the poses.
    fn outer_products(&self) -> DMatrix<f64> {
        let n = self.n;
        let mut ss = DMatrix::<f64>::zeros(self.m, n * n);
        for k in 0..self.m {
            for i in 0..n {
                let si = self.s[(k, i)];
                for j in 0..n {
                    ss[(k, i * n + j)] = si * self.s[(k, j)];
                }
            }
        }
        ss
    }

    /// The columns of `ss` ([`Kkt::outer_products`]) of the upper triangle, (i, j >= i) row
    /// by row. Column (i, j) of `ss` is s_i s_j and column (j, i) is s_j s_i, the same bits,
    /// so a product with these columns gives each Hessian entry once, with the bits the full
    /// product gives both (the corrections' Hessians in half the work).
    fn upper_products(&self, ss: &DMatrix<f64>) -> DMatrix<f64> {
        let n = self.n;
        let mut u = DMatrix::<f64>::zeros(self.m, n * (n + 1) / 2);
        let mut c = 0;
        for i in 0..n {
            for j in i..n {
                u.set_column(c, &ss.column(i * n + j));
                c += 1;
            }
        }
        u
    }

    /// [`Kkt::fit`] for the poses in `poses` (`upper`: [`Kkt::upper_products`]; `old`: the
    /// old models and their values at the points).
    fn fit_poses(
        &self,
        upper: &DMatrix<f64>,
        values: &[Vec<f64>],
        old: Option<(&[Quadratic], &DMatrix<f64>)>,
        poses: std::ops::Range<usize>,
    ) -> Vec<Quadratic> {
        let (n, m) = (self.n, self.m);
        let nn = n * n;
        let (p0, np) = (poses.start, poses.len());
        let mut rhs = DMatrix::<f64>::zeros(m, np);
        for k in 0..m {
            for p in 0..np {
                rhs[(k, p)] = values[k][p0 + p];
            }
        }
        if let Some((_, at)) = old {
            for k in 0..m {
                for p in 0..np {
                    rhs[(k, p)] -= at[(k, p0 + p)];
                }
            }
        }
        let old = old.map(|(o, _)| &o[p0..p0 + np]);
        let coef = self.winv.columns(0, m) * rhs;
        // H_p = S' diag(lambda_p) S / scale^2, all poses at once
        let lam = coef.rows(0, m).transpose() * (1.0 / (self.scale * self.scale));
        let hs = lam * upper;
        (0..np)
            .map(|p| {
                let mut h = vec![0.0; nn];
                let mut c = 0;
                for i in 0..n {
                    for j in i..n {
                        let v = hs[(p, c)];
                        h[i * n + j] = v;
                        h[j * n + i] = v;
                        c += 1;
                    }
                }
                let mut q = Quadratic {
                    c: coef[(m, p)],
                    g: (0..n).map(|i| coef[(m + 1 + i, p)] / self.scale).collect(),
                    h,
                };
                if let Some(o) = old {
                    q.c += o[p].c;
                    for i in 0..n {
                        q.g[i] += o[p].g[i];
                    }
                    for (a, b) in q.h.iter_mut().zip(&o[p].h) {
                        *a += b;
                    }
                }
                q
            })
            .collect()
    }
}

/// Poses from which [`Kkt::fit`] splits its work over two threads.
const FIT_SPLIT: usize = 32;

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn random_points(n: usize, m: usize, seed: u64) -> (Vec<f64>, Vec<Vec<f64>>) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let base: Vec<f64> = (0..n).map(|_| rng.random::<f64>()).collect();
        let mut pts = vec![base.clone()];
        for _ in 1..m {
            pts.push(
                (0..n)
                    .map(|i| base[i] + 0.2 * (rng.random::<f64>() - 0.5))
                    .collect(),
            );
        }
        (base, pts)
    }

    /// A non-separable quadratic: cross terms everywhere (what a diagonal model cannot fit).
    fn full_quadratic(n: usize, p: usize) -> Quadratic {
        let mut q = Quadratic::zero(n);
        q.c = 3.0 + p as f64;
        for i in 0..n {
            q.g[i] = (i as f64 + 1.0) * (p as f64 - 1.5);
            for j in 0..n {
                q.h[i * n + j] = 1.0 / (1.0 + i as f64 + j as f64) - 0.3 * p as f64;
            }
        }
        q
    }

    /// Lagrange functions are cardinal on the points (l_j(y_k) = delta_jk): the defining
    /// property of interpolation (Powell 2004, Sect. 2).
    #[test]
    fn lagrange_functions_are_cardinal() {
        for (n, m) in [(3, 5), (5, 11), (4, 15)] {
            let (base, pts) = random_points(n, m, 7);
            let kkt = Kkt::new(&pts, &base).unwrap();
            for (k, y) in pts.iter().enumerate() {
                let l = kkt.lagrange_values(y);
                for (j, lj) in l.iter().enumerate() {
                    let want = if j == k { 1.0 } else { 0.0 };
                    assert!((lj - want).abs() < 1e-9, "n {n} m {m}: l_{j}(y_{k}) = {lj}");
                }
                // the explicit Lagrange quadratic agrees with the value formula
                let d: Vec<f64> = (0..n).map(|i| y[i] - base[i]).collect();
                let lq = kkt.lagrange(k).value(&d);
                assert!((lq - 1.0).abs() < 1e-9);
            }
        }
    }

    /// With the complete quadratic basis ((n+1)(n+2)/2 points) interpolation is unique, so
    /// any quadratic is reproduced exactly, cross terms included, from a zero or any other
    /// previous model.
    #[test]
    fn full_basis_reproduces_a_non_separable_quadratic_for_every_pose() {
        let n = 4;
        let m = (n + 1) * (n + 2) / 2;
        let (base, pts) = random_points(n, m, 3);
        let kkt = Kkt::new(&pts, &base).unwrap();
        let truth: Vec<Quadratic> = (0..3).map(|p| full_quadratic(n, p)).collect();
        let vals: Vec<Vec<f64>> = pts
            .iter()
            .map(|y| {
                let d: Vec<f64> = (0..n).map(|i| y[i] - base[i]).collect();
                truth.iter().map(|q| q.value(&d)).collect()
            })
            .collect();
        let junk: Vec<Quadratic> = (0..3).map(|p| full_quadratic(n, p + 5)).collect();
        for old in [None, Some(&junk[..])] {
            let fit = kkt.fit(&vals, old);
            for p in 0..3 {
                for i in 0..n * n {
                    assert!((fit[p].h[i] - truth[p].h[i]).abs() < 1e-6, "pose {p}");
                }
                for i in 0..n {
                    assert!((fit[p].g[i] - truth[p].g[i]).abs() < 1e-7);
                }
            }
        }
    }

    /// Self-consistency (the split is the one product cut in two, not a new method): a fit
    /// of [`FIT_SPLIT`] poses or more, which runs in two halves on two threads, has the bits
    /// of the same fit in one piece, from no model and from previous models, for even and
    /// odd counts; n = 17 and 2n + 1 points as the optimise study fits them, 147 poses its
    /// three models of 49 poses. (A single column is not the same product: nalgebra takes
    /// another path for it, so the halves must stay wide.)
    #[test]
    fn split_fit_has_the_bits_of_the_whole_fit() {
        let n = 17;
        let m = 2 * n + 1;
        let (base, pts) = random_points(n, m, 5);
        let kkt = Kkt::new(&pts, &base).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let bits = |qs: &[Quadratic]| -> Vec<u64> {
            qs.iter()
                .flat_map(|q| std::iter::once(&q.c).chain(&q.g).chain(&q.h))
                .map(|v| v.to_bits())
                .collect()
        };
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .unwrap();
        for npose in [FIT_SPLIT, 2 * FIT_SPLIT + 1, 147] {
            let vals: Vec<Vec<f64>> = (0..m)
                .map(|_| (0..npose).map(|_| rng.random::<f64>() * 100.0).collect())
                .collect();
            let olds: Vec<Quadratic> = (0..npose).map(|p| full_quadratic(n, p % 7)).collect();
            for old in [None, Some(&olds[..])] {
                let split = pool.install(|| kkt.fit(&vals, old));
                let at = old.map(|o| kkt.values_at_points(o));
                let whole = kkt.fit_poses(&kkt.products().1, &vals, old.zip(at.as_ref()), 0..npose);
                assert_eq!(split.len(), npose);
                assert_eq!(bits(&split), bits(&whole), "{npose} poses");
            }
        }
    }

    /// Self-consistency (the formula before the upper triangle was used): the Hessians of a
    /// fit, each entry computed once from the upper triangle's columns, have the bits of the
    /// full product `S' diag(lambda) S` over all n^2 columns, for one pose (nalgebra's
    /// vector path), a few, and 49; and the old models' values at the points agree with
    /// [`Quadratic::value`] to rounding.
    #[test]
    fn upper_triangle_hessians_have_the_bits_of_the_full_product() {
        let n = 17;
        let m = 2 * n + 1;
        let (base, pts) = random_points(n, m, 11);
        let kkt = Kkt::new(&pts, &base).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        for npose in [1, 5, 49] {
            let vals: Vec<Vec<f64>> = (0..m)
                .map(|_| (0..npose).map(|_| rng.random::<f64>() * 10.0).collect())
                .collect();
            let fit = kkt.fit(&vals, None);
            let mut rhs = DMatrix::<f64>::zeros(m, npose);
            for k in 0..m {
                for p in 0..npose {
                    rhs[(k, p)] = vals[k][p];
                }
            }
            let coef = kkt.winv.columns(0, m) * rhs;
            let lam = coef.rows(0, m).transpose() * (1.0 / (kkt.scale * kkt.scale));
            let full = lam * kkt.outer_products();
            for (p, q) in fit.iter().enumerate() {
                for r in 0..n * n {
                    assert_eq!(
                        q.h[r].to_bits(),
                        full[(p, r)].to_bits(),
                        "{npose} poses, pose {p}, entry {r}"
                    );
                }
            }
            let at = kkt.values_at_points(&fit);
            for (p, q) in fit.iter().enumerate() {
                for (k, y) in pts.iter().enumerate() {
                    let d: Vec<f64> = (0..n).map(|i| y[i] - base[i]).collect();
                    let v = q.value(&d);
                    assert!(
                        (at[(k, p)] - v).abs() <= 1e-12 * (1.0 + v.abs()),
                        "{} vs {v}",
                        at[(k, p)]
                    );
                }
            }
        }
    }

    /// The least-change property: among all interpolants the update changes the Hessian
    /// least in the Frobenius norm. Check it against random perturbations that keep
    /// interpolation (adding a multiple of a quadratic vanishing on all points).
    #[test]
    fn update_is_least_change_in_the_frobenius_norm() {
        let n = 3;
        let m = 2 * n + 1;
        let (base, pts) = random_points(n, m, 11);
        let kkt = Kkt::new(&pts, &base).unwrap();
        let old = vec![full_quadratic(n, 2)];
        let truth = full_quadratic(n, 0);
        let vals: Vec<Vec<f64>> = pts
            .iter()
            .map(|y| {
                let d: Vec<f64> = (0..n).map(|i| y[i] - base[i]).collect();
                vec![truth.value(&d)]
            })
            .collect();
        let fit = kkt.fit(&vals, Some(&old));
        // interpolation
        for (k, y) in pts.iter().enumerate() {
            let d: Vec<f64> = (0..n).map(|i| y[i] - base[i]).collect();
            assert!((fit[0].value(&d) - vals[k][0]).abs() < 1e-9);
        }
        let change = |q: &Quadratic| -> f64 {
            q.h.iter()
                .zip(&old[0].h)
                .map(|(a, b)| (a - b).powi(2))
                .sum::<f64>()
        };
        let best = change(&fit[0]);
        // Other interpolants: fit + (Z - its own interpolant of Z's values), Z any quadratic
        // (the difference vanishes on all points).
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        for _ in 0..50 {
            let mut z = Quadratic::zero(n);
            for i in 0..n {
                for j in 0..=i {
                    let v = rng.random::<f64>() - 0.5;
                    z.h[i * n + j] = v;
                    z.h[j * n + i] = v;
                }
            }
            let zv: Vec<Vec<f64>> = pts
                .iter()
                .map(|y| {
                    let d: Vec<f64> = (0..n).map(|i| y[i] - base[i]).collect();
                    vec![z.value(&d)]
                })
                .collect();
            let zi = kkt.fit(&zv, None);
            let other = Quadratic::combination(&[(&fit[0], 1.0), (&z, 0.1), (&zi[0], -0.1)]);
            assert!(change(&other) >= best - 1e-12);
        }
    }

    /// Powell's denominator identity: replacing point k by u gives a KKT matrix whose
    /// determinant ratio to the old one is sigma_k (Powell 2004, Eq. 4.12). Check it via
    /// the Lagrange value of the replaced point in the new set: l^new_k(y_k_old) = tau...
    /// more simply via determinants of W computed densely.
    #[test]
    fn denominators_are_determinant_ratios() {
        let n = 3;
        let m = 2 * n + 1;
        let (base, pts) = random_points(n, m, 2);
        let kkt = Kkt::new(&pts, &base).unwrap();
        let u: Vec<f64> = (0..n).map(|i| base[i] + 0.05 * (i as f64 - 1.0)).collect();
        let (sigma, _) = kkt.denominators(&u);
        let det = |p: &[Vec<f64>]| -> f64 {
            // W with unscaled displacements about the base
            let dim = m + n + 1;
            let mut w = DMatrix::<f64>::zeros(dim, dim);
            for j in 0..m {
                for k in 0..m {
                    let dot: f64 = (0..n)
                        .map(|i| (p[j][i] - base[i]) * (p[k][i] - base[i]))
                        .sum();
                    w[(j, k)] = 0.5 * dot * dot;
                }
                w[(j, m)] = 1.0;
                w[(m, j)] = 1.0;
                for i in 0..n {
                    w[(j, m + 1 + i)] = p[j][i] - base[i];
                    w[(m + 1 + i, j)] = p[j][i] - base[i];
                }
            }
            w.determinant()
        };
        let d0 = det(&pts);
        for k in 1..m {
            let mut p2 = pts.clone();
            p2[k] = u.clone();
            let ratio = det(&p2) / d0;
            assert!(
                (ratio - sigma[k]).abs() < 1e-6 * ratio.abs().max(1e-3),
                "k {k}: {ratio} vs {}",
                sigma[k]
            );
        }
    }

    #[test]
    fn coincident_points_are_singular() {
        let base = vec![0.5, 0.5];
        let pts = vec![base.clone(), vec![0.6, 0.5], vec![0.6, 0.5], vec![0.5, 0.6]];
        assert_eq!(Kkt::new(&pts, &base).unwrap_err(), KktError::Singular);
    }
}
