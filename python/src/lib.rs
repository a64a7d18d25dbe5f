//! `omnibot._native`: the Python bindings of omnibot (the `omnibot` package wraps them).
//!
//! Owns the crossing between Python and the core: scenes and their errors, runs with Python
//! controllers, the learning environments' arrays, sweep runs. It adds no physics, control or
//! scene rules of its own: every figure comes from the `omnibot` crate.

mod controller;
mod env;
mod errors;
mod scene;
mod sim;
mod sweep;

use pyo3::prelude::*;

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("SceneError", py.get_type::<errors::SceneError>())?;
    m.add("SimError", py.get_type::<errors::SimError>())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_class::<scene::PyScene>()?;
    m.add_class::<sim::PySim>()?;
    m.add_class::<controller::PyPd>()?;
    m.add_class::<env::PyEnvConfig>()?;
    m.add_class::<env::PyKiwiEnv>()?;
    m.add_class::<env::PyVecEnv>()?;
    m.add_function(wrap_pyfunction!(sweep::sweep_run, m)?)?;
    m.add_function(wrap_pyfunction!(sweep::sweep_plan, m)?)?;
    m.add("OBS_DIM", omnibot::env::OBS_DIM)?;
    m.add(
        "TELEMETRY_COLUMNS",
        omnibot::telemetry::HEADER.split(',').collect::<Vec<_>>(),
    )?;
    Ok(())
}
