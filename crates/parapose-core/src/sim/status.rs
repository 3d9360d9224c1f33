//! How a run ended: [`RunStatus`], with a stable numeric [`StatusCode`] and names.

use crate::actuator::ActuatorFault;
use crate::control::ControlFault;
use crate::kinematics::FkFailure;
use crate::legs::JointUnit;
use crate::metrics::AXIS_NAMES;

/// Stable numeric code of a run's outcome (for arrays in bindings and logs).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, strum::IntoStaticStr, strum::VariantArray)]
#[strum(serialize_all = "snake_case")]
#[repr(u8)]
pub enum StatusCode {
    /// Every sample was run.
    Completed = 0,
    /// Stopped: a signal left its bounds (see [`Divergence`]).
    Diverged = 1,
    /// Stopped: the plant's forward kinematics failed.
    FkFailed = 2,
    /// Stopped: an actuator refused a step.
    ActuatorFault = 3,
    /// Stopped: the controller refused an update.
    ControllerFault = 4,
    /// Not run: the variant's configuration was refused (batch only, see
    /// [`simulate_batch`](super::simulate_batch)).
    Refused = 5,
}

impl StatusCode {
    /// Stable snake-case name (`completed`, `diverged`, `fk_failed`, `actuator_fault`,
    /// `controller_fault`, `refused`).
    pub fn name(self) -> &'static str {
        self.into()
    }
}

/// Which bound a diverged run crossed.
#[derive(Clone, Copy, Debug, PartialEq, strum::IntoStaticStr)]
#[strum(serialize_all = "snake_case")]
pub enum Divergence {
    /// A computed signal is NaN or infinite.
    NonFinite {
        /// Stable name of the signal (`joint_setpoints`, `pose_estimate`).
        signal: &'static str,
    },
    /// A true joint value (a crank's angle, a strut's length) is beyond the plant's joint
    /// limits by more than the margin.
    JointAngle {
        /// Joint index, 0-based.
        joint: usize,
        /// The joint value, in `unit`.
        value: f64,
        /// The plant's joint unit.
        unit: JointUnit,
    },
    /// A joint setpoint `θ_ff + C` is larger than its bound.
    JointSetpoint {
        /// Joint index, 0-based.
        joint: usize,
        /// The setpoint, in `unit`.
        value: f64,
        /// The model's joint unit.
        unit: JointUnit,
    },
    /// The true pose error exceeds its bound.
    PoseError {
        /// Axis index, 0-based (x, y, z, alpha, beta, gamma).
        axis: usize,
        /// The error `setpoint − pose`, m or rad.
        error: f64,
    },
    /// The model robot's IK fails for the pose estimate.
    EstimateUnreachable {
        /// The first failing leg, 0-based.
        leg: usize,
    },
    /// With the estimator: the model robot's IK fails for the target `setpoint − b̂`.
    TargetUnreachable {
        /// The first failing leg, 0-based.
        leg: usize,
    },
    /// With the estimator: the measured actuator angles assemble no verified pose of the model
    /// robot near the last one.
    AnglesUnassembled,
}

impl Divergence {
    /// Stable name of the reason (`non_finite`, `joint_angle`, `joint_setpoint`, `pose_error`,
    /// `estimate_unreachable`, `target_unreachable`, `angles_unassembled`).
    pub fn name(&self) -> &'static str {
        self.into()
    }
}

/// How a run ended. `sample` is the 0-based trajectory sample at which the stop was detected;
/// the samples before it (`0 … sample − 1`) are complete, recorded and in the metrics, the
/// sample itself is not.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum RunStatus {
    /// Every sample was run.
    Completed,
    /// A signal left its bounds.
    Diverged {
        /// Sample of the stop.
        sample: usize,
        /// The bound crossed.
        reason: Divergence,
    },
    /// The plant's FK failed (the actuator angles assemble no platform pose near the last one).
    FkFailed {
        /// Sample of the stop.
        sample: usize,
        /// The solver's failure.
        failure: FkFailure,
    },
    /// An actuator refused the step from this sample to the next.
    ActuatorFault {
        /// Sample of the stop.
        sample: usize,
        /// The fault.
        fault: ActuatorFault,
    },
    /// The controller refused its update at this sample.
    ControllerFault {
        /// Sample of the stop.
        sample: usize,
        /// The fault.
        fault: ControlFault,
    },
}

impl RunStatus {
    /// The numeric code.
    pub fn code(&self) -> StatusCode {
        match self {
            RunStatus::Completed => StatusCode::Completed,
            RunStatus::Diverged { .. } => StatusCode::Diverged,
            RunStatus::FkFailed { .. } => StatusCode::FkFailed,
            RunStatus::ActuatorFault { .. } => StatusCode::ActuatorFault,
            RunStatus::ControllerFault { .. } => StatusCode::ControllerFault,
        }
    }

    /// Stable name of the outcome ([`StatusCode::name`]).
    pub fn name(&self) -> &'static str {
        self.code().name()
    }

    /// True for [`RunStatus::Completed`].
    pub fn is_completed(&self) -> bool {
        matches!(self, RunStatus::Completed)
    }

    /// The sample of the stop, `None` when completed.
    pub fn sample(&self) -> Option<usize> {
        match self {
            RunStatus::Completed => None,
            RunStatus::Diverged { sample, .. }
            | RunStatus::FkFailed { sample, .. }
            | RunStatus::ActuatorFault { sample, .. }
            | RunStatus::ControllerFault { sample, .. } => Some(*sample),
        }
    }

    /// Stable name of the detail: the divergence reason, the FK status, or the fault's code;
    /// `""` when completed.
    pub fn detail(&self) -> &'static str {
        match self {
            RunStatus::Completed => "",
            RunStatus::Diverged { reason, .. } => reason.name(),
            RunStatus::FkFailed { failure, .. } => failure.status.name(),
            RunStatus::ActuatorFault { fault, .. } => fault.code(),
            RunStatus::ControllerFault { fault, .. } => fault.code(),
        }
    }
}

impl std::fmt::Display for RunStatus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            RunStatus::Completed => write!(f, "completed"),
            RunStatus::Diverged { sample, reason } => {
                write!(f, "diverged at sample {sample}: ")?;
                match reason {
                    Divergence::NonFinite { signal } => write!(f, "{signal} is not finite"),
                    Divergence::JointAngle { joint, value, unit } => {
                        let noun = if *unit == JointUnit::Rad { "angle" } else { "length" };
                        write!(f, "joint {} {noun} {value} {} is beyond its limits", joint + 1, unit.name())
                    }
                    Divergence::JointSetpoint { joint, value, unit } => {
                        write!(f, "joint {} setpoint {value} {} is beyond its bound", joint + 1, unit.name())
                    }
                    Divergence::PoseError { axis, error } => {
                        let unit = if *axis < 3 { "m" } else { "rad" };
                        write!(f, "{} error {error} {unit} exceeds the bound", AXIS_NAMES[*axis])
                    }
                    Divergence::EstimateUnreachable { leg } => {
                        write!(f, "leg {} of the model robot cannot reach the pose estimate", leg + 1)
                    }
                    Divergence::TargetUnreachable { leg } => write!(
                        f,
                        "leg {} of the model robot cannot reach the setpoint less the estimated offset",
                        leg + 1
                    ),
                    Divergence::AnglesUnassembled => {
                        write!(f, "the measured actuator angles assemble no pose of the model robot")
                    }
                }
            }
            RunStatus::FkFailed { sample, failure } => {
                write!(f, "stopped at sample {sample}: plant {failure}")
            }
            RunStatus::ActuatorFault { sample, fault } => write!(f, "stopped at sample {sample}: {fault}"),
            RunStatus::ControllerFault { sample, fault } => {
                write!(f, "stopped at sample {sample}: controller: {fault}")
            }
        }
    }
}
