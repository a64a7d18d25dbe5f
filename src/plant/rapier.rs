//! The Rapier plant: each robot is a chassis body and three wheel bodies on revolute hubs, on a
//! ground plane at z = 0 (z up), stepped by rapier3d.
//!
//! Wheel i sits at L·(cos φ_i, sin φ_i) (docs/model.md). Its hub axis points inward (−t_i), so a positive
//! hub spin ω drives the robot along +D_i and the rim speed is V_i = r·ω, as in eq. (1). The motor
//! model (2) becomes a hub torque r·(α·U − β·r·ω), applied to the wheel and, reversed, to the chassis;
//! the rolling friction F_W of the analytic model is a Coulomb torque r·F_W·tanh(r·ω/v_s) on the hub.
//!
//! Wheel model `contact`: one ball collider per wheel whose contact with the ground is frictionless
//! (combine rule `Min`); grip and roller friction come from a joint between the ground and the wheel,
//! re-anchored at the contact point every step, with two force-limited velocity motors driving the
//! contact point's slip to zero: along the rolling direction (limit μ·N, the grip) and along the roller
//! axis t_i (limit min(F_T, μ·N), the rollers' friction). N is the wheel's normal force of the
//! previous step; both motors are off while the wheel is in the air.
//!
//! Wheel model `rollers`: each wheel is one multibody — the hub as its root (tied to the chassis by
//! an impulse joint) and two staggered rows of four barrel rollers, each on a revolute joint about
//! its own axis with dry joint friction standing for F_T. The rollers' contacts with the ground are
//! real Rapier contacts with the ground's (or the zone's) μ; a contact hook keeps only the roller
//! under the hub on the ground, as on a rigid wheel (see `RollerGroundContacts`).
//!
//! Everything Rapier stays in this file: the rest of the crate sees poses and twists in f64.

use super::barrel::Barrel;
mod contacts;

use super::{ContactMark, Friction, PayloadBox, Plant, PlantError, RobotState, RollerLayout};
use crate::robot::{RobotParams, Vec3, WHEEL_ANGLES_RAD, wrap_angle};
use rapier3d::prelude::*;

/// How the wheels touch the ground.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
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
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Zone {
    pub min_m: [f64; 2],
    pub max_m: [f64; 2],
    pub mu: f64,
}

/// A static box standing on the ground.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Obstacle {
    pub center_m: [f64; 2],
    pub half_extents_m: [f64; 3],
    pub yaw_rad: f64,
}

/// Settings of the Rapier plant shared by all its robots.
#[derive(Debug, Clone, PartialEq)]
pub struct RapierSettings {
    pub wheels: WheelModel,
    /// Ground friction coefficient outside zones (the wheels' grip).
    pub ground_mu: f64,
    pub zones: Vec<Zone>,
    /// Mass of each wheel (kg), part of the robot's total mass m.
    pub wheel_mass_kg: f64,
    /// Rapier substeps per step (`num_solver_iterations`).
    pub substeps: usize,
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
            substeps: 1,
            robots_collide: true,
            obstacles: Vec::new(),
        }
    }
}

/// The damping of the friction motors (N·s/m): large enough that they act as velocity constraints.
const MOTOR_DAMPING: f32 = 1.0e6;
/// Contact penetration Rapier tolerates (m), with `length_unit` = 1 m.
const ALLOWED_PENETRATION_M: f32 = 1.0e-4;
/// Half height of the chassis collider (m); it rides at the wheel centres' height.
const CHASSIS_HALF_HEIGHT_M: f32 = 0.03;
/// The plant step of the `rollers` model (s). The kinematics and closed-loop figures hold at 1 ms
/// and at 0.5 ms alike; at 2 ms the robot bounces off the ground.
pub const ROLLERS_DT_S: f64 = 1e-3;
/// Rollers per row (two rows per wheel).
const ROLLERS_PER_ROW: usize = 4;
const ROLLER_MASS_KG: f64 = 0.01;
/// Reflected inertia added to each roller's spin (kg·m²; Rapier's multibody `armature`, as the
/// roller's axle and bearing would add). A bare 10 g roller spins with 4.2e-6 kg·m²; against the
/// 35 kg chassis Rapier's solver then overshoots the roller's friction impulse and the spin
/// oscillates with period two steps, doubling each step until the contact slides at μ·N (seen at
/// 0.5 ms). With 5e-6 commanded twists were still off by up to 57 %; 1e-5 held the translations
/// within 0.2 % at 0.5 and 1 ms; 2e-5 leaves a margin. Spinning a roller up from rest to a 0.2 m/s
/// strafe then takes ½·I·ω² ≈ 0.6 mJ, which the motors hardly notice.
const ROLLER_ARMATURE_KG_M2: f64 = 2e-5;
/// Distance of the roller axes from the hub axis, as a share of the wheel radius.
const ROLLER_CENTRE_RADIUS: f64 = 0.5;
/// Each roller spans ±43° about its centre; the rollers of one row are 90° apart and the other row
/// is turned by 45°, so every direction is covered twice except at the roller ends. On the ground
/// only the middle ±23° of each roller is used (see `RollerGroundContacts`).
const ROLLER_HALF_ANGLE_RAD: f64 = 43.0 * std::f64::consts::PI / 180.0;
/// The two rows sit this far either side of the wheel's mid-plane (m).
const ROLLER_ROW_OFFSET_M: f64 = 0.0;
/// Roller surface friction; combined by `Min`, the ground's μ decides.
const ROLLER_SURFACE_MU: f32 = 100.0;
/// Payload boxes: side of their square footprint (m) and density (kg/m³), which sets their height.
const PAYLOAD_SIDE_M: f64 = 0.25;
const PAYLOAD_DENSITY_KG_M3: f64 = 800.0;
/// Friction of obstacles' surfaces.
const OBSTACLE_MU: f32 = 0.5;
const GROUND_GROUP: Group = Group::GROUP_1;
const CHASSIS_GROUP: Group = Group::GROUP_2;
const WHEEL_GROUP: Group = Group::GROUP_3;

/// The parts of a `contact` wheel: its ball collider and its friction joint to the ground.
#[derive(Debug)]
struct ContactWheel {
    collider: ColliderHandle,
    grip: ImpulseJointHandle,
    /// Normal force of the last step (N).
    normal_n: f32,
}

#[derive(Debug)]
struct Wheel {
    /// The hub body (for `rollers`, the root of the wheel's multibody).
    body: RigidBodyHandle,
    contact: Option<ContactWheel>,
    /// The wheel's roller links (empty for `contact`), each with its joint frame's rotation in the
    /// hub frame and its angle about its own axis (rad, unwrapped step by step).
    rollers: Vec<(RigidBodyHandle, Rotation, f64)>,
    /// The multibody joint of the first roller, to reach the wheel's multibody.
    roller_joint: Option<MultibodyJointHandle>,
    /// Each roller's degree of freedom in the wheel's multibody, in the order of `rollers`.
    roller_dofs: Vec<usize>,
    /// Hub axis in the chassis frame (−t_i).
    axis_local: Vector,
    /// The hub frame in the chassis frame: its x axis is the hub axis.
    hub_rotation: Rotation,
    /// Hub angle relative to the chassis (rad), unwrapped step by step.
    angle_rad: f64,
}

#[derive(Debug)]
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

/// A box fixed on top of a chassis.
#[derive(Debug)]
struct Payload {
    /// Its box, a collider of the chassis body.
    collider: ColliderHandle,
    mass_kg: f64,
    inertia_kg_m2: f64,
    size_m: [f64; 3],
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

/// F_T: the transverse (roller) friction of a friction model (N).
fn transverse_friction_n(friction: Friction) -> f64 {
    match friction {
        Friction::None => 0.0,
        Friction::Constant { force_n } => force_n,
        Friction::Coulomb { transverse_n, .. } => transverse_n,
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
        world.integration_parameters.num_solver_iterations = settings.substeps.max(1);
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
                        GROUND_GROUP,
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
            others | GROUND_GROUP,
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
                    MassProperties::new(
                        Vector::ZERO,
                        m_h as f32,
                        v3(
                            0.5 * m_h * rh * rh,
                            0.25 * m_h * rh * rh,
                            0.25 * m_h * rh * rh,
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
                rollers: Vec::new(),
                roller_joint: None,
                roller_dofs: Vec::new(),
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
                others | GROUND_GROUP,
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

    /// A ball collider on the hub and its friction joint to the ground (see the module docs).
    fn add_contact_wheel(&mut self, body: RigidBodyHandle, params: &RobotParams) -> ContactWheel {
        let collider = self.world.insert_collider(
            ColliderBuilder::ball(params.wheel_radius_m as f32)
                .density(0.0)
                .friction(0.0)
                .friction_combine_rule(CoefficientCombineRule::Min)
                .collision_groups(InteractionGroups::new(
                    WHEEL_GROUP,
                    GROUND_GROUP,
                    InteractionTestMode::And,
                )),
            Some(body),
        );
        let grip = GenericJointBuilder::new(JointAxesMask::empty())
            .motor_velocity(JointAxis::LinX, 0.0, MOTOR_DAMPING)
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

    /// Two staggered rows of barrel rollers on the hub, each on a revolute multibody joint about its
    /// own axis (the wheel's tangent there), with dry joint friction standing for F_T. A roller's
    /// surface is the part of the sphere of radius r around the hub centre that its sector covers,
    /// ρ(s) = √(r² − s²) − R_c at distance s along its axis, so the wheel's envelope stays round.
    fn add_rollers(&mut self, wheel: &mut Wheel, wheel_pose: Pose, params: &RobotParams) {
        let r = params.wheel_radius_m;
        let rc = ROLLER_CENTRE_RADIUS * r;
        let half_angle = ROLLER_HALF_ANGLE_RAD;
        let s_max = r * half_angle.sin();
        let rho0 = r - rc;
        let shape = SharedShape::new(Barrel {
            envelope_radius: r as f32,
            axis_offset: rc as f32,
            half_length: s_max as f32,
        });
        let m = ROLLER_MASS_KG;
        let props = MassProperties::new(
            Vector::ZERO,
            m as f32,
            v3(
                0.5 * m * rho0 * rho0,
                m * (3.0 * rho0 * rho0 + 4.0 * s_max * s_max) / 12.0,
                m * (3.0 * rho0 * rho0 + 4.0 * s_max * s_max) / 12.0,
            ),
        );
        let groups = InteractionGroups::new(WHEEL_GROUP, GROUND_GROUP, InteractionTestMode::And);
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
                let frame = Pose::from_parts(
                    Vector::X * axial as f32 + n * rc as f32,
                    Rotation::from_mat3(&Mat3::from_cols(t, n, t.cross(n))),
                );
                let body = self.world.insert_body(
                    RigidBodyBuilder::dynamic()
                        .pose(wheel_pose * frame)
                        .additional_mass_properties(props)
                        .can_sleep(false)
                        .allow_fast_rotation(true),
                );
                let (hub_index, hub_generation) = wheel.body.into_raw_parts();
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
                wheel.rollers.push((body, frame.rotation, 0.0));
            }
        }
        // Zero damping (Rapier gives multibody joints 0.1, which stops free rollers) and the spin
        // armature; the joints' dry friction is set before every step (`set_roller_friction`).
        let Some((mb, _)) = wheel
            .roller_joint
            .and_then(|h| self.world.multibody_joints.get_mut(h))
        else {
            return;
        };
        mb.damping_mut().fill(0.0);
        wheel.roller_dofs = wheel
            .rollers
            .iter()
            .map(|&(b, _, _)| {
                mb.links()
                    .find(|l| l.rigid_body_handle() == b)
                    .map_or(0, |l| l.assembly_id())
            })
            .collect();
        for &dof in &wheel.roller_dofs {
            mb.armature_mut()[dof] = ROLLER_ARMATURE_KG_M2 as f32;
        }
    }

    /// The rollers' joint friction of robot `ri`: F_T at the roller's contact, so a torque
    /// F_T·ρ(s) where ρ(s) = r·cos γ − R_c is the roller's radius at the point under the hub (γ is
    /// the roller centre's angle from straight down). A fixed torque would give a transverse force
    /// that grows by a fifth towards the ends of the part of the roller that touches (measured: the
    /// figure-eight then saturated 28 % of ticks against 15 % on the `contact` wheels).
    fn set_roller_friction(&mut self, ri: usize) {
        let robot = &self.robots[ri];
        let ft = transverse_friction_n(robot.friction);
        let r = robot.params.wheel_radius_m;
        let rc = ROLLER_CENTRE_RADIUS * r;
        let rho_end = r * ROLLER_HALF_ANGLE_RAD.cos() - rc;
        for w in &robot.wheels {
            let Some((mb, _)) = w
                .roller_joint
                .and_then(|h| self.world.multibody_joints.get_mut(h))
            else {
                continue;
            };
            let hub = &self.world.bodies[w.body];
            for (&(b, _, _), &dof) in w.rollers.iter().zip(&w.roller_dofs) {
                let cos_gamma = f64::from(cos_from_straight_down(hub, &self.world.bodies[b]));
                let rho = (r * cos_gamma - rc).max(rho_end);
                mb.frictions_mut()[dof] = (ft * rho) as f32;
            }
        }
    }

    fn ground_mu(&self, x: f64, y: f64) -> f64 {
        ground_mu_at(&self.settings.zones, self.settings.ground_mu, x, y)
    }

    /// Motor torques on the hubs and the friction motors' frames and limits, before a step.
    fn actuate(&mut self) {
        for ri in 0..self.robots.len() {
            if self.settings.wheels == WheelModel::Rollers {
                self.set_roller_friction(ri);
            }
            let (chassis_rot, chassis_angvel) = {
                let c = &self.world.bodies[self.robots[ri].chassis];
                (*c.rotation(), c.angvel())
            };
            let robot = &self.robots[ri];
            let p = robot.params;
            let (fw, vs) = match robot.friction {
                Friction::None => (0.0, 1.0),
                Friction::Constant { force_n } => (force_n, 0.005),
                Friction::Coulomb {
                    wheel_n,
                    smoothing_mps,
                    ..
                } => (wheel_n, smoothing_mps),
            };
            let ft = transverse_friction_n(robot.friction);
            let mut chassis_torque = Vector::ZERO;
            let mut torques = Vec::with_capacity(3);
            let mut grips = Vec::with_capacity(3);
            for (i, w) in robot.wheels.iter().enumerate() {
                let axis = chassis_rot * w.axis_local;
                let wheel = &self.world.bodies[w.body];
                let omega = f64::from((wheel.angvel() - chassis_angvel).dot(axis));
                let rim_v = p.wheel_radius_m * omega;
                // Hub torque of the motor model (2) less the Coulomb rolling friction F_W.
                let force = p.motor_force_n(robot.u_v[i], rim_v) - fw * (rim_v / vs).tanh();
                let torque = axis * (p.wheel_radius_m * force) as f32;
                chassis_torque -= torque;
                torques.push((w.body, torque));
                let Some(cw) = &w.contact else { continue };
                let centre = wheel.translation();
                let contact = Vector::new(
                    centre.x,
                    centre.y,
                    (centre.z - p.wheel_radius_m as f32).max(0.0),
                );
                // Friction frame: x along the roller axis t_i = −axis, y along the rolling direction.
                let t_axis = Vector::new(-axis.x, -axis.y, 0.0).normalize_or_zero();
                let roll = Vector::Z.cross(t_axis);
                let frame_world = Pose::from_parts(
                    contact,
                    Rotation::from_mat3(&Mat3::from_cols(t_axis, roll, Vector::Z)),
                );
                let frame_wheel = wheel.position().inverse() * frame_world;
                let mu = self.ground_mu(f64::from(contact.x), f64::from(contact.y));
                let n = f64::from(cw.normal_n.max(0.0));
                grips.push((
                    cw.grip,
                    frame_world,
                    frame_wheel,
                    (ft.min(mu * n)) as f32,
                    (mu * n) as f32,
                ));
            }
            let chassis = robot.chassis;
            for (body, torque) in torques {
                if let Some(b) = self.world.bodies.get_mut(body) {
                    b.reset_torques(true);
                    b.add_torque(torque, true);
                }
            }
            for (grip, frame_world, frame_wheel, transverse_max, grip_max) in grips {
                if let Some(j) = self.world.impulse_joints.get_mut(grip, true) {
                    j.data.set_local_frame1(frame_world);
                    j.data.set_local_frame2(frame_wheel);
                    j.data.set_motor_max_force(JointAxis::LinX, transverse_max);
                    j.data.set_motor_max_force(JointAxis::LinY, grip_max);
                }
            }
            if let Some(c) = self.world.bodies.get_mut(chassis) {
                c.reset_torques(true);
                c.add_torque(chassis_torque, true);
            }
        }
    }

    /// Normal forces of `contact` wheels from this step's contact impulses, for the next step's
    /// friction limits.
    fn read_normals(&mut self, dt: f32) {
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

/// The ground friction coefficient at (x, y): the last zone that contains the point wins, so
/// scenes can layer patches.
fn ground_mu_at(zones: &[Zone], ground_mu: f64, x: f64, y: f64) -> f64 {
    zones
        .iter()
        .rev()
        .find(|z| x >= z.min_m[0] && x <= z.max_m[0] && y >= z.min_m[1] && y <= z.max_m[1])
        .map_or(ground_mu, |z| z.mu)
}

/// cos of the angle between a roller's centre and straight down, seen along its hub's axis (both
/// directions taken in the wheel's plane).
fn cos_from_straight_down(hub: &RigidBody, roller: &RigidBody) -> f32 {
    let axis = *hub.rotation() * Vector::X;
    let centre = roller.translation() - hub.translation();
    let centre = (centre - axis * centre.dot(axis)).normalize_or_zero();
    let down = (-Vector::Z + axis * axis.z).normalize_or_zero();
    centre.dot(down)
}

/// A roller keeps its ground contact while its centre is within this angle of straight down: half
/// the 45° pitch of the two staggered rows, and 0.5° more so that the two rollers share the
/// hand-over instead of leaving the wheel unsupported for a step.
const KEEP_ANGLE_RAD: f64 = (22.5 + 0.5) * std::f64::consts::PI / 180.0;

/// The contact hook of roller wheels on the ground. Rapier's contacts are soft: a loaded roller
/// sinks 0.05–0.1 mm, so the ends of the neighbouring rollers, a degree or two from the bottom,
/// touch too — ahead of and behind the real contact along the rolling direction. A rigid wheel
/// cannot roll on two points along its rolling direction without slipping, so it jammed: a slow
/// turn in place ran 29 % slow and its centre wandered 17 cm in 25 s. A rigid wheel touches the
/// ground on the roller under its hub only, so only that roller keeps its ground contact (both
/// rollers there are on the round envelope, so the hand-over is smooth), and that contact gets
/// the friction of the ground zone it lies in. Obstacles are not filtered: they see every roller.
struct RollerGroundContacts<'a> {
    ground: ColliderHandle,
    ground_mu: f64,
    zones: &'a [Zone],
    /// cos of `KEEP_ANGLE_RAD`.
    cos_keep: f32,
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

impl RapierPlant {
    /// Spin rates (rad/s) of wheel `wheel`'s rollers about their own axes, relative to the hub;
    /// empty for `contact` wheels.
    pub fn roller_rates_rad_s(&self, robot: usize, wheel: usize) -> Vec<f64> {
        let w = &self.robots[robot].wheels[wheel];
        let hub = &self.world.bodies[w.body];
        w.rollers
            .iter()
            .map(|&(b, _, _)| {
                let rb = &self.world.bodies[b];
                f64::from((rb.angvel() - hub.angvel()).dot(*rb.rotation() * Vector::X))
            })
            .collect()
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
                for (body, frame, angle) in &mut w.rollers {
                    let q = (hub_rot * *frame).inverse() * *self.world.bodies[*body].rotation();
                    let raw = 2.0 * f64::from(q.x).atan2(f64::from(q.w));
                    *angle += wrap_angle(raw - *angle);
                }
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

    fn payloads(&self, robot: usize) -> Vec<PayloadBox> {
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

    fn set_friction(&mut self, robot: usize, friction: Friction) {
        // The rollers' joint friction follows before the next step.
        self.robots[robot].friction = friction;
    }

    fn friction(&self, robot: usize) -> Friction {
        self.robots[robot].friction
    }

    fn contacts(&self) -> Vec<ContactMark> {
        self.contact_marks()
    }

    fn wheel_angles_rad(&self, robot: usize) -> [f64; 3] {
        let w = &self.robots[robot].wheels;
        [w[0].angle_rad, w[1].angle_rad, w[2].angle_rad]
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

    fn roller_angles_rad(&self, robot: usize) -> Vec<Vec<f64>> {
        let wheels = &self.robots[robot].wheels;
        if wheels.iter().all(|w| w.rollers.is_empty()) {
            return Vec::new();
        }
        wheels
            .iter()
            .map(|w| w.rollers.iter().map(|r| r.2).collect())
            .collect()
    }

    fn apply_impulse(&mut self, robot: usize, impulse_n_s: [f64; 2]) {
        if let Some(c) = self.world.bodies.get_mut(self.robots[robot].chassis) {
            c.apply_impulse(v3(impulse_n_s[0], impulse_n_s[1], 0.0), true);
        }
    }

    fn obstacles(&self) -> Vec<Obstacle> {
        self.settings.obstacles.clone()
    }

    fn set_zones(&mut self, zones: Vec<Zone>) -> bool {
        self.settings.zones = zones;
        true
    }

    fn zones(&self) -> Vec<Zone> {
        self.settings.zones.clone()
    }

    fn chassis_height_m(&self, robot: usize) -> Option<f64> {
        Some(f64::from(
            self.world.bodies[self.robots[robot].chassis]
                .translation()
                .z,
        ))
    }
}
