//! Controllers from Python: a callable run on each control tick, and the built-in PD law
//! (`omnibot.PD`), the Rust reference a Python PD is checked against.

use numpy::PyArray1;
use omnibot::control::{ControlInput, ControlOutput, Controller, Pd, limited};
use pyo3::prelude::*;
use std::sync::{Arc, Mutex};

/// The first error a Python controller raised, kept until the run loop sees it.
pub type ErrorSlot = Arc<Mutex<Option<PyErr>>>;

/// `fn(t_s, pose, twist, ref_pose, ref_vel, ref_acc) -> 3 volts`, limited to the robot's supply.
pub struct PyController {
    pub f: Py<PyAny>,
    pub robot: String,
    pub voltage_limit_v: f64,
    pub error: ErrorSlot,
}

impl std::fmt::Debug for PyController {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "PyController({})", self.robot)
    }
}

impl PyController {
    fn call(&self, py: Python<'_>, input: &ControlInput) -> PyResult<[f64; 3]> {
        let v = |x: &omnibot::robot::Vec3| PyArray1::from_slice(py, &[x.x, x.y, x.z]);
        let r = &input.reference;
        let out = self.f.bind(py).call1((
            input.t_s,
            v(&input.pose),
            v(&input.twist),
            v(&r.z),
            v(&r.dz),
            v(&r.ddz),
        ))?;
        let volts: Vec<f64> = out.extract().map_err(|_| {
            pyo3::exceptions::PyTypeError::new_err(format!(
                "the controller of robot \"{}\" returned {}, not 3 numbers (volts)",
                self.robot,
                out.repr().map(|s| s.to_string()).unwrap_or_default()
            ))
        })?;
        match volts[..] {
            [a, b, c] if volts.iter().all(|u| u.is_finite()) => Ok([a, b, c]),
            _ => Err(pyo3::exceptions::PyValueError::new_err(format!(
                "the controller of robot \"{}\" returned {volts:?} at t = {} s: expected 3 finite volts",
                self.robot, input.t_s
            ))),
        }
    }
}

impl Controller for PyController {
    fn update(&mut self, input: &ControlInput) -> ControlOutput {
        Python::attach(|py| {
            let already = self.error.lock().map(|e| e.is_some()).unwrap_or(true);
            if already {
                return ControlOutput::default();
            }
            match self.call(py, input) {
                Ok(u) => limited(u, self.voltage_limit_v),
                Err(e) => {
                    if let Ok(mut slot) = self.error.lock() {
                        *slot = Some(e);
                    }
                    ControlOutput::default()
                }
            }
        })
    }

    fn kind(&self) -> &'static str {
        "python"
    }
}

/// PD on the pose error in volts, the world-frame effort put on the wheels' driving directions:
/// `g = k_p * (ref_pose - pose) + k_d * (ref_vel - twist)` (heading error wrapped to (-pi, pi]),
/// then `u = [by + g_th, -sin60*bx - 0.5*by + g_th, sin60*bx - 0.5*by + g_th]` with
/// `(bx, by)` = `(g_x, g_y)` turned into the body frame, scaled into the robot's voltage limit.
#[pyclass(name = "PD", module = "omnibot", frozen)]
#[derive(Clone)]
pub struct PyPd {
    #[pyo3(get)]
    pub k_p: [f64; 3],
    #[pyo3(get)]
    pub k_d: [f64; 3],
}

#[pymethods]
impl PyPd {
    #[new]
    #[pyo3(signature = (k_p = Pd::DEFAULT_K_P, k_d = Pd::DEFAULT_K_D))]
    fn new(k_p: [f64; 3], k_d: [f64; 3]) -> PyResult<Self> {
        if !k_p.iter().chain(&k_d).all(|g| g.is_finite()) {
            return Err(pyo3::exceptions::PyValueError::new_err(format!(
                "PD gains must be finite numbers, got k_p={k_p:?}, k_d={k_d:?}"
            )));
        }
        Ok(Self { k_p, k_d })
    }

    fn __repr__(&self) -> String {
        format!("PD(k_p={:?}, k_d={:?})", self.k_p, self.k_d)
    }
}

impl PyPd {
    pub fn build(&self, voltage_limit_v: f64) -> Pd {
        Pd {
            k_p: self.k_p,
            k_d: self.k_d,
            voltage_limit_v,
        }
    }
}
