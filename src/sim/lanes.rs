//! Fleets on every core: when the plant's robots never act on one another (the analytic plant),
//! a run's robots are split into lanes of consecutive robots and each lane runs whole ticks —
//! sense, reference, control, actuate, its share of the plant step, metrics and telemetry rows —
//! on whichever thread is free (on the calling thread when there is one lane), for a stretch of
//! ticks up to the next scene event. The rows come back
//! in the order a single thread writes them (tick by tick, robot by robot), and every robot
//! computes exactly what it computes alone, so telemetry is the same bit for bit on any number of
//! threads. Events, the final row and everything between runs stay on the calling thread.

use super::*;

/// Ticks a lane runs before the threads meet (fewer before an event or the end): long enough that
/// handing over costs nothing measurable (a tick of 8 analytic robots takes ~2 µs), short enough
/// that the rows held meanwhile stay small.
const STRETCH_STEPS: u64 = 4096;
/// Lanes per thread at most. Small lanes, taken by whichever thread is free, ran a fleet faster
/// than one lane per thread: on 2 cores, 8 robots in 8 lanes 7.5 M robot-steps/s, in 4 lanes
/// 6.8 M, in 2 lanes 5.6 M (the lane a thread finished first left it idle, and a lane of several
/// robots ran slower beside another than alone).
const LANES_PER_THREAD: usize = 16;
/// Robots a lane holds when there are enough: the analytic plant steps two robots at a time (8
/// robots on 2 cores: 8.3–8.6 M robot-steps/s in lanes of two, 6.7–6.8 M in lanes of four).
const ROBOTS_PER_LANE: usize = 2;

/// One tick of a stretch, planned by the calling thread.
#[derive(Clone, Copy)]
struct Tick {
    t_s: f64,
    /// The controllers' hold on control ticks.
    control_dt_s: Option<f64>,
    /// Whether this tick writes telemetry.
    row: bool,
}

/// A robot's components, borrowed for a stretch.
type Parts<'a> = (
    &'a RobotId,
    &'a mut Drive,
    &'a Tracking,
    &'a mut Sensed,
    &'a mut Log,
);

/// What a lane leaves after a stretch: its rows in order, and where its plant failed, if it did
/// (the tick's index in the stretch; that tick wrote no rows).
struct LaneRun {
    rows: Vec<Row>,
    failed: Option<(usize, PlantError)>,
}

/// How many lanes a run of `robots` on a plant of that kind gets: none where the robots may act
/// on one another; [`ROBOTS_PER_LANE`] robots each, up to [`LANES_PER_THREAD`] per thread rayon offers
/// (`RAYON_NUM_THREADS`); one, on the calling thread, on one thread, inside a pool's worker or in
/// a run that is one of many. One lane still saves the per-tick queries of [`Sim::advance`].
pub(super) fn lane_count(robots: usize, independent: bool, one_of_many: bool) -> usize {
    let threads = rayon::current_num_threads();
    if !independent {
        return 0;
    }
    if one_of_many || threads < 2 || rayon::current_thread_index().is_some() {
        return 1;
    }
    robots
        .div_ceil(ROBOTS_PER_LANE)
        .min(LANES_PER_THREAD * threads)
        .max(1)
}

impl Sim {
    /// Runs up to `steps` ticks (fewer at the end of the run), handing every telemetry row to
    /// `record`, as that many [`Sim::advance`] calls would; robots that never act on one another
    /// run in lanes on every core (see the module docs).
    pub fn advance_by(&mut self, steps: u64, record: &mut dyn FnMut(&Row)) -> Result<(), SimError> {
        let mut left = steps;
        while left > 0 && !self.is_done() {
            let done = if self.lanes > 0 {
                self.advance_stretch(left, record)?
            } else {
                0
            };
            if done == 0 {
                self.advance(record)?;
                left -= 1;
            } else {
                left -= done;
            }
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

    /// Events due now, then up to `max_steps` ticks in lanes, stopping before the next event's
    /// tick; the final row if that was the run's last tick. Returns the ticks run (0: the plant
    /// would not split; the tick's events are done and the caller runs the tick alone).
    fn advance_stretch(
        &mut self,
        max_steps: u64,
        record: &mut dyn FnMut(&Row),
    ) -> Result<u64, SimError> {
        let dt = self.clock.dt_s;
        let t = self.clock.time_s();
        let robots = self.names.len();
        // At most one lane per robot already (`lane_count`).
        let lanes = self.lanes;
        let ends: Vec<usize> = (1..=lanes).map(|k| k * robots / lanes).collect();
        events_system(
            &mut self.world,
            self.plant.as_mut(),
            &self.events,
            &mut self.next_event,
            t,
            dt,
        )?;
        let end = self
            .clock
            .total_steps
            .min(self.clock.step + max_steps.min(STRETCH_STEPS));
        let end = self
            .next_event_step()
            .map_or(end, |s| end.min(s.max(self.clock.step + 1)));
        let Some(plants) = self.plant.split_independent(&ends) else {
            // Not a plant of independent robots after all: this tick goes the usual way (its
            // events are done).
            return Ok(0);
        };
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
        let mut parts: Vec<Parts> = self.queries.tick.query_mut(&mut self.world).collect();
        parts.sort_by_key(|p| p.0.0);
        let mut runs: Vec<Option<LaneRun>> = (0..lanes).map(|_| None).collect();
        let mut slices = Vec::with_capacity(lanes);
        let mut rest = &mut parts[..];
        let mut start = 0;
        for &e in &ends {
            let (lane, tail) = rest.split_at_mut(e - start);
            slices.push(lane);
            (rest, start) = (tail, e);
        }
        let ticks = &ticks[..];
        let jobs = plants.into_iter().zip(slices).zip(runs.iter_mut());
        if lanes == 1 {
            for ((mut plant, robots), out) in jobs {
                *out = Some(run_lane(plant.as_mut(), robots, ticks, dt));
            }
        } else {
            rayon::scope(|scope| {
                for ((mut plant, robots), out) in jobs {
                    scope.spawn(move |_| *out = Some(run_lane(plant.as_mut(), robots, ticks, dt)));
                }
            });
        }
        drop(parts);
        let runs: Vec<LaneRun> = runs.into_iter().flatten().collect();
        // The first failure in time, the lowest robot at that tick: where one thread would stop.
        let failed = runs
            .iter()
            .filter_map(|r| r.failed.as_ref())
            .min_by_key(|(tick, e)| {
                let PlantError::Diverged { robot, .. } = e;
                (*tick, *robot)
            });
        let completed = failed.map_or(ticks.len(), |(tick, _)| *tick);
        let mut cursors = vec![0; runs.len()];
        for tick in &ticks[..completed] {
            if !tick.row {
                continue;
            }
            for (k, run) in runs.iter().enumerate() {
                let n = ends[k] - if k == 0 { 0 } else { ends[k - 1] };
                for row in &run.rows[cursors[k]..cursors[k] + n] {
                    record(row);
                }
                cursors[k] += n;
            }
        }
        self.plant.advance_clock(completed as u64, dt);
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
        if self.clock.step >= self.clock.total_steps {
            let (w, q) = (&mut self.world, &mut self.queries);
            let t = self.clock.time_s();
            before_step(&mut q.tick, w, self.plant.as_mut(), t, None);
            record_system(&mut q.record, w, self.plant.as_ref(), t, Some(record));
        }
        Ok(completed as u64)
    }
}

/// A lane's stretch: every tick for its robots, its plant stepped between; stops at a failure.
fn run_lane(plant: &mut dyn Plant, robots: &mut [Parts], ticks: &[Tick], dt_s: f64) -> LaneRun {
    let rows_per_tick = robots.len();
    let row_ticks = ticks.iter().filter(|t| t.row).count();
    let mut rows = Vec::with_capacity(rows_per_tick * row_ticks);
    for (j, tick) in ticks.iter().enumerate() {
        for (id, drive, tracking, sensed, log) in robots.iter_mut() {
            tick_robot(
                id,
                drive,
                tracking,
                sensed,
                log,
                plant,
                tick.t_s,
                tick.control_dt_s,
            );
        }
        if let Err(e) = plant.step(dt_s) {
            return LaneRun {
                rows,
                failed: Some((j, e)),
            };
        }
        for (id, drive, tracking, sensed, log) in robots.iter_mut() {
            if let Some(row) =
                record_robot(id, drive, tracking, sensed, log, plant, tick.t_s, tick.row)
            {
                rows.push(row);
            }
        }
    }
    LaneRun { rows, failed: None }
}
