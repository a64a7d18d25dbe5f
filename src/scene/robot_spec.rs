//! One robot of a scene: its parameters, start pose, sensor, controller and reference.

use super::{ControllerSpec, ReferenceSpec};
use super::{check, defaults};
use crate::robot::{RobotParams, Vec3};
use crate::sensor::{Odometry, Sensor};
use serde::{Deserialize, Serialize};

/// One robot of a scene.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RobotSpec {
    /// Defaults to "robot" (or "robot-N" when there are several).
    #[serde(default)]
    pub name: Option<String>,
    /// Overrides of the paper's parameters; default none.
    #[serde(default)]
    pub params: ParamsSpec,
    /// Where it starts (x, y, θ); default the origin at heading 0.
    #[serde(default)]
    pub start: PoseSpec,
    /// Which controller drives it; default `Adaptive()`.
    #[serde(default)]
    pub controller: ControllerSpec,
    /// What the controller sees: the true state, or encoder dead reckoning.
    #[serde(default)]
    pub sensor: SensorSpec,
    /// Defaults to holding the start pose.
    #[serde(default)]
    pub reference: Option<ReferenceSpec>,
    /// Seeded sensor, actuator and friction imperfections (`crate::realism`); all off by default.
    #[serde(default)]
    pub realism: crate::realism::RealismSpec,
}

/// How a robot senses itself.
#[derive(Debug, Clone, Copy, Deserialize, Serialize, PartialEq, Default)]
#[serde(deny_unknown_fields)]
pub enum SensorSpec {
    /// The plant's true pose and twist.
    #[default]
    Truth,
    /// Wheel encoders dead-reckoned through P⁻¹ (§4.1).
    Encoders {
        /// Pulses per hub revolution (the paper's: 300).
        #[serde(
            default = "defaults::pulses_per_rev",
            deserialize_with = "check::whole"
        )]
        pulses_per_rev: u32,
        /// Count both edges of both channels (×4), as the paper's HCTL-2020 counters do.
        #[serde(default = "defaults::yes")]
        quadrature: bool,
        /// The twist is the pose change over this window (s).
        #[serde(
            default = "defaults::velocity_window_s",
            deserialize_with = "check::positive"
        )]
        velocity_window_s: f64,
    },
}

impl SensorSpec {
    /// The sensor of a robot with `params` starting at `start`.
    pub fn build(self, params: &RobotParams, start: Vec3) -> Sensor {
        match self {
            SensorSpec::Truth => Sensor::Truth,
            SensorSpec::Encoders {
                pulses_per_rev,
                quadrature,
                velocity_window_s,
            } => Sensor::Encoders(Odometry::new(
                pulses_per_rev.saturating_mul(if quadrature { 4 } else { 1 }),
                params.wheel_radius_m,
                params.base_radius_m,
                velocity_window_s,
                start,
            )),
        }
    }
}

/// Overrides of the paper's parameters (`RobotParams::PAPER`); unset fields keep the paper's value.
#[derive(Debug, Clone, Copy, Deserialize, Serialize, Default)]
#[serde(deny_unknown_fields)]
pub struct ParamsSpec {
    /// L: distance from the centre to each wheel (m); the paper's 0.23.
    #[serde(default, deserialize_with = "check::opt_positive")]
    pub base_radius_m: Option<f64>,
    /// r: wheel radius (m); the paper's 0.058.
    #[serde(default, deserialize_with = "check::opt_positive")]
    pub wheel_radius_m: Option<f64>,
    /// m: total mass (kg); the paper's 35.
    #[serde(default, deserialize_with = "check::opt_positive")]
    pub mass_kg: Option<f64>,
    /// J: moment of inertia about the vertical axis (kg·m²); the paper's 10.
    #[serde(default, deserialize_with = "check::opt_positive")]
    pub inertia_kg_m2: Option<f64>,
    /// α of eq. (2): force per volt (N/V); the paper's 0.757.
    #[serde(default, deserialize_with = "check::opt_positive")]
    pub alpha_n_per_v: Option<f64>,
    /// β of eq. (2): back-EMF drag per unit rim speed (N·s/m); the paper's 25.74.
    #[serde(default, deserialize_with = "check::opt_non_negative")]
    pub beta_n_s_per_m: Option<f64>,
    /// The motor drivers' supply limit |U_i| ≤ this (V); the paper's 24.
    #[serde(default, deserialize_with = "check::opt_positive")]
    pub voltage_limit_v: Option<f64>,
}

impl ParamsSpec {
    /// The robot's parameters: these overrides over [`RobotParams::PAPER`].
    pub fn to_params(self) -> RobotParams {
        let d = RobotParams::PAPER;
        RobotParams {
            base_radius_m: self.base_radius_m.unwrap_or(d.base_radius_m),
            wheel_radius_m: self.wheel_radius_m.unwrap_or(d.wheel_radius_m),
            mass_kg: self.mass_kg.unwrap_or(d.mass_kg),
            inertia_kg_m2: self.inertia_kg_m2.unwrap_or(d.inertia_kg_m2),
            alpha_n_per_v: self.alpha_n_per_v.unwrap_or(d.alpha_n_per_v),
            beta_n_s_per_m: self.beta_n_s_per_m.unwrap_or(d.beta_n_s_per_m),
            voltage_limit_v: self.voltage_limit_v.unwrap_or(d.voltage_limit_v),
        }
    }
}

/// A pose: x, y in metres, theta in radians.
#[derive(Debug, Clone, Copy, Deserialize, Serialize, Default, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PoseSpec {
    /// x (m); default 0.
    #[serde(default, deserialize_with = "check::finite")]
    pub x: f64,
    /// y (m); default 0.
    #[serde(default, deserialize_with = "check::finite")]
    pub y: f64,
    /// θ (rad); default 0.
    #[serde(default, deserialize_with = "check::finite")]
    pub theta: f64,
}

impl PoseSpec {
    /// (x, y, θ) as a vector.
    pub fn to_vec(self) -> Vec3 {
        Vec3::new(self.x, self.y, self.theta)
    }
}
