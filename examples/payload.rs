//! A 20 kg payload lands on the robot at t = 10 s while it tracks the paper's ellipse: watch the
//! adaptive estimates m̂, Ĵ, k̂ move (printed every 5 s) and compare the error with fixed gains.
//!
//! `cargo run --release --example payload`

use omnibot::scene::Scene;
use omnibot::sim::{PlantChoice, Sim};

fn main() -> anyhow::Result<()> {
    let scene = Scene::parse(
        include_str!("../assets/scenes/payload-change.ron"),
        "payload-change.ron",
    )?;
    let mut sim = Sim::new(&scene, PlantChoice::Analytic, None)?;
    println!("   t s   true m kg   m̂ kg    Ĵ kg·m²   k̂ N    error mm (adaptive)");
    let mut next_print = 0.0;
    sim.run(&mut |row| {
        if row.robot == 0 && row.t_s + 1e-9 >= next_print {
            if let Some(e) = row.estimates {
                println!(
                    "{:>6.1} {:>10.1} {:>8.3} {:>9.4} {:>7.3} {:>10.3}",
                    row.t_s,
                    row.mass_kg,
                    e.m_hat_kg,
                    e.j_hat_kg_m2,
                    e.k_hat_n,
                    row.error.x.hypot(row.error.y) * 1e3
                );
            }
            next_print += 5.0;
        }
    })?;
    for r in sim.summary(0.0).robots {
        println!(
            "{:<9} rms error after the payload: {:.3} mm",
            r.name,
            r.figures
                .rms_position_error_after_event_m
                .unwrap_or(f64::NAN)
                * 1e3
        );
    }
    Ok(())
}
