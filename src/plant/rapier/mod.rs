//! The Rapier plant: each robot is a chassis body and three wheel bodies on revolute hubs, on a
//! ground plane at z = 0 (z up), stepped by rapier3d.
//!
//! Wheel i sits at L·(cos φ_i, sin φ_i) (docs/model.md). Its hub axis points inward (−t_i), so a positive
//! hub spin ω drives the robot along +D_i and the rim speed is V_i = r·ω, as in eq. (1). The motor
//! model (2) becomes a hub torque r·(α·U − β·r·ω), applied to the wheel and, reversed, to the chassis;
//! the rolling friction F_W of the analytic model is a torque r·F_W·tanh(V_i/v_s) on the hub, V_i the
//! wheel centre's speed along D_i (model (4)'s P(θ)·Z₂; see `drive` for why not the hub's spin).
//!
//! Wheel model `contact`: one ball collider per wheel whose contact with the ground is frictionless
//! (combine rule `Min`); grip and roller friction come from a joint between the ground and the wheel,
//! re-anchored at the contact point every step, with two velocity motors: along the rolling direction
//! a velocity constraint up to μ·N (the grip), and along the roller axis t_i a force-based motor
//! giving min(F_T, μ·N)·tanh(v/v_s) (the rollers' friction, as in model (4)). N is the wheel's normal force of the
//! previous step; both motors are off while the wheel is in the air.
//!
//! Wheel model `rollers`: two staggered rows of four barrel rollers on each hub, each turning freely
//! about its own axis; F_T·tanh(v/v_s) is a joint between the ground and the hub as on `contact`
//! wheels (without the grip, which the rollers' contacts give). Each wheel is one multibody — the hub
//! as its root (tied to the chassis by an impulse joint) and one roller link a row, re-seated on the
//! row's roller nearest the ground as the hub turns (the rollers off the ground spin down by
//! themselves; see `roller_wheels`). The rollers' contacts with the ground are real Rapier contacts
//! with the ground's (or the zone's) μ; a contact hook keeps only the roller under the hub on the
//! ground, as on a rigid wheel (see `RollerGroundContacts`). Obstacles meet the wheel's envelope.
//!
//! Everything Rapier stays in this module: the rest of the crate sees poses and twists in f64.
//! Here: the world, its robots, payloads and the `Plant` interface; `settings` what a world is built
//! from (wheel model, ground, zones, substeps); `drive` the motors before a
//! step; `contact_wheels` and `roller_wheels` the two wheel models; `hook` the rollers' ground
//! contacts; `payloads` the boxes put on the chassis; `contacts` what the robots touch, for
//! drawing.

use super::barrel::Barrel;
mod contact_wheels;
mod contacts;
mod drive;
mod hook;
mod payloads;
mod roller_wheels;
mod saved;
mod settings;
mod transfer;

use contact_wheels::*;
use hook::*;
use payloads::Payload;
pub use roller_wheels::ROLLERS_DT_S;
use roller_wheels::*;
pub use settings::*;
pub use transfer::RobotCargo;

use super::{
    ContactMark, Friction, Looks, PayloadBox, Plant, PlantError, RobotLooks, RobotState,
    RollerLayout,
};
use crate::robot::{RobotParams, Vec3, WHEEL_ANGLES_RAD, wrap_angle};
use rapier3d::prelude::*;

/// Contact penetration Rapier tolerates (m), with `length_unit` = 1 m.
const ALLOWED_PENETRATION_M: f32 = 1.0e-4;
/// Half height of the chassis collider (m); it rides at the wheel centres' height.
const CHASSIS_HALF_HEIGHT_M: f32 = 0.03;
/// Friction of obstacles' surfaces.
const OBSTACLE_MU: f32 = 0.5;
const GROUND_GROUP: Group = Group::GROUP_1;
const CHASSIS_GROUP: Group = Group::GROUP_2;
const WHEEL_GROUP: Group = Group::GROUP_3;
const OBSTACLE_GROUP: Group = Group::GROUP_4;
/// What stands on the ground and the ground itself: chassis, payloads and `contact` wheels meet both.
const SOLID_GROUPS: Group = GROUND_GROUP.union(OBSTACLE_GROUP);

#[derive(Debug, serde::Serialize, serde::Deserialize)]
struct Wheel {
    /// The hub body (for `rollers`, the root of the wheel's multibody).
    body: RigidBodyHandle,
    contact: Option<ContactWheel>,
    /// For `rollers`: the joint that carries F_T between the ground and the hub.
    slide: Option<RollerSlide>,
    /// The wheel's rollers (empty for `contact`), row by row.
    rollers: Vec<Roller>,
    /// One multibody link a row, seated on the roller of its row nearest the ground.
    row_links: Vec<RowLink>,
    /// The multibody joint of the first roller link, to reach the wheel's multibody.
    roller_joint: Option<MultibodyJointHandle>,
    /// Hub axis in the chassis frame (−t_i).
    axis_local: Vector,
    /// The hub frame in the chassis frame: its x axis is the hub axis.
    hub_rotation: Rotation,
    /// Hub angle relative to the chassis (rad), unwrapped step by step.
    angle_rad: f64,
}

/// One roller of a `rollers` wheel.
#[derive(Debug, Clone, Copy, serde::Serialize, serde::Deserialize)]
struct Roller {
    /// Its joint frame on the hub (x its own axis).
    frame: Pose,
    /// Its angle about its own axis (rad, unwrapped step by step).
    angle_rad: f64,
    /// Its spin about its own axis relative to the hub (rad/s).
    rate_rad_s: f64,
}

/// A roller link of a wheel's multibody, standing for one roller of its row at a time.
#[derive(Debug, Clone, Copy, serde::Serialize, serde::Deserialize)]
struct RowLink {
    body: RigidBodyHandle,
    /// Its link in the wheel's multibody and its degree of freedom there.
    link_id: usize,
    dof: usize,
    /// The roller (index in the wheel's `rollers`) it stands for now.
    seated: usize,
}

#[derive(Debug, serde::Serialize, serde::Deserialize)]
struct Robot {
    params: RobotParams,
    friction: Friction,
    chassis: RigidBodyHandle,
    wheels: Vec<Wheel>,
    u_v: [f64; 3],
    /// Continuous heading (rad), unwrapped from the body's yaw step by step.
    theta_rad: f64,
    /// Payload bodies fixed on the chassis, in the order they were put on.
    payloads: Vec<Payload>,
}

/// Robots simulated by Rapier.
pub struct RapierPlant {
    world: PhysicsWorld,
    ground: RigidBodyHandle,
    ground_collider: ColliderHandle,
    settings: RapierSettings,
    robots: Vec<Robot>,
    t_s: f64,
}

impl std::fmt::Debug for RapierPlant {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RapierPlant")
            .field("robots", &self.robots.len())
            .field("t_s", &self.t_s)
            .finish()
    }
}

fn v3(x: f64, y: f64, z: f64) -> Vector {
    Vector::new(x as f32, y as f32, z as f32)
}

impl RapierPlant {
    /// One robot per `(true params, friction, start state)`, all at rest on the ground.
    pub fn new(
        settings: RapierSettings,
        dt_s: f64,
        robots: impl IntoIterator<Item = (RobotParams, Friction, RobotState)>,
    ) -> Self {
        let mut world = PhysicsWorld::new();
        world.gravity = Vector::new(0.0, 0.0, -9.81);
        world.integration_parameters.dt = dt_s as f32;
        world.integration_parameters.num_solver_iterations = settings
            .substeps
            .unwrap_or(settings.wheels.default_substeps())
            .max(1);
        // Rapier lets contacts sink by this much (default 5 mm) before pushing back; the wheels'
        // rolling radius is their centre height, so keep it small.
        world.integration_parameters.normalized_allowed_linear_error = ALLOWED_PENETRATION_M;
        // Stiffer ground contact than Rapier's default (60 Hz, damping ratio 10), under which the
        // 35 kg robot sank 1.6 mm and so rolled 2.8 % slow. 240 Hz / 2 sinks 0.1 mm; 500 Hz jittered.
        world.integration_parameters.static_contact_softness = SpringCoefficients {
            natural_frequency: 240.0,
            damping_ratio: 2.0,
        };
        let ground = world.insert_body(RigidBodyBuilder::fixed());
        let ground_collider = world.insert_collider(
            ColliderBuilder::halfspace(nalgebra::Unit::new_unchecked(Vector::Z))
                // `contact` wheels get their grip from joint motors; rollers from the contacts.
                .friction(match settings.wheels {
                    WheelModel::Contact => 0.0,
                    WheelModel::Rollers => settings.ground_mu as f32,
                })
                .friction_combine_rule(CoefficientCombineRule::Min)
                .collision_groups(InteractionGroups::new(
                    GROUND_GROUP,
                    Group::ALL,
                    InteractionTestMode::And,
                )),
            Some(ground),
        );
        for o in &settings.obstacles {
            let [hx, hy, hz] = o.half_extents_m;
            let pose = Pose::from_parts(
                v3(o.center_m[0], o.center_m[1], hz),
                Rotation::from_rotation_z(o.yaw_rad as f32),
            );
            world.insert_collider(
                ColliderBuilder::cuboid(hx as f32, hy as f32, hz as f32)
                    .position(pose)
                    .friction(OBSTACLE_MU)
                    .collision_groups(InteractionGroups::new(
                        OBSTACLE_GROUP,
                        Group::ALL,
                        InteractionTestMode::And,
                    )),
                Some(ground),
            );
        }
        let mut plant = RapierPlant {
            world,
            ground,
            ground_collider,
            settings,
            robots: Vec::new(),
            t_s: 0.0,
        };
        for (params, friction, state) in robots {
            plant.add_robot(params, friction, state);
        }
        plant
    }

    /// The chassis's share of the robot's mass properties: all but the wheels and the payloads.
    /// Scene checks refuse a robot whose share is not positive; this only keeps Rapier sane.
    fn chassis_mass_properties(
        &self,
        params: &RobotParams,
        payloads: &[Payload],
    ) -> MassProperties {
        let l = params.base_radius_m;
        // The wheels carry m_w each and ½·m_w·r² about the hub, ¼·m_w·r² about the vertical.
        let (pm, pj) = payloads
            .iter()
            .fold((0.0, 0.0), |(m, j), p| (m + p.mass_kg, j + p.inertia_kg_m2));
        let (m_c, j_c) = chassis_share(params, self.settings.wheel_mass_kg, pm, pj);
        let i_xy = 0.25 * m_c * l * l; // a disc of radius L for roll and pitch
        MassProperties::new(
            Vector::ZERO,
            m_c.max(1e-3) as f32,
            v3(i_xy, i_xy, j_c.max(1e-4)),
        )
    }

    fn add_robot(&mut self, params: RobotParams, friction: Friction, state: RobotState) {
        let (r, l) = (params.wheel_radius_m, params.base_radius_m);
        // The chassis rests on the ground if the robot tips over, and meets other chassis if asked.
        let others = if self.settings.robots_collide {
            CHASSIS_GROUP
        } else {
            Group::NONE
        };
        let chassis_groups = InteractionGroups::new(
            CHASSIS_GROUP,
            others | SOLID_GROUPS,
            InteractionTestMode::And,
        );
        let yaw = Rotation::from_rotation_z(state.pose.z as f32);
        let chassis_pose = Pose::from_parts(v3(state.pose.x, state.pose.y, r), yaw);
        let mprops = self.chassis_mass_properties(&params, &[]);
        let chassis = self.world.insert_body(
            RigidBodyBuilder::dynamic()
                .pose(chassis_pose)
                .linvel(v3(state.twist.x, state.twist.y, 0.0))
                .angvel(v3(0.0, 0.0, state.twist.z))
                .additional_mass_properties(mprops)
                .can_sleep(false),
        );
        self.world.insert_collider(
            ColliderBuilder::cylinder(CHASSIS_HALF_HEIGHT_M, (l - r) as f32)
                .rotation(Vector::X * std::f32::consts::FRAC_PI_2)
                .density(0.0)
                .collision_groups(chassis_groups),
            Some(chassis),
        );
        let m_w = self.settings.wheel_mass_kg;
        let wheel_props = MassProperties::new(
            Vector::ZERO,
            m_w as f32,
            v3(0.5 * m_w * r * r, 0.25 * m_w * r * r, 0.25 * m_w * r * r),
        );
        let mut wheels = Vec::with_capacity(3);
        for &phi in &WHEEL_ANGLES_RAD {
            // The wheel's local x axis is the hub axis, pointing inward: Rz(φ + π)·x̂ = −t_i.
            let hub_rot = Rotation::from_rotation_z((phi + std::f64::consts::PI) as f32);
            let hub_local = Pose::from_parts(v3(l * phi.cos(), l * phi.sin(), 0.0), hub_rot);
            let wheel_pose = chassis_pose * hub_local;
            let hub_props = match self.settings.wheels {
                WheelModel::Contact => wheel_props,
                WheelModel::Rollers => {
                    let m_h = m_w - (2 * ROLLERS_PER_ROW) as f64 * ROLLER_MASS_KG;
                    let rh = ROLLER_CENTRE_RADIUS * r;
                    let (m_idle, j_axial, j_planar) = rollers_on_hub(r);
                    MassProperties::new(
                        Vector::ZERO,
                        (m_h + m_idle) as f32,
                        v3(
                            0.5 * m_h * rh * rh + j_axial,
                            0.25 * m_h * rh * rh + j_planar,
                            0.25 * m_h * rh * rh + j_planar,
                        ),
                    )
                }
            };
            let body = self.world.insert_body(
                RigidBodyBuilder::dynamic()
                    .pose(wheel_pose)
                    .additional_mass_properties(hub_props)
                    .can_sleep(false)
                    .allow_fast_rotation(true),
            );
            let hub = GenericJointBuilder::new(JointAxesMask::LOCKED_REVOLUTE_AXES)
                .local_frame1(hub_local)
                .local_frame2(Pose::IDENTITY)
                .contacts_enabled(false)
                .build();
            self.world.insert_impulse_joint(chassis, body, hub);
            let mut wheel = Wheel {
                body,
                contact: None,
                slide: None,
                rollers: Vec::new(),
                row_links: Vec::new(),
                roller_joint: None,
                axis_local: hub_rot * Vector::X,
                hub_rotation: hub_rot,
                angle_rad: 0.0,
            };
            match self.settings.wheels {
                WheelModel::Contact => wheel.contact = Some(self.add_contact_wheel(body, &params)),
                WheelModel::Rollers => self.add_rollers(&mut wheel, wheel_pose, &params),
            }
            wheels.push(wheel);
        }
        self.robots.push(Robot {
            params,
            friction,
            chassis,
            wheels,
            u_v: [0.0; 3],
            theta_rad: state.pose.z,
            payloads: Vec::new(),
        });
    }

    fn roller_layout(&self, robot: usize) -> Option<RollerLayout> {
        if self.settings.wheels != WheelModel::Rollers {
            return None;
        }
        let r = self.robots[robot].params.wheel_radius_m;
        Some(RollerLayout {
            rows: 2,
            per_row: ROLLERS_PER_ROW,
            centre_radius_m: ROLLER_CENTRE_RADIUS * r,
            half_length_m: r * ROLLER_HALF_ANGLE_RAD.sin(),
            envelope_radius_m: r,
        })
    }

    /// Each roller's angle about its own axis (rad), per wheel (empty on `contact` wheels).
    pub fn roller_angles_rad(&self, robot: usize) -> Vec<Vec<f64>> {
        let wheels = &self.robots[robot].wheels;
        if wheels.iter().all(|w| w.rollers.is_empty()) {
            return Vec::new();
        }
        wheels
            .iter()
            .map(|w| w.rollers.iter().map(|r| r.angle_rad).collect())
            .collect()
    }

    fn ground_mu(&self, x: f64, y: f64) -> f64 {
        ground_mu_at(&self.settings.zones, self.settings.ground_mu, x, y)
    }
}

impl Plant for RapierPlant {
    fn name(&self) -> &'static str {
        "rapier"
    }

    fn robot_count(&self) -> usize {
        self.robots.len()
    }

    fn state(&self, robot: usize) -> RobotState {
        let r = &self.robots[robot];
        let c = &self.world.bodies[r.chassis];
        let (p, v, w) = (c.translation(), c.linvel(), c.angvel());
        RobotState {
            pose: Vec3::new(f64::from(p.x), f64::from(p.y), r.theta_rad),
            twist: Vec3::new(f64::from(v.x), f64::from(v.y), f64::from(w.z)),
        }
    }

    fn set_voltages(&mut self, robot: usize, u_v: [f64; 3]) {
        self.robots[robot].u_v = u_v;
    }

    fn step(&mut self, dt_s: f64) -> Result<(), PlantError> {
        self.world.integration_parameters.dt = dt_s as f32;
        self.actuate();
        let hook = RollerGroundContacts {
            ground: self.ground_collider,
            ground_mu: self.settings.ground_mu,
            zones: &self.settings.zones,
            cos_keep: KEEP_ANGLE_RAD.cos() as f32,
        };
        self.world.step_with_events(&hook, &());
        self.read_normals(dt_s as f32);
        self.t_s += dt_s;
        if self.settings.wheels == WheelModel::Rollers {
            for ri in 0..self.robots.len() {
                self.read_roller_normals(ri, dt_s as f32);
                self.turn_rollers(ri, dt_s);
            }
        }
        for (i, r) in self.robots.iter_mut().enumerate() {
            let c = &self.world.bodies[r.chassis];
            let (p, v) = (c.translation(), c.linvel());
            let x_axis = *c.rotation() * Vector::X;
            let yaw = f64::from(x_axis.y.atan2(x_axis.x));
            r.theta_rad += wrap_angle(yaw - r.theta_rad);
            // The wheel's rotation in its hub frame is about the hub's x axis: angle 2·atan2(q.x, q.w).
            let chassis_rot = *c.rotation();
            for w in &mut r.wheels {
                let hub_rot = *self.world.bodies[w.body].rotation();
                let q = (chassis_rot * w.hub_rotation).inverse() * hub_rot;
                let raw = 2.0 * f64::from(q.x).atan2(f64::from(q.w));
                w.angle_rad += wrap_angle(raw - w.angle_rad);
            }
            let reason = if !(p.is_finite() && v.is_finite() && r.theta_rad.is_finite()) {
                Some("the state is not finite".to_string())
            } else if p.z < 0.0 {
                Some(format!(
                    "the chassis fell below the ground (z = {:.4} m)",
                    p.z
                ))
            } else if v.length() > 50.0 {
                Some(format!(
                    "the chassis moves at {:.1} m/s (over 50 m/s)",
                    v.length()
                ))
            } else {
                None
            };
            if let Some(reason) = reason {
                return Err(PlantError::Diverged {
                    robot: i,
                    t_s: self.t_s,
                    detail: reason,
                });
            }
        }
        Ok(())
    }

    fn mass_properties(&self, robot: usize) -> (f64, f64) {
        let p = &self.robots[robot].params;
        (p.mass_kg, p.inertia_kg_m2)
    }

    fn set_mass_properties(&mut self, robot: usize, mass_kg: f64, inertia_kg_m2: f64) {
        let mut params = self.robots[robot].params;
        params.mass_kg = mass_kg;
        params.inertia_kg_m2 = inertia_kg_m2;
        let props = self.chassis_mass_properties(&params, &self.robots[robot].payloads);
        self.robots[robot].params = params;
        if let Some(c) = self.world.bodies.get_mut(self.robots[robot].chassis) {
            c.set_additional_mass_properties(props, true);
        }
    }

    fn add_payload(&mut self, robot: usize, mass_kg: f64, inertia_kg_m2: f64) {
        self.change_payload(robot, mass_kg, inertia_kg_m2);
    }

    fn wheel_mass_kg(&self) -> Option<f64> {
        Some(self.settings.wheel_mass_kg)
    }

    fn set_friction(&mut self, robot: usize, friction: Friction) {
        // The hub torques and friction motors follow before the next step.
        self.robots[robot].friction = friction;
    }

    fn friction(&self, robot: usize) -> Friction {
        self.robots[robot].friction
    }

    fn wheel_angles_rad(&self, robot: usize) -> [f64; 3] {
        let w = &self.robots[robot].wheels;
        [w[0].angle_rad, w[1].angle_rad, w[2].angle_rad]
    }

    fn apply_impulse(&mut self, robot: usize, impulse_n_s: [f64; 2]) {
        if let Some(c) = self.world.bodies.get_mut(self.robots[robot].chassis) {
            c.apply_impulse(v3(impulse_n_s[0], impulse_n_s[1], 0.0), true);
        }
    }

    fn set_zones(&mut self, zones: Vec<Zone>) -> bool {
        self.settings.zones = zones;
        true
    }

    fn looks(&self) -> Looks {
        Looks {
            robots: (0..self.robots.len())
                .map(|i| RobotLooks {
                    payloads: self.payload_boxes(i),
                    roller_layout: self.roller_layout(i),
                    roller_angles_rad: self.roller_angles_rad(i),
                })
                .collect(),
            contacts: self.contact_marks(),
            obstacles: self.settings.obstacles.clone(),
            zones: self.settings.zones.clone(),
        }
    }

    fn chassis_height_m(&self, robot: usize) -> Option<f64> {
        Some(f64::from(
            self.world.bodies[self.robots[robot].chassis]
                .translation()
                .z,
        ))
    }
}
