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
mod bench;
mod check;
mod drive;
mod paper;
mod pictures;
mod render;
mod run;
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
use pictures::{CameraArg, non_negative_seconds, parse_size};
use std::path::PathBuf;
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
    Run {
        /// Scene file (RON), e.g. assets/scenes/paper-ellipse.ron.
        scene: PathBuf,
        /// Write telemetry.csv, summary.json, plots.png and final.png into this directory
        /// (created if needed).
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
        /// Run even when it is over a billion steps or estimated to take over an hour.
        #[arg(long)]
        allow_long: bool,
        #[command(flatten)]
        pictures: PictureArgs,
    },
    /// Simulate a scene up to a time and draw that instant into a PNG.
    #[command(allow_negative_numbers = true)]
    Render {
        /// Scene file (RON).
        scene: PathBuf,
        /// The PNG to write.
        #[arg(long)]
        out: PathBuf,
        /// Simulated time of the picture (s); the scene's end if not given.
        #[arg(long, value_parser = non_negative_seconds, allow_negative_numbers = true)]
        at: Option<f64>,
        /// Image size in pixels.
        #[arg(long, value_parser = parse_size, default_value = "1280x720")]
        size: (u32, u32),
        /// Camera.
        #[arg(long, value_enum, default_value = "top")]
        camera: CameraArg,
        /// Plant to run on, instead of the scene's.
        #[arg(long, value_enum)]
        plant: Option<PlantArg>,
        /// Graphics adapter: a part of its name (e.g. llvmpipe, vulkan, nvidia) or `software`;
        /// by default a real GPU when there is one, else a software one.
        #[arg(long)]
        adapter: Option<String>,
        /// Simulate even when it is over a billion steps or estimated to take over an hour.
        #[arg(long)]
        allow_long: bool,
    },
    /// Run the paper's three experiments (§4) and write DIR/report.md with its figures.
    Paper {
        /// Output directory (created if needed).
        #[arg(long)]
        out: PathBuf,
        /// Which plants: the analytic model, Rapier (both wheel models), or all three.
        #[arg(long, value_enum, default_value = "both")]
        plant: PaperPlant,
        /// Graphics adapter (see `omnibot render --help`).
        #[arg(long)]
        adapter: Option<String>,
    },
    /// Sweep numeric scene fields over a grid (or Monte Carlo draws) on all cores; one JSON line per
    /// run in DIR/runs.jsonl and a heat map or curve in DIR/sweep.png.
    #[command(allow_negative_numbers = true)]
    Sweep {
        /// Scene file (RON), the base every run edits.
        scene: PathBuf,
        /// PATH=LO..HI:N, e.g. robots.0.params.mass_kg=20..80:8 or ground_mu=0.2..1:8; repeat
        /// for a grid over several (paths: field names, enum variants and list indices or *).
        #[arg(long = "param", required = true, value_name = "PATH=LO..HI:N")]
        params: Vec<String>,
        /// Runs per grid point (each with seed S + k).
        #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u64).range(1..))]
        runs_per_point: u64,
        /// Seed of the runs and of Monte Carlo draws.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Draw M points uniformly from the ranges instead of the grid (N is then ignored).
        #[arg(long, value_name = "M", value_parser = clap::value_parser!(u64).range(1..))]
        monte_carlo: Option<u64>,
        /// Run only share I of N (1-based), for job arrays; join the files with sweep-merge.
        #[arg(long, default_value = "1/1", value_parser = parse_shard_arg)]
        shard: (usize, usize),
        /// The robot figure to chart (the largest over the robots of a run).
        #[arg(long, default_value = "rms_position_error_last_half_m")]
        metric: String,
        /// Plant to run on, instead of the scene's.
        #[arg(long, value_enum)]
        plant: Option<PlantArg>,
        /// Worker threads (default: every core; at most 256).
        #[arg(long, value_parser = clap::value_parser!(u32).range(1..=i64::from(MAX_JOBS)))]
        jobs: Option<u32>,
        /// Runs that would take over an hour each are run anyway.
        #[arg(long)]
        allow_long: bool,
        /// Output directory (created if needed); a rerun of the same sweep skips the runs already
        /// in it, and a different sweep is refused.
        #[arg(long)]
        out: PathBuf,
    },
    /// Join the runs files of a sharded sweep into DIR/runs.jsonl and draw DIR/sweep.png.
    SweepMerge {
        /// The shards' runs files.
        #[arg(required = true)]
        files: Vec<PathBuf>,
        /// The robot figure to chart.
        #[arg(long, default_value = "rms_position_error_last_half_m")]
        metric: String,
        /// Merge even when runs are missing (the output says how many).
        #[arg(long)]
        partial: bool,
        /// Folder for the merged runs.jsonl and sweep.png (made if needed).
        #[arg(long)]
        out: PathBuf,
    },
    /// Open the interactive sandbox: click the floor to send the robot there, drive with W A S D.
    #[command(allow_negative_numbers = true)]
    Drive {
        /// Scene file (RON); the built-in playground if not given.
        scene: Option<PathBuf>,
        /// Plant to run on, instead of the scene's.
        #[arg(long, value_enum)]
        plant: Option<PlantArg>,
        /// Graphics adapter (see `omnibot render --help`).
        #[arg(long)]
        adapter: Option<String>,
        /// Window size in pixels.
        #[arg(long, value_parser = parse_size, default_value = "1280x720")]
        size: (u32, u32),
        /// Start in the top view (T toggles).
        #[arg(long)]
        top: bool,
        /// Write the session's state as JSON here when the window closes.
        #[arg(long)]
        state_file: Option<PathBuf>,
        /// Where F12 saves screenshots.
        #[arg(long, default_value = ".")]
        screenshot_dir: PathBuf,
        /// Close the window after this many seconds (wall clock), as Esc would: for scripted
        /// sessions and frame-rate measurements.
        #[arg(long, value_name = "SECONDS")]
        quit_after: Option<f64>,
    },
    /// Run a scene's robots open loop (their scene's voltage script, or default sines) on model (4)
    /// and on both Rapier wheel models, and print how far each Rapier plant's twist is from the model's.
    Agree {
        /// Scene file (RON).
        scene: PathBuf,
        /// Simulated seconds (default: the scene's duration, at most 10 s).
        #[arg(long, value_parser = positive_seconds)]
        duration: Option<f64>,
        /// Print the table as JSON on stdout and nothing else there.
        #[arg(long)]
        json: bool,
    },
    /// Parse and validate a scene without running it.
    Check {
        /// Scene file (RON) to check.
        scene: PathBuf,
        /// Accept a scene over a billion steps or estimated to take over an hour.
        #[arg(long)]
        allow_long: bool,
    },
    /// Measure simulation speed on the paper's ellipse (60 s); use a release build.
    #[command(allow_negative_numbers = true)]
    Bench {
        /// Print the results as JSON lines.
        #[arg(long)]
        json: bool,
        /// Timed runs per plant (after one warm-up; at most 1000).
        #[arg(long, default_value_t = 5, value_parser = clap::value_parser!(u32).range(1..=1000))]
        runs: u32,
        /// Measure the renderer instead: frame time at 1280x720 with the ellipse's full 60 s trail.
        #[arg(long)]
        render: bool,
        /// Graphics adapter for --render (see `omnibot render --help`); `software` by default.
        #[arg(long, requires = "render")]
        adapter: Option<String>,
        /// Only the row of this label, or if none has it, the rows whose label contains it
        /// (`analytic`, `rollers`, `x8`, ...).
        #[arg(long, value_name = "TEXT", conflicts_with = "render")]
        only: Option<String>,
    },
}

/// Pictures of `run --out DIR`.
#[derive(clap::Args)]
struct PictureArgs {
    /// Also write N frames evenly spaced over the run as DIR/frames/frame-NNNN.png (at most 10000).
    #[arg(long, value_name = "N", requires = "out", value_parser = clap::value_parser!(u32).range(1..=i64::from(MAX_FRAMES)))]
    frames: Option<u32>,
    /// Also write an animated DIR/run.gif (of the --frames frames, 60 if not given).
    #[arg(long, requires = "out")]
    gif: bool,
    /// Size of final.png and the frames.
    #[arg(long, value_parser = parse_size, default_value = "1280x720")]
    size: (u32, u32),
    /// Camera of final.png and the frames.
    #[arg(long, value_enum, default_value = "top")]
    camera: CameraArg,
    /// Graphics adapter (see `omnibot render --help`).
    #[arg(long)]
    adapter: Option<String>,
    /// Write no final.png (for machines with no graphics adapter); plots.png is still written.
    #[arg(long, conflicts_with_all = ["frames", "gif"])]
    no_render: bool,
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
        Command::Run {
            scene,
            out,
            json,
            duration,
            plant,
            allow_long,
            pictures,
        } => run::run(
            &scene,
            out.as_deref(),
            json,
            duration,
            plant,
            allow_long,
            &pictures,
        ),
        Command::Render {
            scene,
            out,
            at,
            size,
            camera,
            plant,
            adapter,
            allow_long,
        } => render::render(
            &scene,
            &out,
            at,
            size,
            camera,
            plant,
            adapter.as_deref(),
            allow_long,
        ),
        Command::Check { scene, allow_long } => check::check(&scene, allow_long),
        Command::Agree {
            scene,
            duration,
            json,
        } => agree::agree(&scene, duration, json),
        Command::Drive {
            scene,
            plant,
            adapter,
            size,
            top,
            state_file,
            screenshot_dir,
            quit_after,
        } => drive::drive(drive::DriveArgs {
            scene,
            plant,
            adapter,
            size,
            top,
            state_file,
            screenshot_dir,
            quit_after_s: quit_after,
        }),
        Command::Sweep {
            scene,
            params,
            runs_per_point,
            seed,
            monte_carlo,
            shard,
            metric,
            plant,
            jobs,
            allow_long,
            out,
        } => sweep::sweep(
            &scene,
            &params,
            sweep::Options {
                runs_per_point,
                seed,
                monte_carlo,
                allow_long,
                shard,
                metric,
                plant: plant_choice(plant),
                jobs: jobs.map(|j| j as usize),
            },
            &out,
        ),
        Command::SweepMerge {
            files,
            metric,
            partial,
            out,
        } => sweep::merge(&files, &metric, partial, &out),
        Command::Paper {
            out,
            plant,
            adapter,
        } => paper::paper(&out, plant, adapter.as_deref()),
        Command::Bench {
            json,
            runs,
            render: true,
            adapter,
            ..
        } => bench::bench_render(json, runs as usize, adapter.as_deref()),
        Command::Bench {
            json, runs, only, ..
        } => bench::bench(json, runs as usize, only.as_deref()),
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
