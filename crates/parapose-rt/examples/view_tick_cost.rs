//! What the live view adds to the tick (benches/bench_live_view.py runs this in release): the
//! loop on the simulated plant at 1 kHz, its compute time per tick (the timing summary's, which
//! includes the telemetry pushes) without a view, with a view and no client, and with Foxglove's
//! client (`tests/view_client/client.mjs`, when installed) subscribed to every topic, full-rate
//! plots included; then `ViewTap::offer` alone, timed per call against a draining view.
//!
//!     cargo run --release -p parapose-rt --example view_tick_cost -- [SECONDS] [ROUNDS]
//!
//! Prints one JSON object (ns).

use std::path::Path;
use std::process::{Child, Command, Stdio};

use parapose_core::actuator::MotorModel;
use parapose_core::control::controller_preset;
use parapose_core::presets::thesis_spec;
use parapose_core::sim::PlantActuators;
use parapose_core::trajectory::ThesisTrajectory;
use parapose_core::{Pose, RobotModel};
use parapose_rt::telemetry::records::{EventKind, EventRecord};
use parapose_rt::time::clock::monotonic_now_ns;
use parapose_rt::{
    NoTracker, RealtimeRequest, RunOptions, Runtime, RuntimeConfig, SimulatedPlant, TelemetryItem,
    ViewOptions, ViewServer,
};

fn run_once(runtime: &Runtime, model: &RobotModel, view: Option<&ViewServer>, log: &Path) -> (u64, u64) {
    let actuators = PlantActuators::spread(MotorModel::nominal_nonlinear(), 0.0, 1);
    let start = Pose::from_array(runtime.experiment().setpoints[0]);
    let mut plant =
        SimulatedPlant::new(model.clone().into(), &actuators, &runtime.feedforward()[0], &start, 1e-3)
            .unwrap();
    let options =
        RunOptions { log_path: Some(log), view: view.map(ViewServer::live_tap), ..RunOptions::default() };
    let report = runtime.run(&mut NoTracker, &mut plant, options).unwrap();
    (report.timing.compute.p50_ns, report.timing.compute.p99_ns)
}

fn spawn_client(port: u16, seconds: f64) -> Option<Child> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/view_client");
    if !dir.join("node_modules/@foxglove/ws-protocol").is_dir() {
        return None;
    }
    let child = Command::new("node")
        .arg("client.mjs")
        .args([
            "--url",
            &format!("ws://127.0.0.1:{port}"),
            "--topics",
            "all",
            "--seconds",
            &seconds.to_string(),
        ])
        .args(["--min-count", "1000000"])
        .current_dir(dir)
        .stdout(Stdio::null())
        .spawn()
        .ok()?;
    std::thread::sleep(std::time::Duration::from_millis(1500)); // connected and subscribed
    Some(child)
}

fn percentile(sorted: &[u64], q: f64) -> u64 {
    sorted[((sorted.len() - 1) as f64 * q).round() as usize]
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let seconds: f64 = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(3.0);
    let rounds: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(3);
    let model = RobotModel::new(&thesis_spec()).unwrap();
    let samples = (seconds * 1e3) as usize + 1;
    let setpoints =
        (0..samples).map(|k| ThesisTrajectory::Experiment.pose_at(k as f64 * 1e-3).to_array()).collect();
    let experiment = parapose_rt::Experiment {
        model: model.clone().into(),
        setpoints,
        controller: controller_preset("thesis-pi").unwrap(),
    };
    let mut config = RuntimeConfig { realtime: RealtimeRequest::NONE, ..RuntimeConfig::default() };
    config.limits.tracker_degrade_after_s = f64::INFINITY;
    config.limits.tracker_stop_after_s = f64::INFINITY;
    let runtime = Runtime::new(experiment, config).unwrap();
    let dir = std::env::temp_dir().join(format!("parapose-view-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let log = dir.join("run.mcap");
    let server = ViewServer::start(model.clone(), ViewOptions { port: 0, ..ViewOptions::default() }).unwrap();
    let mut rows = Vec::new();
    let mut client_connected = false;
    // Interleaved rounds, so that the machine's load falls on every case alike.
    for _ in 0..rounds {
        let none = run_once(&runtime, &model, None, &log);
        let idle = run_once(&runtime, &model, Some(&server), &log);
        let mut child = spawn_client(server.port(), seconds + 3.0);
        client_connected |= child.is_some() && server.stats().clients > 0;
        let client = run_once(&runtime, &model, Some(&server), &log);
        if let Some(child) = child.as_mut() {
            let _ = child.kill();
            let _ = child.wait();
        }
        rows.push([none, idle, client]);
    }
    let run_dropped = server.stats().dropped;
    // `offer` alone, against the view's thread draining it (200 000 as fast as it goes: most find
    // the ring full, as a view far behind would leave it).
    let mut tap = server.live_tap();
    let item = TelemetryItem::Event(EventRecord {
        kind: EventKind::MissedReply,
        tick: 0,
        time_s: 0.0,
        monotonic_ns: monotonic_now_ns(),
        index: None,
        value: 0.0,
    });
    let mut per_call: Vec<u64> = (0..200_000)
        .map(|_| {
            let start = monotonic_now_ns();
            tap.offer(item);
            monotonic_now_ns() - start
        })
        .collect();
    drop(tap);
    per_call.sort_unstable();
    let clock_floor: Vec<u64> = {
        let mut floor: Vec<u64> = (0..200_000)
            .map(|_| {
                let start = monotonic_now_ns();
                monotonic_now_ns() - start
            })
            .collect();
        floor.sort_unstable();
        vec![percentile(&floor, 0.5), percentile(&floor, 0.99)]
    };
    let stats = server.finish();
    let json_rows: Vec<String> = rows
        .iter()
        .map(|[n, i, c]| {
            format!(
                r#"{{"none_p50_ns":{},"none_p99_ns":{},"idle_p50_ns":{},"idle_p99_ns":{},"client_p50_ns":{},"client_p99_ns":{}}}"#,
                n.0, n.1, i.0, i.1, c.0, c.1
            )
        })
        .collect();
    println!(
        r#"{{"seconds":{seconds},"rounds":[{}],"client_connected":{client_connected},"offer_p50_ns":{},"offer_p99_ns":{},"offer_max_ns":{},"clock_read_p50_ns":{},"clock_read_p99_ns":{},"runs_view_dropped":{},"offer_loop_dropped":{}}}"#,
        json_rows.join(","),
        percentile(&per_call, 0.5),
        percentile(&per_call, 0.99),
        per_call[per_call.len() - 1],
        clock_floor[0],
        clock_floor[1],
        run_dropped,
        stats.dropped - run_dropped
    );
    let _ = std::fs::remove_dir_all(&dir);
}
