//! A robot of the loop: one entity with its components, plain data that the systems
//! (`systems`) read and write. Every robot has all of them; nothing here steps physics (the
//! plant does) or decides threading (`lanes` does).

use crate::control::{ControlOutput, Controller};
use crate::metrics::Accumulator;
use crate::plant::RobotState;
use crate::reference::{RefSample, Reference};
use crate::robot::{RobotParams, Vec3};
use crate::sensor::Sensor;

/// One robot: its index in telemetry, its name, the parameters the scene gave it, and its
/// components.
///
/// Aligned to 128 bytes (two cache lines, the pair an adjacent-line prefetcher fetches) so that
/// robots written by two threads — the last of one lane, the first of the next — never share a
/// line (see `lanes`).
#[repr(align(128))]
#[derive(serde::Serialize, serde::Deserialize)]
pub(super) struct Robot {
    /// Index of the robot in the scene, in telemetry and in snapshots.
    pub(super) id: usize,
    pub(super) name: String,
    /// The scene's parameters (the plant holds the true mass now).
    pub(super) params: RobotParams,
    pub(super) drive: Drive,
    pub(super) tracking: Tracking,
    pub(super) sensed: Sensed,
    pub(super) log: Log,
}

/// The controller and the voltages it holds until its next tick.
#[derive(serde::Serialize, serde::Deserialize)]
pub(super) struct Drive {
    #[serde(with = "crate::control::saved_boxed")]
    pub(super) controller: Box<dyn Controller>,
    pub(super) output: ControlOutput,
    /// The robot's supply (V), for PWM quantisation.
    pub(super) voltage_limit_v: f64,
    /// Its friction factor drawn from `realism.friction_scale`, for friction set by events too.
    pub(super) friction_scale: f64,
    /// The payloads put on it (kg, kg·m²), last on last: what `RemovePayload` takes off.
    pub(super) payloads: Vec<(f64, f64)>,
}

/// What the robot follows: its reference, and for pose goals the goal (settling) and the start–goal
/// segment (straightness).
#[derive(serde::Serialize, serde::Deserialize)]
pub(super) struct Tracking {
    pub(super) reference: Reference,
    /// The scene's own reference, to go back to after the user drove the robot by hand.
    pub(super) scene_reference: Reference,
    pub(super) goal: Option<Vec3>,
    pub(super) segment: Option<([f64; 2], [f64; 2])>,
}

/// The robot's sensor, and this tick's true and measured state and reference.
#[derive(serde::Serialize, serde::Deserialize)]
pub(super) struct Sensed {
    pub(super) sensor: Sensor,
    /// The plant's state: what the figures judge.
    pub(super) state: RobotState,
    /// What the sensor reports: what the controller sees.
    pub(super) measured: RobotState,
    pub(super) reference: RefSample,
    pub(super) height_m: Option<f64>,
    /// Seeded imperfections between the plant and the controller, if the scene asks for any.
    pub(super) realism: Option<crate::realism::Realism>,
}

/// What the run leaves behind: the figures, and the points the robot (and its estimate) passed,
/// one per telemetry tick, for snapshots.
#[derive(serde::Serialize, serde::Deserialize)]
pub(super) struct Log {
    pub(super) metrics: Accumulator,
    #[serde(serialize_with = "super::saving::trail")]
    pub(super) trail: Vec<[f64; 2]>,
    #[serde(serialize_with = "super::saving::trail")]
    pub(super) measured_trail: Vec<[f64; 2]>,
    /// Which recorded ticks the trails keep (they stay under MAX_TRAIL_POINTS).
    pub(super) trail_keep: crate::thin::Keep,
}

/// The most points a robot's trail holds; longer runs keep evenly spaced ones.
pub(super) const MAX_TRAIL_POINTS: usize = 1 << 20;
