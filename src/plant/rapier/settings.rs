//! What a Rapier plant is built from: the wheel model, the settings of a world (ground, zones,
//! obstacles, substeps) and the share of a robot's mass its chassis keeps. Plain data; the world is
//! `mod.rs`'s.

use super::*;

/// How the wheels touch the ground.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum WheelModel {
    /// One round collider per wheel, anisotropic friction by joint motors (fast).
    Contact,
    /// Passive barrel rollers in two staggered rows on each hub, one multibody per wheel (realistic).
    Rollers,
}

impl WheelModel {
    /// The lightest wheel this model can build (kg): a roller wheel's hub carries what its
    /// rollers leave.
    pub fn min_wheel_mass_kg(self) -> f64 {
        match self {
            WheelModel::Contact => 0.0,
            WheelModel::Rollers => (2 * ROLLERS_PER_ROW) as f64 * ROLLER_MASS_KG,
        }
    }

    /// The coarsest plant step this wheel model takes (s), when `dt_s` is coarser than that.
    pub fn max_step_exceeded(self, dt_s: f64) -> Option<f64> {
        let max_s = match self {
            WheelModel::Contact => return None,
            WheelModel::Rollers => ROLLERS_DT_S,
        };
        (dt_s > max_s * (1.0 + 1e-9)).then_some(max_s)
    }

    /// Rapier substeps per plant step unless a scene says otherwise. With one, the solver leaves
    /// the soft hub joints and roller contacts loose enough that a wheel bounces (its normal force
    /// 0–300 N from step to step against 114 N) and a robot creeping at a few v_s against F_T moves
    /// unlike model (4): measured open loop (steps of 4–10 V, F_W / F_T = 4 / 4 N, three start
    /// headings), the worst twist component 2.6 % RMS off the model on `contact` wheels at one
    /// substep and 1.0 % at two; 7.0 % on rollers at two and 1.1 % at three (docs/model.md).
    pub fn default_substeps(self) -> usize {
        match self {
            WheelModel::Contact => 2,
            WheelModel::Rollers => 3,
        }
    }
}

/// The chassis's mass (kg) and inertia about the vertical (kg·m²) of a robot whose wheels weigh
/// `wheel_mass_kg` each and whose payloads weigh `payload_kg` with `payload_kg_m2`: what is left of
/// its total mass and inertia. Both must be positive for Rapier to build it truthfully.
pub fn chassis_share(
    params: &RobotParams,
    wheel_mass_kg: f64,
    payload_kg: f64,
    payload_kg_m2: f64,
) -> (f64, f64) {
    let (m_w, r, l) = (wheel_mass_kg, params.wheel_radius_m, params.base_radius_m);
    (
        params.mass_kg - 3.0 * m_w - payload_kg,
        params.inertia_kg_m2 - 3.0 * (m_w * l * l + 0.25 * m_w * r * r) - payload_kg_m2,
    )
}

/// A rectangle of ground with its own friction coefficient (ice, carpet).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Zone {
    /// The corner of least x and y (m, world frame).
    pub min_m: [f64; 2],
    /// The corner of greatest x and y (m, world frame).
    pub max_m: [f64; 2],
    /// Friction coefficient of the wheels on this patch.
    pub mu: f64,
}

/// A static box standing on the ground.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Obstacle {
    /// Centre of its footprint, (x, y) (m, world frame).
    pub center_m: [f64; 2],
    /// Half its size along its own x, y and up (m); it stands on the ground, its centre
    /// `half_extents_m[2]` up.
    pub half_extents_m: [f64; 3],
    /// Its heading about the vertical (rad).
    pub yaw_rad: f64,
}

/// Settings of the Rapier plant shared by all its robots.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RapierSettings {
    /// How the wheels touch the ground.
    pub wheels: WheelModel,
    /// Ground friction coefficient outside zones (the wheels' grip).
    pub ground_mu: f64,
    /// Patches of ground with their own friction coefficient.
    pub zones: Vec<Zone>,
    /// Mass of each wheel (kg), part of the robot's total mass m.
    pub wheel_mass_kg: f64,
    /// Rapier substeps per step (`num_solver_iterations`); `None`: the wheel model's
    /// [`WheelModel::default_substeps`].
    pub substeps: Option<usize>,
    /// Whether robots collide with each other.
    pub robots_collide: bool,
    /// Static boxes and walls; robots' chassis and wheels collide with them.
    pub obstacles: Vec<Obstacle>,
}

impl Default for RapierSettings {
    fn default() -> Self {
        RapierSettings {
            wheels: WheelModel::Contact,
            ground_mu: 1.0,
            zones: Vec::new(),
            wheel_mass_kg: 0.5,
            substeps: None,
            robots_collide: true,
            obstacles: Vec::new(),
        }
    }
}
