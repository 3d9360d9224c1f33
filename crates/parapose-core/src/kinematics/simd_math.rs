//! Branch-free double-precision `atan2` and `sin_cos` written lane by lane, for the SIMD batch IK.
//!
//! Each function is straight-line code (every reduction computed, the right one selected), so a
//! loop of it over a lane array compiles to vector instructions: the kernels of `simd_ik.rs`
//! call it in `for lane in 0..LANES` loops inside functions compiled for SSE2, AVX2 and AVX-512.
//! No `mul_add` is used, so every instruction set rounds the same operations the same way: the
//! results are bit-identical whichever kernel runs (tested).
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
    let (ax, ay) = (x.abs(), y.abs());
    // t = |y/x| ∈ [0, ∞]; 0/0 and ∞/∞ take libm's values (atan2(±0, ±0), atan2(±∞, ±∞)).
    let both_zero = ax == 0.0 && ay == 0.0;
    let both_infinite = ax == f64::INFINITY && ay == f64::INFINITY;
    let ratio = ay / ax;
    let t = if both_zero {
        0.0
    } else if both_infinite {
        1.0
    } else {
        ratio
    };
    // fdlibm returns π/2 outright for x = ±0, y = ±∞ and |y/x| > 2⁶⁴ (compared on the high words).
    // (As i64: both are below 2³², and AVX2 compares signed 64-bit lanes only.)
    let high_word = |v: f64| (v.to_bits() >> 32) as i64;
    let vertical = !both_zero
        && !both_infinite
        && (ax == 0.0 || ay == f64::INFINITY || high_word(ay) > high_word(ax) + (64 << 20));
    let z = atan_non_negative(t);
    // fdlibm: x < 0 gives π − (z − π_lo); the sign of y is the sign of the result (a − b = −(b − a)
    // exactly, so the y < 0 branch `(z − π_lo) − π` is its negation).
    let z = if x.is_sign_negative() { PI - (z - PI_LO) } else { z };
    let z = if vertical { ATAN_HI[3] } else { z };
    // NaN in, NaN out (the selects above could have replaced it).
    if x.is_nan() || y.is_nan() {
        x + y
    } else {
        z.copysign(y)
    }
}

/// `atan(t)` for `t ≥ 0` (or NaN), fdlibm's reductions selected without branches.
#[inline(always)]
fn atan_non_negative(t: f64) -> f64 {
    // Reduction k: atan(t) = atan(k-th point) + atan(reduced); k = −1 is no reduction.
    let (numerator, denominator, hi, lo) = if t < 0.4375 {
        (t, 1.0, 0.0, 0.0)
    } else if t < 0.6875 {
        (2.0 * t - 1.0, 2.0 + t, ATAN_HI[0], ATAN_LO[0])
    } else if t < 1.1875 {
        (t - 1.0, t + 1.0, ATAN_HI[1], ATAN_LO[1])
    } else if t < 2.4375 {
        (t - 1.5, 1.0 + 1.5 * t, ATAN_HI[2], ATAN_LO[2])
    } else {
        (-1.0, t, ATAN_HI[3], ATAN_LO[3])
    };
    let x = numerator / denominator;
    let z = x * x;
    let w = z * z;
    let s1 = z * (AT[0] + w * (AT[2] + w * (AT[4] + w * (AT[6] + w * (AT[8] + w * AT[10])))));
    let s2 = w * (AT[1] + w * (AT[3] + w * (AT[5] + w * (AT[7] + w * AT[9]))));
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

/// `(sin x, cos x)` for `|x| ≤ SIN_COS_MAX_ABS_RAD`, branch-free (see the module docs).
#[inline(always)]
pub fn sin_cos(x: f64) -> (f64, f64) {
    // n = round(x / (π/2)), also kept as an integer in the low mantissa bits of `shifted`.
    let shifted = x * INV_PIO2 + TO_INT;
    let n = shifted - TO_INT;
    let quadrant = shifted.to_bits() & 3;
    // x − n π/2 as hi + lo: n·PIO2_1 is exact and so is x − n·PIO2_1 (Sterbenz); the next two
    // parts are subtracted with their rounding errors kept (TwoSum), then the 53-bit tail.
    let t = x - n * PIO2_1;
    let (r, error_2) = two_sum(t, -(n * PIO2_2));
    let (r, error_3) = two_sum(r, -(n * PIO2_3));
    let tail = (error_2 + error_3) - n * PIO2_3T;
    let hi = r + tail;
    let lo = (r - hi) + tail;
    let (s, c) = (kernel_sin(hi, lo), kernel_cos(hi, lo));
    let (s, c) = if quadrant & 1 == 1 { (c, -s) } else { (s, c) };
    if quadrant & 2 == 2 {
        (-s, -c)
    } else {
        (s, c)
    }
}

/// `(a + b` rounded, its rounding error`)`: `a + b` equals their sum exactly (Knuth's TwoSum).
#[inline(always)]
fn two_sum(a: f64, b: f64) -> (f64, f64) {
    let sum = a + b;
    let b_part = sum - a;
    (sum, (a - (sum - b_part)) + (b - b_part))
}

/// fdlibm `__kernel_sin(x, y, 1)` on `|x| ≤ π/4` with tail `y`.
#[inline(always)]
fn kernel_sin(x: f64, y: f64) -> f64 {
    let z = x * x;
    let w = z * z;
    let r = S[1] + z * (S[2] + z * S[3]) + z * w * (S[4] + z * S[5]);
    let v = z * x;
    x - ((z * (0.5 * y - v * r) - y) - v * S[0])
}

/// fdlibm `__kernel_cos(x, y)` on `|x| ≤ π/4` with tail `y`.
#[inline(always)]
fn kernel_cos(x: f64, y: f64) -> f64 {
    let z = x * x;
    let w = z * z;
    let r = z * (C[0] + z * (C[1] + z * C[2])) + w * w * (C[3] + z * (C[4] + z * C[5]));
    let hz = 0.5 * z;
    let w = 1.0 - hz;
    w + (((1.0 - w) - hz) + (z * r - x * y))
}
