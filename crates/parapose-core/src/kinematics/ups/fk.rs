//! Forward kinematics of a 6-UPS robot: damped Newton on `q_i(pose) − q_i = 0`, verified.
//!
//! Each iteration solves `(dq/dpose) Δ = −f` with the analytic Jacobian of `jacobian.rs` (the
//! struts' lines mapped to the roll/pitch/yaw rates) by the RSS solver's LU, and halves the step
//! until the residual norm decreases. A converged pose is accepted only when its IK reproduces
//! the input joints and the line Jacobian's determinant has the sign it has at home (the same
//! assembly mode: the platform mirrored through the base plane has the same strut lengths).
//! Bounded work, no allocation.

use nalgebra::Vector6;

use super::ik::strut_joints_m;
use super::jacobian::{assembly_sign, StrutEval};
use crate::kinematics::fk::lu_solve;
use crate::kinematics::{wrap_angle, FkFailure, FkSolution, FkStatus};
use crate::model::LEG_COUNT;
use crate::model_ups::UpsModel;
use crate::pose::Pose;

/// Settings of the 6-UPS forward-kinematics solver.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UpsFkOptions {
    /// Newton steps at most.
    pub max_iterations: u32,
    /// Converged when every strut's error `|q_i(pose) − q_i|` is at most this, m.
    pub tolerance_m: f64,
    /// Step halvings at most per iteration before the solve is declared stalled.
    pub max_step_halvings: u32,
    /// Verification: `|IK(pose) − q|` per leg at most this, m.
    pub verify_tolerance_m: f64,
}

impl Default for UpsFkOptions {
    fn default() -> Self {
        // 1e-14 m is about 50 ulp of a 0.75 m strut: reached in one step past the quadratic phase.
        Self { max_iterations: 30, tolerance_m: 1e-14, max_step_halvings: 30, verify_tolerance_m: 1e-11 }
    }
}

fn largest_error_m(residual_m: &Vector6<f64>) -> f64 {
    residual_m.iter().map(|f| f.abs()).fold(0.0, f64::max)
}

/// Solve the pose for the joint values `joints_m` (m), starting from `guess`.
pub fn forward_kinematics(
    model: &UpsModel,
    joints_m: &[f64; LEG_COUNT],
    guess: &Pose,
    options: &UpsFkOptions,
) -> Result<FkSolution, FkFailure> {
    let fail = |status, iterations| Err(FkFailure { status, iterations });
    if !(joints_m.iter().all(|q| q.is_finite()) && guess.is_finite()) {
        return fail(FkStatus::NonFiniteInput, 0);
    }
    let mut pose = *guess;
    let mut iterations = 0;
    // Two slots, the current iterate's and the line search's candidate, so accepting copies nothing.
    let mut evals = [StrutEval::unevaluated(); 2];
    evals[0].update(model, &pose, joints_m);
    let mut current = 0;
    loop {
        let residual = evals[current].residual_m;
        let error_m = largest_error_m(&residual);
        if !error_m.is_finite() {
            return fail(FkStatus::Stalled, iterations);
        }
        if error_m <= options.tolerance_m {
            pose.rpy_rad = pose.rpy_rad.map(wrap_angle);
            return verify(model, joints_m, pose, &evals[current], iterations, error_m, options);
        }
        if iterations >= options.max_iterations {
            return fail(FkStatus::NotConverged, iterations);
        }
        let Some(step) = lu_solve(&evals[current].pose_rows(), &(-residual)) else {
            return fail(FkStatus::Singular, iterations);
        };
        if !step.iter().all(|v| v.is_finite()) {
            return fail(FkStatus::Singular, iterations);
        }
        let norm = residual.norm();
        let start = pose.to_vector();
        let mut scale = 1.0;
        let mut halvings = 0;
        loop {
            let candidate = Pose::from_vector(&(start + scale * step));
            let other = 1 - current;
            evals[other].update(model, &candidate, joints_m);
            if evals[other].residual_m.norm() < norm {
                pose = candidate;
                current = other;
                break;
            }
            if halvings >= options.max_step_halvings {
                return fail(FkStatus::Stalled, iterations);
            }
            halvings += 1;
            scale *= 0.5;
        }
        iterations += 1;
    }
}

/// Accept `pose` when its IK reproduces `joints_m` and it is in the home's assembly mode;
/// `eval` is the converged iterate's (the pose before its angles were wrapped: the same
/// rotation, so the same lines).
fn verify(
    model: &UpsModel,
    joints_m: &[f64; LEG_COUNT],
    pose: Pose,
    eval: &StrutEval,
    iterations: u32,
    residual_m: f64,
    options: &UpsFkOptions,
) -> Result<FkSolution, FkFailure> {
    let reproduced = strut_joints_m(model, &pose)
        .iter()
        .zip(joints_m)
        .all(|(solved, given)| (solved - given).abs() <= options.verify_tolerance_m);
    if reproduced && assembly_sign(&eval.line_rows()) == model.assembly_sign() {
        Ok(FkSolution { pose, iterations, residual_m })
    } else {
        Err(FkFailure { status: FkStatus::VerificationFailed, iterations })
    }
}
