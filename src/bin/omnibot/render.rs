//! `omnibot render`: simulate a scene to a time and draw that instant into a PNG.

use crate::pictures::{self, CameraArg, render_failure};
use crate::{Failure, PlantArg, bad_input, new_sim, sim_failure};
use omnibot::render::{RenderOptions, write_png};
use omnibot::scene::Scene;
use std::path::Path;

#[allow(clippy::too_many_arguments)]
pub fn render(
    path: &Path,
    out: &Path,
    at: Option<f64>,
    size: (u32, u32),
    camera: CameraArg,
    plant: Option<PlantArg>,
    adapter: Option<&str>,
    allow_long: bool,
) -> Result<(), Failure> {
    let scene = Scene::load(path).map_err(bad_input)?;
    let mut sim = new_sim(&scene, plant, None, allow_long)?;
    let end_s = sim.duration_s();
    let at_s = at.unwrap_or(end_s);
    if at_s > end_s + 0.5 * scene.dt_s {
        return Err(bad_input(anyhow::anyhow!(
            "--at {at_s} s is past the end of {} ({end_s} s)",
            path.display()
        )));
    }
    let opts = RenderOptions {
        width: size.0,
        height: size.1,
        camera: camera.into(),
    };
    let mut renderer = pictures::renderer(adapter, &opts)?;
    pictures::check_writable(out)?;
    while !sim.is_done() && sim.time_s() + 0.5 * scene.dt_s < at_s {
        sim.advance(&mut |_| {}).map_err(sim_failure)?;
    }
    let snap = sim.view();
    let img = renderer.render(&snap, &opts).map_err(render_failure)?;
    write_png(&img, out).map_err(render_failure)?;
    outln!(
        "wrote {} ({}x{}, t = {:.3} s)",
        out.display(),
        size.0,
        size.1,
        snap.t_s
    );
    Ok(())
}
