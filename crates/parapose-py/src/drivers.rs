//! The drivers of `_core.start_run` and `_core.read_actuator_state` from Python: a tracker dict
//! (or `None`) → the registry's `TrackerConfig`, an actuators dict → its `ActuatorConfig` (each
//! kind one match arm, every key checked), or a Python object with `read_state` and `exchange` as
//! the actuators ([`PythonActuators`]); the setpoint stream's dict ([`setpoint_stream_config`]); and a
//! driver's counters into its report dict.

use std::sync::{Arc, Mutex};

use parapose_core::model::LEG_COUNT;
use parapose_core::protocol::{AngleUnit, CtrackFormat, PoseBounds, UpAxis};
use parapose_rt::control_loop::relative_target::RelativeReport;
use parapose_rt::control_loop::setpoint_follow::{FollowCounts, FollowLimits};
use parapose_rt::drivers::io::Counter;
use parapose_rt::drivers::mocap::{BodyChoice, BodySelector};
use parapose_rt::drivers::natnet_tracker::NatNetTrackerConfig;
use parapose_rt::drivers::qtm_tracker::QtmTrackerConfig;
use parapose_rt::drivers::serial_tracker::SerialTrackerConfig;
use parapose_rt::drivers::setpoint_stream::{
    SetpointStreamConfig, SetpointStreamStats, SetpointStreamTiming,
};
use parapose_rt::drivers::udp_actuators::UdpActuatorsConfig;
use parapose_rt::drivers::udp_tracker::UdpTrackerConfig;
use parapose_rt::drivers::vrpn_tracker::VrpnTrackerConfig;
use parapose_rt::drivers::{
    ActuatorConfig, ActuatorDriver, TrackerConfig, TrackerDriver, TrackerStats, ACTUATOR_DRIVER_KINDS,
    TRACKER_DRIVER_KINDS,
};
use parapose_rt::{ActuatorCommand, ActuatorIo, ActuatorState, IoFault, RuntimeError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::fields::{type_name, Fields};
use crate::run_error::{invalid, refused, runtime_error};

/// `"a", "b" or "c"`: the kinds a message offers.
fn one_of(kinds: &[&str]) -> String {
    let quoted: Vec<String> = kinds.iter().map(|k| format!("{k:?}")).collect();
    match quoted.split_last() {
        Some((last, [])) => last.clone(),
        Some((last, rest)) => format!("{} or {last}", rest.join(", ")),
        None => String::new(),
    }
}

/// The tracker's settings: `None` (no tracker) or a dict with `"kind"` and the driver's keys.
pub(crate) fn tracker_config(object: Option<&Bound<'_, PyAny>>) -> PyResult<TrackerConfig> {
    let Some(object) = object.filter(|o| !o.is_none()) else {
        return Ok(TrackerConfig::None);
    };
    let kinds = one_of(&TRACKER_DRIVER_KINDS);
    let mut f = Fields::new(object, "tracker", invalid)?;
    let kind = f
        .string("kind")?
        .ok_or_else(|| invalid(format!("tracker: a dict needs \"kind\": {kinds} (or None: no tracker)")))?;
    let config = match kind.as_str() {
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
            TrackerConfig::Serial(SerialTrackerConfig { device, baud, format: CtrackFormat { angle_unit } })
        }
        "udp" => TrackerConfig::Udp(UdpTrackerConfig {
            bind: f.string("bind")?.unwrap_or_else(|| "0.0.0.0:47100".into()),
        }),
        "natnet" => TrackerConfig::NatNet(natnet_config(&mut f)?),
        "vrpn" => vrpn_tracker_config(&mut f)?,
        "qtm" => {
            let address = f.string("address")?.ok_or_else(|| {
                invalid(
                    "tracker.address: QTM's RT server, HOST:PORT (its little-endian port is 22223)".into(),
                )
            })?;
            let mut config = QtmTrackerConfig::new(address, body_choice(&mut f)?);
            if let Some(version) = f.string("protocol_version")? {
                config.protocol_version = version;
            }
            if let Some(hz) = f.seed("frequency_hz")? {
                let hz = u32::try_from(hz).ok().filter(|hz| *hz > 0);
                config.frequency_hz =
                    Some(hz.ok_or_else(|| invalid("tracker.frequency_hz: a rate in Hz, >= 1".into()))?);
            }
            if let Some(reconnect) = f.item("reconnect")? {
                config.reconnect = reconnect
                    .extract()
                    .map_err(|_| invalid("tracker.reconnect: expected true or false".into()))?;
            }
            TrackerConfig::Qtm(config)
        }
        other => return Err(invalid(format!("tracker.kind: {other:?}; use {kinds}"))),
    };
    f.finish()?;
    Ok(config)
}

/// A `true`/`false` key.
fn flag(f: &mut Fields<'_>, key: &'static str) -> PyResult<Option<bool>> {
    f.item(key)?
        .map(|v| v.extract::<bool>().map_err(|_| invalid(format!("tracker.{key}: give true or false"))))
        .transpose()
}

/// The `"natnet"` tracker's keys (`docs/run-file.md`); the defaults are Motive's.
fn natnet_config(f: &mut Fields<'_>) -> PyResult<NatNetTrackerConfig> {
    let server = f.string("address")?.ok_or_else(|| {
        invalid(
            "tracker.address: Motive's address, HOST or HOST:PORT (command port 1510), e.g. \"192.168.1.10\""
                .into(),
        )
    })?;
    let mut config = NatNetTrackerConfig::new(server, body_choice(f)?);
    if let Some(local) = f.string("local")? {
        config.local = local;
    }
    if let Some(multicast) = flag(f, "multicast")? {
        config.multicast = multicast;
    }
    if let Some(group) = f.string("multicast_group")? {
        config.multicast_group = group
            .parse()
            .map_err(|_| invalid(format!("tracker.multicast_group: {group:?} is not an IPv4 address")))?;
    }
    if let Some(port) = f.seed("data_port")? {
        config.data_port = u16::try_from(port)
            .ok()
            .filter(|p| *p > 0)
            .ok_or_else(|| invalid(format!("tracker.data_port: {port} is not a port (1 to 65535)")))?;
    }
    if let Some(axis) = f.string("up_axis")? {
        config.up_axis = axis.parse::<UpAxis>().map_err(|_| {
            invalid(format!("tracker.up_axis: {axis:?}; use \"y\" (Motive's default) or \"z\""))
        })?;
    }
    if let Some(timeout_s) = f.float("connect_timeout_s")? {
        if !(0.01..=60.0).contains(&timeout_s) {
            return Err(invalid(format!("tracker.connect_timeout_s: {timeout_s} s; give 0.01 to 60 s")));
        }
        config.connect_timeout_ms = (timeout_s * 1e3).round() as u64;
    }
    if let Some(reconnect) = flag(f, "reconnect")? {
        config.reconnect = reconnect;
    }
    Ok(config)
}

/// The `"vrpn"` tracker's keys: `address` (`"HOST:PORT"`), `tracker` (the URL's device, whose
/// sensors `body_id` selects), the bodies, `stale_s`, `connect_timeout_s`, `reconnect`.
fn vrpn_tracker_config(f: &mut Fields<'_>) -> PyResult<TrackerConfig> {
    let address = f
        .string("address")?
        .ok_or_else(|| invalid("tracker.address: the VRPN server, \"HOST:PORT\" (port 3883)".into()))?;
    let mut config = VrpnTrackerConfig::new(address, f.string("tracker")?, body_choice(f)?);
    let mut seconds = |key: &'static str, default_ns: u64| -> PyResult<u64> {
        match f.float(key)? {
            None => Ok(default_ns),
            Some(s) if s.is_finite() && s > 0.0 && s <= 600.0 => Ok((s * 1e9) as u64),
            Some(s) => Err(invalid(format!("tracker.{key}: {s} s; give a duration in (0, 600] s"))),
        }
    };
    config.stale_ns = seconds("stale_s", config.stale_ns)?;
    config.connect_timeout_ns = seconds("connect_timeout_s", config.connect_timeout_ns)?;
    if let Some(value) = f.item("reconnect")? {
        config.reconnect = value
            .extract::<bool>()
            .map_err(|_| invalid("tracker.reconnect: expected true or false".into()))?;
    }
    Ok(TrackerConfig::Vrpn(config))
}

/// A motion-capture tracker's bodies: `"body"` (a name) or `"body_id"` (an id) for the platform,
/// and optionally `"base_body"` / `"base_body_id"` for the base reference. `None` when no
/// platform body is given (allowed only where the caller says so, e.g. a probe).
pub(crate) fn body_choice(f: &mut Fields<'_>) -> PyResult<Option<BodyChoice>> {
    let mut selector = |name_key: &'static str, id_key: &'static str| -> PyResult<Option<BodySelector>> {
        match (f.string(name_key)?, f.seed(id_key)?) {
            (Some(_), Some(_)) => {
                Err(invalid(format!("tracker: give {name_key:?} (a name) or {id_key:?} (an id), not both")))
            }
            (Some(name), None) => Ok(Some(BodySelector::Name(name))),
            (None, Some(id)) => i32::try_from(id)
                .map(|id| Some(BodySelector::Id(id)))
                .map_err(|_| invalid(format!("tracker.{id_key}: {id} is not a rigid-body id"))),
            (None, None) => Ok(None),
        }
    };
    let platform = selector("body", "body_id")?;
    let base = selector("base_body", "base_body_id")?;
    match platform {
        Some(platform) => Ok(Some(BodyChoice { platform, base })),
        None if base.is_some() => {
            Err(invalid("tracker: a base_body needs a platform body (body or body_id)".into()))
        }
        None => Ok(None),
    }
}

/// Open the tracker driver of `object` (see [`tracker_config`]).
pub(crate) fn open_tracker(object: Option<&Bound<'_, PyAny>>) -> PyResult<TrackerDriver> {
    tracker_config(object)?.open().map_err(|e| refused("tracker_unavailable", e.to_string()))
}

/// The actuators' settings: a dict with `"kind"` and the driver's keys.
fn actuator_config(object: &Bound<'_, PyAny>) -> PyResult<ActuatorConfig> {
    let kinds = one_of(&ACTUATOR_DRIVER_KINDS);
    let mut f = Fields::new(object, "actuators", invalid)?;
    let kind =
        f.string("kind")?.ok_or_else(|| invalid(format!("actuators: a dict needs \"kind\": {kinds}")))?;
    let config = match kind.as_str() {
        "udp" => ActuatorConfig::Udp(UdpActuatorsConfig {
            robot: f.string("robot")?.unwrap_or_else(|| "127.0.0.1:9100".into()),
            bind: f.string("bind")?.unwrap_or_else(|| "0.0.0.0:0".into()),
        }),
        "dynamixel" => ActuatorConfig::Dynamixel(crate::dynamixel::dynamixel_config(&mut f)?),
        other => {
            return Err(invalid(format!("actuators.kind: {other:?}; use {kinds} (or pass a Python driver)")))
        }
    };
    f.finish()?;
    Ok(config)
}

/// A driver's counters into `out`, by their names.
fn counter_items(out: &Bound<'_, PyDict>, counters: &[(&str, Counter)]) -> PyResult<()> {
    for (name, counter) in counters {
        match counter {
            Counter::Count(count) => out.set_item(*name, count)?,
            Counter::Flag(flag) => out.set_item(*name, flag)?,
        }
    }
    Ok(())
}

/// A Python object as the actuators (see the module doc).
pub(crate) struct PythonActuators {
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

/// The actuators: a registry driver, or a Python object.
#[allow(clippy::large_enum_variant)] // one per run, moved once into the loop's thread; no box needed
pub(crate) enum Actuators {
    Driver(ActuatorDriver),
    Python(PythonActuators),
}

impl Actuators {
    pub(crate) fn open(object: &Bound<'_, PyAny>) -> PyResult<Self> {
        if object.is_instance_of::<PyDict>() {
            let config = actuator_config(object)?;
            let driver = config.open().map_err(|e| refused("actuators_unavailable", e.to_string()))?;
            return Ok(Actuators::Driver(driver));
        }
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
        Ok(Actuators::Python(PythonActuators { driver: object.clone().unbind(), error }))
    }

    pub(crate) fn python_error(&self) -> Option<String> {
        match self {
            Actuators::Python(p) => p.error.lock().ok().and_then(|e| e.clone()),
            Actuators::Driver(_) => None,
        }
    }
}

impl Actuators {
    /// The report's `actuators` dict: `"kind"` (`"python"` for a Python driver), the driver's
    /// counters, `"driver_error"` (a Python driver's first exception, else None).
    pub(crate) fn report<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let out = PyDict::new(py);
        match self {
            Actuators::Driver(driver) => {
                out.set_item("kind", driver.kind())?;
                counter_items(&out, &driver.counters())?;
            }
            Actuators::Python(_) => out.set_item("kind", "python")?,
        }
        out.set_item("driver_error", self.python_error())?;
        Ok(out)
    }
}

/// The report's `tracker` dict: `"kind"` and the driver's counters.
pub(crate) fn tracker_report<'py>(py: Python<'py>, stats: &TrackerStats) -> PyResult<Bound<'py, PyDict>> {
    let out = PyDict::new(py);
    out.set_item("kind", stats.kind())?;
    counter_items(&out, &stats.counters())?;
    Ok(out)
}

impl ActuatorIo for Actuators {
    fn read_state(&mut self, timeout_ns: u64) -> Result<ActuatorState, IoFault> {
        match self {
            Actuators::Driver(a) => a.read_state(timeout_ns),
            Actuators::Python(a) => a.read_state(timeout_ns),
        }
    }

    fn exchange(&mut self, command: &ActuatorCommand, timeout_ns: u64) -> Result<ActuatorState, IoFault> {
        match self {
            Actuators::Driver(a) => a.exchange(command, timeout_ns),
            Actuators::Python(a) => a.exchange(command, timeout_ns),
        }
    }
}

/// `no_initial_state`, with a Python driver's exception text when it raised.
pub(crate) fn no_initial_state(fault: IoFault, io: &Actuators) -> PyErr {
    let error = RuntimeError::NoInitialState(fault);
    match io.python_error() {
        Some(text) => refused("no_initial_state", format!("{error}; the driver raised: {text}")),
        None => runtime_error(&error),
    }
}

/// Six per-component values: a number for all six, or six numbers (x, y, z in SI lengths, α, β, γ
/// in SI angles).
fn six(f: &mut Fields<'_>, key: &'static str, default: [f64; 6]) -> PyResult<[f64; 6]> {
    match f.item(key)? {
        None => Ok(default),
        Some(v) => v.extract::<f64>().map(|value| [value; 6]).or_else(|_| {
            v.extract::<[f64; 6]>().map_err(|_| {
                invalid(format!("setpoint.{key}: expected a number or 6 numbers (x, y, z, α, β, γ)"))
            })
        }),
    }
}

/// `None` (the experiment's own setpoints) or the setpoint stream's dict (docs/cooperation.md):
/// `bind` (`"0.0.0.0:47200"`), the follower's limits — `max_velocity` (m/s, rad/s),
/// `max_acceleration` (m/s², rad/s²), `max_jerk` (m/s³, rad/s³), each a number or six;
/// `max_joint_speed_rad_s`, `horizon_s`, `stale_after_s`, `lost_after_s`, `relative_pose` (the
/// target is the streamed tool pose composed with it, m and rad) — and the receiver's
/// `max_latency_s`, `clock_jump_s`, `offset_window_s`, each over its default; the limits checked
/// here, before anything is opened.
pub(crate) fn setpoint_stream_config(
    object: Option<&Bound<'_, PyAny>>,
) -> PyResult<Option<(SetpointStreamConfig, FollowLimits)>> {
    let Some(object) = object.filter(|o| !o.is_none()) else {
        return Ok(None);
    };
    let mut f = Fields::new(object, "setpoint", invalid)?;
    let bind = f.string("bind")?.unwrap_or_else(|| "0.0.0.0:47200".into());
    let d = FollowLimits::default();
    let limits = FollowLimits {
        max_velocity: six(&mut f, "max_velocity", d.max_velocity)?,
        max_acceleration: six(&mut f, "max_acceleration", d.max_acceleration)?,
        max_jerk: six(&mut f, "max_jerk", d.max_jerk)?,
        max_joint_speed_rad_s: f.float_or("max_joint_speed_rad_s", d.max_joint_speed_rad_s)?,
        horizon_s: f.float_or("horizon_s", d.horizon_s)?,
        stale_after_s: f.float_or("stale_after_s", d.stale_after_s)?,
        lost_after_s: f.float_or("lost_after_s", d.lost_after_s)?,
        relative_pose: f.item("relative_pose")?.map(|v| v.extract::<[f64; 6]>()).transpose().map_err(
            |_| invalid("setpoint.relative_pose: expected 6 numbers (x, y, z m, α, β, γ rad)".into()),
        )?,
    };
    let t = SetpointStreamTiming::default();
    let timing = SetpointStreamTiming {
        max_latency_s: f.float_or("max_latency_s", t.max_latency_s)?,
        clock_jump_s: f.float_or("clock_jump_s", t.clock_jump_s)?,
        offset_window_s: f.float_or("offset_window_s", t.offset_window_s)?,
    };
    f.finish()?;
    if let Some((field, value, expected)) = limits.invalid() {
        return Err(invalid(format!("setpoint.{field}: {value} must be {expected}")));
    }
    Ok(Some((SetpointStreamConfig { bind, bounds: PoseBounds::DEFAULT, timing }, limits)))
}

/// The setpoint stream's report: the receiver's counts (docs/cooperation.md), its clock offset and
/// the follower's counts.
pub(crate) fn setpoint_report<'py>(
    py: Python<'py>,
    receiver: &SetpointStreamStats,
    follower: Option<&FollowCounts>,
) -> PyResult<Bound<'py, PyDict>> {
    let out = PyDict::new(py);
    counter_items(&out, &receiver.counters())?;
    out.set_item("clock_offset_ns", receiver.clock_offset_ns)?;
    let c = follower.copied().unwrap_or_default();
    let follower_counts = [
        ("accepted", c.accepted),
        ("unreachable", c.unreachable),
        ("too_fast", c.too_fast),
        ("held_ticks", c.held_ticks),
        ("extrapolated_ticks", c.extrapolated_ticks),
    ];
    for (name, count) in follower_counts {
        out.set_item(name, count)?;
    }
    Ok(out)
}

/// A relative run's items of the setpoint report: `relative_pose`, the last accepted `tool_pose`
/// and its `target_pose` (m and rad; None before any target was accepted).
pub(crate) fn relative_report_items(out: &Bound<'_, PyDict>, relative: &RelativeReport) -> PyResult<()> {
    out.set_item("relative_pose", relative.relative_pose.to_vec())?;
    out.set_item("tool_pose", relative.tool_pose.map(|p| p.to_vec()))?;
    out.set_item("target_pose", relative.target_pose.map(|p| p.to_vec()))
}
