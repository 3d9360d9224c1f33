//! The SIMD batch IK (`kinematics/simd_ik.rs`) and its lane math (`simd_math.rs`) against code
//! Parapose did not write: `libm` (Rust's port of musl/fdlibm) and the platform's `f64` functions
//! for the math, the scalar IK for the kinematics.
//!
//! Bounds (docs/performance.md): `atan2` equal to `libm::atan2` bit for bit and ≤ 1 ulp from the
//! platform's; `sin_cos` ≤ 1 ulp from `libm` and the platform's; the batch IK within 1e-14 rad of
//! the scalar IK over the workspace with the same statuses, every kernel bit-identical.

use parapose_core::kinematics::lane_math::{atan2, map_slices, sin_cos, LaneFunction, SIN_COS_MAX_ABS_RAD};
use parapose_core::kinematics::{
    inverse_kinematics, inverse_kinematics_angles, inverse_kinematics_angles_batch, inverse_kinematics_lanes,
    IkSolution, SimdLevel, LANES, PARALLEL_MIN_SAMPLES,
};
use parapose_core::presets::thesis_spec;
use parapose_core::{Pose, RobotModel, LEG_COUNT};
use strum::VariantArray;

/// A seeded SplitMix64 stream (no dependency on a generator's API).
struct Stream(u64);

impl Stream {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in `[lo, hi)`.
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * ((self.next_u64() >> 11) as f64 / (1u64 << 53) as f64)
    }

    /// `±m · 2^e` with `e` uniform in `[lo, hi)`: magnitudes spread over many binades.
    fn log_uniform(&mut self, lo: i32, hi: i32) -> f64 {
        let exponent = self.uniform(f64::from(lo), f64::from(hi));
        let sign = if self.next_u64() & 1 == 0 { 1.0 } else { -1.0 };
        sign * exponent.exp2()
    }
}

/// Distance in units in the last place (0 for equal bits and for two NaNs).
fn ulps(a: f64, b: f64) -> u64 {
    if a.is_nan() && b.is_nan() {
        return 0;
    }
    let ordered = |x: f64| {
        let bits = x.to_bits() as i64;
        if bits < 0 {
            i64::MIN - bits
        } else {
            bits
        }
    };
    ordered(a).abs_diff(ordered(b))
}

fn atan2_inputs() -> Vec<(f64, f64)> {
    let mut stream = Stream(19);
    let mut inputs: Vec<(f64, f64)> =
        (0..400_000).map(|_| (stream.log_uniform(-40, 40), stream.log_uniform(-40, 40))).collect();
    inputs.extend((0..200_000).map(|_| (stream.uniform(-1.0, 1.0), stream.uniform(-1.0, 1.0))));
    // Ratios |y/x| at fdlibm's breakpoints 7/16, 11/16, 19/16, 39/16, give or take a few ulp.
    for breakpoint in [0.4375f64, 0.6875, 1.1875, 2.4375, 1.0] {
        for step in -64i64..=64 {
            let ratio = f64::from_bits((breakpoint.to_bits() as i64 + step) as u64);
            for x in [1.0, -1.0, 3.7, -0.02] {
                inputs.push((ratio * x, x));
                inputs.push((-ratio * x, x));
            }
        }
    }
    // Angles at ±π (y → ±0 with x < 0), ±π/2 (x → ±0), and the special values.
    let specials =
        [0.0, -0.0, f64::MIN_POSITIVE, -f64::MIN_POSITIVE, 5e-324, 1e-300, 1.0, -1.0, 1e300, f64::MAX];
    let specials = specials.into_iter().chain([f64::INFINITY, f64::NEG_INFINITY, f64::NAN]);
    let specials: Vec<f64> = specials.collect();
    for &y in &specials {
        for &x in &specials {
            inputs.push((y, x));
        }
    }
    inputs
}

#[test]
fn atan2_is_libm_bit_for_bit_and_within_an_ulp_of_the_platform() {
    let (mut worst_platform, mut differ_platform) = (0, 0);
    for (y, x) in atan2_inputs() {
        let mine = atan2(y, x);
        let reference = libm::atan2(y, x);
        let same = mine.to_bits() == reference.to_bits() || (mine.is_nan() && reference.is_nan());
        assert!(same, "atan2({y:e}, {x:e}) = {mine:e}, libm {reference:e}");
        let platform = ulps(mine, y.atan2(x));
        worst_platform = worst_platform.max(platform);
        differ_platform += usize::from(platform > 0);
    }
    assert!(worst_platform <= 1, "{worst_platform} ulp from the platform's atan2 ({differ_platform} differ)");
}

/// The levels whose vectors this CPU runs (the scalar one included).
fn levels() -> impl Iterator<Item = SimdLevel> {
    SimdLevel::VARIANTS.iter().copied().filter(|level| level.is_available())
}

#[test]
fn every_kernel_s_atan2_is_libm_bit_for_bit() {
    // In the SSE2, AVX2 and AVX-512 vectors (each forced), every lane position of every input.
    let inputs = atan2_inputs();
    for shift in 0..4 {
        let (y, x): (Vec<f64>, Vec<f64>) = inputs[shift..].iter().copied().unzip();
        for level in levels() {
            let (mut angle, mut unused) = (vec![0.0; y.len()], vec![0.0; y.len()]);
            map_slices(level, LaneFunction::Atan2, &y, &x, &mut angle, &mut unused);
            for ((y, x), angle) in y.iter().zip(&x).zip(&angle) {
                let reference = libm::atan2(*y, *x);
                let same = angle.to_bits() == reference.to_bits() || (angle.is_nan() && reference.is_nan());
                assert!(same, "{}: atan2({y:e}, {x:e}) = {angle:e}, libm {reference:e}", level.name());
            }
        }
    }
}

#[test]
fn every_kernel_s_sin_cos_gives_the_scalar_bits() {
    let x = sin_cos_inputs();
    for level in levels() {
        let (mut sine, mut cosine) = (vec![0.0; x.len()], vec![0.0; x.len()]);
        map_slices(level, LaneFunction::SinCos, &x, &x, &mut sine, &mut cosine);
        for ((x, s), c) in x.iter().zip(&sine).zip(&cosine) {
            let (expected_s, expected_c) = sin_cos(*x);
            assert_eq!(
                (s.to_bits(), c.to_bits()),
                (expected_s.to_bits(), expected_c.to_bits()),
                "{}: {x:e}",
                level.name()
            );
        }
    }
}

fn sin_cos_inputs() -> Vec<f64> {
    let mut stream = Stream(7);
    let mut inputs: Vec<f64> =
        (0..300_000).map(|_| stream.uniform(-std::f64::consts::PI, std::f64::consts::PI)).collect();
    inputs.extend(
        (0..200_000).map(|_| stream.log_uniform(-60, 20).clamp(-SIN_COS_MAX_ABS_RAD, SIN_COS_MAX_ABS_RAD)),
    );
    // Near multiples of π/2 (where the reduction cancels), and the edges of the range.
    for n in (-2000i64..=2000).chain([-667_544, -400_000, 123_457, 667_544]) {
        let centre = n as f64 * std::f64::consts::FRAC_PI_2;
        for step in -8i64..=8 {
            inputs.push(f64::from_bits((centre.to_bits() as i64 + step) as u64));
        }
    }
    inputs.extend([0.0, -0.0, 5e-324, -5e-324, 1e-300, SIN_COS_MAX_ABS_RAD, -SIN_COS_MAX_ABS_RAD]);
    inputs.retain(|x| x.abs() <= SIN_COS_MAX_ABS_RAD);
    inputs
}

#[test]
fn sin_cos_is_within_an_ulp_of_libm_and_of_the_platform() {
    let mut worst = [0u64; 4];
    for x in sin_cos_inputs() {
        let (s, c) = sin_cos(x);
        let (platform_s, platform_c) = x.sin_cos();
        let found = [ulps(s, libm::sin(x)), ulps(c, libm::cos(x)), ulps(s, platform_s), ulps(c, platform_c)];
        for (w, f) in worst.iter_mut().zip(found) {
            *w = (*w).max(f);
        }
        assert!(found.iter().all(|u| *u <= 1), "sin_cos({x:e}) = ({s:e}, {c:e}): {found:?} ulp");
    }
    println!(
        "worst ulp: sin vs libm {}, cos vs libm {}, sin vs platform {}, cos vs platform {}",
        worst[0], worst[1], worst[2], worst[3]
    );
}

fn model() -> RobotModel {
    RobotModel::new(&thesis_spec()).unwrap()
}

/// `count` seeded poses of the box around home: `|x|, |y| ≤ xy_m`, `z` home ± `dz_m`, each angle
/// within ± `angle_rad`.
fn poses(count: usize, xy_m: f64, dz_m: f64, angle_rad: f64, seed: u64) -> Vec<[f64; 6]> {
    let mut stream = Stream(seed);
    let home_z = model().home().position_m.z;
    (0..count)
        .map(|_| {
            let mut pose = [0.0; 6];
            pose[0] = stream.uniform(-xy_m, xy_m);
            pose[1] = stream.uniform(-xy_m, xy_m);
            pose[2] = home_z + stream.uniform(-dz_m, dz_m);
            for angle in &mut pose[3..] {
                *angle = stream.uniform(-angle_rad, angle_rad);
            }
            pose
        })
        .collect()
}

fn solve(level: SimdLevel, poses: &[[f64; 6]]) -> Vec<IkSolution> {
    let mut solutions = vec![IkSolution::default(); poses.len()];
    inverse_kinematics_lanes(model().legs(), poses, &mut solutions, level);
    solutions
}

/// Legs with a smaller margin than this are held to [`near_boundary_bound`] rather than 1e-14 rad.
const SMOOTH_MIN_MARGIN: f64 = 1e-3;

/// How far the batch IK's angle may be from the scalar one at IK margin `margin`, rad: an ulp of
/// `K` moves the angle by about `ulp / √(2 margin)` (`s = √(ρ² − K²)`), and the two compute `K`
/// from rotations that differ by up to an ulp (`sin_cos`).
fn near_boundary_bound(margin: f64) -> f64 {
    1e-14 + 4e-15 / margin.max(1e-300).sqrt()
}

/// Largest angle (legs with margin ≥ [`SMOOTH_MIN_MARGIN`]) and margin (relative beyond 1) differences from the
/// scalar IK; panics on a status difference or on an angle beyond [`near_boundary_bound`].
fn compare_with_scalar(poses: &[[f64; 6]], solutions: &[IkSolution]) -> (f64, f64) {
    let model = model();
    let (mut angle, mut margin) = (0.0f64, 0.0f64);
    for (pose, solution) in poses.iter().zip(solutions) {
        let scalar = inverse_kinematics(&model, &Pose::from_array(*pose));
        assert_eq!(solution.status, scalar.status, "pose {pose:?}");
        for leg in 0..LEG_COUNT {
            let (a, b) = (solution.angles_rad[leg], scalar.angles_rad[leg]);
            assert_eq!(a.is_nan(), b.is_nan(), "pose {pose:?} leg {leg}");
            let (difference, leg_margin) = ((a - b).abs(), scalar.margins[leg]);
            if !a.is_nan() && leg_margin >= SMOOTH_MIN_MARGIN {
                angle = angle.max(difference);
            }
            assert!(
                a.is_nan() || difference <= near_boundary_bound(leg_margin),
                "pose {pose:?} leg {leg}: {a} vs {b} at margin {leg_margin:e}"
            );
            let (a, b) = (solution.margins[leg], scalar.margins[leg]);
            if a.is_finite() || b.is_finite() {
                // Relative beyond 1: an unreachable leg's margin can be −100 and more.
                margin = margin.max((a - b).abs() / b.abs().max(1.0));
            } else {
                assert_eq!(a.to_bits(), b.to_bits(), "pose {pose:?} leg {leg}");
            }
        }
    }
    (angle, margin)
}

#[test]
fn batch_ik_equals_the_scalar_ik_over_the_workspace() {
    // The thesis workspace, a box twice as large (unreachable and outside-limits poses among
    // them) and whole turns of every angle (yaw at ±π).
    let workspace = poses(20_000, 0.025, 0.015, 0.06, 1);
    let large = poses(20_000, 0.05, 0.03, 0.3, 2);
    let turning = poses(20_000, 0.01, 0.01, std::f64::consts::PI, 3);
    for (level, (name, set)) in levels().flat_map(|level| {
        [("workspace", &workspace), ("large", &large), ("turning", &turning)].map(|set| (level, set))
    }) {
        let (angle, margin) = compare_with_scalar(set, &solve(level, set));
        println!(
            "{} {name}: max |Δθ| {angle:.2e} rad (margin ≥ {SMOOTH_MIN_MARGIN}), max |Δmargin| {margin:.2e}",
            level.name()
        );
        // The other sets reach margins of 1e-3 (and angles of ±π, where an ulp is 4e-16 rad), held
        // to near_boundary_bound (1.4e-13 rad at margin 1e-3).
        if name == "workspace" {
            assert!(angle <= 1e-14, "{name}: {angle:e} rad");
        }
        assert!(margin <= 1e-14, "{name}: {margin:e}");
    }
}

#[test]
fn every_kernel_gives_the_same_bits() {
    let set = poses(4_099, 0.05, 0.03, 0.5, 4);
    let reference = solve(SimdLevel::Baseline, &set);
    for level in SimdLevel::VARIANTS.iter().filter(|l| **l != SimdLevel::Scalar && l.is_available()) {
        let solutions = solve(*level, &set);
        for (a, b) in solutions.iter().zip(&reference) {
            let bits =
                |s: &IkSolution| (s.angles_rad.map(f64::to_bits), s.margins.map(f64::to_bits), s.status);
            assert_eq!(bits(a), bits(b), "{}", level.name());
        }
    }
    // A level the CPU lacks falls back to the baseline kernel rather than failing.
    assert!(SimdLevel::Baseline.is_available() && SimdLevel::Scalar.is_available());
}

#[test]
fn special_poses_get_the_scalar_results_and_leave_their_neighbours_alone() {
    let model = model();
    let home = model.home().to_array();
    let mirrored = [0.0, 0.0, 2.0 * model.legs()[0].l_z_m - 0.1185, 0.0, 0.0, 0.0];
    let specials = [
        [f64::NAN, 0.0, 0.12, 0.0, 0.0, 0.0],
        [0.0, f64::INFINITY, 0.12, 0.0, 0.0, 0.0],
        [0.0, 0.0, 0.12, 0.0, f64::NEG_INFINITY, 0.0],
        [0.0, 0.0, 0.12, 0.0, 0.0, 2.0 * SIN_COS_MAX_ABS_RAD],
        [0.0, 0.0, 0.4, 0.0, 0.0, 0.0],
        [1e200, 0.0, 0.12, 0.0, 0.0, 0.0],
        mirrored,
        [0.0, 0.0, 0.1185, 0.0, 0.0, 20.0 * std::f64::consts::PI],
    ];
    for (level, special) in levels().flat_map(|level| specials.map(|special| (level, special))) {
        for position in 0..LANES + 3 {
            for length in [position + 1, LANES + 3, 2 * LANES + 5] {
                let mut set = vec![home; length.max(position + 1)];
                set[position] = special;
                let solutions = solve(level, &set);
                let (angle, _) = compare_with_scalar(&set, &solutions);
                assert!(angle <= 1e-14, "{} {special:?} at {position}: {angle:e}", level.name());
                // The other poses get the bits they get without the special one beside them.
                let alone = solve(level, &[home])[0];
                for (index, solution) in solutions.iter().enumerate().filter(|(index, _)| *index != position)
                {
                    assert_eq!(
                        solution.angles_rad.map(f64::to_bits),
                        alone.angles_rad.map(f64::to_bits),
                        "{index}"
                    );
                }
            }
        }
    }
    // Every length of a partial last block, and the empty batch.
    let set = poses(3 * LANES, 0.02, 0.01, 0.05, 5);
    for (level, length) in levels().flat_map(|level| (0..set.len()).map(move |length| (level, length))) {
        let (angle, _) = compare_with_scalar(&set[..length], &solve(level, &set[..length]));
        assert!(angle <= 1e-14);
    }
}

#[test]
fn near_the_reach_boundary_the_difference_grows_as_one_over_root_margin() {
    // Along rays from home, bisect to |K| = ρ on the first leg that loses reach; from there the IK's
    // sensitivity to an ulp of K grows like 1/√margin ([`near_boundary_bound`]).
    let model = model();
    let home = model.home().to_array();
    let mut stream = Stream(6);
    let mut near = Vec::new();
    for _ in 0..200 {
        let direction: [f64; 6] =
            std::array::from_fn(|i| stream.uniform(-1.0, 1.0) * if i < 3 { 0.05 } else { 0.4 });
        let at = |s: f64| -> [f64; 6] { std::array::from_fn(|i| home[i] + s * direction[i]) };
        let reachable = |s: f64| inverse_kinematics(&model, &Pose::from_array(at(s))).is_reachable();
        let (mut lo, mut hi) = (0.0, 1.0);
        if reachable(hi) {
            continue;
        }
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            if reachable(mid) {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        for back_off in [0.0, 1e-12, 1e-9, 1e-6, 1e-3] {
            near.push(at(lo - back_off));
        }
    }
    let mut scaled = 0.0f64;
    let solved = levels().flat_map(|level| near.iter().zip(solve(level, &near)).collect::<Vec<_>>());
    for (pose, solution) in solved {
        let scalar = inverse_kinematics(&model, &Pose::from_array(*pose));
        for leg in 0..LEG_COUNT {
            let margin = scalar.margins[leg];
            if solution.status[leg] != scalar.status[leg] {
                // Only where one ulp decides reach.
                assert!(margin.abs() < 1e-12, "{pose:?} leg {leg}: margin {margin:e}");
                continue;
            }
            let difference = (solution.angles_rad[leg] - scalar.angles_rad[leg]).abs();
            if difference.is_finite() {
                scaled = scaled.max(difference * margin.max(1e-300).sqrt());
                assert!(
                    difference <= near_boundary_bound(margin),
                    "{pose:?} leg {leg}: {difference:e} at margin {margin:e}"
                );
            }
        }
    }
    println!("max |Δθ|·√margin near the boundary: {scaled:.2e} rad");
    assert!(near.len() > 100);
}

#[test]
fn strict_angles_are_the_batch_angles_and_say_whether_all_are_ok() {
    let model = model();
    let good = poses(PARALLEL_MIN_SAMPLES + 77, 0.005, 0.005, 0.01, 8);
    let mut angles = vec![[0.0; LEG_COUNT]; good.len()];
    assert!(inverse_kinematics_angles_batch(&model, &good, &mut angles));
    for (angle, solution) in angles.iter().zip(solve(SimdLevel::detected(), &good)) {
        assert_eq!(angle.map(f64::to_bits), solution.angles_rad.map(f64::to_bits));
    }
    let mut bad = good.clone();
    bad[PARALLEL_MIN_SAMPLES + 5][2] = 0.4;
    assert!(!inverse_kinematics_angles_batch(&model, &bad, &mut angles));
    let small = &good[..70];
    assert!(inverse_kinematics_angles(model.legs(), small, &mut angles[..70], SimdLevel::Scalar));
    assert!(inverse_kinematics_angles(model.legs(), &[], &mut [], SimdLevel::detected()));
}
