//! [`NatNetTracker`]: OptiTrack Motive's NatNet stream (3.x, 4.x) read by a reader thread into the
//! loop's latest-sample slot (`docs/trackers-natnet.md`).
//!
//! [`NatNetTrackerConfig::open`] connects on the command channel (`NAT_CONNECT` →
//! `NAT_SERVERINFO`: the NatNet version, checked; the camera clock's frequency; unicast or
//! multicast, checked against the run file's), asks for the model definitions (`NAT_MODELDEF`:
//! the rigid bodies' names) and resolves the run file's platform (and base reference) body against
//! them — each failure a [`NatNetTrackerError`] that says what to change, before any motion —
//! then starts the reader. In unicast the frames come to the client's command socket (as Motive
//! sends them), kept alive by a `NAT_KEEPALIVE` a second; in multicast the reader joins the group
//! on the data port. The reader decodes each `NAT_FRAMEOFDATA` into one reused [`MocapFrame`]
//! (no allocation per packet) and hands it to a [`FrameSink`]: the run's [`MocapPublisher`], or
//! the probe's [`ProbeRecorder`]. With `reconnect`, a stream silent for [`SILENCE_BEFORE_RECONNECT`]
//! is connected again (`NAT_CONNECT` with a backoff doubling from 0.25 s to 4 s), as after a Motive
//! restart; meanwhile nothing is published, so the supervisor's stale/degrade/stop applies.

#![cfg_attr(not(test), deny(clippy::unwrap_used, clippy::expect_used, clippy::panic))]

use std::net::{Ipv4Addr, SocketAddr, SocketAddrV4, ToSocketAddrs, UdpSocket};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use parapose_core::protocol::{
    decode_model_definitions, encode_request, natnet_message, split_natnet_message, MocapFrame, NatNetError,
    NatNetFrameDecoder, NatNetVersion, PoseBounds, ServerInfo, UpAxis, NATNET_COMMAND_PORT, NATNET_DATA_PORT,
    NATNET_MULTICAST_GROUP, NATNET_REQUEST_MAX_LEN,
};

use crate::drivers::io::{counters, Counter, SlotTracker};
use crate::drivers::mocap::{
    BodyChoice, BodyChoiceError, BodyNames, FrameSink, MocapPublisher, MocapPublisherHandle, MocapStats,
    ProbeRecorder, ProbeReport,
};
use crate::drivers::reader_thread::{ReaderThread, STOP_POLL};
use crate::time::clock::monotonic_now_ns;
use crate::time::schedule::Grant;

/// A unicast subscription's keep-alive period.
const KEEPALIVE_PERIOD: Duration = Duration::from_secs(1);
/// With `reconnect`, how long the stream may be silent before the reader connects again.
pub const SILENCE_BEFORE_RECONNECT: Duration = Duration::from_secs(1);
/// The reconnect backoff's first and longest waits.
const BACKOFF: (Duration, Duration) = (Duration::from_millis(250), Duration::from_secs(4));
/// Larger than any NatNet datagram (UDP's maximum payload).
const PACKET_CAPACITY: usize = 65_536;

/// Why a [`NatNetTracker`] could not start (or probe).
#[derive(Debug, thiserror::Error)]
pub enum NatNetTrackerError {
    /// An address does not resolve to IPv4.
    #[error("the NatNet address {address:?} does not resolve to an IPv4 address: {reason}")]
    Resolve {
        /// The address as given.
        address: String,
        /// Why.
        reason: String,
    },
    /// A socket could not be set up (bind, timeout, multicast join).
    #[error("cannot set up the NatNet client's socket ({what}): {source}")]
    Socket {
        /// What was being done.
        what: &'static str,
        /// The OS error.
        source: std::io::Error,
    },
    /// No `NAT_SERVERINFO` (or no `NAT_MODELDEF`) came back in time.
    #[error(
        "no NatNet server answered {request} at {server} within {timeout_ms} ms: is Motive running \
         on that host with streaming on (Edit > Settings > Streaming: Enable), its local interface \
         that address, its command port {server_port}, and no firewall in between?"
    )]
    NoAnswer {
        /// The request (`NAT_CONNECT`, `NAT_REQUEST_MODELDEF`).
        request: &'static str,
        /// The server's command address.
        server: SocketAddr,
        /// Its port.
        server_port: u16,
        /// How long it was waited for.
        timeout_ms: u64,
    },
    /// The server streams a NatNet version whose layout is not decoded.
    #[error(
        "the NatNet server ({application}) streams NatNet {version}; Parapose reads 3.x and 4.x: \
         choose a bitstream version of 3.0 to 4.1 in Motive's streaming settings"
    )]
    UnsupportedVersion {
        /// The server's application name.
        application: String,
        /// The version it streams.
        version: NatNetVersion,
    },
    /// Unicast asked of a multicast server, or the reverse: the frames would not arrive.
    #[error(
        "Motive streams {server} but the run file asks for {client}: set [tracker] multicast = {fix} \
         or change Motive's Transmission Type"
    )]
    TransmissionMismatch {
        /// What the server does.
        server: &'static str,
        /// What the client was asked to do.
        client: &'static str,
        /// The run-file value that matches the server.
        fix: bool,
    },
    /// A message was malformed.
    #[error("the NatNet server's {message} was refused: {error} ({code})", code = error.code())]
    Malformed {
        /// Which message.
        message: &'static str,
        /// Why.
        error: NatNetError,
    },
    /// No platform body was chosen.
    #[error(
        "the NatNet tracker needs its platform body: set [tracker] body = \"NAME\" or body_id = ID; \
         the tracker streams: {available}"
    )]
    NoBodyChosen {
        /// The bodies it describes.
        available: String,
    },
    /// The run file's body is not among the server's rigid bodies.
    #[error(transparent)]
    Body(#[from] BodyChoiceError),
    /// The plausibility bounds are not valid.
    #[error("invalid tracker plausibility bounds: {0}")]
    Bounds(parapose_core::protocol::ProtocolError),
    /// The reader thread could not start.
    #[error("cannot start the NatNet reader: {0}")]
    Setup(std::io::Error),
}

/// The NatNet tracker's settings: the registry's `TrackerConfig::NatNet`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct NatNetTrackerConfig {
    /// Motive's command channel, `"HOST"` or `"HOST:PORT"` (port 1510 by default).
    pub server: String,
    /// The local address to bind, `"HOST:PORT"` (`"0.0.0.0:0"`: any interface, any port); in
    /// multicast its host is the interface that joins the group.
    pub local: String,
    /// Which rigid body is the platform and which, if any, the base reference (`None`: not
    /// chosen; a probe needs none, [`open`](Self::open) refuses it, listing the bodies that exist).
    pub bodies: Option<BodyChoice>,
    /// Multicast (Motive's default transmission) or unicast.
    pub multicast: bool,
    /// The multicast group (Motive's default 239.255.42.99).
    pub multicast_group: Ipv4Addr,
    /// The multicast data port (Motive's default 1511; the server's own is used when it says).
    pub data_port: u16,
    /// The up axis of Motive's frame (its default: y up).
    pub up_axis: UpAxis,
    /// How long to wait for each answer when connecting, ms.
    pub connect_timeout_ms: u64,
    /// Connect again after a silence (a Motive restart).
    pub reconnect: bool,
}

impl NatNetTrackerConfig {
    /// A unicast client of `server` for `bodies`, with Motive's defaults otherwise.
    pub fn new(server: impl Into<String>, bodies: Option<BodyChoice>) -> Self {
        NatNetTrackerConfig {
            server: server.into(),
            local: "0.0.0.0:0".into(),
            bodies,
            multicast: false,
            multicast_group: Ipv4Addr::from(NATNET_MULTICAST_GROUP),
            data_port: NATNET_DATA_PORT,
            up_axis: UpAxis::Y,
            connect_timeout_ms: 1000,
            reconnect: true,
        }
    }

    /// Connect, check, resolve the bodies and start the reader, with the default plausibility bounds.
    pub fn open(&self) -> Result<NatNetTracker, NatNetTrackerError> {
        let bounds = PoseBounds::default().validate().map_err(NatNetTrackerError::Bounds)?;
        let session = Session::connect(self)?;
        let Some(choice) = &self.bodies else {
            let listed: Vec<String> =
                session.names.bodies().iter().map(|(id, n)| format!("'{n}' ({id})")).collect();
            return Err(NatNetTrackerError::NoBodyChosen { available: listed.join(", ") });
        };
        let bodies = session.names.resolve(choice)?;
        let (publisher, handle) = MocapPublisher::new(bodies, bounds);
        let (reader, counts) = session.reader(self.reconnect);
        let thread = ReaderThread::spawn("parapose-natnet", move |stop| reader.run(publisher, stop, None))
            .map_err(NatNetTrackerError::Setup)?;
        Ok(NatNetTracker { handle, counts, thread })
    }

    /// Connect, listen for `duration` and report every rigid body (`parapose tracker probe`).
    pub fn probe(&self, duration: Duration) -> Result<ProbeReport, NatNetTrackerError> {
        let session = Session::connect(self)?;
        let names = session.names.clone();
        let (version, connection) = (session.version, session.connection_text());
        let (reader, counts) = session.reader(false);
        let recorder = ProbeRecorder::default();
        reader.run(recorder.clone(), &AtomicBool::new(false), Some(Instant::now() + duration));
        let mut report = recorder.report("natnet", version.to_string(), &names);
        if report.frames == 0 {
            report.diagnoses.push(format!(
                "the server answered but sent no frame in {:.1} s ({connection}): is Motive playing \
                 (live or a take), with 'Rigid Bodies' checked in its streaming settings?",
                duration.as_secs_f64()
            ));
        }
        drop(counts);
        Ok(report)
    }
}

/// What the reader counted besides the publisher's counts.
#[derive(Debug, Default)]
struct ReaderCounts {
    reconnects: AtomicU64,
    ignored: AtomicU64,
}

/// What a [`NatNetTracker`] has counted.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct NatNetTrackerStats {
    /// The frames and what became of them.
    pub mocap: MocapStats,
    /// `NAT_CONNECT`s sent again after a silence.
    pub reconnects: u64,
    /// Messages on the data path that were not frames (server info, responses).
    pub ignored: u64,
}

impl NatNetTrackerStats {
    /// The counts by stable name, for a report.
    pub fn counters(&self) -> Vec<(&'static str, Counter)> {
        let mut out = self.mocap.counters();
        out.extend(counters!(self; reconnects, ignored));
        out
    }
}

/// The reader thread, its publisher's handle and counts; stopped and joined on drop.
#[derive(Debug)]
pub struct NatNetTracker {
    handle: MocapPublisherHandle,
    counts: Arc<ReaderCounts>,
    thread: ReaderThread,
}

impl NatNetTracker {
    /// A reader of the slot for the loop.
    pub fn source(&self) -> SlotTracker {
        self.handle.source()
    }

    /// Run the reader thread under `SCHED_FIFO` at `priority`.
    pub fn set_reader_fifo_priority(&self, priority: i32) -> Grant {
        self.thread.set_fifo_priority(priority)
    }

    /// The counts so far.
    pub fn stats(&self) -> NatNetTrackerStats {
        NatNetTrackerStats {
            mocap: self.handle.stats(),
            reconnects: self.counts.reconnects.load(Ordering::Relaxed),
            ignored: self.counts.ignored.load(Ordering::Relaxed),
        }
    }

    /// Stop the reader (within about 20 ms) and return the final counts.
    pub fn stop(mut self) -> NatNetTrackerStats {
        self.thread.stop();
        self.stats()
    }
}

/// A connected client: the command socket, the data socket in multicast, what the server said.
struct Session {
    command: UdpSocket,
    data: Option<UdpSocket>,
    server: SocketAddr,
    version: NatNetVersion,
    clock_frequency_hz: Option<u64>,
    up_axis: UpAxis,
    names: BodyNames,
}

fn resolve(text: &str, default_port: u16) -> Result<SocketAddr, NatNetTrackerError> {
    let error = |reason: String| NatNetTrackerError::Resolve { address: text.into(), reason };
    let with_port = if text.contains(':') { text.to_string() } else { format!("{text}:{default_port}") };
    with_port
        .to_socket_addrs()
        .map_err(|e| error(e.to_string()))?
        .find(SocketAddr::is_ipv4)
        .ok_or_else(|| error("no IPv4 address".into()))
}

fn socket_error(what: &'static str) -> impl FnOnce(std::io::Error) -> NatNetTrackerError {
    move |source| NatNetTrackerError::Socket { what, source }
}

impl Session {
    fn connect(config: &NatNetTrackerConfig) -> Result<Session, NatNetTrackerError> {
        let server = resolve(&config.server, NATNET_COMMAND_PORT)?;
        let local = resolve(&config.local, 0)?;
        let command = UdpSocket::bind(local).map_err(socket_error("bind the command socket"))?;
        let timeout = Duration::from_millis(config.connect_timeout_ms.max(1));
        let mut buffer = vec![0u8; PACKET_CAPACITY];
        let no_answer = |request| NatNetTrackerError::NoAnswer {
            request,
            server,
            server_port: server.port(),
            timeout_ms: config.connect_timeout_ms,
        };
        let malformed = |message| move |error| NatNetTrackerError::Malformed { message, error };
        let len = exchange(
            &command,
            server,
            natnet_message::CONNECT,
            natnet_message::SERVERINFO,
            timeout,
            &mut buffer,
        )?
        .ok_or_else(|| no_answer("NAT_CONNECT"))?;
        let info = ServerInfo::decode(&buffer[..len]).map_err(malformed("NAT_SERVERINFO"))?;
        if !info.version.is_supported() {
            return Err(NatNetTrackerError::UnsupportedVersion {
                application: info.application.into(),
                version: info.version,
            });
        }
        let (version, clock_frequency_hz, connection) =
            (info.version, info.clock_frequency_hz, info.connection);
        if let Some(connection) = connection {
            if connection.multicast != config.multicast {
                let mode = |multicast| if multicast { "multicast" } else { "unicast" };
                return Err(NatNetTrackerError::TransmissionMismatch {
                    server: mode(connection.multicast),
                    client: mode(config.multicast),
                    fix: connection.multicast,
                });
            }
        }
        let len = exchange(
            &command,
            server,
            natnet_message::REQUEST_MODELDEF,
            natnet_message::MODELDEF,
            timeout,
            &mut buffer,
        )?
        .ok_or_else(|| no_answer("NAT_REQUEST_MODELDEF"))?;
        let mut bodies = Vec::new();
        decode_model_definitions(&buffer[..len], version, |b| bodies.push((b.id, b.name.to_string())))
            .map_err(malformed("NAT_MODELDEF"))?;
        let data = if config.multicast {
            let port = connection.map_or(config.data_port, |c| c.data_port);
            let interface = match local.ip() {
                std::net::IpAddr::V4(ip) => ip,
                std::net::IpAddr::V6(_) => Ipv4Addr::UNSPECIFIED,
            };
            let socket = UdpSocket::bind(SocketAddrV4::new(Ipv4Addr::UNSPECIFIED, port))
                .map_err(socket_error("bind the multicast data port"))?;
            socket
                .join_multicast_v4(&config.multicast_group, &interface)
                .map_err(socket_error("join the multicast group"))?;
            Some(socket)
        } else {
            None
        };
        for socket in std::iter::once(&command).chain(&data) {
            socket.set_read_timeout(Some(STOP_POLL)).map_err(socket_error("set the read timeout"))?;
        }
        Ok(Session {
            command,
            data,
            server,
            version,
            clock_frequency_hz,
            up_axis: config.up_axis,
            names: BodyNames::new(bodies),
        })
    }

    fn connection_text(&self) -> String {
        match self.data {
            Some(_) => "multicast".into(),
            None => format!("unicast from {}", self.server),
        }
    }

    fn reader(self, reconnect: bool) -> (Reader, Arc<ReaderCounts>) {
        let counts = Arc::new(ReaderCounts::default());
        let decoder = NatNetFrameDecoder::new(self.version, self.up_axis, self.clock_frequency_hz);
        let reader = Reader { session: self, decoder, reconnect, counts: counts.clone() };
        (reader, counts)
    }
}

/// Send request `id` and wait up to `timeout` for a reply of id `reply` (others are skipped),
/// sending the request again every quarter of the timeout; the reply's length in `buffer`.
fn exchange(
    socket: &UdpSocket,
    server: SocketAddr,
    id: u16,
    reply: u16,
    timeout: Duration,
    buffer: &mut [u8],
) -> Result<Option<usize>, NatNetTrackerError> {
    let mut request = [0u8; NATNET_REQUEST_MAX_LEN];
    let len = encode_request(id, NatNetVersion::NEWEST, &mut request)
        .map_err(|error| NatNetTrackerError::Malformed { message: "request", error })?;
    let deadline = Instant::now() + timeout;
    let resend = (timeout / 4).max(Duration::from_millis(5));
    while Instant::now() < deadline {
        // An unreachable server shows as ECONNREFUSED on a later call: keep trying until the deadline.
        let _ = socket.send_to(&request[..len], server);
        let until = (Instant::now() + resend).min(deadline);
        while let Some(left) = until.checked_duration_since(Instant::now()).filter(|d| !d.is_zero()) {
            socket.set_read_timeout(Some(left)).map_err(socket_error("set the read timeout"))?;
            match socket.recv(buffer) {
                Ok(n) if matches!(split_natnet_message(&buffer[..n]), Ok((found, _)) if found == reply) => {
                    return Ok(Some(n));
                }
                Ok(_) | Err(_) => {}
            }
        }
    }
    Ok(None)
}

/// The reader loop's state.
struct Reader {
    session: Session,
    decoder: Result<NatNetFrameDecoder, NatNetError>,
    reconnect: bool,
    counts: Arc<ReaderCounts>,
}

impl Reader {
    /// Read until `stop` (or `until`), handing every frame to `sink`.
    fn run(self, mut sink: impl FrameSink, stop: &AtomicBool, until: Option<Instant>) {
        let Reader { session, decoder, reconnect, counts } = self;
        let Ok(decoder) = decoder else { return };
        let mut buffer = vec![0u8; PACKET_CAPACITY];
        let mut frame = MocapFrame::default();
        let mut keepalive = [0u8; NATNET_REQUEST_MAX_LEN];
        let mut connect = [0u8; NATNET_REQUEST_MAX_LEN];
        let (Ok(keepalive_len), Ok(connect_len)) = (
            encode_request(natnet_message::KEEPALIVE, NatNetVersion::NEWEST, &mut keepalive),
            encode_request(natnet_message::CONNECT, NatNetVersion::NEWEST, &mut connect),
        ) else {
            return;
        };
        let unicast = session.data.is_none();
        let socket = session.data.as_ref().unwrap_or(&session.command);
        let mut last_keepalive = Instant::now();
        let mut last_frame = Instant::now();
        let mut backoff = BACKOFF.0;
        let mut next_connect = Instant::now() + SILENCE_BEFORE_RECONNECT;
        while !stop.load(Ordering::Relaxed) && until.is_none_or(|t| Instant::now() < t) {
            let now = Instant::now();
            if unicast && now.duration_since(last_keepalive) >= KEEPALIVE_PERIOD {
                let _ = session.command.send_to(&keepalive[..keepalive_len], session.server);
                last_keepalive = now;
            }
            if reconnect && now.duration_since(last_frame) >= SILENCE_BEFORE_RECONNECT && now >= next_connect
            {
                let _ = session.command.send_to(&connect[..connect_len], session.server);
                counts.reconnects.fetch_add(1, Ordering::Relaxed);
                next_connect = now + backoff;
                backoff = (backoff * 2).min(BACKOFF.1);
            }
            let len = match socket.recv(&mut buffer) {
                Ok(len) => len,
                // Timeouts (to check the flag), EINTR, ICMP errors of earlier sends: keep reading.
                Err(_) => continue,
            };
            let arrival_ns = monotonic_now_ns();
            match split_natnet_message(&buffer[..len]) {
                Ok((natnet_message::FRAMEOFDATA, _)) => match decoder.decode(&buffer[..len], &mut frame) {
                    Ok(_) => {
                        last_frame = Instant::now();
                        backoff = BACKOFF.0;
                        sink.frame(&frame, arrival_ns);
                    }
                    Err(_) => sink.refused(),
                },
                Ok(_) => {
                    counts.ignored.fetch_add(1, Ordering::Relaxed);
                }
                Err(_) => sink.refused(),
            }
        }
    }
}
