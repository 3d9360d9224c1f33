//! Six per-joint laws of the PID family ([`JointLaw`]): the state of a [`Pid`](super::Pid) or a
//! [`FilteredPi`](super::FilteredPi), which differ only in the spec they are built from.

use crate::model::LEG_COUNT;

use super::axis::AxisBank;
use super::contract::JointController;
use super::error::ControlFault;

/// Six joint laws built from the spec `S` ([`PidSpec`](super::PidSpec) or
/// [`FilteredPiSpec`](super::FilteredPiSpec)): the spec it was built from and the laws' state.
/// Each spec's type alias ([`Pid`](super::Pid), [`FilteredPi`](super::FilteredPi)) has its `new`.
#[derive(Clone, Debug, PartialEq)]
pub struct JointLaw<S> {
    spec: S,
    bank: AxisBank,
}

impl<S> JointLaw<S> {
    /// The laws of `spec` (already validated) with the state `bank`.
    pub(crate) fn from_bank(spec: S, bank: AxisBank) -> Self {
        JointLaw { spec, bank }
    }

    /// The configuration.
    pub fn spec(&self) -> &S {
        &self.spec
    }

    /// The integrator states `I` of joints 1…6, rad (the integral term of the output).
    pub fn integral_rad(&self) -> [f64; LEG_COUNT] {
        self.bank.integral_rad()
    }

    /// The error the laws acted on at the last update, after the input filter (if any), rad.
    pub(crate) fn error_rad(&self) -> [f64; LEG_COUNT] {
        self.bank.error_rad()
    }
}

impl<S> JointController for JointLaw<S> {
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
