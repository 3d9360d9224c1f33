//! The runtime runs the simulator's cascade: against the simulated plant, with angle-only
//! feedback (no tracker) and the trajectory on ticks, it sends the actuators exactly the joint
//! setpoints (setpoint mode) or the servo voltages (voltage mode) that `parapose_core::sim`
//! computes for the same setup with ideal feedback — to the FK's round-off.

use parapose_core::actuator::MotorModel;
use parapose_core::control::controller_preset;
use parapose_core::presets::thesis_spec;
use parapose_core::sim::{simulate, PlantActuators, SimConfig, SimSetup};
use parapose_core::trajectory::ThesisTrajectory;
use parapose_core::{Pose, RobotModel, LEG_COUNT};
use parapose_rt::{
    ActuatorCommand, ActuatorIo, ActuatorState, CommandMode, Experiment, IoFault, NoTracker, RealtimeRequest,
    RunOptions, Runtime, RuntimeConfig, SafetyLimits, SimulatedPlant, StopCode, TrajectoryClock,
};

struct Recording {
    inner: SimulatedPlant,
    commands: Vec<ActuatorCommand>,
}

impl ActuatorIo for Recording {
    fn read_state(&mut self, timeout_ns: u64) -> Result<ActuatorState, IoFault> {
        self.inner.read_state(timeout_ns)
    }
    fn exchange(&mut self, command: &ActuatorCommand, timeout_ns: u64) -> Result<ActuatorState, IoFault> {
        self.commands.push(*command);
        self.inner.exchange(command, timeout_ns)
    }
}

#[test]
fn commands_match_the_simulator() {
    let model = RobotModel::new(&thesis_spec()).unwrap();
    let samples = 601;
    let setpoints: Vec<[f64; 6]> =
        (0..samples).map(|k| ThesisTrajectory::Experiment.pose_at(k as f64 * 1e-3).to_array()).collect();
    let actuators = PlantActuators::spread(MotorModel::nominal_nonlinear(), 0.03, 9);
    for (controller, mode) in [("thesis-pi", CommandMode::Setpoint), ("thesis-pid", CommandMode::Voltage)] {
        let spec = controller_preset(controller).unwrap();
        let setup = SimSetup {
            plant: model.clone(),
            model: model.clone(),
            setpoints: setpoints.clone(),
            controller: spec,
            actuators,
            config: SimConfig::default(),
        };
        let (summary, signals) = simulate(setup).unwrap();
        assert!(summary.status.is_completed());

        let limits = SafetyLimits {
            tracker_degrade_after_s: f64::INFINITY,
            tracker_stop_after_s: f64::INFINITY,
            ..SafetyLimits::default()
        };
        let config = RuntimeConfig {
            mode,
            limits,
            realtime: RealtimeRequest::NONE,
            trajectory_clock: TrajectoryClock::Ticks,
            ..RuntimeConfig::default()
        };
        let experiment = Experiment { model: model.clone(), setpoints: setpoints.clone(), controller: spec };
        let runtime = Runtime::new(experiment, config).unwrap();
        let start = Pose::from_array(setpoints[0]);
        let plant =
            SimulatedPlant::new(model.clone(), &actuators, &runtime.feedforward()[0], &start, 1e-3).unwrap();
        let mut io = Recording { inner: plant, commands: Vec::with_capacity(2000) };
        let report = runtime.run(&mut NoTracker, &mut io, RunOptions::default()).unwrap();
        assert_eq!(report.stop.code, StopCode::Finished, "{}", report.stop);

        let expected = match mode {
            CommandMode::Setpoint => &signals.joint_setpoints_rad,
            CommandMode::Voltage => &signals.voltages_v,
        };
        // Sample k's command steps the plant from t_k; the simulator's last sample is not stepped.
        let mut worst: f64 = 0.0;
        for (command, want) in io.commands.iter().zip(expected).take(samples - 1) {
            for (sent, want) in command.values.iter().zip(want) {
                worst = worst.max((sent - want).abs());
            }
        }
        let tolerance = if mode == CommandMode::Setpoint { 1e-9 } else { 1e-6 };
        assert!(worst < tolerance, "{controller} {mode:?}: worst difference {worst:e}");
        // And the controller did something: the corrections are far above the tolerance.
        let largest_correction = (0..samples - 1)
            .map(|k| {
                (0..LEG_COUNT)
                    .map(|j| (signals.joint_setpoints_rad[k][j] - runtime.feedforward()[k][j]).abs())
                    .fold(0.0, f64::max)
            })
            .fold(0.0, f64::max);
        assert!(largest_correction > 1e-5, "{controller}: {largest_correction}");
    }
}
