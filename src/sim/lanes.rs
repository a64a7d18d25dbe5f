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
/// 6.8 M, in 2 lanes 5.6 M (the lane a thread finished first left it idle; measured before lanes
/// held their robots in memory of their own, see [`Owned`]).
const LANES_PER_THREAD: usize = 16;
/// Robots a lane holds when there are enough: the analytic plant steps four robots at a time in
/// AVX2 (two in SSE2). 8 robots on 2 cores: 11.1–11.7 M robot-steps/s in two lanes of four, with
/// the lanes' robots in memory of their own; 7.7–8.6 M in lanes of four, or of two, without.
const ROBOTS_PER_LANE: usize = 4;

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
    &'a mut Tracking,
    &'a mut Sensed,
    &'a mut Log,
);

/// A robot's components moved out of the world for a stretch, into memory its lane's thread
/// allocated. Where they stayed in the world's columns, a lane ran 25–45 % slower beside another
/// than alone (its first robot's ticks up to four times as long, wherever every component was
/// aligned or padded to 16 KiB; measured with cycle counters per robot), and moved out both ran
/// at the speed of one alone.
struct Owned {
    id: RobotId,
    drive: Drive,
    tracking: Tracking,
    sensed: Sensed,
    log: Log,
}

/// Stands in for a robot's controller while its lane holds the real one; never asked.
#[derive(Debug)]
struct Vacant;

impl Controller for Vacant {
    fn update(&mut self, _: &ControlInput) -> ControlOutput {
        ControlOutput::default()
    }

    fn kind(&self) -> &'static str {
        "vacant"
    }
}

impl Owned {
    /// Moves the robot's components out, leaving empty ones (nothing allocated) in their place.
    fn take((id, drive, tracking, sensed, log): &mut Parts) -> Owned {
        let still = Reference::Pose(Vec3::zeros());
        Owned {
            id: **id,
            drive: std::mem::replace(
                drive,
                Drive {
                    controller: Box::new(Vacant),
                    output: ControlOutput::default(),
                    voltage_limit_v: 0.0,
                    friction_scale: 1.0,
                    payloads: Vec::new(),
                },
            ),
            tracking: std::mem::replace(
                tracking,
                Tracking {
                    reference: still.clone(),
                    scene_reference: still,
                    goal: None,
                    segment: None,
                },
            ),
            sensed: std::mem::replace(
                sensed,
                Sensed {
                    sensor: Sensor::Truth,
                    state: RobotState::default(),
                    measured: RobotState::default(),
                    reference: RefSample::default(),
                    height_m: None,
                    realism: None,
                },
            ),
            log: std::mem::replace(
                log,
                Log {
                    metrics: Accumulator::default(),
                    trail: Vec::new(),
                    measured_trail: Vec::new(),
                    trail_keep: crate::thin::Keep::new(2),
                },
            ),
        }
    }

    /// Puts the components back where [`Owned::take`] found them.
    fn put_back(self, (_, drive, tracking, sensed, log): &mut Parts) {
        **drive = self.drive;
        **tracking = self.tracking;
        **sensed = self.sensed;
        **log = self.log;
    }

    fn parts(&mut self) -> Parts<'_> {
        (
            &self.id,
            &mut self.drive,
            &mut self.tracking,
            &mut self.sensed,
            &mut self.log,
        )
    }
}

/// [`run_lane`] on the robots moved into this thread's memory for the stretch ([`Owned`]).
fn run_lane_owned(
    plant: &mut dyn Plant,
    robots: &mut [Parts],
    ticks: &[Tick],
    dt_s: f64,
) -> LaneRun {
    let mut owned: Vec<Owned> = robots.iter_mut().map(Owned::take).collect();
    let run = {
        let mut parts: Vec<Parts> = owned.iter_mut().map(Owned::parts).collect();
        run_lane(plant, &mut parts, ticks, dt_s)
    };
    for (robot, parts) in owned.into_iter().zip(robots.iter_mut()) {
        robot.put_back(parts);
    }
    run
}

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

/// Where each of (at most) `lanes` lanes of `robots` ends: whole batches of [`ROBOTS_PER_LANE`]
/// robots each, as even as that allows, the last lane taking what remains (6 robots in two lanes:
/// 4 and 2, not 3 and 3, which the plant would step as a pair and one alone).
fn lane_ends(robots: usize, lanes: usize) -> Vec<usize> {
    let per_lane = robots
        .div_ceil(lanes.max(1))
        .next_multiple_of(ROBOTS_PER_LANE)
        .max(1);
    let mut ends: Vec<usize> = (1..)
        .map(|k| (k * per_lane).min(robots))
        .take_while(|&e| e < robots)
        .collect();
    ends.push(robots);
    ends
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
        let ends = lane_ends(robots, self.lanes);
        let lanes = ends.len();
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
                    scope.spawn(move |_| {
                        *out = Some(run_lane_owned(plant.as_mut(), robots, ticks, dt))
                    });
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

#[cfg(test)]
mod tests {
    #[test]
    fn lanes_hold_whole_batches_of_robots() {
        assert_eq!(super::lane_ends(8, 2), [4, 8]);
        assert_eq!(super::lane_ends(6, 2), [4, 6]);
        assert_eq!(super::lane_ends(9, 3), [4, 8, 9]);
        assert_eq!(super::lane_ends(3, 1), [3]);
        assert_eq!(super::lane_ends(1, 1), [1]);
        // More lanes than whole batches fill: fewer lanes, none empty.
        assert_eq!(super::lane_ends(130, 32).len(), 17);
        assert_eq!(super::lane_ends(130, 32).last(), Some(&130));
    }
}
