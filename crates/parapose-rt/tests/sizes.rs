//! `Runtime::new` refuses, with a typed error naming the setting, every value that would size a
//! buffer or a loop beyond the core's ranges (`parapose_core::ranges`) — never an abort.

use parapose_core::control::controller_preset;
use parapose_core::presets::thesis_spec;
use parapose_core::trajectory::ThesisTrajectory;
use parapose_core::RobotModel;
use parapose_rt::{
    EstimatorConfig, Experiment, RealtimeRequest, Runtime, RuntimeConfig, RuntimeError, SafetyLimits,
};

fn experiment() -> Experiment {
    let model = RobotModel::new(&thesis_spec()).unwrap();
    let setpoints =
        (0..10).map(|k| ThesisTrajectory::Experiment.pose_at(k as f64 * 1e-3).to_array()).collect();
    Experiment { model: model.into(), setpoints, controller: controller_preset("thesis-pi").unwrap() }
}

fn config() -> RuntimeConfig {
    RuntimeConfig { realtime: RealtimeRequest::NONE, ..RuntimeConfig::default() }
}

fn estimator(tracker_interval_s: f64, tracker_latency_s: f64) -> EstimatorConfig {
    EstimatorConfig { tracker_interval_s, tracker_latency_s, ..EstimatorConfig::default() }
}

fn limits(hold_s: f64, ramp_s: f64) -> SafetyLimits {
    SafetyLimits { hold_s, ramp_s, ..SafetyLimits::default() }
}

#[test]
fn absurd_sizes_are_refused_naming_the_setting() {
    let cases = [
        (RuntimeConfig { period_s: 1e-12, exchange_timeout_s: 1e-13, ..config() }, "period_s"),
        (RuntimeConfig { period_s: 2.0, ..config() }, "period_s"),
        (RuntimeConfig { estimator: estimator(1e-12, 0.035), ..config() }, "estimator.tracker_interval_s"),
        (RuntimeConfig { estimator: estimator(1.0 / 29.0, 1e15), ..config() }, "estimator.tracker_latency_s"),
        (RuntimeConfig { telemetry_capacity: usize::MAX, ..config() }, "telemetry_capacity"),
        (RuntimeConfig { limits: limits(1e9, 0.1), ..config() }, "limits.hold_s"),
        (RuntimeConfig { limits: limits(0.1, 1e9), ..config() }, "limits.ramp_s"),
    ];
    for (config, field) in cases {
        match Runtime::new(experiment(), config) {
            Err(error @ RuntimeError::InvalidSetting { .. }) => {
                assert!(error.to_string().contains(&format!("`{field}`")), "{error}")
            }
            Err(other) => panic!("{field}: {other}"),
            Ok(_) => panic!("{field}: accepted"),
        }
    }
}

#[test]
fn the_ranges_bounds_are_accepted() {
    let fast = RuntimeConfig { period_s: 0.00005, exchange_timeout_s: 0.00004, ..config() };
    Runtime::new(experiment(), fast).unwrap();
    let slow = RuntimeConfig { estimator: estimator(1.0, 10.0), limits: limits(10.0, 10.0), ..config() };
    Runtime::new(experiment(), slow).unwrap();
}
