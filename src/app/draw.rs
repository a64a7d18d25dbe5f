//! The window's pictures: the surface and the renderer on it, egui and its panel, screenshots;
//! each frame draws the session's snapshot and the panel.

use super::layers::{Layer, Output, PanelCache};
use super::marks::{contact_overlay, name_tags, paint_contacts, paint_names};
use super::*;

pub(super) struct Gfx {
    pub(super) instance: wgpu::Instance,
    pub(super) window: Arc<Window>,
    pub(super) surface: wgpu::Surface<'static>,
    pub(super) config: wgpu::SurfaceConfiguration,
    pub(super) renderer: Renderer,
    pub(super) offscreen: Option<Renderer>,
    /// The side panel (with egui's input) and the marks over the 3D view.
    pub(super) panel: Layer,
    pub(super) egui_state: egui_winit::State,
    pub(super) marks: Layer,
    pub(super) panel_cache: PanelCache,
    /// Frames in a row whose lost surface could not be made anew.
    pub(super) surface_failures: u32,
    /// Whether the surface's frames can be copied from (the video needs it).
    pub(super) can_capture: bool,
    /// The window's video, while one is recorded (V).
    pub(super) video: Option<super::video::Video>,
}

/// A window and the GPU that draws it, before the renderer is made on them.
pub(super) struct GpuParts {
    pub(super) window: Arc<Window>,
    pub(super) instance: wgpu::Instance,
    pub(super) surface: wgpu::Surface<'static>,
    pub(super) adapter: wgpu::Adapter,
    pub(super) device: wgpu::Device,
    pub(super) queue: wgpu::Queue,
}

/// Frames a lost surface may fail to come back before the session ends with the error.
const SURFACE_RETRIES: u32 = 30;

impl App {
    /// The native window's attributes: its title and the size asked for.
    #[cfg(not(target_arch = "wasm32"))]
    fn window_attributes(&self) -> winit::window::WindowAttributes {
        let (w, h) = self.session.opts.size;
        Window::default_attributes()
            .with_title("omnibot")
            .with_inner_size(winit::dpi::PhysicalSize::new(w, h))
    }

    /// The window (on the web: on the page's canvas), before its GPU is found.
    pub(super) fn create_window(
        &self,
        el: &ActiveEventLoop,
        attrs: winit::window::WindowAttributes,
    ) -> Result<Arc<Window>, AppError> {
        Ok(Arc::new(
            el.create_window(attrs)
                .map_err(|e| AppError::Window(e.to_string()))?,
        ))
    }

    /// Opens the window and finds the adapter and device that draw it (Vulkan first, then GL).
    #[cfg(not(target_arch = "wasm32"))]
    pub(super) fn init_gfx(&mut self, el: &ActiveEventLoop) -> Result<(), AppError> {
        let window = self.create_window(el, self.window_attributes())?;
        let mut found = Vec::new();
        let mut chosen = None;
        for backends in [wgpu::Backends::VULKAN, wgpu::Backends::GL] {
            let instance = wgpu::Instance::new(wgpu::InstanceDescriptor {
                backends,
                ..wgpu::InstanceDescriptor::new_with_display_handle(Box::new(self.display.clone()))
            });
            let Ok(surface) = instance.create_surface(window.clone()) else {
                continue;
            };
            let mut adapters = pollster::block_on(instance.enumerate_adapters(backends));
            crate::render::gpu::sort_adapters(&mut adapters);
            found.extend(adapters.iter().map(crate::render::gpu::describe));
            if let Some(a) = adapters.into_iter().find(|a| {
                a.is_surface_supported(&surface)
                    && crate::render::gpu::matches(&self.session.opts.adapter, a)
            }) {
                chosen = Some((instance, surface, a));
                break;
            }
        }
        let Some((instance, surface, adapter)) = chosen else {
            return Err(crate::render::gpu::no_adapter(&self.session.opts.adapter, &found).into());
        };
        let (device, queue) = pollster::block_on(crate::render::request_device(&adapter))?;
        self.finish_gfx(GpuParts {
            window,
            instance,
            surface,
            adapter,
            device,
            queue,
        })
    }

    /// Configures the surface and makes the renderer, egui and the panel on the GPU found.
    pub(super) fn finish_gfx(&mut self, parts: GpuParts) -> Result<(), AppError> {
        let GpuParts {
            window,
            instance,
            surface,
            adapter,
            device,
            queue,
        } = parts;
        let size = window.inner_size();
        let mut config = surface
            .get_default_config(&adapter, size.width.max(1), size.height.max(1))
            .ok_or_else(|| AppError::Window("the adapter cannot present to this window".into()))?;
        // Colours are sRGB-encoded already: prefer a plain UNORM format.
        let caps = surface.get_capabilities(&adapter);
        if let Some(f) = caps.formats.iter().find(|f| !f.is_srgb()) {
            config.format = *f;
        }
        config.present_mode = wgpu::PresentMode::AutoVsync;
        // The panel is copied onto frames while it is unchanged.
        let can_copy = caps.usages.contains(wgpu::TextureUsages::COPY_DST);
        if can_copy {
            config.usage |= wgpu::TextureUsages::COPY_DST;
        }
        // The video copies frames from the surface.
        let can_capture = caps.usages.contains(wgpu::TextureUsages::COPY_SRC)
            && super::video::supported(config.format);
        if can_capture {
            config.usage |= wgpu::TextureUsages::COPY_SRC;
        }
        let renderer = Renderer::for_window_with_device(&adapter, device, queue, config.format)?;
        surface.configure(renderer.device(), &config);
        eprintln!(
            "drive: adapter {}, surface {:?}, {}× MSAA",
            crate::render::gpu::describe(&adapter),
            config.format,
            renderer.sample_count()
        );
        // Framed for the part of the window left of the panel, now that its size is known.
        let aspect = self
            .session
            .scene_width(config.width, window.scale_factor()) as f32
            / config.height.max(1) as f32;
        let top = self.session.camera.top;
        self.session.camera = OrbitCamera::framing(&self.session.sim.view(), aspect, top);
        let panel = Layer::new(renderer.device(), config.format);
        let marks = Layer::new(renderer.device(), config.format);
        let egui_state = egui_winit::State::new(
            panel.ctx.clone(),
            egui::ViewportId::ROOT,
            &window,
            Some(window.scale_factor() as f32),
            None,
            Some(renderer.max_dimension() as usize),
        );
        let panel_cache = PanelCache::new(config.format, can_copy);
        self.gfx = Some(Gfx {
            instance,
            window,
            surface,
            config,
            renderer,
            offscreen: None,
            panel,
            egui_state,
            marks,
            panel_cache,
            surface_failures: 0,
            can_capture,
            video: None,
        });
        Ok(())
    }

    pub(super) fn resize(&mut self, w: u32, h: u32) {
        if let Some(g) = &mut self.gfx
            && w > 0
            && h > 0
        {
            g.config.width = w;
            g.config.height = h;
            g.surface.configure(g.renderer.device(), &g.config);
            if let Err(e) = g.renderer.device_error("configuring the window's surface") {
                self.session.error = Some(e.into());
                self.gfx = None;
                return;
            }
            self.session.camera.aspect =
                self.session.scene_width(w, g.window.scale_factor()) as f32 / h as f32;
        }
    }

    pub(super) fn redraw(&mut self) -> Result<(), AppError> {
        let start = Instant::now();
        self.session.step_physics()?;
        self.session.follow();
        let snap = self.session.view();
        let Some(g) = &mut self.gfx else {
            return Ok(());
        };
        let (w, h) = (g.config.width, g.config.height);
        if w == 0 || h == 0 {
            return Ok(());
        }
        self.session.camera.aspect =
            self.session.scene_width(w, g.window.scale_factor()) as f32 / h as f32;
        let view_proj = self.session.camera.view_proj();
        let frame = match g.surface.get_current_texture() {
            wgpu::CurrentSurfaceTexture::Success(t)
            | wgpu::CurrentSurfaceTexture::Suboptimal(t) => t,
            wgpu::CurrentSurfaceTexture::Outdated => {
                g.surface.configure(g.renderer.device(), &g.config);
                // A surface that cannot be configured (its window is gone) ends the session
                // cleanly rather than failing on the next frame.
                g.renderer
                    .device_error("configuring the window's surface")?;
                return Ok(());
            }
            wgpu::CurrentSurfaceTexture::Lost => {
                // The surface is gone (the compositor restarted, say): make a new one.
                g.surface = g
                    .instance
                    .create_surface(g.window.clone())
                    .map_err(|e| AppError::Window(format!("the window's surface was lost: {e}")))?;
                g.surface.configure(g.renderer.device(), &g.config);
                // Lost because the window was destroyed from outside an instant ago, the new
                // surface cannot be configured either, and winit's `Destroyed` follows: wait for
                // it a few frames before calling it an error.
                if let Err(e) = g
                    .renderer
                    .device_error("configuring the window's new surface")
                {
                    g.surface_failures += 1;
                    if g.surface_failures > SURFACE_RETRIES {
                        return Err(e.into());
                    }
                } else {
                    g.surface_failures = 0;
                }
                return Ok(());
            }
            // Minimised, occluded or slow: skip this frame.
            _ => return Ok(()),
        };
        let view = frame.texture.create_view(&Default::default());
        let scene_w = self.session.scene_width(w, g.window.scale_factor());
        g.renderer
            .draw_into(&snap, view_proj, &view, (w, h), scene_w)?;
        // The panel on top of the scene.
        let status = self.session.status();
        let names = name_tags(
            &snap,
            view_proj,
            scene_w,
            h,
            g.window.scale_factor(),
            &self.session.robot,
        );
        // egui's input for this frame, sized from the surface we track rather than by asking the
        // window (`take_egui_input` does, and winit's X11 backend panics on that request when the
        // window was destroyed from outside an instant ago).
        let native_ppp = g.window.scale_factor() as f32;
        let time_s = self.session.clock.wall_start.elapsed().as_secs_f64();
        let screen_input = |input: &mut egui::RawInput, zoom: f32| {
            let ppp = native_ppp * zoom;
            input.time = Some(time_s);
            let size = egui::vec2(w as f32, h as f32) / ppp;
            input.screen_rect = (size.x > 0.0 && size.y > 0.0)
                .then(|| egui::Rect::from_min_size(egui::Pos2::ZERO, size));
            input.viewport_id = egui::ViewportId::ROOT;
            input
                .viewports
                .entry(egui::ViewportId::ROOT)
                .or_default()
                .native_pixels_per_point = Some(native_ppp);
        };
        let raw = {
            let input = g.egui_state.egui_input_mut();
            screen_input(input, g.panel.ctx.zoom_factor());
            input.take()
        };
        let marks = self.session.show_contacts.then(|| {
            contact_overlay(
                &self.session.contacts(),
                &snap.zones,
                view_proj,
                scene_w,
                h,
                g.window.scale_factor(),
            )
        });
        let mut requests = panel::Requests::default();
        let timeline = (
            self.session.timeline.back_s(),
            self.session.timeline.span_s(),
        );
        self.session.panel.recording = self.session.recording_to();
        self.session.panel.playing = self.session.playing();
        self.session.panel.video = self.session.video_status.clone();
        let panel = &mut self.session.panel;
        let mut out = g.panel.ctx.run_ui(raw, |ui| {
            let names: Vec<&str> = SCENES.iter().map(|(n, _)| *n).collect();
            requests = panel.ui(ui, &status, super::help_text(), &names, timeline);
        });
        let panel_out = Output::take(&mut out);
        g.egui_state
            .handle_platform_output(&g.window, out.platform_output);
        // The marks: no input, the same screen.
        let mut marks_raw = egui::RawInput::default();
        screen_input(&mut marks_raw, g.panel.ctx.zoom_factor());
        g.marks.ctx.set_zoom_factor(g.panel.ctx.zoom_factor());
        let mut out = g.marks.ctx.run_ui(marks_raw, |ui| {
            paint_names(ui.ctx(), &names);
            if let Some(m) = &marks {
                paint_contacts(ui.ctx(), m);
            }
        });
        let marks_out = Output::take(&mut out);
        let (device, queue) = (g.renderer.device(), g.renderer.queue());
        let mut encoder = device.create_command_encoder(&Default::default());
        let (marks_painted, mut extra) =
            g.marks
                .prepare(device, queue, &mut encoder, marks_out, [w, h]);
        let (panel_painted, more) = g
            .panel
            .prepare(device, queue, &mut encoder, panel_out, [w, h]);
        extra.extend(more);
        g.marks.pass(&mut encoder, &view, &marks_painted, None);
        g.panel_cache.draw(
            device,
            &mut encoder,
            &g.panel,
            &panel_painted,
            requests.panel_rect,
            &frame.texture,
            &view,
        );
        if let Some(v) = g.video.as_mut() {
            v.frame(device, &mut encoder, &frame.texture);
        }
        queue.submit(extra.into_iter().chain([encoder.finish()]));
        if let Some(v) = g.video.as_mut() {
            v.submitted(queue);
        }
        // Shift+F12: the whole window, panel included, drawn once more into a texture that can
        // be read back (a window's surface cannot).
        if self.session.window_shots > 0 {
            self.session.window_shots -= 1;
            let texture = device.create_texture(&wgpu::TextureDescriptor {
                label: Some("window capture"),
                size: wgpu::Extent3d {
                    width: w,
                    height: h,
                    depth_or_array_layers: 1,
                },
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format: g.config.format,
                usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
                view_formats: &[],
            });
            let target = texture.create_view(&Default::default());
            g.renderer
                .draw_into(&snap, view_proj, &target, (w, h), scene_w)?;
            let mut encoder = g
                .renderer
                .device()
                .create_command_encoder(&Default::default());
            g.marks.pass(&mut encoder, &target, &marks_painted, None);
            g.panel.pass(&mut encoder, &target, &panel_painted, None);
            let img = g.renderer.read_texture(encoder, &texture)?;
            let path = self.session.shot_path("window")?;
            write_png(&img, &path)?;
            println!("saved {}", path.display());
        }
        g.marks.finish(marks_painted);
        g.panel.finish(panel_painted);
        if requests.toggle_video {
            self.session.video_toggles += 1;
        }
        self.video_frame((w, h));
        let Some(g) = &mut self.gfx else {
            return Ok(());
        };
        g.renderer.queue().present(frame);
        if requests.apply_controller {
            self.session.apply_controller()?;
        }
        if requests.branch {
            self.session.branch()?;
        }
        if requests.toggle_recording {
            self.session.toggle_recording()?;
        }
        if let Some(back) = requests.look_back_s {
            self.session.pause();
            self.session.timeline.look_back_s(back);
        }
        if let Some(i) = requests.load_scene {
            self.session.load_shipped(i)?;
        }
        if requests.apply_and_reset {
            self.session.apply_and_reset()?;
        }
        let Some(g) = &mut self.gfx else {
            return Ok(());
        };
        if self.session.shots > 0 {
            self.session.shots -= 1;
            let off = match &mut g.offscreen {
                Some(r) => r,
                None => g.offscreen.insert(Renderer::new(&AdapterChoice::Named(
                    g.renderer.adapter().name.clone(),
                ))?),
            };
            // The scene part of the window, as the user sees it.
            let sw = self.session.scene_width(w, g.window.scale_factor());
            let img = off.render_with(&snap, view_proj, sw, h)?;
            let path = self.session.shot_path("")?;
            write_png(&img, &path)?;
            println!("saved {}", path.display());
        }
        self.session
            .clock
            .frame_ms
            .push(start.elapsed().as_secs_f64() * 1e3);
        self.session.note_pace();
        if self.session.clock.frame_ms.len() % 15 == 1 {
            g.window.set_title(&self.session.title());
        }
        Ok(())
    }

    /// The video's part of a frame (its copy is among the frame's commands): starts or stops it
    /// as asked, stops it when the window changed size, tells of it and of those written.
    fn video_frame(&mut self, size: (u32, u32)) {
        let Some(g) = &mut self.gfx else {
            return;
        };
        let session = &mut self.session;
        let resized = g.video.as_ref().is_some_and(|v| v.size() != size);
        let toggles = std::mem::take(&mut session.video_toggles);
        if resized || toggles % 2 == 1 {
            match g.video.take() {
                Some(v) => {
                    let why = if resized {
                        "the window changed size"
                    } else {
                        "stopped"
                    };
                    session
                        .finishing
                        .push(v.stop(g.renderer.device(), g.renderer.queue(), why));
                }
                None if toggles % 2 == 1 && !g.can_capture => {
                    session.notice = Some((
                        format!(
                            "cannot record video: this window's frames ({:?}) cannot be copied",
                            g.config.format
                        ),
                        Instant::now(),
                    ));
                }
                None if toggles % 2 == 1 => {
                    let started = session.shot_path_as("video", "gif").and_then(|p| {
                        super::video::Video::start(&p, size, g.config.format, session.recent_fps())
                            .map_err(AppError::from)
                    });
                    match started {
                        Ok(v) => g.video = Some(v),
                        Err(e) => {
                            session.notice =
                                Some((format!("cannot record video: {e}"), Instant::now()));
                        }
                    }
                }
                None => {}
            }
        }
        session.video_status = g.video.as_ref().map(|v| v.status());
        session.finish_videos(false);
    }
}
