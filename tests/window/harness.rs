//! The window tests' harness: the sandbox run under an Xvfb server of each test's own, driven by
//! xdotool, its state file read back; where world points fall in the window; its screenshots.
//! Needs `Xvfb` and `xdotool` (package `xvfb` and `xdotool`; the CI script installs them); without
//! them these tests fail rather than pass unseen.
use omnibot::render::{Bounds, Camera, CameraView};
use omnibot::scene::Scene;
use omnibot::sim::{PlantChoice, Sim};
use std::path::Path;
use std::process::Command;

pub(crate) const SCENE: &str = r#"Scene(
    name: "drive-test",
    duration_s: 60.0,
    robots: [(name: "robot", controller: Adaptive(k_hat0: 15.0))],
)"#;
pub(crate) const SIZE: (u32, u32) = (800, 450);
pub(crate) const PANEL_PX: u32 = 300;

/// Runs `omnibot drive` on the test scene under Xvfb with `actions` (shell, `$WID` is the window)
/// and returns the state file's JSON.
pub(crate) fn drive(dir: &Path, actions: &str) -> serde_json::Value {
    drive_scene(dir, SCENE, actions)
}

/// As `drive`, on the scene `text`.
pub(crate) fn drive_scene(dir: &Path, text: &str, actions: &str) -> serde_json::Value {
    drive_until(
        dir,
        text,
        actions,
        "xdotool key F12\nsleep 1\nxdotool key Escape",
    )
}

/// As `drive_scene`, ended by `finish` (by default a screenshot, then Escape).
pub(crate) fn drive_until(
    dir: &Path,
    text: &str,
    actions: &str,
    finish: &str,
) -> serde_json::Value {
    drive_with(dir, text, "", actions, finish)
}

/// As `drive_until`, with more command-line arguments `args` for `omnibot drive`.
pub(crate) fn drive_with(
    dir: &Path,
    text: &str,
    args: &str,
    actions: &str,
    finish: &str,
) -> serde_json::Value {
    let scene = dir.join("scene.ron");
    std::fs::write(&scene, text).unwrap();
    let command = format!(
        "drive \"{scene}\" {args} --top --size {w}x{h}",
        scene = scene.display(),
        w = SIZE.0,
        h = SIZE.1
    );
    window_session(dir, &command, actions, finish)
}

/// Runs `omnibot {command}` (a command that opens the window) under Xvfb with `actions` and
/// `finish` (shell, `$WID` is the window), and returns the state file's JSON.
pub(crate) fn window_session(
    dir: &Path,
    command: &str,
    actions: &str,
    finish: &str,
) -> serde_json::Value {
    for tool in ["Xvfb", "xdotool"] {
        let found = Command::new("sh")
            .args(["-c", &format!("command -v {tool}")])
            .output()
            .unwrap()
            .status
            .success();
        assert!(found, "{tool} is missing: apt-get install -y xvfb xdotool");
    }
    let state = dir.join("state.json");
    let script = format!(
        r#"
"{bin}" {command} --state-file "{state}" --screenshot-dir "{shots}" > "{dir}/out.txt" 2> "{dir}/err.txt" &
PID=$!
for i in $(seq 1 150); do
  WID=$(xdotool search --name '^omnibot' 2>/dev/null | head -1)
  [ -n "$WID" ] && break
  sleep 0.2
done
[ -n "$WID" ] || {{ echo "no window"; kill $PID; exit 3; }}
sleep 1.5
xdotool windowfocus --sync "$WID"
{actions}
{finish}
wait $PID
"#,
        bin = env!("CARGO_BIN_EXE_omnibot"),
        state = state.display(),
        shots = dir.join("shots").display(),
        dir = dir.display(),
        finish = finish,
    );
    // One X server at a time (two starting together can leave one client without its server),
    // and one more try when the window's process found no server at all.
    static ONE_AT_A_TIME: std::sync::Mutex<()> = std::sync::Mutex::new(());
    let _turn = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let run = || {
        let server = XServer::start();
        Command::new("timeout")
            .args(["120", "bash", "-c", &script])
            .env("DISPLAY", format!(":{}", server.number))
            .output()
            .unwrap()
    };
    let mut out = run();
    let no_server = |dir: &Path| {
        std::fs::read_to_string(dir.join("err.txt"))
            .unwrap_or_default()
            .contains("Failed to open connection to X server")
    };
    for _ in 0..2 {
        if out.status.success() || !no_server(dir) {
            break;
        }
        out = run();
    }
    let err = std::fs::read_to_string(dir.join("err.txt")).unwrap_or_default();
    assert!(
        out.status.success(),
        "drive failed: {}\n{}\n{err}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(!err.contains("panicked"), "{err}");
    serde_json::from_str(&std::fs::read_to_string(&state).unwrap()).unwrap()
}

/// An Xvfb server of this test's own, stopped when dropped. Started directly rather than through
/// `xvfb-run`, whose readiness handshake now and then left the client without a server.
pub(crate) struct XServer {
    number: u32,
    child: std::process::Child,
}

impl XServer {
    fn start() -> Self {
        for _ in 0..20 {
            let number = display_number();
            let socket = format!("/tmp/.X11-unix/X{number}");
            if Path::new(&socket).exists() || Path::new(&format!("/tmp/.X{number}-lock")).exists() {
                continue;
            }
            let mut child = Command::new("Xvfb")
                .args([
                    &format!(":{number}"),
                    "-screen",
                    "0",
                    "1280x1024x24",
                    "-nolisten",
                    "tcp",
                    "-ac",
                ])
                .stdout(std::process::Stdio::null())
                .stderr(std::process::Stdio::null())
                .spawn()
                .expect("Xvfb is missing: apt-get install -y xvfb xdotool");
            // Ready when a client gets an answer from it (its socket appears before it accepts);
            // gone if it exited (the number was taken).
            for _ in 0..100 {
                let answers = Path::new(&socket).exists()
                    && Command::new("xdotool")
                        .arg("getdisplaygeometry")
                        .env("DISPLAY", format!(":{number}"))
                        .stdout(std::process::Stdio::null())
                        .stderr(std::process::Stdio::null())
                        .status()
                        .is_ok_and(|s| s.success());
                if answers {
                    return Self { number, child };
                }
                if child.try_wait().ok().flatten().is_some() {
                    break;
                }
                std::thread::sleep(std::time::Duration::from_millis(100));
            }
            let _ = child.kill();
            let _ = child.wait();
        }
        panic!("no Xvfb server would start");
    }
}

impl Drop for XServer {
    fn drop(&mut self) {
        // SIGTERM first, so that it removes its socket and lock file; SIGKILL if it lingers.
        let _ = Command::new("kill")
            .args(["-TERM", &self.child.id().to_string()])
            .status();
        for _ in 0..30 {
            if self.child.try_wait().ok().flatten().is_some() {
                return;
            }
            std::thread::sleep(std::time::Duration::from_millis(100));
        }
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// A display number of this test's own to start from (different in each test process).
pub(crate) fn display_number() -> u32 {
    static NEXT: std::sync::atomic::AtomicU32 = std::sync::atomic::AtomicU32::new(0);
    let k = NEXT.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
    100 + (std::process::id() % 200) * 20 + 2 * k
}

/// The window pixel showing world point (x, y) in the sandbox's first top view.
pub(crate) fn pixel_of(x: f64, y: f64) -> (i64, i64) {
    pixel_in(SCENE, x, y)
}

/// The window pixel showing world point (x, y) in the first top view of the scene `text`.
pub(crate) fn pixel_in(text: &str, x: f64, y: f64) -> (i64, i64) {
    let scene = Scene::parse(text, "drive-test").unwrap();
    let snap = Sim::new(&scene, PlantChoice::Scene, Some(24.0 * 3600.0))
        .unwrap()
        .view();
    // The scene takes the window left of the 300 px panel.
    let aspect = (SIZE.0 - PANEL_PX) as f32 / SIZE.1 as f32;
    let cam = Camera::frame(CameraView::Top, &snap, &Bounds::of(&snap), aspect);
    let p = cam
        .view_proj
        .project_point3(omnibot::render::glam::Vec3::new(x as f32, y as f32, 0.0));
    (
        ((p.x + 1.0) * 0.5 * (SIZE.0 - PANEL_PX) as f32).round() as i64,
        ((1.0 - p.y) * 0.5 * SIZE.1 as f32).round() as i64,
    )
}

pub(crate) fn pose(state: &serde_json::Value) -> [f64; 3] {
    let p = &state["robots"][0]["pose"];
    [0, 1, 2].map(|i| p[i].as_f64().unwrap())
}

/// The whole-window screenshot (shift+F12) the session saved.
pub(crate) fn window_shot(dir: &Path) -> image::RgbaImage {
    let shot = std::fs::read_dir(dir.join("shots"))
        .unwrap()
        .filter_map(|e| e.ok().map(|e| e.path()))
        // By file name: the test's folder is named after the test binary, `omnibot-window-…` too.
        .find(|p| {
            p.file_name()
                .is_some_and(|n| n.to_string_lossy().starts_with("omnibot-window-"))
        })
        .expect("no window screenshot");
    image::open(&shot).unwrap().to_rgba8()
}

pub(crate) fn screenshot(dir: &Path) -> image::RgbaImage {
    let shots: Vec<_> = std::fs::read_dir(dir.join("shots"))
        .unwrap()
        .filter_map(|e| e.ok().map(|e| e.path()))
        .collect();
    assert_eq!(shots.len(), 1, "{shots:?}");
    image::open(&shots[0]).unwrap().to_rgba8()
}
