//! Headless screenshot tests: fixed scenes at fixed times drawn on the software adapter and compared
//! with the golden PNGs in tests/golden/.
//!
//! Tolerance: a pixel differs when any channel differs by more than `CHANNEL_TOLERANCE` (of 255);
//! a test fails when more than `MAX_DIFFERING_SHARE` of the pixels differ. On this machine the
//! software rasterisers (lavapipe and llvmpipe) give identical bytes, so the slack only absorbs
//! rounding on other CPUs; a missing path changes far more pixels than it allows (see
//! `a_renderer_that_drops_the_paths_fails_the_comparison`).
//!
//! On failure NAME-actual.png and NAME-diff.png are written beside the golden; `OMNIBOT_BLESS=1`
//! rewrites the goldens. A missing adapter fails these tests: CI installs lavapipe.

use image::RgbaImage;
use omnibot::render::{AdapterChoice, CameraView, RenderOptions, Renderer};
use omnibot::scene::Scene;
use omnibot::sim::{PlantChoice, Sim};
use omnibot::snapshot::Snapshot;
use std::path::{Path, PathBuf};

const CHANNEL_TOLERANCE: u8 = 8;
const MAX_DIFFERING_SHARE: f64 = 0.0005;

fn scene_path(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("assets/scenes")
        .join(name)
}

fn golden_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/golden")
}

fn snapshot_at(scene: &str, t_s: f64) -> Snapshot {
    let scene = Scene::load(&scene_path(scene)).expect("shipped scene loads");
    let mut sim = Sim::new(&scene, PlantChoice::Scene, None).expect("scene builds");
    while !sim.is_done() && sim.time_s() + 0.5 * scene.dt_s < t_s {
        sim.advance(&mut |_| {}).expect("scene runs");
    }
    sim.view()
}

fn renderer() -> Renderer {
    Renderer::new(&AdapterChoice::Software).unwrap_or_else(|e| {
        panic!("screenshot tests need a software adapter (apt-get install mesa-vulkan-drivers libvulkan1): {e}")
    })
}

fn draw(snap: &Snapshot, camera: CameraView) -> RgbaImage {
    let opts = RenderOptions {
        width: 1280,
        height: 720,
        camera,
    };
    renderer().render(snap, &opts).expect("frame renders")
}

/// Share of pixels that differ by more than the tolerance, and a picture of where.
fn compare(golden: &RgbaImage, actual: &RgbaImage) -> (f64, RgbaImage) {
    assert_eq!(
        golden.dimensions(),
        actual.dimensions(),
        "image sizes differ"
    );
    let mut diff = RgbaImage::new(golden.width(), golden.height());
    let mut differing = 0usize;
    for ((g, a), d) in golden.pixels().zip(actual.pixels()).zip(diff.pixels_mut()) {
        let worst = (0..3).map(|c| g[c].abs_diff(a[c])).max().unwrap_or(0);
        if worst > CHANNEL_TOLERANCE {
            differing += 1;
            *d = image::Rgba([255, 0, 0, 255]);
        } else {
            // The golden, faded, for orientation.
            let grey = ((u16::from(g[0]) + u16::from(g[1]) + u16::from(g[2])) / 3) as u8;
            let faded = 192 + grey / 4;
            *d = image::Rgba([faded, faded, faded, 255]);
        }
    }
    let share = differing as f64 / f64::from(golden.width() * golden.height());
    (share, diff)
}

fn check_golden(name: &str, actual: &RgbaImage) {
    let dir = golden_dir();
    let golden_path = dir.join(format!("{name}.png"));
    if std::env::var_os("OMNIBOT_BLESS").is_some_and(|v| v == "1") {
        std::fs::create_dir_all(&dir).expect("golden dir");
        actual.save(&golden_path).expect("write golden");
        eprintln!("blessed {}", golden_path.display());
        return;
    }
    let golden = image::open(&golden_path)
        .unwrap_or_else(|e| {
            panic!(
                "{}: cannot read the golden ({e}); run with OMNIBOT_BLESS=1 to create it",
                golden_path.display()
            )
        })
        .to_rgba8();
    let (share, diff) = compare(&golden, actual);
    if share > MAX_DIFFERING_SHARE {
        let actual_path = dir.join(format!("{name}-actual.png"));
        let diff_path = dir.join(format!("{name}-diff.png"));
        actual.save(&actual_path).expect("write actual");
        diff.save(&diff_path).expect("write diff");
        panic!(
            "{name}: {:.3} % of pixels differ by more than {CHANNEL_TOLERANCE}/255 from {} (allowed {:.3} %); see {} and {}",
            share * 100.0,
            golden_path.display(),
            MAX_DIFFERING_SHARE * 100.0,
            actual_path.display(),
            diff_path.display()
        );
    }
}

#[test]
fn stabilization_fan_of_eight_paths_from_the_top() {
    let snap = snapshot_at("paper-stabilize.ron", 20.0);
    assert_eq!(snap.robots.len(), 8);
    check_golden("paper-stabilize-top", &draw(&snap, CameraView::Top));
}

#[test]
fn ellipse_at_thirty_seconds_in_the_orbit_view() {
    let snap = snapshot_at("paper-ellipse.ron", 30.0);
    check_golden("paper-ellipse-orbit-30s", &draw(&snap, CameraView::Orbit));
}

#[test]
fn close_up_of_a_wheel_and_its_rollers() {
    let snap = snapshot_at("paper-ellipse-rollers.ron", 2.0);
    assert_eq!(
        snap.robots[0].roller_angles_rad[0].len(),
        8,
        "rollers in the snapshot"
    );
    check_golden(
        "wheel-rollers-closeup",
        &draw(&snap, CameraView::Wheel { robot: 0, wheel: 0 }),
    );
}

#[test]
fn a_renderer_that_drops_the_paths_fails_the_comparison() {
    // What the tolerance must catch: the same frames with the actual paths left out.
    for (scene, t, camera, name) in [
        (
            "paper-stabilize.ron",
            20.0,
            CameraView::Top,
            "paper-stabilize-top",
        ),
        (
            "paper-ellipse.ron",
            30.0,
            CameraView::Orbit,
            "paper-ellipse-orbit-30s",
        ),
    ] {
        let mut snap = snapshot_at(scene, t);
        for r in &mut snap.robots {
            r.trail.clear();
        }
        let golden = image::open(golden_dir().join(format!("{name}.png")))
            .expect("golden exists")
            .to_rgba8();
        let (share, _) = compare(&golden, &draw(&snap, camera));
        assert!(
            share > 4.0 * MAX_DIFFERING_SHARE,
            "{name}: dropping the paths changed only {:.4} % of pixels",
            share * 100.0
        );
    }
}

#[test]
fn the_same_frame_twice_gives_identical_png_bytes() {
    let snap = snapshot_at("paper-ellipse.ron", 10.0);
    let mut r = renderer();
    let opts = RenderOptions {
        width: 640,
        height: 360,
        camera: CameraView::Orbit,
    };
    let png = |img: RgbaImage| {
        let mut bytes = Vec::new();
        img.write_to(
            &mut std::io::Cursor::new(&mut bytes),
            image::ImageFormat::Png,
        )
        .expect("encode");
        bytes
    };
    let first = png(r.render(&snap, &opts).expect("frame"));
    let second = png(r.render(&snap, &opts).expect("frame"));
    // A fresh device too: nothing carried over between renderers changes the picture.
    let third = png(renderer().render(&snap, &opts).expect("frame"));
    assert!(
        first == second && second == third,
        "PNG bytes differ between renders"
    );
}

#[test]
fn frames_have_the_requested_size_and_show_the_robot_colour() {
    let snap = snapshot_at("paper-ellipse.ron", 5.0);
    let img = renderer()
        .render(
            &snap,
            &RenderOptions {
                width: 333,
                height: 217,
                camera: CameraView::Top,
            },
        )
        .expect("frame");
    assert_eq!(img.dimensions(), (333, 217));
    // The first robot is drawn in Tableau blue (31, 119, 180), lit from above.
    let blue = img
        .pixels()
        .filter(|p| p[2] > 120 && p[0] < 60 && p[1] > 70 && p[1] < 140)
        .count();
    assert!(blue > 500, "only {blue} robot-coloured pixels");
}
