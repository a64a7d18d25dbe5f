//! The wgpu side: the two pipelines, an offscreen target with MSAA, and frames read back as RGBA
//! images (the adapter is chosen in `adapter`, pixels copied back in `readback`). It draws
//! `SceneGeometry` and knows nothing of snapshots or simulations.

use super::RenderError;
use super::adapter::summary;
pub use super::adapter::{
    AdapterChoice, AdapterSummary, describe, matches, no_adapter, sort_adapters,
};
use super::geometry::{BACKGROUND, LineVertex, MeshVertex, SceneGeometry};
use super::readback::read_back;
use glam::{Mat4, Vec3};
use wgpu::util::DeviceExt;

const COLOR_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;
const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct Globals {
    view_proj: [[f32; 4]; 4],
    viewport: [f32; 4],
    light: [f32; 4],
}

/// The textures and readback buffer for one image size.
struct Target {
    width: u32,
    height: u32,
    resolved: wgpu::Texture,
    msaa_view: Option<wgpu::TextureView>,
    resolved_view: wgpu::TextureView,
    depth_view: wgpu::TextureView,
    readback: wgpu::Buffer,
    padded_row_bytes: u32,
}

/// The first error the device reported outside any call's result (wgpu's default is to panic).
type ErrorSlot = std::sync::Arc<std::sync::Mutex<Option<String>>>;

/// A device with the pipelines to draw scene geometry offscreen.
pub struct Gpu {
    device: wgpu::Device,
    queue: wgpu::Queue,
    adapter: AdapterSummary,
    errors: ErrorSlot,
    max_dimension: u32,
    max_buffer_bytes: u64,
    sample_count: u32,
    color_format: wgpu::TextureFormat,
    globals: wgpu::Buffer,
    bind_group: wgpu::BindGroup,
    mesh_pipeline: wgpu::RenderPipeline,
    line_pipeline: wgpu::RenderPipeline,
    target: Option<Target>,
}

/// The limits asked for: WebGL2's, so that what draws here draws in a browser too, at the
/// adapter's resolution.
fn device_limits(adapter: &wgpu::Adapter) -> wgpu::Limits {
    wgpu::Limits::downlevel_webgl2_defaults().using_resolution(adapter.limits())
}

/// The device and queue the renderer draws with, on `adapter`.
pub async fn request_device(
    adapter: &wgpu::Adapter,
) -> Result<(wgpu::Device, wgpu::Queue), RenderError> {
    adapter
        .request_device(&wgpu::DeviceDescriptor {
            label: Some("omnibot"),
            required_features: wgpu::Features::empty(),
            required_limits: device_limits(adapter),
            experimental_features: wgpu::ExperimentalFeatures::disabled(),
            memory_hints: wgpu::MemoryHints::Performance,
            trace: wgpu::Trace::Off,
        })
        .await
        .map_err(|e| RenderError::Device(format!("{}: {e}", summary(&adapter.get_info()))))
}

impl Gpu {
    /// An offscreen renderer on the adapter `choice` picks.
    pub fn new(choice: &AdapterChoice) -> Result<Self, RenderError> {
        // Vulkan first (real GPUs, and lavapipe); GL (llvmpipe) only when Vulkan offers nothing that
        // fits, since probing EGL on a headless machine prints warnings.
        let mut found: Vec<AdapterSummary> = Vec::new();
        let mut pick = None;
        for backends in [wgpu::Backends::VULKAN, wgpu::Backends::GL] {
            let instance = wgpu::Instance::new(wgpu::InstanceDescriptor {
                backends,
                ..wgpu::InstanceDescriptor::new_without_display_handle()
            });
            let mut adapters = pollster::block_on(instance.enumerate_adapters(backends));
            sort_adapters(&mut adapters);
            found.extend(adapters.iter().map(|a| summary(&a.get_info())));
            pick = adapters.into_iter().find(|a| matches(choice, a));
            if pick.is_some() {
                break;
            }
        }
        let Some(adapter) = pick else {
            return Err(no_adapter(choice, &found));
        };
        Self::from_adapter(&adapter, COLOR_FORMAT, true)
    }

    /// A renderer on `adapter` drawing into targets of `color_format` (a window's surface format).
    /// `msaa`: 4× MSAA where the adapter has it (else one sample).
    pub fn from_adapter(
        adapter: &wgpu::Adapter,
        color_format: wgpu::TextureFormat,
        msaa: bool,
    ) -> Result<Self, RenderError> {
        let (device, queue) = pollster::block_on(request_device(adapter))?;
        Self::with_device(adapter, device, queue, color_format, msaa)
    }

    /// [`Gpu::from_adapter`] with the device already made (a web page's, which comes from a
    /// future the browser runs).
    pub fn with_device(
        adapter: &wgpu::Adapter,
        device: wgpu::Device,
        queue: wgpu::Queue,
        color_format: wgpu::TextureFormat,
        msaa: bool,
    ) -> Result<Self, RenderError> {
        let info = summary(&adapter.get_info());
        let limits = device.limits();
        // Errors become results of the call that caused them (see `take_error`), never a panic.
        let errors: ErrorSlot = Default::default();
        let slot = errors.clone();
        device.on_uncaptured_error(std::sync::Arc::new(move |e: wgpu::Error| {
            if let Ok(mut s) = slot.lock() {
                s.get_or_insert_with(|| match &e {
                    wgpu::Error::OutOfMemory { .. } => "out of memory".to_string(),
                    other => other.to_string(),
                });
            }
        }));
        let msaa_ok = |f: wgpu::TextureFormat| {
            adapter
                .get_texture_format_features(f)
                .flags
                .sample_count_supported(4)
        };
        let sample_count = if msaa && msaa_ok(color_format) && msaa_ok(DEPTH_FORMAT) {
            4
        } else {
            1
        };

        let shader = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("omnibot shader"),
            source: wgpu::ShaderSource::Wgsl(include_str!("shader.wgsl").into()),
        });
        let globals = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("globals"),
            size: std::mem::size_of::<Globals>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("globals"),
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::VERTEX,
                ty: wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Uniform,
                    has_dynamic_offset: false,
                    min_binding_size: None,
                },
                count: None,
            }],
        });
        let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("globals"),
            layout: &layout,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: globals.as_entire_binding(),
            }],
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("omnibot"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let mesh_attrs = wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3, 2 => Float32x4];
        let line_attrs = wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3, 2 => Float32x4, 3 => Float32x3];
        let pipeline = |entry: &str, stride: usize, attrs: &[wgpu::VertexAttribute]| {
            device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some(entry),
                layout: Some(&pipeline_layout),
                vertex: wgpu::VertexState {
                    module: &shader,
                    entry_point: Some(entry),
                    compilation_options: Default::default(),
                    buffers: &[Some(wgpu::VertexBufferLayout {
                        array_stride: stride as u64,
                        step_mode: wgpu::VertexStepMode::Vertex,
                        attributes: attrs,
                    })],
                },
                primitive: wgpu::PrimitiveState {
                    topology: wgpu::PrimitiveTopology::TriangleList,
                    cull_mode: None,
                    ..Default::default()
                },
                depth_stencil: Some(wgpu::DepthStencilState {
                    format: DEPTH_FORMAT,
                    depth_write_enabled: Some(true),
                    depth_compare: Some(wgpu::CompareFunction::LessEqual),
                    stencil: Default::default(),
                    bias: Default::default(),
                }),
                multisample: wgpu::MultisampleState {
                    count: sample_count,
                    mask: !0,
                    alpha_to_coverage_enabled: false,
                },
                fragment: Some(wgpu::FragmentState {
                    module: &shader,
                    entry_point: Some("fs_main"),
                    compilation_options: Default::default(),
                    targets: &[Some(wgpu::ColorTargetState {
                        format: color_format,
                        blend: None,
                        write_mask: wgpu::ColorWrites::ALL,
                    })],
                }),
                multiview_mask: None,
                cache: None,
            })
        };
        let mesh_pipeline = pipeline("vs_mesh", std::mem::size_of::<MeshVertex>(), &mesh_attrs);
        let line_pipeline = pipeline("vs_line", std::mem::size_of::<LineVertex>(), &line_attrs);
        Ok(Self {
            device,
            queue,
            adapter: info,
            errors,
            max_dimension: limits.max_texture_dimension_2d,
            max_buffer_bytes: limits.max_buffer_size,
            sample_count,
            color_format,
            globals,
            bind_group,
            mesh_pipeline,
            line_pipeline,
            target: None,
        })
    }

    /// The adapter in use, for logs.
    pub fn adapter(&self) -> &AdapterSummary {
        &self.adapter
    }

    /// The largest width or height a frame may have (px).
    pub fn max_dimension(&self) -> u32 {
        self.max_dimension
    }

    /// MSAA samples per pixel (4 where the adapter has it, else 1).
    pub fn sample_count(&self) -> u32 {
        self.sample_count
    }

    fn target(&mut self, width: u32, height: u32) -> &Target {
        if self
            .target
            .as_ref()
            .is_none_or(|t| t.width != width || t.height != height)
        {
            let size = wgpu::Extent3d {
                width,
                height,
                depth_or_array_layers: 1,
            };
            let texture = |label, format, samples, usage| {
                self.device.create_texture(&wgpu::TextureDescriptor {
                    label: Some(label),
                    size,
                    mip_level_count: 1,
                    sample_count: samples,
                    dimension: wgpu::TextureDimension::D2,
                    format,
                    usage,
                    view_formats: &[],
                })
            };
            let resolved = texture(
                "frame",
                self.color_format,
                1,
                wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
            );
            let msaa_view = (self.sample_count > 1).then(|| {
                texture(
                    "frame msaa",
                    self.color_format,
                    self.sample_count,
                    wgpu::TextureUsages::RENDER_ATTACHMENT,
                )
                .create_view(&Default::default())
            });
            let depth_view = texture(
                "depth",
                DEPTH_FORMAT,
                self.sample_count,
                wgpu::TextureUsages::RENDER_ATTACHMENT,
            )
            .create_view(&Default::default());
            let padded_row_bytes = (width * 4).div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT)
                * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
            let readback = self.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("readback"),
                size: u64::from(padded_row_bytes) * u64::from(height),
                usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
                mapped_at_creation: false,
            });
            self.target = Some(Target {
                width,
                height,
                resolved_view: resolved.create_view(&Default::default()),
                resolved,
                msaa_view,
                depth_view,
                readback,
                padded_row_bytes,
            });
        }
        self.target.as_ref().expect("target was just made")
    }

    /// The target of `width`×`height`, or the device's reason for not making it (the target is
    /// then dropped, so that the next frame tries afresh).
    fn target_checked(&mut self, width: u32, height: u32) -> Result<(), RenderError> {
        self.target(width, height);
        if let Err(e) = self.take_error(&format!(
            "making a {width}x{height} frame ({}x MSAA); try a smaller --size",
            self.sample_count
        )) {
            self.target = None;
            return Err(e);
        }
        Ok(())
    }

    /// The device, for callers that own a window surface.
    pub fn device(&self) -> &wgpu::Device {
        &self.device
    }

    /// The queue, for callers that own a window surface.
    pub fn queue(&self) -> &wgpu::Queue {
        &self.queue
    }

    /// Whether a frame of `width`×`height` can be drawn and read back on this device.
    pub fn check_size(&self, width: u32, height: u32) -> Result<(), RenderError> {
        if width == 0 || height == 0 || width > self.max_dimension || height > self.max_dimension {
            return Err(RenderError::Size {
                width,
                height,
                max: self.max_dimension,
            });
        }
        // The frame is read back through one buffer, which the device bounds.
        let row = u64::from(width * 4).div_ceil(u64::from(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT))
            * u64::from(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT);
        if row * u64::from(height) > self.max_buffer_bytes {
            return Err(RenderError::TooLarge {
                width,
                height,
                reason: format!(
                    "its {} MiB of pixels exceed this adapter's largest buffer ({} MiB); at most about {} megapixels",
                    (row * u64::from(height)) >> 20,
                    self.max_buffer_bytes >> 20,
                    self.max_buffer_bytes / 4 / 1_000_000
                ),
            });
        }
        Ok(())
    }

    /// The error the device reported since the last call, as a result (`what` says what was
    /// being done).
    pub fn take_error(&self, what: &str) -> Result<(), RenderError> {
        let e = self.errors.lock().ok().and_then(|mut s| s.take());
        match e {
            None => Ok(()),
            Some(e) => Err(RenderError::Device(format!("{what}: {e}"))),
        }
    }

    /// Uploads the globals and the vertices of one frame.
    fn prepare(&self, geometry: &SceneGeometry, view_proj: Mat4, width: u32, height: u32) -> Frame {
        let light = Vec3::new(0.35, -0.5, 1.0).normalize();
        let globals = Globals {
            view_proj: view_proj.to_cols_array_2d(),
            viewport: [width as f32, height as f32, 0.0, 0.0],
            light: [light.x, light.y, light.z, 0.0],
        };
        self.queue
            .write_buffer(&self.globals, 0, bytemuck::bytes_of(&globals));
        // Vertices go in buffers no larger than the device allows, each a whole number of
        // primitives (3 vertices a triangle; 6 a wide line segment).
        let max = self.max_buffer_bytes.min(64 << 20);
        let chunks = |label, data: &[u8], stride: usize, per: usize| -> Vec<(wgpu::Buffer, u32)> {
            let unit = stride * per;
            let per_chunk = ((max as usize / unit).max(1)) * unit;
            data.chunks(per_chunk)
                .map(|c| {
                    let b = self
                        .device
                        .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                            label: Some(label),
                            contents: c,
                            usage: wgpu::BufferUsages::VERTEX,
                        });
                    (b, (c.len() / stride) as u32)
                })
                .collect()
        };
        Frame {
            viewport: None,
            mesh: chunks(
                "mesh",
                bytemuck::cast_slice(&geometry.triangles),
                std::mem::size_of::<MeshVertex>(),
                3,
            ),
            lines: chunks(
                "lines",
                bytemuck::cast_slice(&geometry.lines),
                std::mem::size_of::<LineVertex>(),
                6,
            ),
        }
    }

    /// Records the frame's pass: clear, triangles, then lines, resolved into `resolve` with MSAA.
    fn encode(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        frame: &Frame,
        view: &wgpu::TextureView,
        resolve_target: Option<&wgpu::TextureView>,
        depth_view: &wgpu::TextureView,
    ) {
        let bg = BACKGROUND.map(f64::from);
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("frame"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view,
                depth_slice: None,
                resolve_target,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(wgpu::Color {
                        r: bg[0],
                        g: bg[1],
                        b: bg[2],
                        a: 1.0,
                    }),
                    // The multisampled texture is only resolved, never read again.
                    store: if resolve_target.is_some() {
                        wgpu::StoreOp::Discard
                    } else {
                        wgpu::StoreOp::Store
                    },
                },
            })],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: depth_view,
                depth_ops: Some(wgpu::Operations {
                    load: wgpu::LoadOp::Clear(1.0),
                    store: wgpu::StoreOp::Discard,
                }),
                stencil_ops: None,
            }),
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        if let Some([w, h]) = frame.viewport {
            pass.set_viewport(0.0, 0.0, w, h, 0.0, 1.0);
        }
        pass.set_bind_group(0, &self.bind_group, &[]);
        pass.set_pipeline(&self.mesh_pipeline);
        for (b, count) in &frame.mesh {
            pass.set_vertex_buffer(0, b.slice(..));
            pass.draw(0..*count, 0..1);
        }
        pass.set_pipeline(&self.line_pipeline);
        for (b, count) in &frame.lines {
            pass.set_vertex_buffer(0, b.slice(..));
            pass.draw(0..*count, 0..1);
        }
    }

    /// Draws `geometry` into a window's texture `view` of `width`×`height` (its surface format),
    /// the scene in its left `scene_width` pixels (the rest is cleared, for a side panel).
    pub fn draw_into(
        &mut self,
        geometry: &SceneGeometry,
        view_proj: Mat4,
        view: &wgpu::TextureView,
        (width, height): (u32, u32),
        scene_width: u32,
    ) -> Result<(), RenderError> {
        self.check_size(width, height)?;
        let scene_width = scene_width.clamp(1, width);
        self.take_error("an earlier frame")?;
        let mut frame = self.prepare(geometry, view_proj, scene_width, height);
        frame.viewport = Some([scene_width as f32, height as f32]);
        self.take_error("uploading the frame's geometry")?;
        self.target_checked(width, height)?;
        let t = self.target.as_ref().expect("target exists");
        let mut encoder = self.device.create_command_encoder(&Default::default());
        match &t.msaa_view {
            Some(msaa) => self.encode(&mut encoder, &frame, msaa, Some(view), &t.depth_view),
            None => self.encode(&mut encoder, &frame, view, None, &t.depth_view),
        }
        self.queue.submit([encoder.finish()]);
        self.take_error("drawing the frame")
    }

    /// Draws `geometry` through `view_proj` offscreen and reads the frame back as tightly packed
    /// RGBA rows.
    pub fn draw(
        &mut self,
        geometry: &SceneGeometry,
        view_proj: Mat4,
        width: u32,
        height: u32,
    ) -> Result<Vec<u8>, RenderError> {
        self.check_size(width, height)?;
        if self.color_format != COLOR_FORMAT {
            return Err(RenderError::Device(
                "this renderer draws into windows only".into(),
            ));
        }
        self.take_error("an earlier frame")?;
        let frame = self.prepare(geometry, view_proj, width, height);
        self.take_error("uploading the frame's geometry")?;
        self.target_checked(width, height)?;
        let t = self.target.as_ref().expect("target exists");
        let mut encoder = self.device.create_command_encoder(&Default::default());
        match &t.msaa_view {
            Some(msaa) => self.encode(
                &mut encoder,
                &frame,
                msaa,
                Some(&t.resolved_view),
                &t.depth_view,
            ),
            None => self.encode(&mut encoder, &frame, &t.resolved_view, None, &t.depth_view),
        }
        read_back(
            &self.device,
            &self.queue,
            encoder,
            &t.resolved,
            &t.readback,
            t.padded_row_bytes,
            (width, height),
        )
        .and_then(|rgba| self.take_error("drawing the frame").map(|_| rgba))
    }

    /// Reads `texture` (RGBA or BGRA, 8 bits a channel, with COPY_SRC) of `width`×`height` back
    /// as RGBA rows, after what `encoder` holds: how a window's whole picture, panel included,
    /// becomes a screenshot.
    pub fn read_texture(
        &self,
        encoder: wgpu::CommandEncoder,
        texture: &wgpu::Texture,
        (width, height): (u32, u32),
    ) -> Result<Vec<u8>, RenderError> {
        self.check_size(width, height)?;
        let padded = (width * 4).div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT)
            * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
        let buffer = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("capture"),
            size: u64::from(padded) * u64::from(height),
            usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
            mapped_at_creation: false,
        });
        let mut rgba = read_back(
            &self.device,
            &self.queue,
            encoder,
            texture,
            &buffer,
            padded,
            (width, height),
        )?;
        self.take_error("capturing the window")?;
        if matches!(
            texture.format(),
            wgpu::TextureFormat::Bgra8Unorm | wgpu::TextureFormat::Bgra8UnormSrgb
        ) {
            for px in rgba.chunks_exact_mut(4) {
                px.swap(0, 2);
            }
        }
        Ok(rgba)
    }
}

/// The vertex buffers of one frame with their vertex counts, and the part of the target it covers
/// (px; all if None).
struct Frame {
    viewport: Option<[f32; 2]>,
    mesh: Vec<(wgpu::Buffer, u32)>,
    lines: Vec<(wgpu::Buffer, u32)>,
}
