//! The checks an action asked of a running robot goes through before it is scheduled: the same
//! rules a scene file's events meet (`scene::validate`), against what the robot is now and the
//! events still to come. Reads the robots and the plant; changes nothing.

use super::*;
use crate::scene::{FrictionSpec, MassBook};

impl Sim {
    /// Limits for a goal or path from the robot named `name`'s reference now through `poses` that
    /// its motors can follow at its mass and friction now (`plant::reach::goal_limits`, the
    /// tightest leg's), for goals the user clicks.
    pub fn reachable_limits(
        &self,
        name: &str,
        poses: &[Vec3],
    ) -> Result<crate::scene::LimitsSpec, SimError> {
        let t = self.time_s();
        if let Ok(i) = self.index_of(name) {
            let robot = self.robot(i);
            let (plant, k) = self.plant_of(i);
            let tracking = &robot.tracking;
            let (mass_kg, inertia_kg_m2) = plant.mass_properties(k);
            let now = RobotParams {
                mass_kg,
                inertia_kg_m2,
                ..robot.params
            };
            let friction = plant.friction(k);
            let mut from = tracking.reference.sample(t).z;
            let mut tight: Option<crate::reference::Limits> = None;
            for &to in poses {
                let l = crate::plant::reach::goal_limits(&now, friction, from, to);
                tight = Some(match tight {
                    None => l,
                    Some(t) => crate::reference::Limits {
                        speed_mps: t.speed_mps.min(l.speed_mps),
                        accel_mps2: t.accel_mps2.min(l.accel_mps2),
                        turn_rate_rad_s: t.turn_rate_rad_s.min(l.turn_rate_rad_s),
                        turn_accel_rad_s2: t.turn_accel_rad_s2.min(l.turn_accel_rad_s2),
                    },
                });
                from = to;
            }
            return Ok(crate::scene::LimitsSpec::of(
                tight.unwrap_or_default(),
                true,
            ));
        }
        Err(SimError::UnknownRobot(name.to_string()))
    }

    /// Refuses `action` for robot `index` (every robot: `None`) when it, or a scene event after
    /// it, would leave a robot impossible.
    pub(super) fn check_action(
        &self,
        index: Option<usize>,
        action: &ActionSpec,
    ) -> Result<(), SimError> {
        let name = |i: usize| self.names.get(i).cloned().unwrap_or_default();
        let refuse = |i: Option<usize>, reason: String| SimError::Refused {
            robot: i.map_or_else(|| "every robot".to_string(), name),
            reason,
        };
        check_values(action).map_err(|r| refuse(index, r))?;
        // Only what changes mass or inertia can leave a robot without them (a push asked every
        // 10 ms by the window's spring stops here).
        if !MassBook::counts(action) {
            return Ok(());
        }
        for robot in self.robots() {
            let i = robot.id;
            if index.is_some_and(|k| k != i) {
                continue;
            }
            let (plant, k) = self.plant_of(i);
            let (drive, params) = (&robot.drive, &robot.params);
            let wheel_mass_kg = plant.wheel_mass_kg();
            let (m, j) = plant.mass_properties(k);
            let mut book = MassBook {
                mass_kg: m,
                inertia_kg_m2: j,
                payloads: drive.payloads.clone(),
            };
            if matches!(action, ActionSpec::RemovePayload) && book.payloads.is_empty() {
                return Err(refuse(
                    Some(i),
                    "it carries no payload to take off".to_string(),
                ));
            }
            let pending = self.events[self.next_event..]
                .iter()
                .filter(|e| e.robot.is_none_or(|r| r == i))
                .map(|e| (Some(e.at_s), &e.action));
            for (at_s, a) in std::iter::once((None, action)).chain(pending) {
                if !MassBook::counts(a) {
                    continue;
                }
                book.apply(a);
                let (m, j) = (book.mass_kg, book.inertia_kg_m2);
                let when = at_s.map_or_else(String::new, |t| {
                    format!(" by the scene's event at t = {t} s")
                });
                if !(m > 0.0 && j > 0.0 && m.is_finite() && j.is_finite()) {
                    return Err(refuse(
                        Some(i),
                        format!(
                            "it would be left with mass {m} kg and inertia {j} kg·m²{when}; both must stay > 0"
                        ),
                    ));
                }
                if let Some(m_w) = wheel_mass_kg {
                    let (pm, pj) = book.payload_totals();
                    let total = RobotParams {
                        mass_kg: m,
                        inertia_kg_m2: j,
                        ..*params
                    };
                    let (m_c, j_c) = crate::plant::chassis_share(&total, m_w, pm, pj);
                    if m_c <= 0.0 || j_c <= 0.0 {
                        return Err(refuse(
                            Some(i),
                            format!(
                                "mass {m} kg and inertia {j} kg·m²{when} would leave its chassis {m_c:.4} kg and {j_c:.4} kg·m² once its three {m_w} kg wheels and payloads are counted; the Rapier plant needs both > 0"
                            ),
                        ));
                    }
                }
            }
        }
        Ok(())
    }
}

/// The action's own numbers, as a scene file's parser checks them.
fn check_values(action: &ActionSpec) -> Result<(), String> {
    let finite = |what: &str, v: f64| {
        if v.is_finite() {
            Ok(())
        } else {
            Err(format!("{what} must be a finite number, got {v}"))
        }
    };
    let positive = |what: &str, v: f64| {
        if v.is_finite() && v > 0.0 {
            Ok(())
        } else {
            Err(format!("{what} must be a finite number > 0, got {v}"))
        }
    };
    let non_negative = |what: &str, v: f64| {
        if v.is_finite() && v >= 0.0 {
            Ok(())
        } else {
            Err(format!("{what} must be a finite number >= 0, got {v}"))
        }
    };
    match action {
        ActionSpec::SetMass(v) => positive("SetMass", *v),
        ActionSpec::SetInertia(v) => positive("SetInertia", *v),
        ActionSpec::AddPayload {
            mass_kg,
            inertia_kg_m2,
        } => {
            finite("AddPayload.mass_kg", *mass_kg)?;
            finite("AddPayload.inertia_kg_m2", *inertia_kg_m2)?;
            if *mass_kg > 0.0 && *inertia_kg_m2 < 0.0 {
                return Err(format!(
                    "a payload put on has inertia >= 0, got {inertia_kg_m2} kg·m²"
                ));
            }
            Ok(())
        }
        ActionSpec::RemovePayload => Ok(()),
        ActionSpec::SetFriction(f) => match f {
            FrictionSpec::None => Ok(()),
            FrictionSpec::Constant(v) => non_negative("SetFriction(Constant)", *v),
            FrictionSpec::Coulomb {
                wheel_n,
                transverse_n,
                smoothing_mps,
            } => {
                non_negative("SetFriction.wheel_n", *wheel_n)?;
                non_negative("SetFriction.transverse_n", *transverse_n)?;
                positive("SetFriction.smoothing_mps", *smoothing_mps)
            }
        },
        ActionSpec::Push { impulse_n_s } => {
            finite("Push.impulse_n_s", impulse_n_s.0)?;
            finite("Push.impulse_n_s", impulse_n_s.1)
        }
        ActionSpec::NewGoal { pose, .. } => {
            let v = pose.to_vec();
            (0..3).try_for_each(|k| finite("NewGoal.pose", v[k]))
        }
        ActionSpec::NewPath { poses, .. } => {
            if poses.is_empty() {
                return Err("a new path needs at least one pose".to_string());
            }
            poses.iter().try_for_each(|p| {
                let v = p.to_vec();
                (0..3).try_for_each(|k| finite("NewPath.poses", v[k]))
            })
        }
    }
}

#[cfg(test)]
mod tests {
    use crate::scene::{ActionSpec, Scene};
    use crate::sim::{PlantChoice, Sim, SimError};

    fn sim(plant: &str, events: &str) -> Sim {
        let text = format!(
            "Scene(plant: {plant}, duration_s: 40.0, robots: [(name: \"r\")], events: [{events}])"
        );
        Sim::new(
            &Scene::parse(&text, "t.ron").unwrap(),
            PlantChoice::Scene,
            None,
        )
        .unwrap()
    }

    fn refused(sim: &mut Sim, action: ActionSpec) -> String {
        match sim.schedule(Some("r"), action) {
            Err(e @ SimError::Refused { .. }) => e.to_string(),
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn a_payload_comes_off_only_when_there_is_one() {
        for plant in ["Analytic()", "Rapier()"] {
            let mut s = sim(plant, "");
            assert_eq!(
                refused(&mut s, ActionSpec::RemovePayload),
                "robot \"r\": it carries no payload to take off"
            );
            let payload = ActionSpec::AddPayload {
                mass_kg: 10.0,
                inertia_kg_m2: 0.4,
            };
            s.schedule(Some("r"), payload).unwrap();
            s.advance(&mut |_| {}).unwrap();
            assert_eq!(s.plant_of(0).0.mass_properties(0).0, 45.0);
            s.schedule(Some("r"), ActionSpec::RemovePayload).unwrap();
            s.advance(&mut |_| {}).unwrap();
            assert_eq!(s.plant_of(0).0.mass_properties(0), (35.0, 10.0));
            assert!(s.plant_of(0).0.looks().robots[0].payloads.is_empty());
        }
    }

    #[test]
    fn no_action_leaves_a_robot_without_mass_or_chassis() {
        let mut s = sim("Analytic()", "");
        let off = |m: f64| ActionSpec::AddPayload {
            mass_kg: -m,
            inertia_kg_m2: 0.0,
        };
        assert!(refused(&mut s, off(40.0)).contains("mass -5 kg"));
        assert!(refused(&mut s, ActionSpec::SetMass(f64::NAN)).contains("NaN"));
        let mut r = sim("Rapier()", "");
        assert!(refused(&mut r, off(34.0)).contains("chassis"));
        // A scene event still to come counts: at 30 s it takes 20 kg off.
        let mut s = sim(
            "Analytic()",
            "(at_s: 30.0, action: AddPayload(mass_kg: -20.0))",
        );
        let e = refused(&mut s, ActionSpec::SetMass(15.0));
        assert!(e.contains("by the scene's event at t = 30 s"), "{e}");
        s.schedule(Some("r"), ActionSpec::SetMass(25.0)).unwrap();
    }
}
