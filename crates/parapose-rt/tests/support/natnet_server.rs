//! A loopback NatNet server for the driver tests that replays the emulator's packets
//! (`parapose-core/tests/data/natnet/`, read by OptiTrack's NatNetClient and python-natnet in
//! `tests/test_emulate_natnet.py`): `NAT_SERVERINFO` to a `NAT_CONNECT` (the client then receives
//! the frames), `NAT_MODELDEF` to a `NAT_REQUEST_MODELDEF`, and the frames in turn at a period,
//! each with the next frame number.

// Each test binary that includes it uses part of it.
#![allow(dead_code)]

use std::net::{SocketAddr, UdpSocket};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// The emulator's NatNet 4.1 packets.
pub const SERVER_INFO: &[u8] = include_bytes!("../../../parapose-core/tests/data/natnet/serverinfo_41.bin");
pub const MODEL_DEFINITIONS: &[u8] =
    include_bytes!("../../../parapose-core/tests/data/natnet/modeldef_41.bin");
pub const FRAME: &[u8] = include_bytes!("../../../parapose-core/tests/data/natnet/frame_41.bin");
pub const FRAME_UNTRACKED: &[u8] =
    include_bytes!("../../../parapose-core/tests/data/natnet/frame_untracked_41.bin");
/// The platform relative to the base in those frames, and the base's pose.
pub const POSE: [f64; 6] = [0.01, -0.02, 0.55, 0.02, -0.01, 0.3];

/// What the server answers and streams.
#[derive(Clone, Debug)]
pub struct Script {
    pub server_info: Vec<u8>,
    pub model_definitions: Vec<u8>,
    /// Streamed in turn (a frame's number is patched to the count sent).
    pub frames: Vec<Vec<u8>>,
    pub period: Duration,
}

impl Default for Script {
    fn default() -> Self {
        Script {
            server_info: SERVER_INFO.to_vec(),
            model_definitions: MODEL_DEFINITIONS.to_vec(),
            frames: vec![FRAME.to_vec()],
            period: Duration::from_millis(2),
        }
    }
}

/// A running server; stopped on drop.
pub struct Server {
    pub addr: SocketAddr,
    /// `NAT_CONNECT`s answered.
    pub connects: Arc<AtomicU64>,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
}

impl Server {
    /// Serve `script` on `addr` (`127.0.0.1:0` for any port).
    pub fn spawn(addr: &str, script: Script) -> Server {
        let socket = UdpSocket::bind(addr).unwrap();
        socket.set_read_timeout(Some(Duration::from_micros(200))).unwrap();
        let addr = socket.local_addr().unwrap();
        let (sent, connects) = (Arc::new(AtomicU64::new(0)), Arc::new(AtomicU64::new(0)));
        let stop = Arc::new(AtomicBool::new(false));
        let script = Arc::new(Mutex::new(script));
        let thread = {
            let (sent, connects, stop, script) =
                (sent.clone(), connects.clone(), stop.clone(), script.clone());
            std::thread::spawn(move || {
                let mut clients: Vec<SocketAddr> = Vec::new();
                let mut buffer = [0u8; 2048];
                let mut next = Instant::now();
                let mut frame = Vec::with_capacity(65_536);
                while !stop.load(Ordering::Relaxed) {
                    if let Ok((len, from)) = socket.recv_from(&mut buffer) {
                        let script = script.lock().unwrap();
                        match (len >= 4).then(|| u16::from_le_bytes([buffer[0], buffer[1]])) {
                            Some(0) => {
                                connects.fetch_add(1, Ordering::Relaxed);
                                if !clients.contains(&from) {
                                    clients.push(from);
                                }
                                let _ = socket.send_to(&script.server_info, from);
                            }
                            Some(4) => {
                                let _ = socket.send_to(&script.model_definitions, from);
                            }
                            _ => {}
                        }
                    }
                    if Instant::now() >= next {
                        let script = script.lock().unwrap();
                        next += script.period;
                        let count = sent.load(Ordering::Relaxed);
                        if !script.frames.is_empty() && !clients.is_empty() {
                            // Into a buffer kept across frames: the server allocates nothing per frame.
                            frame.clear();
                            frame.extend_from_slice(&script.frames[count as usize % script.frames.len()]);
                            if frame.len() >= 8 {
                                frame[4..8].copy_from_slice(&(count as u32 + 1).to_le_bytes());
                            }
                            for client in &clients {
                                let _ = socket.send_to(&frame, *client);
                            }
                            sent.fetch_add(1, Ordering::Relaxed);
                        }
                    }
                }
            })
        };
        Server { addr, connects, stop, thread: Some(thread) }
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(thread) = self.thread.take() {
            let _ = thread.join();
        }
    }
}
