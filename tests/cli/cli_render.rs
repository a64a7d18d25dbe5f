//! The picture side of the `omnibot` binary: `render` and `run --out` write PNGs (and a GIF) of the
//! requested size; bad sizes, times, paths and adapters get a clear error, exit code 2, no panic.

use crate::common::{omnibot, omnibot_env, temp_dir};
use std::path::Path;
use std::process::Output;

fn scene(name: &str) -> String {
    crate::common::scene_path(name)
        .to_string_lossy()
        .into_owned()
}

/// Exit code 2, no panic, and every `want` in stderr.
fn assert_bad_input(out: &Output, want: &[&str]) {
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    for w in want {
        assert!(stderr.contains(w), "missing `{w}` in: {stderr}");
    }
}

#[test]
fn render_writes_a_png_of_the_requested_size() {
    let dir = temp_dir("size");
    let png = dir.join("shot.png");
    let out = omnibot(&[
        "render",
        &scene("paper-line.ron"),
        "--out",
        png.to_str().unwrap(),
        "--at",
        "3",
        "--size",
        "320x200",
        "--camera",
        "orbit",
    ]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(
        stderr.contains("render: adapter "),
        "adapter not logged: {stderr}"
    );
    let img = image::open(&png).unwrap();
    assert_eq!((img.width(), img.height()), (320, 200));
    assert!(!dir.join("shot.png.partial").exists());
}

#[test]
fn bad_sizes_times_paths_and_adapters_are_refused() {
    let dir = temp_dir("bad");
    let png = dir.join("shot.png");
    let png = png.to_str().unwrap();
    let line = scene("paper-line.ron");
    assert_bad_input(
        &omnibot(&["render", &line, "--out", png, "--size", "0x0"]),
        &["0x0 has no pixels"],
    );
    assert_bad_input(
        &omnibot(&["render", &line, "--out", png, "--size", "wide"]),
        &["is not WIDTHxHEIGHT"],
    );
    assert_bad_input(
        &omnibot(&["render", &line, "--out", png, "--size", "100000x100"]),
        &["image size 100000x100 is not allowed: each side must be 1 to"],
    );
    assert_bad_input(
        &omnibot(&["render", &line, "--out", png, "--at", "999"]),
        &["--at 999 s is past the end of", "paper-line.ron"],
    );
    assert_bad_input(
        &omnibot(&["render", &line, "--out", png, "--at", "-1"]),
        &["must be a finite number of seconds ≥ 0, got -1"],
    );
    // A file that cannot be written is a failure of the output (1), not bad input (2).
    let out = omnibot(&["render", &line, "--out", "/nonexistent/dir/shot.png"]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("/nonexistent/dir/shot.png: cannot write"),
        "{stderr}"
    );
    assert_bad_input(
        &omnibot(&["render", &line, "--out", png, "--adapter", "no-such-gpu"]),
        &["no graphics adapter: wanted an adapter matching `no-such-gpu`; found llvmpipe"],
    );
    // No driver at all: no Vulkan ICD and no EGL vendor.
    assert_bad_input(
        &omnibot_env(
            &["render", &line, "--out", png],
            &[
                ("VK_ICD_FILENAMES", "/nonexistent.json"),
                ("VK_DRIVER_FILES", "/nonexistent.json"),
                ("__EGL_VENDOR_LIBRARY_FILENAMES", "/nonexistent.json"),
            ],
        ),
        &["no graphics adapter: wanted any adapter; found none"],
    );
    assert!(!Path::new(png).exists());
}

#[test]
fn run_out_writes_plots_final_frame_png_sequence_and_gif() {
    let dir = temp_dir("run");
    let out_dir = dir.join("out");
    let out = omnibot(&[
        "run",
        &scene("paper-ellipse.ron"),
        "--duration",
        "4",
        "--out",
        out_dir.to_str().unwrap(),
        "--frames",
        "5",
        "--gif",
        "--size",
        "240x160",
    ]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(stdout.contains("frames/ (5 PNGs)"), "{stdout}");
    let plots = image::open(out_dir.join("plots.png")).unwrap();
    assert_eq!((plots.width(), plots.height()), (1600, 1200));
    let last = image::open(out_dir.join("final.png")).unwrap();
    assert_eq!((last.width(), last.height()), (240, 160));
    for k in 0..5 {
        let f = image::open(out_dir.join(format!("frames/frame-{k:04}.png"))).unwrap();
        assert_eq!((f.width(), f.height()), (240, 160));
    }
    assert!(!out_dir.join("frames/frame-0005.png").exists());
    // The last frame is the end of the run, the same picture as final.png.
    let f4 = image::open(out_dir.join("frames/frame-0004.png")).unwrap();
    assert!(
        f4.as_bytes() == last.as_bytes(),
        "last frame differs from final.png"
    );
    let gif = std::fs::File::open(out_dir.join("run.gif")).unwrap();
    let decoder = image::codecs::gif::GifDecoder::new(std::io::BufReader::new(gif)).unwrap();
    let frames = image::AnimationDecoder::into_frames(decoder)
        .collect_frames()
        .unwrap();
    assert_eq!(frames.len(), 5);
    let leftovers: Vec<_> = std::fs::read_dir(&out_dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().ends_with(".partial"))
        .collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");
}

#[test]
fn run_without_a_renderer_still_writes_the_plots() {
    let dir = temp_dir("norender");
    let out_dir = dir.join("out");
    let out = omnibot_env(
        &[
            "run",
            &scene("paper-stabilize.ron"),
            "--duration",
            "2",
            "--out",
            out_dir.to_str().unwrap(),
            "--no-render",
        ],
        &[
            ("VK_ICD_FILENAMES", "/nonexistent.json"),
            ("VK_DRIVER_FILES", "/nonexistent.json"),
            ("__EGL_VENDOR_LIBRARY_FILENAMES", "/nonexistent.json"),
        ],
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(out_dir.join("plots.png").exists() && !out_dir.join("final.png").exists());
    // Without --no-render the missing adapter stops the run before it starts.
    let out = omnibot_env(
        &[
            "run",
            &scene("paper-stabilize.ron"),
            "--out",
            dir.join("o2").to_str().unwrap(),
        ],
        &[
            ("VK_ICD_FILENAMES", "/nonexistent.json"),
            ("VK_DRIVER_FILES", "/nonexistent.json"),
            ("__EGL_VENDOR_LIBRARY_FILENAMES", "/nonexistent.json"),
        ],
    );
    assert_bad_input(&out, &["no graphics adapter", "--no-render"]);
}

#[test]
fn paper_writes_a_report_whose_figures_all_exist() {
    let dir = temp_dir("paper");
    let out_dir = dir.join("report");
    let out = omnibot(&[
        "paper",
        "--out",
        out_dir.to_str().unwrap(),
        "--plant",
        "analytic",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let md = std::fs::read_to_string(out_dir.join("report.md")).unwrap();
    for section in [
        "(§4.2, Figs. 3 and 4)",
        "(§4.3, Fig. 5)",
        "(§4.4, Fig. 6)",
        "law as printed",
        "Adaptive against fixed gains",
        "## Reading",
    ] {
        assert!(md.contains(section), "report lacks {section}");
    }
    // Every linked picture exists and is a PNG.
    let mut links = 0;
    for part in md.split("](").skip(1) {
        let file = &part[..part.find(')').unwrap()];
        assert!(file.ends_with(".png"), "{file}");
        image::open(out_dir.join(file)).unwrap_or_else(|e| panic!("{file}: {e}"));
        links += 1;
    }
    assert!(links >= 6, "only {links} figures linked");
    assert!(!out_dir.join("report.md.partial").exists());
}

#[test]
fn a_frame_too_large_for_the_adapter_is_refused_before_the_run() {
    let dir = temp_dir("huge");
    let png = dir.join("x.png");
    let out = omnibot(&[
        "render",
        &scene("paper-line.ron"),
        "--at",
        "0.1",
        "--out",
        png.to_str().unwrap(),
        "--size",
        "16384x16384",
    ]);
    assert_bad_input(
        &out,
        &["image size 16384x16384 is too large", "largest buffer"],
    );
    assert!(!png.exists());
}

#[test]
fn hundreds_of_robots_fit_in_one_picture() {
    // Once one vertex buffer past ~400 robots: "Buffer size .. is greater than the maximum".
    let dir = temp_dir("crowd");
    let robots: Vec<String> = (0..450)
        .map(|i| {
            format!(
                "(start: (x: {}, y: {}))",
                f64::from(i % 25) * 0.8,
                f64::from(i / 25) * 0.8
            )
        })
        .collect();
    let file = dir.join("crowd.ron");
    std::fs::write(
        &file,
        format!("Scene(duration_s: 0.05, robots: [{}])", robots.join(", ")),
    )
    .unwrap();
    let png = dir.join("crowd.png");
    let out = omnibot(&[
        "render",
        file.to_str().unwrap(),
        "--out",
        png.to_str().unwrap(),
        "--size",
        "320x180",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let img = image::open(&png).unwrap().to_rgba8();
    // Robots all over the frame: most columns have a pixel far from the ground's grey.
    let coloured = (0..img.width())
        .filter(|&x| {
            (0..img.height()).any(|y| {
                let p = img.get_pixel(x, y).0;
                p[0].abs_diff(p[1]) > 60 || p[1].abs_diff(p[2]) > 60
            })
        })
        .count();
    assert!(
        coloured > img.width() as usize / 2,
        "{coloured} coloured columns"
    );
}

/// The pixel column where the green y axis is drawn: the one with the most axis-green pixels in
/// the top rows of the frame, a margin no robot reaches.
fn y_axis_column(img: &image::RgbaImage) -> u32 {
    (0..img.width())
        .max_by_key(|&x| {
            (0..img.height() / 10)
                .filter(|&y| {
                    let p = img.get_pixel(x, y).0;
                    p[0] < 90 && p[1] > 110 && p[2] < 90
                })
                .count()
        })
        .unwrap()
}

#[test]
fn frames_of_a_run_hold_the_camera_still_and_start_at_the_start_poses() {
    let dir = temp_dir("still");
    let out = dir.join("out");
    let o = omnibot(&[
        "run",
        &scene("paper-ellipse.ron"),
        "--out",
        out.to_str().unwrap(),
        "--frames",
        "4",
        "--size",
        "320x180",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let cols: Vec<u32> = (0..4)
        .map(|k| {
            let img = image::open(out.join(format!("frames/frame-{k:04}.png")))
                .unwrap()
                .to_rgba8();
            y_axis_column(&img)
        })
        .collect();
    assert!(
        cols.iter().all(|c| *c == cols[0]),
        "the origin moves: {cols:?}"
    );
    // Frame 0 of the fleet shows five robots apart, not one pile at the origin.
    let png = dir.join("fleet0.png");
    let o = omnibot(&[
        "render",
        &scene("fleet.ron"),
        "--at",
        "0",
        "--out",
        png.to_str().unwrap(),
        "--size",
        "320x180",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let img = image::open(&png).unwrap().to_rgba8();
    // The fleet's first robot is blue (Tableau 10), its fourth orange: both drawn, apart.
    let centroid = |want: [u8; 3]| {
        let (mut sx, mut n) = (0u64, 0u64);
        for (x, _, p) in img.enumerate_pixels() {
            if (0..3).all(|c| p.0[c].abs_diff(want[c]) < 25) {
                sx += u64::from(x);
                n += 1;
            }
        }
        assert!(n > 50, "no robot of colour {want:?}");
        sx / n
    };
    let (blue, orange) = (centroid([31, 119, 180]), centroid([255, 127, 14]));
    assert!(
        blue.abs_diff(orange) > 30,
        "blue at {blue}, orange at {orange}"
    );
}

#[test]
fn robots_on_top_of_each_other_draw_one_over_the_other_without_speckle() {
    // Two robots a tenth of a millimetre and a hundredth of a radian apart (two controllers on one
    // path): the second is drawn over the first, not a speckle of both colours.
    let dir = temp_dir("zfight");
    let file = dir.join("pair.ron");
    std::fs::write(
        &file,
        "Scene(duration_s: 0.01, robots: [(name: \"a\"), (name: \"b\", start: (x: 0.0001, theta: 0.01))])",
    )
    .unwrap();
    let png = dir.join("pair.png");
    let o = omnibot(&[
        "render",
        file.to_str().unwrap(),
        "--out",
        png.to_str().unwrap(),
        "--at",
        "0",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let img = image::open(&png).unwrap().to_rgba8();
    let count = |want: [u8; 3]| {
        img.pixels()
            .filter(|p| (0..3).all(|c| p.0[c].abs_diff(want[c]) < 40))
            .count()
    };
    let (blue, red) = (count([31, 119, 180]), count([214, 39, 40]));
    assert!(red > 10_000, "{red} red pixels");
    assert!(
        blue < red / 200,
        "{blue} blue pixels show through {red} red ones"
    );
}
