//! The robot: its physical parameters, the kinematic matrix P(θ) of eq. (1) and the motor model of eq. (2).
//!
//! Owns the geometry conventions every other room relies on (see `docs/model.md`):
//! wheel i sits at body angle φ_i = (i−1)·120°, drives along the counter-clockwise tangent D_i and slides
//! freely along the radial roller axis t_i. Pure math; it knows nothing of plants, scenes or rendering.

use nalgebra::{Matrix3, Vector2, Vector3};
use serde::Serialize;

/// A 3-vector of f64: a pose (x, y, θ), a twist (ẋ, ẏ, θ̇), wheel voltages or forces.
pub type Vec3 = Vector3<f64>;
/// A 3×3 matrix of f64.
pub type Mat3 = Matrix3<f64>;

const SIN_60: f64 = 0.866_025_403_784_438_6;
const COS_60: f64 = 0.5;

/// Body angles φ_i of the three wheels (rad).
pub const WHEEL_ANGLES_RAD: [f64; 3] = [
    0.0,
    2.0 * std::f64::consts::FRAC_PI_3,
    4.0 * std::f64::consts::FRAC_PI_3,
];

/// Physical parameters of one Kiwi-drive robot. Defaults are the paper's (§4) with a ±24 V supply.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, serde::Deserialize)]
pub struct RobotParams {
    /// L: distance from the centre to each wheel (m).
    pub base_radius_m: f64,
    /// r: wheel radius (m).
    pub wheel_radius_m: f64,
    /// m: total mass (kg).
    pub mass_kg: f64,
    /// J: moment of inertia about the vertical axis (kg·m²).
    pub inertia_kg_m2: f64,
    /// α of eq. (2): force per volt (N/V).
    pub alpha_n_per_v: f64,
    /// β of eq. (2): back-EMF drag per unit rim speed (N·s/m).
    pub beta_n_s_per_m: f64,
    /// The motor drivers' supply limit |U_i| ≤ this (V).
    pub voltage_limit_v: f64,
}

impl Default for RobotParams {
    fn default() -> Self {
        Self::PAPER
    }
}

impl RobotParams {
    /// The values of the paper's experiments (§4).
    pub const PAPER: RobotParams = RobotParams {
        base_radius_m: 0.23,
        wheel_radius_m: 0.058,
        mass_kg: 35.0,
        inertia_kg_m2: 10.0,
        alpha_n_per_v: 0.757,
        beta_n_s_per_m: 25.74,
        voltage_limit_v: 24.0,
    };

    /// M = diag(m, m, J) of model (4).
    pub fn mass_matrix_diag(&self) -> Vec3 {
        Vec3::new(self.mass_kg, self.mass_kg, self.inertia_kg_m2)
    }

    /// B = β·PᵀP = diag(1.5β, 1.5β, 3L²β) of model (4).
    pub fn damping_diag(&self) -> Vec3 {
        let b = self.beta_n_s_per_m;
        let l = self.base_radius_m;
        Vec3::new(1.5 * b, 1.5 * b, 3.0 * l * l * b)
    }

    /// Motor model (2) without friction: F_i = α·U_i − β·V_i (N) for voltage `u_v` and rim speed `v_mps`.
    pub fn motor_force_n(&self, u_v: f64, v_mps: f64) -> f64 {
        self.alpha_n_per_v * u_v - self.beta_n_s_per_m * v_mps
    }
}

/// P(θ) of eq. (1): rim speeds V = P(θ)·Ż. Row i is [(R(θ)·D_i)ᵀ, L].
#[inline]
pub fn p_matrix(theta_rad: f64, base_radius_m: f64) -> Mat3 {
    let (s, c) = crate::fastmath::sin_cos(theta_rad);
    let l = base_radius_m;
    // sin/cos(π/3 ∓ θ) by the angle-sum formulas: one sin_cos per call.
    let s_m = SIN_60 * c - COS_60 * s; // sin(π/3 − θ)
    let c_m = COS_60 * c + SIN_60 * s; // cos(π/3 − θ)
    let s_p = SIN_60 * c + COS_60 * s; // sin(π/3 + θ)
    let c_p = COS_60 * c - SIN_60 * s; // cos(π/3 + θ)
    Mat3::new(-s, c, l, -s_m, -c_m, l, s_p, -c_p, l)
}

/// P⁻¹(θ) = diag(2/3, 2/3, 1/(3L²))·Pᵀ(θ) (docs/model.md; matches the paper's printed inverse).
pub fn p_inverse(theta_rad: f64, base_radius_m: f64) -> Mat3 {
    let l = base_radius_m;
    Mat3::from_diagonal(&Vec3::new(2.0 / 3.0, 2.0 / 3.0, 1.0 / (3.0 * l * l)))
        * p_matrix(theta_rad, l).transpose()
}

/// (Pᵀ(θ))⁻¹ = P(θ)·diag(2/3, 2/3, 1/(3L²)), used by control law (8).
#[inline]
pub fn p_transpose_inverse(theta_rad: f64, base_radius_m: f64) -> Mat3 {
    let l = base_radius_m;
    let mut m = p_matrix(theta_rad, l);
    m.column_mut(0).scale_mut(2.0 / 3.0);
    m.column_mut(1).scale_mut(2.0 / 3.0);
    m.column_mut(2).scale_mut(1.0 / (3.0 * l * l));
    m
}

/// D_i: wheel i's driving direction in the body frame (eq. 3a).
pub fn drive_direction_body(wheel: usize) -> Vector2<f64> {
    match wheel {
        0 => Vector2::new(0.0, 1.0),
        1 => Vector2::new(-SIN_60, -COS_60),
        _ => Vector2::new(SIN_60, -COS_60),
    }
}

/// R(θ)·D_i: wheel i's driving direction in the world.
pub fn drive_direction_world(theta_rad: f64, wheel: usize) -> Vector2<f64> {
    rotate(theta_rad, drive_direction_body(wheel))
}

/// t_i = (cos(θ+φ_i), sin(θ+φ_i)): wheel i's roller (free-sliding, radial) axis in the world.
pub fn roller_axis_world(theta_rad: f64, wheel: usize) -> Vector2<f64> {
    let (s, c) = (theta_rad + WHEEL_ANGLES_RAD[wheel]).sin_cos();
    Vector2::new(c, s)
}

/// R(θ)·v.
pub fn rotate(theta_rad: f64, v: Vector2<f64>) -> Vector2<f64> {
    let (s, c) = theta_rad.sin_cos();
    Vector2::new(c * v.x - s * v.y, s * v.x + c * v.y)
}

/// Wraps an angle to (−π, π].
#[inline]
pub fn wrap_angle(a_rad: f64) -> f64 {
    use std::f64::consts::{PI, TAU};
    if a_rad > -PI && a_rad <= PI {
        return a_rad; // the common case, and `round` is a library call on baseline x86-64
    }
    let w = a_rad - TAU * (a_rad / TAU).round();
    if w <= -PI {
        w + TAU
    } else if w > PI {
        w - TAU
    } else {
        w
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrap_angle_lands_in_half_open_interval() {
        use std::f64::consts::PI;
        assert_eq!(wrap_angle(PI), PI);
        assert_eq!(wrap_angle(-PI), PI);
        assert!((wrap_angle(3.0 * PI / 2.0) + PI / 2.0).abs() < 1e-12);
        assert!((wrap_angle(-7.0 * PI) - PI).abs() < 1e-9);
        assert!((wrap_angle(0.1 + 20.0 * PI) - 0.1).abs() < 1e-9);
    }
}
