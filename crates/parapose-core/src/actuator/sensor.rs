//! Angle measurement: the potentiometer read through an ADC (docs/design.md §4).
//!
//! `θ_measured = q · round((θ + δ + σ z) / q)`, `z ~ N(0, 1)` from a seeded stream: the
//! potentiometer's zero offset `δ` (its misalignment on the shaft, 0 unless set), additive Gaussian
//! noise of the analog signal, then the ADC's mid-tread quantisation of step `q`. `q = 0` means no
//! quantisation, `σ = 0` no noise (and no random draw). For `σ ≳ q/2` the error has mean ≈ 0 and
//! variance ≈ `σ² + q²/12` (Sheppard's correction); for `σ = 0` it is deterministic and bounded
//! by `q/2`.

use rand_distr::{Distribution, StandardNormal};

use super::error::{check_non_negative, ActuatorError};
use super::rng::{stream_rng, ActuatorRng};

/// Parameters of the angle measurement.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SensorParams {
    /// Quantisation step `q` of the measured angle (ADC resolution referred to the shaft), rad
    /// (>= 0; 0 = none).
    pub quantisation_step_rad: f64,
    /// Standard deviation `σ` of the additive Gaussian noise, rad (>= 0; 0 = none).
    pub noise_sigma_rad: f64,
}

impl SensorParams {
    /// A perfect measurement: no quantisation, no noise.
    pub const IDEAL: SensorParams = SensorParams { quantisation_step_rad: 0.0, noise_sigma_rad: 0.0 };

    /// An ADC of `bits` bits whose full scale spans `span_rad` of shaft angle (rad), so
    /// `q = span_rad / 2^bits`, with noise `noise_sigma_rad` (rad). Unvalidated.
    pub fn from_adc(bits: u32, span_rad: f64, noise_sigma_rad: f64) -> Self {
        Self { quantisation_step_rad: span_rad / 2f64.powi(bits as i32), noise_sigma_rad }
    }

    /// `Ok(self)` when both numbers are finite and `>= 0`.
    pub fn validate(self) -> Result<Self, ActuatorError> {
        check_non_negative("quantisation_step", self.quantisation_step_rad)?;
        check_non_negative("noise_sigma", self.noise_sigma_rad)?;
        Ok(self)
    }
}

impl Default for SensorParams {
    fn default() -> Self {
        Self::IDEAL
    }
}

/// An angle sensor with its own random stream.
#[derive(Clone, Debug, PartialEq)]
pub struct AngleSensor {
    params: SensorParams,
    rng: ActuatorRng,
    zero_offset_rad: f64,
}

impl AngleSensor {
    /// A sensor with validated `params` drawing its noise from `rng`.
    pub fn new(params: SensorParams, rng: ActuatorRng) -> Result<Self, ActuatorError> {
        Ok(Self { params: params.validate()?, rng, zero_offset_rad: 0.0 })
    }

    /// The zero offset `δ` added to every reading, rad.
    pub fn zero_offset_rad(&self) -> f64 {
        self.zero_offset_rad
    }

    /// Set the zero offset `δ` added to every reading (rad, finite).
    pub fn set_zero_offset(&mut self, offset_rad: f64) -> Result<(), ActuatorError> {
        if !offset_rad.is_finite() {
            return Err(ActuatorError::NonFinite { parameter: "zero_offset", value: offset_rad });
        }
        self.zero_offset_rad = offset_rad;
        Ok(())
    }

    /// A sensor drawing its noise from stream 0 of `seed` (see [`stream_rng`]).
    pub fn with_seed(params: SensorParams, seed: u64) -> Result<Self, ActuatorError> {
        Self::new(params, stream_rng(seed, 0))
    }

    /// The parameters.
    pub fn params(&self) -> &SensorParams {
        &self.params
    }

    /// Replace the random stream (e.g. to restart it).
    pub fn set_rng(&mut self, rng: ActuatorRng) {
        self.rng = rng;
    }

    /// One measurement of the true angle `angle_rad` (rad), rad. Finite for a finite angle.
    #[inline]
    pub fn measure(&mut self, angle_rad: f64) -> f64 {
        let mut value = angle_rad + self.zero_offset_rad;
        if self.params.noise_sigma_rad > 0.0 {
            let z: f64 = StandardNormal.sample(&mut self.rng);
            value += self.params.noise_sigma_rad * z;
        }
        let q = self.params.quantisation_step_rad;
        if q > 0.0 {
            value = q * (value / q).round();
        }
        value
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Mean and standard deviation of `measure(angle) − angle` over `n` samples at angles spread
    /// over `[0, 1)` rad by a golden-ratio sequence (so quantisation errors are not all alike).
    fn error_statistics(sensor: &mut AngleSensor, n: usize) -> (f64, f64) {
        let golden = 0.618_033_988_749_894_9;
        let mut sum = 0.0;
        let mut sum_sq = 0.0;
        for k in 0..n {
            let angle = (k as f64 * golden).fract();
            let error = sensor.measure(angle) - angle;
            sum += error;
            sum_sq += error * error;
        }
        let mean = sum / n as f64;
        (mean, (sum_sq / n as f64 - mean * mean).sqrt())
    }

    #[test]
    fn validation_names_the_parameter() {
        let p = SensorParams { quantisation_step_rad: -1e-3, noise_sigma_rad: 0.0 };
        assert_eq!(AngleSensor::with_seed(p, 1).unwrap_err().parameter(), Some("quantisation_step"));
        let p = SensorParams { quantisation_step_rad: 0.0, noise_sigma_rad: f64::NAN };
        assert_eq!(AngleSensor::with_seed(p, 1).unwrap_err().parameter(), Some("noise_sigma"));
        let p = SensorParams::from_adc(12, 2.0 * std::f64::consts::PI, 0.0);
        assert!((p.quantisation_step_rad - 1.533_980_787_885_641e-3).abs() < 1e-15);
    }

    #[test]
    fn ideal_sensor_is_exact() {
        let mut sensor = AngleSensor::with_seed(SensorParams::IDEAL, 3).unwrap();
        for angle in [-1.234, 0.0, 1e-9, 2.5] {
            assert_eq!(sensor.measure(angle), angle);
        }
    }

    #[test]
    fn noise_has_zero_mean_and_the_given_sigma() {
        let sigma = 1e-3;
        let mut sensor =
            AngleSensor::with_seed(SensorParams { quantisation_step_rad: 0.0, noise_sigma_rad: sigma }, 11)
                .unwrap();
        let n = 100_000;
        let (mean, std) = error_statistics(&mut sensor, n);
        // Standard error of the mean σ/√n = 3.2e-6 rad; of σ, σ/√(2n) = 0.22 %.
        assert!(mean.abs() < 4.0 * sigma / (n as f64).sqrt(), "mean {mean:e}");
        assert!((std / sigma - 1.0).abs() < 0.01, "σ {std:e}");
    }

    #[test]
    fn quantisation_is_on_the_grid_and_bounded_by_half_a_step() {
        let q = SensorParams::from_adc(12, 2.0 * std::f64::consts::PI, 0.0).quantisation_step_rad;
        let mut sensor =
            AngleSensor::with_seed(SensorParams { quantisation_step_rad: q, noise_sigma_rad: 0.0 }, 1)
                .unwrap();
        for k in -2000..2000 {
            let angle = k as f64 * 7.3e-4;
            let measured = sensor.measure(angle);
            let steps = measured / q;
            assert!((steps - steps.round()).abs() < 1e-9, "{measured} is not a multiple of q");
            assert!((measured - angle).abs() <= 0.5 * q * (1.0 + 1e-12));
        }
        // Over many angles: mean ≈ 0, σ ≈ q/√12.
        let (mean, std) = error_statistics(&mut sensor, 100_000);
        assert!(mean.abs() < 0.01 * q, "mean {mean:e}");
        assert!((std / (q / 12f64.sqrt()) - 1.0).abs() < 0.02, "σ {std:e}");
    }

    #[test]
    fn noise_and_quantisation_add_in_variance() {
        let q = 1.5e-3;
        let sigma = 1.5e-3;
        let params = SensorParams { quantisation_step_rad: q, noise_sigma_rad: sigma };
        let mut sensor = AngleSensor::with_seed(params, 2024).unwrap();
        let (mean, std) = error_statistics(&mut sensor, 100_000);
        let expected = (sigma * sigma + q * q / 12.0).sqrt();
        assert!(mean.abs() < 2e-5, "mean {mean:e}");
        assert!((std / expected - 1.0).abs() < 0.02, "σ {std:e} vs {expected:e}");
    }

    #[test]
    fn noise_is_reproducible_for_a_seed() {
        let params = SensorParams { quantisation_step_rad: 0.0, noise_sigma_rad: 1e-3 };
        let run = |seed| {
            let mut sensor = AngleSensor::with_seed(params, seed).unwrap();
            (0..50).map(|_| sensor.measure(0.0)).collect::<Vec<f64>>()
        };
        assert_eq!(run(9), run(9));
        assert_ne!(run(9), run(10));
    }
}
