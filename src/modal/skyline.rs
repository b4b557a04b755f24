//! Envelope (skyline / profile) storage of a symmetric matrix's lower triangle,
//! row-oriented: row `i` holds columns `first[i]..=i` contiguously at
//! `ptr[i]..ptr[i+1]` (diagonal last). Cholesky / LDLt fill stays inside.

/// Envelope structure.
#[derive(Clone, Debug)]
pub struct Envelope {
    pub n: usize,
    pub first: Vec<usize>,
    pub ptr: Vec<usize>,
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
        Envelope { n, first, ptr }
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
        let (first, ptr) = (&self.first, &self.ptr);
        let mut neg = 0;
        for i in 0..self.n {
            let fi = first[i];
            let pi = ptr[i];
            let (head, tail) = a.split_at_mut(pi);
            let row = &mut tail[..i - fi + 1];
            // row holds c_ij = L_ij D_j while sweeping j
            for j in fi..i {
                let fj = first[j];
                let k0 = fi.max(fj);
                let rj = &head[ptr[j]..ptr[j + 1]];
                row[j - fi] -= dot(&row[k0 - fi..j - fi], &rj[k0 - fj..j - fj]);
            }
            let aii = row[i - fi];
            let mut d = aii;
            let mut dabs = 0.0;
            for j in fi..i {
                let c = row[j - fi];
                let l = c * dinv[j];
                d -= c * l;
                dabs += (c * l).abs();
                row[j - fi] = l;
            }
            if !d.is_finite() || d.abs() <= rtol * aii.abs() {
                return Err(i);
            }
            *growth = growth.max((dabs + d.abs()) / aii.abs());
            if d < 0.0 {
                neg += 1;
            }
            row[i - fi] = d;
            dinv[i] = 1.0 / d;
        }
        Ok(neg)
    }

    /// Solve `L L^T x = b` in place (`l` from [`Envelope::cholesky`]).
    pub fn chol_solve(&self, l: &[f64], dinv: &[f64], x: &mut [f64]) {
        let (first, ptr) = (&self.first, &self.ptr);
        for i in 0..self.n {
            let fi = first[i];
            let row = &l[ptr[i]..ptr[i + 1] - 1];
            let s = x[i] - dot(row, &x[fi..i]);
            x[i] = s * dinv[i];
        }
        for i in (0..self.n).rev() {
            let fi = first[i];
            let row = &l[ptr[i]..ptr[i + 1] - 1];
            let xi = x[i] * dinv[i];
            x[i] = xi;
            axpy(-xi, row, &mut x[fi..i]);
        }
    }

    /// Solve `L D L^T x = b` in place (`l` from [`Envelope::ldlt_inertia_rtol`], `dinv` the
    /// pivots' inverses; negated `dinv` gives `-(L D L^T)^-1 b`).
    pub fn ldlt_solve(&self, l: &[f64], dinv: &[f64], x: &mut [f64]) {
        let (first, ptr) = (&self.first, &self.ptr);
        for i in 0..self.n {
            let fi = first[i];
            let row = &l[ptr[i]..ptr[i + 1] - 1];
            x[i] -= dot(row, &x[fi..i]);
        }
        for (xi, d) in x.iter_mut().zip(dinv) {
            *xi *= d;
        }
        for i in (0..self.n).rev() {
            let fi = first[i];
            let row = &l[ptr[i]..ptr[i + 1] - 1];
            let xi = x[i];
            axpy(-xi, row, &mut x[fi..i]);
        }
    }

    /// `y = A x` for the symmetric envelope matrix `a`.
    pub fn symv(&self, a: &[f64], x: &[f64], y: &mut [f64]) {
        let (first, ptr) = (&self.first, &self.ptr);
        y.iter_mut().for_each(|v| *v = 0.0);
        for i in 0..self.n {
            let fi = first[i];
            let row = &a[ptr[i]..ptr[i + 1]];
            let off = &row[..i - fi];
            let s = dot(off, &x[fi..i]) + row[i - fi] * x[i];
            y[i] += s;
            axpy(x[i], off, &mut y[fi..i]);
        }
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
        let mut d = faer::Mat::<f64>::zeros(n, n);
        for i in 0..n {
            for j in env.first[i]..=i {
                d[(i, j)] = s[env.pos(i, j).unwrap()];
                d[(j, i)] = s[env.pos(i, j).unwrap()];
            }
        }
        let ev = d.self_adjoint_eigenvalues(faer::Side::Lower).unwrap();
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
}
