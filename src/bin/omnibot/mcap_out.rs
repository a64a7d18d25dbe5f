//! `--mcap FILE` of `run` and `replay`: the run's MCAP log, fed at every telemetry tick with the
//! scene as it was at that instant and the rows recorded then.

use crate::Failure;
use omnibot::sim::{Row, Sim};
use std::path::Path;

#[cfg(feature = "mcap")]
pub struct McapOut {
    log: omnibot::mcap_log::McapLog,
    /// Rows handed over since the last [`McapOut::after`].
    pub rows: Vec<Row>,
    /// When the reference paths were last sampled (run time, s).
    paths_at_s: Option<f64>,
}

/// How often the reference paths are sampled for the log (s): a changed reference (a new goal)
/// shows within this, and the 400-point samples are not drawn at every telemetry tick.
#[cfg(feature = "mcap")]
const PATHS_EVERY_S: f64 = 0.1;

#[cfg(feature = "mcap")]
impl McapOut {
    pub fn create(path: &Path, sim: &Sim) -> Result<Self, Failure> {
        let log = omnibot::mcap_log::McapLog::create(
            path,
            sim.scene_name(),
            sim.plant_name(),
            sim.scene_json(),
        )
        .map_err(crate::failed)?;
        Ok(Self {
            log,
            rows: Vec::new(),
            paths_at_s: None,
        })
    }

    /// The ticks to run next (at most `steps`): up to the next recording tick, then that tick
    /// alone, so that the scene is looked at right after it.
    pub fn before(&mut self, sim: &Sim, steps: u64) -> u64 {
        match sim.steps_until_record() {
            0 => 1,
            n => steps.min(n),
        }
    }

    /// Logs the rows the ticks just run recorded, each instant with the scene as they leave it.
    pub fn after(&mut self, sim: &Sim) {
        if self.rows.is_empty() {
            return;
        }
        let rows = std::mem::take(&mut self.rows);
        let t = sim.time_s();
        let sample = self
            .paths_at_s
            .is_none_or(|at| t < at || t - at >= PATHS_EVERY_S - 1e-9 || sim.is_done());
        let view = if sample {
            self.paths_at_s = Some(t);
            sim.view_without_trails()
        } else {
            sim.view_light()
        };
        for group in rows.chunk_by(|a, b| a.t_s == b.t_s) {
            self.log.record(group[0].t_s, &view, group);
        }
    }

    /// The run began again on another scene (a replayed session's load).
    pub fn loaded(&mut self, sim: &Sim) -> Result<(), Failure> {
        self.log
            .scene_loaded(sim.scene_name(), sim.plant_name(), sim.scene_json())
            .map_err(crate::failed)
    }

    /// Finishes the file: "wrote FILE (…)".
    pub fn finish(self) -> Result<String, Failure> {
        let path = self.log.path().to_path_buf();
        let stats = self.log.finish().map_err(crate::failed)?;
        Ok(format!(
            "{} ({} messages over {:.1} s, {:.1} kB)",
            path.display(),
            stats.messages,
            stats.span_s,
            stats.bytes as f64 / 1e3
        ))
    }
}

/// Without the `mcap` feature, `--mcap` is refused with the reason.
#[cfg(not(feature = "mcap"))]
pub struct McapOut {
    pub rows: Vec<Row>,
}

#[cfg(not(feature = "mcap"))]
impl McapOut {
    pub fn create(path: &Path, _sim: &Sim) -> Result<Self, Failure> {
        Err(crate::bad_input(anyhow::anyhow!(
            "--mcap {}: this omnibot was built without the `mcap` feature",
            path.display()
        )))
    }
    pub fn before(&mut self, _sim: &Sim, steps: u64) -> u64 {
        steps
    }
    pub fn after(&mut self, _sim: &Sim) {}
    pub fn loaded(&mut self, _sim: &Sim) -> Result<(), Failure> {
        Ok(())
    }
    pub fn finish(self) -> Result<String, Failure> {
        Ok(String::new())
    }
}
