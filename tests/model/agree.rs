//! The Rapier plants move like model (4) open loop, under friction: the same voltage scripts on
//! the analytic plant and on both Rapier wheel models, each twist component's RMS difference
//! relative to its RMS (`omnibot::agree`). Closed loop the controller would hide a difference.

use omnibot::agree::{Agreement, agree};
use omnibot::scene::Scene;

/// A one-robot scene on Rapier with grip μ = 2, friction F_W / F_T and a script, from heading θ₀.
fn scene(wheel_n: f64, transverse_n: f64, script: &str, theta: f64) -> Scene {
    let text = format!(
        "Scene(plant: Rapier(wheels: Contact, ground_mu: 2.0, \
         friction: Coulomb(wheel_n: {wheel_n}, transverse_n: {transverse_n}, smoothing_mps: 0.005)), \
         duration_s: 8.0, robots: [(start: (x: -0.4, y: 0.2, theta: {theta}), \
         controller: VoltageScript({script}))])"
    );
    Scene::parse(&text, "test.ron").unwrap()
}

/// Sines the other tests do not use: faster, with offsets, so each wheel reverses a few times.
const SINES: &str = "Sines((amplitude_v: 20.0, frequency_hz: 0.5, offset_v: 3.0), \
                     (amplitude_v: 18.0, frequency_hz: 0.35, phase_rad: 2.5), \
                     (amplitude_v: 22.0, frequency_hz: 0.8, phase_rad: 0.3, offset_v: -2.0))";
/// Steps of 10–16 V in every direction, each held 2 s.
const STEPS: &str = "Piecewise([(at_s: 0.0, volts: (16.0, -10.0, 11.0)), \
                     (at_s: 2.0, volts: (-12.0, 14.0, 10.0)), (at_s: 4.0, volts: (11.0, 13.0, -16.0)), \
                     (at_s: 6.0, volts: (-10.0, -15.0, 12.0))])";

fn check(a: &Agreement, contact_pct: f64, rollers_pct: f64, what: &str) {
    eprintln!("{what}\n{}", a.table());
    for r in &a.rows {
        let [vx, vy, w] = r.model_rms;
        assert!(
            vx.hypot(vy) > 0.03 && w > 0.03,
            "{what}: the script should move and turn the robot: RMS {:?}",
            r.model_rms
        );
    }
    assert!(
        a.worst_pct("contact") <= contact_pct,
        "{what}: contact wheels {:.2} % off model (4)",
        a.worst_pct("contact")
    );
    assert!(
        a.worst_pct("rollers") <= rollers_pct,
        "{what}: roller wheels {:.2} % off model (4)",
        a.worst_pct("rollers")
    );
}

/// The shipped friction (5 N each way), and the rolling friction alone, which on roller wheels
/// once chattered the hubs and moved the robot 14 % off the model.
#[test]
fn open_loop_sines_under_rolling_and_roller_friction_agree_with_model_4() {
    for (fw, ft, theta) in [(5.0, 5.0, 0.0), (5.0, 0.5, 2.1), (1.0, 3.0, -1.2)] {
        let a = agree(&scene(fw, ft, SINES, theta), None).unwrap();
        check(
            &a,
            1.5,
            2.5,
            &format!("sines, F_W {fw} N, F_T {ft} N, θ₀ {theta}"),
        );
    }
}

/// Steps, where the wheels stop and reverse at once: a sticking friction held them where the
/// model's tanh lets them creep (17 % off on contact wheels, 62 % on rollers at 4 N).
#[test]
fn open_loop_voltage_steps_under_friction_agree_with_model_4() {
    for (fw, ft, theta) in [(4.0, 4.0, 0.7), (0.5, 2.0, -2.5)] {
        let a = agree(&scene(fw, ft, STEPS, theta), None).unwrap();
        check(
            &a,
            1.5,
            2.5,
            &format!("steps, F_W {fw} N, F_T {ft} N, θ₀ {theta}"),
        );
    }
}

/// Creeping at a few v_s against F_T, where the motors barely beat the friction: a spin that leaves
/// the unpowered wheel wherever it stops (at a roller hand-over, now and then), then a strafe whose
/// speed is the small difference of two large forces. With F_T on the roller under the load of the
/// last step, and one solver substep, roller wheels slid at twice the model's speed for 0.4 s at a
/// time (26 % off at 4 / 5 N), and contact wheels were 2.6 % off in slow steps.
#[test]
fn creeping_against_the_roller_friction_agrees_with_model_4() {
    const CREEP: &str = "Piecewise([(at_s: 0.0, volts: (7.0, 7.0, 7.0)), \
                         (at_s: 1.5, volts: (0.0, 9.0, -9.0)), (at_s: 4.0, volts: (-5.0, 9.0, -4.0)), \
                         (at_s: 6.0, volts: (0.0, 0.0, 0.0))])";
    for (fw, ft, theta) in [(4.0, 5.0, 2.0), (0.0, 5.0, -0.6), (3.0, 4.0, 0.9)] {
        let what = format!("creep, F_W {fw} N, F_T {ft} N, θ₀ {theta}");
        let a = agree(&scene(fw, ft, CREEP, theta), None).unwrap();
        eprintln!("{what}\n{}", a.table());
        for r in &a.rows {
            let [vx, vy, _] = r.model_rms;
            assert!(
                vx.hypot(vy) > 0.002,
                "{what}: the robot should creep: RMS {:?}",
                r.model_rms
            );
        }
        for (plant, most) in [("contact", 1.5), ("rollers", 2.5)] {
            let worst = a.worst_pct(plant);
            assert!(
                worst <= most,
                "{what}: {plant} wheels {worst:.2} % off model (4)"
            );
        }
    }
}

/// A scene without a voltage script gets the default sines, for every robot.
#[test]
fn robots_without_a_script_get_the_default_exciting_sines() {
    let scene = Scene::load(std::path::Path::new("assets/scenes/adaptation.ron")).unwrap();
    let a = agree(&scene, Some(4.0)).unwrap();
    assert_eq!(a.scripts, ["default sines", "default sines"]);
    assert_eq!(a.rows.len(), 4, "two robots on two Rapier plants");
    check(&a, 1.5, 2.5, "adaptation.ron, default sines");
}
