//! Heavy payloads on Rapier robots: held still or moving, with up to 60 kg on board in 10 kg
//! boxes, the controller stays quiet — no chatter between the voltage limits, no jitter — on both
//! wheel models (issue 13, item 1: the boxes were bodies held by joints, which one solver
//! iteration holds loosely; three of them set the robot rocking).

use omnibot::scene::Scene;
use omnibot::sim::{PlantChoice, Sim};

fn scene(wheels: &str, payload_kg: u32, moving: bool) -> Scene {
    let events: Vec<String> = (0..payload_kg / 10)
        .map(|i| {
            format!(
                "(at_s: {}, action: AddPayload(mass_kg: 10.0, inertia_kg_m2: 0.4))",
                1.0 + 0.5 * f64::from(i)
            )
        })
        .collect();
    let motion = if moving {
        "start: (x: 0.2, y: 0.0, theta: 1.5707963267948966), reference: Ellipse(center_m: (0.0, 0.0), \
         radii_m: (0.2, 0.3), omega_rad_s: 0.3, heading: Fixed(1.5707963267948966)),"
    } else {
        ""
    };
    let dt = if wheels == "Rollers" { 0.0005 } else { 0.001 };
    let text = format!(
        r#"Scene(name: "chatter", plant: Rapier(wheels: {wheels}), dt_s: {dt}, duration_s: 10.0,
            robots: [(name: "robot", {motion} controller: Adaptive(k_hat0: 15.0))],
            events: [{}])"#,
        events.join(", ")
    );
    Scene::parse(&text, "chatter.ron").unwrap()
}

struct Quiet {
    saturated: f64,
    /// Largest distance from the mean position (idle) or largest error (moving), m.
    spread_m: f64,
}

/// Over the last 5 s (every payload is on from 4 s).
fn measure(scene: &Scene, moving: bool) -> Quiet {
    let mut sim = Sim::new(scene, PlantChoice::Scene, None).unwrap();
    let mut rows = Vec::new();
    sim.run(&mut |r| {
        if r.t_s >= 5.0 {
            rows.push((r.state.pose, r.error, r.output.over_limit));
        }
    })
    .unwrap();
    let n = rows.len() as f64;
    let saturated = rows.iter().filter(|r| r.2).count() as f64 / n;
    let spread_m = if moving {
        rows.iter().map(|r| r.1.xy().norm()).fold(0.0, f64::max)
    } else {
        let mean = rows
            .iter()
            .map(|r| r.0.xy())
            .sum::<nalgebra::Vector2<f64>>()
            / n;
        rows.iter()
            .map(|r| (r.0.xy() - mean).norm())
            .fold(0.0, f64::max)
    };
    Quiet {
        saturated,
        spread_m,
    }
}

#[test]
fn heavy_payloads_leave_an_idle_robot_quiet_on_both_wheel_models() {
    for wheels in ["Contact", "Rollers"] {
        for kg in [30, 60] {
            let q = measure(&scene(wheels, kg, false), false);
            assert!(
                q.saturated < 0.05 && q.spread_m < 1e-3,
                "{wheels} + {kg} kg idle: {:.1} % saturated, jitter {:.3} mm",
                100.0 * q.saturated,
                1e3 * q.spread_m
            );
        }
    }
}

#[test]
fn heavy_payloads_leave_a_moving_robot_tracking_quietly_on_both_wheel_models() {
    for wheels in ["Contact", "Rollers"] {
        let q = measure(&scene(wheels, 60, true), true);
        assert!(
            q.saturated < 0.05 && q.spread_m < 5e-3,
            "{wheels} + 60 kg on the ellipse: {:.1} % saturated, error up to {:.2} mm",
            100.0 * q.saturated,
            1e3 * q.spread_m
        );
    }
}
