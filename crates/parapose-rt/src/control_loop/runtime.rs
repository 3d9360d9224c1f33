//! [`Runtime`]: a validated experiment (every setpoint's feedforward `θ_ff = IK_model(s_k)`
//! computed, the settings in range), or a validated joint program ([`Runtime::joints`]: every
//! joint setpoint within the joint limits and assembling a platform pose), and [`Runtime::run`],
//! which starts the logger and the loop thread (the tick: `control_loop::tick`) and returns the
//! [`RunReport`] after the controlled stop and the log's finalisation.

#![cfg_attr(not(test), deny(clippy::unwrap_used, clippy::expect_used, clippy::panic))]

use parapose_core::actuator::Servo;
use parapose_core::control::Controller;
use parapose_core::control::ControllerSpec;
use parapose_core::kinematics::FkOptions;
use parapose_core::legs::ParallelRobot;
use parapose_core::ranges::{
    LOOP_PERIOD_S, MAX_RUN_SAMPLES, MAX_TELEMETRY_CAPACITY, STOP_PHASE_S, TRACKER_INTERVAL_S,
    TRACKER_LATENCY_S,
};
use parapose_core::{Pose, LEG_COUNT};

use crate::control_loop::config::{
    Experiment, JointSetpointFault, Program, RunOptions, RunReport, RuntimeConfig, RuntimeError,
};
use crate::control_loop::setpoint_follow::StreamFollow;
use crate::control_loop::tick::{LoopState, Plan};
use crate::drivers::io::{ActuatorIo, ActuatorState, IoFault, TrackerSource};
use crate::safety::motion::MotionLimits;
use crate::telemetry::logger::start_logger_with_scene;
use crate::telemetry::records::telemetry_channel;
use crate::time::clock::{monotonic_now_ns, seconds_to_ns};
use crate::time::host_counters::StealSampler;
use crate::time::schedule::{apply_realtime, release_realtime};

/// Pause between two attempts at the initial state, ns.
const INITIAL_STATE_RETRY_NS: u64 = 10_000_000;

/// The actuators' state, asked again (every [`INITIAL_STATE_RETRY_NS`]) until `wait_ns` has
/// passed since the first attempt; the last fault when they never answered.
fn wait_for_initial_state<A: ActuatorIo>(
    io: &mut A,
    timeout_ns: u64,
    wait_ns: u64,
) -> Result<ActuatorState, IoFault> {
    let first_ns = monotonic_now_ns();
    loop {
        let fault = match io.read_state(timeout_ns) {
            Ok(state) => return Ok(state),
            Err(fault) => fault,
        };
        let elapsed_ns = monotonic_now_ns().saturating_sub(first_ns);
        if elapsed_ns >= wait_ns {
            return Err(fault);
        }
        let pause_ns = INITIAL_STATE_RETRY_NS.min(wait_ns - elapsed_ns);
        std::thread::sleep(std::time::Duration::from_nanos(pause_ns));
    }
}

/// A validated experiment, ready to run: the feedforward `θ_ff = IK_model(setpoint)` of every
/// tick computed, the controller and servo configurations checked.
#[derive(Clone, Debug)]
pub struct Runtime {
    experiment: Experiment,
    program: Program,
    config: RuntimeConfig,
    /// `θ_ff` of every tick (a joint program: its setpoints), rad.
    feedforward: Vec<[f64; LEG_COUNT]>,
    motion_limits: MotionLimits,
}

fn invalid(field: &'static str, value: f64, expected: &'static str) -> RuntimeError {
    RuntimeError::InvalidSetting { field, value, expected }
}

/// The settings' ranges, the limits, the servo and the estimator.
fn check_config(config: &RuntimeConfig) -> Result<(), RuntimeError> {
    let period = config.period_s;
    if !LOOP_PERIOD_S.contains(period) {
        return Err(invalid("period_s", period, LOOP_PERIOD_S.expected));
    }
    let timeout = config.exchange_timeout_s;
    if !(timeout > 0.0 && timeout < period) {
        return Err(invalid("exchange_timeout_s", timeout, "> 0 and < period_s"));
    }
    let spin = config.wake_spin_s;
    if !(spin >= 0.0 && spin < period) {
        return Err(invalid("wake_spin_s", spin, ">= 0 and < period_s"));
    }
    config.estimator.spec.validate().map_err(RuntimeError::Estimator)?;
    let interval = config.estimator.tracker_interval_s;
    if !TRACKER_INTERVAL_S.contains(interval) {
        return Err(invalid("estimator.tracker_interval_s", interval, TRACKER_INTERVAL_S.expected));
    }
    let latency = config.estimator.tracker_latency_s;
    if !TRACKER_LATENCY_S.contains(latency) {
        return Err(invalid("estimator.tracker_latency_s", latency, TRACKER_LATENCY_S.expected));
    }
    let capacity = config.telemetry_capacity;
    if !(16..=MAX_TELEMETRY_CAPACITY).contains(&capacity) {
        return Err(invalid("telemetry_capacity", capacity as f64, "in [16, 1048576] items"));
    }
    for (field, value) in [("limits.hold_s", config.limits.hold_s), ("limits.ramp_s", config.limits.ramp_s)] {
        if !STOP_PHASE_S.contains(value) {
            return Err(invalid(field, value, STOP_PHASE_S.expected));
        }
    }
    config.limits.validate()?;
    Servo::new(config.servo)?;
    Ok(())
}

/// A program's length: 2 samples to `MAX_RUN_SAMPLES`.
fn check_samples(samples: usize) -> Result<(), RuntimeError> {
    if samples < 2 {
        return Err(RuntimeError::TrajectoryTooShort { samples });
    }
    if samples > MAX_RUN_SAMPLES {
        let expected =
            "at most 100000000 setpoints (27.8 h at 1 kHz); shorten the trajectory or lower the rate";
        return Err(invalid("setpoints", samples as f64, expected));
    }
    Ok(())
}

impl Runtime {
    /// Validate `experiment` and `config`: every setpoint reachable within the joint limits, the
    /// controller and servo valid, the settings in range. Nothing moves.
    pub fn new(experiment: Experiment, config: RuntimeConfig) -> Result<Self, RuntimeError> {
        check_config(&config)?;
        Controller::new(&experiment.controller)?;
        check_samples(experiment.setpoints.len())?;
        let mut feedforward = Vec::with_capacity(experiment.setpoints.len());
        for (sample, setpoint) in experiment.setpoints.iter().enumerate() {
            let ik = experiment.model.inverse_kinematics(&Pose::from_array(*setpoint));
            if let Some(leg) = ik.first_not_ok() {
                let time_s = sample as f64 * config.period_s;
                return Err(RuntimeError::InfeasibleSetpoint { sample, time_s, leg, status: ik.status[leg] });
            }
            feedforward.push(ik.joints);
        }
        Ok(Self::validated(experiment, Program::Poses, config, feedforward))
    }

    /// Validate a joint program ([`Program::Joints`]): `setpoints_rad` (one joint vector a tick,
    /// `t_k = k · T`) every one within `model`'s joint limits and assembling a platform pose
    /// (the model's FK, each from the previous sample's pose, the first from the home pose),
    /// the settings in range. The experiment's pose setpoints are those FK poses; its controller
    /// (open loop) never runs. Nothing moves.
    pub fn joints(
        model: ParallelRobot,
        setpoints_rad: Vec<[f64; LEG_COUNT]>,
        config: RuntimeConfig,
    ) -> Result<Self, RuntimeError> {
        check_config(&config)?;
        check_samples(setpoints_rad.len())?;
        let mut poses = Vec::with_capacity(setpoints_rad.len());
        let mut guess = model.home();
        let options = FkOptions::default();
        let (limits, unit) = (model.joint_limits(), model.joint_unit());
        for (sample, angles) in setpoints_rad.iter().enumerate() {
            let time_s = sample as f64 * config.period_s;
            let refuse = |fault| RuntimeError::InfeasibleJointSetpoint { sample, time_s, fault };
            let beyond =
                angles.iter().zip(&limits).position(|(value, [min, max])| !(min..=max).contains(&value));
            if let Some(joint) = beyond {
                return Err(refuse(JointSetpointFault::BeyondLimit {
                    joint,
                    value: angles[joint],
                    limits: limits[joint],
                    unit,
                }));
            }
            let solution = model
                .forward_kinematics_with(angles, &guess, &options)
                .map_err(|failure| refuse(JointSetpointFault::Disassembled { status: failure.status }))?;
            guess = solution.pose;
            poses.push(solution.pose.to_array());
        }
        let experiment = Experiment { model, setpoints: poses, controller: ControllerSpec::OpenLoop };
        Ok(Self::validated(experiment, Program::Joints, config, setpoints_rad))
    }

    /// The validated parts, with the motion limits derived from `feedforward`.
    fn validated(
        experiment: Experiment,
        program: Program,
        config: RuntimeConfig,
        feedforward: Vec<[f64; LEG_COUNT]>,
    ) -> Self {
        let limits = &config.limits;
        let motion_limits = MotionLimits::derive(
            limits.max_setpoint_rate_rad_s,
            limits.max_oscillation_rad,
            limits.oscillation_cutoff_hz,
            limits.oscillation_window_s,
            &feedforward,
            config.period_s,
        );
        Self { experiment, program, config, feedforward, motion_limits }
    }

    /// What the loop thread runs.
    fn plan(&self) -> Plan<'_> {
        Plan {
            config: &self.config,
            experiment: &self.experiment,
            program: self.program,
            feedforward: &self.feedforward,
            motion_limits: self.motion_limits,
        }
    }

    /// The configuration.
    pub fn config(&self) -> &RuntimeConfig {
        &self.config
    }

    /// The experiment.
    pub fn experiment(&self) -> &Experiment {
        &self.experiment
    }

    /// What the setpoints are.
    pub fn program(&self) -> Program {
        self.program
    }

    /// `θ_ff` of every tick (a joint program: its joint setpoints), rad.
    pub fn feedforward(&self) -> &[[f64; LEG_COUNT]] {
        &self.feedforward
    }

    /// The joint setpoints' motion limits in force (the configured ones, or those derived from
    /// `θ_ff`).
    pub fn motion_limits(&self) -> &MotionLimits {
        &self.motion_limits
    }

    /// Run the experiment against `tracker` and `io` on a dedicated loop thread (SCHED_FIFO when
    /// granted), logging to `options.log_path`. Returns after the controlled stop and the log's
    /// finalisation; an `Err` only for what prevents a run (before motion: a log path that cannot
    /// be written among them) or a logger thread that panicked. A log write that fails during the
    /// run is the stop `log_write_failed`, its OS error in the report's [`LogSummary::error`](crate::telemetry::logger::LogSummary::error).
    pub fn run<T: TrackerSource, A: ActuatorIo>(
        &self,
        tracker: &mut T,
        io: &mut A,
        options: RunOptions<'_>,
    ) -> Result<RunReport, RuntimeError> {
        let wait_s = options.initial_state_wait_s;
        if !(wait_s.is_finite() && wait_s >= 0.0) {
            return Err(invalid("initial_state_wait_s", wait_s, "finite and >= 0"));
        }
        if let Some((field, value, expected)) = options.stream.as_ref().and_then(|s| s.limits.invalid()) {
            return Err(invalid(field, value, expected));
        }
        let timeout_ns = seconds_to_ns(self.config.exchange_timeout_s);
        let initial = wait_for_initial_state(io, timeout_ns, seconds_to_ns(wait_s))
            .map_err(RuntimeError::NoInitialState)?;
        let (sender, receiver) = telemetry_channel(self.config.telemetry_capacity);
        let logger = match options.log_path {
            Some(path) => {
                let mut metadata = options.metadata.clone();
                metadata.insert("period_s".into(), self.config.period_s.to_string());
                metadata.insert("mode".into(), self.config.mode.name().into());
                metadata.insert("program".into(), format!("{:?}", self.program).to_lowercase());
                metadata.insert("samples".into(), self.experiment.setpoints.len().to_string());
                metadata.insert("controller".into(), format!("{:?}", self.experiment.controller));
                metadata.insert("structure".into(), self.config.structure.name().into());
                metadata
                    .insert("tracker_latency_s".into(), self.config.estimator.tracker_latency_s.to_string());
                Some(start_logger_with_scene(
                    path,
                    receiver,
                    options.logger,
                    metadata,
                    // The scene draws the crank legs of a 6-RSS robot; a 6-UPS run logs none yet.
                    self.experiment.model.as_rss().cloned(),
                )?)
            }
            None => {
                drop(receiver);
                None
            }
        };
        // Without a logger, no telemetry at all (rather than a ring that fills and counts drops).
        let mut sender = logger.is_some().then_some(sender);
        if let (Some(sender), Some(view)) = (&mut sender, options.view) {
            sender.attach_view(view);
        }
        // The machine's steal time, sampled off the loop thread for the overruns' accounting.
        let steal_sampler = StealSampler::spawn();
        let steal = steal_sampler.as_ref().map(StealSampler::clock).unwrap_or_default();
        let mut state =
            LoopState::new(self.plan(), &initial, sender, options.stop_request, options.status, steal)?;
        let start_pose = self.experiment.setpoints.first().copied().unwrap_or([0.0; 6]);
        state.stream =
            options.stream.map(|stream| StreamFollow::new(stream, self.config.period_s, start_pose));
        let outcome = std::thread::scope(|scope| {
            std::thread::Builder::new()
                .name("parapose-loop".into())
                .spawn_scoped(scope, || {
                    let realtime = apply_realtime(&self.config.realtime);
                    let report = state.run(tracker, io, realtime);
                    release_realtime(&realtime);
                    report
                })
                .map_err(|e| RuntimeError::LoopThread(e.to_string()))?
                .join()
                .map_err(|_| RuntimeError::LoopThread("the loop thread panicked".into()))
        });
        // The sender is dropped with `state`; the logger then finalises even if the loop died.
        drop(state);
        drop(steal_sampler);
        let log = match logger {
            Some(logger) => Some(logger.finish()?),
            None => None,
        };
        let mut report = outcome?;
        report.log = log;
        Ok(report)
    }
}
