//! `omnibot sweep`: shards merged give the lines of one run, an interrupted sweep resumes without
//! redoing finished runs, failing runs are recorded and the sweep goes on, bad input is refused.

use crate::common::{omnibot, scene_path, temp_dir};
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

/// Runs `omnibot` with `args`; returns (exit code, stdout, stderr).
fn run_args(args: &[&str]) -> (i32, String, String) {
    let o = omnibot(args);
    (
        o.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

#[test]
fn a_different_sweep_into_the_same_out_is_refused_not_taken_for_done() {
    let dir = temp_dir("mismatch");
    let out = dir.join("d");
    let out = out.to_str().unwrap();
    let line = scene_path("paper-line.ron");
    let ellipse = scene_path("paper-ellipse.ron");
    let (code, _, err) = run_args(&[
        "sweep",
        line.to_str().unwrap(),
        "--param",
        "mass=30..40:3",
        "--out",
        out,
    ]);
    assert_eq!(code, 0, "{err}");
    // Another scene and parameter: refused, and the first sweep's lines are left alone.
    let before = std::fs::read_to_string(dir.join("d/runs.jsonl")).unwrap();
    let (code, _, err) = run_args(&[
        "sweep",
        ellipse.to_str().unwrap(),
        "--param",
        "inertia=5..15:3",
        "--out",
        out,
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("runs.jsonl: holds runs of a different sweep"),
        "{err}"
    );
    assert_eq!(
        std::fs::read_to_string(dir.join("d/runs.jsonl")).unwrap(),
        before
    );
    // The same scene with another range, another seed or another plant: refused too.
    for extra in [
        vec!["--param", "mass=30..50:3"],
        vec!["--param", "mass=30..40:3", "--seed", "7"],
        vec!["--param", "mass=30..40:3", "--plant", "rapier"],
    ] {
        let mut args = vec!["sweep", line.to_str().unwrap()];
        args.extend(extra.iter());
        args.extend(["--out", out]);
        let (code, _, err) = run_args(&args);
        assert_eq!(code, 2, "{extra:?}: {err}");
        assert!(
            err.contains("holds runs of a different sweep"),
            "{extra:?}: {err}"
        );
    }
    // The same sweep again resumes: nothing new to run.
    let (code, stdout, err) = run_args(&[
        "sweep",
        line.to_str().unwrap(),
        "--param",
        "mass=30..40:3",
        "--out",
        out,
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(
        stdout.contains("(0 new, 3 already there, 0 failed)"),
        "{stdout}"
    );
}

#[test]
fn sweep_merge_refuses_missing_foreign_and_incomplete_shards() {
    let dir = temp_dir("merge-refusals");
    let scene = short_scene(&dir);
    let mut shards = Vec::new();
    for i in 1..=2 {
        let shard = format!("{i}/2");
        sweep(&scene, &dir.join(format!("s{i}")), &["--shard", &shard]);
        shards.push(
            dir.join(format!("s{i}/runs-shard-{i}-of-2.jsonl"))
                .to_string_lossy()
                .into_owned(),
        );
    }
    // Shard 2 of the same grid on the other plant: another sweep.
    sweep(
        &scene,
        &dir.join("r2"),
        &["--shard", "2/2", "--plant", "rapier"],
    );
    let foreign = dir
        .join("r2/runs-shard-2-of-2.jsonl")
        .to_string_lossy()
        .into_owned();
    let out = dir.join("m");
    let out = out.to_str().unwrap();
    let merge = |files: &[&str], extra: &[&str]| {
        let mut args = vec!["sweep-merge", "--out", out];
        args.extend(extra);
        args.extend(files);
        run_args(&args)
    };
    let missing = dir.join("nowhere.jsonl").to_string_lossy().into_owned();
    let (code, _, err) = merge(&[&shards[0], &missing], &[]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("nowhere.jsonl: no such shard file"), "{err}");
    let (code, _, err) = merge(&[&shards[0], &foreign], &[]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("shards of different sweeps"), "{err}");
    let (code, _, err) = merge(&[&shards[0]], &[]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("the files hold 4 of the sweep's 8 runs: 4 missing (runs 1, 3, 5, 7)"),
        "{err}"
    );
    assert!(!dir.join("m/runs.jsonl").exists());
    // Asked for, a partial merge goes ahead and says so.
    let (code, stdout, err) = merge(&[&shards[0]], &["--partial"]);
    assert_eq!(code, 0, "{err}");
    assert!(
        stdout.contains("partial: 4 of the sweep's 8 runs are missing"),
        "{stdout}"
    );
    let (code, _, err) = merge(&[&shards[0], &shards[1]], &[]);
    assert_eq!(code, 0, "{err}");
}

#[test]
fn a_write_error_mid_sweep_cuts_the_file_back_to_whole_lines() {
    // A file size limit stands in for a full disk: writes past it fail with EFBIG.
    let dir = temp_dir("full");
    let scene = short_scene(&dir);
    let out = dir.join("d");
    let cmd = format!(
        "trap '' XFSZ; ulimit -f 4; exec '{}' sweep '{}' --param mass=30..45:16 --jobs 1 --out '{}'",
        env!("CARGO_BIN_EXE_omnibot"),
        scene,
        out.display()
    );
    let o = std::process::Command::new("bash")
        .args(["-c", &cmd])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains("cannot write") && err.contains("cut back to its last whole line"),
        "{err}"
    );
    let text = std::fs::read_to_string(out.join("runs.jsonl")).unwrap();
    assert!(!text.is_empty() && text.ends_with('\n'), "torn: {text:?}");
    for l in text.lines() {
        serde_json::from_str::<serde_json::Value>(l).unwrap_or_else(|e| panic!("{e}: {l}"));
    }
    // Room again: the rerun resumes and completes.
    let o = omnibot(&[
        "sweep",
        &scene,
        "--param",
        "mass=30..45:16",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(
        std::fs::read_to_string(out.join("runs.jsonl"))
            .unwrap()
            .lines()
            .count(),
        16
    );
}

#[test]
fn three_dots_a_swept_seed_and_unbounded_sizes_are_handled_as_asked() {
    let dir = temp_dir("asked");
    let scene = short_scene(&dir);
    let out = dir.join("d");
    let out = out.to_str().unwrap();
    let (code, _, err) = run_args(&["sweep", &scene, "--param", "mass=1...2:3", "--out", out]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("more than two dots"), "{err}");
    // A swept seed is the scene's seed in each run, not overwritten by the run's.
    let (code, _, err) = run_args(&["sweep", &scene, "--param", "seed=5..7:3", "--out", out]);
    assert_eq!(code, 0, "{err}");
    let seeds: Vec<u64> = std::fs::read_to_string(dir.join("d/runs.jsonl"))
        .unwrap()
        .lines()
        .map(|l| {
            let v: serde_json::Value = serde_json::from_str(l).unwrap();
            v["summary"]["seed"].as_u64().unwrap()
        })
        .collect();
    assert_eq!(seeds, [5, 6, 7]);
    let (code, _, err) = run_args(&["sweep", &scene, "--param", "seed=1..2:3", "--out", out]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("takes whole numbers"), "{err}");
    // Sizes that would allocate without bound.
    for (args, want) in [
        (
            vec!["--param", "mass=1..2:1000000000"],
            "at most 1000000 run in one process: split it into at least 1000 shards with --shard I/1000",
        ),
        (
            vec![
                "--param",
                "mass=1..2:100000",
                "--param",
                "inertia=1..2:100000",
            ],
            "no sweep goes past a billion runs",
        ),
        (
            vec!["--param", "mass=1..2:2", "--runs-per-point", "4294967295"],
            "no sweep goes past a billion runs",
        ),
        (
            vec!["--param", "mass=1..2:2", "--runs-per-point", "2000000"],
            "at most 1000000 run in one process",
        ),
        (
            vec!["--param", "mass=1..2:2", "--monte-carlo", "4294967295"],
            "no sweep goes past a billion runs",
        ),
        (
            vec![
                "--param",
                "mass=1..2:2",
                "--monte-carlo",
                "3000000",
                "--shard",
                "2/2",
            ],
            "the sweep has 1500000 run(s) in shard 2/2 of 3000000; at most 1000000 run in one process: split it into at least 3 shards",
        ),
        (
            vec!["--param", "mass=1..2:2", "--jobs", "4294967295"],
            "4294967295 is not in 1..=256",
        ),
        (
            vec!["--param", "mass=1..2:2", "--jobs", "5000"],
            "5000 is not in 1..=256",
        ),
    ] {
        let mut a = vec!["sweep", scene.as_str()];
        a.extend(args.iter());
        a.extend(["--out", out]);
        let t = std::time::Instant::now();
        let (code, _, err) = run_args(&a);
        assert_eq!(code, 2, "{args:?}: {err}");
        assert!(err.contains(want), "{args:?}: {err}");
        assert!(
            t.elapsed().as_secs() < 10,
            "{args:?} took {:?}",
            t.elapsed()
        );
    }
}

#[test]
fn swept_values_that_break_a_rule_fail_their_run_with_the_reason_not_the_sweep() {
    // A wheel larger than the base once panicked inside the physics in a worker thread.
    let dir = temp_dir("rules");
    let scene = short_scene(&dir);
    let out = dir.join("d");
    let (code, _, err) = run_args(&[
        "sweep",
        &scene,
        "--plant",
        "rapier",
        "--param",
        "robots.0.params.wheel_radius_m=0.1..0.3:3",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(!err.contains("panicked"), "{err}");
    let lines: Vec<serde_json::Value> = std::fs::read_to_string(out.join("runs.jsonl"))
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    let ok: Vec<bool> = lines.iter().map(|l| l["ok"].as_bool().unwrap()).collect();
    assert_eq!(ok, [true, true, false]);
    let reason = lines[2]["error"].as_str().unwrap();
    assert!(
        reason.contains("robots[0].params.wheel_radius_m: a wheel of radius 0.3 m does not fit"),
        "{reason}"
    );
}

#[test]
fn runs_per_point_give_different_runs_when_the_scene_has_seeded_realism() {
    let dir = temp_dir("realism-reps");
    let scene = dir.join("noisy.ron");
    std::fs::write(
        &scene,
        r#"Scene(name: "noisy", duration_s: 2.0,
            robots: [(start: (x: 0.2), reference: Ellipse(radii_m: (0.2, 0.3), omega_rad_s: 0.3),
                realism: (pose_noise_m: 0.002, friction_scale: (0.5, 1.5)))])"#,
    )
    .unwrap();
    let rms_of = |out: &Path| -> Vec<f64> {
        let o = omnibot(&[
            "sweep",
            scene.to_str().unwrap(),
            "--param",
            "mass=35..35:1",
            "--runs-per-point",
            "3",
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let mut lines: Vec<serde_json::Value> = std::fs::read_to_string(out.join("runs.jsonl"))
            .unwrap()
            .lines()
            .map(|l| serde_json::from_str(l).unwrap())
            .collect();
        lines.sort_by_key(|l| l["run"].as_u64());
        lines
            .iter()
            .map(|l| {
                l["summary"]["robots"][0]["rms_position_error_m"]
                    .as_f64()
                    .unwrap()
            })
            .collect()
    };
    let a = rms_of(&dir.join("a"));
    assert_eq!(a.len(), 3);
    assert!(a[0] != a[1] && a[1] != a[2] && a[0] != a[2], "{a:?}");
    // And the same sweep again gives the same three, bit for bit.
    assert_eq!(a, rms_of(&dir.join("b")));
}
