//! The motors, before each step: the hub torques of motor model (2) less the rolling friction F_W,
//! on the wheel and reversed on the chassis, and the `contact` wheels' friction motors re-anchored
//! at their contact points with this step's limits (μ·N along the rolling direction, min(F_T, μ·N)
//! along the roller axis).

use super::*;

impl RapierPlant {
    /// Motor torques on the hubs and the friction motors' frames and limits, before a step.
    pub(super) fn actuate(&mut self) {
        for ri in 0..self.robots.len() {
            if self.settings.wheels == WheelModel::Rollers {
                self.seat_rollers(ri);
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
}
