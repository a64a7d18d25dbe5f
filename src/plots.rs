//! Plots of a run, as the paper draws its results (Figs. 3–6): the xy path against the reference,
//! position and heading error against time, the three wheel voltages with the supply limit, and the
//! estimates m̂, Ĵ, k̂ with the true m and J. Drawn with plotters into a PNG; no GPU needed.
//!
//! Fed with telemetry rows; knows nothing of plants or controllers beyond what a row says.

use crate::sim::Row;
use plotters::prelude::*;
use std::path::{Path, PathBuf};

/// Why the plots could not be made.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    #[error("drawing the plots: {0}")]
    Draw(String),
    #[error("{path}: cannot write: {reason}")]
    Write { path: PathBuf, reason: String },
}

/// What one robot's rows say, kept for plotting.
#[derive(Debug, Default, Clone)]
struct Series {
    name: String,
    voltage_limit_v: f64,
    t: Vec<f64>,
    xy: Vec<(f64, f64)>,
    xy_ref: Vec<(f64, f64)>,
    err_pos_mm: Vec<f64>,
    err_heading_deg: Vec<f64>,
    u_v: [Vec<f64>; 3],
    m_hat: Vec<f64>,
    j_hat: Vec<f64>,
    k_hat: Vec<f64>,
    m_true: Vec<f64>,
    j_true: Vec<f64>,
    /// Which rows are kept: at most MAX_PLOT_ROWS, evenly spaced.
    keep: Option<crate::thin::Keep>,
}

/// The most rows of one robot a plot keeps (a plot is a thousand pixels wide).
const MAX_PLOT_ROWS: usize = 200_000;

impl Series {
    fn halve(&mut self) {
        use crate::thin::halve;
        halve(&mut self.t);
        halve(&mut self.xy);
        halve(&mut self.xy_ref);
        halve(&mut self.err_pos_mm);
        halve(&mut self.err_heading_deg);
        for u in &mut self.u_v {
            halve(u);
        }
        halve(&mut self.m_hat);
        halve(&mut self.j_hat);
        halve(&mut self.k_hat);
        halve(&mut self.m_true);
        halve(&mut self.j_true);
    }
}

/// Collects telemetry rows of every robot and draws them.
#[derive(Debug, Default, Clone)]
pub struct RunPlots {
    robots: Vec<Series>,
}

/// One colour per robot, as the renderer draws them (Tableau 10).
const COLORS: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

const FONT: &str = "sans-serif";

fn register_font() -> Result<(), PlotError> {
    static DONE: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    let ok = *DONE.get_or_init(|| {
        plotters::style::register_font(
            FONT,
            FontStyle::Normal,
            include_bytes!("../assets/fonts/DejaVuSans.ttf"),
        )
        .is_ok()
    });
    if ok {
        Ok(())
    } else {
        Err(PlotError::Draw("the embedded font does not load".into()))
    }
}

fn draw_err(e: impl std::fmt::Display) -> PlotError {
    PlotError::Draw(e.to_string())
}

/// (min, max) of `values`, widened when flat and padded by 5 %.
/// A chart with f64 axes, as every plot here draws.
type Chart<'a, DB> = ChartContext<
    'a,
    DB,
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;

/// The frame of one chart: caption, spacing, axis labels and the grid.
struct Frame<'a> {
    caption: &'a str,
    caption_px: u32,
    margin: u32,
    x_area: u32,
    y_area: u32,
    x_desc: &'a str,
    y_desc: &'a str,
    label_px: u32,
    grid: bool,
    /// Time ticks as plain numbers ("12.5", not plotters' default rounding).
    plain_x_labels: bool,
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
    fn chart<'b, DB: DrawingBackend>(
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
        mesh.x_desc(self.x_desc)
            .y_desc(self.y_desc)
            .label_style((FONT, self.label_px))
            .draw()
            .map_err(draw_err)?;
        Ok(chart)
    }
}

/// A panel of the four-panel run plot.
const PANEL: Frame<'static> = Frame {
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
};

/// A chart that fills a page of its own (reports, sweeps).
const PAGE: Frame<'static> = Frame {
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
};

/// The legend of the labelled series, in a white box.
fn legend<'a, DB: DrawingBackend + 'a>(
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

fn range(values: impl Iterator<Item = f64>) -> (f64, f64) {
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

impl RunPlots {
    /// Plots for robots named `names`, with the supply limit of each (V).
    pub fn new(names: &[String], voltage_limits_v: &[f64]) -> Self {
        Self {
            robots: names
                .iter()
                .zip(voltage_limits_v)
                .map(|(n, &v)| Series {
                    name: n.clone(),
                    voltage_limit_v: v,
                    ..Series::default()
                })
                .collect(),
        }
    }

    /// Keeps what the plots need from one telemetry row.
    pub fn record(&mut self, row: &Row) {
        let Some(s) = self.robots.get_mut(row.robot) else {
            return;
        };
        if !s
            .keep
            .get_or_insert_with(|| crate::thin::Keep::new(MAX_PLOT_ROWS))
            .take()
        {
            return;
        }
        s.t.push(row.t_s);
        s.xy.push((row.state.pose.x, row.state.pose.y));
        s.xy_ref.push((row.reference.z.x, row.reference.z.y));
        s.err_pos_mm.push(row.error.x.hypot(row.error.y) * 1e3);
        s.err_heading_deg.push(row.error.z.to_degrees());
        for (k, u) in s.u_v.iter_mut().enumerate() {
            u.push(row.output.applied_v[k]);
        }
        if let Some(e) = row.estimates {
            s.m_hat.push(e.m_hat_kg);
            s.j_hat.push(e.j_hat_kg_m2);
            s.k_hat.push(e.k_hat_n);
        }
        s.m_true.push(row.mass_kg);
        s.j_true.push(row.inertia_kg_m2);
        if s.keep.as_mut().is_some_and(|k| k.full(s.t.len())) {
            s.halve();
        }
    }

    /// Draws the four panels into an RGB image of `width`×`height`.
    pub fn draw(&self, title: &str, width: u32, height: u32) -> Result<image::RgbImage, PlotError> {
        bitmap(width, height, |root| {
            let root = root.titled(title, (FONT, 26)).map_err(draw_err)?;
            let panels = root.split_evenly((2, 2));
            self.draw_path(&panels[0])?;
            let errors = panels[1].split_evenly((2, 1));
            self.draw_time(
                &errors[0],
                "position error (mm)",
                |s| vec![(s.err_pos_mm.as_slice(), 0)],
                None,
            )?;
            self.draw_time(
                &errors[1],
                "heading error (°)",
                |s| vec![(s.err_heading_deg.as_slice(), 0)],
                None,
            )?;
            self.draw_voltages(&panels[2])?;
            let est = panels[3].split_evenly((3, 1));
            self.draw_time(
                &est[0],
                // The font sets a combining circumflex after the letter, not over it: words.
                "estimated m (kg), true m dashed",
                |s| vec![(s.m_hat.as_slice(), 0)],
                Some(|s: &Series| s.m_true.as_slice()),
            )?;
            self.draw_time(
                &est[1],
                "estimated J (kg·m²), true J dashed",
                |s| vec![(s.j_hat.as_slice(), 0)],
                Some(|s: &Series| s.j_true.as_slice()),
            )?;
            self.draw_time(
                &est[2],
                "estimated k (N)",
                |s| vec![(s.k_hat.as_slice(), 0)],
                None,
            )
        })
    }

    /// Draws and writes a PNG at `path` (through `path.partial`, renamed into place).
    pub fn write_png(&self, title: &str, path: &Path) -> Result<(), PlotError> {
        save_png(&self.draw(title, 1600, 1200)?, path)
    }

    /// The line width of robot `i`'s traces (px): earlier robots wider, so that robots on one
    /// path (adaptive and fixed gains) both show, the later inside the earlier.
    fn trace_width(&self, i: usize) -> u32 {
        let n = self.robots.len().min(4) as u32;
        2 + 2 * n.saturating_sub(1 + i as u32)
    }

    /// The xy path of every robot (solid) against its reference (dashed), equal scales.
    fn draw_path<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, plotters::coord::Shift>,
    ) -> Result<(), PlotError> {
        let pts = || {
            self.robots
                .iter()
                .flat_map(|s| s.xy.iter().chain(&s.xy_ref))
        };
        let (mut x0, mut x1) = range(pts().map(|p| p.0));
        let (mut y0, mut y1) = range(pts().map(|p| p.1));
        // Equal metres per pixel on both axes (the plot area is about 0.85 × 0.8 of the panel).
        let (w, h) = area.dim_in_pixel();
        let aspect = (w as f64 * 0.85) / (h as f64 * 0.8);
        let (cx, cy) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
        let (mut hw, mut hh) = (0.5 * (x1 - x0), 0.5 * (y1 - y0));
        if hw / hh > aspect {
            hh = hw / aspect;
        } else {
            hw = hh * aspect;
        }
        (x0, x1, y0, y1) = (cx - hw, cx + hw, cy - hh, cy + hh);
        let mut chart = Frame {
            caption: "path: actual (solid) and reference (dashed)",
            x_desc: "x (m)",
            y_desc: "y (m)",
            ..PANEL
        }
        .chart(area, x0..x1, y0..y1)?;
        for (i, s) in self.robots.iter().enumerate() {
            let c = COLORS[i % COLORS.len()];
            let width = self.trace_width(i);
            chart
                .draw_series(LineSeries::new(s.xy.iter().copied(), c.stroke_width(width)))
                .map_err(draw_err)?
                .label(s.name.clone())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(width))
                });
            if let Some(&p) = s.xy.first() {
                chart
                    .draw_series(std::iter::once(Circle::new(p, 4, c.filled())))
                    .map_err(draw_err)?;
            }
        }
        // Every reference over every path (a later robot's path once covered an earlier one's
        // reference), so that it shows where the robots track it well.
        for s in &self.robots {
            chart
                .draw_series(DashedLineSeries::new(
                    s.xy_ref.iter().copied(),
                    6,
                    4,
                    ShapeStyle::from(&BLACK).stroke_width(1),
                ))
                .map_err(draw_err)?;
        }
        if self.robots.len() > 1 {
            legend(&mut chart, SeriesLabelPosition::MiddleRight, 13)?;
        }
        Ok(())
    }

    /// Each robot's three voltages against time (shades of its colour) and the supply limit.
    fn draw_voltages<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, plotters::coord::Shift>,
    ) -> Result<(), PlotError> {
        let t1 = self
            .robots
            .iter()
            .filter_map(|s| s.t.last())
            .fold(1e-3_f64, |a, &b| a.max(b));
        let limit = self
            .robots
            .iter()
            .map(|s| s.voltage_limit_v)
            .fold(0.0_f64, f64::max);
        let (lo, hi) = range(
            self.robots
                .iter()
                .flat_map(|s| s.u_v.iter().flatten().copied())
                .chain([-limit, limit]),
        );
        let mut chart = Frame {
            caption: "wheel voltages U₁ U₂ U₃ (V), limit dashed",
            x_desc: "t (s)",
            y_desc: "U (V)",
            ..PANEL
        }
        .chart(area, 0.0..t1, lo..hi)?;
        for l in [-limit, limit] {
            chart
                .draw_series(DashedLineSeries::new(
                    [(0.0, l), (t1, l)],
                    8,
                    5,
                    ShapeStyle::from(&BLACK).stroke_width(1),
                ))
                .map_err(draw_err)?;
        }
        for (i, s) in self.robots.iter().enumerate() {
            let c = COLORS[i % COLORS.len()];
            for (k, u) in s.u_v.iter().enumerate() {
                // One robot: a colour per wheel; several: shades of the robot's colour.
                let ck = if self.robots.len() == 1 {
                    COLORS[k]
                } else {
                    let shade = [1.0, 0.65, 0.35][k];
                    RGBColor(
                        (f64::from(c.0) * shade) as u8,
                        (f64::from(c.1) * shade) as u8,
                        (f64::from(c.2) * shade) as u8,
                    )
                };
                let series = chart
                    .draw_series(LineSeries::new(
                        s.t.iter().copied().zip(u.iter().copied()),
                        ck.stroke_width(1),
                    ))
                    .map_err(draw_err)?;
                // One robot: a legend entry per wheel; several: per robot and wheel, up to
                // four robots (past that the path plot's legend names the colours).
                if self.robots.len() == 1 {
                    series.label(format!("U{}", k + 1)).legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 18, y)], ck.stroke_width(2))
                    });
                } else if self.robots.len() <= 4 {
                    series
                        .label(format!("{} U{}", s.name, k + 1))
                        .legend(move |(x, y)| {
                            PathElement::new(vec![(x, y), (x + 18, y)], ck.stroke_width(2))
                        });
                }
            }
        }
        if self.robots.len() <= 4 {
            legend(&mut chart, SeriesLabelPosition::UpperRight, 12)?;
        }
        Ok(())
    }

    /// One quantity per robot against time, with an optional dashed truth.
    fn draw_time<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, plotters::coord::Shift>,
        caption: &str,
        values: impl Fn(&Series) -> Vec<(&[f64], usize)>,
        truth: Option<fn(&Series) -> &[f64]>,
    ) -> Result<(), PlotError> {
        let t1 = self
            .robots
            .iter()
            .filter_map(|s| s.t.last())
            .fold(1e-3_f64, |a, &b| a.max(b));
        let mut all: Vec<f64> = Vec::new();
        for s in &self.robots {
            for (v, _) in values(s) {
                all.extend_from_slice(v);
            }
            if let Some(f) = truth
                && !values(s).iter().all(|(v, _)| v.is_empty())
            {
                all.extend_from_slice(f(s));
            }
        }
        let (lo, hi) = range(all.iter().copied());
        let mut chart = Frame {
            caption,
            caption_px: 18,
            margin: 8,
            x_area: 40,
            x_desc: "t (s)",
            label_px: 13,
            plain_x_labels: true,
            ..PANEL
        }
        .chart(area, 0.0..t1, lo..hi)?;
        let mut any = false;
        for (i, s) in self.robots.iter().enumerate() {
            let c = COLORS[i % COLORS.len()];
            for (v, _) in values(s) {
                if v.is_empty() {
                    continue;
                }
                any = true;
                // Estimates exist only for adaptive robots, one per row like t.
                chart
                    .draw_series(LineSeries::new(
                        s.t.iter().copied().zip(v.iter().copied()),
                        c.stroke_width(self.trace_width(i)),
                    ))
                    .map_err(draw_err)?;
                if let Some(f) = truth {
                    chart
                        .draw_series(DashedLineSeries::new(
                            s.t.iter().copied().zip(f(s).iter().copied()),
                            8,
                            5,
                            ShapeStyle::from(&c).stroke_width(1),
                        ))
                        .map_err(draw_err)?;
                }
            }
        }
        if !any {
            area.draw(&Text::new(
                "no adaptive estimates in this run",
                (80, 60),
                (FONT, 16).into_font().color(&BLACK.mix(0.6)),
            ))
            .map_err(draw_err)?;
        }
        Ok(())
    }
}

/// One line of a [`line_chart`].
#[derive(Debug, Clone)]
pub struct ChartLine {
    pub label: String,
    pub points: Vec<(f64, f64)>,
    /// Index into the robot palette.
    pub color: usize,
    pub dashed: bool,
}

/// A single chart of labelled lines, written as a PNG at `path` (through `path.partial`).
pub fn line_chart(
    path: &Path,
    title: &str,
    x_desc: &str,
    y_desc: &str,
    lines: &[ChartLine],
) -> Result<(), PlotError> {
    let img = bitmap(1200, 700, |root| {
        let (x0, x1) = range(lines.iter().flat_map(|l| l.points.iter().map(|p| p.0)));
        let (y0, y1) = range(lines.iter().flat_map(|l| l.points.iter().map(|p| p.1)));
        let mut chart = Frame {
            caption: title,
            caption_px: 24,
            x_area: 44,
            y_area: 64,
            x_desc,
            y_desc,
            ..PAGE
        }
        .chart(root, x0..x1, y0..y1)?;
        for l in lines {
            let c = COLORS[l.color % COLORS.len()];
            let legend = move |(x, y): (i32, i32)| {
                PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(2))
            };
            if l.dashed {
                chart
                    .draw_series(DashedLineSeries::new(
                        l.points.iter().copied(),
                        8,
                        5,
                        ShapeStyle::from(&c).stroke_width(2),
                    ))
                    .map_err(draw_err)?
                    .label(l.label.clone())
                    .legend(legend);
            } else {
                chart
                    .draw_series(LineSeries::new(l.points.iter().copied(), c.stroke_width(2)))
                    .map_err(draw_err)?
                    .label(l.label.clone())
                    .legend(legend);
            }
        }
        legend(&mut chart, SeriesLabelPosition::LowerRight, 15)
    })?;
    save_png(&img, path)
}

/// A white `width`×`height` RGB image with `draw` drawn on it (the font registered first).
fn bitmap(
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
fn save_png(img: &image::RgbImage, path: &Path) -> Result<(), PlotError> {
    let err = |e: &dyn std::fmt::Display| PlotError::Write {
        path: path.to_path_buf(),
        reason: e.to_string(),
    };
    let bytes = crate::files::png_bytes(img).map_err(|e| err(&e))?;
    crate::files::write_whole(path, &bytes).map_err(|e| err(&e))
}

/// One run of a sweep as the chart sees it: its parameter values and the metric (None: failed).
#[derive(Debug, Clone, PartialEq)]
pub struct SweepPoint {
    pub values: Vec<f64>,
    pub metric: Option<f64>,
}

/// The picture of a sweep: a heat map of `metric` over two parameters (grid cells, or coloured
/// dots for Monte Carlo draws), or for one parameter its mean against the value with the min–max
/// spread of the runs at each value. Failed runs are grey cells or red crosses.
pub fn sweep_chart(
    path: &Path,
    param_names: &[String],
    metric: &str,
    points: &[SweepPoint],
) -> Result<(), PlotError> {
    use plotters::style::colors::colormaps::ViridisRGB;
    let (width, height) = (1200u32, 900u32);
    let img = bitmap(width, height, |root| {
        let failed = points.iter().filter(|p| p.metric.is_none()).count();
        let title = format!(
            "{metric} over {} run(s){}",
            points.len(),
            if failed > 0 {
                format!(", {failed} failed")
            } else {
                String::new()
            }
        );
        if param_names.len() >= 2 {
            let (chart_area, bar_area) = root.split_horizontally(width - 170);
            let xs: Vec<f64> = points.iter().map(|p| p.values[0]).collect();
            let ys: Vec<f64> = points.iter().map(|p| p.values[1]).collect();
            let distinct = |v: &[f64]| {
                let mut d: Vec<f64> = v.to_vec();
                d.sort_by(f64::total_cmp);
                d.dedup();
                d
            };
            let (dx, dy) = (distinct(&xs), distinct(&ys));
            // A grid when the points repeat values; else (Monte Carlo) dots.
            let grid = dx.len() * dy.len() <= points.len() && dx.len() > 1 && dy.len() > 1;
            let step = |d: &[f64]| if d.len() > 1 { d[1] - d[0] } else { 1.0 };
            let (sx, sy) = (step(&dx), step(&dy));
            let (x0, x1) = if grid {
                (dx[0] - sx / 2.0, dx[dx.len() - 1] + sx / 2.0)
            } else {
                range(xs.iter().copied())
            };
            let (y0, y1) = if grid {
                (dy[0] - sy / 2.0, dy[dy.len() - 1] + sy / 2.0)
            } else {
                range(ys.iter().copied())
            };
            // Mean per cell over repeated runs.
            let mut cells: std::collections::BTreeMap<(u64, u64), (f64, usize, usize)> =
                std::collections::BTreeMap::new();
            for p in points {
                let key = (p.values[0].to_bits(), p.values[1].to_bits());
                let e = cells.entry(key).or_insert((0.0, 0, 0));
                match p.metric {
                    Some(m) => {
                        e.0 += m;
                        e.1 += 1;
                    }
                    None => e.2 += 1,
                }
            }
            let means: Vec<f64> = cells
                .values()
                .filter(|c| c.1 > 0)
                .map(|c| c.0 / c.1 as f64)
                .collect();
            let (lo, hi) = range(means.iter().copied());
            let mut chart = Frame {
                caption: &title,
                y_area: 70,
                x_desc: param_names[0].as_str(),
                y_desc: param_names[1].as_str(),
                grid: false,
                ..PAGE
            }
            .chart(&chart_area, x0..x1, y0..y1)?;
            for (&(bx, by), &(sum, ok, _bad)) in &cells {
                let (x, y) = (f64::from_bits(bx), f64::from_bits(by));
                let color = if ok > 0 {
                    ViridisRGB.get_color_normalized(sum / ok as f64, lo, hi)
                } else {
                    RGBColor(170, 170, 170)
                };
                if grid {
                    chart
                        .draw_series(std::iter::once(Rectangle::new(
                            [(x - sx / 2.0, y - sy / 2.0), (x + sx / 2.0, y + sy / 2.0)],
                            color.filled(),
                        )))
                        .map_err(draw_err)?;
                } else {
                    chart
                        .draw_series(std::iter::once(Circle::new((x, y), 6, color.filled())))
                        .map_err(draw_err)?;
                }
            }
            // Colour bar.
            let mut bar = ChartBuilder::on(&bar_area)
                .margin_top(60)
                .margin_bottom(64)
                .margin_right(70)
                .y_label_area_size(0)
                .right_y_label_area_size(60)
                .build_cartesian_2d(0.0..1.0, lo..hi)
                .map_err(draw_err)?;
            bar.configure_mesh()
                .disable_mesh()
                .disable_x_axis()
                .label_style((FONT, 14))
                .draw()
                .map_err(draw_err)?;
            let steps = 100;
            bar.draw_series((0..steps).map(|k| {
                let a = lo + (hi - lo) * k as f64 / steps as f64;
                let b = lo + (hi - lo) * (k + 1) as f64 / steps as f64;
                Rectangle::new(
                    [(0.0, a), (1.0, b)],
                    ViridisRGB
                        .get_color_normalized(0.5 * (a + b), lo, hi)
                        .filled(),
                )
            }))
            .map_err(draw_err)?;
        } else {
            // One parameter: mean and min–max spread per value.
            let mut by_x: std::collections::BTreeMap<u64, Vec<f64>> =
                std::collections::BTreeMap::new();
            let mut failed_x = Vec::new();
            for p in points {
                match p.metric {
                    Some(m) => by_x.entry(p.values[0].to_bits()).or_default().push(m),
                    None => failed_x.push(p.values[0]),
                }
            }
            let stats: Vec<(f64, f64, f64, f64)> = by_x
                .iter()
                .map(|(x, v)| {
                    let mean = v.iter().sum::<f64>() / v.len() as f64;
                    let min = v.iter().copied().fold(f64::INFINITY, f64::min);
                    let max = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
                    (f64::from_bits(*x), mean, min, max)
                })
                .collect();
            let (x0, x1) = range(points.iter().map(|p| p.values[0]));
            let (y0, y1) = range(stats.iter().flat_map(|s| [s.2, s.3]));
            let mut chart = Frame {
                caption: &title,
                y_area: 80,
                x_desc: param_names.first().map_or("value", String::as_str),
                y_desc: metric,
                ..PAGE
            }
            .chart(root, x0..x1, y0..y1)?;
            let c = COLORS[0];
            chart
                .draw_series(stats.iter().map(|s| {
                    PathElement::new(vec![(s.0, s.2), (s.0, s.3)], c.mix(0.5).stroke_width(6))
                }))
                .map_err(draw_err)?;
            chart
                .draw_series(LineSeries::new(
                    stats.iter().map(|s| (s.0, s.1)),
                    c.stroke_width(2),
                ))
                .map_err(draw_err)?;
            chart
                .draw_series(stats.iter().map(|s| Circle::new((s.0, s.1), 4, c.filled())))
                .map_err(draw_err)?;
            chart
                .draw_series(
                    failed_x
                        .iter()
                        .map(|&x| Cross::new((x, y0), 8, RGBColor(214, 39, 40).stroke_width(2))),
                )
                .map_err(draw_err)?;
        }
        Ok(())
    })?;
    save_png(&img, path)
}

#[cfg(test)]
mod tick_tests {
    #[test]
    fn ticks_never_read_minus_zero() {
        assert_eq!(super::tick(-0.00001, 1), "0.0");
        assert_eq!(super::tick(-0.2, 1), "-0.2");
        assert_eq!(super::tick(0.25, 2), "0.25");
    }
}
