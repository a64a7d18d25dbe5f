//! The Lyapunov function V2 of (10) along the closed loop of (4) and (8), (12)–(14): frictionless,
//! unsaturated, exact sign — the setting of the paper's proof — it must never increase.

use nalgebra::Vector2;
use omnibot::control::{
    AdaptOptions, AntiWindup, Backstepping, ControlInput, Controller, Estimates, Gains, Saturation,
    SignMode,
};
use omnibot::plant::{AnalyticPlant, Friction, Plant, RobotState};
use omnibot::reference::{Heading, Reference};
use omnibot::robot::{RobotParams, Vec3};

fn v2(
    p: &RobotParams,
    gains: &Gains,
    opts: &AdaptOptions,
    ze: &Vec3,
    eta: &Vec3,
    est: &Estimates,
    k_max: f64,
) -> f64 {
    let m = p.mass_matrix_diag();
    let mut v = 0.0;
    for i in 0..3 {
        v +=
            0.5 * ze[i] * m[i] * gains.k_p[i] * gains.k_p[i] * ze[i] + 0.5 * eta[i] * m[i] * eta[i];
    }
    let (mt, jt, kt) = (
        p.mass_kg - est.m_hat_kg,
        p.inertia_kg_m2 - est.j_hat_kg_m2,
        k_max - est.k_hat_n,
    );
    v + mt * mt / (2.0 * opts.lambda_m)
        + jt * jt / (2.0 * opts.lambda_j)
        + kt * kt / (2.0 * opts.lambda_k)
}

/// Runs the paper's ellipse from an offset start and returns V2 at every step.
fn v2_trace(controller_steps: usize) -> Vec<f64> {
    let p = RobotParams::PAPER;
    let gains = Gains::default();
    let opts = AdaptOptions {
        tau: None,
        anti_windup: AntiWindup::Off,
        m_range_kg: (0.0, 1e12),
        j_range_kg_m2: (0.0, 1e12),
        k_range_n: (0.0, 1e12),
        ..AdaptOptions::default()
    };
    let est0 = Estimates {
        m_hat_kg: 20.0,
        j_hat_kg_m2: 4.0,
        k_hat_n: 0.0,
    };
    let mut ctl = Backstepping::adaptive(p, gains, SignMode::Exact, Saturation::None, est0, opts);
    let reference = Reference::Ellipse {
        center_m: Vector2::zeros(),
        radii_m: Vector2::new(0.2, 0.3),
        omega_rad_s: 0.3,
        phase_rad: 0.0,
        heading: Heading::Fixed(std::f64::consts::FRAC_PI_2),
    };
    let start = RobotState {
        pose: Vec3::new(0.15, 0.05, 1.2),
        twist: Vec3::zeros(),
    };
    let mut plant = AnalyticPlant::new([(p, Friction::None, start)]);
    let dt = 1e-4;
    let mut trace = Vec::with_capacity(controller_steps);
    for n in 0..controller_steps {
        let t = n as f64 * dt;
        let s = plant.state(0);
        let input = ControlInput {
            t_s: t,
            dt_s: dt,
            pose: s.pose,
            twist: s.twist,
            reference: reference.sample(t),
        };
        let (ze, eta) = ctl.errors(&input);
        // k_max = 0 bounds ‖f̄‖∞ without friction.
        trace.push(v2(
            &p,
            &gains,
            &opts,
            &ze,
            &eta,
            &ctl.estimates().unwrap(),
            0.0,
        ));
        let out = ctl.update(&input);
        plant.set_voltages(0, out.applied_v);
        plant.step(dt).unwrap();
    }
    trace
}

#[test]
fn v2_never_increases_along_a_frictionless_unsaturated_exact_sign_run() {
    let trace = v2_trace(100_000); // 10 s at 10 kHz
    let v0 = trace[0];
    let worst_rise = trace
        .windows(2)
        .map(|w| w[1] - w[0])
        .fold(f64::MIN, f64::max);
    // Zero-order hold and Euler adaptation make a discrete-time error of O(dt²) per step: measured
    // 4e-11·V2(0) here, against 3e-7·V2(0) when 5 N Coulomb friction breaks the k_max = 0 bound.
    assert!(
        worst_rise <= 1e-9 * v0,
        "V2 rose by {worst_rise:e} (V2(0) = {v0})"
    );
    // And it really decreases: the errors shrink.
    let ze_part_end = *trace.last().unwrap();
    assert!(ze_part_end < 0.9 * v0, "V2 went from {v0} to {ze_part_end}");
}
