//! `omnibot drive`: the interactive sandbox window.

use crate::pictures::{self, render_failure};
use crate::{Failure, PlantArg, bad_input, failed, plant_choice, sim_failure};
use omnibot::scene::Scene;
use std::path::{Path, PathBuf};

/// What `omnibot drive` was asked for on the command line.
pub struct DriveArgs {
    pub scene: Option<PathBuf>,
    pub plant: Option<PlantArg>,
    pub adapter: Option<String>,
    pub size: (u32, u32),
    pub top: bool,
    pub state_file: Option<PathBuf>,
    pub screenshot_dir: PathBuf,
    pub quit_after_s: Option<f64>,
}

pub fn drive(args: DriveArgs) -> Result<(), Failure> {
    use omnibot::app::{AppError, DriveOptions, HELP};
    let DriveArgs {
        scene,
        plant,
        adapter,
        size,
        top,
        state_file,
        screenshot_dir,
        quit_after_s,
    } = args;
    if let Some(s) = quit_after_s
        && !(s.is_finite() && s > 0.0)
    {
        return Err(bad_input(anyhow::anyhow!(
            "--quit-after: must be a positive number of seconds, not {s}"
        )));
    }
    let scene_path = scene.as_deref();
    let scene = match scene_path {
        Some(p) => Some(Scene::load(p).map_err(bad_input)?),
        None => None,
    };
    if let Some(p) = &state_file {
        pictures::check_writable(p)?;
    }
    eprintln!("{HELP}");
    omnibot::app::drive(DriveOptions {
        scene,
        scene_path: scene_path.map(Path::to_path_buf),
        plant: plant_choice(plant),
        adapter: pictures::adapter_choice(adapter.as_deref()),
        size,
        top,
        state_file,
        screenshot_dir,
        quit_after_s,
    })
    .map_err(|e| match e {
        AppError::Window(_) | AppError::Scene(_) => bad_input(e),
        AppError::Render(r) => render_failure(r),
        AppError::Sim(s) => sim_failure(s),
        AppError::Write { .. } => failed(e),
    })
}
