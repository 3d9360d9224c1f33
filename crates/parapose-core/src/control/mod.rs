//! Joint-space feedback controllers of the control cascade (DESIGN.md §5).
//!
//! The cascade: feedforward `θ_ff = IK(pose_setpoint)`, measurement `θ_m = IK(pose_estimate)`,
//! joint setpoint `θ_setpoint = θ_ff + C(θ_ff, θ_m)`, tracked by the servo. This module is `C`: the
//! caller does the kinematics and passes joint vectors, rad, in actuator order 1…6.
//!
//! - [`JointController`]: the contract (reset; update with `dt`, setpoint, measurement → output).
//! - [`OpenLoop`] (`C = 0`), [`Pid`] (eq. 4.1, tables 4.1 and 4.4), [`FilteredPi`] (table 5.6):
//!   the controllers, each with output and rate limits, anti-windup and bumpless start.
//! - [`Controller`]: any of them as one concrete type, built from a [`ControllerSpec`].
//! - [`controller_preset`]: the thesis's controllers by name ([`CONTROLLER_PRESET_NAMES`]).
//! - [`FirstOrderLowPass`]: the exact discrete first-order filter they use.

mod axis;
mod contract;
mod controller;
mod error;
mod filtered_pi;
mod limits;
mod lowpass;
mod open_loop;
mod pid;
mod presets;
mod spec;
#[cfg(test)]
mod tests;

pub use contract::JointController;
pub use controller::Controller;
pub use error::{ControlFault, ControlField, ControllerSpecError, Signal};
pub use filtered_pi::FilteredPi;
pub use limits::{AntiWindup, OutputLimits};
pub use lowpass::FirstOrderLowPass;
pub use open_loop::OpenLoop;
pub use pid::Pid;
pub use presets::{
    controller_preset, CONTROLLER_PRESET_NAMES, THESIS_GA_PID_GAINS, THESIS_PID_GAINS, THESIS_PI_GAINS,
};
pub use spec::{
    ControllerSpec, FilterTarget, FilteredPiSpec, PiGains, PidGains, PidSpec, StartMode,
    DEFAULT_DERIVATIVE_FILTER_S, DEFAULT_MEASUREMENT_FILTER_S,
};
