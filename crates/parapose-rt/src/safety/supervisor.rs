//! The safety supervisor: every check that can stop a run, and the guard at the output that no
//! command can pass unless it is finite and within limits.
//!
//! Checks, in the order the loop applies them each tick (each stop has a [`StopCode`]):
//! 1. stop flag → `stop_requested`;
//! 2. a tracker sample with a non-finite field → `tracker_non_finite`;
//! 3. tracker age above `tracker_degrade_after_s` → angle-only feedback (an event, not a stop),
//!    above `tracker_stop_after_s` → `tracker_stale`;
//! 4. measured angles non-finite → `non_finite`, beyond the limits + margin → `joint_limit`;
//! 5. estimate non-finite → `non_finite`; `|pose_setpoint − estimate|` above the bounds →
//!    `tracking_error`;
//! 6. joint setpoints non-finite → `non_finite`, beyond the limits + margin → `joint_limit`,
//!    else clamped into the limits;
//! 7. the motion of the guarded joint setpoints ([`SetpointMotion`], from the angles measured
//!    before the first tick): any joint's rate over the time since the previous tick above
//!    [`MotionLimits::setpoint_rate_rad_s`] → `joint_setpoint_rate`, its high-frequency content
//!    (RMS over a short window) above [`MotionLimits::oscillation_rad`] → `joint_oscillation`;
//! 8. output guard: voltages clamped to `±voltage_limit_v`, setpoints to the limits; a command
//!    with any non-finite value is never sent;
//! 9. after the exchange: `max_missed_replies` consecutive timeouts → `actuator_missed_reply`,
//!    another fault or the state's fault flag → `actuator_fault`.

#![cfg_attr(not(test), deny(clippy::unwrap_used, clippy::expect_used, clippy::panic))]

use parapose_core::legs::ParallelRobot;
use parapose_core::LEG_COUNT;

use crate::drivers::io::{ActuatorCommand, ActuatorState, CommandMode, IoFault, STATE_FLAG_FAULT};
use crate::safety::feedback::{FeedbackChange, FeedbackMode};
use crate::safety::motion::{MotionLimit, MotionLimits, SetpointMotion};
use crate::safety::stop::{StopCode, StopReason};

/// The supervisor's limits and the controlled stop's timing.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SafetyLimits {
    /// A joint setpoint or measured angle beyond the robot's joint limits by more than this stops
    /// the run, rad (`>= 0`); setpoints within the margin are clamped to the limits.
    pub joint_limit_margin_rad: f64,
    /// Tracking error bound on x, y, z, m (`> 0`).
    pub max_position_error_m: f64,
    /// Tracking error bound on α, β, γ, rad (`> 0`).
    pub max_angle_error_rad: f64,
    /// Tracker age after which feedback degrades to angle-only, s (`> 0`, may be infinite).
    pub tracker_degrade_after_s: f64,
    /// Tracker age after which the run stops, s (`>= tracker_degrade_after_s`, may be infinite).
    pub tracker_stop_after_s: f64,
    /// Consecutive missed replies that stop the run (`>= 1`; 2 = stop on the second tick without
    /// a reply).
    pub max_missed_replies: u32,
    /// Voltage-mode output limit, V (`> 0`).
    pub voltage_limit_v: f64,
    /// Controlled stop: hold the angles measured at the stop for this long, s (`>= 0`).
    pub hold_s: f64,
    /// Controlled stop, voltage mode: then ramp the voltages linearly to zero over this, s
    /// (`>= 0`).
    pub ramp_s: f64,
    /// Largest rate of any joint setpoint, rad/s, tick to tick over the time elapsed (a given
    /// value finite and `> 0`; derived: [`MotionLimits::derive`]).
    pub max_setpoint_rate_rad_s: MotionLimit,
    /// Largest oscillation of any joint setpoint, rad RMS of its content above
    /// `oscillation_cutoff_hz` over `oscillation_window_s` (a given value finite and `> 0`;
    /// derived: [`MotionLimits::derive`]).
    pub max_oscillation_rad: MotionLimit,
    /// The oscillation's high-pass cut-off, Hz (finite, `> 0`).
    pub oscillation_cutoff_hz: f64,
    /// The oscillation's mean-square window (time constant), s (finite, `> 0`).
    pub oscillation_window_s: f64,
}

impl Default for SafetyLimits {
    /// 0.05 rad margin, 20 mm and 0.2 rad error, tracker degrade after 0.2 s and stop after 1 s,
    /// stop on the second missed reply, ±10 V, hold 0.1 s, ramp 0.1 s; setpoint rate and
    /// oscillation limits derived from the trajectory, the oscillation above 10 Hz over 0.5 s.
    fn default() -> Self {
        Self {
            joint_limit_margin_rad: 0.05,
            max_position_error_m: 0.02,
            max_angle_error_rad: 0.2,
            tracker_degrade_after_s: 0.2,
            tracker_stop_after_s: 1.0,
            max_missed_replies: 2,
            voltage_limit_v: 10.0,
            hold_s: 0.1,
            ramp_s: 0.1,
            max_setpoint_rate_rad_s: MotionLimit::Derived,
            max_oscillation_rad: MotionLimit::Derived,
            oscillation_cutoff_hz: 10.0,
            oscillation_window_s: 0.5,
        }
    }
}

/// Why a [`SafetyLimits`] is invalid: the field and what it must be.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
#[error("safety limit `{field}` = {value} must be {expected}")]
pub struct SafetyLimitsError {
    /// The field.
    pub field: &'static str,
    /// Its value.
    pub value: f64,
    /// What it must be.
    pub expected: &'static str,
}

impl SafetyLimits {
    /// `Ok(self)` when every limit is in range.
    pub fn validate(self) -> Result<Self, SafetyLimitsError> {
        let check = |field, value: f64, expected, ok: bool| {
            if ok && !value.is_nan() {
                Ok(())
            } else {
                Err(SafetyLimitsError { field, value, expected })
            }
        };
        let finite_ge0 = |v: f64| v.is_finite() && v >= 0.0;
        let finite_gt0 = |v: f64| v.is_finite() && v > 0.0;
        check(
            "joint_limit_margin_rad",
            self.joint_limit_margin_rad,
            "finite and >= 0",
            finite_ge0(self.joint_limit_margin_rad),
        )?;
        check(
            "max_position_error_m",
            self.max_position_error_m,
            "finite and > 0",
            finite_gt0(self.max_position_error_m),
        )?;
        check(
            "max_angle_error_rad",
            self.max_angle_error_rad,
            "finite and > 0",
            finite_gt0(self.max_angle_error_rad),
        )?;
        check(
            "tracker_degrade_after_s",
            self.tracker_degrade_after_s,
            "> 0 (may be infinite)",
            self.tracker_degrade_after_s > 0.0,
        )?;
        check(
            "tracker_stop_after_s",
            self.tracker_stop_after_s,
            ">= tracker_degrade_after_s (may be infinite)",
            self.tracker_stop_after_s >= self.tracker_degrade_after_s,
        )?;
        check(
            "max_missed_replies",
            f64::from(self.max_missed_replies),
            ">= 1",
            self.max_missed_replies >= 1,
        )?;
        check("voltage_limit_v", self.voltage_limit_v, "finite and > 0", finite_gt0(self.voltage_limit_v))?;
        check("hold_s", self.hold_s, "finite and >= 0", finite_ge0(self.hold_s))?;
        check("ramp_s", self.ramp_s, "finite and >= 0", finite_ge0(self.ramp_s))?;
        for (field, limit) in [
            ("max_setpoint_rate_rad_s", self.max_setpoint_rate_rad_s),
            ("max_oscillation_rad", self.max_oscillation_rad),
        ] {
            let value = match limit {
                MotionLimit::Limit(value) => value,
                MotionLimit::Derived | MotionLimit::Off => 1.0,
            };
            check(field, value, "finite and > 0 (or derived, or off)", limit.is_valid())?;
        }
        check(
            "oscillation_cutoff_hz",
            self.oscillation_cutoff_hz,
            "finite and > 0",
            finite_gt0(self.oscillation_cutoff_hz),
        )?;
        check(
            "oscillation_window_s",
            self.oscillation_window_s,
            "finite and > 0",
            finite_gt0(self.oscillation_window_s),
        )?;
        Ok(self)
    }
}

/// Joint setpoints clamped into the limits (rad), and the first joint that was clamped with its
/// value before clamping.
pub type GuardedSetpoints = ([f64; LEG_COUNT], Option<(usize, f64)>);

/// The supervisor's state during a run.
#[derive(Clone, Debug)]
pub struct Supervisor {
    limits: SafetyLimits,
    motion_limits: MotionLimits,
    motion: SetpointMotion,
    joint_limits_rad: [[f64; 2]; LEG_COUNT],
    missed_replies: u32,
    feedback: FeedbackMode,
}

impl Supervisor {
    /// A supervisor of validated `limits` for `model`'s joint limits, with the motion limits in
    /// force `motion_limits`, starting in fused feedback with the joints at rest at `angles_rad`.
    pub fn new(
        limits: SafetyLimits,
        motion_limits: MotionLimits,
        model: &ParallelRobot,
        angles_rad: &[f64; LEG_COUNT],
    ) -> Self {
        let mut motion = SetpointMotion::new(limits.oscillation_cutoff_hz, limits.oscillation_window_s);
        motion.start(angles_rad);
        Self {
            limits,
            motion_limits,
            motion,
            joint_limits_rad: model.joint_limits(),
            missed_replies: 0,
            feedback: FeedbackMode::Fused,
        }
    }

    /// The limits.
    pub fn limits(&self) -> &SafetyLimits {
        &self.limits
    }

    /// The motion limits in force.
    pub fn motion_limits(&self) -> &MotionLimits {
        &self.motion_limits
    }

    /// The joint setpoints' motion so far (rates, oscillation, their peaks).
    pub fn motion(&self) -> &SetpointMotion {
        &self.motion
    }

    /// The joint limits `[min, max]`, rad.
    pub fn joint_limits_rad(&self) -> &[[f64; 2]; LEG_COUNT] {
        &self.joint_limits_rad
    }

    /// The feedback in force.
    pub fn feedback(&self) -> FeedbackMode {
        self.feedback
    }

    /// Check 2: a tracker pose with a non-finite field stops.
    pub fn check_tracker_pose(&self, pose: &[f64; 6], stop: StopReason) -> Result<(), StopReason> {
        match pose.iter().position(|v| !v.is_finite()) {
            None => Ok(()),
            Some(axis) => Err(StopReason { code: StopCode::TrackerNonFinite, ..stop }.at(axis, pose[axis])),
        }
    }

    /// Check 3: the feedback for a tracker sample `age_s` old (infinite before the first).
    pub fn check_tracker_age(&mut self, age_s: f64, stop: StopReason) -> Result<FeedbackChange, StopReason> {
        if age_s > self.limits.tracker_stop_after_s {
            return Err(StopReason { code: StopCode::TrackerStale, ..stop }.with_value(age_s));
        }
        let degraded = age_s > self.limits.tracker_degrade_after_s;
        let change = match (self.feedback, degraded) {
            (FeedbackMode::Fused, true) => FeedbackChange::Degraded,
            (FeedbackMode::AngleOnly, false) => FeedbackChange::Recovered,
            _ => FeedbackChange::None,
        };
        self.feedback = if degraded { FeedbackMode::AngleOnly } else { FeedbackMode::Fused };
        Ok(change)
    }

    fn joint_beyond(&self, angles: &[f64; LEG_COUNT]) -> Option<usize> {
        let margin = self.limits.joint_limit_margin_rad;
        angles
            .iter()
            .zip(&self.joint_limits_rad)
            .position(|(a, [min, max])| *a < min - margin || *a > max + margin)
    }

    /// Check 4: measured angles finite and within limits + margin.
    pub fn check_angles(&self, angles: &[f64; LEG_COUNT], stop: StopReason) -> Result<(), StopReason> {
        if let Some(joint) = angles.iter().position(|v| !v.is_finite()) {
            return Err(StopReason { code: StopCode::NonFinite, ..stop }.at(joint, angles[joint]));
        }
        match self.joint_beyond(angles) {
            None => Ok(()),
            Some(joint) => Err(StopReason { code: StopCode::JointLimit, ..stop }.at(joint, angles[joint])),
        }
    }

    /// Check 5: the estimate is finite and within the tracking-error bounds of the setpoint.
    pub fn check_tracking(
        &self,
        setpoint: &[f64; 6],
        estimate: &[f64; 6],
        stop: StopReason,
    ) -> Result<(), StopReason> {
        if let Some(axis) = estimate.iter().position(|v| !v.is_finite()) {
            return Err(StopReason { code: StopCode::NonFinite, ..stop }.at(axis, estimate[axis]));
        }
        for axis in 0..6 {
            let error = setpoint[axis] - estimate[axis];
            let bound =
                if axis < 3 { self.limits.max_position_error_m } else { self.limits.max_angle_error_rad };
            if error.is_nan() || error.abs() > bound {
                return Err(StopReason { code: StopCode::TrackingError, ..stop }.at(axis, error));
            }
        }
        Ok(())
    }

    /// Check 6: joint setpoints finite and within limits + margin, then clamped into the limits.
    /// Returns the clamped setpoints and the first joint that was clamped, with its value.
    pub fn guard_setpoints(
        &self,
        setpoints: &[f64; LEG_COUNT],
        stop: StopReason,
    ) -> Result<GuardedSetpoints, StopReason> {
        if let Some(joint) = setpoints.iter().position(|v| !v.is_finite()) {
            return Err(StopReason { code: StopCode::NonFinite, ..stop }.at(joint, setpoints[joint]));
        }
        if let Some(joint) = self.joint_beyond(setpoints) {
            return Err(StopReason { code: StopCode::JointLimit, ..stop }.at(joint, setpoints[joint]));
        }
        let clamped = self.clamp_to_limits(setpoints);
        let first = (0..LEG_COUNT).find(|&j| clamped[j] != setpoints[j]).map(|j| (j, setpoints[j]));
        Ok((clamped, first))
    }

    /// Check 7: the guarded joint setpoints `dt_s` (`> 0`) after the previous ones (the first
    /// after the angles the supervisor started from): the first joint whose rate exceeds the
    /// limit stops with `joint_setpoint_rate` (value: its rate, rad/s), then the first whose
    /// oscillation exceeds the limit with `joint_oscillation` (value: its RMS, rad).
    pub fn check_motion(
        &mut self,
        setpoints: &[f64; LEG_COUNT],
        dt_s: f64,
        stop: StopReason,
    ) -> Result<(), StopReason> {
        self.motion.update(setpoints, dt_s);
        let limits = self.motion_limits;
        if let Some(joint) = self.motion.rate_rad_s().iter().position(|r| *r > limits.setpoint_rate_rad_s) {
            let rate = self.motion.rate_rad_s()[joint];
            return Err(StopReason { code: StopCode::JointSetpointRate, ..stop }.at(joint, rate));
        }
        match (0..LEG_COUNT).find(|&j| self.motion.oscillation_rad(j) > limits.oscillation_rad) {
            None => Ok(()),
            Some(joint) => {
                let rms = self.motion.oscillation_rad(joint);
                Err(StopReason { code: StopCode::JointOscillation, ..stop }.at(joint, rms))
            }
        }
    }

    /// `angles` clamped into the joint limits (finite inputs).
    pub fn clamp_to_limits(&self, angles: &[f64; LEG_COUNT]) -> [f64; LEG_COUNT] {
        std::array::from_fn(|j| angles[j].clamp(self.joint_limits_rad[j][0], self.joint_limits_rad[j][1]))
    }

    /// Check 8, the output guard: the command's values clamped into the mode's range; `None`
    /// (send nothing) when any value is not finite.
    pub fn guard_output(&self, command: &ActuatorCommand) -> Option<ActuatorCommand> {
        if !command.values.iter().all(|v| v.is_finite()) {
            return None;
        }
        let values = match command.mode {
            CommandMode::Setpoint => self.clamp_to_limits(&command.values),
            CommandMode::Voltage => {
                let limit = self.limits.voltage_limit_v;
                command.values.map(|v| v.clamp(-limit, limit))
            }
        };
        Some(ActuatorCommand { values, ..*command })
    }

    /// Check 9: the outcome of an exchange. `Ok(Some(state))` for a good reply, `Ok(None)` for a
    /// tolerated miss (fewer than `max_missed_replies` in a row), `Err` to stop.
    pub fn check_reply(
        &mut self,
        reply: Result<ActuatorState, IoFault>,
        stop: StopReason,
    ) -> Result<Option<ActuatorState>, StopReason> {
        match reply {
            Ok(state) if state.flags & STATE_FLAG_FAULT != 0 => {
                Err(StopReason { code: StopCode::ActuatorFault, ..stop }.with_value(f64::from(state.flags)))
            }
            Ok(state) => {
                self.missed_replies = 0;
                Ok(Some(state))
            }
            Err(IoFault::Timeout) => {
                self.missed_replies += 1;
                if self.missed_replies >= self.limits.max_missed_replies {
                    let code = StopCode::ActuatorMissedReply;
                    Err(StopReason { code, ..stop }.with_value(f64::from(self.missed_replies)))
                } else {
                    Ok(None)
                }
            }
            Err(fault) => {
                Err(StopReason { code: StopCode::ActuatorFault, ..stop }.with_value(fault as u8 as f64))
            }
        }
    }

    /// Consecutive missed replies so far.
    pub fn missed_replies(&self) -> u32 {
        self.missed_replies
    }
}

/// The controlled stop's command at each of its ticks.
///
/// Setpoint mode: hold `hold_angles` (the last valid measured angles, clamped into the limits)
/// for `hold + ramp` ticks; the actuators' servo keeps holding afterwards. Voltage mode: the
/// runtime's servo holds `hold_angles` for the hold ticks, then the voltage ramps linearly from
/// the last held voltage to zero over the ramp ticks, and the last command is zero volts.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ControlledStop {
    /// The angles held, rad.
    pub hold_angles_rad: [f64; LEG_COUNT],
    /// Ticks of hold.
    pub hold_ticks: u64,
    /// Ticks of ramp (voltage mode).
    pub ramp_ticks: u64,
}

impl ControlledStop {
    /// The stop of `limits` at period `period_s`, holding `hold_angles_rad`.
    pub fn new(limits: &SafetyLimits, period_s: f64, hold_angles_rad: [f64; LEG_COUNT]) -> Self {
        let ticks = |s: f64| (s / period_s).ceil().max(0.0) as u64;
        Self { hold_angles_rad, hold_ticks: ticks(limits.hold_s).max(1), ramp_ticks: ticks(limits.ramp_s) }
    }

    /// Ticks in all (the last is the final zero-voltage or hold command).
    pub fn total_ticks(&self) -> u64 {
        self.hold_ticks + self.ramp_ticks + 1
    }

    /// The ramp's factor at stop tick `i` (0-based): 1 during the hold, falling linearly to 0 at
    /// the last tick.
    pub fn ramp_factor(&self, i: u64) -> f64 {
        if i < self.hold_ticks {
            1.0
        } else {
            let into = (i - self.hold_ticks + 1) as f64;
            (1.0 - into / (self.ramp_ticks + 1) as f64).max(0.0)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use parapose_core::presets::thesis_spec;

    fn supervisor_with(motion: MotionLimits) -> Supervisor {
        let model = ParallelRobot::Rss(parapose_core::RobotModel::new(&thesis_spec()).unwrap());
        Supervisor::new(SafetyLimits::default().validate().unwrap(), motion, &model, &[0.0; LEG_COUNT])
    }

    fn supervisor() -> Supervisor {
        supervisor_with(MotionLimits { setpoint_rate_rad_s: 2.0, oscillation_rad: 0.01 })
    }

    fn here() -> StopReason {
        StopReason::new(StopCode::Finished, 7, 0.007)
    }

    #[test]
    fn setpoints_are_clamped_within_the_margin_and_stop_beyond_it() {
        let s = supervisor();
        let [min, max] = s.joint_limits_rad()[2];
        let mut sp = [0.0; LEG_COUNT];
        sp[2] = max + 0.01;
        let (clamped, first) = s.guard_setpoints(&sp, here()).unwrap();
        assert_eq!(clamped[2], max);
        assert_eq!(first, Some((2, max + 0.01)));
        sp[2] = min - 0.06;
        let stop = s.guard_setpoints(&sp, here()).unwrap_err();
        assert_eq!((stop.code, stop.index, stop.tick), (StopCode::JointLimit, Some(2), 7));
        sp[2] = f64::NAN;
        assert_eq!(s.guard_setpoints(&sp, here()).unwrap_err().code, StopCode::NonFinite);
        let command = ActuatorCommand {
            sequence: 1,
            mode: CommandMode::Voltage,
            values: [12.0, -30.0, 1.0, 0.0, 0.0, 0.0],
        };
        assert_eq!(s.guard_output(&command).unwrap().values[..3], [10.0, -10.0, 1.0]);
        let bad = ActuatorCommand { values: [f64::INFINITY; 6], ..command };
        assert_eq!(s.guard_output(&bad), None);
    }

    #[test]
    fn the_tracker_degrades_then_stops_and_recovers() {
        let mut s = supervisor();
        assert_eq!(s.check_tracker_age(0.01, here()).unwrap(), FeedbackChange::None);
        assert_eq!(s.check_tracker_age(0.3, here()).unwrap(), FeedbackChange::Degraded);
        assert_eq!(s.feedback(), FeedbackMode::AngleOnly);
        assert_eq!(s.check_tracker_age(0.5, here()).unwrap(), FeedbackChange::None);
        assert_eq!(s.check_tracker_age(0.01, here()).unwrap(), FeedbackChange::Recovered);
        assert_eq!(s.check_tracker_age(1.5, here()).unwrap_err().code, StopCode::TrackerStale);
        assert_eq!(s.check_tracker_age(f64::INFINITY, here()).unwrap_err().code, StopCode::TrackerStale);
    }

    #[test]
    fn the_second_missed_reply_stops() {
        let mut s = supervisor();
        let state = ActuatorState { sequence: 1, angles_rad: [0.0; 6], voltages_v: [0.0; 6], flags: 0 };
        assert!(s.check_reply(Ok(state), here()).unwrap().is_some());
        assert_eq!(s.check_reply(Err(IoFault::Timeout), here()).unwrap(), None);
        assert!(s.check_reply(Ok(state), here()).unwrap().is_some(), "a reply resets the count");
        assert_eq!(s.check_reply(Err(IoFault::Timeout), here()).unwrap(), None);
        assert_eq!(
            s.check_reply(Err(IoFault::Timeout), here()).unwrap_err().code,
            StopCode::ActuatorMissedReply
        );
        let flagged = ActuatorState { flags: STATE_FLAG_FAULT, ..state };
        assert_eq!(s.check_reply(Ok(flagged), here()).unwrap_err().code, StopCode::ActuatorFault);
        assert_eq!(s.check_reply(Err(IoFault::Malformed), here()).unwrap_err().code, StopCode::ActuatorFault);
    }

    #[test]
    fn tracking_and_limits_validation() {
        let s = supervisor();
        let sp = [0.0, 0.0, 0.12, 0.0, 0.0, 0.0];
        let mut est = sp;
        est[1] += 0.021;
        let stop = s.check_tracking(&sp, &est, here()).unwrap_err();
        assert_eq!((stop.code, stop.index), (StopCode::TrackingError, Some(1)));
        est[1] = f64::NAN;
        assert_eq!(s.check_tracking(&sp, &est, here()).unwrap_err().code, StopCode::NonFinite);
        let limits = SafetyLimits { tracker_stop_after_s: 0.1, ..SafetyLimits::default() };
        assert_eq!(limits.validate().unwrap_err().field, "tracker_stop_after_s");
        let limits = SafetyLimits { max_missed_replies: 0, ..SafetyLimits::default() };
        assert_eq!(limits.validate().unwrap_err().field, "max_missed_replies");
    }

    #[test]
    fn a_jump_stops_on_the_rate_and_a_swing_on_the_oscillation_naming_the_joint() {
        let mut s = supervisor();
        // 1 mrad a tick = 1 rad/s: within 2 rad/s; then a 3 mrad jump on joint 4.
        let mut sp = [0.0; LEG_COUNT];
        sp[4] = 1e-3;
        s.check_motion(&sp, 1e-3, here()).unwrap();
        // The same jump over a late wake's 2 ms is 1.5 rad/s: within the limit.
        sp[4] = 4e-3;
        s.check_motion(&sp, 2e-3, here()).unwrap();
        sp[4] = 7e-3;
        let stop = s.check_motion(&sp, 1e-3, here()).unwrap_err();
        assert_eq!((stop.code, stop.index), (StopCode::JointSetpointRate, Some(4)));
        assert!((stop.value - 3.0).abs() < 1e-9, "{stop}");
        // A swing at 100 Hz on joint 2 growing from 1.5 mrad: stopped once its RMS crosses
        // 0.01 rad, before its peak rate (2π · 100 Hz · amplitude) reaches the 20 rad/s limit.
        let mut s = supervisor_with(MotionLimits { setpoint_rate_rad_s: 20.0, oscillation_rad: 0.01 });
        let stop = (1..2000)
            .find_map(|k| {
                let t = k as f64 * 1e-3;
                sp = [0.0; LEG_COUNT];
                sp[2] = 1.5e-3 * (1.0 + 12.0 * t) * (std::f64::consts::TAU * 100.0 * t).sin();
                s.check_motion(&sp, 1e-3, here()).err()
            })
            .expect("the swing stops");
        assert_eq!((stop.code, stop.index), (StopCode::JointOscillation, Some(2)));
        assert!(stop.value > 0.01 && stop.value < 0.0101, "{stop}");
        let bad = SafetyLimits { max_oscillation_rad: MotionLimit::Limit(-1.0), ..SafetyLimits::default() };
        assert_eq!(bad.validate().unwrap_err().field, "max_oscillation_rad");
        let bad = SafetyLimits { oscillation_window_s: 0.0, ..SafetyLimits::default() };
        assert_eq!(bad.validate().unwrap_err().field, "oscillation_window_s");
    }

    #[test]
    fn the_stop_ramps_to_zero() {
        let limits = SafetyLimits { hold_s: 0.003, ramp_s: 0.004, ..SafetyLimits::default() };
        let stop = ControlledStop::new(&limits, 1e-3, [0.0; 6]);
        assert_eq!((stop.hold_ticks, stop.ramp_ticks, stop.total_ticks()), (3, 4, 8));
        let factors: Vec<f64> = (0..stop.total_ticks()).map(|i| stop.ramp_factor(i)).collect();
        assert_eq!(factors[..3], [1.0, 1.0, 1.0]);
        assert!(factors.windows(2).all(|w| w[1] <= w[0]));
        assert_eq!(*factors.last().unwrap(), 0.0);
    }
}
