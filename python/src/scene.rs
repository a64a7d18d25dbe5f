//! `omnibot.Scene`: a validated scene, from a file or from text.

use crate::errors::scene_error;
use omnibot::scene::Scene;
use pyo3::prelude::*;
use std::path::PathBuf;

/// A scene: robots, plant, references and events, validated (see the README's scene format).
#[pyclass(name = "Scene", module = "omnibot", frozen)]
#[derive(Clone)]
pub struct PyScene {
    pub scene: Scene,
}

#[pymethods]
impl PyScene {
    /// Reads and validates the scene file at `path`; raises `SceneError` ("file:line:column: why").
    #[staticmethod]
    fn load(path: PathBuf) -> PyResult<Self> {
        Scene::load(&path)
            .map(|scene| Self { scene })
            .map_err(scene_error)
    }

    /// Parses and validates scene text (RON); raises `SceneError` ("line:column: why").
    #[staticmethod]
    #[pyo3(signature = (text, name = None))]
    fn from_str(text: &str, name: Option<String>) -> PyResult<Self> {
        let mut scene = Scene::parse(text, "").map_err(scene_error)?;
        if scene.name.is_none() {
            scene.name = name;
        }
        Ok(Self { scene })
    }

    /// The scene's name (its file name without `.ron` unless it names itself).
    #[getter]
    fn name(&self) -> String {
        self.scene.display_name().to_string()
    }

    #[getter]
    fn robot_names(&self) -> Vec<String> {
        self.scene.robot_names()
    }

    #[getter]
    fn duration_s(&self) -> f64 {
        self.scene.duration_s
    }

    #[getter]
    fn dt_s(&self) -> f64 {
        self.scene.dt_s
    }

    #[getter]
    fn control_rate_hz(&self) -> f64 {
        self.scene.control_rate_hz
    }

    /// The scene as JSON text (the tree sweeps edit).
    fn to_json(&self) -> PyResult<String> {
        serde_json::to_string(&self.scene)
            .map_err(|e| pyo3::exceptions::PyValueError::new_err(e.to_string()))
    }

    /// The scene from `to_json`'s text, checked as a parsed one is (what unpickling calls).
    #[staticmethod]
    fn _from_json(text: &str) -> PyResult<Self> {
        let scene: Scene = serde_json::from_str(text)
            .map_err(|e| pyo3::exceptions::PyValueError::new_err(format!("not a scene: {e}")))?;
        scene.check().map_err(scene_error)?;
        Ok(Self { scene })
    }

    /// Pickling: a scene travels as its JSON tree (to worker processes, Dask, Ray), the same
    /// scene on arrival.
    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<(Bound<'py, PyAny>, (String,))> {
        let rebuild = slf.get_type().getattr("_from_json")?;
        Ok((rebuild, (slf.get().to_json()?,)))
    }

    fn __repr__(&self) -> String {
        format!(
            "Scene(name={:?}, robots={:?}, duration_s={})",
            self.scene.display_name(),
            self.scene.robot_names(),
            self.scene.duration_s
        )
    }
}

/// A scene given as a `Scene`, a path (str or os.PathLike) or None (`default`).
pub fn scene_arg(obj: Option<&Bound<'_, PyAny>>, default: Option<&str>) -> PyResult<Scene> {
    match obj {
        Some(o) if !o.is_none() => {
            if let Ok(s) = o.cast::<PyScene>() {
                return Ok(s.get().scene.clone());
            }
            let path: PathBuf = o.extract().map_err(|_| {
                pyo3::exceptions::PyTypeError::new_err(
                    "scene must be an omnibot.Scene or a path to a scene file",
                )
            })?;
            Scene::load(&path).map_err(scene_error)
        }
        _ => match default {
            Some(text) => Scene::parse(text, "kiwi-env.ron").map_err(scene_error),
            None => Err(pyo3::exceptions::PyTypeError::new_err("a scene is needed")),
        },
    }
}
