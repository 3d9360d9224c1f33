//! A scripted VRPN server on loopback for the driver's tests: it accepts connections, sends its
//! cookie (any bytes), reads the client's, describes its devices and the Pos_Quat type, then
//! writes what the test queues (whole messages or raw bytes), until told to close.

#![allow(dead_code)]

use std::io::{Read, Write};
use std::net::{SocketAddr, TcpListener, TcpStream};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{channel, Receiver, Sender};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::Duration;

use parapose_core::protocol::{
    encode_cookie, encode_description, encode_message, encode_pos_quat, VrpnHeader, VrpnPosQuat,
    VRPN_COOKIE_LEN, VRPN_SENDER_DESCRIPTION, VRPN_TYPE_DESCRIPTION,
};

/// The server's type id of Pos_Quat.
pub const POS_QUAT: i32 = 7;

/// What the server does next on its current connection.
pub enum Script {
    /// Write these bytes.
    Bytes(Vec<u8>),
    /// Close the connection (the next one is accepted).
    Close,
}

/// A running scripted server.
pub struct Server {
    pub addr: SocketAddr,
    script: Sender<Script>,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
}

/// A Pos_Quat message of `sender`'s `sensor` at `position_m` with the identity orientation
/// rotated by `yaw_rad` about z, stamped `time_ns`.
pub fn pose(sender: i32, sensor: i32, position_m: [f64; 3], yaw_rad: f64, time_ns: u64) -> Vec<u8> {
    let (s, c) = (0.5 * yaw_rad).sin_cos();
    let value = VrpnPosQuat { sensor, position_m, quaternion_xyzw: [0.0, 0.0, s, c] };
    let header = VrpnHeader {
        body_len: 64,
        time_sec: (time_ns / 1_000_000_000) as u32,
        time_usec: (time_ns % 1_000_000_000 / 1000) as u32,
        sender,
        kind: POS_QUAT,
        sequence: 0,
    };
    let mut out = [0u8; 128];
    let len = encode_message(&mut out, &header, &encode_pos_quat(&value)).unwrap();
    out[..len].to_vec()
}

/// The descriptions of `devices` (sender ids 0, 1, …) and of the Pos_Quat type.
pub fn descriptions(devices: &[&str]) -> Vec<u8> {
    let mut bytes = Vec::new();
    let mut out = [0u8; 256];
    for (id, name) in devices.iter().enumerate() {
        let len =
            encode_description(&mut out, VRPN_SENDER_DESCRIPTION, id as i32, name.as_bytes(), 0).unwrap();
        bytes.extend_from_slice(&out[..len]);
    }
    let len =
        encode_description(&mut out, VRPN_TYPE_DESCRIPTION, POS_QUAT, b"vrpn_Tracker Pos_Quat", 0).unwrap();
    bytes.extend_from_slice(&out[..len]);
    bytes
}

fn serve(
    listener: TcpListener,
    cookie: [u8; VRPN_COOKIE_LEN],
    devices: Vec<String>,
    script: Receiver<Script>,
    stop: Arc<AtomicBool>,
) {
    let names: Vec<&str> = devices.iter().map(String::as_str).collect();
    while let Ok((mut stream, _)) = listener.accept() {
        if stop.load(Ordering::Relaxed) {
            return;
        }
        if stream.write_all(&cookie).is_err() {
            continue;
        }
        let mut theirs = [0u8; VRPN_COOKIE_LEN];
        stream.set_read_timeout(Some(Duration::from_secs(2))).unwrap();
        if stream.read_exact(&mut theirs).is_err() {
            continue;
        }
        assert_eq!(&theirs[..19], b"vrpn: ver. 07.35  0", "the client's cookie");
        let _ = stream.write_all(&descriptions(&names));
        if !run(&mut stream, &script) {
            return;
        }
    }
}

/// Play the script on one connection; `false` when the test has gone.
fn run(stream: &mut TcpStream, script: &Receiver<Script>) -> bool {
    loop {
        match script.recv() {
            Ok(Script::Bytes(bytes)) => {
                let _ = stream.write_all(&bytes);
            }
            Ok(Script::Close) => return true,
            Err(_) => return false,
        }
    }
}

impl Server {
    /// A server with the mainline cookie and these devices.
    pub fn start(devices: &[&str]) -> Server {
        Server::with_cookie(encode_cookie(), devices)
    }

    /// A server that sends `cookie` first.
    pub fn with_cookie(cookie: [u8; VRPN_COOKIE_LEN], devices: &[&str]) -> Server {
        let listener = TcpListener::bind("127.0.0.1:0").unwrap();
        let addr = listener.local_addr().unwrap();
        let (script, receiver) = channel();
        let devices = devices.iter().map(|d| d.to_string()).collect();
        let stop = Arc::new(AtomicBool::new(false));
        let flag = stop.clone();
        let thread = std::thread::spawn(move || serve(listener, cookie, devices, receiver, flag));
        Server { addr, script, stop, thread: Some(thread) }
    }

    /// Queue bytes to write.
    pub fn send(&self, bytes: Vec<u8>) {
        self.script.send(Script::Bytes(bytes)).unwrap();
    }

    /// Close the current connection.
    pub fn close_connection(&self) {
        self.script.send(Script::Close).unwrap();
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        let (dead, _) = channel();
        self.script = dead;
        // Unblock accept() with a last connection, then let the thread end.
        let _ = TcpStream::connect(self.addr);
        if let Some(thread) = self.thread.take() {
            let _ = thread.join();
        }
    }
}
