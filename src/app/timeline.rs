//! The session's recent past as plain data, to pause and look back at: a light snapshot (poses,
//! estimates, payloads; no trails) every 0.1 s of simulated time over the last 60 s. A look at the
//! past rebuilds the trails from the kept poses and takes the reference paths of the present.
//! Each instant carries where the run was (its tick and the entries of its line applied), so
//! that the run can go on from it (`recorded`).

use crate::snapshot::Snapshot;
use std::collections::VecDeque;

/// Simulated seconds between kept instants.
pub const EVERY_S: f64 = 0.1;
/// Simulated seconds kept.
pub const SPAN_S: f64 = 60.0;

#[derive(Debug, Default)]
pub struct Timeline {
    frames: VecDeque<Snapshot>,
    /// (tick, entries of the line applied) of each frame.
    at: VecDeque<(u64, usize)>,
    /// How many kept instants back the view is (0: the present).
    back: usize,
}

impl Timeline {
    /// Keeps `snap` (a light snapshot), dropping what is older than SPAN_S.
    pub fn record(&mut self, snap: Snapshot, at: (u64, usize)) {
        self.frames.push_back(snap);
        self.at.push_back(at);
        while self.frames.len() > (SPAN_S / EVERY_S) as usize + 1 {
            self.frames.pop_front();
            self.at.pop_front();
        }
    }

    /// Forgets the past (a reset or another scene).
    pub fn clear(&mut self) {
        self.frames.clear();
        self.at.clear();
        self.back = 0;
    }

    /// Forgets the instants after tick `step` (the run went back there).
    pub fn keep_up_to(&mut self, step: u64) {
        while self.at.back().is_some_and(|&(s, _)| s > step) {
            self.at.pop_back();
            self.frames.pop_back();
        }
        self.back = self.back.min(self.frames.len().saturating_sub(1));
    }

    /// Where the run was at the instant looked at (tick, entries of its line); None when the
    /// view is the present.
    pub fn viewed_at(&self) -> Option<(u64, usize)> {
        if self.back == 0 || self.frames.is_empty() {
            return None;
        }
        self.at.get(self.at.len() - 1 - self.back).copied()
    }

    /// Looks `n` instants further back (at most to the oldest kept).
    pub fn back(&mut self, n: usize) {
        self.back = (self.back + n).min(self.frames.len().saturating_sub(1));
    }

    /// Looks `n` instants further forward (at most to the present).
    pub fn forward(&mut self, n: usize) {
        self.back = self.back.saturating_sub(n);
    }

    /// Back to the present.
    pub fn live(&mut self) {
        self.back = 0;
    }

    /// Looks at `seconds` before the newest kept instant.
    pub fn look_back_s(&mut self, seconds: f64) {
        self.back = 0;
        self.back(((seconds / EVERY_S).round().max(0.0)) as usize);
    }

    pub fn is_live(&self) -> bool {
        self.back == 0
    }

    /// Seconds of the past kept.
    pub fn span_s(&self) -> f64 {
        self.frames.len().saturating_sub(1) as f64 * EVERY_S
    }

    /// How far back the view is (s).
    pub fn back_s(&self) -> f64 {
        self.back as f64 * EVERY_S
    }

    /// The instant looked at, drawn with trails up to it and `now`'s reference paths; None when
    /// the view is the present.
    pub fn viewed(&self, now: &Snapshot) -> Option<Snapshot> {
        if self.back == 0 || self.frames.is_empty() {
            return None;
        }
        let i = self.frames.len() - 1 - self.back;
        let mut snap = self.frames[i].clone();
        for (k, r) in snap.robots.iter_mut().enumerate() {
            r.trail = self
                .frames
                .iter()
                .take(i + 1)
                .filter_map(|f| f.robots.get(k).map(|p| [p.pose[0], p.pose[1]]))
                .collect();
            if let Some(live) = now.robots.get(k) {
                r.reference_path = live.reference_path.clone();
            }
        }
        Some(snap)
    }
}
