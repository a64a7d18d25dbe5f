//! Model (4) of the paper: Ż₁ = Z₂, M·Ż₂ = α·Pᵀ(θ)·U − B·Z₂ − f̄, integrated with classical RK4.
//! Voltages are held constant over a step (the controller is a zero-order hold).

use super::{ContactMark, Friction, Plant, PlantError, RobotState};
use crate::fastmath::{rotate_sin_cos, sin_cos, tanh_factor, tanh2_scaled_abs};
use crate::robot::{RobotParams, Vec3};
use wide::f64x2;

const SIN_60: f64 = 0.866_025_403_784_438_6;

#[derive(Debug, Clone)]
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

/// What model (4) needs within a step, with the divisions done once (the RK4 stages are serial
/// and call it four times); kept in the body and rebuilt when the mass or the friction change.
#[derive(Debug, Clone)]
struct StepModel {
    l: f64,
    /// α·U (N per wheel), constant over the step (zero-order hold).
    alpha_u: [f64; 3],
    b_xy: f64,
    b_theta: f64,
    inv_m: f64,
    inv_j: f64,
    friction: Friction,
    /// The factor of `tanh2_scaled` for tanh(v/smoothing), Coulomb friction only.
    tanh_c: f64,
}

impl StepModel {
    fn new(p: &RobotParams, friction: Friction, u: &Vec3) -> Self {
        let l = p.base_radius_m;
        let tanh_c = match friction {
            Friction::Coulomb { smoothing_mps, .. } => tanh_factor(1.0 / smoothing_mps),
            _ => 0.0,
        };
        StepModel {
            l,
            alpha_u: [0, 1, 2].map(|i| p.alpha_n_per_v * u[i]),
            b_xy: 1.5 * p.beta_n_s_per_m,
            b_theta: 3.0 * l * l * p.beta_n_s_per_m,
            inv_m: 1.0 / p.mass_kg,
            inv_j: 1.0 / p.inertia_kg_m2,
            friction,
            tanh_c,
        }
    }

    /// M⁻¹·(Pᵀ(θ)·(α·U − F_W) − B·Z₂ − [Σ F_Ti·t_i ; 0]) at heading (sin θ, cos θ).
    #[inline(always)]
    fn accel(&self, sc: (f64, f64), z2: &Vec3) -> Vec3 {
        self.accel_of(sc, z2, self.forces(sc, z2))
    }

    /// The same from the stage's forces ([`StepModel::forces`]).
    #[inline(always)]
    fn accel_of(&self, (s, c): (f64, f64), z2: &Vec3, (fbx, fby, wsum): (f64, f64, f64)) -> Vec3 {
        Vec3::new(
            ((c * fbx - s * fby) - self.b_xy * z2[0]) * self.inv_m,
            ((s * fbx + c * fby) - self.b_xy * z2[1]) * self.inv_m,
            (self.l * wsum - self.b_theta * z2[2]) * self.inv_j,
        )
    }

    /// Model (4)'s forces at heading (sin θ, cos θ) and twist `z2`, written out in the body frame,
    /// where the wheels' rolling directions D_i and roller axes T_i are constants (P(θ)'s rows are
    /// R(θ)·D_i): F_b = Σ D_i·w_i − Σ T_i·F_Ti (N) and Σ w_i (N; the torque is L·Σ w_i), with
    /// w_i = α·U_i − F_Wi. This is the hot loop.
    #[inline(always)]
    fn forces(&self, (s, c): (f64, f64), z2: &Vec3) -> (f64, f64, f64) {
        // v_b = R(θ)ᵀ·ṗ.
        let bx = c * z2[0] + s * z2[1];
        let by = c * z2[1] - s * z2[0];
        let lw = self.l * z2[2];
        // D = (0, 1), (−√3/2, −½), (√3/2, −½); T = (1, 0), (−½, √3/2), (−½, −√3/2).
        let (hx, sx, hy, sy) = (0.5 * bx, SIN_60 * bx, 0.5 * by, SIN_60 * by);
        let (fw, ft) = match self.friction {
            Friction::None => ([0.0; 3], [0.0; 3]),
            Friction::Constant { force_n } => ([force_n; 3], [force_n; 3]),
            Friction::Coulomb {
                wheel_n,
                transverse_n,
                ..
            } => {
                // Rolling speeds V_i = D_i·v_b + L·ω and sliding speeds T_i·v_b, two at a time:
                // F·tanh(v/ε) as F·sgn(v) times |tanh|, the sign taken beside the exponential.
                let force = |v: f64x2, f: [f64; 2]| {
                    let mag = f64x2::new(f).copysign(v);
                    (mag * tanh2_scaled_abs(v, self.tanh_c)).to_array()
                };
                let (r01, r2t0) = (
                    f64x2::new([by + lw, -(sx + hy) + lw]),
                    f64x2::new([(sx - hy) + lw, bx]),
                );
                let t12 = f64x2::new([sy - hx, -(hx + sy)]);
                let [f0, f1] = force(r01, [wheel_n; 2]);
                let [f2, s0] = force(r2t0, [wheel_n, transverse_n]);
                let [s1, s2] = force(t12, [transverse_n; 2]);
                ([f0, f1, f2], [s0, s1, s2])
            }
        };
        let w = [0, 1, 2].map(|i| self.alpha_u[i] - fw[i]);
        let fbx = SIN_60 * (w[2] - w[1]) - (ft[0] - 0.5 * (ft[1] + ft[2]));
        let fby = (w[0] - 0.5 * (w[1] + w[2])) - SIN_60 * (ft[1] - ft[2]);
        (fbx, fby, (w[0] + w[1]) + w[2])
    }
}

/// An RK4 stage's constants: its heading and the products that take its forces to the next
/// stage's twist, worked out while its friction is (they do not depend on it).
struct Stage {
    sin_cos: (f64, f64),
    /// M⁻¹·h·(cos, sin) of the heading, and B·M⁻¹·h.
    gc: f64,
    gs: f64,
    g_b: f64,
    /// J⁻¹·h·L, B_θ·J⁻¹·h.
    g_l: f64,
    g_bt: f64,
}

impl Stage {
    fn new(m: &StepModel, (s, c): (f64, f64), h: f64) -> Self {
        let g = m.inv_m * h;
        let gj = m.inv_j * h;
        Stage {
            sin_cos: (s, c),
            gc: c * g,
            gs: s * g,
            g_b: m.b_xy * g,
            g_l: m.l * gj,
            g_bt: m.b_theta * gj,
        }
    }

    /// Z₂ + h·Ż₂ of the stage whose twist is `zs` and forces `f` (`StepModel::forces`), with
    /// Z₂ = `z2` the step's start: the same sum as `z2 + accel·h` with the constants multiplied
    /// first, so that two multiplications and a subtraction fewer lie between the stages.
    #[inline(always)]
    fn next_twist(&self, z2: &Vec3, zs: &Vec3, (fbx, fby, wsum): (f64, f64, f64)) -> Vec3 {
        Vec3::new(
            (z2[0] - self.g_b * zs[0]) + (self.gc * fbx - self.gs * fby),
            (z2[1] - self.g_b * zs[1]) + (self.gs * fbx + self.gc * fby),
            (z2[2] - self.g_bt * zs[2]) + self.g_l * wsum,
        )
    }
}

/// One RK4 step; also returns (sin θ, cos θ) at the step's start. With AVX2 the same arithmetic
/// is compiled for it (three-operand instructions: fewer of them; the same IEEE results).
#[inline]
fn rk4(body: &Body, dt: f64) -> (RobotState, (f64, f64)) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU has AVX2 (checked above), all `rk4_avx2` asks of it.
        return unsafe { rk4_avx2(body, dt) };
    }
    rk4_body(body, dt)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn rk4_avx2(body: &Body, dt: f64) -> (RobotState, (f64, f64)) {
    rk4_body(body, dt)
}

#[inline(always)]
fn rk4_body(body: &Body, dt: f64) -> (RobotState, (f64, f64)) {
    let m = &body.model;
    let (z1, z2) = (body.state.pose, body.state.twist);
    let half = 0.5 * dt;
    // The stages' headings differ from θ by a small δ: rotate (sin θ, cos θ) instead of recomputing.
    let (s, c) = sin_cos(z1[2]);
    let st1 = Stage::new(m, (s, c), half);
    let f1 = m.forces((s, c), &z2);
    let k1v = m.accel_of((s, c), &z2, f1);
    let z2b = st1.next_twist(&z2, &z2, f1);
    let st2 = Stage::new(m, rotate_sin_cos(s, c, z2[2] * half), half);
    let f2 = m.forces(st2.sin_cos, &z2b);
    let k2v = m.accel_of(st2.sin_cos, &z2b, f2);
    let z2c = st2.next_twist(&z2, &z2b, f2);
    let st3 = Stage::new(m, rotate_sin_cos(s, c, z2b[2] * half), dt);
    let f3 = m.forces(st3.sin_cos, &z2c);
    let k3v = m.accel_of(st3.sin_cos, &z2c, f3);
    let z2d = st3.next_twist(&z2, &z2c, f3);
    let (s4, c4) = rotate_sin_cos(s, c, z2c[2] * dt);
    let k4v = m.accel_of((s4, c4), &z2d, m.forces((s4, c4), &z2d));
    let next = RobotState {
        pose: z1 + (z2 + (z2b + z2c) * 2.0 + z2d) * (dt / 6.0),
        twist: z2 + (k1v + (k2v + k3v) * 2.0 + k4v) * (dt / 6.0),
    };
    (next, (s, c))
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
    /// One RK4 step of this robot; `robot` and `t_s` (the step's start) name it in an error.
    fn step(&mut self, robot: usize, t_s: f64, dt_s: f64) -> Result<(), PlantError> {
        let (next, trig) = rk4(self, dt_s);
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
        let b = self;
        let (p, z1, z2) = (&b.params, b.state.pose, b.state.twist);
        let coulomb = |f: f64, v: f64| match b.friction {
            Friction::None => 0.0,
            Friction::Constant { force_n } => force_n,
            Friction::Coulomb { smoothing_mps, .. } => f * (v / smoothing_mps).tanh(),
        };
        let (fw, ft) = match b.friction {
            Friction::Coulomb {
                wheel_n,
                transverse_n,
                ..
            } => (wheel_n, transverse_n),
            _ => (0.0, 0.0),
        };
        for i in 0..3 {
            let d = drive_direction_world(z1.z, i);
            let t = roller_axis_world(z1.z, i);
            let v = d.x * z2.x + d.y * z2.y + p.base_radius_m * z2.z;
            let slide = t.x * z2.x + t.y * z2.y;
            let drive = b.model.alpha_u[i] - p.beta_n_s_per_m * v - coulomb(fw, v);
            let side = coulomb(ft, slide);
            marks.push(ContactMark {
                point_m: [
                    z1.x + p.base_radius_m * t.x,
                    z1.y + p.base_radius_m * t.y,
                    0.0,
                ],
                force_n: [
                    d.x * drive - t.x * side,
                    d.y * drive - t.y * side,
                    p.mass_kg * 9.81 / 3.0,
                ],
            });
        }
    }
}

/// A run of consecutive robots of an [`AnalyticPlant`], lent out as a plant of its own so that
/// runs step on separate threads ([`Plant::split_independent`]). Robots keep their indices in the
/// whole plant: this lane holds robots `first..first + len`, and asking it for any other panics.
#[derive(Debug)]
struct AnalyticLane<'a> {
    first: usize,
    bodies: &'a mut [Body],
    t_s: f64,
}

impl AnalyticPlant {
    fn body(&self, robot: usize) -> &Body {
        &self.bodies[robot]
    }

    fn body_mut(&mut self, robot: usize) -> &mut Body {
        &mut self.bodies[robot]
    }

    fn all_bodies(&mut self) -> (usize, &mut [Body], &mut f64) {
        (0, &mut self.bodies, &mut self.t_s)
    }
}

impl AnalyticLane<'_> {
    fn body(&self, robot: usize) -> &Body {
        &self.bodies[robot - self.first]
    }

    fn body_mut(&mut self, robot: usize) -> &mut Body {
        &mut self.bodies[robot - self.first]
    }

    fn all_bodies(&mut self) -> (usize, &mut [Body], &mut f64) {
        (self.first, self.bodies, &mut self.t_s)
    }
}

/// The `Plant` methods of the whole analytic plant and of its lanes, through `body`, `body_mut`
/// and `all_bodies` (index of the first robot, the robots, the clock).
macro_rules! body_plant_methods {
    () => {
        fn name(&self) -> &'static str {
            "analytic"
        }

        fn state(&self, robot: usize) -> RobotState {
            self.body(robot).state
        }

        fn set_voltages(&mut self, robot: usize, u_v: [f64; 3]) {
            let b = self.body_mut(robot);
            b.model.alpha_u = u_v.map(|u| b.params.alpha_n_per_v * u);
        }

        fn step(&mut self, dt_s: f64) -> Result<(), PlantError> {
            let (first, bodies, t_s) = self.all_bodies();
            for (i, b) in bodies.iter_mut().enumerate() {
                b.step(first + i, *t_s, dt_s)?;
            }
            *t_s += dt_s;
            Ok(())
        }

        fn mass_properties(&self, robot: usize) -> (f64, f64) {
            let p = &self.body(robot).params;
            (p.mass_kg, p.inertia_kg_m2)
        }

        fn set_mass_properties(&mut self, robot: usize, mass_kg: f64, inertia_kg_m2: f64) {
            let b = self.body_mut(robot);
            b.params.mass_kg = mass_kg;
            b.params.inertia_kg_m2 = inertia_kg_m2;
            b.model = StepModel {
                alpha_u: b.model.alpha_u,
                ..StepModel::new(&b.params, b.friction, &Vec3::zeros())
            };
        }

        fn set_friction(&mut self, robot: usize, friction: Friction) {
            let b = self.body_mut(robot);
            b.friction = friction;
            b.model = StepModel {
                alpha_u: b.model.alpha_u,
                ..StepModel::new(&b.params, friction, &Vec3::zeros())
            };
        }

        fn friction(&self, robot: usize) -> Friction {
            self.body(robot).friction
        }

        fn wheel_angles_rad(&self, robot: usize) -> [f64; 3] {
            self.body(robot).wheel_angles_rad
        }

        fn apply_impulse(&mut self, robot: usize, impulse_n_s: [f64; 2]) {
            let b = self.body_mut(robot);
            b.state.twist.x += impulse_n_s[0] / b.params.mass_kg;
            b.state.twist.y += impulse_n_s[1] / b.params.mass_kg;
        }
    };
}

impl Plant for AnalyticPlant {
    body_plant_methods!();

    fn robot_count(&self) -> usize {
        self.bodies.len()
    }

    fn contacts(&self) -> Vec<ContactMark> {
        let mut marks = Vec::with_capacity(3 * self.bodies.len());
        for b in &self.bodies {
            b.contacts(&mut marks);
        }
        marks
    }

    /// The robots never meet: each lane is a run of them with the plant's clock.
    fn split_independent(&mut self, ends: &[usize]) -> Option<Vec<Box<dyn Plant + '_>>> {
        let mut lanes: Vec<Box<dyn Plant + '_>> = Vec::with_capacity(ends.len());
        let (mut rest, mut first) = (&mut self.bodies[..], 0);
        for &end in ends {
            let (lane, tail) = rest.split_at_mut(end.clamp(first, first + rest.len()) - first);
            lanes.push(Box::new(AnalyticLane {
                first,
                bodies: lane,
                t_s: self.t_s,
            }));
            (rest, first) = (tail, end);
        }
        Some(lanes)
    }

    fn advance_clock(&mut self, steps: u64, dt_s: f64) {
        // The same sums as `steps` calls of `step`, so that errors name the same times.
        for _ in 0..steps {
            self.t_s += dt_s;
        }
    }
}

impl Plant for AnalyticLane<'_> {
    body_plant_methods!();

    fn robot_count(&self) -> usize {
        self.bodies.len()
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
