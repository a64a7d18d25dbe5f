//! The systems `Sim::advance` runs each tick, one function each, in order: events → sense →
//! reference → control → actuate → step → record. They see components and the plant, never the
//! `Sim` itself.

use super::*;

/// Scene events due by `t`: payloads, friction changes, pushes, new goals.
pub(super) fn events_system(
    world: &mut World,
    plant: &mut dyn Plant,
    events: &[Event],
    next: &mut usize,
    t: f64,
    dt_s: f64,
) -> Result<(), SimError> {
    while let Some(e) = events.get(*next) {
        if e.at_s > t + 0.5 * dt_s {
            break;
        }
        for (id, name, drive, tracking) in
            world.query_mut::<(&RobotId, &Name, &mut Drive, &mut Tracking)>()
        {
            let i = id.0;
            if e.robot.is_some_and(|r| r != i) {
                continue;
            }
            let (m, j) = plant.mass_properties(i);
            match &e.action {
                ActionSpec::SetMass(v) => plant.set_mass_properties(i, *v, j),
                ActionSpec::SetInertia(v) => plant.set_mass_properties(i, m, *v),
                ActionSpec::AddPayload {
                    mass_kg,
                    inertia_kg_m2,
                } => {
                    crate::scene::MassBook::track_payload(
                        &mut drive.payloads,
                        *mass_kg,
                        *inertia_kg_m2,
                    );
                    plant.add_payload(i, *mass_kg, *inertia_kg_m2)
                }
                ActionSpec::RemovePayload => {
                    if let Some((m, j)) = drive.payloads.pop() {
                        plant.add_payload(i, -m, -j);
                    }
                }
                ActionSpec::SetFriction(f) => {
                    plant.set_friction(i, f.to_friction().scaled(drive.friction_scale))
                }
                ActionSpec::Push { impulse_n_s } => {
                    plant.apply_impulse(i, [impulse_n_s.0, impulse_n_s.1])
                }
                ActionSpec::NewGoal { pose, limits } => new_path(
                    tracking,
                    drive,
                    plant,
                    i,
                    &name.0,
                    t,
                    &[pose.to_vec()],
                    limits,
                )?,
                ActionSpec::NewPath { poses, limits } => {
                    let poses: Vec<Vec3> = poses.iter().map(|p| p.to_vec()).collect();
                    new_path(tracking, drive, plant, i, &name.0, t, &poses, limits)?
                }
            }
        }
        *next += 1;
    }
    Ok(())
}

/// A robot's new reference from its current reference pose: a C² path through `poses`, or for
/// one goal with `limits.cruise`, [`Path::cruise`].
#[allow(clippy::too_many_arguments)]
pub(super) fn new_path(
    tracking: &mut Tracking,
    drive: &mut Drive,
    plant: &dyn Plant,
    i: usize,
    name: &str,
    t: f64,
    poses: &[Vec3],
    limits: &crate::scene::LimitsSpec,
) -> Result<(), SimError> {
    let from = tracking.reference.sample(t).z;
    let mut all = Vec::with_capacity(poses.len() + 1);
    all.push(from);
    all.extend_from_slice(poses);
    // A goal with `cruise` speeds up, cruises at its limits and brakes; otherwise the C² spline
    // through the poses (for one goal, the rest-to-rest quintic).
    let path = match poses {
        [goal] if limits.cruise => Path::cruise(from, *goal, limits.to_limits(), t),
        _ => Path::through(&all, limits.to_limits(), t),
    }
    .map_err(|source| SimError::Event {
        t_s: t,
        robot: name.to_string(),
        source,
    })?;
    let p = plant.state(i).pose;
    let goal = path.end_pose();
    tracking.segment = Some(([p.x, p.y], [goal.x, goal.y]));
    tracking.goal = Some(goal);
    tracking.reference = Reference::Path(path);
    drive.controller.on_new_reference();
    Ok(())
}

/// What the controllers see: the plant's state (ground truth for now) and the chassis height.
pub(super) fn sense_system(id: &RobotId, sensed: &mut Sensed, plant: &dyn Plant, t: f64) {
    sensed.state = plant.state(id.0);
    let measured = match &mut sensed.sensor {
        Sensor::Truth => sensed.state,
        Sensor::Encoders(o) => {
            let mut angles = plant.wheel_angles_rad(id.0);
            if let Some(r) = &mut sensed.realism {
                angles = r.encoder_angles(angles, o.rad_per_count());
            }
            o.update(t, angles)
        }
    };
    sensed.measured = match &mut sensed.realism {
        Some(r) => r.sense(measured),
        None => measured,
    };
    sensed.height_m = plant.chassis_height_m(id.0);
}

/// (Z_r, Ż_r, Z̈_r) at `t`.
pub(super) fn reference_system(tracking: &Tracking, sensed: &mut Sensed, t: f64) {
    sensed.reference = tracking.reference.sample(t);
}

/// The controller's new voltages, held for `control_dt` (zero-order hold).
pub(super) fn control_system(
    drive: &mut Drive,
    sensed: &Sensed,
    log: &mut Log,
    t: f64,
    control_dt: f64,
) {
    let input = ControlInput {
        t_s: t,
        dt_s: control_dt,
        pose: sensed.measured.pose,
        twist: sensed.measured.twist,
        reference: sensed.reference,
    };
    drive.output = drive.controller.update(&input);
    log.metrics.observe_control(
        &drive.output.applied_v,
        &drive.output.requested_v,
        drive.output.over_limit,
    );
}

/// The voltages onto the plant's motors (late, quantised or sagged, if the robot's realism says so).
pub(super) fn actuate_system(
    id: &RobotId,
    drive: &Drive,
    sensed: &mut Sensed,
    plant: &mut dyn Plant,
    t: f64,
) {
    let u = match &mut sensed.realism {
        Some(r) => r.actuate(drive.output.applied_v, drive.voltage_limit_v, t),
        None => drive.output.applied_v,
    };
    plant.set_voltages(id.0, u);
}

/// Runs sense → reference → (on control ticks) control → actuate for every robot. The robots do
/// not interact before the plant steps, so one pass over the entities, each running the systems
/// in order, is the same schedule as one pass per system.
pub(super) fn before_step(
    q: &mut TickQuery,
    world: &mut World,
    plant: &mut dyn Plant,
    t: f64,
    control: Option<f64>,
) {
    for (id, drive, tracking, sensed, log) in q.query_mut(world) {
        tick_robot(id, drive, tracking, sensed, log, plant, t, control);
    }
}

/// sense → reference → (on control ticks, `control` being the tick's hold) control → actuate,
/// for one robot.
#[allow(clippy::too_many_arguments)]
#[inline]
pub(super) fn tick_robot(
    id: &RobotId,
    drive: &mut Drive,
    tracking: &Tracking,
    sensed: &mut Sensed,
    log: &mut Log,
    plant: &mut dyn Plant,
    t: f64,
    control: Option<f64>,
) {
    sense_system(id, sensed, plant, t);
    reference_system(tracking, sensed, t);
    if let Some(control_dt) = control {
        control_system(drive, sensed, log, t, control_dt);
        actuate_system(id, drive, sensed, plant, t);
    }
}

/// The plant advances one step; a divergence names the robot.
pub(super) fn step_system(
    plant: &mut dyn Plant,
    names: &[String],
    dt_s: f64,
) -> Result<(), SimError> {
    plant.step(dt_s).map_err(|e| match e {
        PlantError::Diverged { robot, t_s, detail } => SimError::Diverged {
            robot: names[robot].clone(),
            t_s,
            detail,
        },
    })
}

/// Metrics from this tick's sensed state and reference, and a telemetry row when `record` is given.
pub(super) type RecordQuery = PreparedQuery<(
    &'static RobotId,
    &'static Drive,
    &'static Tracking,
    &'static Sensed,
    &'static mut Log,
)>;

pub(super) fn record_system(
    q: &mut RecordQuery,
    world: &mut World,
    plant: &dyn Plant,
    t: f64,
    record: Option<&mut dyn FnMut(&Row)>,
) {
    let mut record = record;
    for (id, drive, tracking, sensed, log) in q.query_mut(world) {
        let row = record_robot(id, drive, tracking, sensed, log, plant, t, record.is_some());
        if let (Some(rec), Some(row)) = (record.as_mut(), row) {
            rec(&row);
        }
    }
}

/// One robot's metrics from this tick, and on telemetry ticks (`row`) its trail point and row.
#[allow(clippy::too_many_arguments)]
#[inline]
pub(super) fn record_robot(
    id: &RobotId,
    drive: &Drive,
    tracking: &Tracking,
    sensed: &Sensed,
    log: &mut Log,
    plant: &dyn Plant,
    t: f64,
    row: bool,
) -> Option<Row> {
    let error = observe(&mut log.metrics, tracking, t, sensed);
    if !row {
        return None;
    }
    if log.trail_keep.take() {
        log.trail.push([sensed.state.pose.x, sensed.state.pose.y]);
        log.measured_trail
            .push([sensed.measured.pose.x, sensed.measured.pose.y]);
        if log.trail_keep.full(log.trail.len()) {
            crate::thin::halve(&mut log.trail);
            crate::thin::halve(&mut log.measured_trail);
        }
    }
    let (mass_kg, inertia_kg_m2) = plant.mass_properties(id.0);
    Some(Row {
        t_s: t,
        robot: id.0,
        state: sensed.state,
        measured: sensed.measured,
        reference: sensed.reference,
        error,
        output: drive.output,
        estimates: drive.controller.estimates(),
        friction_hat_n: drive.controller.friction_estimates(),
        mass_kg,
        inertia_kg_m2,
    })
}

/// Feeds one sample to a robot's metrics; returns the pose error (heading wrapped).
pub(super) fn observe(
    metrics: &mut Accumulator,
    tracking: &Tracking,
    t: f64,
    sensed: &Sensed,
) -> Vec3 {
    let (state, reference) = (&sensed.state, &sensed.reference);
    let mut e = state.pose - reference.z;
    e[2] = wrap_angle(e[2]);
    let dev = tracking
        .segment
        .map(|(a, b)| distance_to_segment([state.pose.x, state.pose.y], a, b));
    if let Some(z) = sensed.height_m {
        metrics.observe_height(z);
    }
    let pos_err = e.xy().norm();
    let settle = match tracking.goal {
        Some(g) => (
            (state.pose.xy() - g.xy()).norm(),
            wrap_angle(state.pose[2] - g[2]),
        ),
        None => (pos_err, e[2]),
    };
    metrics.observe(t, pos_err, e[2], settle, dev);
    e
}
