//! The geometry of eq. (1)–(3) as docs/model.md states it.

use nalgebra::Vector2;
use omnibot::robot::{
    Mat3, RobotParams, Vec3, drive_direction_world, p_inverse, p_matrix, p_transpose_inverse,
};

fn thetas() -> impl Iterator<Item = f64> {
    (0..2000).map(|k| -13.0 + k as f64 * 0.013_37)
}

#[test]
fn p_times_p_inverse_is_identity_for_every_heading() {
    let l = RobotParams::PAPER.base_radius_m;
    for th in thetas() {
        let e = p_matrix(th, l) * p_inverse(th, l) - Mat3::identity();
        assert!(e.abs().max() < 1e-12, "θ = {th}: {e}");
        let e = p_transpose_inverse(th, l) * p_matrix(th, l).transpose() - Mat3::identity();
        assert!(e.abs().max() < 1e-12, "θ = {th}: {e}");
    }
}

#[test]
fn p_transpose_p_is_diag_three_halves_three_halves_three_l_squared() {
    let l = RobotParams::PAPER.base_radius_m;
    let want = Mat3::from_diagonal(&Vec3::new(1.5, 1.5, 3.0 * l * l));
    for th in thetas() {
        let p = p_matrix(th, l);
        assert!((p.transpose() * p - want).abs().max() < 1e-12, "θ = {th}");
    }
}

#[test]
fn wheel_forces_sum_to_the_xy_part_of_p_transpose_f() {
    let l = RobotParams::PAPER.base_radius_m;
    for (k, th) in thetas().enumerate() {
        let f = Vec3::new(
            (k as f64 * 0.7).sin() * 10.0,
            -3.0 + k as f64 * 0.001,
            (k as f64 * 0.3).cos() * 7.0,
        );
        let sum: Vector2<f64> = (0..3).map(|i| drive_direction_world(th, i) * f[i]).sum();
        let pt = p_matrix(th, l).transpose() * f;
        assert!((sum - pt.xy()).norm() < 1e-12, "θ = {th}");
        // The third row is the torque L·ΣF_i (3a).
        assert!((pt[2] - l * f.sum()).abs() < 1e-12);
    }
}

#[test]
fn p_matches_the_paper_printed_matrix() {
    use std::f64::consts::FRAC_PI_3;
    let l = 0.23;
    for th in thetas() {
        let printed = Mat3::new(
            -th.sin(),
            th.cos(),
            l,
            -(FRAC_PI_3 - th).sin(),
            -(FRAC_PI_3 - th).cos(),
            l,
            (FRAC_PI_3 + th).sin(),
            -(FRAC_PI_3 + th).cos(),
            l,
        );
        assert!((p_matrix(th, l) - printed).abs().max() < 1e-12);
    }
}

#[test]
fn motor_model_is_alpha_u_minus_beta_v() {
    let p = RobotParams::PAPER;
    assert_eq!(p.motor_force_n(24.0, 0.0), 0.757 * 24.0);
    assert!((p.motor_force_n(24.0, 0.5) - (0.757 * 24.0 - 25.74 * 0.5)).abs() < 1e-12);
    assert_eq!(
        p.damping_diag(),
        Vec3::new(1.5 * 25.74, 1.5 * 25.74, 3.0 * 0.23 * 0.23 * 25.74)
    );
}
