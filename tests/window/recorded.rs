//! Recorded sessions end to end: a session driven under Xvfb with `--record` and `--telemetry`
//! (a goal click, a payload, keyboard driving, a controller switch, a spring pull, a pause, a look
//! back and B to go on from there) replays headless to its telemetry byte for byte, and in the
//! window to the instant it closed at.

use crate::common::temp_dir;
use crate::harness::{pixel_in, pose, window_session};
use std::process::Command;

const SCENE: &str = r#"Scene(
    name: "recorded",
    plant: Rapier(wheels: Contact, friction: Coulomb(wheel_n: 5.0, transverse_n: 5.0, smoothing_mps: 0.005)),
    duration_s: 60.0,
    seed: 4,
    robots: [
        (name: "a", controller: Adaptive(estimator: Composite),
         sensor: Encoders(), realism: (encoder_noise_counts: 0.5)),
        (name: "b", start: (x: 1.0, y: 0.5, theta: 0.0),
         reference: Ellipse(center_m: (1.0, 0.2), radii_m: (0.2, 0.3), omega_rad_s: 0.3, heading: Fixed(0.0))),
    ],
)"#;

fn entries(text: &str) -> Vec<serde_json::Value> {
    text.lines()
        .skip(1)
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}

#[test]
fn a_recorded_window_session_replays_to_the_same_telemetry_and_branches_as_it_did() {
    let dir = temp_dir("recorded");
    let scene = dir.join("scene.ron");
    std::fs::write(&scene, SCENE).unwrap();
    let (rec, live) = (dir.join("session.jsonl"), dir.join("live.csv"));
    let (gx, gy) = pixel_in(SCENE, 0.4, -0.3);
    let (ax, ay) = pixel_in(SCENE, 0.0, 0.0);
    let (sx, sy) = pixel_in(SCENE, 0.0, 0.4);
    let actions = format!(
        "xdotool mousemove --window \"$WID\" {gx} {gy} click 1\nsleep 1.2\n\
         xdotool key p\nsleep 0.6\n\
         xdotool keydown w\nsleep 0.8\nxdotool keyup w\nsleep 0.5\n\
         xdotool key space\nsleep 0.4\nxdotool key --repeat 10 --delay 40 comma\nsleep 0.3\n\
         xdotool key b\nsleep 0.8\n\
         xdotool key Tab\nsleep 0.5\n\
         xdotool mousemove --window \"$WID\" {ax} {ay}\nxdotool keydown ctrl mousedown 1\nsleep 0.2\n\
         xdotool mousemove --window \"$WID\" {sx} {sy}\nsleep 0.8\nxdotool mouseup 1 keyup ctrl\nsleep 0.5\n\
         xdotool key F9\nsleep 0.3\nxdotool key F9\nsleep 0.5"
    );
    let command = format!(
        "drive \"{}\" --top --size 800x450 --record \"{}\" --telemetry \"{}\"",
        scene.display(),
        rec.display(),
        live.display()
    );
    let state = window_session(&dir, &command, &actions, "xdotool key Escape");
    let text = std::fs::read_to_string(&rec).unwrap();
    let kinds: Vec<String> = entries(&text)
        .iter()
        .filter_map(|e| {
            let a = e.get("action")?;
            Some(match a {
                serde_json::Value::String(s) => s.clone(),
                serde_json::Value::Object(o) => o.keys().next()?.clone(),
                _ => return None,
            })
        })
        .collect();
    for kind in ["Schedule", "Steer", "Pause", "Branch", "SetController"] {
        assert!(kinds.iter().any(|k| k == kind), "no {kind} in {kinds:?}");
    }
    // The branch went a second back (ten looks of 0.1 s): the telemetry's time jumps back there.
    let live_text = std::fs::read_to_string(&live).unwrap();
    let times: Vec<f64> = live_text
        .lines()
        .skip(1)
        .map(|l| l.split(',').next().unwrap().parse().unwrap())
        .collect();
    let jump = times
        .windows(2)
        .find(|w| w[1] < w[0])
        .expect("the telemetry never goes back");
    assert!(
        (jump[0] - jump[1] - 1.0).abs() < 0.15,
        "went back {:.3} s",
        jump[0] - jump[1]
    );
    // Headless: the same telemetry, byte for byte, as far as the recording goes.
    let out = dir.join("replayed");
    let r = Command::new(env!("CARGO_BIN_EXE_omnibot"))
        .args(["replay", rec.to_str().unwrap(), "--no-render", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    // `--record`'s recording ends where F9 stopped it (0.8 s before the close).
    let replayed = std::fs::read_to_string(out.join("telemetry.csv")).unwrap();
    assert!(replayed.lines().count() + 400 > live_text.lines().count());
    assert!(
        live_text.starts_with(&replayed),
        "replayed telemetry differs"
    );
    // F9 stopped `--record`'s recording there; F9 again started a second one, which holds the
    // whole session from its start (the branch too) and replays to all of its telemetry.
    let second = dir.join("shots").join("omnibot-session-2.jsonl");
    let out2 = dir.join("replayed-2");
    let r = Command::new(env!("CARGO_BIN_EXE_omnibot"))
        .args(["replay", second.to_str().unwrap(), "--no-render", "--out"])
        .arg(&out2)
        .output()
        .unwrap();
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    assert!(std::fs::read_to_string(out2.join("telemetry.csv")).unwrap() == live_text);
    // In the window: played to the tick the session closed at, it stops there, the robots where
    // they were.
    let play = dir.join("play");
    std::fs::create_dir_all(&play).unwrap();
    let command = format!("replay \"{}\" --window --size 800x450", second.display());
    let t_end = state["t_s"].as_f64().unwrap();
    // At 8× (the physics is the same at any speed): under load the window keeps up with less.
    let wait = format!(
        "xdotool key --delay 80 plus plus plus\nsleep {:.0}",
        t_end / 2.0 + 5.0
    );
    let played = window_session(&play, &command, &wait, "xdotool key Escape");
    assert_eq!(played["t_s"], state["t_s"], "{played}");
    assert_eq!(pose(&played), pose(&state));
    assert_eq!(played["notice"], "the recording ends here");
}
