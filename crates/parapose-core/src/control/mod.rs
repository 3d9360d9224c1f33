//! Joint-space feedback controllers of the control cascade (docs/design.md §5).
//!
//! The cascade: feedforward `θ_ff = IK(pose_setpoint)`, measurement `θ_m = IK(pose_estimate)`,
//! joint setpoint `θ_setpoint = θ_ff + C(θ_ff, θ_m)`, tracked by the servo. This module is `C`: the
//! caller does the kinematics and passes joint vectors, rad, in actuator order 1…6.
//!
//! - [`JointController`]: the contract (reset; update with `dt`, setpoint, measurement → output).
//! - [`OpenLoop`] (`C = 0`), [`Pid`] (eq. 4.1, tables 4.1 and 4.4), [`FilteredPi`] (table 5.6):
//!   the controllers, each with output and rate limits, anti-windup and bumpless start.
//! - [`Feedforward`] (Parapose's own, preset `parapose-ff`): the nominal servo and motor model
//!   inverted along the setpoint (flatness: voltage from the setpoint's derivatives, then the
//!   servo error that produces it), an on-line correction of that voltage, and PI feedback.
//! - [`Controller`]: any of them as one concrete type, built from a [`ControllerSpec`].
//! - [`controller_preset`]: the thesis's controllers by name ([`CONTROLLER_PRESET_NAMES`]);
//!   [`model_based_preset`]: those built on the actuators' nominal models
//!   ([`MODEL_BASED_PRESET_NAMES`]).
//! - [`FirstOrderLowPass`]: the exact discrete first-order filter they use.

mod adaptive_correction;
mod axis;
mod contract;
mod controller;
mod error;
mod feedforward;
mod filtered_pi;
mod joint_law;
mod limits;
mod lowpass;
mod open_loop;
mod pid;
mod presets;
mod servo_inverse;
mod setpoint_derivatives;
mod spec;
pub mod structure;
#[cfg(test)]
mod tests;

pub use adaptive_correction::AdaptationSpec;
pub use contract::JointController;
pub use controller::Controller;
pub use error::{ControlFault, ControlField, ControllerSpecError, FeedforwardSpecError, Signal};
pub use feedforward::Feedforward;
pub use filtered_pi::FilteredPi;
pub use joint_law::JointLaw;
pub use limits::{AntiWindup, OutputLimits};
pub use lowpass::FirstOrderLowPass;
pub use open_loop::OpenLoop;
pub use pid::Pid;
pub use presets::{
    controller_preset, model_based_preset, CONTROLLER_PRESET_NAMES, MODEL_BASED_PRESET_NAMES,
    THESIS_GA_PID_GAINS, THESIS_PID_GAINS, THESIS_PI_GAINS,
};
pub use spec::{
    ControllerSpec, FeedforwardSpec, FilterTarget, FilteredPiSpec, PiGains, PidGains, PidSpec, StartMode,
    DEFAULT_ADAPTATION, DEFAULT_DERIVATIVE_FILTER_S, DEFAULT_FEEDBACK_FILTER_S, DEFAULT_FEEDBACK_GAINS,
    DEFAULT_FEEDFORWARD_SIGN_EPSILON_RAD_S, DEFAULT_MEASUREMENT_FILTER_S,
};
