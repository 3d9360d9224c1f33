//! Pose trajectories: the analytic thesis trajectories (docs/design.md §6).

mod thesis;

pub use thesis::ThesisTrajectory;
