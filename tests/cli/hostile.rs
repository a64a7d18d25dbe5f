//! Hostile input: a seeded corpus of scenes mutated from the shipped ones (numbers, tokens, bytes)
//! and the hand-made cases of past failures, each parsed, checked and run for a simulated second in
//! the library (with the frame's geometry and the plots built), and a sample of them through the
//! binary (`check`, `run --duration 1` with and without pictures). Nothing may panic or run long;
//! every scene error names file:line:column; exit codes are 0, 1 or 2; no final-named file is torn
//! or left from a failed run.

use crate::common::{omnibot, temp_dir};
use omnibot::plots::RunPlots;
use omnibot::render::{Bounds, SceneGeometry};
use omnibot::scene::Scene;
use omnibot::sim::{PlantChoice, Sim, SimError};
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

const SEED: u64 = 0x0bad_5eed;
/// Mutants in CI; `OMNIBOT_MUTANTS=N` (and `OMNIBOT_SEED`) runs a larger or another corpus.
const MUTANTS: usize = 560;

fn mutants() -> usize {
    std::env::var("OMNIBOT_MUTANTS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(MUTANTS)
}

fn seed() -> u64 {
    std::env::var("OMNIBOT_SEED")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(SEED)
}

/// Numbers a mutation puts in place of a number.
const NUMBERS: [&str; 22] = [
    "0",
    "0.0",
    "-0.0",
    "-1",
    "1",
    "-1.0",
    "1e-9",
    "1e-300",
    "1e9",
    "1e30",
    "-1e30",
    "1e300",
    "NaN",
    "inf",
    "-inf",
    "0.5",
    "3",
    "4294967295",
    "18446744073709551616",
    "1.5",
    "1e6",
    "0.3",
];

/// Tokens a mutation inserts.
const INSERTS: [&str; 14] = [
    "(", ")", "[", "]", ",", ":", "\"", "Some(", "None", "true", "Rapier()", "//", "/*", "'x'",
];

fn shipped() -> Vec<(String, String)> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/scenes");
    let mut out: Vec<(String, String)> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "ron"))
        .map(|p| {
            (
                p.file_name().unwrap().to_string_lossy().into_owned(),
                std::fs::read_to_string(&p).unwrap(),
            )
        })
        .collect();
    out.sort();
    out
}

/// Byte ranges in a text.
type Spans = Vec<(usize, usize)>;

/// Byte ranges of the number tokens and of the identifiers of `text`.
fn spans(text: &str) -> (Spans, Spans) {
    let b = text.as_bytes();
    let (mut nums, mut idents) = (Vec::new(), Vec::new());
    let mut i = 0;
    while i < b.len() {
        let c = b[i];
        if c.is_ascii_digit() || (c == b'-' && b.get(i + 1).is_some_and(u8::is_ascii_digit)) {
            let s = i;
            i += 1;
            while i < b.len() && (b[i].is_ascii_alphanumeric() || b[i] == b'.' || b[i] == b'_')
                || (i < b.len() && b[i] == b'-' && b[i - 1] == b'e')
            {
                i += 1;
            }
            nums.push((s, i));
        } else if c.is_ascii_alphabetic() || c == b'_' {
            let s = i;
            while i < b.len() && (b[i].is_ascii_alphanumeric() || b[i] == b'_') {
                i += 1;
            }
            idents.push((s, i));
        } else {
            i += 1;
        }
    }
    (nums, idents)
}

fn mutate(rng: &mut fastrand::Rng, text: &str) -> String {
    let mut t = text.to_string();
    for _ in 0..rng.usize(1..=3) {
        let (nums, idents) = spans(&t);
        match rng.u8(0..10) {
            // A number replaced (most scenes are numbers).
            0..=4 if !nums.is_empty() => {
                let (s, e) = nums[rng.usize(..nums.len())];
                t.replace_range(s..e, NUMBERS[rng.usize(..NUMBERS.len())]);
            }
            // A number scaled by a power of ten.
            5 if !nums.is_empty() => {
                let (s, e) = nums[rng.usize(..nums.len())];
                let k = rng.i32(-12..=12);
                let new = format!("{}e{k}", &t[s..e].trim_end_matches(".0"));
                t.replace_range(s..e, &new);
            }
            // An identifier swapped for another of the file (a field or variant in the wrong place).
            6 if idents.len() > 1 => {
                let (s, e) = idents[rng.usize(..idents.len())];
                let (s2, e2) = idents[rng.usize(..idents.len())];
                let other = t[s2..e2].to_string();
                t.replace_range(s..e, &other);
            }
            // A token deleted or duplicated.
            7 if !idents.is_empty() => {
                let (s, e) = idents[rng.usize(..idents.len())];
                if rng.bool() {
                    t.replace_range(s..e, "");
                } else {
                    let dup = t[s..e].to_string();
                    t.insert_str(e, &format!(" {dup}"));
                }
            }
            // Punctuation inserted at a random character boundary.
            8 => {
                let mut at = rng.usize(..=t.len());
                while !t.is_char_boundary(at) {
                    at -= 1;
                }
                t.insert_str(at, INSERTS[rng.usize(..INSERTS.len())]);
            }
            // Bytes: one flipped (kept valid UTF-8 by lossy decoding), or the text cut short.
            _ => {
                if rng.bool() && !t.is_empty() {
                    let mut bytes = t.into_bytes();
                    let at = rng.usize(..bytes.len());
                    bytes[at] ^= 1 << rng.u8(0..8);
                    t = String::from_utf8_lossy(&bytes).into_owned();
                } else {
                    let mut at = rng.usize(..=t.len());
                    while !t.is_char_boundary(at) {
                        at -= 1;
                    }
                    t.truncate(at);
                }
            }
        }
    }
    t
}

/// The hand-made cases: each once broke something (a panic, a hang, a silent wrong result).
fn hand_made() -> Vec<(String, String)> {
    let r = |body: &str| format!("Scene({body})");
    [
        ("wheel-too-big", r("plant: Rapier(), duration_s: 1.0, robots: [(params: (wheel_radius_m: 0.3))]")),
        ("tiny-base", r("plant: Rapier(), duration_s: 1.0, robots: [(params: (base_radius_m: 1e-9))]")),
        ("tiny-base-analytic", r("duration_s: 1.0, robots: [(params: (base_radius_m: 1e-9, wheel_radius_m: 1e-10))]")),
        ("huge-ellipse", r("duration_s: 1.0, robots: [(reference: Ellipse(radii_m: (0.2e12, 0.3), omega_rad_s: 0.3))]")),
        ("far-goal", r("duration_s: 1.0, robots: [(reference: Goal(pose: (x: 1e6, y: 0.0, theta: 0.0)))]")),
        ("far-obstacle", r("plant: Rapier(), duration_s: 1.0, robots: [()], obstacles: [Box(center_m: (1e30, 0.0), size_m: (1.0, 1.0, 1.0))]")),
        ("tiny-dt", r("duration_s: 30.0, dt_s: 1e-9, control_rate_hz: 1e9, robots: [()]")),
        ("seed-fraction", r("duration_s: 1.0, seed: 1.5, robots: [()]")),
        ("seed-negative", r("duration_s: 1.0, seed: -3, robots: [()]")),
        ("empty-new-path", r("duration_s: 2.0, robots: [()], events: [(at_s: 1.0, action: NewPath(poses: []))]")),
        ("light-chassis", r("plant: Rapier(), duration_s: 1.0, robots: [(params: (mass_kg: 0.1))]")),
        ("name-comma", r("duration_s: 1.0, robots: [(name: \"a,b\")]")),
        ("name-newline", r("duration_s: 1.0, robots: [(name: \"a\\nb\")]")),
        ("event-at-end", r("duration_s: 1.0, robots: [()], events: [(at_s: 1.0, action: SetMass(40.0))]")),
        ("many-pulses", r("duration_s: 1.0, robots: [(sensor: Encoders(pulses_per_rev: 4294967295))]")),
        ("zone-everywhere", r("plant: Rapier(zones: [(min_m: (-1e30, -1e30), max_m: (1e30, 1e30), mu: 0.1)]), duration_s: 1.0, robots: [()]")),
        ("fast-line", r("duration_s: 1.0, robots: [(reference: Line(velocity_mps: (1e9, 0.0)))]")),
        ("huge-gains", r("duration_s: 1.0, robots: [(controller: Adaptive(k_p: (1e300, 1e300, 1e300), k: (1e300, 1e300, 1e300)), reference: Goal(pose: (x: 1.0)))]")),
        ("huge-gains-rapier", r("plant: Rapier(), duration_s: 1.0, robots: [(controller: Adaptive(k_p: (1e300, 1e300, 1e300), k: (1e300, 1e300, 1e300)), reference: Goal(pose: (x: 1.0)))]")),
        ("huge-mass-rapier", r("plant: Rapier(), duration_s: 1.0, robots: [(params: (mass_kg: 1e300, inertia_kg_m2: 1e300))]")),
        ("huge-voltage-rapier", r("plant: Rapier(), duration_s: 1.0, robots: [(params: (voltage_limit_v: 1e300), controller: VoltageScript(Piecewise([(at_s: 0.0, volts: (1e300, -1e300, 1e300))])))]")),
        ("slow-limits", r("duration_s: 1.0, robots: [(reference: Goal(pose: (x: 1.0), limits: (speed_mps: 1e-300, accel_mps2: 1e-300, turn_rate_rad_s: 1e-300, turn_accel_rad_s2: 1e-300)))]")),
        ("fast-limits", r("duration_s: 1.0, robots: [(reference: Goal(pose: (x: 1.0), limits: (speed_mps: 1e300, accel_mps2: 1e300, turn_rate_rad_s: 1e300, turn_accel_rad_s2: 1e300)))]")),
        ("huge-theta", r("duration_s: 1.0, robots: [(start: (theta: 1e300), reference: Pose(x: 0.0, y: 0.0, theta: -1e300))]")),
        ("bom", format!("\u{feff}{}", r("duration_s: 1.0, robots: [()]"))),
        ("record-fast", r("duration_s: 1.0, record_rate_hz: 1e12, robots: [()]")),
        ("record-slow", r("duration_s: 1.0, record_rate_hz: 1e-300, robots: [()]")),
        ("control-slow", r("duration_s: 1.0, control_rate_hz: 1e-6, robots: [()]")),
        ("substeps-max", r("plant: Rapier(substeps: 255), duration_s: 1.0, robots: [()]")),
        ("rollers-light-wheels", r("plant: Rapier(wheels: Rollers, wheel_mass_kg: 0.01), duration_s: 1.0, robots: [()]")),
        ("payload-negative-rapier", r("plant: Rapier(), duration_s: 2.0, robots: [()], events: [(at_s: 0.5, action: AddPayload(mass_kg: -34.0))]")),
        ("payload-off-none", r("duration_s: 2.0, robots: [()], events: [(at_s: 0.5, action: AddPayload(mass_kg: 5.0)), (at_s: 1.0, action: RemovePayload), (at_s: 1.5, action: RemovePayload)]")),
        ("obstacle-analytic", r("duration_s: 1.0, robots: [()],\n obstacles: [Box(center_m: (1.0, 0.0), size_m: (0.1, 0.1, 0.1))]")),
        ("deep", format!("Scene(duration_s: 1.0, robots: [()], description: {}1{})", "(".repeat(5000), ")".repeat(5000))),
    ]
    .into_iter()
    .map(|(n, t)| (n.to_string(), t))
    .collect()
}

fn corpus() -> Vec<(String, String)> {
    let base = shipped();
    let mut rng = fastrand::Rng::with_seed(seed());
    let mut out = hand_made();
    out.extend(base.iter().cloned());
    for k in 0..mutants() {
        let (name, text) = &base[rng.usize(..base.len())];
        out.push((format!("m{k:03}-{name}"), mutate(&mut rng, text)));
    }
    out
}

/// Whether `msg` starts with `file:line:column: `.
fn located(msg: &str, file: &str) -> bool {
    let Some(rest) = msg.strip_prefix(file).and_then(|r| r.strip_prefix(':')) else {
        return false;
    };
    let mut parts = rest.splitn(3, ':');
    let (l, c) = (parts.next().unwrap_or(""), parts.next().unwrap_or(""));
    !l.is_empty()
        && l.chars().all(|ch| ch.is_ascii_digit())
        && !c.is_empty()
        && c.chars().all(|ch| ch.is_ascii_digit())
}

#[derive(Debug, PartialEq)]
enum Outcome {
    Refused,
    Ran,
    Failed,
}

/// Parses, builds and runs one scene for a simulated second; panics with the scene's name on any
/// broken promise.
fn exercise(name: &str, text: &str, plots: bool) -> Outcome {
    let file = format!("{name}.ron");
    let parsed = catch_unwind(|| Scene::parse(text, &file))
        .unwrap_or_else(|_| panic!("{name}: parsing panicked\n{text}"));
    let scene = match parsed {
        Err(e) => {
            let msg = e.to_string();
            assert!(located(&msg, &file), "{name}: not located: {msg}\n{text}");
            return Outcome::Refused;
        }
        Ok(s) => s,
    };
    let start = Instant::now();
    let result = catch_unwind(AssertUnwindSafe(|| -> Result<Outcome, String> {
        let mut sim = match Sim::new(&scene, PlantChoice::Scene, Some(1.0)) {
            Err(SimError::Scene(e)) => {
                let msg = e.to_string();
                assert!(located(&msg, &file), "{name}: not located: {msg}");
                return Ok(Outcome::Refused);
            }
            Err(SimError::TooLong { .. }) => return Ok(Outcome::Refused),
            Err(e) => return Err(format!("unexpected refusal: {e}")),
            Ok(s) => s,
        };
        let mut rp = RunPlots::of_sim(&sim, &scene);
        let outcome = match sim.run(&mut |row| rp.record(row)) {
            Ok(()) => Outcome::Ran,
            Err(SimError::Diverged { .. } | SimError::Event { .. }) => Outcome::Failed,
            Err(e) => return Err(format!("unexpected run error: {e}")),
        };
        let snap = sim.view();
        let g = SceneGeometry::build(&snap, &Bounds::of(&snap));
        let vertices = g.triangles.len() + g.lines.len();
        if vertices > 20_000_000 {
            return Err(format!("{vertices} vertices in one frame"));
        }
        if plots {
            rp.draw(name, 640, 480)
                .map_err(|e| format!("plots failed: {e}"))?;
        }
        Ok(outcome)
    }));
    let elapsed = start.elapsed();
    assert!(
        elapsed < Duration::from_secs(20),
        "{name}: a 1 s run took {elapsed:?}\n{text}"
    );
    match result {
        Err(_) => panic!("{name}: panicked while running\n{text}"),
        Ok(Err(e)) => panic!("{name}: {e}\n{text}"),
        Ok(Ok(o)) => o,
    }
}

#[test]
fn mutated_and_hand_made_scenes_never_panic_hang_or_go_unlocated() {
    let corpus = corpus();
    assert!(corpus.len() >= 500 + 30, "{}", corpus.len());
    let start = Instant::now();
    let mut counts = [0usize; 3];
    for (k, (name, text)) in corpus.iter().enumerate() {
        let o = exercise(name, text, k % 8 == 0);
        counts[o as usize] += 1;
    }
    eprintln!(
        "{} scenes in {:.1} s: {} refused, {} ran, {} failed while running",
        corpus.len(),
        start.elapsed().as_secs_f64(),
        counts[0],
        counts[1],
        counts[2]
    );
    // The corpus must exercise both sides, or it tests nothing.
    assert!(counts[0] >= 100 && counts[1] >= 100, "{counts:?}");
}

#[test]
fn the_hand_made_cases_are_refused_or_handled_as_asked() {
    let cases = hand_made();
    let text = |n: &str| cases.iter().find(|c| c.0 == n).unwrap().1.clone();
    let refuse = |n: &str, want: &str| {
        let e = Scene::parse(&text(n), "x.ron")
            .err()
            .unwrap_or_else(|| panic!("{n} accepted"));
        let msg = e.to_string();
        assert!(msg.contains(want), "{n}: {msg}");
        assert!(located(&msg, "x.ron"), "{n}: {msg}");
    };
    refuse(
        "wheel-too-big",
        "robots[0].params.wheel_radius_m: a wheel of radius 0.3 m does not fit a base of radius 0.23 m",
    );
    refuse("tiny-base", "wheel_radius_m");
    refuse(
        "huge-ellipse",
        "robots[0].reference.radii_m: 200000000000 m is beyond the world's ±10000 m",
    );
    refuse(
        "far-goal",
        "robots[0].reference.pose.x: 1000000 m is beyond the world's",
    );
    refuse("far-obstacle", "obstacles[0].center_m:");
    refuse(
        "seed-fraction",
        "`seed`: expected a whole number >= 0, got 1.5",
    );
    refuse("seed-negative", "expected a whole number >= 0, got -3");
    refuse("empty-new-path", "a new path needs at least one pose");
    refuse(
        "light-chassis",
        "robots[0].params.mass_kg: robot \"robot\" of mass 0.1 kg",
    );
    refuse("name-newline", "control characters");
    refuse(
        "event-at-end",
        "events[0].at_s: 1 s is at or after the end of the scene (1 s)",
    );
    refuse("many-pulses", "pulses_per_rev");
    refuse("record-fast", "record_rate_hz");
    refuse("substeps-max", "plant.substeps: 255");
    refuse("rollers-light-wheels", "plant.wheel_mass_kg");
    refuse("payload-negative-rapier", "events[0].action:");
    refuse(
        "payload-off-none",
        "events[2].action: robot \"robot\" carries no payload to take off at t = 1.5 s",
    );
    refuse(
        "tiny-dt",
        "dt_s: 0.000000001 s is finer than the finest step",
    );
    // Obstacles are the Rapier plant's: the analytic run refuses them, pointing at them.
    let s = Scene::parse(&text("obstacle-analytic"), "x.ron").unwrap();
    let e = Sim::new(&s, PlantChoice::Scene, None)
        .err()
        .expect("refused")
        .to_string();
    assert!(e.starts_with("x.ron:2:2: obstacles: the scene has 1 obstacle(s), which only the Rapier plant simulates"), "{e}");
    // Accepted: a BOM, a name with a comma (quoted in CSV), a zone over the whole plane.
    for n in ["bom", "name-comma", "zone-everywhere"] {
        Scene::parse(&text(n), "x.ron").unwrap_or_else(|e| panic!("{n}: {e}"));
    }
}

#[test]
fn a_run_past_a_billion_steps_is_refused_with_its_estimate_and_the_way_to_insist() {
    let s = Scene::parse(
        "Scene(duration_s: 3000.0, dt_s: 1e-6, robots: [()])",
        "x.ron",
    )
    .unwrap();
    let e = Sim::new(&s, PlantChoice::Scene, None)
        .err()
        .expect("refused")
        .to_string();
    assert!(
        e.contains("3.000e9 plant steps for 1 robot(s), about "),
        "{e}"
    );
    // The estimate is the steps at the speed it says it assumed, and says that it is assumed.
    let minutes: f64 = e
        .split("about ")
        .nth(1)
        .and_then(|r| r.split(" min on the analytic plant at ").next())
        .and_then(|m| m.parse().ok())
        .unwrap_or_else(|| panic!("no estimate in minutes: {e}"));
    let rate: f64 = e
        .split(" min on the analytic plant at ")
        .nth(1)
        .and_then(|r| r.split(" robot-steps/s (assumed").next())
        .and_then(|r| r.parse().ok())
        .unwrap_or_else(|| panic!("no assumed speed: {e}"));
    assert!((minutes - 3e9 / rate / 60.0).abs() <= 0.5, "{e}");
    assert!(e.contains("`omnibot bench` measures this one"), "{e}");
    assert!(e.contains("--allow-long"), "{e}");
    // On rollers an hour comes sooner than a billion steps.
    let s = Scene::parse(
        "Scene(plant: Rapier(wheels: Rollers), duration_s: 100000.0, robots: [(), ()])",
        "x.ron",
    )
    .unwrap();
    let e = Sim::new(&s, PlantChoice::Scene, None)
        .err()
        .expect("refused")
        .to_string();
    assert!(
        e.contains("plant steps for 2 robot(s), about ")
            && e.contains(" h on the Rapier (roller wheels) plant at "),
        "{e}"
    );
    assert!(Sim::new_unbounded(&s, PlantChoice::Scene, Some(0.01)).is_ok());
}

/// Fields of one CSV line (RFC 4180 quoting).
fn csv_fields(line: &str) -> usize {
    let (mut n, mut quoted) = (1, false);
    for c in line.chars() {
        match c {
            '"' => quoted = !quoted,
            ',' if !quoted => n += 1,
            _ => {}
        }
    }
    n
}

/// CSV records of `text`, quoted line breaks kept inside their record.
fn csv_records(text: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut cur = String::new();
    for line in text.split_inclusive('\n') {
        cur.push_str(line);
        if cur.matches('"').count().is_multiple_of(2) {
            out.push(cur.trim_end_matches('\n').to_string());
            cur.clear();
        }
    }
    assert!(cur.is_empty(), "unterminated quote in the CSV");
    out
}

/// After `run --out dir`: whole files when it succeeded, no final-named ones when it failed.
fn check_outputs(name: &str, dir: &Path, code: i32, pictures: bool) {
    let finals = ["telemetry.csv", "summary.json", "plots.png", "final.png"];
    if code != 0 {
        for f in finals {
            assert!(
                !dir.join(f).exists(),
                "{name}: failed (exit {code}) but left {f}"
            );
        }
        return;
    }
    let csv = std::fs::read_to_string(dir.join("telemetry.csv")).unwrap();
    let records = csv_records(&csv);
    let width = csv_fields(&records[0]);
    assert!(records.len() > 1, "{name}: no telemetry rows");
    for r in &records {
        assert_eq!(csv_fields(r), width, "{name}: a torn or unquoted row: {r}");
    }
    let summary = std::fs::read_to_string(dir.join("summary.json")).unwrap();
    serde_json::from_str::<serde_json::Value>(&summary)
        .unwrap_or_else(|e| panic!("{name}: summary.json: {e}"));
    let mut pngs = vec!["plots.png"];
    if pictures {
        pngs.push("final.png");
    }
    for png in pngs {
        image::open(dir.join(png)).unwrap_or_else(|e| panic!("{name}: {png}: {e}"));
    }
}

#[test]
fn the_binary_checks_and_runs_a_sample_of_the_corpus_with_and_without_pictures() {
    let tmp = temp_dir("binary");
    let corpus = corpus();
    let mut rng = fastrand::Rng::with_seed(seed() ^ 1);
    // The hand-made cases, then a sample of the mutants; every fifth run draws pictures.
    let mut picked: Vec<&(String, String)> = corpus.iter().take(hand_made().len()).collect();
    let mutants: Vec<&(String, String)> = corpus.iter().skip(hand_made().len()).collect();
    for _ in 0..40 {
        picked.push(mutants[rng.usize(..mutants.len())]);
    }
    // Not a scene at all: an endless device and a directory.
    for path in ["/dev/zero", "/tmp"] {
        let out = omnibot(&["check", path]);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{path}: {stderr}");
        assert!(
            stderr.starts_with(&format!("error: {path}: cannot read the scene: ")),
            "{stderr}"
        );
    }
    let start = Instant::now();
    let (mut ran, mut drew, mut failed) = (0, 0, 0);
    for (k, (name, text)) in picked.iter().enumerate() {
        let file: PathBuf = tmp.join(format!("{name}.ron"));
        std::fs::write(&file, text).unwrap();
        let f = file.to_str().unwrap();
        let check = omnibot(&["check", f]);
        let stderr = String::from_utf8_lossy(&check.stderr).into_owned();
        let code = check.status.code().unwrap_or(-1);
        assert!(
            (0..=2).contains(&code) && !stderr.contains("panicked"),
            "{name}: check exit {code}: {stderr}"
        );
        if code == 2 {
            let line = stderr
                .lines()
                .find(|l| l.starts_with("error: "))
                .unwrap_or("");
            assert!(
                located(line.trim_start_matches("error: "), f),
                "{name}: {stderr}"
            );
            continue;
        }
        let out_dir = tmp.join(format!("out-{k}"));
        // A stale result from an earlier run must not survive a failing one.
        std::fs::create_dir_all(&out_dir).unwrap();
        std::fs::write(out_dir.join("summary.json"), "{\"stale\": true}").unwrap();
        let pictures = k % 5 == 0;
        let mut args = vec![
            "run",
            f,
            "--duration",
            "1",
            "--out",
            out_dir.to_str().unwrap(),
        ];
        if pictures {
            args.extend(["--frames", "2", "--size", "320x200"]);
        } else {
            args.push("--no-render");
        }
        let t0 = Instant::now();
        let run = omnibot(&args);
        let took = t0.elapsed();
        let stderr = String::from_utf8_lossy(&run.stderr).into_owned();
        let code = run.status.code().unwrap_or(-1);
        assert!(
            (0..=2).contains(&code) && !stderr.contains("panicked"),
            "{name}: run exit {code}: {stderr}"
        );
        assert!(
            took < Duration::from_secs(30),
            "{name}: `run --duration 1` took {took:?}"
        );
        check_outputs(name, &out_dir, code, pictures);
        ran += 1;
        drew += usize::from(pictures && code == 0);
        failed += usize::from(code == 1);
    }
    eprintln!(
        "{} scenes through the binary in {:.1} s: {ran} run ({drew} with pictures, {failed} failed while running)",
        picked.len(),
        start.elapsed().as_secs_f64()
    );
    assert!(
        ran >= 15 && drew >= 3,
        "the sample exercises too little: {ran} run, {drew} drawn"
    );
}

#[test]
fn a_word_where_a_number_goes_is_named_with_its_field_and_what_ron_calls_nan_and_inf() {
    for (word, column) in [("nan", 34), ("Infinity", 34), ("infinity", 34)] {
        let text = format!("Scene(robots: [(params: (mass_kg: {word}))])");
        let e = Scene::parse(&text, "x.ron").unwrap_err().to_string();
        assert_eq!(
            e,
            format!(
                "x.ron:1:{column}: `mass_kg`: expected a number, got `{word}` (RON writes NaN and inf, and a scene needs finite numbers)"
            )
        );
    }
}

#[test]
fn a_duration_asked_past_the_guard_is_named_as_asked_not_as_the_scenes() {
    let s = Scene::parse("Scene(duration_s: 10.0, robots: [()])", "x.ron").unwrap();
    let e = Sim::new(&s, PlantChoice::Rapier, Some(1e7))
        .err()
        .expect("refused")
        .to_string();
    assert!(
        e.starts_with("the duration asked instead of the scene's: the run is 1.000e10 plant steps"),
        "{e}"
    );
}
