//! Property tests of the kinematics of the `thesis` preset, with explicit tolerances and fixed
//! seeds.
//!
//! Poses are drawn from the reachable workspace of the preset around home: `|x|, |y| ≤ 25 mm`,
//! `z` within home ± 15 mm, `|alpha|, |beta|, |gamma| ≤ 0.06 rad`, kept when every leg's IK is
//! [`LegStatus::Ok`] (about 88 % of the draws). Properties that differentiate the IK are restricted
//! to poses whose smallest IK margin is at least [`SMOOTH_MIN_MARGIN`]: at the serial singularity
//! (margin 0) `dθ/dpose` is unbounded and finite differences lose their accuracy (see the
//! comments at each property).
//!
//! Every `proptest!` block uses [`config`]: a fixed seed, an explicit number of cases and no
//! failure-persistence files (a failure found here becomes an explicit regression test).

use std::sync::LazyLock;

use nalgebra::{Matrix6, Vector3, Vector6};
use proptest::prelude::*;
use proptest::strategy::ValueTree;
use proptest::test_runner::{RngAlgorithm, TestRng, TestRunner};

use parapose_core::kinematics::{
    assess_batch, assess_pose, check_trajectory, condition_number, conditioning, forward_kinematics,
    forward_kinematics_batch, inverse_kinematics, inverse_kinematics_batch, jacobians, singularity,
    wrap_angle, FeasibilityLimits, FkBatchMode, FkBatchSample, FkOptions, FkStatus, IkSolution,
    KinematicsError, LegStatus, PoseAssessment, SingularityTolerances, TrajectoryFailureReason,
    PARALLEL_MIN_SAMPLES,
};
use parapose_core::presets::thesis_spec;
use parapose_core::trajectory::ThesisTrajectory;
use parapose_core::{Pose, RobotModel, LEG_COUNT};
use strum::VariantArray;

// ---------------------------------------------------------------------------------------------
// Sampling region and tolerances (the benchmark `benches/rust/kinematics.rs` samples the same
// region).

/// Largest `|x|`, `|y|` of a sampled pose, m.
const MAX_XY_M: f64 = 0.025;
/// Largest `|z − z_home|` of a sampled pose, m.
const MAX_DZ_M: f64 = 0.015;
/// Largest `|alpha|`, `|beta|`, `|gamma|` of a sampled pose, rad.
const MAX_ANGLE_RAD: f64 = 0.06;
/// Smallest IK margin of the poses used by the differential properties.
const SMOOTH_MIN_MARGIN: f64 = 0.01;

/// FK pose tolerance on the position, m.
const POSITION_TOLERANCE_M: f64 = 1e-12;
/// FK pose tolerance on the roll/pitch/yaw angles, rad.
const ORIENTATION_TOLERANCE_RAD: f64 = 1e-12;
/// `|IK(FK(θ)) − θ|` for poses with margin ≥ [`WELL_CONDITIONED_MARGIN`], rad.
const ROUND_TRIP_ANGLE_TOLERANCE_RAD: f64 = 1e-12;
/// `|IK(FK(θ)) − θ|` for every IK-ok pose, rad: the FK pose error (≤ 1e-13 m) is amplified by
/// `dθ/dpose`, which grows like `1/√margin` near the serial singularity (measured worst case over
/// 20000 draws: 4.7e-12 rad at margin 4e-5).
const ROUND_TRIP_ANGLE_TOLERANCE_NEAR_SINGULAR_RAD: f64 = 1e-11;
/// Margin above which the tight round-trip angle tolerance applies (measured worst case over
/// 18600 draws: 7.5e-13 rad).
const WELL_CONDITIONED_MARGIN: f64 = 0.05;
/// Central-difference step of the Jacobian checks, m for positions and rad for angles.
const FD_STEP: f64 = 1e-7;
/// Relative tolerance of analytic vs finite-difference derivatives (per column, relative to the
/// largest entry of the column, since the columns carry different units).
const FD_RELATIVE_TOLERANCE: f64 = 1e-6;
/// Largest Newton steps of FK warm-started 1 ms away.
const WARM_START_MAX_ITERATIONS: u32 = 4;
/// Largest translational speed per axis of the 1 ms warm-start property, m/s (the thesis
/// trajectories peak at 34 mm/s).
const WARM_MAX_SPEED_M_S: f64 = 0.1;
/// Largest angular speed per axis of the 1 ms warm-start property, rad/s (the thesis
/// trajectories peak at 0.1 rad/s).
const WARM_MAX_RATE_RAD_S: f64 = 0.5;
/// Sampling period of the warm-start and trajectory checks, s.
const CONTROL_PERIOD_S: f64 = 1e-3;
/// docs/design.md §3: every thesis trajectory is reachable with `|theta|` at most this, deg …
const DESIGN_MAX_ANGLE_DEG: f64 = 64.0;
/// … and a joint-rate condition number at most this.
const DESIGN_MAX_CONDITION: f64 = 5.0;

static MODEL: LazyLock<RobotModel> =
    LazyLock::new(|| RobotModel::new(&thesis_spec()).expect("the thesis preset is valid"));

fn model() -> &'static RobotModel {
    &MODEL
}

// Proptest configuration: `cases` successful cases from a fixed seed, no persistence files.
#[path = "support/proptest_config.rs"]
mod proptest_config;

use proptest_config::config;

// ---------------------------------------------------------------------------------------------
// Strategies.

/// Any pose of the sampling box (not filtered).
fn box_pose() -> impl Strategy<Value = [f64; 6]> {
    let home_z = model().home().position_m.z;
    (
        -MAX_XY_M..=MAX_XY_M,
        -MAX_XY_M..=MAX_XY_M,
        (home_z - MAX_DZ_M)..=(home_z + MAX_DZ_M),
        -MAX_ANGLE_RAD..=MAX_ANGLE_RAD,
        -MAX_ANGLE_RAD..=MAX_ANGLE_RAD,
        -MAX_ANGLE_RAD..=MAX_ANGLE_RAD,
    )
        .prop_map(|(x, y, z, a, b, g)| [x, y, z, a, b, g])
}

/// A pose of the sampling box whose IK is ok on every leg.
fn workspace_pose() -> impl Strategy<Value = [f64; 6]> {
    box_pose().prop_filter("IK ok on every leg", |pose| {
        inverse_kinematics(model(), &Pose::from_array(*pose)).is_ok()
    })
}

/// A workspace pose at least [`SMOOTH_MIN_MARGIN`] away from the serial singularity.
fn smooth_pose() -> impl Strategy<Value = [f64; 6]> {
    workspace_pose().prop_filter("IK margin >= SMOOTH_MIN_MARGIN", |pose| {
        inverse_kinematics(model(), &Pose::from_array(*pose)).min_margin() >= SMOOTH_MIN_MARGIN
    })
}

/// A direction with components in `[-1, 1]`.
fn direction() -> impl Strategy<Value = [f64; 6]> {
    proptest::array::uniform6(-1.0..=1.0f64)
}

/// A value that is not finite.
fn non_finite() -> impl Strategy<Value = f64> {
    prop_oneof![Just(f64::NAN), Just(f64::INFINITY), Just(f64::NEG_INFINITY)]
}

/// `count` values of `strategy` from a fixed seed (for the deterministic batch tests).
fn draw<S: Strategy>(strategy: S, count: usize, seed: u64) -> Vec<S::Value> {
    let mut seed_bytes = [0u8; 32];
    seed_bytes[..8].copy_from_slice(&seed.to_le_bytes());
    let rng = TestRng::from_seed(RngAlgorithm::ChaCha, &seed_bytes);
    let mut runner = TestRunner::new_with_rng(config(1, seed), rng);
    (0..count).map(|_| strategy.new_tree(&mut runner).expect("the strategy draws").current()).collect()
}

// ---------------------------------------------------------------------------------------------
// Helpers.

fn ik(pose: &[f64; 6]) -> IkSolution {
    inverse_kinematics(model(), &Pose::from_array(*pose))
}

/// Largest position and orientation differences of two poses, (m, rad).
fn pose_errors(solved: &[f64; 6], expected: &[f64; 6]) -> (f64, f64) {
    let diff =
        |range: std::ops::Range<usize>| range.map(|k| (solved[k] - expected[k]).abs()).fold(0.0, f64::max);
    (diff(0..3), diff(3..6))
}

fn same_bits(a: &[f64], b: &[f64]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
}

/// Bitwise equality (NaN-aware) of two IK solutions.
fn same_ik(a: &IkSolution, b: &IkSolution) -> bool {
    same_bits(&a.angles_rad, &b.angles_rad) && same_bits(&a.margins, &b.margins) && a.status == b.status
}

/// The SIMD batch IK against the scalar IK: the same statuses and NaNs, angles within 1e-14 rad
/// and margins within 1e-14 (relative beyond 1) — docs/performance.md; the bound near `|K| = ρ`
/// is tested in `tests/simd_kinematics.rs`.
fn close_ik(a: &IkSolution, b: &IkSolution) -> bool {
    let close =
        |x: f64, y: f64, scale: f64| (x.is_nan() && y.is_nan()) || x == y || (x - y).abs() <= 1e-14 * scale;
    a.status == b.status
        && a.angles_rad.iter().zip(&b.angles_rad).all(|(x, y)| close(*x, *y, 1.0))
        && a.margins.iter().zip(&b.margins).all(|(x, y)| close(*x, *y, y.abs().max(1.0)))
}

/// The batch sample the single-sample FK gives for `angles` from `guess`.
fn single_fk_sample(angles: &[f64; LEG_COUNT], guess: &Pose) -> FkBatchSample {
    FkBatchSample::from_result(&forward_kinematics(model(), angles, guess, &FkOptions::default()))
}

fn same_fk_sample(a: &FkBatchSample, b: &FkBatchSample) -> bool {
    same_bits(&a.pose, &b.pose) && a.iterations == b.iterations && a.status == b.status
}

/// The closure residuals `|p + R a_i − T_i(θ_i)|² − L_AT,i²` (m²), written independently of the
/// crate's internal version.
fn closure(pose: &[f64; 6], angles: &[f64; LEG_COUNT]) -> Vector6<f64> {
    let pose = Pose::from_array(*pose);
    let rotation = pose.rotation();
    Vector6::from_fn(|i, _| {
        let leg = &model().legs()[i];
        let w: Vector3<f64> = pose.position_m + rotation * leg.platform_joint_m - leg.crank_tip(angles[i]);
        w.norm_squared() - leg.l_at_m * leg.l_at_m
    })
}

fn offset(pose: &[f64; 6], direction: &[f64; 6], scale: f64) -> [f64; 6] {
    std::array::from_fn(|k| pose[k] + scale * direction[k])
}

// ---------------------------------------------------------------------------------------------
// Round trips and warm starts.

proptest! {
    #![proptest_config(config(256, 0x5041_5241_0001))]

    /// FK ∘ IK = identity: the IK angles of a workspace pose, solved by FK from a cold start at
    /// home, give back the pose within 1e-12 m and 1e-12 rad.
    #[test]
    fn fk_of_ik_is_identity_from_home(pose in workspace_pose()) {
        let angles = ik(&pose).angles_rad;
        let solution = forward_kinematics(model(), &angles, &model().home(), &FkOptions::default());
        let solution = solution.map_err(|f| TestCaseError::fail(format!("{f}")))?;
        let (position_m, orientation_rad) = pose_errors(&solution.pose.to_array(), &pose);
        prop_assert!(position_m <= POSITION_TOLERANCE_M, "position error {position_m:e} m");
        prop_assert!(orientation_rad <= ORIENTATION_TOLERANCE_RAD, "angle error {orientation_rad:e} rad");
    }

    /// IK ∘ FK = identity on the actuator angles: the angles of a workspace pose, solved by FK
    /// from home and mapped back by IK, are reproduced within 1e-12 rad (margin ≥ 0.05) or
    /// 1e-11 rad (nearer the serial singularity).
    #[test]
    fn ik_of_fk_is_identity_on_angles(pose in workspace_pose()) {
        let given = ik(&pose);
        let solution = forward_kinematics(model(), &given.angles_rad, &model().home(), &FkOptions::default());
        let solution = solution.map_err(|f| TestCaseError::fail(format!("{f}")))?;
        let back = inverse_kinematics(model(), &solution.pose);
        prop_assert!(back.is_ok(), "{:?}", back.status);
        let tolerance = if given.min_margin() >= WELL_CONDITIONED_MARGIN {
            ROUND_TRIP_ANGLE_TOLERANCE_RAD
        } else {
            ROUND_TRIP_ANGLE_TOLERANCE_NEAR_SINGULAR_RAD
        };
        for leg in 0..LEG_COUNT {
            let error = wrap_angle(back.angles_rad[leg] - given.angles_rad[leg]).abs();
            prop_assert!(error <= tolerance, "leg {leg}: {error:e} rad (margin {})", given.min_margin());
        }
    }

    /// FK warm-started from the pose 1 ms of motion earlier (≤ 0.1 m/s and ≤ 0.5 rad/s per
    /// axis) converges, verified, in at most 4 Newton steps, to the pose within 1e-12 m/rad.
    #[test]
    fn warm_start_1ms_away_converges_in_at_most_4_iterations(
        pose in workspace_pose(),
        velocity in direction(),
    ) {
        let previous: [f64; 6] = std::array::from_fn(|k| {
            let speed = if k < 3 { WARM_MAX_SPEED_M_S } else { WARM_MAX_RATE_RAD_S };
            pose[k] - speed * velocity[k] * CONTROL_PERIOD_S
        });
        let angles = ik(&pose).angles_rad;
        let solution = forward_kinematics(model(), &angles, &Pose::from_array(previous), &FkOptions::default());
        let solution = solution.map_err(|f| TestCaseError::fail(format!("{f}")))?;
        prop_assert!(solution.iterations <= WARM_START_MAX_ITERATIONS, "{} iterations", solution.iterations);
        let (position_m, orientation_rad) = pose_errors(&solution.pose.to_array(), &pose);
        prop_assert!(position_m <= POSITION_TOLERANCE_M, "position error {position_m:e} m");
        prop_assert!(orientation_rad <= ORIENTATION_TOLERANCE_RAD, "angle error {orientation_rad:e} rad");
    }
}

// ---------------------------------------------------------------------------------------------
// Jacobians.

proptest! {
    #![proptest_config(config(128, 0x5041_5241_0002))]

    /// The analytic `dθ/dpose` matches central differences of the IK (step 1e-7) within a
    /// relative 1e-6 per column. Poses with margin ≥ 0.01: measured worst case 1e-8 there, 4e-7
    /// at margin ≥ 0.001, 2e-4 below (truncation error of the differences blows up at the
    /// serial singularity, where the second derivatives are unbounded).
    #[test]
    fn joint_rates_match_central_differences_of_ik(pose in smooth_pose()) {
        let j = jacobians(model(), &Pose::from_array(pose)).map_err(|e| TestCaseError::fail(format!("{e}")))?;
        for k in 0..6 {
            let mut unit = [0.0; 6];
            unit[k] = 1.0;
            let plus = ik(&offset(&pose, &unit, FD_STEP));
            let minus = ik(&offset(&pose, &unit, -FD_STEP));
            prop_assert!(plus.is_reachable() && minus.is_reachable());
            let column_scale = (0..LEG_COUNT).map(|i| j.joint_rates[(i, k)].abs()).fold(0.0, f64::max);
            for leg in 0..LEG_COUNT {
                let fd = wrap_angle(plus.angles_rad[leg] - minus.angles_rad[leg]) / (2.0 * FD_STEP);
                let analytic = j.joint_rates[(leg, k)];
                prop_assert!(
                    (fd - analytic).abs() <= FD_RELATIVE_TOLERANCE * column_scale,
                    "leg {leg}, column {k}: fd {fd:e} vs analytic {analytic:e}"
                );
            }
        }
    }

    /// `J_x` and `J_θ` are the derivatives of the closure residuals (an independent
    /// re-implementation here) w.r.t. pose and angles: central differences within a relative 1e-6.
    #[test]
    fn platform_and_actuator_jacobians_match_the_closure_equations(pose in smooth_pose()) {
        let j = jacobians(model(), &Pose::from_array(pose)).map_err(|e| TestCaseError::fail(format!("{e}")))?;
        let angles = j.angles_rad;
        prop_assert!(closure(&pose, &angles).amax() <= 1e-15, "IK closes the legs");
        let mut fd_platform = Matrix6::zeros();
        for k in 0..6 {
            let mut unit = [0.0; 6];
            unit[k] = 1.0;
            let column = (closure(&offset(&pose, &unit, FD_STEP), &angles)
                - closure(&offset(&pose, &unit, -FD_STEP), &angles))
                / (2.0 * FD_STEP);
            fd_platform.set_column(k, &column);
        }
        for k in 0..6 {
            let scale = j.platform.column(k).amax();
            let error = (fd_platform.column(k) - j.platform.column(k)).amax();
            prop_assert!(error <= FD_RELATIVE_TOLERANCE * scale, "J_x column {k}: error {error:e} vs scale {scale:e}");
        }
        let fd_actuator = Vector6::from_fn(|i, _| {
            let mut plus = angles;
            let mut minus = angles;
            plus[i] += FD_STEP;
            minus[i] -= FD_STEP;
            (closure(&pose, &plus)[i] - closure(&pose, &minus)[i]) / (2.0 * FD_STEP)
        });
        let error = (fd_actuator - j.actuator).amax();
        prop_assert!(error <= FD_RELATIVE_TOLERANCE * j.actuator.amax(), "J_θ: error {error:e}");
    }

    /// `J_x · dpose + J_θ ∘ dθ ≈ 0`: exactly (to rounding) for `dθ = (dθ/dpose) · dpose`, and to
    /// first order for the IK increments `dθ = (IK(p + dpose) − IK(p − dpose)) / 2` of a step of
    /// 1e-7 (per row, relative to the sum of the magnitudes of its terms).
    #[test]
    fn closure_linearisation_is_consistent(pose in smooth_pose(), dir in direction()) {
        let j = jacobians(model(), &Pose::from_array(pose)).map_err(|e| TestCaseError::fail(format!("{e}")))?;
        // Algebraic: J_x + diag(J_θ) · dθ/dpose = 0.
        for i in 0..LEG_COUNT {
            for k in 0..6 {
                let sum = j.platform[(i, k)] + j.actuator[i] * j.joint_rates[(i, k)];
                let scale = j.platform[(i, k)].abs() + (j.actuator[i] * j.joint_rates[(i, k)]).abs();
                prop_assert!(sum.abs() <= 1e-14 * scale.max(f64::MIN_POSITIVE), "({i}, {k}): {sum:e}");
            }
        }
        // First order, with increments of the IK itself.
        let dpose = Vector6::from_fn(|k, _| FD_STEP * dir[k]);
        let plus = ik(&offset(&pose, &dir, FD_STEP));
        let minus = ik(&offset(&pose, &dir, -FD_STEP));
        let dtheta = Vector6::from_fn(|i, _| 0.5 * wrap_angle(plus.angles_rad[i] - minus.angles_rad[i]));
        let residual = j.platform * dpose + j.actuator.component_mul(&dtheta);
        for i in 0..LEG_COUNT {
            let scale: f64 = (0..6).map(|k| (j.platform[(i, k)] * dpose[k]).abs()).sum::<f64>()
                + (j.actuator[i] * dtheta[i]).abs();
            prop_assert!(
                residual[i].abs() <= FD_RELATIVE_TOLERANCE * scale,
                "leg {i}: residual {:e} vs terms {scale:e}", residual[i]
            );
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Non-finite and unreachable inputs.

proptest! {
    #![proptest_config(config(64, 0x5041_5241_0003))]

    /// A pose with a NaN or infinite component gives `NonFinite` everywhere, never a panic.
    #[test]
    fn non_finite_pose_is_non_finite_everywhere(pose in workspace_pose(), index in 0..6usize, bad in non_finite()) {
        let mut pose = pose;
        pose[index] = bad;
        let solution = ik(&pose);
        prop_assert!(solution.status.iter().all(|s| *s == LegStatus::NonFinite), "{:?}", solution.status);
        prop_assert!(solution.angles_rad.iter().all(|a| a.is_nan()));
        let p = Pose::from_array(pose);
        prop_assert_eq!(jacobians(model(), &p).unwrap_err(), KinematicsError::NonFinite);
        prop_assert_eq!(condition_number(model(), &p).unwrap_err(), KinematicsError::NonFinite);
        prop_assert_eq!(
            singularity(model(), &p, &SingularityTolerances::default()).unwrap_err(),
            KinematicsError::NonFinite
        );
        let assessment = assess_pose(model(), &p);
        prop_assert!(assessment.conditioning.joint_rates.is_infinite());
        let mut batch = [IkSolution { angles_rad: [0.0; 6], margins: [0.0; 6], status: [LegStatus::Ok; 6] }; 3];
        let poses = [model().home().to_array(), pose, model().home().to_array()];
        inverse_kinematics_batch(model(), &poses, &mut batch);
        prop_assert!(batch[0].is_ok() && batch[2].is_ok());
        prop_assert!(batch[1].status.iter().all(|s| *s == LegStatus::NonFinite));
        let assessments: Vec<PoseAssessment> = poses.iter().map(|q| assess_pose(model(), &Pose::from_array(*q))).collect();
        let check = check_trajectory(&assessments, None, &FeasibilityLimits::default());
        let failure = check.first_failure.expect("the non-finite sample fails");
        prop_assert_eq!((failure.sample, failure.reason), (1, TrajectoryFailureReason::NonFinite));
        prop_assert_eq!(check.failing_samples, 1);
    }

    /// Actuator angles with a NaN or infinite component give `NonFiniteInput` after 0 steps.
    #[test]
    fn non_finite_angles_give_non_finite_input(pose in workspace_pose(), index in 0..6usize, bad in non_finite()) {
        let mut angles = ik(&pose).angles_rad;
        angles[index] = bad;
        let failure = forward_kinematics(model(), &angles, &model().home(), &FkOptions::default()).unwrap_err();
        prop_assert_eq!((failure.status, failure.iterations), (FkStatus::NonFiniteInput, 0));
        for mode in [FkBatchMode::Cold, FkBatchMode::Chained] {
            let mut samples = [FkBatchSample::default(); 1];
            forward_kinematics_batch(model(), &[angles], &model().home(), mode, &FkOptions::default(), &mut samples);
            prop_assert_eq!(samples[0].status, FkStatus::NonFiniteInput);
            prop_assert!(samples[0].pose.iter().all(|v| v.is_nan()));
        }
    }

    /// FK from a guess with a NaN or infinite component gives `NonFiniteInput` after 0 steps,
    /// even for angles that have a solution.
    #[test]
    fn fk_from_non_finite_guess_gives_non_finite_input(pose in workspace_pose(), index in 0..6usize, bad in non_finite()) {
        let angles = ik(&pose).angles_rad;
        let mut guess = pose;
        guess[index] = bad;
        let failure = forward_kinematics(model(), &angles, &Pose::from_array(guess), &FkOptions::default()).unwrap_err();
        prop_assert_eq!((failure.status, failure.iterations), (FkStatus::NonFiniteInput, 0));
    }

    /// A workspace pose raised by 0.3 m is unreachable by every leg: negative margins, a typed
    /// error from the Jacobians and an `Unreachable` trajectory failure.
    #[test]
    fn far_poses_are_unreachable(pose in workspace_pose()) {
        let mut far = pose;
        far[2] += 0.3;
        let solution = ik(&far);
        prop_assert!(solution.status.iter().all(|s| *s == LegStatus::Unreachable), "{:?}", solution.status);
        prop_assert!(solution.margins.iter().all(|m| *m < 0.0), "{:?}", solution.margins);
        prop_assert!(!solution.is_reachable());
        let p = Pose::from_array(far);
        let unreachable = matches!(jacobians(model(), &p), Err(KinematicsError::Unreachable { .. }));
        prop_assert!(unreachable, "jacobians of a far pose");
        let check = check_trajectory(&[assess_pose(model(), &p)], None, &FeasibilityLimits::default());
        prop_assert_eq!(check.first_failure.map(|f| f.reason), Some(TrajectoryFailureReason::Unreachable));
    }
}

// ---------------------------------------------------------------------------------------------
// Batch versions equal the single-sample functions (bit for bit), serial and rayon paths.
//
// Unoptimised builds run FK at about 0.5 ms a solve, so the parallel-path tests (at least
// `PARALLEL_MIN_SAMPLES` samples) compare every [`PARALLEL_CHECK_STRIDE`]-th sample with its
// single-sample solve; the serial-path tests compare every sample. The stride divides any
// power-of-two work-item size of 8 or more, so the first sample of every parallel chain is checked.

/// Stride of the samples checked in the parallel-path batch tests.
const PARALLEL_CHECK_STRIDE: usize = 8;

/// Workspace poses with a few unreachable and non-finite ones mixed in.
fn mixed_poses(count: usize, seed: u64) -> Vec<[f64; 6]> {
    let mut poses = draw(workspace_pose(), count, seed);
    for (k, pose) in poses.iter_mut().enumerate() {
        match k % 97 {
            13 => pose[2] += 0.3,
            41 => pose[k % 6] = f64::NAN,
            _ => {}
        }
    }
    poses
}

fn check_ik_batch(count: usize, seed: u64, with_assessments: bool) {
    let poses = mixed_poses(count, seed);
    let mut solutions = vec![ik(&model().home().to_array()); count];
    inverse_kinematics_batch(model(), &poses, &mut solutions);
    for (k, pose) in poses.iter().enumerate() {
        assert!(close_ik(&solutions[k], &ik(pose)), "IK sample {k}");
    }
    if with_assessments {
        let mut assessments = vec![PoseAssessment::default(); count];
        assess_batch(model(), &poses, &mut assessments);
        for (k, pose) in poses.iter().enumerate() {
            let single = assess_pose(model(), &Pose::from_array(*pose));
            // The reach, margins and limits are the batch IK's (its lanes), the conditioning the
            // single assessment's.
            assert!(same_ik(&assessments[k].ik, &solutions[k]), "assessment sample {k}");
            assert!(close_ik(&assessments[k].ik, &single.ik), "assessment sample {k}");
            let (a, b) = (assessments[k].conditioning, single.conditioning);
            assert!(
                same_bits(&[a.joint_rates, a.platform], &[b.joint_rates, b.platform]),
                "conditioning sample {k}"
            );
        }
    }
}

#[test]
fn ik_batch_equals_single_ik_serial_path() {
    check_ik_batch(PARALLEL_MIN_SAMPLES / 16, 11, true);
}

#[test]
fn ik_batch_equals_single_ik_parallel_path() {
    check_ik_batch(PARALLEL_MIN_SAMPLES, 12, false);
}

/// Angles of thesis-nonlinear at 1 kHz, with a non-finite row every 300 samples.
fn trajectory_angles(count: usize) -> Vec<[f64; LEG_COUNT]> {
    (0..count)
        .map(|k| {
            let pose = ThesisTrajectory::Nonlinear.pose_at(k as f64 * CONTROL_PERIOD_S);
            let mut angles = inverse_kinematics(model(), &pose).angles_rad;
            if k % 300 == 150 {
                angles[k % 6] = f64::NAN;
            }
            angles
        })
        .collect()
}

/// Check a cold batch (every sample from home) against single solves, every `stride`-th sample.
fn check_fk_batch_cold(angles: &[[f64; LEG_COUNT]], stride: usize) {
    let guess = model().home();
    let mut samples = vec![FkBatchSample::default(); angles.len()];
    let options = FkOptions::default();
    forward_kinematics_batch(model(), angles, &guess, FkBatchMode::Cold, &options, &mut samples);
    for k in (0..angles.len()).step_by(stride) {
        assert!(
            same_fk_sample(&samples[k], &single_fk_sample(&angles[k], &guess)),
            "cold sample {k}: {:?}",
            samples[k]
        );
    }
    assert!(samples.iter().all(|s| matches!(s.status, FkStatus::Converged | FkStatus::NonFiniteInput)));
}

/// Check a chained batch against single solves from home, every `stride`-th sample: the same
/// verified pose (to 1e-13 m / rad, not bit-for-bit: the chain starts from a different point),
/// with at most as many iterations as the cold solve and at most 2 on a 1 kHz trajectory.
fn check_fk_batch_chained(angles: &[[f64; LEG_COUNT]], stride: usize) {
    let guess = model().home();
    let mut samples = vec![FkBatchSample::default(); angles.len()];
    let options = FkOptions::default();
    forward_kinematics_batch(model(), angles, &guess, FkBatchMode::Chained, &options, &mut samples);
    for (k, sample) in samples.iter().enumerate() {
        assert!(
            matches!(sample.status, FkStatus::Converged | FkStatus::NonFiniteInput),
            "chained sample {k} failed: {sample:?}"
        );
    }
    for k in (0..angles.len()).step_by(stride) {
        let cold = single_fk_sample(&angles[k], &guess);
        assert_eq!(samples[k].status, cold.status, "sample {k}");
        if cold.status != FkStatus::Converged {
            continue;
        }
        let gap = samples[k].pose.iter().zip(cold.pose).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        assert!(gap <= 1e-13, "chained sample {k} differs from the cold solve by {gap:e}");
        assert!(samples[k].iterations <= cold.iterations.max(2), "sample {k}: {:?} vs {cold:?}", samples[k]);
    }
}

#[test]
fn fk_batch_equals_single_fk_serial_path() {
    let angles = trajectory_angles(PARALLEL_MIN_SAMPLES / 8);
    check_fk_batch_cold(&angles, 1);
    check_fk_batch_chained(&angles, 1);
}

#[test]
fn fk_batch_equals_single_fk_parallel_path() {
    let angles = trajectory_angles(PARALLEL_MIN_SAMPLES);
    check_fk_batch_cold(&angles, PARALLEL_CHECK_STRIDE);
    check_fk_batch_chained(&angles, PARALLEL_CHECK_STRIDE);
}

// ---------------------------------------------------------------------------------------------
// The thesis trajectories (docs/design.md §3: reachable with |theta| ≤ 64° and condition ≤ 5).

/// Check every thesis trajectory sampled every `period_s` over its default duration: feasible
/// with the preset (joint speeds and time order included), `|theta|` ≤ 64° and joint-rate
/// condition number ≤ 5. Prints the figures.
fn check_thesis_trajectories(period_s: f64) {
    let limits = FeasibilityLimits { max_condition: DESIGN_MAX_CONDITION, ..FeasibilityLimits::default() };
    for &trajectory in ThesisTrajectory::VARIANTS {
        let samples = (trajectory.default_duration_s() / period_s).round() as usize + 1;
        let times_s: Vec<f64> = (0..samples).map(|k| k as f64 * period_s).collect();
        let poses: Vec<[f64; 6]> = times_s.iter().map(|t| trajectory.pose_at(*t).to_array()).collect();
        let mut assessments = vec![PoseAssessment::default(); samples];
        assess_batch(model(), &poses, &mut assessments);
        let check = check_trajectory(&assessments, Some(&times_s), &limits);
        let max_angle_deg = assessments
            .iter()
            .flat_map(|a| a.ik.angles_rad)
            .fold(0.0, |m: f64, a| m.max(a.abs()))
            .to_degrees();
        let figures = format!(
            "{} at {:.0} Hz ({samples} samples): max |theta| {max_angle_deg:.2} deg, \
             worst condition {:.3} at sample {}, worst margin {:.3}, max joint speed {:.3} rad/s",
            trajectory.name(),
            1.0 / period_s,
            check.worst_condition.0,
            check.worst_condition.1,
            check.worst_margin.0,
            check.max_joint_speed_rad_s.0
        );
        println!("{figures}");
        assert!(check.feasible(), "{figures}; first failure {:?}", check.first_failure);
        assert!(max_angle_deg <= DESIGN_MAX_ANGLE_DEG, "{figures}");
        assert!(check.worst_condition.0 <= DESIGN_MAX_CONDITION, "{figures}");
    }
}

/// Every thesis trajectory sampled at 1 kHz over its default duration is feasible with the
/// preset, within 64° and condition number 5 (docs/design.md §3).
#[test]
fn thesis_trajectories_at_1khz_are_feasible_within_64_deg_and_condition_5() {
    check_thesis_trajectories(CONTROL_PERIOD_S);
}

// ---------------------------------------------------------------------------------------------
// Conditioning sanity over the workspace (a cheap guard on the condition-number code).

proptest! {
    #![proptest_config(config(64, 0x5041_5241_0004))]

    /// Condition numbers are ≥ 1, finite on IK-ok poses, and `condition_number` equals the
    /// `joint_rates` field of `conditioning`.
    #[test]
    fn condition_numbers_are_at_least_one(pose in workspace_pose()) {
        let p = Pose::from_array(pose);
        let j = jacobians(model(), &p).map_err(|e| TestCaseError::fail(format!("{e}")))?;
        let c = conditioning(model(), &j);
        prop_assert!(c.joint_rates >= 1.0 && c.joint_rates.is_finite(), "{c:?}");
        prop_assert!(c.platform >= 1.0 && c.platform.is_finite(), "{c:?}");
        prop_assert_eq!(condition_number(model(), &p).unwrap().to_bits(), c.joint_rates.to_bits());
    }
}
