//! Batch kinematics over many poses, on all cores when the batch is large.
//!
//! Outputs are written into caller-provided slices (no allocation per sample). Below
//! [`PARALLEL_MIN_SAMPLES`] samples the work stays on the calling thread, where thread hand-off
//! would cost more than it saves.

use rayon::prelude::*;

#[cfg(doc)]
use super::feasibility::assess_pose;
use super::feasibility::PoseAssessment;
use super::fk::{forward_kinematics, FkFailure, FkOptions, FkSolution, FkStatus};
use super::ik::IkSolution;
use super::jacobian::{conditioning, jacobians, Conditioning};
use super::simd_ik::{inverse_kinematics_angles, inverse_kinematics_lanes, LANES};
use super::simd_lanes::SimdLevel;
use super::simd_ups::ups_inverse_kinematics_lanes;
use super::ups::{self, UpsIkSolution, UpsPoseAssessment};
use crate::model::{RobotModel, LEG_COUNT};
use crate::model_ups::UpsModel;
use crate::pose::Pose;

/// Batches at least this long are split across the rayon thread pool.
pub const PARALLEL_MIN_SAMPLES: usize = 4096;

/// Samples per parallel work item.
const CHUNK_SAMPLES: usize = 1024;

/// `work` on `inputs` into `outputs`: over the rayon pool in [`CHUNK_SAMPLES`] chunks when the
/// batch has at least [`PARALLEL_MIN_SAMPLES`] samples, else at once on the calling thread.
fn in_chunks<I: Sync, O: Send>(inputs: &[I], outputs: &mut [O], work: impl Fn(&[I], &mut [O]) + Sync + Send) {
    in_chunks_all(inputs, outputs, |inp, out| {
        work(inp, out);
        true
    });
}

/// [`in_chunks`] for a `work` that says whether its chunk is all good: whether every chunk is.
fn in_chunks_all<I: Sync, O: Send>(
    inputs: &[I],
    outputs: &mut [O],
    work: impl Fn(&[I], &mut [O]) -> bool + Sync + Send,
) -> bool {
    assert_eq!(inputs.len(), outputs.len(), "batch input and output lengths differ");
    if inputs.len() >= PARALLEL_MIN_SAMPLES {
        outputs
            .par_chunks_mut(CHUNK_SAMPLES)
            .zip(inputs.par_chunks(CHUNK_SAMPLES))
            .map(|(out, inp)| work(inp, out))
            .reduce(|| true, |a, b| a && b)
    } else {
        work(inputs, outputs)
    }
}

/// IK of every pose `(x, y, z, alpha, beta, gamma)` (m, rad) into `solutions`.
///
/// # Panics
/// If `poses` and `solutions` differ in length.
pub fn inverse_kinematics_batch(model: &RobotModel, poses: &[[f64; 6]], solutions: &mut [IkSolution]) {
    // LANES poses per instruction (simd_ik.rs), on every core for a large batch.
    let (legs, level) = (model.legs(), SimdLevel::detected());
    in_chunks(poses, solutions, |inp, out| inverse_kinematics_lanes(legs, inp, out, level));
}

/// The IK angles (rad) of every pose into `angles`, and whether every leg of every pose is ok
/// (reachable within its limits): the strict IK, without margins and statuses.
///
/// # Panics
/// If `poses` and `angles` differ in length.
pub fn inverse_kinematics_angles_batch(
    model: &RobotModel,
    poses: &[[f64; 6]],
    angles: &mut [[f64; LEG_COUNT]],
) -> bool {
    assert_eq!(poses.len(), angles.len(), "batch input and output lengths differ");
    let (legs, level) = (model.legs(), SimdLevel::detected());
    in_chunks_all(poses, angles, |inp, out| inverse_kinematics_angles(legs, inp, out, level))
}

/// The 6-UPS IK (strut lengths, stroke and cone checks) of every pose into `solutions`, in the
/// lanes of `simd_ups.rs`, on every core for a large batch.
///
/// # Panics
/// If `poses` and `solutions` differ in length.
pub fn ups_inverse_kinematics_batch(model: &UpsModel, poses: &[[f64; 6]], solutions: &mut [UpsIkSolution]) {
    let (legs, level) = (model.legs(), SimdLevel::detected());
    in_chunks(poses, solutions, |inp, out| ups_inverse_kinematics_lanes(legs, inp, out, level));
}

/// The 6-UPS strut readings (m) of every pose into `joints`, and whether every leg of every pose
/// is ok (within its stroke and cones): the strict UPS IK, the values of
/// [`ups_inverse_kinematics_batch`] bit for bit, without their cones and statuses in memory.
///
/// # Panics
/// If `poses` and `joints` differ in length.
pub fn ups_joints_strict_batch(
    model: &UpsModel,
    poses: &[[f64; 6]],
    joints: &mut [[f64; LEG_COUNT]],
) -> bool {
    assert_eq!(poses.len(), joints.len(), "batch input and output lengths differ");
    let (legs, level) = (model.legs(), SimdLevel::detected());
    let strict = |poses: &[[f64; 6]], joints: &mut [[f64; LEG_COUNT]]| {
        let mut solutions = [UpsIkSolution::default(); LANES];
        let mut all_ok = true;
        for (poses, joints) in poses.chunks(LANES).zip(joints.chunks_mut(LANES)) {
            let solutions = &mut solutions[..poses.len()];
            ups_inverse_kinematics_lanes(legs, poses, solutions, level);
            for (joint, solution) in joints.iter_mut().zip(solutions.iter()) {
                *joint = solution.joints_m();
                all_ok &= solution.is_ok();
            }
        }
        all_ok
    };
    in_chunks_all(poses, joints, strict)
}

/// Feasibility assessment of every pose into `assessments`: the reach, margins and limits from the
/// batch IK's lanes ([`inverse_kinematics_batch`]'s results, bit for bit), the conditioning pose
/// by pose ([`assess_pose`]'s, bit for bit).
///
/// # Panics
/// If `poses` and `assessments` differ in length.
pub fn assess_batch(model: &RobotModel, poses: &[[f64; 6]], assessments: &mut [PoseAssessment]) {
    let (legs, level) = (model.legs(), SimdLevel::detected());
    in_chunks(poses, assessments, |inp, out| {
        let mut solutions = [IkSolution::default(); LANES];
        for (poses, out) in inp.chunks(LANES).zip(out.chunks_mut(LANES)) {
            let solutions = &mut solutions[..poses.len()];
            inverse_kinematics_lanes(legs, poses, solutions, level);
            for ((assessment, pose), ik) in out.iter_mut().zip(poses).zip(solutions.iter()) {
                let found = jacobians(model, &Pose::from_array(*pose));
                let conditioning = conditioning_or_infinite(found, |found| conditioning(model, found));
                *assessment = PoseAssessment { ik: *ik, conditioning };
            }
        }
    });
}

/// [`assess_batch`] of a 6-UPS robot: the strokes and cones from the batch IK's lanes
/// ([`ups_inverse_kinematics_batch`]'s results), the conditioning pose by pose
/// ([`ups::assess_pose`]'s, bit for bit).
///
/// # Panics
/// If `poses` and `assessments` differ in length.
pub fn ups_assess_batch(model: &UpsModel, poses: &[[f64; 6]], assessments: &mut [UpsPoseAssessment]) {
    let (legs, level) = (model.legs(), SimdLevel::detected());
    in_chunks(poses, assessments, |inp, out| {
        let mut solutions = [UpsIkSolution::default(); LANES];
        for (poses, out) in inp.chunks(LANES).zip(out.chunks_mut(LANES)) {
            let solutions = &mut solutions[..poses.len()];
            ups_inverse_kinematics_lanes(legs, poses, solutions, level);
            for ((assessment, pose), ik) in out.iter_mut().zip(poses).zip(solutions.iter()) {
                let found = ups::jacobians(model, &Pose::from_array(*pose));
                let conditioning = conditioning_or_infinite(found, |found| ups::conditioning(model, found));
                *assessment = UpsPoseAssessment { ik: *ik, conditioning };
            }
        }
    });
}

/// The conditioning of found Jacobians; both infinite when they could not be formed (as
/// [`assess_pose`]).
fn conditioning_or_infinite<J, E>(found: Result<J, E>, of: impl Fn(&J) -> Conditioning) -> Conditioning {
    match found {
        Ok(found) => of(&found),
        Err(_) => Conditioning { joint_rates: f64::INFINITY, platform: f64::INFINITY },
    }
}

/// How a batch of forward-kinematics solves picks its starting points.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FkBatchMode {
    /// Every solve starts from the guess (independent samples).
    Cold,
    /// A trajectory, solved in order on the calling thread: each solve starts from the quadratic
    /// extrapolation of the three previous solutions (fewer at the start and after a failure;
    /// the guess for the first sample); a solve that fails from there is retried from the
    /// previous solution and then from the guess.
    Chained,
}

/// One sample of a batch forward-kinematics solve.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FkBatchSample {
    /// The pose (m, rad); all NaN when `status` is not `Converged`.
    pub pose: [f64; 6],
    /// Newton steps taken.
    pub iterations: u32,
    /// Outcome.
    pub status: FkStatus,
}

impl FkBatchSample {
    /// The sample of one FK solve: its pose and Newton steps, or a NaN pose with the failure's
    /// steps and status.
    pub fn from_result(result: &Result<FkSolution, FkFailure>) -> Self {
        match result {
            Ok(solution) => FkBatchSample {
                pose: solution.pose.to_array(),
                iterations: solution.iterations,
                status: FkStatus::Converged,
            },
            Err(failure) => {
                FkBatchSample { pose: [f64::NAN; 6], iterations: failure.iterations, status: failure.status }
            }
        }
    }
}

impl Default for FkBatchSample {
    fn default() -> Self {
        Self { pose: [f64::NAN; 6], iterations: 0, status: FkStatus::NotConverged }
    }
}

fn solve_samples(
    model: &RobotModel,
    angles: &[[f64; LEG_COUNT]],
    guess: &Pose,
    mode: FkBatchMode,
    options: &FkOptions,
    out: &mut [FkBatchSample],
) {
    // In a chain, the last three solutions predict the next pose by quadratic extrapolation: on a
    // 1 kHz trajectory the prediction is within ~1e-10 m, so one Newton step converges.
    let mut previous: [Option<Pose>; 3] = [None, None, None];
    for (sample, angle) in out.iter_mut().zip(angles) {
        let predicted = match (mode, previous) {
            (FkBatchMode::Chained, [Some(p0), Some(p1), Some(p2)]) => {
                Some(Pose::from_vector(&(3.0 * (p0.to_vector() - p1.to_vector()) + p2.to_vector())))
            }
            (FkBatchMode::Chained, [Some(p0), Some(p1), None]) => {
                Some(Pose::from_vector(&(2.0 * p0.to_vector() - p1.to_vector())))
            }
            _ => None,
        };
        // A batch that is not a smooth trajectory can make the prediction worse than the last
        // solution: then fall back to the last solution, then to the guess.
        let fallbacks = [predicted, previous[0], Some(*guess)];
        let mut result = Err(FkFailure { status: FkStatus::NotConverged, iterations: 0 });
        for start in fallbacks.iter().flatten() {
            result = forward_kinematics(model, angle, start, options);
            if result.is_ok() || matches!(result, Err(FkFailure { status: FkStatus::NonFiniteInput, .. })) {
                break;
            }
        }
        *sample = FkBatchSample::from_result(&result);
        if mode == FkBatchMode::Chained {
            previous = match result {
                Ok(solution) => [Some(solution.pose), previous[0], previous[1]],
                Err(_) => [previous[0], None, None],
            };
        }
    }
}

/// FK of every row of `angles` (rad) into `samples`.
///
/// # Panics
/// If `angles` and `samples` differ in length.
pub fn forward_kinematics_batch(
    model: &RobotModel,
    angles: &[[f64; LEG_COUNT]],
    guess: &Pose,
    mode: FkBatchMode,
    options: &FkOptions,
    samples: &mut [FkBatchSample],
) {
    assert_eq!(angles.len(), samples.len(), "batch input and output lengths differ");
    // A chain is sequential by nature; independent solves go to the thread pool.
    if mode == FkBatchMode::Cold && angles.len() >= PARALLEL_MIN_SAMPLES {
        samples
            .par_chunks_mut(CHUNK_SAMPLES)
            .zip(angles.par_chunks(CHUNK_SAMPLES))
            .for_each(|(out, inp)| solve_samples(model, inp, guess, mode, options, out));
    } else {
        solve_samples(model, angles, guess, mode, options, samples);
    }
}
