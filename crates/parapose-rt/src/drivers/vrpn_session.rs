//! The VRPN tracker's settings ([`VrpnTrackerConfig`]), its connection set-up (connect, the cookie exchange, waiting for the server's
//! descriptions and the platform's first pose), its errors, and `parapose tracker probe`'s VRPN
//! arm ([`probe`]). The reading itself is in [`vrpn_tracker`](crate::drivers::vrpn_tracker).

#![cfg_attr(not(test), deny(clippy::unwrap_used, clippy::expect_used, clippy::panic))]

use std::io::{Read, Write};
use std::net::{SocketAddr, TcpStream, ToSocketAddrs};
use std::sync::atomic::Ordering;
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use parapose_core::protocol::{
    check_cookie, encode_cookie, ProtocolError, VrpnError, VrpnVersion, VRPN_COOKIE_LEN, VRPN_MAJOR_VERSION,
};

use crate::drivers::mocap::{BodyChoice, BodyNames, BodySelector, FrameSink, ProbeRecorder, ProbeReport};
use crate::drivers::reader_thread::STOP_POLL;
use crate::drivers::vrpn_stream::{Assembler, ConnectionCounts, Inbox, Selection};

/// Why a [`VrpnTracker`](crate::drivers::vrpn_tracker::VrpnTracker) could not start (or a probe
/// could not connect).
#[derive(Debug, thiserror::Error)]
pub enum VrpnTrackerError {
    /// The address does not resolve.
    #[error("the VRPN server's address {address:?} does not resolve: {reason}; give HOST:PORT (port 3883 by default)")]
    Resolve {
        /// The address as given.
        address: String,
        /// Why.
        reason: String,
    },
    /// No TCP connection.
    #[error("cannot reach the VRPN server at {address}: {source}; is it running (vrpn_server, or the VRPN streaming of Vicon Tracker / Motive / DTrack) and is the port right (3883 by default)?")]
    Unreachable {
        /// The address.
        address: String,
        /// The OS error.
        source: std::io::Error,
    },
    /// The server sent no cookie.
    #[error("the peer accepted the connection but sent no VRPN cookie ({0}): it is not a VRPN server, or not VRPN on this port")]
    NoCookie(std::io::Error),
    /// The cookie was not VRPN 07.
    #[error("{0}")]
    Cookie(VrpnError),
    /// `body_id` given without a device in the URL.
    #[error("body_id = {sensor} selects sensor {sensor} of the device the URL names, and the URL names none: write vrpn://DEVICE@HOST[:PORT] (e.g. Tracker0@host), or select a device by name with body = \"NAME\"")]
    NoDeviceForSensor {
        /// The sensor asked for.
        sensor: i32,
    },
    /// Opened without a platform body (only a probe needs none).
    #[error("the VRPN tracker needs the platform body: body = \"DEVICE\" (its sensor 0) or body_id = N (sensor N of the URL's device)")]
    NoBody,
    /// The server does not serve the device.
    #[error("the VRPN server at {address} has no device {wanted:?} ({role}); it serves: {available} (body = \"NAME\" selects a device's sensor 0; vrpn://NAME@HOST with body_id = N its sensor N)")]
    NoSuchDevice {
        /// The server.
        address: String,
        /// The device asked for.
        wanted: String,
        /// `"platform"` or `"base reference"`.
        role: &'static str,
        /// The devices it described, quoted, or `"no device"`.
        available: String,
    },
    /// The device exists but the body's pose never came.
    #[error("the VRPN server at {address} sent no pose of {device:?} sensor {sensor} within {waited_s} s; that device's sensors seen: {seen} (is the body visible and its streaming on?)")]
    NoPose {
        /// The server.
        address: String,
        /// The device.
        device: String,
        /// The sensor.
        sensor: i32,
        /// How long it waited, s.
        waited_s: f64,
        /// The sensors of the device that did send, or `"none"`.
        seen: String,
    },
    /// Both bodies' poses arrive, but none made a sample.
    #[error("the VRPN server at {address} sends the bodies' poses but none was usable within {waited_s} s: non-finite, not a unit quaternion, outside the plausibility bounds, or the base reference older than stale_ms (`parapose tracker probe` shows the poses)")]
    Unusable {
        /// The server.
        address: String,
        /// How long it waited, s.
        waited_s: f64,
    },
    /// The connection ended during set-up.
    #[error("the VRPN server at {address} closed the connection during set-up ({reason})")]
    Closed {
        /// The server.
        address: String,
        /// Why.
        reason: String,
    },
    /// The plausibility bounds are not valid.
    #[error("invalid tracker plausibility bounds: {0}")]
    Bounds(ProtocolError),
    /// The socket or the reader thread could not be set up.
    #[error("cannot start the VRPN tracker reader: {0}")]
    Setup(std::io::Error),
}

/// Connect to the server, exchange cookies (the version checked) and leave the stream with the
/// reader's short read timeout; counts the connection.
pub(crate) fn connect(
    config: &VrpnTrackerConfig,
    counts: &ConnectionCounts,
) -> Result<(TcpStream, VrpnVersion), VrpnTrackerError> {
    let address = config.socket_addr()?;
    let timeout = Duration::from_nanos(config.connect_timeout_ns.max(1));
    let mut stream = TcpStream::connect_timeout(&address, timeout)
        .map_err(|source| VrpnTrackerError::Unreachable { address: config.address.clone(), source })?;
    stream.set_nodelay(true).map_err(VrpnTrackerError::Setup)?;
    stream.set_read_timeout(Some(timeout)).map_err(VrpnTrackerError::Setup)?;
    send_cookie(&mut stream).map_err(|e| closed(config, e.to_string()))?;
    let version = read_cookie(&mut stream)?;
    stream.set_read_timeout(Some(STOP_POLL)).map_err(VrpnTrackerError::Setup)?;
    counts.connections.fetch_add(1, Ordering::Relaxed);
    Ok((stream, version))
}

fn closed(config: &VrpnTrackerConfig, reason: String) -> VrpnTrackerError {
    VrpnTrackerError::Closed { address: config.address.clone(), reason }
}

fn quoted_devices(assembler: &Assembler) -> String {
    let names: Vec<String> =
        assembler.names.senders().map(|(_, n)| format!("'{}'", String::from_utf8_lossy(n))).collect();
    if names.is_empty() {
        "no device".into()
    } else {
        names.join(", ")
    }
}

/// Read until `done(sink)` (the first published sample) or `timeout`; the error says what is
/// missing: a device (with the devices the server serves), a body's pose (with the sensors of its
/// device seen), or a usable pose.
#[allow(clippy::too_many_arguments)]
pub(crate) fn handshake_until<S: FrameSink>(
    config: &VrpnTrackerConfig,
    stream: &mut TcpStream,
    inbox: &mut Inbox,
    assembler: &mut Assembler,
    sink: &mut S,
    counts: &ConnectionCounts,
    timeout: Duration,
    done: impl Fn(&S) -> bool,
) -> Result<(), VrpnTrackerError> {
    let start = Instant::now();
    while start.elapsed() < timeout {
        match inbox.read_from(stream, assembler, sink, counts) {
            Ok(true) if done(sink) => return Ok(()),
            Ok(true) => {}
            Ok(false) => return Err(closed(config, "EOF, a disconnect or an unframeable stream".into())),
            Err(e) => return Err(closed(config, e.to_string())),
        }
    }
    let Selection::Run { platform, base, .. } = &assembler.selection else {
        return Ok(());
    };
    let roles = [(Some(platform), "platform"), (base.as_ref(), "base reference")];
    for (wanted, role) in roles {
        let Some((device, _)) = wanted else { continue };
        if assembler.names.sender_id(device.as_bytes()).is_none() {
            return Err(VrpnTrackerError::NoSuchDevice {
                address: config.address.clone(),
                wanted: device.clone(),
                role,
                available: quoted_devices(assembler),
            });
        }
    }
    for (device, sensor) in [Some(platform), base.as_ref()].into_iter().flatten() {
        let id = assembler.names.sender_id(device.as_bytes());
        if assembler.seen().contains(&(id.unwrap_or(i32::MIN), *sensor)) {
            continue;
        }
        let sensors: Vec<String> =
            assembler.seen().iter().filter(|(s, _)| Some(*s) == id).map(|(_, n)| n.to_string()).collect();
        return Err(VrpnTrackerError::NoPose {
            address: config.address.clone(),
            device: device.clone(),
            sensor: *sensor,
            waited_s: timeout.as_secs_f64(),
            seen: if sensors.is_empty() { "none".into() } else { sensors.join(", ") },
        });
    }
    Err(VrpnTrackerError::Unusable { address: config.address.clone(), waited_s: timeout.as_secs_f64() })
}

/// The name the probe gives a `(device, sensor)` pair: the device's, with the sensor when not 0.
fn pair_name(assembler: &Assembler, (sender, sensor): (i32, i32)) -> String {
    let device = assembler
        .names
        .sender_name(sender)
        .map_or_else(|| format!("undescribed sender {sender}"), |n| String::from_utf8_lossy(n).into_owned());
    if sensor == 0 {
        device
    } else {
        format!("{device} sensor {sensor}")
    }
}

/// Listen to the server for `duration` and report every `(device, sensor)` pair that sent a
/// pose (the probe's ids are its own indices; names as [`pair_name`]), the version, and the
/// set-up faults found.
pub fn probe(config: &VrpnTrackerConfig, duration: Duration) -> Result<ProbeReport, VrpnTrackerError> {
    let counts = ConnectionCounts::default();
    let (mut stream, version) = connect(config, &counts)?;
    let mut assembler = Assembler::new(Selection::Every);
    let mut inbox = Inbox::new();
    let mut recorder = ProbeRecorder::default();
    let start = Instant::now();
    let mut diagnoses = Vec::new();
    while start.elapsed() < duration {
        match inbox.read_from(&mut stream, &mut assembler, &mut recorder, &counts) {
            Ok(true) => {}
            Ok(false) | Err(_) => {
                diagnoses.push(format!(
                    "the server closed the connection after {:.1} s (restarted, or it refused this client)",
                    start.elapsed().as_secs_f64()
                ));
                break;
            }
        }
    }
    let pairs: Vec<(i32, String)> =
        assembler.seen().iter().enumerate().map(|(i, p)| (i as i32, pair_name(&assembler, *p))).collect();
    let names = BodyNames::new(pairs);
    let version_text = format!("{:02}.{:02}", version.major, version.minor);
    let mut report = recorder.report("vrpn", version_text, &names);
    diagnoses.extend(diagnose(config, &assembler, version, duration));
    report.diagnoses = diagnoses;
    Ok(report)
}

fn diagnose(
    config: &VrpnTrackerConfig,
    assembler: &Assembler,
    version: VrpnVersion,
    duration: Duration,
) -> Vec<String> {
    let mut found = Vec::new();
    if version.major == VRPN_MAJOR_VERSION && version.minor != 35 {
        found.push(format!(
            "the server speaks VRPN 07.{:02} (Parapose 07.35): the same major version, compatible",
            version.minor
        ));
    }
    if assembler.names.senders().next().is_none() {
        found.push(format!(
            "the server described no device in {:.1} s: is anything configured (vrpn.cfg's vrpn_Tracker lines, the VRPN streaming of the tracker software)?",
            duration.as_secs_f64()
        ));
    }
    if let Some(device) = &config.tracker {
        if assembler.names.sender_id(device.as_bytes()).is_none() {
            found.push(format!(
                "the server has no device {device:?}; it serves: {}",
                quoted_devices(assembler)
            ));
        }
    }
    if assembler.names.senders().next().is_some() && assembler.seen().is_empty() {
        found.push(format!(
            "the server serves {} but sent no tracker pose in {:.1} s: are the bodies visible, and is the tracker streaming?",
            quoted_devices(assembler),
            duration.as_secs_f64()
        ));
    }
    for (sender, name) in assembler.names.senders() {
        let sensors: Vec<String> =
            assembler.seen().iter().filter(|(s, _)| *s == sender).map(|(_, n)| n.to_string()).collect();
        if sensors.len() > 1 || sensors.iter().any(|s| s != "0") {
            found.push(format!(
                "device '{}' streams sensors {}: select one with vrpn://{}@HOST and body_id = N",
                String::from_utf8_lossy(name),
                sensors.join(", "),
                String::from_utf8_lossy(name)
            ));
        }
    }
    if let (Some(server_ns), Ok(now)) = (assembler.last_time_ns, SystemTime::now().duration_since(UNIX_EPOCH))
    {
        let offset_s = (now.as_nanos() as f64 - server_ns as f64) * 1e-9;
        if offset_s.abs() > 1.0 {
            found.push(format!(
                "the server's timestamps are {offset_s:.1} s behind this machine's clock: they are the server's wall clock, used by Parapose only as differences (latency comes from the run file)"
            ));
        }
    }
    found
}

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
