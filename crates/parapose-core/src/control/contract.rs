//! The control-loop contract every joint-space controller of the cascade follows.

use crate::model::LEG_COUNT;

use super::error::{ControlFault, Signal};

/// A joint-space feedback controller `C` of the cascade (docs/design.md §5):
/// `θ_setpoint = θ_ff + C(θ_ff, θ_measured)`, six joints in actuator order 1…6.
///
/// **Signals.** `setpoint_rad` is `θ_ff = IK(pose_setpoint)`, rad; `measurement_rad` is
/// `IK(pose_estimate)`, rad; the joint error is `e = setpoint − measurement`, rad. The output is the
/// correction `C`, rad, that the caller adds to `θ_ff` before the servo; "without controller" is
/// `C = 0` ([`OpenLoop`](super::OpenLoop)). The controller takes the setpoint and the measurement
/// rather than only their difference so that a filter can act on the measurement alone (the PI of
/// thesis table 5.6); controllers that act on the error see exactly `setpoint − measurement`.
///
/// **Sequence.** Construct, [`reset`](Self::reset) with the signals at the start, then call
/// [`update`](Self::update) once per control tick with the time since the previous call. A fresh
/// controller behaves as after `reset` with all signals zero, so reset it before the first update
/// (otherwise a filtered measurement starts from 0 rad). `reset` may be called at any time, e.g.
/// to switch controllers bumplessly: `next.reset(sp, meas, &previous.output())`.
///
/// **Time.** `dt_s` is the time since the previous `update` (or `reset`), s, finite and `> 0`; it
/// may vary from call to call (the filters are discretised exactly for any `dt_s`).
///
/// **Failures.** A non-finite input, a non-positive or non-finite `dt_s`, or an output or state that
/// would overflow returns a [`ControlFault`] and leaves the state as it was before the call. The
/// output is never NaN or infinite. No method allocates, blocks or panics; each is O(1).
pub trait JointController {
    /// Re-initialise the state at the current signals, rad, continuing from `prior_output_rad`
    /// (rad, the correction applied just before, `[0.0; 6]` when starting from open loop); what is
    /// continued depends on the controller's [`StartMode`](super::StartMode). Refuses non-finite inputs.
    fn reset(
        &mut self,
        setpoint_rad: &[f64; LEG_COUNT],
        measurement_rad: &[f64; LEG_COUNT],
        prior_output_rad: &[f64; LEG_COUNT],
    ) -> Result<(), ControlFault>;

    /// Advance by `dt_s` (s) with the new setpoint and measurement (rad); returns the correction
    /// `C`, rad, to add to the setpoint.
    fn update(
        &mut self,
        dt_s: f64,
        setpoint_rad: &[f64; LEG_COUNT],
        measurement_rad: &[f64; LEG_COUNT],
    ) -> Result<[f64; LEG_COUNT], ControlFault>;

    /// The correction returned by the last `update` (or set by `reset`), rad.
    fn output(&self) -> [f64; LEG_COUNT];
}

/// The checks of [`JointController::reset`]'s inputs, rad: `Ok` when every component is finite,
/// otherwise the first offending signal and joint.
pub(crate) fn check_reset_inputs(
    setpoint_rad: &[f64; LEG_COUNT],
    measurement_rad: &[f64; LEG_COUNT],
    prior_output_rad: &[f64; LEG_COUNT],
) -> Result<(), ControlFault> {
    check_signal(setpoint_rad, Signal::Setpoint)?;
    check_signal(measurement_rad, Signal::Measurement)?;
    check_signal(prior_output_rad, Signal::PriorOutput)
}

/// The checks of [`JointController::update`]'s inputs: `dt_s` (s) first, then the signals (rad).
pub(crate) fn check_update_inputs(
    dt_s: f64,
    setpoint_rad: &[f64; LEG_COUNT],
    measurement_rad: &[f64; LEG_COUNT],
) -> Result<(), ControlFault> {
    check_time_step(dt_s)?;
    check_signal(setpoint_rad, Signal::Setpoint)?;
    check_signal(measurement_rad, Signal::Measurement)
}

/// `Ok` when `dt_s` is finite and `> 0`.
fn check_time_step(dt_s: f64) -> Result<(), ControlFault> {
    if dt_s.is_finite() && dt_s > 0.0 {
        Ok(())
    } else {
        Err(ControlFault::InvalidTimeStep { dt_s })
    }
}

/// `Ok` when every component of `values` is finite; otherwise the first offending joint.
fn check_signal(values: &[f64; LEG_COUNT], signal: Signal) -> Result<(), ControlFault> {
    match values.iter().position(|v| !v.is_finite()) {
        None => Ok(()),
        Some(joint) => Err(ControlFault::NonFiniteInput { signal, joint }),
    }
}
