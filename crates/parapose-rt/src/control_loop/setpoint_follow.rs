//! Following a streamed setpoint (issue 17, docs/cooperation.md): every new target is checked
//! before use, taken at the tick's time, and followed through an on-line jerk-limited filter.
//!
//! **Checks** ([`SetpointFollower::offer`]), on every sample the stream's receiver published: the
//! pose's IK on the model robot (every leg reachable and within its joint limits), and the joint
//! speed it asks for — the joint angles' change since the previous accepted target over the
//! sender's time between them, and, when the sender gave a velocity, `(IK(p + v·δ) − IK(p)) / δ`
//! with `δ` = 1 ms — against `max_joint_speed_rad_s`. A refused target is counted
//! ([`FollowCounts`]) and never used: the follower keeps the last accepted one.
//!
//! **The target at the tick** ([`SetpointFollower::step`]): the last accepted pose at its time on
//! the loop's clock (the receiver maps the sender's clock, `docs/cooperation.md`), extrapolated
//! with its velocity (given, or the difference of the last two accepted targets) to the tick's
//! time, by at most `horizon_s` (a pose extrapolated out of reach is not extrapolated). Older than
//! `stale_after_s`: **hold** — the last pose, velocity zero, so the filter brings the platform to
//! rest on it. Older than `lost_after_s` (or nothing accepted for that long since the start):
//! the stop ([`FollowStop`]: the stream lost, or every target since refused).
//!
//! **Relative targets**: with [`FollowLimits::relative_pose`] the streamed pose is the tool body's
//! `T_H` and every check above is made on the target `T_H · T_rel`
//! ([`relative_target`](super::relative_target)).
//!
//! **The filter**: Ruckig's on-line jerk-limited trajectory generation (the `rsruckig` port,
//! pure Rust, fixed six degrees of freedom on the stack) from the filter's own state to the target
//! pose and velocity, each pose component independently within its velocity, acceleration and jerk
//! limits; its next state is the tick's setpoint. The target changes every tick, so the filter
//! recomputes its time-optimal profile every tick (`Synchronization::None`: each component its
//! own, which cannot fail to synchronise).

#![cfg_attr(not(test), deny(clippy::unwrap_used, clippy::expect_used, clippy::panic))]

use crate::control_loop::relative_target::{relative_target, RelativeReport};
use crate::drivers::setpoint_stream::{SetpointSource, StreamTarget};
use crate::safety::stop::{StopCode, StopReason};
use parapose_core::legs::ParallelRobot;
use parapose_core::{Pose, LEG_COUNT};
use rsruckig::prelude::{
    ControlInterface, IgnoreErrorHandler, InputParameter, OutputParameter, Ruckig, RuckigResult,
    Synchronization,
};

/// The step of the given velocity's joint-speed check, s.
const VELOCITY_CHECK_S: f64 = 1e-3;

/// How a stream is followed: the run file's `[setpoint]` limits, SI.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FollowLimits {
    /// Largest speed of each pose component, m/s (x, y, z) and rad/s (α, β, γ), `> 0`.
    pub max_velocity: [f64; 6],
    /// Largest acceleration of each, m/s² and rad/s², `> 0`.
    pub max_acceleration: [f64; 6],
    /// Largest jerk of each, m/s³ and rad/s³, `> 0`.
    pub max_jerk: [f64; 6],
    /// Largest joint speed a target may ask for, rad/s, `> 0`.
    pub max_joint_speed_rad_s: f64,
    /// Longest extrapolation of a target to the tick's time, s, `>= 0`.
    pub horizon_s: f64,
    /// Hold the last target when it is older than this, s, `> 0`.
    pub stale_after_s: f64,
    /// Stop when no target was accepted for this long, s, `> stale_after_s`.
    pub lost_after_s: f64,
    /// The streamed pose is the tool's `T_H` and the target `T_H · T_rel` with this `T_rel`, m and
    /// rad (finite; [`relative_target`](super::relative_target)); None: the streamed pose is the target.
    pub relative_pose: Option<[f64; 6]>,
}

impl Default for FollowLimits {
    /// 50 mm/s and 0.5 rad/s, 0.5 m/s² and 5 rad/s², 10 m/s³ and 100 rad/s³; joints 3 rad/s; a
    /// 50 ms horizon; hold after 100 ms, stop after 500 ms; absolute targets.
    fn default() -> Self {
        Self {
            max_velocity: [0.05, 0.05, 0.05, 0.5, 0.5, 0.5],
            max_acceleration: [0.5, 0.5, 0.5, 5.0, 5.0, 5.0],
            max_jerk: [10.0, 10.0, 10.0, 100.0, 100.0, 100.0],
            max_joint_speed_rad_s: 3.0,
            horizon_s: 0.05,
            stale_after_s: 0.1,
            lost_after_s: 0.5,
            relative_pose: None,
        }
    }
}

impl FollowLimits {
    /// The first setting out of range: `(name, value, what it must be)`.
    pub fn invalid(&self) -> Option<(&'static str, f64, &'static str)> {
        let positive = |v: f64| v.is_finite() && v > 0.0;
        let sets = [
            ("max_velocity", &self.max_velocity),
            ("max_acceleration", &self.max_acceleration),
            ("max_jerk", &self.max_jerk),
        ];
        for (name, values) in sets {
            if let Some(v) = values.iter().copied().find(|v| !positive(*v)) {
                return Some((name, v, "finite and > 0 for every pose component"));
            }
        }
        if !positive(self.max_joint_speed_rad_s) {
            return Some(("max_joint_speed_rad_s", self.max_joint_speed_rad_s, "finite and > 0"));
        }
        if !(self.horizon_s.is_finite() && self.horizon_s >= 0.0) {
            return Some(("horizon_s", self.horizon_s, "finite and >= 0"));
        }
        if !positive(self.stale_after_s) {
            return Some(("stale_after_s", self.stale_after_s, "finite and > 0"));
        }
        if !(self.lost_after_s.is_finite() && self.lost_after_s > self.stale_after_s) {
            return Some(("lost_after_s", self.lost_after_s, "finite and > stale_after_s"));
        }
        let not_finite = self.relative_pose.and_then(|pose| pose.into_iter().find(|v| !v.is_finite()));
        not_finite.map(|v| ("relative_pose", v, "finite in every component"))
    }
}

/// Why a target was refused.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum TargetRefusal {
    /// A leg cannot reach the pose, or only beyond its joint limits (the leg, 0-based).
    Unreachable {
        /// The leg, 0-based.
        leg: usize,
    },
    /// The target asks a joint to move faster than `max_joint_speed_rad_s`.
    TooFast {
        /// The joint, 0-based.
        joint: usize,
        /// The joint speed asked, rad/s.
        speed_rad_s: f64,
    },
}

/// Why the follower stops the run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum FollowStop {
    /// No target arrived for longer than `lost_after_s`.
    Lost {
        /// The last accepted target's age (or the time since the start), s.
        age_s: f64,
    },
    /// Targets kept arriving but every one since the last accepted for longer than `lost_after_s`
    /// was refused (the last refusal).
    Refused(TargetRefusal),
    /// The filter failed (its result code); not expected with valid limits.
    Filter(i32),
}

/// What the follower did, counted.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct FollowCounts {
    /// Targets accepted.
    pub accepted: u64,
    /// Targets refused as unreachable or beyond the joint limits.
    pub unreachable: u64,
    /// Targets refused as too fast for the joints.
    pub too_fast: u64,
    /// Ticks that held the last target (the stream stale).
    pub held_ticks: u64,
    /// Ticks whose target was extrapolated to the tick's time.
    pub extrapolated_ticks: u64,
}

/// Whether the tick followed the stream or held.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FollowMode {
    /// The target extrapolated to the tick.
    Following,
    /// The stream is stale (or has not started): the last target, at rest.
    Holding,
}

#[derive(Clone, Copy, Debug)]
struct Accepted {
    target: StreamTarget,
    angles_rad: [f64; LEG_COUNT],
    /// The velocity used to extrapolate: given, or differenced from the previous target.
    velocity: [f64; 6],
}

/// The stream's follower of one run: fixed state, no allocation after [`SetpointFollower::new`].
pub struct SetpointFollower {
    limits: FollowLimits,
    filter: Ruckig<6, IgnoreErrorHandler>,
    input: InputParameter<6>,
    output: OutputParameter<6>,
    start_pose: [f64; 6],
    start_ns: u64,
    last: Option<Accepted>,
    last_refusal: Option<TargetRefusal>,
    last_offered: u64,
    counts: FollowCounts,
    /// The last accepted target's tool pose `T_H` (a relative run), m and rad.
    last_tool_pose: Option<[f64; 6]>,
}

impl SetpointFollower {
    /// A follower at rest on `start_pose` (m, rad), stepped every `period_s`, from `start_ns`.
    pub fn new(limits: FollowLimits, period_s: f64, start_pose: [f64; 6], start_ns: u64) -> Self {
        let mut input = InputParameter::new(None);
        input.control_interface = ControlInterface::Position;
        input.synchronization = Synchronization::None;
        for (axis, &start) in start_pose.iter().enumerate() {
            input.current_position[axis] = start;
            input.current_velocity[axis] = 0.0;
            input.current_acceleration[axis] = 0.0;
            input.target_position[axis] = start;
            input.target_velocity[axis] = 0.0;
            input.target_acceleration[axis] = 0.0;
            input.max_velocity[axis] = limits.max_velocity[axis];
            input.max_acceleration[axis] = limits.max_acceleration[axis];
            input.max_jerk[axis] = limits.max_jerk[axis];
        }
        Self {
            limits,
            filter: Ruckig::new(None, period_s),
            input,
            output: OutputParameter::new(None),
            start_pose,
            start_ns,
            last: None,
            last_refusal: None,
            last_offered: 0,
            counts: FollowCounts::default(),
            last_tool_pose: None,
        }
    }

    /// Restart the clock of "nothing accepted yet" (the loop's first deadline).
    pub fn set_start(&mut self, start_ns: u64) {
        self.start_ns = start_ns;
    }

    /// Checks a published target (a sequence already offered is ignored: `Ok`); an accepted one
    /// becomes the target. With a `relative_pose` the published pose is the tool's `T_H` and the
    /// target checked is `T_H · T_rel`.
    pub fn offer(&mut self, model: &ParallelRobot, target: &StreamTarget) -> Result<(), TargetRefusal> {
        if target.sequence <= self.last_offered {
            return Ok(());
        }
        self.last_offered = target.sequence;
        let composed = self.limits.relative_pose.map(|relative| relative_target(target, &relative));
        let checked = self.check(model, composed.as_ref().unwrap_or(target));
        match checked {
            Ok(accepted) => {
                self.counts.accepted += 1;
                self.last_tool_pose = composed.map(|_| target.pose);
                self.last = Some(accepted);
                self.last_refusal = None;
            }
            Err(refusal) => {
                match refusal {
                    TargetRefusal::Unreachable { .. } => self.counts.unreachable += 1,
                    TargetRefusal::TooFast { .. } => self.counts.too_fast += 1,
                }
                self.last_refusal = Some(refusal);
            }
        }
        checked.map(|_| ())
    }

    fn check(&self, model: &ParallelRobot, target: &StreamTarget) -> Result<Accepted, TargetRefusal> {
        let angles_rad = reachable_angles(model, &target.pose)?;
        let max_speed = self.limits.max_joint_speed_rad_s;
        let mut velocity = [0.0; 6];
        if let Some(previous) = &self.last {
            let dt_s = target.time_ns.saturating_sub(previous.target.time_ns) as f64 * 1e-9;
            if dt_s > 0.0 {
                check_joint_speed(&previous.angles_rad, &angles_rad, dt_s, max_speed)?;
                velocity = std::array::from_fn(|i| (target.pose[i] - previous.target.pose[i]) / dt_s);
            }
        }
        if let Some(given) = target.velocity {
            let ahead: [f64; 6] = std::array::from_fn(|i| target.pose[i] + given[i] * VELOCITY_CHECK_S);
            let ahead_angles = reachable_angles(model, &ahead)?;
            check_joint_speed(&angles_rad, &ahead_angles, VELOCITY_CHECK_S, max_speed)?;
            velocity = given;
        }
        Ok(Accepted { target: *target, angles_rad, velocity })
    }

    /// The setpoint of the tick at `now_ns`: the filter's next pose toward the target, m and rad.
    pub fn step(&mut self, model: &ParallelRobot, now_ns: u64) -> Result<([f64; 6], FollowMode), FollowStop> {
        let since_ns = self.last.map_or(self.start_ns, |a| a.target.time_ns);
        let age_s = now_ns.saturating_sub(since_ns) as f64 * 1e-9;
        if age_s > self.limits.lost_after_s {
            return Err(match self.last_refusal {
                Some(refusal) => FollowStop::Refused(refusal),
                None => FollowStop::Lost { age_s },
            });
        }
        let (pose, velocity, mode) = match &self.last {
            Some(accepted) if age_s <= self.limits.stale_after_s => {
                let ahead_s = age_s.min(self.limits.horizon_s);
                let v = accepted.velocity;
                let ahead: [f64; 6] = std::array::from_fn(|i| accepted.target.pose[i] + v[i] * ahead_s);
                if ahead_s > 0.0 && reachable_angles(model, &ahead).is_ok() {
                    self.counts.extrapolated_ticks += 1;
                    (ahead, v, FollowMode::Following)
                } else {
                    (accepted.target.pose, v, FollowMode::Following)
                }
            }
            Some(accepted) => (accepted.target.pose, [0.0; 6], FollowMode::Holding),
            None => (self.start_pose, [0.0; 6], FollowMode::Holding),
        };
        if mode == FollowMode::Holding {
            self.counts.held_ticks += 1;
        }
        for (axis, (&position, &speed)) in pose.iter().zip(&velocity).enumerate() {
            let limit = self.limits.max_velocity[axis];
            self.input.target_position[axis] = position;
            self.input.target_velocity[axis] = speed.clamp(-limit, limit);
        }
        let result = self.filter.update(&self.input, &mut self.output);
        match result {
            Ok(RuckigResult::Working | RuckigResult::Finished) => {}
            Ok(other) => return Err(FollowStop::Filter(other as i32)),
            Err(_) => return Err(FollowStop::Filter(RuckigResult::Error as i32)),
        }
        self.output.pass_to_input(&mut self.input);
        Ok((std::array::from_fn(|i| self.output.new_position[i]), mode))
    }

    /// The filter's state: velocity (m/s, rad/s) and acceleration (m/s², rad/s²) of its setpoint.
    pub fn motion(&self) -> ([f64; 6], [f64; 6]) {
        let velocity = std::array::from_fn(|i| self.output.new_velocity[i]);
        let acceleration = std::array::from_fn(|i| self.output.new_acceleration[i]);
        (velocity, acceleration)
    }

    /// What the follower counted.
    pub fn counts(&self) -> FollowCounts {
        self.counts
    }

    /// A relative run's `T_rel`, last tool pose and its target; None for absolute targets.
    pub fn relative_report(&self) -> Option<RelativeReport> {
        self.limits.relative_pose.map(|relative_pose| RelativeReport {
            relative_pose,
            tool_pose: self.last_tool_pose,
            target_pose: self.last.map(|a| a.target.pose),
        })
    }
}

/// The first joint that moves from `from` to `to` (rad) in `dt_s` faster than `max_rad_s`.
fn check_joint_speed(
    from: &[f64; LEG_COUNT],
    to: &[f64; LEG_COUNT],
    dt_s: f64,
    max_rad_s: f64,
) -> Result<(), TargetRefusal> {
    let speeds = from.iter().zip(to).map(|(a, b)| (b - a).abs() / dt_s);
    match speeds.enumerate().find(|(_, speed)| *speed > max_rad_s) {
        Some((joint, speed_rad_s)) => Err(TargetRefusal::TooFast { joint, speed_rad_s }),
        None => Ok(()),
    }
}

/// The joint angles of `pose`, rad, or the first leg that cannot reach it within its limits.
fn reachable_angles(model: &ParallelRobot, pose: &[f64; 6]) -> Result<[f64; LEG_COUNT], TargetRefusal> {
    let solution = model.inverse_kinematics(&Pose::from_array(*pose));
    match solution.first_not_ok() {
        Some(leg) => Err(TargetRefusal::Unreachable { leg }),
        None => Ok(solution.joints),
    }
}

/// A setpoint stream to follow and how ([`RunOptions::stream`](crate::RunOptions::stream)).
#[derive(Debug)]
pub struct StreamedSetpoints {
    /// The stream's slots.
    pub source: SetpointSource,
    /// The filter's limits, the checks' and the hold's.
    pub limits: FollowLimits,
}

/// The tick's side of a streamed run: the stream's slots and the follower.
pub(super) struct StreamFollow {
    source: SetpointSource,
    follower: SetpointFollower,
}

impl StreamFollow {
    /// Following `stream` from `start_pose` (m, rad) every `period_s`.
    pub(super) fn new(stream: StreamedSetpoints, period_s: f64, start_pose: [f64; 6]) -> Self {
        Self {
            source: stream.source,
            follower: SetpointFollower::new(stream.limits, period_s, start_pose, 0),
        }
    }

    /// The loop's first deadline, ns.
    pub(super) fn set_start(&mut self, start_ns: u64) {
        self.follower.set_start(start_ns);
    }

    /// The tick's setpoint (m, rad) and its IK (rad): the latest target offered, the filter
    /// stepped at `now_ns`; the follower's stop, or an unreachable filtered pose, as the stop.
    pub(super) fn setpoint(
        &mut self,
        model: &ParallelRobot,
        now_ns: u64,
        here: StopReason,
    ) -> Result<([f64; 6], [f64; LEG_COUNT]), StopReason> {
        if let Some(target) = self.source.latest() {
            // A refusal is counted and the target not used; the stop comes from `step`.
            let _ = self.follower.offer(model, &target);
        }
        let (pose, _) = self.follower.step(model, now_ns).map_err(|stop| match stop {
            FollowStop::Lost { age_s } => {
                StopReason { code: StopCode::SetpointStreamLost, ..here }.with_value(age_s)
            }
            FollowStop::Refused(TargetRefusal::Unreachable { leg }) => {
                StopReason { code: StopCode::SetpointRefused, ..here }.at(leg, f64::NAN)
            }
            FollowStop::Refused(TargetRefusal::TooFast { joint, speed_rad_s }) => {
                StopReason { code: StopCode::SetpointRefused, ..here }.at(joint, speed_rad_s)
            }
            FollowStop::Filter(code) => {
                StopReason { code: StopCode::NonFinite, ..here }.with_value(f64::from(code))
            }
        })?;
        let angles = reachable_angles(model, &pose).map_err(|refusal| match refusal {
            TargetRefusal::Unreachable { leg } | TargetRefusal::TooFast { joint: leg, .. } => {
                StopReason { code: StopCode::TargetUnreachable, ..here }.at(leg, f64::NAN)
            }
        })?;
        Ok((pose, angles))
    }

    /// What the follower counted.
    pub(super) fn counts(&self) -> FollowCounts {
        self.follower.counts()
    }

    /// A relative run's poses ([`SetpointFollower::relative_report`]).
    pub(super) fn relative_report(&self) -> Option<RelativeReport> {
        self.follower.relative_report()
    }
}
