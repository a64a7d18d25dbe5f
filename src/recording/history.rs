//! A session's recent past as runs to go on from: the entries of its line (everything done to the
//! run since its last load, in order) and snapshots of the run at an interval over the last
//! minutes, each with the count of entries applied by then. Going back to an instant (a tick and
//! an entry count) restores the last snapshot before it and runs on to it, applying the line's
//! entries at their ticks: the run as it was then, bit for bit. The window and replays do the
//! same, so a recorded branch plays back as it happened.

use super::Entry;
use crate::sim::{Sim, SimError, SimSnapshot, SnapshotError, TrailMark};
use std::collections::VecDeque;

/// Why the run could not go back.
#[derive(Debug, thiserror::Error)]
pub enum BranchError {
    /// The instant is older than the snapshots kept, or not of this line.
    #[error(
        "tick {step} (after {entries} entries) is not an instant the history keeps (it keeps ticks {oldest} to {newest})"
    )]
    NotKept {
        /// The tick asked.
        step: u64,
        /// The entries asked.
        entries: usize,
        /// The oldest tick kept.
        oldest: u64,
        /// The newest tick of the line.
        newest: u64,
    },
    /// A snapshot could not be taken or restored.
    #[error(transparent)]
    Snapshot(#[from] SnapshotError),
    /// Running on to the instant failed.
    #[error(transparent)]
    Sim(#[from] SimError),
}

struct Kept {
    step: u64,
    entries: usize,
    snapshot: SimSnapshot,
    trails: Vec<TrailMark>,
}

/// The line's entries and snapshots of its run.
pub struct History {
    line: Vec<Entry>,
    kept: VecDeque<Kept>,
    every_steps: u64,
    span_steps: u64,
}

impl History {
    /// The history of a run starting now (at its start or a load), keeping a snapshot every
    /// `every_s` of simulated time over the last `span_s`.
    pub fn new(sim: &Sim, every_s: f64, span_s: f64) -> Result<History, SnapshotError> {
        let dt_s = sim.dt_s();
        let mut h = History {
            line: Vec::new(),
            kept: VecDeque::new(),
            every_steps: ((every_s / dt_s).round() as u64).max(1),
            span_steps: ((span_s / dt_s).round() as u64).max(1),
        };
        h.keep(sim)?;
        Ok(h)
    }

    /// The entries of the line applied so far.
    pub fn entries(&self) -> usize {
        self.line.len()
    }

    /// The line's entries, in order.
    pub fn line(&self) -> &[Entry] {
        &self.line
    }

    /// Notes an entry applied to the run (pauses are not the run's).
    pub fn push(&mut self, entry: Entry) {
        if entry.action.acts() {
            self.line.push(entry);
        }
    }

    /// Before a tick: keeps a snapshot when one is due (every `every_s`), forgetting those older
    /// than the span.
    pub fn keep_if_due(&mut self, sim: &Sim) -> Result<(), SnapshotError> {
        let step = sim.progress().0;
        if !step.is_multiple_of(self.every_steps)
            || self
                .kept
                .back()
                .is_some_and(|k| k.step == step && k.entries == self.line.len())
        {
            return Ok(());
        }
        self.keep(sim)
    }

    fn keep(&mut self, sim: &Sim) -> Result<(), SnapshotError> {
        let (snapshot, trails) = sim.snapshot_sharing_trails()?;
        let step = sim.progress().0;
        self.kept.push_back(Kept {
            step,
            entries: self.line.len(),
            snapshot,
            trails,
        });
        // One beyond the span, so that its oldest instant can still be reached.
        while self.kept.len() > 2 && self.kept[1].step + self.span_steps <= step {
            self.kept.pop_front();
        }
        Ok(())
    }

    /// How many snapshots are kept, and the oldest tick they reach back to.
    pub fn kept(&self) -> (usize, u64) {
        (self.kept.len(), self.kept.front().map_or(0, |k| k.step))
    }

    /// The bytes the kept snapshots take.
    pub fn kept_bytes(&self) -> usize {
        self.kept.iter().map(|k| k.snapshot.len()).sum()
    }

    /// The run as it was at tick `step` once `entries` of the line had been applied, from `live`
    /// (the run now, whose trails it takes); the line and the snapshots after that instant are
    /// forgotten, and the line goes on from there.
    pub fn branch(&mut self, live: &Sim, step: u64, entries: usize) -> Result<Sim, BranchError> {
        let not_kept = || BranchError::NotKept {
            step,
            entries,
            oldest: self.kept.front().map_or(0, |k| k.step),
            newest: live.progress().0,
        };
        if entries > self.line.len() || step > live.progress().0 {
            return Err(not_kept());
        }
        let Some(k) = self
            .kept
            .iter()
            .rposition(|k| k.step <= step && k.entries <= entries)
        else {
            return Err(not_kept());
        };
        let kept = &self.kept[k];
        let mut sim = Sim::from_snapshot(&kept.snapshot)?;
        sim.adopt_trails(live, &kept.trails);
        for e in &self.line[kept.entries..entries] {
            run_to(&mut sim, e.step)?;
            e.action.apply(&mut sim)?;
        }
        run_to(&mut sim, step)?;
        self.line.truncate(entries);
        self.kept.retain(|k| k.step <= step && k.entries <= entries);
        Ok(sim)
    }
}

/// Advances `sim` (no telemetry) until it has done `step` steps.
fn run_to(sim: &mut Sim, step: u64) -> Result<(), SimError> {
    let now = sim.progress().0;
    if step > now {
        sim.advance_by(step - now, &mut |_| {})?;
    }
    Ok(())
}
