//! `rollers` wheels: each wheel one multibody, the hub its root and two staggered rows of barrel
//! rollers turning freely on revolute joints, and a joint between the ground and the hub that
//! carries F_T·tanh(v/v_s) (see [`RollerSlide`] and the plant's module docs). This file builds
//! them, seats each row's link under the hub, reads the wheel's normal force for the friction's
//! limit and turns the rollers that are off the ground; which roller touches the ground is the
//! contact hook's (`hook.rs`).
//!
//! A wheel has eight rollers but its multibody only two roller links, one per row: the link stands
//! for whichever roller of its row is nearest straight down, and is re-seated on the next roller of
//! the row when the hub has turned that one nearer (at 45° from the bottom, where neither roller
//! touches: the ground contact is kept within 23°, on the other row's roller). The six rollers off
//! the ground only spin down under their joint friction, which is integrated here, and their mass
//! rides on the hub (and most of the links' too: see `LINK_MASS_SHARE`). A wheel is then a multibody of 8 degrees of freedom instead of 14, and Rapier
//! rebuilds and factors its mass matrix every step (with eight links, most of a roller step). Obstacles meet the wheel's envelope (a round cylinder on the hub), not the rollers.

use super::*;

/// The plant step of the `rollers` model (s). The kinematics and closed-loop figures hold at 1 ms
/// and at 0.5 ms alike; at 2 ms the robot bounces off the ground.
pub const ROLLERS_DT_S: f64 = 1e-3;
/// Rollers per row (two rows per wheel).
pub(super) const ROLLERS_PER_ROW: usize = 4;
pub(super) const ROLLER_MASS_KG: f64 = 0.01;
/// Reflected inertia added to each roller's spin (kg·m²; Rapier's multibody `armature`, as the
/// roller's axle and bearing would add). A bare 10 g roller spins with 4.2e-6 kg·m²; against the
/// 35 kg chassis Rapier's solver then overshoots the roller's friction impulse and the spin
/// oscillates with period two steps, doubling each step until the contact slides at μ·N (seen at
/// 0.5 ms). With 5e-6 commanded twists were still off by up to 57 %; 1e-5 held the translations
/// within 0.2 % at 0.5 and 1 ms; 2e-5 leaves a margin. Spinning a roller up from rest to a 0.2 m/s
/// strafe then takes ½·I·ω² ≈ 0.6 mJ, which the motors hardly notice.
pub(super) const ROLLER_ARMATURE_KG_M2: f64 = 2e-5;
/// Distance of the roller axes from the hub axis, as a share of the wheel radius.
pub(super) const ROLLER_CENTRE_RADIUS: f64 = 0.5;
/// Each roller spans ±43° about its centre; the rollers of one row are 90° apart and the other row
/// is turned by 45°, so every direction is covered twice except at the roller ends. On the ground
/// only the middle ±23° of each roller is used (see `RollerGroundContacts`).
pub(super) const ROLLER_HALF_ANGLE_RAD: f64 = 43.0 * std::f64::consts::PI / 180.0;
/// The two rows sit this far either side of the wheel's mid-plane (m).
pub(super) const ROLLER_ROW_OFFSET_M: f64 = 0.0;
/// Roller surface friction; combined by `Min`, the ground's μ decides.
pub(super) const ROLLER_SURFACE_MU: f32 = 100.0;

/// The transverse friction of a `rollers` wheel: a joint between the ground and the hub with a
/// force-based velocity motor along the roller axis t_i, min(F_T, μ·N)·tanh(v/v_s) as on `contact`
/// wheels, re-anchored under the hub every step, while the rollers themselves turn freely.
///
/// It was the roller joints' damping before (F_T·ρ² times the secant, each roller its share of the
/// wheel's load of the last step). At a hand-over, with both rows' rollers 22–23° from the bottom,
/// Rapier's solver moves the load from one roller to the other from step to step (shares 1/0, ½/½,
/// 0/1 in consecutive steps): the damping sat on the roller that had carried the load, often not
/// the one carrying it now, and a wheel resting there lost about half its F_T. Measured open loop
/// on a robot whose unpowered wheel stopped at a hand-over after a spin (0 / 8 / −8 V, F = 4 / 5 N):
/// 26 % RMS off model (4), the robot sliding at twice the model's speed for 0.4 s at a time.
/// The time constant of the normal force a `rollers` wheel's F_T limit μ·N uses (s).
const NORMAL_SMOOTHING_S: f32 = 0.01;

#[derive(Debug, serde::Serialize, serde::Deserialize)]
pub(super) struct RollerSlide {
    pub(super) joint: ImpulseJointHandle,
    /// The wheel's normal force of the last step (N), from its rollers' contacts.
    pub(super) normal_n: f32,
}

/// The barrel of every roller of a robot's wheels (see `Barrel`).
pub(super) fn roller_shape(params: &RobotParams) -> SharedShape {
    let r = params.wheel_radius_m;
    SharedShape::new(Barrel {
        envelope_radius: r as f32,
        axis_offset: (ROLLER_CENTRE_RADIUS * r) as f32,
        half_length: (r * ROLLER_HALF_ANGLE_RAD.sin()) as f32,
    })
}

impl RapierPlant {
    /// Two staggered rows of barrel rollers on the hub, each row one link on a revolute multibody
    /// joint about the roller's own axis (the wheel's tangent there), free, and the wheel's
    /// [`RollerSlide`]. A roller's surface is the part of the sphere of radius r around the hub
    /// centre that its sector covers, ρ(s) = √(r² − s²) − R_c at distance s along its axis, so the
    /// wheel's envelope stays round.
    pub(super) fn add_rollers(
        &mut self,
        wheel: &mut Wheel,
        wheel_pose: Pose,
        params: &RobotParams,
    ) {
        let r = params.wheel_radius_m;
        let rc = ROLLER_CENTRE_RADIUS * r;
        let rho0 = r - rc;
        let shape = roller_shape(params);
        let props = roller_link_mass_properties(r);
        for row in 0..2 {
            let axial = if row == 0 {
                ROLLER_ROW_OFFSET_M
            } else {
                -ROLLER_ROW_OFFSET_M
            };
            for j in 0..ROLLERS_PER_ROW {
                let beta =
                    std::f64::consts::TAU * (j as f64 + 0.5 * row as f64) / ROLLERS_PER_ROW as f64;
                // In the hub frame (x = hub axis): centre, outward normal n, roller axis t = x̂ × n.
                let n = Vector::new(0.0, beta.cos() as f32, beta.sin() as f32);
                let t = Vector::X.cross(n);
                wheel.rollers.push(Roller {
                    frame: Pose::from_parts(
                        Vector::X * axial as f32 + n * rc as f32,
                        Rotation::from_mat3(&Mat3::from_cols(t, n, t.cross(n))),
                    ),
                    angle_rad: 0.0,
                    rate_rad_s: 0.0,
                });
            }
        }
        let (hub_index, hub_generation) = wheel.body.into_raw_parts();
        let groups = InteractionGroups::new(WHEEL_GROUP, GROUND_GROUP, InteractionTestMode::And);
        for row in 0..2 {
            let (seated, _) = seat_under(wheel_pose.rotation, row);
            let frame = wheel.rollers[seated].frame;
            let body = self.world.insert_body(
                RigidBodyBuilder::dynamic()
                    .pose(wheel_pose * frame)
                    .additional_mass_properties(props)
                    .can_sleep(false)
                    .allow_fast_rotation(true),
            );
            self.world.insert_collider(
                ColliderBuilder::new(shape.clone())
                    .density(0.0)
                    // The hub this roller turns on, for the ground-contact hook.
                    .user_data(u128::from(hub_index) | (u128::from(hub_generation) << 32))
                    .active_hooks(ActiveHooks::MODIFY_SOLVER_CONTACTS)
                    .friction(ROLLER_SURFACE_MU)
                    .friction_combine_rule(CoefficientCombineRule::Min)
                    .collision_groups(groups),
                Some(body),
            );
            let joint = GenericJointBuilder::new(JointAxesMask::LOCKED_REVOLUTE_AXES)
                .local_frame1(frame)
                .local_frame2(Pose::IDENTITY)
                .build();
            if let Some(h) = self.world.insert_multibody_joint(wheel.body, body, joint) {
                wheel.roller_joint.get_or_insert(h);
            }
            wheel.row_links.push(RowLink {
                body,
                link_id: 0,
                dof: 0,
                seated,
            });
        }
        // The wheel's envelope for obstacles: the rollers sweep a torus around the hub (centres on
        // a circle of radius R_c, radius r − R_c across), whose convex hull is a disc of radius R_c
        // rounded by r − R_c. Parry's cylinders stand on their y axis; the hub axis is x.
        self.world.insert_collider(
            ColliderBuilder::round_cylinder(1e-4, rc as f32, rho0 as f32)
                .rotation(Vector::Z * -std::f32::consts::FRAC_PI_2)
                .density(0.0)
                .friction(OBSTACLE_MU)
                .collision_groups(InteractionGroups::new(
                    WHEEL_GROUP,
                    OBSTACLE_GROUP,
                    InteractionTestMode::And,
                )),
            Some(wheel.body),
        );
        // F_T between the ground and the hub, as on `contact` wheels: a force-based motor along the
        // roller axis whose damping and limit `drive` sets every step (see `RollerSlide`).
        let joint = GenericJointBuilder::new(JointAxesMask::empty())
            .motor_model(JointAxis::LinX, MotorModel::ForceBased)
            .motor_velocity(JointAxis::LinX, 0.0, 0.0)
            .motor_max_force(JointAxis::LinX, 0.0)
            .contacts_enabled(true)
            .build();
        wheel.slide = Some(RollerSlide {
            joint: self
                .world
                .insert_impulse_joint(self.ground, wheel.body, joint),
            normal_n: (params.mass_kg * 9.81 / 3.0) as f32,
        });
        // Free rollers: zero damping (Rapier gives multibody joints 0.1) and the spin armature.
        let Some((mb, _)) = wheel
            .roller_joint
            .and_then(|h| self.world.multibody_joints.get_mut(h))
        else {
            return;
        };
        mb.damping_mut().fill(0.0);
        for link in &mut wheel.row_links {
            if let Some(l) = mb.links().find(|l| l.rigid_body_handle() == link.body) {
                (link.link_id, link.dof) = (l.link_id(), l.assembly_id());
            }
            mb.armature_mut()[link.dof] = ROLLER_ARMATURE_KG_M2 as f32;
        }
    }

    /// Re-seats each row's link of robot `ri` on the roller of its row nearest straight down,
    /// before a step: the outgoing roller keeps its angle and spin, the incoming one brings its
    /// own, and the link's body is moved to where that roller sits on the hub.
    pub(super) fn seat_rollers(&mut self, ri: usize) {
        let world = &mut self.world;
        for w in &mut self.robots[ri].wheels {
            let Some((mb, _)) = w
                .roller_joint
                .and_then(|h| world.multibody_joints.get_mut(h))
            else {
                continue;
            };
            let hub_rotation = *world.bodies[w.body].rotation();
            let mut moved = false;
            for (row, link) in w.row_links.iter_mut().enumerate() {
                let (seat, off) = seat_under(hub_rotation, row);
                if seat == link.seated
                    || off > std::f64::consts::FRAC_PI_4 - 0.5 * RESEAT_MARGIN_RAD
                {
                    continue;
                }
                // The outgoing roller's angle and spin were kept after the last step (`turn_rollers`).
                let incoming = &w.rollers[seat];
                let Some(l) = mb.link_mut(link.link_id) else {
                    continue;
                };
                l.joint.data.local_frame1 = incoming.frame;
                // Joint coordinates are f32: keep the angle small.
                let q = wrap_angle(incoming.angle_rad) as f32;
                let dq = q - l.joint.coords()[3];
                l.joint.apply_displacement(&[dq]);
                mb.generalized_velocity_mut()[link.dof] = incoming.rate_rad_s as f32;
                link.seated = seat;
                moved = true;
            }
            if moved {
                mb.forward_kinematics(&world.bodies, true);
                let hub = &world.bodies[w.body];
                let (hub_angvel, hub_rot) = (hub.angvel(), *hub.rotation());
                let at: Vec<_> = w
                    .row_links
                    .iter()
                    .filter_map(|link| {
                        let pose = *mb.link(link.link_id)?.local_to_world();
                        let spin = f64::from(mb.generalized_velocity()[link.dof]);
                        let axis = hub_rot * w.rollers[link.seated].frame.rotation * Vector::X;
                        let angvel = hub_angvel + axis * spin as f32;
                        Some((
                            link.body,
                            pose,
                            hub.velocity_at_point(pose.translation),
                            angvel,
                        ))
                    })
                    .collect();
                // Through the setters, so that the colliders follow before the next collision pass.
                for (body, pose, linvel, angvel) in at {
                    if let Some(b) = world.bodies.get_mut(body) {
                        b.set_position(pose, false);
                        b.set_linvel(linvel, false);
                        b.set_angvel(angvel, false);
                    }
                }
            }
        }
    }

    /// The normal force on each wheel of robot `ri` from this step's roller contacts, for the next
    /// step's F_T limit μ·N. Only the rollers inside the hook's angle count: a roller past it kept
    /// no solver contact, and its manifold keeps the impulse of its last step on the ground.
    pub(super) fn read_roller_normals(&mut self, ri: usize, dt: f32) {
        let cos_keep = KEEP_ANGLE_RAD.cos() as f32;
        let world = &self.world;
        for w in &mut self.robots[ri].wheels {
            let Some(slide) = w.slide.as_mut() else {
                continue;
            };
            let hub = &world.bodies[w.body];
            let impulse: f32 = w
                .row_links
                .iter()
                .map(|link| &world.bodies[link.body])
                .filter(|body| cos_from_straight_down(hub, body) >= cos_keep)
                .filter_map(|body| body.colliders().first())
                .filter_map(|&c| world.narrow_phase.contact_pair(c, self.ground_collider))
                .filter(|pair| pair.has_any_active_contact())
                .map(|pair| pair.total_impulse().z.abs())
                .sum();
            // Smoothed: the solver moves the load between the two rows' rollers and the wheel
            // bounces on them from step to step (0–300 N a step against 114 N on average,
            // measured at a hand-over), and a step at N = 0 would lose F_T for that step.
            let a = (dt / NORMAL_SMOOTHING_S).min(1.0);
            slide.normal_n += a * (impulse / dt - slide.normal_n);
        }
    }

    /// After a step: each roller's angle about its own axis, read from its link for the seated
    /// ones; the rollers off the ground spin down as a bearing friction F_T·ρ at the roller's end
    /// would stop them (an airborne roller is never nearer the bottom than 45°, where ρ is
    /// smaller), so that a roller meets the ground again with the spin a real one would have.
    pub(super) fn turn_rollers(&mut self, ri: usize, dt_s: f64) {
        let robot = &mut self.robots[ri];
        let ft = drive::WheelFriction::of(robot.friction).transverse_n;
        let r = robot.params.wheel_radius_m;
        let rho_end = r * ROLLER_HALF_ANGLE_RAD.cos() - ROLLER_CENTRE_RADIUS * r;
        let inertia = roller_inertia_kg_m2(r).0 + ROLLER_ARMATURE_KG_M2;
        let dw = ft * rho_end / inertia * dt_s;
        for w in &mut robot.wheels {
            let Some((mb, _)) = w
                .roller_joint
                .and_then(|h| self.world.multibody_joints.get(h))
            else {
                continue;
            };
            let hub_rot = *self.world.bodies[w.body].rotation();
            for (i, roller) in w.rollers.iter_mut().enumerate() {
                if let Some(link) = w.row_links.iter().find(|l| l.seated == i) {
                    let q = (hub_rot * roller.frame.rotation).inverse()
                        * *self.world.bodies[link.body].rotation();
                    let raw = 2.0 * f64::from(q.x).atan2(f64::from(q.w));
                    roller.angle_rad += wrap_angle(raw - roller.angle_rad);
                    roller.rate_rad_s = f64::from(mb.generalized_velocity()[link.dof]);
                } else {
                    let w0 = roller.rate_rad_s;
                    let w1 = w0.signum() * (w0.abs() - dw).max(0.0);
                    roller.angle_rad += 0.5 * (w0 + w1) * dt_s;
                    roller.rate_rad_s = w1;
                }
            }
        }
    }

    /// Spin rates (rad/s) of wheel `wheel`'s rollers about their own axes, relative to the hub;
    /// empty for `contact` wheels.
    pub fn roller_rates_rad_s(&self, robot: usize, wheel: usize) -> Vec<f64> {
        self.robots[robot].wheels[wheel]
            .rollers
            .iter()
            .map(|r| r.rate_rad_s)
            .collect()
    }
}

/// The roller of row `row` (its index in the wheel's `rollers`) whose centre is nearest straight
/// down for a hub turned to `hub_rotation` (world frame; the hub axis is its x), and how far that
/// centre is from straight down (rad, at most 45°).
fn seat_under(hub_rotation: Rotation, row: usize) -> (usize, f64) {
    let down = hub_rotation.inverse() * -Vector::Z;
    let beta = f64::from(down.z).atan2(f64::from(down.y));
    let per_row = ROLLERS_PER_ROW as f64;
    let x = beta / std::f64::consts::TAU * per_row - 0.5 * row as f64;
    let j = x.round();
    let off = (x - j).abs() * std::f64::consts::TAU / per_row;
    (row * ROLLERS_PER_ROW + j.rem_euclid(per_row) as usize, off)
}

/// A row's link moves to the next roller only once that one is this much nearer the bottom than
/// the seated one (rad): a hub at rest with two rollers of a row 45° either side must not swap
/// them every step.
const RESEAT_MARGIN_RAD: f64 = 1.0 * std::f64::consts::PI / 180.0;

/// A roller's inertia (kg·m²) about its own axis and across it: a cylinder of the barrel's mid
/// radius and its length.
fn roller_inertia_kg_m2(wheel_radius_m: f64) -> (f64, f64) {
    let rho0 = (1.0 - ROLLER_CENTRE_RADIUS) * wheel_radius_m;
    let s_max = wheel_radius_m * ROLLER_HALF_ANGLE_RAD.sin();
    let m = ROLLER_MASS_KG;
    (
        0.5 * m * rho0 * rho0,
        m * (3.0 * rho0 * rho0 + 4.0 * s_max * s_max) / 12.0,
    )
}

/// The share of its roller's mass (and of its inertia across its axis) that a roller link
/// carries; the rest rides on the hub, spread around it. A link sits below the hub, and a wheel
/// whose mass is off its axis is turned by gravity: with whole rollers as links, a robot strafing
/// along one hub axis (that wheel idle, held only by its motor's damping) crept 4 mm/s sideways and
/// turned 1.1° in 15 s. The roller's spin inertia about its own axis stays on the link.
const LINK_MASS_SHARE: f64 = 0.01;

/// A roller link's mass properties in its own frame (axis x).
fn roller_link_mass_properties(wheel_radius_m: f64) -> MassProperties {
    let (spin, transverse) = roller_inertia_kg_m2(wheel_radius_m);
    let s = LINK_MASS_SHARE;
    MassProperties::new(
        Vector::ZERO,
        (s * ROLLER_MASS_KG) as f32,
        v3(spin, s * transverse, s * transverse),
    )
}

/// What the hub carries of its rollers: their mass less the links' shares, spread evenly around
/// it at R_c — mass (kg) and inertia (kg·m²) about the hub axis and about an axis in the wheel's
/// plane.
pub(super) fn rollers_on_hub(wheel_radius_m: f64) -> (f64, f64, f64) {
    let n = (2 * ROLLERS_PER_ROW) as f64 - 2.0 * LINK_MASS_SHARE;
    let rc = ROLLER_CENTRE_RADIUS * wheel_radius_m;
    let (spin, transverse) = roller_inertia_kg_m2(wheel_radius_m);
    let m = ROLLER_MASS_KG;
    // About the hub axis each roller's transverse axis is parallel to it; about an axis in the
    // wheel's plane, averaged around the ring, half the ring term and the mean of its own two.
    let axial = n * (m * rc * rc + transverse);
    let planar = n * 0.5 * (m * rc * rc + spin + transverse);
    (n * m, axial, planar)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plant::{Friction, Plant, RapierSettings, RobotState};
    use crate::robot::RobotParams;

    /// Driving straight ahead turns wheels 2 and 3 through several roller pitches: their row links
    /// must be re-seated as they go, each standing within 46° of straight down at every step, on a
    /// wheel of 8 degrees of freedom, while all eight rollers keep their angles for drawing.
    #[test]
    fn each_row_link_stays_on_the_roller_nearest_the_ground_as_the_hub_turns() {
        let mut plant = RapierPlant::new(
            RapierSettings {
                wheels: WheelModel::Rollers,
                ..RapierSettings::default()
            },
            ROLLERS_DT_S,
            [(RobotParams::PAPER, Friction::None, RobotState::default())],
        );
        plant.set_voltages(0, [0.0, 8.0, -8.0]);
        let mut seats = std::collections::BTreeSet::new();
        // Re-seated before a step once the seated roller is half the margin past 45°; a step
        // turns these hubs by under 0.5°.
        let limit = (45.5f64.to_radians() + 0.5 * RESEAT_MARGIN_RAD).cos() as f32;
        for _ in 0..3000 {
            plant.step(ROLLERS_DT_S).unwrap();
            for (wi, w) in plant.robots[0].wheels.iter().enumerate() {
                let hub = &plant.world.bodies[w.body];
                for link in &w.row_links {
                    let cos = cos_from_straight_down(hub, &plant.world.bodies[link.body]);
                    assert!(
                        cos >= limit,
                        "wheel {wi}: a row link {} rad from the bottom",
                        cos.acos()
                    );
                    seats.insert((wi, link.seated));
                }
                let (mb, _) = plant
                    .world
                    .multibody_joints
                    .get(w.roller_joint.unwrap())
                    .unwrap();
                assert_eq!(mb.ndofs(), 8);
            }
        }
        let turned = plant.wheel_angles_rad(0);
        assert!(turned[1].abs() > 2.0 && turned[2].abs() > 2.0, "{turned:?}");
        // Each of wheels 2 and 3 turned over 2 rad (more than a full pitch of each row): most of
        // their eight rollers have been seated.
        for wi in [1, 2] {
            let n = seats.iter().filter(|(w, _)| *w == wi).count();
            assert!(n >= 6, "wheel {wi}: only {n} rollers were ever seated");
        }
        assert_eq!(
            plant
                .roller_angles_rad(0)
                .iter()
                .map(Vec::len)
                .collect::<Vec<_>>(),
            [8, 8, 8]
        );
    }
}
