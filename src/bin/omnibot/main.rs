//! The `omnibot` command line: run a scene and report its figures and pictures, render one frame,
//! check a scene, benchmark.

/// `println!` that ends the program quietly when stdout is closed (`omnibot run .. | head`)
/// instead of panicking; the status is 141, as a process killed by SIGPIPE reports.
macro_rules! outln {
    ($($arg:tt)*) => {
        $crate::write_out(format_args!($($arg)*))
    };
}

mod pictures;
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

use anyhow::Context;
use clap::{Parser, Subcommand, ValueEnum};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use omnibot::metrics::Summary;
use omnibot::plots::RunPlots;
use omnibot::render::{RenderOptions, write_png};
use omnibot::scene::Scene;
use omnibot::sim::{PlantChoice, Sim, SimError};
use omnibot::telemetry::CsvWriter;
use pictures::{CameraArg, FrameSeries, non_negative_seconds, parse_size, render_failure};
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
        #[command(flatten)]
        pictures: PictureArgs,
    },
    /// Simulate a scene up to a time and draw that instant into a PNG.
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
    Sweep {
        /// Scene file (RON), the base every run edits.
        scene: PathBuf,
        /// PATH=LO..HI:N, e.g. robots.0.params.mass_kg=20..80:8 or ground_mu=0.2..1:8; repeat
        /// for a grid over several (paths: field names, enum variants and list indices or *).
        #[arg(long = "param", required = true, value_name = "PATH=LO..HI:N")]
        params: Vec<String>,
        /// Runs per grid point (each with seed S + k).
        #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..))]
        runs_per_point: u32,
        /// Seed of the runs and of Monte Carlo draws.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Draw M points uniformly from the ranges instead of the grid (N is then ignored).
        #[arg(long, value_name = "M", value_parser = clap::value_parser!(u32).range(1..))]
        monte_carlo: Option<u32>,
        /// Run only share I of N (1-based), for job arrays; join the files with sweep-merge.
        #[arg(long, default_value = "1/1", value_parser = parse_shard_arg)]
        shard: (usize, usize),
        /// The robot figure to chart (the largest over the robots of a run).
        #[arg(long, default_value = "rms_position_error_last_half_m")]
        metric: String,
        /// Plant to run on, instead of the scene's.
        #[arg(long, value_enum)]
        plant: Option<PlantArg>,
        /// Worker threads (default: every core).
        #[arg(long, value_parser = clap::value_parser!(u32).range(1..))]
        jobs: Option<u32>,
        /// Output directory (created if needed); a rerun skips the runs already in it.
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
        #[arg(long)]
        out: PathBuf,
    },
    /// Open the interactive sandbox: click the floor to send the robot there, drive with W A S D.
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
        /// Measure the renderer instead: frame time at 1280x720 with the ellipse's full 60 s trail.
        #[arg(long)]
        render: bool,
        /// Graphics adapter for --render (see `omnibot render --help`); `software` by default.
        #[arg(long, requires = "render")]
        adapter: Option<String>,
    },
}

/// Pictures of `run --out DIR`.
#[derive(clap::Args)]
struct PictureArgs {
    /// Also write N frames evenly spaced over the run as DIR/frames/frame-NNNN.png.
    #[arg(long, value_name = "N", requires = "out", value_parser = clap::value_parser!(u32).range(1..))]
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
            pictures,
        } => run(&scene, out.as_deref(), json, duration, plant, &pictures),
        Command::Render {
            scene,
            out,
            at,
            size,
            camera,
            plant,
            adapter,
        } => render(&scene, &out, at, size, camera, plant, adapter.as_deref()),
        Command::Check { scene } => check(&scene),
        Command::Drive {
            scene,
            plant,
            adapter,
            size,
            top,
            state_file,
            screenshot_dir,
        } => drive(
            scene.as_deref(),
            plant,
            adapter.as_deref(),
            size,
            top,
            state_file,
            screenshot_dir,
        ),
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
            out,
        } => sweep::sweep(
            &scene,
            &params,
            sweep::Options {
                runs_per_point: runs_per_point as usize,
                seed,
                monte_carlo: monte_carlo.map(|m| m as usize),
                shard,
                metric,
                plant: plant_choice(plant),
                jobs: jobs.map(|j| j as usize),
            },
            &out,
        ),
        Command::SweepMerge { files, metric, out } => sweep::merge(&files, &metric, &out),
        Command::Paper {
            out,
            plant,
            adapter,
        } => paper(&out, plant, adapter.as_deref()),
        Command::Bench {
            json,
            runs,
            render: true,
            adapter,
        } => bench_render(json, runs as usize, adapter.as_deref()),
        Command::Bench { json, runs, .. } => bench(json, runs as usize),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(f) => {
            eprintln!("error: {:#}", f.error);
            ExitCode::from(f.code)
        }
    }
}

fn render(
    path: &Path,
    out: &Path,
    at: Option<f64>,
    size: (u32, u32),
    camera: CameraArg,
    plant: Option<PlantArg>,
    adapter: Option<&str>,
) -> Result<(), Failure> {
    let scene = Scene::load(path).map_err(bad_input)?;
    let mut sim = Sim::new(&scene, plant_choice(plant), None).map_err(sim_failure)?;
    let end_s = sim.duration_s();
    let at_s = at.unwrap_or(end_s);
    if at_s > end_s + 0.5 * scene.dt_s {
        return Err(bad_input(anyhow::anyhow!(
            "--at {at_s} s is past the end of {} ({end_s} s)",
            path.display()
        )));
    }
    let opts = RenderOptions {
        width: size.0,
        height: size.1,
        camera: camera.into(),
    };
    let mut renderer = pictures::renderer(adapter, &opts)?;
    pictures::check_writable(out)?;
    while !sim.is_done() && sim.time_s() + 0.5 * scene.dt_s < at_s {
        sim.advance(&mut |_| {}).map_err(sim_failure)?;
    }
    let snap = sim.snapshot();
    let img = renderer.render(&snap, &opts).map_err(render_failure)?;
    write_png(&img, out).map_err(render_failure)?;
    outln!(
        "wrote {} ({}x{}, t = {:.3} s)",
        out.display(),
        size.0,
        size.1,
        snap.t_s
    );
    Ok(())
}

fn paper(out: &Path, plant: PaperPlant, adapter: Option<&str>) -> Result<(), Failure> {
    use omnibot::report::PlantKind;
    let kinds = match plant {
        PaperPlant::Analytic => vec![PlantKind::Analytic],
        PaperPlant::Rapier => vec![PlantKind::Contact, PlantKind::Rollers],
        PaperPlant::Both => vec![PlantKind::Analytic, PlantKind::Contact, PlantKind::Rollers],
    };
    let mut renderer = pictures::renderer(adapter, &RenderOptions::default())?;
    std::fs::create_dir_all(out)
        .with_context(|| format!("{}: cannot create the output directory", out.display()))
        .map_err(bad_input)?;
    pictures::check_writable(&out.join("report.md"))?;
    let start = Instant::now();
    let total = 8 * kinds.len() + 3 * kinds.len();
    let bar = ProgressBar::with_draw_target(Some(total as u64), ProgressDrawTarget::hidden());
    if std::io::stderr().is_terminal() {
        bar.set_draw_target(ProgressDrawTarget::stderr());
    }
    bar.set_style(
        ProgressStyle::with_template("{spinner} paper [{bar:30}] {pos}/{len} {msg} eta {eta}")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    let progress = |msg: &str| {
        bar.inc(1);
        bar.set_message(msg.to_string());
    };
    let path = omnibot::report::write_report(out, &kinds, &mut renderer, &progress).map_err(
        |e| match e {
            omnibot::report::ReportError::Render(r) => render_failure(r),
            other => failed(other),
        },
    )?;
    bar.finish_and_clear();
    outln!(
        "wrote {} and its figures in {:.1} s",
        path.display(),
        start.elapsed().as_secs_f64()
    );
    Ok(())
}

fn drive(
    scene: Option<&Path>,
    plant: Option<PlantArg>,
    adapter: Option<&str>,
    size: (u32, u32),
    top: bool,
    state_file: Option<PathBuf>,
    screenshot_dir: PathBuf,
) -> Result<(), Failure> {
    use omnibot::app::{AppError, DriveOptions, HELP};
    let scene = match scene {
        Some(p) => Some(Scene::load(p).map_err(bad_input)?),
        None => None,
    };
    if let Some(p) = &state_file {
        pictures::check_writable(p)?;
    }
    eprintln!("{HELP}");
    omnibot::app::drive(DriveOptions {
        scene,
        plant: plant_choice(plant),
        adapter: pictures::adapter_choice(adapter),
        size,
        top,
        state_file,
        screenshot_dir,
    })
    .map_err(|e| match e {
        AppError::Window(_) | AppError::Scene(_) => bad_input(e),
        AppError::Render(r) => render_failure(r),
        AppError::Sim(s) => sim_failure(s),
        AppError::Write { .. } => failed(e),
    })
}

fn check(path: &Path) -> Result<(), Failure> {
    let scene = Scene::load(path).map_err(bad_input)?;
    // Building the run checks what only a built scene can show (references, controllers).
    Sim::new(&scene, PlantChoice::Scene, None).map_err(bad_input)?;
    outln!(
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

fn plant_choice(plant: Option<PlantArg>) -> PlantChoice {
    match plant {
        None => PlantChoice::Scene,
        Some(PlantArg::Analytic) => PlantChoice::Analytic,
        Some(PlantArg::Rapier) => PlantChoice::Rapier,
    }
}

/// The renderer, options and frame series of `run --out DIR`.
struct RunPictures {
    renderer: omnibot::render::Renderer,
    opts: RenderOptions,
    frames: Option<FrameSeries>,
}

fn run(
    path: &Path,
    out: Option<&Path>,
    json: bool,
    duration: Option<f64>,
    plant: Option<PlantArg>,
    pics_args: &PictureArgs,
) -> Result<(), Failure> {
    let pics = pics_args;
    let scene = Scene::load(path).map_err(bad_input)?;
    let mut sim = Sim::new(&scene, plant_choice(plant), duration).map_err(sim_failure)?;
    let names: Vec<String> = sim.robot_names().into_iter().map(String::from).collect();
    let mut out_dir = match out {
        Some(dir) => Some(OutDir::create(dir, names.clone())?),
        None => None,
    };
    let limits: Vec<f64> = sim
        .robot_params()
        .iter()
        .map(|p| p.voltage_limit_v)
        .collect();
    let mut plots = out.map(|_| RunPlots::new(&names, &limits));
    // The renderer comes up before the run, so that a missing adapter fails at once.
    let mut pictures = match out {
        Some(dir) if !pics.no_render => {
            let opts = RenderOptions {
                width: pics.size.0,
                height: pics.size.1,
                camera: pics.camera.into(),
            };
            let renderer =
                pictures::renderer(pics.adapter.as_deref(), &opts).map_err(|f| Failure {
                    code: f.code,
                    error: anyhow::anyhow!(
                        "{:#}; pass --no-render to run without final.png",
                        f.error
                    ),
                })?;
            let frames = if pics.frames.is_some() || pics.gif {
                Some(FrameSeries::new(
                    pics.frames.unwrap_or(60),
                    sim.duration_s(),
                    pics.frames.map(|_| dir.join("frames")),
                    pics.gif.then(|| dir.join("run.gif")).as_deref(),
                )?)
            } else {
                None
            };
            Some(RunPictures {
                renderer,
                opts,
                frames,
            })
        }
        _ => None,
    };

    let bar = ProgressBar::with_draw_target(Some(sim.progress().1), ProgressDrawTarget::hidden());
    bar.set_style(
        ProgressStyle::with_template("{spinner} sim {msg} [{bar:30}] {percent}% eta {eta}")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    let show_bar = !json && std::io::stderr().is_terminal();
    let start = Instant::now();
    // Time spent drawing frames, kept out of the simulation's wall time.
    let mut picture_time = Duration::ZERO;
    let dt_s = scene.dt_s;
    let mut write_error: Option<std::io::Error> = None;
    loop {
        if let Some(RunPictures {
            renderer,
            opts,
            frames: Some(f),
        }) = pictures.as_mut()
            && f.due(sim.time_s(), dt_s)
        {
            let t0 = Instant::now();
            f.take(renderer, opts, &sim.snapshot(), dt_s)?;
            picture_time += t0.elapsed();
        }
        if sim.is_done() {
            break;
        }
        let mut record = |row: &omnibot::sim::Row| {
            if let Some(p) = plots.as_mut() {
                p.record(row);
            }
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
    let summary = sim.summary(start.elapsed().saturating_sub(picture_time).as_secs_f64());
    let mut wrote: Vec<String> = vec!["telemetry.csv".into(), "summary.json".into()];
    if let Some(o) = out_dir {
        let dir = o.dir.clone();
        o.finish(&summary).map_err(failed)?;
        if let Some(p) = &plots {
            let title = format!("{} on the {} plant", summary.scene, summary.plant);
            p.write_png(&title, &dir.join("plots.png"))
                .map_err(failed)?;
            wrote.push("plots.png".into());
        }
        if let Some(mut pics) = pictures {
            let img = pics
                .renderer
                .render(&sim.snapshot(), &pics.opts)
                .map_err(render_failure)?;
            write_png(&img, &dir.join("final.png")).map_err(render_failure)?;
            wrote.push("final.png".into());
            if let Some(f) = pics.frames {
                let n = f.finish()?;
                if pics_args.frames.is_some() {
                    wrote.push(format!("frames/ ({n} PNGs)"));
                }
                if pics_args.gif {
                    wrote.push(format!("run.gif ({n} frames)"));
                }
            }
        }
    }
    if json {
        let text = serde_json::to_string_pretty(&summary).map_err(failed)?;
        outln!("{text}");
    } else {
        print_table(&summary);
        if let Some(dir) = out {
            let list: Vec<String> = wrote
                .iter()
                .map(|w| format!("{}/{w}", dir.display()))
                .collect();
            outln!("wrote {}", list.join(", "));
        }
    }
    Ok(())
}

fn opt(v: Option<f64>, scale: f64, prec: usize) -> String {
    v.map_or("—".into(), |x| format!("{:.*}", prec, x * scale))
}

fn print_table(s: &Summary) {
    outln!(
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
        outln!("{}", parts.join("  "));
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
            outln!(
                "  {}: rms error after its first event {} mm",
                r.name,
                opt(r.figures.rms_position_error_after_event_m, 1e3, 3)
            );
        }
    }
}

fn bench_render(json: bool, runs: usize, adapter: Option<&str>) -> Result<(), Failure> {
    let scene = Scene::parse(omnibot::bench::BENCH_SCENE, "paper-ellipse.ron (built in)")
        .map_err(failed)?;
    if cfg!(debug_assertions) && !json {
        eprintln!(
            "note: this is a debug build; run `cargo run --release -- bench --render` for figures worth reporting"
        );
    }
    let opts = RenderOptions::default();
    let mut renderer = pictures::renderer(Some(adapter.unwrap_or("software")), &opts)?;
    // At least 20 timed frames: one frame is quick, and its time varies more than a run's.
    let frames = (runs * 4).max(20);
    for camera in [CameraArg::Top, CameraArg::Orbit] {
        let r = omnibot::render::bench::bench_render(
            &mut renderer,
            &scene,
            camera.into(),
            opts.width,
            opts.height,
            frames,
        )
        .map_err(failed)?;
        if json {
            outln!("{}", serde_json::to_string(&r).map_err(failed)?);
        } else {
            outln!(
                "render {:<5} {}x{}, {} triangles, {} line segments, {}x MSAA: {:.2} ms/frame median of {} (min {:.2}, max {:.2}; geometry {:.2} ms), PNG encode {:.1} ms; adapter {}",
                r.camera,
                r.width,
                r.height,
                r.triangles,
                r.line_segments,
                r.msaa_samples,
                r.frame_ms,
                r.frames,
                r.min_frame_ms,
                r.max_frame_ms,
                r.geometry_ms,
                r.png_ms,
                r.adapter
            );
        }
    }
    Ok(())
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
    let rollers = scene.on_roller_wheels();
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
