//! Robots as triangles: the chassis with its heading mark, payload boxes, and each wheel's hub
//! and barrel rollers, in as much detail as their size on screen calls for.

use super::*;

const PAYLOAD: Color = rgb(196, 142, 72);
const HUB: Color = rgb(70, 70, 78);
/// Roller stripes per row (dark, light): the rows differ so that their stagger shows.
const ROLLER_STRIPES: [[Color; 2]; 2] = [
    [rgb(35, 35, 38), rgb(150, 150, 158)],
    [rgb(60, 45, 30), rgb(214, 170, 110)],
];
const HEADING_MARK: Color = rgb(250, 250, 250);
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

/// How finely a robot's round parts are cut into triangles.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Detail {
    /// A barrel roller: steps along its axis and around it.
    barrel: (usize, usize),
    hub_segments: usize,
    chassis_segments: usize,
}

impl Detail {
    /// Every offscreen frame, and robots large in the window.
    pub(super) const FULL: Detail = Detail {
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
    pub(super) fn for_wheel_px(radius_px: f32) -> Detail {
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

impl SceneGeometry {
    /// Robot number `index`: robots that overlap (two on one path) are lifted apart by half a
    /// millimetre each, so that one is drawn on top of the other instead of a speckle of both.
    pub(super) fn robot(&mut self, r: &RobotSnapshot, color: Color, index: usize, detail: Detail) {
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
}
