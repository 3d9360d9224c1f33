//! Exceptions raised by `parapose._core`, carrying the core error's stable code and location.
//!
//! `parapose` (Python) catches these and raises its typed `ParaposeError` subclasses with the
//! robot file's key names; a direct `_core` user still gets the code, leg and field as `args`.

use parapose_core::kinematics::KinematicsError as CoreKinematicsError;
use parapose_core::model::ModelError as CoreModelError;
use pyo3::create_exception;
use pyo3::exceptions::PyValueError;
use pyo3::PyErr;

create_exception!(
    _core,
    ModelError,
    PyValueError,
    "A robot description was refused. args: (code, leg (0-based) or None, field, message)."
);
create_exception!(
    _core,
    KinematicsError,
    PyValueError,
    "A pose-level quantity is undefined. args: (code, leg (0-based) or None, message)."
);

/// The Python exception of a [`CoreModelError`].
pub fn model_error(error: &CoreModelError) -> PyErr {
    ModelError::new_err((error.code(), error.leg(), error.field().name(), error.to_string()))
}

/// The Python exception of a [`CoreKinematicsError`].
pub fn kinematics_error(error: &CoreKinematicsError) -> PyErr {
    let (code, leg) = match error {
        CoreKinematicsError::NonFinite => ("non_finite", None),
        CoreKinematicsError::Unreachable { leg } => ("unreachable", Some(*leg)),
        CoreKinematicsError::SerialSingularity { leg } => ("serial_singularity", Some(*leg)),
    };
    KinematicsError::new_err((code, leg, error.to_string()))
}
