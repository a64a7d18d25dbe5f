//! `omnibot agree`: a scene's robots open loop on model (4) and on both Rapier wheel models.

use crate::{Failure, bad_input, failed, sim_failure};
use omnibot::scene::Scene;
use std::path::Path;

pub fn agree(path: &Path, duration_s: Option<f64>, json: bool) -> Result<(), Failure> {
    let scene = Scene::load(path).map_err(bad_input)?;
    let agreement = omnibot::agree::agree(&scene, duration_s).map_err(sim_failure)?;
    if json {
        outln!("{}", serde_json::to_string(&agreement).map_err(failed)?);
        return Ok(());
    }
    outln!("{}", agreement.table().trim_end());
    for (name, script) in scene.robot_names().iter().zip(&agreement.scripts) {
        outln!("{name}: {script} voltage script");
    }
    Ok(())
}
