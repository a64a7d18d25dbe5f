//! Open-loop voltage scripts, for identification runs and plant cross-checks.

use super::{ControlInput, ControlOutput, Controller};

/// One wheel's sinusoid: offset + amplitude·sin(2π·f·t + phase) (V).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Sine {
    /// Amplitude (V).
    pub amplitude_v: f64,
    /// Frequency f (Hz).
    pub frequency_hz: f64,
    /// Phase at t = 0 (rad).
    pub phase_rad: f64,
    /// Constant added to the sinusoid (V).
    pub offset_v: f64,
}

/// Voltages given as a function of time, ignoring the state. Clipped to ±limit per wheel.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum VoltageScript {
    /// (start time s, voltages V): each row holds from its time until the next; 0 V before the first.
    Piecewise {
        /// The rows, sorted by start time (the lookup bisects them).
        steps: Vec<(f64, [f64; 3])>,
        /// Each wheel's voltage is clipped to ±this (V).
        limit_v: f64,
    },
    /// One sinusoid per wheel.
    Sines {
        /// Wheels 1, 2, 3 in order.
        wheels: [Sine; 3],
        /// Each wheel's voltage is clipped to ±this (V).
        limit_v: f64,
    },
}

impl VoltageScript {
    /// The requested voltages at `t_s`, before clipping.
    pub fn voltages_at(&self, t_s: f64) -> [f64; 3] {
        match self {
            VoltageScript::Piecewise { steps, .. } => {
                let i = steps.partition_point(|(t, _)| *t <= t_s);
                if i == 0 { [0.0; 3] } else { steps[i - 1].1 }
            }
            VoltageScript::Sines { wheels, .. } => wheels.map(|w| {
                w.offset_v
                    + w.amplitude_v
                        * (std::f64::consts::TAU * w.frequency_hz * t_s + w.phase_rad).sin()
            }),
        }
    }

    fn limit_v(&self) -> f64 {
        match self {
            VoltageScript::Piecewise { limit_v, .. } | VoltageScript::Sines { limit_v, .. } => {
                *limit_v
            }
        }
    }
}

impl Controller for VoltageScript {
    fn voltage_limit_v(&self) -> Option<f64> {
        Some(self.limit_v())
    }

    fn update(&mut self, input: &ControlInput) -> ControlOutput {
        let req = self.voltages_at(input.t_s);
        let lim = self.limit_v();
        let over = req.iter().any(|u| u.abs() > lim);
        ControlOutput {
            applied_v: req.map(|u| u.clamp(-lim, lim)),
            requested_v: req,
            over_limit: over,
        }
    }

    fn kind(&self) -> &'static str {
        "script"
    }

    fn saved(&self) -> Option<super::SavedController> {
        Some(super::SavedController::Script(self.clone()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn piecewise_holds_each_row_until_the_next() {
        let s = VoltageScript::Piecewise {
            steps: vec![(1.0, [1.0, 2.0, 3.0]), (2.0, [30.0, 0.0, -30.0])],
            limit_v: 24.0,
        };
        assert_eq!(s.voltages_at(0.5), [0.0; 3]);
        assert_eq!(s.voltages_at(1.0), [1.0, 2.0, 3.0]);
        assert_eq!(s.voltages_at(1.99), [1.0, 2.0, 3.0]);
        let mut s = s;
        let out = s.update(&ControlInput {
            t_s: 2.5,
            dt_s: 0.01,
            pose: Default::default(),
            twist: Default::default(),
            reference: crate::reference::RefSample::hold(Default::default()),
        });
        assert_eq!(out.applied_v, [24.0, 0.0, -24.0]);
        assert!(out.over_limit);
    }
}
