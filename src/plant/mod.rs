//! Plants: what the controller drives. The `Plant` trait (apply voltages, advance dt, read state,
//! change mass and friction), the analytic model (4) integrated with RK4 (`analytic`), and rigid-body
//! physics with wheel contacts (`rapier`).
//!
//! A plant owns the true state and the true parameters; it never sees a controller or a reference.

mod analytic;
mod barrel;
mod rapier;
pub mod reach;

pub use analytic::AnalyticPlant;
pub use rapier::{
    Obstacle, ROLLERS_DT_S, RapierPlant, RapierSettings, RobotCargo, WheelModel, Zone,
    chassis_share,
};

use crate::robot::Vec3;

/// The true state of one robot.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct RobotState {
    /// Z₁ = (x, y, θ): metres, radians (θ is continuous, not wrapped).
    pub pose: Vec3,
    /// Z₂ = (ẋ, ẏ, θ̇): m/s, rad/s, in the world frame.
    pub twist: Vec3,
}

/// Wheel–ground friction of the analytic model (docs/model.md): f̄ = Pᵀ·F_W + [Σ F_Ti·t_i ; 0].
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum Friction {
    /// No friction.
    None,
    /// F_Wi = F_Ti = `force_n` on every wheel at all times: the paper's "all friction forces are 5 N"
    /// read literally. It cancels in x, y and leaves a constant torque 3·force·L.
    Constant {
        /// F_Wi = F_Ti on every wheel (N).
        force_n: f64,
    },
    /// Coulomb forces of fixed size opposing each wheel's rolling (F_W) and transverse (F_T) speed,
    /// smoothed as F·tanh(v / v_s) near zero speed.
    Coulomb {
        /// F_W: the rolling-direction force on each wheel (N).
        wheel_n: f64,
        /// F_T: the transverse (roller-direction) force on each wheel (N).
        transverse_n: f64,
        /// v_s of the smoothing tanh(v / v_s) (m/s).
        smoothing_mps: f64,
    },
}

impl Friction {
    /// Every force `k` times as large.
    pub fn scaled(self, k: f64) -> Friction {
        match self {
            Friction::None => Friction::None,
            Friction::Constant { force_n } => Friction::Constant {
                force_n: force_n * k,
            },
            Friction::Coulomb {
                wheel_n,
                transverse_n,
                smoothing_mps,
            } => Friction::Coulomb {
                wheel_n: wheel_n * k,
                transverse_n: transverse_n * k,
                smoothing_mps,
            },
        }
    }
}

/// A force a robot gets from what it touches (the ground, an obstacle, another robot), for drawing:
/// where it acts (m, world frame) and the force on the robot (N, world frame).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactMark {
    /// Where the force acts (m, world frame).
    pub point_m: [f64; 3],
    /// The force on the robot (N, world frame).
    pub force_n: [f64; 3],
}

/// A payload box riding on a chassis: its centre (m), full size (m) and yaw (rad).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PayloadBox {
    /// The box's centre (m, world frame).
    pub center_m: [f64; 3],
    /// Its full size along its own axes (m).
    pub size_m: [f64; 3],
    /// Its heading about the vertical (rad, world frame).
    pub yaw_rad: f64,
}

/// Where a wheel's passive rollers sit, for drawing: `rows` staggered rows of `per_row` rollers
/// whose axes lie `centre_radius_m` from the hub axis, each `2·half_length_m` long, with a surface
/// on the sphere of radius `envelope_radius_m` about the hub centre (a barrel).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RollerLayout {
    /// Staggered rows of rollers on the wheel.
    pub rows: usize,
    /// Rollers in each row.
    pub per_row: usize,
    /// Distance of each roller's axis from the hub axis (m).
    pub centre_radius_m: f64,
    /// Half a roller's length (m).
    pub half_length_m: f64,
    /// Radius of the sphere about the hub centre that the roller surfaces lie on (m).
    pub envelope_radius_m: f64,
}

/// What a plant shows beyond its robots' states, for drawing: each robot's payload boxes and
/// rollers, the contacts after the last step with their forces, the obstacles and the ground's
/// friction patches.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Looks {
    /// Robot by robot, in the plant's order.
    pub robots: Vec<RobotLooks>,
    /// The contacts after the last step, with their forces.
    pub contacts: Vec<ContactMark>,
    /// The static boxes (the Rapier plant only).
    pub obstacles: Vec<Obstacle>,
    /// The ground's friction patches (the Rapier plant only).
    pub zones: Vec<Zone>,
}

/// What one robot shows beyond its state ([`Looks`]).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RobotLooks {
    /// The payload boxes on it, for plants that simulate them as bodies.
    pub payloads: Vec<PayloadBox>,
    /// Its wheels' roller geometry, for wheel models with rollers.
    pub roller_layout: Option<RollerLayout>,
    /// Each roller's angle about its own axis (rad), per wheel, for wheel models with rollers.
    pub roller_angles_rad: Vec<Vec<f64>>,
}

/// Why a plant could not advance.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlantError {
    /// A robot's state stopped being finite or physical (fell through the ground, ran away).
    #[error("robot {robot}: the plant diverged at t = {t_s:.4} s: {detail}")]
    Diverged {
        /// The robot's index in the plant.
        robot: usize,
        /// Plant time when it was seen (s).
        t_s: f64,
        /// What was wrong: the state reached, or why it is not physical.
        detail: String,
    },
}

/// A simulated plant holding one or more robots.
pub trait Plant: Send {
    /// "analytic", "rapier", ...
    fn name(&self) -> &'static str;
    /// How many robots the plant holds (indices 0 to this − 1).
    fn robot_count(&self) -> usize;
    /// The true state of robot `robot`.
    fn state(&self, robot: usize) -> RobotState;
    /// Voltages held on robot `robot`'s motors until changed (V).
    fn set_voltages(&mut self, robot: usize, u_v: [f64; 3]);
    /// Advances every robot by `dt_s`.
    fn step(&mut self, dt_s: f64) -> Result<(), PlantError>;
    /// The true mass (kg) and inertia (kg·m²) of robot `robot`.
    fn mass_properties(&self, robot: usize) -> (f64, f64);
    /// Changes robot `robot`'s true mass and inertia (a payload put on or taken off).
    fn set_mass_properties(&mut self, robot: usize, mass_kg: f64, inertia_kg_m2: f64);
    /// Puts a payload of `mass_kg` and `inertia_kg_m2` (about its vertical axis) on robot `robot`, or
    /// takes one off when the mass is negative. Plants without bodies change the mass properties.
    fn add_payload(&mut self, robot: usize, mass_kg: f64, inertia_kg_m2: f64) {
        let (m, j) = self.mass_properties(robot);
        self.set_mass_properties(robot, m + mass_kg, j + inertia_kg_m2);
    }
    /// The mass (kg) of each wheel body, for plants that simulate wheels as bodies of their own
    /// inside the robot's mass: the chassis keeps what is left ([`chassis_share`]).
    fn wheel_mass_kg(&self) -> Option<f64> {
        None
    }
    /// Changes the friction under robot `robot`.
    fn set_friction(&mut self, robot: usize, friction: Friction);
    /// The friction under robot `robot` now (the analytic model's terms; on Rapier, the rollers').
    fn friction(&self, robot: usize) -> Friction;
    /// Each hub's angle relative to the chassis (rad, continuous), what an encoder on it measures.
    /// A positive angle rolls the robot along +D_i.
    fn wheel_angles_rad(&self, robot: usize) -> [f64; 3];
    /// A shove: an instantaneous horizontal impulse (N·s) on robot `robot`'s chassis at its centre.
    fn apply_impulse(&mut self, robot: usize, impulse_n_s: [f64; 2]);
    /// Replaces the patches of ground; false for plants that cannot have them.
    fn set_zones(&mut self, _zones: Vec<Zone>) -> bool {
        false
    }
    /// Height of the chassis centre above the ground (m), for plants that have one.
    fn chassis_height_m(&self, _robot: usize) -> Option<f64> {
        None
    }
    /// What there is to draw beyond the robots' states; nothing by default.
    fn looks(&self) -> Looks {
        Looks {
            robots: vec![RobotLooks::default(); self.robot_count()],
            ..Looks::default()
        }
    }
}
