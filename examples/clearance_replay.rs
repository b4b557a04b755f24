//! Profile helper for the clearance constraint: `cargo run --release --example
//! clearance_replay -- STUDY HISTORY.csv [repeats]` runs the exact workspace test on every
//! design of a run's history (in its order, on one thread, each repeat with nothing memoised)
//! and then the rows the solver asks for, and prints the medians. Run it under
//! `perf record` to see where the clearance's time goes. With `THRASH=1` each test starts
//! with a cold cache (4 MB written between tests); with `EVAL=1` each follows one FE
//! evaluation of the study's start, as in a run, where the model's solves come between the
//! tests and take the caches (measured: about 1.8 times the warm test; `THRASH` gives 1.2).
//! `WINDOW=a-b` evaluates only before tests a..b and runs those through `windowed_check`, so
//! that `valgrind --tool=callgrind --cache-sim=yes --toggle-collect='*windowed_check*'`
//! profiles the middle of a run, traces built, as a run meets it.

use kedopt::optim::Problem;

// the binary's allocator, so that the profile's allocations cost what they cost in a run
#[global_allocator]
static GLOBAL: mimalloc::MiMalloc = mimalloc::MiMalloc;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// The exact test of the windowed designs (a symbol of its own to collect a profile in).
#[inline(never)]
fn windowed_check(problem: &kedopt::ked::KedProblem, x: &[f64]) -> bool {
    problem.explicit_check(x).is_err()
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
    let (mut test, mut vals, mut grads, mut again, mut viol, mut learn) =
        (vec![], vec![], vec![], vec![], vec![], vec![]);
    let mut refused = 0;
    // (the module docs say what each setting does)
    let thrash = std::env::var("THRASH").is_ok();
    let eval = std::env::var("EVAL").is_ok();
    let window: Option<(usize, usize)> = std::env::var("WINDOW").ok().map(|w| {
        let (a, b) = w.split_once('-').expect("WINDOW=a-b");
        (a.parse().expect("a"), b.parse().expect("b"))
    });
    for _ in 0..repeats {
        let problem = kedopt::ked::KedProblem::from_study(&study);
        let start = problem.start.clone();
        let mut junk = vec![0u8; 4 << 20];
        let mut spent = 0.0;
        refused = 0;
        for (n, x) in xs.iter().enumerate() {
            let in_window = window.is_none_or(|(a, b)| (a..b).contains(&n));
            if thrash {
                for (i, b) in junk.iter_mut().enumerate() {
                    *b = b.wrapping_add(i as u8);
                }
                std::hint::black_box(&junk);
            }
            if eval && in_window {
                std::hint::black_box(problem.evaluate(&start));
            }
            let t0 = std::time::Instant::now();
            let verdict = if window.is_some() && in_window {
                windowed_check(&problem, x)
            } else {
                problem.explicit_check(x).is_err()
            };
            if verdict {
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
        // the same designs learnt from by a run that starts with nothing learnt (a Pareto
        // cap preloads every earlier cap's records), twice: the second pass adds nothing
        let fresh = problem.with_fresh_rows();
        let t5 = std::time::Instant::now();
        for _ in 0..2 {
            for x in &xs {
                fresh.learn(x);
            }
        }
        learn.push(t5.elapsed().as_secs_f64() / 2.0);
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
        "least of {repeats}: exact test {:.1} us, known design {:.2} us, learnt from {:.2} us, violation check {:.2} us, row values {:.1} us, rows with gradients {:.1} us",
        least(&test),
        least(&again),
        least(&learn),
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
