//! `contact` wheels: one frictionless ball per wheel on the ground, its grip and roller friction a
//! joint between the ground and the wheel, re-anchored at the contact every step, with two
//! force-limited velocity motors (see the plant's module docs). This file builds them and reads
//! their normal forces; the world and the hub torques are the plant's (`mod.rs`).

use super::*;

/// The damping of the friction motors (N·s/m): large enough that they act as velocity constraints.
pub(super) const MOTOR_DAMPING: f32 = 1.0e6;

/// The parts of a `contact` wheel: its ball collider and its friction joint to the ground.
#[derive(Debug, serde::Serialize, serde::Deserialize)]
pub(super) struct ContactWheel {
    pub(super) collider: ColliderHandle,
    pub(super) grip: ImpulseJointHandle,
    /// Normal force of the last step (N).
    pub(super) normal_n: f32,
}

impl RapierPlant {
    /// A ball collider on the hub and its friction joint to the ground (see the module docs).
    pub(super) fn add_contact_wheel(
        &mut self,
        body: RigidBodyHandle,
        params: &RobotParams,
    ) -> ContactWheel {
        let collider = self.world.insert_collider(
            ColliderBuilder::ball(params.wheel_radius_m as f32)
                .density(0.0)
                .friction(0.0)
                .friction_combine_rule(CoefficientCombineRule::Min)
                .collision_groups(InteractionGroups::new(
                    WHEEL_GROUP,
                    SOLID_GROUPS,
                    InteractionTestMode::And,
                )),
            Some(body),
        );
        // x: the roller axis, F_T·tanh(v/v_s) as a force-based motor whose damping `drive` sets
        // every step; y: the grip, a velocity constraint up to μ·N.
        let grip = GenericJointBuilder::new(JointAxesMask::empty())
            .motor_model(JointAxis::LinX, MotorModel::ForceBased)
            .motor_velocity(JointAxis::LinX, 0.0, 0.0)
            .motor_velocity(JointAxis::LinY, 0.0, MOTOR_DAMPING)
            .motor_max_force(JointAxis::LinX, 0.0)
            .motor_max_force(JointAxis::LinY, 0.0)
            // A joint's two bodies stop colliding unless told otherwise: keep the wheel on the ground.
            .contacts_enabled(true)
            .build();
        let grip = self.world.insert_impulse_joint(self.ground, body, grip);
        ContactWheel {
            collider,
            grip,
            normal_n: (params.mass_kg * 9.81 / 3.0) as f32,
        }
    }

    /// Normal forces of `contact` wheels from this step's contact impulses, for the next step's
    /// friction limits.
    pub(super) fn read_normals(&mut self, dt: f32) {
        for robot in &mut self.robots {
            for cw in robot.wheels.iter_mut().filter_map(|w| w.contact.as_mut()) {
                cw.normal_n = self
                    .world
                    .narrow_phase
                    .contact_pair(cw.collider, self.ground_collider)
                    .filter(|c| c.has_any_active_contact())
                    .map_or(0.0, |c| c.total_impulse().z.abs() / dt);
            }
        }
    }
}
