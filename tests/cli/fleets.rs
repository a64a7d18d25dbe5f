//! Rapier fleets run in lanes (`sim::lanes`): robots that cannot touch (`robots_collide: false`)
//! in worlds of their own, robots that can in worlds of the robots within reach of them. The
//! telemetry is the same bit for bit on one thread and on two, and each robot tracks as it does
//! in one shared world.

use crate::common::{run_on_threads, temp_dir};
use std::path::Path;

/// `n` robots 3 m apart on `wheels`, each on the paper's ellipse around its start, with a payload
/// put on the sixth (or the last) and a shove on the first; robots collide as `collide` says.
fn fleet(n: usize, wheels: &str, duration_s: f64, collide: bool) -> String {
    let robots: String = (0..n)
        .map(|i| {
            let x = 3.0 * i as f64;
            format!(
                r#"(name: "r{i}", start: (x: {x}, y: 0.0, theta: 0.0), controller: Adaptive(),
                   reference: Ellipse(center_m: ({x}, 0.0), radii_m: (0.2, 0.3), omega_rad_s: 0.3,
                   phase_rad: 0.0, heading: Fixed(1.5707963267948966))),"#
            )
        })
        .collect();
    let loaded = (n - 1).min(5);
    format!(
        r#"Scene(
    plant: Rapier(wheels: {wheels}, friction: Coulomb(wheel_n: 5.0, transverse_n: 5.0, smoothing_mps: 0.005)),
    dt_s: 0.001,
    duration_s: {duration_s},
    record_rate_hz: 100.0,
    robots_collide: {collide},
    robots: [{robots}],
    events: [
        (at_s: {t1}, robot: "r{loaded}", action: AddPayload(mass_kg: 10.0, inertia_kg_m2: 0.3)),
        (at_s: {t2}, robot: "r0", action: Push(impulse_n_s: (0.0, 5.0))),
    ],
)"#,
        t1 = duration_s * 0.4,
        t2 = duration_s * 0.6,
    )
}

/// Runs `text` with `threads` threads; returns (telemetry.csv, summary.json).
fn run(dir: &Path, name: &str, text: &str, threads: usize) -> (String, serde_json::Value) {
    let scene = dir.join(format!("{name}.ron"));
    std::fs::write(&scene, text).unwrap();
    let out = dir.join(format!("{name}-{threads}"));
    let (telemetry, summary) = run_on_threads(&scene, &out, threads);
    (telemetry, serde_json::from_str(&summary).unwrap())
}

fn rms_last_half(summary: &serde_json::Value) -> Vec<f64> {
    summary["robots"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["rms_position_error_last_half_m"].as_f64().unwrap())
        .collect()
}

#[test]
fn eight_robots_on_contact_wheels_give_the_same_telemetry_on_one_thread_and_two() {
    let dir = temp_dir("contact");
    let text = fleet(8, "Contact", 2.0, false);
    let (one, _) = run(&dir, "fleet", &text, 1);
    let (two, summary) = run(&dir, "fleet", &text, 2);
    assert!(
        one.lines().count() > 8 * 150,
        "{} rows",
        one.lines().count()
    );
    assert!(one == two, "telemetry differs between one thread and two");
    // In one shared world, far apart, the robots track alike (not bit for bit: a world's order
    // of bodies differs).
    let (_, shared) = run(&dir, "shared", &fleet(8, "Contact", 2.0, true), 2);
    for (a, b) in rms_last_half(&summary).iter().zip(rms_last_half(&shared)) {
        assert!(
            (a - b).abs() < 0.1 * b + 1e-4,
            "last-half RMS {a} m in worlds of their own, {b} m in one"
        );
    }
}

#[test]
fn four_robots_on_rollers_give_the_same_telemetry_on_one_thread_and_two() {
    let dir = temp_dir("rollers");
    let text = fleet(4, "Rollers", 0.4, false);
    let (one, _) = run(&dir, "rollers", &text, 1);
    let (two, _) = run(&dir, "rollers", &text, 2);
    assert!(one.lines().count() > 4 * 30, "{} rows", one.lines().count());
    assert!(one == two, "telemetry differs between one thread and two");
}

/// Eight robots on contact wheels 1.5 m apart in a row, robots colliding; r3 and r4 are sent to
/// each other's start at 0.1 s, through each other.
fn head_on() -> String {
    let robots: String = (0..8)
        .map(|i| {
            let x = 1.5 * i as f64;
            format!(
                r#"(name: "r{i}", start: (x: {x}, y: 0.0, theta: 0.0), controller: Adaptive()),"#
            )
        })
        .collect();
    format!(
        r#"Scene(
    plant: Rapier(wheels: Contact, friction: Coulomb(wheel_n: 5.0, transverse_n: 5.0, smoothing_mps: 0.005)),
    dt_s: 0.001,
    duration_s: 5.0,
    record_rate_hz: 100.0,
    robots_collide: true,
    robots: [{robots}],
    events: [
        (at_s: 0.1, robot: "r3", action: NewGoal(pose: (x: 6.0, y: 0.0, theta: 0.0), limits: (speed_mps: 0.6, accel_mps2: 1.0, cruise: true))),
        (at_s: 0.1, robot: "r4", action: NewGoal(pose: (x: 4.5, y: 0.0, theta: 0.0), limits: (speed_mps: 0.6, accel_mps2: 1.0, cruise: true))),
    ],
)"#
    )
}

#[test]
fn robots_that_drive_into_each_other_meet_in_one_world_and_collide_on_any_number_of_threads() {
    use omnibot::scene::Scene;
    use omnibot::sim::{PlantChoice, Sim};
    let text = head_on();
    let scene = Scene::parse(&text, "head-on.ron").unwrap();
    let mut sim = Sim::new(&scene, PlantChoice::Scene, None).unwrap();
    // Far apart at rest: lanes of four that hold no robot within reach of another lane's.
    assert_eq!(sim.lanes(), [vec![0, 1, 2, 3], vec![4, 5, 6, 7]]);
    let (mut together, mut closest) = (false, f64::INFINITY);
    let mut chunked = Vec::new();
    while !sim.is_done() {
        sim.advance_by(50, &mut |row| chunked.push(row_bits(row)))
            .unwrap();
        together |= sim.lanes().iter().any(|l| l.contains(&3) && l.contains(&4));
        let (a, b) = (
            sim.snapshot_robot("r3").unwrap(),
            sim.snapshot_robot("r4").unwrap(),
        );
        closest = closest.min((a.pose[0] - b.pose[0]).hypot(a.pose[1] - b.pose[1]));
    }
    assert!(together, "r3 and r4 never shared a lane");
    // Grouping happens at the same ticks however the run is driven: in chunks or all at once.
    let mut whole = Vec::new();
    Sim::new(&scene, PlantChoice::Scene, None)
        .unwrap()
        .run(&mut |row| whole.push(row_bits(row)))
        .unwrap();
    assert!(
        chunked == whole,
        "rows differ between chunks of 50 ticks and one run"
    );
    // The chassis (radius 0.172 m) met: they did not pass through each other.
    assert!(
        (0.3..1.0).contains(&closest),
        "closest approach {closest:.3} m"
    );
    let dir = temp_dir("head-on");
    let (one, _) = run(&dir, "head-on", &text, 1);
    let (two, _) = run(&dir, "head-on", &text, 2);
    assert!(
        one.lines().count() > 8 * 450,
        "{} rows",
        one.lines().count()
    );
    assert!(one == two, "telemetry differs between one thread and two");
}

#[test]
fn robots_that_can_collide_but_stay_apart_step_in_lanes_and_track_as_in_one_world() {
    let dir = temp_dir("apart");
    let text = fleet(8, "Contact", 2.0, true);
    let (one, summary) = run(&dir, "apart", &text, 1);
    let (two, _) = run(&dir, "apart", &text, 2);
    assert!(one == two, "telemetry differs between one thread and two");
    let (_, alone) = run(&dir, "alone", &fleet(8, "Contact", 2.0, false), 2);
    for (a, b) in rms_last_half(&summary).iter().zip(rms_last_half(&alone)) {
        assert!(
            (a - b).abs() < 0.1 * b + 1e-4,
            "last-half RMS {a} m colliding, {b} m in worlds of their own"
        );
    }
}

#[test]
fn roller_robots_moved_between_worlds_keep_their_payload_and_collide_alike_on_one_thread_and_two() {
    let robots: String = (0..3)
        .map(|i| {
            let x = [0.0, 1.2, 5.0][i];
            format!(
                r#"(name: "r{i}", start: (x: {x}, y: 0.0, theta: 0.0), controller: Adaptive()),"#
            )
        })
        .collect();
    let text = format!(
        r#"Scene(
    plant: Rapier(wheels: Rollers, friction: Coulomb(wheel_n: 5.0, transverse_n: 5.0, smoothing_mps: 0.005)),
    dt_s: 0.001,
    duration_s: 3.0,
    record_rate_hz: 100.0,
    robots_collide: true,
    robots: [{robots}],
    events: [
        (at_s: 0.05, robot: "r1", action: AddPayload(mass_kg: 8.0, inertia_kg_m2: 0.2)),
        (at_s: 0.1, robot: "r0", action: NewGoal(pose: (x: 1.2, y: 0.0, theta: 0.0), limits: (speed_mps: 0.5, accel_mps2: 1.0, cruise: true))),
        (at_s: 0.1, robot: "r1", action: NewGoal(pose: (x: 0.0, y: 0.0, theta: 0.0), limits: (speed_mps: 0.5, accel_mps2: 1.0, cruise: true))),
    ],
)"#
    );
    let scene = omnibot::scene::Scene::parse(&text, "rollers-head-on.ron").unwrap();
    let mut sim = omnibot::sim::Sim::new(&scene, omnibot::sim::PlantChoice::Scene, None).unwrap();
    // A world each at rest, r0 and r1 together once they near each other.
    assert_eq!(sim.lanes(), [vec![0], vec![1], vec![2]]);
    let mut closest = f64::INFINITY;
    let mut together = false;
    while !sim.is_done() {
        sim.advance_by(20, &mut |_| {}).unwrap();
        together |= sim.lanes().contains(&vec![0, 1]);
        let (a, b) = (
            sim.snapshot_robot("r0").unwrap(),
            sim.snapshot_robot("r1").unwrap(),
        );
        closest = closest.min((a.pose[0] - b.pose[0]).hypot(a.pose[1] - b.pose[1]));
    }
    assert!(together, "r0 and r1 never shared a world");
    assert!(
        (0.3..0.6).contains(&closest),
        "closest approach {closest:.3} m"
    );
    // The payload went along: r1 still carries its box and its mass.
    let snap = sim.view();
    assert_eq!(snap.robots[1].payloads.len(), 1);
    assert_eq!(snap.robots[1].mass_kg, 43.0);
    let dir = temp_dir("rollers-head-on");
    let (one, _) = run(&dir, "head-on", &text, 1);
    let (two, _) = run(&dir, "head-on", &text, 2);
    assert!(one == two, "telemetry differs between one thread and two");
}

/// A row's time, robot and state, as bits.
fn row_bits(row: &omnibot::sim::Row) -> Vec<u64> {
    let mut v = vec![row.t_s.to_bits(), row.robot as u64];
    v.extend(
        row.state
            .pose
            .iter()
            .chain(row.state.twist.iter())
            .map(|x| x.to_bits()),
    );
    v.extend(row.output.applied_v.iter().map(|x| x.to_bits()));
    v
}
