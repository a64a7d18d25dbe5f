//! Snapshots: a run restored at any tick goes on bit for bit as the run it was taken from, on
//! every plant, with events, payloads, realism, saturation and several robots; and bytes that are
//! not a snapshot of this version and this scene are refused with the reason.

use omnibot::scene::Scene;
use omnibot::sim::{PlantChoice, Sim, SimSnapshot, SnapshotError};

/// Two robots close enough to bump (Rapier), one on encoders with noise, latency and PWM, one on
/// the composite estimator starting far off; payloads on and off, a push, a new goal, a friction
/// change, all within the first second.
fn busy_scene(plant: &str) -> Scene {
    let text = format!(
        r#"Scene(
    name: "busy",
    plant: {plant},
    duration_s: 1.2,
    seed: 7,
    robots: [
        (name: "a", start: (x: 0.0, y: 0.0, theta: 0.0),
         sensor: Encoders(),
         realism: (encoder_noise_counts: 0.5, pose_noise_m: 0.001, sensor_latency_steps: 2,
                   actuation_latency_ticks: 1, pwm_steps: 255, friction_scale: (0.8, 1.2)),
         controller: Adaptive(),
         reference: Ellipse(radii_m: (0.2, 0.3), omega_rad_s: 0.3, heading: Fixed(1.5707963267948966))),
        (name: "b", start: (x: 0.62, y: 0.0, theta: 0.5),
         controller: Adaptive(estimator: Composite, m_hat0: 17.5, j_hat0: 5.0, k_hat0: 5.0),
         reference: Pose(x: 1.4, y: 0.6, theta: 1.0)),
    ],
    events: [
        (at_s: 0.2, robot: Some("a"), action: AddPayload(mass_kg: 8.0)),
        (at_s: 0.35, robot: Some("b"), action: Push(impulse_n_s: (-6.0, 2.0))),
        (at_s: 0.5, robot: Some("b"), action: NewGoal(pose: (x: 0.3, y: -0.2, theta: -1.0))),
        (at_s: 0.6, robot: Some("a"), action: RemovePayload),
        (at_s: 0.7, action: SetFriction(Coulomb(wheel_n: 3.0, transverse_n: 4.0, smoothing_mps: 0.005))),
    ],
)"#
    );
    Scene::parse(&text, "busy.ron").unwrap()
}

/// Every row of `sim` from now to its end, each as its exact text (`{:?}` writes floats so that
/// they read back to the same bits).
fn rows_to_end(sim: &mut Sim) -> Vec<String> {
    let mut rows = Vec::new();
    sim.run(&mut |r| rows.push(format!("{r:?}"))).unwrap();
    rows
}

/// Runs `scene` uninterrupted, then again to each of `at_steps`, snapshots, restores into a new
/// run through the snapshot's bytes, and checks the rest of the telemetry is the same bit for bit.
fn restores_exactly(scene: &Scene, plant: PlantChoice, at_steps: &[u64]) {
    let mut whole = Sim::new(scene, plant, None).unwrap();
    let mut rows = Vec::new();
    let mut steps_of_rows = Vec::new();
    while !whole.is_done() {
        let step = whole.progress().0;
        whole
            .advance(&mut |r| {
                rows.push(format!("{r:?}"));
                steps_of_rows.push(step);
            })
            .unwrap();
    }
    let summary = format!("{:?}", whole.summary(0.0).robots);
    for &k in at_steps {
        let mut sim = Sim::new(scene, plant, None).unwrap();
        while sim.progress().0 < k {
            sim.advance(&mut |_| {}).unwrap();
        }
        let snap = sim.snapshot().unwrap();
        assert_eq!(snap.step(), k);
        let bytes = snap.as_bytes().to_vec();
        let mut restored = Sim::from_snapshot(&SimSnapshot::from_bytes(bytes).unwrap()).unwrap();
        let first = steps_of_rows.iter().position(|&s| s >= k).unwrap();
        let rest = rows_to_end(&mut restored);
        assert_eq!(
            rest.len(),
            rows.len() - first,
            "{}: restored at step {k}",
            plant_word(plant)
        );
        for (i, (a, b)) in rows[first..].iter().zip(&rest).enumerate() {
            assert_eq!(a, b, "{}: restored at step {k}, row {i}", plant_word(plant));
        }
        assert_eq!(
            format!("{:?}", restored.summary(0.0).robots),
            summary,
            "{}: restored at step {k}",
            plant_word(plant)
        );
        // The run it was taken from is untouched by the snapshot.
        let from_here = rows_to_end(&mut sim);
        assert_eq!(from_here, rest);
    }
}

fn plant_word(plant: PlantChoice) -> &'static str {
    match plant {
        PlantChoice::Analytic => "analytic",
        _ => "rapier",
    }
}

/// Ticks at the start, right before and after events (200: the payload lands at the next tick),
/// mid-saturation (the composite robot is far off at 30–100), and between control ticks' holds.
const AT: [u64; 8] = [0, 1, 37, 199, 200, 351, 503, 1000];

#[test]
fn analytic_run_restored_at_any_tick_goes_on_bit_for_bit() {
    let scene = busy_scene(
        "Analytic(friction: Coulomb(wheel_n: 5.0, transverse_n: 5.0, smoothing_mps: 0.005))",
    );
    // Tick 37 is mid-saturation: robot b, far from its goal, asks more than its supply.
    let mut sim = Sim::new(&scene, PlantChoice::Analytic, None).unwrap();
    let mut saturated = Vec::new();
    sim.advance_by(50, &mut |r| {
        if r.robot == 1 {
            saturated.push((r.t_s, r.output.over_limit))
        }
    })
    .unwrap();
    assert!(
        saturated.iter().all(|&(t, over)| over || t < 0.01),
        "{saturated:?}"
    );
    restores_exactly(&scene, PlantChoice::Analytic, &AT);
}

#[test]
fn rapier_contact_run_restored_at_any_tick_goes_on_bit_for_bit() {
    let scene = busy_scene(
        "Rapier(wheels: Contact, friction: Coulomb(wheel_n: 5.0, transverse_n: 5.0, smoothing_mps: 0.005))",
    );
    restores_exactly(&scene, PlantChoice::Scene, &AT);
}

#[test]
fn rapier_rollers_run_restored_at_any_tick_goes_on_bit_for_bit() {
    let scene = busy_scene(
        "Rapier(wheels: Rollers, friction: Coulomb(wheel_n: 5.0, transverse_n: 5.0, smoothing_mps: 0.005))",
    );
    restores_exactly(&scene, PlantChoice::Scene, &[0, 199, 200, 503]);
}

fn a_snapshot() -> (Scene, SimSnapshot) {
    let scene = busy_scene("Analytic()");
    let mut sim = Sim::new(&scene, PlantChoice::Scene, None).unwrap();
    for _ in 0..50 {
        sim.advance(&mut |_| {}).unwrap();
    }
    (scene, sim.snapshot().unwrap())
}

fn refusal(bytes: Vec<u8>) -> String {
    match SimSnapshot::from_bytes(bytes).and_then(|s| Sim::from_snapshot(&s).map(|_| ())) {
        Ok(()) => panic!("accepted"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn truncated_corrupted_and_foreign_snapshots_are_refused_with_the_reason() {
    let (_, snap) = a_snapshot();
    let bytes = snap.as_bytes().to_vec();
    let n = bytes.len();
    assert_eq!(refusal(Vec::new()), "not an omnibot snapshot: it is empty");
    assert_eq!(
        refusal(b"PK\x03\x04 a zip file".to_vec()),
        "not an omnibot snapshot: it begins \"PK\\u{3}\\u{4} a zip file\", not \"omnibot snapshot\""
    );
    let cut = refusal(bytes[..n - 10].to_vec());
    assert!(
        cut.starts_with(&format!(
            "the snapshot is truncated: {} bytes of {n}",
            n - 10
        )),
        "{cut}"
    );
    assert!(refusal(bytes[..20].to_vec()).contains("truncated"));
    let mut flipped = bytes.clone();
    flipped[n / 2] ^= 0x10;
    let e = refusal(flipped);
    assert!(
        e.starts_with("the snapshot is corrupt: its checksum is"),
        "{e}"
    );
    // The header is under the checksum too: a changed scene name is not taken at its word.
    let mut renamed = bytes.clone();
    renamed[b"omnibot snapshot\n".len() + 9] ^= 1;
    let e = refusal(renamed);
    assert!(e.starts_with("the snapshot is corrupt"), "{e}");
    let mut longer = bytes.clone();
    longer.extend_from_slice(b"tail");
    assert_eq!(
        refusal(longer),
        "the snapshot is corrupt: 4 bytes follow its end"
    );
    // Another version: the version string in the header differs.
    let ours = env!("CARGO_PKG_VERSION");
    let magic = b"omnibot snapshot\n".len();
    let mut other = bytes[..magic].to_vec();
    other.push(1); // format 1
    other.push(5);
    other.extend_from_slice(b"0.0.1");
    other.extend_from_slice(&bytes[magic + 2 + ours.len()..]);
    assert_eq!(
        refusal(other),
        format!(
            "the snapshot was written by omnibot 0.0.1 (snapshot format 1); this is omnibot {ours} (format 1), which reads only its own"
        )
    );
    let mut future = bytes.clone();
    future[magic] = 9;
    assert!(refusal(future).contains("(snapshot format 9)"));
}

#[test]
fn a_snapshot_of_another_scene_or_plant_is_refused_and_the_run_left_as_it_was() {
    let (scene, snap) = a_snapshot();
    let mut other = scene.clone();
    other.name = Some("other".into());
    other.robots[1].start.x = 0.7;
    let mut sim = Sim::new(&other, PlantChoice::Scene, None).unwrap();
    sim.advance(&mut |_| {}).unwrap();
    let e = sim.restore(&snap).unwrap_err();
    assert!(matches!(e, SnapshotError::OtherScene { .. }));
    assert_eq!(
        e.to_string(),
        "the snapshot is of scene \"busy\" on the analytic plant; this run is of scene \"other\" on the analytic plant"
    );
    assert_eq!(sim.progress().0, 1);
    let mut on_rapier = Sim::new(&scene, PlantChoice::Rapier, None).unwrap();
    let e = on_rapier.restore(&snap).unwrap_err().to_string();
    assert!(
        e.ends_with("this run is of scene \"busy\" on the rapier plant"),
        "{e}"
    );
    // The same scene takes it, at its tick.
    let mut same = Sim::new(&scene, PlantChoice::Scene, None).unwrap();
    same.restore(&snap).unwrap();
    assert_eq!(same.progress().0, 50);
}

#[test]
fn every_shipped_scene_restores_exactly_mid_run() {
    for entry in std::fs::read_dir("assets/scenes").unwrap() {
        let path = entry.unwrap().path();
        let scene = Scene::load(&path).unwrap();
        // A stretch of each: long enough for contacts, estimates and a regroup (0.2 s).
        let mut whole = Sim::new(&scene, PlantChoice::Scene, Some(0.5)).unwrap();
        let k = whole.progress().1 / 2 + 3;
        let mut rows = Vec::new();
        while !whole.is_done() {
            let step = whole.progress().0;
            whole
                .advance(&mut |r| {
                    if step >= k {
                        rows.push(format!("{r:?}"))
                    }
                })
                .unwrap();
        }
        let mut sim = Sim::new(&scene, PlantChoice::Scene, Some(0.5)).unwrap();
        while sim.progress().0 < k {
            sim.advance(&mut |_| {}).unwrap();
        }
        let snap = SimSnapshot::from_bytes(sim.snapshot().unwrap().as_bytes().to_vec()).unwrap();
        let mut restored = Sim::from_snapshot(&snap).unwrap();
        assert!(!rows.is_empty());
        assert_eq!(rows_to_end(&mut restored), rows, "{}", path.display());
    }
}
