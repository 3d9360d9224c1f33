//! `parapose._core`: the Python extension of Parapose (PyO3 + rust-numpy).
//!
//! Thin bindings: conversions live in [`convert`], exceptions in [`errors`]; all computation is
//! in `parapose-core`. The public Python API is `parapose` (python/parapose), not this module.

mod actuator;
mod convert;
mod drivers;
mod dynamixel;
mod emulator;
mod errors;
mod fields;
mod names;
mod probe;
mod protocol;
mod robot;
mod run_error;
mod run_report;
mod runtime;
mod sim;
mod sim_config;
mod trajectory;
mod ups;
mod view;

use pyo3::prelude::*;

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_class::<robot::PyRobotModel>()?;
    m.add_class::<ups::PyUpsModel>()?;
    m.add("ModelError", py.get_type::<errors::ModelError>())?;
    m.add("KinematicsError", py.get_type::<errors::KinematicsError>())?;
    m.add_function(wrap_pyfunction!(trajectory::thesis_trajectory, m)?)?;
    m.add_function(wrap_pyfunction!(trajectory::thesis_trajectory_names, m)?)?;
    m.add_function(wrap_pyfunction!(trajectory::thesis_trajectory_duration, m)?)?;
    m.add("ActuatorError", py.get_type::<actuator::ActuatorError>())?;
    m.add_function(wrap_pyfunction!(actuator::actuator_defaults, m)?)?;
    m.add_function(wrap_pyfunction!(actuator::check_motor, m)?)?;
    m.add_function(wrap_pyfunction!(actuator::check_servo, m)?)?;
    m.add_function(wrap_pyfunction!(actuator::nonlinear_motor_limits, m)?)?;
    m.add_function(wrap_pyfunction!(actuator::motor_spread_six, m)?)?;
    m.add_function(wrap_pyfunction!(actuator::motor_voltage_response, m)?)?;
    m.add_function(wrap_pyfunction!(actuator::motor_servo_response, m)?)?;
    m.add_function(wrap_pyfunction!(actuator::motor_error_norms, m)?)?;
    m.add_function(wrap_pyfunction!(actuator::motor_responses, m)?)?;
    names::register(m)?;
    sim::register(m)?;
    protocol::register(m)?;
    emulator::register(m)?;
    dynamixel::register(m)?;
    runtime::register(m)?;
    probe::register(m)?;
    view::register(m)?;
    Ok(())
}
