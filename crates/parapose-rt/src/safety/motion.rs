//! How the joint setpoints move: their rate (rad/s, tick to tick over the elapsed time) and their
//! oscillation (the RMS of their high-frequency content over a short window), per joint, in fixed
//! state (no buffer, no allocation), and the limits the supervisor holds them to — given, or
//! derived from the trajectory's own motion.
//!
//! **Oscillation.** Each joint's setpoint `θ` goes through two first-order high-pass stages of
//! cut-off `f_c` (`H(s) = (s / (s + ω))²`, `ω = 2π f_c`), each stepped exactly for an input that
//! moves linearly between two ticks (`y ← y e^{−ω Δt} + (Δu / Δt)(1 − e^{−ω Δt}) / ω`), so a
//! skipped tick (a longer `Δt`) is filtered as the time it was, and a ramp of any speed leaves
//! nothing (an acceleration `a` leaves `a / ω²`). The mean square of the output is an exponential
//! running mean of time constant `window_s` (`m ← m + (1 − e^{−Δt / window_s})(y² − m)`); the
//! oscillation is `√m`, rad RMS. A sine of amplitude `A` well above `f_c` reads `A / √2` once the
//! window has filled; one below it little (at `f_c / 10`, 1 % of it).

#![cfg_attr(not(test), deny(clippy::unwrap_used, clippy::expect_used, clippy::panic))]

use parapose_core::LEG_COUNT;

/// A motion limit as configured: derived from the trajectory (the default), a given value, or off.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum MotionLimit {
    /// Derived from the trajectory when the run is validated ([`MotionLimits::derive`]).
    Derived,
    /// This value (finite, `> 0`), in the limit's unit.
    Limit(f64),
    /// No check.
    Off,
}

impl MotionLimit {
    /// The limit in force: `derived` for [`Derived`](Self::Derived), infinite for
    /// [`Off`](Self::Off).
    pub fn resolve(self, derived: f64) -> f64 {
        match self {
            MotionLimit::Derived => derived,
            MotionLimit::Limit(value) => value,
            MotionLimit::Off => f64::INFINITY,
        }
    }

    /// Whether a given value is finite and `> 0` (always true for the others).
    pub fn is_valid(self) -> bool {
        match self {
            MotionLimit::Limit(value) => value.is_finite() && value > 0.0,
            MotionLimit::Derived | MotionLimit::Off => true,
        }
    }
}

/// Derived setpoint-rate limit: this many times the trajectory's peak joint speed …
pub const RATE_FACTOR: f64 = 3.0;
/// … plus a step of this in one period, rad (20°; 350 rad/s at 1 kHz): what a controller's
/// correction adds to the trajectory happens in single ticks (a gain times a step of its
/// measurement), so it is a step per tick whatever the rate. The largest on the simulated plant
/// with the presets that run it (`tests/motion_limits.rs`) was `parapose-cascade`'s at tracker
/// samples, 0.21 rad (its inversion of the servo turns the offset's small steps into large steps
/// of the servo's target), then `thesis-pid`'s first step, 0.041 rad
/// (its gain on the sensors' zero offsets). A given `max_setpoint_rate_rad_s` is tighter.
pub const RATE_FLOOR_STEP_RAD: f64 = 0.35;
/// Derived oscillation limit: this many times the trajectory's own peak oscillation …
pub const OSCILLATION_FACTOR: f64 = 3.0;
/// … plus this, rad RMS (4°): the controllers' high-frequency content on the simulated plant
/// peaked at 32 mrad (`thesis-pid` closing on the angles, which chatters; 9.7 mrad
/// `parapose-cascade`, 3.4 mrad `thesis-pi`: `tests/motion_limits.rs`, `tests/faults.rs`); the
/// frozen tracker's swing of 0.4 rad peak to peak reads 0.14 rad.
pub const OSCILLATION_FLOOR_RAD: f64 = 0.07;

/// The motion limits in force, resolved: infinite = off.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MotionLimits {
    /// Largest joint setpoint rate, rad/s.
    pub setpoint_rate_rad_s: f64,
    /// Largest joint setpoint oscillation, rad RMS.
    pub oscillation_rad: f64,
}

/// Where a joint's motion peaked: the value and the joint.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MotionPeak {
    /// The peak value (rad/s or rad RMS).
    pub value: f64,
    /// The joint (0-based).
    pub joint: usize,
}

impl MotionPeak {
    fn update(&mut self, joint: usize, value: f64) {
        if value > self.value {
            *self = MotionPeak { value, joint };
        }
    }
}

/// The high-pass stages and the running mean square of one joint.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct JointFilter {
    input: f64,
    stage1: f64,
    stage2: f64,
    mean_square: f64,
}

/// The motion of the six joint setpoints, tick to tick (fixed state).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SetpointMotion {
    omega_rad_s: f64,
    window_s: f64,
    joints: [JointFilter; LEG_COUNT],
    started: bool,
    rate: [f64; LEG_COUNT],
    peak_rate: MotionPeak,
    peak_oscillation: MotionPeak,
}

impl SetpointMotion {
    /// A monitor with high-pass cut-off `cutoff_hz` and mean-square window `window_s` (both finite,
    /// `> 0`), before its first setpoint.
    pub fn new(cutoff_hz: f64, window_s: f64) -> Self {
        Self {
            omega_rad_s: std::f64::consts::TAU * cutoff_hz,
            window_s,
            joints: [JointFilter::default(); LEG_COUNT],
            started: false,
            rate: [0.0; LEG_COUNT],
            peak_rate: MotionPeak::default(),
            peak_oscillation: MotionPeak::default(),
        }
    }

    /// Start from `setpoints` (rad) at rest: no rate, no oscillation.
    pub fn start(&mut self, setpoints: &[f64; LEG_COUNT]) {
        for (filter, &theta) in self.joints.iter_mut().zip(setpoints) {
            *filter = JointFilter { input: theta, ..JointFilter::default() };
        }
        self.rate = [0.0; LEG_COUNT];
        self.started = true;
    }

    /// The next setpoints `dt_s` (finite, `> 0`) after the previous ones (the first call starts
    /// at rest, see [`start`](Self::start)).
    pub fn update(&mut self, setpoints: &[f64; LEG_COUNT], dt_s: f64) {
        if !self.started {
            self.start(setpoints);
            return;
        }
        let decay = (-self.omega_rad_s * dt_s).exp();
        let gain = (1.0 - decay) / (self.omega_rad_s * dt_s);
        let blend = 1.0 - (-dt_s / self.window_s).exp();
        for (joint, (filter, &theta)) in self.joints.iter_mut().zip(setpoints).enumerate() {
            let step = theta - filter.input;
            self.rate[joint] = (step / dt_s).abs();
            filter.input = theta;
            let stage1 = filter.stage1 * decay + step * gain;
            let stage2 = filter.stage2 * decay + (stage1 - filter.stage1) * gain;
            filter.stage1 = stage1;
            filter.stage2 = stage2;
            filter.mean_square += blend * (stage2 * stage2 - filter.mean_square);
            self.peak_rate.update(joint, self.rate[joint]);
            self.peak_oscillation.update(joint, filter.mean_square.sqrt());
        }
    }

    /// Each joint's rate over the last update, rad/s.
    pub fn rate_rad_s(&self) -> &[f64; LEG_COUNT] {
        &self.rate
    }

    /// Joint `joint`'s oscillation now, rad RMS.
    pub fn oscillation_rad(&self, joint: usize) -> f64 {
        self.joints.get(joint).map_or(0.0, |f| f.mean_square.sqrt())
    }

    /// The largest rate so far and its joint.
    pub fn peak_rate(&self) -> MotionPeak {
        self.peak_rate
    }

    /// The largest oscillation so far and its joint.
    pub fn peak_oscillation(&self) -> MotionPeak {
        self.peak_oscillation
    }
}

impl MotionLimits {
    /// The limits in force for a trajectory whose joint setpoints are `feedforward` (one row per
    /// period `period_s`): a [`MotionLimit::Derived`] limit is the trajectory's own peak (its
    /// joint speed, its oscillation through the same filter) times [`RATE_FACTOR`] plus
    /// [`RATE_FLOOR_STEP_RAD`] per period (oscillation: [`OSCILLATION_FACTOR`] plus
    /// [`OSCILLATION_FLOOR_RAD`]).
    pub fn derive(
        rate: MotionLimit,
        oscillation: MotionLimit,
        cutoff_hz: f64,
        window_s: f64,
        feedforward: &[[f64; LEG_COUNT]],
        period_s: f64,
    ) -> Self {
        let mut motion = SetpointMotion::new(cutoff_hz, window_s);
        for setpoints in feedforward {
            motion.update(setpoints, period_s);
        }
        MotionLimits {
            setpoint_rate_rad_s: rate
                .resolve(RATE_FACTOR * motion.peak_rate().value + RATE_FLOOR_STEP_RAD / period_s),
            oscillation_rad: oscillation
                .resolve(OSCILLATION_FACTOR * motion.peak_oscillation().value + OSCILLATION_FLOOR_RAD),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(motion: &mut SetpointMotion, signal: impl Fn(f64) -> f64, dt: f64, seconds: f64) {
        let n = (seconds / dt).round() as usize;
        for k in 0..=n {
            let t = k as f64 * dt;
            motion.update(&[signal(t), 0.0, 0.0, 0.0, 0.0, 0.0], dt);
        }
    }

    #[test]
    fn a_fast_sine_reads_its_rms_and_a_ramp_or_a_slow_sine_nothing() {
        let dt = 1e-3;
        let mut fast = SetpointMotion::new(5.0, 0.1);
        run(&mut fast, |t| 0.2 * (std::f64::consts::TAU * 100.0 * t).sin(), dt, 1.0);
        let rms = fast.oscillation_rad(0);
        assert!((rms - 0.2 / 2f64.sqrt()).abs() < 0.01, "{rms}");
        assert_eq!(fast.peak_oscillation().joint, 0);
        // Peak rate of the sine: 2π f A = 126 rad/s, sampled.
        assert!(fast.peak_rate().value > 110.0 && fast.peak_rate().value < 126.0, "{:?}", fast.peak_rate());
        // A ramp started from rest: its start is a step of velocity (an impulse of acceleration)
        // whose response dies out; the ramp itself leaves nothing.
        let mut ramp = SetpointMotion::new(5.0, 0.1);
        run(&mut ramp, |t| 0.5 + 2.0 * t, dt, 4.0);
        assert!(ramp.oscillation_rad(0) < 1e-9, "{}", ramp.oscillation_rad(0));
        assert!((ramp.rate_rad_s()[0] - 2.0).abs() < 1e-9);
        let mut slow = SetpointMotion::new(5.0, 0.1);
        run(&mut slow, |t| 0.2 * (std::f64::consts::TAU * 0.5 * t).sin(), dt, 4.0);
        assert!(slow.oscillation_rad(0) < 0.2 * 0.011, "{}", slow.oscillation_rad(0));
    }

    #[test]
    fn a_skipped_tick_is_filtered_as_the_time_it_was() {
        // A ramp with four ticks skipped is the same ramp: no rate jump, and the oscillation (the
        // dying response to its start from rest) as without the skip.
        let ramp = |t: f64| [0.1 + 1.5 * t, 0.0, 0.0, 0.0, 0.0, 0.0];
        let mut skipped = SetpointMotion::new(5.0, 0.1);
        let mut every = SetpointMotion::new(5.0, 0.1);
        for k in 0..=100 {
            skipped.update(&ramp(k as f64 * 1e-3), 1e-3);
        }
        every = (0..=105).fold(every, |mut m, k| {
            m.update(&ramp(k as f64 * 1e-3), 1e-3);
            m
        });
        skipped.update(&ramp(0.105), 5e-3);
        assert!((skipped.rate_rad_s()[0] - 1.5).abs() < 1e-9);
        let (a, b) = (skipped.oscillation_rad(0), every.oscillation_rad(0));
        assert!((a - b).abs() < 0.02 * b, "{a} {b}");
    }

    #[test]
    fn derived_given_and_off_limits() {
        let ff: Vec<[f64; LEG_COUNT]> = (0..1000).map(|k| [k as f64 * 1e-3; LEG_COUNT]).collect();
        let limits = MotionLimits::derive(MotionLimit::Derived, MotionLimit::Derived, 5.0, 0.1, &ff, 1e-3);
        assert!((limits.setpoint_rate_rad_s - (RATE_FACTOR * 1.0 + RATE_FLOOR_STEP_RAD / 1e-3)).abs() < 1e-9);
        let mut own = SetpointMotion::new(5.0, 0.1);
        ff.iter().for_each(|row| own.update(row, 1e-3));
        let expected = OSCILLATION_FACTOR * own.peak_oscillation().value + OSCILLATION_FLOOR_RAD;
        assert!(own.peak_oscillation().value > 0.0);
        assert!((limits.oscillation_rad - expected).abs() < 1e-12);
        let limits = MotionLimits::derive(MotionLimit::Limit(2.0), MotionLimit::Off, 5.0, 0.1, &ff, 1e-3);
        assert_eq!((limits.setpoint_rate_rad_s, limits.oscillation_rad), (2.0, f64::INFINITY));
        assert!(!MotionLimit::Limit(0.0).is_valid() && !MotionLimit::Limit(f64::NAN).is_valid());
    }
}
