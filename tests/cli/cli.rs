//! The `omnibot` binary: bad input gives one line naming the place and the reason, exit code 2, no
//! panic; `run --out` writes complete files; `--json` prints only JSON.

use crate::common::{omnibot, scene_path, temp_dir};
use std::path::Path;
use std::process::Command;

const GOOD: &str = r#"Scene(
    duration_s: 2.0,
    robots: [
        (
            name: "r",
            params: (mass_kg: 35.0),
            controller: Adaptive(),
            reference: Goal(pose: (x: 0.2, y: 0.1, theta: 0.3)),
        ),
    ],
)
"#;

/// Writes `GOOD` with one substitution and checks it; returns (exit code, stderr).
fn check_variant(dir: &Path, name: &str, from: &str, to: &str) -> (i32, String) {
    assert!(GOOD.contains(from), "{from}");
    let file = dir.join(format!("{name}.ron"));
    std::fs::write(&file, GOOD.replacen(from, to, 1)).unwrap();
    let out = omnibot(&["check", file.to_str().unwrap()]);
    (
        out.status.code().unwrap(),
        String::from_utf8(out.stderr).unwrap(),
    )
}

/// stderr without the renderer's adapter log line.
fn errors_only(stderr: &str) -> String {
    stderr
        .lines()
        .filter(|l| !l.starts_with("render: adapter "))
        .map(|l| format!("{l}\n"))
        .collect()
}

fn assert_one_line_error(stderr: &str, want: &[&str]) {
    assert!(!stderr.contains("panicked"), "{stderr}");
    let stderr = &errors_only(stderr);
    assert_eq!(stderr.lines().count(), 1, "not one line: {stderr}");
    assert!(stderr.starts_with("error: "), "{stderr}");
    for w in want {
        assert!(stderr.contains(w), "missing `{w}` in: {stderr}");
    }
}

#[test]
fn a_good_scene_checks_ok() {
    let dir = temp_dir("good");
    let (code, err) = check_variant(&dir, "good", "35.0", "35.0");
    assert_eq!(code, 0, "{err}");
}

#[test]
fn bad_scenes_report_file_line_column_and_reason_with_exit_2() {
    let dir = temp_dir("bad");
    let cases: &[(&str, &str, &str, &[&str])] = &[
        (
            "negative-mass",
            "mass_kg: 35.0",
            "mass_kg: -35.0",
            &["negative-mass.ron:6:", "`mass_kg`", "> 0", "-35"],
        ),
        (
            "zero-mass",
            "mass_kg: 35.0",
            "mass_kg: 0",
            &["zero-mass.ron:6:", "`mass_kg`", "> 0"],
        ),
        (
            "nan",
            "x: 0.2",
            "x: NaN",
            &["nan.ron:8:", "`x`", "finite", "NaN"],
        ),
        (
            "infinite",
            "duration_s: 2.0",
            "duration_s: inf",
            &["infinite.ron:2:", "`duration_s`", "inf"],
        ),
        (
            "zero-duration",
            "duration_s: 2.0",
            "duration_s: 0.0",
            &["zero-duration.ron:2:", "`duration_s`", "> 0"],
        ),
        (
            "negative-dt",
            "duration_s: 2.0,",
            "duration_s: 2.0, dt_s: -0.001,",
            &["negative-dt.ron:2:", "`dt_s`", "> 0"],
        ),
        (
            "zero-dt",
            "duration_s: 2.0,",
            "duration_s: 2.0, dt_s: 0,",
            &["zero-dt.ron:2:", "`dt_s`"],
        ),
        (
            "unknown-field",
            "name: \"r\",",
            "name: \"r\", colour: \"red\",",
            &["unknown-field.ron:5:", "colour", "expected one of"],
        ),
        (
            "malformed",
            "),\n    ],",
            "\n    ],",
            &["malformed.ron:", "Expected"],
        ),
        (
            "short-path",
            "Goal(pose: (x: 0.2, y: 0.1, theta: 0.3))",
            "Path(poses: [(x: 1.0)])",
            &["short-path.ron:8:", "at least two poses, got 1"],
        ),
        (
            "unknown-controller",
            "Adaptive()",
            "Pid()",
            &[
                "unknown-controller.ron:7:",
                "`Pid`",
                "`Adaptive`, `Fixed`, or `VoltageScript`",
            ],
        ),
        (
            "unknown-plant",
            "duration_s: 2.0,",
            "duration_s: 2.0, plant: Gazebo(),",
            &["unknown-plant.ron:2:", "`Gazebo`", "`Analytic`"],
        ),
        (
            "unknown-reference",
            "Goal(pose: (x: 0.2, y: 0.1, theta: 0.3))",
            "Spiral()",
            &["unknown-reference.ron:8:", "`Spiral`"],
        ),
        (
            "bad-rate",
            "duration_s: 2.0,",
            "duration_s: 2.0, control_rate_hz: 300,",
            &[
                "bad-rate.ron:2:22: control_rate_hz:",
                "whole number of plant steps",
            ],
        ),
        (
            "no-robots",
            "robots: [",
            "robots: [], unused: [",
            &["no-robots.ron:", "at least one robot"],
        ),
        (
            "coarse-rollers",
            "duration_s: 2.0,",
            "duration_s: 2.0, dt_s: 0.002, control_rate_hz: 500, plant: Rapier(wheels: Rollers),",
            &[
                "coarse-rollers.ron:2:22: dt_s:",
                "0.002 s is too coarse for `wheels: Rollers`",
                "above 0.001 s",
            ],
        ),
    ];
    for (name, from, to, want) in cases {
        let (code, err) = check_variant(&dir, name, from, to);
        assert_eq!(code, 2, "{name}: {err}");
        assert_one_line_error(&err, want);
    }
}

#[test]
fn events_must_name_a_robot_and_keep_the_mass_positive() {
    let dir = temp_dir("events");
    let (code, err) = check_variant(
        &dir,
        "ghost",
        "],\n)",
        "],\n    events: [(at_s: 1.0, robot: \"ghost\", action: SetMass(40.0))],\n)",
    );
    assert_eq!(code, 2);
    assert_one_line_error(&err, &["ghost.ron:11:26: events[0].robot:", "\"ghost\""]);
    let (code, err) = check_variant(
        &dir,
        "drop",
        "],\n)",
        "],\n    events: [(at_s: 1.0, action: AddPayload(mass_kg: -40.0))],\n)",
    );
    assert_eq!(code, 2);
    assert_one_line_error(
        &err,
        &["drop.ron:11:26: events[0].action:", "must stay > 0"],
    );
}

#[test]
fn missing_file_and_bad_duration_exit_2() {
    let out = omnibot(&["run", "/nonexistent/scene.ron"]);
    assert_eq!(out.status.code(), Some(2));
    assert_one_line_error(
        &String::from_utf8_lossy(&out.stderr),
        &["/nonexistent/scene.ron", "cannot read"],
    );
    let dir = temp_dir("duration");
    let file = dir.join("s.ron");
    std::fs::write(&file, GOOD).unwrap();
    let out = omnibot(&["run", file.to_str().unwrap(), "--duration", "-1"]);
    assert_eq!(out.status.code(), Some(2));
}

#[test]
fn a_diverging_plant_stops_with_the_robot_and_the_time_and_keeps_the_telemetry() {
    // The paper's unsaturated law asks for thousands of volts: on rigid bodies the robot tips over.
    let dir = temp_dir("diverge");
    let scene = scene_path("paper-line-faithful.ron");
    let out_dir = dir.join("out");
    let out = omnibot(&[
        "run",
        scene.to_str().unwrap(),
        "--plant",
        "rapier",
        "--out",
        out_dir.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(1));
    let stderr = errors_only(&String::from_utf8_lossy(&out.stderr));
    let first = stderr.lines().next().unwrap();
    assert!(
        first.starts_with("error: robot \"robot\": the plant diverged at t = "),
        "{stderr}"
    );
    assert!(!stderr.contains("panicked"));
    let partial = std::fs::read_to_string(out_dir.join("telemetry.csv.partial")).unwrap();
    let rows: Vec<&str> = partial.lines().collect();
    assert_eq!(rows[0], omnibot::telemetry::HEADER);
    assert!(rows.len() > 3);
    for row in &rows[1..] {
        assert_eq!(
            row.split(',').count(),
            rows[0].split(',').count(),
            "a torn row: {row}"
        );
    }
    assert!(!out_dir.join("telemetry.csv").exists() && !out_dir.join("summary.json").exists());
}

#[test]
fn run_with_out_writes_telemetry_and_summary_and_json_prints_only_json() {
    let dir = temp_dir("out");
    let file = dir.join("s.ron");
    std::fs::write(&file, GOOD).unwrap();
    let out_dir = dir.join("results");
    let out = omnibot(&[
        "run",
        file.to_str().unwrap(),
        "--out",
        out_dir.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let printed: serde_json::Value =
        serde_json::from_slice(&out.stdout).expect("stdout is only JSON");
    let written: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out_dir.join("summary.json")).unwrap())
            .unwrap();
    for key in [
        "scene",
        "plant",
        "sim_time_s",
        "steps",
        "wall_time_s",
        "robots",
    ] {
        assert!(printed.get(key).is_some(), "summary lacks {key}");
    }
    assert_eq!(printed["robots"], written["robots"]);
    let r = &printed["robots"][0];
    for key in [
        "name",
        "rms_position_error_m",
        "rms_position_error_last_half_m",
        "final_position_error_m",
        "final_heading_error_rad",
        "settling_time_s",
        "max_abs_voltage_v",
        "max_requested_voltage_v",
        "saturated_fraction",
        "max_path_deviation_m",
        "m_hat",
        "j_hat",
        "k_hat",
    ] {
        assert!(r.get(key).is_some(), "robot summary lacks {key}");
    }
    assert_eq!(printed["scene"], "s");
    assert_eq!(printed["steps"], 2000);
    let csv = std::fs::read_to_string(out_dir.join("telemetry.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines[0], omnibot::telemetry::HEADER);
    // 100 rows per second for 2 s, plus the final row at t = 2 s.
    assert_eq!(lines.len(), 1 + 201);
    assert!(lines[201].starts_with("2,r,"), "{}", lines[201]);
    assert!(!out_dir.join("telemetry.csv.partial").exists());
}

#[test]
fn unwritable_out_is_a_clear_error() {
    let dir = temp_dir("unwritable");
    let file = dir.join("s.ron");
    std::fs::write(&file, GOOD).unwrap();
    let blocker = dir.join("a-file");
    std::fs::write(&blocker, "x").unwrap();
    let out = omnibot(&[
        "run",
        file.to_str().unwrap(),
        "--out",
        blocker.join("sub").to_str().unwrap(),
    ]);
    // Output that cannot be written is a failure (1), as a full disk is; bad input is 2.
    assert_eq!(out.status.code(), Some(1));
    assert_one_line_error(
        &String::from_utf8_lossy(&out.stderr),
        &["cannot create the output directory"],
    );
}

#[test]
fn a_closed_stdout_ends_the_run_quietly_instead_of_panicking() {
    // As in `omnibot run scene.ron | head -1`: the reader goes away before the table is printed.
    let scene = scene_path("paper-stabilize.ron");
    let mut child = Command::new(env!("CARGO_BIN_EXE_omnibot"))
        .args(["run", scene.to_str().unwrap()])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert_eq!(out.status.code(), Some(141), "{stderr}");
}

#[test]
fn robot_names_with_commas_and_quotes_are_quoted_in_the_telemetry() {
    let dir = temp_dir("csv-names");
    let file = dir.join("s.ron");
    std::fs::write(
        &file,
        GOOD.replace("name: \"r\"", "name: \"left, \\\"fast\\\"\""),
    )
    .unwrap();
    let out_dir = dir.join("out");
    let out = omnibot(&[
        "run",
        file.to_str().unwrap(),
        "--out",
        out_dir.to_str().unwrap(),
        "--no-render",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let csv = std::fs::read_to_string(out_dir.join("telemetry.csv")).unwrap();
    let row = csv.lines().nth(1).unwrap();
    assert!(row.contains(",\"left, \"\"fast\"\"\","), "{row}");
    // Every row has the header's number of fields once quotes are honoured.
    let fields = |l: &str| {
        let (mut n, mut q) = (1, false);
        for c in l.chars() {
            match c {
                '"' => q = !q,
                ',' if !q => n += 1,
                _ => {}
            }
        }
        n
    };
    let width = fields(csv.lines().next().unwrap());
    assert!(csv.lines().all(|l| fields(l) == width));
}

#[test]
fn a_failed_rerun_leaves_no_earlier_results_beside_its_partial_telemetry() {
    let dir = temp_dir("stale");
    let out_dir = dir.join("out");
    let good = dir.join("good.ron");
    std::fs::write(&good, GOOD).unwrap();
    let o = omnibot(&[
        "run",
        good.to_str().unwrap(),
        "--out",
        out_dir.to_str().unwrap(),
        "--no-render",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(out_dir.join("summary.json").exists() && out_dir.join("plots.png").exists());
    let faithful = scene_path("paper-line-faithful.ron");
    let o = omnibot(&[
        "run",
        faithful.to_str().unwrap(),
        "--plant",
        "rapier",
        "--out",
        out_dir.to_str().unwrap(),
        "--no-render",
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(out_dir.join("telemetry.csv.partial").exists());
    for f in ["telemetry.csv", "summary.json", "plots.png"] {
        assert!(
            !out_dir.join(f).exists(),
            "{f} of the earlier run is still there"
        );
    }
}

#[test]
fn negative_numbers_reach_the_range_checks() {
    let dir = temp_dir("negative");
    let file = dir.join("s.ron");
    std::fs::write(&file, GOOD).unwrap();
    let f = file.to_str().unwrap();
    for (args, want) in [
        (
            vec!["run", f, "--duration", "-1"],
            "must be a finite number of seconds > 0, got -1",
        ),
        (vec!["run", f, "--out", "/tmp/x", "--frames", "-3"], "-3"),
        (vec!["bench", "--runs", "-2"], "-2"),
    ] {
        let out = omnibot(&args);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {stderr}");
        assert!(
            !stderr.contains("unexpected argument"),
            "{args:?}: {stderr}"
        );
        assert!(stderr.contains(want), "{args:?}: {stderr}");
    }
}

#[test]
fn frames_and_long_runs_are_bounded_with_the_way_beyond() {
    let dir = temp_dir("bounds");
    let file = dir.join("s.ron");
    std::fs::write(&file, GOOD).unwrap();
    let f = file.to_str().unwrap();
    let out = omnibot(&[
        "run",
        f,
        "--out",
        dir.join("o").to_str().unwrap(),
        "--frames",
        "1000000000",
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("1000000000 is not in 1..=10000"));
    let long = dir.join("long.ron");
    std::fs::write(&long, GOOD.replace("duration_s: 2.0", "duration_s: 2.0e6")).unwrap();
    let out = omnibot(&["check", long.to_str().unwrap()]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("2.000e9 plant steps") && stderr.contains("--allow-long"),
        "{stderr}"
    );
    let out = omnibot(&["check", long.to_str().unwrap(), "--allow-long"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn exit_codes_follow_one_rule_bad_input_2_failed_output_1() {
    let dir = temp_dir("codes");
    let file = dir.join("s.ron");
    std::fs::write(&file, GOOD).unwrap();
    let f = file.to_str().unwrap();
    let ro = dir.join("ro");
    std::fs::create_dir_all(&ro).unwrap();
    let blocker = dir.join("a-file");
    std::fs::write(&blocker, "x").unwrap();
    let under_file = blocker.join("sub");
    let u = under_file.to_str().unwrap();
    let line = scene_path("paper-line.ron");
    // Output that cannot be written: 1, whichever command writes it.
    for args in [
        vec!["run", f, "--out", u, "--no-render"],
        vec!["sweep", f, "--param", "mass=30..31:2", "--out", u],
        vec!["paper", "--plant", "analytic", "--out", u],
    ] {
        let out = omnibot(&args);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{args:?}: {stderr}");
        assert!(!stderr.contains("panicked"), "{stderr}");
    }
    // Bad input: 2.
    for args in [
        vec!["run", "/nonexistent.ron"],
        vec!["check", line.to_str().unwrap(), "--plant"],
        vec!["sweep", f, "--param", "mass=1..2", "--out", u],
        vec!["render", f, "--out", "x.png", "--size", "0x10"],
        vec!["bench", "--only", "nothing"],
    ] {
        let out = omnibot(&args);
        assert_eq!(
            out.status.code(),
            Some(2),
            "{args:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    // A bench filter that matches no row names the rows there are, and measures nothing.
    let out = omnibot(&["bench", "--only", "rapier/wheels"]);
    assert_eq!(
        String::from_utf8_lossy(&out.stderr).trim(),
        "error: --only \"rapier/wheels\" matches no bench row (rows: analytic, rapier/contact, \
         rapier/rollers, analytic x8, rapier/contact x8, rapier/rollers x4, rapier/contact x8 colliding, rapier/rollers x4 colliding)"
    );
    assert!(out.stdout.is_empty());
}

/// `omnibot agree`: a table row per robot and Rapier plant, the same as JSON, and bad input as
/// one located line with exit 2.
#[test]
fn agree_prints_the_open_loop_table_and_refuses_bad_scenes_with_their_place() {
    let dir = temp_dir("agree");
    let scene = dir.join("agree.ron");
    std::fs::write(&scene, GOOD).unwrap();
    let path = scene.to_str().unwrap();
    let out = omnibot(&["agree", path, "--duration", "1.5"]);
    let text = String::from_utf8(out.stdout).unwrap();
    assert_eq!(out.status.code(), Some(0), "{text}");
    assert!(text.contains("open loop for 1.5 s at dt 1 ms"), "{text}");
    for plant in ["contact", "rollers"] {
        let row = text
            .lines()
            .find(|l| l.starts_with("r ") && l.contains(plant))
            .unwrap_or_else(|| panic!("no row for {plant}:\n{text}"));
        assert_eq!(row.matches('%').count(), 3, "{row}");
    }
    assert!(text.contains("r: default sines voltage script"), "{text}");
    let out = omnibot(&["agree", path, "--duration", "1.5", "--json"]);
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(json["rows"].as_array().unwrap().len(), 2);
    assert_eq!(json["rows"][1]["plant"], "rollers");
    let bad = dir.join("bad.ron");
    std::fs::write(&bad, GOOD.replacen("35.0", "-35.0", 1)).unwrap();
    let out = omnibot(&["agree", bad.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    assert_one_line_error(
        &String::from_utf8(out.stderr).unwrap(),
        &["bad.ron:6:31:", "`mass_kg`: expected a finite number > 0"],
    );
}
