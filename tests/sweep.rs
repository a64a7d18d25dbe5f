//! `omnibot sweep`: shards merged give the lines of one run, an interrupted sweep resumes without
//! redoing finished runs, failing runs are recorded and the sweep goes on, bad input is refused.

mod common;

use common::{omnibot, scene_path, temp_dir};
use std::path::Path;
use std::process::Output;

/// A short scene: 3 s of the ellipse.
fn short_scene(dir: &Path) -> String {
    let text = std::fs::read_to_string(scene_path("paper-ellipse.ron"))
        .unwrap()
        .replace("duration_s: 60.0", "duration_s: 3.0");
    let path = dir.join("short.ron");
    std::fs::write(&path, text).unwrap();
    path.to_string_lossy().into_owned()
}

const GRID: [&str; 4] = [
    "--param",
    "mass=30..45:4",
    "--param",
    "robots.0.controller.Adaptive.k_p.*=4..6:2",
];

fn sweep(scene: &str, out: &Path, extra: &[&str]) -> Output {
    let mut args = vec!["sweep", scene];
    args.extend(GRID);
    args.extend(extra);
    args.extend(["--out", out.to_str().unwrap()]);
    let o = omnibot(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    o
}

#[test]
fn four_shards_merged_give_the_lines_of_one_run() {
    let dir = temp_dir("shards");
    let scene = short_scene(&dir);
    sweep(&scene, &dir.join("whole"), &[]);
    let whole = std::fs::read_to_string(dir.join("whole/runs.jsonl")).unwrap();
    assert_eq!(whole.lines().count(), 8);
    let mut files = Vec::new();
    for i in 1..=4 {
        let shard = format!("{i}/4");
        sweep(&scene, &dir.join(format!("s{i}")), &["--shard", &shard]);
        let f = dir.join(format!("s{i}/runs-shard-{i}-of-4.jsonl"));
        assert_eq!(std::fs::read_to_string(&f).unwrap().lines().count(), 2);
        files.push(f.to_string_lossy().into_owned());
    }
    let merged = dir.join("merged");
    let mut args = vec!["sweep-merge", "--out", merged.to_str().unwrap()];
    args.extend(files.iter().map(String::as_str));
    let o = omnibot(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(
        std::fs::read_to_string(merged.join("runs.jsonl")).unwrap(),
        whole
    );
    assert!(merged.join("sweep.png").exists() && dir.join("whole/sweep.png").exists());
    // Lines carry their parameters and summary; k_p.* set every gain.
    let first: serde_json::Value = serde_json::from_str(whole.lines().next().unwrap()).unwrap();
    assert_eq!(first["params"][0], serde_json::json!(["mass", 30.0]));
    assert_eq!(first["ok"], serde_json::json!(true));
    assert!(first["summary"]["robots"][0]["rms_position_error_m"].is_f64());
}

#[test]
fn an_interrupted_sweep_keeps_its_lines_and_resumes() {
    let dir = temp_dir("resume");
    let scene = short_scene(&dir);
    sweep(&scene, &dir.join("whole"), &[]);
    let whole = std::fs::read_to_string(dir.join("whole/runs.jsonl")).unwrap();
    // As if killed while writing the fourth line.
    let lines: Vec<&str> = whole.lines().collect();
    let torn = format!(
        "{}\n{}\n{}\n{}",
        lines[0],
        lines[1],
        lines[2],
        &lines[3][..20]
    );
    std::fs::create_dir_all(dir.join("again")).unwrap();
    std::fs::write(dir.join("again/runs.jsonl"), torn).unwrap();
    let o = sweep(&scene, &dir.join("again"), &[]);
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        stdout.contains("(5 new, 3 already there, 0 failed)"),
        "{stdout}"
    );
    assert_eq!(
        std::fs::read_to_string(dir.join("again/runs.jsonl")).unwrap(),
        whole
    );
}

#[test]
fn failing_runs_are_recorded_with_their_reason_and_the_sweep_goes_on() {
    let dir = temp_dir("fail");
    let scene = scene_path("paper-line-faithful.ron");
    let out = dir.join("out");
    // Negative mass is refused by the scene; the printed law flings the Rapier robot off.
    let o = omnibot(&[
        "sweep",
        scene.to_str().unwrap(),
        "--plant",
        "rapier",
        "--param",
        "mass=-5..35:3",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = std::fs::read_to_string(out.join("runs.jsonl")).unwrap();
    let lines: Vec<serde_json::Value> = text
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), 3);
    assert!(lines.iter().all(|l| l["ok"] == serde_json::json!(false)));
    let e0 = lines[0]["error"].as_str().unwrap();
    assert!(e0.contains("expected a finite number > 0, got -5"), "{e0}");
    let e2 = lines[2]["error"].as_str().unwrap();
    assert!(e2.contains("the plant diverged at t = "), "{e2}");
}

#[test]
fn bad_paths_ranges_shards_and_metrics_are_refused() {
    let line = scene_path("paper-line.ron");
    let line = line.to_str().unwrap();
    let dir = temp_dir("bad");
    let out = dir.join("out");
    let out = out.to_str().unwrap();
    for (args, want) in [
        (
            vec!["--param", "robots.0.params.mas_kg=1..2:2"],
            "unknown parameter path `robots.0.params.mas_kg`: no field `mas_kg` in `robots.0.params`",
        ),
        (
            vec!["--param", "plant.Rapier.ground_mu=0.2..1:2"],
            "`plant` is Analytic here, not `Rapier`",
        ),
        (
            vec!["--param", "mass=1..2:0"],
            "N = 0: a range needs at least one value",
        ),
        (vec!["--param", "mass=1-2"], "expected PATH=LO..HI:N"),
        (
            vec!["--param", "mass=1..2:2", "--shard", "5/4"],
            "--shard 5/4: expected I/N with 1 ≤ I ≤ N",
        ),
        (
            vec!["--param", "mass=1..2:2", "--metric", "speed"],
            "--metric speed: not a robot figure",
        ),
    ] {
        let mut a = vec!["sweep", line];
        a.extend(args);
        a.extend(["--out", out]);
        let o = omnibot(&a);
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{stderr}");
        assert!(stderr.contains(want), "missing `{want}` in {stderr}");
        assert!(!stderr.contains("panicked"));
    }
    assert!(!Path::new(out).join("runs.jsonl").exists());
}
