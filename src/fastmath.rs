//! Transcendental kernels for the per-step hot path (Coulomb friction and the controller's boundary
//! layer need tanh, every room needs sin/cos of a heading): tanh lane by lane in a register of
//! any width ([`crate::simd::Lanes`]: two in SSE2, four in AVX2), sin/cos, and sin/cos rotated by
//! the small angle of an RK4 stage.
//! Plain IEEE arithmetic without FMA contraction, so results are deterministic on one machine;
//! each is tested against the standard library for its stated absolute error.

use crate::simd::Lanes;
use wide::f64x2;

const LOG2_E: f64 = std::f64::consts::LOG2_E;
/// The factor [`tanh2_scaled`] takes for tanh(x) itself: −2·log₂e.
pub const TANH_UNIT: f64 = -2.0 * LOG2_E;

/// tanh(x) (one lane of [`tanh2`]; same accuracy).
#[inline(always)]
pub fn tanh(x: f64) -> f64 {
    tanh2(f64x2::splat(x)).to_array()[0]
}

/// tanh of both lanes of an SSE2 register (see [`tanh2_scaled`]).
#[inline(always)]
pub fn tanh2(x: f64x2) -> f64x2 {
    tanh2_scaled(x, TANH_UNIT)
}

/// tanh(v·k) for both lanes of `v`, given `c` = −2·k·log₂e (k > 0; [`tanh_factor`]), so that a
/// friction law tanh(v/ε) costs no multiplication of its own. tanh(|x|) = (1 − e)/(1 + e) with
/// e = 2^w, w = −2·|x|·log₂e clamped to |x| ≤ 20 (beyond, tanh rounds to ±1): w = k + f with k an
/// integer and |f| ≤ ½, 2^k built from its exponent bits, 2^f a degree-9 Taylor polynomial of
/// f·ln2 in Estrin form (no table, so both lanes stay in the register; the RK4 stages are serial,
/// so the short dependency chain matters). Absolute error below 1e-11 (measured 4.6e-12; the
/// rounding of w adds ~1e-14): a 5 N friction force is off by less than 1e-10 N.
#[inline(always)]
pub fn tanh2_scaled(v: f64x2, c: f64) -> f64x2 {
    tanh2_scaled_abs(v, f64x2::splat(c)).copysign(v)
}

/// |tanh(v·k)| (see [`tanh2_scaled`]), each lane with its own factor `c`: a caller that multiplies
/// the result by a magnitude can give that magnitude v's sign beforehand, off the dependency chain.
#[inline(always)]
pub fn tanh2_scaled_abs(v: f64x2, c: f64x2) -> f64x2 {
    tanh_scaled_abs(v, c)
}

/// [`tanh2_scaled_abs`] for a register of any width: lane by lane the same operations, so the
/// same bits at every width.
#[inline(always)]
pub fn tanh_scaled_abs<const N: usize, L: Lanes<N>>(v: L, c: L) -> L {
    const SHIFTER: f64 = 6_755_399_441_055_744.0;
    // −2·20·log₂e: tanh(20) is 1 − 8e-18, which rounds to 1.
    const W_MIN: f64 = -40.0 * LOG2_E;
    let t = v.token();
    let s = |x: f64| L::splat(t, x);
    let w = (v.abs() * c).fast_max(s(W_MIN));
    let shifted = w + s(SHIFTER);
    let kf = shifted - s(SHIFTER);
    let f = w - kf;
    // 2^f = Σ (f·ln2)ⁿ/n!, the powers of ln2 folded into the coefficients.
    const L: [f64; 10] = {
        let ln2 = std::f64::consts::LN_2;
        let mut c = [1.0; 10];
        let mut n = 1;
        while n < 10 {
            c[n] = c[n - 1] * ln2 / n as f64;
            n += 1;
        }
        c
    };
    let (f2, lin) = (f * f, |i: usize| s(L[i]) + s(L[i + 1]) * f);
    let f4 = f2 * f2;
    let p = (lin(0) + lin(2) * f2) + (lin(4) + lin(6) * f2) * f4 + lin(8) * (f4 * f4);
    // 2^k with k ∈ [−58, 0] is a normal number: build it from its exponent bits (k is the
    // shifted sum's low bits less the shifter's).
    let scale = shifted.exp2_from_bits(1023 - SHIFTER.to_bits() as i64);
    let e = p * scale;
    (s(1.0) - e) / (s(1.0) + e)
}

/// The `c` of [`tanh2_scaled`] for tanh(v·k).
pub fn tanh_factor(k: f64) -> f64 {
    TANH_UNIT * k
}

/// (sin x, cos x) with absolute error below 1e-15 for |x| ≤ 1e5 (the standard library beyond):
/// x = n·π/2 + r by a three-part Cody–Waite reduction, |r| ≤ π/4, Taylor polynomials to r¹⁵ / r¹⁶.
/// About a third of the instructions of libm's `sincos`, which the plant, the controller and the
/// reference each call once per step.
#[inline]
pub fn sin_cos(x: f64) -> (f64, f64) {
    const SHIFTER: f64 = 6_755_399_441_055_744.0;
    // π/2 split as in fdlibm: 33 bits, 33 bits, the rest.
    const PIO2_1: f64 = 1.570_796_326_734_125_6;
    const PIO2_2: f64 = 6.077_100_506_303_966e-11;
    const PIO2_3: f64 = 2.022_266_248_795_950_6e-21;
    if !x.is_finite() || x.abs() > 1e5 {
        return x.sin_cos(); // large or non-finite arguments
    }
    let shifted = x * std::f64::consts::FRAC_2_PI + SHIFTER;
    let nf = shifted - SHIFTER;
    let quadrant = (shifted.to_bits() & 3) as u8;
    let r = ((x - nf * PIO2_1) - nf * PIO2_2) - nf * PIO2_3;
    let r2 = r * r;
    let r4 = r2 * r2;
    let r8 = r4 * r4;
    // sin r = r·(1 − r²/3! + r⁴/5! − … − r¹⁴/15!), cos r = 1 − r²/2! + … + r¹⁶/16!, in Estrin form,
    // with reciprocal constants: `x / 6.0` would be a real division.
    let sp = (1.0 - r2 * (1.0 / 6.0))
        + r4 * (1.0 / 120.0 - r2 * (1.0 / 5_040.0))
        + r8 * ((1.0 / 362_880.0 - r2 * (1.0 / 39_916_800.0))
            + r4 * (1.0 / 6_227_020_800.0 - r2 * (1.0 / 1_307_674_368_000.0)));
    let cp = (1.0 - r2 * (1.0 / 2.0))
        + r4 * (1.0 / 24.0 - r2 * (1.0 / 720.0))
        + r8 * ((1.0 / 40_320.0 - r2 * (1.0 / 3_628_800.0))
            + r4 * (1.0 / 479_001_600.0 - r2 * (1.0 / 87_178_291_200.0)))
        + r8 * r8 * (1.0 / 20_922_789_888_000.0);
    let (sr, cr) = (r * sp, cp);
    match quadrant {
        0 => (sr, cr),
        1 => (cr, -sr),
        2 => (-sr, -cr),
        _ => (-cr, sr),
    }
}

/// (sin, cos) of θ + δ from (sin θ, cos θ), for the small δ of an integrator stage.
#[inline(always)]
pub fn rotate_sin_cos(s: f64, c: f64, delta: f64) -> (f64, f64) {
    let (sd, cd) = if delta.abs() < 0.005 {
        // Taylor to δ⁵/δ⁶ in Estrin form (this sits on the RK4 stages' critical path): the
        // remainders δ⁷/7! and δ⁸/8! are below 2e-20 for |δ| < 0.005 (θ̇ < 10 rad/s at dt = 1 ms).
        let d2 = delta * delta;
        let d4 = d2 * d2;
        let sd = delta * ((1.0 - d2 * (1.0 / 6.0)) + d4 * (1.0 / 120.0));
        let cd = (1.0 - d2 * (1.0 / 2.0)) + d4 * (1.0 / 24.0 - d2 * (1.0 / 720.0));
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
    fn tanh_matches_std_to_1e_11() {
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
        assert!(worst < 1e-11, "worst abs error {worst:e}");
        let mut lanes = [
            0.0, -0.0, 1e-300, -1e-12, 0.37, -5.5, 19.99, 20.0, -25.0, 1e9, 3.0, -0.001,
        ];
        let want = lanes.map(f64::tanh);
        for pair in lanes.chunks_exact_mut(2) {
            let t = tanh2(f64x2::new([pair[0], pair[1]])).to_array();
            pair.copy_from_slice(&t);
        }
        for (g, w) in lanes.iter().zip(want) {
            assert!((g - w).abs() < 1e-11, "{g} vs {w}");
        }
        // A friction law's tanh(v/ε), its 1/ε folded into the factor.
        let eps = 0.005;
        let c = tanh_factor(1.0 / eps);
        for i in -20_000..=20_000 {
            let v = i as f64 * 7.3e-6;
            let [a, b] = tanh2_scaled(f64x2::new([v, -3.0 * v]), c).to_array();
            assert!((a - (v / eps).tanh()).abs() < 1e-11, "v = {v}");
            assert!((b - (-3.0 * v / eps).tanh()).abs() < 1e-11, "v = {v}");
        }
        let mut worst2 = 0.0f64;
        for i in -200_000..=200_000 {
            let x = i as f64 * 1.3e-4;
            let [a, b] = tanh2(f64x2::new([x, -0.7 * x])).to_array();
            worst2 = worst2
                .max((a - x.tanh()).abs())
                .max((b - (-0.7 * x).tanh()).abs());
        }
        assert!(worst2 < 1e-11, "worst abs error of tanh2 {worst2:e}");
        assert!(tanh(0.3) > 0.0 && tanh(-0.3) < 0.0);
    }

    #[test]
    fn sin_cos_matches_std() {
        let mut worst = 0.0f64;
        for i in -300_000..=300_000 {
            let x = i as f64 * 3.3e-4 * (1.0 + (i as f64).abs() * 3e-5);
            let ((s, c), (es, ec)) = (sin_cos(x), x.sin_cos());
            worst = worst.max((s - es).abs()).max((c - ec).abs());
        }
        for x in [
            0.0,
            -0.0,
            1e-300,
            std::f64::consts::FRAC_PI_4,
            std::f64::consts::PI,
            -1e5,
            1e5,
            3e7,
            f64::NAN,
            f64::INFINITY,
        ] {
            let ((s, c), (es, ec)) = (sin_cos(x), x.sin_cos());
            if es.is_nan() {
                assert!(s.is_nan() && c.is_nan());
            } else {
                worst = worst.max((s - es).abs()).max((c - ec).abs());
            }
        }
        assert!(worst < 1e-15, "worst abs error {worst:e}");
    }

    #[test]
    fn rotated_sin_cos_matches_std() {
        for i in 0..2000 {
            let th = -20.0 + i as f64 * 0.0203;
            let (s, c) = th.sin_cos();
            for d in [0.0, 1e-9, -3e-4, 0.0049, -0.0049, 0.0199, 0.05, -1.0] {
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
