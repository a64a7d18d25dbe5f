//! Sweeps from Python: the runs of a grid over scene fields, in the CLI's order, each run a task
//! that any executor can carry (plain strings and numbers in, a summary dict out).

use crate::errors::SceneError;
use crate::sim::plant_choice;
use omnibot::sweep::{ALIASES, ParamRange, RunSpec, SweepPlan, check_paths, run_point, scene_tree};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use rayon::prelude::*;
use serde_json::Value;

/// A sweep's plan: base scene (JSON text), parameters as (name, path), runs as dicts.
type SweepTable<'py> = (String, Vec<(String, String)>, Vec<Bound<'py, PyDict>>);

fn plan(params: &[(String, String)], plant: Option<&str>) -> PyResult<SweepPlan> {
    Ok(SweepPlan {
        params: params
            .iter()
            .map(|(name, path)| ParamRange {
                name: name.clone(),
                path: path.clone(),
                lo: 0.0,
                hi: 0.0,
                n: 1,
            })
            .collect(),
        runs_per_point: 1,
        seed: 1,
        monte_carlo: None,
        shard: (1, 1),
        plant: plant_choice(plant)?,
    })
}

/// The sweep's base scene (JSON text), its parameters as (name, path) and its runs in the CLI's
/// order (the last parameter varies fastest, then the repetitions): dicts of `run`, `point`,
/// `rep`, `seed` and `values`.
#[pyfunction]
#[pyo3(signature = (scene, params, runs_per_point = 1, seed = 1, plant = None))]
pub fn sweep_plan<'py>(
    py: Python<'py>,
    scene: &Bound<'py, PyAny>,
    params: Vec<(String, Vec<f64>)>,
    runs_per_point: u64,
    seed: u64,
    plant: Option<&str>,
) -> PyResult<SweepTable<'py>> {
    let scene = crate::scene::scene_arg(Some(scene), None)?;
    if params.is_empty() {
        return Err(PyValueError::new_err(
            "params is empty: name at least one field to sweep",
        ));
    }
    if runs_per_point == 0 {
        return Err(PyValueError::new_err("runs_per_point must be at least 1"));
    }
    let mut named = Vec::new();
    let mut points: u64 = 1;
    for (name, values) in &params {
        if values.is_empty() {
            return Err(PyValueError::new_err(format!(
                "params[{name:?}] has no values"
            )));
        }
        if let Some(v) = values.iter().find(|v| !v.is_finite()) {
            return Err(PyValueError::new_err(format!(
                "params[{name:?}] holds {v}, not a finite number"
            )));
        }
        let path = ALIASES
            .iter()
            .find(|(a, _)| a == name)
            .map_or(name.clone(), |(_, p)| (*p).to_string());
        named.push((name.clone(), path));
        points = points.saturating_mul(values.len() as u64);
    }
    let total = points.saturating_mul(runs_per_point);
    if total > omnibot::sweep::MAX_RUNS_PER_PROCESS {
        return Err(PyValueError::new_err(format!(
            "the sweep has {total} runs; at most {} are planned at once: split it",
            omnibot::sweep::MAX_RUNS_PER_PROCESS
        )));
    }
    let base = scene_tree(&scene).map_err(|e| PyValueError::new_err(e.to_string()))?;
    check_paths(&base, &plan(&named, plant)?).map_err(|e| SceneError::new_err(e.to_string()))?;
    let mut runs = Vec::with_capacity(total as usize);
    for j in 0..points {
        let mut rest = j;
        let mut values = vec![0.0; params.len()];
        for (k, (_, vs)) in params.iter().enumerate().rev() {
            let n = vs.len() as u64;
            values[k] = vs[(rest % n) as usize];
            rest /= n;
        }
        for rep in 0..runs_per_point {
            let d = PyDict::new(py);
            d.set_item("run", j * runs_per_point + rep)?;
            d.set_item("point", j)?;
            d.set_item("rep", rep)?;
            d.set_item("seed", seed.wrapping_add(rep))?;
            d.set_item("values", values.clone())?;
            runs.push(d);
        }
    }
    Ok((base.to_string(), named, runs))
}

/// Runs of a sweep: each `(values, seed)` applied to the base scene (JSON text) and run to its
/// end, on every core with the interpreter released. Returns, per run, `(True, summary JSON)`
/// as the CLI's runs.jsonl holds it, or `(False, the reason)`.
#[pyfunction]
#[pyo3(signature = (base, params, runs, plant = None, allow_long = false))]
pub fn sweep_run(
    py: Python<'_>,
    base: &str,
    params: Vec<(String, String)>,
    runs: Vec<(Vec<f64>, u64)>,
    plant: Option<&str>,
    allow_long: bool,
) -> PyResult<Vec<(bool, String)>> {
    let base: Value = serde_json::from_str(base)
        .map_err(|e| PyValueError::new_err(format!("the base scene is not JSON: {e}")))?;
    let plan = plan(&params, plant)?;
    if let Some((values, _)) = runs.iter().find(|(v, _)| v.len() != params.len()) {
        return Err(PyValueError::new_err(format!(
            "a run has {} values for {} parameters",
            values.len(),
            params.len()
        )));
    }
    let out: Vec<(bool, String)> = py.detach(|| {
        runs.par_iter()
            .map(|(values, seed)| {
                let spec = RunSpec {
                    run: 0,
                    point: 0,
                    rep: 0,
                    seed: *seed,
                    values: plan
                        .params
                        .iter()
                        .zip(values)
                        .map(|(p, v)| (p.name.clone(), *v))
                        .collect(),
                };
                let line = run_point(&base, &plan, &spec, "", 0, allow_long);
                if line["ok"].as_bool() == Some(true) {
                    (true, line["summary"].to_string())
                } else {
                    (
                        false,
                        line["error"]
                            .as_str()
                            .unwrap_or("the run failed")
                            .to_string(),
                    )
                }
            })
            .collect()
    });
    if out.is_empty() && !runs.is_empty() {
        return Err(PyRuntimeError::new_err("no run came back"));
    }
    Ok(out)
}
