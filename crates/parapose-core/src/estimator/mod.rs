//! State estimation for the cascade: the pose from the actuator angles, corrected by the tracker
//! (`pose_estimator.rs`), built on an offset estimator with step detection (`offset.rs`), the
//! offset's change with the pose (`offset_slopes.rs`) and a third-order smoother (`smoother.rs`).
//! Shared by the simulator and the runtime.

mod offset;
mod offset_slopes;
mod pose_estimator;
mod smoother;

pub use offset::{OffsetEstimator, OffsetSettings};
pub use offset_slopes::{OffsetSlopes, MAX_SLOPE, POSE_SCALE, REGRESSORS, SHRINKAGE_DOF, SLOPE_RIDGE};
pub use pose_estimator::{preset_estimator, EstimatorSpec, EstimatorStats, PoseEstimator, HISTORY_SAMPLES};
pub use smoother::ThirdOrderSmoother;
