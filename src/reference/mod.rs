//! Reference trajectories: each gives (Z_r, Ż_r, Z̈_r) at time t, as control law (8) needs.
//!
//! Owns the paper's references (fixed pose, §4.3 line, §4.4 ellipse), a figure-eight, and C² paths
//! through poses with speed and acceleration limits (`path`), which also make the "smooth goal".
//! Pure functions of time once built; knows nothing of plants or controllers.

mod path;

pub use path::{Limits, Path, PathError};

use crate::fastmath::sin_cos;
use crate::robot::Vec3;
use nalgebra::Vector2;

/// One sample of a reference: pose, velocity and acceleration (SI units, heading in rad).
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct RefSample {
    /// Z_r = (x_r, y_r, θ_r) (m, m, rad).
    pub z: Vec3,
    /// Ż_r (m/s, m/s, rad/s).
    pub dz: Vec3,
    /// Z̈_r (m/s², m/s², rad/s²).
    pub ddz: Vec3,
}

impl RefSample {
    /// A pose held still.
    pub fn hold(z: Vec3) -> Self {
        Self {
            z,
            dz: Vec3::zeros(),
            ddz: Vec3::zeros(),
        }
    }
}

/// How a curve's heading is chosen.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum Heading {
    /// θ_r constant (rad), as in the paper's line and ellipse (π/2).
    Fixed(f64),
    /// θ_r follows the direction of travel plus an offset (rad). Wrapped to (−π, π].
    Tangent {
        /// Added to the direction of travel (rad).
        offset_rad: f64,
    },
}

/// A reference trajectory.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum Reference {
    /// A fixed pose: the stabilization (regulation) problem, a raw step if the robot starts elsewhere.
    Pose(Vec3),
    /// §4.3: p(t) = origin + velocity·t.
    Line {
        /// The position at t = 0 (m, world frame).
        origin_m: Vector2<f64>,
        /// The constant velocity (m/s, world frame).
        velocity_mps: Vector2<f64>,
        /// How θ_r is chosen.
        heading: Heading,
    },
    /// §4.4: p(t) = centre + (r₁·cos(φ₀ + ω t), r₂·sin(φ₀ + ω t)).
    Ellipse {
        /// The centre (m, world frame).
        center_m: Vector2<f64>,
        /// (r₁, r₂): the semi-axes along x and y (m).
        radii_m: Vector2<f64>,
        /// ω: the rate of the angle φ₀ + ω t (rad/s).
        omega_rad_s: f64,
        /// φ₀: the phase at t = 0 (rad).
        phase_rad: f64,
        /// How θ_r is chosen.
        heading: Heading,
    },
    /// Lemniscate of Gerono: p(t) = centre + (a·sin φ, (b/2)·sin 2φ), φ = φ₀ + ω t: a figure-eight
    /// of width 2a and height b.
    FigureEight {
        /// The centre (m, world frame).
        center_m: Vector2<f64>,
        /// (a, b): half the width and the full height (m).
        size_m: Vector2<f64>,
        /// ω: the rate of the angle φ₀ + ω t (rad/s).
        omega_rad_s: f64,
        /// φ₀: the phase at t = 0 (rad).
        phase_rad: f64,
        /// How θ_r is chosen.
        heading: Heading,
    },
    /// A C² path through poses with limits (also a "smooth goal": a path of two poses).
    Path(Path),
    /// Driving by hand: constant acceleration from a pose and velocity at `t0_s`, replaced as the
    /// commanded velocity changes (`Teleop::steer`). Boxed: it must not grow the enum, which the
    /// offline runs carry through every tick.
    Teleop(Box<Teleop>),
}

/// One stretch of a hand-driven reference, in world coordinates: each component accelerates at a
/// constant rate until it reaches the velocity asked, then holds that velocity. A stretch left
/// alone (no more keys, another robot selected, the run gone back to an instant mid-stretch) ends
/// at the velocity asked — at rest after a brake — rather than accelerating on.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Teleop {
    /// When the stretch starts (s).
    pub t0_s: f64,
    /// The pose at `t0_s` (m, m, rad).
    pub z0: Vec3,
    /// The velocity at `t0_s` (m/s, m/s, rad/s).
    pub v0: Vec3,
    /// The acceleration while it lasts (m/s², m/s², rad/s²).
    pub a: Vec3,
    /// How long each component accelerates after `t0_s` (s): until it has the velocity asked.
    pub accel_s: Vec3,
    /// The velocity each component holds after that: the one asked (m/s, m/s, rad/s).
    pub v1: Vec3,
}

impl Teleop {
    /// Held still at `z`.
    pub fn hold(t_s: f64, z: Vec3) -> Self {
        Self {
            t0_s: t_s,
            z0: z,
            v0: Vec3::zeros(),
            a: Vec3::zeros(),
            accel_s: Vec3::zeros(),
            v1: Vec3::zeros(),
        }
    }

    /// (Z_r, Ż_r, Z̈_r) at `t_s`; before `t0_s`, the pose and velocity at `t0_s`.
    pub fn sample(&self, t_s: f64) -> RefSample {
        let dt = (t_s - self.t0_s).max(0.0);
        let mut out = RefSample::default();
        for k in 0..3 {
            let (v0, a, t_a) = (self.v0[k], self.a[k], self.accel_s[k]);
            if dt <= t_a {
                out.z[k] = self.z0[k] + v0 * dt + a * (0.5 * dt * dt);
                out.dz[k] = v0 + a * dt;
                out.ddz[k] = a;
            } else {
                // Accelerated for t_a, then on at the velocity asked (exactly: a brake ends at
                // rest, the pose still).
                let v1 = self.v1[k];
                out.z[k] = self.z0[k] + v0 * t_a + a * (0.5 * t_a * t_a) + v1 * (dt - t_a);
                out.dz[k] = v1;
            }
        }
        out
    }

    /// The next stretch from `t_s`: accelerate towards the commanded world velocity `v_cmd`
    /// (m/s, m/s, rad/s) at most at `accel` (m/s², m/s², rad/s²), aiming to reach it within
    /// `horizon_s`, and hold it once reached.
    pub fn steer(&self, t_s: f64, v_cmd: Vec3, accel: Vec3, horizon_s: f64) -> Self {
        let now = self.sample(t_s);
        let gap = v_cmd - now.dz;
        let a = gap / horizon_s.max(1e-3);
        let a = Vec3::new(
            a.x.clamp(-accel.x, accel.x),
            a.y.clamp(-accel.y, accel.y),
            a.z.clamp(-accel.z, accel.z),
        );
        let accel_s = gap.zip_map(&a, |g, a| if a == 0.0 { 0.0 } else { (g / a).max(0.0) });
        let v1 = Vec3::from_fn(|k, _| if a[k] == 0.0 { now.dz[k] } else { v_cmd[k] });
        Self {
            t0_s: t_s,
            z0: now.z,
            v0: now.dz,
            a,
            accel_s,
            v1,
        }
    }
}

impl Reference {
    /// (Z_r, Ż_r, Z̈_r) at `t_s`.
    pub fn sample(&self, t_s: f64) -> RefSample {
        match self {
            Reference::Pose(z) => RefSample::hold(*z),
            Reference::Line {
                origin_m,
                velocity_mps,
                heading,
            } => {
                let p = origin_m + velocity_mps * t_s;
                curve_sample(
                    [p, *velocity_mps, Vector2::zeros(), Vector2::zeros()],
                    *heading,
                )
            }
            Reference::Ellipse {
                center_m,
                radii_m,
                omega_rad_s: w,
                phase_rad,
                heading,
            } => {
                let (s, c) = sin_cos(phase_rad + w * t_s);
                let (a, b) = (radii_m.x, radii_m.y);
                let w2 = w * w;
                curve_sample(
                    [
                        center_m + Vector2::new(a * c, b * s),
                        Vector2::new(-a * w * s, b * w * c),
                        Vector2::new(-a * w2 * c, -b * w2 * s),
                        Vector2::new(a * w2 * w * s, -b * w2 * w * c),
                    ],
                    *heading,
                )
            }
            Reference::FigureEight {
                center_m,
                size_m,
                omega_rad_s: w,
                phase_rad,
                heading,
            } => {
                let phi = phase_rad + w * t_s;
                let (s1, c1) = sin_cos(phi);
                let (s2, c2) = sin_cos(2.0 * phi);
                let (a, hb) = (size_m.x, 0.5 * size_m.y);
                let w2 = w * w;
                curve_sample(
                    [
                        center_m + Vector2::new(a * s1, hb * s2),
                        Vector2::new(a * w * c1, 2.0 * hb * w * c2),
                        Vector2::new(-a * w2 * s1, -4.0 * hb * w2 * s2),
                        Vector2::new(-a * w2 * w * c1, -8.0 * hb * w2 * w * c2),
                    ],
                    *heading,
                )
            }
            Reference::Path(path) => path.sample(t_s),
            Reference::Teleop(t) => t.sample(t_s),
        }
    }

    /// The final pose of a pose goal (a fixed pose or a path), used for straightness metrics.
    pub fn goal(&self) -> Option<Vec3> {
        match self {
            Reference::Pose(z) => Some(*z),
            Reference::Path(p) => Some(p.end_pose()),
            _ => None,
        }
    }
}

/// Builds a sample from the xy position and its first three derivatives and a heading rule.
fn curve_sample(d: [Vector2<f64>; 4], heading: Heading) -> RefSample {
    let [p, v, a, j] = d;
    let (th, dth, ddth) = match heading {
        Heading::Fixed(th) => (th, 0.0, 0.0),
        Heading::Tangent { offset_rad } => {
            // θ = atan2(ẏ, ẋ): θ̇ = (ẋÿ − ẏẍ)/|v|², θ̈ by the quotient rule (needs the jerk).
            let n = v.norm_squared();
            if n < 1e-18 {
                (offset_rad, 0.0, 0.0)
            } else {
                let cross = v.x * a.y - v.y * a.x;
                let dcross = v.x * j.y - v.y * j.x;
                let dn = 2.0 * v.dot(&a);
                let dth = cross / n;
                let ddth = (dcross * n - cross * dn) / (n * n);
                (
                    crate::robot::wrap_angle(v.y.atan2(v.x) + offset_rad),
                    dth,
                    ddth,
                )
            }
        }
    };
    RefSample {
        z: Vec3::new(p.x, p.y, th),
        dz: Vec3::new(v.x, v.y, dth),
        ddz: Vec3::new(a.x, a.y, ddth),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_hand_driven_stretch_left_alone_holds_the_velocity_asked_and_a_brake_ends_at_rest() {
        let accel = Vec3::new(0.5, 0.5, 1.5);
        let go = Teleop::hold(0.0, Vec3::zeros()).steer(0.0, Vec3::new(0.3, 0.0, 0.8), accel, 0.3);
        // 0.6 s to 0.3 m/s at 0.5 m/s², 0.53 s to 0.8 rad/s at 1.5 rad/s²; then on at those.
        let later = go.sample(5.0);
        assert!(
            (later.dz - Vec3::new(0.3, 0.0, 0.8)).norm() < 1e-12,
            "{later:?}"
        );
        assert_eq!(later.ddz, Vec3::zeros());
        assert!((later.z.x - (0.3 * 5.0 - 0.5 * 0.3 * 0.6)).abs() < 1e-12);
        let brake = go.steer(5.0, Vec3::zeros(), accel, 0.01);
        let (a, b) = (brake.sample(20.0), brake.sample(60.0));
        assert!(a.dz.norm() < 1e-12 && a.z == b.z, "{a:?} {b:?}");
        assert_derivatives_consistent(&Reference::Teleop(Box::new(go)), 0.01, 1.0);
    }

    /// Central differences of the pose and velocity must match the analytic derivatives.
    fn assert_derivatives_consistent(r: &Reference, t0: f64, t1: f64) {
        let h = 1e-5;
        let mut t = t0;
        while t < t1 {
            let s = r.sample(t);
            let (sm, sp) = (r.sample(t - h), r.sample(t + h));
            for k in 0..3 {
                let mut dz = (sp.z[k] - sm.z[k]) / (2.0 * h);
                if k == 2 {
                    dz = crate::robot::wrap_angle(sp.z[k] - sm.z[k]) / (2.0 * h);
                }
                let ddz = (sp.dz[k] - sm.dz[k]) / (2.0 * h);
                assert!(
                    (dz - s.dz[k]).abs() < 1e-5,
                    "dz[{k}] at t={t}: fd {dz} vs {}",
                    s.dz[k]
                );
                assert!(
                    (ddz - s.ddz[k]).abs() < 1e-4,
                    "ddz[{k}] at t={t}: fd {ddz} vs {}",
                    s.ddz[k]
                );
            }
            t += 0.0371;
        }
    }

    #[test]
    fn curves_have_consistent_derivatives() {
        let e = Reference::Ellipse {
            center_m: Vector2::new(0.1, -0.2),
            radii_m: Vector2::new(0.2, 0.3),
            omega_rad_s: 0.3,
            phase_rad: 0.4,
            heading: Heading::Tangent { offset_rad: 0.2 },
        };
        assert_derivatives_consistent(&e, 0.0, 25.0);
        let f = Reference::FigureEight {
            center_m: Vector2::zeros(),
            size_m: Vector2::new(0.8, 0.5),
            omega_rad_s: 0.25,
            phase_rad: 0.7,
            heading: Heading::Tangent { offset_rad: 0.0 },
        };
        assert_derivatives_consistent(&f, 0.0, 30.0);
        let l = Reference::Line {
            origin_m: Vector2::zeros(),
            velocity_mps: Vector2::new(0.03, 0.03),
            heading: Heading::Fixed(std::f64::consts::FRAC_PI_2),
        };
        assert_derivatives_consistent(&l, 0.0, 5.0);
    }

    #[test]
    fn paper_ellipse_starts_at_r1_and_runs_counter_clockwise() {
        let e = Reference::Ellipse {
            center_m: Vector2::zeros(),
            radii_m: Vector2::new(0.2, 0.3),
            omega_rad_s: 0.3,
            phase_rad: 0.0,
            heading: Heading::Fixed(std::f64::consts::FRAC_PI_2),
        };
        let s = e.sample(0.0);
        assert!((s.z - Vec3::new(0.2, 0.0, std::f64::consts::FRAC_PI_2)).norm() < 1e-12);
        assert!(s.dz[1] > 0.0);
    }
}
