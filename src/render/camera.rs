//! Cameras: what part of the world a frame shows. "Frame everything" bounds of a snapshot, a
//! top-down orthographic view, a perspective orbit view, and a close-up of one wheel. Produces
//! view-projection matrices in WebGPU's clip space (z in [0, 1], y up).

use crate::robot::WHEEL_ANGLES_RAD;
use crate::snapshot::Snapshot;
use glam::{Mat4, Vec3};

/// Which camera draws the frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum CameraView {
    /// Straight down, orthographic, x to the right and y up: the paper's figures.
    #[default]
    Top,
    /// Perspective from the south-west, 35° above the ground.
    Orbit,
    /// Perspective close-up of one wheel of one robot, from outside the robot.
    Wheel {
        /// The robot's index in the snapshot (out of range: the bounds' centre is shown).
        robot: usize,
        /// The wheel's index, 0 to 2 (larger ones show wheel 2).
        wheel: usize,
    },
}

/// A rectangle on the ground holding everything worth showing (m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bounds {
    /// The corner of least x and y (m).
    pub min: [f32; 2],
    /// The corner of greatest x and y (m).
    pub max: [f32; 2],
}

impl Bounds {
    /// The bounds of every path, goal, robot, zone and obstacle of the snapshot (at least 1 m wide).
    pub fn of(snap: &Snapshot) -> Self {
        let mut b = Bounds {
            min: [f32::INFINITY; 2],
            max: [f32::NEG_INFINITY; 2],
        };
        // Far-off points (a diverged robot) count as if at FAR_M: the frame stays finite.
        const FAR_M: f64 = 1e7;
        let mut add = |x: f64, y: f64, pad: f64| {
            if x.is_finite() && y.is_finite() {
                let (x, y) = (x.clamp(-FAR_M, FAR_M), y.clamp(-FAR_M, FAR_M));
                b.min[0] = b.min[0].min((x - pad) as f32);
                b.min[1] = b.min[1].min((y - pad) as f32);
                b.max[0] = b.max[0].max((x + pad) as f32);
                b.max[1] = b.max[1].max((y + pad) as f32);
            }
        };
        for r in &snap.robots {
            let pad = r.base_radius_m + r.wheel_radius_m;
            add(r.pose[0], r.pose[1], pad);
            for p in r
                .trail
                .iter()
                .chain(&r.reference_path)
                .chain(&r.measured_trail)
            {
                add(p[0], p[1], 0.0);
            }
            if let Some(g) = r.goal {
                add(g[0], g[1], r.base_radius_m);
            }
        }
        for z in &snap.zones {
            add(z.min_m[0], z.min_m[1], 0.0);
            add(z.max_m[0], z.max_m[1], 0.0);
        }
        for o in &snap.obstacles {
            let h = o.half_extents_m[0].hypot(o.half_extents_m[1]);
            add(o.center_m[0], o.center_m[1], h);
        }
        if !b.min[0].is_finite() {
            b = Bounds {
                min: [-0.5, -0.5],
                max: [0.5, 0.5],
            };
        }
        // At least 0.8 m on each side, about the same centre.
        for k in 0..2 {
            let (c, half) = (0.5 * (b.min[k] + b.max[k]), 0.5 * (b.max[k] - b.min[k]));
            let half = half.max(0.4);
            b.min[k] = c - half;
            b.max[k] = c + half;
        }
        b
    }

    /// The rectangle's centre, on the ground (z = 0) (m).
    pub fn centre(&self) -> Vec3 {
        Vec3::new(
            0.5 * (self.min[0] + self.max[0]),
            0.5 * (self.min[1] + self.max[1]),
            0.0,
        )
    }

    /// The larger side (m).
    pub fn extent_m(&self) -> f32 {
        (self.max[0] - self.min[0]).max(self.max[1] - self.min[1])
    }

    /// The ground drawn under the bounds: a margin around them, snapped out to decimetres.
    pub fn ground_rect(&self) -> ([f32; 2], [f32; 2]) {
        // Wide enough to fill any view of the bounds, even a wide one from low down.
        let m = 1.5 * self.extent_m();
        let snap_lo = |v: f32| ((v - m) * 10.0).floor() / 10.0;
        let snap_hi = |v: f32| ((v + m) * 10.0).ceil() / 10.0;
        (
            [snap_lo(self.min[0]), snap_lo(self.min[1])],
            [snap_hi(self.max[0]), snap_hi(self.max[1])],
        )
    }
}

/// A camera placed for one frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Camera {
    /// World to WebGPU clip space (z in [0, 1]).
    pub view_proj: Mat4,
}

impl Camera {
    /// Places `view` so that it shows `bounds` (or its wheel) in an image of `aspect` = width / height.
    pub fn frame(view: CameraView, snap: &Snapshot, bounds: &Bounds, aspect: f32) -> Self {
        let centre = bounds.centre();
        let half = [
            0.5 * (bounds.max[0] - bounds.min[0]),
            0.5 * (bounds.max[1] - bounds.min[1]),
        ];
        match view {
            CameraView::Top => {
                // 6 % margin, the scene's aspect kept.
                let mut hw = 1.06 * half[0];
                let mut hh = 1.06 * half[1];
                if hw / hh > aspect {
                    hh = hw / aspect;
                } else {
                    hw = hh * aspect;
                }
                let eye = centre + Vec3::Z * 10.0;
                let view = glam::camera::rh::view::look_at_mat4(eye, centre, Vec3::Y);
                let proj =
                    glam::camera::rh::proj::directx::orthographic(-hw, hw, -hh, hh, 1.0, 20.0);
                Camera {
                    view_proj: proj * view,
                }
            }
            CameraView::Orbit => {
                let fov_y = 40f32.to_radians();
                let (az, el) = (-115f32.to_radians(), 35f32.to_radians());
                let dir = Vec3::new(el.cos() * az.cos(), el.cos() * az.sin(), el.sin());
                // Start from the bounding sphere, then close in until the bounds' corners (up to
                // robot height) fill 90 % of the frame; the projection scales about as 1/distance.
                let mut dist = half[0].hypot(half[1]).max(0.3) / (0.5 * fov_y).sin();
                // Up to the top of the tallest robot with its payloads.
                let top = snap
                    .robots
                    .iter()
                    .flat_map(|r| {
                        let chassis = r.chassis_height_m.unwrap_or(r.wheel_radius_m) + 0.05;
                        r.payloads
                            .iter()
                            .map(|p| p.center_m[2] + 0.5 * p.size_m[2])
                            .chain([chassis, r.wheel_radius_m * 2.0])
                    })
                    .filter(|z| z.is_finite())
                    .fold(0.15_f64, f64::max)
                    .min(10.0) as f32;
                let corners: Vec<Vec3> = [0.0, top]
                    .iter()
                    .flat_map(|&z| {
                        [bounds.min, bounds.max]
                            .map(|p| p[0])
                            .into_iter()
                            .flat_map(move |x| {
                                [bounds.min[1], bounds.max[1]].map(|y| Vec3::new(x, y, z))
                            })
                    })
                    .collect();
                for _ in 0..4 {
                    let cam = Self::perspective(centre, dir, dist, fov_y, aspect);
                    let reach = corners
                        .iter()
                        .map(|&c| {
                            let p = cam.view_proj.project_point3(c);
                            p.x.abs().max(p.y.abs())
                        })
                        .fold(0.0_f32, f32::max);
                    if !(reach.is_finite() && reach > 0.0) {
                        break;
                    }
                    dist *= reach / 0.9;
                }
                Self::perspective(centre, dir, dist, fov_y, aspect)
            }
            CameraView::Wheel { robot, wheel } => {
                let (target, outward, wheel_r) = match snap.robots.get(robot) {
                    Some(r) => {
                        let phi = r.pose[2] + WHEEL_ANGLES_RAD[wheel.min(2)];
                        let z = r.chassis_height_m.unwrap_or(r.wheel_radius_m);
                        let out = Vec3::new(phi.cos() as f32, phi.sin() as f32, 0.0);
                        let c = Vec3::new(r.pose[0] as f32, r.pose[1] as f32, z as f32)
                            + out * r.base_radius_m as f32;
                        (c, out, r.wheel_radius_m as f32)
                    }
                    None => (centre, Vec3::X, 0.058),
                };
                // From outside the robot, a little to the side and above, so both rows show.
                let side = Vec3::Z.cross(outward);
                let dir = (0.6 * outward + side + 0.55 * Vec3::Z).normalize();
                Self::perspective(target, dir, 6.0 * wheel_r, 35f32.to_radians(), aspect)
            }
        }
    }

    fn perspective(target: Vec3, dir: Vec3, dist: f32, fov_y: f32, aspect: f32) -> Self {
        let eye = target + dir * dist;
        let view = glam::camera::rh::view::look_at_mat4(eye, target, Vec3::Z);
        let proj =
            glam::camera::rh::proj::directx::perspective(fov_y, aspect, 0.02 * dist, 6.0 * dist);
        Camera {
            view_proj: proj * view,
        }
    }
}
