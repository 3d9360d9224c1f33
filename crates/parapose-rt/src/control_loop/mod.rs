//! The fixed-rate control loop: its settings and report ([`config`]), the validated experiment
//! and the run ([`runtime`]), the tick and the controlled stop (`tick`), and the runtime's
//! side of the core's pose [`estimator`].

pub mod config;
pub mod estimator;
pub mod relative_target;
pub mod runtime;
pub mod setpoint_follow;
mod tick;
