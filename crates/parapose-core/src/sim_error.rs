//! Why a simulation was refused before it ran ([`SimError`], re-exported as `sim::SimError`).
//!
//! Below `sim` and `estimator`: the pose estimator refuses its settings with the same error as
//! the simulation that configures it.

use crate::actuator::ActuatorError;
use crate::control::ControllerSpecError;
use crate::legs::{JointStatus, JointUnit, LegKind};
use crate::ranges::Range;

/// Why a simulation (or one variant of a batch) was refused before its first step. Every
/// variant names what to change; [`SimError::code`] is a stable machine-readable code. Faults
/// *during* a run are not errors: the run stops with a [`RunStatus`](crate::sim::RunStatus).
#[derive(Clone, Debug, PartialEq, thiserror::Error, strum::IntoStaticStr)]
#[strum(serialize_all = "snake_case")]
pub enum SimError {
    /// A numeric setting is NaN, infinite or out of its range.
    #[error("{name}: value {value} is out of range; {expected}")]
    InvalidParameter {
        /// Stable name of the setting (e.g. `"dt_s"`, `"tracker.rate_hz"`).
        name: &'static str,
        /// The value found.
        value: f64,
        /// The range accepted.
        expected: &'static str,
    },
    /// The trajectory has more samples than a simulation may record
    /// ([`MAX_SIMULATION_SAMPLES`](crate::ranges::MAX_SIMULATION_SAMPLES)).
    #[error(
        "the trajectory has {samples} samples, more than the {max} a simulation may have; shorten the \
         duration or lengthen the step"
    )]
    TooManySamples {
        /// Samples found.
        samples: usize,
        /// The most accepted.
        max: usize,
    },
    /// The trajectory has fewer than two samples.
    #[error(
        "the trajectory has {samples} samples; give at least 2 setpoint poses (N + 1 rows, one per step)"
    )]
    TrajectoryTooShort {
        /// Samples found.
        samples: usize,
    },
    /// A setpoint pose has a NaN or infinite component.
    #[error("trajectory sample {sample} (t = {time_s} s): {} is not finite", crate::metrics::AXIS_NAMES[*.axis])]
    NonFiniteSetpoint {
        /// Sample index, 0-based.
        sample: usize,
        /// Time of the sample, s.
        time_s: f64,
        /// Axis index, 0-based (x, y, z, alpha, beta, gamma).
        axis: usize,
    },
    /// The model robot's IK fails for a setpoint pose (the first such sample and leg).
    #[error(
        "trajectory sample {sample} (t = {time_s} s): leg {} of the model robot {}; change the trajectory or the robot",
        leg + 1,
        leg_problem(*status, *joint, *unit)
    )]
    InfeasibleSetpoint {
        /// Sample index, 0-based.
        sample: usize,
        /// Time of the sample, s.
        time_s: f64,
        /// Leg index, 0-based.
        leg: usize,
        /// Why: unreachable, other assembly mode, outside the joint limits (a crank); outside
        /// the stroke or a cone (a strut).
        status: JointStatus,
        /// The joint value when it is outside a limit, in `unit` (NaN otherwise).
        joint: f64,
        /// The joint unit of the model robot (rad for cranks, m for struts).
        unit: JointUnit,
    },
    /// The plant and the model robot have different leg kinds.
    #[error(
        "the plant is a {} robot and the model a {} robot; give a model of the plant's kind",
        plant.name(),
        model.name()
    )]
    MixedLegKinds {
        /// The plant's leg kind.
        plant: LegKind,
        /// The model's leg kind.
        model: LegKind,
    },
    /// An actuator model, servo or sensor setting was refused.
    #[error("actuators: {0}")]
    #[strum(serialize = "invalid_actuators")]
    Actuator(#[from] ActuatorError),
    /// A controller configuration was refused.
    #[error("controller: {0}")]
    #[strum(serialize = "invalid_controller")]
    Controller(#[from] ControllerSpecError),
    /// A recording buffer does not have one row per sample.
    #[error("{buffer} has {found} rows, must have {expected} (one per trajectory sample)")]
    BufferLength {
        /// Stable name of the buffer (e.g. `"pose_true"`).
        buffer: &'static str,
        /// Rows required.
        expected: usize,
        /// Rows found.
        found: usize,
    },
}

fn leg_problem(status: JointStatus, joint: f64, unit: JointUnit) -> String {
    use crate::kinematics::ups::UpsLegStatus;
    use crate::kinematics::LegStatus;
    let unit = unit.name();
    match status {
        JointStatus::Rss(LegStatus::OutsideLimits) => {
            format!("needs {joint} {unit}, outside its joint limits")
        }
        JointStatus::Rss(LegStatus::OtherAssembly) => "would need the other assembly mode".to_string(),
        JointStatus::Rss(LegStatus::NonFinite) | JointStatus::Ups(UpsLegStatus::NonFinite) => {
            "got a non-finite pose".to_string()
        }
        JointStatus::Rss(LegStatus::Unreachable | LegStatus::Ok) | JointStatus::Ups(UpsLegStatus::Ok) => {
            "cannot reach the pose".to_string()
        }
        JointStatus::Ups(UpsLegStatus::OutsideStroke) => format!("needs {joint} {unit}, outside its stroke"),
        JointStatus::Ups(UpsLegStatus::BaseCone) => {
            format!("needs {joint} {unit} with the strut past its base joint's cone limit")
        }
        JointStatus::Ups(UpsLegStatus::PlatformCone) => {
            format!("needs {joint} {unit} with the strut past its platform joint's cone limit")
        }
    }
}

impl SimError {
    /// Stable machine-readable code of the error kind.
    pub fn code(&self) -> &'static str {
        self.into()
    }

    /// The trajectory sample (0-based) the error refers to, if any.
    pub fn sample(&self) -> Option<usize> {
        match self {
            SimError::NonFiniteSetpoint { sample, .. } | SimError::InfeasibleSetpoint { sample, .. } => {
                Some(*sample)
            }
            _ => None,
        }
    }

    /// The leg (0-based) the error refers to, if any.
    pub fn leg(&self) -> Option<usize> {
        match self {
            SimError::InfeasibleSetpoint { leg, .. } => Some(*leg),
            _ => None,
        }
    }
}

/// `Ok(value)` when `value` is finite and `ok(value)` holds; otherwise `InvalidParameter`.
pub(crate) fn check(
    name: &'static str,
    value: f64,
    expected: &'static str,
    ok: impl Fn(f64) -> bool,
) -> Result<f64, SimError> {
    if value.is_finite() && ok(value) {
        Ok(value)
    } else {
        Err(SimError::InvalidParameter { name, value, expected })
    }
}

/// `Ok(value)` when `value` is within `range` ([`crate::ranges`]); otherwise `InvalidParameter`
/// naming `name` and the range.
pub(crate) fn check_range(name: &'static str, value: f64, range: &Range) -> Result<f64, SimError> {
    check(name, value, range.expected, |v| range.contains(v))
}
