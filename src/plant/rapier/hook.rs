//! The contact hook of roller wheels on the ground: only the roller under the hub keeps its ground
//! contact, with the friction of the zone it lies in; and the ground's μ at a point.

use super::*;

/// The ground friction coefficient at (x, y): the last zone that contains the point wins, so
/// scenes can layer patches.
pub(super) fn ground_mu_at(zones: &[Zone], ground_mu: f64, x: f64, y: f64) -> f64 {
    zones
        .iter()
        .rev()
        .find(|z| x >= z.min_m[0] && x <= z.max_m[0] && y >= z.min_m[1] && y <= z.max_m[1])
        .map_or(ground_mu, |z| z.mu)
}

/// cos of the angle between a roller's centre and straight down, seen along its hub's axis (both
/// directions taken in the wheel's plane).
pub(super) fn cos_from_straight_down(hub: &RigidBody, roller: &RigidBody) -> f32 {
    let axis = *hub.rotation() * Vector::X;
    let centre = roller.translation() - hub.translation();
    let centre = (centre - axis * centre.dot(axis)).normalize_or_zero();
    let down = (-Vector::Z + axis * axis.z).normalize_or_zero();
    centre.dot(down)
}

/// A roller keeps its ground contact while its centre is within this angle of straight down: half
/// the 45° pitch of the two staggered rows, and 0.5° more so that the two rollers share the
/// hand-over instead of leaving the wheel unsupported for a step.
pub(super) const KEEP_ANGLE_RAD: f64 = (22.5 + 0.5) * std::f64::consts::PI / 180.0;

/// The contact hook of roller wheels on the ground. Rapier's contacts are soft: a loaded roller
/// sinks 0.05–0.1 mm, so the ends of the neighbouring rollers, a degree or two from the bottom,
/// touch too — ahead of and behind the real contact along the rolling direction. A rigid wheel
/// cannot roll on two points along its rolling direction without slipping, so it jammed: a slow
/// turn in place ran 29 % slow and its centre wandered 17 cm in 25 s. A rigid wheel touches the
/// ground on the roller under its hub only, so only that roller keeps its ground contact (both
/// rollers there are on the round envelope, so the hand-over is smooth), and that contact gets
/// the friction of the ground zone it lies in. Obstacles never meet the rollers (they meet the
/// wheel's envelope on the hub), so the hook sees ground contacts only.
pub(super) struct RollerGroundContacts<'a> {
    pub(super) ground: ColliderHandle,
    pub(super) ground_mu: f64,
    pub(super) zones: &'a [Zone],
    /// cos of `KEEP_ANGLE_RAD`.
    pub(super) cos_keep: f32,
}

impl PhysicsHooks for RollerGroundContacts<'_> {
    fn modify_solver_contacts(&self, ctx: &mut ContactModificationContext) {
        let (roller_collider, roller_body) = if ctx.collider1 == self.ground {
            (ctx.collider2, ctx.rigid_body2)
        } else if ctx.collider2 == self.ground {
            (ctx.collider1, ctx.rigid_body1)
        } else {
            return;
        };
        let (Some(collider), Some(roller)) = (
            ctx.colliders.get(roller_collider),
            roller_body.and_then(|h| ctx.bodies.get(h)),
        ) else {
            return;
        };
        let data = collider.user_data;
        let hub = RigidBodyHandle::from_raw_parts(data as u32, (data >> 32) as u32);
        let Some(hub) = ctx.bodies.get(hub) else {
            return;
        };
        let keep = cos_from_straight_down(hub, roller) >= self.cos_keep;
        let Some(rigid) = ctx.rigid_mut() else {
            return;
        };
        if !keep {
            rigid.solver_contacts.clear();
        } else if let Some(c) = rigid.solver_contacts.first() {
            // Hooks see world-space anchors.
            let (x, y) = (f64::from(c.anchor1.x), f64::from(c.anchor1.y));
            *rigid.friction = ground_mu_at(self.zones, self.ground_mu, x, y) as f32;
        }
    }
}
