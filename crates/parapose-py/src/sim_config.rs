//! The simulator's inputs from Python: the robots, the controller (a preset name or a dict),
//! the plant's actuators, the feedback (ideal or the tracker model), the estimator, the
//! measurement noise, the disturbances, the stop limits and the metrics options — every dict key
//! checked, an unknown one refused by name — and the refusal they raise, `SimulationError` (args
//! `(code, sample or None, leg or None, message)`). The runtime's `start_run` reads its
//! controller, actuator model and estimator through the same functions.

use parapose_core::actuator::{
    LinearMotorParams, MotorModel, NonlinearMotorParams, SensorParams, ServoParams, Transmission,
    TransmissionError, DEFAULT_SIGN_EPSILON_RAD_S,
};
use parapose_core::control::{
    controller_preset, model_based_preset, AntiWindup, ControllerSpec, ControllerSpecError, FilterTarget,
    FilteredPiSpec, OutputLimits, PiGains, PidGains, PidSpec, StartMode, CONTROLLER_PRESET_NAMES,
    MODEL_BASED_PRESET_NAMES,
};
use parapose_core::estimator::{preset_estimator, EstimatorSpec};
use parapose_core::legs::ParallelRobot;
use parapose_core::metrics::MetricsOptions;
use parapose_core::model::{RobotModel, LEG_COUNT};
use parapose_core::sim::{
    thesis_disturbance, MeasurementNoise, MotorSource, PlantActuators, PoseFeedback, PoseStep, SimError,
    StopLimits, TrackerParams,
};
use pyo3::create_exception;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::actuator::actuator_error;
use crate::fields::{floats_over, read_over_default, Fields};
use crate::robot::PyRobotModel;
use crate::ups::PyUpsModel;

create_exception!(
    _core,
    SimulationError,
    PyValueError,
    "A simulation was refused before it ran. args: (code, sample (0-based) or None, leg (0-based) or \
     None, message)."
);

// ---------------------------------------------------------------------------------------------
// Errors

pub(crate) fn invalid(message: String) -> PyErr {
    SimulationError::new_err(("invalid_argument", None::<usize>, None::<usize>, message))
}

pub(crate) fn sim_error(error: &SimError) -> PyErr {
    match error {
        SimError::Actuator(inner) => actuator_error(inner),
        SimError::Controller(inner) => controller_error(inner),
        _ => SimulationError::new_err((error.code(), error.sample(), error.leg(), error.to_string())),
    }
}

fn controller_error(error: &ControllerSpecError) -> PyErr {
    SimulationError::new_err((
        "invalid_controller",
        None::<usize>,
        error.joint(),
        format!("controller: {error} (code {})", error.code()),
    ))
}

// ---------------------------------------------------------------------------------------------
// Dicts with checked keys

// ---------------------------------------------------------------------------------------------
// Conversions of the inputs

/// The core model of a `_core.RobotModel` (a copy: the simulation owns its robots).
pub(crate) fn core_model(robot: &Bound<'_, PyRobotModel>) -> PyResult<RobotModel> {
    Ok(robot.get().core().clone())
}

/// The robot of a `_core.RobotModel` (6-RSS) or `_core.UpsModel` (6-UPS) as the simulator, the
/// runtime and the emulators take it (a copy), whose kinematics they call without knowing the leg
/// kind.
pub(crate) fn core_robot<T>(robot: &Bound<'_, T>) -> PyResult<ParallelRobot> {
    let robot = robot.as_any();
    if let Ok(rss) = robot.cast::<PyRobotModel>() {
        return Ok(ParallelRobot::Rss(rss.get().core().clone()));
    }
    if let Ok(ups) = robot.cast::<PyUpsModel>() {
        return Ok(ParallelRobot::Ups(ups.get().core().clone()));
    }
    let type_name = robot.get_type().name().map(|n| n.to_string()).unwrap_or_default();
    Err(invalid(format!("robot: a {type_name} is not a robot; give a _core.RobotModel or a _core.UpsModel")))
}

fn output_limits(fields: &mut Fields<'_>) -> PyResult<OutputLimits> {
    let mut limits = OutputLimits::UNLIMITED;
    if let Some(pair) = fields.floats("output_limits")? {
        let [min, max]: [f64; 2] = pair
            .try_into()
            .map_err(|_| invalid("controller.output_limits: expected (min, max) rad".to_string()))?;
        (limits.min_rad, limits.max_rad) = (min, max);
    }
    limits.max_rate_rad_s = fields.float_or("max_rate", f64::INFINITY)?;
    Ok(limits)
}

fn anti_windup(fields: &mut Fields<'_>) -> PyResult<AntiWindup> {
    match fields.item("anti_windup")? {
        None => Ok(AntiWindup::Clamping),
        Some(v) => {
            if let Ok(tracking_time_s) = v.extract::<f64>() {
                return Ok(AntiWindup::BackCalculation { tracking_time_s });
            }
            match v.extract::<String>().as_deref() {
                Ok("clamping") => Ok(AntiWindup::Clamping),
                Ok("none") => Ok(AntiWindup::None),
                _ => Err(invalid(
                    "controller.anti_windup: use \"clamping\", \"none\" or a back-calculation tracking time (s)"
                        .to_string(),
                )),
            }
        }
    }
}

fn start_mode(fields: &mut Fields<'_>) -> PyResult<StartMode> {
    match fields.string("start")?.as_deref() {
        None | Some("bumpless") => Ok(StartMode::Bumpless),
        Some("cold") => Ok(StartMode::Cold),
        Some(other) => Err(invalid(format!("controller.start: {other:?}; use \"bumpless\" or \"cold\""))),
    }
}

/// Every controller preset name: the model-free ones, then the model-based ones.
pub(crate) fn preset_names() -> Vec<&'static str> {
    CONTROLLER_PRESET_NAMES.iter().chain(MODEL_BASED_PRESET_NAMES.iter()).copied().collect()
}

/// The models a model-based controller preset may use: the nominal model of a spread (never the
/// spread plant's own), or the given per-actuator models (e.g. identified ones).
fn controller_models(actuators: &PlantActuators) -> [MotorModel; LEG_COUNT] {
    match actuators.motors {
        MotorSource::Spread { nominal, .. } => [nominal; LEG_COUNT],
        MotorSource::PerActuator(models) => models,
    }
}

/// A preset name, or `{"kind": "open-loop" | "pid" | "filtered-pi", ...}`; a model-based preset
/// (`parapose-ff`) is built on `actuators`' nominal models and servo.
pub(crate) fn controller_spec(
    object: Option<&Bound<'_, PyAny>>,
    actuators: &PlantActuators,
) -> PyResult<ControllerSpec> {
    let Some(object) = object.filter(|o| !o.is_none()) else {
        return Ok(ControllerSpec::OpenLoop);
    };
    if let Ok(name) = object.extract::<String>() {
        if let Some(mut spec) = model_based_preset(&name, controller_models(actuators)) {
            if let ControllerSpec::Feedforward(ff) = &mut spec {
                ff.servo = actuators.servo;
            }
            return Ok(spec);
        }
        return controller_preset(&name).ok_or_else(|| {
            invalid(format!(
                "controller: unknown preset {name:?}; use one of {} or a dict with \"kind\"",
                preset_names().join(", ")
            ))
        });
    }
    let mut f = Fields::new(object, "controller", invalid)?;
    let kind = f.string("kind")?.ok_or_else(|| {
        invalid(
            "controller: a dict needs \"kind\": \"open-loop\", \"pid\", \"filtered-pi\" or \"feedforward\""
                .to_string(),
        )
    })?;
    let spec = match kind.as_str() {
        "open-loop" => ControllerSpec::OpenLoop,
        "pid" => {
            let gains = PidGains {
                kp: f.float_or("kp", 0.0)?,
                ki: f.float_or("ki", 0.0)?,
                kd: f.float_or("kd", 0.0)?,
            };
            let mut spec = PidSpec::new(gains);
            spec.derivative_filter_s = f.float_or("derivative_filter_s", spec.derivative_filter_s)?;
            spec.limits = output_limits(&mut f)?;
            spec.anti_windup = anti_windup(&mut f)?;
            spec.start = start_mode(&mut f)?;
            ControllerSpec::Pid(spec)
        }
        "filtered-pi" => {
            let (kp, ki) = (f.per_joint("kp", 0.0)?, f.per_joint("ki", 0.0)?);
            let mut spec = FilteredPiSpec::new(std::array::from_fn(|j| PiGains { kp: kp[j], ki: ki[j] }));
            spec.filter_time_constant_s =
                f.per_joint("filter_time_constant_s", spec.filter_time_constant_s[0])?;
            spec.filter_target = match f.string("filter_target")?.as_deref() {
                None | Some("measurement") => FilterTarget::Measurement,
                Some("error") => FilterTarget::Error,
                Some(other) => {
                    return Err(invalid(format!(
                        "controller.filter_target: {other:?}; use \"measurement\" or \"error\""
                    )))
                }
            };
            spec.limits = output_limits(&mut f)?;
            spec.anti_windup = anti_windup(&mut f)?;
            spec.start = start_mode(&mut f)?;
            ControllerSpec::FilteredPi(spec)
        }
        "feedforward" => {
            let ControllerSpec::Feedforward(mut spec) =
                model_based_preset("parapose-ff", controller_models(actuators)).expect("a built-in preset")
            else {
                unreachable!("parapose-ff is a feedforward controller")
            };
            spec.servo = actuators.servo;
            let d = spec.feedback[0];
            let (kp, ki) = (f.per_joint("kp", d.kp)?, f.per_joint("ki", d.ki)?);
            spec.feedback = std::array::from_fn(|j| PiGains { kp: kp[j], ki: ki[j] });
            spec.feedback_filter_s = f.float_or("feedback_filter_s", spec.feedback_filter_s)?;
            spec.sign_epsilon_rad_s = f.float_or("sign_epsilon", spec.sign_epsilon_rad_s)?;
            let a = &mut spec.adaptation;
            a.time_constant_s = f.float_or("adaptation_time_constant_s", a.time_constant_s)?;
            a.bound_fraction = f.float_or("adaptation_bound", a.bound_fraction)?;
            a.error_limit_v = f.float_or("adaptation_error_limit_v", a.error_limit_v)?;
            spec.limits = output_limits(&mut f)?;
            spec.anti_windup = anti_windup(&mut f)?;
            spec.start = start_mode(&mut f)?;
            ControllerSpec::Feedforward(spec)
        }
        other => {
            return Err(invalid(format!(
                "controller.kind: {other:?}; use \"open-loop\", \"pid\", \"filtered-pi\" or \"feedforward\""
            )))
        }
    };
    f.finish()?;
    // Values are validated by the core: the common controller when the simulation is built (an
    // error), a variant's when it runs (status `refused`, the other variants run).
    Ok(spec)
}

/// The motor of `(kind, params, sign_epsilon)`, shape-checked but not validated (the core
/// validates it when the actuators are built, so that a batch variant with invalid values is
/// refused on its own).
fn unchecked_motor(kind: &str, params: &[f64], sign_epsilon: f64) -> PyResult<MotorModel> {
    match kind {
        "linear" => {
            let values: [f64; 5] = params.try_into().map_err(|_| {
                invalid(format!(
                    "actuators.params: a linear motor has 5 parameters [K, J, b, L, R], got {}",
                    params.len()
                ))
            })?;
            Ok(MotorModel::Linear(LinearMotorParams::from_array(values)))
        }
        "nonlinear" => {
            let k: [f64; 8] = params.try_into().map_err(|_| {
                invalid(format!(
                    "actuators.params: a nonlinear motor has 8 parameters [K1, …, K8], got {}",
                    params.len()
                ))
            })?;
            Ok(MotorModel::Nonlinear(NonlinearMotorParams { k, sign_epsilon_rad_s: sign_epsilon }))
        }
        other => Err(invalid(format!("actuators.kind: {other:?}; use \"linear\" or \"nonlinear\""))),
    }
}

fn nominal_params(kind: &str) -> Vec<f64> {
    match kind {
        "nonlinear" => NonlinearMotorParams::NOMINAL.k.to_vec(),
        _ => LinearMotorParams::NOMINAL.to_array().to_vec(),
    }
}

/// `{"kind", "params", "sign_epsilon", "spread", "models", "seed", "servo", "sensor",
/// "zero_offset_bound", "lead_mm_per_rev" | "ratio"}`, all optional (default: six nominal linear
/// motors, nominal servo, ideal sensor without zero offsets, seed 0, a direct drive).
pub(crate) fn plant_actuators(object: Option<&Bound<'_, PyAny>>) -> PyResult<PlantActuators> {
    let empty = object.map(|o| o.py()).map(PyDict::new);
    let object = match (object.filter(|o| !o.is_none()), &empty) {
        (Some(o), _) => o.clone(),
        (None, Some(e)) => e.clone().into_any(),
        (None, None) => return Ok(PlantActuators::spread(MotorModel::nominal_linear(), 0.0, 0)),
    };
    let mut f = Fields::new(&object, "actuators", invalid)?;
    let kind = f.string("kind")?.unwrap_or_else(|| "linear".to_string());
    let sign_epsilon = f.float_or("sign_epsilon", DEFAULT_SIGN_EPSILON_RAD_S)?;
    let params = f.floats("params")?.unwrap_or_else(|| nominal_params(&kind));
    let spread = f.float_or("spread", 0.0)?;
    let models = match f.item("models")? {
        None => None,
        Some(v) => {
            let rows: Vec<Vec<f64>> = v.extract().map_err(|_| {
                invalid(
                    "actuators.models: expected 6 rows of motor parameters (one per actuator)".to_string(),
                )
            })?;
            if rows.len() != LEG_COUNT {
                return Err(invalid(format!("actuators.models: expected 6 rows, got {}", rows.len())));
            }
            let mut built = [MotorModel::nominal_linear(); LEG_COUNT];
            for (slot, row) in built.iter_mut().zip(&rows) {
                *slot = unchecked_motor(&kind, row, sign_epsilon)?;
            }
            Some(built)
        }
    };
    let seed = f.seed("seed")?.unwrap_or(0);
    let zero_offset_bound_rad = f.float_or("zero_offset_bound", 0.0)?;
    let servo = match f.item("servo")? {
        None => ServoParams::NOMINAL,
        Some(v) => {
            let (kp_v_per_rad, kd_v_s_per_rad, voltage_limit_v, derivative_filter_tau_s) =
                v.extract().map_err(|_| {
                    invalid(
                        "actuators.servo: expected (kp V/rad, kd V s/rad, voltage_limit V, tau s)"
                            .to_string(),
                    )
                })?;
            ServoParams { kp_v_per_rad, kd_v_s_per_rad, voltage_limit_v, derivative_filter_tau_s }
        }
    };
    let sensor = match f.item("sensor")? {
        None => SensorParams::IDEAL,
        Some(v) => {
            let (quantisation_step_rad, noise_sigma_rad): (f64, f64) = v.extract().map_err(|_| {
                invalid("actuators.sensor: expected (quantisation_step rad, noise_sigma rad)".to_string())
            })?;
            SensorParams { quantisation_step_rad, noise_sigma_rad }
                .validate()
                .map_err(|e| actuator_error(&e))?
        }
    };
    let transmission = transmission(&mut f)?;
    f.finish()?;
    let motors = match models {
        Some(models) => {
            if spread != 0.0 {
                return Err(invalid("actuators: give either \"models\" or \"spread\", not both".to_string()));
            }
            MotorSource::PerActuator(models)
        }
        None => {
            MotorSource::Spread { nominal: unchecked_motor(&kind, &params, sign_epsilon)?, fraction: spread }
        }
    };
    let actuators = PlantActuators { motors, servo, sensor, seed, zero_offset_bound_rad, transmission };
    actuators.zero_offsets_rad().map_err(|e| actuator_error(&e))?;
    Ok(actuators)
}

/// `"lead_mm_per_rev"` (a screw, mm of joint travel per motor turn) or `"ratio"` (a gearbox,
/// motor turns per joint turn), at most one; neither: a direct drive.
fn transmission(fields: &mut Fields<'_>) -> PyResult<Transmission> {
    let refused = |e: TransmissionError| {
        SimulationError::new_err((e.code(), None::<usize>, None::<usize>, format!("actuators.{e}")))
    };
    match (fields.float("lead_mm_per_rev")?, fields.float("ratio")?) {
        (Some(_), Some(_)) => Err(invalid(
            "actuators: give either \"lead_mm_per_rev\" (a screw) or \"ratio\" (a gearbox), not both"
                .to_string(),
        )),
        (Some(lead_mm), None) => Transmission::screw(lead_mm * 1e-3).map_err(refused),
        (None, Some(ratio)) => Transmission::gearbox(ratio).map_err(refused),
        (None, None) => Ok(Transmission::Direct),
    }
}

/// `None` / `"ideal"`, `"tracker"` (the thesis's tracker) or a dict of tracker parameters over the
/// thesis's.
pub(crate) fn feedback(object: Option<&Bound<'_, PyAny>>) -> PyResult<PoseFeedback> {
    let Some(object) = object.filter(|o| !o.is_none()) else {
        return Ok(PoseFeedback::Ideal);
    };
    if let Ok(name) = object.extract::<String>() {
        return match name.as_str() {
            "ideal" => Ok(PoseFeedback::Ideal),
            "tracker" => Ok(PoseFeedback::Tracker(TrackerParams::THESIS)),
            other => Err(invalid(format!("feedback: {other:?}; use \"ideal\", \"tracker\" or a dict"))),
        };
    }
    let mut f = Fields::new(object, "feedback", invalid)?;
    let t = TrackerParams::THESIS;
    let params = floats_over!(f, t, TrackerParams {
        rate_hz,
        latency_s,
        phase_s,
        position_sigma_m,
        angle_sigma_rad,
        dropout_probability = "dropout",
        position_step_m,
        angle_step_rad,
    });
    f.finish()?;
    Ok(PoseFeedback::Tracker(params))
}

/// `None`: the controller preset's estimator (`parapose-cascade` runs with one); `False`: none;
/// `True`: the default; a dict of [`EstimatorSpec`] fields over the default.
pub(crate) fn estimator_spec(
    object: Option<&Bound<'_, PyAny>>,
    controller: Option<&Bound<'_, PyAny>>,
) -> PyResult<Option<EstimatorSpec>> {
    let Some(object) = object.filter(|o| !o.is_none()) else {
        let name = controller.and_then(|c| c.extract::<String>().ok());
        return Ok(name.and_then(|name| preset_estimator(&name)));
    };
    if let Ok(flag) = object.extract::<bool>() {
        return Ok(flag.then(EstimatorSpec::default));
    }
    let mut f = Fields::new(object, "estimator", invalid)?;
    let d = EstimatorSpec::default();
    let spec = floats_over!(
        f,
        d,
        EstimatorSpec {
            window_s,
            slope_memory_s,
            drift_sigma,
            threshold_sigma,
            position_rate_m_s,
            angle_rate_rad_s,
            smoothing_s,
            position_sigma_floor_m,
            angle_sigma_floor_rad,
        }
    );
    f.finish()?;
    Ok(Some(spec))
}

/// `None`, `"thesis"`, or `{"position_sigma_m", "angle_sigma_rad"}` / `{"position_variance_m2",
/// "angle_variance_rad2"}`.
pub(crate) fn measurement_noise(object: Option<&Bound<'_, PyAny>>) -> PyResult<MeasurementNoise> {
    let Some(object) = object.filter(|o| !o.is_none()) else {
        return Ok(MeasurementNoise::NONE);
    };
    if let Ok(name) = object.extract::<String>() {
        return match name.as_str() {
            "thesis" => Ok(MeasurementNoise::thesis()),
            other => Err(invalid(format!("measurement_noise: {other:?}; use \"thesis\" or a dict"))),
        };
    }
    let mut f = Fields::new(object, "measurement_noise", invalid)?;
    let sigma = (f.float("position_sigma_m")?, f.float("angle_sigma_rad")?);
    let variance = (f.float("position_variance_m2")?, f.float("angle_variance_rad2")?);
    f.finish()?;
    let pick = |s: Option<f64>, v: Option<f64>, name: &str| match (s, v) {
        (Some(_), Some(_)) => {
            Err(invalid(format!("measurement_noise: give the {name} sigma or its variance, not both")))
        }
        (Some(s), None) => Ok(s),
        (None, Some(v)) if v >= 0.0 => Ok(v.sqrt()),
        (None, Some(v)) => Err(invalid(format!("measurement_noise: {name} variance {v} is negative"))),
        (None, None) => Ok(0.0),
    };
    Ok(MeasurementNoise {
        position_sigma_m: pick(sigma.0, variance.0, "position")?,
        angle_sigma_rad: pick(sigma.1, variance.1, "angle")?,
    })
}

/// `None`, `"thesis"`, or a sequence of `(time_s, offset (6,))`.
pub(crate) fn disturbances(object: Option<&Bound<'_, PyAny>>) -> PyResult<Vec<PoseStep>> {
    let Some(object) = object.filter(|o| !o.is_none()) else {
        return Ok(Vec::new());
    };
    if let Ok(name) = object.extract::<String>() {
        return match name.as_str() {
            "thesis" => Ok(thesis_disturbance()),
            other => {
                Err(invalid(format!("disturbances: {other:?}; use \"thesis\" or a list of (time_s, offset)")))
            }
        };
    }
    let steps: Vec<(f64, [f64; 6])> = object.extract().map_err(|_| {
        invalid(
            "disturbances: expected a list of (time_s, (dx, dy, dz m, dalpha, dbeta, dgamma rad))"
                .to_string(),
        )
    })?;
    Ok(steps.into_iter().map(|(time_s, offset)| PoseStep { time_s, offset }).collect())
}

pub(crate) fn stop_limits(object: Option<&Bound<'_, PyAny>>) -> PyResult<StopLimits> {
    read_over_default(object, "stop", invalid, StopLimits::default(), |f, d| {
        Ok(floats_over!(
            f,
            d,
            StopLimits {
                joint_limit_margin_rad,
                max_joint_setpoint_rad,
                joint_limit_margin_m,
                max_joint_setpoint_m,
                max_position_error_m,
                max_angle_error_rad,
            }
        ))
    })
}

pub(crate) fn metrics_options(object: Option<&Bound<'_, PyAny>>) -> PyResult<MetricsOptions> {
    read_over_default(object, "metrics", invalid, MetricsOptions::default(), |f, d| {
        Ok(floats_over!(f, d, MetricsOptions { steady_state_fraction, max_lag_s }))
    })
}
