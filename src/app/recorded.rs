//! What the session keeps of itself: every change to the run goes through [`Session::act_on`] as a
//! [`SessionAction`] — applied as a replay applies it, noted in the history (to go back to) and
//! written to the recording if one is on (`--record`, F9, the panel); telemetry to
//! `--telemetry`; a recording played back in the window (`replay --window`); and going on from
//! an instant of the timeline (B, the panel). Acts on the run through `crate::recording` only.

use super::*;
use crate::recording::history::History;
use crate::recording::replay::{self, Applied, ApplyError, HISTORY_EVERY_S, HISTORY_SPAN_S};
use crate::recording::{Entry, Recorder, Recording, SessionAction};
use crate::telemetry::CsvWriter;
use std::io::BufWriter;

/// Telemetry of the session, written beside its final name until the window closes.
// A page writes no files: its session never has one to finish.
#[cfg_attr(target_arch = "wasm32", allow(dead_code))]
pub(super) struct TelemetryFile {
    path: PathBuf,
    out: CsvWriter<BufWriter<std::fs::File>>,
    error: Option<std::io::Error>,
}

/// A recording played in the window: its entries are applied at their ticks until the user
/// takes over (B).
pub(super) struct Playback {
    recording: Recording,
    next: usize,
}

/// The session's recording, telemetry and playback.
pub(super) struct Records {
    pub(super) recorder: Option<Recorder>,
    /// The scene the session started with, and every entry since (branches, loads and pauses
    /// included): what a recording started mid-session (F9) writes first, so that it replays the
    /// whole session, as `--telemetry` has it.
    first_scene: Scene,
    log: Vec<Entry>,
    pub(super) telemetry: Option<TelemetryFile>,
    pub(super) playback: Option<Playback>,
    /// Recordings started from the window (F9, the panel), to name the next.
    started: usize,
    /// How long the last branch took (ms): restoring and running on to the instant.
    pub(super) last_branch_ms: Option<f64>,
}

/// The session run's length: a recording's, or the window's day.
pub(super) fn session_length_s(opts: &DriveOptions) -> f64 {
    opts.playback
        .as_ref()
        .map_or(SESSION_S, |r| r.header.duration_s)
}

fn write_error(path: &std::path::Path, e: impl std::fmt::Display) -> AppError {
    AppError::Write {
        path: path.to_path_buf(),
        reason: e.to_string(),
    }
}

impl Records {
    /// Opens `--record` and `--telemetry` for a session of `scene` whose run is `sim`.
    pub(super) fn open(opts: &DriveOptions, scene: &Scene, sim: &Sim) -> Result<Self, AppError> {
        let recorder = match &opts.record {
            Some(path) => Some(Recorder::create(
                path,
                scene,
                opts.plant,
                session_length_s(opts),
            )?),
            None => None,
        };
        let telemetry = match &opts.telemetry {
            Some(path) => {
                let partial = crate::files::partial_path(path);
                let file = std::fs::File::create(&partial).map_err(|e| write_error(&partial, e))?;
                let names = sim.robot_names().into_iter().map(String::from).collect();
                let out = CsvWriter::new(BufWriter::new(file), names)
                    .map_err(|e| write_error(&partial, e))?;
                Some(TelemetryFile {
                    path: path.clone(),
                    out,
                    error: None,
                })
            }
            None => None,
        };
        Ok(Records {
            // `--record`'s file is the first recording's.
            started: usize::from(recorder.is_some()),
            recorder,
            first_scene: scene.clone(),
            log: Vec::new(),
            telemetry,
            playback: opts
                .playback
                .clone()
                .map(|recording| Playback { recording, next: 0 }),
            last_branch_ms: None,
        })
    }
}

impl Session {
    /// Does `action` to the run as the user's: refused while a recording plays (until B takes
    /// over), otherwise applied, noted and recorded.
    /// None when it was refused (said in the panel): nothing happened.
    pub(super) fn act_on(&mut self, action: SessionAction) -> Result<Option<Applied>, AppError> {
        let refused = |s: &mut Self, why: String| {
            eprintln!("drive: refused: {why}");
            s.notice = Some((format!("refused: {why}"), Instant::now()));
            Ok(None)
        };
        if self.records.playback.is_some() && action.acts() {
            return refused(
                self,
                "a recording is playing: look back and press B to take over from there".to_string(),
            );
        }
        match self.act_on_run(action) {
            Err(AppError::Sim(e @ SimError::Refused { .. })) => refused(self, e.to_string()),
            other => other.map(Some),
        }
    }

    fn act_on_run(&mut self, action: SessionAction) -> Result<Applied, AppError> {
        let duration_s = session_length_s(&self.opts);
        let (entry, applied) = replay::apply(
            &mut self.sim,
            &mut self.history,
            action,
            self.opts.plant,
            duration_s,
        )
        .map_err(apply_error)?;
        self.write_entry(&entry)?;
        if let Applied::Loaded(_) = &applied
            && let Some(t) = &mut self.records.telemetry
        {
            t.out.set_names(
                self.sim
                    .robot_names()
                    .into_iter()
                    .map(String::from)
                    .collect(),
            );
        }
        Ok(applied)
    }

    fn write_entry(&mut self, entry: &Entry) -> Result<(), AppError> {
        self.records.log.push(entry.clone());
        if let Some(r) = &mut self.records.recorder {
            r.push(entry)?;
        }
        Ok(())
    }

    /// Pauses (noted in the recording).
    pub(super) fn pause(&mut self) {
        if !self.clock.paused {
            self.clock.paused = true;
            self.note_pause(true);
        }
    }

    /// Notes a pause or a resumption in the recording (the run does not change).
    pub(super) fn note_pause(&mut self, paused: bool) {
        let entry = Entry {
            step: self.sim.progress().0,
            action: if paused {
                SessionAction::Pause
            } else {
                SessionAction::Resume
            },
        };
        if let Err(e) = self.write_entry(&entry) {
            self.notice = Some((e.to_string(), Instant::now()));
        }
    }

    /// One tick of the run: a playing recording's entries due now first, then the history's
    /// snapshot when due, the step, its rows to the panel and the telemetry file.
    pub(super) fn tick(&mut self) -> Result<(), AppError> {
        let selected = self.selected();
        let panel = &mut self.panel;
        let telemetry = &mut self.records.telemetry;
        replay::tick(&mut self.sim, &mut self.history, &mut |row| {
            panel.record(row, selected);
            if let Some(t) = telemetry.as_mut()
                && t.error.is_none()
                && let Err(e) = t.out.write(row)
            {
                t.error = Some(e);
            }
        })
        .map_err(apply_error)?;
        Ok(())
    }

    /// Applies a playing recording's entries due at this tick; true when the recording has
    /// ended here (the run then stays where the session closed).
    pub(super) fn play_due(&mut self) -> Result<bool, AppError> {
        let Some(p) = &mut self.records.playback else {
            return Ok(false);
        };
        let done = p
            .recording
            .apply_due(&mut p.next, &mut self.sim, &mut self.history)?;
        let ended = p.recording.ends_at(p.next, &self.sim);
        let mut loaded = None;
        let mut branched = false;
        for (entry, applied) in done {
            match applied {
                Applied::Loaded(scene) => loaded = Some(*scene),
                Applied::Branched => branched = true,
                Applied::Acted => {}
            }
            // Part of this session too: a recording started after taking over holds them.
            self.records.log.push(entry);
        }
        if let Some(scene) = loaded {
            self.after_load(scene);
        }
        if branched {
            self.after_branch();
        }
        Ok(ended)
    }

    /// B: goes on from the instant the timeline shows, the user in control (a playing recording
    /// stops there). Nothing happens when the timeline shows now.
    pub(super) fn branch(&mut self) -> Result<(), AppError> {
        let Some((step, entries)) = self.timeline.viewed_at() else {
            self.notice = Some((
                "look back first (, or the timeline), then B goes on from there".to_string(),
                Instant::now(),
            ));
            return Ok(());
        };
        self.records.playback = None;
        let start = Instant::now();
        self.act_on_run(SessionAction::Branch {
            to_step: step,
            entries,
        })?;
        let ms = start.elapsed().as_secs_f64() * 1e3;
        self.records.last_branch_ms = Some(ms);
        eprintln!(
            "drive: went on from t = {:.2} s ({ms:.1} ms to restore and run on to it)",
            self.sim.time_s()
        );
        self.after_branch();
        if self.clock.paused {
            self.clock.paused = false;
            self.note_pause(false);
        }
        Ok(())
    }

    /// The window's own state after the run went back: the timeline up to the instant, the
    /// controllers as they were then, nothing held or dragged.
    fn after_branch(&mut self) {
        self.timeline.keep_up_to(self.sim.progress().0);
        self.timeline.live();
        self.controls = controls_of(&self.scene, &self.sim);
        for e in self.history.line() {
            if let SessionAction::SetController {
                robot,
                spec,
                params,
            } = &e.action
                && let Some(i) = self.sim.robot_index(robot)
                && let Some(c) = self.controls.get_mut(i)
            {
                if let (ControllerSpec::Adaptive(a), ControllerSpec::Fixed(_)) = (&c.spec, spec) {
                    c.last_adaptive = Some(a.clone());
                }
                c.spec = spec.clone();
                c.voltage_limit_v = params.voltage_limit_v;
            }
        }
        let zones = self.sim.zones();
        if self.ice_removed.iter().all(|z| zones.contains(z)) {
            self.ice_removed.clear();
        }
        self.input.waypoints.clear();
        self.input.spring = None;
        self.input.keys.clear();
        // Driven by hand at that instant: the keys are up now, so its reference brakes.
        let robot = self.robot.clone();
        self.hand_driven = self
            .history
            .line()
            .iter()
            .rev()
            .find_map(|e| match &e.action {
                SessionAction::Steer { robot: r, .. } if *r == robot => Some(true),
                SessionAction::RestoreReference { robot: r } if *r == robot => Some(false),
                SessionAction::Schedule {
                    robot: Some(r),
                    action: ActionSpec::NewGoal { .. } | ActionSpec::NewPath { .. },
                } if *r == robot => Some(false),
                _ => None,
            })
            .unwrap_or(false);
        self.last_goal = None;
        self.clock.accumulator_s = 0.0;
        self.panel.keep_up_to(self.sim.time_s());
        self.sync_panel();
    }

    /// F9 and the panel: starts a recording of the session (into `--record`'s file, or a new
    /// file beside the screenshots), the run so far included, or finishes the one going on.
    pub(super) fn toggle_recording(&mut self) -> Result<(), AppError> {
        // A web page writes no files: F9 and the panel are told so, here for both.
        if cfg!(target_arch = "wasm32") {
            self.refuse_recording();
            return Ok(());
        }
        if let Some(r) = self.records.recorder.take() {
            let path = r.finish(self.sim.progress().0)?;
            eprintln!("drive: recorded {}", path.display());
            self.notice = Some((format!("recorded {}", path.display()), Instant::now()));
            return Ok(());
        }
        let path = match &self.opts.record {
            Some(p) if self.records.started == 0 => p.clone(),
            _ => {
                self.records.started += 1;
                self.opts
                    .screenshot_dir
                    .join(format!("omnibot-session-{}.jsonl", self.records.started))
            }
        };
        self.records.started = self.records.started.max(1);
        let start = |records: &Records| -> Result<Recorder, AppError> {
            if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
                std::fs::create_dir_all(dir).map_err(|e| write_error(dir, e))?;
            }
            let mut r = Recorder::create(
                &path,
                &records.first_scene,
                self.opts.plant,
                session_length_s(&self.opts),
            )?;
            // The session so far, from its start.
            for e in &records.log {
                r.push(e)?;
            }
            r.flush()?;
            Ok(r)
        };
        match start(&self.records) {
            Ok(r) => {
                self.records.recorder = Some(r);
                eprintln!("drive: recording to {}", path.display());
            }
            // The session goes on unrecorded; the panel says why.
            Err(e) => {
                eprintln!("drive: cannot record: {e}");
                self.notice = Some((format!("cannot record: {e}"), Instant::now()));
            }
        }
        Ok(())
    }

    /// Finishes the recording and the telemetry file when the window closes.
    #[cfg_attr(target_arch = "wasm32", allow(dead_code))]
    pub(super) fn close_records(&mut self) -> Result<(), AppError> {
        if let Some(r) = self.records.recorder.take() {
            let path = r.finish(self.sim.progress().0)?;
            eprintln!("drive: recorded {}", path.display());
        }
        if let Some(t) = self.records.telemetry.take() {
            let partial = crate::files::partial_path(&t.path);
            if let Some(e) = t.error {
                return Err(write_error(&partial, e));
            }
            t.out.finish().map_err(|e| write_error(&partial, e))?;
            std::fs::rename(&partial, &t.path).map_err(|e| write_error(&t.path, e))?;
        }
        Ok(())
    }

    /// Writes what the recording holds so far to its `.partial` file (once a frame).
    pub(super) fn flush_recording(&mut self) -> Result<(), AppError> {
        if let Some(r) = &mut self.records.recorder {
            r.flush()?;
        }
        Ok(())
    }

    /// Whether a recording is being written, and where.
    pub(super) fn recording_to(&self) -> Option<String> {
        self.records
            .recorder
            .as_ref()
            .map(|r| r.path().display().to_string())
    }

    /// Whether a recording plays.
    pub(super) fn playing(&self) -> bool {
        self.records.playback.is_some()
    }
}

/// A refusal stays a refusal (the panel says it); the rest as they are.
fn apply_error(e: ApplyError) -> AppError {
    match e {
        ApplyError::Sim(e) => AppError::Sim(e),
        ApplyError::Scene(e) => AppError::Scene(e),
        ApplyError::Branch(e) => AppError::Branch(e.to_string()),
    }
}

/// The history of a run just started.
pub(super) fn history_of(sim: &Sim) -> Result<History, AppError> {
    History::new(sim, HISTORY_EVERY_S, HISTORY_SPAN_S).map_err(|e| AppError::Branch(e.to_string()))
}
