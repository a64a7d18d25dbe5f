//! Payloads on the Rapier plant: boxes fixed on top of a chassis as colliders of its body, put on
//! and taken off by scene events; the robot's mass and inertia follow.

use super::*;

/// Payload boxes: side of their square footprint (m) and density (kg/m³), which sets their height.
const PAYLOAD_SIDE_M: f64 = 0.25;
const PAYLOAD_DENSITY_KG_M3: f64 = 800.0;

/// A box fixed on top of a chassis.
#[derive(Debug, serde::Serialize, serde::Deserialize)]
pub(super) struct Payload {
    /// Its box, a collider of the chassis body.
    pub(super) collider: ColliderHandle,
    pub(super) mass_kg: f64,
    pub(super) inertia_kg_m2: f64,
    pub(super) size_m: [f64; 3],
}

impl RapierPlant {
    /// A box of `mass_kg` fixed on top of robot `robot`'s chassis (0.25 m square, as tall as a
    /// density of 800 kg/m³ makes it); the robot's total mass and inertia grow by the payload's.
    fn put_payload(&mut self, robot: usize, mass_kg: f64, inertia_kg_m2: f64) {
        let chassis = self.robots[robot].chassis;
        let side = PAYLOAD_SIDE_M;
        let height = (mass_kg / (PAYLOAD_DENSITY_KG_M3 * side * side)).clamp(0.02, 0.5);
        let j_own = if inertia_kg_m2 > 0.0 {
            inertia_kg_m2
        } else {
            mass_kg * side * side / 6.0
        };
        let i_xy = mass_kg * (side * side + height * height) / 12.0;
        let offset = v3(
            0.0,
            0.0,
            f64::from(CHASSIS_HALF_HEIGHT_M) + 0.5 * height + 0.001,
        );
        let others = if self.settings.robots_collide {
            CHASSIS_GROUP
        } else {
            Group::NONE
        };
        // A collider of the chassis body itself, carrying the payload's mass: rigidly on board.
        // (A body of its own fixed by a joint was held only as stiffly as one solver iteration
        // holds a joint: three 10 kg boxes on a 35 kg robot rocked, and the controller chattered
        // between the voltage limits on 66 % of its ticks.)
        let collider = self.world.insert_collider(
            ColliderBuilder::cuboid(
                (0.5 * side) as f32,
                (0.5 * side) as f32,
                (0.5 * height) as f32,
            )
            .translation(offset)
            .mass_properties(MassProperties::new(
                Vector::ZERO,
                mass_kg as f32,
                v3(i_xy, i_xy, j_own),
            ))
            .collision_groups(InteractionGroups::new(
                CHASSIS_GROUP,
                others | SOLID_GROUPS,
                InteractionTestMode::And,
            )),
            Some(chassis),
        );
        let p = &mut self.robots[robot];
        p.payloads.push(Payload {
            collider,
            mass_kg,
            inertia_kg_m2: j_own,
            size_m: [side, side, height],
        });
        p.params.mass_kg += mass_kg;
        p.params.inertia_kg_m2 += j_own;
    }

    /// Puts a payload on robot `robot` (`mass_kg` > 0) or takes one off: the last payload of
    /// that mass leaves; any other negative change goes to the chassis.
    pub(super) fn change_payload(&mut self, robot: usize, mass_kg: f64, inertia_kg_m2: f64) {
        if mass_kg > 0.0 {
            return self.put_payload(robot, mass_kg, inertia_kg_m2);
        }
        // Taking one off: the last payload of that mass leaves; anything else changes the chassis.
        let last = self.robots[robot]
            .payloads
            .last()
            .map(|p| (p.mass_kg, p.collider));
        if let Some((m, collider)) = last
            && (m + mass_kg).abs() < 1e-9
        {
            if let Some(p) = self.robots[robot].payloads.pop() {
                let params = &mut self.robots[robot].params;
                params.mass_kg -= p.mass_kg;
                params.inertia_kg_m2 -= p.inertia_kg_m2;
            }
            let w = &mut self.world;
            w.colliders.remove(
                collider,
                &mut w.islands,
                &mut w.bodies,
                &mut w.soft_bodies,
                true,
            );
            return;
        }
        let (m, j) = self.mass_properties(robot);
        self.set_mass_properties(robot, m + mass_kg, j + inertia_kg_m2);
    }

    /// Where robot `robot`'s payload boxes are now.
    pub(super) fn payload_boxes(&self, robot: usize) -> Vec<PayloadBox> {
        self.robots[robot]
            .payloads
            .iter()
            .map(|p| {
                let b = self.world.colliders[p.collider].position();
                let (t, x) = (b.translation, b.rotation * Vector::X);
                PayloadBox {
                    center_m: [t.x, t.y, t.z].map(f64::from),
                    size_m: p.size_m,
                    yaw_rad: f64::from(x.y.atan2(x.x)),
                }
            })
            .collect()
    }
}
