//! The plants side by side, open loop: the same voltages on model (4) (the analytic plant) and
//! on both Rapier wheel models, and how far each Rapier plant's twist is from the model's. A
//! closed loop hides a plant that moves differently (the controller makes up for it); open loop
//! nothing does. Builds scenes and runs them through [`Sim`]; touches nothing else.
//!
//! Each robot keeps its scene's start, parameters, friction, events and realism; its controller
//! becomes its scene's voltage script if it has one, else [`default_script`]. Every plant runs at
//! the same step (the scene's, at most the rollers' [`crate::plant::ROLLERS_DT_S`]), and the twists are compared
//! at every telemetry row: for each component (ẋ, ẏ, θ̇, world frame), the RMS of the difference
//! relative to the RMS on model (4).

use crate::scene::{ControllerSpec, PlantSpec, Scene, ScriptSpec, SineSpec, WheelSpec};
use crate::sim::{PlantChoice, Sim, SimError};
use serde::Serialize;

/// Below this RMS on model (4) (m/s, rad/s) a component is not compared: a relative difference of
/// next to nothing says nothing (a strafe along x at heading 0 has ẏ = 0).
pub const MIN_RMS: f64 = 1e-3;

/// The open-loop run of one robot on one Rapier plant against model (4).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RobotAgreement {
    /// The robot's name in the scene.
    pub robot: String,
    /// "contact" or "rollers".
    pub plant: String,
    /// RMS of (ẋ, ẏ, θ̇) − model's, relative to the model's RMS (%); NaN (null in JSON) for a
    /// component whose RMS on the model is under [`MIN_RMS`].
    pub twist_rms_pct: [f64; 3],
    /// The model's RMS of (ẋ, ẏ, θ̇) (m/s, m/s, rad/s): how much there was to compare.
    pub model_rms: [f64; 3],
    /// How far apart the two end poses are (m, rad).
    pub end_apart_m: f64,
    /// How far apart the two end headings are (rad).
    pub end_apart_rad: f64,
}

/// Every robot of a scene on both Rapier plants, and the twists over time for figures.
#[derive(Debug, Clone, Serialize)]
pub struct Agreement {
    /// The scene's display name.
    pub scene: String,
    /// How long every plant ran, open loop (s).
    pub duration_s: f64,
    /// The step every plant ran at (s): the scene's, at most [`crate::plant::ROLLERS_DT_S`].
    pub dt_s: f64,
    /// Per robot: "the scene's" or "default sines".
    pub scripts: Vec<String>,
    /// Per Rapier plant ("contact", then "rollers"), per robot: its agreement with model (4).
    pub rows: Vec<RobotAgreement>,
    /// Per plant ("analytic", "contact", "rollers"), per robot: (t, ẋ, ẏ, θ̇) at each row.
    #[serde(skip)]
    pub traces: Vec<(String, Vec<Vec<[f64; 4]>>)>,
}

impl Agreement {
    /// The largest relative RMS of any component on `plant` (%).
    pub fn worst_pct(&self, plant: &str) -> f64 {
        self.rows
            .iter()
            .filter(|r| r.plant == plant)
            .flat_map(|r| r.twist_rms_pct)
            .filter(|p| !p.is_nan())
            .fold(0.0, f64::max)
    }

    /// The table as text: one line per robot and plant.
    pub fn table(&self) -> String {
        let mut out = format!(
            "{}: open loop for {:.1} s at dt {} ms, twist RMS off model (4) relative to its RMS\n",
            self.scene,
            self.duration_s,
            self.dt_s * 1e3
        );
        let w = self
            .rows
            .iter()
            .map(|r| r.robot.len())
            .max()
            .unwrap_or(5)
            .max(5);
        out += &format!(
            "{:<w$}  {:<8} {:>8} {:>8} {:>8}   end poses apart\n",
            "robot", "plant", "vx", "vy", "ω"
        );
        for r in &self.rows {
            let [x, y, z] = r.twist_rms_pct.map(pct);
            out += &format!(
                "{:<w$}  {:<8} {:>8} {:>8} {:>8}   {:.1} mm, {:.2}°\n",
                r.robot,
                r.plant,
                x,
                y,
                z,
                r.end_apart_m * 1e3,
                r.end_apart_rad.to_degrees()
            );
        }
        if self
            .rows
            .iter()
            .any(|r| r.twist_rms_pct.iter().any(|p| p.is_nan()))
        {
            out += &format!(
                "—: the model hardly moves along that component (RMS under {MIN_RMS}), nothing to compare\n"
            );
        }
        out
    }
}

/// "1.23%", or "—" for a component not compared.
pub fn pct(p: f64) -> String {
    if p.is_nan() {
        "—".to_string()
    } else {
        format!("{p:.2}%")
    }
}

/// A script that excites every direction: three sines of 0.1–0.25 Hz at 67–92 % of the supply,
/// out of phase, so that the robot translates and turns both ways and its wheels reverse.
pub fn default_script(voltage_limit_v: f64) -> ScriptSpec {
    let k = voltage_limit_v / 24.0;
    let sine = |amplitude_v: f64, frequency_hz, phase_rad| SineSpec {
        amplitude_v: amplitude_v * k,
        frequency_hz,
        phase_rad,
        offset_v: 0.0,
    };
    ScriptSpec::Sines([
        sine(20.0, 0.15, 0.0),
        sine(16.0, 0.25, 1.0),
        sine(22.0, 0.1, 2.0),
    ])
}

/// `scene` open loop as [`Agreement`] describes it, for `duration_s` (default: the scene's, at
/// most 10 s: open loop, a robot's path only drifts further).
pub fn agree(scene: &Scene, duration_s: Option<f64>) -> Result<Agreement, SimError> {
    let duration_s = duration_s.unwrap_or(scene.duration_s.min(10.0));
    // The scene on roller wheels: its own Rapier settings (or the defaults with its friction) at a
    // step the rollers take; every plant runs at that step.
    let mut open = scene.on_roller_wheels();
    // The control period must stay a whole number of the (perhaps finer) steps.
    let steps = (1.0 / (scene.control_rate_hz * open.dt_s)).round().max(1.0);
    open.control_rate_hz = 1.0 / (steps * open.dt_s);
    let mut scripts = Vec::new();
    for robot in &mut open.robots {
        if matches!(robot.controller, ControllerSpec::VoltageScript(_)) {
            scripts.push("the scene's".to_string());
        } else {
            let limit = robot.params.voltage_limit_v.unwrap_or(24.0);
            robot.controller = ControllerSpec::VoltageScript(default_script(limit));
            scripts.push("default sines".to_string());
        }
    }
    let names = scene.robot_names();
    let mut traces = Vec::new();
    for (label, wheels) in [
        ("analytic", None),
        ("contact", Some(WheelSpec::Contact)),
        ("rollers", Some(WheelSpec::Rollers)),
    ] {
        let mut s = open.clone();
        match (&mut s.plant, wheels) {
            (PlantSpec::Rapier(r), Some(wheels)) => r.wheels = wheels,
            _ => s.plant = scene.plant.clone(),
        }
        let choice = if wheels.is_some() {
            PlantChoice::Rapier
        } else {
            PlantChoice::Analytic
        };
        let mut sim = Sim::new(&s, choice, Some(duration_s))?;
        let mut per_robot = vec![Vec::new(); names.len()];
        sim.run(&mut |row| {
            let t = row.state.twist;
            per_robot[row.robot].push([row.t_s, t.x, t.y, t.z]);
        })?;
        let ends: Vec<_> = (0..names.len())
            .map(|i| {
                let (plant, k) = sim.plant_of(i);
                plant.state(k).pose
            })
            .collect();
        traces.push((label.to_string(), per_robot, ends));
    }
    let (model, model_ends) = (&traces[0].1, &traces[0].2);
    let mut rows = Vec::new();
    for (label, per_robot, ends) in &traces[1..] {
        for (i, name) in names.iter().enumerate() {
            let (a, b) = (&model[i], &per_robot[i]);
            let n = a.len().min(b.len()).max(1) as f64;
            let mut pct = [0.0; 3];
            let mut rms = [0.0; 3];
            for k in 0..3 {
                let diff: f64 = a
                    .iter()
                    .zip(b)
                    .map(|(p, q)| (p[k + 1] - q[k + 1]).powi(2))
                    .sum();
                let own: f64 = a.iter().map(|p| p[k + 1].powi(2)).sum();
                rms[k] = (own / n).sqrt();
                // A component the model hardly moves along has no relative difference to speak of.
                pct[k] = if rms[k] >= MIN_RMS {
                    100.0 * (diff / own).sqrt()
                } else {
                    f64::NAN
                };
            }
            let d = ends[i] - model_ends[i];
            rows.push(RobotAgreement {
                robot: name.clone(),
                plant: label.clone(),
                twist_rms_pct: pct,
                model_rms: rms,
                end_apart_m: d.xy().norm(),
                end_apart_rad: d.z.abs(),
            });
        }
    }
    Ok(Agreement {
        scene: scene.display_name().to_string(),
        duration_s,
        dt_s: open.dt_s,
        scripts,
        rows,
        traces: traces.into_iter().map(|(l, t, _)| (l, t)).collect(),
    })
}
