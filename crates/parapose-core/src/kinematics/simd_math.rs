//! Branch-free double-precision `atan2` and `sin_cos` over the lanes of a vector, for the SIMD
//! batch IK.
//!
//! Each function is straight-line code (every reduction computed, the right one selected), written
//! once over [`Lanes`]: `f64` (the scalar [`atan2`] and [`sin_cos`], and the lane loops that the
//! compiler vectorises), SSE2 `__m128d` and AVX2 `__m256d` (intrinsics). No fused multiply-add is
//! used, so every instruction set rounds the same operations the same way: the results are
//! bit-identical whichever kernel runs (tested for each, [`map_slices`]).
//!
//! Accuracy (tested in `tests/simd_kinematics.rs` against `libm`, Rust's port of musl/fdlibm, and
//! against the platform's `f64::atan2`/`sin_cos`):
//!
//! - [`atan2`] is fdlibm's `atan2`/`atan` with its branches turned into selects: the same
//!   reductions (breakpoints 7/16, 11/16, 19/16, 39/16), the same degree-11 odd polynomial and the
//!   same `atan(k/2)` hi/lo table, one division `|y|/|x|`. Measured equal to `libm::atan2` bit for
//!   bit over the tested inputs (0 ulp), hence < 1 ulp from the true value (fdlibm's bound);
//!   the special values (±0, ±∞, NaN) give `libm`'s results.
//! - [`sin_cos`] is fdlibm's `__rem_pio2` medium case with all its Cody–Waite parts always
//!   subtracted, each rounding error kept (π/2 to 150 bits: no cancellation loss for
//!   `|x| ≤ SIN_COS_MAX_ABS_RAD`), and fdlibm's
//!   `__kernel_sin`/`__kernel_cos` on the reduced `hi + lo`; ≤ 1 ulp from `libm::sin`/`cos`
//!   (fdlibm's kernels are < 1 ulp from the true value). Beyond [`SIN_COS_MAX_ABS_RAD`] the
//!   reduction is not exact: callers route such inputs to the scalar path.

use std::f64::consts::{FRAC_2_PI, FRAC_PI_2, FRAC_PI_4, PI};

#[cfg(target_arch = "x86_64")]
use super::simd_lanes::{F64x2, F64x4};
use super::simd_lanes::{Lanes, SimdLevel};

/// `|x|` up to which [`sin_cos`] reduces exactly, rad (2²⁰: the quotient `x / (π/2)` times the
/// 31-bit first part of π/2 stays exact).
pub const SIN_COS_MAX_ABS_RAD: f64 = 1_048_576.0;

/// `atan(0.5)`, `atan(1)`, `atan(1.5)`, `atan(∞)` high parts (fdlibm `atanhi`; the second and
/// fourth are π/4 and π/2 rounded, bit for bit).
const ATAN_HI: [f64; 4] = [4.636_476_090_008_061e-1, FRAC_PI_4, 9.827_937_232_473_29e-1, FRAC_PI_2];
/// The low parts (fdlibm `atanlo`).
const ATAN_LO: [f64; 4] = [
    2.269_877_745_296_168_7e-17,
    3.061_616_997_868_383e-17,
    1.390_331_103_123_099_8e-17,
    6.123_233_995_736_766e-17,
];
/// fdlibm `aT`: `atan(x) ≈ x − x·Σ AT[i] x^(2i+2)` on `|x| ≤ 7/16`.
const AT: [f64; 11] = [
    3.333_333_333_333_293e-1,
    -1.999_999_999_987_648_3e-1,
    1.428_571_427_250_346_6e-1,
    -1.111_111_040_546_235_6e-1,
    9.090_887_133_436_507e-2,
    -7.691_876_205_044_83e-2,
    6.661_073_137_387_531e-2,
    -5.833_570_133_790_573_5e-2,
    4.976_877_994_615_932_4e-2,
    -3.653_157_274_421_691_6e-2,
    1.628_582_011_536_578_2e-2,
];
/// `π − PI` (fdlibm `pi_lo`).
const PI_LO: f64 = 1.224_646_799_147_353_2e-16;

/// `atan2(y, x)`, rad in `[−π, π]`, branch-free (see the module docs for the error bound).
#[inline(always)]
pub fn atan2(y: f64, x: f64) -> f64 {
    atan2_lanes(y, x)
}

/// [`atan2`] lane by lane.
#[inline(always)]
pub(crate) fn atan2_lanes<V: Lanes>(y: V, x: V) -> V {
    let (ax, ay) = (x.abs(), y.abs());
    // t = |y/x| ∈ [0, ∞]; 0/0 and ∞/∞ take libm's values (atan2(±0, ±0), atan2(±∞, ±∞)).
    let (zero, infinity) = (V::splat(0.0), V::splat(f64::INFINITY));
    let both_zero = V::and(ax.eq(zero), ay.eq(zero));
    let both_infinite = V::and(ax.eq(infinity), ay.eq(infinity));
    let t = V::select(both_zero, zero, V::select(both_infinite, V::splat(1.0), ay / ax));
    // fdlibm returns π/2 outright for x = ±0, y = ±∞ and |y/x| > 2⁶⁴ (compared on the high words).
    let steep = V::or(V::or(ax.eq(zero), ay.eq(infinity)), ay.high_word_greater(ax, 64 << 20));
    let vertical = V::and(V::not(V::or(both_zero, both_infinite)), steep);
    let z = atan_non_negative(t);
    // fdlibm: x < 0 gives π − (z − π_lo); the sign of y is the sign of the result (a − b = −(b − a)
    // exactly, so the y < 0 branch `(z − π_lo) − π` is its negation).
    let z = V::select(x.sign_negative(), V::splat(PI) - (z - V::splat(PI_LO)), z);
    let z = V::select(vertical, V::splat(ATAN_HI[3]), z);
    // NaN in, NaN out (the selects above could have replaced it).
    V::select(x.either_nan(y), x + y, z.copysign(y))
}

/// `atan(t)` for `t ≥ 0` (or NaN), fdlibm's reductions selected without branches.
#[inline(always)]
fn atan_non_negative<V: Lanes>(t: V) -> V {
    // Reduction k: atan(t) = atan(k-th point) + atan(reduced); none below 7/16. Selected from
    // the last interval down, so that a NaN `t` (every comparison false) takes the last one.
    let one = V::splat(1.0);
    let mut numerator = -one;
    let mut denominator = t;
    let (mut hi, mut lo) = (V::splat(ATAN_HI[3]), V::splat(ATAN_LO[3]));
    let below = t.lt(V::splat(2.4375));
    numerator = V::select(below, t - V::splat(1.5), numerator);
    denominator = V::select(below, one + V::splat(1.5) * t, denominator);
    (hi, lo) = (V::select(below, V::splat(ATAN_HI[2]), hi), V::select(below, V::splat(ATAN_LO[2]), lo));
    let below = t.lt(V::splat(1.1875));
    numerator = V::select(below, t - one, numerator);
    denominator = V::select(below, t + one, denominator);
    (hi, lo) = (V::select(below, V::splat(ATAN_HI[1]), hi), V::select(below, V::splat(ATAN_LO[1]), lo));
    let below = t.lt(V::splat(0.6875));
    numerator = V::select(below, V::splat(2.0) * t - one, numerator);
    denominator = V::select(below, V::splat(2.0) + t, denominator);
    (hi, lo) = (V::select(below, V::splat(ATAN_HI[0]), hi), V::select(below, V::splat(ATAN_LO[0]), lo));
    let below = t.lt(V::splat(0.4375));
    numerator = V::select(below, t, numerator);
    denominator = V::select(below, one, denominator);
    let zero = V::splat(0.0);
    (hi, lo) = (V::select(below, zero, hi), V::select(below, zero, lo));
    let x = numerator / denominator;
    let z = x * x;
    let w = z * z;
    let at = |i: usize| V::splat(AT[i]);
    let s1 = z * (at(0) + w * (at(2) + w * (at(4) + w * (at(6) + w * (at(8) + w * at(10))))));
    let s2 = w * (at(1) + w * (at(3) + w * (at(5) + w * (at(7) + w * at(9)))));
    // With hi = lo = 0 this is fdlibm's `x − x(s1 + s2)` exactly (negation and ±0 are exact).
    hi - ((x * (s1 + s2) - lo) - x)
}

/// `2/π` (fdlibm `invpio2`, the same bits).
const INV_PIO2: f64 = FRAC_2_PI;
/// `1.5 · 2⁵²`: adding it rounds to an integer kept in the low mantissa bits.
const TO_INT: f64 = 6_755_399_441_055_744.0;
/// π/2 as a 31-bit, two 33-bit parts and a 53-bit tail (fdlibm `pio2_1`, `pio2_2`, `pio2_3`,
/// `pio2_3t`): 150 bits.
const PIO2_1: f64 = 1.570_796_326_734_125_6;
const PIO2_2: f64 = 6.077_100_506_303_966e-11;
const PIO2_3: f64 = 2.022_266_248_711_166_5e-21;
const PIO2_3T: f64 = 8.478_427_660_368_9e-32;

/// fdlibm `__kernel_sin` coefficients.
const S: [f64; 6] = [
    -1.666_666_666_666_663_2e-1,
    8.333_333_333_322_49e-3,
    -1.984_126_982_985_795e-4,
    2.755_731_370_707_006_8e-6,
    -2.505_076_025_340_686_3e-8,
    1.589_690_995_211_55e-10,
];
/// fdlibm `__kernel_cos` coefficients.
const C: [f64; 6] = [
    4.166_666_666_666_66e-2,
    -1.388_888_888_887_411e-3,
    2.480_158_728_947_673e-5,
    -2.755_731_435_139_066_3e-7,
    2.087_572_321_298_175e-9,
    -1.135_964_755_778_819_5e-11,
];

/// A lane function of the math, for [`map_slices`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LaneFunction {
    /// `(atan2(a, b), 0)`.
    Atan2,
    /// `(sin a, cos a)` (`b` unused; `|a| ≤ SIN_COS_MAX_ABS_RAD`).
    SinCos,
}

/// `function` of every pair `(a[i], b[i])` into `(first[i], second[i])`, computed in the vectors
/// of `level` (a level the CPU lacks runs the baseline): the lane math of each kernel, for its
/// accuracy tests. The last partial vector is padded with zeros.
///
/// # Panics
/// If the four slices differ in length.
pub fn map_slices(
    level: SimdLevel,
    function: LaneFunction,
    a: &[f64],
    b: &[f64],
    first: &mut [f64],
    second: &mut [f64],
) {
    let length = a.len();
    assert!(b.len() == length && first.len() == length && second.len() == length, "slice lengths differ");
    match level {
        #[cfg(target_arch = "x86_64")]
        SimdLevel::Avx2 if level.is_available() => {
            // SAFETY: the CPU has AVX2 (checked just above).
            unsafe { map_slices_avx2(function, a, b, first, second) }
        }
        #[cfg(target_arch = "x86_64")]
        SimdLevel::Avx512 if level.is_available() => {
            // SAFETY: the CPU has AVX-512F (checked just above).
            unsafe { map_slices_avx512(function, a, b, first, second) }
        }
        SimdLevel::Scalar => map_in::<f64>(function, a, b, first, second),
        #[cfg(target_arch = "x86_64")]
        _ => map_in::<F64x2>(function, a, b, first, second),
        #[cfg(not(target_arch = "x86_64"))]
        _ => map_in::<f64>(function, a, b, first, second),
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn map_slices_avx2(function: LaneFunction, a: &[f64], b: &[f64], first: &mut [f64], second: &mut [f64]) {
    map_in::<F64x4>(function, a, b, first, second);
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
fn map_slices_avx512(function: LaneFunction, a: &[f64], b: &[f64], first: &mut [f64], second: &mut [f64]) {
    map_in::<f64>(function, a, b, first, second);
}

/// [`map_slices`] in vectors `V`.
#[inline(always)]
fn map_in<V: Lanes>(function: LaneFunction, a: &[f64], b: &[f64], first: &mut [f64], second: &mut [f64]) {
    for start in (0..a.len()).step_by(V::WIDTH) {
        let width = V::WIDTH.min(a.len() - start);
        let mut buffer = [[0.0; 8]; 4];
        buffer[0][..width].copy_from_slice(&a[start..start + width]);
        buffer[1][..width].copy_from_slice(&b[start..start + width]);
        let (x, y) = (V::load(&buffer[0]), V::load(&buffer[1]));
        let (one, two) = match function {
            LaneFunction::Atan2 => (atan2_lanes(x, y), V::splat(0.0)),
            LaneFunction::SinCos => sin_cos_lanes(x),
        };
        one.store(&mut buffer[2]);
        two.store(&mut buffer[3]);
        first[start..start + width].copy_from_slice(&buffer[2][..width]);
        second[start..start + width].copy_from_slice(&buffer[3][..width]);
    }
}

/// `(sin x, cos x)` for `|x| ≤ SIN_COS_MAX_ABS_RAD`, branch-free (see the module docs).
#[inline(always)]
pub fn sin_cos(x: f64) -> (f64, f64) {
    sin_cos_lanes(x)
}

/// [`sin_cos`] lane by lane.
#[inline(always)]
pub(crate) fn sin_cos_lanes<V: Lanes>(x: V) -> (V, V) {
    // n = round(x / (π/2)), also kept as an integer in the low mantissa bits of `shifted`.
    let shifted = x * V::splat(INV_PIO2) + V::splat(TO_INT);
    let n = shifted - V::splat(TO_INT);
    // x − n π/2 as hi + lo: n·PIO2_1 is exact and so is x − n·PIO2_1 (Sterbenz); the next two
    // parts are subtracted with their rounding errors kept (TwoSum), then the 53-bit tail.
    let t = x - n * V::splat(PIO2_1);
    let (r, error_2) = two_sum(t, -(n * V::splat(PIO2_2)));
    let (r, error_3) = two_sum(r, -(n * V::splat(PIO2_3)));
    let tail = (error_2 + error_3) - n * V::splat(PIO2_3T);
    let hi = r + tail;
    let lo = (r - hi) + tail;
    let (s, c) = (kernel_sin(hi, lo), kernel_cos(hi, lo));
    // Quadrant n mod 4: odd ones swap to (c, −s); 2 and 3 negate both.
    let odd = shifted.low_bit_set();
    let (s, c) = (V::select(odd, c, s), V::select(odd, -s, c));
    let negate = shifted.bit_one_as_sign();
    (s.flip_sign(negate), c.flip_sign(negate))
}

/// `(a + b` rounded, its rounding error`)`: `a + b` equals their sum exactly (Knuth's TwoSum).
#[inline(always)]
fn two_sum<V: Lanes>(a: V, b: V) -> (V, V) {
    let sum = a + b;
    let b_part = sum - a;
    (sum, (a - (sum - b_part)) + (b - b_part))
}

/// fdlibm `__kernel_sin(x, y, 1)` on `|x| ≤ π/4` with tail `y`.
#[inline(always)]
fn kernel_sin<V: Lanes>(x: V, y: V) -> V {
    let c = |i: usize| V::splat(S[i]);
    let z = x * x;
    let w = z * z;
    let r = c(1) + z * (c(2) + z * c(3)) + z * w * (c(4) + z * c(5));
    let v = z * x;
    x - ((z * (V::splat(0.5) * y - v * r) - y) - v * c(0))
}

/// fdlibm `__kernel_cos(x, y)` on `|x| ≤ π/4` with tail `y`.
#[inline(always)]
fn kernel_cos<V: Lanes>(x: V, y: V) -> V {
    let c = |i: usize| V::splat(C[i]);
    let z = x * x;
    let w = z * z;
    let r = z * (c(0) + z * (c(1) + z * c(2))) + w * w * (c(3) + z * (c(4) + z * c(5)));
    let hz = V::splat(0.5) * z;
    let one = V::splat(1.0);
    let w = one - hz;
    w + (((one - w) - hz) + (z * r - x * y))
}
