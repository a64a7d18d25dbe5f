//! Applying entries to a session's run, the one way the window does it live and a replay does it
//! from a file; and playing a whole recording back headless.

use super::history::{BranchError, History};
use super::{Entry, Recording, RecordingError, SessionAction};
use crate::scene::Scene;
use crate::sim::{PlantChoice, Row, Sim, SimError};

/// Simulated seconds between a session's history snapshots.
pub const HISTORY_EVERY_S: f64 = 1.0;
/// Simulated seconds of history a session keeps snapshots of (its timeline's minute and more).
pub const HISTORY_SPAN_S: f64 = 120.0;

/// What applying an entry did.
#[derive(Debug)]
pub enum Applied {
    /// It changed the run (or, a pause, nothing).
    Acted,
    /// A scene was loaded: the run starts again on it.
    Loaded(Box<Scene>),
    /// The run went back to an earlier instant.
    Branched,
}

/// Why an entry could not be applied.
#[derive(Debug, thiserror::Error)]
pub enum ApplyError {
    /// The run refused it or failed.
    #[error(transparent)]
    Sim(#[from] SimError),
    /// The scene of a load is not one.
    #[error(transparent)]
    Scene(#[from] crate::scene::SceneError),
    /// The history could not go back.
    #[error(transparent)]
    Branch(#[from] BranchError),
}

/// Applies `action` to the session's run now (the entry is stamped with the run's tick, and
/// noted in its history); the entry is returned for the recording. A refused action changes
/// nothing and notes nothing.
pub fn apply(
    sim: &mut Sim,
    history: &mut History,
    action: SessionAction,
    plant: PlantChoice,
    duration_s: f64,
) -> Result<(Entry, Applied), ApplyError> {
    let entry = Entry {
        step: sim.progress().0,
        action,
    };
    let applied = apply_entry(sim, history, &entry, plant, duration_s)?;
    Ok((entry, applied))
}

/// Applies `entry` (due now) to the session's run, as [`apply`] does.
pub fn apply_entry(
    sim: &mut Sim,
    history: &mut History,
    entry: &Entry,
    plant: PlantChoice,
    duration_s: f64,
) -> Result<Applied, ApplyError> {
    match &entry.action {
        SessionAction::Load { scene } => {
            let scene = Scene::from_json(scene, "the loaded scene")?;
            *sim = Sim::new_unbounded(&scene, plant, Some(duration_s))?;
            *history =
                History::new(sim, HISTORY_EVERY_S, HISTORY_SPAN_S).map_err(BranchError::from)?;
            Ok(Applied::Loaded(Box::new(scene)))
        }
        SessionAction::Branch { to_step, entries } => {
            *sim = history.branch(sim, *to_step, *entries)?;
            Ok(Applied::Branched)
        }
        action => {
            action.apply(sim)?;
            history.push(entry.clone());
            Ok(Applied::Acted)
        }
    }
}

/// One tick of a session's run: its history keeps a snapshot when one is due, then the run
/// advances a step, handing its rows to `record`.
pub fn tick(
    sim: &mut Sim,
    history: &mut History,
    record: &mut dyn FnMut(&Row),
) -> Result<(), ApplyError> {
    history.keep_if_due(sim).map_err(BranchError::from)?;
    sim.advance(record)?;
    Ok(())
}

impl Recording {
    /// Applies the entries due at the run's tick, from entry `*next` on (advancing it), as the
    /// session applied them: headless replays and the window's playback alike. Returns each entry
    /// applied with what it did.
    pub fn apply_due(
        &self,
        next: &mut usize,
        sim: &mut Sim,
        history: &mut History,
    ) -> Result<Vec<(Entry, Applied)>, RecordingError> {
        let mut done = Vec::new();
        while let Some((line, entry)) = self.entries.get(*next) {
            if entry.step != sim.progress().0 {
                break;
            }
            let applied = apply_entry(sim, history, entry, self.plant, self.header.duration_s)
                .map_err(|e| RecordingError::Line {
                    path: self.path.clone(),
                    line: *line,
                    column: 1,
                    reason: format!("cannot replay this entry: {e}"),
                })?;
            done.push((entry.clone(), applied));
            *next += 1;
        }
        Ok(done)
    }

    /// Whether the session ended here: every entry from `next` on applied, and the run at the
    /// tick the session closed at.
    pub fn ends_at(&self, next: usize, sim: &Sim) -> bool {
        next >= self.entries.len() && sim.progress().0 >= self.end_step
    }
}

/// A recording played back headless: the session's run, tick by tick, with its entries applied
/// where they were.
pub struct Replay {
    recording: Recording,
    sim: Sim,
    history: History,
    next: usize,
}

impl Replay {
    /// The run of `recording` at its start.
    pub fn new(recording: Recording) -> Result<Replay, RecordingError> {
        let sim = Sim::new_unbounded(
            &recording.scene,
            recording.plant,
            Some(recording.header.duration_s),
        )
        .map_err(|e| RecordingError::Line {
            path: recording.path.clone(),
            line: 1,
            column: 1,
            reason: e.to_string(),
        })?;
        let history = History::new(&sim, HISTORY_EVERY_S, HISTORY_SPAN_S).map_err(|e| {
            RecordingError::Corrupt {
                path: recording.path.clone(),
                reason: e.to_string(),
            }
        })?;
        Ok(Replay {
            recording,
            sim,
            history,
            next: 0,
        })
    }

    /// The run now.
    pub fn sim(&self) -> &Sim {
        &self.sim
    }

    /// The recording played.
    pub fn recording(&self) -> &Recording {
        &self.recording
    }

    /// Whether every entry is applied and the run is at the tick the session closed at.
    pub fn is_done(&self) -> bool {
        self.recording.ends_at(self.next, &self.sim)
            || (self.next >= self.recording.entries.len() && self.sim.is_done())
    }

    /// Applies the entries due now, then, unless the session ended here, one tick. Returns what
    /// the entries did.
    pub fn tick(&mut self, record: &mut dyn FnMut(&Row)) -> Result<Vec<Applied>, RecordingError> {
        let done = self
            .recording
            .apply_due(&mut self.next, &mut self.sim, &mut self.history)?;
        if !self.recording.ends_at(self.next, &self.sim) && !self.sim.is_done() {
            let at = self.recording.entries.get(self.next).map_or(
                self.recording.entries.last().map_or(1, |(n, _)| *n),
                |(n, _)| *n,
            );
            tick(&mut self.sim, &mut self.history, record).map_err(|e| RecordingError::Line {
                path: self.recording.path.clone(),
                line: at,
                column: 1,
                reason: format!("the run failed before this entry: {e}"),
            })?;
        }
        Ok(done.into_iter().map(|(_, applied)| applied).collect())
    }

    /// Plays the whole recording, handing every row to `record`.
    pub fn run(&mut self, record: &mut dyn FnMut(&Row)) -> Result<(), RecordingError> {
        while !self.is_done() {
            let before = (self.next, self.sim.progress().0);
            self.tick(record)?;
            if (self.next, self.sim.progress().0) == before {
                // The run ended (its whole length) before the entries did.
                let (line, _) = &self.recording.entries[self.next];
                return Err(RecordingError::Line {
                    path: self.recording.path.clone(),
                    line: *line,
                    column: 1,
                    reason: format!(
                        "the run ends at tick {} before this entry's",
                        self.sim.progress().0
                    ),
                });
            }
        }
        Ok(())
    }
}
