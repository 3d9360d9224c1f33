//! [`SetpointStream`]: streamed pose setpoints (`docs/wire-formats.md`, "Setpoint datagram") read
//! from a UDP port by a reader thread, checked, their sender's time mapped onto the loop's clock,
//! and published into two [`LatestSample`] slots (the pose, the velocity) that the loop reads
//! through a [`SetpointSource`] (docs/cooperation.md).
//!
//! Per datagram, without allocating: decode (length, magic, version, CRC, flags, NaN, a pose
//! outside the plausibility bounds: `refused`); the sequence must be newer than the last one
//! published (`duplicates`, `out_of_order` otherwise; gaps counted); the sender's clock mapped
//! by [`ClockOffset`] (a jump of the sender's clock: `clock_jumps`, the estimate restarted, the
//! datagram not used); a datagram later than `max_latency_s` beyond the fastest seen is `late`.
//! Only what passes is published; the loop then checks each target against the robot
//! ([`SetpointFollower`](crate::control_loop::setpoint_follow::SetpointFollower)).

#![cfg_attr(not(test), deny(clippy::unwrap_used, clippy::expect_used, clippy::panic))]

use std::net::{SocketAddr, ToSocketAddrs, UdpSocket};
use std::sync::atomic::{AtomicI64, AtomicU64, Ordering};
use std::sync::Arc;

use parapose_core::protocol::{PoseBounds, ProtocolError, SetpointDatagram};

use crate::drivers::io::{counters, Counter, LatestSample};
use crate::drivers::reader_thread::{ReaderThread, STOP_POLL};
use crate::time::clock::monotonic_now_ns;
use crate::time::schedule::Grant;

/// Why a [`SetpointStream`] could not start.
#[derive(Debug, thiserror::Error)]
pub enum SetpointStreamError {
    /// The address does not resolve.
    #[error("the setpoint stream's UDP address {address:?} does not resolve: {reason}")]
    Resolve {
        /// The address as given.
        address: String,
        /// Why.
        reason: String,
    },
    /// The port could not be bound (in use, or not permitted).
    #[error("cannot listen for setpoint datagrams on {address}: {source}; choose a free port")]
    Bind {
        /// The address.
        address: SocketAddr,
        /// The OS error.
        source: std::io::Error,
    },
    /// The plausibility bounds are not valid.
    #[error("invalid setpoint plausibility bounds: {0}")]
    Bounds(ProtocolError),
    /// A timing setting is out of range.
    #[error("setpoint stream setting `{field}` = {value} must be finite and > 0")]
    Setting {
        /// The setting.
        field: &'static str,
        /// Its value.
        value: f64,
    },
    /// The socket or the reader thread could not be set up.
    #[error("cannot start the setpoint stream reader: {0}")]
    Setup(std::io::Error),
}

/// The stream receiver's settings: the registry's `SetpointConfig::Udp`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SetpointStreamTiming {
    /// A datagram arriving later than this beyond the fastest one (the tracked minimum of
    /// arrival − sender time) is `late` and not used, s.
    pub max_latency_s: f64,
    /// A change of arrival − sender time by more than this (either way) is a jump of the sender's
    /// clock, s (`> max_latency_s`).
    pub clock_jump_s: f64,
    /// The minimum of arrival − sender time is tracked over two windows of this length, so the
    /// estimate follows a drift of the sender's clock, s.
    pub offset_window_s: f64,
}

impl Default for SetpointStreamTiming {
    /// 50 ms late, a 250 ms jump, 2 s windows.
    fn default() -> Self {
        Self { max_latency_s: 0.05, clock_jump_s: 0.25, offset_window_s: 2.0 }
    }
}

/// The UDP setpoint stream's settings.
#[derive(Clone, Debug, PartialEq)]
pub struct SetpointStreamConfig {
    /// Where to listen, `"HOST:PORT"` (port 0: any free port).
    pub bind: String,
    /// Plausibility bounds of the decoded poses.
    pub bounds: PoseBounds,
    /// Lateness and clock settings.
    pub timing: SetpointStreamTiming,
}

impl SetpointStreamConfig {
    /// Listen and start the reader.
    pub fn open(&self) -> Result<SetpointStream, SetpointStreamError> {
        SetpointStream::spawn(self.bind.as_str(), self.bounds, self.timing)
    }
}

/// The one-way clock offset of the sender: the minimum of `arrival − sender time` (the fastest
/// datagram's, whose latency is taken as the stream's floor), tracked over two windows so that a
/// drift of the sender's clock is followed, restarted when it jumps.
#[derive(Clone, Copy, Debug)]
pub struct ClockOffset {
    window_ns: u64,
    jump_ns: i64,
    window_start_ns: u64,
    current_min: Option<i64>,
    previous_min: Option<i64>,
}

/// What [`ClockOffset::observe`] made of one datagram.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ClockVerdict {
    /// Its time on the loop's clock, ns, and its latency above the fastest datagram's, ns.
    OnTime {
        /// The sender time mapped onto the loop's clock, ns.
        local_ns: u64,
        /// Arrival − the mapped time, ns (`>= 0`).
        lateness_ns: u64,
    },
    /// The sender's clock jumped (by the change of the offset, ns): the estimate restarts here.
    Jumped(i64),
}

impl ClockOffset {
    /// An estimator of windows `window_s` detecting jumps larger than `jump_s`.
    pub fn new(window_s: f64, jump_s: f64) -> Self {
        Self {
            window_ns: (window_s * 1e9) as u64,
            jump_ns: (jump_s * 1e9) as i64,
            window_start_ns: 0,
            current_min: None,
            previous_min: None,
        }
    }

    /// The offset estimate (loop clock − sender clock), ns.
    pub fn offset_ns(&self) -> Option<i64> {
        match (self.current_min, self.previous_min) {
            (Some(a), Some(b)) => Some(a.min(b)),
            (a, b) => a.or(b),
        }
    }

    /// Takes one datagram sent at `sender_ns` (its clock) that arrived at `arrival_ns` (ours).
    pub fn observe(&mut self, sender_ns: u64, arrival_ns: u64) -> ClockVerdict {
        let difference = (arrival_ns as i64).wrapping_sub(sender_ns as i64);
        if let Some(offset) = self.offset_ns() {
            let change = difference.wrapping_sub(offset);
            if change < -self.jump_ns || change > self.jump_ns {
                self.window_start_ns = arrival_ns;
                self.current_min = Some(difference);
                self.previous_min = None;
                return ClockVerdict::Jumped(change);
            }
        } else {
            self.window_start_ns = arrival_ns;
        }
        if arrival_ns.saturating_sub(self.window_start_ns) >= self.window_ns {
            self.previous_min = self.current_min;
            self.current_min = None;
            self.window_start_ns = arrival_ns;
        }
        self.current_min = Some(self.current_min.map_or(difference, |m| m.min(difference)));
        let offset = self.offset_ns().unwrap_or(difference);
        let local_ns = (sender_ns as i64).wrapping_add(offset) as u64;
        ClockVerdict::OnTime { local_ns, lateness_ns: arrival_ns.saturating_sub(local_ns) }
    }
}

/// One setpoint as the receiver publishes it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StreamTarget {
    /// The receiver's count of published targets, from 1 (a new one: a larger number).
    pub sequence: u64,
    /// x, y, z (m), α, β, γ (rad).
    pub pose: [f64; 6],
    /// The pose's rate, m/s and rad/s, when the sender gave it.
    pub velocity: Option<[f64; 6]>,
    /// When the pose holds, on the loop's clock (CLOCK_MONOTONIC ns: the sender's time mapped by
    /// the receiver's clock offset).
    pub time_ns: u64,
}

/// What the reader has counted.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SetpointStreamStats {
    /// Datagrams received.
    pub datagrams: u64,
    /// Setpoints published for the loop.
    pub published: u64,
    /// Datagrams the decoder refused (corrupt, not a setpoint, implausible).
    pub refused: u64,
    /// Setpoints with the sequence number of the last one published.
    pub duplicates: u64,
    /// Setpoints older than the last one published.
    pub out_of_order: u64,
    /// Setpoints later than `max_latency_s` beyond the fastest.
    pub late: u64,
    /// Jumps of the sender's clock.
    pub clock_jumps: u64,
    /// Sequence numbers skipped between published setpoints.
    pub sequence_gaps: u64,
    /// The clock offset estimate (loop clock − sender clock), ns (0 before the first).
    pub clock_offset_ns: i64,
    /// The largest latency above the fastest datagram's, of the published ones, ns.
    pub max_lateness_ns: u64,
    /// The latest published setpoint's latency above the fastest, ns.
    pub last_lateness_ns: u64,
}

impl SetpointStreamStats {
    /// The counts by stable name, for a report.
    pub fn counters(&self) -> Vec<(&'static str, Counter)> {
        counters!(self; datagrams, published, refused, duplicates, out_of_order, late, clock_jumps,
            sequence_gaps, max_lateness_ns, last_lateness_ns)
    }
}

#[derive(Debug, Default)]
struct Counters {
    datagrams: AtomicU64,
    published: AtomicU64,
    refused: AtomicU64,
    duplicates: AtomicU64,
    out_of_order: AtomicU64,
    late: AtomicU64,
    clock_jumps: AtomicU64,
    sequence_gaps: AtomicU64,
    clock_offset_ns: AtomicI64,
    max_lateness_ns: AtomicU64,
    last_lateness_ns: AtomicU64,
}

/// The two slots a stream publishes into: the pose (capture time = the mapped sender time) and
/// the velocity (a capture time only when the sender gave one), always in that order.
#[derive(Debug, Default)]
struct Slots {
    pose: LatestSample,
    velocity: LatestSample,
}

/// The reader thread and its slots; stopped and joined on drop.
#[derive(Debug)]
pub struct SetpointStream {
    slots: Arc<Slots>,
    counters: Arc<Counters>,
    local_addr: SocketAddr,
    thread: ReaderThread,
}

impl SetpointStream {
    /// Listen on `address` (port 0 for any) for setpoint datagrams.
    pub fn spawn(
        address: impl ToSocketAddrs + std::fmt::Debug,
        bounds: PoseBounds,
        timing: SetpointStreamTiming,
    ) -> Result<SetpointStream, SetpointStreamError> {
        let bounds = bounds.validate().map_err(SetpointStreamError::Bounds)?;
        for (field, value) in [
            ("max_latency_s", timing.max_latency_s),
            ("clock_jump_s", timing.clock_jump_s),
            ("offset_window_s", timing.offset_window_s),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err(SetpointStreamError::Setting { field, value });
            }
        }
        let text = format!("{address:?}");
        let resolved = address
            .to_socket_addrs()
            .map_err(|e| SetpointStreamError::Resolve { address: text.clone(), reason: e.to_string() })?
            .next()
            .ok_or_else(|| SetpointStreamError::Resolve { address: text, reason: "no address".into() })?;
        let socket = UdpSocket::bind(resolved)
            .map_err(|source| SetpointStreamError::Bind { address: resolved, source })?;
        socket.set_read_timeout(Some(STOP_POLL)).map_err(SetpointStreamError::Setup)?;
        let local_addr = socket.local_addr().map_err(SetpointStreamError::Setup)?;
        let slots = Arc::new(Slots::default());
        let counters = Arc::new(Counters::default());
        let thread = {
            let (slots, counters) = (slots.clone(), counters.clone());
            ReaderThread::spawn("parapose-setpoints", move |stop| {
                let mut reader = Reader::new(bounds, timing);
                let mut buffer = [0u8; 256];
                while !stop.load(Ordering::Relaxed) {
                    // Timeouts (to check the flag), EINTR, ICMP errors: keep reading.
                    if let Ok(len) = socket.recv(&mut buffer) {
                        reader.take(&buffer[..len], monotonic_now_ns(), &slots, &counters);
                    }
                }
            })
            .map_err(SetpointStreamError::Setup)?
        };
        Ok(SetpointStream { slots, counters, local_addr, thread })
    }

    /// Where it listens.
    pub fn local_addr(&self) -> SocketAddr {
        self.local_addr
    }

    /// Run the reader thread under `SCHED_FIFO` at `priority`.
    pub fn set_reader_fifo_priority(&self, priority: i32) -> Grant {
        self.thread.set_fifo_priority(priority)
    }

    /// A reader of the slots for the loop.
    pub fn source(&self) -> SetpointSource {
        SetpointSource { slots: self.slots.clone(), last: None }
    }

    /// The counts so far.
    pub fn stats(&self) -> SetpointStreamStats {
        let c = &self.counters;
        let load = |counter: &AtomicU64| counter.load(Ordering::Relaxed);
        SetpointStreamStats {
            datagrams: load(&c.datagrams),
            published: load(&c.published),
            refused: load(&c.refused),
            duplicates: load(&c.duplicates),
            out_of_order: load(&c.out_of_order),
            late: load(&c.late),
            clock_jumps: load(&c.clock_jumps),
            sequence_gaps: load(&c.sequence_gaps),
            clock_offset_ns: c.clock_offset_ns.load(Ordering::Relaxed),
            max_lateness_ns: load(&c.max_lateness_ns),
            last_lateness_ns: load(&c.last_lateness_ns),
        }
    }

    /// Stop the reader (within about 20 ms) and return the final counts.
    pub fn stop(mut self) -> SetpointStreamStats {
        self.thread.stop();
        self.stats()
    }
}

/// The reader's state between datagrams.
struct Reader {
    bounds: PoseBounds,
    max_latency_ns: u64,
    clock: ClockOffset,
    last_sequence: Option<u64>,
}

impl Reader {
    fn new(bounds: PoseBounds, timing: SetpointStreamTiming) -> Self {
        Self {
            bounds,
            max_latency_ns: (timing.max_latency_s * 1e9) as u64,
            clock: ClockOffset::new(timing.offset_window_s, timing.clock_jump_s),
            last_sequence: None,
        }
    }

    /// One datagram's bytes, arrived at `arrival_ns`: checked, counted, published if it passes.
    fn take(&mut self, bytes: &[u8], arrival_ns: u64, slots: &Slots, counters: &Counters) {
        let count = |counter: &AtomicU64| counter.fetch_add(1, Ordering::Relaxed);
        count(&counters.datagrams);
        let Ok(datagram) = SetpointDatagram::decode(bytes, &self.bounds) else {
            count(&counters.refused);
            return;
        };
        if let Some(last) = self.last_sequence {
            if datagram.sequence == last {
                count(&counters.duplicates);
                return;
            }
            if datagram.sequence < last {
                count(&counters.out_of_order);
                return;
            }
        }
        let (local_ns, lateness_ns) = match self.clock.observe(datagram.sender_time_ns, arrival_ns) {
            ClockVerdict::Jumped(_) => {
                count(&counters.clock_jumps);
                return;
            }
            ClockVerdict::OnTime { local_ns, lateness_ns } => (local_ns, lateness_ns),
        };
        counters.clock_offset_ns.store(self.clock.offset_ns().unwrap_or(0), Ordering::Relaxed);
        if lateness_ns > self.max_latency_ns {
            count(&counters.late);
            return;
        }
        if let Some(last) = self.last_sequence {
            counters.sequence_gaps.fetch_add(datagram.sequence - last - 1, Ordering::Relaxed);
        }
        self.last_sequence = Some(datagram.sequence);
        match datagram.velocity() {
            Some(velocity) => slots.velocity.publish_captured(&velocity, arrival_ns, local_ns),
            None => slots.velocity.publish(&[0.0; 6], arrival_ns),
        };
        slots.pose.publish_captured(&datagram.pose, arrival_ns, local_ns);
        counters.last_lateness_ns.store(lateness_ns, Ordering::Relaxed);
        counters.max_lateness_ns.fetch_max(lateness_ns, Ordering::Relaxed);
        count(&counters.published);
    }
}

/// The loop's reader of a stream's slots: the latest target, without blocking.
#[derive(Debug, Clone)]
pub struct SetpointSource {
    slots: Arc<Slots>,
    last: Option<StreamTarget>,
}

/// Reads of the pair before keeping the previous target (the writer is mid-pair for two
/// publishes, a few dozen stores).
const PAIR_ATTEMPTS: usize = 8;

impl SetpointSource {
    /// The latest consistent target (its pose and velocity of one datagram), `None` before the
    /// first; the same target (same `sequence`) until a newer one is published.
    pub fn latest(&mut self) -> Option<StreamTarget> {
        for _ in 0..PAIR_ATTEMPTS {
            // The pose is published after the velocity: a pose read first, then a velocity of
            // the same sequence, are one datagram's.
            let (Some(pose), Some(velocity)) = (self.slots.pose.read(), self.slots.velocity.read()) else {
                break;
            };
            if pose.sequence == velocity.sequence {
                self.last = Some(StreamTarget {
                    sequence: pose.sequence,
                    pose: pose.pose,
                    velocity: velocity.capture_ns.map(|_| velocity.pose),
                    time_ns: pose.capture_ns.unwrap_or(pose.arrival_ns),
                });
                break;
            }
            std::hint::spin_loop();
        }
        self.last
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MS: u64 = 1_000_000;

    #[test]
    fn the_offset_is_the_fastest_datagrams_and_follows_a_drifting_clock() {
        let mut clock = ClockOffset::new(2.0, 0.25);
        // Sent at `sent` on our clock; the sender's clock 100 s behind and 50 ppm slow; latencies
        // 2-9 ms, the fastest (1 ms) once a second.
        let sender_clock = |sent: u64| sent - 100_000 * MS - sent / 20_000;
        let mut last_offset = 0;
        for k in 0..10_000u64 {
            let sent = 200_000 * MS + k * MS;
            let latency = if k % 1000 == 0 { MS } else { (2 + k % 8) * MS };
            match clock.observe(sender_clock(sent), sent + latency) {
                ClockVerdict::OnTime { lateness_ns, .. } => {
                    assert!(lateness_ns <= 9 * MS + MS / 2, "{k}: {lateness_ns}")
                }
                ClockVerdict::Jumped(change) => panic!("{k}: a drift is not a jump ({change} ns)"),
            }
            last_offset = clock.offset_ns().unwrap();
        }
        // The offset of the last windows' fastest datagrams (their drift within 0.2 ms), not the
        // first second's (0.5 ms less).
        let end = 210_000 * MS;
        let expected = (100_000 * MS + MS + end / 20_000) as i64;
        assert!((last_offset - expected).abs() < 300_000, "{last_offset} vs {expected}");
    }

    #[test]
    fn a_jump_either_way_restarts_the_estimate() {
        let mut clock = ClockOffset::new(2.0, 0.25);
        assert!(matches!(clock.observe(1_000 * MS, 1_001 * MS), ClockVerdict::OnTime { lateness_ns: 0, .. }));
        assert_eq!(clock.observe(1_010 * MS + 300 * MS, 1_011 * MS), ClockVerdict::Jumped(-300 * MS as i64));
        assert!(matches!(clock.observe(1_320 * MS, 1_021 * MS), ClockVerdict::OnTime { lateness_ns: 0, .. }));
        assert_eq!(clock.offset_ns(), Some(-299 * MS as i64));
        assert!(matches!(clock.observe(1_030 * MS, 1_031 * MS), ClockVerdict::Jumped(_)));
    }
}
