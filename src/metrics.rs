//! Per-robot figures of a run, accumulated online tick by tick (no telemetry needs to be kept):
//! RMS position error (whole run, last half, after the robot's first event), final errors, settling
//! time, voltage effort and saturation, straightness of pose-goal paths, final estimates.

use serde::Serialize;

/// Position band of the settling time (m).
pub const SETTLE_POSITION_M: f64 = 0.01;
/// Heading band of the settling time (rad): 1°.
pub const SETTLE_HEADING_RAD: f64 = std::f64::consts::PI / 180.0;

/// Accumulates one robot's figures.
#[derive(Debug, Clone, Default, serde::Serialize, serde::Deserialize)]
pub struct Accumulator {
    half_s: f64,
    event_s: Option<f64>,
    sum_sq: f64,
    n: u64,
    sum_sq_half: f64,
    n_half: u64,
    sum_sq_after: f64,
    n_after: u64,
    settle_since: Option<f64>,
    max_dev_m: Option<f64>,
    max_applied_v: f64,
    max_requested_v: f64,
    over_ticks: u64,
    control_ticks: u64,
    final_pos_m: f64,
    final_heading_rad: f64,
    /// Chassis height samples (Welford's running mean and sum of squared deviations).
    height_n: u64,
    height_mean_m: f64,
    height_m2: f64,
}

impl Accumulator {
    /// `duration_s` splits the run in halves; `first_event_s` starts the after-event window.
    pub fn new(duration_s: f64, first_event_s: Option<f64>) -> Self {
        Self {
            half_s: 0.5 * duration_s,
            event_s: first_event_s,
            ..Default::default()
        }
    }

    /// One sample of the tracking error: position error norm (m), wrapped heading error (rad),
    /// the error that settling is judged on (to the goal for pose goals, else the same),
    /// and the sideways deviation from the start–goal segment (m) for pose goals.
    pub fn observe(
        &mut self,
        t_s: f64,
        pos_err_m: f64,
        heading_err_rad: f64,
        settle_err: (f64, f64),
        deviation_m: Option<f64>,
    ) {
        let sq = pos_err_m * pos_err_m;
        self.sum_sq += sq;
        self.n += 1;
        if t_s >= self.half_s {
            self.sum_sq_half += sq;
            self.n_half += 1;
        }
        if self.event_s.is_some_and(|e| t_s >= e) {
            self.sum_sq_after += sq;
            self.n_after += 1;
        }
        let inside = settle_err.0 <= SETTLE_POSITION_M && settle_err.1.abs() <= SETTLE_HEADING_RAD;
        if !inside {
            self.settle_since = None;
        } else if self.settle_since.is_none() {
            self.settle_since = Some(t_s);
        }
        if let Some(d) = deviation_m {
            self.max_dev_m = Some(self.max_dev_m.map_or(d, |m| m.max(d)));
        }
        self.final_pos_m = pos_err_m;
        self.final_heading_rad = heading_err_rad;
    }

    /// One sample of the chassis height above the ground (m).
    pub fn observe_height(&mut self, z_m: f64) {
        self.height_n += 1;
        let d = z_m - self.height_mean_m;
        self.height_mean_m += d / self.height_n as f64;
        self.height_m2 += d * (z_m - self.height_mean_m);
    }

    /// One control tick's voltages.
    pub fn observe_control(
        &mut self,
        applied_v: &[f64; 3],
        requested_v: &[f64; 3],
        over_limit: bool,
    ) {
        self.control_ticks += 1;
        self.over_ticks += u64::from(over_limit);
        for (a, r) in applied_v.iter().zip(requested_v) {
            self.max_applied_v = self.max_applied_v.max(a.abs());
            self.max_requested_v = self.max_requested_v.max(r.abs());
        }
    }

    /// The figures so far.
    pub fn figures(&self) -> Figures {
        let rms = |s: f64, n: u64| if n == 0 { 0.0 } else { (s / n as f64).sqrt() };
        Figures {
            rms_position_error_m: rms(self.sum_sq, self.n),
            rms_position_error_last_half_m: rms(self.sum_sq_half, self.n_half),
            rms_position_error_after_event_m: self
                .event_s
                .map(|_| rms(self.sum_sq_after, self.n_after)),
            final_position_error_m: self.final_pos_m,
            final_heading_error_rad: self.final_heading_rad,
            settling_time_s: self.settle_since,
            max_abs_voltage_v: self.max_applied_v,
            max_requested_voltage_v: self.max_requested_v,
            saturated_fraction: if self.control_ticks == 0 {
                0.0
            } else {
                self.over_ticks as f64 / self.control_ticks as f64
            },
            max_path_deviation_m: self.max_dev_m,
            mean_chassis_height_m: (self.height_n > 0).then_some(self.height_mean_m),
            chassis_height_std_m: (self.height_n > 0)
                .then(|| (self.height_m2 / self.height_n as f64).sqrt()),
        }
    }
}

/// The figures of one robot (the summary adds its name and estimates).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct Figures {
    /// RMS of the position error ‖(x, y) − (x_r, y_r)‖ to the reference over the whole run (m).
    pub rms_position_error_m: f64,
    /// RMS of the position error over the run's last half (m).
    pub rms_position_error_last_half_m: f64,
    /// RMS from the robot's first event (a payload, a friction change, a new goal) to the end; null without events.
    pub rms_position_error_after_event_m: Option<f64>,
    /// Position error at the last sample (m).
    pub final_position_error_m: f64,
    /// Heading error at the last sample, wrapped (rad).
    pub final_heading_error_rad: f64,
    /// From when the error entered 1 cm and 1° for good (the error to the goal for pose goals, to the
    /// reference otherwise); null if it never stayed.
    pub settling_time_s: Option<f64>,
    /// Largest voltage applied to any wheel, in magnitude (V).
    pub max_abs_voltage_v: f64,
    /// Largest voltage the law requested for any wheel before saturation, in magnitude (V).
    pub max_requested_voltage_v: f64,
    /// Share of control ticks whose request exceeded the voltage limit.
    pub saturated_fraction: f64,
    /// Largest distance from the start–goal segment; null unless the reference is a pose goal.
    pub max_path_deviation_m: Option<f64>,
    /// Mean and standard deviation of the chassis centre's height (m); null on the analytic plant.
    pub mean_chassis_height_m: Option<f64>,
    /// Standard deviation of the chassis centre's height (m); null on the analytic plant.
    pub chassis_height_std_m: Option<f64>,
}

/// Distance from `p` to the segment a–b (m).
pub fn distance_to_segment(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let len2 = dx * dx + dy * dy;
    let s = if len2 > 0.0 {
        (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let (qx, qy) = (a[0] + s * dx - p[0], a[1] + s * dy - p[1]);
    (qx * qx + qy * qy).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn settling_time_is_the_last_entry_into_the_band() {
        let mut a = Accumulator::new(10.0, None);
        for (t, e) in [
            (0.0, 0.5),
            (1.0, 0.005),
            (2.0, 0.02),
            (3.0, 0.004),
            (4.0, 0.001),
        ] {
            a.observe(t, e, 0.0, (e, 0.0), None);
        }
        assert_eq!(a.figures().settling_time_s, Some(3.0));
        a.observe(5.0, 0.0, 0.1, (0.0, 0.1), None); // heading leaves the band
        assert_eq!(a.figures().settling_time_s, None);
    }

    #[test]
    fn rms_windows_split_at_half_and_at_the_event() {
        let mut a = Accumulator::new(4.0, Some(3.0));
        for (t, e) in [(0.0, 4.0), (1.0, 4.0), (2.0, 1.0), (3.0, 1.0)] {
            a.observe(t, e, 0.0, (e, 0.0), None);
        }
        let f = a.figures();
        assert!((f.rms_position_error_m - (34.0f64 / 4.0).sqrt()).abs() < 1e-12);
        assert_eq!(f.rms_position_error_last_half_m, 1.0);
        assert_eq!(f.rms_position_error_after_event_m, Some(1.0));
    }

    #[test]
    fn segment_distance_is_perpendicular_inside_and_to_the_end_outside() {
        assert_eq!(distance_to_segment([0.5, 0.2], [0.0, 0.0], [1.0, 0.0]), 0.2);
        assert!((distance_to_segment([2.0, 0.0], [0.0, 0.0], [1.0, 0.0]) - 1.0).abs() < 1e-12);
    }
}

/// The summary of a run (`summary.json`; other tools read these keys).
#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    /// The scene's display name.
    pub scene: String,
    /// The plant the run was on ("analytic", "rapier").
    pub plant: String,
    /// Simulated time at the end (s).
    pub sim_time_s: f64,
    /// Plant steps taken.
    pub steps: u64,
    /// Wall-clock time of the run (s), as the caller measured it.
    pub wall_time_s: f64,
    /// The scene's seed.
    pub seed: u64,
    /// Plant integration step (s).
    pub dt_s: f64,
    /// Controller rate (Hz).
    pub control_rate_hz: f64,
    /// One line per robot, in the scene's order.
    pub robots: Vec<RobotSummary>,
}

/// One robot's line of the summary.
#[derive(Debug, Clone, Serialize)]
pub struct RobotSummary {
    /// The robot's name.
    pub name: String,
    /// The controller's kind ("adaptive", "fixed", "script", ...).
    pub controller: String,
    /// The robot's figures, flattened into this line.
    #[serde(flatten)]
    pub figures: Figures,
    /// Final estimates; null for controllers without any.
    pub m_hat: Option<f64>,
    /// Final Ĵ (kg·m²).
    pub j_hat: Option<f64>,
    /// Final k̂ (N).
    pub k_hat: Option<f64>,
    /// The true mass and inertia at the end (after any payload events).
    pub mass_kg: f64,
    /// The true inertia J at the end (kg·m²).
    pub inertia_kg_m2: f64,
}
