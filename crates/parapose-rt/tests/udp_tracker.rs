//! `UdpTracker` fed by a loopback sender: each valid datagram is published with its capture
//! time; corrupt, implausible, `lost` and short datagrams are counted and not published; a busy
//! port is a clear error; the reader stops on request.

use std::net::UdpSocket;
use std::time::{Duration, Instant};

use parapose_core::protocol::{PoseBounds, PoseDatagram, TrackerStatus, POSE_DATAGRAM_LEN};
use parapose_rt::drivers::udp_tracker::{UdpTracker, UdpTrackerError, UdpTrackerStats};
use parapose_rt::TrackerSource;

#[path = "support/tracker_wait.rs"]
mod tracker_wait;
use tracker_wait::wait_for_sample;

fn datagram(sequence: u64, status: TrackerStatus, pose: [f64; 6]) -> [u8; POSE_DATAGRAM_LEN] {
    let mut out = [0u8; POSE_DATAGRAM_LEN];
    PoseDatagram { sequence, capture_time_ns: 1_000 * sequence, status, pose }.encode(&mut out).unwrap();
    out
}

fn pose(k: u64) -> [f64; 6] {
    let v = k as f64 * 1e-3;
    [v, -v, 0.1985 + v, 0.01, -0.01, v]
}

#[test]
fn valid_datagrams_are_published_and_bad_ones_counted() {
    let tracker = UdpTracker::spawn("127.0.0.1:0", PoseBounds::DEFAULT).unwrap();
    let mut source = tracker.source();
    assert_eq!(source.latest(), None);
    let sender = UdpSocket::bind("127.0.0.1:0").unwrap();
    sender.connect(tracker.local_addr()).unwrap();
    // Tracker sequences 1, 2, 4 (one lost on the way), 5 degraded; later 6 and 7 are refused (gaps too).
    for (published, (sequence, status)) in
        [(1, TrackerStatus::Ok), (2, TrackerStatus::Ok), (4, TrackerStatus::Ok), (5, TrackerStatus::Degraded)]
            .into_iter()
            .enumerate()
    {
        let before = monotonic_ns();
        sender.send(&datagram(sequence, status, pose(sequence))).unwrap();
        let sample = wait_for_sample(&mut source, published as u64 + 1);
        assert_eq!(sample.pose, pose(sequence));
        assert_eq!(sample.capture_ns, Some(1_000 * sequence));
        assert!(sample.arrival_ns >= before && sample.arrival_ns <= monotonic_ns());
    }
    let mut corrupted = datagram(6, TrackerStatus::Ok, pose(6));
    corrupted[30] ^= 1;
    sender.send(&corrupted).unwrap();
    sender.send(&datagram(7, TrackerStatus::Ok, [0.0, 0.0, 50.0, 0.0, 0.0, 0.0])).unwrap(); // 50 m up
    sender.send(&datagram(8, TrackerStatus::Lost, [0.0; 6])).unwrap();
    sender.send(b"PPTK").unwrap();
    sender.send(&datagram(9, TrackerStatus::Ok, pose(9))).unwrap();
    let sample = wait_for_sample(&mut source, 5);
    assert_eq!((sample.sequence, sample.pose), (5, pose(9)), "only the valid datagrams are published");
    let stats = tracker.stop();
    let expected =
        UdpTrackerStats { datagrams: 9, published: 5, lost_status: 1, refused: 3, sequence_gaps: 3 };
    assert_eq!(stats, expected);
}

#[test]
fn a_busy_port_is_a_clear_error() {
    let taken = UdpSocket::bind("127.0.0.1:0").unwrap();
    let address = taken.local_addr().unwrap();
    let error = UdpTracker::spawn(address, PoseBounds::DEFAULT).unwrap_err();
    assert!(matches!(error, UdpTrackerError::Bind { .. }), "{error:?}");
    assert!(error.to_string().contains(&address.to_string()), "{error}");
}

#[test]
fn the_reader_stops_promptly() {
    let tracker = UdpTracker::spawn("127.0.0.1:0", PoseBounds::DEFAULT).unwrap();
    let start = Instant::now();
    assert_eq!(tracker.stop(), UdpTrackerStats::default());
    assert!(start.elapsed() < Duration::from_secs(1));
}

fn monotonic_ns() -> u64 {
    parapose_rt::time::clock::monotonic_now_ns()
}
