//! The pose estimator of Parapose's cascade: the pose from the actuator angles (FK of the
//! controller's model, every sample), corrected by the tracker's offset against it (latency
//! compensated, its change with the pose regressed, steps detected, noise averaged out).

use super::offset::{OffsetEstimator, OffsetSettings};
use super::offset_slopes::OffsetSlopes;
use super::smoother::ThirdOrderSmoother;
use crate::kinematics::{FkFailure, FkOptions};
use crate::legs::ParallelRobot;
use crate::model::LEG_COUNT;
use crate::pose::Pose;
use crate::sim_error::{check, SimError};

/// Samples of angle poses kept for latency compensation: a tracker sample captured up to this
/// many samples ago (1.024 s at 1 kHz) is matched to the angle pose of its capture time.
pub const HISTORY_SAMPLES: usize = 1024;

/// The settings of a [`PoseEstimator`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EstimatorSpec {
    /// Memory of the offset's running mean, s (finite, `> 0`): how fast a slowly varying offset
    /// (the model's geometric error along the trajectory) is followed, against how much tracker
    /// noise is averaged out.
    pub window_s: f64,
    /// Memory of the regression of the offset on the angle pose ([`OffsetSlopes`]), s (`>= 0`;
    /// infinite = never forget; 0 = no regression: the offset is taken as constant along the
    /// trajectory, and a running mean of `window_s` follows its changes late).
    pub slope_memory_s: f64,
    /// CUSUM drift of the step detector, tracker noise σ (`> 0`).
    pub drift_sigma: f64,
    /// CUSUM threshold of the step detector, tracker noise σ (`> 0`).
    pub threshold_sigma: f64,
    /// Largest rate at which the offset applied to the setpoint moves on x, y, z, m/s (`> 0`;
    /// infinite = none): a step of the offset becomes a ramp the actuators can follow without
    /// saturating their servos.
    pub position_rate_m_s: f64,
    /// Largest rate of the applied offset on the angles, rad/s (`> 0`; infinite = none).
    pub angle_rate_rad_s: f64,
    /// Time constant of each of the three low-pass stages the rate-limited offset passes before
    /// it moves the joint targets, s (finite, `>= 0`): rounds the ramp's corners.
    pub smoothing_s: f64,
    /// Floor of the estimated tracker noise on x, y, z, m (`> 0`).
    pub position_sigma_floor_m: f64,
    /// Floor of the estimated tracker noise on the angles, rad (`> 0`).
    pub angle_sigma_floor_rad: f64,
}

impl Default for EstimatorSpec {
    /// Window 1 s; slope memory 20 s (the geometric error does not change, so the memory only
    /// has to outlast the trajectory's period); CUSUM κ = 1 σ, h = 8 σ (a false detection about
    /// once in 10⁷ samples of white noise per axis and side, a 2.8 σ step detected after about 5
    /// samples); smoothing 50 ms (99 % of a step in 0.42 s: the feedforward differentiates the
    /// targets three times, and with 10 ms each offset update of the 29 Hz tracker made the joint
    /// setpoints jump by up to 0.08 rad in 1 ms on `thesis-experiment`, 84 ticks at the 10 V
    /// saturation, against 0.94 rad/s at most and none at 50 ms with the same steady state:
    /// `benches/cascade_smoothing.py`); noise floors 1 µm and 1 µrad.
    fn default() -> Self {
        Self {
            window_s: 1.0,
            slope_memory_s: 20.0,
            drift_sigma: 1.0,
            threshold_sigma: 8.0,
            position_rate_m_s: 0.02,
            angle_rate_rad_s: 0.2,
            smoothing_s: 0.05,
            position_sigma_floor_m: 1e-6,
            angle_sigma_floor_rad: 1e-6,
        }
    }
}

impl EstimatorSpec {
    /// `Ok(self)` when every setting is in range.
    pub fn validate(self) -> Result<Self, SimError> {
        check("estimator.window_s", self.window_s, "finite and > 0", |v| v > 0.0)?;
        check("estimator.drift_sigma", self.drift_sigma, "finite and > 0", |v| v > 0.0)?;
        check("estimator.threshold_sigma", self.threshold_sigma, "finite and > 0", |v| v > 0.0)?;
        let positive = |v: f64| !v.is_nan() && v > 0.0;
        if self.slope_memory_s.is_nan() || self.slope_memory_s < 0.0 {
            return Err(SimError::InvalidParameter {
                name: "estimator.slope_memory_s",
                value: self.slope_memory_s,
                expected: ">= 0 (0: no regression, inf: never forget)",
            });
        }
        if !positive(self.position_rate_m_s) {
            return Err(SimError::InvalidParameter {
                name: "estimator.position_rate_m_s",
                value: self.position_rate_m_s,
                expected: "> 0 (inf for no limit)",
            });
        }
        if !positive(self.angle_rate_rad_s) {
            return Err(SimError::InvalidParameter {
                name: "estimator.angle_rate_rad_s",
                value: self.angle_rate_rad_s,
                expected: "> 0 (inf for no limit)",
            });
        }
        check("estimator.smoothing_s", self.smoothing_s, "finite and >= 0", |v| v >= 0.0)?;
        check("estimator.position_sigma_floor_m", self.position_sigma_floor_m, "finite and > 0", |v| {
            v > 0.0
        })?;
        check("estimator.angle_sigma_floor_rad", self.angle_sigma_floor_rad, "finite and > 0", |v| v > 0.0)?;
        Ok(self)
    }
}

/// Counters of the measurements an estimator took and ignored.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct EstimatorStats {
    /// Tracker samples used.
    pub measurements: u64,
    /// Tracker samples ignored: captured before the oldest angle pose kept, or in the future.
    pub stale: u64,
    /// Steps of the offset detected (all axes).
    pub steps_detected: u64,
}

/// The estimate `p̂_k = FK_model(θ_m,k) + b̂_k` and the offset `b̂` the controller removes from its
/// setpoint (docs/design.md §5's cascade, with the pose feedback made an estimator):
///
/// - every sample `k` (step `dt`), the *angle pose* `a_k = FK_model(θ_m,k)` of the measured
///   actuator angles, warm-started from `a_{k−1}` and verified by IK, kept for
///   [`HISTORY_SAMPLES`] samples;
/// - at every new tracker sample `y`, captured at `c` (s, on the same clock as `k dt`), the
///   residual `r = y − a_j`, `j = round(c / dt)`: the angle pose when the tracker looked, so the
///   tracker's latency does not enter; `r` feeds an [`OffsetSlopes`] regression on `a_j` (memory
///   `slope_memory_s`), and per axis `r − G (a_j − a_ref)`, the residual less the slopes' part,
///   feeds an [`OffsetEstimator`] (a running mean over `window_s` that restarts at detected
///   steps; at a step the regression's intercept restarts too, its slopes are kept);
/// - the offset `b̂` is that mean plus `G (a_k − a_ref)` at the latest angle pose, rate-limited
///   (`position_rate_m_s`, `angle_rate_rad_s`), through a [`ThirdOrderSmoother`] of
///   `smoothing_s`.
///
/// `r` is what the angles do not tell: disturbances on the platform, the model's geometric error,
/// potentiometer offsets (each as a pose offset at the current pose), plus the tracker's noise,
/// which the mean averages down as `σ/√n`. Steering the joints to `IK_model(s_k − b̂_k)` puts the
/// true pose on the setpoint `s_k` as far as `b̂` is right; the joint loop then closes on the
/// actuator angles, which are fast and quiet, instead of on the tracker, which is late, slow and
/// noisy.
///
/// O(1) per sample: one warm-started FK (two Newton iterations at 1 kHz), no allocation after
/// [`PoseEstimator::new`].
#[derive(Clone, Debug)]
pub struct PoseEstimator {
    dt_s: f64,
    history: Box<[[f64; 6]]>,
    sample: Option<usize>,
    angle_pose: Pose,
    offsets: [OffsetEstimator; 6],
    slopes: Option<OffsetSlopes>,
    rate_limits: [f64; 6],
    limited: [f64; 6],
    smoother: ThirdOrderSmoother<6>,
    last_capture_s: f64,
    measured: bool,
    stats: EstimatorStats,
}

impl PoseEstimator {
    /// An estimator for a loop of step `dt_s` (s, `> 0`) fed tracker samples about every
    /// `measurement_interval_s` (s, `>= dt_s`; sets the window in samples), whose first angle
    /// pose is searched from `guess`. Allocates its history (once; the updates allocate nothing).
    pub fn new(
        spec: EstimatorSpec,
        dt_s: f64,
        measurement_interval_s: f64,
        guess: &Pose,
    ) -> Result<Self, SimError> {
        let spec = spec.validate()?;
        check("dt_s", dt_s, "finite and > 0", |v| v > 0.0)?;
        check("estimator measurement interval", measurement_interval_s, "finite and > 0", |v| v > 0.0)?;
        let samples_in = |seconds: f64| (seconds / measurement_interval_s.max(dt_s)).max(1.0);
        let window = samples_in(spec.window_s);
        let settings = |floor| OffsetSettings {
            window,
            drift_sigma: spec.drift_sigma,
            threshold_sigma: spec.threshold_sigma,
            sigma_floor: floor,
        };
        let offsets = std::array::from_fn(|axis| {
            OffsetEstimator::new(settings(if axis < 3 {
                spec.position_sigma_floor_m
            } else {
                spec.angle_sigma_floor_rad
            }))
        });
        Ok(Self {
            dt_s,
            history: vec![[0.0; 6]; HISTORY_SAMPLES].into_boxed_slice(),
            sample: None,
            angle_pose: *guess,
            offsets,
            slopes: (spec.slope_memory_s > 0.0).then(|| OffsetSlopes::new(samples_in(spec.slope_memory_s))),
            rate_limits: std::array::from_fn(|axis| {
                if axis < 3 {
                    spec.position_rate_m_s
                } else {
                    spec.angle_rate_rad_s
                }
            }),
            limited: [0.0; 6],
            smoother: ThirdOrderSmoother::new(spec.smoothing_s, [0.0; 6]),
            last_capture_s: f64::NAN,
            measured: false,
            stats: EstimatorStats::default(),
        })
    }

    /// The angle pose of sample `k` from the measured joint values `angles_rad` (the robot's
    /// joint unit: rad for cranks, m for struts); stored for the tracker samples captured at `k`.
    /// Fails (and stores nothing) when the joints assemble no verified pose of the model near
    /// the last one.
    pub fn update_angles(
        &mut self,
        model: &ParallelRobot,
        k: usize,
        angles_rad: &[f64; LEG_COUNT],
        options: &FkOptions,
    ) -> Result<[f64; 6], FkFailure> {
        let solution = model.forward_kinematics_with(angles_rad, &self.angle_pose, options)?;
        self.angle_pose = solution.pose;
        let pose = solution.pose.to_array();
        self.history[k % HISTORY_SAMPLES] = pose;
        self.sample = Some(k);
        Ok(pose)
    }

    /// Take the tracker sample `pose` (m, rad) captured at `capture_s` (s). A sample with the
    /// capture time of the last one is the same sample held (ignored, not counted); one older
    /// than the history or newer than the last angle pose is counted stale. Returns whether it
    /// was used.
    pub fn measure(&mut self, capture_s: f64, pose: &[f64; 6]) -> bool {
        if capture_s == self.last_capture_s {
            return false;
        }
        let Some(latest) = self.sample else {
            return false;
        };
        let index = (capture_s / self.dt_s).round();
        let age = latest as f64 - index;
        let usable = index >= 0.0
            && (0.0..HISTORY_SAMPLES as f64).contains(&age)
            && pose.iter().all(|v| v.is_finite());
        if !usable {
            self.stats.stale += 1;
            return false;
        }
        self.last_capture_s = capture_s;
        let angle_pose = self.history[index as usize % HISTORY_SAMPLES];
        let residual: [f64; 6] = std::array::from_fn(|axis| pose[axis] - angle_pose[axis]);
        let slope_term = self.slope_term(&angle_pose);
        for (axis, offset) in self.offsets.iter_mut().enumerate() {
            let steps_before = offset.steps_detected();
            offset.push(residual[axis] - slope_term[axis]);
            let steps = offset.steps_detected() - steps_before;
            if steps > 0 {
                if let Some(slopes) = self.slopes.as_mut() {
                    slopes.restart_intercept(axis);
                }
            }
            self.stats.steps_detected += u64::from(steps);
        }
        if let Some(slopes) = self.slopes.as_mut() {
            slopes.push(&angle_pose, &residual);
        }
        // The first offset enters from zero through the rate limit and the smoother like every
        // later change: set at once, its step went through the feedforward's third derivative
        // (0.35 rad joint-setpoint steps at 100 Hz, 0.3 rad in 1 ms at 1 kHz).
        self.measured = true;
        self.stats.measurements += 1;
        true
    }

    /// Advance the offset's smoothing by one step; returns the offset `b̂` to remove from the
    /// setpoint (m, rad; zero before the first tracker sample).
    pub fn step_offset(&mut self) -> [f64; 6] {
        if !self.measured {
            return [0.0; 6];
        }
        let raw = self.raw_offset();
        for ((limited, target), rate) in self.limited.iter_mut().zip(&raw).zip(&self.rate_limits) {
            let bound = rate * self.dt_s;
            *limited += (target - *limited).clamp(-bound, bound);
        }
        self.smoother.step(self.dt_s, &self.limited)
    }

    /// The offset at the latest angle pose before rate limit and smoothing (m, rad): the running
    /// means plus the slopes' part.
    pub fn raw_offset(&self) -> [f64; 6] {
        let slope_term = self.slope_term(&self.angle_pose.to_array());
        std::array::from_fn(|axis| self.offsets[axis].mean() + slope_term[axis])
    }

    /// The slopes' part of the offset at `angle_pose`, shrunk against the residuals' estimated
    /// noise (zero without the regression).
    fn slope_term(&self, angle_pose: &[f64; 6]) -> [f64; 6] {
        self.slopes.as_ref().map_or([0.0; 6], |slopes| {
            slopes.slope_term(angle_pose, &std::array::from_fn(|axis| self.offsets[axis].sigma()))
        })
    }

    /// The estimate `p̂ = a_k + b̂` of the latest sample (m, rad).
    pub fn pose(&self) -> [f64; 6] {
        let offset = self.smoother.output();
        let angle_pose = self.angle_pose.to_array();
        std::array::from_fn(|axis| angle_pose[axis] + if self.measured { offset[axis] } else { 0.0 })
    }

    /// The counters.
    pub fn stats(&self) -> EstimatorStats {
        self.stats
    }
}

/// The pose estimator a preset runs with, `None` for the presets that close on the pose
/// feedback: `parapose-cascade` takes [`EstimatorSpec::default`] (the joint controller is
/// [`model_based_preset`](crate::control::model_based_preset)'s).
pub fn preset_estimator(name: &str) -> Option<EstimatorSpec> {
    (name == "parapose-cascade").then(EstimatorSpec::default)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::inverse_kinematics;
    use crate::model::RobotModel;
    use crate::presets::thesis_spec;
    use crate::trajectory::ThesisTrajectory;

    /// A moving platform seen by a tracker 35 ms late at 29 Hz with a constant offset: matching
    /// each sample to the angle pose of its capture time recovers the offset exactly; matching it
    /// to the latest angle pose would read the motion during the latency as offset.
    #[test]
    fn latency_is_compensated_by_the_capture_time() {
        let model = RobotModel::new(&thesis_spec()).unwrap();
        let dt = 1e-3;
        let offset = [1e-3, -2e-3, 5e-4, 1e-3, 0.0, -1e-3];
        let pose_at = |k: usize| ThesisTrajectory::Linear.pose_at(k as f64 * dt);
        let spec = EstimatorSpec { smoothing_s: 0.0, ..EstimatorSpec::default() };
        let mut estimator = PoseEstimator::new(spec, dt, 1.0 / 29.0, &pose_at(0)).unwrap();
        let latency = 35;
        let mut largest_lag_error: f64 = 0.0;
        for k in 0..3000 {
            let angles = inverse_kinematics(&model, &pose_at(k)).angles_rad;
            let now =
                estimator.update_angles(&model.clone().into(), k, &angles, &FkOptions::default()).unwrap();
            // A capture every 1/29 s, delivered 35 ms later.
            if k >= latency && ((k - latency) as f64 * dt * 29.0).fract() < 29.0 * dt {
                let capture = k - latency;
                let seen: [f64; 6] = std::array::from_fn(|i| pose_at(capture).to_array()[i] + offset[i]);
                assert!(estimator.measure(capture as f64 * dt, &seen));
                for axis in 0..3 {
                    largest_lag_error = largest_lag_error.max((seen[axis] - now[axis] - offset[axis]).abs());
                }
            }
            estimator.step_offset();
        }
        let raw = estimator.raw_offset();
        for axis in 0..6 {
            assert!(
                (raw[axis] - offset[axis]).abs() < 1e-9,
                "axis {axis}: {} vs {}",
                raw[axis],
                offset[axis]
            );
        }
        assert!(largest_lag_error > 1e-4, "the trajectory moves during the latency: {largest_lag_error}");
        let pose = estimator.pose();
        let truth = pose_at(2999).to_array();
        assert!((0..6).all(|i| (pose[i] - truth[i] - offset[i]).abs() < 1e-9));
        assert_eq!(estimator.stats().stale, 0);
    }

    /// The largest `|raw offset − field(a_k)|` on x, y, z over the last 5 s of 20 s of
    /// `thesis-experiment`, seen at 29 Hz, 35 ms late, with σ 30 µm noise, through an offset that
    /// changes with the pose as a geometric error does (0.8 mm on z over the trajectory).
    fn largest_offset_error_m(slope_memory_s: f64) -> f64 {
        use rand_distr::{Distribution, Normal};
        let model = RobotModel::new(&thesis_spec()).unwrap();
        let dt = 1e-3;
        let pose_at = |k: usize| ThesisTrajectory::Experiment.pose_at(k as f64 * dt).to_array();
        let start = pose_at(0);
        let field = |p: &[f64; 6]| -> [f64; 6] {
            let (dx, dz, dtilt) = (p[0] - start[0], p[2] - start[2], p[3] - start[3]);
            [1e-4 + 0.004 * dz, 1.5e-3 - 0.003 * dx, 3e-4 + 0.02 * dx + 2e-4 * dtilt / 0.0175, 0.0, 0.0, 0.0]
        };
        let spec = EstimatorSpec { slope_memory_s, smoothing_s: 0.0, ..EstimatorSpec::default() };
        let mut estimator = PoseEstimator::new(spec, dt, 1.0 / 29.0, &Pose::from_array(start)).unwrap();
        let mut rng = crate::actuator::stream_rng(11, 0);
        let noise = Normal::new(0.0, 3e-5).unwrap();
        let (latency, mut largest) = (35, 0.0_f64);
        for k in 0..20_000 {
            let angles = inverse_kinematics(&model, &Pose::from_array(pose_at(k))).angles_rad;
            let now =
                estimator.update_angles(&model.clone().into(), k, &angles, &FkOptions::default()).unwrap();
            if k >= latency && ((k - latency) as f64 * dt * 29.0).fract() < 29.0 * dt {
                let captured = pose_at(k - latency);
                let offset = field(&captured);
                let seen: [f64; 6] =
                    std::array::from_fn(|i| captured[i] + offset[i] + noise.sample(&mut rng));
                estimator.measure((k - latency) as f64 * dt, &seen);
            }
            estimator.step_offset();
            if k >= 15_000 {
                let (raw, truth) = (estimator.raw_offset(), field(&now));
                largest = (0..3).fold(largest, |m, axis| m.max((raw[axis] - truth[axis]).abs()));
            }
        }
        largest
    }

    /// With the slopes the offset follows the pose at once; a running mean alone follows it late
    /// (127 µm measured).
    #[test]
    fn an_offset_that_changes_with_the_pose_is_followed_without_lag() {
        let with_slopes = largest_offset_error_m(EstimatorSpec::default().slope_memory_s);
        let mean_only = largest_offset_error_m(0.0);
        // 14 µm measured: the mean of 29 samples of σ 30 µm (5.6 µm) at its largest in 5 s.
        assert!(with_slopes < 25e-6, "with the slopes: {with_slopes:e} m");
        assert!(mean_only > 3.0 * with_slopes, "mean only: {mean_only:e} m, with slopes {with_slopes:e} m");
    }

    #[test]
    fn samples_older_than_the_history_or_from_the_future_are_stale() {
        let model = RobotModel::new(&thesis_spec()).unwrap();
        let home = model.home();
        let mut estimator = PoseEstimator::new(EstimatorSpec::default(), 1e-3, 1e-3, &home).unwrap();
        let angles = inverse_kinematics(&model, &home).angles_rad;
        assert!(!estimator.measure(0.0, &home.to_array()), "no angle pose yet");
        for k in 0..2000 {
            estimator.update_angles(&model.clone().into(), k, &angles, &FkOptions::default()).unwrap();
        }
        assert!(!estimator.measure(0.5, &home.to_array()));
        assert!(!estimator.measure(2.5, &home.to_array()));
        let mut nan = home.to_array();
        nan[2] = f64::NAN;
        assert!(!estimator.measure(1.9, &nan));
        assert_eq!(estimator.stats().stale, 3);
        assert!(estimator.measure(1.99, &home.to_array()));
        assert!(!estimator.measure(1.99, &home.to_array()), "the same sample held");
        assert_eq!(estimator.stats().measurements, 1);
    }

    #[test]
    fn invalid_settings_name_the_field() {
        let home = Pose::from_array([0.0; 6]);
        let bad = EstimatorSpec { window_s: 0.0, ..EstimatorSpec::default() };
        let error = PoseEstimator::new(bad, 1e-3, 1e-3, &home).unwrap_err();
        assert!(error.to_string().contains("estimator.window_s"), "{error}");
        let bad = EstimatorSpec { position_rate_m_s: f64::NAN, ..EstimatorSpec::default() };
        assert!(bad.validate().unwrap_err().to_string().contains("position_rate_m_s"));
        assert!(EstimatorSpec { angle_rate_rad_s: f64::INFINITY, ..EstimatorSpec::default() }
            .validate()
            .is_ok());
    }
}
