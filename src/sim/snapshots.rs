//! What a run shows while it goes and when it ends: snapshots for the renderer (whole, light, or
//! framed over the whole run), a quick brief of one robot, and the run's summary.

use super::*;

impl Sim {
    /// Robot `index` now (after the last step): its true state, its reference at this time, the
    /// voltages it holds and its estimates. What bindings and learning environments read each tick.
    pub fn robot_view(&self, index: usize) -> Option<RobotView> {
        let t = self.time_s();
        if index >= self.at.len() {
            return None;
        }
        let robot = self.robot(index);
        let (plant, k) = self.plant_of(index);
        let (mass_kg, inertia_kg_m2) = plant.mass_properties(k);
        let drive = &robot.drive;
        Some(RobotView {
            state: plant.state(k),
            measured: robot.sensed.measured,
            reference: robot.tracking.reference.sample(t),
            output: drive.output,
            estimates: drive.controller.estimates(),
            friction_hat_n: drive.controller.friction_estimates(),
            mass_kg,
            inertia_kg_m2,
        })
    }

    /// The index of the robot named `name` (its column in telemetry, its place in the plant).
    pub fn robot_index(&self, name: &str) -> Option<usize> {
        self.names.iter().position(|n| n == name)
    }

    /// A quick look at one robot, without copying its trails as `snapshot` does.
    pub fn snapshot_robot(&self, name: &str) -> Option<RobotBrief> {
        let t = self.time_s();
        let i = self.robot_index(name)?;
        let robot = self.robot(i);
        let (plant, k) = self.plant_of(i);
        let r = robot.tracking.reference.sample(t);
        Some(RobotBrief {
            pose: robot.sensed.state.pose.into(),
            reference_speed: r.dz.norm(),
            reference_pose: r.z.into(),
            twist: robot.sensed.state.twist.into(),
            mass_kg: plant.mass_properties(k).0,
            estimates: robot.drive.controller.estimates(),
        })
    }

    /// A plain-data picture of the scene now, for renderers (the state that decides the run is
    /// [`Sim::snapshot`]).
    pub fn view(&self) -> Snapshot {
        self.snapshot_of(true, true)
    }

    /// A view without trails and reference paths: what an instant is, cheap enough to keep
    /// many of (the sandbox's timeline).
    pub fn view_light(&self) -> Snapshot {
        self.snapshot_of(false, false)
    }

    /// A view with the reference paths but without trails: cheap at every telemetry tick however
    /// long the run (observers that keep their own trails from the rows).
    pub fn view_without_trails(&self) -> Snapshot {
        self.snapshot_of(false, true)
    }

    fn snapshot_of(&self, trails: bool, paths: bool) -> Snapshot {
        let duration_s = self.clock.total_steps as f64 * self.clock.dt_s;
        // The reference 90 s either side of now (the whole run for runs up to 90 s), so
        // that long interactive sessions keep a fine path near the robot.
        let now = self.time_s();
        let window = (
            (now - REFERENCE_WINDOW_S).max(0.0),
            (now + REFERENCE_WINDOW_S).min(duration_s),
        );
        let looks: Vec<crate::plant::Looks> =
            self.lanes.iter().map(|l| l.plant.get().looks()).collect();
        let robots: Vec<RobotSnapshot> = self
            .robots()
            .map(|robot| {
                let (plant, k) = self.plant_of(robot.id);
                let shows = looks[self.at[robot.id].0]
                    .robots
                    .get(k)
                    .cloned()
                    .unwrap_or_default();
                let (drive, tracking, sensed, log) =
                    (&robot.drive, &robot.tracking, &robot.sensed, &robot.log);
                let params = &robot.params;
                let (state, measured) = (sensed.state, sensed.measured);
                let differs = trails && log.measured_trail != log.trail;
                RobotSnapshot {
                    name: robot.name.clone(),
                    pose: state.pose.into(),
                    measured_pose: measured.pose.into(),
                    chassis_height_m: sensed.height_m,
                    base_radius_m: params.base_radius_m,
                    wheel_radius_m: params.wheel_radius_m,
                    wheel_angles_rad: plant.wheel_angles_rad(k),
                    roller_angles_rad: shows.roller_angles_rad,
                    roller_layout: shows.roller_layout,
                    reference_pose: sensed.reference.z.into(),
                    goal: tracking.goal.map(Into::into),
                    trail: if trails {
                        log.trail.clone()
                    } else {
                        Vec::new()
                    },
                    measured_trail: if differs {
                        log.measured_trail.clone()
                    } else {
                        Vec::new()
                    },
                    reference_path: {
                        // A hand-driven reference is one stretch of constant acceleration,
                        // replaced every 10 ms: it has no past, and its far future runs off to
                        // kilometres (once drawn as a black line to the edge of the screen, the
                        // floor grid coarsened to match). Only its next moment is drawn.
                        let (t0, t1) = match tracking.reference {
                            Reference::Teleop(_) => (now, now + TELEOP_LOOKAHEAD_S),
                            _ => window,
                        };
                        (0..=REFERENCE_PATH_POINTS)
                            .take_while(|_| paths)
                            .map(|k| {
                                let t = t0 + (t1 - t0) * k as f64 / REFERENCE_PATH_POINTS as f64;
                                let z = tracking.reference.sample(t).z;
                                [z.x, z.y]
                            })
                            .collect()
                    },
                    estimates: drive.controller.estimates(),
                    mass_kg: plant.mass_properties(k).0,
                    payloads: shows.payloads,
                }
            })
            .collect();
        Snapshot {
            t_s: self.time_s(),
            plant: self.plant_name().to_string(),
            robots,
            zones: looks.first().map_or_else(Vec::new, |l| l.zones.clone()),
            obstacles: looks.first().map_or_else(Vec::new, |l| l.obstacles.clone()),
        }
    }

    /// What a fixed camera must show to follow the whole run: the snapshot now, with each robot's
    /// reference sampled over the entire run, a body's reach around it and the poses its events
    /// send it to added to its trail. For framing a series of pictures once (GIFs, frame sequences), not for drawing.
    pub fn framing_view(&self) -> Snapshot {
        let mut snap = self.view();
        let duration_s = self.clock.total_steps as f64 * self.clock.dt_s;
        let n = 4 * REFERENCE_PATH_POINTS;
        for robot in self.robots() {
            let tracking = &robot.tracking;
            let Some(r) = snap.robots.get_mut(robot.id) else {
                continue;
            };
            if matches!(tracking.reference, Reference::Teleop(_)) {
                continue;
            }
            r.reference_path = (0..=n)
                .map(|k| {
                    let z = tracking
                        .reference
                        .sample(duration_s * k as f64 / n as f64)
                        .z;
                    [z.x, z.y]
                })
                .collect();
            // The body follows the reference: whatever of it is within a body's reach of the
            // path is in the frame too (a robot at the top of an ellipse is not cut in half).
            let pad = r.base_radius_m + r.wheel_radius_m;
            let reach: Vec<[f64; 2]> = r
                .reference_path
                .iter()
                .flat_map(|p| {
                    [
                        [p[0] - pad, p[1]],
                        [p[0] + pad, p[1]],
                        [p[0], p[1] - pad],
                        [p[0], p[1] + pad],
                    ]
                })
                .collect();
            r.trail.extend(reach);
            for e in &self.events {
                if e.robot.is_some_and(|i| i != robot.id) {
                    continue;
                }
                match &e.action {
                    ActionSpec::NewGoal { pose, .. } => r.trail.push([pose.x, pose.y]),
                    ActionSpec::NewPath { poses, .. } => {
                        r.trail.extend(poses.iter().map(|p| [p.x, p.y]));
                    }
                    _ => {}
                }
            }
        }
        snap
    }

    /// The figures so far; `wall_time_s` is the caller's measurement.
    pub fn summary(&self, wall_time_s: f64) -> Summary {
        let robots: Vec<RobotSummary> = self
            .robots()
            .map(|robot| {
                let drive = &robot.drive;
                let est = drive.controller.estimates();
                let (plant, k) = self.plant_of(robot.id);
                let (mass_kg, inertia_kg_m2) = plant.mass_properties(k);
                RobotSummary {
                    name: robot.name.clone(),
                    controller: drive.controller.kind().to_string(),
                    figures: robot.log.metrics.figures(),
                    m_hat: est.map(|e| e.m_hat_kg),
                    j_hat: est.map(|e| e.j_hat_kg_m2),
                    k_hat: est.map(|e| e.k_hat_n),
                    mass_kg,
                    inertia_kg_m2,
                }
            })
            .collect();
        Summary {
            scene: self.scene_name.clone(),
            plant: self.plant_name().to_string(),
            sim_time_s: self.time_s(),
            steps: self.clock.step,
            wall_time_s,
            seed: self.seed,
            dt_s: self.clock.dt_s,
            control_rate_hz: self.clock.control_rate_hz,
            robots,
        }
    }

    /// The scene's name.
    pub fn scene_name(&self) -> &str {
        &self.scene_name
    }

    /// The plant's name ("analytic", "rapier").
    pub fn plant_name(&self) -> &'static str {
        self.lanes
            .first()
            .map_or("analytic", |l| l.plant.get().name())
    }
}
