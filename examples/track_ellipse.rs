//! The paper's ellipse (§4.4) on every plant side by side: the analytic model (4), and rigid-body
//! physics in Rapier with ball (`contact`) and roller wheels, with the same controller and scene.
//!
//! `cargo run --release --example track_ellipse`

use omnibot::scene::Scene;
use omnibot::sim::{PlantChoice, Sim};

fn main() -> anyhow::Result<()> {
    let scene = Scene::parse(
        include_str!("../assets/scenes/paper-ellipse.ron"),
        "paper-ellipse.ron",
    )?;
    let rollers = scene.on_roller_wheels();
    println!("plant            last-half rms  final error  max |U|  over limit  chassis height");
    for (label, scene, plant) in [
        ("analytic", &scene, PlantChoice::Analytic),
        ("rapier/contact", &scene, PlantChoice::Rapier),
        ("rapier/rollers", &rollers, PlantChoice::Scene),
    ] {
        let start = std::time::Instant::now();
        let mut sim = Sim::new(scene, plant, None)?;
        sim.run(&mut |_| {})?;
        let s = sim.summary(start.elapsed().as_secs_f64());
        let f = &s.robots[0].figures;
        println!(
            "{label:<16} {:>10.3} mm {:>9.3} mm {:>6.2} V {:>9.1} %  {}   ({:.2} s wall)",
            f.rms_position_error_last_half_m * 1e3,
            f.final_position_error_m * 1e3,
            f.max_abs_voltage_v,
            f.saturated_fraction * 100.0,
            f.mean_chassis_height_m
                .map_or("—".into(), |z| format!("{:.3} mm", z * 1e3)),
            s.wall_time_s
        );
    }
    Ok(())
}
