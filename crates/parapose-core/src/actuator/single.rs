//! One actuator: PD servo + motor + angle sensor, stepped at a fixed sample period.
//!
//! The control-loop contract of [`Actuator::step`], for a step from `t_k` to `t_{k+1} = t_k + dt`:
//!
//! 1. the servo reads the measurement `θ_m(t_k)` (taken at the end of the previous step, or at
//!    construction/reset) and the setpoint, and computes the voltage `V_k`;
//! 2. the motor is integrated from `t_k` to `t_{k+1}` by one RK4 step with `V_k` held;
//! 3. the sensor measures the new true angle: `θ_m(t_{k+1})`, which is returned and which the
//!    servo uses at the next step.
//!
//! So the servo and the caller see the same potentiometer sample, one per step. A faulted step
//! changes nothing (state, held voltage, measurement and random stream stay as they were).

use super::error::{check_finite, ActuatorError, ActuatorFault};
use super::motor::MotorModel;
use super::rng::ActuatorRng;
use super::sensor::{AngleSensor, SensorParams};
use super::servo::{Servo, ServoParams};
use super::state::MotorState;

/// The outcome of a step computed but not yet applied (see [`Actuator::prepare_step`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct PendingStep {
    servo: Servo,
    state: MotorState,
    voltage_v: f64,
}

/// One simulated actuator.
#[derive(Clone, Debug, PartialEq)]
pub struct Actuator {
    model: MotorModel,
    servo: Servo,
    sensor: AngleSensor,
    initial_rng: ActuatorRng,
    state: MotorState,
    voltage_v: f64,
    measured_rad: f64,
}

impl Actuator {
    /// An actuator at rest at `initial_angle_rad` (rad) whose sensor draws its noise from `rng`
    /// (restarted from this state by [`Actuator::reset`]); validates everything.
    pub fn new(
        model: MotorModel,
        servo: ServoParams,
        sensor: SensorParams,
        rng: ActuatorRng,
        initial_angle_rad: f64,
    ) -> Result<Self, ActuatorError> {
        check_finite("initial_angle", initial_angle_rad)?;
        let model = model.validate()?;
        let servo = Servo::new(servo)?;
        let sensor = AngleSensor::new(sensor, rng.clone())?;
        let mut actuator = Self {
            model,
            servo,
            sensor,
            initial_rng: rng,
            state: MotorState::at_rest(initial_angle_rad),
            voltage_v: 0.0,
            measured_rad: initial_angle_rad,
        };
        actuator.measured_rad = actuator.sensor.measure(initial_angle_rad);
        Ok(actuator)
    }

    /// Back at rest at `initial_angle_rad` (rad), servo cleared, sensor stream restarted and the
    /// initial measurement taken: afterwards the actuator behaves exactly as a new one.
    pub fn reset(&mut self, initial_angle_rad: f64) -> Result<(), ActuatorError> {
        check_finite("initial_angle", initial_angle_rad)?;
        self.servo.reset();
        self.sensor.set_rng(self.initial_rng.clone());
        self.state = MotorState::at_rest(initial_angle_rad);
        self.voltage_v = 0.0;
        self.measured_rad = self.sensor.measure(initial_angle_rad);
        Ok(())
    }

    /// The motor model (this actuator's own parameters).
    pub fn model(&self) -> &MotorModel {
        &self.model
    }

    /// The servo and its filter state.
    pub fn servo(&self) -> &Servo {
        &self.servo
    }

    /// The sensor parameters.
    pub fn sensor_params(&self) -> &SensorParams {
        self.sensor.params()
    }

    /// Give the potentiometer a zero offset (rad, finite; the reading is `θ + offset`) and retake
    /// the current measurement with it.
    pub fn set_zero_offset(&mut self, offset_rad: f64) -> Result<(), ActuatorError> {
        self.sensor.set_zero_offset(offset_rad)?;
        self.sensor.set_rng(self.initial_rng.clone());
        self.measured_rad = self.sensor.measure(self.state.angle_rad);
        Ok(())
    }

    /// The true motor state `(rad, rad/s, A)`.
    pub fn state(&self) -> &MotorState {
        &self.state
    }

    /// The true shaft angle, rad.
    pub fn true_angle_rad(&self) -> f64 {
        self.state.angle_rad
    }

    /// The latest measurement of the shaft angle, rad.
    pub fn measured_angle_rad(&self) -> f64 {
        self.measured_rad
    }

    /// The voltage applied over the last step, V (0 before the first step).
    pub fn voltage_v(&self) -> f64 {
        self.voltage_v
    }

    /// One closed-loop step of `dt_s` (s) towards `setpoint_rad` (rad); returns the new
    /// measurement, rad. See the module documentation for the order of events.
    pub fn step(&mut self, dt_s: f64, setpoint_rad: f64) -> Result<f64, ActuatorFault> {
        let pending = self.prepare_step(dt_s, setpoint_rad)?;
        Ok(self.commit(pending))
    }

    /// One open-loop step of `dt_s` (s) with the servo bypassed and `voltage_v` (V) applied,
    /// clipped to the servo's `±V_max` (the output range of the card); returns the new
    /// measurement, rad. The servo is reset, so a later [`Actuator::step`] starts bumpless.
    pub fn step_voltage(&mut self, dt_s: f64, voltage_v: f64) -> Result<f64, ActuatorFault> {
        let pending = self.prepare_voltage_step(dt_s, voltage_v)?;
        Ok(self.commit(pending))
    }

    /// Compute a closed-loop step without applying it.
    pub(crate) fn prepare_step(&self, dt_s: f64, setpoint_rad: f64) -> Result<PendingStep, ActuatorFault> {
        let mut servo = self.servo;
        let voltage_v = servo.update(dt_s, setpoint_rad, self.measured_rad)?;
        let state = self.model.checked_rk4_step(&self.state, voltage_v, dt_s)?;
        Ok(PendingStep { servo, state, voltage_v })
    }

    /// Compute an open-loop step without applying it.
    pub(crate) fn prepare_voltage_step(
        &self,
        dt_s: f64,
        voltage_v: f64,
    ) -> Result<PendingStep, ActuatorFault> {
        if !voltage_v.is_finite() {
            return Err(ActuatorFault::NonFiniteVoltage { actuator: None, value_v: voltage_v });
        }
        let limit = self.servo.params().voltage_limit_v;
        let voltage_v = voltage_v.clamp(-limit, limit);
        let state = self.model.checked_rk4_step(&self.state, voltage_v, dt_s)?;
        let mut servo = self.servo;
        servo.reset();
        Ok(PendingStep { servo, state, voltage_v })
    }

    /// Apply a prepared step and take the new measurement, rad.
    pub(crate) fn commit(&mut self, pending: PendingStep) -> f64 {
        self.servo = pending.servo;
        self.state = pending.state;
        self.voltage_v = pending.voltage_v;
        self.measured_rad = self.sensor.measure(self.state.angle_rad);
        self.measured_rad
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::super::nonlinear::NonlinearMotorParams;
    use super::super::rng::stream_rng;
    use super::*;

    /// Step-response figures of an actuator from rest at 0 to `setpoint` over `duration` s.
    #[derive(Debug)]
    pub(crate) struct StepFigures {
        /// Peak overshoot, % of the step.
        pub overshoot_percent: f64,
        /// Time of the last exit from the ±2 % band around the setpoint, s.
        pub settling_time_2_percent_s: f64,
        /// Time to first reach 90 % of the step, s.
        pub rise_time_90_percent_s: f64,
        /// `setpoint − θ` at the end, rad.
        pub final_error_rad: f64,
        /// Largest |V| applied, V.
        pub peak_voltage_v: f64,
    }

    pub(crate) fn step_figures(model: MotorModel, setpoint: f64, dt: f64, duration: f64) -> StepFigures {
        let mut actuator =
            Actuator::new(model, ServoParams::NOMINAL, SensorParams::IDEAL, stream_rng(0, 1), 0.0).unwrap();
        let steps = (duration / dt).round() as usize;
        let mut peak = f64::NEG_INFINITY;
        let mut settling = 0.0;
        let mut rise = f64::NAN;
        let mut peak_voltage = 0.0_f64;
        for k in 1..=steps {
            actuator.step(dt, setpoint).unwrap();
            let t = k as f64 * dt;
            let angle = actuator.true_angle_rad();
            peak = peak.max(angle);
            peak_voltage = peak_voltage.max(actuator.voltage_v().abs());
            if rise.is_nan() && angle >= 0.9 * setpoint {
                rise = t;
            }
            if (angle - setpoint).abs() > 0.02 * setpoint.abs() {
                settling = t;
            }
        }
        StepFigures {
            overshoot_percent: (peak - setpoint) / setpoint * 100.0,
            settling_time_2_percent_s: settling,
            rise_time_90_percent_s: rise,
            final_error_rad: setpoint - actuator.true_angle_rad(),
            peak_voltage_v: peak_voltage,
        }
    }

    #[test]
    fn linear_closed_loop_step_settles_to_the_setpoint() {
        for setpoint in [0.2, 0.5, 1.5] {
            let f = step_figures(MotorModel::nominal_linear(), setpoint, 1e-3, 4.0);
            eprintln!("linear, step {setpoint} rad: {f:?}");
            // Measured (0.2 and 0.5 rad): no overshoot, 2 % settling 0.64 s, |e(4 s)| < 1e-6 rad.
            // 1.5 rad saturates the servo (Kp · 1.5 = 12.7 V > 10 V) and is a little slower.
            assert!(f.overshoot_percent < 0.5, "{f:?}");
            assert!(f.settling_time_2_percent_s < 0.8, "{f:?}");
            assert!(f.final_error_rad.abs() < 1e-6 * setpoint, "{f:?}");
            assert!(f.peak_voltage_v <= 10.0);
        }
    }

    #[test]
    fn nonlinear_closed_loop_step_settles_within_the_stiction_dead_band() {
        let params = NonlinearMotorParams::NOMINAL;
        // No integral action: the motor stops where Kp |e| no longer beats the breakaway
        // friction, |e| < (K2 + K3) K8 / (K5 K6 Kp) = 7.4 mrad (0.42°).
        let band = params.stiction_dead_band_rad(ServoParams::NOMINAL.kp_v_per_rad);
        assert!((band - 7.37e-3).abs() < 1e-5, "{band}");
        for setpoint in [0.2, 0.5, 1.5] {
            let f = step_figures(MotorModel::Nonlinear(params), setpoint, 1e-3, 4.0);
            eprintln!("nonlinear, step {setpoint} rad: {f:?}");
            assert!(f.final_error_rad >= 0.0 && f.final_error_rad < band, "{f:?}");
            assert!(f.overshoot_percent < 0.5, "{f:?}");
            assert!(f.rise_time_90_percent_s < 0.8, "{f:?}");
        }
    }

    #[test]
    fn reset_reproduces_a_fresh_actuator() {
        let sensor = SensorParams { quantisation_step_rad: 1e-3, noise_sigma_rad: 5e-4 };
        let make = || {
            Actuator::new(
                MotorModel::nominal_nonlinear(),
                ServoParams::NOMINAL,
                sensor,
                stream_rng(3, 1),
                0.1,
            )
            .unwrap()
        };
        let run =
            |actuator: &mut Actuator| (0..300).map(|_| actuator.step(1e-3, 0.4).unwrap()).collect::<Vec<_>>();
        let mut a = make();
        let first = run(&mut a);
        a.reset(0.1).unwrap();
        assert_eq!(a, make());
        assert_eq!(run(&mut a), first);
        assert_eq!(a.reset(f64::NAN).unwrap_err().parameter(), Some("initial_angle"));
    }

    /// The nominal linear actuator with ideal sensors at rest at 0 rad.
    fn ideal_linear_at_zero() -> Actuator {
        Actuator::new(
            MotorModel::nominal_linear(),
            ServoParams::NOMINAL,
            SensorParams::IDEAL,
            stream_rng(0, 1),
            0.0,
        )
        .unwrap()
    }

    #[test]
    fn faulted_steps_change_nothing() {
        let mut a = ideal_linear_at_zero();
        a.step(1e-3, 0.3).unwrap();
        let before = a.clone();
        assert_eq!(a.step(1e-3, f64::NAN).unwrap_err().code(), "non_finite_setpoint");
        assert_eq!(a.step(-1e-3, 0.3).unwrap_err().code(), "invalid_time_step");
        assert_eq!(a.step_voltage(1e-3, f64::INFINITY).unwrap_err().code(), "non_finite_voltage");
        // A time step far beyond RK4's stability region overflows: refused.
        let mut blown = a.clone();
        let mut outcome = Ok(0.0);
        for _ in 0..200 {
            let snapshot = blown.clone();
            outcome = blown.step(50.0, 0.3);
            if outcome.is_err() {
                assert_eq!(blown, snapshot, "a faulted step must change nothing");
                break;
            }
        }
        assert_eq!(outcome.unwrap_err().code(), "non_finite_state");
        assert!(blown.voltage_v().is_finite() && blown.true_angle_rad().is_finite());
        assert_eq!(a, before);
    }

    #[test]
    fn voltage_mode_clips_to_the_card_range_and_hands_back_bumplessly() {
        let mut a = ideal_linear_at_zero();
        a.step_voltage(1e-3, 25.0).unwrap();
        assert_eq!(a.voltage_v(), 10.0);
        for _ in 0..99 {
            a.step_voltage(1e-3, 2.0).unwrap();
        }
        assert!(a.state().velocity_rad_s > 0.0);
        // Back to setpoint mode: the first servo update is Kp e, no derivative kick.
        let e = 1.0 - a.measured_angle_rad();
        a.step(1e-3, 1.0).unwrap();
        assert!((a.voltage_v() - 8.46373 * e).abs() < 1e-12);
    }
}
