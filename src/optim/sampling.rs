//! Space-filling samples for the solvers' global phases.

use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::evaluator::Record;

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

/// The starts a screened sample gives: its feasible points `us` (evaluated as `recs`, in the
/// same order) best first (higher objective; ties: lower id), each kept only if farther than
/// `apart` (by `dist`) from every one kept before, at most `count`.
pub fn distinct_best(
    us: &[Vec<f64>],
    recs: &[Record],
    count: usize,
    apart: f64,
    dist: impl Fn(&[f64], &[f64]) -> f64,
) -> Vec<Vec<f64>> {
    let mut order: Vec<usize> = (0..recs.len()).filter(|&i| recs[i].feasible).collect();
    order.sort_by(|&a, &b| {
        let (fa, fb) = (recs[a].objective.unwrap(), recs[b].objective.unwrap());
        fb.total_cmp(&fa).then(recs[a].id.cmp(&recs[b].id))
    });
    let mut starts: Vec<Vec<f64>> = Vec::new();
    for i in order {
        if starts.len() >= count {
            break;
        }
        if starts.iter().all(|s| dist(s, &us[i]) > apart) {
            starts.push(us[i].clone());
        }
    }
    starts
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Best first, ties by the lower id, infeasible ones skipped, a point within `apart` of
    /// one kept skipped, at most `count` (cases by hand).
    #[test]
    fn distinct_best_takes_the_best_feasible_points_apart() {
        let rec = |id: usize, f: f64, feasible: bool| Record {
            id,
            solver: "t".into(),
            x: vec![],
            objective: Some(f),
            mass: 0.0,
            feasible,
            per_pose: vec![f],
            ..Default::default()
        };
        let us = vec![
            vec![0.0, 0.0],
            vec![1.0, 0.0],
            vec![1.05, 0.0],
            vec![0.0, 1.0],
            vec![0.5, 0.5],
        ];
        let recs = vec![
            rec(4, 3.0, true),
            rec(3, 5.0, true),
            rec(2, 5.0, true),  // ties with id 3: taken first; id 3 is 0.05 from it
            rec(1, 9.0, false), // the best value, but infeasible
            rec(0, 1.0, true),
        ];
        let d = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| (x - y).abs()).sum::<f64>();
        assert_eq!(
            distinct_best(&us, &recs, 3, 0.1, d),
            vec![vec![1.05, 0.0], vec![0.0, 0.0], vec![0.5, 0.5]]
        );
        assert_eq!(distinct_best(&us, &recs, 1, 0.1, d), vec![vec![1.05, 0.0]]);
    }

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
