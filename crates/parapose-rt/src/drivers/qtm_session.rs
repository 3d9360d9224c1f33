//! One connection to Qualisys Track Manager's RT server ([`QtmSession`]): the handshake
//! (welcome, `Version 1.xx` negotiated and checked, `QTMVersion`, `GetParameters 6D` for the
//! bodies' names, `StreamFrames … 6D`) and the stream's reader ([`QtmReader`]), which hands
//! every data packet to a [`FrameSink`] without allocating. Used by `qtm_tracker.rs` for a run
//! (with reconnects) and for a probe.

#![cfg_attr(not(test), deny(clippy::unwrap_used, clippy::expect_used, clippy::panic))]

use std::io::{Read, Write};
use std::net::{SocketAddr, TcpStream, ToSocketAddrs};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::{Duration, Instant};

use parapose_core::protocol::{
    decode_data, decode_event, encode_command, packet_text, six_dof_body_names, split_packet, MocapFrame,
    QtmError, QtmEvent, QtmPacket, QtmPacketType, QTM_WELCOME,
};

use crate::drivers::mocap::{BodyChoiceError, FrameSink};
use crate::drivers::reader_thread::STOP_POLL;
use crate::time::clock::monotonic_now_ns;

/// How long QTM has to accept the connection and to answer each command.
const REPLY_TIMEOUT: Duration = Duration::from_secs(2);
/// The largest reply the handshake reads (the 6D parameters' XML, with meshes and points).
const MAX_REPLY_LEN: usize = 16 << 20;
/// The reader's buffer: a data packet longer than this is skipped and counted.
pub(crate) const READ_BUFFER_LEN: usize = 64 << 10;

/// The oldest minor version of RT 1.x this driver reads (the 6D layout with the 2D rates).
pub(crate) const OLDEST_MINOR: u32 = 8;

/// Why a QTM tracker could not start, or a probe could not run.
#[derive(Debug, thiserror::Error)]
pub enum QtmTrackerError {
    /// The address does not resolve.
    #[error("QTM's address {address:?} does not resolve: {reason}; give HOST:PORT (port 22223)")]
    Address {
        /// As given.
        address: String,
        /// Why.
        reason: String,
    },
    /// The TCP connection failed.
    #[error(
        "cannot reach QTM at {address}: {source}; check that QTM runs there with its real-time \
         server on (Project Options > Processing > Real-Time Output) and that the port is its \
         little-endian RT port (22223 by default)"
    )]
    Connect {
        /// The address.
        address: SocketAddr,
        /// The OS error.
        source: std::io::Error,
    },
    /// The peer does not speak QTM RT (little-endian).
    #[error(
        "{address} does not speak QTM RT: {detail}; connect to QTM's little-endian RT port \
         (22223; 22222 is the legacy 1.0 port, 22224 big-endian)"
    )]
    NotQtm {
        /// The peer.
        address: SocketAddr,
        /// What it sent.
        detail: String,
    },
    /// QTM refused the protocol version.
    #[error(
        "QTM refused RT protocol version {wanted}: {reply:?}; set tracker.protocol_version to one \
         this QTM speaks (1.{OLDEST_MINOR} or later; 1.22 for QTM 2019.1 and later)"
    )]
    Version {
        /// The version asked for.
        wanted: String,
        /// QTM's answer.
        reply: String,
    },
    /// The protocol version setting is not `1.N` with N ≥ 8.
    #[error("tracker.protocol_version {given:?}: give \"1.N\" with N from {OLDEST_MINOR} (e.g. \"1.22\")")]
    BadVersion {
        /// As given.
        given: String,
    },
    /// QTM refused a command.
    #[error("QTM refused {command:?}: {reply:?}")]
    Refused {
        /// The command.
        command: String,
        /// QTM's error reply.
        reply: String,
    },
    /// QTM did not answer in time.
    #[error("QTM at {address} did not answer {what:?} within 2 s")]
    Timeout {
        /// The peer.
        address: SocketAddr,
        /// The request.
        what: String,
    },
    /// QTM closed the connection during the handshake.
    #[error("QTM at {address} closed the connection during the handshake ({after} bytes unread); too many clients, or QTM closing?")]
    Closed {
        /// The peer.
        address: SocketAddr,
        /// Bytes of an incomplete packet left.
        after: usize,
    },
    /// The 6D parameters could not be read.
    #[error("QTM's 6D parameters: {0}")]
    Parameters(QtmError),
    /// The run names no platform body.
    #[error(
        "tracker: name the platform's rigid body, body = \"NAME\" or body_id = N (QTM's 1-based 6DOF index)"
    )]
    NoBodyChoice,
    /// A chosen body is not among QTM's.
    #[error(transparent)]
    Bodies(#[from] BodyChoiceError),
    /// A socket or the reader thread could not be set up.
    #[error("QTM tracker: {0}")]
    Io(std::io::Error),
}

/// What the handshake needs to know.
#[derive(Clone, Debug, PartialEq, Eq)]
pub(crate) struct Handshake<'a> {
    /// `"HOST:PORT"`.
    pub address: &'a str,
    /// `"1.22"`.
    pub protocol_version: &'a str,
    /// `Some(n)`: `StreamFrames Frequency:n`, else `AllFrames`.
    pub frequency_hz: Option<u32>,
}

/// An open, streaming connection.
#[derive(Debug)]
pub(crate) struct QtmSession {
    pub stream: TcpStream,
    /// The peer.
    pub peer: SocketAddr,
    /// `"RT 1.22, QTM Version is 2.17 (build 5800)"`.
    pub version: String,
    /// The 6DOF bodies' names in the data packets' order (index + 1 is the id).
    pub names: Vec<String>,
    /// Stream bytes the handshake read past its last reply (the reader starts with them).
    pub pending: Vec<u8>,
}

fn resolve(address: &str) -> Result<SocketAddr, QtmTrackerError> {
    let resolved = address
        .to_socket_addrs()
        .map_err(|e| QtmTrackerError::Address { address: address.into(), reason: e.to_string() })?;
    let mut resolved = resolved;
    resolved
        .next()
        .ok_or_else(|| QtmTrackerError::Address { address: address.into(), reason: "no address".into() })
}

impl QtmSession {
    /// Connect, negotiate, read the bodies and start streaming.
    pub fn open(handshake: &Handshake<'_>) -> Result<QtmSession, QtmTrackerError> {
        let peer = resolve(handshake.address)?;
        let stream = TcpStream::connect_timeout(&peer, REPLY_TIMEOUT)
            .map_err(|source| QtmTrackerError::Connect { address: peer, source })?;
        stream.set_nodelay(true).map_err(QtmTrackerError::Io)?;
        stream.set_read_timeout(Some(STOP_POLL)).map_err(QtmTrackerError::Io)?;
        let mut replies = Replies { stream, peer, buffer: Vec::new() };
        let welcome = replies.next("the welcome")?;
        if welcome != (QtmPacketType::Command, QTM_WELCOME.to_string()) {
            return Err(QtmTrackerError::NotQtm {
                address: peer,
                detail: format!("it greets with {welcome:?}, not {QTM_WELCOME:?}"),
            });
        }
        let wanted = handshake.protocol_version;
        let reply = replies.command(&format!("Version {wanted}"))?;
        if reply != (QtmPacketType::Command, format!("Version set to {wanted}")) {
            return Err(QtmTrackerError::Version { wanted: wanted.into(), reply: reply.1 });
        }
        let qtm = match replies.command("QTMVersion")? {
            (QtmPacketType::Command, text) => text,
            (_, error) => format!("QTM version unknown ({error})"),
        };
        let xml = match replies.command("GetParameters 6D")? {
            (QtmPacketType::Xml, xml) => xml,
            (_, error) => {
                return Err(QtmTrackerError::Refused { command: "GetParameters 6D".into(), reply: error })
            }
        };
        let names = six_dof_body_names(&xml)
            .map_err(QtmTrackerError::Parameters)?
            .map(|name| name.to_string())
            .collect();
        let frames = handshake.frequency_hz.map_or("AllFrames".to_string(), |hz| format!("Frequency:{hz}"));
        let command = format!("StreamFrames {frames} 6D");
        replies.send(&command)?;
        // QTM answers a good StreamFrames with data, a bad one with an error packet: leave the
        // data to the reader, but wait a moment for an error.
        if let Some((QtmPacketType::Error, reply)) = replies.peek_error()? {
            return Err(QtmTrackerError::Refused { command, reply });
        }
        let Replies { stream, peer, buffer } = replies;
        Ok(QtmSession { stream, peer, version: format!("RT {wanted}, {qtm}"), names, pending: buffer })
    }
}

/// The handshake's reader of replies (allocates: not the real-time path).
struct Replies {
    stream: TcpStream,
    peer: SocketAddr,
    buffer: Vec<u8>,
}

impl Replies {
    fn send(&mut self, command: &str) -> Result<(), QtmTrackerError> {
        let mut packet = vec![0u8; command.len() + 9];
        let len = encode_command(command, &mut packet).map_err(QtmTrackerError::Parameters)?;
        self.stream.write_all(&packet[..len]).map_err(QtmTrackerError::Io)
    }

    fn command(&mut self, command: &str) -> Result<(QtmPacketType, String), QtmTrackerError> {
        self.send(command)?;
        self.next(command)
    }

    /// The next text reply (command, error or XML), events and data skipped, within the timeout.
    fn next(&mut self, what: &str) -> Result<(QtmPacketType, String), QtmTrackerError> {
        self.next_until(Instant::now() + REPLY_TIMEOUT, false)?
            .ok_or_else(|| QtmTrackerError::Timeout { address: self.peer, what: what.into() })
    }

    /// The reply to `StreamFrames`: an error packet, or (`None`) the stream's first data packet
    /// (left in the buffer for the reader), or nothing within a short wait.
    fn peek_error(&mut self) -> Result<Option<(QtmPacketType, String)>, QtmTrackerError> {
        match self.next_until(Instant::now() + STOP_POLL * 5, true) {
            // Closed right after streaming began: the reader sees it and reconnects.
            Err(QtmTrackerError::Closed { .. }) => Ok(None),
            other => other,
        }
    }

    fn next_until(
        &mut self,
        deadline: Instant,
        until_data: bool,
    ) -> Result<Option<(QtmPacketType, String)>, QtmTrackerError> {
        let mut chunk = [0u8; 4096];
        loop {
            let split = split_packet(&self.buffer, MAX_REPLY_LEN);
            match split {
                Ok(Some((
                    QtmPacket { packet_type: QtmPacketType::Data | QtmPacketType::NoMoreData, .. },
                    _,
                ))) if until_data => return Ok(None),
                Ok(Some((QtmPacket { packet_type, payload }, len))) => {
                    let text = match packet_type {
                        QtmPacketType::Command | QtmPacketType::Error | QtmPacketType::Xml => {
                            Some(packet_text(payload).map(str::to_owned))
                        }
                        _ => None,
                    };
                    self.buffer.drain(..len);
                    match text {
                        Some(Ok(text)) => return Ok(Some((packet_type, text))),
                        Some(Err(error)) => return Err(self.not_qtm(error)),
                        None => continue,
                    }
                }
                Ok(None) => {}
                Err(error) => return Err(self.not_qtm(error)),
            }
            if Instant::now() >= deadline {
                return Ok(None);
            }
            match self.stream.read(&mut chunk) {
                Ok(0) => {
                    return Err(QtmTrackerError::Closed { address: self.peer, after: self.buffer.len() })
                }
                Ok(n) => self.buffer.extend_from_slice(&chunk[..n]),
                Err(e) if is_timeout(&e) => {}
                Err(e) => return Err(QtmTrackerError::Io(e)),
            }
        }
    }

    fn not_qtm(&self, error: QtmError) -> QtmTrackerError {
        QtmTrackerError::NotQtm { address: self.peer, detail: error.to_string() }
    }
}

/// Whether a read error is the read timeout (or a signal): read again.
pub(crate) fn is_timeout(error: &std::io::Error) -> bool {
    matches!(
        error.kind(),
        std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut | std::io::ErrorKind::Interrupted
    )
}

/// Why a stream ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum StreamEnd {
    /// The stop flag was set, or the deadline passed.
    Stopped,
    /// The connection closed, failed, or its framing was lost.
    Lost,
    /// QTM sent an event after which the bodies may differ (a new measurement, QTM closing).
    Invalidated(QtmEvent),
}

/// The reader's own counts (the sink counts frames and refusals).
#[derive(Debug, Default)]
pub(crate) struct StreamCounts {
    pub events: AtomicU64,
    pub no_more_data: AtomicU64,
    pub error_packets: AtomicU64,
    pub skipped_packets: AtomicU64,
    /// The largest 2D drop rate QTM reported, ‰.
    pub drop_rate_2d_max: AtomicU64,
    /// The largest 2D out-of-sync rate QTM reported, ‰.
    pub out_of_sync_2d_max: AtomicU64,
}

/// Maps a session's body ids onto the first session's (by name), so that a body keeps its id
/// across a QTM restart whose project orders the bodies differently.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub(crate) struct IdMap {
    /// `ids[i]`: the id of the session's body `i + 1`; empty: the identity.
    ids: Vec<i32>,
}

impl IdMap {
    /// The map from `names` (a new session's) onto `original` (the first session's); a name
    /// the first session did not have gets an id past them.
    pub fn new(original: &[String], names: &[String]) -> IdMap {
        let ids: Vec<i32> = names
            .iter()
            .enumerate()
            .map(|(i, name)| {
                let at = original.iter().position(|o| o == name).unwrap_or(original.len() + i);
                i32::try_from(at + 1).unwrap_or(i32::MAX)
            })
            .collect();
        let identity = ids.iter().enumerate().all(|(i, id)| usize::try_from(*id).is_ok_and(|id| id == i + 1));
        IdMap { ids: if identity { Vec::new() } else { ids } }
    }

    /// The id of the session's body at `index` (0-based).
    pub fn id(&self, index: usize) -> i32 {
        self.ids.get(index).copied().unwrap_or_else(|| i32::try_from(index + 1).unwrap_or(i32::MAX))
    }

    /// `frame`'s bodies with their ids mapped, into `out` (no allocation).
    fn apply<'f>(&self, frame: &'f MocapFrame, out: &'f mut MocapFrame) -> &'f MocapFrame {
        if self.ids.is_empty() {
            return frame;
        }
        out.clear();
        out.frame_number = frame.frame_number;
        out.capture_ns = frame.capture_ns;
        out.latency_ns = frame.latency_ns;
        out.overflowed = frame.overflowed;
        for body in frame.bodies() {
            let index = usize::try_from(body.id - 1).unwrap_or(usize::MAX);
            let id = self.ids.get(index).copied().unwrap_or(body.id);
            out.push(parapose_core::protocol::MocapBody { id, ..*body });
        }
        out
    }
}

/// The stream's reader: a fixed buffer and frames reused, so a packet costs no allocation.
pub(crate) struct QtmReader<S: FrameSink> {
    pub sink: S,
    buffer: Box<[u8]>,
    frame: MocapFrame,
    mapped: MocapFrame,
}

fn raise(max: &AtomicU64, value: u16) {
    max.fetch_max(u64::from(value), Ordering::Relaxed);
}

impl<S: FrameSink> QtmReader<S> {
    pub fn new(sink: S) -> Self {
        QtmReader {
            sink,
            buffer: vec![0u8; READ_BUFFER_LEN].into_boxed_slice(),
            frame: MocapFrame::default(),
            mapped: MocapFrame::default(),
        }
    }

    /// Read `stream` until `stop`, `deadline_ns` (CLOCK_MONOTONIC), a lost connection or an
    /// event that invalidates the bodies.
    pub fn stream(
        &mut self,
        session: &mut QtmSession,
        ids: &IdMap,
        counts: &StreamCounts,
        stop: &AtomicBool,
        deadline_ns: Option<u64>,
    ) -> StreamEnd {
        // The handshake's leftover: the first packets of the stream (far less than the buffer).
        let mut filled = session.pending.len().min(self.buffer.len());
        self.buffer[..filled].copy_from_slice(&session.pending[..filled]);
        let (mut skip, mut arrival_ns) = (0usize, monotonic_now_ns());
        let stream = &mut session.stream;
        loop {
            let mut consumed = skip.min(filled);
            skip -= consumed;
            loop {
                match split_packet(&self.buffer[consumed..filled], self.buffer.len()) {
                    Ok(Some((packet, len))) => {
                        let (sink, frame, mapped) = (&mut self.sink, &mut self.frame, &mut self.mapped);
                        let handled = handle(packet, arrival_ns, sink, frame, mapped, ids, counts);
                        consumed += len;
                        if let Some(end) = handled {
                            return end;
                        }
                    }
                    Ok(None) => break,
                    Err(QtmError::PacketTooLong { size, .. }) => {
                        counts.skipped_packets.fetch_add(1, Ordering::Relaxed);
                        skip = (size as usize).saturating_sub(filled - consumed);
                        consumed = filled;
                    }
                    Err(_) => {
                        self.sink.refused();
                        return StreamEnd::Lost;
                    }
                }
            }
            self.buffer.copy_within(consumed..filled, 0);
            filled -= consumed;
            loop {
                if stop.load(Ordering::Relaxed) || deadline_ns.is_some_and(|d| monotonic_now_ns() >= d) {
                    return StreamEnd::Stopped;
                }
                match stream.read(&mut self.buffer[filled..]) {
                    Ok(0) => return StreamEnd::Lost,
                    Ok(n) => {
                        filled += n;
                        break;
                    }
                    Err(e) if is_timeout(&e) => continue,
                    Err(_) => return StreamEnd::Lost,
                }
            }
            arrival_ns = monotonic_now_ns();
        }
    }
}

/// One packet: a data packet to the sink, the rest counted; `Some` ends the stream.
fn handle<S: FrameSink>(
    packet: QtmPacket<'_>,
    arrival_ns: u64,
    sink: &mut S,
    frame: &mut MocapFrame,
    mapped: &mut MocapFrame,
    ids: &IdMap,
    counts: &StreamCounts,
) -> Option<StreamEnd> {
    match packet.packet_type {
        QtmPacketType::Data => match decode_data(packet.payload, frame) {
            Ok(info) => {
                raise(&counts.drop_rate_2d_max, info.drop_rate_2d);
                raise(&counts.out_of_sync_2d_max, info.out_of_sync_rate_2d);
                sink.frame(ids.apply(frame, mapped), arrival_ns);
            }
            Err(_) => sink.refused(),
        },
        QtmPacketType::Event => match decode_event(packet.payload) {
            Ok(event) => {
                counts.events.fetch_add(1, Ordering::Relaxed);
                if event.invalidates_bodies() {
                    return Some(StreamEnd::Invalidated(event));
                }
            }
            Err(_) => sink.refused(),
        },
        QtmPacketType::NoMoreData => {
            counts.no_more_data.fetch_add(1, Ordering::Relaxed);
        }
        QtmPacketType::Error => {
            counts.error_packets.fetch_add(1, Ordering::Relaxed);
        }
        _ => {}
    }
    None
}
