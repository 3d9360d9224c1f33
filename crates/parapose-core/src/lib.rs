//! Parapose core: the model and kinematics of 6-DOF parallel robots (6-RSS first).
//!
//! No I/O and no Python: everything here is deterministic and the hot paths allocate nothing.
//! Units are SI throughout (m, rad, s). A pose is `(x, y, z, alpha, beta, gamma)` with
//! `R = Rz(gamma) Ry(beta) Rx(alpha)`.
//!
//! - [`model`]: the validated robot description ([`RobotModel`] built from a [`RobotSpec`]);
//!   [`model_ups`]: the 6-UPS one; [`legs`]: either kind behind one enum ([`legs::ParallelRobot`]).
//! - [`kinematics`]: IK, FK, Jacobians, singularities, feasibility, batch versions.
//! - [`actuator`]: BLDC motor models (linear, nonlinear friction), PD servo, angle sensor, the six
//!   actuators of the digital twin.
//! - [`trajectory`]: the thesis trajectories.
//! - [`control`]: the joint-space controllers of the cascade (open loop, PID, filtered PI).
//! - [`estimator`]: the pose estimator of the cascade (actuator angles corrected by the tracker).
//! - [`sim`]: the closed-loop digital twin; [`metrics`]: tracking metrics.
//! - [`protocol`]: wire-format codecs: the thesis ASCII tracker frame, the binary pose and actuator
//!   datagrams.
//! - [`presets`]: built-in robots.
//! - [`ranges`]: the ranges of the settings that size a buffer or a loop.
#![warn(missing_docs)]

pub mod actuator;
pub mod control;
pub mod estimator;
pub mod kinematics;
pub mod legs;
pub mod metrics;
pub mod model;
pub mod model_ups;
pub mod pose;
pub mod presets;
pub mod protocol;
pub mod ranges;
pub mod sim;
pub mod sim_error;
pub mod trajectory;

pub use model::{IkBranch, LegSpec, ModelError, RobotModel, RobotSpec, LEG_COUNT};
pub use pose::Pose;
