//! The PID of thesis chapter 4 (eq. 4.1, tables 4.1 and 4.4): the same gains on the six joints.

use crate::model::LEG_COUNT;

use super::axis::{AxisBank, AxisGains, LawSettings};
use super::error::ControllerSpecError;
use super::joint_law::JointLaw;
use super::spec::{FilterTarget, PidSpec};

/// A PID on each joint's error with a filtered derivative, output and rate limits, anti-windup and
/// bumpless start; the discrete law is on [`PidSpec`].
pub type Pid = JointLaw<PidSpec>;

impl Pid {
    /// A PID from a validated `spec`, in the state of `reset` with all signals zero.
    pub fn new(spec: &PidSpec) -> Result<Self, ControllerSpecError> {
        spec.validate()?;
        let settings = LawSettings {
            limits: spec.limits,
            anti_windup: spec.anti_windup,
            start: spec.start,
            filter_target: FilterTarget::Measurement,
        };
        let gains = AxisGains {
            kp: spec.gains.kp,
            ki: spec.gains.ki,
            kd: spec.gains.kd,
            derivative_filter_s: spec.derivative_filter_s,
            input_filter_s: 0.0,
        };
        Ok(JointLaw::from_bank(*spec, AxisBank::new(settings, &[gains; LEG_COUNT])))
    }
}
