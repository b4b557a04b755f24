//! Envelope (skyline / profile) storage of a symmetric matrix's lower triangle,
//! row-oriented: row `i` holds columns `first[i]..=i` contiguously at
//! `ptr[i]..ptr[i+1]` (diagonal last). Cholesky / LDLt fill stays inside.

/// Envelope structure.
#[derive(Clone, Debug)]
pub struct Envelope {
    // crate-private: the kernels trust these invariants (ptr from first, groups of equal first)
    pub(crate) n: usize,
    pub(crate) first: Vec<usize>,
    pub(crate) ptr: Vec<usize>,
    /// Row groups: `groups[g]..groups[g + 1]` are consecutive rows with the same `first`
    /// (at most [`GROUP`] of them), the DOFs of one node in a frame model. The kernels work a
    /// group at a time: its rows share every column range left of the group, so one pass over
    /// `x` (or a factor row) serves them all.
    groups: Vec<usize>,
}

/// Most rows per group: six (a node's DOFs) keeps each row's accumulator in a register.
pub const GROUP: usize = 6;

/// Call `$f::<R>(args)` with the const `R` equal to the runtime row count `$r` (1..=GROUP).
macro_rules! by_rows {
    ($r:expr, $f:ident ( $($a:expr),* )) => {
        match $r {
            1 => $f::<1>($($a),*),
            2 => $f::<2>($($a),*),
            3 => $f::<3>($($a),*),
            4 => $f::<4>($($a),*),
            5 => $f::<5>($($a),*),
            6 => $f::<6>($($a),*),
            _ => unreachable!("group of {} rows", $r),
        }
    };
}

/// `R` dot products of equally long rows with one vector, in one pass over `v`.
#[inline(always)]
fn mdot<const R: usize>(rows: [&[f64]; R], v: &[f64]) -> [f64; R] {
    let len = v.len();
    let rows = rows.map(|r| &r[..len]);
    let mut acc = [0.0; R];
    for (c, &vc) in v.iter().enumerate() {
        for k in 0..R {
            // SAFETY: every row was cut to `len` above (a shorter one panics there) and
            // `c < len`; the compiler does not carry the lengths through the array.
            acc[k] += unsafe { rows[k].get_unchecked(c) } * vc;
        }
    }
    acc
}

/// Offsets of a group's rows from the first one's start, and the group's `first` (the
/// scalar kernels' and the lanes').
#[inline(always)]
pub(super) fn group_rows<const R: usize>(env: &Envelope, r0: usize) -> ([usize; R], usize) {
    let base = env.ptr[r0];
    (
        std::array::from_fn(|k| env.ptr[r0 + k] - base),
        env.first[r0],
    )
}

#[inline(always)]
pub(crate) fn dot(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    let mut s = [0.0f64; 4];
    let ca = a.chunks_exact(4);
    let cb = b.chunks_exact(4);
    let (ra, rb) = (ca.remainder(), cb.remainder());
    for (x, y) in ca.zip(cb) {
        s[0] += x[0] * y[0];
        s[1] += x[1] * y[1];
        s[2] += x[2] * y[2];
        s[3] += x[3] * y[3];
    }
    let mut t = (s[0] + s[2]) + (s[1] + s[3]);
    for (x, y) in ra.iter().zip(rb) {
        t += x * y;
    }
    t
}

#[inline(always)]
pub(crate) fn axpy(alpha: f64, x: &[f64], y: &mut [f64]) {
    for (yi, xi) in y.iter_mut().zip(x) {
        *yi += alpha * xi;
    }
}

impl Envelope {
    pub fn from_first(first: Vec<usize>) -> Envelope {
        let n = first.len();
        let mut ptr = Vec::with_capacity(n + 1);
        ptr.push(0);
        for i in 0..n {
            ptr.push(ptr[i] + i - first[i] + 1);
        }
        let mut groups = vec![0];
        for i in 1..n {
            let g0 = *groups.last().unwrap();
            if first[i] != first[g0] || i - g0 == GROUP {
                groups.push(i);
            }
        }
        if n > 0 {
            groups.push(n);
        }
        Envelope {
            n,
            first,
            ptr,
            groups,
        }
    }

    /// The row groups as `(first row, rows)`.
    pub(crate) fn group_iter(&self) -> impl DoubleEndedIterator<Item = (usize, usize)> + '_ {
        self.groups.windows(2).map(|w| (w[0], w[1] - w[0]))
    }
    /// Number of stored entries.
    pub fn len(&self) -> usize {
        self.ptr[self.n]
    }
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }
    /// Position of (i, j), i >= j >= first[i] (new indices).
    #[inline]
    pub fn pos(&self, i: usize, j: usize) -> Option<usize> {
        let (r, c) = if i >= j { (i, j) } else { (j, i) };
        if c < self.first[r] {
            None
        } else {
            Some(self.ptr[r] + c - self.first[r])
        }
    }
    #[inline]
    pub fn diag_pos(&self, i: usize) -> usize {
        self.ptr[i + 1] - 1
    }

    /// In-place Cholesky `A = L L^T`; writes `1/L_ii` into `dinv`.
    /// Returns `Err(i)` (new index) on a pivot `d <= rtol * a_ii`.
    pub fn cholesky(&self, a: &mut [f64], dinv: &mut [f64], rtol: f64) -> Result<(), usize> {
        let (first, ptr) = (&self.first, &self.ptr);
        for i in 0..self.n {
            let fi = first[i];
            let pi = ptr[i];
            let (head, tail) = a.split_at_mut(pi);
            let row = &mut tail[..i - fi + 1];
            for j in fi..i {
                let fj = first[j];
                let k0 = fi.max(fj);
                let rj = &head[ptr[j]..ptr[j + 1]];
                let s = row[j - fi] - dot(&row[k0 - fi..j - fi], &rj[k0 - fj..j - fj]);
                row[j - fi] = s * dinv[j];
            }
            let aii = row[i - fi];
            let d = aii - dot(&row[..i - fi], &row[..i - fi]);
            if !(d > rtol * aii.abs()) || !d.is_finite() {
                return Err(i);
            }
            let l = d.sqrt();
            row[i - fi] = l;
            dinv[i] = 1.0 / l;
        }
        Ok(())
    }

    /// In-place LDLt without pivoting; returns the number of negative pivots,
    /// or `Err(i)` on a (numerically) zero pivot. `dinv` receives `1/D_i`.
    pub fn ldlt_inertia(&self, a: &mut [f64], dinv: &mut [f64]) -> Result<usize, usize> {
        self.ldlt_inertia_rtol(a, dinv, 1e-14, &mut 0.0)
    }

    /// [`Envelope::ldlt_inertia`] with the pivot test `|D_i| <= rtol |a_ii|` as failure.
    /// The unit lower factor is left in the off-diagonal entries, `D_i` on the diagonal.
    /// `growth` receives `max_i (L |D| L^T)_ii / |a_ii|`: 1 for a positive definite matrix, and
    /// (as `L |D| L^T` is semi-definite, its entries are bounded by its diagonal) the factor by
    /// which the factorization's backward error `~ eps |L||D||L^T|` exceeds `eps |A|` when
    /// the matrix is indefinite and unpivoted.
    pub fn ldlt_inertia_rtol(
        &self,
        a: &mut [f64],
        dinv: &mut [f64],
        rtol: f64,
        growth: &mut f64,
    ) -> Result<usize, usize> {
        *growth = 0.0;
        let mut neg = 0;
        for (r0, r) in self.group_iter() {
            by_rows!(r, ldlt_group(self, r0, a, dinv, rtol, growth, &mut neg))?;
        }
        Ok(neg)
    }

    /// Solve `L L^T x = b` in place (`l` from [`Envelope::cholesky`]).
    pub fn chol_solve(&self, l: &[f64], dinv: &[f64], x: &mut [f64]) {
        for (r0, r) in self.group_iter() {
            by_rows!(r, forward_group(self, r0, l, Some(dinv), x));
        }
        for (r0, r) in self.group_iter().rev() {
            by_rows!(r, backward_group(self, r0, l, Some(dinv), x));
        }
    }

    /// Forward substitution `L z = b` in place for the unit lower factor of
    /// [`Envelope::ldlt_inertia_rtol`], for a `b` that is zero before row `start`: the rows
    /// before it stay zero, so the groups that end before `start` are skipped (a load on a few
    /// coordinates late in the ordering touches only the rows after them).
    pub fn unit_forward_from(&self, l: &[f64], x: &mut [f64], start: usize) {
        for (r0, r) in self.group_iter() {
            if r0 + r <= start {
                continue;
            }
            by_rows!(r, forward_group(self, r0, l, None, x));
        }
    }

    /// Solve `L D L^T x = b` in place (`l` from [`Envelope::ldlt_inertia_rtol`], `dinv` the
    /// pivots' inverses; negated `dinv` gives `-(L D L^T)^-1 b`).
    pub fn ldlt_solve(&self, l: &[f64], dinv: &[f64], x: &mut [f64]) {
        for (r0, r) in self.group_iter() {
            by_rows!(r, forward_group(self, r0, l, None, x));
        }
        for (xi, d) in x.iter_mut().zip(dinv) {
            *xi *= d;
        }
        for (r0, r) in self.group_iter().rev() {
            by_rows!(r, backward_group(self, r0, l, None, x));
        }
    }

    /// `y = A x` for the symmetric envelope matrix `a`.
    pub fn symv(&self, a: &[f64], x: &[f64], y: &mut [f64]) {
        y.iter_mut().for_each(|v| *v = 0.0);
        for (r0, r) in self.group_iter() {
            by_rows!(r, symv_group(self, r0, a, x, y));
        }
    }
}

/// Rows `r0..r0 + R` of the LDLt of [`Envelope::ldlt_inertia_rtol`] (rows above finished).
/// Row `i` first gets `c_ij = a_ij - sum_k c_ik l_jk` (`c = L D`) for every `j < i`, then
/// `l_ij = c_ij / D_j` and `D_i = a_ii - sum_j c_ij l_ij`. Columns left of the group: one
/// pass over each finished row `j` serves all `R` rows (they share the column range);
/// columns inside the group follow row by row, as each row is finished.
#[inline(always)]
fn ldlt_group<const R: usize>(
    env: &Envelope,
    r0: usize,
    a: &mut [f64],
    dinv: &mut [f64],
    rtol: f64,
    growth: &mut f64,
    neg: &mut usize,
) -> Result<(), usize> {
    let (first, ptr) = (&env.first, &env.ptr);
    let (off, f) = group_rows::<R>(env, r0);
    let (head, tail) = a.split_at_mut(ptr[r0]);
    let g = &mut tail[..ptr[r0 + R] - ptr[r0]];
    for j in f..r0 {
        let fj = first[j];
        let k0 = f.max(fj);
        let lj = &head[ptr[j] + k0 - fj..ptr[j] + j - fj];
        let s = mdot::<R>(std::array::from_fn(|k| &g[off[k] + k0 - f..]), lj);
        for k in 0..R {
            g[off[k] + j - f] -= s[k];
        }
    }
    let l = r0 - f;
    for t in 0..R {
        let (done, rest) = g.split_at_mut(off[t]);
        let row = &mut rest[..l + t + 1];
        for u in 0..t {
            // column r0 + u of row t: row u is finished
            let ru = &done[off[u]..off[u] + l + u];
            row[l + u] -= dot(&row[..l + u], ru);
        }
        let aii = row[l + t];
        let mut d = aii;
        let mut dabs = 0.0;
        for (c, &dj) in row[..l + t].iter_mut().zip(&dinv[f..r0 + t]) {
            let lv = *c * dj;
            d -= *c * lv;
            dabs += (*c * lv).abs();
            *c = lv;
        }
        let i = r0 + t;
        if !d.is_finite() || d.abs() <= rtol * aii.abs() {
            return Err(i);
        }
        *growth = growth.max((dabs + d.abs()) / aii.abs());
        if d < 0.0 {
            *neg += 1;
        }
        row[l + t] = d;
        dinv[i] = 1.0 / d;
    }
    Ok(())
}

/// Forward substitution `L z = b` over rows `r0..r0 + R`: unit `L` (diagonal not read) when
/// `dinv` is `None`, else the Cholesky factor with `dinv` its diagonal's inverses.
#[inline(always)]
fn forward_group<const R: usize>(
    env: &Envelope,
    r0: usize,
    l: &[f64],
    dinv: Option<&[f64]>,
    x: &mut [f64],
) {
    let (off, f) = group_rows::<R>(env, r0);
    let g = &l[env.ptr[r0]..env.ptr[r0 + R]];
    let w = r0 - f;
    let s = mdot::<R>(std::array::from_fn(|k| &g[off[k]..]), &x[f..r0]);
    for k in 0..R {
        let row = &g[off[k] + w..off[k] + w + k];
        let mut v = x[r0 + k] - s[k];
        for (t, &a) in row.iter().enumerate() {
            v -= a * x[r0 + t];
        }
        x[r0 + k] = match dinv {
            Some(d) => v * d[r0 + k],
            None => v,
        };
    }
}

/// Back substitution `L^T x = z` over rows `r0..r0 + R` (rows below done); `dinv` as in
/// [`forward_group`].
#[inline(always)]
fn backward_group<const R: usize>(
    env: &Envelope,
    r0: usize,
    l: &[f64],
    dinv: Option<&[f64]>,
    x: &mut [f64],
) {
    let (off, f) = group_rows::<R>(env, r0);
    let g = &l[env.ptr[r0]..env.ptr[r0 + R]];
    let w = r0 - f;
    for k in (0..R).rev() {
        if let Some(d) = dinv {
            x[r0 + k] *= d[r0 + k];
        }
        let xk = x[r0 + k];
        let row = &g[off[k] + w..off[k] + w + k];
        for (t, &a) in row.iter().enumerate() {
            x[r0 + t] -= a * xk;
        }
    }
    let xs: [f64; R] = std::array::from_fn(|k| x[r0 + k]);
    let rows: [&[f64]; R] = std::array::from_fn(|k| &g[off[k]..off[k] + w]);
    for (c, xc) in x[f..r0].iter_mut().enumerate() {
        let mut s = 0.0;
        for k in 0..R {
            s += rows[k][c] * xs[k];
        }
        *xc -= s;
    }
}

/// `y += A x` for the rows (and, by symmetry, columns) `r0..r0 + R`.
#[inline(always)]
fn symv_group<const R: usize>(env: &Envelope, r0: usize, a: &[f64], x: &[f64], y: &mut [f64]) {
    let (off, f) = group_rows::<R>(env, r0);
    let g = &a[env.ptr[r0]..env.ptr[r0 + R]];
    let w = r0 - f;
    let xs: [f64; R] = std::array::from_fn(|k| x[r0 + k]);
    let rows: [&[f64]; R] = std::array::from_fn(|k| &g[off[k]..off[k] + w]);
    let mut acc = [0.0; R];
    for (c, (&xc, yc)) in x[f..r0].iter().zip(&mut y[f..r0]).enumerate() {
        let mut s = 0.0;
        for k in 0..R {
            let v = rows[k][c];
            acc[k] += v * xc;
            s += v * xs[k];
        }
        *yc += s;
    }
    for k in 0..R {
        let row = &g[off[k] + w..off[k] + w + k + 1];
        for t in 0..k {
            acc[k] += row[t] * xs[t];
            acc[t] += row[t] * xs[k];
        }
        acc[k] += row[k] * xs[k];
    }
    for k in 0..R {
        y[r0 + k] += acc[k];
    }
}

/// Test inputs shared by the envelope kernels' tests (here and in [`super::lanes`]).
#[cfg(test)]
pub(crate) mod test_envelopes {
    use super::Envelope;

    /// Uniform numbers in [0, 1) from a 64-bit LCG (Knuth's MMIX constants): reproducible
    /// without a crate.
    pub(crate) fn lcg(seed: u64) -> impl FnMut() -> f64 {
        let mut s = seed;
        move || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((s >> 11) as f64) / ((1u64 << 53) as f64)
        }
    }

    /// A node-like envelope of `n` rows: runs of 1 to 9 rows with the same `first` (so the
    /// kernels' row groups come in every size and split at six rows), each reaching up to
    /// 20 columns back.
    pub(crate) fn node_like(n: usize, rnd: &mut impl FnMut() -> f64) -> Envelope {
        let mut first = Vec::with_capacity(n);
        while first.len() < n {
            let i = first.len();
            let run = 1 + (rnd() * 9.0) as usize;
            let f = i.saturating_sub((rnd() * 20.0) as usize);
            for _ in 0..run.min(n - i) {
                first.push(f);
            }
        }
        Envelope::from_first(first)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn random_env(n: usize, seed: u64) -> (Envelope, Vec<f64>) {
        let mut s = seed;
        let mut rnd = move || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((s >> 11) as f64) / ((1u64 << 53) as f64)
        };
        let first: Vec<usize> = (0..n)
            .map(|i| i.saturating_sub((rnd() * 7.0) as usize))
            .collect();
        let env = Envelope::from_first(first);
        let mut a = vec![0.0; env.len()];
        for i in 0..n {
            for j in env.first[i]..i {
                a[env.pos(i, j).unwrap()] = rnd() - 0.5;
            }
            a[env.diag_pos(i)] = 8.0 + rnd();
        }
        (env, a)
    }

    #[test]
    fn cholesky_solve_roundtrip_and_inertia() {
        let n = 40;
        let (env, a) = random_env(n, 7);
        let x0: Vec<f64> = (0..n).map(|i| (i as f64).sin()).collect();
        let mut b = vec![0.0; n];
        env.symv(&a, &x0, &mut b);
        let mut l = a.clone();
        let mut dinv = vec![0.0; n];
        env.cholesky(&mut l, &mut dinv, 1e-13).unwrap();
        env.chol_solve(&l, &dinv, &mut b);
        for i in 0..n {
            assert!((b[i] - x0[i]).abs() < 1e-12);
        }
        // shift by 8.5 -> some negative pivots, count must equal count for dense
        let mut s = a.clone();
        for i in 0..n {
            s[env.diag_pos(i)] -= 8.5;
        }
        let mut s2 = s.clone();
        let neg = env.ldlt_inertia(&mut s2, &mut dinv).unwrap();
        // dense check with faer
        let ev = to_dense(&env, &s)
            .self_adjoint_eigenvalues(faer::Side::Lower)
            .unwrap();
        assert_eq!(neg, ev.iter().filter(|&&v| v < 0.0).count());
        // the indefinite factor solves: (L D L^T) x = S x0
        let mut b2 = vec![0.0; n];
        env.symv(&s, &x0, &mut b2);
        env.ldlt_solve(&s2, &dinv, &mut b2);
        for i in 0..n {
            assert!((b2[i] - x0[i]).abs() < 1e-9, "{i}: {} vs {}", b2[i], x0[i]);
        }
        // not PD detected
        let mut s3 = s.clone();
        assert!(env.cholesky(&mut s3, &mut dinv, 1e-13).is_err());
    }

    /// Node-like envelopes: runs of rows with the same `first` (1 to 9 rows, so groups are
    /// also split at [`GROUP`]), random entries, a random shift making some of them
    /// indefinite.
    fn blocky_env(n: usize, seed: u64) -> (Envelope, Vec<f64>, f64) {
        let mut rnd = test_envelopes::lcg(seed);
        let env = test_envelopes::node_like(n, &mut rnd);
        let mut a = vec![0.0; env.len()];
        for i in 0..n {
            for j in env.first[i]..i {
                a[env.pos(i, j).unwrap()] = rnd() - 0.5;
            }
            a[env.diag_pos(i)] = 6.0 + 4.0 * rnd();
        }
        (env, a, 12.0 * rnd())
    }

    fn to_dense(env: &Envelope, a: &[f64]) -> faer::Mat<f64> {
        let n = env.n;
        let mut d = faer::Mat::<f64>::zeros(n, n);
        for i in 0..n {
            for j in env.first[i]..=i {
                d[(i, j)] = a[env.pos(i, j).unwrap()];
                d[(j, i)] = a[env.pos(i, j).unwrap()];
            }
        }
        d
    }

    /// The row-by-row LDLt (no groups), the algorithm the grouped one reorders.
    fn ldlt_rowwise(env: &Envelope, a: &mut [f64]) {
        let (first, ptr) = (&env.first, &env.ptr);
        let mut dinv = vec![0.0; env.n];
        for i in 0..env.n {
            let fi = first[i];
            let (head, tail) = a.split_at_mut(ptr[i]);
            let row = &mut tail[..i - fi + 1];
            for j in fi..i {
                let fj = first[j];
                let k0 = fi.max(fj);
                let rj = &head[ptr[j]..ptr[j + 1]];
                let s: f64 = (k0..j).map(|k| row[k - fi] * rj[k - fj]).sum();
                row[j - fi] -= s;
            }
            let mut d = row[i - fi];
            for j in fi..i {
                let l = row[j - fi] * dinv[j];
                d -= row[j - fi] * l;
                row[j - fi] = l;
            }
            row[i - fi] = d;
            dinv[i] = 1.0 / d;
        }
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(64))]
        /// Grouped kernels: groups partition the rows into runs of equal `first` of at most
        /// GROUP rows; `symv` equals the dense product, the LDLt equals the row-wise one and
        /// its inertia the dense count of eigenvalues below the shift, `ldlt_solve` inverts
        /// it and `chol_solve` the Cholesky factor where there is one (tolerances: 1e-12
        /// relative for products and factors, 1e-9 for the Cholesky solve, 1e-8 for the solve
        /// of a possibly ill-conditioned indefinite matrix, scaled by its growth).
        #[test]
        fn grouped_kernels_match_dense_and_rowwise(n in 1usize..60, seed in 0u64..u64::MAX) {
            let (env, mut a, shift) = blocky_env(n, seed);
            for w in env.groups.windows(2) {
                proptest::prop_assert!(w[1] > w[0] && w[1] - w[0] <= GROUP);
                proptest::prop_assert!((w[0]..w[1]).all(|i| env.first[i] == env.first[w[0]]));
            }
            proptest::prop_assert_eq!((env.groups[0], *env.groups.last().unwrap()), (0, n));
            let x: Vec<f64> = (0..n).map(|i| ((i * 7 + 3) as f64).sin()).collect();
            let mut y = vec![0.0; n];
            env.symv(&a, &x, &mut y);
            let d = to_dense(&env, &a);
            for i in 0..n {
                let r: f64 = (0..n).map(|j| d[(i, j)] * x[j]).sum();
                let scale: f64 = (0..n).map(|j| (d[(i, j)] * x[j]).abs()).sum();
                proptest::prop_assert!((y[i] - r).abs() <= 1e-12 * scale.max(1e-300));
            }
            // Cholesky solve, where the unshifted matrix is positive definite
            let mut c = a.clone();
            let mut cinv = vec![0.0; n];
            if env.cholesky(&mut c, &mut cinv, 1e-10).is_ok() {
                let mut b = y.clone();
                env.chol_solve(&c, &cinv, &mut b);
                let err = b.iter().zip(&x).fold(0.0f64, |m, (u, v)| m.max((u - v).abs()));
                proptest::prop_assert!(err <= 1e-9, "Cholesky solve error {err}");
            }
            for i in 0..n {
                a[env.diag_pos(i)] -= shift;
            }
            let shifted = to_dense(&env, &a);
            let mut f = a.clone();
            let mut dinv = vec![0.0; n];
            let mut growth = 0.0;
            let Ok(neg) = env.ldlt_inertia_rtol(&mut f, &mut dinv, 1e-10, &mut growth) else {
                return Ok(()); // a near-zero pivot: refused, as documented
            };
            let ev = shifted.self_adjoint_eigenvalues(faer::Side::Lower).unwrap();
            proptest::prop_assert_eq!(neg, ev.iter().filter(|&&v| v < 0.0).count());
            let mut g = a.clone();
            ldlt_rowwise(&env, &mut g);
            let fmax = g.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            for (u, v) in f.iter().zip(&g) {
                proptest::prop_assert!((u - v).abs() <= 1e-12 * fmax * growth.max(1.0));
            }
            let mut b = vec![0.0; n];
            env.symv(&a, &x, &mut b);
            env.ldlt_solve(&f, &dinv, &mut b);
            let err = b.iter().zip(&x).fold(0.0f64, |m, (u, v)| m.max((u - v).abs()));
            proptest::prop_assert!(err <= 1e-8 * growth.max(1.0), "solve error {err}");
        }
    }
}
