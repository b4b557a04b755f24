//! Counters of the solver's own work (QPs, interior-point iterations, branch-sign fits and
//! their Levenberg-Marquardt iterations), process-wide and relaxed: deterministic measures of
//! what a run cost the solver, for `kedopt bench --solver`, where wall times on a shared
//! machine are too noisy to compare two versions of the solver by.

use std::sync::atomic::{AtomicU64, Ordering};

/// What is counted.
#[derive(Clone, Copy, Debug)]
pub enum Work {
    /// A clarabel QP solved (or attempted).
    Qp = 0,
    /// Interior-point iterations of those QPs.
    QpIteration = 1,
    /// A branch-sign fit of a crossing pair (`trust_region::branches::crossing_signs`).
    SignFit = 2,
    /// Levenberg-Marquardt iterations of those fits.
    SignIteration = 3,
}

static COUNTS: [AtomicU64; 4] = [const { AtomicU64::new(0) }; 4];

/// Count `k` more of `w`.
pub fn add(w: Work, k: u64) {
    COUNTS[w as usize].fetch_add(k, Ordering::Relaxed);
}

/// The counts so far, in the order of [`Work`].
pub fn snapshot() -> [u64; 4] {
    std::array::from_fn(|i| COUNTS[i].load(Ordering::Relaxed))
}
