//! `kedopt bench STUDY [--json] [--out FILE]`: timings of the per-pose and per-design
//! evaluation (fast path and dense oracle), thread scaling, mesh and grid scaling. Medians of
//! many repetitions. On the headline study (`paper`) or with `--out`, also writes the Markdown
//! report (default `reports/performance.md`).

use std::path::{Path, PathBuf};
use std::time::Instant;

use serde_json::{json, Value};

use super::CliError;
use crate::analysis::{pose_frequencies_dense, workspace_frequencies_on, FastModel};
use crate::exec::Executor;
use crate::kinematics::{Pose, Workspace};
use crate::mechanism::ModelSpec;
use crate::study::Study;

/// The optimise run a certification's cost is set against: the default budget.
const CERT_RUN_EVALUATIONS: usize = 600;

use crate::run::solvers::median;

fn rt(e: impl std::fmt::Display) -> CliError {
    CliError::Runtime(e.to_string())
}

fn poses_of(ws: &Workspace) -> Result<Vec<Pose>, CliError> {
    Ok(ws.samples().map_err(rt)?.iter().map(|s| s.pose).collect())
}

/// Median microseconds per pose of the fast path (assembly + elimination + `nev` lowest
/// frequencies, frame rebuilt per pose), one thread, over `reps` sweeps of `poses`.
fn fast_us_per_pose(
    model: &FastModel,
    poses: &[Pose],
    nev: usize,
    reps: usize,
) -> Result<f64, CliError> {
    Ok(fast_sweeps_us(model, poses, nev, reps)?.0)
}

/// The measurement of [`fast_us_per_pose`]: `(median over every pose of every sweep, 25th
/// percentile of the per-sweep medians)`. The second is the machine's undisturbed speed, for
/// context beside the median (a shared VM has phases in which everything runs up to twice as
/// slow).
fn fast_sweeps_us(
    model: &FastModel,
    poses: &[Pose],
    nev: usize,
    reps: usize,
) -> Result<(f64, f64), CliError> {
    let mut s = model.session();
    let mut t = Vec::with_capacity(reps * poses.len());
    let mut sweeps = Vec::with_capacity(reps);
    for _ in 0..reps {
        let mut sweep = Vec::with_capacity(poses.len());
        for &p in poses {
            s.reset();
            let t0 = Instant::now();
            let f = s.frequencies(p, nev, false).map_err(rt)?;
            sweep.push(t0.elapsed().as_secs_f64() * 1e6);
            std::hint::black_box(f);
        }
        t.extend_from_slice(&sweep);
        sweeps.push(median(&mut sweep));
    }
    sweeps.sort_by(f64::total_cmp);
    let quiet = sweeps.get(sweeps.len() / 4).copied().unwrap_or(f64::NAN);
    Ok((median(&mut t), quiet))
}

/// Microseconds per pose of a design's sweep, one thread, `reps` times each way, interleaved
/// sweep by sweep so that both see the same machine: one pose at a time (as
/// [`fast_sweeps_us`]) and four poses to the lanes in the sweep's order
/// ([`crate::analysis::PoseSession::frequencies_batch`], as every design evaluation runs
/// them): `(median one at a time, median in lanes, median of the per-rep ratios)`.
fn lanes_sweeps_us(
    model: &FastModel,
    poses: &[Pose],
    nev: usize,
    reps: usize,
) -> Result<(f64, f64, f64), CliError> {
    let order = crate::analysis::schedule::sweep_order(poses);
    let sorted: Vec<Pose> = order.iter().map(|&i| poses[i]).collect();
    let mut s = model.session();
    let (mut one, mut lanes, mut ratio) = (Vec::new(), Vec::new(), Vec::new());
    let per_pose = |t: Instant| t.elapsed().as_secs_f64() * 1e6 / poses.len().max(1) as f64;
    for _ in 0..reps {
        let t = Instant::now();
        for &p in &sorted {
            std::hint::black_box(s.frequencies(p, nev, false).map_err(rt)?);
        }
        let a = per_pose(t);
        let t = Instant::now();
        std::hint::black_box(s.frequencies_batch(&sorted, nev).map_err(rt)?);
        let b = per_pose(t);
        one.push(a);
        lanes.push(b);
        ratio.push(b / a);
    }
    Ok((median(&mut one), median(&mut lanes), median(&mut ratio)))
}

/// Median microseconds per pose of the frequency solve alone, of the same solve with the
/// static response at the tool, and of the static response alone (frame, assembly, one
/// Cholesky of K), one thread, `nev` modes: the three are timed interleaved pose by pose, so
/// the machine's slow phases hit them alike (issue 21: at most +25 % with the stiffness).
fn stiffness_us_per_pose(
    model: &FastModel,
    poses: &[Pose],
    nev: usize,
    reps: usize,
    load: &crate::analysis::ToolLoad,
) -> Result<[f64; 3], CliError> {
    let mut s = model.session();
    let mut t: [Vec<f64>; 3] = Default::default();
    for _ in 0..reps {
        for &p in poses {
            s.reset();
            let t0 = Instant::now();
            std::hint::black_box(s.frequencies(p, nev, false).map_err(rt)?);
            let t1 = Instant::now();
            std::hint::black_box(s.frequencies_and_stiffness(p, nev, load).map_err(rt)?);
            let t2 = Instant::now();
            std::hint::black_box(s.stiffness(p, load).map_err(rt)?);
            let t3 = Instant::now();
            for (v, d) in t.iter_mut().zip([t1 - t0, t2 - t1, t3 - t2]) {
                v.push(d.as_secs_f64() * 1e6);
            }
        }
    }
    Ok(t.map(|mut v| median(&mut v)))
}

/// Median microseconds of the phases (frame, assembly, solve) of one pose, as
/// [`fast_us_per_pose`].
fn fast_phases_us(
    model: &FastModel,
    poses: &[Pose],
    nev: usize,
    reps: usize,
) -> Result<[f64; 3], CliError> {
    let mut s = model.session();
    let mut t: [Vec<f64>; 3] = Default::default();
    for _ in 0..reps {
        for &p in poses {
            let ph = s.phase_times(p, nev).map_err(rt)?;
            for (v, x) in t.iter_mut().zip(ph) {
                v.push(x * 1e6);
            }
        }
    }
    Ok(t.map(|mut v| median(&mut v)))
}

fn dense_us_per_pose(
    study: &Study,
    model: ModelSpec,
    poses: &[Pose],
    nev: usize,
    reps: usize,
) -> Result<f64, CliError> {
    let mut t = Vec::new();
    for _ in 0..reps {
        for &p in poses {
            let t0 = Instant::now();
            let f = pose_frequencies_dense(study.design(), p, model, nev).map_err(rt)?;
            t.push(t0.elapsed().as_secs_f64() * 1e6);
            std::hint::black_box(f);
        }
    }
    Ok(median(&mut t))
}

/// Milliseconds per design (model analysis + all poses) in a pool of one thread and in a pool
/// of two. The timed loop runs on a worker of the pool, as `kedopt` runs its commands. The two
/// pools alternate in blocks of [`BLOCK`] runs so that both see the same load on a shared
/// machine: `(median 1 thread, median 2 threads, median over blocks of the ratio of the
/// blocks' medians, share of the 2-thread runs taking at least 0.9 of their block's 1-thread
/// median)`. The last counts designs whose helper thread hardly took part (before the pools'
/// workers were pinned to their own CPUs, [`crate::exec`], a woken helper often landed on
/// the caller's CPU and shared it for a millisecond or two).
fn ms_per_design(
    study: &Study,
    model: ModelSpec,
    poses: &[Pose],
    nev: usize,
    reps: usize,
    exec: &Executor,
) -> Result<(f64, f64, f64, f64), CliError> {
    const BLOCK: usize = 6;
    let pool = |threads| exec.pool_builder(threads).build().map_err(rt);
    let (p1, p2) = (pool(1)?, pool(2)?);
    let block = |pool: &rayon::ThreadPool, n: usize| -> Result<Vec<f64>, CliError> {
        pool.install(|| {
            (0..n)
                .map(|_| {
                    let t0 = Instant::now();
                    let f = workspace_frequencies_on(exec, study.design(), poses, model, nev)
                        .map_err(rt)?;
                    let t = t0.elapsed().as_secs_f64() * 1e3;
                    std::hint::black_box(f);
                    Ok(t)
                })
                .collect()
        })
    };
    let (mut t1, mut t2, mut ratio) = (Vec::new(), Vec::new(), Vec::new());
    let mut done = 0;
    let mut stalled = 0;
    while done < reps {
        let n = BLOCK.min(reps - done);
        let mut a = block(&p1, n)?;
        let mut b = block(&p2, n)?;
        t1.extend_from_slice(&a);
        t2.extend_from_slice(&b);
        let ma = median(&mut a);
        stalled += b.iter().filter(|&&t| t >= 0.9 * ma).count();
        ratio.push(ma / median(&mut b));
        done += n;
    }
    let share = stalled as f64 / reps.max(1) as f64;
    Ok((median(&mut t1), median(&mut t2), median(&mut ratio), share))
}

fn cpu_model() -> String {
    std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split(':').nth(1))
                .map(|x| x.trim().to_string())
        })
        .unwrap_or_else(|| "unknown".into())
}

pub fn bench(
    study: &Study,
    solver_study: Option<&Study>,
    json_out: bool,
    out: Option<PathBuf>,
    exec: &Executor,
) -> Result<(), CliError> {
    crate::analysis::init_threads();
    let spec = study.model();
    let poses: Vec<Pose> = study.samples.iter().map(|s| s.pose).collect();
    let nev = 4;
    let nproc = std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1);
    let cpu = cpu_model();
    let model = FastModel::new(study.design(), spec).map_err(rt)?;
    let n = model.n();
    eprintln!("bench `{}`: n = {n}, {} poses", study.name(), poses.len());

    // Agreement with the oracle over the workspace (and the dense timing).
    let mut max_rel = 0.0f64;
    {
        let mut s = model.session();
        for &p in &poses {
            let f = s.frequencies(p, nev, false).map_err(rt)?;
            let d = pose_frequencies_dense(study.design(), p, spec, nev).map_err(rt)?;
            for (a, b) in f.iter().zip(&d) {
                // Relative difference of eigenvalues (f^2).
                max_rel = max_rel.max(((a * a) - (b * b)).abs() / (b * b));
            }
        }
    }
    const REPS_POSE: usize = 40;
    // 20 blocks of 6: the ratio's median over blocks moved by up to 0.05 between runs at 10
    const REPS_DESIGN: usize = 120;
    // one busy second on a 20-run row once made the 197-pose median 35 % high
    const REPS_GRID: usize = 42;
    let (us_fast, us_quiet) = fast_sweeps_us(&model, &poses, nev, REPS_POSE)?;
    let us_fast1 = fast_us_per_pose(&model, &poses, 1, REPS_POSE)?;
    // issue 22: a design's poses four at a time, against one at a time; nev 1 on the
    // optimiser's model (nev + 1 home values), Timoshenko beams on the same grid
    let lanes4 = lanes_sweeps_us(&model, &poses, nev, 2 * REPS_POSE)?;
    let model1 = FastModel::for_modes(study.design(), spec, 1).map_err(rt)?;
    let lanes1 = lanes_sweeps_us(&model1, &poses, 1, 2 * REPS_POSE)?;
    let lanes_timo = {
        let mt = FastModel::new(study.design(), ModelSpec::timoshenko(spec.mesh)).map_err(rt)?;
        let me =
            FastModel::new(study.design(), ModelSpec::euler_bernoulli(spec.mesh)).map_err(rt)?;
        // interleaved: Euler-Bernoulli, then Timoshenko, per rep
        let (mut a, mut b, mut r) = (Vec::new(), Vec::new(), Vec::new());
        for _ in 0..REPS_POSE {
            let (_, x, _) = lanes_sweeps_us(&me, &poses, nev, 1)?;
            let (_, y, _) = lanes_sweeps_us(&mt, &poses, nev, 1)?;
            a.push(x);
            b.push(y);
            r.push(y / x);
        }
        (median(&mut a), median(&mut b), median(&mut r))
    };
    eprintln!(
        "per pose in a design's sweep, four at a time: nev {nev} {:.1} us (one at a time {:.1} us, ratio {:.3}); nev 1 {:.1} us ({:.1}, {:.3}); Timoshenko {:.1} us against Euler-Bernoulli {:.1} us ({:.3})",
        lanes4.1, lanes4.0, lanes4.2, lanes1.1, lanes1.0, lanes1.2, lanes_timo.1, lanes_timo.0, lanes_timo.2
    );
    let us_dense = dense_us_per_pose(study, spec, &poses, nev, 3)?;
    let phases = fast_phases_us(&model, &poses, nev, REPS_POSE / 2)?;
    let load = study.tool_load();
    let stiff1 = stiffness_us_per_pose(&model, &poses, 1, REPS_POSE / 2, &load)?;
    let stiff4 = stiffness_us_per_pose(&model, &poses, nev, REPS_POSE / 2, &load)?;
    eprintln!(
        "per pose with the stiffness at the tool: nev 1 {:.1} -> {:.1} us ({:+.1} %), nev {nev} {:.1} -> {:.1} us ({:+.1} %); the stiffness alone {:.1} us",
        stiff1[0],
        stiff1[1],
        100.0 * (stiff1[1] / stiff1[0] - 1.0),
        stiff4[0],
        stiff4[1],
        100.0 * (stiff4[1] / stiff4[0] - 1.0),
        stiff1[2]
    );
    eprintln!("per pose: fast {us_fast:.1} us (nev 1: {us_fast1:.1}), dense {us_dense:.1} us");
    let (t1, t2, speedup, stalled) = ms_per_design(study, spec, &poses, nev, REPS_DESIGN, exec)?;
    let (t1n1, t2n1, _, stalled1) = ms_per_design(study, spec, &poses, 1, REPS_DESIGN, exec)?;
    let dense_design = us_dense * poses.len() as f64 / 1e3;
    eprintln!(
        "per design: {t1:.3} ms (1 thread), {t2:.3} ms (2 threads); nev 1: {t1n1:.3} / {t2n1:.3}"
    );

    // Certification (issue 13): the certified workspace minimum of the study's design against
    // the design evaluations an optimiser makes (nev 1, this executor). An optimise run
    // certifies two designs, the study's and the optimum.
    const REPS_CERT: usize = 7;
    let grid_f1: Vec<f64> = workspace_frequencies_on(exec, study.design(), &poses, spec, 1)
        .map_err(rt)?
        .iter()
        .map(|f| f[0])
        .collect();
    // on a 2-thread pool, as the design evaluations it is measured against
    let p2 = exec.pool_builder(2).build().map_err(rt)?;
    let mut cert_ms = Vec::with_capacity(REPS_CERT);
    let mut cert_solves = 0;
    for _ in 0..REPS_CERT {
        let t = Instant::now();
        let c = p2
            .install(|| {
                crate::run::certify::certify_minimum(
                    study.design(),
                    spec,
                    &study.workspace,
                    &study.samples,
                    &grid_f1,
                    exec,
                )
            })
            .map_err(rt)?;
        cert_ms.push(t.elapsed().as_secs_f64() * 1e3);
        cert_solves = c.evaluations;
    }
    let cert_ms = median(&mut cert_ms);
    let cert_designs = cert_ms / t2n1;
    let cert_share = 2.0 * cert_designs / CERT_RUN_EVALUATIONS as f64;
    eprintln!(
        "certified minimum: {cert_ms:.1} ms ({cert_solves} pose solves), {cert_designs:.1} designs' worth"
    );

    // Clearance (issue 24): the exact test of one design over the continuous workspace, as an
    // optimiser runs it for every evaluated design (threshold min_clearance_m = 0), and the
    // full table a report makes, each against one design evaluation (nev 1, 2 threads).
    let search = crate::mechanism::clearance::ClearanceSearch::new(&study.workspace);
    let mut test_ms = Vec::new();
    let mut table_ms = Vec::new();
    for _ in 0..REPS_CERT {
        let t = Instant::now();
        std::hint::black_box(search.search(study.design(), crate::ked::CLEARANCE_SAFETY));
        test_ms.push(t.elapsed().as_secs_f64() * 1e3);
        let t = Instant::now();
        std::hint::black_box(search.all_pairs(study.design()));
        table_ms.push(t.elapsed().as_secs_f64() * 1e3);
    }
    let clear_test_ms = median(&mut test_ms);
    let clear_table_ms = median(&mut table_ms);
    eprintln!(
        "clearance: exact test {clear_test_ms:.3} ms ({:.2} designs' worth), report table {clear_table_ms:.1} ms",
        clear_test_ms / t2n1
    );

    // Mesh scaling.
    let mut mesh_rows = Vec::new();
    for m in [1usize, 2, 4, 8] {
        let ms = ModelSpec { mesh: m, ..spec };
        let md = FastModel::new(study.design(), ms).map_err(rt)?;
        let reps = match m {
            1 => 20,
            2 => 10,
            4 => 4,
            _ => 2,
        };
        let us = fast_us_per_pose(&md, &poses, nev, reps)?;
        let (_, ul, _) = lanes_sweeps_us(&md, &poses, nev, reps)?;
        let dreps_poses = if m >= 4 {
            &poses[..5.min(poses.len())]
        } else {
            &poses[..]
        };
        let ud = dense_us_per_pose(study, ms, dreps_poses, nev, 1)?;
        eprintln!(
            "mesh {m}: n = {}, fast {us:.1} us (four at a time {ul:.1} us), dense {ud:.1} us",
            md.n()
        );
        mesh_rows.push((m, md.n(), us, ud, ul));
    }
    // Grid scaling.
    let mut grid_rows = Vec::new();
    for g in [5usize, 9, 13, 17] {
        let ws = match &study.workspace {
            Workspace::Cone { tilt_max, .. } => Workspace::Cone {
                tilt_max: *tilt_max,
                n: g,
            },
            Workspace::Box { theta1, theta2, .. } => Workspace::Box {
                theta1: *theta1,
                theta2: *theta2,
                n1: g,
                n2: g,
            },
        };
        let ps = poses_of(&ws)?;
        let (a, b, _, st) = ms_per_design(study, spec, &ps, nev, REPS_GRID, exec)?;
        eprintln!(
            "grid {g}: {} poses, {a:.3} ms (1 thread), {b:.3} ms (2 threads)",
            ps.len()
        );
        grid_rows.push((g, ps.len(), a, b, st));
    }

    // The solver's own cost (issue 19): the optimise study's run replayed from its history,
    // and the synthetic max-min at n = 17 and n = 50.
    let solver_j = match solver_study {
        Some(os) => Some(solver_section(os, exec)?),
        None => None,
    };

    let (n1, u1) = (mesh_rows[0].1 as f64, mesh_rows[0].2);
    let (n8, u8) = (mesh_rows[3].1 as f64, mesh_rows[3].2);
    let mesh_exponent = (u8 / u1).ln() / (n8 / n1).ln();
    let mesh_exponent_lanes = (mesh_rows[3].4 / mesh_rows[0].4).ln() / (n8 / n1).ln();
    // Growth exponent of the time per design in the pose count, from the default grid (9) to
    // the finest (17); the smallest grid is left out, its time is mostly the per-design setup.
    let (p9, t9) = (grid_rows[1].1 as f64, grid_rows[1].2);
    let (p17, t17) = (grid_rows[3].1 as f64, grid_rows[3].2);
    let grid_exponent = (t17 / t9).ln() / (p17 / p9).ln();
    let targets = vec![
        (
            "one pose <= 50 us (1 thread, nev 4)",
            us_fast <= 50.0,
            format!("{us_fast:.1} us"),
        ),
        (
            "one pose of a design's sweep <= 25 us (issue 22; 1 thread, nev 4, four poses to the lanes)",
            lanes4.1 <= 25.0,
            format!("{:.1} us", lanes4.1),
        ),
        (
            "Timoshenko at the cost of Euler-Bernoulli (sweep in lanes, ratio <= 1.1)",
            lanes_timo.2 <= 1.1,
            format!("{:.3}x", lanes_timo.2),
        ),
        (
            "fast = dense to 1e-9 relative",
            max_rel <= 1e-9,
            format!("{max_rel:.1e}"),
        ),
        (
            "one design <= 2 ms (2 threads)",
            t2 <= 2.0,
            format!("{t2:.3} ms"),
        ),
        (
            "2 threads >= 1.8x one",
            speedup >= 1.8,
            format!("{speedup:.2}x"),
        ),
        (
            "linear in poses (exponent of ms/design in poses, 49 to 197 poses, <= 1.15)",
            grid_exponent <= 1.15,
            format!("t ~ poses^{grid_exponent:.2}"),
        ),
        (
            "certification <= 10 % of an optimise run (2 certified minima against 600 evaluations)",
            cert_share <= 0.10,
            format!("{:.1} %", 100.0 * cert_share),
        ),
        (
            "close to linear in coordinates (exponent <= 1.3)",
            mesh_exponent <= 1.3,
            format!("t ~ n^{mesh_exponent:.2}"),
        ),
        (
            "close to linear in coordinates, four poses to the lanes (exponent <= 1.3)",
            mesh_exponent_lanes <= 1.3,
            format!("t ~ n^{mesh_exponent_lanes:.2}"),
        ),
    ];
    let mut targets = targets;
    if let Some(sj) = &solver_j {
        let (se, me) = (
            f(&sj["solver_ms_per_evaluation"]),
            f(&sj["model_ms_per_evaluation"]),
        );
        targets.push((
            "solver time per evaluation <= the model's (optimise study, replayed)",
            se <= me,
            format!("{se:.3} ms vs {me:.3} ms ({:.2}x)", se / me),
        ));
        let it50 = f(&sj["synthetic"][1]["ms_per_iteration"]);
        targets.push((
            "solver iteration at n = 50 < 20 ms (synthetic max-min of 50 quadratics)",
            it50 < 20.0,
            format!("{it50:.2} ms"),
        ));
    }
    let j = json!({
        "study": study.name(),
        "solver": solver_j,
        "n": n,
        "poses": poses.len(),
        "nev": nev,
        "us_per_pose": us_fast,
        "us_per_pose_quiet": us_quiet,
        "us_per_pose_nev1": us_fast1,
        "us_per_pose_dense": us_dense,
        "lanes": {
            "nev": {"us_per_pose": lanes4.1, "us_per_pose_one_at_a_time": lanes4.0, "ratio": lanes4.2},
            "nev1": {"us_per_pose": lanes1.1, "us_per_pose_one_at_a_time": lanes1.0, "ratio": lanes1.2},
            "timoshenko": {"us_per_pose": lanes_timo.1, "us_per_pose_euler_bernoulli": lanes_timo.0, "ratio": lanes_timo.2},
        },
        "us_per_pose_phases": {"frame": phases[0], "assembly": phases[1], "solve": phases[2]},
        "stiffness": {
            "tool_offset_m": load.offset_m,
            "gravity": load.gravity,
            "nev1": {"us_per_pose": stiff1[0], "us_per_pose_with_stiffness": stiff1[1], "us_stiffness_only": stiff1[2], "added_percent": 100.0 * (stiff1[1] / stiff1[0] - 1.0)},
            "nev": {"us_per_pose": stiff4[0], "us_per_pose_with_stiffness": stiff4[1], "us_stiffness_only": stiff4[2], "added_percent": 100.0 * (stiff4[1] / stiff4[0] - 1.0)},
        },
        "ms_per_design": {"threads_1": t1, "threads_2": t2},
        "ms_per_design_nev1": {"threads_1": t1n1, "threads_2": t2n1},
        "ms_per_design_dense": dense_design,
        "speedup_2_threads": speedup,
        "two_thread_runs_without_speedup": stalled,
        "two_thread_runs_without_speedup_nev1": stalled1,
        "max_rel_eigenvalue_diff": max_rel,
        "clearance": {"test_ms": clear_test_ms, "table_ms": clear_table_ms, "test_designs_worth": clear_test_ms / t2n1},
        "certify": {"ms": cert_ms, "pose_solves": cert_solves, "designs_worth": cert_designs, "share_of_run": cert_share, "run_evaluations": CERT_RUN_EVALUATIONS},
        "mesh_scaling": mesh_rows.iter().map(|r| json!({"mesh": r.0, "n": r.1, "us_per_pose": r.2, "us_per_pose_dense": r.3, "us_per_pose_lanes": r.4})).collect::<Vec<_>>(),
        "mesh_exponent": mesh_exponent,
        "mesh_exponent_lanes": mesh_exponent_lanes,
        "grid_scaling": grid_rows.iter().map(|r| json!({"grid": r.0, "poses": r.1, "ms_per_design_threads_1": r.2, "ms_per_design_threads_2": r.3, "two_thread_runs_without_speedup": r.4})).collect::<Vec<_>>(),
        "targets": targets.iter().map(|t| json!({"target": t.0, "met": t.1, "value": t.2})).collect::<Vec<_>>(),
        "machine": {"nproc": nproc, "cpu": cpu, "pinned_threads_2": exec.pins(2)},
        "runs_per_grid_row": REPS_GRID,
    });
    if json_out {
        println!("{}", serde_json::to_string_pretty(&j).map_err(rt)?);
    } else {
        println!("{}", table(&j, &targets));
    }
    let default = out.is_none();
    let out =
        out.or_else(|| (study.name() == "paper").then(|| PathBuf::from("reports/performance.md")));
    if let Some(path) = out {
        let md = markdown(&j, &targets, REPS_POSE, REPS_DESIGN);
        write(&path, &md)?;
        if default {
            eprintln!(
                "wrote {} (the paper study's default, overwritten; -o FILE writes elsewhere)",
                path.display()
            );
        } else {
            eprintln!("wrote {}", path.display());
        }
    }
    Ok(())
}

fn write(path: &Path, s: &str) -> Result<(), CliError> {
    if let Some(d) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(d).map_err(rt)?;
    }
    super::files::write_atomic(path, s.as_bytes()).map_err(rt)
}

fn f(v: &Value) -> f64 {
    v.as_f64().unwrap_or(f64::NAN)
}

fn table(j: &Value, targets: &[(&str, bool, String)]) -> String {
    let mut s = String::new();
    s += &format!(
        "per pose of a design's sweep, four to the lanes (1 thread): nev 4 {:.1} us, nev 1 {:.1} us\n",
        f(&j["lanes"]["nev"]["us_per_pose"]),
        f(&j["lanes"]["nev1"]["us_per_pose"]),
    );
    s += &format!(
        "per pose alone (1 thread, n = {}, nev 4): fast {:.1} us (quietest quarter {:.1} us), dense {:.1} us ({:.0}x); nev 1: {:.1} us\n",
        j["n"],
        f(&j["us_per_pose"]),
        f(&j["us_per_pose_quiet"]),
        f(&j["us_per_pose_dense"]),
        f(&j["us_per_pose_dense"]) / f(&j["us_per_pose"]),
        f(&j["us_per_pose_nev1"]),
    );
    s += &format!(
        "per design ({} poses, nev 4): {:.3} ms (1 thread), {:.3} ms (2 threads), speedup {:.2}x; nev 1: {:.3} / {:.3} ms; dense {:.1} ms\n",
        j["poses"],
        f(&j["ms_per_design"]["threads_1"]),
        f(&j["ms_per_design"]["threads_2"]),
        f(&j["speedup_2_threads"]),
        f(&j["ms_per_design_nev1"]["threads_1"]),
        f(&j["ms_per_design_nev1"]["threads_2"]),
        f(&j["ms_per_design_dense"]),
    );
    s += "\nmesh  coordinates  fast us/pose  dense us/pose\n";
    for r in j["mesh_scaling"].as_array().unwrap() {
        s += &format!(
            "{:>4}  {:>11}  {:>12.1}  {:>13.1}\n",
            r["mesh"],
            r["n"],
            f(&r["us_per_pose"]),
            f(&r["us_per_pose_dense"])
        );
    }
    s += "\ngrid  poses  ms/design (1 thread)  ms/design (2 threads)\n";
    for r in j["grid_scaling"].as_array().unwrap() {
        s += &format!(
            "{:>4}  {:>5}  {:>20.3}  {:>21.3}\n",
            r["grid"],
            r["poses"],
            f(&r["ms_per_design_threads_1"]),
            f(&r["ms_per_design_threads_2"])
        );
    }
    s += "\n";
    for t in targets {
        s += &format!(
            "[{}] {}: {}\n",
            if t.1 { "met" } else { "NOT met" },
            t.0,
            t.2
        );
    }
    s
}

fn markdown(
    j: &Value,
    targets: &[(&str, bool, String)],
    reps_pose: usize,
    reps_design: usize,
) -> String {
    let mut s = String::new();
    s += "# Performance of the per-pose and per-design evaluation\n\n";
    s += &format!(
        "Study `{}`, {} coordinates (mesh 1), {} poses, lowest {} frequencies unless noted. \
         Generated by `kedopt bench` (release build).\n\n",
        j["study"].as_str().unwrap_or(""),
        j["n"],
        j["poses"],
        j["nev"]
    );
    s += "## Headline\n\n| quantity | fast path | dense oracle |\n|---|---:|---:|\n";
    let ln = &j["lanes"];
    if ln.is_object() {
        s += &format!(
            "| one pose of a design's sweep, four poses to the lanes (as every design evaluation runs them), 1 thread, nev 4 [us] (one at a time in the same sweeps: {:.1} us, ratio {:.3}) | {:.1} | |\n",
            f(&ln["nev"]["us_per_pose_one_at_a_time"]),
            f(&ln["nev"]["ratio"]),
            f(&ln["nev"]["us_per_pose"]),
        );
        s += &format!(
            "| the same, nev 1 (the optimiser's f1) [us] (one at a time: {:.1} us, ratio {:.3}) | {:.1} | |\n",
            f(&ln["nev1"]["us_per_pose_one_at_a_time"]),
            f(&ln["nev1"]["ratio"]),
            f(&ln["nev1"]["us_per_pose"]),
        );
        s += &format!(
            "| the same with Timoshenko beams, nev 4 [us] (Euler-Bernoulli in the same sweeps: {:.1} us, ratio {:.3}) | {:.1} | |\n",
            f(&ln["timoshenko"]["us_per_pose_euler_bernoulli"]),
            f(&ln["timoshenko"]["ratio"]),
            f(&ln["timoshenko"]["us_per_pose"]),
        );
    }
    s += &format!(
        "| one pose alone, 1 thread, nev 4 [us] | {:.1} | {:.1} |\n",
        f(&j["us_per_pose"]),
        f(&j["us_per_pose_dense"])
    );
    s += &format!(
        "| one pose alone, 1 thread, nev 4, quietest quarter of the sweeps (25th percentile of per-sweep medians) [us] | {:.1} | |\n",
        f(&j["us_per_pose_quiet"])
    );
    s += &format!(
        "| one pose alone, 1 thread, nev 1 [us] | {:.1} | |\n",
        f(&j["us_per_pose_nev1"])
    );
    let st = &j["stiffness"];
    if st.is_object() {
        for (key, label) in [
            ("nev1", "nev 1".to_string()),
            ("nev", format!("nev {}", j["nev"])),
        ] {
            s += &format!(
                "| one pose, 1 thread, {label}, with the stiffness at the tool [us] (timed interleaved with the plain solve: {:.1} us, {:+.1} %) | {:.1} | |\n",
                f(&st[key]["us_per_pose"]),
                f(&st[key]["added_percent"]),
                f(&st[key]["us_per_pose_with_stiffness"]),
            );
        }
        s += &format!(
            "| the stiffness at the tool alone (frame, assembly, one LDLt of K, 3 load cases{}) [us] | {:.1} | |\n",
            if st["gravity"].as_bool() == Some(true) { " and self-weight" } else { "" },
            f(&st["nev1"]["us_stiffness_only"]),
        );
    }
    s += &format!(
        "| one design, 1 thread, nev 4 [ms] | {:.3} | {:.1} |\n",
        f(&j["ms_per_design"]["threads_1"]),
        f(&j["ms_per_design_dense"])
    );
    s += &format!(
        "| one design, 2 threads, nev 4 [ms] | {:.3} | |\n",
        f(&j["ms_per_design"]["threads_2"])
    );
    s += &format!(
        "| one design, 1 / 2 threads, nev 1 (the optimiser's f1) [ms] | {:.3} / {:.3} | |\n",
        f(&j["ms_per_design_nev1"]["threads_1"]),
        f(&j["ms_per_design_nev1"]["threads_2"])
    );
    s += &format!(
        "| speedup 2 threads / 1 | {:.2}x | |\n",
        f(&j["speedup_2_threads"])
    );
    s += &format!(
        "| 2-thread runs no faster than 0.9 of the 1-thread median (the second worker hardly helped), nev 4 / nev 1 | {:.0} % / {:.0} % | |\n",
        100.0 * f(&j["two_thread_runs_without_speedup"]),
        100.0 * f(&j["two_thread_runs_without_speedup_nev1"])
    );
    s += &format!(
        "| max relative eigenvalue difference fast vs dense over the workspace | {:.1e} | |\n\n",
        f(&j["max_rel_eigenvalue_diff"])
    );
    let c = &j["certify"];
    s += &format!(
        "Certified workspace minimum of the study's design (issue 13; `src/run/certify.rs`): \
         {:.1} ms median of 7 on 2 threads, {} pose solves, i.e. {:.1} design evaluations' worth (nev 1, 2 threads). \
         An optimise run certifies two designs (the study's and the optimum): {:.1} % of a {}-evaluation run. \
         Pose refinement certifies each round's optimum besides, and `compare_slenderness` the second optimum: \
         their cost is in the optimise report.\n\n",
        f(&c["ms"]),
        c["pose_solves"],
        f(&c["designs_worth"]),
        100.0 * f(&c["share_of_run"]),
        c["run_evaluations"]
    );
    let cl = &j["clearance"];
    s += &format!(
        "Clearance of the study's design over the continuous workspace (issue 24; \
         `src/mechanism/clearance.rs`): the exact test an optimiser runs on every evaluated design \
         {:.3} ms median of 7 ({:.2} design evaluations' worth, nev 1, 2 threads); the full table \
         of a report (every rule pair refined) {:.1} ms. The solver's linearised rows cost besides \
         (see the README).\n\n",
        f(&cl["test_ms"]),
        f(&cl["test_designs_worth"]),
        f(&cl["table_ms"])
    );
    let ph = &j["us_per_pose_phases"];
    s += &format!(
        "Where one pose's time goes (medians of each phase, nev 4): frame at the pose {:.1} us, \
         assembly and joint elimination {:.1} us, modal solve (one envelope LDLt of \
         K - sigma M at the design's home-pose shift and Lanczos; where the shift's inertia \
         shows too few or too many eigenvalues below it, one more LDLt at a shift 1.2x higher \
         or lower; Cholesky of K, Lanczos and the Sturm check after \
         three refused shifts) {:.1} us.\n\n",
        f(&ph["frame"]),
        f(&ph["assembly"]),
        f(&ph["solve"])
    );
    if let Some(sv) = j.get("solver").filter(|v| !v.is_null()) {
        s += &solver_markdown(sv);
    }
    s += "## Scaling with the mesh (elements per segment)\n\n| mesh | coordinates | fast, four poses to the lanes [us/pose] | fast, one pose at a time [us/pose] | dense [us/pose] |\n|---:|---:|---:|---:|---:|\n";
    for r in j["mesh_scaling"].as_array().unwrap() {
        s += &format!(
            "| {} | {} | {:.1} | {:.1} | {:.1} |\n",
            r["mesh"],
            r["n"],
            f(&r["us_per_pose_lanes"]),
            f(&r["us_per_pose"]),
            f(&r["us_per_pose_dense"])
        );
    }
    s += &format!(
        "\nFitted exponent of the fast path between mesh 1 and 8: t ~ n^{:.2} in lanes, n^{:.2} one at a time.\n\n",
        f(&j["mesh_exponent_lanes"]),
        f(&j["mesh_exponent"])
    );
    s += "## Scaling with the workspace grid\n\n| grid | poses | 1 thread [ms/design] | 2 threads [ms/design] | 1 thread [us/pose] | 2-thread runs without speedup |\n|---:|---:|---:|---:|---:|---:|\n";
    for r in j["grid_scaling"].as_array().unwrap() {
        s += &format!(
            "| {} | {} | {:.3} | {:.3} | {:.1} | {:.0} % |\n",
            r["grid"],
            r["poses"],
            f(&r["ms_per_design_threads_1"]),
            f(&r["ms_per_design_threads_2"]),
            1e3 * f(&r["ms_per_design_threads_1"]) / f(&r["poses"]),
            100.0 * f(&r["two_thread_runs_without_speedup"])
        );
    }
    s += "\n## Targets\n\n| target | met | measured |\n|---|---|---|\n";
    for t in targets {
        s += &format!(
            "| {} | {} | {} |\n",
            t.0,
            if t.1 { "yes" } else { "**no**" },
            t.2
        );
    }
    s += &format!(
        "\n## How it was measured\n\n\
         - Machine: {} logical CPUs (`nproc`), CPU `{}`; other builds may share the cores, so \
           every figure is a median.\n\
         - One pose: wall time of one call of the frequency path (frame build at the pose, \
           allocation-free re-assembly on the design's fixed pattern, joint elimination, \
           envelope LDLt of K - sigma M with sigma between the home pose's lambda_nev and \
           lambda_nev+1, its inertia as the count check, shift-invert Lanczos, eigenvalues \
           from the tridiagonal with a gap-based error bound below 1e-13; where the inertia \
           disagrees, shifts stepped 1.2x the way it says, up to three; then Cholesky of K, \
           Lanczos and a Sturm check; the full Ritz-vector solve \
           as the last fallback), cold start, one thread; median over {} sweeps of all \
           workspace poses. Dense oracle: build + triplet assembly + dense Cholesky / \
           self-adjoint eigen (`pose_modes`), median over 3 sweeps.\n\
         - One pose of a design's sweep (issue 22): the same solves with the poses in the \
           sweep's order (largest tilt first) four at a time, as every design evaluation runs \
           them (`PoseSession::frequencies_batch`: each pose's frame and geometry by itself, \
           the element-matrix arithmetic, the LDLt, the Lanczos vectors of the four poses on \
           one 4-wide AVX2 instruction each, each pose's tests by the scalar code; the same \
           bits as one at a time): sweep time / poses, {} sweeps, each right after a sweep \
           one pose at a time on the same session (the ratio is the median of these pairs).\n\
         - One design: `workspace_frequencies_on` with the commands' tuned executor (spinning \
           helpers), as the optimiser evaluates a design: the \
           model (local element matrices, M check, the home-pose shift solve; the assembly \
           plan's structure and the RCM/envelope analysis are shared by every design of the \
           topology) plus all poses, in a rayon pool of 1 or 2 threads (with 2, the poses on a \
           shared counter, the poses far from home first), the timed loop running on a pool \
           worker as `kedopt`'s commands do; the 2-thread pool's workers {} (pinned when the \
           pool takes every CPU and `KEDOPT_PIN` is not 0: unpinned, a helper woken after an \
           idle spell was often placed on the caller's CPU on this VM, and 24-70 % of the \
           2-thread designs ran no faster than one thread). The two pools alternate in blocks \
           of 6 runs so that both see the same load; medians of {} runs each ({} for the grid \
           table); the speedup is the median over blocks of the ratio of the blocks' \
           medians.\n\
         - Mesh table: the fast path over all poses (fewer sweeps at mesh 4, 8); the dense \
           oracle over all poses at mesh 1, 2 and the first five at mesh 4, 8, one sweep.\n",
        j["machine"]["nproc"],
        j["machine"]["cpu"].as_str().unwrap_or(""),
        reps_pose,
        2 * reps_pose,
        if j["machine"]["pinned_threads_2"].as_bool() == Some(true) {
            "pinned one to each CPU"
        } else {
            "not pinned"
        },
        reps_design,
        j["runs_per_grid_row"]
    );
    s
}

/// The solver-overhead section (issue 19): `run::overhead` on the optimise study, and the
/// synthetic problem at n = 17 and 50.
fn solver_section(os: &Study, exec: &Executor) -> Result<Value, CliError> {
    const REPLAYS: usize = 5;
    let o = exec
        .install(|| crate::run::overhead::solver_overhead(os, exec, REPLAYS))
        .map_err(rt)?;
    eprintln!(
        "solver `{}`: {} evaluations, {} iterations; run {:.2} s, solver alone {:.3} s ({:.3} ms/evaluation, clearance rows {:.3} s), model {:.3} s ({:.3} ms/evaluation){}",
        os.name(),
        o.evaluations,
        o.iterations,
        o.run_s,
        o.solver_s,
        o.solver_per_evaluation_ms(),
        o.clearance_rows_s,
        o.model_s,
        o.model_per_evaluation_ms(),
        if o.faithful { "" } else { "; the replay was NOT faithful" }
    );
    let tr = crate::optim::trust_region::TrustRegion::default();
    let mut synth = Vec::new();
    for (n, m) in [(17usize, 49usize), (50, 50)] {
        let budget = 20 * (n + 1);
        let (wall, iters, evals) =
            crate::run::overhead::synthetic_overhead(&tr, n, m, budget, REPLAYS);
        let per_it = 1e3 * wall / iters.max(1) as f64;
        eprintln!(
            "solver, synthetic n = {n}, {m} poses: {evals} evaluations, {iters} iterations, {wall:.3} s ({per_it:.2} ms/iteration)"
        );
        synth.push(
            json!({"n": n, "poses": m, "budget": budget, "evaluations": evals,
            "iterations": iters, "wall_s": wall, "ms_per_iteration": per_it}),
        );
    }
    Ok(json!({
        "study": os.name(),
        "evaluations": o.evaluations,
        "iterations": o.iterations,
        "run_s": o.run_s,
        "solver_s": o.solver_s,
        "clearance_rows_s": o.clearance_rows_s,
        "model_s": o.model_s,
        "replays": o.replays,
        "faithful": o.faithful,
        "solver_ms_per_evaluation": o.solver_per_evaluation_ms(),
        "model_ms_per_evaluation": o.model_per_evaluation_ms(),
        "solver_ms_per_iteration": o.solver_per_iteration_ms(),
        "work": {"qps": o.qps, "qp_iterations": o.qp_iterations, "sign_fits": o.sign_fits, "sign_iterations": o.sign_iterations},
        "synthetic": synth,
    }))
}

fn solver_markdown(sv: &Value) -> String {
    let mut s = String::new();
    s += &format!(
        "## The solver's own cost (issue 19)\n\n\
         Study `{}`'s main run ({} evaluations, {} iterations; no refinement rounds or \
         variants) replayed {} times with every evaluation served from its recorded history \
         (`src/run/overhead.rs`), so that only the solver is timed; the model timed on the same \
         designs one by one on the same executor. Medians.{}\n\n\
         | quantity | solver | model |\n|---|---:|---:|\n\
         | whole run [s] | {:.3} | {:.3} |\n\
         | per evaluation [ms] | {:.3} | {:.3} |\n\
         | per iteration [ms] | {:.3} | |\n\
         | of the solver's time: the clearance rows it linearises [s] | {:.3} | |\n\n\
         The first (real) run took {:.2} s. The solver's work in one replay (`optim::work`, the \
         same on every machine): {} clarabel QPs with {} interior-point iterations, {} branch-sign \
         fits with {} Levenberg-Marquardt iterations.\n\n\
         Synthetic max-min of quadratics (`optim::problems::synthetic`, evaluations cost \
         microseconds, so the wall time is the solver's), default trust region, budget 20 (n + 1):\n\n\
         | n | poses | evaluations | iterations | wall [s] | per iteration [ms] |\n|---:|---:|---:|---:|---:|---:|\n",
        sv["study"].as_str().unwrap_or(""),
        sv["evaluations"],
        sv["iterations"],
        sv["replays"],
        if sv["faithful"].as_bool() == Some(true) {
            ""
        } else {
            " **The replays did not end where the run did: the figures are not comparable.**"
        },
        f(&sv["solver_s"]),
        f(&sv["model_s"]),
        f(&sv["solver_ms_per_evaluation"]),
        f(&sv["model_ms_per_evaluation"]),
        f(&sv["solver_ms_per_iteration"]),
        f(&sv["clearance_rows_s"]),
        f(&sv["run_s"]),
        sv["work"]["qps"],
        sv["work"]["qp_iterations"],
        sv["work"]["sign_fits"],
        sv["work"]["sign_iterations"],
    );
    for r in sv["synthetic"].as_array().into_iter().flatten() {
        s += &format!(
            "| {} | {} | {} | {} | {:.3} | {:.2} |\n",
            r["n"],
            r["poses"],
            r["evaluations"],
            r["iterations"],
            f(&r["wall_s"]),
            f(&r["ms_per_iteration"])
        );
    }
    s += "\n";
    s
}
