//! What every chart shares: the palette and font, a chart's frame (caption, axes, ticks, grid),
//! legends, value ranges, and drawing into an image written whole as a PNG.

use super::PlotError;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::path::Path;

/// One colour per robot, as the renderer draws them ([`crate::snapshot::ROBOT_RGB`]).
pub(super) const COLORS: [RGBColor; 10] = {
    let mut out = [RGBColor(0, 0, 0); 10];
    let mut i = 0;
    while i < 10 {
        let [r, g, b] = crate::snapshot::ROBOT_RGB[i];
        out[i] = RGBColor(r, g, b);
        i += 1;
    }
    out
};

pub(super) const FONT: &str = "sans-serif";

#[cfg(not(target_arch = "wasm32"))]
fn register_font() -> Result<(), PlotError> {
    static DONE: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    let ok = *DONE.get_or_init(|| {
        plotters::style::register_font(
            FONT,
            FontStyle::Normal,
            include_bytes!("../../assets/fonts/DejaVuSans.ttf"),
        )
        .is_ok()
    });
    if ok {
        Ok(())
    } else {
        Err(PlotError::Draw("the embedded font does not load".into()))
    }
}

/// plotters loads no font on wasm32 (it draws text through a browser canvas there): PNG plots
/// are refused with the reason; the web page plots in its panel.
#[cfg(target_arch = "wasm32")]
fn register_font() -> Result<(), PlotError> {
    Err(PlotError::Draw(
        "PNG plots need a font, which plotters cannot load on wasm32".into(),
    ))
}

pub(super) fn draw_err(e: impl std::fmt::Display) -> PlotError {
    PlotError::Draw(e.to_string())
}

/// A chart with f64 axes, as every plot here draws.
pub(super) type Chart<'a, DB> = ChartContext<
    'a,
    DB,
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;

/// The frame of one chart: caption, spacing, axis labels and the grid.
pub(super) struct Frame<'a> {
    pub(super) caption: &'a str,
    pub(super) caption_px: u32,
    pub(super) margin: u32,
    pub(super) x_area: u32,
    pub(super) y_area: u32,
    pub(super) x_desc: &'a str,
    pub(super) y_desc: &'a str,
    pub(super) label_px: u32,
    pub(super) grid: bool,
    /// Time ticks as plain numbers ("12.5", not plotters' default rounding).
    pub(super) plain_x_labels: bool,
    /// Ticks at exactly these x and y values (a sweep's grid), instead of round ones.
    pub(super) key_ticks: Option<(&'a [f64], &'a [f64])>,
}

/// A tick label of `v` with `decimals` decimals; a value that rounds to zero is "0".
fn tick(v: f64, decimals: usize) -> String {
    let text = format!("{v:.decimals$}");
    if text
        .trim_start_matches('-')
        .chars()
        .all(|c| c == '0' || c == '.')
    {
        format!("{:.decimals$}", 0.0)
    } else {
        text
    }
}

impl Frame<'_> {
    /// The chart on `area` over `x` × `y`, with its axes drawn.
    pub(super) fn chart<'b, DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, plotters::coord::Shift>,
        x: std::ops::Range<f64>,
        y: std::ops::Range<f64>,
    ) -> Result<Chart<'b, DB>, PlotError> {
        let mut chart = ChartBuilder::on(area)
            .caption(self.caption, (FONT, self.caption_px))
            .margin(self.margin)
            .x_label_area_size(self.x_area)
            .y_label_area_size(self.y_area)
            .build_cartesian_2d(x.clone(), y.clone())
            .map_err(draw_err)?;
        let mut mesh = chart.configure_mesh();
        if !self.grid {
            mesh.disable_mesh();
        }
        fn plain(v: &f64) -> String {
            format!("{v}")
        }
        // Ticks at one decimal more than their spacing needs, and never "-0.0".
        let step = |r: &std::ops::Range<f64>| (r.end - r.start).abs() / 10.0;
        let decimals = |step: f64| (-(step.log10().floor())).clamp(0.0, 6.0) as usize;
        let (dx, dy) = (decimals(step(&x)), decimals(step(&y)));
        let tick_x = move |v: &f64| tick(*v, dx);
        let tick_y = move |v: &f64| tick(*v, dy);
        if self.plain_x_labels {
            mesh.x_label_formatter(&plain);
        } else {
            mesh.x_label_formatter(&tick_x);
        }
        mesh.y_label_formatter(&tick_y);
        if self.key_ticks.is_some() {
            mesh.x_labels(0).y_labels(0);
        }
        mesh.x_desc(self.x_desc)
            .y_desc(self.y_desc)
            .label_style((FONT, self.label_px))
            .draw()
            .map_err(draw_err)?;
        if let Some((xs, ys)) = self.key_ticks {
            // Each value written where its column or row is, beside the axis.
            let style = TextStyle::from((FONT, self.label_px).into_font()).color(&BLACK);
            let decimals = |v: &[f64]| {
                v.windows(2)
                    .map(|w| (w[1] - w[0]).abs())
                    .filter(|d| *d > 0.0)
                    .fold(f64::INFINITY, f64::min)
            };
            let places = |step: f64| {
                if step.is_finite() {
                    (-(step.log10().floor())).clamp(0.0, 6.0) as usize
                } else {
                    2
                }
            };
            let (px, py) = (places(decimals(xs)), places(decimals(ys)));
            for &x in xs {
                let (cx, cy) = chart.backend_coord(&(x, y.start));
                let text = tick(x, px);
                area.draw(&Text::new(
                    text,
                    (cx, cy + 6),
                    style.pos(Pos::new(HPos::Center, VPos::Top)),
                ))
                .map_err(draw_err)?;
            }
            for &v in ys {
                let (cx, cy) = chart.backend_coord(&(x.start, v));
                let text = tick(v, py);
                area.draw(&Text::new(
                    text,
                    (cx - 6, cy),
                    style.pos(Pos::new(HPos::Right, VPos::Center)),
                ))
                .map_err(draw_err)?;
            }
        }
        Ok(chart)
    }
}

/// A panel of the four-panel run plot.
pub(super) const PANEL: Frame<'static> = Frame {
    caption: "",
    caption_px: 20,
    margin: 12,
    x_area: 36,
    y_area: 56,
    x_desc: "",
    y_desc: "",
    label_px: 14,
    grid: true,
    plain_x_labels: false,
    key_ticks: None,
};

/// A chart that fills a page of its own (reports, sweeps).
pub(super) const PAGE: Frame<'static> = Frame {
    caption: "",
    caption_px: 22,
    margin: 16,
    x_area: 48,
    y_area: 64,
    x_desc: "",
    y_desc: "",
    label_px: 15,
    grid: true,
    plain_x_labels: false,
    key_ticks: None,
};

/// The legend of the labelled series, in a white box.
pub(super) fn legend<'a, DB: DrawingBackend + 'a>(
    chart: &mut Chart<'a, DB>,
    position: SeriesLabelPosition,
    font_px: u32,
) -> Result<(), PlotError> {
    chart
        .configure_series_labels()
        .position(position)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font((FONT, font_px))
        .draw()
        .map_err(draw_err)
}

/// (min, max) of `values`, widened when flat and padded by 5 %.
pub(super) fn range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    if hi - lo < 1e-9 {
        let pad = (hi.abs() * 0.05).max(1e-3);
        return (lo - pad, hi + pad);
    }
    let pad = 0.05 * (hi - lo);
    (lo - pad, hi + pad)
}

/// A white `width`×`height` RGB image with `draw` drawn on it (the font registered first).
pub(super) fn bitmap(
    width: u32,
    height: u32,
    draw: impl FnOnce(&DrawingArea<BitMapBackend, plotters::coord::Shift>) -> Result<(), PlotError>,
) -> Result<image::RgbImage, PlotError> {
    register_font()?;
    let mut buf = vec![0u8; (width * height * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (width, height)).into_drawing_area();
        root.fill(&WHITE).map_err(draw_err)?;
        draw(&root)?;
        root.present().map_err(draw_err)?;
    }
    image::RgbImage::from_raw(width, height, buf)
        .ok_or_else(|| PlotError::Draw("plot buffer has the wrong size".into()))
}

/// Writes `img` as a PNG at `path`, whole or not at all (see [`crate::files`]).
pub(super) fn save_png(img: &image::RgbImage, path: &Path) -> Result<(), PlotError> {
    let err = |e: &dyn std::fmt::Display| PlotError::Write {
        path: path.to_path_buf(),
        reason: e.to_string(),
    };
    let bytes = crate::files::png_bytes(img).map_err(|e| err(&e))?;
    crate::files::write_whole(path, &bytes).map_err(|e| err(&e))
}

#[cfg(test)]
mod tests {
    #[test]
    fn ticks_never_read_minus_zero() {
        assert_eq!(super::tick(-0.00001, 1), "0.0");
        assert_eq!(super::tick(-0.2, 1), "-0.2");
        assert_eq!(super::tick(0.25, 2), "0.25");
    }
}
