//! OptiTrack Motive's NatNet protocol, versions 3.x and 4.x, sans-io: the client's requests
//! ([`encode_request`]), the server's `NAT_SERVERINFO` ([`ServerInfo::decode`]), its
//! `NAT_MODELDEF` ([`decode_model_definitions`]: the rigid bodies' names and ids) and its
//! `NAT_FRAMEOFDATA` ([`NatNetFrameDecoder`]: the rigid bodies into a caller's [`MocapFrame`],
//! converted from Motive's y-up metres to z-up, with the capture time and latency from the
//! camera timestamps).
//!
//! Layouts as OptiTrack's NatNet SDK reads them (`NatNetClient.py`): a message is
//! `u16 id, u16 size, size bytes`, little-endian. From 4.1 every section count of a frame is
//! followed by the section's size in bytes, and every data description by its size; from 4.0 the
//! frame suffix carries a precision timestamp. Everything but the rigid bodies (marker sets,
//! skeletons, assets, labeled markers, force plates, devices) is skipped by its size or layout.
//! No allocation, no panic on any input: a refusal is a [`NatNetError`] with a stable code.

use crate::protocol::mocap::{MocapBody, MocapFrame, UpAxis};

/// Motive's command port (requests and, in unicast, the frames).
pub const NATNET_COMMAND_PORT: u16 = 1510;
/// Motive's data port (the multicast frames).
pub const NATNET_DATA_PORT: u16 = 1511;
/// Motive's default multicast group.
pub const NATNET_MULTICAST_GROUP: [u8; 4] = [239, 255, 42, 99];

/// Message ids.
pub mod message {
    /// Client → server: connect, answered by [`SERVERINFO`].
    pub const CONNECT: u16 = 0;
    /// Server → client: application, versions, clock, connection.
    pub const SERVERINFO: u16 = 1;
    /// Client → server: a command string.
    pub const REQUEST: u16 = 2;
    /// Server → client: a command's answer.
    pub const RESPONSE: u16 = 3;
    /// Client → server: the data descriptions, answered by [`MODELDEF`].
    pub const REQUEST_MODELDEF: u16 = 4;
    /// Server → client: the data descriptions.
    pub const MODELDEF: u16 = 5;
    /// Server → client: one frame of data.
    pub const FRAMEOFDATA: u16 = 7;
    /// Server → client: a message string.
    pub const MESSAGESTRING: u16 = 8;
    /// Client → server: keep a unicast subscription alive.
    pub const KEEPALIVE: u16 = 10;
    /// Server → client: the request was not understood.
    pub const UNRECOGNIZED_REQUEST: u16 = 100;
}

/// The most a request needs ([`encode_request`]): the SDK's 270-byte `NAT_CONNECT` payload + NUL.
pub const NATNET_REQUEST_MAX_LEN: usize = 4 + 271;

/// The message header's length (id, size).
const HEADER_LEN: usize = 4;
/// One rigid body of a frame, from 3.0: id, position, quaternion, mean error, params.
const RIGID_BODY_LEN: usize = 4 + 12 + 16 + 4 + 2;
/// One labeled marker, from 3.0: id, position, size, params, residual.
const LABELED_MARKER_LEN: usize = 4 + 12 + 4 + 2 + 4;
/// A force plate's description: its fixed part after the serial number (width, length, origin,
/// 12×12 calibration matrix, 4 corners, plate type, channel data type).
const FORCE_PLATE_FIXED_LEN: usize = 4 + 4 + 12 + 12 * 12 * 4 + 12 * 4 + 4 + 4;

/// A NatNet version (`major.minor.build.revision`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, PartialOrd, Ord)]
pub struct NatNetVersion {
    /// Major (3 or 4 supported).
    pub major: u8,
    /// Minor.
    pub minor: u8,
    /// Build.
    pub build: u8,
    /// Revision.
    pub revision: u8,
}

impl NatNetVersion {
    /// The newest version this decoder knows the layout of; the client asks for it in `NAT_CONNECT`.
    pub const NEWEST: NatNetVersion = NatNetVersion { major: 4, minor: 1, build: 0, revision: 0 };

    /// Whether the layouts of this version are decoded (3.x, 4.x).
    pub fn is_supported(self) -> bool {
        matches!(self.major, 3 | 4)
    }

    /// From 4.1: section sizes in frames and data descriptions.
    fn has_sizes(self) -> bool {
        (self.major, self.minor) >= (4, 1)
    }
}

impl std::fmt::Display for NatNetVersion {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}.{}.{}.{}", self.major, self.minor, self.build, self.revision)
    }
}

/// Why a NatNet message was refused.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error, strum::IntoStaticStr, strum::VariantArray)]
#[strum(serialize_all = "snake_case")]
pub enum NatNetError {
    /// Shorter than its header, or a field runs past the end of the message.
    #[error("the NatNet message ends inside a field")]
    Truncated,
    /// The header's size is not the datagram's length less the header.
    #[error("the NatNet header's size does not match the datagram's length")]
    LengthMismatch,
    /// Not the message expected (e.g. a `NAT_MODELDEF` where a frame was expected).
    #[error("not the NatNet message expected here")]
    UnexpectedMessage,
    /// A count is negative.
    #[error("a NatNet count is negative")]
    BadCount,
    /// A 4.1 section or description size is negative or disagrees with its count.
    #[error("a NatNet section size is negative or disagrees with its count")]
    BadSize,
    /// A name is not UTF-8 (one without its NUL before the end is [`Truncated`](Self::Truncated)).
    #[error("a NatNet name is not UTF-8")]
    BadString,
    /// A data description of an unknown type (before 4.1, where it cannot be skipped by size).
    #[error("a NatNet data description of unknown type")]
    UnknownDataset,
    /// The server speaks a NatNet version whose layout is not decoded here (not 3.x or 4.x).
    #[error("NatNet version not supported (3.x and 4.x are)")]
    UnsupportedVersion,
    /// A buffer given to an encoder is too short.
    #[error("the buffer is too short for the NatNet request")]
    BufferTooShort,
}

impl NatNetError {
    /// The stable code (`truncated`, `length_mismatch`, …).
    pub fn code(&self) -> &'static str {
        self.into()
    }
}

/// A little-endian cursor over a message that never reads past its end.
struct Cursor<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl<'a> Cursor<'a> {
    fn take(&mut self, len: usize) -> Result<&'a [u8], NatNetError> {
        let end = self.at.checked_add(len).ok_or(NatNetError::Truncated)?;
        let slice = self.bytes.get(self.at..end).ok_or(NatNetError::Truncated)?;
        self.at = end;
        Ok(slice)
    }

    fn array<const N: usize>(&mut self) -> Result<[u8; N], NatNetError> {
        let mut out = [0u8; N];
        out.copy_from_slice(self.take(N)?);
        Ok(out)
    }

    fn i16(&mut self) -> Result<i16, NatNetError> {
        Ok(i16::from_le_bytes(self.array()?))
    }

    fn i32(&mut self) -> Result<i32, NatNetError> {
        Ok(i32::from_le_bytes(self.array()?))
    }

    fn u64(&mut self) -> Result<u64, NatNetError> {
        Ok(u64::from_le_bytes(self.array()?))
    }

    fn f32(&mut self) -> Result<f64, NatNetError> {
        Ok(f64::from(f32::from_le_bytes(self.array()?)))
    }

    fn f64(&mut self) -> Result<f64, NatNetError> {
        Ok(f64::from_le_bytes(self.array()?))
    }

    /// A count (`i32`, refused when negative).
    fn count(&mut self) -> Result<usize, NatNetError> {
        usize::try_from(self.i32()?).map_err(|_| NatNetError::BadCount)
    }

    /// A NUL-terminated UTF-8 string (the NUL consumed).
    fn string(&mut self) -> Result<&'a str, NatNetError> {
        let rest = self.bytes.get(self.at..).unwrap_or_default();
        let len = rest.iter().position(|b| *b == 0).ok_or(NatNetError::Truncated)?;
        let text = std::str::from_utf8(self.take(len)?).map_err(|_| NatNetError::BadString)?;
        self.take(1)?;
        Ok(text)
    }

    fn skip(&mut self, len: usize) -> Result<(), NatNetError> {
        self.take(len).map(|_| ())
    }

    /// Skip `count` items of `len` bytes each.
    fn skip_items(&mut self, count: usize, len: usize) -> Result<(), NatNetError> {
        self.skip(count.checked_mul(len).ok_or(NatNetError::Truncated)?)
    }

    fn skip_strings(&mut self, count: usize) -> Result<(), NatNetError> {
        for _ in 0..count {
            self.string()?;
        }
        Ok(())
    }

    /// A 4.1 section or description size (refused when negative).
    fn size(&mut self) -> Result<usize, NatNetError> {
        usize::try_from(self.i32()?).map_err(|_| NatNetError::BadSize)
    }
}

/// The message id and payload of a datagram, its header's size checked against its length.
pub fn split_message(datagram: &[u8]) -> Result<(u16, &[u8]), NatNetError> {
    let header = datagram.get(..HEADER_LEN).ok_or(NatNetError::Truncated)?;
    let id = u16::from_le_bytes([header[0], header[1]]);
    let size = usize::from(u16::from_le_bytes([header[2], header[3]]));
    let payload = &datagram[HEADER_LEN..];
    if payload.len() != size {
        return Err(NatNetError::LengthMismatch);
    }
    Ok((id, payload))
}

fn expect(datagram: &[u8], id: u16) -> Result<Cursor<'_>, NatNetError> {
    let (found, payload) = split_message(datagram)?;
    if found != id {
        return Err(NatNetError::UnexpectedMessage);
    }
    Ok(Cursor { bytes: payload, at: 0 })
}

/// Encode a client request into `out`; its length. `NAT_CONNECT` carries the version asked for
/// (the SDK's layout: `"Ping"`, zeros to byte 265, the version, a NUL); `NAT_REQUEST_MODELDEF` and
/// `NAT_KEEPALIVE` are empty (size 0, then a NUL, as the SDK sends them).
pub fn encode_request(id: u16, version: NatNetVersion, out: &mut [u8]) -> Result<usize, NatNetError> {
    let payload_len = if id == message::CONNECT { 270 } else { 0 };
    let len = HEADER_LEN + payload_len + 1;
    let out = out.get_mut(..len).ok_or(NatNetError::BufferTooShort)?;
    out.fill(0);
    out[..2].copy_from_slice(&id.to_le_bytes());
    if id == message::CONNECT {
        out[2..4].copy_from_slice(&(payload_len as u16 + 1).to_le_bytes());
        out[4..8].copy_from_slice(b"Ping");
        out[HEADER_LEN + 265..HEADER_LEN + 269].copy_from_slice(&[
            version.major,
            version.minor,
            version.build,
            version.revision,
        ]);
    }
    Ok(len)
}

/// How the server streams, from its `NAT_SERVERINFO` (3.0 and later).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ConnectionInfo {
    /// The data port (multicast frames go there).
    pub data_port: u16,
    /// Multicast (the frames go to [`multicast_group`](Self::multicast_group)) or unicast.
    pub multicast: bool,
    /// The multicast group.
    pub multicast_group: [u8; 4],
}

/// The server's `NAT_SERVERINFO`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ServerInfo<'a> {
    /// The application (`"Motive"`).
    pub application: &'a str,
    /// The application's version.
    pub application_version: [u8; 4],
    /// The NatNet version it streams.
    pub version: NatNetVersion,
    /// Ticks per second of the frame timestamps (`None` if absent or 0).
    pub clock_frequency_hz: Option<u64>,
    /// Data port and unicast/multicast (`None` if the server does not say).
    pub connection: Option<ConnectionInfo>,
}

impl<'a> ServerInfo<'a> {
    /// Decode a `NAT_SERVERINFO` datagram: the 256-byte name, the versions, then (3.0 and later)
    /// the clock frequency and the connection (each taken only when the message has it).
    pub fn decode(datagram: &'a [u8]) -> Result<ServerInfo<'a>, NatNetError> {
        let mut cursor = expect(datagram, message::SERVERINFO)?;
        let name = cursor.take(256)?;
        let name = &name[..name.iter().position(|b| *b == 0).unwrap_or(name.len())];
        let application = std::str::from_utf8(name).map_err(|_| NatNetError::BadString)?;
        let application_version = cursor.array()?;
        let [major, minor, build, revision] = cursor.array()?;
        let version = NatNetVersion { major, minor, build, revision };
        let clock_frequency_hz = cursor.u64().ok().filter(|hz| *hz > 0);
        let connection = match (cursor.array::<2>(), cursor.array::<1>(), cursor.array::<4>()) {
            (Ok(port), Ok([multicast]), Ok(group)) => Some(ConnectionInfo {
                data_port: u16::from_le_bytes(port),
                multicast: multicast != 0,
                multicast_group: group,
            }),
            _ => None,
        };
        Ok(ServerInfo { application, application_version, version, clock_frequency_hz, connection })
    }
}

/// One rigid body's description.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RigidBodyDescription<'a> {
    /// Its name in Motive.
    pub name: &'a str,
    /// Its streaming id.
    pub id: i32,
    /// Its parent's id (−1: none).
    pub parent_id: i32,
}

/// The data descriptions of a `NAT_MODELDEF`, counted by kind.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ModelDefinitionCounts {
    /// Marker sets.
    pub marker_sets: u32,
    /// Rigid bodies (each handed to the caller).
    pub rigid_bodies: u32,
    /// Skeletons, force plates, devices, cameras, assets.
    pub others: u32,
}

fn rigid_body_description<'a>(
    cursor: &mut Cursor<'a>,
    version: NatNetVersion,
) -> Result<RigidBodyDescription<'a>, NatNetError> {
    let name = cursor.string()?;
    let id = cursor.i32()?;
    let parent_id = cursor.i32()?;
    cursor.skip(12)?; // offset from the parent
    let markers = cursor.count()?;
    cursor.skip_items(markers, 12 + 4)?; // marker offsets, active labels
    if version.major >= 4 {
        cursor.skip_strings(markers)?;
    }
    Ok(RigidBodyDescription { name, id, parent_id })
}

/// Skip one data description of `kind` (not a rigid body) by its layout (before 4.1).
fn skip_description(cursor: &mut Cursor<'_>, kind: i32, version: NatNetVersion) -> Result<(), NatNetError> {
    match kind {
        0 => {
            cursor.string()?;
            let markers = cursor.count()?;
            cursor.skip_strings(markers)
        }
        2 => {
            cursor.string()?;
            cursor.skip(4)?;
            for _ in 0..cursor.count()? {
                rigid_body_description(cursor, version)?;
            }
            Ok(())
        }
        3 => {
            cursor.skip(4)?;
            cursor.string()?;
            cursor.skip(FORCE_PLATE_FIXED_LEN)?;
            let channels = cursor.count()?;
            cursor.skip_strings(channels)
        }
        4 => {
            cursor.skip(4)?;
            cursor.string()?;
            cursor.string()?;
            cursor.skip(8)?;
            let channels = cursor.count()?;
            cursor.skip_strings(channels)
        }
        5 => {
            cursor.string()?;
            cursor.skip(12 + 16)
        }
        _ => Err(NatNetError::UnknownDataset),
    }
}

/// Decode a `NAT_MODELDEF` datagram of `version`, handing each rigid body's description to
/// `on_rigid_body` (skeletons' bodies are not rigid bodies of the frame and are skipped).
pub fn decode_model_definitions<'a>(
    datagram: &'a [u8],
    version: NatNetVersion,
    mut on_rigid_body: impl FnMut(RigidBodyDescription<'a>),
) -> Result<ModelDefinitionCounts, NatNetError> {
    if !version.is_supported() {
        return Err(NatNetError::UnsupportedVersion);
    }
    let mut cursor = expect(datagram, message::MODELDEF)?;
    let mut counts = ModelDefinitionCounts::default();
    for _ in 0..cursor.count()? {
        let kind = cursor.i32()?;
        let end = if version.has_sizes() {
            let size = cursor.size()?;
            Some(cursor.at.checked_add(size).ok_or(NatNetError::Truncated)?)
        } else {
            None
        };
        match kind {
            1 => {
                on_rigid_body(rigid_body_description(&mut cursor, version)?);
                counts.rigid_bodies += 1;
            }
            _ if end.is_some() => {}
            _ => skip_description(&mut cursor, kind, version)?,
        }
        if kind == 0 {
            counts.marker_sets += 1;
        } else if kind != 1 {
            counts.others += 1;
        }
        if let Some(end) = end {
            if end < cursor.at {
                return Err(NatNetError::BadSize);
            }
            cursor.skip(end - cursor.at)?;
        }
    }
    Ok(counts)
}

/// What a frame's suffix says besides the bodies.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FrameSuffix {
    /// Motive's timestamp, s since its start.
    pub timestamp_s: f64,
    /// The tracked models changed: the client should request the model definitions again.
    pub models_changed: bool,
}

/// Decodes `NAT_FRAMEOFDATA` of one NatNet version.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NatNetFrameDecoder {
    version: NatNetVersion,
    up_axis: UpAxis,
    clock_frequency_hz: Option<u64>,
}

impl NatNetFrameDecoder {
    /// A decoder of `version`'s layout (3.x, 4.x), positions in the tracker's `up_axis` frame
    /// (Motive's default: y up), timestamps in ticks of `clock_frequency_hz` (the server info's).
    pub fn new(
        version: NatNetVersion,
        up_axis: UpAxis,
        clock_frequency_hz: Option<u64>,
    ) -> Result<NatNetFrameDecoder, NatNetError> {
        if !version.is_supported() {
            return Err(NatNetError::UnsupportedVersion);
        }
        Ok(NatNetFrameDecoder {
            version,
            up_axis,
            clock_frequency_hz: clock_frequency_hz.filter(|hz| *hz > 0),
        })
    }

    /// The version it decodes.
    pub fn version(&self) -> NatNetVersion {
        self.version
    }

    /// A section's count, and from 4.1 its size (`None` before).
    fn section(&self, cursor: &mut Cursor<'_>) -> Result<(usize, Option<usize>), NatNetError> {
        let count = cursor.count()?;
        let size = if self.version.has_sizes() { Some(cursor.size()?) } else { None };
        Ok((count, size))
    }

    /// Skip a section by its size (4.1) or by walking it.
    fn skip_section(
        &self,
        cursor: &mut Cursor<'_>,
        walk: impl FnOnce(&mut Cursor<'_>, usize) -> Result<(), NatNetError>,
    ) -> Result<(), NatNetError> {
        match self.section(cursor)? {
            (_, Some(size)) => cursor.skip(size),
            (count, None) => walk(cursor, count),
        }
    }

    fn ticks_ns(&self, ticks: u64) -> Option<u64> {
        let hz = self.clock_frequency_hz?;
        u64::try_from(u128::from(ticks) * 1_000_000_000 / u128::from(hz)).ok()
    }

    /// Decode a `NAT_FRAMEOFDATA` datagram into `frame` (cleared first): the frame number, every
    /// rigid body (tracked = params bit 0x01) converted to z-up, the capture time (camera
    /// mid-exposure; without a clock frequency, Motive's timestamp) and the latency (transmit −
    /// mid-exposure). On an error `frame` holds what was decoded and must not be used.
    pub fn decode(&self, datagram: &[u8], frame: &mut MocapFrame) -> Result<FrameSuffix, NatNetError> {
        frame.clear();
        let mut cursor = expect(datagram, message::FRAMEOFDATA)?;
        let c = &mut cursor;
        frame.frame_number = u64::from(c.i32()? as u32);
        self.skip_section(c, |c, count| {
            for _ in 0..count {
                c.string()?;
                let markers = c.count()?;
                c.skip_items(markers, 12)?;
            }
            Ok(())
        })?;
        self.skip_section(c, |c, count| c.skip_items(count, 12))?; // legacy "other" markers
        let (count, size) = self.section(c)?;
        if size.is_some_and(|size| Some(size) != count.checked_mul(RIGID_BODY_LEN)) {
            return Err(NatNetError::BadSize);
        }
        for _ in 0..count {
            let id = c.i32()?;
            let position_m = [c.f32()?, c.f32()?, c.f32()?];
            let [qx, qy, qz, qw] = [c.f32()?, c.f32()?, c.f32()?, c.f32()?];
            c.skip(4)?; // mean marker error
            let tracked = c.i16()? & 0x01 != 0;
            let (position_m, quaternion_wxyz) = self.up_axis.to_z_up(position_m, [qw, qx, qy, qz]);
            frame.push(MocapBody { id, position_m, quaternion_wxyz, tracked });
        }
        self.skip_section(c, |c, count| {
            for _ in 0..count {
                c.skip(4)?;
                let bodies = c.count()?;
                c.skip_items(bodies, RIGID_BODY_LEN)?;
            }
            Ok(())
        })?;
        if self.version.has_sizes() {
            self.skip_section(c, |_, _| Ok(()))?; // assets: always sized
        }
        self.skip_section(c, |c, count| c.skip_items(count, LABELED_MARKER_LEN))?;
        for _ in 0..2 {
            // Force plates, then devices: id, channels of (frame count, that many f32).
            self.skip_section(c, |c, count| {
                for _ in 0..count {
                    c.skip(4)?;
                    for _ in 0..c.count()? {
                        let frames = c.count()?;
                        c.skip_items(frames, 4)?;
                    }
                }
                Ok(())
            })?;
        }
        c.skip(8)?; // timecode, sub-frame
        let timestamp_s = c.f64()?;
        let mid_exposure = c.u64()?;
        c.skip(8)?; // camera data received
        let transmit = c.u64()?;
        if self.version.major >= 4 {
            c.skip(8)?; // precision timestamp, s and fraction
        }
        let params = c.i16()?;
        frame.capture_ns = match self.ticks_ns(mid_exposure) {
            Some(ns) => Some(ns),
            // Past 1.8e10 s (570 years) it is no timestamp, and would not fit u64 ns.
            None if (0.0..1.8e10).contains(&timestamp_s) => Some((timestamp_s * 1e9) as u64),
            None => None,
        };
        frame.latency_ns = transmit.checked_sub(mid_exposure).and_then(|ticks| self.ticks_ns(ticks));
        Ok(FrameSuffix { timestamp_s, models_changed: params & 0x02 != 0 })
    }
}

#[cfg(test)]
#[path = "natnet_tests.rs"]
mod tests;
