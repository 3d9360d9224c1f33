//! Every new tracker sample the loop reads is in the log, once, on `/tracker/pose` (calibration
//! pairs them with the logged angles); the run's metadata names the structure and the latency.

use parapose_core::actuator::MotorModel;
use parapose_core::control::controller_preset;
use parapose_core::control::structure::ControlStructure;
use parapose_core::presets::thesis_spec;
use parapose_core::sim::PlantActuators;
use parapose_core::RobotModel;
use parapose_rt::{
    time::clock::monotonic_now_ns, Experiment, RealtimeRequest, RunOptions, Runtime, RuntimeConfig,
    SimulatedPlant, StopCode, TrackerSample, TrackerSource, TrajectoryClock,
};

/// A tracker that publishes a new sample every `every` reads (the loop reads once per tick),
/// with a capture time on every other one, and a NaN pose from the `nan_at`-th read on.
struct ScriptedTracker {
    pose: [f64; 6],
    every: u64,
    nan_at: u64,
    reads: u64,
    latest: Option<TrackerSample>,
    published: Vec<TrackerSample>,
}

impl TrackerSource for ScriptedTracker {
    fn latest(&mut self) -> Option<TrackerSample> {
        let read = self.reads;
        self.reads += 1;
        if read.is_multiple_of(self.every) {
            let sequence = read / self.every + 1;
            let mut pose = self.pose;
            pose[0] += 1e-6 * sequence as f64;
            if read >= self.nan_at {
                pose[1] = f64::NAN;
            }
            let capture_ns = sequence.is_multiple_of(2).then_some(7_000_000 * sequence);
            let sample = TrackerSample { pose, arrival_ns: monotonic_now_ns(), sequence, capture_ns };
            self.published.push(sample);
            self.latest = Some(sample);
        }
        self.latest
    }
}

#[test]
fn every_tracker_sample_read_is_logged_once_with_its_verdict() {
    let model = RobotModel::new(&thesis_spec()).unwrap();
    let home = model.home().to_array();
    let experiment = Experiment {
        model: model.clone().into(),
        setpoints: vec![home; 301],
        controller: controller_preset("thesis-pi").unwrap(),
    };
    let config = RuntimeConfig {
        realtime: RealtimeRequest::NONE,
        trajectory_clock: TrajectoryClock::Ticks,
        structure: ControlStructure::TrackerPose,
        ..RuntimeConfig::default()
    };
    let runtime = Runtime::new(experiment, config).unwrap();
    let actuators = PlantActuators::spread(MotorModel::nominal_nonlinear(), 0.0, 1);
    let mut plant =
        SimulatedPlant::new(model.clone().into(), &actuators, &runtime.feedforward()[0], &model.home(), 1e-3)
            .unwrap();
    let mut tracker =
        ScriptedTracker { pose: home, every: 10, nan_at: 150, reads: 0, latest: None, published: Vec::new() };
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("tracker.mcap");
    let options = RunOptions { log_path: Some(&path), ..RunOptions::default() };
    let report = runtime.run(&mut tracker, &mut plant, options).unwrap();
    // The NaN sample (the 16th, read at tick 150) stops the run there.
    assert_eq!((report.stop.code, report.stop.tick), (StopCode::TrackerNonFinite, 150), "{}", report.stop);
    assert_eq!(tracker.published.len(), 16);

    let bytes = std::fs::read(&path).unwrap();
    let logged: Vec<serde_json::Value> = mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(|m| m.unwrap())
        .filter(|m| m.channel.topic == "/tracker/pose")
        .inspect(|m| assert_eq!(m.channel.schema.as_ref().unwrap().name, "parapose.TrackerSample"))
        .map(|m| serde_json::from_slice(&m.data).unwrap())
        .collect();
    assert_eq!(logged.len(), tracker.published.len(), "one message per sample");
    for (i, (message, sample)) in logged.iter().zip(&tracker.published).enumerate() {
        let mut keys: Vec<&str> = message.as_object().unwrap().keys().map(String::as_str).collect();
        keys.sort_unstable();
        assert_eq!(keys, ["accepted", "arrival_ns", "capture_ns", "pose", "sequence", "tick"]);
        assert_eq!(message["tick"], 10 * i as u64);
        assert_eq!(message["sequence"], sample.sequence);
        assert_eq!(message["arrival_ns"], sample.arrival_ns);
        match sample.capture_ns {
            Some(capture_ns) => assert_eq!(message["capture_ns"], capture_ns),
            None => assert!(message["capture_ns"].is_null()),
        }
        let last = i + 1 == logged.len();
        assert_eq!(message["accepted"], !last, "only the NaN sample is rejected");
        let pose = message["pose"].as_array().unwrap();
        assert_eq!(pose.len(), 6);
        for (axis, value) in pose.iter().enumerate() {
            match value.as_f64() {
                // The log writes the shortest exact decimal; serde_json's default parser may miss
                // the last bit.
                Some(value) => assert!((value - sample.pose[axis]).abs() <= 1e-15 * value.abs(), "{message}"),
                None => assert!(last && axis == 1 && sample.pose[axis].is_nan(), "{message}"),
            }
        }
    }

    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    let index = summary.metadata_indexes.iter().find(|m| m.name == "parapose.run").unwrap();
    let metadata = mcap::read::metadata(&bytes, index).unwrap().metadata;
    assert_eq!(metadata["structure"], "tracker_pose");
    assert_eq!(metadata["tracker_latency_s"].parse::<f64>().unwrap(), 0.035);
}
