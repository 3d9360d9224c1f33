//! [`VrpnTracker`]: a VRPN server's tracker poses (mainline protocol, as `vrpn_server` and the
//! VRPN servers of Vicon Tracker, OptiTrack Motive and ART DTrack speak it;
//! `docs/trackers-vrpn.md`) read over a TCP connection by a reader thread and handed, as
//! [`MocapFrame`]s, to a [`MocapPublisher`] (the run) or a [`ProbeRecorder`] (the probe).
//!
//! **Bodies.** VRPN names devices, not bodies: `body = "Platform"` is the device (sender) of that
//! name, sensor 0 — Vicon Tracker and Motive serve one device per rigid body, named after it;
//! `body_id = N` is sensor N of the device the URL names (`vrpn://Tracker0@host`), as
//! `vrpn_server` serves several sensors on one device. **Tracking.** VRPN has no tracking-valid
//! flag: a body is a sample when its message arrives; the platform's frame carries the base
//! reference's last pose, untracked when it is older than `stale_ns`. **Time.** The capture time
//! is the message's timestamp, the server's wall clock (only differences of it are meaningful
//! here: the runtime dates a sample by its arrival less the run file's latency).
//!
//! The reader reads into a fixed buffer and reuses one frame: no allocation per message
//! (`tests/vrpn_no_alloc.rs`). A message the decoder refuses is counted and not used; a stream
//! that cannot be framed any further, a disconnect or an EOF ends the connection, and with
//! `reconnect` the reader connects again with a bounded backoff (no samples meanwhile: the
//! supervisor's stale/degrade/stop policy applies).

#![cfg_attr(not(test), deny(clippy::unwrap_used, clippy::expect_used, clippy::panic))]

use std::net::{SocketAddr, TcpStream};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

use parapose_core::protocol::{PoseBounds, VrpnVersion};

use crate::drivers::io::{counters, Counter, SlotTracker};
use crate::drivers::mocap::{FrameSink, MocapPublisher, MocapPublisherHandle, MocapStats, ResolvedBodies};
use crate::drivers::reader_thread::{sleep_unless_stopped, ReaderThread};
use crate::drivers::vrpn_session::{connect, handshake_until};
pub use crate::drivers::vrpn_session::{probe, VrpnTrackerConfig, VrpnTrackerError};
use crate::drivers::vrpn_stream::{Assembler, ConnectionCounts, Inbox, Selection, BASE_SLOT, PLATFORM_SLOT};
use crate::time::schedule::Grant;

/// The first and the longest wait between reconnection attempts.
const BACKOFF: (Duration, Duration) = (Duration::from_millis(50), Duration::from_secs(1));

impl VrpnTrackerConfig {
    /// Connect, check the version, find the bodies (a clear error when the server cannot be
    /// reached, speaks another version, has no such device or sends no pose of that body), then
    /// start the reader.
    pub fn open(&self) -> Result<VrpnTracker, VrpnTrackerError> {
        VrpnTracker::open(self, PoseBounds::default())
    }
}

/// What the reader counted: the publisher's counts and the connection's.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct VrpnTrackerStats {
    /// The frames and poses ([`MocapStats`]).
    pub mocap: MocapStats,
    /// Messages read (every type).
    pub messages: u64,
    /// Connections made (the first, then one per reconnection).
    pub connections: u64,
    /// Connections that ended (EOF, an error, the server's disconnect, an unframeable stream).
    pub disconnects: u64,
}

impl VrpnTrackerStats {
    /// The counts by stable name, for a report.
    pub fn counters(&self) -> Vec<(&'static str, Counter)> {
        let mut all = self.mocap.counters();
        all.extend(counters!(self; messages, connections, disconnects));
        all
    }
}

/// The reader thread, its publisher's handle and the connection's counts; stopped on drop.
#[derive(Debug)]
pub struct VrpnTracker {
    handle: MocapPublisherHandle,
    counts: Arc<ConnectionCounts>,
    version: VrpnVersion,
    peer: SocketAddr,
    thread: ReaderThread,
}

impl VrpnTracker {
    /// [`VrpnTrackerConfig::open`] with the plausibility `bounds` of the published poses.
    pub fn open(config: &VrpnTrackerConfig, bounds: PoseBounds) -> Result<VrpnTracker, VrpnTrackerError> {
        let bounds = bounds.validate().map_err(VrpnTrackerError::Bounds)?;
        let choice = config.bodies.as_ref().ok_or(VrpnTrackerError::NoBody)?;
        let platform = config.wanted(&choice.platform)?;
        let base = choice.base.as_ref().map(|b| config.wanted(b)).transpose()?;
        let selection = Selection::Run { platform, base, stale_ns: config.stale_ns };
        let resolved =
            ResolvedBodies { platform: PLATFORM_SLOT, base: choice.base.as_ref().map(|_| BASE_SLOT) };
        let (mut publisher, handle) = MocapPublisher::new(resolved, bounds);
        let counts = Arc::new(ConnectionCounts::default());
        let (mut stream, version) = connect(config, &counts)?;
        let mut assembler = Assembler::new(selection);
        let mut inbox = Inbox::new();
        let timeout = Duration::from_nanos(config.connect_timeout_ns);
        handshake_until(
            config,
            &mut stream,
            &mut inbox,
            &mut assembler,
            &mut publisher,
            &counts,
            timeout,
            |_| handle.stats().published > 0,
        )?;
        let peer = config.socket_addr()?;
        let thread = {
            let (config, counts) = (config.clone(), counts.clone());
            ReaderThread::spawn("parapose-vrpn-tracker", move |stop| {
                read_loop(&config, stream, inbox, assembler, &mut publisher, &counts, stop)
            })
            .map_err(VrpnTrackerError::Setup)?
        };
        Ok(VrpnTracker { handle, counts, version, peer, thread })
    }

    /// The version the server announced.
    pub fn version(&self) -> VrpnVersion {
        self.version
    }

    /// The server's address.
    pub fn peer_addr(&self) -> SocketAddr {
        self.peer
    }

    /// Run the reader thread under `SCHED_FIFO` at `priority` ([`ReaderThread::set_fifo_priority`]).
    pub fn set_reader_fifo_priority(&self, priority: i32) -> Grant {
        self.thread.set_fifo_priority(priority)
    }

    /// A reader of the slot for the loop.
    pub fn source(&self) -> SlotTracker {
        self.handle.source()
    }

    /// The counts so far.
    pub fn stats(&self) -> VrpnTrackerStats {
        let c = &*self.counts;
        VrpnTrackerStats {
            mocap: self.handle.stats(),
            messages: c.messages.load(Ordering::Relaxed),
            connections: c.connections.load(Ordering::Relaxed),
            disconnects: c.disconnects.load(Ordering::Relaxed),
        }
    }

    /// Stop the reader (within about one read timeout, or one reconnection attempt) and return the
    /// final counts.
    pub fn stop(mut self) -> VrpnTrackerStats {
        self.thread.stop();
        self.stats()
    }
}

fn read_loop(
    config: &VrpnTrackerConfig,
    mut stream: TcpStream,
    mut inbox: Inbox,
    mut assembler: Assembler,
    sink: &mut impl FrameSink,
    counts: &ConnectionCounts,
    stop: &AtomicBool,
) {
    loop {
        while !stop.load(Ordering::Relaxed) {
            match inbox.read_from(&mut stream, &mut assembler, sink, counts) {
                Ok(true) => {}
                Ok(false) | Err(_) => break,
            }
        }
        if stop.load(Ordering::Relaxed) {
            return;
        }
        counts.disconnects.fetch_add(1, Ordering::Relaxed);
        // The server told us to go, or went: a last goodbye is not needed.
        let _ = stream.shutdown(std::net::Shutdown::Both);
        if !config.reconnect {
            return;
        }
        inbox.clear();
        assembler.reset();
        let mut backoff = BACKOFF.0;
        stream = loop {
            if !sleep_unless_stopped(backoff, stop) {
                return;
            }
            match connect(config, counts) {
                Ok((stream, _)) => break stream,
                Err(_) => backoff = (backoff * 2).min(BACKOFF.1),
            }
        };
    }
}
