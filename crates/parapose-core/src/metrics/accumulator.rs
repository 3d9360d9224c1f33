//! Streaming accumulation of the metrics, one sample at a time, without storing the signals.

use super::axis::{AxisMetrics, PoseMetrics, AXIS_COUNT};
use crate::kinematics::wrap_angle;

/// The error `setpoint − response` of two poses `(x, y, z` m`, alpha, beta, gamma` rad`)`, with
/// the angle differences wrapped to `(−π, π]`.
#[inline]
pub fn pose_error(setpoint: &[f64; AXIS_COUNT], response: &[f64; AXIS_COUNT]) -> [f64; AXIS_COUNT] {
    std::array::from_fn(|i| {
        let e = setpoint[i] - response[i];
        if i < 3 {
            e
        } else {
            wrap_angle(e)
        }
    })
}

/// Accumulates ITAE, normalised ITAE, RMS, max `|e|` and the steady-state error of six axes over
/// samples pushed in time order (see the [module documentation](super) for the definitions).
/// O(1) memory and time per sample; no allocation. The lag is not computed (NaN).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MetricsAccumulator {
    window_start_s: f64,
    samples: usize,
    t0_s: f64,
    previous_t_s: f64,
    previous_weighted: [f64; AXIS_COUNT],
    previous_square: [f64; AXIS_COUNT],
    itae: [f64; AXIS_COUNT],
    square_integral: [f64; AXIS_COUNT],
    max_abs: [f64; AXIS_COUNT],
    steady_state: [f64; AXIS_COUNT],
    in_window: bool,
}

impl MetricsAccumulator {
    /// An empty accumulator whose steady-state window holds the samples at times `>= window_start_s`
    /// (s, in the time base of the pushed samples; e.g. `t_0 + (1 − fraction) · T_planned`).
    pub fn new(window_start_s: f64) -> Self {
        Self {
            window_start_s,
            samples: 0,
            t0_s: 0.0,
            previous_t_s: 0.0,
            previous_weighted: [0.0; AXIS_COUNT],
            previous_square: [0.0; AXIS_COUNT],
            itae: [0.0; AXIS_COUNT],
            square_integral: [0.0; AXIS_COUNT],
            max_abs: [0.0; AXIS_COUNT],
            steady_state: [0.0; AXIS_COUNT],
            in_window: false,
        }
    }

    /// Number of samples pushed.
    pub fn samples(&self) -> usize {
        self.samples
    }

    /// Add the sample at `t_s` (s, not before the previous one) with error `error` (m, rad;
    /// see [`pose_error`]).
    #[inline]
    pub fn push(&mut self, t_s: f64, error: &[f64; AXIS_COUNT]) {
        let first = self.samples == 0;
        if first {
            self.t0_s = t_s;
            self.previous_t_s = t_s;
        }
        let h = t_s - self.previous_t_s;
        let relative_t = t_s - self.t0_s;
        let in_window = t_s >= self.window_start_s;
        self.in_window |= in_window;
        for (axis, &value) in error.iter().enumerate() {
            let magnitude = value.abs();
            let weighted = relative_t * magnitude;
            let square = value * value;
            if !first {
                self.itae[axis] += 0.5 * h * (weighted + self.previous_weighted[axis]);
                self.square_integral[axis] += 0.5 * h * (square + self.previous_square[axis]);
            }
            self.previous_weighted[axis] = weighted;
            self.previous_square[axis] = square;
            self.max_abs[axis] = self.max_abs[axis].max(magnitude);
            if in_window {
                self.steady_state[axis] = self.steady_state[axis].max(magnitude);
            }
        }
        self.previous_t_s = t_s;
        self.samples += 1;
    }

    /// The metrics of the samples pushed so far (lag NaN). With no sample every metric is NaN;
    /// with one sample (duration 0) the integrals are NaN; the steady-state error is NaN while no
    /// sample fell in the window.
    pub fn finish(&self) -> PoseMetrics {
        if self.samples == 0 {
            return PoseMetrics::UNDEFINED;
        }
        let duration_s = self.previous_t_s - self.t0_s;
        let axes = std::array::from_fn(|axis| {
            let (itae, nitae, rms) = if duration_s > 0.0 {
                let itae = self.itae[axis];
                (itae, itae / (duration_s * duration_s), (self.square_integral[axis] / duration_s).sqrt())
            } else {
                (f64::NAN, f64::NAN, f64::NAN)
            };
            AxisMetrics {
                itae,
                nitae,
                rms,
                max_abs: self.max_abs[axis],
                steady_state: if self.in_window { self.steady_state[axis] } else { f64::NAN },
                lag_s: f64::NAN,
            }
        });
        PoseMetrics { axes }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(n: usize, dt: f64, window_start: f64, error: impl Fn(f64) -> [f64; 6]) -> PoseMetrics {
        let mut acc = MetricsAccumulator::new(window_start);
        for k in 0..=n {
            let t = k as f64 * dt;
            acc.push(t, &error(t));
        }
        acc.finish()
    }

    #[test]
    fn constant_error_gives_half_of_it_as_normalised_itae() {
        // 10 s at 1 kHz, e = (1 mm, −2 mm, 0, 0.01 rad, ...): ITAE = |e| T²/2 exactly (trapezoid
        // is exact on the linear t|e|), nITAE = |e|/2, RMS = |e|.
        let e = [1e-3, -2e-3, 0.0, 0.01, -0.02, 0.03];
        let m = run(10_000, 1e-3, 7.5, |_| e);
        for (axis, value) in m.axes.iter().zip(e) {
            let a = value.abs();
            assert!((axis.itae - a * 50.0).abs() <= 1e-12 * a.max(1e-300) * 50.0 + 1e-15, "{axis:?}");
            assert!((axis.nitae - a / 2.0).abs() <= 1e-12 * a + 1e-18, "{axis:?}");
            assert!((axis.rms - a).abs() <= 1e-12 * a + 1e-18);
            assert_eq!(axis.max_abs, a);
            assert_eq!(axis.steady_state, a);
            assert!(axis.lag_s.is_nan());
        }
    }

    #[test]
    fn itae_and_rms_of_known_functions() {
        // e = t on [0, 2]: ITAE = ∫ t² dt = 8/3, trapezoid error T h²/6 · 1 = 3.3e-7 at h = 1e-3;
        // RMS = √(∫ t² dt / T) = √(4/3); e = sin t: ITAE = ∫ t |sin t| dt on [0, π] = π.
        let m = run(2000, 1e-3, 1.5, |t| [t, 0.0, 0.0, 0.0, 0.0, 0.0]);
        assert!((m.axes[0].itae - 8.0 / 3.0).abs() < 5e-7, "{}", m.axes[0].itae);
        assert!((m.axes[0].nitae - 2.0 / 3.0).abs() < 2e-7);
        assert!((m.axes[0].rms - (4.0f64 / 3.0).sqrt()).abs() < 1e-6);
        assert!((m.axes[0].steady_state - 2.0).abs() < 1e-12);
        assert!((m.axes[0].max_abs - 2.0).abs() < 1e-12);
        let n = 100_000;
        let dt = std::f64::consts::PI / n as f64;
        let m = run(n, dt, 0.0, |t| [t.sin(), 0.0, 0.0, 0.0, 0.0, 0.0]);
        assert!((m.axes[0].itae - std::f64::consts::PI).abs() < 1e-8, "{}", m.axes[0].itae);
        // RMS of sin over a half period: 1/√2.
        assert!((m.axes[0].rms - std::f64::consts::FRAC_1_SQRT_2).abs() < 1e-9);
    }

    #[test]
    fn steady_state_window_and_undefined_cases() {
        // |e| = 1 before t = 7.5, 0.25 after: max 1, steady state 0.25.
        let m = run(1000, 0.01, 7.5, |t| [if t < 7.5 { 1.0 } else { 0.25 }, 0.0, 0.0, 0.0, 0.0, 0.0]);
        assert_eq!((m.axes[0].max_abs, m.axes[0].steady_state), (1.0, 0.25));
        // Window never reached: NaN steady state, the rest defined.
        let m = run(100, 0.01, 7.5, |_| [1.0; 6]);
        assert!(m.axes[0].steady_state.is_nan() && m.axes[0].itae.is_finite());
        let empty = MetricsAccumulator::new(0.0).finish();
        assert!(empty.to_rows().iter().flatten().all(|v| v.is_nan()));
        let mut one = MetricsAccumulator::new(0.0);
        one.push(0.0, &[2.0; 6]);
        let m = one.finish();
        assert!(m.axes[0].itae.is_nan() && m.axes[0].rms.is_nan());
        assert_eq!((m.axes[0].max_abs, m.axes[0].steady_state), (2.0, 2.0));
    }

    #[test]
    fn time_is_counted_from_the_first_sample_and_angles_wrap() {
        // A constant error starting at t0 = 100 s: nITAE still |e|/2.
        let mut acc = MetricsAccumulator::new(0.0);
        for k in 0..=1000 {
            acc.push(100.0 + k as f64 * 1e-3, &[3.0; 6]);
        }
        assert!((acc.finish().axes[2].nitae - 1.5).abs() < 1e-9);
        let pi = std::f64::consts::PI;
        let e = pose_error(&[0.0, 0.0, 0.0, pi - 0.01, 0.0, 0.0], &[0.0, 0.0, 0.0, -pi + 0.01, 0.0, 0.0]);
        assert!((e[3] + 0.02).abs() < 1e-12, "{e:?}");
        let e = pose_error(&[10.0, 0.0, 0.0, 0.0, 0.0, 0.0], &[0.0; 6]);
        assert_eq!(e[0], 10.0, "positions are not wrapped");
    }
}
