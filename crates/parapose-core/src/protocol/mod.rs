//! Wire-format codecs (docs/design.md §8), byte layouts in `docs/wire-formats.md`: no I/O, no
//! allocation, no panic on any input, so the real-time loop and its reader threads call them
//! directly.
//!
//! - [`CtrackEncoder`] / [`CtrackDecoder`]: the thesis's 77-byte ASCII tracker frame, encoded
//!   into a caller's buffer and decoded from a byte stream with resynchronisation and counts.
//! - [`PoseDatagram`]: the tracker's binary pose over UDP (sequence, capture time, status).
//! - [`ActuatorCommand`] / [`ActuatorState`]: the actuator exchange over UDP.
//! - [`dynamixel`]: ROBOTIS Dynamixel Protocol 2.0 instruction and status packets.
//! - [`PoseBounds`]: the plausibility bounds decoded poses must satisfy.
//! - [`ProtocolError`]: why a value, frame or datagram was refused, with a stable code.
//!
//! Every value crosses the API in SI (m, rad, V); wire units (mm, degrees) are converted here.

mod actuator_datagram;
mod bounds;
mod ctrack;
mod ctrack_field;
pub mod dynamixel;
mod dynamixel_decode;
mod dynamixel_packet;
mod envelope;
mod error;
mod pose_datagram;

pub use actuator_datagram::{
    ActuatorCommand, ActuatorState, CommandMode, StateFlags, ACTUATOR_COMMAND_LEN, ACTUATOR_COMMAND_MAGIC,
    ACTUATOR_STATE_LEN, ACTUATOR_STATE_MAGIC,
};
pub use bounds::PoseBounds;
pub use ctrack::{
    AngleUnit, CtrackDecoder, CtrackEncoder, CtrackEvent, CtrackFormat, CtrackStats, CTRACK_FRAME_LEN,
    CTRACK_HEADER,
};
pub use ctrack_field::FIELD_WIDTH as CTRACK_FIELD_WIDTH;
pub use envelope::{DATAGRAM_CRC_LEN, DATAGRAM_HEADER_LEN, DATAGRAM_VERSION};
pub use error::{ProtocolError, PROTOCOL_ERROR_CODES};
pub use pose_datagram::{PoseDatagram, TrackerStatus, POSE_DATAGRAM_LEN, POSE_DATAGRAM_MAGIC};
