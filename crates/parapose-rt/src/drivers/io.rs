//! The runtime's I/O contracts and their in-process implementations.
//!
//! - [`TrackerSource`]: the latest tracker sample, read without blocking. A driver's own thread
//!   (serial or UDP reader) decodes frames and publishes each into a [`LatestSample`] slot; the
//!   loop reads the slot through a [`SlotTracker`]. The slot is a single-writer seqlock of atomics:
//!   the writer never waits, the reader retries a bounded number of times and otherwise keeps
//!   what it had.
//! - [`ActuatorIo`]: one exchange per tick, command → state, with a timeout well inside the
//!   period (the UDP driver sends a command datagram and waits for the state datagram).
//! - `SimulatedPlant` (in `sim_plant.rs`): the digital
//!   twin's actuators and plant FK behind `ActuatorIo`, publishing the twin's tracker model into
//!   a slot, so the whole loop runs without I/O.

#![cfg_attr(not(test), deny(clippy::unwrap_used, clippy::expect_used, clippy::panic))]

use std::sync::atomic::{fence, AtomicU64, Ordering};
use std::sync::Arc;

use parapose_core::LEG_COUNT;

/// One tracker sample as the loop sees it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrackerSample {
    /// Platform pose `(x, y, z, α, β, γ)`, m and rad, in the robot's base frame.
    pub pose: [f64; 6],
    /// When the driver received it, CLOCK_MONOTONIC ns (its capture was `latency` earlier).
    pub arrival_ns: u64,
    /// Increases by one per published sample, from 1.
    pub sequence: u64,
    /// When the tracker captured it, ns on the *tracker's* monotonic clock, when its wire format
    /// says (the pose datagram does, the thesis ASCII frame does not). Across machines only
    /// differences of it are meaningful (e.g. the capture interval between two samples).
    pub capture_ns: Option<u64>,
}

/// The latest tracker sample, read by the loop once per tick. Never blocks.
pub trait TrackerSource: Send {
    /// The latest sample published, `None` before the first. The same sample (same `sequence`)
    /// is returned until a newer one arrives.
    fn latest(&mut self) -> Option<TrackerSample>;
}

/// Reader retries before keeping the previous value (a writer is mid-update only for the
/// ~10 stores of one sample, so one retry practically always suffices).
const READ_ATTEMPTS: usize = 8;

/// A single-writer, many-reader latest-value slot of [`TrackerSample`] (a seqlock over atomics,
/// no `unsafe`, no lock): `publish` never waits; `read` is wait-free bounded.
#[derive(Debug, Default)]
pub struct LatestSample {
    version: AtomicU64,
    pose_bits: [AtomicU64; 6],
    arrival_ns: AtomicU64,
    /// [`NO_CAPTURE`] when the sample has no capture time.
    capture_ns: AtomicU64,
    sequence: AtomicU64,
}

/// The slot's encoding of "no capture time".
const NO_CAPTURE: u64 = u64::MAX;

impl LatestSample {
    /// An empty slot, shared.
    pub fn new_shared() -> Arc<LatestSample> {
        Arc::new(LatestSample::default())
    }

    /// Publish `pose` (m, rad) received at `arrival_ns`; returns its sequence number. Only one
    /// thread may publish into a slot.
    pub fn publish(&self, pose: &[f64; 6], arrival_ns: u64) -> u64 {
        self.publish_raw(pose, arrival_ns, NO_CAPTURE)
    }

    /// [`publish`](Self::publish) with the tracker's capture time (ns on its clock).
    pub fn publish_captured(&self, pose: &[f64; 6], arrival_ns: u64, capture_ns: u64) -> u64 {
        // u64::MAX ns is 584 years of uptime: never a real capture time.
        self.publish_raw(pose, arrival_ns, capture_ns.min(NO_CAPTURE - 1))
    }

    fn publish_raw(&self, pose: &[f64; 6], arrival_ns: u64, capture_ns: u64) -> u64 {
        let version = self.version.load(Ordering::Relaxed);
        self.version.store(version.wrapping_add(1), Ordering::Relaxed); // odd: writing
        fence(Ordering::Release);
        for (slot, value) in self.pose_bits.iter().zip(pose) {
            slot.store(value.to_bits(), Ordering::Relaxed);
        }
        self.arrival_ns.store(arrival_ns, Ordering::Relaxed);
        self.capture_ns.store(capture_ns, Ordering::Relaxed);
        let sequence = self.sequence.load(Ordering::Relaxed) + 1;
        self.sequence.store(sequence, Ordering::Relaxed);
        self.version.store(version.wrapping_add(2), Ordering::Release); // even: consistent
        sequence
    }

    /// The latest consistent sample, `None` before the first or when every attempt raced a
    /// writer.
    pub fn read(&self) -> Option<TrackerSample> {
        for _ in 0..READ_ATTEMPTS {
            let before = self.version.load(Ordering::Acquire);
            if before % 2 == 1 {
                std::hint::spin_loop();
                continue;
            }
            let pose: [f64; 6] =
                std::array::from_fn(|i| f64::from_bits(self.pose_bits[i].load(Ordering::Relaxed)));
            let arrival_ns = self.arrival_ns.load(Ordering::Relaxed);
            let capture = self.capture_ns.load(Ordering::Relaxed);
            let sequence = self.sequence.load(Ordering::Relaxed);
            fence(Ordering::Acquire);
            if self.version.load(Ordering::Relaxed) == before {
                let capture_ns = (capture != NO_CAPTURE).then_some(capture);
                return (sequence > 0).then_some(TrackerSample { pose, arrival_ns, sequence, capture_ns });
            }
        }
        None
    }
}

/// The loop's [`TrackerSource`] over a [`LatestSample`] slot that a driver thread (or the
/// simulated plant) publishes into. Keeps the last consistent sample when a read races a write.
#[derive(Debug, Clone)]
pub struct SlotTracker {
    slot: Arc<LatestSample>,
    last: Option<TrackerSample>,
}

impl SlotTracker {
    /// A reader of `slot`.
    pub fn new(slot: Arc<LatestSample>) -> Self {
        Self { slot, last: None }
    }
}

impl TrackerSource for SlotTracker {
    fn latest(&mut self) -> Option<TrackerSample> {
        if let Some(sample) = self.slot.read() {
            self.last = Some(sample);
        }
        self.last
    }
}

/// No tracker: the estimator runs on the actuator angles alone (set the supervisor's tracker
/// timeouts to infinity, or the run degrades and stops).
#[derive(Debug, Clone, Copy, Default)]
pub struct NoTracker;

impl TrackerSource for NoTracker {
    fn latest(&mut self) -> Option<TrackerSample> {
        None
    }
}

/// What the six command values mean.
#[derive(Clone, Copy, Debug, PartialEq, Eq, strum::IntoStaticStr)]
#[strum(serialize_all = "snake_case")]
#[repr(u8)]
pub enum CommandMode {
    /// Motor voltages, V: the runtime runs the servo (the core's PD) itself.
    Voltage = 0,
    /// Joint angle setpoints, rad: the actuators' own servo tracks them.
    Setpoint = 1,
}

impl CommandMode {
    /// `"voltage"` or `"setpoint"`.
    pub fn name(self) -> &'static str {
        self.into()
    }
}

/// One command to the six actuators.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ActuatorCommand {
    /// Increases by one per command; the state echoes it.
    pub sequence: u32,
    /// What `values` are.
    pub mode: CommandMode,
    /// Six voltages (V) or joint setpoints (rad), actuator order 1…6; always finite and within
    /// the supervisor's limits.
    pub values: [f64; LEG_COUNT],
}

/// Bit of [`ActuatorState::flags`]: the actuators report a fault (e.g. an amplifier error).
pub const STATE_FLAG_FAULT: u16 = 1;
/// Bit of [`ActuatorState::flags`]: a joint is at its limit, the command was clamped.
pub const STATE_FLAG_AT_LIMIT: u16 = 2;
/// Bit of [`ActuatorState::flags`]: the actuators are stopped (emergency stop, their own
/// watchdog) and hold.
pub const STATE_FLAG_STOPPED: u16 = 4;

/// The six actuators' state, as replied to a command.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ActuatorState {
    /// The sequence of the command replied to (0 for [`ActuatorIo::read_state`]).
    pub sequence: u32,
    /// Measured joint angles, rad.
    pub angles_rad: [f64; LEG_COUNT],
    /// Voltages applied over the last period, V (NaN when the actuators do not report them).
    pub voltages_v: [f64; LEG_COUNT],
    /// Status bits ([`STATE_FLAG_FAULT`], [`STATE_FLAG_AT_LIMIT`], [`STATE_FLAG_STOPPED`]).
    pub flags: u16,
}

/// Why an exchange gave no state.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
pub enum IoFault {
    /// No reply within the timeout.
    #[error("no reply within the timeout")]
    Timeout,
    /// The link is gone (socket closed, device unplugged).
    #[error("the link is disconnected")]
    Disconnected,
    /// A reply arrived but is not a valid state (bad CRC, wrong version, wrong sequence).
    #[error("the reply is malformed")]
    Malformed,
    /// The device refused the command or failed (for the simulated plant: its step or FK).
    #[error("the device reported a fault")]
    Device,
}

/// The actuators, one exchange per tick.
pub trait ActuatorIo: Send {
    /// The current state without commanding anything (before the first tick), waiting at most
    /// `timeout_ns`.
    fn read_state(&mut self, timeout_ns: u64) -> Result<ActuatorState, IoFault>;

    /// Send `command` and wait at most `timeout_ns` for the state that replies to it. Must not
    /// allocate or block beyond the timeout.
    fn exchange(&mut self, command: &ActuatorCommand, timeout_ns: u64) -> Result<ActuatorState, IoFault>;
}

/// One figure of a driver's report.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Counter {
    /// A count.
    Count(u64),
    /// A condition (e.g. the device disconnected).
    Flag(bool),
}

impl From<u64> for Counter {
    fn from(count: u64) -> Self {
        Counter::Count(count)
    }
}

impl From<bool> for Counter {
    fn from(flag: bool) -> Self {
        Counter::Flag(flag)
    }
}

/// The named [`Counter`]s of a driver's stats, in the order given: each is named after its field
/// (`counters!(stats; sent, timeouts)` is `[("sent", stats.sent.into()), ("timeouts", …)]`), so
/// a report's stable name and the field cannot drift apart.
macro_rules! counters {
    ($stats:expr; $($field:ident),+ $(,)?) => {
        vec![$((stringify!($field), $crate::drivers::io::Counter::from($stats.$field))),+]
    };
}
pub(crate) use counters;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_slot_gives_consistent_samples_under_a_concurrent_writer() {
        let slot = LatestSample::new_shared();
        let mut reader = SlotTracker::new(slot.clone());
        assert_eq!(reader.latest(), None);
        let writer = {
            let slot = slot.clone();
            std::thread::spawn(move || {
                for k in 1..=200_000u64 {
                    let v = k as f64;
                    if k % 2 == 0 {
                        slot.publish_captured(&[v, v, v, v, v, v], k, k);
                    } else {
                        slot.publish(&[v, v, v, v, v, v], k);
                    }
                }
            })
        };
        let mut last_sequence = 0;
        while !writer.is_finished() {
            if let Some(sample) = reader.latest() {
                // All six fields and the arrival time come from the same publish.
                assert!(sample.pose.iter().all(|&v| v == sample.arrival_ns as f64), "{sample:?}");
                assert_eq!(sample.sequence, sample.arrival_ns);
                let expected_capture = (sample.sequence % 2 == 0).then_some(sample.sequence);
                assert_eq!(sample.capture_ns, expected_capture);
                assert!(sample.sequence >= last_sequence);
                last_sequence = sample.sequence;
            }
        }
        writer.join().unwrap();
        assert_eq!(reader.latest().map(|s| s.sequence), Some(200_000));
    }
}
