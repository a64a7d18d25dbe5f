//! Drive one robot from the origin to a goal 1 m away with the shipped adaptive controller on the
//! analytic plant, and print the figures a user would look at first.
//!
//! `cargo run --release --example stabilize`

use omnibot::scene::Scene;
use omnibot::sim::{PlantChoice, Sim};

const SCENE: &str = r#"Scene(
    duration_s: 15.0,
    robots: [(
        name: "robot",
        controller: Adaptive(),
        // A smooth, speed- and acceleration-limited path to the goal (a raw step would ask for ~10⁴ V).
        reference: Goal(pose: (x: 0.7071, y: 0.7071, theta: 0.7854)),
    )],
)"#;

fn main() -> anyhow::Result<()> {
    let scene = Scene::parse(SCENE, "stabilize example")?;
    let mut sim = Sim::new(&scene, PlantChoice::Analytic, None)?;
    sim.run(&mut |_| {})?;
    let summary = sim.summary(0.0);
    let r = &summary.robots[0];
    let f = &r.figures;
    println!(
        "final position error  {:.3} mm",
        f.final_position_error_m * 1e3
    );
    println!(
        "final heading error   {:.4}°",
        f.final_heading_error_rad.to_degrees()
    );
    println!(
        "settling time (1 cm, 1°) {}",
        f.settling_time_s
            .map_or("never".into(), |t| format!("{t:.2} s"))
    );
    println!(
        "largest |U|           {:.2} V (requested {:.2} V)",
        f.max_abs_voltage_v, f.max_requested_voltage_v
    );
    println!(
        "sideways deviation    {:.2} mm",
        f.max_path_deviation_m.unwrap_or(0.0) * 1e3
    );
    println!(
        "estimates             m̂ = {:.2} kg, Ĵ = {:.2} kg·m², k̂ = {:.2} N",
        r.m_hat.unwrap_or(0.0),
        r.j_hat.unwrap_or(0.0),
        r.k_hat.unwrap_or(0.0)
    );
    Ok(())
}
