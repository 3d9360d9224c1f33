//! Typed errors of the actuator models: configuration errors ([`ActuatorError`], raised when a
//! model, servo, sensor or response request is refused) and run-time faults ([`ActuatorFault`],
//! raised by a step that would otherwise produce NaN or infinity).

/// Why an actuator parameter set or a simulation request was refused. Every variant names what
/// to change; [`ActuatorError::code`] is a stable machine-readable code.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error, strum::IntoStaticStr)]
#[strum(serialize_all = "snake_case")]
pub enum ActuatorError {
    /// A parameter is NaN or infinite.
    #[error("{parameter}: value is {value}, not finite; give a finite number")]
    NonFinite {
        /// Stable name of the parameter (e.g. `"J"`, `"K5"`, `"kp"`).
        parameter: &'static str,
        /// The value found.
        value: f64,
    },
    /// A parameter that must be strictly positive is zero or negative.
    #[error("{parameter}: value is {value}, must be > 0")]
    NonPositive {
        /// Stable name of the parameter.
        parameter: &'static str,
        /// The value found.
        value: f64,
    },
    /// A parameter that must be non-negative is negative.
    #[error("{parameter}: value is {value}, must be >= 0")]
    Negative {
        /// Stable name of the parameter.
        parameter: &'static str,
        /// The value found.
        value: f64,
    },
    /// The relative spread is outside `[0, MAX_SPREAD_FRACTION]`.
    #[error(
        "spread fraction is {fraction}, must be finite and within [0, {max}] (one standard deviation, \
         relative)"
    )]
    InvalidSpread {
        /// The fraction found (one standard deviation, relative).
        fraction: f64,
        /// The largest fraction accepted.
        max: f64,
    },
    /// The time step is not finite and positive.
    #[error("time step is {dt_s} s, must be finite and > 0")]
    InvalidTimeStep {
        /// The time step found, s.
        dt_s: f64,
    },
    /// Two buffers that must have the same length do not.
    #[error("{buffer} has {found} samples, must have {expected} (the length of the input)")]
    LengthMismatch {
        /// Stable name of the buffer (e.g. `"angles_rad"`).
        buffer: &'static str,
        /// Required length.
        expected: usize,
        /// Length found.
        found: usize,
    },
    /// An input sample is NaN or infinite.
    #[error("{buffer}[{index}] is {value}, not finite")]
    NonFiniteInput {
        /// Stable name of the input buffer.
        buffer: &'static str,
        /// Sample index (0-based).
        index: usize,
        /// The value found.
        value: f64,
    },
    /// A setting is outside its range (e.g. `substeps` above 10 000).
    #[error("{parameter}: {value} is out of range; give a value {expected}")]
    OutOfRange {
        /// Stable name of the setting.
        parameter: &'static str,
        /// The value found.
        value: f64,
        /// The range, as [`Range::expected`](crate::ranges::Range) says it.
        expected: &'static str,
    },
    /// A response of more RK4 steps (samples × substeps) than
    /// [`MAX_RESPONSE_STEPS`](crate::ranges::MAX_RESPONSE_STEPS), refused before any is taken.
    #[error(
        "{samples} samples x {substeps} substeps is {} RK4 steps, more than the {max} allowed; use at \
         most {} substeps or fewer samples",
        (*.samples as u64).saturating_mul(u64::from(*.substeps)),
        (*.max / (*.samples as u64).max(1)).max(1)
    )]
    #[strum(serialize = "too_many_samples")]
    TooManySteps {
        /// Samples of the response.
        samples: usize,
        /// RK4 steps per sample.
        substeps: u32,
        /// The most RK4 steps allowed.
        max: u64,
    },
    /// The simulated state became NaN or infinite (an unstable parameter set or too large a time
    /// step for it).
    #[error("the simulation diverged (non-finite state) at sample {index}; reduce the time step or check the parameters")]
    Diverged {
        /// The first sample index (0-based) whose state is not finite.
        index: usize,
    },
}

impl ActuatorError {
    /// Stable machine-readable code of the error kind.
    pub fn code(&self) -> &'static str {
        self.into()
    }

    /// The parameter the error refers to, if it is a parameter error.
    pub fn parameter(&self) -> Option<&'static str> {
        match self {
            ActuatorError::NonFinite { parameter, .. }
            | ActuatorError::NonPositive { parameter, .. }
            | ActuatorError::Negative { parameter, .. }
            | ActuatorError::OutOfRange { parameter, .. } => Some(parameter),
            _ => None,
        }
    }
}

/// `Ok(())` when `value` is finite.
pub(crate) fn check_finite(parameter: &'static str, value: f64) -> Result<(), ActuatorError> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(ActuatorError::NonFinite { parameter, value })
    }
}

/// `Ok(())` when `value` is finite and `> 0`.
pub(crate) fn check_positive(parameter: &'static str, value: f64) -> Result<(), ActuatorError> {
    check_finite(parameter, value)?;
    if value > 0.0 {
        Ok(())
    } else {
        Err(ActuatorError::NonPositive { parameter, value })
    }
}

/// `Ok(())` when `value` is finite and `>= 0`.
pub(crate) fn check_non_negative(parameter: &'static str, value: f64) -> Result<(), ActuatorError> {
    check_finite(parameter, value)?;
    if value >= 0.0 {
        Ok(())
    } else {
        Err(ActuatorError::Negative { parameter, value })
    }
}

/// `Ok(())` when `dt_s` is finite and `> 0`.
pub(crate) fn check_time_step(dt_s: f64) -> Result<(), ActuatorError> {
    if dt_s.is_finite() && dt_s > 0.0 {
        Ok(())
    } else {
        Err(ActuatorError::InvalidTimeStep { dt_s })
    }
}

/// A run-time fault of a servo, an actuator or an actuator set: the step was refused instead of
/// producing a NaN or infinite voltage or angle. A faulted step changes nothing (the state, the
/// held voltage and the last measurement stay as they were). `actuator` is the 0-based index in
/// an [`ActuatorSet`](super::ActuatorSet), `None` for a stand-alone servo or actuator.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error, strum::IntoStaticStr)]
#[strum(serialize_all = "snake_case")]
pub enum ActuatorFault {
    /// The angle setpoint is NaN or infinite.
    #[error("{}angle setpoint is {value_rad} rad, not finite", actuator_prefix(*.actuator))]
    NonFiniteSetpoint {
        /// Actuator index (0-based), if in a set.
        actuator: Option<usize>,
        /// The setpoint found, rad.
        value_rad: f64,
    },
    /// The measured angle fed to the servo is NaN or infinite.
    #[error("{}measured angle is {value_rad} rad, not finite", actuator_prefix(*.actuator))]
    NonFiniteMeasurement {
        /// Actuator index (0-based), if in a set.
        actuator: Option<usize>,
        /// The measurement found, rad.
        value_rad: f64,
    },
    /// A commanded voltage (voltage mode) is NaN or infinite.
    #[error("{}commanded voltage is {value_v} V, not finite", actuator_prefix(*.actuator))]
    NonFiniteVoltage {
        /// Actuator index (0-based), if in a set.
        actuator: Option<usize>,
        /// The voltage found, V.
        value_v: f64,
    },
    /// The servo or motor state after the step would be NaN or infinite (a time step far too
    /// large for the model, parameters that make it diverge, or inputs so large they overflow).
    #[error("{}the servo or motor state would become non-finite; reduce the time step or the inputs", actuator_prefix(*.actuator))]
    NonFiniteState {
        /// Actuator index (0-based), if in a set.
        actuator: Option<usize>,
    },
    /// The time step is not finite and positive.
    #[error("time step is {dt_s} s, must be finite and > 0")]
    InvalidTimeStep {
        /// The time step found, s.
        dt_s: f64,
    },
}

fn actuator_prefix(actuator: Option<usize>) -> String {
    match actuator {
        Some(index) => format!("actuator {}: ", index + 1),
        None => String::new(),
    }
}

impl ActuatorFault {
    /// Stable machine-readable code of the fault kind.
    pub fn code(&self) -> &'static str {
        self.into()
    }

    /// The actuator (0-based) the fault refers to, if any.
    pub fn actuator(&self) -> Option<usize> {
        match self {
            ActuatorFault::NonFiniteSetpoint { actuator, .. }
            | ActuatorFault::NonFiniteMeasurement { actuator, .. }
            | ActuatorFault::NonFiniteVoltage { actuator, .. }
            | ActuatorFault::NonFiniteState { actuator } => *actuator,
            ActuatorFault::InvalidTimeStep { .. } => None,
        }
    }

    /// The same fault attributed to actuator `index` (0-based).
    pub fn at_actuator(self, index: usize) -> Self {
        match self {
            ActuatorFault::NonFiniteSetpoint { value_rad, .. } => {
                ActuatorFault::NonFiniteSetpoint { actuator: Some(index), value_rad }
            }
            ActuatorFault::NonFiniteMeasurement { value_rad, .. } => {
                ActuatorFault::NonFiniteMeasurement { actuator: Some(index), value_rad }
            }
            ActuatorFault::NonFiniteVoltage { value_v, .. } => {
                ActuatorFault::NonFiniteVoltage { actuator: Some(index), value_v }
            }
            ActuatorFault::NonFiniteState { .. } => ActuatorFault::NonFiniteState { actuator: Some(index) },
            fault @ ActuatorFault::InvalidTimeStep { .. } => fault,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn checks_name_the_parameter_and_codes_are_stable() {
        let error = check_positive("J", 0.0).unwrap_err();
        assert_eq!(error, ActuatorError::NonPositive { parameter: "J", value: 0.0 });
        assert_eq!(error.code(), "non_positive");
        assert_eq!(error.parameter(), Some("J"));
        assert!(error.to_string().starts_with("J: "));
        assert_eq!(check_non_negative("b", -1.0).unwrap_err().code(), "negative");
        assert_eq!(check_non_negative("b", f64::NAN).unwrap_err().code(), "non_finite");
        assert!(check_non_negative("b", 0.0).is_ok());
        assert!(check_time_step(0.0).is_err() && check_time_step(f64::INFINITY).is_err());
        assert!(check_time_step(1e-3).is_ok());
    }

    #[test]
    fn faults_carry_the_actuator_index() {
        let fault = ActuatorFault::NonFiniteSetpoint { actuator: None, value_rad: f64::NAN }.at_actuator(2);
        assert_eq!(fault.actuator(), Some(2));
        assert_eq!(fault.code(), "non_finite_setpoint");
        assert!(fault.to_string().starts_with("actuator 3: "), "{fault}");
    }
}
