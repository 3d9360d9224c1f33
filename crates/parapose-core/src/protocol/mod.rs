//! Wire-format codecs (docs/design.md §8), byte layouts in `docs/wire-formats.md`: no I/O, no
//! allocation, no panic on any input, so the real-time loop and its reader threads call them
//! directly.
//!
//! - [`CtrackEncoder`] / [`CtrackDecoder`]: the thesis's 77-byte ASCII tracker frame, encoded
//!   into a caller's buffer and decoded from a byte stream with resynchronisation and counts.
//! - [`PoseDatagram`]: the tracker's binary pose over UDP (sequence, capture time, status).
//! - [`ActuatorCommand`] / [`ActuatorState`]: the actuator exchange over UDP.
//! - [`SetpointDatagram`]: a streamed platform pose setpoint over UDP (sequence, sender's time,
//!   pose, optional velocity).
//! - [`MocapFrame`] / [`MocapBody`]: the rigid bodies a motion-capture protocol delivers (NatNet,
//!   VRPN, QTM RT), converted to SI and z-up, and the pose of one (relative to another).
//! - [`NatNetFrameDecoder`], [`ServerInfo`], [`decode_model_definitions`], [`encode_request`]:
//!   OptiTrack Motive's NatNet 3.x/4.x (`natnet.rs`).
//! - VRPN ([`split_message`], [`decode_pos_quat`], [`VrpnNames`]): the mainline VRPN stream's
//!   cookie, message framing, descriptions and tracker poses.
//! - [`dynamixel`]: ROBOTIS Dynamixel Protocol 2.0 instruction and status packets.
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
pub mod dynamixel;
mod dynamixel_decode;
mod dynamixel_packet;
mod envelope;
mod error;
mod mocap;
mod natnet;
mod pose_datagram;
mod qtm;
mod qtm_xml;
mod setpoint_datagram;
mod vrpn;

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
pub use natnet::{
    decode_model_definitions, encode_request, message as natnet_message,
    split_message as split_natnet_message, ConnectionInfo, FrameSuffix, ModelDefinitionCounts, NatNetError,
    NatNetFrameDecoder, NatNetVersion, RigidBodyDescription, ServerInfo, NATNET_COMMAND_PORT,
    NATNET_DATA_PORT, NATNET_MULTICAST_GROUP, NATNET_REQUEST_MAX_LEN,
};
pub use pose_datagram::{PoseDatagram, TrackerStatus, POSE_DATAGRAM_LEN, POSE_DATAGRAM_MAGIC};
pub use qtm::{
    decode_data, decode_event, encode_command, packet_text, split_packet, QtmDataInfo, QtmError, QtmEvent,
    QtmPacket, QtmPacketType, QTM_COMPONENT_6D, QTM_COMPONENT_6D_RESIDUAL, QTM_ERROR_CODES, QTM_HEADER_LEN,
    QTM_LITTLE_ENDIAN_PORT, QTM_ROTATION_TOLERANCE, QTM_WELCOME,
};
pub use qtm_xml::{six_dof_body_names, QtmBodyName, QtmBodyNames};
pub use setpoint_datagram::{
    SetpointDatagram, SETPOINT_DATAGRAM_LEN, SETPOINT_DATAGRAM_MAGIC, SETPOINT_FLAGS_DEFINED,
    SETPOINT_FLAG_VELOCITY,
};
pub use vrpn::{
    check_cookie, check_time, decode_description, decode_pos_quat, encode_cookie, encode_description,
    encode_message, encode_pos_quat, padded_len, split_message, VrpnError, VrpnFramed, VrpnHeader, VrpnNames,
    VrpnPosQuat, VrpnVersion, VRPN_ALIGN, VRPN_COOKIE_LEN, VRPN_DEFAULT_PORT, VRPN_DISCONNECT_MESSAGE,
    VRPN_ERROR_CODES, VRPN_HEADER_LEN, VRPN_LOG_DESCRIPTION, VRPN_MAGIC, VRPN_MAJOR_VERSION,
    VRPN_MAX_BODY_LEN, VRPN_MAX_NAME_LEN, VRPN_MAX_SENDERS, VRPN_POS_QUAT_LEN, VRPN_POS_QUAT_TYPE,
    VRPN_SENDER_DESCRIPTION, VRPN_TYPE_DESCRIPTION, VRPN_UDP_DESCRIPTION,
};
