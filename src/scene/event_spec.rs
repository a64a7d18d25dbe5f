//! Timed events of a scene: payloads, mass changes, friction, pushes, new goals and paths.

use super::check;
use super::{FrictionSpec, LimitsSpec, PoseSpec};
use serde::{Deserialize, Serialize};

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
        #[serde(deserialize_with = "check::at_least_one_pose")]
        poses: Vec<PoseSpec>,
        #[serde(default)]
        limits: LimitsSpec,
    },
}
