//! Batch kinematics over many poses, on all cores when the batch is large.
//!
//! Outputs are written into caller-provided slices (no allocation per sample). Below
//! [`PARALLEL_MIN_SAMPLES`] samples the work stays on the calling thread, where thread hand-off
//! would cost more than it saves.

use rayon::prelude::*;

use super::feasibility::{assess_pose, PoseAssessment};
use super::fk::{forward_kinematics, FkOptions, FkStatus};
use super::ik::{inverse_kinematics, IkSolution};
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
    for_each_sample(poses, solutions, |pose| inverse_kinematics(model, &Pose::from_array(*pose)));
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
    /// Each solve starts from the previous sample's solution (a trajectory); the first sample,
    /// and the first of each parallel chunk, starts from the guess; after a failure the chain
    /// restarts from the last solution or the guess.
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

impl Default for FkBatchSample {
    fn default() -> Self {
        Self { pose: [f64::NAN; 6], iterations: 0, status: FkStatus::NotConverged }
    }
}

fn solve_chain(
    model: &RobotModel,
    angles: &[[f64; LEG_COUNT]],
    guess: &Pose,
    mode: FkBatchMode,
    options: &FkOptions,
    out: &mut [FkBatchSample],
) {
    let mut start = *guess;
    for (sample, angle) in out.iter_mut().zip(angles) {
        *sample = match forward_kinematics(model, angle, &start, options) {
            Ok(solution) => {
                if mode == FkBatchMode::Chained {
                    start = solution.pose;
                }
                FkBatchSample { pose: solution.pose.to_array(), iterations: solution.iterations, status: FkStatus::Converged }
            }
            Err(failure) => FkBatchSample { pose: [f64::NAN; 6], iterations: failure.iterations, status: failure.status },
        };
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
    if angles.len() >= PARALLEL_MIN_SAMPLES {
        samples
            .par_chunks_mut(CHUNK_SAMPLES)
            .zip(angles.par_chunks(CHUNK_SAMPLES))
            .for_each(|(out, inp)| solve_chain(model, inp, guess, mode, options, out));
    } else {
        solve_chain(model, angles, guess, mode, options, samples);
    }
}
