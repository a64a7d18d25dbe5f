//! The command line: one argument struct per subcommand, read by clap and handed whole to the
//! subcommand's file.

use crate::pictures::{CameraArg, non_negative_seconds, parse_size};
use crate::{MAX_FRAMES, MAX_JOBS, PaperPlant, PlantArg, parse_shard_arg, positive_seconds};
use std::path::PathBuf;

/// The arguments of `omnibot run`.
#[derive(clap::Args)]
pub struct Run {
    /// Scene file (RON), e.g. assets/scenes/paper-ellipse.ron.
    pub scene: PathBuf,
    /// Write telemetry.csv, summary.json, plots.png and final.png into this directory
    /// (created if needed).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Print the summary as JSON on stdout and nothing else there.
    #[arg(long)]
    pub json: bool,
    /// Simulated seconds, instead of the scene's duration.
    #[arg(long, value_parser = positive_seconds)]
    pub duration: Option<f64>,
    /// Plant to run on, instead of the scene's.
    #[arg(long, value_enum)]
    pub plant: Option<PlantArg>,
    /// Run even when it is over a billion steps or estimated to take over an hour.
    #[arg(long)]
    pub allow_long: bool,
    /// Write a snapshot of the run as it is at this simulated time into --snapshot FILE (the run
    /// goes on): everything that decides the rest of it.
    #[arg(long, value_name = "SECONDS", requires = "snapshot", value_parser = non_negative_seconds)]
    pub snapshot_at: Option<f64>,
    /// The file --snapshot-at writes.
    #[arg(long, value_name = "FILE", requires = "snapshot_at")]
    pub snapshot: Option<PathBuf>,
    /// Go on from this snapshot (of a run of the same scene on the same plant) instead of from
    /// the start: the rest of the run, bit for bit as the run it was taken from.
    #[arg(long, value_name = "FILE", conflicts_with = "duration")]
    pub restore: Option<PathBuf>,
    /// Also write the run as an MCAP log of Foxglove's messages (transforms, the scene, paths,
    /// each robot's telemetry at the record rate), for Foxglove and the Rerun viewer.
    #[arg(long, value_name = "FILE")]
    pub mcap: Option<PathBuf>,
    #[command(flatten)]
    pub pictures: PictureArgs,
}

/// The arguments of `omnibot render`.
#[derive(clap::Args)]
pub struct Render {
    /// Scene file (RON).
    pub scene: PathBuf,
    /// The PNG to write.
    #[arg(long)]
    pub out: PathBuf,
    /// Simulated time of the picture (s); the scene's end if not given.
    #[arg(long, value_parser = non_negative_seconds, allow_negative_numbers = true)]
    pub at: Option<f64>,
    /// Image size in pixels.
    #[arg(long, value_parser = parse_size, default_value = "1280x720")]
    pub size: (u32, u32),
    /// Camera.
    #[arg(long, value_enum, default_value = "top")]
    pub camera: CameraArg,
    /// Plant to run on, instead of the scene's.
    #[arg(long, value_enum)]
    pub plant: Option<PlantArg>,
    /// Graphics adapter: a part of its name (e.g. llvmpipe, vulkan, nvidia) or `software`;
    /// by default a real GPU when there is one, else a software one.
    #[arg(long)]
    pub adapter: Option<String>,
    /// Simulate even when it is over a billion steps or estimated to take over an hour.
    #[arg(long)]
    pub allow_long: bool,
}

/// The arguments of `omnibot paper`.
#[derive(clap::Args)]
pub struct Paper {
    /// Output directory (created if needed).
    #[arg(long)]
    pub out: PathBuf,
    /// Which plants: the analytic model, Rapier (both wheel models), or all three.
    #[arg(long, value_enum, default_value = "both")]
    pub plant: PaperPlant,
    /// Graphics adapter (see `omnibot render --help`).
    #[arg(long)]
    pub adapter: Option<String>,
}

/// The arguments of `omnibot sweep`.
#[derive(clap::Args)]
pub struct Sweep {
    /// Scene file (RON), the base every run edits.
    pub scene: PathBuf,
    /// PATH=LO..HI:N, e.g. robots.0.params.mass_kg=20..80:8 or ground_mu=0.2..1:8; repeat
    /// for a grid over several (paths: field names, enum variants and list indices or *).
    #[arg(long = "param", required = true, value_name = "PATH=LO..HI:N")]
    pub params: Vec<String>,
    /// Runs per grid point (each with seed S + k).
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u64).range(1..))]
    pub runs_per_point: u64,
    /// Seed of the runs and of Monte Carlo draws.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Draw M points uniformly from the ranges instead of the grid (N is then ignored).
    #[arg(long, value_name = "M", value_parser = clap::value_parser!(u64).range(1..))]
    pub monte_carlo: Option<u64>,
    /// Run only share I of N (1-based), for job arrays; join the files with sweep-merge.
    #[arg(long, default_value = "1/1", value_parser = parse_shard_arg)]
    pub shard: (usize, usize),
    /// The robot figure to chart (the largest over the robots of a run).
    #[arg(long, default_value = "rms_position_error_last_half_m")]
    pub metric: String,
    /// Plant to run on, instead of the scene's.
    #[arg(long, value_enum)]
    pub plant: Option<PlantArg>,
    /// Worker threads (default: every core; at most 256).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=i64::from(MAX_JOBS)))]
    pub jobs: Option<u32>,
    /// Runs that would take over an hour each are run anyway.
    #[arg(long)]
    pub allow_long: bool,
    /// Output directory (created if needed); a rerun of the same sweep skips the runs already
    /// in it, and a different sweep is refused.
    #[arg(long)]
    pub out: PathBuf,
}

/// The arguments of `omnibot sweep-merge`.
#[derive(clap::Args)]
pub struct SweepMerge {
    /// The shards' runs files.
    #[arg(required = true)]
    pub files: Vec<PathBuf>,
    /// The robot figure to chart.
    #[arg(long, default_value = "rms_position_error_last_half_m")]
    pub metric: String,
    /// Merge even when runs are missing (the output says how many).
    #[arg(long)]
    pub partial: bool,
    /// Folder for the merged runs.jsonl and sweep.png (made if needed).
    #[arg(long)]
    pub out: PathBuf,
}

/// The arguments of `omnibot drive`.
#[derive(clap::Args)]
pub struct Drive {
    /// Scene file (RON); the built-in playground if not given.
    pub scene: Option<PathBuf>,
    /// Plant to run on, instead of the scene's.
    #[arg(long, value_enum)]
    pub plant: Option<PlantArg>,
    /// Graphics adapter (see `omnibot render --help`).
    #[arg(long)]
    pub adapter: Option<String>,
    /// Window size in pixels.
    #[arg(long, value_parser = parse_size, default_value = "1280x720")]
    pub size: (u32, u32),
    /// Start in the top view (T toggles).
    #[arg(long)]
    pub top: bool,
    /// Write the session's state as JSON here when the window closes.
    #[arg(long)]
    pub state_file: Option<PathBuf>,
    /// Where F12 saves screenshots.
    #[arg(long, default_value = ".")]
    pub screenshot_dir: PathBuf,
    /// Close the window after this many seconds (wall clock), as Esc would: for scripted
    /// sessions and frame-rate measurements.
    #[arg(long, value_name = "SECONDS")]
    pub quit_after: Option<f64>,
    /// Record the session (every goal, key, payload, panel change, reset, pause and branch at
    /// its tick) into FILE when the window closes; `omnibot replay FILE` plays it back.
    #[arg(long, value_name = "FILE")]
    pub record: Option<PathBuf>,
    /// Write the session's telemetry into FILE (as `run --out` writes telemetry.csv) when the
    /// window closes.
    #[arg(long, value_name = "FILE")]
    pub telemetry: Option<PathBuf>,
}

/// The arguments of `omnibot replay`.
#[derive(clap::Args)]
pub struct Replay {
    /// A recording of `omnibot drive --record FILE` (or F9 in the window).
    pub recording: PathBuf,
    /// Write telemetry.csv, summary.json, plots.png and final.png into this directory, as
    /// `run --out` does.
    #[arg(long, value_name = "DIR", conflicts_with = "window")]
    pub out: Option<PathBuf>,
    /// Print the figures as JSON.
    #[arg(long, conflicts_with = "window")]
    pub json: bool,
    /// Also write the session as an MCAP log, as `run --mcap` does.
    #[arg(long, value_name = "FILE", conflicts_with = "window")]
    pub mcap: Option<PathBuf>,
    #[command(flatten)]
    pub pictures: PictureArgs,
    /// Play it in the window instead (its size --size, its adapter --adapter), with the
    /// timeline: pause, look back, and B to take over from the instant shown.
    #[arg(long)]
    pub window: bool,
    /// Write the session's state as JSON here when the window closes (with --window).
    #[arg(long, requires = "window")]
    pub state_file: Option<PathBuf>,
    /// Where F12 saves screenshots (with --window).
    #[arg(long, requires = "window", default_value = ".")]
    pub screenshot_dir: PathBuf,
    /// Close the window after this many seconds (wall clock), with --window.
    #[arg(long, value_name = "SECONDS", requires = "window")]
    pub quit_after: Option<f64>,
}

/// The arguments of `omnibot agree`.
#[derive(clap::Args)]
pub struct Agree {
    /// Scene file (RON).
    pub scene: PathBuf,
    /// Simulated seconds (default: the scene's duration, at most 10 s).
    #[arg(long, value_parser = positive_seconds)]
    pub duration: Option<f64>,
    /// Print the table as JSON on stdout and nothing else there.
    #[arg(long)]
    pub json: bool,
}

/// The arguments of `omnibot check`.
#[derive(clap::Args)]
pub struct Check {
    /// Scene file (RON) to check.
    pub scene: PathBuf,
    /// Accept a scene over a billion steps or estimated to take over an hour.
    #[arg(long)]
    pub allow_long: bool,
}

/// The arguments of `omnibot serve`.
#[derive(clap::Args)]
pub struct Serve {
    /// The web page's folder, as `bash web/build.sh` writes it.
    #[arg(default_value = "target/web-page")]
    pub dir: PathBuf,
    /// Port on 127.0.0.1 (0: any free one, printed).
    #[arg(long, default_value_t = 8000)]
    pub port: u16,
}

/// The arguments of `omnibot bench`.
#[derive(clap::Args)]
pub struct Bench {
    /// Print the results as JSON lines.
    #[arg(long)]
    pub json: bool,
    /// Timed runs per plant (after one warm-up; at most 1000).
    #[arg(long, default_value_t = 5, value_parser = clap::value_parser!(u32).range(1..=1000))]
    pub runs: u32,
    /// Measure the renderer instead: frame time at 1280x720 with the ellipse's full 60 s trail.
    #[arg(long)]
    pub render: bool,
    /// Measure snapshots instead: their size and the time to take and restore one, per plant.
    #[arg(long, conflicts_with_all = ["render", "only"])]
    pub snapshots: bool,
    /// Graphics adapter for --render (see `omnibot render --help`); `software` by default.
    #[arg(long, requires = "render")]
    pub adapter: Option<String>,
    /// Only the row of this label, or if none has it, the rows whose label contains it
    /// (`analytic`, `rollers`, `x8`, ...).
    #[arg(long, value_name = "TEXT", conflicts_with = "render")]
    pub only: Option<String>,
}

/// Pictures of `run --out DIR`.
#[derive(clap::Args)]
pub struct PictureArgs {
    /// Also write N frames evenly spaced over the run as DIR/frames/frame-NNNN.png (at most 10000).
    #[arg(long, value_name = "N", requires = "out", value_parser = clap::value_parser!(u32).range(1..=i64::from(MAX_FRAMES)))]
    pub frames: Option<u32>,
    /// Also write an animated DIR/run.gif (of the --frames frames, 60 if not given).
    #[arg(long, requires = "out")]
    pub gif: bool,
    /// Size of final.png and the frames.
    #[arg(long, value_parser = parse_size, default_value = "1280x720")]
    pub size: (u32, u32),
    /// Camera of final.png and the frames.
    #[arg(long, value_enum, default_value = "top")]
    pub camera: CameraArg,
    /// Graphics adapter (see `omnibot render --help`).
    #[arg(long)]
    pub adapter: Option<String>,
    /// Write no final.png (for machines with no graphics adapter); plots.png is still written.
    #[arg(long, conflicts_with_all = ["frames", "gif"])]
    pub no_render: bool,
}
