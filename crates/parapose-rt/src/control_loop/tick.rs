//! The fixed-rate control loop (docs/design.md §9): one thread on absolute deadlines that, every tick,
//! reads the latest tracker sample and the actuator angles, estimates the pose, runs the core's
//! controller, supervises, commands the actuators and sends telemetry — without allocating,
//! blocking beyond the exchange timeout, or panicking.
//!
//! **Tick `k`** (due at `start + k · T`; `t_k = k · T` indexes the trajectory, so a skipped
//! deadline advances the trajectory and the controller's `dt` is the time since the previous
//! tick — or, with [`TrajectoryClock::Ticks`], `k` counts the ticks run and `dt = T`):
//!
//! 1. wake on the deadline; timing statistics; a stop request → its code (`stop_requested`,
//!    `termination_signal`); a failed log write (the logger's flag) → `log_write_failed`;
//! 2. the measured angles `θ_k` (the reply to the previous command) are checked (finite, within
//!    limits + margin) → the [`Estimator`] (the core's `PoseEstimator`): `FK_model(θ_k)`, kept
//!    as its sample `k`;
//! 3. the latest tracker sample, if new: checked (finite) and judged (not from a frozen tracker,
//!    [`FrozenTrackerDetector`]), sent to the log (`/tracker/pose`, with whether it was taken) →
//!    the estimator's offset (compared with the angle pose of its capture instant, arrival −
//!    latency; with [`TrajectoryClock::Ticks`], arrival = the tick that read it) and held as the
//!    tracker pose; the tracker's age → fused or angle-only feedback, or `tracker_stale`
//!    (`tracker_frozen` when the tracker froze);
//! 4. the offset `b̂_k` advances one tick, or the ticks since the last (the core's
//!    `step_offset`, as in the simulator); the
//!    estimate `p̂_k = a_k + b̂_k`, and the pose of the estimator's unsmoothed offset, are checked
//!    against the setpoint `s_k` (tracking error);
//! 5. controller (the core's [`Controller`], the same code as the simulator), in one of the
//!    simulator's two structures ([`ControlStructure`]), so a controller tuned on the twin acts
//!    the same on the robot:
//!    - [`Cascade`](ControlStructure::Cascade) (the simulator with `SimConfig::estimator`, the
//!      `parapose-cascade` preset): reference `θ_ref = IK_model(s_k − b̂_k)` (its IK failing
//!      stops: `target_unreachable`), measurement the measured angles `θ_k`. In angle-only
//!      feedback `b̂` holds, so nothing changes;
//!    - [`TrackerPose`](ControlStructure::TrackerPose) (the thesis; the simulator without
//!      estimator): reference `θ_ff = IK_model(s_k)` (computed for the whole trajectory before
//!      motion), measurement `θ_m = IK_model(latest tracker pose)` (the last sample, held between
//!      samples); before the first sample and in angle-only feedback `θ_m = IK_model(p̂_k)`, so
//!      it degrades gracefully (its IK failing stops: `estimate_unreachable`);
//!
//!    `C = update(dt, reference, measurement)` (`reset` at tick 0, bumpless), `θ_set = reference
//!    + C`, guarded (finite, within limits + margin, clamped into the limits), its motion checked
//!    (rate over `dt` and oscillation, [`MotionLimits`]: `joint_setpoint_rate`,
//!    `joint_oscillation`);
//! 6. command: setpoint mode `θ_set`; voltage mode the core's PD [`Servo`] on `θ_set − θ_k`;
//!    output guard; one [`ActuatorIo::exchange`] with the timeout; the reply checked (missed
//!    replies, faults);
//! 7. telemetry record into the ring (never blocking); an overrun above 2 ms is explained from
//!    what the loop saw over it ([`OverrunLog`]: the thread's counters, read once a tick, the
//!    machine's steal time, read by a side thread, the exchange's time, the logger's backlog).
//!
//! A joint program ([`Program::Joints`]) replaces 3–5: `θ_set` is the program's `θ_k`, guarded
//! and its motion checked as above; the estimate is `FK_model(θ_k)` of the measured angles.
//!
//! Any stop runs the [`ControlledStop`] on the same schedule (hold the last valid angles, in
//! voltage mode then ramp to zero volts), then the stop record goes to the logger, always last.

#![cfg_attr(not(test), deny(clippy::unwrap_used, clippy::expect_used, clippy::panic))]

use parapose_core::actuator::Servo;
use parapose_core::control::structure::{ControlStep, ControlStructure, StepFault, StructureInput};
use parapose_core::{Pose, LEG_COUNT};

use crate::control_loop::config::{
    Experiment, Program, RunReport, RuntimeConfig, RuntimeError, TrajectoryClock,
};
use crate::control_loop::estimator::Estimator;
use crate::control_loop::setpoint_follow::StreamFollow;
use crate::drivers::io::{ActuatorCommand, ActuatorIo, ActuatorState, CommandMode, IoFault, TrackerSource};
use crate::safety::feedback::{FeedbackChange, FeedbackMode};
use crate::safety::frozen_tracker::{Freshness, FrozenTrackerDetector};
use crate::safety::motion::MotionLimits;
use crate::safety::signal::StopRequest;
use crate::safety::stop::{StopCode, StopReason};
use crate::safety::supervisor::{ControlledStop, Supervisor};
use crate::telemetry::records::{
    EventKind, EventRecord, LoopPhase, StopRecord, TelemetryItem, TelemetrySender, TickRecord, TrackerRecord,
};
use crate::telemetry::status::{RunStatus, TIMING_REFRESH_TICKS};
use crate::time::clock::{monotonic_now_ns, seconds_to_ns};
use crate::time::host_counters::{StealClock, ThreadCounterReader, ThreadCounters};
use crate::time::overruns::{OverrunLog, TickWindow};
use crate::time::schedule::{FixedRate, RealtimeOutcome, Wake};
use crate::time::timing::TimingStats;

/// What the loop runs: the parts of a validated `Runtime`.
#[derive(Clone, Copy, Debug)]
pub(super) struct Plan<'r> {
    pub(super) config: &'r RuntimeConfig,
    pub(super) experiment: &'r Experiment,
    pub(super) program: Program,
    /// `θ_ff = IK_model(s_k)` of every tick (a joint program: its setpoints), rad.
    pub(super) feedforward: &'r [[f64; LEG_COUNT]],
    pub(super) motion_limits: MotionLimits,
}

/// Everything the loop thread owns: preallocated before the first tick.
pub(super) struct LoopState<'r> {
    plan: Plan<'r>,
    control: ControlStep,
    servos: [Servo; LEG_COUNT],
    supervisor: Supervisor,
    estimator: Estimator,
    telemetry: Option<TelemetrySender>,
    stop_request: Option<&'r StopRequest>,
    status: Option<&'r RunStatus>,
    timing: TimingStats,
    period_ns: u64,
    timeout_ns: u64,
    /// The latest measured angles (reply to the last command), rad.
    angles: [f64; LEG_COUNT],
    /// The latest angles that passed the supervisor's check, rad.
    valid_angles: [f64; LEG_COUNT],
    voltages: [f64; LEG_COUNT],
    /// The status bits of the latest reply.
    actuator_flags: u16,
    joint_setpoints: [f64; LEG_COUNT],
    estimate: [f64; 6],
    /// The latest tracker pose that passed the supervisor (held between samples), m and rad.
    tracker_pose: Option<[f64; 6]>,
    sequence: u32,
    last_tracker_sequence: u64,
    last_tracker_arrival_ns: Option<u64>,
    frozen_tracker: FrozenTrackerDetector,
    start_ns: u64,
    previous_tick: Option<u64>,
    clamping: bool,
    angle_only_ticks: u64,
    commands_sent: u64,
    missed_replies: u64,
    /// The loop thread's counters (opened on it, at the start of `run`).
    counter_reader: Option<ThreadCounterReader>,
    /// The counters, the machine's steal, ns, and the time, ns, at the end of the previous tick.
    previous_counters: ThreadCounters,
    previous_steal_ns: u64,
    previous_end_ns: u64,
    steal: StealClock,
    /// Wall time of this tick's exchange, ns.
    exchange_ns: u64,
    overruns: OverrunLog,
    /// A streamed run's follower (its setpoints replace the experiment's).
    pub(super) stream: Option<StreamFollow>,
}

impl<'r> LoopState<'r> {
    pub(super) fn new(
        plan: Plan<'r>,
        initial: &ActuatorState,
        telemetry: Option<TelemetrySender>,
        stop_request: Option<&'r StopRequest>,
        status: Option<&'r RunStatus>,
        steal: StealClock,
    ) -> Result<Self, RuntimeError> {
        let config = plan.config;
        let model = &plan.experiment.model;
        let servo = Servo::new(config.servo)?;
        let start_guess = Pose::from_array(plan.experiment.setpoints.first().copied().unwrap_or([0.0; 6]));
        let period_ns = seconds_to_ns(config.period_s).max(1);
        let initial_angles = initial.angles_rad;
        Ok(Self {
            plan,
            control: ControlStep::new(&plan.experiment.controller)?,
            servos: [servo; LEG_COUNT],
            supervisor: Supervisor::new(config.limits, plan.motion_limits, model, &initial.angles_rad),
            estimator: Estimator::new(model.clone(), config.estimator, config.period_s, &start_guess)
                .map_err(RuntimeError::Estimator)?,
            telemetry,
            stop_request,
            status,
            timing: TimingStats::new(period_ns),
            period_ns,
            timeout_ns: seconds_to_ns(config.exchange_timeout_s),
            angles: initial_angles,
            valid_angles: initial_angles,
            voltages: [f64::NAN; LEG_COUNT],
            actuator_flags: initial.flags,
            joint_setpoints: initial_angles,
            estimate: [f64::NAN; 6],
            tracker_pose: None,
            sequence: 0,
            last_tracker_sequence: 0,
            last_tracker_arrival_ns: None,
            frozen_tracker: FrozenTrackerDetector::default(),
            start_ns: 0,
            previous_tick: None,
            clamping: false,
            angle_only_ticks: 0,
            commands_sent: 0,
            missed_replies: 0,
            counter_reader: None,
            previous_counters: ThreadCounters::default(),
            previous_steal_ns: 0,
            previous_end_ns: 0,
            steal,
            exchange_ns: 0,
            overruns: OverrunLog::new(period_ns, false),
            stream: None,
        })
    }

    fn send(&mut self, item: TelemetryItem) {
        if let Some(telemetry) = &mut self.telemetry {
            telemetry.send(item);
        }
    }

    fn event(&mut self, kind: EventKind, tick: u64, index: Option<u8>, value: f64) {
        let time_s = tick as f64 * self.plan.config.period_s;
        let record = EventRecord { kind, tick, time_s, monotonic_ns: monotonic_now_ns(), index, value };
        self.send(TelemetryItem::Event(record));
    }

    pub(super) fn run<T: TrackerSource, A: ActuatorIo>(
        &mut self,
        tracker: &mut T,
        io: &mut A,
        realtime: RealtimeOutcome,
    ) -> RunReport {
        let spin_ns = seconds_to_ns(self.plan.config.wake_spin_s);
        let reader = ThreadCounterReader::for_this_thread();
        self.overruns = OverrunLog::new(self.period_ns, reader.has_run_delay());
        self.previous_counters = reader.read();
        self.counter_reader = Some(reader);
        self.previous_steal_ns = self.steal.steal_ns();
        let mut schedule = FixedRate::start_now(self.period_ns).with_spin_ns(spin_ns);
        self.previous_end_ns = schedule.next_deadline_ns();
        self.start_ns = schedule.next_deadline_ns();
        self.estimator.set_start(self.start_ns);
        self.stream.iter_mut().for_each(|stream| stream.set_start(self.start_ns));
        self.event(EventKind::Started, 0, None, self.plan.config.period_s);
        let last = (self.plan.experiment.setpoints.len() as u64).saturating_sub(1);
        let mut ticks_run = 0;
        let stop = loop {
            let wake = schedule.wait();
            let tick = match self.plan.config.trajectory_clock {
                TrajectoryClock::Deadlines => (wake.deadline_ns - self.start_ns) / self.period_ns,
                TrajectoryClock::Ticks => ticks_run,
            };
            match self.tick(tick.min(last), &wake, tracker, io) {
                Ok(()) => ticks_run += 1,
                Err(stop) => break stop,
            }
            if tick >= last {
                let time_s = last as f64 * self.plan.config.period_s;
                break StopReason::new(StopCode::Finished, last, time_s);
            }
        };
        self.controlled_stop(&stop, &mut schedule, io);
        let timing = self.timing.summary();
        let overruns = self.overruns.summary();
        let dropped = self.telemetry.as_ref().map_or(0, |t| t.dropped());
        let record =
            StopRecord { reason: stop, monotonic_ns: monotonic_now_ns(), timing, telemetry_dropped: dropped };
        if let Some(telemetry) = &mut self.telemetry {
            // After the last tick: may wait (1 s at most) for the logger to make room.
            telemetry.send_waiting(TelemetryItem::Stop(record), 1_000_000_000);
        }
        RunReport {
            stop,
            timing,
            realtime,
            ticks_run,
            angle_only_ticks: self.angle_only_ticks,
            tracker_samples_used: self.estimator.samples_used(),
            commands_sent: self.commands_sent,
            missed_replies: self.missed_replies,
            telemetry_dropped: self.telemetry.as_ref().map_or(0, |t| t.dropped()),
            final_estimate: self.estimate,
            motion_limits: *self.supervisor.motion_limits(),
            peak_setpoint_rate: self.supervisor.motion().peak_rate(),
            peak_oscillation: self.supervisor.motion().peak_oscillation(),
            overruns,
            log: None,
            stream: self.stream.as_ref().map(StreamFollow::counts),
            relative: self.stream.as_ref().and_then(StreamFollow::relative_report),
        }
    }

    /// One tick; `Err` is the stop.
    fn tick<T: TrackerSource, A: ActuatorIo>(
        &mut self,
        tick: u64,
        wake: &Wake,
        tracker: &mut T,
        io: &mut A,
    ) -> Result<(), StopReason> {
        let period_error_ns = self.timing.record_wake(wake.deadline_ns, wake.woke_ns, wake.skipped);
        let config = self.plan.config;
        let period_s = config.period_s;
        let time_s = tick as f64 * period_s;
        let here = StopReason::new(StopCode::Finished, tick, time_s);
        let ticks_elapsed = self.previous_tick.map_or(1, |previous| tick.saturating_sub(previous).max(1));
        let dt_s = ticks_elapsed as f64 * period_s;
        self.previous_tick = Some(tick);

        // 1. Stop request (its code: Ctrl-C, a termination signal), and a log the logger could not
        //    write (one atomic each).
        if let Some(code) = self.stop_request.and_then(StopRequest::requested) {
            return Err(StopReason { code, ..here });
        }
        if self.telemetry.as_ref().is_some_and(TelemetrySender::log_failed) {
            return Err(StopReason { code: StopCode::LogWriteFailed, ..here });
        }
        // 2. Angles → FK.
        self.supervisor.check_angles(&self.angles, here)?;
        self.valid_angles = self.angles;
        self.estimator
            .update_angles(tick, &self.angles)
            .map_err(|f| StopReason { code: StopCode::FkFailed, ..here }.with_value(f.status as u8 as f64))?;
        let index = tick as usize;
        let (Some(setpoint), Some(feedforward)) =
            (self.plan.experiment.setpoints.get(index), self.plan.feedforward.get(index))
        else {
            return Err(StopReason::new(StopCode::Finished, tick, time_s));
        };
        let model = &self.plan.experiment.model;
        let streamed = self.stream.as_mut().map(|s| s.setpoint(model, wake.woke_ns, here)).transpose()?;
        let (setpoint, feedforward) = streamed.as_ref().map_or((setpoint, feedforward), |(s, f)| (s, f));
        // 3–5 of a pose program; a joint program's setpoint is its `θ_k`.
        let (wanted, feedback, tracker_age_s) = match self.plan.program {
            Program::Poses => {
                self.pose_step(tick, wake, here, tracker, (setpoint, feedforward), ticks_elapsed)?
            }
            // No tracker: the estimate is the angles' pose, logged as angle-only feedback.
            Program::Joints => {
                self.estimate = self.estimator.angle_pose();
                (*feedforward, FeedbackMode::AngleOnly, f64::NAN)
            }
        };
        let (joint_setpoints, clamped) = self.supervisor.guard_setpoints(&wanted, here)?;
        self.supervisor.check_motion(&joint_setpoints, dt_s, here)?;
        match (clamped, self.clamping) {
            (Some((joint, value)), false) => {
                self.clamping = true;
                self.event(EventKind::SetpointClamped, tick, u8::try_from(joint).ok(), value);
            }
            (None, true) => self.clamping = false,
            _ => {}
        }
        self.joint_setpoints = joint_setpoints;
        // 6. Command and exchange.
        let mode = self.plan.config.mode;
        let mut values = joint_setpoints;
        if mode == CommandMode::Voltage {
            for (j, value) in values.iter_mut().enumerate() {
                *value = self.servos[j]
                    .update(dt_s, joint_setpoints[j], self.angles[j])
                    .map_err(|_| StopReason { code: StopCode::NonFinite, ..here }.at(j, self.angles[j]))?;
            }
        }
        self.sequence = self.sequence.wrapping_add(1);
        let command = ActuatorCommand { sequence: self.sequence, mode, values };
        let Some(command) = self.supervisor.guard_output(&command) else {
            return Err(StopReason { code: StopCode::NonFinite, ..here });
        };
        let exchange_start_ns = monotonic_now_ns();
        let reply = io.exchange(&command, self.timeout_ns);
        self.exchange_ns = monotonic_now_ns().saturating_sub(exchange_start_ns);
        self.commands_sent += 1;
        let checked = self.supervisor.check_reply(reply, here);
        if matches!(reply, Err(IoFault::Timeout)) {
            self.missed_replies += 1;
        }
        match checked? {
            Some(state) => {
                self.angles = state.angles_rad;
                self.voltages = if mode == CommandMode::Voltage { command.values } else { state.voltages_v };
                if state.flags != self.actuator_flags {
                    self.actuator_flags = state.flags;
                    self.event(EventKind::ActuatorFlagsChanged, tick, None, f64::from(state.flags));
                }
            }
            None => {
                let missed = self.supervisor.missed_replies();
                self.event(EventKind::MissedReply, tick, None, f64::from(missed));
            }
        }
        // 7. Telemetry.
        let compute_ns = self.end_tick(tick, wake);
        let record = TickRecord {
            tick,
            time_s,
            monotonic_ns: wake.woke_ns,
            phase: LoopPhase::Running,
            feedback,
            pose_setpoint: *setpoint,
            pose_estimate: self.estimate,
            joint_setpoints_rad: self.joint_setpoints,
            joint_angles_rad: self.valid_angles,
            voltages_v: self.voltages,
            actuator_flags: self.actuator_flags,
            tracker_age_s,
            period_error_ns,
            compute_ns,
        };
        self.send(TelemetryItem::Tick(record));
        if let Some(status) = self.status {
            let samples = self.estimator.samples_used();
            let angle_only = feedback == FeedbackMode::AngleOnly;
            status.store_tick(tick, time_s, setpoint, &self.estimate, tracker_age_s, samples, angle_only);
            if tick.is_multiple_of(TIMING_REFRESH_TICKS) {
                let timing = self.timing.summary();
                let (p99, max) = (timing.period_error.p99_ns, timing.period_error.max_ns);
                status.store_timing(p99 as f64 * 1e-9, max as f64 * 1e-9, timing.overruns);
            }
        }
        Ok(())
    }

    /// Steps 3–5 of a pose program: the tracker, the estimate and the tracking error, the control
    /// step. Returns the wanted joint setpoints, rad, the feedback mode and the tracker's age, s.
    fn pose_step<T: TrackerSource>(
        &mut self,
        tick: u64,
        wake: &Wake,
        here: StopReason,
        tracker: &mut T,
        (setpoint, feedforward): (&[f64; 6], &[f64; LEG_COUNT]),
        ticks_elapsed: u64,
    ) -> Result<([f64; LEG_COUNT], FeedbackMode, f64), StopReason> {
        let dt_s = ticks_elapsed as f64 * self.plan.config.period_s;
        // 3. Tracker: every new sample goes to the log, the rejected one too (then the stop), and
        //    a frozen tracker's (not taken: the tracker goes stale).
        if let Some(sample) = tracker.latest() {
            if sample.sequence != self.last_tracker_sequence {
                let checked = self.supervisor.check_tracker_pose(&sample.pose, here);
                let freshness = match checked {
                    Ok(()) => self.frozen_tracker.observe(&sample.pose, &self.estimator.angle_pose()),
                    Err(_) => Freshness::Fresh,
                };
                let taken = checked.is_ok() && freshness == Freshness::Fresh;
                self.send(TelemetryItem::Tracker(TrackerRecord { tick, sample, accepted: taken }));
                checked?;
                self.last_tracker_sequence = sample.sequence;
                if freshness == (Freshness::Frozen { entered: true }) {
                    let repeats = f64::from(self.frozen_tracker.repeats());
                    self.event(EventKind::TrackerFrozen, tick, None, repeats);
                }
                if taken {
                    self.last_tracker_arrival_ns = Some(sample.arrival_ns);
                    self.tracker_pose = Some(sample.pose);
                    match self.plan.config.trajectory_clock {
                        TrajectoryClock::Deadlines => self.estimator.update_tracker(&sample),
                        TrajectoryClock::Ticks => self.estimator.update_tracker_read_at(&sample, tick),
                    };
                }
            }
        }
        let since_ns = self.last_tracker_arrival_ns.unwrap_or(self.start_ns);
        let tracker_age_s = wake.woke_ns.saturating_sub(since_ns) as f64 * 1e-9;
        let frozen = self.frozen_tracker.is_frozen();
        let change =
            self.supervisor.check_tracker_age(tracker_age_s, here).map_err(|stop| match stop.code {
                StopCode::TrackerStale if frozen => StopReason { code: StopCode::TrackerFrozen, ..stop },
                _ => stop,
            })?;
        match change {
            FeedbackChange::None => {}
            FeedbackChange::Degraded => self.event(EventKind::DegradedToAngleOnly, tick, None, tracker_age_s),
            FeedbackChange::Recovered => self.event(EventKind::TrackerRecovered, tick, None, tracker_age_s),
        }
        let feedback = self.supervisor.feedback();
        if feedback == FeedbackMode::AngleOnly {
            self.angle_only_ticks += 1;
        }
        // 4. Estimate and tracking error.
        let offset = self.estimator.step_offset(ticks_elapsed);
        self.estimate = self.estimator.estimate();
        self.supervisor.check_tracking(setpoint, &self.estimate, here)?;
        self.supervisor.check_tracking(setpoint, &self.estimator.supervised_pose(), here)?;
        // 5. Controller: reference and measurement of the structure.
        let input = match self.plan.config.structure {
            ControlStructure::Cascade => {
                StructureInput::Cascade { setpoint, offset: &offset, measured_angles_rad: &self.valid_angles }
            }
            ControlStructure::TrackerPose => {
                let pose = match (feedback, &self.tracker_pose) {
                    (FeedbackMode::Fused, Some(tracker_pose)) => tracker_pose,
                    _ => &self.estimate,
                };
                StructureInput::TrackerPose { feedforward_rad: feedforward, pose, pose_ik: None }
            }
        };
        self.control
            .step(&self.plan.experiment.model, dt_s, input)
            .map_err(|fault| match fault {
                StepFault::TargetUnreachable { leg } => {
                    StopReason { code: StopCode::TargetUnreachable, ..here }.at(leg, f64::NAN)
                }
                StepFault::EstimateUnreachable { leg } => {
                    StopReason { code: StopCode::EstimateUnreachable, ..here }.at(leg, f64::NAN)
                }
                StepFault::Controller(_) => StopReason { code: StopCode::ControllerFault, ..here },
            })
            .map(|wanted| (wanted, feedback, tracker_age_s))
    }

    /// The end of a tick's work: its timing, and an overrun's explanation from the counters read
    /// now (once a tick) against the previous tick's end. Returns the compute time, ns.
    fn end_tick(&mut self, tick: u64, wake: &Wake) -> u64 {
        let end_ns = monotonic_now_ns();
        let compute_ns = self.timing.record_end(wake.deadline_ns, wake.woke_ns, end_ns);
        let counters = self.counter_reader.as_ref().map_or(ThreadCounters::default(), |r| r.read());
        let steal_ns = self.steal.steal_ns();
        let (logger_backlog, logger_capacity) = self.telemetry.as_ref().map_or((0, 0), |t| t.backlog());
        self.overruns.account(&TickWindow {
            tick,
            deadline_ns: wake.deadline_ns,
            woke_ns: wake.woke_ns,
            end_ns,
            previous_end_ns: self.previous_end_ns,
            spin_ns: seconds_to_ns(self.plan.config.wake_spin_s),
            exchange_ns: self.exchange_ns,
            counters: counters.since(&self.previous_counters),
            vm_steal_ns: steal_ns.saturating_sub(self.previous_steal_ns),
            logger_backlog,
            logger_capacity,
        });
        self.previous_counters = counters;
        self.previous_steal_ns = steal_ns;
        self.previous_end_ns = end_ns;
        self.exchange_ns = 0;
        compute_ns
    }

    /// The controlled stop, on the same schedule: hold the last valid angles; in voltage mode
    /// then ramp to zero volts. Replies are used for the hold servo but never stop the stop.
    fn controlled_stop<A: ActuatorIo>(&mut self, stop: &StopReason, schedule: &mut FixedRate, io: &mut A) {
        self.event(EventKind::StopBegan, stop.tick, stop.index, f64::from(stop.code.number()));
        let config = self.plan.config;
        let hold = self.supervisor.clamp_to_limits(&self.valid_angles);
        let plan = ControlledStop::new(&config.limits, config.period_s, hold);
        let mode = config.mode;
        let mut held_voltages = [0.0; LEG_COUNT];
        let mut measured = self.valid_angles;
        let total = plan.total_ticks();
        for i in 0..total {
            let wake = schedule.wait();
            let period_error_ns = self.timing.record_wake(wake.deadline_ns, wake.woke_ns, wake.skipped);
            let values = match mode {
                CommandMode::Setpoint => hold,
                CommandMode::Voltage if i + 1 == total => [0.0; LEG_COUNT],
                CommandMode::Voltage if i < plan.hold_ticks => {
                    for (j, v) in held_voltages.iter_mut().enumerate() {
                        *v = self.servos[j].update(config.period_s, hold[j], measured[j]).unwrap_or(0.0);
                    }
                    held_voltages
                }
                CommandMode::Voltage => {
                    let factor = plan.ramp_factor(i);
                    held_voltages.map(|v| v * factor)
                }
            };
            self.sequence = self.sequence.wrapping_add(1);
            let command = ActuatorCommand { sequence: self.sequence, mode, values };
            self.exchange_ns = 0;
            if let Some(command) = self.supervisor.guard_output(&command) {
                let exchange_start_ns = monotonic_now_ns();
                let reply = io.exchange(&command, self.timeout_ns);
                self.exchange_ns = monotonic_now_ns().saturating_sub(exchange_start_ns);
                if let Ok(state) = reply {
                    if state.angles_rad.iter().all(|a| a.is_finite()) {
                        measured = state.angles_rad;
                    }
                    self.actuator_flags = state.flags;
                }
                self.commands_sent += 1;
                if mode == CommandMode::Voltage {
                    self.voltages = command.values;
                }
            }
            let tick = stop.tick + 1 + i;
            let compute_ns = self.end_tick(tick, &wake);
            let record = TickRecord {
                tick,
                time_s: tick as f64 * config.period_s,
                monotonic_ns: wake.woke_ns,
                phase: LoopPhase::Stopping,
                feedback: match self.plan.program {
                    Program::Poses => self.supervisor.feedback(),
                    Program::Joints => FeedbackMode::AngleOnly,
                },
                pose_setpoint: [f64::NAN; 6],
                pose_estimate: self.estimate,
                joint_setpoints_rad: hold,
                joint_angles_rad: measured,
                voltages_v: self.voltages,
                actuator_flags: self.actuator_flags,
                tracker_age_s: f64::NAN,
                period_error_ns,
                compute_ns,
            };
            self.send(TelemetryItem::Tick(record));
        }
    }
}
