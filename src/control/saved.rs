//! Controllers as data: what a snapshot of a run keeps of a robot's controller (its gains, its
//! estimates, its estimator's filters), and the same controller again from it. Knows the
//! crate's controllers only; a user's law (any other [`Controller`]) has no saved form.

use super::{Backstepping, Controller, Held, HeldVoltages, Pd, VoltageScript};
use serde::{Deserialize, Serialize};

/// One of the crate's controllers with all of its state.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub enum SavedController {
    /// Law (8), adaptive or fixed, with its estimator.
    Backstepping(Backstepping),
    /// The PD baseline.
    Pd(Pd),
    /// Voltages held from outside: the voltages held when saved and the limit.
    Held {
        /// The voltages held (V), before the limit.
        volts_v: [f64; 3],
        /// The supply limit (V).
        voltage_limit_v: f64,
    },
    /// An open-loop voltage script.
    Script(VoltageScript),
}

impl SavedController {
    /// The controller again. A held one gets a handle of its own, holding what was held.
    pub fn into_controller(self) -> Box<dyn Controller> {
        match self {
            SavedController::Backstepping(c) => Box::new(c),
            SavedController::Pd(c) => Box::new(c),
            SavedController::Held {
                volts_v,
                voltage_limit_v,
            } => {
                let volts = HeldVoltages::default();
                volts.set(volts_v);
                Box::new(Held::new(volts, voltage_limit_v))
            }
            SavedController::Script(c) => Box::new(c),
        }
    }
}

/// `serde(with)` for a robot's `Box<dyn Controller>`: its saved form, or an error naming the
/// controller that has none.
pub(crate) mod boxed {
    use super::*;
    use serde::{Deserializer, Serializer};

    // serde's `with` hands over a reference to the field, the box itself.
    #[allow(clippy::borrowed_box)]
    pub(crate) fn serialize<S: Serializer>(
        c: &Box<dyn Controller>,
        s: S,
    ) -> Result<S::Ok, S::Error> {
        match c.saved() {
            Some(saved) => saved.serialize(s),
            None => Err(serde::ser::Error::custom(format!(
                "a \"{}\" controller set from code has no saved form",
                c.kind()
            ))),
        }
    }

    pub(crate) fn deserialize<'de, D: Deserializer<'de>>(
        d: D,
    ) -> Result<Box<dyn Controller>, D::Error> {
        Ok(SavedController::deserialize(d)?.into_controller())
    }
}
