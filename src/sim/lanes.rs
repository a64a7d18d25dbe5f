//! How ticks run: the one place that decides which robots step together and on which threads.
//!
//! The robots live in lanes, each with the plant that holds exactly its robots (for Rapier, a
//! world of its own); which robots share a lane is `groups`'. A stretch of ticks — up to the next
//! scene event, at most [`STRETCH_STEPS`] — runs lane by lane: each lane runs every tick of the stretch for its robots (sense,
//! reference, control, actuate, its plant's step, metrics and rows), on whichever of rayon's
//! threads is free, or all of them on the calling thread. Lanes are made from the robot count and
//! the robots' places alone, never from the threads, and every robot computes what it computes in
//! its lane whichever thread runs it, so telemetry is the same bit for bit on any number of
//! threads. Rows come back in the order of one thread: tick by tick, robot by robot.
//!
//! False sharing: two lanes' threads never write one cache line. Each lane owns its robots' array
//! and its plant's bodies, and `Robot`, the analytic plant's bodies and `Lane` itself (its plant's
//! clock is written every step) are aligned to 128 bytes, the pair of lines an adjacent-line
//! prefetcher fetches. (A lane-boundary slowdown once seen with robots k−1 and k of two lanes side
//! by side in shared arrays did not reproduce when measured per robot; this rules it out by
//! construction rather than by moving robots out and back for every stretch.)

use super::*;
use rayon::prelude::*;

/// Ticks a lane runs before the threads meet (fewer before an event or the end): long enough that
/// handing over costs nothing measurable, short enough that the rows held meanwhile stay small.
const STRETCH_STEPS: u64 = 4096;

/// Some robots and the plant that holds exactly them: robot `k` of the lane is robot `k` of the
/// plant. Aligned as robots are: a plant's clock, written every step, must not share a line with
/// the next lane.
#[repr(align(128))]
#[derive(serde::Serialize, serde::Deserialize)]
pub(super) struct Lane {
    pub(super) robots: Vec<Robot>,
    pub(super) plant: LanePlant,
}

/// The plants a lane can hold: the sim builds them, and moves robots between Rapier worlds
/// (`groups`).
#[derive(serde::Serialize, serde::Deserialize)]
pub(super) enum LanePlant {
    Analytic(crate::plant::AnalyticPlant),
    Rapier(Box<crate::plant::RapierPlant>),
}

impl LanePlant {
    pub(super) fn get(&self) -> &dyn Plant {
        match self {
            LanePlant::Analytic(p) => p,
            LanePlant::Rapier(p) => p.as_ref(),
        }
    }

    pub(super) fn get_mut(&mut self) -> &mut dyn Plant {
        match self {
            LanePlant::Analytic(p) => p,
            LanePlant::Rapier(p) => p.as_mut(),
        }
    }
}

/// Where the lanes of a stretch run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Threads {
    /// Side by side on rayon's threads, when there are several lanes and threads and this is not
    /// already one of a pool's jobs.
    Pool,
    /// All on the calling thread: a run that is one of many running side by side (a sweep's), or
    /// one whose robot a user's law drives.
    CallingThread,
}

thread_local! {
    static ONE_OF_MANY: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

/// Runs `f`, in which the Sims built step all their robots on the calling thread: for runs that
/// are one of many running side by side (a sweep's runs in worker processes), which would
/// otherwise each start threads of their own. Telemetry is the same either way.
pub fn one_of_many<R>(f: impl FnOnce() -> R) -> R {
    let before = ONE_OF_MANY.replace(true);
    let r = f();
    ONE_OF_MANY.set(before);
    r
}

impl Threads {
    /// For a run built now.
    pub(super) fn for_new_run() -> Threads {
        if ONE_OF_MANY.get() {
            Threads::CallingThread
        } else {
            Threads::Pool
        }
    }

    /// Whether `lanes` lanes run side by side now.
    fn side_by_side(self, lanes: usize) -> bool {
        self == Threads::Pool
            && lanes > 1
            && rayon::current_num_threads() > 1
            && rayon::current_thread_index().is_none()
    }
}

/// One tick of a stretch, planned by the calling thread.
#[derive(Clone, Copy)]
struct Tick {
    t_s: f64,
    /// The controllers' hold on control ticks.
    control_dt_s: Option<f64>,
    /// Whether this tick writes telemetry.
    row: bool,
}

/// What a lane leaves after a stretch: its rows in order, and where its plant failed, if it did
/// (the tick's index in the stretch, which wrote no rows; the robot's scene index).
struct LaneRun {
    rows: Vec<Row>,
    failed: Option<(usize, PlantError)>,
}

impl Lane {
    /// Every tick of the stretch for this lane's robots, its plant stepped between; stops at a
    /// failure.
    fn run(&mut self, ticks: &[Tick], dt_s: f64) -> LaneRun {
        let plant = self.plant.get_mut();
        let row_ticks = ticks.iter().filter(|t| t.row).count();
        let mut rows = Vec::with_capacity(self.robots.len() * row_ticks);
        for (j, tick) in ticks.iter().enumerate() {
            for (k, robot) in self.robots.iter_mut().enumerate() {
                tick_robot(robot, k, plant, tick.t_s, tick.control_dt_s);
            }
            if let Err(PlantError::Diverged { robot, t_s, detail }) = plant.step(dt_s) {
                let robot = self.robots.get(robot).map_or(robot, |r| r.id);
                let e = PlantError::Diverged { robot, t_s, detail };
                return LaneRun {
                    rows,
                    failed: Some((j, e)),
                };
            }
            for (k, robot) in self.robots.iter_mut().enumerate() {
                if let Some(row) = record_robot(robot, k, plant, tick.t_s, tick.row) {
                    rows.push(row);
                }
            }
        }
        LaneRun { rows, failed: None }
    }
}

impl Sim {
    /// Runs up to `steps` ticks (fewer at the end of the run), handing every telemetry row to
    /// `record`, as that many [`Sim::advance`] calls would; lanes run side by side on every core
    /// (see the module docs).
    pub fn advance_by(&mut self, steps: u64, record: &mut dyn FnMut(&Row)) -> Result<(), SimError> {
        let mut left = steps;
        while left > 0 && !self.is_done() {
            left -= self.advance_stretch(left, record)?;
        }
        Ok(())
    }

    /// The tick at which the next pending event falls due (`events_system`'s rule), if any.
    fn next_event_step(&self) -> Option<u64> {
        let e = self.events.get(self.next_event)?;
        let dt = self.clock.dt_s;
        let due = |s: u64| e.at_s <= s as f64 * dt + 0.5 * dt;
        let mut s = ((e.at_s / dt - 0.5).floor().max(0.0) as u64).max(self.clock.step);
        while s > self.clock.step && due(s - 1) {
            s -= 1;
        }
        while !due(s) {
            s += 1;
        }
        Some(s)
    }

    /// Events due now, then up to `max_steps` (≥ 1) ticks, stopping before the next event's tick;
    /// the final row if that was the run's last tick. Returns the ticks run.
    fn advance_stretch(
        &mut self,
        max_steps: u64,
        record: &mut dyn FnMut(&Row),
    ) -> Result<u64, SimError> {
        let dt = self.clock.dt_s;
        events_system(self, self.clock.time_s())?;
        let reach_steps = self.regroup();
        let end = self
            .clock
            .total_steps
            .min(self.clock.step + max_steps.clamp(1, STRETCH_STEPS).min(reach_steps));
        let end = self
            .next_event_step()
            .map_or(end, |s| end.min(s.max(self.clock.step + 1)));
        let clock_before = self.clock.clone();
        let mut ticks = Vec::with_capacity((end - self.clock.step) as usize);
        while self.clock.step < end {
            let t_s = self.clock.time_s();
            let (control, row) = self.clock.ticks();
            ticks.push(Tick {
                t_s,
                control_dt_s: control.then_some(self.clock.steps_per_control as f64 * dt),
                row,
            });
            self.clock.step += 1;
        }
        let runs: Vec<LaneRun> = if self.threads.side_by_side(self.lanes.len()) {
            self.lanes
                .par_iter_mut()
                .map(|lane| lane.run(&ticks, dt))
                .collect()
        } else {
            self.lanes
                .iter_mut()
                .map(|lane| lane.run(&ticks, dt))
                .collect()
        };
        // The first failure in time, the lowest robot at that tick: where one thread would stop.
        let failed = runs
            .iter()
            .filter_map(|r| r.failed.as_ref())
            .min_by_key(|(tick, e)| {
                let PlantError::Diverged { robot, .. } = e;
                (*tick, *robot)
            });
        let completed = failed.map_or(ticks.len(), |(tick, _)| *tick);
        self.hand_over_rows(&runs, &ticks[..completed], record);
        if let Some((tick, e)) = failed {
            // The clock as one thread leaves it: the failed tick's countdowns taken, not its step.
            self.clock = clock_before;
            for _ in 0..=*tick {
                self.clock.ticks();
            }
            self.clock.step += *tick as u64;
            let PlantError::Diverged { robot, t_s, detail } = e.clone();
            return Err(SimError::Diverged {
                robot: self.names[robot].clone(),
                t_s,
                detail,
            });
        }
        if self.is_done() {
            self.final_row(record);
        }
        Ok(completed as u64)
    }

    /// The lanes' rows of `ticks` to `record`, tick by tick and in scene order within a tick.
    fn hand_over_rows(&self, runs: &[LaneRun], ticks: &[Tick], record: &mut dyn FnMut(&Row)) {
        let in_order = self.at.windows(2).all(|w| w[0] < w[1]);
        let mut cursors = vec![0; runs.len()];
        let mut tick_rows: Vec<Row> = Vec::with_capacity(self.at.len());
        for _ in ticks.iter().filter(|t| t.row) {
            tick_rows.clear();
            for ((run, lane), cursor) in runs.iter().zip(&self.lanes).zip(&mut cursors) {
                let n = lane.robots.len();
                tick_rows.extend_from_slice(&run.rows[*cursor..*cursor + n]);
                *cursor += n;
            }
            if !in_order {
                tick_rows.sort_by_key(|r| r.robot);
            }
            for row in &tick_rows {
                record(row);
            }
        }
    }

    /// After the last step: the robots sensed once more and a row of each at the end time.
    fn final_row(&mut self, record: &mut dyn FnMut(&Row)) {
        let t = self.clock.time_s();
        for lane in &mut self.lanes {
            for (k, robot) in lane.robots.iter_mut().enumerate() {
                tick_robot(robot, k, lane.plant.get_mut(), t, None);
            }
        }
        for i in 0..self.at.len() {
            let (robot, plant, k) = self.robot_mut(i);
            if let Some(row) = record_robot(robot, k, plant, t, true) {
                record(&row);
            }
        }
    }
}
