//! The systems a tick runs, one function each, in order: events → sense → reference → control →
//! actuate → step (the lane's plant, `lanes`) → record. They see a robot's components and the
//! plant that holds it; only `events_system` sees the `Sim` (an event may be for every robot).

use super::*;

/// Scene events due by `t`: payloads, friction changes, pushes, new goals. Robots are visited in
/// scene order (an event for every robot that fails names the first).
pub(super) fn events_system(sim: &mut Sim, t: f64) -> Result<(), SimError> {
    let dt_s = sim.clock.dt_s;
    while let Some(e) = sim.events.get(sim.next_event) {
        if e.at_s > t + 0.5 * dt_s {
            break;
        }
        let (target, action) = (e.robot, e.action.clone());
        for i in 0..sim.at.len() {
            if target.is_some_and(|r| r != i) {
                continue;
            }
            let (robot, plant, k) = sim.robot_mut(i);
            apply_action(robot, plant, k, &action, t)?;
        }
        sim.next_event += 1;
        // An event may shove a robot or change its mass: group by reach again before stepping.
        if let Some(r) = &mut sim.regroup {
            r.due_step = sim.clock.step;
        }
    }
    Ok(())
}

/// One robot's share of an event: `plant` holds it as robot `k`.
fn apply_action(
    robot: &mut Robot,
    plant: &mut dyn Plant,
    k: usize,
    action: &ActionSpec,
    t: f64,
) -> Result<(), SimError> {
    let (m, j) = plant.mass_properties(k);
    let drive = &mut robot.drive;
    match action {
        ActionSpec::SetMass(v) => plant.set_mass_properties(k, *v, j),
        ActionSpec::SetInertia(v) => plant.set_mass_properties(k, m, *v),
        ActionSpec::AddPayload {
            mass_kg,
            inertia_kg_m2,
        } => {
            crate::scene::MassBook::track_payload(&mut drive.payloads, *mass_kg, *inertia_kg_m2);
            plant.add_payload(k, *mass_kg, *inertia_kg_m2)
        }
        ActionSpec::RemovePayload => {
            if let Some((m, j)) = drive.payloads.pop() {
                plant.add_payload(k, -m, -j);
            }
        }
        ActionSpec::SetFriction(f) => {
            plant.set_friction(k, f.to_friction().scaled(drive.friction_scale))
        }
        ActionSpec::Push { impulse_n_s } => plant.apply_impulse(k, [impulse_n_s.0, impulse_n_s.1]),
        ActionSpec::NewGoal { pose, limits } => {
            new_path(robot, plant.state(k).pose, t, &[pose.to_vec()], limits)?
        }
        ActionSpec::NewPath { poses, limits } => {
            let poses: Vec<Vec3> = poses.iter().map(|p| p.to_vec()).collect();
            new_path(robot, plant.state(k).pose, t, &poses, limits)?
        }
    }
    Ok(())
}

/// A robot's new reference from its current reference pose: a C² path through `poses`, or for
/// one goal with `limits.cruise`, [`Path::cruise`].
pub(super) fn new_path(
    robot: &mut Robot,
    pose_now: Vec3,
    t: f64,
    poses: &[Vec3],
    limits: &crate::scene::LimitsSpec,
) -> Result<(), SimError> {
    let tracking = &mut robot.tracking;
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
        robot: robot.name.clone(),
        source,
    })?;
    let goal = path.end_pose();
    tracking.segment = Some(([pose_now.x, pose_now.y], [goal.x, goal.y]));
    tracking.goal = Some(goal);
    tracking.reference = Reference::Path(path);
    robot.drive.controller.on_new_reference();
    Ok(())
}

/// What the controllers see: the plant's state (ground truth for now) and the chassis height.
pub(super) fn sense_system(k: usize, sensed: &mut Sensed, plant: &dyn Plant, t: f64) {
    sensed.state = plant.state(k);
    let measured = match &mut sensed.sensor {
        Sensor::Truth => sensed.state,
        Sensor::Encoders(o) => {
            let mut angles = plant.wheel_angles_rad(k);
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
    sensed.height_m = plant.chassis_height_m(k);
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
    k: usize,
    drive: &Drive,
    sensed: &mut Sensed,
    plant: &mut dyn Plant,
    t: f64,
) {
    let u = match &mut sensed.realism {
        Some(r) => r.actuate(drive.output.applied_v, drive.voltage_limit_v, t),
        None => drive.output.applied_v,
    };
    plant.set_voltages(k, u);
}

/// sense → reference → (on control ticks, `control` being the tick's hold) control → actuate,
/// for robot `k` of `plant`. The robots do not interact before the plant steps, so one pass over
/// the robots, each running the systems in order, is the same schedule as one pass per system.
#[inline]
pub(super) fn tick_robot(
    robot: &mut Robot,
    k: usize,
    plant: &mut dyn Plant,
    t: f64,
    control: Option<f64>,
) {
    sense_system(k, &mut robot.sensed, plant, t);
    reference_system(&robot.tracking, &mut robot.sensed, t);
    if let Some(control_dt) = control {
        control_system(
            &mut robot.drive,
            &robot.sensed,
            &mut robot.log,
            t,
            control_dt,
        );
        actuate_system(k, &robot.drive, &mut robot.sensed, plant, t);
    }
}

/// record: robot `k`'s metrics from this tick, and on telemetry ticks (`row`) its trail point and
/// row.
#[inline]
pub(super) fn record_robot(
    robot: &mut Robot,
    k: usize,
    plant: &dyn Plant,
    t: f64,
    row: bool,
) -> Option<Row> {
    let (sensed, log) = (&robot.sensed, &mut robot.log);
    let error = observe(&mut log.metrics, &robot.tracking, t, sensed);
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
    let (mass_kg, inertia_kg_m2) = plant.mass_properties(k);
    let drive = &robot.drive;
    Some(Row {
        t_s: t,
        robot: robot.id,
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
