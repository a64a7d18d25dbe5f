//! Recorded sessions: what a window session did to its run, tick by tick, to write down and play
//! back exactly.
//!
//! A session's run changes only through [`SessionAction`]s (a goal, a path, a payload, a push,
//! driving by hand, a controller from the panel, friction patches, a scene loaded, a branch from
//! history), each stamped with the tick it took effect at; pauses are noted too, for playback.
//! A recording is the scene, the plant and the session's length, then those entries in order:
//! [`Replay`](replay::Replay) applies them to a fresh run at the same ticks and gets the same
//! telemetry bit for bit. [`History`](history::History) keeps snapshots of the run at an interval,
//! so that a session can go on from any instant of its last minutes.
//!
//! On disk (`omnibot drive --record FILE`): JSON lines — a header, one line per entry, and an end
//! line with the entry count and the CRC-32 of every line before it, written when the session
//! closes. Written beside its final name and renamed into place then, so a session cut off leaves
//! `FILE.partial`, never a recording that would replay a different run. Owns no window and no
//! plant: it drives a [`Sim`] through its public calls.

pub mod history;
pub mod replay;

use crate::plant::Zone;
use crate::robot::{RobotParams, Vec3};
use crate::scene::{ActionSpec, ControllerSpec, Scene};
use crate::sim::{PlantChoice, Sim, SimError};
use serde::{Deserialize, Serialize};
use std::io::Write;
use std::path::{Path, PathBuf};

/// The layout of recordings; bumped when entries change shape.
pub const RECORDING_FORMAT: u32 = 1;
/// The largest recording read (bytes).
const MAX_RECORDING_BYTES: u64 = 1 << 31;

/// One thing a session did to its run.
// A few a tick at most, written out as they come: their size does not matter.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum SessionAction {
    /// A scene event asked of a robot (or of all of them: `robot` None) from the window: a goal,
    /// a path, a payload, a push (the perturbation spring is pushes), a friction change.
    Schedule {
        /// The robot's name; None: every robot.
        robot: Option<String>,
        /// The event.
        action: ActionSpec,
    },
    /// Driving by hand ([`Sim::steer`]'s arguments).
    Steer {
        /// The robot's name.
        robot: String,
        /// The world velocity asked (m/s, m/s, rad/s).
        v_cmd: [f64; 3],
        /// The acceleration limits (m/s², m/s², rad/s²).
        accel: [f64; 3],
        /// The time to reach it (s).
        horizon_s: f64,
    },
    /// A robot given its scene reference back ([`Sim::restore_reference`]).
    RestoreReference {
        /// The robot's name.
        robot: String,
    },
    /// The ground's friction patches replaced ([`Sim::set_zones`]).
    SetZones {
        /// The patches from now on.
        zones: Vec<Zone>,
    },
    /// A robot's controller replaced by one built from a spec (the panel's apply, Tab).
    SetController {
        /// The robot's name.
        robot: String,
        /// The controller's spec.
        spec: ControllerSpec,
        /// The parameters it was built for (its supply included).
        params: RobotParams,
    },
    /// A scene loaded afresh (reset, another scene, the file changed): its JSON. The run starts
    /// again at tick 0.
    Load {
        /// The scene, as [`Scene::to_json`] writes it.
        scene: String,
    },
    /// The run went back to an instant of its history and on from there: the tick, and how many
    /// entries of the line (since its last load) had been applied at that instant.
    Branch {
        /// The tick gone back to.
        to_step: u64,
        /// Entries of the line applied by then.
        entries: usize,
    },
    /// The session paused (nothing changes in the run).
    Pause,
    /// The session went on after a pause.
    Resume,
}

impl SessionAction {
    /// Does this to `sim`. Loads and branches replace the run (the caller's, see
    /// [`replay::Replay`] and [`history::History`]); pauses change nothing.
    pub fn apply(&self, sim: &mut Sim) -> Result<(), SimError> {
        match self {
            SessionAction::Schedule { robot, action } => {
                sim.schedule(robot.as_deref(), action.clone())
            }
            SessionAction::Steer {
                robot,
                v_cmd,
                accel,
                horizon_s,
            } => sim.steer(robot, Vec3::from(*v_cmd), Vec3::from(*accel), *horizon_s),
            SessionAction::RestoreReference { robot } => sim.restore_reference(robot),
            SessionAction::SetZones { zones } => {
                sim.set_zones(zones.clone());
                Ok(())
            }
            SessionAction::SetController {
                robot,
                spec,
                params,
            } => sim.set_controller(robot, crate::scene::build_controller(spec, params)),
            SessionAction::Load { .. }
            | SessionAction::Branch { .. }
            | SessionAction::Pause
            | SessionAction::Resume => Ok(()),
        }
    }

    /// Whether this changes the run (pauses do not).
    pub fn acts(&self) -> bool {
        !matches!(self, SessionAction::Pause | SessionAction::Resume)
    }
}

/// An action and the tick it took effect at (plant steps since the run's start or last load).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Entry {
    /// The tick: applied when the run had done this many steps, before the next.
    pub step: u64,
    /// What was done.
    pub action: SessionAction,
}

/// What a recording starts with: the version that wrote it, the run's plant and length, and the
/// scene (its seed included).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Header {
    /// [`RECORDING_FORMAT`] of the writer.
    pub omnibot_recording: u32,
    /// The omnibot version that wrote it.
    pub version: String,
    /// `scene`, `analytic` or `rapier` (the window's `--plant`).
    pub plant: String,
    /// The session run's length (s).
    pub duration_s: f64,
    /// The scene it started with, as JSON.
    pub scene: serde_json::Value,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct End {
    end: EndCounts,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct EndCounts {
    entries: usize,
    /// The tick the session closed at.
    step: u64,
    crc32: String,
}

/// Why a recording could not be read or played.
#[derive(Debug, thiserror::Error)]
pub enum RecordingError {
    /// The file could not be read or written.
    #[error("{path}: {reason}")]
    File {
        /// The file.
        path: String,
        /// What went wrong.
        reason: String,
    },
    /// A line of it is not what a recording holds there (file:line:column).
    #[error("{path}:{line}:{column}: {reason}")]
    Line {
        /// The file.
        path: String,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// What is wrong there.
        reason: String,
    },
    /// The whole of it is not what was written.
    #[error("{path}: {reason}")]
    Corrupt {
        /// The file.
        path: String,
        /// Why.
        reason: String,
    },
}

/// A whole recording, read and checked.
#[derive(Debug, Clone)]
pub struct Recording {
    /// The header.
    pub header: Header,
    /// The scene of the header.
    pub scene: Scene,
    /// Which plant it ran on.
    pub plant: PlantChoice,
    /// The entries, in order, with their 1-based line in the file.
    pub entries: Vec<(usize, Entry)>,
    /// The tick the session closed at (of its last line).
    pub end_step: u64,
    /// The file it was read from.
    pub path: String,
}

/// The `--plant` word of a choice, and back.
pub fn plant_word(plant: PlantChoice) -> &'static str {
    match plant {
        PlantChoice::Scene => "scene",
        PlantChoice::Analytic => "analytic",
        PlantChoice::Rapier => "rapier",
    }
}

fn plant_of(word: &str) -> Option<PlantChoice> {
    match word {
        "scene" => Some(PlantChoice::Scene),
        "analytic" => Some(PlantChoice::Analytic),
        "rapier" => Some(PlantChoice::Rapier),
        _ => None,
    }
}

impl Recording {
    /// Reads and checks the recording in `path`: its header, every line, the end line's counts and
    /// checksum. A file that is not a recording, of another version, cut short or changed is
    /// refused with where and why.
    pub fn read(path: &Path) -> Result<Recording, RecordingError> {
        let shown = path.display().to_string();
        let file_error = |reason: String| RecordingError::File {
            path: shown.clone(),
            reason,
        };
        let size = std::fs::metadata(path)
            .map_err(|e| file_error(format!("cannot read the recording: {e}")))?
            .len();
        if size > MAX_RECORDING_BYTES {
            return Err(file_error(format!(
                "not a recording: {size} bytes, over the {MAX_RECORDING_BYTES} a recording may have"
            )));
        }
        let bytes = std::fs::read(path)
            .map_err(|e| file_error(format!("cannot read the recording: {e}")))?;
        if bytes.starts_with(b"omnibot snapshot\n") {
            return Err(file_error(format!(
                "this is a snapshot, not a recording: `omnibot run SCENE --restore {shown}` goes on from it"
            )));
        }
        let text = String::from_utf8(bytes)
            .map_err(|e| file_error(format!("not a recording: not UTF-8 text ({e})")))?;
        Self::parse(&text, &shown)
    }

    /// A recording from its text; `path` names it in errors.
    pub fn parse(text: &str, path: &str) -> Result<Recording, RecordingError> {
        let at = |line: usize, column: usize, reason: String| RecordingError::Line {
            path: path.to_string(),
            line,
            column,
            reason,
        };
        // serde_json says where itself; the line is ours and the column goes in front.
        let json_at = |line: usize, e: serde_json::Error, what: &str| {
            let text = e.to_string();
            let reason = text
                .rsplit_once(" at line ")
                .map_or(text.as_str(), |(r, _)| r);
            at(line, e.column().max(1), format!("{what}: {reason}"))
        };
        let mut lines = text.split_inclusive('\n');
        let Some(first) = lines.next() else {
            return Err(RecordingError::Corrupt {
                path: path.to_string(),
                reason: "not a recording: the file is empty".to_string(),
            });
        };
        let value: serde_json::Value = serde_json::from_str(first)
            .map_err(|e| json_at(1, e, "not a recording (its first line is not JSON)"))?;
        let format = value.get("omnibot_recording").and_then(|v| v.as_u64());
        let version = value.get("version").and_then(|v| v.as_str());
        match (format, version) {
            (Some(f), Some(v))
                if f == u64::from(RECORDING_FORMAT) && v == env!("CARGO_PKG_VERSION") => {}
            (Some(f), Some(v)) => {
                return Err(RecordingError::Corrupt {
                    path: path.to_string(),
                    reason: format!(
                        "the recording was written by omnibot {v} (recording format {f}); this is omnibot {} (format {RECORDING_FORMAT}), which plays only its own",
                        env!("CARGO_PKG_VERSION")
                    ),
                });
            }
            _ => {
                return Err(at(
                    1,
                    1,
                    "not a recording: its first line has no \"omnibot_recording\" format and \"version\"".to_string(),
                ));
            }
        }
        let header: Header =
            serde_json::from_value(value).map_err(|e| at(1, 1, format!("bad header: {e}")))?;
        let scene = Scene::from_json(&header.scene.to_string(), &format!("{path}:1: scene"))
            .map_err(|e| at(1, 1, e.to_string()))?;
        let plant = plant_of(&header.plant).ok_or_else(|| {
            at(
                1,
                1,
                format!(
                    "plant \"{}\" is none of scene, analytic, rapier",
                    header.plant
                ),
            )
        })?;
        if !(header.duration_s.is_finite() && header.duration_s > 0.0) {
            return Err(at(
                1,
                1,
                format!("duration_s must be > 0 s, got {}", header.duration_s),
            ));
        }
        let mut crc = crc32fast::Hasher::new();
        crc.update(first.as_bytes());
        let mut entries = Vec::new();
        let mut end = None;
        for (i, line) in lines.enumerate() {
            let n = i + 2;
            if end.is_some() {
                return Err(at(n, 1, "a line after the end line".to_string()));
            }
            if !line.ends_with('\n') {
                return Err(at(
                    n,
                    line.len() + 1,
                    "the line stops short (no line break): the recording is truncated".to_string(),
                ));
            }
            if line.starts_with("{\"end\"") {
                let e: End =
                    serde_json::from_str(line).map_err(|e| json_at(n, e, "bad end line"))?;
                end = Some((n, e.end));
                continue;
            }
            crc.update(line.as_bytes());
            let entry: Entry =
                serde_json::from_str(line).map_err(|e| json_at(n, e, "not an entry"))?;
            entries.push((n, entry));
        }
        let corrupt = |reason: String| RecordingError::Corrupt {
            path: path.to_string(),
            reason,
        };
        let Some((end_line, end)) = end else {
            return Err(corrupt(format!(
                "the recording has no end line after its {} entries: the session was cut off or the file truncated",
                entries.len()
            )));
        };
        let sum = format!("{:08x}", crc.finalize());
        if end.crc32 != sum || end.entries != entries.len() {
            return Err(corrupt(format!(
                "the recording is corrupt: its end line (line {end_line}) counts {} entries with CRC-32 {}, the file has {} with {sum}",
                end.entries,
                end.crc32,
                entries.len()
            )));
        }
        check_steps(&entries, end.step).map_err(|(line, reason)| at(line, 1, reason))?;
        Ok(Recording {
            header,
            scene,
            plant,
            entries,
            end_step: end.step,
            path: path.to_string(),
        })
    }
}

/// Ticks only grow between loads and branches, and a branch goes back to an instant of its line.
fn check_steps(entries: &[(usize, Entry)], end_step: u64) -> Result<(), (usize, String)> {
    let mut last = 0;
    let mut line_entries = 0usize;
    for (n, e) in entries {
        if e.step < last {
            return Err((
                *n,
                format!(
                    "entry at tick {} after tick {last}: ticks only grow between loads and branches",
                    e.step
                ),
            ));
        }
        last = e.step;
        match &e.action {
            SessionAction::Load { .. } => {
                last = 0;
                line_entries = 0;
            }
            SessionAction::Branch { to_step, entries } => {
                if *to_step > e.step || *entries > line_entries {
                    return Err((
                        *n,
                        format!(
                            "a branch to tick {to_step} after {entries} entries, from tick {} after {line_entries}: not an instant of the run so far",
                            e.step
                        ),
                    ));
                }
                last = *to_step;
                line_entries = *entries;
            }
            a if a.acts() => line_entries += 1,
            _ => {}
        }
    }
    if end_step < last {
        return Err((
            entries.last().map_or(1, |(n, _)| *n),
            format!("the session ends at tick {end_step}, before its last entry's {last}"),
        ));
    }
    Ok(())
}

/// Writes a session's recording as it goes: the header at once, each entry as it happens (to
/// `FILE.partial`), and the end line and the final name when the session closes.
pub struct Recorder {
    path: PathBuf,
    partial: PathBuf,
    out: std::io::BufWriter<std::fs::File>,
    crc: crc32fast::Hasher,
    entries: usize,
}

impl Recorder {
    /// Starts a recording of a session of `scene` on `plant`, `duration_s` long.
    pub fn create(
        path: &Path,
        scene: &Scene,
        plant: PlantChoice,
        duration_s: f64,
    ) -> Result<Recorder, RecordingError> {
        let path = &crate::files::write_target(path).map_err(|e| RecordingError::File {
            path: path.display().to_string(),
            reason: format!("cannot write the recording: {e}"),
        })?;
        let partial = crate::files::partial_path(path);
        let file = std::fs::File::create(&partial).map_err(|e| RecordingError::File {
            path: partial.display().to_string(),
            reason: format!("cannot write the recording: {e}"),
        })?;
        let mut r = Recorder {
            path: path.to_path_buf(),
            partial,
            out: std::io::BufWriter::new(file),
            crc: crc32fast::Hasher::new(),
            entries: 0,
        };
        let header = Header {
            omnibot_recording: RECORDING_FORMAT,
            version: env!("CARGO_PKG_VERSION").to_string(),
            plant: plant_word(plant).to_string(),
            duration_s,
            scene: serde_json::from_str(&scene.to_json()).unwrap_or_default(),
        };
        r.line(&header)?;
        Ok(r)
    }

    fn line(&mut self, value: &impl Serialize) -> Result<(), RecordingError> {
        let mut text = serde_json::to_string(value).map_err(|e| self.failed(e.to_string()))?;
        text.push('\n');
        self.crc.update(text.as_bytes());
        self.out
            .write_all(text.as_bytes())
            .map_err(|e| self.failed(e.to_string()))
    }

    fn failed(&self, e: String) -> RecordingError {
        RecordingError::File {
            path: self.partial.display().to_string(),
            reason: format!("cannot write the recording: {e}"),
        }
    }

    /// The file the recording gets when finished.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Writes one entry.
    pub fn push(&mut self, entry: &Entry) -> Result<(), RecordingError> {
        self.entries += 1;
        self.line(entry)
    }

    /// Flushes what is written so far to the file (a frame's entries).
    pub fn flush(&mut self) -> Result<(), RecordingError> {
        self.out.flush().map_err(|e| self.failed(e.to_string()))
    }

    /// Writes the end line (the session closed at tick `step`) and gives the file its name.
    pub fn finish(mut self, step: u64) -> Result<PathBuf, RecordingError> {
        let crc = format!("{:08x}", self.crc.clone().finalize());
        let end = End {
            end: EndCounts {
                entries: self.entries,
                step,
                crc32: crc,
            },
        };
        let mut text = serde_json::to_string(&end).map_err(|e| self.failed(e.to_string()))?;
        text.push('\n');
        self.out
            .write_all(text.as_bytes())
            .and_then(|_| self.out.flush())
            .map_err(|e| self.failed(e.to_string()))?;
        std::fs::rename(&self.partial, &self.path).map_err(|e| RecordingError::File {
            path: self.path.display().to_string(),
            reason: format!("cannot rename the finished recording into place: {e}"),
        })?;
        Ok(self.path)
    }
}
