//! The hardware behind the loop: the driver contracts ([`io`]: [`TrackerSource`](io::TrackerSource),
//! [`ActuatorIo`](io::ActuatorIo)) and one file per driver — trackers ([`serial_tracker`],
//! [`udp_tracker`], on a [`reader_thread`]), actuators ([`udp_actuators`], [`dynamixel`], the digital twin
//! [`sim_plant`]) — the [`registry`] of the drivers a run can open ([`TrackerConfig`],
//! [`ActuatorConfig`]: one variant a driver), and the robot [`emulator`] that answers the
//! actuator protocol (and the [`dynamixel_emulator`]'s servos). Depends on [`time`](crate::time) only.

pub mod dynamixel;
pub mod dynamixel_emulator;
pub mod dynamixel_servo;
pub mod dynamixel_setup;
pub mod emulator;
pub mod io;
pub mod reader_thread;
pub mod registry;
pub mod serial_tracker;
pub mod sim_plant;
pub mod udp_actuators;
pub mod udp_tracker;

pub use registry::{
    ActuatorConfig, ActuatorDriver, ActuatorOpenError, TrackerConfig, TrackerDriver, TrackerOpenError,
    TrackerStats, ACTUATOR_DRIVER_KINDS, TRACKER_DRIVER_KINDS,
};
