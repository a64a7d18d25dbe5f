//! Rules across the fields of a scene, checked after parsing: each error names its field and, where
//! the scene came from text, its line:column. The rules of the Rapier plant (robot geometry, the
//! chassis's share of the mass, the rollers' step) are also checked for a scene run on Rapier that
//! was written for the analytic plant.

use super::{ActionSpec, MassBook, PlantSpec, ReferenceSpec, Scene, SceneError};
use crate::plant::{RapierSettings, chassis_share};

/// The most robots a scene may hold (each is a body set in Rapier and a mesh in every picture).
pub const MAX_ROBOTS: usize = 1000;

/// How far from the origin positions and sizes may reach (m): Rapier and the renderer work in
/// single precision, which keeps a millimetre only within about 10 km.
pub const WORLD_HALF_SIZE_M: f64 = 1e4;

/// The finest plant step (s).
pub const MIN_DT_S: f64 = 1e-6;

/// The most Rapier solver iterations (`substeps`) a step may take.
pub const MAX_SUBSTEPS: u8 = 16;

/// The smallest wheel (m): below it the contact tolerances of the physics are the wheel's size.
const MIN_WHEEL_RADIUS_M: f64 = 1e-3;

impl Scene {
    /// Where field `place` is written: "file:line:column", or the file (or scene) name alone.
    pub fn whereabouts(&self, place: &str) -> String {
        match &self.source {
            Some(s) => super::located(&s.file, s.locations.find(place)),
            None => self.display_name().to_string(),
        }
    }

    /// The [`SceneError::Invalid`] of field `place` (a path: `robots[0].params.mass_kg`) breaking
    /// a rule (`reason`), located in the scene's text when it has one.
    pub fn invalid(&self, place: impl Into<String>, reason: impl Into<String>) -> SceneError {
        let place = place.into();
        let (file, at) = match &self.source {
            Some(s) => (s.file.clone(), s.locations.find(&place)),
            None => (self.display_name().to_string(), None),
        };
        SceneError::Invalid {
            file,
            at,
            place,
            reason: reason.into(),
        }
    }

    /// Checks the rules across fields (what parsing alone cannot see). `Scene::parse` runs it, and
    /// so does `Sim::new`, for scenes built or edited in code (sweeps, the sandbox, the library).
    pub fn check(&self) -> Result<(), SceneError> {
        // Steps are counted in f64: past 2⁵³ a step no longer adds one.
        let steps = self.duration_s / self.dt_s;
        if !(steps.is_finite() && steps <= 2f64.powi(53)) {
            return Err(self.invalid(
                "duration_s",
                format!(
                    "{:e} s at dt_s = {:e} s is more plant steps than a run can count (at most 2^53); shorten it",
                    self.duration_s, self.dt_s
                ),
            ));
        }
        let ratio = 1.0 / (self.control_rate_hz * self.dt_s);
        if ratio < 1.0 - 1e-9 || (ratio - ratio.round()).abs() > 1e-6 * ratio {
            return Err(self.invalid(
                "control_rate_hz",
                format!(
                    "the control period 1/{} Hz must be a whole number of plant steps of dt_s = {} s",
                    self.control_rate_hz, self.dt_s
                ),
            ));
        }
        if self.dt_s < MIN_DT_S {
            return Err(self.invalid(
                "dt_s",
                format!(
                    "{} s is finer than the finest step, {MIN_DT_S} s (the fastest dynamics of the plants are milliseconds)",
                    self.dt_s
                ),
            ));
        }
        if self.dt_s > 0.1 {
            return Err(self.invalid(
                "dt_s",
                format!(
                    "{} s is too coarse for the plant; use at most 0.1 s",
                    self.dt_s
                ),
            ));
        }
        if self.record_rate_hz * self.dt_s > 1.0 + 1e-9 {
            return Err(self.invalid(
                "record_rate_hz",
                format!(
                    "{} Hz is faster than the plant steps (1/dt_s = {} Hz); telemetry cannot be recorded more often than the plant moves",
                    self.record_rate_hz,
                    1.0 / self.dt_s
                ),
            ));
        }
        if self.robots.len() > MAX_ROBOTS {
            return Err(self.invalid(
                "robots",
                format!(
                    "{} robots; a scene holds at most {MAX_ROBOTS}",
                    self.robots.len()
                ),
            ));
        }
        self.check_names()?;
        self.check_robots()?;
        self.check_positions()?;
        self.check_events()?;
        if let PlantSpec::Rapier(r) = &self.plant {
            for (i, z) in r.zones.iter().enumerate() {
                if !(z.min_m.0 < z.max_m.0 && z.min_m.1 < z.max_m.1) {
                    return Err(self.invalid(
                        format!("plant.zones[{i}].max_m"),
                        format!(
                            "min_m {:?} must be below max_m {:?} in x and y",
                            z.min_m, z.max_m
                        ),
                    ));
                }
            }
            let settings = self
                .plant
                .rapier_settings(self.robots_collide, &self.obstacles);
            self.check_rapier(&settings)?;
        }
        Ok(())
    }

    fn check_names(&self) -> Result<(), SceneError> {
        let names = self.robot_names();
        for (i, n) in names.iter().enumerate() {
            if n.trim().is_empty() || n.chars().any(char::is_control) {
                return Err(self.invalid(
                    format!("robots[{i}].name"),
                    format!(
                        "{n:?}: a robot's name must have a visible character and no control characters (newlines, tabs)"
                    ),
                ));
            }
            if names[..i].contains(n) {
                return Err(self.invalid(
                    format!("robots[{i}].name"),
                    format!("the name \"{n}\" is used by another robot"),
                ));
            }
        }
        Ok(())
    }

    /// Geometry and parameters every plant needs.
    fn check_robots(&self) -> Result<(), SceneError> {
        for (i, r) in self.robots.iter().enumerate() {
            let p = r.params.to_params();
            if p.wheel_radius_m < MIN_WHEEL_RADIUS_M {
                return Err(self.invalid(
                    format!("robots[{i}].params.wheel_radius_m"),
                    format!(
                        "{} m is smaller than the smallest wheel, {MIN_WHEEL_RADIUS_M} m",
                        p.wheel_radius_m
                    ),
                ));
            }
            if p.wheel_radius_m >= p.base_radius_m {
                return Err(self.invalid(
                    format!("robots[{i}].params.wheel_radius_m"),
                    format!(
                        "a wheel of radius {} m does not fit a base of radius {} m: the wheel radius must be below the base radius (the wheels sit at the base radius, their hubs inside it)",
                        p.wheel_radius_m, p.base_radius_m
                    ),
                ));
            }
            if p.base_radius_m > 100.0 {
                return Err(self.invalid(
                    format!("robots[{i}].params.base_radius_m"),
                    format!(
                        "{} m: a robot's base radius is at most 100 m",
                        p.base_radius_m
                    ),
                ));
            }
            if let super::SensorSpec::Encoders { pulses_per_rev, .. } = r.sensor
                && !(1..=1_000_000).contains(&pulses_per_rev)
            {
                return Err(self.invalid(
                    format!("robots[{i}].sensor.pulses_per_rev"),
                    format!("{pulses_per_rev}: an encoder has 1 to 1000000 pulses per revolution"),
                ));
            }
            if let Some(reference) = &r.reference {
                reference
                    .build(r.start.to_vec())
                    .map_err(|e| self.invalid(format!("robots[{i}].reference"), e.to_string()))?;
            }
            r.realism.check().map_err(|(field, why)| {
                self.invalid(format!("robots[{i}].realism.{field}"), why)
            })?;
        }
        Ok(())
    }

    /// Every position and size within the world (see [`WORLD_HALF_SIZE_M`]).
    fn check_positions(&self) -> Result<(), SceneError> {
        let mut points: Vec<(String, f64)> = Vec::new();
        let mut pose = |place: String, p: &super::PoseSpec| {
            points.push((format!("{place}.x"), p.x));
            points.push((format!("{place}.y"), p.y));
        };
        for (i, r) in self.robots.iter().enumerate() {
            pose(format!("robots[{i}].start"), &r.start);
            let here = format!("robots[{i}].reference");
            match &r.reference {
                Some(ReferenceSpec::Pose(p)) => pose(here, p),
                Some(ReferenceSpec::Goal { pose: p, .. }) => pose(format!("{here}.pose"), p),
                Some(ReferenceSpec::Path { poses, .. }) => {
                    for (k, p) in poses.iter().enumerate() {
                        pose(format!("{here}.poses[{k}]"), p);
                    }
                }
                _ => {}
            }
        }
        for (i, e) in self.events.iter().enumerate() {
            match &e.action {
                ActionSpec::NewGoal { pose: p, .. } => pose(format!("events[{i}].action.pose"), p),
                ActionSpec::NewPath { poses, .. } => {
                    for (k, p) in poses.iter().enumerate() {
                        pose(format!("events[{i}].action.poses[{k}]"), p);
                    }
                }
                _ => {}
            }
        }
        for (i, r) in self.robots.iter().enumerate() {
            let here = format!("robots[{i}].reference");
            let pairs: Vec<(&str, (f64, f64))> = match &r.reference {
                Some(ReferenceSpec::Line { origin_m, .. }) => vec![("origin_m", *origin_m)],
                Some(ReferenceSpec::Ellipse {
                    center_m, radii_m, ..
                }) => vec![("center_m", *center_m), ("radii_m", *radii_m)],
                Some(ReferenceSpec::FigureEight {
                    center_m, size_m, ..
                }) => vec![("center_m", *center_m), ("size_m", *size_m)],
                _ => Vec::new(),
            };
            for (field, (a, b)) in pairs {
                points.push((format!("{here}.{field}"), a.abs().max(b.abs())));
            }
        }
        for (i, o) in self.obstacles.iter().enumerate() {
            let super::ObstacleSpec::Box {
                center_m, size_m, ..
            } = o;
            points.push((
                format!("obstacles[{i}].center_m"),
                center_m.0.abs().max(center_m.1.abs()),
            ));
            points.push((
                format!("obstacles[{i}].size_m"),
                size_m.iter().fold(0.0, |m: f64, v| m.max(*v)),
            ));
            if size_m.iter().any(|v| *v < 1e-4) {
                return Err(self.invalid(
                    format!("obstacles[{i}].size_m"),
                    format!("{size_m:?}: an obstacle is at least 0.1 mm on each side"),
                ));
            }
        }
        for (place, v) in points {
            if v.abs() > WORLD_HALF_SIZE_M {
                return Err(self.invalid(
                    place,
                    format!(
                        "{v} m is beyond the world's ±{WORLD_HALF_SIZE_M} m (positions and sizes are kept within 10 km, where single-precision physics still resolves a millimetre)"
                    ),
                ));
            }
        }
        Ok(())
    }

    /// Events: robots that exist, times within the run, masses that stay positive.
    fn check_events(&self) -> Result<(), SceneError> {
        let names = self.robot_names();
        for (i, e) in self.events.iter().enumerate() {
            if let Some(n) = &e.robot
                && !names.contains(n)
            {
                return Err(self.invalid(
                    format!("events[{i}].robot"),
                    format!("no robot is named \"{n}\" (robots: {})", names.join(", ")),
                ));
            }
            if e.at_s >= self.duration_s {
                return Err(self.invalid(
                    format!("events[{i}].at_s"),
                    format!(
                        "{} s is at or after the end of the scene ({} s): the event would never happen",
                        e.at_s, self.duration_s
                    ),
                ));
            }
        }
        // Later checks walk the events in time order, as the run applies them; the sort is stable,
        // so events at one time keep the file's order. Places name the file's index.
        let order = self.event_order();
        for (r, name) in self.robots.iter().zip(&names) {
            let p = r.params.to_params();
            let mut book = MassBook::new(p.mass_kg, p.inertia_kg_m2);
            for &i in &order {
                let e = &self.events[i];
                if e.robot.as_ref().is_some_and(|n| n != name) || !MassBook::counts(&e.action) {
                    continue;
                }
                if let ActionSpec::AddPayload {
                    mass_kg,
                    inertia_kg_m2,
                } = e.action
                    && mass_kg > 0.0
                    && inertia_kg_m2 < 0.0
                {
                    return Err(self.invalid(
                        format!("events[{i}].action.inertia_kg_m2"),
                        format!("a payload put on has inertia >= 0, got {inertia_kg_m2}"),
                    ));
                }
                if !book.apply(&e.action) {
                    return Err(self.invalid(
                        format!("events[{i}].action"),
                        format!(
                            "robot \"{name}\" carries no payload to take off at t = {} s",
                            e.at_s
                        ),
                    ));
                }
                let (m, j) = (book.mass_kg, book.inertia_kg_m2);
                if m <= 0.0 || j <= 0.0 {
                    return Err(self.invalid(
                        format!("events[{i}].action"),
                        format!(
                            "robot \"{name}\" would be left with mass {m} kg and inertia {j} kg·m²; both must stay > 0"
                        ),
                    ));
                }
            }
        }
        Ok(())
    }

    /// The events' indices in the order a run applies them: by time, the file's order at one time.
    pub fn event_order(&self) -> Vec<usize> {
        let mut order: Vec<usize> = (0..self.events.len()).collect();
        order.sort_by(|&a, &b| self.events[a].at_s.total_cmp(&self.events[b].at_s));
        order
    }

    /// The rules of the Rapier plant with `settings`: the rollers' step, and a chassis left with
    /// positive mass and inertia once the wheels and payloads are counted, through every event.
    pub fn check_rapier(&self, settings: &RapierSettings) -> Result<(), SceneError> {
        if let Some(max_s) = settings.wheels.max_step_exceeded(self.dt_s) {
            return Err(self.invalid(
                "dt_s",
                format!(
                    "{} s is too coarse for `wheels: Rollers`: the rollers bounce off the ground above {max_s} s (`wheels: Contact` runs at coarser steps)",
                    self.dt_s,
                ),
            ));
        }
        if let PlantSpec::Rapier(r) = &self.plant
            && let Some(substeps) = r.substeps
            && !(1..=MAX_SUBSTEPS).contains(&substeps)
        {
            return Err(self.invalid(
                "plant.substeps",
                format!(
                    "{}: from 1 to {MAX_SUBSTEPS} solver iterations a step",
                    substeps
                ),
            ));
        }
        let m_w = settings.wheel_mass_kg;
        let min_w = settings.wheels.min_wheel_mass_kg();
        if m_w <= min_w {
            return Err(self.invalid(
                "plant.wheel_mass_kg",
                format!(
                    "{m_w} kg: a roller wheel's eight rollers weigh {min_w} kg, so the wheel must weigh more"
                ),
            ));
        }
        let names = self.robot_names();
        for (r, (ri, name)) in self.robots.iter().zip(names.iter().enumerate()) {
            let p = r.params.to_params();
            let mut book = MassBook::new(p.mass_kg, p.inertia_kg_m2);
            let check = |book: &MassBook, place: String| -> Result<(), SceneError> {
                let (pm, pj) = book.payload_totals();
                let total = crate::robot::RobotParams {
                    mass_kg: book.mass_kg,
                    inertia_kg_m2: book.inertia_kg_m2,
                    ..p
                };
                let (m_c, j_c) = chassis_share(&total, m_w, pm, pj);
                if m_c <= 0.0 || j_c <= 0.0 {
                    return Err(self.invalid(
                        place,
                        format!(
                            "robot \"{name}\" of mass {} kg and inertia {} kg·m² leaves its chassis {m_c:.4} kg and {j_c:.4} kg·m² once its three {m_w} kg wheels{} are counted; the Rapier plant needs both > 0 (raise mass_kg and inertia_kg_m2, or lower plant.wheel_mass_kg)",
                            book.mass_kg,
                            book.inertia_kg_m2,
                            if pm > 0.0 { " and payloads" } else { "" },
                        ),
                    ));
                }
                Ok(())
            };
            check(&book, format!("robots[{ri}].params.mass_kg"))?;
            for i in self.event_order() {
                let e = &self.events[i];
                if e.robot.as_ref().is_some_and(|n| n != name) || !MassBook::counts(&e.action) {
                    continue;
                }
                book.apply(&e.action);
                check(&book, format!("events[{i}].action"))?;
            }
        }
        Ok(())
    }
}
