//! The simulation loop: a scene's robots, their controllers and references, and one plant,
//! advanced in fixed steps by systems run in the order of DESIGN.md:
//! events → sense → reference → control → actuate → step → record.
//!
//! Robots are entities (`robot`: one struct of components each), each system is one function over
//! a robot's components (`systems`). The robots live in lanes, each with the plant that holds
//! exactly its robots; `lanes` runs stretches of ticks, lanes side by side on every core where
//! there are several, and is the one place that decides so. Every front end (CLI, tests,
//! benchmarks) drives this `Sim`. It owns time, events, the zero-order hold of the controllers and
//! the metrics; the plants own the physics.

mod actions;
mod build;
mod groups;
mod lanes;
mod robot;
mod saving;
mod snapshots;
mod systems;
mod views;

pub use build::{MAX_ESTIMATED_S, MAX_STEPS};
pub use lanes::one_of_many;
pub use saving::{SNAPSHOT_FORMAT, SimSnapshot, SnapshotError, TrailMark};
pub use views::{RobotBrief, RobotView, Row};

use groups::Regroup;
use lanes::{Lane, LanePlant, Threads};
use robot::*;
use systems::*;

use crate::control::{ControlInput, ControlOutput, Controller};
use crate::metrics::{Accumulator, RobotSummary, Summary, distance_to_segment};
use crate::plant::{Plant, PlantError, RobotState};
use crate::reference::{Path, PathError, Reference};
use crate::robot::{RobotParams, Vec3, wrap_angle};
use crate::scene::{ActionSpec, PlantSpec, Scene, build_controller};
use crate::sensor::Sensor;
use crate::snapshot::{RobotSnapshot, Snapshot};

/// Which plant to run a scene on (the CLI's `--plant`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PlantChoice {
    /// What the scene says.
    Scene,
    /// The analytic plant, model (4), whatever the scene says.
    Analytic,
    /// The Rapier plant, with the scene's Rapier settings or the defaults.
    Rapier,
}

/// Why a run could not start or go on.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// The duration asked for is not a finite number of seconds > 0.
    #[error("duration must be a finite number > 0 s, got {0}")]
    BadDuration(f64),
    /// A robot's state stopped being finite or physical.
    #[error("robot \"{robot}\": the plant diverged at t = {t_s:.4} s: {detail}")]
    Diverged {
        /// The robot's name.
        robot: String,
        /// Simulated time when it was seen (s).
        t_s: f64,
        /// What was wrong, as the plant tells it.
        detail: String,
    },
    /// The run would take too long: over the most plant steps, or over an hour at the assumed
    /// speed.
    #[error(
        "{at}: the run is {steps:.3e} plant steps for {robots} robot(s), about {estimate} on the {plant} plant at {assumed_robot_steps_per_s:.1e} robot-steps/s (assumed: a two-core machine's release build; `omnibot bench` measures this one); runs over {max_steps:.0e} steps or an hour are refused: shorten duration_s (or --duration), coarsen dt_s, or pass --allow-long to run it anyway"
    )]
    TooLong {
        /// Where the duration came from: the scene's `duration_s` (file:line:column: duration_s),
        /// or the duration asked instead of it.
        at: String,
        /// Plant steps the run would take.
        steps: f64,
        /// Robots in the scene.
        robots: usize,
        /// The plant it would run on, in words ("analytic", "Rapier (contact wheels)", ...).
        plant: &'static str,
        /// The wall time it would take, in words.
        estimate: String,
        /// The speed the estimate assumes (not this machine's).
        assumed_robot_steps_per_s: f64,
        /// The most plant steps a run may take.
        max_steps: f64,
    },
    /// A rule of the plant the scene is run on (`--plant rapier` on a scene written for the
    /// analytic plant), located in the scene's file.
    #[error(transparent)]
    Scene(#[from] crate::scene::SceneError),
    /// No robot of the scene has this name.
    #[error("no robot named \"{0}\" in the scene")]
    UnknownRobot(String),
    /// An action asked of a running robot (from the window, code or Python) that would leave it
    /// impossible, checked as a scene file's events are.
    #[error("robot \"{robot}\": {reason}")]
    Refused {
        /// The robot's name.
        robot: String,
        /// Why it was refused.
        reason: String,
    },
    /// The path of a new goal or path (or of the robot's own reference, at t = 0) cannot be
    /// built.
    #[error("event at t = {t_s} s for robot \"{robot}\": {source}")]
    Event {
        /// Simulated time of the event (s).
        t_s: f64,
        /// The robot's name.
        robot: String,
        /// Why the path cannot be built.
        source: PathError,
    },
}

#[derive(serde::Serialize, serde::Deserialize)]
struct Event {
    at_s: f64,
    robot: Option<usize>,
    action: ActionSpec,
}

/// A running scene: its robots in lanes (each lane the robots of one plant, see `lanes`), the
/// clock and the event queue. Everything in it is data a snapshot keeps (`saving`), but for
/// where its lanes may run, which the process that restores it decides.
#[derive(serde::Serialize, serde::Deserialize)]
pub struct Sim {
    scene_name: String,
    /// The scene it runs, as JSON: what a snapshot restored onto a run must match.
    scene_json: String,
    seed: u64,
    lanes: Vec<Lane>,
    /// Where robot i is: (lane, index in the lane and in the lane's plant).
    at: Vec<(usize, usize)>,
    names: Vec<String>,
    events: Vec<Event>,
    next_event: usize,
    clock: Clock,
    /// How the lanes may run (`lanes::Threads`).
    #[serde(skip, default = "Threads::for_new_run")]
    threads: Threads,
    /// For robots that can collide: how their lanes follow them (`groups`).
    regroup: Option<Regroup>,
}

/// Points of the reference drawn in a snapshot.
const REFERENCE_PATH_POINTS: usize = 400;
/// How far ahead a snapshot draws a hand-driven reference (s).
const TELEOP_LOOKAHEAD_S: f64 = 0.5;
/// How far before and after now a snapshot samples the reference (s).
const REFERENCE_WINDOW_S: f64 = 90.0;

/// Fixed-step time keeping, and when the controllers tick and telemetry is written.
#[derive(Clone, serde::Serialize, serde::Deserialize)]
struct Clock {
    dt_s: f64,
    control_rate_hz: f64,
    steps_per_control: u64,
    steps_per_record: u64,
    /// Steps left until the next control tick and telemetry row (countdowns rather than `step % n`:
    /// no 64-bit division in the hot loop).
    until_control: u64,
    until_record: u64,
    step: u64,
    total_steps: u64,
}

impl Clock {
    fn time_s(&self) -> f64 {
        self.step as f64 * self.dt_s
    }

    /// Whether this step is a control tick and a telemetry tick; advances the countdowns.
    fn ticks(&mut self) -> (bool, bool) {
        let control = self.until_control == 0;
        let record = self.until_record == 0;
        self.until_control = if control {
            self.steps_per_control - 1
        } else {
            self.until_control - 1
        };
        self.until_record = if record {
            self.steps_per_record - 1
        } else {
            self.until_record - 1
        };
        (control, record)
    }
}

impl Sim {
    /// Simulated time now (s).
    pub fn time_s(&self) -> f64 {
        self.clock.time_s()
    }

    /// The plant step (s).
    pub fn dt_s(&self) -> f64 {
        self.clock.dt_s
    }

    /// Steps done and steps in the whole run.
    pub fn progress(&self) -> (u64, u64) {
        (self.clock.step, self.clock.total_steps)
    }

    /// Ticks before the next one that records telemetry (0: the next tick records). Observers
    /// that want the scene at each telemetry instant step this many ticks, look, then one.
    pub fn steps_until_record(&self) -> u64 {
        self.clock.until_record
    }

    /// Whether every step of the run is done.
    pub fn is_done(&self) -> bool {
        self.clock.step >= self.clock.total_steps
    }

    /// The robots' names, in the scene's order.
    pub fn robot_names(&self) -> Vec<&str> {
        self.names.iter().map(String::as_str).collect()
    }

    /// Robot `i` (its index in the scene).
    fn robot(&self, i: usize) -> &Robot {
        let (lane, k) = self.at[i];
        &self.lanes[lane].robots[k]
    }

    /// Robot `i`, the plant that holds it, and its index there.
    fn robot_mut(&mut self, i: usize) -> (&mut Robot, &mut dyn Plant, usize) {
        let (lane, k) = self.at[i];
        let lane = &mut self.lanes[lane];
        (&mut lane.robots[k], lane.plant.get_mut(), k)
    }

    /// The plant that holds robot `i`, and the robot's index in it (for tests and cross-checks:
    /// robots that step apart are held by plants of their own).
    pub fn plant_of(&self, i: usize) -> (&dyn Plant, usize) {
        let (lane, k) = self.at[i];
        (self.lanes[lane].plant.get(), k)
    }

    /// Which robots step together now, lane by lane (their scene indices): robots in different
    /// lanes cannot act on one another before the lanes change, and lanes run side by side.
    pub fn lanes(&self) -> Vec<Vec<usize>> {
        self.lanes
            .iter()
            .map(|l| l.robots.iter().map(|r| r.id).collect())
            .collect()
    }

    /// Every robot in scene order.
    fn robots(&self) -> impl Iterator<Item = &Robot> {
        (0..self.at.len()).map(|i| self.robot(i))
    }

    fn index_of(&self, name: &str) -> Result<usize, SimError> {
        self.names
            .iter()
            .position(|n| n == name)
            .ok_or_else(|| SimError::UnknownRobot(name.to_string()))
    }

    /// Replaces the controller of the robot named `name`: how a user's own law (any
    /// [`Controller`]) drives a scene's robot. Takes effect from the next control tick.
    pub fn set_controller(
        &mut self,
        name: &str,
        controller: Box<dyn Controller>,
    ) -> Result<(), SimError> {
        let i = self.index_of(name)?;
        // A user's law may not be safe to call from several threads at once (a Python function
        // takes the interpreter's lock), and its errors are looked at after each tick.
        self.threads = Threads::CallingThread;
        let (robot, ..) = self.robot_mut(i);
        // The PWM steps follow the new controller's supply (a limit changed in the panel).
        if let Some(limit_v) = controller.voltage_limit_v() {
            robot.drive.voltage_limit_v = limit_v;
        }
        robot.drive.controller = controller;
        Ok(())
    }

    /// Makes `action` happen to the robot named `robot` (every robot: `None`) at the next tick, as
    /// a scene event would: a payload, a push, a new goal or path, a friction change.
    ///
    /// The action is checked as a scene file's events are, against what the robot is now and the
    /// scene's events still to come: a mass or inertia that would not stay > 0 (or, on Rapier,
    /// leave the chassis nothing once its wheels and payloads are counted), a payload taken off a
    /// robot that carries none, a NaN or a negative friction is refused ([`SimError::Refused`]),
    /// and nothing happens.
    pub fn schedule(&mut self, robot: Option<&str>, action: ActionSpec) -> Result<(), SimError> {
        let index = robot.map(|n| self.index_of(n)).transpose()?;
        self.check_action(index, &action)?;
        self.events.insert(
            self.next_event,
            Event {
                at_s: self.time_s(),
                robot: index,
                action,
            },
        );
        Ok(())
    }

    /// Drives the robot named `name` by hand: its reference accelerates (within `accel`) towards
    /// the world velocity `v_cmd` (m/s, m/s, rad/s), reaching it within `horizon_s`. Both are first
    /// scaled to what the robot can do at its heading, mass and friction now
    /// (`plant::reach::feasible_drive`): an ask beyond its motors would leave it saturated and the
    /// reference running away from it.
    pub fn steer(
        &mut self,
        name: &str,
        v_cmd: Vec3,
        accel: Vec3,
        horizon_s: f64,
    ) -> Result<(), SimError> {
        let t = self.time_s();
        let i = self.index_of(name)?;
        let (robot, plant, k) = self.robot_mut(i);
        let (tracking, drive) = (&mut robot.tracking, &mut robot.drive);
        // What the robot can do now: its true mass (payloads included) and friction.
        let (mass_kg, inertia_kg_m2) = plant.mass_properties(k);
        let now_params = RobotParams {
            mass_kg,
            inertia_kg_m2,
            ..robot.params
        };
        let theta = plant.state(k).pose.z;
        let now = match &tracking.reference {
            Reference::Teleop(tp) => **tp,
            other => {
                // Take over from wherever the reference is, at rest.
                drive.controller.on_new_reference();
                tracking.goal = None;
                tracking.segment = None;
                crate::reference::Teleop::hold(t, other.sample(t).z)
            }
        };
        // The acceleration this stretch would ask, scaled with the speed to what the motors
        // can give; its size becomes the stretch's limit, so it is asked exactly.
        let friction = plant.friction(k);
        let v_now = now.sample(t).dz;
        let (v_cmd, _) = crate::plant::reach::feasible_drive(
            &now_params,
            friction,
            theta,
            v_cmd,
            v_now,
            Vec3::zeros(),
        );
        let planned = (v_cmd - v_now) / horizon_s.max(1e-3);
        let planned = planned.zip_map(&accel, |a, lim| a.clamp(-lim, lim));
        let (_, feasible) = crate::plant::reach::feasible_drive(
            &now_params,
            friction,
            theta,
            Vec3::zeros(),
            v_now,
            planned,
        );
        tracking.reference =
            Reference::Teleop(Box::new(now.steer(t, v_cmd, feasible.abs(), horizon_s)));
        Ok(())
    }

    /// Gives the robot named `name` back its scene reference (the one it had at the start; events
    /// since then are not replayed), from the next tick.
    pub fn restore_reference(&mut self, name: &str) -> Result<(), SimError> {
        let i = self.index_of(name)?;
        let (robot, ..) = self.robot_mut(i);
        robot.drive.controller.on_new_reference();
        let tracking = &mut robot.tracking;
        tracking.reference = tracking.scene_reference.clone();
        tracking.goal = tracking.reference.goal();
        tracking.segment = None;
        Ok(())
    }

    /// Replaces the ground's friction patches (ice, carpet) from the next step; false when the
    /// plant has none (the analytic plant).
    pub fn set_zones(&mut self, zones: Vec<crate::plant::Zone>) -> bool {
        // Every lane's plant gets them, whatever the first says.
        let taken: Vec<bool> = self
            .lanes
            .iter_mut()
            .map(|l| l.plant.get_mut().set_zones(zones.clone()))
            .collect();
        taken.iter().all(|&t| t)
    }

    /// Every contact on every robot after the last step and the force it carried (empty on the
    /// analytic plant, which has no contact geometry).
    pub fn contacts(&self) -> Vec<crate::plant::ContactMark> {
        self.lanes
            .iter()
            .flat_map(|l| l.plant.get().looks().contacts)
            .collect()
    }

    /// The ground's friction patches now.
    pub fn zones(&self) -> Vec<crate::plant::Zone> {
        self.lanes
            .first()
            .map_or_else(Vec::new, |l| l.plant.get().looks().zones)
    }

    /// The run's length (s).
    pub fn duration_s(&self) -> f64 {
        self.clock.total_steps as f64 * self.clock.dt_s
    }

    /// Each robot's parameters, in robot order.
    pub fn robot_params(&self) -> Vec<RobotParams> {
        self.robots().map(|r| r.params).collect()
    }

    /// Runs to the end, handing every telemetry row to `record`.
    pub fn run(&mut self, record: &mut dyn FnMut(&Row)) -> Result<(), SimError> {
        self.advance_by(u64::MAX, record)
    }

    /// One tick: events → sense → reference → control → actuate → step → record. After the last
    /// step the robots are sensed once more and a final row at the end time is recorded.
    pub fn advance(&mut self, record: &mut dyn FnMut(&Row)) -> Result<(), SimError> {
        self.advance_by(1, record)
    }
}
