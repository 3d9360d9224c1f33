//! Kinematics of the 6-RSS robot: closed-form IK, verified Newton FK, Jacobians, singularities,
//! feasibility and workspace assessment, and their batch versions.

mod batch;
mod build;
mod feasibility;
mod fk;
mod ik;
mod jacobian;
mod simd_ik;
mod simd_lanes;
mod simd_math;
mod simd_ups;
pub mod ups;

pub use batch::{
    assess_batch, forward_kinematics_batch, inverse_kinematics_angles_batch, inverse_kinematics_batch,
    ups_assess_batch, ups_inverse_kinematics_batch, ups_joints_strict_batch, FkBatchMode, FkBatchSample,
    PARALLEL_MIN_SAMPLES,
};
pub use feasibility::{
    assess_pose, check_trajectory, FeasibilityLimits, PoseAssessment, TrajectoryCheck, TrajectoryFailure,
    TrajectoryFailureReason,
};
pub use fk::{forward_kinematics, FkFailure, FkOptions, FkSolution, FkStatus};
// The FK that also returns its verifying IK (the simulator reuses it as the controller's IK of
// the same pose).
pub(crate) use fk::forward_kinematics_verified;
pub use ik::{inverse_kinematics, solve_leg, wrap_angle, IkSolution, LegSolution, LegStatus};
pub use simd_ik::{inverse_kinematics_angles, inverse_kinematics_lanes, LANES};
pub use simd_lanes::SimdLevel;
pub use simd_ups::ups_inverse_kinematics_lanes;
/// The branch-free lane math of the SIMD batch IK, public for its accuracy tests.
pub mod lane_math {
    pub use super::simd_math::{atan2, map_slices, sin_cos, LaneFunction, SIN_COS_MAX_ABS_RAD};
}
pub use jacobian::{
    condition_number, conditioning, jacobians, singularity, Conditioning, Jacobians, SingularityKind,
    SingularityReport, SingularityTolerances,
};

/// Why a pose-level kinematic quantity could not be computed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
pub enum KinematicsError {
    /// The pose has a NaN or infinite component.
    #[error("the pose is not finite")]
    NonFinite,
    /// A leg cannot reach the pose.
    #[error("leg {} cannot reach the pose", leg + 1)]
    Unreachable {
        /// Leg index, 0-based.
        leg: usize,
    },
    /// A leg is at a serial singularity (crank and coupler aligned).
    #[error("leg {} is at a serial singularity (crank and coupler aligned)", leg + 1)]
    SerialSingularity {
        /// Leg index, 0-based.
        leg: usize,
    },
}
