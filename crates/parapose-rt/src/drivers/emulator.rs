//! [`RobotEmulator`]: the digital twin's plant in real time behind the actuator UDP protocol
//! (`docs/wire-formats.md`, actuator command and state), so the runtime can be tested through
//! real sockets against a separate process (`parapose emulate robot`).
//!
//! One thread, one UDP socket. The plant ([`SimulatedPlant`]: the core's six actuators and the
//! plant robot's FK) is stepped one period per tick on absolute deadlines ([`FixedRate`]); between
//! ticks the thread waits in `ppoll` on the socket, so every command datagram is answered at once,
//! whatever the tick phase:
//!
//! - a valid command is held (zero-order hold) and applied from the next tick on; the reply is an
//!   actuator state echoing its sequence with the potentiometer angles of the latest tick;
//! - a datagram that does not decode as a command (wrong size, magic, version, CRC, mode, a
//!   non-finite value) is refused: counted, never answered;
//! - before the first command, and while the command watchdog has tripped, the amplifiers output
//!   0 V: the actuators hold at rest.
//!
//! State flags: `FAULT` once a plant step failed (non-finite state, FK failure; latched, the plant
//! no longer moves), `STOPPED` while the watchdog holds the robot (no command for `watchdog_s`),
//! `AT_LIMIT` when the last setpoint command was clamped into the joint limits or a true joint
//! angle is outside them (voltage mode; the emulator models no mechanical end stop).
//!
//! With `pose_to`, each tick also sends the true platform pose as a pose datagram (sequence = tick,
//! capture time = the tick's CLOCK_MONOTONIC wake-up, ns) to that address: the side channel the
//! tracker emulator listens on.

#![cfg_attr(not(test), deny(clippy::unwrap_used, clippy::expect_used, clippy::panic))]

use std::io::ErrorKind;
use std::net::{SocketAddr, UdpSocket};
use std::os::fd::AsRawFd;
use std::sync::atomic::{AtomicBool, Ordering};

use parapose_core::legs::ParallelRobot;
use parapose_core::protocol::{
    ActuatorCommand as WireCommand, ActuatorState as WireState, CommandMode as WireMode, PoseDatagram,
    StateFlags, TrackerStatus, ACTUATOR_STATE_LEN, POSE_DATAGRAM_LEN,
};
use parapose_core::sim::PlantActuators;
use parapose_core::LEG_COUNT;

use crate::drivers::io::{ActuatorCommand, ActuatorIo, CommandMode};
use crate::drivers::sim_plant::{SimulatedPlant, SimulatedPlantError};
use crate::time::clock::{monotonic_now_ns, seconds_to_ns};
use crate::time::schedule::{apply_realtime, release_realtime, FixedRate, RealtimeOutcome, RealtimeRequest};
use crate::time::timing::{TimingStats, TimingSummary};

/// Plant steps taken at most in one tick after an overrun: skipped deadlines are caught up to this
/// many (1 s), the rest are lost and counted as skipped. A real plant's physics does not pause when
/// its emulator is not scheduled, so the emulator steps through every missed period with the held
/// command; with fewer (this was 10), each stall of a busy machine (a virtual machine's steal time
/// takes tens of ms) set the plant's time back for good, and a run's platform lagged its setpoint
/// by the sum of them — millimetres after a few seconds. One step costs ~20 µs, so even a 1 s
/// catch-up is a single 20 ms tick.
const MAX_CATCH_UP_STEPS: u64 = 1000;
/// Receive buffer, bytes: larger than any valid command, so an oversized datagram is seen as such.
const RECEIVE_BUFFER_LEN: usize = 256;

/// How the emulator runs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EmulatorConfig {
    /// Plant steps per second, Hz (finite, 1 … 20 000; the thesis robot's loop: 1000).
    pub rate_hz: f64,
    /// Where to send the true pose each tick (the tracker emulator), `None` = no side channel.
    pub pose_to: Option<SocketAddr>,
    /// Command watchdog, s: after the first command, no command for this long holds the robot at
    /// 0 V with `STOPPED` set until the next command; `f64::INFINITY` = no watchdog (> 0).
    pub watchdog_s: f64,
    /// What [`RobotEmulator::run`] asks of the OS for its thread (SCHED_FIFO, locked memory);
    /// refusals are reported in [`EmulatorStats::realtime`], never fatal.
    pub realtime: RealtimeRequest,
}

impl Default for EmulatorConfig {
    /// 1 kHz, no side channel, a 0.1 s watchdog, no real-time request.
    fn default() -> Self {
        Self { rate_hz: 1000.0, pose_to: None, watchdog_s: 0.1, realtime: RealtimeRequest::NONE }
    }
}

/// Why an emulator could not be built.
#[derive(Debug, thiserror::Error)]
pub enum EmulatorError {
    /// The rate is out of range.
    #[error("the emulator rate must be finite and within 1 … 20000 Hz, got {0} Hz")]
    Rate(f64),
    /// The watchdog is not > 0.
    #[error("the command watchdog must be > 0 s (inf for none), got {0} s")]
    Watchdog(f64),
    /// The socket could not be bound or set up.
    #[error("cannot bind the actuator UDP socket to {address}: {source}; pick a free port (or port 0)")]
    Bind {
        /// The address asked for.
        address: SocketAddr,
        /// Why.
        source: std::io::Error,
    },
    /// The side-channel socket could not be set up.
    #[error("cannot open the pose side channel to {address}: {source}")]
    PoseChannel {
        /// The address asked for.
        address: SocketAddr,
        /// Why.
        source: std::io::Error,
    },
    /// The plant's home pose is out of the plant's reach.
    #[error("the plant's home pose is unreachable by leg {0} (inverse kinematics has no solution)")]
    Home(usize),
    /// The plant could not be built.
    #[error(transparent)]
    Plant(#[from] SimulatedPlantError),
}

/// What a run of the emulator did (cumulative over runs).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct EmulatorStats {
    /// Valid command datagrams received (each was answered unless its reply failed to send).
    pub commands: u64,
    /// State queries (sequence 0) answered without applying them.
    pub queries: u64,
    /// State datagrams sent.
    pub replies: u64,
    /// Datagrams refused (not a valid actuator command), never answered.
    pub bad_datagrams: u64,
    /// Replies that could not be sent (socket error).
    pub reply_errors: u64,
    /// Pose datagrams sent on the side channel.
    pub pose_datagrams: u64,
    /// Pose datagrams that could not be sent (e.g. nobody listening yet: `ECONNREFUSED`).
    pub pose_errors: u64,
    /// Times the watchdog stopped the robot.
    pub watchdog_stops: u64,
    /// Setpoint commands clamped into the joint limits.
    pub clamped_commands: u64,
    /// Whether a plant step failed (the `FAULT` flag is latched).
    pub faulted: bool,
    /// Tick timing: ticks, period error, lateness, compute time, overruns, skipped deadlines.
    pub timing: TimingSummary,
    /// What the OS gave the last run's thread (`None` before the first run).
    pub realtime: Option<RealtimeOutcome>,
}

/// The emulated robot (see the module documentation).
pub struct RobotEmulator {
    socket: UdpSocket,
    pose_socket: Option<UdpSocket>,
    plant: SimulatedPlant,
    joint_limits_rad: [[f64; 2]; LEG_COUNT],
    period_ns: u64,
    realtime: RealtimeRequest,
    watchdog_ns: Option<u64>,
    held: Option<ActuatorCommand>,
    last_command_ns: u64,
    watchdog_tripped: bool,
    clamped: bool,
    measured_rad: [f64; LEG_COUNT],
    ticks: u64,
    stats: EmulatorStats,
    timing: TimingStats,
}

impl RobotEmulator {
    /// The plant robot `plant` with `actuators`, at rest at its home pose, answering on `bind`
    /// (port 0 = any free port; see [`address`](Self::address)).
    pub fn new(
        plant: ParallelRobot,
        actuators: &PlantActuators,
        bind: SocketAddr,
        config: &EmulatorConfig,
    ) -> Result<Self, EmulatorError> {
        if !(config.rate_hz.is_finite() && (1.0..=20_000.0).contains(&config.rate_hz)) {
            return Err(EmulatorError::Rate(config.rate_hz));
        }
        if config.watchdog_s.is_nan() || config.watchdog_s <= 0.0 {
            return Err(EmulatorError::Watchdog(config.watchdog_s));
        }
        let home = plant.home();
        let ik = plant.inverse_kinematics(&home);
        if let Some(leg) = ik.joints.iter().position(|a| !a.is_finite()) {
            return Err(EmulatorError::Home(leg + 1));
        }
        let dt_s = 1.0 / config.rate_hz;
        let joint_limits_rad = plant.joint_limits();
        let mut plant = SimulatedPlant::new(plant, actuators, &ik.joints, &home, dt_s)?;
        let measured_rad = plant.read_state(0).map(|s| s.angles_rad).unwrap_or(ik.joints);
        let bind_error = |source| EmulatorError::Bind { address: bind, source };
        let socket = UdpSocket::bind(bind).map_err(bind_error)?;
        socket.set_nonblocking(true).map_err(bind_error)?;
        let pose_socket = match config.pose_to {
            None => None,
            Some(address) => {
                let error = |source| EmulatorError::PoseChannel { address, source };
                let unspecified: SocketAddr =
                    if address.is_ipv4() { ([0, 0, 0, 0], 0).into() } else { ([0u16; 8], 0).into() };
                let side = UdpSocket::bind(unspecified).map_err(error)?;
                side.connect(address).map_err(error)?;
                side.set_nonblocking(true).map_err(error)?;
                Some(side)
            }
        };
        let period_ns = seconds_to_ns(dt_s).max(1);
        Ok(Self {
            socket,
            pose_socket,
            plant,
            joint_limits_rad,
            period_ns,
            realtime: config.realtime,
            watchdog_ns: config.watchdog_s.is_finite().then(|| seconds_to_ns(config.watchdog_s).max(1)),
            held: None,
            last_command_ns: 0,
            watchdog_tripped: false,
            clamped: false,
            measured_rad,
            ticks: 0,
            stats: EmulatorStats::default(),
            timing: TimingStats::new(period_ns),
        })
    }

    /// The address the actuator socket is bound to.
    pub fn address(&self) -> std::io::Result<SocketAddr> {
        self.socket.local_addr()
    }

    /// The plant (true pose, true angles, steps taken).
    pub fn plant(&self) -> &SimulatedPlant {
        &self.plant
    }

    /// The counts and tick timing so far.
    pub fn stats(&self) -> EmulatorStats {
        EmulatorStats { timing: self.timing.summary(), ..self.stats }
    }

    /// Run until `stop` is set (checked at least once per tick) or, if given, `duration_ns` has
    /// passed; returns [`stats`](Self::stats). May be called again to continue.
    pub fn run(&mut self, stop: &AtomicBool, duration_ns: Option<u64>) -> EmulatorStats {
        let outcome = apply_realtime(&self.realtime);
        self.stats.realtime = Some(outcome);
        self.run_loop(stop, duration_ns);
        release_realtime(&outcome);
        self.stats()
    }

    fn run_loop(&mut self, stop: &AtomicBool, duration_ns: Option<u64>) {
        let mut schedule = FixedRate::start_now(self.period_ns);
        let end_ns = duration_ns.map(|d| monotonic_now_ns().saturating_add(d));
        loop {
            if stop.load(Ordering::Relaxed) {
                break;
            }
            let now = monotonic_now_ns();
            if end_ns.is_some_and(|end| now >= end) {
                break;
            }
            if let Some(wake) = schedule.poll(now) {
                self.timing.record_wake(wake.deadline_ns, wake.woke_ns, wake.skipped);
                self.tick(wake.woke_ns, 1 + wake.skipped.min(MAX_CATCH_UP_STEPS - 1));
                self.timing.record_end(wake.deadline_ns, wake.woke_ns, monotonic_now_ns());
                continue;
            }
            let until =
                end_ns.map_or(schedule.next_deadline_ns(), |end| end.min(schedule.next_deadline_ns()));
            self.wait_readable(until.saturating_sub(now));
            self.answer_pending();
        }
    }

    /// Wait at most `timeout_ns` for a datagram on the actuator socket.
    fn wait_readable(&self, timeout_ns: u64) {
        let mut poll = libc::pollfd { fd: self.socket.as_raw_fd(), events: libc::POLLIN, revents: 0 };
        let timeout = libc::timespec {
            tv_sec: (timeout_ns / 1_000_000_000) as libc::time_t,
            tv_nsec: (timeout_ns % 1_000_000_000) as libc::c_long,
        };
        // SAFETY: one valid pollfd, a valid timespec, no signal mask change. EINTR or an error just
        // returns early; the loop re-checks its deadlines.
        unsafe {
            libc::ppoll(&mut poll, 1, &timeout, std::ptr::null());
        }
    }

    /// Answer every datagram waiting on the socket.
    fn answer_pending(&mut self) {
        let mut buffer = [0u8; RECEIVE_BUFFER_LEN];
        loop {
            let (length, sender) = match self.socket.recv_from(&mut buffer) {
                Ok(received) => received,
                Err(error) if error.kind() == ErrorKind::WouldBlock => return,
                Err(error) if error.kind() == ErrorKind::Interrupted => continue,
                // e.g. ECONNREFUSED left by an ICMP error for an earlier reply: nothing to answer.
                Err(_) => continue,
            };
            match WireCommand::decode(&buffer[..length]) {
                Ok(command) => self.accept(&command, sender),
                Err(_) => self.stats.bad_datagrams += 1,
            }
        }
    }

    /// Hold `command` from the next tick on and reply to `sender` at once. A command with
    /// sequence 0 is a state query (docs/wire-formats.md): answered, not applied.
    fn accept(&mut self, command: &WireCommand, sender: SocketAddr) {
        if command.sequence == 0 {
            self.stats.queries += 1;
            let state = WireState { sequence: 0, joint_angles_rad: self.measured_rad, flags: self.flags() };
            self.reply(&state, sender);
            return;
        }
        self.stats.commands += 1;
        let mut values = command.values;
        let mode = match command.mode {
            WireMode::Voltage => CommandMode::Voltage,
            WireMode::Setpoint => CommandMode::Setpoint,
        };
        self.clamped = false;
        if mode == CommandMode::Setpoint {
            for (value, [low, high]) in values.iter_mut().zip(self.joint_limits_rad) {
                if *value < low || *value > high {
                    *value = value.clamp(low, high);
                    self.clamped = true;
                }
            }
            self.stats.clamped_commands += u64::from(self.clamped);
        }
        // The sequence on the plant's side is only bookkeeping: the reply echoes the wire's.
        self.held = Some(ActuatorCommand { sequence: command.sequence as u32, mode, values });
        // The reply describes the latest tick: after a watchdog trip it still says STOPPED; the
        // robot follows this command from the next tick on.
        let state = WireState {
            sequence: command.sequence,
            joint_angles_rad: self.measured_rad,
            flags: self.flags(),
        };
        self.last_command_ns = monotonic_now_ns();
        self.watchdog_tripped = false;
        self.reply(&state, sender);
    }

    /// Send `state` to `sender`, counting the reply or its failure.
    fn reply(&mut self, state: &WireState, sender: SocketAddr) {
        let mut out = [0u8; ACTUATOR_STATE_LEN];
        // The measured angles are always finite (the plant refuses non-finite steps), so encoding
        // cannot fail; if it did, the command is left unanswered and counted.
        if state.encode(&mut out).is_err() || self.socket.send_to(&out, sender).is_err() {
            self.stats.reply_errors += 1;
        } else {
            self.stats.replies += 1;
        }
    }

    fn flags(&self) -> StateFlags {
        let mut flags = StateFlags::NONE;
        if self.stats.faulted {
            flags = flags.with(StateFlags::FAULT);
        }
        if self.watchdog_tripped {
            flags = flags.with(StateFlags::STOPPED);
        }
        let true_angles = self.plant.true_angles();
        let outside =
            true_angles.iter().zip(self.joint_limits_rad).any(|(a, [low, high])| *a < low || *a > high);
        if self.clamped || outside {
            flags = flags.with(StateFlags::AT_LIMIT);
        }
        flags
    }

    /// One tick at `now_ns`: the held command (or 0 V) applied for `steps` plant periods, then the
    /// true pose on the side channel.
    fn tick(&mut self, now_ns: u64, steps: u64) {
        self.ticks += 1;
        if let (Some(watchdog), Some(_)) = (self.watchdog_ns, self.held) {
            if !self.watchdog_tripped && now_ns.saturating_sub(self.last_command_ns) > watchdog {
                self.watchdog_tripped = true;
                self.stats.watchdog_stops += 1;
            }
        }
        if !self.stats.faulted {
            let command = match self.held {
                Some(held) if !self.watchdog_tripped => held,
                _ => ActuatorCommand { sequence: 0, mode: CommandMode::Voltage, values: [0.0; LEG_COUNT] },
            };
            for _ in 0..steps {
                match self.plant.exchange(&command, 0) {
                    Ok(state) => self.measured_rad = state.angles_rad,
                    Err(_) => {
                        self.stats.faulted = true;
                        break;
                    }
                }
            }
        }
        if let Some(side) = &self.pose_socket {
            if send_true_pose(side, self.ticks, now_ns, self.plant.true_pose().to_array()) {
                self.stats.pose_datagrams += 1;
            } else {
                self.stats.pose_errors += 1;
            }
        }
    }
}

/// The side channel of an emulator: the plant's true `pose` (m, rad) captured at `capture_ns`
/// (CLOCK_MONOTONIC) as pose datagram `sequence` to the tracker emulator; `false` when it could not
/// be sent.
pub(crate) fn send_true_pose(side: &UdpSocket, sequence: u64, capture_ns: u64, pose: [f64; 6]) -> bool {
    let datagram = PoseDatagram { sequence, capture_time_ns: capture_ns, status: TrackerStatus::Ok, pose };
    let mut out = [0u8; POSE_DATAGRAM_LEN];
    datagram.encode(&mut out).is_ok() && side.send(&out).is_ok()
}
