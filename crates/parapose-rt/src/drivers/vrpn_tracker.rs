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

use std::io::{ErrorKind, Read, Write};
use std::net::{SocketAddr, TcpStream, ToSocketAddrs};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::time::Duration;

use parapose_core::protocol::{
    check_cookie, check_time, decode_pos_quat, encode_cookie, split_message, MocapBody, MocapFrame,
    PoseBounds, VrpnError, VrpnHeader, VrpnNames, VrpnVersion, MOCAP_MAX_BODIES, VRPN_COOKIE_LEN,
    VRPN_DISCONNECT_MESSAGE, VRPN_HEADER_LEN, VRPN_MAX_BODY_LEN,
};

use crate::drivers::io::{counters, Counter, SlotTracker};
use crate::drivers::mocap::{
    BodyChoice, BodySelector, FrameSink, MocapPublisher, MocapPublisherHandle, MocapStats, ResolvedBodies,
};
use crate::drivers::reader_thread::ReaderThread;
use crate::time::clock::monotonic_now_ns;
use crate::time::schedule::Grant;

use crate::drivers::vrpn_session::{connect, handshake_until};
pub use crate::drivers::vrpn_session::{probe, VrpnTrackerError};

/// How often the reader checks its stop flag while nothing arrives.
pub(crate) const STOP_POLL: Duration = Duration::from_millis(20);
/// The first and the longest wait between reconnection attempts.
const BACKOFF: (Duration, Duration) = (Duration::from_millis(50), Duration::from_secs(1));
/// The receive buffer: several messages (a Pos_Quat message is 88 bytes) and the longest body.
pub(crate) const BUFFER_LEN: usize = 2 * (VRPN_HEADER_LEN + VRPN_MAX_BODY_LEN);
/// Frame slot of the platform and of the base reference in the run's frames.
const PLATFORM_SLOT: i32 = 0;
const BASE_SLOT: i32 = 1;

/// The VRPN tracker's settings: the registry's `TrackerConfig::Vrpn`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct VrpnTrackerConfig {
    /// The server, `"HOST:PORT"` (VRPN's port is 3883).
    pub address: String,
    /// The device the URL names (`Tracker0` of `Tracker0@host`), whose sensors `body_id` selects.
    pub tracker: Option<String>,
    /// The platform (and base reference) body; `None` only for a probe.
    pub bodies: Option<BodyChoice>,
    /// A base reference body older than this is untracked in the platform's frame, ns.
    pub stale_ns: u64,
    /// How long `open` waits for the connection, the server's descriptions and the first usable
    /// pose (the platform's, with the base reference's when one is chosen), ns.
    pub connect_timeout_ns: u64,
    /// Connect again after the connection ends (a restarted server).
    pub reconnect: bool,
}

impl VrpnTrackerConfig {
    /// The defaults for a server at `address`: 100 ms stale threshold, 2 s to connect, reconnect.
    pub fn new(address: impl Into<String>, tracker: Option<String>, bodies: Option<BodyChoice>) -> Self {
        VrpnTrackerConfig {
            address: address.into(),
            tracker,
            bodies,
            stale_ns: 100_000_000,
            connect_timeout_ns: 2_000_000_000,
            reconnect: true,
        }
    }

    /// Connect, check the version, find the bodies (a clear error when the server cannot be
    /// reached, speaks another version, has no such device or sends no pose of that body), then
    /// start the reader.
    pub fn open(&self) -> Result<VrpnTracker, VrpnTrackerError> {
        VrpnTracker::open(self, PoseBounds::default())
    }

    /// The server's socket address.
    pub(crate) fn socket_addr(&self) -> Result<SocketAddr, VrpnTrackerError> {
        let resolve = |reason: String| VrpnTrackerError::Resolve { address: self.address.clone(), reason };
        self.address
            .to_socket_addrs()
            .map_err(|e| resolve(e.to_string()))?
            .next()
            .ok_or_else(|| resolve("no address".into()))
    }

    /// The `(device, sensor)` of a body selector.
    pub(crate) fn wanted(&self, selector: &BodySelector) -> Result<(String, i32), VrpnTrackerError> {
        match selector {
            BodySelector::Name(name) => Ok((name.clone(), 0)),
            BodySelector::Id(sensor) => match &self.tracker {
                Some(device) => Ok((device.clone(), *sensor)),
                None => Err(VrpnTrackerError::NoDeviceForSensor { sensor: *sensor }),
            },
        }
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

#[derive(Debug, Default)]
pub(crate) struct ConnectionCounts {
    pub(crate) messages: AtomicU64,
    pub(crate) connections: AtomicU64,
    pub(crate) disconnects: AtomicU64,
}

/// Which messages become frames, and with which bodies.
#[derive(Clone, Debug)]
pub(crate) enum Selection {
    /// The run: the platform's message makes a frame (slot 0), with the base reference's last
    /// pose (slot 1) when one is chosen.
    Run { platform: (String, i32), base: Option<(String, i32)>, stale_ns: u64 },
    /// The probe: every pose is a frame of its one body, whose id is its index in
    /// [`Assembler::seen`].
    Every,
}

/// One connection's decoding state: the server's names, the `(sender, sensor)` pairs seen, the
/// bodies being assembled. Sans-io (the reader and the no-allocation test feed it messages).
#[derive(Debug)]
pub(crate) struct Assembler {
    pub(crate) names: VrpnNames,
    pub(crate) selection: Selection,
    /// Sender ids of the platform and base devices, once described.
    ids: [Option<i32>; 2],
    seen: [(i32, i32); MOCAP_MAX_BODIES],
    seen_count: usize,
    base: Option<(MocapBody, u64)>,
    frame: MocapFrame,
    /// The latest server timestamp, ns of its wall clock.
    pub(crate) last_time_ns: Option<u64>,
}

/// What a message meant for the connection.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Step {
    /// Go on reading.
    Continue,
    /// The server said it disconnects.
    Disconnect,
}

impl Assembler {
    pub(crate) fn new(selection: Selection) -> Self {
        Assembler {
            names: VrpnNames::default(),
            selection,
            ids: [None; 2],
            seen: [(0, 0); MOCAP_MAX_BODIES],
            seen_count: 0,
            base: None,
            frame: MocapFrame::default(),
            last_time_ns: None,
        }
    }

    /// Forget the connection's names (ids are the server's, and change when it restarts).
    fn reset(&mut self) {
        self.names.clear();
        self.ids = [None; 2];
        self.base = None;
    }

    /// The `(sender, sensor)` pairs seen, in order.
    pub(crate) fn seen(&self) -> &[(i32, i32)] {
        &self.seen[..self.seen_count]
    }

    fn note_seen(&mut self, pair: (i32, i32)) -> Option<usize> {
        if let Some(index) = self.seen().iter().position(|p| *p == pair) {
            return Some(index);
        }
        let slot = self.seen.get_mut(self.seen_count)?;
        *slot = pair;
        self.seen_count += 1;
        Some(self.seen_count - 1)
    }

    fn resolve_ids(&mut self) {
        if let Selection::Run { platform, base, .. } = &self.selection {
            self.ids[0] = self.names.sender_id(platform.0.as_bytes());
            self.ids[1] = base.as_ref().and_then(|b| self.names.sender_id(b.0.as_bytes()));
        }
    }

    /// Take one message in; a refused one is `Err` (the caller counts it).
    pub(crate) fn message(
        &mut self,
        header: &VrpnHeader,
        body: &[u8],
        arrival_ns: u64,
        sink: &mut impl FrameSink,
    ) -> Result<Step, VrpnError> {
        if header.kind < 0 {
            if header.kind == VRPN_DISCONNECT_MESSAGE {
                return Ok(Step::Disconnect);
            }
            self.names.describe(header, body)?;
            self.resolve_ids();
            return Ok(Step::Continue);
        }
        if Some(header.kind) != self.names.pos_quat_type {
            return Ok(Step::Continue);
        }
        check_time(header)?;
        let value = decode_pos_quat(body)?;
        self.last_time_ns = Some(header.time_ns());
        let index = self.note_seen((header.sender, value.sensor));
        let mut body = MocapBody {
            id: PLATFORM_SLOT,
            position_m: value.position_m,
            quaternion_wxyz: value.quaternion_wxyz(),
            tracked: true,
        };
        let is = |slot: usize, wanted: &(String, i32)| {
            self.ids[slot] == Some(header.sender) && wanted.1 == value.sensor
        };
        match &self.selection {
            Selection::Every => {
                // Past the frame's capacity of pairs: counted as an overflow.
                self.frame.clear();
                self.frame.frame_number = u64::from(header.sequence);
                self.frame.capture_ns = Some(header.time_ns());
                match index {
                    Some(index) => {
                        body.id = index as i32;
                        self.frame.push(body);
                    }
                    None => self.frame.overflowed = 1,
                }
                sink.frame(&self.frame, arrival_ns);
            }
            Selection::Run { base: Some(base), .. } if is(1, base) => {
                body.id = BASE_SLOT;
                self.base = Some((body, arrival_ns));
            }
            Selection::Run { platform, base, stale_ns } if is(0, platform) => {
                self.frame.clear();
                self.frame.frame_number = u64::from(header.sequence);
                self.frame.capture_ns = Some(header.time_ns());
                self.frame.push(body);
                if let (Some(_), Some((mut reference, at_ns))) = (base, self.base) {
                    reference.tracked = arrival_ns.saturating_sub(at_ns) <= *stale_ns;
                    self.frame.push(reference);
                }
                sink.frame(&self.frame, arrival_ns);
            }
            Selection::Run { .. } => {}
        }
        Ok(Step::Continue)
    }
}

/// A connection's receive buffer: bytes are read into its tail and whole messages taken off its
/// front.
#[derive(Debug)]
pub(crate) struct Inbox {
    buffer: Box<[u8; BUFFER_LEN]>,
    filled: usize,
}

impl Inbox {
    pub(crate) fn new() -> Self {
        Inbox { buffer: Box::new([0; BUFFER_LEN]), filled: 0 }
    }

    /// Read once from `stream` (its read timeout bounds the wait) and hand every whole message to
    /// `assembler`. `Ok(false)`: the connection is over (EOF, the server's disconnect, a stream
    /// that cannot be framed); a read timeout is `Ok(true)`.
    pub(crate) fn read_from(
        &mut self,
        stream: &mut impl Read,
        assembler: &mut Assembler,
        sink: &mut impl FrameSink,
        counts: &ConnectionCounts,
    ) -> std::io::Result<bool> {
        let len = match stream.read(&mut self.buffer[self.filled..]) {
            Ok(0) => return Ok(false),
            Ok(len) => len,
            Err(e)
                if matches!(
                    e.kind(),
                    ErrorKind::WouldBlock | ErrorKind::TimedOut | ErrorKind::Interrupted
                ) =>
            {
                return Ok(true)
            }
            Err(e) => return Err(e),
        };
        let arrival_ns = monotonic_now_ns();
        self.filled += len;
        let mut start = 0;
        let mut open = true;
        while open {
            match split_message(&self.buffer[start..self.filled]) {
                Ok(Some((header, body, used))) => {
                    counts.messages.fetch_add(1, Ordering::Relaxed);
                    match assembler.message(&header, body, arrival_ns, sink) {
                        Ok(Step::Continue) => {}
                        Ok(Step::Disconnect) => open = false,
                        Err(_) => sink.refused(),
                    }
                    start += used;
                }
                Ok(None) => break,
                Err(_) => {
                    sink.refused();
                    open = false;
                }
            }
        }
        self.buffer.copy_within(start..self.filled, 0);
        self.filled -= start;
        Ok(open)
    }

    /// Forget the bytes of an ended connection.
    fn clear(&mut self) {
        self.filled = 0;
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

/// Sleep `duration` in [`STOP_POLL`] steps; `false` when asked to stop meanwhile.
pub(crate) fn sleep_unless_stopped(duration: Duration, stop: &AtomicBool) -> bool {
    let mut left = duration;
    while !left.is_zero() {
        if stop.load(Ordering::Relaxed) {
            return false;
        }
        let step = left.min(STOP_POLL);
        std::thread::sleep(step);
        left -= step;
    }
    !stop.load(Ordering::Relaxed)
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

/// This side's cookie, written on a new connection.
pub(crate) fn send_cookie(stream: &mut TcpStream) -> std::io::Result<()> {
    stream.write_all(&encode_cookie())
}

/// The peer's cookie, read within the stream's read timeout.
pub(crate) fn read_cookie(stream: &mut TcpStream) -> Result<VrpnVersion, VrpnTrackerError> {
    let mut cookie = [0u8; VRPN_COOKIE_LEN];
    stream.read_exact(&mut cookie).map_err(VrpnTrackerError::NoCookie)?;
    check_cookie(&cookie).map_err(VrpnTrackerError::Cookie)
}
