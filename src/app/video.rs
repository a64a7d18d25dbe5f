//! Window video (V, or the panel's button): the window as drawn, panel and marks included,
//! copied from its surface at up to [`VIDEO_FPS`] and written to an animated GIF beside the
//! screenshots, each frame shown as long as it was on screen.
//!
//! The copy is asynchronous (a few buffers in flight, picked up when mapped), and unpadding,
//! palette quantisation and LZW compression run on an encoder thread of the video's own, at a
//! low priority, so a frame of the window costs a texture copy. When the encoder falls behind,
//! frames are skipped rather than the window slowed (the frame before shows longer). Owns its GPU buffers and thread;
//! draws nothing.

use crate::render::RenderError;
use std::collections::VecDeque;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicU8, AtomicUsize, Ordering};
use std::sync::mpsc::{Receiver, SyncSender, TrySendError};
use web_time::Instant;

/// The most frames a second the video takes (a GIF counts in hundredths: 5 each).
pub(super) const VIDEO_FPS: f64 = 20.0;
/// The share of its frame rate before the video the window keeps while recording: where copies
/// and encoding cost more than the machine can spare (a software adapter on two cores), the
/// video takes fewer frames a second instead.
pub(super) const KEEP_WINDOW_FPS: f64 = 0.85;
/// How often the video's frame rate is reconsidered (s).
const PACE_EVERY_S: f64 = 0.5;
/// The frame rate a video starts at, before it knows what the machine can spare.
const START_FPS: f64 = 10.0;
/// Copies waiting to be mapped before a frame is skipped.
const IN_FLIGHT: usize = 3;
/// Frames waiting for the encoder before a frame is skipped.
const QUEUED: usize = 2;
/// The encoder thread's niceness (Linux: per thread): it gets what the window leaves.
#[cfg(target_os = "linux")]
const ENCODER_NICE: libc::c_int = 19;

/// A copy of the surface on its way back: the buffer, when the frame was on screen, and whether
/// the map finished (0 waiting, 1 mapped, 2 failed).
struct Copy {
    buffer: wgpu::Buffer,
    at: Instant,
    mapped: Arc<AtomicU8>,
    /// Whether the frame's commands have run (the map is asked for only then).
    done: Arc<std::sync::atomic::AtomicBool>,
    map_asked: bool,
}

enum Msg {
    /// Padded rows as copied, and when the frame was on screen.
    Frame { bytes: Vec<u8>, at: Instant },
    /// The recording stopped at this instant (the last frame is shown until then).
    End(Instant),
}

/// A finished video: where, how many frames, how long.
#[derive(Debug, Clone, serde::Serialize)]
pub(super) struct Saved {
    pub(super) path: PathBuf,
    pub(super) frames: u32,
    pub(super) seconds: f64,
    /// The window's frames per second while it recorded, and over the seconds before.
    pub(super) window_fps: f64,
    pub(super) window_fps_before: Option<f64>,
    pub(super) skipped: u32,
    /// Mean time a window frame spent on the video (copies, maps, hand-overs; ms).
    pub(super) cost_ms_per_window_frame: f64,
    /// What ended it: "stopped" (V, the button), "the window changed size", "the session ended".
    pub(super) ended_by: &'static str,
}

/// A video being recorded.
pub(super) struct Video {
    path: PathBuf,
    size: (u32, u32),
    padded_row_bytes: u32,
    started: Instant,
    last_capture: Option<Instant>,
    /// Frames handed to the encoder, and frames skipped because it was behind.
    frames: u32,
    skipped: u32,
    /// Frames the window drew while recording, and the time they spent on the video.
    window_frames: u64,
    cost_s: f64,
    /// The time between copies now (s): 1/VIDEO_FPS, or longer when the window slowed.
    interval_s: f64,
    /// The window's frames since `paced_at`, when the interval was last reconsidered.
    paced_frames: u64,
    paced_at: Instant,
    window_fps_before: Option<f64>,
    free: Vec<wgpu::Buffer>,
    /// This frame's copy, recorded but not yet submitted.
    unmapped: Option<Copy>,
    in_flight: VecDeque<Copy>,
    queued: Arc<AtomicUsize>,
    tx: SyncSender<Msg>,
    encoder: std::thread::JoinHandle<Result<(), RenderError>>,
}

/// A video whose last frames are still being encoded.
pub(super) struct Finishing {
    saved: Saved,
    encoder: std::thread::JoinHandle<Result<(), RenderError>>,
}

impl Finishing {
    /// Whether the file is written.
    pub(super) fn is_done(&self) -> bool {
        self.encoder.is_finished()
    }

    /// Waits for the file.
    pub(super) fn wait(self) -> Result<Saved, RenderError> {
        match self.encoder.join() {
            Ok(r) => r.map(|()| self.saved),
            Err(_) => Err(RenderError::Write {
                path: self.saved.path.clone(),
                reason: "the video's encoder failed".into(),
            }),
        }
    }
}

/// Whether frames of this surface format can be written (8-bit RGBA or BGRA).
pub(super) fn supported(format: wgpu::TextureFormat) -> bool {
    matches!(
        format,
        wgpu::TextureFormat::Bgra8Unorm
            | wgpu::TextureFormat::Bgra8UnormSrgb
            | wgpu::TextureFormat::Rgba8Unorm
            | wgpu::TextureFormat::Rgba8UnormSrgb
    )
}

impl Video {
    /// Starts a video of a window `size` big whose surface has `format`, into `path`.
    pub(super) fn start(
        path: &Path,
        size: (u32, u32),
        format: wgpu::TextureFormat,
        window_fps_before: Option<f64>,
    ) -> Result<Self, RenderError> {
        let (Ok(w16), Ok(h16)) = (u16::try_from(size.0), u16::try_from(size.1)) else {
            return Err(RenderError::Write {
                path: path.to_path_buf(),
                reason: format!("{}x{} is larger than a GIF holds", size.0, size.1),
            });
        };
        let gif = VideoGif {
            path: path.to_path_buf(),
            size: (w16, h16),
            palette: None,
            encoder: None,
            frames: 0,
        };
        let padded_row_bytes = (size.0 * 4).div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT)
            * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
        let (tx, rx) = std::sync::mpsc::sync_channel::<Msg>(QUEUED);
        let queued = Arc::new(AtomicUsize::new(0));
        let bgra = matches!(
            format,
            wgpu::TextureFormat::Bgra8Unorm | wgpu::TextureFormat::Bgra8UnormSrgb
        );
        let started = Instant::now();
        let q = queued.clone();
        let encoder = std::thread::Builder::new()
            .name("omnibot-video".into())
            .spawn(move || {
                // Below the window's threads: when the machine is busy the video takes fewer
                // frames, the window keeps its pace. SAFETY: plain libc calls on this thread's id.
                #[cfg(target_os = "linux")]
                unsafe {
                    let tid = libc::syscall(libc::SYS_gettid) as libc::id_t;
                    libc::setpriority(libc::PRIO_PROCESS, tid, ENCODER_NICE);
                }
                encode(gif, rx, &q, padded_row_bytes, bgra, started)
            })
            .map_err(|e| RenderError::Write {
                path: path.to_path_buf(),
                reason: format!("cannot start the video's encoder: {e}"),
            })?;
        Ok(Self {
            path: path.to_path_buf(),
            size,
            padded_row_bytes,
            started,
            last_capture: None,
            frames: 0,
            skipped: 0,
            window_frames: 0,
            cost_s: 0.0,
            interval_s: 1.0 / START_FPS,
            paced_frames: 0,
            paced_at: started,
            window_fps_before,
            free: Vec::new(),
            unmapped: None,
            in_flight: VecDeque::new(),
            queued,
            tx,
            encoder,
        })
    }

    /// The window size it records.
    pub(super) fn size(&self) -> (u32, u32) {
        self.size
    }

    /// "recording video to PATH — 3.4 s, 68 frames".
    pub(super) fn status(&self) -> String {
        format!(
            "recording video to {} — {:.1} s, {} frames",
            self.path.display(),
            self.started.elapsed().as_secs_f64(),
            self.frames
        )
    }

    /// Called once per window frame with the encoder of its last commands, which draw into
    /// `surface`: hands the copies that came back to the encoder thread, and adds a copy of this
    /// frame to `encoder` if one is due and there is room. Its map is asked for by
    /// [`Video::submitted`], once the commands are submitted. (A copy submitted on its own waits
    /// for the frame on some drivers: lavapipe blocks ~40 ms.)
    pub(super) fn frame(
        &mut self,
        device: &wgpu::Device,
        encoder: &mut wgpu::CommandEncoder,
        surface: &wgpu::Texture,
    ) {
        let t0 = Instant::now();
        self.copy_if_due(device, encoder, surface);
        self.cost_s += t0.elapsed().as_secs_f64();
    }

    fn copy_if_due(
        &mut self,
        device: &wgpu::Device,
        encoder: &mut wgpu::CommandEncoder,
        surface: &wgpu::Texture,
    ) {
        self.window_frames += 1;
        self.collect(device, false);
        let now = Instant::now();
        self.pace(now);
        // A little early rather than a whole window frame late.
        let due = self
            .last_capture
            .is_none_or(|t| now.duration_since(t).as_secs_f64() >= 0.9 * self.interval_s);
        if !due {
            return;
        }
        if self.in_flight.len() >= IN_FLIGHT || self.queued.load(Ordering::Relaxed) >= QUEUED {
            self.skipped += 1;
            return;
        }
        let (w, h) = self.size;
        let buffer = self.free.pop().unwrap_or_else(|| {
            device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("video frame"),
                size: u64::from(self.padded_row_bytes) * u64::from(h),
                usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
                mapped_at_creation: false,
            })
        });
        encoder.copy_texture_to_buffer(
            wgpu::TexelCopyTextureInfo {
                texture: surface,
                mip_level: 0,
                origin: wgpu::Origin3d::ZERO,
                aspect: wgpu::TextureAspect::All,
            },
            wgpu::TexelCopyBufferInfo {
                buffer: &buffer,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(self.padded_row_bytes),
                    rows_per_image: Some(h),
                },
            },
            wgpu::Extent3d {
                width: w,
                height: h,
                depth_or_array_layers: 1,
            },
        );
        self.unmapped = Some(Copy {
            buffer,
            at: now,
            mapped: Arc::new(AtomicU8::new(0)),
            done: Arc::new(std::sync::atomic::AtomicBool::new(false)),
            map_asked: false,
        });
        self.last_capture = Some(now);
    }

    /// Every PACE_EVERY_S: copies less often while the window runs under KEEP_WINDOW_FPS of its
    /// rate before the video, more often (up to VIDEO_FPS) while it keeps well above.
    fn pace(&mut self, now: Instant) {
        self.paced_frames += 1;
        let span = now.duration_since(self.paced_at).as_secs_f64();
        if span < PACE_EVERY_S {
            return;
        }
        let fps = self.paced_frames as f64 / span;
        (self.paced_frames, self.paced_at) = (0, now);
        let Some(before) = self.window_fps_before else {
            return;
        };
        if fps < KEEP_WINDOW_FPS * before {
            self.interval_s = (self.interval_s * 1.3).min(1.0);
        } else if fps >= (KEEP_WINDOW_FPS + 0.05) * before {
            self.interval_s = (self.interval_s / 1.15).max(1.0 / VIDEO_FPS);
        }
    }

    /// The frame's commands were submitted: the copy among them is mapped when it is done.
    pub(super) fn submitted(&mut self, queue: &wgpu::Queue) {
        let Some(c) = self.unmapped.take() else {
            return;
        };
        // The map is asked for once the frame's commands have run: asked at once, it made the
        // window's next presents wait (lavapipe: ~40 ms a frame).
        let done = c.done.clone();
        queue.on_submitted_work_done(move || done.store(true, Ordering::Release));
        self.in_flight.push_back(c);
    }

    /// Asks for the maps of the copies whose frames have run (with `all`, of every copy).
    fn ask_maps(&mut self, all: bool) {
        for c in self.in_flight.iter_mut() {
            if !c.map_asked && (all || c.done.load(Ordering::Acquire)) {
                c.map_asked = true;
                let m = c.mapped.clone();
                c.buffer.slice(..).map_async(wgpu::MapMode::Read, move |r| {
                    m.store(if r.is_ok() { 1 } else { 2 }, Ordering::Release);
                });
            }
        }
    }

    /// Hands mapped copies to the encoder, oldest first; with `wait`, all of them.
    fn collect(&mut self, device: &wgpu::Device, wait: bool) {
        let poll = if wait {
            wgpu::PollType::wait_indefinitely()
        } else {
            wgpu::PollType::Poll
        };
        let _ = device.poll(wgpu::PollType::Poll);
        // Waiting: every copy's map asked for, then waited for.
        self.ask_maps(wait);
        let _ = device.poll(poll);
        while let Some(c) = self.in_flight.front() {
            match c.mapped.load(Ordering::Acquire) {
                0 => break,
                state => {
                    let Some(c) = self.in_flight.pop_front() else {
                        break;
                    };
                    if state == 1 {
                        let bytes = match c.buffer.slice(..).get_mapped_range() {
                            Ok(view) => view.to_vec(),
                            Err(_) => Vec::new(),
                        };
                        c.buffer.unmap();
                        if !bytes.is_empty() {
                            self.queued.fetch_add(1, Ordering::Relaxed);
                            match self.tx.try_send(Msg::Frame { bytes, at: c.at }) {
                                Ok(()) => self.frames += 1,
                                Err(TrySendError::Full(_) | TrySendError::Disconnected(_)) => {
                                    self.queued.fetch_sub(1, Ordering::Relaxed);
                                    self.skipped += 1;
                                }
                            }
                        }
                    }
                    self.free.push(c.buffer);
                }
            }
        }
    }

    /// Stops recording (`ended_by` says why): the copies still out are waited for, and the encoder finishes the file
    /// on its own thread.
    pub(super) fn stop(
        mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        ended_by: &'static str,
    ) -> Finishing {
        self.submitted(queue);
        self.collect(device, true);
        let end = Instant::now();
        let seconds = end.duration_since(self.started).as_secs_f64();
        // A blocking send: the end must reach the encoder.
        let _ = self.tx.send(Msg::End(end));
        Finishing {
            saved: Saved {
                path: self.path.clone(),
                frames: self.frames,
                seconds,
                window_fps: self.window_frames as f64 / seconds.max(1e-9),
                window_fps_before: self.window_fps_before,
                skipped: self.skipped,
                cost_ms_per_window_frame: 1e3 * self.cost_s / self.window_frames.max(1) as f64,
                ended_by,
            },
            encoder: self.encoder,
        }
    }
}

/// One palette for the whole video, learnt (NeuQuant) from its first frame, and a table from
/// 15-bit colours to its entries filled as colours are met: after the first frames, mapping a
/// frame is one lookup a pixel. (A palette a frame, as `run --gif` makes, costs ten times more,
/// which a window's video cannot spare.)
struct Palette {
    quant: color_quant::NeuQuant,
    table: Vec<u16>,
}

const UNSET: u16 = u16::MAX;

impl Palette {
    fn learn(rgba: &[u8]) -> Self {
        Self {
            quant: color_quant::NeuQuant::new(10, 256, rgba),
            table: vec![UNSET; 1 << 15],
        }
    }

    fn index(&mut self, r: u8, g: u8, b: u8) -> u8 {
        let key = (usize::from(r >> 3) << 10) | (usize::from(g >> 3) << 5) | usize::from(b >> 3);
        if self.table[key] == UNSET {
            // The bucket's centre, so that the table does not depend on which pixel came first.
            self.table[key] = self.quant.index_of(&[r | 4, g | 4, b | 4, 255]) as u16;
        }
        self.table[key] as u8
    }
}

/// The video's GIF: written as `path.partial`, renamed when finished.
struct VideoGif {
    path: PathBuf,
    size: (u16, u16),
    palette: Option<Palette>,
    encoder: Option<gif::Encoder<std::io::BufWriter<std::fs::File>>>,
    frames: u32,
}

impl VideoGif {
    fn failed(&self, e: &dyn std::fmt::Display) -> RenderError {
        RenderError::Write {
            path: self.path.clone(),
            reason: e.to_string(),
        }
    }

    /// Writes a frame of tightly packed RGBA (or BGRA) pixels shown for `delay_cs`.
    fn write(&mut self, pixels: &[u8], bgra: bool, delay_cs: u16) -> Result<(), RenderError> {
        let (r, b) = if bgra { (2, 0) } else { (0, 2) };
        if self.palette.is_none() {
            let rgba: Vec<u8> = pixels
                .chunks_exact(4)
                .flat_map(|p| [p[r], p[1], p[b], 255])
                .collect();
            self.palette = Some(Palette::learn(&rgba));
        }
        let Some(palette) = self.palette.as_mut() else {
            return Err(self.failed(&"no palette"));
        };
        let indices: Vec<u8> = pixels
            .chunks_exact(4)
            .map(|p| palette.index(p[r], p[1], p[b]))
            .collect();
        let colours = palette.quant.color_map_rgb();
        if self.encoder.is_none() {
            let file = std::fs::File::create(crate::render::partial_path(&self.path))
                .map_err(|e| self.failed(&e))?;
            let mut enc = gif::Encoder::new(
                std::io::BufWriter::new(file),
                self.size.0,
                self.size.1,
                &colours,
            )
            .map_err(|e| self.failed(&e))?;
            enc.set_repeat(gif::Repeat::Infinite)
                .map_err(|e| self.failed(&e))?;
            self.encoder = Some(enc);
        }
        let frame = gif::Frame {
            width: self.size.0,
            height: self.size.1,
            delay: delay_cs,
            buffer: std::borrow::Cow::Owned(indices),
            ..Default::default()
        };
        let Some(enc) = self.encoder.as_mut() else {
            return Err(self.failed(&"no encoder"));
        };
        enc.write_frame(&frame).map_err(|e| RenderError::Write {
            path: self.path.clone(),
            reason: e.to_string(),
        })?;
        self.frames += 1;
        Ok(())
    }

    /// The trailer, and the file renamed into place; a video without frames is no file.
    fn finish(mut self) -> Result<(), RenderError> {
        let tmp = crate::render::partial_path(&self.path);
        let Some(enc) = self.encoder.take() else {
            return Err(self.failed(&"no frame was recorded"));
        };
        let mut out = enc.into_inner().map_err(|e| self.failed(&e))?;
        std::io::Write::flush(&mut out).map_err(|e| self.failed(&e))?;
        drop(out);
        std::fs::rename(&tmp, &self.path).map_err(|e| self.failed(&e))
    }
}

/// The encoder thread: each frame unpadded and mapped to the palette, and written once the next
/// one says how long it was shown (in hundredths, rounded on the video's own clock so they add
/// up).
fn encode(
    mut gif: VideoGif,
    rx: Receiver<Msg>,
    queued: &AtomicUsize,
    padded_row_bytes: u32,
    bgra: bool,
    started: Instant,
) -> Result<(), RenderError> {
    let (w, h) = (u32::from(gif.size.0), u32::from(gif.size.1));
    let cs_at = |t: Instant| (t.duration_since(started).as_secs_f64() * 100.0).round() as u64;
    let mut held: Option<(Vec<u8>, u64)> = None;
    let add = |gif: &mut VideoGif, held: &mut Option<(Vec<u8>, u64)>, until_cs: u64| {
        if let Some((pixels, from_cs)) = held.take() {
            // At least 2: viewers show shorter delays as 10.
            let delay = until_cs
                .saturating_sub(from_cs)
                .clamp(2, u64::from(u16::MAX)) as u16;
            gif.write(&pixels, bgra, delay)?;
        }
        Ok::<(), RenderError>(())
    };
    for msg in rx {
        match msg {
            Msg::Frame { bytes, at } => {
                queued.fetch_sub(1, Ordering::Relaxed);
                let mut pixels = Vec::with_capacity((w * h * 4) as usize);
                for row in bytes.chunks(padded_row_bytes as usize).take(h as usize) {
                    pixels.extend_from_slice(&row[..(w * 4) as usize]);
                }
                let at_cs = cs_at(at);
                add(&mut gif, &mut held, at_cs)?;
                held = Some((pixels, at_cs));
            }
            Msg::End(at) => {
                add(&mut gif, &mut held, cs_at(at))?;
                break;
            }
        }
    }
    gif.finish()
}
