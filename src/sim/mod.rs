//! The simulation loop: a scene's robots, their controllers and references, and one plant,
//! advanced in fixed steps by systems run in the order of DESIGN.md:
//! events → sense → reference → control → actuate → step → record.
//!
//! Robots are entities of an ECS world (hecs), each system is one function over their components;
//! the plant, the clock and the event queue are the world's resources, held beside it. Every front
//! end (CLI, tests, benchmarks) drives this `Sim`. It owns time, events, the zero-order hold of the
//! controllers and the metrics; the plant owns the physics.

mod actions;
mod build;
mod lanes;
mod snapshots;
mod systems;
mod views;

pub use build::{MAX_ESTIMATED_S, MAX_STEPS};
pub use views::{RobotBrief, RobotView, Row};

use systems::*;

use crate::control::{ControlInput, ControlOutput, Controller};
use crate::metrics::{Accumulator, RobotSummary, Summary, distance_to_segment};
use crate::plant::{AnalyticPlant, Plant, PlantError, RapierPlant, RobotState};
use crate::reference::{Path, PathError, RefSample, Reference};
use crate::robot::{RobotParams, Vec3, wrap_angle};
use crate::scene::{ActionSpec, PlantSpec, Scene, build_controller};
use crate::sensor::Sensor;
use crate::snapshot::{RobotSnapshot, Snapshot};
use hecs::{PreparedQuery, World};

/// Which plant to run a scene on (the CLI's `--plant`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PlantChoice {
    /// What the scene says.
    Scene,
    Analytic,
    Rapier,
}

/// Why a run could not start or go on.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    #[error("duration must be a finite number > 0 s, got {0}")]
    BadDuration(f64),
    #[error("robot \"{robot}\": the plant diverged at t = {t_s:.4} s: {detail}")]
    Diverged {
        robot: String,
        t_s: f64,
        detail: String,
    },
    #[error(
        "{at}: duration_s: the run is {steps:.3e} plant steps for {robots} robot(s), about {estimate} on the {plant} plant here; runs over {max_steps:.0e} steps or an hour are refused: shorten duration_s (or --duration), coarsen dt_s, or pass --allow-long to run it anyway"
    )]
    TooLong {
        /// Where the scene's duration is written (file:line:column).
        at: String,
        steps: f64,
        robots: usize,
        plant: &'static str,
        estimate: String,
        max_steps: f64,
    },
    /// A rule of the plant the scene is run on (`--plant rapier` on a scene written for the
    /// analytic plant), located in the scene's file.
    #[error(transparent)]
    Scene(#[from] crate::scene::SceneError),
    #[error("no robot named \"{0}\" in the scene")]
    UnknownRobot(String),
    /// An action asked of a running robot (from the window, code or Python) that would leave it
    /// impossible, checked as a scene file's events are.
    #[error("robot \"{robot}\": {reason}")]
    Refused { robot: String, reason: String },
    #[error("event at t = {t_s} s for robot \"{robot}\": {source}")]
    Event {
        t_s: f64,
        robot: String,
        source: PathError,
    },
}

// Components of a robot entity. Every robot has all of them; `RobotId` is its index in the plant.

/// Index of the robot in the plant and in telemetry.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct RobotId(usize);

struct Name(String);

/// The controller and the voltages it holds until its next tick.
struct Drive {
    controller: Box<dyn Controller>,
    output: ControlOutput,
    /// The robot's supply (V), for PWM quantisation.
    voltage_limit_v: f64,
    /// Its friction factor drawn from `realism.friction_scale`, for friction set by events too.
    friction_scale: f64,
    /// The payloads put on it (kg, kg·m²), last on last: what `RemovePayload` takes off.
    payloads: Vec<(f64, f64)>,
}

/// What the robot follows: its reference, and for pose goals the goal (settling) and the start–goal
/// segment (straightness).
struct Tracking {
    reference: Reference,
    /// The scene's own reference, to go back to after the user drove the robot by hand.
    scene_reference: Reference,
    goal: Option<Vec3>,
    segment: Option<([f64; 2], [f64; 2])>,
}

/// The robot's sensor, and this tick's true and measured state and reference.
struct Sensed {
    sensor: Sensor,
    /// The plant's state: what the figures judge.
    state: RobotState,
    /// What the sensor reports: what the controller sees.
    measured: RobotState,
    reference: RefSample,
    height_m: Option<f64>,
    /// Seeded imperfections between the plant and the controller, if the scene asks for any.
    realism: Option<crate::realism::Realism>,
}

/// What the run leaves behind: the figures, and the points the robot (and its estimate) passed,
/// one per telemetry tick, for snapshots. One component with the sensor's in `Sensed`, so that
/// the per-tick queries stay short: hecs checks a query's borrows pairwise on every call.
struct Log {
    metrics: Accumulator,
    trail: Vec<[f64; 2]>,
    measured_trail: Vec<[f64; 2]>,
    /// Which recorded ticks the trails keep (they stay under MAX_TRAIL_POINTS).
    trail_keep: crate::thin::Keep,
}

/// The most points a robot's trail holds; longer runs keep evenly spaced ones.
const MAX_TRAIL_POINTS: usize = 1 << 20;

struct Event {
    at_s: f64,
    robot: Option<usize>,
    action: ActionSpec,
}

/// A running scene: an ECS world of robot entities, the plant, the clock and the event queue.
pub struct Sim {
    scene_name: String,
    seed: u64,
    world: World,
    names: Vec<String>,
    plant: Box<dyn Plant>,
    events: Vec<Event>,
    next_event: usize,
    clock: Clock,
    queries: Queries,
    /// Lanes a stretch of ticks runs the robots in (`lanes`): 0 for none (tick by tick), 1 for
    /// one on the calling thread.
    lanes: usize,
}

/// The systems' queries, prepared once: hecs then skips matching archetypes on every tick, which
/// costs more than the analytic plant's whole step.
#[derive(Default)]
struct Queries {
    tick: TickQuery,
    record: RecordQuery,
}

// SAFETY: hecs leaves `PreparedQuery` !Send only because it caches raw pointers into the archetypes
// of the world it last ran on. Here that world is the `Sim`'s own, moved with it, and a prepared
// query revalidates its cache against the world it is given (id and archetype generation) before
// use; nothing in it is tied to a thread. Without this a `Sim` could not step on a worker thread
// (vectorised environments, the Python bindings releasing the interpreter).
unsafe impl Send for Queries {}

type TickQuery = PreparedQuery<(
    &'static RobotId,
    &'static mut Drive,
    &'static mut Tracking,
    &'static mut Sensed,
    &'static mut Log,
)>;

/// Points of the reference drawn in a snapshot.
const REFERENCE_PATH_POINTS: usize = 400;
/// How far ahead a snapshot draws a hand-driven reference (s).
const TELEOP_LOOKAHEAD_S: f64 = 0.5;
/// How far before and after now a snapshot samples the reference (s).
const REFERENCE_WINDOW_S: f64 = 90.0;

/// Fixed-step time keeping, and when the controllers tick and telemetry is written.
#[derive(Clone)]
struct Clock {
    dt_s: f64,
    control_rate_hz: f64,
    steps_per_control: u64,
    steps_per_record: u64,
    /// Steps left until the next control tick and telemetry row (countdowns rather than `step % n`:
    /// a 64-bit division per tick is measurable here).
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

thread_local! {
    static ONE_OF_MANY: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

/// Runs `f`, in which the Sims built step all their robots on the calling thread: for runs that
/// are one of many running side by side (a sweep's runs in worker processes), which would
/// otherwise each start threads of their own. Telemetry is the same either way.
pub fn one_of_many<R>(f: impl FnOnce() -> R) -> R {
    let before = ONE_OF_MANY.replace(true);
    let r = f();
    ONE_OF_MANY.set(before);
    r
}

impl Sim {
    /// Simulated time now (s).
    pub fn time_s(&self) -> f64 {
        self.clock.time_s()
    }

    /// Steps done and steps in the whole run.
    pub fn progress(&self) -> (u64, u64) {
        (self.clock.step, self.clock.total_steps)
    }

    pub fn is_done(&self) -> bool {
        self.clock.step >= self.clock.total_steps
    }

    pub fn robot_names(&self) -> Vec<&str> {
        self.names.iter().map(String::as_str).collect()
    }

    /// Replaces the controller of the robot named `name`: how a user's own law (any
    /// [`Controller`]) drives a scene's robot. Takes effect from the next control tick.
    pub fn set_controller(
        &mut self,
        name: &str,
        controller: Box<dyn Controller>,
    ) -> Result<(), SimError> {
        let mut controller = Some(controller);
        // A user's law may not be safe to call from several threads at once (a Python function
        // takes the interpreter's lock), and its errors are looked at after each tick: such runs
        // go tick by tick.
        self.lanes = 0;
        for (n, drive) in self.world.query_mut::<(&Name, &mut Drive)>() {
            if n.0 == name
                && let Some(c) = controller.take()
            {
                // The PWM steps follow the new controller's supply (a limit changed in the panel).
                if let Some(limit_v) = c.voltage_limit_v() {
                    drive.voltage_limit_v = limit_v;
                }
                drive.controller = c;
            }
        }
        match controller {
            None => Ok(()),
            Some(_) => Err(SimError::UnknownRobot(name.to_string())),
        }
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
        let index = match robot {
            None => None,
            Some(n) => Some(
                self.names
                    .iter()
                    .position(|m| m == n)
                    .ok_or_else(|| SimError::UnknownRobot(n.to_string()))?,
            ),
        };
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
        let mut found = false;
        let plant = &self.plant;
        for (id, n, tracking, drive, params) in
            self.world
                .query_mut::<(&RobotId, &Name, &mut Tracking, &mut Drive, &RobotParams)>()
        {
            if n.0 != name {
                continue;
            }
            found = true;
            // What the robot can do now: its true mass (payloads included) and friction.
            let (mass_kg, inertia_kg_m2) = plant.mass_properties(id.0);
            let now_params = RobotParams {
                mass_kg,
                inertia_kg_m2,
                ..*params
            };
            let theta = plant.state(id.0).pose.z;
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
            let friction = plant.friction(id.0);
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
        }
        if found {
            Ok(())
        } else {
            Err(SimError::UnknownRobot(name.to_string()))
        }
    }

    /// Gives the robot named `name` back its scene reference (the one it had at the start; events
    /// since then are not replayed), from the next tick.
    pub fn restore_reference(&mut self, name: &str) -> Result<(), SimError> {
        let mut found = false;
        for (n, tracking, drive) in self.world.query_mut::<(&Name, &mut Tracking, &mut Drive)>() {
            if n.0 == name {
                found = true;
                drive.controller.on_new_reference();
                tracking.reference = tracking.scene_reference.clone();
                tracking.goal = tracking.reference.goal();
                tracking.segment = None;
            }
        }
        if found {
            Ok(())
        } else {
            Err(SimError::UnknownRobot(name.to_string()))
        }
    }

    /// Replaces the ground's friction patches (ice, carpet) from the next step; false when the
    /// plant has none (the analytic plant).
    pub fn set_zones(&mut self, zones: Vec<crate::plant::Zone>) -> bool {
        self.plant.set_zones(zones)
    }

    /// Every contact on every robot after the last step and the force it carried (empty on the
    /// analytic plant, which has no contact geometry).
    pub fn contacts(&self) -> Vec<crate::plant::ContactMark> {
        self.plant.contacts()
    }

    /// The ground's friction patches now.
    pub fn zones(&self) -> Vec<crate::plant::Zone> {
        self.plant.zones()
    }

    /// The run's length (s).
    pub fn duration_s(&self) -> f64 {
        self.clock.total_steps as f64 * self.clock.dt_s
    }

    /// Each robot's parameters, in robot order.
    pub fn robot_params(&self) -> Vec<RobotParams> {
        let mut v: Vec<(usize, RobotParams)> = self
            .world
            .query::<(&RobotId, &RobotParams)>()
            .iter()
            .map(|(id, p)| (id.0, *p))
            .collect();
        v.sort_by_key(|(i, _)| *i);
        v.into_iter().map(|(_, p)| p).collect()
    }

    /// The plant (for tests and cross-checks).
    pub fn plant(&self) -> &dyn Plant {
        self.plant.as_ref()
    }

    /// Runs to the end, handing every telemetry row to `record`.
    pub fn run(&mut self, record: &mut dyn FnMut(&Row)) -> Result<(), SimError> {
        self.advance_by(u64::MAX, record)
    }

    /// One tick: events → sense → reference → control → actuate → step → record. After the last
    /// step the robots are sensed once more and a final row at the end time is recorded.
    pub fn advance(&mut self, record: &mut dyn FnMut(&Row)) -> Result<(), SimError> {
        if self.is_done() {
            return Ok(());
        }
        let t = self.clock.time_s();
        let (control_tick, record_tick) = self.clock.ticks();
        events_system(
            &mut self.world,
            self.plant.as_mut(),
            &self.events,
            &mut self.next_event,
            t,
            self.clock.dt_s,
        )?;
        let (w, q) = (&mut self.world, &mut self.queries);
        let control_dt =
            control_tick.then_some(self.clock.steps_per_control as f64 * self.clock.dt_s);
        before_step(&mut q.tick, w, self.plant.as_mut(), t, control_dt);
        step_system(self.plant.as_mut(), &self.names, self.clock.dt_s)?;
        self.clock.step += 1;
        record_system(
            &mut q.record,
            w,
            self.plant.as_ref(),
            t,
            record_tick.then_some(record),
        );
        if self.clock.step >= self.clock.total_steps {
            let t = self.clock.time_s();
            before_step(&mut q.tick, w, self.plant.as_mut(), t, None);
            record_system(&mut q.record, w, self.plant.as_ref(), t, Some(record));
        }
        Ok(())
    }
}
