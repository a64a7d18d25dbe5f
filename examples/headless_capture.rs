//! Render a PNG from library code, with no window and no GPU needed (a software adapter will do):
//! the paper's stabilization fan (Fig. 3) seen from above, written to `stabilize.png` (or the path
//! given as the first argument).
//!
//! `cargo run --release --example headless_capture -- shot.png`

use omnibot::render::{AdapterChoice, CameraView, RenderOptions, Renderer, write_png};
use omnibot::scene::Scene;
use omnibot::sim::{PlantChoice, Sim};

fn main() -> anyhow::Result<()> {
    let out = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "stabilize.png".into());
    let scene = Scene::parse(
        include_str!("../assets/scenes/paper-stabilize.ron"),
        "paper-stabilize.ron",
    )?;
    let mut sim = Sim::new(&scene, PlantChoice::Scene, None)?;
    sim.run(&mut |_| {})?;
    let mut renderer = Renderer::new(&AdapterChoice::Auto)?;
    let image = renderer.render(
        &sim.view(),
        &RenderOptions {
            width: 1280,
            height: 720,
            camera: CameraView::Top,
        },
    )?;
    write_png(&image, std::path::Path::new(&out))?;
    println!("wrote {out} with {}", renderer.adapter());
    Ok(())
}
