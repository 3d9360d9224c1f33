//! What the loop tells the world without waiting for it: fixed-size [`records`] through a
//! bounded lock-free ring, the [`logger`] thread that writes them to one MCAP file per run, and
//! the live [`status`] board of atomics.

mod log_json;
pub mod log_scene;
pub mod logger;
pub mod records;
pub mod scene;
pub mod status;
