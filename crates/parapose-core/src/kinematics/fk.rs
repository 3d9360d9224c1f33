//! Forward kinematics: damped Newton–Raphson on the six closure equations, verified by IK.
//!
//! For fixed actuator angles the crank tips `T_i` are fixed, and the pose solves
//! `f_i(pose) = |p + R a_i − T_i|² − L_AT,i² = 0`. Each iteration solves `J_x Δ = −f` (LU of the
//! analytic 6×6 Jacobian) and halves the step until the residual norm decreases. The result is
//! accepted only when `IK(pose)` reproduces the input angles: that selects the assembly mode the
//! IK branches describe (the thesis's "numerical verification"). Bounded work, no allocation.

use nalgebra::Vector3;

use super::ik::{inverse_kinematics, wrap_angle};
use super::jacobian::{closure_residual, closure_residual_and_jacobian};
use crate::model::{RobotModel, LEG_COUNT};
use crate::pose::Pose;

/// Settings of the forward-kinematics solver.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FkOptions {
    /// Newton steps at most.
    pub max_iterations: u32,
    /// Converged when every leg-length error `|f_i| / (2 L_AT,i)` is at most this, m.
    pub tolerance_m: f64,
    /// Step halvings at most per iteration before the solve is declared stalled.
    pub max_step_halvings: u32,
    /// Verification: `|IK(pose) − θ|` per leg at most this, rad. A leg-length error of
    /// `tolerance_m` moves an angle by about `tolerance_m / L_BT` (more near a serial
    /// singularity), so keep this well above `tolerance_m / L_BT`.
    pub verify_tolerance_rad: f64,
}

impl Default for FkOptions {
    fn default() -> Self {
        Self { max_iterations: 50, tolerance_m: 1e-14, max_step_halvings: 30, verify_tolerance_rad: 1e-9 }
    }
}

/// Outcome code of a forward-kinematics solve; stable numbers for the FFI and logs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u8)]
pub enum FkStatus {
    /// Converged and verified.
    Converged = 0,
    /// An input angle or the guess is NaN or infinite.
    NonFiniteInput = 1,
    /// `max_iterations` reached without convergence.
    NotConverged = 2,
    /// The platform Jacobian is singular at an iterate (parallel singularity).
    Singular = 3,
    /// Converged to a pose whose IK does not give the input angles (another assembly mode or a
    /// pose outside the IK branches).
    VerificationFailed = 4,
    /// No step length reduced the residual (the guess is too far, or no solution exists).
    Stalled = 5,
}

impl FkStatus {
    /// Stable snake-case name.
    pub fn name(self) -> &'static str {
        match self {
            FkStatus::Converged => "converged",
            FkStatus::NonFiniteInput => "non_finite_input",
            FkStatus::NotConverged => "not_converged",
            FkStatus::Singular => "singular",
            FkStatus::VerificationFailed => "verification_failed",
            FkStatus::Stalled => "stalled",
        }
    }
}

/// A verified forward-kinematics solution (angles wrapped to `(−π, π]`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FkSolution {
    /// The platform pose, m and rad.
    pub pose: Pose,
    /// Newton steps taken.
    pub iterations: u32,
    /// Largest leg-length error at the solution, m.
    pub residual_m: f64,
}

/// A failed forward-kinematics solve. It carries no pose: a pose that failed is never returned.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
#[error("forward kinematics failed: {} after {iterations} iterations", status.name())]
pub struct FkFailure {
    /// Why it failed (never `Converged`).
    pub status: FkStatus,
    /// Newton steps taken.
    pub iterations: u32,
}

fn leg_length_error_m(model: &RobotModel, residual: &nalgebra::Vector6<f64>) -> f64 {
    model
        .legs()
        .iter()
        .zip(residual.iter())
        .map(|(leg, f)| (f / (2.0 * leg.l_at_m)).abs())
        .fold(0.0, f64::max)
}

/// Solve the pose for actuator angles `angles_rad`, starting from `guess`.
pub fn forward_kinematics(
    model: &RobotModel,
    angles_rad: &[f64; LEG_COUNT],
    guess: &Pose,
    options: &FkOptions,
) -> Result<FkSolution, FkFailure> {
    let fail = |status, iterations| Err(FkFailure { status, iterations });
    if !(angles_rad.iter().all(|a| a.is_finite()) && guess.is_finite()) {
        return fail(FkStatus::NonFiniteInput, 0);
    }
    let mut tips = [Vector3::zeros(); LEG_COUNT];
    for (index, leg) in model.legs().iter().enumerate() {
        tips[index] = leg.crank_tip(angles_rad[index]);
    }
    let mut pose = *guess;
    let mut iterations = 0;
    // The residual at the current iterate: the accepted line-search candidate's, so each Newton
    // step costs one Jacobian and (normally) one residual evaluation.
    let mut residual = closure_residual(model, &pose, &tips);
    loop {
        let error_m = leg_length_error_m(model, &residual);
        if !error_m.is_finite() {
            return fail(FkStatus::Stalled, iterations);
        }
        if error_m <= options.tolerance_m {
            pose.rpy_rad = pose.rpy_rad.map(wrap_angle);
            return verify(model, angles_rad, pose, iterations, error_m, options);
        }
        if iterations >= options.max_iterations {
            return fail(FkStatus::NotConverged, iterations);
        }
        let (_, jacobian) = closure_residual_and_jacobian(model, &pose, &tips);
        let Some(step) = jacobian.lu().solve(&(-residual)) else {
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
            let candidate_residual = closure_residual(model, &candidate, &tips);
            if candidate_residual.norm() < norm {
                pose = candidate;
                residual = candidate_residual;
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

fn verify(
    model: &RobotModel,
    angles_rad: &[f64; LEG_COUNT],
    pose: Pose,
    iterations: u32,
    residual_m: f64,
    options: &FkOptions,
) -> Result<FkSolution, FkFailure> {
    let ik = inverse_kinematics(model, &pose);
    let reproduced = ik.is_reachable()
        && ik
            .angles_rad
            .iter()
            .zip(angles_rad)
            .all(|(solved, given)| wrap_angle(solved - given).abs() <= options.verify_tolerance_rad);
    if reproduced {
        Ok(FkSolution { pose, iterations, residual_m })
    } else {
        Err(FkFailure { status: FkStatus::VerificationFailed, iterations })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::presets::thesis_spec;

    #[test]
    fn round_trip_from_home() {
        let model = RobotModel::new(&thesis_spec()).unwrap();
        let target = Pose::from_array([0.012, -0.009, 0.127, 0.02, -0.018, 0.045]);
        let angles = inverse_kinematics(&model, &target).angles_rad;
        let solution = forward_kinematics(&model, &angles, &model.home(), &FkOptions::default()).unwrap();
        let error = (solution.pose.to_vector() - target.to_vector()).abs().max();
        assert!(error < 1e-12, "{error}");
        assert!(solution.iterations <= 8);
    }

    #[test]
    fn mirrored_assembly_is_not_returned() {
        // From a guess below the crank planes Newton lands on the mirror image of home, which
        // has the same angles; verification must refuse it.
        let model = RobotModel::new(&thesis_spec()).unwrap();
        let angles = inverse_kinematics(&model, &model.home()).angles_rad;
        let below = Pose::from_array([0.0; 6]);
        let result = forward_kinematics(&model, &angles, &below, &FkOptions::default());
        match result {
            Ok(solution) => {
                assert!((solution.pose.to_vector() - model.home().to_vector()).abs().max() < 1e-12)
            }
            Err(failure) => assert_eq!(failure.status, FkStatus::VerificationFailed),
        }
    }

    #[test]
    fn non_finite_input_fails_without_iterating() {
        let model = RobotModel::new(&thesis_spec()).unwrap();
        let mut angles = [0.0; 6];
        angles[3] = f64::INFINITY;
        let failure = forward_kinematics(&model, &angles, &model.home(), &FkOptions::default()).unwrap_err();
        assert_eq!((failure.status, failure.iterations), (FkStatus::NonFiniteInput, 0));
    }

    #[test]
    fn impossible_angles_do_not_converge_and_return_no_pose() {
        // Cranks all pointing outwards by 170 degrees: no platform pose closes the loops.
        let model = RobotModel::new(&thesis_spec()).unwrap();
        let angles = [2.96, -2.96, 2.96, -2.96, 2.96, -2.96];
        let failure = forward_kinematics(&model, &angles, &model.home(), &FkOptions::default()).unwrap_err();
        assert_ne!(failure.status, FkStatus::Converged);
    }
}
