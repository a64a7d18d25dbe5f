//! Scene files: the RON schema, its defaults, and validation with `file:line:column` errors.
//!
//! A scene holds the plant and its settings, the time step, the controller rate, the duration, a seed,
//! one or more robots (parameter overrides, start pose, controller, reference) and timed events.
//! Unknown fields are errors. Numbers are checked as they are parsed (see `check`), so that RON reports
//! where they are; cross-field rules are checked after parsing and name the field path.
//! This room turns text into validated data and builds runtime objects from it; it runs nothing.

mod check;

use crate::control::{
    AdaptOptions, AntiWindup, Backstepping, Controller, Estimates, Gains, Saturation, SignMode,
    Sine, VoltageScript,
};
use crate::plant::{Friction, Obstacle, RapierSettings, WheelModel, Zone};
use crate::reference::{Heading, Limits, Path, PathError, Reference};
use crate::robot::{RobotParams, Vec3};
use crate::sensor::{Odometry, Sensor};
use nalgebra::Vector2;
use serde::{Deserialize, Serialize};
use std::path::Path as FsPath;

/// Why a scene could not be loaded.
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    #[error("{file}: cannot read the scene: {reason}")]
    Io { file: String, reason: String },
    #[error("{file}:{line}:{column}: {reason}")]
    Parse {
        file: String,
        line: usize,
        column: usize,
        reason: String,
    },
    #[error("{file}: {place}: {reason}")]
    Invalid {
        file: String,
        place: String,
        reason: String,
    },
}

/// A whole scene file.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    /// Shown in tables and summaries; defaults to the file name without `.ron`.
    #[serde(default)]
    pub name: Option<String>,
    #[serde(default)]
    pub description: String,
    #[serde(default)]
    pub plant: PlantSpec,
    /// Plant integration step (s).
    #[serde(default = "defaults::dt_s", deserialize_with = "check::positive")]
    pub dt_s: f64,
    /// Controller rate (Hz); its period must be a whole number of plant steps.
    #[serde(
        default = "defaults::control_rate_hz",
        deserialize_with = "check::positive"
    )]
    pub control_rate_hz: f64,
    /// Simulated time (s).
    #[serde(deserialize_with = "check::positive")]
    pub duration_s: f64,
    /// Telemetry rows per second written to telemetry.csv.
    #[serde(
        default = "defaults::record_rate_hz",
        deserialize_with = "check::positive"
    )]
    pub record_rate_hz: f64,
    /// Seed for the random parts of a run (sensor noise, sweeps); the analytic plant uses none.
    #[serde(default)]
    pub seed: u64,
    #[serde(deserialize_with = "check::at_least_one")]
    pub robots: Vec<RobotSpec>,
    /// Whether robots collide with each other (plants with collisions; the analytic plant has none).
    #[serde(default = "defaults::yes")]
    pub robots_collide: bool,
    /// Static boxes and walls (the Rapier plant only).
    #[serde(default)]
    pub obstacles: Vec<ObstacleSpec>,
    #[serde(default)]
    pub events: Vec<EventSpec>,
}

/// The plant a scene runs on.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub enum PlantSpec {
    /// Model (4) with RK4.
    Analytic(AnalyticSpec),
    /// Rigid bodies, wheel contacts and joints in Rapier.
    Rapier(RapierSpec),
}

impl PlantSpec {
    /// The wheel friction of the scene's plant (F_W, F_T sizes), whichever plant runs it.
    pub fn friction(&self) -> FrictionSpec {
        match self {
            PlantSpec::Analytic(a) => a.friction,
            PlantSpec::Rapier(r) => r.friction,
        }
    }

    /// The Rapier settings: the scene's own, or the defaults when the scene is written for the
    /// analytic plant and run with `--plant rapier`.
    pub fn rapier_settings(
        &self,
        robots_collide: bool,
        obstacles: &[ObstacleSpec],
    ) -> RapierSettings {
        let mut settings = match self {
            PlantSpec::Rapier(r) => r.to_settings(robots_collide),
            PlantSpec::Analytic(_) => RapierSpec::default().to_settings(robots_collide),
        };
        settings.obstacles = obstacles.iter().map(ObstacleSpec::to_obstacle).collect();
        settings
    }
}

/// The Rapier plant's settings in a scene.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RapierSpec {
    #[serde(default)]
    pub wheels: WheelSpec,
    /// F_W as a Coulomb torque on each hub (at the rim), F_T as the limit of the rollers' friction.
    #[serde(default)]
    pub friction: FrictionSpec,
    /// Ground friction coefficient: the wheels' grip, outside zones.
    #[serde(
        default = "defaults::ground_mu",
        deserialize_with = "check::non_negative"
    )]
    pub ground_mu: f64,
    /// Patches of ground with their own friction coefficient; a later zone covers an earlier one.
    #[serde(default)]
    pub zones: Vec<ZoneSpec>,
    /// Mass of each wheel (kg), counted in the robot's total mass.
    #[serde(
        default = "defaults::wheel_mass_kg",
        deserialize_with = "check::positive"
    )]
    pub wheel_mass_kg: f64,
    /// Rapier substeps per plant step.
    #[serde(default = "defaults::substeps")]
    pub substeps: u8,
}

impl Default for RapierSpec {
    fn default() -> Self {
        RapierSpec {
            wheels: WheelSpec::default(),
            friction: FrictionSpec::default(),
            ground_mu: defaults::ground_mu(),
            zones: Vec::new(),
            wheel_mass_kg: defaults::wheel_mass_kg(),
            substeps: defaults::substeps(),
        }
    }
}

impl RapierSpec {
    pub fn to_settings(&self, robots_collide: bool) -> RapierSettings {
        RapierSettings {
            wheels: match self.wheels {
                WheelSpec::Contact => WheelModel::Contact,
                WheelSpec::Rollers => WheelModel::Rollers,
            },
            ground_mu: self.ground_mu,
            zones: self
                .zones
                .iter()
                .map(|z| Zone {
                    min_m: [z.min_m.0, z.min_m.1],
                    max_m: [z.max_m.0, z.max_m.1],
                    mu: z.mu,
                })
                .collect(),
            wheel_mass_kg: self.wheel_mass_kg,
            substeps: usize::from(self.substeps.max(1)),
            robots_collide,
            obstacles: Vec::new(),
        }
    }
}

/// How the Rapier plant models a wheel.
#[derive(Debug, Clone, Copy, Deserialize, Serialize, PartialEq, Eq, Default)]
#[serde(deny_unknown_fields)]
pub enum WheelSpec {
    /// One round collider per wheel; grip and roller friction by force-limited joint motors.
    #[default]
    Contact,
    /// Two staggered rows of passive barrel rollers per wheel, each on its own joint.
    Rollers,
}

/// A static obstacle.
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub enum ObstacleSpec {
    /// A box standing on the ground: centre (x, y), full size (x, y, z), turned by `yaw_rad`.
    Box {
        #[serde(deserialize_with = "check::finite2")]
        center_m: (f64, f64),
        #[serde(deserialize_with = "check::positive3")]
        size_m: [f64; 3],
        #[serde(default, deserialize_with = "check::finite")]
        yaw_rad: f64,
    },
}

impl ObstacleSpec {
    pub fn to_obstacle(&self) -> Obstacle {
        match self {
            ObstacleSpec::Box {
                center_m,
                size_m,
                yaw_rad,
            } => Obstacle {
                center_m: [center_m.0, center_m.1],
                half_extents_m: size_m.map(|v| 0.5 * v),
                yaw_rad: *yaw_rad,
            },
        }
    }
}

/// A rectangle of ground with its own friction coefficient.
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ZoneSpec {
    #[serde(default)]
    pub name: Option<String>,
    #[serde(deserialize_with = "check::finite2")]
    pub min_m: (f64, f64),
    #[serde(deserialize_with = "check::finite2")]
    pub max_m: (f64, f64),
    #[serde(deserialize_with = "check::non_negative")]
    pub mu: f64,
}

impl Default for PlantSpec {
    fn default() -> Self {
        PlantSpec::Analytic(AnalyticSpec::default())
    }
}

#[derive(Debug, Clone, Deserialize, Serialize, Default)]
#[serde(deny_unknown_fields)]
pub struct AnalyticSpec {
    #[serde(default)]
    pub friction: FrictionSpec,
}

/// Friction of the analytic model.
#[derive(Debug, Clone, Copy, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub enum FrictionSpec {
    None,
    Constant(#[serde(deserialize_with = "check::non_negative")] f64),
    Coulomb {
        #[serde(
            default = "defaults::friction_n",
            deserialize_with = "check::non_negative"
        )]
        wheel_n: f64,
        #[serde(
            default = "defaults::friction_n",
            deserialize_with = "check::non_negative"
        )]
        transverse_n: f64,
        #[serde(
            default = "defaults::smoothing_mps",
            deserialize_with = "check::positive"
        )]
        smoothing_mps: f64,
    },
}

impl Default for FrictionSpec {
    /// Coulomb friction of 5 N per wheel, both directions (the paper's "all friction forces are 5 N").
    fn default() -> Self {
        FrictionSpec::Coulomb {
            wheel_n: 5.0,
            transverse_n: 5.0,
            smoothing_mps: defaults::smoothing_mps(),
        }
    }
}

impl FrictionSpec {
    pub fn to_friction(self) -> Friction {
        match self {
            FrictionSpec::None => Friction::None,
            FrictionSpec::Constant(force_n) => Friction::Constant { force_n },
            FrictionSpec::Coulomb {
                wheel_n,
                transverse_n,
                smoothing_mps,
            } => Friction::Coulomb {
                wheel_n,
                transverse_n,
                smoothing_mps,
            },
        }
    }
}

/// One robot of a scene.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RobotSpec {
    /// Defaults to "robot" (or "robot-N" when there are several).
    #[serde(default)]
    pub name: Option<String>,
    #[serde(default)]
    pub params: ParamsSpec,
    #[serde(default)]
    pub start: PoseSpec,
    #[serde(default)]
    pub controller: ControllerSpec,
    /// What the controller sees: the true state, or encoder dead reckoning.
    #[serde(default)]
    pub sensor: SensorSpec,
    /// Defaults to holding the start pose.
    #[serde(default)]
    pub reference: Option<ReferenceSpec>,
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
        #[serde(default = "defaults::pulses_per_rev")]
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
                pulses_per_rev * if quadrature { 4 } else { 1 },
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
    #[serde(default, deserialize_with = "check::opt_positive")]
    pub base_radius_m: Option<f64>,
    #[serde(default, deserialize_with = "check::opt_positive")]
    pub wheel_radius_m: Option<f64>,
    #[serde(default, deserialize_with = "check::opt_positive")]
    pub mass_kg: Option<f64>,
    #[serde(default, deserialize_with = "check::opt_positive")]
    pub inertia_kg_m2: Option<f64>,
    #[serde(default, deserialize_with = "check::opt_positive")]
    pub alpha_n_per_v: Option<f64>,
    #[serde(default, deserialize_with = "check::opt_non_negative")]
    pub beta_n_s_per_m: Option<f64>,
    #[serde(default, deserialize_with = "check::opt_positive")]
    pub voltage_limit_v: Option<f64>,
}

impl ParamsSpec {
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
    #[serde(default, deserialize_with = "check::finite")]
    pub x: f64,
    #[serde(default, deserialize_with = "check::finite")]
    pub y: f64,
    #[serde(default, deserialize_with = "check::finite")]
    pub theta: f64,
}

impl PoseSpec {
    pub fn to_vec(self) -> Vec3 {
        Vec3::new(self.x, self.y, self.theta)
    }
}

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
    Exact,
    Tanh(#[serde(deserialize_with = "check::positive")] f64),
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

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct AdaptiveSpec {
    #[serde(default = "defaults::k_p", deserialize_with = "check::positive3")]
    pub k_p: [f64; 3],
    #[serde(default = "defaults::k", deserialize_with = "check::positive3")]
    pub k: [f64; 3],
    #[serde(default)]
    pub sign: SignSpec,
    #[serde(default)]
    pub saturation: Saturation,
    #[serde(default = "defaults::lambda", deserialize_with = "check::non_negative")]
    pub lambda_m: f64,
    #[serde(default = "defaults::lambda", deserialize_with = "check::non_negative")]
    pub lambda_j: f64,
    #[serde(default = "defaults::lambda", deserialize_with = "check::non_negative")]
    pub lambda_k: f64,
    /// e-modification time constant τ of (16)–(18); absent = plain laws (12)–(14).
    #[serde(default, deserialize_with = "check::opt_non_negative")]
    pub tau: Option<f64>,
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
    #[serde(default = "defaults::m_range", deserialize_with = "check::range")]
    pub m_range_kg: (f64, f64),
    #[serde(default = "defaults::j_range", deserialize_with = "check::range")]
    pub j_range_kg_m2: (f64, f64),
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

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct FixedSpec {
    #[serde(default = "defaults::k_p", deserialize_with = "check::positive3")]
    pub k_p: [f64; 3],
    #[serde(default = "defaults::k", deserialize_with = "check::positive3")]
    pub k: [f64; 3],
    #[serde(default)]
    pub sign: SignSpec,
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

#[derive(Debug, Clone, Copy, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ScriptStep {
    #[serde(deserialize_with = "check::non_negative")]
    pub at_s: f64,
    #[serde(deserialize_with = "check::finite3")]
    pub volts: [f64; 3],
}

#[derive(Debug, Clone, Copy, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct SineSpec {
    #[serde(deserialize_with = "check::finite")]
    pub amplitude_v: f64,
    #[serde(deserialize_with = "check::non_negative")]
    pub frequency_hz: f64,
    #[serde(default, deserialize_with = "check::finite")]
    pub phase_rad: f64,
    #[serde(default, deserialize_with = "check::finite")]
    pub offset_v: f64,
}

/// Limits of a path or smooth goal.
#[derive(Debug, Clone, Copy, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct LimitsSpec {
    #[serde(default = "defaults::speed_mps", deserialize_with = "check::positive")]
    pub speed_mps: f64,
    #[serde(default = "defaults::accel_mps2", deserialize_with = "check::positive")]
    pub accel_mps2: f64,
    #[serde(
        default = "defaults::turn_rate_rad_s",
        deserialize_with = "check::positive"
    )]
    pub turn_rate_rad_s: f64,
    #[serde(
        default = "defaults::turn_accel_rad_s2",
        deserialize_with = "check::positive"
    )]
    pub turn_accel_rad_s2: f64,
}

impl Default for LimitsSpec {
    fn default() -> Self {
        let l = Limits::default();
        LimitsSpec {
            speed_mps: l.speed_mps,
            accel_mps2: l.accel_mps2,
            turn_rate_rad_s: l.turn_rate_rad_s,
            turn_accel_rad_s2: l.turn_accel_rad_s2,
        }
    }
}

impl LimitsSpec {
    pub fn to_limits(self) -> Limits {
        Limits {
            speed_mps: self.speed_mps,
            accel_mps2: self.accel_mps2,
            turn_rate_rad_s: self.turn_rate_rad_s,
            turn_accel_rad_s2: self.turn_accel_rad_s2,
        }
    }
}

/// Heading rule of a curve.
#[derive(Debug, Clone, Copy, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub enum HeadingSpec {
    /// A constant heading (rad).
    Fixed(#[serde(deserialize_with = "check::finite")] f64),
    /// The direction of travel plus this offset (rad).
    Tangent(#[serde(deserialize_with = "check::finite")] f64),
}

impl HeadingSpec {
    fn to_heading(self) -> Heading {
        match self {
            HeadingSpec::Fixed(t) => Heading::Fixed(t),
            HeadingSpec::Tangent(offset_rad) => Heading::Tangent { offset_rad },
        }
    }
}

fn default_heading() -> HeadingSpec {
    HeadingSpec::Fixed(std::f64::consts::FRAC_PI_2)
}

/// What a robot should follow.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub enum ReferenceSpec {
    /// A fixed pose, reached by a raw step (the paper's stabilization problem).
    Pose(PoseSpec),
    /// A smooth goal: go from the start pose to `pose` along a limited C² path.
    Goal {
        pose: PoseSpec,
        #[serde(default)]
        limits: LimitsSpec,
        /// When to set off (s).
        #[serde(default, deserialize_with = "check::non_negative")]
        start_s: f64,
    },
    /// A C² path through the listed poses (the robot's start pose is not added).
    Path {
        #[serde(deserialize_with = "check::at_least_two")]
        poses: Vec<PoseSpec>,
        #[serde(default)]
        limits: LimitsSpec,
        #[serde(default, deserialize_with = "check::non_negative")]
        start_s: f64,
    },
    /// §4.3: origin + velocity·t.
    Line {
        #[serde(default, deserialize_with = "check::finite2")]
        origin_m: (f64, f64),
        #[serde(deserialize_with = "check::finite2")]
        velocity_mps: (f64, f64),
        #[serde(default = "default_heading")]
        heading: HeadingSpec,
    },
    /// §4.4: centre + (r₁ cos(φ₀ + ωt), r₂ sin(φ₀ + ωt)).
    Ellipse {
        #[serde(default, deserialize_with = "check::finite2")]
        center_m: (f64, f64),
        #[serde(deserialize_with = "check::positive2")]
        radii_m: (f64, f64),
        #[serde(deserialize_with = "check::finite")]
        omega_rad_s: f64,
        #[serde(default, deserialize_with = "check::finite")]
        phase_rad: f64,
        #[serde(default = "default_heading")]
        heading: HeadingSpec,
    },
    /// A figure-eight (lemniscate of Gerono) of width 2·size.0 and height size.1.
    FigureEight {
        #[serde(default, deserialize_with = "check::finite2")]
        center_m: (f64, f64),
        #[serde(deserialize_with = "check::positive2")]
        size_m: (f64, f64),
        #[serde(deserialize_with = "check::finite")]
        omega_rad_s: f64,
        #[serde(default, deserialize_with = "check::finite")]
        phase_rad: f64,
        #[serde(default = "default_heading")]
        heading: HeadingSpec,
    },
}

impl ReferenceSpec {
    /// Builds the reference for a robot that starts at `start`.
    pub fn build(&self, start: Vec3) -> Result<Reference, PathError> {
        let v2 = |p: (f64, f64)| Vector2::new(p.0, p.1);
        Ok(match self {
            ReferenceSpec::Pose(p) => Reference::Pose(p.to_vec()),
            ReferenceSpec::Goal {
                pose,
                limits,
                start_s,
            } => Reference::Path(Path::through(
                &[start, pose.to_vec()],
                limits.to_limits(),
                *start_s,
            )?),
            ReferenceSpec::Path {
                poses,
                limits,
                start_s,
            } => {
                let poses: Vec<Vec3> = poses.iter().map(|p| p.to_vec()).collect();
                Reference::Path(Path::through(&poses, limits.to_limits(), *start_s)?)
            }
            ReferenceSpec::Line {
                origin_m,
                velocity_mps,
                heading,
            } => Reference::Line {
                origin_m: v2(*origin_m),
                velocity_mps: v2(*velocity_mps),
                heading: heading.to_heading(),
            },
            ReferenceSpec::Ellipse {
                center_m,
                radii_m,
                omega_rad_s,
                phase_rad,
                heading,
            } => Reference::Ellipse {
                center_m: v2(*center_m),
                radii_m: v2(*radii_m),
                omega_rad_s: *omega_rad_s,
                phase_rad: *phase_rad,
                heading: heading.to_heading(),
            },
            ReferenceSpec::FigureEight {
                center_m,
                size_m,
                omega_rad_s,
                phase_rad,
                heading,
            } => Reference::FigureEight {
                center_m: v2(*center_m),
                size_m: v2(*size_m),
                omega_rad_s: *omega_rad_s,
                phase_rad: *phase_rad,
                heading: heading.to_heading(),
            },
        })
    }
}

/// A timed event.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct EventSpec {
    /// When it happens (s).
    #[serde(deserialize_with = "check::non_negative")]
    pub at_s: f64,
    /// Which robot, by name; absent = every robot.
    #[serde(default)]
    pub robot: Option<String>,
    pub action: ActionSpec,
}

/// What an event does.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub enum ActionSpec {
    /// Set the true mass (kg), e.g. a payload put on.
    SetMass(#[serde(deserialize_with = "check::positive")] f64),
    /// Set the true moment of inertia (kg·m²).
    SetInertia(#[serde(deserialize_with = "check::positive")] f64),
    /// Add a payload (negative values take one off).
    AddPayload {
        #[serde(deserialize_with = "check::finite")]
        mass_kg: f64,
        #[serde(default, deserialize_with = "check::finite")]
        inertia_kg_m2: f64,
    },
    /// Change the friction under the robot.
    SetFriction(FrictionSpec),
    /// A shove: a horizontal impulse (N·s) on the chassis, in world x and y.
    Push {
        #[serde(deserialize_with = "check::finite2")]
        impulse_n_s: (f64, f64),
    },
    /// A new smooth goal, from the robot's current reference pose.
    NewGoal {
        pose: PoseSpec,
        #[serde(default)]
        limits: LimitsSpec,
    },
    /// A new C² path from the robot's current reference pose through these poses.
    NewPath {
        #[serde(deserialize_with = "check::at_least_one")]
        poses: Vec<PoseSpec>,
        #[serde(default)]
        limits: LimitsSpec,
    },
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
        ControllerSpec::Adaptive(a) => Box::new(Backstepping::adaptive(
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
                anti_windup: a.anti_windup,
                m_range_kg: a.m_range_kg,
                j_range_kg_m2: a.j_range_kg_m2,
                k_range_n: a.k_range_n,
            },
        )),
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

/// The RON dialect of scene files: `Some(..)` may be left out, and enum variants wrapping a struct
/// may be written `Adaptive(k_p: ..)` instead of `Adaptive((k_p: ..))`.
fn ron_options() -> ron::Options {
    ron::Options::default().with_default_extension(
        ron::extensions::Extensions::IMPLICIT_SOME
            | ron::extensions::Extensions::UNWRAP_VARIANT_NEWTYPES,
    )
}

impl Scene {
    /// Reads and validates a scene file.
    pub fn load(path: &FsPath) -> Result<Scene, SceneError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| SceneError::Io {
            file: file.clone(),
            reason: e.to_string(),
        })?;
        let mut scene = Scene::parse(&text, &file)?;
        if scene.name.is_none() {
            scene.name = path.file_stem().map(|s| s.to_string_lossy().into_owned());
        }
        Ok(scene)
    }

    /// Parses and validates scene text; `file` names it in errors.
    pub fn parse(text: &str, file: &str) -> Result<Scene, SceneError> {
        let mut scene: Scene = ron_options().from_str(text).map_err(|e| {
            let (line, column) = (e.span.start.line, e.span.start.col);
            let mut reason = e.code.to_string();
            // The value checks do not know their field; name it from the text before the error.
            if reason.starts_with("expected")
                && let Some(field) = field_before(text, line, column)
            {
                reason = format!("`{field}`: {reason}");
            }
            SceneError::Parse {
                file: file.to_string(),
                line,
                column,
                reason,
            }
        })?;
        scene.validate(file)?;
        Ok(scene)
    }

    /// The same scene on the Rapier plant with roller wheels: its own Rapier settings if it has
    /// them (zones, grip), else the defaults with its friction; the step made fine enough for
    /// the rollers.
    pub fn on_roller_wheels(&self) -> Scene {
        let mut s = self.clone();
        let spec = match &self.plant {
            PlantSpec::Rapier(r) => r.clone(),
            PlantSpec::Analytic(a) => RapierSpec {
                friction: a.friction,
                ..RapierSpec::default()
            },
        };
        s.plant = PlantSpec::Rapier(RapierSpec {
            wheels: WheelSpec::Rollers,
            ..spec
        });
        s.dt_s = s.dt_s.min(crate::plant::ROLLERS_DT_S);
        s
    }

    /// The scene's name, for tables.
    pub fn display_name(&self) -> &str {
        self.name.as_deref().unwrap_or("scene")
    }

    /// Robot names, defaulted and unique.
    pub fn robot_names(&self) -> Vec<String> {
        let many = self.robots.len() > 1;
        self.robots
            .iter()
            .enumerate()
            .map(|(i, r)| {
                r.name.clone().unwrap_or_else(|| {
                    if many {
                        format!("robot-{}", i + 1)
                    } else {
                        "robot".into()
                    }
                })
            })
            .collect()
    }

    /// Plant steps per control tick.
    pub fn steps_per_control(&self) -> u64 {
        (1.0 / (self.control_rate_hz * self.dt_s)).round().max(1.0) as u64
    }

    /// Plant steps per telemetry row.
    pub fn steps_per_record(&self) -> u64 {
        (1.0 / (self.record_rate_hz * self.dt_s)).round().max(1.0) as u64
    }

    fn validate(&mut self, file: &str) -> Result<(), SceneError> {
        let invalid = |place: String, reason: String| SceneError::Invalid {
            file: file.to_string(),
            place,
            reason,
        };
        let ratio = 1.0 / (self.control_rate_hz * self.dt_s);
        if ratio < 1.0 - 1e-9 || (ratio - ratio.round()).abs() > 1e-6 * ratio {
            return Err(invalid(
                "control_rate_hz".into(),
                format!(
                    "the control period 1/{} Hz must be a whole number of plant steps of dt_s = {} s",
                    self.control_rate_hz, self.dt_s
                ),
            ));
        }
        if self.dt_s > 0.1 {
            return Err(invalid(
                "dt_s".into(),
                format!(
                    "{} s is too coarse for the plant; use at most 0.1 s",
                    self.dt_s
                ),
            ));
        }
        if let PlantSpec::Rapier(r) = &self.plant {
            let wheels = r.to_settings(self.robots_collide).wheels;
            if let Some(max_s) = wheels.max_step_exceeded(self.dt_s) {
                return Err(invalid(
                    "dt_s".into(),
                    format!(
                        "{} s is too coarse for `wheels: Rollers`: the rollers bounce off the ground above {max_s} s (`wheels: Contact` runs at coarser steps)",
                        self.dt_s,
                    ),
                ));
            }
            for (i, z) in r.zones.iter().enumerate() {
                if !(z.min_m.0 < z.max_m.0 && z.min_m.1 < z.max_m.1) {
                    return Err(invalid(
                        format!("plant.zones[{i}]"),
                        format!(
                            "min_m {:?} must be below max_m {:?} in x and y",
                            z.min_m, z.max_m
                        ),
                    ));
                }
            }
        }
        let names = self.robot_names();
        for (i, n) in names.iter().enumerate() {
            if names[..i].contains(n) {
                return Err(invalid(
                    format!("robots[{i}].name"),
                    format!("the name \"{n}\" is used by another robot"),
                ));
            }
        }
        for (i, r) in self.robots.iter().enumerate() {
            if let Some(reference) = &r.reference {
                reference
                    .build(r.start.to_vec())
                    .map_err(|e| invalid(format!("robots[{i}].reference"), e.to_string()))?;
            }
        }
        for (i, e) in self.events.iter().enumerate() {
            if let Some(n) = &e.robot
                && !names.contains(n)
            {
                return Err(invalid(
                    format!("events[{i}].robot"),
                    format!("no robot is named \"{n}\" (robots: {})", names.join(", ")),
                ));
            }
            if e.at_s > self.duration_s {
                return Err(invalid(
                    format!("events[{i}].at_s"),
                    format!(
                        "{} s is after the end of the scene ({} s)",
                        e.at_s, self.duration_s
                    ),
                ));
            }
        }
        // Mass and inertia must stay positive through every payload change.
        self.events.sort_by(|a, b| a.at_s.total_cmp(&b.at_s));
        for (r, name) in self.robots.iter().zip(&names) {
            let p = r.params.to_params();
            let (mut m, mut j) = (p.mass_kg, p.inertia_kg_m2);
            for (i, e) in self.events.iter().enumerate() {
                if e.robot.as_ref().is_some_and(|n| n != name) {
                    continue;
                }
                match e.action {
                    ActionSpec::SetMass(v) => m = v,
                    ActionSpec::SetInertia(v) => j = v,
                    ActionSpec::AddPayload {
                        mass_kg,
                        inertia_kg_m2,
                    } => {
                        m += mass_kg;
                        j += inertia_kg_m2;
                    }
                    _ => {}
                }
                if m <= 0.0 || j <= 0.0 {
                    return Err(invalid(
                        format!("events[{i}].action"),
                        format!(
                            "robot \"{name}\" would be left with mass {m} kg and inertia {j} kg·m²; both must stay > 0"
                        ),
                    ));
                }
            }
        }
        Ok(())
    }
}

/// The last `name:` on `line` before `column` (1-based), if any.
fn field_before(text: &str, line: usize, column: usize) -> Option<String> {
    let l = text.lines().nth(line.checked_sub(1)?)?;
    let head: String = l.chars().take(column.saturating_sub(1)).collect();
    let colon = head.rfind(':')?;
    let name: String = head[..colon]
        .trim_end()
        .chars()
        .rev()
        .take_while(|c| c.is_alphanumeric() || *c == '_')
        .collect::<Vec<_>>()
        .into_iter()
        .rev()
        .collect();
    if name.is_empty() { None } else { Some(name) }
}

mod defaults {
    pub fn dt_s() -> f64 {
        0.001
    }
    pub fn control_rate_hz() -> f64 {
        1000.0
    }
    pub fn record_rate_hz() -> f64 {
        100.0
    }
    pub fn friction_n() -> f64 {
        5.0
    }
    pub fn smoothing_mps() -> f64 {
        0.005
    }
    use crate::control::{AdaptOptions, Gains};
    pub fn k_p() -> [f64; 3] {
        Gains::default().k_p.into()
    }
    pub fn k() -> [f64; 3] {
        Gains::default().k.into()
    }
    pub fn lambda() -> f64 {
        AdaptOptions::default().lambda_m
    }
    pub fn m_range() -> (f64, f64) {
        AdaptOptions::default().m_range_kg
    }
    pub fn j_range() -> (f64, f64) {
        AdaptOptions::default().j_range_kg_m2
    }
    pub fn k_range() -> (f64, f64) {
        AdaptOptions::default().k_range_n
    }
    pub fn ground_mu() -> f64 {
        1.0
    }
    pub fn wheel_mass_kg() -> f64 {
        0.5
    }
    pub fn substeps() -> u8 {
        1
    }
    pub fn pulses_per_rev() -> u32 {
        300
    }
    pub fn velocity_window_s() -> f64 {
        // Measured on paper-ellipse with encoders: 20 ms gave 9.6 mm last-half RMS, 50 ms 7.8 mm,
        // 100 ms 10.6 mm (count noise against lag).
        0.05
    }
    pub fn yes() -> bool {
        true
    }
    pub fn speed_mps() -> f64 {
        super::Limits::default().speed_mps
    }
    pub fn accel_mps2() -> f64 {
        super::Limits::default().accel_mps2
    }
    pub fn turn_rate_rad_s() -> f64 {
        super::Limits::default().turn_rate_rad_s
    }
    pub fn turn_accel_rad_s2() -> f64 {
        super::Limits::default().turn_accel_rad_s2
    }
}
