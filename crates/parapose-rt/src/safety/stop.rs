//! Why a run stopped: a stable numeric code, a stable snake-case name and a message.

#![cfg_attr(not(test), deny(clippy::unwrap_used, clippy::expect_used, clippy::panic))]

use strum::VariantArray;

/// How a run ended. The numbers are stable (logs, the FFI, exit statuses): never renumber, only
/// add. `0` is the one normal end; everything else is a controlled stop after a fault or request.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, strum::IntoStaticStr, strum::VariantArray)]
#[strum(serialize_all = "snake_case")]
#[repr(u16)]
pub enum StopCode {
    /// The trajectory ran to its last sample.
    Finished = 0,
    /// A stop was requested (the stop flag, e.g. Ctrl-C).
    StopRequested = 1,
    /// A non-finite value in a loop signal (estimate, controller output, joint setpoint, actuator
    /// state).
    NonFinite = 10,
    /// The tracker delivered a sample with a non-finite field.
    TrackerNonFinite = 11,
    /// A joint setpoint or a measured joint angle beyond the joint limits plus the margin.
    JointLimit = 12,
    /// The tracking error `|pose_setpoint − pose_estimate|` above its bound.
    TrackingError = 13,
    /// No fresh tracker sample for longer than the stop timeout (after degrading to angle-only
    /// feedback).
    TrackerStale = 14,
    /// The actuators did not reply within the exchange timeout.
    ActuatorMissedReply = 15,
    /// The actuator driver reported a fault other than a timeout (disconnected, malformed reply,
    /// a flag set by the actuators).
    ActuatorFault = 16,
    /// The controller refused its update.
    ControllerFault = 17,
    /// The estimator's forward kinematics found no verified pose for the measured angles.
    FkFailed = 18,
    /// The estimate is outside the model robot's reach (its IK fails).
    EstimateUnreachable = 19,
    /// The cascade's target `setpoint − b̂` is outside the model robot's reach (its IK fails).
    TargetUnreachable = 20,
    /// The tracker repeated one pose while the platform moved (frozen), and no fresh sample came
    /// within the stop timeout (after angle-only feedback).
    TrackerFrozen = 21,
    /// A termination signal (SIGTERM, SIGHUP) asked for the stop: `kill PID`, systemd, a closed
    /// terminal or a dropped SSH session.
    TerminationSignal = 22,
    /// Writing the run log failed (disk full, quota, I/O error); the message names the OS error.
    LogWriteFailed = 23,
    /// A joint setpoint moved faster than the joint setpoint rate limit.
    JointSetpointRate = 24,
    /// The joint setpoints oscillated: the energy of their high-frequency content over a short
    /// window exceeded its bound.
    JointOscillation = 25,
    /// A streamed setpoint run received no setpoint for longer than `lost_after_s` (after
    /// holding the last one).
    SetpointStreamLost = 30,
    /// A streamed setpoint run refused every setpoint it received for longer than `lost_after_s`
    /// (unreachable, beyond the joint limits or too fast), after holding the last good one.
    SetpointRefused = 31,
    /// The run ended without a stop reason reaching the logger (the loop thread died).
    Aborted = 99,
}

impl StopCode {
    /// The stable number.
    pub fn number(self) -> u16 {
        self as u16
    }

    /// Stable snake-case name.
    pub fn name(self) -> &'static str {
        self.into()
    }

    /// What happened and what to check, one sentence.
    pub fn message(self) -> &'static str {
        match self {
            StopCode::Finished => "the trajectory ran to its end",
            StopCode::StopRequested => "a stop was requested (stop flag or Ctrl-C); the robot was stopped in a controlled way",
            StopCode::NonFinite => "a loop signal became NaN or infinite; check the controller gains and the actuator driver",
            StopCode::TrackerNonFinite => "the tracker delivered a NaN or infinite field; check the tracker driver and its decoder",
            StopCode::JointLimit => "a joint setpoint or measured angle went beyond the joint limits plus the margin; check the trajectory, the controller and the robot file's limits",
            StopCode::TrackingError => "the tracking error exceeded its bound; check the controller, the estimator and the tracker's frame",
            StopCode::TrackerStale => "no fresh tracker sample within the stop timeout; check that the tracker is running and connected",
            StopCode::ActuatorMissedReply => "the actuators did not reply within the exchange timeout; check the robot (or its emulator) and the link",
            StopCode::ActuatorFault => "the actuator driver reported a fault; see the detail",
            StopCode::ControllerFault => "the controller refused its update; check its configuration",
            StopCode::FkFailed => "forward kinematics found no pose for the measured angles; check the actuator readings and the robot file",
            StopCode::EstimateUnreachable => "the pose estimate is outside the robot's reach; check the tracker's frame and calibration",
            StopCode::TargetUnreachable => "the setpoint corrected by the tracker's offset is outside the robot's reach; check the trajectory's margin to the workspace edge and the tracker's frame",
            StopCode::TrackerFrozen => "the tracker repeated one pose while the platform moved, and no fresh sample came within the stop timeout; check the tracker program and any bridge between it and this computer",
            StopCode::TerminationSignal => "a termination signal (SIGTERM or SIGHUP: kill, systemd, a closed terminal or SSH session) asked for a stop; the robot was stopped in a controlled way",
            StopCode::LogWriteFailed => "writing the run log failed (see the OS error in the detail); free disk space or choose another output folder, the robot was stopped in a controlled way",
            StopCode::JointSetpointRate => "a joint setpoint moved faster than the setpoint rate limit; check the controller gains, the sensors and the tracker, or set [safety] max_setpoint_rate_deg_s (check_setpoint_rate = false: off)",
            StopCode::JointOscillation => "the joint setpoints oscillated (high-frequency energy over its bound); check the controller gains and the tracker, or set [safety] max_setpoint_oscillation_deg (check_setpoint_oscillation = false: off)",
            StopCode::SetpointStreamLost => "no streamed setpoint within [setpoint] lost_after_ms (after holding the last one); check that the sender is running, its address and port, and the stream's clock (docs/cooperation.md)",
            StopCode::SetpointRefused => "every streamed setpoint within [setpoint] lost_after_ms was refused (out of reach, beyond the joint limits or too fast); check the sender's frame and its speeds",
            StopCode::Aborted => "the runtime ended without a stop reason (the loop thread died); the log ends here",
        }
    }

    /// The code of a stable number, `None` when unknown.
    pub fn from_number(number: u16) -> Option<StopCode> {
        StopCode::VARIANTS.iter().copied().find(|code| code.number() == number)
    }
}

impl std::fmt::Display for StopCode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// A stop with its circumstances. Fixed size and `Copy`: it is made inside the tick.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StopReason {
    /// Why.
    pub code: StopCode,
    /// The tick at which it was detected (0-based).
    pub tick: u64,
    /// Trajectory time of that tick, s.
    pub time_s: f64,
    /// The joint (0-based) or pose axis (0 = x … 5 = gamma) concerned, when there is one.
    pub index: Option<u8>,
    /// The offending value (rad, m, s, …, as the code says), NaN when there is none.
    pub value: f64,
}

impl StopReason {
    /// A stop with no index and no value.
    pub fn new(code: StopCode, tick: u64, time_s: f64) -> Self {
        Self { code, tick, time_s, index: None, value: f64::NAN }
    }

    /// The same stop naming the joint or axis `index` and the offending `value`.
    pub fn at(self, index: usize, value: f64) -> Self {
        Self { index: u8::try_from(index).ok(), value, ..self }
    }

    /// The same stop with the offending `value` and no index.
    pub fn with_value(self, value: f64) -> Self {
        Self { value, ..self }
    }
}

impl std::fmt::Display for StopReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} ({}) at tick {} (t = {:.3} s)",
            self.code.name(),
            self.code.number(),
            self.tick,
            self.time_s
        )?;
        if let Some(index) = self.index {
            write!(f, ", index {index}")?;
        }
        if !self.value.is_nan() {
            write!(f, ", value {}", self.value)?;
        }
        write!(f, ": {}", self.code.message())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_and_names_are_unique_and_round_trip() {
        let mut numbers: Vec<u16> = StopCode::VARIANTS.iter().map(|c| c.number()).collect();
        numbers.sort_unstable();
        numbers.dedup();
        assert_eq!(numbers.len(), StopCode::VARIANTS.len());
        for &code in StopCode::VARIANTS {
            assert_eq!(StopCode::from_number(code.number()), Some(code));
            assert!(!code.message().is_empty());
        }
        let mut names: Vec<&str> = StopCode::VARIANTS.iter().map(|c| c.name()).collect();
        names.sort_unstable();
        names.dedup();
        assert_eq!(names.len(), StopCode::VARIANTS.len());
        assert_eq!(StopCode::from_number(2), None);
        assert_eq!(StopCode::ActuatorMissedReply.number(), 15);
        assert_eq!(StopCode::TargetUnreachable.number(), 20);
        assert_eq!(StopCode::TrackerFrozen.number(), 21);
        assert_eq!(StopCode::TerminationSignal.number(), 22);
        assert_eq!(StopCode::JointOscillation.number(), 25);
        assert_eq!(StopCode::SetpointStreamLost.number(), 30);
        assert_eq!(StopCode::SetpointRefused.number(), 31);
    }
}
