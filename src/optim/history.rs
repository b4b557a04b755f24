//! `history.csv`: one row per evaluation, appended and flushed as it happens, replayed on
//! `--resume`. Floats are written with Rust's shortest round-trip formatting, so a replayed
//! design has the same bits and hits the cache.
//!
//! Columns: `run, id, solver, <one per variable>, objective_hz, mass_kg, feasible, wall_s,
//! error, violation, f1_p0 .. f1_p{n-1}` (f1 at every pose, needed to rebuild the per-pose
//! models), then `f2_p0 .. f2_p{n-1}` (the second frequency, empty where the problem gives
//! none). A record of a run with fewer poses than the header (an exchange method's earlier
//! round, whose pose set was still growing) leaves the trailing cells empty and reads back
//! with its own pose count. Then, for a problem with black-box constraints
//! ([`crate::optim::EvalOutcome::Ok`]), one column `c{k}` per constraint value (trailing cells
//! empty as for the poses; no such columns without them). `violation` names the constraint an evaluated but infeasible design breaks (a
//! solver's probe beyond the mass cap, say); it is empty for feasible designs.

use std::fs::File;
use std::io::{BufRead, BufReader, Write};
use std::path::Path;

use super::evaluator::Record;

/// Header of a history with the given variables, pose count and black-box constraint count.
pub fn header(names: &[String], poses: usize, constraints: usize) -> Vec<String> {
    let mut h: Vec<String> = ["run", "id", "solver"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    h.extend(names.iter().cloned());
    h.extend(
        [
            "objective_hz",
            "mass_kg",
            "feasible",
            "wall_s",
            "error",
            "violation",
        ]
        .iter()
        .map(|s| s.to_string()),
    );
    h.extend((0..poses).map(|p| format!("f1_p{p}")));
    h.extend((0..poses).map(|p| format!("f2_p{p}")));
    h.extend((0..constraints).map(|k| format!("c{k}")));
    h
}

/// `c0`, `c1`, ...: a black-box constraint's column.
fn is_constraint_column(c: &str) -> bool {
    c.len() > 1 && c.starts_with('c') && c[1..].bytes().all(|b| b.is_ascii_digit())
}

fn fmt(v: f64) -> String {
    if v.is_finite() {
        format!("{v}")
    } else {
        String::new()
    }
}

/// One CSV line (with newline) for a record of run `run`.
pub fn row(run: usize, r: &Record, poses: usize, constraints: usize) -> String {
    let mut w = csv::WriterBuilder::new()
        .has_headers(false)
        .from_writer(Vec::new());
    let mut f: Vec<String> = vec![run.to_string(), r.id.to_string(), r.solver.clone()];
    f.extend(r.x.iter().map(|&v| fmt(v)));
    f.push(r.objective.map(fmt).unwrap_or_default());
    f.push(fmt(r.mass));
    f.push(r.feasible.to_string());
    f.push(format!("{:.4}", r.wall_s));
    f.push(
        r.error
            .clone()
            .unwrap_or_default()
            .replace(['\n', '\r'], " "),
    );
    f.push(
        r.violation
            .clone()
            .unwrap_or_default()
            .replace(['\n', '\r'], " "),
    );
    for p in 0..poses {
        f.push(r.per_pose.get(p).map(|&v| fmt(v)).unwrap_or_default());
    }
    for p in 0..poses {
        f.push(r.second.get(p).map(|&v| fmt(v)).unwrap_or_default());
    }
    for k in 0..constraints {
        f.push(r.constraints.get(k).map(|&v| fmt(v)).unwrap_or_default());
    }
    w.write_record(&f).expect("in-memory write");
    String::from_utf8(w.into_inner().expect("flush")).expect("utf8")
}

/// Appends rows and flushes each one, so an interrupted run loses nothing it evaluated.
pub struct HistoryWriter {
    file: File,
    poses: usize,
    constraints: usize,
}

impl HistoryWriter {
    /// Create (truncate) a history with its header.
    pub fn create(
        path: &Path,
        names: &[String],
        poses: usize,
        constraints: usize,
    ) -> std::io::Result<Self> {
        let mut file = File::create(path)?;
        let mut w = csv::WriterBuilder::new()
            .has_headers(false)
            .from_writer(Vec::new());
        w.write_record(header(names, poses, constraints))
            .expect("in-memory write");
        file.write_all(&w.into_inner().expect("flush"))?;
        file.sync_data()?;
        Ok(HistoryWriter {
            file,
            poses,
            constraints,
        })
    }

    /// Append to an existing history (after `read` replayed it).
    pub fn append(path: &Path, poses: usize, constraints: usize) -> std::io::Result<Self> {
        let file = std::fs::OpenOptions::new().append(true).open(path)?;
        Ok(HistoryWriter {
            file,
            poses,
            constraints,
        })
    }

    /// A solver event (not an evaluation) as a comment line `# run N: message`; replay skips it.
    pub fn write_event(&mut self, run: usize, msg: &str) -> std::io::Result<()> {
        writeln!(self.file, "# run {run}: {}", msg.replace(['\n', '\r'], " "))?;
        self.file.flush()
    }

    pub fn write(&mut self, run: usize, r: &Record) -> std::io::Result<()> {
        self.file
            .write_all(row(run, r, self.poses, self.constraints).as_bytes())?;
        self.file.flush()
    }
}

/// What `read` recovered.
#[derive(Debug, Default)]
pub struct Replay {
    /// `(run, record)` in file order.
    pub records: Vec<(usize, Record)>,
    /// One line per skipped (damaged) row.
    pub warnings: Vec<String>,
    /// Byte length of the valid prefix (a damaged tail is cut off before appending).
    pub valid_len: u64,
}

/// Read a history written for `names` and `poses`. A damaged row (a run killed mid-write)
/// is skipped with a warning; a header that does not match is an error.
pub fn read(
    path: &Path,
    names: &[String],
    poses: usize,
    constraints: usize,
) -> Result<Replay, String> {
    let file = File::open(path).map_err(|e| format!("cannot open {}: {e}", path.display()))?;
    let mut lines = BufReader::new(file);
    let mut head = String::new();
    lines
        .read_line(&mut head)
        .map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    let expected = header(names, poses, constraints).join(",");
    if head.trim_end() != expected {
        let old: Vec<&str> = expected
            .split(',')
            .filter(|c| *c != "violation" && !c.starts_with("f2_p") && !is_constraint_column(c))
            .collect();
        if head.trim_end() == old.join(",") {
            return Err(format!("{}: this history was written by an older kedopt (no `violation` column) and cannot be resumed by this one; run without --resume to start afresh (the old history is kept as history.*.csv.old)", path.display()));
        }
        return Err(format!("{}: the header does not match this study's variables and poses (was the study changed?); expected\n  {expected}", path.display()));
    }
    let n = names.len();
    let mut out = Replay {
        valid_len: head.len() as u64,
        ..Default::default()
    };
    let mut lineno = 1;
    let mut damaged: Option<usize> = None;
    loop {
        let mut line = String::new();
        let read = lines
            .read_line(&mut line)
            .map_err(|e| format!("cannot read {}: {e}", path.display()))?;
        if read == 0 {
            break;
        }
        lineno += 1;
        if line.starts_with('#') && line.ends_with('\n') && damaged.is_none() {
            // A solver event (e.g. a failed QP step), not an evaluation.
            out.valid_len += read as u64;
            continue;
        }
        match parse_row(&line, n, poses, constraints) {
            Some(r) if line.ends_with('\n') => {
                if let Some(bad) = damaged {
                    // Only the last row can be cut short by a kill; a bad row with good ones
                    // after it means the file was damaged otherwise: do not guess.
                    return Err(format!(
                        "{}:{bad}: damaged row followed by valid rows; repair or remove the file",
                        path.display()
                    ));
                }
                out.records.push(r);
                out.valid_len += read as u64;
            }
            _ => {
                damaged.get_or_insert(lineno);
                out.warnings.push(format!(
                    "warning: {}:{lineno}: damaged row skipped (a run killed mid-write?)",
                    path.display()
                ));
            }
        }
    }
    Ok(out)
}

fn parse_row(line: &str, n: usize, poses: usize, ncons: usize) -> Option<(usize, Record)> {
    let mut rdr = csv::ReaderBuilder::new()
        .has_headers(false)
        .from_reader(line.as_bytes());
    let rec = rdr.records().next()?.ok()?;
    if rec.len() != 3 + n + 6 + 2 * poses + ncons {
        return None;
    }
    let num = |s: &str| -> Option<f64> {
        if s.is_empty() {
            Some(f64::NAN)
        } else {
            s.parse().ok()
        }
    };
    let run: usize = rec.get(0)?.parse().ok()?;
    let id: usize = rec.get(1)?.parse().ok()?;
    let solver = rec.get(2)?.to_string();
    let x: Option<Vec<f64>> = (0..n).map(|i| rec.get(3 + i)?.parse().ok()).collect();
    let o = rec.get(3 + n)?;
    let objective = if o.is_empty() {
        None
    } else {
        Some(o.parse().ok()?)
    };
    let mass = num(rec.get(4 + n)?)?;
    let feasible: bool = rec.get(5 + n)?.parse().ok()?;
    let wall_s: f64 = rec.get(6 + n)?.parse().ok()?;
    let e = rec.get(7 + n)?;
    let error = if e.is_empty() {
        None
    } else {
        Some(e.to_string())
    };
    let v = rec.get(8 + n)?;
    let violation = if v.is_empty() {
        None
    } else {
        Some(v.to_string())
    };
    let cells: Vec<&str> = (0..poses)
        .map(|p| rec.get(9 + n + p).unwrap_or(""))
        .collect();
    // Trailing empty cells are poses the record's run did not have.
    let parse = |cells: &[&str]| -> Option<Vec<f64>> {
        let used = cells
            .iter()
            .rposition(|c| !c.is_empty())
            .map_or(0, |k| k + 1);
        cells[..used].iter().map(|c| c.parse().ok()).collect()
    };
    let per_pose = parse(&cells)?;
    let cells2: Vec<&str> = (0..poses)
        .map(|p| rec.get(9 + n + poses + p).unwrap_or(""))
        .collect();
    let second = parse(&cells2)?;
    let cells3: Vec<&str> = (0..ncons)
        .map(|k| rec.get(9 + n + 2 * poses + k).unwrap_or(""))
        .collect();
    let constraints = parse(&cells3)?;
    // An evaluated design carries its objective and every pose's value (of its run's poses).
    if (objective.is_some() && per_pose.is_empty()) || (feasible && objective.is_none()) {
        return None;
    }
    Some((
        run,
        Record {
            id,
            solver,
            x: x?,
            objective,
            mass,
            feasible,
            per_pose,
            // (the file's own text marks a screened record)
            screened: error
                .as_deref()
                .is_some_and(|e| e.starts_with(super::evaluator::SCREENED_PREFIX)),
            error,
            wall_s,
            second,
            violation,
            constraints,
        },
    ))
}

/// Cut a damaged tail off before appending.
pub fn truncate_to(path: &Path, len: u64) -> std::io::Result<()> {
    std::fs::OpenOptions::new()
        .write(true)
        .open(path)?
        .set_len(len)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_roundtrip_bit_for_bit_and_damaged_tail_is_skipped() {
        let dir = std::env::temp_dir().join(format!("kedopt-hist-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("history.csv");
        let names = vec!["r1".to_string(), "a_arm.w".to_string()];
        let r = Record {
            id: 3,
            solver: "trust-region".into(),
            x: vec![0.1 + 0.2, 1.0 / 3.0],
            objective: Some(80.123456789),
            mass: 22.3178940001,
            feasible: true,
            per_pose: vec![80.1, 1e-300, 91.0],
            error: None,
            wall_s: 0.5,
            second: vec![81.0, 2e-300, 92.5],
            violation: None,
            screened: false,
            constraints: vec![],
        };
        let bad = Record {
            id: 4,
            feasible: false,
            objective: None,
            per_pose: vec![],
            second: vec![],
            error: Some("K is not positive definite, \"pivot\" 3".into()),
            ..r.clone()
        };
        let mut w = HistoryWriter::create(&path, &names, 3, 0).unwrap();
        w.write(0, &r).unwrap();
        w.write_event(
            0,
            "trust-region: QP step failed after 1 evaluations (status PrimalInfeasible)",
        )
        .unwrap();
        w.write(1, &bad).unwrap();
        drop(w);
        // A killed write: half a row, no newline.
        let mut f = std::fs::OpenOptions::new()
            .append(true)
            .open(&path)
            .unwrap();
        f.write_all(b"1,5,trust-region,0.3").unwrap();
        drop(f);
        let rep = read(&path, &names, 3, 0).unwrap();
        assert_eq!(rep.records.len(), 2);
        assert_eq!(rep.warnings.len(), 1, "{:?}", rep.warnings);
        let got = &rep.records[0].1;
        assert_eq!(
            got.x.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
            r.x.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
        );
        assert_eq!(got.per_pose, r.per_pose);
        assert_eq!(got.second, r.second);
        assert_eq!(got.objective, r.objective);
        assert_eq!(rep.records[1].1.error, bad.error);
        assert_eq!(rep.records[1].0, 1);
        truncate_to(&path, rep.valid_len).unwrap();
        // A record of a run with fewer poses (an exchange round) reads back with its own.
        let short = Record {
            id: 6,
            per_pose: vec![80.5, 90.0],
            second: vec![81.5, 91.0],
            ..r.clone()
        };
        // A screened record reads back screened (the file marks it by its error text), a
        // failed evaluation does not.
        let screened = Record {
            id: 7,
            objective: None,
            feasible: false,
            per_pose: vec![],
            second: vec![],
            error: Some(format!(
                "{}mass 30 > mass_max 22",
                super::super::evaluator::SCREENED_PREFIX
            )),
            screened: true,
            ..r.clone()
        };
        let mut w = HistoryWriter::append(&path, 3, 0).unwrap();
        w.write(2, &short).unwrap();
        w.write(2, &screened).unwrap();
        drop(w);
        let rep = read(&path, &names, 3, 0).unwrap();
        assert_eq!(rep.records[2].1.per_pose, short.per_pose);
        assert_eq!(rep.records[2].1.second, short.second);
        assert!(rep.records[3].1.screened && !rep.records[3].1.was_evaluated());
        assert!(!rep.records[1].1.screened && rep.records[1].1.was_evaluated());
        assert_eq!(read(&path, &names, 3, 0).unwrap().warnings.len(), 0);
        assert!(read(&path, &names[..1], 3, 0).is_err());
    }

    /// Black-box constraint values (a floor per pose) round-trip bit for bit in their `c{k}`
    /// columns, a record with fewer of them (an exchange round) reads back with its own, and a
    /// history without them keeps the header it had (older histories still resume).
    #[test]
    fn constraint_columns_roundtrip() {
        let dir = std::env::temp_dir().join(format!("kedopt-hist-c-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("history.csv");
        let names = vec!["r1".to_string(), "c_var".to_string()];
        assert_eq!(header(&names, 2, 0).len(), 3 + 2 + 6 + 4);
        assert_eq!(header(&names, 2, 3).last().unwrap(), "c2");
        let r = Record {
            id: 1,
            solver: "trust-region".into(),
            x: vec![0.1, 0.2],
            objective: Some(80.0),
            mass: 20.0,
            feasible: false,
            per_pose: vec![80.0, 81.0],
            error: None,
            wall_s: 0.1,
            second: vec![],
            violation: Some("stiffness floor at pose 1 = -0.01 < 0".into()),
            screened: false,
            constraints: vec![0.1 + 0.2, -1.0 / 3.0, 1e-300],
        };
        let short = Record {
            id: 2,
            constraints: vec![0.5],
            ..r.clone()
        };
        let mut w = HistoryWriter::create(&path, &names, 2, 3).unwrap();
        w.write(0, &r).unwrap();
        w.write(0, &short).unwrap();
        drop(w);
        let rep = read(&path, &names, 2, 3).unwrap();
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&rep.records[0].1.constraints), bits(&r.constraints));
        assert_eq!(rep.records[1].1.constraints, vec![0.5]);
        assert_eq!(rep.records[0].1.violation, r.violation);
        // the same file read as a history without constraints: another header, refused
        assert!(read(&path, &names, 2, 0).is_err());
        let _ = std::fs::remove_dir_all(&dir);
    }
}
