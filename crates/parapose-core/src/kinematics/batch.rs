//! Batch kinematics over many poses, on all cores when the batch is large.
//!
//! Outputs are written into caller-provided slices (no allocation per sample). Below
//! [`PARALLEL_MIN_SAMPLES`] samples the work stays on the calling thread, where thread hand-off
//! would cost more than it saves.

use rayon::prelude::*;

use super::feasibility::{assess_pose, PoseAssessment};
use super::fk::{forward_kinematics, FkFailure, FkOptions, FkSolution, FkStatus};
use super::ik::IkSolution;
use super::simd_ik::{inverse_kinematics_angles, inverse_kinematics_lanes};
use super::simd_lanes::SimdLevel;
use crate::model::{RobotModel, LEG_COUNT};
use crate::pose::Pose;

/// Batches at least this long are split across the rayon thread pool.
pub const PARALLEL_MIN_SAMPLES: usize = 4096;

/// Samples per parallel work item.
const CHUNK_SAMPLES: usize = 1024;

fn for_each_sample<I: Sync, O: Send>(inputs: &[I], outputs: &mut [O], work: impl Fn(&I) -> O + Sync + Send) {
    assert_eq!(inputs.len(), outputs.len(), "batch input and output lengths differ");
    if inputs.len() >= PARALLEL_MIN_SAMPLES {
        outputs.par_chunks_mut(CHUNK_SAMPLES).zip(inputs.par_chunks(CHUNK_SAMPLES)).for_each(|(out, inp)| {
            for (o, i) in out.iter_mut().zip(inp) {
                *o = work(i);
            }
        });
    } else {
        for (o, i) in outputs.iter_mut().zip(inputs) {
            *o = work(i);
        }
    }
}

/// IK of every pose `(x, y, z, alpha, beta, gamma)` (m, rad) into `solutions`.
///
/// # Panics
/// If `poses` and `solutions` differ in length.
pub fn inverse_kinematics_batch(model: &RobotModel, poses: &[[f64; 6]], solutions: &mut [IkSolution]) {
    assert_eq!(poses.len(), solutions.len(), "batch input and output lengths differ");
    // LANES poses per instruction (simd_ik.rs), on every core for a large batch.
    let (legs, level) = (model.legs(), SimdLevel::detected());
    if poses.len() >= PARALLEL_MIN_SAMPLES {
        solutions.par_chunks_mut(CHUNK_SAMPLES).zip(poses.par_chunks(CHUNK_SAMPLES)).for_each(
            |(out, inp)| {
                inverse_kinematics_lanes(legs, inp, out, level);
            },
        );
    } else {
        inverse_kinematics_lanes(legs, poses, solutions, level);
    }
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
    if poses.len() >= PARALLEL_MIN_SAMPLES {
        angles
            .par_chunks_mut(CHUNK_SAMPLES)
            .zip(poses.par_chunks(CHUNK_SAMPLES))
            .map(|(out, inp)| inverse_kinematics_angles(legs, inp, out, level))
            .reduce(|| true, |a, b| a && b)
    } else {
        inverse_kinematics_angles(legs, poses, angles, level)
    }
}

/// Feasibility assessment (IK, margins, conditioning) of every pose into `assessments`.
///
/// # Panics
/// If `poses` and `assessments` differ in length.
pub fn assess_batch(model: &RobotModel, poses: &[[f64; 6]], assessments: &mut [PoseAssessment]) {
    for_each_sample(poses, assessments, |pose| assess_pose(model, &Pose::from_array(*pose)));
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
