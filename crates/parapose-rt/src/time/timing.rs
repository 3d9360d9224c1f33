//! Always-on loop timing statistics: fixed log-linear histograms (no allocation after
//! construction, O(1) per tick) of the period error, the wake-up lateness and the compute time,
//! and the overruns.

#![cfg_attr(not(test), deny(clippy::unwrap_used, clippy::expect_used, clippy::panic))]

/// Values below this are counted exactly (1 ns buckets).
const EXACT_BELOW: u64 = 64;
/// Sub-buckets per power of two above [`EXACT_BELOW`] (relative resolution 1/32 ≈ 3 %).
const SUB_BUCKETS: u64 = 32;
const SUB_BITS: u32 = 5;
/// 64 exact buckets + 32 per octave for the octaves 2⁶ … 2⁶³.
const BUCKETS: usize = (EXACT_BELOW + (64 - 6) * SUB_BUCKETS) as usize;

/// A histogram of durations in ns with ~3 % relative resolution over the whole `u64` range:
/// exact below 64 ns, then 32 buckets per power of two. Quantiles are reported as the upper edge
/// of their bucket (never below the true quantile), capped at the largest value seen.
#[derive(Clone, Debug)]
pub struct DurationHistogram {
    counts: Box<[u64; BUCKETS]>,
    count: u64,
    max_ns: u64,
    sum_ns: u128,
}

impl Default for DurationHistogram {
    fn default() -> Self {
        Self::new()
    }
}

fn bucket_of(value_ns: u64) -> usize {
    if value_ns < EXACT_BELOW {
        return value_ns as usize;
    }
    let exponent = 63 - value_ns.leading_zeros(); // >= 6
    let shift = exponent - SUB_BITS;
    let sub = (value_ns >> shift) - SUB_BUCKETS; // 0 … 31
    (EXACT_BELOW + u64::from(exponent - 6) * SUB_BUCKETS + sub) as usize
}

fn bucket_upper_ns(bucket: usize) -> u64 {
    let bucket = bucket as u64;
    if bucket < EXACT_BELOW {
        return bucket;
    }
    let exponent = (bucket - EXACT_BELOW) / SUB_BUCKETS + 6;
    let sub = (bucket - EXACT_BELOW) % SUB_BUCKETS;
    let shift = exponent as u32 - SUB_BITS;
    let lower = (SUB_BUCKETS + sub) << shift;
    lower.saturating_add((1u64 << shift) - 1)
}

impl DurationHistogram {
    /// Empty (allocates its fixed buckets, 15 KiB, here and never again).
    pub fn new() -> Self {
        Self { counts: Box::new([0; BUCKETS]), count: 0, max_ns: 0, sum_ns: 0 }
    }

    /// Count one value, ns.
    #[inline]
    pub fn record(&mut self, value_ns: u64) {
        self.counts[bucket_of(value_ns)] += 1;
        self.count += 1;
        self.max_ns = self.max_ns.max(value_ns);
        self.sum_ns += u128::from(value_ns);
    }

    /// Values counted.
    pub fn count(&self) -> u64 {
        self.count
    }

    /// The largest value, ns (0 when empty).
    pub fn max_ns(&self) -> u64 {
        self.max_ns
    }

    /// The mean, ns (0 when empty).
    pub fn mean_ns(&self) -> f64 {
        if self.count == 0 {
            0.0
        } else {
            self.sum_ns as f64 / self.count as f64
        }
    }

    /// The `q`-quantile (`q` in `[0, 1]`), ns: the upper edge of the bucket holding the
    /// `⌈q · n⌉`-th smallest value, capped at the maximum; 0 when empty.
    pub fn quantile_ns(&self, q: f64) -> u64 {
        if self.count == 0 {
            return 0;
        }
        let rank = ((q.clamp(0.0, 1.0) * self.count as f64).ceil() as u64).max(1);
        let mut seen = 0;
        for (bucket, &n) in self.counts.iter().enumerate() {
            seen += n;
            if seen >= rank {
                return bucket_upper_ns(bucket).min(self.max_ns);
            }
        }
        self.max_ns
    }

    /// p50, p99 and max.
    pub fn summary(&self) -> DurationSummary {
        DurationSummary {
            p50_ns: self.quantile_ns(0.5),
            p99_ns: self.quantile_ns(0.99),
            max_ns: self.max_ns,
            mean_ns: self.mean_ns(),
        }
    }
}

/// Median, 99th percentile, maximum and mean of a duration, ns.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct DurationSummary {
    /// Median, ns (bucket upper edge, ≤ 3 % above the true value).
    pub p50_ns: u64,
    /// 99th percentile, ns (same resolution).
    pub p99_ns: u64,
    /// Maximum, ns (exact).
    pub max_ns: u64,
    /// Mean, ns (exact).
    pub mean_ns: f64,
}

/// The statistics of one run of the loop.
///
/// Per tick `k` (all CLOCK_MONOTONIC ns): `deadline_k = start + k · T`, the wake-up `w_k`, the end
/// of the tick's work `e_k`.
/// - *period error*: `|(w_k − w_{k−1}) − T|`, from the second tick on;
/// - *lateness*: `w_k − deadline_k` (the OS's wake-up latency);
/// - *compute time*: `e_k − w_k`;
/// - *overrun*: a tick whose work ends after the next deadline, `e_k > deadline_k + T`, by
///   `e_k − (deadline_k + T)`; counted, the largest kept.
#[derive(Clone, Debug)]
pub struct TimingStats {
    period_ns: u64,
    period_error: DurationHistogram,
    lateness: DurationHistogram,
    compute: DurationHistogram,
    previous_wake_ns: Option<u64>,
    overruns: u64,
    max_overrun_ns: u64,
    skipped_deadlines: u64,
}

impl TimingStats {
    /// Statistics for a loop of period `period_ns`.
    pub fn new(period_ns: u64) -> Self {
        Self {
            period_ns,
            period_error: DurationHistogram::new(),
            lateness: DurationHistogram::new(),
            compute: DurationHistogram::new(),
            previous_wake_ns: None,
            overruns: 0,
            max_overrun_ns: 0,
            skipped_deadlines: 0,
        }
    }

    /// Count the wake-up of a tick: returns its period error, ns (0 for the first tick).
    #[inline]
    pub fn record_wake(&mut self, deadline_ns: u64, woke_ns: u64, skipped: u64) -> u64 {
        self.lateness.record(woke_ns.saturating_sub(deadline_ns));
        self.skipped_deadlines += skipped;
        let error = match self.previous_wake_ns {
            Some(previous) => {
                let error = woke_ns.saturating_sub(previous).abs_diff(self.period_ns);
                self.period_error.record(error);
                error
            }
            None => 0,
        };
        self.previous_wake_ns = Some(woke_ns);
        error
    }

    /// Count the end of the tick's work: returns its compute time, ns.
    #[inline]
    pub fn record_end(&mut self, deadline_ns: u64, woke_ns: u64, end_ns: u64) -> u64 {
        let compute = end_ns.saturating_sub(woke_ns);
        self.compute.record(compute);
        let next_deadline = deadline_ns + self.period_ns;
        if end_ns > next_deadline {
            self.overruns += 1;
            self.max_overrun_ns = self.max_overrun_ns.max(end_ns - next_deadline);
        }
        compute
    }

    /// The figures so far.
    pub fn summary(&self) -> TimingSummary {
        TimingSummary {
            period_ns: self.period_ns,
            ticks: self.lateness.count(),
            period_error: self.period_error.summary(),
            lateness: self.lateness.summary(),
            compute: self.compute.summary(),
            overruns: self.overruns,
            max_overrun_ns: self.max_overrun_ns,
            skipped_deadlines: self.skipped_deadlines,
        }
    }
}

/// The timing figures of a run (see [`TimingStats`] for the definitions).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TimingSummary {
    /// Nominal period, ns.
    pub period_ns: u64,
    /// Ticks run.
    pub ticks: u64,
    /// `|actual period − nominal|`, ns.
    pub period_error: DurationSummary,
    /// Wake-up after the deadline, ns.
    pub lateness: DurationSummary,
    /// Work per tick, ns.
    pub compute: DurationSummary,
    /// Ticks whose work ended after the next deadline.
    pub overruns: u64,
    /// The largest overrun, ns.
    pub max_overrun_ns: u64,
    /// Deadlines skipped after overruns longer than a period.
    pub skipped_deadlines: u64,
}

impl std::fmt::Display for TimingSummary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let us = |ns: u64| ns as f64 / 1e3;
        write!(
            f,
            "{} ticks at {:.0} Hz: period error p50 {:.1} µs, p99 {:.1} µs, max {:.1} µs; lateness p50 {:.1} µs, \
             p99 {:.1} µs; compute p50 {:.1} µs, p99 {:.1} µs, max {:.1} µs; {} overruns (max {:.1} µs), {} deadlines skipped",
            self.ticks,
            1e9 / self.period_ns.max(1) as f64,
            us(self.period_error.p50_ns),
            us(self.period_error.p99_ns),
            us(self.period_error.max_ns),
            us(self.lateness.p50_ns),
            us(self.lateness.p99_ns),
            us(self.compute.p50_ns),
            us(self.compute.p99_ns),
            us(self.compute.max_ns),
            self.overruns,
            us(self.max_overrun_ns),
            self.skipped_deadlines,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn buckets_cover_every_value_with_three_percent_resolution() {
        let mut previous = 0;
        for value in (0..20_000u64).chain([u64::MAX / 3, u64::MAX - 1, u64::MAX]) {
            let bucket = bucket_of(value);
            assert!(bucket < BUCKETS);
            assert!(bucket >= previous || value > 20_000, "monotonic");
            previous = bucket;
            let upper = bucket_upper_ns(bucket);
            assert!(upper >= value, "{value} above its bucket's edge {upper}");
            assert!((upper - value) as f64 <= value as f64 / 32.0, "{value}: edge {upper}");
        }
    }

    #[test]
    fn quantiles_against_a_sort() {
        // A deterministic, skewed sample: 10 000 values from a linear congruential generator.
        let mut state: u64 = 12345;
        let mut values: Vec<u64> = (0..10_000)
            .map(|_| {
                state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                let u = (state >> 11) as f64 / (1u64 << 53) as f64;
                (1e3 * (-u.ln()).powi(2)) as u64 // heavy tail, ns
            })
            .collect();
        let mut histogram = DurationHistogram::new();
        values.iter().for_each(|&v| histogram.record(v));
        values.sort_unstable();
        for q in [0.0, 0.5, 0.9, 0.99, 1.0] {
            let rank = ((q * values.len() as f64).ceil() as usize).max(1);
            let exact = values[rank - 1];
            let estimate = histogram.quantile_ns(q);
            assert!(estimate >= exact && estimate as f64 <= exact as f64 * (1.0 + 1.0 / 32.0) + 1.0, "q {q}");
        }
        assert_eq!(histogram.max_ns(), *values.last().unwrap());
        assert_eq!(DurationHistogram::new().quantile_ns(0.5), 0);
    }

    #[test]
    fn period_error_lateness_and_overruns() {
        let t = 1_000_000;
        let mut stats = TimingStats::new(t);
        // Tick 0 on time, tick 1 woke 30 µs late, tick 2 on time but its work ran 1.5 periods.
        assert_eq!(stats.record_wake(0, 0, 0), 0);
        stats.record_end(0, 0, 200_000);
        assert_eq!(stats.record_wake(t, t + 30_000, 0), 30_000);
        stats.record_end(t, t + 30_000, t + 100_000);
        assert_eq!(stats.record_wake(2 * t, 2 * t, 0), 30_000);
        stats.record_end(2 * t, 2 * t, 2 * t + 1_500_000);
        let summary = stats.summary();
        assert_eq!(summary.ticks, 3);
        assert_eq!(summary.overruns, 1);
        assert_eq!(summary.max_overrun_ns, 500_000);
        assert_eq!(summary.period_error.max_ns, 30_000);
        assert_eq!(summary.lateness.max_ns, 30_000);
        assert_eq!(summary.compute.max_ns, 1_500_000);
    }
}
