//! The learning environments' Rust halves: one episode at a time (`KiwiEnv`) and N stepped
//! together on every core with the interpreter released (`VecEnv`). The Gymnasium classes in
//! `omnibot/env.py` wrap these.

use crate::errors::env_error;
use crate::sim::{plant_choice, render_array};
use numpy::{PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray2, PyUntypedArrayMethods};
use omnibot::env::{DEFAULT_SCENE, EnvConfig, KiwiEnv, OBS_DIM, Task, VecEnv, VecStep};
use omnibot::render::Renderer;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use std::sync::Mutex;

/// Two numpy vectors, as `pose` returns them.
type ArrayPair<'py> = (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>);

/// What episodes are drawn from and how they are scored, checked once (`omnibot.env` builds it).
#[pyclass(name = "_EnvConfig", module = "omnibot", frozen)]
pub struct PyEnvConfig {
    config: EnvConfig,
}

#[pymethods]
impl PyEnvConfig {
    #[new]
    #[pyo3(signature = (scene = None, plant = None, task = "goal", start_range_m = 0.5,
        heading_range_rad = std::f64::consts::PI, goal_range_m = 1.0, arena_half_m = 3.0,
        voltage_weight = 0.01))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        scene: Option<&Bound<'_, PyAny>>,
        plant: Option<&str>,
        task: &str,
        start_range_m: f64,
        heading_range_rad: f64,
        goal_range_m: f64,
        arena_half_m: f64,
        voltage_weight: f64,
    ) -> PyResult<Self> {
        let scene = crate::scene::scene_arg(scene, Some(DEFAULT_SCENE))?;
        let task = match task {
            "goal" => Task::Goal,
            "track" => Task::Track,
            other => {
                return Err(PyValueError::new_err(format!(
                    "task must be \"goal\" (a random goal pose each episode) or \"track\" (the scene's reference), not {other:?}"
                )));
            }
        };
        let mut config = EnvConfig::new(scene, plant_choice(plant)?, task);
        config.start_range_m = start_range_m;
        config.heading_range_rad = heading_range_rad;
        config.goal_range_m = goal_range_m;
        config.arena_half_m = arena_half_m;
        config.voltage_weight = voltage_weight;
        Ok(Self { config })
    }
}

fn lock<T>(m: &Mutex<T>) -> PyResult<std::sync::MutexGuard<'_, T>> {
    m.try_lock()
        .map_err(|_| PyRuntimeError::new_err("this environment is busy in another thread"))
}

struct Single {
    env: KiwiEnv,
    renderer: Option<Renderer>,
}

/// One episode at a time: `reset(seed)`, `step(action)`.
#[pyclass(name = "_KiwiEnv", module = "omnibot")]
pub struct PyKiwiEnv {
    inner: Mutex<Single>,
}

#[pymethods]
impl PyKiwiEnv {
    #[new]
    fn new(config: &Bound<'_, PyEnvConfig>) -> PyResult<Self> {
        let c = config.get().config.clone();
        let env = KiwiEnv::new(std::sync::Arc::new(c)).map_err(env_error)?;
        Ok(Self {
            inner: Mutex::new(Single {
                env,
                renderer: None,
            }),
        })
    }

    #[getter]
    fn voltage_limit_v(&self) -> PyResult<f64> {
        Ok(lock(&self.inner)?.env.voltage_limit_v())
    }

    /// (ticks so far, ticks of a whole episode).
    #[getter]
    fn ticks(&self) -> PyResult<(u64, u64)> {
        Ok(lock(&self.inner)?.env.ticks())
    }

    #[getter]
    fn t_s(&self) -> PyResult<f64> {
        Ok(lock(&self.inner)?.env.sim().time_s())
    }

    #[pyo3(signature = (seed = None))]
    fn reset<'py>(
        &self,
        py: Python<'py>,
        seed: Option<u64>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let mut g = lock(&self.inner)?;
        let obs = g.env.reset(seed).map_err(env_error)?;
        Ok(PyArray1::from_slice(py, &obs))
    }

    /// (obs, reward, terminated, truncated).
    fn step<'py>(
        &self,
        py: Python<'py>,
        a0: f64,
        a1: f64,
        a2: f64,
    ) -> PyResult<(Bound<'py, PyArray1<f64>>, f64, bool, bool)> {
        let mut g = lock(&self.inner)?;
        let s = g.env.step([a0, a1, a2]);
        Ok((
            PyArray1::from_slice(py, &s.obs),
            s.reward,
            s.terminated,
            s.truncated,
        ))
    }

    /// Steps `n` ticks with a fixed action in Rust alone (resetting at each episode's end) and
    /// returns the wall time (s): the physics' share of a step, for overhead benchmarks.
    fn _time_rust_steps(&self, py: Python<'_>, n: u64, a0: f64, a1: f64, a2: f64) -> PyResult<f64> {
        let mut g = lock(&self.inner)?;
        let m = &mut *g;
        py.detach(|| {
            let start = std::time::Instant::now();
            for _ in 0..n {
                let s = m.env.step([a0, a1, a2]);
                if s.terminated || s.truncated {
                    m.env.reset(None)?;
                }
            }
            Ok(start.elapsed().as_secs_f64())
        })
        .map_err(env_error)
    }

    /// The robot's pose and goal now (for `info`): pose (3), reference pose (3).
    fn pose<'py>(&self, py: Python<'py>) -> PyResult<ArrayPair<'py>> {
        let g = lock(&self.inner)?;
        let v = g
            .env
            .sim()
            .robot_view(0)
            .ok_or_else(|| PyRuntimeError::new_err("the environment has no robot"))?;
        let (p, r) = (v.state.pose, v.reference.z);
        Ok((
            PyArray1::from_slice(py, &[p.x, p.y, p.z]),
            PyArray1::from_slice(py, &[r.x, r.y, r.z]),
        ))
    }

    #[pyo3(signature = (width = 640, height = 480, camera = "top"))]
    fn render<'py>(
        &self,
        py: Python<'py>,
        width: u32,
        height: u32,
        camera: &str,
    ) -> PyResult<Bound<'py, PyAny>> {
        let mut g = lock(&self.inner)?;
        let snap = g.env.sim().view();
        render_array(py, &mut g.renderer, &snap, width, height, camera)
    }
}

struct Many {
    env: VecEnv,
    out: VecStep,
    actions: Vec<f64>,
    renderer: Option<Renderer>,
}

/// N environments stepped together in Rust on every core.
#[pyclass(name = "_VecEnv", module = "omnibot")]
pub struct PyVecEnv {
    inner: Mutex<Many>,
}

#[pymethods]
impl PyVecEnv {
    #[new]
    fn new(num_envs: usize, config: &Bound<'_, PyEnvConfig>) -> PyResult<Self> {
        let c = config.get().config.clone();
        let env = VecEnv::new(c, num_envs).map_err(env_error)?;
        Ok(Self {
            inner: Mutex::new(Many {
                env,
                out: VecStep::default(),
                actions: Vec::new(),
                renderer: None,
            }),
        })
    }

    #[getter]
    fn num_envs(&self) -> PyResult<usize> {
        Ok(lock(&self.inner)?.env.len())
    }

    #[getter]
    fn voltage_limit_v(&self) -> PyResult<f64> {
        let g = lock(&self.inner)?;
        Ok(g.env.envs().first().map_or(0.0, |e| e.voltage_limit_v()))
    }

    /// With one seed, environment i is seeded `seed + i`; with a list, one seed each.
    #[pyo3(signature = (seed = None, seeds = None))]
    fn reset<'py>(
        &self,
        py: Python<'py>,
        seed: Option<u64>,
        seeds: Option<Vec<u64>>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let mut g = lock(&self.inner)?;
        let n = g.env.len();
        let mut obs = vec![0.0; n * OBS_DIM];
        let m = &mut *g;
        py.detach(|| match seeds {
            Some(list) => {
                let each: Vec<Option<u64>> = list.into_iter().map(Some).collect();
                m.env.reset_each(&each, &mut obs)
            }
            None => m.env.reset(seed, &mut obs),
        })
        .map_err(env_error)?;
        PyArray1::from_vec(py, obs).reshape([n, OBS_DIM])
    }

    /// (obs (N, 12), rewards (N,), terminated (N,), truncated (N,)) for actions (N, 3).
    #[allow(clippy::type_complexity)]
    fn step<'py>(
        &self,
        py: Python<'py>,
        actions: PyReadonlyArray2<'py, f64>,
    ) -> PyResult<(
        Bound<'py, PyArray2<f64>>,
        Bound<'py, PyArray1<f64>>,
        Bound<'py, PyArray1<bool>>,
        Bound<'py, PyArray1<bool>>,
    )> {
        let mut g = lock(&self.inner)?;
        let n = g.env.len();
        if actions.shape() != [n, 3] {
            return Err(PyValueError::new_err(format!(
                "actions must have shape ({n}, 3), got {:?}",
                actions.shape()
            )));
        }
        let m = &mut *g;
        m.actions.clear();
        match actions.as_slice() {
            Ok(s) => m.actions.extend_from_slice(s),
            Err(_) => m.actions.extend(actions.as_array().iter().copied()),
        }
        py.detach(|| m.env.step(&m.actions, &mut m.out))
            .map_err(env_error)?;
        Ok((
            PyArray1::from_slice(py, &m.out.obs).reshape([n, OBS_DIM])?,
            PyArray1::from_slice(py, &m.out.rewards),
            PyArray1::from_slice(py, &m.out.terminated),
            PyArray1::from_slice(py, &m.out.truncated),
        ))
    }

    /// Environment `index`'s scene now as an (H, W, 4) uint8 image.
    #[pyo3(signature = (index = 0, width = 640, height = 480, camera = "top"))]
    fn render<'py>(
        &self,
        py: Python<'py>,
        index: usize,
        width: u32,
        height: u32,
        camera: &str,
    ) -> PyResult<Bound<'py, PyAny>> {
        let mut g = lock(&self.inner)?;
        let env = g.env.envs().get(index).ok_or_else(|| {
            PyValueError::new_err(format!("no environment {index} of {}", g.env.len()))
        })?;
        let snap = env.sim().view();
        render_array(py, &mut g.renderer, &snap, width, height, camera)
    }
}
