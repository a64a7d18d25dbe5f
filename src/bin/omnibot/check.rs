//! `omnibot check`: parse and validate a scene without running it.

use crate::{Failure, bad_input, new_sim};
use omnibot::scene::Scene;
use std::path::Path;

pub fn check(path: &Path, allow_long: bool) -> Result<(), Failure> {
    let scene = Scene::load(path).map_err(bad_input)?;
    // Building the run checks what only a built scene can show (references, controllers).
    new_sim(&scene, None, None, allow_long)?;
    outln!(
        "{}: ok — {} robot(s), {} event(s), {} s at dt = {} s, control at {} Hz",
        path.display(),
        scene.robots.len(),
        scene.events.len(),
        scene.duration_s,
        scene.dt_s,
        scene.control_rate_hz
    );
    Ok(())
}
