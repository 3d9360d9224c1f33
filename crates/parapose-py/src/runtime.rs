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

use std::net::SocketAddr;
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;

use numpy::PyReadonlyArray2;
use parapose_core::model::LEG_COUNT;
use parapose_core::protocol::{AngleUnit, CtrackFormat, CtrackStats, PoseBounds};
use parapose_core::control::structure::ControlStructure;
use parapose_rt::io::SlotTracker;
use parapose_rt::overruns::OVERRUN_HISTOGRAM_EDGES_NS;
use parapose_rt::serial_tracker::{SerialTracker, SerialTrackerStats};
use parapose_rt::timing::{DurationSummary, TimingSummary};
use parapose_rt::udp_actuators::{UdpActuatorStats, UdpActuators};
use parapose_rt::udp_tracker::{UdpTracker, UdpTrackerStats};
use parapose_rt::{
    ActuatorCommand, ActuatorIo, ActuatorState, CommandMode, EstimatorConfig, Experiment,
    Grant, IoFault, LatestSample, LoggerOptions, MotionLimit, OverrunCause, OverrunSummary, RealtimeRequest,
    RunOptions, RunReport, RunStatus, Runtime, RuntimeConfig, RuntimeError, SafetyLimits, StopCode,
    StopRequest,
};
use pyo3::create_exception;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use crate::convert::rows;
use crate::fields::{type_name, Fields};
use crate::robot::PyRobotModel;
use crate::sim::{controller_spec, core_model, estimator_spec, plant_actuators};

create_exception!(
    _core,
    RunError,
    PyValueError,
    "A run was refused before any motion. args: (code, message)."
);

fn refused(code: &str, message: String) -> PyErr {
    RunError::new_err((code.to_string(), message))
}

fn invalid(message: String) -> PyErr {
    refused("invalid_argument", message)
}

fn runtime_error(error: &RuntimeError) -> PyErr {
    let code = match error {
        RuntimeError::InvalidSetting { .. } => "invalid_setting",
        RuntimeError::Limits(_) => "invalid_limits",
        RuntimeError::TrajectoryTooShort { .. } => "trajectory_too_short",
        RuntimeError::InfeasibleSetpoint { .. } => "infeasible_setpoint",
        RuntimeError::Controller(_) => "invalid_controller",
        RuntimeError::Servo(_) => "invalid_servo",
        RuntimeError::Estimator(_) => "invalid_estimator",
        RuntimeError::NoInitialState(_) => "no_initial_state",
        RuntimeError::Log(_) => "log_failed",
        RuntimeError::LoopThread(_) => "loop_thread_failed",
    };
    refused(code, error.to_string())
}

// ---------------------------------------------------------------------------------------------
// Drivers

/// The tracker driver, kept alive (its reader thread running) for the run.
enum TrackerDriver {
    None,
    Serial(SerialTracker),
    Udp(UdpTracker),
}

impl TrackerDriver {
    fn open(object: Option<&Bound<'_, PyAny>>) -> PyResult<(Self, SlotTracker)> {
        let Some(object) = object.filter(|o| !o.is_none()) else {
            return Ok((TrackerDriver::None, SlotTracker::new(LatestSample::new_shared())));
        };
        let mut f = Fields::new(object, "tracker", invalid)?;
        let kind = f.string("kind")?.ok_or_else(|| {
            invalid("tracker: a dict needs \"kind\": \"serial\" or \"udp\" (or None: no tracker)".into())
        })?;
        let driver = match kind.as_str() {
            "serial" => {
                let device = f
                    .string("device")?
                    .ok_or_else(|| invalid("tracker.device: the serial port, e.g. /dev/ttyUSB0".into()))?;
                let baud = f.seed("baud")?.unwrap_or(115_200);
                let baud = u32::try_from(baud)
                    .map_err(|_| invalid(format!("tracker.baud: {baud} is not a baud rate")))?;
                let angle_unit = match f.string("angle_unit")?.as_deref() {
                    None | Some("rad") => AngleUnit::Rad,
                    Some("deg") => AngleUnit::Deg,
                    Some(other) => {
                        return Err(invalid(format!("tracker.angle_unit: {other:?}; use \"rad\" or \"deg\"")))
                    }
                };
                f.finish()?;
                let format = CtrackFormat { angle_unit };
                let tracker = SerialTracker::open(&device, baud, format, PoseBounds::default())
                    .map_err(|e| refused("tracker_unavailable", e.to_string()))?;
                TrackerDriver::Serial(tracker)
            }
            "udp" => {
                let bind = f.string("bind")?.unwrap_or_else(|| "0.0.0.0:47100".into());
                f.finish()?;
                let tracker = UdpTracker::spawn(bind.as_str(), PoseBounds::default())
                    .map_err(|e| refused("tracker_unavailable", e.to_string()))?;
                TrackerDriver::Udp(tracker)
            }
            other => return Err(invalid(format!("tracker.kind: {other:?}; use \"serial\" or \"udp\""))),
        };
        let source = match &driver {
            TrackerDriver::None => SlotTracker::new(LatestSample::new_shared()),
            TrackerDriver::Serial(t) => t.source(),
            TrackerDriver::Udp(t) => t.source(),
        };
        Ok((driver, source))
    }

    /// Run the reader thread under `SCHED_FIFO` at `priority` (no reader: not requested).
    fn set_reader_fifo_priority(&self, priority: i32) -> Grant {
        match self {
            TrackerDriver::None => Grant::NotRequested,
            TrackerDriver::Serial(t) => t.set_reader_fifo_priority(priority),
            TrackerDriver::Udp(t) => t.set_reader_fifo_priority(priority),
        }
    }

    /// Where a UDP tracker listens (`None` for the others).
    fn address(&self) -> Option<SocketAddr> {
        match self {
            TrackerDriver::Udp(t) => Some(t.local_addr()),
            _ => None,
        }
    }

    fn finish(self) -> TrackerStats {
        match self {
            TrackerDriver::None => TrackerStats::None,
            TrackerDriver::Serial(t) => TrackerStats::Serial(t.stop()),
            TrackerDriver::Udp(t) => TrackerStats::Udp(t.stop()),
        }
    }
}

enum TrackerStats {
    None,
    Serial(SerialTrackerStats),
    Udp(UdpTrackerStats),
}

/// A Python object as the actuators (see the module doc).
struct PythonActuators {
    driver: Py<PyAny>,
    /// The first exception's text (the run stops at it).
    error: Arc<Mutex<Option<String>>>,
}

impl PythonActuators {
    /// `(angles, voltages or None, flags)` or `None` → the state, `IoFault::Timeout`, or a fault.
    fn state(&self, reply: PyResult<Bound<'_, PyAny>>, sequence: u32) -> Result<ActuatorState, IoFault> {
        let parsed = reply.and_then(|value| {
            if value.is_none() {
                return Ok(None);
            }
            let (angles, voltages, flags): ([f64; LEG_COUNT], Option<[f64; LEG_COUNT]>, u16) =
                value.extract().map_err(|_| {
                    invalid(format!(
                        "the actuator driver returned a {}; return (angles_rad: 6 floats, voltages_v: \
                         6 floats or None, flags: int) or None for no reply",
                        type_name(&value)
                    ))
                })?;
            let voltages_v = voltages.unwrap_or([f64::NAN; LEG_COUNT]);
            Ok(Some(ActuatorState { sequence, angles_rad: angles, voltages_v, flags }))
        });
        match parsed {
            Ok(Some(state)) => Ok(state),
            Ok(None) => Err(IoFault::Timeout),
            Err(error) => {
                if let Ok(mut slot) = self.error.lock() {
                    slot.get_or_insert_with(|| error.to_string());
                }
                Err(IoFault::Device)
            }
        }
    }
}

impl ActuatorIo for PythonActuators {
    fn read_state(&mut self, timeout_ns: u64) -> Result<ActuatorState, IoFault> {
        Python::attach(|py| {
            let reply = self.driver.bind(py).call_method1("read_state", (timeout_ns as f64 * 1e-9,));
            self.state(reply, 0)
        })
    }

    fn exchange(&mut self, command: &ActuatorCommand, timeout_ns: u64) -> Result<ActuatorState, IoFault> {
        Python::attach(|py| {
            let arguments = (command.sequence, command.mode.name(), command.values, timeout_ns as f64 * 1e-9);
            let reply = self.driver.bind(py).call_method1("exchange", arguments);
            self.state(reply, command.sequence)
        })
    }
}

/// The actuator driver.
#[allow(clippy::large_enum_variant)] // one per run, moved once into the loop's thread; no box needed
enum Actuators {
    Udp(UdpActuators),
    Python(PythonActuators),
}

impl Actuators {
    fn open(object: &Bound<'_, PyAny>) -> PyResult<Self> {
        if !object.is_instance_of::<PyDict>() {
            for method in ["read_state", "exchange"] {
                if !object.hasattr(method)? {
                    return Err(invalid(format!(
                        "actuators: a {} has no method {method}(); pass {{\"kind\": \"udp\", \"robot\": \
                         \"HOST:PORT\"}} or an object with read_state(timeout_s) and exchange(sequence, \
                         mode, values, timeout_s)",
                        type_name(object)
                    )));
                }
            }
            let error = Arc::new(Mutex::new(None));
            return Ok(Actuators::Python(PythonActuators { driver: object.clone().unbind(), error }));
        }
        let mut f = Fields::new(object, "actuators", invalid)?;
        let kind =
            f.string("kind")?.ok_or_else(|| invalid("actuators: a dict needs \"kind\": \"udp\"".into()))?;
        if kind != "udp" {
            return Err(invalid(format!("actuators.kind: {kind:?}; use \"udp\" (or pass a Python driver)")));
        }
        let robot = f.string("robot")?.unwrap_or_else(|| "127.0.0.1:9100".into());
        let bind = f.string("bind")?.unwrap_or_else(|| "0.0.0.0:0".into());
        f.finish()?;
        let udp = UdpActuators::connect(bind.as_str(), robot.as_str())
            .map_err(|e| refused("actuators_unavailable", e.to_string()))?;
        Ok(Actuators::Udp(udp))
    }

    fn python_error(&self) -> Option<String> {
        match self {
            Actuators::Python(p) => p.error.lock().ok().and_then(|e| e.clone()),
            Actuators::Udp(_) => None,
        }
    }
}

impl ActuatorIo for Actuators {
    fn read_state(&mut self, timeout_ns: u64) -> Result<ActuatorState, IoFault> {
        match self {
            Actuators::Udp(a) => a.read_state(timeout_ns),
            Actuators::Python(a) => a.read_state(timeout_ns),
        }
    }

    fn exchange(&mut self, command: &ActuatorCommand, timeout_ns: u64) -> Result<ActuatorState, IoFault> {
        match self {
            Actuators::Udp(a) => a.exchange(command, timeout_ns),
            Actuators::Python(a) => a.exchange(command, timeout_ns),
        }
    }
}

/// `no_initial_state`, with a Python driver's exception text when it raised.
fn no_initial_state(fault: IoFault, io: &Actuators) -> PyErr {
    let error = RuntimeError::NoInitialState(fault);
    match io.python_error() {
        Some(text) => refused("no_initial_state", format!("{error}; the driver raised: {text}")),
        None => runtime_error(&error),
    }
}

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
    let d = SafetyLimits::default();
    let Some(object) = object.filter(|o| !o.is_none()) else {
        return Ok(d);
    };
    let mut f = Fields::new(object, "limits", invalid)?;
    let missed = f.seed("max_missed_replies")?.unwrap_or(u64::from(d.max_missed_replies));
    let limits = SafetyLimits {
        joint_limit_margin_rad: f.float_or("joint_limit_margin_rad", d.joint_limit_margin_rad)?,
        max_position_error_m: f.float_or("max_position_error_m", d.max_position_error_m)?,
        max_angle_error_rad: f.float_or("max_angle_error_rad", d.max_angle_error_rad)?,
        tracker_degrade_after_s: f.float_or("tracker_degrade_after_s", d.tracker_degrade_after_s)?,
        tracker_stop_after_s: f.float_or("tracker_stop_after_s", d.tracker_stop_after_s)?,
        max_missed_replies: u32::try_from(missed)
            .map_err(|_| invalid(format!("limits.max_missed_replies: {missed} is too large")))?,
        voltage_limit_v: f.float_or("voltage_limit_v", d.voltage_limit_v)?,
        hold_s: f.float_or("hold_s", d.hold_s)?,
        ramp_s: f.float_or("ramp_s", d.ramp_s)?,
        max_setpoint_rate_rad_s: motion_limit(&mut f, "max_setpoint_rate_rad_s")?,
        max_oscillation_rad: motion_limit(&mut f, "max_oscillation_rad")?,
        oscillation_cutoff_hz: f.float_or("oscillation_cutoff_hz", d.oscillation_cutoff_hz)?,
        oscillation_window_s: f.float_or("oscillation_window_s", d.oscillation_window_s)?,
    };
    f.finish()?;
    Ok(limits)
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
}

/// A run in progress: its loop thread, the stop flag, and the report once it has ended.
#[pyclass(module = "parapose._core", name = "RuntimeRun", frozen)]
pub struct PyRuntimeRun {
    stop: Arc<StopRequest>,
    status: Arc<RunStatus>,
    thread: Mutex<Option<JoinHandle<Finished>>>,
    finished: Mutex<Option<Finished>>,
    tracker_address: Option<SocketAddr>,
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
        let tracker = tracker_stats_dict(py, &finished.tracker)?;
        tracker.set_item("reader_sched_fifo", finished.tracker_reader_fifo.to_string())?;
        out.set_item("tracker", tracker)?;
        let actuators = PyDict::new(py);
        match &finished.actuators {
            Actuators::Udp(udp) => {
                actuators.set_item("kind", "udp")?;
                udp_stats(&actuators, &udp.stats())?;
            }
            Actuators::Python(_) => actuators.set_item("kind", "python")?,
        }
        actuators.set_item("driver_error", finished.actuators.python_error())?;
        out.set_item("actuators", actuators)?;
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
    let timeout_ns = parapose_rt::clock::seconds_to_ns(timeout_s);
    let state = py.detach(|| io.read_state(timeout_ns)).map_err(|e| no_initial_state(e, &io))?;
    let voltages = state.voltages_v.iter().all(|v| v.is_finite()).then_some(state.voltages_v);
    Ok((state.angles_rad, voltages, state.flags))
}

/// Validate the experiment, open the drivers, read the robot's state and start the loop.
#[pyfunction]
#[pyo3(signature = (model, setpoints, dt = 1e-3, *, actuators, tracker = None, controller = None,
    actuators_model = None, estimator = None, mode = "setpoint", limits = None, tracker_latency_s = 0.035,
    tracker_interval_s = 1.0 / 29.0, exchange_timeout_s = 5e-4, realtime = true, wake_spin_s = 0.0, log_path = None,
    log_decimation = 1, metadata = None))]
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
) -> PyResult<PyRuntimeRun> {
    let model = core_model(model)?;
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
    let experiment = Experiment { model, setpoints: setpoints.to_vec(), controller };
    let runtime = Runtime::new(experiment, config).map_err(|e| runtime_error(&e))?;
    let (tracker_driver, mut source) = TrackerDriver::open(tracker)?;
    let tracker_address = tracker_driver.address();
    // The reader outranks the loop: a sample read while the loop spins or computes on its CPU
    // would otherwise wait for the loop to sleep, i.e. miss the tick that should use it.
    let tracker_reader_fifo = match realtime_request.fifo_priority {
        Some(priority) => tracker_driver.set_reader_fifo_priority((priority + 1).min(99)),
        None => Grant::NotRequested,
    };
    let mut io = Actuators::open(actuators)?;
    let metadata = metadata_map(metadata)?;
    let stop = Arc::new(StopRequest::new());
    let status = Arc::new(RunStatus::default());
    // The initial state is read here (GIL released: a Python driver takes it back), so that a
    // robot that does not answer is refused before the handle exists.
    let timeout_ns = parapose_rt::clock::seconds_to_ns(exchange_timeout_s.max(0.0)).max(1);
    py.detach(|| io.read_state(timeout_ns.max(200_000_000))).map_err(|e| no_initial_state(e, &io))?;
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
                    ..RunOptions::default()
                };
                let outcome = runtime.run(&mut source, &mut io, options);
                Finished { outcome, tracker: tracker_driver.finish(), tracker_reader_fifo, actuators: io }
            })
            .map_err(|e| refused("loop_thread_failed", e.to_string()))?
    };
    Ok(PyRuntimeRun {
        stop,
        status,
        thread: Mutex::new(Some(thread)),
        finished: Mutex::new(None),
        tracker_address,
    })
}

// ---------------------------------------------------------------------------------------------
// Reports

pub(crate) fn durations<'py>(py: Python<'py>, summary: &DurationSummary) -> PyResult<Bound<'py, PyDict>> {
    let out = PyDict::new(py);
    out.set_item("p50_s", summary.p50_ns as f64 * 1e-9)?;
    out.set_item("p99_s", summary.p99_ns as f64 * 1e-9)?;
    out.set_item("max_s", summary.max_ns as f64 * 1e-9)?;
    out.set_item("mean_s", summary.mean_ns * 1e-9)?;
    Ok(out)
}

/// The loop timing (SI seconds) into `out`.
pub(crate) fn timing_items(out: &Bound<'_, PyDict>, timing: &TimingSummary) -> PyResult<()> {
    let py = out.py();
    out.set_item("ticks", timing.ticks)?;
    out.set_item("overruns", timing.overruns)?;
    out.set_item("max_overrun_s", timing.max_overrun_ns as f64 * 1e-9)?;
    out.set_item("skipped_deadlines", timing.skipped_deadlines)?;
    out.set_item("period_s", timing.period_ns as f64 * 1e-9)?;
    out.set_item("period_error", durations(py, &timing.period_error)?)?;
    out.set_item("lateness", durations(py, &timing.lateness)?)?;
    out.set_item("compute", durations(py, &timing.compute)?)?;
    Ok(())
}

fn report_dict<'py>(py: Python<'py>, report: &RunReport) -> PyResult<Bound<'py, PyDict>> {
    let out = PyDict::new(py);
    let stop = PyDict::new(py);
    let code = report.stop.code;
    // A failed log write: the OS error, which the stop's message names.
    let detail = match (code, &report.log) {
        (StopCode::LogWriteFailed, Some(log)) => log.error.clone(),
        _ => None,
    };
    stop.set_item("code", code.number())?;
    stop.set_item("name", code.name())?;
    match &detail {
        Some(detail) => stop.set_item("message", format!("{}: {detail}", code.message()))?,
        None => stop.set_item("message", code.message())?,
    }
    stop.set_item("detail", detail)?;
    stop.set_item("tick", report.stop.tick)?;
    stop.set_item("time_s", report.stop.time_s)?;
    stop.set_item("index", report.stop.index)?;
    stop.set_item("value", report.stop.value.is_finite().then_some(report.stop.value))?;
    stop.set_item("finished", code == StopCode::Finished)?;
    out.set_item("stop", stop)?;
    let timing = PyDict::new(py);
    timing_items(&timing, &report.timing)?;
    out.set_item("timing", timing)?;
    out.set_item("sched_fifo", report.realtime.fifo.to_string())?;
    out.set_item("memory_lock", report.realtime.memory_lock.to_string())?;
    out.set_item("ticks_run", report.ticks_run)?;
    out.set_item("angle_only_ticks", report.angle_only_ticks)?;
    out.set_item("tracker_samples_used", report.tracker_samples_used)?;
    out.set_item("commands_sent", report.commands_sent)?;
    out.set_item("missed_replies", report.missed_replies)?;
    out.set_item("telemetry_dropped", report.telemetry_dropped)?;
    out.set_item("final_estimate", PyList::new(py, report.final_estimate)?)?;
    let motion = PyDict::new(py);
    let limit = |value: f64| value.is_finite().then_some(value);
    motion.set_item("max_setpoint_rate_rad_s", limit(report.motion_limits.setpoint_rate_rad_s))?;
    motion.set_item("max_oscillation_rad", limit(report.motion_limits.oscillation_rad))?;
    motion.set_item("peak_setpoint_rate_rad_s", report.peak_setpoint_rate.value)?;
    motion.set_item("peak_setpoint_rate_joint", report.peak_setpoint_rate.joint)?;
    motion.set_item("peak_oscillation_rad", report.peak_oscillation.value)?;
    motion.set_item("peak_oscillation_joint", report.peak_oscillation.joint)?;
    out.set_item("motion", motion)?;
    out.set_item("overruns_explained", overruns_dict(py, &report.overruns)?)?;
    let log = match &report.log {
        None => None,
        Some(summary) => {
            let d = PyDict::new(py);
            d.set_item("path", summary.path.display().to_string())?;
            d.set_item("messages", summary.messages)?;
            d.set_item("ticks_received", summary.ticks_received)?;
            d.set_item("error", summary.error.clone())?;
            Some(d)
        }
    };
    out.set_item("log", log)?;
    Ok(out)
}

/// The explained overruns (SI seconds): counts by cause and the largest, each with its window's
/// figures (see `parapose_rt::overruns`).
fn overruns_dict<'py>(py: Python<'py>, summary: &OverrunSummary) -> PyResult<Bound<'py, PyDict>> {
    let s = |ns: u64| ns as f64 * 1e-9;
    let out = PyDict::new(py);
    out.set_item("threshold_s", s(summary.threshold_ns))?;
    out.set_item("count", summary.count)?;
    let by_cause = PyDict::new(py);
    for (cause, count) in OverrunCause::ALL.iter().zip(summary.by_cause) {
        by_cause.set_item(cause.name(), count)?;
    }
    out.set_item("by_cause", by_cause)?;
    out.set_item("run_delay_available", summary.run_delay_available)?;
    let edges: Vec<f64> = OVERRUN_HISTOGRAM_EDGES_NS.iter().map(|ns| s(*ns)).collect();
    out.set_item("histogram_edges_s", edges)?;
    out.set_item("histogram", summary.histogram.to_vec())?;
    let largest = PyList::empty(py);
    for r in summary.largest.iter().flatten() {
        let d = PyDict::new(py);
        d.set_item("tick", r.tick)?;
        d.set_item("overrun_s", s(r.overrun_ns))?;
        d.set_item("lateness_s", s(r.lateness_ns))?;
        d.set_item("compute_s", s(r.compute_ns))?;
        d.set_item("cpu_s", s(r.cpu_ns))?;
        d.set_item("exchange_s", s(r.exchange_ns))?;
        d.set_item("run_delay_s", s(r.run_delay_ns))?;
        d.set_item("host_s", s(r.host_ns))?;
        d.set_item("vm_steal_s", s(r.vm_steal_ns))?;
        d.set_item("minor_faults", r.minor_faults)?;
        d.set_item("major_faults", r.major_faults)?;
        d.set_item("voluntary_switches", r.voluntary_switches)?;
        d.set_item("involuntary_switches", r.involuntary_switches)?;
        d.set_item("logger_backlog", r.logger_backlog)?;
        d.set_item("cause", r.cause.name())?;
        largest.append(d)?;
    }
    out.set_item("largest", largest)?;
    Ok(out)
}

fn decoder_stats(out: &Bound<'_, PyDict>, stats: &CtrackStats) -> PyResult<()> {
    out.set_item("frames", stats.frames)?;
    out.set_item("dropped_bytes", stats.dropped_bytes)?;
    out.set_item("rejected_frames", stats.rejected_frames)?;
    out.set_item("resyncs", stats.resyncs)?;
    Ok(())
}

fn tracker_stats_dict<'py>(py: Python<'py>, stats: &TrackerStats) -> PyResult<Bound<'py, PyDict>> {
    let out = PyDict::new(py);
    match stats {
        TrackerStats::None => out.set_item("kind", "none")?,
        TrackerStats::Serial(s) => {
            out.set_item("kind", "serial")?;
            out.set_item("bytes", s.bytes)?;
            out.set_item("published", s.published)?;
            decoder_stats(&out, &s.decoder)?;
            out.set_item("disconnected", s.disconnected)?;
        }
        TrackerStats::Udp(s) => {
            out.set_item("kind", "udp")?;
            out.set_item("datagrams", s.datagrams)?;
            out.set_item("published", s.published)?;
            out.set_item("lost_status", s.lost_status)?;
            out.set_item("refused", s.refused)?;
            out.set_item("sequence_gaps", s.sequence_gaps)?;
        }
    }
    Ok(out)
}

fn udp_stats(out: &Bound<'_, PyDict>, stats: &UdpActuatorStats) -> PyResult<()> {
    out.set_item("exchanges", stats.exchanges)?;
    out.set_item("replies", stats.replies)?;
    out.set_item("stale", stats.stale)?;
    out.set_item("corrupt", stats.corrupt)?;
    out.set_item("timeouts", stats.timeouts)?;
    out.set_item("refused", stats.refused)?;
    Ok(())
}

/// Register the function, its handle class and its exception on the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("RunError", py.get_type::<RunError>())?;
    m.add_class::<PyRuntimeRun>()?;
    m.add_function(wrap_pyfunction!(start_run, m)?)?;
    m.add_function(wrap_pyfunction!(read_actuator_state, m)?)?;
    m.add("STOP_CODES", StopCode::ALL.map(|c| (c.number(), c.name(), c.message())).to_vec())?;
    Ok(())
}
