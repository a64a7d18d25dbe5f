//! The selected robot's controller as the panel shows and changes it: each robot's spec and
//! supply, the panel read from the selected one, and what "apply", Tab and "apply and reset" do to
//! it (only what the user changed; `settings` decides the spec). Acts through `Sim`; draws nothing.

use super::*;

/// One robot's controller as the session knows it: the spec it runs and its supply.
#[derive(Debug, Clone)]
pub(super) struct RobotControl {
    pub(super) spec: ControllerSpec,
    pub(super) voltage_limit_v: f64,
    /// Its adaptive law before it was switched to fixed gains, to go back to.
    pub(super) last_adaptive: Option<AdaptiveSpec>,
}

/// Each robot's controller as `scene` gives it, with the supply `sim` resolved.
pub(super) fn controls_of(scene: &Scene, sim: &Sim) -> Vec<RobotControl> {
    scene
        .robots
        .iter()
        .zip(sim.robot_params())
        .map(|(r, p)| RobotControl {
            spec: r.controller.clone(),
            voltage_limit_v: p.voltage_limit_v,
            last_adaptive: None,
        })
        .collect()
}

impl Session {
    /// The selected robot's index in scene order.
    pub(super) fn selected(&self) -> usize {
        self.sim
            .robot_names()
            .iter()
            .position(|n| *n == self.robot)
            .unwrap_or(0)
    }

    /// The selected robot's controller.
    pub(super) fn control(&self) -> Option<&RobotControl> {
        self.controls.get(self.selected())
    }

    /// The panel shows the selected robot's own settings, as they are now.
    pub(super) fn sync_panel(&mut self) {
        let i = self.selected();
        let Some(c) = self.controls.get(i) else {
            return;
        };
        let encoders = self
            .scene
            .robots
            .get(i)
            .is_some_and(|r| matches!(r.sensor, crate::scene::SensorSpec::Encoders { .. }));
        let rollers = matches!(&self.scene.plant, crate::scene::PlantSpec::Rapier(r)
            if r.wheels == crate::scene::WheelSpec::Rollers);
        let shown = Settings::of(&c.spec, c.voltage_limit_v, encoders, rollers);
        self.panel.settings = shown.clone();
        self.panel.loaded = shown;
    }

    /// The panel's changes to the selected robot's controller, applied now, starting from its
    /// estimates now; nothing else of it changes, and nothing at all when nothing was changed.
    pub(super) fn apply_controller(&mut self) -> Result<(), AppError> {
        let (settings, loaded) = (self.panel.settings.clone(), self.panel.loaded.clone());
        if !settings.controller_changed(&loaded) {
            return Ok(());
        }
        self.set_spec(&settings, &loaded)?;
        self.sync_panel();
        Ok(())
    }

    /// Builds the selected robot's controller from `settings` (edited from `loaded`).
    fn set_spec(&mut self, settings: &Settings, loaded: &Settings) -> Result<(), AppError> {
        let i = self.selected();
        let Some(c) = self.controls.get(i).cloned() else {
            return Ok(());
        };
        let est = self
            .sim
            .snapshot_robot(&self.robot)
            .and_then(|r| r.estimates)
            .map(|e| [e.m_hat_kg, e.j_hat_kg_m2, e.k_hat_n]);
        let spec = settings.apply(loaded, &c.spec, c.last_adaptive.as_ref(), est);
        let voltage_limit_v = if settings.voltage_limit_v != loaded.voltage_limit_v {
            settings.voltage_limit_v
        } else {
            c.voltage_limit_v
        };
        let mut params = self.sim.robot_params().get(i).copied().unwrap_or_default();
        params.voltage_limit_v = voltage_limit_v;
        let set = crate::recording::SessionAction::SetController {
            robot: self.robot.clone(),
            spec: spec.clone(),
            params,
        };
        if self.act_on(set)?.is_none() {
            return Ok(());
        }
        let last_adaptive = match (&c.spec, &spec) {
            (ControllerSpec::Adaptive(a), ControllerSpec::Fixed(_)) => Some(a.clone()),
            _ => c.last_adaptive,
        };
        self.controls[i] = RobotControl {
            spec,
            voltage_limit_v,
            last_adaptive,
        };
        Ok(())
    }

    /// Tab: the selected robot's adaptive law ⇄ fixed gains (a voltage script: the adaptive
    /// law), the estimates frozen where they are, nothing else of its settings changed. Edits
    /// in the panel not yet applied stay edits.
    pub(super) fn switch_controller(&mut self) -> Result<(), AppError> {
        let loaded = self.panel.loaded.clone();
        let switched = Settings {
            law: match loaded.law {
                Law::Adaptive => Law::Fixed,
                Law::Fixed | Law::Script => Law::Adaptive,
            },
            ..loaded.clone()
        };
        let edits = self.panel.settings.clone();
        self.set_spec(&switched, &loaded)?;
        self.sync_panel();
        // The pending edits on top of the new law.
        self.panel.settings = Settings {
            law: self.panel.loaded.law,
            ..edits
        };
        Ok(())
    }

    /// The panel's settings applied to the scene and the scene reloaded: the sensor and wheel
    /// model (scene-wide) when changed, and the selected robot's controller where the panel
    /// differs from the scene's own, from the scene's initial estimates.
    pub(super) fn apply_and_reset(&mut self) -> Result<(), AppError> {
        let (settings, loaded) = (self.panel.settings.clone(), self.panel.loaded.clone());
        let mut scene = self.scene.clone();
        if settings.encoders != loaded.encoders {
            for r in &mut scene.robots {
                r.sensor = if settings.encoders {
                    crate::scene::SensorSpec::Encoders {
                        pulses_per_rev: 300,
                        quadrature: true,
                        velocity_window_s: 0.05,
                    }
                } else {
                    crate::scene::SensorSpec::Truth
                };
            }
        }
        if settings.rollers != loaded.rollers
            && let crate::scene::PlantSpec::Rapier(r) = &mut scene.plant
        {
            if settings.rollers {
                scene = scene.on_roller_wheels();
            } else {
                r.wheels = crate::scene::WheelSpec::Contact;
            }
        }
        let i = self.selected();
        let limit_now = self.control().map(|c| c.voltage_limit_v);
        if let Some(r) = scene.robots.get_mut(i) {
            let own_limit = self.sim.robot_params().get(i).map(|p| p.voltage_limit_v);
            let own = Settings::of(
                &r.controller,
                own_limit.or(limit_now).unwrap_or(settings.voltage_limit_v),
                settings.encoders,
                settings.rollers,
            );
            if settings.controller_changed(&own) {
                r.controller = settings.apply(&own, &r.controller, None, None);
            }
            if Some(settings.voltage_limit_v) != own_limit {
                r.params.voltage_limit_v = Some(settings.voltage_limit_v);
            }
        }
        self.load(scene)
    }
}
