//! The runtime's pose estimator: forward kinematics of the measured actuator angles at the loop
//! rate, corrected by the slow, delayed tracker (latency-compensated).
//!
//! **Model.** `p̂_k = FK_model(θ_k) + c`, with `θ_k` the measured angles of tick `k` and `c` a
//! six-axis correction. FK runs on the controller's model robot, warm-started from the previous
//! FK pose (one or two Newton steps at 1 kHz). The correction absorbs what the angles cannot see:
//! the as-built geometry's difference from the model, potentiometer offsets, a drifting base.
//!
//! **Tracker update** (fused feedback). When a new sample `z` arrives at `a` (CLOCK_MONOTONIC),
//! it was captured at `a − latency`; the FK pose of that instant `FK(θ(a − latency))` is taken
//! from a history of the last [`HISTORY_LEN`] ticks (the newest entry not after the capture, or
//! the oldest), and `c ← c + g · ((z − FK(θ(a − latency))) − c)` with gain `g` in `(0, 1]`
//! (`g = 1`: the latest innovation; smaller: averages the tracker's noise over `~1/g` samples).
//! Comparing the sample with the FK of the same instant, rather than of now, is the latency
//! compensation: the tracker corrects the slowly varying offset, the angles carry the motion.
//!
//! **Angle-only feedback** (tracker stale). No new samples: `c` is held, so the estimate stays
//! continuous (no step when the tracker drops out) and follows the angles.

#![cfg_attr(not(test), deny(clippy::unwrap_used, clippy::expect_used, clippy::panic))]

use parapose_core::kinematics::{forward_kinematics, FkFailure, FkOptions};
use parapose_core::{Pose, RobotModel, LEG_COUNT};

use crate::io::TrackerSample;

/// Ticks of FK history kept for the latency compensation (0.5 s at 1 kHz).
pub const HISTORY_LEN: usize = 512;

/// Settings of the estimator.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EstimatorConfig {
    /// The tracker's latency from capture to arrival, s (`>= 0`; the thesis's C-Track: 35 ms).
    pub tracker_latency_s: f64,
    /// Gain `g` of the correction update, in `(0, 1]`.
    pub correction_gain: f64,
    /// The FK solver.
    pub fk: FkOptions,
}

impl Default for EstimatorConfig {
    /// 35 ms latency, gain 0.2 (the tracker's noise averaged over ~5 samples, ~170 ms at 29 Hz).
    fn default() -> Self {
        Self { tracker_latency_s: 0.035, correction_gain: 0.2, fk: FkOptions::default() }
    }
}

/// The estimator's state (preallocated; no allocation per tick).
#[derive(Clone, Debug)]
pub struct Estimator {
    model: RobotModel,
    config: EstimatorConfig,
    latency_ns: u64,
    pose_fk: Pose,
    correction: [f64; 6],
    history_ns: [u64; HISTORY_LEN],
    history_pose: [[f64; 6]; HISTORY_LEN],
    history_len: usize,
    history_head: usize,
    last_sequence: u64,
    samples_used: u64,
}

impl Estimator {
    /// An estimator on `model` whose FK starts from `start_guess`.
    pub fn new(model: RobotModel, config: EstimatorConfig, start_guess: &Pose) -> Self {
        Self {
            model,
            latency_ns: crate::clock::seconds_to_ns(config.tracker_latency_s),
            config,
            pose_fk: *start_guess,
            correction: [0.0; 6],
            history_ns: [0; HISTORY_LEN],
            history_pose: [[0.0; 6]; HISTORY_LEN],
            history_len: 0,
            history_head: 0,
            last_sequence: 0,
            samples_used: 0,
        }
    }

    /// FK of the angles measured at `measured_ns` (CLOCK_MONOTONIC); records it in the history.
    /// On failure the state is unchanged.
    pub fn update_angles(
        &mut self,
        angles_rad: &[f64; LEG_COUNT],
        measured_ns: u64,
    ) -> Result<(), FkFailure> {
        let solution = forward_kinematics(&self.model, angles_rad, &self.pose_fk, &self.config.fk)?;
        self.pose_fk = solution.pose;
        self.history_head = (self.history_head + 1) % HISTORY_LEN;
        self.history_ns[self.history_head] = measured_ns;
        self.history_pose[self.history_head] = solution.pose.to_array();
        self.history_len = (self.history_len + 1).min(HISTORY_LEN);
        Ok(())
    }

    /// Use `sample` if it is new (a sequence not seen yet, and finite — the supervisor checks
    /// that first); returns `true` when it updated the correction.
    pub fn update_tracker(&mut self, sample: &TrackerSample) -> bool {
        if sample.sequence == self.last_sequence || self.history_len == 0 {
            return false;
        }
        self.last_sequence = sample.sequence;
        let capture_ns = sample.arrival_ns.saturating_sub(self.latency_ns);
        let at_capture = self.fk_at(capture_ns);
        let gain = self.config.correction_gain;
        for ((c, z), fk) in self.correction.iter_mut().zip(&sample.pose).zip(&at_capture) {
            *c += gain * ((z - fk) - *c);
        }
        self.samples_used += 1;
        true
    }

    /// The newest FK pose recorded at or before `time_ns`, or the oldest kept.
    fn fk_at(&self, time_ns: u64) -> [f64; 6] {
        let mut index = self.history_head;
        for _ in 0..self.history_len {
            if self.history_ns[index] <= time_ns {
                return self.history_pose[index];
            }
            index = (index + HISTORY_LEN - 1) % HISTORY_LEN;
        }
        let oldest = (self.history_head + HISTORY_LEN + 1 - self.history_len) % HISTORY_LEN;
        self.history_pose[oldest]
    }

    /// The estimate `FK(θ) + c`, m and rad.
    pub fn estimate(&self) -> [f64; 6] {
        let fk = self.pose_fk.to_array();
        std::array::from_fn(|axis| fk[axis] + self.correction[axis])
    }

    /// The FK pose of the latest angles, m and rad.
    pub fn pose_fk(&self) -> [f64; 6] {
        self.pose_fk.to_array()
    }

    /// The correction `c`, m and rad.
    pub fn correction(&self) -> [f64; 6] {
        self.correction
    }

    /// Tracker samples that updated the correction.
    pub fn samples_used(&self) -> u64 {
        self.samples_used
    }

    /// The model robot.
    pub fn model(&self) -> &RobotModel {
        &self.model
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use parapose_core::kinematics::inverse_kinematics;
    use parapose_core::presets::thesis_spec;

    #[test]
    fn the_correction_compares_the_sample_with_the_fk_of_its_capture_instant() {
        let model = RobotModel::new(&thesis_spec()).unwrap();
        let home = model.home();
        let config = EstimatorConfig { tracker_latency_s: 0.035, correction_gain: 1.0, ..Default::default() };
        let mut estimator = Estimator::new(model.clone(), config, &home);
        // The platform moves in x at 10 mm/s; the tracker sees the truth plus a 1 mm offset in y,
        // 35 ms late.
        let pose_at = |t: f64| {
            let mut p = home.to_array();
            p[0] += 0.01 * t;
            p
        };
        let ms = 1_000_000u64;
        for k in 0..100u64 {
            let angles = inverse_kinematics(&model, &Pose::from_array(pose_at(k as f64 * 1e-3))).angles_rad;
            estimator.update_angles(&angles, k * ms).unwrap();
        }
        let mut captured = pose_at(0.099 - 0.035);
        captured[1] += 1e-3;
        let sample = TrackerSample { pose: captured, arrival_ns: 99 * ms, sequence: 1, capture_ns: None };
        assert!(estimator.update_tracker(&sample));
        assert!(!estimator.update_tracker(&sample), "the same sample is used once");
        let c = estimator.correction();
        // The delay is compensated: no x error from the motion, the y offset found.
        assert!(c[0].abs() < 1e-9, "{c:?}");
        assert!((c[1] - 1e-3).abs() < 1e-9, "{c:?}");
        let estimate = estimator.estimate();
        let truth = pose_at(0.099);
        assert!((estimate[0] - truth[0]).abs() < 1e-9 && (estimate[1] - truth[1] - 1e-3).abs() < 1e-9);
    }
}
