//! The inverse of the nominal actuator for the model-based feedforward
//! ([`Feedforward`](super::Feedforward)): the armature voltage a motor model needs to follow a
//! joint trajectory ([`flat_voltage_v`]), and the servo error that makes the PD servo output that
//! voltage ([`ServoInverse`]).
//!
//! **Motor (flatness).** The angle `θ` is a flat output of both motor models: the current and the
//! voltage follow from `θ' = ω`, `θ'' = α`, `θ''' = j` algebraically.
//!
//! ```text
//! linear (eq. 3.3–3.4):    i = (J α + b ω) / K,                 i' = (J j + b α) / K
//!                          V = L i' + R i + K ω                                          V
//! nonlinear (eq. 3.21–22): F(ω) = (K2 + K3 exp(−K4 |ω|)) tanh(ω/ε_ff)                    rad/s²
//!                          i = (α + K1 ω + F(ω)) / K5,          i' = (j + K1 α + F'(ω) α) / K5
//!                          V = (i' + K7 ω + K8 i) / K6                                   V
//! F'(ω) = (K2 + K3 exp(−K4 |ω|)) (1 − tanh²(ω/ε_ff)) / ε_ff − K3 K4 exp(−K4 |ω|) |tanh(ω/ε_ff)|
//! ```
//!
//! The sign is smoothed with the feedforward's own `ε_ff` (not the model's): at a velocity
//! reversal the Coulomb and Stribeck friction flip, and inverting a sharp flip would demand a
//! voltage pulse of about `(K2 + K3) α / (K5 K6 ε)` (6.4 V at `ε` = 1 mrad/s and α = 1.2 rad/s²)
//! lasting `ε/α` (1 ms), whose timing no real joint would match.
//!
//! **Servo (exact discrete inverse).** The servo of [`ServoParams`] computes, once per period `dt`,
//! `d_k = a d_{k−1} + c (e_k − e_{k−1})` and `V_k = Kp e_k + Kd d_k`, with `a = exp(−dt/τ)` and
//! `c = (1 − a)/dt`. Given the wanted `V_k`, the error is the unique solution of that linear
//! equation,
//!
//! ```text
//! e_k = (V_k − Kd a d_{k−1} + Kd c e_{k−1}) / (Kp + Kd c)                                rad
//! ```
//!
//! after which `d_k` is updated as the servo does. It is exact (the derivative filter included)
//! for any `dt`, and the servo is linear, so the feedforward error adds to whatever else the servo
//! sees (the joint's tracking error, the feedback correction): the servo's voltage is exactly
//! `V_k` plus its response to the rest, until it saturates at `±V_max`. The inverse is stable: its
//! pole is the servo's zero, `z = (Kp a + Kd c) / (Kp + Kd c) ∈ (0, 1)` for `Kp > 0` (at 1 kHz with
//! table 3.1's gains and `τ` = 10 ms, `z` = 0.99112, near `exp(s dt)` for the continuous zero
//! `s = −Kp/(Kp τ + Kd)` = −8.92 /s),
//! so a bounded voltage gives a bounded error, at most `V_max / Kp` (1.18 rad for ±10 V).

use crate::actuator::{smooth_sign, MotorModel, ServoParams};

use super::setpoint_derivatives::Derivatives;

/// The voltage (V) with which `model` follows a trajectory with the derivatives `d` (rad/s,
/// rad/s², rad/s³), unsaturated; the nonlinear model's `sgn` smoothed with `sign_epsilon_rad_s`
/// (rad/s, `> 0`) instead of the model's own ε. See the module documentation.
pub(crate) fn flat_voltage_v(model: &MotorModel, sign_epsilon_rad_s: f64, d: &Derivatives) -> f64 {
    let (omega, alpha, jerk) = (d.velocity_rad_s, d.acceleration_rad_s2, d.jerk_rad_s3);
    match model {
        MotorModel::Linear(p) => {
            let current = (p.j * alpha + p.b * omega) / p.k;
            let current_rate = (p.j * jerk + p.b * alpha) / p.k;
            p.l * current_rate + p.r * current + p.k * omega
        }
        MotorModel::Nonlinear(p) => {
            let [k1, k2, k3, k4, k5, k6, k7, k8] = p.k;
            let sign = smooth_sign(omega, sign_epsilon_rad_s);
            let stribeck = k3 * (-k4 * omega.abs()).exp();
            let friction = (k2 + stribeck) * sign;
            let friction_slope =
                (k2 + stribeck) * (1.0 - sign * sign) / sign_epsilon_rad_s - k4 * stribeck * sign.abs();
            let current = (alpha + k1 * omega + friction) / k5;
            let current_rate = (jerk + k1 * alpha + friction_slope * alpha) / k5;
            (current_rate + k7 * omega + k8 * current) / k6
        }
    }
}

/// The exact discrete inverse of the PD servo and the servo's filter state as driven by the
/// errors it produced. Copy: a tentative step can be made on a copy.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct ServoInverse {
    /// `Kp`, V/rad (`> 0`).
    kp: f64,
    /// `Kd`, V·s/rad.
    kd: f64,
    /// Derivative filter `τ`, s.
    tau_s: f64,
    /// The `dt` (s) of the cached coefficients (0 before the first step).
    cached_dt_s: f64,
    /// `a = exp(−dt/τ)`.
    pole: f64,
    /// `c = (1 − a)/dt`, 1/s.
    rate_gain_per_s: f64,
    /// `e_{k−1}`, rad.
    previous_error_rad: f64,
    /// `d_{k−1}`, rad/s.
    error_rate_rad_s: f64,
}

impl ServoInverse {
    /// The inverse of the servo `params` (validated, `Kp > 0`), with the state of [`reset`](Self::reset).
    pub fn new(params: &ServoParams) -> Self {
        ServoInverse {
            kp: params.kp_v_per_rad,
            kd: params.kd_v_s_per_rad,
            tau_s: params.derivative_filter_tau_s,
            cached_dt_s: 0.0,
            pole: 0.0,
            rate_gain_per_s: 0.0,
            previous_error_rad: 0.0,
            error_rate_rad_s: 0.0,
        }
    }

    /// Previous error and error rate 0: the state of a servo whose last error was 0 and which had
    /// been at rest (or has just made its bumpless first update with this error 0).
    pub fn reset(&mut self) {
        self.previous_error_rad = 0.0;
        self.error_rate_rad_s = 0.0;
    }

    /// The servo error, rad, that makes the servo output `voltage_v` (V) at this update, `dt_s` (s,
    /// `> 0`) after the previous one; advances the filter state. May be non-finite for absurd
    /// inputs (the caller checks and discards the copy).
    pub fn step(&mut self, dt_s: f64, voltage_v: f64) -> f64 {
        if dt_s != self.cached_dt_s {
            self.pole = if self.tau_s == 0.0 { 0.0 } else { (-dt_s / self.tau_s).exp() };
            self.rate_gain_per_s = (1.0 - self.pole) / dt_s;
            self.cached_dt_s = dt_s;
        }
        let (a, c) = (self.pole, self.rate_gain_per_s);
        let error = (voltage_v - self.kd * a * self.error_rate_rad_s + self.kd * c * self.previous_error_rad)
            / (self.kp + self.kd * c);
        self.error_rate_rad_s = a * self.error_rate_rad_s + c * (error - self.previous_error_rad);
        self.previous_error_rad = error;
        error
    }

    /// The error of the last step, rad.
    #[cfg(test)]
    pub fn error_rad(&self) -> f64 {
        self.previous_error_rad
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::actuator::{LinearMotorParams, MotorState, NonlinearMotorParams, Servo};

    fn derivatives(velocity_rad_s: f64, acceleration_rad_s2: f64, jerk_rad_s3: f64) -> Derivatives {
        Derivatives { velocity_rad_s, acceleration_rad_s2, jerk_rad_s3 }
    }

    /// The flat voltage must make the model's own derivative reproduce (α, j) along the state
    /// (θ, ω, i) it implies: i from the ω' equation, then i' from the i' equation.
    #[test]
    fn flat_voltage_reproduces_the_models_derivatives() {
        let eps = 0.03;
        let nonlinear = NonlinearMotorParams::NOMINAL.with_sign_epsilon(eps);
        for model in [MotorModel::Linear(LinearMotorParams::NOMINAL), MotorModel::Nonlinear(nonlinear)] {
            for &(w, a, j) in &[(0.6, -0.3, 2.0), (-0.4, 1.2, -2.4), (0.01, 1.2, 0.0), (0.0, -0.5, 0.7)] {
                let d = derivatives(w, a, j);
                let v = flat_voltage_v(&model, eps, &d);
                // The current i that gives ω' = α at ω: solve the linear ω' equation in i.
                let at = |i: f64| {
                    model.derivative(&MotorState { angle_rad: 0.0, velocity_rad_s: w, current_a: i }, v)
                };
                let (r0, r1) = (at(0.0).velocity_rad_s, at(1.0).velocity_rad_s);
                let current = (a - r0) / (r1 - r0);
                let rates = at(current);
                assert!((rates.velocity_rad_s - a).abs() < 1e-12, "{}: {rates:?}", model.kind());
                // Chain rule: j = dω'/dt = ∂ω'/∂ω α + ∂ω'/∂i i'.
                let h = 1e-7;
                let dw = |omega: f64| {
                    model
                        .derivative(
                            &MotorState { angle_rad: 0.0, velocity_rad_s: omega, current_a: current },
                            v,
                        )
                        .velocity_rad_s
                };
                let slope_w = (dw(w + h) - dw(w - h)) / (2.0 * h);
                let jerk = slope_w * a + (r1 - r0) * rates.current_a;
                assert!((jerk - j).abs() < 1e-5, "{} at {d:?}: jerk {jerk} vs {j}", model.kind());
            }
        }
    }

    #[test]
    fn servo_inverse_is_exact_against_the_servo() {
        let dt = 1e-3;
        for tau in [0.0, 0.01] {
            let params = ServoParams { derivative_filter_tau_s: tau, ..ServoParams::NOMINAL };
            let mut inverse = ServoInverse::new(&params);
            let mut servo = Servo::new(params).unwrap();
            // The servo's bumpless first update with error 0, as after the controller's reset.
            servo.update(dt, 0.0, 0.0).unwrap();
            let mut worst = 0.0_f64;
            for k in 1..2000 {
                let wanted = 3.0 * (k as f64 * 7e-3).sin() + if k > 900 { 2.0 } else { 0.0 };
                let error = inverse.step(dt, wanted);
                let got = servo.update(dt, error, 0.0).unwrap();
                worst = worst.max((got - wanted).abs());
            }
            assert!(worst < 1e-12, "τ = {tau}: worst voltage error {worst:e} V");
        }
    }

    #[test]
    fn servo_inverse_pole_is_the_servo_zero() {
        // Constant voltage: the error converges to V / Kp geometrically with ratio z.
        let dt = 1e-3;
        let p = ServoParams::NOMINAL;
        let mut inverse = ServoInverse::new(&p);
        let target = 1.0 / p.kp_v_per_rad;
        let gaps: Vec<f64> = (0..3000).map(|_| (inverse.step(dt, 1.0) - target).abs()).collect();
        let a = (-dt / p.derivative_filter_tau_s).exp();
        let c = (1.0 - a) / dt;
        let z = (p.kp_v_per_rad * a + p.kd_v_s_per_rad * c) / (p.kp_v_per_rad + p.kd_v_s_per_rad * c);
        assert!((z - 0.99112).abs() < 1e-5, "{z}");
        let ratio = gaps[2000] / gaps[1999];
        assert!((ratio - z).abs() < 1e-3, "ratio {ratio} vs z {z}");
        assert!((inverse.error_rad() - target).abs() < 1e-9);
    }
}
