//! The ranges of the settings that size a buffer or a loop: rates, latencies, steps, sample
//! counts, iteration limits. One table, so the simulator ([`SimConfig::validate`](crate::sim::SimConfig::validate),
//! [`Simulation::new`](crate::sim::Simulation::new)) and the runtime (`parapose-rt`'s
//! `Runtime::new`) refuse the same absurd values with a typed error before anything is allocated
//! — a tracker at 10¹² Hz would otherwise ask for a 2.6 TB queue and abort the process.
//!
//! The Python package checks the same ranges when it reads a file (`parapose/ranges.py`), naming
//! the file's key; these are the last line, for values built in code.

/// A closed interval `[min, max]` of a setting, in its SI unit, with the text that says it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Range {
    /// Smallest value accepted (inclusive).
    pub min: f64,
    /// Largest value accepted (inclusive).
    pub max: f64,
    /// The range as messages say it, e.g. `"in [1, 10000] Hz"`.
    pub expected: &'static str,
}

impl Range {
    /// Whether `value` is finite and within `[min, max]`.
    pub fn contains(&self, value: f64) -> bool {
        value.is_finite() && value >= self.min && value <= self.max
    }
}

/// The step of a fixed-rate loop, simulated or real, s: a rate of 1 Hz to 20 kHz.
pub const LOOP_PERIOD_S: Range =
    Range { min: 0.00005, max: 1.0, expected: "in [0.00005, 1] s (a loop rate of 1 Hz to 20 kHz)" };

/// A pose tracker's sample rate, Hz (the thesis's C-Track: 29 Hz; optical trackers reach a few
/// kHz).
pub const TRACKER_RATE_HZ: Range = Range { min: 1.0, max: 10000.0, expected: "in [1, 10000] Hz" };

/// The interval between two tracker samples, s: the inverse of [`TRACKER_RATE_HZ`].
pub const TRACKER_INTERVAL_S: Range =
    Range { min: 0.0001, max: 1.0, expected: "in [0.0001, 1] s (a tracker rate of 1 Hz to 10 kHz)" };

/// A tracker's capture-to-delivery latency, s.
pub const TRACKER_LATENCY_S: Range = Range { min: 0.0, max: 10.0, expected: "in [0, 10] s" };

/// The hold and the ramp of a controlled stop, s (each is a number of ticks of the stop's loop).
pub const STOP_PHASE_S: Range = Range { min: 0.0, max: 10.0, expected: "in [0, 10] s" };

/// Most samples (trajectory setpoints) a simulation may have: it records about 350 bytes per
/// sample, 3.5 GB at this bound (2.8 h at 1 kHz).
pub const MAX_SIMULATION_SAMPLES: usize = 10_000_000;

/// Most setpoints a real-time run may have (27.8 h at 1 kHz; the feedforward takes 48 bytes per
/// setpoint).
pub const MAX_RUN_SAMPLES: usize = 100_000_000;

/// The Newton iterations one forward-kinematics solve may be given (it converges in 2–6).
pub const FK_ITERATIONS: Range = Range { min: 1.0, max: 1000.0, expected: "in [1, 1000]" };

/// Most items the runtime's telemetry ring may hold (17 min of ticks at 1 kHz).
pub const MAX_TELEMETRY_CAPACITY: usize = 1 << 20;

/// RK4 steps per sample of an actuator response (the nonlinear motor at 1 kHz needs about 10).
pub const RESPONSE_SUBSTEPS: Range = Range { min: 1.0, max: 10000.0, expected: "in [1, 10000]" };

/// Most RK4 steps (samples × substeps) of one actuator response: seconds to a minute of compute,
/// where 10¹² would run for days.
pub const MAX_RESPONSE_STEPS: u64 = 1_000_000_000;

/// Most variants one batch of simulations may have (the tuner's largest population is 10⁴).
pub const MAX_BATCH_VARIANTS: usize = 100_000;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_range_says_its_bounds() {
        for range in [
            LOOP_PERIOD_S,
            TRACKER_RATE_HZ,
            TRACKER_INTERVAL_S,
            TRACKER_LATENCY_S,
            STOP_PHASE_S,
            FK_ITERATIONS,
            RESPONSE_SUBSTEPS,
        ] {
            let bounds = format!("[{}, {}]", range.min, range.max);
            assert!(range.expected.contains(&bounds), "{:?} does not say {bounds}", range.expected);
            assert!(range.contains(range.min) && range.contains(range.max));
            assert!(!range.contains(f64::NAN) && !range.contains(f64::INFINITY));
            assert!(!range.contains(range.max * 1.000001 + 1e-12));
        }
    }

    #[test]
    fn the_interval_range_is_the_rate_range_inverted() {
        assert_eq!(TRACKER_INTERVAL_S.min, 1.0 / TRACKER_RATE_HZ.max);
        assert_eq!(TRACKER_INTERVAL_S.max, 1.0 / TRACKER_RATE_HZ.min);
    }
}
