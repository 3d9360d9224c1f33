//! The PI of the thesis's experiment (§5.3, table 5.6): each joint its own gains, and a first-order
//! low-pass filter on each joint's measurement.

use crate::model::LEG_COUNT;

use super::axis::{AxisBank, AxisGains, LawSettings};
use super::error::ControllerSpecError;
use super::joint_law::JointLaw;
use super::spec::{FilteredPiSpec, DEFAULT_DERIVATIVE_FILTER_S};

/// Six PIs with a low-pass filter on the measurement (or on the error), output and rate limits,
/// anti-windup and bumpless start; the discrete law is on [`FilteredPiSpec`].
pub type FilteredPi = JointLaw<FilteredPiSpec>;

impl FilteredPi {
    /// Six PIs from a validated `spec`, in the state of `reset` with all signals zero.
    pub fn new(spec: &FilteredPiSpec) -> Result<Self, ControllerSpecError> {
        spec.validate()?;
        let settings = LawSettings {
            limits: spec.limits,
            anti_windup: spec.anti_windup,
            start: spec.start,
            filter_target: spec.filter_target,
        };
        let gains = std::array::from_fn(|joint| AxisGains {
            kp: spec.gains[joint].kp,
            ki: spec.gains[joint].ki,
            kd: 0.0,
            derivative_filter_s: DEFAULT_DERIVATIVE_FILTER_S,
            input_filter_s: spec.filter_time_constant_s[joint],
        });
        Ok(JointLaw::from_bank(*spec, AxisBank::new(settings, &gains)))
    }

    /// The error the PIs acted on at the last update, after the filter, rad.
    pub fn filtered_error_rad(&self) -> [f64; LEG_COUNT] {
        self.error_rad()
    }
}
