//! The binary datagrams' targets: one [`DatagramTarget`] per message (pose, actuator command,
//! actuator state, setpoint) and the [`EnvelopeTarget`], every input given to all four decoders.
//!
//! An input is a valid encoding of a random message (edge values among its fields) or garbage,
//! then up to four mutations: byte-level ones, a header field (magic, version, message byte,
//! length) or the CRC-32 set to an edge value, a value set to a NaN, an infinity or a huge number; then, half
//! of the time, the CRC recomputed so that the checks behind it are reached. The decoder's
//! answer must be the [`expected`] one, written from the byte tables of `docs/wire-formats.md`
//! (the same error, fields included); an accepted datagram must re-encode to the same bytes and
//! hold finite values only, a pose within the bounds unless its status is "lost".

use std::fmt::Debug;
use std::marker::PhantomData;

use arbitrary::{Result, Unstructured};
use parapose_core::protocol::{
    ActuatorCommand, ActuatorState, CommandMode, PoseBounds, PoseDatagram, ProtocolError, SetpointDatagram,
    StateFlags, TrackerStatus, ACTUATOR_COMMAND_LEN, ACTUATOR_COMMAND_MAGIC, ACTUATOR_STATE_LEN,
    ACTUATOR_STATE_MAGIC, DATAGRAM_CRC_LEN, DATAGRAM_HEADER_LEN, DATAGRAM_VERSION, POSE_DATAGRAM_LEN,
    POSE_DATAGRAM_MAGIC, SETPOINT_DATAGRAM_LEN, SETPOINT_DATAGRAM_MAGIC,
};

use super::mutate::{f64_value, garbage, mutate_bytes, FINITE_EDGES, NON_FINITE_BITS};
use super::{counted, ensure, FuzzTarget, Tally, Violation};

/// The bounds the pose datagram is decoded with.
const BOUNDS: PoseBounds = PoseBounds::DEFAULT;

/// One binary message: its layout, its codec, and the rule of its message byte.
pub trait Datagram: Copy + Debug + PartialEq {
    /// Target name (`"pose_datagram"`).
    const TARGET: &'static str;
    /// Name in the decoder's errors (`"pose"`).
    const MESSAGE: &'static str;
    /// The four magic bytes.
    const MAGIC: [u8; 4];
    /// Total length, bytes.
    const LEN: usize;
    /// Offset of the f64 values.
    const VALUES_AT: usize;
    /// How many f64 values follow `VALUES_AT` (the first six are the pose or the actuators').
    const VALUE_COUNT: usize = 6;

    /// A message with finite values, edge values among them.
    fn arbitrary(u: &mut Unstructured<'_>) -> Result<Self>;
    /// The message's bytes.
    fn encode(&self) -> std::result::Result<Vec<u8>, ProtocolError>;
    /// The decoder under test.
    fn decode(bytes: &[u8]) -> std::result::Result<Self, ProtocolError>;
    /// The refusal of message byte `byte` (offset 5), if it is refused.
    fn message_byte_error(byte: u8) -> Option<ProtocolError>;
    /// Whether the values are checked against the bounds when the message byte is `byte`.
    fn bounded(byte: u8) -> bool;
    /// The values, `VALUE_COUNT` of them.
    fn values(&self) -> Vec<f64>;
}

/// Six values for a message: plausible ones of magnitude up to `plausible`, edge values, and
/// (refused by the encoder, which is checked) non-finite ones replaced by zero.
fn six_values(u: &mut Unstructured<'_>, plausible: f64) -> Result<[f64; 6]> {
    let mut values = [0.0; 6];
    for value in &mut values {
        let drawn = f64_value(u, plausible)?;
        *value = if drawn.is_finite() { drawn } else { 0.0 };
    }
    Ok(values)
}

impl Datagram for PoseDatagram {
    const TARGET: &'static str = "pose_datagram";
    const MESSAGE: &'static str = "pose";
    const MAGIC: [u8; 4] = POSE_DATAGRAM_MAGIC;
    const LEN: usize = POSE_DATAGRAM_LEN;
    const VALUES_AT: usize = 24;

    fn arbitrary(u: &mut Unstructured<'_>) -> Result<Self> {
        let status = *u.choose(&[TrackerStatus::Ok, TrackerStatus::Degraded, TrackerStatus::Lost])?;
        Ok(Self {
            sequence: u.arbitrary()?,
            capture_time_ns: u.arbitrary()?,
            status,
            pose: six_values(u, 3.0)?,
        })
    }
    fn encode(&self) -> std::result::Result<Vec<u8>, ProtocolError> {
        let mut out = [0u8; POSE_DATAGRAM_LEN];
        PoseDatagram::encode(self, &mut out).map(|()| out.to_vec())
    }
    fn decode(bytes: &[u8]) -> std::result::Result<Self, ProtocolError> {
        PoseDatagram::decode(bytes, &BOUNDS)
    }
    fn message_byte_error(byte: u8) -> Option<ProtocolError> {
        (byte > 2).then_some(ProtocolError::UnknownStatus { found: byte })
    }
    fn bounded(byte: u8) -> bool {
        byte != 2
    }
    fn values(&self) -> Vec<f64> {
        self.pose.to_vec()
    }
}

impl Datagram for ActuatorCommand {
    const TARGET: &'static str = "actuator_command";
    const MESSAGE: &'static str = "actuator command";
    const MAGIC: [u8; 4] = ACTUATOR_COMMAND_MAGIC;
    const LEN: usize = ACTUATOR_COMMAND_LEN;
    const VALUES_AT: usize = 16;

    fn arbitrary(u: &mut Unstructured<'_>) -> Result<Self> {
        let mode = *u.choose(&[CommandMode::Voltage, CommandMode::Setpoint])?;
        Ok(Self { sequence: u.arbitrary()?, mode, values: six_values(u, 24.0)? })
    }
    fn encode(&self) -> std::result::Result<Vec<u8>, ProtocolError> {
        let mut out = [0u8; ACTUATOR_COMMAND_LEN];
        ActuatorCommand::encode(self, &mut out).map(|()| out.to_vec())
    }
    fn decode(bytes: &[u8]) -> std::result::Result<Self, ProtocolError> {
        ActuatorCommand::decode(bytes)
    }
    fn message_byte_error(byte: u8) -> Option<ProtocolError> {
        (byte > 1).then_some(ProtocolError::UnknownMode { found: byte })
    }
    fn bounded(_: u8) -> bool {
        false
    }
    fn values(&self) -> Vec<f64> {
        self.values.to_vec()
    }
}

impl Datagram for ActuatorState {
    const TARGET: &'static str = "actuator_state";
    const MESSAGE: &'static str = "actuator state";
    const MAGIC: [u8; 4] = ACTUATOR_STATE_MAGIC;
    const LEN: usize = ACTUATOR_STATE_LEN;
    const VALUES_AT: usize = 16;

    fn arbitrary(u: &mut Unstructured<'_>) -> Result<Self> {
        let flags = StateFlags::from_bits(u.int_in_range(0..=StateFlags::DEFINED)?)
            .expect("bits within DEFINED are valid flags");
        Ok(Self { sequence: u.arbitrary()?, joint_angles_rad: six_values(u, 1.5)?, flags })
    }
    fn encode(&self) -> std::result::Result<Vec<u8>, ProtocolError> {
        let mut out = [0u8; ACTUATOR_STATE_LEN];
        ActuatorState::encode(self, &mut out).map(|()| out.to_vec())
    }
    fn decode(bytes: &[u8]) -> std::result::Result<Self, ProtocolError> {
        ActuatorState::decode(bytes)
    }
    fn message_byte_error(byte: u8) -> Option<ProtocolError> {
        (byte & 0b1111_1000 != 0).then_some(ProtocolError::ReservedFlags {
            message: "actuator state",
            found: byte,
            reserved: 0b1111_1000,
        })
    }
    fn bounded(_: u8) -> bool {
        false
    }
    fn values(&self) -> Vec<f64> {
        self.joint_angles_rad.to_vec()
    }
}

impl Datagram for SetpointDatagram {
    const TARGET: &'static str = "setpoint_datagram";
    const MESSAGE: &'static str = "setpoint";
    const MAGIC: [u8; 4] = SETPOINT_DATAGRAM_MAGIC;
    const LEN: usize = SETPOINT_DATAGRAM_LEN;
    const VALUES_AT: usize = 24;
    const VALUE_COUNT: usize = 12;

    fn arbitrary(u: &mut Unstructured<'_>) -> Result<Self> {
        let (sequence, sender_time_ns) = (u.arbitrary()?, u.arbitrary()?);
        let pose = six_values(u, 3.0)?;
        let velocity = if u.arbitrary()? { Some(six_values(u, 1.0)?) } else { None };
        Ok(Self::new(sequence, sender_time_ns, pose, velocity))
    }
    fn encode(&self) -> std::result::Result<Vec<u8>, ProtocolError> {
        let mut out = [0u8; SETPOINT_DATAGRAM_LEN];
        SetpointDatagram::encode(self, &mut out).map(|()| out.to_vec())
    }
    fn decode(bytes: &[u8]) -> std::result::Result<Self, ProtocolError> {
        SetpointDatagram::decode(bytes, &BOUNDS)
    }
    fn message_byte_error(byte: u8) -> Option<ProtocolError> {
        (byte & 0b1111_1110 != 0).then_some(ProtocolError::ReservedFlags {
            message: "setpoint",
            found: byte,
            reserved: 0b1111_1110,
        })
    }
    fn bounded(_: u8) -> bool {
        true
    }
    fn values(&self) -> Vec<f64> {
        self.pose.iter().chain(&self.velocity).copied().collect()
    }
}

/// The decoder's answer as the byte tables say, checks in the documented order: size of a
/// header, magic, version, length field, size, CRC-32, message byte, values finite, bounds.
pub fn expected<D: Datagram>(bytes: &[u8]) -> std::result::Result<(), ProtocolError> {
    let (message, len) = (D::MESSAGE, D::LEN);
    let wrong_length = ProtocolError::WrongLength { message, expected: len as u16, found: bytes.len() };
    if bytes.len() < DATAGRAM_HEADER_LEN {
        return Err(wrong_length);
    }
    let found = [bytes[0], bytes[1], bytes[2], bytes[3]];
    if found != D::MAGIC {
        return Err(ProtocolError::BadMagic { message, expected: D::MAGIC, found });
    }
    if bytes[4] != 1 {
        return Err(ProtocolError::UnsupportedVersion { message, found: bytes[4], supported: 1 });
    }
    let declared = u16::from(bytes[6]) | u16::from(bytes[7]) << 8;
    if usize::from(declared) != len {
        return Err(ProtocolError::DeclaredLength { message, declared, expected: len as u16 });
    }
    if bytes.len() != len {
        return Err(wrong_length);
    }
    let crc_at = len - 4;
    let received = u32::from_le_bytes(bytes[crc_at..].try_into().expect("4 bytes"));
    let computed = crc32fast::hash(&bytes[..crc_at]);
    if received != computed {
        return Err(ProtocolError::CrcMismatch { message, received, computed });
    }
    if let Some(error) = D::message_byte_error(bytes[5]) {
        return Err(error);
    }
    let values = values_at(bytes, D::VALUES_AT, D::VALUE_COUNT);
    if let Some(index) = values.iter().position(|value| !value.is_finite()) {
        return Err(ProtocolError::NonFinite { index: index as u8 });
    }
    if D::bounded(bytes[5]) {
        for (index, &value) in values.iter().enumerate().take(6) {
            let (min, max, unit) = if index < 3 {
                (BOUNDS.position_min_m[index], BOUNDS.position_max_m[index], "m")
            } else {
                (-BOUNDS.max_abs_angle_rad, BOUNDS.max_abs_angle_rad, "rad")
            };
            if value < min || value > max {
                return Err(ProtocolError::ImplausibleField { index: index as u8, value, min, max, unit });
            }
        }
    }
    Ok(())
}

/// The `count` little-endian f64 at `offset`.
fn values_at(bytes: &[u8], offset: usize, count: usize) -> Vec<f64> {
    (0..count)
        .map(|index| {
            let at = offset + 8 * index;
            f64::from_le_bytes(bytes[at..at + 8].try_into().expect("8 bytes"))
        })
        .collect()
}

/// Writes the CRC-32 of everything before the last four bytes into them, as a sender would.
fn reseal(bytes: &mut [u8]) {
    if let Some(crc_at) = bytes.len().checked_sub(DATAGRAM_CRC_LEN) {
        let crc = crc32fast::hash(&bytes[..crc_at]);
        bytes[crc_at..].copy_from_slice(&crc.to_le_bytes());
    }
}

/// A valid encoding of a random message of any of the four kinds (what a splice takes from).
fn any_encoding(u: &mut Unstructured<'_>) -> Result<Vec<u8>> {
    Ok(match u.int_in_range(0u8..=3)? {
        0 => encoding::<PoseDatagram>(u)?,
        1 => encoding::<ActuatorCommand>(u)?,
        2 => encoding::<SetpointDatagram>(u)?,
        _ => encoding::<ActuatorState>(u)?,
    })
}

/// A valid encoding of a random `D`.
fn encoding<D: Datagram>(u: &mut Unstructured<'_>) -> Result<Vec<u8>> {
    let message = D::arbitrary(u)?;
    Ok(message.encode().expect("finite values encode"))
}

/// The magics a header is set to: the four messages', and near misses.
const MAGICS: [[u8; 4]; 7] = [
    POSE_DATAGRAM_MAGIC,
    ACTUATOR_COMMAND_MAGIC,
    ACTUATOR_STATE_MAGIC,
    SETPOINT_DATAGRAM_MAGIC,
    *b"PPTk",
    *b"\0\0\0\0",
    *b"PPT\xcb",
];
/// The values a length field is set to.
const DECLARED_LENGTHS: [u16; 10] = [0, 7, 8, 67, 68, 69, 76, 123, 124, u16::MAX];

/// Sets one header field of `bytes` (when it is long enough), or the CRC-32 trailer, to an edge
/// value.
fn set_header_field(u: &mut Unstructured<'_>, bytes: &mut [u8]) -> Result<()> {
    if bytes.len() < DATAGRAM_HEADER_LEN {
        return Ok(());
    }
    match u.int_in_range(0u8..=4)? {
        4 => {
            let crc_at = bytes.len() - DATAGRAM_CRC_LEN;
            let sealed = crc32fast::hash(&bytes[..crc_at]);
            let crc = *u.choose(&[0, u32::MAX, sealed ^ 1, sealed ^ 0x8000_0000, sealed.swap_bytes()])?;
            bytes[crc_at..].copy_from_slice(&crc.to_le_bytes());
        }
        0 => bytes[..4].copy_from_slice(u.choose(&MAGICS)?),
        1 => bytes[4] = *u.choose(&[0, DATAGRAM_VERSION, 2, 0x80, u8::MAX])?,
        2 => bytes[5] = *u.choose(&[0, 1, 2, 3, 7, 8, 0x80, u8::MAX])?,
        _ => bytes[6..8].copy_from_slice(&u.choose(&DECLARED_LENGTHS)?.to_le_bytes()),
    }
    Ok(())
}

/// Sets one of the `count` values of `bytes` (when it holds them) to a non-finite or edge value.
fn set_value(u: &mut Unstructured<'_>, bytes: &mut [u8], values_at: usize, count: usize) -> Result<()> {
    let at = values_at + 8 * u.int_in_range(0usize..=count - 1)?;
    let bits =
        if u.ratio(1u8, 2)? { *u.choose(&NON_FINITE_BITS)? } else { u.choose(&FINITE_EDGES)?.to_bits() };
    if let Some(slot) = bytes.get_mut(at..at + 8) {
        slot.copy_from_slice(&bits.to_le_bytes());
    }
    Ok(())
}

/// One input for decoders of `D`, into `out`.
fn datagram_input<D: Datagram>(u: &mut Unstructured<'_>, out: &mut Vec<u8>) -> Result<()> {
    out.clear();
    match u.int_in_range(0u8..=15)? {
        0 => garbage(u, b"PPTKASC\x01\x00\x44\x4c", D::LEN + 8, out)?,
        1 => out.extend(any_encoding(u)?),
        _ => out.extend(encoding::<D>(u)?),
    }
    for _ in 0..u.int_in_range(0u8..=4)? {
        match u.int_in_range(0u8..=3)? {
            0 => set_header_field(u, out)?,
            1 => set_value(u, out, D::VALUES_AT, D::VALUE_COUNT)?,
            _ => {
                let other = any_encoding(u)?;
                mutate_bytes(u, out, &other)?;
            }
        }
    }
    if u.ratio(1u8, 2)? {
        reseal(out);
    }
    Ok(())
}

/// Decodes `bytes` as `D` and checks the answer; counts it.
fn check<D: Datagram>(bytes: &[u8], tally: &mut Tally) -> std::result::Result<(), Violation> {
    let decoded = counted(tally, || D::decode(bytes));
    tally.bytes += bytes.len() as u64;
    let wanted = expected::<D>(bytes);
    match decoded {
        Err(error) => {
            tally.refuse(&error);
            ensure(wanted == Err(error), || {
                format!("{} refused {bytes:02x?} with {error:?}, expected {wanted:?}", D::TARGET)
            })
        }
        Ok(message) => {
            tally.accepted += 1;
            ensure(wanted.is_ok(), || {
                format!("{} accepted {bytes:02x?} as {message:?}, expected {wanted:?}", D::TARGET)
            })?;
            let values = message.values();
            ensure(values.iter().all(|value| value.is_finite()), || {
                format!("{} gave {message:?}", D::TARGET)
            })?;
            let encoded = message.encode();
            ensure(encoded.as_deref() == Ok(bytes), || {
                format!("{} decoded {bytes:02x?} as {message:?}, which encodes to {encoded:02x?}", D::TARGET)
            })
        }
    }
}

/// The fuzz target of one datagram's decoder.
pub struct DatagramTarget<D> {
    input: Vec<u8>,
    message: PhantomData<D>,
}

impl<D> Default for DatagramTarget<D> {
    fn default() -> Self {
        Self { input: Vec::with_capacity(super::mutate::MAX_INPUT_LEN), message: PhantomData }
    }
}

impl<D: Datagram> FuzzTarget for DatagramTarget<D> {
    fn name(&self) -> &'static str {
        D::TARGET
    }
    fn input_bytes(&self) -> usize {
        512
    }
    fn run_one(&mut self, u: &mut Unstructured<'_>, tally: &mut Tally) -> std::result::Result<(), Violation> {
        // Bytes that ran out while the input was built leave it as built so far.
        let _ = datagram_input::<D>(u, &mut self.input);
        check::<D>(&self.input, tally)
    }
}

/// The envelope, which the four decoders share: every input goes to all four (a datagram of
/// one kind to the others' decoders, a header of one kind on another's body); at most one may
/// accept it. Counts are per decoder call.
#[derive(Default)]
pub struct EnvelopeTarget {
    input: Vec<u8>,
}

impl FuzzTarget for EnvelopeTarget {
    fn name(&self) -> &'static str {
        "envelope"
    }
    fn input_bytes(&self) -> usize {
        512
    }
    fn run_one(&mut self, u: &mut Unstructured<'_>, tally: &mut Tally) -> std::result::Result<(), Violation> {
        let _ = match u.int_in_range(0u8..=3).unwrap_or(0) {
            0 => datagram_input::<PoseDatagram>(u, &mut self.input),
            1 => datagram_input::<ActuatorCommand>(u, &mut self.input),
            2 => datagram_input::<SetpointDatagram>(u, &mut self.input),
            _ => datagram_input::<ActuatorState>(u, &mut self.input),
        };
        let accepted_before = tally.accepted;
        check::<PoseDatagram>(&self.input, tally)?;
        check::<ActuatorCommand>(&self.input, tally)?;
        check::<ActuatorState>(&self.input, tally)?;
        check::<SetpointDatagram>(&self.input, tally)?;
        ensure(tally.accepted - accepted_before <= 1, || format!("two decoders accepted {:02x?}", self.input))
    }
}
