//! The runtime runs the simulator's two control structures: against the simulated plant with the
//! trajectory on ticks,
//! - with angle-only feedback (no tracker), in either structure, it sends the actuators exactly
//!   the joint setpoints (setpoint mode) or the servo voltages (voltage mode) that
//!   `parapose_core::sim` computes for the same setup with ideal feedback — to the FK's round-off;
//! - `TrackerPose` on the simulated tracker sends exactly the commands of the simulator without
//!   estimator on the same tracker model (same seed);
//! - `Cascade` on the simulated tracker moves the plant as the simulator with the same estimator
//!   does, to 0.02 mm (14 µm measured): the runtime places a tracker sample at the tick that read
//!   it minus the latency, the simulator at its exact capture instant, up to one period earlier —
//!   at this trajectory's 10 mm/s up to 10 µm on a residual, which the offset's mean carries into
//!   the joint targets.

use parapose_core::actuator::MotorModel;
use parapose_core::control::structure::ControlStructure;
use parapose_core::control::{controller_preset, model_based_preset};
use parapose_core::estimator::EstimatorSpec;
use parapose_core::presets::thesis_spec;
use parapose_core::sim::{simulate, PlantActuators, PoseFeedback, SimConfig, SimSetup, TrackerParams};
use parapose_core::trajectory::ThesisTrajectory;
use parapose_core::{Pose, RobotModel, LEG_COUNT};
use parapose_rt::{
    ActuatorCommand, ActuatorIo, ActuatorState, CommandMode, Experiment, IoFault, NoTracker, RealtimeRequest,
    RunOptions, Runtime, RuntimeConfig, SafetyLimits, SimulatedPlant, StopCode, TrajectoryClock,
};

#[path = "support/sim_plants.rs"]
mod sim_plants;
use sim_plants::{model_and_as_built, TruePoseRecorder};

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

/// On ticks, no realtime, the tracker's age never degrading or stopping (the loop's wall-clock
/// time is not the plant's).
fn ticks_config() -> RuntimeConfig {
    let limits = SafetyLimits {
        tracker_degrade_after_s: f64::INFINITY,
        tracker_stop_after_s: f64::INFINITY,
        ..SafetyLimits::default()
    };
    RuntimeConfig {
        limits,
        realtime: RealtimeRequest::NONE,
        trajectory_clock: TrajectoryClock::Ticks,
        ..RuntimeConfig::default()
    }
}

#[test]
fn commands_match_the_simulator() {
    let model = RobotModel::new(&thesis_spec()).unwrap();
    let samples = 601;
    let setpoints: Vec<[f64; 6]> =
        (0..samples).map(|k| ThesisTrajectory::Experiment.pose_at(k as f64 * 1e-3).to_array()).collect();
    let actuators = PlantActuators::spread(MotorModel::nominal_nonlinear(), 0.03, 9);
    let cases = [
        ("thesis-pi", CommandMode::Setpoint, ControlStructure::TrackerPose),
        ("thesis-pid", CommandMode::Voltage, ControlStructure::TrackerPose),
        ("thesis-pi", CommandMode::Setpoint, ControlStructure::Cascade),
        ("thesis-pid", CommandMode::Voltage, ControlStructure::Cascade),
    ];
    for (controller, mode, structure) in cases {
        let spec = controller_preset(controller).unwrap();
        let setup = SimSetup {
            plant: model.clone().into(),
            model: model.clone().into(),
            setpoints: setpoints.clone(),
            controller: spec,
            actuators,
            config: SimConfig::default(),
        };
        let (summary, signals) = simulate(setup).unwrap();
        assert!(summary.status.is_completed());

        let config = RuntimeConfig { mode, structure, ..ticks_config() };
        let experiment =
            Experiment { model: model.clone().into(), setpoints: setpoints.clone(), controller: spec };
        let runtime = Runtime::new(experiment, config).unwrap();
        let start = Pose::from_array(setpoints[0]);
        let plant =
            SimulatedPlant::new(model.clone().into(), &actuators, &runtime.feedforward()[0], &start, 1e-3)
                .unwrap();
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
        assert!(worst < tolerance, "{controller} {mode:?} {structure:?}: worst difference {worst:e}");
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

/// The thesis-experiment trajectory for `samples` ms with `controller` on the as-built plant and
/// the thesis's tracker (seed 4), in the simulator (with `estimator`) and in the runtime (in
/// `structure`). Returns the simulator's signals and the runtime's recorder and report.
fn simulator_and_runtime_on_the_tracker(
    samples: usize,
    controller: &str,
    estimator: Option<EstimatorSpec>,
    structure: ControlStructure,
) -> (parapose_core::sim::Signals, TruePoseRecorder, parapose_rt::RunReport) {
    let (model, as_built) = model_and_as_built();
    let setpoints: Vec<[f64; 6]> =
        (0..samples).map(|k| ThesisTrajectory::Experiment.pose_at(k as f64 * 1e-3).to_array()).collect();
    let actuators = PlantActuators::spread(MotorModel::nominal_nonlinear(), 0.03, 9);
    let nominal = [MotorModel::nominal_nonlinear(); 6];
    let spec = controller_preset(controller).or_else(|| model_based_preset(controller, nominal)).unwrap();
    let seed = 4;
    let config = SimConfig {
        feedback: PoseFeedback::Tracker(TrackerParams::THESIS),
        estimator,
        seed,
        ..SimConfig::default()
    };
    let setup = SimSetup {
        plant: as_built.clone().into(),
        model: model.clone().into(),
        setpoints: setpoints.clone(),
        controller: spec,
        actuators,
        config,
    };
    let (summary, signals) = simulate(setup).unwrap();
    assert!(summary.status.is_completed(), "{:?}", summary.status);

    let mut config = RuntimeConfig { structure, ..ticks_config() };
    if let Some(spec) = estimator {
        config.estimator.spec = spec;
    }
    let experiment = Experiment { model: model.into(), setpoints, controller: spec };
    let runtime = Runtime::new(experiment, config).unwrap();
    let start = Pose::from_array(runtime.experiment().setpoints[0]);
    let plant =
        SimulatedPlant::new(as_built.into(), &actuators, &runtime.feedforward()[0], &start, 1e-3).unwrap();
    let (plant, mut tracker) = plant.with_tracker(TrackerParams::THESIS, seed).unwrap();
    let mut io = TruePoseRecorder::new(plant, samples + 1000);
    let report = runtime.run(&mut tracker, &mut io, RunOptions::default()).unwrap();
    assert_eq!(report.stop.code, StopCode::Finished, "{}", report.stop);
    (signals, io, report)
}

#[test]
fn the_thesis_structure_on_the_tracker_sends_the_simulators_commands() {
    let samples = 601;
    let (signals, io, report) =
        simulator_and_runtime_on_the_tracker(samples, "thesis-pi", None, ControlStructure::TrackerPose);
    assert!(report.tracker_samples_used > 0);
    let mut worst: f64 = 0.0;
    for (command, want) in io.commands.iter().zip(&signals.joint_setpoints_rad).take(samples - 1) {
        for (sent, want) in command.values.iter().zip(want) {
            worst = worst.max((sent - want).abs());
        }
    }
    assert!(worst < 1e-9, "worst joint setpoint difference {worst:e} rad");
}

#[test]
fn the_cascade_on_the_tracker_moves_the_plant_as_the_simulator_does() {
    let samples = 1201;
    let spec = parapose_core::estimator::preset_estimator("parapose-cascade").unwrap();
    let (signals, io, report) = simulator_and_runtime_on_the_tracker(
        samples,
        "parapose-cascade",
        Some(spec),
        ControlStructure::Cascade,
    );
    assert!(report.tracker_samples_used >= 30, "{report:?}");
    // Exchange i brings the plant to sample i + 1.
    let difference = |i: usize| {
        let (sim, rt) = (&signals.pose_true[i + 1], &io.poses[i]);
        (0..3).map(|a| (sim[a] - rt[a]).powi(2)).sum::<f64>().sqrt()
    };
    let worst = (0..samples - 1).map(difference).fold(0.0, f64::max);
    eprintln!("cascade: worst true position difference to the simulator {worst:e} m");
    assert!(worst < 2e-5, "worst true position difference {worst:e} m");
    let mean = (0..samples - 1).map(difference).sum::<f64>() / (samples - 1) as f64;
    eprintln!("cascade: mean true position difference to the simulator {mean:e} m");
    // Not two runs that ignore the tracker: its offset moves the platform by a millimetre in
    // the estimator's first second (the model's error and the offset's settling), and the
    // runtime reproduces that to the tolerance above.
    let tracking = |i: usize| {
        let (setpoint, rt) = (&signals.pose_setpoint[i + 1], &io.poses[i]);
        (0..3).map(|a| (setpoint[a] - rt[a]).powi(2)).sum::<f64>().sqrt()
    };
    let largest_tracking = (0..samples - 1).map(tracking).fold(0.0, f64::max);
    assert!(largest_tracking > 1e-3, "largest true tracking error {largest_tracking:e} m");
}
