//! A third-order low-pass filter (three equal first-order stages): what the estimator's offset
//! passes through before it moves the joint targets, so that they stay smooth to their second
//! derivative (the feedforward differentiates them three times).

/// Three cascaded first-order low-pass stages of time constant `τ`, exact in discrete time for an
/// input held over each step (`y += (1 − e^{−dt/τ}) (x − y)` per stage). `τ = 0` passes the input
/// through. Step response: 95 % after `6.3 τ`, 99 % after `8.4 τ`, no overshoot.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ThirdOrderSmoother<const N: usize> {
    time_constant_s: f64,
    stages: [[f64; N]; 3],
}

impl<const N: usize> ThirdOrderSmoother<N> {
    /// A filter of time constant `time_constant_s` (s, finite, `>= 0`) at rest at `initial`.
    pub fn new(time_constant_s: f64, initial: [f64; N]) -> Self {
        Self { time_constant_s, stages: [initial; 3] }
    }

    /// Rest at `value`.
    pub fn reset(&mut self, value: [f64; N]) {
        self.stages = [value; 3];
    }

    /// The output.
    pub fn output(&self) -> [f64; N] {
        self.stages[2]
    }

    /// Advance by `dt_s` (s, `> 0`) with the input `input` held over the step; returns the output.
    #[inline]
    pub fn step(&mut self, dt_s: f64, input: &[f64; N]) -> [f64; N] {
        if self.time_constant_s <= 0.0 {
            self.stages = [*input; 3];
            return *input;
        }
        let gain = -(-dt_s / self.time_constant_s).exp_m1();
        let mut previous = *input;
        for stage in &mut self.stages {
            for (value, target) in stage.iter_mut().zip(&previous) {
                *value += gain * (target - *value);
            }
            previous = *stage;
        }
        self.stages[2]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn step_response_is_monotone_and_settles() {
        let mut filter = ThirdOrderSmoother::<1>::new(0.01, [0.0]);
        let mut last = 0.0;
        for k in 1..=200 {
            let y = filter.step(1e-3, &[1.0])[0];
            assert!(y >= last && y <= 1.0);
            last = y;
            if k == 84 {
                assert!(y > 0.99 && y < 0.995, "{y}");
            }
        }
        assert!((last - 1.0).abs() < 1e-6);
    }

    #[test]
    fn zero_time_constant_passes_through() {
        let mut filter = ThirdOrderSmoother::<2>::new(0.0, [0.0; 2]);
        assert_eq!(filter.step(1e-3, &[1.0, -2.0]), [1.0, -2.0]);
    }
}
