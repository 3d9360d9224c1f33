//! A tracker that repeats one pose while the platform moves: frozen (a hung tracker program, a
//! bridge resending its last buffer). Its samples arrive on time and pass every field check, but
//! the estimator would read the platform's motion as a change of the offset, steer the joints
//! after it and close a loop with no sense of position (the cascade swung the joints by ±0.2 rad at
//! 100 Hz on such a feed). The loop takes no sample from a frozen tracker: it goes stale, and the
//! supervisor degrades to angle-only feedback and stops as for a silent one, with the stop code
//! `tracker_frozen`.
//!
//! A real tracker's noise makes two bit-identical poses all but impossible (σ 0.03 mm against the
//! thesis frame's 0.1 µm resolution); a noise-free simulated tracker repeats its pose while the
//! platform holds still, which is why the platform has to move for the tracker to be frozen.

#![cfg_attr(not(test), deny(clippy::unwrap_used, clippy::expect_used, clippy::panic))]

/// Identical samples in a row, after the first, before the tracker can be frozen (5: about
/// 0.2 s of a 29 Hz tracker).
pub const FROZEN_REPEATS: u32 = 5;

/// How far the angle pose must have moved on x, y or z since the first of the identical samples
/// for the tracker to be frozen, m (0.2 mm: ten times the tracker's noise, far above the
/// potentiometers' noise in the angle pose of a platform at rest).
pub const FROZEN_MOTION_M: f64 = 2e-4;

/// The same on α, β or γ, rad (2 mrad).
pub const FROZEN_MOTION_RAD: f64 = 2e-3;

/// What the detector says of one new tracker sample.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Freshness {
    /// A sample to take.
    Fresh,
    /// The tracker is frozen: do not take the sample. `entered` on the first such sample.
    Frozen {
        /// This sample froze the tracker (it was taken as fresh until now).
        entered: bool,
    },
}

/// Watches the tracker's poses against the angle pose (O(1), no allocation).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FrozenTrackerDetector {
    last_pose: Option<[f64; 6]>,
    repeats: u32,
    angle_pose_at_first: [f64; 6],
    frozen: bool,
}

impl FrozenTrackerDetector {
    /// Judge a new sample's `pose` (m, rad), read while the angle pose is `angle_pose` (m, rad).
    pub fn observe(&mut self, pose: &[f64; 6], angle_pose: &[f64; 6]) -> Freshness {
        if self.last_pose.as_ref() != Some(pose) {
            *self = Self { last_pose: Some(*pose), angle_pose_at_first: *angle_pose, ..Self::default() };
            return Freshness::Fresh;
        }
        self.repeats = self.repeats.saturating_add(1);
        if self.frozen {
            return Freshness::Frozen { entered: false };
        }
        let moved = (0..6).any(|axis| {
            let limit = if axis < 3 { FROZEN_MOTION_M } else { FROZEN_MOTION_RAD };
            (angle_pose[axis] - self.angle_pose_at_first[axis]).abs() > limit
        });
        if self.repeats >= FROZEN_REPEATS && moved {
            self.frozen = true;
            return Freshness::Frozen { entered: true };
        }
        Freshness::Fresh
    }

    /// Whether the tracker is frozen (until a new pose arrives).
    pub fn is_frozen(&self) -> bool {
        self.frozen
    }

    /// Identical samples in a row after the first of them.
    pub fn repeats(&self) -> u32 {
        self.repeats
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const HOME: [f64; 6] = [0.0, 0.0, 0.1185, 0.0, 0.0, 0.0];

    fn moved(by_m: f64) -> [f64; 6] {
        let mut pose = HOME;
        pose[1] += by_m;
        pose
    }

    #[test]
    fn repeats_while_the_platform_moves_freeze_the_tracker_until_a_new_pose() {
        let mut detector = FrozenTrackerDetector::default();
        assert_eq!(detector.observe(&HOME, &HOME), Freshness::Fresh);
        // Four repeats, then the fifth once the angles have moved 0.3 mm.
        for k in 1..FROZEN_REPEATS {
            assert_eq!(detector.observe(&HOME, &moved(1e-4 * k as f64)), Freshness::Fresh, "repeat {k}");
        }
        assert!(!detector.is_frozen());
        assert_eq!(detector.observe(&HOME, &moved(3e-4)), Freshness::Frozen { entered: true });
        assert!(detector.is_frozen());
        assert_eq!(detector.observe(&HOME, &HOME), Freshness::Frozen { entered: false });
        assert_eq!(detector.repeats(), FROZEN_REPEATS + 1);
        // A new pose: fresh again.
        assert_eq!(detector.observe(&moved(1e-7), &HOME), Freshness::Fresh);
        assert_eq!(detector.repeats(), 0);
        assert!(!detector.is_frozen());
    }

    #[test]
    fn repeats_of_a_platform_at_rest_or_changing_poses_are_fresh() {
        let mut still = FrozenTrackerDetector::default();
        let mut changing = FrozenTrackerDetector::default();
        for k in 0..100 {
            // The angle pose wanders by potentiometer noise (µm), the platform does not move.
            let jitter = moved(1e-6 * (k % 3) as f64);
            assert_eq!(still.observe(&HOME, &jitter), Freshness::Fresh);
            assert_eq!(changing.observe(&moved(1e-7 * k as f64), &moved(1e-3 * k as f64)), Freshness::Fresh);
        }
        // An angle moving 3 mrad freezes it as well.
        let mut tilted = FrozenTrackerDetector::default();
        let mut angle = HOME;
        tilted.observe(&HOME, &angle);
        angle[4] = 3e-3;
        let verdicts: Vec<Freshness> = (0..FROZEN_REPEATS).map(|_| tilted.observe(&HOME, &angle)).collect();
        assert_eq!(verdicts.last(), Some(&Freshness::Frozen { entered: true }));
    }
}
