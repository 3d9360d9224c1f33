//! `_core.RobotEmulator`: the runtime's robot emulator (`parapose_rt::drivers::emulator`) for Python — the
//! plant robot with its actuators (the same dict as `simulate`'s `actuators`) in real time behind
//! the actuator UDP protocol. `run` releases the GIL; `stop` may be called from any thread (e.g.
//! a signal handler's) and ends a run within one tick. Refusals raise `EmulatorError` (args
//! `(code, message)`).

use std::net::{SocketAddr, ToSocketAddrs};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};

use parapose_rt::drivers::emulator::{
    EmulatorConfig, EmulatorError as CoreEmulatorError, EmulatorStats, RobotEmulator,
};
use parapose_rt::time::clock::seconds_to_ns;
use parapose_rt::{RealtimeOutcome, RealtimeRequest};
use pyo3::create_exception;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::robot::PyRobotModel;
use crate::run_report::timing_items;
use crate::sim_config::{core_robot, plant_actuators};

create_exception!(
    _core,
    EmulatorError,
    PyValueError,
    "The robot emulator was refused its settings. args: (code, message)."
);

pub(crate) fn refused(code: &str, message: String) -> PyErr {
    EmulatorError::new_err((code.to_string(), message))
}

fn emulator_error(error: &CoreEmulatorError) -> PyErr {
    let code = match error {
        CoreEmulatorError::Rate(_) => "invalid_rate",
        CoreEmulatorError::Watchdog(_) => "invalid_watchdog",
        CoreEmulatorError::Bind { .. } => "bind_failed",
        CoreEmulatorError::PoseChannel { .. } => "pose_channel_failed",
        CoreEmulatorError::Home(_) => "home_unreachable",
        CoreEmulatorError::Plant(_) => "invalid_plant",
    };
    refused(code, error.to_string())
}

/// `HOST:PORT` resolved to its first address.
pub(crate) fn socket_address(text: &str, what: &str) -> PyResult<SocketAddr> {
    let invalid =
        || refused("invalid_address", format!("{what}: {text:?} is not HOST:PORT (e.g. 127.0.0.1:9100)"));
    text.to_socket_addrs().map_err(|_| invalid())?.next().ok_or_else(invalid)
}

/// The emulated robot: binds its UDP socket at construction (port 0 = any free port).
#[pyclass(module = "parapose._core", name = "RobotEmulator", frozen)]
pub struct PyRobotEmulator {
    emulator: Mutex<RobotEmulator>,
    stop: Arc<AtomicBool>,
    address: SocketAddr,
    rate_hz: f64,
}

#[pymethods]
impl PyRobotEmulator {
    #[new]
    #[allow(clippy::too_many_arguments)] // the Python signature's keyword arguments
    #[pyo3(signature = (plant, actuators = None, bind = "127.0.0.1:9100", rate_hz = 1000.0, pose_to = None, seed = None, watchdog_s = 0.1, realtime = false))]
    fn new(
        plant: &Bound<'_, PyRobotModel>,
        actuators: Option<&Bound<'_, PyAny>>,
        bind: &str,
        rate_hz: f64,
        pose_to: Option<&str>,
        seed: Option<u64>,
        watchdog_s: f64,
        realtime: bool,
    ) -> PyResult<Self> {
        let mut plant_actuators = plant_actuators(actuators)?;
        if let Some(seed) = seed {
            plant_actuators.seed = seed;
        }
        let bind = socket_address(bind, "bind")?;
        let pose_to = pose_to.map(|text| socket_address(text, "pose_to")).transpose()?;
        let realtime = if realtime { RealtimeRequest::default() } else { RealtimeRequest::NONE };
        let config = EmulatorConfig { rate_hz, pose_to, watchdog_s, realtime };
        let emulator = RobotEmulator::new(core_robot(plant)?, &plant_actuators, bind, &config)
            .map_err(|e| emulator_error(&e))?;
        let address = emulator.address().map_err(|e| refused("bind_failed", e.to_string()))?;
        Ok(Self { emulator: Mutex::new(emulator), stop: Arc::new(AtomicBool::new(false)), address, rate_hz })
    }

    /// `HOST:PORT` the actuator socket is bound to.
    #[getter]
    fn address(&self) -> String {
        self.address.to_string()
    }

    /// Plant steps per second, Hz.
    #[getter]
    fn rate_hz(&self) -> f64 {
        self.rate_hz
    }

    /// Run (GIL released) until `stop()` or `duration_s` (s, None = until stopped); returns the
    /// stats (cumulative over runs) as a dict. A `stop()` before the run makes it return at once;
    /// the flag is cleared when the run returns.
    #[pyo3(signature = (duration_s = None))]
    fn run<'py>(&self, py: Python<'py>, duration_s: Option<f64>) -> PyResult<Bound<'py, PyDict>> {
        if let Some(d) = duration_s {
            if !(d.is_finite() && d >= 0.0) {
                return Err(refused(
                    "invalid_duration",
                    format!("duration_s must be finite and >= 0 s, got {d}"),
                ));
            }
        }
        let duration_ns = duration_s.map(seconds_to_ns);
        let stop = self.stop.clone();
        let stats = py.detach(|| {
            let mut emulator = self.emulator.lock().map_err(|_| "a previous run panicked")?;
            let stats = emulator.run(&stop, duration_ns);
            stop.store(false, Ordering::Relaxed);
            Ok::<_, &str>(stats)
        });
        let stats = stats.map_err(|m| refused("poisoned", m.to_string()))?;
        stats_dict(py, &stats)
    }

    /// Ask a run to end (within one tick). Safe from any thread and from a signal handler.
    fn stop(&self) {
        self.stop.store(true, Ordering::Relaxed);
    }

    fn __repr__(&self) -> String {
        format!("RobotEmulator(address={:?}, rate_hz={})", self.address.to_string(), self.rate_hz)
    }
}

fn stats_dict<'py>(py: Python<'py>, stats: &EmulatorStats) -> PyResult<Bound<'py, PyDict>> {
    let out = PyDict::new(py);
    let timing = &stats.timing;
    out.set_item("commands", stats.commands)?;
    out.set_item("queries", stats.queries)?;
    out.set_item("replies", stats.replies)?;
    out.set_item("bad_datagrams", stats.bad_datagrams)?;
    out.set_item("reply_errors", stats.reply_errors)?;
    out.set_item("pose_datagrams", stats.pose_datagrams)?;
    out.set_item("pose_errors", stats.pose_errors)?;
    out.set_item("watchdog_stops", stats.watchdog_stops)?;
    out.set_item("clamped_commands", stats.clamped_commands)?;
    out.set_item("faulted", stats.faulted)?;
    timing_items(&out, timing)?;
    realtime_items(&out, stats.realtime.as_ref())?;
    Ok(out)
}

/// `sched_fifo` and `memory_lock`: what the OS gave an emulator's last run (`"not_run"` before one).
pub(crate) fn realtime_items(out: &Bound<'_, PyDict>, realtime: Option<&RealtimeOutcome>) -> PyResult<()> {
    let (fifo, memory_lock) = match realtime {
        Some(outcome) => (outcome.fifo.to_string(), outcome.memory_lock.to_string()),
        None => ("not_run".to_string(), "not_run".to_string()),
    };
    out.set_item("sched_fifo", fifo)?;
    out.set_item("memory_lock", memory_lock)
}

/// Register the class and its exception on the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("EmulatorError", py.get_type::<EmulatorError>())?;
    m.add_class::<PyRobotEmulator>()?;
    Ok(())
}
