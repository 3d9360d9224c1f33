//! The adaptive correction of the feedforward voltage ([`Feedforward`](super::Feedforward)): the
//! velocity and acceleration terms that the nominal model may get wrong, learnt on line from the
//! voltage the servo has to add to the feedforward.
//!
//! **Terms.** `ΔV = ĉ_ω θ_d' + ĉ_α θ_d''` (V), with `θ_d', θ_d''` the desired velocity and
//! acceleration of the feedforward (rad/s, rad/s²) and the coefficients in V·s/rad and V·s²/rad.
//! For a linear motor with wrong `K, J, b, L, R` they are the exact error but for the jerk term
//! `L J / K` (0.5 % of the voltage on the thesis trajectories); for the nonlinear one they are the
//! error of the back-EMF, viscous and inertia terms (`K1, K5 … K8` off) — the friction
//! levels and shape (`K2 … K4`) are left to the feedback. A Coulomb term `tanh(θ_d'/ε)` was tried
//! and dropped: it is 90 % correlated with `θ_d'` on a sine, and what tells them apart, its odd
//! harmonics, lies where the servo loop lags by more than 90° (see below), so learning it
//! diverged. The regressors come from the setpoints only, so they are noise-free.
//!
//! **Error signal.** When the feedforward voltage is right the servo adds nothing to it; otherwise,
//! in steady tracking, it supplies the missing voltage through its error beyond the feedforward:
//! `ε = Kp (C_fb + θ_ff − θ_m)` (V; the feedback correction plus the remaining joint error, its
//! proportional action only, which does not differentiate measurement noise), high-passed with
//! time constant `T_a` (a constant `ε` is never a model error: it comes from an offset between
//! the measurement and the servo's potentiometer, e.g. a pose disturbance or a zero offset) and
//! clipped to `±ε_max` (a start-up transient or a disturbance teaches at a bounded rate). From a
//! missing voltage `ΔV` to `ε` the transfer is `Kp P (1 + C) / (1 + P S (1 + C))` (motor `P`,
//! servo `S`, PI `C`) times the high-pass: at 1 kHz with the nominal models and the default PI its
//! gain is 0.7–1.1 and its phase within ±40° from 1 to 4 rad/s, within ±90° from about 0.1 to
//! 10 rad/s, so the gradient law below converges (by averaging) for motions in that band (the
//! thesis trajectories are at 1–2 rad/s).
//!
//! **Law (normalised gradient).** `R ← a R + (1 − a) ψ ψᵀ` (`a = exp(−dt/T_a)`, the regressors'
//! mean outer product over about `T_a`), then `ĉ ← clamp(ĉ + (dt/T_a) ε (R + δ I)⁻¹ ψ, ±B)`: a
//! step of Newton's method on the mean squared voltage error, so every excited direction of `ĉ`
//! (and the learnt voltage) converges with time constant about `T_a` whatever the amplitude of the
//! motion; `δ` = 0.05² (in (rad/s)² and (rad/s²)²) keeps a joint at rest from dividing by 0, so a
//! motion slower than about 0.05 rad/s learns more slowly. The bounds `B = f · c` with `c` the
//! nominal model's own coefficients and `f` = [`AdaptationSpec::bound_fraction`]: the correction
//! never exceeds that fraction of the model. Learning pauses while the feedforward voltage is
//! saturated.
//!
//! **What it needs.** A measurement that is in phase with the joint: a delayed one (a 29 Hz tracker
//! with 35 ms latency) looks like a lag of the joint and is learnt as a missing velocity voltage,
//! as the PI would correct it. Use it with ideal or latency-compensated feedback, or set
//! `bound_fraction` to 0.

use crate::actuator::MotorModel;

use super::setpoint_derivatives::Derivatives;

/// Number of adapted terms.
pub(crate) const TERMS: usize = 2;

/// Regularisation `δ` of the regressors' mean outer product, (rad/s)² and (rad/s²)².
const MOMENT_FLOOR: f64 = 0.05 * 0.05;

/// The settings of the adaptive correction of the feedforward voltage.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AdaptationSpec {
    /// Time constant `T_a` of the learning (and of the high-pass filter on its error), s (finite,
    /// `> 0`). Shorter learns faster but follows disturbances and noise more, and below about
    /// 0.5 s it interacts with the servo loop.
    pub time_constant_s: f64,
    /// Largest correction of each coefficient, as a fraction of the nominal model's (finite,
    /// `>= 0`; 0 = no adaptation).
    pub bound_fraction: f64,
    /// Clip `ε_max` of the error voltage learnt from, V (finite, `> 0`).
    pub error_limit_v: f64,
}

/// The regressors `ψ = [θ_d', θ_d'']` (rad/s, rad/s²) of the desired motion `d`.
pub(crate) fn regressors(d: &Derivatives) -> [f64; TERMS] {
    [d.velocity_rad_s, d.acceleration_rad_s2]
}

/// The nominal model's own coefficients of the terms, V·s/rad and V·s²/rad: the linear model's
/// `(R b + K²)/K` and `(L b + R J)/K`; the nonlinear model's `(K5 K7 + K1 K8)/(K5 K6)` and
/// `(K1 + K8)/(K5 K6)`.
pub(crate) fn nominal_coefficients(model: &MotorModel) -> [f64; TERMS] {
    match model {
        MotorModel::Linear(p) => [(p.r * p.b + p.k * p.k) / p.k, (p.l * p.b + p.r * p.j) / p.k],
        MotorModel::Nonlinear(p) => {
            let [k1, _, _, _, k5, k6, k7, k8] = p.k;
            [(k5 * k7 + k1 * k8) / (k5 * k6), (k1 + k8) / (k5 * k6)]
        }
    }
}

/// The learnt coefficients of one joint and the state of their learning.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct AdaptiveCorrection {
    /// `T_a`, s.
    time_constant_s: f64,
    /// `ε_max`, V.
    error_limit_v: f64,
    /// `B`: V·s/rad, V·s²/rad.
    bounds: [f64; TERMS],
    /// `ĉ`: V·s/rad, V·s²/rad.
    coefficients: [f64; TERMS],
    /// `R = mean(ψ ψᵀ)`: (rad/s)², rad²/s³, (rad/s²)².
    moments: [[f64; TERMS]; TERMS],
    /// The low-pass part of the error, removed from it, V.
    error_mean_v: f64,
    /// False until the first learning step after a reset.
    started: bool,
    /// The `dt` (s) of `pole` (0 before the first step).
    cached_dt_s: f64,
    /// `a = exp(−dt/T_a)`.
    pole: f64,
}

impl AdaptiveCorrection {
    /// No correction yet, for `model` (validated) with `spec` (validated).
    pub fn new(model: &MotorModel, spec: &AdaptationSpec) -> Self {
        AdaptiveCorrection {
            time_constant_s: spec.time_constant_s,
            error_limit_v: spec.error_limit_v,
            bounds: nominal_coefficients(model).map(|c| spec.bound_fraction * c.abs()),
            coefficients: [0.0; TERMS],
            moments: [[0.0; TERMS]; TERMS],
            error_mean_v: 0.0,
            started: false,
            cached_dt_s: 0.0,
            pole: 0.0,
        }
    }

    /// Forget what was learnt: no correction.
    pub fn reset(&mut self) {
        self.coefficients = [0.0; TERMS];
        self.moments = [[0.0; TERMS]; TERMS];
        self.error_mean_v = 0.0;
        self.started = false;
    }

    /// The learnt coefficients `ĉ`, V·s/rad and V·s²/rad.
    pub fn coefficients(&self) -> [f64; TERMS] {
        self.coefficients
    }

    /// The correction `ΔV = ĉ · ψ`, V, for the regressors `psi` (rad/s, rad/s²).
    pub fn voltage_v(&self, psi: &[f64; TERMS]) -> f64 {
        self.coefficients[0] * psi[0] + self.coefficients[1] * psi[1]
    }

    /// One learning step of `dt_s` (s, `> 0`) with the regressors `psi` of this update (rad/s,
    /// rad/s²) and the servo's error voltage beyond the feedforward `error_v` (V). May leave
    /// non-finite values for absurd inputs (the caller checks [`is_finite`](Self::is_finite) and
    /// discards the copy).
    pub fn learn(&mut self, dt_s: f64, psi: &[f64; TERMS], error_v: f64) {
        if dt_s != self.cached_dt_s {
            self.pole = (-dt_s / self.time_constant_s).exp();
            self.cached_dt_s = dt_s;
        }
        let a = self.pole;
        if !self.started {
            self.error_mean_v = error_v;
            self.started = true;
        }
        self.error_mean_v = a * self.error_mean_v + (1.0 - a) * error_v;
        let limit = self.error_limit_v;
        let error_v = (error_v - self.error_mean_v).clamp(-limit, limit);
        for (row, psi_i) in self.moments.iter_mut().zip(psi) {
            for (entry, psi_j) in row.iter_mut().zip(psi) {
                *entry = a * *entry + (1.0 - a) * psi_i * psi_j;
            }
        }
        // x = (R + δ I)⁻¹ ψ, 2 × 2 symmetric positive definite: Cramer's rule.
        let r00 = self.moments[0][0] + MOMENT_FLOOR;
        let r11 = self.moments[1][1] + MOMENT_FLOOR;
        let r01 = self.moments[0][1];
        let determinant = r00 * r11 - r01 * r01;
        let x = [(r11 * psi[0] - r01 * psi[1]) / determinant, (r00 * psi[1] - r01 * psi[0]) / determinant];
        let rate = dt_s / self.time_constant_s * error_v;
        for ((coefficient, x_i), bound) in self.coefficients.iter_mut().zip(x).zip(self.bounds) {
            *coefficient = (*coefficient + rate * x_i).clamp(-bound, bound);
        }
    }

    /// True when the state is finite.
    pub fn is_finite(&self) -> bool {
        self.error_mean_v.is_finite()
            && self.coefficients.iter().chain(self.moments.iter().flatten()).all(|v| v.is_finite())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::actuator::{LinearMotorParams, NonlinearMotorParams};

    const SPEC: AdaptationSpec =
        AdaptationSpec { time_constant_s: 0.5, bound_fraction: 0.5, error_limit_v: 1.0 };

    #[test]
    fn nominal_coefficients_are_the_models() {
        let p = LinearMotorParams::NOMINAL;
        let [cw, ca] = nominal_coefficients(&MotorModel::Linear(p));
        assert!((cw - 0.940_47).abs() < 1e-4 && (ca - 0.124_22).abs() < 1e-4, "{cw} {ca}");
        let [cw, ca] = nominal_coefficients(&MotorModel::Nonlinear(NonlinearMotorParams::NOMINAL));
        assert!((cw - 1.281_62).abs() < 1e-4 && (ca - 0.154_09).abs() < 1e-4, "{cw} {ca}");
    }

    /// With the error equal to the missing voltage (an ideal loop), the coefficients converge to
    /// it, both directions at about the same rate although the two regressors differ in scale.
    #[test]
    fn learns_the_missing_voltage_of_a_sine() {
        let model = MotorModel::Linear(LinearMotorParams::NOMINAL);
        let mut learner = AdaptiveCorrection::new(&model, &SPEC);
        let truth = [0.03, -0.004];
        let dt = 1e-3;
        for k in 0..10_000 {
            let t = k as f64 * dt;
            // A sine of 3 rad/s, 0.5 rad: the two regressors are 0.5 · 3 and 0.5 · 9 in amplitude.
            let psi = [1.5 * (3.0 * t).cos(), -4.5 * (3.0 * t).sin()];
            let missing = (truth[0] - learner.coefficients()[0]) * psi[0]
                + (truth[1] - learner.coefficients()[1]) * psi[1];
            learner.learn(dt, &psi, missing);
        }
        let c = learner.coefficients();
        assert!((c[0] - truth[0]).abs() < 1e-5 && (c[1] - truth[1]).abs() < 1e-5, "{c:?}");
        assert!(learner.is_finite());
    }

    #[test]
    fn bounded_at_rest_and_forgets_on_reset() {
        let model = MotorModel::Nonlinear(NonlinearMotorParams::NOMINAL);
        let mut learner = AdaptiveCorrection::new(&model, &SPEC);
        // A joint at rest learns nothing, whatever the error.
        for _ in 0..1000 {
            learner.learn(1e-3, &[0.0, 0.0], 5.0);
        }
        assert_eq!(learner.coefficients(), [0.0, 0.0]);
        // A huge persistent error saturates at the bounds, never beyond.
        for k in 0..20_000 {
            let psi = [(k as f64 * 2e-3).cos(), 0.0];
            learner.learn(1e-3, &psi, 100.0 * psi[0]);
        }
        let bound = 0.5 * nominal_coefficients(&model)[0];
        assert!((learner.coefficients()[0] - bound).abs() < 1e-12, "{:?}", learner.coefficients());
        learner.reset();
        assert_eq!(learner.coefficients(), [0.0, 0.0]);
    }
}
