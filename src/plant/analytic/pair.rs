//! Two robots' RK4 steps side by side, one in each lane of an SSE2 register: the stages are
//! serial, so one robot leaves most of the core waiting on its dependency chain, and a second
//! robot in the other lane fills it for a few more instructions. Each lane performs exactly the
//! operations of [`super::step::rk4_body`] for its robot, in the same order, so a robot's telemetry is
//! the same bit for bit whether it stepped alone or beside another (a unit test holds them to it).
//! Owns nothing: reads two bodies, returns their next states.

use super::{Body, RobotState, SIN_60, StepModel};
use crate::fastmath::{rotate_sin_cos, sin_cos, tanh2_scaled_abs};
use crate::plant::Friction;
use crate::robot::Vec3;
use wide::f64x2;

/// A vector of two robots: `x`, `y`, `z` each hold robot 0 in lane 0 and robot 1 in lane 1.
#[derive(Clone, Copy)]
struct V2 {
    x: f64x2,
    y: f64x2,
    z: f64x2,
}

impl V2 {
    fn of(a: &Vec3, b: &Vec3) -> Self {
        V2 {
            x: f64x2::new([a[0], b[0]]),
            y: f64x2::new([a[1], b[1]]),
            z: f64x2::new([a[2], b[2]]),
        }
    }

    fn lanes(self) -> [Vec3; 2] {
        let (x, y, z) = (self.x.to_array(), self.y.to_array(), self.z.to_array());
        [0, 1].map(|i| Vec3::new(x[i], y[i], z[i]))
    }

    fn map2(self, o: V2, f: impl Fn(f64x2, f64x2) -> f64x2) -> V2 {
        V2 {
            x: f(self.x, o.x),
            y: f(self.y, o.y),
            z: f(self.z, o.z),
        }
    }

    fn add(self, o: V2) -> V2 {
        self.map2(o, |a, b| a + b)
    }

    fn scale(self, k: f64) -> V2 {
        let k = f64x2::splat(k);
        V2 {
            x: self.x * k,
            y: self.y * k,
            z: self.z * k,
        }
    }
}

/// The two friction laws, lane by lane, when both robots have the same kind; `None` otherwise.
#[derive(Clone, Copy)]
enum Friction2 {
    None,
    Constant(f64x2),
    Coulomb { wheel: f64x2, transverse: f64x2 },
}

impl Friction2 {
    fn of(a: Friction, b: Friction) -> Option<Self> {
        Some(match (a, b) {
            (Friction::None, Friction::None) => Friction2::None,
            (Friction::Constant { force_n: f }, Friction::Constant { force_n: g }) => {
                Friction2::Constant(f64x2::new([f, g]))
            }
            (
                Friction::Coulomb {
                    wheel_n: w0,
                    transverse_n: t0,
                    ..
                },
                Friction::Coulomb {
                    wheel_n: w1,
                    transverse_n: t1,
                    ..
                },
            ) => Friction2::Coulomb {
                wheel: f64x2::new([w0, w1]),
                transverse: f64x2::new([t0, t1]),
            },
            _ => return None,
        })
    }
}

/// [`StepModel`] of two robots.
struct Model2 {
    l: f64x2,
    alpha_u: [f64x2; 3],
    b_xy: f64x2,
    b_theta: f64x2,
    inv_m: f64x2,
    inv_j: f64x2,
    friction: Friction2,
    tanh_c: f64x2,
}

impl Model2 {
    fn of(a: &StepModel, b: &StepModel) -> Option<Self> {
        let two = |f: fn(&StepModel) -> f64| f64x2::new([f(a), f(b)]);
        Some(Model2 {
            l: two(|m| m.l),
            alpha_u: [0, 1, 2].map(|i| f64x2::new([a.alpha_u[i], b.alpha_u[i]])),
            b_xy: two(|m| m.b_xy),
            b_theta: two(|m| m.b_theta),
            inv_m: two(|m| m.inv_m),
            inv_j: two(|m| m.inv_j),
            friction: Friction2::of(a.friction, b.friction)?,
            tanh_c: two(|m| m.tanh_c),
        })
    }

    /// [`StepModel::forces`], lane by lane.
    #[inline(always)]
    fn forces(&self, (s, c): (f64x2, f64x2), z2: &V2) -> (f64x2, f64x2, f64x2) {
        let k = f64x2::splat;
        let bx = c * z2.x + s * z2.y;
        let by = c * z2.y - s * z2.x;
        let lw = self.l * z2.z;
        let (hx, sx, hy, sy) = (k(0.5) * bx, k(SIN_60) * bx, k(0.5) * by, k(SIN_60) * by);
        let (fw, ft) = match self.friction {
            Friction2::None => ([k(0.0); 3], [k(0.0); 3]),
            Friction2::Constant(f) => ([f; 3], [f; 3]),
            Friction2::Coulomb { wheel, transverse } => {
                let force = |v: f64x2, f: f64x2| f.copysign(v) * tanh2_scaled_abs(v, self.tanh_c);
                (
                    [
                        force(by + lw, wheel),
                        force(-(sx + hy) + lw, wheel),
                        force((sx - hy) + lw, wheel),
                    ],
                    [
                        force(bx, transverse),
                        force(sy - hx, transverse),
                        force(-(hx + sy), transverse),
                    ],
                )
            }
        };
        let w = [0, 1, 2].map(|i| self.alpha_u[i] - fw[i]);
        let fbx = k(SIN_60) * (w[2] - w[1]) - (ft[0] - k(0.5) * (ft[1] + ft[2]));
        let fby = (w[0] - k(0.5) * (w[1] + w[2])) - k(SIN_60) * (ft[1] - ft[2]);
        (fbx, fby, (w[0] + w[1]) + w[2])
    }

    /// [`StepModel::accel_of`], lane by lane.
    #[inline(always)]
    fn accel_of(
        &self,
        (s, c): (f64x2, f64x2),
        z2: &V2,
        (fbx, fby, wsum): (f64x2, f64x2, f64x2),
    ) -> V2 {
        V2 {
            x: ((c * fbx - s * fby) - self.b_xy * z2.x) * self.inv_m,
            y: ((s * fbx + c * fby) - self.b_xy * z2.y) * self.inv_m,
            z: (self.l * wsum - self.b_theta * z2.z) * self.inv_j,
        }
    }
}

/// [`super::step::Stage`] of two robots.
struct Stage2 {
    sin_cos: (f64x2, f64x2),
    gc: f64x2,
    gs: f64x2,
    g_b: f64x2,
    g_l: f64x2,
    g_bt: f64x2,
}

impl Stage2 {
    fn new(m: &Model2, (s, c): (f64x2, f64x2), h: f64) -> Self {
        let h = f64x2::splat(h);
        let g = m.inv_m * h;
        let gj = m.inv_j * h;
        Stage2 {
            sin_cos: (s, c),
            gc: c * g,
            gs: s * g,
            g_b: m.b_xy * g,
            g_l: m.l * gj,
            g_bt: m.b_theta * gj,
        }
    }

    #[inline(always)]
    fn next_twist(&self, z2: &V2, zs: &V2, (fbx, fby, wsum): (f64x2, f64x2, f64x2)) -> V2 {
        V2 {
            x: (z2.x - self.g_b * zs.x) + (self.gc * fbx - self.gs * fby),
            y: (z2.y - self.g_b * zs.y) + (self.gs * fbx + self.gc * fby),
            z: (z2.z - self.g_bt * zs.z) + self.g_l * wsum,
        }
    }
}

/// [`rotate_sin_cos`] of both lanes: its small-angle branch in the register when both take it,
/// lane by lane otherwise.
#[inline(always)]
fn rotate2((s, c): (f64x2, f64x2), delta: f64x2) -> (f64x2, f64x2) {
    let d = delta.to_array();
    if d[0].abs() < 0.005 && d[1].abs() < 0.005 {
        let k = f64x2::splat;
        let d2 = delta * delta;
        let d4 = d2 * d2;
        let sd = delta * ((k(1.0) - d2 * k(1.0 / 6.0)) + d4 * k(1.0 / 120.0));
        let cd = (k(1.0) - d2 * k(1.0 / 2.0)) + d4 * (k(1.0 / 24.0) - d2 * k(1.0 / 720.0));
        (s * cd + c * sd, c * cd - s * sd)
    } else {
        let (s, c) = (s.to_array(), c.to_array());
        let [(s0, c0), (s1, c1)] = [0, 1].map(|i| rotate_sin_cos(s[i], c[i], d[i]));
        (f64x2::new([s0, s1]), f64x2::new([c0, c1]))
    }
}

/// Both robots' next states and (sin θ, cos θ) at the step's start, as [`super::step::rk4`] gives each;
/// `None` when their friction laws differ in kind (then each steps alone).
#[inline(never)]
pub(super) fn rk4_pair(a: &Body, b: &Body, dt: f64) -> Option<[(RobotState, (f64, f64)); 2]> {
    let m = Model2::of(&a.model, &b.model)?;
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU has AVX2 (checked above), all `rk4_pair_avx2` asks of it.
        return Some(unsafe { rk4_pair_avx2(&m, a, b, dt) });
    }
    Some(rk4_pair_body(&m, a, b, dt))
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn rk4_pair_avx2(m: &Model2, a: &Body, b: &Body, dt: f64) -> [(RobotState, (f64, f64)); 2] {
    rk4_pair_body(m, a, b, dt)
}

/// [`super::step::rk4_body`], lane by lane.
#[inline(always)]
fn rk4_pair_body(m: &Model2, a: &Body, b: &Body, dt: f64) -> [(RobotState, (f64, f64)); 2] {
    let z1 = V2::of(&a.state.pose, &b.state.pose);
    let z2 = V2::of(&a.state.twist, &b.state.twist);
    let half = 0.5 * dt;
    let [(s0, c0), (s1, c1)] = [a, b].map(|body| sin_cos(body.state.pose[2]));
    let sc = (f64x2::new([s0, s1]), f64x2::new([c0, c1]));
    let st1 = Stage2::new(m, sc, half);
    let f1 = m.forces(sc, &z2);
    let k1v = m.accel_of(sc, &z2, f1);
    let z2b = st1.next_twist(&z2, &z2, f1);
    let st2 = Stage2::new(m, rotate2(sc, z2.z * f64x2::splat(half)), half);
    let f2 = m.forces(st2.sin_cos, &z2b);
    let k2v = m.accel_of(st2.sin_cos, &z2b, f2);
    let z2c = st2.next_twist(&z2, &z2b, f2);
    let st3 = Stage2::new(m, rotate2(sc, z2b.z * f64x2::splat(half)), dt);
    let f3 = m.forces(st3.sin_cos, &z2c);
    let k3v = m.accel_of(st3.sin_cos, &z2c, f3);
    let z2d = st3.next_twist(&z2, &z2c, f3);
    let sc4 = rotate2(sc, z2c.z * f64x2::splat(dt));
    let k4v = m.accel_of(sc4, &z2d, m.forces(sc4, &z2d));
    // z1 + (k1x + (k2x + k3x)·2 + k4x)·dt/6 and the same for the twist, as nalgebra sums them.
    let pose = z1.add(z2.add(z2b.add(z2c).scale(2.0)).add(z2d).scale(dt / 6.0));
    let twist = z2.add(k1v.add(k2v.add(k3v).scale(2.0)).add(k4v).scale(dt / 6.0));
    let (poses, twists) = (pose.lanes(), twist.lanes());
    [0, 1].map(|i| {
        (
            RobotState {
                pose: poses[i],
                twist: twists[i],
            },
            [(s0, c0), (s1, c1)][i],
        )
    })
}

#[cfg(test)]
mod tests {
    use super::super::{AnalyticPlant, step::rk4};
    use super::*;
    use crate::plant::Plant;
    use crate::robot::RobotParams;

    fn body(params: RobotParams, friction: Friction, state: RobotState, u: [f64; 3]) -> Body {
        let mut plant = AnalyticPlant::new([(params, friction, state)]);
        plant.set_voltages(0, u);
        plant.bodies.remove(0)
    }

    fn bits(s: &RobotState) -> Vec<u64> {
        s.pose
            .iter()
            .chain(s.twist.iter())
            .map(|v| v.to_bits())
            .collect()
    }

    /// Whatever the pair — friction of either kind, headings turning slowly or fast enough to leave
    /// the small-angle branch in one lane or both — each lane gives the bits of a step alone.
    #[test]
    fn two_robots_stepped_side_by_side_get_the_bits_of_each_stepped_alone() {
        let heavy = RobotParams {
            mass_kg: 41.5,
            inertia_kg_m2: 13.0,
            ..RobotParams::PAPER
        };
        let frictions = [
            (
                Friction::Coulomb {
                    wheel_n: 5.0,
                    transverse_n: 4.0,
                    smoothing_mps: 0.005,
                },
                Friction::Coulomb {
                    wheel_n: 2.0,
                    transverse_n: 7.0,
                    smoothing_mps: 0.02,
                },
            ),
            (
                Friction::Constant { force_n: 3.0 },
                Friction::Constant { force_n: 1.5 },
            ),
            (Friction::None, Friction::None),
        ];
        let mut pairs = 0;
        for (fa, fb) in frictions {
            for k in 0..300 {
                let kf = k as f64;
                // Yaw rates up to ±30 rad/s: δ = ω·dt/2 crosses 0.005 in either lane.
                let state = |phase: f64, spin: f64| RobotState {
                    pose: Vec3::new(0.3 * phase, -2.0 + kf * 0.01, -9.0 + 0.11 * kf + phase),
                    twist: Vec3::new(
                        0.2 * (kf + phase).sin(),
                        -0.15 * (0.7 * kf).cos(),
                        spin * (0.13 * kf + phase).sin(),
                    ),
                };
                let a = body(RobotParams::PAPER, fa, state(0.0, 30.0), [3.0, -7.0, 11.0]);
                let b = body(heavy, fb, state(1.3, 4.0), [-24.0, 0.5, kf / 20.0]);
                let dt = if k % 3 == 0 { 1e-3 } else { 4e-3 };
                let [(na, ta), (nb, tb)] = rk4_pair(&a, &b, dt).expect("same kind of friction");
                let ((sa, sta), (sb, stb)) = (rk4(&a, dt), rk4(&b, dt));
                assert_eq!(bits(&na), bits(&sa), "robot 0, {fa:?}, k = {k}");
                assert_eq!(bits(&nb), bits(&sb), "robot 1, {fb:?}, k = {k}");
                assert_eq!((ta, tb), (sta, stb));
                pairs += 1;
            }
        }
        assert_eq!(pairs, 900);
        let a = body(
            RobotParams::PAPER,
            Friction::None,
            RobotState::default(),
            [1.0; 3],
        );
        let b = body(
            RobotParams::PAPER,
            Friction::Constant { force_n: 1.0 },
            RobotState::default(),
            [1.0; 3],
        );
        assert!(rk4_pair(&a, &b, 1e-3).is_none());
    }

    /// A pair whose first robot diverges leaves the second where it was, as one-by-one stepping
    /// would; a pair whose second diverges has stepped the first.
    #[test]
    fn a_diverging_robot_of_a_pair_stops_the_step_where_stepping_one_by_one_would() {
        let fr = Friction::Coulomb {
            wheel_n: 5.0,
            transverse_n: 5.0,
            smoothing_mps: 0.005,
        };
        for bad in [0, 1] {
            let start = RobotState {
                pose: Vec3::new(0.1, 0.2, 0.3),
                twist: Vec3::new(0.05, 0.0, 0.1),
            };
            let mut plant = AnalyticPlant::new([(RobotParams::PAPER, fr, start); 3]);
            for i in 0..3 {
                plant.set_voltages(i, [2.0, -1.0, 0.5]);
            }
            plant.set_voltages(bad, [f64::NAN, 0.0, 0.0]);
            match plant.step(1e-3) {
                Err(crate::plant::PlantError::Diverged { robot, .. }) => assert_eq!(robot, bad),
                other => panic!("{other:?}"),
            }
            for i in 0..3 {
                let moved = plant.state(i).pose != start.pose;
                assert_eq!(moved, i < bad, "robot {i} when robot {bad} diverges");
            }
        }
    }
}
