//! Controllers: wheel voltages from the sensed state and the reference.
//!
//! Owns the `Controller` trait, the paper's adaptive backstepping law (8) with update laws (12)–(14)
//! and e-modification (16)–(18) (`backstepping`), its fixed-gain twin, and open-loop voltage scripts
//! (`script`), and model-free baselines: PD and voltages held from outside (`pd`). Saturation of the voltage vector lives here too, because the adaptation must know about it.
//! Knows nothing of plants: it sees only poses, twists and references.

mod backstepping;
mod composite;
mod pd;
mod saved;
mod script;

pub use backstepping::{AdaptOptions, AntiWindup, Backstepping, Gains, SignMode};
pub use composite::{Composite, CompositeOptions};
pub use pd::{Held, HeldVoltages, Pd, effort_to_wheels, limited};
pub use saved::SavedController;
pub(crate) use saved::boxed as saved_boxed;
pub use script::{Sine, VoltageScript};

use crate::reference::RefSample;
use crate::robot::Vec3;

/// What a controller sees at one control tick.
#[derive(Debug, Clone, Copy)]
pub struct ControlInput {
    /// Time (s).
    pub t_s: f64,
    /// Control period: how long this output will be held (s).
    pub dt_s: f64,
    /// Z₁ = (x, y, θ) as sensed.
    pub pose: Vec3,
    /// Z₂ = (ẋ, ẏ, θ̇) as sensed.
    pub twist: Vec3,
    /// The reference at `t_s`.
    pub reference: RefSample,
}

/// A controller's decision for one tick.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct ControlOutput {
    /// Voltages sent to the motors (V).
    pub applied_v: [f64; 3],
    /// Voltages the law asked for before saturation (V).
    pub requested_v: [f64; 3],
    /// The request exceeded the voltage limit on some wheel.
    pub over_limit: bool,
}

/// The adaptive parameters m̂ (kg), Ĵ (kg·m²), k̂ (N).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Estimates {
    /// m̂: the estimated mass (kg).
    pub m_hat_kg: f64,
    /// Ĵ: the estimated moment of inertia about the vertical axis (kg·m²).
    pub j_hat_kg_m2: f64,
    /// k̂: the gain of the robust term k̂·sgn(η) of law (8), covering the friction (N).
    pub k_hat_n: f64,
}

/// A wheel-voltage controller, called once per control tick (zero-order hold in between).
pub trait Controller: Send + Sync + std::fmt::Debug {
    /// Computes the voltages for this tick and advances any internal state by `input.dt_s`.
    fn update(&mut self, input: &ControlInput) -> ControlOutput;
    /// The current parameter estimates, if the controller has any.
    fn estimates(&self) -> Option<Estimates> {
        None
    }
    /// The supply limit this controller keeps its voltages within (V), if it has one: what
    /// realism's PWM quantises against.
    fn voltage_limit_v(&self) -> Option<f64> {
        None
    }
    /// The identified wheel friction (f̂_W, f̂_T) (N), for controllers that identify it (the
    /// composite law).
    fn friction_estimates(&self) -> Option<[f64; 2]> {
        None
    }
    /// A short name for tables ("adaptive", "fixed", "script", ...).
    fn kind(&self) -> &'static str;
    /// A pose goal arrived mid-run (a new reference); most controllers need do nothing.
    fn on_new_reference(&mut self) {}
    /// The controller as data, every part of its state included, for a snapshot of the run; None
    /// for one that cannot be written down (a user's law, which a snapshot refuses).
    fn saved(&self) -> Option<SavedController> {
        None
    }
}

/// How a voltage request beyond the limit is brought back into range.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Deserialize, serde::Serialize)]
pub enum Saturation {
    /// Apply the request as it is (the paper's law; the motors would not allow it).
    None,
    /// Clip each wheel to ±limit independently (changes the direction of the force).
    Clip,
    /// Scale the whole vector by limit / max|U_i|, keeping the direction of the commanded force.
    #[default]
    Scale,
}

impl Saturation {
    /// Saturates `u` to ±`limit_v`; returns the applied voltages and whether the request was over the limit.
    pub fn apply(self, u: Vec3, limit_v: f64) -> (Vec3, bool) {
        let peak = u.amax();
        let over = peak > limit_v;
        let applied = match self {
            Saturation::None => u,
            Saturation::Clip => u.map(|v| v.clamp(-limit_v, limit_v)),
            // The clamp only removes the rounding of the division.
            Saturation::Scale if over => (u * (limit_v / peak)).map(|v| v.clamp(-limit_v, limit_v)),
            Saturation::Scale => u,
        };
        (applied, over)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scaling_keeps_direction_and_clipping_does_not() {
        let u = Vec3::new(48.0, -12.0, 6.0);
        let (s, over) = Saturation::Scale.apply(u, 24.0);
        assert!(over);
        assert!((s - Vec3::new(24.0, -6.0, 3.0)).norm() < 1e-12);
        let (c, _) = Saturation::Clip.apply(u, 24.0);
        assert_eq!(c, Vec3::new(24.0, -12.0, 6.0));
        let (n, over) = Saturation::None.apply(u, 24.0);
        assert!(over);
        assert_eq!(n, u);
        let (small, over) = Saturation::Scale.apply(Vec3::new(1.0, 2.0, -3.0), 24.0);
        assert!(!over);
        assert_eq!(small, Vec3::new(1.0, 2.0, -3.0));
    }
}
