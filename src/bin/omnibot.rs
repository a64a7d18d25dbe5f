//! The `omnibot` command line: run a scene and report its figures, check a scene, benchmark.

use anyhow::Context;
use clap::{Parser, Subcommand, ValueEnum};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use omnibot::metrics::Summary;
use omnibot::scene::{PlantSpec, RapierSpec, Scene, WheelSpec};
use omnibot::sim::{PlantChoice, Sim, SimError};
use omnibot::telemetry::CsvWriter;
use std::io::{BufWriter, IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::{Duration, Instant};

#[derive(Parser)]
#[command(
    name = "omnibot",
    version,
    about = "Kiwi-drive omnidirectional robot sandbox with the paper's adaptive backstepping controller"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run a scene and print each robot's figures.
    Run {
        /// Scene file (RON), e.g. assets/scenes/paper-ellipse.ron.
        scene: PathBuf,
        /// Write telemetry.csv and summary.json into this directory (created if needed).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Print the summary as JSON on stdout and nothing else there.
        #[arg(long)]
        json: bool,
        /// Simulated seconds, instead of the scene's duration.
        #[arg(long, value_parser = positive_seconds)]
        duration: Option<f64>,
        /// Plant to run on, instead of the scene's.
        #[arg(long, value_enum)]
        plant: Option<PlantArg>,
    },
    /// Parse and validate a scene without running it.
    Check { scene: PathBuf },
    /// Measure simulation speed on the paper's ellipse (60 s); use a release build.
    Bench {
        /// Print the results as JSON lines.
        #[arg(long)]
        json: bool,
        /// Timed runs per plant (after one warm-up).
        #[arg(long, default_value_t = 5, value_parser = clap::value_parser!(u32).range(1..))]
        runs: u32,
    },
}

#[derive(Clone, Copy, ValueEnum)]
enum PlantArg {
    Analytic,
    Rapier,
}

fn positive_seconds(s: &str) -> Result<f64, String> {
    let v: f64 = s.parse().map_err(|_| format!("`{s}` is not a number"))?;
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(format!("must be a finite number of seconds > 0, got {s}"))
    }
}

/// An error and the exit code it deserves: 2 for bad input, 1 for a run that failed.
struct Failure {
    code: u8,
    error: anyhow::Error,
}

fn bad_input(e: impl Into<anyhow::Error>) -> Failure {
    Failure {
        code: 2,
        error: e.into(),
    }
}

fn failed(e: impl Into<anyhow::Error>) -> Failure {
    Failure {
        code: 1,
        error: e.into(),
    }
}

fn sim_failure(e: SimError) -> Failure {
    match e {
        SimError::Diverged { .. } | SimError::Event { .. } => failed(e),
        _ => bad_input(e),
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Run {
            scene,
            out,
            json,
            duration,
            plant,
        } => run(&scene, out.as_deref(), json, duration, plant),
        Command::Check { scene } => check(&scene),
        Command::Bench { json, runs } => bench(json, runs as usize),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(f) => {
            eprintln!("error: {:#}", f.error);
            ExitCode::from(f.code)
        }
    }
}

fn check(path: &Path) -> Result<(), Failure> {
    let scene = Scene::load(path).map_err(bad_input)?;
    // Building the run checks what only a built scene can show (references, controllers).
    Sim::new(&scene, PlantChoice::Scene, None).map_err(bad_input)?;
    println!(
        "{}: ok — {} robot(s), {} event(s), {} s at dt = {} s, control at {} Hz",
        path.display(),
        scene.robots.len(),
        scene.events.len(),
        scene.duration_s,
        scene.dt_s,
        scene.control_rate_hz
    );
    Ok(())
}

/// Files of `--out DIR`, written beside their final names and renamed into place when complete,
/// so that an interrupted or failed run never leaves a half-written file under a final name.
struct OutDir {
    dir: PathBuf,
    telemetry: CsvWriter<BufWriter<std::fs::File>>,
}

impl OutDir {
    fn create(dir: &Path, names: Vec<String>) -> Result<Self, Failure> {
        std::fs::create_dir_all(dir)
            .with_context(|| format!("{}: cannot create the output directory", dir.display()))
            .map_err(bad_input)?;
        let tmp = dir.join("telemetry.csv.partial");
        let file = std::fs::File::create(&tmp)
            .with_context(|| format!("{}: cannot write", tmp.display()))
            .map_err(bad_input)?;
        let telemetry = CsvWriter::new(BufWriter::new(file), names)
            .with_context(|| format!("{}: cannot write", tmp.display()))
            .map_err(bad_input)?;
        Ok(Self {
            dir: dir.to_path_buf(),
            telemetry,
        })
    }

    fn finish(self, summary: &Summary) -> anyhow::Result<()> {
        let tmp = self.dir.join("telemetry.csv.partial");
        self.telemetry
            .finish()
            .with_context(|| format!("{}: cannot write", tmp.display()))?;
        std::fs::rename(&tmp, self.dir.join("telemetry.csv"))
            .with_context(|| format!("{}: cannot rename", tmp.display()))?;
        let json_tmp = self.dir.join("summary.json.partial");
        let mut text = serde_json::to_string_pretty(summary)?;
        text.push('\n');
        std::fs::write(&json_tmp, text)
            .with_context(|| format!("{}: cannot write", json_tmp.display()))?;
        std::fs::rename(&json_tmp, self.dir.join("summary.json"))
            .with_context(|| format!("{}: cannot rename", json_tmp.display()))?;
        Ok(())
    }
}

fn run(
    path: &Path,
    out: Option<&Path>,
    json: bool,
    duration: Option<f64>,
    plant: Option<PlantArg>,
) -> Result<(), Failure> {
    let scene = Scene::load(path).map_err(bad_input)?;
    let choice = match plant {
        None => PlantChoice::Scene,
        Some(PlantArg::Analytic) => PlantChoice::Analytic,
        Some(PlantArg::Rapier) => PlantChoice::Rapier,
    };
    let mut sim = Sim::new(&scene, choice, duration).map_err(sim_failure)?;
    let names: Vec<String> = sim.robot_names().into_iter().map(String::from).collect();
    let mut out_dir = match out {
        Some(dir) => Some(OutDir::create(dir, names)?),
        None => None,
    };

    let bar = ProgressBar::with_draw_target(Some(sim.progress().1), ProgressDrawTarget::hidden());
    bar.set_style(
        ProgressStyle::with_template("{spinner} sim {msg} [{bar:30}] {percent}% eta {eta}")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    let show_bar = !json && std::io::stderr().is_terminal();
    let start = Instant::now();
    let mut write_error: Option<std::io::Error> = None;
    while !sim.is_done() {
        let mut record = |row: &omnibot::sim::Row| {
            if let Some(o) = out_dir.as_mut()
                && write_error.is_none()
                && let Err(e) = o.telemetry.write(row)
            {
                write_error = Some(e);
            }
        };
        if let Err(e) = sim.advance(&mut record) {
            bar.finish_and_clear();
            let mut failure = sim_failure(e);
            if let Some(o) = out_dir {
                // Keep what was recorded: it shows how the run went wrong.
                let kept = o.dir.join("telemetry.csv.partial");
                failure.error = match o.telemetry.finish() {
                    Ok(_) => anyhow::anyhow!(
                        "{:#} (telemetry up to the failure is kept in {})",
                        failure.error,
                        kept.display()
                    ),
                    Err(w) => anyhow::anyhow!(
                        "{:#} (writing {} failed too: {w})",
                        failure.error,
                        kept.display()
                    ),
                };
            }
            return Err(failure);
        }
        let (done, _) = sim.progress();
        if done % 8192 == 0 {
            // Only runs that last longer than a second get a bar.
            if show_bar && bar.is_hidden() && start.elapsed() > Duration::from_secs(1) {
                bar.set_draw_target(ProgressDrawTarget::stderr());
            }
            bar.set_position(done);
            bar.set_message(format!("t = {:.1} s", sim.time_s()));
        }
    }
    bar.finish_and_clear();
    if let Some(e) = write_error {
        return Err(failed(
            anyhow::Error::new(e).context("cannot write telemetry"),
        ));
    }
    let summary = sim.summary(start.elapsed().as_secs_f64());
    if let Some(o) = out_dir {
        o.finish(&summary).map_err(failed)?;
    }
    if json {
        let text = serde_json::to_string_pretty(&summary).map_err(failed)?;
        println!("{text}");
    } else {
        print_table(&summary);
        if let Some(dir) = out {
            println!(
                "wrote {0}/telemetry.csv and {0}/summary.json",
                dir.display()
            );
        }
    }
    Ok(())
}

fn opt(v: Option<f64>, scale: f64, prec: usize) -> String {
    v.map_or("—".into(), |x| format!("{:.*}", prec, x * scale))
}

fn print_table(s: &Summary) {
    println!(
        "scene {} on the {} plant: {:.1} s simulated in {} steps ({:.3} s wall, {:.1}× real time)",
        s.scene,
        s.plant,
        s.sim_time_s,
        s.steps,
        s.wall_time_s,
        s.sim_time_s / s.wall_time_s.max(1e-9)
    );
    let header = [
        "robot",
        "ctrl",
        "rms mm",
        "rms½ mm",
        "final mm",
        "final °",
        "settle s",
        "max|U| V",
        "req V",
        "sat %",
        "dev mm",
        "m̂ kg",
        "Ĵ kg·m²",
        "k̂ N",
    ];
    let rows: Vec<Vec<String>> = s
        .robots
        .iter()
        .map(|r| {
            let f = &r.figures;
            vec![
                r.name.clone(),
                r.controller.clone(),
                format!("{:.3}", f.rms_position_error_m * 1e3),
                format!("{:.3}", f.rms_position_error_last_half_m * 1e3),
                format!("{:.3}", f.final_position_error_m * 1e3),
                format!("{:.3}", f.final_heading_error_rad.to_degrees()),
                opt(f.settling_time_s, 1.0, 2),
                format!("{:.2}", f.max_abs_voltage_v),
                format!("{:.1}", f.max_requested_voltage_v),
                format!("{:.1}", f.saturated_fraction * 100.0),
                opt(f.max_path_deviation_m, 1e3, 2),
                opt(r.m_hat, 1.0, 2),
                opt(r.j_hat, 1.0, 2),
                opt(r.k_hat, 1.0, 2),
            ]
        })
        .collect();
    let mut widths: Vec<usize> = header.iter().map(|h| h.chars().count()).collect();
    for row in &rows {
        for (w, c) in widths.iter_mut().zip(row) {
            *w = (*w).max(c.chars().count());
        }
    }
    let line = |cells: Vec<String>| {
        let parts: Vec<String> = cells
            .iter()
            .zip(&widths)
            .enumerate()
            .map(|(i, (c, w))| {
                if i < 2 {
                    format!("{c:<w$}")
                } else {
                    format!("{c:>w$}")
                }
            })
            .collect();
        println!("{}", parts.join("  "));
    };
    line(header.iter().map(|h| h.to_string()).collect());
    for row in rows {
        line(row);
    }
    if s.robots
        .iter()
        .any(|r| r.figures.rms_position_error_after_event_m.is_some())
    {
        for r in &s.robots {
            println!(
                "  {}: rms error after its first event {} mm",
                r.name,
                opt(r.figures.rms_position_error_after_event_m, 1e3, 3)
            );
        }
    }
}

fn bench(json: bool, runs: usize) -> Result<(), Failure> {
    let scene = Scene::parse(omnibot::bench::BENCH_SCENE, "paper-ellipse.ron (built in)")
        .map_err(failed)?;
    if cfg!(debug_assertions) && !json {
        eprintln!(
            "note: this is a debug build; run `cargo run --release -- bench` for figures worth reporting"
        );
    }
    let mut stdout = std::io::stdout().lock();
    // The roller wheels need a finer step (see the Rapier plant's docs).
    let mut rollers = scene.clone();
    rollers.plant = PlantSpec::Rapier(RapierSpec {
        wheels: WheelSpec::Rollers,
        friction: scene.plant.friction(),
        ..RapierSpec::default()
    });
    rollers.dt_s = omnibot::plant::ROLLERS_DT_S;
    for (label, scene, plant) in [
        ("analytic", &scene, PlantChoice::Analytic),
        ("rapier/contact", &scene, PlantChoice::Rapier),
        ("rapier/rollers", &rollers, PlantChoice::Scene),
    ] {
        let r = omnibot::bench::bench(scene, plant, label, runs).map_err(sim_failure)?;
        if json {
            writeln!(stdout, "{}", serde_json::to_string(&r).map_err(failed)?).map_err(failed)?;
        } else {
            writeln!(
                stdout,
                "{:<15} {:>4} s sim, dt {} s, control {} Hz: {:>10.0} steps/s median of {} (min {:.0}, max {:.0}), {:.0}× real time",
                r.plant, r.sim_time_s, r.dt_s, r.control_rate_hz, r.steps_per_s, r.runs, r.min_steps_per_s, r.max_steps_per_s, r.real_time_factor
            )
            .map_err(failed)?;
        }
    }
    Ok(())
}
