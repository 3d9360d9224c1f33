//! The Dynamixel driver's settings ([`DynamixelConfig`]: the registry's `ActuatorConfig::Dynamixel`)
//! and its open sequence (`docs/drives.md`): mapping checks, the port, then Ping / model number /
//! hardware error status / torque off / operating mode / return delay / position limits / torque on
//! per servo, each refusal a [`DynamixelOpenError`] that says what to fix.

#![cfg_attr(not(test), deny(clippy::unwrap_used, clippy::expect_used, clippy::panic))]

use std::os::fd::AsRawFd;
use std::time::Duration;

use parapose_core::protocol::dynamixel::{
    encode_ping, encode_read, encode_write, DynamixelError, DXL_MAX_ID,
};
use parapose_core::LEG_COUNT;

use crate::drivers::dynamixel::{
    address, Bus, BusFault, DynamixelActuators, DynamixelJoint, Servo, POSITION_MODE,
};
use crate::time::clock::{monotonic_now_ns, seconds_to_ns};

/// The Dynamixel actuators' settings.
#[derive(Clone, Debug, PartialEq)]
pub struct DynamixelConfig {
    /// The serial device (`/dev/ttyUSB0`, a pty's path).
    pub device: String,
    /// Baud rate, bit/s (the servos' own setting: 9600 … 4 500 000; 4 000 000 is the X series' top
    /// standard rate).
    pub baud: u32,
    /// The model number every servo must report (XM430-W350: 1020).
    pub model_number: u16,
    /// The six joints, in the robot's leg order.
    pub joints: Vec<DynamixelJoint>,
    /// How long each set-up request waits for its status, s (> 0).
    pub request_timeout_s: f64,
}

impl Default for DynamixelConfig {
    fn default() -> Self {
        Self {
            device: "/dev/ttyUSB0".into(),
            baud: 1_000_000,
            model_number: 1020,
            joints: (1..=LEG_COUNT as u8)
                .map(|id| DynamixelJoint { id, ..DynamixelJoint::default() })
                .collect(),
            request_timeout_s: 0.1,
        }
    }
}

/// How many times the set-up sends a request before it says the servo does not answer: the first
/// packet after the port opens can be missed (a USB adapter's latency timer, a servo just
/// powered, the emulator's first tick), which is not the fault that message names.
const SETUP_ATTEMPTS: usize = 3;

/// The names of the hardware error status bits (e-Manual, address 70), bit 0 first.
const HARDWARE_ERROR_BITS: [&str; 6] =
    ["input voltage", "bit 1", "overheating", "motor encoder", "electrical shock", "overload"];

/// The hardware error bits of `status`, by name.
pub fn hardware_error_names(status: u8) -> String {
    let names: Vec<&str> = HARDWARE_ERROR_BITS
        .iter()
        .enumerate()
        .filter(|(bit, _)| status & (1 << bit) != 0)
        .map(|(_, name)| *name)
        .collect();
    if names.is_empty() {
        format!("0x{status:02x}")
    } else {
        names.join(", ")
    }
}

/// Why the Dynamixel actuators could not be opened.
#[derive(Debug, thiserror::Error)]
pub enum DynamixelOpenError {
    /// Not one joint per leg.
    #[error("actuators.ids: {found} joints given, the robot has {LEG_COUNT} legs; give one servo id per leg, in leg order")]
    JointCount {
        /// Joints given.
        found: usize,
    },
    /// A joint's mapping is unusable.
    #[error("actuators, joint {joint}: {problem}")]
    Joint {
        /// The joint (1-based).
        joint: usize,
        /// What is wrong and what to give.
        problem: String,
    },
    /// Other settings are unusable.
    #[error("actuators.{key}: {problem}")]
    Setting {
        /// The key.
        key: &'static str,
        /// What is wrong and what to give.
        problem: String,
    },
    /// The port could not be opened or set up.
    #[error(
        "cannot open the Dynamixel bus {device}: {reason}; check the device path (a U2D2 is \
         /dev/ttyUSB*), that no other program holds it and that you may open it (the dialout group)"
    )]
    Port {
        /// The device.
        device: String,
        /// Why.
        reason: String,
    },
    /// A servo did not answer.
    #[error(
        "Dynamixel servo {id} (joint {joint}) does not answer {what} within {timeout_ms} ms; check \
         its id, the baud rate ({baud}), its power and the bus wiring"
    )]
    NoAnswer {
        /// The servo.
        id: u8,
        /// The joint (1-based).
        joint: usize,
        /// The request.
        what: &'static str,
        /// The wait, ms.
        timeout_ms: u64,
        /// The baud rate used.
        baud: u32,
    },
    /// A servo answered with an error or a damaged packet.
    #[error("Dynamixel servo {id} (joint {joint}) refused {what}: {error} [{}]", error.code())]
    Refused {
        /// The servo.
        id: u8,
        /// The joint (1-based).
        joint: usize,
        /// The request.
        what: &'static str,
        /// The refusal.
        error: DynamixelError,
    },
    /// A servo of another model.
    #[error(
        "Dynamixel servo {id} (joint {joint}) is model {found}, the run file expects {expected}; \
         set actuators.model_number = {found} if that servo is right (the XM430-W350 is 1020)"
    )]
    Model {
        /// The servo.
        id: u8,
        /// The joint (1-based).
        joint: usize,
        /// The model number it reported.
        found: u16,
        /// The model number expected.
        expected: u16,
    },
    /// A servo has a hardware error latched.
    #[error(
        "Dynamixel servo {id} (joint {joint}) has a hardware error latched ({}); remove the cause, \
         then reboot the servo (power cycle or the Reboot instruction) before a run",
        hardware_error_names(*status)
    )]
    HardwareError {
        /// The servo.
        id: u8,
        /// The joint (1-based).
        joint: usize,
        /// Hardware error status (address 70).
        status: u8,
    },
}

impl DynamixelOpenError {
    /// Stable machine-readable code.
    pub fn code(&self) -> &'static str {
        match self {
            DynamixelOpenError::JointCount { .. } => "joint_count",
            DynamixelOpenError::Joint { .. } => "invalid_joint",
            DynamixelOpenError::Setting { .. } => "invalid_setting",
            DynamixelOpenError::Port { .. } => "port_unavailable",
            DynamixelOpenError::NoAnswer { .. } => "servo_no_answer",
            DynamixelOpenError::Refused { .. } => "servo_refused",
            DynamixelOpenError::Model { .. } => "wrong_model",
            DynamixelOpenError::HardwareError { .. } => "hardware_error",
        }
    }
}

impl DynamixelConfig {
    /// Check the mapping; the servos' mapping with the full position range (limits read later).
    fn servos(&self) -> Result<[Servo; LEG_COUNT], DynamixelOpenError> {
        if self.joints.len() != LEG_COUNT {
            return Err(DynamixelOpenError::JointCount { found: self.joints.len() });
        }
        if !(9600..=4_500_000).contains(&self.baud) {
            let problem = format!("{} bit/s; give the servos' baud rate, 9600 … 4500000", self.baud);
            return Err(DynamixelOpenError::Setting { key: "baud", problem });
        }
        if !(self.request_timeout_s.is_finite() && self.request_timeout_s > 0.0) {
            let problem = format!("{} s; give a wait > 0 s", self.request_timeout_s);
            return Err(DynamixelOpenError::Setting { key: "request_timeout_s", problem });
        }
        let mut servos = [Servo { joint: DynamixelJoint::default(), min_ticks: 0, max_ticks: 0 }; LEG_COUNT];
        for (k, joint) in self.joints.iter().enumerate() {
            let bad = |problem: String| DynamixelOpenError::Joint { joint: k + 1, problem };
            if joint.id > DXL_MAX_ID {
                return Err(bad(format!("id {} is not a servo id; give 0 … 252", joint.id)));
            }
            if let Some(other) = self.joints[..k].iter().position(|j| j.id == joint.id) {
                return Err(bad(format!(
                    "id {} is also joint {}'s; give each servo its own id",
                    joint.id,
                    other + 1
                )));
            }
            if joint.direction != 1 && joint.direction != -1 {
                return Err(bad(format!("direction {}; give 1 or -1", joint.direction)));
            }
            if joint.ticks_per_rev == 0 {
                return Err(bad("ticks_per_rev 0; give the encoder's ticks per revolution (4096)".into()));
            }
            if !(joint.ratio.is_finite() && joint.ratio > 0.0) {
                return Err(bad(format!(
                    "ratio {}; give servo revolutions per joint revolution, > 0",
                    joint.ratio
                )));
            }
            servos[k] = Servo {
                joint: *joint,
                min_ticks: 0,
                max_ticks: i32::try_from(joint.ticks_per_rev - 1).unwrap_or(i32::MAX),
            };
        }
        Ok(servos)
    }

    /// Check the settings, open the port, set every servo up and torque it on (module doc).
    pub fn open(&self) -> Result<DynamixelActuators, DynamixelOpenError> {
        let mut servos = self.servos()?;
        let port_error = |reason: String| DynamixelOpenError::Port { device: self.device.clone(), reason };
        let port = serialport::new(&self.device, self.baud)
            .timeout(Duration::from_millis(10))
            .open_native()
            .map_err(|e| port_error(e.to_string()))?;
        // SAFETY: F_GETFL / F_SETFL on the port's own descriptor.
        let nonblocking = unsafe {
            let fd = port.as_raw_fd();
            let flags = libc::fcntl(fd, libc::F_GETFL);
            flags >= 0 && libc::fcntl(fd, libc::F_SETFL, flags | libc::O_NONBLOCK) == 0
        };
        if !nonblocking {
            return Err(port_error(std::io::Error::last_os_error().to_string()));
        }
        let ids = std::array::from_fn(|i| servos[i].joint.id);
        let mut actuators =
            DynamixelActuators { bus: Box::new(Bus::new(port)), servos, ids, device: self.device.clone() };
        for (k, servo) in servos.iter_mut().enumerate() {
            // On an error `actuators` drops: every servo is torqued off again.
            (servo.min_ticks, servo.max_ticks) = self.set_up(&mut actuators.bus, k, servo.joint.id)?;
        }
        actuators.servos = servos;
        Ok(actuators)
    }

    /// Set up servo `id` of joint `k` (0-based); its position limits (min, max), ticks.
    fn set_up(&self, bus: &mut Bus, k: usize, id: u8) -> Result<(i32, i32), DynamixelOpenError> {
        let mut request = Request { config: self, bus, joint: k + 1, id };
        let model = request.send("Ping", |out| encode_ping(id, out), 3)?;
        let found = u16::from_le_bytes([model[0], model[1]]);
        if found != self.model_number {
            return Err(DynamixelOpenError::Model { id, joint: k + 1, found, expected: self.model_number });
        }
        let status = request.send(
            "Read of hardware error status",
            |out| encode_read(id, address::HARDWARE_ERROR_STATUS, 1, out),
            1,
        )?[0];
        if status != 0 || request.bus.alert {
            return Err(DynamixelOpenError::HardwareError { id, joint: k + 1, status });
        }
        let writes: [(&'static str, u16, u8); 3] = [
            ("torque off", address::TORQUE_ENABLE, 0),
            ("operating mode 3 (position)", address::OPERATING_MODE, POSITION_MODE),
            ("return delay time 0", address::RETURN_DELAY_TIME, 0),
        ];
        for (what, at, value) in writes {
            request.send(what, |out| encode_write(id, at, &[value], out), 0)?;
        }
        let max = request.send(
            "Read of max position limit",
            |out| encode_read(id, address::MAX_POSITION_LIMIT, 4, out),
            4,
        )?;
        let min = request.send(
            "Read of min position limit",
            |out| encode_read(id, address::MIN_POSITION_LIMIT, 4, out),
            4,
        )?;
        request.send("torque on", |out| encode_write(id, address::TORQUE_ENABLE, &[1], out), 0)?;
        Ok((i32::from_le_bytes(min), i32::from_le_bytes(max)))
    }
}

/// One set-up request to one servo.
struct Request<'a> {
    config: &'a DynamixelConfig,
    bus: &'a mut Bus,
    joint: usize,
    id: u8,
}

impl Request<'_> {
    /// Encode with `encode`, send, and take the status's `data_len` bytes (≤ 4).
    fn send(
        &mut self,
        what: &'static str,
        encode: impl FnOnce(&mut [u8]) -> Result<usize, DynamixelError>,
        data_len: usize,
    ) -> Result<[u8; 4], DynamixelOpenError> {
        let (id, joint) = (self.id, self.joint);
        let refused = |error| DynamixelOpenError::Refused { id, joint, what, error };
        let len = encode(&mut self.bus.tx).map_err(refused)?;
        let timeout_ns = seconds_to_ns(self.config.request_timeout_s);
        for attempt in 1..=SETUP_ATTEMPTS {
            let deadline_ns = monotonic_now_ns().saturating_add(timeout_ns);
            match self.bus.transact(len, &[id], data_len, deadline_ns) {
                Ok(()) => return Ok(self.bus.data[0]),
                Err(BusFault::Reply(error)) => return Err(refused(error)),
                Err(BusFault::Timeout | BusFault::Write) if attempt < SETUP_ATTEMPTS => continue,
                Err(BusFault::Timeout | BusFault::Write) => break,
            }
        }
        Err(DynamixelOpenError::NoAnswer {
            id,
            joint,
            what,
            timeout_ms: timeout_ns / 1_000_000,
            baud: self.config.baud,
        })
    }
}
