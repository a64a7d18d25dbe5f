//! Parameter sweeps: a grid (or Monte Carlo draw) over numeric scene fields, each run a line of
//! JSON (its parameters and summary) in `runs.jsonl`, split into shards for job arrays, resumable
//! after an interruption, and drawn as a heat map (two parameters) or a curve with spread (one).
//!
//! A parameter is a dotted path into the scene as its fields are named in RON, with enum variants
//! and list indices as steps (`robots.0.params.mass_kg`, `plant.Rapier.ground_mu`,
//! `robots.*.controller.Adaptive.k_p.0`; `*` means every element), or one of the short names of
//! [`ALIASES`]. Runs themselves go through `sim`; this room owns the grid, the lines and the files
//! (`lines`: reading, checking, writing and merging runs files).

use crate::metrics::Summary;
use crate::scene::Scene;
use crate::sim::{PlantChoice, Sim};
use serde_json::Value;
use std::path::PathBuf;

mod lines;
pub use lines::{Merged, check_fingerprint, merge, read_lines, write_sorted};

/// Short names for the fields swept most.
pub const ALIASES: [(&str, &str); 6] = [
    ("mass", "robots.*.params.mass_kg"),
    ("robot.mass", "robots.*.params.mass_kg"),
    ("inertia", "robots.*.params.inertia_kg_m2"),
    ("robot.inertia", "robots.*.params.inertia_kg_m2"),
    ("ground_mu", "plant.Rapier.ground_mu"),
    ("friction", "plant.Rapier.ground_mu"),
];

/// Why a sweep could not be set up or written.
#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    /// A `--param` not of the form `PATH=LO..HI:N` (the spec as given).
    #[error("--param `{0}`: expected PATH=LO..HI:N, e.g. robots.0.params.mass_kg=20..80:8")]
    ParamSyntax(String),
    /// A `--param` whose bounds or count cannot be used (not a finite number, N = 0, ...).
    #[error("--param `{spec}`: {reason}")]
    ParamValue {
        /// The spec as given.
        spec: String,
        /// What is wrong with it.
        reason: String,
    },
    /// A parameter path that names no number of the scene, or one its values do not fit.
    #[error("unknown parameter path `{path}`: {reason}")]
    UnknownPath {
        /// The parameter as the user wrote it (an alias or a path).
        path: String,
        /// Where the path fails, or why the values do not fit.
        reason: String,
    },
    /// A `--shard` not of the form `I/N` with 1 ≤ I ≤ N (as given).
    #[error("--shard {0}: expected I/N with 1 ≤ I ≤ N")]
    Shard(String),
    /// The scene could not be turned into the JSON tree runs edit.
    #[error("the scene cannot be written as a sweep base: {0}")]
    Encode(String),
    /// A runs file could not be read or written.
    #[error("{path}: {reason}")]
    Io {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        reason: String,
    },
    /// A complete line of a runs file that is not JSON with a run index.
    #[error("{path}:{line}: not a sweep line: {reason}")]
    BadLine {
        /// The file.
        path: PathBuf,
        /// The line (1-based).
        line: usize,
        /// What is wrong with it.
        reason: String,
    },
    /// Two lines of one run that differ, in one file or across merged ones.
    #[error("run {run} appears twice with different results ({a} and {b})")]
    Conflict {
        /// The run's index.
        run: u64,
        /// The first line seen.
        a: String,
        /// The other.
        b: String,
    },
    /// A runs file of another sweep (or with no fingerprint, or no runs).
    #[error("{path}: {reason}")]
    Mismatch {
        /// The file.
        path: PathBuf,
        /// How it does not match.
        reason: String,
    },
    /// More runs than [`MAX_RUNS`] in all, or than [`MAX_RUNS_PER_PROCESS`] in one shard.
    #[error("the sweep has {runs} run(s){scope}; {limit}: {advice}")]
    TooMany {
        /// The runs asked for (the whole sweep's, or the shard's).
        runs: u64,
        /// Which shard, in words (" in shard I/N of T"); empty for the whole sweep.
        scope: String,
        /// The limit passed, in words.
        limit: String,
        /// What to do instead.
        advice: String,
    },
    /// A shard file to merge does not exist.
    #[error("{}: no such shard file", path.display())]
    Missing {
        /// The file.
        path: PathBuf,
    },
    /// A merge lacks runs of the sweep (without `partial`), or holds runs past its end.
    #[error("{0}")]
    Incomplete(String),
}

/// The most runs one process (one shard) takes on; more are split with `--shard I/N`.
pub const MAX_RUNS_PER_PROCESS: u64 = 1_000_000;
/// The most runs a whole sweep may have, all shards together.
pub const MAX_RUNS: u64 = 1_000_000_000;

/// One swept parameter: `n` values from `lo` to `hi`.
#[derive(Debug, Clone, PartialEq)]
pub struct ParamRange {
    /// As the user wrote it (an alias or a path).
    pub name: String,
    /// The path it stands for.
    pub path: String,
    /// The first value.
    pub lo: f64,
    /// The last value (may be below `lo`).
    pub hi: f64,
    /// How many values, evenly spaced from `lo` to `hi` (at least 1).
    pub n: usize,
}

impl ParamRange {
    /// Parses `PATH=LO..HI:N`.
    pub fn parse(spec: &str) -> Result<Self, SweepError> {
        let syntax = || SweepError::ParamSyntax(spec.to_string());
        let (name, range) = spec.split_once('=').ok_or_else(syntax)?;
        let (lohi, n) = range.rsplit_once(':').ok_or_else(syntax)?;
        let (lo, hi) = lohi.split_once("..").ok_or_else(syntax)?;
        let bad = |reason: String| SweepError::ParamValue {
            spec: spec.to_string(),
            reason,
        };
        if hi.starts_with('.') {
            return Err(bad(format!(
                "`{lohi}` has more than two dots between LO and HI: write LO..HI, e.g. 1..2 (or 1.0..0.2)"
            )));
        }
        let num = |s: &str| {
            s.trim()
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| bad(format!("`{s}` is not a finite number")))
        };
        let (lo, hi) = (num(lo)?, num(hi)?);
        let n: usize = n
            .trim()
            .parse::<u64>()
            .ok()
            .and_then(|n| usize::try_from(n).ok())
            .filter(|n| (*n as u64) <= MAX_RUNS)
            .ok_or_else(|| {
                bad(format!(
                    "N = `{n}` is not a whole number from 1 to {MAX_RUNS}"
                ))
            })?;
        if n == 0 {
            return Err(bad("N = 0: a range needs at least one value".into()));
        }
        if n == 1 && lo != hi {
            return Err(bad(format!(
                "N = 1 but LO ≠ HI: write {name}={lo}..{lo}:1 for one value"
            )));
        }
        let name = name.trim().to_string();
        let path = ALIASES
            .iter()
            .find(|(a, _)| *a == name)
            .map_or(name.clone(), |(_, p)| (*p).to_string());
        Ok(Self {
            name,
            path,
            lo,
            hi,
            n,
        })
    }

    /// The k-th of the n grid values.
    pub fn value(&self, k: usize) -> f64 {
        if self.n == 1 {
            self.lo
        } else {
            self.lo + (self.hi - self.lo) * k as f64 / (self.n - 1) as f64
        }
    }
}

/// A whole sweep: which points, how often each, which share of them this process runs.
#[derive(Debug, Clone)]
pub struct SweepPlan {
    /// The swept parameters; the grid varies the last fastest.
    pub params: Vec<ParamRange>,
    /// Runs at each point, the k-th (from 0) with seed `seed` + k.
    pub runs_per_point: u64,
    /// Seed of the runs and of the Monte Carlo draws.
    pub seed: u64,
    /// Draw this many points uniformly from the ranges instead of the grid.
    pub monte_carlo: Option<u64>,
    /// (I, N), 1-based: run only runs whose index ≡ I − 1 (mod N).
    pub shard: (usize, usize),
    /// The plant every run goes on.
    pub plant: PlantChoice,
}

/// Parses `I/N`.
pub fn parse_shard(s: &str) -> Result<(usize, usize), SweepError> {
    let err = || SweepError::Shard(s.to_string());
    let (i, n) = s.split_once('/').ok_or_else(err)?;
    let (i, n): (usize, usize) = (
        i.trim().parse().map_err(|_| err())?,
        n.trim().parse().map_err(|_| err())?,
    );
    if n == 0 || i == 0 || i > n {
        return Err(err());
    }
    Ok((i, n))
}

/// One run of the sweep: its index, its point and its parameter values.
#[derive(Debug, Clone, PartialEq)]
pub struct RunSpec {
    /// The run's index in the sweep: point × runs per point + rep.
    pub run: u64,
    /// The point's index (grid order, or the draw's).
    pub point: u64,
    /// Which run of its point, from 0.
    pub rep: u64,
    /// The scene's seed for this run: the plan's seed + `rep` (unless the sweep sets `seed`).
    pub seed: u64,
    /// (name as written, value) of each parameter.
    pub values: Vec<(String, f64)>,
}

impl SweepPlan {
    /// Points of the sweep (grid points or draws), or None past [`MAX_RUNS`].
    fn points(&self) -> Option<u64> {
        match self.monte_carlo {
            Some(m) => Some(m),
            None => self
                .params
                .iter()
                .try_fold(1u64, |acc, p| acc.checked_mul(p.n as u64)),
        }
    }

    /// Runs of the whole sweep, all shards.
    pub fn total_runs(&self) -> Result<u64, SweepError> {
        let total = self
            .points()
            .and_then(|p| p.checked_mul(self.runs_per_point.max(1)))
            .filter(|t| *t <= MAX_RUNS);
        total.ok_or_else(|| SweepError::TooMany {
            runs: self
                .points()
                .unwrap_or(u64::MAX)
                .saturating_mul(self.runs_per_point.max(1)),
            scope: String::new(),
            limit: format!("at most {MAX_RUNS} in all"),
            advice: "no sweep goes past a billion runs; use fewer points or runs per point".into(),
        })
    }

    /// Checks that this shard's share fits one process.
    pub fn check_size(&self) -> Result<(), SweepError> {
        let total = self.total_runs()?;
        let (i, n) = (self.shard.0 as u64, self.shard.1 as u64);
        let mine = total.saturating_sub(i - 1).div_ceil(n);
        if mine > MAX_RUNS_PER_PROCESS {
            let shards = total.div_ceil(MAX_RUNS_PER_PROCESS);
            return Err(SweepError::TooMany {
                runs: mine,
                scope: if n > 1 {
                    format!(" in shard {i}/{n} of {total}")
                } else {
                    String::new()
                },
                limit: format!("at most {MAX_RUNS_PER_PROCESS} run in one process"),
                advice: format!(
                    "split it into at least {shards} shards with --shard I/{shards} (one process each, e.g. a job array) and join them with sweep-merge"
                ),
            });
        }
        Ok(())
    }

    /// The values of point `j` (grid order: the last parameter varies fastest).
    fn grid_point(&self, mut j: u64) -> Vec<f64> {
        let mut values = vec![0.0; self.params.len()];
        for (k, p) in self.params.iter().enumerate().rev() {
            let n = p.n as u64;
            values[k] = p.value((j % n) as usize);
            j /= n;
        }
        values
    }

    /// This shard's runs, in index order; the others are not built (call `check_size` first).
    pub fn my_runs(&self) -> Vec<RunSpec> {
        let (i, n) = (self.shard.0 as u64, self.shard.1 as u64);
        let k = self.runs_per_point.max(1);
        let points = self.points().unwrap_or(0);
        let mut rng = fastrand::Rng::with_seed(self.seed);
        let mut out = Vec::new();
        for j in 0..points {
            let values = match self.monte_carlo {
                // Draws are made for every point, so each shard sees the same points.
                Some(_) => self
                    .params
                    .iter()
                    .map(|p| p.lo + (p.hi - p.lo) * rng.f64())
                    .collect(),
                None => {
                    // Skip points with no run in this shard without building them.
                    if (0..k).all(|rep| (j * k + rep) % n != i - 1) {
                        continue;
                    }
                    self.grid_point(j)
                }
            };
            for rep in 0..k {
                let run = j * k + rep;
                if run % n != i - 1 {
                    continue;
                }
                out.push(RunSpec {
                    run,
                    point: j,
                    rep,
                    seed: self.seed.wrapping_add(rep),
                    values: self
                        .params
                        .iter()
                        .zip(&values)
                        .map(|(p, &v)| (p.name.clone(), v))
                        .collect(),
                });
            }
        }
        out
    }

    /// Every run of the sweep, all shards, in index order.
    pub fn all_runs(&self) -> Vec<RunSpec> {
        Self {
            shard: (1, 1),
            ..self.clone()
        }
        .my_runs()
    }

    /// What defines the sweep's runs, as a short hex digest stored in every line: the base scene,
    /// the parameters and their ranges, the runs per point, the seed, Monte Carlo, the plant and
    /// this program's version. A rerun into the same file must match it.
    pub fn fingerprint(&self, base: &Value) -> String {
        let params: Vec<Value> = self
            .params
            .iter()
            .map(|p| serde_json::json!([p.name, p.path, p.lo, p.hi, p.n]))
            .collect();
        let key = serde_json::json!({
            "version": env!("CARGO_PKG_VERSION"),
            "scene": base,
            "params": params,
            "runs_per_point": self.runs_per_point,
            "seed": self.seed,
            "monte_carlo": self.monte_carlo,
            "plant": format!("{:?}", self.plant),
        });
        // FNV-1a, 64 bits: stable across builds and platforms (std's hasher is not).
        let mut h: u64 = 0xcbf2_9ce4_8422_2325;
        for b in key.to_string().bytes() {
            h ^= u64::from(b);
            h = h.wrapping_mul(0x0100_0000_01b3);
        }
        format!("{h:016x}")
    }
}

/// Sets every place `path` names in `v` to `x`; errors name the first step that does not exist.
fn set_path(v: &mut Value, steps: &[&str], x: f64, done: &str) -> Result<usize, String> {
    let Some((step, rest)) = steps.split_first() else {
        return match v {
            // Whole-number fields (the seed, substeps, encoder pulses) take whole values only.
            Value::Number(n) if n.is_u64() || n.is_i64() => {
                if x.fract() != 0.0 || x < 0.0 || x > 2f64.powi(53) {
                    return Err(format!(
                        "`{done}` takes whole numbers >= 0, and {x} is not one"
                    ));
                }
                *v = serde_json::json!(x as u64);
                Ok(1)
            }
            Value::Number(_) | Value::Null => {
                *v = serde_json::json!(x);
                Ok(1)
            }
            other => Err(format!("`{done}` is not a number (it is {})", kind(other))),
        };
    };
    let here = if done.is_empty() {
        (*step).to_string()
    } else {
        format!("{done}.{step}")
    };
    match v {
        Value::Array(items) => {
            if *step == "*" {
                let mut count = 0;
                for item in items.iter_mut() {
                    count += set_path(item, rest, x, &here)?;
                }
                return Ok(count);
            }
            let i: usize = step.parse().map_err(|_| {
                format!("`{done}` is a list: the next step must be an index or *, not `{step}`")
            })?;
            let len = items.len();
            let item = items
                .get_mut(i)
                .ok_or_else(|| format!("`{done}` has {len} element(s), no index {i}"))?;
            set_path(item, rest, x, &here)
        }
        Value::Object(map) => {
            // An enum variant with data is one key; a struct has its fields.
            if let Some(inner) = map.get_mut(*step) {
                return set_path(inner, rest, x, &here);
            }
            let keys: Vec<&String> = map.keys().collect();
            Err(
                if keys.len() == 1 && keys[0].chars().next().is_some_and(char::is_uppercase) {
                    format!(
                        "`{}` is {} here, not `{step}`",
                        if done.is_empty() { "the scene" } else { done },
                        keys[0]
                    )
                } else {
                    format!(
                        "no field `{step}` in `{}` (it has {})",
                        if done.is_empty() { "the scene" } else { done },
                        keys.iter()
                            .map(|k| format!("`{k}`"))
                            .collect::<Vec<_>>()
                            .join(", ")
                    )
                },
            )
        }
        other => Err(format!("`{done}` is {}, it has no `{step}`", kind(other))),
    }
}

/// Levenshtein distance of two short names (characters inserted, removed or changed).
fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut prev = row[0];
        row[0] = i + 1;
        for (j, cb) in b.iter().enumerate() {
            let next = (prev + usize::from(ca != *cb))
                .min(row[j] + 1)
                .min(row[j + 1] + 1);
            prev = row[j + 1];
            row[j + 1] = next;
        }
    }
    row[b.len()]
}

fn kind(v: &Value) -> &'static str {
    match v {
        Value::Null => "empty",
        Value::Bool(_) => "a flag",
        Value::Number(_) => "a number",
        Value::String(_) => "text",
        Value::Array(_) => "a list",
        Value::Object(_) => "a structure",
    }
}

/// The scene as a JSON tree, the base every run edits.
pub fn scene_tree(scene: &Scene) -> Result<Value, SweepError> {
    serde_json::to_value(scene).map_err(|e| SweepError::Encode(e.to_string()))
}

/// Checks that every parameter path names at least one number in the scene, and that the values
/// it will take fit it (whole numbers where the field is one).
pub fn check_paths(base: &Value, plan: &SweepPlan) -> Result<(), SweepError> {
    for p in &plan.params {
        let steps: Vec<&str> = p.path.split('.').collect();
        // The ends of the range, and the grid's step where it has one.
        let mut tries = vec![p.lo, p.hi];
        if plan.monte_carlo.is_some() {
            tries.push(p.lo + 0.5 * (p.hi - p.lo) + 1e-3 * (p.hi - p.lo).abs());
        } else if p.n > 1 {
            tries.push(p.value(1));
        }
        let mut first = Ok(0);
        for x in tries {
            let mut v = base.clone();
            first = set_path(&mut v, &steps, x, "");
            if first.is_err() {
                break;
            }
        }
        match first {
            Ok(0) => {
                return Err(SweepError::UnknownPath {
                    path: p.name.clone(),
                    reason: "it names no value (an empty list?)".into(),
                });
            }
            Ok(_) => {}
            Err(reason) => {
                // A misspelt alias (`mas`): say which one was meant.
                let near = ALIASES
                    .iter()
                    .map(|(a, _)| (edit_distance(a, &p.name), *a))
                    .filter(|(d, _)| *d <= 2)
                    .min();
                let reason = match near {
                    Some((_, alias)) => format!("{reason}; did you mean `{alias}`?"),
                    None => reason,
                };
                return Err(SweepError::UnknownPath {
                    path: p.name.clone(),
                    reason,
                });
            }
        }
    }
    Ok(())
}

/// Runs one point: the scene with its values set, on the plan's plant. `sweep` is the plan's
/// fingerprint and `total` its number of runs, both kept in the line.
pub fn run_point(
    base: &Value,
    plan: &SweepPlan,
    spec: &RunSpec,
    sweep: &str,
    total: u64,
    allow_long: bool,
) -> Value {
    let result = (|| -> Result<Summary, String> {
        let mut tree = base.clone();
        for ((_, x), p) in spec.values.iter().zip(&plan.params) {
            let steps: Vec<&str> = p.path.split('.').collect();
            set_path(&mut tree, &steps, *x, "")?;
        }
        // The run's seed, unless the sweep sets the scene's seed itself.
        if !plan.params.iter().any(|p| p.path == "seed")
            && let Some(seed) = tree.get_mut("seed")
        {
            *seed = serde_json::json!(spec.seed);
        }
        let scene: Scene = serde_json::from_value(tree)
            .map_err(|e| format!("the scene refuses these values: {e}"))?;
        // One run of many: its robots share this thread.
        let sim = crate::sim::one_of_many(|| {
            if allow_long {
                Sim::new_unbounded(&scene, plan.plant, None)
            } else {
                Sim::new(&scene, plan.plant, None)
            }
        });
        let mut sim = sim.map_err(|e| e.to_string())?;
        sim.run(&mut |_| {}).map_err(|e| e.to_string())?;
        Ok(sim.summary(0.0))
    })();
    let params: Vec<Value> = spec
        .values
        .iter()
        .map(|(n, x)| serde_json::json!([n, x]))
        .collect();
    let mut line = serde_json::json!({
        "sweep": sweep,
        "runs": total,
        "run": spec.run,
        "point": spec.point,
        "rep": spec.rep,
        "seed": spec.seed,
        "params": params,
    });
    match result {
        Ok(summary) => {
            let mut s = serde_json::to_value(&summary).unwrap_or(Value::Null);
            // Wall time differs run to run; a line must not.
            if let Some(m) = s.as_object_mut() {
                m.remove("wall_time_s");
            }
            line["ok"] = Value::Bool(true);
            line["summary"] = s;
        }
        Err(e) => {
            line["ok"] = Value::Bool(false);
            line["error"] = Value::String(e);
        }
    }
    line
}

/// A metric of a line: the largest value of robot figure `metric` over the robots; None for a
/// failed run or a missing metric.
pub fn metric_of(line: &Value, metric: &str) -> Option<f64> {
    if line.get("ok") != Some(&Value::Bool(true)) {
        return None;
    }
    line["summary"]["robots"]
        .as_array()?
        .iter()
        .filter_map(|r| r.get(metric).and_then(Value::as_f64))
        .reduce(f64::max)
}

/// The per-robot figures a sweep can chart (fields of a robot's summary).
pub fn metric_names() -> Vec<String> {
    let mut names: Vec<String> = serde_json::to_value(crate::metrics::Figures::default())
        .ok()
        .and_then(|v| v.as_object().map(|m| m.keys().cloned().collect()))
        .unwrap_or_default();
    names.extend(["m_hat", "j_hat", "k_hat"].map(String::from));
    names
}
