//! Tracking metrics of a pose response against its setpoint (thesis eq. 4.9 and 5.7, docs/design.md §7).
//!
//! Per axis `x, y, z` (m) and `alpha, beta, gamma` (rad), of the error `e = setpoint − response`
//! (angle errors wrapped to `(−π, π]`), over samples at times `t_0 … t_n`, with `t` counted from
//! the first sample and `T = t_n − t_0`:
//!
//! - ITAE `∫ t |e| dt` (m·s² or rad·s², eq. 4.9), trapezoidal rule;
//! - normalised ITAE `∫ (t/T) |e| d(t/T) = ITAE / T²` (m or rad, eq. 5.7): for a constant error
//!   it is `|e|/2` whatever the duration, so runs of different lengths compare;
//! - RMS `√((1/T) ∫ e² dt)` (m or rad), trapezoidal rule;
//! - max `|e|` over all samples (m or rad);
//! - steady-state error: max `|e|` over the final window (default the last 25 % of the planned
//!   duration, [`MetricsOptions::steady_state_fraction`]), m or rad;
//! - lag (s): the delay of the response behind the setpoint at the peak of their
//!   cross-correlation ([`estimate_lag`]); it needs the whole signals, so the streaming
//!   [`MetricsAccumulator`] leaves it NaN and [`pose_metrics`] (or the simulator, when it records
//!   signals) fills it in.
//!
//! A metric that is undefined is NaN: every metric of an empty run, the integrals of a single
//! sample (`T = 0`), the steady-state error of a run that stopped before its window began, the lag
//! of an axis whose setpoint does not vary beyond a straight line.

mod accumulator;
mod axis;
mod compute;
mod lag;
mod options;

pub use accumulator::{pose_error, MetricsAccumulator};
pub use axis::{AxisMetrics, PoseMetrics, AXIS_COUNT, AXIS_NAMES, METRIC_NAMES};
pub(crate) use compute::fill_lags;
pub use compute::{pose_metrics, MetricsError};
pub use lag::estimate_lag;
pub use options::{MetricsOptions, DEFAULT_MAX_LAG_S, DEFAULT_STEADY_STATE_FRACTION};
