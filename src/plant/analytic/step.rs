//! Model (4) and its RK4 step, written once for N robots side by side, one in each lane of a
//! register `L` ([`crate::simd::Lanes`]): one robot is N = 1 on `f64`, batches are two in SSE2 or
//! four in AVX2 (`batch`). Every lane performs the same IEEE operations in the same order whatever
//! the width, so a robot's step is the same bit for bit alone or beside others. Reads bodies;
//! writes nothing (the caller commits the step).

use super::{Body, SIN_60};
use crate::fastmath::{rotate_sin_cos, sin_cos, tanh_factor, tanh_scaled_abs};
use crate::plant::{Friction, RobotState};
use crate::robot::{RobotParams, Vec3};
use crate::simd::Lanes;
use wide::f64x2;

/// A vector of N robots: `x`, `y`, `z` each hold robot i in lane i.
#[derive(Clone, Copy)]
pub(super) struct V<L> {
    pub(super) x: L,
    pub(super) y: L,
    pub(super) z: L,
}

impl<L> V<L> {
    #[inline(always)]
    pub(super) fn of<const N: usize>(t: L::Token, v: [&Vec3; N]) -> Self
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
    pub(super) fn lanes<const N: usize>(self) -> [Vec3; N]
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

/// The friction law, lane by lane (every lane of one kind).
#[derive(Debug, Clone, Copy, serde::Serialize, serde::Deserialize)]
pub(super) enum FrictionN<L> {
    None,
    Constant(L),
    Coulomb { wheel: L, transverse: L },
}

impl FrictionN<f64> {
    fn of(f: Friction) -> Self {
        match f {
            Friction::None => FrictionN::None,
            Friction::Constant { force_n } => FrictionN::Constant(force_n),
            Friction::Coulomb {
                wheel_n,
                transverse_n,
                ..
            } => FrictionN::Coulomb {
                wheel: wheel_n,
                transverse: transverse_n,
            },
        }
    }
}

impl<L> FrictionN<L> {
    /// N robots' laws in one register; `None` when they differ in kind.
    fn gather<const N: usize>(t: L::Token, f: [&FrictionN<f64>; N]) -> Option<Self>
    where
        L: Lanes<N>,
    {
        let lanes = |g: fn(&FrictionN<f64>) -> Option<f64>| -> Option<L> {
            let mut a = [0.0; N];
            for (a, f) in a.iter_mut().zip(f) {
                *a = g(f)?;
            }
            Some(L::from_array(t, a))
        };
        Some(match f[0] {
            FrictionN::None if f.iter().all(|g| matches!(g, FrictionN::None)) => FrictionN::None,
            FrictionN::None => return None,
            FrictionN::Constant(_) => FrictionN::Constant(lanes(|g| match g {
                FrictionN::Constant(v) => Some(*v),
                _ => None,
            })?),
            FrictionN::Coulomb { .. } => FrictionN::Coulomb {
                wheel: lanes(|g| match g {
                    FrictionN::Coulomb { wheel, .. } => Some(*wheel),
                    _ => None,
                })?,
                transverse: lanes(|g| match g {
                    FrictionN::Coulomb { transverse, .. } => Some(*transverse),
                    _ => None,
                })?,
            },
        })
    }
}

/// F·tanh(v/ε) for the three wheels' rolling speeds and the three sliding ones, as F·sgn(v) times
/// |tanh|, the sign taken beside the exponential. One robot pairs its six speeds in three SSE2
/// registers; a register of robots goes lane by lane. Both are the same operations per value.
pub(super) trait Coulomb: Sized {
    fn coulomb(
        v: [Self; 3],
        slide: [Self; 3],
        wheel: Self,
        transverse: Self,
        c: Self,
    ) -> [[Self; 3]; 2];
}

impl Coulomb for f64 {
    #[inline(always)]
    fn coulomb(v: [f64; 3], t: [f64; 3], wheel: f64, transverse: f64, c: f64) -> [[f64; 3]; 2] {
        let force = |v: [f64; 2], f: [f64; 2]| {
            let v = f64x2::new(v);
            (f64x2::new(f).copysign(v) * tanh_scaled_abs(v, f64x2::splat(c))).to_array()
        };
        let [f0, f1] = force([v[0], v[1]], [wheel; 2]);
        let [f2, s0] = force([v[2], t[0]], [wheel, transverse]);
        let [s1, s2] = force([t[1], t[2]], [transverse; 2]);
        [[f0, f1, f2], [s0, s1, s2]]
    }
}

#[inline(always)]
fn coulomb_lanes<const N: usize, L: Lanes<N>>(
    v: [L; 3],
    t: [L; 3],
    wheel: L,
    transverse: L,
    c: L,
) -> [[L; 3]; 2] {
    // Written out: array `map`s here stay calls inside the AVX2 kernels.
    let force = |v: L, f: L| f.copysign(v) * tanh_scaled_abs(v, c);
    [
        [force(v[0], wheel), force(v[1], wheel), force(v[2], wheel)],
        [
            force(t[0], transverse),
            force(t[1], transverse),
            force(t[2], transverse),
        ],
    ]
}

impl Coulomb for f64x2 {
    #[inline(always)]
    fn coulomb(v: [Self; 3], t: [Self; 3], w: Self, tr: Self, c: Self) -> [[Self; 3]; 2] {
        coulomb_lanes::<2, _>(v, t, w, tr, c)
    }
}

#[cfg(target_arch = "x86_64")]
impl Coulomb for crate::simd::F64x4 {
    #[inline(always)]
    fn coulomb(v: [Self; 3], t: [Self; 3], w: Self, tr: Self, c: Self) -> [[Self; 3]; 2] {
        coulomb_lanes::<4, _>(v, t, w, tr, c)
    }
}

/// What model (4) needs within a step, with the divisions done once (the RK4 stages are serial
/// and use it four times), for N robots; for one robot kept in its body and rebuilt when the mass
/// or the friction change.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub(super) struct Model<L> {
    pub(super) l: L,
    /// α·U (N per wheel), constant over the step (zero-order hold).
    pub(super) alpha_u: [L; 3],
    pub(super) b_xy: L,
    pub(super) b_theta: L,
    pub(super) inv_m: L,
    pub(super) inv_j: L,
    pub(super) friction: FrictionN<L>,
    /// The factor of `tanh_scaled_abs` for tanh(v/smoothing), Coulomb friction only.
    pub(super) tanh_c: L,
}

/// One robot's model.
pub(super) type StepModel = Model<f64>;

impl Model<f64> {
    pub(super) fn new(p: &RobotParams, friction: Friction, u: &Vec3) -> Self {
        let l = p.base_radius_m;
        let tanh_c = match friction {
            Friction::Coulomb { smoothing_mps, .. } => tanh_factor(1.0 / smoothing_mps),
            _ => 0.0,
        };
        Model {
            l,
            alpha_u: [0, 1, 2].map(|i| p.alpha_n_per_v * u[i]),
            b_xy: 1.5 * p.beta_n_s_per_m,
            b_theta: 3.0 * l * l * p.beta_n_s_per_m,
            inv_m: 1.0 / p.mass_kg,
            inv_j: 1.0 / p.inertia_kg_m2,
            friction: FrictionN::of(friction),
            tanh_c,
        }
    }

    /// Ż₂ at heading (sin θ, cos θ) and twist `z2`.
    pub(super) fn accel(&self, sc: (f64, f64), z2: &Vec3) -> Vec3 {
        let z2 = V::<f64>::of((), [z2]);
        let [a] = self.accel_of(sc, &z2, self.forces(sc, &z2)).lanes::<1>();
        a
    }

    /// Each wheel's force along its rolling direction, α·U_i − F_Wi (N; the motor's back-EMF
    /// term −β·V_i is in B·Z₂), and its rollers' friction F_Ti along T_i (N), with the rolling
    /// speeds V_i (m/s), at heading (sin θ, cos θ) and twist `z2`.
    pub(super) fn wheel_forces(&self, sc: (f64, f64), z2: &Vec3) -> [[f64; 3]; 3] {
        let z2 = V::<f64>::of((), [z2]);
        let (v, slide) = self.speeds(sc, &z2);
        let [fw, ft] = self.friction_forces(v, slide);
        [[0, 1, 2].map(|i| self.alpha_u[i] - fw[i]), ft, v]
    }
}

impl<L> Model<L> {
    /// N robots' models in one register; `None` when their friction laws differ in kind.
    pub(super) fn gather<const N: usize>(t: L::Token, m: [&Model<f64>; N]) -> Option<Self>
    where
        L: Lanes<N>,
    {
        let lane = |f: fn(&Model<f64>) -> f64| L::from_array(t, m.map(f));
        Some(Model {
            l: lane(|m| m.l),
            alpha_u: [0, 1, 2].map(|i| L::from_array(t, m.map(|m| m.alpha_u[i]))),
            b_xy: lane(|m| m.b_xy),
            b_theta: lane(|m| m.b_theta),
            inv_m: lane(|m| m.inv_m),
            inv_j: lane(|m| m.inv_j),
            friction: FrictionN::gather(t, m.map(|m| &m.friction))?,
            tanh_c: lane(|m| m.tanh_c),
        })
    }

    /// Rolling speeds V_i = D_i·v_b + L·ω and sliding speeds T_i·v_b, written out in the body
    /// frame, where the wheels' rolling directions D_i and roller axes T_i are constants (P(θ)'s
    /// rows are R(θ)·D_i), with v_b = R(θ)ᵀ·ṗ.
    #[inline(always)]
    fn speeds<const N: usize>(&self, (s, c): (L, L), z2: &V<L>) -> ([L; 3], [L; 3])
    where
        L: Lanes<N>,
    {
        let k = |x: f64| L::splat(s.token(), x);
        let bx = c * z2.x + s * z2.y;
        let by = c * z2.y - s * z2.x;
        let lw = self.l * z2.z;
        // D = (0, 1), (−√3/2, −½), (√3/2, −½); T = (1, 0), (−½, √3/2), (−½, −√3/2).
        let (hx, sx, hy, sy) = (k(0.5) * bx, k(SIN_60) * bx, k(0.5) * by, k(SIN_60) * by);
        (
            [by + lw, -(sx + hy) + lw, (sx - hy) + lw],
            [bx, sy - hx, -(hx + sy)],
        )
    }

    /// F_W and F_T of each wheel at these speeds.
    #[inline(always)]
    fn friction_forces<const N: usize>(&self, v: [L; 3], slide: [L; 3]) -> [[L; 3]; 2]
    where
        L: Lanes<N> + Coulomb,
    {
        match self.friction {
            FrictionN::None => [[L::splat(v[0].token(), 0.0); 3]; 2],
            FrictionN::Constant(f) => [[f; 3]; 2],
            FrictionN::Coulomb { wheel, transverse } => {
                L::coulomb(v, slide, wheel, transverse, self.tanh_c)
            }
        }
    }

    /// Model (4)'s forces at heading (sin θ, cos θ) and twist `z2`, in the body frame:
    /// F_b = Σ D_i·w_i − Σ T_i·F_Ti (N) and Σ w_i (N; the torque is L·Σ w_i), with
    /// w_i = α·U_i − F_Wi. This is the hot loop.
    #[inline(always)]
    pub(super) fn forces<const N: usize>(&self, sc: (L, L), z2: &V<L>) -> (L, L, L)
    where
        L: Lanes<N> + Coulomb,
    {
        let k = |x: f64| L::splat(sc.0.token(), x);
        let (v, slide) = self.speeds(sc, z2);
        let [fw, ft] = self.friction_forces(v, slide);
        let a = &self.alpha_u;
        let w = [a[0] - fw[0], a[1] - fw[1], a[2] - fw[2]];
        let fbx = k(SIN_60) * (w[2] - w[1]) - (ft[0] - k(0.5) * (ft[1] + ft[2]));
        let fby = (w[0] - k(0.5) * (w[1] + w[2])) - k(SIN_60) * (ft[1] - ft[2]);
        (fbx, fby, (w[0] + w[1]) + w[2])
    }

    /// M⁻¹·(Pᵀ(θ)·(α·U − F_W) − B·Z₂ − [Σ F_Ti·t_i ; 0]) from the stage's forces ([`Model::forces`]).
    #[inline(always)]
    pub(super) fn accel_of<const N: usize>(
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

/// An RK4 stage's constants: its heading and the products that take its forces to the next
/// stage's twist, worked out while its friction is (they do not depend on it).
struct Stage<L> {
    sin_cos: (L, L),
    /// M⁻¹·h·(cos, sin) of the heading, and B·M⁻¹·h.
    gc: L,
    gs: L,
    g_b: L,
    /// J⁻¹·h·L, B_θ·J⁻¹·h.
    g_l: L,
    g_bt: L,
}

impl<L> Stage<L> {
    #[inline(always)]
    fn new<const N: usize>(m: &Model<L>, (s, c): (L, L), h: f64) -> Self
    where
        L: Lanes<N>,
    {
        let h = L::splat(s.token(), h);
        let g = m.inv_m * h;
        let gj = m.inv_j * h;
        Stage {
            sin_cos: (s, c),
            gc: c * g,
            gs: s * g,
            g_b: m.b_xy * g,
            g_l: m.l * gj,
            g_bt: m.b_theta * gj,
        }
    }

    /// Z₂ + h·Ż₂ of the stage whose twist is `zs` and forces `f` ([`Model::forces`]), with
    /// Z₂ = `z2` the step's start: the same sum as `z2 + accel·h` with the constants multiplied
    /// first, so that two multiplications and a subtraction fewer lie between the stages.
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

/// A robot's next state and (sin θ, cos θ) at the step's start.
pub(super) type Stepped = (RobotState, (f64, f64));

/// One classical RK4 step of model (4) for the robots of `bodies`, one per lane of `m`.
#[inline(always)]
pub(super) fn rk4_lanes<const N: usize, L: Lanes<N> + Coulomb>(
    t: L::Token,
    m: &Model<L>,
    bodies: [&Body; N],
    dt: f64,
) -> [Stepped; N] {
    let k = |x: f64| L::splat(t, x);
    let z1 = V::<L>::of(t, bodies.map(|b| &b.state.pose));
    let z2 = V::<L>::of(t, bodies.map(|b| &b.state.twist));
    let half = 0.5 * dt;
    // The stages' headings differ from θ by a small δ: rotate (sin θ, cos θ) instead of recomputing.
    let mut trig = [(0.0, 0.0); N];
    for (trig, b) in trig.iter_mut().zip(&bodies) {
        *trig = sin_cos(b.state.pose[2]);
    }
    let sc = (
        L::from_array(t, trig.map(|t| t.0)),
        L::from_array(t, trig.map(|t| t.1)),
    );
    let st1 = Stage::new(m, sc, half);
    let f1 = m.forces(sc, &z2);
    let k1v = m.accel_of(sc, &z2, f1);
    let z2b = st1.next_twist(&z2, &z2, f1);
    let st2 = Stage::new(m, rotate(sc, z2.z * k(half)), half);
    let f2 = m.forces(st2.sin_cos, &z2b);
    let k2v = m.accel_of(st2.sin_cos, &z2b, f2);
    let z2c = st2.next_twist(&z2, &z2b, f2);
    let st3 = Stage::new(m, rotate(sc, z2b.z * k(half)), dt);
    let f3 = m.forces(st3.sin_cos, &z2c);
    let k3v = m.accel_of(st3.sin_cos, &z2c, f3);
    let z2d = st3.next_twist(&z2, &z2c, f3);
    let sc4 = rotate(sc, z2c.z * k(dt));
    let k4v = m.accel_of(sc4, &z2d, m.forces(sc4, &z2d));
    // z1 + (k1x + (k2x + k3x)·2 + k4x)·dt/6 and the same for the twist.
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

/// One robot's RK4 step; also returns (sin θ, cos θ) at the step's start. With AVX2 the same
/// arithmetic is compiled for it (three-operand instructions: fewer of them; the same IEEE
/// results).
#[inline(always)]
pub(super) fn rk4(body: &Body, dt: f64) -> Stepped {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU has AVX2 (checked above), all `rk4_avx2` asks of it.
        return unsafe { rk4_avx2(body, dt) };
    }
    rk4_body(body, dt)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn rk4_avx2(body: &Body, dt: f64) -> Stepped {
    rk4_body(body, dt)
}

#[inline(always)]
pub(super) fn rk4_body(body: &Body, dt: f64) -> Stepped {
    let [next] = rk4_lanes::<1, f64>((), &body.model, [body], dt);
    next
}
