//! Which pose feedback the loop runs on — the tracker fused with the angles, or the angles alone
//! while the tracker is stale — and how it changed at a tick (the supervisor decides both).

/// Which pose feedback the estimator used at a tick.
#[derive(Clone, Copy, Debug, PartialEq, Eq, strum::IntoStaticStr)]
#[strum(serialize_all = "snake_case")]
#[repr(u8)]
pub enum FeedbackMode {
    /// A fresh tracker: its offset corrects the angles' pose (and, in the
    /// [`TrackerPose`](parapose_core::control::structure::ControlStructure::TrackerPose)
    /// structure, its pose is the controller's measurement).
    Fused = 0,
    /// Forward kinematics of the measured angles with the last offset held (tracker stale).
    AngleOnly = 1,
}

impl FeedbackMode {
    /// Stable snake-case name.
    pub fn name(self) -> &'static str {
        self.into()
    }
}

/// What changed in the feedback at a tick.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FeedbackChange {
    /// Nothing.
    None,
    /// Just degraded to angle-only.
    Degraded,
    /// Just recovered to fused.
    Recovered,
}
