//! The package's exceptions, and the core's errors turned into them.

use pyo3::create_exception;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;

create_exception!(
    omnibot,
    SceneError,
    PyValueError,
    "A scene that cannot be read or breaks a rule; the message starts with file:line:column (line:column for text)."
);
create_exception!(
    omnibot,
    SimError,
    PyRuntimeError,
    "A run that cannot start or go on: a diverging plant, a run too long, an unknown robot."
);

pub fn scene_error(e: omnibot::scene::SceneError) -> PyErr {
    SceneError::new_err(e.to_string())
}

pub fn sim_error(e: omnibot::sim::SimError) -> PyErr {
    match e {
        omnibot::sim::SimError::Scene(s) => scene_error(s),
        other => SimError::new_err(other.to_string()),
    }
}

pub fn env_error(e: omnibot::env::EnvError) -> PyErr {
    match e {
        omnibot::env::EnvError::Scene(s) => scene_error(s),
        omnibot::env::EnvError::Sim(s) => sim_error(s),
        omnibot::env::EnvError::Config(c) => PyValueError::new_err(c),
    }
}
