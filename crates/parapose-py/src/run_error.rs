//! `RunError` (args `(code, message)`): a run refused before any motion — its settings, its
//! drivers, its robot's initial state — and the codes of the runtime's refusals.

use parapose_rt::RuntimeError;
use pyo3::create_exception;
use pyo3::exceptions::PyValueError;
use pyo3::PyErr;

create_exception!(
    _core,
    RunError,
    PyValueError,
    "A run was refused before any motion. args: (code, message)."
);

pub(crate) fn refused(code: &str, message: String) -> PyErr {
    RunError::new_err((code.to_string(), message))
}

pub(crate) fn invalid(message: String) -> PyErr {
    refused("invalid_argument", message)
}

pub(crate) fn runtime_error(error: &RuntimeError) -> PyErr {
    let code = match error {
        RuntimeError::InvalidSetting { .. } => "invalid_setting",
        RuntimeError::Limits(_) => "invalid_limits",
        RuntimeError::TrajectoryTooShort { .. } => "trajectory_too_short",
        RuntimeError::InfeasibleSetpoint { .. } => "infeasible_setpoint",
        RuntimeError::InfeasibleJointSetpoint { .. } => "infeasible_joint_setpoint",
        RuntimeError::Controller(_) => "invalid_controller",
        RuntimeError::Servo(_) => "invalid_servo",
        RuntimeError::Estimator(_) => "invalid_estimator",
        RuntimeError::NoInitialState(_) => "no_initial_state",
        RuntimeError::Log(_) => "log_failed",
        RuntimeError::LoopThread(_) => "loop_thread_failed",
    };
    refused(code, error.to_string())
}
