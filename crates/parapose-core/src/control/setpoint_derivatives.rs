//! Velocity, acceleration and jerk of a joint setpoint from the setpoints received at successive
//! updates, for the model-based feedforward ([`Feedforward`](super::Feedforward)).
//!
//! **Estimate.** The polynomial through the last (up to) four samples `(t_{k−n}, θ_{k−n}) … (t_k,
//! θ_k)`, in Newton's divided-difference form on the actual sample times (so a variable `dt` is
//! exact), is differentiated at `t_k + h`. With `h = dt/2`, the middle of the sample period over
//! which the servo will hold the voltage computed now, the estimates are those of the voltage's
//! best zero-order hold, not of `t_k`. With `u_i = h − τ_i` (`τ_i = t_{k−i} − t_k ≤ 0`):
//!
//! ```text
//! θ'   = f[0,1] + f[0,1,2] (u0 + u1) + f[0,1,2,3] (u0 u1 + u0 u2 + u1 u2)      rad/s
//! θ''  = 2 f[0,1,2] + 2 f[0,1,2,3] (u0 + u1 + u2)                               rad/s²
//! θ''' = 6 f[0,1,2,3]                                                           rad/s³
//! ```
//!
//! **Lag.** Exact (no lag at all) for a cubic `θ(t)`. For a smooth setpoint the error of the
//! `n`-th derivative is of order `θ⁗ dt^{4−n}`: at 1 kHz on `θ = 0.3 sin(2t)` rad it is
//! 4.4e-9 rad/s on the velocity, 8.6e-6 rad/s² on the acceleration and 9.6e-3 rad/s³ on the jerk
//! (0.4 % of its 2.4 rad/s³ amplitude, the equivalent of a 2 ms lag; see the tests); through the
//! nominal linear model that is 5e-5 V of feedforward voltage, 0.01 % of its 0.7 V amplitude.
//!
//! **Noise.** The estimates are differences of the setpoints and amplify any noise on them: the
//! jerk is `(θ_k − 3 θ_{k−1} + 3 θ_{k−2} − θ_{k−3}) / dt³`, a gain of `√20 / dt³` (4.5e9 s⁻³ at
//! 1 kHz) on white noise. The setpoints `θ_ff = IK(pose_setpoint)` of a smooth trajectory are
//! smooth to rounding (1e-16 rad gives 5e-7 rad/s³); a quantised or noisy setpoint stream should
//! be smoothed before it reaches the controller.
//!
//! **Start.** After a reset the history holds the one setpoint given (as if it had been constant:
//! all derivatives 0); the first update uses two points (velocity only), the second three (plus the
//! acceleration), from the third on four.

/// Samples kept, the current one included.
const POINTS: usize = 4;

/// The first three time derivatives of a setpoint at the evaluation instant.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct Derivatives {
    /// `θ'`, rad/s.
    pub velocity_rad_s: f64,
    /// `θ''`, rad/s².
    pub acceleration_rad_s2: f64,
    /// `θ'''`, rad/s³.
    pub jerk_rad_s3: f64,
}

impl Derivatives {
    /// True when all three are finite.
    pub fn is_finite(&self) -> bool {
        self.velocity_rad_s.is_finite()
            && self.acceleration_rad_s2.is_finite()
            && self.jerk_rad_s3.is_finite()
    }
}

/// The derivative estimates as fixed weights on the last four setpoints, for equal intervals
/// `dt`: the estimates are linear in the setpoints, so with a constant step (the common case)
/// they cost 12 multiply-adds instead of Newton's table.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct UniformWeights {
    /// The interval, s (0 = none computed yet).
    dt_s: f64,
    /// Rows: velocity (1/s), acceleration (1/s²), jerk (1/s³); columns: `θ_k … θ_{k−3}`.
    weights: [[f64; POINTS]; 3],
}

impl UniformWeights {
    /// No weights yet: [`is_for`](Self::is_for) is false for every `dt`.
    pub const NONE: UniformWeights = UniformWeights { dt_s: 0.0, weights: [[0.0; POINTS]; 3] };

    /// The weights for equal intervals `dt_s` (s, `> 0`) and evaluation at `t_k + dt_s/2`.
    pub fn new(dt_s: f64) -> Self {
        let mut weights = [[0.0; POINTS]; 3];
        for column in 0..POINTS {
            let mut values_rad = [0.0; POINTS];
            values_rad[column] = 1.0;
            let basis = SetpointHistory { values_rad, intervals_s: [dt_s; POINTS - 1], len: POINTS };
            let d = basis.derivatives(0.5 * dt_s);
            weights[0][column] = d.velocity_rad_s;
            weights[1][column] = d.acceleration_rad_s2;
            weights[2][column] = d.jerk_rad_s3;
        }
        UniformWeights { dt_s, weights }
    }

    /// True when these are the weights for `dt_s` (s).
    pub fn is_for(&self, dt_s: f64) -> bool {
        self.dt_s == dt_s
    }
}

/// The last setpoints of one joint and the times between them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct SetpointHistory {
    /// `θ_k, θ_{k−1}, …`, rad (the first `len` are valid).
    values_rad: [f64; POINTS],
    /// `t_k − t_{k−1}, t_{k−1} − t_{k−2}, …`, s (the first `len − 1` are valid).
    intervals_s: [f64; POINTS - 1],
    /// Valid samples, 1…4.
    len: usize,
}

impl SetpointHistory {
    /// A history holding the single setpoint `setpoint_rad` (rad).
    pub fn new(setpoint_rad: f64) -> Self {
        SetpointHistory { values_rad: [setpoint_rad; POINTS], intervals_s: [0.0; POINTS - 1], len: 1 }
    }

    /// Number of setpoints held (1…4).
    #[cfg(test)]
    pub fn len(&self) -> usize {
        self.len
    }

    /// Append the setpoint `setpoint_rad` (rad) received `dt_s` (s, `> 0`) after the previous one.
    pub fn push(&mut self, dt_s: f64, setpoint_rad: f64) {
        self.values_rad.copy_within(0..POINTS - 1, 1);
        self.intervals_s.copy_within(0..POINTS - 2, 1);
        self.values_rad[0] = setpoint_rad;
        self.intervals_s[0] = dt_s;
        self.len = (self.len + 1).min(POINTS);
    }

    /// The derivatives at `t_k + dt/2` for the interval `dt_s` (s) of the latest setpoint: through
    /// `uniform` (the weights for `dt_s`) when the history is full and evenly spaced, otherwise by
    /// [`derivatives`](Self::derivatives) (the same values up to rounding).
    pub fn derivatives_half_step(&self, dt_s: f64, uniform: &UniformWeights) -> Derivatives {
        let even = self.len == POINTS && self.intervals_s.iter().all(|&i| i == dt_s);
        if !(even && uniform.is_for(dt_s)) {
            return self.derivatives(0.5 * dt_s);
        }
        let dot = |row: &[f64; POINTS]| row.iter().zip(&self.values_rad).map(|(w, v)| w * v).sum::<f64>();
        let [velocity, acceleration, jerk] = &uniform.weights;
        Derivatives {
            velocity_rad_s: dot(velocity),
            acceleration_rad_s2: dot(acceleration),
            jerk_rad_s3: dot(jerk),
        }
    }

    /// The derivatives of the interpolating polynomial at `t_k + ahead_s` (s, `t_k` the time of the
    /// latest setpoint); all 0 with a single setpoint. May be non-finite if the intervals are
    /// absurdly small (the caller checks).
    pub fn derivatives(&self, ahead_s: f64) -> Derivatives {
        // Times relative to t_k: τ_0 = 0, τ_i = τ_{i−1} − interval_{i−1}.
        let mut tau = [0.0; POINTS];
        for i in 1..self.len {
            tau[i] = tau[i - 1] - self.intervals_s[i - 1];
        }
        // Divided differences f[0..=i] in place (Newton's table, top diagonal).
        let mut table = self.values_rad;
        let mut top = [0.0; POINTS];
        top[0] = table[0];
        for order in 1..self.len {
            for i in 0..self.len - order {
                table[i] = (table[i] - table[i + 1]) / (tau[i] - tau[i + order]);
            }
            top[order] = table[0];
        }
        let u = [ahead_s - tau[0], ahead_s - tau[1], ahead_s - tau[2]];
        let (f1, f2, f3) = (top[1], top[2], top[3]);
        Derivatives {
            velocity_rad_s: f1 + f2 * (u[0] + u[1]) + f3 * (u[0] * u[1] + u[0] * u[2] + u[1] * u[2]),
            acceleration_rad_s2: 2.0 * f2 + 2.0 * f3 * (u[0] + u[1] + u[2]),
            jerk_rad_s3: 6.0 * f3,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exact_for_a_cubic_with_variable_steps() {
        // θ(t) = 0.1 + 0.5 t − 2 t² + 3 t³: θ' = 0.5 − 4 t + 9 t², θ'' = −4 + 18 t, θ''' = 18.
        let theta = |t: f64| 0.1 + 0.5 * t - 2.0 * t * t + 3.0 * t * t * t;
        let times = [0.0, 1e-3, 2.5e-3, 3e-3, 4.2e-3];
        let mut history = SetpointHistory::new(theta(times[0]));
        for pair in times.windows(2) {
            history.push(pair[1] - pair[0], theta(pair[1]));
        }
        assert_eq!(history.len(), 4);
        let t = times[4] + 0.5e-3;
        let d = history.derivatives(0.5e-3);
        assert!((d.velocity_rad_s - (0.5 - 4.0 * t + 9.0 * t * t)).abs() < 1e-9, "{d:?}");
        assert!((d.acceleration_rad_s2 - (-4.0 + 18.0 * t)).abs() < 1e-6, "{d:?}");
        assert!((d.jerk_rad_s3 - 18.0).abs() < 1e-3, "{d:?}");
    }

    #[test]
    fn start_uses_fewer_points() {
        let mut history = SetpointHistory::new(0.2);
        assert_eq!(history.derivatives(5e-4), Derivatives::default());
        history.push(1e-3, 0.201); // a line: velocity 1 rad/s
        let d = history.derivatives(5e-4);
        assert!(
            (d.velocity_rad_s - 1.0).abs() < 1e-12 && d.acceleration_rad_s2 == 0.0 && d.jerk_rad_s3 == 0.0
        );
        history.push(1e-3, 0.203); // a parabola: θ'' = 2 · 0.001 / dt² = 1000 rad/s²
        let d = history.derivatives(5e-4);
        assert!((d.acceleration_rad_s2 - 1000.0).abs() < 1e-6 && d.jerk_rad_s3 == 0.0, "{d:?}");
        assert!((d.velocity_rad_s - 3.0).abs() < 1e-9, "{d:?}"); // θ'(2.5 ms) = 0.5 + 1000 · 2.5e-3
    }

    #[test]
    fn uniform_weights_agree_with_the_table() {
        let dt = 1e-3;
        let uniform = UniformWeights::new(dt);
        let mut history = SetpointHistory::new(0.3);
        for (k, value) in [0.31, 0.305, 0.32, 0.33, 0.29].into_iter().enumerate() {
            history.push(dt, value);
            let fast = history.derivatives_half_step(dt, &uniform);
            let slow = history.derivatives(0.5 * dt);
            let close = |a: f64, b: f64| (a - b).abs() <= 1e-9 * (1.0 + b.abs());
            assert!(close(fast.velocity_rad_s, slow.velocity_rad_s), "{k}: {fast:?} vs {slow:?}");
            assert!(close(fast.acceleration_rad_s2, slow.acceleration_rad_s2), "{k}: {fast:?} vs {slow:?}");
            assert!(close(fast.jerk_rad_s3, slow.jerk_rad_s3), "{k}: {fast:?} vs {slow:?}");
        }
        // The uniform weights of a cubic's derivatives: jerk (−1, 3, −3, 1)·(−1)/dt³ etc.
        let w = uniform.weights;
        assert!((w[2][0] - 1e9).abs() < 1e-3 && (w[2][1] + 3e9).abs() < 1e-3, "{w:?}");
        assert!(!UniformWeights::NONE.is_for(dt) && uniform.is_for(dt) && !uniform.is_for(2e-3));
    }

    #[test]
    fn sine_errors_are_as_documented() {
        // θ = 0.3 sin(2t) rad at 1 kHz, evaluated half a step ahead, over one period.
        let (dt, h) = (1e-3, 5e-4);
        let mut history = SetpointHistory::new(0.0);
        let mut worst = [0.0_f64; 3];
        for k in 1..3200 {
            let t = k as f64 * dt;
            history.push(dt, 0.3 * (2.0 * t).sin());
            if k >= 3 {
                let d = history.derivatives(h);
                let te = t + h;
                worst[0] = worst[0].max((d.velocity_rad_s - 0.6 * (2.0 * te).cos()).abs());
                worst[1] = worst[1].max((d.acceleration_rad_s2 + 1.2 * (2.0 * te).sin()).abs());
                worst[2] = worst[2].max((d.jerk_rad_s3 + 2.4 * (2.0 * te).cos()).abs());
            }
        }
        eprintln!("sine derivative errors: {worst:?}");
        assert!(worst[0] < 1e-8 && worst[1] < 2e-5 && worst[2] < 1.2e-2, "{worst:?}");
    }
}
