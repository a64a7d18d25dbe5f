//! Seeded realism (issue 13, item 4): every imperfection comes from the scene's seed, so a seed
//! gives the same telemetry bit for bit and another seed another run; each one does what it says.

use omnibot::scene::Scene;
use omnibot::sim::{PlantChoice, Sim};

fn scene(plant: &str, seed: u64, realism: &str) -> Scene {
    let text = format!(
        r#"Scene(name: "realism", plant: {plant}, duration_s: 4.0, seed: {seed},
            robots: [(name: "robot", start: (x: 0.2, theta: 1.5707963267948966),
                sensor: Encoders(), realism: ({realism}),
                reference: Ellipse(radii_m: (0.2, 0.3), omega_rad_s: 0.3, heading: Fixed(1.5707963267948966)))])"#
    );
    Scene::parse(&text, "realism.ron").unwrap()
}

const EVERYTHING: &str = "encoder_noise_counts: 0.5, missed_count_chance: 0.01, pose_noise_m: 0.001, \
    heading_noise_rad: 0.001, twist_noise_mps: 0.002, turn_rate_noise_rad_s: 0.002, gyro_bias_rad_s: 0.001, \
    sensor_latency_steps: 3, actuation_latency_ticks: 2, pwm_steps: 255, battery_sag_per_hour: 0.2, \
    friction_scale: (0.7, 1.3)";

/// Every number of every telemetry row, as bits.
fn telemetry(scene: &Scene) -> Vec<u64> {
    let mut sim = Sim::new(scene, PlantChoice::Scene, None).unwrap();
    let mut bits = Vec::new();
    sim.run(&mut |r| {
        bits.extend(
            r.state
                .pose
                .iter()
                .chain(r.state.twist.iter())
                .chain(r.measured.pose.iter())
                .chain(r.measured.twist.iter())
                .chain(r.output.applied_v.iter())
                .map(|v| v.to_bits()),
        );
    })
    .unwrap();
    bits
}

#[test]
fn a_seed_gives_the_same_telemetry_bit_for_bit_and_another_seed_another_run() {
    for plant in ["Analytic()", "Rapier(wheels: Contact)"] {
        let a = telemetry(&scene(plant, 11, EVERYTHING));
        assert_eq!(a, telemetry(&scene(plant, 11, EVERYTHING)), "{plant}");
        assert_ne!(a, telemetry(&scene(plant, 12, EVERYTHING)), "{plant}");
        // Nothing on: the seed changes nothing.
        assert_eq!(
            telemetry(&scene(plant, 11, "")),
            telemetry(&scene(plant, 12, "")),
            "{plant}"
        );
    }
}

/// RMS of true − sensed position (m), and RMS tracking error (m), over the last 3 s.
fn figures(scene: &Scene) -> (f64, f64) {
    let mut sim = Sim::new(scene, PlantChoice::Scene, None).unwrap();
    let (mut sense, mut track, mut n) = (0.0, 0.0, 0);
    sim.run(&mut |r| {
        if r.t_s >= 1.0 {
            sense += (r.state.pose.xy() - r.measured.pose.xy()).norm_squared();
            track += r.error.xy().norm_squared();
            n += 1;
        }
    })
    .unwrap();
    ((sense / n as f64).sqrt(), (track / n as f64).sqrt())
}

#[test]
fn each_imperfection_does_what_it_says() {
    let plant = "Analytic()";
    let (clean_sense, clean_track) = figures(&scene(plant, 1, ""));
    // Pose noise of 2 mm a coordinate: about 2·√2 mm between truth and what the controller sees.
    let (noisy, _) = figures(&scene(plant, 1, "pose_noise_m: 0.002"));
    assert!(
        (noisy - 0.002 * 2f64.sqrt()).abs() < 0.0006 && noisy > 5.0 * clean_sense,
        "sensed {noisy} m off, clean {clean_sense} m"
    );
    // Missed counts drift the dead reckoning away from the truth.
    let (drift, _) = figures(&scene(plant, 1, "missed_count_chance: 0.2"));
    assert!(
        drift > 3.0 * clean_sense + 1e-4,
        "missed counts: {drift} m, clean {clean_sense} m"
    );
    // 40 ms of actuation latency tracks worse.
    let (_, late) = figures(&scene(plant, 1, "actuation_latency_ticks: 40"));
    assert!(
        late > 1.3 * clean_track,
        "late {late} m, clean {clean_track} m"
    );
    // Friction drawn from a range: different seeds, different friction, different tracking.
    let spread = "friction_scale: (0.2, 3.0)";
    let (_, a) = figures(&scene(plant, 1, spread));
    let (_, b) = figures(&scene(plant, 2, spread));
    assert!((a - b).abs() > 1e-5, "{a} against {b}");
}

#[test]
fn bad_realism_is_refused_with_its_place() {
    let text = r#"Scene(duration_s: 1.0, robots: [(realism: (missed_count_chance: 2.0))])"#;
    let e = Scene::parse(text, "bad.ron").unwrap_err().to_string();
    assert!(
        e.starts_with("bad.ron:1:44: robots[0].realism.missed_count_chance")
            && e.contains("must lie in [0, 1], not 2"),
        "{e}"
    );
}

#[test]
fn a_robots_drawn_friction_factor_holds_for_friction_set_by_events_too() {
    use omnibot::plant::Friction;
    let text = r#"Scene(duration_s: 1.0, seed: 3,
        plant: Analytic(friction: Coulomb(wheel_n: 2.0, transverse_n: 2.0, smoothing_mps: 0.005)),
        robots: [(realism: (friction_scale: (2.5, 2.5)))],
        events: [(at_s: 0.5, action: SetFriction(Coulomb(wheel_n: 4.0, transverse_n: 1.0, smoothing_mps: 0.005)))])"#;
    let scene = Scene::parse(text, "f.ron").unwrap();
    let mut sim = Sim::new(&scene, PlantChoice::Scene, None).unwrap();
    let coulomb = |f: Friction| match f {
        Friction::Coulomb {
            wheel_n,
            transverse_n,
            ..
        } => (wheel_n, transverse_n),
        other => panic!("{other:?}"),
    };
    assert_eq!(coulomb(sim.plant_of(0).0.friction(0)), (5.0, 5.0));
    sim.run(&mut |_| {}).unwrap();
    assert_eq!(coulomb(sim.plant_of(0).0.friction(0)), (10.0, 2.5));
}

/// The PWM steps follow the supply of the controller driving the robot: a controller put in with
/// a 12 V limit (the panel's "U max") quantises to 12 V/steps, not to the scene's 24 V/steps.
#[test]
fn pwm_steps_follow_a_new_controllers_voltage_limit() {
    use omnibot::control::VoltageScript;
    // 4.4 V rounds to 6 V in steps of 24/4 V, to 3 V in steps of 12/4 V.
    let scene = |volts: f64, pwm_steps: u32| {
        let text = format!(
            "Scene(duration_s: 1.0, robots: [(name: \"r\", realism: (pwm_steps: {pwm_steps}), \
             controller: VoltageScript(Piecewise([(at_s: 0.0, volts: ({volts}, {volts}, {volts}))])))])"
        );
        Scene::parse(&text, "pwm.ron").unwrap()
    };
    let turned = |sim: &mut Sim| {
        sim.run(&mut |_| {}).unwrap();
        sim.plant_of(0).0.state(0).pose.z
    };
    let at =
        |volts: f64| turned(&mut Sim::new(&scene(volts, 0), PlantChoice::Scene, None).unwrap());
    let mut sim = Sim::new(&scene(4.4, 4), PlantChoice::Scene, None).unwrap();
    assert_eq!(turned(&mut sim), at(6.0), "24 V supply: steps of 6 V");
    let mut sim = Sim::new(&scene(4.4, 4), PlantChoice::Scene, None).unwrap();
    let script = VoltageScript::Piecewise {
        steps: vec![(0.0, [4.4; 3])],
        limit_v: 12.0,
    };
    sim.set_controller("r", Box::new(script)).unwrap();
    assert_eq!(turned(&mut sim), at(3.0), "12 V supply: steps of 3 V");
}
