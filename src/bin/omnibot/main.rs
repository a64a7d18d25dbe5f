//! The `omnibot` command line: run a scene and report its figures and pictures, render one frame,
//! check a scene, benchmark.

/// `println!` that ends the program quietly when stdout is closed (`omnibot run .. | head`)
/// instead of panicking; the status is 141, as a process killed by SIGPIPE reports.
macro_rules! outln {
    ($($arg:tt)*) => {
        $crate::write_out(format_args!($($arg)*))
    };
}

mod agree;
mod args;
mod bench;
mod check;
mod drive;
mod mcap_out;
mod paper;
mod pictures;
mod render;
mod replay;
mod run;
mod serve;
mod sweep;

fn write_out(args: std::fmt::Arguments) {
    use std::io::Write as _;
    let mut out = std::io::stdout().lock();
    if let Err(e) = out.write_fmt(args).and_then(|_| out.write_all(b"\n")) {
        if e.kind() == std::io::ErrorKind::BrokenPipe {
            std::process::exit(141);
        }
        eprintln!("error: cannot write to stdout: {e}");
        std::process::exit(1);
    }
}

use clap::{Parser, Subcommand, ValueEnum};
use omnibot::scene::Scene;
use omnibot::sim::{PlantChoice, Sim, SimError};
use std::process::ExitCode;

/// The most frames `--frames` may ask for (a GIF of them plays 1000 s).
pub const MAX_FRAMES: u32 = 10_000;
/// The most worker threads `sweep --jobs` starts.
pub const MAX_JOBS: u32 = 256;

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
    #[command(allow_negative_numbers = true)]
    Run(args::Run),
    /// Simulate a scene up to a time and draw that instant into a PNG.
    #[command(allow_negative_numbers = true)]
    Render(args::Render),
    /// Run the paper's three experiments (§4) and write DIR/report.md with its figures.
    Paper(args::Paper),
    /// Sweep numeric scene fields over a grid (or Monte Carlo draws) on all cores; one JSON line per
    /// run in DIR/runs.jsonl and a heat map or curve in DIR/sweep.png.
    #[command(allow_negative_numbers = true)]
    Sweep(args::Sweep),
    /// Join the runs files of a sharded sweep into DIR/runs.jsonl and draw DIR/sweep.png.
    SweepMerge(args::SweepMerge),
    /// Open the interactive sandbox: click the floor to send the robot there, drive with W A S D.
    #[command(allow_negative_numbers = true)]
    Drive(args::Drive),
    /// Play back a session recorded by `drive --record FILE` (or F9): headless, its telemetry and
    /// pictures as `run` writes them; with --window, in the window.
    Replay(args::Replay),
    /// Run a scene's robots open loop (their scene's voltage script, or default sines) on model (4)
    /// and on both Rapier wheel models, and print how far each Rapier plant's twist is from the model's.
    Agree(args::Agree),
    /// Parse and validate a scene without running it.
    Check(args::Check),
    /// Serve the web page (built by `bash web/build.sh`) on 127.0.0.1: the sandbox in a browser.
    Serve(args::Serve),
    /// Measure simulation speed on the paper's ellipse (60 s); use a release build.
    #[command(allow_negative_numbers = true)]
    Bench(args::Bench),
}

#[derive(Clone, Copy, ValueEnum)]
enum PaperPlant {
    Analytic,
    Rapier,
    Both,
}

#[derive(Clone, Copy, ValueEnum)]
enum PlantArg {
    Analytic,
    Rapier,
}

fn parse_shard_arg(s: &str) -> Result<(usize, usize), String> {
    omnibot::sweep::parse_shard(s).map_err(|e| e.to_string())
}

fn positive_seconds(s: &str) -> Result<f64, String> {
    let v: f64 = s.parse().map_err(|_| format!("`{s}` is not a number"))?;
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(format!("must be a finite number of seconds > 0, got {s}"))
    }
}

/// An error and the exit code it deserves. The one rule: 2 when the input is wrong (a scene that
/// cannot be read or is invalid, a bad flag), 1 when the run or its output fails (a diverging
/// plant, a write error such as a full disk or a read-only directory, no graphics adapter, a GPU
/// error).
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

/// Builds the run, bounded in length unless `allow_long`.
fn new_sim(
    scene: &Scene,
    plant: Option<PlantArg>,
    duration: Option<f64>,
    allow_long: bool,
) -> Result<Sim, Failure> {
    let plant = plant_choice(plant);
    if allow_long {
        Sim::new_unbounded(scene, plant, duration)
    } else {
        Sim::new(scene, plant, duration)
    }
    .map_err(sim_failure)
}

/// Set by Ctrl-C (or SIGTERM) during `run` and `replay`, which then end as after a failure,
/// their files finished.
static INTERRUPTED: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// Whether the run was asked to stop.
fn interrupted() -> bool {
    INTERRUPTED.load(std::sync::atomic::Ordering::Relaxed)
}

/// Ctrl-C no longer kills the process at once: the loop sees it and finishes its files. A
/// second Ctrl-C kills it.
fn stop_on_interrupt() {
    let _ = ctrlc::set_handler(|| {
        if INTERRUPTED.swap(true, std::sync::atomic::Ordering::Relaxed) {
            std::process::exit(130);
        }
    });
}

fn main() -> ExitCode {
    if std::env::var_os("XDG_RUNTIME_DIR").is_none()
        && std::env::var_os("NODEVICE_SELECT").is_none()
    {
        // Headless: Mesa's Vulkan device-select layer would probe Wayland and print a warning with
        // "error:" in it. We choose the adapter ourselves, so the layer has nothing to add.
        // SAFETY: first thing in main, before any thread exists.
        unsafe { std::env::set_var("NODEVICE_SELECT", "1") };
    }
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Run(a) => {
            stop_on_interrupt();
            run::run(&a)
        }
        Command::Render(a) => render::render(
            &a.scene,
            &a.out,
            a.at,
            a.size,
            a.camera,
            a.plant,
            a.adapter.as_deref(),
            a.allow_long,
        ),
        Command::Check(a) => check::check(&a.scene, a.allow_long),
        Command::Serve(a) => serve::serve(&a.dir, a.port),
        Command::Agree(a) => agree::agree(&a.scene, a.duration, a.json),
        Command::Drive(a) => drive::drive(a),
        Command::Replay(a) => {
            if !a.window {
                stop_on_interrupt();
            }
            replay::replay(a)
        }
        Command::Sweep(a) => sweep::sweep(
            &a.scene,
            &a.params,
            sweep::Options {
                runs_per_point: a.runs_per_point,
                seed: a.seed,
                monte_carlo: a.monte_carlo,
                allow_long: a.allow_long,
                shard: a.shard,
                metric: a.metric,
                plant: plant_choice(a.plant),
                jobs: a.jobs.map(|j| j as usize),
            },
            &a.out,
        ),
        Command::SweepMerge(a) => sweep::merge(&a.files, &a.metric, a.partial, &a.out),
        Command::Paper(a) => paper::paper(&a.out, a.plant, a.adapter.as_deref()),
        Command::Bench(a) if a.render => {
            bench::bench_render(a.json, a.runs as usize, a.adapter.as_deref())
        }
        Command::Bench(a) if a.snapshots => bench::bench_snapshots(a.json, a.runs as usize),
        Command::Bench(a) => bench::bench(a.json, a.runs as usize, a.only.as_deref()),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(f) => {
            eprintln!("error: {:#}", f.error);
            ExitCode::from(f.code)
        }
    }
}

fn plant_choice(plant: Option<PlantArg>) -> PlantChoice {
    match plant {
        None => PlantChoice::Scene,
        Some(PlantArg::Analytic) => PlantChoice::Analytic,
        Some(PlantArg::Rapier) => PlantChoice::Rapier,
    }
}
