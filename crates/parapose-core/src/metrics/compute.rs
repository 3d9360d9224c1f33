//! The metrics of recorded signals (all of them, lag included).

use super::accumulator::{pose_error, MetricsAccumulator};
use super::axis::{PoseMetrics, AXIS_COUNT};
use super::lag::estimate_lag;
use super::options::MetricsOptions;

/// Why [`pose_metrics`] refused its input. [`MetricsError::code`] is a stable code.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error, strum::IntoStaticStr)]
#[strum(serialize_all = "snake_case")]
pub enum MetricsError {
    /// The three inputs do not have the same number of samples.
    #[error("{signal} has {found} samples, the times have {expected}; give one row per time")]
    LengthMismatch {
        /// `reference` or `response`.
        signal: &'static str,
        /// Samples of `times`.
        expected: usize,
        /// Samples found.
        found: usize,
    },
    /// A time, setpoint or response value is NaN or infinite.
    #[error("{signal}[{sample}] is not finite")]
    NonFinite {
        /// `times`, `reference` or `response`.
        signal: &'static str,
        /// Sample index, 0-based.
        sample: usize,
    },
    /// The times decrease somewhere.
    #[error("times[{sample}] is before times[{}]; give the samples in time order", sample - 1)]
    TimesNotIncreasing {
        /// Sample index, 0-based.
        sample: usize,
    },
    /// An option is out of range.
    #[error("{field}: out of range (steady_state_fraction in (0, 1], max_lag_s > 0)")]
    InvalidOption {
        /// The option's name.
        field: &'static str,
    },
}

impl MetricsError {
    /// Stable machine-readable code of the error kind.
    pub fn code(&self) -> &'static str {
        self.into()
    }
}

/// Largest relative deviation of a time step from the mean step for the lag to be computed.
const UNIFORM_TOLERANCE: f64 = 1e-6;

/// The metrics of `response` against `reference` (poses `(x, y, z` m`, alpha, beta, gamma` rad`)`)
/// at `times` (s, non-decreasing): the steady-state window is the last
/// `steady_state_fraction` of `times[last] − times[0]`. The lag needs uniform sampling (every
/// step within 1e-6 of the mean step) and is NaN otherwise.
pub fn pose_metrics(
    times: &[f64],
    reference: &[[f64; AXIS_COUNT]],
    response: &[[f64; AXIS_COUNT]],
    options: &MetricsOptions,
) -> Result<PoseMetrics, MetricsError> {
    let options = options.validate().map_err(|field| MetricsError::InvalidOption { field })?;
    let n = times.len();
    for (signal, rows) in [("reference", reference), ("response", response)] {
        if rows.len() != n {
            return Err(MetricsError::LengthMismatch { signal, expected: n, found: rows.len() });
        }
        if let Some(sample) = rows.iter().position(|row| !row.iter().all(|v| v.is_finite())) {
            return Err(MetricsError::NonFinite { signal, sample });
        }
    }
    if let Some(sample) = times.iter().position(|t| !t.is_finite()) {
        return Err(MetricsError::NonFinite { signal: "times", sample });
    }
    if let Some(sample) = (1..n).find(|&k| times[k] < times[k - 1]) {
        return Err(MetricsError::TimesNotIncreasing { sample });
    }
    if n == 0 {
        return Ok(PoseMetrics::UNDEFINED);
    }
    let duration_s = times[n - 1] - times[0];
    let window_start_s = times[0] + (1.0 - options.steady_state_fraction) * duration_s;
    let mut accumulator = MetricsAccumulator::new(window_start_s - 1e-12 * duration_s);
    for k in 0..n {
        accumulator.push(times[k], &pose_error(&reference[k], &response[k]));
    }
    let mut metrics = accumulator.finish();
    if n >= 2 {
        let dt_s = duration_s / (n - 1) as f64;
        let uniform = (1..n).all(|k| ((times[k] - times[k - 1]) - dt_s).abs() <= UNIFORM_TOLERANCE * dt_s);
        if uniform {
            fill_lags(&mut metrics, reference, response, dt_s, options.max_lag_s);
        }
    }
    Ok(metrics)
}

/// Fill in the lag of each axis of `metrics` from the whole signals (uniform step `dt_s`, s).
pub(crate) fn fill_lags(
    metrics: &mut PoseMetrics,
    reference: &[[f64; AXIS_COUNT]],
    response: &[[f64; AXIS_COUNT]],
    dt_s: f64,
    max_lag_s: f64,
) {
    for axis in 0..AXIS_COUNT {
        let a: Vec<f64> = reference.iter().map(|row| row[axis]).collect();
        let b: Vec<f64> = response.iter().map(|row| row[axis]).collect();
        metrics.axes[axis].lag_s = estimate_lag(&a, &b, dt_s, max_lag_s);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recorded_signals_give_every_metric() {
        let dt = 1e-3;
        let times: Vec<f64> = (0..=4000).map(|k| k as f64 * dt).collect();
        let reference: Vec<[f64; 6]> =
            times.iter().map(|t| [7e-3 * (2.0 * t).sin(), 0.0, 0.1185, 0.0, 0.0, 0.0]).collect();
        let response: Vec<[f64; 6]> = times
            .iter()
            .map(|t| [7e-3 * (2.0 * (t - 0.05)).sin(), 0.0, 0.1185 - 1e-4, 0.0, 0.0, 0.0])
            .collect();
        let m = pose_metrics(&times, &reference, &response, &MetricsOptions::default()).unwrap();
        assert!((m.axes[0].lag_s - 0.05).abs() < 1e-4, "{:?}", m.axes[0]);
        // |e_x| ≤ 2 · 7 mm · sin(ω τ / 2) = 0.6993 mm.
        assert!((m.axes[0].max_abs - 2.0 * 7e-3 * (0.05f64).sin()).abs() < 1e-6, "{:?}", m.axes[0]);
        assert!((m.axes[2].nitae - 0.5e-4).abs() < 1e-12);
        assert!(m.axes[2].lag_s.is_nan(), "a constant setpoint has no lag");
        assert_eq!(m.axes[1].max_abs, 0.0);
    }

    #[test]
    fn refuses_bad_input_with_the_signal_and_sample() {
        let times = [0.0, 1.0, 0.5];
        let rows = [[0.0; 6]; 3];
        let err = pose_metrics(&times, &rows, &rows, &MetricsOptions::default()).unwrap_err();
        assert_eq!(err, MetricsError::TimesNotIncreasing { sample: 2 });
        let err = pose_metrics(&times[..2], &rows, &rows[..2], &MetricsOptions::default()).unwrap_err();
        assert_eq!(err.code(), "length_mismatch");
        let mut bad = rows;
        bad[1][4] = f64::NAN;
        let err = pose_metrics(&[0.0, 1.0, 2.0], &rows, &bad, &MetricsOptions::default()).unwrap_err();
        assert_eq!(err, MetricsError::NonFinite { signal: "response", sample: 1 });
        let options = MetricsOptions { steady_state_fraction: 0.0, ..Default::default() };
        assert_eq!(pose_metrics(&[], &[], &[], &options).unwrap_err().code(), "invalid_option");
        // Non-uniform times: lag NaN, the rest computed.
        let times = [0.0_f64, 0.1, 0.3, 0.35, 0.5];
        let reference: Vec<[f64; 6]> = times.iter().map(|t| [t.sin(); 6]).collect();
        let m = pose_metrics(&times, &reference, &[[0.0; 6]; 5], &MetricsOptions::default()).unwrap();
        assert!(m.axes[0].lag_s.is_nan() && m.axes[0].itae > 0.0);
    }
}
