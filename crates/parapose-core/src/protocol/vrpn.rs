//! VRPN, the mainline protocol of `vrpn_server` and of the VRPN servers of Vicon Tracker,
//! OptiTrack Motive and ART DTrack (`docs/trackers-vrpn.md`): the 24-byte cookie exchanged on a
//! TCP connection, then a stream of messages, each a 24-byte header (length, the sender's
//! timestamp as seconds and microseconds, sender id, type id, sequence number; big-endian) and a
//! body padded to 8 bytes. Sender and type ids are the peer's own: it announces them by name in
//! sender (type −1) and type (type −2) descriptions, kept here in a fixed [`VrpnNames`] table.
//! A tracker's pose is the `"vrpn_Tracker Pos_Quat"` message: sensor number, position (x, y, z)
//! and quaternion (x, y, z, w), big-endian `f64`, in metres in the server's (z-up) frame.
//!
//! Sans-io and allocation-free: [`split_message`] takes one message off the front of the bytes
//! received so far, the decoders read a body, the encoders write into a caller's buffer. Every
//! refusal is a [`VrpnError`] with a stable code.

/// The version this side announces in its cookie (mainline VRPN 07.35).
pub const VRPN_MAGIC: &[u8; 16] = b"vrpn: ver. 07.35";
/// The cookie's length on the wire: the magic, two spaces, the remote-log-mode digit, padding.
pub const VRPN_COOKIE_LEN: usize = 24;
/// The only major version this side speaks (the peer's minor version may differ).
pub const VRPN_MAJOR_VERSION: u8 = 7;
/// The message header's length: five `i32` fields and the sequence number.
pub const VRPN_HEADER_LEN: usize = 24;
/// Bodies (and the header) are padded to a multiple of this.
pub const VRPN_ALIGN: usize = 8;
/// The largest body this side accepts, bytes (mainline's own limit is about 64 KiB; a tracker's
/// messages are under 100 bytes, descriptions under a few hundred).
pub const VRPN_MAX_BODY_LEN: usize = 4096;
/// VRPN's well-known port (TCP for the connection, UDP for connection requests).
pub const VRPN_DEFAULT_PORT: u16 = 3883;
/// Type id of a sender description (the header's sender field is the id described).
pub const VRPN_SENDER_DESCRIPTION: i32 = -1;
/// Type id of a type description (the header's sender field is the type id described).
pub const VRPN_TYPE_DESCRIPTION: i32 = -2;
/// Type id of the peer's UDP description (its UDP port in the sender field).
pub const VRPN_UDP_DESCRIPTION: i32 = -3;
/// Type id of a log description.
pub const VRPN_LOG_DESCRIPTION: i32 = -4;
/// Type id of the peer's "disconnect" message.
pub const VRPN_DISCONNECT_MESSAGE: i32 = -5;
/// The tracker pose message's type name.
pub const VRPN_POS_QUAT_TYPE: &[u8] = b"vrpn_Tracker Pos_Quat";
/// A Pos_Quat body's length: sensor, padding, 3 + 4 `f64`.
pub const VRPN_POS_QUAT_LEN: usize = 64;
/// Longest sender or type name kept in a [`VrpnNames`] table, bytes.
pub const VRPN_MAX_NAME_LEN: usize = 127;
/// Most sender names a [`VrpnNames`] table keeps (a server past it: counted in
/// [`VrpnNames::overflowed`]).
pub const VRPN_MAX_SENDERS: usize = 32;

/// Why VRPN bytes were refused.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error, strum::IntoStaticStr, strum::VariantNames)]
#[strum(serialize_all = "snake_case")]
pub enum VrpnError {
    /// The peer's first 24 bytes do not start with `"vrpn: ver. "`: not a VRPN server.
    #[error("the peer's cookie does not start with \"vrpn: ver. \": it is not a VRPN server (check the port, default 3883)")]
    NotVrpn,
    /// The peer speaks another major version.
    #[error("the peer speaks VRPN major version {major}; Parapose speaks 07 (mainline VRPN 07.xx)")]
    WrongVersion {
        /// The peer's major version (255: not two digits).
        major: u8,
    },
    /// A header's length field is less than the header's 24 bytes.
    #[error("a VRPN message header gives a length of {length} bytes, less than the header itself")]
    BadLength {
        /// The length field.
        length: u32,
    },
    /// A body longer than [`VRPN_MAX_BODY_LEN`].
    #[error("a VRPN message body of {length} bytes is longer than the {VRPN_MAX_BODY_LEN} accepted")]
    TooLong {
        /// The body's length.
        length: u32,
    },
    /// A timestamp's microseconds are 10⁶ or more.
    #[error("a VRPN timestamp has {usec} microseconds, not under 1000000")]
    BadTimestamp {
        /// The microseconds field.
        usec: u32,
    },
    /// A description's body is shorter than its length field says, has no terminating NUL, or
    /// a name longer than [`VRPN_MAX_NAME_LEN`].
    #[error("a VRPN sender or type description is malformed (length, terminator or a name over {VRPN_MAX_NAME_LEN} bytes)")]
    BadDescription,
    /// A Pos_Quat body is not [`VRPN_POS_QUAT_LEN`] bytes.
    #[error("a VRPN Pos_Quat body is {length} bytes, not {VRPN_POS_QUAT_LEN}")]
    BadPosQuat {
        /// The body's length.
        length: u32,
    },
    /// A position or quaternion component is NaN or infinite.
    #[error("a VRPN Pos_Quat carries a NaN or infinite value")]
    NonFinite,
    /// The caller's buffer cannot hold what is encoded.
    #[error("the buffer is too small for the VRPN message")]
    BufferTooSmall,
}

impl VrpnError {
    /// The stable code (`not_vrpn`, `wrong_version`, …).
    pub fn code(&self) -> &'static str {
        self.into()
    }
}

/// Every [`VrpnError`] code, in declaration order.
pub const VRPN_ERROR_CODES: &[&str] = <VrpnError as strum::VariantNames>::VARIANTS;

/// The peer's version, from its cookie.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct VrpnVersion {
    /// Major version (7).
    pub major: u8,
    /// Minor version (35 for 07.35; 255 when not two digits).
    pub minor: u8,
}

/// This side's cookie, remote logging off.
pub fn encode_cookie() -> [u8; VRPN_COOKIE_LEN] {
    let mut cookie = [0u8; VRPN_COOKIE_LEN];
    cookie[..16].copy_from_slice(VRPN_MAGIC);
    cookie[16..19].copy_from_slice(b"  0");
    cookie
}

/// The version in a peer's cookie (its first [`VRPN_COOKIE_LEN`] bytes); only the major version
/// must match.
pub fn check_cookie(cookie: &[u8; VRPN_COOKIE_LEN]) -> Result<VrpnVersion, VrpnError> {
    if &cookie[..11] != b"vrpn: ver. " {
        return Err(VrpnError::NotVrpn);
    }
    let two_digits = |at: usize| match (cookie[at], cookie[at + 1]) {
        (a @ b'0'..=b'9', b @ b'0'..=b'9') => (a - b'0') * 10 + (b - b'0'),
        _ => u8::MAX,
    };
    let (major, minor) = (two_digits(11), if cookie[13] == b'.' { two_digits(14) } else { u8::MAX });
    if major != VRPN_MAJOR_VERSION {
        return Err(VrpnError::WrongVersion { major });
    }
    Ok(VrpnVersion { major, minor })
}

/// A message's header.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct VrpnHeader {
    /// The body's length, bytes (without its padding).
    pub body_len: u32,
    /// The sender's timestamp (wall clock for mainline servers): seconds.
    pub time_sec: u32,
    /// … and microseconds (under 10⁶).
    pub time_usec: u32,
    /// The sender id (in a description: the id described).
    pub sender: i32,
    /// The type id (negative: a system message).
    pub kind: i32,
    /// The sequence number (mainline numbers its messages, but never reads it back).
    pub sequence: u32,
}

impl VrpnHeader {
    /// The timestamp in ns.
    pub fn time_ns(&self) -> u64 {
        u64::from(self.time_sec) * 1_000_000_000 + u64::from(self.time_usec) * 1_000
    }
}

fn be_u32(bytes: &[u8], at: usize) -> u32 {
    let mut word = [0u8; 4];
    if let Some(src) = bytes.get(at..at + 4) {
        word.copy_from_slice(src);
    }
    u32::from_be_bytes(word)
}

fn be_f64(bytes: &[u8], at: usize) -> f64 {
    let mut word = [0u8; 8];
    if let Some(src) = bytes.get(at..at + 8) {
        word.copy_from_slice(src);
    }
    f64::from_be_bytes(word)
}

/// `len` rounded up to [`VRPN_ALIGN`].
pub const fn padded_len(len: usize) -> usize {
    len.div_ceil(VRPN_ALIGN) * VRPN_ALIGN
}

/// A message taken off a stream: its header, its body (without padding), and the bytes it took.
pub type VrpnFramed<'a> = (VrpnHeader, &'a [u8], usize);

/// The first message of `bytes` (a TCP stream's bytes received so far): `Ok(None)` while it is
/// incomplete, else its header, its body and the bytes it took (header, body, padding). A
/// refusal means the stream cannot be framed any further (the connection must be dropped).
pub fn split_message(bytes: &[u8]) -> Result<Option<VrpnFramed<'_>>, VrpnError> {
    if bytes.len() < VRPN_HEADER_LEN {
        return Ok(None);
    }
    let length = be_u32(bytes, 0);
    let body_len = length.checked_sub(VRPN_HEADER_LEN as u32).ok_or(VrpnError::BadLength { length })?;
    if body_len as usize > VRPN_MAX_BODY_LEN {
        return Err(VrpnError::TooLong { length: body_len });
    }
    let header = VrpnHeader {
        body_len,
        time_sec: be_u32(bytes, 4),
        time_usec: be_u32(bytes, 8),
        sender: be_u32(bytes, 12) as i32,
        kind: be_u32(bytes, 16) as i32,
        sequence: be_u32(bytes, 20),
    };
    let total = VRPN_HEADER_LEN + padded_len(body_len as usize);
    match bytes.get(VRPN_HEADER_LEN..VRPN_HEADER_LEN + body_len as usize) {
        Some(body) if bytes.len() >= total => Ok(Some((header, body, total))),
        _ => Ok(None),
    }
}

/// The name in a sender or type description's body (a big-endian `u32` length that counts the
/// NUL, then the name and its NUL), without the NUL.
pub fn decode_description(body: &[u8]) -> Result<&[u8], VrpnError> {
    if body.len() < 4 {
        return Err(VrpnError::BadDescription);
    }
    let len = be_u32(body, 0) as usize;
    match body.get(4..4 + len) {
        Some([name @ .., 0]) if name.len() <= VRPN_MAX_NAME_LEN && !name.contains(&0) => Ok(name),
        _ => Err(VrpnError::BadDescription),
    }
}

/// One tracker sensor's pose, as the wire gives it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VrpnPosQuat {
    /// The sensor number (a body of the tracker).
    pub sensor: i32,
    /// Position, m, in the server's frame.
    pub position_m: [f64; 3],
    /// Orientation, quaternion in VRPN's order `(x, y, z, w)`.
    pub quaternion_xyzw: [f64; 4],
}

impl VrpnPosQuat {
    /// The quaternion as `(w, x, y, z)`.
    pub fn quaternion_wxyz(&self) -> [f64; 4] {
        let [x, y, z, w] = self.quaternion_xyzw;
        [w, x, y, z]
    }
}

/// A `"vrpn_Tracker Pos_Quat"` body.
pub fn decode_pos_quat(body: &[u8]) -> Result<VrpnPosQuat, VrpnError> {
    if body.len() != VRPN_POS_QUAT_LEN {
        return Err(VrpnError::BadPosQuat { length: body.len() as u32 });
    }
    let position_m = std::array::from_fn(|i| be_f64(body, 8 + 8 * i));
    let quaternion_xyzw = std::array::from_fn(|i| be_f64(body, 32 + 8 * i));
    let value = VrpnPosQuat { sensor: be_u32(body, 0) as i32, position_m, quaternion_xyzw };
    if !value.position_m.iter().chain(&value.quaternion_xyzw).all(|v| v.is_finite()) {
        return Err(VrpnError::NonFinite);
    }
    Ok(value)
}

/// Checks a header's timestamp (a mainline server never sends 10⁶ µs or more).
pub fn check_time(header: &VrpnHeader) -> Result<(), VrpnError> {
    if header.time_usec >= 1_000_000 {
        return Err(VrpnError::BadTimestamp { usec: header.time_usec });
    }
    Ok(())
}

/// Writes a message (header, body, zero padding) at the start of `out`; returns its length.
pub fn encode_message(out: &mut [u8], header: &VrpnHeader, body: &[u8]) -> Result<usize, VrpnError> {
    let total = VRPN_HEADER_LEN + padded_len(body.len());
    if body.len() > VRPN_MAX_BODY_LEN {
        return Err(VrpnError::TooLong { length: body.len() as u32 });
    }
    let out = out.get_mut(..total).ok_or(VrpnError::BufferTooSmall)?;
    let fields = [
        (VRPN_HEADER_LEN + body.len()) as u32,
        header.time_sec,
        header.time_usec,
        header.sender as u32,
        header.kind as u32,
        header.sequence,
    ];
    for (chunk, field) in out.chunks_exact_mut(4).zip(fields) {
        chunk.copy_from_slice(&field.to_be_bytes());
    }
    out[VRPN_HEADER_LEN..VRPN_HEADER_LEN + body.len()].copy_from_slice(body);
    out[VRPN_HEADER_LEN + body.len()..].fill(0);
    Ok(total)
}

/// Writes a sender (`kind` [`VRPN_SENDER_DESCRIPTION`]) or type ([`VRPN_TYPE_DESCRIPTION`])
/// description of `id` named `name` at the start of `out`; returns its length.
pub fn encode_description(
    out: &mut [u8],
    kind: i32,
    id: i32,
    name: &[u8],
    sequence: u32,
) -> Result<usize, VrpnError> {
    if name.len() > VRPN_MAX_NAME_LEN || name.contains(&0) {
        return Err(VrpnError::BadDescription);
    }
    let mut body = [0u8; 4 + VRPN_MAX_NAME_LEN + 1];
    body[..4].copy_from_slice(&(name.len() as u32 + 1).to_be_bytes());
    body[4..4 + name.len()].copy_from_slice(name);
    let header = VrpnHeader { body_len: 0, time_sec: 0, time_usec: 0, sender: id, kind, sequence };
    encode_message(out, &header, &body[..4 + name.len() + 1])
}

/// Writes a Pos_Quat body.
pub fn encode_pos_quat(value: &VrpnPosQuat) -> [u8; VRPN_POS_QUAT_LEN] {
    let mut body = [0u8; VRPN_POS_QUAT_LEN];
    body[..4].copy_from_slice(&value.sensor.to_be_bytes());
    for (i, v) in value.position_m.iter().chain(&value.quaternion_xyzw).enumerate() {
        body[8 + 8 * i..16 + 8 * i].copy_from_slice(&v.to_be_bytes());
    }
    body
}

/// One name of a [`VrpnNames`] table.
#[derive(Clone, Copy, Debug)]
struct Name {
    id: i32,
    len: u8,
    bytes: [u8; VRPN_MAX_NAME_LEN],
}

/// The peer's sender names by id, and its id of the Pos_Quat type, from its descriptions:
/// fixed capacity, no allocation.
#[derive(Clone, Debug)]
pub struct VrpnNames {
    senders: [Name; VRPN_MAX_SENDERS],
    sender_count: usize,
    /// The peer's type id of `"vrpn_Tracker Pos_Quat"`, once described.
    pub pos_quat_type: Option<i32>,
    /// Sender descriptions past [`VRPN_MAX_SENDERS`], not kept.
    pub overflowed: u32,
}

impl Default for VrpnNames {
    fn default() -> Self {
        VrpnNames {
            senders: [Name { id: 0, len: 0, bytes: [0; VRPN_MAX_NAME_LEN] }; VRPN_MAX_SENDERS],
            sender_count: 0,
            pos_quat_type: None,
            overflowed: 0,
        }
    }
}

impl VrpnNames {
    /// Forget every name (a new connection).
    pub fn clear(&mut self) {
        self.sender_count = 0;
        self.pos_quat_type = None;
        self.overflowed = 0;
    }

    /// Take a description message in (`header.kind` −1 or −2; other kinds are ignored).
    pub fn describe(&mut self, header: &VrpnHeader, body: &[u8]) -> Result<(), VrpnError> {
        match header.kind {
            VRPN_SENDER_DESCRIPTION => {
                let name = decode_description(body)?;
                let existing = self.senders[..self.sender_count].iter().position(|n| n.id == header.sender);
                let index = match existing {
                    Some(index) => index,
                    None if self.sender_count < VRPN_MAX_SENDERS => {
                        self.sender_count += 1;
                        self.sender_count - 1
                    }
                    None => {
                        self.overflowed = self.overflowed.saturating_add(1);
                        return Ok(());
                    }
                };
                let slot = &mut self.senders[index];
                slot.id = header.sender;
                slot.len = name.len() as u8;
                slot.bytes[..name.len()].copy_from_slice(name);
            }
            VRPN_TYPE_DESCRIPTION => {
                let pos_quat = decode_description(body)? == VRPN_POS_QUAT_TYPE;
                if pos_quat {
                    self.pos_quat_type = Some(header.sender);
                }
            }
            _ => {}
        }
        Ok(())
    }

    /// The id of the sender named `name`.
    pub fn sender_id(&self, name: &[u8]) -> Option<i32> {
        self.senders().find(|(_, n)| *n == name).map(|(id, _)| id)
    }

    /// The name of sender `id`.
    pub fn sender_name(&self, id: i32) -> Option<&[u8]> {
        self.senders().find(|(i, _)| *i == id).map(|(_, n)| n)
    }

    /// `(id, name)` of every sender described, in the order described.
    pub fn senders(&self) -> impl Iterator<Item = (i32, &[u8])> {
        self.senders[..self.sender_count].iter().map(|n| (n.id, &n.bytes[..usize::from(n.len)]))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_cookie_round_trips_and_other_versions_are_refused() {
        let cookie = encode_cookie();
        assert_eq!(&cookie[..19], b"vrpn: ver. 07.35  0");
        assert_eq!(check_cookie(&cookie), Ok(VrpnVersion { major: 7, minor: 35 }));
        let mut old = cookie;
        old[11..13].copy_from_slice(b"06");
        assert_eq!(check_cookie(&old), Err(VrpnError::WrongVersion { major: 6 }));
        assert_eq!(check_cookie(&[b'x'; VRPN_COOKIE_LEN]), Err(VrpnError::NotVrpn));
    }

    #[test]
    fn messages_round_trip_with_their_padding() {
        let value =
            VrpnPosQuat { sensor: 3, position_m: [0.1, -0.2, 1.5], quaternion_xyzw: [0.0, 0.0, 0.6, 0.8] };
        let header =
            VrpnHeader { body_len: 64, time_sec: 12, time_usec: 345, sender: 0, kind: 4, sequence: 9 };
        let mut out = [0u8; 256];
        let len = encode_message(&mut out, &header, &encode_pos_quat(&value)).unwrap();
        assert_eq!(len, 88);
        let (back, body, used) = split_message(&out[..len]).unwrap().unwrap();
        assert_eq!((back, used), (header, 88));
        assert_eq!(decode_pos_quat(body), Ok(value));
        assert_eq!(split_message(&out[..len - 1]), Ok(None), "incomplete");
        let len = encode_description(&mut out, VRPN_TYPE_DESCRIPTION, 4, VRPN_POS_QUAT_TYPE, 0).unwrap();
        assert_eq!(len, VRPN_HEADER_LEN + padded_len(4 + 22));
        let (header, body, _) = split_message(&out[..len]).unwrap().unwrap();
        let mut names = VrpnNames::default();
        names.describe(&header, body).unwrap();
        assert_eq!(names.pos_quat_type, Some(4));
    }

    #[test]
    fn bad_lengths_and_values_are_refused_with_their_codes() {
        let mut out = [0u8; 128];
        out[3] = 10;
        assert_eq!(split_message(&out).unwrap_err().code(), "bad_length");
        out[..4].copy_from_slice(&100_000u32.to_be_bytes());
        assert_eq!(split_message(&out).unwrap_err().code(), "too_long");
        assert_eq!(decode_pos_quat(&out[..63]).unwrap_err().code(), "bad_pos_quat");
        let mut body = encode_pos_quat(&VrpnPosQuat {
            sensor: 0,
            position_m: [0.0; 3],
            quaternion_xyzw: [0.0, 0.0, 0.0, 1.0],
        });
        body[8..16].copy_from_slice(&f64::NAN.to_be_bytes());
        assert_eq!(decode_pos_quat(&body).unwrap_err().code(), "non_finite");
        assert_eq!(
            decode_description(&[0, 0, 0, 3, b'a', b'b', b'c']).unwrap_err().code(),
            "bad_description"
        );
        assert_eq!(VRPN_ERROR_CODES.len(), 9);
    }

    #[test]
    fn senders_are_kept_by_id_up_to_the_capacity() {
        let mut names = VrpnNames::default();
        let mut out = [0u8; 256];
        for id in 0..(VRPN_MAX_SENDERS as i32 + 2) {
            let name = format!("Tracker{id}");
            let len = encode_description(&mut out, VRPN_SENDER_DESCRIPTION, id, name.as_bytes(), 0).unwrap();
            let (header, body, _) = split_message(&out[..len]).unwrap().unwrap();
            names.describe(&header, body).unwrap();
        }
        assert_eq!(names.overflowed, 2);
        assert_eq!(names.sender_id(b"Tracker5"), Some(5));
        assert_eq!(names.sender_name(7), Some(&b"Tracker7"[..]));
        assert_eq!(names.sender_id(b"Tracker40"), None);
    }
}
