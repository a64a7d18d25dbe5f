//! The sandbox's egui side panel: controller gains, voltage limit, sensor and wheel model; live
//! plots of the errors, the voltages and the estimates; frame rate and real-time factor; the help.
//!
//! Holds the settings the user is editing and the recent telemetry; the session applies them.

use crate::scene::{AdaptiveSpec, ControllerSpec, EstimatorSpec, FixedSpec, SignSpec};
use crate::sim::Row;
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

/// What the user edits in the panel.
#[derive(Debug, Clone, PartialEq)]
pub struct Settings {
    pub adaptive: bool,
    pub k_p: f64,
    pub k: f64,
    pub lambda_m: f64,
    pub lambda_j: f64,
    pub lambda_k: f64,
    pub epsilon: f64,
    pub e_mod: bool,
    pub tau: f64,
    pub voltage_limit_v: f64,
    pub encoders: bool,
    pub rollers: bool,
    /// The composite estimator (tracking + prediction error), else the paper's (12)–(13).
    pub composite: bool,
}

impl Default for Settings {
    fn default() -> Self {
        let a = AdaptiveSpec::default();
        Self {
            adaptive: true,
            k_p: a.k_p[0],
            k: a.k[0],
            lambda_m: a.lambda_m,
            lambda_j: a.lambda_j,
            lambda_k: a.lambda_k,
            epsilon: 0.01,
            e_mod: false,
            tau: 0.05,
            voltage_limit_v: 24.0,
            encoders: false,
            rollers: false,
            composite: false,
        }
    }
}

impl Settings {
    /// The controller these settings describe, starting from estimates (m̂, Ĵ, k̂).
    pub fn controller(&self, est: [f64; 3]) -> ControllerSpec {
        if self.adaptive {
            ControllerSpec::Adaptive(AdaptiveSpec {
                k_p: [self.k_p; 3],
                k: [self.k; 3],
                sign: SignSpec::Sat(self.epsilon),
                lambda_m: self.lambda_m,
                lambda_j: self.lambda_j,
                lambda_k: self.lambda_k,
                tau: self.e_mod.then_some(self.tau),
                estimator: if self.composite {
                    EstimatorSpec::Composite(Default::default())
                } else {
                    EstimatorSpec::Paper
                },
                m_hat0: Some(est[0]),
                j_hat0: Some(est[1]),
                k_hat0: est[2],
                ..AdaptiveSpec::default()
            })
        } else {
            ControllerSpec::Fixed(FixedSpec {
                k_p: [self.k_p; 3],
                k: [self.k; 3],
                sign: SignSpec::Sat(self.epsilon),
                m_hat: Some(est[0]),
                j_hat: Some(est[1]),
                k_hat: est[2],
                ..FixedSpec::default()
            })
        }
    }
}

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
    pub settings: Settings,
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
        let s = &mut self.settings;
        let response = egui::Panel::right("omnibot-panel")
            .resizable(false)
            .exact_size(WIDTH_POINTS)
            .show(root, |ui| {
                egui::ScrollArea::vertical().show(ui, |ui| {
                    ui.label(status);
                    // The timeline: 0 is now, the far end the oldest instant kept.
                    let mut back = back_s;
                    let slider = egui::Slider::new(&mut back, 0.0..=span_s.max(0.1))
                        .text("look back (s)")
                        .max_decimals(1);
                    if ui.add(slider).changed() {
                        req.look_back_s = Some(back);
                    }
                    ui.separator();
                    ui.horizontal(|ui| {
                        ui.radio_value(&mut s.adaptive, true, "adaptive");
                        ui.radio_value(&mut s.adaptive, false, "fixed gains");
                    });
                    ui.horizontal(|ui| {
                        ui.label("estimator:");
                        ui.radio_value(&mut s.composite, false, "paper (12)–(13)");
                        ui.radio_value(&mut s.composite, true, "composite");
                    });
                    ui.add(egui::Slider::new(&mut s.k_p, 0.5..=20.0).text("K_p"));
                    ui.add(
                        egui::Slider::new(&mut s.k, 10.0..=1000.0)
                            .logarithmic(true)
                            .text("K"),
                    );
                    ui.add(egui::Slider::new(&mut s.lambda_m, 0.0..=50.0).text("λ_m"));
                    ui.add(egui::Slider::new(&mut s.lambda_j, 0.0..=50.0).text("λ_J"));
                    ui.add(egui::Slider::new(&mut s.lambda_k, 0.0..=50.0).text("λ_k"));
                    ui.add(
                        egui::Slider::new(&mut s.epsilon, 0.001..=0.2)
                            .logarithmic(true)
                            .text("ε"),
                    );
                    ui.horizontal(|ui| {
                        ui.checkbox(&mut s.e_mod, "e-mod");
                        ui.add_enabled(s.e_mod, egui::Slider::new(&mut s.tau, 0.0..=1.0).text("τ"));
                    });
                    ui.add(egui::Slider::new(&mut s.voltage_limit_v, 6.0..=48.0).text("U max (V)"));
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_panel_picks_the_estimator() {
        let mut s = Settings::default();
        let est = |s: &Settings| match s.controller([35.0, 10.0, 5.0]) {
            ControllerSpec::Adaptive(a) => a.estimator,
            other => panic!("{other:?}"),
        };
        assert_eq!(est(&s), EstimatorSpec::Paper);
        s.composite = true;
        assert!(matches!(est(&s), EstimatorSpec::Composite(_)));
    }
}
