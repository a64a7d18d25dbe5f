//! `omnibot bench`: steps per second of each plant, or frame time of the renderer.

use crate::pictures::{self, CameraArg};
use crate::{Failure, bad_input, failed, sim_failure};
use omnibot::render::RenderOptions;
use omnibot::scene::Scene;
use omnibot::sim::PlantChoice;
use std::io::Write;

pub fn bench_render(json: bool, runs: usize, adapter: Option<&str>) -> Result<(), Failure> {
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

pub fn bench(json: bool, runs: usize, only: Option<&str>) -> Result<(), Failure> {
    let scene = Scene::parse(omnibot::bench::BENCH_SCENE, "paper-ellipse.ron (built in)")
        .map_err(failed)?;
    let rollers = scene.on_roller_wheels();
    // Fleets far apart (3 m): what a multi-robot scene costs per robot, and how many cores it
    // keeps busy, with robots that cannot collide and with robots that could (grouped by reach).
    // Shorter runs, the rollers' above all, keep the bench quick.
    let fleet = |s: &Scene, n, t, collide| omnibot::bench::fleet(s, n, t, collide);
    let (analytic8, contact8, rollers4) = (
        fleet(&scene, 8, 60.0, false),
        fleet(&scene, 8, 20.0, false),
        fleet(&rollers, 4, 5.0, false),
    );
    let (contact8_collide, rollers4_collide) =
        (fleet(&scene, 8, 20.0, true), fleet(&rollers, 4, 5.0, true));
    let rows = [
        ("analytic", &scene, PlantChoice::Analytic),
        ("rapier/contact", &scene, PlantChoice::Rapier),
        ("rapier/rollers", &rollers, PlantChoice::Scene),
        ("analytic x8", &analytic8, PlantChoice::Analytic),
        ("rapier/contact x8", &contact8, PlantChoice::Rapier),
        ("rapier/rollers x4", &rollers4, PlantChoice::Scene),
        (
            "rapier/contact x8 colliding",
            &contact8_collide,
            PlantChoice::Rapier,
        ),
        (
            "rapier/rollers x4 colliding",
            &rollers4_collide,
            PlantChoice::Scene,
        ),
    ];
    let labels: Vec<&str> = rows.iter().map(|r| r.0).collect();
    // The row of that label, or if none has it, every row whose label contains it.
    let exact = only.is_some_and(|o| rows.iter().any(|r| r.0 == o));
    let rows: Vec<_> = rows
        .into_iter()
        .filter(|(label, ..)| {
            only.is_none_or(|o| {
                if exact {
                    *label == o
                } else {
                    label.contains(o)
                }
            })
        })
        .collect();
    if rows.is_empty() {
        return Err(bad_input(anyhow::anyhow!(
            "--only {:?} matches no bench row (rows: {})",
            only.unwrap_or_default(),
            labels.join(", ")
        )));
    }
    if cfg!(debug_assertions) && !json {
        eprintln!(
            "note: this is a debug build; run `cargo run --release -- bench` for figures worth reporting"
        );
    }
    let mut stdout = std::io::stdout().lock();
    for (label, scene, plant) in rows {
        let r = omnibot::bench::bench(scene, plant, label, runs).map_err(sim_failure)?;
        if json {
            writeln!(stdout, "{}", serde_json::to_string(&r).map_err(failed)?).map_err(failed)?;
        } else {
            writeln!(
                stdout,
                "{:<27} {:>4} s sim, dt {} s, control {} Hz: {:>10.0} steps/s median of {} (min {:.0}, max {:.0}), {:.0}× real time, {:.0} robot-steps/s, {} cores busy",
                r.plant, r.sim_time_s, r.dt_s, r.control_rate_hz, r.steps_per_s, r.runs, r.min_steps_per_s, r.max_steps_per_s, r.real_time_factor,
                r.robot_steps_per_s,
                r.cpu_cores_used.map_or("?".to_string(), |c| format!("{c:.2}"))
            )
            .map_err(failed)?;
        }
    }
    Ok(())
}

/// `bench --snapshots`: the size of a snapshot and the time to take and restore it, one robot of
/// the ellipse on each plant and the contact fleet of eight, 10 s and 60 s into the run (the trails
/// grow with the run).
pub fn bench_snapshots(json: bool, runs: usize) -> Result<(), Failure> {
    let scene = Scene::parse(omnibot::bench::BENCH_SCENE, "paper-ellipse.ron (built in)")
        .map_err(failed)?;
    let rollers = scene.on_roller_wheels();
    let contact8 = omnibot::bench::fleet(&scene, 8, 60.0, true);
    if cfg!(debug_assertions) && !json {
        eprintln!(
            "note: this is a debug build; run `cargo run --release -- bench --snapshots` for figures worth reporting"
        );
    }
    let rows = [
        ("analytic", &scene, PlantChoice::Analytic, 10.0),
        ("analytic", &scene, PlantChoice::Analytic, 60.0),
        ("rapier/contact", &scene, PlantChoice::Rapier, 10.0),
        ("rapier/contact", &scene, PlantChoice::Rapier, 60.0),
        ("rapier/rollers", &rollers, PlantChoice::Scene, 10.0),
        (
            "rapier/contact x8 colliding",
            &contact8,
            PlantChoice::Rapier,
            10.0,
        ),
    ];
    let mut stdout = std::io::stdout().lock();
    for (label, scene, plant, at_s) in rows {
        let r = omnibot::bench::snapshot_cost(scene, plant, label, at_s, (runs * 10).max(20))
            .map_err(|e| failed(anyhow::anyhow!("{e}")))?;
        if json {
            writeln!(stdout, "{}", serde_json::to_string(&r).map_err(failed)?).map_err(failed)?;
        } else {
            writeln!(
                stdout,
                "snapshot {:<27} at {:>3.0} s: {:>8} bytes, take {:.3} ms, restore {:.3} ms (median of {})",
                r.plant, r.at_s, r.bytes, r.snapshot_ms, r.restore_ms, r.runs
            )
            .map_err(failed)?;
        }
    }
    Ok(())
}
