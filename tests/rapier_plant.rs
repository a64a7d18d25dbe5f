//! The Rapier plant moves like an omni robot: kinematics, agreement with model (4), riding height.

use omnibot::plant::{AnalyticPlant, Friction, Plant, RapierPlant, RapierSettings, RobotState};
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
    plant.set_voltages(0, u);
    for _ in 0..(seconds / 1e-3).round() as usize {
        plant.step(1e-3).unwrap();
    }
    plant.state(0)
}

#[test]
fn contact_wheels_move_the_chassis_at_the_commanded_twist() {
    for twist in [
        Vec3::new(0.2, 0.0, 0.0),
        Vec3::new(0.0, 0.2, 0.0),
        Vec3::new(0.12, -0.1, 0.0),
        Vec3::new(0.0, 0.0, 0.5),
    ] {
        let mut plant = rapier(RapierSettings::default());
        let s = run(&mut plant, voltages_for(twist), 15.0);
        let got = s.twist;
        eprintln!(
            "want {:?} got {:?} pose {:?} height {}",
            twist.as_slice(),
            got.as_slice(),
            s.pose.as_slice(),
            plant.chassis_height_m(0).unwrap()
        );
        if twist.z == 0.0 {
            assert!(
                (got.xy() - twist.xy()).norm() <= 0.02 * twist.xy().norm(),
                "{twist:?}: {got:?}"
            );
            assert!(
                s.pose.z.abs() <= 1f64.to_radians(),
                "heading drifted {} rad",
                s.pose.z
            );
        } else {
            assert!(
                (got.z - twist.z).abs() <= 0.02 * twist.z.abs(),
                "{twist:?}: {got:?}"
            );
            assert!(
                s.pose.xy().norm() < 0.01,
                "the centre wandered to {:?}",
                s.pose
            );
        }
    }
}
