//! [`UdpTracker`]: the tracker's pose datagrams (`docs/wire-formats.md`, "Pose datagram") read
//! from a UDP port by a reader thread and published, with their arrival time on the loop's clock
//! and their capture time on the tracker's, into a [`LatestSample`] slot that the loop reads
//! through a [`SlotTracker`].
//!
//! Datagrams the decoder refuses (length, magic, version, CRC, status, NaN, a pose outside the
//! plausibility bounds) are dropped and counted; a `lost` datagram (the tracker is alive but
//! sees nothing) is counted and not published, so the sample ages and the supervisor degrades
//! as for a silent tracker; gaps in the sequence between valid datagrams are counted.

use std::net::{SocketAddr, ToSocketAddrs, UdpSocket};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;

use parapose_core::protocol::{PoseBounds, PoseDatagram, TrackerStatus};

use crate::drivers::io::{counters, Counter, LatestSample, SlotTracker};
use crate::drivers::reader_thread::{ReaderThread, STOP_POLL};
use crate::time::clock::monotonic_now_ns;
use crate::time::schedule::Grant;

/// Why a [`UdpTracker`] could not start.
#[derive(Debug, thiserror::Error)]
pub enum UdpTrackerError {
    /// The address does not resolve.
    #[error("the tracker's UDP address {address:?} does not resolve: {reason}")]
    Resolve {
        /// The address as given.
        address: String,
        /// Why.
        reason: String,
    },
    /// The port could not be bound (in use, or not permitted).
    #[error("cannot listen for tracker datagrams on {address}: {source}; choose a free port")]
    Bind {
        /// The address.
        address: SocketAddr,
        /// The OS error.
        source: std::io::Error,
    },
    /// The plausibility bounds are not valid.
    #[error("invalid tracker plausibility bounds: {0}")]
    Bounds(parapose_core::protocol::ProtocolError),
    /// The socket or the reader thread could not be set up.
    #[error("cannot start the UDP tracker reader: {0}")]
    Setup(std::io::Error),
}

/// What the reader has counted.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct UdpTrackerStats {
    /// Datagrams received.
    pub datagrams: u64,
    /// Poses published into the slot (status ok or degraded).
    pub published: u64,
    /// Valid datagrams with status `lost` (not published).
    pub lost_status: u64,
    /// Datagrams refused by the decoder.
    pub refused: u64,
    /// Sequence numbers skipped between valid datagrams (lost on the way or refused).
    pub sequence_gaps: u64,
}

impl UdpTrackerStats {
    /// The counts by stable name, for a report.
    pub fn counters(&self) -> Vec<(&'static str, Counter)> {
        counters!(self; datagrams, published, lost_status, refused, sequence_gaps)
    }
}

/// The UDP tracker's settings: the registry's `TrackerConfig::Udp`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct UdpTrackerConfig {
    /// Where to listen, `"HOST:PORT"` (port 0: any free port).
    pub bind: String,
}

impl UdpTrackerConfig {
    /// Listen and start the reader, with the default plausibility bounds.
    pub fn open(&self) -> Result<UdpTracker, UdpTrackerError> {
        UdpTracker::spawn(self.bind.as_str(), PoseBounds::default())
    }
}

#[derive(Debug, Default)]
struct Counters {
    datagrams: AtomicU64,
    published: AtomicU64,
    lost_status: AtomicU64,
    refused: AtomicU64,
    sequence_gaps: AtomicU64,
}

/// The reader thread and its slot; stopped and joined on drop.
#[derive(Debug)]
pub struct UdpTracker {
    slot: Arc<LatestSample>,
    counters: Arc<Counters>,
    local_addr: SocketAddr,
    thread: ReaderThread,
}

impl UdpTracker {
    /// Listen on `address` (e.g. `"0.0.0.0:47100"`, port 0 for any) for pose datagrams and
    /// publish those within `bounds`.
    pub fn spawn(
        address: impl ToSocketAddrs + std::fmt::Debug,
        bounds: PoseBounds,
    ) -> Result<UdpTracker, UdpTrackerError> {
        let bounds = bounds.validate().map_err(UdpTrackerError::Bounds)?;
        let text = format!("{address:?}");
        let resolved = address
            .to_socket_addrs()
            .map_err(|e| UdpTrackerError::Resolve { address: text.clone(), reason: e.to_string() })?
            .next()
            .ok_or_else(|| UdpTrackerError::Resolve { address: text, reason: "no address".into() })?;
        let socket = UdpSocket::bind(resolved)
            .map_err(|source| UdpTrackerError::Bind { address: resolved, source })?;
        socket.set_read_timeout(Some(STOP_POLL)).map_err(UdpTrackerError::Setup)?;
        let local_addr = socket.local_addr().map_err(UdpTrackerError::Setup)?;
        let slot = LatestSample::new_shared();
        let counters = Arc::new(Counters::default());
        let thread = {
            let (slot, counters) = (slot.clone(), counters.clone());
            ReaderThread::spawn("parapose-udp-tracker", move |stop| {
                read_loop(&socket, &bounds, &slot, &counters, stop)
            })
            .map_err(UdpTrackerError::Setup)?
        };
        Ok(UdpTracker { slot, counters, local_addr, thread })
    }

    /// Where it listens.
    pub fn local_addr(&self) -> SocketAddr {
        self.local_addr
    }

    /// Run the reader thread under `SCHED_FIFO` at `priority` ([`ReaderThread::set_fifo_priority`]).
    pub fn set_reader_fifo_priority(&self, priority: i32) -> Grant {
        self.thread.set_fifo_priority(priority)
    }

    /// A reader of the slot for the loop.
    pub fn source(&self) -> SlotTracker {
        SlotTracker::new(self.slot.clone())
    }

    /// The counts so far.
    pub fn stats(&self) -> UdpTrackerStats {
        let c = &self.counters;
        UdpTrackerStats {
            datagrams: c.datagrams.load(Ordering::Relaxed),
            published: c.published.load(Ordering::Relaxed),
            lost_status: c.lost_status.load(Ordering::Relaxed),
            refused: c.refused.load(Ordering::Relaxed),
            sequence_gaps: c.sequence_gaps.load(Ordering::Relaxed),
        }
    }

    /// Stop the reader (within about 20 ms) and return the final counts.
    pub fn stop(mut self) -> UdpTrackerStats {
        self.thread.stop();
        self.stats()
    }
}

fn read_loop(
    socket: &UdpSocket,
    bounds: &PoseBounds,
    slot: &LatestSample,
    counters: &Counters,
    stop: &AtomicBool,
) {
    // Larger than a datagram, so an oversized one is refused for its length, not truncated.
    let mut buffer = [0u8; 256];
    let mut last_sequence: Option<u64> = None;
    while !stop.load(Ordering::Relaxed) {
        let len = match socket.recv(&mut buffer) {
            Ok(len) => len,
            // Timeouts (to check the flag), EINTR, and ICMP errors of earlier sends: keep reading.
            Err(_) => continue,
        };
        let arrival_ns = monotonic_now_ns();
        counters.datagrams.fetch_add(1, Ordering::Relaxed);
        let datagram = match PoseDatagram::decode(&buffer[..len], bounds) {
            Ok(datagram) => datagram,
            Err(_) => {
                counters.refused.fetch_add(1, Ordering::Relaxed);
                continue;
            }
        };
        if let Some(last) = last_sequence {
            let gap = datagram.sequence.wrapping_sub(last).wrapping_sub(1);
            // A sequence going back (a restarted tracker) is not a gap.
            if gap < u64::MAX / 2 {
                counters.sequence_gaps.fetch_add(gap, Ordering::Relaxed);
            }
        }
        last_sequence = Some(datagram.sequence);
        if datagram.status == TrackerStatus::Lost {
            counters.lost_status.fetch_add(1, Ordering::Relaxed);
            continue;
        }
        slot.publish_captured(&datagram.pose, arrival_ns, datagram.capture_time_ns);
        counters.published.fetch_add(1, Ordering::Relaxed);
    }
}
