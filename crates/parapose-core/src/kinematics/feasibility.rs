//! Feasibility of poses and whole trajectories: reachability, joint limits, distance to
//! singularities, conditioning and joint speeds — the check that runs before anything moves.

use super::ik::{inverse_kinematics, IkSolution, LegStatus};
use super::jacobian::{conditioning, jacobians, Conditioning};
use crate::model::{RobotModel, LEG_COUNT};
use crate::pose::Pose;

/// Everything the workspace and trajectory checks need to know about one pose.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PoseAssessment {
    /// Inverse kinematics (angles, margins, per-leg status).
    pub ik: IkSolution,
    /// Conditioning; both infinite when a leg is unreachable or at a serial singularity.
    pub conditioning: Conditioning,
}

impl Default for PoseAssessment {
    fn default() -> Self {
        Self {
            ik: IkSolution::default(),
            conditioning: Conditioning { joint_rates: f64::INFINITY, platform: f64::INFINITY },
        }
    }
}

/// Assess one pose.
pub fn assess_pose(model: &RobotModel, pose: &Pose) -> PoseAssessment {
    let ik = inverse_kinematics(model, pose);
    let conditioning = match jacobians(model, pose) {
        Ok(j) => conditioning(model, &j),
        Err(_) => Conditioning { joint_rates: f64::INFINITY, platform: f64::INFINITY },
    };
    PoseAssessment { ik, conditioning }
}

/// What a feasible trajectory must respect beyond reachability and joint limits.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FeasibilityLimits {
    /// Smallest acceptable IK margin per leg (0 accepts poses up to the serial singularity).
    pub min_margin: f64,
    /// Largest acceptable condition number of `dθ/dpose` (rotations scaled by the platform radius).
    pub max_condition: f64,
    /// Largest acceptable actuator speed, rad/s; checked only when sample times are given.
    pub max_joint_speed_rad_s: f64,
}

impl Default for FeasibilityLimits {
    fn default() -> Self {
        Self { min_margin: 0.0, max_condition: f64::INFINITY, max_joint_speed_rad_s: f64::INFINITY }
    }
}

/// Why a trajectory sample is infeasible; stable numbers for the FFI and logs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, strum::IntoStaticStr)]
#[strum(serialize_all = "snake_case")]
#[repr(u8)]
pub enum TrajectoryFailureReason {
    /// A pose or time value is NaN or infinite.
    NonFinite = 1,
    /// A leg cannot reach the pose.
    Unreachable = 2,
    /// A leg's angle lies outside its joint limits.
    OutsideLimits = 3,
    /// A leg's margin is below `min_margin` (too close to a serial singularity).
    NearSerialSingularity = 4,
    /// The condition number exceeds `max_condition`.
    IllConditioned = 5,
    /// An actuator would move faster than `max_joint_speed_rad_s`.
    JointSpeed = 6,
    /// Sample times do not strictly increase.
    TimeNotIncreasing = 7,
    /// A platform joint would be on the other side of its crank plane (mirrored assembly mode).
    OtherAssembly = 8,
}

impl TrajectoryFailureReason {
    /// Stable snake-case name.
    pub fn name(self) -> &'static str {
        self.into()
    }
}

/// The first infeasible sample of a trajectory.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrajectoryFailure {
    /// Sample index, 0-based.
    pub sample: usize,
    /// Leg index, 0-based, when the reason concerns one leg.
    pub leg: Option<usize>,
    /// Why.
    pub reason: TrajectoryFailureReason,
    /// The offending value (angle in rad, margin, condition number, speed in rad/s, or time in s).
    pub value: f64,
}

/// Result of a whole-trajectory check.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrajectoryCheck {
    /// The first failing sample, `None` when the trajectory is feasible.
    pub first_failure: Option<TrajectoryFailure>,
    /// Number of samples that fail any check.
    pub failing_samples: usize,
    /// Smallest leg margin over the reachable samples and the sample where it occurs.
    pub worst_margin: (f64, usize),
    /// Largest condition number over the samples and where.
    pub worst_condition: (f64, usize),
    /// Largest actuator speed (rad/s) and where; `(0, 0)` without sample times.
    pub max_joint_speed_rad_s: (f64, usize),
}

impl TrajectoryCheck {
    /// True when no sample failed.
    pub fn feasible(&self) -> bool {
        self.first_failure.is_none()
    }
}

fn pose_failure(
    sample: usize,
    assessment: &PoseAssessment,
    limits: &FeasibilityLimits,
) -> Option<TrajectoryFailure> {
    let ik = &assessment.ik;
    let fail = |leg, reason, value| Some(TrajectoryFailure { sample, leg, reason, value });
    for (leg, status) in ik.status.iter().enumerate() {
        match status {
            LegStatus::NonFinite => return fail(None, TrajectoryFailureReason::NonFinite, f64::NAN),
            LegStatus::Unreachable => {
                return fail(Some(leg), TrajectoryFailureReason::Unreachable, ik.margins[leg])
            }
            LegStatus::OtherAssembly => {
                return fail(Some(leg), TrajectoryFailureReason::OtherAssembly, ik.margins[leg])
            }
            LegStatus::OutsideLimits => {
                return fail(Some(leg), TrajectoryFailureReason::OutsideLimits, ik.angles_rad[leg])
            }
            LegStatus::Ok => {}
        }
    }
    for (leg, margin) in ik.margins.iter().enumerate() {
        if *margin < limits.min_margin {
            return fail(Some(leg), TrajectoryFailureReason::NearSerialSingularity, *margin);
        }
    }
    let condition = assessment.conditioning.joint_rates;
    // NaN counts as ill-conditioned.
    if condition.is_nan() || condition > limits.max_condition {
        return fail(None, TrajectoryFailureReason::IllConditioned, condition);
    }
    None
}

/// Check a whole trajectory against `limits`.
///
/// `assessments[k]` is the [`assess_pose`] of sample `k` (computed in batch by the caller);
/// `times_s`, when given, must have the same length and enables the time and joint-speed checks.
///
/// # Panics
/// If `times_s` is given with a length other than `assessments.len()`.
pub fn check_trajectory(
    assessments: &[PoseAssessment],
    times_s: Option<&[f64]>,
    limits: &FeasibilityLimits,
) -> TrajectoryCheck {
    if let Some(times) = times_s {
        assert_eq!(times.len(), assessments.len(), "one time per sample");
    }
    let mut check = TrajectoryCheck {
        first_failure: None,
        failing_samples: 0,
        worst_margin: (f64::INFINITY, 0),
        worst_condition: (1.0, 0),
        max_joint_speed_rad_s: (0.0, 0),
    };
    for (sample, assessment) in assessments.iter().enumerate() {
        let mut failure = pose_failure(sample, assessment, limits);
        if assessment.ik.is_reachable() {
            let margin = assessment.ik.min_margin();
            if margin < check.worst_margin.0 {
                check.worst_margin = (margin, sample);
            }
        }
        let condition = assessment.conditioning.joint_rates;
        if condition > check.worst_condition.0 || condition.is_nan() {
            check.worst_condition = (condition, sample);
        }
        if let (Some(times), true) = (times_s, sample > 0) {
            let dt = times[sample] - times[sample - 1];
            if !(times[sample].is_finite() && times[sample - 1].is_finite()) {
                failure = failure.or(Some(TrajectoryFailure {
                    sample,
                    leg: None,
                    reason: TrajectoryFailureReason::NonFinite,
                    value: times[sample],
                }));
            } else if dt <= 0.0 {
                failure = failure.or(Some(TrajectoryFailure {
                    sample,
                    leg: None,
                    reason: TrajectoryFailureReason::TimeNotIncreasing,
                    value: times[sample],
                }));
            } else {
                let previous = &assessments[sample - 1].ik;
                for leg in 0..LEG_COUNT {
                    let speed = ((assessment.ik.angles_rad[leg] - previous.angles_rad[leg]) / dt).abs();
                    if !speed.is_finite() {
                        continue;
                    }
                    if speed > check.max_joint_speed_rad_s.0 {
                        check.max_joint_speed_rad_s = (speed, sample);
                    }
                    if speed > limits.max_joint_speed_rad_s {
                        failure = failure.or(Some(TrajectoryFailure {
                            sample,
                            leg: Some(leg),
                            reason: TrajectoryFailureReason::JointSpeed,
                            value: speed,
                        }));
                    }
                }
            }
        }
        if let Some(failure) = failure {
            check.failing_samples += 1;
            check.first_failure = check.first_failure.or(Some(failure));
        }
    }
    check
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::presets::thesis_spec;

    fn assess(model: &RobotModel, poses: &[[f64; 6]]) -> Vec<PoseAssessment> {
        poses.iter().map(|p| assess_pose(model, &Pose::from_array(*p))).collect()
    }

    #[test]
    fn unreachable_sample_is_named() {
        let model = RobotModel::new(&thesis_spec()).unwrap();
        let poses = [
            [0.0, 0.0, 0.1185, 0.0, 0.0, 0.0],
            [0.0, 0.0, 0.12, 0.0, 0.0, 0.0],
            [0.0, 0.0, 0.5, 0.0, 0.0, 0.0],
        ];
        let check = check_trajectory(&assess(&model, &poses), None, &FeasibilityLimits::default());
        let failure = check.first_failure.unwrap();
        assert_eq!((failure.sample, failure.reason), (2, TrajectoryFailureReason::Unreachable));
        assert_eq!(failure.leg, Some(0));
        assert_eq!(check.failing_samples, 1);
    }

    #[test]
    fn joint_speed_and_time_order_are_checked() {
        let model = RobotModel::new(&thesis_spec()).unwrap();
        let poses = [
            [0.0, 0.0, 0.1185, 0.0, 0.0, 0.0],
            [0.01, 0.0, 0.1185, 0.0, 0.0, 0.0],
            [0.01, 0.0, 0.1185, 0.0, 0.0, 0.0],
        ];
        let assessments = assess(&model, &poses);
        let limits = FeasibilityLimits { max_joint_speed_rad_s: 1.0, ..FeasibilityLimits::default() };
        let fast = check_trajectory(&assessments, Some(&[0.0, 0.01, 0.02]), &limits);
        assert_eq!(fast.first_failure.unwrap().reason, TrajectoryFailureReason::JointSpeed);
        let slow = check_trajectory(&assessments, Some(&[0.0, 10.0, 20.0]), &limits);
        assert!(slow.feasible());
        let backwards = check_trajectory(&assessments, Some(&[0.0, 10.0, 10.0]), &limits);
        assert_eq!(backwards.first_failure.unwrap().reason, TrajectoryFailureReason::TimeNotIncreasing);
    }
}
