//! Step pose disturbances added to the plant's pose (thesis §4.1).

/// A step of the pose offset: from `time_s` on, `offset` is added to the plant's pose.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PoseStep {
    /// Time of the step, s (finite).
    pub time_s: f64,
    /// Added pose `(x, y, z` m`, alpha, beta, gamma` rad`)`.
    pub offset: [f64; 6],
}

/// The thesis's disturbance as Parapose reads it: +2 mm on x, y, z at t = 6 s and another +2 mm at
/// t = 8 s.
///
/// **Reading of the thesis.** §4.1 applies "a step pose disturbance with value of 2 mm … to the
/// pose of EE in sixth and eighth seconds", the disturbance "introduced by the fiber placement
/// head". It is given in mm, so it acts on the position, not the angles; it names no axis, and the
/// thesis's figures 4.24–4.29 show every axis, so Parapose applies it to x, y and z alike; and
/// as two Simulink step blocks add, the second step adds to the first: +2 mm on x, y, z from
/// t = 6 s and +4 mm from t = 8 s ([`thesis_disturbance`]). A disturbance is any list of
/// [`PoseStep`]s, so other readings are one line of configuration.
///
/// The offset at time `t` is the sum of the steps with `time_s <= t` (each step is placed on the
/// first simulation sample at or after its time). It is added to the plant's pose after the FK
/// (the FK itself stays warm-started from the undisturbed pose), so the tracker and the metrics
/// see it and the controller must reject it through the feedback.
pub fn thesis_disturbance() -> Vec<PoseStep> {
    let offset = [2e-3, 2e-3, 2e-3, 0.0, 0.0, 0.0];
    vec![PoseStep { time_s: 6.0, offset }, PoseStep { time_s: 8.0, offset }]
}

/// The steps on the simulation grid, in time order, and a cursor over them (per run).
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct DisturbanceSchedule {
    /// `(first sample, offset)`, sorted by sample (stable for equal times).
    steps: Vec<(usize, [f64; 6])>,
}

impl DisturbanceSchedule {
    /// The schedule of `steps` on a grid of step `dt_s` (s); steps at negative times act from
    /// sample 0.
    pub fn new(steps: &[PoseStep], dt_s: f64) -> Self {
        let mut on_grid: Vec<(usize, [f64; 6])> =
            steps.iter().map(|s| (((s.time_s / dt_s) - 1e-9).ceil().max(0.0) as usize, s.offset)).collect();
        on_grid.sort_by_key(|(sample, _)| *sample);
        Self { steps: on_grid }
    }

    /// A cursor at sample 0 with zero offset.
    pub fn cursor(&self) -> DisturbanceCursor<'_> {
        DisturbanceCursor { steps: &self.steps, next: 0, offset: [0.0; 6] }
    }
}

/// The cumulative offset while walking forward through the samples.
pub(crate) struct DisturbanceCursor<'a> {
    steps: &'a [(usize, [f64; 6])],
    next: usize,
    offset: [f64; 6],
}

impl DisturbanceCursor<'_> {
    /// The offset at sample `k` (m, rad); `k` must not decrease between calls.
    #[inline]
    pub fn offset_at(&mut self, k: usize) -> [f64; 6] {
        while let Some((sample, offset)) = self.steps.get(self.next) {
            if *sample > k {
                break;
            }
            for (total, add) in self.offset.iter_mut().zip(offset) {
                *total += add;
            }
            self.next += 1;
        }
        self.offset
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn thesis_steps_land_on_their_samples_and_add_up() {
        let schedule = DisturbanceSchedule::new(&thesis_disturbance(), 1e-3);
        let mut cursor = schedule.cursor();
        assert_eq!(cursor.offset_at(5999), [0.0; 6]);
        assert_eq!(cursor.offset_at(6000)[0], 2e-3);
        assert_eq!(cursor.offset_at(7999)[2], 2e-3);
        assert_eq!(cursor.offset_at(8000), [4e-3, 4e-3, 4e-3, 0.0, 0.0, 0.0]);
        assert_eq!(cursor.offset_at(10_000)[1], 4e-3);
        // Unsorted steps, one before t = 0.
        let steps = [PoseStep { time_s: 0.5, offset: [1.0; 6] }, PoseStep { time_s: -1.0, offset: [0.5; 6] }];
        let schedule = DisturbanceSchedule::new(&steps, 0.1);
        let mut cursor = schedule.cursor();
        assert_eq!(cursor.offset_at(0), [0.5; 6]);
        assert_eq!(cursor.offset_at(4), [0.5; 6]);
        assert_eq!(cursor.offset_at(5), [1.5; 6]);
    }
}
