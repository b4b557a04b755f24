//! Profiling aid: Euler-Bernoulli against Timoshenko sweeps of the paper design over the default grid,
//! interleaved, `cargo run --release --example timo_ab -- [pairs] [lanes]`: one pose at a time, or
//! (any second argument) four to the lanes as a design evaluation runs them; prints the median
//! ratio Timoshenko / Euler-Bernoulli of the pairs.
use kedopt::analysis::FastModel;
use kedopt::kinematics::Workspace;
use kedopt::mechanism::{Design, ModelSpec};
use std::time::Instant;
fn main() {
    let reps: usize = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(300);
    let lanes = std::env::args().nth(2).is_some();
    let d = Design::default();
    let poses: Vec<_> = Workspace::default_cone()
        .samples()
        .unwrap()
        .iter()
        .map(|s| s.pose)
        .collect();
    // (the lanes take the poses in the order a design's sweep does: largest tilt first)
    let sorted: Vec<_> = kedopt::analysis::schedule::sweep_order(&poses)
        .into_iter()
        .map(|i| poses[i])
        .collect();
    let me = FastModel::for_modes(&d, ModelSpec::euler_bernoulli(1), 4).unwrap();
    let mt = FastModel::for_modes(&d, ModelSpec::timoshenko(1), 4).unwrap();
    let (mut se, mut st) = (me.session(), mt.session());
    let mut r = Vec::new();
    let (mut ea, mut tb) = (Vec::new(), Vec::new());
    let mut acc = 0.0;
    for _ in 0..reps {
        let t = Instant::now();
        if lanes {
            acc += se.frequencies_batch(&sorted, 4).unwrap()[0][0];
        } else {
            for &p in &poses {
                acc += se.frequencies(p, 4, false).unwrap()[0];
            }
        }
        let a = t.elapsed().as_secs_f64();
        let t = Instant::now();
        if lanes {
            acc += st.frequencies_batch(&sorted, 4).unwrap()[0][0];
        } else {
            for &p in &poses {
                acc += st.frequencies(p, 4, false).unwrap()[0];
            }
        }
        let b = t.elapsed().as_secs_f64();
        r.push(b / a);
        ea.push(a);
        tb.push(b);
    }
    for v in [&mut r, &mut ea, &mut tb] {
        v.sort_by(f64::total_cmp);
    }
    let us = |v: &[f64]| v[reps / 2] * 1e6 / poses.len() as f64;
    println!(
        "timo/eb ratio median {:.3} p25 {:.3} p75 {:.3}; per pose (medians) EB {:.1} us, Timoshenko {:.1} us; acc {acc}",
        r[reps / 2],
        r[reps / 4],
        r[3 * reps / 4],
        us(&ea),
        us(&tb)
    );
}
