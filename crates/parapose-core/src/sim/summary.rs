//! What a run returns: status, metrics and counts (no signals).

use super::status::RunStatus;
use super::tracker::TrackerStats;
use crate::metrics::PoseMetrics;

/// The outcome of one run. The metrics cover the samples run (`0 … samples_run − 1`), so those of
/// a run that stopped early describe its beginning only; their steady-state error is NaN when the
/// run stopped before the window began. The lag is NaN unless the run recorded its signals.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RunSummary {
    /// How it ended.
    pub status: RunStatus,
    /// Complete samples (recorded and in the metrics).
    pub samples_run: usize,
    /// Time of the last complete sample, s (0 when none).
    pub duration_s: f64,
    /// Metrics of `setpoint − true pose`.
    pub metrics: PoseMetrics,
    /// Metrics of `setpoint − pose estimate` (what a tracker-based evaluation, like the thesis's,
    /// measures).
    pub metrics_measured: PoseMetrics,
    /// The tracker's counts, `None` with ideal feedback.
    pub tracker: Option<TrackerStats>,
    /// Most Newton iterations of one plant FK solve.
    pub max_fk_iterations: u32,
}
