//! Baselines without a model: a PD law on the pose error, and voltages held by hand (open loop).
//!
//! Both are what users write first in Python; the Rust versions here are the references the
//! bindings are checked against, bit for bit (`python/tests`). Saturation is the robot's own limit.

use super::{ControlInput, ControlOutput, Controller, Saturation};
use crate::robot::{Vec3, wrap_angle};
use std::sync::{Arc, Mutex};

const SIN_60: f64 = 0.866_025_403_784_438_6;

/// A world-frame effort g = (g_x, g_y, g_θ) as wheel voltages: g_x, g_y turned into the body frame
/// and put on each wheel's driving direction D_i (eq. 3a), g_θ on every wheel. Written out scalar by
/// scalar, in this order, so that a Python law doing the same gets the same bits.
pub fn effort_to_wheels(theta_rad: f64, g: [f64; 3]) -> [f64; 3] {
    let (s, c) = (theta_rad.sin(), theta_rad.cos());
    let bx = c * g[0] + s * g[1];
    let by = c * g[1] - s * g[0];
    [
        by + g[2],
        -SIN_60 * bx - 0.5 * by + g[2],
        SIN_60 * bx - 0.5 * by + g[2],
    ]
}

/// PD on the pose error, in volts: g = k_p ⊙ (Z_r − Z) + k_d ⊙ (Ż_r − Ż) (heading error wrapped),
/// mapped to the wheels by [`effort_to_wheels`] and scaled into ±`voltage_limit_v`.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct Pd {
    /// V/m, V/m, V/rad.
    pub k_p: [f64; 3],
    /// V/(m/s), V/(m/s), V/(rad/s).
    pub k_d: [f64; 3],
    /// The supply limit (V): the PD's request is scaled into ±this.
    pub voltage_limit_v: f64,
}

impl Pd {
    /// Gains for the paper's robot (35 kg, ±24 V): on its §4.4 ellipse against 5 N of Coulomb
    /// friction per wheel they hold 2.4 cm last-half RMS (the adaptive law: 5.7 mm), the rest
    /// being the static error a PD leaves against friction.
    pub const DEFAULT_K_P: [f64; 3] = [800.0, 800.0, 200.0];
    /// V/(m/s), V/(m/s), V/(rad/s), to go with [`Pd::DEFAULT_K_P`].
    pub const DEFAULT_K_D: [f64; 3] = [60.0, 60.0, 40.0];

    /// The voltages before saturation.
    pub fn law(&self, input: &ControlInput) -> [f64; 3] {
        let (p, v, r) = (input.pose, input.twist, input.reference);
        let e = [r.z.x - p.x, r.z.y - p.y, wrap_angle(r.z.z - p.z)];
        let ed = [r.dz.x - v.x, r.dz.y - v.y, r.dz.z - v.z];
        let g = [
            self.k_p[0] * e[0] + self.k_d[0] * ed[0],
            self.k_p[1] * e[1] + self.k_d[1] * ed[1],
            self.k_p[2] * e[2] + self.k_d[2] * ed[2],
        ];
        effort_to_wheels(p.z, g)
    }
}

/// A request `u` (V) limited to ±`limit_v` with direction-preserving scaling: what every
/// user-written law goes through, in Rust or Python.
pub fn limited(u: [f64; 3], limit_v: f64) -> ControlOutput {
    let requested = Vec3::new(u[0], u[1], u[2]);
    let (applied, over_limit) = Saturation::Scale.apply(requested, limit_v);
    ControlOutput {
        applied_v: [applied.x, applied.y, applied.z],
        requested_v: u,
        over_limit,
    }
}

impl Controller for Pd {
    fn update(&mut self, input: &ControlInput) -> ControlOutput {
        limited(self.law(input), self.voltage_limit_v)
    }

    fn kind(&self) -> &'static str {
        "pd"
    }

    fn saved(&self) -> Option<super::SavedController> {
        Some(super::SavedController::Pd(self.clone()))
    }
}

/// Voltages set from outside between ticks (`HeldVoltages::set`) and applied, limited, at each
/// control tick: open-loop driving and the actions of a learning environment.
#[derive(Debug, Clone)]
pub struct Held {
    volts: HeldVoltages,
    voltage_limit_v: f64,
}

/// The handle that sets a [`Held`] controller's voltages.
#[derive(Debug, Clone, Default)]
pub struct HeldVoltages(Arc<Mutex<[f64; 3]>>);

impl HeldVoltages {
    /// Holds `u_v` (V) for the next control ticks, until set again.
    pub fn set(&self, u_v: [f64; 3]) {
        // A poisoned lock only means another thread panicked mid-write of three floats.
        match self.0.lock() {
            Ok(mut g) => *g = u_v,
            Err(p) => *p.into_inner() = u_v,
        }
    }

    /// The voltages held now (V), before the controller's limit.
    pub fn get(&self) -> [f64; 3] {
        match self.0.lock() {
            Ok(g) => *g,
            Err(p) => *p.into_inner(),
        }
    }
}

impl Held {
    /// A controller applying whatever `volts` holds, within ±`voltage_limit_v`.
    pub fn new(volts: HeldVoltages, voltage_limit_v: f64) -> Self {
        Self {
            volts,
            voltage_limit_v,
        }
    }
}

impl Controller for Held {
    fn update(&mut self, _input: &ControlInput) -> ControlOutput {
        limited(self.volts.get(), self.voltage_limit_v)
    }

    fn kind(&self) -> &'static str {
        "held"
    }

    fn saved(&self) -> Option<super::SavedController> {
        Some(super::SavedController::Held {
            volts_v: self.volts.get(),
            voltage_limit_v: self.voltage_limit_v,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::reference::RefSample;
    use crate::robot::{RobotParams, p_matrix};

    #[test]
    fn effort_along_x_pushes_the_wheels_as_the_kinematics_say() {
        // The voltages of an effort are its projection on each wheel's driving direction: P(θ)·g.
        for theta in [0.0, 0.7, -2.1, 3.0] {
            let g = [1.5, -0.4, 0.3];
            let u = effort_to_wheels(theta, g);
            let mut p = p_matrix(theta, 1.0);
            p.column_mut(2).fill(1.0);
            let want = p * Vec3::new(g[0], g[1], g[2]);
            for i in 0..3 {
                assert!((u[i] - want[i]).abs() < 1e-12, "θ {theta} wheel {i}");
            }
        }
    }

    #[test]
    fn pd_is_scaled_into_the_limit_and_held_voltages_too() {
        let mut pd = Pd {
            k_p: [1000.0; 3],
            k_d: [0.0; 3],
            voltage_limit_v: RobotParams::PAPER.voltage_limit_v,
        };
        let input = ControlInput {
            t_s: 0.0,
            dt_s: 0.001,
            pose: Vec3::zeros(),
            twist: Vec3::zeros(),
            reference: RefSample::hold(Vec3::new(1.0, 0.0, 0.0)),
        };
        let out = pd.update(&input);
        assert!(out.over_limit);
        assert!(out.applied_v.iter().all(|u| u.abs() <= 24.0));
        assert!((out.applied_v[2] - 24.0).abs() < 1e-12);
        let volts = HeldVoltages::default();
        let mut held = Held::new(volts.clone(), 24.0);
        volts.set([6.0, -48.0, 0.0]);
        assert_eq!(held.update(&input).applied_v, [3.0, -24.0, 0.0]);
    }
}
