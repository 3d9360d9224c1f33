//! The tracker's binary pose datagram (docs/design.md §8): one pose per UDP datagram, with a
//! sequence number, the capture time and a status, sealed by a CRC-32 ([`PoseDatagram`]).
//!
//! | offset | size | field |
//! |---|---|---|
//! | 0 | 4 | magic `PPTK` |
//! | 4 | 1 | version 1 |
//! | 5 | 1 | status ([`TrackerStatus`]: 0 ok, 1 degraded, 2 lost) |
//! | 6 | 2 | length 76, u16 |
//! | 8 | 8 | sequence, u64 |
//! | 16 | 8 | capture time, ns on the sender's monotonic clock, u64 |
//! | 24 | 48 | x, y, z (m), alpha, beta, gamma (rad), f64 each |
//! | 72 | 4 | CRC-32 of bytes 0–71, u32 |

use super::bounds::PoseBounds;
use super::envelope::{open, read_six_finite, read_u64, seal, write_six_finite, Message};
use super::error::ProtocolError;

/// Size of a pose datagram, bytes.
pub const POSE_DATAGRAM_LEN: usize = 76;
/// Magic of a pose datagram.
pub const POSE_DATAGRAM_MAGIC: [u8; 4] = *b"PPTK";

const MESSAGE: Message = Message { name: "pose", magic: POSE_DATAGRAM_MAGIC, len: POSE_DATAGRAM_LEN };
const BODY_LEN: usize = 64;

/// How much the tracker trusts the pose it sends.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, strum::IntoStaticStr)]
#[strum(serialize_all = "snake_case")]
#[repr(u8)]
pub enum TrackerStatus {
    /// A measured pose.
    #[default]
    Ok = 0,
    /// A measured pose of reduced quality (e.g. some targets occluded).
    Degraded = 1,
    /// No pose this cycle (targets lost); the six values carry no meaning and are not checked
    /// against the bounds. The tracker is alive, which a missing datagram would not say.
    Lost = 2,
}

impl TrackerStatus {
    /// The status of a status byte.
    pub fn from_byte(byte: u8) -> Result<Self, ProtocolError> {
        match byte {
            0 => Ok(Self::Ok),
            1 => Ok(Self::Degraded),
            2 => Ok(Self::Lost),
            found => Err(ProtocolError::UnknownStatus { found }),
        }
    }

    /// Stable name (`"ok"`, `"degraded"`, `"lost"`).
    pub fn name(self) -> &'static str {
        self.into()
    }
}

/// One pose sample of a tracker.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PoseDatagram {
    /// Sequence number, one more per sample sent (wraps at 2⁶⁴); gaps show lost datagrams.
    pub sequence: u64,
    /// When the pose was captured, ns on the sender's monotonic clock.
    pub capture_time_ns: u64,
    /// How much the pose is to be trusted.
    pub status: TrackerStatus,
    /// x, y, z (m), alpha, beta, gamma (rad).
    pub pose: [f64; 6],
}

impl PoseDatagram {
    /// Writes the datagram into `out`; refuses a non-finite pose component (`out` untouched).
    pub fn encode(&self, out: &mut [u8; POSE_DATAGRAM_LEN]) -> Result<(), ProtocolError> {
        let mut body = [0u8; BODY_LEN];
        body[..8].copy_from_slice(&self.sequence.to_le_bytes());
        body[8..16].copy_from_slice(&self.capture_time_ns.to_le_bytes());
        write_six_finite(&self.pose, &mut body, 16)?;
        seal(MESSAGE, self.status as u8, &body, out);
        Ok(())
    }

    /// Reads a datagram, refusing a wrong length, magic, version or CRC, an unknown status, a
    /// non-finite value, and (unless the status is [`TrackerStatus::Lost`]) a pose outside
    /// `bounds`.
    pub fn decode(bytes: &[u8], bounds: &PoseBounds) -> Result<Self, ProtocolError> {
        let (status_byte, body) = open(MESSAGE, bytes)?;
        let status = TrackerStatus::from_byte(status_byte)?;
        let pose = read_six_finite(body, 16)?;
        if status != TrackerStatus::Lost {
            bounds.check(&pose)?;
        }
        Ok(Self { sequence: read_u64(body, 0), capture_time_ns: read_u64(body, 8), status, pose })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_layout_is_the_documented_one() {
        let datagram = PoseDatagram {
            sequence: 0x0102_0304_0506_0708,
            capture_time_ns: 1_000_000_007,
            status: TrackerStatus::Degraded,
            pose: [0.01, -0.02, 0.1985, 0.0175, -0.0175, 1.0],
        };
        let mut out = [0u8; POSE_DATAGRAM_LEN];
        datagram.encode(&mut out).unwrap();
        assert_eq!(&out[..8], b"PPTK\x01\x01\x4c\x00");
        assert_eq!(out[8..16], [8, 7, 6, 5, 4, 3, 2, 1]);
        assert_eq!(out[16..24], 1_000_000_007u64.to_le_bytes());
        assert_eq!(out[24..32], 0.01f64.to_le_bytes());
        assert_eq!(out[64..72], 1.0f64.to_le_bytes());
        assert_eq!(out[72..], crc32fast::hash(&out[..72]).to_le_bytes());
        assert_eq!(PoseDatagram::decode(&out, &PoseBounds::DEFAULT), Ok(datagram));
    }

    #[test]
    fn a_lost_pose_is_not_checked_against_the_bounds() {
        let mut out = [0u8; POSE_DATAGRAM_LEN];
        let lost = PoseDatagram { status: TrackerStatus::Lost, pose: [99.0; 6], ..Default::default() };
        lost.encode(&mut out).unwrap();
        assert_eq!(PoseDatagram::decode(&out, &PoseBounds::DEFAULT), Ok(lost));
        let ok = PoseDatagram { status: TrackerStatus::Ok, ..lost };
        ok.encode(&mut out).unwrap();
        let error = PoseDatagram::decode(&out, &PoseBounds::DEFAULT).unwrap_err();
        assert_eq!(error.code(), "implausible_field");
    }

    #[test]
    fn non_finite_poses_are_not_encoded() {
        let mut out = [5u8; POSE_DATAGRAM_LEN];
        let nan = PoseDatagram { pose: [0.0, 0.0, f64::NAN, 0.0, 0.0, 0.0], ..Default::default() };
        assert_eq!(nan.encode(&mut out), Err(ProtocolError::NonFinite { index: 2 }));
        assert_eq!(out, [5u8; POSE_DATAGRAM_LEN]);
    }
}
