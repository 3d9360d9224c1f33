//! Qualisys Track Manager's real-time protocol, QTM RT 1.x (`docs/trackers-qtm.md`), little-endian
//! (QTM's port 22223): the packet framing ([`split_packet`]), the command strings the client
//! sends ([`encode_command`]), the text, event and data packets QTM answers with
//! ([`packet_text`], [`decode_event`], [`decode_data`]) and the rigid bodies' names from the
//! 6D parameters' XML (`six_dof_body_names`, in `qtm_xml.rs`). No I/O, no allocation, no panic
//! on any input; every refusal is a [`QtmError`] with a stable code.
//!
//! A packet is `size: u32` (bytes, header included), `type: u32` ([`QtmPacketType`]) and the
//! payload. A data packet's payload is `timestamp: u64` (µs, the capture time on QTM's clock),
//! `frame: u32`, `components: u32`, then each component `size: u32` (header included),
//! `type: u32` and its data. The 6D component (type 5, or 11 with a residual per body) is
//! `bodies: u32`, `2D drop rate: u16`, `2D out-of-sync rate: u16`, then per body `x, y, z: f32`
//! (mm) and the 3×3 rotation matrix as 9 `f32` in column order (the body's axes in QTM's
//! frame), then for type 11 `residual: f32`. A body QTM does not see is all NaN. Bodies take the
//! id of their 1-based position in the 6D parameters (the first body is id 1), as QTM's own
//! rigid-body list numbers them.

use nalgebra::{Matrix3, Rotation3, UnitQuaternion};

use super::mocap::{MocapBody, MocapFrame};

/// Length of a packet header (size, type), bytes.
pub const QTM_HEADER_LEN: usize = 8;
/// QTM's little-endian RT port (22222 is the legacy 1.0 port, 22224 big-endian).
pub const QTM_LITTLE_ENDIAN_PORT: u16 = 22223;
/// The command packet QTM greets a new client with.
pub const QTM_WELCOME: &str = "QTM RT Interface connected";
/// Component type of 6D data with the rotation matrix.
pub const QTM_COMPONENT_6D: u32 = 5;
/// Component type of 6D data with the rotation matrix and a residual per body.
pub const QTM_COMPONENT_6D_RESIDUAL: u32 = 11;
/// How far a rotation matrix may be from orthonormal (`max |RᵀR − I|`, f32 rounding is ~1e-7)
/// before the packet is refused.
pub const QTM_ROTATION_TOLERANCE: f64 = 1e-3;

/// Bytes of the data packet's own header (timestamp, frame, component count).
const DATA_HEADER_LEN: usize = 16;
/// Bytes of a component's header (size, type).
const COMPONENT_HEADER_LEN: usize = 8;
/// Bytes of the 6D component's own header (body count, the two rates).
const SIX_D_HEADER_LEN: usize = 8;
/// Bytes of one body: 3 + 9 f32.
const BODY_LEN: usize = 48;

/// What a packet is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, strum::IntoStaticStr, strum::FromRepr)]
#[strum(serialize_all = "snake_case")]
#[repr(u32)]
pub enum QtmPacketType {
    /// An error reply (text).
    Error = 0,
    /// A command, or the reply to one (text).
    Command = 1,
    /// XML (parameters).
    Xml = 2,
    /// A frame of data.
    Data = 3,
    /// Streaming with no measurement running (empty).
    NoMoreData = 4,
    /// A C3D file.
    C3dFile = 5,
    /// An event (one byte).
    Event = 6,
    /// A discovery reply.
    Discover = 7,
    /// A QTM file.
    QtmFile = 8,
    /// No packet.
    None = 9,
}

/// The events QTM sends (the payload byte).
#[derive(Clone, Copy, Debug, PartialEq, Eq, strum::IntoStaticStr, strum::FromRepr)]
#[strum(serialize_all = "snake_case")]
#[repr(u8)]
pub enum QtmEvent {
    /// A real-time measurement (or connection to the cameras) started: the 6D parameters may
    /// have changed.
    Connected = 1,
    /// The measurement's connection closed.
    ConnectionClosed = 2,
    /// A capture started.
    CaptureStarted = 3,
    /// A capture stopped.
    CaptureStopped = 4,
    /// Fetching finished (before 1.10).
    CaptureFetchingFinished = 5,
    /// Calibration started.
    CalibrationStarted = 6,
    /// Calibration stopped.
    CalibrationStopped = 7,
    /// Real time from a file started.
    RtFromFileStarted = 8,
    /// Real time from a file stopped.
    RtFromFileStopped = 9,
    /// Waiting for the trigger.
    WaitingForTrigger = 10,
    /// Camera settings changed.
    CameraSettingsChanged = 11,
    /// QTM is shutting down.
    QtmShuttingDown = 12,
    /// A capture was saved.
    CaptureSaved = 13,
    /// Reprocessing started.
    ReprocessingStarted = 14,
    /// Reprocessing stopped.
    ReprocessingStopped = 15,
    /// A trigger.
    Trigger = 16,
}

impl QtmEvent {
    /// Whether the stream's bodies may have changed or the stream ended: the client reads the
    /// parameters again (reconnects) after it.
    pub fn invalidates_bodies(self) -> bool {
        matches!(
            self,
            QtmEvent::Connected
                | QtmEvent::ConnectionClosed
                | QtmEvent::RtFromFileStarted
                | QtmEvent::RtFromFileStopped
                | QtmEvent::QtmShuttingDown
        )
    }
}

/// Why QTM RT bytes were refused.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error, strum::IntoStaticStr, strum::VariantNames)]
#[strum(serialize_all = "snake_case")]
pub enum QtmError {
    /// A header declares fewer bytes than the header itself.
    #[error("QTM RT: a packet declares {size} bytes, less than its 8-byte header (wrong port or byte order? QTM's little-endian port is 22223)")]
    PacketTooShort {
        /// The declared size.
        size: u32,
    },
    /// A header declares more bytes than the reader takes.
    #[error("QTM RT: a packet declares {size} bytes, more than the {max} this reader takes (wrong port or byte order? QTM's little-endian port is 22223)")]
    PacketTooLong {
        /// The declared size.
        size: u32,
        /// The reader's limit.
        max: usize,
    },
    /// A header's type is not a QTM RT packet type.
    #[error("QTM RT: packet type {packet_type} is not one of 0-9 (not a QTM RT stream?)")]
    UnknownPacketType {
        /// The type.
        packet_type: u32,
    },
    /// A data packet is shorter than its 16-byte header.
    #[error("QTM RT: a data packet of {len} bytes is shorter than its 16-byte header")]
    TruncatedData {
        /// Its length.
        len: usize,
    },
    /// A component's header or data runs past the end of the packet.
    #[error("QTM RT: component {index} runs past the end of the data packet")]
    TruncatedComponent {
        /// The component (0-based).
        index: u32,
    },
    /// A component declares fewer bytes than its own header.
    #[error("QTM RT: component {index} declares {size} bytes, less than its header")]
    ComponentTooShort {
        /// The component (0-based).
        index: u32,
        /// The declared size.
        size: u32,
    },
    /// The 6D component's size is not what its body count makes it.
    #[error("QTM RT: the 6D component has {size} bytes, not what {bodies} bodies make")]
    BodyCountMismatch {
        /// The component's size, bytes.
        size: u32,
        /// The body count it declares.
        bodies: u32,
    },
    /// Two 6D components in one packet.
    #[error("QTM RT: a data packet carries two 6D components")]
    #[strum(serialize = "duplicate_6d")]
    Duplicate6d,
    /// No 6D component (the stream was asked for 6D: this is not it).
    #[error("QTM RT: a data packet has no 6D component; stream with 'StreamFrames ... 6D'")]
    #[strum(serialize = "no_6d_component")]
    No6dComponent,
    /// Bytes after the last component.
    #[error("QTM RT: {extra} bytes after the data packet's last component")]
    TrailingBytes {
        /// How many.
        extra: usize,
    },
    /// The timestamp does not fit in u64 nanoseconds.
    #[error("QTM RT: timestamp {timestamp_us} µs is out of range")]
    TimestampRange {
        /// The timestamp, µs.
        timestamp_us: u64,
    },
    /// Some, not all, of a body's values are NaN (QTM sends all NaN for an untracked body).
    #[error("QTM RT: body {id} has NaN in some of its values but not all")]
    PartialNan {
        /// The body's id.
        id: i32,
    },
    /// A body's value is infinite.
    #[error("QTM RT: body {id} has an infinite value")]
    NonFinite {
        /// The body's id.
        id: i32,
    },
    /// A body's matrix is not a rotation (not orthonormal within [`QTM_ROTATION_TOLERANCE`],
    /// or a reflection).
    #[error("QTM RT: body {id}'s rotation matrix is not a rotation")]
    NotARotation {
        /// The body's id.
        id: i32,
    },
    /// An event packet is not one byte.
    #[error("QTM RT: an event packet has {len} bytes, not 1")]
    EventLength {
        /// Its length.
        len: usize,
    },
    /// An event byte QTM does not define.
    #[error("QTM RT: event {event} is not one of 1-16")]
    UnknownEvent {
        /// The byte.
        event: u8,
    },
    /// A text packet is not NUL-terminated UTF-8.
    #[error("QTM RT: a text packet is not NUL-terminated UTF-8")]
    NotText,
    /// The XML has no `<The_6D>` element.
    #[error("QTM RT: the parameters have no <The_6D> element (no 6DOF bodies defined in QTM's project?)")]
    #[strum(serialize = "no_6d_parameters")]
    No6dParameters,
    /// A command does not fit the caller's buffer.
    #[error("QTM RT: the command needs {needed} bytes, the buffer has {capacity}")]
    CommandTooLong {
        /// Bytes needed.
        needed: usize,
        /// Bytes available.
        capacity: usize,
    },
}

/// Every [`QtmError`] code, in declaration order.
pub const QTM_ERROR_CODES: &[&str] = <QtmError as strum::VariantNames>::VARIANTS;

impl QtmError {
    /// The stable code (`packet_too_short`, …, [`QTM_ERROR_CODES`]).
    pub fn code(&self) -> &'static str {
        self.into()
    }
}

/// One packet split off a byte stream.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct QtmPacket<'a> {
    /// Its type.
    pub packet_type: QtmPacketType,
    /// The bytes after the header.
    pub payload: &'a [u8],
}

fn u32_at(bytes: &[u8], at: usize) -> Option<u32> {
    let slice = bytes.get(at..at.checked_add(4)?)?;
    Some(u32::from_le_bytes([slice[0], slice[1], slice[2], slice[3]]))
}

fn u16_at(bytes: &[u8], at: usize) -> Option<u16> {
    let slice = bytes.get(at..at.checked_add(2)?)?;
    Some(u16::from_le_bytes([slice[0], slice[1]]))
}

fn f32_at(bytes: &[u8], at: usize) -> Option<f32> {
    u32_at(bytes, at).map(f32::from_bits)
}

/// The first packet of `stream` and the bytes it takes, or `None` while it is incomplete
/// (read more). A header that cannot start a packet (size below 8, an unknown type) is an
/// error: a TCP stream cannot be resynchronised after it. A packet longer than `max_len` is
/// [`QtmError::PacketTooLong`], with its size: a reader may skip it.
pub fn split_packet(stream: &[u8], max_len: usize) -> Result<Option<(QtmPacket<'_>, usize)>, QtmError> {
    let (Some(size), Some(packet_type)) = (u32_at(stream, 0), u32_at(stream, 4)) else {
        return Ok(None);
    };
    let len = size as usize;
    if len < QTM_HEADER_LEN {
        return Err(QtmError::PacketTooShort { size });
    }
    let packet_type =
        QtmPacketType::from_repr(packet_type).ok_or(QtmError::UnknownPacketType { packet_type })?;
    if len > max_len {
        return Err(QtmError::PacketTooLong { size, max: max_len });
    }
    Ok(stream.get(QTM_HEADER_LEN..len).map(|payload| (QtmPacket { packet_type, payload }, len)))
}

/// Writes the command packet of `text` (header, text, NUL) into `out`; its length.
pub fn encode_command(text: &str, out: &mut [u8]) -> Result<usize, QtmError> {
    let needed = QTM_HEADER_LEN + text.len() + 1;
    let capacity = out.len();
    let (Some(packet), Ok(size)) = (out.get_mut(..needed), u32::try_from(needed)) else {
        return Err(QtmError::CommandTooLong { needed, capacity });
    };
    packet[..4].copy_from_slice(&size.to_le_bytes());
    packet[4..8].copy_from_slice(&(QtmPacketType::Command as u32).to_le_bytes());
    packet[QTM_HEADER_LEN..needed - 1].copy_from_slice(text.as_bytes());
    packet[needed - 1] = 0;
    Ok(needed)
}

/// The text of a command, error or XML packet's payload (without its NUL).
pub fn packet_text(payload: &[u8]) -> Result<&str, QtmError> {
    match payload.split_last() {
        Some((0, text)) => std::str::from_utf8(text).map_err(|_| QtmError::NotText),
        _ => Err(QtmError::NotText),
    }
}

/// The event of an event packet's payload.
pub fn decode_event(payload: &[u8]) -> Result<QtmEvent, QtmError> {
    match payload {
        [event] => QtmEvent::from_repr(*event).ok_or(QtmError::UnknownEvent { event: *event }),
        _ => Err(QtmError::EventLength { len: payload.len() }),
    }
}

/// What a data packet says beside its bodies.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct QtmDataInfo {
    /// QTM's 2D drop rate (frames per thousand the cameras dropped).
    pub drop_rate_2d: u16,
    /// QTM's 2D out-of-sync rate (per thousand).
    pub out_of_sync_rate_2d: u16,
    /// Components other than 6D (skipped).
    pub skipped_components: u32,
}

/// Decodes a data packet's payload into `frame` (cleared first): its frame number, capture
/// time (µs → ns, QTM's clock) and 6D bodies (mm → m, the rotation matrix → a unit
/// quaternion; an all-NaN body is untracked). On an error `frame` holds no bodies.
pub fn decode_data(payload: &[u8], frame: &mut MocapFrame) -> Result<QtmDataInfo, QtmError> {
    frame.clear();
    let decoded = decode_data_into(payload, frame);
    if decoded.is_err() {
        frame.clear();
    }
    decoded
}

fn decode_data_into(payload: &[u8], frame: &mut MocapFrame) -> Result<QtmDataInfo, QtmError> {
    let truncated = QtmError::TruncatedData { len: payload.len() };
    let (Some(low), Some(high), Some(frame_number), Some(components)) =
        (u32_at(payload, 0), u32_at(payload, 4), u32_at(payload, 8), u32_at(payload, 12))
    else {
        return Err(truncated);
    };
    let timestamp_us = u64::from(high) << 32 | u64::from(low);
    let capture_ns = timestamp_us.checked_mul(1000).ok_or(QtmError::TimestampRange { timestamp_us })?;
    frame.frame_number = u64::from(frame_number);
    frame.capture_ns = Some(capture_ns);
    let mut info = QtmDataInfo::default();
    let mut found_6d = false;
    let mut at = DATA_HEADER_LEN;
    for index in 0..components {
        let (Some(size), Some(component_type)) = (u32_at(payload, at), u32_at(payload, at + 4)) else {
            return Err(QtmError::TruncatedComponent { index });
        };
        if (size as usize) < COMPONENT_HEADER_LEN {
            return Err(QtmError::ComponentTooShort { index, size });
        }
        let end = at.saturating_add(size as usize);
        let Some(component) = payload.get(at + COMPONENT_HEADER_LEN..end) else {
            return Err(QtmError::TruncatedComponent { index });
        };
        match component_type {
            QTM_COMPONENT_6D | QTM_COMPONENT_6D_RESIDUAL => {
                if found_6d {
                    return Err(QtmError::Duplicate6d);
                }
                found_6d = true;
                let stride = if component_type == QTM_COMPONENT_6D { BODY_LEN } else { BODY_LEN + 4 };
                decode_6d(component, size, stride, frame, &mut info)?;
            }
            _ => info.skipped_components = info.skipped_components.saturating_add(1),
        }
        at = end;
    }
    if at < payload.len() {
        return Err(QtmError::TrailingBytes { extra: payload.len() - at });
    }
    if !found_6d {
        return Err(QtmError::No6dComponent);
    }
    Ok(info)
}

/// The 6D component's data (after its 8-byte header), bodies of `stride` bytes.
fn decode_6d(
    data: &[u8],
    size: u32,
    stride: usize,
    frame: &mut MocapFrame,
    info: &mut QtmDataInfo,
) -> Result<(), QtmError> {
    let (Some(bodies), Some(drop_rate), Some(out_of_sync)) =
        (u32_at(data, 0), u16_at(data, 4), u16_at(data, 6))
    else {
        return Err(QtmError::BodyCountMismatch { size, bodies: 0 });
    };
    let expected = (bodies as usize).checked_mul(stride).and_then(|b| b.checked_add(SIX_D_HEADER_LEN));
    if expected != Some(data.len()) {
        return Err(QtmError::BodyCountMismatch { size, bodies });
    }
    info.drop_rate_2d = drop_rate;
    info.out_of_sync_rate_2d = out_of_sync;
    for (index, body) in data[SIX_D_HEADER_LEN..].chunks_exact(stride).enumerate() {
        // Ids are 1-based; a count past i32 cannot fit a packet (u32 size / 48 bytes).
        let id = i32::try_from(index + 1).unwrap_or(i32::MAX);
        frame.push(decode_body(id, body)?);
    }
    Ok(())
}

/// One body: `x, y, z` (mm) and the column-ordered rotation matrix.
fn decode_body(id: i32, body: &[u8]) -> Result<MocapBody, QtmError> {
    let mut values = [0.0f64; 12];
    for (i, value) in values.iter_mut().enumerate() {
        *value = f64::from(f32_at(body, 4 * i).unwrap_or(f32::NAN));
    }
    let nans = values.iter().filter(|v| v.is_nan()).count();
    if nans == values.len() {
        return Ok(MocapBody { id, ..MocapBody::UNTRACKED });
    }
    if nans > 0 {
        return Err(QtmError::PartialNan { id });
    }
    if values.iter().any(|v| v.is_infinite()) {
        return Err(QtmError::NonFinite { id });
    }
    let rotation = Matrix3::from_column_slice(&values[3..]);
    let deviation = (rotation.transpose() * rotation - Matrix3::identity()).abs().max();
    if deviation > QTM_ROTATION_TOLERANCE || rotation.determinant() <= 0.0 {
        return Err(QtmError::NotARotation { id });
    }
    // From f32 values the quaternion's norm is off by ~1e-8: normalised here, once.
    let q = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(rotation));
    let q = UnitQuaternion::new_normalize(q.into_inner());
    Ok(MocapBody {
        id,
        position_m: [values[0] / 1000.0, values[1] / 1000.0, values[2] / 1000.0],
        quaternion_wxyz: [q.w, q.i, q.j, q.k],
        tracked: true,
    })
}

#[cfg(test)]
#[path = "qtm_tests.rs"]
mod tests;
