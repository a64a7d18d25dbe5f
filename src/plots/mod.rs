//! Plots of a run, as the paper draws its results (Figs. 3–6): the xy path against the reference,
//! position and heading error against time, the three wheel voltages with the supply limit (past
//! four robots, each robot's largest |U|), and the estimates m̂, Ĵ, k̂ with the true m and J.
//! Drawn with plotters into a PNG; no GPU needed.
//!
//! Fed with telemetry rows (and the scene's events, zones and obstacles); knows nothing of plants
//! or controllers beyond what a row says. `run` draws a run, `charts` the reports' and sweeps'
//! single charts, `frame` what they share (fonts, axes, ticks, legends, PNG output).

mod charts;
mod frame;
mod run;

pub use charts::{ChartLine, SweepPoint, line_chart, sweep_chart};
pub use run::RunPlots;

use std::path::PathBuf;

/// Why the plots could not be made.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// The plotting library failed to draw.
    #[error("drawing the plots: {0}")]
    Draw(String),
    /// A picture could not be written.
    #[error("{path}: cannot write: {reason}")]
    Write {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        reason: String,
    },
}
