//! The pose tracker model: a camera-type tracker (the thesis's C-Track) that samples the true
//! pose at a fixed rate, delivers each sample a fixed latency later, with noise, dropouts and the
//! quantisation of its wire format.

use std::collections::VecDeque;

use rand::RngExt;
use rand_distr::{Distribution, StandardNormal};

use crate::actuator::{stream_rng, ActuatorRng};
use crate::ranges::{TRACKER_LATENCY_S, TRACKER_RATE_HZ};
use crate::sim_error::{check, check_range, SimError};

/// Position resolution of the thesis's ASCII wire format: mm with 4 decimals, m.
pub const WIRE_POSITION_STEP_M: f64 = 1e-7;
/// Angle resolution of the thesis's ASCII wire format: rad with 7 decimals, rad.
pub const WIRE_ANGLE_STEP_RAD: f64 = 1e-7;

/// Relative tolerance, in simulation steps, when placing a capture or a delivery on the grid (so
/// that `c = k · dt` computed two ways lands on sample `k`).
const GRID_TOLERANCE: f64 = 1e-9;

/// Parameters of the tracker model.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrackerParams {
    /// Sample rate, Hz ([`TRACKER_RATE_HZ`]: 1 Hz to 10 kHz).
    pub rate_hz: f64,
    /// Delay from capture to delivery, s ([`TRACKER_LATENCY_S`]: 0 to 10 s).
    pub latency_s: f64,
    /// Capture instant of sample 0, s (finite, in `[0, 1/rate)`).
    pub phase_s: f64,
    /// Standard deviation of the noise on x, y, z, m (`>= 0`).
    pub position_sigma_m: f64,
    /// Standard deviation of the noise on alpha, beta, gamma, rad (`>= 0`).
    pub angle_sigma_rad: f64,
    /// Probability that a sample is lost, in `[0, 1)`.
    pub dropout_probability: f64,
    /// Quantisation step of x, y, z, m (`>= 0`; 0 = none).
    pub position_step_m: f64,
    /// Quantisation step of alpha, beta, gamma, rad (`>= 0`; 0 = none).
    pub angle_step_rad: f64,
}

impl TrackerParams {
    /// The thesis's experiment (issue 3): 29 Hz, 35 ms latency, σ = 0.03 mm and 0.05 mrad, no
    /// dropouts, the ASCII wire format's resolution.
    pub const THESIS: TrackerParams = TrackerParams {
        rate_hz: 29.0,
        latency_s: 0.035,
        phase_s: 0.0,
        position_sigma_m: 3e-5,
        angle_sigma_rad: 5e-5,
        dropout_probability: 0.0,
        position_step_m: WIRE_POSITION_STEP_M,
        angle_step_rad: WIRE_ANGLE_STEP_RAD,
    };

    /// `Ok(self)` when every field is in range.
    pub fn validate(self) -> Result<Self, SimError> {
        check_range("tracker.rate_hz", self.rate_hz, &TRACKER_RATE_HZ)?;
        check_range("tracker.latency_s", self.latency_s, &TRACKER_LATENCY_S)?;
        let period = 1.0 / self.rate_hz;
        check("tracker.phase_s", self.phase_s, "in [0, 1/rate_hz)", |v| v >= 0.0 && v < period)?;
        check("tracker.position_sigma_m", self.position_sigma_m, "finite and >= 0", |v| v >= 0.0)?;
        check("tracker.angle_sigma_rad", self.angle_sigma_rad, "finite and >= 0", |v| v >= 0.0)?;
        check("tracker.dropout_probability", self.dropout_probability, "in [0, 1)", |v| {
            (0.0..1.0).contains(&v)
        })?;
        check("tracker.position_step_m", self.position_step_m, "finite and >= 0", |v| v >= 0.0)?;
        check("tracker.angle_step_rad", self.angle_step_rad, "finite and >= 0", |v| v >= 0.0)?;
        Ok(self)
    }
}

/// Counts of the samples captured during a run (capture time `>= 0`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct TrackerStats {
    /// Samples captured.
    pub captured: u64,
    /// Of those, samples lost (dropouts).
    pub dropped: u64,
    /// Of those, samples delivered so far.
    pub delivered: u64,
}

#[derive(Clone, Copy, Debug, PartialEq)]
struct InFlight {
    capture_s: f64,
    deliver_step: i64,
    pose: [f64; 6],
    counted: bool,
}

/// The tracker model's state during a run.
///
/// **Timing.** Capture instants are `c_j = phase + j / rate` (s, `j` any integer). The pose at
/// `c_j` is the true pose linearly interpolated between the two simulation samples around it
/// (`t_{k−1} < c_j ≤ t_k`), so capture times are exact, not rounded to the simulation grid. A
/// sample is delivered at the first simulation sample `t_k ≥ c_j + latency` (the controller only
/// runs on the grid) and then becomes the estimate, held until the next delivery. Before `t = 0`
/// the robot is taken as at rest at its initial pose, as it is when a run starts: the estimate at
/// `t = 0` is the latest sample captured at or before `−latency`, and samples captured in
/// `(−latency, 0]` are already in flight. Those samples of the resting robot carry noise and
/// quantisation but are never dropped and are not counted in [`TrackerStats`].
///
/// **Each sample** (order of the random draws, fixed): Gaussian noise on x, y, z (σ m, stream 0
/// of the seed) and on the angles (σ rad, same stream), drawn for every capture, dropped or not;
/// then a dropout with probability `p` (stream 1), a dropped sample is lost and the previous
/// estimate held; then quantisation `q · round(v / q)` to the wire format's resolution. The
/// thesis's ASCII format (§5.2.2) has 10-character fields, mm with 4 decimals and rad with 7, so
/// `q = 1e-7 m` and `1e-7 rad` ([`WIRE_POSITION_STEP_M`], [`WIRE_ANGLE_STEP_RAD`]); the field width
/// (±99999.9999 mm) is far beyond any workspace and is not modelled.
///
/// Stepping allocates nothing: the in-flight queue is sized at construction
/// (`⌈(latency + dt) · rate⌉ + 2` samples, more than can be in flight).
#[derive(Clone, Debug, PartialEq)]
pub struct Tracker {
    params: TrackerParams,
    dt_s: f64,
    seed: u64,
    noise_rng: ActuatorRng,
    dropout_rng: ActuatorRng,
    in_flight: VecDeque<InFlight>,
    next_index: i64,
    estimate: [f64; 6],
    estimate_capture_s: f64,
    stats: TrackerStats,
}

impl Tracker {
    /// A tracker of validated `params` on a simulation of step `dt_s` (s), its randomness from
    /// streams 0 (noise) and 1 (dropouts) of `seed`. Call [`Tracker::reset`] before stepping.
    pub fn new(params: TrackerParams, dt_s: f64, seed: u64) -> Result<Self, SimError> {
        let params = params.validate()?;
        check_range("dt_s", dt_s, &crate::ranges::LOOP_PERIOD_S)?;
        let capacity = ((params.latency_s + dt_s) * params.rate_hz).ceil() as usize + 2;
        Ok(Self {
            params,
            dt_s,
            seed,
            noise_rng: stream_rng(seed, 0),
            dropout_rng: stream_rng(seed, 1),
            in_flight: VecDeque::with_capacity(capacity),
            next_index: 0,
            estimate: [0.0; 6],
            estimate_capture_s: 0.0,
            stats: TrackerStats::default(),
        })
    }

    /// The parameters.
    pub fn params(&self) -> &TrackerParams {
        &self.params
    }

    fn capture_time_s(&self, index: i64) -> f64 {
        self.params.phase_s + index as f64 / self.params.rate_hz
    }

    /// The simulation sample at or after `time_s` (within the grid tolerance).
    fn step_at_or_after(&self, time_s: f64) -> i64 {
        (time_s / self.dt_s - GRID_TOLERANCE).ceil() as i64
    }

    /// Start a run at `t = 0` with the robot (at rest since before `t = −latency`) at
    /// `initial_pose` (m, rad); restarts the random streams. Returns the estimate at `t = 0`.
    pub fn reset(&mut self, initial_pose: &[f64; 6]) -> [f64; 6] {
        self.noise_rng = stream_rng(self.seed, 0);
        self.dropout_rng = stream_rng(self.seed, 1);
        self.in_flight.clear();
        self.stats = TrackerStats::default();
        let rate = self.params.rate_hz;
        // The latest capture delivered by t = 0: c_j + latency <= 0.
        let first = ((-self.params.latency_s - self.params.phase_s) * rate + GRID_TOLERANCE).floor() as i64;
        let capture_s = self.capture_time_s(first);
        let (pose, _) = self.sample(initial_pose, false);
        self.estimate = pose;
        self.estimate_capture_s = capture_s;
        self.next_index = first + 1;
        while self.step_at_or_after(self.capture_time_s(self.next_index)) <= 0 {
            self.capture(initial_pose, self.next_index);
            self.next_index += 1;
        }
        self.deliver(0);
        self.estimate
    }

    /// Advance to simulation sample `k >= 1` (`t_k = k · dt`), given the true pose at `t_{k−1}`
    /// (`previous_pose`) and at `t_k` (`pose`), m and rad: captures the samples due in
    /// `(t_{k−1}, t_k]`, delivers those due by `t_k`, and returns the estimate in use at `t_k`.
    pub fn step(&mut self, k: usize, previous_pose: &[f64; 6], pose: &[f64; 6]) -> [f64; 6] {
        let k = k as i64;
        let previous_t_s = (k - 1) as f64 * self.dt_s;
        loop {
            let capture_s = self.capture_time_s(self.next_index);
            if self.step_at_or_after(capture_s) > k {
                break;
            }
            let w = ((capture_s - previous_t_s) / self.dt_s).clamp(0.0, 1.0);
            let at_capture: [f64; 6] =
                std::array::from_fn(|i| previous_pose[i] + w * (pose[i] - previous_pose[i]));
            self.capture(&at_capture, self.next_index);
            self.next_index += 1;
        }
        self.deliver(k);
        self.estimate
    }

    /// One noisy, possibly dropped, quantised sample of `pose`; `(value, dropped)`.
    fn sample(&mut self, pose: &[f64; 6], may_drop: bool) -> ([f64; 6], bool) {
        let mut value = *pose;
        let p = &self.params;
        for (i, v) in value.iter_mut().enumerate() {
            let sigma = if i < 3 { p.position_sigma_m } else { p.angle_sigma_rad };
            if sigma > 0.0 {
                let z: f64 = StandardNormal.sample(&mut self.noise_rng);
                *v += sigma * z;
            }
        }
        let dropped = may_drop && p.dropout_probability > 0.0 && {
            let u: f64 = self.dropout_rng.random();
            u < p.dropout_probability
        };
        for (i, v) in value.iter_mut().enumerate() {
            let q = if i < 3 { p.position_step_m } else { p.angle_step_rad };
            if q > 0.0 {
                *v = q * (*v / q).round();
            }
        }
        (value, dropped)
    }

    fn capture(&mut self, pose: &[f64; 6], index: i64) {
        let capture_s = self.capture_time_s(index);
        let counted = capture_s >= -GRID_TOLERANCE * self.dt_s;
        let (value, dropped) = self.sample(pose, counted);
        if counted {
            self.stats.captured += 1;
            self.stats.dropped += u64::from(dropped);
        }
        if !dropped {
            let deliver_step = self.step_at_or_after(capture_s + self.params.latency_s);
            debug_assert!(self.in_flight.len() < self.in_flight.capacity(), "in-flight queue is full");
            self.in_flight.push_back(InFlight { capture_s, deliver_step, pose: value, counted });
        }
    }

    fn deliver(&mut self, k: i64) {
        while let Some(front) = self.in_flight.front() {
            if front.deliver_step > k {
                break;
            }
            let sample = self.in_flight.pop_front().expect("front exists");
            self.estimate = sample.pose;
            self.estimate_capture_s = sample.capture_s;
            self.stats.delivered += u64::from(sample.counted);
        }
    }

    /// The estimate in use (the latest delivered sample), m and rad.
    pub fn estimate(&self) -> [f64; 6] {
        self.estimate
    }

    /// Capture time of the estimate in use, s (negative for a sample of the resting robot before
    /// the run).
    pub fn estimate_capture_time_s(&self) -> f64 {
        self.estimate_capture_s
    }

    /// Counts of the samples captured since the reset.
    pub fn stats(&self) -> TrackerStats {
        self.stats
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ideal(rate_hz: f64, latency_s: f64) -> TrackerParams {
        TrackerParams {
            rate_hz,
            latency_s,
            phase_s: 0.0,
            position_sigma_m: 0.0,
            angle_sigma_rad: 0.0,
            dropout_probability: 0.0,
            position_step_m: 0.0,
            angle_step_rad: 0.0,
        }
    }

    /// Run a tracker on the pose `x = t` (so the estimate's x is its capture time) for `steps`
    /// steps; returns `(t_k, estimate x, capture time)` per sample.
    fn run(params: TrackerParams, dt: f64, steps: usize, seed: u64) -> (Vec<(f64, f64, f64)>, Tracker) {
        let mut tracker = Tracker::new(params, dt, seed).unwrap();
        let pose_at = |t: f64| [t.max(0.0), 0.0, 0.1185, 0.0, 0.0, 0.0];
        let first = tracker.reset(&pose_at(0.0));
        let mut out = vec![(0.0, first[0], tracker.estimate_capture_time_s())];
        for k in 1..=steps {
            let t = k as f64 * dt;
            let estimate = tracker.step(k, &pose_at((k - 1) as f64 * dt), &pose_at(t));
            out.push((t, estimate[0], tracker.estimate_capture_time_s()));
        }
        (out, tracker)
    }

    #[test]
    fn rate_and_latency_are_exact() {
        let (dt, rate, latency) = (1e-3, 29.0, 0.035);
        let (samples, tracker) = run(ideal(rate, latency), dt, 10_000, 1);
        for &(t, x, capture) in &samples {
            // The estimate in use is the latest capture c_j = j/29 with c_j + latency <= t.
            let j = ((t - latency) * rate + 1e-9).floor();
            let expected_capture = j / rate;
            assert!(
                (capture - expected_capture).abs() < 1e-12,
                "t {t}: capture {capture} vs {expected_capture}"
            );
            // Captured at exactly c_j (interpolated, not rounded to the 1 ms grid): x = c_j.
            assert!((x - expected_capture.max(0.0)).abs() < 1e-12, "t {t}: x {x}");
        }
        // Each new sample appears at the first step at or after c_j + latency.
        let mut changes = 0;
        for pair in samples.windows(2) {
            if pair[1].2 != pair[0].2 {
                changes += 1;
                let due = pair[1].2 + latency;
                assert!(pair[1].0 >= due - 1e-9 && pair[0].0 < due - 1e-9, "{pair:?}");
            }
        }
        // Captures at 0, 1/29, …, 10 s: 291 (the last at 290/29 = 10 s exactly), of which those
        // captured by 10 s − 35 ms are delivered: 289. At t = 0 the estimate is the capture at
        // −2/29 s; the one at −1/29 s (in flight, not counted) is delivered at t = 0.5 ms → 1 ms.
        assert_eq!(tracker.stats(), TrackerStats { captured: 291, dropped: 0, delivered: 289 });
        assert_eq!(samples[0].2, -2.0 / 29.0);
        assert_eq!(samples[1].2, -1.0 / 29.0);
        assert_eq!(changes, 289 + 1, "one change of estimate per delivery");
    }

    #[test]
    fn zero_latency_and_a_phase() {
        let mut params = ideal(100.0, 0.0);
        params.phase_s = 0.0025;
        let (samples, _) = run(params, 1e-3, 100, 1);
        for &(t, x, capture) in &samples[1..] {
            let expected = ((t - 0.0025) * 100.0 + 1e-9).floor() / 100.0 + 0.0025;
            assert!((capture - expected).abs() < 1e-12 && (x - expected.max(0.0)).abs() < 1e-12, "{t}");
        }
    }

    #[test]
    fn quantisation_step_is_respected() {
        let mut params = ideal(29.0, 0.035);
        params.position_sigma_m = 3e-5;
        params.angle_sigma_rad = 5e-5;
        params.position_step_m = WIRE_POSITION_STEP_M;
        params.angle_step_rad = 1e-5;
        let mut tracker = Tracker::new(params, 1e-3, 9).unwrap();
        let pose = |t: f64| [1e-3 * t.sin(), 2e-3 * t.cos(), 0.12, 0.01 * t, -0.02, 0.03];
        tracker.reset(&pose(0.0));
        let mut seen = std::collections::BTreeSet::new();
        for k in 1..3000 {
            let t = k as f64 * 1e-3;
            let e = tracker.step(k, &pose(t - 1e-3), &pose(t));
            for (i, v) in e.iter().enumerate() {
                let q = if i < 3 { WIRE_POSITION_STEP_M } else { 1e-5 };
                let steps = v / q;
                assert!((steps - steps.round()).abs() < 1e-6, "axis {i}: {v} is not a multiple of {q}");
            }
            seen.insert((e[0] * 1e7).round() as i64);
        }
        assert!(seen.len() > 50, "noise makes distinct values");
    }

    #[test]
    fn dropouts_are_counted_and_hold_the_previous_sample() {
        let mut params = ideal(29.0, 0.035);
        params.dropout_probability = 0.2;
        let (samples, tracker) = run(params, 1e-3, 100_000, 3);
        let stats = tracker.stats();
        // 100 s at 29 Hz: 2901 captures; dropped ~ Binomial(2901, 0.2): mean 580, σ 21.5.
        assert_eq!(stats.captured, 2901);
        assert!((stats.dropped as f64 - 580.2).abs() < 5.0 * 21.5, "{stats:?}");
        let distinct = samples.windows(2).filter(|p| p[1].2 != p[0].2).count() as u64;
        assert_eq!(distinct, stats.delivered + 1, "plus the resting robot's sample in flight at t = 0");
        assert_eq!(stats.delivered + stats.dropped, 2901 - 1, "all but the last capture are due by 100 s");
        // Same seed, same dropouts; another seed, others.
        assert_eq!(run(params, 1e-3, 20_000, 3).1.stats(), run(params, 1e-3, 20_000, 3).1.stats());
        assert_ne!(run(params, 1e-3, 20_000, 3).0, run(params, 1e-3, 20_000, 4).0);
    }

    #[test]
    fn noise_has_the_given_sigma() {
        let mut params = ideal(1000.0, 0.0);
        params.position_sigma_m = 3e-5;
        params.angle_sigma_rad = 5e-5;
        let mut tracker = Tracker::new(params, 1e-3, 5).unwrap();
        let truth = [0.0, 0.0, 0.1185, 0.0, 0.0, 0.0];
        tracker.reset(&truth);
        let n = 20_000;
        let mut square = [0.0; 6];
        for k in 1..=n {
            let e = tracker.step(k, &truth, &truth);
            for i in 0..6 {
                square[i] += (e[i] - truth[i]).powi(2);
            }
        }
        for (i, s) in square.iter().enumerate() {
            let sigma = if i < 3 { 3e-5 } else { 5e-5 };
            // σ of the sample standard deviation: σ/√(2n) = 0.5 %.
            assert!(((s / n as f64).sqrt() / sigma - 1.0).abs() < 0.025, "axis {i}");
        }
    }

    #[test]
    fn a_step_longer_than_the_period_captures_several_samples() {
        // dt = 0.1 s at 29 Hz: ~3 captures per step, all interpolated, the latest due delivered.
        let (samples, tracker) = run(ideal(29.0, 0.035), 0.1, 100, 2);
        for &(t, x, capture) in &samples[1..] {
            let expected = ((t - 0.035) * 29.0 + 1e-9).floor() / 29.0;
            assert!((capture - expected).abs() < 1e-12 && (x - expected).abs() < 1e-12, "{t}");
        }
        assert_eq!(tracker.stats().captured, 291);
    }

    #[test]
    fn validation_names_the_field() {
        let mut params = TrackerParams::THESIS;
        params.rate_hz = 0.0;
        assert!(matches!(
            Tracker::new(params, 1e-3, 0),
            Err(SimError::InvalidParameter { name: "tracker.rate_hz", .. })
        ));
        let mut params = TrackerParams::THESIS;
        params.dropout_probability = 1.0;
        assert!(matches!(
            params.validate(),
            Err(SimError::InvalidParameter { name: "tracker.dropout_probability", .. })
        ));
        let mut params = TrackerParams::THESIS;
        params.phase_s = 0.5;
        assert!(params.validate().is_err());
        assert!(TrackerParams::THESIS.validate().is_ok());
    }
}
