//! Parameter sweeps: a grid (or Monte Carlo draw) over numeric scene fields, each run a line of
//! JSON (its parameters and summary) in `runs.jsonl`, split into shards for job arrays, resumable
//! after an interruption, and drawn as a heat map (two parameters) or a curve with spread (one).
//!
//! A parameter is a dotted path into the scene as its fields are named in RON, with enum variants
//! and list indices as steps (`robots.0.params.mass_kg`, `plant.Rapier.ground_mu`,
//! `robots.*.controller.Adaptive.k_p.0`; `*` means every element), or one of the short names of
//! [`ALIASES`]. Runs themselves go through `sim`; this room owns the grid, the lines and the files.

use crate::metrics::Summary;
use crate::scene::Scene;
use crate::sim::{PlantChoice, Sim};
use serde_json::Value;
use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};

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
    #[error("--param `{0}`: expected PATH=LO..HI:N, e.g. robots.0.params.mass_kg=20..80:8")]
    ParamSyntax(String),
    #[error("--param `{spec}`: {reason}")]
    ParamValue { spec: String, reason: String },
    #[error("unknown parameter path `{path}`: {reason}")]
    UnknownPath { path: String, reason: String },
    #[error("--shard {0}: expected I/N with 1 ≤ I ≤ N")]
    Shard(String),
    #[error("the scene cannot be written as a sweep base: {0}")]
    Encode(String),
    #[error("{path}: {reason}")]
    Io { path: PathBuf, reason: String },
    #[error("{path}:{line}: not a sweep line: {reason}")]
    BadLine {
        path: PathBuf,
        line: usize,
        reason: String,
    },
    #[error("run {run} appears twice with different results ({a} and {b})")]
    Conflict { run: u64, a: String, b: String },
}

/// One swept parameter: `n` values from `lo` to `hi`.
#[derive(Debug, Clone, PartialEq)]
pub struct ParamRange {
    /// As the user wrote it (an alias or a path).
    pub name: String,
    /// The path it stands for.
    pub path: String,
    pub lo: f64,
    pub hi: f64,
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
            .parse()
            .map_err(|_| bad(format!("N = `{n}` is not a whole number")))?;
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
    pub params: Vec<ParamRange>,
    pub runs_per_point: usize,
    pub seed: u64,
    /// Draw this many points uniformly from the ranges instead of the grid.
    pub monte_carlo: Option<usize>,
    /// (I, N), 1-based: run only runs whose index ≡ I − 1 (mod N).
    pub shard: (usize, usize),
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
    pub run: u64,
    pub point: u64,
    pub rep: u64,
    pub seed: u64,
    pub values: Vec<(String, f64)>,
}

impl SweepPlan {
    /// Every run of the sweep, all shards, in index order.
    pub fn all_runs(&self) -> Vec<RunSpec> {
        let points: Vec<Vec<f64>> = match self.monte_carlo {
            Some(m) => {
                let mut rng = fastrand::Rng::with_seed(self.seed);
                (0..m)
                    .map(|_| {
                        self.params
                            .iter()
                            .map(|p| p.lo + (p.hi - p.lo) * rng.f64())
                            .collect()
                    })
                    .collect()
            }
            None => {
                let mut points = vec![Vec::new()];
                for p in &self.params {
                    points = points
                        .into_iter()
                        .flat_map(|pt| {
                            (0..p.n).map(move |k| {
                                let mut q = pt.clone();
                                q.push(p.value(k));
                                q
                            })
                        })
                        .collect();
                }
                points
            }
        };
        let k = self.runs_per_point.max(1) as u64;
        points
            .iter()
            .enumerate()
            .flat_map(|(j, pt)| {
                (0..k).map(move |rep| RunSpec {
                    run: j as u64 * k + rep,
                    point: j as u64,
                    rep,
                    seed: self.seed.wrapping_add(rep),
                    values: self
                        .params
                        .iter()
                        .zip(pt)
                        .map(|(p, &v)| (p.name.clone(), v))
                        .collect(),
                })
            })
            .collect()
    }

    /// This shard's runs.
    pub fn my_runs(&self) -> Vec<RunSpec> {
        let (i, n) = self.shard;
        self.all_runs()
            .into_iter()
            .filter(|r| r.run % n as u64 == (i - 1) as u64)
            .collect()
    }
}

/// Sets every place `path` names in `v` to `x`; errors name the first step that does not exist.
fn set_path(v: &mut Value, steps: &[&str], x: f64, done: &str) -> Result<usize, String> {
    let Some((step, rest)) = steps.split_first() else {
        return match v {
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

/// Checks that every parameter path names at least one number in the scene.
pub fn check_paths(base: &Value, params: &[ParamRange]) -> Result<(), SweepError> {
    for p in params {
        let mut v = base.clone();
        let steps: Vec<&str> = p.path.split('.').collect();
        match set_path(&mut v, &steps, p.lo, "") {
            Ok(0) => {
                return Err(SweepError::UnknownPath {
                    path: p.name.clone(),
                    reason: "it names no value (an empty list?)".into(),
                });
            }
            Ok(_) => {}
            Err(reason) => {
                return Err(SweepError::UnknownPath {
                    path: p.name.clone(),
                    reason,
                });
            }
        }
    }
    Ok(())
}

/// Runs one point: the scene with its values set, on the plan's plant.
pub fn run_point(base: &Value, plan: &SweepPlan, spec: &RunSpec) -> Value {
    let result = (|| -> Result<Summary, String> {
        let mut tree = base.clone();
        for ((_, x), p) in spec.values.iter().zip(&plan.params) {
            let steps: Vec<&str> = p.path.split('.').collect();
            set_path(&mut tree, &steps, *x, "")?;
        }
        if let Some(seed) = tree.get_mut("seed") {
            *seed = serde_json::json!(spec.seed);
        }
        let scene: Scene = serde_json::from_value(tree)
            .map_err(|e| format!("the scene refuses these values: {e}"))?;
        let mut sim = Sim::new(&scene, plan.plant, None).map_err(|e| e.to_string())?;
        sim.run(&mut |_| {}).map_err(|e| e.to_string())?;
        Ok(sim.summary(0.0))
    })();
    let params: Vec<Value> = spec
        .values
        .iter()
        .map(|(n, x)| serde_json::json!([n, x]))
        .collect();
    let mut line = serde_json::json!({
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

/// Reads the complete lines of a runs file, by run index; a torn last line (an interrupted write)
/// is dropped. Missing file: none.
pub fn read_lines(path: &Path) -> Result<BTreeMap<u64, String>, SweepError> {
    let text = match std::fs::read_to_string(path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(BTreeMap::new()),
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

/// Merges the runs files of several shards (or interrupted runs) into one, sorted by run.
pub fn merge(files: &[PathBuf]) -> Result<BTreeMap<u64, String>, SweepError> {
    let mut all: BTreeMap<u64, String> = BTreeMap::new();
    for f in files {
        for (run, line) in read_lines(f)? {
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
    Ok(all)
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
