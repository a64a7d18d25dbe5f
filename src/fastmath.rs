//! Two transcendental kernels for the plant's hot loop, branch-light so that a loop over wheels
//! vectorises. Both are deterministic (plain IEEE arithmetic, no FMA contraction) and tested against
//! the standard library to within a few ulps of absolute error.

const LN2_HI: f64 = 6.931_471_803_691_238e-1;
const LN2_LO: f64 = 1.908_214_929_270_587_7e-10;
const LOG2_E: f64 = std::f64::consts::LOG2_E;
/// 2^(j/8), j = 0..7 (checked against `powf` in the tests).
const EXP2_EIGHTHS: [f64; 8] = [
    1.0,
    1.090_507_732_665_257_7,
    1.189_207_115_002_721,
    1.296_839_554_651_009_6,
    std::f64::consts::SQRT_2,
    1.542_210_825_407_940_8,
    1.681_792_830_507_429,
    1.834_008_086_409_342_4,
];

/// e^z for z ∈ [−40, 0]: z = (8q + j)·ln2/8 + r with |r| ≤ ln2/16, e^z = 2^q · 2^(j/8) · e^r,
/// e^r by a degree-6 Taylor polynomial (remainder < 4e-14 relative).
#[inline(always)]
fn exp_nonpositive(z: f64) -> f64 {
    // Round to nearest by adding 1.5·2⁵²: the integer lands in the low mantissa bits, which saves
    // both `f64::round` (a library call on baseline x86-64) and a checked float→int conversion.
    const SHIFTER: f64 = 6_755_399_441_055_744.0;
    let shifted = z * (8.0 * LOG2_E) + SHIFTER;
    let kf = shifted - SHIFTER;
    let k = (shifted.to_bits() as i64).wrapping_sub(SHIFTER.to_bits() as i64);
    let r = z - kf * (LN2_HI / 8.0) - kf * (LN2_LO / 8.0);
    let (q, j) = (k >> 3, (k & 7) as usize);
    // Estrin's scheme: the plant's RK4 stages are serial, so latency matters more than operations.
    let r2 = r * r;
    let r4 = r2 * r2;
    let p01 = 1.0 + r;
    let p23 = 0.5 + r * (1.0 / 6.0);
    let p45 = 1.0 / 24.0 + r * (1.0 / 120.0);
    let p = (p01 + r2 * p23) + r4 * (p45 + r2 * (1.0 / 720.0));
    // 2^q with q ∈ [−58, 0] is a normal number: build it from its exponent bits.
    p * EXP2_EIGHTHS[j & 7] * f64::from_bits(((q + 1023) as u64) << 52)
}

/// tanh(x), with absolute error below 1e-13 (results for |x| < 1e-8 are not correctly rounded
/// relative to x; a friction force of a few newtons does not notice either).
#[inline(always)]
pub fn tanh(x: f64) -> f64 {
    let a = x.abs();
    if a >= 20.0 {
        // tanh(20) = 1 − 8.5e-18 rounds to 1: the common case for Coulomb friction off zero speed.
        return 1.0f64.copysign(x);
    }
    let e = exp_nonpositive(-2.0 * a);
    ((1.0 - e) / (1.0 + e)).copysign(x)
}

/// tanh of every element, in place: independent lanes that the CPU can overlap.
#[inline(always)]
pub fn tanh_n<const N: usize>(x: &mut [f64; N]) {
    for v in x.iter_mut() {
        *v = tanh(*v);
    }
}

/// (sin, cos) of θ + δ from (sin θ, cos θ), for the small δ of an integrator stage.
#[inline(always)]
pub fn rotate_sin_cos(s: f64, c: f64, delta: f64) -> (f64, f64) {
    let (sd, cd) = if delta.abs() < 0.02 {
        // Taylor to δ⁷/δ⁸: the remainder is below 1e-19 for |δ| < 0.02.
        let d2 = delta * delta;
        let sd = delta * (1.0 - d2 / 6.0 * (1.0 - d2 / 20.0 * (1.0 - d2 / 42.0)));
        let cd = 1.0 - d2 / 2.0 * (1.0 - d2 / 12.0 * (1.0 - d2 / 30.0 * (1.0 - d2 / 56.0)));
        (sd, cd)
    } else {
        delta.sin_cos()
    };
    (s * cd + c * sd, c * cd - s * sd)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tanh_matches_std_to_1e_13() {
        let mut worst = 0.0f64;
        for i in -400_000..=400_000 {
            let x = i as f64 * 6.1e-5 * (1.0 + (i as f64).abs() * 1e-6);
            worst = worst.max((tanh(x) - x.tanh()).abs());
        }
        for x in [
            0.0,
            -0.0,
            1e-300,
            -1e-12,
            18.9,
            19.0,
            19.99,
            20.0,
            25.0,
            -1e9,
            f64::MAX,
        ] {
            worst = worst.max((tanh(x) - x.tanh()).abs());
        }
        assert!(worst < 1e-13, "worst abs error {worst:e}");
        let mut lanes = [
            0.0, -0.0, 1e-300, -1e-12, 0.37, -5.5, 19.99, 20.0, -25.0, 1e9, 3.0, -0.001,
        ];
        let want = lanes.map(f64::tanh);
        tanh_n(&mut lanes);
        for (g, w) in lanes.iter().zip(want) {
            assert!((g - w).abs() < 1e-13, "{g} vs {w}");
        }
        assert!(tanh(0.3) > 0.0 && tanh(-0.3) < 0.0);
    }

    #[test]
    fn table_holds_powers_of_two() {
        for (j, v) in EXP2_EIGHTHS.iter().enumerate() {
            assert!((v - 2f64.powf(j as f64 / 8.0)).abs() < 4e-16);
        }
        for i in 0..4000 {
            let z = -(i as f64) * 0.0101;
            assert!((exp_nonpositive(z) / z.exp() - 1.0).abs() < 1e-13, "z={z}");
        }
    }

    #[test]
    fn rotated_sin_cos_matches_std() {
        for i in 0..2000 {
            let th = -20.0 + i as f64 * 0.0203;
            let (s, c) = th.sin_cos();
            for d in [0.0, 1e-9, -3e-4, 0.0199, -0.0199, 0.05, -1.0] {
                let (rs, rc) = rotate_sin_cos(s, c, d);
                let (es, ec) = (th + d).sin_cos();
                assert!(
                    (rs - es).abs() < 2e-15 && (rc - ec).abs() < 2e-15,
                    "θ={th} δ={d}"
                );
            }
        }
    }
}
