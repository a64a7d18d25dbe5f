//! Adaptive backstepping: control law (8), update laws (12)–(14), e-modification (16)–(18).
//!
//! Errors (6)–(7): Z_e = Z₁ − Z_r (heading wrapped), η = Z₂ + K_p·Z_e − Ż_r.
//! Law (8), as corrected in docs/model.md: U = (Pᵀ)⁻¹·α⁻¹·(B·Z₂ + M̂·Z̈_r − (K + M̂·K_p)·η − k̂·sgn(η)).
//! Additions the paper's proof does not cover, each optional: a boundary layer for sgn, saturation of U,
//! anti-windup of the adaptation while saturated, and projection of the estimates into a stated range.

use super::{ControlInput, ControlOutput, Controller, Estimates, Saturation};
use crate::robot::{Mat3, RobotParams, Vec3, p_transpose_inverse, wrap_angle};

/// Diagonal gains K_p (1/s) and K (N·s/m, N·m·s for the heading row) of law (8).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Gains {
    /// K_p (1/s): the pose-error gain of η = Z₂ + K_p·Z_e − Ż_r, per component (x, y, θ).
    pub k_p: Vec3,
    /// K (N·s/m for x and y, N·m·s for θ): the gain on η in law (8).
    pub k: Vec3,
}

impl Default for Gains {
    /// The paper's gains (§4): K_p = diag(5, 5, 5), K = diag(250, 250, 250).
    fn default() -> Self {
        Gains {
            k_p: Vec3::repeat(5.0),
            k: Vec3::repeat(250.0),
        }
    }
}

/// How sgn(η) of law (8) is evaluated.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum SignMode {
    /// The exact sign: the paper's law; it chatters.
    Exact,
    /// tanh(η/ε): a smooth boundary layer of width ε.
    Tanh(f64),
    /// sat(η/ε): linear inside the layer of width ε, the sign outside.
    Sat(f64),
}

impl SignMode {
    fn apply(self, eta: f64) -> f64 {
        match self {
            SignMode::Exact => {
                if eta > 0.0 {
                    1.0
                } else if eta < 0.0 {
                    -1.0
                } else {
                    0.0
                }
            }
            SignMode::Tanh(eps) => crate::fastmath::tanh(eta / eps),
            SignMode::Sat(eps) => (eta / eps).clamp(-1.0, 1.0),
        }
    }

    /// The same for each component of η (the tanh layer two lanes at a time).
    fn apply3(self, eta: &Vec3) -> Vec3 {
        match self {
            SignMode::Tanh(eps) => {
                let inv = wide::f64x2::splat(1.0 / eps);
                let [a, b] =
                    crate::fastmath::tanh2(wide::f64x2::new([eta[0], eta[1]]) * inv).to_array();
                let [c, _] =
                    crate::fastmath::tanh2(wide::f64x2::new([eta[2], 0.0]) * inv).to_array();
                Vec3::new(a, b, c)
            }
            _ => eta.map(|e| self.apply(e)),
        }
    }
}

/// What the adaptation does while the voltage request is over the limit.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Deserialize, serde::Serialize)]
pub enum AntiWindup {
    /// Adapt as if unsaturated (the paper's laws).
    Off,
    /// Stop all adaptation while saturated.
    Freeze,
    /// While saturated, drop each estimate's update that would raise the voltage demand |U|²
    /// (keep the ones that lower it): the update is projected onto the non-increasing half-space.
    #[default]
    Project,
}

/// Adaptation settings of update laws (12)–(14) / (16)–(18).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct AdaptOptions {
    /// Adaptation gain λ_m of m̂ in law (12) / (16).
    pub lambda_m: f64,
    /// Adaptation gain λ_j of Ĵ in law (13) / (17).
    pub lambda_j: f64,
    /// Adaptation gain λ_k of k̂ in law (14) / (18).
    pub lambda_k: f64,
    /// e-modification τ of (16)–(18); `None` uses the plain laws (12)–(14).
    pub tau: Option<f64>,
    /// e-modification (18) for k̂ alone, when `tau` is `None`: law (14) leaks k̂ at
    /// λ_k·τ_k·‖η‖·k̂, so that k̂ ≤ max(k̂₀, √3/τ_k) however long the run (|η|₁ ≤ √3·‖η‖), while
    /// m̂ and Ĵ keep (12)–(13), whose leak would pull them from the truth.
    pub tau_k: Option<f64>,
    /// What the adaptation does while the voltage request is over the limit.
    pub anti_windup: AntiWindup,
    /// Projection ranges [lo, hi] of m̂ (kg), Ĵ (kg·m²), k̂ (N).
    pub m_range_kg: (f64, f64),
    /// Projection range [lo, hi] of Ĵ (kg·m²).
    pub j_range_kg_m2: (f64, f64),
    /// Projection range [lo, hi] of k̂ (N).
    pub k_range_n: (f64, f64),
}

impl Default for AdaptOptions {
    fn default() -> Self {
        AdaptOptions {
            lambda_m: 10.0,
            lambda_j: 10.0,
            lambda_k: 10.0,
            tau: None,
            tau_k: None,
            anti_windup: AntiWindup::Project,
            m_range_kg: (1.0, 500.0),
            j_range_kg_m2: (0.1, 200.0),
            k_range_n: (0.0, 100.0),
        }
    }
}

/// Law (8), with adaptation ([`Backstepping::adaptive`]) or with fixed estimates ([`Backstepping::fixed`]).
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct Backstepping {
    /// What the controller knows of the robot: α, β, L and the voltage limit (m, J are estimated).
    model: RobotParams,
    gains: Gains,
    sign: SignMode,
    saturation: Saturation,
    est: Estimates,
    adapt: Option<AdaptOptions>,
    /// The composite law's prediction-error estimator, beside (12)–(13) (adaptive only).
    composite: Option<Box<super::Composite>>,
}

impl Backstepping {
    /// The adaptive controller of the paper: law (8) with update laws (12)–(14) or (16)–(18).
    pub fn adaptive(
        model: RobotParams,
        gains: Gains,
        sign: SignMode,
        saturation: Saturation,
        initial: Estimates,
        adapt: AdaptOptions,
    ) -> Self {
        Self {
            model,
            gains,
            sign,
            saturation,
            est: initial,
            adapt: Some(adapt),
            composite: None,
        }
    }

    /// The composite law: (12)–(13) plus `composite`'s prediction-error term for m̂ and Ĵ, and its
    /// friction estimate fed forward in law (8). No effect on a fixed-gain controller.
    pub fn with_composite(mut self, composite: super::Composite) -> Self {
        if self.adapt.is_some() {
            self.composite = Some(Box::new(composite));
        }
        self
    }

    /// The non-adaptive baseline: law (8) with m̂, Ĵ, k̂ held at `fixed`.
    pub fn fixed(
        model: RobotParams,
        gains: Gains,
        sign: SignMode,
        saturation: Saturation,
        fixed: Estimates,
    ) -> Self {
        Self {
            model,
            gains,
            sign,
            saturation,
            est: fixed,
            adapt: None,
            composite: None,
        }
    }

    /// Z_e (heading wrapped) and η of (6).
    pub fn errors(&self, input: &ControlInput) -> (Vec3, Vec3) {
        tracking_errors(self.gains.k_p, input)
    }

    /// The forces and torque (N, N, N·m) that law (8) asks of the wheels' sum, before (Pᵀ)⁻¹α⁻¹.
    /// `sgn` is sgn(η) as the sign mode evaluates it.
    fn generalized_force(&self, input: &ControlInput, eta: &Vec3, sgn: &Vec3) -> Vec3 {
        let b = self.model.damping_diag();
        let m_hat = Vec3::new(self.est.m_hat_kg, self.est.m_hat_kg, self.est.j_hat_kg_m2);
        let zr2 = input.reference.ddz;
        let mut f = Vec3::zeros();
        for i in 0..3 {
            f[i] = b[i] * input.twist[i] + m_hat[i] * zr2[i]
                - (self.gains.k[i] + m_hat[i] * self.gains.k_p[i]) * eta[i]
                - self.est.k_hat_n * sgn[i];
        }
        if let Some(c) = &self.composite {
            f += c.friction_force();
        }
        f
    }

    /// One Euler step of the update laws. `saturated` holds, while the output is saturated,
    /// sgn(η), the force-to-volts map (Pᵀ)⁻¹α⁻¹ and the request, for the anti-windup.
    fn adapt(
        &mut self,
        opts: AdaptOptions,
        input: &ControlInput,
        eta: &Vec3,
        saturated: Option<(&Vec3, &Mat3, &Vec3)>,
    ) {
        let kp = self.gains.k_p;
        let a = input.reference.ddz;
        let n1 = eta.abs().sum();
        // τ·‖η‖₂ of the e-modification (the square root only when it is on).
        let tau_n2 = opts.tau.map_or(0.0, |tau| tau * eta.norm());
        // (12)/(16), (13)/(17), (14)/(18)
        let mut dm = opts.lambda_m
            * (-(eta[0] * a[0] + eta[1] * a[1])
                + kp[0] * eta[0] * eta[0]
                + kp[1] * eta[1] * eta[1])
            - opts.lambda_m * tau_n2 * self.est.m_hat_kg;
        let mut dj = opts.lambda_j * (-eta[2] * a[2] + kp[2] * eta[2] * eta[2])
            - opts.lambda_j * tau_n2 * self.est.j_hat_kg_m2;
        let tau_k_n2 = match (opts.tau, opts.tau_k) {
            (None, Some(tau_k)) => tau_k * eta.norm(),
            _ => tau_n2,
        };
        let mut dk = opts.lambda_k * n1 - opts.lambda_k * tau_k_n2 * self.est.k_hat_n;
        if let Some((sgn, force_to_volts, u_req)) = saturated {
            match opts.anti_windup {
                AntiWindup::Off => {}
                AntiWindup::Freeze => (dm, dj, dk) = (0.0, 0.0, 0.0),
                AntiWindup::Project => {
                    // d|U|²/dθ̂ = 2·Uᵀ·(Pᵀ)⁻¹α⁻¹·∂F/∂θ̂; keep only updates that do not raise it.
                    let dfdm = Vec3::new(a[0] - kp[0] * eta[0], a[1] - kp[1] * eta[1], 0.0);
                    let dfdj = Vec3::new(0.0, 0.0, a[2] - kp[2] * eta[2]);
                    let dfdk = -sgn;
                    if u_req.dot(&(force_to_volts * dfdm)) * dm > 0.0 {
                        dm = 0.0;
                    }
                    if u_req.dot(&(force_to_volts * dfdj)) * dj > 0.0 {
                        dj = 0.0;
                    }
                    if u_req.dot(&(force_to_volts * dfdk)) * dk > 0.0 {
                        dk = 0.0;
                    }
                }
            }
        }
        let dt = input.dt_s;
        self.est.m_hat_kg =
            (self.est.m_hat_kg + dm * dt).clamp(opts.m_range_kg.0, opts.m_range_kg.1);
        self.est.j_hat_kg_m2 =
            (self.est.j_hat_kg_m2 + dj * dt).clamp(opts.j_range_kg_m2.0, opts.j_range_kg_m2.1);
        self.est.k_hat_n = (self.est.k_hat_n + dk * dt).clamp(opts.k_range_n.0, opts.k_range_n.1);
    }
}

/// Z_e = Z₁ − Z_r with the heading wrapped to (−π, π], and η = Z₂ + K_p·Z_e − Ż_r (6).
pub fn tracking_errors(k_p: Vec3, input: &ControlInput) -> (Vec3, Vec3) {
    let mut ze = input.pose - input.reference.z;
    ze[2] = wrap_angle(ze[2]);
    let eta = input.twist + k_p.component_mul(&ze) - input.reference.dz;
    (ze, eta)
}

impl Controller for Backstepping {
    fn update(&mut self, input: &ControlInput) -> ControlOutput {
        let (_, eta) = self.errors(input);
        // The composite law's prediction error first: it uses the voltages of the last tick.
        if let (Some(c), Some(opts)) = (&mut self.composite, self.adapt) {
            let (dm, dj) = c.observe(
                &self.model,
                input.pose[2],
                &input.twist,
                input.dt_s,
                (self.est.m_hat_kg, self.est.j_hat_kg_m2),
            );
            self.est.m_hat_kg =
                (self.est.m_hat_kg + dm).clamp(opts.m_range_kg.0, opts.m_range_kg.1);
            self.est.j_hat_kg_m2 =
                (self.est.j_hat_kg_m2 + dj).clamp(opts.j_range_kg_m2.0, opts.j_range_kg_m2.1);
        }
        let sgn = self.sign.apply3(&eta);
        let f = self.generalized_force(input, &eta, &sgn);
        // U = (Pᵀ)⁻¹·α⁻¹·F; the adaptation's projection reuses the same map.
        let force_to_volts = p_transpose_inverse(input.pose[2], self.model.base_radius_m)
            * (1.0 / self.model.alpha_n_per_v);
        let u_req = force_to_volts * f;
        let (u, over) = self.saturation.apply(u_req, self.model.voltage_limit_v);
        // Anti-windup acts only when saturation really changed the output.
        let saturated = over && self.saturation != Saturation::None;
        if let Some(opts) = self.adapt {
            self.adapt(
                opts,
                input,
                &eta,
                saturated.then_some((&sgn, &force_to_volts, &u_req)),
            );
        }
        if let Some(c) = &mut self.composite {
            c.applied(u, over);
        }
        ControlOutput {
            applied_v: u.into(),
            requested_v: u_req.into(),
            over_limit: over,
        }
    }

    fn estimates(&self) -> Option<Estimates> {
        Some(self.est)
    }

    fn voltage_limit_v(&self) -> Option<f64> {
        Some(self.model.voltage_limit_v)
    }

    fn friction_estimates(&self) -> Option<[f64; 2]> {
        self.composite
            .as_ref()
            .and_then(|c| c.identifies_friction().then(|| c.friction_n()))
    }

    fn kind(&self) -> &'static str {
        if self.composite.is_some() {
            "composite"
        } else if self.adapt.is_some() {
            "adaptive"
        } else {
            "fixed"
        }
    }

    fn saved(&self) -> Option<super::SavedController> {
        Some(super::SavedController::Backstepping(self.clone()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::reference::RefSample;

    fn input(pose: Vec3, twist: Vec3, reference: RefSample) -> ControlInput {
        ControlInput {
            t_s: 0.0,
            dt_s: 1e-3,
            pose,
            twist,
            reference,
        }
    }

    #[test]
    fn at_rest_on_the_reference_only_friction_compensation_remains() {
        let est = Estimates {
            m_hat_kg: 35.0,
            j_hat_kg_m2: 10.0,
            k_hat_n: 0.0,
        };
        let mut c = Backstepping::fixed(
            RobotParams::PAPER,
            Gains::default(),
            SignMode::Exact,
            Saturation::None,
            est,
        );
        let out = c.update(&input(
            Vec3::new(1.0, 2.0, 0.3),
            Vec3::zeros(),
            RefSample::hold(Vec3::new(1.0, 2.0, 0.3)),
        ));
        assert_eq!(out.applied_v, [0.0; 3]);
        assert!(!out.over_limit);
    }

    #[test]
    fn law_8_produces_the_commanded_generalized_force() {
        // α·Pᵀ·U must equal B·Z₂ + M̂·Z̈_r − (K + M̂K_p)η − k̂·sgn(η).
        let p = RobotParams::PAPER;
        let est = Estimates {
            m_hat_kg: 30.0,
            j_hat_kg_m2: 8.0,
            k_hat_n: 3.0,
        };
        let mut c =
            Backstepping::fixed(p, Gains::default(), SignMode::Exact, Saturation::None, est);
        let r = RefSample {
            z: Vec3::new(0.1, -0.2, 0.5),
            dz: Vec3::new(0.05, 0.02, 0.1),
            ddz: Vec3::new(0.01, -0.02, 0.03),
        };
        let inp = input(Vec3::new(0.12, -0.25, 0.45), Vec3::new(0.04, 0.01, 0.12), r);
        let out = c.update(&inp);
        let u = Vec3::from(out.applied_v);
        let f =
            crate::robot::p_matrix(inp.pose[2], p.base_radius_m).transpose() * u * p.alpha_n_per_v;
        let (_, eta) = c.errors(&inp);
        let want = c.generalized_force(&inp, &eta, &c.sign.apply3(&eta));
        assert!((f - want).norm() < 1e-9, "{f:?} vs {want:?}");
    }
}
