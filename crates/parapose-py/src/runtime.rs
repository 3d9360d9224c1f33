//! `_core.start_run`: the real-time runtime (`parapose_rt::Runtime`) for Python. The experiment is
//! validated, the tracker driver and the actuator driver opened, and the robot's initial state
//! read before anything moves (a refusal raises `RunError`, args `(code, message)`); the loop then
//! runs on its own thread and `start_run` returns a [`PyRuntimeRun`] handle at once: `status()`
//! while it runs, `stop(code)` for a controlled stop (from any thread or a signal handler; the
//! code `stop_requested` or `termination_signal`, the first request wins), `wait(timeout_s)` for
//! the report. The GIL is never held by the loop, except inside a Python actuator driver's calls;
//! `wait` takes it every 5 ms to run Python's signal handlers (so a handler that stops the run acts
//! within milliseconds while the main thread waits).
//!
//! Drivers (plain dicts, every key checked):
//! - tracker: `None` (angle-only), `{"kind": "serial", "device", "baud" (115200), "angle_unit"
//!   ("rad" | "deg", the thesis's frame: "rad")}`, `{"kind": "udp", "bind" ("0.0.0.0:47100")}`;
//! - actuators: `{"kind": "udp", "robot" ("127.0.0.1:9100"), "bind" ("0.0.0.0:0")}` or any Python
//!   object with `read_state(timeout_s)` and `exchange(sequence, mode, values, timeout_s)`, each
//!   returning `(angles_rad, voltages_v or None, flags)` or `None` for no reply (a timeout); an
//!   exception is a device fault (the run stops with `actuator_fault`, the message is in the
//!   report). Such a driver runs in the loop thread under the GIL: it allocates and its time
//!   counts in every tick (see docs/actuator-driver.md).
//! - setpoint: `None` (the experiment's setpoints) or the setpoint stream's dict
//!   ([`setpoint_stream_config`]): the loop follows the poses streamed to `bind` (docs/cooperation.md)
//!   and the experiment's setpoints give the start pose and the run's length.

use std::net::SocketAddr;
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;

use numpy::PyReadonlyArray2;
use parapose_core::control::structure::ControlStructure;
use parapose_core::model::LEG_COUNT;
use parapose_rt::control_loop::setpoint_follow::StreamedSetpoints;
use parapose_rt::drivers::setpoint_stream::SetpointStreamStats;
use parapose_rt::drivers::{TrackerStats, ACTUATOR_DRIVER_KINDS, TRACKER_DRIVER_KINDS};
use parapose_rt::{
    ActuatorIo, CommandMode, EstimatorConfig, Experiment, Grant, LoggerOptions, MotionLimit, RealtimeRequest,
    RunOptions, RunReport, RunStatus, Runtime, RuntimeConfig, RuntimeError, SafetyLimits, StopCode,
    StopRequest,
};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use strum::VariantArray;

use crate::convert::rows;
use crate::drivers::{
    no_initial_state, open_tracker, relative_report_items, setpoint_report, setpoint_stream_config,
    tracker_report, Actuators,
};
use crate::fields::{floats_over, read_over_default, Fields};
use crate::robot::PyRobotModel;
use crate::run_error::{invalid, refused, runtime_error, RunError};
use crate::run_report::report_dict;
use crate::sim_config::{controller_spec, core_robot, estimator_spec, plant_actuators};

// ---------------------------------------------------------------------------------------------
// Settings

fn command_mode(name: &str) -> PyResult<CommandMode> {
    match name {
        "setpoint" => Ok(CommandMode::Setpoint),
        "voltage" => Ok(CommandMode::Voltage),
        other => Err(invalid(format!("mode: {other:?}; use \"setpoint\" or \"voltage\""))),
    }
}

/// A motion limit: absent or `None` → derived from the trajectory, `inf` → off, else the value
/// (checked by the runtime: finite and `> 0`).
fn motion_limit(f: &mut Fields<'_>, key: &'static str) -> PyResult<MotionLimit> {
    Ok(match f.float(key)? {
        None => MotionLimit::Derived,
        Some(value) if value == f64::INFINITY => MotionLimit::Off,
        Some(value) => MotionLimit::Limit(value),
    })
}

/// `None` or a dict of [`SafetyLimits`] fields over the defaults (the motion limits: see
/// [`motion_limit`]).
fn safety_limits(object: Option<&Bound<'_, PyAny>>) -> PyResult<SafetyLimits> {
    read_over_default(object, "limits", invalid, SafetyLimits::default(), |f, d| {
        let missed = f.seed("max_missed_replies")?.unwrap_or(u64::from(d.max_missed_replies));
        Ok(floats_over!(
            f,
            d,
            SafetyLimits {
                joint_limit_margin_rad,
                max_position_error_m,
                max_angle_error_rad,
                tracker_degrade_after_s,
                tracker_stop_after_s,
                max_missed_replies: u32::try_from(missed)
                    .map_err(|_| invalid(format!("limits.max_missed_replies: {missed} is too large")))?,
                voltage_limit_v,
                hold_s,
                ramp_s,
                max_setpoint_rate_rad_s: motion_limit(f, "max_setpoint_rate_rad_s")?,
                max_oscillation_rad: motion_limit(f, "max_oscillation_rad")?,
                oscillation_cutoff_hz,
                oscillation_window_s,
            }
        ))
    })
}

fn metadata_map(object: Option<&Bound<'_, PyDict>>) -> PyResult<std::collections::BTreeMap<String, String>> {
    let mut out = std::collections::BTreeMap::new();
    if let Some(dict) = object {
        for (key, value) in dict.iter() {
            out.insert(key.str()?.to_string(), value.str()?.to_string());
        }
    }
    Ok(out)
}

// ---------------------------------------------------------------------------------------------
// The run

/// What the loop thread hands back.
struct Finished {
    outcome: Result<RunReport, RuntimeError>,
    tracker: TrackerStats,
    /// What SCHED_FIFO request the tracker's reader thread got.
    tracker_reader_fifo: Grant,
    actuators: Actuators,
    /// The setpoint stream receiver's final counts, in a streamed run.
    setpoint: Option<SetpointStreamStats>,
}

/// A run in progress: its loop thread, the stop flag, and the report once it has ended.
#[pyclass(module = "parapose._core", name = "RuntimeRun", frozen)]
pub struct PyRuntimeRun {
    stop: Arc<StopRequest>,
    status: Arc<RunStatus>,
    thread: Mutex<Option<JoinHandle<Finished>>>,
    finished: Mutex<Option<Finished>>,
    tracker_address: Option<SocketAddr>,
    setpoint_address: Option<SocketAddr>,
}

impl PyRuntimeRun {
    /// Join the thread if it has ended (or wait for it when `block`).
    fn collect(&self, block: bool) -> PyResult<bool> {
        let mut thread = self.thread.lock().map_err(|_| refused("poisoned", "the run's lock".into()))?;
        let ended = thread.as_ref().is_none_or(|t| t.is_finished());
        if !(ended || block) {
            return Ok(false);
        }
        if let Some(handle) = thread.take() {
            let finished = handle
                .join()
                .map_err(|_| refused("loop_thread_failed", "the run's thread panicked".into()))?;
            *self.finished.lock().map_err(|_| refused("poisoned", "the run's lock".into()))? = Some(finished);
        }
        Ok(true)
    }
}

#[pymethods]
impl PyRuntimeRun {
    /// Ask for a controlled stop with `code`: `"stop_requested"` (a user's stop, Ctrl-C) or
    /// `"termination_signal"` (SIGTERM, SIGHUP); safe from any thread and from a signal handler. The
    /// first request wins: a later one (a second signal) changes nothing. Returns whether this was
    /// the first.
    #[pyo3(signature = (code = "stop_requested"))]
    fn stop(&self, code: &str) -> PyResult<bool> {
        let code = match code {
            "stop_requested" => StopCode::StopRequested,
            "termination_signal" => StopCode::TerminationSignal,
            other => {
                return Err(invalid(format!(
                    "stop: code {other:?}; use \"stop_requested\" or \"termination_signal\""
                )))
            }
        };
        Ok(self.stop.request(code))
    }

    /// The live status: `{"tick", "time_s", "position_error_m", "angle_error_rad" (of the
    /// estimate), "tracker_age_s", "tracker_samples", "angle_only", "period_error_p99_s",
    /// "period_error_max_s", "overruns"}` (NaN before the first tick; the timing refreshed every
    /// 256 ticks).
    fn status<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let s = self.status.snapshot();
        let out = PyDict::new(py);
        out.set_item("tick", s.tick)?;
        out.set_item("time_s", s.time_s)?;
        out.set_item("position_error_m", s.position_error_m)?;
        out.set_item("angle_error_rad", s.angle_error_rad)?;
        out.set_item("tracker_age_s", s.tracker_age_s)?;
        out.set_item("tracker_samples", s.tracker_samples)?;
        out.set_item("angle_only", s.angle_only)?;
        out.set_item("period_error_p99_s", s.period_error_p99_s)?;
        out.set_item("period_error_max_s", s.period_error_max_s)?;
        out.set_item("overruns", s.overruns)?;
        Ok(out)
    }

    /// `True` while the loop (or its controlled stop, or the log's finalisation) runs.
    #[getter]
    fn running(&self) -> bool {
        self.thread.lock().map(|t| t.as_ref().is_some_and(|t| !t.is_finished())).unwrap_or(false)
    }

    /// Where the UDP tracker driver listens, `"HOST:PORT"` (None for the others).
    #[getter]
    fn tracker_address(&self) -> Option<String> {
        self.tracker_address.map(|a| a.to_string())
    }

    /// Where the setpoint stream listens, `"HOST:PORT"` (None without a stream).
    #[getter]
    fn setpoint_address(&self) -> Option<String> {
        self.setpoint_address.map(|a| a.to_string())
    }

    /// Wait (GIL released) up to `timeout_s` (None: until the end) for the run to end; the
    /// report dict, or None when it is still running. Raises `RunError` when the run failed
    /// (its log could not be written, or its thread died).
    #[pyo3(signature = (timeout_s = None))]
    fn wait<'py>(&self, py: Python<'py>, timeout_s: Option<f64>) -> PyResult<Option<Bound<'py, PyDict>>> {
        let deadline = match timeout_s {
            Some(t) if !(t.is_finite() && t >= 0.0) => {
                return Err(invalid(format!("timeout_s must be finite and >= 0, got {t}")))
            }
            Some(t) => Some(std::time::Instant::now() + std::time::Duration::from_secs_f64(t)),
            None => None,
        };
        let ended = py.detach(|| loop {
            match self.collect(false) {
                Ok(true) => return Ok(true),
                Ok(false) => {}
                Err(e) => return Err(e),
            }
            if deadline.is_some_and(|d| std::time::Instant::now() >= d) {
                return Ok(false);
            }
            std::thread::sleep(std::time::Duration::from_millis(5));
            // Python runs its signal handlers only when the main thread runs Python: here, so that a
            // SIGTERM handler's stop() reaches the loop within milliseconds, not at the next return.
            Python::attach(|py| py.check_signals())?;
        })?;
        if !ended {
            return Ok(None);
        }
        let finished = self.finished.lock().map_err(|_| refused("poisoned", "the run's lock".into()))?;
        let Some(finished) = finished.as_ref() else {
            return Err(refused("loop_thread_failed", "the run ended without a report".into()));
        };
        let report = finished.outcome.as_ref().map_err(runtime_error)?;
        let out = report_dict(py, report)?;
        let tracker = tracker_report(py, &finished.tracker)?;
        tracker.set_item("reader_sched_fifo", finished.tracker_reader_fifo.to_string())?;
        out.set_item("tracker", tracker)?;
        out.set_item("actuators", finished.actuators.report(py)?)?;
        if let Some(receiver) = &finished.setpoint {
            let setpoint = setpoint_report(py, receiver, report.stream.as_ref())?;
            report
                .relative
                .as_ref()
                .map(|relative| relative_report_items(&setpoint, relative))
                .transpose()?;
            out.set_item("setpoint", setpoint)?;
        }
        Ok(Some(out))
    }

    fn __repr__(&self) -> String {
        format!("RuntimeRun(running={})", self.running())
    }
}

/// The actuators' state now, without commanding anything: `(angles_rad, voltages_v or None,
/// flags)`; `actuators` as for [`start_run`]. Raises `RunError` `no_initial_state` when no state
/// comes within `timeout_s`.
#[pyfunction]
#[pyo3(signature = (actuators, timeout_s = 0.2))]
pub fn read_actuator_state(
    py: Python<'_>,
    actuators: &Bound<'_, PyAny>,
    timeout_s: f64,
) -> PyResult<([f64; LEG_COUNT], Option<[f64; LEG_COUNT]>, u16)> {
    if !(timeout_s.is_finite() && timeout_s > 0.0) {
        return Err(invalid(format!("timeout_s must be finite and > 0, got {timeout_s}")));
    }
    let mut io = Actuators::open(actuators)?;
    let timeout_ns = parapose_rt::time::clock::seconds_to_ns(timeout_s);
    let state = py.detach(|| io.read_state(timeout_ns)).map_err(|e| no_initial_state(e, &io))?;
    let voltages = state.voltages_v.iter().all(|v| v.is_finite()).then_some(state.voltages_v);
    Ok((state.angles_rad, voltages, state.flags))
}

/// Validate the experiment, open the drivers, read the robot's state and start the loop.
/// `program="poses"`: `setpoints` are platform poses (N, 6), m and rad, through the control step;
/// `"joints"`: joint setpoints (N, 6), rad, played open loop (no controller, no tracker needed;
/// `Runtime::joints`). `setpoint`: a stream to follow instead (see the module doc).
#[pyfunction]
#[pyo3(signature = (model, setpoints, dt = 1e-3, *, actuators, tracker = None, controller = None,
    actuators_model = None, estimator = None, mode = "setpoint", limits = None, tracker_latency_s = 0.035,
    tracker_interval_s = 1.0 / 29.0, exchange_timeout_s = 5e-4, realtime = true, wake_spin_s = 0.0, log_path = None,
    log_decimation = 1, metadata = None, program = "poses", view = None, setpoint = None))]
#[allow(clippy::too_many_arguments)] // the Python signature's keyword arguments
pub fn start_run(
    py: Python<'_>,
    model: &Bound<'_, PyRobotModel>,
    setpoints: PyReadonlyArray2<'_, f64>,
    dt: f64,
    actuators: &Bound<'_, PyAny>,
    tracker: Option<&Bound<'_, PyAny>>,
    controller: Option<&Bound<'_, PyAny>>,
    actuators_model: Option<&Bound<'_, PyAny>>,
    estimator: Option<&Bound<'_, PyAny>>,
    mode: &str,
    limits: Option<&Bound<'_, PyAny>>,
    tracker_latency_s: f64,
    tracker_interval_s: f64,
    exchange_timeout_s: f64,
    realtime: bool,
    wake_spin_s: f64,
    log_path: Option<std::path::PathBuf>,
    log_decimation: u32,
    metadata: Option<&Bound<'_, PyDict>>,
    program: &str,
    view: Option<&Bound<'_, crate::view::PyViewServer>>,
    setpoint: Option<&Bound<'_, PyAny>>,
) -> PyResult<PyRuntimeRun> {
    let setpoint = setpoint_stream_config(setpoint)?;
    if setpoint.is_some() && program != "poses" {
        return Err(invalid("setpoint: a stream is followed by a pose program only".into()));
    }
    let model = core_robot(model)?;
    let setpoints = rows::<6>(&setpoints, "setpoints")?;
    let nominal = plant_actuators(actuators_model)?;
    let controller_config = controller;
    let controller = controller_spec(controller_config, &nominal)?;
    let mut estimator_config =
        EstimatorConfig { tracker_latency_s, tracker_interval_s, ..Default::default() };
    // As in the simulator: a controller with an estimator (its preset's, or given) closes on the
    // actuator angles (the cascade), one without on the tracker's pose (the thesis).
    let structure = match estimator_spec(estimator, controller_config)? {
        Some(spec) => {
            estimator_config.spec = spec;
            ControlStructure::Cascade
        }
        None => ControlStructure::TrackerPose,
    };
    if log_decimation == 0 {
        return Err(invalid("log_decimation must be >= 1 (1: every tick)".into()));
    }
    let realtime_request = if realtime { RealtimeRequest::default() } else { RealtimeRequest::NONE };
    let config = RuntimeConfig {
        period_s: dt,
        mode: command_mode(mode)?,
        servo: nominal.servo,
        exchange_timeout_s,
        limits: safety_limits(limits)?,
        estimator: estimator_config,
        structure,
        realtime: realtime_request,
        wake_spin_s,
        ..RuntimeConfig::default()
    };
    let runtime = match program {
        "poses" => Runtime::new(Experiment { model, setpoints: setpoints.to_vec(), controller }, config),
        "joints" => Runtime::joints(model, setpoints.to_vec(), config),
        other => return Err(invalid(format!("program: {other:?}; use \"poses\" or \"joints\""))),
    }
    .map_err(|e| runtime_error(&e))?;
    let tracker_driver = open_tracker(tracker)?;
    let mut source = tracker_driver.source();
    let tracker_address = tracker_driver.address();
    // The reader outranks the loop: a sample read while the loop spins or computes on its CPU
    // would otherwise wait for the loop to sleep, i.e. miss the tick that should use it.
    let tracker_reader_fifo = match realtime_request.fifo_priority {
        Some(priority) => tracker_driver.set_reader_fifo_priority((priority + 1).min(99)),
        None => Grant::NotRequested,
    };
    let stream = match &setpoint {
        Some((config, limits)) => {
            let stream = config.open().map_err(|e| refused("setpoint_unavailable", e.to_string()))?;
            if let Some(priority) = realtime_request.fifo_priority {
                stream.set_reader_fifo_priority((priority + 1).min(99));
            }
            Some((stream, *limits))
        }
        None => None,
    };
    let setpoint_address = stream.as_ref().map(|(s, _)| s.local_addr());
    let mut io = Actuators::open(actuators)?;
    let metadata = metadata_map(metadata)?;
    let stop = Arc::new(StopRequest::new());
    let status = Arc::new(RunStatus::default());
    // The initial state is read here (GIL released: a Python driver takes it back), so that a
    // robot that does not answer is refused before the handle exists.
    let timeout_ns = parapose_rt::time::clock::seconds_to_ns(exchange_timeout_s.max(0.0)).max(1);
    py.detach(|| io.read_state(timeout_ns.max(200_000_000))).map_err(|e| no_initial_state(e, &io))?;
    // The live view's tap (its ring allocated here, before motion); only with a log.
    let view = view.and_then(|server| server.get().live_tap());
    let thread = {
        let (stop, status) = (stop.clone(), status.clone());
        std::thread::Builder::new()
            .name("parapose-run".into())
            .spawn(move || {
                let options = RunOptions {
                    log_path: log_path.as_deref(),
                    logger: LoggerOptions { tick_decimation: log_decimation, ..LoggerOptions::default() },
                    stop_request: Some(&stop),
                    metadata,
                    status: Some(&status),
                    view,
                    stream: stream.as_ref().map(|(receiver, limits)| StreamedSetpoints {
                        source: receiver.source(),
                        limits: *limits,
                    }),
                    ..RunOptions::default()
                };
                let outcome = runtime.run(&mut source, &mut io, options);
                let setpoint = stream.map(|(receiver, _)| receiver.stop());
                Finished {
                    outcome,
                    tracker: tracker_driver.finish(),
                    tracker_reader_fifo,
                    actuators: io,
                    setpoint,
                }
            })
            .map_err(|e| refused("loop_thread_failed", e.to_string()))?
    };
    Ok(PyRuntimeRun {
        stop,
        status,
        thread: Mutex::new(Some(thread)),
        finished: Mutex::new(None),
        tracker_address,
        setpoint_address,
    })
}

/// Register the function, its handle class and its exception on the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("RunError", py.get_type::<RunError>())?;
    m.add_class::<PyRuntimeRun>()?;
    m.add_function(wrap_pyfunction!(start_run, m)?)?;
    m.add_function(wrap_pyfunction!(read_actuator_state, m)?)?;
    m.add(
        "STOP_CODES",
        StopCode::VARIANTS.iter().map(|c| (c.number(), c.name(), c.message())).collect::<Vec<_>>(),
    )?;
    m.add("TRACKER_DRIVER_KINDS", TRACKER_DRIVER_KINDS.to_vec())?;
    m.add("ACTUATOR_DRIVER_KINDS", ACTUATOR_DRIVER_KINDS.to_vec())?;
    Ok(())
}
