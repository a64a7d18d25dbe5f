//! One robot's RK4 step of model (4): the model's constants kept between steps ([`StepModel`]),
//! its forces in the body frame, and the four stages with their constants folded ([`Stage`]).
//! Reads a [`Body`]; writes nothing (the caller commits the step).

use super::{Body, SIN_60};
use crate::fastmath::{rotate_sin_cos, sin_cos, tanh_factor, tanh2_scaled_abs};
use crate::plant::{Friction, RobotState};
use crate::robot::{RobotParams, Vec3};
use wide::f64x2;

/// What model (4) needs within a step, with the divisions done once (the RK4 stages are serial
/// and call it four times); kept in the body and rebuilt when the mass or the friction change.
#[derive(Debug, Clone)]
pub(super) struct StepModel {
    pub(super) l: f64,
    /// α·U (N per wheel), constant over the step (zero-order hold).
    pub(super) alpha_u: [f64; 3],
    pub(super) b_xy: f64,
    pub(super) b_theta: f64,
    pub(super) inv_m: f64,
    pub(super) inv_j: f64,
    pub(super) friction: Friction,
    /// The factor of `tanh2_scaled` for tanh(v/smoothing), Coulomb friction only.
    pub(super) tanh_c: f64,
}

impl StepModel {
    pub(super) fn new(p: &RobotParams, friction: Friction, u: &Vec3) -> Self {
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
    pub(super) fn accel(&self, sc: (f64, f64), z2: &Vec3) -> Vec3 {
        self.accel_of(sc, z2, self.forces(sc, z2))
    }

    /// The same from the stage's forces ([`StepModel::forces`]).
    #[inline(always)]
    pub(super) fn accel_of(
        &self,
        (s, c): (f64, f64),
        z2: &Vec3,
        (fbx, fby, wsum): (f64, f64, f64),
    ) -> Vec3 {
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
    pub(super) fn forces(&self, (s, c): (f64, f64), z2: &Vec3) -> (f64, f64, f64) {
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
                    (mag * tanh2_scaled_abs(v, f64x2::splat(self.tanh_c))).to_array()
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
#[inline(always)]
pub(super) fn rk4(body: &Body, dt: f64) -> (RobotState, (f64, f64)) {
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
pub(super) fn rk4_body(body: &Body, dt: f64) -> (RobotState, (f64, f64)) {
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
