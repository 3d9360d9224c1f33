//! The wire-format codecs of `parapose-core` for Python: the ASCII tracker frame's encoder and
//! streaming decoder, and the binary pose, actuator and setpoint datagrams.
//!
//! Values cross in SI (m, rad, V), as `[f64; 6]` sequences; enumerations as their wire bytes
//! (tracker status 0 ok / 1 degraded / 2 lost, command mode 0 voltage / 1 setpoint, state flags
//! bits). Plausibility bounds cross as `(position_min_m, position_max_m, max_abs_angle_rad)`.
//! Every refusal is a [`ProtocolError`] whose `args` are `(code, component index or None,
//! message)`; `parapose.protocol` names everything and raises the typed Python error.

use numpy::PyArray2;
use parapose_core::protocol::{
    self as core, ActuatorCommand, ActuatorState, AngleUnit, CommandMode, CtrackDecoder, CtrackEncoder,
    CtrackFormat, PoseBounds, PoseDatagram, SetpointDatagram, StateFlags, TrackerStatus,
};
use pyo3::create_exception;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict};

use crate::convert::rows_to_array;

create_exception!(
    _core,
    ProtocolError,
    PyValueError,
    "A value, frame or datagram was refused by a codec. args: (code, component index (0-based) or \
     None, message)."
);

/// The Python exception of a core [`core::ProtocolError`].
pub fn protocol_error(error: &core::ProtocolError) -> PyErr {
    ProtocolError::new_err((error.code(), error.index(), error.to_string()))
}

/// Plausibility bounds as they cross the boundary.
type BoundsTuple = ([f64; 3], [f64; 3], f64);

fn format_of(angle_unit: &str) -> PyResult<CtrackFormat> {
    let angle_unit = match angle_unit {
        "rad" => AngleUnit::Rad,
        "deg" => AngleUnit::Deg,
        other => {
            return Err(ProtocolError::new_err((
                "invalid_unit",
                None::<u8>,
                format!("angle unit {other:?} is not \"rad\" or \"deg\""),
            )))
        }
    };
    Ok(CtrackFormat { angle_unit })
}

fn unit_name(format: CtrackFormat) -> &'static str {
    match format.angle_unit {
        AngleUnit::Rad => "rad",
        AngleUnit::Deg => "deg",
    }
}

fn bounds_of(bounds: Option<BoundsTuple>) -> PyResult<PoseBounds> {
    let Some((position_min_m, position_max_m, max_abs_angle_rad)) = bounds else {
        return Ok(PoseBounds::DEFAULT);
    };
    PoseBounds { position_min_m, position_max_m, max_abs_angle_rad }
        .validate()
        .map_err(|e| protocol_error(&e))
}

fn bounds_tuple(bounds: PoseBounds) -> BoundsTuple {
    (bounds.position_min_m, bounds.position_max_m, bounds.max_abs_angle_rad)
}

/// Writes poses as 77-byte ASCII frames.
#[pyclass(module = "parapose._core", name = "CtrackEncoder", frozen)]
pub struct PyCtrackEncoder {
    encoder: CtrackEncoder,
}

#[pymethods]
impl PyCtrackEncoder {
    #[new]
    #[pyo3(signature = (angle_unit = "rad"))]
    fn new(angle_unit: &str) -> PyResult<Self> {
        Ok(Self { encoder: CtrackEncoder::new(format_of(angle_unit)?) })
    }

    /// `"rad"` or `"deg"`.
    #[getter]
    fn angle_unit(&self) -> &'static str {
        unit_name(self.encoder.format())
    }

    /// The frame of `pose` (m, rad).
    fn encode<'py>(&self, py: Python<'py>, pose: [f64; 6]) -> PyResult<Bound<'py, PyBytes>> {
        let mut frame = [0u8; core::CTRACK_FRAME_LEN];
        self.encoder.encode(&pose, &mut frame).map_err(|e| protocol_error(&e))?;
        Ok(PyBytes::new(py, &frame))
    }
}

/// A streaming decoder of ASCII frames.
#[pyclass(module = "parapose._core", name = "CtrackDecoder")]
pub struct PyCtrackDecoder {
    decoder: CtrackDecoder,
}

#[pymethods]
impl PyCtrackDecoder {
    #[new]
    #[pyo3(signature = (angle_unit = "rad", bounds = None))]
    fn new(angle_unit: &str, bounds: Option<BoundsTuple>) -> PyResult<Self> {
        let decoder =
            CtrackDecoder::new(format_of(angle_unit)?, bounds_of(bounds)?).map_err(|e| protocol_error(&e))?;
        Ok(Self { decoder })
    }

    /// `"rad"` or `"deg"`.
    #[getter]
    fn angle_unit(&self) -> &'static str {
        unit_name(self.decoder.format())
    }

    /// The plausibility bounds.
    #[getter]
    fn bounds(&self) -> BoundsTuple {
        bounds_tuple(self.decoder.bounds())
    }

    /// The poses (m, rad) of the frames `data` completes, shape `(N, 6)`.
    fn feed<'py>(&mut self, py: Python<'py>, data: &[u8]) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let mut poses = Vec::new();
        self.decoder.feed(data, |pose| poses.push(pose));
        rows_to_array(py, poses)
    }

    /// `(frames, dropped_bytes, rejected_frames, resyncs)`.
    #[getter]
    fn stats(&self) -> (u64, u64, u64, u64) {
        let stats = self.decoder.stats();
        (stats.frames, stats.dropped_bytes, stats.rejected_frames, stats.resyncs)
    }

    /// Bytes held: a partial header or frame.
    #[getter]
    fn buffered(&self) -> usize {
        self.decoder.buffered()
    }

    /// `(code, index or None, message)` of the last refused frame, or `None`.
    #[getter]
    fn last_error(&self) -> Option<(&'static str, Option<u8>, String)> {
        self.decoder.last_error().map(|e| (e.code(), e.index(), e.to_string()))
    }

    /// Forgets the buffered bytes (counted as dropped).
    fn clear(&mut self) {
        self.decoder.clear();
    }
}

/// A pose datagram of `(sequence, capture_time_ns, status byte, pose m/rad)`.
#[pyfunction]
pub fn encode_pose_datagram<'py>(
    py: Python<'py>,
    sequence: u64,
    capture_time_ns: u64,
    status: u8,
    pose: [f64; 6],
) -> PyResult<Bound<'py, PyBytes>> {
    let status = TrackerStatus::from_byte(status).map_err(|e| protocol_error(&e))?;
    let mut out = [0u8; core::POSE_DATAGRAM_LEN];
    PoseDatagram { sequence, capture_time_ns, status, pose }
        .encode(&mut out)
        .map_err(|e| protocol_error(&e))?;
    Ok(PyBytes::new(py, &out))
}

/// `(sequence, capture_time_ns, status byte, pose)` of a pose datagram checked against `bounds`.
#[pyfunction]
#[pyo3(signature = (data, bounds = None))]
pub fn decode_pose_datagram(data: &[u8], bounds: Option<BoundsTuple>) -> PyResult<(u64, u64, u8, [f64; 6])> {
    let datagram = PoseDatagram::decode(data, &bounds_of(bounds)?).map_err(|e| protocol_error(&e))?;
    Ok((datagram.sequence, datagram.capture_time_ns, datagram.status as u8, datagram.pose))
}

/// An actuator command datagram of `(sequence, mode byte, values V or rad)`.
#[pyfunction]
pub fn encode_actuator_command<'py>(
    py: Python<'py>,
    sequence: u64,
    mode: u8,
    values: [f64; 6],
) -> PyResult<Bound<'py, PyBytes>> {
    let mode = CommandMode::from_byte(mode).map_err(|e| protocol_error(&e))?;
    let mut out = [0u8; core::ACTUATOR_COMMAND_LEN];
    ActuatorCommand { sequence, mode, values }.encode(&mut out).map_err(|e| protocol_error(&e))?;
    Ok(PyBytes::new(py, &out))
}

/// `(sequence, mode byte, values)` of an actuator command datagram.
#[pyfunction]
pub fn decode_actuator_command(data: &[u8]) -> PyResult<(u64, u8, [f64; 6])> {
    let command = ActuatorCommand::decode(data).map_err(|e| protocol_error(&e))?;
    Ok((command.sequence, command.mode as u8, command.values))
}

/// An actuator state datagram of `(sequence, joint angles rad, flags byte)`.
#[pyfunction]
pub fn encode_actuator_state<'py>(
    py: Python<'py>,
    sequence: u64,
    joint_angles: [f64; 6],
    flags: u8,
) -> PyResult<Bound<'py, PyBytes>> {
    let flags = StateFlags::from_bits(flags).map_err(|e| protocol_error(&e))?;
    let mut out = [0u8; core::ACTUATOR_STATE_LEN];
    ActuatorState { sequence, joint_angles_rad: joint_angles, flags }
        .encode(&mut out)
        .map_err(|e| protocol_error(&e))?;
    Ok(PyBytes::new(py, &out))
}

/// `(sequence, joint angles, flags byte)` of an actuator state datagram.
#[pyfunction]
pub fn decode_actuator_state(data: &[u8]) -> PyResult<(u64, [f64; 6], u8)> {
    let state = ActuatorState::decode(data).map_err(|e| protocol_error(&e))?;
    Ok((state.sequence, state.joint_angles_rad, state.flags.bits()))
}

/// A setpoint datagram of `(sequence, sender_time_ns, pose m/rad, velocity m/s rad/s or None)`.
#[pyfunction]
pub fn encode_setpoint_datagram<'py>(
    py: Python<'py>,
    sequence: u64,
    sender_time_ns: u64,
    pose: [f64; 6],
    velocity: Option<[f64; 6]>,
) -> PyResult<Bound<'py, PyBytes>> {
    let mut out = [0u8; core::SETPOINT_DATAGRAM_LEN];
    SetpointDatagram::new(sequence, sender_time_ns, pose, velocity)
        .encode(&mut out)
        .map_err(|e| protocol_error(&e))?;
    Ok(PyBytes::new(py, &out))
}

/// A setpoint datagram as it crosses: `(sequence, sender_time_ns, pose, velocity or None)`.
type SetpointTuple = (u64, u64, [f64; 6], Option<[f64; 6]>);

/// `(sequence, sender_time_ns, pose, velocity or None)` of a setpoint datagram checked against
/// `bounds`.
#[pyfunction]
#[pyo3(signature = (data, bounds = None))]
pub fn decode_setpoint_datagram(data: &[u8], bounds: Option<BoundsTuple>) -> PyResult<SetpointTuple> {
    let datagram = SetpointDatagram::decode(data, &bounds_of(bounds)?).map_err(|e| protocol_error(&e))?;
    Ok((datagram.sequence, datagram.sender_time_ns, datagram.pose, datagram.velocity()))
}

/// The formats' constants: sizes, magics, version, default bounds, quantisation steps, flag bits.
#[pyfunction]
pub fn protocol_constants(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    let out = PyDict::new(py);
    out.set_item("ctrack_frame_len", core::CTRACK_FRAME_LEN)?;
    out.set_item("ctrack_header", PyBytes::new(py, &core::CTRACK_HEADER))?;
    out.set_item("ctrack_field_width", core::CTRACK_FIELD_WIDTH)?;
    for (name, unit) in [("rad", AngleUnit::Rad), ("deg", AngleUnit::Deg)] {
        let format = CtrackFormat { angle_unit: unit };
        let steps: Vec<f64> = (0..6).map(|i| format.step_si(i)).collect();
        out.set_item(format!("ctrack_step_si_{name}"), steps)?;
    }
    out.set_item("datagram_version", core::DATAGRAM_VERSION)?;
    out.set_item("pose_datagram_len", core::POSE_DATAGRAM_LEN)?;
    out.set_item("pose_datagram_magic", PyBytes::new(py, &core::POSE_DATAGRAM_MAGIC))?;
    out.set_item("actuator_command_len", core::ACTUATOR_COMMAND_LEN)?;
    out.set_item("actuator_command_magic", PyBytes::new(py, &core::ACTUATOR_COMMAND_MAGIC))?;
    out.set_item("actuator_state_len", core::ACTUATOR_STATE_LEN)?;
    out.set_item("actuator_state_magic", PyBytes::new(py, &core::ACTUATOR_STATE_MAGIC))?;
    out.set_item("setpoint_datagram_len", core::SETPOINT_DATAGRAM_LEN)?;
    out.set_item("setpoint_datagram_magic", PyBytes::new(py, &core::SETPOINT_DATAGRAM_MAGIC))?;
    out.set_item("setpoint_flag_velocity", core::SETPOINT_FLAG_VELOCITY)?;
    out.set_item("default_bounds", bounds_tuple(PoseBounds::DEFAULT))?;
    out.set_item("flag_fault", StateFlags::FAULT.bits())?;
    out.set_item("flag_at_limit", StateFlags::AT_LIMIT.bits())?;
    out.set_item("flag_stopped", StateFlags::STOPPED.bits())?;
    out.set_item("error_codes", core::PROTOCOL_ERROR_CODES.to_vec())?;
    Ok(out)
}

/// Adds the codecs to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("ProtocolError", py.get_type::<ProtocolError>())?;
    m.add_class::<PyCtrackEncoder>()?;
    m.add_class::<PyCtrackDecoder>()?;
    m.add_function(wrap_pyfunction!(encode_pose_datagram, m)?)?;
    m.add_function(wrap_pyfunction!(decode_pose_datagram, m)?)?;
    m.add_function(wrap_pyfunction!(encode_actuator_command, m)?)?;
    m.add_function(wrap_pyfunction!(decode_actuator_command, m)?)?;
    m.add_function(wrap_pyfunction!(encode_actuator_state, m)?)?;
    m.add_function(wrap_pyfunction!(decode_actuator_state, m)?)?;
    m.add_function(wrap_pyfunction!(encode_setpoint_datagram, m)?)?;
    m.add_function(wrap_pyfunction!(decode_setpoint_datagram, m)?)?;
    m.add_function(wrap_pyfunction!(protocol_constants, m)?)?;
    Ok(())
}
