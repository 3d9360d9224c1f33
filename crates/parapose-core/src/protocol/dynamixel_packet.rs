//! Protocol 2.0 packets out: the constants, the CRC-16, [`PacketWriter`] (stuffing on the way) and
//! the `encode_*` functions; the codec's errors ([`DynamixelError`], [`StatusFault`]). See
//! [`dynamixel`](super::dynamixel).

#![cfg_attr(not(test), deny(clippy::unwrap_used, clippy::expect_used, clippy::panic))]

/// The four bytes every packet starts with (`FF FF FD` then the reserved `00`).
pub const DXL_HEADER: [u8; 4] = [0xFF, 0xFF, 0xFD, 0x00];
/// The id every servo obeys (and none answers, except to Ping, Sync Read, Bulk Read).
pub const DXL_BROADCAST_ID: u8 = 0xFE;
/// The highest id a servo can have.
pub const DXL_MAX_ID: u8 = 0xFC;
/// The most parameter bytes (before stuffing) this codec encodes or decodes in one packet: a Sync
/// Write of 4-byte values to 49 servos, a Sync Read of 250 servos.
pub const DXL_MAX_PARAMS: usize = 250;
/// The most bytes one packet can take on the wire within [`DXL_MAX_PARAMS`]: header, id, length,
/// instruction, the parameters stuffed at worst (one `FD` added per three bytes), CRC.
pub const DXL_MAX_PACKET_LEN: usize = 4 + 1 + 2 + 1 + DXL_MAX_PARAMS + DXL_MAX_PARAMS / 3 + 1 + 2;
/// Bytes of a packet besides its (stuffed) instruction, parameters: header 4, id 1, length 2, CRC 2.
pub const DXL_FRAMING_LEN: usize = 9;

/// Instruction codes (Protocol 2.0).
pub mod instruction {
    /// Ping: the servo answers with its model number (u16) and firmware version (u8).
    pub const PING: u8 = 0x01;
    /// Read `length` bytes from `address`.
    pub const READ: u8 = 0x02;
    /// Write bytes at `address`.
    pub const WRITE: u8 = 0x03;
    /// A status packet (the servo's answer).
    pub const STATUS: u8 = 0x55;
    /// Sync Read: the same `address`/`length` of several servos, each answering in id order.
    pub const SYNC_READ: u8 = 0x82;
    /// Sync Write: the same `address`/`length` to several servos, no answer.
    pub const SYNC_WRITE: u8 = 0x83;
    /// Fast Sync Read: one status packet for all servos (not used by Parapose's driver).
    pub const FAST_SYNC_READ: u8 = 0x8A;
}

/// The processing error bits 0–6 of a status packet's error byte (bit 7 is the alert).
#[derive(Clone, Copy, Debug, PartialEq, Eq, strum::IntoStaticStr)]
#[strum(serialize_all = "snake_case")]
pub enum StatusFault {
    /// 1: the instruction failed.
    ResultFail,
    /// 2: an undefined instruction, or Action without Reg Write.
    InstructionError,
    /// 3: the servo found the packet's CRC wrong.
    CrcError,
    /// 4: the data to write is outside the item's range.
    DataRange,
    /// 5: the data is shorter than the item.
    DataLength,
    /// 6: the data is outside the limit the control table sets (e.g. position limits).
    DataLimit,
    /// 7: the item is read-only, write-only, or in EEPROM while the torque is on.
    Access,
    /// Any other value of bits 0–6.
    Unknown,
}

/// Bit 7 of a status error byte: a hardware error is latched (the servo has turned its torque off).
pub const DXL_ALERT_BIT: u8 = 0x80;

impl StatusFault {
    /// The fault of a status error byte, `None` when bits 0–6 are clear.
    pub fn from_error_byte(error: u8) -> Option<StatusFault> {
        Some(match error & !DXL_ALERT_BIT {
            0 => return None,
            1 => StatusFault::ResultFail,
            2 => StatusFault::InstructionError,
            3 => StatusFault::CrcError,
            4 => StatusFault::DataRange,
            5 => StatusFault::DataLength,
            6 => StatusFault::DataLimit,
            7 => StatusFault::Access,
            _ => StatusFault::Unknown,
        })
    }

    /// The value of bits 0–6 that carries this fault (`Unknown`: 0x7F).
    pub fn error_byte(self) -> u8 {
        match self {
            StatusFault::ResultFail => 1,
            StatusFault::InstructionError => 2,
            StatusFault::CrcError => 3,
            StatusFault::DataRange => 4,
            StatusFault::DataLength => 5,
            StatusFault::DataLimit => 6,
            StatusFault::Access => 7,
            StatusFault::Unknown => 0x7F,
        }
    }

    /// Its stable snake-case name.
    pub fn code(self) -> &'static str {
        self.into()
    }
}

/// Why the codec refused to encode or decode a packet. Plain data: the real-time path can hold it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
pub enum DynamixelError {
    /// The caller's output buffer cannot hold the packet.
    #[error("Dynamixel packet needs {needed} bytes, the buffer holds {available}")]
    BufferTooSmall {
        /// Bytes needed so far.
        needed: usize,
        /// The buffer's size.
        available: usize,
    },
    /// More parameter bytes than [`DXL_MAX_PARAMS`].
    #[error("Dynamixel packet of more than {max} parameter bytes; send fewer servos per packet")]
    TooManyParams {
        /// The limit.
        max: usize,
    },
    /// An id above [`DXL_MAX_ID`] that is not the broadcast id, or broadcast where it makes no sense.
    #[error("Dynamixel id {id} is not a servo id (0 … 252)")]
    InvalidId {
        /// The id given.
        id: u8,
    },
    /// A Sync Write item width other than 1, 2 or 4 bytes, or values and ids of different counts.
    #[error("Dynamixel Sync Write of {width}-byte items for {ids} ids and {values} values; give one 1-, 2- or 4-byte value per id")]
    InvalidItems {
        /// The item width, bytes.
        width: usize,
        /// Ids given.
        ids: usize,
        /// Values given.
        values: usize,
    },
    /// A received packet's length field is below 3 or beyond what this codec decodes.
    #[error("Dynamixel packet declares length {declared}; 3 … {max} is decodable")]
    DeclaredLength {
        /// The length field.
        declared: u16,
        /// The largest accepted.
        max: u16,
    },
    /// A received packet's CRC does not match its bytes (corrupted on the line).
    #[error("Dynamixel packet CRC 0x{received:04x} received, 0x{computed:04x} computed (corrupted)")]
    CrcMismatch {
        /// The CRC field.
        received: u16,
        /// The CRC of the bytes received.
        computed: u16,
    },
    /// A received packet whose stuffing is wrong (`FF FF FD` not followed by `FD`) or whose body is
    /// empty or too long once unstuffed.
    #[error("Dynamixel packet body is not validly byte-stuffed")]
    BadStuffing,
    /// A status packet was expected and another instruction arrived (e.g. an echo of our own).
    #[error("Dynamixel packet of instruction 0x{instruction:02x} where a status packet (0x55) belongs")]
    NotStatus {
        /// The instruction received.
        instruction: u8,
    },
    /// A status packet without its error byte.
    #[error("Dynamixel status packet without an error byte")]
    EmptyStatus,
    /// A servo answered with a processing error.
    #[error("Dynamixel servo {id} answered with error {}: {}", fault.code(), fault_help(*fault))]
    Status {
        /// The servo.
        id: u8,
        /// The error.
        fault: StatusFault,
    },
    /// A status from another servo than the one asked.
    #[error("Dynamixel status from id {found} where id {expected} was asked")]
    UnexpectedId {
        /// The id asked.
        expected: u8,
        /// The id that answered.
        found: u8,
    },
    /// A status with another number of data bytes than asked.
    #[error("Dynamixel status of servo {id} carries {found} data bytes, {expected} were asked")]
    DataLength {
        /// The servo.
        id: u8,
        /// Bytes asked.
        expected: usize,
        /// Bytes received.
        found: usize,
    },
}

fn fault_help(fault: StatusFault) -> &'static str {
    match fault {
        StatusFault::ResultFail => "the servo could not process the instruction",
        StatusFault::InstructionError => "the servo does not know the instruction",
        StatusFault::CrcError => "the servo received a corrupted packet (check the wiring, baud rate)",
        StatusFault::DataRange => "the value is outside the item's range",
        StatusFault::DataLength => "the value is shorter than the item",
        StatusFault::DataLimit => "the value is outside the control table's limit",
        StatusFault::Access => "the item cannot be accessed so (read-only, or EEPROM with torque on)",
        StatusFault::Unknown => "an error code Protocol 2.0 does not define",
    }
}

impl DynamixelError {
    /// Stable machine-readable code (snake case); a servo's error is `status_` + its fault.
    pub fn code(&self) -> &'static str {
        match self {
            DynamixelError::BufferTooSmall { .. } => "buffer_too_small",
            DynamixelError::TooManyParams { .. } => "too_many_params",
            DynamixelError::InvalidId { .. } => "invalid_id",
            DynamixelError::InvalidItems { .. } => "invalid_items",
            DynamixelError::DeclaredLength { .. } => "declared_length",
            DynamixelError::CrcMismatch { .. } => "crc_mismatch",
            DynamixelError::BadStuffing => "bad_stuffing",
            DynamixelError::NotStatus { .. } => "not_status",
            DynamixelError::EmptyStatus => "empty_status",
            DynamixelError::Status { fault, .. } => match fault {
                StatusFault::ResultFail => "status_result_fail",
                StatusFault::InstructionError => "status_instruction_error",
                StatusFault::CrcError => "status_crc_error",
                StatusFault::DataRange => "status_data_range",
                StatusFault::DataLength => "status_data_length",
                StatusFault::DataLimit => "status_data_limit",
                StatusFault::Access => "status_access",
                StatusFault::Unknown => "status_unknown",
            },
            DynamixelError::UnexpectedId { .. } => "unexpected_id",
            DynamixelError::DataLength { .. } => "data_length",
        }
    }
}

/// Every code [`DynamixelError::code`] can return, for documentation and bindings.
pub const DYNAMIXEL_ERROR_CODES: [&str; 19] = [
    "buffer_too_small",
    "too_many_params",
    "invalid_id",
    "invalid_items",
    "declared_length",
    "crc_mismatch",
    "bad_stuffing",
    "not_status",
    "empty_status",
    "status_result_fail",
    "status_instruction_error",
    "status_crc_error",
    "status_data_range",
    "status_data_length",
    "status_data_limit",
    "status_access",
    "status_unknown",
    "unexpected_id",
    "data_length",
];

/// ROBOTIS's CRC-16 table (polynomial 0x8005), computed at compile time.
const CRC_TABLE: [u16; 256] = {
    let mut table = [0u16; 256];
    let mut i = 0;
    while i < 256 {
        let mut crc = (i as u16) << 8;
        let mut bit = 0;
        while bit < 8 {
            crc = if crc & 0x8000 != 0 { (crc << 1) ^ 0x8005 } else { crc << 1 };
            bit += 1;
        }
        table[i] = crc;
        i += 1;
    }
    table
};

/// The CRC-16 of `bytes` continuing from `crc` (0 to start), as ROBOTIS's `updateCRC`.
pub fn dxl_crc16(crc: u16, bytes: &[u8]) -> u16 {
    bytes.iter().fold(crc, |crc, &b| (crc << 8) ^ CRC_TABLE[usize::from(((crc >> 8) as u8) ^ b)])
}

/// A packet written into a caller's buffer byte by byte, stuffed on the way; [`finish`] sets its
/// length and CRC. Errors are sticky: the first one is returned by `finish`.
///
/// [`finish`]: PacketWriter::finish
#[derive(Debug)]
pub struct PacketWriter<'a> {
    out: &'a mut [u8],
    len: usize,
    params: usize,
    /// The last two body bytes before stuffing (the stuffing looks for `FF FF FD` in them).
    last: [u8; 2],
    error: Option<DynamixelError>,
}

impl<'a> PacketWriter<'a> {
    /// Start a packet to `id` (a servo or [`DXL_BROADCAST_ID`]) of `instruction` in `out`.
    pub fn new(out: &'a mut [u8], id: u8, instruction: u8) -> Self {
        let mut writer = Self { out, len: 0, params: 0, last: [0, 0], error: None };
        if id > DXL_MAX_ID && id != DXL_BROADCAST_ID {
            writer.error = Some(DynamixelError::InvalidId { id });
        }
        for byte in DXL_HEADER.into_iter().chain([id, 0, 0]) {
            writer.raw(byte);
        }
        writer.body(instruction);
        writer
    }

    fn raw(&mut self, byte: u8) {
        match self.out.get_mut(self.len) {
            Some(slot) => *slot = byte,
            None => {
                self.error.get_or_insert(DynamixelError::BufferTooSmall {
                    needed: self.len + 1,
                    available: self.out.len(),
                });
            }
        }
        self.len += 1;
    }

    fn body(&mut self, byte: u8) {
        self.raw(byte);
        if self.last == [0xFF, 0xFF] && byte == 0xFD {
            self.raw(0xFD);
        }
        self.last = [self.last[1], byte];
    }

    /// Append parameter bytes.
    pub fn push(&mut self, bytes: &[u8]) -> &mut Self {
        for &byte in bytes {
            self.params += 1;
            if self.params > DXL_MAX_PARAMS {
                self.error.get_or_insert(DynamixelError::TooManyParams { max: DXL_MAX_PARAMS });
                return self;
            }
            self.body(byte);
        }
        self
    }

    /// Set the length and CRC; the packet's size in `out`, bytes.
    pub fn finish(mut self) -> Result<usize, DynamixelError> {
        // Length: instruction + stuffed params + CRC = everything after the length field, + 2.
        let length = self.len - 7 + 2;
        self.raw(0);
        self.raw(0);
        if let Some(error) = self.error {
            return Err(error);
        }
        let total = self.len;
        let [low, high] = (length as u16).to_le_bytes();
        self.out[5] = low;
        self.out[6] = high;
        let [low, high] = dxl_crc16(0, &self.out[..total - 2]).to_le_bytes();
        self.out[total - 2] = low;
        self.out[total - 1] = high;
        Ok(total)
    }
}

/// Ping `id`; the packet's size, bytes.
pub fn encode_ping(id: u8, out: &mut [u8]) -> Result<usize, DynamixelError> {
    PacketWriter::new(out, id, instruction::PING).finish()
}

/// Read `length` bytes of `id`'s control table from `address`.
pub fn encode_read(id: u8, address: u16, length: u16, out: &mut [u8]) -> Result<usize, DynamixelError> {
    let mut w = PacketWriter::new(out, id, instruction::READ);
    w.push(&address.to_le_bytes()).push(&length.to_le_bytes());
    w.finish()
}

/// Write `data` into `id`'s control table at `address`.
pub fn encode_write(id: u8, address: u16, data: &[u8], out: &mut [u8]) -> Result<usize, DynamixelError> {
    let mut w = PacketWriter::new(out, id, instruction::WRITE);
    w.push(&address.to_le_bytes()).push(data);
    w.finish()
}

/// Sync Write `values[k]` (little-endian, `width` = 1, 2 or 4 bytes: the low bytes of the
/// two's-complement value) at `address` of servo `ids[k]`.
pub fn encode_sync_write(
    address: u16,
    width: usize,
    ids: &[u8],
    values: &[i32],
    out: &mut [u8],
) -> Result<usize, DynamixelError> {
    if !matches!(width, 1 | 2 | 4) || ids.len() != values.len() {
        return Err(DynamixelError::InvalidItems { width, ids: ids.len(), values: values.len() });
    }
    let mut w = PacketWriter::new(out, DXL_BROADCAST_ID, instruction::SYNC_WRITE);
    w.push(&address.to_le_bytes()).push(&(width as u16).to_le_bytes());
    for (&id, value) in ids.iter().zip(values) {
        if id > DXL_MAX_ID {
            return Err(DynamixelError::InvalidId { id });
        }
        w.push(&[id]).push(&value.to_le_bytes()[..width]);
    }
    w.finish()
}

/// Sync Read `length` bytes at `address` of `ids` (each answers with a status packet, in order).
pub fn encode_sync_read(
    address: u16,
    length: u16,
    ids: &[u8],
    out: &mut [u8],
) -> Result<usize, DynamixelError> {
    let mut w = PacketWriter::new(out, DXL_BROADCAST_ID, instruction::SYNC_READ);
    w.push(&address.to_le_bytes()).push(&length.to_le_bytes());
    for &id in ids {
        if id > DXL_MAX_ID {
            return Err(DynamixelError::InvalidId { id });
        }
        w.push(&[id]);
    }
    w.finish()
}

/// A status packet of servo `id` with error byte `error` and `data` (what a servo sends).
pub fn encode_status(id: u8, error: u8, data: &[u8], out: &mut [u8]) -> Result<usize, DynamixelError> {
    if id > DXL_MAX_ID {
        return Err(DynamixelError::InvalidId { id });
    }
    let mut w = PacketWriter::new(out, id, instruction::STATUS);
    w.push(&[error]).push(data);
    w.finish()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_crc_table_is_robotis_table() {
        // The first and last entries of ROBOTIS's table (dynamixel_sdk's updateCRC).
        assert_eq!(&CRC_TABLE[..8], &[0x0000, 0x8005, 0x800F, 0x000A, 0x801B, 0x001E, 0x0014, 0x8011]);
        assert_eq!(CRC_TABLE[255], 0x0202);
    }

    #[test]
    fn the_e_manual_ping_example_encodes() {
        // e-Manual, Protocol 2.0, Ping example: id 1 → FF FF FD 00 01 03 00 01 19 4E.
        let mut out = [0u8; 16];
        let n = encode_ping(1, &mut out).unwrap();
        assert_eq!(&out[..n], &[0xFF, 0xFF, 0xFD, 0x00, 0x01, 0x03, 0x00, 0x01, 0x19, 0x4E]);
    }

    #[test]
    fn a_header_in_the_body_is_stuffed() {
        let mut out = [0u8; 32];
        let n = encode_write(1, 116, &[0xFF, 0xFF, 0xFD, 0x00], &mut out).unwrap();
        // instruction 03, address 74 00, then FF FF FD FD 00; length 1 + 7 + 2 = 10.
        assert_eq!(&out[4..7], &[1, 10, 0]);
        assert_eq!(&out[7..15], &[0x03, 116, 0, 0xFF, 0xFF, 0xFD, 0xFD, 0x00]);
        assert_eq!(n, 17);
    }

    #[test]
    fn bad_arguments_are_refused() {
        let mut small = [0u8; 8];
        assert_eq!(encode_ping(1, &mut small).unwrap_err().code(), "buffer_too_small");
        let mut out = [0u8; 64];
        assert_eq!(encode_ping(0xFD, &mut out).unwrap_err().code(), "invalid_id");
        assert_eq!(encode_sync_write(116, 3, &[1], &[0], &mut out).unwrap_err().code(), "invalid_items");
        assert_eq!(encode_sync_write(116, 4, &[1, 2], &[0], &mut out).unwrap_err().code(), "invalid_items");
        let mut big = [0u8; 1024];
        let data = [0u8; DXL_MAX_PARAMS];
        assert_eq!(encode_write(1, 0, &data, &mut big).unwrap_err().code(), "too_many_params");
    }
}
