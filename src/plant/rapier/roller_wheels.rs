//! `rollers` wheels: each wheel one multibody, the hub its root and two staggered rows of barrel
//! rollers on revolute joints with dry joint friction standing for F_T (see the plant's module
//! docs). This file builds them and sets their friction; which roller touches the ground is the
//! contact hook's (`hook.rs`).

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

impl RapierPlant {
    /// Two staggered rows of barrel rollers on the hub, each on a revolute multibody joint about its
    /// own axis (the wheel's tangent there), with dry joint friction standing for F_T. A roller's
    /// surface is the part of the sphere of radius r around the hub centre that its sector covers,
    /// ρ(s) = √(r² − s²) − R_c at distance s along its axis, so the wheel's envelope stays round.
    pub(super) fn add_rollers(
        &mut self,
        wheel: &mut Wheel,
        wheel_pose: Pose,
        params: &RobotParams,
    ) {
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
    pub(super) fn set_roller_friction(&mut self, ri: usize) {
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
