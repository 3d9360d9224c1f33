//! Feasibility of 6-UPS poses and whole trajectories: strokes, the passive joints' cone angles,
//! conditioning and strut speeds — the check that runs before anything moves. A failure names
//! the sample, the leg, the value and the limit it passed.

use super::ik::{inverse_kinematics, UpsIkSolution, UpsLegStatus};
use super::jacobian::{conditioning, jacobians};
use crate::kinematics::Conditioning;
use crate::model::LEG_COUNT;
use crate::model_ups::UpsModel;
use crate::pose::Pose;

/// What the trajectory check needs to know about one pose.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UpsPoseAssessment {
    /// Inverse kinematics (joints, cone cosines, per-leg status).
    pub ik: UpsIkSolution,
    /// Conditioning; both infinite when the Jacobians cannot be formed.
    pub conditioning: Conditioning,
}

/// Assess one pose.
pub fn assess_pose(model: &UpsModel, pose: &Pose) -> UpsPoseAssessment {
    let conditioning = match jacobians(model, pose) {
        Ok(found) => conditioning(model, &found),
        Err(_) => Conditioning { joint_rates: f64::INFINITY, platform: f64::INFINITY },
    };
    UpsPoseAssessment { ik: inverse_kinematics(model, pose), conditioning }
}

/// What a feasible trajectory must respect beyond the strokes and cones of the model.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UpsFeasibilityLimits {
    /// Largest acceptable condition number of `dq/dpose` (rotations scaled by the platform radius).
    pub max_condition: f64,
    /// Largest acceptable strut speed, m/s; checked only when sample times are given.
    pub max_joint_speed_m_s: f64,
}

impl Default for UpsFeasibilityLimits {
    fn default() -> Self {
        Self { max_condition: f64::INFINITY, max_joint_speed_m_s: f64::INFINITY }
    }
}

/// Why a trajectory sample is infeasible; stable numbers for the FFI and logs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, strum::IntoStaticStr, strum::VariantArray)]
#[strum(serialize_all = "snake_case")]
#[repr(u8)]
pub enum UpsTrajectoryFailureReason {
    /// A pose or time value is NaN or infinite (or a strut has zero length).
    NonFinite = 1,
    /// A joint value lies outside its stroke (value and limit in m).
    OutsideStroke = 2,
    /// A base joint tilts past its cone limit (value and limit in rad).
    BaseCone = 3,
    /// A platform joint tilts past its cone limit (value and limit in rad).
    PlatformCone = 4,
    /// The condition number exceeds `max_condition`.
    IllConditioned = 5,
    /// A strut would move faster than `max_joint_speed_m_s` (m/s).
    JointSpeed = 6,
    /// Sample times do not strictly increase (s).
    TimeNotIncreasing = 7,
}

impl UpsTrajectoryFailureReason {
    /// Stable snake-case name.
    pub fn name(self) -> &'static str {
        self.into()
    }
}

/// The first infeasible sample of a trajectory.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UpsTrajectoryFailure {
    /// Sample index, 0-based.
    pub sample: usize,
    /// Leg index, 0-based, when the reason concerns one leg.
    pub leg: Option<usize>,
    /// Why.
    pub reason: UpsTrajectoryFailureReason,
    /// The offending value (joint m, cone rad, condition number, speed m/s, or time s).
    pub value: f64,
    /// The limit it passed, same unit (for a stroke: the bound it crossed).
    pub limit: f64,
}

/// Result of a whole-trajectory check, with the worst values over the samples (value, sample).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UpsTrajectoryCheck {
    /// The first failing sample, `None` when the trajectory is feasible.
    pub first_failure: Option<UpsTrajectoryFailure>,
    /// Number of samples that fail any check.
    pub failing_samples: usize,
    /// Smallest distance of a joint to a stroke end, m.
    pub worst_stroke_margin_m: (f64, usize),
    /// Largest base joint cone angle, rad.
    pub worst_base_cone_rad: (f64, usize),
    /// Largest platform joint cone angle, rad.
    pub worst_platform_cone_rad: (f64, usize),
    /// Largest condition number.
    pub worst_condition: (f64, usize),
    /// Largest strut speed, m/s; `(0, 0)` without sample times.
    pub max_joint_speed_m_s: (f64, usize),
}

impl UpsTrajectoryCheck {
    /// True when no sample failed.
    pub fn feasible(&self) -> bool {
        self.first_failure.is_none()
    }
}

fn keep_max(slot: &mut (f64, usize), value: f64, sample: usize) {
    if value > slot.0 || value.is_nan() {
        *slot = (value, sample);
    }
}

fn pose_failure(
    model: &UpsModel,
    sample: usize,
    assessment: &UpsPoseAssessment,
    limits: &UpsFeasibilityLimits,
) -> Option<UpsTrajectoryFailure> {
    use UpsTrajectoryFailureReason as Reason;
    let fail = |leg, reason, value, limit| Some(UpsTrajectoryFailure { sample, leg, reason, value, limit });
    for (index, (solution, leg)) in assessment.ik.legs.iter().zip(model.legs()).enumerate() {
        match solution.status {
            UpsLegStatus::Ok => {}
            UpsLegStatus::NonFinite => return fail(Some(index), Reason::NonFinite, f64::NAN, f64::NAN),
            UpsLegStatus::OutsideStroke => {
                let bound =
                    if solution.joint_m < leg.stroke_m[0] { leg.stroke_m[0] } else { leg.stroke_m[1] };
                return fail(Some(index), Reason::OutsideStroke, solution.joint_m, bound);
            }
            UpsLegStatus::BaseCone => {
                return fail(Some(index), Reason::BaseCone, solution.base_cone_rad(), leg.base_cone_limit_rad)
            }
            UpsLegStatus::PlatformCone => {
                let angle = solution.platform_cone_rad();
                return fail(Some(index), Reason::PlatformCone, angle, leg.platform_cone_limit_rad);
            }
        }
    }
    let condition = assessment.conditioning.joint_rates;
    // NaN counts as ill-conditioned.
    if condition.is_nan() || condition > limits.max_condition {
        return fail(None, Reason::IllConditioned, condition, limits.max_condition);
    }
    None
}

/// The first timing or speed failure between samples `sample − 1` and `sample`.
fn speed_failure(
    sample: usize,
    times_s: &[f64],
    previous: &UpsIkSolution,
    current: &UpsIkSolution,
    limits: &UpsFeasibilityLimits,
    check: &mut UpsTrajectoryCheck,
) -> Option<UpsTrajectoryFailure> {
    use UpsTrajectoryFailureReason as Reason;
    let (t0, t1) = (times_s[sample - 1], times_s[sample]);
    let fail = |leg, reason, value, limit| Some(UpsTrajectoryFailure { sample, leg, reason, value, limit });
    if !(t0.is_finite() && t1.is_finite()) {
        return fail(None, Reason::NonFinite, t1, f64::NAN);
    }
    if t1 <= t0 {
        return fail(None, Reason::TimeNotIncreasing, t1, t0);
    }
    let mut failure = None;
    for leg in 0..LEG_COUNT {
        let speed = ((current.legs[leg].joint_m - previous.legs[leg].joint_m) / (t1 - t0)).abs();
        if speed.is_finite() {
            keep_max(&mut check.max_joint_speed_m_s, speed, sample);
            if speed > limits.max_joint_speed_m_s && failure.is_none() {
                failure = fail(Some(leg), Reason::JointSpeed, speed, limits.max_joint_speed_m_s);
            }
        }
    }
    failure
}

/// Check a whole trajectory against the model's strokes and cones and `limits`.
///
/// `assessments[k]` is the [`assess_pose`] of sample `k`; `times_s`, when given, must have the
/// same length and enables the time and strut-speed checks.
///
/// # Panics
/// If `times_s` is given with a length other than `assessments.len()`.
pub fn check_trajectory(
    model: &UpsModel,
    assessments: &[UpsPoseAssessment],
    times_s: Option<&[f64]>,
    limits: &UpsFeasibilityLimits,
) -> UpsTrajectoryCheck {
    if let Some(times) = times_s {
        assert_eq!(times.len(), assessments.len(), "one time per sample");
    }
    let mut check = UpsTrajectoryCheck {
        first_failure: None,
        failing_samples: 0,
        worst_stroke_margin_m: (f64::INFINITY, 0),
        worst_base_cone_rad: (0.0, 0),
        worst_platform_cone_rad: (0.0, 0),
        worst_condition: (1.0, 0),
        max_joint_speed_m_s: (0.0, 0),
    };
    for (sample, assessment) in assessments.iter().enumerate() {
        let mut failure = pose_failure(model, sample, assessment, limits);
        for (solution, leg) in assessment.ik.legs.iter().zip(model.legs()) {
            if solution.status == UpsLegStatus::NonFinite {
                continue;
            }
            let margin = (solution.joint_m - leg.stroke_m[0]).min(leg.stroke_m[1] - solution.joint_m);
            if margin < check.worst_stroke_margin_m.0 {
                check.worst_stroke_margin_m = (margin, sample);
            }
            keep_max(&mut check.worst_base_cone_rad, solution.base_cone_rad(), sample);
            keep_max(&mut check.worst_platform_cone_rad, solution.platform_cone_rad(), sample);
        }
        keep_max(&mut check.worst_condition, assessment.conditioning.joint_rates, sample);
        if let (Some(times), true) = (times_s, sample > 0) {
            let previous = &assessments[sample - 1].ik;
            let between = speed_failure(sample, times, previous, &assessment.ik, limits, &mut check);
            failure = failure.or(between);
        }
        if let Some(found) = failure {
            check.failing_samples += 1;
            check.first_failure = check.first_failure.or(Some(found));
        }
    }
    check
}
