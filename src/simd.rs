//! Lane types for the hot paths that step several robots side by side: [`Lanes`], what a kernel
//! asks of a register of N `f64`s, for `wide`'s two-lane SSE2 register and for [`F64x4`], four
//! lanes in an AVX2 register. Every operation is one IEEE operation per lane (no FMA, no
//! reassociation), so a lane computes bit for bit what scalar code or the other width computes.
//! A register is made only with its type's [`Lanes::Token`], the proof that the CPU runs its
//! instructions (for [`F64x4`], [`Avx2::detect`]). Owns no state and knows nothing of robots.

use std::ops::{Add, Div, Mul, Neg, Sub};
use wide::{f64x2, i64x2};

/// A register of `N` doubles, lane by lane.
pub trait Lanes<const N: usize>:
    Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
{
    /// Proof that this CPU has the type's instructions: `()` for SSE2, [`Avx2`] for AVX2.
    type Token: Copy;
    /// The token of a register that exists.
    fn token(self) -> Self::Token;
    /// Every lane `x`.
    fn splat(t: Self::Token, x: f64) -> Self;
    /// The lanes of `a`, in order.
    fn from_array(t: Self::Token, a: [f64; N]) -> Self;
    /// The lanes, in order.
    fn to_array(self) -> [f64; N];
    /// |x| (the sign bit cleared).
    fn abs(self) -> Self;
    /// `self`'s magnitude with `sign`'s sign bit.
    fn copysign(self, sign: Self) -> Self;
    /// x86's `maxpd(self, rhs)`: `rhs` where either is NaN or both are zeros.
    fn fast_max(self, rhs: Self) -> Self;
    /// Whether every lane is below `bound` (false for a NaN lane).
    fn all_lt(self, bound: f64) -> bool;
    /// The double whose bits are `(bits(self) + offset) << 52`, lane by lane (wrapping): 2^k from
    /// a k rounded by the shifter trick.
    fn exp2_from_bits(self, offset: i64) -> Self;
}

impl Lanes<2> for f64x2 {
    type Token = ();
    #[inline(always)]
    fn token(self) {}
    #[inline(always)]
    fn splat((): (), x: f64) -> Self {
        f64x2::splat(x)
    }
    #[inline(always)]
    fn from_array((): (), a: [f64; 2]) -> Self {
        f64x2::new(a)
    }
    #[inline(always)]
    fn to_array(self) -> [f64; 2] {
        f64x2::to_array(self)
    }
    #[inline(always)]
    fn abs(self) -> Self {
        f64x2::abs(self)
    }
    #[inline(always)]
    fn copysign(self, sign: Self) -> Self {
        f64x2::copysign(self, sign)
    }
    #[inline(always)]
    fn fast_max(self, rhs: Self) -> Self {
        f64x2::fast_max(self, rhs)
    }
    #[inline(always)]
    fn all_lt(self, bound: f64) -> bool {
        let [a, b] = f64x2::to_array(self);
        a < bound && b < bound
    }
    #[inline(always)]
    fn exp2_from_bits(self, offset: i64) -> Self {
        use bytemuck::cast;
        cast::<i64x2, f64x2>((cast::<f64x2, i64x2>(self) + i64x2::splat(offset)) << 52u32)
    }
}

/// One double: the kernels written for registers, run for one robot.
impl Lanes<1> for f64 {
    type Token = ();
    #[inline(always)]
    fn token(self) {}
    #[inline(always)]
    fn splat((): (), x: f64) -> Self {
        x
    }
    #[inline(always)]
    fn from_array((): (), [a]: [f64; 1]) -> Self {
        a
    }
    #[inline(always)]
    fn to_array(self) -> [f64; 1] {
        [self]
    }
    #[inline(always)]
    fn abs(self) -> Self {
        f64::abs(self)
    }
    #[inline(always)]
    fn copysign(self, sign: Self) -> Self {
        f64::copysign(self, sign)
    }
    #[inline(always)]
    fn fast_max(self, rhs: Self) -> Self {
        // maxpd's rule: `rhs` unless `self` is greater (a NaN on either side compares false).
        if self > rhs { self } else { rhs }
    }
    #[inline(always)]
    fn all_lt(self, bound: f64) -> bool {
        self < bound
    }
    #[inline(always)]
    fn exp2_from_bits(self, offset: i64) -> Self {
        f64::from_bits(((self.to_bits() as i64).wrapping_add(offset) << 52) as u64)
    }
}

#[cfg(target_arch = "x86_64")]
pub use avx::{Avx2, F64x4};

#[cfg(target_arch = "x86_64")]
mod avx {
    //! Four doubles in an AVX2 register. An `F64x4` is made only with an [`Avx2`] token, which
    //! exists only where the CPU has AVX2, so every operation on one may use AVX2 instructions.
    //! They are fast only inlined into a function compiled with
    //! `#[target_feature(enable = "avx2")]` (elsewhere each is a call).

    use super::Lanes;
    use std::arch::x86_64::*;
    use std::ops::{Add, Div, Mul, Neg, Sub};

    /// That this CPU has AVX2 (made by [`Avx2::detect`] alone).
    #[derive(Clone, Copy, Debug)]
    pub struct Avx2(());

    impl Avx2 {
        /// The token, where the CPU has AVX2 (the check is cached by the standard library).
        #[inline(always)]
        pub fn detect() -> Option<Avx2> {
            std::arch::is_x86_feature_detected!("avx2").then_some(Avx2(()))
        }
    }

    /// Four doubles in an AVX2 register, made only with an [`Avx2`] token.
    #[derive(Clone, Copy)]
    pub struct F64x4(__m256d);

    macro_rules! binary {
        ($trait:ident, $method:ident, $intrinsic:ident) => {
            impl $trait for F64x4 {
                type Output = F64x4;
                #[inline(always)]
                fn $method(self, rhs: F64x4) -> F64x4 {
                    // SAFETY: an F64x4 exists, so the CPU has AVX2 (module docs).
                    F64x4(unsafe { $intrinsic(self.0, rhs.0) })
                }
            }
        };
    }
    binary!(Add, add, _mm256_add_pd);
    binary!(Sub, sub, _mm256_sub_pd);
    binary!(Mul, mul, _mm256_mul_pd);
    binary!(Div, div, _mm256_div_pd);

    impl Neg for F64x4 {
        type Output = F64x4;
        #[inline(always)]
        fn neg(self) -> F64x4 {
            // SAFETY: as in `binary!`. The sign bit flipped, as wide's f64x2 does it.
            F64x4(unsafe { _mm256_xor_pd(self.0, _mm256_set1_pd(-0.0)) })
        }
    }

    impl Lanes<4> for F64x4 {
        type Token = Avx2;
        #[inline(always)]
        fn token(self) -> Avx2 {
            Avx2(())
        }
        #[inline(always)]
        fn splat(_: Avx2, x: f64) -> Self {
            // SAFETY: the token says the CPU has AVX2.
            F64x4(unsafe { _mm256_set1_pd(x) })
        }
        #[inline(always)]
        fn from_array(_: Avx2, a: [f64; 4]) -> Self {
            // SAFETY: as in `splat`; the load reads the four doubles of `a`.
            F64x4(unsafe { _mm256_loadu_pd(a.as_ptr()) })
        }
        #[inline(always)]
        fn to_array(self) -> [f64; 4] {
            let mut a = [0.0; 4];
            // SAFETY: as in `binary!`; the store writes the four doubles of `a`.
            unsafe { _mm256_storeu_pd(a.as_mut_ptr(), self.0) };
            a
        }
        #[inline(always)]
        fn abs(self) -> Self {
            // SAFETY: as in `binary!`.
            F64x4(unsafe { _mm256_andnot_pd(_mm256_set1_pd(-0.0), self.0) })
        }
        #[inline(always)]
        fn copysign(self, sign: Self) -> Self {
            // SAFETY: as in `binary!`.
            unsafe {
                let m = _mm256_set1_pd(-0.0);
                F64x4(_mm256_or_pd(
                    _mm256_and_pd(m, sign.0),
                    _mm256_andnot_pd(m, self.0),
                ))
            }
        }
        #[inline(always)]
        fn fast_max(self, rhs: Self) -> Self {
            // SAFETY: as in `binary!`.
            F64x4(unsafe { _mm256_max_pd(self.0, rhs.0) })
        }
        #[inline(always)]
        fn all_lt(self, bound: f64) -> bool {
            // SAFETY: as in `binary!`. Ordered, non-signalling <: a NaN lane is not below.
            unsafe {
                let lt = _mm256_cmp_pd::<_CMP_LT_OQ>(self.0, _mm256_set1_pd(bound));
                _mm256_movemask_pd(lt) == 0b1111
            }
        }
        #[inline(always)]
        fn exp2_from_bits(self, offset: i64) -> Self {
            // SAFETY: as in `binary!` (AVX2 for the 64-bit integer lanes).
            unsafe {
                let k = _mm256_add_epi64(_mm256_castpd_si256(self.0), _mm256_set1_epi64x(offset));
                F64x4(_mm256_castsi256_pd(_mm256_slli_epi64::<52>(k)))
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fastmath::{tanh_factor, tanh_scaled_abs};

    /// Four lanes in AVX2 give the bits of two and two in SSE2, edge cases included (NaN, ±0,
    /// ±∞, huge and tiny), for tanh and each operation the kernels use.
    #[test]
    #[cfg(target_arch = "x86_64")]
    fn avx2_lanes_give_the_bits_of_sse2_lanes() {
        let Some(t) = Avx2::detect() else {
            return; // nothing to compare on this CPU
        };
        let xs = [
            0.0,
            -0.0,
            f64::NAN,
            -f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            1e300,
            -1e-310,
            0.004_999,
            -0.37,
            19.99,
            -20.01,
        ];
        let ys = [
            3.0,
            -0.0,
            0.5,
            f64::NAN,
            -2.0,
            1e-300,
            0.0,
            7.0,
            -0.005,
            1.0,
            -1e10,
            0.25,
        ];
        let c = tanh_factor(1.0 / 0.005);
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        for (x, y) in xs.chunks_exact(4).zip(ys.chunks_exact(4)) {
            let (x4, y4) = (
                F64x4::from_array(t, x.try_into().unwrap()),
                F64x4::from_array(t, y.try_into().unwrap()),
            );
            let two = |v: &[f64], k: usize| f64x2::new([v[k], v[k + 1]]);
            let pairs = |f: &dyn Fn(f64x2, f64x2) -> f64x2| {
                let (a, b) = (f(two(x, 0), two(y, 0)), f(two(x, 2), two(y, 2)));
                [a.to_array(), b.to_array()].concat()
            };
            let c2 = f64x2::splat(c);
            let cases: [(&str, [f64; 4], Vec<f64>); 9] = [
                ("add", (x4 + y4).to_array(), pairs(&|a, b| a + b)),
                ("sub", (x4 - y4).to_array(), pairs(&|a, b| a - b)),
                ("mul", (x4 * y4).to_array(), pairs(&|a, b| a * b)),
                ("div", (x4 / y4).to_array(), pairs(&|a, b| a / b)),
                ("neg", (-x4).to_array(), pairs(&|a, _| -a)),
                (
                    "abs",
                    Lanes::abs(x4).to_array(),
                    pairs(&|a, _| Lanes::abs(a)),
                ),
                (
                    "copysign",
                    Lanes::copysign(x4, y4).to_array(),
                    pairs(&|a, b| Lanes::copysign(a, b)),
                ),
                (
                    "fast_max",
                    x4.fast_max(y4).to_array(),
                    pairs(&|a, b| Lanes::fast_max(a, b)),
                ),
                (
                    "tanh",
                    tanh_scaled_abs(x4, F64x4::splat(t, c)).to_array(),
                    pairs(&|a, _| tanh_scaled_abs(a, c2)),
                ),
            ];
            for (what, four, twos) in cases {
                assert_eq!(bits(&four), bits(&twos), "{what} of {x:?}, {y:?}");
            }
            assert_eq!(
                Lanes::all_lt(Lanes::abs(x4), 0.005),
                x.iter().all(|v| v.abs() < 0.005)
            );
        }
    }
}
