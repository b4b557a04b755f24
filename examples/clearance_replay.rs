//! Profile helper for the clearance constraint: `cargo run --release --example
//! clearance_replay -- STUDY HISTORY.csv [repeats]` runs the exact workspace test on every
//! design of a run's history (in its order, on one thread, each repeat with nothing memoised)
//! and then the rows the solver asks for, and prints the medians. Run it under
//! `perf record` to see where the clearance's time goes. With `THRASH=1` each test starts
//! with a cold cache (4 MB written between tests), as in a run where the FE solves come
//! between them (measured: +17 % a test).

use kedopt::optim::Problem;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let mut args = std::env::args().skip(1);
    let path = args
        .next()
        .unwrap_or_else(|| "studies/optimise.toml".into());
    let hist = args.next().expect("a history.csv");
    let repeats: usize = args.next().and_then(|s| s.parse().ok()).unwrap_or(5);
    let study = kedopt::study::Study::load(std::path::Path::new(&path)).expect("study");
    let keys = kedopt::ked::KedProblem::from_study(&study).keys;
    let text = std::fs::read_to_string(hist).expect("history");
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().expect("header").split(',').collect();
    let cols: Vec<usize> = keys
        .iter()
        .map(|k| header.iter().position(|h| h == k).expect("key column"))
        .collect();
    let xs: Vec<Vec<f64>> = lines
        .filter(|l| !l.starts_with('#'))
        .filter_map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            cols.iter().map(|&c| f.get(c)?.parse().ok()).collect()
        })
        .collect();
    let (mut test, mut vals, mut grads, mut again, mut viol) =
        (vec![], vec![], vec![], vec![], vec![]);
    let mut refused = 0;
    for _ in 0..repeats {
        let problem = kedopt::ked::KedProblem::from_study(&study);
        let thrash = std::env::var("THRASH").is_ok();
        let mut junk = vec![0u8; 4 << 20];
        let mut spent = 0.0;
        refused = 0;
        for x in &xs {
            if thrash {
                for (i, b) in junk.iter_mut().enumerate() {
                    *b = b.wrapping_add(i as u8);
                }
                std::hint::black_box(&junk);
            }
            let t0 = std::time::Instant::now();
            if problem.explicit_check(x).is_err() {
                refused += 1;
            }
            spent += t0.elapsed().as_secs_f64();
        }
        test.push(spent);
        // the same designs again: the memo's answers (a Pareto run re-judges every earlier
        // cap's records against its own cap)
        let t3 = std::time::Instant::now();
        for x in &xs {
            std::hint::black_box(problem.explicit_check(x).is_err());
        }
        again.push(t3.elapsed().as_secs_f64());
        let t1 = std::time::Instant::now();
        for x in &xs {
            std::hint::black_box(problem.explicit_values(x));
        }
        vals.push(t1.elapsed().as_secs_f64());
        let t2 = std::time::Instant::now();
        for x in &xs {
            std::hint::black_box(problem.explicit_rows(x));
        }
        grads.push(t2.elapsed().as_secs_f64());
        // the violation check the solver's inner loops make (nothing memoised at these
        // points: nothing earlier in this repeat asked for a violation)
        let t4 = std::time::Instant::now();
        for x in &xs {
            std::hint::black_box(problem.explicit_violation(x, 2e-9));
        }
        viol.push(t4.elapsed().as_secs_f64());
    }
    let n = xs.len() as f64;
    let least = |v: &[f64]| v.iter().copied().fold(f64::INFINITY, f64::min) * 1e6 / n;
    eprintln!(
        "least of {repeats}: exact test {:.1} us, known design {:.2} us, violation check {:.2} us, row values {:.1} us, rows with gradients {:.1} us",
        least(&test),
        least(&again),
        least(&viol),
        least(&vals),
        least(&grads)
    );
    println!(
        "{} designs, {refused} refused; medians of {repeats}: exact test {:.1} us a design, row values {:.1} us, rows with gradients {:.1} us",
        xs.len(),
        median(test) * 1e6 / n,
        median(vals) * 1e6 / n,
        median(grads) * 1e6 / n
    );
}
