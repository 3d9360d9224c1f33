//! The live view against an independent client: Foxglove's own `@foxglove/ws-protocol` client
//! under Node (`tests/view_client/client.mjs`, installed by `make view-client`), decoding the
//! protobuf scene and transforms from the schemas the server advertises, while a run on the
//! simulated plant goes on. Bad clients (connecting and disconnecting at random, subscribing to
//! nothing, a slow reader) never reach the loop or the log. A taken port is refused before motion.
//!
//! Without `make view-client` (no `tests/view_client/node_modules`) the client tests say so and
//! pass without running; CI runs the target first.

use std::path::{Path, PathBuf};
use std::process::Command;

use parapose_core::actuator::MotorModel;
use parapose_core::control::controller_preset;
use parapose_core::presets::thesis_spec;
use parapose_core::sim::PlantActuators;
use parapose_core::trajectory::ThesisTrajectory;
use parapose_core::RobotModel;
use parapose_rt::time::clock::monotonic_now_ns;
use parapose_rt::{
    Experiment, RealtimeRequest, RunOptions, RunReport, Runtime, RuntimeConfig, SimulatedPlant, StopCode,
    TrackerSample, TrackerSource, TrajectoryClock, ViewError, ViewOptions, ViewServer,
};
use serde_json::Value;

/// The client's folder, if `make view-client` installed it.
fn client_dir() -> Option<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/view_client");
    if dir.join("node_modules/@foxglove/ws-protocol").is_dir() {
        Some(dir)
    } else {
        eprintln!("SKIPPED: the Foxglove client is not installed; run `make view-client`");
        None
    }
}

/// Run the client: `args` after `client.mjs --url ws://127.0.0.1:PORT`.
fn client(dir: &Path, port: u16, args: &[&str]) -> Value {
    let url = format!("ws://127.0.0.1:{port}");
    let output = Command::new("node")
        .arg("client.mjs")
        .args(["--url", &url])
        .args(args)
        .current_dir(dir)
        .output()
        .unwrap();
    assert!(output.status.success(), "client failed: {}", String::from_utf8_lossy(&output.stderr));
    serde_json::from_slice(&output.stdout).unwrap()
}

/// A tracker that publishes the trajectory's setpoint every tenth read (100 Hz at 1 kHz).
struct EveryTenth {
    reads: u64,
    latest: Option<TrackerSample>,
}

impl TrackerSource for EveryTenth {
    fn latest(&mut self) -> Option<TrackerSample> {
        if self.reads.is_multiple_of(10) {
            let sequence = self.reads / 10 + 1;
            let pose = ThesisTrajectory::Experiment.pose_at(self.reads as f64 * 1e-3).to_array();
            self.latest =
                Some(TrackerSample { pose, arrival_ns: monotonic_now_ns(), sequence, capture_ns: None });
        }
        self.reads += 1;
        self.latest
    }
}

fn model() -> RobotModel {
    RobotModel::new(&thesis_spec()).unwrap()
}

/// `duration_s` of the thesis trajectory at 1 kHz on the simulated plant, logging into `dir`,
/// the view on `view` when given.
fn run(dir: &Path, duration_s: f64, view: Option<&ViewServer>) -> RunReport {
    let model = model();
    let samples = (duration_s * 1e3).round() as usize + 1;
    let setpoints =
        (0..samples).map(|k| ThesisTrajectory::Experiment.pose_at(k as f64 * 1e-3).to_array()).collect();
    let experiment = Experiment {
        model: model.clone().into(),
        setpoints,
        controller: controller_preset("thesis-pi").unwrap(),
    };
    let config = RuntimeConfig {
        realtime: RealtimeRequest::NONE,
        trajectory_clock: TrajectoryClock::Ticks,
        ..RuntimeConfig::default()
    };
    let runtime = Runtime::new(experiment, config).unwrap();
    let actuators = PlantActuators::spread(MotorModel::nominal_nonlinear(), 0.0, 1);
    let start = parapose_core::Pose::from_array(runtime.experiment().setpoints[0]);
    let mut plant =
        SimulatedPlant::new(model.into(), &actuators, &runtime.feedforward()[0], &start, 1e-3).unwrap();
    let path = dir.join("run.mcap");
    let options =
        RunOptions { log_path: Some(&path), view: view.map(ViewServer::live_tap), ..RunOptions::default() };
    runtime.run(&mut EveryTenth { reads: 0, latest: None }, &mut plant, options).unwrap()
}

fn view() -> ViewServer {
    ViewServer::start(model(), ViewOptions { port: 0, ..ViewOptions::default() }).unwrap()
}

/// Every tick reached the log and the loop finished: what a client did never reached either.
fn assert_log_complete(report: &RunReport) {
    assert_eq!(report.stop.code, StopCode::Finished, "{}", report.stop);
    assert_eq!(report.telemetry_dropped, 0);
    let log = report.log.as_ref().unwrap();
    assert!(log.error.is_none());
    assert_eq!(log.ticks_received, report.timing.ticks, "every tick logged");
}

#[test]
fn an_independent_client_decodes_the_scene_the_frames_and_the_plots_during_a_run() {
    let Some(dir) = client_dir() else { return };
    let server = view();
    let port = server.port();
    let out = tempfile::tempdir().unwrap();
    let (report, seen) = std::thread::scope(|scope| {
        let run = scope.spawn(|| run(out.path(), 4.0, Some(&server)));
        let topics =
            "/scene,/tf,/plot/pose_error,/plot/joints,/plot/tracker,/plot/loop,/plot/status,/plot/loop/full";
        let seen = client(&dir, port, &["--topics", topics, "--seconds", "3.5", "--min-count", "20"]);
        (run.join().unwrap(), seen)
    });
    assert_log_complete(&report);
    let advertised: Vec<&str> =
        seen["advertised"].as_array().unwrap().iter().map(|t| t.as_str().unwrap()).collect();
    for topic in ["/scene", "/tf", "/plot/pose_error", "/plot/pose_error/full", "/plot/status/full"] {
        assert!(advertised.contains(&topic), "{topic} not in {advertised:?}: {seen}");
    }
    let topics = &seen["topics"];
    // The scene: base, legs (3 cylinders a leg: hub, crank, coupler), platform, the tracker's
    // ghost, the setpoint; in the frame `base`.
    let scene = &topics["/scene"];
    assert_eq!(scene["schema"], "foxglove.SceneUpdate");
    let entities = scene["last"]["entities"].as_array().unwrap();
    let ids: Vec<&str> = entities.iter().map(|e| e["id"].as_str().unwrap()).collect();
    assert_eq!(ids, ["base", "legs", "platform", "tracker_ghost", "setpoint"]);
    assert!(entities.iter().all(|e| e["frame_id"] == "base"));
    assert_eq!(entities[1]["cylinders"].as_array().unwrap().len(), 18);
    let crank = &entities[1]["cylinders"][1]["size"];
    assert!((crank["z"].as_f64().unwrap() - model().legs()[0].l_bt_m).abs() < 1e-9, "crank length {crank}");
    // The frames: base → platform, tracker, setpoint.
    let tf = &topics["/tf"]["last"]["transforms"];
    let children: Vec<&str> =
        tf.as_array().unwrap().iter().map(|t| t["child_frame_id"].as_str().unwrap()).collect();
    assert_eq!(children, ["platform", "tracker", "setpoint"]);
    assert!(tf[0]["translation"]["z"].as_f64().unwrap() > 0.1);
    // The plots, units in the names.
    let error = &topics["/plot/pose_error"]["last"];
    assert!(error["x_mm"].as_f64().unwrap().abs() < 5.0, "{error}");
    assert_eq!(topics["/plot/joints"]["last"]["angles_deg"].as_array().unwrap().len(), 6);
    let tracker = &topics["/plot/tracker"]["last"];
    // Every tenth tick: 100 Hz on time, fewer when the loaded machine delays the loop.
    let rate_hz = tracker["rate_hz"].as_f64().unwrap();
    assert!(rate_hz > 10.0 && rate_hz < 120.0, "{tracker}");
    assert_eq!(topics["/plot/status"]["last"]["phase"], "running");
    assert!(topics["/plot/loop"]["last"]["compute_us"].as_f64().unwrap() > 0.0);
    // Full rate where asked: about one message a tick against at most 30 Hz.
    let (full, scene_rate) =
        (topics["/plot/loop/full"]["count"].as_u64().unwrap(), scene["count"].as_u64().unwrap());
    assert!(full > 10 * scene_rate, "full {full} vs scene {scene_rate}");
    let stats = server.stats();
    assert_eq!(stats.dropped, 0, "{stats:?}");
    // The same scene in the log: protobuf with the SDK's schemas, <= 30 Hz, the last tick's at the stop.
    let bytes = std::fs::read(out.path().join("run.mcap")).unwrap();
    let logged: Vec<_> = mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(Result::unwrap)
        .filter(|m| m.channel.topic == "/scene" || m.channel.topic == "/tf")
        .collect();
    let scenes = logged.iter().filter(|m| m.channel.topic == "/scene").count();
    assert_eq!(logged.len(), 2 * scenes);
    // 30 Hz (whole ticks apart) over the run's wall time (4 s and the controlled stop, longer on a
    // loaded machine), and the last tick's.
    let span_s = (logged[logged.len() - 1].log_time - logged[0].log_time) as f64 * 1e-9;
    let expected = span_s * 30.0;
    assert!((scenes as f64 - expected).abs() <= 0.1 * expected + 2.0, "{scenes} scenes over {span_s} s");
    let schema = logged[0].channel.schema.as_ref().unwrap();
    assert_eq!((schema.name.as_str(), schema.encoding.as_str()), ("foxglove.SceneUpdate", "protobuf"));
    eprintln!("scene {scene_rate}, full-rate loop plots {full}, timing {:?}", report.timing.period_error);
}

#[test]
fn bad_clients_never_reach_the_loop_or_the_log() {
    let Some(dir) = client_dir() else { return };
    let server = view();
    let port = server.port();
    let out = tempfile::tempdir().unwrap();
    let report = std::thread::scope(|scope| {
        let run = scope.spawn(|| run(out.path(), 4.0, Some(&server)));
        let churn = scope.spawn(|| client(&dir, port, &["--mode", "churn", "--seconds", "3"]));
        let nothing = scope.spawn(|| client(&dir, port, &["--mode", "nothing", "--seconds", "3"]));
        let slow = client(&dir, port, &["--mode", "slow", "--topics", "all", "--seconds", "2.5"]);
        assert!(churn.join().unwrap()["connections"].as_u64().unwrap() > 5);
        assert_eq!(nothing.join().unwrap()["topics"], serde_json::json!({}));
        // The slow client got messages before and after its pause (the server dropped for it, it
        // was not disconnected).
        assert!(slow["topics"]["/scene"]["count"].as_u64().unwrap() > 0, "{slow}");
        run.join().unwrap()
    });
    assert_log_complete(&report);
    assert_eq!(server.stats().clients, 0);
    eprintln!("timing with bad clients {:?}", report.timing.period_error);
}

#[test]
fn a_taken_port_is_refused_naming_the_run_file_key() {
    let taken = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let port = taken.local_addr().unwrap().port();
    let error = ViewServer::start(model(), ViewOptions { port, ..ViewOptions::default() }).unwrap_err();
    assert!(matches!(error, ViewError::Bind { .. }), "{error:?}");
    let message = error.to_string();
    assert!(
        message.contains(&format!("127.0.0.1:{port}")) && message.contains("[view] address"),
        "{message}"
    );
    let error = ViewServer::start(model(), ViewOptions { scene_rate_hz: 120.0, ..ViewOptions::default() });
    assert!(error.unwrap_err().to_string().contains("scene_rate_hz"));
}

#[test]
fn a_replay_shows_every_tick_it_is_given() {
    let server = view();
    let model = model();
    let home = model.home().to_array();
    let items: Vec<_> = (0..50u64)
        .map(|k| {
            parapose_rt::TelemetryItem::Tick(parapose_rt::telemetry::records::TickRecord {
                tick: k,
                time_s: k as f64 * 1e-3,
                monotonic_ns: 1_700_000_000_000_000_000 + k * 1_000_000,
                phase: parapose_rt::telemetry::records::LoopPhase::Running,
                feedback: parapose_rt::FeedbackMode::Fused,
                pose_setpoint: home,
                pose_estimate: home,
                joint_setpoints_rad: [0.0; 6],
                joint_angles_rad: [0.0; 6],
                voltages_v: [0.0; 6],
                actuator_flags: 0,
                tracker_age_s: 0.0,
                period_error_ns: 0,
                compute_ns: 0,
            })
        })
        .collect();
    server.replay(&items, 10.0).unwrap();
    assert!(server.replay(&items, 0.0).is_err());
    let stats = server.finish();
    assert_eq!((stats.ticks, stats.dropped), (50, 0), "{stats:?}");
    // 50 ms of records at 30 Hz: the first scene, one 33 ms later, and the final state.
    assert!((2..=3).contains(&stats.scenes), "{stats:?}");
}
