//! Building a [`Sim`] from a scene: the plant it asks for, one entity per robot, its events in
//! time order, and the guard against runs too long to be meant (a step count, and a wall-time
//! estimate from this machine's speed per plant). Reads the scene; touches nothing else.

use super::*;

/// The most plant steps a run may take without `--allow-long` (see [`Sim::new`]).
pub const MAX_STEPS: f64 = 1e9;
/// The longest estimated wall time a run may take without `--allow-long` (s).
pub const MAX_ESTIMATED_S: f64 = 3600.0;

/// Robot-steps per second the too-long guard assumes for each plant: what a two-core machine's
/// release build runs one robot at (`omnibot bench`'s single-robot rows), rounded up so that
/// estimates err short. It is an assumption, not this machine's speed, and the refusal says so.
/// On Rapier each solver substep beyond the first costs about half a step.
fn assumed_robot_steps_per_s(rapier: bool, rollers: bool, substeps: usize) -> f64 {
    let one_substep = match (rapier, rollers) {
        (false, _) => return 4e6,
        (true, false) => 1.3e5,
        (true, true) => 2.8e4,
    };
    one_substep * 2.0 / (1.0 + substeps as f64)
}

/// Robots an analytic lane holds: the analytic plant steps four robots at a time in AVX2.
const ANALYTIC_ROBOTS_PER_LANE: usize = 4;
/// Robots a lane of Rapier robots on contact wheels holds: a world of its own costs about as
/// much as such a robot (one on rollers costs far more than a world).
const CONTACT_ROBOTS_PER_LANE: usize = 4;
/// The most lanes of Rapier robots.
const MAX_RAPIER_LANES: usize = 8;

fn human_duration(s: f64) -> String {
    if s < 120.0 {
        format!("{s:.0} s")
    } else if s < 7200.0 {
        format!("{:.0} min", s / 60.0)
    } else if s < 172800.0 {
        format!("{:.1} h", s / 3600.0)
    } else {
        format!("{:.0} days", s / 86400.0)
    }
}

impl Sim {
    /// Builds a run of `scene`; `duration_s` overrides the scene's duration. A run of more than
    /// [`MAX_STEPS`] plant steps, or estimated to take over an hour, is refused with the estimate
    /// ([`SimError::TooLong`]); [`Sim::new_unbounded`] builds it anyway.
    pub fn new(
        scene: &Scene,
        plant: PlantChoice,
        duration_s: Option<f64>,
    ) -> Result<Sim, SimError> {
        Self::build(scene, plant, duration_s, true)
    }

    /// As [`Sim::new`], without the limit on the run's length.
    pub fn new_unbounded(
        scene: &Scene,
        plant: PlantChoice,
        duration_s: Option<f64>,
    ) -> Result<Sim, SimError> {
        Self::build(scene, plant, duration_s, false)
    }

    fn build(
        scene: &Scene,
        plant: PlantChoice,
        duration_s: Option<f64>,
        bounded: bool,
    ) -> Result<Sim, SimError> {
        let duration_override = duration_s;
        let duration_s = duration_s.unwrap_or(scene.duration_s);
        if !(duration_s.is_finite() && duration_s > 0.0) {
            return Err(SimError::BadDuration(duration_s));
        }
        let rapier = match plant {
            PlantChoice::Scene => matches!(scene.plant, PlantSpec::Rapier(_)),
            PlantChoice::Analytic => false,
            PlantChoice::Rapier => true,
        };
        // Scenes built or edited in code have not been through `Scene::parse`. `check` covers the
        // Rapier rules of a Rapier scene; a scene run on Rapier by `--plant rapier` needs them too.
        scene.check()?;
        let settings = scene
            .plant
            .rapier_settings(scene.robots_collide, &scene.obstacles);
        if rapier && !matches!(scene.plant, PlantSpec::Rapier(_)) {
            scene.check_rapier(&settings)?;
        }
        let steps = (duration_s / scene.dt_s).round().max(1.0);
        if bounded {
            let rollers = rapier && settings.wheels == crate::plant::WheelModel::Rollers;
            let robots = scene.robots.len();
            let substeps = settings
                .substeps
                .unwrap_or(settings.wheels.default_substeps());
            let rate = assumed_robot_steps_per_s(rapier, rollers, substeps);
            let estimate_s = steps * robots as f64 / rate;
            if steps > MAX_STEPS || estimate_s > MAX_ESTIMATED_S {
                return Err(SimError::TooLong {
                    // The duration asked instead of the scene's (`--duration`, Python's
                    // `duration_s`), or the scene's own.
                    at: match duration_override {
                        Some(_) => "the duration asked instead of the scene's".to_string(),
                        None => format!("{}: duration_s", scene.whereabouts("duration_s")),
                    },
                    steps,
                    robots,
                    plant: match (rapier, rollers) {
                        (false, _) => "analytic",
                        (true, false) => "Rapier (contact wheels)",
                        (true, true) => "Rapier (roller wheels)",
                    },
                    estimate: human_duration(estimate_s),
                    assumed_robot_steps_per_s: rate,
                    max_steps: MAX_STEPS,
                });
            }
        }
        let names = scene.robot_names();
        let friction = scene.plant.friction().to_friction();
        let starts = scene.robots.iter().enumerate().map(|(i, r)| {
            let k = crate::realism::Realism::friction_factor(&r.realism, scene.seed, i);
            (
                r.params.to_params(),
                friction.scaled(k),
                RobotState {
                    pose: r.start.to_vec(),
                    twist: Vec3::zeros(),
                },
            )
        });
        if !rapier && !scene.obstacles.is_empty() {
            return Err(SimError::Scene(scene.invalid(
                "obstacles",
                format!(
                    "the scene has {} obstacle(s), which only the Rapier plant simulates; run it with --plant rapier",
                    scene.obstacles.len()
                ),
            )));
        }
        let n = scene.robots.len();
        // Robots that never act on one another are packed into lanes for the run; robots that can
        // collide start in one and are grouped by reach before every stretch (`groups`).
        let per_lane = match (rapier, settings.wheels) {
            (false, _) => ANALYTIC_ROBOTS_PER_LANE,
            (true, crate::plant::WheelModel::Contact) => CONTACT_ROBOTS_PER_LANE,
            (true, crate::plant::WheelModel::Rollers) => 1,
        };
        let max_lanes = if rapier { MAX_RAPIER_LANES } else { usize::MAX };
        let collide = rapier && scene.robots_collide && n > 1;
        let lane_ids = if collide {
            vec![(0..n).collect()]
        } else {
            groups::pack((0..n).map(|i| vec![i]).collect(), per_lane, max_lanes)
        };
        let mut starts: Vec<Option<_>> = starts.map(Some).collect();
        let plants: Vec<LanePlant> = lane_ids
            .iter()
            .map(|ids| {
                let group = ids.iter().filter_map(|&i| starts[i].take());
                if rapier {
                    LanePlant::Rapier(Box::new(crate::plant::RapierPlant::new(
                        settings.clone(),
                        scene.dt_s,
                        group,
                    )))
                } else {
                    LanePlant::Analytic(crate::plant::AnalyticPlant::new(group))
                }
            })
            .collect();
        let events: Vec<Event> = scene
            .event_order()
            .into_iter()
            .map(|i| &scene.events[i])
            .map(|e| Event {
                at_s: e.at_s,
                robot: e
                    .robot
                    .as_ref()
                    .and_then(|n| names.iter().position(|m| m == n)),
                action: e.action.clone(),
            })
            .collect();
        let mut robots = Vec::with_capacity(n);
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
            // Before the first tick the robot is where it starts: a picture at t = 0 shows that.
            let at_rest = RobotState {
                pose: start,
                twist: Vec3::zeros(),
            };
            let reference_now = reference.sample(0.0);
            let first_event_s = events
                .iter()
                .find(|e| e.robot.is_none_or(|r| r == i))
                .map(|e| e.at_s);
            robots.push(Robot {
                id: i,
                name: names[i].clone(),
                params,
                drive: Drive {
                    controller: build_controller(&spec.controller, &params),
                    output: ControlOutput::default(),
                    voltage_limit_v: params.voltage_limit_v,
                    friction_scale: crate::realism::Realism::friction_factor(
                        &spec.realism,
                        scene.seed,
                        i,
                    ),
                    payloads: Vec::new(),
                },
                tracking: Tracking {
                    scene_reference: reference.clone(),
                    reference,
                    goal,
                    segment,
                },
                sensed: Sensed {
                    sensor: spec.sensor.build(&params, start),
                    state: at_rest,
                    measured: at_rest,
                    reference: reference_now,
                    height_m: None,
                    realism: crate::realism::Realism::new(spec.realism, scene.seed, i),
                },
                log: Log {
                    metrics: Accumulator::new(duration_s, first_event_s),
                    trail: Vec::new(),
                    measured_trail: Vec::new(),
                    trail_keep: crate::thin::Keep::new(MAX_TRAIL_POINTS),
                },
            });
        }
        let mut robots: Vec<Option<Robot>> = robots.into_iter().map(Some).collect();
        let lanes: Vec<Lane> = plants
            .into_iter()
            .zip(&lane_ids)
            .map(|(plant, ids)| Lane {
                robots: ids.iter().filter_map(|&i| robots[i].take()).collect(),
                plant,
            })
            .collect();
        let mut sim = Sim {
            scene_name: scene.display_name().to_string(),
            scene_json: scene.to_json(),
            seed: scene.seed,
            lanes,
            at: vec![(0, 0); n],
            names,
            events,
            next_event: 0,
            threads: Threads::for_new_run(),
            regroup: collide.then_some(Regroup {
                per_lane,
                max_lanes,
                due_step: 0,
            }),
            clock: Clock {
                dt_s: scene.dt_s,
                control_rate_hz: scene.control_rate_hz,
                steps_per_control: scene.steps_per_control(),
                steps_per_record: scene.steps_per_record(),
                until_control: 0,
                until_record: 0,
                step: 0,
                total_steps: steps as u64,
            },
        };
        sim.locate();
        // Robots that can collide start in the lanes their places give.
        sim.regroup();
        Ok(sim)
    }
}
