//! `omnibot run`: simulate a scene, print each robot's figures, and write its files and pictures.

use crate::args::PictureArgs;
use crate::mcap_out::McapOut;
use crate::pictures::{self, FrameSeries, render_failure};
use crate::{Failure, bad_input, failed, new_sim, sim_failure};
use anyhow::Context;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use omnibot::metrics::Summary;
use omnibot::plots::RunPlots;
use omnibot::render::{RenderOptions, write_png};
use omnibot::scene::Scene;
use omnibot::sim::{Row, Sim};
use omnibot::telemetry::CsvWriter;
use std::io::{BufWriter, IsTerminal};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// Ticks between updates of the progress bar.
const PROGRESS_STEPS: u64 = 8192;

/// Files of `--out DIR`, written beside their final names and renamed into place when complete,
/// so that an interrupted or failed run never leaves a half-written file under a final name.
struct OutDir {
    dir: PathBuf,
    telemetry: CsvWriter<BufWriter<std::fs::File>>,
}

/// The files a run writes under their final names: a new run removes them first, so that a run
/// that fails leaves no earlier run's results beside its own partial telemetry.
const FINALS: [&str; 5] = [
    "telemetry.csv",
    "summary.json",
    "plots.png",
    "final.png",
    "run.gif",
];

/// Removes an earlier run's results from `dir` (its frames too).
fn remove_stale(dir: &Path) -> anyhow::Result<()> {
    let gone = |p: &Path| match std::fs::remove_file(p) {
        Err(e) if e.kind() != std::io::ErrorKind::NotFound => Err(anyhow::Error::new(e).context(
            format!("{}: cannot remove the earlier run's file", p.display()),
        )),
        _ => Ok(()),
    };
    for name in FINALS {
        gone(&dir.join(name))?;
        gone(&omnibot::files::partial_path(&dir.join(name)))?;
    }
    if let Ok(frames) = std::fs::read_dir(dir.join("frames")) {
        for f in frames.flatten() {
            let name = f.file_name().to_string_lossy().into_owned();
            if name.starts_with("frame-")
                && (name.ends_with(".png") || name.ends_with(".png.partial"))
            {
                gone(&f.path())?;
            }
        }
    }
    Ok(())
}

impl OutDir {
    fn create(dir: &Path, names: Vec<String>) -> Result<Self, Failure> {
        std::fs::create_dir_all(dir)
            .with_context(|| format!("{}: cannot create the output directory", dir.display()))
            .map_err(failed)?;
        remove_stale(dir).map_err(failed)?;
        let tmp = dir.join("telemetry.csv.partial");
        let file = std::fs::File::create(&tmp)
            .with_context(|| format!("{}: cannot write", tmp.display()))
            .map_err(failed)?;
        let telemetry = CsvWriter::new(BufWriter::new(file), names)
            .with_context(|| format!("{}: cannot write", tmp.display()))
            .map_err(failed)?;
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

/// The renderer, options and frame series of `run --out DIR`.
struct RunPictures {
    renderer: omnibot::render::Renderer,
    opts: RenderOptions,
    frames: Option<FrameSeries>,
}

/// What `run` and `replay` step: a scene's run, or a recorded session played back.
pub trait Runner {
    /// The run now.
    fn sim(&self) -> &Sim;
    /// Whether it is over.
    fn done(&self) -> bool;
    /// (steps done, steps in all), for the progress bar.
    fn progress(&self) -> (u64, u64);
    /// Simulated seconds the whole of it spans (frames are spread over it).
    fn span_s(&self) -> f64;
    /// Up to `steps` ticks, rows to `record`; the scene when one was loaded (the run began
    /// again on it).
    fn advance(
        &mut self,
        steps: u64,
        record: &mut dyn FnMut(&Row),
    ) -> Result<Option<Scene>, Failure>;
}

/// A scene's run, and the snapshot it is to write on the way.
struct SceneRun {
    sim: Sim,
    /// (tick, file) of `--snapshot-at`, until written.
    snapshot: Option<(u64, PathBuf)>,
}

impl Runner for SceneRun {
    fn sim(&self) -> &Sim {
        &self.sim
    }

    fn done(&self) -> bool {
        self.sim.is_done()
    }

    fn progress(&self) -> (u64, u64) {
        self.sim.progress()
    }

    fn span_s(&self) -> f64 {
        self.sim.duration_s()
    }

    fn advance(
        &mut self,
        steps: u64,
        record: &mut dyn FnMut(&Row),
    ) -> Result<Option<Scene>, Failure> {
        let now = self.sim.progress().0;
        let steps = match &self.snapshot {
            Some((at, _)) if *at >= now => steps.min(at - now),
            _ => steps,
        };
        if let Some((at, path)) = &self.snapshot
            && *at == now
        {
            let snap = self.sim.snapshot().map_err(failed)?;
            snap.write(path).map_err(failed)?;
            eprintln!(
                "run: wrote {} (t = {} s, {} bytes)",
                path.display(),
                snap.time_s(),
                snap.len()
            );
            self.snapshot = None;
            if steps == 0 {
                return Ok(None);
            }
        }
        self.sim.advance_by(steps, record).map_err(sim_failure)?;
        Ok(None)
    }
}

pub fn run(a: &crate::args::Run) -> Result<(), Failure> {
    let scene = Scene::load(&a.scene).map_err(bad_input)?;
    let mut sim = new_sim(&scene, a.plant, a.duration, a.allow_long)?;
    if let Some(path) = &a.restore {
        let snap = omnibot::sim::SimSnapshot::read(path).map_err(bad_input)?;
        sim.restore(&snap)
            .map_err(|e| bad_input(anyhow::anyhow!("{}: {e}", path.display())))?;
    }
    let snapshot = match (a.snapshot_at, &a.snapshot) {
        (Some(t), Some(path)) => {
            let step = (t / scene.dt_s).round() as u64;
            let (now, total) = sim.progress();
            if step >= total || step < now {
                return Err(bad_input(anyhow::anyhow!(
                    "--snapshot-at {t} s must be within the run: from {} s to before its end at {} s",
                    now as f64 * scene.dt_s,
                    sim.duration_s()
                )));
            }
            crate::pictures::check_writable(path)?;
            Some((step, path.clone()))
        }
        _ => None,
    };
    run_with(
        &mut SceneRun { sim, snapshot },
        scene,
        a.out.as_deref(),
        a.mcap.as_deref(),
        a.json,
        &a.pictures,
    )
}

/// Runs `runner` to its end: the figures on stdout, with `out` the files and pictures, with
/// `mcap` the MCAP log. Ctrl-C ends it as a failure does: what was simulated is kept.
pub fn run_with(
    runner: &mut dyn Runner,
    mut scene: Scene,
    out: Option<&Path>,
    mcap: Option<&Path>,
    json: bool,
    pics_args: &PictureArgs,
) -> Result<(), Failure> {
    let pics = pics_args;
    let sim = runner.sim();
    let mut log = match mcap {
        Some(p) => Some(McapOut::create(p, sim)?),
        None => None,
    };
    let names: Vec<String> = sim.robot_names().into_iter().map(String::from).collect();
    let mut out_dir = match out {
        Some(dir) => Some(OutDir::create(dir, names.clone())?),
        None => None,
    };
    let mut plots = out.map(|_| RunPlots::of_sim(sim, &scene));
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
                    runner.span_s(),
                    &sim.framing_view(),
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

    let bar =
        ProgressBar::with_draw_target(Some(runner.progress().1), ProgressDrawTarget::hidden());
    bar.set_style(
        ProgressStyle::with_template("{spinner} sim {msg} [{bar:30}] {percent}% eta {eta}")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    let show_bar = !json && std::io::stderr().is_terminal();
    let start = Instant::now();
    // Time spent drawing frames, kept out of the simulation's wall time.
    let mut picture_time = Duration::ZERO;
    let mut write_error: Option<std::io::Error> = None;
    loop {
        let dt_s = scene.dt_s;
        let sim = runner.sim();
        if let Some(RunPictures {
            renderer,
            opts,
            frames: Some(f),
        }) = pictures.as_mut()
            && f.due(sim.time_s(), dt_s)
        {
            let t0 = Instant::now();
            f.take(renderer, opts, &sim.view(), dt_s)?;
            picture_time += t0.elapsed();
        }
        if runner.done() {
            break;
        }
        // Runs that take frames go tick by tick; the rest to the next progress update at once
        // (robots that never meet run on every core then).
        let (done, _) = runner.progress();
        let steps = if matches!(
            pictures,
            Some(RunPictures {
                frames: Some(_),
                ..
            })
        ) {
            1
        } else {
            PROGRESS_STEPS - done % PROGRESS_STEPS
        };
        let steps = match log.as_mut() {
            Some(l) => l.before(runner.sim(), steps),
            None => steps,
        };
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
            if let Some(l) = log.as_mut() {
                l.rows.push(*row);
            }
        };
        let mut advanced = runner.advance(steps, &mut record);
        if let Some(l) = log.as_mut() {
            l.after(runner.sim());
        }
        let interrupted = advanced.is_ok() && crate::interrupted();
        if interrupted {
            advanced = Err(Failure {
                code: 130,
                error: anyhow::anyhow!("interrupted at t = {:.3} s", runner.sim().time_s()),
            });
        }
        if let Err(mut failure) = advanced {
            bar.finish_and_clear();
            // What was simulated is kept, whole: it shows how the run went (wrong).
            let mut kept = Vec::new();
            if let Some(l) = log.take() {
                kept.push(match l.finish() {
                    Ok(wrote) => format!("the MCAP log of what was simulated is {wrote}"),
                    Err(w) => format!("{:#}", w.error),
                });
            }
            if let Some(o) = out_dir {
                let partial = o.dir.join("telemetry.csv.partial");
                let until = if interrupted { "here" } else { "the failure" };
                kept.push(match o.telemetry.finish() {
                    Ok(_) => format!("telemetry up to {until} is kept in {}", partial.display()),
                    Err(w) => format!("writing {} failed too: {w}", partial.display()),
                });
            }
            if !kept.is_empty() {
                failure.error = anyhow::anyhow!("{:#}; {}", failure.error, kept.join("; "));
            }
            return Err(failure);
        }
        if let Ok(Some(loaded)) = advanced {
            // Another scene: its robots from here on.
            let sim = runner.sim();
            if let Some(l) = log.as_mut() {
                l.loaded(sim)?;
            }
            if plots.is_some() {
                plots = Some(RunPlots::of_sim(sim, &loaded));
            }
            if let Some(o) = out_dir.as_mut() {
                o.telemetry
                    .set_names(sim.robot_names().into_iter().map(String::from).collect());
            }
            scene = loaded;
        }
        let (done, _) = runner.progress();
        let sim = runner.sim();
        if done % PROGRESS_STEPS == 0 {
            // Only runs that last longer than a second get a bar.
            if show_bar && bar.is_hidden() && start.elapsed() > Duration::from_secs(1) {
                bar.set_draw_target(ProgressDrawTarget::stderr());
            }
            bar.set_position(done);
            bar.set_message(format!("t = {:.1} s", sim.time_s()));
        }
    }
    bar.finish_and_clear();
    // The log is finished first: whole even when the telemetry could not be written.
    let mcap_wrote = match log {
        Some(l) => Some(l.finish()?),
        None => None,
    };
    if let Some(e) = write_error {
        return Err(failed(
            anyhow::Error::new(e).context("cannot write telemetry"),
        ));
    }
    let sim = runner.sim();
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
            // With a frame series, final.png is its last frame: the same framing.
            let snap = sim.view();
            let img = match &pics.frames {
                Some(f) => pics.renderer.render_framed(&snap, &pics.opts, f.bounds()),
                None => pics.renderer.render(&snap, &pics.opts),
            }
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
        let mut list: Vec<String> = match out {
            Some(dir) => wrote
                .iter()
                .map(|w| format!("{}/{w}", dir.display()))
                .collect(),
            None => Vec::new(),
        };
        list.extend(mcap_wrote);
        if !list.is_empty() {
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
