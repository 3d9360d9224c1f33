//! What the runtime refuses before any motion, and the log of a loop thread that dies.

use parapose_core::actuator::MotorModel;
use parapose_core::control::controller_preset;
use parapose_core::presets::thesis_spec;
use parapose_core::sim::PlantActuators;
use parapose_core::trajectory::ThesisTrajectory;
use parapose_core::{Pose, RobotModel};
use parapose_rt::time::clock::monotonic_now_ns;
use parapose_rt::{
    ActuatorCommand, ActuatorIo, ActuatorState, Experiment, IoFault, NoTracker, RealtimeRequest, RunOptions,
    Runtime, RuntimeConfig, RuntimeError, SafetyLimits, SimulatedPlant,
};

fn experiment(samples: usize) -> Experiment {
    let model = RobotModel::new(&thesis_spec()).unwrap();
    let setpoints =
        (0..samples).map(|k| ThesisTrajectory::Experiment.pose_at(k as f64 * 1e-3).to_array()).collect();
    Experiment { model: model.into(), setpoints, controller: controller_preset("thesis-pi").unwrap() }
}

fn config() -> RuntimeConfig {
    RuntimeConfig { realtime: RealtimeRequest::NONE, ..RuntimeConfig::default() }
}

#[test]
fn an_infeasible_trajectory_is_refused_naming_the_sample() {
    let mut bad = experiment(100);
    bad.setpoints[40][2] += 0.5; // 500 mm up: out of reach
    match Runtime::new(bad, config()).unwrap_err() {
        RuntimeError::InfeasibleSetpoint { sample, .. } => assert_eq!(sample, 40),
        other => panic!("{other}"),
    }
    assert!(matches!(
        Runtime::new(experiment(1), config()),
        Err(RuntimeError::TrajectoryTooShort { samples: 1 })
    ));
}

#[test]
fn settings_are_checked_naming_the_field() {
    let cases: [(RuntimeConfig, &str); 7] = [
        (RuntimeConfig { period_s: 0.0, ..config() }, "period_s"),
        (RuntimeConfig { exchange_timeout_s: 2e-3, ..config() }, "exchange_timeout_s"),
        (RuntimeConfig { telemetry_capacity: 1, ..config() }, "telemetry_capacity"),
        (RuntimeConfig { wake_spin_s: 1e-3, ..config() }, "wake_spin_s"),
        (RuntimeConfig { wake_spin_s: -1e-6, ..config() }, "wake_spin_s"),
        (RuntimeConfig { wake_spin_s: f64::NAN, ..config() }, "wake_spin_s"),
        (
            RuntimeConfig {
                limits: SafetyLimits { hold_s: f64::NAN, ..SafetyLimits::default() },
                ..config()
            },
            "hold_s",
        ),
    ];
    for (config, field) in cases {
        let message = Runtime::new(experiment(10), config).unwrap_err().to_string();
        assert!(message.contains(field), "{message}");
    }
}

/// A driver that answers from its `answer_from`-th state query on (`None`: never), and one that
/// panics at its 50th exchange.
struct Broken {
    inner: SimulatedPlant,
    exchanges: usize,
    panic_at: Option<usize>,
    answer_from: Option<usize>,
    state_queries: usize,
}

impl ActuatorIo for Broken {
    fn read_state(&mut self, timeout_ns: u64) -> Result<ActuatorState, IoFault> {
        self.state_queries += 1;
        if self.answer_from.is_some_and(|n| self.state_queries >= n) {
            self.inner.read_state(timeout_ns)
        } else {
            Err(IoFault::Timeout)
        }
    }
    fn exchange(&mut self, command: &ActuatorCommand, timeout_ns: u64) -> Result<ActuatorState, IoFault> {
        self.exchanges += 1;
        if self.panic_at == Some(self.exchanges) {
            panic!("driver bug");
        }
        self.inner.exchange(command, timeout_ns)
    }
}

fn broken(answer_from: Option<usize>, panic_at: Option<usize>, runtime: &Runtime) -> Broken {
    let model = runtime.experiment().model.clone();
    let start = Pose::from_array(runtime.experiment().setpoints[0]);
    let actuators = PlantActuators::spread(MotorModel::nominal_linear(), 0.0, 1);
    let inner = SimulatedPlant::new(model, &actuators, &runtime.feedforward()[0], &start, 1e-3).unwrap();
    Broken { inner, exchanges: 0, panic_at, answer_from, state_queries: 0 }
}

#[test]
fn silent_actuators_are_refused_before_the_log_is_created() {
    let runtime = Runtime::new(experiment(100), config()).unwrap();
    let mut io = broken(None, None, &runtime);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("never.mcap");
    let options = RunOptions { log_path: Some(&path), initial_state_wait_s: 0.05, ..RunOptions::default() };
    let asked_ns = monotonic_now_ns();
    let error = runtime.run(&mut NoTracker, &mut io, options).unwrap_err();
    let waited_s = monotonic_now_ns().saturating_sub(asked_ns) as f64 * 1e-9;
    assert!(matches!(error, RuntimeError::NoInitialState(IoFault::Timeout)), "{error}");
    assert!(error.to_string().contains("initial_state_wait_s"), "{error}");
    assert!(waited_s >= 0.05, "asked again for the wait ({waited_s} s)");
    assert!(io.state_queries >= 2, "{}", io.state_queries);
    assert!(!path.exists());
    assert_eq!(io.exchanges, 0, "nothing was commanded");
    // Without a wait: one query.
    let mut io = broken(None, None, &runtime);
    let options = RunOptions { initial_state_wait_s: 0.0, ..RunOptions::default() };
    assert!(runtime.run(&mut NoTracker, &mut io, options).is_err());
    assert_eq!(io.state_queries, 1);
    let options = RunOptions { initial_state_wait_s: f64::NAN, ..RunOptions::default() };
    let message = runtime.run(&mut NoTracker, &mut io, options).unwrap_err().to_string();
    assert!(message.contains("initial_state_wait_s"), "{message}");
}

#[test]
fn a_robot_that_answers_on_the_third_query_is_waited_for() {
    let runtime = Runtime::new(experiment(50), config()).unwrap();
    let mut io = broken(Some(3), None, &runtime);
    let report = runtime.run(&mut NoTracker, &mut io, RunOptions::default()).unwrap();
    assert_eq!(io.state_queries, 3);
    assert_eq!(report.stop.code, parapose_rt::StopCode::Finished, "{}", report.stop);
}

#[test]
fn a_dying_loop_thread_still_leaves_a_readable_log_ending_in_aborted() {
    let limits = SafetyLimits {
        tracker_degrade_after_s: f64::INFINITY,
        tracker_stop_after_s: f64::INFINITY,
        ..SafetyLimits::default()
    };
    let runtime = Runtime::new(experiment(1000), RuntimeConfig { limits, ..config() }).unwrap();
    let mut io = broken(Some(1), Some(50), &runtime);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("aborted.mcap");
    let options = RunOptions { log_path: Some(&path), ..RunOptions::default() };
    let error = runtime.run(&mut NoTracker, &mut io, options).unwrap_err();
    assert!(matches!(error, RuntimeError::LoopThread(_)), "{error}");
    let bytes = std::fs::read(&path).unwrap();
    assert!(mcap::Summary::read(&bytes).unwrap().is_some(), "finalised");
    let last = mcap::MessageStream::new(&bytes).unwrap().map(|m| m.unwrap()).last().unwrap();
    assert_eq!(last.channel.topic, "/stop");
    let stop: serde_json::Value = serde_json::from_slice(&last.data).unwrap();
    assert_eq!(stop["name"], "aborted");
    assert_eq!(stop["code"], 99);
}
