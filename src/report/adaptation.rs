//! The report's adaptation section: the composite law, the paper's law and fixed gains that were
//! told the wrong mass (m̂₀ = m/2, Ĵ₀ = J/2, 35 → 55 kg at 60 s), on a path where the payload
//! matters, with the estimate errors over time and a reading whose sentences follow from the numbers.

use crate::scene::{Scene, SceneError};
use crate::sim::Row;
use std::fmt::Write as _;

/// When the scene's payload goes on (s).
const PAYLOAD_AT_S: f64 = 60.0;

/// The experiment: `assets/scenes/adaptation.ron`'s three laws on a faster path where the payload
/// matters to tracking — an ellipse (0.5 × 0.3 m at 0.8 rad/s, heading along it) on a 48 V supply
/// with 1 N of friction per wheel. (On the shipped scene's slow figure-eight the 5 N friction
/// dominates and the payload moves no one's error by more than a few per cent.)
const SCENE: &str = r#"Scene(
    name: "adaptation-report",
    plant: Analytic(friction: Coulomb(wheel_n: 1.0, transverse_n: 1.0, smoothing_mps: 0.005)),
    duration_s: 120.0,
    record_rate_hz: 100.0,
    robots: [
        (name: "composite", start: (x: 0.5, y: 0.0, theta: 3.141592653589793), params: (voltage_limit_v: 48.0),
         controller: Adaptive(estimator: Composite, m_hat0: 17.5, j_hat0: 5.0, k_hat0: 5.0),
         reference: Ellipse(center_m: (0.0, 0.0), radii_m: (0.5, 0.3), omega_rad_s: 0.8, heading: Tangent(1.5707963267948966))),
        (name: "paper", start: (x: 0.5, y: 2.0, theta: 3.141592653589793), params: (voltage_limit_v: 48.0),
         controller: Adaptive(estimator: Paper, m_hat0: 17.5, j_hat0: 5.0, k_hat0: 5.0),
         reference: Ellipse(center_m: (0.0, 2.0), radii_m: (0.5, 0.3), omega_rad_s: 0.8, heading: Tangent(1.5707963267948966))),
        (name: "fixed", start: (x: 0.5, y: 4.0, theta: 3.141592653589793), params: (voltage_limit_v: 48.0),
         controller: Fixed(m_hat: 17.5, j_hat: 5.0, k_hat: 5.0),
         reference: Ellipse(center_m: (0.0, 4.0), radii_m: (0.5, 0.3), omega_rad_s: 0.8, heading: Tangent(1.5707963267948966))),
    ],
    events: [(at_s: 60.0, action: AddPayload(mass_kg: 20.0, inertia_kg_m2: 0.8))],
)"#;

pub(super) fn scene() -> Result<Scene, SceneError> {
    Scene::parse(SCENE, "adaptation-report.ron")
}

/// One robot's run as the section needs it, at the telemetry rate.
#[derive(Debug, Clone, Default)]
pub(super) struct Trace {
    pub name: String,
    /// (t, m̂, Ĵ, m, J, position error m)
    pub rows: Vec<(f64, f64, f64, f64, f64, f64)>,
}

impl Trace {
    pub fn record(traces: &mut Vec<Trace>, names: &[String], row: &Row) {
        while traces.len() <= row.robot {
            let name = names.get(traces.len()).cloned().unwrap_or_default();
            traces.push(Trace {
                name,
                rows: Vec::new(),
            });
        }
        let (m_hat, j_hat) = row
            .estimates
            .map_or((f64::NAN, f64::NAN), |e| (e.m_hat_kg, e.j_hat_kg_m2));
        traces[row.robot].rows.push((
            row.t_s,
            m_hat,
            j_hat,
            row.mass_kg,
            row.inertia_kg_m2,
            row.error.xy().norm(),
        ));
    }

    fn at(&self, t: f64) -> Option<&(f64, f64, f64, f64, f64, f64)> {
        self.rows
            .iter()
            .min_by(|a, b| (a.0 - t).abs().total_cmp(&(b.0 - t).abs()))
    }

    fn rms(&self, t0: f64, t1: f64) -> f64 {
        let e: Vec<f64> = self
            .rows
            .iter()
            .filter(|r| r.0 >= t0 && r.0 < t1)
            .map(|r| r.5)
            .collect();
        (e.iter().map(|v| v * v).sum::<f64>() / e.len().max(1) as f64).sqrt()
    }

    /// (t, 100·(m̂ − m)/m): the relative mass-estimate error over time (%).
    pub fn mass_error_pct(&self) -> Vec<(f64, f64)> {
        self.rows
            .iter()
            .filter(|r| r.1.is_finite())
            .map(|r| (r.0, 100.0 * (r.1 - r.3) / r.3))
            .collect()
    }
}

/// What the table and the reading say of one robot.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Figures {
    pub name: String,
    /// Relative errors (m̂ − m)/m, (Ĵ − J)/J at 50 s and (m̂ − m)/m at 110 s; None for fixed gains.
    pub m_err_50: Option<f64>,
    pub j_err_50: Option<f64>,
    pub m_err_110: Option<f64>,
    /// RMS position error from 20 s to the payload, and from the payload to the end (m).
    pub rms_before_m: f64,
    pub rms_after_m: f64,
}

impl Figures {
    pub fn of(trace: &Trace) -> Self {
        let rel = |t: f64, k: usize| {
            trace.at(t).and_then(|r| {
                let (est, truth) = if k == 0 { (r.1, r.3) } else { (r.2, r.4) };
                est.is_finite().then(|| (est - truth) / truth)
            })
        };
        let end = trace.rows.last().map_or(0.0, |r| r.0);
        Figures {
            name: trace.name.clone(),
            m_err_50: rel(50.0, 0),
            j_err_50: rel(50.0, 1),
            m_err_110: rel(110.0, 0),
            rms_before_m: trace.rms(20.0, PAYLOAD_AT_S),
            rms_after_m: trace.rms(PAYLOAD_AT_S, end + 1.0),
        }
    }
}

fn pct(v: Option<f64>) -> String {
    v.map_or("—".into(), |x| format!("{:+.1}", 100.0 * x))
}

/// The table rows of one plant (`| plant | controller | … |`).
pub(super) fn table_rows(plant: &str, figs: &[Figures]) -> String {
    let mut s = String::new();
    for f in figs {
        let _ = writeln!(
            s,
            "| {plant} | {} | {} | {} | {} | {:.3} | {:.3} |",
            f.name,
            pct(f.m_err_50),
            pct(f.j_err_50),
            pct(f.m_err_110),
            1e3 * f.rms_before_m,
            1e3 * f.rms_after_m
        );
    }
    s
}

pub(super) const TABLE_HEAD: &str = "| plant | controller | m̂ error at 50 s % | Ĵ error at 50 s % | m̂ error at 110 s % | RMS 20–60 s mm | RMS 60–120 s mm |\n|---|---|---|---|---|---|---|";

/// The reading of one plant's figures: which estimator found what, whether the payload mattered
/// and who tracked best after it. Every sentence is chosen by the numbers.
pub(super) fn reading(plant: &str, figs: &[Figures]) -> String {
    let by = |n: &str| figs.iter().find(|f| f.name == n);
    let mut s = format!("- *Adaptation on {plant}*: ");
    let within = |v: Option<f64>, tol: f64| v.is_some_and(|x| x.abs() < tol);
    let off = |v: Option<f64>| v.map_or(f64::NAN, |x| 100.0 * x.abs());
    if let Some(c) = by("composite") {
        if within(c.m_err_50, 0.05) && within(c.j_err_50, 0.10) {
            let _ = write!(
                s,
                "the composite law met its targets by 50 s (m̂ within 5 % and Ĵ within 10 % of the truth, from half of each): m̂ {:.1} % and Ĵ {:.1} % off",
                off(c.m_err_50),
                off(c.j_err_50)
            );
        } else {
            let _ = write!(
                s,
                "the composite law missed its targets at 50 s (m̂ within 5 % and Ĵ within 10 % of the truth): m̂ {:.1} % off, Ĵ {:.1} % off",
                off(c.m_err_50),
                off(c.j_err_50)
            );
        }
        if within(c.m_err_110, 0.05) {
            let _ = write!(
                s,
                ", and m̂ within {:.1} % of the new mass by 110 s. ",
                off(c.m_err_110)
            );
        } else {
            let _ = write!(
                s,
                ", and m̂ was still {:.1} % off the new mass at 110 s. ",
                off(c.m_err_110)
            );
        }
    }
    if let Some(p) = by("paper") {
        if within(p.m_err_110, 0.05) {
            let _ = write!(
                s,
                "The paper's law found the mass too ({:.1} % off at 110 s). ",
                off(p.m_err_110)
            );
        } else {
            let _ = write!(
                s,
                "The paper's laws (12)–(13) only reduce the tracking error: its m̂ was {:.0} % off at 110 s. ",
                off(p.m_err_110)
            );
        }
    }
    if let Some(f) = by("fixed") {
        let (b, a) = (1e3 * f.rms_before_m, 1e3 * f.rms_after_m);
        if a > 1.25 * b {
            let _ = write!(
                s,
                "The payload matters here: it raised the fixed-gain robot's RMS error from {b:.2} to {a:.2} mm. "
            );
        } else if a < 0.8 * b {
            let _ = write!(
                s,
                "The payload lowered the fixed-gain robot's RMS error, from {b:.2} to {a:.2} mm. "
            );
        } else {
            let _ = write!(
                s,
                "The payload made no measurable difference to tracking (the fixed-gain robot's RMS error went from {b:.2} to {a:.2} mm), so this run cannot show adaptation to it. "
            );
        }
    }
    if let (Some(c), Some(p)) = (by("composite"), by("paper")) {
        let (x, y) = (1e3 * c.rms_after_m, 1e3 * p.rms_after_m);
        let word = if x < 0.9 * y {
            "better than"
        } else if x > 1.1 * y {
            "worse than"
        } else {
            "about as well as"
        };
        let _ = write!(
            s,
            "After the payload the composite law tracked {word} the paper's ({x:.3} mm RMS against {y:.3} mm)."
        );
    }
    s.push('\n');
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fig(name: &str, m50: Option<f64>, m110: Option<f64>, before: f64, after: f64) -> Figures {
        Figures {
            name: name.into(),
            m_err_50: m50,
            j_err_50: m50,
            m_err_110: m110,
            rms_before_m: before,
            rms_after_m: after,
        }
    }

    #[test]
    fn the_reading_says_when_the_payload_made_no_difference() {
        let figs = [
            fig("composite", Some(0.01), Some(0.02), 0.0010, 0.0010),
            fig("paper", Some(-0.4), Some(-0.6), 0.0020, 0.0021),
            fig("fixed", None, None, 0.0030, 0.0031),
        ];
        let text = reading("analytic", &figs);
        assert!(text.contains("made no measurable difference"), "{text}");
        assert!(!text.contains("matters here"), "{text}");
        assert!(
            text.contains("met its targets by 50 s") && text.contains("m̂ 1.0 % and Ĵ 1.0 % off"),
            "{text}"
        );
        assert!(text.contains("only reduce the tracking error"), "{text}");
    }

    #[test]
    fn the_reading_says_when_the_payload_matters_and_who_missed_it() {
        let figs = [
            fig("composite", Some(0.2), Some(0.3), 0.0010, 0.0012),
            fig("paper", Some(-0.4), Some(0.01), 0.0020, 0.0030),
            fig("fixed", None, None, 0.0030, 0.0090),
        ];
        let text = reading("contact", &figs);
        assert!(text.contains("matters here"), "{text}");
        assert!(text.contains("missed its targets at 50 s"), "{text}");
        assert!(text.contains("still 30.0 % off"), "{text}");
        assert!(text.contains("found the mass too"), "{text}");
        assert!(text.contains("better than"), "{text}");
    }
}
