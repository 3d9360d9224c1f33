//! Parapose runtime: the fixed-rate control loop of DESIGN.md §9 and what it needs around it.
//!
//! - [`Runtime`] ([`Experiment`], [`RuntimeConfig`]) → [`Runtime::run`] against a
//!   [`TrackerSource`] and an [`ActuatorIo`] → [`RunReport`]: one thread on absolute deadlines
//!   ([`clock`], [`schedule`]: `clock_nanosleep(TIMER_ABSTIME)`, SCHED_FIFO and mlockall when the OS
//!   grants them), the core's control step (`parapose_core::control::structure`, the simulator's
//!   own: its two structures, on the angles towards `IK(setpoint − offset)`, or the thesis's on
//!   `IK(tracker pose)`) with this crate's [`Estimator`] (FK of the measured angles, the
//!   tracker's offset with its latency compensated).
//! - [`Supervisor`] ([`SafetyLimits`]): every stop has a [`StopCode`] (stable number and name)
//!   and ends in a [`ControlledStop`]; no NaN or out-of-limit value reaches an actuator.
//! - [`timing`]: always-on period statistics (fixed histograms, no allocation in the tick).
//! - [`telemetry`]: fixed-size records through a bounded lock-free SPSC ring; [`logger`]: the
//!   thread that writes them to one MCAP file per run (Foxglove-readable JSON schemas).
//! - [`signal`]: stop requests ([`StopRequest`]: Ctrl-C, SIGTERM, SIGHUP, a caller's stop) that
//!   the tick reads, one atomic.
//! - [`io`]: the driver traits and the tracker's latest-sample slot; [`SimulatedPlant`]: the
//!   digital twin behind `ActuatorIo`, with the twin's tracker model.
//!
//! Units SI (m, rad, s, V); times on the loop's clock are CLOCK_MONOTONIC ns.
#![warn(missing_docs)]

pub mod clock;
pub mod emulator;
pub mod estimator;
pub mod frozen_tracker;
pub mod host_counters;
pub mod io;
pub mod logger;
pub mod motion;
pub mod overruns;
pub mod reader_thread;
pub mod runtime;
pub mod schedule;
pub mod serial_tracker;
pub mod signal;
pub mod sim_plant;
pub mod status;
pub mod stop;
pub mod supervisor;
pub mod telemetry;
pub mod timing;
pub mod udp_actuators;
pub mod udp_tracker;

pub use estimator::{Estimator, EstimatorConfig};
pub use io::{
    ActuatorCommand, ActuatorIo, ActuatorState, CommandMode, IoFault, LatestSample, NoTracker, SlotTracker,
    TrackerSample, TrackerSource, STATE_FLAG_AT_LIMIT, STATE_FLAG_FAULT, STATE_FLAG_STOPPED,
};
pub use logger::{start_logger, LogError, LogSummary, LoggerOptions, McapLogger};
pub use motion::{MotionLimit, MotionLimits, MotionPeak};
pub use overruns::{OverrunCause, OverrunRecord, OverrunSummary};
pub use runtime::{
    Experiment, RunOptions, RunReport, Runtime, RuntimeConfig, RuntimeError,
    TrajectoryClock,
};
pub use schedule::{FixedRate, Grant, RealtimeOutcome, RealtimeRequest};
pub use signal::{install_stop_signals, stop_code_of_signal, StopRequest};
pub use sim_plant::{SimulatedPlant, SimulatedPlantError};
pub use status::{RunStatus, StatusSnapshot};
pub use stop::{StopCode, StopReason};
pub use supervisor::{ControlledStop, SafetyLimits, Supervisor};
pub use telemetry::{FeedbackMode, TelemetryItem, TrackerRecord};
pub use timing::{TimingStats, TimingSummary};
