//! `omnibot bench --render`: frame time of the renderer on the paper's ellipse after 60 s (a full
//! trail), at 1280×720: geometry built from the snapshot, drawn, and read back, median of several
//! frames after a warm-up. PNG encoding is timed apart.

use super::{Bounds, Camera, CameraView, RenderError, Renderer, SceneGeometry};
use crate::scene::Scene;
use crate::sim::{PlantChoice, Sim, SimError};
use serde::Serialize;
use std::time::Instant;

/// What the render benchmark measured.
#[derive(Debug, Clone, Serialize)]
pub struct RenderBenchResult {
    /// The adapter that drew, as logged ([`super::AdapterSummary`]'s text).
    pub adapter: String,
    /// MSAA samples per pixel.
    pub msaa_samples: u32,
    /// Frame width (px).
    pub width: u32,
    /// Frame height (px).
    pub height: u32,
    /// The camera view, lower case ("top", "orbit", ...).
    pub camera: String,
    /// Triangles in one frame's geometry.
    pub triangles: usize,
    /// Line segments in one frame's geometry.
    pub line_segments: usize,
    /// Timed frames (after three warm-up frames).
    pub frames: usize,
    /// Snapshot → geometry → draw → readback, median (ms).
    pub frame_ms: f64,
    /// The quickest timed frame (ms).
    pub min_frame_ms: f64,
    /// The slowest timed frame (ms).
    pub max_frame_ms: f64,
    /// Of which building the geometry on the CPU, median (ms).
    pub geometry_ms: f64,
    /// Encoding one frame as PNG, median (ms).
    pub png_ms: f64,
}

/// Why the benchmark could not run.
#[derive(Debug, thiserror::Error)]
pub enum RenderBenchError {
    /// The scene could not be run to its end.
    #[error(transparent)]
    Sim(#[from] SimError),
    /// The renderer failed to draw, read back or encode a frame.
    #[error(transparent)]
    Render(#[from] RenderError),
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// Runs `scene` to its end, then times `frames` frames of `camera` at `width`×`height` after three
/// warm-up frames.
pub fn bench_render(
    renderer: &mut Renderer,
    scene: &Scene,
    camera: CameraView,
    width: u32,
    height: u32,
    frames: usize,
) -> Result<RenderBenchResult, RenderBenchError> {
    let mut sim = Sim::new(scene, PlantChoice::Scene, None)?;
    sim.run(&mut |_| {})?;
    let snap = sim.view();
    let opts = super::RenderOptions {
        width,
        height,
        camera,
    };
    let frames = frames.max(1);
    let (mut frame_ms, mut geometry_ms, mut png_ms) = (Vec::new(), Vec::new(), Vec::new());
    let (mut triangles, mut segments) = (0, 0);
    for i in 0..frames + 3 {
        let start = Instant::now();
        let bounds = Bounds::of(&snap);
        let geometry = SceneGeometry::build(&snap, &bounds);
        let built = start.elapsed();
        let cam = Camera::frame(opts.camera, &snap, &bounds, width as f32 / height as f32);
        let rgba = renderer.gpu.draw(&geometry, cam.view_proj, width, height)?;
        let total = start.elapsed();
        let img = image::RgbaImage::from_raw(width, height, rgba)
            .ok_or_else(|| RenderError::Device("the frame read back has the wrong size".into()))?;
        let t0 = Instant::now();
        let mut png = Vec::new();
        img.write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)
            .map_err(|e| RenderError::Device(format!("encoding PNG: {e}")))?;
        let encoded = t0.elapsed();
        triangles = geometry.triangles.len() / 3;
        segments = geometry.lines.len() / 6;
        if i >= 3 {
            frame_ms.push(total.as_secs_f64() * 1e3);
            geometry_ms.push(built.as_secs_f64() * 1e3);
            png_ms.push(encoded.as_secs_f64() * 1e3);
        }
    }
    let fm = median(&mut frame_ms);
    Ok(RenderBenchResult {
        adapter: renderer.adapter().to_string(),
        msaa_samples: renderer.sample_count(),
        width,
        height,
        camera: format!("{camera:?}").to_lowercase(),
        triangles,
        line_segments: segments,
        frames,
        frame_ms: fm,
        min_frame_ms: frame_ms[0],
        max_frame_ms: frame_ms[frames - 1],
        geometry_ms: median(&mut geometry_ms),
        png_ms: median(&mut png_ms),
    })
}
