//! [`DynamixelEmulator`]: six Dynamixel XM430-W350 servos on a pseudo-terminal, with the digital
//! twin's plant behind their position loop (`parapose emulate robot --protocol dynamixel`).
//!
//! One thread. The pty's master is the bus; its slave's path ([`device`](DynamixelEmulator::device))
//! is what a client opens (Parapose's driver, `dynamixel-sdk`'s PortHandler). The plant
//! ([`SimulatedPlant`]: the twin's six actuators and the plant robot's FK) is stepped one period per
//! tick on absolute deadlines ([`FixedRate`]), each joint following its servo's goal position
//! (setpoint mode: the twin's own servo model is the position loop) while the servo's torque is
//! on, and holding its angle while it is off. Present position = the true joint angle in ticks
//! (each servo's mapping, as the run file's: `ticks = zero + direction · angle · ratio ·
//! ticks_per_rev / 2π`, rounded). Between ticks the thread waits in `ppoll` on the master and
//! answers every instruction packet at once:
//!
//! - Ping, Read, Write (control table of `dynamixel_servo.rs`: e-Manual addresses, read-only and
//!   EEPROM-with-torque-on refusals as access errors, operating mode and torque values checked as
//!   data range, goal position against the position limits as data limit), Sync Read (each listed
//!   servo answers in order), Sync Write (no answer; an item a Write would refuse is ignored);
//! - a packet the decoder refuses (CRC, length, stuffing) is counted and not answered; another
//!   instruction to one servo is an instruction error.
//!
//! With `pose_to`, each tick also sends the plant's true pose as a pose datagram (sequence = tick,
//! capture time = the tick's CLOCK_MONOTONIC wake-up) to that address: the side channel of the
//! tracker emulator, as the UDP robot emulator does.
//!
//! Faults to inject ([`DynamixelFaults`], shared, settable while running): a hardware error on a
//! servo (its status 70 set, torque off, the alert bit in every status it sends from then on, as a
//! real servo's shutdown), a processing error in every status of a servo, a mute servo, and a
//! corrupted CRC in every n-th status packet.

#![cfg_attr(not(test), deny(clippy::unwrap_used, clippy::expect_used, clippy::panic))]

use std::net::{SocketAddr, UdpSocket};
use std::os::fd::{AsRawFd, FromRawFd, OwnedFd};
use std::sync::atomic::{AtomicBool, AtomicU32, AtomicU8, Ordering};
use std::sync::Arc;

use parapose_core::legs::ParallelRobot;
use parapose_core::protocol::dynamixel::{
    encode_status, instruction, Packet, PacketDecoder, StatusFault, DXL_ALERT_BIT, DXL_BROADCAST_ID,
    DXL_MAX_PACKET_LEN,
};
use parapose_core::sim::PlantActuators;
use parapose_core::LEG_COUNT;

use crate::drivers::dynamixel::{address, DynamixelJoint};
use crate::drivers::dynamixel_servo::ServoTable;
use crate::drivers::emulator::send_true_pose;
use crate::drivers::io::{ActuatorCommand, ActuatorIo, CommandMode};
use crate::drivers::sim_plant::{SimulatedPlant, SimulatedPlantError};
use crate::time::clock::{monotonic_now_ns, seconds_to_ns, NANOS_PER_SECOND};
use crate::time::schedule::{apply_realtime, release_realtime, FixedRate, RealtimeOutcome, RealtimeRequest};
use crate::time::timing::{TimingStats, TimingSummary};

/// Plant steps at most in one tick after a stall (1 s at 1 kHz), as the UDP emulator.
const MAX_CATCH_UP_STEPS: u64 = 1000;
/// Room for the statuses of one instruction: six servos' of the largest packet.
const OUT_LEN: usize = LEG_COUNT * DXL_MAX_PACKET_LEN;

/// Faults to inject, per servo in joint order; shared with the thread that runs the emulator.
#[derive(Debug, Default)]
pub struct DynamixelFaults {
    /// Hardware error status bits to latch on the next tick (0: none); read and cleared then.
    pub hardware_error: [AtomicU8; LEG_COUNT],
    /// A processing error (bits 0–6) every status of the servo carries (0: none).
    pub status_error: [AtomicU8; LEG_COUNT],
    /// The servo does not answer.
    pub mute: [AtomicBool; LEG_COUNT],
    /// Corrupt the CRC of every n-th status packet sent (0: never).
    pub corrupt_every: AtomicU32,
}

/// How the emulator runs.
#[derive(Clone, Debug, PartialEq)]
pub struct DynamixelEmulatorConfig {
    /// Plant steps per second, Hz (finite, 1 … 20 000).
    pub rate_hz: f64,
    /// The model number the servos report (XM430-W350: 1020).
    pub model_number: u16,
    /// The six servos' ids and mappings, in joint order.
    pub joints: Vec<DynamixelJoint>,
    /// Where to send the true pose each tick (the tracker emulator), `None` = no side channel.
    pub pose_to: Option<SocketAddr>,
    /// What [`DynamixelEmulator::run`] asks of the OS for its thread.
    pub realtime: RealtimeRequest,
}

impl Default for DynamixelEmulatorConfig {
    /// 1 kHz, XM430-W350, ids 1 … 6 with the driver's default mapping.
    fn default() -> Self {
        Self {
            rate_hz: 1000.0,
            model_number: crate::drivers::dynamixel_servo::XM430_W350,
            joints: (1..=LEG_COUNT as u8)
                .map(|id| DynamixelJoint { id, ..DynamixelJoint::default() })
                .collect(),
            pose_to: None,
            realtime: RealtimeRequest::NONE,
        }
    }
}

/// Why a Dynamixel emulator could not be built.
#[derive(Debug, thiserror::Error)]
pub enum DynamixelEmulatorError {
    /// The rate is out of range.
    #[error("the emulator rate must be finite and within 1 … 20000 Hz, got {0} Hz")]
    Rate(f64),
    /// The joints are not six valid, distinct servos.
    #[error("the emulated servos: {0}")]
    Joints(String),
    /// The side-channel socket could not be set up.
    #[error("cannot open the pose side channel to {address}: {source}")]
    PoseChannel {
        /// The address asked for.
        address: SocketAddr,
        /// Why.
        source: std::io::Error,
    },
    /// The pseudo-terminal could not be created.
    #[error("cannot create the pseudo-terminal: {0}")]
    Pty(std::io::Error),
    /// The plant's home pose is out of reach.
    #[error("the plant's home pose is unreachable by leg {0} (inverse kinematics has no solution)")]
    Home(usize),
    /// The plant could not be built.
    #[error(transparent)]
    Plant(#[from] SimulatedPlantError),
}

/// What the emulator did (cumulative over runs).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct DynamixelEmulatorStats {
    /// Instruction packets decoded.
    pub packets: u64,
    /// Packets the decoder refused (CRC, length, stuffing), not answered.
    pub bad_packets: u64,
    /// Status packets sent.
    pub statuses: u64,
    /// Statuses carrying a processing error.
    pub error_statuses: u64,
    /// Statuses sent with a corrupted CRC (injected).
    pub corrupted: u64,
    /// Sync Writes received.
    pub sync_writes: u64,
    /// Sync Write items ignored (a Write would have been refused).
    pub ignored_items: u64,
    /// Bytes the pty could not take (nobody reading).
    pub dropped_output: u64,
    /// Pose datagrams sent on the side channel.
    pub pose_datagrams: u64,
    /// Pose datagrams that could not be sent (nobody listening yet).
    pub pose_errors: u64,
    /// Whether a plant step failed (the plant no longer moves).
    pub faulted: bool,
    /// Tick timing.
    pub timing: TimingSummary,
    /// What the OS gave the last run's thread.
    pub realtime: Option<RealtimeOutcome>,
}

/// The emulated servos (see the module documentation).
pub struct DynamixelEmulator {
    master: OwnedFd,
    /// Held open so that the master never sees the slave closed between clients.
    _slave: OwnedFd,
    device: String,
    plant: SimulatedPlant,
    joints: [DynamixelJoint; LEG_COUNT],
    tables: [ServoTable; LEG_COUNT],
    faults: Arc<DynamixelFaults>,
    pose_socket: Option<UdpSocket>,
    ticks: u64,
    decoder: PacketDecoder,
    /// The statuses answering one instruction, written to the pty in one go (as a USB adapter
    /// delivers a burst of bytes).
    out: [u8; OUT_LEN],
    out_len: usize,
    period_ns: u64,
    realtime: RealtimeRequest,
    stats: DynamixelEmulatorStats,
    timing: TimingStats,
}

/// The present position of joint angle `angle_rad` through `joint`'s mapping, ticks (the encoder
/// rounds; a plant that turned past i32 saturates).
fn ticks_of(joint: &DynamixelJoint, angle_rad: f64) -> i32 {
    joint.ticks(angle_rad).round() as i32
}

/// A non-blocking UDP socket connected to `address`.
fn pose_channel(address: SocketAddr) -> Result<UdpSocket, DynamixelEmulatorError> {
    let error = |source| DynamixelEmulatorError::PoseChannel { address, source };
    let any: SocketAddr = if address.is_ipv4() { ([0, 0, 0, 0], 0).into() } else { ([0u16; 8], 0).into() };
    let socket = UdpSocket::bind(any).map_err(error)?;
    socket.connect(address).map_err(error)?;
    socket.set_nonblocking(true).map_err(error)?;
    Ok(socket)
}

fn open_pty() -> Result<(OwnedFd, OwnedFd, String), std::io::Error> {
    let (mut master, mut slave) = (0, 0);
    // SAFETY: two valid out-pointers; a null name, termios and window size are allowed.
    let rc = unsafe {
        libc::openpty(&mut master, &mut slave, std::ptr::null_mut(), std::ptr::null(), std::ptr::null())
    };
    if rc != 0 {
        return Err(std::io::Error::last_os_error());
    }
    // SAFETY: openpty returned two fresh descriptors that nothing else owns.
    let (master, slave) = unsafe { (OwnedFd::from_raw_fd(master), OwnedFd::from_raw_fd(slave)) };
    // SAFETY: termios calls on the slave, fcntl on the master: descriptors owned here, `raw` valid.
    unsafe {
        let mut raw: libc::termios = std::mem::zeroed();
        if libc::tcgetattr(slave.as_raw_fd(), &mut raw) != 0 {
            return Err(std::io::Error::last_os_error());
        }
        libc::cfmakeraw(&mut raw);
        if libc::tcsetattr(slave.as_raw_fd(), libc::TCSANOW, &raw) != 0 {
            return Err(std::io::Error::last_os_error());
        }
        let flags = libc::fcntl(master.as_raw_fd(), libc::F_GETFL);
        if flags < 0 || libc::fcntl(master.as_raw_fd(), libc::F_SETFL, flags | libc::O_NONBLOCK) != 0 {
            return Err(std::io::Error::last_os_error());
        }
    }
    let path =
        std::fs::read_link(format!("/proc/self/fd/{}", slave.as_raw_fd()))?.to_string_lossy().into_owned();
    Ok((master, slave, path))
}

impl DynamixelEmulator {
    /// The plant robot `plant` with `actuators`, at rest at its home pose, behind six servos on a
    /// new pty.
    pub fn new(
        plant: ParallelRobot,
        actuators: &PlantActuators,
        config: &DynamixelEmulatorConfig,
    ) -> Result<Self, DynamixelEmulatorError> {
        if !(config.rate_hz.is_finite() && (1.0..=20_000.0).contains(&config.rate_hz)) {
            return Err(DynamixelEmulatorError::Rate(config.rate_hz));
        }
        let joints: [DynamixelJoint; LEG_COUNT] = config.joints.clone().try_into().map_err(|j: Vec<_>| {
            DynamixelEmulatorError::Joints(format!("{} given, one per leg ({LEG_COUNT}) needed", j.len()))
        })?;
        for (k, joint) in joints.iter().enumerate() {
            let valid = joint.id <= 0xFC
                && !joints[..k].iter().any(|j| j.id == joint.id)
                && matches!(joint.direction, 1 | -1)
                && joint.ticks_per_rev > 0
                && joint.ratio.is_finite()
                && joint.ratio > 0.0;
            if !valid {
                return Err(DynamixelEmulatorError::Joints(format!(
                    "joint {}: {joint:?} (ids distinct, 0 … 252; direction ±1; ticks_per_rev, ratio > 0)",
                    k + 1
                )));
            }
        }
        let home = plant.home();
        let ik = plant.inverse_kinematics(&home);
        if let Some(leg) = ik.joints.iter().position(|a| !a.is_finite()) {
            return Err(DynamixelEmulatorError::Home(leg + 1));
        }
        let dt_s = 1.0 / config.rate_hz;
        let plant = SimulatedPlant::new(plant, actuators, &ik.joints, &home, dt_s)?;
        let true_angles = plant.true_angles();
        let tables = std::array::from_fn(|i| {
            ServoTable::new(config.model_number, joints[i].id, ticks_of(&joints[i], true_angles[i]))
        });
        let pose_socket = config.pose_to.map(pose_channel).transpose()?;
        let (master, slave, device) = open_pty().map_err(DynamixelEmulatorError::Pty)?;
        let period_ns = seconds_to_ns(dt_s).max(1);
        Ok(Self {
            master,
            _slave: slave,
            device,
            plant,
            joints,
            tables,
            faults: Arc::new(DynamixelFaults::default()),
            pose_socket,
            ticks: 0,
            decoder: PacketDecoder::default(),
            out: [0; OUT_LEN],
            out_len: 0,
            period_ns,
            realtime: config.realtime,
            stats: DynamixelEmulatorStats::default(),
            timing: TimingStats::new(period_ns),
        })
    }

    /// The pty's slave path, for the client.
    pub fn device(&self) -> &str {
        &self.device
    }

    /// The fault injection switches (shared: set them from any thread).
    pub fn faults(&self) -> Arc<DynamixelFaults> {
        self.faults.clone()
    }

    /// The plant.
    pub fn plant(&self) -> &SimulatedPlant {
        &self.plant
    }

    /// Servo `joint`'s (0-based) control table.
    pub fn table(&self, joint: usize) -> Option<&ServoTable> {
        self.tables.get(joint)
    }

    /// The counts and tick timing so far.
    pub fn stats(&self) -> DynamixelEmulatorStats {
        DynamixelEmulatorStats { timing: self.timing.summary(), ..self.stats }
    }

    /// Run until `stop` is set (checked at least once per tick) or `duration_ns` has passed.
    pub fn run(&mut self, stop: &AtomicBool, duration_ns: Option<u64>) -> DynamixelEmulatorStats {
        let outcome = apply_realtime(&self.realtime);
        self.stats.realtime = Some(outcome);
        let mut schedule = FixedRate::start_now(self.period_ns);
        let end_ns = duration_ns.map(|d| monotonic_now_ns().saturating_add(d));
        while !stop.load(Ordering::Relaxed) {
            let now_ns = monotonic_now_ns();
            if end_ns.is_some_and(|end| now_ns >= end) {
                break;
            }
            if let Some(wake) = schedule.poll(now_ns) {
                self.timing.record_wake(wake.deadline_ns, wake.woke_ns, wake.skipped);
                self.tick(1 + wake.skipped.min(MAX_CATCH_UP_STEPS - 1));
                self.send_pose(wake.woke_ns);
                self.timing.record_end(wake.deadline_ns, wake.woke_ns, monotonic_now_ns());
                continue;
            }
            let until =
                end_ns.map_or(schedule.next_deadline_ns(), |end| end.min(schedule.next_deadline_ns()));
            self.wait_input(until.saturating_sub(now_ns));
            self.answer_input();
        }
        // What is already on the bus when the stop comes is still acted on, as real servos would:
        // a driver's last torque-off, written just before its owner stops the emulator, must land.
        self.answer_input();
        release_realtime(&outcome);
        self.stats()
    }

    /// The true pose to the side channel, captured at `now_ns`.
    fn send_pose(&mut self, now_ns: u64) {
        self.ticks += 1;
        let Some(side) = &self.pose_socket else { return };
        if send_true_pose(side, self.ticks, now_ns, self.plant.true_pose().to_array()) {
            self.stats.pose_datagrams += 1;
        } else {
            self.stats.pose_errors += 1;
        }
    }

    fn wait_input(&self, timeout_ns: u64) {
        let mut pollfd = libc::pollfd { fd: self.master.as_raw_fd(), events: libc::POLLIN, revents: 0 };
        let timeout = libc::timespec {
            tv_sec: (timeout_ns / NANOS_PER_SECOND) as libc::time_t,
            tv_nsec: (timeout_ns % NANOS_PER_SECOND) as libc::c_long,
        };
        // SAFETY: one valid pollfd and timespec; EINTR or an error returns early, the loop re-checks.
        unsafe {
            libc::ppoll(&mut pollfd, 1, &timeout, std::ptr::null());
        }
    }

    fn answer_input(&mut self) {
        let mut input = [0u8; 512];
        loop {
            // SAFETY: `input` is a valid writable buffer of its length; the master is ours.
            let n = unsafe { libc::read(self.master.as_raw_fd(), input.as_mut_ptr().cast(), input.len()) };
            let Ok(n @ 1..) = usize::try_from(n) else { return };
            let mut rest = &input[..n];
            while !rest.is_empty() {
                let taken = self.decoder.feed(rest);
                rest = &rest[taken..];
                while let Some(packet) = self.decoder.next_packet() {
                    match packet {
                        Ok(packet) => {
                            self.stats.packets += 1;
                            self.answer(&packet);
                            self.flush();
                        }
                        Err(_) => self.stats.bad_packets += 1,
                    }
                }
            }
        }
    }

    /// The joint index of servo `id`.
    fn joint_of(&self, id: u8) -> Option<usize> {
        self.joints.iter().position(|j| j.id == id)
    }

    fn answer(&mut self, packet: &Packet) {
        let params = packet.params();
        let word = |at: usize| params.get(at..at + 2).map(|b| u16::from_le_bytes([b[0], b[1]]));
        match (packet.instruction, packet.id) {
            (instruction::PING, DXL_BROADCAST_ID) => {
                for k in 0..LEG_COUNT {
                    self.ping(k);
                }
            }
            (instruction::SYNC_READ, DXL_BROADCAST_ID) => {
                let (Some(at), Some(length)) = (word(0), word(2)) else { return };
                for &id in params.get(4..).unwrap_or(&[]) {
                    if let Some(k) = self.joint_of(id) {
                        let result = self.tables[k].read(at, length).map(|d| {
                            let mut data = [0u8; 64];
                            let n = d.len().min(64);
                            data[..n].copy_from_slice(&d[..n]);
                            (data, n)
                        });
                        match result {
                            Ok((data, n)) => self.status(k, None, &data[..n]),
                            Err(fault) => self.status(k, Some(fault), &[]),
                        }
                    }
                }
            }
            (instruction::SYNC_WRITE, DXL_BROADCAST_ID) => {
                self.stats.sync_writes += 1;
                let (Some(at), Some(length)) = (word(0), word(2)) else { return };
                let item = 1 + usize::from(length);
                for chunk in params.get(4..).unwrap_or(&[]).chunks_exact(item.max(1)) {
                    if let Some(k) = self.joint_of(chunk[0]) {
                        if self.tables[k].write(at, &chunk[1..]).is_err() {
                            self.stats.ignored_items += 1;
                        }
                    }
                }
            }
            (_, DXL_BROADCAST_ID) => {}
            (code, id) => {
                let Some(k) = self.joint_of(id) else { return };
                match code {
                    instruction::PING => self.ping(k),
                    instruction::READ => {
                        let (Some(at), Some(length)) = (word(0), word(2)) else {
                            return self.status(k, Some(StatusFault::DataLength), &[]);
                        };
                        let mut data = [0u8; 64];
                        match self.tables[k].read(at, length.min(64)) {
                            Ok(d) => {
                                let n = d.len();
                                data[..n].copy_from_slice(d);
                                self.status(k, None, &data[..n]);
                            }
                            Err(fault) => self.status(k, Some(fault), &[]),
                        }
                    }
                    instruction::WRITE => {
                        let Some(at) = word(0) else {
                            return self.status(k, Some(StatusFault::DataLength), &[]);
                        };
                        let result = self.tables[k].write(at, &params[2..]);
                        self.status(k, result.err(), &[]);
                    }
                    _ => self.status(k, Some(StatusFault::InstructionError), &[]),
                }
            }
        }
    }

    fn ping(&mut self, k: usize) {
        let model = self.tables[k].byte(0);
        let data = [model, self.tables[k].byte(1), self.tables[k].byte(6)];
        self.status(k, None, &data);
    }

    /// Send servo `k`'s status with `fault` (or the injected one) and `data`.
    fn status(&mut self, k: usize, fault: Option<StatusFault>, data: &[u8]) {
        if self.faults.mute[k].load(Ordering::Relaxed) {
            return;
        }
        let injected = self.faults.status_error[k].load(Ordering::Relaxed) & !DXL_ALERT_BIT;
        let mut error = fault.map_or(injected, StatusFault::error_byte);
        if self.tables[k].byte(address::HARDWARE_ERROR_STATUS) != 0 {
            error |= DXL_ALERT_BIT;
        }
        let data = if error & !DXL_ALERT_BIT != 0 { &[][..] } else { data };
        let start = self.out_len;
        let Ok(n) = encode_status(self.joints[k].id, error, data, &mut self.out[start..]) else { return };
        self.out_len += n;
        self.stats.statuses += 1;
        self.stats.error_statuses += u64::from(error & !DXL_ALERT_BIT != 0);
        let every = u64::from(self.faults.corrupt_every.load(Ordering::Relaxed));
        if every > 0 && self.stats.statuses.is_multiple_of(every) {
            self.out[start + n - 1] ^= 0x5A;
            self.stats.corrupted += 1;
        }
    }

    /// Write the statuses answering the last instruction.
    fn flush(&mut self) {
        let n = std::mem::take(&mut self.out_len);
        if n == 0 {
            return;
        }
        // SAFETY: `out[..n]` is a valid readable buffer; the master is ours.
        let written = unsafe { libc::write(self.master.as_raw_fd(), self.out.as_ptr().cast(), n) };
        if usize::try_from(written).map_or(true, |w| w < n) {
            self.stats.dropped_output += 1;
        }
    }

    /// One tick: injected hardware errors latched, the plant stepped `steps` periods, present
    /// positions updated.
    fn tick(&mut self, steps: u64) {
        for (k, table) in self.tables.iter_mut().enumerate() {
            let bits = self.faults.hardware_error[k].swap(0, Ordering::Relaxed);
            if bits != 0 {
                table.set(
                    address::HARDWARE_ERROR_STATUS,
                    &[table.byte(address::HARDWARE_ERROR_STATUS) | bits],
                );
                table.set(address::TORQUE_ENABLE, &[0]);
            }
        }
        if self.stats.faulted {
            return;
        }
        let true_angles = self.plant.true_angles();
        let values = std::array::from_fn(|k| {
            let table = &self.tables[k];
            if table.torque_on() {
                self.joints[k].angle_rad(table.int(address::GOAL_POSITION))
            } else {
                true_angles[k]
            }
        });
        let command = ActuatorCommand { sequence: 0, mode: CommandMode::Setpoint, values };
        for _ in 0..steps {
            if self.plant.exchange(&command, 0).is_err() {
                self.stats.faulted = true;
                break;
            }
        }
        let true_angles = self.plant.true_angles();
        for (k, table) in self.tables.iter_mut().enumerate() {
            table.set(address::PRESENT_POSITION, &ticks_of(&self.joints[k], true_angles[k]).to_le_bytes());
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_mapping_round_trips() {
        let joint =
            DynamixelJoint { id: 1, zero_ticks: 1000, direction: -1, ticks_per_rev: 4096, ratio: 2.0 };
        let ticks = ticks_of(&joint, 0.3);
        assert_eq!(ticks, 1000 - (0.3 * 4096.0 * 2.0 / std::f64::consts::TAU).round() as i32);
        assert!((joint.angle_rad(ticks) - 0.3).abs() < std::f64::consts::TAU / 4096.0 / 2.0);
    }
}
