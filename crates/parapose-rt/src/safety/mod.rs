//! What stops a run and how: the stop codes ([`stop`]), the [`supervisor`]'s checks and the
//! controlled stop, the pose [`feedback`] it allows (fused or angle-only), the joint setpoints' [`motion`] limits, the [`frozen_tracker`] detector and
//! the stop requests of [`signal`]s. Depends on [`drivers::io`](crate::drivers::io) (the
//! commands and states it guards).

pub mod feedback;
pub mod frozen_tracker;
pub mod motion;
pub mod signal;
pub mod stop;
pub mod supervisor;
