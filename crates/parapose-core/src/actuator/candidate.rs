//! The inputs of a batch over candidate actuators ([`super::batch_response`]): a candidate (motor
//! and servo), an experiment (input signal and sampling), and one candidate's response over one
//! experiment by the single path — below both the batch and its lock-step kernel
//! ([`super::lockstep`]).

use super::error::ActuatorError;
use super::motor::MotorModel;
use super::response::{servo_response, voltage_response, ResponseTiming};
use super::servo::ServoParams;
use super::state::MotorState;

/// What an experiment's input signal is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum InputKind {
    /// Armature voltage, V, applied open loop (no servo, not clipped).
    Voltage,
    /// Angle setpoint, rad, through each candidate's servo.
    Setpoint,
}

/// One candidate actuator: a motor model and, for setpoint experiments, its servo.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Candidate {
    /// The motor (validated per row: an invalid one gets the penalty).
    pub model: MotorModel,
    /// The servo; required for [`InputKind::Setpoint`], ignored for [`InputKind::Voltage`].
    pub servo: Option<ServoParams>,
}

/// One recorded experiment's input and sampling.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Experiment<'a> {
    /// Voltages (V) or setpoints (rad), one per sample, held over the sample.
    pub input: &'a [f64],
    /// What `input` is.
    pub kind: InputKind,
    /// Angle at sample 0, from rest, rad.
    pub initial_angle_rad: f64,
    /// Sample period and RK4 substeps.
    pub timing: ResponseTiming,
}

impl Experiment<'_> {
    pub(crate) fn validate(&self) -> Result<(), ActuatorError> {
        self.timing.validate(self.input.len())?;
        if !self.initial_angle_rad.is_finite() {
            return Err(ActuatorError::NonFinite {
                parameter: "initial_angle",
                value: self.initial_angle_rad,
            });
        }
        if let Some((index, &value)) = self.input.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(ActuatorError::NonFiniteInput { buffer: "input", index, value });
        }
        Ok(())
    }
}

/// The response of one candidate into `angles_rad`; `Err` when the candidate is refused or
/// diverges (the experiment itself was validated before).
pub(crate) fn respond(
    candidate: &Candidate,
    experiment: &Experiment<'_>,
    angles_rad: &mut [f64],
) -> Result<(), ActuatorError> {
    match experiment.kind {
        InputKind::Voltage => voltage_response(
            &candidate.model,
            &MotorState::at_rest(experiment.initial_angle_rad),
            experiment.timing,
            experiment.input,
            angles_rad,
        ),
        InputKind::Setpoint => {
            let servo =
                candidate.servo.ok_or(ActuatorError::NonFinite { parameter: "servo", value: f64::NAN })?;
            servo_response(
                &candidate.model,
                &servo,
                experiment.initial_angle_rad,
                experiment.timing,
                experiment.input,
                angles_rad,
                None,
            )
        }
    }
}
