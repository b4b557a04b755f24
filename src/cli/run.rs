//! `kedopt run`: run a study (the compute layer, [`crate::run`]), render its report
//! ([`crate::report`]) and write the report folder; `kedopt report DIR`: re-render a folder
//! from its `results.json`.

use std::path::{Path, PathBuf};

use super::files::{write_all, write_atomic};
use super::monitor::{interrupt_flag, interrupted, CliMonitor};
use super::CliError;
use crate::exec::Executor;
use crate::report::explain;
use crate::report::render::{self, RenderError};
use crate::report::Output;
use crate::run::{self as compute, Context, Finished, RunError};
use crate::study::{Kind, Study};

pub fn out_dir(study: &Study, out: Option<PathBuf>) -> PathBuf {
    out.unwrap_or_else(|| PathBuf::from("reports").join(study.name()))
}

pub fn run(
    study: &Study,
    out: Option<PathBuf>,
    resume: bool,
    exec: &Executor,
) -> Result<(), CliError> {
    let dir = out_dir(study, out);
    let monitor = CliMonitor::new(&dir, resume, &study.sha256).of_stiffness(
        study
            .file
            .optimise
            .as_ref()
            .is_some_and(|o| o.maximise == crate::study::Maximise::Stiffness),
    );
    super::monitor::set_resume_hint(&dir, study);
    let ctx = Context {
        executor: exec.clone(),
        interrupt: interrupt_flag(),
        monitor: &monitor,
    };
    let fail = |e: RunError| match e {
        RunError::Study(m) => CliError::Usage(m),
        RunError::Interrupted(what) => interrupted(&dir, study, &what),
        e => CliError::Runtime(e.to_string()),
    };
    match study.file.study.kind {
        Kind::Paper => {
            eprintln!(
                "running paper study `{}` ({})",
                study.name(),
                crate::study::count(study.samples.len(), "pose")
            );
            let t = std::time::Instant::now();
            let res = compute::paper::run(study, exec).map_err(fail)?;
            let n = write(&dir, render::paper(&res))?;
            eprintln!(
                "wrote {n} files to {} in {:.1} s",
                dir.display(),
                t.elapsed().as_secs_f64()
            );
            headline(&dir, &explain::headline_paper(&res));
            Ok(())
        }
        Kind::Optimise => {
            let f = compute::optimise::run(study, &ctx).map_err(fail)?;
            let n = write(&dir, render::optimise(&f.results))?;
            eprintln!("wrote {} files to {}", n + 1, dir.display());
            headline(&dir, &explain::headline_optimise(&f.results));
            finished(&dir, study, &f)
        }
        Kind::Pareto => {
            let f = compute::pareto::run(study, &ctx).map_err(fail)?;
            write(&dir, render::pareto(&f.results))?;
            eprintln!(
                "front of {} points from {} evaluations in {:.1} s; wrote {}",
                f.results.front.len(),
                f.results.evaluations,
                f.results.wall_s,
                dir.display()
            );
            headline(&dir, &explain::headline_pareto(&f.results));
            finished(&dir, study, &f)
        }
        Kind::Solvers => {
            let f = compute::solvers::run(study, &ctx).map_err(fail)?;
            write(&dir, render::solvers(&f.results))?;
            // Each seed's start as an optimise study, for peers driving `kedopt eval`.
            let starts: Vec<(String, Vec<u8>)> = compute::solvers::start_studies(study)
                .map_err(fail)?
                .into_iter()
                .map(|(seed, text)| (format!("starts/seed-{seed}.toml"), text.into_bytes()))
                .collect();
            write_all(&dir, &starts)
                .map_err(|e| CliError::Runtime(format!("cannot write {}: {e}", dir.display())))?;
            eprintln!("wrote {}", dir.display());
            headline(&dir, &explain::headline_solvers(&f.results));
            // The headline table also stands at reports/<study>.md.
            if dir == Path::new("reports").join(study.name()) {
                write_solvers_headline(&f.results)?;
            }
            finished(&dir, study, &f)
        }
    }
}

/// The run's result, last on stderr: its headline and where the report is.
fn headline(dir: &Path, line: &str) {
    eprintln!("{line}");
    eprintln!("report: {}", dir.join("report.md").display());
}

/// Write a report's files into `dir`; how many.
fn write(dir: &Path, outputs: Result<Vec<Output>, RenderError>) -> Result<usize, CliError> {
    let outputs = outputs.map_err(|e| CliError::Runtime(e.to_string()))?;
    write_all(dir, &outputs)
        .map_err(|e| CliError::Runtime(format!("cannot write {}: {e}", dir.display())))?;
    Ok(outputs.len())
}

/// A run that was interrupted ends with the error that says how to resume it.
fn finished<R>(dir: &Path, study: &Study, f: &Finished<R>) -> Result<(), CliError> {
    if f.interrupted {
        return Err(interrupted(dir, study, ""));
    }
    Ok(())
}

/// The headline table of a solvers report, at `reports/<study>.md` beside its folder
/// (`reports/solvers.md` for `studies/solvers.toml`; each solvers study its own, so that one
/// does not overwrite another's).
fn write_solvers_headline(r: &crate::results::SolversResults) -> Result<(), CliError> {
    let made_by = match &r.peers {
        Some(p) => format!(
            "Made by `kedopt run {}` and `{}`.",
            r.provenance.study_file, p.command
        ),
        None => format!("Made by `kedopt run {}`.", r.provenance.study_file),
    };
    let name = &r.provenance.study;
    let md = format!(
        "# Solvers on `{name}`\n\n{made_by} See [{name}/report.md]({name}/report.md) for every run and the plot.\n\n{}",
        render::solvers_table_md(r)
    );
    write_atomic(
        &Path::new("reports").join(format!("{name}.md")),
        md.as_bytes(),
    )
    .map_err(|e| CliError::Runtime(e.to_string()))
}

/// `kedopt report DIR`: re-render report.md and the plots from results.json, no model runs.
pub fn rerender(dir: &Path) -> Result<(), CliError> {
    let path = dir.join("results.json");
    let text = std::fs::read_to_string(&path)
        .map_err(|e| CliError::Usage(format!("cannot read {}: {e}", path.display())))?;
    let kind = serde_json::from_str::<serde_json::Value>(&text)
        .map_err(|e| CliError::Usage(format!("{}: not JSON ({e})", path.display())))?
        .get("kind")
        .and_then(|k| k.as_str().map(str::to_string))
        .ok_or_else(|| CliError::Usage(format!("{}: no `kind`", path.display())))?;
    let bad = |e: serde_json::Error| {
        CliError::Usage(format!(
            "{}: not {} {kind} results.json ({e})",
            path.display(),
            if kind.starts_with(['a', 'e', 'i', 'o', 'u']) {
                "an"
            } else {
                "a"
            }
        ))
    };
    let mut merged_peers = false;
    let outputs = match kind.as_str() {
        "paper" => render::paper(&serde_json::from_str(&text).map_err(bad)?),
        "optimise" => render::optimise(&serde_json::from_str(&text).map_err(bad)?),
        "pareto" => render::pareto(&serde_json::from_str(&text).map_err(bad)?),
        "solvers" => {
            let r: crate::results::SolversResults = serde_json::from_str(&text).map_err(bad)?;
            // Peers written by tools/peers/compare.py are merged in (and kept in results.json).
            let peers_path = dir.join("peers.json");
            let r = if peers_path.exists() {
                let ptext = std::fs::read_to_string(&peers_path).map_err(|e| {
                    CliError::Usage(format!("cannot read {}: {e}", peers_path.display()))
                })?;
                let peers = serde_json::from_str(&ptext).map_err(|e| {
                    CliError::Usage(format!("{}: not a peers file ({e})", peers_path.display()))
                })?;
                let merged = compute::solvers::with_peers(r, peers);
                merged_peers = true;
                if dir == Path::new("reports").join(&merged.provenance.study) {
                    write_solvers_headline(&merged)?;
                }
                eprintln!("merged the peer runs of {}", peers_path.display());
                merged
            } else {
                r
            };
            render::solvers(&r)
        }
        k => {
            return Err(CliError::Usage(format!(
                "{}: unknown kind `{k}`",
                path.display()
            )))
        }
    }
    .map_err(|e| CliError::Runtime(e.to_string()))?;
    // results.json is the source: leave it as it is, unless peers were merged into it.
    let outputs: Vec<_> = outputs
        .into_iter()
        .filter(|(n, _)| merged_peers || n != "results.json")
        .collect();
    write_all(dir, &outputs)
        .map_err(|e| CliError::Runtime(format!("cannot write {}: {e}", dir.display())))?;
    eprintln!("re-rendered {} files in {}", outputs.len(), dir.display());
    Ok(())
}
