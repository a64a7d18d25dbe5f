//! Model (4) of the paper: Ż₁ = Z₂, M·Ż₂ = α·Pᵀ(θ)·U − B·Z₂ − f̄, integrated with classical RK4.
//! Voltages are held constant over a step (the controller is a zero-order hold).

use super::{ContactMark, Friction, Plant, PlantError, RobotState};
use crate::fastmath::rotate_sin_cos;
use crate::robot::{RobotParams, Vec3};

mod batch;
mod step;

#[cfg(test)]
use step::rk4_body;
use step::{StepModel, rk4};

const SIN_60: f64 = 0.866_025_403_784_438_6;

/// One robot of model (4). Aligned to 128 bytes (two cache lines) so that bodies written by two
/// threads never share a line (see `sim::lanes`).
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
#[repr(align(128))]
struct Body {
    params: RobotParams,
    friction: Friction,
    state: RobotState,
    /// The model's constants and the held voltages, kept ready between steps.
    model: StepModel,
    /// Hub angles (rad): the wheels roll without slipping, so they turn by P(θ)·ΔZ / r.
    wheel_angles_rad: [f64; 3],
}

/// Robots moving by model (4), independently of one another (they pass through each other).
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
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
                model: StepModel::new(&params, friction, &Vec3::zeros()),
                wheel_angles_rad: [0.0; 3],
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
        StepModel::new(params, friction, u_v).accel(pose[2].sin_cos(), twist)
    }
}

/// Hub angle increments Δφ = P(θ_mid)·ΔZ / r (rolling without slip), θ_mid halfway through the
/// step: second order, which is as exact as an encoder needs.
fn wheel_increments(l: f64, r: f64, (s, c): (f64, f64), dz: &Vec3) -> [f64; 3] {
    let (s, c) = rotate_sin_cos(s, c, 0.5 * dz[2]);
    let rows = [
        (-s, c),
        (-(SIN_60 * c - 0.5 * s), -(0.5 * c + SIN_60 * s)),
        (SIN_60 * c + 0.5 * s, -(0.5 * c - SIN_60 * s)),
    ];
    let inv_r = 1.0 / r;
    rows.map(|(a, b)| (a * dz[0] + b * dz[1] + l * dz[2]) * inv_r)
}

impl Body {
    /// Takes the step that [`rk4`] (or [`batch`]) computed: `next`, and (sin θ, cos θ)
    /// at its start; `robot` and `t_s` (the step's start) name it in an error.
    #[inline(always)]
    fn commit(
        &mut self,
        (next, trig): (RobotState, (f64, f64)),
        robot: usize,
        t_s: f64,
        dt_s: f64,
    ) -> Result<(), PlantError> {
        // Branch-free over all six; NaN fails `<`, as does a runaway state.
        let finite = next
            .pose
            .iter()
            .chain(next.twist.iter())
            .fold(true, |ok, v| ok & (v.abs() < 1e9));
        if !finite {
            return Err(PlantError::Diverged {
                robot,
                t_s: t_s + dt_s,
                detail: format!(
                    "state pose {:?}, twist {:?}",
                    next.pose.as_slice(),
                    next.twist.as_slice()
                ),
            });
        }
        let dphi = wheel_increments(
            self.params.base_radius_m,
            self.params.wheel_radius_m,
            trig,
            &(next.pose - self.state.pose),
        );
        for (a, d) in self.wheel_angles_rad.iter_mut().zip(dphi) {
            *a += d;
        }
        self.state = next;
        Ok(())
    }

    /// The model's wheel forces at each wheel's ground point: drive d_i·(α·U_i − β·V_i − F_Wi),
    /// roller friction −F_Ti·t_i, and a third of the weight.
    fn contacts(&self, marks: &mut Vec<ContactMark>) {
        use crate::robot::{drive_direction_world, roller_axis_world};
        let (p, z1, z2) = (&self.params, self.state.pose, self.state.twist);
        let [drive, side, speed] = self.model.wheel_forces(z1.z.sin_cos(), &z2);
        for i in 0..3 {
            let d = drive_direction_world(z1.z, i);
            let t = roller_axis_world(z1.z, i);
            let drive = drive[i] - p.beta_n_s_per_m * speed[i];
            marks.push(ContactMark {
                point_m: [
                    z1.x + p.base_radius_m * t.x,
                    z1.y + p.base_radius_m * t.y,
                    0.0,
                ],
                force_n: [
                    d.x * drive - t.x * side[i],
                    d.y * drive - t.y * side[i],
                    p.mass_kg * 9.81 / 3.0,
                ],
            });
        }
    }
}

/// One RK4 step of `bodies`, four or two at a time where their friction laws
/// are of one kind ([`batch`]); stops at the first that diverges, leaving the ones after it
/// unstepped, as stepping them one by one would.
fn step_bodies(bodies: &mut [Body], t_s: f64, dt_s: f64) -> Result<(), PlantError> {
    // One robot straight to its step, past the batching's checks (the batches stay out of line).
    if let [b] = bodies {
        let next = rk4(b, dt_s);
        return b.commit(next, 0, t_s, dt_s);
    }
    let mut i = 0;
    while i < bodies.len() {
        let rest = &mut bodies[i..];
        if let [a, b, c, d, ..] = rest
            && let Some(next) = batch::rk4_quad([&*a, &*b, &*c, &*d], dt_s)
        {
            for (k, (body, next)) in [a, b, c, d].into_iter().zip(next).enumerate() {
                body.commit(next, i + k, t_s, dt_s)?;
            }
            i += 4;
        } else if let [a, b, ..] = rest
            && let Some([na, nb]) = batch::rk4_pair(a, b, dt_s)
        {
            a.commit(na, i, t_s, dt_s)?;
            b.commit(nb, i + 1, t_s, dt_s)?;
            i += 2;
        } else {
            let b = &mut rest[0];
            let next = rk4(b, dt_s);
            b.commit(next, i, t_s, dt_s)?;
            i += 1;
        }
    }
    Ok(())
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
        let b = &mut self.bodies[robot];
        b.model.alpha_u = u_v.map(|u| b.params.alpha_n_per_v * u);
    }

    fn step(&mut self, dt_s: f64) -> Result<(), PlantError> {
        step_bodies(&mut self.bodies, self.t_s, dt_s)?;
        self.t_s += dt_s;
        Ok(())
    }

    fn mass_properties(&self, robot: usize) -> (f64, f64) {
        let p = &self.bodies[robot].params;
        (p.mass_kg, p.inertia_kg_m2)
    }

    fn set_mass_properties(&mut self, robot: usize, mass_kg: f64, inertia_kg_m2: f64) {
        let b = &mut self.bodies[robot];
        b.params.mass_kg = mass_kg;
        b.params.inertia_kg_m2 = inertia_kg_m2;
        b.model = StepModel {
            alpha_u: b.model.alpha_u,
            ..StepModel::new(&b.params, b.friction, &Vec3::zeros())
        };
    }

    fn set_friction(&mut self, robot: usize, friction: Friction) {
        let b = &mut self.bodies[robot];
        b.friction = friction;
        b.model = StepModel {
            alpha_u: b.model.alpha_u,
            ..StepModel::new(&b.params, friction, &Vec3::zeros())
        };
    }

    fn friction(&self, robot: usize) -> Friction {
        self.bodies[robot].friction
    }

    fn wheel_angles_rad(&self, robot: usize) -> [f64; 3] {
        self.bodies[robot].wheel_angles_rad
    }

    fn apply_impulse(&mut self, robot: usize, impulse_n_s: [f64; 2]) {
        let b = &mut self.bodies[robot];
        b.state.twist.x += impulse_n_s[0] / b.params.mass_kg;
        b.state.twist.y += impulse_n_s[1] / b.params.mass_kg;
    }

    fn looks(&self) -> super::Looks {
        let mut contacts = Vec::with_capacity(3 * self.bodies.len());
        for b in &self.bodies {
            b.contacts(&mut contacts);
        }
        super::Looks {
            robots: vec![super::RobotLooks::default(); self.bodies.len()],
            contacts,
            ..super::Looks::default()
        }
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

    /// The folded stages must be classical RK4 on model (4), and the AVX2 build of them must give
    /// the same bits as the portable one (telemetry may not depend on the CPU's extensions).
    #[test]
    fn a_step_is_classical_rk4_of_model_4_on_every_instruction_set() {
        let p = RobotParams::PAPER;
        let fr = Friction::Coulomb {
            wheel_n: 5.0,
            transverse_n: 4.0,
            smoothing_mps: 0.01,
        };
        let dt = 1e-3;
        for k in 0..200 {
            let kf = k as f64;
            let state = RobotState {
                pose: Vec3::new(0.3, -0.1, -7.0 + 0.07 * kf),
                twist: Vec3::new(0.03 * kf.sin(), -0.02 * kf.cos(), 0.4 * (0.3 * kf).sin()),
            };
            let u = Vec3::new(3.0 * kf.cos(), -7.0, 11.0 - kf / 10.0);
            let mut body = AnalyticPlant::new([(p, fr, state)]).bodies.remove(0);
            body.model = StepModel::new(&p, fr, &u);
            let f = |z1: &Vec3, z2: &Vec3| (*z2, AnalyticPlant::acceleration(&p, fr, z1, z2, &u));
            let (z1, z2) = (state.pose, state.twist);
            let (a1, b1) = f(&z1, &z2);
            let (a2, b2) = f(&(z1 + a1 * (0.5 * dt)), &(z2 + b1 * (0.5 * dt)));
            let (a3, b3) = f(&(z1 + a2 * (0.5 * dt)), &(z2 + b2 * (0.5 * dt)));
            let (a4, b4) = f(&(z1 + a3 * dt), &(z2 + b3 * dt));
            let pose = z1 + (a1 + (a2 + a3) * 2.0 + a4) * (dt / 6.0);
            let twist = z2 + (b1 + (b2 + b3) * 2.0 + b4) * (dt / 6.0);
            let (next, _) = rk4(&body, dt);
            assert!((next.pose - pose).norm() < 1e-13, "pose {k}");
            assert!((next.twist - twist).norm() < 1e-12, "twist {k}");
            let (portable, _) = rk4_body(&body, dt);
            assert_eq!(
                (next.pose.as_slice(), next.twist.as_slice()),
                (portable.pose.as_slice(), portable.twist.as_slice())
            );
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
