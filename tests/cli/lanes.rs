//! Fleets on the analytic plant run in lanes on every core (`sim::lanes`): the telemetry and the
//! figures are the same bit for bit as one thread's, through events, sensors and seeded realism,
//! and a robot that diverges stops the run where one thread stops it, with the same error.

use crate::common::{run_on_threads, temp_dir};
use omnibot::scene::Scene;
use omnibot::sim::{PlantChoice, Row, Sim};

const REALISM: &str = "encoder_noise_counts: 0.5, pose_noise_m: 0.001, sensor_latency_steps: 3, \
    actuation_latency_ticks: 2, pwm_steps: 255, friction_scale: (0.7, 1.3)";

/// `n` robots 3 m apart on the ellipse, every third on encoders with seeded realism, the fifth
/// (if asked) with gains that blow up; events for single robots and for all of them.
fn fleet(n: usize, duration_s: f64, diverging: bool) -> String {
    let robots: String = (0..n)
        .map(|i| {
            let x = 3.0 * i as f64;
            let sensor = if i % 3 == 1 {
                format!("sensor: Encoders(), realism: ({REALISM}),")
            } else {
                String::new()
            };
            let controller = if diverging && i == 4 {
                "Adaptive(k_p: (1e300, 1e300, 1e300), k: (1e300, 1e300, 1e300))"
            } else if i % 2 == 0 {
                "Adaptive()"
            } else {
                "Adaptive(tau_k: None)"
            };
            format!(
                r#"(name: "r{i}", start: (x: {x}, y: 0.0, theta: 0.0), controller: {controller}, {sensor}
                   reference: Ellipse(center_m: ({x}, 0.0), radii_m: (0.2, 0.3), omega_rad_s: 0.3,
                   phase_rad: 0.0, heading: Fixed(1.5707963267948966))),"#
            )
        })
        .collect();
    format!(
        r#"Scene(
    plant: Analytic(friction: Coulomb(wheel_n: 5.0, transverse_n: 5.0, smoothing_mps: 0.005)),
    dt_s: 0.001,
    duration_s: {duration_s},
    record_rate_hz: 100.0,
    seed: 7,
    robots: [{robots}],
    events: [
        (at_s: 1.0005, robot: "r3", action: AddPayload(mass_kg: 10.0, inertia_kg_m2: 0.3)),
        (at_s: 1.5, robot: "r0", action: Push(impulse_n_s: (0.0, 5.0))),
        (at_s: 2.25, action: SetFriction(Constant(3.0))),
        (at_s: 3.0, robot: "r{last}", action: NewGoal(pose: (x: {gx}, y: 0.5, theta: 1.0))),
    ],
)"#,
        last = n - 1,
        gx = 3.0 * (n - 1) as f64 + 0.5,
    )
}

/// Every number of every row, as bits, in the order the rows came.
fn bits(rows: &[Row]) -> Vec<u64> {
    rows.iter()
        .flat_map(|r| {
            let mut v = vec![r.t_s.to_bits(), r.robot as u64];
            v.extend(
                r.state
                    .pose
                    .iter()
                    .chain(r.state.twist.iter())
                    .map(|x| x.to_bits()),
            );
            v.extend(r.measured.pose.iter().map(|x| x.to_bits()));
            v.extend(r.output.applied_v.iter().map(|x| x.to_bits()));
            v.extend(r.error.iter().map(|x| x.to_bits()));
            v.push(r.mass_kg.to_bits());
            v
        })
        .collect()
}

#[test]
fn a_fleet_in_lanes_gives_the_rows_and_figures_of_one_tick_at_a_time() {
    let scene = Scene::parse(&fleet(9, 5.0, false), "fleet.ron").unwrap();
    let mut lanes = Sim::new(&scene, PlantChoice::Scene, None).unwrap();
    let mut a = Vec::new();
    lanes.run(&mut |r| a.push(*r)).unwrap();
    let mut single = Sim::new(&scene, PlantChoice::Scene, None).unwrap();
    let mut b = Vec::new();
    while !single.is_done() {
        single.advance(&mut |r| b.push(*r)).unwrap();
    }
    assert_eq!(
        a.len(),
        9 * 501,
        "a row per robot every 10 ms and the final one"
    );
    assert!(
        bits(&a) == bits(&b),
        "rows differ between lanes and one tick at a time"
    );
    let (sa, sb) = (lanes.summary(0.0), single.summary(0.0));
    assert_eq!(
        serde_json::to_string(&sa).unwrap(),
        serde_json::to_string(&sb).unwrap()
    );
    assert_eq!(lanes.progress(), single.progress());
    let (pa, pb) = (lanes.view(), single.view());
    assert_eq!(pa.robots[8].trail, pb.robots[8].trail);
    // The events took effect: the payload, the new goal.
    assert_eq!(sa.robots[3].mass_kg, 45.0);
    assert_eq!(pa.robots[8].goal, Some([24.5, 0.5, 1.0]));
}

#[test]
fn a_fleet_run_by_the_cli_writes_the_same_files_on_one_thread_and_two() {
    let dir = temp_dir("lanes");
    let scene = dir.join("fleet.ron");
    std::fs::write(&scene, fleet(8, 4.0, false)).unwrap();
    let run = |threads: usize| {
        let (telemetry, summary) =
            run_on_threads(&scene, &dir.join(format!("out-{threads}")), threads);
        let mut summary: serde_json::Value = serde_json::from_str(&summary).unwrap();
        // The one figure that is the machine's, not the run's.
        summary["wall_time_s"] = serde_json::Value::Null;
        (telemetry, summary)
    };
    let (one, two) = (run(1), run(2));
    assert!(
        one.0.lines().count() > 8 * 400,
        "{} rows",
        one.0.lines().count()
    );
    assert!(
        one.0 == two.0,
        "telemetry differs between one thread and two"
    );
    assert!(one.1 == two.1, "summary differs between one thread and two");
}

#[test]
fn a_robot_that_diverges_in_a_lane_stops_the_run_where_one_thread_does() {
    let scene = Scene::parse(&fleet(8, 4.0, true), "fleet.ron").unwrap();
    let mut lanes = Sim::new(&scene, PlantChoice::Scene, None).unwrap();
    let mut a = Vec::new();
    let ea = lanes.run(&mut |r| a.push(*r)).unwrap_err().to_string();
    let mut single = Sim::new(&scene, PlantChoice::Scene, None).unwrap();
    let mut b = Vec::new();
    let eb = loop {
        if let Err(e) = single.advance(&mut |r| b.push(*r)) {
            break e.to_string();
        }
    };
    assert!(ea.contains("robot \"r4\": the plant diverged"), "{ea}");
    assert_eq!(ea, eb);
    assert!(bits(&a) == bits(&b), "rows before the failure differ");
    assert_eq!(lanes.progress(), single.progress());
}
