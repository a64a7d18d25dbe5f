//! `omnibot bench`: simulation speed on the paper's ellipse (60 s) per plant, median of several timed
//! runs after a warm-up. Build with `--release` for figures worth reporting.

use crate::scene::Scene;
use crate::sim::{PlantChoice, Sim, SimError};
use serde::Serialize;
use std::time::Instant;

/// The scene every benchmark runs, compiled in so that `omnibot bench` works from any directory.
pub const BENCH_SCENE: &str = include_str!("../assets/scenes/paper-ellipse.ron");

/// One benchmark line.
#[derive(Debug, Clone, Serialize)]
pub struct BenchResult {
    pub plant: String,
    pub scene: String,
    pub dt_s: f64,
    pub control_rate_hz: f64,
    pub sim_time_s: f64,
    pub steps_per_run: u64,
    pub runs: usize,
    /// Median over the timed runs.
    pub steps_per_s: f64,
    /// Simulated seconds per wall-clock second (median).
    pub real_time_factor: f64,
    pub min_steps_per_s: f64,
    pub max_steps_per_s: f64,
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
    for i in 0..=runs {
        let mut sim = Sim::new(scene, plant, None)?;
        let start = Instant::now();
        sim.run(&mut |_| {})?;
        let wall = start.elapsed().as_secs_f64();
        if i > 0 {
            rates.push(sim.progress().0 as f64 / wall);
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
    })
}
