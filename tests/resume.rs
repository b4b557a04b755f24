//! Nothing is lost: a run interrupted by a signal part way keeps every evaluation, says how
//! to resume, and `--resume` ends with the same best design and the same evaluation count as
//! an uninterrupted run with the same seed. A damaged last line of history.csv (a run killed
//! mid-write) is skipped with a warning.

mod common;
use common::{kedopt, tmp};

use std::io::Write;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const STUDY: &str = "tests/studies/resume.toml";

/// Record rows of a history (the header and the solver's `# run N: ...` event lines not
/// counted: a resumed run may repeat an event line of the round it resumes in, which is no
/// evaluation).
fn rows(dir: &Path) -> usize {
    std::fs::read_to_string(dir.join("history.csv"))
        .map(|s| {
            s.lines()
                .filter(|l| !l.starts_with('#'))
                .count()
                .saturating_sub(1)
        })
        .unwrap_or(0)
}

fn results(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("results.json")).unwrap()).unwrap()
}

/// Rows of run `run` in the history.
fn rows_of_run(dir: &Path, run: usize) -> usize {
    let prefix = format!("{run},");
    std::fs::read_to_string(dir.join("history.csv"))
        .map(|s| s.lines().filter(|l| l.starts_with(&prefix)).count())
        .unwrap_or(0)
}

fn interrupted_then_resumed(signal: &str) {
    interrupted_then_resumed_at(STUDY, signal, &|dir| rows(dir) >= 12);
}

/// Run `study` in full, then again killed by `signal` once `ready` holds for its output
/// folder, then resumed: the resumed run ends as the full one did.
fn interrupted_then_resumed_at(study: &str, signal: &str, ready: &dyn Fn(&Path) -> bool) {
    let stem = Path::new(study)
        .file_stem()
        .unwrap()
        .to_string_lossy()
        .to_string();
    let study_path = study;
    let full = tmp(&format!("{stem}-full-{signal}"));
    let out = kedopt()
        .args(["run", study_path, "-o"])
        .arg(&full)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let total = rows(&full);

    let part = tmp(&format!("{stem}-part-{signal}"));
    let child = kedopt()
        .args(["run", study_path, "-o"])
        .arg(&part)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let t = Instant::now();
    while !ready(&part) && t.elapsed() < Duration::from_secs(120) {
        std::thread::sleep(Duration::from_millis(2));
    }
    let status = Command::new("kill")
        .args([&format!("-{signal}"), &child.id().to_string()])
        .status()
        .unwrap();
    assert!(status.success());
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(
        out.status.code(),
        Some(130),
        "interrupted run should exit 130: {err}"
    );
    assert!(err.contains("--resume"), "says how to resume: {err}");
    // Issue 14 item 1: the hint repeats the option that chose the output folder.
    let hint = format!("kedopt run {study_path} -o {} --resume", part.display());
    assert!(
        err.contains(&hint),
        "the hint repeats -o: want `{hint}` in {err}"
    );
    let kept = rows(&part);
    assert!(
        ready(&part) && kept < total,
        "interrupted part way: {kept} of {total} rows"
    );
    // Issue 20 item 8: the partial report says it is partial and how to go on, and does not
    // call an interrupted pose refinement "not accepted".
    let rep = std::fs::read_to_string(part.join("report.md")).unwrap();
    assert!(
        rep.contains("This run was interrupted") && rep.contains("--resume"),
        "{rep}"
    );
    assert!(!rep.contains("not accepted"), "{rep}");

    // A run killed mid-write leaves half a row: it must be skipped, not crash the resume.
    let mut f = std::fs::OpenOptions::new()
        .append(true)
        .open(part.join("history.csv"))
        .unwrap();
    f.write_all(b"0,9999,trust_region,0.15").unwrap();
    drop(f);

    let out = kedopt()
        .args(["run", study_path, "--resume", "-o"])
        .arg(&part)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(err.contains("damaged row skipped"), "{err}");
    let (a, b) = (results(&full), results(&part));
    assert_eq!(a["design"], b["design"], "same best design");
    assert_eq!(a["objective_hz"], b["objective_hz"]);
    assert_eq!(a["evaluations"], b["evaluations"], "same evaluation count");
    assert_eq!(rows(&part), total, "no evaluation repeated or lost");
    assert_eq!(
        a["refinement"], b["refinement"],
        "the same refinement rounds"
    );
}

/// Issue 13: a run with `refine_poses` killed in its third round (two poses added, the
/// history's rows of different lengths) resumes to the uninterrupted result, rounds and
/// added poses included.
#[test]
fn refine_poses_run_interrupted_in_a_later_round_resumes() {
    // In the second round (run 1): with the clearance constraint (issue 24) the refinement
    // accepts after two rounds, so there is no third to interrupt.
    interrupted_then_resumed_at("tests/studies/resume-refine.toml", "INT", &|dir| {
        rows_of_run(dir, 1) >= 3
    });
}

#[test]
fn sigint_then_resume_gives_the_uninterrupted_result() {
    interrupted_then_resumed("INT");
}

#[test]
fn sigterm_then_resume_gives_the_uninterrupted_result() {
    interrupted_then_resumed("TERM");
}

/// Issue 14 item 1: `--resume` into a folder without a history says there is nothing to
/// resume (exit 2) instead of starting a new run there.
#[test]
fn resume_into_a_folder_without_history_says_so() {
    let dir = tmp("resume-nothing");
    let _ = std::fs::remove_dir_all(&dir);
    let out = kedopt()
        .args(["run", STUDY, "--resume", "-o"])
        .arg(&dir)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("nothing to resume"), "{err}");
    assert!(!dir.join("history.csv").exists(), "no run was started");
}

/// Issue 20 item 8: a second interrupt quits at once, and says where the evaluations are and
/// how to resume (the first one's message alone said "press again to quit now"). Signals do
/// not queue, so the second is sent 20 ms after the first, while the run finishes its
/// evaluations and report; a run that finished before it arrived is tried again.
#[test]
fn a_second_interrupt_quits_and_prints_the_resume_command() {
    let part = tmp("resume-double-int");
    for attempt in 0..4 {
        let _ = std::fs::remove_dir_all(&part);
        let child = kedopt()
            .args(["run", STUDY, "-o"])
            .arg(&part)
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let t = Instant::now();
        while rows(&part) < 5 && t.elapsed() < Duration::from_secs(120) {
            std::thread::sleep(Duration::from_millis(2));
        }
        let pid = child.id().to_string();
        let status = Command::new("sh")
            .args([
                "-c",
                &format!("kill -INT {pid} && sleep 0.02 && kill -INT {pid}"),
            ])
            .status()
            .unwrap();
        let out = child.wait_with_output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(130), "{err}");
        let Some(line) = err.lines().find(|l| l.starts_with("quitting now:")) else {
            assert!(
                !status.success() || attempt < 3,
                "the second interrupt was not seen: {err}"
            );
            continue;
        };
        assert!(
            line.contains("history.csv")
                && line.contains(&format!("-o {} --resume", part.display())),
            "{line}"
        );
        return;
    }
    panic!("the run always finished before the second interrupt");
}
