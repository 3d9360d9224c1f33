//! What a run is given and what it gives back: the loop's settings ([`RuntimeConfig`], what
//! advances the trajectory: [`TrajectoryClock`]), the [`Experiment`] and what its setpoints are
//! ([`Program`]), the per-run
//! [`RunOptions`], the refusals before motion ([`RuntimeError`]) and the [`RunReport`].

use std::collections::BTreeMap;
use std::path::Path;

use parapose_core::actuator::{ActuatorError, ServoParams};
use parapose_core::control::structure::ControlStructure;
use parapose_core::control::{ControllerSpec, ControllerSpecError};
use parapose_core::kinematics::FkStatus;
use parapose_core::legs::{JointStatus, JointUnit, ParallelRobot};

use crate::control_loop::estimator::EstimatorConfig;
use crate::drivers::io::{CommandMode, IoFault};
use crate::safety::motion::{MotionLimits, MotionPeak};
use crate::safety::signal::StopRequest;
use crate::safety::stop::StopReason;
use crate::safety::supervisor::{SafetyLimits, SafetyLimitsError};
use crate::telemetry::logger::{LogError, LogSummary, LoggerOptions};
use crate::telemetry::status::RunStatus;
use crate::time::overruns::OverrunSummary;
use crate::time::schedule::{RealtimeOutcome, RealtimeRequest};
use crate::time::timing::TimingSummary;

/// What advances the trajectory (and the controller's `dt`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TrajectoryClock {
    /// Tick `k` is the deadline's index: a deadline skipped after an overrun advances the
    /// trajectory with real time, and the controller's `dt` covers it. For real actuators.
    Deadlines,
    /// Tick `k` is the count of ticks run: one period per tick however late. For plants whose
    /// time advances one period per exchange (the [`SimulatedPlant`](crate::SimulatedPlant)),
    /// which then see exactly the simulator's sequence of commands.
    Ticks,
}

/// The loop's settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RuntimeConfig {
    /// Loop period `T`, s (the core's `LOOP_PERIOD_S`: 0.05 ms to 1 s; 1 kHz default). The trajectory has one setpoint per
    /// period.
    pub period_s: f64,
    /// What the commands are.
    pub mode: CommandMode,
    /// Voltage mode: the PD servo the runtime runs (the core's, nominal table 3.1 gains).
    pub servo: ServoParams,
    /// How long an exchange may wait for the reply, s (`> 0` and `< period_s`).
    pub exchange_timeout_s: f64,
    /// The supervisor's limits and the controlled stop.
    pub limits: SafetyLimits,
    /// The estimator.
    pub estimator: EstimatorConfig,
    /// SCHED_FIFO and mlockall for the loop thread.
    pub realtime: RealtimeRequest,
    /// Wake this long before each deadline and spin to it, s (`>= 0` and `< period_s`; 0 = sleep
    /// to the deadline). Absorbs the OS timer's wake-up latency at the cost of up to
    /// `wake_spin_s / period_s` of one CPU ([`FixedRate::with_spin_ns`](crate::time::schedule::FixedRate::with_spin_ns)).
    pub wake_spin_s: f64,
    /// Telemetry ring capacity, items (16 to 2²⁰).
    pub telemetry_capacity: usize,
    /// What advances the trajectory.
    pub trajectory_clock: TrajectoryClock,
    /// What the joint controller closes on.
    pub structure: ControlStructure,
}

impl Default for RuntimeConfig {
    /// 1 kHz, setpoint mode, nominal servo, 0.5 ms exchange timeout, default limits and
    /// estimator, SCHED_FIFO 80 and mlockall requested, no wake-up spin, a ring of 8192 items (~1.6 s of ticks
    /// with their events), the trajectory on deadlines, the [`ControlStructure::Cascade`].
    fn default() -> Self {
        Self {
            period_s: 1e-3,
            mode: CommandMode::Setpoint,
            servo: ServoParams::NOMINAL,
            exchange_timeout_s: 5e-4,
            limits: SafetyLimits::default(),
            estimator: EstimatorConfig::default(),
            realtime: RealtimeRequest::default(),
            wake_spin_s: 0.0,
            telemetry_capacity: 8192,
            trajectory_clock: TrajectoryClock::Deadlines,
            structure: ControlStructure::Cascade,
        }
    }
}

/// What to run: the model robot, the trajectory and the controller.
#[derive(Clone, Debug, PartialEq)]
pub struct Experiment {
    /// The controller's robot (IK, the estimator's FK, the joint limits), of either leg kind:
    /// the joint values of the run are in its joint unit (rad for cranks, m for struts).
    pub model: ParallelRobot,
    /// Setpoint pose at every tick `k = 0 … N` (`t_k = k · T`), m and rad.
    pub setpoints: Vec<[f64; 6]>,
    /// The joint-space controller `C`.
    pub controller: ControllerSpec,
}

/// What a run's setpoints are; the tick dispatches on it once.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Program {
    /// Platform poses through the control step: IK, the tracker, the estimator's offset, the
    /// controller ([`Runtime::new`](crate::Runtime::new)).
    Poses,
    /// Joint setpoints `θ_k`, rad, played open loop ([`Runtime::joints`](crate::Runtime::joints)):
    /// no control step and no tracker; in setpoint mode to the actuators' own servo, in voltage
    /// mode through the runtime's PD servo. The same supervisor (measured angles and their FK,
    /// setpoint limits and rate, missed replies), controlled stop, log and report. The
    /// experiment's pose setpoints are then the FK of `θ_k` (logged as `/setpoint/pose`).
    Joints,
}

/// Why a joint program's setpoint was refused.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum JointSetpointFault {
    /// Outside the model's joint limits (or not finite).
    #[error("joint {} = {} is outside its limits [{}, {}]", joint + 1, shown(*value, *unit), shown(limits[0], *unit), shown(limits[1], *unit))]
    BeyondLimit {
        /// The joint, 0-based.
        joint: usize,
        /// Its setpoint, in `unit`.
        value: f64,
        /// Its limits (a crank's angle range, a strut's stroke), in `unit`.
        limits: [f64; 2],
        /// The model's joint unit.
        unit: JointUnit,
    },
    /// The joint vector assembles no platform pose of the model (its FK from the previous
    /// sample's pose fails): the closed chain would break.
    #[error("assembles no platform pose (forward kinematics: {})", status.name())]
    Disassembled {
        /// Why the FK failed.
        status: FkStatus,
    },
}

/// A joint value as the messages show it: a crank's in degrees, a strut's in mm.
fn shown(value: f64, unit: JointUnit) -> String {
    match unit {
        JointUnit::Rad => format!("{:.3} deg", value.to_degrees()),
        JointUnit::M => format!("{:.3} mm", value * 1e3),
    }
}

/// Why a run was refused before any motion.
#[derive(Debug, thiserror::Error)]
pub enum RuntimeError {
    /// A setting is out of range.
    #[error("runtime setting `{field}` = {value} must be {expected}")]
    InvalidSetting {
        /// The setting.
        field: &'static str,
        /// Its value.
        value: f64,
        /// What it must be.
        expected: &'static str,
    },
    /// A safety limit is out of range.
    #[error(transparent)]
    Limits(#[from] SafetyLimitsError),
    /// The trajectory has fewer than two samples.
    #[error("the trajectory has {samples} samples; it needs at least 2")]
    TrajectoryTooShort {
        /// Samples given.
        samples: usize,
    },
    /// A setpoint the model robot cannot reach within its joint limits.
    #[error("setpoint {sample} (t = {time_s:.3} s) is not feasible: leg {} is {}; change the trajectory", leg + 1, status.name())]
    InfeasibleSetpoint {
        /// The sample.
        sample: usize,
        /// Its time, s.
        time_s: f64,
        /// The leg, 0-based.
        leg: usize,
        /// Its IK status.
        status: JointStatus,
    },
    /// A joint program's setpoint the robot cannot take.
    #[error("joint setpoint {sample} (t = {time_s:.3} s): {fault}; change the program")]
    InfeasibleJointSetpoint {
        /// The sample.
        sample: usize,
        /// Its time, s.
        time_s: f64,
        /// What is wrong with it.
        fault: JointSetpointFault,
    },
    /// The controller configuration is invalid.
    #[error("invalid controller: {0}")]
    Controller(#[from] ControllerSpecError),
    /// The voltage-mode servo is invalid.
    #[error("invalid servo: {0}")]
    Servo(#[from] ActuatorError),
    /// The estimator's settings are out of range.
    #[error("invalid estimator: {0}")]
    Estimator(parapose_core::sim::SimError),
    /// The actuators did not give their initial state within `RunOptions::initial_state_wait_s`.
    #[error("the actuators did not report their initial state ({0}); check that the robot (or its emulator) is running, or wait longer (initial_state_wait_s)")]
    NoInitialState(IoFault),
    /// The log could not be created or finished.
    #[error(transparent)]
    Log(#[from] LogError),
    /// The loop thread could not be started or died.
    #[error("the loop thread failed: {0}")]
    LoopThread(String),
}

/// Per-run options that are not the configuration.
#[derive(Debug)]
pub struct RunOptions<'a> {
    /// Write the MCAP log here.
    pub log_path: Option<&'a Path>,
    /// The logger's settings.
    pub logger: LoggerOptions,
    /// Set to stop in a controlled way, with the request's code (e.g.
    /// [`install_stop_signals`](crate::install_stop_signals)).
    pub stop_request: Option<&'a StopRequest>,
    /// Extra metadata for the log (`parapose.run` record).
    pub metadata: BTreeMap<String, String>,
    /// The live status board the loop stores into at the end of every tick.
    pub status: Option<&'a RunStatus>,
    /// How long to keep asking the actuators for their initial state before the run is refused
    /// with [`RuntimeError::NoInitialState`], s (finite, `>= 0`; 0 = one attempt): a robot or
    /// emulator started just before the run may not answer at once.
    pub initial_state_wait_s: f64,
    /// Follow this stream's setpoints instead of the experiment's (which then give the start
    /// pose, the run's length and the tick count): docs/cooperation.md.
    pub stream: Option<crate::control_loop::setpoint_follow::StreamedSetpoints>,
    /// The live view's tap (`ViewServer::live_tap`): every telemetry item is also offered to it,
    /// never blocking (docs/live-view.md). Only with a log.
    pub view: Option<crate::telemetry::records::TelemetryTap>,
}

impl Default for RunOptions<'_> {
    /// No log, default logger, no stop flag, no metadata, no status board, 1 s for the initial
    /// state, no view.
    fn default() -> Self {
        Self {
            log_path: None,
            logger: LoggerOptions::default(),
            stop_request: None,
            metadata: BTreeMap::new(),
            status: None,
            initial_state_wait_s: 1.0,
            stream: None,
            view: None,
        }
    }
}

/// The outcome of a run.
#[derive(Clone, Debug, PartialEq)]
pub struct RunReport {
    /// Why it stopped.
    pub stop: StopReason,
    /// The loop's timing (running and stopping ticks).
    pub timing: TimingSummary,
    /// What SCHED_FIFO and mlockall gave.
    pub realtime: RealtimeOutcome,
    /// Ticks run before the stop began.
    pub ticks_run: u64,
    /// Ticks run in angle-only feedback.
    pub angle_only_ticks: u64,
    /// Tracker samples the estimator used.
    pub tracker_samples_used: u64,
    /// Commands sent to the actuators (running and stopping).
    pub commands_sent: u64,
    /// Missed replies over the run.
    pub missed_replies: u64,
    /// Telemetry items dropped (ring full).
    pub telemetry_dropped: u64,
    /// The pose estimate at the last running tick, m and rad.
    pub final_estimate: [f64; 6],
    /// The joint setpoints' motion limits in force.
    pub motion_limits: MotionLimits,
    /// The largest joint setpoint rate the supervisor saw, rad/s, and its joint.
    pub peak_setpoint_rate: MotionPeak,
    /// The largest joint setpoint oscillation the supervisor saw, rad RMS, and its joint.
    pub peak_oscillation: MotionPeak,
    /// The overruns above 2 ms, explained (running and stopping ticks).
    pub overruns: OverrunSummary,
    /// The log, when one was written.
    pub log: Option<LogSummary>,
    /// What the setpoint follower counted, in a streamed run.
    pub stream: Option<crate::control_loop::setpoint_follow::FollowCounts>,
    /// A relative streamed run's `T_rel`, last tool pose and target.
    pub relative: Option<crate::control_loop::relative_target::RelativeReport>,
}
