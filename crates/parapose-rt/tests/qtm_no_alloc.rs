//! `QtmTracker`'s reader allocates nothing per packet: a counting global allocator over two
//! thousand packets from a loopback QTM (good frames, untracked and damaged ones, events and
//! "no more data" among them), in a test binary of its own so that nothing else allocates
//! meanwhile (the scripted server writes prebuilt packets and allocates nothing either).

use std::time::{Duration, Instant};

use parapose_rt::drivers::mocap::{BodyChoice, BodySelector};
use parapose_rt::drivers::qtm_tracker::QtmTrackerConfig;

#[path = "support/counting_allocator.rs"]
mod counting_allocator;
#[path = "support/qtm_server.rs"]
mod qtm_server;
use qtm_server::{data_packet, packet, rz, spawn, Script};

#[test]
fn reading_packets_allocates_nothing() {
    let good = |k: u32| {
        data_packet(u64::from(k), k, &[Some(([1.0, 2.0, 450.0], rz(0.1))), Some(([0.0; 3], rz(0.0)))])
    };
    let mut damaged = good(3);
    damaged.truncate(damaged.len() - 1);
    let size = (damaged.len() as u32).to_le_bytes();
    damaged[..4].copy_from_slice(&size);
    let stream =
        vec![good(1), data_packet(2, 2, &[None, None]), damaged, packet(6, &[3]), packet(4, &[]), good(4)];
    let mut script = Script::new(vec!["Platform", "Base"], stream);
    script.period = Duration::from_micros(200);
    let server = spawn(script);
    let choice =
        BodyChoice { platform: BodySelector::Name("Platform".into()), base: Some(BodySelector::Id(2)) };
    let tracker = QtmTrackerConfig::new(server.addr.to_string(), Some(choice)).open().unwrap();
    let wait = |frames: u64| {
        let start = Instant::now();
        while tracker.stats().mocap.frames < frames {
            assert!(start.elapsed() < Duration::from_secs(20), "{:?}", tracker.stats());
            std::thread::sleep(Duration::from_millis(5));
        }
    };
    wait(10);
    let before = counting_allocator::allocations();
    let frames_before = tracker.stats().mocap.frames;
    wait(frames_before + 2000);
    let after = counting_allocator::allocations();
    let stats = tracker.stop();
    assert!(
        stats.mocap.refused > 300 && stats.mocap.platform_untracked > 300 && stats.events > 300,
        "{stats:?}"
    );
    assert_eq!(after - before, 0, "2000 frames allocated {} times", after - before);
}
