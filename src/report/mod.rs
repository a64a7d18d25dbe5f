//! `omnibot paper`: the three experiments of the paper's §4 run on each chosen plant, written up as
//! DIR/report.md with its figures — the stabilization fan (Fig. 3), the heading for the π/2 goal
//! (Fig. 4), the line (Fig. 5), the ellipse (Fig. 6), the estimates — beside the paper-faithful law,
//! adaptive against fixed gains with and without a payload change, and a reading of which claims hold.
//!
//! Owns the experiment list and the report's wording; runs scenes through `sim`, draws with `plots`
//! and `render`. The scenes are compiled in, so the command works from any directory.

mod adaptation;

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
    Analytic,
    /// Rapier with `contact` wheels.
    Contact,
    /// Rapier with `rollers` wheels, at the roller model's step.
    Rollers,
}

impl PlantKind {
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
    #[error("built-in scene {0}")]
    Scene(#[from] SceneError),
    #[error(transparent)]
    Render(#[from] RenderError),
    #[error(transparent)]
    Plot(#[from] PlotError),
    #[error("{path}: cannot write: {reason}")]
    Write { path: PathBuf, reason: String },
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
            snapshot: sim.snapshot(),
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
                    label: format!("{}: m̂ error", t.name),
                    points: t.mass_error_pct(),
                    color: i,
                    dashed: false,
                })
                .collect();
            line_chart(
                &dir.join(format!("adaptation-{k}.png")),
                &format!("mass estimate error (m̂ − m)/m on the {k} plant; 35 → 55 kg at 60 s"),
                "t (s)",
                "m̂ error (%)",
                &lines,
            )?;
            run.plots.write_png(
                &format!("adaptation on the {k} plant: composite, paper, fixed (told m/2)"),
                &dir.join(format!("adaptation-plots-{k}.png")),
            )?;
        }
    }

    let text = markdown(kinds, &get);
    let path = dir.join("report.md");
    crate::files::write_whole(&path, text.as_bytes()).map_err(|e| io(&path, &e))?;
    Ok(path)
}

fn mm(v: f64) -> String {
    format!("{:.2}", v * 1e3)
}

fn mm3(v: f64) -> String {
    format!("{:.3}", v * 1e3)
}

fn opt(v: Option<f64>, scale: f64, prec: usize) -> String {
    v.map_or("—".into(), |x| format!("{:.*}", prec, x * scale))
}

fn max_by(robots: &[RobotSummary], f: impl Fn(&RobotSummary) -> f64) -> f64 {
    robots.iter().map(f).fold(f64::NEG_INFINITY, f64::max)
}

/// The largest sideways deviation from the start–goal segment over the robots that have one.
fn max_deviation(robots: &[RobotSummary]) -> Option<f64> {
    robots
        .iter()
        .filter_map(|r| r.figures.max_path_deviation_m)
        .reduce(f64::max)
}

fn markdown<'a>(
    kinds: &[PlantKind],
    get: &dyn Fn(Experiment, PlantKind) -> Option<&'a Result<Run, String>>,
) -> String {
    let mut s = String::new();
    let plants: Vec<&str> = kinds.iter().map(|k| k.label()).collect();
    let _ = writeln!(
        s,
        "# The paper's experiments, reproduced\n\n\
         Generated by `omnibot paper` (omnibot {}) on: {}. Huang & Tsai's adaptive backstepping law (8) with the\n\
         update laws (12)–(14) on the paper's robot (L = 0.23 m, r = 0.058 m, m = 35 kg, J = 10 kg·m², α = 0.757 N/V,\n\
         β = 25.74 N·s/m). *Shipped defaults* are what the scenes use: a smooth limited path to each goal,\n\
         ±24 V with direction-preserving scaling, a boundary layer sat(η/0.01) for sgn(η), anti-windup by\n\
         projection; every run of the paper's experiments keeps the update law (14) for k̂ as printed.\n\
         *As printed* is the law of the paper: raw step goals, exact sign, no voltage limit, no\n\
         anti-windup. The adaptive-against-fixed runs use the scenes' own default, e-modification (18) on\n\
         k̂ alone (τ_k = 0.05), which keeps k̂ under √3/τ_k ≈ 35 N in sessions of any length. Errors are in mm, headings in degrees; \"last-half RMS\" is over the second half of the run.\n",
        env!("CARGO_PKG_VERSION"),
        plants.join(", ")
    );

    // Fig. 3 and 4.
    let _ = writeln!(s, "## Stabilization to eight goals (§4.2, Figs. 3 and 4)\n");
    let _ = writeln!(
        s,
        "From the origin to (cos φ, sin φ, φ) m, φ = kπ/4, one robot per goal. The paper reports \"almost\n\
         minimum distances, namely … straight lines towards the goal poses\".\n"
    );
    for &kind in kinds {
        let k = kind.label();
        match get(Experiment::Stabilize, kind) {
            Some(Ok(run)) => {
                let _ = writeln!(
                    s,
                    "### {k}\n\n![Fig. 3 on {k}: the eight paths from above](fig3-stabilize-{k}.png)\n\n\
                     ![Fig. 4 on {k}: heading towards the π/2 goal](fig4-heading-{k}.png)\n\n\
                     Voltages and estimates of all eight robots: [stabilize-plots-{k}.png](stabilize-plots-{k}.png)\n"
                );
                let _ = writeln!(
                    s,
                    "| goal | final mm | final ° | settle s | sideways deviation mm | max \\|U\\| V | requested V | saturated % | m̂ kg | Ĵ kg·m² | k̂ N |\n|---|---|---|---|---|---|---|---|---|---|---|"
                );
                for r in &run.summary.robots {
                    let f = &r.figures;
                    let _ = writeln!(
                        s,
                        "| {} | {} | {:.3} | {} | {} | {:.1} | {:.0} | {:.1} | {} | {} | {} |",
                        r.name,
                        mm3(f.final_position_error_m),
                        f.final_heading_error_rad.to_degrees(),
                        opt(f.settling_time_s, 1.0, 2),
                        opt(f.max_path_deviation_m, 1e3, 1),
                        f.max_abs_voltage_v,
                        f.max_requested_voltage_v,
                        f.saturated_fraction * 100.0,
                        opt(r.m_hat, 1.0, 2),
                        opt(r.j_hat, 1.0, 2),
                        opt(r.k_hat, 1.0, 2),
                    );
                }
                s.push('\n');
            }
            Some(Err(e)) => {
                let _ = writeln!(s, "### {k}\n\nThe run failed: {e}\n");
            }
            None => {}
        }
    }

    for (exp, fig, title, what) in [
        (
            Experiment::Line,
            "fig5-line",
            "Straight line (§4.3, Fig. 5)",
            "From (0.30 m, 0, 0) onto the line x = y = 0.03 t m, heading π/2.",
        ),
        (
            Experiment::Ellipse,
            "fig6-ellipse",
            "Ellipse (§4.4, Fig. 6)",
            "From the origin onto the ellipse r₁ = 0.2 m, r₂ = 0.3 m at ω = 0.3 rad/s, heading π/2.",
        ),
    ] {
        let _ = writeln!(
            s,
            "## {title}\n\n{what} Each figure: the path against the reference (dashed), position and heading\nerror, the three voltages with the ±24 V limit, and m̂, Ĵ, k̂ with the true m and J dashed.\n"
        );
        for &kind in kinds {
            let k = kind.label();
            match get(exp, kind) {
                Some(Ok(run)) => {
                    let r = &run.summary.robots[0];
                    let f = &r.figures;
                    let _ = writeln!(
                        s,
                        "![{title} on {k}]({fig}-{k}.png)\n\n{k}: last-half RMS {} mm, final {} mm, max |U| {:.1} V (requested up to {:.0} V, {:.1} % of ticks over the limit); m̂ = {} kg, Ĵ = {} kg·m², k̂ = {} N at the end.\n",
                        mm(f.rms_position_error_last_half_m),
                        mm(f.final_position_error_m),
                        f.max_abs_voltage_v,
                        f.max_requested_voltage_v,
                        f.saturated_fraction * 100.0,
                        opt(r.m_hat, 1.0, 2),
                        opt(r.j_hat, 1.0, 3),
                        opt(r.k_hat, 1.0, 2),
                    );
                }
                Some(Err(e)) => {
                    let _ = writeln!(s, "{k}: the run failed: {e}\n");
                }
                None => {}
            }
        }
    }

    // Metrics per plant and the faithful law.
    let _ = writeln!(
        s,
        "## Every plant and wheel model, shipped defaults against the law as printed\n\n\
         For stabilization the figures are the worst of the eight robots.\n\n\
         | experiment | plant | last-half RMS mm | final mm | final ° | max \\|U\\| V | requested V | saturated % | sideways mm |\n|---|---|---|---|---|---|---|---|---|"
    );
    for exp in [
        Experiment::Stabilize,
        Experiment::StabilizeFaithful,
        Experiment::Line,
        Experiment::LineFaithful,
        Experiment::Ellipse,
        Experiment::EllipseFaithful,
    ] {
        for &kind in kinds {
            match get(exp, kind) {
                Some(Ok(run)) => {
                    let rs = &run.summary.robots;
                    let dev = max_deviation(rs);
                    let _ = writeln!(
                        s,
                        "| {} | {} | {} | {} | {:.3} | {:.1} | {:.0} | {:.1} | {} |",
                        exp.label(),
                        kind.label(),
                        mm(max_by(rs, |r| r.figures.rms_position_error_last_half_m)),
                        mm(max_by(rs, |r| r.figures.final_position_error_m)),
                        max_by(rs, |r| r.figures.final_heading_error_rad.abs()).to_degrees(),
                        max_by(rs, |r| r.figures.max_abs_voltage_v),
                        max_by(rs, |r| r.figures.max_requested_voltage_v),
                        max_by(rs, |r| r.figures.saturated_fraction) * 100.0,
                        opt(dev, 1e3, 1),
                    );
                }
                Some(Err(e)) => {
                    let _ = writeln!(
                        s,
                        "| {} | {} | failed: {} | | | | | | |",
                        exp.label(),
                        kind.label(),
                        e.replace('|', "/")
                    );
                }
                None => {}
            }
        }
    }
    s.push('\n');

    // Adaptive against fixed.
    let _ = writeln!(
        s,
        "## Adaptive against fixed gains, with and without a payload change\n\n\
         Two robots on the ellipse: the adaptive law, and the same law with its estimates frozen at the\n\
         adaptive one's start (m̂ = 35 kg, Ĵ = 10 kg·m², k̂ = 15 N). In the payload run the true mass goes\n\
         from 35 to 55 kg at t = 10 s; \"after\" is the RMS error from then to the end.\n\n\
         | plant | run | controller | RMS after 10 s mm | last-half RMS mm | m̂ kg at the end | true m kg |\n|---|---|---|---|---|---|---|"
    );
    for &kind in kinds {
        for exp in [Experiment::NoPayload, Experiment::Payload] {
            if let Some(Ok(run)) = get(exp, kind) {
                for r in &run.summary.robots {
                    let after = r.figures.rms_position_error_after_event_m;
                    let _ = writeln!(
                        s,
                        "| {} | {} | {} | {} | {} | {} | {:.1} |",
                        kind.label(),
                        if exp == Experiment::Payload {
                            "35 → 55 kg"
                        } else {
                            "no payload"
                        },
                        r.name,
                        opt(after, 1e3, 3),
                        mm(r.figures.rms_position_error_last_half_m),
                        opt(r.m_hat, 1.0, 2),
                        r.mass_kg
                    );
                }
            }
        }
    }
    // The figures after the whole table: an image inside it would end the table there.
    s.push('\n');
    for &kind in kinds {
        if let Some(Ok(_)) = get(Experiment::Payload, kind) {
            let k = kind.label();
            let _ = writeln!(s, "![payload on {k}](payload-{k}.png)\n");
        }
    }

    // Adaptation.
    let _ = writeln!(
        s,
        "## Adaptation: finding the mass, then a payload\n\n\
         The laws of `assets/scenes/adaptation.ron` on a path where the payload matters: three robots on\n\
         ellipses of their own (0.5 × 0.3 m at 0.8 rad/s, heading along the path; a 48 V supply and 1 N of\n\
         friction per wheel, so that inertia, not friction, carries the tracking), all told half the true\n\
         mass and inertia (m̂₀ = 17.5 kg, Ĵ₀ = 5 kg·m²): the composite law (tracking + prediction error,\n\
         docs/model.md), the paper's laws (12)–(13), and fixed gains that keep the wrong values. At 60 s a\n\
         20 kg payload goes on (35 → 55 kg). Estimate errors are relative, (m̂ − m)/m.\n\n{}",
        adaptation::TABLE_HEAD
    );
    let mut adapt_figs = Vec::new();
    for &kind in kinds {
        match get(Experiment::Adaptation, kind) {
            Some(Ok(run)) => {
                let figs: Vec<adaptation::Figures> =
                    run.traces.iter().map(adaptation::Figures::of).collect();
                s.push_str(&adaptation::table_rows(kind.label(), &figs));
                adapt_figs.push((kind, figs));
            }
            Some(Err(e)) => {
                let _ = writeln!(s, "| {} | failed: {e} | | | | | |", kind.label());
            }
            None => {}
        }
    }
    s.push('\n');
    for (kind, _) in &adapt_figs {
        let k = kind.label();
        let _ = writeln!(s, "![mass estimate error on {k}](adaptation-{k}.png)\n");
    }

    s.push_str(&reading(kinds, get));
    for (kind, figs) in &adapt_figs {
        s.push_str(&adaptation::reading(kind.label(), figs));
    }
    s
}

/// The honest reading: sentences built from the measured figures.
fn reading<'a>(
    kinds: &[PlantKind],
    get: &dyn Fn(Experiment, PlantKind) -> Option<&'a Result<Run, String>>,
) -> String {
    let mut s = String::from("## Reading: where the paper's claims hold\n\n");
    let ok = |exp, kind| match get(exp, kind) {
        Some(Ok(run)) => Some(run),
        _ => None,
    };
    for &kind in kinds {
        let k = kind.label();
        let _ = writeln!(s, "**{k}.**\n");
        if let Some(run) = ok(Experiment::Stabilize, kind) {
            let rs = &run.summary.robots;
            let dev = max_deviation(rs).unwrap_or(0.0);
            let fin = max_by(rs, |r| r.figures.final_position_error_m);
            let mut line = format!(
                "- *Straight paths to the goals* (Fig. 3): with the shipped defaults every robot stays within {} mm of the straight start–goal segment (the goals are 1 m away) and ends within {} mm of its goal",
                mm(dev),
                mm3(fin)
            );
            match get(Experiment::StabilizeFaithful, kind) {
                Some(Ok(fr)) => {
                    let frs = &fr.summary.robots;
                    let fdev = max_deviation(frs).unwrap_or(0.0);
                    let req = max_by(frs, |r| r.figures.max_requested_voltage_v);
                    let _ = write!(
                        line,
                        "; as printed within {} mm ({}), ending within {} mm — but only by asking for up to {:.0} V, {:.0}× the 24 V the motors take. The claim holds; on a 24 V robot the straightness comes from the limited straight reference the controller tracks.",
                        mm(fdev),
                        if fdev < dev {
                            "straighter"
                        } else {
                            "no straighter"
                        },
                        mm3(max_by(frs, |r| r.figures.final_position_error_m)),
                        req,
                        req / 24.0
                    );
                }
                Some(Err(e)) => {
                    let _ = write!(
                        line,
                        ". The law as printed does not survive this plant: {e}; its voltage demand is unbounded and the rigid bodies are flung."
                    );
                }
                None => line.push('.'),
            }
            let _ = writeln!(s, "{line}");
            let lag = max_by(rs, |r| r.figures.rms_position_error_last_half_m);
            let sat = max_by(rs, |r| r.figures.saturated_fraction) * 100.0;
            let _ = writeln!(
                s,
                "- *Voltage demand* on the way: the worst robot lags its path by {} mm RMS over the second half and asks for more than 24 V on {:.1} % of control ticks{}.",
                mm(lag),
                sat,
                if sat > 20.0 {
                    " — the limit binds and the robot falls behind its reference, which the paper's analysis (no saturation) does not cover"
                } else {
                    ""
                }
            );
            // Fig. 4: when the heading enters 1° of π/2 for good, and its overshoot.
            let goal = std::f64::consts::FRAC_PI_2;
            let within = run
                .heading
                .iter()
                .rposition(|h| (h.1 - goal).abs() > 1f64.to_radians())
                .and_then(|i| run.heading.get(i + 1))
                .map(|h| h.0);
            let overshoot = run
                .heading
                .iter()
                .map(|h| h.1 - goal)
                .fold(0.0, f64::max)
                .to_degrees();
            let _ = writeln!(
                s,
                "- *Heading* (Fig. 4): θ settles within 1° of π/2 at t = {} s and overshoots it by {:.2}°.",
                within.map_or("—".into(), |t| format!("{t:.2}")),
                overshoot
            );
        }
        for (exp, faithful, name) in [
            (Experiment::Line, Experiment::LineFaithful, "line"),
            (Experiment::Ellipse, Experiment::EllipseFaithful, "ellipse"),
        ] {
            if let Some(run) = ok(exp, kind) {
                let f = &run.summary.robots[0].figures;
                let mut line = format!(
                    "- *Tracking the {name}*: last-half RMS {} mm with the shipped defaults",
                    mm(f.rms_position_error_last_half_m)
                );
                match get(faithful, kind) {
                    Some(Ok(fr)) => {
                        let ff = &fr.summary.robots[0].figures;
                        let _ = write!(
                            line,
                            "; as printed {} mm, but only by asking for up to {:.0} V ({:.0} % of ticks over 24 V).",
                            mm(ff.rms_position_error_last_half_m),
                            ff.max_requested_voltage_v,
                            ff.saturated_fraction * 100.0
                        );
                    }
                    Some(Err(e)) => {
                        let _ = write!(line, "; as printed the run fails: {e}.");
                    }
                    None => line.push('.'),
                }
                let _ = writeln!(s, "{line}");
            }
        }
        if let Some(run) = ok(Experiment::Line, kind) {
            let r = &run.summary.robots[0];
            let _ = writeln!(
                s,
                "- *Estimates* on the line: m̂ ends at {} kg and Ĵ at {} kg·m² against the true 35 kg and 10 kg·m². With Z̈_r = 0 the update laws (12)–(13) can only raise m̂ and Ĵ (docs/model.md): they are not identified, and the paper claims no more than bounded estimates. k̂ ends at {} N.",
                opt(r.m_hat, 1.0, 2),
                opt(r.j_hat, 1.0, 3),
                opt(r.k_hat, 1.0, 2)
            );
        }
        if let (Some(with), Some(without)) = (
            ok(Experiment::Payload, kind),
            ok(Experiment::NoPayload, kind),
        ) {
            let pick = |run: &Run, c: &str| {
                run.summary
                    .robots
                    .iter()
                    .find(|r| r.controller == c)
                    .map(|r| (r.figures.rms_position_error_last_half_m, r.m_hat))
            };
            if let (Some(aw), Some(fw), Some(a0), Some(f0)) = (
                pick(with, "adaptive"),
                pick(with, "fixed"),
                pick(without, "adaptive"),
                pick(without, "fixed"),
            ) {
                let _ = writeln!(s, "{}", payload_reading(aw, fw, a0.0, f0.0));
            }
        }
        s.push('\n');
    }
    s
}

/// The payload run's reading: whether the payload changed anything, from the last-half RMS errors
/// (m) of the adaptive and fixed robots with the payload (`(rms, m̂)`) and without it.
fn payload_reading(
    adaptive_with: (f64, Option<f64>),
    fixed_with: (f64, Option<f64>),
    adaptive_without: f64,
    fixed_without: f64,
) -> String {
    let (aw, fw) = (adaptive_with.0, fixed_with.0);
    let m_hat = opt(adaptive_with.1, 1.0, 2);
    if fw < 1.25 * fixed_without && fw > 0.8 * fixed_without {
        format!(
            "- *Adaptation to a payload*: on this ellipse the payload makes no measurable difference: with fixed gains the last-half RMS error is {} mm with it and {} mm without, and the adaptive robot's {} mm with it ({} mm without) is no adaptation to the payload (its m̂ ends at {m_hat} kg). The adaptation section runs a path where the payload matters.",
            mm3(fw),
            mm3(fixed_without),
            mm3(aw),
            mm3(adaptive_without)
        )
    } else {
        format!(
            "- *Adaptation to a payload*: the payload changes the fixed-gain robot's last-half RMS error from {} to {} mm; the adaptive robot's goes from {} to {} mm, and its m̂ ends at {m_hat} kg against the true 55 kg.",
            mm3(fixed_without),
            mm3(fw),
            mm3(adaptive_without),
            mm3(aw)
        )
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_payload_reading_says_when_the_payload_changes_nothing() {
        let text = super::payload_reading((0.0016, Some(35.2)), (0.00198, None), 0.0016, 0.00198);
        assert!(text.contains("makes no measurable difference"), "{text}");
        let text = super::payload_reading((0.0016, Some(50.0)), (0.004, None), 0.0015, 0.002);
        assert!(text.contains("from 2.000 to 4.000 mm"), "{text}");
    }
}
