//! The live status of a run: a handful of atomics the loop stores at the end of every tick and any
//! other thread reads at any time (a status line, a UI). Stores are relaxed and per field: a reader
//! may see fields of two neighbouring ticks, which is fine for display; nothing here is used for
//! control.

use std::sync::atomic::{AtomicU64, Ordering};

/// The shared board (all fields SI; NaN before the first tick).
#[derive(Debug)]
pub struct RunStatus {
    tick: AtomicU64,
    time_s: AtomicU64,
    position_error_m: AtomicU64,
    angle_error_rad: AtomicU64,
    tracker_age_s: AtomicU64,
    tracker_samples: AtomicU64,
    angle_only: AtomicU64,
    period_error_p99_s: AtomicU64,
    period_error_max_s: AtomicU64,
    overruns: AtomicU64,
}

/// One reading of the board.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StatusSnapshot {
    /// The last tick run.
    pub tick: u64,
    /// Its trajectory time, s.
    pub time_s: f64,
    /// `|p_setpoint − p̂|` on x, y, z at that tick (the estimate's tracking error), m.
    pub position_error_m: f64,
    /// The largest of `|α, β, γ setpoint − estimate|`, rad.
    pub angle_error_rad: f64,
    /// Age of the latest tracker sample, s.
    pub tracker_age_s: f64,
    /// Tracker samples used so far.
    pub tracker_samples: u64,
    /// Whether the feedback is angle-only (tracker stale).
    pub angle_only: bool,
    /// Period error p99 and max so far, s (refreshed every [`TIMING_REFRESH_TICKS`] ticks).
    pub period_error_p99_s: f64,
    /// See `period_error_p99_s`.
    pub period_error_max_s: f64,
    /// Overruns so far (refreshed with the timing).
    pub overruns: u64,
}

/// The loop refreshes the timing fields every this many ticks (a summary of the histograms).
pub const TIMING_REFRESH_TICKS: u64 = 256;

fn nan() -> AtomicU64 {
    AtomicU64::new(f64::NAN.to_bits())
}

impl Default for RunStatus {
    fn default() -> Self {
        Self {
            tick: AtomicU64::new(0),
            time_s: nan(),
            position_error_m: nan(),
            angle_error_rad: nan(),
            tracker_age_s: nan(),
            tracker_samples: AtomicU64::new(0),
            angle_only: AtomicU64::new(0),
            period_error_p99_s: nan(),
            period_error_max_s: nan(),
            overruns: AtomicU64::new(0),
        }
    }
}

fn put(slot: &AtomicU64, value: f64) {
    slot.store(value.to_bits(), Ordering::Relaxed);
}

fn get(slot: &AtomicU64) -> f64 {
    f64::from_bits(slot.load(Ordering::Relaxed))
}

impl RunStatus {
    /// The loop's store at the end of a tick (no allocation, no lock).
    #[allow(clippy::too_many_arguments)] // one store per field, called from one place
    pub fn store_tick(
        &self,
        tick: u64,
        time_s: f64,
        setpoint: &[f64; 6],
        estimate: &[f64; 6],
        tracker_age_s: f64,
        tracker_samples: u64,
        angle_only: bool,
    ) {
        let position = (0..3).map(|i| (setpoint[i] - estimate[i]).powi(2)).sum::<f64>().sqrt();
        let angle = (3..6).map(|i| (setpoint[i] - estimate[i]).abs()).fold(0.0, f64::max);
        self.tick.store(tick, Ordering::Relaxed);
        put(&self.time_s, time_s);
        put(&self.position_error_m, position);
        put(&self.angle_error_rad, angle);
        put(&self.tracker_age_s, tracker_age_s);
        self.tracker_samples.store(tracker_samples, Ordering::Relaxed);
        self.angle_only.store(u64::from(angle_only), Ordering::Relaxed);
    }

    /// The loop's store of the timing so far.
    pub fn store_timing(&self, period_error_p99_s: f64, period_error_max_s: f64, overruns: u64) {
        put(&self.period_error_p99_s, period_error_p99_s);
        put(&self.period_error_max_s, period_error_max_s);
        self.overruns.store(overruns, Ordering::Relaxed);
    }

    /// The board now.
    pub fn snapshot(&self) -> StatusSnapshot {
        StatusSnapshot {
            tick: self.tick.load(Ordering::Relaxed),
            time_s: get(&self.time_s),
            position_error_m: get(&self.position_error_m),
            angle_error_rad: get(&self.angle_error_rad),
            tracker_age_s: get(&self.tracker_age_s),
            tracker_samples: self.tracker_samples.load(Ordering::Relaxed),
            angle_only: self.angle_only.load(Ordering::Relaxed) != 0,
            period_error_p99_s: get(&self.period_error_p99_s),
            period_error_max_s: get(&self.period_error_max_s),
            overruns: self.overruns.load(Ordering::Relaxed),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_snapshot_reads_what_the_loop_stored() {
        let status = RunStatus::default();
        assert!(status.snapshot().time_s.is_nan());
        let setpoint = [0.0, 0.0, 0.3, 0.0, 0.0, 0.0];
        let estimate = [3e-4, 4e-4, 0.3, 0.0, -0.002, 0.001];
        status.store_tick(7, 0.007, &setpoint, &estimate, 0.02, 3, true);
        status.store_timing(1e-4, 2e-3, 1);
        let s = status.snapshot();
        assert_eq!((s.tick, s.tracker_samples, s.angle_only, s.overruns), (7, 3, true, 1));
        assert!((s.position_error_m - 5e-4).abs() < 1e-12);
        assert!((s.angle_error_rad - 0.002).abs() < 1e-15);
        assert_eq!((s.time_s, s.tracker_age_s, s.period_error_max_s), (0.007, 0.02, 2e-3));
    }
}
