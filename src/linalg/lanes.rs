//! The envelope kernels of [`super::skyline`] on [`LANES`] matrices of one pattern at once
//! (the poses of a design share the envelope): every stored value is a [`Lanes`] array, entry
//! `l` belonging to matrix `l`. Each lane's arithmetic is the scalar kernel's, operation for
//! operation and in the same order, so a lane's result has the bits of the scalar kernel on
//! that matrix (tested); the lanes only let one instruction serve four matrices (SIMD across
//! matrices, where the scalar kernels' sequential sums leave nothing to vectorise).
//!
//! The kernels are generic over [`Simd`]: [`Portable`] (arrays, any CPU) and, on x86-64 with
//! AVX2, [`Avx`] (one 256-bit register a value; made only where the CPU has it). Neither fuses
//! a multiply and an add, so both give the scalar kernels' bits.

use super::skyline::{group_rows, Envelope};

/// Matrices per batch.
pub const LANES: usize = 4;
/// One value of each of the [`LANES`] matrices.
pub type Lanes = [f64; LANES];

const ZERO: Lanes = [0.0; LANES];

/// The lane arithmetic a kernel runs on: loads, stores and the four operations, each one
/// IEEE operation per lane (no fused multiply-add).
pub trait Simd: Copy {
    type V: Copy;
    fn zero(self) -> Self::V;
    fn splat(self, x: f64) -> Self::V;
    fn load(self, p: &Lanes) -> Self::V;
    fn store(self, p: &mut Lanes, v: Self::V);
    fn add(self, a: Self::V, b: Self::V) -> Self::V;
    fn sub(self, a: Self::V, b: Self::V) -> Self::V;
    fn mul(self, a: Self::V, b: Self::V) -> Self::V;
    /// `x` where `v != 0` (or is NaN), `+0.0` where `v == 0`: the lanes of a term the
    /// scalar code skips when its coefficient `v` is zero (adding `+0.0` to a sum that
    /// started at `+0.0` changes nothing, whatever `x` is).
    fn unless_zero(self, v: Self::V, x: Self::V) -> Self::V;
    /// The lanes as an array (for the per-lane tests).
    #[inline(always)]
    fn get(self, v: Self::V) -> Lanes {
        let mut a = ZERO;
        self.store(&mut a, v);
        a
    }
}

/// Lanes as arrays: any CPU.
#[derive(Clone, Copy, Debug)]
pub struct Portable;

impl Simd for Portable {
    type V = Lanes;
    #[inline(always)]
    fn zero(self) -> Lanes {
        ZERO
    }
    #[inline(always)]
    fn splat(self, x: f64) -> Lanes {
        [x; LANES]
    }
    #[inline(always)]
    fn load(self, p: &Lanes) -> Lanes {
        *p
    }
    #[inline(always)]
    fn store(self, p: &mut Lanes, v: Lanes) {
        *p = v
    }
    #[inline(always)]
    fn add(self, a: Lanes, b: Lanes) -> Lanes {
        std::array::from_fn(|l| a[l] + b[l])
    }
    #[inline(always)]
    fn sub(self, a: Lanes, b: Lanes) -> Lanes {
        std::array::from_fn(|l| a[l] - b[l])
    }
    #[inline(always)]
    fn mul(self, a: Lanes, b: Lanes) -> Lanes {
        std::array::from_fn(|l| a[l] * b[l])
    }
    #[inline(always)]
    fn unless_zero(self, v: Lanes, x: Lanes) -> Lanes {
        std::array::from_fn(|l| if v[l] == 0.0 { 0.0 } else { x[l] })
    }
}

/// Lanes in one AVX register. Made only by [`Avx::detect`], so its operations run only where
/// the CPU has AVX2; callers run the kernels inside a `#[target_feature(enable = "avx2")]`
/// function so that they inline.
#[cfg(target_arch = "x86_64")]
#[derive(Clone, Copy, Debug)]
pub struct Avx(());

#[cfg(target_arch = "x86_64")]
impl Avx {
    /// `Some` where the CPU has AVX2.
    pub fn detect() -> Option<Avx> {
        std::arch::is_x86_feature_detected!("avx2").then_some(Avx(()))
    }
}

#[cfg(target_arch = "x86_64")]
mod avx {
    use super::{Avx, Lanes, Simd};
    use std::arch::x86_64::*;
    // SAFETY (every method): an `Avx` exists only where the CPU has AVX2 (`Avx::detect`);
    // the loads and stores are of whole `[f64; 4]` (unaligned access allowed).
    impl Simd for Avx {
        type V = __m256d;
        #[inline(always)]
        fn zero(self) -> __m256d {
            unsafe { _mm256_setzero_pd() }
        }
        #[inline(always)]
        fn splat(self, x: f64) -> __m256d {
            unsafe { _mm256_set1_pd(x) }
        }
        #[inline(always)]
        fn load(self, p: &Lanes) -> __m256d {
            unsafe { _mm256_loadu_pd(p.as_ptr()) }
        }
        #[inline(always)]
        fn store(self, p: &mut Lanes, v: __m256d) {
            unsafe { _mm256_storeu_pd(p.as_mut_ptr(), v) }
        }
        #[inline(always)]
        fn add(self, a: __m256d, b: __m256d) -> __m256d {
            unsafe { _mm256_add_pd(a, b) }
        }
        #[inline(always)]
        fn sub(self, a: __m256d, b: __m256d) -> __m256d {
            unsafe { _mm256_sub_pd(a, b) }
        }
        #[inline(always)]
        fn mul(self, a: __m256d, b: __m256d) -> __m256d {
            unsafe { _mm256_mul_pd(a, b) }
        }
        #[inline(always)]
        fn unless_zero(self, v: __m256d, x: __m256d) -> __m256d {
            // not equal, or unordered (NaN): the scalar `v == 0.0` is false there too
            unsafe { _mm256_and_pd(_mm256_cmp_pd::<_CMP_NEQ_UQ>(v, _mm256_setzero_pd()), x) }
        }
    }
}

/// Call `$f::<R>(args)` with the const `R` equal to the runtime row count `$r` (1..=6).
macro_rules! by_rows {
    ($r:expr, $f:ident ( $($a:expr),* )) => {
        match $r {
            1 => $f::<_, 1>($($a),*),
            2 => $f::<_, 2>($($a),*),
            3 => $f::<_, 3>($($a),*),
            4 => $f::<_, 4>($($a),*),
            5 => $f::<_, 5>($($a),*),
            6 => $f::<_, 6>($($a),*),
            _ => unreachable!("group of {} rows", $r),
        }
    };
}

/// `acc + a b`, rounded twice as the scalar kernels are.
#[inline(always)]
fn madd<S: Simd>(s: S, acc: S::V, a: S::V, b: S::V) -> S::V {
    s.add(acc, s.mul(a, b))
}

/// `R` dot products of equally long rows with one vector (the scalar `mdot`).
#[inline(always)]
fn mdot<S: Simd, const R: usize>(s: S, rows: [&[Lanes]; R], v: &[Lanes]) -> [S::V; R] {
    let len = v.len();
    let rows = rows.map(|r| &r[..len]);
    let mut acc = [s.zero(); R];
    for (c, vc) in v.iter().enumerate() {
        let vc = s.load(vc);
        for k in 0..R {
            // SAFETY: every row was cut to `len` above and `c < len`.
            acc[k] = madd(s, acc[k], s.load(unsafe { rows[k].get_unchecked(c) }), vc);
        }
    }
    acc
}

/// The scalar `skyline::dot` per lane: four interleaved partial sums, `(s0 + s2) + (s1 + s3)`,
/// then the remainder.
#[inline(always)]
pub fn dot<S: Simd>(s: S, a: &[Lanes], b: &[Lanes]) -> S::V {
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    let mut p = [s.zero(); 4];
    let ca = a.chunks_exact(4);
    let cb = b.chunks_exact(4);
    let (ra, rb) = (ca.remainder(), cb.remainder());
    for (x, y) in ca.zip(cb) {
        for q in 0..4 {
            p[q] = madd(s, p[q], s.load(&x[q]), s.load(&y[q]));
        }
    }
    let mut t = s.add(s.add(p[0], p[2]), s.add(p[1], p[3]));
    for (x, y) in ra.iter().zip(rb) {
        t = madd(s, t, s.load(x), s.load(y));
    }
    t
}

/// `y += alpha x` per lane (the scalar `skyline::axpy`).
#[inline(always)]
pub fn axpy<S: Simd>(s: S, alpha: S::V, x: &[Lanes], y: &mut [Lanes]) {
    for (yi, xi) in y.iter_mut().zip(x) {
        let v = madd(s, s.load(yi), alpha, s.load(xi));
        s.store(yi, v);
    }
}

/// Outcome of [`ldlt_inertia_rtol`] per lane: the count of negative pivots, or the row of the
/// first pivot that failed the test (the scalar kernel's `Err`).
pub type LaneInertia = [Result<usize, usize>; LANES];

/// [`Envelope::ldlt_inertia_rtol`] on each lane. A lane whose pivot fails keeps being
/// computed (its values are then meaningless) without touching the others; its growth is
/// then meaningless too.
#[inline(always)]
pub fn ldlt_inertia_rtol<S: Simd>(
    s: S,
    env: &Envelope,
    a: &mut [Lanes],
    dinv: &mut [Lanes],
    rtol: f64,
    growth: &mut Lanes,
) -> LaneInertia {
    *growth = ZERO;
    let mut out: LaneInertia = [Ok(0); LANES];
    for (r0, r) in env.group_iter() {
        by_rows!(r, ldlt_group(s, env, r0, a, dinv, rtol, growth, &mut out));
    }
    out
}

#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn ldlt_group<S: Simd, const R: usize>(
    s: S,
    env: &Envelope,
    r0: usize,
    a: &mut [Lanes],
    dinv: &mut [Lanes],
    rtol: f64,
    growth: &mut Lanes,
    out: &mut LaneInertia,
) {
    let (first, ptr) = (&env.first, &env.ptr);
    let (off, f) = group_rows::<R>(env, r0);
    let (head, tail) = a.split_at_mut(ptr[r0]);
    let g = &mut tail[..ptr[r0 + R] - ptr[r0]];
    for j in f..r0 {
        let fj = first[j];
        let k0 = f.max(fj);
        let lj = &head[ptr[j] + k0 - fj..ptr[j] + j - fj];
        let sum = mdot::<S, R>(s, std::array::from_fn(|k| &g[off[k] + k0 - f..]), lj);
        for k in 0..R {
            let e = &mut g[off[k] + j - f];
            let v = s.sub(s.load(e), sum[k]);
            s.store(e, v);
        }
    }
    let w = r0 - f;
    for t in 0..R {
        let (done, rest) = g.split_at_mut(off[t]);
        let row = &mut rest[..w + t + 1];
        for u in 0..t {
            let ru = &done[off[u]..off[u] + w + u];
            let d = dot(s, &row[..w + u], ru);
            let v = s.sub(s.load(&row[w + u]), d);
            s.store(&mut row[w + u], v);
        }
        let aii = s.load(&row[w + t]);
        let mut d = aii;
        let mut dabs = s.zero();
        for (c, dj) in row[..w + t].iter_mut().zip(&dinv[f..r0 + t]) {
            let cv = s.load(c);
            let lv = s.mul(cv, s.load(dj));
            let p = s.mul(cv, lv);
            d = s.sub(d, p);
            let pa = s.get(p).map(f64::abs);
            dabs = s.add(dabs, s.load(&pa));
            s.store(c, lv);
        }
        let i = r0 + t;
        let (dl, al, dabsl) = (s.get(d), s.get(aii), s.get(dabs));
        for l in 0..LANES {
            if let Ok(neg) = &mut out[l] {
                if !dl[l].is_finite() || dl[l].abs() <= rtol * al[l].abs() {
                    out[l] = Err(i);
                } else {
                    growth[l] = growth[l].max((dabsl[l] + dl[l].abs()) / al[l].abs());
                    if dl[l] < 0.0 {
                        *neg += 1;
                    }
                }
            }
        }
        row[w + t] = dl;
        dinv[i] = dl.map(|x| 1.0 / x);
    }
}

/// [`Envelope::ldlt_solve`] on each lane (`l` from [`ldlt_inertia_rtol`]).
#[inline(always)]
pub fn ldlt_solve<S: Simd>(s: S, env: &Envelope, l: &[Lanes], dinv: &[Lanes], x: &mut [Lanes]) {
    for (r0, r) in env.group_iter() {
        by_rows!(r, forward_group(s, env, r0, l, x));
    }
    for (xi, d) in x.iter_mut().zip(dinv) {
        let v = s.mul(s.load(xi), s.load(d));
        s.store(xi, v);
    }
    for (r0, r) in env.group_iter().rev() {
        by_rows!(r, backward_group(s, env, r0, l, x));
    }
}

#[inline(always)]
fn forward_group<S: Simd, const R: usize>(
    s: S,
    env: &Envelope,
    r0: usize,
    lf: &[Lanes],
    x: &mut [Lanes],
) {
    let (off, f) = group_rows::<R>(env, r0);
    let g = &lf[env.ptr[r0]..env.ptr[r0 + R]];
    let w = r0 - f;
    let sum = mdot::<S, R>(s, std::array::from_fn(|k| &g[off[k]..]), &x[f..r0]);
    for k in 0..R {
        let row = &g[off[k] + w..off[k] + w + k];
        let mut v = s.sub(s.load(&x[r0 + k]), sum[k]);
        for (t, a) in row.iter().enumerate() {
            v = s.sub(v, s.mul(s.load(a), s.load(&x[r0 + t])));
        }
        s.store(&mut x[r0 + k], v);
    }
}

#[inline(always)]
fn backward_group<S: Simd, const R: usize>(
    s: S,
    env: &Envelope,
    r0: usize,
    lf: &[Lanes],
    x: &mut [Lanes],
) {
    let (off, f) = group_rows::<R>(env, r0);
    let g = &lf[env.ptr[r0]..env.ptr[r0 + R]];
    let w = r0 - f;
    for k in (0..R).rev() {
        let xk = s.load(&x[r0 + k]);
        let row = &g[off[k] + w..off[k] + w + k];
        for (t, a) in row.iter().enumerate() {
            let v = s.sub(s.load(&x[r0 + t]), s.mul(s.load(a), xk));
            s.store(&mut x[r0 + t], v);
        }
    }
    let xs: [S::V; R] = std::array::from_fn(|k| s.load(&x[r0 + k]));
    let rows: [&[Lanes]; R] = std::array::from_fn(|k| &g[off[k]..off[k] + w]);
    for (c, xc) in x[f..r0].iter_mut().enumerate() {
        let mut sum = s.zero();
        for k in 0..R {
            sum = madd(s, sum, s.load(&rows[k][c]), xs[k]);
        }
        let v = s.sub(s.load(xc), sum);
        s.store(xc, v);
    }
}

/// [`Envelope::symv`] on each lane: `y = A x`.
#[inline(always)]
pub fn symv<S: Simd>(s: S, env: &Envelope, a: &[Lanes], x: &[Lanes], y: &mut [Lanes]) {
    y.iter_mut().for_each(|v| *v = ZERO);
    for (r0, r) in env.group_iter() {
        by_rows!(r, symv_group(s, env, r0, a, x, y));
    }
}

#[inline(always)]
fn symv_group<S: Simd, const R: usize>(
    s: S,
    env: &Envelope,
    r0: usize,
    a: &[Lanes],
    x: &[Lanes],
    y: &mut [Lanes],
) {
    let (off, f) = group_rows::<R>(env, r0);
    let g = &a[env.ptr[r0]..env.ptr[r0 + R]];
    let w = r0 - f;
    let xs: [S::V; R] = std::array::from_fn(|k| s.load(&x[r0 + k]));
    let rows: [&[Lanes]; R] = std::array::from_fn(|k| &g[off[k]..off[k] + w]);
    let mut acc = [s.zero(); R];
    for (c, (xc, yc)) in x[f..r0].iter().zip(&mut y[f..r0]).enumerate() {
        let xc = s.load(xc);
        let mut sum = s.zero();
        for k in 0..R {
            let v = s.load(&rows[k][c]);
            acc[k] = madd(s, acc[k], v, xc);
            sum = madd(s, sum, v, xs[k]);
        }
        let v = s.add(s.load(yc), sum);
        s.store(yc, v);
    }
    for k in 0..R {
        let row = &g[off[k] + w..off[k] + w + k + 1];
        for t in 0..k {
            let u = s.load(&row[t]);
            acc[k] = madd(s, acc[k], u, xs[t]);
            acc[t] = madd(s, acc[t], u, xs[k]);
        }
        acc[k] = madd(s, acc[k], s.load(&row[k]), xs[k]);
    }
    for k in 0..R {
        let v = s.add(s.load(&y[r0 + k]), acc[k]);
        s.store(&mut y[r0 + k], v);
    }
}

/// Lane `l` of `src` into `dst` (scalar).
pub fn extract(src: &[Lanes], l: usize, dst: &mut [f64]) {
    for (d, s) in dst.iter_mut().zip(src) {
        *d = s[l];
    }
}

/// `src` (scalar) into lane `l` of `dst`.
pub fn insert(src: &[f64], l: usize, dst: &mut [Lanes]) {
    for (d, s) in dst.iter_mut().zip(src) {
        d[l] = *s;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Node-like envelopes (runs of 1 to 9 rows with the same `first`, so groups of every size
    /// and splits at six rows) and `LANES` matrices on it: random entries, a diagonal that a
    /// random shift may make indefinite.
    fn lane_matrices(n: usize, seed: u64) -> (Envelope, Vec<Vec<f64>>) {
        let mut rnd = crate::linalg::skyline::test_envelopes::lcg(seed);
        let env = crate::linalg::skyline::test_envelopes::node_like(n, &mut rnd);
        let mats = (0..LANES)
            .map(|_| {
                let shift = 10.0 * rnd();
                let mut a = vec![0.0; env.len()];
                for i in 0..n {
                    for j in env.first[i]..i {
                        a[env.pos(i, j).unwrap()] = rnd() - 0.5;
                    }
                    a[env.diag_pos(i)] = 6.0 + 4.0 * rnd() - shift;
                }
                a
            })
            .collect();
        (env, mats)
    }

    fn interleave(v: &[Vec<f64>]) -> Vec<Lanes> {
        let mut out = vec![ZERO; v[0].len()];
        for (l, x) in v.iter().enumerate() {
            insert(x, l, &mut out);
        }
        out
    }

    /// Every lane of the kernels on `s` against the scalar kernels (see the property test).
    fn check_lanes<S: Simd>(s: S, n: usize, seed: u64) -> Result<(), String> {
        let (env, mats) = lane_matrices(n, seed);
        let x: Vec<Vec<f64>> = (0..LANES)
            .map(|l| {
                (0..n)
                    .map(|i| ((i * 7 + 3 + 11 * l) as f64).sin())
                    .collect()
            })
            .collect();
        let x4 = interleave(&x);
        let mut y4 = vec![ZERO; n];
        symv(s, &env, &interleave(&mats), &x4, &mut y4);
        let d4 = s.get(dot(s, &x4, &y4));
        let alpha: Lanes = std::array::from_fn(|l| 0.3 - l as f64);
        let mut z4 = x4.clone();
        axpy(s, s.load(&alpha), &y4, &mut z4);
        let mut f4 = interleave(&mats);
        let mut dinv4 = vec![ZERO; n];
        let mut growth4 = ZERO;
        let inertia = ldlt_inertia_rtol(s, &env, &mut f4, &mut dinv4, 1e-10, &mut growth4);
        let mut s4 = x4.clone();
        ldlt_solve(s, &env, &f4, &dinv4, &mut s4);
        let same = |a: &[f64], b: &[Lanes], l: usize| {
            a.iter().zip(b).all(|(u, v)| u.to_bits() == v[l].to_bits())
        };
        for l in 0..LANES {
            let mut y = vec![0.0; n];
            env.symv(&mats[l], &x[l], &mut y);
            if !same(&y, &y4, l) {
                return Err(format!("symv, lane {l}"));
            }
            if crate::linalg::skyline::dot(&x[l], &y).to_bits() != d4[l].to_bits() {
                return Err(format!("dot, lane {l}"));
            }
            let mut z = x[l].clone();
            crate::linalg::skyline::axpy(alpha[l], &y, &mut z);
            if !same(&z, &z4, l) {
                return Err(format!("axpy, lane {l}"));
            }
            let mut f = mats[l].clone();
            let mut dinv = vec![0.0; n];
            let mut growth = 0.0;
            let got = env.ldlt_inertia_rtol(&mut f, &mut dinv, 1e-10, &mut growth);
            if got != inertia[l] {
                return Err(format!("inertia, lane {l}: {got:?} vs {:?}", inertia[l]));
            }
            if got.is_ok() {
                if growth.to_bits() != growth4[l].to_bits()
                    || !same(&f, &f4, l)
                    || !same(&dinv, &dinv4, l)
                {
                    return Err(format!("LDLt, lane {l}"));
                }
                let mut sx = x[l].clone();
                env.ldlt_solve(&f, &dinv, &mut sx);
                if !same(&sx, &s4, l) {
                    return Err(format!("solve, lane {l}"));
                }
            }
        }
        Ok(())
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(64))]
        /// Self-consistency (the lanes are a reordering of the scalar kernels' loops, not a new
        /// method): every lane of the LDLt (factor, pivots, inertia or failing row, growth),
        /// of the solve, the product, `dot` and `axpy` has the bits of the scalar kernel on
        /// that lane's matrix, portable and (where the CPU has it) AVX2.
        #[test]
        fn every_lane_has_the_bits_of_the_scalar_kernel(n in 1usize..70, seed in 0u64..u64::MAX) {
            proptest::prop_assert_eq!(check_lanes(Portable, n, seed), Ok(()));
            #[cfg(target_arch = "x86_64")]
            if let Some(avx) = Avx::detect() {
                proptest::prop_assert_eq!(check_lanes(avx, n, seed), Ok(()));
            }
        }
    }
}
