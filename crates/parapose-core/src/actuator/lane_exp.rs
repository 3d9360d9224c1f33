//! `exp` over `N` doubles at once, for the lock-step integration of candidate motors
//! ([`super::lockstep`]): the Stribeck term `exp(−K4 |ω|)` of eq. 3.21, four times per RK4 step.
//!
//! Plain `f64` code over `[f64; N]` with no branch and no table, which the compiler turns into
//! vector instructions (32 lanes: four AVX-512 registers, eight AVX2 ones); the lock-step kernel
//! compiles it once per instruction set and picks one at run time. The multiply-adds are explicit
//! `f64::mul_add` (correctly rounded on every target), so every instruction set gives the same bits.
//!
//! Method (Cody–Waite, as fdlibm's `exp`): `n = round(x / ln 2)` by the `1.5·2⁵²` shifter,
//! `r = (x − n·ln2_hi) − n·ln2_lo` exactly reduced to `|r| ≤ ln 2 / 2 + 2⁻⁴⁰`, `e^r` by its Taylor
//! polynomial of degree 13 (truncation `|r|¹⁴/14! < 4.2·10⁻¹⁸`, below 2⁻⁵⁷) as `(S(r)·r + 1)·r + 1`,
//! the tail `S` of degree 11 by Estrin's scheme (a short dependency chain: the kernel waits on each
//! `exp`), times `2ⁿ` built from the shifter's bits.
//!
//! **Error bound**: at most [`EXP_MAX_ULP`] ulp from the correctly rounded `eˣ` on
//! `[`[`EXP_MIN_X`]`, `[`EXP_MAX_X`]`]` (measured against libm over 2·10⁶ points and the reduction's
//! edges in the tests; the analysis gives < 1.5 ulp: one rounding of the final step, the error of
//! the inner terms scaled by `|r| < 0.35`). Below [`EXP_MIN_X`] the result is `0` (the true value
//! is below `3.3·10⁻³⁰⁸`, an absolute error smaller than the least normal double); above
//! [`EXP_MAX_X`] it is `+∞` (true values from `8.2·10³⁰⁷`); NaN gives NaN.

/// Below this argument [`exp_lanes`] returns 0.
pub const EXP_MIN_X: f64 = -708.0;

/// Above this argument [`exp_lanes`] returns `+∞`.
pub const EXP_MAX_X: f64 = 709.0;

/// The largest error of [`exp_lanes`] in ulp of the result, on `[EXP_MIN_X, EXP_MAX_X]`.
pub const EXP_MAX_ULP: f64 = 1.0;

/// `1.5 · 2⁵²`: adding it rounds to an integer and leaves the integer in the low bits.
const SHIFTER: f64 = 6_755_399_441_055_744.0;
/// `ln 2` split (fdlibm's `ln2HI`, `ln2LO`): the high part has 21 trailing zero bits, so `n·ln2_hi`
/// is exact for `|n| < 2²¹`.
const LN2_HI: f64 = f64::from_bits(0x3fe6_2e42_fee0_0000);
const LN2_LO: f64 = f64::from_bits(0x3dea_39ef_3579_3c76);

/// `1/(k + 2)!` for `k = 0 … 11`: the tail `S(r) = Σ rᵏ/(k + 2)!` of `eʳ = 1 + r + r²·S(r)` (the
/// Taylor polynomial of degree 13).
const TAIL: [f64; 12] = [
    0.5,
    1.0 / 6.0,
    1.0 / 24.0,
    1.0 / 120.0,
    1.0 / 720.0,
    1.0 / 5_040.0,
    1.0 / 40_320.0,
    1.0 / 362_880.0,
    1.0 / 3_628_800.0,
    1.0 / 39_916_800.0,
    1.0 / 479_001_600.0,
    1.0 / 6_227_020_800.0,
];

/// `S(r)` of [`TAIL`] by Estrin's scheme (pairs, then `r²`, `r⁴`, `r⁸`): the same operations as
/// Horner's up to two, a dependency chain of 4 multiply-adds instead of 11, so that the RK4
/// stages, which wait on it, are not held up by the latency of a long Horner chain.
#[inline(always)]
fn tail(r: f64) -> f64 {
    let r2 = r * r;
    let r4 = r2 * r2;
    let r8 = r4 * r4;
    let pair = |k: usize| TAIL[k + 1].mul_add(r, TAIL[k]);
    let q0 = pair(2).mul_add(r2, pair(0));
    let q1 = pair(6).mul_add(r2, pair(4));
    let q2 = pair(10).mul_add(r2, pair(8));
    q2.mul_add(r8, q1.mul_add(r4, q0))
}

/// Cody–Waite reduction of `x` (within `[EXP_MIN_X, EXP_MAX_X]`): the shifted `x / ln 2` (whose low
/// bits are `n`) and `r = x − n ln 2`, `|r| ≤ ln 2 / 2 + 2⁻⁴⁰`; and `expm1(r) = (S(r)·r + 1)·r`.
#[inline(always)]
fn reduce(x: f64) -> (f64, f64, f64) {
    let shifted = x.mul_add(std::f64::consts::LOG2_E, SHIFTER);
    let n = shifted - SHIFTER;
    let r = (-n).mul_add(LN2_LO, (-n).mul_add(LN2_HI, x));
    (shifted, r, tail(r).mul_add(r, 1.0) * r)
}

/// `2ⁿ` from the shifted value of [`reduce`]: its low 12 bits are `n` (two's complement); the
/// exponent field of `2ⁿ` is `n + 1023`, in `[1, 2046]` on the accurate range.
#[inline(always)]
fn power_of_two(shifted: f64) -> f64 {
    f64::from_bits(shifted.to_bits().wrapping_add(1023) << 52)
}

/// `eˣ` of each lane (see the module documentation for the method and the error bound).
#[inline(always)]
pub(crate) fn exp_lanes<const N: usize>(x: &[f64; N]) -> [f64; N] {
    let mut out = [0.0; N];
    for (out, &x) in out.iter_mut().zip(x) {
        *out = exp_one(x);
    }
    out
}

/// One lane of [`exp_lanes`]: straight-line code the compiler vectorises across the lanes. No
/// branch at all (a branch around the polynomial, which is what `if x < EXP_MIN_X { 0.0 } else …`
/// compiles to, keeps the lanes scalar): the argument is clamped into the accurate range (NaN
/// stays NaN) and the lanes outside are replaced by bit masks.
#[inline(always)]
fn exp_one(x: f64) -> f64 {
    let (shifted, _, expm1) = reduce(x.clamp(EXP_MIN_X, EXP_MAX_X));
    let scale = power_of_two(shifted);
    let value = expm1.mul_add(scale, scale).to_bits();
    let below = u64::from(x < EXP_MIN_X).wrapping_neg();
    let above = u64::from(x > EXP_MAX_X).wrapping_neg();
    f64::from_bits((value & !(below | above)) | (f64::INFINITY.to_bits() & above))
}

/// `tanh` of each lane, within [`TANH_MAX_ULP`] ulp of libm's on every finite argument (measured
/// in the tests), exactly `±1` from `|u| ≥ 19.1` (where the correctly rounded value is `±1`), NaN for
/// NaN. Branch-free like [`exp_lanes`], one exponential: `tanh |u| = −m / (2 + m)` with
/// `m = expm1(−2|u|) = 2ⁿ·expm1(r) + (2ⁿ − 1)` in `(−1, 0]` (`|u|` capped at 22, where `m` rounds to
/// `−1`), the sign copied from `u`.
#[inline(always)]
pub(crate) fn tanh_lanes<const N: usize>(u: &[f64; N]) -> [f64; N] {
    let mut out = [0.0; N];
    for (out, &u) in out.iter_mut().zip(u) {
        *out = tanh_one(u);
    }
    out
}

/// The largest error of [`tanh_lanes`] in ulp of the result.
pub const TANH_MAX_ULP: f64 = 4.0;

/// One lane of [`tanh_lanes`].
#[inline(always)]
fn tanh_one(u: f64) -> f64 {
    // |u| beyond 22 changes nothing (the result is 1); NaN stays NaN (the comparison is false).
    let a = u.abs();
    let a = if a > 22.0 { 22.0 } else { a };
    let (shifted, _, expm1) = reduce(-2.0 * a);
    let scale = power_of_two(shifted);
    let m = scale.mul_add(expm1, scale - 1.0);
    (-m / (2.0 + m)).copysign(u)
}

#[cfg(test)]
mod tests {
    use super::*;

    const LANES: usize = 16;
    type Lanes = [f64; LANES];

    /// `|a − b|` in ulp of `b` (the spacing of doubles at `|b|`).
    fn ulp_error(a: f64, b: f64) -> f64 {
        if a == b {
            return 0.0;
        }
        let spacing = f64::from_bits(b.abs().to_bits() + 1) - b.abs();
        (a - b).abs() / spacing
    }

    fn worst_over(points: impl Iterator<Item = f64>) -> (f64, f64) {
        let points: Vec<f64> = points.collect();
        let mut worst = (0.0, 0.0);
        for chunk in points.chunks_exact(LANES) {
            let x: Lanes = chunk.try_into().unwrap();
            for (&x, &value) in x.iter().zip(&exp_lanes(&x)) {
                let error = ulp_error(value, x.exp());
                if error > worst.0 {
                    worst = (error, x);
                }
            }
        }
        worst
    }

    #[test]
    fn within_the_documented_ulp_of_libm_over_the_whole_range() {
        let count = 2_000_000;
        let step = (EXP_MAX_X - EXP_MIN_X) / count as f64;
        let (whole, at) = worst_over((0..count).map(|k| EXP_MIN_X + (k as f64 + 0.37) * step));
        // The arguments of the Stribeck term: −K4 |ω| in [−50, 0], densely.
        let (near, near_at) = worst_over((0..count).map(|k| -50.0 * k as f64 / count as f64));
        eprintln!("exp_lanes: worst {whole} ulp at {at}, on [-50, 0] {near} ulp at {near_at}");
        assert!(whole <= EXP_MAX_ULP, "{whole} ulp at {at}");
        assert!(near <= EXP_MAX_ULP, "{near} ulp at {near_at}");
    }

    #[test]
    fn tanh_within_the_documented_ulp_of_libm() {
        let count = 2_000_000;
        let mut worst = (0.0_f64, 0.0);
        let points: Vec<f64> = (0..count)
            .map(|k| -25.0 + 50.0 * (k as f64 + 0.41) / count as f64)
            .chain((0..count / 4).map(|k| 1e-6 * (k as f64 - count as f64 / 8.0)))
            .chain([0.5, -0.5, f64::from_bits(0.5_f64.to_bits() - 1), 1e-300, 19.1, 22.0, 1e10])
            .collect();
        for chunk in points.chunks(LANES) {
            let mut x = [0.0; LANES];
            x[..chunk.len()].copy_from_slice(chunk);
            for (&x, &value) in x.iter().zip(&tanh_lanes(&x)) {
                let error = ulp_error(value, x.tanh());
                if error > worst.0 {
                    worst = (error, x);
                }
            }
        }
        eprintln!("tanh_lanes: worst {} ulp at {}", worst.0, worst.1);
        assert!(worst.0 <= TANH_MAX_ULP, "{} ulp at {}", worst.0, worst.1);
        let mut special = [0.0; LANES];
        special[..6].copy_from_slice(&[0.0, -0.0, 19.1, -22.0, f64::INFINITY, f64::NAN]);
        let out = tanh_lanes(&special);
        assert_eq!(out[0].to_bits(), 0.0_f64.to_bits());
        assert_eq!(out[1].to_bits(), (-0.0_f64).to_bits());
        assert_eq!(out[2..5], [1.0, -1.0, 1.0]);
        assert!(out[5].is_nan());
    }

    #[test]
    fn edges_of_the_reduction_and_of_the_range() {
        let ln2 = std::f64::consts::LN_2;
        let mut points = vec![0.0, -0.0, 1e-300, -1e-300, 1e-17, -1e-17, 1.0, -1.0, EXP_MIN_X, EXP_MAX_X];
        for n in [-1021, -100, -3, -1, 0, 1, 2, 500, 1022] {
            for offset in [-0.5, 0.5] {
                let x = (n as f64 + offset) * ln2;
                points.extend([x, f64::from_bits(x.to_bits() + 1), f64::from_bits(x.to_bits() - 1)]);
            }
        }
        points.retain(|x| (EXP_MIN_X..=EXP_MAX_X).contains(x));
        while points.len() % LANES != 0 {
            points.push(0.5);
        }
        let (worst, at) = worst_over(points.into_iter());
        assert!(worst <= EXP_MAX_ULP, "{worst} ulp at {at}");
        let mut special = [0.5; LANES];
        special[..8].copy_from_slice(&[
            0.0,
            -0.0,
            -708.5,
            -1e5,
            f64::NEG_INFINITY,
            709.5,
            f64::INFINITY,
            f64::NAN,
        ]);
        let out = exp_lanes(&special);
        assert_eq!(out[..2], [1.0, 1.0]);
        assert_eq!(out[2..5], [0.0, 0.0, 0.0]);
        assert_eq!(out[5..7], [f64::INFINITY, f64::INFINITY]);
        assert!(out[7].is_nan());
    }
}
