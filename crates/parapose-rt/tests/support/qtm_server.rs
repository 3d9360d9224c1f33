//! A scripted QTM RT server on loopback for the QTM driver's tests: it greets, answers the
//! handshake's commands and, once asked to stream, sends its packets in a loop (one every
//! `period`), closing each connection after `close_after` packets if set (a QTM restart).
//! Packets are built by [`data_packet`] and friends, from the QTM RT layout (not from the
//! decoder under test).

#![allow(dead_code)]

use std::io::{Read, Write};
use std::net::{SocketAddr, TcpListener, TcpStream};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::Duration;

/// One body on the wire: `None` untracked (NaN), else position (mm) and row-major matrix.
pub type WireBody = Option<([f32; 3], [[f32; 3]; 3])>;

pub fn packet(packet_type: u32, payload: &[u8]) -> Vec<u8> {
    let mut bytes = ((payload.len() + 8) as u32).to_le_bytes().to_vec();
    bytes.extend_from_slice(&packet_type.to_le_bytes());
    bytes.extend_from_slice(payload);
    bytes
}

pub fn text(packet_type: u32, text: &str) -> Vec<u8> {
    let mut payload = text.as_bytes().to_vec();
    payload.push(0);
    packet(packet_type, &payload)
}

/// A data packet with one 6D component; the matrix is sent column by column.
pub fn data_packet(timestamp_us: u64, frame: u32, bodies: &[WireBody]) -> Vec<u8> {
    let mut six_d = (bodies.len() as u32).to_le_bytes().to_vec();
    six_d.extend_from_slice(&[0, 0, 0, 0]);
    for body in bodies {
        let values: Vec<f32> = match body {
            None => vec![f32::NAN; 12],
            Some((p, r)) => {
                let columns = (0..3).flat_map(|column| r.iter().map(move |row| row[column]));
                p.iter().copied().chain(columns).collect()
            }
        };
        for v in values {
            six_d.extend_from_slice(&v.to_le_bytes());
        }
    }
    let mut payload = timestamp_us.to_le_bytes().to_vec();
    payload.extend_from_slice(&frame.to_le_bytes());
    payload.extend_from_slice(&1u32.to_le_bytes());
    payload.extend_from_slice(&((six_d.len() + 8) as u32).to_le_bytes());
    payload.extend_from_slice(&5u32.to_le_bytes());
    payload.extend_from_slice(&six_d);
    packet(3, &payload)
}

/// A rotation about z by `angle_rad`, row-major.
pub fn rz(angle_rad: f32) -> [[f32; 3]; 3] {
    let (s, c) = angle_rad.sin_cos();
    [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]
}

/// What the server does.
#[derive(Clone, Debug)]
pub struct Script {
    /// The first packet of each connection.
    pub welcome: Vec<u8>,
    /// Versions answered "Version set to"; others get an error.
    pub versions: Vec<&'static str>,
    /// The 6D bodies' names.
    pub names: Vec<&'static str>,
    /// The packets streamed, in a loop.
    pub stream: Vec<Vec<u8>>,
    /// Time between streamed packets.
    pub period: Duration,
    /// Close each connection after this many streamed packets.
    pub close_after: Option<usize>,
    /// The script of the connections after the first (a QTM restarted with another project).
    pub next: Option<Box<Script>>,
}

impl Script {
    pub fn new(names: Vec<&'static str>, stream: Vec<Vec<u8>>) -> Script {
        Script {
            welcome: text(1, "QTM RT Interface connected"),
            versions: vec!["1.22"],
            names,
            stream,
            period: Duration::from_millis(2),
            close_after: None,
            next: None,
        }
    }
}

pub struct FakeQtm {
    pub addr: SocketAddr,
    pub connections: Arc<AtomicUsize>,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
}

impl Drop for FakeQtm {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

pub fn spawn(script: Script) -> FakeQtm {
    let listener = TcpListener::bind("127.0.0.1:0").unwrap();
    listener.set_nonblocking(true).unwrap();
    let addr = listener.local_addr().unwrap();
    let stop = Arc::new(AtomicBool::new(false));
    let connections = Arc::new(AtomicUsize::new(0));
    let thread = {
        let (stop, connections) = (stop.clone(), connections.clone());
        std::thread::spawn(move || {
            while !stop.load(Ordering::Relaxed) {
                match listener.accept() {
                    Ok((stream, _)) => {
                        let first = connections.fetch_add(1, Ordering::Relaxed) == 0;
                        let script = if first { &script } else { script.next.as_deref().unwrap_or(&script) };
                        serve(stream, script, &stop);
                    }
                    Err(_) => std::thread::sleep(Duration::from_millis(2)),
                }
            }
        })
    };
    FakeQtm { addr, connections, stop, thread: Some(thread) }
}

fn read_command(stream: &mut TcpStream) -> Option<String> {
    let mut header = [0u8; 8];
    stream.read_exact(&mut header).ok()?;
    let size = u32::from_le_bytes(header[..4].try_into().unwrap()) as usize;
    let mut payload = vec![0u8; size.checked_sub(8)?];
    stream.read_exact(&mut payload).ok()?;
    Some(String::from_utf8_lossy(&payload).trim_end_matches('\0').to_string())
}

fn serve(mut stream: TcpStream, script: &Script, stop: &AtomicBool) {
    stream.set_read_timeout(Some(Duration::from_secs(2))).unwrap();
    if stream.write_all(&script.welcome).is_err() {
        return;
    }
    loop {
        let Some(command) = read_command(&mut stream) else { return };
        let lower = command.to_lowercase();
        let reply = if let Some(version) = lower.strip_prefix("version ") {
            if script.versions.contains(&version) {
                text(1, &format!("Version set to {version}"))
            } else {
                text(0, "Version NOT supported")
            }
        } else if lower == "qtmversion" {
            text(1, "QTM Version is 2.17 (build 1), fake")
        } else if lower == "getparameters 6d" {
            let bodies: String =
                script.names.iter().map(|n| format!("<Body><Name>{n}</Name></Body>")).collect();
            text(2, &format!("<QTM_Parameters_Ver_1.22><The_6D><Bodies>{}</Bodies>{bodies}</The_6D></QTM_Parameters_Ver_1.22>", script.names.len()))
        } else if lower.starts_with("streamframes") && lower.ends_with(" 6d") {
            break;
        } else {
            text(0, "Parse error")
        };
        if stream.write_all(&reply).is_err() {
            return;
        }
    }
    for (sent, packet) in script.stream.iter().cycle().enumerate() {
        if stop.load(Ordering::Relaxed) || script.close_after.is_some_and(|n| sent >= n) {
            return;
        }
        if stream.write_all(packet).is_err() {
            return;
        }
        std::thread::sleep(script.period);
    }
}
