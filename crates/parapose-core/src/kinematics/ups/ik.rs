//! Closed-form inverse kinematics of a 6-UPS robot (docs/design.md §3b): the strut reading
//! `q_i = |p + R a_i − B_i| + o_i` (m), unique, with the stroke and the passive joints' cones
//! checked per leg. The cone tests compare cosines (no `acos` on the hot path); the angles are
//! computed on request ([`UpsLegSolution::base_cone_rad`]).

use nalgebra::{Matrix3, Vector3};

use crate::model::LEG_COUNT;
use crate::model_ups::{UpsLeg, UpsModel};
use crate::pose::Pose;

/// Status of one strut leg for one pose, in the order the checks run.
#[derive(Clone, Copy, Debug, PartialEq, Eq, strum::IntoStaticStr, strum::VariantArray)]
#[strum(serialize_all = "snake_case")]
#[repr(u8)]
pub enum UpsLegStatus {
    /// Within the stroke and both cone limits.
    Ok = 0,
    /// The joint value lies outside the stroke.
    OutsideStroke = 1,
    /// The strut tilts past the base joint's cone limit.
    BaseCone = 2,
    /// The strut tilts past the platform joint's cone limit.
    PlatformCone = 3,
    /// The pose has a NaN or infinite component, or puts `A_i` on `B_i` (no strut direction).
    NonFinite = 4,
}

impl UpsLegStatus {
    /// Stable snake-case name.
    pub fn name(self) -> &'static str {
        self.into()
    }
}

/// Inverse kinematics of one strut leg.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UpsLegSolution {
    /// Joint value `|A_i − B_i| + o_i`, m (NaN when `NonFinite`).
    pub joint_m: f64,
    /// Cosine of the angle between the strut and the base joint's neutral axis.
    pub base_cone_cos: f64,
    /// Cosine of the angle between the strut and the platform joint's neutral axis.
    pub platform_cone_cos: f64,
    /// Stroke and cone status.
    pub status: UpsLegStatus,
}

impl UpsLegSolution {
    /// The base joint's cone angle, rad in `[0, π]`.
    pub fn base_cone_rad(&self) -> f64 {
        self.base_cone_cos.clamp(-1.0, 1.0).acos()
    }

    /// The platform joint's cone angle, rad in `[0, π]`.
    pub fn platform_cone_rad(&self) -> f64 {
        self.platform_cone_cos.clamp(-1.0, 1.0).acos()
    }
}

/// Inverse kinematics of the six struts for one pose.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UpsIkSolution {
    /// Per leg.
    pub legs: [UpsLegSolution; LEG_COUNT],
}

impl Default for UpsIkSolution {
    /// The solution of a non-finite pose: NaN values, every leg `NonFinite`.
    fn default() -> Self {
        Self { legs: [NON_FINITE_LEG; LEG_COUNT] }
    }
}

impl UpsIkSolution {
    /// The six joint values, m.
    pub fn joints_m(&self) -> [f64; LEG_COUNT] {
        self.legs.map(|leg| leg.joint_m)
    }

    /// The six statuses.
    pub fn status(&self) -> [UpsLegStatus; LEG_COUNT] {
        self.legs.map(|leg| leg.status)
    }

    /// True when every leg is within its stroke and cone limits.
    pub fn is_ok(&self) -> bool {
        self.legs.iter().all(|leg| leg.status == UpsLegStatus::Ok)
    }

    /// True when every joint value is finite (limits ignored).
    pub fn is_finite(&self) -> bool {
        self.legs.iter().all(|leg| leg.status != UpsLegStatus::NonFinite)
    }
}

/// Inverse kinematics of one leg for its platform joint at `platform_point_m` (base frame, m),
/// the platform's rotation being `rotation`.
#[inline]
pub fn solve_ups_leg(
    leg: &UpsLeg,
    platform_point_m: &Vector3<f64>,
    rotation: &Matrix3<f64>,
) -> UpsLegSolution {
    let strut = platform_point_m - leg.base_joint_m;
    let length_m = strut.norm();
    if !(length_m.is_finite() && length_m > 0.0) {
        return NON_FINITE_LEG;
    }
    let inverse_length = 1.0 / length_m;
    let joint_m = length_m + leg.strut_offset_m;
    let base_cone_cos = strut.dot(&leg.base_neutral_axis) * inverse_length;
    // The platform joint's axis in the base frame: n · (R ν) = (Rᵀ n) · ν.
    let platform_cone_cos = strut.dot(&(rotation * leg.platform_neutral_axis)) * inverse_length;
    let status = if !leg.within_stroke(joint_m) {
        UpsLegStatus::OutsideStroke
    } else if base_cone_cos < leg.cos_base_cone_limit {
        UpsLegStatus::BaseCone
    } else if platform_cone_cos < leg.cos_platform_cone_limit {
        UpsLegStatus::PlatformCone
    } else {
        UpsLegStatus::Ok
    };
    UpsLegSolution { joint_m, base_cone_cos, platform_cone_cos, status }
}

/// The solution of a leg without a strut direction (a non-finite pose, `A_i` on `B_i`).
const NON_FINITE_LEG: UpsLegSolution = UpsLegSolution {
    joint_m: f64::NAN,
    base_cone_cos: f64::NAN,
    platform_cone_cos: f64::NAN,
    status: UpsLegStatus::NonFinite,
};

/// Inverse kinematics of the robot at `pose`. Allocates nothing.
pub fn inverse_kinematics(model: &UpsModel, pose: &Pose) -> UpsIkSolution {
    inverse_kinematics_of_legs(model.legs(), pose)
}

/// [`inverse_kinematics`] over the legs alone (the reference and fallback of the batch kernels).
pub(crate) fn inverse_kinematics_of_legs(legs: &[UpsLeg; LEG_COUNT], pose: &Pose) -> UpsIkSolution {
    let mut solution = UpsIkSolution::default();
    if !pose.is_finite() {
        return solution;
    }
    let rotation = pose.rotation();
    for (slot, leg) in solution.legs.iter_mut().zip(legs) {
        let point = pose.position_m + rotation * leg.platform_joint_m;
        *slot = solve_ups_leg(leg, &point, &rotation);
    }
    solution
}

/// Only the six joint values `|p + R a_i − B_i| + o_i` (m) of `pose`, without the limit checks:
/// the controller's and the simulator's IK, and the reference of the benchmarks.
#[inline]
pub fn strut_joints_m(model: &UpsModel, pose: &Pose) -> [f64; LEG_COUNT] {
    let rotation = pose.rotation();
    let mut joints_m = [0.0; LEG_COUNT];
    for (joint, leg) in joints_m.iter_mut().zip(model.legs()) {
        let strut = pose.position_m + rotation * leg.platform_joint_m - leg.base_joint_m;
        *joint = strut.norm() + leg.strut_offset_m;
    }
    joints_m
}
