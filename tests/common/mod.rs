//! Helpers the integration tests share: running the `omnibot` binary, a fresh scratch folder, the
//! shipped scenes' paths. Each test file uses a part of them.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// Runs the binary with `args` and these extra environment variables.
pub fn omnibot_env(args: &[&str], env: &[(&str, &str)]) -> Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_omnibot"));
    c.args(args);
    for (k, v) in env {
        c.env(k, v);
    }
    c.output().unwrap()
}

pub fn omnibot(args: &[&str]) -> Output {
    omnibot_env(args, &[])
}

/// `omnibot run SCENE --out OUT --no-render` on `threads` threads (`RAYON_NUM_THREADS`); fails the
/// test if the run fails. Returns (telemetry.csv, summary.json) as written.
pub fn run_on_threads(scene: &Path, out: &Path, threads: usize) -> (String, String) {
    let threads = threads.to_string();
    let o = omnibot_env(
        &[
            "run",
            scene.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--no-render",
        ],
        &[("RAYON_NUM_THREADS", &threads)],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let read = |f: &str| std::fs::read_to_string(out.join(f)).unwrap();
    (read("telemetry.csv"), read("summary.json"))
}

/// An empty folder of its own for this test binary and `name`.
pub fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!(
        "omnibot-{}-{}-{name}",
        env!("CARGO_CRATE_NAME"),
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The path of a shipped scene, `file` with its extension.
pub fn scene_path(file: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("assets/scenes")
        .join(file)
}
