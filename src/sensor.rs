//! What a controller sees of its robot: the ground truth, or the pose dead-reckoned from wheel
//! encoders (§4.1: 300 pulses per revolution, read by HCTL-2020 quadrature counters) through P⁻¹.
//!
//! Pure bookkeeping on hub angles; it knows nothing of plants beyond the angles they report.

use crate::plant::RobotState;
use crate::robot::{Vec3, p_inverse};
use std::collections::VecDeque;
use std::f64::consts::TAU;

/// How a robot senses itself.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub enum Sensor {
    /// The plant's true pose and twist.
    Truth,
    /// Dead reckoning from wheel encoders.
    Encoders(Odometry),
}

impl Sensor {
    /// What the controller sees at `t_s`, given the true state and the hub angles.
    pub fn sense(
        &mut self,
        t_s: f64,
        truth: &RobotState,
        wheel_angles_rad: [f64; 3],
    ) -> RobotState {
        match self {
            Sensor::Truth => *truth,
            Sensor::Encoders(o) => o.update(t_s, wheel_angles_rad),
        }
    }
}

/// Encoder dead reckoning: counts → rim displacements Δs → ΔZ = P⁻¹(θ_mid)·Δs, and the twist as
/// the pose change over a sliding window (a count is 0.3 mm of rim at 1200 counts per turn, so a
/// single 1 ms difference would be 0.3 m/s of noise).
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct Odometry {
    rad_per_count: f64,
    wheel_radius_m: f64,
    base_radius_m: f64,
    window_s: f64,
    last_counts: Option<[i64; 3]>,
    pose: Vec3,
    history: VecDeque<(f64, Vec3)>,
}

impl Odometry {
    /// One count of these encoders (rad of hub).
    pub fn rad_per_count(&self) -> f64 {
        self.rad_per_count
    }

    /// `counts_per_rev` counts per hub revolution (pulses × 4 with quadrature decoding), starting from
    /// the known pose `start`.
    pub fn new(
        counts_per_rev: u32,
        wheel_radius_m: f64,
        base_radius_m: f64,
        window_s: f64,
        start: Vec3,
    ) -> Self {
        Odometry {
            rad_per_count: TAU / f64::from(counts_per_rev.max(1)),
            wheel_radius_m,
            base_radius_m,
            window_s,
            last_counts: None,
            pose: start,
            history: VecDeque::new(),
        }
    }

    /// Reads the counters and returns the dead-reckoned pose and windowed twist.
    pub fn update(&mut self, t_s: f64, wheel_angles_rad: [f64; 3]) -> RobotState {
        let counts = wheel_angles_rad.map(|a| (a / self.rad_per_count).floor() as i64);
        if let Some(last) = self.last_counts {
            let ds =
                Vec3::from([0, 1, 2].map(|i| {
                    (counts[i] - last[i]) as f64 * self.rad_per_count * self.wheel_radius_m
                }));
            // The heading change needs no heading (the third row of P⁻¹ is 1/(3L) each); use the
            // mid-step heading for the translation.
            let dtheta = ds.sum() / (3.0 * self.base_radius_m);
            self.pose += p_inverse(self.pose.z + 0.5 * dtheta, self.base_radius_m) * ds;
        }
        self.last_counts = Some(counts);
        self.history.push_back((t_s, self.pose));
        while self.history.len() > 2
            && self
                .history
                .front()
                .is_some_and(|(t, _)| t_s - t > self.window_s)
        {
            self.history.pop_front();
        }
        let twist = match self.history.front() {
            Some((t0, p0)) if t_s > *t0 => (self.pose - p0) / (t_s - t0),
            _ => Vec3::zeros(),
        };
        RobotState {
            pose: self.pose,
            twist,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::{RobotParams, p_matrix};

    #[test]
    fn odometry_follows_a_turning_drive_to_within_the_count_resolution() {
        let p = RobotParams::PAPER;
        let (l, r) = (p.base_radius_m, p.wheel_radius_m);
        let mut odo = Odometry::new(1200, r, l, 0.02, Vec3::zeros());
        // Integrate a known twist in the world frame and the hub angles it turns the wheels by.
        let twist = Vec3::new(0.1, -0.05, 0.3);
        let (mut pose, mut angles, dt) = (Vec3::zeros(), [0.0; 3], 1e-3);
        let mut est = RobotState::default();
        for n in 0..5000 {
            let mid = pose.z + 0.5 * twist.z * dt;
            let v = p_matrix(mid, l) * twist * dt / r;
            for (a, d) in angles.iter_mut().zip(v.iter()) {
                *a += d;
            }
            pose += twist * dt;
            est = odo.update((n + 1) as f64 * dt, angles);
        }
        let step = TAU / 1200.0 * r;
        assert!(
            (est.pose.xy() - pose.xy()).norm() < 3.0 * step,
            "{est:?} vs {pose:?}"
        );
        assert!((est.pose.z - pose.z).abs() < 3.0 * step / l);
        // The windowed twist is off by at most a couple of counts over the 20 ms window.
        let (lin, ang) = (2.0 * step / 0.02, 2.0 * step / (l * 0.02));
        assert!(
            (est.twist.xy() - twist.xy()).norm() < lin && (est.twist.z - twist.z).abs() < ang,
            "{:?}",
            est.twist
        );
    }
}
