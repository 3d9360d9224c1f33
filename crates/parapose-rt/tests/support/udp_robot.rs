//! A robot on a loopback UDP socket for the driver's tests and its cost example: a thread that
//! answers the core's actuator command datagrams with state datagrams from any [`ActuatorIo`]
//! (an [`Echo`] or the simulated plant), and can misbehave ([`Behaviour`]).

#![allow(dead_code)] // each test binary uses part of it

use std::net::{SocketAddr, UdpSocket};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::Duration;

use parapose_core::protocol::{self, StateFlags, ACTUATOR_STATE_LEN};
use parapose_rt::{ActuatorCommand, ActuatorIo, ActuatorState, CommandMode, IoFault};

/// How the robot answers.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Behaviour {
    /// One valid state per command.
    Normal,
    /// Answers the first `n` commands (state queries aside), then nothing.
    StopAfter(usize),
    /// Before each valid state: a corrupted copy of it and the previous reply again (stale).
    NoiseFirst,
    /// Only corrupted states.
    OnlyCorrupt,
}

/// Actuators that are wherever they were told to be (setpoint mode); 0 rad at the start.
#[derive(Debug, Default)]
pub struct Echo {
    angles_rad: [f64; 6],
}

impl ActuatorIo for Echo {
    fn read_state(&mut self, _timeout_ns: u64) -> Result<ActuatorState, IoFault> {
        Ok(ActuatorState { sequence: 0, angles_rad: self.angles_rad, voltages_v: [f64::NAN; 6], flags: 0 })
    }

    fn exchange(&mut self, command: &ActuatorCommand, _timeout_ns: u64) -> Result<ActuatorState, IoFault> {
        self.angles_rad = command.values;
        Ok(ActuatorState { sequence: command.sequence, ..self.read_state(0)? })
    }
}

/// The robot's thread; stopped and joined on drop.
pub struct UdpRobot {
    /// Where it listens.
    pub addr: SocketAddr,
    stop: Arc<AtomicBool>,
    handle: Option<JoinHandle<()>>,
}

impl Drop for UdpRobot {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(handle) = self.handle.take() {
            handle.join().unwrap();
        }
    }
}

/// Serve `inner` on a fresh loopback port.
pub fn spawn<A: ActuatorIo + 'static>(mut inner: A, behaviour: Behaviour) -> UdpRobot {
    let socket = UdpSocket::bind("127.0.0.1:0").unwrap();
    socket.set_read_timeout(Some(Duration::from_millis(10))).unwrap();
    let addr = socket.local_addr().unwrap();
    let stop = Arc::new(AtomicBool::new(false));
    let stopped = stop.clone();
    let handle = std::thread::spawn(move || {
        let mut buffer = [0u8; 256];
        let mut reply = [0u8; ACTUATOR_STATE_LEN];
        let mut previous: Option<[u8; ACTUATOR_STATE_LEN]> = None;
        let mut answered = 0usize;
        while !stopped.load(Ordering::Relaxed) {
            let Ok((len, from)) = socket.recv_from(&mut buffer) else { continue };
            let Ok(command) = protocol::ActuatorCommand::decode(&buffer[..len]) else { continue };
            let state = if command.sequence == 0 {
                inner.read_state(0)
            } else {
                if matches!(behaviour, Behaviour::StopAfter(n) if answered >= n) {
                    continue;
                }
                answered += 1;
                let mode = match command.mode {
                    protocol::CommandMode::Voltage => CommandMode::Voltage,
                    protocol::CommandMode::Setpoint => CommandMode::Setpoint,
                };
                let sequence = command.sequence as u32;
                inner.exchange(&ActuatorCommand { sequence, mode, values: command.values }, 0)
            };
            let Ok(state) = state else { continue };
            let wire = protocol::ActuatorState {
                sequence: command.sequence,
                joint_angles_rad: state.angles_rad,
                flags: StateFlags::from_bits(state.flags as u8).unwrap(),
            };
            wire.encode(&mut reply).unwrap();
            let mut corrupted = reply;
            corrupted[20] ^= 0x40;
            match behaviour {
                Behaviour::Normal | Behaviour::StopAfter(_) => {
                    socket.send_to(&reply, from).unwrap();
                }
                Behaviour::NoiseFirst => {
                    socket.send_to(&corrupted, from).unwrap();
                    if let Some(stale) = previous {
                        socket.send_to(&stale, from).unwrap();
                    }
                    socket.send_to(&reply, from).unwrap();
                }
                Behaviour::OnlyCorrupt => {
                    socket.send_to(&corrupted, from).unwrap();
                }
            }
            previous = Some(reply);
        }
    });
    UdpRobot { addr, stop, handle: Some(handle) }
}
