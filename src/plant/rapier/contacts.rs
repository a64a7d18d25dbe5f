//! What the robots touch after a step, for drawing: each contact point of the narrow phase with the
//! force it carried, for `contact` wheels the grip joint's force at the wheel's contact point
//! (their ball touches the ground frictionlessly; the joint is their friction), and for `rollers`
//! the slide joint's F_T under the hub.

use super::{ContactMark, RapierPlant};
use rapier3d::prelude::*;

impl RapierPlant {
    pub(super) fn contact_marks(&self) -> Vec<ContactMark> {
        let dt = self.world.integration_parameters.dt;
        if dt <= 0.0 {
            return Vec::new();
        }
        // A joint motor's impulse and a contact's friction impulse are the last substep's (with n
        // substeps, the forces read as m·a/n); a contact's normal impulse is the whole step's.
        let substep = dt
            / self
                .world
                .integration_parameters
                .num_solver_iterations
                .max(1) as f32;
        let mut robot_body = std::collections::HashSet::new();
        for r in &self.robots {
            robot_body.insert(r.chassis);
            for w in &r.wheels {
                robot_body.insert(w.body);
                robot_body.extend(w.row_links.iter().map(|l| l.body));
            }
        }
        let mut marks = Vec::new();
        let mut grip_wheels = std::collections::HashSet::new();
        for w in self.robots.iter().flat_map(|r| &r.wheels) {
            // The friction joint of a `contact` wheel (whose ball touches the ground without
            // friction: its mark carries the normal force too) or of a `rollers` wheel (whose
            // rollers' contacts are marked below, with their normal force).
            let (joint, normal_n, with_normal) = match (&w.contact, &w.slide) {
                (Some(cw), _) => {
                    grip_wheels.insert(cw.collider);
                    (cw.grip, cw.normal_n, true)
                }
                (None, Some(slide)) => (slide.joint, slide.normal_n, false),
                (None, None) => continue,
            };
            let Some(j) = self.world.impulse_joints.get(joint) else {
                continue;
            };
            if normal_n <= 0.0 {
                continue;
            }
            // The joint's first body is the ground: its frame is the world's, and the motors'
            // impulse on the ground is minus the one on the wheel. Its axes lock nothing: the
            // friction motors (x: roller axis, y: rolling direction on `contact` wheels) are all
            // it does.
            let frame = j.data.local_frame1;
            let m = &j.data.motors;
            let f = -(frame.rotation * Vector::new(m[0].impulse, m[1].impulse, 0.0)) / substep;
            let p = frame.translation;
            let up = if with_normal { normal_n } else { 0.0 };
            marks.push(ContactMark {
                point_m: [p.x, p.y, p.z].map(f64::from),
                force_n: [f.x, f.y, f.z + up].map(f64::from),
            });
        }
        for pair in self.world.narrow_phase.contact_pairs() {
            if grip_wheels.contains(&pair.collider1) || grip_wheels.contains(&pair.collider2) {
                continue;
            }
            let body = |c: ColliderHandle| self.world.colliders.get(c).and_then(|c| c.parent());
            let (b1, b2) = (body(pair.collider1), body(pair.collider2));
            let on1 = b1.is_some_and(|b| robot_body.contains(&b));
            let on2 = b2.is_some_and(|b| robot_body.contains(&b));
            if !on1 && !on2 {
                continue;
            }
            let Some(c1) = self.world.colliders.get(pair.collider1) else {
                continue;
            };
            for m in pair.solver_manifolds() {
                for point in &m.points {
                    if point.data.impulse <= 0.0 {
                        continue;
                    }
                    // The impulse pushes the colliders apart along the normal (from 1 towards
                    // 2); friction is given as applied to the first body.
                    let on_2 = m.data.normal * point.data.impulse / dt
                        - point.data.warmstart_tangent_world / substep;
                    let f = if on2 { on_2 } else { -on_2 };
                    let p = c1.position() * point.local_p1;
                    marks.push(ContactMark {
                        point_m: [p.x, p.y, p.z].map(f64::from),
                        force_n: [f.x, f.y, f.z].map(f64::from),
                    });
                }
            }
        }
        marks
    }
}
