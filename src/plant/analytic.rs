//! Model (4) of the paper: Ż₁ = Z₂, M·Ż₂ = α·Pᵀ(θ)·U − B·Z₂ − f̄, integrated with classical RK4.
//! Voltages are held constant over a step (the controller is a zero-order hold).

use super::{Friction, Plant, PlantError, RobotState};
use crate::fastmath::{rotate_sin_cos, tanh_n};
use crate::robot::{RobotParams, Vec3};

const SIN_60: f64 = 0.866_025_403_784_438_6;

#[derive(Debug, Clone)]
struct Body {
    params: RobotParams,
    friction: Friction,
    state: RobotState,
    u_v: Vec3,
}

/// Robots moving by model (4), independently of one another (they pass through each other).
#[derive(Debug, Clone)]
pub struct AnalyticPlant {
    bodies: Vec<Body>,
    t_s: f64,
}

impl AnalyticPlant {
    /// One body per `(true params, friction, start state)`.
    pub fn new(robots: impl IntoIterator<Item = (RobotParams, Friction, RobotState)>) -> Self {
        let bodies = robots
            .into_iter()
            .map(|(params, friction, state)| Body {
                params,
                friction,
                state,
                u_v: Vec3::zeros(),
            })
            .collect();
        Self { bodies, t_s: 0.0 }
    }

    /// Ż₂ of model (4), for tests and cross-checks.
    pub fn acceleration(
        params: &RobotParams,
        friction: Friction,
        pose: &Vec3,
        twist: &Vec3,
        u_v: &Vec3,
    ) -> Vec3 {
        let (s, c) = pose[2].sin_cos();
        accel(params, friction, (s, c), twist, u_v)
    }
}

/// M⁻¹·(Pᵀ(θ)·(α·U − F_W) − B·Z₂ − [Σ F_Ti·t_i ; 0]) at heading (sin θ, cos θ), written out:
/// this is the hot loop.
#[inline]
fn accel(p: &RobotParams, friction: Friction, (s, c): (f64, f64), z2: &Vec3, u: &Vec3) -> Vec3 {
    let l = p.base_radius_m;
    // Rows of P(θ): rolling directions R(θ)·D_i and L (see robot::p_matrix).
    let d = [
        (-s, c),
        (-(SIN_60 * c - 0.5 * s), -(0.5 * c + SIN_60 * s)),
        (SIN_60 * c + 0.5 * s, -(0.5 * c - SIN_60 * s)),
    ];
    // Roller axes t_i = (cos(θ+φ_i), sin(θ+φ_i)), φ = 0°, 120°, 240°.
    let t = [
        (c, s),
        (-0.5 * c - SIN_60 * s, -0.5 * s + SIN_60 * c),
        (-0.5 * c + SIN_60 * s, -0.5 * s - SIN_60 * c),
    ];
    let (fw, ft) = match friction {
        Friction::None => ([0.0; 3], [0.0; 3]),
        Friction::Constant { force_n } => ([force_n; 3], [force_n; 3]),
        Friction::Coulomb {
            wheel_n,
            transverse_n,
            smoothing_mps,
        } => {
            let inv = 1.0 / smoothing_mps;
            // Rolling speeds V_i = (P·Z₂)_i and sliding speeds t_i·ṗ, then all six tanh at once.
            let mut a = [0.0; 6];
            for i in 0..3 {
                a[i] = (d[i].0 * z2[0] + d[i].1 * z2[1] + l * z2[2]) * inv;
                a[3 + i] = (t[i].0 * z2[0] + t[i].1 * z2[1]) * inv;
            }
            tanh_n(&mut a);
            (
                [wheel_n * a[0], wheel_n * a[1], wheel_n * a[2]],
                [
                    transverse_n * a[3],
                    transverse_n * a[4],
                    transverse_n * a[5],
                ],
            )
        }
    };
    let mut f = Vec3::zeros();
    for i in 0..3 {
        let w = p.alpha_n_per_v * u[i] - fw[i];
        f[0] += d[i].0 * w - ft[i] * t[i].0;
        f[1] += d[i].1 * w - ft[i] * t[i].1;
        f[2] += l * w;
    }
    let b = 1.5 * p.beta_n_s_per_m;
    // Reciprocals off the critical path: the RK4 stages are serial, a division on it costs latency.
    let (inv_m, inv_j) = (1.0 / p.mass_kg, 1.0 / p.inertia_kg_m2);
    Vec3::new(
        (f[0] - b * z2[0]) * inv_m,
        (f[1] - b * z2[1]) * inv_m,
        (f[2] - 3.0 * l * l * p.beta_n_s_per_m * z2[2]) * inv_j,
    )
}

fn rk4(body: &Body, dt: f64) -> RobotState {
    let (p, fr, u) = (&body.params, body.friction, &body.u_v);
    let (z1, z2) = (body.state.pose, body.state.twist);
    // The stages' headings differ from θ by a small δ: rotate (sin θ, cos θ) instead of recomputing.
    let (s, c) = z1[2].sin_cos();
    let k1v = accel(p, fr, (s, c), &z2, u);
    let k1x = z2;
    let z2b = z2 + k1v * (0.5 * dt);
    let k2v = accel(p, fr, rotate_sin_cos(s, c, k1x[2] * 0.5 * dt), &z2b, u);
    let k2x = z2b;
    let z2c = z2 + k2v * (0.5 * dt);
    let k3v = accel(p, fr, rotate_sin_cos(s, c, k2x[2] * 0.5 * dt), &z2c, u);
    let k3x = z2c;
    let z2d = z2 + k3v * dt;
    let k4v = accel(p, fr, rotate_sin_cos(s, c, k3x[2] * dt), &z2d, u);
    let k4x = z2d;
    RobotState {
        pose: z1 + (k1x + (k2x + k3x) * 2.0 + k4x) * (dt / 6.0),
        twist: z2 + (k1v + (k2v + k3v) * 2.0 + k4v) * (dt / 6.0),
    }
}

impl Plant for AnalyticPlant {
    fn name(&self) -> &'static str {
        "analytic"
    }

    fn robot_count(&self) -> usize {
        self.bodies.len()
    }

    fn state(&self, robot: usize) -> RobotState {
        self.bodies[robot].state
    }

    fn set_voltages(&mut self, robot: usize, u_v: [f64; 3]) {
        self.bodies[robot].u_v = Vec3::from(u_v);
    }

    fn step(&mut self, dt_s: f64) -> Result<(), PlantError> {
        for (i, b) in self.bodies.iter_mut().enumerate() {
            let next = rk4(b, dt_s);
            let finite = next
                .pose
                .iter()
                .chain(next.twist.iter())
                .all(|v| v.is_finite() && v.abs() < 1e9);
            if !finite {
                return Err(PlantError::Diverged {
                    robot: i,
                    t_s: self.t_s + dt_s,
                    state: format!(
                        "pose {:?}, twist {:?}",
                        next.pose.as_slice(),
                        next.twist.as_slice()
                    ),
                });
            }
            b.state = next;
        }
        self.t_s += dt_s;
        Ok(())
    }

    fn mass_properties(&self, robot: usize) -> (f64, f64) {
        let p = &self.bodies[robot].params;
        (p.mass_kg, p.inertia_kg_m2)
    }

    fn set_mass_properties(&mut self, robot: usize, mass_kg: f64, inertia_kg_m2: f64) {
        let p = &mut self.bodies[robot].params;
        p.mass_kg = mass_kg;
        p.inertia_kg_m2 = inertia_kg_m2;
    }

    fn set_friction(&mut self, robot: usize, friction: Friction) {
        self.bodies[robot].friction = friction;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::{drive_direction_world, p_matrix, roller_axis_world};

    /// The hand-expanded dynamics must equal model (4) written with P(θ) and the unit vectors.
    #[test]
    fn expanded_dynamics_match_model_4() {
        let p = RobotParams::PAPER;
        let fr = Friction::Coulomb {
            wheel_n: 5.0,
            transverse_n: 4.0,
            smoothing_mps: 0.01,
        };
        for k in 0..50 {
            let th = -7.0 + 0.29 * k as f64;
            let pose = Vec3::new(0.3, -0.1, th);
            let twist = Vec3::new(
                0.02 * (k as f64).sin(),
                -0.013 * k as f64 / 10.0,
                0.1 * (k as f64).cos(),
            );
            let u = Vec3::new(3.0, -7.0, 11.0 - k as f64 / 5.0);
            let pm = p_matrix(th, p.base_radius_m);
            let v = pm * twist;
            let fw = v.map(|vi| 5.0 * (vi / 0.01).tanh());
            let mut side = nalgebra::Vector2::zeros();
            for i in 0..3 {
                let ti = roller_axis_world(th, i);
                side += ti * 4.0 * (ti.dot(&twist.xy()) / 0.01).tanh();
                // Row i of P is (R·D_i, L).
                assert!(
                    (drive_direction_world(th, i) - nalgebra::Vector2::new(pm[(i, 0)], pm[(i, 1)]))
                        .norm()
                        < 1e-12
                );
            }
            let fbar = pm.transpose() * fw + Vec3::new(side.x, side.y, 0.0);
            let rhs = pm.transpose() * u * p.alpha_n_per_v
                - p.damping_diag().component_mul(&twist)
                - fbar;
            let want = rhs.component_div(&p.mass_matrix_diag());
            let got = AnalyticPlant::acceleration(&p, fr, &pose, &twist, &u);
            assert!((got - want).norm() < 1e-12, "θ={th}: {got:?} vs {want:?}");
        }
    }

    #[test]
    fn constant_friction_is_a_pure_torque() {
        let p = RobotParams::PAPER;
        let a = AnalyticPlant::acceleration(
            &p,
            Friction::Constant { force_n: 5.0 },
            &Vec3::new(0.0, 0.0, 0.7),
            &Vec3::zeros(),
            &Vec3::zeros(),
        );
        assert!(a[0].abs() < 1e-12 && a[1].abs() < 1e-12);
        assert!((a[2] + 3.0 * 5.0 * p.base_radius_m / p.inertia_kg_m2).abs() < 1e-12);
    }

    #[test]
    fn diverging_state_is_an_error_not_a_panic() {
        let mut plant =
            AnalyticPlant::new([(RobotParams::PAPER, Friction::None, RobotState::default())]);
        plant.set_voltages(0, [f64::NAN, 0.0, 0.0]);
        assert!(matches!(
            plant.step(1e-3),
            Err(PlantError::Diverged { robot: 0, .. })
        ));
    }
}
