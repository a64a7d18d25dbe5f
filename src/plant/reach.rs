//! What a robot can do within its voltage limit, by model (4): the voltages a twist needs held
//! steady, and a hand-driving command scaled down to what the motors can deliver with room left for
//! the controller to correct errors. Used to keep keyboard driving feasible (a reference that runs
//! away from a saturated robot is not what the user asked for). Knows no controller.

use super::{AnalyticPlant, Friction};
use crate::reference::Limits;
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
        v_cmd * largest_fitting(1.0, 30, |s| peak(&(v_cmd * s)) <= steady)
    };
    // The voltages M·a needs on top of holding v_now, by law (8)'s map (Pᵀ)⁻¹·α⁻¹: braking
    // takes less than holding the speed (friction and back-EMF brake too), speeding up more.
    let pti = p_transpose_inverse(theta_rad, params.base_radius_m);
    let hold = steady_voltages(params, friction, theta_rad, &v_now);
    let push = pti * params.mass_matrix_diag().component_mul(&accel) / params.alpha_n_per_v;
    let fits = |s: f64| {
        (hold + push * s).amax() <= TOTAL_SHARE * limit || (push * s).amax() <= ACCEL_SHARE * limit
    };
    let a = if fits(1.0) {
        accel
    } else {
        accel * largest_fitting(1.0, 40, fits)
    };
    (v, a)
}

/// The largest x in [0, `hi`] for which `fits` holds, by `steps` bisections (`fits` must hold at
/// 0 and be monotone).
fn largest_fitting(hi: f64, steps: usize, fits: impl Fn(f64) -> bool) -> f64 {
    let (mut lo, mut hi) = (0.0, hi);
    for _ in 0..steps {
        let mid = 0.5 * (lo + hi);
        if fits(mid) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    lo
}

/// Share of the voltage limit a goal path's cruise may take: more than a hand-driven twist's (a
/// planned path asks no sudden changes), with a tenth left to correct errors.
pub const GOAL_SHARE: f64 = 0.85;

/// Limits for a goal path from `from` to `to` (poses) that the robot can follow at its mass and
/// friction: along the goal's own line in (x, y, θ), at every heading it passes, the fastest rate
/// whose holding needs `GOAL_SHARE` of the supply, and the acceleration that, at half that rate,
/// fits in `TOTAL_SHARE`. Goals the user clicks use them with [`Limits`]' cruise path: the
/// path then runs at what the motors can do in that direction, not at a scene's defaults.
pub fn goal_limits(params: &RobotParams, friction: Friction, from: Vec3, to: Vec3) -> Limits {
    let limit = params.voltage_limit_v;
    let turn = crate::robot::wrap_angle(to.z - from.z);
    let delta = Vec3::new(to.x - from.x, to.y - from.y, turn);
    let (d, a) = (delta.xy().norm(), turn.abs());
    if d == 0.0 && a == 0.0 {
        return Limits::default();
    }
    // Unit rate: the whole move in a second; headings sampled along the way.
    let headings: Vec<f64> = (0..=8)
        .map(|k| from.z + turn * f64::from(k) / 8.0)
        .collect();
    let need = |rate: f64, accel: f64| {
        headings
            .iter()
            .map(|&theta| {
                let hold = steady_voltages(params, friction, theta, &(delta * rate));
                let pti = p_transpose_inverse(theta, params.base_radius_m);
                let push = pti * params.mass_matrix_diag().component_mul(&(delta * accel))
                    / params.alpha_n_per_v;
                (hold + push).amax().max((hold - push).amax())
            })
            .fold(0.0, f64::max)
    };
    let rate = largest_fitting(1e3, 60, |r| need(r, 0.0) <= GOAL_SHARE * limit);
    let accel = largest_fitting(1e3, 60, |q| need(0.5 * rate, q) <= TOTAL_SHARE * limit);
    // A supply too weak for the friction still gets a crawl, which the law follows as it can.
    let floor = Limits {
        speed_mps: 0.01,
        accel_mps2: 0.01,
        turn_rate_rad_s: 0.02,
        turn_accel_rad_s2: 0.02,
    };
    let per = |x: f64, min: f64| if x > 0.0 { x.max(min) } else { f64::MAX };
    let cap = Limits::default();
    Limits {
        speed_mps: per(rate * d, floor.speed_mps).min(10.0 * cap.speed_mps),
        accel_mps2: per(accel * d, floor.accel_mps2).min(10.0 * cap.accel_mps2),
        turn_rate_rad_s: per(rate * a, floor.turn_rate_rad_s).min(10.0 * cap.turn_rate_rad_s),
        turn_accel_rad_s2: per(accel * a, floor.turn_accel_rad_s2)
            .min(10.0 * cap.turn_accel_rad_s2),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const COULOMB: Friction = Friction::Coulomb {
        wheel_n: 5.0,
        transverse_n: 5.0,
        smoothing_mps: 0.005,
    };

    /// A goal's limits: holding the cruise needs `GOAL_SHARE` of the supply in the goal's own
    /// direction (with its turn), and a weaker supply goes slower.
    #[test]
    fn goal_limits_are_what_the_motors_can_do_along_the_goal() {
        let p = RobotParams::PAPER;
        let (from, to) = (Vec3::new(0.0, 0.0, 0.3), Vec3::new(2.4, 0.5, 0.3));
        let l = goal_limits(&p, COULOMB, from, to);
        let dir = (to - from).xy().normalize();
        let cruise = Vec3::new(dir.x, dir.y, 0.0) * l.speed_mps;
        let u = steady_voltages(&p, COULOMB, 0.3, &cruise).amax();
        assert!((u - GOAL_SHARE * 24.0).abs() < 1e-3, "{u} V at {l:?}");
        assert!(l.accel_mps2 > 0.1, "{l:?}");
        let weak = RobotParams {
            voltage_limit_v: 12.0,
            ..p
        };
        assert!(goal_limits(&weak, COULOMB, from, to).speed_mps < 0.7 * l.speed_mps);
        // A goal that turns as it goes: the turn shares the supply.
        let turning = goal_limits(&p, COULOMB, from, Vec3::new(2.4, 0.5, 2.3));
        assert!(turning.speed_mps < l.speed_mps && turning.turn_rate_rad_s > 0.0);
    }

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
