//! The loop's time base and what it measures of itself: the monotonic clock and absolute-deadline
//! sleep ([`clock`]), the fixed-rate schedule and the real-time requests ([`schedule`]), the period
//! statistics ([`timing`]), the host's counters of the loop thread ([`host_counters`]) and the
//! overruns explained from them ([`overruns`]). Depends on no other part of the crate.

pub mod clock;
pub mod host_counters;
pub mod overruns;
pub mod schedule;
pub mod timing;
