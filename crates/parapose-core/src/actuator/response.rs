//! Open-loop responses of one actuator over an input sequence, for identification (fitting a
//! model to recorded pulse or sine responses) and for Python: functions over slices that write
//! into caller-provided buffers and allocate nothing.
//!
//! Sampling convention (that of python-control's `forced_response`): sample `k` is at
//! `t_k = k · dt`; `angles_rad[k] = θ(t_k)`, so `angles_rad[0]` is the initial angle; input `k` is
//! held over `[t_k, t_{k+1})` (zero-order hold), so the last input affects no output. The motor
//! is integrated by `substeps` RK4 steps of `dt / substeps` per sample. The angle is the true,
//! noise-free one (no sensor model). On an error the output buffers hold unspecified values.

use super::error::{check_time_step, ActuatorError};
use super::motor::MotorModel;
use super::servo::{Servo, ServoParams};
use super::state::MotorState;
use crate::ranges::{MAX_RESPONSE_STEPS, RESPONSE_SUBSTEPS};

/// The sampling of a response: sample period and integration substeps per sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ResponseTiming {
    /// Sample period `dt`: inputs are held and outputs taken at this period, s (> 0).
    pub dt_s: f64,
    /// RK4 steps per sample (>= 1); the servo, if any, still updates once per sample.
    pub substeps: u32,
}

impl ResponseTiming {
    /// One RK4 step per sample of `dt_s` (s).
    pub fn new(dt_s: f64) -> Self {
        Self { dt_s, substeps: 1 }
    }

    /// `Ok(())` for a finite, positive `dt_s`, `substeps` in
    /// [`RESPONSE_SUBSTEPS`](crate::ranges::RESPONSE_SUBSTEPS) and at most
    /// [`MAX_RESPONSE_STEPS`](crate::ranges::MAX_RESPONSE_STEPS) RK4 steps over `samples`, so that
    /// no request can run for days.
    pub(crate) fn validate(&self, samples: usize) -> Result<(), ActuatorError> {
        check_time_step(self.dt_s)?;
        if self.substeps == 0 {
            return Err(ActuatorError::NonPositive { parameter: "substeps", value: 0.0 });
        }
        if !RESPONSE_SUBSTEPS.contains(f64::from(self.substeps)) {
            return Err(ActuatorError::OutOfRange {
                parameter: "substeps",
                value: f64::from(self.substeps),
                expected: RESPONSE_SUBSTEPS.expected,
            });
        }
        if (samples as u64).saturating_mul(u64::from(self.substeps)) > MAX_RESPONSE_STEPS {
            return Err(ActuatorError::TooManySteps {
                samples,
                substeps: self.substeps,
                max: MAX_RESPONSE_STEPS,
            });
        }
        Ok(())
    }
}

fn check_length(buffer: &'static str, expected: usize, found: usize) -> Result<(), ActuatorError> {
    if expected == found {
        Ok(())
    } else {
        Err(ActuatorError::LengthMismatch { buffer, expected, found })
    }
}

fn advance(model: &MotorModel, state: &mut MotorState, voltage_v: f64, timing: &ResponseTiming) {
    let h = timing.dt_s / timing.substeps as f64;
    for _ in 0..timing.substeps {
        *state = model.rk4_step(state, voltage_v, h);
    }
}

/// Angle response to a raw voltage sequence (no servo; voltages not clipped): `voltages_v[k]`
/// (V) held over sample `k`, from `initial` (`(rad, rad/s, A)`); writes `θ(t_k)` (rad) into
/// `angles_rad`, which must be as long as `voltages_v`.
pub fn voltage_response(
    model: &MotorModel,
    initial: &MotorState,
    timing: ResponseTiming,
    voltages_v: &[f64],
    angles_rad: &mut [f64],
) -> Result<(), ActuatorError> {
    let model = model.validate()?;
    timing.validate(voltages_v.len())?;
    check_length("angles_rad", voltages_v.len(), angles_rad.len())?;
    if !initial.is_finite() {
        return Err(ActuatorError::NonFinite { parameter: "initial_state", value: f64::NAN });
    }
    let mut state = *initial;
    for (index, (&voltage, angle)) in voltages_v.iter().zip(angles_rad.iter_mut()).enumerate() {
        if !state.is_finite() {
            return Err(ActuatorError::Diverged { index });
        }
        *angle = state.angle_rad;
        if !voltage.is_finite() {
            return Err(ActuatorError::NonFiniteInput { buffer: "voltages_v", index, value: voltage });
        }
        advance(&model, &mut state, voltage, &timing);
    }
    Ok(())
}

/// Angle response of the servoed actuator to a setpoint sequence: at each sample the servo
/// (`servo`, bumpless first update) turns `setpoints_rad[k]` (rad) and `θ(t_k)` into `V_k`,
/// held over the sample, from rest at `initial_angle_rad` (rad). Writes `θ(t_k)` (rad) into
/// `angles_rad` and, if given, `V_k` (V) into `voltages_v`; both as long as `setpoints_rad`.
pub fn servo_response(
    model: &MotorModel,
    servo: &ServoParams,
    initial_angle_rad: f64,
    timing: ResponseTiming,
    setpoints_rad: &[f64],
    angles_rad: &mut [f64],
    mut voltages_v: Option<&mut [f64]>,
) -> Result<(), ActuatorError> {
    let model = model.validate()?;
    let mut servo = Servo::new(*servo)?;
    timing.validate(setpoints_rad.len())?;
    check_length("angles_rad", setpoints_rad.len(), angles_rad.len())?;
    if let Some(voltages) = voltages_v.as_deref() {
        check_length("voltages_v", setpoints_rad.len(), voltages.len())?;
    }
    if !initial_angle_rad.is_finite() {
        return Err(ActuatorError::NonFinite { parameter: "initial_angle", value: initial_angle_rad });
    }
    let mut state = MotorState::at_rest(initial_angle_rad);
    for (index, (&setpoint, angle)) in setpoints_rad.iter().zip(angles_rad.iter_mut()).enumerate() {
        if !state.is_finite() {
            return Err(ActuatorError::Diverged { index });
        }
        *angle = state.angle_rad;
        let voltage = servo
            .update(timing.dt_s, setpoint, state.angle_rad)
            .map_err(|_| ActuatorError::NonFiniteInput { buffer: "setpoints_rad", index, value: setpoint })?;
        if let Some(voltages) = voltages_v.as_deref_mut() {
            voltages[index] = voltage;
        }
        advance(&model, &mut state, voltage, &timing);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::super::linear::LinearMotorParams;
    use super::super::rng::stream_rng;
    use super::super::sensor::SensorParams;
    use super::super::single::Actuator;
    use super::*;

    fn pulse(n: usize) -> Vec<f64> {
        (0..n).map(|k| if (100..500).contains(&k) { 0.5 } else { 0.0 }).collect()
    }

    #[test]
    fn voltage_response_follows_the_sampling_convention() {
        let model = MotorModel::nominal_nonlinear();
        let voltages: Vec<f64> = (0..500).map(|k| 2.0 * (k as f64 * 0.01).sin()).collect();
        let mut angles = vec![f64::NAN; voltages.len()];
        let initial = MotorState::at_rest(0.2);
        voltage_response(&model, &initial, ResponseTiming::new(1e-3), &voltages, &mut angles).unwrap();
        assert_eq!(angles[0], 0.2);
        let mut state = initial;
        for (k, &v) in voltages.iter().enumerate() {
            assert_eq!(angles[k], state.angle_rad, "sample {k}");
            state = model.rk4_step(&state, v, 1e-3);
        }
        // Substeps converge towards the finer integration.
        let mut fine = vec![0.0; voltages.len()];
        let timing = ResponseTiming { dt_s: 1e-3, substeps: 10 };
        voltage_response(&model, &initial, timing, &voltages, &mut fine).unwrap();
        let worst = angles.iter().zip(&fine).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        assert!(worst < 1e-4 && worst > 0.0, "{worst:e}");
    }

    #[test]
    fn servo_response_matches_an_actuator_with_an_ideal_sensor() {
        for model in [MotorModel::nominal_linear(), MotorModel::nominal_nonlinear()] {
            let setpoints = pulse(1500);
            let mut angles = vec![0.0; setpoints.len()];
            let mut voltages = vec![0.0; setpoints.len()];
            let servo = ServoParams::NOMINAL;
            let timing = ResponseTiming::new(1e-3);
            servo_response(&model, &servo, 0.0, timing, &setpoints, &mut angles, Some(&mut voltages))
                .unwrap();
            let mut actuator =
                Actuator::new(model, servo, SensorParams::IDEAL, stream_rng(0, 1), 0.0).unwrap();
            for (k, &setpoint) in setpoints.iter().enumerate() {
                assert_eq!(angles[k], actuator.true_angle_rad(), "{} sample {k}", model.kind());
                actuator.step(1e-3, setpoint).unwrap();
                assert_eq!(voltages[k], actuator.voltage_v());
            }
            // The pulse moved the shaft and brought it back near 0.
            let peak = angles.iter().cloned().fold(0.0, f64::max);
            assert!(peak > 0.45, "{peak}");
            assert!(angles.last().unwrap().abs() < 0.01);
        }
    }

    #[test]
    fn absurd_substeps_are_refused_before_any_step() {
        let model = MotorModel::nominal_linear();
        let rest = MotorState::at_rest(0.0);
        let mut out = vec![0.0; 4];
        let timing = ResponseTiming { dt_s: 1e-3, substeps: u32::MAX };
        let error = voltage_response(&model, &rest, timing, &[0.0; 4], &mut out).unwrap_err();
        assert_eq!(error.code(), "out_of_range");
        assert_eq!(error.parameter(), Some("substeps"));
        assert!(error.to_string().contains("[1, 10000]"), "{error}");
        // 200 000 samples x 10 000 substeps = 2e9 RK4 steps (hours): refused at once.
        let input = vec![0.0; 200_000];
        let mut angles = vec![0.0; input.len()];
        let timing = ResponseTiming { dt_s: 1e-3, substeps: 10_000 };
        let started = std::time::Instant::now();
        let error = servo_response(&model, &ServoParams::NOMINAL, 0.0, timing, &input, &mut angles, None)
            .unwrap_err();
        assert_eq!(
            error,
            ActuatorError::TooManySteps { samples: 200_000, substeps: 10_000, max: MAX_RESPONSE_STEPS }
        );
        assert_eq!(error.code(), "too_many_samples");
        assert!(error.to_string().contains("2000000000 RK4 steps"), "{error}");
        assert!(error.to_string().contains("at most 5000 substeps"), "{error}");
        assert!(started.elapsed().as_secs_f64() < 1.0);
    }

    #[test]
    fn bad_requests_are_refused_with_a_typed_error() {
        let model = MotorModel::nominal_linear();
        let servo = ServoParams::NOMINAL;
        let rest = MotorState::at_rest(0.0);
        let mut short = vec![0.0; 3];
        let error =
            voltage_response(&model, &rest, ResponseTiming::new(1e-3), &[0.0; 4], &mut short).unwrap_err();
        assert_eq!(error, ActuatorError::LengthMismatch { buffer: "angles_rad", expected: 4, found: 3 });
        let mut out = vec![0.0; 4];
        let mut v_short = vec![0.0; 2];
        let error = servo_response(
            &model,
            &servo,
            0.0,
            ResponseTiming::new(1e-3),
            &[0.0; 4],
            &mut out,
            Some(&mut v_short),
        )
        .unwrap_err();
        assert_eq!(error.code(), "length_mismatch");
        let error =
            voltage_response(&model, &rest, ResponseTiming::new(0.0), &[0.0; 4], &mut out).unwrap_err();
        assert_eq!(error.code(), "invalid_time_step");
        let timing = ResponseTiming { dt_s: 1e-3, substeps: 0 };
        assert_eq!(
            voltage_response(&model, &rest, timing, &[0.0; 4], &mut out).unwrap_err().parameter(),
            Some("substeps")
        );
        let error =
            voltage_response(&model, &rest, ResponseTiming::new(1e-3), &[0.0, f64::NAN, 0.0, 0.0], &mut out)
                .unwrap_err();
        assert!(
            matches!(error, ActuatorError::NonFiniteInput { buffer: "voltages_v", index: 1, .. }),
            "{error:?}"
        );
        let setpoints = [0.0, 0.0, f64::INFINITY, 0.0];
        let error =
            servo_response(&model, &servo, 0.0, ResponseTiming::new(1e-3), &setpoints, &mut out, None)
                .unwrap_err();
        assert!(
            matches!(error, ActuatorError::NonFiniteInput { buffer: "setpoints_rad", index: 2, .. }),
            "{error:?}"
        );
        // An absurd sample period diverges: reported with the first non-finite sample.
        let mut long = vec![0.0; 200];
        let error =
            voltage_response(&model, &rest, ResponseTiming::new(100.0), &[1.0; 200], &mut long).unwrap_err();
        assert_eq!(error.code(), "diverged");
        let bad = LinearMotorParams { j: 0.0, ..LinearMotorParams::NOMINAL };
        let error =
            voltage_response(&MotorModel::Linear(bad), &rest, ResponseTiming::new(1e-3), &[0.0; 4], &mut out)
                .unwrap_err();
        assert_eq!(error.parameter(), Some("J"));
    }
}
