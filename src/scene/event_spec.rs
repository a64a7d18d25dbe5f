//! Timed events of a scene: payloads, mass changes, friction, pushes, new goals and paths.

use super::check;
use super::{FrictionSpec, LimitsSpec, PoseSpec};
use serde::{Deserialize, Serialize};

/// A timed event.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct EventSpec {
    /// When it happens (s).
    #[serde(deserialize_with = "check::non_negative")]
    pub at_s: f64,
    /// Which robot, by name; absent = every robot.
    #[serde(default)]
    pub robot: Option<String>,
    /// What it does.
    pub action: ActionSpec,
}

/// What an event does.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub enum ActionSpec {
    /// Set the true mass (kg), e.g. a payload put on.
    SetMass(#[serde(deserialize_with = "check::positive")] f64),
    /// Set the true moment of inertia (kg·m²).
    SetInertia(#[serde(deserialize_with = "check::positive")] f64),
    /// Add a payload (negative values take one off: the last payload of that mass, else the
    /// chassis's own mass).
    AddPayload {
        /// The payload's mass (kg); negative takes one off.
        #[serde(deserialize_with = "check::finite")]
        mass_kg: f64,
        /// What it adds to the robot's moment of inertia J (kg·m²); default 0.
        #[serde(default, deserialize_with = "check::finite")]
        inertia_kg_m2: f64,
    },
    /// Take the last payload put on the robot off (refused when it carries none).
    RemovePayload,
    /// Change the friction under the robot.
    SetFriction(FrictionSpec),
    /// A shove: a horizontal impulse (N·s) on the chassis, in world x and y.
    Push {
        /// (x, y) of the impulse (N·s, world frame).
        #[serde(deserialize_with = "check::finite2")]
        impulse_n_s: (f64, f64),
    },
    /// A new smooth goal, from the robot's current reference pose.
    NewGoal {
        /// The goal pose.
        pose: PoseSpec,
        /// Speed and acceleration limits of the way there; default [`LimitsSpec`]'s.
        #[serde(default)]
        limits: LimitsSpec,
    },
    /// A new C² path from the robot's current reference pose through these poses.
    NewPath {
        /// The poses to pass through, the last one the end (at least one).
        #[serde(deserialize_with = "check::at_least_one_pose")]
        poses: Vec<PoseSpec>,
        /// Speed and acceleration limits along the path; default [`LimitsSpec`]'s.
        #[serde(default)]
        limits: LimitsSpec,
    },
}

/// A robot's true mass, inertia and payloads as actions change them, the way every plant and
/// every check counts them: a positive `AddPayload` is a payload of its own; a negative one takes
/// the last payload off when it is of that mass, and otherwise changes the chassis;
/// `RemovePayload` takes the last one off.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct MassBook {
    /// The true mass now (kg), payloads included.
    pub mass_kg: f64,
    /// The true moment of inertia now (kg·m²), payloads included.
    pub inertia_kg_m2: f64,
    /// (kg, kg·m²) of each payload on, last on last.
    pub payloads: Vec<(f64, f64)>,
}

impl MassBook {
    /// A book of a robot with no payload on, at `mass_kg` (kg) and `inertia_kg_m2` (kg·m²).
    pub fn new(mass_kg: f64, inertia_kg_m2: f64) -> Self {
        Self {
            mass_kg,
            inertia_kg_m2,
            payloads: Vec::new(),
        }
    }

    /// Whether `action` changes the mass or the inertia.
    pub fn counts(action: &ActionSpec) -> bool {
        matches!(
            action,
            ActionSpec::SetMass(_)
                | ActionSpec::SetInertia(_)
                | ActionSpec::AddPayload { .. }
                | ActionSpec::RemovePayload
        )
    }

    /// Books `action`; false (and nothing changed) for a `RemovePayload` with no payload on.
    pub fn apply(&mut self, action: &ActionSpec) -> bool {
        match *action {
            ActionSpec::SetMass(v) => self.mass_kg = v,
            ActionSpec::SetInertia(v) => self.inertia_kg_m2 = v,
            ActionSpec::AddPayload {
                mass_kg,
                inertia_kg_m2,
            } => {
                self.mass_kg += mass_kg;
                self.inertia_kg_m2 += inertia_kg_m2;
                Self::track_payload(&mut self.payloads, mass_kg, inertia_kg_m2);
            }
            ActionSpec::RemovePayload => {
                let Some((m, j)) = self.payloads.pop() else {
                    return false;
                };
                self.mass_kg -= m;
                self.inertia_kg_m2 -= j;
            }
            _ => {}
        }
        true
    }

    /// `payloads` after an `AddPayload` of `mass_kg` (negative: off), as [`MassBook`] counts it.
    pub fn track_payload(payloads: &mut Vec<(f64, f64)>, mass_kg: f64, inertia_kg_m2: f64) {
        if mass_kg > 0.0 {
            payloads.push((mass_kg, inertia_kg_m2));
        } else if payloads
            .last()
            .is_some_and(|&(m, _)| (m + mass_kg).abs() < 1e-9)
        {
            payloads.pop();
        }
    }

    /// The payloads' mass and inertia together (kg, kg·m²).
    pub fn payload_totals(&self) -> (f64, f64) {
        self.payloads
            .iter()
            .fold((0.0, 0.0), |(a, b), (m, j)| (a + m, b + j))
    }
}

impl EventSpec {
    /// A few words for a plot's time axis: what happens (and to whom, when it is one robot).
    pub fn label(&self) -> String {
        let what = match &self.action {
            ActionSpec::SetMass(m) => format!("m = {m:.4} kg"),
            ActionSpec::SetInertia(j) => format!("J = {j:.4} kg·m²"),
            ActionSpec::AddPayload { mass_kg, .. } if *mass_kg < 0.0 => {
                format!("−{:.4} kg", -mass_kg)
            }
            ActionSpec::AddPayload { mass_kg, .. } => format!("+{mass_kg:.4} kg"),
            ActionSpec::RemovePayload => "payload off".into(),
            ActionSpec::SetFriction(_) => "friction".into(),
            ActionSpec::Push { .. } => "push".into(),
            ActionSpec::NewGoal { .. } => "goal".into(),
            ActionSpec::NewPath { .. } => "path".into(),
        };
        // Trim "35.0000" to "35".
        let what = trim_zeros(&what);
        match &self.robot {
            Some(r) => format!("{r}: {what}"),
            None => what,
        }
    }
}

/// "m = 35.5000 kg" → "m = 35.5 kg": trailing zeros of every number dropped.
fn trim_zeros(text: &str) -> String {
    text.split(' ')
        .map(|w| {
            if w.contains('.') && w.trim_start_matches(['+', '−', '-']).parse::<f64>().is_ok() {
                w.trim_end_matches('0').trim_end_matches('.').to_string()
            } else {
                w.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join(" ")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn event_labels_are_short_and_name_their_robot() {
        let e = |robot: Option<&str>, action| EventSpec {
            at_s: 1.0,
            robot: robot.map(String::from),
            action,
        };
        let add = |m| ActionSpec::AddPayload {
            mass_kg: m,
            inertia_kg_m2: 0.0,
        };
        assert_eq!(e(None, add(20.0)).label(), "+20 kg");
        assert_eq!(e(Some("r2"), add(-2.5)).label(), "r2: −2.5 kg");
        assert_eq!(e(None, ActionSpec::SetMass(55.0)).label(), "m = 55 kg");
    }
}
