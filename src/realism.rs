//! Seeded imperfections between a controller and its robot, each off unless a scene asks for it:
//! encoder noise and missed counts, a pose sensor's noise and latency, actuation latency, PWM
//! quantisation of the voltages, battery sag, and friction drawn per robot from a stated range.
//! Every random draw comes from the scene's `seed` (and the robot's index), so a seed gives the same
//! telemetry bit for bit, and a sweep's runs (seed + run) differ.
//!
//! Sits between the plant and the controller; knows neither (it sees states, angles and volts).

use crate::plant::RobotState;
use crate::robot::Vec3;
use serde::{Deserialize, Serialize};
use std::collections::VecDeque;

/// `realism:` of a robot in a scene. Every field's default is "off".
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct RealismSpec {
    /// Gaussian noise on each encoder reading (standard deviation, counts).
    pub encoder_noise_counts: f64,
    /// Chance that an encoder misses each count its hub passes (0..1).
    pub missed_count_chance: f64,
    /// Gaussian noise on the sensed position (m) and heading (rad), and on the sensed twist
    /// (m/s, rad/s): a pose sensor (motion capture, lidar localisation) or an IMU's drift.
    pub pose_noise_m: f64,
    /// Gaussian noise on the sensed heading (standard deviation, rad).
    pub heading_noise_rad: f64,
    /// Gaussian noise on each of the sensed ẋ, ẏ (standard deviation, m/s).
    pub twist_noise_mps: f64,
    /// Gaussian noise on the sensed turn rate θ̇ (standard deviation, rad/s).
    pub turn_rate_noise_rad_s: f64,
    /// A constant bias on the sensed turn rate, as a gyro's (rad/s).
    pub gyro_bias_rad_s: f64,
    /// The sensed state is this many plant steps old (control ticks at the default rates).
    pub sensor_latency_steps: u32,
    /// The voltages reach the motors this many control ticks late.
    pub actuation_latency_ticks: u32,
    /// PWM resolution: the voltages are rounded to limit/steps (0: continuous).
    pub pwm_steps: u32,
    /// The battery loses this share of its voltage per hour of running (0..1): the motors get
    /// U·(1 − sag·t), whatever the controller asked.
    pub battery_sag_per_hour: f64,
    /// The robot's friction (F_W and F_T) is the scene's times a factor drawn uniformly from this
    /// range at the start.
    pub friction_scale: (f64, f64),
}

impl Default for RealismSpec {
    fn default() -> Self {
        Self {
            encoder_noise_counts: 0.0,
            missed_count_chance: 0.0,
            pose_noise_m: 0.0,
            heading_noise_rad: 0.0,
            twist_noise_mps: 0.0,
            turn_rate_noise_rad_s: 0.0,
            gyro_bias_rad_s: 0.0,
            sensor_latency_steps: 0,
            actuation_latency_ticks: 0,
            pwm_steps: 0,
            battery_sag_per_hour: 0.0,
            friction_scale: (1.0, 1.0),
        }
    }
}

impl RealismSpec {
    /// Whether anything is on.
    pub fn is_off(&self) -> bool {
        *self == Self::default()
    }

    /// What is wrong with the values, if anything (field, reason).
    pub fn check(&self) -> Result<(), (&'static str, String)> {
        let non_negative = [
            ("encoder_noise_counts", self.encoder_noise_counts),
            ("pose_noise_m", self.pose_noise_m),
            ("heading_noise_rad", self.heading_noise_rad),
            ("twist_noise_mps", self.twist_noise_mps),
            ("turn_rate_noise_rad_s", self.turn_rate_noise_rad_s),
        ];
        for (field, v) in non_negative {
            if !(v.is_finite() && v >= 0.0) {
                return Err((field, format!("must be a finite number ≥ 0, not {v}")));
            }
        }
        if !self.gyro_bias_rad_s.is_finite() {
            return Err(("gyro_bias_rad_s", "must be finite".into()));
        }
        for (field, v) in [
            ("missed_count_chance", self.missed_count_chance),
            ("battery_sag_per_hour", self.battery_sag_per_hour),
        ] {
            if !(0.0..=1.0).contains(&v) {
                return Err((field, format!("must lie in [0, 1], not {v}")));
            }
        }
        let (lo, hi) = self.friction_scale;
        if !(lo.is_finite() && hi.is_finite() && 0.0 <= lo && lo <= hi) {
            return Err((
                "friction_scale",
                format!("must be (lo, hi) with 0 ≤ lo ≤ hi, not ({lo}, {hi})"),
            ));
        }
        for (field, v) in [
            ("sensor_latency_steps", self.sensor_latency_steps),
            ("actuation_latency_ticks", self.actuation_latency_ticks),
        ] {
            if v > 10_000 {
                return Err((field, format!("at most 10000 ticks, not {v}")));
            }
        }
        Ok(())
    }
}

/// The random stream of robot `robot` under `seed`: independent across robots, the same each run.
pub fn rng(seed: u64, robot: usize, stream: u64) -> fastrand::Rng {
    // SplitMix-style mixing so that neighbouring seeds and robots give unrelated streams.
    let mut z = seed
        ^ (robot as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
        ^ stream.wrapping_mul(0xD1B5_4A32_D192_ED69);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    fastrand::Rng::with_seed(z ^ (z >> 31))
}

/// A standard normal draw (Box–Muller).
fn normal(rng: &mut fastrand::Rng) -> f64 {
    let u1 = rng.f64().max(f64::MIN_POSITIVE);
    let u2 = rng.f64();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// One robot's imperfections while it runs.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct Realism {
    spec: RealismSpec,
    #[serde(with = "rng_state")]
    rng: fastrand::Rng,
    /// Counts lost so far per wheel (rad), and the last true hub angles.
    lost_rad: [f64; 3],
    last_angles: Option<[f64; 3]>,
    sensed: VecDeque<RobotState>,
    commanded: VecDeque<[f64; 3]>,
}

impl Realism {
    /// None when `spec` turns nothing on (then nothing is drawn and nothing changes).
    pub fn new(spec: RealismSpec, seed: u64, robot: usize) -> Option<Self> {
        let on = RealismSpec {
            friction_scale: (1.0, 1.0),
            ..spec
        };
        (!on.is_off()).then(|| Self {
            spec,
            rng: rng(seed, robot, 1),
            lost_rad: [0.0; 3],
            last_angles: None,
            sensed: VecDeque::new(),
            commanded: VecDeque::new(),
        })
    }

    /// The friction factor of robot `robot` under `seed`, drawn from `spec.friction_scale`.
    pub fn friction_factor(spec: &RealismSpec, seed: u64, robot: usize) -> f64 {
        let (lo, hi) = spec.friction_scale;
        if lo == hi {
            return lo;
        }
        lo + (hi - lo) * rng(seed, robot, 2).f64()
    }

    /// Hub angles as the encoders read them: lost counts and reading noise (`rad_per_count` is
    /// one count of the robot's encoders).
    pub fn encoder_angles(&mut self, angles: [f64; 3], rad_per_count: f64) -> [f64; 3] {
        let s = self.spec;
        if s.encoder_noise_counts == 0.0 && s.missed_count_chance == 0.0 {
            return angles;
        }
        let last = self.last_angles.replace(angles).unwrap_or(angles);
        let mut out = angles;
        for i in 0..3 {
            // Each count the hub passed since the last reading is missed with the given chance.
            let passed = (angles[i] / rad_per_count).floor() - (last[i] / rad_per_count).floor();
            if s.missed_count_chance > 0.0 {
                for _ in 0..(passed.abs() as u64).min(1000) {
                    if self.rng.f64() < s.missed_count_chance {
                        self.lost_rad[i] -= passed.signum() * rad_per_count;
                    }
                }
            }
            out[i] += self.lost_rad[i];
            if s.encoder_noise_counts > 0.0 {
                out[i] += normal(&mut self.rng) * s.encoder_noise_counts * rad_per_count;
            }
        }
        out
    }

    /// What the controller sees of `measured` (this control tick's reading): late, noisy, biased.
    pub fn sense(&mut self, measured: RobotState) -> RobotState {
        let s = self.spec;
        self.sensed.push_back(measured);
        while self.sensed.len() > s.sensor_latency_steps as usize + 1 {
            self.sensed.pop_front();
        }
        let mut out = self.sensed.front().copied().unwrap_or(measured);
        let mut noisy = |sd: f64| {
            if sd > 0.0 {
                normal(&mut self.rng) * sd
            } else {
                0.0
            }
        };
        out.pose += Vec3::new(
            noisy(s.pose_noise_m),
            noisy(s.pose_noise_m),
            noisy(s.heading_noise_rad),
        );
        out.twist += Vec3::new(
            noisy(s.twist_noise_mps),
            noisy(s.twist_noise_mps),
            noisy(s.turn_rate_noise_rad_s) + s.gyro_bias_rad_s,
        );
        out
    }

    /// What reaches the motors of the voltages `u_v` the controller applies now at `t_s`, on a
    /// supply of `limit_v`: late, quantised, sagged.
    pub fn actuate(&mut self, u_v: [f64; 3], limit_v: f64, t_s: f64) -> [f64; 3] {
        let s = self.spec;
        self.commanded.push_back(u_v);
        while self.commanded.len() > s.actuation_latency_ticks as usize + 1 {
            self.commanded.pop_front();
        }
        let mut u = self.commanded.front().copied().unwrap_or([0.0; 3]);
        if self.commanded.len() <= s.actuation_latency_ticks as usize {
            // Nothing has arrived yet.
            u = [0.0; 3];
        }
        if s.pwm_steps > 0 && limit_v > 0.0 {
            let step = limit_v / f64::from(s.pwm_steps);
            u = u.map(|v| (v / step).round() * step);
        }
        if s.battery_sag_per_hour > 0.0 {
            let k = (1.0 - s.battery_sag_per_hour * t_s / 3600.0).max(0.0);
            u = u.map(|v| v * k);
        }
        u
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nothing_on_means_no_realism_and_no_draws() {
        assert!(Realism::new(RealismSpec::default(), 7, 0).is_none());
        assert_eq!(Realism::friction_factor(&RealismSpec::default(), 7, 0), 1.0);
    }

    #[test]
    fn latency_delays_by_whole_ticks_and_pwm_rounds_to_steps() {
        let spec = RealismSpec {
            actuation_latency_ticks: 2,
            pwm_steps: 24,
            ..RealismSpec::default()
        };
        let mut r = Realism::new(spec, 1, 0).unwrap();
        assert_eq!(r.actuate([1.2, 0.0, 0.0], 24.0, 0.0), [0.0; 3]);
        assert_eq!(r.actuate([2.0, 0.0, 0.0], 24.0, 0.001), [0.0; 3]);
        // The first command, two ticks on, rounded to the 1 V step.
        assert_eq!(r.actuate([3.0, 0.0, 0.0], 24.0, 0.002), [1.0, 0.0, 0.0]);
        assert_eq!(r.actuate([3.0, 0.0, 0.0], 24.0, 0.003), [2.0, 0.0, 0.0]);
    }

    #[test]
    fn the_same_seed_draws_the_same_noise_and_another_seed_does_not() {
        let spec = RealismSpec {
            pose_noise_m: 0.01,
            ..RealismSpec::default()
        };
        let draw = |seed| {
            let mut r = Realism::new(spec, seed, 3).unwrap();
            (0..5)
                .map(|_| r.sense(RobotState::default()).pose.x)
                .collect::<Vec<_>>()
        };
        assert_eq!(draw(5), draw(5));
        assert_ne!(draw(5), draw(6));
        let sd = {
            let mut r = Realism::new(spec, 9, 0).unwrap();
            let xs: Vec<f64> = (0..20_000)
                .map(|_| r.sense(RobotState::default()).pose.x)
                .collect();
            (xs.iter().map(|x| x * x).sum::<f64>() / xs.len() as f64).sqrt()
        };
        assert!((sd - 0.01).abs() < 0.0005, "{sd}");
    }
}

/// `serde(with)` for a seeded stream: its state, from which it goes on exactly.
pub(crate) mod rng_state {
    use serde::{Deserialize, Deserializer, Serializer};

    pub(crate) fn serialize<S: Serializer>(rng: &fastrand::Rng, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_u64(rng.get_seed())
    }

    pub(crate) fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<fastrand::Rng, D::Error> {
        Ok(fastrand::Rng::with_seed(u64::deserialize(d)?))
    }
}
