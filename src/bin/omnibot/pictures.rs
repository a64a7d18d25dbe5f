//! Pictures of a run for the CLI: the renderer set up from flags, frames taken at fixed times while
//! the simulation advances, PNG sequences, a GIF, and the final frame.

use crate::{Failure, bad_input, failed};
use anyhow::Context;
use clap::ValueEnum;
use omnibot::render::{
    AdapterChoice, CameraView, GifWriter, RenderError, RenderOptions, Renderer, write_png,
};
use omnibot::snapshot::Snapshot;
use std::path::{Path, PathBuf};

#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum CameraArg {
    /// Straight down, orthographic (the paper's figures).
    Top,
    /// Perspective from the south-west.
    Orbit,
    /// Close-up of the first robot's first wheel and its rollers.
    Wheel,
}

impl From<CameraArg> for CameraView {
    fn from(c: CameraArg) -> Self {
        match c {
            CameraArg::Top => CameraView::Top,
            CameraArg::Orbit => CameraView::Orbit,
            CameraArg::Wheel => CameraView::Wheel { robot: 0, wheel: 0 },
        }
    }
}

/// `WxH` in pixels, e.g. 1280x720.
pub fn parse_size(s: &str) -> Result<(u32, u32), String> {
    let (w, h) = s
        .split_once(['x', 'X'])
        .ok_or_else(|| format!("`{s}` is not WIDTHxHEIGHT, e.g. 1280x720"))?;
    let num = |v: &str| {
        v.trim()
            .parse::<u32>()
            .map_err(|_| format!("`{s}` is not WIDTHxHEIGHT in whole pixels, e.g. 1280x720"))
    };
    let (w, h) = (num(w)?, num(h)?);
    if w == 0 || h == 0 {
        return Err(format!(
            "{w}x{h} has no pixels: both sides must be at least 1"
        ));
    }
    Ok((w, h))
}

/// A time ≥ 0 in seconds.
pub fn non_negative_seconds(s: &str) -> Result<f64, String> {
    let v: f64 = s.parse().map_err(|_| format!("`{s}` is not a number"))?;
    if v.is_finite() && v >= 0.0 {
        Ok(v)
    } else {
        Err(format!("must be a finite number of seconds ≥ 0, got {s}"))
    }
}

/// Exit code for a render error: bad input (2) for a size or an adapter the flags ask for that
/// this machine cannot give; a failure (1) when the device fails or a file cannot be written.
pub fn render_failure(e: RenderError) -> Failure {
    match e {
        RenderError::Size { .. } | RenderError::TooLarge { .. } | RenderError::NoAdapter { .. } => {
            bad_input(e)
        }
        RenderError::Device(_) | RenderError::Write { .. } => failed(e),
    }
}

pub fn adapter_choice(name: Option<&str>) -> AdapterChoice {
    match name {
        None => AdapterChoice::Auto,
        Some(n) if n.eq_ignore_ascii_case("software") => AdapterChoice::Software,
        Some(n) => AdapterChoice::Named(n.to_string()),
    }
}

/// A renderer for the CLI: made, logged, and checked against the requested size.
pub fn renderer(adapter: Option<&str>, opts: &RenderOptions) -> Result<Renderer, Failure> {
    let r = Renderer::new(&adapter_choice(adapter)).map_err(render_failure)?;
    eprintln!(
        "render: adapter {}, {}× MSAA",
        r.adapter(),
        r.sample_count()
    );
    r.check_size(opts.width, opts.height)
        .map_err(render_failure)?;
    Ok(r)
}

/// Fails early, before a long simulation, when `path` cannot be written.
pub fn check_writable(path: &Path) -> Result<(), Failure> {
    let path = &omnibot::files::write_target(path)
        .with_context(|| format!("{}: cannot write", path.display()))
        .map_err(crate::bad_input)?;
    let probe = omnibot::render::partial_path(path);
    std::fs::File::create(&probe)
        .with_context(|| format!("{}: cannot write", path.display()))
        .map_err(failed)?;
    let _ = std::fs::remove_file(probe);
    Ok(())
}

/// Frames taken at evenly spaced times of a run, written as PNGs and/or a GIF.
pub struct FrameSeries {
    /// What every frame shows: the whole run, framed once.
    bounds: omnibot::render::Bounds,
    times_s: Vec<f64>,
    next: usize,
    png_dir: Option<PathBuf>,
    gif: Option<GifWriter>,
    written: usize,
}

impl FrameSeries {
    /// `count` frames from t = 0 to `duration_s` (one frame: the end).
    pub fn new(
        count: u32,
        duration_s: f64,
        framing: &Snapshot,
        png_dir: Option<PathBuf>,
        gif: Option<&Path>,
    ) -> Result<Self, Failure> {
        if let Some(d) = &png_dir {
            std::fs::create_dir_all(d)
                .with_context(|| format!("{}: cannot create the frames directory", d.display()))
                .map_err(failed)?;
        }
        let gif = match gif {
            // 10 frames a second of animation, whatever the run's length.
            Some(p) => Some(GifWriter::create(p, 100).map_err(render_failure)?),
            None => None,
        };
        let times_s = if count <= 1 {
            vec![duration_s]
        } else {
            (0..count)
                .map(|k| duration_s * f64::from(k) / f64::from(count - 1))
                .collect()
        };
        Ok(Self {
            bounds: omnibot::render::Bounds::of(framing),
            times_s,
            next: 0,
            png_dir,
            gif,
            written: 0,
        })
    }

    /// What every frame of the series shows.
    pub fn bounds(&self) -> &omnibot::render::Bounds {
        &self.bounds
    }

    /// Whether a frame is due at simulated time `t_s` on a clock of step `dt_s`.
    pub fn due(&self, t_s: f64, dt_s: f64) -> bool {
        self.times_s
            .get(self.next)
            .is_some_and(|&t| t_s + 0.5 * dt_s >= t)
    }

    /// Renders and writes the frames due now.
    pub fn take(
        &mut self,
        renderer: &mut Renderer,
        opts: &RenderOptions,
        snap: &Snapshot,
        dt_s: f64,
    ) -> Result<(), Failure> {
        while self.due(snap.t_s, dt_s) {
            let img = renderer
                .render_framed(snap, opts, &self.bounds)
                .map_err(render_failure)?;
            if let Some(d) = &self.png_dir {
                write_png(&img, &d.join(format!("frame-{:04}.png", self.next)))
                    .map_err(render_failure)?;
            }
            if let Some(g) = &mut self.gif {
                g.add(img).map_err(render_failure)?;
            }
            self.next += 1;
            self.written += 1;
        }
        Ok(())
    }

    /// Closes the GIF; returns how many frames were written.
    pub fn finish(self) -> Result<usize, Failure> {
        if let Some(g) = self.gif {
            g.finish().map_err(render_failure)?;
        }
        Ok(self.written)
    }
}
