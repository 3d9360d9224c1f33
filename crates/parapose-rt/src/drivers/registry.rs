//! The driver registry: every tracker and actuator driver a run can open, one enum variant each,
//! so that a front end (the PyO3 layer, a Rust program) only builds a [`TrackerConfig`] or an
//! [`ActuatorConfig`] and opens it; what the loop needs of a driver
//! ([`TrackerSource`](crate::drivers::io::TrackerSource), [`ActuatorIo`]) and what its report
//! shows ([`Counter`]s by name) go through these enums.
//!
//! **Adding a driver** (`docs/drivers.md`): its file in `drivers/` (the driver, its settings
//! struct with an `open()`, its stats with `counters()`), one variant in the config, driver and
//! stats enums here (the compiler then lists every match to extend: `kind`, `open`, the
//! dispatch), its name in [`TRACKER_DRIVER_KINDS`] or [`ACTUATOR_DRIVER_KINDS`], its config
//! conversion in the PyO3 layer, its `_core.pyi` stub lines and its docs.

#![cfg_attr(not(test), deny(clippy::unwrap_used, clippy::expect_used, clippy::panic))]

use std::net::SocketAddr;
use std::time::Duration;

use crate::drivers::dynamixel::DynamixelActuators;
use crate::drivers::dynamixel_setup::{DynamixelConfig, DynamixelOpenError};
use crate::drivers::io::{
    ActuatorCommand, ActuatorIo, ActuatorState, Counter, IoFault, LatestSample, SlotTracker,
};
use crate::drivers::mocap::ProbeReport;
use crate::drivers::natnet_tracker::{
    NatNetTracker, NatNetTrackerConfig, NatNetTrackerError, NatNetTrackerStats,
};
use crate::drivers::qtm_tracker::{QtmTracker, QtmTrackerConfig, QtmTrackerError, QtmTrackerStats};
use crate::drivers::serial_tracker::{
    SerialTracker, SerialTrackerConfig, SerialTrackerError, SerialTrackerStats,
};
use crate::drivers::udp_actuators::{UdpActuators, UdpActuatorsConfig, UdpActuatorsError};
use crate::drivers::udp_tracker::{UdpTracker, UdpTrackerConfig, UdpTrackerError, UdpTrackerStats};
use crate::drivers::vrpn_tracker::{VrpnTracker, VrpnTrackerConfig, VrpnTrackerError, VrpnTrackerStats};
use crate::time::schedule::Grant;

/// The tracker drivers' kinds (the run file's `[tracker] kind`, besides `"none"`), in the order
/// of [`TrackerConfig`]'s variants.
pub const TRACKER_DRIVER_KINDS: [&str; 5] = ["serial", "udp", "natnet", "vrpn", "qtm"];

/// The actuator drivers' kinds (the run file's `[actuators] kind`, besides a Python driver), in
/// the order of [`ActuatorConfig`]'s variants.
pub const ACTUATOR_DRIVER_KINDS: [&str; 2] = ["udp", "dynamixel"];

/// Which tracker a run reads, with its settings.
#[derive(Clone, Debug, PartialEq, Eq, strum::IntoStaticStr)]
#[strum(serialize_all = "snake_case")]
pub enum TrackerConfig {
    /// No tracker: angle-only feedback throughout.
    None,
    /// The thesis's ASCII frames on a serial port.
    Serial(SerialTrackerConfig),
    /// Pose datagrams on a UDP port.
    Udp(UdpTrackerConfig),
    /// OptiTrack Motive's NatNet stream.
    #[strum(serialize = "natnet")]
    NatNet(NatNetTrackerConfig),
    /// A VRPN server's tracker poses over TCP.
    Vrpn(VrpnTrackerConfig),
    /// Qualisys Track Manager's 6DOF bodies over QTM RT.
    Qtm(QtmTrackerConfig),
}

/// Why a tracker driver could not be opened.
#[derive(Debug, thiserror::Error)]
pub enum TrackerOpenError {
    /// The serial tracker's.
    #[error(transparent)]
    Serial(#[from] SerialTrackerError),
    /// The UDP tracker's.
    #[error(transparent)]
    Udp(#[from] UdpTrackerError),
    /// The NatNet tracker's.
    #[error(transparent)]
    NatNet(#[from] NatNetTrackerError),
    /// The VRPN tracker's.
    #[error(transparent)]
    Vrpn(#[from] VrpnTrackerError),
    /// The QTM RT tracker's.
    #[error(transparent)]
    Qtm(#[from] QtmTrackerError),
}

impl TrackerConfig {
    /// Its kind, one of [`TRACKER_DRIVER_KINDS`] or `"none"`.
    pub fn kind(&self) -> &'static str {
        self.into()
    }

    /// Open the driver (its reader thread starts).
    pub fn open(&self) -> Result<TrackerDriver, TrackerOpenError> {
        Ok(match self {
            TrackerConfig::None => TrackerDriver::None(SlotTracker::new(LatestSample::new_shared())),
            TrackerConfig::Serial(config) => TrackerDriver::Serial(config.open()?),
            TrackerConfig::Udp(config) => TrackerDriver::Udp(config.open()?),
            TrackerConfig::NatNet(config) => TrackerDriver::NatNet(config.open()?),
            TrackerConfig::Vrpn(config) => TrackerDriver::Vrpn(config.open()?),
            TrackerConfig::Qtm(config) => TrackerDriver::Qtm(config.open()?),
        })
    }
}

/// Why a tracker could not be probed.
#[derive(Debug, thiserror::Error)]
pub enum TrackerProbeError {
    /// The kind streams no rigid bodies to list.
    #[error(
        "a tracker of kind {kind:?} has no rigid bodies to probe; probe a motion-capture tracker \
         ({})",
        MOCAP_TRACKER_KINDS.join(", ")
    )]
    NotMotionCapture {
        /// The kind given.
        kind: &'static str,
    },
    /// The tracker could not be reached, or refused the connection.
    #[error(transparent)]
    Open(#[from] TrackerOpenError),
}

/// The kinds of [`TRACKER_DRIVER_KINDS`] that stream rigid bodies (what [`TrackerConfig::probe`]
/// lists).
pub const MOCAP_TRACKER_KINDS: [&str; 3] = ["natnet", "vrpn", "qtm"];

impl TrackerConfig {
    /// Connect for `duration` and report every rigid body the tracker streams, with its rate,
    /// jitter and latency, the protocol version spoken and the set-up faults found (what
    /// `parapose tracker probe` prints). The run's body choice is not needed.
    pub fn probe(&self, duration: Duration) -> Result<ProbeReport, TrackerProbeError> {
        match self {
            TrackerConfig::None | TrackerConfig::Serial(_) | TrackerConfig::Udp(_) => {
                Err(TrackerProbeError::NotMotionCapture { kind: self.kind() })
            }
            TrackerConfig::NatNet(config) => {
                config.probe(duration).map_err(|e| TrackerProbeError::Open(TrackerOpenError::NatNet(e)))
            }
            TrackerConfig::Vrpn(config) => {
                Ok(crate::drivers::vrpn_tracker::probe(config, duration).map_err(TrackerOpenError::from)?)
            }
            TrackerConfig::Qtm(config) => Ok(config.probe(duration).map_err(TrackerOpenError::from)?),
        }
    }
}

/// An open tracker driver, kept alive (its reader thread running) for the run.
#[derive(Debug)]
pub enum TrackerDriver {
    /// No tracker: a slot nothing writes.
    None(SlotTracker),
    /// [`TrackerConfig::Serial`].
    Serial(SerialTracker),
    /// [`TrackerConfig::Udp`].
    Udp(UdpTracker),
    /// [`TrackerConfig::NatNet`].
    NatNet(NatNetTracker),
    /// [`TrackerConfig::Vrpn`].
    Vrpn(VrpnTracker),
    /// [`TrackerConfig::Qtm`].
    Qtm(QtmTracker),
}

impl TrackerDriver {
    /// What the loop reads: the driver's latest-sample slot.
    pub fn source(&self) -> SlotTracker {
        match self {
            TrackerDriver::None(slot) => slot.clone(),
            TrackerDriver::Serial(t) => t.source(),
            TrackerDriver::Udp(t) => t.source(),
            TrackerDriver::NatNet(t) => t.source(),
            TrackerDriver::Vrpn(t) => t.source(),
            TrackerDriver::Qtm(t) => t.source(),
        }
    }

    /// Run the reader thread under `SCHED_FIFO` at `priority` (no reader: not requested).
    pub fn set_reader_fifo_priority(&self, priority: i32) -> Grant {
        match self {
            TrackerDriver::None(_) => Grant::NotRequested,
            TrackerDriver::Serial(t) => t.set_reader_fifo_priority(priority),
            TrackerDriver::Udp(t) => t.set_reader_fifo_priority(priority),
            TrackerDriver::NatNet(t) => t.set_reader_fifo_priority(priority),
            TrackerDriver::Vrpn(t) => t.set_reader_fifo_priority(priority),
            TrackerDriver::Qtm(t) => t.set_reader_fifo_priority(priority),
        }
    }

    /// Where a network tracker listens (`None` for the others).
    pub fn address(&self) -> Option<SocketAddr> {
        match self {
            TrackerDriver::Udp(t) => Some(t.local_addr()),
            TrackerDriver::Qtm(t) => Some(t.peer()),
            TrackerDriver::None(_)
            | TrackerDriver::Serial(_)
            | TrackerDriver::NatNet(_)
            | TrackerDriver::Vrpn(_) => None,
        }
    }

    /// Stop the reader and give its counts.
    pub fn finish(self) -> TrackerStats {
        match self {
            TrackerDriver::None(_) => TrackerStats::None,
            TrackerDriver::Serial(t) => TrackerStats::Serial(t.stop()),
            TrackerDriver::Udp(t) => TrackerStats::Udp(t.stop()),
            TrackerDriver::NatNet(t) => TrackerStats::NatNet(t.stop()),
            TrackerDriver::Vrpn(t) => TrackerStats::Vrpn(t.stop()),
            TrackerDriver::Qtm(t) => TrackerStats::Qtm(t.stop()),
        }
    }
}

/// A tracker driver's counts at the end of a run.
#[derive(Clone, Copy, Debug, PartialEq, Eq, strum::IntoStaticStr)]
#[strum(serialize_all = "snake_case")]
pub enum TrackerStats {
    /// No tracker.
    None,
    /// [`TrackerConfig::Serial`].
    Serial(SerialTrackerStats),
    /// [`TrackerConfig::Udp`].
    Udp(UdpTrackerStats),
    /// [`TrackerConfig::NatNet`].
    #[strum(serialize = "natnet")]
    NatNet(NatNetTrackerStats),
    /// [`TrackerConfig::Vrpn`].
    Vrpn(VrpnTrackerStats),
    /// [`TrackerConfig::Qtm`].
    Qtm(QtmTrackerStats),
}

impl TrackerStats {
    /// The driver's kind, as [`TrackerConfig::kind`].
    pub fn kind(&self) -> &'static str {
        self.into()
    }

    /// The counts by stable name (none without a tracker).
    pub fn counters(&self) -> Vec<(&'static str, Counter)> {
        match self {
            TrackerStats::None => Vec::new(),
            TrackerStats::Serial(s) => s.counters(),
            TrackerStats::Udp(s) => s.counters(),
            TrackerStats::NatNet(s) => s.counters(),
            TrackerStats::Vrpn(s) => s.counters(),
            TrackerStats::Qtm(s) => s.counters(),
        }
    }
}

/// Which actuators a run commands, with their settings.
#[derive(Clone, Debug, PartialEq, strum::IntoStaticStr)]
#[strum(serialize_all = "snake_case")]
pub enum ActuatorConfig {
    /// The actuator datagrams over UDP.
    Udp(UdpActuatorsConfig),
    /// Dynamixel Protocol 2.0 servos on a serial bus.
    Dynamixel(DynamixelConfig),
}

/// Why an actuator driver could not be opened.
#[derive(Debug, thiserror::Error)]
pub enum ActuatorOpenError {
    /// The UDP actuators'.
    #[error(transparent)]
    Udp(#[from] UdpActuatorsError),
    /// The Dynamixel servos'.
    #[error(transparent)]
    Dynamixel(#[from] DynamixelOpenError),
}

impl ActuatorConfig {
    /// Its kind, one of [`ACTUATOR_DRIVER_KINDS`].
    pub fn kind(&self) -> &'static str {
        self.into()
    }

    /// Open the driver.
    pub fn open(&self) -> Result<ActuatorDriver, ActuatorOpenError> {
        Ok(match self {
            ActuatorConfig::Udp(config) => ActuatorDriver::Udp(config.open()?),
            ActuatorConfig::Dynamixel(config) => ActuatorDriver::Dynamixel(config.open()?),
        })
    }
}

/// An open actuator driver.
#[derive(Debug, strum::IntoStaticStr)]
#[strum(serialize_all = "snake_case")]
pub enum ActuatorDriver {
    /// [`ActuatorConfig::Udp`].
    Udp(UdpActuators),
    /// [`ActuatorConfig::Dynamixel`].
    Dynamixel(DynamixelActuators),
}

impl ActuatorDriver {
    /// The driver's kind, as [`ActuatorConfig::kind`].
    pub fn kind(&self) -> &'static str {
        self.into()
    }

    /// The counts by stable name.
    pub fn counters(&self) -> Vec<(&'static str, Counter)> {
        match self {
            ActuatorDriver::Udp(a) => a.stats().counters(),
            ActuatorDriver::Dynamixel(a) => a.stats().counters(),
        }
    }
}

impl ActuatorIo for ActuatorDriver {
    fn read_state(&mut self, timeout_ns: u64) -> Result<ActuatorState, IoFault> {
        match self {
            ActuatorDriver::Udp(a) => a.read_state(timeout_ns),
            ActuatorDriver::Dynamixel(a) => a.read_state(timeout_ns),
        }
    }

    fn exchange(&mut self, command: &ActuatorCommand, timeout_ns: u64) -> Result<ActuatorState, IoFault> {
        match self {
            ActuatorDriver::Udp(a) => a.exchange(command, timeout_ns),
            ActuatorDriver::Dynamixel(a) => a.exchange(command, timeout_ns),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_kind_is_listed_once_in_variant_order() {
        let serial = SerialTrackerConfig {
            device: "/dev/null".into(),
            baud: 115_200,
            format: parapose_core::protocol::CtrackFormat::default(),
        };
        let udp = UdpTrackerConfig { bind: "127.0.0.1:0".into() };
        let natnet = NatNetTrackerConfig::new("127.0.0.1", None);
        let vrpn = VrpnTrackerConfig::new("127.0.0.1:3883", None, None);
        let qtm = QtmTrackerConfig::new("127.0.0.1:22223", None);
        let kinds = [
            TrackerConfig::Serial(serial),
            TrackerConfig::Udp(udp),
            TrackerConfig::NatNet(natnet),
            TrackerConfig::Vrpn(vrpn),
            TrackerConfig::Qtm(qtm),
        ]
        .map(|c| c.kind());
        assert_eq!(kinds, TRACKER_DRIVER_KINDS);
        assert_eq!(TrackerConfig::None.kind(), "none");
        assert!(!TRACKER_DRIVER_KINDS.contains(&"none"));
        let udp = UdpActuatorsConfig { robot: "127.0.0.1:9".into(), bind: "127.0.0.1:0".into() };
        let dynamixel = ActuatorConfig::Dynamixel(DynamixelConfig::default());
        assert_eq!([ActuatorConfig::Udp(udp).kind(), dynamixel.kind()], ACTUATOR_DRIVER_KINDS);
    }

    #[test]
    fn no_tracker_opens_a_slot_nothing_writes() {
        let driver = TrackerConfig::None.open().unwrap();
        assert!(crate::drivers::io::TrackerSource::latest(&mut driver.source()).is_none());
        assert_eq!(driver.address(), None);
        assert_eq!(driver.set_reader_fifo_priority(1), Grant::NotRequested);
        assert_eq!(driver.finish().counters(), Vec::new());
    }
}
