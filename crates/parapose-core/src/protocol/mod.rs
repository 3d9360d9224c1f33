//! Wire-format codecs (docs/design.md §8), byte layouts in `docs/wire-formats.md`: no I/O, no
//! allocation, no panic on any input, so the real-time loop and its reader threads call them
//! directly.
//!
//! - [`CtrackEncoder`] / [`CtrackDecoder`]: the thesis's 77-byte ASCII tracker frame, encoded
//!   into a caller's buffer and decoded from a byte stream with resynchronisation and counts.
//! - [`PoseDatagram`]: the tracker's binary pose over UDP (sequence, capture time, status).
//! - [`ActuatorCommand`] / [`ActuatorState`]: the actuator exchange over UDP.
//! - [`MocapFrame`] / [`MocapBody`]: the rigid bodies a motion-capture protocol delivers (NatNet,
//!   VRPN, QTM RT), converted to SI and z-up, and the pose of one (relative to another).
//! - QTM RT ([`split_packet`], [`decode_data`], [`six_dof_body_names`]): Qualisys Track
//!   Manager's real-time packets, 6D bodies and body names.
//! - [`PoseBounds`]: the plausibility bounds decoded poses must satisfy.
//! - [`ProtocolError`]: why a value, frame or datagram was refused, with a stable code.
//!
//! Every value crosses the API in SI (m, rad, V); wire units (mm, degrees) are converted here.

mod actuator_datagram;
mod bounds;
mod ctrack;
mod ctrack_field;
mod envelope;
mod error;
mod mocap;
mod pose_datagram;
mod qtm;
mod qtm_xml;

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
pub use mocap::{MocapBody, MocapError, MocapFrame, UpAxis, MOCAP_MAX_BODIES, QUATERNION_NORM_TOLERANCE};
pub use pose_datagram::{PoseDatagram, TrackerStatus, POSE_DATAGRAM_LEN, POSE_DATAGRAM_MAGIC};
pub use qtm::{
    decode_data, decode_event, encode_command, packet_text, split_packet, QtmDataInfo, QtmError, QtmEvent,
    QtmPacket, QtmPacketType, QTM_COMPONENT_6D, QTM_COMPONENT_6D_RESIDUAL, QTM_ERROR_CODES, QTM_HEADER_LEN,
    QTM_LITTLE_ENDIAN_PORT, QTM_ROTATION_TOLERANCE, QTM_WELCOME,
};
pub use qtm_xml::{six_dof_body_names, QtmBodyName, QtmBodyNames};
