//! Several robots' RK4 steps side by side, one in each lane of a register — two in SSE2, four
//! in AVX2 ([`crate::simd`]): the stages are serial, so one robot leaves most of the core waiting
//! on its dependency chain, and robots in the other lanes fill it for few more instructions. Each
//! lane performs exactly the operations of [`super::step::rk4_body`] for its robot, in the same
//! order, so a robot's telemetry is the same bit for bit whether it stepped alone or beside
//! others (a unit test holds them to it). Owns nothing: reads the bodies, returns their next
//! states.

use super::{Body, RobotState, SIN_60, StepModel};
use crate::fastmath::{rotate_sin_cos, sin_cos, tanh_scaled_abs};
use crate::plant::Friction;
use crate::robot::Vec3;
use crate::simd::Lanes;
use wide::f64x2;

/// A robot's next state and (sin θ, cos θ) at the step's start, as [`super::step::rk4`] gives it.
pub(super) type Stepped = (RobotState, (f64, f64));

/// A vector of N robots: `x`, `y`, `z` each hold robot i in lane i.
#[derive(Clone, Copy)]
struct V<L> {
    x: L,
    y: L,
    z: L,
}

impl<L> V<L> {
    #[inline(always)]
    fn of<const N: usize>(t: <L as Lanes<N>>::Token, v: [&Vec3; N]) -> Self
    where
        L: Lanes<N>,
    {
        let lane = |k: usize| L::from_array(t, v.map(|v| v[k]));
        V {
            x: lane(0),
            y: lane(1),
            z: lane(2),
        }
    }

    #[inline(always)]
    fn lanes<const N: usize>(self) -> [Vec3; N]
    where
        L: Lanes<N>,
    {
        let (x, y, z) = (self.x.to_array(), self.y.to_array(), self.z.to_array());
        std::array::from_fn(|i| Vec3::new(x[i], y[i], z[i]))
    }

    #[inline(always)]
    fn add<const N: usize>(self, o: V<L>) -> V<L>
    where
        L: Lanes<N>,
    {
        V {
            x: self.x + o.x,
            y: self.y + o.y,
            z: self.z + o.z,
        }
    }

    #[inline(always)]
    fn scale<const N: usize>(self, k: L) -> V<L>
    where
        L: Lanes<N>,
    {
        V {
            x: self.x * k,
            y: self.y * k,
            z: self.z * k,
        }
    }
}

/// The friction laws, lane by lane, when all robots have the same kind; `None` otherwise.
#[derive(Clone, Copy)]
enum FrictionN<L> {
    None,
    Constant(L),
    Coulomb { wheel: L, transverse: L },
}

impl<L> FrictionN<L> {
    fn of<const N: usize>(t: <L as Lanes<N>>::Token, f: [Friction; N]) -> Option<Self>
    where
        L: Lanes<N>,
    {
        let lane = |g: fn(Friction) -> f64| L::from_array(t, f.map(g));
        Some(match f[0] {
            Friction::None if f.iter().all(|g| matches!(g, Friction::None)) => FrictionN::None,
            Friction::Constant { .. }
                if f.iter().all(|g| matches!(g, Friction::Constant { .. })) =>
            {
                FrictionN::Constant(lane(|g| match g {
                    Friction::Constant { force_n } => force_n,
                    _ => 0.0,
                }))
            }
            Friction::Coulomb { .. } if f.iter().all(|g| matches!(g, Friction::Coulomb { .. })) => {
                FrictionN::Coulomb {
                    wheel: lane(|g| match g {
                        Friction::Coulomb { wheel_n, .. } => wheel_n,
                        _ => 0.0,
                    }),
                    transverse: lane(|g| match g {
                        Friction::Coulomb { transverse_n, .. } => transverse_n,
                        _ => 0.0,
                    }),
                }
            }
            _ => return None,
        })
    }
}

/// [`StepModel`] of N robots.
struct ModelN<L> {
    l: L,
    alpha_u: [L; 3],
    b_xy: L,
    b_theta: L,
    inv_m: L,
    inv_j: L,
    friction: FrictionN<L>,
    tanh_c: L,
}

impl<L> ModelN<L> {
    fn of<const N: usize>(t: <L as Lanes<N>>::Token, m: [&StepModel; N]) -> Option<Self>
    where
        L: Lanes<N>,
    {
        let lane = |f: fn(&StepModel) -> f64| L::from_array(t, m.map(f));
        Some(ModelN {
            l: lane(|m| m.l),
            alpha_u: [0, 1, 2].map(|i| L::from_array(t, m.map(|m| m.alpha_u[i]))),
            b_xy: lane(|m| m.b_xy),
            b_theta: lane(|m| m.b_theta),
            inv_m: lane(|m| m.inv_m),
            inv_j: lane(|m| m.inv_j),
            friction: FrictionN::of(t, m.map(|m| m.friction))?,
            tanh_c: lane(|m| m.tanh_c),
        })
    }

    /// [`StepModel::forces`], lane by lane.
    #[inline(always)]
    fn forces<const N: usize>(&self, (s, c): (L, L), z2: &V<L>) -> (L, L, L)
    where
        L: Lanes<N>,
    {
        let t = s.token();
        let k = |x: f64| L::splat(t, x);
        let bx = c * z2.x + s * z2.y;
        let by = c * z2.y - s * z2.x;
        let lw = self.l * z2.z;
        let (hx, sx, hy, sy) = (k(0.5) * bx, k(SIN_60) * bx, k(0.5) * by, k(SIN_60) * by);
        let (fw, ft) = match self.friction {
            FrictionN::None => ([k(0.0); 3], [k(0.0); 3]),
            FrictionN::Constant(f) => ([f; 3], [f; 3]),
            FrictionN::Coulomb { wheel, transverse } => {
                let force = |v: L, f: L| f.copysign(v) * tanh_scaled_abs(v, self.tanh_c);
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
    fn accel_of<const N: usize>(
        &self,
        (s, c): (L, L),
        z2: &V<L>,
        (fbx, fby, wsum): (L, L, L),
    ) -> V<L>
    where
        L: Lanes<N>,
    {
        V {
            x: ((c * fbx - s * fby) - self.b_xy * z2.x) * self.inv_m,
            y: ((s * fbx + c * fby) - self.b_xy * z2.y) * self.inv_m,
            z: (self.l * wsum - self.b_theta * z2.z) * self.inv_j,
        }
    }
}

/// [`super::step::Stage`] of N robots.
struct StageN<L> {
    sin_cos: (L, L),
    gc: L,
    gs: L,
    g_b: L,
    g_l: L,
    g_bt: L,
}

impl<L> StageN<L> {
    #[inline(always)]
    fn new<const N: usize>(m: &ModelN<L>, (s, c): (L, L), h: f64) -> Self
    where
        L: Lanes<N>,
    {
        let h = L::splat(s.token(), h);
        let g = m.inv_m * h;
        let gj = m.inv_j * h;
        StageN {
            sin_cos: (s, c),
            gc: c * g,
            gs: s * g,
            g_b: m.b_xy * g,
            g_l: m.l * gj,
            g_bt: m.b_theta * gj,
        }
    }

    #[inline(always)]
    fn next_twist<const N: usize>(&self, z2: &V<L>, zs: &V<L>, (fbx, fby, wsum): (L, L, L)) -> V<L>
    where
        L: Lanes<N>,
    {
        V {
            x: (z2.x - self.g_b * zs.x) + (self.gc * fbx - self.gs * fby),
            y: (z2.y - self.g_b * zs.y) + (self.gs * fbx + self.gc * fby),
            z: (z2.z - self.g_bt * zs.z) + self.g_l * wsum,
        }
    }
}

/// [`rotate_sin_cos`] of every lane: its small-angle branch in the register when all lanes take
/// it, lane by lane otherwise.
#[inline(always)]
fn rotate<const N: usize, L: Lanes<N>>((s, c): (L, L), delta: L) -> (L, L) {
    let t = s.token();
    if delta.abs().all_lt(0.005) {
        let k = |x: f64| L::splat(t, x);
        let d2 = delta * delta;
        let d4 = d2 * d2;
        let sd = delta * ((k(1.0) - d2 * k(1.0 / 6.0)) + d4 * k(1.0 / 120.0));
        let cd = (k(1.0) - d2 * k(1.0 / 2.0)) + d4 * (k(1.0 / 24.0) - d2 * k(1.0 / 720.0));
        (s * cd + c * sd, c * cd - s * sd)
    } else {
        let (s, c, d) = (s.to_array(), c.to_array(), delta.to_array());
        let r: [(f64, f64); N] = std::array::from_fn(|i| rotate_sin_cos(s[i], c[i], d[i]));
        (
            L::from_array(t, r.map(|r| r.0)),
            L::from_array(t, r.map(|r| r.1)),
        )
    }
}

/// Two robots' steps, as [`super::step::rk4`] gives each; `None` when their friction laws differ
/// in kind (then each steps alone).
#[inline(never)]
pub(super) fn rk4_pair(a: &Body, b: &Body, dt: f64) -> Option<[Stepped; 2]> {
    let m = ModelN::<f64x2>::of((), [&a.model, &b.model])?;
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU has AVX2 (checked above), all `rk4_pair_avx2` asks of it.
        return Some(unsafe { rk4_pair_avx2(&m, [a, b], dt) });
    }
    Some(rk4_lanes((), &m, [a, b], dt))
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn rk4_pair_avx2(m: &ModelN<f64x2>, bodies: [&Body; 2], dt: f64) -> [Stepped; 2] {
    rk4_lanes((), m, bodies, dt)
}

/// Four robots' steps in one AVX2 register, as [`super::step::rk4`] gives each; `None` when the
/// CPU has no AVX2 or their friction laws differ in kind.
#[inline(never)]
pub(super) fn rk4_quad(bodies: [&Body; 4], dt: f64) -> Option<[Stepped; 4]> {
    #[cfg(target_arch = "x86_64")]
    {
        let avx2 = crate::simd::Avx2::detect()?;
        // SAFETY: the token says the CPU has AVX2, all `rk4_quad_avx2` asks of it.
        unsafe { rk4_quad_avx2(avx2, bodies, dt) }
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        let _ = (bodies, dt);
        None
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn rk4_quad_avx2(t: crate::simd::Avx2, bodies: [&Body; 4], dt: f64) -> Option<[Stepped; 4]> {
    use crate::simd::F64x4;
    let m = ModelN::<F64x4>::of(t, bodies.map(|b| &b.model))?;
    Some(rk4_lanes(t, &m, bodies, dt))
}

/// [`super::step::rk4_body`], lane by lane.
#[inline(always)]
fn rk4_lanes<const N: usize, L: Lanes<N>>(
    t: L::Token,
    m: &ModelN<L>,
    bodies: [&Body; N],
    dt: f64,
) -> [Stepped; N] {
    let k = |x: f64| L::splat(t, x);
    let z1 = V::<L>::of(t, bodies.map(|b| &b.state.pose));
    let z2 = V::<L>::of(t, bodies.map(|b| &b.state.twist));
    let half = 0.5 * dt;
    let trig = bodies.map(|b| sin_cos(b.state.pose[2]));
    let sc = (
        L::from_array(t, trig.map(|t| t.0)),
        L::from_array(t, trig.map(|t| t.1)),
    );
    let st1 = StageN::new(m, sc, half);
    let f1 = m.forces(sc, &z2);
    let k1v = m.accel_of(sc, &z2, f1);
    let z2b = st1.next_twist(&z2, &z2, f1);
    let st2 = StageN::new(m, rotate(sc, z2.z * k(half)), half);
    let f2 = m.forces(st2.sin_cos, &z2b);
    let k2v = m.accel_of(st2.sin_cos, &z2b, f2);
    let z2c = st2.next_twist(&z2, &z2b, f2);
    let st3 = StageN::new(m, rotate(sc, z2b.z * k(half)), dt);
    let f3 = m.forces(st3.sin_cos, &z2c);
    let k3v = m.accel_of(st3.sin_cos, &z2c, f3);
    let z2d = st3.next_twist(&z2, &z2c, f3);
    let sc4 = rotate(sc, z2c.z * k(dt));
    let k4v = m.accel_of(sc4, &z2d, m.forces(sc4, &z2d));
    // z1 + (k1x + (k2x + k3x)·2 + k4x)·dt/6 and the same for the twist, as nalgebra sums them.
    let (two, sixth) = (k(2.0), k(dt / 6.0));
    let pose = z1.add(z2.add(z2b.add(z2c).scale(two)).add(z2d).scale(sixth));
    let twist = z2.add(k1v.add(k2v.add(k3v).scale(two)).add(k4v).scale(sixth));
    let (poses, twists) = (pose.lanes::<N>(), twist.lanes::<N>());
    std::array::from_fn(|i| {
        (
            RobotState {
                pose: poses[i],
                twist: twists[i],
            },
            trig[i],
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

    /// Whatever the batch — friction of either kind, headings turning slowly or fast enough to
    /// leave the small-angle branch in some lanes or all — each lane of a pair and of a quad gives
    /// the bits of a step alone.
    #[test]
    fn robots_stepped_side_by_side_get_the_bits_of_each_stepped_alone() {
        let heavy = RobotParams {
            mass_kg: 41.5,
            inertia_kg_m2: 13.0,
            ..RobotParams::PAPER
        };
        let frictions = [
            [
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
            ],
            [
                Friction::Constant { force_n: 3.0 },
                Friction::Constant { force_n: 1.5 },
            ],
            [Friction::None, Friction::None],
        ];
        let quads = crate::simd::Avx2::detect().is_some();
        let (mut pairs, mut fours) = (0, 0);
        for [fa, fb] in frictions {
            for k in 0..300 {
                let kf = k as f64;
                // Yaw rates up to ±30 rad/s: δ = ω·dt/2 crosses 0.005 in one lane or more.
                let state = |phase: f64, spin: f64| RobotState {
                    pose: Vec3::new(0.3 * phase, -2.0 + kf * 0.01, -9.0 + 0.11 * kf + phase),
                    twist: Vec3::new(
                        0.2 * (kf + phase).sin(),
                        -0.15 * (0.7 * kf).cos(),
                        spin * (0.13 * kf + phase).sin(),
                    ),
                };
                let four = [
                    body(RobotParams::PAPER, fa, state(0.0, 30.0), [3.0, -7.0, 11.0]),
                    body(heavy, fb, state(1.3, 4.0), [-24.0, 0.5, kf / 20.0]),
                    body(heavy, fa, state(-0.4, 0.3), [0.2, 0.0, -1.0]),
                    body(
                        RobotParams::PAPER,
                        fb,
                        state(2.1, 12.0),
                        [9.0, 9.0, -kf / 7.0],
                    ),
                ];
                let dt = if k % 3 == 0 { 1e-3 } else { 4e-3 };
                let alone: Vec<Stepped> = four.iter().map(|b| rk4(b, dt)).collect();
                let check = |got: &[Stepped], what: &str| {
                    for (i, ((g, gt), (w, wt))) in got.iter().zip(&alone).enumerate() {
                        assert_eq!(bits(g), bits(w), "{what}: robot {i}, {fa:?}, k = {k}");
                        assert_eq!(gt, wt);
                    }
                };
                let [a, b, c, d] = &four;
                check(&rk4_pair(a, b, dt).expect("same kind of friction"), "pair");
                pairs += 1;
                if let Some(got) = rk4_quad([a, b, c, d], dt) {
                    check(&got, "quad");
                    fours += 1;
                }
            }
        }
        assert_eq!(pairs, 900);
        // Quads step wherever the CPU has AVX2.
        assert_eq!(fours, if quads { 900 } else { 0 });
        let still = |f: Friction| body(RobotParams::PAPER, f, RobotState::default(), [1.0; 3]);
        let (a, b) = (
            still(Friction::None),
            still(Friction::Constant { force_n: 1.0 }),
        );
        assert!(rk4_pair(&a, &b, 1e-3).is_none());
        assert!(rk4_quad([&a, &a, &a, &b], 1e-3).is_none());
    }

    /// A batch whose robot k diverges leaves the ones after it where they were, as one-by-one
    /// stepping would, and has stepped the ones before it (pairs and quads alike).
    #[test]
    fn a_diverging_robot_of_a_batch_stops_the_step_where_stepping_one_by_one_would() {
        let fr = Friction::Coulomb {
            wheel_n: 5.0,
            transverse_n: 5.0,
            smoothing_mps: 0.005,
        };
        // Seven robots: a quad (where the CPU has AVX2), a pair, one alone.
        for bad in 0..7 {
            let start = RobotState {
                pose: Vec3::new(0.1, 0.2, 0.3),
                twist: Vec3::new(0.05, 0.0, 0.1),
            };
            let mut plant = AnalyticPlant::new([(RobotParams::PAPER, fr, start); 7]);
            for i in 0..7 {
                plant.set_voltages(i, [2.0, -1.0, 0.5]);
            }
            plant.set_voltages(bad, [f64::NAN, 0.0, 0.0]);
            match plant.step(1e-3) {
                Err(crate::plant::PlantError::Diverged { robot, .. }) => assert_eq!(robot, bad),
                other => panic!("{other:?}"),
            }
            for i in 0..7 {
                let moved = plant.state(i).pose != start.pose;
                assert_eq!(moved, i < bad, "robot {i} when robot {bad} diverges");
            }
        }
    }
}
