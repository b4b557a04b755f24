//! Space-filling samples for the solvers' global phases.

use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Seeded Latin hypercube in [0, 1]^n.
pub fn latin_hypercube(n: usize, k: usize, seed: u64) -> Vec<Vec<f64>> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut pts = vec![vec![0.0; n]; k];
    for i in 0..n {
        let mut perm: Vec<usize> = (0..k).collect();
        perm.shuffle(&mut rng);
        for (j, p) in pts.iter_mut().enumerate() {
            p[i] = (perm[j] as f64 + rng.random::<f64>()) / k as f64;
        }
    }
    pts
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The defining property (McKay, Beckman and Conover 1979): in every coordinate each of
    /// the k strata [j/k, (j+1)/k) holds exactly one point; and a seed repeats its sample.
    #[test]
    fn every_stratum_of_every_coordinate_holds_one_point() {
        let (n, k) = (4, 13);
        let pts = latin_hypercube(n, k, 5);
        assert_eq!(pts.len(), k);
        for i in 0..n {
            let mut seen = vec![0; k];
            for p in &pts {
                seen[(p[i] * k as f64).floor() as usize] += 1;
            }
            assert!(seen.iter().all(|&c| c == 1), "coordinate {i}: {seen:?}");
        }
        assert_eq!(pts, latin_hypercube(n, k, 5));
        assert_ne!(pts, latin_hypercube(n, k, 6));
    }
}
