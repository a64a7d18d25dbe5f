//! Scene geometry: turns a `Snapshot` into lit triangles and wide-line segments in world
//! coordinates (metres, z up). Pure CPU code with no GPU type, so what it builds can be tested
//! without an adapter; `gpu` only uploads it. Here: the frame's ground, paths and goals and the
//! shapes everything is made of; `robot` the robots; `view` the window's camera, which robots'
//! detail and trails' thinning follow.

use super::camera::Bounds;
use crate::plant::RollerLayout;
use crate::robot::WHEEL_ANGLES_RAD;
use crate::snapshot::{RobotSnapshot, Snapshot};
use bytemuck::{Pod, Zeroable};
use glam::{Mat4, Quat, Vec3, Vec4};
use std::f32::consts::TAU;

mod robot;
mod view;
use robot::Detail;
pub use view::View;

/// A vertex of a flat-shaded triangle.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
pub struct MeshVertex {
    /// Where it is (m, world frame, z up).
    pub position: [f32; 3],
    /// The triangle's unit normal by its winding (world frame); lighting takes its absolute value.
    pub normal: [f32; 3],
    /// Its colour (sRGB with alpha, 0..=1).
    pub color: [f32; 4],
}

/// A corner of a wide line segment a→b: the vertex shader pushes it `side`·width/2 pixels off the
/// segment's screen direction, at end a (`end` = 0) or b (`end` = 1), and half a width past that end.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
pub struct LineVertex {
    /// The segment's first end (m, world frame).
    pub a: [f32; 3],
    /// The segment's second end (m, world frame).
    pub b: [f32; 3],
    /// The line's colour (sRGB with alpha, 0..=1).
    pub color: [f32; 4],
    /// The line's width on screen (px).
    pub width_px: f32,
    /// Which side of the segment this corner lies on: −1 or +1.
    pub side: f32,
    /// Which end this corner belongs to: 0 at a, 1 at b.
    pub end: f32,
}

/// Everything one frame draws.
#[derive(Debug, Default, Clone, PartialEq)]
pub struct SceneGeometry {
    /// Three vertices per triangle, no index buffer.
    pub triangles: Vec<MeshVertex>,
    /// Six vertices (two triangles) per wide segment.
    pub lines: Vec<LineVertex>,
}

/// sRGB colour with alpha, components 0..=1 (the render target is sRGB, so these are what the
/// PNG shows).
pub type Color = [f32; 4];

const fn rgb(r: u8, g: u8, b: u8) -> Color {
    [r as f32 / 255.0, g as f32 / 255.0, b as f32 / 255.0, 1.0]
}

/// One colour per robot, in scene order ([`crate::snapshot::ROBOT_RGB`]).
pub const ROBOT_COLORS: [Color; 10] = {
    let mut out = [[0.0; 4]; 10];
    let mut i = 0;
    while i < 10 {
        let [r, g, b] = crate::snapshot::ROBOT_RGB[i];
        out[i] = rgb(r, g, b);
        i += 1;
    }
    out
};

/// The clear colour, which is also the ground's.
pub const BACKGROUND: Color = rgb(232, 232, 226);
const GRID_MINOR: Color = rgb(208, 208, 200);
const GRID_MAJOR: Color = rgb(160, 160, 152);
const AXIS_X: Color = rgb(200, 40, 40);
const AXIS_Y: Color = rgb(40, 150, 40);
const REFERENCE: Color = rgb(60, 60, 60);
const OBSTACLE: Color = rgb(120, 130, 150);

/// Heights of the flat layers above the ground, so depth testing orders them (m).
const Z_ZONE: f32 = 0.0005;
const Z_GRID: f32 = 0.001;
const Z_PATH: f32 = 0.002;
const Z_GOAL: f32 = 0.003;

/// Line widths (px).
pub const TRAIL_WIDTH_PX: f32 = 3.0;
const MEASURED_WIDTH_PX: f32 = 1.5;
const REFERENCE_WIDTH_PX: f32 = 2.0;
const GRID_MINOR_PX: f32 = 1.0;
const GRID_MAJOR_PX: f32 = 1.5;
const AXIS_PX: f32 = 2.5;

/// Coordinates are kept within this (m) before they become f32, so that a robot that flew off
/// to 1e300 m gives a point far off screen rather than an infinity that poisons the frame.
const FAR_M: f64 = 1e7;

/// The most points of one polyline that become segments; longer ones are thinned evenly (a
/// 4-hour trail at 100 Hz has 1.4 M points, far more than a frame has pixels along it).
const MAX_POLYLINE_POINTS: usize = 50_000;

/// The most dashes of one dashed path.
const MAX_DASHES: f32 = 20_000.0;

/// The most grid lines along each axis.
const MAX_GRID_LINES: f32 = 200.0;

fn v3(x: f64, y: f64, z: f64) -> Vec3 {
    let far = |v: f64| {
        if v.is_nan() {
            0.0
        } else {
            v.clamp(-FAR_M, FAR_M)
        }
    };
    let (x, y) = (far(x), far(y));
    Vec3::new(x as f32, y as f32, z as f32)
}

fn shade(c: Color, k: f32) -> Color {
    [c[0] * k, c[1] * k, c[2] * k, c[3]]
}

fn mix(a: Color, b: Color, t: f32) -> Color {
    [
        a[0] + (b[0] - a[0]) * t,
        a[1] + (b[1] - a[1]) * t,
        a[2] + (b[2] - a[2]) * t,
        1.0,
    ]
}

impl SceneGeometry {
    /// Builds the frame: ground and grid over `bounds`, then zones, obstacles, paths, goals and
    /// robots, every robot in full detail.
    pub fn build(snap: &Snapshot, bounds: &Bounds) -> Self {
        let mut g = SceneGeometry::default();
        g.rebuild(snap, bounds, None);
        g
    }

    /// Builds the frame in place (keeping the buffers' memory): as [`Self::build`], with robots
    /// small in `view` in less detail.
    pub fn rebuild(&mut self, snap: &Snapshot, bounds: &Bounds, view: Option<&View>) {
        self.triangles.clear();
        self.lines.clear();
        let g = self;
        g.grid(bounds);
        for z in &snap.zones {
            // Low friction (ice) tints blue, high friction (carpet) tints brown.
            let tint = if z.mu < 0.5 {
                mix(rgb(150, 200, 240), rgb(205, 220, 235), (z.mu / 0.5) as f32)
            } else {
                mix(
                    rgb(225, 215, 195),
                    rgb(190, 150, 110),
                    ((z.mu - 0.5) / 1.0).min(1.0) as f32,
                )
            };
            // Clipped to the ground drawn: a zone may cover the whole plane.
            let (lo, hi) = bounds.ground_rect();
            let clip = |v: f64, k: usize| v.clamp(f64::from(lo[k]), f64::from(hi[k]));
            let a = [clip(z.min_m[0], 0), clip(z.min_m[1], 1)];
            let b = [clip(z.max_m[0], 0), clip(z.max_m[1], 1)];
            if a[0] >= b[0] || a[1] >= b[1] {
                continue;
            }
            g.flat_quad(
                [
                    v3(a[0], a[1], 0.0),
                    v3(b[0], a[1], 0.0),
                    v3(b[0], b[1], 0.0),
                    v3(a[0], b[1], 0.0),
                ],
                Z_ZONE,
                tint,
            );
        }
        for o in &snap.obstacles {
            let h = o.half_extents_m;
            g.cuboid(
                v3(o.center_m[0], o.center_m[1], h[2]),
                v3(h[0], h[1], h[2]),
                o.yaw_rad as f32,
                OBSTACLE,
            );
        }
        let dash_m = (bounds.extent_m() / 120.0).max(0.005);
        for (i, r) in snap.robots.iter().enumerate() {
            let color = ROBOT_COLORS[i % ROBOT_COLORS.len()];
            g.dashed(
                &r.reference_path,
                Z_PATH,
                REFERENCE,
                REFERENCE_WIDTH_PX,
                dash_m,
            );
            // In a window, trails keep one point every couple of pixels on screen.
            fn thinned<'a>(
                view: Option<&View>,
                pts: &'a [[f64; 2]],
            ) -> std::borrow::Cow<'a, [[f64; 2]]> {
                match view {
                    Some(v) => std::borrow::Cow::Owned(v.thin(pts, Z_PATH)),
                    None => std::borrow::Cow::Borrowed(pts),
                }
            }
            if !r.measured_trail.is_empty() {
                g.polyline(
                    &thinned(view, &r.measured_trail),
                    Z_PATH,
                    mix(color, [1.0; 4], 0.45),
                    MEASURED_WIDTH_PX,
                );
            }
            // Later robots' trails over earlier ones where they coincide, not interleaved.
            let z_trail = Z_PATH + (i % 8) as f32 * 1e-4;
            g.polyline(&thinned(view, &r.trail), z_trail, color, TRAIL_WIDTH_PX);
            if let Some(goal) = r.goal {
                g.arrow(goal, r.base_radius_m as f32, shade(color, 0.7));
            }
            let detail = view.map_or(Detail::FULL, |v| {
                let centre = v3(r.pose[0], r.pose[1], r.wheel_radius_m);
                Detail::for_wheel_px(v.radius_px(centre, r.wheel_radius_m as f32))
            });
            g.robot(r, color, i, detail);
        }
    }

    /// The ground is the clear colour (a full-screen quad is a large share of a software
    /// rasteriser's frame at 4× MSAA); only its grid and axes are drawn.
    fn grid(&mut self, b: &Bounds) {
        let (lo, hi) = b.ground_rect();
        // Decimetre lines only where there are few metres to show; metres up to 200 lines across,
        // then the next power of ten that keeps the count under that.
        let minor = b.extent_m() < 12.0;
        let span = (hi[0] - lo[0]).max(hi[1] - lo[1]);
        let step = if minor {
            0.1
        } else {
            10f32.powf((span / MAX_GRID_LINES).log10().ceil().max(0.0))
        };
        // Lines of constant x (the y axis among them), then of constant y (the x axis).
        for (k, axis) in [(0, AXIS_Y), (1, AXIS_X)] {
            let (i0, i1) = ((lo[k] / step).ceil() as i64, (hi[k] / step).floor() as i64);
            for i in i0..=i1 {
                let v = i as f32 * step;
                let (c, w) = if i == 0 {
                    (axis, AXIS_PX)
                } else if !minor || i % 10 == 0 {
                    (GRID_MAJOR, GRID_MAJOR_PX)
                } else {
                    (GRID_MINOR, GRID_MINOR_PX)
                };
                let (a, b) = if k == 0 {
                    (Vec3::new(v, lo[1], Z_GRID), Vec3::new(v, hi[1], Z_GRID))
                } else {
                    (Vec3::new(lo[0], v, Z_GRID), Vec3::new(hi[0], v, Z_GRID))
                };
                self.line(a, b, c, w);
            }
        }
    }

    /// A goal as a flat arrow on the ground: shaft and head of total length `len` along its heading.
    fn arrow(&mut self, pose: [f64; 3], len: f32, color: Color) {
        let (s, c) = (pose[2] as f32).sin_cos();
        let o = Vec3::new(pose[0] as f32, pose[1] as f32, Z_GOAL);
        let p = |x: f32, y: f32| o + Vec3::new(c * x - s * y, s * x + c * y, 0.0);
        let w = 0.06 * len;
        self.triangle(p(0.0, -w), p(0.6 * len, -w), p(0.6 * len, w), color);
        self.triangle(p(0.0, -w), p(0.6 * len, w), p(0.0, w), color);
        self.triangle(
            p(0.6 * len, -3.0 * w),
            p(len, 0.0),
            p(0.6 * len, 3.0 * w),
            color,
        );
        // A dot at the goal position itself.
        for k in 0..16 {
            let (a0, a1) = (TAU * k as f32 / 16.0, TAU * (k + 1) as f32 / 16.0);
            self.triangle(
                o,
                o + Vec3::new(a0.cos(), a0.sin(), 0.0) * 2.0 * w,
                o + Vec3::new(a1.cos(), a1.sin(), 0.0) * 2.0 * w,
                color,
            );
        }
    }

    /// A flat-shaded triangle; its normal follows the winding (counter-clockwise seen from outside)
    /// and lighting takes its absolute value, so winding mistakes never turn faces black.
    pub fn triangle(&mut self, a: Vec3, b: Vec3, c: Vec3, color: Color) {
        let n = (b - a).cross(c - a).normalize_or(Vec3::Z).to_array();
        for p in [a, b, c] {
            self.triangles.push(MeshVertex {
                position: p.to_array(),
                normal: n,
                color,
            });
        }
    }

    fn flat_quad(&mut self, q: [Vec3; 4], z: f32, color: Color) {
        let q = q.map(|p| p.with_z(z));
        self.triangle(q[0], q[1], q[2], color);
        self.triangle(q[0], q[2], q[3], color);
    }

    fn cuboid(&mut self, centre: Vec3, half: Vec3, yaw: f32, color: Color) {
        let rot = Quat::from_rotation_z(yaw);
        let p = |x: f32, y: f32, z: f32| centre + rot * (half * Vec3::new(x, y, z));
        let faces = [
            [
                p(-1., -1., 1.),
                p(1., -1., 1.),
                p(1., 1., 1.),
                p(-1., 1., 1.),
            ],
            [
                p(-1., -1., -1.),
                p(-1., 1., -1.),
                p(1., 1., -1.),
                p(1., -1., -1.),
            ],
            [
                p(1., -1., -1.),
                p(1., 1., -1.),
                p(1., 1., 1.),
                p(1., -1., 1.),
            ],
            [
                p(-1., -1., -1.),
                p(-1., -1., 1.),
                p(-1., 1., 1.),
                p(-1., 1., -1.),
            ],
            [
                p(-1., 1., -1.),
                p(-1., 1., 1.),
                p(1., 1., 1.),
                p(1., 1., -1.),
            ],
            [
                p(-1., -1., -1.),
                p(1., -1., -1.),
                p(1., -1., 1.),
                p(-1., -1., 1.),
            ],
        ];
        for f in faces {
            self.triangle(f[0], f[1], f[2], color);
            self.triangle(f[0], f[2], f[3], color);
        }
    }

    /// A closed cylinder along the local y axis of `rot`; `color(k)` colours side facet k.
    fn cylinder(
        &mut self,
        centre: Vec3,
        rot: Quat,
        radius: f32,
        half_len: f32,
        segments: usize,
        color: impl Fn(usize) -> Color,
    ) {
        let ring = |k: usize, y: f32| {
            let a = TAU * k as f32 / segments as f32;
            centre + rot * Vec3::new(radius * a.cos(), y, radius * a.sin())
        };
        let (top, bottom) = (
            centre + rot * Vec3::Y * half_len,
            centre - rot * Vec3::Y * half_len,
        );
        for k in 0..segments {
            let c = color(k);
            let (a0, a1, b0, b1) = (
                ring(k, half_len),
                ring(k + 1, half_len),
                ring(k, -half_len),
                ring(k + 1, -half_len),
            );
            self.triangle(b0, b1, a1, c);
            self.triangle(b0, a1, a0, c);
            self.triangle(top, a1, a0, color(0));
            self.triangle(bottom, b0, b1, color(0));
        }
    }

    /// One wide segment (two triangles expanded in the vertex shader).
    pub fn line(&mut self, a: Vec3, b: Vec3, color: Color, width_px: f32) {
        if a == b {
            return;
        }
        for (side, end) in [
            (-1.0, 0.0),
            (1.0, 0.0),
            (1.0, 1.0),
            (-1.0, 0.0),
            (1.0, 1.0),
            (-1.0, 1.0),
        ] {
            self.lines.push(LineVertex {
                a: a.to_array(),
                b: b.to_array(),
                color,
                width_px,
                side,
                end,
            });
        }
    }

    /// A solid polyline on the ground at height `z`.
    pub fn polyline(&mut self, pts: &[[f64; 2]], z: f32, color: Color, width_px: f32) {
        let thinned = thin(pts);
        for w in thinned.windows(2) {
            self.line(
                v3(w[0][0], w[0][1], z.into()),
                v3(w[1][0], w[1][1], z.into()),
                color,
                width_px,
            );
        }
    }

    /// A dashed polyline: dashes and gaps of `dash_m` along the arc length.
    pub fn dashed(&mut self, pts: &[[f64; 2]], z: f32, color: Color, width_px: f32, dash_m: f32) {
        let pts = thin(pts);
        // Longer dashes on a path too long for MAX_DASHES of them.
        let length: f32 = pts
            .windows(2)
            .map(|w| v3(w[0][0], w[0][1], 0.0).distance(v3(w[1][0], w[1][1], 0.0)))
            .sum();
        let dash_m = dash_m.max(length / MAX_DASHES);
        if !(dash_m.is_finite() && dash_m > 0.0) {
            return;
        }
        let (mut on, mut left) = (true, dash_m);
        for w in pts.windows(2) {
            let (a, b) = (
                v3(w[0][0], w[0][1], z.into()),
                v3(w[1][0], w[1][1], z.into()),
            );
            let len = a.distance(b);
            let mut s = 0.0;
            while s < len {
                let step = left.min(len - s);
                if on {
                    self.line(
                        a.lerp(b, s / len),
                        a.lerp(b, (s + step) / len),
                        color,
                        width_px,
                    );
                }
                s += step;
                left -= step;
                if left <= 1e-6 * dash_m {
                    on = !on;
                    left = dash_m;
                }
            }
        }
    }
}

/// `pts`, or every k-th of them (and the last) when there are more than MAX_POLYLINE_POINTS.
fn thin(pts: &[[f64; 2]]) -> std::borrow::Cow<'_, [[f64; 2]]> {
    if pts.len() <= MAX_POLYLINE_POINTS {
        return std::borrow::Cow::Borrowed(pts);
    }
    let k = pts.len().div_ceil(MAX_POLYLINE_POINTS);
    let mut out: Vec<[f64; 2]> = pts.iter().step_by(k).copied().collect();
    if let Some(last) = pts.last()
        && out.last() != Some(last)
    {
        out.push(*last);
    }
    std::borrow::Cow::Owned(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_grid_stays_bounded_whatever_the_extent() {
        for half in [1.0f32, 30.0, 1e3, 1e6, 1e7] {
            let mut g = SceneGeometry::default();
            g.grid(&Bounds {
                min: [-half, -half],
                max: [half, half],
            });
            let lines = g.lines.len() / 6;
            assert!(lines <= 2 * 210, "{lines} grid lines for ±{half} m");
            assert!(lines >= 8, "{lines} grid lines for ±{half} m");
        }
    }

    #[test]
    fn a_long_trail_is_thinned_and_a_far_path_gets_few_dashes() {
        let pts: Vec<[f64; 2]> = (0..1_000_000).map(|i| [i as f64 * 1e-3, 0.0]).collect();
        let mut g = SceneGeometry::default();
        g.polyline(&pts, 0.0, REFERENCE, 1.0);
        assert!(g.lines.len() / 6 <= MAX_POLYLINE_POINTS);
        let mut g = SceneGeometry::default();
        g.dashed(&[[0.0, 0.0], [1e30, 0.0]], 0.0, REFERENCE, 1.0, 0.01);
        assert!(g.lines.len() / 6 <= MAX_DASHES as usize + 1);
    }

    #[test]
    fn dashes_cover_half_of_a_straight_path() {
        let mut g = SceneGeometry::default();
        g.dashed(&[[0.0, 0.0], [1.0, 0.0]], 0.0, REFERENCE, 1.0, 0.05);
        let drawn: f32 = g
            .lines
            .chunks(6)
            .map(|q| Vec3::from(q[0].a).distance(Vec3::from(q[0].b)))
            .sum();
        assert!((drawn - 0.5).abs() < 1e-4, "dashes cover {drawn} m of 1 m");
        assert_eq!(g.lines.len() / 6, 10);
    }

    #[test]
    fn triangle_normals_are_unit_length() {
        let mut g = SceneGeometry::default();
        g.cuboid(Vec3::ZERO, Vec3::ONE, 0.3, OBSTACLE);
        assert_eq!(g.triangles.len(), 36);
        for v in &g.triangles {
            assert!((Vec3::from(v.normal).length() - 1.0).abs() < 1e-5);
        }
    }
}
