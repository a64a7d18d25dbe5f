//! The window's time against the simulation's: paused or not, the speed asked, the simulated time
//! owed to the next frames, and the frame times and (wall, simulated) pairs its readouts come from.
//! Plain state the session advances; it steps nothing itself.

use web_time::Instant;

#[derive(Debug)]
pub(super) struct FrameClock {
    pub(super) paused: bool,
    /// Index into `SPEEDS`.
    pub(super) speed_index: usize,
    /// Simulated time owed, not yet stepped (s).
    pub(super) accumulator_s: f64,
    pub(super) last_frame: Option<Instant>,
    /// (wall time, simulated time) of recent frames, for the real-time factor of the last seconds.
    pub(super) recent: std::collections::VecDeque<(Instant, f64)>,
    pub(super) frame_ms: Vec<f64>,
    pub(super) sim_time_at_start: f64,
    pub(super) wall_start: Instant,
}

impl FrameClock {
    /// Running at 1× from now.
    pub(super) fn new() -> Self {
        FrameClock {
            paused: false,
            speed_index: 2,
            accumulator_s: 0.0,
            last_frame: None,
            recent: Default::default(),
            frame_ms: Vec::new(),
            sim_time_at_start: 0.0,
            wall_start: Instant::now(),
        }
    }
}
