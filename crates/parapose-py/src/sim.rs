//! The closed-loop simulator and the metrics of `parapose-core` for Python: `simulate` (one run,
//! signals and metrics), `simulate_batch` (K variants on all cores, metrics only) and
//! `pose_metrics` (the metrics of recorded signals).
//!
//! Inputs are plain data: robots as `_core.RobotModel`, the trajectory as a `(N + 1, 6)` float64
//! array of setpoint poses (m, rad) one per step, and small dicts (or preset names) for the
//! controller, actuators, tracker, noise, disturbances, stop limits and metrics; every key is
//! checked and an unknown one is refused, naming it. SI units throughout. Refusals raise
//! `SimulationError` (args `(code, sample or None, leg or None, message)`) or, for actuator
//! parameters, `ActuatorError` (see `actuator.rs`). Both functions release the GIL while they run.

use numpy::{IntoPyArray, PyArray2, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2};
use parapose_core::metrics::{self, MetricsOptions, PoseMetrics, AXIS_NAMES, METRIC_NAMES};
use parapose_core::model::LEG_COUNT;
use parapose_core::ranges::MAX_BATCH_VARIANTS;
use parapose_core::sim::{self, RunSummary, SimConfig, SimError, SimSetup, Simulation, StatusCode, Variant};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyString};
use strum::VariantArray;

use crate::convert::{rows, rows_to_array, vector};
use crate::fields::Fields;
use crate::sim_config::{
    controller_spec, core_robot, disturbances, estimator_spec, feedback, invalid, measurement_noise,
    metrics_options, plant_actuators, preset_names, sim_error, stop_limits, SimulationError,
};

/// Register the simulator's functions, exception and constants on the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("SimulationError", py.get_type::<SimulationError>())?;
    m.add("AXIS_NAMES", AXIS_NAMES.to_vec())?;
    m.add("METRIC_NAMES", METRIC_NAMES.to_vec())?;
    m.add("STATUS_NAMES", StatusCode::VARIANTS.iter().map(|c| c.name()).collect::<Vec<_>>())?;
    m.add("CONTROLLER_PRESET_NAMES", preset_names())?;
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    m.add_function(wrap_pyfunction!(simulate_batch, m)?)?;
    m.add_function(wrap_pyfunction!(pose_metrics, m)?)?;
    Ok(())
}

/// The arguments shared by `simulate` and `simulate_batch`.
struct Common<'a, 'py> {
    plant: &'a Bound<'py, PyAny>,
    setpoints: PyReadonlyArray2<'py, f64>,
    dt: f64,
    model: Option<&'a Bound<'py, PyAny>>,
    controller: Option<&'a Bound<'py, PyAny>>,
    actuators: Option<&'a Bound<'py, PyAny>>,
    feedback: Option<&'a Bound<'py, PyAny>>,
    measurement_noise: Option<&'a Bound<'py, PyAny>>,
    disturbances: Option<&'a Bound<'py, PyAny>>,
    seed: u64,
    stop: Option<&'a Bound<'py, PyAny>>,
    metrics: Option<&'a Bound<'py, PyAny>>,
    initial_joint_angles: Option<PyReadonlyArray1<'py, f64>>,
    estimator: Option<&'a Bound<'py, PyAny>>,
}

impl Common<'_, '_> {
    fn setup(&self) -> PyResult<SimSetup> {
        let plant = core_robot(self.plant)?;
        let model = match self.model {
            Some(m) => core_robot(m)?,
            None => plant.clone(),
        };
        let setpoints = rows::<6>(&self.setpoints, "setpoints")?.to_vec();
        let config = SimConfig {
            dt_s: self.dt,
            feedback: feedback(self.feedback)?,
            measurement_noise: measurement_noise(self.measurement_noise)?,
            disturbances: disturbances(self.disturbances)?,
            seed: self.seed,
            stop: stop_limits(self.stop)?,
            metrics: metrics_options(self.metrics)?,
            initial_joint_angles_rad: self
                .initial_joint_angles
                .as_ref()
                .map(|a| vector::<LEG_COUNT>(a, "initial_joint_angles"))
                .transpose()?,
            estimator: estimator_spec(self.estimator, self.controller)?,
            ..SimConfig::default()
        };
        let actuators = plant_actuators(self.actuators)?;
        Ok(SimSetup {
            plant,
            model,
            setpoints,
            controller: controller_spec(self.controller, &actuators)?,
            actuators,
            config,
        })
    }
}

// ---------------------------------------------------------------------------------------------
// Outputs

fn metrics_array<'py>(py: Python<'py>, metrics: &PoseMetrics) -> PyResult<Bound<'py, PyArray2<f64>>> {
    rows_to_array(py, metrics.to_rows().to_vec())
}

fn summary_dict<'py>(py: Python<'py>, summary: &RunSummary) -> PyResult<Bound<'py, PyDict>> {
    let out = PyDict::new(py);
    out.set_item("status", summary.status.name())?;
    out.set_item("status_code", summary.status.code() as u8)?;
    out.set_item("detail", summary.status.detail())?;
    out.set_item("stop_sample", summary.status.sample())?;
    out.set_item("message", summary.status.to_string())?;
    out.set_item("samples_run", summary.samples_run)?;
    out.set_item("duration", summary.duration_s)?;
    out.set_item("metrics", metrics_array(py, &summary.metrics)?)?;
    out.set_item("metrics_measured", metrics_array(py, &summary.metrics_measured)?)?;
    let tracker = match summary.tracker {
        Some(stats) => {
            let d = PyDict::new(py);
            d.set_item("captured", stats.captured)?;
            d.set_item("dropped", stats.dropped)?;
            d.set_item("delivered", stats.delivered)?;
            Some(d)
        }
        None => None,
    };
    out.set_item("tracker", tracker)?;
    out.set_item("max_fk_iterations", summary.max_fk_iterations)?;
    Ok(out)
}

// ---------------------------------------------------------------------------------------------
// Functions

/// One closed-loop run; returns a dict with the status, metrics and (when `record`) the signals.
#[pyfunction]
#[pyo3(signature = (plant, setpoints, dt=1e-3, *, model=None, controller=None, actuators=None, feedback=None,
    measurement_noise=None, disturbances=None, seed=0, stop=None, metrics=None, initial_joint_angles=None,
    estimator=None, record=true))]
#[allow(clippy::too_many_arguments)]
pub fn simulate<'py>(
    py: Python<'py>,
    plant: &Bound<'py, PyAny>,
    setpoints: PyReadonlyArray2<'py, f64>,
    dt: f64,
    model: Option<&Bound<'py, PyAny>>,
    controller: Option<&Bound<'py, PyAny>>,
    actuators: Option<&Bound<'py, PyAny>>,
    feedback: Option<&Bound<'py, PyAny>>,
    measurement_noise: Option<&Bound<'py, PyAny>>,
    disturbances: Option<&Bound<'py, PyAny>>,
    seed: u64,
    stop: Option<&Bound<'py, PyAny>>,
    metrics: Option<&Bound<'py, PyAny>>,
    initial_joint_angles: Option<PyReadonlyArray1<'py, f64>>,
    estimator: Option<&Bound<'py, PyAny>>,
    record: bool,
) -> PyResult<Bound<'py, PyDict>> {
    let common = Common {
        plant,
        setpoints,
        dt,
        model,
        controller,
        actuators,
        feedback,
        measurement_noise,
        disturbances,
        seed,
        stop,
        metrics,
        initial_joint_angles,
        estimator,
    };
    let setup = common.setup()?;
    let outcome = py.detach(move || -> Result<_, SimError> {
        let simulation = Simulation::new(setup)?;
        if record {
            let mut signals = sim::Signals::zeros(simulation.samples());
            let summary = simulation.run(Some(&mut signals.view_mut()))?;
            signals.truncate(summary.samples_run);
            Ok((summary, Some(signals)))
        } else {
            Ok((simulation.run(None)?, None))
        }
    });
    let (summary, signals) = outcome.map_err(|e| sim_error(&e))?;
    let out = summary_dict(py, &summary)?;
    let signals = match signals {
        None => None,
        Some(s) => {
            let d = PyDict::new(py);
            d.set_item("time", s.time_s.into_pyarray(py))?;
            d.set_item("pose_setpoint", rows_to_array(py, s.pose_setpoint)?)?;
            d.set_item("pose_true", rows_to_array(py, s.pose_true)?)?;
            d.set_item("pose_estimate", rows_to_array(py, s.pose_estimate)?)?;
            d.set_item("joint_setpoints", rows_to_array(py, s.joint_setpoints_rad)?)?;
            d.set_item("joint_angles", rows_to_array(py, s.joint_angles_rad)?)?;
            d.set_item("joint_measured", rows_to_array(py, s.joint_measured_rad)?)?;
            d.set_item("voltages", rows_to_array(py, s.voltages_v)?)?;
            Some(d)
        }
    };
    out.set_item("signals", signals)?;
    Ok(out)
}

/// One variant dict: `{"controller", "actuators" (merged over the common actuators), "seed"}`.
fn variant(
    object: &Bound<'_, PyAny>,
    common_actuators: Option<&Bound<'_, PyAny>>,
    index: usize,
) -> PyResult<Variant> {
    let context_error = |e: PyErr| {
        let py = object.py();
        if !e.is_instance_of::<SimulationError>(py) {
            return e;
        }
        let message = e
            .value(py)
            .getattr("args")
            .and_then(|args| args.get_item(3))
            .and_then(|m| m.extract::<String>())
            .unwrap_or_else(|_| e.value(py).to_string());
        invalid(format!("variants[{index}]: {message}"))
    };
    let mut f = Fields::new(object, "variant", invalid).map_err(context_error)?;
    let controller_item = f.item("controller")?;
    let actuators = match f.item("actuators")? {
        None => None,
        Some(overrides) => {
            let merged = PyDict::new(object.py());
            if let Some(base) = common_actuators.filter(|b| !b.is_none()) {
                merged.update(
                    base.cast::<PyDict>()
                        .map_err(|_| invalid("actuators: expected a dict".to_string()))?
                        .as_mapping(),
                )?;
            }
            let overrides = overrides
                .cast::<PyDict>()
                .map_err(|_| invalid(format!("variants[{index}].actuators: expected a dict")))?;
            merged.update(overrides.as_mapping())?;
            Some(plant_actuators(Some(merged.as_any())).map_err(context_error)?)
        }
    };
    let controller = match controller_item {
        None => None,
        Some(c) => {
            let base = match &actuators {
                Some(own) => *own,
                None => plant_actuators(common_actuators).map_err(context_error)?,
            };
            Some(controller_spec(Some(&c), &base).map_err(context_error)?)
        }
    };
    let seed = f.seed("seed")?;
    f.finish().map_err(context_error)?;
    Ok(Variant { controller, actuators, seed })
}

/// K runs of one simulation with per-variant overrides, on all cores; metrics only.
#[pyfunction]
#[pyo3(signature = (plant, setpoints, variants, dt=1e-3, *, model=None, controller=None, actuators=None,
    feedback=None, measurement_noise=None, disturbances=None, seed=0, stop=None, metrics=None,
    initial_joint_angles=None, estimator=None))]
#[allow(clippy::too_many_arguments)]
pub fn simulate_batch<'py>(
    py: Python<'py>,
    plant: &Bound<'py, PyAny>,
    setpoints: PyReadonlyArray2<'py, f64>,
    variants: &Bound<'py, PyAny>,
    dt: f64,
    model: Option<&Bound<'py, PyAny>>,
    controller: Option<&Bound<'py, PyAny>>,
    actuators: Option<&Bound<'py, PyAny>>,
    feedback: Option<&Bound<'py, PyAny>>,
    measurement_noise: Option<&Bound<'py, PyAny>>,
    disturbances: Option<&Bound<'py, PyAny>>,
    seed: u64,
    stop: Option<&Bound<'py, PyAny>>,
    metrics: Option<&Bound<'py, PyAny>>,
    initial_joint_angles: Option<PyReadonlyArray1<'py, f64>>,
    estimator: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    if variants.is_instance_of::<PyString>() || variants.is_instance_of::<PyDict>() {
        return Err(invalid("variants: expected a list of dicts".to_string()));
    }
    // At most one past the bound is read, so a huge (or endless) iterable allocates nothing.
    let list: Vec<Bound<'py, PyAny>> = variants
        .try_iter()?
        .take(MAX_BATCH_VARIANTS + 1)
        .collect::<PyResult<_>>()
        .map_err(|_| invalid("variants: expected a list of dicts".to_string()))?;
    if list.len() > MAX_BATCH_VARIANTS {
        return Err(SimulationError::new_err((
            "out_of_range",
            None::<usize>,
            None::<usize>,
            format!("variants: more than {MAX_BATCH_VARIANTS} variants; run them in batches of at most that"),
        )));
    }
    let parsed: Vec<Variant> =
        list.iter().enumerate().map(|(i, v)| variant(v, actuators, i)).collect::<PyResult<_>>()?;
    let common = Common {
        plant,
        setpoints,
        dt,
        model,
        controller,
        actuators,
        feedback,
        measurement_noise,
        disturbances,
        seed,
        stop,
        metrics,
        initial_joint_angles,
        estimator,
    };
    let setup = common.setup()?;
    let results = py
        .detach(move || -> Result<_, SimError> {
            let simulation = Simulation::new(setup)?;
            Ok(sim::simulate_batch(&simulation, &parsed))
        })
        .map_err(|e| sim_error(&e))?;
    let k = results.len();
    let mut metrics_flat: Vec<f64> = Vec::with_capacity(k * 36);
    let mut measured_flat: Vec<f64> = Vec::with_capacity(k * 36);
    let mut codes = Vec::with_capacity(k);
    let mut stop_samples = Vec::with_capacity(k);
    let mut samples_run = Vec::with_capacity(k);
    let mut messages = Vec::with_capacity(k);
    let mut details = Vec::with_capacity(k);
    for result in &results {
        let (metrics, measured) = match result {
            Ok(summary) => {
                codes.push(summary.status.code() as u8);
                stop_samples.push(summary.status.sample().map_or(-1, |s| s as i64));
                samples_run.push(summary.samples_run as i64);
                messages.push(summary.status.to_string());
                details.push(summary.status.detail().to_string());
                (summary.metrics, summary.metrics_measured)
            }
            Err(error) => {
                codes.push(StatusCode::Refused as u8);
                stop_samples.push(-1);
                samples_run.push(0);
                messages.push(error.to_string());
                details.push(error.code().to_string());
                (PoseMetrics::UNDEFINED, PoseMetrics::UNDEFINED)
            }
        };
        metrics_flat.extend(metrics.to_rows().iter().flatten());
        measured_flat.extend(measured.to_rows().iter().flatten());
    }
    let out = PyDict::new(py);
    out.set_item("metrics", metrics_flat.into_pyarray(py).reshape([k, 6, 6])?)?;
    out.set_item("metrics_measured", measured_flat.into_pyarray(py).reshape([k, 6, 6])?)?;
    out.set_item("status_code", codes.into_pyarray(py))?;
    out.set_item("stop_sample", stop_samples.into_pyarray(py))?;
    out.set_item("samples_run", samples_run.into_pyarray(py))?;
    out.set_item("messages", PyList::new(py, messages)?)?;
    out.set_item("details", PyList::new(py, details)?)?;
    Ok(out)
}

/// The metrics `(6 axes, 6 metrics)` of `response` `(N, 6)` against `reference` `(N, 6)` at
/// `times` `(N,)` s (see `parapose_core::metrics::pose_metrics`).
#[pyfunction]
#[pyo3(signature = (times, reference, response, steady_state_fraction=0.25, max_lag_s=1.5))]
pub fn pose_metrics<'py>(
    py: Python<'py>,
    times: PyReadonlyArray1<'py, f64>,
    reference: PyReadonlyArray2<'py, f64>,
    response: PyReadonlyArray2<'py, f64>,
    steady_state_fraction: f64,
    max_lag_s: f64,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let times = times.as_slice().map_err(|_| invalid("times: array must be C-contiguous".to_string()))?;
    let reference = rows::<6>(&reference, "reference")?;
    let response = rows::<6>(&response, "response")?;
    let options = MetricsOptions { steady_state_fraction, max_lag_s };
    let computed = py
        .detach(|| metrics::pose_metrics(times, reference, response, &options))
        .map_err(|e| SimulationError::new_err((e.code(), None::<usize>, None::<usize>, e.to_string())))?;
    metrics_array(py, &computed)
}
