//! Parapose runtime: the fixed-rate control loop of docs/design.md §9 and what it needs around it.
//!
//! - [`control_loop`]: [`Runtime`] ([`Experiment`], [`RuntimeConfig`]) → [`Runtime::run`]
//!   against a [`TrackerSource`] and an [`ActuatorIo`] → [`RunReport`]: one thread on absolute
//!   deadlines, the core's control step (`parapose_core::control::structure`, the simulator's
//!   own: on the angles towards `IK(setpoint − offset)`, or the thesis's on `IK(tracker pose)`)
//!   with this crate's [`Estimator`] (FK of the measured angles, the tracker's offset with its
//!   latency compensated).
//! - [`time`]: the clock and schedule (`clock_nanosleep(TIMER_ABSTIME)`, SCHED_FIFO and mlockall
//!   when the OS grants them), always-on period statistics (fixed histograms, no allocation in
//!   the tick), the host's counters and the overruns explained.
//! - [`safety`]: the [`Supervisor`] ([`SafetyLimits`]): every stop has a [`StopCode`] (stable
//!   number and name) and ends in a [`ControlledStop`]; no NaN or out-of-limit value reaches an
//!   actuator; stop requests ([`StopRequest`]: Ctrl-C, SIGTERM, SIGHUP, a caller's stop) that the
//!   tick reads, one atomic.
//! - [`telemetry`]: fixed-size records through a bounded lock-free SPSC ring; the logger thread
//!   that writes them to one MCAP file per run (Foxglove-readable JSON schemas); the status board.
//! - [`drivers`]: the driver traits and the tracker's latest-sample slot, one file per tracker or
//!   actuator driver; [`SimulatedPlant`]: the digital twin behind `ActuatorIo`, with the twin's
//!   tracker model.
//!
//! - [`view`]: the live view, a Foxglove WebSocket server fed by a second, non-blocking
//!   consumer of the telemetry ([`ViewServer`], [`ViewTap`]; docs/live-view.md).
//!
//! Units SI (m, rad, s, V); times on the loop's clock are CLOCK_MONOTONIC ns.
#![warn(missing_docs)]

pub mod control_loop;
pub mod drivers;
pub mod safety;
pub mod telemetry;
pub mod time;
pub mod view;

pub use control_loop::config::{
    Experiment, JointSetpointFault, Program, RunOptions, RunReport, RuntimeConfig, RuntimeError,
    TrajectoryClock,
};
pub use control_loop::estimator::{Estimator, EstimatorConfig};
pub use control_loop::runtime::Runtime;
pub use drivers::io::{
    ActuatorCommand, ActuatorIo, ActuatorState, CommandMode, IoFault, LatestSample, NoTracker, SlotTracker,
    TrackerSample, TrackerSource, STATE_FLAG_AT_LIMIT, STATE_FLAG_FAULT, STATE_FLAG_STOPPED,
};
pub use drivers::sim_plant::{SimulatedPlant, SimulatedPlantError};
pub use safety::feedback::FeedbackMode;
pub use safety::motion::{MotionLimit, MotionLimits, MotionPeak};
pub use safety::signal::{install_stop_signals, stop_code_of_signal, StopRequest};
pub use safety::stop::{StopCode, StopReason};
pub use safety::supervisor::{ControlledStop, SafetyLimits, Supervisor};
pub use telemetry::logger::{
    start_logger, start_logger_with_scene, LogError, LogSummary, LoggerOptions, McapLogger,
};
pub use telemetry::records::{TelemetryItem, TrackerRecord};
pub use telemetry::status::{RunStatus, StatusSnapshot};
pub use time::overruns::{OverrunCause, OverrunRecord, OverrunSummary};
pub use time::schedule::{FixedRate, Grant, RealtimeOutcome, RealtimeRequest};
pub use time::timing::{TimingStats, TimingSummary};
pub use view::{ViewError, ViewOptions, ViewServer, ViewStats, ViewTap};
