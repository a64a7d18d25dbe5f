//! The renderer: draws a [`Snapshot`] — plain data, never a Rapier set or an ECS world — with wgpu,
//! offscreen, and hands back an RGBA image; also writes PNGs and animated GIFs of runs.
//!
//! - [`geometry`]: snapshot → lit triangles and wide lines (CPU only, testable without a GPU);
//! - [`camera`]: bounds that frame everything, the top, orbit and wheel views;
//! - [`gpu`]: adapter choice, pipelines, MSAA target and readback;
//! - [`overlay`]: the time, a scale bar and robot names written on offscreen frames;
//! - [`bench`]: frame time, for `omnibot bench --render`.
//!
//! The same renderer serves headless runs (software adapters: lavapipe or llvmpipe) and windows.

pub mod bench;
pub mod camera;
pub mod geometry;
pub mod gpu;
pub mod overlay;

pub use camera::{Bounds, Camera, CameraView};
pub use geometry::SceneGeometry;
/// The math types of `Camera` (glam 0.33).
pub use glam;
pub use gpu::{AdapterChoice, AdapterSummary};
/// The graphics API, for callers that own a window surface.
pub use wgpu;

use crate::snapshot::Snapshot;
use image::RgbaImage;
use std::path::{Path, PathBuf};

/// Why a frame could not be drawn or written.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    #[error("no graphics adapter: wanted {wanted}; found {}", if found.is_empty() { "none (install mesa-vulkan-drivers for lavapipe, or Mesa's EGL for llvmpipe)".to_string() } else { found.join("; ") })]
    NoAdapter { wanted: String, found: Vec<String> },
    #[error(
        "image size {width}x{height} is not allowed: each side must be 1 to {max} pixels on this adapter"
    )]
    Size { width: u32, height: u32, max: u32 },
    #[error("image size {width}x{height} is too large: {reason}")]
    TooLarge {
        width: u32,
        height: u32,
        reason: String,
    },
    #[error("graphics device: {0}")]
    Device(String),
    #[error("{path}: cannot write: {reason}")]
    Write { path: PathBuf, reason: String },
}

/// How one frame is drawn.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RenderOptions {
    pub width: u32,
    pub height: u32,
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
}

impl Renderer {
    pub fn new(choice: &AdapterChoice) -> Result<Self, RenderError> {
        Ok(Self {
            gpu: gpu::Gpu::new(choice)?,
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
        Ok(Self {
            // A software rasteriser spends most of a window's frame on 4× MSAA (measured with
            // lavapipe at 1280x720: 43.7 ms a frame with it); pictures written to files keep it.
            gpu: gpu::Gpu::from_adapter(
                adapter,
                format,
                adapter.get_info().device_type != wgpu::DeviceType::Cpu,
            )?,
        })
    }

    pub fn device(&self) -> &wgpu::Device {
        self.gpu.device()
    }

    pub fn queue(&self) -> &wgpu::Queue {
        self.gpu.queue()
    }

    /// Draws `snap` through the caller's camera into a window texture of `size`, the scene in its
    /// left `scene_width` pixels.
    pub fn draw_into(
        &mut self,
        snap: &Snapshot,
        view_proj: glam::Mat4,
        view: &wgpu::TextureView,
        size: (u32, u32),
        scene_width: u32,
    ) -> Result<(), RenderError> {
        let geometry = SceneGeometry::build(snap, &Bounds::of(snap));
        self.gpu
            .draw_into(&geometry, view_proj, view, size, scene_width)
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

/// A file writer that keeps its first error, because the GIF encoder writes its trailer on drop
/// where errors would otherwise vanish.
struct CheckedFile {
    out: std::io::BufWriter<std::fs::File>,
    error: std::sync::Arc<std::sync::Mutex<Option<String>>>,
}

impl CheckedFile {
    fn keep<T>(&self, r: std::io::Result<T>) -> std::io::Result<T> {
        if let Err(e) = &r
            && let Ok(mut slot) = self.error.lock()
        {
            slot.get_or_insert_with(|| e.to_string());
        }
        r
    }
}

impl std::io::Write for CheckedFile {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let r = self.out.write(buf);
        self.keep(r)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        let r = self.out.flush();
        self.keep(r)
    }
}

impl Drop for CheckedFile {
    fn drop(&mut self) {
        let r = std::io::Write::flush(&mut self.out);
        let _ = self.keep(r);
    }
}

/// An animated GIF written frame by frame (through `path.partial`, renamed by `finish`).
pub struct GifWriter {
    encoder: image::codecs::gif::GifEncoder<CheckedFile>,
    error: std::sync::Arc<std::sync::Mutex<Option<String>>>,
    path: PathBuf,
    delay_ms: u32,
}

impl GifWriter {
    /// A GIF at `path` showing each frame for `delay_ms`; it loops forever.
    pub fn create(path: &Path, delay_ms: u32) -> Result<Self, RenderError> {
        let err = |e: &dyn std::fmt::Display| RenderError::Write {
            path: path.to_path_buf(),
            reason: e.to_string(),
        };
        let file = std::fs::File::create(partial_path(path)).map_err(|e| err(&e))?;
        let error = std::sync::Arc::new(std::sync::Mutex::new(None));
        let out = CheckedFile {
            out: std::io::BufWriter::new(file),
            error: error.clone(),
        };
        // Speed 10 of 1..=30: a fair palette at a few frames a second on one core.
        let mut encoder = image::codecs::gif::GifEncoder::new_with_speed(out, 10);
        encoder
            .set_repeat(image::codecs::gif::Repeat::Infinite)
            .map_err(|e| err(&e))?;
        Ok(Self {
            encoder,
            error,
            path: path.to_path_buf(),
            delay_ms,
        })
    }

    pub fn add(&mut self, img: RgbaImage) -> Result<(), RenderError> {
        let frame = image::Frame::from_parts(
            img,
            0,
            0,
            image::Delay::from_numer_denom_ms(self.delay_ms, 1),
        );
        self.encoder
            .encode_frame(frame)
            .map_err(|e| RenderError::Write {
                path: self.path.clone(),
                reason: e.to_string(),
            })
    }

    /// Writes the trailer and renames the file into place.
    pub fn finish(self) -> Result<(), RenderError> {
        let Self {
            encoder,
            error,
            path,
            ..
        } = self;
        // Dropping the encoder writes the trailer and flushes the file.
        drop(encoder);
        let err = |reason: String| RenderError::Write {
            path: path.clone(),
            reason,
        };
        if let Some(e) = error.lock().ok().and_then(|mut e| e.take()) {
            return Err(err(e));
        }
        std::fs::rename(partial_path(&path), &path).map_err(|e| err(e.to_string()))
    }
}
