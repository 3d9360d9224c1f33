//! The lane types of the SIMD batch kinematics: one trait, [`Lanes`], over `f64` (one lane, the
//! portable code) and, on x86-64, `__m128d` (SSE2, 2 lanes) and `__m256d` (AVX2, 4 lanes)
//! written with `std::arch` intrinsics.
//!
//! The math (`simd_math.rs`) and the kernels (`simd_ik.rs`, `simd_ups.rs`) are written once over
//! [`Lanes`]; each operation is an IEEE operation with one rounding (no fused multiply-add), so
//! the three types give the same bits for the same inputs. Masks are lanes of all-ones or
//! all-zero bits (`bool` for `f64`).
//!
//! Soundness: the x86 types call SSE2/AVX2 intrinsics from `#[inline(always)]` methods. SSE2 is
//! part of the x86-64 baseline; [`F64x4`] values are made only inside functions compiled with
//! `#[target_feature(enable = "avx2")]` that their callers enter after
//! `is_x86_feature_detected!("avx2")` (`simd_ik.rs`), and the types are private to the crate.

use std::ops::{Add, Div, Mul, Neg, Sub};

/// Which copy of the batch-IK kernel runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, strum::IntoStaticStr, strum::VariantArray)]
#[strum(serialize_all = "snake_case")]
pub enum SimdLevel {
    /// No lanes: the scalar IK ([`solve_leg`](super::solve_leg) per leg) pose by pose (the reference).
    Scalar,
    /// The target's baseline: SSE2 intrinsics, 2 poses per instruction, on x86-64; the lane
    /// loops vectorised by the compiler elsewhere (NEON on aarch64, 2 lanes).
    Baseline,
    /// AVX2 intrinsics, 4 poses per instruction (x86-64).
    Avx2,
    /// The lane loops compiled for AVX-512F, vectorised by the compiler 8 poses per instruction
    /// (x86-64).
    Avx512,
}

impl SimdLevel {
    /// Stable snake-case name.
    pub fn name(self) -> &'static str {
        self.into()
    }

    /// The fastest level this CPU runs (AVX-512F, else AVX2, else the baseline kernel).
    pub fn detected() -> SimdLevel {
        use std::sync::OnceLock;
        static DETECTED: OnceLock<SimdLevel> = OnceLock::new();
        *DETECTED.get_or_init(|| {
            [SimdLevel::Avx512, SimdLevel::Avx2]
                .into_iter()
                .find(|level| level.is_available())
                .unwrap_or(SimdLevel::Baseline)
        })
    }

    /// True when this CPU can run the level.
    pub fn is_available(self) -> bool {
        match self {
            SimdLevel::Scalar | SimdLevel::Baseline => true,
            #[cfg(target_arch = "x86_64")]
            SimdLevel::Avx2 => std::arch::is_x86_feature_detected!("avx2"),
            #[cfg(target_arch = "x86_64")]
            SimdLevel::Avx512 => std::arch::is_x86_feature_detected!("avx512f"),
            #[cfg(not(target_arch = "x86_64"))]
            SimdLevel::Avx2 | SimdLevel::Avx512 => false,
        }
    }
}

/// A vector of `WIDTH` double-precision lanes and its lane-wise operations.
pub(crate) trait Lanes:
    Copy + Add<Output = Self> + Sub<Output = Self> + Mul<Output = Self> + Div<Output = Self> + Neg<Output = Self>
{
    /// Per-lane truth values.
    type Mask: Copy;
    /// Lanes per vector.
    const WIDTH: usize;
    /// Every lane `value`.
    fn splat(value: f64) -> Self;
    /// The first `WIDTH` values of `values`.
    ///
    /// # Panics
    /// If `values` is shorter than `WIDTH`.
    fn load(values: &[f64]) -> Self;
    /// The lanes into the first `WIDTH` values of `out`.
    ///
    /// # Panics
    /// If `out` is shorter than `WIDTH`.
    fn store(self, out: &mut [f64]);
    /// `√x`, correctly rounded.
    fn sqrt(self) -> Self;
    /// `|x|`.
    fn abs(self) -> Self;
    /// `self < other` (false when either is NaN).
    fn lt(self, other: Self) -> Self::Mask;
    /// `self <= other` (false when either is NaN).
    fn le(self, other: Self) -> Self::Mask;
    /// `self == other` (false when either is NaN).
    fn eq(self, other: Self) -> Self::Mask;
    /// `self` or `other` is NaN.
    fn either_nan(self, other: Self) -> Self::Mask;
    /// The sign bit of `self` is set (−0, negative numbers, NaN with the bit).
    fn sign_negative(self) -> Self::Mask;
    /// `|self|` with the sign bit of `sign`.
    fn copysign(self, sign: Self) -> Self;
    /// The lanes' high 32-bit words compared as integers: `high(self) > high(other) + offset`,
    /// for non-negative `self` and `other` (their words below 2³¹) and `0 ≤ offset < 2³¹`.
    fn high_word_greater(self, other: Self, offset: u32) -> Self::Mask;
    /// Bit 0 of the mantissa (`bits & 1 == 1`).
    fn low_bit_set(self) -> Self::Mask;
    /// Bit 1 of the mantissa moved to the sign bit, every other bit clear (`(bits & 2) << 62`).
    fn bit_one_as_sign(self) -> Self;
    /// `self` with its sign bit flipped where `sign` has its sign bit set (`sign`'s other bits
    /// clear).
    fn flip_sign(self, sign: Self) -> Self;
    /// `a` where `mask`, else `b`.
    fn select(mask: Self::Mask, a: Self, b: Self) -> Self;
    /// Lane-wise `a && b`.
    fn and(a: Self::Mask, b: Self::Mask) -> Self::Mask;
    /// Lane-wise `a || b`.
    fn or(a: Self::Mask, b: Self::Mask) -> Self::Mask;
    /// Lane-wise `!a`.
    fn not(a: Self::Mask) -> Self::Mask;
}

/// `(bits & 2) << 62` of `x` as an `f64` (the sign bit alone, or `+0.0`).
#[inline(always)]
fn bit_one_to_sign(x: f64) -> f64 {
    f64::from_bits((x.to_bits() & 2) << 62)
}

impl Lanes for f64 {
    type Mask = bool;
    const WIDTH: usize = 1;

    #[inline(always)]
    fn splat(value: f64) -> Self {
        value
    }
    #[inline(always)]
    fn load(values: &[f64]) -> Self {
        values[0]
    }
    #[inline(always)]
    fn store(self, out: &mut [f64]) {
        out[0] = self;
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        f64::sqrt(self)
    }
    #[inline(always)]
    fn abs(self) -> Self {
        f64::abs(self)
    }
    #[inline(always)]
    fn lt(self, other: Self) -> bool {
        self < other
    }
    #[inline(always)]
    fn le(self, other: Self) -> bool {
        self <= other
    }
    #[inline(always)]
    fn eq(self, other: Self) -> bool {
        self == other
    }
    #[inline(always)]
    fn either_nan(self, other: Self) -> bool {
        self.is_nan() || other.is_nan()
    }
    #[inline(always)]
    fn sign_negative(self) -> bool {
        self.is_sign_negative()
    }
    #[inline(always)]
    fn copysign(self, sign: Self) -> Self {
        f64::copysign(self, sign)
    }
    #[inline(always)]
    fn high_word_greater(self, other: Self, offset: u32) -> bool {
        let high = |v: f64| (v.to_bits() >> 32) as i64;
        high(self) > high(other) + i64::from(offset)
    }
    #[inline(always)]
    fn low_bit_set(self) -> bool {
        self.to_bits() & 1 == 1
    }
    #[inline(always)]
    fn bit_one_as_sign(self) -> Self {
        bit_one_to_sign(self)
    }
    #[inline(always)]
    fn flip_sign(self, sign: Self) -> Self {
        f64::from_bits(self.to_bits() ^ sign.to_bits())
    }
    #[inline(always)]
    fn select(mask: bool, a: Self, b: Self) -> Self {
        if mask {
            a
        } else {
            b
        }
    }
    #[inline(always)]
    fn and(a: bool, b: bool) -> bool {
        a && b
    }
    #[inline(always)]
    fn or(a: bool, b: bool) -> bool {
        a || b
    }
    #[inline(always)]
    fn not(a: bool) -> bool {
        !a
    }
}

#[cfg(target_arch = "x86_64")]
pub(crate) use x86::{F64x2, F64x4};

#[cfg(target_arch = "x86_64")]
mod x86 {
    use std::arch::x86_64::*;
    use std::ops::{Add, Div, Mul, Neg, Sub};

    use super::Lanes;

    /// Two lanes in an SSE2 register.
    #[derive(Clone, Copy)]
    pub(crate) struct F64x2(__m128d);

    /// Four lanes in an AVX register (AVX2 for the integer operations).
    #[derive(Clone, Copy)]
    pub(crate) struct F64x4(__m256d);

    /// One binary operator of a lane type from its intrinsic.
    macro_rules! binary {
        ($type:ident, $trait:ident, $method:ident, $intrinsic:ident) => {
            impl $trait for $type {
                type Output = Self;
                #[inline(always)]
                fn $method(self, other: Self) -> Self {
                    // SAFETY: see the module docs (the CPU has the type's instruction set).
                    $type(unsafe { $intrinsic(self.0, other.0) })
                }
            }
        };
    }

    /// The arithmetic operators of a lane type from its intrinsics.
    macro_rules! arithmetic {
        ($type:ident, $add:ident, $sub:ident, $mul:ident, $div:ident, $xor:ident, $set1:ident) => {
            binary!($type, Add, add, $add);
            binary!($type, Sub, sub, $sub);
            binary!($type, Mul, mul, $mul);
            binary!($type, Div, div, $div);
            impl Neg for $type {
                type Output = Self;
                #[inline(always)]
                fn neg(self) -> Self {
                    // SAFETY: as above. Negation flips the sign bit, as `-x` on an f64.
                    $type(unsafe { $xor(self.0, $set1(-0.0)) })
                }
            }
        };
    }

    arithmetic!(F64x2, _mm_add_pd, _mm_sub_pd, _mm_mul_pd, _mm_div_pd, _mm_xor_pd, _mm_set1_pd);
    arithmetic!(
        F64x4,
        _mm256_add_pd,
        _mm256_sub_pd,
        _mm256_mul_pd,
        _mm256_div_pd,
        _mm256_xor_pd,
        _mm256_set1_pd
    );

    /// The methods of [`Lanes`] whose intrinsics differ between the two types only in name.
    macro_rules! shared_methods {
        ($type:ident, $width:literal, $set1:ident, $loadu:ident,
         $storeu:ident, $sqrt:ident, $andnot:ident, $and:ident, $or:ident, $xor:ident, $to_integer:ident,
         $to_vector:ident, $and_integer:ident, $set1_integer:ident, $sub_integer:ident, $zero_integer:ident,
         $shift_left:ident) => {
            #[inline(always)]
            fn splat(value: f64) -> Self {
                $type(unsafe { $set1(value) })
            }
            #[inline(always)]
            fn load(values: &[f64]) -> Self {
                let values = &values[..$width];
                $type(unsafe { $loadu(values.as_ptr()) })
            }
            #[inline(always)]
            fn store(self, out: &mut [f64]) {
                let out = &mut out[..$width];
                unsafe { $storeu(out.as_mut_ptr(), self.0) }
            }
            #[inline(always)]
            fn sqrt(self) -> Self {
                $type(unsafe { $sqrt(self.0) })
            }
            #[inline(always)]
            fn abs(self) -> Self {
                $type(unsafe { $andnot($set1(-0.0), self.0) })
            }
            #[inline(always)]
            fn copysign(self, sign: Self) -> Self {
                $type(unsafe {
                    let sign_bit = $set1(-0.0);
                    $or($andnot(sign_bit, self.0), $and(sign_bit, sign.0))
                })
            }
            #[inline(always)]
            fn flip_sign(self, sign: Self) -> Self {
                $type(unsafe { $xor(self.0, sign.0) })
            }
            #[inline(always)]
            fn and(a: Self, b: Self) -> Self {
                $type(unsafe { $and(a.0, b.0) })
            }
            #[inline(always)]
            fn or(a: Self, b: Self) -> Self {
                $type(unsafe { $or(a.0, b.0) })
            }
            #[inline(always)]
            fn low_bit_set(self) -> Self {
                // 0 − (bits & 1): all ones where the bit is set.
                $type(unsafe {
                    let bit = $and_integer($to_integer(self.0), $set1_integer(1));
                    $to_vector($sub_integer($zero_integer(), bit))
                })
            }
            #[inline(always)]
            fn bit_one_as_sign(self) -> Self {
                $type(unsafe {
                    let bit = $and_integer($to_integer(self.0), $set1_integer(2));
                    $to_vector($shift_left::<62>(bit))
                })
            }
        };
    }

    // SAFETY (every `unsafe` block of the two impls): SSE2 is in the x86-64 baseline; `F64x4` is
    // used only where AVX2 was detected (module docs). Loads and stores are unaligned and check
    // the slice length first.
    impl Lanes for F64x2 {
        type Mask = F64x2;
        const WIDTH: usize = 2;

        shared_methods!(
            F64x2,
            2,
            _mm_set1_pd,
            _mm_loadu_pd,
            _mm_storeu_pd,
            _mm_sqrt_pd,
            _mm_andnot_pd,
            _mm_and_pd,
            _mm_or_pd,
            _mm_xor_pd,
            _mm_castpd_si128,
            _mm_castsi128_pd,
            _mm_and_si128,
            _mm_set1_epi64x,
            _mm_sub_epi64,
            _mm_setzero_si128,
            _mm_slli_epi64
        );

        #[inline(always)]
        fn lt(self, other: Self) -> Self {
            F64x2(unsafe { _mm_cmplt_pd(self.0, other.0) })
        }
        #[inline(always)]
        fn le(self, other: Self) -> Self {
            F64x2(unsafe { _mm_cmple_pd(self.0, other.0) })
        }
        #[inline(always)]
        fn eq(self, other: Self) -> Self {
            F64x2(unsafe { _mm_cmpeq_pd(self.0, other.0) })
        }
        #[inline(always)]
        fn either_nan(self, other: Self) -> Self {
            F64x2(unsafe { _mm_cmpunord_pd(self.0, other.0) })
        }
        #[inline(always)]
        fn sign_negative(self) -> Self {
            // The sign bit spread over each 32-bit half, then the high half copied to both.
            F64x2(unsafe {
                let spread = _mm_srai_epi32::<31>(_mm_castpd_si128(self.0));
                _mm_castsi128_pd(_mm_shuffle_epi32::<0b11_11_01_01>(spread))
            })
        }
        #[inline(always)]
        fn high_word_greater(self, other: Self, offset: u32) -> Self {
            // SSE2 has no 64-bit compare: both high words (below 2³¹) to doubles, exactly.
            F64x2(unsafe {
                let high =
                    |v: __m128d| _mm_cvtepi32_pd(_mm_shuffle_epi32::<0b11_01_11_01>(_mm_castpd_si128(v)));
                _mm_cmpgt_pd(high(self.0), _mm_add_pd(high(other.0), _mm_set1_pd(f64::from(offset))))
            })
        }
        #[inline(always)]
        fn select(mask: Self, a: Self, b: Self) -> Self {
            // SSE2 has no blend: (mask & a) | (!mask & b).
            F64x2(unsafe { _mm_or_pd(_mm_and_pd(mask.0, a.0), _mm_andnot_pd(mask.0, b.0)) })
        }
        #[inline(always)]
        fn not(a: Self) -> Self {
            F64x2(unsafe { _mm_xor_pd(a.0, _mm_castsi128_pd(_mm_set1_epi64x(-1))) })
        }
    }

    impl Lanes for F64x4 {
        type Mask = F64x4;
        const WIDTH: usize = 4;

        shared_methods!(
            F64x4,
            4,
            _mm256_set1_pd,
            _mm256_loadu_pd,
            _mm256_storeu_pd,
            _mm256_sqrt_pd,
            _mm256_andnot_pd,
            _mm256_and_pd,
            _mm256_or_pd,
            _mm256_xor_pd,
            _mm256_castpd_si256,
            _mm256_castsi256_pd,
            _mm256_and_si256,
            _mm256_set1_epi64x,
            _mm256_sub_epi64,
            _mm256_setzero_si256,
            _mm256_slli_epi64
        );

        #[inline(always)]
        fn lt(self, other: Self) -> Self {
            F64x4(unsafe { _mm256_cmp_pd::<_CMP_LT_OQ>(self.0, other.0) })
        }
        #[inline(always)]
        fn le(self, other: Self) -> Self {
            F64x4(unsafe { _mm256_cmp_pd::<_CMP_LE_OQ>(self.0, other.0) })
        }
        #[inline(always)]
        fn eq(self, other: Self) -> Self {
            F64x4(unsafe { _mm256_cmp_pd::<_CMP_EQ_OQ>(self.0, other.0) })
        }
        #[inline(always)]
        fn either_nan(self, other: Self) -> Self {
            F64x4(unsafe { _mm256_cmp_pd::<_CMP_UNORD_Q>(self.0, other.0) })
        }
        #[inline(always)]
        fn sign_negative(self) -> Self {
            F64x4(unsafe {
                _mm256_castsi256_pd(_mm256_cmpgt_epi64(_mm256_setzero_si256(), _mm256_castpd_si256(self.0)))
            })
        }
        #[inline(always)]
        fn high_word_greater(self, other: Self, offset: u32) -> Self {
            F64x4(unsafe {
                let high = |v: __m256d| _mm256_srli_epi64::<32>(_mm256_castpd_si256(v));
                let bound = _mm256_add_epi64(high(other.0), _mm256_set1_epi64x(i64::from(offset)));
                _mm256_castsi256_pd(_mm256_cmpgt_epi64(high(self.0), bound))
            })
        }
        #[inline(always)]
        fn select(mask: Self, a: Self, b: Self) -> Self {
            F64x4(unsafe { _mm256_blendv_pd(b.0, a.0, mask.0) })
        }
        #[inline(always)]
        fn not(a: Self) -> Self {
            F64x4(unsafe { _mm256_xor_pd(a.0, _mm256_castsi256_pd(_mm256_set1_epi64x(-1))) })
        }
    }
}
