//! Several robots' RK4 steps side by side, one in each lane of a register — two in SSE2, four
//! in AVX2 ([`crate::simd`]): the stages are serial, so one robot leaves most of the core waiting
//! on its dependency chain, and robots in the other lanes fill it for few more instructions. The
//! step is `step`'s, written once for any width, so a robot's telemetry is the same bit for bit
//! whether it stepped alone or beside others (a unit test holds them to it). Owns nothing: reads
//! the bodies, returns their next states.

use super::Body;
use super::step::{Model, Stepped, rk4_lanes};
use wide::f64x2;

/// Two robots' steps, as [`super::step::rk4`] gives each; `None` when their friction laws differ
/// in kind (then each steps alone).
#[inline(never)]
pub(super) fn rk4_pair(a: &Body, b: &Body, dt: f64) -> Option<[Stepped; 2]> {
    let m = Model::<f64x2>::gather((), [&a.model, &b.model])?;
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU has AVX2 (checked above), all `rk4_pair_avx2` asks of it.
        return Some(unsafe { rk4_pair_avx2(&m, [a, b], dt) });
    }
    Some(rk4_lanes((), &m, [a, b], dt))
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn rk4_pair_avx2(m: &Model<f64x2>, bodies: [&Body; 2], dt: f64) -> [Stepped; 2] {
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
    let m = Model::<F64x4>::gather(t, bodies.map(|b| &b.model))?;
    Some(rk4_lanes(t, &m, bodies, dt))
}

#[cfg(test)]
mod tests {
    use super::super::{AnalyticPlant, step::rk4};
    use super::*;
    use crate::plant::{Friction, Plant, RobotState};
    use crate::robot::{RobotParams, Vec3};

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
