//! Dynamixel from Python: the `"dynamixel"` actuators dict read into the registry's
//! `DynamixelConfig` ([`dynamixel_config`], the arm of `drivers.rs`), and `_core.DynamixelEmulator`
//! (`parapose_rt::drivers::dynamixel_emulator`): six servos on a pty with the plant behind them.
//! `run` releases the GIL; `stop` and `inject` may be called from any thread while it runs.
//! Refusals raise `EmulatorError` (args `(code, message)`).

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};

use parapose_rt::drivers::dynamixel::DynamixelJoint;
use parapose_rt::drivers::dynamixel_emulator::{
    DynamixelEmulator, DynamixelEmulatorConfig, DynamixelEmulatorError, DynamixelEmulatorStats,
    DynamixelFaults,
};
use parapose_rt::drivers::dynamixel_setup::DynamixelConfig;
use parapose_rt::time::clock::seconds_to_ns;
use parapose_rt::RealtimeRequest;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::emulator::{realtime_items, refused, socket_address};
use crate::fields::Fields;
use crate::robot::PyRobotModel;
use crate::run_error::invalid;
use crate::run_report::timing_items;
use crate::sim_config::{core_robot, plant_actuators};

/// `value` of `context.key` when at most `max`.
fn at_most(invalid: fn(String) -> PyErr, context: &str, key: &str, value: u64, max: u64) -> PyResult<u64> {
    if value <= max {
        Ok(value)
    } else {
        Err(invalid(format!("{context}.{key}: {value} is above {max}")))
    }
}

/// Integers of `key` (a sequence), `None` when absent.
fn integers(
    f: &mut Fields<'_>,
    invalid: fn(String) -> PyErr,
    context: &str,
    key: &'static str,
) -> PyResult<Option<Vec<i64>>> {
    f.item(key)?
        .map(|v| {
            v.extract::<Vec<i64>>()
                .map_err(|_| invalid(format!("{context}.{key}: expected a sequence of integers")))
        })
        .transpose()
}

/// The servos' `ids` (one per joint, in leg order) and mapping of a Dynamixel dict: `zero_ticks`,
/// `directions` (one per id, defaults 2048 and 1), `ticks_per_rev` (4096), `ratios` (a number or
/// one per joint, 1). A count of ids other than six is left to the driver's or emulator's check.
fn joints(f: &mut Fields<'_>, invalid: fn(String) -> PyErr, context: &str) -> PyResult<Vec<DynamixelJoint>> {
    let ids = integers(f, invalid, context, "ids")?.ok_or_else(|| {
        invalid(format!("{context}.ids: the six servos' ids, in leg order (e.g. [1, 2, 3, 4, 5, 6])"))
    })?;
    let per_id = |key: &'static str, values: Option<Vec<i64>>, default: i64| match values {
        None => Ok(vec![default; ids.len()]),
        Some(v) if v.len() == ids.len() => Ok(v),
        Some(v) => Err(invalid(format!(
            "{context}.{key}: {} values for {} ids; give one per id",
            v.len(),
            ids.len()
        ))),
    };
    let zeros = per_id("zero_ticks", integers(f, invalid, context, "zero_ticks")?, 2048)?;
    let directions = per_id("directions", integers(f, invalid, context, "directions")?, 1)?;
    let ticks_per_rev = f.seed("ticks_per_rev")?.unwrap_or(4096);
    let ticks_per_rev =
        at_most(invalid, context, "ticks_per_rev", ticks_per_rev, u64::from(u32::MAX))? as u32;
    let ratios = f.per_joint("ratios", 1.0)?;
    ids.iter()
        .enumerate()
        .map(|(k, &id)| {
            let id = u8::try_from(id)
                .map_err(|_| invalid(format!("{context}.ids: {id} is not a servo id (0 … 252)")))?;
            let zero_ticks = i32::try_from(zeros[k]).map_err(|_| {
                invalid(format!("{context}.zero_ticks: {} does not fit a position", zeros[k]))
            })?;
            // Out of i8 is as wrong as 0: the driver names it.
            let direction = i8::try_from(directions[k]).unwrap_or(0);
            let ratio = ratios.get(k).copied().unwrap_or(1.0);
            Ok(DynamixelJoint { id, zero_ticks, direction, ticks_per_rev, ratio })
        })
        .collect()
}

/// The `"dynamixel"` actuators' keys: `device`, `baud`, `model_number`, the joints' (see
/// [`joints`]), `request_timeout_s`.
pub(crate) fn dynamixel_config(f: &mut Fields<'_>) -> PyResult<DynamixelConfig> {
    let defaults = DynamixelConfig::default();
    let device = f.string("device")?.ok_or_else(|| {
        invalid("actuators.device: the Dynamixel bus's serial port, e.g. /dev/ttyUSB0".into())
    })?;
    let baud = f.seed("baud")?.unwrap_or(u64::from(defaults.baud));
    let baud = at_most(invalid, "actuators", "baud", baud, u64::from(u32::MAX))? as u32;
    let model_number = f.seed("model_number")?.unwrap_or(u64::from(defaults.model_number));
    let model_number = at_most(invalid, "actuators", "model_number", model_number, 65_535)? as u16;
    let joints = joints(f, invalid, "actuators")?;
    let request_timeout_s = f.float_or("request_timeout_s", defaults.request_timeout_s)?;
    Ok(DynamixelConfig { device, baud, model_number, joints, request_timeout_s })
}

fn emulator_invalid(message: String) -> PyErr {
    refused("invalid_servos", message)
}

fn emulator_error(error: &DynamixelEmulatorError) -> PyErr {
    let code = match error {
        DynamixelEmulatorError::Rate(_) => "invalid_rate",
        DynamixelEmulatorError::Joints(_) => "invalid_servos",
        DynamixelEmulatorError::Pty(_) => "pty_failed",
        DynamixelEmulatorError::PoseChannel { .. } => "pose_channel_failed",
        DynamixelEmulatorError::Home(_) => "home_unreachable",
        DynamixelEmulatorError::Plant(_) => "invalid_plant",
    };
    refused(code, error.to_string())
}

/// Six emulated Dynamixel servos on a pty (created at construction; see `device`).
#[pyclass(module = "parapose._core", name = "DynamixelEmulator", frozen)]
pub struct PyDynamixelEmulator {
    emulator: Mutex<DynamixelEmulator>,
    faults: Arc<DynamixelFaults>,
    stop: Arc<AtomicBool>,
    device: String,
    rate_hz: f64,
}

#[pymethods]
impl PyDynamixelEmulator {
    #[new]
    #[allow(clippy::too_many_arguments)] // the Python signature's keyword arguments
    #[pyo3(signature = (plant, actuators = None, servos = None, rate_hz = 1000.0, model_number = 1020, pose_to = None, seed = None, realtime = false))]
    fn new(
        plant: &Bound<'_, PyRobotModel>,
        actuators: Option<&Bound<'_, PyAny>>,
        servos: Option<&Bound<'_, PyAny>>,
        rate_hz: f64,
        model_number: u16,
        pose_to: Option<&str>,
        seed: Option<u64>,
        realtime: bool,
    ) -> PyResult<Self> {
        let mut plant_actuators = plant_actuators(actuators)?;
        if let Some(seed) = seed {
            plant_actuators.seed = seed;
        }
        let pose_to = pose_to.map(|text| socket_address(text, "pose_to")).transpose()?;
        let mut config =
            DynamixelEmulatorConfig { rate_hz, model_number, pose_to, ..DynamixelEmulatorConfig::default() };
        if let Some(servos) = servos.filter(|s| !s.is_none()) {
            let mut f = Fields::new(servos, "servos", emulator_invalid)?;
            config.joints = joints(&mut f, emulator_invalid, "servos")?;
            f.finish()?;
        }
        config.realtime = if realtime { RealtimeRequest::default() } else { RealtimeRequest::NONE };
        let emulator = DynamixelEmulator::new(core_robot(plant)?, &plant_actuators, &config)
            .map_err(|e| emulator_error(&e))?;
        let device = emulator.device().to_string();
        let faults = emulator.faults();
        Ok(Self {
            emulator: Mutex::new(emulator),
            faults,
            stop: Arc::new(AtomicBool::new(false)),
            device,
            rate_hz,
        })
    }

    /// The pty's slave path: the serial device a client opens.
    #[getter]
    fn device(&self) -> String {
        self.device.clone()
    }

    /// Plant steps per second, Hz.
    #[getter]
    fn rate_hz(&self) -> f64 {
        self.rate_hz
    }

    /// Run (GIL released) until `stop()` or `duration_s` (s, None = until stopped); the stats.
    #[pyo3(signature = (duration_s = None))]
    fn run<'py>(&self, py: Python<'py>, duration_s: Option<f64>) -> PyResult<Bound<'py, PyDict>> {
        if let Some(d) = duration_s.filter(|d| !(d.is_finite() && *d >= 0.0)) {
            return Err(refused(
                "invalid_duration",
                format!("duration_s must be finite and >= 0 s, got {d}"),
            ));
        }
        let duration_ns = duration_s.map(seconds_to_ns);
        let stop = self.stop.clone();
        let stats = py.detach(|| {
            let mut emulator = self.emulator.lock().map_err(|_| "a previous run panicked")?;
            let stats = emulator.run(&stop, duration_ns);
            stop.store(false, Ordering::Relaxed);
            Ok::<_, &str>(stats)
        });
        stats_dict(py, &stats.map_err(|m| refused("poisoned", m.to_string()))?)
    }

    /// Ask a run to end (within one tick). Safe from any thread and from a signal handler.
    fn stop(&self) {
        self.stop.store(true, Ordering::Relaxed);
    }

    /// Inject faults into the servo of `joint` (1 … 6), from its next tick or status on:
    /// `hardware_error` (bits of address 70 to latch: torque off, alert bit in its statuses),
    /// `status_error` (a processing error 1 … 7 in its every status, 0 = none), `mute` (no answer);
    /// and `corrupt_every` (the CRC of every n-th status packet of any servo, 0 = never).
    #[pyo3(signature = (joint = None, *, hardware_error = None, status_error = None, mute = None, corrupt_every = None))]
    fn inject(
        &self,
        joint: Option<usize>,
        hardware_error: Option<u8>,
        status_error: Option<u8>,
        mute: Option<bool>,
        corrupt_every: Option<u32>,
    ) -> PyResult<()> {
        if let Some(n) = corrupt_every {
            self.faults.corrupt_every.store(n, Ordering::Relaxed);
        }
        let per_servo = hardware_error.is_some() || status_error.is_some() || mute.is_some();
        let Some(k) = joint.filter(|j| (1..=6).contains(j)).map(|j| j - 1) else {
            return if per_servo || joint.is_some() {
                Err(refused("invalid_joint", format!("joint {joint:?}: give the servo's joint, 1 … 6")))
            } else {
                Ok(())
            };
        };
        if let Some(bits) = hardware_error {
            self.faults.hardware_error[k].store(bits, Ordering::Relaxed);
        }
        if let Some(error) = status_error {
            self.faults.status_error[k].store(error, Ordering::Relaxed);
        }
        if let Some(mute) = mute {
            self.faults.mute[k].store(mute, Ordering::Relaxed);
        }
        Ok(())
    }

    /// `length` (1, 2 or 4) bytes at `address` of the servo of `joint` (1 … 6), as an integer
    /// (little-endian, signed for 4 bytes); only while not running.
    fn register(&self, joint: usize, address: u16, length: u16) -> PyResult<i64> {
        let emulator =
            self.emulator.try_lock().map_err(|_| refused("running", "stop the emulator first".into()))?;
        let table = emulator
            .table(joint.wrapping_sub(1))
            .ok_or_else(|| refused("invalid_joint", format!("joint {joint}: give 1 … 6")))?;
        let bytes = table.read(address, length).map_err(|_| {
            refused("invalid_address", format!("address {address}, {length} bytes: outside the table"))
        })?;
        Ok(match bytes {
            [b] => i64::from(*b),
            [a, b] => i64::from(u16::from_le_bytes([*a, *b])),
            [a, b, c, d] => i64::from(i32::from_le_bytes([*a, *b, *c, *d])),
            _ => return Err(refused("invalid_length", format!("length {length}: give 1, 2 or 4"))),
        })
    }

    /// The plant's true joint angles, rad (while not running).
    fn true_angles(&self) -> PyResult<Vec<f64>> {
        let emulator =
            self.emulator.try_lock().map_err(|_| refused("running", "stop the emulator first".into()))?;
        Ok(emulator.plant().true_angles().to_vec())
    }

    fn __repr__(&self) -> String {
        format!("DynamixelEmulator(device={:?}, rate_hz={})", self.device, self.rate_hz)
    }
}

fn stats_dict<'py>(py: Python<'py>, stats: &DynamixelEmulatorStats) -> PyResult<Bound<'py, PyDict>> {
    let out = PyDict::new(py);
    out.set_item("packets", stats.packets)?;
    out.set_item("bad_packets", stats.bad_packets)?;
    out.set_item("statuses", stats.statuses)?;
    out.set_item("error_statuses", stats.error_statuses)?;
    out.set_item("corrupted", stats.corrupted)?;
    out.set_item("sync_writes", stats.sync_writes)?;
    out.set_item("ignored_items", stats.ignored_items)?;
    out.set_item("dropped_output", stats.dropped_output)?;
    out.set_item("pose_datagrams", stats.pose_datagrams)?;
    out.set_item("pose_errors", stats.pose_errors)?;
    out.set_item("faulted", stats.faulted)?;
    timing_items(&out, &stats.timing)?;
    realtime_items(&out, stats.realtime.as_ref())?;
    Ok(out)
}

/// Register the class on the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyDynamixelEmulator>()
}
