//! The sandbox's egui side panel: controller gains, voltage limit, sensor and wheel model; live
//! plots of the errors, the voltages and the estimates; frame rate and real-time factor; the help.
//!
//! Holds the selected robot's settings as the user is editing them (and as they were when read
//! from the robot, so that only the user's changes are applied) and its recent telemetry; the
//! session applies them.

pub use super::settings::{Law, Settings};
use crate::sim::Row;
use egui::SliderClamping;
use egui_plot::{AxisHints, GridInput, GridMark, Line, Plot, PlotPoints};
use std::collections::VecDeque;
use std::time::Duration;
use web_time::Instant;

/// The panel's width (points).
pub const WIDTH_POINTS: f32 = 300.0;

/// The plots: position error, heading error, voltages, mass, inertia and the other estimates.
const PLOTS: usize = 5;
/// Each plot's height (points): five fit at 1280×720, each with labels 20 V apart.
const PLOT_HEIGHT: f32 = 72.0;
/// The colours of a plot's lines, in order (readable on the dark panel).
const LINE_COLOURS: [egui::Color32; 5] = [
    egui::Color32::from_rgb(240, 110, 90),
    egui::Color32::from_rgb(100, 170, 250),
    egui::Color32::from_rgb(140, 210, 110),
    egui::Color32::from_rgb(240, 200, 80),
    egui::Color32::from_rgb(200, 140, 240),
];

/// The most points a plotted line has.
const PLOT_POINTS: usize = 400;

/// Robots whose telemetry is kept whether selected or not (a fleet beyond keeps the selected one's).
const KEPT_ROBOTS: usize = 64;

/// Seconds of telemetry the plots show.
const WINDOW_S: f64 = 30.0;

/// How often the figures and plots take in new telemetry (wall time). Between refreshes the
/// panel draws exactly what it drew before, so the window copies it instead of drawing it again
/// (`layers`); a widget the user touches still answers at once.
const REFRESH: Duration = Duration::from_millis(100);

/// One row of the plots.
#[derive(Debug, Clone, Copy)]
struct Sample {
    t: f64,
    err_mm: f64,
    heading_deg: f64,
    u: [f64; 3],
    est: Option<[f64; 3]>,
    /// (f̂_W, f̂_T) of a composite law.
    fric: Option<[f64; 2]>,
    m: f64,
    j: f64,
}

/// What the panel asks the session to do this frame.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Requests {
    pub apply_controller: bool,
    pub apply_and_reset: bool,
    /// The shipped scene picked from the list (an index into `SCENES`).
    pub load_scene: Option<usize>,
    /// The timeline slider moved: look this many seconds back (pausing).
    pub look_back_s: Option<f64>,
    /// Where the panel is on screen (egui points); None when hidden.
    pub panel_rect: Option<egui::Rect>,
    /// "Go on from here" (B): the run continues from the instant looked at.
    pub branch: bool,
    /// "Record" / "stop recording" (F9).
    pub toggle_recording: bool,
    /// The video button: start or stop the window's video.
    pub toggle_video: bool,
}

/// One plot: its lines' names and points.
type PlotLines = Vec<(&'static str, Vec<[f64; 2]>)>;

/// What the panel shows until its next refresh.
#[derive(Debug)]
struct Shown {
    at: Instant,
    status: String,
    span_s: f64,
    plots: [PlotLines; PLOTS],
}

#[derive(Debug, Default)]
pub struct Panel {
    /// The selected robot's settings, as the user is editing them.
    pub settings: Settings,
    /// The same as read from the robot (`Session::sync_panel`): what the edits are measured against.
    pub loaded: Settings,
    pub show_help: bool,
    /// G hides and shows the panel.
    pub hidden: bool,
    /// The last `WINDOW_S` of each robot's telemetry (by index; the first `KEPT_ROBOTS`), so that
    /// selecting another robot shows its history at once.
    samples: Vec<VecDeque<Sample>>,
    /// The robot whose telemetry the plots show.
    selected: usize,
    shown: Option<Shown>,
    /// The file the session is being recorded to, if it is.
    pub recording: Option<String>,
    /// Whether a recording plays (the user takes over with B).
    pub playing: bool,
    /// The window's video being recorded, as told ("recording video to …").
    pub video: Option<String>,
}

impl Panel {
    /// Keeps every robot's telemetry rows of the last `WINDOW_S` (the first `KEPT_ROBOTS`; past
    /// them, the selected one's); the plots show robot `selected`'s.
    pub fn record(&mut self, row: &Row, selected: usize) {
        if selected != self.selected {
            self.selected = selected;
            self.shown = None;
        }
        let i = row.robot;
        if i >= KEPT_ROBOTS && i != selected {
            return;
        }
        if self.samples.len() <= i {
            self.samples.resize_with(i + 1, VecDeque::new);
        }
        let samples = &mut self.samples[i];
        samples.push_back(Sample {
            t: row.t_s,
            err_mm: row.error.x.hypot(row.error.y) * 1e3,
            heading_deg: row.error.z.to_degrees(),
            u: row.output.applied_v,
            est: row
                .estimates
                .map(|e| [e.m_hat_kg, e.j_hat_kg_m2, e.k_hat_n]),
            fric: row.friction_hat_n,
            m: row.mass_kg,
            j: row.inertia_kg_m2,
        });
        while samples.front().is_some_and(|s| s.t < row.t_s - WINDOW_S) {
            samples.pop_front();
        }
    }

    /// Shows robot `selected`'s history from the next refresh.
    pub fn select(&mut self, selected: usize) {
        self.selected = selected;
        self.shown = None;
    }

    pub fn clear(&mut self) {
        self.samples.clear();
        self.shown = None;
    }

    /// Forgets the samples after `t_s` (the run went back there).
    pub fn keep_up_to(&mut self, t_s: f64) {
        for s in &mut self.samples {
            while s.back().is_some_and(|x| x.t > t_s) {
                s.pop_back();
            }
        }
        self.shown = None;
    }

    /// One line of a plot: at most PLOT_POINTS evenly spaced samples (the plot is ~300 points
    /// wide; tessellating all 3000 samples of 30 s at 100 Hz every frame cost the frame rate).
    fn series(&self, f: impl Fn(&Sample) -> Option<f64>) -> Vec<[f64; 2]> {
        let Some(samples) = self.samples.get(self.selected) else {
            return Vec::new();
        };
        let every = samples.len().div_ceil(PLOT_POINTS).max(1);
        samples
            .iter()
            .step_by(every)
            .filter_map(|s| f(s).map(|v| [s.t, v]))
            .collect()
    }

    /// The plots' lines from the selected robot's telemetry kept now.
    fn plot_lines(&self) -> [PlotLines; PLOTS] {
        [
            vec![("position", self.series(|s| Some(s.err_mm)))],
            vec![("heading", self.series(|s| Some(s.heading_deg)))],
            (0..3)
                .map(|k| (["U1", "U2", "U3"][k], self.series(move |s| Some(s.u[k]))))
                .collect(),
            vec![
                ("estimate", self.series(|s| s.est.map(|e| e[0]))),
                ("truth", self.series(|s| Some(s.m))),
            ],
            vec![
                ("J est.", self.series(|s| s.est.map(|e| e[1]))),
                ("J true", self.series(|s| Some(s.j))),
                ("k est.", self.series(|s| s.est.map(|e| e[2]))),
                ("f_W est.", self.series(|s| s.fric.map(|f| f[0]))),
                ("f_T est.", self.series(|s| s.fric.map(|f| f[1]))),
            ],
        ]
    }

    /// One plot without a legend inside it (it covered the curves): the names of its lines are
    /// written above it in their colours by `plot_all`. The y axis is wide enough for "−24" and
    /// includes 0.
    fn plot(ui: &mut egui::Ui, id: &str, lines: &PlotLines, least_top: f64) {
        Plot::new(id)
            .height(PLOT_HEIGHT)
            .include_y(0.0)
            // At least this much range: a robot at rest had ticks at 0.00000004.
            .include_y(least_top)
            .x_grid_spacer(few_marks)
            // Two or three labelled lines: with egui_plot's own spacing a 56-point plot showed
            // only "0".
            .y_grid_spacer(few_marks)
            .custom_y_axes(vec![
                AxisHints::new_y()
                    .label_spacing(11.0..=15.0)
                    .formatter(|mark, _| {
                        // As many decimals as the step needs: 0.05 is not "0.1".
                        let decimals = (-mark.step_size.log10().floor()).max(0.0) as usize + 1;
                        let text = format!("{:.*}", decimals, mark.value);
                        let text = if text.contains('.') {
                            text.trim_end_matches('0').trim_end_matches('.').to_string()
                        } else {
                            text
                        };
                        if text == "-0" { "0".into() } else { text }
                    }),
            ])
            // Room above and below the lines, so that the top and bottom labels are not cut.
            .set_margin_fraction(egui::vec2(0.0, 0.2))
            .allow_drag(false)
            .allow_zoom(false)
            .allow_scroll(false)
            .show(ui, |p| {
                for (k, (name, pts)) in lines.iter().enumerate() {
                    p.line(
                        Line::new(*name, PlotPoints::from(pts.clone()))
                            .color(LINE_COLOURS[k % LINE_COLOURS.len()]),
                    );
                }
            });
    }

    /// Draws the panel; `status` is the line of figures at its top.
    pub fn ui(
        &mut self,
        root: &mut egui::Ui,
        status: &str,
        help: &str,
        scenes: &[&str],
        (back_s, span_s): (f64, f64),
    ) -> Requests {
        let mut req = Requests::default();
        let ctx = root.ctx().clone();
        egui::Window::new("help")
            .open(&mut self.show_help)
            .resizable(false)
            .show(&ctx, |ui| {
                // Each line whole: the two columns only read as columns unwrapped.
                ui.style_mut().wrap_mode = Some(egui::TextWrapMode::Extend);
                ui.monospace(help);
            });
        if self.hidden {
            return req;
        }
        let shown = match self.shown.take() {
            Some(shown) if shown.at.elapsed() < REFRESH => shown,
            _ => Shown {
                at: Instant::now(),
                status: status.to_owned(),
                span_s,
                plots: self.plot_lines(),
            },
        };
        let status = shown.status.as_str();
        let span_s = shown.span_s;
        let loaded_law = self.loaded.law;
        let s = &mut self.settings;
        let response = egui::Panel::right("omnibot-panel")
            .resizable(false)
            .exact_size(WIDTH_POINTS)
            .show(root, |ui| {
                egui::ScrollArea::vertical().show(ui, |ui| {
                    ui.label(status);
                    // The timeline: 0 is now, the far end the oldest instant kept.
                    let mut back = back_s;
                    let timeline = egui::Slider::new(&mut back, 0.0..=span_s.max(0.1))
                        .text("look back (s)")
                        .max_decimals(1);
                    if ui.add(timeline).changed() {
                        req.look_back_s = Some(back);
                    }
                    ui.horizontal(|ui| {
                        let go_on = egui::Button::new("go on from here (B)");
                        if ui.add_enabled(back_s > 0.0, go_on).clicked() {
                            req.branch = true;
                        }
                        // A web page writes no files: no record or video buttons there.
                        let label = if self.recording.is_some() {
                            "stop recording (F9)"
                        } else {
                            "record (F9)"
                        };
                        if cfg!(not(target_arch = "wasm32")) && ui.button(label).clicked() {
                            req.toggle_recording = true;
                        }
                    });
                    if let Some(path) = &self.recording {
                        ui.label(format!("recording to {path}"));
                    }
                    #[cfg(not(target_arch = "wasm32"))]
                    ui.horizontal(|ui| {
                        let label = if self.video.is_some() {
                            "stop video (V)"
                        } else {
                            "video of the window (V)"
                        };
                        if ui.button(label).clicked() {
                            req.toggle_video = true;
                        }
                    });
                    if let Some(v) = &self.video {
                        ui.label(v);
                    }
                    if self.playing {
                        ui.label("playing a recording: look back and B to take over");
                    }
                    ui.separator();
                    // The plots first: at 1280×720 all of them show without scrolling.
                    plot_all(ui, &shown.plots);
                    ui.separator();
                    ui.horizontal(|ui| {
                        ui.radio_value(&mut s.law, Law::Adaptive, "adaptive");
                        ui.radio_value(&mut s.law, Law::Fixed, "fixed gains");
                        if loaded_law == Law::Script {
                            ui.radio_value(&mut s.law, Law::Script, "voltage script");
                        }
                    });
                    let closed = s.law != Law::Script;
                    let adapts = s.law == Law::Adaptive;
                    ui.add_enabled_ui(adapts, |ui| {
                        ui.horizontal(|ui| {
                            ui.label("estimator:");
                            ui.radio_value(&mut s.composite, false, "paper (12)–(13)");
                            ui.radio_value(&mut s.composite, true, "composite");
                        });
                    });
                    ui.add_enabled(closed, slider(&mut s.k_p, 0.5..=20.0, "K_p"));
                    ui.add_enabled(
                        closed,
                        slider(&mut s.k, 10.0..=1000.0, "K").logarithmic(true),
                    );
                    ui.add_enabled(adapts, slider(&mut s.lambda_m, 0.0..=50.0, "λ_m"));
                    ui.add_enabled(adapts, slider(&mut s.lambda_j, 0.0..=50.0, "λ_J"));
                    ui.add_enabled(adapts, slider(&mut s.lambda_k, 0.0..=50.0, "λ_k"));
                    ui.horizontal(|ui| {
                        let mut layer = s.epsilon.is_some();
                        if ui
                            .add_enabled(closed, egui::Checkbox::new(&mut layer, ""))
                            .changed()
                        {
                            s.epsilon = layer.then_some(s.epsilon.unwrap_or(0.01));
                        }
                        match &mut s.epsilon {
                            Some(e) => {
                                ui.add_enabled(
                                    closed,
                                    slider(e, 0.001..=0.2, "ε").logarithmic(true),
                                );
                            }
                            None => {
                                ui.label("ε: none (exact sign)");
                            }
                        }
                    });
                    ui.horizontal(|ui| {
                        ui.add_enabled(adapts, egui::Checkbox::new(&mut s.e_mod, "e-mod"));
                        ui.add_enabled(adapts && s.e_mod, slider(&mut s.tau, 0.0..=1.0, "τ"));
                    });
                    ui.horizontal(|ui| {
                        ui.add_enabled(adapts, egui::Checkbox::new(&mut s.tau_k_on, "e-mod on k"));
                        ui.add_enabled(
                            adapts && s.tau_k_on,
                            slider(&mut s.tau_k, 0.0..=1.0, "τ_k"),
                        );
                    });
                    ui.add_enabled(
                        closed,
                        slider(&mut s.voltage_limit_v, 6.0..=48.0, "U max (V)"),
                    );
                    if ui.button("apply to the controller").clicked() {
                        req.apply_controller = true;
                    }
                    ui.separator();
                    ui.checkbox(&mut s.encoders, "encoders (dead reckoning), else truth");
                    ui.checkbox(&mut s.rollers, "roller wheels (Rapier), else contact");
                    if ui.button("apply and reset the scene").clicked() {
                        req.apply_and_reset = true;
                    }
                    ui.separator();
                    egui::CollapsingHeader::new("shipped scenes").show(ui, |ui| {
                        for (i, name) in scenes.iter().enumerate() {
                            let key = if i < 9 {
                                format!("{}  ", i + 1)
                            } else {
                                "    ".into()
                            };
                            if ui.button(format!("{key}{name}")).clicked() {
                                req.load_scene = Some(i);
                            }
                        }
                    });
                });
            });
        req.panel_rect = Some(response.response.rect);
        self.shown = Some(shown);
        req
    }
}

/// Grid lines at the largest round step (1, 2 or 5 × 10^k) that puts at least two in the plot's
/// range, all of one weight, so that each gets its label.
fn few_marks(input: GridInput) -> Vec<GridMark> {
    let (lo, hi) = input.bounds;
    let span = hi - lo;
    if !(span.is_finite() && span > 0.0) {
        return egui_plot::log_grid_spacer(10)(input);
    }
    // The largest round step that still puts two lines in the range.
    let base = 10f64.powf(span.log10().floor());
    let steps = [5.0, 2.0, 1.0, 0.5, 0.2, 0.1].map(|m| m * base);
    // egui_plot skips a label whose lines are closer than its text is tall (~18 points, about
    // 1.7 of its base step): such a step is too fine whatever it puts in range.
    let min_step = 1.7 * input.base_step_size;
    let step = steps
        .into_iter()
        .filter(|s| *s >= min_step)
        .find(|s| ((hi / s).floor() - (lo / s).ceil()) >= 1.0)
        .or_else(|| steps.into_iter().rev().find(|s| *s >= min_step))
        .unwrap_or(10.0 * base);
    let (first, last) = ((lo / step).ceil() as i64, (hi / step).floor() as i64);
    (first..=last)
        .map(|k| GridMark {
            value: k as f64 * step,
            step_size: step,
        })
        .collect()
}

/// A slider that shows a value outside its range as it is (`Edits`): clamping a robot's own value
/// on sight would count as a change.
fn slider<'a>(
    v: &'a mut f64,
    range: std::ops::RangeInclusive<f64>,
    text: &str,
) -> egui::Slider<'a> {
    egui::Slider::new(v, range)
        .text(text)
        .clamping(SliderClamping::Edits)
}

fn plot_all(ui: &mut egui::Ui, plots: &[PlotLines; PLOTS]) {
    // egui's font has no combining circumflex: "est." for the hats.
    // Each plot's title, and the least top of its y range.
    let titles = [
        ("position error (mm)", 1.0),
        ("heading error (°)", 0.1),
        ("voltages (V)", 1.0),
        ("mass (kg)", 1.0),
        ("inertia (kg·m²), k and friction estimates (N)", 1.0),
    ];
    for (k, ((title, least_top), lines)) in titles.iter().zip(plots).enumerate() {
        // Only the lines this robot has (a paper-law robot has no f̂_W, f̂_T).
        let lines: PlotLines = lines
            .iter()
            .filter(|(_, pts)| !pts.is_empty())
            .cloned()
            .collect();
        ui.horizontal_wrapped(|ui| {
            ui.spacing_mut().item_spacing.x = 4.0;
            ui.label(*title);
            if lines.len() > 1 {
                for (i, (name, _)) in lines.iter().enumerate() {
                    let colour = LINE_COLOURS[i % LINE_COLOURS.len()];
                    ui.label(egui::RichText::new(*name).color(colour).strong());
                }
            }
        });
        Panel::plot(ui, &format!("plot-{k}"), &lines, *least_top);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two or three labelled lines on every range a plot shows, each at a round value.
    #[test]
    fn plots_get_a_few_round_grid_lines() {
        for (lo, hi, want) in [
            (-33.6, 33.6, vec![-20.0, 0.0, 20.0]),
            (0.0, 55.0, vec![0.0, 50.0]),
            (-0.02, 0.12, vec![0.0, 0.1]),
            (0.0, 42.0, vec![0.0, 20.0, 40.0]),
            // Too little room for three: one wider step.
            (-33.6, 33.6 + 1e-9, vec![-20.0, 0.0, 20.0]),
        ] {
            let marks: Vec<f64> = few_marks(GridInput {
                bounds: (lo, hi),
                base_step_size: (hi - lo) / 8.0,
            })
            .iter()
            .map(|m| m.value)
            .collect();
            assert_eq!(marks, want, "{lo}..{hi}");
        }
    }
}
