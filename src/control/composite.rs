//! Composite adaptation (Slotine & Li, *Applied Nonlinear Control*, 1991, §8.8; "Composite adaptive
//! control of robot manipulators", Automatica 25(4), 1989): the paper's tracking-error laws (12)–(13)
//! plus a prediction-error term from a filtered form of model (4), which identifies m and J (and
//! the friction magnitudes, which enter linearly) whenever the motion excites them.
//!
//! Model (4) reads M·Ż₂ + f̄ = α·Pᵀ(θ)·U − B·Z₂ =: q. Ż₂ is not measured, so both sides pass through
//! W(s) = λ_f/(s + λ_f): W[Ż₂] = λ_f·(Z₂ − W[Z₂]) needs only Z₂, and with Coulomb friction
//! f̄ = f_W·g_W + f_T·g_T (g_W = Pᵀ·tanh(V/v_s), g_T = [Σ tanh(t_i·ṗ/v_s)·t_i; 0]) the filtered model is
//! linear in θ = (m, J, f_W, f_T):  W[q] = Y·θ,  Y = [W[Ż₂]ₓᵧ·e_m, W[θ̈]·e_J, W[g_W], W[g_T]].
//! Recursive least squares with exponential forgetting (bounded gain) fits θ̂ to it tick by tick; the
//! controller adds the prediction part to the tracking part of (12)–(13) and feeds f̂̄ forward.
//! Knows nothing of plants: it sees the sensed twist, the heading and the voltages it applied.

use crate::robot::{RobotParams, Vec3, drive_direction_world, p_matrix, roller_axis_world};
use nalgebra::{Matrix3, Matrix3x4, Matrix4, Vector4};

/// The longest run of rejected samples (s): errors beyond `outlier_n` for longer are a change of
/// the robot (a payload), which the estimator must follow, not a shove.
const MAX_REJECT_S: f64 = 1.0;

/// Settings of the composite estimator.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CompositeOptions {
    /// λ_f of the filter W = λ_f/(s + λ_f) (rad/s): above the motion's frequencies, below the noise.
    pub filter_rad_s: f64,
    /// Time over which old data is forgotten (s): how fast a new payload is found.
    pub memory_s: f64,
    /// Least-squares gain at the start (kg², kg²·m⁴, N² per N² of prediction error): how far the
    /// first estimates may be trusted to be off.
    pub initial_gain: f64,
    /// The largest the gain may grow while the motion excites nothing (bounded-gain forgetting).
    pub max_gain: f64,
    /// Identify the wheel and roller Coulomb friction (f_W, f_T) and feed it forward.
    pub friction: bool,
    /// v_s of the friction regressors' tanh(v/v_s) (m/s).
    pub smoothing_mps: f64,
    /// Prediction errors (N at the wheels) beyond this are what model (4) cannot explain — a
    /// shove, a collision: the sample is left out and the updates hold while the filters carry it.
    /// `None`: no sample is left out.
    pub outlier_n: Option<f64>,
    /// Huber's bound on the prediction error (N at the wheels): a sample whose error is larger
    /// counts with the weight bound/error, so that a slipping wheel or a payload put on moves the
    /// estimates and shrinks the gain by a bounded amount. `None`: every sample counts fully.
    pub huber_n: Option<f64>,
    /// Leave the update out while the voltages are saturated and the error is beyond Huber's
    /// bound (always while saturated, without a bound).
    pub pause_saturated: bool,
}

impl Default for CompositeOptions {
    fn default() -> Self {
        Self {
            filter_rad_s: 10.0,
            memory_s: 8.0,
            initial_gain: 100.0,
            max_gain: 1.0e4,
            friction: true,
            smoothing_mps: 0.005,
            outlier_n: Some(10.0),
            huber_n: Some(2.0),
            pause_saturated: true,
        }
    }
}

/// The estimator's filters, least-squares gain and friction estimates between ticks.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct Composite {
    opts: CompositeOptions,
    /// W[Z₂], W[q], W[g_W], W[g_T].
    z2_f: Vec3,
    q_f: Vec3,
    gw_f: Vec3,
    gt_f: Vec3,
    /// P of recursive least squares over θ = (m, J, f_W, f_T).
    p: Matrix4<f64>,
    /// (f̂_W, f̂_T) (N).
    friction_n: [f64; 2],
    /// The voltages applied since the last tick, and whether they were saturated.
    last_u: Vec3,
    last_saturated: bool,
    /// Time left before updates resume after a sample the model could not explain (s).
    hold_s: f64,
    /// How long the samples have been left out without a break (s).
    rejected_s: f64,
    /// g_W, g_T of the newest sample, for the feed-forward of the same tick.
    last_g: (Vec3, Vec3),
    started: bool,
}

impl Composite {
    /// A fresh estimator: filters at zero, least-squares gain P at `initial_gain` (zero on the
    /// friction terms unless `friction`), no friction identified yet.
    pub fn new(opts: CompositeOptions) -> Self {
        let mut p = Matrix4::from_diagonal_element(opts.initial_gain);
        if !opts.friction {
            p[(2, 2)] = 0.0;
            p[(3, 3)] = 0.0;
        }
        Self {
            opts,
            z2_f: Vec3::zeros(),
            q_f: Vec3::zeros(),
            gw_f: Vec3::zeros(),
            gt_f: Vec3::zeros(),
            p,
            friction_n: [0.0; 2],
            last_u: Vec3::zeros(),
            last_saturated: false,
            hold_s: 0.0,
            rejected_s: 0.0,
            last_g: (Vec3::zeros(), Vec3::zeros()),
            started: false,
        }
    }

    /// (f̂_W, f̂_T) (N).
    pub fn friction_n(&self) -> [f64; 2] {
        self.friction_n
    }

    /// Whether it identifies the friction (`CompositeOptions::friction`).
    pub fn identifies_friction(&self) -> bool {
        self.opts.friction
    }

    /// The friction regressors at heading `theta` and twist `z2`: f̄ = f_W·g_W + f_T·g_T.
    fn regressors(&self, model: &RobotParams, theta: f64, z2: &Vec3) -> (Vec3, Vec3) {
        let inv = 1.0 / self.opts.smoothing_mps;
        let rolling = p_matrix(theta, model.base_radius_m) * z2;
        let mut gw = Vec3::zeros();
        let mut gt = Vec3::zeros();
        for i in 0..3 {
            let d = drive_direction_world(theta, i);
            let t = roller_axis_world(theta, i);
            let s_w = (rolling[i] * inv).tanh();
            gw += Vec3::new(d.x, d.y, model.base_radius_m) * s_w;
            let s_t = ((t.x * z2.x + t.y * z2.y) * inv).tanh();
            gt += Vec3::new(t.x, t.y, 0.0) * s_t;
        }
        (gw, gt)
    }

    /// f̂̄ at the newest sample (`observe`'s heading and twist): the friction the law feeds
    /// forward (N, N, N·m).
    pub fn friction_force(&self) -> Vec3 {
        if !self.opts.friction {
            return Vec3::zeros();
        }
        let (gw, gt) = self.last_g;
        gw * self.friction_n[0] + gt * self.friction_n[1]
    }

    /// Remembers the voltages applied from now to the next tick, and whether they are saturated.
    pub fn applied(&mut self, u_v: Vec3, saturated: bool) {
        self.last_u = u_v;
        self.last_saturated = saturated;
    }

    /// One tick: filters the newest sample (twist `z2` at heading `theta`, the voltages applied
    /// over the last `dt_s`) and runs one least-squares step on the estimates `(m̂, Ĵ)` (and its own
    /// friction estimates). Returns the change of (m̂, Ĵ) the prediction error asks for.
    pub fn observe(
        &mut self,
        model: &RobotParams,
        theta: f64,
        z2: &Vec3,
        dt_s: f64,
        m_j: (f64, f64),
    ) -> (f64, f64) {
        let (gw, gt) = self.regressors(model, theta, z2);
        self.last_g = (gw, gt);
        let q = p_matrix(theta, model.base_radius_m).transpose()
            * (self.last_u * model.alpha_n_per_v)
            - model.damping_diag().component_mul(z2);
        let lf = self.opts.filter_rad_s;
        if !self.started {
            // W[Z₂] starts at Z₂ (W[Ż₂] = 0); the others are zero-state responses.
            self.z2_f = *z2;
            self.started = true;
            return (0.0, 0.0);
        }
        let k = 1.0 - (-lf * dt_s).exp();
        self.z2_f += (z2 - self.z2_f) * k;
        self.q_f += (q - self.q_f) * k;
        self.gw_f += (gw - self.gw_f) * k;
        self.gt_f += (gt - self.gt_f) * k;
        let acc = (z2 - self.z2_f) * lf;
        let mut y = Matrix3x4::zeros();
        y[(0, 0)] = acc.x;
        y[(1, 0)] = acc.y;
        y[(2, 1)] = acc.z;
        if self.opts.friction {
            y.set_column(2, &self.gw_f);
            y.set_column(3, &self.gt_f);
        }
        let theta_hat = Vector4::new(m_j.0, m_j.1, self.friction_n[0], self.friction_n[1]);
        let err = self.q_f - y * theta_hat;
        // Robust least squares (measured against each other in docs/model.md, "Estimates that
        // survive transients"): the error in newtons at the wheels (the torque row over L) ...
        let err_n = Vec3::new(err.x, err.y, err.z / model.base_radius_m).norm();
        // ... rejects a sample beyond `outlier_n` and holds the updates while the filters still
        // carry it (3/λ_f), unless the rejection has lasted `MAX_REJECT_S` (then it is a change
        // of the robot, not a shove: the samples count again, bounded by Huber's weight);
        if let Some(bound) = self.opts.outlier_n {
            if err_n > bound && self.rejected_s < MAX_REJECT_S {
                self.hold_s = 3.0 / lf;
                self.rejected_s += dt_s;
            } else if err_n <= bound {
                self.rejected_s = 0.0;
            }
        }
        if self.hold_s > 0.0 {
            self.hold_s -= dt_s;
            return (0.0, 0.0);
        }
        // ... pauses while the voltages are saturated and the error is beyond Huber's bound (the
        // robot cannot follow: on ice, its wheels slip and the model's forces are not the ground's);
        let beyond = self.opts.huber_n.is_none_or(|b| err_n > b);
        if self.opts.pause_saturated && self.last_saturated && beyond {
            return (0.0, 0.0);
        }
        // ... and weighs a sample beyond Huber's bound by bound/error.
        let w = match self.opts.huber_n {
            Some(bound) if err_n > bound => bound / err_n,
            _ => 1.0,
        };
        // Weighted RLS with forgetting ρ = e^(−dt/memory): K = P·Yᵀ·(I/w + Y·P·Yᵀ)⁻¹,
        // P ← (P − K·Y·P)/ρ, the division skipped once P is as large as allowed (nothing excites it).
        let s = Matrix3::identity() / w + y * self.p * y.transpose();
        let Some(s_inv) = s.try_inverse() else {
            return (0.0, 0.0);
        };
        let gain = self.p * y.transpose() * s_inv;
        let step = gain * err;
        self.p -= gain * y * self.p;
        self.p = 0.5 * (self.p + self.p.transpose());
        let rho = (-dt_s / self.opts.memory_s.max(1e-3)).exp();
        if self.p.trace() < self.opts.max_gain {
            self.p /= rho;
        }
        if self.opts.friction {
            self.friction_n[0] = (self.friction_n[0] + step[2]).max(0.0);
            self.friction_n[1] = (self.friction_n[1] + step[3]).max(0.0);
        }
        (step[0], step[1])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plant::{AnalyticPlant, Friction, Plant, RobotState};

    /// Open-loop sines on the analytic plant: the estimator alone, fed the truth, finds m, J and
    /// the friction from m/2, J/2 and none.
    #[test]
    fn least_squares_on_filtered_model_4_finds_mass_inertia_and_friction() {
        let p = RobotParams::PAPER;
        let friction = Friction::Coulomb {
            wheel_n: 5.0,
            transverse_n: 3.0,
            smoothing_mps: 0.005,
        };
        let mut plant = AnalyticPlant::new([(p, friction, RobotState::default())]);
        let mut est = Composite::new(CompositeOptions::default());
        let (mut m, mut j) = (p.mass_kg / 2.0, p.inertia_kg_m2 / 2.0);
        let dt = 1e-3;
        for k in 0..20_000 {
            let t = k as f64 * dt;
            let u = Vec3::new(
                12.0 * (1.3 * t).sin(),
                12.0 * (0.7 * t + 1.0).sin(),
                12.0 * (1.9 * t + 2.0).sin(),
            );
            let s = plant.state(0);
            let (dm, dj) = est.observe(&p, s.pose.z, &s.twist, dt, (m, j));
            m += dm;
            j += dj;
            est.applied(u, false);
            plant.set_voltages(0, u.into());
            plant.step(dt).unwrap();
        }
        assert!((m - p.mass_kg).abs() < 0.02 * p.mass_kg, "m̂ = {m}");
        assert!(
            (j - p.inertia_kg_m2).abs() < 0.03 * p.inertia_kg_m2,
            "Ĵ = {j}"
        );
        let [fw, ft] = est.friction_n();
        assert!(
            (fw - 5.0).abs() < 0.3 && (ft - 3.0).abs() < 0.3,
            "f̂ = {fw}, {ft}"
        );
    }
}
