//! Why a controller refused a call ([`ControlFault`], at run time) or a configuration
//! ([`ControllerSpecError`], [`FeedforwardSpecError`], at construction).

use crate::actuator::ActuatorError;
use crate::model::indexed_field_path;

/// The input of [`JointController`](super::JointController) a [`ControlFault`] refers to.
#[derive(Clone, Copy, Debug, PartialEq, Eq, strum::IntoStaticStr)]
#[strum(serialize_all = "snake_case")]
pub enum Signal {
    /// The joint setpoint `θ_ff`, rad.
    Setpoint,
    /// The joint measurement `IK(pose_estimate)`, rad.
    Measurement,
    /// The output to continue from given to `reset`, rad.
    PriorOutput,
}

impl Signal {
    /// Stable name of the signal (`setpoint`, `measurement`, `prior_output`).
    pub fn name(self) -> &'static str {
        self.into()
    }
}

/// Why a controller call was refused. The controller's state is as before the call, so the caller
/// may retry, skip the tick or stop (the runtime stops, docs/design.md §9). `joint` is 0-based.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error, strum::IntoStaticStr)]
#[strum(serialize_all = "snake_case")]
pub enum ControlFault {
    /// `dt_s` is NaN, infinite, zero or negative.
    #[error(
        "control time step dt = {dt_s} s must be finite and > 0; pass the time since the previous update"
    )]
    InvalidTimeStep {
        /// The value given, s.
        dt_s: f64,
    },
    /// An input is NaN or infinite.
    #[error("{} of joint {} is not finite; check the kinematics and the pose estimate feeding the controller", signal.name(), joint + 1)]
    NonFiniteInput {
        /// Which input.
        signal: Signal,
        /// Joint index, 0-based.
        joint: usize,
    },
    /// The output or the state would overflow (gains or inputs far too large).
    #[error("joint {}: the controller output or state would not be finite; reduce the gains or the error", joint + 1)]
    NonFiniteOutput {
        /// Joint index, 0-based.
        joint: usize,
    },
}

impl ControlFault {
    /// Stable machine-readable code of the fault kind.
    pub fn code(&self) -> &'static str {
        self.into()
    }

    /// The joint (0-based) the fault refers to, if any.
    pub fn joint(&self) -> Option<usize> {
        match self {
            ControlFault::InvalidTimeStep { .. } => None,
            ControlFault::NonFiniteInput { joint, .. } | ControlFault::NonFiniteOutput { joint } => {
                Some(*joint)
            }
        }
    }
}

/// The field of a controller configuration that a [`ControllerSpecError`] refers to.
#[derive(Clone, Copy, Debug, PartialEq, Eq, strum::IntoStaticStr)]
#[strum(serialize_all = "snake_case")]
pub enum ControlField {
    /// Proportional gain, rad/rad.
    Kp,
    /// Integral gain, 1/s.
    Ki,
    /// Derivative gain, s.
    Kd,
    /// `PidSpec::derivative_filter_s`, s.
    #[strum(serialize = "derivative_filter_s")]
    DerivativeFilter,
    /// `FilteredPiSpec::filter_time_constant_s`, s.
    #[strum(serialize = "filter_time_constant_s")]
    FilterTimeConstant,
    /// `OutputLimits::min_rad` and `OutputLimits::max_rad`, rad.
    #[strum(serialize = "output_limits_rad")]
    OutputLimits,
    /// `OutputLimits::max_rate_rad_s`, rad/s.
    #[strum(serialize = "max_rate_rad_s")]
    MaxRate,
    /// `AntiWindup::BackCalculation::tracking_time_s`, s.
    #[strum(serialize = "tracking_time_s")]
    TrackingTime,
    /// A setting of the feedforward controller's own (models, servo, adaptation).
    Feedforward,
}

impl ControlField {
    /// Stable name of the field (the configuration key, with its SI unit suffix).
    pub fn name(self) -> &'static str {
        self.into()
    }
}

/// Why a controller configuration was refused. `joint` is 0-based; every variant names the field
/// to change.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error, strum::IntoStaticStr)]
#[strum(serialize_all = "snake_case")]
pub enum ControllerSpecError {
    /// A value is NaN, or infinite where only a finite value makes sense.
    #[error("{}: value {value} is not allowed; give a finite number", indexed_field_path("joints", *.joint, .field.name()))]
    NonFinite {
        /// Joint index (0-based), `None` for settings shared by all joints.
        joint: Option<usize>,
        /// The offending field.
        field: ControlField,
        /// The value found.
        value: f64,
    },
    /// A gain or a time constant is negative.
    #[error("{}: value {value} is negative; give a value >= 0", indexed_field_path("joints", *.joint, .field.name()))]
    Negative {
        /// Joint index (0-based), `None` for settings shared by all joints.
        joint: Option<usize>,
        /// The offending field.
        field: ControlField,
        /// The value found.
        value: f64,
    },
    /// A rate limit or a tracking time is zero or negative.
    #[error("{}: value {value} must be > 0 (use infinity for no rate limit)", field.name())]
    NonPositive {
        /// `MaxRate` or `TrackingTime`.
        field: ControlField,
        /// The value found.
        value: f64,
    },
    /// A setting of the feedforward controller's own (its models, servo or adaptation) is refused.
    #[error("feedforward.{setting}: refused ({code}); check the nominal actuator models and the feedforward settings")]
    Feedforward {
        /// The setting, e.g. `models`, `servo`, `sign_epsilon_rad_s`.
        setting: &'static str,
        /// The stable code of the underlying error.
        code: &'static str,
        /// Joint index (0-based), when one joint's model is at fault.
        joint: Option<usize>,
    },
    /// The output limits do not satisfy `min < max` with `min <= 0 <= max`.
    #[error("output_limits_rad: ({min_rad}, {max_rad}) must satisfy min <= 0 <= max and min < max (the zero correction must be allowed)")]
    InvalidOutputLimits {
        /// Lower limit, rad.
        min_rad: f64,
        /// Upper limit, rad.
        max_rad: f64,
    },
}

impl ControllerSpecError {
    /// Stable machine-readable code of the error kind.
    pub fn code(&self) -> &'static str {
        match self {
            ControllerSpecError::Feedforward { code, .. } => code,
            other => other.into(),
        }
    }

    /// The field the error refers to.
    pub fn field(&self) -> ControlField {
        match self {
            ControllerSpecError::NonFinite { field, .. }
            | ControllerSpecError::Negative { field, .. }
            | ControllerSpecError::NonPositive { field, .. } => *field,
            ControllerSpecError::InvalidOutputLimits { .. } => ControlField::OutputLimits,
            ControllerSpecError::Feedforward { .. } => ControlField::Feedforward,
        }
    }

    /// The joint (0-based) the error refers to, if any.
    pub fn joint(&self) -> Option<usize> {
        match self {
            ControllerSpecError::NonFinite { joint, .. } | ControllerSpecError::Negative { joint, .. } => {
                *joint
            }
            ControllerSpecError::Feedforward { joint, .. } => *joint,
            ControllerSpecError::NonPositive { .. } | ControllerSpecError::InvalidOutputLimits { .. } => None,
        }
    }
}

/// Why a [`FeedforwardSpec`] was refused; every variant names the field to change.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum FeedforwardSpecError {
    /// A joint's motor model is invalid.
    #[error("models[{joint}]: {source}")]
    Model {
        /// Joint index, 0-based.
        joint: usize,
        /// What is wrong with it.
        source: ActuatorError,
    },
    /// The servo parameters are invalid.
    #[error("servo: {0}")]
    Servo(ActuatorError),
    /// A value of the feedforward's own settings is out of range.
    #[error("{field}: value {value} is not allowed; it must be {requirement}")]
    InvalidValue {
        /// The field: `servo.kp`, `sign_epsilon_rad_s`, `adaptation.time_constant_s`,
        /// `adaptation.bound_fraction`, `adaptation.error_limit_v` or `feedback_filter_s`.
        field: &'static str,
        /// The value found, in the field's unit.
        value: f64,
        /// What is allowed.
        requirement: &'static str,
    },
    /// A feedback setting (gains, limits, anti-windup) is invalid; the inner error names the joint
    /// and the field (its `joints[j].kp` is `feedback[j].kp` here).
    #[error("feedback: {0}")]
    Feedback(ControllerSpecError),
}

impl FeedforwardSpecError {
    /// Stable machine-readable code of the error kind (the inner error's code for `Model`,
    /// `Servo` and `Feedback`).
    pub fn code(&self) -> &'static str {
        match self {
            FeedforwardSpecError::Model { source, .. } | FeedforwardSpecError::Servo(source) => source.code(),
            FeedforwardSpecError::InvalidValue { .. } => "invalid_value",
            FeedforwardSpecError::Feedback(inner) => inner.code(),
        }
    }

    /// The field the error refers to: `models`, `servo`, the field of `InvalidValue`, or
    /// `feedback`.
    pub fn field(&self) -> &'static str {
        match self {
            FeedforwardSpecError::Model { .. } => "models",
            FeedforwardSpecError::Servo(_) => "servo",
            FeedforwardSpecError::InvalidValue { field, .. } => field,
            FeedforwardSpecError::Feedback(_) => "feedback",
        }
    }

    /// The joint (0-based) the error refers to, if any.
    pub fn joint(&self) -> Option<usize> {
        match self {
            FeedforwardSpecError::Model { joint, .. } => Some(*joint),
            FeedforwardSpecError::Feedback(inner) => inner.joint(),
            _ => None,
        }
    }
}

/// `Ok` when `value` is finite and `>= 0`.
pub(crate) fn check_non_negative(
    value: f64,
    joint: Option<usize>,
    field: ControlField,
) -> Result<(), ControllerSpecError> {
    if !value.is_finite() {
        Err(ControllerSpecError::NonFinite { joint, field, value })
    } else if value < 0.0 {
        Err(ControllerSpecError::Negative { joint, field, value })
    } else {
        Ok(())
    }
}

impl From<FeedforwardSpecError> for ControllerSpecError {
    /// A feedback error stays what it is; the feedforward's own settings become `Feedforward`.
    fn from(error: FeedforwardSpecError) -> Self {
        match error {
            FeedforwardSpecError::Feedback(inner) => inner,
            other => ControllerSpecError::Feedforward {
                setting: other.field(),
                code: other.code(),
                joint: other.joint(),
            },
        }
    }
}
