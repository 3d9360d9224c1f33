//! Kinematics of the 6-UPS (Stewart–Gough) robot (docs/design.md §3b): closed-form IK of the
//! strut readings, verified damped-Newton FK, line and pose Jacobians, parallel singularities,
//! and the feasibility of poses and whole trajectories under the stroke and cone limits.
//!
//! The same shapes as the RSS kinematics one level up (`FkSolution`, `FkFailure`,
//! `Conditioning`, `SingularityKind`), with joint values in m instead of rad.

mod build;
mod feasibility;
mod fk;
mod ik;
mod jacobian;

pub use feasibility::{
    assess_pose, check_trajectory, UpsFeasibilityLimits, UpsPoseAssessment, UpsTrajectoryCheck,
    UpsTrajectoryFailure, UpsTrajectoryFailureReason,
};
pub use fk::{forward_kinematics, UpsFkOptions};
pub(crate) use ik::inverse_kinematics_of_legs;
pub use ik::{
    inverse_kinematics, solve_ups_leg, strut_joints_m, UpsIkSolution, UpsLegSolution, UpsLegStatus,
};
pub use jacobian::{
    condition_number, conditioning, jacobians, singularity, UpsJacobians, UpsSingularityReport,
};

#[cfg(test)]
mod tests;
