//! The run plot: the xy path against the reference, errors against time, the wheel voltages with
//! the supply limit, and the estimates with the truth, from one run's telemetry rows.

use super::PlotError;
use super::frame::*;
use crate::sim::Row;
use plotters::prelude::*;
use std::path::Path;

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
    /// (time, label) of the scene's events, marked on every time axis.
    events: Vec<(f64, String)>,
    /// Friction patches and obstacles, drawn under the paths.
    zones: Vec<crate::plant::Zone>,
    obstacles: Vec<crate::plant::Obstacle>,
}

/// Which of a robot's series a time chart draws.
type Lines = fn(&Series) -> Vec<(&[f64], usize)>;

/// Grey of event marks and obstacles.
const EVENT: RGBColor = RGBColor(110, 110, 110);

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
            ..Self::default()
        }
    }

    /// Plots for every robot of `sim` (names, supply limits), marking `scene`'s events and the
    /// run's zones and obstacles.
    pub fn of_sim(sim: &crate::sim::Sim, scene: &crate::scene::Scene) -> Self {
        let names: Vec<String> = sim.robot_names().into_iter().map(String::from).collect();
        let limits: Vec<f64> = sim
            .robot_params()
            .iter()
            .map(|p| p.voltage_limit_v)
            .collect();
        let mut plots = Self::new(&names, &limits);
        let world = sim.framing_view();
        plots.set_world(scene.event_marks(), world.zones, world.obstacles);
        plots
    }

    /// What the plots mark besides the rows: the scene's events (time, label) on the time axes,
    /// its friction zones and obstacles in the path plot.
    pub fn set_world(
        &mut self,
        events: Vec<(f64, String)>,
        zones: Vec<crate::plant::Zone>,
        obstacles: Vec<crate::plant::Obstacle>,
    ) {
        self.events = events;
        self.zones = zones;
        self.obstacles = obstacles;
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
            // Each error over the whole run, and its last half zoomed: millimetres of steady
            // state are invisible beside a 200 mm start.
            let pos: Lines = |s| vec![(s.err_pos_mm.as_slice(), 0)];
            let head: Lines = |s| vec![(s.err_heading_deg.as_slice(), 0)];
            for (area, caption, zoomed, values) in [
                (
                    &errors[0],
                    "position error (mm)",
                    "last half, zoomed (mm)",
                    pos,
                ),
                (
                    &errors[1],
                    "heading error (°)",
                    "last half, zoomed (°)",
                    head,
                ),
            ] {
                let (w, _) = area.dim_in_pixel();
                let (whole, half) = area.split_horizontally(w * 3 / 5);
                self.draw_time(&whole, caption, values, None)?;
                self.draw_time_from(&half, zoomed, values, None, 0.5)?;
            }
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

    /// The run's last recorded time (s).
    fn end_s(&self) -> f64 {
        self.robots
            .iter()
            .filter_map(|s| s.t.last())
            .fold(1e-3_f64, |a, &b| a.max(b))
    }

    /// Line width on time axes (px): as `trace_width` but at most 4, since wide lines spike at
    /// the sharp corners a transient draws.
    fn time_trace_width(&self, i: usize) -> u32 {
        self.trace_width(i).min(4)
    }

    /// The scene's events within `t` as dotted vertical lines, labelled when `labels`.
    fn mark_events<DB: DrawingBackend>(
        &self,
        chart: &mut Chart<'_, DB>,
        t: std::ops::Range<f64>,
        y: std::ops::Range<f64>,
        labels: bool,
    ) -> Result<(), PlotError> {
        for (at, label) in self.events.iter().filter(|(at, _)| t.contains(at)) {
            chart
                .draw_series(DashedLineSeries::new(
                    [(*at, y.start), (*at, y.end)],
                    3,
                    3,
                    ShapeStyle::from(&EVENT).stroke_width(1),
                ))
                .map_err(draw_err)?;
            if labels {
                let top = y.end - 0.02 * (y.end - y.start);
                chart
                    .draw_series(std::iter::once(Text::new(
                        label.clone(),
                        (*at, top),
                        (FONT, 12).into_font().color(&EVENT),
                    )))
                    .map_err(draw_err)?;
            }
        }
        Ok(())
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
        // Room on the right for the legend, so that it covers no path.
        if self.robots.len() > 1 {
            let longest = self.robots.iter().map(|s| s.name.chars().count()).max();
            let legend_px = 40.0 + 8.0 * longest.unwrap_or(0) as f64;
            let frac = (legend_px / (w as f64 * 0.85)).min(0.5);
            x1 += (x1 - x0) * frac / (1.0 - frac);
        }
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
        self.draw_world(&mut chart, x0..x1, y0..y1)?;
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
            legend(&mut chart, SeriesLabelPosition::UpperRight, 13)?;
        }
        Ok(())
    }

    /// Friction zones (tinted, with their μ) and obstacles (grey) within `x` × `y`.
    fn draw_world<DB: DrawingBackend>(
        &self,
        chart: &mut Chart<'_, DB>,
        x: std::ops::Range<f64>,
        y: std::ops::Range<f64>,
    ) -> Result<(), PlotError> {
        let clip = |p: (f64, f64)| (p.0.clamp(x.start, x.end), p.1.clamp(y.start, y.end));
        for z in &self.zones {
            let (a, b) = (
                clip((z.min_m[0], z.min_m[1])),
                clip((z.max_m[0], z.max_m[1])),
            );
            if a.0 >= b.0 || a.1 >= b.1 {
                continue;
            }
            // As the renderer tints them: ice blue, carpet brown.
            let tint = if z.mu < 0.5 {
                RGBColor(190, 220, 245)
            } else {
                RGBColor(225, 205, 175)
            };
            chart
                .draw_series(std::iter::once(Rectangle::new([a, b], tint.filled())))
                .map_err(draw_err)?;
            chart
                .draw_series(std::iter::once(Text::new(
                    format!("μ = {:.2}", z.mu),
                    (
                        a.0 + 0.03 * (x.end - x.start),
                        b.1 - 0.03 * (y.end - y.start),
                    ),
                    (FONT, 13).into_font().color(&BLACK.mix(0.7)),
                )))
                .map_err(draw_err)?;
        }
        for o in &self.obstacles {
            let (s, c) = o.yaw_rad.sin_cos();
            let [hx, hy, _] = o.half_extents_m;
            let corner = |u: f64, v: f64| {
                clip((
                    o.center_m[0] + c * u * hx - s * v * hy,
                    o.center_m[1] + s * u * hx + c * v * hy,
                ))
            };
            let poly = vec![
                corner(-1.0, -1.0),
                corner(1.0, -1.0),
                corner(1.0, 1.0),
                corner(-1.0, 1.0),
            ];
            chart
                .draw_series(std::iter::once(Polygon::new(poly, EVENT.mix(0.6).filled())))
                .map_err(draw_err)?;
        }
        Ok(())
    }

    /// Each robot's three voltages against time (shades of its colour) and the supply limit; past
    /// four robots (a dozen lines and more), each robot's largest |U| of its three wheels instead,
    /// one labelled line per robot.
    fn draw_voltages<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, plotters::coord::Shift>,
    ) -> Result<(), PlotError> {
        let crowd = self.robots.len() > 4;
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
        // Each robot's lines: (label, colour, points).
        type Lines = Vec<(String, RGBColor, Vec<(f64, f64)>)>;
        let lines: Vec<Lines> = self
            .robots
            .iter()
            .enumerate()
            .map(|(i, s)| {
                let c = COLORS[i % COLORS.len()];
                if crowd {
                    let largest = (0..s.t.len())
                        .map(|j| {
                            let u = s.u_v.iter().map(|u| u.get(j).map_or(0.0, |v| v.abs()));
                            (s.t[j], u.fold(0.0_f64, f64::max))
                        })
                        .collect();
                    return vec![(format!("{} max |U|", s.name), c, largest)];
                }
                s.u_v
                    .iter()
                    .enumerate()
                    .map(|(k, u)| {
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
                        let label = if self.robots.len() == 1 {
                            format!("U{}", k + 1)
                        } else {
                            format!("{} U{}", s.name, k + 1)
                        };
                        (
                            label,
                            ck,
                            s.t.iter().copied().zip(u.iter().copied()).collect(),
                        )
                    })
                    .collect()
            })
            .collect();
        let (lo, mut hi) = range(
            lines
                .iter()
                .flatten()
                .flat_map(|(_, _, pts)| pts.iter().map(|p| p.1))
                .chain(if crowd {
                    vec![0.0, limit]
                } else {
                    vec![-limit, limit]
                }),
        );
        // Headroom for the legend above every line (named robots: up to eight).
        let entries = lines.iter().map(Vec::len).sum::<usize>();
        let labelled = entries <= 12 && (!crowd || self.robots.len() <= 8);
        if labelled {
            let (_, h) = area.dim_in_pixel();
            let frac = ((18 * entries + 14) as f64 / (f64::from(h) * 0.8)).min(0.6);
            hi = lo + (hi - lo) / (1.0 - frac);
        }
        let mut chart = Frame {
            caption: if crowd {
                "largest wheel voltage |U| per robot (V), limit dashed"
            } else {
                "wheel voltages U₁ U₂ U₃ (V), limit dashed"
            },
            x_desc: "t (s)",
            y_desc: if crowd { "|U| (V)" } else { "U (V)" },
            ..PANEL
        }
        .chart(area, 0.0..t1, lo..hi)?;
        self.mark_events(&mut chart, 0.0..t1, lo..hi, false)?;
        let limits: &[f64] = if crowd { &[limit] } else { &[-limit, limit] };
        for &l in limits {
            chart
                .draw_series(DashedLineSeries::new(
                    [(0.0, l), (t1, l)],
                    8,
                    5,
                    ShapeStyle::from(&BLACK).stroke_width(1),
                ))
                .map_err(draw_err)?;
        }
        for (label, ck, pts) in lines.into_iter().flatten() {
            let series = chart
                .draw_series(LineSeries::new(pts, ck.stroke_width(1)))
                .map_err(draw_err)?;
            if labelled {
                series.label(label).legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 18, y)], ck.stroke_width(2))
                });
            }
        }
        if labelled {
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
        self.draw_time_from(area, caption, values, truth, 0.0)
    }

    /// As `draw_time`, over the run's last `1 − from` (`from` = 0.5: its second half).
    fn draw_time_from<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, plotters::coord::Shift>,
        caption: &str,
        values: impl Fn(&Series) -> Vec<(&[f64], usize)>,
        truth: Option<fn(&Series) -> &[f64]>,
        from: f64,
    ) -> Result<(), PlotError> {
        let t1 = self.end_s();
        let t0 = from * t1;
        let mut all: Vec<f64> = Vec::new();
        for s in &self.robots {
            let shown = |v: &[f64]| {
                s.t.iter()
                    .zip(v)
                    .filter(|(t, _)| **t >= t0)
                    .map(|(_, v)| *v)
                    .collect::<Vec<f64>>()
            };
            for (v, _) in values(s) {
                all.extend(shown(v));
            }
            if let Some(f) = truth
                && !values(s).iter().all(|(v, _)| v.is_empty())
            {
                all.extend(shown(f(s)));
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
        .chart(area, t0..t1, lo..hi)?;
        self.mark_events(&mut chart, t0..t1, lo..hi, from == 0.0)?;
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
                        s.t.iter()
                            .copied()
                            .zip(v.iter().copied())
                            .filter(|(t, _)| *t >= t0),
                        c.stroke_width(self.time_trace_width(i)),
                    ))
                    .map_err(draw_err)?;
                if let Some(f) = truth {
                    chart
                        .draw_series(DashedLineSeries::new(
                            s.t.iter()
                                .copied()
                                .zip(f(s).iter().copied())
                                .filter(|(t, _)| *t >= t0),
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plant::{Obstacle, Zone};
    use crate::sim::{PlantChoice, Sim};

    fn plots_of(scene: &str) -> image::RgbImage {
        let scene = crate::scene::Scene::parse(scene, "t.ron").unwrap();
        let mut sim = Sim::new(&scene, PlantChoice::Scene, None).unwrap();
        let names: Vec<String> = sim.robot_names().into_iter().map(String::from).collect();
        let mut plots = RunPlots::new(&names, &[24.0]);
        plots.set_world(
            scene.event_marks(),
            vec![Zone {
                min_m: [0.05, -1.0],
                max_m: [1.0, 1.0],
                mu: 0.1,
            }],
            vec![Obstacle {
                center_m: [-0.25, 0.0],
                half_extents_m: [0.02, 0.1, 0.1],
                yaw_rad: 0.3,
            }],
        );
        sim.run(&mut |r| plots.record(r)).unwrap();
        plots.draw("t", 1600, 1200).unwrap()
    }

    #[test]
    fn zones_obstacles_and_events_appear_in_the_plots() {
        let img = plots_of(
            r#"Scene(name: "t", duration_s: 4.0, record_rate_hz: 100.0,
                robots: [(name: "r", reference: Ellipse(center_m: (0.0, 0.0), radii_m: (0.2, 0.3),
                    omega_rad_s: 0.3, heading: Fixed(1.57)))],
                events: [(at_s: 2.0, action: AddPayload(mass_kg: 20.0))])"#,
        );
        let count = |x0: u32, x1: u32, y0: u32, y1: u32, f: &dyn Fn([u8; 3]) -> bool| {
            (x0..x1)
                .flat_map(|x| (y0..y1).map(move |y| (x, y)))
                .filter(|&(x, y)| f(img.get_pixel(x, y).0))
                .count()
        };
        // The path panel is the top-left quarter: the ice tint and the obstacle's grey.
        let ice = count(0, 800, 40, 600, &|p| p == [190, 220, 245]);
        assert!(ice > 10_000, "{ice} ice pixels");
        let grey = count(0, 800, 40, 600, &|p| {
            p[0] == p[1] && p[1] == p[2] && (150..190).contains(&p[0])
        });
        assert!(grey > 50, "{grey} obstacle pixels");
        // The event's dotted line in the position-error chart (top right), at t = 2 of 4 s.
        let marks = count(800, 1300, 40, 300, &|p| p == [110, 110, 110]);
        assert!(marks > 30, "{marks} event-mark pixels");
    }
}
