//! ROBOTIS Dynamixel Protocol 2.0 (`docs/drives.md`, "Dynamixel"): instruction and status
//! packets encoded into a caller's buffer ([`PacketWriter`] and the `encode_*` functions) and
//! decoded from a byte stream ([`PacketDecoder`]), sans-io, without allocation or panic.
//!
//! A packet on the wire is `FF FF FD 00 | id | length (u16 LE) | instruction | parameters | CRC-16
//! (u16 LE)`, where `length` counts instruction, parameters and CRC after *byte stuffing*: inside
//! instruction and parameters every `FF FF FD` is followed by an extra `FD`, so that a header never
//! appears in a body. The CRC (ROBOTIS's CRC-16, polynomial 0x8005, initial 0, no reflection) covers
//! header to last parameter as sent (stuffed). A status packet is instruction 0x55 whose first
//! parameter is the servo's error byte: bit 7 the *alert* (a hardware error is latched: read
//! "Hardware Error Status"), bits 0–6 the processing error of the instruction answered
//! ([`StatusFault`]).
//!
//! Every refusal is a [`DynamixelError`] with a stable [`code`](DynamixelError::code).

#![cfg_attr(not(test), deny(clippy::unwrap_used, clippy::expect_used, clippy::panic))]

pub use super::dynamixel_decode::{Packet, PacketDecoder, PacketDecoderStats, StatusPacket};
pub use super::dynamixel_packet::{
    dxl_crc16, encode_ping, encode_read, encode_status, encode_sync_read, encode_sync_write, encode_write,
    instruction, DynamixelError, PacketWriter, StatusFault, DXL_ALERT_BIT, DXL_BROADCAST_ID, DXL_FRAMING_LEN,
    DXL_HEADER, DXL_MAX_ID, DXL_MAX_PACKET_LEN, DXL_MAX_PARAMS, DYNAMIXEL_ERROR_CODES,
};
