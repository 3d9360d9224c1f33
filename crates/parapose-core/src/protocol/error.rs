//! Why a frame or a datagram was refused ([`ProtocolError`]).

use crate::metrics::AXIS_NAMES;

/// The name of pose component `index` (0-based: x, y, z, alpha, beta, gamma), `"?"` past 5.
fn axis(index: u8) -> &'static str {
    AXIS_NAMES.get(usize::from(index)).copied().unwrap_or("?")
}

/// Why an encoder refused a value or a decoder refused a frame or a datagram.
///
/// Plain data (`Copy`, no heap): the real-time loop can hold, count and log it without
/// allocating. [`ProtocolError::code`] is a stable machine-readable code (documented in
/// `docs/wire-formats.md`); the message says what is wrong and what to change. Component indices
/// are 0-based: `x, y, z, alpha, beta, gamma` for a pose, actuator 1–6 for actuator values.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error, strum::IntoStaticStr)]
#[strum(serialize_all = "snake_case")]
pub enum ProtocolError {
    /// ASCII frame: a byte where a newline belongs is something else (the fields are not
    /// 10 characters wide, or the frame was truncated or garbled).
    #[error(
        "ASCII frame: byte {offset} is 0x{found:02x}, expected a newline (each field is exactly 10 \
         characters then '\\n')"
    )]
    MissingNewline {
        /// Offset of the byte in the 77-byte frame.
        offset: u8,
        /// The byte found.
        found: u8,
    },
    /// ASCII frame: a field is not right-aligned fixed-point text (spaces, an optional sign,
    /// digits with exactly one decimal point).
    #[error(
        "ASCII frame: field {} is not fixed-point text (10 characters: spaces, optional sign, \
         digits with exactly one '.')",
        axis(*index)
    )]
    MalformedField {
        /// The pose component (0-based).
        index: u8,
    },
    /// A decoded pose component is outside the plausibility bounds.
    #[error(
        "{} = {value} ({unit}) is outside the plausible range [{min}, {max}]; widen the bounds \
         if the tracker really reports such values",
        axis(*index)
    )]
    ImplausibleField {
        /// The pose component (0-based).
        index: u8,
        /// The value, m or rad.
        value: f64,
        /// Lower bound, m or rad.
        min: f64,
        /// Upper bound, m or rad.
        max: f64,
        /// `"m"` or `"rad"`.
        unit: &'static str,
    },
    /// A value to encode, or a decoded datagram value, is NaN or infinite.
    #[error("value {index} (0-based) is NaN or infinite; only finite values cross the wire")]
    NonFinite {
        /// Component index (0-based).
        index: u8,
    },
    /// A value is too large for the 10-character ASCII field.
    #[error(
        "{} = {value} ({unit}) does not fit the 10-character ASCII field, whose range is [{min}, {max}]",
        axis(*index)
    )]
    Unrepresentable {
        /// The pose component (0-based).
        index: u8,
        /// The value, m or rad.
        value: f64,
        /// Smallest representable value, m or rad.
        min: f64,
        /// Largest representable value, m or rad.
        max: f64,
        /// `"m"` or `"rad"`.
        unit: &'static str,
    },
    /// Plausibility bounds that cannot be used (NaN, `min >= max`, angle bound `<= 0`).
    #[error("plausibility bound {name} is {value}; {expected}")]
    InvalidBounds {
        /// The bound (`"position_min_m"`, `"position_max_m"`, `"max_abs_angle_rad"`).
        name: &'static str,
        /// The value found (the first offending component).
        value: f64,
        /// What is accepted.
        expected: &'static str,
    },
    /// A datagram has the wrong size for its message (truncated, padded, or another message).
    #[error("datagram of {found} bytes; a {message} datagram is exactly {expected} bytes")]
    WrongLength {
        /// The message expected.
        message: &'static str,
        /// Its size, bytes.
        expected: u16,
        /// The size received, bytes.
        found: usize,
    },
    /// A datagram does not start with the magic of the message expected.
    #[error(
        "datagram starts with {found:02x?}, not the {message} magic {expected:02x?}; check which \
         port and message this sender uses"
    )]
    BadMagic {
        /// The message expected.
        message: &'static str,
        /// Its magic.
        expected: [u8; 4],
        /// The first four bytes received.
        found: [u8; 4],
    },
    /// A datagram of a protocol version this build does not speak.
    #[error("{message} datagram of version {found}; this build speaks version {supported} only")]
    UnsupportedVersion {
        /// The message expected.
        message: &'static str,
        /// The version byte received.
        found: u8,
        /// The version supported.
        supported: u8,
    },
    /// The length field of a datagram disagrees with the size of its message.
    #[error("{message} datagram declares {declared} bytes; it is exactly {expected} bytes")]
    DeclaredLength {
        /// The message expected.
        message: &'static str,
        /// The length field received.
        declared: u16,
        /// The size of the message.
        expected: u16,
    },
    /// The CRC-32 of a datagram does not match its content: it was corrupted on the way.
    #[error("{message} datagram: CRC-32 0x{received:08x} received, 0x{computed:08x} computed (corrupted)")]
    CrcMismatch {
        /// The message expected.
        message: &'static str,
        /// The CRC-32 field received.
        received: u32,
        /// The CRC-32 of the bytes received.
        computed: u32,
    },
    /// A pose datagram with a status byte this version does not define.
    #[error("pose datagram: status byte {found} is not 0 (ok), 1 (degraded) or 2 (lost)")]
    UnknownStatus {
        /// The status byte received.
        found: u8,
    },
    /// An actuator command with a mode byte this version does not define.
    #[error("actuator command: mode byte {found} is not 0 (voltage) or 1 (setpoint)")]
    UnknownMode {
        /// The mode byte received.
        found: u8,
    },
    /// An actuator state or a setpoint datagram with flag bits this version reserves.
    #[error("{message}: flags 0x{found:02x} set reserved bits (mask 0x{reserved:02x})")]
    ReservedFlags {
        /// The message (`"actuator state"`, `"setpoint"`).
        message: &'static str,
        /// The flags byte received.
        found: u8,
        /// The reserved bits.
        reserved: u8,
    },
}

impl ProtocolError {
    /// Stable machine-readable code of the error (snake case).
    pub fn code(&self) -> &'static str {
        self.into()
    }

    /// The component (0-based) the error is about, when it is about one.
    pub fn index(&self) -> Option<u8> {
        match self {
            ProtocolError::MalformedField { index }
            | ProtocolError::ImplausibleField { index, .. }
            | ProtocolError::NonFinite { index }
            | ProtocolError::Unrepresentable { index, .. } => Some(*index),
            _ => None,
        }
    }
}

/// Every code [`ProtocolError::code`] can return, for documentation and bindings.
pub const PROTOCOL_ERROR_CODES: [&str; 14] = [
    "missing_newline",
    "malformed_field",
    "implausible_field",
    "non_finite",
    "unrepresentable",
    "invalid_bounds",
    "wrong_length",
    "bad_magic",
    "unsupported_version",
    "declared_length",
    "crc_mismatch",
    "unknown_status",
    "unknown_mode",
    "reserved_flags",
];
