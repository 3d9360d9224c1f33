//! Pose trajectories: the analytic thesis trajectories (DESIGN.md §6).

mod thesis;

pub use thesis::ThesisTrajectory;
