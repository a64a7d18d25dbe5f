//! A [`Snapshot`] and its telemetry [`Row`]s as Foxglove's well-known messages: the transform
//! tree, the scene's entities, the paths, and the typed telemetry row. Pure functions of plain
//! data; nothing here writes.

use crate::sim::Row;
use crate::snapshot::{ROBOT_RGB, RobotSnapshot, Snapshot};
use foxglove::messages::{
    ArrowPrimitive, Color, CubePrimitive, CylinderPrimitive, FrameTransform, FrameTransforms, Pose,
    PosesInFrame, Quaternion, SceneEntity, SceneEntityDeletion, SceneUpdate, Timestamp, Vector3,
    scene_entity_deletion,
};
use nalgebra::{UnitQuaternion, Vector3 as V3};

/// The fixed frame everything stands in.
pub const WORLD_FRAME: &str = "world";
/// Chassis half height, as the Rapier plant builds it (m).
const CHASSIS_HALF_HEIGHT_M: f64 = 0.03;
/// A wheel's width along its axle, as drawn (m).
const WHEEL_WIDTH_M: f64 = 0.024;

/// One robot's telemetry row: the columns of telemetry.csv under the same names and units, as a
/// typed (protobuf) message, so that Foxglove's plot panel and the Rerun viewer can plot any of
/// them (`/robots/NAME/telemetry.e_x_m`). Estimates a controller does not make are absent.
#[derive(Debug, Clone, PartialEq, foxglove::Encode)]
pub struct Telemetry {
    /// Simulated time (s).
    pub t_s: f64,
    /// The robot's name in the scene.
    pub robot: String,
    /// True pose (m, m, rad).
    pub x_m: f64,
    /// True pose y (m).
    pub y_m: f64,
    /// True heading (rad).
    pub theta_rad: f64,
    /// World-frame velocity x (m/s).
    pub vx_mps: f64,
    /// World-frame velocity y (m/s).
    pub vy_mps: f64,
    /// Turn rate (rad/s).
    pub omega_rad_s: f64,
    /// Reference pose x (m).
    pub x_ref_m: f64,
    /// Reference pose y (m).
    pub y_ref_m: f64,
    /// Reference heading (rad).
    pub theta_ref_rad: f64,
    /// The pose the controller saw, x (m).
    pub x_meas_m: f64,
    /// The pose the controller saw, y (m).
    pub y_meas_m: f64,
    /// The heading the controller saw (rad).
    pub theta_meas_rad: f64,
    /// Pose error x (m).
    pub e_x_m: f64,
    /// Pose error y (m).
    pub e_y_m: f64,
    /// Heading error, wrapped (rad).
    pub e_theta_rad: f64,
    /// Applied voltages (V).
    pub u1_v: f64,
    /// Applied voltage, wheel 2 (V).
    pub u2_v: f64,
    /// Applied voltage, wheel 3 (V).
    pub u3_v: f64,
    /// Requested voltages before saturation (V).
    pub u1_req_v: f64,
    /// Requested voltage, wheel 2 (V).
    pub u2_req_v: f64,
    /// Requested voltage, wheel 3 (V).
    pub u3_req_v: f64,
    /// Whether a request exceeded the voltage limit.
    pub over_limit: bool,
    /// m̂ (kg).
    pub m_hat_kg: Option<f64>,
    /// Ĵ (kg·m²).
    pub j_hat_kg_m2: Option<f64>,
    /// k̂ (N).
    pub k_hat_n: Option<f64>,
    /// True mass, payloads included (kg).
    pub mass_kg: f64,
    /// True moment of inertia, payloads included (kg·m²).
    pub inertia_kg_m2: f64,
    /// f̂_W, the identified wheel friction (N).
    pub fw_hat_n: Option<f64>,
    /// f̂_T, the identified turning friction (N).
    pub ft_hat_n: Option<f64>,
}

impl Telemetry {
    /// Row `r` of the robot named `robot`.
    pub fn of(r: &Row, robot: &str) -> Self {
        let (p, v, z) = (r.state.pose, r.state.twist, r.reference.z);
        let (u, q) = (r.output.applied_v, r.output.requested_v);
        Telemetry {
            t_s: r.t_s,
            robot: robot.to_string(),
            x_m: p.x,
            y_m: p.y,
            theta_rad: p.z,
            vx_mps: v.x,
            vy_mps: v.y,
            omega_rad_s: v.z,
            x_ref_m: z.x,
            y_ref_m: z.y,
            theta_ref_rad: z.z,
            x_meas_m: r.measured.pose.x,
            y_meas_m: r.measured.pose.y,
            theta_meas_rad: r.measured.pose.z,
            e_x_m: r.error.x,
            e_y_m: r.error.y,
            e_theta_rad: r.error.z,
            u1_v: u[0],
            u2_v: u[1],
            u3_v: u[2],
            u1_req_v: q[0],
            u2_req_v: q[1],
            u3_req_v: q[2],
            over_limit: r.output.over_limit,
            m_hat_kg: r.estimates.map(|e| e.m_hat_kg),
            j_hat_kg_m2: r.estimates.map(|e| e.j_hat_kg_m2),
            k_hat_n: r.estimates.map(|e| e.k_hat_n),
            mass_kg: r.mass_kg,
            inertia_kg_m2: r.inertia_kg_m2,
            fw_hat_n: r.friction_hat_n.map(|f| f[0]),
            ft_hat_n: r.friction_hat_n.map(|f| f[1]),
        }
    }
}

/// Simulated time as a message timestamp (the log starts at the epoch).
pub fn stamp(t_s: f64) -> Timestamp {
    let ns = nanos(t_s);
    Timestamp::new((ns / 1_000_000_000) as u32, (ns % 1_000_000_000) as u32)
}

/// Simulated time (s) as the log time of a message (ns).
pub fn nanos(t_s: f64) -> u64 {
    (t_s.max(0.0) * 1e9).round() as u64
}

/// The frame of robot `name`'s chassis.
pub fn chassis_frame(name: &str) -> String {
    format!("{name}/base_link")
}

/// The frame of wheel `i` (1-based, as in the paper) of robot `name`.
pub fn wheel_frame(name: &str, i: usize) -> String {
    format!("{name}/wheel_{i}")
}

/// The frame of payload box `k` (1-based) on robot `name`.
pub fn payload_frame(name: &str, k: usize) -> String {
    format!("{name}/payload_{k}")
}

fn quaternion(q: UnitQuaternion<f64>) -> Quaternion {
    Quaternion {
        x: q.i,
        y: q.j,
        z: q.k,
        w: q.w,
    }
}

fn yaw(yaw_rad: f64) -> UnitQuaternion<f64> {
    UnitQuaternion::from_axis_angle(&V3::z_axis(), yaw_rad)
}

fn v3(x: f64, y: f64, z: f64) -> Vector3 {
    Vector3 { x, y, z }
}

fn pose(position: Vector3, q: UnitQuaternion<f64>) -> Pose {
    Pose {
        position: Some(position),
        orientation: Some(quaternion(q)),
    }
}

fn color(rgb: [u8; 3], a: f64) -> Color {
    Color {
        r: f64::from(rgb[0]) / 255.0,
        g: f64::from(rgb[1]) / 255.0,
        b: f64::from(rgb[2]) / 255.0,
        a,
    }
}

fn robot_rgb(index: usize) -> [u8; 3] {
    ROBOT_RGB[index % ROBOT_RGB.len()]
}

/// The chassis centre's height (m): the plant's where it has one, else a wheel radius.
fn chassis_z(r: &RobotSnapshot) -> f64 {
    r.chassis_height_m.unwrap_or(r.wheel_radius_m)
}

/// The hub's orientation in the chassis frame: x along the axle pointing inward (as the renderer
/// draws it), turned about the axle by the hub angle, so a positive angle rolls along +D_i.
fn hub_rotation(phi_rad: f64, spin_rad: f64) -> UnitQuaternion<f64> {
    yaw(phi_rad + std::f64::consts::PI) * UnitQuaternion::from_axis_angle(&V3::x_axis(), spin_rad)
}

/// world → each chassis, chassis → each wheel (its spin in the rotation), world → each payload;
/// stamped `t_s`. A chassis stands at `poses[i]` where given, else where the snapshot has it.
pub fn transforms(snap: &Snapshot, poses: &[Option<[f64; 3]>], t_s: f64) -> FrameTransforms {
    let t = Some(stamp(t_s));
    let mut transforms = Vec::new();
    for (i, r) in snap.robots.iter().enumerate() {
        let chassis = chassis_frame(&r.name);
        let pose = poses.get(i).copied().flatten().unwrap_or(r.pose);
        transforms.push(FrameTransform {
            timestamp: t,
            parent_frame_id: WORLD_FRAME.into(),
            child_frame_id: chassis.clone(),
            translation: Some(v3(pose[0], pose[1], chassis_z(r))),
            rotation: Some(quaternion(yaw(pose[2]))),
        });
        for (i, (&phi, &spin)) in crate::robot::WHEEL_ANGLES_RAD
            .iter()
            .zip(&r.wheel_angles_rad)
            .enumerate()
        {
            let l = r.base_radius_m;
            transforms.push(FrameTransform {
                timestamp: t,
                parent_frame_id: chassis.clone(),
                child_frame_id: wheel_frame(&r.name, i + 1),
                translation: Some(v3(l * phi.cos(), l * phi.sin(), 0.0)),
                rotation: Some(quaternion(hub_rotation(phi, spin))),
            });
        }
        for (k, p) in r.payloads.iter().enumerate() {
            transforms.push(FrameTransform {
                timestamp: t,
                parent_frame_id: WORLD_FRAME.into(),
                child_frame_id: payload_frame(&r.name, k + 1),
                translation: Some(v3(p.center_m[0], p.center_m[1], p.center_m[2])),
                rotation: Some(quaternion(yaw(p.yaw_rad))),
            });
        }
    }
    FrameTransforms { transforms }
}

fn entity(t_s: f64, frame: &str, id: String, locked: bool) -> SceneEntity {
    SceneEntity {
        timestamp: Some(stamp(t_s)),
        frame_id: frame.into(),
        id,
        frame_locked: locked,
        ..Default::default()
    }
}

/// The whole scene at one instant, each message complete in itself (it first deletes what the
/// one before drew): chassis, wheels and payload boxes riding their frames, obstacles, ground
/// zones shaded by grip, and each robot's goal; stamped `t_s`.
pub fn scene(snap: &Snapshot, t_s: f64) -> SceneUpdate {
    let mut entities = Vec::new();
    for (i, r) in snap.robots.iter().enumerate() {
        let rgb = robot_rgb(i);
        let chassis_r = (r.base_radius_m - r.wheel_radius_m).max(0.3 * r.base_radius_m);
        let mut body = entity(
            t_s,
            &chassis_frame(&r.name),
            format!("{}/chassis", r.name),
            true,
        );
        body.cylinders.push(CylinderPrimitive {
            pose: Some(pose(v3(0.0, 0.0, 0.0), UnitQuaternion::identity())),
            size: Some(v3(
                2.0 * chassis_r,
                2.0 * chassis_r,
                2.0 * CHASSIS_HALF_HEIGHT_M,
            )),
            bottom_scale: 1.0,
            top_scale: 1.0,
            color: Some(color(rgb, 1.0)),
        });
        // The heading: an arrow on the lid along the body's x.
        body.arrows.push(ArrowPrimitive {
            pose: Some(pose(
                v3(0.0, 0.0, CHASSIS_HALF_HEIGHT_M + 0.002),
                UnitQuaternion::identity(),
            )),
            shaft_length: 0.6 * chassis_r,
            shaft_diameter: 0.15 * chassis_r,
            head_length: 0.3 * chassis_r,
            head_diameter: 0.35 * chassis_r,
            color: Some(color([250, 250, 250], 1.0)),
        });
        entities.push(body);
        for w in 1..=3 {
            let mut wheel = entity(
                t_s,
                &wheel_frame(&r.name, w),
                format!("{}/wheel_{w}", r.name),
                true,
            );
            let d = 2.0 * r.wheel_radius_m;
            // A cylinder stands along its z: laid along the hub's x, the axle.
            let along_x =
                UnitQuaternion::from_axis_angle(&V3::y_axis(), std::f64::consts::FRAC_PI_2);
            wheel.cylinders.push(CylinderPrimitive {
                pose: Some(pose(v3(0.0, 0.0, 0.0), along_x)),
                size: Some(v3(d, d, WHEEL_WIDTH_M)),
                bottom_scale: 1.0,
                top_scale: 1.0,
                color: Some(color([70, 70, 78], 1.0)),
            });
            // A light spoke, so that the wheel's turning shows.
            wheel.cubes.push(CubePrimitive {
                pose: Some(pose(
                    v3(0.0, 0.0, 0.5 * r.wheel_radius_m),
                    UnitQuaternion::identity(),
                )),
                size: Some(v3(
                    1.05 * WHEEL_WIDTH_M,
                    0.25 * r.wheel_radius_m,
                    r.wheel_radius_m,
                )),
                color: Some(color([200, 200, 205], 1.0)),
            });
            entities.push(wheel);
        }
        for (k, p) in r.payloads.iter().enumerate() {
            let mut b = entity(
                t_s,
                &payload_frame(&r.name, k + 1),
                format!("{}/payload_{}", r.name, k + 1),
                true,
            );
            b.cubes.push(CubePrimitive {
                pose: Some(pose(v3(0.0, 0.0, 0.0), UnitQuaternion::identity())),
                size: Some(v3(p.size_m[0], p.size_m[1], p.size_m[2])),
                color: Some(color([196, 142, 72], 1.0)),
            });
            entities.push(b);
        }
        if let Some(g) = r.goal {
            let mut goal = entity(t_s, WORLD_FRAME, format!("{}/goal", r.name), false);
            goal.arrows.push(ArrowPrimitive {
                pose: Some(pose(v3(g[0], g[1], 0.003), yaw(g[2]))),
                shaft_length: 0.12,
                shaft_diameter: 0.015,
                head_length: 0.06,
                head_diameter: 0.05,
                color: Some(color(rgb, 0.9)),
            });
            entities.push(goal);
        }
    }
    for (k, o) in snap.obstacles.iter().enumerate() {
        let mut e = entity(t_s, WORLD_FRAME, format!("obstacle_{}", k + 1), false);
        let h = o.half_extents_m;
        e.cubes.push(CubePrimitive {
            pose: Some(pose(v3(o.center_m[0], o.center_m[1], h[2]), yaw(o.yaw_rad))),
            size: Some(v3(2.0 * h[0], 2.0 * h[1], 2.0 * h[2])),
            color: Some(color([120, 130, 150], 1.0)),
        });
        entities.push(e);
    }
    for (k, z) in snap.zones.iter().enumerate() {
        let mut e = entity(t_s, WORLD_FRAME, format!("zone_{}", k + 1), false);
        // Slippery ground is pale blue, grippy ground brown; μ is in the entity's metadata.
        let slip = (1.0 - z.mu).clamp(0.0, 1.0);
        let mix = |a: u8, b: u8| (f64::from(a) * slip + f64::from(b) * (1.0 - slip)) as u8;
        e.metadata.push(foxglove::messages::KeyValuePair {
            key: "mu".into(),
            value: z.mu.to_string(),
        });
        e.cubes.push(CubePrimitive {
            pose: Some(pose(
                v3(
                    0.5 * (z.min_m[0] + z.max_m[0]),
                    0.5 * (z.min_m[1] + z.max_m[1]),
                    0.0005,
                ),
                UnitQuaternion::identity(),
            )),
            size: Some(v3(z.max_m[0] - z.min_m[0], z.max_m[1] - z.min_m[1], 0.001)),
            color: Some(color([mix(170, 150), mix(210, 120), mix(240, 80)], 0.6)),
        });
        entities.push(e);
    }
    SceneUpdate {
        deletions: vec![SceneEntityDeletion {
            timestamp: Some(stamp(t_s)),
            r#type: scene_entity_deletion::Type::All as i32,
            id: String::new(),
        }],
        entities,
    }
}

/// `points` (x, y on the ground, m) as poses `z_m` up in the world frame (unturned: a path is
/// drawn as a line through them).
pub fn path(t_s: f64, points: &[[f64; 2]], z_m: f64) -> PosesInFrame {
    PosesInFrame {
        timestamp: Some(stamp(t_s)),
        frame_id: WORLD_FRAME.into(),
        poses: points
            .iter()
            .map(|p| pose(v3(p[0], p[1], z_m), UnitQuaternion::identity()))
            .collect(),
    }
}
