//! Timed events change the plant or the reference at their time, and open-loop scripts drive the plant.

use omnibot::scene::Scene;
use omnibot::sim::{PlantChoice, Sim};

fn run(text: &str) -> (omnibot::metrics::Summary, Vec<omnibot::sim::Row>) {
    let scene = Scene::parse(text, "test.ron").unwrap();
    let mut sim = Sim::new(&scene, PlantChoice::Scene, None).unwrap();
    let mut rows = Vec::new();
    sim.run(&mut |r| rows.push(*r)).unwrap();
    (sim.summary(0.0), rows)
}

#[test]
fn a_new_goal_mid_run_is_reached_and_payloads_add_mass() {
    let (s, rows) = run(
        r#"Scene(duration_s: 30.0, robots: [(name: "r", reference: Goal(pose: (x: 0.5)))],
        events: [(at_s: 12.0, action: NewGoal(pose: (x: 0.5, y: 0.5, theta: 1.0))),
                 (at_s: 5.0, robot: "r", action: AddPayload(mass_kg: 10.0, inertia_kg_m2: 1.5))])"#,
    );
    let r = &s.robots[0];
    let end = rows.last().unwrap();
    assert!(
        (end.state.pose.x - 0.5).abs() < 0.005 && (end.state.pose.y - 0.5).abs() < 0.005,
        "{:?}",
        end.state.pose
    );
    assert!((end.state.pose.z - 1.0).abs() < 0.5f64.to_radians());
    assert_eq!((r.mass_kg, r.inertia_kg_m2), (45.0, 11.5));
    // Before the goal changed, the reference held x = 0.5, y = 0.
    let before = rows.iter().find(|row| row.t_s >= 11.9).unwrap();
    assert!((before.reference.z.x - 0.5).abs() < 1e-9 && before.reference.z.y.abs() < 1e-9);
    // The new leg is judged on its own segment: from (0.5, 0) to (0.5, 0.5).
    assert!(
        r.figures.max_path_deviation_m.unwrap() < 0.01,
        "{:?}",
        r.figures.max_path_deviation_m
    );
    assert!(r.figures.rms_position_error_after_event_m.is_some());
}

#[test]
fn a_voltage_script_moves_the_robot_open_loop_and_friction_changes_take_effect() {
    // Equal voltages on all wheels spin the robot in place: a pure rotation (P's third column is L).
    let (s, rows) = run(r#"Scene(duration_s: 4.0, plant: Analytic(friction: None),
        robots: [(controller: VoltageScript(Piecewise([(at_s: 0.0, volts: (6.0, 6.0, 6.0))])))],
        events: [(at_s: 2.0, action: SetFriction(Constant(5.0)))])"#);
    let mid = rows.iter().find(|r| r.t_s >= 1.999).unwrap();
    let end = rows.last().unwrap();
    assert!(
        mid.state.pose.xy().norm() < 1e-9 && mid.state.twist.z > 0.3,
        "{:?} {:?}",
        mid.state.pose,
        mid.state.twist
    );
    // θ̇ → α·6 V/(Lβ) ≈ 0.77 rad/s with time constant J/(3L²β) ≈ 2.4 s; Constant(5 N) then brakes it.
    assert!(
        end.state.twist.z < mid.state.twist.z,
        "{} vs {}",
        end.state.twist.z,
        mid.state.twist.z
    );
    assert_eq!(s.robots[0].m_hat, None);
    assert_eq!(s.robots[0].controller, "script");
}

#[test]
fn encoder_dead_reckoning_tracks_the_true_pose_on_both_plants() {
    use omnibot::sim::PlantChoice;
    let text = r#"Scene(duration_s: 20.0, robots: [(sensor: Encoders(), reference: Ellipse(radii_m: (0.2, 0.3), omega_rad_s: 0.3, heading: Tangent(0.0)))])"#;
    let scene = Scene::parse(text, "encoders.ron").unwrap();
    for plant in [PlantChoice::Analytic, PlantChoice::Rapier] {
        let mut sim = Sim::new(&scene, plant, None).unwrap();
        let mut worst = 0.0f64;
        let mut last = None;
        sim.run(&mut |r| {
            worst = worst.max((r.measured.pose.xy() - r.state.pose.xy()).norm());
            last = Some(*r);
        })
        .unwrap();
        let last = last.unwrap();
        // 1200 counts per turn: 0.3 mm of rim per count; the estimate drifts by a few counts.
        assert!(
            worst < 0.005,
            "{plant:?}: dead reckoning was off by {worst} m"
        );
        assert!(
            last.measured.pose != last.state.pose,
            "{plant:?}: the controller saw the truth"
        );
        assert!(
            (last.state.pose.xy() - last.reference.z.xy()).norm() < 0.03,
            "{plant:?}: {:?}",
            last.state.pose
        );
    }
}

#[test]
fn a_snapshot_holds_poses_wheels_goals_paths_and_zones_as_plain_data() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/scenes/ice-patch.ron");
    let scene = Scene::load(&path).unwrap();
    let mut sim = Sim::new(&scene, omnibot::sim::PlantChoice::Scene, Some(5.0)).unwrap();
    let mut rows = 0;
    sim.run(&mut |_| rows += 1).unwrap();
    let snap = sim.view();
    assert_eq!((snap.plant.as_str(), snap.t_s), ("rapier", 5.0));
    assert_eq!(snap.zones.len(), 1);
    assert_eq!(snap.zones[0].mu, 0.1);
    let r = &snap.robots[0];
    assert_eq!(r.trail.len(), rows);
    assert!(
        r.measured_trail.is_empty(),
        "ground truth: no separate estimate to draw"
    );
    assert_eq!(r.reference_path.len(), 401);
    assert!(
        r.wheel_angles_rad.iter().any(|a| a.abs() > 1.0),
        "the wheels turned: {:?}",
        r.wheel_angles_rad
    );
    assert_eq!(r.goal, None);
    assert!((r.chassis_height_m.unwrap() - 0.058).abs() < 1e-3);
    assert_eq!(r.pose[0], *r.trail.last().map(|p| &p[0]).unwrap());
    let goals = Scene::parse(
        r#"Scene(duration_s: 1.0, robots: [(reference: Goal(pose: (x: 1.0)))])"#,
        "g.ron",
    )
    .unwrap();
    let sim = Sim::new(&goals, omnibot::sim::PlantChoice::Analytic, None).unwrap();
    assert_eq!(sim.view().robots[0].goal, Some([1.0, 0.0, 0.0]));
}

#[test]
fn a_wall_stops_a_robot_sent_through_it() {
    use omnibot::sim::PlantChoice;
    let text = r#"Scene(duration_s: 15.0, plant: Rapier(),
        obstacles: [Box(center_m: (0.6, 0.0), size_m: (0.1, 2.0, 0.3))],
        robots: [(reference: Goal(pose: (x: 1.2)))])"#;
    // Both wheel models. The first wheel (0.23 m ahead) meets the wall's face at x = 0.55 with its
    // ball (58 mm) or with the side of its rollers' envelope (29 mm from the hub's plane).
    for (wheels, text, stop_x, tol) in [
        ("contact", text.to_string(), 0.55 - 0.23 - 0.058, 0.005),
        (
            "rollers",
            text.replace("Rapier()", "Rapier(wheels: Rollers)"),
            0.55 - 0.23 - 0.029,
            0.002,
        ),
    ] {
        let scene = Scene::parse(&text, "wall.ron").unwrap();
        let mut sim = Sim::new(&scene, PlantChoice::Scene, None).unwrap();
        let mut last = None;
        sim.run(&mut |r| last = Some(*r)).unwrap();
        let s = last.unwrap().state;
        eprintln!("{wheels}: stopped at {:?}", s.pose.as_slice());
        assert!(
            (s.pose.x - stop_x).abs() < tol,
            "{wheels}: the robot stopped at x = {} m, not {stop_x} m",
            s.pose.x
        );
        assert!(
            s.pose.y.abs() < 0.05 && s.pose.z.abs() < 0.1,
            "{wheels}: pressed against the wall it stays put: {:?}",
            s.pose
        );
        assert_eq!(sim.view().obstacles.len(), 1);
    }
    let scene = Scene::parse(text, "wall.ron").unwrap();
    // The analytic plant has no obstacles, and says so.
    let e = Sim::new(&scene, PlantChoice::Analytic, None)
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("only the Rapier plant"), "{e}");
}

#[test]
fn a_payload_rides_on_the_rapier_chassis_as_a_body_and_can_be_taken_off() {
    use omnibot::sim::PlantChoice;
    let text = r#"Scene(duration_s: 8.0, plant: Rapier(), robots: [(reference: Goal(pose: (x: 0.3)))],
        events: [(at_s: 2.0, action: AddPayload(mass_kg: 20.0, inertia_kg_m2: 0.8)),
                 (at_s: 6.0, action: AddPayload(mass_kg: -20.0, inertia_kg_m2: -0.8))])"#;
    let scene = Scene::parse(text, "payload.ron").unwrap();
    let mut sim = Sim::new(&scene, PlantChoice::Scene, Some(4.0)).unwrap();
    sim.run(&mut |_| {}).unwrap();
    let snap = sim.view();
    let r = &snap.robots[0];
    assert_eq!(r.payloads.len(), 1);
    let p = r.payloads[0];
    // On top of the chassis (centre at the wheel radius, 30 mm half height), over its centre.
    assert!(
        (p.center_m[2] - (0.058 + 0.03 + 0.5 * p.size_m[2])).abs() < 0.005,
        "{p:?}"
    );
    assert!(
        ((p.center_m[0] - r.pose[0]).powi(2) + (p.center_m[1] - r.pose[1]).powi(2)).sqrt() < 0.005,
        "{p:?} vs {:?}",
        r.pose
    );
    assert_eq!(r.mass_kg, 55.0);
    let mut sim = Sim::new(&scene, PlantChoice::Scene, None).unwrap();
    sim.run(&mut |_| {}).unwrap();
    let s = sim.summary(0.0);
    assert!(sim.view().robots[0].payloads.is_empty());
    assert_eq!(
        (s.robots[0].mass_kg, s.robots[0].inertia_kg_m2),
        (35.0, 10.0)
    );
    assert!(s.robots[0].figures.final_position_error_m < 0.01);
}

#[test]
fn zones_can_be_taken_off_and_put_back_while_running() {
    let scene = omnibot::scene::Scene::parse(
        include_str!("../../assets/scenes/playground.ron"),
        "playground.ron",
    )
    .unwrap();
    let mut sim = omnibot::sim::Sim::new(&scene, omnibot::sim::PlantChoice::Scene, None).unwrap();
    let zones = sim.zones();
    assert_eq!(zones.len(), 2);
    assert!(sim.set_zones(zones[1..].to_vec()));
    sim.advance(&mut |_| {}).unwrap();
    assert_eq!(sim.view().zones, zones[1..].to_vec());
    assert!(sim.set_zones(zones.clone()));
    assert_eq!(sim.zones(), zones);
    // The analytic plant has no ground to patch.
    let mut flat = omnibot::sim::Sim::new(
        &omnibot::scene::Scene::parse(
            include_str!("../../assets/scenes/paper-line.ron"),
            "paper-line.ron",
        )
        .unwrap(),
        omnibot::sim::PlantChoice::Scene,
        None,
    )
    .unwrap();
    assert!(!flat.set_zones(Vec::new()));
}
