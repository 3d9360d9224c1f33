//! The Protocol 2.0 packet decoder from a byte stream ([`PacketDecoder`]): header search with
//! resynchronisation, length check, CRC check, unstuffing; a status packet's error byte
//! ([`StatusPacket`]). No allocation (a fixed buffer of one packet), no panic on any input.

#![cfg_attr(not(test), deny(clippy::unwrap_used, clippy::expect_used, clippy::panic))]

use super::dynamixel_packet::{
    dxl_crc16, instruction, DynamixelError, StatusFault, DXL_ALERT_BIT, DXL_HEADER, DXL_MAX_PACKET_LEN,
    DXL_MAX_PARAMS,
};

/// One decoded packet (unstuffed), held by value.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Packet {
    /// The id field (the servo, or the broadcast id).
    pub id: u8,
    /// The instruction (0x55 for a status packet).
    pub instruction: u8,
    params_len: u8,
    params: [u8; DXL_MAX_PARAMS],
}

impl Packet {
    /// The parameters (unstuffed).
    pub fn params(&self) -> &[u8] {
        &self.params[..usize::from(self.params_len)]
    }

    /// The packet as a status packet: refuses another instruction or a missing error byte.
    pub fn status(&self) -> Result<StatusPacket<'_>, DynamixelError> {
        if self.instruction != instruction::STATUS {
            return Err(DynamixelError::NotStatus { instruction: self.instruction });
        }
        let (&error, data) = self.params().split_first().ok_or(DynamixelError::EmptyStatus)?;
        Ok(StatusPacket { id: self.id, error, data })
    }
}

/// A status packet's fields.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct StatusPacket<'a> {
    /// The servo that answered.
    pub id: u8,
    /// The error byte: bit 7 the alert, bits 0–6 the processing error.
    pub error: u8,
    /// The data (Read: the bytes read; Ping: model number u16 LE, firmware u8).
    pub data: &'a [u8],
}

impl StatusPacket<'_> {
    /// Whether the servo has a hardware error latched (bit 7).
    pub fn alert(&self) -> bool {
        self.error & DXL_ALERT_BIT != 0
    }

    /// The processing error, if any.
    pub fn fault(&self) -> Option<StatusFault> {
        StatusFault::from_error_byte(self.error)
    }

    /// The status's data as the answer of `expected_id` with `length` data bytes and no processing
    /// error (the alert is not an error here: check [`alert`](Self::alert)).
    pub fn answer(&self, expected_id: u8, length: usize) -> Result<&[u8], DynamixelError> {
        if self.id != expected_id {
            return Err(DynamixelError::UnexpectedId { expected: expected_id, found: self.id });
        }
        if let Some(fault) = self.fault() {
            return Err(DynamixelError::Status { id: self.id, fault });
        }
        if self.data.len() != length {
            return Err(DynamixelError::DataLength { id: self.id, expected: length, found: self.data.len() });
        }
        Ok(self.data)
    }
}

/// What a [`PacketDecoder`] has counted.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct PacketDecoderStats {
    /// Packets decoded.
    pub packets: u64,
    /// Bytes skipped while looking for a header.
    pub dropped_bytes: u64,
    /// Packets refused (length, CRC, stuffing).
    pub rejected: u64,
}

/// Decodes packets from a byte stream: [`feed`](Self::feed) bytes, then take packets with
/// [`next_packet`](Self::next_packet) until it returns `None`.
///
/// A byte that cannot start a header is dropped; a packet refused (length out of range, CRC,
/// stuffing) gives its error once and the search restarts one byte after its header, so a
/// packet hidden behind a false header is still found.
#[derive(Clone, Debug)]
pub struct PacketDecoder {
    buffer: [u8; DXL_MAX_PACKET_LEN],
    len: usize,
    stats: PacketDecoderStats,
}

impl Default for PacketDecoder {
    fn default() -> Self {
        Self { buffer: [0; DXL_MAX_PACKET_LEN], len: 0, stats: PacketDecoderStats::default() }
    }
}

/// The largest length field decodable: the buffer less header, id and the field itself.
const MAX_DECLARED: usize = DXL_MAX_PACKET_LEN - 7;

impl PacketDecoder {
    /// The counts so far.
    pub fn stats(&self) -> PacketDecoderStats {
        self.stats
    }

    /// Forget buffered bytes (e.g. before a new exchange).
    pub fn clear(&mut self) {
        self.len = 0;
    }

    /// Buffer as many of `bytes` as fit; returns how many were taken. Call
    /// [`next_packet`](Self::next_packet) until `None` before feeding the rest.
    pub fn feed(&mut self, bytes: &[u8]) -> usize {
        let room = self.buffer.len() - self.len;
        let n = room.min(bytes.len());
        self.buffer[self.len..self.len + n].copy_from_slice(&bytes[..n]);
        self.len += n;
        n
    }

    /// Drop the first `n` buffered bytes.
    fn consume(&mut self, n: usize) {
        let n = n.min(self.len);
        self.buffer.copy_within(n..self.len, 0);
        self.len -= n;
    }

    /// The next packet (or refusal) in the buffered bytes, `None` when more bytes are needed.
    pub fn next_packet(&mut self) -> Option<Result<Packet, DynamixelError>> {
        // Skip to the first byte that may start a header.
        let start = self.header_start();
        if start > 0 {
            self.stats.dropped_bytes += start as u64;
            self.consume(start);
        }
        if self.len < 7 {
            return None;
        }
        let declared = u16::from_le_bytes([self.buffer[5], self.buffer[6]]);
        if !(3..=MAX_DECLARED).contains(&usize::from(declared)) {
            return Some(Err(
                self.reject(DynamixelError::DeclaredLength { declared, max: MAX_DECLARED as u16 })
            ));
        }
        let total = 7 + usize::from(declared);
        if self.len < total {
            return None;
        }
        let received = u16::from_le_bytes([self.buffer[total - 2], self.buffer[total - 1]]);
        let computed = dxl_crc16(0, &self.buffer[..total - 2]);
        if received != computed {
            return Some(Err(self.reject(DynamixelError::CrcMismatch { received, computed })));
        }
        let decoded = unstuff(self.buffer[4], &self.buffer[7..total - 2]);
        Some(match decoded {
            Ok(packet) => {
                self.stats.packets += 1;
                self.consume(total);
                Ok(packet)
            }
            Err(error) => Err(self.reject(error)),
        })
    }

    /// Count a refusal and restart the search one byte after the refused header.
    fn reject(&mut self, error: DynamixelError) -> DynamixelError {
        self.stats.rejected += 1;
        self.stats.dropped_bytes += 1;
        self.consume(1);
        error
    }

    /// The offset of the first byte that starts (or, at the buffer's end, may start) a header.
    fn header_start(&self) -> usize {
        let bytes = &self.buffer[..self.len];
        (0..bytes.len())
            .find(|&i| {
                let tail = &bytes[i..];
                let n = tail.len().min(DXL_HEADER.len());
                tail[..n] == DXL_HEADER[..n]
            })
            .unwrap_or(bytes.len())
    }
}

/// The packet of `id` whose stuffed body (instruction, parameters) is `body`.
fn unstuff(id: u8, body: &[u8]) -> Result<Packet, DynamixelError> {
    let mut packet = Packet { id, instruction: 0, params_len: 0, params: [0; DXL_MAX_PARAMS] };
    let mut out = 0usize;
    let mut last = [0u8, 0u8];
    let mut skip_next = false;
    for &byte in body {
        if skip_next {
            skip_next = false;
            if byte != 0xFD {
                return Err(DynamixelError::BadStuffing);
            }
            // The stuffed FD does not count towards the next pattern.
            continue;
        }
        if out == 0 {
            packet.instruction = byte;
        } else {
            *packet.params.get_mut(out - 1).ok_or(DynamixelError::BadStuffing)? = byte;
        }
        out += 1;
        skip_next = last == [0xFF, 0xFF] && byte == 0xFD;
        last = [last[1], byte];
    }
    if out == 0 || skip_next {
        return Err(DynamixelError::BadStuffing);
    }
    packet.params_len = (out - 1) as u8;
    Ok(packet)
}

#[cfg(test)]
mod tests {
    use super::super::dynamixel_packet::{encode_status, encode_write};
    use super::*;

    fn decode_all(bytes: &[u8]) -> Vec<Result<Packet, DynamixelError>> {
        let mut decoder = PacketDecoder::default();
        let mut out = Vec::new();
        let mut rest = bytes;
        loop {
            let n = decoder.feed(rest);
            rest = &rest[n..];
            while let Some(event) = decoder.next_packet() {
                out.push(event);
            }
            if rest.is_empty() {
                return out;
            }
        }
    }

    #[test]
    fn the_e_manual_ping_status_decodes() {
        // e-Manual, Protocol 2.0 Ping example: id 1, model 1030 (0x0406), firmware 0x26.
        let bytes = [0xFF, 0xFF, 0xFD, 0x00, 0x01, 0x07, 0x00, 0x55, 0x00, 0x06, 0x04, 0x26, 0x65, 0x5D];
        let events = decode_all(&bytes);
        let packet = events[0].unwrap();
        let status = packet.status().unwrap();
        assert_eq!(status.answer(1, 3).unwrap(), &[0x06, 0x04, 0x26]);
        assert!(!status.alert());
    }

    #[test]
    fn garbage_and_corrupt_packets_are_skipped_and_the_next_one_found() {
        let mut stream = vec![0x00, 0xFF, 0x12, 0xFF, 0xFF];
        let mut out = [0u8; 64];
        let n = encode_status(3, 0x80, &[0xFF, 0xFF, 0xFD, 0x10], &mut out).unwrap();
        let mut corrupt = out[..n].to_vec();
        corrupt[9] ^= 0x01;
        stream.extend_from_slice(&corrupt);
        stream.extend_from_slice(&out[..n]);
        let events = decode_all(&stream);
        assert_eq!(events.len(), 2, "{events:?}");
        assert_eq!(events[0].unwrap_err().code(), "crc_mismatch");
        let packet = events[1].unwrap();
        let status = packet.status().unwrap();
        assert!(status.alert());
        assert_eq!(status.data, &[0xFF, 0xFF, 0xFD, 0x10]);
        assert_eq!(status.answer(3, 4).unwrap(), &[0xFF, 0xFF, 0xFD, 0x10]);
    }

    #[test]
    fn a_status_refuses_what_was_not_asked() {
        let mut out = [0u8; 64];
        let n = encode_status(2, 0x07, &[], &mut out).unwrap();
        let packet = decode_all(&out[..n])[0].unwrap();
        let status = packet.status().unwrap();
        assert_eq!(status.answer(2, 0).unwrap_err().code(), "status_access");
        let n = encode_status(2, 0, &[1, 2], &mut out).unwrap();
        let packet = decode_all(&out[..n])[0].unwrap();
        assert_eq!(packet.status().unwrap().answer(3, 2).unwrap_err().code(), "unexpected_id");
        assert_eq!(packet.status().unwrap().answer(2, 4).unwrap_err().code(), "data_length");
        let n = encode_write(1, 64, &[1], &mut out).unwrap();
        let packet = decode_all(&out[..n])[0].unwrap();
        assert_eq!(packet.status().unwrap_err().code(), "not_status");
        assert_eq!(packet.params(), &[64, 0, 1]);
    }

    #[test]
    fn out_of_range_lengths_and_bad_stuffing_are_refused() {
        let mut bytes = vec![0xFF, 0xFF, 0xFD, 0x00, 0x01, 0xFF, 0xFF];
        let events = decode_all(&bytes);
        assert_eq!(events[0].unwrap_err().code(), "declared_length");
        // A body with FF FF FD not followed by FD, with a valid CRC.
        bytes = vec![0xFF, 0xFF, 0xFD, 0x00, 0x01, 0x06, 0x00, 0x55, 0xFF, 0xFF, 0xFD];
        let crc = dxl_crc16(0, &bytes).to_le_bytes();
        bytes.extend_from_slice(&crc);
        assert_eq!(decode_all(&bytes)[0].unwrap_err().code(), "bad_stuffing");
    }
}
