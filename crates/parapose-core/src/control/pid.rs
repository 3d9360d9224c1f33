//! The PID of thesis chapter 4 (eq. 4.1, tables 4.1 and 4.4): the same gains on the six joints.

use crate::model::LEG_COUNT;

use super::axis::{AxisBank, AxisGains, LawSettings};
use super::contract::JointController;
use super::error::{ControlFault, ControllerSpecError};
use super::spec::{FilterTarget, PidSpec};

/// A PID on each joint's error with a filtered derivative, output and rate limits, anti-windup and
/// bumpless start; the discrete law is on [`PidSpec`].
#[derive(Clone, Debug, PartialEq)]
pub struct Pid {
    spec: PidSpec,
    bank: AxisBank,
}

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
        Ok(Pid { spec: *spec, bank: AxisBank::new(settings, &[gains; LEG_COUNT]) })
    }

    /// The configuration.
    pub fn spec(&self) -> &PidSpec {
        &self.spec
    }

    /// The integrator states `I` of joints 1…6, rad (the integral term of the output).
    pub fn integral_rad(&self) -> [f64; LEG_COUNT] {
        self.bank.integral_rad()
    }
}

impl JointController for Pid {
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
