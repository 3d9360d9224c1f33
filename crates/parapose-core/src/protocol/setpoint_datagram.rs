//! The streamed setpoint datagram (docs/design.md §12, issue 17): one platform pose setpoint per UDP
//! datagram from a planner or a robot controller, with a sequence number, the sender's timestamp,
//! the pose, an optional pose velocity, sealed by a CRC-32 ([`SetpointDatagram`]).
//!
//! | offset | size | field |
//! |---|---|---|
//! | 0 | 4 | magic `PPSP` |
//! | 4 | 1 | version 1 |
//! | 5 | 1 | flags: bit 0 velocity present, bits 1–7 reserved (0) |
//! | 6 | 2 | length 124, u16 |
//! | 8 | 8 | sequence, u64 |
//! | 16 | 8 | sender time, ns on the sender's monotonic clock, u64 |
//! | 24 | 48 | x, y, z (m), alpha, beta, gamma (rad), f64 each |
//! | 72 | 48 | ẋ, ẏ, ż (m/s), α̇, β̇, γ̇ (rad/s), f64 each (0 without the velocity flag) |
//! | 120 | 4 | CRC-32 of bytes 0–119, u32 |
//!
//! The twelve values are finite whatever the flags (a datagram without velocity carries what its
//! sender wrote there, zeros from this encoder, and decodes and re-encodes to the same bytes).

use super::bounds::PoseBounds;
use super::envelope::{open, read_six_finite, read_u64, seal, write_six_finite, Message};
use super::error::ProtocolError;

/// Size of a setpoint datagram, bytes.
pub const SETPOINT_DATAGRAM_LEN: usize = 124;
/// Magic of a setpoint datagram.
pub const SETPOINT_DATAGRAM_MAGIC: [u8; 4] = *b"PPSP";
/// Flag bit: the velocity field holds the pose's rate of change.
pub const SETPOINT_FLAG_VELOCITY: u8 = 1 << 0;
/// The flag bits this version defines.
pub const SETPOINT_FLAGS_DEFINED: u8 = SETPOINT_FLAG_VELOCITY;

const MESSAGE: Message =
    Message { name: "setpoint", magic: SETPOINT_DATAGRAM_MAGIC, len: SETPOINT_DATAGRAM_LEN };
const BODY_LEN: usize = 112;
/// Offset of the pose in the body.
const POSE_AT: usize = 16;
/// Offset of the velocity in the body.
const VELOCITY_AT: usize = 64;

/// One pose setpoint of a stream.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SetpointDatagram {
    /// Sequence number, one more per setpoint sent (wraps at 2⁶⁴); the receiver uses only
    /// setpoints newer than the last one it took, and counts gaps as lost datagrams.
    pub sequence: u64,
    /// The time the pose is for, ns on the sender's monotonic clock (a controller streaming its
    /// plan stamps the plan's time of the pose as it sends it); only differences are meaningful
    /// across machines.
    pub sender_time_ns: u64,
    /// x, y, z (m), alpha, beta, gamma (rad).
    pub pose: [f64; 6],
    /// d/dt of the six pose components (m/s, rad/s), or all zero without [`Self::has_velocity`].
    pub velocity: [f64; 6],
    /// Whether `velocity` is the pose's rate of change (flag bit 0); without it the receiver
    /// estimates the rate from successive setpoints.
    pub has_velocity: bool,
}

impl SetpointDatagram {
    /// A setpoint of `pose` at `sender_time_ns`, with `velocity` when given.
    pub fn new(sequence: u64, sender_time_ns: u64, pose: [f64; 6], velocity: Option<[f64; 6]>) -> Self {
        Self {
            sequence,
            sender_time_ns,
            pose,
            velocity: velocity.unwrap_or([0.0; 6]),
            has_velocity: velocity.is_some(),
        }
    }

    /// The velocity (m/s, rad/s), when the sender gave one.
    pub fn velocity(&self) -> Option<[f64; 6]> {
        self.has_velocity.then_some(self.velocity)
    }

    /// Writes the datagram into `out`; refuses a non-finite value (`out` untouched; the index
    /// is 0–5 for the pose, 6–11 for the velocity).
    pub fn encode(&self, out: &mut [u8; SETPOINT_DATAGRAM_LEN]) -> Result<(), ProtocolError> {
        let mut body = [0u8; BODY_LEN];
        body[..8].copy_from_slice(&self.sequence.to_le_bytes());
        body[8..16].copy_from_slice(&self.sender_time_ns.to_le_bytes());
        write_six_finite(&self.pose, &mut body, POSE_AT)?;
        write_six_finite(&self.velocity, &mut body, VELOCITY_AT).map_err(shift_to_velocity)?;
        let flags = if self.has_velocity { SETPOINT_FLAG_VELOCITY } else { 0 };
        seal(MESSAGE, flags, &body, out);
        Ok(())
    }

    /// Reads a datagram, refusing a wrong length, magic, version or CRC, a reserved flag bit, a
    /// non-finite value (index 0–5 the pose, 6–11 the velocity) and a pose outside `bounds`.
    pub fn decode(bytes: &[u8], bounds: &PoseBounds) -> Result<Self, ProtocolError> {
        let (flags, body) = open(MESSAGE, bytes)?;
        if flags & !SETPOINT_FLAGS_DEFINED != 0 {
            return Err(ProtocolError::ReservedFlags {
                message: MESSAGE.name,
                found: flags,
                reserved: !SETPOINT_FLAGS_DEFINED,
            });
        }
        let pose = read_six_finite(body, POSE_AT)?;
        let velocity = read_six_finite(body, VELOCITY_AT).map_err(shift_to_velocity)?;
        bounds.check(&pose)?;
        Ok(Self {
            sequence: read_u64(body, 0),
            sender_time_ns: read_u64(body, 8),
            pose,
            velocity,
            has_velocity: flags & SETPOINT_FLAG_VELOCITY != 0,
        })
    }
}

/// A non-finite error of the velocity's six values, indexed 6–11 as a component of the datagram.
fn shift_to_velocity(error: ProtocolError) -> ProtocolError {
    match error {
        ProtocolError::NonFinite { index } => ProtocolError::NonFinite { index: index + 6 },
        other => other,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> SetpointDatagram {
        SetpointDatagram::new(
            0x0102_0304_0506_0708,
            1_000_000_007,
            [0.01, -0.02, 0.1985, 0.0175, -0.0175, 1.0],
            Some([0.02, 0.0, -0.001, 0.0, 0.035, -0.01]),
        )
    }

    #[test]
    fn the_layout_is_the_documented_one() {
        let datagram = sample();
        let mut out = [0u8; SETPOINT_DATAGRAM_LEN];
        datagram.encode(&mut out).unwrap();
        assert_eq!(&out[..8], b"PPSP\x01\x01\x7c\x00");
        assert_eq!(out[8..16], [8, 7, 6, 5, 4, 3, 2, 1]);
        assert_eq!(out[16..24], 1_000_000_007u64.to_le_bytes());
        assert_eq!(out[24..32], 0.01f64.to_le_bytes());
        assert_eq!(out[64..72], 1.0f64.to_le_bytes());
        assert_eq!(out[72..80], 0.02f64.to_le_bytes());
        assert_eq!(out[112..120], (-0.01f64).to_le_bytes());
        assert_eq!(out[120..], crc32fast::hash(&out[..120]).to_le_bytes());
        assert_eq!(SetpointDatagram::decode(&out, &PoseBounds::DEFAULT), Ok(datagram));
    }

    #[test]
    fn without_velocity_the_flag_is_clear_and_the_field_zero() {
        let datagram = SetpointDatagram::new(1, 2, [0.0, 0.0, 0.2, 0.0, 0.0, 0.0], None);
        let mut out = [7u8; SETPOINT_DATAGRAM_LEN];
        datagram.encode(&mut out).unwrap();
        assert_eq!(out[5], 0);
        assert!(out[72..120].iter().all(|&b| b == 0));
        let decoded = SetpointDatagram::decode(&out, &PoseBounds::DEFAULT).unwrap();
        assert_eq!(decoded.velocity(), None);
    }

    #[test]
    fn reserved_flags_non_finite_velocity_and_implausible_poses_are_refused() {
        let mut out = [0u8; SETPOINT_DATAGRAM_LEN];
        sample().encode(&mut out).unwrap();
        out[5] = 0b10;
        let crc = crc32fast::hash(&out[..120]);
        out[120..].copy_from_slice(&crc.to_le_bytes());
        let error = SetpointDatagram::decode(&out, &PoseBounds::DEFAULT).unwrap_err();
        assert_eq!(error, ProtocolError::ReservedFlags { message: "setpoint", found: 2, reserved: 0xfe });

        let mut nan = sample();
        nan.velocity[4] = f64::NAN;
        assert_eq!(nan.encode(&mut out), Err(ProtocolError::NonFinite { index: 10 }));

        let mut far = sample();
        far.pose[2] = 9.0;
        far.encode(&mut out).unwrap();
        let error = SetpointDatagram::decode(&out, &PoseBounds::DEFAULT).unwrap_err();
        assert_eq!(error.code(), "implausible_field");
        assert_eq!(error.index(), Some(2));
    }

    #[test]
    fn a_pose_datagram_is_not_a_setpoint() {
        let mut out = [0u8; super::super::POSE_DATAGRAM_LEN];
        super::super::PoseDatagram::default().encode(&mut out).unwrap();
        let error = SetpointDatagram::decode(&out, &PoseBounds::DEFAULT).unwrap_err();
        assert_eq!(error.code(), "bad_magic");
    }
}
