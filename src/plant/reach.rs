//! What a robot can do within its voltage limit, by model (4): the voltages a twist needs held
//! steady, and a hand-driving command scaled down to what the motors can deliver with room left for
//! the controller to correct errors. Used to keep keyboard driving feasible (a reference that runs
//! away from a saturated robot is not what the user asked for). Knows no controller.

use super::{AnalyticPlant, Friction};
use crate::robot::{RobotParams, Vec3, p_transpose_inverse};

/// Share of the voltage limit a steady hand-driven twist may use.
pub const STEADY_SHARE: f64 = 0.75;
/// Share of the voltage limit the steady twist and the acceleration may use together; the rest is
/// the controller's, to correct errors.
pub const TOTAL_SHARE: f64 = 0.9;
/// Share the acceleration may always use, however fast the robot already goes.
pub const ACCEL_SHARE: f64 = 0.15;

/// U such that model (4) holds twist `twist` (world frame) steady at heading `theta_rad`:
/// α·Pᵀ·U = B·Ż + f̄(Ż), i.e. U = (Pᵀ)⁻¹·(−M·Ż₂(U = 0))/α.
pub fn steady_voltages(
    params: &RobotParams,
    friction: Friction,
    theta_rad: f64,
    twist: &Vec3,
) -> Vec3 {
    let pose = Vec3::new(0.0, 0.0, theta_rad);
    let free = AnalyticPlant::acceleration(params, friction, &pose, twist, &Vec3::zeros());
    let force = -params.mass_matrix_diag().component_mul(&free);
    p_transpose_inverse(theta_rad, params.base_radius_m) * force / params.alpha_n_per_v
}

/// `v_cmd` (world twist) scaled so that holding it needs at most `STEADY_SHARE` of the voltage
/// limit, and the acceleration `accel` (world, the one about to be asked at twist `v_now`) scaled
/// so that it needs what holding `v_now` leaves of `TOTAL_SHARE` (at least `ACCEL_SHARE`); both
/// keep their direction.
pub fn feasible_drive(
    params: &RobotParams,
    friction: Friction,
    theta_rad: f64,
    v_cmd: Vec3,
    v_now: Vec3,
    accel: Vec3,
) -> (Vec3, Vec3) {
    let limit = params.voltage_limit_v;
    let peak = |v: &Vec3| steady_voltages(params, friction, theta_rad, v).amax();
    let steady = STEADY_SHARE * limit;
    let v = if v_cmd == Vec3::zeros() || peak(&v_cmd) <= steady {
        v_cmd
    } else {
        // Coulomb friction makes the need non-linear in the speed: bisect the scale.
        let (mut lo, mut hi) = (0.0, 1.0);
        for _ in 0..30 {
            let mid = 0.5 * (lo + hi);
            if peak(&(v_cmd * mid)) <= steady {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        v_cmd * lo
    };
    // The voltages M·a alone needs, by law (8)'s map (Pᵀ)⁻¹·α⁻¹.
    let pti = p_transpose_inverse(theta_rad, params.base_radius_m);
    let need =
        (pti * params.mass_matrix_diag().component_mul(&accel) / params.alpha_n_per_v).amax();
    let budget = (TOTAL_SHARE * limit - peak(&v_now)).max(ACCEL_SHARE * limit);
    let a = if need > budget {
        accel * (budget / need)
    } else {
        accel
    };
    (v, a)
}

#[cfg(test)]
mod tests {
    use super::*;

    const COULOMB: Friction = Friction::Coulomb {
        wheel_n: 5.0,
        transverse_n: 5.0,
        smoothing_mps: 0.005,
    };

    #[test]
    fn steady_voltages_hold_the_twist_in_model_4() {
        let p = RobotParams::PAPER;
        let twist = Vec3::new(0.12, -0.05, 0.3);
        let u = steady_voltages(&p, COULOMB, 0.7, &twist);
        let acc = AnalyticPlant::acceleration(&p, COULOMB, &Vec3::new(1.0, 2.0, 0.7), &twist, &u);
        assert!(acc.amax() < 1e-12, "{acc:?}");
    }

    #[test]
    fn feasible_drive_keeps_the_voltage_share_and_direction() {
        let p = RobotParams::PAPER;
        let ask = Vec3::new(-0.3, 0.0, 0.8);
        // Already at the ask's speed: the acceleration gets the least share.
        let (v, a) = feasible_drive(&p, COULOMB, 1.6, ask, ask, Vec3::new(0.5, 0.5, 1.5));
        let need = steady_voltages(&p, COULOMB, 1.6, &v).amax();
        assert!(
            need <= STEADY_SHARE * p.voltage_limit_v + 1e-6
                && need > 0.99 * STEADY_SHARE * p.voltage_limit_v,
            "{need}"
        );
        // Same direction, shorter.
        assert!((v.normalize() - ask.normalize()).amax() < 1e-12 && v.norm() < ask.norm());
        assert!(a.x < 0.5 && a.z < 1.5 && (a.x / a.z - 0.5 / 1.5).abs() < 1e-12);
        let pti = p_transpose_inverse(1.6, p.base_radius_m);
        let need = (pti * p.mass_matrix_diag().component_mul(&a) / p.alpha_n_per_v).amax();
        assert!(
            (need - ACCEL_SHARE * p.voltage_limit_v).abs() < 1e-9,
            "{need}"
        );
        // A gentle ask is left alone.
        let slow = Vec3::new(0.02, 0.0, 0.0);
        let gentle = Vec3::new(0.01, 0.01, 0.01);
        assert_eq!(
            feasible_drive(&p, Friction::None, 0.0, slow, Vec3::zeros(), gentle),
            (slow, gentle)
        );
    }
}
