//! `omnibot drive`: the interactive sandbox window.

use crate::pictures::{self, render_failure};
use crate::{Failure, PlantArg, bad_input, failed, plant_choice, sim_failure};
use omnibot::scene::Scene;
use std::path::{Path, PathBuf};

pub fn drive(
    scene: Option<&Path>,
    plant: Option<PlantArg>,
    adapter: Option<&str>,
    size: (u32, u32),
    top: bool,
    state_file: Option<PathBuf>,
    screenshot_dir: PathBuf,
) -> Result<(), Failure> {
    use omnibot::app::{AppError, DriveOptions, HELP};
    let scene_path = scene;
    let scene = match scene {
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
        adapter: pictures::adapter_choice(adapter),
        size,
        top,
        state_file,
        screenshot_dir,
    })
    .map_err(|e| match e {
        AppError::Window(_) | AppError::Scene(_) => bad_input(e),
        AppError::Render(r) => render_failure(r),
        AppError::Sim(s) => sim_failure(s),
        AppError::Write { .. } => failed(e),
    })
}
