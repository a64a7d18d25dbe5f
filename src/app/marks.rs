//! What the window writes over the 3D view, in egui points: each robot's name beside it, and on
//! the contacts toggle (K) the contact points, their forces and each friction zone's μ.

use crate::snapshot::Snapshot;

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
            Some(NameTag {
                text: r.name.clone(),
                at: project(view_proj, r.name_anchor_m(), scene_w, h, scale)?,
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

pub(super) fn paint_contacts(ctx: &egui::Context, o: &ContactOverlay) {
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

/// Writes the name tags behind the panel, the selected robot's marked; tags that would cover one
/// another are moved up past each other.
pub(super) fn paint_names(ctx: &egui::Context, tags: &[NameTag]) {
    let painter = ctx.layer_painter(egui::LayerId::background());
    let laid: Vec<_> = tags
        .iter()
        .map(|t| {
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
            (galley, fill, rect)
        })
        .collect();
    let mut rects: Vec<(f32, f32, f32, f32)> = laid
        .iter()
        .map(|(_, _, r)| (r.min.x, r.min.y, r.width(), r.height()))
        .collect();
    crate::snapshot::unstack_labels(&mut rects);
    for ((galley, fill, _), (x, y, w, h)) in laid.into_iter().zip(rects) {
        let rect = egui::Rect::from_min_size(egui::pos2(x, y), egui::vec2(w, h));
        painter.rect_filled(rect, 3.0, fill);
        painter.galley(
            rect.min + egui::vec2(4.0, 2.0),
            galley,
            egui::Color32::BLACK,
        );
    }
}
