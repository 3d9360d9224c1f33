//! The offset between two measurements of one quantity, estimated on-line: a running mean that
//! forgets slowly and restarts at detected steps (a two-sided CUSUM change detector).

/// Settings of an [`OffsetEstimator`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OffsetSettings {
    /// Memory of the mean, in samples (`>= 1`): the mean of the last `window` samples when the
    /// offset is steady (an exponential mean of that many samples once it is full).
    pub window: f64,
    /// CUSUM drift `κ`, in noise standard deviations (`> 0`): changes smaller than about `2κ σ`
    /// are left to the running mean.
    pub drift_sigma: f64,
    /// CUSUM threshold `h`, in noise standard deviations (`> 0`): the larger, the rarer the false
    /// detections and the later the true ones (about `h / (δ − κ)` samples for a step `δ σ`).
    pub threshold_sigma: f64,
    /// Floor of the noise estimate, in the unit of the samples (`> 0`), so that noise-free
    /// samples do not make every drift a step.
    pub sigma_floor: f64,
}

/// Samples before the detector acts (the noise estimate needs a few differences).
const WARM_UP_SAMPLES: u32 = 10;

/// A first difference larger than this many (estimated) standard deviations of the differences
/// is clipped before it updates the noise estimate, so a step does not inflate it.
const DIFFERENCE_CLIP: f64 = 4.0;

/// A sample's CUSUM increment is clipped to this many standard deviations, so that a single outlier
/// (a tracker frame delivered late, whose capture time is then wrong by tens of ms: at 10 mm/s a
/// residual of 0.4 mm, 13 σ) cannot restart the mean on its own: with the default drift 1 σ and
/// threshold 8 σ, a step needs three samples in a row (~0.1 s at 29 Hz) to be taken. Without the
/// clip one late frame moved the offset by tenths of a millimetre in one step, and the cascade's
/// feedforward turned that into a joint setpoint jump of degrees (the demo's 2 mm burst).
const CUSUM_CLIP_SIGMA: f64 = 4.0;
/// One side of the CUSUM: its statistic and the sum and count of the samples since it last left
/// zero (the change's estimated onset).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct CusumSide {
    statistic: f64,
    sum: f64,
    count: f64,
}

impl CusumSide {
    /// Add `increment` (in standard deviations, drift already subtracted) for the sample `value`.
    #[inline]
    fn push(&mut self, increment: f64, value: f64) {
        let statistic = self.statistic + increment;
        if statistic <= 0.0 {
            *self = Self::default();
        } else {
            self.statistic = statistic;
            self.sum += value;
            self.count += 1.0;
        }
    }
}

/// The estimate of a piecewise-steady offset observed in white noise, one sample at a time
/// (O(1), no allocation).
///
/// Steady: the mean of the samples (at most the last `window`, exponentially). At a step: the
/// CUSUM on `(sample − mean) / σ̂`, each increment clipped to ±4 σ̂ (one outlier is not a step), crosses its threshold a few samples after the step, and the mean
/// restarts as the mean of the samples since the estimated onset. The best unbiased estimate of a
/// constant from `n` samples of white noise `σ` has the standard deviation `σ / √n` (Cramér–Rao),
/// which this reaches `n` samples after the onset. The noise `σ̂` is estimated from the first
/// differences (`Var Δ = 2σ²` for white noise), each clipped to `4` of their own standard
/// deviations.
#[derive(Clone, Debug, PartialEq)]
pub struct OffsetEstimator {
    settings: OffsetSettings,
    mean: f64,
    count: f64,
    samples: u32,
    previous: f64,
    difference_variance: f64,
    up: CusumSide,
    down: CusumSide,
    steps_detected: u32,
}

impl OffsetEstimator {
    /// An estimator with no samples (its mean is 0 until the first).
    pub fn new(settings: OffsetSettings) -> Self {
        Self {
            settings,
            mean: 0.0,
            count: 0.0,
            samples: 0,
            previous: 0.0,
            difference_variance: 0.0,
            up: CusumSide::default(),
            down: CusumSide::default(),
            steps_detected: 0,
        }
    }

    /// The current estimate of the offset.
    pub fn mean(&self) -> f64 {
        self.mean
    }

    /// The estimated standard deviation of the samples' noise (the floor until it is known).
    pub fn sigma(&self) -> f64 {
        (self.difference_variance / 2.0).sqrt().max(self.settings.sigma_floor)
    }

    /// How many steps have been detected.
    pub fn steps_detected(&self) -> u32 {
        self.steps_detected
    }

    /// Take one (finite) sample.
    #[inline]
    pub fn push(&mut self, value: f64) {
        if self.samples == 0 {
            self.mean = value;
            self.count = 1.0;
            self.previous = value;
            self.samples = 1;
            return;
        }
        self.update_noise(value - self.previous);
        self.previous = value;
        self.samples = self.samples.saturating_add(1);
        if self.samples > WARM_UP_SAMPLES {
            let sigma = self.sigma();
            let z = ((value - self.mean) / sigma).clamp(-CUSUM_CLIP_SIGMA, CUSUM_CLIP_SIGMA);
            let drift = self.settings.drift_sigma;
            self.up.push(z - drift, value);
            self.down.push(-z - drift, value);
            let threshold = self.settings.threshold_sigma;
            let detected = if self.up.statistic > threshold {
                Some(self.up)
            } else if self.down.statistic > threshold {
                Some(self.down)
            } else {
                None
            };
            if let Some(side) = detected {
                self.mean = side.sum / side.count;
                self.count = side.count;
                self.up = CusumSide::default();
                self.down = CusumSide::default();
                self.steps_detected = self.steps_detected.saturating_add(1);
                return;
            }
        }
        self.count = (self.count + 1.0).min(self.settings.window);
        self.mean += (value - self.mean) / self.count;
    }

    /// Update the variance of the first differences (a mean over the window, clipped).
    fn update_noise(&mut self, difference: f64) {
        let n = f64::from(self.samples.min(u32::MAX - 1));
        let weight = 1.0 / n.min(self.settings.window);
        let squared = if self.samples > WARM_UP_SAMPLES {
            let limit = DIFFERENCE_CLIP * DIFFERENCE_CLIP * self.difference_variance;
            (difference * difference).min(limit.max(self.settings.sigma_floor.powi(2)))
        } else {
            difference * difference
        };
        self.difference_variance += weight * (squared - self.difference_variance);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::actuator::stream_rng;
    use rand_distr::{Distribution, StandardNormal};

    fn settings() -> OffsetSettings {
        OffsetSettings { window: 1000.0, drift_sigma: 1.0, threshold_sigma: 8.0, sigma_floor: 1e-9 }
    }

    #[test]
    fn steady_offset_is_the_mean_and_noise_is_estimated() {
        let mut rng = stream_rng(1, 0);
        let mut estimator = OffsetEstimator::new(settings());
        for _ in 0..4000 {
            let z: f64 = StandardNormal.sample(&mut rng);
            estimator.push(3.0 + 0.5 * z);
        }
        // The exponential mean of 1000 samples: σ / √(2·1000 − 1) ≈ 0.011.
        assert!((estimator.mean() - 3.0).abs() < 0.05, "{}", estimator.mean());
        assert!((estimator.sigma() - 0.5).abs() < 0.05, "{}", estimator.sigma());
        assert_eq!(estimator.steps_detected(), 0);
    }

    #[test]
    fn a_step_is_detected_within_a_few_samples_and_the_mean_restarts() {
        let mut rng = stream_rng(2, 0);
        let mut estimator = OffsetEstimator::new(settings());
        let mut detected_at = None;
        for k in 0..3000 {
            let z: f64 = StandardNormal.sample(&mut rng);
            let offset = if k >= 1000 { 2.0 } else { 0.0 };
            estimator.push(offset + 0.7 * z);
            if detected_at.is_none() && estimator.steps_detected() > 0 {
                detected_at = Some(k);
            }
        }
        let detected_at = detected_at.expect("the step is detected");
        assert!((1000..1015).contains(&detected_at), "detected at {detected_at}");
        assert_eq!(estimator.steps_detected(), 1);
        // 2000 samples after the step, the mean of about 2000 samples.
        assert!((estimator.mean() - 2.0).abs() < 0.06, "{}", estimator.mean());
    }

    #[test]
    fn one_outlier_is_not_a_step_three_in_a_row_are() {
        let mut rng = stream_rng(3, 0);
        let mut estimator = OffsetEstimator::new(settings());
        let noisy = |rng: &mut crate::actuator::ActuatorRng| -> f64 {
            let z: f64 = StandardNormal.sample(rng);
            0.1 * z
        };
        for _ in 0..200 {
            estimator.push(noisy(&mut rng));
        }
        estimator.push(2.0); // one sample 20 σ off: a late frame
        for _ in 0..200 {
            estimator.push(noisy(&mut rng));
        }
        assert_eq!(estimator.steps_detected(), 0);
        assert!(estimator.mean().abs() < 0.05, "{}", estimator.mean());
        for _ in 0..3 {
            estimator.push(2.0 + noisy(&mut rng));
        }
        assert_eq!(estimator.steps_detected(), 1);
        assert!((estimator.mean() - 2.0).abs() < 0.2, "{}", estimator.mean());
    }

    #[test]
    fn noise_free_samples_give_the_exact_offset_at_once_after_a_step() {
        let mut estimator = OffsetEstimator::new(settings());
        for k in 0..100 {
            estimator.push(if k < 50 { 1.0 } else { 1.5 });
        }
        assert_eq!(estimator.mean(), 1.5);
    }
}
