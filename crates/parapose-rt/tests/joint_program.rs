//! A joint program (`Runtime::joints`): joint setpoints played open loop to the actuators, with
//! the supervisor, the controlled stop and the report of a pose run; refused before motion when a
//! setpoint is beyond a joint limit or disassembles the platform.

use parapose_core::actuator::MotorModel;
use parapose_core::kinematics::{inverse_kinematics, FkStatus};
use parapose_core::presets::thesis_spec;
use parapose_core::sim::PlantActuators;
use parapose_core::RobotModel;
use parapose_rt::{
    CommandMode, JointSetpointFault, NoTracker, Program, RealtimeRequest, RunOptions, Runtime, RuntimeConfig,
    RuntimeError, SimulatedPlant, StopCode, TrajectoryClock,
};

fn model() -> RobotModel {
    RobotModel::new(&thesis_spec()).unwrap()
}

fn home_angles(model: &RobotModel) -> [f64; 6] {
    inverse_kinematics(model, &model.home()).angles_rad
}

/// `samples` ticks at 1 kHz: the home angles, joint `joint` plus `amplitude_rad · sin(2π t)`.
fn sine_on(model: &RobotModel, joint: usize, amplitude_rad: f64, samples: usize) -> Vec<[f64; 6]> {
    let home = home_angles(model);
    (0..samples)
        .map(|k| {
            let mut angles = home;
            angles[joint] += amplitude_rad * (std::f64::consts::TAU * k as f64 * 1e-3).sin();
            angles
        })
        .collect()
}

fn config(mode: CommandMode) -> RuntimeConfig {
    // The simulated plant advances one period an exchange: the program on the ticks run.
    let (realtime, trajectory_clock) = (RealtimeRequest::NONE, TrajectoryClock::Ticks);
    RuntimeConfig { mode, realtime, trajectory_clock, ..RuntimeConfig::default() }
}

#[test]
fn a_joint_program_runs_to_its_end_through_the_supervisor() {
    let model = model();
    for mode in [CommandMode::Setpoint, CommandMode::Voltage] {
        let setpoints = sine_on(&model, 2, 0.05, 1001);
        let runtime = Runtime::joints(model.clone().into(), setpoints.clone(), config(mode)).unwrap();
        assert_eq!(runtime.program(), Program::Joints);
        assert_eq!(runtime.feedforward(), setpoints.as_slice(), "the setpoints are played as given");
        assert!((runtime.experiment().setpoints[0][2] - model.home().position_m[2]).abs() < 1e-9);
        let actuators = PlantActuators::spread(MotorModel::nominal_nonlinear(), 0.03, 5);
        let start = model.home();
        let mut plant =
            SimulatedPlant::new(model.clone().into(), &actuators, &setpoints[0], &start, 1e-3).unwrap();
        let report = runtime.run(&mut NoTracker, &mut plant, RunOptions::default()).unwrap();
        assert_eq!(report.stop.code, StopCode::Finished, "{mode:?}: {}", report.stop);
        assert_eq!(report.ticks_run, 1001);
        assert_eq!(report.tracker_samples_used, 0, "no tracker in a joint program");
        assert_eq!(report.angle_only_ticks, 0, "angle-only feedback counts pose runs' degradations");
        // The plant followed joint 3's sine (a lag of a few ms at 1 Hz) and held the others.
        let angles = plant.true_angles();
        let home = home_angles(&model);
        for joint in [0, 1, 3, 4, 5] {
            assert!((angles[joint] - home[joint]).abs() < 2e-3, "{mode:?}: joint {joint} moved");
        }
        assert!(report.peak_setpoint_rate.value > 0.25, "{:?}", report.peak_setpoint_rate);
        assert!(report.final_estimate.iter().all(|v| v.is_finite()));
    }
}

#[test]
fn a_setpoint_beyond_a_joint_limit_is_refused_naming_sample_and_joint() {
    let model = model();
    let mut setpoints = sine_on(&model, 0, 0.05, 200);
    let limits = model.legs()[4].joint_limits_rad;
    setpoints[120][4] = limits[1] + 0.01;
    match Runtime::joints(model.into(), setpoints, config(CommandMode::Setpoint)).unwrap_err() {
        error @ RuntimeError::InfeasibleJointSetpoint {
            sample: 120,
            fault: JointSetpointFault::BeyondLimit { joint: 4, .. },
            ..
        } => {
            let message = error.to_string();
            assert!(message.contains("joint setpoint 120") && message.contains("joint 5"), "{message}");
        }
        other => panic!("{other}"),
    }
}

#[test]
fn a_setpoint_that_disassembles_the_platform_is_refused() {
    let model = model();
    // One joint far from its neighbours while the others hold: no platform pose closes the chain.
    let mut setpoints = sine_on(&model, 0, 0.0, 50);
    let limits = model.legs()[0].joint_limits_rad;
    for angles in &mut setpoints[30..] {
        angles[0] = limits[1];
    }
    match Runtime::joints(model.into(), setpoints, config(CommandMode::Setpoint)).unwrap_err() {
        RuntimeError::InfeasibleJointSetpoint {
            sample,
            fault: JointSetpointFault::Disassembled { status },
            ..
        } => {
            assert_eq!(sample, 30);
            assert_ne!(status, FkStatus::Converged);
        }
        other => panic!("{other}"),
    }
}

#[test]
fn a_joint_program_too_short_or_with_a_bad_setting_is_refused() {
    let model = model();
    assert!(matches!(
        Runtime::joints(model.clone().into(), sine_on(&model, 0, 0.0, 1), config(CommandMode::Setpoint)),
        Err(RuntimeError::TrajectoryTooShort { samples: 1 })
    ));
    let bad = RuntimeConfig { period_s: 0.0, ..config(CommandMode::Setpoint) };
    let message =
        Runtime::joints(model.clone().into(), sine_on(&model, 0, 0.0, 10), bad).unwrap_err().to_string();
    assert!(message.contains("period_s"), "{message}");
}

#[test]
fn a_device_fault_during_a_joint_program_is_a_controlled_stop() {
    let model = model();
    let setpoints = sine_on(&model, 1, 0.05, 1001);
    let runtime =
        Runtime::joints(model.clone().into(), setpoints.clone(), config(CommandMode::Setpoint)).unwrap();
    let actuators = PlantActuators::spread(MotorModel::nominal_nonlinear(), 0.03, 5);
    let plant =
        SimulatedPlant::new(model.clone().into(), &actuators, &setpoints[0], &model.home(), 1e-3).unwrap();
    let mut plant = plant.fail_after(300);
    let report = runtime.run(&mut NoTracker, &mut plant, RunOptions::default()).unwrap();
    assert_eq!(report.stop.code, StopCode::ActuatorFault, "{}", report.stop);
    assert_eq!(report.stop.tick, 300, "the supervisor stops at the first failed exchange");
    assert!(report.commands_sent > report.ticks_run, "the controlled stop commanded the hold");
}
