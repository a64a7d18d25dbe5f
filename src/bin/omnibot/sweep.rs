//! `omnibot sweep` and `omnibot sweep-merge`: the CLI around `omnibot::sweep` — files, threads,
//! the progress bar, resuming.

use crate::{Failure, bad_input, failed};
use anyhow::Context;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use omnibot::plots::{SweepPoint, sweep_chart};
use omnibot::scene::Scene;
use omnibot::sim::PlantChoice;
use omnibot::sweep::{
    ParamRange, SweepError, SweepPlan, check_fingerprint, check_paths, metric_names, metric_of,
    read_lines, run_point, scene_tree, write_sorted,
};
use serde_json::Value;
use std::collections::BTreeMap;
use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::time::Instant;

pub struct Options {
    pub runs_per_point: u64,
    pub seed: u64,
    pub monte_carlo: Option<u64>,
    pub allow_long: bool,
    pub shard: (usize, usize),
    pub metric: String,
    pub plant: PlantChoice,
    pub jobs: Option<usize>,
}

fn sweep_failure(e: SweepError) -> Failure {
    match e {
        SweepError::Io { .. } => failed(e),
        _ => bad_input(e),
    }
}

/// Cuts `file` back to `len` bytes, its last whole line, after a failed append.
fn cut_back(file: &std::fs::File, len: u64) -> String {
    match file.set_len(len) {
        Ok(()) => format!("the file is cut back to its last whole line ({len} bytes)"),
        Err(e) => format!("cutting it back to its last whole line failed too: {e}"),
    }
}

fn check_metric(metric: &str) -> Result<(), Failure> {
    let names = metric_names();
    if names.iter().any(|n| n == metric) {
        Ok(())
    } else {
        Err(bad_input(anyhow::anyhow!(
            "--metric {metric}: not a robot figure; one of {}",
            names.join(", ")
        )))
    }
}

/// The chart of the lines at `path`'s directory, as sweep.png.
fn draw(lines: &BTreeMap<u64, String>, metric: &str, png: &Path) -> Result<(), Failure> {
    let mut names: Vec<String> = Vec::new();
    let mut points = Vec::new();
    for l in lines.values() {
        let v: Value = serde_json::from_str(l).map_err(failed)?;
        let params = v["params"].as_array().cloned().unwrap_or_default();
        if names.is_empty() {
            names = params
                .iter()
                .filter_map(|p| p[0].as_str().map(String::from))
                .collect();
        }
        points.push(SweepPoint {
            values: params.iter().filter_map(|p| p[1].as_f64()).collect(),
            metric: metric_of(&v, metric),
        });
    }
    if points.is_empty() {
        return Ok(());
    }
    sweep_chart(png, &names, metric, &points).map_err(failed)
}

pub fn sweep(scene_path: &Path, specs: &[String], o: Options, out: &Path) -> Result<(), Failure> {
    let scene = Scene::load(scene_path).map_err(bad_input)?;
    check_metric(&o.metric)?;
    let params: Vec<ParamRange> = specs
        .iter()
        .map(|s| ParamRange::parse(s))
        .collect::<Result<_, _>>()
        .map_err(sweep_failure)?;
    let base = scene_tree(&scene).map_err(sweep_failure)?;
    let plan = SweepPlan {
        params,
        runs_per_point: o.runs_per_point,
        seed: o.seed,
        monte_carlo: o.monte_carlo,
        shard: o.shard,
        plant: o.plant,
    };
    check_paths(&base, &plan).map_err(sweep_failure)?;
    plan.check_size().map_err(sweep_failure)?;
    let sweep_total = plan.total_runs().map_err(sweep_failure)?;
    let fingerprint = plan.fingerprint(&base);
    std::fs::create_dir_all(out)
        .with_context(|| format!("{}: cannot create the output directory", out.display()))
        .map_err(failed)?;
    let file = if plan.shard.1 == 1 {
        out.join("runs.jsonl")
    } else {
        out.join(format!(
            "runs-shard-{}-of-{}.jsonl",
            plan.shard.0, plan.shard.1
        ))
    };
    // Resume: keep the complete lines (a torn last one is dropped), skip their runs.
    let done = read_lines(&file).map_err(sweep_failure)?;
    check_fingerprint(&file, &done, &fingerprint).map_err(sweep_failure)?;
    write_sorted(&file, &done).map_err(sweep_failure)?;
    let mine = plan.my_runs();
    let total = mine.len();
    let pending: Vec<_> = mine
        .into_iter()
        .filter(|r| !done.contains_key(&r.run))
        .collect();
    let skipped = total - pending.len();

    let threads = o.jobs.unwrap_or_else(|| {
        std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1)
    });
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(failed)?;
    let bar = ProgressBar::with_draw_target(Some(total as u64), ProgressDrawTarget::hidden());
    // A terminal gets the bar; a log (CI, a pipe) a line per finished run instead.
    let lines_out = !std::io::stderr().is_terminal();
    if !lines_out {
        bar.set_draw_target(ProgressDrawTarget::stderr());
    }
    bar.set_style(
        ProgressStyle::with_template(
            "{spinner} sweep [{bar:30}] {pos}/{len} runs, eta {eta} {msg}",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar())
        .progress_chars("=> "),
    );
    bar.set_position(skipped as u64);
    let mut writer = std::fs::OpenOptions::new()
        .append(true)
        .open(&file)
        .with_context(|| format!("{}: cannot append", file.display()))
        .map_err(failed)?;
    // The length after the last whole line written, to cut a torn line off after a write error.
    let mut whole_len = writer
        .metadata()
        .with_context(|| format!("{}: cannot read", file.display()))
        .map_err(failed)?
        .len();
    let start = Instant::now();
    let (tx, rx) = std::sync::mpsc::channel::<Value>();
    let mut failed_runs = 0usize;
    let mut write_error = None;
    std::thread::scope(|s| {
        let plan = &plan;
        let base = &base;
        let pending = &pending;
        let fingerprint = fingerprint.as_str();
        let allow_long = o.allow_long;
        s.spawn(move || {
            pool.install(|| {
                use rayon::prelude::*;
                pending.par_iter().for_each_with(tx, |tx, spec| {
                    let _ = tx.send(run_point(
                        base,
                        plan,
                        spec,
                        fingerprint,
                        sweep_total,
                        allow_long,
                    ));
                });
            });
        });
        // Each finished run is one line, flushed at once: an interruption keeps all of them.
        for line in rx {
            if line.get("ok") != Some(&Value::Bool(true)) {
                failed_runs += 1;
            }
            if write_error.is_none() {
                let text = format!("{line}\n");
                match writer
                    .write_all(text.as_bytes())
                    .and_then(|_| writer.flush())
                {
                    Ok(()) => whole_len += text.len() as u64,
                    Err(e) => write_error = Some((e, cut_back(&writer, whole_len))),
                }
            }
            bar.inc(1);
            if lines_out {
                let ok = line.get("ok") == Some(&Value::Bool(true));
                let params: Vec<String> = line
                    .get("params")
                    .and_then(Value::as_array)
                    .into_iter()
                    .flatten()
                    .filter_map(|p| Some(format!("{} = {}", p.get(0)?.as_str()?, p.get(1)?)))
                    .collect();
                eprintln!(
                    "sweep: {}/{total} runs done: {}{}",
                    bar.position(),
                    params.join(", "),
                    if ok { "" } else { " failed" },
                );
            }
            bar.set_message(if failed_runs > 0 {
                format!("({failed_runs} failed)")
            } else {
                String::new()
            });
        }
    });
    bar.finish_and_clear();
    if let Some((e, cut)) = write_error {
        return Err(failed(anyhow::Error::new(e).context(format!(
            "{}: cannot write ({cut}; a rerun resumes from there)",
            file.display()
        ))));
    }
    let wall = start.elapsed().as_secs_f64();
    let lines = read_lines(&file).map_err(sweep_failure)?;
    write_sorted(&file, &lines).map_err(sweep_failure)?;
    let png = out.join("sweep.png");
    draw(&lines, &o.metric, &png)?;
    let ran = pending.len();
    outln!(
        "{} run(s) in {} ({} new, {} already there, {} failed): {:.1} s wall on {} thread(s), {:.2} runs/s, {:.2} runs/s per thread",
        total,
        file.display(),
        ran,
        skipped,
        failed_runs,
        wall,
        threads,
        ran as f64 / wall.max(1e-9),
        ran as f64 / wall.max(1e-9) / threads as f64
    );
    outln!("wrote {}", png.display());
    Ok(())
}

pub fn merge(files: &[PathBuf], metric: &str, partial: bool, out: &Path) -> Result<(), Failure> {
    check_metric(metric)?;
    let merged = omnibot::sweep::merge(files, partial).map_err(sweep_failure)?;
    let lines = merged.lines;
    std::fs::create_dir_all(out)
        .with_context(|| format!("{}: cannot create the output directory", out.display()))
        .map_err(failed)?;
    let file = out.join("runs.jsonl");
    write_sorted(&file, &lines).map_err(sweep_failure)?;
    let png = out.join("sweep.png");
    draw(&lines, metric, &png)?;
    outln!(
        "merged {} run(s) from {} file(s) into {}; wrote {}",
        lines.len(),
        files.len(),
        file.display(),
        png.display()
    );
    if merged.missing > 0 {
        outln!(
            "partial: {} of the sweep's {} runs are missing (--partial)",
            merged.missing,
            merged.total
        );
    }
    Ok(())
}
