//! [`Controller`]: any controller of the cascade as one concrete type, so the simulator and the
//! runtime hold it by value without `dyn`.

use crate::model::LEG_COUNT;

use super::contract::JointController;
use super::error::{ControlFault, ControllerSpecError};
use super::feedforward::Feedforward;
use super::filtered_pi::FilteredPi;
use super::open_loop::OpenLoop;
use super::pid::Pid;
use super::presets::controller_preset;
use super::spec::ControllerSpec;

/// One of the built-in controllers; dispatches [`JointController`] by `match`.
#[derive(Clone, Debug, PartialEq)]
// One controller is held by value per simulation or runtime loop: no point boxing the large state.
#[allow(clippy::large_enum_variant)]
pub enum Controller {
    /// `C = 0`.
    OpenLoop(OpenLoop),
    /// PID, same gains on the six joints.
    Pid(Pid),
    /// Per-joint PI with a low-pass filter on the measurement.
    FilteredPi(FilteredPi),
    /// Model-based feedforward with PI feedback.
    Feedforward(Feedforward),
}

impl Controller {
    /// The controller a validated `spec` describes, in the state of `reset` with all signals zero.
    pub fn new(spec: &ControllerSpec) -> Result<Self, ControllerSpecError> {
        Ok(match spec {
            ControllerSpec::OpenLoop => Controller::OpenLoop(OpenLoop),
            ControllerSpec::Pid(pid) => Controller::Pid(Pid::new(pid)?),
            ControllerSpec::FilteredPi(pi) => Controller::FilteredPi(FilteredPi::new(pi)?),
            ControllerSpec::Feedforward(ff) => Controller::Feedforward(Feedforward::new(ff)?),
        })
    }

    /// The controller of a preset name (see [`CONTROLLER_PRESET_NAMES`](super::CONTROLLER_PRESET_NAMES)),
    /// `None` when the name is unknown.
    pub fn from_preset(name: &str) -> Option<Self> {
        controller_preset(name).and_then(|spec| Controller::new(&spec).ok())
    }

    /// The configuration it was built from.
    pub fn spec(&self) -> ControllerSpec {
        match self {
            Controller::OpenLoop(_) => ControllerSpec::OpenLoop,
            Controller::Pid(pid) => ControllerSpec::Pid(*pid.spec()),
            Controller::FilteredPi(pi) => ControllerSpec::FilteredPi(*pi.spec()),
            Controller::Feedforward(ff) => ControllerSpec::Feedforward(*ff.spec()),
        }
    }
}

impl JointController for Controller {
    fn reset(
        &mut self,
        setpoint_rad: &[f64; LEG_COUNT],
        measurement_rad: &[f64; LEG_COUNT],
        prior_output_rad: &[f64; LEG_COUNT],
    ) -> Result<(), ControlFault> {
        match self {
            Controller::OpenLoop(c) => c.reset(setpoint_rad, measurement_rad, prior_output_rad),
            Controller::Pid(c) => c.reset(setpoint_rad, measurement_rad, prior_output_rad),
            Controller::FilteredPi(c) => c.reset(setpoint_rad, measurement_rad, prior_output_rad),
            Controller::Feedforward(c) => c.reset(setpoint_rad, measurement_rad, prior_output_rad),
        }
    }

    fn update(
        &mut self,
        dt_s: f64,
        setpoint_rad: &[f64; LEG_COUNT],
        measurement_rad: &[f64; LEG_COUNT],
    ) -> Result<[f64; LEG_COUNT], ControlFault> {
        match self {
            Controller::OpenLoop(c) => c.update(dt_s, setpoint_rad, measurement_rad),
            Controller::Pid(c) => c.update(dt_s, setpoint_rad, measurement_rad),
            Controller::FilteredPi(c) => c.update(dt_s, setpoint_rad, measurement_rad),
            Controller::Feedforward(c) => c.update(dt_s, setpoint_rad, measurement_rad),
        }
    }

    fn output(&self) -> [f64; LEG_COUNT] {
        match self {
            Controller::OpenLoop(c) => c.output(),
            Controller::Pid(c) => c.output(),
            Controller::FilteredPi(c) => c.output(),
            Controller::Feedforward(c) => c.output(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::CONTROLLER_PRESET_NAMES;

    #[test]
    fn every_preset_builds_and_round_trips_its_spec() {
        for name in CONTROLLER_PRESET_NAMES {
            let spec = controller_preset(name).unwrap();
            let controller = Controller::from_preset(name).unwrap();
            assert_eq!(controller.spec(), spec, "{name}");
        }
        assert_eq!(Controller::from_preset("pid"), None);
    }

    #[test]
    fn dispatches_to_the_concrete_controller() {
        let mut controller = Controller::from_preset("thesis-pid").unwrap();
        let zero = [0.0; LEG_COUNT];
        controller.reset(&zero, &zero, &zero).unwrap();
        let output = controller.update(1e-3, &[0.01; LEG_COUNT], &zero).unwrap();
        assert!(output[0] > 0.0);
        assert_eq!(controller.output(), output);
        let mut open = Controller::from_preset("open-loop").unwrap();
        assert_eq!(open.update(1e-3, &[0.01; LEG_COUNT], &zero).unwrap(), zero);
    }

    #[test]
    fn refuses_an_invalid_spec() {
        let mut spec = controller_preset("thesis-pi").unwrap();
        if let ControllerSpec::FilteredPi(pi) = &mut spec {
            pi.gains[1].kp = f64::NAN;
        }
        let err = Controller::new(&spec).unwrap_err();
        assert_eq!((err.code(), err.joint()), ("non_finite", Some(1)));
    }
}
