//! The runtime's side of the core's [`PoseEstimator`] (the one the simulator runs, so the twin
//! and the robot run one estimator): this maps the loop's ticks and CLOCK_MONOTONIC times onto
//! the estimator's sample index and seconds since the run's start.
//!
//! - **Angles.** At tick `k` the estimator takes the angles of the last reply as its sample `k`:
//!   `a_k = FK_model(θ)`, warm-started, verified by IK.
//! - **Tracker.** A new sample arrived at `a` (ns) was captured at `a − latency` (the configured
//!   latency: a tracker's own capture clock is not the loop's). The angles of tick `k` were
//!   received at the end of tick `k − 1`, about `(k − 1)·T` after the run's start, so the capture
//!   instant `c` is the estimator's time `c − start + T` s (sample `round((c − start)/T) + 1`).
//!   The residual against the angle pose of that sample feeds the per-axis running mean with
//!   step detection; samples captured before the run or older than the history are ignored
//!   (counted by the core as stale).
//! - **Offset and estimate.** Every tick the offset `b̂` advances (rate-limited, smoothed; the
//!   core's `step_offset`, as in the simulator) and the estimate is `a_k + b̂` (`a_k` alone
//!   before the first tracker sample). With the tracker stale, `b̂` holds, so the estimate stays
//!   continuous and follows the angles.
//!
//! - **Supervised pose.** The supervisor checks the tracking error on `a_k` plus the *raw*
//!   offset (the running means, before rate limiting and smoothing): the pose where the
//!   latency-compensated tracker puts the platform. The rate limits that keep the control smooth
//!   must not hide a tracker that jumps (a bumped camera): the controller would follow the ramp
//!   and walk the platform away from the setpoint without the error ever looking large.
//!
//! Under [`TrajectoryClock::Ticks`](crate::TrajectoryClock::Ticks) the plant's time is the tick
//! count (the [`SimulatedPlant`](crate::SimulatedPlant)), and wall time drifts from it by every
//! deadline the loop skips: a new sample first read at tick `k` is then taken as arrived at the
//! plant's time `k · T` (during tick `k − 1`'s exchange) and captured `latency` before
//! ([`Estimator::update_tracker_read_at`]), whatever the wall clock says.

#![cfg_attr(not(test), deny(clippy::unwrap_used, clippy::expect_used, clippy::panic))]

use parapose_core::estimator::{EstimatorSpec, PoseEstimator, HISTORY_SAMPLES};
use parapose_core::kinematics::{FkFailure, FkOptions};
use parapose_core::legs::ParallelRobot;
use parapose_core::sim::SimError;
use parapose_core::{Pose, LEG_COUNT};

use crate::drivers::io::TrackerSample;

/// Settings of the estimator.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EstimatorConfig {
    /// The tracker's latency from capture to arrival, s (`>= 0`; the thesis's C-Track: 35 ms).
    pub tracker_latency_s: f64,
    /// The tracker's sample interval, s (`> 0`; sets the offset's window in samples).
    pub tracker_interval_s: f64,
    /// The core estimator's settings (window, step detection, rate limits, smoothing).
    pub spec: EstimatorSpec,
    /// The FK solver.
    pub fk: FkOptions,
}

impl Default for EstimatorConfig {
    /// 35 ms latency, 29 Hz, the core's default estimator.
    fn default() -> Self {
        Self {
            tracker_latency_s: 0.035,
            tracker_interval_s: 1.0 / 29.0,
            spec: EstimatorSpec::default(),
            fk: FkOptions::default(),
        }
    }
}

/// The core's estimator on the loop's clock (preallocated; no allocation per tick).
#[derive(Clone, Debug)]
pub struct Estimator {
    model: ParallelRobot,
    inner: PoseEstimator,
    fk: FkOptions,
    period_s: f64,
    latency_ns: u64,
    start_ns: u64,
    last_sequence: u64,
    angle_pose: [f64; 6],
    last_tick: Option<u64>,
}

impl Estimator {
    /// An estimator on `model` for a loop of period `period_s` whose FK starts from
    /// `start_guess`; refused when the settings are out of range.
    pub fn new(
        model: ParallelRobot,
        config: EstimatorConfig,
        period_s: f64,
        start_guess: &Pose,
    ) -> Result<Self, SimError> {
        let inner = PoseEstimator::new(config.spec, period_s, config.tracker_interval_s, start_guess)?;
        Ok(Self {
            model,
            inner,
            fk: config.fk,
            period_s,
            latency_ns: crate::time::clock::seconds_to_ns(config.tracker_latency_s),
            start_ns: 0,
            last_sequence: 0,
            angle_pose: start_guess.to_array(),
            last_tick: None,
        })
    }

    /// The run's start (its first deadline), CLOCK_MONOTONIC ns: the estimator's time 0.
    pub fn set_start(&mut self, start_ns: u64) {
        self.start_ns = start_ns;
    }

    /// FK of the angles the loop holds at `tick`. Ticks skipped since the last call (passed
    /// deadlines) held the same angles and get the same pose, so that a tracker sample captured
    /// then finds it (a warm-started FK of unchanged angles converges at once; at most one
    /// history's worth). On failure nothing more is stored.
    pub fn update_angles(&mut self, tick: u64, angles_rad: &[f64; LEG_COUNT]) -> Result<(), FkFailure> {
        let first = match self.last_tick {
            Some(last) if tick > last => (last + 1).max(tick.saturating_sub(HISTORY_SAMPLES as u64 - 1)),
            _ => tick,
        };
        for k in first..=tick {
            self.angle_pose = self.inner.update_angles(&self.model, k as usize, angles_rad, &self.fk)?;
        }
        self.last_tick = Some(tick);
        Ok(())
    }

    /// Use `sample` if it is new (a sequence not seen yet; finite — the supervisor checks that
    /// first), placed in time by its arrival on the loop's clock; returns whether the estimator
    /// took it.
    pub fn update_tracker(&mut self, sample: &TrackerSample) -> bool {
        let capture_ns = sample.arrival_ns.saturating_sub(self.latency_ns) as i128;
        let capture_s = (capture_ns - i128::from(self.start_ns)) as f64 * 1e-9 + self.period_s;
        self.measure(sample, capture_s)
    }

    /// [`update_tracker`](Self::update_tracker) for a plant whose time is the tick count
    /// ([`TrajectoryClock::Ticks`](crate::TrajectoryClock::Ticks)): `sample`, first read at
    /// `read_tick`, arrived during the previous tick's exchange, at the plant's time
    /// `read_tick · T`, and was captured `latency` before.
    pub fn update_tracker_read_at(&mut self, sample: &TrackerSample, read_tick: u64) -> bool {
        let capture_s = read_tick as f64 * self.period_s - self.latency_ns as f64 * 1e-9;
        self.measure(sample, capture_s)
    }

    fn measure(&mut self, sample: &TrackerSample, capture_s: f64) -> bool {
        if sample.sequence == self.last_sequence {
            return false;
        }
        self.last_sequence = sample.sequence;
        self.inner.measure(capture_s, &sample.pose)
    }

    /// Advance the offset by `ticks` ticks (the core's `step_offset`, the call the simulator makes
    /// every sample, `ticks` times; at least once, at most a history's worth) and return it: `b̂`,
    /// m and rad (zero before the first tracker sample). The cascade steers the joints to
    /// `IK_model(s_k − b̂)`. The ticks a late wake skipped advance it too, so that `b̂` keeps the
    /// trajectory's clock: stepped once over two ticks, the target kinked by `ḃ · T`, which the
    /// feedforward's jerk estimate amplified by `1/T³` into a servo setpoint swinging by a tenth of
    /// a radian for four ticks (the demo's true error then went to 0.18 mm for 0.2 s).
    pub fn step_offset(&mut self, ticks: u64) -> [f64; 6] {
        for _ in 1..ticks.min(HISTORY_SAMPLES as u64) {
            self.inner.step_offset();
        }
        self.inner.step_offset()
    }

    /// The estimate `a_k + b̂` after the last [`step_offset`](Self::step_offset) (`a_k` alone
    /// before the first tracker sample), m and rad.
    pub fn estimate(&self) -> [f64; 6] {
        self.inner.pose()
    }

    /// The angle pose `a_k` of the last angles, m and rad.
    pub fn angle_pose(&self) -> [f64; 6] {
        self.angle_pose
    }

    /// The pose the supervisor checks: the angle pose plus the raw offset (the angle pose alone
    /// before the first tracker sample), m and rad.
    pub fn supervised_pose(&self) -> [f64; 6] {
        if self.samples_used() == 0 {
            return self.angle_pose;
        }
        let raw = self.raw_offset();
        std::array::from_fn(|axis| self.angle_pose[axis] + raw[axis])
    }

    /// The offset's running means before rate limiting and smoothing, m and rad.
    pub fn raw_offset(&self) -> [f64; 6] {
        self.inner.raw_offset()
    }

    /// Tracker samples the estimator used.
    pub fn samples_used(&self) -> u64 {
        self.inner.stats().measurements
    }

    /// The model robot.
    pub fn model(&self) -> &ParallelRobot {
        &self.model
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use parapose_core::kinematics::inverse_kinematics;
    use parapose_core::presets::thesis_spec;
    use parapose_core::RobotModel;

    #[test]
    fn a_sample_is_compared_with_the_angle_pose_of_its_capture_tick() {
        let model = RobotModel::new(&thesis_spec()).unwrap();
        let home = model.home();
        let config = EstimatorConfig::default();
        let mut estimator = Estimator::new(model.clone().into(), config, 1e-3, &home).unwrap();
        let start_ns = 5_000_000_000u64;
        estimator.set_start(start_ns);
        // The platform moves in x at 10 mm/s; the tracker sees the truth plus a 1 mm offset in
        // y, 35 ms late. Tick k holds the angles received at the end of tick k − 1.
        let pose_at = |t: f64| {
            let mut p = home.to_array();
            p[0] += 0.01 * t;
            p
        };
        for k in 0..100u64 {
            let held_from_s = (k as f64 - 1.0).max(0.0) * 1e-3;
            let angles = inverse_kinematics(&model, &Pose::from_array(pose_at(held_from_s))).angles_rad;
            estimator.update_angles(k, &angles).unwrap();
        }
        let ms = 1_000_000u64;
        let mut captured = pose_at(0.099 - 0.035);
        captured[1] += 1e-3;
        let sample =
            TrackerSample { pose: captured, arrival_ns: start_ns + 99 * ms, sequence: 1, capture_ns: None };
        // On ticks: read at tick 100, it arrived during tick 99's exchange — the same instant.
        let mut on_ticks = estimator.clone();
        assert!(on_ticks.update_tracker_read_at(&sample, 100));
        assert!(!on_ticks.update_tracker_read_at(&sample, 101), "the same sample is used once");
        assert!(estimator.update_tracker(&sample));
        assert!(!estimator.update_tracker(&sample), "the same sample is used once");
        assert_eq!(on_ticks.raw_offset(), estimator.raw_offset());
        // The delay is compensated: no x error from the motion, the y offset found.
        let offset = estimator.raw_offset();
        assert!(offset[0].abs() < 1e-9, "{offset:?}");
        assert!((offset[1] - 1e-3).abs() < 1e-9, "{offset:?}");
        assert_eq!(estimator.samples_used(), 1);
        let supervised = estimator.supervised_pose();
        let truth = pose_at(0.098);
        assert!((supervised[0] - truth[0]).abs() < 1e-9 && (supervised[1] - truth[1] - 1e-3).abs() < 1e-9);
        // A sample captured before the run is not used.
        let early = TrackerSample { arrival_ns: start_ns, sequence: 2, ..sample };
        assert!(!estimator.update_tracker(&early));
        // A second sample 3 mm further in y: the offset moves towards the new mean (rate limit,
        // smoothing) one tick at a time; ticks skipped by a late wake advance it as the ticks
        // would have.
        estimator.step_offset(1);
        for k in 100..110u64 {
            let angles =
                inverse_kinematics(&model, &Pose::from_array(pose_at((k - 1) as f64 * 1e-3))).angles_rad;
            estimator.update_angles(k, &angles).unwrap();
        }
        let mut shifted = pose_at(0.108 - 0.035);
        shifted[1] += 4e-3;
        let later =
            TrackerSample { pose: shifted, arrival_ns: start_ns + 108 * ms, sequence: 3, capture_ns: None };
        assert!(estimator.update_tracker(&later));
        let mut per_tick = estimator.clone();
        let first = per_tick.step_offset(1);
        let second = per_tick.step_offset(1);
        let third = per_tick.step_offset(1);
        assert!(first[1] > 0.0 && second[1] > first[1] && third[1] > second[1], "{first:?} {third:?}");
        let mut skipping = estimator.clone();
        assert_eq!(skipping.step_offset(0), first, "at least one step");
        assert_eq!(skipping.step_offset(2), third);
    }
}
