//! Settings of the metrics.

/// Default fraction of the duration, at its end, over which the steady-state error is taken.
pub const DEFAULT_STEADY_STATE_FRACTION: f64 = 0.25;

/// Default largest lag searched by the cross-correlation, s. It must stay below half the period of
/// the slowest oscillation of the setpoint, or the search can land on the neighbouring period's
/// peak: 1.5 s suits the thesis trajectories (periods π s and 2π s).
pub const DEFAULT_MAX_LAG_S: f64 = 1.5;

/// Settings of the metrics.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MetricsOptions {
    /// The steady-state window is the last `fraction · T` of the duration `T`, in `(0, 1]`.
    pub steady_state_fraction: f64,
    /// Lags are searched within `±max_lag_s`, s (`> 0`).
    pub max_lag_s: f64,
}

impl MetricsOptions {
    /// `Ok(self)` when the fraction is in `(0, 1]` and the lag bound finite and `> 0`; otherwise
    /// the name of the offending field.
    pub fn validate(self) -> Result<Self, &'static str> {
        if !(self.steady_state_fraction > 0.0 && self.steady_state_fraction <= 1.0) {
            return Err("steady_state_fraction");
        }
        if !(self.max_lag_s.is_finite() && self.max_lag_s > 0.0) {
            return Err("max_lag_s");
        }
        Ok(self)
    }
}

impl Default for MetricsOptions {
    fn default() -> Self {
        Self { steady_state_fraction: DEFAULT_STEADY_STATE_FRACTION, max_lag_s: DEFAULT_MAX_LAG_S }
    }
}
