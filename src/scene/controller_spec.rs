//! Controllers of a scene: the adaptive law, fixed gains, open-loop scripts, and building them.

use super::{check, defaults};
use crate::control::{
    AdaptOptions, AntiWindup, Backstepping, Controller, Estimates, Gains, Saturation, SignMode,
    Sine, VoltageScript,
};
use crate::robot::{RobotParams, Vec3};
use serde::{Deserialize, Serialize};

/// Which controller drives a robot.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub enum ControllerSpec {
    /// Law (8) with update laws (12)–(14) (or (16)–(18) with `tau`).
    Adaptive(AdaptiveSpec),
    /// Law (8) with fixed m̂, Ĵ, k̂: the non-adaptive baseline.
    Fixed(FixedSpec),
    /// Open-loop voltages.
    VoltageScript(ScriptSpec),
}

impl Default for ControllerSpec {
    fn default() -> Self {
        ControllerSpec::Adaptive(AdaptiveSpec::default())
    }
}

/// sgn(η) in law (8).
#[derive(Debug, Clone, Copy, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub enum SignSpec {
    /// The exact sign: the paper's law; it chatters.
    Exact,
    /// tanh(η/ε): a smooth boundary layer of width ε (> 0).
    Tanh(#[serde(deserialize_with = "check::positive")] f64),
    /// sat(η/ε): linear inside the layer of width ε (> 0), the sign outside. The default, with
    /// ε = 0.01.
    Sat(#[serde(deserialize_with = "check::positive")] f64),
}

impl Default for SignSpec {
    fn default() -> Self {
        SignSpec::Sat(0.01)
    }
}

impl SignSpec {
    fn to_mode(self) -> SignMode {
        match self {
            SignSpec::Exact => SignMode::Exact,
            SignSpec::Tanh(e) => SignMode::Tanh(e),
            SignSpec::Sat(e) => SignMode::Sat(e),
        }
    }
}

/// `Adaptive(...)`: law (8) with adaptation of m̂, Ĵ, k̂; every field is optional.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct AdaptiveSpec {
    /// K_p of law (8), per component (x, y, θ) (1/s); default 5 each.
    #[serde(default = "defaults::k_p", deserialize_with = "check::positive3")]
    pub k_p: [f64; 3],
    /// K of law (8), per component (N·s/m for x and y, N·m·s for θ); default 250 each.
    #[serde(default = "defaults::k", deserialize_with = "check::positive3")]
    pub k: [f64; 3],
    /// How sgn(η) is evaluated.
    #[serde(default)]
    pub sign: SignSpec,
    /// How a request beyond the voltage limit is brought back into range.
    #[serde(default)]
    pub saturation: Saturation,
    /// Adaptation gain λ_m of m̂, law (12) / (16); default 10.
    #[serde(default = "defaults::lambda", deserialize_with = "check::non_negative")]
    pub lambda_m: f64,
    /// Adaptation gain λ_j of Ĵ, law (13) / (17); default 10.
    #[serde(default = "defaults::lambda", deserialize_with = "check::non_negative")]
    pub lambda_j: f64,
    /// Adaptation gain λ_k of k̂, law (14) / (18); default 10.
    #[serde(default = "defaults::lambda", deserialize_with = "check::non_negative")]
    pub lambda_k: f64,
    /// e-modification time constant τ of (16)–(18); absent = plain laws (12)–(14).
    #[serde(default, deserialize_with = "check::opt_non_negative")]
    pub tau: Option<f64>,
    /// e-modification (18) on k̂ alone (τ_k); bounds k̂ by √3/τ_k in sessions of any length.
    /// Shipped default 0.05 (k̂ ≤ 34.6 N); `tau_k: None` is the paper's law (14), as the paper's
    /// scenes use it. Ignored when `tau` is set (that applies (16)–(18) to all three).
    #[serde(
        default = "defaults::tau_k",
        deserialize_with = "check::opt_non_negative"
    )]
    pub tau_k: Option<f64>,
    /// How m̂ and Ĵ adapt: the paper's (12)–(13), or those plus a prediction-error term.
    #[serde(default)]
    pub estimator: super::EstimatorSpec,
    /// What the adaptation does while the voltage request is over the limit.
    #[serde(default)]
    pub anti_windup: AntiWindup,
    /// Initial m̂ (kg); defaults to the robot's mass at the start.
    #[serde(default, deserialize_with = "check::opt_positive")]
    pub m_hat0: Option<f64>,
    /// Initial Ĵ (kg·m²); defaults to the robot's inertia at the start.
    #[serde(default, deserialize_with = "check::opt_positive")]
    pub j_hat0: Option<f64>,
    /// Initial k̂ (N).
    #[serde(default, deserialize_with = "check::non_negative")]
    pub k_hat0: f64,
    /// Projection range [lo, hi] of m̂ (kg); default (1, 500).
    #[serde(default = "defaults::m_range", deserialize_with = "check::range")]
    pub m_range_kg: (f64, f64),
    /// Projection range [lo, hi] of Ĵ (kg·m²); default (0.1, 200).
    #[serde(default = "defaults::j_range", deserialize_with = "check::range")]
    pub j_range_kg_m2: (f64, f64),
    /// Projection range [lo, hi] of k̂ (N); default (0, 100).
    #[serde(default = "defaults::k_range", deserialize_with = "check::range")]
    pub k_range_n: (f64, f64),
}

impl Default for AdaptiveSpec {
    fn default() -> Self {
        let a = AdaptOptions::default();
        AdaptiveSpec {
            k_p: defaults::k_p(),
            k: defaults::k(),
            sign: SignSpec::default(),
            saturation: Saturation::default(),
            lambda_m: a.lambda_m,
            lambda_j: a.lambda_j,
            lambda_k: a.lambda_k,
            tau: a.tau,
            tau_k: defaults::tau_k(),
            estimator: super::EstimatorSpec::Paper,
            anti_windup: a.anti_windup,
            m_hat0: None,
            j_hat0: None,
            k_hat0: 0.0,
            m_range_kg: a.m_range_kg,
            j_range_kg_m2: a.j_range_kg_m2,
            k_range_n: a.k_range_n,
        }
    }
}

/// `Fixed(...)`: law (8) with m̂, Ĵ, k̂ held; every field is optional.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct FixedSpec {
    /// K_p of law (8), per component (x, y, θ) (1/s); default 5 each.
    #[serde(default = "defaults::k_p", deserialize_with = "check::positive3")]
    pub k_p: [f64; 3],
    /// K of law (8), per component (N·s/m for x and y, N·m·s for θ); default 250 each.
    #[serde(default = "defaults::k", deserialize_with = "check::positive3")]
    pub k: [f64; 3],
    /// How sgn(η) is evaluated.
    #[serde(default)]
    pub sign: SignSpec,
    /// How a request beyond the voltage limit is brought back into range.
    #[serde(default)]
    pub saturation: Saturation,
    /// m̂ (kg); defaults to the robot's mass at the start.
    #[serde(default, deserialize_with = "check::opt_positive")]
    pub m_hat: Option<f64>,
    /// Ĵ (kg·m²); defaults to the robot's inertia at the start.
    #[serde(default, deserialize_with = "check::opt_positive")]
    pub j_hat: Option<f64>,
    /// k̂ (N).
    #[serde(default, deserialize_with = "check::non_negative")]
    pub k_hat: f64,
}

/// Open-loop voltages.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub enum ScriptSpec {
    /// [(start time s, (U₁, U₂, U₃) V), ...], each held until the next.
    Piecewise(Vec<ScriptStep>),
    /// One sinusoid per wheel.
    Sines([SineSpec; 3]),
}

/// One row of a piecewise script.
#[derive(Debug, Clone, Copy, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ScriptStep {
    /// When the row starts (s).
    #[serde(deserialize_with = "check::non_negative")]
    pub at_s: f64,
    /// (U₁, U₂, U₃), held until the next row (V).
    #[serde(deserialize_with = "check::finite3")]
    pub volts: [f64; 3],
}

/// One wheel's sinusoid: offset + amplitude·sin(2π·f·t + phase) (V).
#[derive(Debug, Clone, Copy, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct SineSpec {
    /// Amplitude (V).
    #[serde(deserialize_with = "check::finite")]
    pub amplitude_v: f64,
    /// Frequency f (Hz).
    #[serde(deserialize_with = "check::non_negative")]
    pub frequency_hz: f64,
    /// Phase at t = 0 (rad); default 0.
    #[serde(default, deserialize_with = "check::finite")]
    pub phase_rad: f64,
    /// Constant added to the sinusoid (V); default 0.
    #[serde(default, deserialize_with = "check::finite")]
    pub offset_v: f64,
}

impl Default for FixedSpec {
    /// As `Fixed()` in a scene.
    fn default() -> Self {
        Self {
            k_p: defaults::k_p(),
            k: defaults::k(),
            sign: SignSpec::default(),
            saturation: Saturation::default(),
            m_hat: None,
            j_hat: None,
            k_hat: 0.0,
        }
    }
}

/// Builds the controller a robot spec asks for. `params` are the robot's parameters at the start.
pub fn build_controller(spec: &ControllerSpec, params: &RobotParams) -> Box<dyn Controller> {
    match spec {
        ControllerSpec::Adaptive(a) => Box::new(adaptive(a, params)),
        ControllerSpec::Fixed(f) => Box::new(Backstepping::fixed(
            *params,
            Gains {
                k_p: Vec3::from(f.k_p),
                k: Vec3::from(f.k),
            },
            f.sign.to_mode(),
            f.saturation,
            Estimates {
                m_hat_kg: f.m_hat.unwrap_or(params.mass_kg),
                j_hat_kg_m2: f.j_hat.unwrap_or(params.inertia_kg_m2),
                k_hat_n: f.k_hat,
            },
        )),
        ControllerSpec::VoltageScript(s) => Box::new(match s {
            ScriptSpec::Piecewise(steps) => {
                let mut steps: Vec<(f64, [f64; 3])> =
                    steps.iter().map(|s| (s.at_s, s.volts)).collect();
                steps.sort_by(|a, b| a.0.total_cmp(&b.0));
                VoltageScript::Piecewise {
                    steps,
                    limit_v: params.voltage_limit_v,
                }
            }
            ScriptSpec::Sines(w) => VoltageScript::Sines {
                wheels: w.map(|s| Sine {
                    amplitude_v: s.amplitude_v,
                    frequency_hz: s.frequency_hz,
                    phase_rad: s.phase_rad,
                    offset_v: s.offset_v,
                }),
                limit_v: params.voltage_limit_v,
            },
        }),
    }
}

/// Law (8) with the adaptation `a` describes.
fn adaptive(a: &AdaptiveSpec, params: &RobotParams) -> Backstepping {
    let c = Backstepping::adaptive(
        *params,
        Gains {
            k_p: Vec3::from(a.k_p),
            k: Vec3::from(a.k),
        },
        a.sign.to_mode(),
        a.saturation,
        Estimates {
            m_hat_kg: a.m_hat0.unwrap_or(params.mass_kg),
            j_hat_kg_m2: a.j_hat0.unwrap_or(params.inertia_kg_m2),
            k_hat_n: a.k_hat0,
        },
        AdaptOptions {
            lambda_m: a.lambda_m,
            lambda_j: a.lambda_j,
            lambda_k: a.lambda_k,
            tau: a.tau,
            tau_k: a.tau_k,
            anti_windup: a.anti_windup,
            m_range_kg: a.m_range_kg,
            j_range_kg_m2: a.j_range_kg_m2,
            k_range_n: a.k_range_n,
        },
    );
    match a.estimator {
        super::EstimatorSpec::Paper => c,
        super::EstimatorSpec::Composite(spec) => {
            c.with_composite(crate::control::Composite::new(spec.to_options()))
        }
    }
}
