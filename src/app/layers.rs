//! The window's two egui layers and how they reach the screen. The marks over the 3D view (robot
//! names, contacts) change with every frame and are drawn every frame; they are few shapes. The
//! side panel is thousands of blended, textured triangles (about 15 ms a frame on the software
//! adapter, as much as the 3D view), and it changes only when its figures refresh or the user
//! touches it: it is drawn into a texture of its own when what it shows changes, and that texture
//! is copied onto the frame otherwise.
//!
//! Owns the egui renderers and the panel's texture; knows nothing of the session.

use crate::render::wgpu;

/// One egui context and the renderer of its output.
pub(super) struct Layer {
    pub(super) ctx: egui::Context,
    renderer: egui_wgpu::Renderer,
}

/// One frame of a layer, tessellated and uploaded.
pub(super) struct Painted {
    pub(super) jobs: Vec<egui::ClippedPrimitive>,
    pub(super) screen: egui_wgpu::ScreenDescriptor,
    /// Whether a texture (the font atlas, say) was set or freed this frame.
    textures_changed: bool,
    frees: Vec<egui::TextureId>,
}

impl Layer {
    pub(super) fn new(device: &wgpu::Device, format: wgpu::TextureFormat) -> Self {
        Self {
            ctx: egui::Context::default(),
            renderer: egui_wgpu::Renderer::new(
                device,
                format,
                egui_wgpu::RendererOptions::default(),
            ),
        }
    }

    /// Tessellates `shapes` and uploads the textures and vertices they need (into `encoder`; the
    /// returned buffers go in the same submission, before it).
    pub(super) fn prepare(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        encoder: &mut wgpu::CommandEncoder,
        out: Output,
        size_px: [u32; 2],
    ) -> (Painted, Vec<wgpu::CommandBuffer>) {
        let Output {
            shapes,
            pixels_per_point,
            mut textures_delta,
        } = out;
        // egui insists that every texture change is applied (it checks when they are dropped).
        let sets: Vec<_> = textures_delta.set.drain().collect();
        let frees: Vec<_> = textures_delta.free.drain().collect();
        let jobs = self.ctx.tessellate(shapes, pixels_per_point);
        let screen = egui_wgpu::ScreenDescriptor {
            size_in_pixels: size_px,
            pixels_per_point,
        };
        for (id, deltas) in &sets {
            for delta in deltas {
                self.renderer.update_texture(device, queue, *id, delta);
            }
        }
        let extra = self
            .renderer
            .update_buffers(device, queue, encoder, &jobs, &screen);
        let painted = Painted {
            jobs,
            screen,
            textures_changed: !(sets.is_empty() && frees.is_empty()),
            frees,
        };
        (painted, extra)
    }

    /// Draws `painted` over what `view` holds, or over `clear` when given.
    pub(super) fn pass(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        view: &wgpu::TextureView,
        painted: &Painted,
        clear: Option<wgpu::Color>,
    ) {
        let mut pass = encoder
            .begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("egui"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations {
                        load: clear.map_or(wgpu::LoadOp::Load, wgpu::LoadOp::Clear),
                        store: wgpu::StoreOp::Store,
                    },
                })],
                depth_stencil_attachment: None,
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            })
            .forget_lifetime();
        self.renderer
            .render(&mut pass, &painted.jobs, &painted.screen);
    }

    /// Frees the textures egui let go of this frame (after the frame is submitted).
    pub(super) fn finish(&mut self, painted: Painted) {
        for id in &painted.frees {
            self.renderer.free_texture(id);
        }
    }
}

/// What a layer hands to [`Layer::prepare`]: the parts of egui's output that are drawn.
pub(super) struct Output {
    pub(super) shapes: Vec<egui::epaint::ClippedShape>,
    pub(super) pixels_per_point: f32,
    pub(super) textures_delta: egui::TexturesDelta,
}

impl Output {
    pub(super) fn take(out: &mut egui::FullOutput) -> Self {
        Self {
            shapes: std::mem::take(&mut out.shapes),
            pixels_per_point: out.pixels_per_point,
            textures_delta: std::mem::take(&mut out.textures_delta),
        }
    }
}

/// How the last frame's panel reached the screen (for the state file).
#[derive(Debug, Default, Clone, Copy)]
pub(super) struct PanelCounts {
    /// Frames the panel was drawn into its texture.
    pub(super) drawn: u64,
    /// Frames its texture was copied as it was.
    pub(super) copied: u64,
    /// Frames it was drawn straight onto the frame (something of it lay outside the panel).
    pub(super) direct: u64,
}

/// The panel's texture and what is in it.
pub(super) struct PanelCache {
    texture: Option<(wgpu::Texture, wgpu::TextureView, [u32; 2])>,
    /// The primitives the texture holds; None: nothing valid.
    held: Option<Vec<egui::ClippedPrimitive>>,
    /// Whether the window's frames can be copied into (the surface allows COPY_DST).
    can_copy: bool,
    format: wgpu::TextureFormat,
    pub(super) counts: PanelCounts,
}

impl PanelCache {
    pub(super) fn new(format: wgpu::TextureFormat, can_copy: bool) -> Self {
        Self {
            texture: None,
            held: None,
            can_copy,
            format,
            counts: PanelCounts::default(),
        }
    }

    /// Puts the panel layer `painted` onto the frame `target` (its `view`): copied from the
    /// panel's texture, drawn into it first when it changed. Everything drawn must lie within
    /// `panel_pt` (the opaque panel, egui points), else it is drawn straight onto the frame.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn draw(
        &mut self,
        device: &wgpu::Device,
        encoder: &mut wgpu::CommandEncoder,
        layer: &Layer,
        painted: &Painted,
        panel_pt: Option<egui::Rect>,
        target: &wgpu::Texture,
        view: &wgpu::TextureView,
    ) {
        let size = [target.width(), target.height()];
        let region = panel_pt.and_then(|r| pixel_region(r, painted.screen.pixels_per_point, size));
        let inside = panel_pt.is_some_and(|r| painted.jobs.iter().all(|j| within(j, r)));
        let (Some(region), true, true) = (region, inside, self.can_copy) else {
            layer.pass(encoder, view, painted, None);
            self.held = None;
            self.counts.direct += 1;
            return;
        };
        if self.texture.as_ref().is_none_or(|t| t.2 != size) {
            let texture = device.create_texture(&wgpu::TextureDescriptor {
                label: Some("panel"),
                size: wgpu::Extent3d {
                    width: size[0],
                    height: size[1],
                    depth_or_array_layers: 1,
                },
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format: self.format,
                usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
                view_formats: &[],
            });
            let tv = texture.create_view(&Default::default());
            self.texture = Some((texture, tv, size));
            self.held = None;
        }
        let Some((texture, tv, _)) = &self.texture else {
            return;
        };
        let same = !painted.textures_changed
            && self
                .held
                .as_ref()
                .is_some_and(|held| same_primitives(held, &painted.jobs));
        if same {
            self.counts.copied += 1;
        } else {
            let bg = crate::render::geometry::BACKGROUND.map(f64::from);
            let clear = wgpu::Color {
                r: bg[0],
                g: bg[1],
                b: bg[2],
                a: 1.0,
            };
            layer.pass(encoder, tv, painted, Some(clear));
            self.held = Some(painted.jobs.clone());
            self.counts.drawn += 1;
        }
        let at = wgpu::Origin3d {
            x: region[0],
            y: region[1],
            z: 0,
        };
        encoder.copy_texture_to_texture(
            wgpu::TexelCopyTextureInfo {
                texture,
                mip_level: 0,
                origin: at,
                aspect: wgpu::TextureAspect::All,
            },
            wgpu::TexelCopyTextureInfo {
                texture: target,
                mip_level: 0,
                origin: at,
                aspect: wgpu::TextureAspect::All,
            },
            wgpu::Extent3d {
                width: region[2] - region[0],
                height: region[3] - region[1],
                depth_or_array_layers: 1,
            },
        );
    }
}

/// `r` (points) in whole pixels of a `size` frame, rounded outwards: [x0, y0, x1, y1].
fn pixel_region(r: egui::Rect, ppp: f32, size: [u32; 2]) -> Option<[u32; 4]> {
    let px = |v: f32, max: u32| (v * ppp).clamp(0.0, max as f32);
    let x0 = px(r.min.x, size[0]).floor() as u32;
    let y0 = px(r.min.y, size[1]).floor() as u32;
    let x1 = px(r.max.x, size[0]).ceil() as u32;
    let y1 = px(r.max.y, size[1]).ceil() as u32;
    (x1 > x0 && y1 > y0).then_some([x0, y0, x1, y1])
}

/// Whether what `job` draws lies within `r` (a point of slack for anti-aliased edges).
fn within(job: &egui::ClippedPrimitive, r: egui::Rect) -> bool {
    let egui::epaint::Primitive::Mesh(mesh) = &job.primitive else {
        return false;
    };
    let Some(first) = mesh.vertices.first() else {
        return true;
    };
    let bounds = mesh
        .vertices
        .iter()
        .fold(egui::Rect::from_min_max(first.pos, first.pos), |b, v| {
            b.union(egui::Rect::from_min_max(v.pos, v.pos))
        });
    let drawn = bounds.intersect(job.clip_rect);
    !drawn.is_positive() || r.expand(1.0).contains_rect(drawn)
}

fn same_primitives(a: &[egui::ClippedPrimitive], b: &[egui::ClippedPrimitive]) -> bool {
    use egui::epaint::Primitive;
    a.len() == b.len()
        && a.iter().zip(b).all(|(x, y)| {
            x.clip_rect == y.clip_rect
                && match (&x.primitive, &y.primitive) {
                    (Primitive::Mesh(m), Primitive::Mesh(n)) => m == n,
                    _ => false,
                }
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn job(min: (f32, f32), max: (f32, f32)) -> egui::ClippedPrimitive {
        let mut mesh = egui::Mesh::default();
        mesh.add_colored_rect(
            egui::Rect::from_min_max(min.into(), max.into()),
            egui::Color32::RED,
        );
        egui::ClippedPrimitive {
            clip_rect: egui::Rect::EVERYTHING,
            primitive: egui::epaint::Primitive::Mesh(mesh),
        }
    }

    #[test]
    fn a_window_outside_the_panel_is_not_within_it() {
        let panel = egui::Rect::from_min_max((980.0, 0.0).into(), (1280.0, 720.0).into());
        assert!(within(&job((990.0, 10.0), (1270.0, 700.0)), panel));
        assert!(within(&job((979.5, 0.0), (1280.0, 720.0)), panel));
        assert!(!within(&job((400.0, 100.0), (1000.0, 300.0)), panel));
    }

    #[test]
    fn changed_vertices_are_not_the_same_primitives() {
        let a = vec![job((0.0, 0.0), (10.0, 10.0))];
        assert!(same_primitives(&a, &a.clone()));
        assert!(!same_primitives(&a, &[job((0.0, 0.0), (10.0, 11.0))]));
        assert!(!same_primitives(&a, &[]));
    }

    #[test]
    fn the_copied_region_is_rounded_outwards_and_kept_in_the_frame() {
        let r = egui::Rect::from_min_max((979.6, -3.0).into(), (1290.0, 720.2).into());
        assert_eq!(pixel_region(r, 1.0, [1280, 720]), Some([979, 0, 1280, 720]));
        assert_eq!(
            pixel_region(r, 2.0, [2560, 1440]),
            Some([1959, 0, 2560, 1440])
        );
        let off = egui::Rect::from_min_max((2000.0, 0.0).into(), (2100.0, 10.0).into());
        assert_eq!(pixel_region(off, 1.0, [1280, 720]), None);
    }
}
