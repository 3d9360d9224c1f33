//! The actuator models of `parapose-core` for Python: parameter checks, nominal values, the seeded
//! six-actuator spread and the open-loop and servoed responses of one actuator.
//!
//! A motor crosses the boundary as `(kind, params, sign_epsilon)`: `kind` is `"linear"` (params
//! `[K, J, b, L, R]`) or `"nonlinear"` (params `[K1, …, K8]`, `sign_epsilon` the smoothing ε of
//! `sgn`, rad/s; ignored for the linear model). A servo is `(kp, kd, voltage_limit, tau)` (V/rad,
//! V·s/rad, V, s). Every refusal is an [`ActuatorError`] whose `args` carry the core's stable code,
//! the parameter name (or `None`), the sample index (or `None`) and the message. The helpers
//! [`motor_model`], [`servo_params`] and [`actuator_error`] are the one conversion for every
//! binding that takes actuator models (e.g. the simulator's).

use numpy::{PyArray1, PyArray2, PyReadonlyArray1, PyReadonlyArray2, PyUntypedArrayMethods, ToPyArray};
use parapose_core::actuator::batch_response::{self, Candidate, Experiment, InputKind};
use parapose_core::actuator::{
    self, ActuatorError as CoreActuatorError, LinearMotorParams, MotorModel, MotorState,
    NonlinearMotorParams, ResponseTiming, ServoParams, DEFAULT_DERIVATIVE_FILTER_TAU_S,
    DEFAULT_SIGN_EPSILON_RAD_S, DEFAULT_VOLTAGE_LIMIT_V, MAX_SPREAD_FRACTION, RK4_STABILITY_LIMIT,
    SPREAD_CLIP_SIGMA,
};
use pyo3::create_exception;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{flat_to_array, rows};

create_exception!(
    _core,
    ActuatorError,
    PyValueError,
    "An actuator model, servo or response request was refused. args: (code, parameter or None, \
     sample index or None, message)."
);

/// The Python exception of a [`CoreActuatorError`].
pub fn actuator_error(error: &CoreActuatorError) -> PyErr {
    let index = match error {
        CoreActuatorError::NonFiniteInput { index, .. } | CoreActuatorError::Diverged { index } => {
            Some(*index)
        }
        _ => None,
    };
    let parameter = match error {
        CoreActuatorError::NonFiniteInput { buffer, .. }
        | CoreActuatorError::LengthMismatch { buffer, .. } => Some(*buffer),
        CoreActuatorError::InvalidTimeStep { .. } => Some("dt"),
        CoreActuatorError::InvalidSpread { .. } => Some("spread"),
        CoreActuatorError::TooManySteps { .. } => Some("substeps"),
        _ => error.parameter(),
    };
    ActuatorError::new_err((error.code(), parameter, index, error.to_string()))
}

fn refuse(code: &str, parameter: &str, message: String) -> PyErr {
    ActuatorError::new_err((code.to_string(), Some(parameter.to_string()), None::<usize>, message))
}

/// The validated core model of `(kind, params, sign_epsilon)`.
pub fn motor_model(kind: &str, params: &[f64], sign_epsilon: f64) -> PyResult<MotorModel> {
    let built = match kind {
        "linear" => {
            let values: [f64; 5] = params.try_into().map_err(|_| {
                refuse(
                    "wrong_length",
                    "params",
                    format!("a linear motor has 5 parameters [K, J, b, L, R], got {}", params.len()),
                )
            })?;
            MotorModel::linear(LinearMotorParams::from_array(values))
        }
        "nonlinear" => {
            let k: [f64; 8] = params.try_into().map_err(|_| {
                refuse(
                    "wrong_length",
                    "params",
                    format!("a nonlinear motor has 8 parameters [K1, …, K8], got {}", params.len()),
                )
            })?;
            MotorModel::nonlinear(NonlinearMotorParams { k, sign_epsilon_rad_s: sign_epsilon })
        }
        other => {
            return Err(refuse(
                "unknown_kind",
                "kind",
                format!("unknown motor kind {other:?}; use \"linear\" or \"nonlinear\""),
            ))
        }
    };
    built.map_err(|e| actuator_error(&e))
}

/// The validated core servo of `(kp, kd, voltage_limit, tau)`.
pub fn servo_params(servo: (f64, f64, f64, f64)) -> PyResult<ServoParams> {
    let (kp_v_per_rad, kd_v_s_per_rad, voltage_limit_v, derivative_filter_tau_s) = servo;
    ServoParams { kp_v_per_rad, kd_v_s_per_rad, voltage_limit_v, derivative_filter_tau_s }
        .validate()
        .map_err(|e| actuator_error(&e))
}

fn timing(dt_s: f64, substeps: u32) -> ResponseTiming {
    ResponseTiming { dt_s, substeps }
}

fn contiguous<'a>(array: &'a PyReadonlyArray1<'_, f64>, name: &str) -> PyResult<&'a [f64]> {
    array.as_slice().map_err(|_| PyValueError::new_err(format!("{name}: array must be C-contiguous")))
}

/// The nominal parameters and numerical constants of the core models, as a dict.
#[pyfunction]
pub fn actuator_defaults(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    let out = PyDict::new(py);
    out.set_item("linear", LinearMotorParams::NOMINAL.to_array().to_vec())?;
    out.set_item("linear_names", LinearMotorParams::NAMES.to_vec())?;
    out.set_item("nonlinear", NonlinearMotorParams::NOMINAL.k.to_vec())?;
    out.set_item("nonlinear_names", NonlinearMotorParams::NAMES.to_vec())?;
    out.set_item("sign_epsilon", DEFAULT_SIGN_EPSILON_RAD_S)?;
    let servo = ServoParams::NOMINAL;
    out.set_item(
        "servo",
        (servo.kp_v_per_rad, servo.kd_v_s_per_rad, servo.voltage_limit_v, servo.derivative_filter_tau_s),
    )?;
    out.set_item("voltage_limit", DEFAULT_VOLTAGE_LIMIT_V)?;
    out.set_item("derivative_filter_tau", DEFAULT_DERIVATIVE_FILTER_TAU_S)?;
    out.set_item("max_spread_fraction", MAX_SPREAD_FRACTION)?;
    out.set_item("spread_clip_sigma", SPREAD_CLIP_SIGMA)?;
    out.set_item("rk4_stability_limit", RK4_STABILITY_LIMIT)?;
    Ok(out)
}

/// Validate a motor; raises `ActuatorError` naming the parameter.
#[pyfunction]
pub fn check_motor(kind: &str, params: Vec<f64>, sign_epsilon: f64) -> PyResult<()> {
    motor_model(kind, &params, sign_epsilon).map(|_| ())
}

/// Validate a servo `(kp, kd, voltage_limit, tau)`; raises `ActuatorError` naming the parameter.
#[pyfunction]
pub fn check_servo(servo: (f64, f64, f64, f64)) -> PyResult<()> {
    servo_params(servo).map(|_| ())
}

/// Stiction dead band of a proportional servo of gain `kp` (V/rad) around its setpoint, rad, and
/// the largest RK4 step stable on the smoothed friction, s, of a nonlinear motor.
#[pyfunction]
pub fn nonlinear_motor_limits(params: Vec<f64>, sign_epsilon: f64, kp: f64) -> PyResult<(f64, f64)> {
    match motor_model("nonlinear", &params, sign_epsilon)? {
        MotorModel::Nonlinear(p) => Ok((p.stiction_dead_band_rad(kp), p.max_stable_time_step_s())),
        MotorModel::Linear(_) => unreachable!("motor_model(\"nonlinear\") builds a nonlinear model"),
    }
}

/// Six spread copies of a motor for a robot's six actuators: `(6, P)` parameters (see
/// `MotorModel::spread_six`: factor `1 + fraction · clamp(N(0, 1), ±3)` per parameter, stream 0 of
/// `seed`; ε is not spread).
#[pyfunction]
pub fn motor_spread_six<'py>(
    py: Python<'py>,
    kind: &str,
    params: Vec<f64>,
    sign_epsilon: f64,
    fraction: f64,
    seed: u64,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let six = motor_model(kind, &params, sign_epsilon)?
        .spread_six(fraction, seed)
        .map_err(|e| actuator_error(&e))?;
    let flat: Vec<f64> = six
        .iter()
        .flat_map(|model| match model {
            MotorModel::Linear(p) => p.to_array().to_vec(),
            MotorModel::Nonlinear(p) => p.k.to_vec(),
        })
        .collect();
    flat_to_array(py, flat, params.len())
}

/// Angle response `(N,)` rad of a motor to voltages `(N,)` V held over samples of `dt_s` (s),
/// from `initial_state` `(θ rad, ω rad/s, i A)`, `substeps` RK4 steps per sample.
#[pyfunction]
#[pyo3(signature = (kind, params, sign_epsilon, initial_state, dt_s, substeps, voltages))]
#[allow(clippy::too_many_arguments)]
pub fn motor_voltage_response<'py>(
    py: Python<'py>,
    kind: &str,
    params: Vec<f64>,
    sign_epsilon: f64,
    initial_state: [f64; 3],
    dt_s: f64,
    substeps: u32,
    voltages: PyReadonlyArray1<'py, f64>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let model = motor_model(kind, &params, sign_epsilon)?;
    let voltages = contiguous(&voltages, "voltages")?;
    let mut angles = vec![0.0; voltages.len()];
    let initial = MotorState::from_array(initial_state);
    py.detach(|| actuator::voltage_response(&model, &initial, timing(dt_s, substeps), voltages, &mut angles))
        .map_err(|e| actuator_error(&e))?;
    Ok(angles.to_pyarray(py))
}

/// Angle `(N,)` rad and voltage `(N,)` V response of the servoed motor to setpoints `(N,)` rad,
/// from rest at `initial_angle` rad; servo `(kp, kd, voltage_limit, tau)`.
#[pyfunction]
#[pyo3(signature = (kind, params, sign_epsilon, servo, initial_angle, dt_s, substeps, setpoints))]
#[allow(clippy::too_many_arguments, clippy::type_complexity)]
pub fn motor_servo_response<'py>(
    py: Python<'py>,
    kind: &str,
    params: Vec<f64>,
    sign_epsilon: f64,
    servo: (f64, f64, f64, f64),
    initial_angle: f64,
    dt_s: f64,
    substeps: u32,
    setpoints: PyReadonlyArray1<'py, f64>,
) -> PyResult<(Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>)> {
    let model = motor_model(kind, &params, sign_epsilon)?;
    let servo = servo_params(servo)?;
    let setpoints = contiguous(&setpoints, "setpoints")?;
    let mut angles = vec![0.0; setpoints.len()];
    let mut voltages = vec![0.0; setpoints.len()];
    py.detach(|| {
        actuator::servo_response(
            &model,
            &servo,
            initial_angle,
            timing(dt_s, substeps),
            setpoints,
            &mut angles,
            Some(&mut voltages),
        )
    })
    .map_err(|e| actuator_error(&e))?;
    Ok((angles.to_pyarray(py), voltages.to_pyarray(py)))
}

/// The candidates of a batch: `(K, P)` motor parameters (unvalidated: the core validates each
/// row and penalises a refused one) and servos `(K, 4)` or `(1, 4)` (one for all) or none.
fn batch_candidates(
    kind: &str,
    params: &PyReadonlyArray2<'_, f64>,
    sign_epsilon: f64,
    servos: Option<&PyReadonlyArray2<'_, f64>>,
) -> PyResult<Vec<Candidate>> {
    let count = match kind {
        "linear" => 5,
        "nonlinear" => 8,
        other => {
            return Err(refuse(
                "unknown_kind",
                "kind",
                format!("unknown motor kind {other:?}; use \"linear\" or \"nonlinear\""),
            ))
        }
    };
    let shape = params.shape();
    if shape[1] != count || !params.is_c_contiguous() {
        return Err(PyValueError::new_err(format!(
            "params: expected a C-contiguous array of shape (K, {count}) for {kind} motors, got {shape:?}"
        )));
    }
    let flat = params.as_slice().map_err(|_| PyValueError::new_err("params: array must be C-contiguous"))?;
    let servo_rows: Option<&[[f64; 4]]> = servos.map(|s| rows::<4>(s, "servos")).transpose()?;
    if let Some(servo_rows) = servo_rows {
        if servo_rows.len() != 1 && servo_rows.len() != shape[0] {
            return Err(PyValueError::new_err(format!(
                "servos: expected 1 or {} rows (one per candidate), got {}",
                shape[0],
                servo_rows.len()
            )));
        }
    }
    let candidates = flat
        .chunks_exact(count)
        .enumerate()
        .map(|(row, values)| {
            let model = if count == 5 {
                MotorModel::Linear(LinearMotorParams::from_array(values.try_into().expect("5 columns")))
            } else {
                MotorModel::Nonlinear(NonlinearMotorParams {
                    k: values.try_into().expect("8 columns"),
                    sign_epsilon_rad_s: sign_epsilon,
                })
            };
            let servo = servo_rows.map(|servo_rows| {
                let [kp, kd, limit, tau] = servo_rows[if servo_rows.len() == 1 { 0 } else { row }];
                ServoParams {
                    kp_v_per_rad: kp,
                    kd_v_s_per_rad: kd,
                    voltage_limit_v: limit,
                    derivative_filter_tau_s: tau,
                }
            });
            Candidate { model, servo }
        })
        .collect();
    Ok(candidates)
}

fn input_kind(name: &str) -> PyResult<InputKind> {
    match name {
        "voltage" => Ok(InputKind::Voltage),
        "setpoint" => Ok(InputKind::Setpoint),
        other => Err(refuse(
            "unknown_input",
            "input_kind",
            format!("unknown input kind {other:?}; use \"voltage\" or \"setpoint\""),
        )),
    }
}

/// One experiment over `input` (`(N,)`, C-contiguous) of kind `input_kind`, from rest at
/// `initial_angle` rad, sampled every `dt_s` s with `substeps` RK4 steps a sample.
fn experiment<'a>(
    input: &'a PyReadonlyArray1<'_, f64>,
    input_kind: &str,
    initial_angle: f64,
    dt_s: f64,
    substeps: u32,
) -> PyResult<Experiment<'a>> {
    Ok(Experiment {
        input: contiguous(input, "input")?,
        kind: self::input_kind(input_kind)?,
        initial_angle_rad: initial_angle,
        timing: timing(dt_s, substeps),
    })
}

/// Error norms `(K,)` rad: `‖θ_k − measured‖₂` of each candidate `k` over one experiment (see
/// `parapose_core::actuator::batch_response`); `penalty` for a refused or diverging candidate.
/// `params` `(K, P)`, `servos` `(K, 4)` / `(1, 4)` `(kp, kd, voltage_limit, tau)` or `None` for a
/// voltage input; `input` `(N,)` V or rad, `measured` `(N,)` rad. All cores, the GIL released.
#[pyfunction]
#[pyo3(signature = (kind, params, sign_epsilon, servos, input_kind, initial_angle, dt_s, substeps, input, measured, penalty))]
#[allow(clippy::too_many_arguments)]
pub fn motor_error_norms<'py>(
    py: Python<'py>,
    kind: &str,
    params: PyReadonlyArray2<'py, f64>,
    sign_epsilon: f64,
    servos: Option<PyReadonlyArray2<'py, f64>>,
    input_kind: &str,
    initial_angle: f64,
    dt_s: f64,
    substeps: u32,
    input: PyReadonlyArray1<'py, f64>,
    measured: PyReadonlyArray1<'py, f64>,
    penalty: f64,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let candidates = batch_candidates(kind, &params, sign_epsilon, servos.as_ref())?;
    let experiment = experiment(&input, input_kind, initial_angle, dt_s, substeps)?;
    let measured = contiguous(&measured, "measured")?;
    let mut norms = vec![0.0; candidates.len()];
    py.detach(|| batch_response::error_norms(&candidates, &experiment, measured, penalty, &mut norms))
        .map_err(|e| actuator_error(&e))?;
    Ok(norms.to_pyarray(py))
}

/// Responses `(K, N)` rad of each candidate over one experiment, and per candidate `None` or the
/// stable code of why it has none (its row is then NaN). Arguments as `motor_error_norms`.
#[pyfunction]
#[pyo3(signature = (kind, params, sign_epsilon, servos, input_kind, initial_angle, dt_s, substeps, input))]
#[allow(clippy::too_many_arguments, clippy::type_complexity)]
pub fn motor_responses<'py>(
    py: Python<'py>,
    kind: &str,
    params: PyReadonlyArray2<'py, f64>,
    sign_epsilon: f64,
    servos: Option<PyReadonlyArray2<'py, f64>>,
    input_kind: &str,
    initial_angle: f64,
    dt_s: f64,
    substeps: u32,
    input: PyReadonlyArray1<'py, f64>,
) -> PyResult<(Bound<'py, PyArray2<f64>>, Vec<Option<&'static str>>)> {
    let candidates = batch_candidates(kind, &params, sign_epsilon, servos.as_ref())?;
    let experiment = experiment(&input, input_kind, initial_angle, dt_s, substeps)?;
    let samples = experiment.input.len();
    let mut angles = vec![0.0; candidates.len() * samples];
    let outcomes = py
        .detach(|| batch_response::responses(&candidates, &experiment, &mut angles))
        .map_err(|e| actuator_error(&e))?;
    let codes = outcomes.iter().map(|outcome| outcome.map(|error| error.code())).collect();
    Ok((flat_to_array(py, angles, samples.max(1))?, codes))
}
