//! The VRPN reader allocates nothing per message: a counting global allocator over 3000 platform
//! poses (and 3000 base-reference poses, and as many other-device ones) read, decoded, assembled
//! and published (its own test binary with one test; the loopback server writes one prepared
//! buffer, and the test thread only polls the counts).

#[path = "support/counting_allocator.rs"]
mod counting_allocator;
#[path = "support/vrpn_server.rs"]
mod vrpn_server;

use std::io::{Read, Write};
use std::net::TcpListener;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use parapose_core::protocol::encode_cookie;
use parapose_rt::drivers::mocap::{BodyChoice, BodySelector};
use parapose_rt::drivers::vrpn_tracker::VrpnTrackerConfig;
use vrpn_server::{descriptions, pose};

const POSES: u64 = 3000;

#[test]
fn reading_and_publishing_poses_allocates_nothing() {
    let listener = TcpListener::bind("127.0.0.1:0").unwrap();
    let addr = listener.local_addr().unwrap();
    let mut first = descriptions(&["Platform", "Base", "Other"]);
    first.extend(pose(1, 0, [0.0, 0.0, 1.0], 0.0, 1));
    first.extend(pose(0, 0, [0.0, 0.0, 0.9], 0.0, 1));
    let mut stream_bytes = Vec::new();
    for k in 0..POSES {
        stream_bytes.extend(pose(2, 0, [1.0, 1.0, 1.0], 0.0, k));
        stream_bytes.extend(pose(1, 0, [0.0, 0.0, 1.0], 0.0, k));
        stream_bytes.extend(pose(0, 0, [0.001 * (k % 7) as f64, 0.0, 0.9], 0.01, k));
    }
    let go = Arc::new(AtomicBool::new(false));
    let server = {
        let go = go.clone();
        std::thread::spawn(move || {
            let (mut stream, _) = listener.accept().unwrap();
            stream.write_all(&encode_cookie()).unwrap();
            let mut theirs = [0u8; 24];
            stream.read_exact(&mut theirs).unwrap();
            stream.write_all(&first).unwrap();
            while !go.load(Ordering::Relaxed) {
                std::thread::sleep(Duration::from_millis(1));
            }
            stream.write_all(&stream_bytes).unwrap();
            // Keep the connection open until the test has read everything.
            let _ = stream.read(&mut theirs);
        })
    };
    let choice = BodyChoice {
        platform: BodySelector::Name("Platform".into()),
        base: Some(BodySelector::Name("Base".into())),
    };
    let tracker = VrpnTrackerConfig::new(addr.to_string(), None, Some(choice)).open().unwrap();
    let published = tracker.stats().mocap.published;
    assert_eq!(published, 1);
    // Warm-up: one allocation happens once in the first ~100 ms of the idle threads (a thread's
    // first timed wait), never again; the per-message path is what is measured.
    std::thread::sleep(Duration::from_millis(200));
    let before = counting_allocator::allocations();
    go.store(true, Ordering::Relaxed);
    let start = Instant::now();
    while tracker.stats().mocap.published < 1 + POSES && start.elapsed() < Duration::from_secs(10) {
        std::thread::sleep(Duration::from_millis(1));
    }
    let after = counting_allocator::allocations();
    // A figure, not a check: the reader's throughput over loopback (read, frame, decode, publish).
    let elapsed = start.elapsed();
    eprintln!(
        "{} messages in {:.1} ms: {:.2} us per message, {:.0} platform poses/s",
        3 * POSES,
        elapsed.as_secs_f64() * 1e3,
        elapsed.as_secs_f64() * 1e6 / (3 * POSES) as f64,
        POSES as f64 / elapsed.as_secs_f64()
    );
    let stats = tracker.stop();
    let _ = server.join();
    assert_eq!(stats.mocap.published, 1 + POSES, "{stats:?}");
    assert_eq!(stats.mocap.refused, 0);
    assert_eq!(after - before, 0, "{POSES} poses allocated {} times", after - before);
}
