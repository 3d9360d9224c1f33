//! The supervisor's motion limits (joint setpoint rate and oscillation, derived from the
//! trajectory by default) let every normal run through: `thesis-experiment` with every controller
//! preset, in its structure and command mode, on the as-built plant (whose model error the
//! controllers must correct) with the simulated tracker — a false positive would be a real robot
//! stopping for nothing. Each run prints its peaks beside the limits in force; the peak rate must
//! stay under 3/4 of its limit (`parapose-cascade` steps its servo target by 0.21 rad at
//! tracker samples, of 0.35 rad a tick), the peak oscillation under half of its.
//!
//! The thesis's two PIDs (gains for its simulations, on a measurement without the tracker's
//! 35 ms) are unstable on the tracker's pose: without the motion limits their joints swing to the
//! joint limits within 0.2 s; the motion limits stop them earlier.

use parapose_core::actuator::MotorModel;
use parapose_core::control::structure::ControlStructure;
use parapose_core::control::{controller_preset, model_based_preset};
use parapose_core::estimator::preset_estimator;
use parapose_core::sim::{PlantActuators, TrackerParams};
use parapose_core::trajectory::ThesisTrajectory;
use parapose_rt::{
    CommandMode, EstimatorConfig, Experiment, MotionLimit, RealtimeRequest, RunOptions, RunReport, Runtime,
    RuntimeConfig, SafetyLimits, SimulatedPlant, StopCode, TrajectoryClock,
};

#[path = "support/sim_plants.rs"]
#[allow(dead_code)] // only the plants, not the recorder
mod sim_plants;
use sim_plants::model_and_as_built;

/// `thesis-experiment` for `duration_s` at 1 kHz with `preset` on the as-built plant and the
/// simulated tracker, on ticks, default limits but the motion limits `motion` (the tracker's age
/// unchecked: the loop's wall clock is not the plant's).
fn run_preset(preset: &str, mode: CommandMode, duration_s: f64, motion: MotionLimit) -> RunReport {
    let (model, plant_model) = model_and_as_built();
    let nominal = [MotorModel::nominal_nonlinear(); 6];
    let controller = controller_preset(preset).or_else(|| model_based_preset(preset, nominal)).unwrap();
    let samples = (duration_s * 1e3).round() as usize + 1;
    let setpoints =
        (0..samples).map(|k| ThesisTrajectory::Experiment.pose_at(k as f64 * 1e-3).to_array()).collect();
    let (structure, estimator) = match preset_estimator(preset) {
        Some(spec) => (ControlStructure::Cascade, EstimatorConfig { spec, ..EstimatorConfig::default() }),
        None => (ControlStructure::TrackerPose, EstimatorConfig::default()),
    };
    let limits = SafetyLimits {
        tracker_degrade_after_s: f64::INFINITY,
        tracker_stop_after_s: f64::INFINITY,
        max_setpoint_rate_rad_s: motion,
        max_oscillation_rad: motion,
        ..SafetyLimits::default()
    };
    let config = RuntimeConfig {
        mode,
        limits,
        estimator,
        structure,
        realtime: RealtimeRequest::NONE,
        trajectory_clock: TrajectoryClock::Ticks,
        ..RuntimeConfig::default()
    };
    let runtime = Runtime::new(Experiment { model: model.into(), setpoints, controller }, config).unwrap();
    let actuators = PlantActuators::spread(MotorModel::nominal_nonlinear(), 0.03, 2);
    let start = parapose_core::Pose::from_array(runtime.experiment().setpoints[0]);
    let plant =
        SimulatedPlant::new(plant_model.into(), &actuators, &runtime.feedforward()[0], &start, 1e-3).unwrap();
    let (mut plant, mut tracker) = plant.with_tracker(TrackerParams::THESIS, 4).unwrap();
    runtime.run(&mut tracker, &mut plant, RunOptions::default()).unwrap()
}

#[test]
fn every_preset_runs_the_experiment_to_its_end_well_inside_the_motion_limits() {
    let cases = [
        ("open-loop", CommandMode::Setpoint),
        ("thesis-pi", CommandMode::Setpoint),
        ("thesis-pi", CommandMode::Voltage),
        ("parapose-ff", CommandMode::Voltage),
        ("parapose-cascade", CommandMode::Voltage),
        ("parapose-cascade", CommandMode::Setpoint),
    ];
    for (preset, mode) in cases {
        let report = run_preset(preset, mode, 2.0, MotionLimit::Derived);
        let (rate, oscillation) = (report.peak_setpoint_rate, report.peak_oscillation);
        let limits = report.motion_limits;
        eprintln!(
            "{preset:>16} {mode:?}: peak rate {:.4} rad/s (joint {}) of {:.3}; peak oscillation {:.3e} rad \
             (joint {}) of {:.3e}",
            rate.value,
            rate.joint + 1,
            limits.setpoint_rate_rad_s,
            oscillation.value,
            oscillation.joint + 1,
            limits.oscillation_rad,
        );
        assert_eq!(report.stop.code, StopCode::Finished, "{preset} {mode:?}: {}", report.stop);
        assert!(rate.value < 0.75 * limits.setpoint_rate_rad_s, "{preset} {mode:?}: {rate:?} {limits:?}");
        assert!(oscillation.value < 0.5 * limits.oscillation_rad, "{preset} {mode:?}: {oscillation:?}");
    }
}

#[test]
fn the_thesis_pids_swinging_on_the_tracker_are_stopped_before_the_joint_limits() {
    for preset in ["thesis-pid", "thesis-ga-pid"] {
        let unchecked = run_preset(preset, CommandMode::Voltage, 1.0, MotionLimit::Off);
        assert_eq!(unchecked.stop.code, StopCode::JointLimit, "{preset}: {}", unchecked.stop);
        let checked = run_preset(preset, CommandMode::Voltage, 1.0, MotionLimit::Derived);
        eprintln!("{preset}: {} | {}", unchecked.stop, checked.stop);
        assert!(
            matches!(checked.stop.code, StopCode::JointSetpointRate | StopCode::JointOscillation),
            "{preset}: {}",
            checked.stop
        );
        assert!(checked.stop.index.is_some(), "names the joint");
        assert!(checked.stop.tick < unchecked.stop.tick, "{preset}: {} | {}", checked.stop, unchecked.stop);
    }
}
