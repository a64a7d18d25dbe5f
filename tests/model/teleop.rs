//! Driving by hand (the sandbox's keys, `Sim::steer`) asks only what the robot can do: whatever
//! the keys, heading, payload and plant, the motors keep headroom and the robot stays on its
//! reference, instead of saturating while the reference runs away (issue 12, item 7).

use nalgebra::Vector3;
use omnibot::scene::Scene;
use omnibot::sim::{PlantChoice, Sim};

fn scene(plant: &str, payload_kg: f64) -> Scene {
    let text = format!(
        r#"Scene(
    name: "teleop",
    plant: {plant},
    dt_s: 0.001,
    duration_s: 12.0,
    robots: [(
        name: "robot",
        start: (x: 0.0, y: 0.0, theta: 0.4),
        controller: Adaptive(k_hat0: 15.0),
        reference: Pose(x: 0.0, y: 0.0, theta: 0.4),
    )],
    events: [(at_s: 0.0, action: AddPayload(mass_kg: {payload_kg}, inertia_kg_m2: 0.4))],
)"#
    );
    Scene::parse(&text, "teleop.ron").unwrap()
}

struct Outcome {
    saturated: f64,
    max_error_m: f64,
    travelled_m: f64,
    turned_rad: f64,
}

/// Holds the keys' robot-frame velocity `ask` (as the sandbox does, re-planned every 10 ms) for
/// 10 s, then lets go for 2 s.
fn drive(scene: &Scene, ask: [f64; 3]) -> Outcome {
    let mut sim = Sim::new(scene, PlantChoice::Scene, None).unwrap();
    let (mut sat, mut n, mut emax) = (0usize, 0usize, 0.0f64);
    let mut step = 0u64;
    while !sim.is_done() {
        if step.is_multiple_of(10) {
            let p = sim.snapshot_robot("robot").unwrap().pose;
            let v = if sim.time_s() < 10.0 { ask } else { [0.0; 3] };
            let (s, c) = p[2].sin_cos();
            let world = Vector3::new(c * v[0] - s * v[1], s * v[0] + c * v[1], v[2]);
            sim.steer("robot", world, Vector3::new(0.5, 0.5, 1.5), 0.3)
                .unwrap();
        }
        step += 1;
        sim.advance(&mut |row| {
            n += 1;
            sat += usize::from(row.output.over_limit);
            emax = emax.max(row.error.xy().norm());
        })
        .unwrap();
    }
    let end = sim.snapshot_robot("robot").unwrap().pose;
    Outcome {
        saturated: sat as f64 / n as f64,
        max_error_m: emax,
        travelled_m: (end[0].powi(2) + end[1].powi(2)).sqrt(),
        turned_rad: (end[2] - 0.4).abs(),
    }
}

const ANALYTIC: &str =
    "Analytic(friction: Coulomb(wheel_n: 5.0, transverse_n: 5.0, smoothing_mps: 0.005))";
const RAPIER: &str = "Rapier(wheels: Contact, friction: Coulomb(wheel_n: 5.0, transverse_n: 5.0, smoothing_mps: 0.005))";

#[test]
fn hand_driving_never_saturates_and_the_robot_stays_on_its_reference() {
    // W, W+Q, A+E, Q at the keys' speeds (0.3 m/s, 0.8 rad/s).
    let asks = [
        [0.0, 0.3, 0.0],
        [0.0, 0.3, 0.8],
        [-0.3, 0.0, -0.8],
        [0.0, 0.0, 0.8],
    ];
    for (plant, payload) in [
        (ANALYTIC, 0.0),
        (ANALYTIC, 40.0),
        (RAPIER, 0.0),
        (RAPIER, 40.0),
    ] {
        for ask in asks {
            let o = drive(&scene(plant, payload), ask);
            let what = format!("{plant} +{payload} kg, ask {ask:?}");
            assert!(
                o.saturated < 0.01,
                "{what}: {:.1} % of ticks saturated",
                100.0 * o.saturated
            );
            assert!(
                o.max_error_m < 0.02,
                "{what}: error reached {:.1} mm",
                1e3 * o.max_error_m
            );
            // Scaled down, not stopped: it still goes somewhere.
            let moved = if ask[2] == 0.0 {
                o.travelled_m > 0.5
            } else {
                o.turned_rad > 1.5
            };
            assert!(
                moved,
                "{what}: moved {:.2} m, turned {:.2} rad",
                o.travelled_m, o.turned_rad
            );
        }
    }
}

/// A goal clicked far away runs at what the motors can do and cruises: 2.4 m took ~30 s and
/// covered 0.28 m in its first 9 s (a rest-to-rest quintic at the scene's default limits). Now it
/// arrives within 1 cm in under 21 s, more than 0.8 m on after 9 s, without saturating for long,
/// on both plants and with a payload.
#[test]
fn a_far_goal_is_reached_at_the_robots_pace() {
    for (plant, payload) in [("Analytic()", 0.0), ("Rapier()", 0.0), ("Rapier()", 20.0)] {
        let s = scene(plant, payload);
        let mut sim = Sim::new(&s, PlantChoice::Scene, Some(30.0)).unwrap();
        // Let the payload land, then click 2.4 m away along a diagonal, heading kept.
        for _ in 0..500 {
            sim.advance(&mut |_| {}).unwrap();
        }
        let goal = Vector3::new(1.7, 1.7, 0.4);
        let limits = sim.reachable_limits("robot", &[goal]).unwrap();
        let start_s = sim.time_s();
        sim.schedule(
            Some("robot"),
            omnibot::scene::ActionSpec::NewGoal {
                pose: omnibot::scene::PoseSpec {
                    x: goal.x,
                    y: goal.y,
                    theta: goal.z,
                },
                limits,
            },
        )
        .unwrap();
        let (mut at_9, mut arrived, mut saturated, mut ticks) = (0.0, None, 0, 0);
        sim.run(&mut |row| {
            let d = (row.state.pose.xy() - goal.xy()).norm();
            let t = row.t_s - start_s;
            if (t - 9.0).abs() < 5e-4 {
                at_9 = (row.state.pose.xy() - Vector3::new(0.0, 0.0, 0.0).xy()).norm();
            }
            if d < 0.01 && arrived.is_none() {
                arrived = Some(t);
            }
            ticks += 1;
            saturated += usize::from(row.output.over_limit);
        })
        .unwrap();
        let what = format!("{plant} with {payload} kg: {limits:?}");
        eprintln!(
            "{what}: {at_9:.3} m after 9 s, arrived {arrived:?} s, saturated {saturated} of {ticks}"
        );
        assert!(at_9 > 0.8, "{what}: {at_9:.3} m after 9 s");
        let arrived = arrived.unwrap_or(f64::INFINITY);
        assert!(arrived < 21.0, "{what}: arrived after {arrived:.1} s");
        let share = saturated as f64 / ticks as f64;
        assert!(
            share < 0.02,
            "{what}: saturated {:.1} % of ticks",
            100.0 * share
        );
    }
}
