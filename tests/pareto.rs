//! The Pareto sweep on a small study: every front point feasible for its cap, the front
//! non-dominated with F increasing in mass, the point at the Table 1 mass better than the
//! Table 1 design, one shared cache (no design evaluated twice), every point's certified F
//! against a dense polar grid, and the same front with one and two threads.

mod common;
use common::{kedopt, polar_min_of, tmp};

fn run(dir: &std::path::Path, threads: &str) -> serde_json::Value {
    let out = kedopt()
        .env("RAYON_NUM_THREADS", threads)
        .args(["run", "tests/studies/pareto_small.toml", "-o"])
        .arg(dir)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_str(&std::fs::read_to_string(dir.join("results.json")).unwrap()).unwrap()
}

#[test]
fn small_sweep_gives_a_feasible_increasing_front() {
    let dir = tmp("pareto-2");
    let r = run(&dir, "2");
    let front = r["front"].as_array().unwrap();
    assert!(front.len() >= 4, "{} points", front.len());
    let mut last = (0.0, 0.0);
    for p in front {
        let (m, f, cap) = (
            p["mass_kg"].as_f64().unwrap(),
            p["objective_hz"].as_f64().unwrap(),
            p["cap_kg"].as_f64().unwrap(),
        );
        assert!(m <= cap * (1.0 + 1e-9), "feasible: {m} <= {cap}");
        assert!(
            m > last.0 && f > last.1,
            "F increases with mass: {last:?} then ({m}, {f})"
        );
        assert_eq!(p["design"].as_object().unwrap().len(), 17);
        last = (m, f);
    }
    let at_table1 = front
        .iter()
        .find(|p| (p["cap_kg"].as_f64().unwrap() - 22.318).abs() < 1e-9)
        .expect("a point at the Table 1 mass");
    let baseline = r["baseline"]["objective_hz"].as_f64().unwrap();
    // Timoshenko beams, a pareto study's default (issue 13): 80.314 Hz on the 5 x 5 grid as on
    // the 9 x 9 (tests/eval_protocol.rs); Euler-Bernoulli: MODEL.md's 80.976 Hz.
    assert!(
        (baseline - 80.314).abs() < 5e-3,
        "Table 1 design: {baseline}"
    );
    assert!(at_table1["objective_hz"].as_f64().unwrap() > baseline);

    // One shared cache: no design appears twice among the evaluated rows of history.csv.
    let hist = std::fs::read_to_string(dir.join("history.csv")).unwrap();
    let mut seen = std::collections::HashSet::new();
    let mut evaluated = 0;
    // (lines starting with `#` are the solvers' events, e.g. a restart)
    for line in hist.lines().skip(1).filter(|l| !l.starts_with('#')) {
        let f: Vec<&str> = line.split(',').collect();
        // Columns: run, id, solver, 3 variables, objective, mass, feasible, wall_s, error, ...
        if f[10].starts_with("screened") {
            continue;
        }
        evaluated += 1;
        assert!(
            seen.insert(f[3..6].join(",")),
            "design evaluated twice: {line}"
        );
    }
    assert_eq!(evaluated as u64, r["evaluations"].as_u64().unwrap());

    // Issue 13: every front point carries its certified F: never above the point's grid F,
    // and within 0.05 % of the least f1 over the 65 x 65 polar grid (which samples the rim)
    // either way (common::polar_min_of).
    let study = kedopt::study::Study::load("tests/studies/pareto_small.toml").unwrap();
    for p in front {
        let grid = p["objective_hz"].as_f64().unwrap();
        let cert = p["certified_hz"]
            .as_f64()
            .expect("certified F of a front point");
        assert!(
            cert <= grid + 1e-9 * grid,
            "certified {cert} above grid {grid}"
        );
        let mut d = study.design().clone();
        for (k, v) in p["design"].as_object().unwrap() {
            d.set(k, v.as_f64().unwrap()).unwrap();
        }
        let polar = polar_min_of(&d, study.model(), 30f64.to_radians(), 65);
        let rel = (cert - polar) / polar;
        assert!(
            rel.abs() <= 5e-4,
            "cap {}: certified {cert} vs polar {polar} ({rel:e})",
            p["cap_kg"]
        );
    }

    // Deterministic whatever the thread count.
    let one = run(&tmp("pareto-1"), "1");
    assert_eq!(one["front"], r["front"]);
    assert_eq!(one["evaluations"], r["evaluations"]);
}
