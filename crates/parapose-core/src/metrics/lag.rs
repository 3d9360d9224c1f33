//! The lag of a response behind its setpoint, from their cross-correlation.

/// Below this standard deviation (in the signal's unit, m or rad) a detrended setpoint is taken
/// as constant, and its lag as undefined.
const MIN_DETRENDED_STD: f64 = 1e-12;

/// Coarse grid points of the lag search over `[−max_lag, max_lag]`.
const COARSE_POINTS: usize = 64;

/// The delay `τ` (s) of `response` behind `reference`, both sampled every `dt_s` (s), searched
/// within `±max_lag_s` (s): the lag at which the Pearson correlation of `reference[i]` and
/// `response[i + m]` over their overlap is largest, refined between samples by a parabola
/// through the peak and its neighbours. Positive when the response is late (`response(t) ≈
/// reference(t − τ)`), negative when it leads.
///
/// For a response that is a delayed copy of the setpoint (any gain and offset), the correlation
/// over the overlap is exactly 1 at the true delay, so the estimate is unbiased up to the
/// sub-sample interpolation. A setpoint that is a straight line (constant, ramp: the residual of
/// its least-squares line has an RMS below 1e-12) correlates equally at every shift: it has no
/// measurable lag and gives NaN, as do fewer than 4 samples, different lengths, non-finite values
/// or a non-positive `dt_s`. The search is coarse-to-fine (64 grid points, then
/// every sample around the best one), so the correlation peak must be wider than
/// `2 max_lag / 64`, which holds for signals whose bandwidth is well below the Nyquist frequency of
/// that grid. The overlap is kept to at least half the samples (the search range is clipped to
/// `n/2` samples). Cost `O(n · (64 + 2 max_lag / 64 / dt))`; allocates four prefix sums.
pub fn estimate_lag(reference: &[f64], response: &[f64], dt_s: f64, max_lag_s: f64) -> f64 {
    let n = reference.len();
    let positive = |v: f64| v.is_finite() && v > 0.0;
    if n < 4 || response.len() != n || !positive(dt_s) || max_lag_s.is_nan() || max_lag_s <= 0.0 {
        return f64::NAN;
    }
    if !reference.iter().chain(response).all(|v| v.is_finite()) {
        return f64::NAN;
    }
    if detrended_rms(reference) < MIN_DETRENDED_STD {
        return f64::NAN;
    }
    let correlation = Correlation::new(reference, response);
    let max_lag = ((max_lag_s / dt_s).floor() as i64).min(n as i64 / 2).max(1);
    let step = (2 * max_lag / COARSE_POINTS as i64).max(1);
    let mut best = (0_i64, correlation.at(0));
    let mut m = -max_lag;
    while m <= max_lag {
        let c = correlation.at(m);
        if c > best.1 {
            best = (m, c);
        }
        m += step;
    }
    let (low, high) = ((best.0 - step).max(-max_lag), (best.0 + step).min(max_lag));
    for m in low..=high {
        let c = correlation.at(m);
        if c > best.1 {
            best = (m, c);
        }
    }
    let (m, c0) = best;
    let mut offset = 0.0;
    if m > -max_lag && m < max_lag {
        let (minus, plus) = (correlation.at(m - 1), correlation.at(m + 1));
        let curvature = minus - 2.0 * c0 + plus;
        if curvature < 0.0 {
            offset = (0.5 * (minus - plus) / curvature).clamp(-0.5, 0.5);
        }
    }
    (m as f64 + offset) * dt_s
}

/// RMS of the residual of the least-squares straight line through `values` over the sample index
/// (two passes, so that a line gives a residual at rounding level).
fn detrended_rms(values: &[f64]) -> f64 {
    let n = values.len() as f64;
    let mean_index = (n - 1.0) / 2.0;
    let mean = values.iter().sum::<f64>() / n;
    let (mut covariance, mut index_variance) = (0.0, 0.0);
    for (i, v) in values.iter().enumerate() {
        let di = i as f64 - mean_index;
        covariance += di * (v - mean);
        index_variance += di * di;
    }
    let slope = covariance / index_variance;
    let square_sum: f64 = values
        .iter()
        .enumerate()
        .map(|(i, v)| {
            let residual = v - mean - slope * (i as f64 - mean_index);
            residual * residual
        })
        .sum();
    (square_sum / n).sqrt()
}

/// Pearson correlation of `a[i]` with `b[i + m]` over the overlap, with prefix sums for the
/// means and variances of the overlapping parts.
struct Correlation<'a> {
    a: &'a [f64],
    b: &'a [f64],
    a_sum: Vec<f64>,
    a_square: Vec<f64>,
    b_sum: Vec<f64>,
    b_square: Vec<f64>,
}

fn prefix(values: &[f64], f: impl Fn(f64) -> f64) -> Vec<f64> {
    let mut out = Vec::with_capacity(values.len() + 1);
    let mut sum = 0.0;
    out.push(0.0);
    for v in values {
        sum += f(*v);
        out.push(sum);
    }
    out
}

impl<'a> Correlation<'a> {
    fn new(a: &'a [f64], b: &'a [f64]) -> Self {
        Self {
            a,
            b,
            a_sum: prefix(a, |v| v),
            a_square: prefix(a, |v| v * v),
            b_sum: prefix(b, |v| v),
            b_square: prefix(b, |v| v * v),
        }
    }

    /// The correlation coefficient at lag `m` samples (`|m| < n`), in `[−1, 1]`; −1 when a part has
    /// no variance.
    fn at(&self, m: i64) -> f64 {
        let n = self.a.len();
        let shift = m.unsigned_abs() as usize;
        let count = n - shift;
        let (a_range, b_range) = if m >= 0 { (0..count, shift..n) } else { (shift..n, 0..count) };
        let a = &self.a[a_range.clone()];
        let b = &self.b[b_range.clone()];
        let dot: f64 = a.iter().zip(b).map(|(x, y)| x * y).sum();
        let k = count as f64;
        let sa = self.a_sum[a_range.end] - self.a_sum[a_range.start];
        let sb = self.b_sum[b_range.end] - self.b_sum[b_range.start];
        let qa = self.a_square[a_range.end] - self.a_square[a_range.start];
        let qb = self.b_square[b_range.end] - self.b_square[b_range.start];
        let covariance = dot - sa * sb / k;
        let variance = (qa - sa * sa / k) * (qb - sb * sb / k);
        if variance > 0.0 {
            covariance / variance.sqrt()
        } else {
            -1.0
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sampled(n: usize, dt: f64, f: impl Fn(f64) -> f64) -> Vec<f64> {
        (0..n).map(|k| f(k as f64 * dt)).collect()
    }

    #[test]
    fn finds_the_delay_of_a_delayed_sine_to_a_fraction_of_a_sample() {
        let dt = 1e-3;
        for delay in [0.0, 0.0372, 0.11, 0.5, -0.08] {
            let reference = sampled(10_001, dt, |t| 7e-3 * (2.0 * t).sin());
            let response = sampled(10_001, dt, |t| 6e-3 * (2.0 * (t - delay)).sin() + 1e-3);
            let lag = estimate_lag(&reference, &response, dt, 1.5);
            assert!((lag - delay).abs() < 1e-4, "delay {delay}: {lag}");
        }
    }

    #[test]
    fn a_ramp_is_removed_and_a_line_has_no_lag() {
        let dt = 1e-3;
        // z = 118.5 mm + 0.8 mm/s t plus a 1 mm sine delayed by 60 ms.
        let reference = sampled(5001, dt, |t| 0.1185 + 8e-4 * t + 1e-3 * (3.0 * t).sin());
        let response = sampled(5001, dt, |t| 0.1185 + 8e-4 * (t - 0.06) + 1e-3 * (3.0 * (t - 0.06)).sin());
        let lag = estimate_lag(&reference, &response, dt, 1.0);
        assert!((lag - 0.06).abs() < 2e-4, "{lag}");
        for slope in [8e-7, 8e-4] {
            let line = sampled(10_001, dt, |t| 0.1185 + slope * t);
            assert!(estimate_lag(&line, &line, dt, 1.0).is_nan(), "{slope}");
        }
        assert!(estimate_lag(&[1.0, 2.0], &[1.0, 2.0], dt, 1.0).is_nan());
        assert!(estimate_lag(&reference, &response[..10], dt, 1.0).is_nan());
    }
}
