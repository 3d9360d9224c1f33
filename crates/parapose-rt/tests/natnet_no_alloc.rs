//! The NatNet reader allocates nothing per packet: a counting global allocator over the frames
//! (tracked, untracked and corrupt) of a loopback server that allocates nothing per frame either
//! (its own test binary with one test, so nothing else allocates meanwhile).

use std::time::Duration;

use parapose_rt::drivers::mocap::{BodyChoice, BodySelector};
use parapose_rt::drivers::natnet_tracker::NatNetTrackerConfig;

#[path = "support/counting_allocator.rs"]
mod counting_allocator;
#[path = "support/natnet_server.rs"]
mod natnet_server;
#[path = "support/tracker_wait.rs"]
mod tracker_wait;
use natnet_server::{Script, Server, FRAME, FRAME_UNTRACKED};

#[test]
fn the_reader_allocates_nothing_per_packet() {
    let mut corrupt = FRAME.to_vec();
    corrupt.truncate(FRAME.len() - 5);
    let frames = vec![FRAME.to_vec(), FRAME_UNTRACKED.to_vec(), corrupt];
    let server = Server::spawn(
        "127.0.0.1:0",
        Script { frames, period: Duration::from_micros(500), ..Script::default() },
    );
    let bodies =
        BodyChoice { platform: BodySelector::Name("Platform".into()), base: Some(BodySelector::Id(2)) };
    let mut config = NatNetTrackerConfig::new(server.addr.to_string(), Some(bodies));
    config.local = "127.0.0.1:0".into();
    let tracker = config.open().unwrap();
    let mut source = tracker.source();
    tracker_wait::wait_for_sample(&mut source, 3);
    let (frames_before, before) = (tracker.stats().mocap.frames, counting_allocator::allocations());
    std::thread::sleep(Duration::from_millis(1500));
    let (frames_after, after) = (tracker.stats().mocap.frames, counting_allocator::allocations());
    let stats = tracker.stop();
    assert!(frames_after - frames_before > 60 && stats.mocap.refused > 30, "{stats:?}");
    assert_eq!(
        after - before,
        0,
        "{} packets allocated {} times",
        frames_after - frames_before,
        after - before
    );
}
