//! `omnibot.Sim`: a run of a scene, stepped from Python, with Python controllers, telemetry as
//! numpy arrays and frames from the renderer.

use crate::controller::{ErrorSlot, PyController, PyPd};
use crate::errors::{SimError, sim_error};
use numpy::{PyArray1, PyArrayMethods};
use omnibot::control::{Held, HeldVoltages};
use omnibot::render::{AdapterChoice, CameraView, RenderOptions, Renderer};
use omnibot::sim::{PlantChoice, Row, Sim, SimSnapshot};
use pyo3::exceptions::{PyRuntimeError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict};
use std::collections::HashMap;
use std::sync::Mutex;

/// The most telemetry rows a Sim keeps in memory (about 300 bytes each).
const MAX_ROWS: f64 = 4e6;

/// Plant steps run with the interpreter released between checks for Ctrl-C.
const STEPS_PER_CHECK: u64 = 20_000;

pub fn plant_choice(plant: Option<&str>) -> PyResult<PlantChoice> {
    match plant {
        None => Ok(PlantChoice::Scene),
        Some("analytic") => Ok(PlantChoice::Analytic),
        Some("rapier") => Ok(PlantChoice::Rapier),
        Some(other) => Err(PyValueError::new_err(format!(
            "plant must be None (the scene's), \"analytic\" or \"rapier\", not {other:?}"
        ))),
    }
}

pub fn camera_view(camera: &str) -> PyResult<CameraView> {
    match camera {
        "top" => Ok(CameraView::Top),
        "orbit" => Ok(CameraView::Orbit),
        "wheel" => Ok(CameraView::Wheel { robot: 0, wheel: 0 }),
        other => Err(PyValueError::new_err(format!(
            "camera must be \"top\", \"orbit\" or \"wheel\", not {other:?}"
        ))),
    }
}

/// Draws `snap` into an (H, W, 4) uint8 array, making the renderer on first use.
pub fn render_array<'py>(
    py: Python<'py>,
    renderer: &mut Option<Renderer>,
    snap: &omnibot::snapshot::Snapshot,
    width: u32,
    height: u32,
    camera: &str,
) -> PyResult<Bound<'py, PyAny>> {
    let camera = camera_view(camera)?;
    if width == 0 || height == 0 {
        return Err(PyValueError::new_err(format!(
            "width and height must be at least 1 pixel, got {width}x{height}"
        )));
    }
    let r = match renderer {
        Some(r) => r,
        None => renderer.insert(
            Renderer::new(&AdapterChoice::Auto)
                .map_err(|e| PyRuntimeError::new_err(e.to_string()))?,
        ),
    };
    r.check_size(width, height)
        .map_err(|e| PyValueError::new_err(e.to_string()))?;
    let img = r
        .render(
            snap,
            &RenderOptions {
                width,
                height,
                camera,
            },
        )
        .map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
    let flat = PyArray1::from_vec(py, img.into_raw());
    Ok(flat
        .reshape([height as usize, width as usize, 4])?
        .into_any())
}

struct Inner {
    sim: Sim,
    record: bool,
    rows: Vec<Row>,
    /// The first exception of a Python controller.
    errors: ErrorSlot,
    python_controllers: bool,
    held: HashMap<String, HeldVoltages>,
    /// Why the run cannot go on (a controller raised, the plant diverged).
    stopped: Option<String>,
    renderer: Option<Renderer>,
    wall_s: f64,
}

/// What pickling calls to rebuild a Sim, and its arguments (the snapshot, `record`).
type Reduced<'py> = (Bound<'py, PyAny>, (Bound<'py, PyBytes>, bool));

/// A run of a scene. `plant` is None (the scene's), "analytic" or "rapier".
#[pyclass(name = "Sim", module = "omnibot")]
pub struct PySim {
    inner: Mutex<Inner>,
}

impl PySim {
    /// A Sim around `sim`, keeping telemetry when `record`.
    fn of(sim: Sim, record: bool) -> Self {
        Self {
            inner: Mutex::new(Inner {
                sim,
                record,
                rows: Vec::new(),
                errors: Default::default(),
                python_controllers: false,
                held: HashMap::new(),
                stopped: None,
                renderer: None,
                wall_s: 0.0,
            }),
        }
    }

    fn lock(&self) -> PyResult<std::sync::MutexGuard<'_, Inner>> {
        self.inner.try_lock().map_err(|_| {
            PyRuntimeError::new_err("this Sim is busy in another thread (or its lock was poisoned)")
        })
    }
}

impl Inner {
    fn index(&self, name: &str) -> PyResult<usize> {
        self.sim.robot_index(name).ok_or_else(|| {
            SimError::new_err(format!(
                "no robot named {name:?} in the scene (it has {:?})",
                self.sim.robot_names()
            ))
        })
    }

    fn voltage_limit_v(&self, i: usize) -> f64 {
        self.sim.robot_params()[i].voltage_limit_v
    }

    fn check_running(&self) -> PyResult<()> {
        match &self.stopped {
            Some(why) => Err(SimError::new_err(format!(
                "the run stopped at t = {} s ({why}); make a new Sim to run again",
                self.sim.time_s()
            ))),
            None => Ok(()),
        }
    }

    /// `n` plant steps; a controller's exception or a divergence stops the run, with the rows
    /// of the failed tick dropped.
    fn advance(&mut self, py: Python<'_>, n: u64) -> PyResult<()> {
        self.check_running()?;
        let start = std::time::Instant::now();
        let mut left = n;
        let result = loop {
            if left == 0 || self.sim.is_done() {
                break Ok(());
            }
            let chunk = left.min(STEPS_PER_CHECK);
            left -= chunk;
            let r = if self.python_controllers {
                self.chunk(chunk)
            } else {
                py.detach(|| self.chunk(chunk))
            };
            if let Err(e) = r {
                break Err(e);
            }
            if let Err(e) = py.check_signals() {
                break Err(e);
            }
        };
        self.wall_s += start.elapsed().as_secs_f64();
        result
    }

    fn chunk(&mut self, n: u64) -> PyResult<()> {
        if !self.python_controllers {
            // All at once: a fleet of robots that never meet runs on every core. A failed tick
            // writes no rows, as below.
            let (rows, record) = (&mut self.rows, self.record);
            let r = self.sim.advance_by(n, &mut |row| {
                if record {
                    rows.push(*row);
                }
            });
            if let Err(e) = r {
                self.stopped = Some(e.to_string());
                return Err(sim_error(e));
            }
            return Ok(());
        }
        for _ in 0..n {
            let before = self.rows.len();
            let (rows, record) = (&mut self.rows, self.record);
            let r = self.sim.advance(&mut |row| {
                if record {
                    rows.push(*row);
                }
            });
            if self.python_controllers {
                let raised = self.errors.lock().ok().and_then(|mut e| e.take());
                if let Some(e) = raised {
                    self.rows.truncate(before);
                    self.stopped = Some("a Python controller raised".into());
                    return Err(e);
                }
            }
            if let Err(e) = r {
                self.rows.truncate(before);
                self.stopped = Some(e.to_string());
                return Err(sim_error(e));
            }
            if self.sim.is_done() {
                break;
            }
        }
        Ok(())
    }
}

fn vec3<'py>(py: Python<'py>, v: [f64; 3]) -> Bound<'py, PyArray1<f64>> {
    PyArray1::from_slice(py, &v)
}

fn vec2<'py>(py: Python<'py>, v: [f64; 2]) -> Bound<'py, PyArray1<f64>> {
    PyArray1::from_slice(py, &v)
}

fn json_to_py<'py>(py: Python<'py>, text: &str) -> PyResult<Bound<'py, PyAny>> {
    py.import("json")?.call_method1("loads", (text,))
}

#[pymethods]
impl PySim {
    #[new]
    #[pyo3(signature = (scene, plant = None, duration_s = None, allow_long = false, record = true))]
    fn new(
        scene: &Bound<'_, PyAny>,
        plant: Option<&str>,
        duration_s: Option<f64>,
        allow_long: bool,
        record: bool,
    ) -> PyResult<Self> {
        let scene = crate::scene::scene_arg(Some(scene), None)?;
        let choice = plant_choice(plant)?;
        let sim = if allow_long {
            Sim::new_unbounded(&scene, choice, duration_s)
        } else {
            Sim::new(&scene, choice, duration_s)
        }
        .map_err(sim_error)?;
        let rows = sim.duration_s()
            * scene.record_rate_hz.min(1.0 / scene.dt_s)
            * scene.robots.len() as f64;
        if record && rows > MAX_ROWS {
            return Err(SimError::new_err(format!(
                "the run would keep {rows:.3e} telemetry rows in memory (at most {MAX_ROWS:.0e}, about 1.2 GB): lower record_rate_hz or duration_s, or make the Sim with record=False"
            )));
        }
        Ok(Self::of(sim, record))
    }

    /// Simulated time now (s).
    #[getter]
    fn t_s(&self) -> PyResult<f64> {
        Ok(self.lock()?.sim.time_s())
    }

    #[getter]
    fn robot_names(&self) -> PyResult<Vec<String>> {
        Ok(self
            .lock()?
            .sim
            .robot_names()
            .into_iter()
            .map(String::from)
            .collect())
    }

    /// The run's length (s).
    #[getter]
    fn duration_s(&self) -> PyResult<f64> {
        Ok(self.lock()?.sim.duration_s())
    }

    /// The plant step (s).
    #[getter]
    fn dt_s(&self) -> PyResult<f64> {
        let g = self.lock()?;
        let (_, total) = g.sim.progress();
        Ok(g.sim.duration_s() / total.max(1) as f64)
    }

    /// Whether the run has reached its end.
    #[getter]
    fn done(&self) -> PyResult<bool> {
        Ok(self.lock()?.sim.is_done())
    }

    /// Advances `n` plant steps (control ticks, events and telemetry as in a CLI run).
    #[pyo3(signature = (n = 1))]
    fn step(&self, py: Python<'_>, n: u64) -> PyResult<()> {
        let mut g = self.lock()?;
        let (done, total) = g.sim.progress();
        if n > total - done {
            return Err(SimError::new_err(format!(
                "step({n}) goes past the end of the run: {} step(s) are left of its {total} (t = {} s of {} s); make the Sim with a longer duration_s",
                total - done,
                g.sim.time_s(),
                g.sim.duration_s()
            )));
        }
        g.advance(py, n)
    }

    /// Runs to the end (or `duration_s` more seconds) and returns the summary, as `summary.json`.
    #[pyo3(signature = (duration_s = None))]
    fn run<'py>(&self, py: Python<'py>, duration_s: Option<f64>) -> PyResult<Bound<'py, PyAny>> {
        let mut g = self.lock()?;
        let (done, total) = g.sim.progress();
        let steps = match duration_s {
            None => total - done,
            Some(d) if d.is_finite() && d >= 0.0 => {
                let (_, total) = g.sim.progress();
                let dt = g.sim.duration_s() / total.max(1) as f64;
                ((d / dt).round() as u64).min(total - done)
            }
            Some(d) => {
                return Err(PyValueError::new_err(format!(
                    "duration_s must be a finite number >= 0, got {d}"
                )));
            }
        };
        g.advance(py, steps)?;
        let summary = g.sim.summary(g.wall_s);
        let text =
            serde_json::to_string(&summary).map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
        json_to_py(py, &text)
    }

    /// The summary so far (as `run` returns it), without stepping.
    fn summary<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let g = self.lock()?;
        let text = serde_json::to_string(&g.sim.summary(g.wall_s))
            .map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
        json_to_py(py, &text)
    }

    /// Robot `name` now: `pose`, `twist`, `reference` (pose), `reference_velocity`,
    /// `reference_acceleration`, `voltages` (applied), `requested_voltages`, `estimates`
    /// (m_hat kg, J_hat kg m^2, k_hat N; NaN without adaptation) and `mass` (the true mass kg
    /// and inertia kg m^2 now), every one a numpy array.
    fn state<'py>(&self, py: Python<'py>, name: &str) -> PyResult<Bound<'py, PyDict>> {
        let g = self.lock()?;
        let i = g.index(name)?;
        let v = g
            .sim
            .robot_view(i)
            .ok_or_else(|| SimError::new_err(format!("no robot {i}")))?;
        let d = PyDict::new(py);
        let a = |x: omnibot::robot::Vec3| [x.x, x.y, x.z];
        d.set_item("pose", vec3(py, a(v.state.pose)))?;
        d.set_item("twist", vec3(py, a(v.state.twist)))?;
        d.set_item("reference", vec3(py, a(v.reference.z)))?;
        d.set_item("reference_velocity", vec3(py, a(v.reference.dz)))?;
        d.set_item("reference_acceleration", vec3(py, a(v.reference.ddz)))?;
        d.set_item("voltages", vec3(py, v.output.applied_v))?;
        d.set_item("requested_voltages", vec3(py, v.output.requested_v))?;
        let e = v
            .estimates
            .map_or([f64::NAN; 3], |e| [e.m_hat_kg, e.j_hat_kg_m2, e.k_hat_n]);
        d.set_item("estimates", vec3(py, e))?;
        // The true mass and inertia now (payloads included), as arrays like the rest.
        d.set_item("mass", vec2(py, [v.mass_kg, v.inertia_kg_m2]))?;
        Ok(d)
    }

    /// The telemetry rows so far, one numpy array per column of telemetry.csv (`robot` holds
    /// names; estimates are NaN where a controller has none, as the CSV leaves them empty).
    fn telemetry<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let g = self.lock()?;
        let rows = &g.rows;
        let names: Vec<String> = g.sim.robot_names().into_iter().map(String::from).collect();
        let d = PyDict::new(py);
        let col = |f: &dyn Fn(&Row) -> f64| -> Vec<f64> { rows.iter().map(f).collect() };
        let est = |r: &Row, k: usize| {
            r.estimates
                .map_or(f64::NAN, |e| [e.m_hat_kg, e.j_hat_kg_m2, e.k_hat_n][k])
        };
        let np = py.import("numpy")?;
        for column in omnibot::telemetry::HEADER.split(',') {
            let values: Vec<f64> = match column {
                "robot" => {
                    let list: Vec<&str> = rows
                        .iter()
                        .map(|r| names.get(r.robot).map_or("?", String::as_str))
                        .collect();
                    d.set_item(column, np.call_method1("array", (list,))?)?;
                    continue;
                }
                "over_limit" => {
                    let flags: Vec<bool> = rows.iter().map(|r| r.output.over_limit).collect();
                    d.set_item(column, PyArray1::from_vec(py, flags))?;
                    continue;
                }
                "t_s" => col(&|r| r.t_s),
                "x_m" => col(&|r| r.state.pose.x),
                "y_m" => col(&|r| r.state.pose.y),
                "theta_rad" => col(&|r| r.state.pose.z),
                "vx_mps" => col(&|r| r.state.twist.x),
                "vy_mps" => col(&|r| r.state.twist.y),
                "omega_rad_s" => col(&|r| r.state.twist.z),
                "x_ref_m" => col(&|r| r.reference.z.x),
                "y_ref_m" => col(&|r| r.reference.z.y),
                "theta_ref_rad" => col(&|r| r.reference.z.z),
                "x_meas_m" => col(&|r| r.measured.pose.x),
                "y_meas_m" => col(&|r| r.measured.pose.y),
                "theta_meas_rad" => col(&|r| r.measured.pose.z),
                "e_x_m" => col(&|r| r.error.x),
                "e_y_m" => col(&|r| r.error.y),
                "e_theta_rad" => col(&|r| r.error.z),
                "u1_v" => col(&|r| r.output.applied_v[0]),
                "u2_v" => col(&|r| r.output.applied_v[1]),
                "u3_v" => col(&|r| r.output.applied_v[2]),
                "u1_req_v" => col(&|r| r.output.requested_v[0]),
                "u2_req_v" => col(&|r| r.output.requested_v[1]),
                "u3_req_v" => col(&|r| r.output.requested_v[2]),
                "m_hat_kg" => col(&|r| est(r, 0)),
                "j_hat_kg_m2" => col(&|r| est(r, 1)),
                "k_hat_n" => col(&|r| est(r, 2)),
                "mass_kg" => col(&|r| r.mass_kg),
                "inertia_kg_m2" => col(&|r| r.inertia_kg_m2),
                "fw_hat_n" => col(&|r| r.friction_hat_n.map_or(f64::NAN, |f| f[0])),
                "ft_hat_n" => col(&|r| r.friction_hat_n.map_or(f64::NAN, |f| f[1])),
                other => {
                    return Err(PyRuntimeError::new_err(format!(
                        "telemetry column {other} has no source (a bug)"
                    )));
                }
            };
            d.set_item(column, PyArray1::from_vec(py, values))?;
        }
        Ok(d)
    }

    /// The scene now as an (H, W, 4) uint8 RGBA image from the renderer (`camera`: "top",
    /// "orbit" or "wheel").
    #[pyo3(signature = (width = 1280, height = 720, camera = "top"))]
    fn render<'py>(
        &self,
        py: Python<'py>,
        width: u32,
        height: u32,
        camera: &str,
    ) -> PyResult<Bound<'py, PyAny>> {
        let mut g = self.lock()?;
        let snap = g.sim.view();
        render_array(py, &mut g.renderer, &snap, width, height, camera)
    }

    /// Drives robot `name` with `controller` from the next control tick: an `omnibot.PD`, or a
    /// callable `fn(t_s, pose, twist, ref_pose, ref_vel, ref_acc) -> 3 volts` (numpy arrays of
    /// 3 in, any 3 numbers out), scaled into the robot's voltage limit. An exception in it stops
    /// the run and is raised from `step`/`run` with its traceback; that tick's rows are dropped.
    fn set_controller(&self, name: &str, controller: &Bound<'_, PyAny>) -> PyResult<()> {
        let mut g = self.lock()?;
        g.check_running()?;
        let i = g.index(name)?;
        let limit = g.voltage_limit_v(i);
        let boxed: Box<dyn omnibot::control::Controller> = if let Ok(pd) = controller.cast::<PyPd>()
        {
            Box::new(pd.get().build(limit))
        } else if controller.is_callable() {
            g.python_controllers = true;
            Box::new(PyController {
                f: controller.clone().unbind(),
                robot: name.to_string(),
                voltage_limit_v: limit,
                error: g.errors.clone(),
            })
        } else {
            return Err(PyTypeError::new_err(
                "controller must be an omnibot.PD or a callable fn(t_s, pose, twist, ref_pose, ref_vel, ref_acc) -> 3 volts",
            ));
        };
        g.held.remove(name);
        g.sim.set_controller(name, boxed).map_err(sim_error)
    }

    /// Holds wheel voltages `u` (3 numbers, V) on robot `name` from the next control tick,
    /// scaled into its limit (open-loop driving); replaces its controller.
    fn set_voltages(&self, name: &str, u: Vec<f64>) -> PyResult<()> {
        let mut g = self.lock()?;
        g.check_running()?;
        let i = g.index(name)?;
        let u: [f64; 3] = match u[..] {
            [a, b, c] if u.iter().all(|v| v.is_finite()) => [a, b, c],
            _ => {
                return Err(PyValueError::new_err(format!(
                    "voltages must be 3 finite numbers, got {u:?}"
                )));
            }
        };
        if let Some(h) = g.held.get(name) {
            h.set(u);
            return Ok(());
        }
        let h = HeldVoltages::default();
        h.set(u);
        let limit = g.voltage_limit_v(i);
        g.sim
            .set_controller(name, Box::new(Held::new(h.clone(), limit)))
            .map_err(sim_error)?;
        g.held.insert(name.to_string(), h);
        Ok(())
    }

    /// Everything that decides the run from here, as bytes: `Sim.restore(data)` goes on from it
    /// bit for bit (telemetry kept so far is not in it). Refused for a robot driven by a Python
    /// controller, whose state the snapshot cannot hold.
    fn snapshot<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyBytes>> {
        let g = self.lock()?;
        g.check_running()?;
        let snap = g
            .sim
            .snapshot()
            .map_err(|e| SimError::new_err(e.to_string()))?;
        Ok(PyBytes::new(py, snap.as_bytes()))
    }

    /// The run a snapshot's bytes hold, going on from its tick. Bytes of another omnibot
    /// version, truncated or changed ones are refused (`SimError`, with the reason).
    #[staticmethod]
    #[pyo3(signature = (data, record = true))]
    fn restore(data: &[u8], record: bool) -> PyResult<Self> {
        let snap =
            SimSnapshot::from_bytes(data.to_vec()).map_err(|e| SimError::new_err(e.to_string()))?;
        let sim = Sim::from_snapshot(&snap).map_err(|e| SimError::new_err(e.to_string()))?;
        Ok(Self::of(sim, record))
    }

    /// Pickling: a Sim travels as its snapshot (to a worker process), the same run on arrival.
    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<Reduced<'py>> {
        let py = slf.py();
        let rebuild = slf.get_type().getattr("restore")?;
        let this = slf.borrow();
        let record = this.lock()?.record;
        Ok((rebuild, (this.snapshot(py)?, record)))
    }

    fn __repr__(&self) -> String {
        match self.inner.try_lock() {
            Ok(g) => format!(
                "Sim(robots={:?}, t_s={}, duration_s={})",
                g.sim.robot_names(),
                g.sim.time_s(),
                g.sim.duration_s()
            ),
            Err(_) => "Sim(<busy>)".to_string(),
        }
    }
}
