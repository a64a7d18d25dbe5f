//! `omnibot paper`: the three experiments of the paper's §4 run on each chosen plant, written up as
//! DIR/report.md with its figures — the stabilization fan (Fig. 3), the heading for the π/2 goal
//! (Fig. 4), the line (Fig. 5), the ellipse (Fig. 6), the estimates — beside the paper-faithful law,
//! adaptive against fixed gains with and without a payload change, the plants side by side open loop
//! (`agree`), and a reading of which claims hold.
//!
//! Owns the experiment list and the report's wording; runs scenes through `sim`, draws with `plots`
//! and `render`. The scenes are compiled in, so the command works from any directory.

mod adaptation;
mod markdown;

use crate::metrics::{RobotSummary, Summary};
use crate::plots::{ChartLine, PlotError, RunPlots, line_chart};
use crate::render::{CameraView, RenderError, RenderOptions, Renderer, write_png};
use crate::scene::{Scene, SceneError};
use crate::sim::{PlantChoice, Sim, SimError};
use crate::snapshot::Snapshot;
use rayon::prelude::*;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// A plant and wheel model the report covers.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PlantKind {
    /// The analytic plant, model (4).
    Analytic,
    /// Rapier with `contact` wheels.
    Contact,
    /// Rapier with `rollers` wheels, at the roller model's step.
    Rollers,
}

impl PlantKind {
    /// Its name in the report's tables and figure file names: "analytic", "rapier-contact",
    /// "rapier-rollers".
    pub fn label(self) -> &'static str {
        match self {
            PlantKind::Analytic => "analytic",
            PlantKind::Contact => "rapier-contact",
            PlantKind::Rollers => "rapier-rollers",
        }
    }

    /// The scene as this plant runs it.
    fn prepare(self, scene: &Scene) -> (Scene, PlantChoice) {
        match self {
            PlantKind::Analytic => (scene.clone(), PlantChoice::Analytic),
            PlantKind::Contact => (scene.clone(), PlantChoice::Rapier),
            PlantKind::Rollers => (scene.on_roller_wheels(), PlantChoice::Scene),
        }
    }
}

/// Why the report could not be written.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// A built-in scene of an experiment does not load.
    #[error("built-in scene {0}")]
    Scene(#[from] SceneError),
    /// A rendered figure could not be drawn or written.
    #[error(transparent)]
    Render(#[from] RenderError),
    /// A plot could not be drawn or written.
    #[error(transparent)]
    Plot(#[from] PlotError),
    /// The report's folder or a file in it could not be written.
    #[error("{path}: cannot write: {reason}")]
    Write {
        /// The file or folder.
        path: PathBuf,
        /// What went wrong.
        reason: String,
    },
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Experiment {
    Stabilize,
    Line,
    Ellipse,
    StabilizeFaithful,
    LineFaithful,
    EllipseFaithful,
    Payload,
    NoPayload,
    Adaptation,
}

impl Experiment {
    const ALL: [Experiment; 9] = [
        Experiment::Stabilize,
        Experiment::Line,
        Experiment::Ellipse,
        Experiment::StabilizeFaithful,
        Experiment::LineFaithful,
        Experiment::EllipseFaithful,
        Experiment::Payload,
        Experiment::NoPayload,
        Experiment::Adaptation,
    ];

    fn scene(self) -> Result<Scene, SceneError> {
        if self == Experiment::Adaptation {
            return adaptation::scene();
        }
        let (text, name) = match self {
            Experiment::Stabilize => (
                include_str!("../../assets/scenes/paper-stabilize.ron"),
                "paper-stabilize.ron",
            ),
            Experiment::Line => (
                include_str!("../../assets/scenes/paper-line.ron"),
                "paper-line.ron",
            ),
            Experiment::Ellipse => (
                include_str!("../../assets/scenes/paper-ellipse.ron"),
                "paper-ellipse.ron",
            ),
            Experiment::StabilizeFaithful => (
                include_str!("../../assets/scenes/paper-stabilize-faithful.ron"),
                "paper-stabilize-faithful.ron",
            ),
            Experiment::LineFaithful => (
                include_str!("../../assets/scenes/paper-line-faithful.ron"),
                "paper-line-faithful.ron",
            ),
            Experiment::EllipseFaithful => (
                include_str!("../../assets/scenes/paper-ellipse-faithful.ron"),
                "paper-ellipse-faithful.ron",
            ),
            Experiment::Payload | Experiment::NoPayload | Experiment::Adaptation => (
                include_str!("../../assets/scenes/payload-change.ron"),
                "payload-change.ron",
            ),
        };
        let mut scene = Scene::parse(text, name)?;
        if self == Experiment::NoPayload {
            scene.events.clear();
        }
        if matches!(self, Experiment::Payload | Experiment::NoPayload) {
            // Two robots on one path: on rigid bodies they would shove each other off it.
            scene.robots_collide = false;
        }
        Ok(scene)
    }

    fn label(self) -> &'static str {
        match self {
            Experiment::Stabilize => "stabilization (§4.2)",
            Experiment::Line => "line (§4.3)",
            Experiment::Ellipse => "ellipse (§4.4)",
            Experiment::StabilizeFaithful => "stabilization, law as printed",
            Experiment::LineFaithful => "line, law as printed",
            Experiment::EllipseFaithful => "ellipse, law as printed",
            Experiment::Payload => "ellipse, 35 → 55 kg at 10 s",
            Experiment::NoPayload => "ellipse, no payload",
            Experiment::Adaptation => "adaptation, 35 → 55 kg at 60 s",
        }
    }
}

/// What one run left behind.
struct Run {
    summary: Summary,
    plots: RunPlots,
    /// (t, θ, θ_r) of the robot heading for π/2 (stabilization only).
    heading: Vec<(f64, f64, f64)>,
    snapshot: Snapshot,
    /// Each robot's estimates and error (the adaptation experiment only).
    traces: Vec<adaptation::Trace>,
}

struct Outcome {
    exp: Experiment,
    kind: PlantKind,
    run: Result<Run, String>,
}

/// The robot of the stabilization scene that goes to the π/2 goal (Fig. 4).
const HEADING_ROBOT: usize = 2;

fn run_one(exp: Experiment, kind: PlantKind, scene: &Scene) -> Outcome {
    let (scene, choice) = kind.prepare(scene);
    let run = (|| -> Result<Run, SimError> {
        let mut sim = Sim::new(&scene, choice, None)?;
        let names: Vec<String> = sim.robot_names().into_iter().map(String::from).collect();
        let mut plots = RunPlots::of_sim(&sim, &scene);
        let mut heading = Vec::new();
        let mut traces = Vec::new();
        let start = std::time::Instant::now();
        sim.run(&mut |row| {
            plots.record(row);
            if exp == Experiment::Stabilize && row.robot == HEADING_ROBOT {
                heading.push((row.t_s, row.state.pose.z, row.reference.z.z));
            }
            if exp == Experiment::Adaptation {
                adaptation::Trace::record(&mut traces, &names, row);
            }
        })?;
        Ok(Run {
            summary: sim.summary(start.elapsed().as_secs_f64()),
            plots,
            heading,
            snapshot: sim.view(),
            traces,
        })
    })()
    .map_err(|e| e.to_string());
    Outcome { exp, kind, run }
}

/// Writes DIR/report.md and its figures for `kinds`; `progress` hears each finished step. Runs the
/// simulations on all cores; returns the report's path.
pub fn write_report(
    dir: &Path,
    kinds: &[PlantKind],
    renderer: &mut Renderer,
    progress: &(dyn Fn(&str) + Sync),
) -> Result<PathBuf, ReportError> {
    let io = |path: &Path, e: &dyn std::fmt::Display| ReportError::Write {
        path: path.to_path_buf(),
        reason: e.to_string(),
    };
    std::fs::create_dir_all(dir).map_err(|e| io(dir, &e))?;
    let mut jobs = Vec::new();
    for exp in Experiment::ALL {
        let scene = exp.scene()?;
        for &kind in kinds {
            jobs.push((exp, kind, scene.clone()));
        }
    }
    let outcomes: Vec<Outcome> = jobs
        .par_iter()
        .map(|(exp, kind, scene)| {
            let o = run_one(*exp, *kind, scene);
            progress(&format!("ran {} on {}", exp.label(), kind.label()));
            o
        })
        .collect();
    let get = |exp: Experiment, kind: PlantKind| {
        outcomes
            .iter()
            .find(|o| o.exp == exp && o.kind == kind)
            .map(|o| &o.run)
    };

    // Figures.
    for &kind in kinds {
        let k = kind.label();
        if let Some(Ok(run)) = get(Experiment::Stabilize, kind) {
            let img = renderer.render(
                &run.snapshot,
                &RenderOptions {
                    width: 1280,
                    height: 720,
                    camera: CameraView::Top,
                },
            )?;
            write_png(&img, &dir.join(format!("fig3-stabilize-{k}.png")))?;
            run.plots.write_png(
                &format!("stabilization on the {k} plant: 8 goals"),
                &dir.join(format!("stabilize-plots-{k}.png")),
            )?;
            let goal = run
                .heading
                .iter()
                .map(|h| (h.0, std::f64::consts::FRAC_PI_2));
            line_chart(
                &dir.join(format!("fig4-heading-{k}.png")),
                &format!("heading towards the π/2 goal ({k})"),
                "t (s)",
                "θ (rad)",
                &[
                    ChartLine {
                        label: "θ".into(),
                        points: run.heading.iter().map(|h| (h.0, h.1)).collect(),
                        color: 0,
                        dashed: false,
                    },
                    ChartLine {
                        label: "reference θ_r".into(),
                        points: run.heading.iter().map(|h| (h.0, h.2)).collect(),
                        color: 7,
                        dashed: true,
                    },
                    ChartLine {
                        label: "goal π/2".into(),
                        points: goal.collect(),
                        color: 1,
                        dashed: true,
                    },
                ],
            )?;
            progress(&format!("drew figures 3 and 4 for {k}"));
        }
        for (exp, fig, what) in [
            (Experiment::Line, "fig5-line", "line"),
            (Experiment::Ellipse, "fig6-ellipse", "ellipse"),
        ] {
            if let Some(Ok(run)) = get(exp, kind) {
                run.plots.write_png(
                    &format!("{what} on the {k} plant"),
                    &dir.join(format!("{fig}-{k}.png")),
                )?;
            }
        }
        if let Some(Ok(run)) = get(Experiment::Payload, kind) {
            run.plots.write_png(
                &format!("payload 35 → 55 kg at 10 s on the {k} plant: adaptive and fixed"),
                &dir.join(format!("payload-{k}.png")),
            )?;
        }
        if let Some(Ok(run)) = get(Experiment::Adaptation, kind) {
            let lines: Vec<ChartLine> = run
                .traces
                .iter()
                .enumerate()
                .filter(|(_, t)| t.name != "fixed")
                .map(|(i, t)| ChartLine {
                    label: format!("{}: mass estimate error", t.name),
                    points: t.mass_error_pct(),
                    color: i,
                    dashed: false,
                })
                .collect();
            line_chart(
                &dir.join(format!("adaptation-{k}.png")),
                &format!(
                    "mass estimate error (estimate − m)/m on the {k} plant; 35 → 55 kg at 60 s"
                ),
                "t (s)",
                "mass estimate error (%)",
                &lines,
            )?;
            run.plots.write_png(
                &format!("adaptation on the {k} plant: composite, paper, fixed (told m/2)"),
                &dir.join(format!("adaptation-plots-{k}.png")),
            )?;
        }
    }

    // The plants side by side, open loop: only worth a section when a Rapier plant is in the report.
    let agreement = if kinds.iter().any(|k| *k != PlantKind::Analytic) {
        let scene = Experiment::Ellipse.scene()?;
        let a = crate::agree::agree(&scene, None).map_err(|e| e.to_string());
        if let Ok(a) = &a {
            write_agreement_figure(dir, a)?;
            progress("ran the plants side by side, open loop");
        }
        Some(a)
    } else {
        None
    };
    let mut text = markdown::markdown(kinds, &get);
    if let Some(a) = &agreement {
        text.push_str(&markdown::agreement(a));
    }
    let path = dir.join("report.md");
    crate::files::write_whole(&path, text.as_bytes()).map_err(|e| io(&path, &e))?;
    Ok(path)
}

/// `open-loop-twists.png`: ẋ, ẏ and θ̇ of the first robot on each plant, open loop, in one chart.
fn write_agreement_figure(dir: &Path, a: &crate::agree::Agreement) -> Result<(), ReportError> {
    let mut lines = Vec::new();
    for (k, component) in ["ẋ (m/s)", "ẏ (m/s)", "θ̇ (rad/s)"].iter().enumerate() {
        for (p, (plant, per_robot)) in a.traces.iter().enumerate() {
            let Some(trace) = per_robot.first() else {
                continue;
            };
            lines.push(ChartLine {
                label: format!("{component}, {plant}"),
                points: trace.iter().map(|row| (row[0], row[k + 1])).collect(),
                color: 3 * k + p,
                dashed: p == 0,
            });
        }
    }
    line_chart(
        &dir.join("open-loop-twists.png"),
        &format!("{}: the same voltages open loop on each plant", a.scene),
        "t (s)",
        "twist",
        &lines,
    )?;
    Ok(())
}
