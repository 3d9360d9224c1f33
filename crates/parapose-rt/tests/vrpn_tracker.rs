//! The VRPN tracker driver against a scripted VRPN server on loopback: the set-up's errors (no
//! server, not VRPN, another version, no such device with the devices that exist, no pose of the
//! sensor), the poses published (by device name, by sensor, relative to a base reference), the
//! refused and stale ones counted, the reconnection after a server restart, and the probe.
//! (Against the Python emulator, proven with mainline's client: `tests/test_vrpn.py`.)

#[path = "support/tracker_wait.rs"]
mod tracker_wait;
#[path = "support/vrpn_server.rs"]
mod vrpn_server;

use std::time::{Duration, Instant};

use parapose_rt::drivers::mocap::{BodyChoice, BodySelector};
use parapose_rt::drivers::vrpn_tracker::{probe, VrpnTracker, VrpnTrackerConfig, VrpnTrackerError};
use parapose_rt::drivers::TrackerStats;
use parapose_rt::TrackerSource;
use tracker_wait::wait_for_sample;
use vrpn_server::{pose, Server};

fn config(
    server: &Server,
    tracker: Option<&str>,
    platform: BodySelector,
    base: Option<BodySelector>,
) -> VrpnTrackerConfig {
    let mut config = VrpnTrackerConfig::new(
        server.addr.to_string(),
        tracker.map(str::to_owned),
        Some(BodyChoice { platform, base }),
    );
    config.connect_timeout_ns = 500_000_000;
    config
}

fn name(n: &str) -> BodySelector {
    BodySelector::Name(n.into())
}

/// Open in a thread while the server streams the platform, so `open` sees its first pose.
fn open_streaming(
    server: &Server,
    config: &VrpnTrackerConfig,
    message: impl Fn(u64) -> Vec<u8>,
) -> VrpnTracker {
    let config = config.clone();
    let opener = std::thread::spawn(move || config.open());
    let start = Instant::now();
    let mut k = 0;
    while !opener.is_finished() {
        server.send(message(k));
        k += 1;
        std::thread::sleep(Duration::from_millis(5));
        assert!(start.elapsed() < Duration::from_secs(3));
    }
    opener.join().unwrap().unwrap()
}

fn wait_until(what: &str, mut done: impl FnMut() -> bool) {
    let start = Instant::now();
    while !done() {
        assert!(start.elapsed() < Duration::from_secs(3), "{what} never happened");
        std::thread::sleep(Duration::from_millis(2));
    }
}

#[test]
fn no_server_is_an_error_that_says_what_to_check() {
    let unused = std::net::TcpListener::bind("127.0.0.1:0").unwrap().local_addr().unwrap();
    let mut config = VrpnTrackerConfig::new(
        unused.to_string(),
        None,
        Some(BodyChoice { platform: name("P"), base: None }),
    );
    config.connect_timeout_ns = 200_000_000;
    let error = config.open().unwrap_err();
    assert!(matches!(error, VrpnTrackerError::Unreachable { .. }), "{error}");
    assert!(error.to_string().contains("3883"), "{error}");
}

#[test]
fn another_major_version_or_not_vrpn_is_refused_before_motion() {
    let mut cookie = parapose_core::protocol::encode_cookie();
    cookie[11..16].copy_from_slice(b"06.01");
    let server = Server::with_cookie(cookie, &["Platform"]);
    let error = config(&server, None, name("Platform"), None).open().unwrap_err();
    assert!(error.to_string().contains("major version 6"), "{error}");
    let server = Server::with_cookie(*b"HTTP/1.1 400 Bad Request", &[]);
    let error = config(&server, None, name("Platform"), None).open().unwrap_err();
    assert!(error.to_string().contains("not a VRPN server"), "{error}");
}

#[test]
fn an_unknown_device_names_the_devices_that_exist_and_a_silent_sensor_the_ones_seen() {
    let server = Server::start(&["Platform", "Base", "Tracker0"]);
    let error = config(&server, None, name("Plat"), None).open().unwrap_err();
    let text = error.to_string();
    assert!(
        text.contains("no device \"Plat\" (platform)") && text.contains("'Platform', 'Base', 'Tracker0'"),
        "{text}"
    );
    server.close_connection(); // the scripted server serves one connection at a time
    let config = config(&server, Some("Tracker0"), BodySelector::Id(5), None);
    let opener = std::thread::spawn(move || config.open());
    for _ in 0..20 {
        server.send(pose(2, 1, [0.0; 3], 0.0, 1));
        std::thread::sleep(Duration::from_millis(10));
    }
    let text = opener.join().unwrap().unwrap_err().to_string();
    assert!(text.contains("no pose of \"Tracker0\" sensor 5") && text.contains("sensors seen: 1"), "{text}");
    let no_device = VrpnTrackerConfig::new(
        server.addr.to_string(),
        None,
        Some(BodyChoice { platform: BodySelector::Id(1), base: None }),
    );
    assert!(no_device.open().unwrap_err().to_string().contains("vrpn://DEVICE@HOST"));
}

#[test]
fn the_platform_is_published_by_name_with_the_server_timestamp_and_bad_messages_are_counted() {
    let server = Server::start(&["Base", "Platform"]);
    let config = config(&server, None, name("Platform"), None);
    let tracker =
        open_streaming(&server, &config, |k| pose(1, 0, [0.1, 0.2, 0.3], 0.5, 1_000_000_000 + k * 1000));
    let mut source = tracker.source();
    let first = source.latest().unwrap().sequence;
    server.send(pose(1, 0, [0.4, -0.2, 1.0], 0.25, 7_000_123_000));
    let sample = wait_for_sample(&mut source, first + 1);
    let expected = [0.4, -0.2, 1.0, 0.0, 0.0, 0.25];
    assert!(sample.pose.iter().zip(expected).all(|(a, b)| (a - b).abs() < 1e-12), "{:?}", sample.pose);
    assert_eq!(sample.capture_ns, Some(7_000_123_000));
    // The other device's poses, a NaN, a short body: not published; the NaN and the short one refused.
    server.send(pose(0, 0, [9.0; 3], 0.0, 1));
    let mut nan = pose(1, 0, [0.0; 3], 0.0, 1);
    nan[24 + 8..24 + 16].copy_from_slice(&f64::NAN.to_be_bytes());
    server.send(nan);
    let mut short = pose(1, 0, [0.0; 3], 0.0, 1);
    short[3] -= 8;
    short.truncate(short.len() - 8);
    server.send(short);
    server.send(pose(1, 0, [0.5, 0.0, 1.0], 0.0, 8_000_000_000));
    let sample = wait_for_sample(&mut source, first + 2);
    assert_eq!(sample.pose[0], 0.5);
    let stats = tracker.stop();
    assert_eq!(stats.mocap.refused, 2, "{stats:?}");
    assert_eq!(stats.mocap.published, stats.mocap.frames);
    assert_eq!(stats.connections, 1);
    let names: Vec<&str> = TrackerStats::Vrpn(stats).counters().iter().map(|(n, _)| *n).collect();
    assert!(names.contains(&"refused") && names.contains(&"disconnects"));
}

#[test]
fn a_sensor_relative_to_a_base_sensor_and_a_stale_base_is_untracked() {
    let server = Server::start(&["Tracker0"]);
    let mut config = config(&server, Some("Tracker0"), BodySelector::Id(1), Some(BodySelector::Id(2)));
    config.stale_ns = 50_000_000;
    let tracker = open_streaming(&server, &config, |_| {
        let mut both = pose(0, 2, [1.0, 0.0, 0.0], 0.0, 1);
        both.extend(pose(0, 1, [1.5, 0.0, 0.2], 0.1, 1));
        both
    });
    let mut source = tracker.source();
    let sample = source.latest().unwrap();
    let expected = [0.5, 0.0, 0.2, 0.0, 0.0, 0.1];
    assert!(sample.pose.iter().zip(expected).all(|(a, b)| (a - b).abs() < 1e-12), "{:?}", sample.pose);
    std::thread::sleep(Duration::from_millis(80));
    server.send(pose(0, 1, [1.5, 0.0, 0.2], 0.1, 1));
    wait_until("the stale base counted", || tracker.stats().mocap.base_untracked >= 1);
    assert_eq!(source.latest().unwrap().sequence, sample.sequence, "nothing published without a fresh base");
}

#[test]
fn the_reader_reconnects_after_the_server_restarts_and_finds_the_new_ids() {
    let server = Server::start(&["Platform"]);
    let config = config(&server, None, name("Platform"), None);
    let tracker = open_streaming(&server, &config, |_| pose(0, 0, [0.0, 0.0, 1.0], 0.0, 1));
    let mut source = tracker.source();
    let before = source.latest().unwrap().sequence;
    server.close_connection();
    wait_until("the reconnection", || tracker.stats().connections == 2);
    assert_eq!(tracker.stats().disconnects, 1);
    wait_until("a pose after the restart", || {
        server.send(pose(0, 0, [0.0, 0.0, 1.1], 0.0, 2));
        source.latest().is_some_and(|s| s.sequence > before && s.pose[2] == 1.1)
    });
}

#[test]
fn the_probe_lists_each_device_and_sensor_with_its_rate() {
    let server = Server::start(&["Platform", "Tracker0"]);
    let probe_config = VrpnTrackerConfig::new(server.addr.to_string(), Some("Missing".into()), None);
    let prober = std::thread::spawn(move || probe(&probe_config, Duration::from_millis(400)));
    for k in 0..60 {
        let mut frame = pose(0, 0, [0.0, 0.0, 1.0], 0.0, k * 5_000_000);
        frame.extend(pose(1, 3, [0.1, 0.0, 1.0], 0.0, k * 5_000_000));
        server.send(frame);
        std::thread::sleep(Duration::from_millis(5));
    }
    let report = prober.join().unwrap().unwrap();
    assert_eq!((report.protocol, report.version.as_str()), ("vrpn", "07.35"));
    let names: Vec<Option<&str>> = report.bodies.iter().map(|b| b.name.as_deref()).collect();
    assert_eq!(names, [Some("Platform"), Some("Tracker0 sensor 3")]);
    assert!(report.bodies.iter().all(|b| b.frames_tracked > 10 && b.rate_hz > 50.0), "{:?}", report.bodies);
    let text = report.diagnoses.join("\n");
    assert!(text.contains("no device \"Missing\""), "{text}");
    assert!(text.contains("vrpn://Tracker0@HOST and body_id = N"), "{text}");
    assert!(text.contains("wall clock"), "the 1970 timestamps are far from this clock: {text}");
}

#[test]
fn a_base_reference_that_never_comes_is_an_error_before_motion() {
    let server = Server::start(&["Platform", "Base"]);
    let config = config(&server, None, name("Platform"), Some(name("Base")));
    let opener = std::thread::spawn(move || config.open());
    for _ in 0..20 {
        server.send(pose(0, 0, [0.0, 0.0, 1.0], 0.0, 1));
        std::thread::sleep(Duration::from_millis(10));
    }
    let text = opener.join().unwrap().unwrap_err().to_string();
    assert!(text.contains("no pose of \"Base\" sensor 0") && text.contains("sensors seen: none"), "{text}");
}
