//! The sandbox's egui side panel: controller gains, voltage limit, sensor and wheel model; live
//! plots of the errors, the voltages and the estimates; frame rate and real-time factor; the help.
//!
//! Holds the selected robot's settings as the user is editing them (and as they were when read
//! from the robot, so that only the user's changes are applied) and its recent telemetry; the
//! session applies them.

pub use super::settings::{Law, Settings};
use crate::sim::Row;
use egui::SliderClamping;
use egui_plot::{Legend, Line, Plot, PlotPoints};
use std::collections::VecDeque;
use std::time::{Duration, Instant};

/// The panel's width (points).
pub const WIDTH_POINTS: f32 = 300.0;

/// The most points a plotted line has.
const PLOT_POINTS: usize = 400;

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
}

/// One plot: its lines' names and points.
type PlotLines = Vec<(&'static str, Vec<[f64; 2]>)>;

/// What the panel shows until its next refresh.
#[derive(Debug)]
struct Shown {
    at: Instant,
    status: String,
    span_s: f64,
    plots: [PlotLines; 4],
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
    samples: VecDeque<Sample>,
    shown: Option<Shown>,
}

impl Panel {
    /// Keeps robot `robot`'s telemetry rows of the last `WINDOW_S`.
    pub fn record(&mut self, row: &Row, robot: usize) {
        if row.robot != robot {
            return;
        }
        self.samples.push_back(Sample {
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
        while self
            .samples
            .front()
            .is_some_and(|s| s.t < row.t_s - WINDOW_S)
        {
            self.samples.pop_front();
        }
    }

    pub fn clear(&mut self) {
        self.samples.clear();
        self.shown = None;
    }

    /// One line of a plot: at most PLOT_POINTS evenly spaced samples (the plot is ~300 points
    /// wide; tessellating all 3000 samples of 30 s at 100 Hz every frame cost the frame rate).
    fn series(&self, f: impl Fn(&Sample) -> Option<f64>) -> Vec<[f64; 2]> {
        let every = self.samples.len().div_ceil(PLOT_POINTS).max(1);
        self.samples
            .iter()
            .step_by(every)
            .filter_map(|s| f(s).map(|v| [s.t, v]))
            .collect()
    }

    /// The four plots' lines from the telemetry kept now.
    fn plot_lines(&self) -> [PlotLines; 4] {
        [
            vec![
                ("mm", self.series(|s| Some(s.err_mm))),
                ("°", self.series(|s| Some(s.heading_deg))),
            ],
            (0..3)
                .map(|k| (["U1", "U2", "U3"][k], self.series(move |s| Some(s.u[k]))))
                .collect(),
            vec![
                ("m est.", self.series(|s| s.est.map(|e| e[0]))),
                ("m true", self.series(|s| Some(s.m))),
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

    fn plot(ui: &mut egui::Ui, id: &str, lines: &PlotLines) {
        Plot::new(id)
            .height(90.0)
            .legend(Legend::default())
            .allow_drag(false)
            .allow_zoom(false)
            .allow_scroll(false)
            .show(ui, |p| {
                for (name, pts) in lines {
                    p.line(Line::new(*name, PlotPoints::from(pts.clone())));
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
                            .add_enabled(closed, egui::Checkbox::new(&mut layer, "ε"))
                            .changed()
                        {
                            s.epsilon = layer.then_some(s.epsilon.unwrap_or(0.01));
                        }
                        match &mut s.epsilon {
                            Some(e) => {
                                ui.add_enabled(
                                    closed,
                                    slider(e, 0.001..=0.2, "boundary layer").logarithmic(true),
                                );
                            }
                            None => {
                                ui.label("exact sign");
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
                    ui.separator();
                    plot_all(ui, &shown.plots);
                });
            });
        req.panel_rect = Some(response.response.rect);
        self.shown = Some(shown);
        req
    }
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

fn plot_all(ui: &mut egui::Ui, [errors, voltages, mass, inertia]: &[PlotLines; 4]) {
    ui.label("position error (mm), heading error (°)");
    Panel::plot(ui, "errors", errors);
    ui.label("voltages (V)");
    Panel::plot(ui, "voltages", voltages);
    // egui's font has no combining circumflex: "est." for the hats.
    ui.label("mass: estimate and truth (kg)");
    Panel::plot(ui, "mass", mass);
    ui.label("inertia (kg·m²): estimate and truth; k est. (N)");
    Panel::plot(ui, "inertia", inertia);
}
