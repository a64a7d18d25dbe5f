//! Scene geometry: turns a `Snapshot` into lit triangles and wide-line segments in world
//! coordinates (metres, z up). Pure CPU code with no GPU type, so what it builds can be tested
//! without an adapter; `gpu` only uploads it.

use super::camera::Bounds;
use crate::plant::RollerLayout;
use crate::robot::WHEEL_ANGLES_RAD;
use crate::snapshot::{RobotSnapshot, Snapshot};
use bytemuck::{Pod, Zeroable};
use glam::{Mat4, Quat, Vec3, Vec4};
use std::f32::consts::TAU;

/// A vertex of a flat-shaded triangle.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
pub struct MeshVertex {
    pub position: [f32; 3],
    pub normal: [f32; 3],
    pub color: [f32; 4],
}

/// A corner of a wide line segment a→b: the vertex shader pushes it `side`·width/2 pixels off the
/// segment's screen direction, at end a (`end` = 0) or b (`end` = 1), and half a width past that end.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
pub struct LineVertex {
    pub a: [f32; 3],
    pub b: [f32; 3],
    pub color: [f32; 4],
    pub width_px: f32,
    pub side: f32,
    pub end: f32,
}

/// Everything one frame draws.
#[derive(Debug, Default, Clone, PartialEq)]
pub struct SceneGeometry {
    pub triangles: Vec<MeshVertex>,
    pub lines: Vec<LineVertex>,
}

/// sRGB colour with alpha, components 0..=1 (the render target is sRGB, so these are what the
/// PNG shows).
pub type Color = [f32; 4];

const fn rgb(r: u8, g: u8, b: u8) -> Color {
    [r as f32 / 255.0, g as f32 / 255.0, b as f32 / 255.0, 1.0]
}

/// One colour per robot, in scene order (Tableau 10).
pub const ROBOT_COLORS: [Color; 10] = [
    rgb(31, 119, 180),
    rgb(214, 39, 40),
    rgb(44, 160, 44),
    rgb(255, 127, 14),
    rgb(148, 103, 189),
    rgb(140, 86, 75),
    rgb(227, 119, 194),
    rgb(127, 127, 127),
    rgb(188, 189, 34),
    rgb(23, 190, 207),
];

/// The clear colour, which is also the ground's.
pub const BACKGROUND: Color = rgb(232, 232, 226);
const GRID_MINOR: Color = rgb(208, 208, 200);
const GRID_MAJOR: Color = rgb(160, 160, 152);
const AXIS_X: Color = rgb(200, 40, 40);
const AXIS_Y: Color = rgb(40, 150, 40);
const REFERENCE: Color = rgb(60, 60, 60);
const OBSTACLE: Color = rgb(120, 130, 150);
const PAYLOAD: Color = rgb(196, 142, 72);
const HUB: Color = rgb(70, 70, 78);
/// Roller stripes per row (dark, light): the rows differ so that their stagger shows.
const ROLLER_STRIPES: [[Color; 2]; 2] = [
    [rgb(35, 35, 38), rgb(150, 150, 158)],
    [rgb(60, 45, 30), rgb(214, 170, 110)],
];
const HEADING_MARK: Color = rgb(250, 250, 250);

/// Heights of the flat layers above the ground, so depth testing orders them (m).
const Z_ZONE: f32 = 0.0005;
const Z_GRID: f32 = 0.001;
const Z_PATH: f32 = 0.002;
const Z_GOAL: f32 = 0.003;

/// Chassis half height, as the Rapier plant builds it (m).
const CHASSIS_HALF_HEIGHT_M: f32 = 0.03;
/// Hub half width along its axis (m), and the axial gap drawn between the two roller rows.
const HUB_HALF_WIDTH_M: f32 = 0.012;
/// Half the axial distance drawn between the two roller rows (m). The Rapier rollers of both rows
/// share one plane (their envelopes overlap); drawn apart, the stagger reads as on a real wheel.
const ROW_GAP_HALF_M: f32 = 0.02;
/// The rollers a wheel without simulated rollers is drawn with (they turn with the hub).
const DRAWN_ROLLERS: RollerLayout = RollerLayout {
    rows: 2,
    per_row: 6,
    centre_radius_m: 0.0,
    half_length_m: 0.0,
    envelope_radius_m: 0.0,
};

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

/// How finely a robot's round parts are cut into triangles.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Detail {
    /// A barrel roller: steps along its axis and around it.
    barrel: (usize, usize),
    hub_segments: usize,
    chassis_segments: usize,
}

impl Detail {
    /// Every offscreen frame, and robots large in the window.
    const FULL: Detail = Detail {
        barrel: (6, 10),
        hub_segments: 24,
        chassis_segments: 48,
    };
    const MEDIUM: Detail = Detail {
        barrel: (4, 8),
        hub_segments: 16,
        chassis_segments: 40,
    };
    /// A wheel a dozen pixels across: its rollers are a few pixels each.
    const LOW: Detail = Detail {
        barrel: (2, 6),
        hub_segments: 12,
        chassis_segments: 32,
    };

    /// From the wheel's radius on screen (px).
    fn for_wheel_px(radius_px: f32) -> Detail {
        if radius_px >= WHEEL_PX_FULL {
            Detail::FULL
        } else if radius_px >= WHEEL_PX_MEDIUM {
            Detail::MEDIUM
        } else {
            Detail::LOW
        }
    }
}

/// Wheel radii on screen (px) from which robots get full and medium detail.
const WHEEL_PX_FULL: f32 = 40.0;
const WHEEL_PX_MEDIUM: f32 = 18.0;

/// The camera a frame is drawn through, when the geometry may depend on it: robots small on
/// screen are cut into fewer triangles (the window's frame rate on a software adapter is bound by
/// the triangles it builds, uploads and rasterises).
#[derive(Debug, Clone, Copy)]
pub struct View {
    pub view_proj: Mat4,
    pub size_px: [u32; 2],
}

/// The shortest segment (px on screen) of a trail in a window.
const TRAIL_STEP_PX: f32 = 2.0;

impl View {
    /// The points of `pts` (on the ground at height `z`) at least TRAIL_STEP_PX apart on screen
    /// from the one kept before, and the last; points behind the camera are all kept.
    fn thin(&self, pts: &[[f64; 2]], z: f32) -> Vec<[f64; 2]> {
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
    fn radius_px(&self, centre: Vec3, radius_m: f32) -> f32 {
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

    /// The ground is the clear colour (a full-screen quad costs llvmpipe 8 ms of a 44 ms frame at
    /// 4× MSAA); only its grid and axes are drawn.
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

    /// Robot number `index`: robots that overlap (two on one path) are lifted apart by half a
    /// millimetre each, so that one is drawn on top of the other instead of a speckle of both.
    fn robot(&mut self, r: &RobotSnapshot, color: Color, index: usize, detail: Detail) {
        let wheel_r = r.wheel_radius_m as f32;
        let base_l = r.base_radius_m as f32;
        let lift = (index % 8) as f32 * 5e-4;
        let zc = r.chassis_height_m.unwrap_or(r.wheel_radius_m) as f32 + lift;
        let yaw = r.pose[2] as f32;
        let centre = Vec3::new(r.pose[0] as f32, r.pose[1] as f32, zc);
        let body = Quat::from_rotation_z(yaw);
        let chassis_r = (base_l - wheel_r).max(0.3 * base_l);
        self.cylinder(
            centre,
            body * Quat::from_rotation_x(std::f32::consts::FRAC_PI_2),
            chassis_r,
            CHASSIS_HALF_HEIGHT_M,
            detail.chassis_segments,
            |_| color,
        );
        // Heading mark: a white arrowhead on the lid pointing along the body's x axis.
        let lid = zc + CHASSIS_HALF_HEIGHT_M + 0.001;
        let p = |x: f32, y: f32| centre.with_z(lid) + body * Vec3::new(x, y, 0.0);
        self.triangle(
            p(0.9 * chassis_r, 0.0),
            p(0.15 * chassis_r, 0.35 * chassis_r),
            p(0.15 * chassis_r, -0.35 * chassis_r),
            HEADING_MARK,
        );
        for p in &r.payloads {
            self.cuboid(
                v3(p.center_m[0], p.center_m[1], p.center_m[2]),
                v3(p.size_m[0] / 2.0, p.size_m[1] / 2.0, p.size_m[2] / 2.0),
                p.yaw_rad as f32,
                PAYLOAD,
            );
        }
        for (i, &phi) in WHEEL_ANGLES_RAD.iter().enumerate() {
            let phi = phi as f32;
            let hub_centre = centre + body * Vec3::new(base_l * phi.cos(), base_l * phi.sin(), 0.0);
            // Hub frame: x is the hub axis pointing inward; a positive hub angle rolls along +D_i.
            let hub = body
                * Quat::from_rotation_z(phi + std::f32::consts::PI)
                * Quat::from_rotation_x(r.wheel_angles_rad[i] as f32);
            let rollers = r.roller_angles_rad.get(i).map(Vec::as_slice).unwrap_or(&[]);
            self.wheel(hub_centre, hub, wheel_r, r.roller_layout, rollers, detail);
        }
    }

    /// A hub disc and its rollers, each a barrel turned about its own axis by its angle and
    /// striped so that the turning shows.
    fn wheel(
        &mut self,
        centre: Vec3,
        hub: Quat,
        wheel_r: f32,
        layout: Option<RollerLayout>,
        roller_angles: &[f64],
        detail: Detail,
    ) {
        // The hub disc's axis is its x; `cylinder` builds along local y. A light facet in
        // every four, so that the hub's turning shows.
        let disc = hub * Quat::from_rotation_z(std::f32::consts::FRAC_PI_2);
        let light = (detail.hub_segments / 4).max(1);
        self.cylinder(
            centre,
            disc,
            0.42 * wheel_r,
            HUB_HALF_WIDTH_M,
            detail.hub_segments,
            |k| {
                if k % light == 0 {
                    rgb(200, 200, 205)
                } else {
                    HUB
                }
            },
        );
        let layout = layout.unwrap_or(RollerLayout {
            centre_radius_m: 0.5 * f64::from(wheel_r),
            half_length_m: f64::from(wheel_r) * (std::f64::consts::PI / 6.5).sin(),
            envelope_radius_m: f64::from(wheel_r),
            ..DRAWN_ROLLERS
        });
        let rc = layout.centre_radius_m as f32;
        let s_max = layout.half_length_m as f32;
        let env = layout.envelope_radius_m as f32;
        for row in 0..layout.rows {
            // Drawn side by side along the hub axis, as on the paper's two-row wheels.
            let axial = if row == 0 { 1.0 } else { -1.0 } * ROW_GAP_HALF_M;
            for j in 0..layout.per_row {
                let k = row * layout.per_row + j;
                let beta = TAU * (j as f32 + 0.5 * row as f32) / layout.per_row as f32;
                let n = Vec3::new(0.0, beta.cos(), beta.sin());
                let t = Vec3::X.cross(n);
                let spin = roller_angles.get(k).copied().unwrap_or(0.0) as f32;
                let roller_centre = centre + hub * (Vec3::X * axial + n * rc);
                self.barrel(
                    roller_centre,
                    hub,
                    t,
                    n,
                    spin,
                    rc,
                    s_max,
                    env,
                    ROLLER_STRIPES[row % 2],
                    detail.barrel,
                );
            }
        }
    }

    /// A barrel roller: the surface ρ(s) = √(env² − s²) − rc around axis `t` (hub frame), |s| ≤ s_max.
    #[allow(clippy::too_many_arguments)]
    fn barrel(
        &mut self,
        centre: Vec3,
        hub: Quat,
        t: Vec3,
        n: Vec3,
        spin: f32,
        rc: f32,
        s_max: f32,
        env: f32,
        stripes: [Color; 2],
        (along, around): (usize, usize),
    ) {
        let radius = |s: f32| ((env * env - s * s).max(0.0).sqrt() - rc).max(0.002);
        let b = t.cross(n);
        let point = |i: usize, k: usize| {
            let s = -s_max + 2.0 * s_max * i as f32 / along as f32;
            let a = spin + TAU * k as f32 / around as f32;
            centre + hub * (t * s + (n * a.cos() + b * a.sin()) * radius(s))
        };
        for k in 0..around {
            let c = stripes[k % 2];
            for i in 0..along {
                let (p00, p10, p11, p01) = (
                    point(i, k),
                    point(i + 1, k),
                    point(i + 1, k + 1),
                    point(i, k + 1),
                );
                self.triangle(p00, p10, p11, c);
                self.triangle(p00, p11, p01, c);
            }
        }
        // End caps.
        let (c0, c1) = (centre + hub * (t * -s_max), centre + hub * (t * s_max));
        for k in 0..around {
            self.triangle(c0, point(0, k + 1), point(0, k), stripes[0]);
            self.triangle(c1, point(along, k), point(along, k + 1), stripes[0]);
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

    /// The paper's ellipse scene, its snapshot at t = 0 and the top camera over `half_m` metres
    /// either side of the robot, in a 1000×1000 frame.
    fn ellipse_seen_from_above(half_m: f32) -> (Snapshot, Bounds, View) {
        let path = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/assets/scenes/paper-ellipse.ron"
        );
        let scene = crate::scene::Scene::load(std::path::Path::new(path)).unwrap();
        let sim = crate::sim::Sim::new(&scene, crate::sim::PlantChoice::Scene, None).unwrap();
        let snap = sim.snapshot();
        let p = snap.robots[0].pose;
        let (x, y) = (p[0] as f32, p[1] as f32);
        let bounds = Bounds {
            min: [x - half_m, y - half_m],
            max: [x + half_m, y + half_m],
        };
        let camera = super::super::camera::Camera::frame(
            super::super::camera::CameraView::Top,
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
