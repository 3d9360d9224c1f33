//! The nonlinear BLDC motor model with Coulomb and Stribeck friction (thesis eq. 3.17–3.22,
//! table 3.3 point B; docs/design.md §4):
//!
//! ```text
//! ω' = −K1 ω − K2 sgn(ω) − K3 exp(−K4 |ω|) sgn(ω) + K5 i
//! i' =  K6 V − K7 ω − K8 i
//! θ' =  ω
//! ```
//!
//! (eq. 3.17–3.18 divided by `J` and `L_a`: `K1 = B/J`, `K2 = T_c/J`, `K3 = (T_s − T_c)/J`,
//! `K4 = α`, `K5 = K_t/J`, `K6 = 1/L_a`, `K7 = K_e/L_a`, `K8 = R_a/L_a`.) State `(θ rad,
//! ω rad/s, i A)`, input the armature voltage `V` (V).
//!
//! `sgn` is smoothed as `tanh(ω/ε)` ([`smooth_sign`]) so that fixed-step integration is stable.
//! Near `ω = 0` the friction then acts as a viscous term of rate `(K2 + K3)/ε` (1/s); explicit
//! RK4 is stable on it while `dt · (K1 + (K2 + K3)/ε) ≤ 2.785` ([`RK4_STABILITY_LIMIT`]). The
//! default [`DEFAULT_SIGN_EPSILON_RAD_S`] `= 1e-3 rad/s` gives `(K2 + K3)/ε ≈ 439 /s` for point
//! B: `dt · rate ≈ 0.44` at 1 kHz, a margin of about 6 (stable up to `dt ≈ 6 ms`, and still at 1 kHz
//! with every parameter 9 % off), while the motor in stiction creeps at most at about
//! `ε = 1 mrad/s`, i.e. the breakaway threshold `K2 + K3` is kept. With ε below about
//! `1.6e-4 rad/s` RK4 at 1 kHz no longer settles to rest (see the tests).

use super::error::{check_non_negative, check_positive, ActuatorError};
use super::state::MotorState;

/// Default smoothing of `sgn(ω)`, rad/s (see the module documentation for the reasons).
pub const DEFAULT_SIGN_EPSILON_RAD_S: f64 = 1e-3;

/// Real-axis stability limit of classical RK4: `|λ dt| ≤ 2.785293…` for `x' = −λ x`.
pub const RK4_STABILITY_LIMIT: f64 = 2.785_293_563_405_282;

/// `|u|` from which `tanh(u)` is `±1` in `f64`: `1 − tanh|u| = 2/(e^{2|u|} + 1) < 2⁻⁶²` there,
/// far below half the spacing of doubles below 1 (`2⁻⁵⁴`), so `±1` is the correctly rounded
/// value (and what glibc's and fdlibm's `tanh` return: their own branch for `|u| ≥ 22`).
pub const TANH_SATURATION: f64 = 22.0;

/// `sgn(x)` smoothed: `tanh(x / epsilon)`; odd, smooth, `|·| ≤ 1`, slope `1/epsilon` at 0.
/// `epsilon` is in the unit of `x` and must be `> 0`.
///
/// Beyond `|x / epsilon| ≥` [`TANH_SATURATION`] the value is exactly `±1`, returned without
/// calling `tanh` (the same bits: the motor runs there whenever `|ω| ≥ 22 ε`, i.e. almost always).
#[inline]
pub fn smooth_sign(x: f64, epsilon: f64) -> f64 {
    let u = x / epsilon;
    if u.abs() >= TANH_SATURATION {
        1.0_f64.copysign(u)
    } else {
        u.tanh()
    }
}

/// Parameters of the nonlinear model.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NonlinearMotorParams {
    /// `[K1, …, K8]`: K1 viscous friction 1/s, K2 Coulomb friction rad/s², K3 Stribeck excess
    /// friction rad/s², K4 Stribeck decay s/rad, K5 torque gain rad/(s²·A), K6 input gain A/(V·s),
    /// K7 back-EMF gain A/rad, K8 electrical rate 1/s.
    pub k: [f64; 8],
    /// Smoothing `ε` of `sgn(ω) ≈ tanh(ω/ε)`, rad/s (> 0; numerical, not physical).
    pub sign_epsilon_rad_s: f64,
}

impl NonlinearMotorParams {
    /// Table 3.3 point B, `K = [0.986, 0.3199, 0.119, 0.613, 18.791, 4.349, 4.965, 11.606]`,
    /// with ε = [`DEFAULT_SIGN_EPSILON_RAD_S`].
    pub const NOMINAL: NonlinearMotorParams = NonlinearMotorParams {
        k: [0.986, 0.3199, 0.119, 0.613, 18.791, 4.349, 4.965, 11.606],
        sign_epsilon_rad_s: DEFAULT_SIGN_EPSILON_RAD_S,
    };

    /// Stable names of `k[0..8]`.
    pub const NAMES: [&'static str; 8] = ["K1", "K2", "K3", "K4", "K5", "K6", "K7", "K8"];

    /// `Ok(self)` when everything is finite, the gains `K5, K6` and the electrical rate `K8` are
    /// `> 0`, the friction and back-EMF terms `K1, K2, K3, K4, K7` are `>= 0` and `ε > 0`.
    pub fn validate(self) -> Result<Self, ActuatorError> {
        for (index, (&value, name)) in self.k.iter().zip(Self::NAMES).enumerate() {
            if matches!(index, 4 | 5 | 7) {
                check_positive(name, value)?;
            } else {
                check_non_negative(name, value)?;
            }
        }
        check_positive("sign_epsilon", self.sign_epsilon_rad_s)?;
        Ok(self)
    }

    /// The same parameters with another smoothing ε (rad/s; unvalidated).
    pub fn with_sign_epsilon(self, sign_epsilon_rad_s: f64) -> Self {
        Self { sign_epsilon_rad_s, ..self }
    }

    /// `dx/dt` at `state` under `voltage_v` (V): `(ω rad/s, ω' rad/s², i' A/s)`.
    #[inline]
    pub fn derivative(&self, state: &MotorState, voltage_v: f64) -> MotorState {
        let [k1, k2, k3, k4, k5, k6, k7, k8] = self.k;
        let omega = state.velocity_rad_s;
        let current = state.current_a;
        let sign = smooth_sign(omega, self.sign_epsilon_rad_s);
        MotorState {
            angle_rad: omega,
            velocity_rad_s: -k1 * omega - (k2 + k3 * (-k4 * omega.abs()).exp()) * sign + k5 * current,
            current_a: k6 * voltage_v - k7 * omega - k8 * current,
        }
    }

    /// Largest RK4 time step that is stable on the friction near `ω = 0`:
    /// `RK4_STABILITY_LIMIT / (K1 + (K2 + K3)/ε)`, s.
    pub fn max_stable_time_step_s(&self) -> f64 {
        let [k1, k2, k3, ..] = self.k;
        RK4_STABILITY_LIMIT / (k1 + (k2 + k3) / self.sign_epsilon_rad_s)
    }

    /// Half-width of the stiction dead band of a proportional servo of gain `kp_v_per_rad`
    /// (V/rad) around its setpoint, rad: at rest the servo's current `K6 Kp e / K8` cannot
    /// overcome the breakaway friction `K2 + K3` while `|e| < (K2 + K3) K8 / (K5 K6 Kp)`.
    pub fn stiction_dead_band_rad(&self, kp_v_per_rad: f64) -> f64 {
        let [_, k2, k3, _, k5, k6, _, k8] = self.k;
        (k2 + k3) * k8 / (k5 * k6 * kp_v_per_rad)
    }
}

#[cfg(test)]
mod tests {
    use super::super::motor::MotorModel;
    use super::*;

    #[test]
    fn nominal_is_table_3_3_point_b_and_valid() {
        let p = NonlinearMotorParams::NOMINAL.validate().unwrap();
        assert_eq!(p.k, [0.986, 0.3199, 0.119, 0.613, 18.791, 4.349, 4.965, 11.606]);
        assert_eq!(p.sign_epsilon_rad_s, 1e-3);
        // The stability margin claimed in the module documentation.
        let dt_max = p.max_stable_time_step_s();
        assert!((6.0e-3..6.6e-3).contains(&dt_max), "{dt_max}");
    }

    #[test]
    fn validation_names_the_parameter() {
        let mut p = NonlinearMotorParams::NOMINAL;
        p.k[4] = 0.0;
        assert_eq!(p.validate().unwrap_err(), ActuatorError::NonPositive { parameter: "K5", value: 0.0 });
        let mut p = NonlinearMotorParams::NOMINAL;
        p.k[1] = -0.1;
        assert_eq!(p.validate().unwrap_err(), ActuatorError::Negative { parameter: "K2", value: -0.1 });
        let mut p = NonlinearMotorParams::NOMINAL;
        p.k[2] = 0.0; // no Stribeck effect is allowed
        assert!(p.validate().is_ok());
        let p = NonlinearMotorParams::NOMINAL.with_sign_epsilon(0.0);
        assert_eq!(p.validate().unwrap_err().parameter(), Some("sign_epsilon"));
        let p = NonlinearMotorParams::NOMINAL.with_sign_epsilon(f64::INFINITY);
        assert_eq!(p.validate().unwrap_err().code(), "non_finite");
    }

    #[test]
    fn smoothed_sign_is_continuous_odd_and_saturates() {
        let eps = DEFAULT_SIGN_EPSILON_RAD_S;
        assert_eq!(smooth_sign(0.0, eps), 0.0);
        // Lipschitz with constant 1/ε: no jump at 0, whatever the side.
        for &dx in &[1e-12, 1e-9, 1e-6, 1e-4] {
            let jump = smooth_sign(dx, eps) - smooth_sign(-dx, eps);
            assert!(jump > 0.0 && jump <= 2.0 * dx / eps * (1.0 + 1e-12), "dx {dx}: jump {jump}");
        }
        for k in -1000..1000 {
            let x = k as f64 * 1e-5;
            assert_eq!(smooth_sign(-x, eps), -smooth_sign(x, eps));
            assert!(smooth_sign(x + 1e-5, eps) >= smooth_sign(x, eps));
        }
        assert!((smooth_sign(10.0 * eps, eps) - 1.0).abs() < 1e-8);
        assert!((smooth_sign(-10.0 * eps, eps) + 1.0).abs() < 1e-8);
        // The whole right-hand side is continuous through ω = 0 as well.
        let p = NonlinearMotorParams::NOMINAL;
        let at =
            |w: f64| p.derivative(&MotorState { angle_rad: 0.0, velocity_rad_s: w, current_a: 0.01 }, 1.0);
        let step = (at(1e-9).velocity_rad_s - at(-1e-9).velocity_rad_s).abs();
        assert!(step < 1e-5, "{step}");
    }

    #[test]
    fn smooth_sign_is_tanh_bit_for_bit_including_the_saturated_range() {
        let eps = DEFAULT_SIGN_EPSILON_RAD_S;
        let mut checked = 0;
        // Dense around the saturation threshold and 0, and log-spaced up to 1e300.
        let threshold = TANH_SATURATION * eps;
        let mut values: Vec<f64> = (-20_000..=20_000).map(|k| threshold * (1.0 + k as f64 * 1e-6)).collect();
        values.extend((-4000..=4000).map(|k| k as f64 * 1e-5 * eps));
        values.extend((0..=3000).map(|k| 10f64.powf(-20.0 + k as f64 * 0.1)));
        values.extend([f64::MIN_POSITIVE, f64::MAX, f64::INFINITY, 19.0 * eps, 19.1 * eps, 21.999_999 * eps]);
        for &x in &values {
            for v in [x, -x] {
                let expected = (v / eps).tanh();
                assert_eq!(smooth_sign(v, eps).to_bits(), expected.to_bits(), "x = {v:e}");
                checked += 1;
            }
        }
        assert!(smooth_sign(f64::NAN, eps).is_nan());
        assert!(checked > 50_000);
        // The saturated value really is the correctly rounded tanh: 1 − tanh(22) < 2^-62.
        assert!(2.0 / ((2.0 * TANH_SATURATION).exp() + 1.0) < 2f64.powi(-62));
    }

    #[test]
    fn derivative_matches_the_equations_away_from_zero() {
        let p = NonlinearMotorParams::NOMINAL;
        let [k1, k2, k3, k4, k5, k6, k7, k8] = p.k;
        let state = MotorState { angle_rad: 0.3, velocity_rad_s: -2.0, current_a: 0.4 };
        let d = p.derivative(&state, 1.5);
        // tanh(−2/1e-3) = −1 in f64.
        let omega_dot = -k1 * -2.0 + k2 + k3 * (-k4 * 2.0_f64).exp() + k5 * 0.4;
        assert_eq!(d.angle_rad, -2.0);
        assert!((d.velocity_rad_s - omega_dot).abs() < 1e-12);
        assert!((d.current_a - (k6 * 1.5 + k7 * 2.0 - k8 * 0.4)).abs() < 1e-12);
    }

    /// Voltage `3 sin(2π t)` V held over 1 ms samples, 2 s from rest: the motor reverses twice
    /// and passes through stiction each time.
    fn sine_response(model: &MotorModel, substeps: usize) -> Vec<MotorState> {
        let dt = 1e-3;
        let mut state = MotorState::at_rest(0.0);
        let mut out = Vec::with_capacity(2000);
        for k in 0..2000 {
            let v = 3.0 * (2.0 * std::f64::consts::PI * k as f64 * dt).sin();
            for _ in 0..substeps {
                state = model.rk4_step(&state, v, dt / substeps as f64);
            }
            out.push(state);
        }
        out
    }

    #[test]
    fn rk4_at_1_khz_converges_to_a_10_khz_reference() {
        let model = MotorModel::Nonlinear(NonlinearMotorParams::NOMINAL);
        let coarse = sine_response(&model, 1);
        let reference = sine_response(&model, 10);
        let mut worst_angle = 0.0_f64;
        let mut worst_velocity = 0.0_f64;
        let mut reversals = 0;
        for (k, (a, b)) in coarse.iter().zip(&reference).enumerate() {
            worst_angle = worst_angle.max((a.angle_rad - b.angle_rad).abs());
            worst_velocity = worst_velocity.max((a.velocity_rad_s - b.velocity_rad_s).abs());
            if k > 0 && reference[k - 1].velocity_rad_s * b.velocity_rad_s < 0.0 {
                reversals += 1;
            }
        }
        eprintln!("1 kHz vs 10 kHz: max |Δθ| = {worst_angle:e} rad, max |Δω| = {worst_velocity:e} rad/s");
        assert!(reversals >= 2, "the test must cross ω = 0 ({reversals} reversals)");
        let peak_angle = reference.iter().map(|s| s.angle_rad.abs()).fold(0.0, f64::max);
        assert!(peak_angle > 0.1, "{peak_angle}");
        // Measured: 2.5e-5 rad and 1.5e-4 rad/s (all of it near the reversals).
        assert!(worst_angle < 1e-4, "max |Δθ| = {worst_angle:e} rad");
        assert!(worst_velocity < 1e-3, "max |Δω| = {worst_velocity:e} rad/s");
        // And a 20 kHz reference agrees with the 10 kHz one far better (the error shrinks).
        let finer = sine_response(&model, 20);
        let fine_error = reference.iter().zip(&finer).map(|(a, b)| (a.angle_rad - b.angle_rad).abs());
        let fine_error = fine_error.fold(0.0, f64::max);
        eprintln!("10 kHz vs 20 kHz: max |Δθ| = {fine_error:e} rad");
        assert!(fine_error < worst_angle / 50.0, "{fine_error:e} vs {worst_angle:e}");
    }

    /// Free run-down from 0.5 rad/s at `V = 0` and 1 kHz; returns max |ω| over the last 1.5 s.
    fn residual_velocity_after_run_down(epsilon: f64) -> f64 {
        let model = MotorModel::Nonlinear(NonlinearMotorParams::NOMINAL.with_sign_epsilon(epsilon));
        let mut state = MotorState { angle_rad: 0.0, velocity_rad_s: 0.5, current_a: 0.0 };
        let mut tail = 0.0_f64;
        for k in 0..3000 {
            state = model.rk4_step(&state, 0.0, 1e-3);
            if k >= 1500 {
                tail = tail.max(state.velocity_rad_s.abs());
            }
        }
        tail
    }

    #[test]
    fn default_epsilon_comes_to_rest_and_too_small_an_epsilon_does_not() {
        // Default ε: the motor stops (|ω| decays to ~1e-10 rad/s).
        let default_tail = residual_velocity_after_run_down(DEFAULT_SIGN_EPSILON_RAD_S);
        assert!(default_tail < 1e-8, "{default_tail:e}");
        // ε = 5e-5 rad/s puts dt·(K2+K3)/ε ≈ 8.8 beyond the RK4 limit: a spurious motion remains.
        let small_tail = residual_velocity_after_run_down(5e-5);
        eprintln!("run-down residual |ω|: ε = 1e-3: {default_tail:e} rad/s, ε = 5e-5: {small_tail:e} rad/s");
        assert!(small_tail > 1e-6, "{small_tail:e}");
    }
}
