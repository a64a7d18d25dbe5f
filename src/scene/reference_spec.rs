//! References of a scene: poses, smooth goals, paths, lines, ellipses and figure-eights.

use super::PoseSpec;
use super::{check, defaults};
use crate::reference::{Heading, Limits, Path, PathError, Reference};
use crate::robot::Vec3;
use nalgebra::Vector2;
use serde::{Deserialize, Serialize};

/// Limits of a path or smooth goal.
#[derive(Debug, Clone, Copy, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct LimitsSpec {
    /// Largest translational speed |ṗ| (m/s); default 0.15.
    #[serde(default = "defaults::speed_mps", deserialize_with = "check::positive")]
    pub speed_mps: f64,
    /// Largest translational acceleration |p̈| (m/s²); default 0.2.
    #[serde(default = "defaults::accel_mps2", deserialize_with = "check::positive")]
    pub accel_mps2: f64,
    /// Largest turn rate |θ̇| (rad/s); default 0.4.
    #[serde(
        default = "defaults::turn_rate_rad_s",
        deserialize_with = "check::positive"
    )]
    pub turn_rate_rad_s: f64,
    /// Largest angular acceleration |θ̈| (rad/s²); default 0.4.
    #[serde(
        default = "defaults::turn_accel_rad_s2",
        deserialize_with = "check::positive"
    )]
    pub turn_accel_rad_s2: f64,
    /// A goal (of one pose) speeds up, cruises at these limits and brakes, in the least time a C²
    /// reference takes ([`Path::cruise`]), instead of the rest-to-rest quintic, which reaches its
    /// peak speed only midway (1.875·d/v against d/v + v/a). Paths of several poses ignore it.
    #[serde(default)]
    pub cruise: bool,
}

impl Default for LimitsSpec {
    fn default() -> Self {
        LimitsSpec::of(Limits::default(), false)
    }
}

impl LimitsSpec {
    /// A scene's limits for a path's `limits`, cruising or not.
    pub fn of(l: Limits, cruise: bool) -> Self {
        LimitsSpec {
            speed_mps: l.speed_mps,
            accel_mps2: l.accel_mps2,
            turn_rate_rad_s: l.turn_rate_rad_s,
            turn_accel_rad_s2: l.turn_accel_rad_s2,
            cruise,
        }
    }

    /// The path's [`Limits`] (`cruise` is the caller's to apply).
    pub fn to_limits(self) -> Limits {
        Limits {
            speed_mps: self.speed_mps,
            accel_mps2: self.accel_mps2,
            turn_rate_rad_s: self.turn_rate_rad_s,
            turn_accel_rad_s2: self.turn_accel_rad_s2,
        }
    }
}

/// Heading rule of a curve.
#[derive(Debug, Clone, Copy, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub enum HeadingSpec {
    /// A constant heading (rad).
    Fixed(#[serde(deserialize_with = "check::finite")] f64),
    /// The direction of travel plus this offset (rad).
    Tangent(#[serde(deserialize_with = "check::finite")] f64),
}

impl HeadingSpec {
    fn to_heading(self) -> Heading {
        match self {
            HeadingSpec::Fixed(t) => Heading::Fixed(t),
            HeadingSpec::Tangent(offset_rad) => Heading::Tangent { offset_rad },
        }
    }
}

fn default_heading() -> HeadingSpec {
    HeadingSpec::Fixed(std::f64::consts::FRAC_PI_2)
}

/// What a robot should follow.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub enum ReferenceSpec {
    /// A fixed pose, reached by a raw step (the paper's stabilization problem).
    Pose(PoseSpec),
    /// A smooth goal: go from the start pose to `pose` along a limited C² path.
    Goal {
        /// The goal pose.
        pose: PoseSpec,
        /// Speed and acceleration limits of the way there.
        #[serde(default)]
        limits: LimitsSpec,
        /// When to set off (s).
        #[serde(default, deserialize_with = "check::non_negative")]
        start_s: f64,
    },
    /// A C² path through the listed poses (the robot's start pose is not added).
    Path {
        /// The poses, at least two; the first is where the path starts.
        #[serde(deserialize_with = "check::at_least_two")]
        poses: Vec<PoseSpec>,
        /// Speed and acceleration limits along the path.
        #[serde(default)]
        limits: LimitsSpec,
        /// When to set off (s); default 0.
        #[serde(default, deserialize_with = "check::non_negative")]
        start_s: f64,
    },
    /// §4.3: origin + velocity·t.
    Line {
        /// The position at t = 0 (m, world frame); default (0, 0).
        #[serde(default, deserialize_with = "check::finite2")]
        origin_m: (f64, f64),
        /// The constant velocity (m/s, world frame).
        #[serde(deserialize_with = "check::finite2")]
        velocity_mps: (f64, f64),
        /// How θ_r is chosen; default `Fixed(π/2)`, as in the paper.
        #[serde(default = "default_heading")]
        heading: HeadingSpec,
    },
    /// §4.4: centre + (r₁ cos(φ₀ + ωt), r₂ sin(φ₀ + ωt)).
    Ellipse {
        /// The centre (m, world frame); default (0, 0).
        #[serde(default, deserialize_with = "check::finite2")]
        center_m: (f64, f64),
        /// (r₁, r₂): the semi-axes along x and y (m), each > 0.
        #[serde(deserialize_with = "check::positive2")]
        radii_m: (f64, f64),
        /// ω: the rate of the angle φ₀ + ωt (rad/s).
        #[serde(deserialize_with = "check::finite")]
        omega_rad_s: f64,
        /// φ₀: the phase at t = 0 (rad); default 0.
        #[serde(default, deserialize_with = "check::finite")]
        phase_rad: f64,
        /// How θ_r is chosen; default `Fixed(π/2)`, as in the paper.
        #[serde(default = "default_heading")]
        heading: HeadingSpec,
    },
    /// A figure-eight (lemniscate of Gerono) of width 2·size.0 and height size.1.
    FigureEight {
        /// The centre (m, world frame); default (0, 0).
        #[serde(default, deserialize_with = "check::finite2")]
        center_m: (f64, f64),
        /// (a, b): half the width and the full height (m), each > 0.
        #[serde(deserialize_with = "check::positive2")]
        size_m: (f64, f64),
        /// ω: the rate of the angle φ = φ₀ + ωt (rad/s).
        #[serde(deserialize_with = "check::finite")]
        omega_rad_s: f64,
        /// φ₀: the phase at t = 0 (rad); default 0.
        #[serde(default, deserialize_with = "check::finite")]
        phase_rad: f64,
        /// How θ_r is chosen; default `Fixed(π/2)`, as in the paper.
        #[serde(default = "default_heading")]
        heading: HeadingSpec,
    },
}

impl ReferenceSpec {
    /// Builds the reference for a robot that starts at `start`.
    pub fn build(&self, start: Vec3) -> Result<Reference, PathError> {
        let v2 = |p: (f64, f64)| Vector2::new(p.0, p.1);
        Ok(match self {
            ReferenceSpec::Pose(p) => Reference::Pose(p.to_vec()),
            ReferenceSpec::Goal {
                pose,
                limits,
                start_s,
            } if limits.cruise => Reference::Path(Path::cruise(
                start,
                pose.to_vec(),
                limits.to_limits(),
                *start_s,
            )?),
            ReferenceSpec::Goal {
                pose,
                limits,
                start_s,
            } => Reference::Path(Path::through(
                &[start, pose.to_vec()],
                limits.to_limits(),
                *start_s,
            )?),
            ReferenceSpec::Path {
                poses,
                limits,
                start_s,
            } => {
                let poses: Vec<Vec3> = poses.iter().map(|p| p.to_vec()).collect();
                Reference::Path(Path::through(&poses, limits.to_limits(), *start_s)?)
            }
            ReferenceSpec::Line {
                origin_m,
                velocity_mps,
                heading,
            } => Reference::Line {
                origin_m: v2(*origin_m),
                velocity_mps: v2(*velocity_mps),
                heading: heading.to_heading(),
            },
            ReferenceSpec::Ellipse {
                center_m,
                radii_m,
                omega_rad_s,
                phase_rad,
                heading,
            } => Reference::Ellipse {
                center_m: v2(*center_m),
                radii_m: v2(*radii_m),
                omega_rad_s: *omega_rad_s,
                phase_rad: *phase_rad,
                heading: heading.to_heading(),
            },
            ReferenceSpec::FigureEight {
                center_m,
                size_m,
                omega_rad_s,
                phase_rad,
                heading,
            } => Reference::FigureEight {
                center_m: v2(*center_m),
                size_m: v2(*size_m),
                omega_rad_s: *omega_rad_s,
                phase_rad: *phase_rad,
                heading: heading.to_heading(),
            },
        })
    }
}
