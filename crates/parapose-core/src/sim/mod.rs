//! The closed-loop digital twin (docs/design.md §5–§6): trajectory → IK → controller → servo → motor
//! → FK of the plant → tracker → estimate, at a fixed step, with noise, disturbances and metrics,
//! one run at a time or many in parallel.
//!
//! - [`SimSetup`] (plain data: plant and model robots, setpoint poses at every step, controller,
//!   [`PlantActuators`], [`SimConfig`]) → [`Simulation`] (validated, feedforward precomputed) →
//!   [`Simulation::run`] → [`RunSummary`] (status, metrics against the true pose and against the
//!   estimate, tracker counts), recording into [`SignalsMut`] buffers when asked;
//!   [`simulate`] does all three and returns owned [`Signals`].
//! - [`simulate_batch`]: many [`Variant`]s (controller, actuators, seed) of one simulation on all
//!   cores, metrics only.
//! - [`Tracker`] ([`TrackerParams`]): the tracker model (rate, latency, noise, dropouts, wire
//!   quantisation); [`MeasurementNoise`]; [`PoseStep`] disturbances ([`thesis_disturbance`]).
//! - [`RunStatus`] ([`StatusCode`], [`Divergence`]): how a run ended, at which sample;
//!   [`SimError`]: why it was refused before it ran.
//!
//! The loop contract is documented on [`Simulation`], the tracker's timing on [`Tracker`], the
//! reading of the thesis's disturbance on [`thesis_disturbance`]. Units SI. Deterministic: the
//! same setup and seeds give the same run, bit for bit.
//!
//! ```
//! use parapose_core::actuator::MotorModel;
//! use parapose_core::control::controller_preset;
//! use parapose_core::presets::thesis_spec;
//! use parapose_core::sim::{simulate, PlantActuators, SimConfig, SimSetup};
//! use parapose_core::trajectory::ThesisTrajectory;
//! use parapose_core::legs::ParallelRobot;
//! use parapose_core::RobotModel;
//!
//! let robot = ParallelRobot::Rss(RobotModel::new(&thesis_spec())?);
//! let setpoints = (0..=2000).map(|k| ThesisTrajectory::Linear.pose_at(k as f64 * 1e-3).to_array()).collect();
//! let setup = SimSetup {
//!     plant: robot.clone(),
//!     model: robot,
//!     setpoints,
//!     controller: controller_preset("thesis-pid").unwrap(),
//!     actuators: PlantActuators::spread(MotorModel::nominal_linear(), 0.0, 0),
//!     config: SimConfig::default(),
//! };
//! let (summary, signals) = simulate(setup)?;
//! assert!(summary.status.is_completed());
//! assert_eq!(signals.len(), 2001);
//! assert!(summary.metrics.axes[0].max_abs < 1e-3); // x within 1 mm over 2 s
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod batch;
mod config;
mod disturbance;
mod noise;
mod plant;
mod signals;
mod simulator;
mod status;
mod summary;
mod tracker;
mod variant;

pub use crate::sim_error::SimError;
pub use batch::simulate_batch;
pub use config::{PoseFeedback, SimConfig, StopLimits, DEFAULT_DT_S};
pub use disturbance::{thesis_disturbance, PoseStep};
pub use noise::MeasurementNoise;
pub use plant::{MotorSource, PlantActuators};
pub use signals::{Signals, SignalsMut};
pub use simulator::{simulate, SimSetup, Simulation};
pub use status::{Divergence, RunStatus, StatusCode};
pub use summary::RunSummary;
pub use tracker::{Tracker, TrackerParams, TrackerStats, WIRE_ANGLE_STEP_RAD, WIRE_POSITION_STEP_M};
pub use variant::Variant;
