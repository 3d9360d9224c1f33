//! `QtmTracker` against a scripted QTM RT server on loopback: the platform body chosen by name
//! and published relative to the base body with QTM's capture time; untracked and damaged
//! frames counted, not published; a clear error before motion for an unreachable QTM, a refused
//! version, a peer that is not QTM and an unknown body (naming those that exist); reconnection
//! after a restart, or none when the run file says so; the probe's report and diagnoses.

use std::time::{Duration, Instant};

use parapose_rt::drivers::mocap::{BodyChoice, BodySelector};
use parapose_rt::drivers::qtm_tracker::{QtmTracker, QtmTrackerConfig, QtmTrackerStats};
use parapose_rt::TrackerSource;

#[path = "support/qtm_server.rs"]
mod qtm_server;
#[path = "support/tracker_wait.rs"]
mod tracker_wait;
use qtm_server::{data_packet, packet, rz, spawn, text, Script, WireBody};
use tracker_wait::wait_for_sample;

const IDENTITY: [[f32; 3]; 3] = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];

fn by_name(platform: &str, base: Option<&str>) -> Option<BodyChoice> {
    Some(BodyChoice {
        platform: BodySelector::Name(platform.into()),
        base: base.map(|b| BodySelector::Name(b.into())),
    })
}

fn config(addr: std::net::SocketAddr, bodies: Option<BodyChoice>) -> QtmTrackerConfig {
    QtmTrackerConfig::new(addr.to_string(), bodies)
}

/// Platform at (100, 0, 450) mm turned 0.3 rad about z, on a base at (1000, 500, 0) mm turned
/// 0.5 rad about z: relative to the base, at R(-0.5)·(-900, -500, 450) mm, turned -0.2 rad.
fn frame(k: u32, platform: WireBody) -> Vec<u8> {
    data_packet(1_000_000 + 10_000 * u64::from(k), k, &[platform, Some(([1000.0, 500.0, 0.0], rz(0.5)))])
}

fn platform() -> WireBody {
    Some(([100.0, 0.0, 450.0], rz(0.3)))
}

fn wait_until(what: &str, mut condition: impl FnMut() -> bool) {
    let start = Instant::now();
    while !condition() {
        assert!(start.elapsed() < Duration::from_secs(5), "timed out waiting for {what}");
        std::thread::sleep(Duration::from_millis(2));
    }
}

fn stats_when(
    tracker: &QtmTracker,
    what: &str,
    condition: impl Fn(&QtmTrackerStats) -> bool,
) -> QtmTrackerStats {
    wait_until(what, || condition(&tracker.stats()));
    tracker.stats()
}

#[test]
fn the_platform_is_published_relative_to_the_base_with_qtms_capture_time() {
    let server = spawn(Script::new(vec!["Platform", "Base"], vec![frame(7, platform())]));
    let tracker = config(server.addr, by_name("Platform", Some("Base"))).open().unwrap();
    assert!(tracker.version().starts_with("RT 1.22, QTM Version is 2.17"), "{}", tracker.version());
    let mut source = tracker.source();
    let sample = wait_for_sample(&mut source, 1);
    let (c, s) = (0.5f64.cos(), 0.5f64.sin());
    let expected = [(c * -0.9 + s * -0.5), (-s * -0.9 + c * -0.5), 0.45, 0.0, 0.0, -0.2];
    for (got, want) in sample.pose.iter().zip(&expected) {
        assert!((got - want).abs() < 1e-5, "{:?} vs {expected:?}", sample.pose);
    }
    assert_eq!(sample.capture_ns, Some(1_070_000_000));
    let stats = tracker.stop();
    assert!(stats.mocap.published >= 1 && stats.mocap.refused == 0, "{stats:?}");
}

#[test]
fn untracked_and_damaged_frames_are_counted_and_never_published() {
    let mut damaged = frame(2, platform());
    let at = damaged.len() - 36;
    damaged[at..at + 4].copy_from_slice(&3.0f32.to_le_bytes()); // the base's matrix, no rotation
    let mut truncated = frame(3, platform());
    truncated.truncate(truncated.len() - 4);
    let size = (truncated.len() as u32).to_le_bytes();
    truncated[..4].copy_from_slice(&size);
    let stream = vec![
        frame(1, None),
        damaged,
        truncated,
        packet(6, &[99]),
        packet(4, &[]),
        text(0, "some error"),
        frame(4, Some(([f32::INFINITY, 0.0, 0.0], IDENTITY))),
    ];
    let server = spawn(Script::new(vec!["Platform", "Base"], stream));
    let tracker = config(server.addr, by_name("Platform", Some("Base"))).open().unwrap();
    let stats = stats_when(&tracker, "three rounds", |s| s.mocap.platform_untracked >= 3);
    let source = tracker.source();
    assert_eq!(source.clone_latest(), None, "nothing was usable: {stats:?}");
    assert!(stats.mocap.refused >= 4 * 2, "{stats:?}");
    assert!(stats.no_more_data >= 2 && stats.error_packets >= 2, "{stats:?}");
    assert_eq!((stats.mocap.published, stats.disconnects), (0, 0));
}

trait CloneLatest {
    fn clone_latest(self) -> Option<parapose_rt::TrackerSample>;
}

impl<T: TrackerSource> CloneLatest for T {
    fn clone_latest(mut self) -> Option<parapose_rt::TrackerSample> {
        self.latest()
    }
}

#[test]
fn bad_set_ups_are_refused_before_motion_with_what_to_change() {
    let server = spawn(Script::new(vec!["Platform", "Base"], vec![frame(1, platform())]));
    let error = |c: QtmTrackerConfig| c.open().unwrap_err().to_string();

    let unknown = error(config(server.addr, by_name("Plat", None)));
    assert!(
        unknown.contains("no rigid body \"Plat\" (platform); it streams: 'Platform' (1), 'Base' (2)"),
        "{unknown}"
    );
    let no_id = error(config(server.addr, Some(BodyChoice { platform: BodySelector::Id(3), base: None })));
    assert!(no_id.contains("id 3"), "{no_id}");
    assert!(error(config(server.addr, None)).contains("body = \"NAME\" or body_id"));

    let mut old = config(server.addr, by_name("Platform", None));
    old.protocol_version = "1.19".into();
    let refused = error(old.clone());
    assert!(refused.contains("refused RT protocol version 1.19: \"Version NOT supported\""), "{refused}");
    old.protocol_version = "2".into();
    assert!(error(old).contains("give \"1.N\""));

    let free = std::net::TcpListener::bind("127.0.0.1:0").unwrap().local_addr().unwrap();
    let unreachable = error(config(free, by_name("Platform", None)));
    assert!(unreachable.starts_with(&format!("cannot reach QTM at {free}")), "{unreachable}");

    // A big-endian server (QTM's port 22224) and one that greets otherwise.
    let mut big_endian = Script::new(vec!["Platform"], vec![]);
    big_endian.welcome = [34u32.to_be_bytes(), 1u32.to_be_bytes()].concat();
    big_endian.welcome.extend_from_slice(b"QTM RT Interface connected\0");
    let not_qtm = error(config(spawn(big_endian).addr, by_name("Platform", None)));
    assert!(not_qtm.contains("does not speak QTM RT") && not_qtm.contains("22223"), "{not_qtm}");
    let mut other = Script::new(vec!["Platform"], vec![]);
    other.welcome = text(1, "hello");
    assert!(error(config(spawn(other).addr, by_name("Platform", None))).contains("greets with"));
}

#[test]
fn after_a_qtm_restart_the_reader_reconnects_or_stops_as_configured() {
    let mut script = Script::new(vec!["Platform", "Base"], vec![frame(1, platform())]);
    script.close_after = Some(20);
    let server = spawn(script.clone());
    let tracker = config(server.addr, by_name("Platform", None)).open().unwrap();
    let stats = stats_when(&tracker, "two reconnects", |s| s.reconnects >= 2);
    assert!(stats.disconnects >= 2 && stats.mocap.published >= 40, "{stats:?}");
    tracker.stop();

    let server = spawn(script);
    let mut once = config(server.addr, by_name("Platform", None));
    once.reconnect = false;
    let tracker = once.open().unwrap();
    let stats = stats_when(&tracker, "the disconnect", |s| s.disconnects == 1);
    std::thread::sleep(Duration::from_millis(200));
    assert_eq!(server.connections.load(std::sync::atomic::Ordering::Relaxed), 1);
    assert_eq!((stats.reconnects, tracker.stats().mocap.published), (0, 20));
}

#[test]
fn a_restart_with_the_bodies_reordered_keeps_each_bodys_id_by_name() {
    // The first connection's project is [Platform, Base]; after the restart [Base, Platform].
    let mut script = Script::new(vec!["Platform", "Base"], vec![frame(1, platform())]);
    script.close_after = Some(10);
    let swapped = data_packet(2_000_000, 9, &[Some(([1000.0, 500.0, 0.0], rz(0.5))), platform()]);
    script.next = Some(Box::new(Script::new(vec!["Base", "Platform"], vec![swapped])));
    let server = spawn(script);
    let tracker = config(server.addr, by_name("Platform", Some("Base"))).open().unwrap();
    let mut source = tracker.source();
    let before = wait_for_sample(&mut source, 1);
    let stats = stats_when(&tracker, "the reconnect", |s| s.reconnects >= 1 && s.mocap.published >= 15);
    let after = wait_for_sample(&mut source, stats.mocap.published);
    assert_eq!(after.capture_ns, Some(2_000_000_000), "a frame of the second project");
    for (a, b) in after.pose.iter().zip(&before.pose) {
        assert!((a - b).abs() < 1e-9, "{:?} vs {:?}", after.pose, before.pose);
    }
}

#[test]
fn the_probe_lists_the_bodies_and_says_what_is_wrong() {
    let stream = vec![frame(1, platform()), frame(2, platform()), frame(3, platform()), frame(4, platform())];
    let server = spawn(Script::new(vec!["Platform", "Base", "Tool"], stream));
    let report = config(server.addr, by_name("Plat", None)).probe(Duration::from_millis(300)).unwrap();
    assert_eq!(report.protocol, "qtm");
    assert!(report.version.starts_with("RT 1.22"));
    let names: Vec<(i32, Option<&str>)> = report.bodies.iter().map(|b| (b.id, b.name.as_deref())).collect();
    assert_eq!(names, [(1, Some("Platform")), (2, Some("Base")), (3, Some("Tool"))]);
    let platform = &report.bodies[0];
    assert!(platform.frames_tracked > 20 && platform.rate_hz > 50.0, "{platform:?}");
    assert!(report.diagnoses.iter().any(|d| d.contains("no rigid body \"Plat\"")), "{:?}", report.diagnoses);

    let idle = spawn(Script::new(vec![], vec![packet(4, &[])]));
    let report = config(idle.addr, None).probe(Duration::from_millis(200)).unwrap();
    assert_eq!(report.frames, 0);
    let all = report.diagnoses.join("\n");
    assert!(all.contains("defines no 6DOF body") && all.contains("no measurement runs"), "{all}");
}
