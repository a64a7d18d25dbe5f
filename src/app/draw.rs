//! The window's pictures: the surface and the renderer on it, egui and its panel, screenshots;
//! each frame draws the session's snapshot and the panel.

use super::*;

pub(super) struct Gfx {
    pub(super) instance: wgpu::Instance,
    pub(super) window: Arc<Window>,
    pub(super) surface: wgpu::Surface<'static>,
    pub(super) config: wgpu::SurfaceConfiguration,
    pub(super) renderer: Renderer,
    pub(super) offscreen: Option<Renderer>,
    pub(super) egui_ctx: egui::Context,
    pub(super) egui_state: egui_winit::State,
    pub(super) egui_renderer: egui_wgpu::Renderer,
}

impl App {
    pub(super) fn init_gfx(&mut self, el: &ActiveEventLoop) -> Result<(), AppError> {
        let (w, h) = self.session.opts.size;
        let attrs = Window::default_attributes()
            .with_title("omnibot")
            .with_inner_size(winit::dpi::PhysicalSize::new(w, h));
        let window = Arc::new(
            el.create_window(attrs)
                .map_err(|e| AppError::Window(e.to_string()))?,
        );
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
        let renderer = Renderer::for_window(&adapter, config.format)?;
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
        self.session.camera = OrbitCamera::framing(&self.session.sim.snapshot(), aspect, top);
        let egui_ctx = egui::Context::default();
        let egui_state = egui_winit::State::new(
            egui_ctx.clone(),
            egui::ViewportId::ROOT,
            &window,
            Some(window.scale_factor() as f32),
            None,
            Some(renderer.max_dimension() as usize),
        );
        let egui_renderer = egui_wgpu::Renderer::new(
            renderer.device(),
            config.format,
            egui_wgpu::RendererOptions::default(),
        );
        self.gfx = Some(Gfx {
            instance,
            window,
            surface,
            config,
            renderer,
            offscreen: None,
            egui_ctx,
            egui_state,
            egui_renderer,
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
        let snap = self.session.snapshot();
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
                g.renderer
                    .device_error("configuring the window's new surface")?;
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
        let raw = {
            let native_ppp = g.window.scale_factor() as f32;
            let ppp = native_ppp * g.egui_ctx.zoom_factor();
            let input = g.egui_state.egui_input_mut();
            input.time = Some(self.session.wall_start.elapsed().as_secs_f64());
            let size = egui::vec2(w as f32, h as f32) / ppp;
            input.screen_rect = (size.x > 0.0 && size.y > 0.0)
                .then(|| egui::Rect::from_min_size(egui::Pos2::ZERO, size));
            input.viewport_id = egui::ViewportId::ROOT;
            input
                .viewports
                .entry(egui::ViewportId::ROOT)
                .or_default()
                .native_pixels_per_point = Some(native_ppp);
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
        let panel = &mut self.session.panel;
        let mut out = g.egui_ctx.run_ui(raw, |ui| {
            paint_names(ui.ctx(), &names);
            if let Some(m) = &marks {
                paint_contacts(ui.ctx(), m);
            }
            let names: Vec<&str> = SCENES.iter().map(|(n, _)| *n).collect();
            requests = panel.ui(ui, &status, HELP, &names, timeline);
        });
        // egui insists that every texture change is applied (it checks when they are dropped).
        let texture_sets: Vec<_> = out.textures_delta.set.drain().collect();
        let texture_frees: Vec<_> = out.textures_delta.free.drain().collect();
        g.egui_state
            .handle_platform_output(&g.window, out.platform_output);
        let jobs = g.egui_ctx.tessellate(out.shapes, out.pixels_per_point);
        let screen = egui_wgpu::ScreenDescriptor {
            size_in_pixels: [w, h],
            pixels_per_point: out.pixels_per_point,
        };
        for (id, deltas) in &texture_sets {
            for delta in deltas {
                g.egui_renderer
                    .update_texture(g.renderer.device(), g.renderer.queue(), *id, delta);
            }
        }
        let mut encoder = g
            .renderer
            .device()
            .create_command_encoder(&Default::default());
        let extra = g.egui_renderer.update_buffers(
            g.renderer.device(),
            g.renderer.queue(),
            &mut encoder,
            &jobs,
            &screen,
        );
        egui_pass(&mut encoder, &view, &g.egui_renderer, &jobs, &screen);
        g.renderer
            .queue()
            .submit(extra.into_iter().chain([encoder.finish()]));
        // Shift+F12: the whole window, panel included, drawn once more into a texture that can
        // be read back (a window's surface cannot).
        if self.session.window_shots > 0 {
            self.session.window_shots -= 1;
            let device = g.renderer.device();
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
            egui_pass(&mut encoder, &target, &g.egui_renderer, &jobs, &screen);
            let img = g.renderer.read_texture(encoder, &texture)?;
            let path = self.session.shot_path("window")?;
            write_png(&img, &path)?;
            println!("saved {}", path.display());
        }
        for id in &texture_frees {
            g.egui_renderer.free_texture(id);
        }
        g.renderer.queue().present(frame);
        if requests.apply_controller {
            self.session.apply_controller()?;
        }
        if let Some(back) = requests.look_back_s {
            self.session.paused = true;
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
            .frame_ms
            .push(start.elapsed().as_secs_f64() * 1e3);
        self.session.note_pace();
        if self.session.frame_ms.len() % 15 == 1 {
            g.window.set_title(&self.session.title());
        }
        Ok(())
    }
}

/// A robot's name and where to write it (egui points), and whether it is the selected one.
pub(super) struct NameTag {
    text: String,
    at: egui::Pos2,
    selected: bool,
}

/// Where each robot's name goes in the window: beside its chassis, in the scene's part of it.
/// None for crowds (over 40 robots) but the selected robot's.
pub(super) fn name_tags(
    snap: &Snapshot,
    view_proj: crate::render::glam::Mat4,
    scene_w: u32,
    h: u32,
    scale: f64,
    selected: &str,
) -> Vec<NameTag> {
    let crowd = snap.robots.len() > 40;
    snap.robots
        .iter()
        .filter(|r| !crowd || r.name == selected)
        .filter_map(|r| {
            let z = r.chassis_height_m.unwrap_or(r.wheel_radius_m) as f32 + 0.05;
            let p = view_proj
                * crate::render::glam::Vec4::new(
                    r.pose[0] as f32,
                    r.pose[1] as f32 + r.base_radius_m as f32,
                    z,
                    1.0,
                );
            if p.w <= 0.0 {
                return None;
            }
            let (x, y) = (p.x / p.w, p.y / p.w);
            if !(x.abs() <= 1.2 && y.abs() <= 1.2) {
                return None;
            }
            let px = (x + 1.0) * 0.5 * scene_w as f32;
            let py = (1.0 - y) * 0.5 * h as f32;
            Some(NameTag {
                text: r.name.clone(),
                at: egui::pos2(px / scale as f32, py / scale as f32),
                selected: r.name == selected,
            })
        })
        .collect()
}

/// World point `p` in egui points of a `scene_w`×`h`-pixel view at `scale` pixels a point; None
/// behind the camera or well outside the view.
fn project(
    view_proj: crate::render::glam::Mat4,
    p: [f64; 3],
    scene_w: u32,
    h: u32,
    scale: f64,
) -> Option<egui::Pos2> {
    let c = view_proj * crate::render::glam::Vec4::new(p[0] as f32, p[1] as f32, p[2] as f32, 1.0);
    if c.w <= 0.0 {
        return None;
    }
    let (x, y) = (c.x / c.w, c.y / c.w);
    if !(x.abs() <= 1.2 && y.abs() <= 1.2) {
        return None;
    }
    let px = (x + 1.0) * 0.5 * scene_w as f32;
    let py = (1.0 - y) * 0.5 * h as f32;
    Some(egui::pos2(px / scale as f32, py / scale as f32))
}

/// Metres of arrow per newton of friction force (1 cm per N), and the longest arrow (m).
const FORCE_M_PER_N: f64 = 0.01;
const MAX_ARROW_M: f64 = 0.6;

/// What the contacts toggle (K) draws: each contact point as a dot sized by its load and an arrow
/// for the force along the ground, and each friction zone's μ at its centre.
pub(super) struct ContactOverlay {
    /// (point, dot radius in points, arrow tip).
    pub(super) marks: Vec<(egui::Pos2, f32, Option<egui::Pos2>)>,
    pub(super) zone_labels: Vec<(egui::Pos2, String)>,
}

pub(super) fn contact_overlay(
    contacts: &[crate::plant::ContactMark],
    zones: &[crate::plant::Zone],
    view_proj: crate::render::glam::Mat4,
    scene_w: u32,
    h: u32,
    scale: f64,
) -> ContactOverlay {
    let at = |p: [f64; 3]| project(view_proj, p, scene_w, h, scale);
    let marks = contacts
        .iter()
        .filter_map(|c| {
            let p = at(c.point_m)?;
            let f = c.force_n;
            let radius = 2.0 + 4.0 * (f[2].max(0.0) / 100.0).sqrt() as f32;
            let along = (f[0] * f[0] + f[1] * f[1]).sqrt();
            let len = (along * FORCE_M_PER_N).min(MAX_ARROW_M);
            let tip = (along > 1e-3).then(|| {
                let k = len / along;
                at([
                    c.point_m[0] + f[0] * k,
                    c.point_m[1] + f[1] * k,
                    c.point_m[2],
                ])
            });
            Some((p, radius.min(12.0), tip.flatten()))
        })
        .collect();
    let zone_labels = zones
        .iter()
        .filter_map(|z| {
            let c = [
                0.5 * (z.min_m[0] + z.max_m[0]),
                0.5 * (z.min_m[1] + z.max_m[1]),
                0.0,
            ];
            Some((at(c)?, format!("μ = {:.2}", z.mu)))
        })
        .collect();
    ContactOverlay { marks, zone_labels }
}

fn paint_contacts(ctx: &egui::Context, o: &ContactOverlay) {
    let painter = ctx.layer_painter(egui::LayerId::background());
    let ink = egui::Color32::from_rgb(200, 40, 120);
    for (p, r, tip) in &o.marks {
        painter.circle_filled(*p, *r, ink.gamma_multiply(0.8));
        if let Some(t) = tip {
            painter.arrow(*p, *t - *p, egui::Stroke::new(2.0, ink));
        }
    }
    for (p, text) in &o.zone_labels {
        let galley = painter.layout_no_wrap(
            text.clone(),
            egui::FontId::proportional(13.0),
            egui::Color32::from_rgb(30, 30, 30),
        );
        let rect = egui::Rect::from_center_size(*p, galley.size() + egui::vec2(8.0, 4.0));
        painter.rect_filled(
            rect,
            3.0,
            egui::Color32::from_rgba_unmultiplied(250, 250, 246, 210),
        );
        painter.galley(
            rect.min + egui::vec2(4.0, 2.0),
            galley,
            egui::Color32::BLACK,
        );
    }
}

/// Writes the name tags behind the panel, the selected robot's marked.
fn paint_names(ctx: &egui::Context, tags: &[NameTag]) {
    let painter = ctx.layer_painter(egui::LayerId::background());
    for t in tags {
        let (text, fill) = if t.selected {
            (
                format!("» {}", t.text),
                egui::Color32::from_rgb(255, 236, 140),
            )
        } else {
            (
                t.text.clone(),
                egui::Color32::from_rgba_unmultiplied(250, 250, 246, 200),
            )
        };
        let galley = painter.layout_no_wrap(
            text,
            egui::FontId::proportional(13.0),
            egui::Color32::from_rgb(30, 30, 30),
        );
        let rect = egui::Rect::from_center_size(
            t.at - egui::vec2(0.0, galley.size().y),
            galley.size() + egui::vec2(8.0, 4.0),
        );
        painter.rect_filled(rect, 3.0, fill);
        painter.galley(
            rect.min + egui::vec2(4.0, 2.0),
            galley,
            egui::Color32::BLACK,
        );
    }
}

/// The panel drawn over what `view` holds.
fn egui_pass(
    encoder: &mut wgpu::CommandEncoder,
    view: &wgpu::TextureView,
    egui_renderer: &egui_wgpu::Renderer,
    jobs: &[egui::ClippedPrimitive],
    screen: &egui_wgpu::ScreenDescriptor,
) {
    let mut pass = encoder
        .begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("egui"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Load,
                    store: wgpu::StoreOp::Store,
                },
            })],
            depth_stencil_attachment: None,
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        })
        .forget_lifetime();
    egui_renderer.render(&mut pass, jobs, screen);
}
