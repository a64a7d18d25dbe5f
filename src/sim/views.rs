//! What a `Sim` hands out about its robots, as plain data: a telemetry row per recorded tick, a
//! robot now (`Sim::robot_view`), a quick brief (`Sim::snapshot_robot`).

use crate::control::{ControlOutput, Estimates};
use crate::plant::RobotState;
use crate::reference::RefSample;
use crate::robot::Vec3;

/// What `Sim::snapshot_robot` tells.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobotBrief {
    /// True pose (x m, y m, θ rad).
    pub pose: [f64; 3],
    /// |Ż_r| now (mixed units: a "still" test).
    pub reference_speed: f64,
    /// Z_r now (x m, y m, θ rad).
    pub reference_pose: [f64; 3],
    /// True twist (m/s, m/s, rad/s).
    pub twist: [f64; 3],
    /// True mass now (kg).
    pub mass_kg: f64,
    /// The controller's m̂, Ĵ, k̂ now; `None` for controllers without any.
    pub estimates: Option<Estimates>,
}

/// What [`Sim::robot_view`](super::Sim::robot_view) tells: one robot now.
#[derive(Debug, Clone, Copy)]
pub struct RobotView {
    /// The plant's state now.
    pub state: RobotState,
    /// What the controller saw at the last tick.
    pub measured: RobotState,
    /// (Z_r, Ż_r, Z̈_r) now.
    pub reference: RefSample,
    /// The voltages held until the next control tick.
    pub output: ControlOutput,
    /// The controller's m̂, Ĵ, k̂ now; `None` for controllers without any.
    pub estimates: Option<Estimates>,
    /// (f̂_W, f̂_T) (N) of a controller that identifies the friction.
    pub friction_hat_n: Option<[f64; 2]>,
    /// True mass now (kg), payloads included.
    pub mass_kg: f64,
    /// True moment of inertia now (kg·m²), payloads included.
    pub inertia_kg_m2: f64,
}

/// One telemetry row: what robot `robot` sensed, was asked and did at `t_s`.
#[derive(Debug, Clone, Copy)]
pub struct Row {
    /// Simulated time of the row (s).
    pub t_s: f64,
    /// The robot's index in the scene.
    pub robot: usize,
    /// The true state.
    pub state: RobotState,
    /// What the controller saw (the true state unless the robot uses encoders).
    pub measured: RobotState,
    /// (Z_r, Ż_r, Z̈_r) at `t_s`.
    pub reference: RefSample,
    /// Pose error with the heading wrapped.
    pub error: Vec3,
    /// The last control tick's voltages, held until the next.
    pub output: ControlOutput,
    /// The controller's m̂, Ĵ, k̂; `None` for controllers without any.
    pub estimates: Option<Estimates>,
    /// (f̂_W, f̂_T) (N) of a controller that identifies the friction.
    pub friction_hat_n: Option<[f64; 2]>,
    /// True mass (kg), payloads included.
    pub mass_kg: f64,
    /// True moment of inertia (kg·m²), payloads included.
    pub inertia_kg_m2: f64,
}
