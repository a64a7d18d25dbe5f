//! The shipped scenes meet the figures the core issue promises, on the analytic plant and on both
//! Rapier wheel models.

use omnibot::metrics::{RobotSummary, Summary};
use omnibot::scene::Scene;
use omnibot::sim::{PlantChoice, Sim};
use omnibot::telemetry::CsvWriter;

fn scene(name: &str) -> Scene {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("assets/scenes")
        .join(format!("{name}.ron"));
    Scene::load(&path).unwrap()
}

fn run(name: &str) -> Summary {
    run_on(name, PlantChoice::Scene)
}

fn run_on(name: &str, plant: PlantChoice) -> Summary {
    let s = scene(name);
    let mut sim = Sim::new(&s, plant, None).unwrap();
    sim.run(&mut |_| {}).unwrap();
    sim.summary(0.0)
}

/// The chassis of every robot rode within 1 mm of the wheel radius on average.
fn assert_rides_level(s: &Summary) {
    for r in &s.robots {
        let (mean, std) = (
            r.figures.mean_chassis_height_m.unwrap(),
            r.figures.chassis_height_std_m.unwrap(),
        );
        assert!(
            (mean - 0.058).abs() <= 0.001,
            "{}: mean height {mean} m",
            r.name
        );
        assert!(std < 0.001, "{}: height std {std} m", r.name);
    }
}

fn robot<'a>(s: &'a Summary, name: &str) -> &'a RobotSummary {
    s.robots.iter().find(|r| r.name == name).unwrap()
}

#[test]
fn paper_stabilize_reaches_every_goal_straight_and_within_24_v() {
    let s = run("paper-stabilize");
    assert_eq!(s.robots.len(), 8);
    for r in &s.robots {
        let f = &r.figures;
        assert!(
            f.final_position_error_m <= 0.005,
            "{}: final error {} m",
            r.name,
            f.final_position_error_m
        );
        assert!(
            f.final_heading_error_rad.abs() <= 0.5f64.to_radians(),
            "{}: heading {} rad",
            r.name,
            f.final_heading_error_rad
        );
        assert!(
            f.max_path_deviation_m.unwrap() <= 0.05,
            "{}: deviation {:?}",
            r.name,
            f.max_path_deviation_m
        );
        assert!(
            f.max_abs_voltage_v <= 24.0,
            "{}: {} V",
            r.name,
            f.max_abs_voltage_v
        );
        assert!(f.settling_time_s.is_some(), "{} never settled", r.name);
    }
}

#[test]
fn paper_line_and_ellipse_track_within_4_mm_on_24_v() {
    for name in ["paper-line", "paper-ellipse"] {
        let s = run(name);
        let f = &s.robots[0].figures;
        assert!(
            f.rms_position_error_last_half_m <= 0.004,
            "{name}: last-half RMS {} m",
            f.rms_position_error_last_half_m
        );
        assert!(
            f.max_abs_voltage_v <= 24.0,
            "{name}: {} V",
            f.max_abs_voltage_v
        );
    }
}

/// Every robot ended within 1 cm and 1° of its goal, followed its path to within 1 cm over the
/// second half (measured 2.8–4.6 mm on both wheel models), on 24 V, riding level.
fn assert_every_goal_reached_within_1_cm_and_1_degree(s: &Summary) {
    for r in &s.robots {
        let f = &r.figures;
        assert!(
            f.final_position_error_m <= 0.01,
            "{}: final error {} m",
            r.name,
            f.final_position_error_m
        );
        assert!(
            f.final_heading_error_rad.abs() <= 1f64.to_radians(),
            "{}: heading {} rad",
            r.name,
            f.final_heading_error_rad
        );
        assert!(
            f.rms_position_error_last_half_m <= 0.01,
            "{}: last-half RMS {} m",
            r.name,
            f.rms_position_error_last_half_m
        );
        assert!(f.max_abs_voltage_v <= 24.0);
    }
    assert_rides_level(s);
}

/// The one robot tracked to `rms_m` over the second half, on 24 V, riding level.
fn assert_tracks_within(s: &Summary, rms_m: f64) {
    let f = &s.robots[0].figures;
    assert!(
        f.rms_position_error_last_half_m <= rms_m,
        "{}: last-half RMS {} m",
        s.scene,
        f.rms_position_error_last_half_m
    );
    assert!(f.max_abs_voltage_v <= 24.0);
    assert_rides_level(s);
}

fn run_on_rollers(name: &str) -> Summary {
    let mut sim = Sim::new(&scene(name).on_roller_wheels(), PlantChoice::Scene, None).unwrap();
    sim.run(&mut |_| {}).unwrap();
    sim.summary(0.0)
}

#[test]
fn on_rapier_contact_wheels_paper_stabilize_reaches_every_goal_within_1_cm_and_1_degree() {
    let s = run_on("paper-stabilize", PlantChoice::Rapier);
    assert_eq!(s.plant, "rapier");
    assert_every_goal_reached_within_1_cm_and_1_degree(&s);
}

#[test]
fn on_rapier_contact_wheels_paper_line_and_ellipse_track_within_4_mm() {
    for name in ["paper-line", "paper-ellipse"] {
        assert_tracks_within(&run_on(name, PlantChoice::Rapier), 0.004);
    }
}

#[test]
fn on_rapier_roller_wheels_paper_stabilize_reaches_every_goal_within_1_cm_and_1_degree() {
    assert_every_goal_reached_within_1_cm_and_1_degree(&run_on_rollers("paper-stabilize"));
}

#[test]
fn on_rapier_roller_wheels_paper_line_and_ellipse_track_within_5_mm() {
    for name in ["paper-line", "paper-ellipse"] {
        assert_tracks_within(&run_on_rollers(name), 0.005);
    }
}

#[test]
fn on_rapier_roller_wheels_the_adaptive_robot_tracks_better_after_the_payload() {
    let s = run_on_rollers("compare");
    assert_adaptive_beats_fixed_after_the_event(&s);
}

#[test]
fn compare_on_rapier_the_adaptive_robot_tracks_better_after_the_payload() {
    let s = run("compare");
    assert_eq!(s.plant, "rapier");
    assert_adaptive_beats_fixed_after_the_event(&s);
    assert_eq!(robot(&s, "adaptive").mass_kg, 55.0);
}

#[test]
fn every_shipped_scene_runs_on_both_plants() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/scenes");
    let mut names: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| {
            e.unwrap()
                .path()
                .file_stem()
                .unwrap()
                .to_string_lossy()
                .into_owned()
        })
        .collect();
    names.sort();
    assert!(names.len() >= 12, "{names:?}");
    for name in &names {
        for plant in [PlantChoice::Analytic, PlantChoice::Rapier] {
            let s = scene(name);
            if !s.obstacles.is_empty() && plant == PlantChoice::Analytic {
                // Only rigid bodies can bump into boxes: the analytic plant says so.
                let e = Sim::new(&s, plant, Some(3.0)).err().expect("refused");
                assert!(e.to_string().contains("--plant rapier"), "{e}");
                continue;
            }
            let mut sim = Sim::new(&s, plant, Some(3.0)).unwrap();
            let mut most_v: f64 = 0.0;
            let result = sim.run(&mut |row| {
                most_v = row
                    .output
                    .applied_v
                    .iter()
                    .fold(most_v, |a, u| a.max(u.abs()));
            });
            // The paper's unsaturated law asks for thousands of volts: a rigid-body robot may fly
            // off, and the run must then say so rather than go on.
            if name.ends_with("-faithful") && plant == PlantChoice::Rapier {
                match result {
                    Err(e) => {
                        let e = e.to_string();
                        assert!(
                            e.contains("the plant diverged at t = ") && e.contains("50 m/s"),
                            "{name}: {e}"
                        );
                    }
                    Ok(()) => assert!(most_v > 1000.0, "{name}: at most {most_v} V"),
                }
            } else {
                result.unwrap_or_else(|e| panic!("{name} on {plant:?}: {e}"));
            }
        }
        // And on roller wheels, zones, walls, payloads and several robots included.
        if !name.ends_with("-faithful") {
            let s = scene(name).on_roller_wheels();
            let mut sim = Sim::new(&s, PlantChoice::Scene, Some(1.0)).unwrap();
            sim.run(&mut |_| {})
                .unwrap_or_else(|e| panic!("{name} on roller wheels: {e}"));
        }
    }
}

#[test]
fn a_push_is_recovered_from() {
    let s = run("push");
    let f = &s.robots[0].figures;
    // 50 N·s on 35 kg: the robot is thrown off the line, then comes back to it.
    assert!(f.rms_position_error_after_event_m.unwrap() > 0.02);
    assert!(
        f.final_position_error_m < 0.005,
        "{}",
        f.final_position_error_m
    );
}

#[test]
fn the_analytic_plant_reports_no_chassis_height() {
    let s = run("paper-line");
    assert_eq!(s.robots[0].figures.mean_chassis_height_m, None);
}

#[test]
fn paper_faithful_variants_track_within_1_mm_but_ask_for_far_more_than_24_v() {
    for name in [
        "paper-line-faithful",
        "paper-ellipse-faithful",
        "paper-stabilize-faithful",
    ] {
        let s = run(name);
        for r in &s.robots {
            let f = &r.figures;
            assert!(
                f.rms_position_error_last_half_m <= 0.001,
                "{name}/{}: last-half RMS {} m",
                r.name,
                f.rms_position_error_last_half_m
            );
            assert!(
                f.max_requested_voltage_v > 1000.0,
                "{name}/{}: {} V",
                r.name,
                f.max_requested_voltage_v
            );
            assert_eq!(
                f.max_abs_voltage_v, f.max_requested_voltage_v,
                "the faithful law is unsaturated"
            );
        }
    }
}

#[test]
fn after_a_payload_the_adaptive_robot_tracks_better_than_the_fixed_one() {
    let s = run("payload-change");
    assert_adaptive_beats_fixed_after_the_event(&s);
    assert_eq!(robot(&s, "fixed").mass_kg, 55.0);
}

/// The robots named "adaptive" and "fixed" both had the event; the adaptive one tracked better after it.
fn assert_adaptive_beats_fixed_after_the_event(s: &Summary) {
    let after = |name| {
        robot(s, name)
            .figures
            .rms_position_error_after_event_m
            .unwrap()
    };
    let (a, f) = (after("adaptive"), after("fixed"));
    assert!(a < f, "adaptive {a} m vs fixed {f} m");
}

#[test]
fn figure_eight_is_tracked_with_the_heading_along_the_path() {
    let s = run("figure-eight");
    let f = &s.robots[0].figures;
    assert!(
        f.rms_position_error_last_half_m <= 0.005,
        "{}",
        f.rms_position_error_last_half_m
    );
    assert!(f.max_abs_voltage_v <= 24.0);
}

/// The ellipse for 10 minutes with friction; `tau` switches e-modification on.
fn long_ellipse(tau: Option<f64>) -> Vec<(f64, f64, f64, f64)> {
    let tau = tau.map_or(String::new(), |t| format!("tau: {t},"));
    let text = format!(
        "Scene(duration_s: 600.0, record_rate_hz: 1.0, robots: [(controller: Adaptive({tau} m_range_kg: (0.0, 1e9), j_range_kg_m2: (0.0, 1e9), k_range_n: (0.0, 1e9)),
          reference: Ellipse(radii_m: (0.2, 0.3), omega_rad_s: 0.3, heading: Fixed(1.5707963267948966)))])"
    );
    let s = Scene::parse(&text, "long-ellipse.ron").unwrap();
    let mut sim = Sim::new(&s, PlantChoice::Scene, None).unwrap();
    let mut est = Vec::new();
    sim.run(&mut |row| {
        let e = row.estimates.unwrap();
        est.push((row.t_s, e.m_hat_kg, e.j_hat_kg_m2, e.k_hat_n));
    })
    .unwrap();
    est
}

#[test]
fn e_modified_estimates_stay_bounded_over_ten_minutes_with_friction() {
    let tau = 0.1;
    let with = long_ellipse(Some(tau));
    // Bounded well inside what the projection would allow, and settled: the last five minutes move little.
    let mid = with.iter().find(|e| e.0 >= 300.0).unwrap();
    let end = with.last().unwrap();
    for e in &with {
        assert!(
            e.1 < 100.0 && e.2 < 100.0 && e.3 <= 3f64.sqrt() / tau + 1e-9,
            "estimates at {} s: {e:?}",
            e.0
        );
        assert!(e.1 > 0.0 && e.2 > 0.0 && e.3 >= 0.0);
    }
    assert!(
        (end.3 - mid.3).abs() < 0.5,
        "k̂ still moving: {} → {}",
        mid.3,
        end.3
    );
    // Without it, k̂ integrates the boundary layer's residual error and keeps climbing.
    let without = long_ellipse(None);
    let (mid0, end0) = (
        without.iter().find(|e| e.0 >= 300.0).unwrap(),
        without.last().unwrap(),
    );
    assert!(
        end0.3 - mid0.3 > 1.0,
        "k̂ without e-modification: {} → {}",
        mid0.3,
        end0.3
    );
}

#[test]
fn same_scene_gives_the_same_telemetry_bit_for_bit() {
    for plant in [PlantChoice::Analytic, PlantChoice::Rapier] {
        same_telemetry_twice(scene("payload-change"), plant);
    }
    // The roller wheels' contact hook too.
    same_telemetry_twice(
        scene("payload-change").on_roller_wheels(),
        PlantChoice::Scene,
    );
}

fn same_telemetry_twice(s: Scene, plant: PlantChoice) {
    let telemetry = || {
        let mut sim = Sim::new(&s, plant, Some(20.0)).unwrap();
        let mut w = CsvWriter::new(Vec::new(), vec!["adaptive".into(), "fixed".into()]).unwrap();
        sim.run(&mut |row| w.write(row).unwrap()).unwrap();
        w.finish().unwrap()
    };
    let (a, b) = (telemetry(), telemetry());
    assert!(a.len() > 100_000);
    assert!(a == b, "two runs of one scene differ");
}

#[test]
fn roller_wheels_refuse_a_step_they_cannot_take() {
    // A scene built in code skips the file checks; the simulation still says no.
    let mut s = scene("paper-line").on_roller_wheels();
    s.dt_s = 0.002;
    s.control_rate_hz = 500.0;
    let e = Sim::new(&s, PlantChoice::Scene, Some(1.0))
        .err()
        .expect("refused");
    let e = e.to_string();
    assert!(
        e.contains("paper-line.ron")
            && e.contains(": dt_s: 0.002 s is too coarse for `wheels: Rollers`: the rollers bounce off the ground above 0.001 s"),
        "{e}"
    );
}
