//! `omnibot drive`: the interactive sandbox window.

use crate::pictures::{self, render_failure};
use crate::{Failure, bad_input, failed, plant_choice, sim_failure};
use omnibot::scene::Scene;
use std::path::Path;

pub fn drive(args: crate::args::Drive) -> Result<(), Failure> {
    use omnibot::app::{DriveOptions, HELP};
    let crate::args::Drive {
        scene,
        plant,
        adapter,
        size,
        top,
        state_file,
        screenshot_dir,
        quit_after: quit_after_s,
        record,
        telemetry,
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
    for p in [&state_file, &record, &telemetry].into_iter().flatten() {
        pictures::check_writable(p)?;
    }
    eprintln!("{HELP}");
    window(DriveOptions {
        scene,
        scene_path: scene_path.map(Path::to_path_buf),
        plant: plant_choice(plant),
        adapter: pictures::adapter_choice(adapter.as_deref()),
        size,
        top,
        state_file,
        screenshot_dir,
        quit_after_s,
        record,
        telemetry,
        playback: None,
    })
}

/// Opens the window; its failures as the command's.
pub fn window(opts: omnibot::app::DriveOptions) -> Result<(), Failure> {
    use omnibot::app::AppError;
    omnibot::app::drive(opts).map_err(|e| match e {
        AppError::Window(_) | AppError::Scene(_) | AppError::Recording(_) => bad_input(e),
        AppError::Render(r) => render_failure(r),
        AppError::Sim(s) => sim_failure(s),
        AppError::Write { .. } | AppError::Branch(_) | AppError::Web(_) => failed(e),
    })
}
