//! Scene files: the RON schema, its defaults, and validation with `file:line:column` errors.
//!
//! A scene holds the plant and its settings, the time step, the controller rate, the duration, a seed,
//! one or more robots (parameter overrides, start pose, controller, reference) and timed events.
//! Unknown fields are errors. Numbers are checked as they are parsed (see `check`), so that RON reports
//! where they are; cross-field rules are checked after parsing (`validate`) and located in the text
//! by `locate`. This room turns text into validated data and builds runtime objects from it; it
//! runs nothing.
//!
//! - `plant_spec`, `robot_spec`, `controller_spec`, `reference_spec`, `event_spec`: the schema;
//! - `check`: value checks while parsing; `validate`: rules across fields; `locate`: where a field is;
//! - `defaults`: the values a scene gets when it says nothing.

mod check;
mod controller_spec;
mod defaults;
mod estimator_spec;
mod event_spec;
pub mod locate;
mod plant_spec;
mod reference_spec;
mod robot_spec;
mod validate;

pub use controller_spec::*;
pub use estimator_spec::{CompositeSpec, EstimatorSpec};
pub use event_spec::*;
pub use plant_spec::*;
pub use reference_spec::*;
pub use robot_spec::*;
pub use validate::{MAX_ROBOTS, MAX_SUBSTEPS, MIN_DT_S, WORLD_HALF_SIZE_M};

use serde::{Deserialize, Serialize};
use std::path::Path as FsPath;
use std::sync::Arc;

/// The largest scene file read (bytes).
pub const MAX_SCENE_BYTES: u64 = 10_000_000;

/// Why a scene could not be loaded.
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    /// The file could not be read: missing, too large, not UTF-8.
    #[error("{file}: cannot read the scene: {reason}")]
    Io {
        /// The file, as given.
        file: String,
        /// What went wrong.
        reason: String,
    },
    /// The text is not a scene: RON syntax, an unknown or missing field, a value out of range.
    #[error("{}: {reason}", located(file, Some((*line, *column))))]
    Parse {
        /// The file's name; empty for text parsed without one.
        file: String,
        /// Where the parser stopped (1-based line).
        line: usize,
        /// ... and column (1-based).
        column: usize,
        /// The parser's message, in the scene's words.
        reason: String,
    },
    /// A rule across fields; `at` is the line and column of the field when the scene has a text.
    #[error("{}: {place}: {reason}", located(file, *at))]
    Invalid {
        /// The file's name (the scene's name when it was not parsed from text).
        file: String,
        /// (line, column) of the field, 1-based; `None` without a text or a field written.
        at: Option<(usize, usize)>,
        /// The field's path (`robots[1].params.mass_kg`).
        place: String,
        /// Which rule it breaks.
        reason: String,
    },
}

/// What the parts of a scene are called in a scene file, for the Rust types serde names in its
/// errors ("Unexpected field named `foo` in `RobotSpec`" becomes "… in a robot").
const SCENE_WORDS: &[(&str, &str)] = &[
    ("`Scene`", "the scene"),
    ("`RobotSpec`", "a robot (robots: [(…)])"),
    ("`ParamsSpec`", "a robot's params"),
    (
        "`ControllerSpec`",
        "a controller (Adaptive, Fixed or VoltageScript)",
    ),
    ("`AdaptiveSpec`", "Adaptive(…)"),
    ("`FixedSpec`", "Fixed(…)"),
    ("`ScriptSpec`", "a voltage script (Piecewise or Sines)"),
    (
        "`ScriptStep`",
        "a step of Piecewise([(at_s: …, volts: (…)), …])",
    ),
    ("`SineSpec`", "a sine of Sines((…), (…), (…))"),
    ("`SignSpec`", "sign (Exact, Tanh(ε) or Sat(ε))"),
    ("`EstimatorSpec`", "estimator (Paper or Composite)"),
    ("`CompositeSpec`", "Composite(…)"),
    ("`SensorSpec`", "sensor (Truth or Encoders)"),
    ("`ReferenceSpec`", "a reference"),
    ("`HeadingSpec`", "heading (Fixed, Tangent or …)"),
    ("`LimitsSpec`", "limits"),
    ("`PoseSpec`", "a pose (x: …, y: …, theta: …)"),
    ("`PlantSpec`", "plant (Analytic or Rapier)"),
    ("`AnalyticSpec`", "Analytic(…)"),
    ("`RapierSpec`", "Rapier(…)"),
    ("`WheelSpec`", "wheels (Contact or Rollers)"),
    ("`FrictionSpec`", "friction (None, Constant or Coulomb)"),
    ("`ZoneSpec`", "a zone"),
    ("`ObstacleSpec`", "an obstacle"),
    ("`EventSpec`", "an event (at_s: …, action: …)"),
    ("`ActionSpec`", "an event's action"),
    ("`RealismSpec`", "realism"),
    ("`Saturation`", "saturation"),
    ("`AntiWindup`", "anti_windup"),
];

/// `reason` with the Rust types it names written as the scene's own words.
fn in_scene_words(reason: &str) -> String {
    let mut out = reason
        .replace("for struct `", "for `")
        .replace("in enum `", "in `");
    for (rust, scene) in SCENE_WORDS {
        out = out.replace(rust, scene);
    }
    out
}

/// The identifier-like word at 1-based `line`, `column` of `text` (empty where there is none).
fn word_at(text: &str, line: usize, column: usize) -> String {
    text.lines()
        .nth(line.saturating_sub(1))
        .map(|l| {
            l.chars()
                .skip(column.saturating_sub(1))
                .skip_while(|c| c.is_whitespace())
                .take_while(|c| c.is_alphanumeric() || *c == '_')
                .collect()
        })
        .unwrap_or_default()
}

/// `file:line:column`; text parsed without a file name (`file` empty) is `line:column`.
pub(crate) fn located(file: &str, at: Option<(usize, usize)>) -> String {
    match (at, file.is_empty()) {
        (Some((line, column)), false) => format!("{file}:{line}:{column}"),
        (Some((line, column)), true) => format!("{line}:{column}"),
        (None, false) => file.to_string(),
        (None, true) => "the scene".to_string(),
    }
}

/// The text a scene was parsed from, kept to locate errors found after parsing.
#[derive(Debug)]
pub struct Source {
    /// The file's name, as errors give it.
    pub file: String,
    /// Where each field is written in the text.
    pub locations: locate::Locations,
}

/// A whole scene file.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    /// Shown in tables and summaries; defaults to the file name without `.ron`.
    #[serde(default)]
    pub name: Option<String>,
    /// A line about what the scene shows; may be empty.
    #[serde(default)]
    pub description: String,
    /// The plant and its settings; default the analytic plant.
    #[serde(default)]
    pub plant: PlantSpec,
    /// Plant integration step (s).
    #[serde(default = "defaults::dt_s", deserialize_with = "check::positive")]
    pub dt_s: f64,
    /// Controller rate (Hz); its period must be a whole number of plant steps.
    #[serde(
        default = "defaults::control_rate_hz",
        deserialize_with = "check::positive"
    )]
    pub control_rate_hz: f64,
    /// Simulated time (s).
    #[serde(deserialize_with = "check::positive")]
    pub duration_s: f64,
    /// Telemetry rows per second written to telemetry.csv.
    #[serde(
        default = "defaults::record_rate_hz",
        deserialize_with = "check::positive"
    )]
    pub record_rate_hz: f64,
    /// Seed for the random parts of a run (sensor noise, sweeps); the analytic plant uses none.
    #[serde(default, deserialize_with = "check::whole")]
    pub seed: u64,
    /// The robots, at least one, in the order runs, tables and colours follow.
    #[serde(deserialize_with = "check::at_least_one_robot")]
    pub robots: Vec<RobotSpec>,
    /// Whether robots collide with each other (plants with collisions; the analytic plant has none).
    #[serde(default = "defaults::yes")]
    pub robots_collide: bool,
    /// Static boxes and walls (the Rapier plant only).
    #[serde(default)]
    pub obstacles: Vec<ObstacleSpec>,
    /// Timed events (payloads, friction, pushes, new goals); a run applies them by time.
    #[serde(default)]
    pub events: Vec<EventSpec>,
    /// Where the scene's fields are written, when it was parsed from text.
    #[serde(skip)]
    pub source: Option<Arc<Source>>,
}

/// The RON dialect of scene files: `Some(..)` may be left out, and enum variants wrapping a struct
/// may be written `Adaptive(k_p: ..)` instead of `Adaptive((k_p: ..))`.
pub fn ron_options() -> ron::Options {
    ron::Options::default().with_default_extension(
        ron::extensions::Extensions::IMPLICIT_SOME
            | ron::extensions::Extensions::UNWRAP_VARIANT_NEWTYPES,
    )
}

impl Scene {
    /// (time, label) of every event, for plots' time axes.
    pub fn event_marks(&self) -> Vec<(f64, String)> {
        self.events.iter().map(|e| (e.at_s, e.label())).collect()
    }

    /// Reads and validates a scene file.
    pub fn load(path: &FsPath) -> Result<Scene, SceneError> {
        use std::io::Read;
        let file = path.display().to_string();
        let io = |reason: String| SceneError::Io {
            file: file.clone(),
            reason,
        };
        // Read at most one byte past the limit: /dev/zero or a runaway file is refused, not slurped.
        let mut bytes = Vec::new();
        std::fs::File::open(path)
            .and_then(|f| f.take(MAX_SCENE_BYTES + 1).read_to_end(&mut bytes))
            .map_err(|e| io(e.to_string()))?;
        if bytes.len() as u64 > MAX_SCENE_BYTES {
            return Err(io(format!(
                "the file is larger than {} MB; a scene is at most that",
                MAX_SCENE_BYTES / 1_000_000
            )));
        }
        let text = String::from_utf8(bytes).map_err(|e| io(format!("not UTF-8 text ({e})")))?;
        let mut scene = Scene::parse(&text, &file)?;
        if scene.name.is_none() {
            scene.name = path.file_stem().map(|s| s.to_string_lossy().into_owned());
        }
        Ok(scene)
    }

    /// Parses and validates scene text; `file` names it in errors.
    pub fn parse(text: &str, file: &str) -> Result<Scene, SceneError> {
        // A UTF-8 byte order mark (editors on Windows write one) becomes a space: same columns.
        let owned;
        let text = match text.strip_prefix('\u{feff}') {
            Some(rest) => {
                owned = format!(" {rest}");
                owned.as_str()
            }
            None => text,
        };
        let mut scene: Scene = ron_options().from_str(text).map_err(|e| {
            let (line, column) = (e.span.start.line, e.span.start.col);
            let mut reason = in_scene_words(&e.code.to_string());
            // `nan` or `Infinity` where a number goes: say what it read and what RON calls them.
            let word = word_at(text, line, column);
            if reason == "Expected float" && !word.is_empty() {
                reason = format!(
                    "expected a number, got `{word}` (RON writes NaN and inf, and a scene needs finite numbers)"
                );
            }
            // The value checks do not know their field; name it from the text before the error.
            if reason.starts_with("expected")
                && let Some(field) = field_before(text, line, column)
            {
                reason = format!("`{field}`: {reason}");
            }
            SceneError::Parse {
                file: file.to_string(),
                line,
                column,
                reason,
            }
        })?;
        scene.source = Some(Arc::new(Source {
            file: file.to_string(),
            locations: locate::Locations::of(text),
        }));
        scene.check()?;
        Ok(scene)
    }

    /// The same scene on the Rapier plant with roller wheels: its own Rapier settings if it has
    /// them (zones, grip), else the defaults with its friction; the step made fine enough for
    /// the rollers.
    pub fn on_roller_wheels(&self) -> Scene {
        let mut s = self.clone();
        let spec = match &self.plant {
            PlantSpec::Rapier(r) => r.clone(),
            PlantSpec::Analytic(a) => RapierSpec {
                friction: a.friction,
                ..RapierSpec::default()
            },
        };
        s.plant = PlantSpec::Rapier(RapierSpec {
            wheels: WheelSpec::Rollers,
            ..spec
        });
        s.dt_s = s.dt_s.min(crate::plant::ROLLERS_DT_S);
        s
    }

    /// The scene as JSON text, every field written out (defaults included): what snapshots and
    /// recorded sessions carry, and [`Scene::from_json`] reads back to the same scene.
    pub fn to_json(&self) -> String {
        // A scene is plain data of strings, numbers and lists: serde_json cannot fail on it.
        serde_json::to_string(self).unwrap_or_default()
    }

    /// The scene of [`Scene::to_json`]'s text, checked as a parsed one is. `what` names the text
    /// in errors (a recording's file, "a snapshot").
    pub fn from_json(text: &str, what: &str) -> Result<Scene, SceneError> {
        let scene: Scene = serde_json::from_str(text).map_err(|e| SceneError::Parse {
            file: what.to_string(),
            line: e.line(),
            column: e.column(),
            reason: format!("not a scene: {e}"),
        })?;
        scene.check()?;
        Ok(scene)
    }

    /// The scene's name, for tables.
    pub fn display_name(&self) -> &str {
        self.name.as_deref().unwrap_or("scene")
    }

    /// Robot names, defaulted and unique.
    pub fn robot_names(&self) -> Vec<String> {
        let many = self.robots.len() > 1;
        self.robots
            .iter()
            .enumerate()
            .map(|(i, r)| {
                r.name.clone().unwrap_or_else(|| {
                    if many {
                        format!("robot-{}", i + 1)
                    } else {
                        "robot".into()
                    }
                })
            })
            .collect()
    }

    /// Plant steps per control tick.
    pub fn steps_per_control(&self) -> u64 {
        (1.0 / (self.control_rate_hz * self.dt_s)).round().max(1.0) as u64
    }

    /// Plant steps per telemetry row.
    pub fn steps_per_record(&self) -> u64 {
        (1.0 / (self.record_rate_hz * self.dt_s)).round().max(1.0) as u64
    }
}

/// The last `name:` on `line` before `column` (1-based), if any.
fn field_before(text: &str, line: usize, column: usize) -> Option<String> {
    let l = text.lines().nth(line.checked_sub(1)?)?;
    let head: String = l.chars().take(column.saturating_sub(1)).collect();
    let colon = head.rfind(':')?;
    let name: String = head[..colon]
        .trim_end()
        .chars()
        .rev()
        .take_while(|c| c.is_alphanumeric() || *c == '_')
        .collect::<Vec<_>>()
        .into_iter()
        .rev()
        .collect();
    if name.is_empty() { None } else { Some(name) }
}
