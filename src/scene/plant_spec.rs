//! The plant part of a scene: analytic or Rapier, wheel model, friction, zones and obstacles.

use super::{check, defaults};
use crate::plant::{Friction, Obstacle, RapierSettings, WheelModel, Zone};
use serde::{Deserialize, Serialize};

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
    /// How the wheels are modelled; default `Contact`.
    #[serde(default)]
    pub wheels: WheelSpec,
    /// F_W as a torque on each hub, F_T across the rollers, both F·tanh(v/v_s) of the wheel's
    /// speeds on the ground, as in model (4).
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
    /// Rapier substeps per plant step; unset, the wheel model's own (2 for `Contact`, 3 for
    /// `Rollers`: see `WheelModel::default_substeps`).
    #[serde(
        default,
        deserialize_with = "check::opt_whole",
        skip_serializing_if = "Option::is_none"
    )]
    pub substeps: Option<u8>,
}

impl Default for RapierSpec {
    fn default() -> Self {
        RapierSpec {
            wheels: WheelSpec::default(),
            friction: FrictionSpec::default(),
            ground_mu: defaults::ground_mu(),
            zones: Vec::new(),
            wheel_mass_kg: defaults::wheel_mass_kg(),
            substeps: None,
        }
    }
}

impl RapierSpec {
    /// The plant's settings, with `robots_collide` and no obstacles yet (the scene adds its own,
    /// as [`PlantSpec::rapier_settings`] does).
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
            substeps: self.substeps.map(usize::from),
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
        /// Centre of its footprint, (x, y) (m, world frame).
        #[serde(deserialize_with = "check::finite2")]
        center_m: (f64, f64),
        /// Full size along its own x, y and up (m), each > 0.
        #[serde(deserialize_with = "check::positive3")]
        size_m: [f64; 3],
        /// Its heading about the vertical (rad); default 0.
        #[serde(default, deserialize_with = "check::finite")]
        yaw_rad: f64,
    },
}

impl ObstacleSpec {
    /// The obstacle the Rapier plant builds (half extents from the full size).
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
    /// A label for whoever reads the scene ("ice"); the run does not use it.
    #[serde(default)]
    pub name: Option<String>,
    /// The corner of least x and y (m, world frame).
    #[serde(deserialize_with = "check::finite2")]
    pub min_m: (f64, f64),
    /// The corner of greatest x and y (m, world frame).
    #[serde(deserialize_with = "check::finite2")]
    pub max_m: (f64, f64),
    /// Friction coefficient of the wheels on this patch (≥ 0).
    #[serde(deserialize_with = "check::non_negative")]
    pub mu: f64,
}

impl Default for PlantSpec {
    fn default() -> Self {
        PlantSpec::Analytic(AnalyticSpec::default())
    }
}

/// The analytic plant's settings in a scene.
#[derive(Debug, Clone, Deserialize, Serialize, Default)]
#[serde(deny_unknown_fields)]
pub struct AnalyticSpec {
    /// The wheel friction f̄ of model (4); default Coulomb, 5 N per wheel.
    #[serde(default)]
    pub friction: FrictionSpec,
}

/// Friction of the analytic model.
#[derive(Debug, Clone, Copy, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub enum FrictionSpec {
    /// No friction.
    None,
    /// F_Wi = F_Ti = this on every wheel at all times (N, ≥ 0).
    Constant(#[serde(deserialize_with = "check::non_negative")] f64),
    /// Coulomb forces opposing each wheel's rolling and transverse speed, F·tanh(v / v_s).
    Coulomb {
        /// F_W: the rolling-direction force on each wheel (N); default 5.
        #[serde(
            default = "defaults::friction_n",
            deserialize_with = "check::non_negative"
        )]
        wheel_n: f64,
        /// F_T: the transverse (roller-direction) force on each wheel (N); default 5.
        #[serde(
            default = "defaults::friction_n",
            deserialize_with = "check::non_negative"
        )]
        transverse_n: f64,
        /// v_s of the smoothing (m/s); default 0.005.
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
    /// The plants' [`Friction`], as written.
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
