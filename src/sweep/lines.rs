//! Runs files (`runs.jsonl` and its shards): their complete lines by run index, the sweep each
//! line belongs to, written back whole and in order, and shards merged into one.

use super::SweepError;
use serde_json::Value;
use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};

/// Reads the complete lines of a runs file, by run index; a torn last line (an interrupted write)
/// is dropped. Missing file: none.
pub fn read_lines(path: &Path) -> Result<BTreeMap<u64, String>, SweepError> {
    read_lines_of(path, true)
}

/// Checks that every line of `lines` (read from `path`) belongs to the sweep `fingerprint`.
pub fn check_fingerprint(
    path: &Path,
    lines: &BTreeMap<u64, String>,
    fingerprint: &str,
) -> Result<(), SweepError> {
    for l in lines.values() {
        let v: Value = serde_json::from_str(l).unwrap_or(Value::Null);
        let theirs = v.get("sweep").and_then(Value::as_str);
        if theirs != Some(fingerprint) {
            return Err(SweepError::Mismatch {
                path: path.to_path_buf(),
                reason: format!(
                    "holds runs of a different sweep ({}; this one is {fingerprint}): another scene, parameter range, seed, runs per point, plant or program version. Use another --out, or delete the file to start over",
                    match theirs {
                        Some(t) => format!("sweep {t}"),
                        None => "lines without a sweep fingerprint, from an older omnibot or another tool".into(),
                    }
                ),
            });
        }
    }
    Ok(())
}

fn read_lines_of(path: &Path, missing_is_empty: bool) -> Result<BTreeMap<u64, String>, SweepError> {
    let text = match std::fs::read_to_string(path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            return if missing_is_empty {
                Ok(BTreeMap::new())
            } else {
                Err(SweepError::Missing {
                    path: path.to_path_buf(),
                })
            };
        }
        Err(e) => {
            return Err(SweepError::Io {
                path: path.to_path_buf(),
                reason: e.to_string(),
            });
        }
    };
    let complete = text.ends_with('\n');
    let lines: Vec<&str> = text.lines().collect();
    let mut out = BTreeMap::new();
    for (i, l) in lines.iter().enumerate() {
        if l.trim().is_empty() {
            continue;
        }
        let last = i + 1 == lines.len();
        match serde_json::from_str::<Value>(l) {
            Ok(v) if v.get("run").and_then(Value::as_u64).is_some() => {
                let run = v["run"].as_u64().unwrap_or_default();
                if let Some(prev) = out.insert(run, (*l).to_string())
                    && prev != *l
                {
                    return Err(SweepError::Conflict {
                        run,
                        a: prev,
                        b: (*l).to_string(),
                    });
                }
            }
            _ if last && !complete => {} // torn by an interruption: run it again
            Ok(_) => {
                return Err(SweepError::BadLine {
                    path: path.to_path_buf(),
                    line: i + 1,
                    reason: "no run index".into(),
                });
            }
            Err(e) => {
                return Err(SweepError::BadLine {
                    path: path.to_path_buf(),
                    line: i + 1,
                    reason: e.to_string(),
                });
            }
        }
    }
    Ok(out)
}

/// Writes `lines` sorted by run as `path` (through `path.partial`).
pub fn write_sorted(path: &Path, lines: &BTreeMap<u64, String>) -> Result<(), SweepError> {
    let io = |e: std::io::Error| SweepError::Io {
        path: path.to_path_buf(),
        reason: e.to_string(),
    };
    let tmp = crate::files::partial_path(path);
    let mut f = std::io::BufWriter::new(std::fs::File::create(&tmp).map_err(io)?);
    for l in lines.values() {
        writeln!(f, "{l}").map_err(io)?;
    }
    f.into_inner()
        .map_err(|e| io(e.into_error()))?
        .sync_all()
        .map_err(io)?;
    std::fs::rename(&tmp, path).map_err(io)
}

/// What a merge found: the lines, sorted by run, and the runs of the sweep that none of the files
/// holds.
pub struct Merged {
    /// Every run's line, by run index.
    pub lines: BTreeMap<u64, String>,
    /// Runs in the whole sweep.
    pub total: u64,
    /// Runs of the sweep none of the files holds.
    pub missing: u64,
}

/// Merges the runs files of several shards (or interrupted runs) into one, sorted by run. Every file
/// must exist and every line belong to one sweep; runs missing from all of them are an error
/// unless `partial`.
pub fn merge(files: &[PathBuf], partial: bool) -> Result<Merged, SweepError> {
    let mut all: BTreeMap<u64, String> = BTreeMap::new();
    let mut sweep: Option<(String, u64, PathBuf)> = None;
    for f in files {
        let lines = read_lines_of(f, false)?;
        if lines.is_empty() {
            return Err(SweepError::Mismatch {
                path: f.clone(),
                reason: "holds no runs".into(),
            });
        }
        for l in lines.values() {
            let v: Value = serde_json::from_str(l).unwrap_or(Value::Null);
            let id = v.get("sweep").and_then(Value::as_str);
            let total = v.get("runs").and_then(Value::as_u64);
            let (Some(id), Some(total)) = (id, total) else {
                return Err(SweepError::Mismatch {
                    path: f.clone(),
                    reason: "has lines without a sweep fingerprint (from an older omnibot or another tool); rerun the shard".into(),
                });
            };
            match &sweep {
                None => sweep = Some((id.to_string(), total, f.clone())),
                Some((first, first_total, first_file)) if first != id || *first_total != total => {
                    return Err(SweepError::Mismatch {
                        path: f.clone(),
                        reason: format!(
                            "belongs to sweep {id} ({total} runs), but {} belongs to sweep {first} ({first_total} runs): shards of different sweeps (scene, ranges, seed, plant or version) cannot be merged",
                            first_file.display()
                        ),
                    });
                }
                Some(_) => {}
            }
        }
        for (run, line) in lines {
            match all.get(&run) {
                Some(prev) if prev != &line => {
                    return Err(SweepError::Conflict {
                        run,
                        a: prev.clone(),
                        b: line,
                    });
                }
                _ => {
                    all.insert(run, line);
                }
            }
        }
    }
    let total = sweep.map_or(0, |s| s.1);
    if let Some((&last, _)) = all.last_key_value()
        && last >= total
    {
        return Err(SweepError::Incomplete(format!(
            "run {last} is past the sweep's {total} runs"
        )));
    }
    let missing = total - all.len() as u64;
    if missing > 0 && !partial {
        let first: Vec<String> = (0..total)
            .filter(|r| !all.contains_key(r))
            .take(5)
            .map(|r| r.to_string())
            .collect();
        return Err(SweepError::Incomplete(format!(
            "the files hold {} of the sweep's {total} runs: {missing} missing (runs {}{}); a shard file is missing or unfinished (rerun it: a rerun resumes), or pass --partial to merge what there is",
            all.len(),
            first.join(", "),
            if missing > 5 { ", …" } else { "" }
        )));
    }
    Ok(Merged {
        lines: all,
        total,
        missing,
    })
}
