//! [`QtmTracker`]: Qualisys Track Manager's 6DOF bodies over its RT protocol (TCP, little-endian,
//! port 22223; `docs/trackers-qtm.md`), read by a reader thread and published — the platform
//! body, relative to a base reference body if one is chosen — into the loop's latest-sample slot
//! with QTM's capture timestamp ([`MocapPublisher`]).
//!
//! [`QtmTrackerConfig::open`] connects, negotiates the protocol version, reads the bodies' names
//! from the 6D parameters and resolves the run's [`BodyChoice`] against them before any motion:
//! an unreachable QTM, a version it refuses, a port that does not speak QTM RT or a body it does
//! not have is an error that says what to change. While streaming, damaged packets are counted
//! and never used, untracked bodies (NaN) are not samples; when QTM closes the connection, or
//! starts a new measurement (its bodies may differ), the reader reconnects with a bounded backoff
//! if `reconnect` is set, keeping each body's id by name; meanwhile the slot ages and the
//! supervisor's stale/degrade/stop policy applies.
//! [`QtmTrackerConfig::probe`] lists what QTM streams for `parapose tracker probe`.

#![cfg_attr(not(test), deny(clippy::unwrap_used, clippy::expect_used, clippy::panic))]

use std::net::SocketAddr;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::time::Duration;

use parapose_core::protocol::{PoseBounds, QTM_LITTLE_ENDIAN_PORT};

use crate::drivers::io::{counters, Counter, SlotTracker};
use crate::drivers::mocap::{
    BodyChoice, BodyNames, MocapPublisher, MocapPublisherHandle, MocapStats, ProbeRecorder, ProbeReport,
    ResolvedBodies,
};
pub use crate::drivers::qtm_session::QtmTrackerError;
use crate::drivers::qtm_session::{
    Handshake, IdMap, QtmReader, QtmSession, StreamCounts, StreamEnd, OLDEST_MINOR,
};
use crate::drivers::reader_thread::{sleep_unless_stopped, ReaderThread};
use crate::time::clock::monotonic_now_ns;
use crate::time::schedule::Grant;

/// The RT protocol version asked for by default (QTM 2019.1 and later speak it).
pub const QTM_DEFAULT_PROTOCOL_VERSION: &str = "1.22";
/// The first and the longest wait between reconnection attempts.
const BACKOFF: (Duration, Duration) = (Duration::from_millis(50), Duration::from_secs(2));

/// The QTM RT tracker's settings: the registry's `TrackerConfig::Qtm`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct QtmTrackerConfig {
    /// QTM's RT server, `"HOST:PORT"` (port 22223: little-endian).
    pub address: String,
    /// The platform body and the base reference (required to open; not to probe).
    pub bodies: Option<BodyChoice>,
    /// The RT protocol version to negotiate, `"1.N"` (default [`QTM_DEFAULT_PROTOCOL_VERSION`]).
    pub protocol_version: String,
    /// `Some(n)`: ask QTM for n frames per second (`StreamFrames Frequency:n`); `None`: every
    /// frame it captures.
    pub frequency_hz: Option<u32>,
    /// Reconnect (with a backoff of 50 ms doubling to 2 s) when QTM closes the connection or
    /// starts a new measurement; otherwise the reader ends and the samples go stale.
    pub reconnect: bool,
}

impl QtmTrackerConfig {
    /// Settings for QTM at `address` with the defaults (version 1.22, every frame, reconnect).
    pub fn new(address: impl Into<String>, bodies: Option<BodyChoice>) -> Self {
        QtmTrackerConfig {
            address: address.into(),
            bodies,
            protocol_version: QTM_DEFAULT_PROTOCOL_VERSION.into(),
            frequency_hz: None,
            reconnect: true,
        }
    }

    fn handshake(&self) -> Result<Handshake<'_>, QtmTrackerError> {
        let bad = || QtmTrackerError::BadVersion { given: self.protocol_version.clone() };
        let (major, minor) = self.protocol_version.split_once('.').ok_or_else(bad)?;
        let minor: u32 = minor.parse().map_err(|_| bad())?;
        if major != "1" || minor < OLDEST_MINOR {
            return Err(bad());
        }
        Ok(Handshake {
            address: &self.address,
            protocol_version: &self.protocol_version,
            frequency_hz: self.frequency_hz,
        })
    }

    /// Connect, check the version, resolve the bodies and start the reader.
    pub fn open(&self) -> Result<QtmTracker, QtmTrackerError> {
        let choice = self.bodies.clone().ok_or(QtmTrackerError::NoBodyChoice)?;
        let session = QtmSession::open(&self.handshake()?)?;
        let resolved = names_of(&session.names).resolve(&choice)?;
        let (publisher, handle) = MocapPublisher::new(resolved, PoseBounds::default());
        let counts = Arc::new(QtmCounts::default());
        let version = session.version.clone();
        let peer = session.peer;
        let thread = {
            let (config, counts) = (self.clone(), counts.clone());
            ReaderThread::spawn("parapose-qtm-tracker", move |stop| {
                run_reader(&config, &choice, resolved, session, publisher, &counts, stop)
            })
            .map_err(QtmTrackerError::Io)?
        };
        Ok(QtmTracker { handle, counts, thread, peer, version })
    }

    /// Connect for `duration` and report every body QTM streams, with the faults found.
    pub fn probe(&self, duration: Duration) -> Result<ProbeReport, QtmTrackerError> {
        let mut session = QtmSession::open(&self.handshake()?)?;
        let names = names_of(&session.names);
        let recorder = ProbeRecorder::default();
        let mut reader = QtmReader::new(recorder.clone());
        let counts = StreamCounts::default();
        let deadline_ns =
            monotonic_now_ns().saturating_add(u64::try_from(duration.as_nanos()).unwrap_or(u64::MAX));
        let ids = IdMap::default();
        let end = reader.stream(&mut session, &ids, &counts, &AtomicBool::new(false), Some(deadline_ns));
        let mut report = recorder.report("qtm", session.version.clone(), &names);
        report.diagnoses = diagnoses(&report, &counts, end, self.bodies.as_ref(), &names);
        Ok(report)
    }
}

/// The bodies' ids (1-based index) and names.
fn names_of(names: &[String]) -> BodyNames {
    BodyNames::new(
        names
            .iter()
            .enumerate()
            .map(|(i, n)| (i32::try_from(i + 1).unwrap_or(i32::MAX), n.clone()))
            .collect(),
    )
}

/// The probe's findings, each saying what to change.
fn diagnoses(
    report: &ProbeReport,
    counts: &StreamCounts,
    end: StreamEnd,
    choice: Option<&BodyChoice>,
    names: &BodyNames,
) -> Vec<String> {
    let mut found = Vec::new();
    let load = |a: &AtomicU64| a.load(Ordering::Relaxed);
    if names.bodies().is_empty() {
        found.push(
            "QTM's project defines no 6DOF body: define the platform's rigid body (Project Options > \
             6DOF Tracking)"
                .into(),
        );
    }
    // The faults any tracker can have (nothing streamed, a body never tracked, damaged packets)
    // are the probe's front end's (`run/probe.py`); these are QTM's.
    if report.frames == 0 && load(&counts.no_more_data) > 0 {
        found.push(
            "QTM answers 'no more data': no measurement runs; start one (File > New) or play a file in \
             real time"
                .into(),
        );
    }
    match end {
        StreamEnd::Lost => {
            found.push("QTM closed the connection during the probe (QTM restarting or closing?)".into())
        }
        StreamEnd::Invalidated(event) => found.push(format!(
            "QTM sent {:?} during the probe: its bodies may have changed; probe again",
            <&str>::from(event)
        )),
        StreamEnd::Stopped => {}
    }
    let (drop, sync) = (load(&counts.drop_rate_2d_max), load(&counts.out_of_sync_2d_max));
    if drop > 0 || sync > 0 {
        found.push(format!(
            "QTM reports 2D frames dropped ({drop}‰) or out of sync ({sync}‰): check the cameras' \
             network and frequency"
        ));
    }
    if let Some(Err(error)) = choice.map(|c| names.resolve(c)) {
        found.push(error.to_string());
    }
    found
}

#[derive(Debug, Default)]
struct QtmCounts {
    stream: StreamCounts,
    disconnects: AtomicU64,
    restarts: AtomicU64,
    reconnects: AtomicU64,
    reconnect_failures: AtomicU64,
}

/// What the QTM reader has counted: the publisher's counts and the connection's.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct QtmTrackerStats {
    /// The frames, samples and refusals ([`MocapStats`]).
    pub mocap: MocapStats,
    /// QTM events received.
    pub events: u64,
    /// "No more data" packets (streaming with no measurement running).
    pub no_more_data: u64,
    /// Error packets QTM sent while streaming.
    pub error_packets: u64,
    /// Packets longer than the reader's buffer, skipped.
    pub skipped_packets: u64,
    /// Connections QTM closed or that failed.
    pub disconnects: u64,
    /// Events after which the bodies may differ (new measurement, QTM closing): reconnected.
    pub restarts: u64,
    /// Reconnections that succeeded.
    pub reconnects: u64,
    /// Reconnection attempts that failed (QTM away, or the chosen body gone).
    pub reconnect_failures: u64,
}

impl QtmTrackerStats {
    /// The counts by stable name, for a report.
    pub fn counters(&self) -> Vec<(&'static str, Counter)> {
        let mut all = self.mocap.counters();
        all.extend(counters!(self; events, no_more_data, error_packets, skipped_packets, disconnects,
            restarts, reconnects, reconnect_failures));
        all
    }
}

/// The reader thread, its slot and counts; stopped and joined on drop.
#[derive(Debug)]
pub struct QtmTracker {
    handle: MocapPublisherHandle,
    counts: Arc<QtmCounts>,
    thread: ReaderThread,
    peer: SocketAddr,
    version: String,
}

impl QtmTracker {
    /// A reader of the slot for the loop.
    pub fn source(&self) -> SlotTracker {
        self.handle.source()
    }

    /// QTM's address.
    pub fn peer(&self) -> SocketAddr {
        self.peer
    }

    /// The versions spoken, `"RT 1.22, QTM Version is …"`.
    pub fn version(&self) -> &str {
        &self.version
    }

    /// Run the reader thread under `SCHED_FIFO` at `priority` ([`ReaderThread::set_fifo_priority`]).
    pub fn set_reader_fifo_priority(&self, priority: i32) -> Grant {
        self.thread.set_fifo_priority(priority)
    }

    /// The counts so far.
    pub fn stats(&self) -> QtmTrackerStats {
        let c = &*self.counts;
        let load = |a: &AtomicU64| a.load(Ordering::Relaxed);
        QtmTrackerStats {
            mocap: self.handle.stats(),
            events: load(&c.stream.events),
            no_more_data: load(&c.stream.no_more_data),
            error_packets: load(&c.stream.error_packets),
            skipped_packets: load(&c.stream.skipped_packets),
            disconnects: load(&c.disconnects),
            restarts: load(&c.restarts),
            reconnects: load(&c.reconnects),
            reconnect_failures: load(&c.reconnect_failures),
        }
    }

    /// Stop the reader (within about 20 ms) and return the final counts.
    pub fn stop(mut self) -> QtmTrackerStats {
        self.thread.stop();
        self.stats()
    }
}

/// The reader thread: stream, and after a lost connection or a new measurement reconnect (if
/// set) until QTM is back with the chosen bodies under the same names.
fn run_reader(
    config: &QtmTrackerConfig,
    choice: &BodyChoice,
    resolved: ResolvedBodies,
    mut session: QtmSession,
    publisher: MocapPublisher,
    counts: &QtmCounts,
    stop: &AtomicBool,
) {
    let original = session.names.clone();
    let mut ids = IdMap::default();
    let mut reader = QtmReader::new(publisher);
    loop {
        match reader.stream(&mut session, &ids, &counts.stream, stop, None) {
            StreamEnd::Stopped => return,
            StreamEnd::Lost => counts.disconnects.fetch_add(1, Ordering::Relaxed),
            StreamEnd::Invalidated(_) => counts.restarts.fetch_add(1, Ordering::Relaxed),
        };
        if !config.reconnect {
            return;
        }
        let mut delay = BACKOFF.0;
        loop {
            if !sleep_unless_stopped(delay, stop) {
                return;
            }
            let reopened = config.handshake().and_then(|h| QtmSession::open(&h));
            let mapped = reopened.ok().and_then(|new| {
                let map = IdMap::new(&original, &new.names);
                let renamed = BodyNames::new(
                    new.names.iter().enumerate().map(|(i, n)| (map.id(i), n.clone())).collect(),
                );
                (renamed.resolve(choice).ok() == Some(resolved)).then_some((new, map))
            });
            match mapped {
                Some((new, map)) => {
                    (session, ids) = (new, map);
                    counts.reconnects.fetch_add(1, Ordering::Relaxed);
                    break;
                }
                None => {
                    counts.reconnect_failures.fetch_add(1, Ordering::Relaxed);
                    delay = (delay * 2).min(BACKOFF.1);
                }
            }
        }
    }
}

/// The default RT port, for front ends that parse `qtm://HOST[:PORT]`.
pub const QTM_DEFAULT_PORT: u16 = QTM_LITTLE_ENDIAN_PORT;
