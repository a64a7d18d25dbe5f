//! The sandbox end to end, in a real window on an Xvfb server of each test's own, driven by
//! xdotool (`harness`): clicks, keys, selection, the camera, scene reloads, a window destroyed
//! from outside.

use crate::common::temp_dir;
use crate::harness::*;
use omnibot::render::Bounds;
use omnibot::scene::Scene;
use omnibot::sim::{PlantChoice, Sim};

#[test]
fn a_click_on_the_floor_sends_the_robot_there() {
    let dir = temp_dir("click");
    let target = (0.3, 0.2);
    let (px, py) = pixel_of(target.0, target.1);
    let state = drive(
        &dir,
        &format!("xdotool mousemove --window \"$WID\" {px} {py} click 1\nsleep 9"),
    );
    let goal = &state["last_goal"];
    let (gx, gy) = (goal[0].as_f64().unwrap(), goal[1].as_f64().unwrap());
    let miss = (gx - target.0).hypot(gy - target.1);
    assert!(
        miss < 0.05,
        "goal ({gx:.3}, {gy:.3}) is {miss:.3} m from the click"
    );
    let p = pose(&state);
    let off = (p[0] - gx).hypot(p[1] - gy);
    assert!(
        off < 0.05,
        "robot at ({:.3}, {:.3}), {off:.3} m from its goal",
        p[0],
        p[1]
    );
    // The screenshot shows the scene: not blank, and the robot's blue chassis in it.
    let img = screenshot(&dir);
    assert_eq!(img.dimensions(), (SIZE.0 - PANEL_PX, SIZE.1));
    let mut colours: Vec<[u8; 4]> = img.pixels().map(|p| p.0).collect();
    colours.sort_unstable();
    colours.dedup();
    assert!(colours.len() > 20, "only {} colours: blank?", colours.len());
    let blue = img
        .pixels()
        .filter(|p| p[2] > 120 && p[0] < 60 && p[1] > 70 && p[1] < 140)
        .count();
    assert!(blue > 100, "only {blue} robot pixels");
    let rtf = state["real_time_factor"].as_f64().unwrap();
    assert!(rtf > 0.5, "real-time factor {rtf}");
}

#[test]
fn holding_d_drives_the_robot_along_plus_x() {
    let dir = temp_dir("keys");
    let state = drive(&dir, "xdotool keydown d\nsleep 1\nxdotool keyup d\nsleep 2");
    let p = pose(&state);
    assert!(p[0] > 0.1, "robot moved only {:.3} m along x", p[0]);
    assert!(
        p[1].abs() < 0.03 && p[2].abs() < 0.02,
        "robot drifted: {p:?}"
    );
    screenshot(&dir);
}

/// Keys that stop when let go: Q held 0.8 s turns the robot about 0.3 rad, and it stops there (it
/// once went on turning to 0.6 rad, its reference easing to a stop over two seconds).
#[test]
fn a_released_turn_key_stops_the_robot_where_it_was_let_go() {
    let dir = temp_dir("turn-stop");
    let state = drive(
        &dir,
        "xdotool keydown q\nsleep 0.8\nxdotool keyup q\nsleep 3",
    );
    let p = pose(&state);
    assert!(
        p[2] > 0.1 && p[2] < 0.45,
        "heading {:.3} rad after a 0.8 s turn: {state}",
        p[2]
    );
    assert!(p[0].abs() < 0.02 && p[1].abs() < 0.02, "{p:?}");
}

/// Driving with the keys keeps the floor as it was: the hand-driven reference was once drawn 90 s
/// ahead at constant acceleration, a dark line kilometres long from the robot to the edge of the
/// screen, and the grid coarsened to match.
#[test]
fn keyboard_driving_keeps_the_floor_grid_and_draws_no_line_off_the_screen() {
    let dir = temp_dir("keys-grid");
    drive_until(
        &dir,
        SCENE,
        "xdotool key F12\nsleep 0.5\nxdotool keydown d\nsleep 0.7\nxdotool key F12\nsleep 0.5",
        "xdotool keyup d\nsleep 0.3\nxdotool key Escape",
    );
    let mut shots: Vec<_> = std::fs::read_dir(dir.join("shots"))
        .unwrap()
        .filter_map(|e| e.ok().map(|e| e.path()))
        .collect();
    shots.sort();
    assert_eq!(shots.len(), 2, "{shots:?}");
    let [before, driving] = [&shots[0], &shots[1]].map(|p| image::open(p).unwrap().to_rgba8());
    let luma =
        |p: &image::Rgba<u8>| (u32::from(p[0]) * 3 + u32::from(p[1]) * 6 + u32::from(p[2])) / 10;
    // Grid lines: pixels a little darker than the floor, away from the robot in the middle.
    let grid = |img: &image::RgbaImage| {
        let (w, h) = img.dimensions();
        img.enumerate_pixels()
            .filter(|(x, y, _)| {
                let (dx, dy) = (
                    f64::from(*x) - f64::from(w) / 2.0,
                    f64::from(*y) - f64::from(h) / 2.0,
                );
                dx.hypot(dy) > f64::from(h) / 3.0
            })
            .filter(|(_, _, p)| (150..215).contains(&luma(p)))
            .count()
    };
    let (g0, g1) = (grid(&before), grid(&driving));
    assert!(
        g1 as f64 > 0.6 * g0 as f64 && (g1 as f64) < 1.6 * g0 as f64,
        "grid pixels {g0} before driving, {g1} while driving"
    );
    // Nothing dark and grey (not the red and green axes) on the frame's edges: the robot, 0.1 m
    // on, is well inside.
    let (w, h) = driving.dimensions();
    let dark_edge = driving
        .enumerate_pixels()
        .filter(|(x, y, _)| *x < 2 || *y < 2 || *x + 2 >= w || *y + 2 >= h)
        .filter(|(_, _, p)| {
            let (hi, lo) = (p[0].max(p[1]).max(p[2]), p[0].min(p[1]).min(p[2]));
            luma(p) < 120 && hi - lo < 40
        })
        .count();
    assert_eq!(dark_edge, 0, "dark pixels on the edge while driving");
}

/// In the robot's frame (F), W drives along the heading mark, its +x: it once drove 90° off it.
#[test]
fn robot_frame_w_drives_along_the_heading_mark() {
    let dir = temp_dir("robot-frame");
    let state = drive(
        &dir,
        "xdotool key f\nsleep 0.3\nxdotool keydown w\nsleep 1\nxdotool keyup w\nsleep 2",
    );
    let p = pose(&state);
    assert!(
        p[0] > 0.1,
        "robot moved only {:.3} m along its heading: {p:?}",
        p[0]
    );
    assert!(p[1].abs() < 0.03, "robot drifted sideways: {p:?}");
}

/// Two robots on ellipses of their own, the first adaptive, the second with fixed gains.
const ELLIPSES: &str = r#"Scene(
    name: "two-ellipses",
    duration_s: 60.0,
    robots: [
        (name: "a", start: (x: 0.2), reference: Ellipse(radii_m: (0.2, 0.3), omega_rad_s: 0.5)),
        (name: "b", start: (x: 1.7), controller: Fixed(),
         reference: Ellipse(center_m: (1.5, 0.0), radii_m: (0.2, 0.3), omega_rad_s: 0.5)),
    ],
)"#;

fn robot_field(state: &serde_json::Value, k: usize, field: &str) -> [f64; 3] {
    let p = &state["robots"][k][field];
    [0, 1, 2].map(|i| p[i].as_f64().unwrap())
}

#[test]
fn every_robot_follows_its_scene_reference_until_the_user_takes_it() {
    let dir = temp_dir("scene-ref");
    let state = drive_scene(&dir, ELLIPSES, "sleep 5");
    for (k, start_x) in [(0, 0.2), (1, 1.7)] {
        let r = robot_field(&state, k, "reference_pose");
        let p = robot_field(&state, k, "pose");
        let moved = (r[0] - start_x).hypot(r[1]);
        assert!(
            moved > 0.1,
            "robot {k}: its reference stayed {moved:.3} m from the start"
        );
        let lag = (p[0] - r[0]).hypot(p[1] - r[1]);
        assert!(lag < 0.05, "robot {k}: {lag:.3} m behind its reference");
    }
}

/// Two robots with controllers of their own: the paper's law on 24 V, and a composite estimator
/// on a 12 V supply without e-modification on k̂.
const OWN_LAWS: &str = r#"Scene(
    duration_s: 60.0,
    robots: [
        (name: "a", start: (x: -0.5, y: 0.0, theta: 0.0), controller: Adaptive(estimator: Paper),
         reference: Goal(pose: (x: -0.5, y: 0.6, theta: 0.0))),
        (name: "b", start: (x: 0.5, y: 0.0, theta: 0.0), params: (voltage_limit_v: 12.0),
         controller: Adaptive(estimator: Composite(huber_n: 3.0), tau_k: None, m_hat0: 30.0),
         reference: Goal(pose: (x: 0.5, y: 0.6, theta: 0.0))),
    ],
)"#;

/// The panel shows the selected robot's own controller, and Tab (which goes through the panel's
/// code) changes only the law: the composite robot on 12 V stays a composite robot on 12 V
/// (it once came back with the paper's estimator and the first robot's 24 V).
#[test]
fn the_panel_and_tab_keep_the_selected_robots_own_controller() {
    let dir = temp_dir("own-laws");
    let state = drive_scene(
        &dir,
        OWN_LAWS,
        "xdotool key n\nsleep 1\nxdotool key Tab\nsleep 1\nxdotool key Tab\nsleep 1",
    );
    assert_eq!(state["selected"], "b", "{state}");
    assert_eq!(state["controller"], "adaptive", "{state}");
    let b = &state["robots"][1]["controller"];
    assert_eq!(b["voltage_limit_v"], 12.0, "{state}");
    let spec = &b["spec"]["Adaptive"];
    assert_eq!(spec["estimator"]["Composite"]["huber_n"], 3.0, "{state}");
    assert!(spec["tau_k"].is_null(), "{state}");
    let shown = &state["panel"]["loaded"];
    assert_eq!(shown["composite"], true, "{state}");
    assert_eq!(shown["tau_k_on"], false, "{state}");
    assert_eq!(shown["voltage_limit_v"], 12.0, "{state}");
    // The other robot untouched, and the estimates carried through the switches.
    assert_eq!(
        state["robots"][0]["controller"]["spec"]["Adaptive"]["estimator"], "Paper",
        "{state}"
    );
    let m_hat = state["robots"][1]["estimates"][0].as_f64().unwrap();
    assert!((25.0..45.0).contains(&m_hat), "m̂ = {m_hat}: {state}");
}

/// Shift+P takes the last payload off, or says there is none: it once took 10 kg off the robot
/// itself (two presses: 35 → 15 kg; four: −5 kg, the robot chattering at ±24 V).
#[test]
fn shift_p_takes_a_payload_off_and_never_the_robots_own_mass() {
    let dir = temp_dir("shift-p");
    let none = drive(
        &dir,
        "xdotool key shift+p\nsleep 0.5\nxdotool key shift+p\nsleep 0.5\nxdotool key shift+p\nsleep 0.5",
    );
    let robot = &none["robots"][0];
    assert_eq!(robot["mass_kg"], 35.0, "{none}");
    let notice = none["notice"].as_str().unwrap_or_default();
    assert!(notice.contains("no payload to take off"), "{none}");
    let on_off = drive(
        &dir,
        "xdotool key p\nsleep 0.5\nxdotool key p\nsleep 0.5\nxdotool key shift+p\nsleep 0.5",
    );
    // Two on, the last one off.
    let robot = &on_off["robots"][0];
    assert!(
        (robot["mass_kg"].as_f64().unwrap() - 45.0).abs() < 1e-9,
        "{on_off}"
    );
    assert!(on_off["notice"].is_null(), "{on_off}");
}

#[test]
fn tab_switches_the_controller_and_the_hotkeys_still_work_after_it() {
    let dir = temp_dir("tab");
    // Tab, then Space (pause): both must reach the sandbox; Escape (the harness's last key) quits.
    let state = drive(
        &dir,
        "xdotool key Tab\nsleep 0.5\nxdotool key space\nsleep 0.5",
    );
    assert_eq!(state["controller"], "fixed", "{state}");
    assert_eq!(state["paused"], true, "{state}");
}

#[test]
fn the_real_time_factor_is_of_the_last_seconds_not_since_launch() {
    let dir = temp_dir("rtf");
    // Three seconds in, reset: the factor since launch would read about zero.
    let state = drive(&dir, "sleep 3\nxdotool key r\nsleep 4");
    let recent = state["recent_real_time_factor"].as_f64().unwrap();
    assert!(recent > 0.6, "recent real-time factor {recent}");
}

#[test]
fn a_shift_click_after_a_finished_path_starts_a_new_one_from_the_robot() {
    let dir = temp_dir("waypoints");
    let (ax, ay) = pixel_of(0.3, 0.0);
    let (bx, by) = pixel_of(0.0, 0.3);
    let actions = format!(
        "xdotool mousemove --window \"$WID\" {ax} {ay} keydown shift click 1 keyup shift\nsleep 8\n\
         xdotool mousemove --window \"$WID\" {bx} {by} keydown shift click 1 keyup shift\nsleep 8"
    );
    let state = drive(&dir, &actions);
    assert_eq!(state["waypoints"], 1, "{state}");
    let p = pose(&state);
    assert!(
        (p[0] - 0.0).hypot(p[1] - 0.3) < 0.05,
        "robot at {p:?}, not at the second click"
    );
}

#[test]
fn the_idle_panel_is_copied_not_redrawn_and_quit_after_closes_the_window() {
    let dir = temp_dir("panel-copies");
    // No Escape: the window closes itself after 8 s. The help (H) lies over the 3D view for the
    // last 3 s.
    let state = drive_with(&dir, SCENE, "--quit-after 8", "sleep 3\nxdotool key h", "");
    let frames = state["frames"].as_u64().unwrap();
    let count = |k: &str| state["panel_frames"][k].as_u64().unwrap();
    let (drawn, copied, blended) = (count("drawn"), count("copied"), count("blended"));
    // Its figures refresh ten times a second: the rest of the frames reuse the last picture.
    assert!(
        drawn <= 8 * 11 + 5,
        "panel drawn {drawn} times in 8 s: {state}"
    );
    assert!(copied > 0 && blended > 0, "{state}");
    assert_eq!(copied + blended, frames, "{state}");
}

#[test]
fn a_window_destroyed_from_outside_ends_the_session_cleanly() {
    let dir = temp_dir("windowclose");
    // The window goes without a close request: the surface is gone under the renderer.
    let state = drive_until(&dir, SCENE, "sleep 1", "xdotool windowclose \"$WID\"");
    assert!(state["frames"].as_u64().unwrap() > 0, "{state}");
}

#[test]
fn n_selects_the_next_robot_and_clicks_then_act_on_it_alone() {
    let dir = temp_dir("select");
    let (px, py) = pixel_in(ELLIPSES, 1.5, -0.45);
    let actions = format!(
        "xdotool key n\nsleep 0.3\nxdotool mousemove --window \"$WID\" {px} {py} click 1\nsleep 6"
    );
    let state = drive_scene(&dir, ELLIPSES, &actions);
    assert_eq!(state["selected"], "b", "{state}");
    let goal = &state["robots"][1]["goal"];
    let (gx, gy) = (goal[0].as_f64().unwrap(), goal[1].as_f64().unwrap());
    assert!(
        (gx - 1.5).hypot(gy + 0.45) < 0.05,
        "b's goal ({gx:.3}, {gy:.3})"
    );
    let p = robot_field(&state, 1, "pose");
    assert!(
        (p[0] - gx).hypot(p[1] - gy) < 0.05,
        "b at {p:?}, not at its goal"
    );
    // a goes on along its ellipse, near its reference.
    let (ra, pa) = (
        robot_field(&state, 0, "reference_pose"),
        robot_field(&state, 0, "pose"),
    );
    assert!(
        (ra[0] - pa[0]).hypot(ra[1] - pa[1]) < 0.05,
        "a left its ellipse: {pa:?} vs {ra:?}"
    );
}

#[test]
fn t_and_r_keep_the_zoom_and_c_follows_the_robot() {
    let dir = temp_dir("camera");
    let (px, py) = pixel_of(0.0, 0.0);
    let actions = format!(
        "xdotool mousemove --window \"$WID\" {px} {py}\nxdotool click --repeat 4 --delay 100 4\nsleep 0.3\n\
         xdotool key t\nsleep 0.3\nxdotool key r\nsleep 0.5\nxdotool key c\n\
         xdotool keydown d\nsleep 1\nxdotool keyup d\nsleep 1.5"
    );
    let state = drive(&dir, &actions);
    let cam = &state["camera"];
    assert_eq!(cam["top"], false, "{state}");
    let (dist, hh) = (
        cam["distance_m"].as_f64().unwrap(),
        cam["top_half_height_m"].as_f64().unwrap(),
    );
    // The orbit view shows at its target what the zoomed top view showed: one scale.
    let shown = dist * (20f64).to_radians().tan();
    assert!(
        (shown - hh).abs() < 0.01 * hh,
        "orbit shows {shown:.3} m, top showed {hh:.3} m"
    );
    // Zoomed in (four clicks: 0.9 a notch, one or two notches a click) and kept through T and R.
    let scene = Scene::parse(SCENE, "drive-test").unwrap();
    let snap = Sim::new(&scene, PlantChoice::Scene, Some(60.0))
        .unwrap()
        .view();
    let b = Bounds::of(&snap);
    let aspect = f64::from(SIZE.0 - PANEL_PX) / f64::from(SIZE.1);
    let first = (1.06 * 0.5 * f64::from(b.max[1] - b.min[1]))
        .max(1.06 * 0.5 * f64::from(b.max[0] - b.min[0]) / aspect);
    assert!(
        hh < 0.7 * first,
        "top half height {hh:.3} of the first {first:.3}: the zoom was lost"
    );
    // Following: the view's centre is on the robot, which moved along x.
    let p = pose(&state);
    let t = &cam["target"];
    let (tx, ty) = (t[0].as_f64().unwrap(), t[1].as_f64().unwrap());
    assert!(
        p[0] > 0.1 && (tx - p[0]).hypot(ty - p[1]) < 0.01,
        "target ({tx:.3}, {ty:.3}), robot {p:?}"
    );
}

#[test]
fn the_scene_file_reloads_when_it_changes_on_disk() {
    let dir = temp_dir("reload");
    let scene = dir.join("scene.ron");
    // The harness writes SCENE there; rewrite it while the window runs.
    let edited = SCENE.replace("name: \"robot\"", "name: \"edited\", start: (x: 0.5)");
    let edited_path = dir.join("edited.ron");
    std::fs::write(&edited_path, &edited).unwrap();
    let actions = format!(
        "sleep 1\ncp '{}' '{}'\ntouch '{}'\nsleep 2",
        edited_path.display(),
        scene.display(),
        scene.display()
    );
    let state = drive(&dir, &actions);
    assert_eq!(state["robots"][0]["name"], "edited", "{state}");
    let p = pose(&state);
    assert!(
        (p[0] - 0.5).abs() < 0.02,
        "robot at {p:?}, not at the edited start"
    );
}

#[test]
fn paused_the_sandbox_steps_10_ms_a_press_and_looks_back_along_its_timeline() {
    let dir = temp_dir("timeline");
    let actions = "sleep 2\nxdotool key space\nsleep 0.5\nxdotool key F12\nsleep 0.5\n\
                   xdotool key --repeat 20 --delay 60 period\nsleep 0.5\nxdotool key F12\nsleep 0.5\n\
                   xdotool key --repeat 3 --delay 60 comma\nsleep 0.3\nxdotool key period\nsleep 0.3";
    let state = drive(&dir, actions);
    assert_eq!(state["paused"], true, "{state}");
    let back = state["looking_back_s"].as_f64().unwrap();
    assert!(
        (back - 0.2).abs() < 1e-9,
        "looking back {back} s, not 0.3 − 0.1"
    );
    // Screenshots are named by simulated time: twenty steps of 10 ms between the first two.
    let mut times: Vec<f64> = std::fs::read_dir(dir.join("shots"))
        .unwrap()
        .filter_map(|e| {
            let name = e.ok()?.file_name().to_string_lossy().into_owned();
            name.strip_prefix("omnibot-")?
                .strip_suffix("s.png")?
                .parse()
                .ok()
        })
        .collect();
    times.sort_by(f64::total_cmp);
    assert!(times.len() >= 2, "{times:?}");
    // The names round to 0.1 s (a tie such as 3.65 s may go either way); the state's time is
    // exact: the paused instant plus twenty steps, looking back and forward again leaving it.
    let t_s = state["t_s"].as_f64().unwrap();
    assert!(
        (t_s - times[0] - 0.2).abs() <= 0.05 + 1e-9,
        "steps moved {:.3} s from the first shot's {:.1} s: {times:?}",
        t_s - times[0],
        times[0]
    );
    assert!((times[1] - t_s).abs() <= 0.05 + 1e-9, "{t_s} s, {times:?}");
}

#[test]
fn ctrl_drag_pulls_the_robot_with_a_spring() {
    let dir = temp_dir("spring");
    let (rx, ry) = pixel_of(0.0, 0.0);
    let (tx, ty) = pixel_of(0.4, 0.0);
    let actions = format!(
        "xdotool mousemove --window \"$WID\" {rx} {ry}\nxdotool keydown ctrl mousedown 1\nsleep 0.3\n\
         xdotool mousemove --window \"$WID\" {tx} {ty}\nsleep 3"
    );
    let state = drive(&dir, &actions);
    assert_eq!(state["spring"]["robot"], "robot", "{state}");
    let p = pose(&state);
    // Held at rest by its controller at the origin, pulled 0.4 m along +x by 300 N/m.
    assert!(p[0] > 0.1 && p[1].abs() < 0.05, "robot at {p:?}");
}

#[test]
fn shift_f12_captures_the_whole_window_with_the_panel() {
    let dir = temp_dir("window-shot");
    drive(&dir, "sleep 1\nxdotool key shift+F12\nsleep 1");
    let img = window_shot(&dir);
    assert_eq!(img.dimensions(), SIZE);
    // The panel's strip on the right is egui's, not the 3D view's light ground: many dark or
    // text pixels there, and the 3D view's robot blue on the left.
    let panel_dark = (SIZE.0 - PANEL_PX + 10..SIZE.0)
        .flat_map(|x| (0..SIZE.1).map(move |y| (x, y)))
        .filter(|&(x, y)| {
            let p = img.get_pixel(x, y).0;
            u32::from(p[0]) + u32::from(p[1]) + u32::from(p[2]) < 3 * 120
        })
        .count();
    assert!(
        panel_dark > 2000,
        "only {panel_dark} dark pixels where the panel is"
    );
    let blue = img
        .pixels()
        .filter(|p| p[2] > 120 && p[0] < 60 && p[1] > 70 && p[1] < 140)
        .count();
    assert!(blue > 100, "only {blue} robot pixels");
}

#[test]
fn k_shows_the_contacts_their_forces_and_the_zones_friction() {
    let dir = temp_dir("contacts");
    let scene = r#"Scene(
    name: "contacts-test",
    plant: Rapier(wheels: Contact, zones: [(min_m: (0.5, -0.5), max_m: (1.5, 0.5), mu: 0.1)]),
    duration_s: 60.0,
    robots: [(name: "robot", controller: Adaptive(k_hat0: 15.0))],
)"#;
    let state = drive_scene(
        &dir,
        scene,
        "sleep 1\nxdotool key k\nsleep 1\nxdotool key shift+F12\nsleep 1",
    );
    assert_eq!(state["show_contacts"], true, "{state}");
    let contacts = state["contacts"].as_array().unwrap();
    assert_eq!(contacts.len(), 3, "one per wheel: {contacts:?}");
    let load: f64 = contacts
        .iter()
        .map(|c| c["force_n"][2].as_f64().unwrap())
        .sum();
    assert!(
        (load - 35.0 * 9.81).abs() < 10.0,
        "the wheels carry {load} N"
    );
    let img = window_shot(&dir);
    // The contact dots' magenta, and the zone's label on its light box.
    let magenta = img
        .pixels()
        .filter(|p| p[0] > 150 && p[1] < 90 && p[2] > 80 && p[2] < 160)
        .count();
    assert!(magenta > 20, "only {magenta} contact-mark pixels");
}

#[test]
fn p_on_a_composite_robot_sends_its_mass_estimate_to_the_new_mass() {
    let dir = temp_dir("composite-payload");
    // The composite robot is selected first; at 4× it finds its mass, then the 10 kg of P, all
    // before the scene's own payload at 60 s.
    let state = drive_scene(
        &dir,
        include_str!("../../assets/scenes/adaptation.ron"),
        "sleep 1\nxdotool key equal equal\nsleep 2\nxdotool key p\nsleep 5",
    );
    let r = &state["robots"][0];
    assert_eq!(r["name"], "composite", "{state}");
    let mass = r["mass_kg"].as_f64().unwrap();
    let m_hat = r["estimates"][0].as_f64().unwrap();
    assert!((mass - 45.0).abs() < 1e-9, "true mass {mass} kg");
    assert!(
        (m_hat - mass).abs() < 0.05 * mass,
        "m̂ = {m_hat} kg for {mass} kg at t = {}",
        state["t_s"]
    );
}
