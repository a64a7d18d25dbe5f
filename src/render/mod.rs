//! The renderer: draws a [`Snapshot`] — plain data, never a Rapier set or an ECS world — with wgpu,
//! offscreen, and hands back an RGBA image; also writes PNGs and animated GIFs of runs.
//!
//! - [`geometry`]: snapshot → lit triangles and wide lines (CPU only, testable without a GPU);
//! - [`camera`]: bounds that frame everything, the top, orbit and wheel views;
//! - [`gpu`]: adapter choice, pipelines, MSAA target and readback;
//! - [`overlay`]: the time, a scale bar and robot names written on offscreen frames;
//! - [`bench`](mod@bench): frame time, for `omnibot bench --render`.
//!
//! The same renderer serves headless runs (software adapters: lavapipe or llvmpipe) and windows.

mod adapter;
pub mod bench;
pub mod camera;
pub mod geometry;
pub mod gpu;
pub mod overlay;
mod readback;

pub use camera::{Bounds, Camera, CameraView};
pub use geometry::SceneGeometry;
/// The math types of `Camera` (glam 0.33).
pub use glam;
pub use gpu::{AdapterChoice, AdapterSummary, request_device};
/// The graphics API, for callers that own a window surface.
pub use wgpu;

use crate::snapshot::Snapshot;
use image::RgbaImage;
use std::path::{Path, PathBuf};

/// Why a frame could not be drawn or written.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    /// No adapter matches the choice.
    #[error("no graphics adapter: wanted {wanted}; found {}", if found.is_empty() { "none (install mesa-vulkan-drivers for lavapipe, or Mesa's EGL for llvmpipe)".to_string() } else { found.join("; ") })]
    NoAdapter {
        /// What the choice asked for, in words.
        wanted: String,
        /// Every adapter there was, described as in logs.
        found: Vec<String>,
    },
    /// A side of the frame is zero or over the adapter's largest texture.
    #[error(
        "image size {width}x{height} is not allowed: each side must be 1 to {max} pixels on this adapter"
    )]
    Size {
        /// The width asked for (px).
        width: u32,
        /// The height asked for (px).
        height: u32,
        /// The largest side the adapter allows (px).
        max: u32,
    },
    /// The frame's pixels would not fit the adapter's largest buffer, through which it is read
    /// back.
    #[error("image size {width}x{height} is too large: {reason}")]
    TooLarge {
        /// The width asked for (px).
        width: u32,
        /// The height asked for (px).
        height: u32,
        /// How far over, and the most the adapter allows.
        reason: String,
    },
    /// The device could not be made or reported an error, or a frame could not be read back or
    /// encoded.
    #[error("graphics device: {0}")]
    Device(String),
    /// A PNG or an animated GIF could not be written.
    #[error("{path}: cannot write: {reason}")]
    Write {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        reason: String,
    },
}

/// How one frame is drawn.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RenderOptions {
    /// Frame width (px).
    pub width: u32,
    /// Frame height (px).
    pub height: u32,
    /// Which camera draws the frame.
    pub camera: CameraView,
}

impl Default for RenderOptions {
    fn default() -> Self {
        Self {
            width: 1280,
            height: 720,
            camera: CameraView::Top,
        }
    }
}

/// A GPU device ready to draw snapshots.
pub struct Renderer {
    pub(crate) gpu: gpu::Gpu,
    /// The window's geometry, rebuilt in place each frame (a fresh 5 MB of vertices a frame cost
    /// page faults and copies).
    window_geometry: SceneGeometry,
}

impl Renderer {
    /// An offscreen renderer on the adapter `choice` picks; fails when none matches or its device
    /// cannot be made.
    pub fn new(choice: &AdapterChoice) -> Result<Self, RenderError> {
        Ok(Self {
            gpu: gpu::Gpu::new(choice)?,
            window_geometry: SceneGeometry::default(),
        })
    }

    /// The adapter in use, for logs.
    pub fn adapter(&self) -> &AdapterSummary {
        self.gpu.adapter()
    }

    /// The largest width or height a frame may have (px).
    pub fn max_dimension(&self) -> u32 {
        self.gpu.max_dimension()
    }

    /// Whether a frame of `width`×`height` can be drawn and read back here (a clear error if not).
    pub fn check_size(&self, width: u32, height: u32) -> Result<(), RenderError> {
        self.gpu.check_size(width, height)
    }

    /// Reads `texture` (with COPY_SRC, RGBA or BGRA) back after the work in `encoder`: a window's
    /// whole picture as an image.
    pub fn read_texture(
        &self,
        encoder: wgpu::CommandEncoder,
        texture: &wgpu::Texture,
    ) -> Result<RgbaImage, RenderError> {
        let (w, h) = (texture.width(), texture.height());
        let rgba = self.gpu.read_texture(encoder, texture, (w, h))?;
        RgbaImage::from_raw(w, h, rgba)
            .ok_or_else(|| RenderError::Device("the capture read back has the wrong size".into()))
    }

    /// The error the device reported since the last call (from work outside the renderer's own
    /// calls, such as configuring a window's surface), as a result.
    pub fn device_error(&self, what: &str) -> Result<(), RenderError> {
        self.gpu.take_error(what)
    }

    /// MSAA samples per pixel.
    pub fn sample_count(&self) -> u32 {
        self.gpu.sample_count()
    }

    /// A renderer on `adapter` for a window whose surface has `format`.
    pub fn for_window(
        adapter: &wgpu::Adapter,
        format: wgpu::TextureFormat,
    ) -> Result<Self, RenderError> {
        let (device, queue) = pollster::block_on(gpu::request_device(adapter))?;
        Self::for_window_with_device(adapter, device, queue, format)
    }

    /// [`Renderer::for_window`] with the device made already ([`request_device`]: a web page
    /// cannot block on it).
    pub fn for_window_with_device(
        adapter: &wgpu::Adapter,
        device: wgpu::Device,
        queue: wgpu::Queue,
        format: wgpu::TextureFormat,
    ) -> Result<Self, RenderError> {
        Ok(Self {
            // A software rasteriser spends most of a window's frame on 4× MSAA; pictures written
            // to files keep it.
            gpu: gpu::Gpu::with_device(
                adapter,
                device,
                queue,
                format,
                adapter.get_info().device_type != wgpu::DeviceType::Cpu,
            )?,
            window_geometry: SceneGeometry::default(),
        })
    }

    /// The device, for callers that own a window surface.
    pub fn device(&self) -> &wgpu::Device {
        self.gpu.device()
    }

    /// The queue work is submitted to, for callers that own a window surface.
    pub fn queue(&self) -> &wgpu::Queue {
        self.gpu.queue()
    }

    /// Draws `snap` through the caller's camera into a window texture of `size`, the scene in its
    /// left `scene_width` pixels; robots small on screen in less detail.
    pub fn draw_into(
        &mut self,
        snap: &Snapshot,
        view_proj: glam::Mat4,
        view: &wgpu::TextureView,
        size: (u32, u32),
        scene_width: u32,
    ) -> Result<(), RenderError> {
        let camera = geometry::View {
            view_proj,
            size_px: [scene_width.clamp(1, size.0.max(1)), size.1],
        };
        self.window_geometry
            .rebuild(snap, &Bounds::of(snap), Some(&camera));
        self.gpu
            .draw_into(&self.window_geometry, view_proj, view, size, scene_width)
    }

    /// Draws `snap` through the caller's camera offscreen and reads it back.
    pub fn render_with(
        &mut self,
        snap: &Snapshot,
        view_proj: glam::Mat4,
        width: u32,
        height: u32,
    ) -> Result<RgbaImage, RenderError> {
        let geometry = SceneGeometry::build(snap, &Bounds::of(snap));
        let rgba = self.gpu.draw(&geometry, view_proj, width, height)?;
        RgbaImage::from_raw(width, height, rgba)
            .ok_or_else(|| RenderError::Device("the frame read back has the wrong size".into()))
    }

    /// Draws `snap` as `opts` says and reads it back.
    pub fn render(
        &mut self,
        snap: &Snapshot,
        opts: &RenderOptions,
    ) -> Result<RgbaImage, RenderError> {
        self.render_framed(snap, opts, &Bounds::of(snap))
    }

    /// Draws `snap` with the camera framing `bounds` (the same for every frame of a series, so
    /// that the picture holds still while the robots move).
    pub fn render_framed(
        &mut self,
        snap: &Snapshot,
        opts: &RenderOptions,
        bounds: &Bounds,
    ) -> Result<RgbaImage, RenderError> {
        let bounds = *bounds;
        let geometry = SceneGeometry::build(snap, &bounds);
        let aspect = opts.width.max(1) as f32 / opts.height.max(1) as f32;
        let camera = Camera::frame(opts.camera, snap, &bounds, aspect);
        let rgba = self
            .gpu
            .draw(&geometry, camera.view_proj, opts.width, opts.height)?;
        let mut img = RgbaImage::from_raw(opts.width, opts.height, rgba)
            .ok_or_else(|| RenderError::Device("the frame read back has the wrong size".into()))?;
        overlay::annotate(&mut img, snap, &camera, opts.camera == CameraView::Top);
        Ok(img)
    }
}

/// Writes `img` as a PNG at `path`, whole or not at all (see [`crate::files`]).
pub fn write_png(img: &RgbaImage, path: &Path) -> Result<(), RenderError> {
    let err = |e: &dyn std::fmt::Display| RenderError::Write {
        path: path.to_path_buf(),
        reason: e.to_string(),
    };
    let bytes = crate::files::png_bytes(img).map_err(|e| err(&e))?;
    crate::files::write_whole(path, &bytes).map_err(|e| err(&e))
}

pub use crate::files::partial_path;

use crate::files::CheckedFile;

/// An animated GIF written frame by frame (through `path.partial`, renamed by `finish`).
///
/// Palette quantisation (NeuQuant) and LZW compression, nearly all of a GIF's cost, run on the
/// worker threads while the caller renders the next frames; frames are written in the order they were added, and at most
/// a few wait at once (memory stays bounded on long runs).
pub struct GifWriter {
    /// Made with the first frame, which fixes the size.
    encoder: Option<gif::Encoder<CheckedFile>>,
    file: Option<CheckedFile>,
    /// Frames being quantised, oldest first.
    pending: std::collections::VecDeque<std::sync::mpsc::Receiver<gif::Frame<'static>>>,
    error: std::sync::Arc<std::sync::Mutex<Option<String>>>,
    path: PathBuf,
    delay_ms: u32,
}

/// NeuQuant's sampling factor, 30 of 1..=30 (its fastest): a rendered frame is flat colour and thin
/// lines, which one pixel in thirty samples well enough.
const GIF_SPEED: i32 = 30;

/// An opaque RGBA frame as a GIF frame with its own 256-colour palette (NeuQuant). Pixels are
/// mapped through a table of 15-bit colours filled as they are met: a rendered frame holds a few
/// thousand distinct colours, so this is far quicker than searching the palette per pixel.
fn quantise(width: u16, height: u16, rgba: &[u8]) -> gif::Frame<'static> {
    let nq = color_quant::NeuQuant::new(GIF_SPEED, 256, rgba);
    const UNSET: u16 = u16::MAX;
    let mut table = vec![UNSET; 1 << 15];
    let indices: Vec<u8> = rgba
        .chunks_exact(4)
        .map(|p| {
            let key = (usize::from(p[0] >> 3) << 10)
                | (usize::from(p[1] >> 3) << 5)
                | usize::from(p[2] >> 3);
            if table[key] == UNSET {
                // The bucket's centre, so that the table does not depend on which pixel came first.
                let centre = [p[0] | 4, p[1] | 4, p[2] | 4, 255];
                table[key] = nq.index_of(&centre) as u16;
            }
            table[key] as u8
        })
        .collect();
    gif::Frame {
        width,
        height,
        buffer: std::borrow::Cow::Owned(indices),
        palette: Some(nq.color_map_rgb()),
        ..Default::default()
    }
}

impl GifWriter {
    /// A GIF at `path` showing each frame for `delay_ms`; it loops forever.
    pub fn create(path: &Path, delay_ms: u32) -> Result<Self, RenderError> {
        let path = &crate::files::write_target(path).map_err(|e| RenderError::Write {
            path: path.to_path_buf(),
            reason: e.to_string(),
        })?;
        let file = std::fs::File::create(partial_path(path)).map_err(|e| RenderError::Write {
            path: path.to_path_buf(),
            reason: e.to_string(),
        })?;
        let file = CheckedFile::new(file);
        let error = file.error();
        Ok(Self {
            encoder: None,
            file: Some(file),
            pending: Default::default(),
            error,
            path: path.to_path_buf(),
            delay_ms,
        })
    }

    fn failed(&self, e: &dyn std::fmt::Display) -> RenderError {
        RenderError::Write {
            path: self.path.clone(),
            reason: e.to_string(),
        }
    }

    /// Queues `img`; writes the frames ahead of it that are ready, waiting when many are queued.
    pub fn add(&mut self, img: RgbaImage) -> Result<(), RenderError> {
        let (w, h) = (img.width(), img.height());
        let (Ok(w16), Ok(h16)) = (u16::try_from(w), u16::try_from(h)) else {
            return Err(self.failed(&format!("{w}x{h} is larger than a GIF holds (65535)")));
        };
        if self.encoder.is_none() {
            let file = self
                .file
                .take()
                .ok_or_else(|| self.failed(&"the GIF was already finished"))?;
            let mut encoder =
                gif::Encoder::new(file, w16, h16, &[]).map_err(|e| self.failed(&e))?;
            encoder
                .set_repeat(gif::Repeat::Infinite)
                .map_err(|e| self.failed(&e))?;
            self.encoder = Some(encoder);
        }
        let delay_cs = u16::try_from(self.delay_ms / 10).unwrap_or(u16::MAX);
        let (tx, rx) = std::sync::mpsc::sync_channel(1);
        rayon::spawn(move || {
            let mut frame = quantise(w16, h16, img.as_raw());
            frame.delay = delay_cs;
            frame.dispose = gif::DisposalMethod::Background;
            // LZW compression here too, off the writing thread.
            frame.make_lzw_pre_encoded();
            let _ = tx.send(frame);
        });
        self.pending.push_back(rx);
        let most = 2 * rayon::current_num_threads().max(1);
        while self.pending.len() > most {
            self.write_oldest()?;
        }
        Ok(())
    }

    fn write_oldest(&mut self) -> Result<(), RenderError> {
        let Some(rx) = self.pending.pop_front() else {
            return Ok(());
        };
        let frame = rx
            .recv()
            .map_err(|_| self.failed(&"a frame's quantisation failed"))?;
        match self.encoder.as_mut() {
            Some(enc) => enc
                .write_lzw_pre_encoded_frame(&frame)
                .map_err(|e| RenderError::Write {
                    path: self.path.clone(),
                    reason: e.to_string(),
                }),
            None => Err(self.failed(&"no encoder")),
        }
    }

    /// Writes the frames still queued and the trailer, and renames the file into place.
    pub fn finish(mut self) -> Result<(), RenderError> {
        while !self.pending.is_empty() {
            self.write_oldest()?;
        }
        // Dropping the encoder writes the trailer and flushes the file.
        drop(self.encoder.take());
        drop(self.file.take());
        let path = self.path.clone();
        let err = |reason: String| RenderError::Write {
            path: path.clone(),
            reason,
        };
        if let Some(e) = self.error.lock().ok().and_then(|mut e| e.take()) {
            return Err(err(e));
        }
        std::fs::rename(partial_path(&path), &path).map_err(|e| err(e.to_string()))
    }
}
