//! The linear BLDC motor model (thesis eq. 3.3–3.4, table 3.1; docs/design.md §4):
//!
//! ```text
//! J θ'' + b θ' = K i            (torque, K = K_t)
//! L i'  + R i  = V − K θ'       (armature, K = K_e)
//! Θ(s)/V(s) = K / (J L s³ + (J R + b L) s² + (b R + K²) s)
//! ```
//!
//! State `(θ rad, ω = θ' rad/s, i A)`, input the armature voltage `V` (V).

use super::error::{check_non_negative, check_positive, ActuatorError};
use super::state::MotorState;

/// Parameters of the linear model. `K` is both the torque and the back-EMF constant (table 3.1
/// identifies `K_t = K_e`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LinearMotorParams {
    /// Torque and back-EMF constant `K`, N·m/A = V·s/rad (> 0).
    pub k: f64,
    /// Rotor (and reflected load) inertia `J`, kg·m² (> 0).
    pub j: f64,
    /// Viscous friction `b`, N·m·s/rad (>= 0).
    pub b: f64,
    /// Armature inductance `L`, H (> 0).
    pub l: f64,
    /// Armature resistance `R`, Ω (>= 0).
    pub r: f64,
}

impl LinearMotorParams {
    /// Table 3.1 as identified (not the rounded eq. 3.26): `K = 0.93930, J = 0.00619,
    /// b = 0.15977, L = 0.73001, R = 0.00689`.
    pub const NOMINAL: LinearMotorParams =
        LinearMotorParams { k: 0.93930, j: 0.00619, b: 0.15977, l: 0.73001, r: 0.00689 };

    /// The parameters as `[K, J, b, L, R]` (the order of [`Self::NAMES`]).
    pub fn to_array(&self) -> [f64; 5] {
        [self.k, self.j, self.b, self.l, self.r]
    }

    /// Parameters from `[K, J, b, L, R]` (unvalidated; see [`Self::validate`]).
    pub fn from_array(values: [f64; 5]) -> Self {
        let [k, j, b, l, r] = values;
        Self { k, j, b, l, r }
    }

    /// Stable names of the parameters in the order of [`Self::to_array`].
    pub const NAMES: [&'static str; 5] = ["K", "J", "b", "L", "R"];

    /// `Ok(self)` when every parameter is finite, `K, J, L > 0` and `b, R >= 0`.
    pub fn validate(self) -> Result<Self, ActuatorError> {
        check_positive("K", self.k)?;
        check_positive("J", self.j)?;
        check_non_negative("b", self.b)?;
        check_positive("L", self.l)?;
        check_non_negative("R", self.r)?;
        Ok(self)
    }

    /// `dx/dt` at `state` under `voltage_v` (V): `(ω rad/s, ω' rad/s², i' A/s)`.
    #[inline]
    pub fn derivative(&self, state: &MotorState, voltage_v: f64) -> MotorState {
        let omega = state.velocity_rad_s;
        let current = state.current_a;
        MotorState {
            angle_rad: omega,
            velocity_rad_s: (self.k * current - self.b * omega) / self.j,
            current_a: (voltage_v - self.k * omega - self.r * current) / self.l,
        }
    }

    /// Steady angular velocity under a constant voltage, `K V / (b R + K²)`, rad/s.
    pub fn steady_velocity_rad_s(&self, voltage_v: f64) -> f64 {
        self.k * voltage_v / (self.b * self.r + self.k * self.k)
    }

    /// Coefficients `[a3, a2, a1]` of the denominator `a3 s³ + a2 s² + a1 s` of `Θ/V`:
    /// `[J L, J R + b L, b R + K²]` (numerator `K`).
    pub fn transfer_denominator(&self) -> [f64; 3] {
        [self.j * self.l, self.j * self.r + self.b * self.l, self.b * self.r + self.k * self.k]
    }
}

#[cfg(test)]
mod tests {
    use super::super::motor::MotorModel;
    use super::super::state::MotorState;
    use super::*;

    /// Closed-form angle of the nominal linear motor after a voltage step `v` at `t = 0` from rest.
    ///
    /// `Θ(s) = (K V / a3) / (s² (s² + 2σ s + ωn²))` with `2σ = a2 / a3`, `ωn² = a1 / a3`. Partial
    /// fractions: `1/(s² Q) = 1/(ωn² s²) − 2σ/(ωn⁴ s) + (2σ s + 4σ² − ωn²)/(ωn⁴ Q)`, so for the
    /// underdamped case (`ωd² = ωn² − σ² > 0`):
    /// `θ(t) = K V/(a3 ωn⁴) [ωn² t − 2σ + e^{−σt}(2σ cos ωd t + (2σ² − ωn²)/ωd sin ωd t)]`.
    fn exact_step_angle(p: &LinearMotorParams, v: f64, t: f64) -> f64 {
        let [a3, a2, a1] = p.transfer_denominator();
        let sigma = a2 / (2.0 * a3);
        let wn2 = a1 / a3;
        let wd2 = wn2 - sigma * sigma;
        assert!(wd2 > 0.0, "the closed form below is for the underdamped case");
        let wd = wd2.sqrt();
        let (s, c) = (wd * t).sin_cos();
        p.k * v / (a3 * wn2 * wn2)
            * (wn2 * t - 2.0 * sigma
                + (-sigma * t).exp() * (2.0 * sigma * c + (2.0 * sigma * sigma - wn2) / wd * s))
    }

    fn simulate_step(model: &MotorModel, v: f64, dt: f64, t_end: f64) -> MotorState {
        let steps = (t_end / dt).round() as usize;
        let mut state = MotorState::at_rest(0.0);
        for _ in 0..steps {
            state = model.rk4_step(&state, v, dt);
        }
        state
    }

    #[test]
    fn nominal_is_table_3_1_and_valid() {
        let p = LinearMotorParams::NOMINAL.validate().unwrap();
        assert_eq!(p.to_array(), [0.93930, 0.00619, 0.15977, 0.73001, 0.00689]);
        assert_eq!(LinearMotorParams::from_array(p.to_array()), p);
    }

    #[test]
    fn validation_names_the_parameter() {
        let mut p = LinearMotorParams::NOMINAL;
        p.j = 0.0;
        assert_eq!(p.validate().unwrap_err(), ActuatorError::NonPositive { parameter: "J", value: 0.0 });
        let mut p = LinearMotorParams::NOMINAL;
        p.b = -0.1;
        assert_eq!(p.validate().unwrap_err().parameter(), Some("b"));
        let mut p = LinearMotorParams::NOMINAL;
        p.l = f64::NAN;
        assert_eq!(p.validate().unwrap_err().code(), "non_finite");
        let mut p = LinearMotorParams::NOMINAL;
        p.r = 0.0; // a superconducting armature is allowed
        assert!(p.validate().is_ok());
    }

    #[test]
    fn voltage_step_matches_the_closed_form_and_steady_velocity() {
        let p = LinearMotorParams::NOMINAL;
        let model = MotorModel::Linear(p);
        let v = 2.0;
        // The closed form itself: θ(0) = 0, θ'(0) = 0 and θ ~ ω_ss t − const for large t.
        assert!(exact_step_angle(&p, v, 0.0).abs() < 1e-15);
        let h = 1e-6;
        assert!((exact_step_angle(&p, v, h) / h).abs() < 1e-6);
        // RK4 at 1 kHz against it, every 0.1 s up to 2 s.
        let dt = 1e-3;
        let mut state = MotorState::at_rest(0.0);
        let mut worst = 0.0_f64;
        for k in 1..=2000 {
            state = model.rk4_step(&state, v, dt);
            if k % 100 == 0 {
                let t = k as f64 * dt;
                worst = worst.max((state.angle_rad - exact_step_angle(&p, v, t)).abs());
            }
        }
        assert!(worst < 1e-8, "max |θ_RK4 − θ_exact| = {worst:e} rad");
        // The slowest pole is at Re s ≈ −12.9 /s: after 2 s the velocity is within 1e-9 of steady.
        let omega_ss = p.steady_velocity_rad_s(v);
        assert!((omega_ss - 2.0 * 0.93930 / (0.15977 * 0.00689 + 0.93930 * 0.93930)).abs() < 1e-15);
        assert!((state.velocity_rad_s - omega_ss).abs() < 1e-9 * omega_ss, "{state:?} vs {omega_ss}");
        // Steady current: J ω' = 0 ⇒ i = b ω / K.
        assert!((state.current_a - p.b * omega_ss / p.k).abs() < 1e-9);
    }

    #[test]
    fn rk4_is_fourth_order() {
        let p = LinearMotorParams::NOMINAL;
        let model = MotorModel::Linear(p);
        let (v, t_end) = (3.0, 0.4);
        let exact = exact_step_angle(&p, v, t_end);
        let errors: Vec<f64> = [0.02, 0.01, 0.005]
            .iter()
            .map(|&dt| (simulate_step(&model, v, dt, t_end).angle_rad - exact).abs())
            .collect();
        eprintln!(
            "RK4 angle errors at dt = 20, 10, 5 ms: {:.3e}, {:.3e}, {:.3e} rad",
            errors[0], errors[1], errors[2]
        );
        for pair in errors.windows(2) {
            let ratio = pair[0] / pair[1];
            // 2⁴ = 16; the leading error term dominates to within ~20 % at these step sizes.
            assert!((13.0..19.5).contains(&ratio), "errors {errors:?}, ratio {ratio}");
        }
    }
}
