//! The first-order low-pass filter `H(s) = 1 / (τ s + 1)` used on the PI measurement and on the
//! PID derivative.
//!
//! **Discretisation** (exact, step-invariant / zero-order hold): over a step of `dt` the input is
//! taken as constant and equal to the sample given at the end of the step, so
//! `y_k = a y_{k−1} + (1 − a) x_k` with `a = exp(−dt/τ)`. For a unit step applied at the first
//! update, `y_n = 1 − exp(−n dt / τ)` exactly: the continuous response sampled at `t = n dt`. It is
//! stable and non-oscillating for every `dt > 0` and exact for a variable `dt` (two steps of `dt`
//! equal one of `2 dt` for a constant input). `τ = 0` is no filter (`y_k = x_k`).

use super::error::{check_non_negative, ControlField, ControllerSpecError};

/// A first-order low-pass filter with time constant `τ`, s, and its state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FirstOrderLowPass {
    time_constant_s: f64,
    state: f64,
    /// The `dt` (s) for which `cached_pole` was computed (0 before the first step).
    cached_dt_s: f64,
    cached_pole: f64,
}

impl FirstOrderLowPass {
    /// A filter with time constant `time_constant_s` (s, finite, `>= 0`; 0 = pass-through) and
    /// state 0.
    pub fn new(time_constant_s: f64) -> Result<Self, ControllerSpecError> {
        check_non_negative(time_constant_s, None, ControlField::FilterTimeConstant)?;
        Ok(Self::new_unchecked(time_constant_s))
    }

    /// As [`new`](Self::new) for a value the caller has validated.
    pub(crate) fn new_unchecked(time_constant_s: f64) -> Self {
        let mut filter = Self { time_constant_s, state: 0.0, cached_dt_s: 0.0, cached_pole: 0.0 };
        filter.cached_pole = filter.pole(0.0);
        filter
    }

    /// The time constant `τ`, s.
    pub fn time_constant_s(&self) -> f64 {
        self.time_constant_s
    }

    /// The -3 dB cut-off frequency `1 / (2π τ)`, Hz (infinite for `τ = 0`).
    pub fn cutoff_hz(&self) -> f64 {
        1.0 / (std::f64::consts::TAU * self.time_constant_s)
    }

    /// The discrete pole `a = exp(−dt/τ)` for a step of `dt_s` (s); 0 for `τ = 0`.
    pub fn pole(&self, dt_s: f64) -> f64 {
        if self.time_constant_s == 0.0 {
            0.0
        } else {
            (-dt_s / self.time_constant_s).exp()
        }
    }

    /// The filter output, in the unit of the input.
    pub fn value(&self) -> f64 {
        self.state
    }

    /// Set the output (and state) to `value`, in the unit of the input: the filter then continues
    /// as if its input had been `value` forever.
    pub fn reset(&mut self, value: f64) {
        self.state = value;
    }

    /// Advance by `dt_s` (s, finite and `> 0`; the controllers check it) with the input `input`
    /// held over the step; returns the new output. The pole is recomputed only when `dt_s` changes.
    pub fn step(&mut self, dt_s: f64, input: f64) -> f64 {
        if dt_s != self.cached_dt_s {
            self.cached_pole = self.pole(dt_s);
            self.cached_dt_s = dt_s;
        }
        let a = self.cached_pole;
        self.state = a * self.state + (1.0 - a) * input;
        self.state
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn step_response_is_the_sampled_continuous_response() {
        let (tau_s, dt_s) = (0.02, 1e-3);
        let mut filter = FirstOrderLowPass::new(tau_s).unwrap();
        let mut worst = 0.0_f64;
        for n in 1..=200 {
            let y = filter.step(dt_s, 1.0);
            let exact = 1.0 - (-(n as f64) * dt_s / tau_s).exp();
            worst = worst.max((y - exact).abs());
        }
        assert!(worst < 1e-13, "worst deviation {worst:e}");
    }

    #[test]
    fn variable_step_is_exact_for_a_constant_input() {
        let mut fine = FirstOrderLowPass::new(0.05).unwrap();
        let mut coarse = fine;
        fine.reset(-0.3);
        coarse.reset(-0.3);
        for _ in 0..4 {
            fine.step(2e-3, 0.7);
        }
        coarse.step(5e-3, 0.7);
        coarse.step(3e-3, 0.7);
        assert!((fine.value() - coarse.value()).abs() < 1e-14);
    }

    #[test]
    fn zero_time_constant_passes_through() {
        let mut filter = FirstOrderLowPass::new(0.0).unwrap();
        assert_eq!(filter.step(1e-3, 0.123), 0.123);
        assert_eq!(filter.cutoff_hz(), f64::INFINITY);
    }

    #[test]
    fn refuses_bad_time_constants() {
        assert_eq!(FirstOrderLowPass::new(-0.1).unwrap_err().code(), "negative");
        assert_eq!(FirstOrderLowPass::new(f64::NAN).unwrap_err().code(), "non_finite");
        assert_eq!(FirstOrderLowPass::new(f64::INFINITY).unwrap_err().code(), "non_finite");
    }

    #[test]
    fn cutoff_matches_time_constant() {
        let filter = FirstOrderLowPass::new(0.02).unwrap();
        assert!((filter.cutoff_hz() - 7.957_747_154_594_767).abs() < 1e-12);
    }
}
