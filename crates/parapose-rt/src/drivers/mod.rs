//! The hardware behind the loop: the driver contracts ([`io`]: [`TrackerSource`](io::TrackerSource),
//! [`ActuatorIo`](io::ActuatorIo)) and one file per driver — trackers ([`serial_tracker`],
//! [`udp_tracker`], on a [`reader_thread`]; the motion-capture ones share [`mocap`]), actuators
//! ([`udp_actuators`], [`dynamixel`], the digital twin [`sim_plant`]) — the [`registry`] of the
//! drivers a run can open ([`TrackerConfig`], [`ActuatorConfig`]: one variant a driver), and the
//! robot [`emulator`] that answers the actuator protocol (and the [`dynamixel_emulator`]'s servos).
//! Depends on [`time`](crate::time) only.

pub mod dynamixel;
pub mod dynamixel_emulator;
pub mod dynamixel_servo;
pub mod dynamixel_setup;
pub mod emulator;
pub mod io;
pub mod mocap;
pub mod natnet_tracker;
pub mod qtm_session;
pub mod qtm_tracker;
pub mod reader_thread;
pub mod registry;
pub mod serial_tracker;
pub mod setpoint_stream;
pub mod sim_plant;
pub mod udp_actuators;
pub mod udp_tracker;
pub mod vrpn_session;
pub mod vrpn_stream;
pub mod vrpn_tracker;

pub use registry::{
    ActuatorConfig, ActuatorDriver, ActuatorOpenError, TrackerConfig, TrackerDriver, TrackerOpenError,
    TrackerProbeError, TrackerStats, ACTUATOR_DRIVER_KINDS, MOCAP_TRACKER_KINDS, TRACKER_DRIVER_KINDS,
};
