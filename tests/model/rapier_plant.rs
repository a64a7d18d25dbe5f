//! The Rapier plant moves like an omni robot: kinematics, agreement with model (4), riding height.

use omnibot::plant::{
    AnalyticPlant, Friction, Plant, ROLLERS_DT_S, RapierPlant, RapierSettings, RobotState,
    WheelModel, Zone,
};
use omnibot::robot::{RobotParams, Vec3, p_matrix};

/// Constant voltages whose frictionless steady state is the twist `body_twist` (body frame at θ = 0):
/// α·U = β·V with V = P(0)·Ż.
fn voltages_for(body_twist: Vec3) -> [f64; 3] {
    let p = RobotParams::PAPER;
    let v = p_matrix(0.0, p.base_radius_m) * body_twist;
    (v * (p.beta_n_s_per_m / p.alpha_n_per_v)).into()
}

fn rapier(settings: RapierSettings) -> RapierPlant {
    RapierPlant::new(
        settings,
        1e-3,
        [(RobotParams::PAPER, Friction::None, RobotState::default())],
    )
}

fn run(plant: &mut dyn Plant, u: [f64; 3], seconds: f64) -> RobotState {
    run_dt(plant, u, seconds, 1e-3)
}

fn run_dt(plant: &mut dyn Plant, u: [f64; 3], seconds: f64, dt: f64) -> RobotState {
    plant.set_voltages(0, u);
    for _ in 0..(seconds / dt).round() as usize {
        plant.step(dt).unwrap();
    }
    plant.state(0)
}

#[test]
fn contact_wheels_move_the_chassis_at_the_commanded_twist() {
    commanded_twists_are_met(
        WheelModel::Contact,
        1e-3,
        Tolerance {
            speed: 0.02,
            heading_rad: 1f64.to_radians(),
            wander_m: 0.01,
        },
    );
}

/// The figures: 2 % and 1°, for the roller wheels too (measured: within 0.38 % and 0.056°;
/// the rotation's centre moves 0.2 mm). Slow twists (2 cm/s) are where jammed rollers showed.
#[test]
fn roller_wheels_move_the_chassis_at_the_commanded_twist_and_the_rollers_turn() {
    commanded_twists_are_met(
        WheelModel::Rollers,
        ROLLERS_DT_S,
        Tolerance {
            speed: 0.02,
            heading_rad: 1f64.to_radians(),
            wander_m: 0.01,
        },
    );
    // Strafing along the first wheel's hub axis (x at θ = 0) rolls that wheel on its rollers.
    let mut plant = RapierPlant::new(
        RapierSettings {
            wheels: WheelModel::Rollers,
            ..RapierSettings::default()
        },
        ROLLERS_DT_S,
        [(RobotParams::PAPER, Friction::None, RobotState::default())],
    );
    run_dt(
        &mut plant,
        voltages_for(Vec3::new(0.2, 0.0, 0.0)),
        3.0,
        ROLLERS_DT_S,
    );
    let spin = plant
        .roller_rates_rad_s(0, 0)
        .iter()
        .fold(0.0f64, |m, w| m.max(w.abs()));
    // 0.2 m/s over a roller of about 29 mm radius: several rad/s.
    assert!(
        spin > 2.0,
        "the rollers of wheel 1 spin at most {spin} rad/s"
    );
    assert!(plant.roller_rates_rad_s(0, 0).len() == 8);
    // And their angles, for drawing: three wheels of eight rollers, the first wheel's having turned.
    let angles = plant.looks().robots[0].roller_angles_rad.clone();
    assert_eq!(
        angles.iter().map(Vec::len).collect::<Vec<_>>(),
        vec![8, 8, 8]
    );
    assert!(angles[0].iter().any(|a| a.abs() > 1.0), "{:?}", angles[0]);
}

#[test]
fn roller_wheels_slip_on_an_ice_zone_and_grip_outside_it() {
    // Full voltage for a sideways start asks ~0.8 m/s² of the robot; ice (μ = 0.05) gives at most
    // μ·g = 0.49 m/s², so the wheels spin faster than the chassis moves.
    let ice = Zone {
        min_m: [-1.0, -1.0],
        max_m: [1.0, 1.0],
        mu: 0.05,
    };
    let u = {
        let v = voltages_for(Vec3::new(0.0, 0.2, 0.0));
        let k = 24.0 / v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        v.map(|x| x * k)
    };
    let mut speeds = Vec::new();
    for zones in [vec![], vec![ice]] {
        let mut plant = RapierPlant::new(
            RapierSettings {
                wheels: WheelModel::Rollers,
                zones,
                ..RapierSettings::default()
            },
            ROLLERS_DT_S,
            [(RobotParams::PAPER, Friction::None, RobotState::default())],
        );
        let s = run_dt(&mut plant, u, 0.4, ROLLERS_DT_S);
        // Rim speed of the first wheel (its rolling direction is y at θ = 0) against the chassis.
        let rim = {
            let before = plant.wheel_angles_rad(0)[0];
            plant.step(ROLLERS_DT_S).unwrap();
            (plant.wheel_angles_rad(0)[0] - before) / ROLLERS_DT_S
                * RobotParams::PAPER.wheel_radius_m
        };
        speeds.push((s.twist.y, rim));
    }
    let ((grip_v, grip_rim), (ice_v, ice_rim)) = (speeds[0], speeds[1]);
    assert!(
        (grip_rim - grip_v).abs() < 0.02 * grip_v,
        "on the ground the wheel rolls: rim {grip_rim} m/s, chassis {grip_v} m/s"
    );
    assert!(
        ice_v <= 0.05 * 9.81 * 0.4 * 1.05,
        "on ice the chassis gains at most μ·g·t: {ice_v} m/s"
    );
    assert!(
        ice_rim > 1.5 * ice_v,
        "on ice the wheel spins: rim {ice_rim} m/s, chassis {ice_v} m/s"
    );
}

struct Tolerance {
    speed: f64,
    heading_rad: f64,
    wander_m: f64,
}

fn commanded_twists_are_met(wheels: WheelModel, dt: f64, tol: Tolerance) {
    for twist in [
        Vec3::new(0.2, 0.0, 0.0),
        Vec3::new(0.0, 0.2, 0.0),
        Vec3::new(0.12, -0.1, 0.0),
        Vec3::new(0.0, 0.0, 0.5),
        Vec3::new(0.02, 0.0, 0.0),
        Vec3::new(0.0, -0.02, 0.0),
        Vec3::new(0.0, 0.0, -0.05),
    ] {
        let settings = RapierSettings {
            wheels,
            ..RapierSettings::default()
        };
        let mut plant = RapierPlant::new(
            settings,
            dt,
            [(RobotParams::PAPER, Friction::None, RobotState::default())],
        );
        let s = run_dt(&mut plant, voltages_for(twist), 15.0, dt);
        let got = s.twist;
        eprintln!(
            "{wheels:?} {:?}: got {:?}, speed off by {:.3} %, heading {:.4}°, centre at {:.2} mm",
            twist.as_slice(),
            got.as_slice(),
            100.0 * (got - twist).norm() / twist.norm(),
            s.pose.z.to_degrees(),
            1e3 * s.pose.xy().norm()
        );
        if twist.z == 0.0 {
            assert!(
                (got.xy() - twist.xy()).norm() <= tol.speed * twist.xy().norm(),
                "{wheels:?} {twist:?}: {got:?}"
            );
            assert!(
                s.pose.z.abs() <= tol.heading_rad,
                "{wheels:?} {twist:?}: heading drifted {} rad",
                s.pose.z
            );
        } else {
            assert!(
                (got.z - twist.z).abs() <= tol.speed * twist.z.abs(),
                "{wheels:?} {twist:?}: {got:?}"
            );
            assert!(
                s.pose.xy().norm() < tol.wander_m,
                "{wheels:?}: the centre wandered to {:?}",
                s.pose
            );
        }
    }
}

#[test]
fn open_loop_sines_agree_with_model_4() {
    use omnibot::control::{ControlInput, Controller, Sine, VoltageScript};
    use omnibot::reference::RefSample;
    let sine = |amplitude_v, frequency_hz, phase_rad| Sine {
        amplitude_v,
        frequency_hz,
        phase_rad,
        offset_v: 0.0,
    };
    let mut script = VoltageScript::Sines {
        wheels: [
            sine(20.0, 0.15, 0.0),
            sine(16.0, 0.25, 1.0),
            sine(22.0, 0.1, 2.0),
        ],
        limit_v: 24.0,
    };
    // High grip, low roller friction: 0.2 N across the rollers, nothing along the rolling direction.
    let friction = Friction::Coulomb {
        wheel_n: 0.0,
        transverse_n: 0.2,
        smoothing_mps: 0.005,
    };
    let start = RobotState {
        pose: Vec3::new(0.5, -0.3, 0.4),
        twist: Vec3::zeros(),
    };
    let mut analytic = AnalyticPlant::new([(RobotParams::PAPER, friction, start)]);
    let rapier = |wheels| {
        let settings = RapierSettings {
            wheels,
            ground_mu: 2.0,
            ..RapierSettings::default()
        };
        RapierPlant::new(settings, 1e-3, [(RobotParams::PAPER, friction, start)])
    };
    assert_eq!(
        ROLLERS_DT_S, 1e-3,
        "both wheel models run at the script's step"
    );
    let (mut contact, mut rollers) = (rapier(WheelModel::Contact), rapier(WheelModel::Rollers));
    for n in 0..5000 {
        let t = n as f64 * 1e-3;
        let input = ControlInput {
            t_s: t,
            dt_s: 1e-3,
            pose: Vec3::zeros(),
            twist: Vec3::zeros(),
            reference: RefSample::hold(Vec3::zeros()),
        };
        let u = script.update(&input).applied_v;
        for plant in [&mut analytic as &mut dyn Plant, &mut contact, &mut rollers] {
            plant.set_voltages(0, u);
            plant.step(1e-3).unwrap();
        }
    }
    let a = analytic.state(0).pose;
    let moved = (a.xy() - start.pose.xy()).norm();
    assert!(moved > 0.2, "the script should move the robot: {moved} m");
    for (name, plant) in [("contact", &contact), ("rollers", &rollers)] {
        let r = plant.state(0).pose;
        let (dp, dth) = ((a.xy() - r.xy()).norm(), (a.z - r.z).abs());
        eprintln!("{name}: analytic {a:?}, rapier {r:?}: {dp} m, {dth} rad apart after {moved} m");
        assert!(
            dp <= 0.03 && dth <= 3f64.to_radians(),
            "{name}: analytic {a:?} vs rapier {r:?}"
        );
    }
}

#[test]
fn the_chassis_rides_at_the_wheel_radius() {
    let mut plant = rapier(RapierSettings::default());
    let s = run(&mut plant, voltages_for(Vec3::new(0.1, 0.1, 0.3)), 3.0);
    let z = plant.chassis_height_m(0).unwrap();
    assert!(
        (z - RobotParams::PAPER.wheel_radius_m).abs() < 1e-3,
        "height {z} m"
    );
    assert!(s.pose.z > 0.3, "it turned");
}

/// Sum of the contact forces on the robot (N).
fn total_contact_force(plant: &dyn Plant) -> [f64; 3] {
    plant
        .looks()
        .contacts
        .iter()
        .fold([0.0; 3], |s, c| [0, 1, 2].map(|k| s[k] + c.force_n[k]))
}

#[test]
fn contact_forces_carry_the_weight_and_push_the_robot_where_it_accelerates() {
    for wheels in [WheelModel::Contact, WheelModel::Rollers] {
        let dt = if wheels == WheelModel::Rollers {
            ROLLERS_DT_S
        } else {
            1e-3
        };
        let mut plant = RapierPlant::new(
            RapierSettings {
                wheels,
                ..Default::default()
            },
            dt,
            [(RobotParams::PAPER, Friction::None, RobotState::default())],
        );
        run_dt(&mut plant, [0.0; 3], 0.5, dt);
        let weight = RobotParams::PAPER.mass_kg * 9.81;
        let f = total_contact_force(&plant);
        assert!(
            plant.looks().contacts.len() >= 3,
            "{wheels:?}: {:?}",
            plant.looks().contacts
        );
        assert!(
            (f[2] - weight).abs() < 0.03 * weight,
            "{wheels:?}: {f:?} against {weight} N"
        );
        assert!(
            f[0].abs() < 2.0 && f[1].abs() < 2.0,
            "{wheels:?} at rest: {f:?}"
        );
        // Wheel 0 drives along +y at θ = 0: a push from the ground along +y while speeding up.
        let u = voltages_for(Vec3::new(0.0, 0.3, 0.0));
        plant.set_voltages(0, u);
        let (mut fy, mut n) = (0.0, 0);
        let v0 = plant.state(0).twist.y;
        for _ in 0..(0.1 / dt).round() as usize {
            plant.step(dt).unwrap();
            fy += total_contact_force(&plant)[1];
            n += 1;
        }
        let ma = RobotParams::PAPER.mass_kg * (plant.state(0).twist.y - v0) / 0.1;
        let mean = fy / f64::from(n);
        assert!(
            ma > 5.0 && (mean - ma).abs() < 0.2 * ma,
            "{wheels:?}: mean {mean} N, m·a {ma} N"
        );
    }
}

#[test]
fn analytic_wheel_forces_sum_to_mass_times_acceleration() {
    let friction = Friction::Coulomb {
        wheel_n: 5.0,
        transverse_n: 4.0,
        smoothing_mps: 0.005,
    };
    let p = RobotParams::PAPER;
    let mut plant = AnalyticPlant::new([(p, friction, RobotState::default())]);
    let u = [12.0, -3.0, 5.0];
    run(&mut plant, u, 0.3);
    let s = plant.state(0);
    let acc = AnalyticPlant::acceleration(&p, friction, &s.pose, &s.twist, &Vec3::from(u));
    let f = total_contact_force(&plant);
    assert!(
        (f[0] - p.mass_kg * acc.x).abs() < 1e-9 && (f[1] - p.mass_kg * acc.y).abs() < 1e-9,
        "{f:?} vs {acc:?}"
    );
    assert!((f[2] - p.mass_kg * 9.81).abs() < 1e-9);
}
