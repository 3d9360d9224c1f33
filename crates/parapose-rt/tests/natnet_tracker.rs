//! `NatNetTracker` against a loopback server replaying the emulator's NatNet 4.1 packets: the
//! version and bodies checked at open (a clear error naming what exists), the platform relative
//! to the base published with the camera capture time, untracked and corrupt frames counted and
//! not published, a Motive restart reconnected, the probe's report; all on 127.0.0.1, unicast.

use std::time::{Duration, Instant};

use parapose_core::pose::Pose;
use parapose_rt::drivers::mocap::{BodyChoice, BodySelector};
use parapose_rt::drivers::natnet_tracker::{NatNetTrackerConfig, NatNetTrackerError};
use parapose_rt::TrackerSource;

#[path = "support/natnet_server.rs"]
mod natnet_server;
#[path = "support/tracker_wait.rs"]
mod tracker_wait;
use natnet_server::{Script, Server, FRAME, FRAME_UNTRACKED, POSE};
use tracker_wait::wait_for_sample;

fn choice(platform: &str, base: Option<&str>) -> BodyChoice {
    BodyChoice {
        platform: BodySelector::Name(platform.into()),
        base: base.map(|b| BodySelector::Name(b.into())),
    }
}

fn config(server: &Server, bodies: BodyChoice) -> NatNetTrackerConfig {
    let mut config = NatNetTrackerConfig::new(server.addr.to_string(), Some(bodies));
    config.local = "127.0.0.1:0".into();
    config.connect_timeout_ms = 300;
    config
}

fn assert_pose(actual: [f64; 6], expected: [f64; 6]) {
    let (a, e) = (Pose::from_array(actual), Pose::from_array(expected));
    assert!(
        (a.position_m - e.position_m).norm() < 2e-6 && (a.rotation() - e.rotation()).norm() < 2e-6,
        "{actual:?} vs {expected:?}"
    );
}

#[test]
fn the_platform_relative_to_the_base_is_published_with_its_capture_time() {
    let server = Server::spawn("127.0.0.1:0", Script::default());
    let tracker = config(&server, choice("Platform", Some("Base"))).open().unwrap();
    let mut source = tracker.source();
    let sample = wait_for_sample(&mut source, 5);
    assert_pose(sample.pose, POSE);
    // 12 345 678 ticks of the server's 10 MHz clock.
    assert_eq!(sample.capture_ns, Some(1_234_567_800));
    let stats = tracker.stop();
    assert!(stats.mocap.published >= 5 && stats.mocap.published == stats.mocap.frames, "{stats:?}");
    assert_eq!((stats.mocap.refused, stats.mocap.platform_untracked), (0, 0));
    let names: Vec<&str> = stats.counters().iter().map(|(name, _)| *name).collect();
    assert!(names.ends_with(&["reconnects", "ignored"]) && names.contains(&"platform_untracked"));
}

#[test]
fn untracked_and_corrupt_frames_are_counted_never_published() {
    let mut corrupt = FRAME.to_vec();
    corrupt.truncate(FRAME.len() - 3);
    let mut wrong_size = FRAME.to_vec();
    wrong_size[2] ^= 0x10;
    let script = Script {
        frames: vec![FRAME.to_vec(), FRAME_UNTRACKED.to_vec(), corrupt, wrong_size, b"\x07\x00".to_vec()],
        ..Script::default()
    };
    let server = Server::spawn("127.0.0.1:0", script);
    let tracker = config(&server, choice("Platform", None)).open().unwrap();
    let mut source = tracker.source();
    wait_for_sample(&mut source, 20);
    let stats = tracker.stop();
    let m = stats.mocap;
    assert!(m.platform_untracked >= 15 && m.refused >= 45, "{m:?}");
    assert_eq!(m.published + m.platform_untracked, m.frames, "{m:?}");
    let cycles = m.frames / 2;
    assert!(m.published.abs_diff(cycles) <= 1 && m.refused.abs_diff(3 * cycles) <= 3, "{m:?}");
}

#[test]
fn an_unknown_body_is_refused_before_motion_naming_the_bodies_that_exist() {
    let server = Server::spawn("127.0.0.1:0", Script::default());
    let error = config(&server, choice("Plat", None)).open().unwrap_err();
    let text = error.to_string();
    assert!(matches!(error, NatNetTrackerError::Body(_)), "{error:?}");
    assert!(text.contains("no rigid body \"Plat\"") && text.contains("'Platform' (1), 'Base' (2)"), "{text}");
    let by_id = BodyChoice { platform: BodySelector::Id(7), base: None };
    assert!(config(&server, by_id).open().unwrap_err().to_string().contains("id 7"));
    let mut none = config(&server, choice("Platform", None));
    none.bodies = None;
    let text = none.open().unwrap_err().to_string();
    assert!(text.contains("body = \"NAME\"") && text.contains("'Platform' (1), 'Base' (2)"), "{text}");
}

#[test]
fn no_server_a_wrong_version_and_multicast_are_clear_errors() {
    let silent = std::net::UdpSocket::bind("127.0.0.1:0").unwrap();
    let mut cfg =
        NatNetTrackerConfig::new(silent.local_addr().unwrap().to_string(), Some(choice("Platform", None)));
    cfg.connect_timeout_ms = 100;
    let text = cfg.open().unwrap_err().to_string();
    assert!(text.contains("no NatNet server answered NAT_CONNECT") && text.contains("Streaming"), "{text}");
    // NatNet 2.10: the version bytes follow the 256-byte name and the application version.
    let mut info = natnet_server::SERVER_INFO.to_vec();
    info[4 + 260..4 + 262].copy_from_slice(&[2, 10]);
    let server = Server::spawn("127.0.0.1:0", Script { server_info: info, ..Script::default() });
    let text = config(&server, choice("Platform", None)).open().unwrap_err().to_string();
    assert!(text.contains("NatNet 2.10.0.0") && text.contains("3.x and 4.x"), "{text}");
    // A unicast server asked for multicast is refused before any group is joined.
    let server = Server::spawn("127.0.0.1:0", Script::default());
    let mut multicast = config(&server, choice("Platform", None));
    multicast.multicast = true;
    let text = multicast.open().unwrap_err().to_string();
    assert!(text.contains("Motive streams unicast") && text.contains("multicast = false"), "{text}");
    let text = NatNetTrackerConfig::new("no-such-host.invalid", Some(choice("P", None)))
        .open()
        .unwrap_err()
        .to_string();
    assert!(text.contains("does not resolve"), "{text}");
}

#[test]
fn a_restarted_server_is_connected_again() {
    let server = Server::spawn("127.0.0.1:0", Script::default());
    let addr = server.addr;
    let tracker = config(&server, choice("Platform", Some("Base"))).open().unwrap();
    let mut source = tracker.source();
    let before = wait_for_sample(&mut source, 3).sequence;
    drop(server);
    std::thread::sleep(Duration::from_millis(300));
    let stale = source.latest().unwrap().sequence;
    std::thread::sleep(Duration::from_millis(200));
    assert_eq!(source.latest().unwrap().sequence, stale, "nothing published while the server is away");
    assert!(stale >= before);
    // Motive comes back on the same port, knowing nothing of the client until it connects again.
    let restarted = Server::spawn(&addr.to_string(), Script::default());
    let start = Instant::now();
    while source.latest().unwrap().sequence <= stale + 3 {
        assert!(start.elapsed() < Duration::from_secs(5), "no sample after the restart");
        std::thread::sleep(Duration::from_millis(5));
    }
    let stats = tracker.stop();
    assert!(stats.reconnects >= 1 && restarted.connects.load(std::sync::atomic::Ordering::Relaxed) >= 1);
}

#[test]
fn the_probe_lists_the_bodies_with_their_rate_and_latency() {
    let server = Server::spawn("127.0.0.1:0", Script::default());
    let report = config(&server, choice("unused", None)).probe(Duration::from_millis(400)).unwrap();
    assert_eq!((report.protocol, report.version.as_str()), ("natnet", "4.1.0.0"));
    assert!(report.frames > 20 && report.refused == 0, "{report:?}");
    let bodies: Vec<(i32, Option<&str>)> = report.bodies.iter().map(|b| (b.id, b.name.as_deref())).collect();
    assert_eq!(bodies, [(1, Some("Platform")), (2, Some("Base"))]);
    let platform = &report.bodies[0];
    assert!(platform.rate_hz > 50.0 && platform.frames_tracked == platform.frames_seen, "{platform:?}");
    assert!((platform.latency_s.unwrap() - 32.2e-6).abs() < 1e-9, "{platform:?}");
    // Described but never streamed: the probe says so.
    let silent = Server::spawn("127.0.0.1:0", Script { frames: Vec::new(), ..Script::default() });
    let report = config(&silent, choice("unused", None)).probe(Duration::from_millis(200)).unwrap();
    assert!(report.diagnoses.iter().any(|d| d.contains("sent no frame")), "{:?}", report.diagnoses);
}
