//! [`DynamixelActuators`]: six ROBOTIS Dynamixel servos (Protocol 2.0, the core's
//! [`dynamixel`](parapose_core::protocol::dynamixel) codec) on one serial bus — a U2D2 or any
//! half-duplex TTL/RS-485 adapter — in position control (`docs/drives.md`, "Dynamixel").
//!
//! **Open** ([`DynamixelConfig::open`](crate::drivers::dynamixel_setup::DynamixelConfig::open)): the joint mapping is checked (six
//! joints, distinct ids 0 … 252, direction ±1, ticks per revolution and transmission > 0), the
//! port opened at the baud rate (raw, 8N1), then for each servo in turn: Ping (it answers, with the
//! model number of the run file), Read hardware error status (none latched), torque off, operating
//! mode 3 (position), return delay time 0, read its position limits, torque on. Any refusal is a
//! [`DynamixelOpenError`] naming the servo and what to fix, before anything moves (and the servos
//! already set up are torqued off again).
//!
//! **Exchange** (per tick): one Sync Write of the six goal positions (4 bytes at 116) and one Sync
//! Read of the six present positions (4 bytes at 132), written in one go; the six status packets
//! are read until the deadline (`ppoll` on the port's descriptor, ns timeout, non-blocking reads
//! into fixed buffers: no allocation). A status missing by the deadline, corrupt (CRC, length,
//! stuffing), from the wrong servo, or carrying a processing error is [`IoFault::Timeout`]: a missed
//! reply, as a UDP datagram lost (the supervisor stops at the second in a row). A status with the
//! alert bit (a hardware error latched: the servo has turned its torque off) gives the state flag
//! [`STATE_FLAG_FAULT`], which the supervisor stops on. A goal outside the servo's position limits
//! is clamped into them and flagged [`STATE_FLAG_AT_LIMIT`].
//!
//! Joint angle (rad) = direction · (ticks − zero_ticks) / ticks_per_rev · 2π / ratio.
//!
//! **Torque off, always**: on drop (end of run, a stop, an error) a Sync Write of torque enable 0
//! to every servo, written twice and drained; the servos then hold no torque.
//!
//! Voltage-mode commands are refused ([`IoFault::Device`]): this driver runs the servos' own
//! position loop, so a run with a voltage controller is refused by the run file before it starts.

#![cfg_attr(not(test), deny(clippy::unwrap_used, clippy::expect_used, clippy::panic))]

use std::os::fd::{AsRawFd, RawFd};

use parapose_core::protocol::dynamixel::{
    encode_sync_read, encode_sync_write, DynamixelError, PacketDecoder, DXL_MAX_PACKET_LEN,
};
use parapose_core::LEG_COUNT;

use crate::drivers::io::{
    counters, ActuatorCommand, ActuatorIo, ActuatorState, CommandMode, Counter, IoFault, STATE_FLAG_AT_LIMIT,
    STATE_FLAG_FAULT,
};
use crate::time::clock::{monotonic_now_ns, NANOS_PER_SECOND};

/// XM430 control table addresses (e-Manual), shared with the emulator.
pub mod address {
    /// Model number, u16 (EEPROM).
    pub const MODEL_NUMBER: u16 = 0;
    /// Return delay time, u8, 2 µs a unit (EEPROM).
    pub const RETURN_DELAY_TIME: u16 = 9;
    /// Operating mode, u8 (EEPROM): 0 current, 1 velocity, 3 position, 4 extended position,
    /// 5 current-based position, 16 PWM.
    pub const OPERATING_MODE: u16 = 11;
    /// Max position limit, u32 (EEPROM).
    pub const MAX_POSITION_LIMIT: u16 = 48;
    /// Min position limit, u32 (EEPROM).
    pub const MIN_POSITION_LIMIT: u16 = 52;
    /// Torque enable, u8 (RAM).
    pub const TORQUE_ENABLE: u16 = 64;
    /// Hardware error status, u8 (RAM, read-only).
    pub const HARDWARE_ERROR_STATUS: u16 = 70;
    /// Goal position, i32 (RAM).
    pub const GOAL_POSITION: u16 = 116;
    /// Present position, i32 (RAM, read-only).
    pub const PRESENT_POSITION: u16 = 132;
}

/// Operating mode 3: position control (one revolution, within the position limits).
pub const POSITION_MODE: u8 = 3;

/// What the driver has counted.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct DynamixelStats {
    /// Exchanges attempted (state reads included).
    pub exchanges: u64,
    /// Exchanges answered by all six servos.
    pub replies: u64,
    /// Exchanges without six valid statuses by the deadline (missed replies).
    pub timeouts: u64,
    /// Packets refused by the decoder (CRC, length, stuffing).
    pub corrupt: u64,
    /// Statuses with a processing error, from the wrong servo or of the wrong size.
    pub status_errors: u64,
    /// Statuses with the alert bit (a hardware error latched).
    pub alerts: u64,
    /// Goal positions clamped into the servo's position limits.
    pub clamped: u64,
    /// Writes to the port that failed or did not finish by the deadline.
    pub write_errors: u64,
    /// Voltage-mode commands refused.
    pub refused_commands: u64,
}

impl DynamixelStats {
    /// The counts by stable name, for a report.
    pub fn counters(&self) -> Vec<(&'static str, Counter)> {
        counters!(self; exchanges, replies, timeouts, corrupt, status_errors, alerts, clamped, write_errors, refused_commands)
    }
}

/// One joint's servo and its mapping: joint rad = direction · (ticks − zero_ticks) /
/// ticks_per_rev · 2π / ratio.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DynamixelJoint {
    /// The servo's id on the bus (0 … 252).
    pub id: u8,
    /// Present position at joint angle 0, ticks.
    pub zero_ticks: i32,
    /// +1 or −1: whether the joint turns with the servo's positive direction.
    pub direction: i8,
    /// Encoder ticks per servo revolution (4096 for the X series).
    pub ticks_per_rev: u32,
    /// Servo revolutions per joint revolution (1: direct drive), > 0.
    pub ratio: f64,
}

impl Default for DynamixelJoint {
    /// Id 1, zero at the middle of an X-series revolution (2048), +1, 4096 ticks, direct.
    fn default() -> Self {
        Self { id: 1, zero_ticks: 2048, direction: 1, ticks_per_rev: 4096, ratio: 1.0 }
    }
}

impl DynamixelJoint {
    /// Ticks per joint radian, signed: direction · ticks_per_rev · ratio / 2π.
    pub fn ticks_per_rad(&self) -> f64 {
        f64::from(self.direction) * f64::from(self.ticks_per_rev) * self.ratio / std::f64::consts::TAU
    }

    /// The joint angle at `ticks`, rad.
    pub fn angle_rad(&self, ticks: i32) -> f64 {
        (f64::from(ticks) - f64::from(self.zero_ticks)) / self.ticks_per_rad()
    }

    /// The position of joint angle `angle_rad`, ticks (not rounded).
    pub fn ticks(&self, angle_rad: f64) -> f64 {
        f64::from(self.zero_ticks) + angle_rad * self.ticks_per_rad()
    }
}

/// One servo's mapping and limits, as opened.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Servo {
    pub(crate) joint: DynamixelJoint,
    pub(crate) min_ticks: i32,
    pub(crate) max_ticks: i32,
}

impl Servo {
    /// The goal of joint angle `angle_rad`, ticks, and whether it was clamped into the limits.
    pub(crate) fn goal_ticks(&self, angle_rad: f64) -> (i32, bool) {
        let ticks = self.joint.ticks(angle_rad).round();
        let clamped = ticks.clamp(f64::from(self.min_ticks), f64::from(self.max_ticks));
        // Finite (the supervisor's output guard) and within i32 after the clamp.
        (clamped as i32, clamped != ticks)
    }
}

/// Why a transaction failed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum BusFault {
    /// Nothing (or not everything) arrived by the deadline.
    Timeout,
    /// A packet was refused, or a status was wrong (error, id, size).
    Reply(DynamixelError),
    /// The port could not be written.
    Write,
}

/// The serial bus: the port, its buffers and decoder, the counts (shared by open and exchange).
pub(crate) struct Bus {
    pub(crate) port: serialport::TTYPort,
    pub(crate) tx: [u8; 2 * DXL_MAX_PACKET_LEN],
    rx: [u8; 256],
    decoder: PacketDecoder,
    /// The data of the statuses of the last transaction, 4 bytes each (at most six).
    pub(crate) data: [[u8; 4]; LEG_COUNT],
    /// Whether a status of the last transaction had the alert bit.
    pub(crate) alert: bool,
    pub(crate) stats: DynamixelStats,
}

impl std::fmt::Debug for Bus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Bus").field("stats", &self.stats).finish_non_exhaustive()
    }
}

/// Wait at most `timeout_ns` for `events` on `fd` (an interruption or failure just returns).
fn wait_fd(fd: RawFd, events: libc::c_short, timeout_ns: u64) {
    let mut pollfd = libc::pollfd { fd, events, revents: 0 };
    let timeout = libc::timespec {
        tv_sec: (timeout_ns / NANOS_PER_SECOND) as libc::time_t,
        tv_nsec: (timeout_ns % NANOS_PER_SECOND) as libc::c_long,
    };
    // SAFETY: one valid pollfd and timespec for the call; a null mask leaves signals as they are.
    unsafe {
        libc::ppoll(&mut pollfd, 1, &timeout, std::ptr::null());
    }
}

impl Bus {
    pub(crate) fn new(port: serialport::TTYPort) -> Self {
        Self {
            port,
            tx: [0; 2 * DXL_MAX_PACKET_LEN],
            rx: [0; 256],
            decoder: PacketDecoder::default(),
            data: [[0; 4]; LEG_COUNT],
            alert: false,
            stats: DynamixelStats::default(),
        }
    }

    /// Read what is pending, without waiting; the number of bytes (0: none, or an error).
    fn read_now(&mut self) -> usize {
        // SAFETY: `rx` is a valid writable buffer of its length; the descriptor is the port's.
        let n = unsafe { libc::read(self.port.as_raw_fd(), self.rx.as_mut_ptr().cast(), self.rx.len()) };
        usize::try_from(n).unwrap_or(0)
    }

    /// Write `tx[..len]` by `deadline_ns`.
    fn write_all(&mut self, len: usize, deadline_ns: u64) -> Result<(), BusFault> {
        let fd = self.port.as_raw_fd();
        let mut sent = 0;
        while sent < len {
            let rest = &self.tx[sent..len];
            // SAFETY: `rest` is a valid readable buffer of its length; the descriptor is the port's.
            let n = unsafe { libc::write(fd, rest.as_ptr().cast(), rest.len()) };
            match usize::try_from(n) {
                Ok(n) => sent += n,
                Err(_) if std::io::Error::last_os_error().kind() == std::io::ErrorKind::WouldBlock => {
                    let now_ns = monotonic_now_ns();
                    if now_ns >= deadline_ns {
                        return Err(BusFault::Write);
                    }
                    wait_fd(fd, libc::POLLOUT, deadline_ns - now_ns);
                }
                Err(_) if std::io::Error::last_os_error().kind() == std::io::ErrorKind::Interrupted => {}
                Err(_) => return Err(BusFault::Write),
            }
        }
        Ok(())
    }

    /// Send `tx[..len]` and take `ids.len()` statuses of `data_len` bytes (≤ 4), from `ids` in order,
    /// into `data`, by `deadline_ns`. Stale input is dropped first.
    pub(crate) fn transact(
        &mut self,
        len: usize,
        ids: &[u8],
        data_len: usize,
        deadline_ns: u64,
    ) -> Result<(), BusFault> {
        while self.read_now() > 0 {}
        self.decoder.clear();
        self.alert = false;
        if let Err(fault) = self.write_all(len, deadline_ns) {
            self.stats.write_errors += 1;
            return Err(fault);
        }
        let fd = self.port.as_raw_fd();
        let mut received = 0;
        while received < ids.len() {
            let n = self.read_now();
            if n == 0 {
                let now_ns = monotonic_now_ns();
                if now_ns >= deadline_ns {
                    return Err(BusFault::Timeout);
                }
                wait_fd(fd, libc::POLLIN, deadline_ns - now_ns);
                continue;
            }
            let mut rest = &self.rx[..n];
            while !rest.is_empty() {
                let taken = self.decoder.feed(rest);
                rest = &rest[taken..];
                while let Some(packet) = self.decoder.next_packet() {
                    let Some(&id) = ids.get(received) else { return Ok(()) };
                    let status = packet.and_then(|p| {
                        let status = p.status()?;
                        let data = status.answer(id, data_len)?;
                        let mut out = [0u8; 4];
                        let width = data.len().min(4);
                        out[..width].copy_from_slice(&data[..width]);
                        Ok((out, status.alert()))
                    });
                    match status {
                        Ok((data, alert)) => {
                            if let Some(slot) = self.data.get_mut(received) {
                                *slot = data;
                            }
                            if alert {
                                self.alert = true;
                                self.stats.alerts += 1;
                            }
                            received += 1;
                        }
                        Err(
                            error @ (DynamixelError::CrcMismatch { .. }
                            | DynamixelError::DeclaredLength { .. }
                            | DynamixelError::BadStuffing),
                        ) => {
                            self.stats.corrupt += 1;
                            return Err(BusFault::Reply(error));
                        }
                        Err(error) => {
                            self.stats.status_errors += 1;
                            return Err(BusFault::Reply(error));
                        }
                    }
                }
            }
        }
        Ok(())
    }
}

/// The six servos (see the module doc).
#[derive(Debug)]
pub struct DynamixelActuators {
    /// Boxed: its buffers (~1.6 kB) would make every `ActuatorDriver` that large.
    pub(crate) bus: Box<Bus>,
    pub(crate) servos: [Servo; LEG_COUNT],
    pub(crate) ids: [u8; LEG_COUNT],
    pub(crate) device: String,
}

impl DynamixelActuators {
    /// The device path.
    pub fn device(&self) -> &str {
        &self.device
    }

    /// The counts so far.
    pub fn stats(&self) -> DynamixelStats {
        self.bus.stats
    }

    /// Sync Read the present positions (and write `goal_len` bytes of a Sync Write first).
    fn positions(&mut self, goal_len: usize, timeout_ns: u64) -> Result<ActuatorState, IoFault> {
        let deadline_ns = monotonic_now_ns().saturating_add(timeout_ns);
        self.bus.stats.exchanges += 1;
        let read = encode_sync_read(address::PRESENT_POSITION, 4, &self.ids, &mut self.bus.tx[goal_len..]);
        let Ok(read_len) = read else { return Err(IoFault::Device) };
        match self.bus.transact(goal_len + read_len, &self.ids, 4, deadline_ns) {
            Ok(()) => {}
            Err(BusFault::Write) => return Err(IoFault::Disconnected),
            Err(BusFault::Timeout | BusFault::Reply(_)) => {
                self.bus.stats.timeouts += 1;
                return Err(IoFault::Timeout);
            }
        }
        self.bus.stats.replies += 1;
        let angles_rad =
            std::array::from_fn(|i| self.servos[i].joint.angle_rad(i32::from_le_bytes(self.bus.data[i])));
        let flags = if self.bus.alert { STATE_FLAG_FAULT } else { 0 };
        Ok(ActuatorState { sequence: 0, angles_rad, voltages_v: [f64::NAN; LEG_COUNT], flags })
    }

    /// Torque off on every servo: a Sync Write of torque enable 0, twice, drained.
    pub(crate) fn torque_off(bus: &mut Bus, ids: &[u8]) {
        let zeros = [0i32; LEG_COUNT];
        let count = ids.len().min(LEG_COUNT);
        if let Ok(len) =
            encode_sync_write(address::TORQUE_ENABLE, 1, &ids[..count], &zeros[..count], &mut bus.tx)
        {
            for _ in 0..2 {
                let deadline_ns = monotonic_now_ns().saturating_add(20_000_000);
                if bus.write_all(len, deadline_ns).is_err() {
                    bus.stats.write_errors += 1;
                }
            }
            // SAFETY: tcdrain on the port's own descriptor.
            unsafe {
                libc::tcdrain(bus.port.as_raw_fd());
            }
        }
    }
}

impl Drop for DynamixelActuators {
    fn drop(&mut self) {
        DynamixelActuators::torque_off(&mut self.bus, &self.ids);
    }
}

impl ActuatorIo for DynamixelActuators {
    fn read_state(&mut self, timeout_ns: u64) -> Result<ActuatorState, IoFault> {
        self.positions(0, timeout_ns)
    }

    fn exchange(&mut self, command: &ActuatorCommand, timeout_ns: u64) -> Result<ActuatorState, IoFault> {
        if command.mode != CommandMode::Setpoint {
            self.bus.stats.refused_commands += 1;
            return Err(IoFault::Device);
        }
        let mut goals = [0i32; LEG_COUNT];
        let mut clamped = false;
        for ((goal, servo), angle) in goals.iter_mut().zip(&self.servos).zip(&command.values) {
            let (ticks, at_limit) = servo.goal_ticks(*angle);
            *goal = ticks;
            clamped |= at_limit;
        }
        self.bus.stats.clamped += u64::from(clamped);
        let write = encode_sync_write(address::GOAL_POSITION, 4, &self.ids, &goals, &mut self.bus.tx);
        let Ok(goal_len) = write else { return Err(IoFault::Device) };
        let mut state = self.positions(goal_len, timeout_ns)?;
        state.sequence = command.sequence;
        if clamped {
            state.flags |= STATE_FLAG_AT_LIMIT;
        }
        Ok(state)
    }
}
