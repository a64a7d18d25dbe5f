//! A Rapier plant as data, for snapshots of a run: the world through Rapier's own serde form
//! (bodies, colliders, joints, multibodies, islands, broad and narrow phase with their contact
//! manifolds and warm-start impulses), and the plant's bookkeeping of robots, wheels, rollers and
//! payloads beside it.
//!
//! Rapier cannot write a shape of its user's (parry's `Custom`): the rollers' barrels. They are
//! written as a stand-in ball and given back on reading, which marks them changed; a world read
//! back steps exactly as the world it was written from all the same (tests/model/snapshots.rs
//! checks it on roller wheels).

use super::*;
use serde::{Deserialize, Deserializer, Serialize, Serializer};

/// [`PhysicsWorld`]'s serde form field for field (the skipped pipelines are workspaces), by
/// reference, so that a world with its barrels replaced is written without copying the rest.
#[derive(Serialize)]
struct WorldRef<'a> {
    gravity: Vector,
    integration_parameters: IntegrationParameters,
    islands: &'a IslandManager,
    broad_phase: &'a BroadPhaseBvh,
    narrow_phase: &'a NarrowPhase,
    bodies: &'a RigidBodySet,
    colliders: &'a ColliderSet,
    impulse_joints: &'a ImpulseJointSet,
    multibody_joints: &'a MultibodyJointSet,
    soft_bodies: &'a SoftBodySet,
}

#[derive(Serialize)]
struct PlantRef<'a> {
    world: WorldRef<'a>,
    ground: RigidBodyHandle,
    ground_collider: ColliderHandle,
    settings: &'a RapierSettings,
    robots: &'a [Robot],
    t_s: f64,
}

#[derive(Deserialize)]
struct PlantData {
    world: PhysicsWorld,
    ground: RigidBodyHandle,
    ground_collider: ColliderHandle,
    settings: RapierSettings,
    robots: Vec<Robot>,
    t_s: f64,
}

impl RapierPlant {
    /// Every roller collider (the barrels), robot by robot, wheel by wheel, row by row, with the
    /// barrel it carries.
    fn roller_colliders(&self) -> Vec<(ColliderHandle, SharedShape)> {
        let mut out = Vec::new();
        for robot in &self.robots {
            let shape = roller_shape(&robot.params);
            for wheel in &robot.wheels {
                for link in &wheel.row_links {
                    if let Some(body) = self.world.bodies.get(link.body) {
                        out.extend(body.colliders().iter().map(|&c| (c, shape.clone())));
                    }
                }
            }
        }
        out
    }

    /// Gives every roller collider its barrel again (a world read back).
    fn give_rollers_their_barrels(&mut self) {
        for (c, shape) in self.roller_colliders() {
            if let Some(c) = self.world.colliders.get_mut(c) {
                c.set_shape(shape);
            }
        }
    }
}

/// The stand-in a barrel is written as: a ball of the wheel's radius.
fn stand_in(shape: &SharedShape) -> SharedShape {
    let r = shape
        .as_shape::<Barrel>()
        .map_or(0.01, |b| b.envelope_radius);
    SharedShape::ball(r)
}

impl Serialize for RapierPlant {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let rollers = self.roller_colliders();
        let replaced;
        let colliders = if rollers.is_empty() {
            &self.world.colliders
        } else {
            let mut c = self.world.colliders.clone();
            for (h, shape) in &rollers {
                if let Some(c) = c.get_mut(*h) {
                    c.set_shape(stand_in(shape));
                }
            }
            replaced = c;
            &replaced
        };
        let w = &self.world;
        PlantRef {
            world: WorldRef {
                gravity: w.gravity,
                integration_parameters: w.integration_parameters,
                islands: &w.islands,
                broad_phase: &w.broad_phase,
                narrow_phase: &w.narrow_phase,
                bodies: &w.bodies,
                colliders,
                impulse_joints: &w.impulse_joints,
                multibody_joints: &w.multibody_joints,
                soft_bodies: &w.soft_bodies,
            },
            ground: self.ground,
            ground_collider: self.ground_collider,
            settings: &self.settings,
            robots: &self.robots,
            t_s: self.t_s,
        }
        .serialize(s)
    }
}

impl<'de> Deserialize<'de> for RapierPlant {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let data = PlantData::deserialize(d)?;
        let mut plant = RapierPlant {
            world: data.world,
            ground: data.ground,
            ground_collider: data.ground_collider,
            settings: data.settings,
            robots: data.robots,
            t_s: data.t_s,
        };
        plant.give_rollers_their_barrels();
        Ok(plant)
    }
}
