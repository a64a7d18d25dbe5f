//! The motors, before each step: the hub torques of motor model (2) less the rolling friction F_W,
//! on the wheel and reversed on the chassis, and the transverse friction F_T where each wheel
//! model puts it: the `contact` wheels' grip joints (re-anchored at their contact points, beside
//! the grip μ·N along the rolling direction) and the `rollers` wheels' slide joints between the
//! ground and the hub (`RollerSlide`).
//!
//! Both frictions follow model (4)'s F·tanh(v/v_s) of the wheel's own speeds, V_i = P(θ)·Z₂ along
//! the rolling direction and t_i·ṗ across it, read from the chassis (a heavy body whose speed is
//! smooth from step to step). Measured open loop against model (4) (sines of 16–22 V, 5 N; see
//! docs/model.md, "The plants side by side"), two other forms were wrong:
//! - F_W·tanh of the hub's own rim speed, applied from the last step: a roller wheel's hub, held to
//!   the ground only by its rollers' contacts, chattered by ±0.2 m/s at the rim from step to step
//!   whenever its rolling speed neared zero (the friction's slope F_W/v_s = 1000 N·s/m against the
//!   hub's 0.25 kg at the rim), which averaged the friction away: 13.9 % RMS off the model.
//! - F_T as a sticking dry friction (a velocity constraint up to F_T): it held a wheel still where
//!   the model's tanh lets it creep at a few v_s, 3.9 % off on `contact` wheels, 3.6 % on rollers.
//!
//! F_T is therefore a force-based velocity motor (implicit, solved with the contacts) whose
//! damping is the secant of F_T·tanh(v/v_s) at this step's speed, [`secant_damping`].

use super::*;

/// The damping (N·s/m) that gives F·tanh(v/v_s) at speed `v_mps` as a force −c·v: the secant of
/// model (4)'s Coulomb friction, F/v_s at rest.
pub(super) fn secant_damping(force_n: f64, v_mps: f64, smoothing_mps: f64) -> f64 {
    let x = v_mps.abs() / smoothing_mps;
    let ratio = if x < 1e-4 {
        1.0 - x * x / 3.0
    } else {
        x.tanh() / x
    };
    force_n / smoothing_mps * ratio
}

/// What the plant applies of a friction model: rolling and transverse Coulomb forces (N), their
/// smoothing speed (m/s), and a constant force against each hub (N; `Friction::Constant`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct WheelFriction {
    pub(super) rolling_n: f64,
    pub(super) transverse_n: f64,
    pub(super) smoothing_mps: f64,
    pub(super) constant_n: f64,
}

impl WheelFriction {
    pub(super) fn of(friction: Friction) -> Self {
        let none = WheelFriction {
            rolling_n: 0.0,
            transverse_n: 0.0,
            smoothing_mps: 1.0,
            constant_n: 0.0,
        };
        match friction {
            Friction::None => none,
            // F_Wi = F_Ti = force on every wheel whatever it does, as the analytic plant has it.
            // The three constant F_Ti lie along the radial roller axes: they sum to nothing and
            // have no moment, so only F_W is applied.
            Friction::Constant { force_n } => WheelFriction {
                constant_n: force_n,
                ..none
            },
            Friction::Coulomb {
                wheel_n,
                transverse_n,
                smoothing_mps,
            } => WheelFriction {
                rolling_n: wheel_n,
                transverse_n,
                smoothing_mps,
                constant_n: 0.0,
            },
        }
    }

    /// The rolling friction at rolling speed `v_mps` (N, opposing it).
    fn rolling_at(&self, v_mps: f64) -> f64 {
        self.constant_n + self.rolling_n * (v_mps / self.smoothing_mps).tanh()
    }
}

impl RapierPlant {
    /// Motor torques on the hubs and the friction motors' frames and limits, before a step.
    pub(super) fn actuate(&mut self) {
        for ri in 0..self.robots.len() {
            if self.settings.wheels == WheelModel::Rollers {
                self.seat_rollers(ri);
            }
            let robot = &self.robots[ri];
            let chassis = &self.world.bodies[robot.chassis];
            let (chassis_rot, chassis_angvel) = (*chassis.rotation(), chassis.angvel());
            let p = robot.params;
            let r = p.wheel_radius_m;
            let fr = WheelFriction::of(robot.friction);
            let mut chassis_torque = Vector::ZERO;
            let mut torques = Vec::with_capacity(3);
            let mut grips = Vec::with_capacity(3);
            for (i, w) in robot.wheels.iter().enumerate() {
                let axis = chassis_rot * w.axis_local;
                let wheel = &self.world.bodies[w.body];
                let omega = f64::from((wheel.angvel() - chassis_angvel).dot(axis));
                // The roller axis t_i = −axis, and the rolling direction D_i = ẑ × t_i.
                let t_axis = Vector::new(-axis.x, -axis.y, 0.0).normalize_or_zero();
                let roll = Vector::Z.cross(t_axis);
                let hub_v = chassis.velocity_at_point(wheel.translation());
                // Model (4)'s V_i = P(θ)·Z₂: the wheel centre's speed along D_i, carried by the chassis.
                let rolling_v = f64::from(hub_v.dot(roll));
                let force = p.motor_force_n(robot.u_v[i], r * omega) - fr.rolling_at(rolling_v);
                let torque = axis * (r * force) as f32;
                chassis_torque -= torque;
                torques.push((w.body, torque));
                // The friction joint: the grip joint of a `contact` wheel (with the grip μ·N along
                // D_i) or the slide joint of a `rollers` wheel (whose rollers give the grip).
                let (joint, normal_n, grips_rolling) = match (&w.contact, &w.slide) {
                    (Some(cw), _) => (cw.grip, cw.normal_n, true),
                    (None, Some(slide)) => (slide.joint, slide.normal_n, false),
                    (None, None) => continue,
                };
                let centre = wheel.translation();
                let contact = Vector::new(centre.x, centre.y, (centre.z - r as f32).max(0.0));
                // Friction frame: x along the roller axis, y along the rolling direction.
                let frame_world = Pose::from_parts(
                    contact,
                    Rotation::from_mat3(&Mat3::from_cols(t_axis, roll, Vector::Z)),
                );
                let frame_wheel = wheel.position().inverse() * frame_world;
                let mu = self.ground_mu(f64::from(contact.x), f64::from(contact.y));
                let n = f64::from(normal_n.max(0.0));
                let transverse_max = fr.transverse_n.min(mu * n);
                let slide_v = f64::from(hub_v.dot(t_axis));
                let grip_max = if grips_rolling { mu * n } else { 0.0 };
                grips.push((
                    joint,
                    frame_world,
                    frame_wheel,
                    secant_damping(transverse_max, slide_v, fr.smoothing_mps) as f32,
                    transverse_max as f32,
                    grip_max as f32,
                ));
            }
            let chassis = robot.chassis;
            for (body, torque) in torques {
                if let Some(b) = self.world.bodies.get_mut(body) {
                    b.reset_torques(true);
                    b.add_torque(torque, true);
                }
            }
            for (grip, frame_world, frame_wheel, damping, transverse_max, grip_max) in grips {
                if let Some(j) = self.world.impulse_joints.get_mut(grip, true) {
                    j.data.set_local_frame1(frame_world);
                    j.data.set_local_frame2(frame_wheel);
                    j.data.set_motor_velocity(JointAxis::LinX, 0.0, damping);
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

#[cfg(test)]
mod tests {
    use super::*;

    /// −c·v with the secant damping is F·tanh(v/v_s) at every speed, F/v_s at rest.
    #[test]
    fn secant_damping_gives_the_models_tanh_friction() {
        for v in [-0.3, -0.01, -1e-7, 0.0, 2e-6, 0.004, 0.05, 2.0] {
            let c = secant_damping(5.0, v, 0.005);
            assert!(
                (c * v - 5.0 * (v / 0.005f64).tanh()).abs() < 1e-9,
                "v = {v}"
            );
        }
        assert!((secant_damping(5.0, 0.0, 0.005) - 1000.0).abs() < 1e-9);
    }
}
