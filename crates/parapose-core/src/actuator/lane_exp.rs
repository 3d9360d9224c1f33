//! `exp` over `N` doubles at once, for the lock-step integration of candidate motors
//! ([`super::lockstep`]): the Stribeck term `exp(−K4 |ω|)` of eq. 3.21, four times per RK4 step.
//!
//! Plain `f64` code over `[f64; N]` with no branch and no table, which the compiler turns into
//! vector instructions (16 lanes: two AVX-512 registers, four AVX2 ones); the lock-step kernel compiles
//! it once per instruction set and picks one at run time. No fused multiply-add is used (Rust does not
//! contract `a * b + c`), so every instruction set gives the same bits.
//!
//! Method (Cody–Waite, as fdlibm's `exp`): `n = round(x / ln 2)` by the `1.5·2⁵²` shifter,
//! `r = (x − n·ln2_hi) − n·ln2_lo` exactly reduced to `|r| ≤ ln 2 / 2 + 2⁻⁴⁰`, `e^r` by its Taylor
//! polynomial of degree 13 in Horner form (truncation `|r|¹⁴/14! < 4.2·10⁻¹⁸`, below 2⁻⁵⁷), times
//! `2ⁿ` built from the shifter's bits.
//!
//! **Error bound**: at most [`EXP_MAX_ULP`] ulp from the correctly rounded `eˣ` on
//! `[`[`EXP_MIN_X`]`, `[`EXP_MAX_X`]`]` (measured against libm over 2·10⁶ points and the reduction's
//! edges in the tests; the analysis gives < 1.5 ulp: one rounding of the final Horner step, the
//! inner steps' error scaled by `|r| < 0.35`). Below [`EXP_MIN_X`] the result is `0` (the true value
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

/// `1/k!` for `k = 19, 18, …, 2`, Horner order: `expm1(x)/x` takes all of them (and 1), `eˣ` the
/// last twelve (`k = 13 … 2`, and 1 and 1).
const INVERSE_FACTORIALS: [f64; 18] = [
    1.0 / 121_645_100_408_832_000.0,
    1.0 / 6_402_373_705_728_000.0,
    1.0 / 355_687_428_096_000.0,
    1.0 / 20_922_789_888_000.0,
    1.0 / 1_307_674_368_000.0,
    1.0 / 87_178_291_200.0,
    1.0 / 6_227_020_800.0,
    1.0 / 479_001_600.0,
    1.0 / 39_916_800.0,
    1.0 / 3_628_800.0,
    1.0 / 362_880.0,
    1.0 / 40_320.0,
    1.0 / 5_040.0,
    1.0 / 720.0,
    1.0 / 120.0,
    1.0 / 24.0,
    1.0 / 6.0,
    0.5,
];

/// Where `eˣ`'s Taylor polynomial (degree 13) starts in [`INVERSE_FACTORIALS`].
const EXP_FIRST: usize = 6;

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
    let inside = x.clamp(EXP_MIN_X, EXP_MAX_X);
    let shifted = inside * std::f64::consts::LOG2_E + SHIFTER;
    let n = shifted - SHIFTER;
    let r = (inside - n * LN2_HI) - n * LN2_LO;
    let mut p = INVERSE_FACTORIALS[EXP_FIRST];
    for &c in &INVERSE_FACTORIALS[EXP_FIRST + 1..] {
        p = p * r + c;
    }
    p = p * r + 1.0;
    p = p * r + 1.0;
    // The low 12 bits of the shifted value's bits are n (two's complement); the exponent field
    // of 2ⁿ is n + 1023, in [1, 2046] on the accurate range.
    let scale = f64::from_bits(shifted.to_bits().wrapping_add(1023) << 52);
    let value = (p * scale).to_bits();
    let below = u64::from(x < EXP_MIN_X).wrapping_neg();
    let above = u64::from(x > EXP_MAX_X).wrapping_neg();
    f64::from_bits((value & !(below | above)) | (f64::INFINITY.to_bits() & above))
}

/// `tanh` of each lane, within [`TANH_MAX_ULP`] ulp of libm's on every finite argument (measured
/// in the tests), exactly `±1` from `|u| ≥ 19.1` (where the correctly rounded value is `±1`), NaN for
/// NaN. Branch-free like [`exp_lanes`]: `|u| < 0.5` by `m / (m + 2)` with `m = expm1(2|u|)` from its
/// Taylor polynomial of degree 19 (truncation below `1/20! < 4.2·10⁻¹⁹` relative), larger `|u|` by
/// `(e − 1) / (e + 1)` with `e = exp(2|u|)` (`e ≥ e¹`: no cancellation), one division for both; the
/// sign copied from `u`.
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

/// `from_bits` of `a` where `condition`, else of `b`, by masks (no branch).
#[inline(always)]
fn pick(condition: bool, a: f64, b: f64) -> f64 {
    let mask = u64::from(condition).wrapping_neg();
    f64::from_bits((a.to_bits() & mask) | (b.to_bits() & !mask))
}

/// One lane of [`tanh_lanes`].
#[inline(always)]
fn tanh_one(u: f64) -> f64 {
    // |u| beyond 22 changes nothing (the result is 1) and keeps exp finite; NaN stays NaN.
    let a = u.abs();
    let a = pick(a > 22.0, 22.0, a);
    let x = 2.0 * a;
    let mut p = INVERSE_FACTORIALS[0];
    for &c in &INVERSE_FACTORIALS[1..] {
        p = p * x + c;
    }
    let expm1 = (p * x + 1.0) * x;
    let e = exp_one(x);
    let small = a < 0.5;
    let value = pick(small, expm1, e - 1.0) / pick(small, expm1 + 2.0, e + 1.0);
    value.copysign(u)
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
