//! Text on offscreen frames, drawn on the CPU after readback: the simulated time, a scale bar
//! (top view), each robot's name beside it and each friction zone's μ. Glyphs come from the
//! bundled DejaVu Sans through `ab_glyph`; the same frame always gets the same pixels.

use super::camera::Camera;
use crate::snapshot::Snapshot;
use ab_glyph::{Font, FontRef, PxScale, ScaleFont, point};
use glam::Vec3;
use image::RgbaImage;

/// Frames smaller than this (px) get no text: it would cover them.
const MIN_WIDTH_PX: u32 = 200;
const MIN_HEIGHT_PX: u32 = 120;
/// Names are drawn for at most this many robots; a crowd would be a wall of text.
const MAX_NAMED_ROBOTS: usize = 40;

const INK: [u8; 3] = [30, 30, 30];
const PAPER: [u8; 3] = [250, 250, 246];

fn font() -> Option<FontRef<'static>> {
    FontRef::try_from_slice(include_bytes!("../../assets/fonts/DejaVuSans.ttf")).ok()
}

fn blend(img: &mut RgbaImage, x: i64, y: i64, rgb: [u8; 3], alpha: f32) {
    if x < 0 || y < 0 || x >= i64::from(img.width()) || y >= i64::from(img.height()) {
        return;
    }
    let p = img.get_pixel_mut(x as u32, y as u32);
    let a = alpha.clamp(0.0, 1.0);
    for (channel, ink) in p.0.iter_mut().zip(rgb) {
        *channel = (f32::from(*channel) * (1.0 - a) + f32::from(ink) * a).round() as u8;
    }
}

/// The width of `text` at `px` (pixels).
fn text_width(font: &FontRef, px: f32, text: &str) -> f32 {
    let f = font.as_scaled(PxScale::from(px));
    text.chars().map(|c| f.h_advance(f.glyph_id(c))).sum()
}

/// Draws `text` with its top-left corner at (x, y), on a translucent paper box.
fn label(img: &mut RgbaImage, font: &FontRef, px: f32, x: f32, y: f32, text: &str) {
    let scaled = font.as_scaled(PxScale::from(px));
    let (w, h) = (text_width(font, px, text), scaled.height());
    let pad = (0.25 * px).round();
    for yy in (y - pad) as i64..(y + h + pad) as i64 {
        for xx in (x - pad) as i64..(x + w + pad) as i64 {
            blend(img, xx, yy, PAPER, 0.75);
        }
    }
    let mut caret = x;
    for c in text.chars() {
        let id = scaled.glyph_id(c);
        let glyph =
            id.with_scale_and_position(PxScale::from(px), point(caret, y + scaled.ascent()));
        caret += scaled.h_advance(id);
        if let Some(outline) = font.outline_glyph(glyph) {
            let b = outline.px_bounds();
            outline.draw(|gx, gy, cov| {
                blend(
                    img,
                    b.min.x as i64 + i64::from(gx),
                    b.min.y as i64 + i64::from(gy),
                    INK,
                    cov,
                );
            });
        }
    }
}

/// The pixel of world point `p` through `camera` in a `w`×`h` image, if in front of it.
fn pixel(camera: &Camera, p: Vec3, w: u32, h: u32) -> Option<(f32, f32)> {
    let c = camera.view_proj * p.extend(1.0);
    if c.w <= 0.0 {
        return None;
    }
    let (x, y) = (c.x / c.w, c.y / c.w);
    x.is_finite()
        .then_some(((x + 1.0) * 0.5 * w as f32, (1.0 - y) * 0.5 * h as f32))
}

/// A round length (1, 2 or 5 × 10^k m) near `target_m`.
fn nice_length(target_m: f32) -> f32 {
    let k = target_m.log10().floor();
    let base = 10f32.powf(k);
    [1.0, 2.0, 5.0, 10.0]
        .into_iter()
        .map(|m| m * base)
        .min_by(|a, b| (a - target_m).abs().total_cmp(&(b - target_m).abs()))
        .unwrap_or(base)
}

fn metres(v: f32) -> String {
    if v >= 1000.0 {
        format!("{} km", v / 1000.0)
    } else if v >= 1.0 {
        format!("{v} m")
    } else if v >= 0.01 {
        format!("{} cm", (v * 100.0).round())
    } else {
        format!("{} mm", (v * 1000.0).round())
    }
}

/// Writes the time, the robots' names and (for the top view) a scale bar on `img`.
pub fn annotate(img: &mut RgbaImage, snap: &Snapshot, camera: &Camera, top: bool) {
    let (w, h) = img.dimensions();
    let Some(font) = font() else { return };
    if w < MIN_WIDTH_PX || h < MIN_HEIGHT_PX {
        return;
    }
    let px = (h as f32 / 40.0).clamp(11.0, 48.0);
    let margin = 0.8 * px;
    label(
        img,
        &font,
        px,
        margin,
        margin,
        &format!("t = {:.2} s", snap.t_s),
    );
    // Each friction zone's μ at its centre (the part of it in the frame).
    for z in &snap.zones {
        let c = Vec3::new(
            (0.5 * (z.min_m[0].max(-1e7) + z.max_m[0].min(1e7))) as f32,
            (0.5 * (z.min_m[1].max(-1e7) + z.max_m[1].min(1e7))) as f32,
            0.0,
        );
        if let Some((x, y)) = pixel(camera, c, w, h) {
            let text = format!("μ = {:.2}", z.mu);
            let tw = text_width(&font, px, &text);
            let x = (x - 0.5 * tw).clamp(margin, (w as f32 - tw - margin).max(margin));
            let y = y.clamp(3.0 * margin, (h as f32 - 3.0 * margin).max(margin));
            label(img, &font, px, x, y, &text);
        }
    }
    if snap.robots.len() <= MAX_NAMED_ROBOTS {
        // As the window places them: centred over the base's +y edge, one text-height up, and
        // moved up past each other where they would overlap.
        let text_h = font.as_scaled(PxScale::from(px)).height();
        let pad = (0.25 * px).round();
        let mut placed = Vec::new();
        let mut rects = Vec::new();
        for r in &snap.robots {
            let [x, y, z] = r.name_anchor_m().map(|v| v as f32);
            if let Some(a) = pixel(camera, Vec3::new(x, y, z), w, h) {
                let tw = text_width(&font, px, &r.name);
                rects.push((
                    a.0 - 0.5 * tw - pad,
                    a.1 - 1.5 * text_h - pad,
                    tw + 2.0 * pad,
                    text_h + 2.0 * pad,
                ));
                placed.push(&r.name);
            }
        }
        crate::snapshot::unstack_labels(&mut rects);
        for (name, (x, y, _, _)) in placed.into_iter().zip(rects) {
            label(img, &font, px, x + pad, y + pad, name);
        }
    }
    if top {
        // Metres per pixel from two points a metre apart on the ground.
        let (Some(a), Some(b)) = (
            pixel(camera, Vec3::ZERO, w, h),
            pixel(camera, Vec3::X, w, h),
        ) else {
            return;
        };
        let px_per_m = (b.0 - a.0).abs();
        if !(px_per_m.is_finite() && px_per_m > 0.0) {
            return;
        }
        let length_m = nice_length(0.15 * w as f32 / px_per_m);
        let bar = length_m * px_per_m;
        let (x0, y0) = (margin, h as f32 - margin - 0.4 * px);
        let text = metres(length_m);
        label(img, &font, px, x0 + bar + 0.5 * px, y0 - 0.8 * px, &text);
        let thick = (px / 6.0).max(2.0);
        for yy in (y0 - thick) as i64..=(y0) as i64 {
            for xx in x0 as i64..=(x0 + bar) as i64 {
                blend(img, xx, yy, INK, 1.0);
            }
        }
        for x_end in [x0, x0 + bar] {
            for yy in (y0 - 0.6 * px) as i64..=(y0) as i64 {
                for xx in (x_end - thick / 2.0) as i64..=(x_end + thick / 2.0) as i64 {
                    blend(img, xx, yy, INK, 1.0);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scale_bar_lengths_are_round() {
        assert_eq!(nice_length(0.17), 0.2);
        assert_eq!(nice_length(0.4), 0.5);
        assert_eq!(nice_length(7.0), 5.0);
        assert_eq!(nice_length(0.012), 0.01);
        assert_eq!(metres(0.2), "20 cm");
        assert_eq!(metres(5.0), "5 m");
    }
}
