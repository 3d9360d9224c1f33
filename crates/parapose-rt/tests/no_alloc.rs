//! The tick allocates nothing: a run's allocation count does not grow with its number of ticks.
//! (A counting global allocator; its own test binary with one test, so nothing else allocates
//! meanwhile. Without a log there is no logger thread: only the loop thread runs. The live status
//! board is on, as `parapose run` has it.)

use parapose_core::actuator::MotorModel;
use parapose_core::control::controller_preset;
use parapose_core::control::structure::ControlStructure;
use parapose_core::presets::thesis_spec;
use parapose_core::sim::{PlantActuators, TrackerParams};
use parapose_core::trajectory::ThesisTrajectory;
use parapose_core::{Pose, RobotModel};
use parapose_rt::{
    CommandMode, Experiment, Program, RealtimeRequest, RunOptions, RunStatus, Runtime, RuntimeConfig,
    SimulatedPlant, StopCode,
};

#[path = "support/counting_allocator.rs"]
mod counting_allocator;

/// Allocations made by `Runtime::run` for a run of `duration_s` in `mode` and `structure` (a
/// joint program: the trajectory's IK played as joint setpoints).
fn allocations_of_a_run(
    duration_s: f64,
    mode: CommandMode,
    structure: ControlStructure,
    program: Program,
) -> u64 {
    let model = RobotModel::new(&thesis_spec()).unwrap();
    let samples = (duration_s * 1e3).round() as usize + 1;
    let setpoints =
        (0..samples).map(|k| ThesisTrajectory::Experiment.pose_at(k as f64 * 1e-3).to_array()).collect();
    let experiment = Experiment {
        model: model.clone().into(),
        setpoints,
        controller: controller_preset("thesis-pi").unwrap(),
    };
    let config =
        RuntimeConfig { mode, structure, realtime: RealtimeRequest::NONE, ..RuntimeConfig::default() };
    let mut runtime = Runtime::new(experiment, config).unwrap();
    if program == Program::Joints {
        runtime = Runtime::joints(model.clone().into(), runtime.feedforward().to_vec(), config).unwrap();
    }
    let actuators = PlantActuators::spread(MotorModel::nominal_nonlinear(), 0.03, 5);
    let start = Pose::from_array(runtime.experiment().setpoints[0]);
    let plant =
        SimulatedPlant::new(model.into(), &actuators, &runtime.feedforward()[0], &start, 1e-3).unwrap();
    let (mut plant, mut tracker) = plant.with_tracker(TrackerParams::THESIS, 3).unwrap();
    let status = RunStatus::default();
    let options = RunOptions { status: Some(&status), ..RunOptions::default() };
    let before = counting_allocator::allocations();
    let report = runtime.run(&mut tracker, &mut plant, options).unwrap();
    let after = counting_allocator::allocations();
    assert_eq!(report.stop.code, StopCode::Finished, "{}", report.stop);
    assert_eq!(status.snapshot().tick, samples as u64 - 1, "the board saw the last tick");
    after - before
}

#[test]
fn a_run_allocates_the_same_whatever_its_length() {
    // A first run pays for the process's one-time initialisations (the first thread spawn's).
    allocations_of_a_run(0.05, CommandMode::Setpoint, ControlStructure::Cascade, Program::Poses);
    let cases = [
        (CommandMode::Setpoint, ControlStructure::Cascade, Program::Poses),
        (CommandMode::Voltage, ControlStructure::Cascade, Program::Poses),
        (CommandMode::Setpoint, ControlStructure::TrackerPose, Program::Poses),
        (CommandMode::Setpoint, ControlStructure::Cascade, Program::Joints),
        (CommandMode::Voltage, ControlStructure::Cascade, Program::Joints),
    ];
    for (mode, structure, program) in cases {
        let short = allocations_of_a_run(0.1, mode, structure, program);
        let long = allocations_of_a_run(0.4, mode, structure, program);
        assert!(short > 0, "the counter counts (the loop thread itself allocates)");
        let more = long as i64 - short as i64;
        assert_eq!(long, short, "{mode:?} {structure:?} {program:?}: 300 more ticks allocated {more} times");
    }
}
