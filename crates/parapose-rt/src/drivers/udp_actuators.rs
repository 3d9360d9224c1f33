//! [`UdpActuators`]: the actuators over UDP with the core's actuator datagrams
//! (`docs/wire-formats.md`, "Actuator command" and "Actuator state").
//!
//! One exchange = one command datagram sent to the robot, then a wait (`ppoll` with a ns
//! timeout, on a non-blocking socket) for the state datagram whose sequence echoes it. Replies
//! that do not echo it (late replies to earlier commands) are discarded and counted as stale;
//! datagrams the core's decoder refuses (length, magic, version, CRC, reserved flags, NaN) are
//! discarded and counted as corrupt; neither ends the wait. No valid reply by the deadline is
//! [`IoFault::Timeout`], which the supervisor counts as a missed reply (the second in a row
//! stops the run with `actuator_missed_reply`). An ICMP "port unreachable" (the robot process
//! is gone) is counted as refused and is a missed reply too. Buffers are fixed: an exchange
//! does not allocate.
//!
//! [`ActuatorIo::read_state`] sends a *state query*: a voltage-mode command of six zeros with
//! sequence 0, which the robot answers with its state without applying it (the runtime's
//! commands are numbered from 1).

#![cfg_attr(not(test), deny(clippy::unwrap_used, clippy::expect_used, clippy::panic))]

use std::io::ErrorKind;
use std::net::{SocketAddr, ToSocketAddrs, UdpSocket};
use std::os::fd::AsRawFd;

use parapose_core::protocol::{self, ACTUATOR_COMMAND_LEN};

use crate::drivers::io::counters;
use crate::drivers::io::{ActuatorCommand, ActuatorIo, ActuatorState, CommandMode, Counter, IoFault};
use crate::time::clock::{monotonic_now_ns, NANOS_PER_SECOND};

/// The receive buffer, bytes: larger than a state datagram, so that an oversized datagram is
/// seen as one (and refused for its length) rather than truncated to a plausible size.
const RECEIVE_BUFFER_LEN: usize = 256;

/// Why [`UdpActuators`] could not be set up.
#[derive(Debug, thiserror::Error)]
pub enum UdpActuatorsError {
    /// An address does not resolve.
    #[error("the {role} address {address:?} does not resolve: {source}")]
    Resolve {
        /// `"robot"` or `"local"`.
        role: &'static str,
        /// The address as given.
        address: String,
        /// The resolver's error.
        source: std::io::Error,
    },
    /// The local socket could not be bound, connected or configured.
    #[error("cannot {action} the actuator UDP socket ({address}): {source}")]
    Socket {
        /// What failed (`"bind"`, `"connect"`, `"configure"`).
        action: &'static str,
        /// The address involved.
        address: SocketAddr,
        /// The OS error.
        source: std::io::Error,
    },
}

/// What the driver has counted since it was created.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct UdpActuatorStats {
    /// Exchanges attempted (state queries included).
    pub exchanges: u64,
    /// Exchanges answered by a valid state echoing the command.
    pub replies: u64,
    /// Valid states that did not echo the command (late replies), discarded.
    pub stale: u64,
    /// Datagrams the decoder refused, discarded.
    pub corrupt: u64,
    /// Exchanges without a valid reply by the deadline.
    pub timeouts: u64,
    /// ICMP "port unreachable" reports (nobody listens at the robot's address).
    pub refused: u64,
}

impl UdpActuatorStats {
    /// The counts by stable name, for a report.
    pub fn counters(&self) -> Vec<(&'static str, Counter)> {
        counters!(self; exchanges, replies, stale, corrupt, timeouts, refused)
    }
}

/// The UDP actuators' settings: the registry's `ActuatorConfig::Udp`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct UdpActuatorsConfig {
    /// The robot's address, `"HOST:PORT"`.
    pub robot: String,
    /// The local address to bind, `"HOST:PORT"` (port 0: any free port).
    pub bind: String,
}

impl UdpActuatorsConfig {
    /// Bind and connect the socket.
    pub fn open(&self) -> Result<UdpActuators, UdpActuatorsError> {
        UdpActuators::connect(self.bind.as_str(), self.robot.as_str())
    }
}

/// The actuators behind a UDP socket connected to the robot (see the module doc).
#[derive(Debug)]
pub struct UdpActuators {
    socket: UdpSocket,
    robot: SocketAddr,
    command_buffer: [u8; ACTUATOR_COMMAND_LEN],
    receive_buffer: [u8; RECEIVE_BUFFER_LEN],
    stats: UdpActuatorStats,
}

fn resolve(
    role: &'static str,
    address: impl ToSocketAddrs + std::fmt::Debug,
) -> Result<SocketAddr, UdpActuatorsError> {
    let text = format!("{address:?}");
    let mut addresses = address.to_socket_addrs().map_err(|source| UdpActuatorsError::Resolve {
        role,
        address: text.clone(),
        source,
    })?;
    addresses.next().ok_or_else(|| UdpActuatorsError::Resolve {
        role,
        address: text,
        source: std::io::Error::new(ErrorKind::NotFound, "no address"),
    })
}

impl UdpActuators {
    /// A socket bound to `local` (e.g. `"0.0.0.0:0"`) and connected to the robot at `robot`
    /// (e.g. `"127.0.0.1:47000"`): only the robot's datagrams are received.
    pub fn connect(
        local: impl ToSocketAddrs + std::fmt::Debug,
        robot: impl ToSocketAddrs + std::fmt::Debug,
    ) -> Result<Self, UdpActuatorsError> {
        let local = resolve("local", local)?;
        let robot = resolve("robot", robot)?;
        let socket_error =
            |action, address| move |source| UdpActuatorsError::Socket { action, address, source };
        let socket = UdpSocket::bind(local).map_err(socket_error("bind", local))?;
        socket.connect(robot).map_err(socket_error("connect", robot))?;
        socket.set_nonblocking(true).map_err(socket_error("configure", local))?;
        Ok(Self {
            socket,
            robot,
            command_buffer: [0; ACTUATOR_COMMAND_LEN],
            receive_buffer: [0; RECEIVE_BUFFER_LEN],
            stats: UdpActuatorStats::default(),
        })
    }

    /// The robot's address.
    pub fn robot_addr(&self) -> SocketAddr {
        self.robot
    }

    /// The local address (the robot replies to it).
    pub fn local_addr(&self) -> std::io::Result<SocketAddr> {
        self.socket.local_addr()
    }

    /// The counts so far.
    pub fn stats(&self) -> UdpActuatorStats {
        self.stats
    }

    /// Send `command` as sequence `sequence` and wait until `deadline_ns` for its reply.
    fn send_and_wait(
        &mut self,
        sequence: u64,
        mode: protocol::CommandMode,
        values: &[f64; 6],
        deadline_ns: u64,
    ) -> Result<protocol::ActuatorState, IoFault> {
        self.stats.exchanges += 1;
        let wire = protocol::ActuatorCommand { sequence, mode, values: *values };
        // The supervisor's output guard lets nothing non-finite through; refuse it all the same.
        wire.encode(&mut self.command_buffer).map_err(|_| IoFault::Device)?;
        match self.socket.send(&self.command_buffer) {
            Ok(_) => {}
            Err(e) if e.kind() == ErrorKind::ConnectionRefused => {
                // An earlier datagram met a closed port; this one may not have left.
                self.stats.refused += 1;
                self.stats.timeouts += 1;
                return Err(IoFault::Timeout);
            }
            Err(e) if e.kind() == ErrorKind::WouldBlock => {
                self.stats.timeouts += 1;
                return Err(IoFault::Timeout);
            }
            Err(_) => return Err(IoFault::Disconnected),
        }
        loop {
            match self.socket.recv(&mut self.receive_buffer) {
                Ok(len) => match protocol::ActuatorState::decode(&self.receive_buffer[..len]) {
                    Ok(state) if state.sequence == sequence => {
                        self.stats.replies += 1;
                        return Ok(state);
                    }
                    Ok(_) => self.stats.stale += 1,
                    Err(_) => self.stats.corrupt += 1,
                },
                Err(e) if e.kind() == ErrorKind::WouldBlock => {
                    let now_ns = monotonic_now_ns();
                    if now_ns >= deadline_ns {
                        self.stats.timeouts += 1;
                        return Err(IoFault::Timeout);
                    }
                    wait_readable(&self.socket, deadline_ns - now_ns);
                }
                Err(e) if e.kind() == ErrorKind::ConnectionRefused => self.stats.refused += 1,
                Err(e) if e.kind() == ErrorKind::Interrupted => {}
                Err(_) => return Err(IoFault::Disconnected),
            }
        }
    }
}

/// Wait at most `timeout_ns` for `socket` to become readable (`ppoll`; an interrupted or failed
/// wait just returns, the caller's loop checks its deadline).
fn wait_readable(socket: &UdpSocket, timeout_ns: u64) {
    let mut fd = libc::pollfd { fd: socket.as_raw_fd(), events: libc::POLLIN, revents: 0 };
    let ts = libc::timespec {
        tv_sec: (timeout_ns / NANOS_PER_SECOND) as libc::time_t,
        tv_nsec: (timeout_ns % NANOS_PER_SECOND) as libc::c_long,
    };
    // SAFETY: `fd` is one valid pollfd for the call's duration, `ts` a valid timespec, and a null
    // signal mask means "unchanged".
    unsafe {
        libc::ppoll(&mut fd, 1, &ts, std::ptr::null());
    }
}

/// The runtime's view of a wire state replying to command `sequence`.
fn to_runtime_state(state: &protocol::ActuatorState, sequence: u32) -> ActuatorState {
    ActuatorState {
        sequence,
        angles_rad: state.joint_angles_rad,
        // The state datagram carries no voltages.
        voltages_v: [f64::NAN; 6],
        flags: u16::from(state.flags.bits()),
    }
}

impl ActuatorIo for UdpActuators {
    fn read_state(&mut self, timeout_ns: u64) -> Result<ActuatorState, IoFault> {
        let deadline_ns = monotonic_now_ns().saturating_add(timeout_ns);
        let state = self.send_and_wait(0, protocol::CommandMode::Voltage, &[0.0; 6], deadline_ns)?;
        Ok(to_runtime_state(&state, 0))
    }

    fn exchange(&mut self, command: &ActuatorCommand, timeout_ns: u64) -> Result<ActuatorState, IoFault> {
        let deadline_ns = monotonic_now_ns().saturating_add(timeout_ns);
        let mode = match command.mode {
            CommandMode::Voltage => protocol::CommandMode::Voltage,
            CommandMode::Setpoint => protocol::CommandMode::Setpoint,
        };
        let state = self.send_and_wait(u64::from(command.sequence), mode, &command.values, deadline_ns)?;
        Ok(to_runtime_state(&state, command.sequence))
    }
}
