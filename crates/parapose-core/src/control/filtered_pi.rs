//! The PI of the thesis's experiment (§5.3, table 5.6): each joint its own gains, and a first-order
//! low-pass filter on each joint's measurement.

use crate::model::LEG_COUNT;

use super::axis::{AxisBank, AxisGains, LawSettings};
use super::contract::JointController;
use super::error::{ControlFault, ControllerSpecError};
use super::spec::{FilteredPiSpec, DEFAULT_DERIVATIVE_FILTER_S};

/// Six PIs with a low-pass filter on the measurement (or on the error), output and rate limits,
/// anti-windup and bumpless start; the discrete law is on [`FilteredPiSpec`].
#[derive(Clone, Debug, PartialEq)]
pub struct FilteredPi {
    spec: FilteredPiSpec,
    bank: AxisBank,
}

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
        Ok(FilteredPi { spec: *spec, bank: AxisBank::new(settings, &gains) })
    }

    /// The configuration.
    pub fn spec(&self) -> &FilteredPiSpec {
        &self.spec
    }

    /// The integrator states `I` of joints 1…6, rad (the integral term of the output).
    pub fn integral_rad(&self) -> [f64; LEG_COUNT] {
        self.bank.integral_rad()
    }

    /// The error the PIs acted on at the last update, after the filter, rad.
    pub fn filtered_error_rad(&self) -> [f64; LEG_COUNT] {
        self.bank.error_rad()
    }
}

impl JointController for FilteredPi {
    fn reset(
        &mut self,
        setpoint_rad: &[f64; LEG_COUNT],
        measurement_rad: &[f64; LEG_COUNT],
        prior_output_rad: &[f64; LEG_COUNT],
    ) -> Result<(), ControlFault> {
        self.bank.reset(setpoint_rad, measurement_rad, prior_output_rad)
    }

    fn update(
        &mut self,
        dt_s: f64,
        setpoint_rad: &[f64; LEG_COUNT],
        measurement_rad: &[f64; LEG_COUNT],
    ) -> Result<[f64; LEG_COUNT], ControlFault> {
        self.bank.update(dt_s, setpoint_rad, measurement_rad)
    }

    fn output(&self) -> [f64; LEG_COUNT] {
        self.bank.output()
    }
}
