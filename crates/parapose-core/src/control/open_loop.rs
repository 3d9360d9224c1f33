//! The controller of "without controller": `C = 0` (docs/design.md §5).

use crate::model::LEG_COUNT;

use super::contract::{check_reset_inputs, check_update_inputs, JointController};
use super::error::ControlFault;

/// No feedback: the correction is always 0 rad, so the servo tracks the feedforward `θ_ff`. It
/// still checks its inputs, so a NaN upstream is reported whichever controller runs.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct OpenLoop;

impl JointController for OpenLoop {
    fn reset(
        &mut self,
        setpoint_rad: &[f64; LEG_COUNT],
        measurement_rad: &[f64; LEG_COUNT],
        prior_output_rad: &[f64; LEG_COUNT],
    ) -> Result<(), ControlFault> {
        check_reset_inputs(setpoint_rad, measurement_rad, prior_output_rad)
    }

    fn update(
        &mut self,
        dt_s: f64,
        setpoint_rad: &[f64; LEG_COUNT],
        measurement_rad: &[f64; LEG_COUNT],
    ) -> Result<[f64; LEG_COUNT], ControlFault> {
        check_update_inputs(dt_s, setpoint_rad, measurement_rad)?;
        Ok([0.0; LEG_COUNT])
    }

    fn output(&self) -> [f64; LEG_COUNT] {
        [0.0; LEG_COUNT]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn outputs_zero_and_checks_inputs() {
        let mut c = OpenLoop;
        c.reset(&[0.1; LEG_COUNT], &[0.0; LEG_COUNT], &[0.0; LEG_COUNT]).unwrap();
        assert_eq!(c.update(1e-3, &[0.3; LEG_COUNT], &[-0.2; LEG_COUNT]).unwrap(), [0.0; LEG_COUNT]);
        let mut bad = [0.0; LEG_COUNT];
        bad[5] = f64::NAN;
        let fault = c.update(1e-3, &[0.0; LEG_COUNT], &bad).unwrap_err();
        assert_eq!((fault.code(), fault.joint()), ("non_finite_input", Some(5)));
        assert_eq!(
            c.update(0.0, &[0.0; LEG_COUNT], &[0.0; LEG_COUNT]).unwrap_err().code(),
            "invalid_time_step"
        );
    }
}
