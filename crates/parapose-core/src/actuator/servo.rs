//! The actuators' built-in PD servo (thesis eq. 3.24, table 3.1; docs/design.md §4): angle setpoint
//! → armature voltage, discrete-time.
//!
//! Once per sample period `dt` (the voltage is then held, zero-order hold):
//!
//! ```text
//! e_k = θ_setpoint,k − θ_measured,k                          rad
//! d_k = a d_{k−1} + (1 − a) (e_k − e_{k−1}) / dt,  a = exp(−dt/τ)   rad/s
//! V_k = clamp(Kp e_k + Kd d_k, −V_max, V_max)                 V
//! ```
//!
//! The derivative acts on the **error** (setpoint rate included), as eq. 3.24 writes it:
//! derivative-on-measurement would drop the `Kd θ'_setpoint` feedforward that the tracking
//! results of the thesis rely on (docs/design.md §4). `d` is the error rate through the first-order
//! filter `1/(τ s + 1)`, discretised exactly for an error that is linear over each sample; `τ = 0`
//! gives the plain backward difference. The first update after a reset is bumpless: the filter
//! starts from the first error (`e_{−1} = e_0`, `d_{−1} = 0`), so a large initial error gives
//! `V_0 = Kp e_0` and no derivative kick. A non-finite input is refused with an
//! [`ActuatorFault`] and leaves the servo unchanged: the output is never NaN.
//!
//! Default filter time constant [`DEFAULT_DERIVATIVE_FILTER_TAU_S`] = 10 ms: the derivative
//! filter of Simulink's PID block (filter coefficient N = 100 /s), which the thesis identified
//! the servo with; its corner (100 rad/s) is ~6× above the closed-loop poles of the servoed
//! table-3.1 motor (`s ≈ −7.3` and `−9.2 ± 12.4j` /s unfiltered; `−6.8`, `−8.4 ± 13.5j` and `−102`
//! with the filter), and at 1 kHz it averages the error difference over ~10
//! samples, so one ADC quantisation step `q` moves the voltage by at most `Kd q / τ` (0.13 V for
//! q = 1.5 mrad) instead of `Kd q / dt` (1.3 V).

use super::error::{check_non_negative, check_positive, ActuatorError, ActuatorFault};

/// Default derivative filter time constant, s (see the module documentation).
pub const DEFAULT_DERIVATIVE_FILTER_TAU_S: f64 = 0.01;

/// Default output saturation, V: the ±10 V analog output range of the data-acquisition card.
pub const DEFAULT_VOLTAGE_LIMIT_V: f64 = 10.0;

/// Parameters of the PD servo.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ServoParams {
    /// Proportional gain `Kp`, V/rad (>= 0).
    pub kp_v_per_rad: f64,
    /// Derivative gain `Kd`, V·s/rad (>= 0).
    pub kd_v_s_per_rad: f64,
    /// Output saturation `V_max`: the voltage is clamped to `[−V_max, V_max]`, V (> 0).
    pub voltage_limit_v: f64,
    /// Time constant `τ` of the first-order filter on the error rate, s (>= 0; 0 = unfiltered).
    pub derivative_filter_tau_s: f64,
}

impl ServoParams {
    /// Table 3.1: `Kp = 8.46373 V/rad`, `Kd = 0.86471 V·s/rad`, ±10 V, τ = 10 ms.
    pub const NOMINAL: ServoParams = ServoParams {
        kp_v_per_rad: 8.46373,
        kd_v_s_per_rad: 0.86471,
        voltage_limit_v: DEFAULT_VOLTAGE_LIMIT_V,
        derivative_filter_tau_s: DEFAULT_DERIVATIVE_FILTER_TAU_S,
    };

    /// `Ok(self)` when everything is finite, `Kp, Kd, τ >= 0` and `V_max > 0`.
    pub fn validate(self) -> Result<Self, ActuatorError> {
        check_non_negative("kp", self.kp_v_per_rad)?;
        check_non_negative("kd", self.kd_v_s_per_rad)?;
        check_positive("voltage_limit", self.voltage_limit_v)?;
        check_non_negative("derivative_filter_tau", self.derivative_filter_tau_s)?;
        Ok(self)
    }
}

impl Default for ServoParams {
    fn default() -> Self {
        Self::NOMINAL
    }
}

/// A PD servo with its filter state. Copy: a tentative update can be made on a copy.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Servo {
    params: ServoParams,
    previous_error_rad: f64,
    error_rate_rad_s: f64,
    voltage_v: f64,
    saturated: bool,
    started: bool,
    /// The filter factor `a = exp(−dt/τ)` of the last update's `dt` (cached: the sample period of
    /// a run is constant); `dt = 0` (never a valid step) until the first update.
    filter_dt_s: f64,
    filter_a: f64,
}

impl Servo {
    /// A servo at rest (no previous error, zero voltage) with validated `params`.
    pub fn new(params: ServoParams) -> Result<Self, ActuatorError> {
        Ok(Self {
            params: params.validate()?,
            previous_error_rad: 0.0,
            error_rate_rad_s: 0.0,
            voltage_v: 0.0,
            saturated: false,
            started: false,
            filter_dt_s: 0.0,
            filter_a: 0.0,
        })
    }

    /// The parameters.
    pub fn params(&self) -> &ServoParams {
        &self.params
    }

    /// Forget the filter state and the output: the next update is a bumpless first update.
    pub fn reset(&mut self) {
        self.previous_error_rad = 0.0;
        self.error_rate_rad_s = 0.0;
        self.voltage_v = 0.0;
        self.saturated = false;
        self.started = false;
        self.filter_dt_s = 0.0;
        self.filter_a = 0.0;
    }

    /// The voltage of the last update (held until the next), V; 0 before the first update.
    pub fn voltage_v(&self) -> f64 {
        self.voltage_v
    }

    /// True when the last update was clipped to `±V_max`.
    pub fn saturated(&self) -> bool {
        self.saturated
    }

    /// The filtered error rate `d` of the last update, rad/s.
    pub fn error_rate_rad_s(&self) -> f64 {
        self.error_rate_rad_s
    }

    /// One servo update `dt_s` (s) after the previous one (the period over which the returned
    /// voltage will be held): setpoint and measured angle in rad, voltage in V, always within
    /// `±V_max`. Non-finite inputs or a non-positive `dt_s` give a fault and change nothing.
    pub fn update(&mut self, dt_s: f64, setpoint_rad: f64, measured_rad: f64) -> Result<f64, ActuatorFault> {
        if !(dt_s.is_finite() && dt_s > 0.0) {
            return Err(ActuatorFault::InvalidTimeStep { dt_s });
        }
        if !setpoint_rad.is_finite() {
            return Err(ActuatorFault::NonFiniteSetpoint { actuator: None, value_rad: setpoint_rad });
        }
        if !measured_rad.is_finite() {
            return Err(ActuatorFault::NonFiniteMeasurement { actuator: None, value_rad: measured_rad });
        }
        let error = setpoint_rad - measured_rad;
        let a = if dt_s == self.filter_dt_s {
            self.filter_a
        } else {
            (-dt_s / self.params.derivative_filter_tau_s).exp()
        };
        let rate = if self.started {
            a * self.error_rate_rad_s + (1.0 - a) * (error - self.previous_error_rad) / dt_s
        } else {
            0.0
        };
        // Finite inputs can still overflow (e.g. |e| ~ 1e308 or dt ~ 1e-320): refuse, do not clip NaN.
        if !(error.is_finite() && rate.is_finite()) {
            return Err(ActuatorFault::NonFiniteState { actuator: None });
        }
        let raw = self.params.kp_v_per_rad * error + self.params.kd_v_s_per_rad * rate;
        let limit = self.params.voltage_limit_v;
        let voltage = raw.clamp(-limit, limit);
        self.previous_error_rad = error;
        self.error_rate_rad_s = rate;
        self.voltage_v = voltage;
        self.saturated = raw.abs() > limit;
        self.started = true;
        self.filter_dt_s = dt_s;
        self.filter_a = a;
        Ok(voltage)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn nominal() -> Servo {
        Servo::new(ServoParams::NOMINAL).unwrap()
    }

    #[test]
    fn validation_names_the_parameter() {
        let mut p = ServoParams::NOMINAL;
        p.voltage_limit_v = 0.0;
        assert_eq!(Servo::new(p).unwrap_err().parameter(), Some("voltage_limit"));
        let mut p = ServoParams::NOMINAL;
        p.kd_v_s_per_rad = f64::NAN;
        assert_eq!(Servo::new(p).unwrap_err().code(), "non_finite");
        let mut p = ServoParams::NOMINAL;
        p.derivative_filter_tau_s = -1e-3;
        assert_eq!(Servo::new(p).unwrap_err().parameter(), Some("derivative_filter_tau"));
    }

    #[test]
    fn saturates_at_plus_minus_10_v_and_at_a_configured_limit() {
        let mut servo = nominal();
        // Kp · 2 rad = 16.9 V > 10 V.
        assert_eq!(servo.update(1e-3, 2.0, 0.0).unwrap(), 10.0);
        assert!(servo.saturated());
        let mut servo = nominal();
        assert_eq!(servo.update(1e-3, -2.0, 0.0).unwrap(), -10.0);
        // Inside the range: exactly Kp e.
        let mut servo = nominal();
        let v = servo.update(1e-3, 0.5, 0.1).unwrap();
        assert!((v - 8.46373 * 0.4).abs() < 1e-12 && !servo.saturated());
        // A configured limit of 5 V.
        let mut servo = Servo::new(ServoParams { voltage_limit_v: 5.0, ..ServoParams::NOMINAL }).unwrap();
        assert_eq!(servo.update(1e-3, 1.0, 0.0).unwrap(), 5.0);
        // The derivative alone can saturate too: a jump of the error after the first update.
        assert_eq!(servo.update(1e-3, -1.0, 0.0).unwrap(), -5.0);
    }

    #[test]
    fn first_update_is_bumpless_and_later_steps_kick_through_the_filter() {
        let mut servo = nominal();
        // A large initial error: no derivative kick.
        let v0 = servo.update(1e-3, 0.3, 0.0).unwrap();
        assert_eq!(v0, 8.46373 * 0.3);
        assert_eq!(servo.error_rate_rad_s(), 0.0);
        // Constant error: the derivative stays zero.
        assert_eq!(servo.update(1e-3, 0.3, 0.0).unwrap(), v0);
        // A setpoint step of 0.1 rad later: derivative on the error, filtered:
        // d = (1 − e^{−dt/τ}) Δe / dt, then decaying by e^{−dt/τ} per sample.
        let a = (-1e-3_f64 / 0.01).exp();
        servo.update(1e-3, 0.4, 0.0).unwrap();
        let expected = (1.0 - a) * 0.1 / 1e-3;
        assert!((servo.error_rate_rad_s() - expected).abs() < 1e-9, "{}", servo.error_rate_rad_s());
        servo.update(1e-3, 0.4, 0.0).unwrap();
        assert!((servo.error_rate_rad_s() - a * expected).abs() < 1e-9);
        // After a reset, bumpless again.
        servo.reset();
        assert_eq!(servo.voltage_v(), 0.0);
        assert_eq!(servo.update(1e-3, 1.0, 0.9).unwrap(), 8.46373 * (1.0 - 0.9));
    }

    #[test]
    fn error_rate_follows_a_setpoint_ramp() {
        // Setpoint ramp of 0.5 rad/s, measurement fixed: d → 0.5 rad/s, V → Kp e + Kd · 0.5.
        let mut servo = nominal();
        let dt = 1e-3;
        let mut v = 0.0;
        for k in 0..200 {
            v = servo.update(dt, 0.5 * k as f64 * dt, 0.0).unwrap();
        }
        let e = 0.5 * 199.0 * dt;
        assert!((servo.error_rate_rad_s() - 0.5).abs() < 1e-6, "{}", servo.error_rate_rad_s());
        assert!((v - (8.46373 * e + 0.86471 * 0.5)).abs() < 1e-5);
        // Unfiltered (τ = 0): the backward difference, exact from the second update on.
        let mut servo =
            Servo::new(ServoParams { derivative_filter_tau_s: 0.0, ..ServoParams::NOMINAL }).unwrap();
        servo.update(dt, 0.0, 0.0).unwrap();
        servo.update(dt, 0.5 * dt, 0.0).unwrap();
        assert!((servo.error_rate_rad_s() - 0.5).abs() < 1e-9);
    }

    #[test]
    fn non_finite_inputs_fault_and_leave_the_servo_unchanged() {
        let mut servo = nominal();
        servo.update(1e-3, 0.2, 0.0).unwrap();
        let before = servo;
        for (setpoint, measured, code) in [
            (f64::NAN, 0.0, "non_finite_setpoint"),
            (f64::INFINITY, 0.0, "non_finite_setpoint"),
            (0.0, f64::NAN, "non_finite_measurement"),
            (0.0, f64::NEG_INFINITY, "non_finite_measurement"),
        ] {
            let fault = servo.update(1e-3, setpoint, measured).unwrap_err();
            assert_eq!(fault.code(), code);
            assert_eq!(servo, before, "a faulted update must change nothing");
        }
        assert_eq!(servo.update(0.0, 0.0, 0.0).unwrap_err().code(), "invalid_time_step");
        assert_eq!(servo.update(f64::NAN, 0.0, 0.0).unwrap_err().code(), "invalid_time_step");
        // Finite but overflowing: refused, never NaN.
        let fault = servo.update(1e-300, 1e308, -1e308).unwrap_err();
        assert_eq!(fault.code(), "non_finite_state");
        assert_eq!(servo, before);
        assert!(servo.voltage_v().is_finite());
    }
}
