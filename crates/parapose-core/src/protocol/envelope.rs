//! The envelope shared by the binary datagrams: an 8-byte header (magic, version, a
//! message-specific byte, total length) in front of the body, and a CRC-32 behind it. All
//! integers and floats are little-endian.
//!
//! | offset | size | field |
//! |---|---|---|
//! | 0 | 4 | magic, 4 ASCII bytes naming the message |
//! | 4 | 1 | version ([`DATAGRAM_VERSION`]) |
//! | 5 | 1 | message-specific byte (status, mode or flags) |
//! | 6 | 2 | total length in bytes, u16 |
//! | 8 | n | body |
//! | 8 + n | 4 | CRC-32 (IEEE 802.3, as `zlib.crc32`) of bytes `0 .. 8 + n`, u32 |
//!
//! A datagram is checked in this order, so that the error says the most useful thing: size at
//! least a header, magic, version, declared length, actual length, CRC.

use super::error::ProtocolError;

/// The version of every datagram this build writes and reads.
pub const DATAGRAM_VERSION: u8 = 1;
/// Size of the envelope's header, bytes.
pub const DATAGRAM_HEADER_LEN: usize = 8;
/// Size of the CRC-32 trailer, bytes.
pub const DATAGRAM_CRC_LEN: usize = 4;

/// What identifies one kind of datagram.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Message {
    /// Name in error messages (`"pose"`).
    pub name: &'static str,
    /// The four magic bytes.
    pub magic: [u8; 4],
    /// Total length, bytes.
    pub len: usize,
}

/// Writes the header (with `kind_byte`) and `body` into `out` and seals it with the CRC.
/// `out.len()` must be `message.len` and `body` fill the space between header and CRC.
pub(crate) fn seal(message: Message, kind_byte: u8, body: &[u8], out: &mut [u8]) {
    debug_assert_eq!(out.len(), message.len);
    debug_assert_eq!(body.len(), message.len - DATAGRAM_HEADER_LEN - DATAGRAM_CRC_LEN);
    let crc_at = message.len - DATAGRAM_CRC_LEN;
    out[..4].copy_from_slice(&message.magic);
    out[4] = DATAGRAM_VERSION;
    out[5] = kind_byte;
    out[6..8].copy_from_slice(&(message.len as u16).to_le_bytes());
    out[DATAGRAM_HEADER_LEN..crc_at].copy_from_slice(body);
    let crc = crc32fast::hash(&out[..crc_at]);
    out[crc_at..].copy_from_slice(&crc.to_le_bytes());
}

/// Checks the envelope of `bytes` as a `message`; on success the message-specific byte and the
/// body.
pub(crate) fn open(message: Message, bytes: &[u8]) -> Result<(u8, &[u8]), ProtocolError> {
    let expected = message.len as u16;
    let wrong_length = ProtocolError::WrongLength { message: message.name, expected, found: bytes.len() };
    let Some(header) = bytes.get(..DATAGRAM_HEADER_LEN) else {
        return Err(wrong_length);
    };
    let found = [header[0], header[1], header[2], header[3]];
    if found != message.magic {
        return Err(ProtocolError::BadMagic { message: message.name, expected: message.magic, found });
    }
    if header[4] != DATAGRAM_VERSION {
        return Err(ProtocolError::UnsupportedVersion {
            message: message.name,
            found: header[4],
            supported: DATAGRAM_VERSION,
        });
    }
    let declared = u16::from_le_bytes([header[6], header[7]]);
    if declared != expected {
        return Err(ProtocolError::DeclaredLength { message: message.name, declared, expected });
    }
    if bytes.len() != message.len {
        return Err(wrong_length);
    }
    let crc_at = message.len - DATAGRAM_CRC_LEN;
    let received = read_u32(bytes, crc_at);
    let computed = crc32fast::hash(&bytes[..crc_at]);
    if received != computed {
        return Err(ProtocolError::CrcMismatch { message: message.name, received, computed });
    }
    Ok((header[5], &bytes[DATAGRAM_HEADER_LEN..crc_at]))
}

/// The little-endian u32 at `offset` (0 past the end: callers index within checked lengths).
fn read_u32(bytes: &[u8], offset: usize) -> u32 {
    let mut word = [0u8; 4];
    if let Some(slice) = bytes.get(offset..offset + 4) {
        word.copy_from_slice(slice);
    }
    u32::from_le_bytes(word)
}

/// The little-endian u64 at `offset` of `body` (0 past the end).
pub(crate) fn read_u64(body: &[u8], offset: usize) -> u64 {
    let mut word = [0u8; 8];
    if let Some(slice) = body.get(offset..offset + 8) {
        word.copy_from_slice(slice);
    }
    u64::from_le_bytes(word)
}

/// Six little-endian f64 at `offset` of `body`, refused when one is NaN or infinite.
pub(crate) fn read_six_finite(body: &[u8], offset: usize) -> Result<[f64; 6], ProtocolError> {
    let mut values = [0.0; 6];
    for (index, value) in values.iter_mut().enumerate() {
        *value = f64::from_bits(read_u64(body, offset + 8 * index));
        if !value.is_finite() {
            return Err(ProtocolError::NonFinite { index: index as u8 });
        }
    }
    Ok(values)
}

/// Writes six f64 little-endian at `offset` of `body`, refused when one is NaN or infinite.
pub(crate) fn write_six_finite(
    values: &[f64; 6],
    body: &mut [u8],
    offset: usize,
) -> Result<(), ProtocolError> {
    for (index, value) in values.iter().enumerate() {
        if !value.is_finite() {
            return Err(ProtocolError::NonFinite { index: index as u8 });
        }
        let at = offset + 8 * index;
        body[at..at + 8].copy_from_slice(&value.to_le_bytes());
    }
    Ok(())
}
