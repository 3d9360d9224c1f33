//! The actuator datagrams (docs/design.md §8): the runtime's [`ActuatorCommand`] (six voltages or six
//! joint setpoints) and the robot's reply, [`ActuatorState`] (the six joint angles, the command
//! sequence echoed, flags), each sealed by a CRC-32.
//!
//! Command, 68 bytes:
//!
//! | offset | size | field |
//! |---|---|---|
//! | 0 | 4 | magic `PPAC` |
//! | 4 | 1 | version 1 |
//! | 5 | 1 | mode ([`CommandMode`]: 0 voltage, 1 setpoint) |
//! | 6 | 2 | length 68, u16 |
//! | 8 | 8 | sequence, u64 |
//! | 16 | 48 | six values, f64: V (voltage mode) or rad (setpoint mode), actuator 1 first |
//! | 64 | 4 | CRC-32 of bytes 0–63, u32 |
//!
//! State, 68 bytes:
//!
//! | offset | size | field |
//! |---|---|---|
//! | 0 | 4 | magic `PPAS` |
//! | 4 | 1 | version 1 |
//! | 5 | 1 | flags ([`StateFlags`]) |
//! | 6 | 2 | length 68, u16 |
//! | 8 | 8 | sequence of the command this replies to, u64 |
//! | 16 | 48 | six joint angles, rad, f64, actuator 1 first |
//! | 64 | 4 | CRC-32 of bytes 0–63, u32 |

use super::envelope::{open, read_six_finite, read_u64, seal, write_six_finite, Message};
use super::error::ProtocolError;

/// Size of an actuator command datagram, bytes.
pub const ACTUATOR_COMMAND_LEN: usize = 68;
/// Size of an actuator state datagram, bytes.
pub const ACTUATOR_STATE_LEN: usize = 68;
/// Magic of an actuator command.
pub const ACTUATOR_COMMAND_MAGIC: [u8; 4] = *b"PPAC";
/// Magic of an actuator state.
pub const ACTUATOR_STATE_MAGIC: [u8; 4] = *b"PPAS";

const COMMAND: Message =
    Message { name: "actuator command", magic: ACTUATOR_COMMAND_MAGIC, len: ACTUATOR_COMMAND_LEN };
const STATE: Message =
    Message { name: "actuator state", magic: ACTUATOR_STATE_MAGIC, len: ACTUATOR_STATE_LEN };
const BODY_LEN: usize = 56;

/// What the six values of a command are.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, strum::IntoStaticStr)]
#[strum(serialize_all = "snake_case")]
#[repr(u8)]
pub enum CommandMode {
    /// Motor voltages, V: the runtime closes the servo loop itself.
    #[default]
    Voltage = 0,
    /// Joint-angle setpoints, rad: the robot's own servo follows them.
    Setpoint = 1,
}

impl CommandMode {
    /// The mode of a mode byte.
    pub fn from_byte(byte: u8) -> Result<Self, ProtocolError> {
        match byte {
            0 => Ok(Self::Voltage),
            1 => Ok(Self::Setpoint),
            found => Err(ProtocolError::UnknownMode { found }),
        }
    }

    /// Stable name (`"voltage"`, `"setpoint"`).
    pub fn name(self) -> &'static str {
        self.into()
    }
}

/// One command of the runtime to the six actuators.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ActuatorCommand {
    /// Sequence number, one more per command (wraps at 2⁶⁴); the state echoes it.
    pub sequence: u64,
    /// What `values` are.
    pub mode: CommandMode,
    /// Six voltages (V) or joint setpoints (rad), actuator 1 first.
    pub values: [f64; 6],
}

impl ActuatorCommand {
    /// Writes the datagram into `out`; refuses a non-finite value (`out` untouched).
    pub fn encode(&self, out: &mut [u8; ACTUATOR_COMMAND_LEN]) -> Result<(), ProtocolError> {
        let mut body = [0u8; BODY_LEN];
        body[..8].copy_from_slice(&self.sequence.to_le_bytes());
        write_six_finite(&self.values, &mut body, 8)?;
        seal(COMMAND, self.mode as u8, &body, out);
        Ok(())
    }

    /// Reads a datagram, refusing a wrong length, magic, version or CRC, an unknown mode and a
    /// non-finite value.
    pub fn decode(bytes: &[u8]) -> Result<Self, ProtocolError> {
        let (mode_byte, body) = open(COMMAND, bytes)?;
        let mode = CommandMode::from_byte(mode_byte)?;
        let values = read_six_finite(body, 8)?;
        Ok(Self { sequence: read_u64(body, 0), mode, values })
    }
}

/// The flags of an actuator state: bits 0–2 defined, bits 3–7 reserved (must be 0).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct StateFlags(u8);

impl StateFlags {
    /// The robot side has a fault (amplifier, sensor) and is not following commands.
    pub const FAULT: StateFlags = StateFlags(1 << 0);
    /// At least one joint is at its limit: the command was clamped.
    pub const AT_LIMIT: StateFlags = StateFlags(1 << 1);
    /// The robot side is stopped (emergency stop or its own command watchdog) and holds.
    pub const STOPPED: StateFlags = StateFlags(1 << 2);
    /// The bits this version defines.
    pub const DEFINED: u8 = 0b0000_0111;
    /// No flag set.
    pub const NONE: StateFlags = StateFlags(0);

    /// The flags of a flags byte, refused when a reserved bit is set.
    pub fn from_bits(bits: u8) -> Result<Self, ProtocolError> {
        if bits & !Self::DEFINED != 0 {
            return Err(ProtocolError::ReservedFlags {
                message: "actuator state",
                found: bits,
                reserved: !Self::DEFINED,
            });
        }
        Ok(Self(bits))
    }

    /// The flags byte.
    pub fn bits(self) -> u8 {
        self.0
    }

    /// Whether every flag of `other` is set.
    pub fn contains(self, other: StateFlags) -> bool {
        self.0 & other.0 == other.0
    }

    /// `self` with the flags of `other` set too.
    pub fn with(self, other: StateFlags) -> StateFlags {
        StateFlags(self.0 | other.0)
    }
}

/// The robot's reply to a command.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ActuatorState {
    /// The sequence number of the command this replies to.
    pub sequence: u64,
    /// The six joint angles, rad, actuator 1 first.
    pub joint_angles_rad: [f64; 6],
    /// Faults and limits on the robot side.
    pub flags: StateFlags,
}

impl ActuatorState {
    /// Writes the datagram into `out`; refuses a non-finite angle (`out` untouched).
    pub fn encode(&self, out: &mut [u8; ACTUATOR_STATE_LEN]) -> Result<(), ProtocolError> {
        let mut body = [0u8; BODY_LEN];
        body[..8].copy_from_slice(&self.sequence.to_le_bytes());
        write_six_finite(&self.joint_angles_rad, &mut body, 8)?;
        seal(STATE, self.flags.bits(), &body, out);
        Ok(())
    }

    /// Reads a datagram, refusing a wrong length, magic, version or CRC, reserved flag bits and
    /// a non-finite angle.
    pub fn decode(bytes: &[u8]) -> Result<Self, ProtocolError> {
        let (flag_bits, body) = open(STATE, bytes)?;
        let flags = StateFlags::from_bits(flag_bits)?;
        let joint_angles_rad = read_six_finite(body, 8)?;
        Ok(Self { sequence: read_u64(body, 0), joint_angles_rad, flags })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_command_has_the_documented_layout() {
        let command = ActuatorCommand {
            sequence: 42,
            mode: CommandMode::Setpoint,
            values: [0.1, -0.2, 0.3, -0.4, 0.5, -0.6],
        };
        let mut out = [0u8; ACTUATOR_COMMAND_LEN];
        command.encode(&mut out).unwrap();
        assert_eq!(&out[..8], b"PPAC\x01\x01\x44\x00");
        assert_eq!(out[8..16], 42u64.to_le_bytes());
        assert_eq!(out[16..24], 0.1f64.to_le_bytes());
        assert_eq!(out[56..64], (-0.6f64).to_le_bytes());
        assert_eq!(out[64..], crc32fast::hash(&out[..64]).to_le_bytes());
        assert_eq!(ActuatorCommand::decode(&out), Ok(command));
    }

    #[test]
    fn a_state_is_not_a_command() {
        let state = ActuatorState {
            sequence: 7,
            joint_angles_rad: [0.01; 6],
            flags: StateFlags::FAULT.with(StateFlags::STOPPED),
        };
        let mut out = [0u8; ACTUATOR_STATE_LEN];
        state.encode(&mut out).unwrap();
        assert_eq!(&out[..8], b"PPAS\x01\x05\x44\x00");
        let decoded = ActuatorState::decode(&out).unwrap();
        assert_eq!(decoded, state);
        assert!(decoded.flags.contains(StateFlags::STOPPED) && !decoded.flags.contains(StateFlags::AT_LIMIT));
        assert_eq!(ActuatorCommand::decode(&out).unwrap_err().code(), "bad_magic");
    }

    #[test]
    fn unknown_modes_and_reserved_flags_are_refused_even_with_a_good_crc() {
        let mut out = [0u8; ACTUATOR_COMMAND_LEN];
        ActuatorCommand::default().encode(&mut out).unwrap();
        out[5] = 2;
        let crc = crc32fast::hash(&out[..64]);
        out[64..].copy_from_slice(&crc.to_le_bytes());
        assert_eq!(ActuatorCommand::decode(&out), Err(ProtocolError::UnknownMode { found: 2 }));
        let mut out = [0u8; ACTUATOR_STATE_LEN];
        ActuatorState::default().encode(&mut out).unwrap();
        out[5] = 0x10;
        let crc = crc32fast::hash(&out[..64]);
        out[64..].copy_from_slice(&crc.to_le_bytes());
        assert_eq!(ActuatorState::decode(&out).unwrap_err().code(), "reserved_flags");
    }
}
