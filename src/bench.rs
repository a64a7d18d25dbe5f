//! `omnibot bench`: simulation speed on the paper's ellipse (60 s) per plant, and of fleets of
//! robots on it side by side, median of several timed runs after a warm-up, with the CPU time the
//! runs took per wall second (how many cores they kept busy). Build with `--release` for figures
//! worth reporting.

use crate::scene::Scene;
use crate::sim::{PlantChoice, Sim, SimError};
use serde::Serialize;
use std::time::Instant;

/// The scene every benchmark runs, compiled in so that `omnibot bench` works from any directory.
pub const BENCH_SCENE: &str = include_str!("../assets/scenes/paper-ellipse.ron");

/// One benchmark line.
#[derive(Debug, Clone, Serialize)]
pub struct BenchResult {
    /// The label the caller gave the plant ("analytic", "rapier/contact x8", …).
    pub plant: String,
    /// The scene's display name.
    pub scene: String,
    /// The scene's plant step (s).
    pub dt_s: f64,
    /// The scene's control rate (Hz).
    pub control_rate_hz: f64,
    /// Simulated time of one run (s).
    pub sim_time_s: f64,
    /// Plant steps in one run.
    pub steps_per_run: u64,
    /// Timed runs (after the warm-up run).
    pub runs: usize,
    /// Median over the timed runs.
    pub steps_per_s: f64,
    /// Simulated seconds per wall-clock second (median).
    pub real_time_factor: f64,
    /// The slowest timed run (plant steps per second).
    pub min_steps_per_s: f64,
    /// The fastest timed run (plant steps per second).
    pub max_steps_per_s: f64,
    /// Robots in the scene.
    pub robots: usize,
    /// Plant steps times robots, per second (median).
    pub robot_steps_per_s: f64,
    /// CPU time per wall-clock second over the timed runs: the cores kept busy (None where the
    /// process's CPU time cannot be read).
    pub cpu_cores_used: Option<f64>,
}

/// This process's CPU time so far (s), user and system, all threads.
pub fn process_cpu_s() -> Option<f64> {
    #[cfg(unix)]
    {
        // SAFETY: getrusage only writes the struct it is given.
        let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
        if unsafe { libc::getrusage(libc::RUSAGE_SELF, &mut usage) } != 0 {
            return None;
        }
        let s = |t: libc::timeval| t.tv_sec as f64 + t.tv_usec as f64 * 1e-6;
        Some(s(usage.ru_utime) + s(usage.ru_stime))
    }
    #[cfg(not(unix))]
    {
        None
    }
}

/// `n` copies of `scene`'s first robot, 3 m apart on a grid (they never meet), with references
/// moved along, for `duration_s`; `collide` says whether they could collide if they met.
pub fn fleet(scene: &Scene, n: usize, duration_s: f64, collide: bool) -> Scene {
    use crate::scene::ReferenceSpec;
    let mut s = scene.clone();
    s.duration_s = duration_s;
    s.robots_collide = collide;
    let side = (n as f64).sqrt().ceil() as usize;
    let first = scene.robots[0].clone();
    s.robots = (0..n)
        .map(|i| {
            let (dx, dy) = (3.0 * (i % side) as f64, 3.0 * (i / side) as f64);
            let mut r = first.clone();
            r.name = Some(format!("robot-{}", i + 1));
            r.start.x += dx;
            r.start.y += dy;
            if let Some(ReferenceSpec::Ellipse { center_m, .. }) = &mut r.reference {
                center_m.0 += dx;
                center_m.1 += dy;
            }
            r
        })
        .collect();
    s.events.clear();
    s
}

/// Times `runs` runs of `scene` on `plant` after one warm-up run; `label` names the plant in the result.
pub fn bench(
    scene: &Scene,
    plant: PlantChoice,
    label: &str,
    runs: usize,
) -> Result<BenchResult, SimError> {
    let runs = runs.max(1);
    let mut rates = Vec::with_capacity(runs);
    let mut steps = 0;
    let mut sim_time_s = 0.0;
    let (mut cpu_s, mut wall_s) = (Some(0.0), 0.0);
    for i in 0..=runs {
        let mut sim = Sim::new(scene, plant, None)?;
        let cpu0 = process_cpu_s();
        let start = Instant::now();
        sim.run(&mut |_| {})?;
        let wall = start.elapsed().as_secs_f64();
        if i > 0 {
            rates.push(sim.progress().0 as f64 / wall);
            wall_s += wall;
            cpu_s = match (cpu_s, cpu0, process_cpu_s()) {
                (Some(c), Some(a), Some(b)) => Some(c + (b - a)),
                _ => None,
            };
        }
        steps = sim.progress().0;
        sim_time_s = sim.time_s();
    }
    rates.sort_by(f64::total_cmp);
    let median = if runs % 2 == 1 {
        rates[runs / 2]
    } else {
        0.5 * (rates[runs / 2 - 1] + rates[runs / 2])
    };
    Ok(BenchResult {
        plant: label.to_string(),
        scene: scene.display_name().to_string(),
        dt_s: scene.dt_s,
        control_rate_hz: scene.control_rate_hz,
        sim_time_s,
        steps_per_run: steps,
        runs,
        steps_per_s: median,
        real_time_factor: median * scene.dt_s,
        min_steps_per_s: rates[0],
        max_steps_per_s: rates[runs - 1],
        robots: scene.robots.len(),
        robot_steps_per_s: median * scene.robots.len() as f64,
        cpu_cores_used: cpu_s.map(|c| c / wall_s.max(1e-9)),
    })
}

/// What a snapshot of a run costs: its size, and the time to take it and to restore from it.
#[derive(Debug, Clone, Serialize)]
pub struct SnapshotCost {
    /// The label the caller gave the plant.
    pub plant: String,
    /// Robots in the run.
    pub robots: usize,
    /// Simulated time of the snapshot (s).
    pub at_s: f64,
    /// The snapshot's size (bytes).
    pub bytes: usize,
    /// Median time of `Sim::snapshot` (ms).
    pub snapshot_ms: f64,
    /// Median time of `Sim::from_snapshot` on its bytes, checks included (ms).
    pub restore_ms: f64,
    /// Timed snapshots and restores.
    pub runs: usize,
}

/// Runs `scene` on `plant` to `at_s`, then times `runs` snapshots and restores of it.
pub fn snapshot_cost(
    scene: &Scene,
    plant: PlantChoice,
    label: &str,
    at_s: f64,
    runs: usize,
) -> Result<SnapshotCost, Box<dyn std::error::Error + Send + Sync>> {
    let mut sim = Sim::new(scene, plant, Some(at_s + 1.0))?;
    let k = (at_s / scene.dt_s).round() as u64;
    sim.advance_by(k, &mut |_| {})?;
    let runs = runs.max(1);
    let median = |mut v: Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let mut taken = Vec::with_capacity(runs);
    let mut restored = Vec::with_capacity(runs);
    let mut bytes = 0;
    for _ in 0..runs {
        let start = Instant::now();
        let snap = sim.snapshot()?;
        taken.push(start.elapsed().as_secs_f64() * 1e3);
        bytes = snap.len();
        let raw = snap.as_bytes().to_vec();
        let start = Instant::now();
        let back = Sim::from_snapshot(&crate::sim::SimSnapshot::from_bytes(raw)?)?;
        restored.push(start.elapsed().as_secs_f64() * 1e3);
        drop(back);
    }
    Ok(SnapshotCost {
        plant: label.to_string(),
        robots: scene.robots.len(),
        at_s: sim.time_s(),
        bytes,
        snapshot_ms: median(taken),
        restore_ms: median(restored),
        runs,
    })
}
