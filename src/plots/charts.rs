//! Single charts: labelled lines (the report's figures) and a sweep's heat map or spread.

use super::PlotError;
use super::frame::*;
use plotters::prelude::*;
use std::path::Path;

/// One line of a [`line_chart`].
#[derive(Debug, Clone)]
pub struct ChartLine {
    /// The legend's text.
    pub label: String,
    /// (x, y) in the axes' units, in drawing order.
    pub points: Vec<(f64, f64)>,
    /// Index into the robot palette.
    pub color: usize,
    /// Drawn dashed rather than solid.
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

/// One run of a sweep as the chart sees it: its parameter values and the metric (None: failed).
#[derive(Debug, Clone, PartialEq)]
pub struct SweepPoint {
    /// One value per swept parameter, in the order of `param_names`.
    pub values: Vec<f64>,
    /// The run's metric; `None`: the run failed.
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
                // A grid's ticks are its values (at most a dozen of them written).
                key_ticks: (grid && dx.len() <= 12 && dy.len() <= 12).then_some((&dx[..], &dy[..])),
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
