//! The window's video under Xvfb: V starts and stops it, the GIF lands beside the screenshots at
//! the window's size with each frame shown as long as it was on screen, the window is not stalled
//! while it records, and a video still going when the session ends is finished, not torn.

use crate::common::temp_dir;
use crate::harness::{SCENE, SIZE, drive_with};
use image::AnimationDecoder;

/// The frames of a GIF and how long each is shown (s).
fn gif_frames(path: &std::path::Path) -> Vec<(image::RgbaImage, f64)> {
    let file = std::io::BufReader::new(std::fs::File::open(path).unwrap());
    image::codecs::gif::GifDecoder::new(file)
        .unwrap()
        .into_frames()
        .map(|f| {
            let f = f.unwrap();
            let (n, d) = f.delay().numer_denom_ms();
            (f.into_buffer(), f64::from(n) / f64::from(d) / 1e3)
        })
        .collect()
}

#[test]
fn v_records_the_window_as_a_gif_beside_the_screenshots_in_real_time() {
    let dir = temp_dir("video");
    let state = drive_with(
        &dir,
        SCENE,
        "",
        "sleep 3\nxdotool key v\nsleep 4\nxdotool key v\nsleep 2\nxdotool key F12\nsleep 1\nxdotool key v\nsleep 1.5",
        // Ends while the second video records.
        "xdotool key Escape",
    );
    let videos = state["videos"].as_array().unwrap();
    assert_eq!(videos.len(), 2, "{state:#}");
    let shots = dir.join("shots");
    let png = std::fs::read_dir(&shots)
        .unwrap()
        .flatten()
        .any(|e| e.file_name().to_string_lossy().ends_with(".png"));
    assert!(png, "the F12 screenshot is in the same folder");
    for v in videos {
        let path = std::path::PathBuf::from(v["path"].as_str().unwrap());
        assert_eq!(path.parent().unwrap(), shots);
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        assert!(
            name.starts_with("omnibot-video-") && name.ends_with(".gif"),
            "{name}"
        );
        assert!(!omnibot::files::partial_path(&path).exists());
        let frames = gif_frames(&path);
        assert_eq!(frames.len() as u64, v["frames"].as_u64().unwrap(), "{v}");
        assert!(frames.len() >= 4, "{v}");
        for (img, _) in &frames {
            assert_eq!(img.dimensions(), SIZE, "the whole window");
        }
        // Played back, it lasts as long as it recorded.
        let shown: f64 = frames.iter().map(|(_, d)| d).sum();
        let seconds = v["seconds"].as_f64().unwrap();
        assert!(
            (shown - seconds).abs() < 0.1 + 0.03 * seconds,
            "{shown} s shown of {seconds} s"
        );
        // The scene's floor on the left, the panel's dark background on the right.
        let (img, _) = &frames[frames.len() / 2];
        let floor = img.get_pixel(20, SIZE.1 - 20);
        assert!(
            floor[0] > 180 && floor[1] > 180 && floor[2] > 170,
            "{floor:?}"
        );
        let panel = img.get_pixel(SIZE.0 - 10, SIZE.1 - 10);
        assert!(panel[0] < 80 && panel[1] < 80 && panel[2] < 80, "{panel:?}");
    }
    // The first one, started and stopped with V, ran 4 s. The video backs off to keep the window
    // at 85 % of its frame rate before; this VM's own frame rate wanders by ±15 % from one few
    // seconds to the next, so the bound here only proves the video never stalls the window (the
    // ratios measured are in the note).
    let first = &videos[0];
    let seconds = first["seconds"].as_f64().unwrap();
    assert!((3.5..5.0).contains(&seconds), "{first}");
    let (during, before) = (
        first["window_fps"].as_f64().unwrap(),
        first["window_fps_before"].as_f64().unwrap(),
    );
    assert!(
        during >= 0.6 * before,
        "{during:.1} fps recording, {before:.1} before"
    );
    let out = std::fs::read_to_string(dir.join("out.txt")).unwrap();
    assert!(out.contains("saved video "), "{out}");
}
