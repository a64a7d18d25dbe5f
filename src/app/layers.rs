//! The window's two egui layers and how they reach the screen. The marks over the 3D view (robot
//! names, contacts) change with every frame and are drawn every frame; they are few shapes. The
//! side panel is thousands of blended, textured triangles (on a software adapter as costly as
//! the 3D view), and it changes only when its figures refresh or the user
//! touches it: it is drawn into a texture of its own when what it shows changes, and that texture
//! goes onto every frame (copied when all of it lies in the opaque panel; blended when a window,
//! the help say, lies over the 3D view).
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

/// How the panel layer reached the screen, frame by frame (for the state file).
#[derive(Debug, Default, Clone, Copy)]
pub(super) struct PanelCounts {
    /// Frames it was drawn into its texture (it had changed).
    pub(super) drawn: u64,
    /// Frames its texture was copied as it was (all of it within the opaque panel).
    pub(super) copied: u64,
    /// Frames its texture was blended over the 3D view (a window or popup outside the panel).
    pub(super) blended: u64,
}

/// How the layer's texture goes onto the frame.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Put {
    /// Copied: everything lies in the opaque panel, this region of it (px).
    Copy([u32; 4]),
    /// Blended over the frame within this region (px): the texture holds premultiplied colour
    /// over transparency.
    Blend([u32; 4]),
}

/// The panel layer's texture and what is in it.
pub(super) struct PanelCache {
    texture: Option<Held>,
    /// Whether the window's frames can be copied into (the surface allows COPY_DST).
    can_copy: bool,
    format: wgpu::TextureFormat,
    blend: Option<(wgpu::RenderPipeline, wgpu::BindGroupLayout)>,
    pub(super) counts: PanelCounts,
}

struct Held {
    texture: wgpu::Texture,
    view: wgpu::TextureView,
    bind_group: wgpu::BindGroup,
    size: [u32; 2],
    /// The primitives it holds and how it was cleared for them (copy: the background; blend:
    /// transparent); None: nothing valid.
    jobs: Option<(Vec<egui::ClippedPrimitive>, bool)>,
}

/// Draws a texture's texels onto the same pixels of the frame, premultiplied-alpha blended.
const BLEND_SHADER: &str = r"
@group(0) @binding(0) var layer: texture_2d<f32>;

@vertex
fn vs(@builtin(vertex_index) i: u32) -> @builtin(position) vec4<f32> {
    // One triangle over the whole frame; the scissor keeps it to the layer's region.
    let x = f32((i << 1u) & 2u) * 2.0 - 1.0;
    let y = f32(i & 2u) * 2.0 - 1.0;
    return vec4<f32>(x, y, 0.0, 1.0);
}

@fragment
fn fs(@builtin(position) p: vec4<f32>) -> @location(0) vec4<f32> {
    return textureLoad(layer, vec2<i32>(p.xy), 0);
}
";

impl PanelCache {
    pub(super) fn new(format: wgpu::TextureFormat, can_copy: bool) -> Self {
        Self {
            texture: None,
            can_copy,
            format,
            blend: None,
            counts: PanelCounts::default(),
        }
    }

    fn blend_pipeline(
        device: &wgpu::Device,
        format: wgpu::TextureFormat,
    ) -> (wgpu::RenderPipeline, wgpu::BindGroupLayout) {
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("egui layer"),
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::FRAGMENT,
                ty: wgpu::BindingType::Texture {
                    sample_type: wgpu::TextureSampleType::Float { filterable: false },
                    view_dimension: wgpu::TextureViewDimension::D2,
                    multisampled: false,
                },
                count: None,
            }],
        });
        let shader = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("egui layer"),
            source: wgpu::ShaderSource::Wgsl(BLEND_SHADER.into()),
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("egui layer"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("egui layer"),
            layout: Some(&pipeline_layout),
            vertex: wgpu::VertexState {
                module: &shader,
                entry_point: Some("vs"),
                compilation_options: Default::default(),
                buffers: &[],
            },
            fragment: Some(wgpu::FragmentState {
                module: &shader,
                entry_point: Some("fs"),
                compilation_options: Default::default(),
                targets: &[Some(wgpu::ColorTargetState {
                    format,
                    blend: Some(wgpu::BlendState::PREMULTIPLIED_ALPHA_BLENDING),
                    write_mask: wgpu::ColorWrites::ALL,
                })],
            }),
            primitive: Default::default(),
            depth_stencil: None,
            multisample: Default::default(),
            multiview_mask: None,
            cache: None,
        });
        (pipeline, layout)
    }

    /// Puts the panel layer `painted` onto the frame `target` (its `view`) from the layer's
    /// texture, drawing it there first when it changed: copied when all of it lies within
    /// `panel_pt` (the opaque panel, egui points), blended over the frame otherwise.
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
        let ppp = painted.screen.pixels_per_point;
        let inside = panel_pt.is_some_and(|r| painted.jobs.iter().all(|j| within(j, r)));
        let put = match panel_pt.and_then(|r| pixel_region(r, ppp, size)) {
            Some(region) if inside && self.can_copy => Put::Copy(region),
            _ => {
                let drawn = painted
                    .jobs
                    .iter()
                    .filter_map(drawn_rect)
                    .reduce(|a, b| a.union(b));
                match drawn.and_then(|r| pixel_region(r.expand(1.0), ppp, size)) {
                    Some(region) => Put::Blend(region),
                    None => return,
                }
            }
        };
        let copy = matches!(put, Put::Copy(_));
        if self.texture.as_ref().is_none_or(|t| t.size != size) {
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
                usage: wgpu::TextureUsages::RENDER_ATTACHMENT
                    | wgpu::TextureUsages::COPY_SRC
                    | wgpu::TextureUsages::TEXTURE_BINDING,
                view_formats: &[],
            });
            let tv = texture.create_view(&Default::default());
            let format = self.format;
            let (_, bind_layout) = self
                .blend
                .get_or_insert_with(|| Self::blend_pipeline(device, format));
            let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("egui layer"),
                layout: bind_layout,
                entries: &[wgpu::BindGroupEntry {
                    binding: 0,
                    resource: wgpu::BindingResource::TextureView(&tv),
                }],
            });
            self.texture = Some(Held {
                texture,
                view: tv,
                bind_group,
                size,
                jobs: None,
            });
        }
        let Some(held) = &mut self.texture else {
            return;
        };
        let same = !painted.textures_changed
            && held
                .jobs
                .as_ref()
                .is_some_and(|(jobs, c)| *c == copy && same_primitives(jobs, &painted.jobs));
        if !same {
            let clear = if copy {
                let bg = crate::render::geometry::BACKGROUND.map(f64::from);
                wgpu::Color {
                    r: bg[0],
                    g: bg[1],
                    b: bg[2],
                    a: 1.0,
                }
            } else {
                wgpu::Color::TRANSPARENT
            };
            layer.pass(encoder, &held.view, painted, Some(clear));
            held.jobs = Some((painted.jobs.clone(), copy));
            self.counts.drawn += 1;
        }
        match put {
            Put::Copy(region) => {
                let at = wgpu::Origin3d {
                    x: region[0],
                    y: region[1],
                    z: 0,
                };
                let copy_of = |texture| wgpu::TexelCopyTextureInfo {
                    texture,
                    mip_level: 0,
                    origin: at,
                    aspect: wgpu::TextureAspect::All,
                };
                encoder.copy_texture_to_texture(
                    copy_of(&held.texture),
                    copy_of(target),
                    wgpu::Extent3d {
                        width: region[2] - region[0],
                        height: region[3] - region[1],
                        depth_or_array_layers: 1,
                    },
                );
                self.counts.copied += 1;
            }
            Put::Blend(region) => {
                let Some((pipeline, _)) = &self.blend else {
                    return;
                };
                let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                    label: Some("egui layer"),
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
                });
                pass.set_pipeline(pipeline);
                pass.set_bind_group(0, &held.bind_group, &[]);
                pass.set_scissor_rect(
                    region[0],
                    region[1],
                    region[2] - region[0],
                    region[3] - region[1],
                );
                pass.draw(0..3, 0..1);
                self.counts.blended += 1;
            }
        }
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

/// Where `job` draws (points): its mesh's bounds within its clip; None if nowhere. A paint
/// callback counts as the whole clip.
fn drawn_rect(job: &egui::ClippedPrimitive) -> Option<egui::Rect> {
    let bounds = match &job.primitive {
        egui::epaint::Primitive::Mesh(mesh) => {
            let first = mesh.vertices.first()?;
            mesh.vertices
                .iter()
                .fold(egui::Rect::from_min_max(first.pos, first.pos), |b, v| {
                    b.union(egui::Rect::from_min_max(v.pos, v.pos))
                })
        }
        egui::epaint::Primitive::Callback(_) => job.clip_rect,
    };
    let drawn = bounds.intersect(job.clip_rect);
    drawn.is_positive().then_some(drawn)
}

/// Whether what `job` draws lies within `r` (a point of slack for anti-aliased edges).
fn within(job: &egui::ClippedPrimitive, r: egui::Rect) -> bool {
    drawn_rect(job).is_none_or(|d| r.expand(1.0).contains_rect(d))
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
