//! Moving robots between Rapier worlds, for lanes that regroup robots by reach (`sim::lanes`):
//! a robot leaves a world as a [`RobotCargo`] — its parameters, friction, voltages, payloads,
//! every body's pose and velocity, its wheels' and rollers' bookkeeping — and is rebuilt in
//! another world in the same state. What does not move is what the next step computes afresh:
//! contact manifolds and the solver's warm-start impulses.

use super::*;

/// A body's pose and velocity.
#[derive(Debug, Clone, Copy)]
struct BodyState {
    pose: Pose,
    linvel: Vector,
    angvel: Vector,
}

impl BodyState {
    fn of(b: &RigidBody) -> Self {
        BodyState {
            pose: *b.position(),
            linvel: b.linvel(),
            angvel: b.angvel(),
        }
    }

    fn put(&self, b: &mut RigidBody) {
        b.set_position(self.pose, false);
        b.set_linvel(self.linvel, false);
        b.set_angvel(self.angvel, false);
    }
}

/// One wheel's state.
#[derive(Debug, Clone)]
struct WheelCargo {
    hub: BodyState,
    angle_rad: f64,
    /// The normal force its friction limits use (N).
    normal_n: f32,
    rollers: Vec<Roller>,
    /// Each row link: the roller it stands for, its joint coordinate, its body.
    links: Vec<(usize, f32, BodyState)>,
    /// The wheel multibody's generalized velocity.
    velocity: Vec<f32>,
}

/// Everything a robot is in a world, to rebuild it in another ([`RapierPlant::take_robot`]).
#[derive(Debug, Clone)]
pub struct RobotCargo {
    params: RobotParams,
    friction: Friction,
    u_v: [f64; 3],
    theta_rad: f64,
    payloads: Vec<(f64, f64)>,
    chassis: BodyState,
    wheels: Vec<WheelCargo>,
}

impl RapierPlant {
    /// A world like this one (settings, zones, obstacles, clock) without robots.
    pub fn empty_like(&self) -> RapierPlant {
        let dt_s = f64::from(self.world.integration_parameters.dt);
        let mut plant = RapierPlant::new(self.settings.clone(), dt_s, []);
        plant.t_s = self.t_s;
        plant
    }

    /// Robot `robot`'s state, to rebuild it in another world with [`RapierPlant::put_robot`];
    /// this world keeps it.
    pub fn take_robot(&self, robot: usize) -> RobotCargo {
        let r = &self.robots[robot];
        let bodies = &self.world.bodies;
        let wheels = r
            .wheels
            .iter()
            .map(|w| {
                let mb = w
                    .roller_joint
                    .and_then(|h| self.world.multibody_joints.get(h))
                    .map(|(mb, _)| mb);
                WheelCargo {
                    hub: BodyState::of(&bodies[w.body]),
                    angle_rad: w.angle_rad,
                    normal_n: match (&w.contact, &w.slide) {
                        (Some(c), _) => c.normal_n,
                        (None, Some(s)) => s.normal_n,
                        (None, None) => 0.0,
                    },
                    rollers: w.rollers.clone(),
                    links: w
                        .row_links
                        .iter()
                        .map(|l| {
                            let q = mb
                                .and_then(|mb| mb.link(l.link_id))
                                .map_or(0.0, |link| link.joint.coords()[3]);
                            (l.seated, q, BodyState::of(&bodies[l.body]))
                        })
                        .collect(),
                    velocity: mb.map_or_else(Vec::new, |mb| {
                        mb.generalized_velocity().iter().copied().collect()
                    }),
                }
            })
            .collect();
        RobotCargo {
            params: r.params,
            friction: r.friction,
            u_v: r.u_v,
            theta_rad: r.theta_rad,
            payloads: r
                .payloads
                .iter()
                .map(|p| (p.mass_kg, p.inertia_kg_m2))
                .collect(),
            chassis: BodyState::of(&bodies[r.chassis]),
            wheels,
        }
    }

    /// Rebuilds a robot from [`RapierPlant::take_robot`] as this world's last robot.
    pub fn put_robot(&mut self, cargo: &RobotCargo) {
        let state = RobotState {
            pose: Vec3::new(
                f64::from(cargo.chassis.pose.translation.x),
                f64::from(cargo.chassis.pose.translation.y),
                cargo.theta_rad,
            ),
            twist: Vec3::zeros(),
        };
        let k = self.robots.len();
        self.add_robot(cargo.params, cargo.friction, state);
        for &(m, j) in &cargo.payloads {
            self.change_payload(k, m, j);
        }
        // The robot's mass and inertia are its parameters' (payloads included), not the start's
        // plus the payloads once more.
        self.set_mass_properties(k, cargo.params.mass_kg, cargo.params.inertia_kg_m2);
        let world = &mut self.world;
        let r = &mut self.robots[k];
        r.u_v = cargo.u_v;
        r.theta_rad = cargo.theta_rad;
        cargo.chassis.put(&mut world.bodies[r.chassis]);
        for (w, wc) in r.wheels.iter_mut().zip(&cargo.wheels) {
            wc.hub.put(&mut world.bodies[w.body]);
            w.angle_rad = wc.angle_rad;
            if let Some(c) = &mut w.contact {
                c.normal_n = wc.normal_n;
            }
            if let Some(s) = &mut w.slide {
                s.normal_n = wc.normal_n;
            }
            w.rollers.clone_from(&wc.rollers);
            let Some((mb, _)) = w
                .roller_joint
                .and_then(|h| world.multibody_joints.get_mut(h))
            else {
                continue;
            };
            for (link, &(seated, q, _)) in w.row_links.iter_mut().zip(&wc.links) {
                link.seated = seated;
                if let Some(l) = mb.link_mut(link.link_id) {
                    l.joint.data.local_frame1 = w.rollers[seated].frame;
                    let dq = q - l.joint.coords()[3];
                    l.joint.apply_displacement(&[dq]);
                }
            }
            for (v, &was) in mb.generalized_velocity_mut().iter_mut().zip(&wc.velocity) {
                *v = was;
            }
            mb.forward_kinematics(&world.bodies, true);
            for (link, (_, _, body)) in w.row_links.iter().zip(&wc.links) {
                body.put(&mut world.bodies[link.body]);
            }
        }
        // The colliders follow their bodies now, not at the next step: what is drawn and what
        // the next collision pass sees is where the robot is.
        world
            .bodies
            .propagate_modified_body_positions_to_colliders(&mut world.colliders);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A robot moved to another world is there in the state it left — pose, twist, heading,
    /// wheel and roller angles, mass with its payload, the payload's box — and goes on moving as
    /// it would have (not bit for bit: the new world starts without the old one's warm start).
    #[test]
    fn a_robot_moved_to_another_world_arrives_as_it_left_and_moves_on_alike() {
        for wheels in [WheelModel::Contact, WheelModel::Rollers] {
            let settings = RapierSettings {
                wheels,
                ..RapierSettings::default()
            };
            let friction = Friction::Coulomb {
                wheel_n: 5.0,
                transverse_n: 5.0,
                smoothing_mps: 0.005,
            };
            let start = RobotState {
                pose: Vec3::new(0.3, -0.2, 0.4),
                twist: Vec3::zeros(),
            };
            let mut a = RapierPlant::new(settings, 1e-3, [(RobotParams::PAPER, friction, start)]);
            a.set_voltages(0, [6.0, -9.0, 3.0]);
            for k in 0..400 {
                if k == 100 {
                    a.add_payload(0, 8.0, 0.2);
                }
                a.step(1e-3).unwrap();
            }
            let mut b = a.empty_like();
            b.put_robot(&a.take_robot(0));
            assert_eq!(a.state(0), b.state(0), "{wheels:?}");
            assert_eq!(a.mass_properties(0), b.mass_properties(0));
            assert_eq!(a.wheel_angles_rad(0), b.wheel_angles_rad(0));
            assert_eq!(a.looks().robots, b.looks().robots);
            assert_eq!(a.chassis_height_m(0), b.chassis_height_m(0));
            for _ in 0..300 {
                a.step(1e-3).unwrap();
                b.step(1e-3).unwrap();
            }
            let (sa, sb) = (a.state(0), b.state(0));
            assert!(
                (sa.pose - sb.pose).norm() < 1e-3 && (sa.twist - sb.twist).norm() < 1e-2,
                "{wheels:?}: {sa:?} against {sb:?}"
            );
        }
    }
}
