//! The sandbox's camera: orbit (perspective) or top (orthographic), moved by the mouse, and picking
//! of ground points under the cursor with a parry3d ray cast.

use crate::render::Bounds;
use crate::render::glam::{Mat4, Vec3};
use crate::snapshot::Snapshot;
use rapier3d::parry::query::{Ray, RayCast};
use rapier3d::parry::shape::HalfSpace;

#[derive(Debug, Clone)]
pub struct OrbitCamera {
    pub target: Vec3,
    pub distance: f32,
    pub azimuth: f32,
    pub elevation: f32,
    /// Half the height the top view shows (m).
    pub top_half_height: f32,
    pub aspect: f32,
    pub top: bool,
}

const FOV_Y: f32 = 0.698_131_7; // 40°

impl OrbitCamera {
    /// Frames everything in `snap`, as `render::Camera::frame` does for the same view.
    pub fn framing(snap: &Snapshot, aspect: f32, top: bool) -> Self {
        let b = Bounds::of(snap);
        let half = [0.5 * (b.max[0] - b.min[0]), 0.5 * (b.max[1] - b.min[1])];
        let hh = (1.06 * half[1]).max(1.06 * half[0] / aspect);
        Self {
            target: b.centre(),
            distance: half[0].hypot(half[1]).max(0.3) / (0.5 * FOV_Y).sin(),
            azimuth: -115f32.to_radians(),
            elevation: 35f32.to_radians(),
            top_half_height: hh,
            aspect,
            top,
        }
    }

    pub fn view_proj(&self) -> Mat4 {
        if self.top {
            let hh = self.top_half_height;
            let hw = hh * self.aspect;
            let eye = self.target + Vec3::Z * 10.0;
            let view =
                crate::render::glam::camera::rh::view::look_at_mat4(eye, self.target, Vec3::Y);
            let proj = crate::render::glam::camera::rh::proj::directx::orthographic(
                -hw, hw, -hh, hh, 1.0, 20.0,
            );
            return proj * view;
        }
        let (az, el) = (self.azimuth, self.elevation);
        let dir = Vec3::new(el.cos() * az.cos(), el.cos() * az.sin(), el.sin());
        let eye = self.target + dir * self.distance;
        let view = crate::render::glam::camera::rh::view::look_at_mat4(eye, self.target, Vec3::Z);
        let proj = crate::render::glam::camera::rh::proj::directx::perspective(
            FOV_Y,
            self.aspect,
            0.02 * self.distance,
            8.0 * self.distance,
        );
        proj * view
    }

    /// Right drag: turn around the target.
    pub fn orbit(&mut self, dx: f64, dy: f64) {
        self.azimuth -= dx as f32 * 0.008;
        self.elevation = (self.elevation + dy as f32 * 0.008).clamp(0.05, 1.55);
    }

    /// Middle drag: move the target with the ground under the cursor.
    pub fn pan(&mut self, dx: f64, dy: f64, height_px: u32) {
        let metres_per_px = if self.top {
            2.0 * self.top_half_height / height_px.max(1) as f32
        } else {
            2.0 * self.distance * (0.5 * FOV_Y).tan() / height_px.max(1) as f32
        };
        let (right, up) = if self.top {
            (Vec3::X, Vec3::Y)
        } else {
            let f = Vec3::new(self.azimuth.cos(), self.azimuth.sin(), 0.0);
            (Vec3::Z.cross(f) * -1.0, f * -1.0)
        };
        self.target += (right * -(dx as f32) + up * dy as f32) * metres_per_px;
    }

    /// T: top view or orbit view, at the same scale (the top view's half height is what the orbit
    /// view shows at its target).
    pub fn toggle_top(&mut self) {
        let half_fov = (0.5 * FOV_Y).tan();
        if self.top {
            self.distance = (self.top_half_height / half_fov).clamp(0.2, 500.0);
        } else {
            self.top_half_height = (self.distance * half_fov).clamp(0.05, 300.0);
        }
        self.top = !self.top;
    }

    /// Wheel: closer (positive) or further.
    pub fn zoom(&mut self, lines: f64) {
        let k = 0.9f32.powf(lines as f32);
        self.distance = (self.distance * k).clamp(0.2, 500.0);
        self.top_half_height = (self.top_half_height * k).clamp(0.05, 300.0);
    }

    /// The pixel of a `w`×`h` window where the ground point `p` (z = 0) is drawn; `None` when it
    /// is behind the camera or outside the window.
    #[cfg_attr(not(target_arch = "wasm32"), allow(dead_code))]
    pub fn screen_of(&self, p: [f64; 2], w: u32, h: u32) -> Option<[f64; 2]> {
        let clip = self.view_proj() * Vec3::new(p[0] as f32, p[1] as f32, 0.0).extend(1.0);
        if clip.w <= 0.0 {
            return None;
        }
        let (x, y) = (clip.x / clip.w, clip.y / clip.w);
        let px = f64::from((x + 1.0) * 0.5 * w as f32);
        let py = f64::from((1.0 - y) * 0.5 * h as f32);
        (x.abs() <= 1.0 && y.abs() <= 1.0).then_some([px, py])
    }

    /// The ground point (z = 0) under pixel (x, y) of a `w`×`h` window.
    pub fn pick_ground(&self, x: f64, y: f64, w: u32, h: u32) -> Option<[f64; 2]> {
        let ndc_x = 2.0 * x as f32 / w.max(1) as f32 - 1.0;
        let ndc_y = 1.0 - 2.0 * y as f32 / h.max(1) as f32;
        let inv = self.view_proj().inverse();
        let near = inv.project_point3(Vec3::new(ndc_x, ndc_y, 0.0));
        let far = inv.project_point3(Vec3::new(ndc_x, ndc_y, 1.0));
        let ray = Ray::new(near, (far - near).normalize());
        let ground = HalfSpace::new(Vec3::Z);
        let toi = ground.cast_ray(&rapier3d::math::Pose::IDENTITY, &ray, 1e4, true)?;
        let p = ray.point_at(toi);
        Some([f64::from(p.x), f64::from(p.y)])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::{Camera, CameraView};

    #[test]
    fn the_first_top_view_is_the_offline_renderers() {
        // Scripts map world points to window pixels with `render::Camera`; the window must agree.
        let scene = crate::scene::Scene::parse(super::super::PLAYGROUND, "playground.ron").unwrap();
        let sim = crate::sim::Sim::new(&scene, crate::sim::PlantChoice::Scene, None).unwrap();
        let snap = sim.view();
        let app = OrbitCamera::framing(&snap, 16.0 / 9.0, true).view_proj();
        let offline =
            Camera::frame(CameraView::Top, &snap, &Bounds::of(&snap), 16.0 / 9.0).view_proj;
        assert!(app.abs_diff_eq(offline, 1e-6), "{app} vs {offline}");
    }

    #[test]
    fn a_ground_point_drawn_at_a_pixel_is_picked_back_there() {
        // The web page maps floor points to canvas pixels with `screen_of`; a click there must
        // pick the same point, in both views.
        let mut cam = OrbitCamera {
            target: Vec3::new(0.2, -0.1, 0.0),
            distance: 3.0,
            azimuth: -2.0,
            elevation: 0.6,
            top_half_height: 1.2,
            aspect: 1.5,
            top: false,
        };
        for top in [false, true] {
            cam.top = top;
            for p in [[0.3, -0.2], [-0.5, 0.4], [0.0, 0.0]] {
                let [x, y] = cam.screen_of(p, 600, 400).unwrap();
                let q = cam.pick_ground(x, y, 600, 400).unwrap();
                assert!(
                    (q[0] - p[0]).abs() < 1e-4 && (q[1] - p[1]).abs() < 1e-4,
                    "{p:?} → {q:?}"
                );
            }
        }
        // Behind the orbit camera: nowhere on the screen.
        cam.top = false;
        let behind = [
            f64::from(cam.target.x + 50.0 * cam.azimuth.cos()),
            f64::from(cam.target.y + 50.0 * cam.azimuth.sin()),
        ];
        assert_eq!(cam.screen_of(behind, 600, 400), None);
    }

    #[test]
    fn picking_the_centre_of_the_top_view_gives_its_target() {
        let cam = OrbitCamera {
            target: Vec3::new(1.0, 2.0, 0.0),
            distance: 5.0,
            azimuth: 0.3,
            elevation: 0.6,
            top_half_height: 2.0,
            aspect: 1.5,
            top: true,
        };
        let p = cam.pick_ground(300.0, 200.0, 600, 400).unwrap();
        assert!(
            (p[0] - 1.0).abs() < 1e-4 && (p[1] - 2.0).abs() < 1e-4,
            "{p:?}"
        );
        let orbit = OrbitCamera { top: false, ..cam };
        let q = orbit.pick_ground(300.0, 200.0, 600, 400).unwrap();
        assert!(
            (q[0] - 1.0).abs() < 1e-3 && (q[1] - 2.0).abs() < 1e-3,
            "{q:?}"
        );
        // Halfway to the right edge of the top view: +x by half of the half width 2 × 1.5.
        let r = cam.pick_ground(450.0, 200.0, 600, 400).unwrap();
        assert!(
            (r[0] - 2.5).abs() < 1e-3 && (r[1] - 2.0).abs() < 1e-3,
            "{r:?}"
        );
    }
}
