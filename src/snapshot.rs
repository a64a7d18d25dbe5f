//! `Snapshot`: a plain-data picture of a running scene — poses, wheel angles, goals, paths,
//! estimates, ground zones — for renderers and other observers. It holds no Rapier or ECS type, so
//! a renderer never touches the simulation's internals.

use crate::control::Estimates;
use crate::plant::{Obstacle, PayloadBox, RollerLayout, Zone};

/// The whole scene at one instant.
#[derive(Debug, Clone, PartialEq)]
pub struct Snapshot {
    pub t_s: f64,
    /// "analytic" or "rapier".
    pub plant: String,
    pub robots: Vec<RobotSnapshot>,
    /// Patches of ground with their own friction.
    pub zones: Vec<Zone>,
    /// Static boxes and walls.
    pub obstacles: Vec<Obstacle>,
}

/// One robot at one instant.
#[derive(Debug, Clone, PartialEq)]
pub struct RobotSnapshot {
    pub name: String,
    /// True pose (x m, y m, θ rad).
    pub pose: [f64; 3],
    /// The pose the controller believes (dead reckoning with encoders, else the true pose).
    pub measured_pose: [f64; 3],
    /// Chassis centre height (m), where the plant has one.
    pub chassis_height_m: Option<f64>,
    /// Base radius L and wheel radius r (m), for drawing.
    pub base_radius_m: f64,
    pub wheel_radius_m: f64,
    /// Hub angles relative to the chassis (rad).
    pub wheel_angles_rad: [f64; 3],
    /// Roller angles (rad) per wheel, for wheel models with rollers; empty otherwise.
    pub roller_angles_rad: Vec<Vec<f64>>,
    /// Where the rollers sit on each hub, for wheel models with rollers.
    pub roller_layout: Option<RollerLayout>,
    /// The reference pose now, and the goal pose for pose goals.
    pub reference_pose: [f64; 3],
    pub goal: Option<[f64; 3]>,
    /// Where the robot has been, one point per telemetry tick (m).
    pub trail: Vec<[f64; 2]>,
    /// Where the measured pose has been, when it differs from the truth (encoders).
    pub measured_trail: Vec<[f64; 2]>,
    /// The reference over the whole run (m), sampled for drawing.
    pub reference_path: Vec<[f64; 2]>,
    pub estimates: Option<Estimates>,
    pub mass_kg: f64,
    /// Payload boxes riding on the chassis (plants that simulate them as bodies).
    pub payloads: Vec<PayloadBox>,
}
