//! C² paths through a list of poses, timed to respect speed and acceleration limits.
//!
//! Each segment is a quintic Hermite polynomial in time per coordinate (x, y, unwrapped θ), so position,
//! velocity and acceleration are continuous at every knot. Interior knots get the velocity and
//! acceleration of the parabola through their neighbours; the ends are at rest. The knot times are
//! then scaled by one factor k: with rest at both ends the whole path is z(t/k) exactly, so speeds scale
//! by 1/k and accelerations by 1/k², and one k makes the tightest limit just active.

use crate::reference::RefSample;
use crate::robot::{Vec3, wrap_angle};

/// Speed and acceleration limits of a path (SI units).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Limits {
    /// Largest translational speed |ṗ| (m/s).
    pub speed_mps: f64,
    /// Largest translational acceleration |p̈| (m/s²).
    pub accel_mps2: f64,
    /// Largest turn rate |θ̇| (rad/s).
    pub turn_rate_rad_s: f64,
    /// Largest angular acceleration |θ̈| (rad/s²).
    pub turn_accel_rad_s2: f64,
}

impl Default for Limits {
    /// Limits the 35 kg, ±24 V paper robot can follow in any direction while turning, against 5 N of
    /// Coulomb friction per wheel, without saturating (measured on paper-stabilize).
    fn default() -> Self {
        Limits {
            speed_mps: 0.15,
            accel_mps2: 0.2,
            turn_rate_rad_s: 0.4,
            turn_accel_rad_s2: 0.4,
        }
    }
}

/// Why a path could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PathError {
    /// Fewer than two poses (how many there were).
    #[error("a path needs at least two poses, got {0}")]
    TooFewPoses(usize),
    /// A pose with a NaN or infinite coordinate (its index).
    #[error("pose {0} of the path is not finite")]
    NonFinitePose(usize),
    /// A speed or acceleration limit that is not finite and positive (its name).
    #[error("path limit `{0}` must be a finite number > 0")]
    BadLimit(&'static str),
}

/// A C² path through poses, starting at rest at `start_s` and ending at rest.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Path {
    /// Absolute knot times (s), one more than the segments.
    knot_t_s: Vec<f64>,
    /// Per segment and coordinate, the coefficients c₀…c₅ of the quintic in s = (t − t_k)/T_k.
    coeffs: Vec<[[f64; 6]; 3]>,
    /// Knot poses with unwrapped heading.
    poses: Vec<Vec3>,
}

const SAMPLES_PER_SEGMENT: usize = 200;

impl Path {
    /// A path through `poses` starting at `start_s`. Headings take the shorter turn between poses.
    pub fn through(poses: &[Vec3], limits: Limits, start_s: f64) -> Result<Path, PathError> {
        if poses.len() < 2 {
            return Err(PathError::TooFewPoses(poses.len()));
        }
        if let Some(i) = poses.iter().position(|p| !p.iter().all(|v| v.is_finite())) {
            return Err(PathError::NonFinitePose(i));
        }
        for (name, v) in [
            ("speed_mps", limits.speed_mps),
            ("accel_mps2", limits.accel_mps2),
            ("turn_rate_rad_s", limits.turn_rate_rad_s),
            ("turn_accel_rad_s2", limits.turn_accel_rad_s2),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(PathError::BadLimit(name));
            }
        }
        let mut unwrapped = poses.to_vec();
        for i in 1..unwrapped.len() {
            unwrapped[i][2] = unwrapped[i - 1][2] + wrap_angle(poses[i][2] - unwrapped[i - 1][2]);
        }
        // First guess of the segment durations; only their ratios matter after scaling.
        let base: Vec<f64> = unwrapped
            .windows(2)
            .map(|w| {
                let d = (w[1].xy() - w[0].xy()).norm();
                let a = (w[1][2] - w[0][2]).abs();
                (d / limits.speed_mps)
                    .max((d / limits.accel_mps2).sqrt())
                    .max(a / limits.turn_rate_rad_s)
                    .max((a / limits.turn_accel_rad_s2).sqrt())
                    .max(1e-6)
            })
            .collect();
        let trial = Self::build(&unwrapped, &base, start_s);
        let (v, a, w, dw) = trial.peaks();
        let k = (v / limits.speed_mps)
            .max((a / limits.accel_mps2).sqrt())
            .max(w / limits.turn_rate_rad_s)
            .max((dw / limits.turn_accel_rad_s2).sqrt());
        if k <= 0.0 {
            return Ok(trial); // all poses equal: nothing moves
        }
        // The peaks are sampled, so leave a little margin for the true peak between samples.
        let k = k * 1.002;
        let durations: Vec<f64> = base.iter().map(|t| t * k).collect();
        Ok(Self::build(&unwrapped, &durations, start_s))
    }

    /// A goal from `from` to `to` in the least time the limits allow with a C² reference: along
    /// the straight line in (x, y, θ) (θ the shorter turn), speeding up, cruising at the limit and
    /// braking, each ramp a smoothstep in speed (its peak acceleration 1.5× the mean). The
    /// rest-to-rest quintic of [`Path::through`] spends little time near its peak speed: it takes
    /// 1.875·d/v, against d/v + v/a here (2.4 m at 0.15 m/s and 0.2 m/s²: 30 s against 16.8 s).
    pub fn cruise(from: Vec3, to: Vec3, limits: Limits, start_s: f64) -> Result<Path, PathError> {
        // The checks of `through`, and the pose pair unwrapped.
        let check = Self::through(&[from, to], limits, start_s)?;
        let (p0, p1) = (check.start_pose(), check.end_pose());
        let delta = p1 - p0;
        let (d, a) = (delta.xy().norm(), delta[2].abs());
        if d == 0.0 && a == 0.0 {
            return Ok(check);
        }
        // s ∈ [0, 1] along the line: its top rate and the time a ramp takes per unit of rate.
        let rate = (limits.speed_mps / d).min(limits.turn_rate_rad_s / a);
        let ramp_per_rate = 1.5 * (d / limits.accel_mps2).max(a / limits.turn_accel_rad_s2);
        // Each ramp covers rate·t_ramp/2 of s; without room to cruise, the top rate is lower.
        let rate = rate.min((1.0 / ramp_per_rate).sqrt());
        let ramp_s = ramp_per_rate * rate;
        let ramp_share = 0.5 * rate * ramp_s;
        let cruise_s = (1.0 - 2.0 * ramp_share) / rate;
        let at = |share: f64| p0 + delta * share;
        let v = delta * rate;
        let mut knots = vec![(p0, Vec3::zeros(), 0.0), (at(ramp_share), v, ramp_s)];
        if cruise_s > 1e-9 {
            knots.push((at(1.0 - ramp_share), v, cruise_s));
        }
        knots.push((p1, Vec3::zeros(), ramp_s));
        let poses: Vec<Vec3> = knots.iter().map(|k| k.0).collect();
        let vel: Vec<Vec3> = knots.iter().map(|k| k.1).collect();
        let durations: Vec<f64> = knots[1..].iter().map(|k| k.2).collect();
        let acc = vec![Vec3::zeros(); poses.len()];
        Ok(Self::build_with(&poses, &vel, &acc, &durations, start_s))
    }

    fn build(poses: &[Vec3], durations: &[f64], start_s: f64) -> Path {
        let n = poses.len();
        let chord: Vec<Vec3> = (0..n - 1)
            .map(|i| (poses[i + 1] - poses[i]) / durations[i])
            .collect();
        let mut vel = vec![Vec3::zeros(); n];
        let mut acc = vec![Vec3::zeros(); n];
        for i in 1..n - 1 {
            let (t0, t1) = (durations[i - 1], durations[i]);
            vel[i] = (chord[i - 1] * t1 + chord[i] * t0) / (t0 + t1);
            acc[i] = (chord[i] - chord[i - 1]) * (2.0 / (t0 + t1));
        }
        Self::build_with(poses, &vel, &acc, durations, start_s)
    }

    /// Quintic Hermite segments through `poses` with these knot velocities and accelerations.
    fn build_with(
        poses: &[Vec3],
        vel: &[Vec3],
        acc: &[Vec3],
        durations: &[f64],
        start_s: f64,
    ) -> Path {
        let n = poses.len();
        let mut knot_t_s = Vec::with_capacity(n);
        knot_t_s.push(start_s);
        let mut coeffs = Vec::with_capacity(n - 1);
        for i in 0..n - 1 {
            let t = durations[i];
            knot_t_s.push(knot_t_s[i] + t);
            let mut seg = [[0.0; 6]; 3];
            for (k, c) in seg.iter_mut().enumerate() {
                let (p0, v0, a0) = (poses[i][k], vel[i][k] * t, acc[i][k] * t * t);
                let (p1, v1, a1) = (poses[i + 1][k], vel[i + 1][k] * t, acc[i + 1][k] * t * t);
                let c2 = 0.5 * a0;
                let d = p1 - p0 - v0 - c2;
                let dv = v1 - v0 - 2.0 * c2;
                let da = a1 - 2.0 * c2;
                *c = [
                    p0,
                    v0,
                    c2,
                    10.0 * d - 4.0 * dv + 0.5 * da,
                    -15.0 * d + 7.0 * dv - da,
                    6.0 * d - 3.0 * dv + 0.5 * da,
                ];
            }
            coeffs.push(seg);
        }
        Path {
            knot_t_s,
            coeffs,
            poses: poses.to_vec(),
        }
    }

    /// Sampled peaks of |ṗ|, |p̈|, |θ̇|, |θ̈|.
    fn peaks(&self) -> (f64, f64, f64, f64) {
        let mut peak = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
        for seg in 0..self.coeffs.len() {
            let (t0, t1) = (self.knot_t_s[seg], self.knot_t_s[seg + 1]);
            for j in 0..=SAMPLES_PER_SEGMENT {
                let s = self.eval(seg, t0 + (t1 - t0) * j as f64 / SAMPLES_PER_SEGMENT as f64);
                peak.0 = peak.0.max(s.dz.xy().norm());
                peak.1 = peak.1.max(s.ddz.xy().norm());
                peak.2 = peak.2.max(s.dz[2].abs());
                peak.3 = peak.3.max(s.ddz[2].abs());
            }
        }
        peak
    }

    fn eval(&self, seg: usize, t_s: f64) -> RefSample {
        let t0 = self.knot_t_s[seg];
        let dur = self.knot_t_s[seg + 1] - t0;
        let s = ((t_s - t0) / dur).clamp(0.0, 1.0);
        let mut out = RefSample::hold(Vec3::zeros());
        for (k, c) in self.coeffs[seg].iter().enumerate() {
            let p = c[0] + s * (c[1] + s * (c[2] + s * (c[3] + s * (c[4] + s * c[5]))));
            let dp = c[1] + s * (2.0 * c[2] + s * (3.0 * c[3] + s * (4.0 * c[4] + s * 5.0 * c[5])));
            let ddp = 2.0 * c[2] + s * (6.0 * c[3] + s * (12.0 * c[4] + s * 20.0 * c[5]));
            out.z[k] = p;
            out.dz[k] = dp / dur;
            out.ddz[k] = ddp / (dur * dur);
        }
        out
    }

    /// (Z_r, Ż_r, Z̈_r) at `t_s`: the first pose before the start, the last after the end.
    pub fn sample(&self, t_s: f64) -> RefSample {
        let last = self.knot_t_s.len() - 1;
        if t_s <= self.knot_t_s[0] {
            return RefSample::hold(self.poses[0]);
        }
        if t_s >= self.knot_t_s[last] {
            return RefSample::hold(self.poses[last]);
        }
        let seg = self
            .knot_t_s
            .partition_point(|&k| k <= t_s)
            .saturating_sub(1)
            .min(last - 1);
        self.eval(seg, t_s)
    }

    /// When the path starts (s).
    pub fn start_s(&self) -> f64 {
        self.knot_t_s[0]
    }

    /// When the path arrives at its last pose (s).
    pub fn end_s(&self) -> f64 {
        self.knot_t_s[self.knot_t_s.len() - 1]
    }

    /// The last pose (heading unwrapped from the first pose's).
    pub fn end_pose(&self) -> Vec3 {
        self.poses[self.poses.len() - 1]
    }

    /// The first pose.
    pub fn start_pose(&self) -> Vec3 {
        self.poses[0]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn poses() -> Vec<Vec3> {
        vec![
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(1.0, 0.5, 1.0),
            Vec3::new(1.5, -0.5, -2.5),
            Vec3::new(0.0, -1.0, 3.0),
        ]
    }

    /// A long goal cruises at its speed limit, meets every limit, and takes d/v + v/a.
    #[test]
    fn a_cruise_goal_meets_its_limits_in_about_d_over_v_plus_v_over_a() {
        let limits = Limits {
            speed_mps: 0.25,
            accel_mps2: 0.3,
            turn_rate_rad_s: 0.8,
            turn_accel_rad_s2: 1.0,
        };
        let (from, to) = (Vec3::new(0.2, -0.1, 0.3), Vec3::new(2.6, 0.5, 1.0));
        let p = Path::cruise(from, to, limits, 1.0).unwrap();
        let d = (to - from).xy().norm();
        let (v, a, w, dw) = p.peaks();
        assert!(v <= 0.25 + 1e-9 && v > 0.2499, "{v}");
        assert!(
            a <= 0.3 + 1e-9 && w <= 0.8 + 1e-9 && dw <= 1.0 + 1e-9,
            "{a} {w} {dw}"
        );
        let t = p.end_s() - 1.0;
        let ideal = d / 0.25 + 0.25 / 0.3;
        assert!(t >= ideal && t < ideal * 1.3, "{t} s against {ideal} s");
        assert!((p.sample(p.end_s()).z - to).norm() < 1e-12);
        assert_eq!(p.sample(1.0).dz, Vec3::zeros());
        // C²: no jump in the acceleration at the knots.
        for &k in &p.knot_t_s[1..p.knot_t_s.len() - 1] {
            let (l, r) = (p.sample(k - 1e-7), p.sample(k + 1e-7));
            assert!((l.ddz - r.ddz).norm() < 1e-4, "{:?} {:?}", l.ddz, r.ddz);
        }
        // A short goal has no room to cruise and stays within the limits too.
        let short = Path::cruise(from, from + Vec3::new(0.05, 0.0, 0.0), limits, 0.0).unwrap();
        let (v, a, _, _) = short.peaks();
        assert!(v < 0.25 && a <= 0.3 + 1e-9, "{v} {a}");
    }

    #[test]
    fn path_passes_through_every_pose_at_its_knot() {
        let p = Path::through(&poses(), Limits::default(), 2.0).unwrap();
        for (i, want) in poses().iter().enumerate() {
            let got = p.sample(p.knot_t_s[i]).z;
            assert!(
                (got.xy() - want.xy()).norm() < 1e-9,
                "pose {i}: {got:?} vs {want:?}"
            );
            assert!(wrap_angle(got[2] - want[2]).abs() < 1e-9);
        }
        assert_eq!(p.sample(0.0), RefSample::hold(poses()[0]));
        assert_eq!(p.start_s(), 2.0);
    }

    #[test]
    fn path_is_c2_across_knots() {
        let p = Path::through(&poses(), Limits::default(), 0.0).unwrap();
        for &tk in &p.knot_t_s {
            let (a, b) = (p.sample(tk - 1e-9), p.sample(tk + 1e-9));
            assert!((a.z - b.z).norm() < 1e-6);
            assert!(
                (a.dz - b.dz).norm() < 1e-6,
                "velocity jumps at {tk}: {:?} {:?}",
                a.dz,
                b.dz
            );
            assert!(
                (a.ddz - b.ddz).norm() < 1e-5,
                "acceleration jumps at {tk}: {:?} {:?}",
                a.ddz,
                b.ddz
            );
        }
    }

    #[test]
    fn path_respects_limits_and_makes_one_active() {
        let lim = Limits {
            speed_mps: 0.25,
            accel_mps2: 0.2,
            turn_rate_rad_s: 0.5,
            turn_accel_rad_s2: 0.4,
        };
        let p = Path::through(&poses(), lim, 0.0).unwrap();
        let (mut v, mut a, mut w, mut dw) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
        let mut t = -1.0;
        while t < p.end_s() + 1.0 {
            let s = p.sample(t);
            v = v.max(s.dz.xy().norm());
            a = a.max(s.ddz.xy().norm());
            w = w.max(s.dz[2].abs());
            dw = dw.max(s.ddz[2].abs());
            t += 1e-3;
        }
        assert!(
            v <= lim.speed_mps
                && a <= lim.accel_mps2
                && w <= lim.turn_rate_rad_s
                && dw <= lim.turn_accel_rad_s2
        );
        let tight = [
            v / lim.speed_mps,
            a / lim.accel_mps2,
            w / lim.turn_rate_rad_s,
            dw / lim.turn_accel_rad_s2,
        ];
        assert!(
            tight.iter().any(|r| *r > 0.99),
            "no limit is active: {tight:?}"
        );
    }

    #[test]
    fn two_pose_path_is_a_straight_segment() {
        let p = Path::through(
            &[Vec3::zeros(), Vec3::new(0.6, 0.8, 1.0)],
            Limits::default(),
            0.0,
        )
        .unwrap();
        let mut t = 0.0;
        while t < p.end_s() {
            let z = p.sample(t).z;
            assert!((z.x * 0.8 - z.y * 0.6).abs() < 1e-12);
            t += 0.05;
        }
    }

    #[test]
    fn heading_takes_the_short_way_round() {
        let p = Path::through(
            &[Vec3::new(0.0, 0.0, 3.0), Vec3::new(0.0, 0.0, -3.0)],
            Limits::default(),
            0.0,
        )
        .unwrap();
        assert!((p.end_pose()[2] - (3.0 + (2.0 * std::f64::consts::PI - 6.0))).abs() < 1e-12);
    }

    #[test]
    fn path_rejects_fewer_than_two_poses() {
        assert_eq!(
            Path::through(&[Vec3::zeros()], Limits::default(), 0.0),
            Err(PathError::TooFewPoses(1))
        );
    }
}
