//! `Snapshot`: a plain-data picture of a running scene — poses, wheel angles, goals, paths,
//! estimates, ground zones — for renderers and other observers. It holds no Rapier or ECS type, so
//! a renderer never touches the simulation's internals.

use crate::control::Estimates;
use crate::plant::{Obstacle, PayloadBox, RollerLayout, Zone};

/// One colour per robot, in scene order (Tableau 10), sRGB: the renderer's and the logs'.
pub const ROBOT_RGB: [[u8; 3]; 10] = [
    [31, 119, 180],
    [214, 39, 40],
    [44, 160, 44],
    [255, 127, 14],
    [148, 103, 189],
    [140, 86, 75],
    [227, 119, 194],
    [127, 127, 127],
    [188, 189, 34],
    [23, 190, 207],
];

/// The whole scene at one instant.
#[derive(Debug, Clone, PartialEq)]
pub struct Snapshot {
    /// Simulated time (s).
    pub t_s: f64,
    /// "analytic" or "rapier".
    pub plant: String,
    /// Every robot, in the scene's order.
    pub robots: Vec<RobotSnapshot>,
    /// Patches of ground with their own friction.
    pub zones: Vec<Zone>,
    /// Static boxes and walls.
    pub obstacles: Vec<Obstacle>,
}

/// One robot at one instant.
#[derive(Debug, Clone, PartialEq)]
pub struct RobotSnapshot {
    /// The robot's name in the scene.
    pub name: String,
    /// True pose (x m, y m, θ rad).
    pub pose: [f64; 3],
    /// The pose the controller believes (dead reckoning with encoders, else the true pose).
    pub measured_pose: [f64; 3],
    /// Chassis centre height (m), where the plant has one.
    pub chassis_height_m: Option<f64>,
    /// Base radius L and wheel radius r (m), for drawing.
    pub base_radius_m: f64,
    /// r: wheel radius (m).
    pub wheel_radius_m: f64,
    /// Hub angles relative to the chassis (rad).
    pub wheel_angles_rad: [f64; 3],
    /// Roller angles (rad) per wheel, for wheel models with rollers; empty otherwise.
    pub roller_angles_rad: Vec<Vec<f64>>,
    /// Where the rollers sit on each hub, for wheel models with rollers.
    pub roller_layout: Option<RollerLayout>,
    /// The reference pose now, and the goal pose for pose goals.
    pub reference_pose: [f64; 3],
    /// The end pose of the current pose goal or path (x m, y m, θ rad); `None` for curves.
    pub goal: Option<[f64; 3]>,
    /// Where the robot has been, one point per telemetry tick (m).
    pub trail: Vec<[f64; 2]>,
    /// Where the measured pose has been, when it differs from the truth (encoders).
    pub measured_trail: Vec<[f64; 2]>,
    /// The reference over the whole run (m), sampled for drawing.
    pub reference_path: Vec<[f64; 2]>,
    /// The controller's m̂, Ĵ, k̂; `None` for controllers without any.
    pub estimates: Option<Estimates>,
    /// True mass now (kg), payloads included.
    pub mass_kg: f64,
    /// Payload boxes riding on the chassis (plants that simulate them as bodies).
    pub payloads: Vec<PayloadBox>,
}

impl RobotSnapshot {
    /// Where the robot's name is written (m): above the chassis and its payloads, past its reach
    /// towards +y (the base and a wheel), the point a label is centred on (the window and the offscreen frames
    /// alike).
    pub fn name_anchor_m(&self) -> [f64; 3] {
        // Above the payloads too, so that a tall box does not hide the name.
        let top = self
            .payloads
            .iter()
            .map(|p| p.center_m[2] + 0.5 * p.size_m[2])
            .fold(
                self.chassis_height_m.unwrap_or(self.wheel_radius_m),
                f64::max,
            );
        let z = top + 0.05;
        let reach = self.base_radius_m + self.wheel_radius_m;
        [self.pose[0], self.pose[1] + reach, z]
    }
}

/// Moves each label up (screen y down is +) past those placed before it that it would cover:
/// `rects` are (x, y, w, h) in pixels, top-left corners, in drawing order. Two robots side by side
/// get two readable names instead of one smudge ("» afixed ve").
pub fn unstack_labels(rects: &mut [(f32, f32, f32, f32)]) {
    for i in 0..rects.len() {
        // Each move can only uncover what is above; a few passes settle any crowd.
        for _ in 0..rects.len() {
            let (x, y, w, h) = rects[i];
            let hit = rects[..i]
                .iter()
                .find(|&&(ox, oy, ow, oh)| x < ox + ow && ox < x + w && y < oy + oh && oy < y + h);
            match hit {
                Some(&(_, oy, _, _)) => rects[i].1 = oy - h - 1.0,
                None => break,
            }
        }
    }
}
