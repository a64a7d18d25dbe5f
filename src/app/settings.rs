//! What the panel edits: one robot's controller settings, read from its own controller spec, and
//! how the user's edits become a new spec. Only the fields the user changed are written into the
//! robot's spec; everything else it had (its estimator's options, its saturation, its ranges, a
//! per-axis gain the panel shows by its first axis) stays as it was. Knows scene specs only.

use crate::scene::{AdaptiveSpec, ControllerSpec, EstimatorSpec, FixedSpec, SignSpec};
use serde::Serialize;

/// Which law a robot runs, as the panel's radio buttons show it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum Law {
    /// Law (8) with update laws (12)–(14).
    Adaptive,
    /// Law (8) with fixed m̂, Ĵ, k̂.
    Fixed,
    /// Open-loop voltages (the panel cannot make one, only keep it).
    Script,
}

/// One robot's settings as the panel shows them.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Settings {
    pub law: Law,
    /// K_p and K (the first axis's: the panel sets all three alike when changed).
    pub k_p: f64,
    pub k: f64,
    pub lambda_m: f64,
    pub lambda_j: f64,
    pub lambda_k: f64,
    /// The boundary layer ε of sat(η/ε) or tanh(η/ε); None: the exact sign.
    pub epsilon: Option<f64>,
    /// e-modification (16)–(18) with time constant τ.
    pub e_mod: bool,
    pub tau: f64,
    /// e-modification (18) on k̂ alone, τ_k.
    pub tau_k_on: bool,
    pub tau_k: f64,
    /// The composite estimator (tracking + prediction error), else the paper's (12)–(13).
    pub composite: bool,
    pub voltage_limit_v: f64,
    /// Scene-wide, applied by reloading: encoders on every robot, roller wheels.
    pub encoders: bool,
    pub rollers: bool,
}

impl Default for Settings {
    /// The shipped adaptive law's, on a 24 V supply.
    fn default() -> Self {
        Settings::of(&ControllerSpec::default(), 24.0, false, false)
    }
}

/// τ and τ_k shown when a robot has none (s).
const SHOWN_TAU: f64 = 0.05;

impl Settings {
    /// The settings of a robot running `spec` with supply `voltage_limit_v`, in a scene with
    /// encoders (`encoders`) and roller wheels (`rollers`).
    pub fn of(spec: &ControllerSpec, voltage_limit_v: f64, encoders: bool, rollers: bool) -> Self {
        // The adaptation fields: the robot's own, or the shipped law's for a robot without one.
        let shipped = AdaptiveSpec::default();
        let a = match spec {
            ControllerSpec::Adaptive(a) => a,
            _ => &shipped,
        };
        let mut s = Settings {
            law: Law::Adaptive,
            k_p: a.k_p[0],
            k: a.k[0],
            lambda_m: a.lambda_m,
            lambda_j: a.lambda_j,
            lambda_k: a.lambda_k,
            epsilon: epsilon_of(a.sign),
            e_mod: a.tau.is_some(),
            tau: a.tau.unwrap_or(SHOWN_TAU),
            tau_k_on: a.tau_k.is_some(),
            tau_k: a.tau_k.unwrap_or(SHOWN_TAU),
            composite: matches!(a.estimator, EstimatorSpec::Composite(_)),
            voltage_limit_v,
            encoders,
            rollers,
        };
        match spec {
            ControllerSpec::Adaptive(_) => {}
            ControllerSpec::Fixed(f) => {
                s.law = Law::Fixed;
                s.k_p = f.k_p[0];
                s.k = f.k[0];
                s.epsilon = epsilon_of(f.sign);
            }
            ControllerSpec::VoltageScript(_) => s.law = Law::Script,
        }
        s
    }

    /// Whether anything the controller depends on differs from `loaded`.
    pub fn controller_changed(&self, loaded: &Settings) -> bool {
        Settings {
            encoders: loaded.encoders,
            rollers: loaded.rollers,
            ..self.clone()
        } != *loaded
    }

    /// The robot's new spec: `spec` (what it runs, shown as `loaded`) with the fields the user
    /// changed since, starting from estimates `est` (m̂, Ĵ, k̂) where it has them. A switch from
    /// fixed gains back to the adaptive law starts from `last_adaptive`, the robot's adaptive spec
    /// before it (its estimator and ranges), if any.
    pub fn apply(
        &self,
        loaded: &Settings,
        spec: &ControllerSpec,
        last_adaptive: Option<&AdaptiveSpec>,
        est: Option<[f64; 3]>,
    ) -> ControllerSpec {
        let changed = |f: fn(&Settings) -> f64| f(self) != f(loaded);
        // Law (8)'s gains and sign, which both closed-loop laws have.
        let gains = |k_p: &mut [f64; 3], k: &mut [f64; 3], sign: &mut SignSpec| {
            if changed(|s| s.k_p) {
                *k_p = [self.k_p; 3];
            }
            if changed(|s| s.k) {
                *k = [self.k; 3];
            }
            if self.epsilon != loaded.epsilon {
                *sign = match (self.epsilon, *sign) {
                    (Some(e), SignSpec::Tanh(_)) => SignSpec::Tanh(e),
                    (Some(e), _) => SignSpec::Sat(e),
                    (None, _) => SignSpec::Exact,
                };
            }
        };
        match self.law {
            Law::Script => spec.clone(),
            Law::Adaptive => {
                let mut a = match spec {
                    ControllerSpec::Adaptive(a) => a.clone(),
                    ControllerSpec::Fixed(f) => AdaptiveSpec {
                        k_p: f.k_p,
                        k: f.k,
                        sign: f.sign,
                        saturation: f.saturation,
                        ..last_adaptive.cloned().unwrap_or_default()
                    },
                    ControllerSpec::VoltageScript(_) => last_adaptive.cloned().unwrap_or_default(),
                };
                gains(&mut a.k_p, &mut a.k, &mut a.sign);
                if changed(|s| s.lambda_m) {
                    a.lambda_m = self.lambda_m;
                }
                if changed(|s| s.lambda_j) {
                    a.lambda_j = self.lambda_j;
                }
                if changed(|s| s.lambda_k) {
                    a.lambda_k = self.lambda_k;
                }
                if self.e_mod != loaded.e_mod || (self.e_mod && changed(|s| s.tau)) {
                    a.tau = self.e_mod.then_some(self.tau);
                }
                if self.tau_k_on != loaded.tau_k_on || (self.tau_k_on && changed(|s| s.tau_k)) {
                    a.tau_k = self.tau_k_on.then_some(self.tau_k);
                }
                if self.composite != loaded.composite {
                    a.estimator = if self.composite {
                        EstimatorSpec::Composite(Default::default())
                    } else {
                        EstimatorSpec::Paper
                    };
                }
                if let Some([m, j, k]) = est {
                    (a.m_hat0, a.j_hat0, a.k_hat0) = (Some(m), Some(j), k);
                }
                ControllerSpec::Adaptive(a)
            }
            Law::Fixed => {
                let mut f = match spec {
                    ControllerSpec::Fixed(f) => f.clone(),
                    ControllerSpec::Adaptive(a) => FixedSpec {
                        k_p: a.k_p,
                        k: a.k,
                        sign: a.sign,
                        saturation: a.saturation,
                        m_hat: a.m_hat0,
                        j_hat: a.j_hat0,
                        k_hat: a.k_hat0,
                    },
                    ControllerSpec::VoltageScript(_) => FixedSpec::default(),
                };
                gains(&mut f.k_p, &mut f.k, &mut f.sign);
                if let Some([m, j, k]) = est {
                    (f.m_hat, f.j_hat, f.k_hat) = (Some(m), Some(j), k);
                }
                ControllerSpec::Fixed(f)
            }
        }
    }
}

fn epsilon_of(sign: SignSpec) -> Option<f64> {
    match sign {
        SignSpec::Exact => None,
        SignSpec::Sat(e) | SignSpec::Tanh(e) => Some(e),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::CompositeSpec;

    fn composite_robot() -> ControllerSpec {
        ControllerSpec::Adaptive(AdaptiveSpec {
            k_p: [4.0, 5.0, 6.0],
            sign: SignSpec::Tanh(0.02),
            lambda_m: 7.0,
            tau_k: None,
            estimator: EstimatorSpec::Composite(CompositeSpec {
                huber_n: Some(3.0),
                ..Default::default()
            }),
            ..AdaptiveSpec::default()
        })
    }

    fn adaptive(spec: &ControllerSpec) -> &AdaptiveSpec {
        match spec {
            ControllerSpec::Adaptive(a) => a,
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn the_panel_shows_the_robots_own_law() {
        let s = Settings::of(&composite_robot(), 18.0, false, false);
        assert_eq!(s.law, Law::Adaptive);
        assert!(s.composite);
        assert_eq!((s.k_p, s.lambda_m, s.epsilon), (4.0, 7.0, Some(0.02)));
        assert!(!s.tau_k_on);
        assert_eq!(s.voltage_limit_v, 18.0);
        let fixed = Settings::of(
            &ControllerSpec::Fixed(FixedSpec::default()),
            24.0,
            true,
            true,
        );
        assert_eq!(fixed.law, Law::Fixed);
    }

    #[test]
    fn applying_changes_only_what_the_user_changed() {
        let spec = composite_robot();
        let loaded = Settings::of(&spec, 24.0, false, false);
        let mut s = loaded.clone();
        assert!(!s.controller_changed(&loaded));
        s.lambda_j = 12.0;
        assert!(s.controller_changed(&loaded));
        let new = s.apply(&loaded, &spec, None, Some([35.4, 10.1, 3.0]));
        let (a, old) = (adaptive(&new), adaptive(&spec));
        assert_eq!(a.lambda_j, 12.0);
        // Everything else as it was: the composite's own options, per-axis K_p, tanh, no τ_k.
        assert_eq!(a.estimator, old.estimator);
        assert_eq!(a.k_p, [4.0, 5.0, 6.0]);
        assert_eq!(a.sign, SignSpec::Tanh(0.02));
        assert_eq!(a.tau_k, None);
        assert_eq!(
            (a.m_hat0, a.j_hat0, a.k_hat0),
            (Some(35.4), Some(10.1), 3.0)
        );
        // A changed ε keeps the kind of boundary layer.
        s.epsilon = Some(0.05);
        assert_eq!(
            adaptive(&s.apply(&loaded, &spec, None, None)).sign,
            SignSpec::Tanh(0.05)
        );
    }

    #[test]
    fn fixed_gains_and_back_keep_the_robots_estimator() {
        let spec = composite_robot();
        let loaded = Settings::of(&spec, 24.0, false, false);
        let fixed = Settings {
            law: Law::Fixed,
            ..loaded.clone()
        }
        .apply(&loaded, &spec, None, Some([30.0, 9.0, 2.0]));
        let ControllerSpec::Fixed(f) = &fixed else {
            panic!("{fixed:?}")
        };
        assert_eq!((f.k_p, f.m_hat), ([4.0, 5.0, 6.0], Some(30.0)));
        let shown = Settings::of(&fixed, 24.0, false, false);
        let back = Settings {
            law: Law::Adaptive,
            ..shown.clone()
        }
        .apply(
            &shown,
            &fixed,
            Some(adaptive(&spec)),
            Some([30.0, 9.0, 2.0]),
        );
        assert_eq!(adaptive(&back).estimator, adaptive(&spec).estimator);
        assert_eq!(adaptive(&back).lambda_m, 7.0);
    }

    #[test]
    fn the_estimator_switch_is_the_users() {
        let paper = ControllerSpec::Adaptive(AdaptiveSpec::default());
        let loaded = Settings::of(&paper, 24.0, false, false);
        let s = Settings {
            composite: true,
            ..loaded.clone()
        };
        let new = s.apply(&loaded, &paper, None, None);
        assert!(matches!(
            adaptive(&new).estimator,
            EstimatorSpec::Composite(_)
        ));
    }
}
