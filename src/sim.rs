//! The simulation loop: a scene's robots, their controllers and references, and one plant,
//! advanced in fixed steps in the order of DESIGN.md:
//! events → sense → reference → control → actuate → step → record.
//!
//! Every front end (CLI, tests, benchmarks) drives this `Sim`. It owns time, events, the zero-order
//! hold of the controllers and the metrics; the plant owns the physics.

use crate::control::{ControlInput, ControlOutput, Controller, Estimates};
use crate::metrics::{Accumulator, RobotSummary, Summary, distance_to_segment};
use crate::plant::{AnalyticPlant, Plant, PlantError, RapierPlant, RobotState};
use crate::reference::{Path, PathError, RefSample, Reference};
use crate::robot::{Vec3, wrap_angle};
use crate::scene::{ActionSpec, PlantSpec, Scene, build_controller};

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
    #[error("event at t = {t_s} s for robot \"{robot}\": {source}")]
    Event {
        t_s: f64,
        robot: String,
        source: PathError,
    },
}

/// One telemetry row: what robot `robot` sensed, was asked and did at `t_s`.
#[derive(Debug, Clone, Copy)]
pub struct Row {
    pub t_s: f64,
    pub robot: usize,
    pub state: RobotState,
    pub reference: RefSample,
    /// Pose error with the heading wrapped.
    pub error: Vec3,
    pub output: ControlOutput,
    pub estimates: Option<Estimates>,
    pub mass_kg: f64,
    pub inertia_kg_m2: f64,
}

struct SimRobot {
    name: String,
    controller: Box<dyn Controller>,
    reference: Reference,
    output: ControlOutput,
    metrics: Accumulator,
    /// The current pose goal, for settling, and its start, for the straightness figure.
    goal: Option<Vec3>,
    segment: Option<([f64; 2], [f64; 2])>,
}

struct Event {
    at_s: f64,
    robot: Option<usize>,
    action: ActionSpec,
}

/// A running scene.
pub struct Sim {
    scene_name: String,
    seed: u64,
    plant: Box<dyn Plant>,
    robots: Vec<SimRobot>,
    events: Vec<Event>,
    next_event: usize,
    dt_s: f64,
    control_rate_hz: f64,
    steps_per_control: u64,
    steps_per_record: u64,
    /// Steps left until the next control tick and telemetry row.
    until_control: u64,
    until_record: u64,
    step: u64,
    total_steps: u64,
}

impl Sim {
    /// Builds a run of `scene`; `duration_s` overrides the scene's duration.
    pub fn new(
        scene: &Scene,
        plant: PlantChoice,
        duration_s: Option<f64>,
    ) -> Result<Sim, SimError> {
        let duration_s = duration_s.unwrap_or(scene.duration_s);
        if !(duration_s.is_finite() && duration_s > 0.0) {
            return Err(SimError::BadDuration(duration_s));
        }
        let names = scene.robot_names();
        let friction = scene.plant.friction().to_friction();
        let starts = scene.robots.iter().map(|r| {
            (
                r.params.to_params(),
                friction,
                RobotState {
                    pose: r.start.to_vec(),
                    twist: Vec3::zeros(),
                },
            )
        });
        let rapier = match plant {
            PlantChoice::Scene => matches!(scene.plant, PlantSpec::Rapier(_)),
            PlantChoice::Analytic => false,
            PlantChoice::Rapier => true,
        };
        let plant: Box<dyn Plant> = if rapier {
            Box::new(RapierPlant::new(
                scene.plant.rapier_settings(scene.robots_collide),
                scene.dt_s,
                starts,
            ))
        } else {
            Box::new(AnalyticPlant::new(starts))
        };
        let events: Vec<Event> = scene
            .events
            .iter()
            .map(|e| Event {
                at_s: e.at_s,
                robot: e
                    .robot
                    .as_ref()
                    .and_then(|n| names.iter().position(|m| m == n)),
                action: e.action.clone(),
            })
            .collect();
        let mut robots = Vec::with_capacity(scene.robots.len());
        for (i, spec) in scene.robots.iter().enumerate() {
            let params = spec.params.to_params();
            let start = spec.start.to_vec();
            let reference = match &spec.reference {
                Some(r) => r.build(start).map_err(|source| SimError::Event {
                    t_s: 0.0,
                    robot: names[i].clone(),
                    source,
                })?,
                None => Reference::Pose(start),
            };
            let goal = reference.goal();
            let segment = goal.map(|g| ([start.x, start.y], [g.x, g.y]));
            let first_event_s = events
                .iter()
                .find(|e| e.robot.is_none_or(|r| r == i))
                .map(|e| e.at_s);
            robots.push(SimRobot {
                name: names[i].clone(),
                controller: build_controller(&spec.controller, &params),
                reference,
                output: ControlOutput::default(),
                metrics: Accumulator::new(duration_s, first_event_s),
                goal,
                segment,
            });
        }
        Ok(Sim {
            scene_name: scene.display_name().to_string(),
            seed: scene.seed,
            plant,
            robots,
            events,
            next_event: 0,
            dt_s: scene.dt_s,
            control_rate_hz: scene.control_rate_hz,
            steps_per_control: scene.steps_per_control(),
            steps_per_record: scene.steps_per_record(),
            until_control: 0,
            until_record: 0,
            step: 0,
            total_steps: (duration_s / scene.dt_s).round().max(1.0) as u64,
        })
    }

    /// Simulated time now (s).
    pub fn time_s(&self) -> f64 {
        self.step as f64 * self.dt_s
    }

    /// Steps done and steps in the whole run.
    pub fn progress(&self) -> (u64, u64) {
        (self.step, self.total_steps)
    }

    pub fn is_done(&self) -> bool {
        self.step >= self.total_steps
    }

    pub fn robot_names(&self) -> Vec<&str> {
        self.robots.iter().map(|r| r.name.as_str()).collect()
    }

    /// The plant (for tests and cross-checks).
    pub fn plant(&self) -> &dyn Plant {
        self.plant.as_ref()
    }

    /// Runs to the end, handing every telemetry row to `record`.
    pub fn run(&mut self, record: &mut dyn FnMut(&Row)) -> Result<(), SimError> {
        while !self.is_done() {
            self.advance(record)?;
        }
        Ok(())
    }

    /// One plant step. After the last one, a final row at the end time is recorded.
    pub fn advance(&mut self, record: &mut dyn FnMut(&Row)) -> Result<(), SimError> {
        if self.is_done() {
            return Ok(());
        }
        let t = self.time_s();
        self.apply_events(t)?;
        // Countdowns rather than `step % n`: a 64-bit division per tick is measurable here.
        let control = self.until_control == 0;
        let record_now = self.until_record == 0;
        self.until_control = if control {
            self.steps_per_control - 1
        } else {
            self.until_control - 1
        };
        self.until_record = if record_now {
            self.steps_per_record - 1
        } else {
            self.until_record - 1
        };
        let control_dt = self.steps_per_control as f64 * self.dt_s;
        for (i, r) in self.robots.iter_mut().enumerate() {
            // sense, reference
            let state = self.plant.state(i);
            let reference = r.reference.sample(t);
            // control (zero-order hold between ticks), actuate
            if control {
                let input = ControlInput {
                    t_s: t,
                    dt_s: control_dt,
                    pose: state.pose,
                    twist: state.twist,
                    reference,
                };
                r.output = r.controller.update(&input);
                r.metrics.observe_control(
                    &r.output.applied_v,
                    &r.output.requested_v,
                    r.output.over_limit,
                );
                self.plant.set_voltages(i, r.output.applied_v);
            }
            let error = observe(r, t, &state, &reference, self.plant.chassis_height_m(i));
            if record_now {
                record(&row(self.plant.as_ref(), i, r, t, state, reference, error));
            }
        }
        // step
        self.plant.step(self.dt_s).map_err(|e| match e {
            PlantError::Diverged { robot, t_s, detail } => SimError::Diverged {
                robot: self.robots[robot].name.clone(),
                t_s,
                detail,
            },
        })?;
        self.step += 1;
        if self.is_done() {
            let t = self.time_s();
            for (i, r) in self.robots.iter_mut().enumerate() {
                let state = self.plant.state(i);
                let reference = r.reference.sample(t);
                let error = observe(r, t, &state, &reference, self.plant.chassis_height_m(i));
                record(&row(self.plant.as_ref(), i, r, t, state, reference, error));
            }
        }
        Ok(())
    }

    fn apply_events(&mut self, t: f64) -> Result<(), SimError> {
        while let Some(e) = self.events.get(self.next_event) {
            if e.at_s > t + 0.5 * self.dt_s {
                break;
            }
            for i in 0..self.robots.len() {
                if e.robot.is_some_and(|r| r != i) {
                    continue;
                }
                let (m, j) = self.plant.mass_properties(i);
                match &e.action {
                    ActionSpec::SetMass(v) => self.plant.set_mass_properties(i, *v, j),
                    ActionSpec::SetInertia(v) => self.plant.set_mass_properties(i, m, *v),
                    ActionSpec::AddPayload {
                        mass_kg,
                        inertia_kg_m2,
                    } => self
                        .plant
                        .set_mass_properties(i, m + mass_kg, j + inertia_kg_m2),
                    ActionSpec::SetFriction(f) => self.plant.set_friction(i, f.to_friction()),
                    ActionSpec::Push { impulse_n_s } => self.plant.apply_impulse(i, [impulse_n_s.0, impulse_n_s.1]),
                    ActionSpec::NewGoal { pose, limits } => {
                        let r = &mut self.robots[i];
                        let from = r.reference.sample(t).z;
                        let goal = pose.to_vec();
                        let path = Path::through(&[from, goal], limits.to_limits(), t).map_err(
                            |source| SimError::Event {
                                t_s: t,
                                robot: r.name.clone(),
                                source,
                            },
                        )?;
                        let p = self.plant.state(i).pose;
                        r.segment = Some(([p.x, p.y], [goal.x, goal.y]));
                        r.goal = Some(path.end_pose());
                        r.reference = Reference::Path(path);
                        r.controller.on_new_reference();
                    }
                }
            }
            self.next_event += 1;
        }
        Ok(())
    }

    /// The figures so far; `wall_time_s` is the caller's measurement.
    pub fn summary(&self, wall_time_s: f64) -> Summary {
        Summary {
            scene: self.scene_name.clone(),
            plant: self.plant.name().to_string(),
            sim_time_s: self.time_s(),
            steps: self.step,
            wall_time_s,
            seed: self.seed,
            dt_s: self.dt_s,
            control_rate_hz: self.control_rate_hz,
            robots: self
                .robots
                .iter()
                .enumerate()
                .map(|(i, r)| {
                    let est = r.controller.estimates();
                    let (mass_kg, inertia_kg_m2) = self.plant.mass_properties(i);
                    RobotSummary {
                        name: r.name.clone(),
                        controller: r.controller.kind().to_string(),
                        figures: r.metrics.figures(),
                        m_hat: est.map(|e| e.m_hat_kg),
                        j_hat: est.map(|e| e.j_hat_kg_m2),
                        k_hat: est.map(|e| e.k_hat_n),
                        mass_kg,
                        inertia_kg_m2,
                    }
                })
                .collect(),
        }
    }
}

/// The telemetry row of robot `i` at `t`.
fn row(
    plant: &dyn Plant,
    i: usize,
    r: &SimRobot,
    t: f64,
    state: RobotState,
    reference: RefSample,
    error: Vec3,
) -> Row {
    let (mass_kg, inertia_kg_m2) = plant.mass_properties(i);
    Row {
        t_s: t,
        robot: i,
        state,
        reference,
        error,
        output: r.output,
        estimates: r.controller.estimates(),
        mass_kg,
        inertia_kg_m2,
    }
}

/// Feeds one sample to a robot's metrics; returns the pose error (heading wrapped).
fn observe(
    r: &mut SimRobot,
    t: f64,
    state: &RobotState,
    reference: &RefSample,
    height_m: Option<f64>,
) -> Vec3 {
    let mut e = state.pose - reference.z;
    e[2] = wrap_angle(e[2]);
    let dev = r
        .segment
        .map(|(a, b)| distance_to_segment([state.pose.x, state.pose.y], a, b));
    if let Some(z) = height_m {
        r.metrics.observe_height(z);
    }
    let pos_err = e.xy().norm();
    let settle = match r.goal {
        Some(g) => (
            (state.pose.xy() - g.xy()).norm(),
            wrap_angle(state.pose[2] - g[2]),
        ),
        None => (pos_err, e[2]),
    };
    r.metrics.observe(t, pos_err, e[2], settle, dev);
    e
}
