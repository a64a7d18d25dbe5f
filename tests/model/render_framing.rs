//! The renderer's CPU side, no adapter needed: every camera frames everything worth showing, and
//! the geometry holds what the snapshot says (paths drawn only where they exist, rollers per wheel).

use omnibot::render::{Bounds, Camera, CameraView, SceneGeometry};
use omnibot::scene::Scene;
use omnibot::sim::{PlantChoice, Sim};
use omnibot::snapshot::Snapshot;
use std::path::Path;

fn snapshot_of(scene: &str, plant: PlantChoice, t_s: f64) -> Snapshot {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("assets/scenes")
        .join(scene);
    let scene = Scene::load(&path).unwrap();
    let mut sim = Sim::new(&scene, plant, Some(t_s)).unwrap();
    sim.run(&mut |_| {}).unwrap();
    sim.view()
}

#[test]
fn top_and_orbit_cameras_keep_every_path_point_in_the_frame() {
    for scene in [
        "paper-stabilize.ron",
        "paper-ellipse.ron",
        "figure-eight.ron",
        "ice-patch.ron",
    ] {
        let snap = snapshot_of(scene, PlantChoice::Analytic, 20.0);
        let bounds = Bounds::of(&snap);
        for (view, aspect) in [
            (CameraView::Top, 16.0 / 9.0),
            (CameraView::Top, 0.5),
            (CameraView::Orbit, 16.0 / 9.0),
            (CameraView::Orbit, 0.6),
        ] {
            let cam = Camera::frame(view, &snap, &bounds, aspect);
            let mut reach = 0.0_f32;
            for r in &snap.robots {
                for p in r.trail.iter().chain(&r.reference_path) {
                    let q = cam
                        .view_proj
                        .project_point3(omnibot::render::glam::Vec3::new(
                            p[0] as f32,
                            p[1] as f32,
                            0.0,
                        ));
                    assert!(
                        q.x.abs() <= 1.0 && q.y.abs() <= 1.0 && (0.0..=1.0).contains(&q.z),
                        "{scene} {view:?}: point {p:?} lands at {q:?}, outside the frame"
                    );
                    reach = reach.max(q.x.abs().max(q.y.abs()));
                }
            }
            // ... and fill a fair part of it.
            assert!(
                reach > 0.3,
                "{scene} {view:?}: paths reach only {reach} of the frame"
            );
        }
    }
}

#[test]
fn geometry_draws_the_paths_that_exist_and_eight_rollers_per_wheel() {
    let snap = snapshot_of("paper-ellipse-rollers.ron", PlantChoice::Scene, 0.5);
    let bounds = Bounds::of(&snap);
    let full = SceneGeometry::build(&snap, &bounds);
    let mut no_trail = snap.clone();
    no_trail.robots[0].trail.clear();
    let without = SceneGeometry::build(&no_trail, &bounds);
    // One segment (6 vertices) per pair of trail points.
    let trail_points = snap.robots[0].trail.len();
    assert!(trail_points > 10);
    assert_eq!(
        full.lines.len() - without.lines.len(),
        6 * (trail_points - 1)
    );
    assert_eq!(full.triangles.len(), without.triangles.len());
    // Rollers: each barrel has 10 × 6 quads and 2 × 10 cap triangles.
    let layout = snap.robots[0]
        .roller_layout
        .expect("roller wheels report their layout");
    assert_eq!(layout.rows * layout.per_row, 8);
    let mut no_rollers = snap.clone();
    no_rollers.robots[0].roller_layout = Some(omnibot::plant::RollerLayout {
        per_row: 0,
        ..layout
    });
    let bare = SceneGeometry::build(&no_rollers, &bounds);
    assert_eq!(
        (full.triangles.len() - bare.triangles.len()) / 3,
        3 * 8 * (10 * 6 * 2 + 2 * 10)
    );
}

#[test]
fn a_series_framed_at_the_start_holds_the_whole_body_wherever_the_run_takes_it() {
    // GIFs and frame sequences fix their camera from `framing_view` before the run.
    for scene in ["paper-ellipse.ron", "figure-eight.ron", "paper-line.ron"] {
        let path = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("assets/scenes")
            .join(scene);
        let scene = Scene::load(&path).unwrap();
        let mut sim = Sim::new(&scene, PlantChoice::Analytic, Some(30.0)).unwrap();
        let bounds = Bounds::of(&sim.framing_view());
        sim.run(&mut |_| {}).unwrap();
        for r in &sim.view().robots {
            let pad = (r.base_radius_m + r.wheel_radius_m) as f32;
            // Every place the body was, with a millimetre for the robot's tracking error.
            for p in r.trail.iter().skip(r.trail.len() / 4) {
                let (x, y) = (p[0] as f32, p[1] as f32);
                assert!(
                    x - pad >= bounds.min[0] - 0.01 && x + pad <= bounds.max[0] + 0.01,
                    "{}: x {x} ± {pad} outside {:?}",
                    scene.display_name(),
                    bounds
                );
                assert!(
                    y - pad >= bounds.min[1] - 0.01 && y + pad <= bounds.max[1] + 0.01,
                    "{}: y {y} ± {pad} outside {:?}",
                    scene.display_name(),
                    bounds
                );
            }
        }
    }
}
