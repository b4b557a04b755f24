//! Profiling aid: the cold per-pose frequency solve over the default workspace, in a loop,
//! one pose at a time or in lanes (`batch`); checks that both give the same bits.
use kedopt::analysis::FastModel;
use kedopt::kinematics::Workspace;
use kedopt::mechanism::Design;
use std::time::Instant;

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let reps: usize = a.get(1).and_then(|s| s.parse().ok()).unwrap_or(2000);
    let nev: usize = a.get(2).and_then(|s| s.parse().ok()).unwrap_or(4);
    let batch = a.get(3).map(|s| s == "batch").unwrap_or(false);
    let d = Design::default();
    let mut poses: Vec<_> = Workspace::default_cone()
        .samples()
        .unwrap()
        .iter()
        .map(|s| s.pose)
        .collect();
    if std::env::var_os("SORTED").is_some() {
        let t = |p: &kedopt::kinematics::Pose| p.theta1 * p.theta1 + p.theta2 * p.theta2;
        poses.sort_by(|a, b| t(b).total_cmp(&t(a)));
    }
    let spec = if std::env::var_os("TIMOSHENKO").is_some() {
        kedopt::mechanism::ModelSpec::timoshenko(1)
    } else {
        kedopt::mechanism::ModelSpec::euler_bernoulli(1)
    };
    let model = FastModel::for_modes(&d, spec, nev).unwrap();
    let mut s = model.session();
    let one: Vec<Vec<f64>> = poses
        .iter()
        .map(|&p| s.frequencies(p, nev, false).unwrap())
        .collect();
    let lanes = s.frequencies_batch(&poses, nev).unwrap();
    let same = one
        .iter()
        .zip(&lanes)
        .all(|(x, y)| x.iter().zip(y).all(|(u, v)| u.to_bits() == v.to_bits()));
    assert!(same, "batch differs from one by one");
    let mut acc = 0.0;
    if a.get(3).map(|s| s == "ab").unwrap_or(false) {
        // interleaved: one sweep each way per rep, so both see the same machine
        let (mut ts, mut tb, mut r) = (Vec::new(), Vec::new(), Vec::new());
        for _ in 0..reps {
            let t = Instant::now();
            for &p in &poses {
                acc += s.frequencies(p, nev, false).unwrap()[0];
            }
            let x = t.elapsed().as_secs_f64() / poses.len() as f64 * 1e6;
            let t = Instant::now();
            acc += s.frequencies_batch(&poses, nev).unwrap()[0][0];
            let y = t.elapsed().as_secs_f64() / poses.len() as f64 * 1e6;
            ts.push(x);
            tb.push(y);
            r.push(y / x);
        }
        for v in [&mut ts, &mut tb, &mut r] {
            v.sort_by(f64::total_cmp);
        }
        let h = reps / 2;
        println!(
            "one by one {:.2} us/pose, lanes {:.2} us/pose, ratio {:.3} (medians) acc {acc}",
            ts[h], tb[h], r[h]
        );
        return;
    }
    let mut times = Vec::new();
    for _ in 0..reps {
        let t = Instant::now();
        if batch {
            acc += s.frequencies_batch(&poses, nev).unwrap()[0][0];
        } else {
            for &p in &poses {
                acc += s.frequencies(p, nev, false).unwrap()[0];
            }
        }
        times.push(t.elapsed().as_secs_f64() / poses.len() as f64 * 1e6);
    }
    times.sort_by(f64::total_cmp);
    println!(
        "median {:.2} us/pose (p25 {:.2}) acc {acc}",
        times[times.len() / 2],
        times[times.len() / 4]
    );
}
