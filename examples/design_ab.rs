//! Profiling aid: a design over the default grid on two threads, as the optimiser evaluates it.
use kedopt::analysis::workspace_frequencies_on;
use kedopt::exec::Executor;
use kedopt::kinematics::Workspace;
use kedopt::mechanism::Design;
use std::time::Instant;

fn main() {
    let reps: usize = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(300);
    let nev: usize = std::env::args()
        .nth(2)
        .and_then(|s| s.parse().ok())
        .unwrap_or(1);
    let d = Design::default();
    let poses: Vec<_> = Workspace::default_cone()
        .samples()
        .unwrap()
        .iter()
        .map(|s| s.pose)
        .collect();
    let exec = Executor::tuned();
    let pool = exec.pool_builder(2).build().unwrap();
    let mut t = Vec::new();
    pool.install(|| {
        for _ in 0..reps {
            let t0 = Instant::now();
            std::hint::black_box(workspace_frequencies_on(&exec, &d, &poses, 1, nev).unwrap());
            t.push(t0.elapsed().as_secs_f64() * 1e3);
        }
    });
    t.sort_by(f64::total_cmp);
    println!("{:.3} ms/design (median of {reps})", t[reps / 2]);
}
