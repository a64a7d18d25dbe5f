//! The camera a window's frame is drawn through, where the geometry may depend on it.

use super::*;

/// The camera a frame is drawn through, when the geometry may depend on it: robots small on
/// screen are cut into fewer triangles (the window's frame rate on a software adapter is bound by
/// the triangles it builds, uploads and rasterises).
#[derive(Debug, Clone, Copy)]
pub struct View {
    /// World to WebGPU clip space, as the frame is drawn with.
    pub view_proj: Mat4,
    /// The frame's size (px): width, height.
    pub size_px: [u32; 2],
}

/// The shortest segment (px on screen) of a trail in a window.
pub(super) const TRAIL_STEP_PX: f32 = 2.0;

impl View {
    /// The points of `pts` (on the ground at height `z`) at least TRAIL_STEP_PX apart on screen
    /// from the one kept before, and the last; points behind the camera are all kept.
    pub(super) fn thin(&self, pts: &[[f64; 2]], z: f32) -> Vec<[f64; 2]> {
        let half = glam::Vec2::new(self.size_px[0] as f32, self.size_px[1] as f32) * 0.5;
        let screen = |p: &[f64; 2]| {
            let c = self.view_proj * Vec4::new(p[0] as f32, p[1] as f32, z, 1.0);
            (c.w > 1e-6).then(|| glam::Vec2::new(c.x / c.w, c.y / c.w) * half)
        };
        let mut out = Vec::with_capacity(pts.len().min(4096));
        let mut last: Option<glam::Vec2> = None;
        for (i, p) in pts.iter().enumerate() {
            let s = screen(p);
            let keep = match (s, last) {
                (Some(s), Some(l)) => s.distance(l) >= TRAIL_STEP_PX || i + 1 == pts.len(),
                _ => true,
            };
            if keep {
                out.push(*p);
                last = s;
            }
        }
        out
    }

    /// How many pixels `radius_m` at `centre` spans on screen (the longest of three axes); full
    /// size when behind the camera.
    pub(super) fn radius_px(&self, centre: Vec3, radius_m: f32) -> f32 {
        let ndc = |p: Vec3| {
            let c = self.view_proj * Vec4::new(p.x, p.y, p.z, 1.0);
            (c.w > 1e-6).then(|| glam::Vec2::new(c.x / c.w, c.y / c.w))
        };
        let Some(o) = ndc(centre) else {
            return f32::INFINITY;
        };
        let half = glam::Vec2::new(self.size_px[0] as f32, self.size_px[1] as f32) * 0.5;
        [Vec3::X, Vec3::Y, Vec3::Z]
            .iter()
            .filter_map(|d| ndc(centre + *d * radius_m).map(|p| ((p - o) * half).length()))
            .fold(0.0, f32::max)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The paper's ellipse scene, its snapshot at t = 0 and the top camera over `half_m` metres
    /// either side of the robot, in a 1000×1000 frame.
    fn ellipse_seen_from_above(half_m: f32) -> (Snapshot, Bounds, View) {
        let path = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/assets/scenes/paper-ellipse.ron"
        );
        let scene = crate::scene::Scene::load(std::path::Path::new(path)).unwrap();
        let sim = crate::sim::Sim::new(&scene, crate::sim::PlantChoice::Scene, None).unwrap();
        let snap = sim.view();
        let p = snap.robots[0].pose;
        let (x, y) = (p[0] as f32, p[1] as f32);
        let bounds = Bounds {
            min: [x - half_m, y - half_m],
            max: [x + half_m, y + half_m],
        };
        let camera = crate::render::camera::Camera::frame(
            crate::render::camera::CameraView::Top,
            &snap,
            &bounds,
            1.0,
        );
        let view = View {
            view_proj: camera.view_proj,
            size_px: [1000, 1000],
        };
        (snap, bounds, view)
    }

    #[test]
    fn robots_small_on_screen_get_fewer_triangles_and_large_ones_full_detail() {
        let (snap, bounds, close) = ellipse_seen_from_above(0.3);
        let full = SceneGeometry::build(&snap, &bounds);
        let mut g = SceneGeometry::default();
        g.rebuild(&snap, &bounds, Some(&close));
        // A 58 mm wheel across a 0.6 m view of 1000 px is ~100 px: everything, as offscreen.
        assert_eq!(g, full);
        let (snap, bounds, far) = ellipse_seen_from_above(8.0);
        let full = SceneGeometry::build(&snap, &bounds).triangles.len();
        g.rebuild(&snap, &bounds, Some(&far));
        let few = g.triangles.len();
        assert!(
            few * 5 < full * 2,
            "{few} triangles for a robot 4 px across, {full} in full detail"
        );
        // The paths and the grid do not depend on the detail.
        assert_eq!(g.lines, SceneGeometry::build(&snap, &bounds).lines);
    }

    #[test]
    fn a_window_keeps_a_trail_point_every_two_pixels() {
        let (_, _, view) = ellipse_seen_from_above(1.0);
        // 1000 px over 2.12 m (a 6 % margin): 472 px/m. A 1 m straight trail of 10,000 points.
        let pts: Vec<[f64; 2]> = (0..10_000).map(|i| [i as f64 * 1e-4, 0.3]).collect();
        let kept = view.thin(&pts, Z_PATH);
        assert!(
            (230..=242).contains(&kept.len()),
            "{} points kept of 10,000 over 472 px",
            kept.len()
        );
        assert_eq!(kept.first(), pts.first());
        assert_eq!(kept.last(), pts.last());
        // A robot at rest leaves its first and last point.
        assert_eq!(view.thin(&[[0.1, 0.1]; 500], Z_PATH).len(), 2);
    }
}
