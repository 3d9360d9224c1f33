//! The loop against the simulated plant, with faults injected through test doubles of the driver
//! traits. After every run: the stop code is the documented one, the MCAP log reads back to its
//! end with the `mcap` crate and its last message is the stop reason, and no command that reached
//! `ActuatorIo` was non-finite or out of its limits (the double records every one).

use std::sync::Arc;

use parapose_core::actuator::MotorModel;
use parapose_core::control::structure::ControlStructure;
use parapose_core::control::{controller_preset, ControllerSpec, PidGains};
use parapose_core::presets::thesis_spec;
use parapose_core::sim::{PlantActuators, TrackerParams};
use parapose_core::trajectory::ThesisTrajectory;
use parapose_core::{RobotModel, LEG_COUNT};
use parapose_rt::time::clock::monotonic_now_ns;
use parapose_rt::{
    ActuatorCommand, ActuatorIo, ActuatorState, CommandMode, Experiment, IoFault, MotionLimit,
    RealtimeRequest, RunOptions, RunReport, Runtime, RuntimeConfig, SafetyLimits, SimulatedPlant,
    SlotTracker, StopCode, StopRequest, TrackerSample, TrackerSource, TrajectoryClock, STATE_FLAG_AT_LIMIT,
    STATE_FLAG_STOPPED,
};

/// Records every command and checks it; from exchange `miss_from` on, replies time out; replies
/// to the exchanges in `flags_at.0` carry the status bits `flags_at.1`; from exchange
/// `glitch.0` on, joint `glitch.1`'s reading is off by `glitch.2` rad (a sensor that jumped).
struct RecordingIo<A> {
    inner: A,
    joint_limits_rad: [[f64; 2]; LEG_COUNT],
    voltage_limit_v: f64,
    commands: Vec<ActuatorCommand>,
    miss_from: Option<usize>,
    nan_from: Option<usize>,
    flags_at: (std::ops::Range<usize>, u16),
    glitch: Option<(usize, usize, f64)>,
}

impl<A: ActuatorIo> RecordingIo<A> {
    fn new(inner: A, model: &RobotModel) -> Self {
        Self {
            inner,
            joint_limits_rad: std::array::from_fn(|i| model.legs()[i].joint_limits_rad),
            voltage_limit_v: SafetyLimits::default().voltage_limit_v,
            commands: Vec::with_capacity(100_000),
            miss_from: None,
            nan_from: None,
            flags_at: (0..0, 0),
            glitch: None,
        }
    }

    /// Every recorded command finite and within its mode's limits.
    fn assert_all_commands_safe(&self) {
        assert!(!self.commands.is_empty());
        for command in &self.commands {
            for (j, v) in command.values.iter().enumerate() {
                assert!(v.is_finite(), "non-finite command {command:?}");
                match command.mode {
                    CommandMode::Setpoint => {
                        let [min, max] = self.joint_limits_rad[j];
                        assert!(*v >= min && *v <= max, "joint {j} out of limits: {command:?}");
                    }
                    CommandMode::Voltage => assert!(v.abs() <= self.voltage_limit_v, "{command:?}"),
                }
            }
        }
    }
}

impl<A: ActuatorIo> ActuatorIo for RecordingIo<A> {
    fn read_state(&mut self, timeout_ns: u64) -> Result<ActuatorState, IoFault> {
        self.inner.read_state(timeout_ns)
    }

    fn exchange(&mut self, command: &ActuatorCommand, timeout_ns: u64) -> Result<ActuatorState, IoFault> {
        self.commands.push(*command);
        if self.miss_from.is_some_and(|n| self.commands.len() > n) {
            return Err(IoFault::Timeout);
        }
        let mut state = self.inner.exchange(command, timeout_ns)?;
        if self.nan_from.is_some_and(|n| self.commands.len() > n) {
            state.angles_rad[4] = f64::NAN;
        }
        if let Some((_, joint, offset_rad)) = self.glitch.filter(|g| self.commands.len() > g.0) {
            state.angles_rad[joint] += offset_rad;
        }
        if self.flags_at.0.contains(&self.commands.len()) {
            state.flags = self.flags_at.1;
        }
        Ok(state)
    }
}

/// What the tracker double does after `after_s` of the run.
#[derive(Clone, Copy)]
enum TrackerFault {
    None,
    /// One sample with a NaN in y.
    Nan,
    /// No new samples.
    Silent,
    /// New samples, all with the pose of the last one before the fault (a hung tracker program
    /// resending its last pose).
    Frozen,
    /// Every sample offset by 50 mm in x.
    Offset,
    /// Every sample 200 mm higher (a tracker frame that is off).
    Lifted,
}

struct FaultyTracker {
    inner: SlotTracker,
    fault: TrackerFault,
    after_ns: u64,
    start_ns: Option<u64>,
    last: Option<TrackerSample>,
    held_pose: Option<[f64; 6]>,
}

impl TrackerSource for FaultyTracker {
    fn latest(&mut self) -> Option<TrackerSample> {
        let now = monotonic_now_ns();
        let start = *self.start_ns.get_or_insert(now);
        let faulty = now - start >= self.after_ns;
        let sample = self.inner.latest();
        let out = match (self.fault, faulty, sample) {
            (_, false, s) | (TrackerFault::None, _, s) => s,
            (TrackerFault::Silent, true, _) => self.last,
            (TrackerFault::Frozen, true, Some(mut s)) => {
                let last = self.last;
                s.pose = *self.held_pose.get_or_insert_with(|| last.map_or(s.pose, |l| l.pose));
                Some(s)
            }
            (TrackerFault::Nan, true, Some(mut s)) => {
                s.pose[1] = f64::NAN;
                s.sequence += 1_000_000;
                Some(s)
            }
            (TrackerFault::Offset, true, Some(mut s)) => {
                s.pose[0] += 0.05;
                Some(s)
            }
            (TrackerFault::Lifted, true, Some(mut s)) => {
                s.pose[2] += 0.2;
                Some(s)
            }
            (_, true, None) => None,
        };
        self.last = out;
        out
    }
}

struct Setup {
    runtime: Runtime,
    io: RecordingIo<SimulatedPlant>,
    tracker: FaultyTracker,
}

/// The thesis-experiment trajectory for `duration_s` with thesis-pi on the simulated plant and
/// tracker (see [`setup_with`]). The trajectory follows the ticks (the simulated plant's time), except under a tracker
/// fault, which is timed on the wall clock: then it follows the deadlines, so that `t` is wall time.
fn setup(
    duration_s: f64,
    mode: CommandMode,
    limits: SafetyLimits,
    fault: TrackerFault,
    after_s: f64,
) -> Setup {
    setup_with(controller_preset("thesis-pi").unwrap(), duration_s, mode, limits, fault, after_s)
}

/// [`setup`] with the controller `controller`.
fn setup_with(
    controller: ControllerSpec,
    duration_s: f64,
    mode: CommandMode,
    limits: SafetyLimits,
    fault: TrackerFault,
    after_s: f64,
) -> Setup {
    let trajectory_clock =
        if matches!(fault, TrackerFault::None) { TrajectoryClock::Ticks } else { TrajectoryClock::Deadlines };
    let config = RuntimeConfig {
        mode,
        limits,
        realtime: RealtimeRequest::NONE,
        trajectory_clock,
        ..RuntimeConfig::default()
    };
    setup_from(controller, duration_s, config, fault, after_s)
}

/// [`setup_with`] with the runtime's settings `config`.
fn setup_from(
    controller: ControllerSpec,
    duration_s: f64,
    config: RuntimeConfig,
    fault: TrackerFault,
    after_s: f64,
) -> Setup {
    let model = RobotModel::new(&thesis_spec()).unwrap();
    let period_s = config.period_s;
    let samples = (duration_s / period_s).round() as usize + 1;
    let setpoints =
        (0..samples).map(|k| ThesisTrajectory::Experiment.pose_at(k as f64 * period_s).to_array()).collect();
    let experiment = Experiment { model: model.clone().into(), setpoints, controller };
    let runtime = Runtime::new(experiment, config).unwrap();
    let actuators = PlantActuators::spread(MotorModel::nominal_nonlinear(), 0.03, 5);
    let start = parapose_core::Pose::from_array(runtime.experiment().setpoints[0]);
    let plant =
        SimulatedPlant::new(model.clone().into(), &actuators, &runtime.feedforward()[0], &start, period_s)
            .unwrap();
    let (plant, slot) = plant.with_tracker(TrackerParams::THESIS, 3).unwrap();
    let tracker = FaultyTracker {
        inner: slot,
        fault,
        after_ns: (after_s * 1e9) as u64,
        start_ns: None,
        last: None,
        held_pose: None,
    };
    Setup { runtime, io: RecordingIo::new(plant, &model), tracker }
}

/// The log's messages in order: (topic, JSON).
fn read_log(path: &std::path::Path) -> Vec<(String, serde_json::Value)> {
    let bytes = std::fs::read(path).unwrap();
    // Finalised: the summary section and footer are there.
    let summary = mcap::Summary::read(&bytes).unwrap().expect("a summary section");
    assert!(summary.stats.is_some());
    // The live view's /scene and /tf are protobuf: null here.
    mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(Result::unwrap)
        .map(|m| match m.channel.message_encoding.as_str() {
            "json" => (m.channel.topic.clone(), serde_json::from_slice(&m.data).unwrap()),
            _ => (m.channel.topic.clone(), serde_json::Value::Null),
        })
        .collect()
}

fn run(
    mut s: Setup,
    stop_request: Option<&StopRequest>,
) -> (RunReport, Vec<(String, serde_json::Value)>, Setup) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("run.mcap");
    let options = RunOptions { log_path: Some(&path), stop_request, ..RunOptions::default() };
    let report = s.runtime.run(&mut s.tracker, &mut s.io, options).unwrap();
    let messages = read_log(&path);
    let (topic, last) = messages.last().unwrap();
    assert_eq!(topic, "/stop");
    assert_eq!(last["name"], report.stop.code.name());
    assert_eq!(last["code"], u64::from(report.stop.code.number()));
    assert_eq!(report.log.as_ref().unwrap().messages as usize, messages.len());
    s.io.assert_all_commands_safe();
    (report, messages, s)
}

fn events<'a>(messages: &'a [(String, serde_json::Value)], name: &str) -> Vec<&'a serde_json::Value> {
    messages.iter().filter(|(t, m)| t == "/events" && m["name"] == name).map(|(_, m)| m).collect()
}

/// The tick of an event ("name at tick N (t = …)").
fn event_tick(event: &serde_json::Value) -> u64 {
    event["message"].as_str().unwrap().split_whitespace().nth(3).unwrap().parse().unwrap()
}

/// Angle-only after 80 ms without a fresh tracker sample, the stop after 200 ms.
fn quick_stale_limits() -> SafetyLimits {
    SafetyLimits { tracker_degrade_after_s: 0.08, tracker_stop_after_s: 0.2, ..SafetyLimits::default() }
}

#[test]
fn a_short_run_finishes_and_logs_every_tick() {
    let (report, messages, s) =
        run(setup(0.3, CommandMode::Setpoint, SafetyLimits::default(), TrackerFault::None, 0.0), None);
    assert_eq!(report.stop.code, StopCode::Finished, "{}", report.stop);
    assert_eq!(report.stop.tick, 300);
    assert!(report.tracker_samples_used >= 5, "{report:?}");
    assert_eq!(report.angle_only_ticks, 0);
    // Every running tick and stopping tick is on /loop/timing (nothing dropped on this ring).
    let timing = messages.iter().filter(|(t, _)| t == "/loop/timing").count() as u64;
    assert_eq!(report.telemetry_dropped, 0);
    assert_eq!(timing, report.timing.ticks);
    assert_eq!(messages.iter().filter(|(t, _)| t == "/platform/pose").count() as u64, report.timing.ticks);
    let pose = &messages.iter().find(|(t, _)| t == "/platform/pose").unwrap().1;
    assert_eq!(pose["parent_frame_id"], "base");
    // The estimate follows the plant: the true pose at the end is within 1 mm of the estimate.
    let truth = s.io.inner.true_pose().to_array();
    for axis in 0..3 {
        assert!(
            (truth[axis] - report.final_estimate[axis]).abs() < 1e-3,
            "{truth:?} {:?}",
            report.final_estimate
        );
    }
    assert!(!events(&messages, "started").is_empty());
}

#[test]
fn the_actuators_status_bits_are_logged_per_tick_with_an_event_at_each_change() {
    let mut s = setup(0.1, CommandMode::Setpoint, SafetyLimits::default(), TrackerFault::None, 0.0);
    s.io.flags_at = (31..41, STATE_FLAG_AT_LIMIT | STATE_FLAG_STOPPED);
    let (report, messages, _) = run(s, None);
    assert_eq!(report.stop.code, StopCode::Finished, "{}", report.stop);
    let flagged: Vec<u64> = messages
        .iter()
        .filter(|(t, m)| t == "/actuators/state" && m["flags"] != 0)
        .map(|(_, m)| {
            assert_eq!(m["flags"], 6, "{m}");
            m["tick"].as_u64().unwrap()
        })
        .collect();
    // Exchange n (from 1) is tick n - 1's.
    assert_eq!(flagged, (30..40).collect::<Vec<u64>>());
    let changes: Vec<&str> =
        events(&messages, "actuator_flags_changed").iter().map(|e| e["message"].as_str().unwrap()).collect();
    assert_eq!(changes.len(), 2, "{changes:?}");
    assert!(changes[0].contains("at tick 30 ") && changes[0].contains("value 6"), "{changes:?}");
    assert!(changes[1].contains("at tick 40 ") && changes[1].contains("value 0"), "{changes:?}");
}

#[test]
fn voltage_mode_finishes_and_ramps_to_zero_volts() {
    let (report, _, s) =
        run(setup(0.2, CommandMode::Voltage, SafetyLimits::default(), TrackerFault::None, 0.0), None);
    assert_eq!(report.stop.code, StopCode::Finished, "{}", report.stop);
    let last = s.io.commands.last().unwrap();
    assert_eq!((last.mode, last.values), (CommandMode::Voltage, [0.0; LEG_COUNT]));
}

#[test]
fn nan_from_the_tracker_stops() {
    let (report, _, _) =
        run(setup(1.0, CommandMode::Setpoint, SafetyLimits::default(), TrackerFault::Nan, 0.1), None);
    assert_eq!(report.stop.code, StopCode::TrackerNonFinite, "{}", report.stop);
    assert_eq!(report.stop.index, Some(1));
    assert!(report.stop.time_s >= 0.09 && report.stop.time_s < 0.5, "{}", report.stop);
}

#[test]
fn both_structures_keep_running_on_the_angles_while_the_tracker_is_silent() {
    let limits = SafetyLimits {
        tracker_degrade_after_s: 0.08,
        tracker_stop_after_s: f64::INFINITY,
        ..SafetyLimits::default()
    };
    for structure in [ControlStructure::Cascade, ControlStructure::TrackerPose] {
        let mut s = setup(0.5, CommandMode::Setpoint, limits, TrackerFault::Silent, 0.1);
        let config = RuntimeConfig { structure, ..*s.runtime.config() };
        s.runtime = Runtime::new(s.runtime.experiment().clone(), config).unwrap();
        let (report, messages, s) = run(s, None);
        assert_eq!(report.stop.code, StopCode::Finished, "{structure:?}: {}", report.stop);
        assert_eq!(events(&messages, "degraded_to_angle_only").len(), 1, "{structure:?}");
        // Silent from 0.1 s, degraded from 0.18 s of 0.5 s (wall time: the ticks a loaded
        // machine skips are missing from both counts).
        assert!(2 * report.angle_only_ticks > report.ticks_run, "{structure:?}: {report:?}");
        // On the angles (TrackerPose: IK(a_k + b̂) instead of the held tracker pose) the
        // platform still follows: the true pose ends within 1 mm of the last setpoint.
        let truth = s.io.inner.true_pose().to_array();
        let last = s.runtime.experiment().setpoints.last().unwrap();
        let error = (0..3).map(|a| (truth[a] - last[a]).powi(2)).sum::<f64>().sqrt();
        assert!(error < 1e-3, "{structure:?}: {error:e} m");
    }
}

#[test]
fn a_stale_tracker_degrades_to_angle_only_then_stops() {
    let (report, messages, _) =
        run(setup(2.0, CommandMode::Setpoint, quick_stale_limits(), TrackerFault::Silent, 0.1), None);
    assert_eq!(report.stop.code, StopCode::TrackerStale, "{}", report.stop);
    let degraded = events(&messages, "degraded_to_angle_only");
    assert_eq!(degraded.len(), 1);
    assert!(report.angle_only_ticks > 50, "{report:?}");
    // Degraded at an age of 80 ms, stopped at 200 ms: the last sample arrived before 0.1 s.
    assert!(report.stop.value > 0.2 && report.stop.value < 0.25, "{}", report.stop);
    assert!(report.stop.time_s < 0.35, "{}", report.stop);
}

#[test]
fn a_frozen_tracker_is_not_taken_and_goes_stale() {
    let (report, messages, _) =
        run(setup(2.0, CommandMode::Setpoint, quick_stale_limits(), TrackerFault::Frozen, 0.3), None);
    assert_eq!(report.stop.code, StopCode::TrackerFrozen, "{}", report.stop);
    let frozen = events(&messages, "tracker_frozen");
    assert_eq!(frozen.len(), 1, "{frozen:?}");
    let degraded = events(&messages, "degraded_to_angle_only");
    assert_eq!(degraded.len(), 1);
    assert!(event_tick(frozen[0]) < event_tick(degraded[0]));
    // Frozen at 0.3 s; five repeats at 29 Hz (0.17 s) are still taken, then 0.2 s to the stop.
    assert!(report.stop.time_s > 0.5 && report.stop.time_s < 1.0, "{}", report.stop);
    // The frozen samples are logged as not accepted.
    let tracker: Vec<&serde_json::Value> =
        messages.iter().filter(|(t, _)| t == "/tracker/pose").map(|(_, m)| m).collect();
    assert!(tracker.iter().any(|m| m["accepted"] == false), "no refused sample logged");
}

#[test]
fn missed_actuator_replies_stop_within_two_ticks() {
    let mut s = setup(1.0, CommandMode::Setpoint, SafetyLimits::default(), TrackerFault::None, 0.0);
    s.io.miss_from = Some(200);
    let (report, messages, _) = run(s, None);
    assert_eq!(report.stop.code, StopCode::ActuatorMissedReply, "{}", report.stop);
    let missed = events(&messages, "missed_reply");
    assert_eq!(missed.len(), 1, "one tolerated miss, the second stops");
    let first_miss_tick = event_tick(missed[0]);
    assert!(
        report.stop.tick - first_miss_tick <= 1,
        "miss at {first_miss_tick}, stop at {}",
        report.stop.tick
    );
}

#[test]
fn a_stop_request_stops_in_a_controlled_way_with_its_code() {
    for code in [StopCode::StopRequested, StopCode::TerminationSignal] {
        stop_request_stops_with(code);
    }
}

fn stop_request_stops_with(code: StopCode) {
    let request = Arc::new(StopRequest::new());
    let setter = {
        let request = request.clone();
        std::thread::spawn(move || {
            std::thread::sleep(std::time::Duration::from_millis(150));
            request.request(code);
            // A second request (a second signal) during the stop changes nothing.
            std::thread::sleep(std::time::Duration::from_millis(20));
            request.request(StopCode::StopRequested);
        })
    };
    let (report, messages, s) = run(
        setup(2.0, CommandMode::Setpoint, SafetyLimits::default(), TrackerFault::None, 0.0),
        Some(&request),
    );
    setter.join().unwrap();
    assert_eq!(report.stop.code, code, "{}", report.stop);
    // The controlled stop: after the stop, every command holds the same angles.
    let began = events(&messages, "stop_began");
    assert_eq!(began.len(), 1);
    let stop_commands = 100 + 100 + 1; // hold 0.1 s and ramp 0.1 s at 1 kHz, and the final command
    let tail = &s.io.commands[s.io.commands.len() - stop_commands..];
    assert!(tail.windows(2).all(|w| w[0].values == w[1].values), "the stop holds one set of angles");
}

#[test]
fn an_excessive_tracking_error_stops() {
    let (report, _, _) =
        run(setup(2.0, CommandMode::Setpoint, SafetyLimits::default(), TrackerFault::Offset, 0.1), None);
    assert_eq!(report.stop.code, StopCode::TrackingError, "{}", report.stop);
    assert_eq!(report.stop.index, Some(0), "x");
    assert!(report.stop.value.abs() > 0.02);
}

#[test]
fn a_cascade_target_out_of_reach_stops() {
    // With a tracking bound that lets it through and an estimator whose offset is not rate
    // limited, the offset of a tracker 200 mm off puts the target `setpoint − b̂` out of the
    // robot's reach within the smoothing's rise (with the default 20 mm/s limit the joints reach
    // their limits first, slowly). The fault holds from the start, so the run is on the plant's
    // time (the ticks): on the deadlines, a loaded machine's skipped ones jumped the trajectory and
    // the controller's `dt`, and a joint reached its limit first (joint_limit at t = 0.181 s).
    let limits = SafetyLimits { max_position_error_m: 1.0, ..SafetyLimits::default() };
    let mut config = RuntimeConfig {
        limits,
        realtime: RealtimeRequest::NONE,
        trajectory_clock: TrajectoryClock::Ticks,
        ..RuntimeConfig::default()
    };
    config.estimator.spec.position_rate_m_s = f64::INFINITY;
    config.estimator.spec.angle_rate_rad_s = f64::INFINITY;
    let thesis_pi = controller_preset("thesis-pi").unwrap();
    let (report, _, _) = run(setup_from(thesis_pi, 1.0, config, TrackerFault::Lifted, 0.0), None);
    assert_eq!(report.stop.code, StopCode::TargetUnreachable, "{}", report.stop);
    assert_eq!(report.stop.code.number(), 20);
    assert!(report.stop.index.is_some(), "names the leg");
    // Within the smoothing's rise after the first sample captured after the start (35 ms
    // latency, 29 Hz: 35–70 ms of ticks).
    assert!(report.stop.time_s > 0.03 && report.stop.time_s < 0.4, "{}", report.stop);
}

#[test]
fn nan_from_the_actuators_stops_and_holds_the_last_valid_angles() {
    let mut s = setup(1.0, CommandMode::Setpoint, SafetyLimits::default(), TrackerFault::None, 0.0);
    s.io.nan_from = Some(150);
    let (report, _, s) = run(s, None);
    assert_eq!(report.stop.code, StopCode::NonFinite, "{}", report.stop);
    assert_eq!(report.stop.index, Some(4));
    // The hold is the angles of the last valid reply (clamped), not the NaN one.
    let hold = s.io.commands.last().unwrap().values;
    assert!(hold.iter().all(|v| v.is_finite()));
}

/// thesis-pid closing on the angles (the cascade): it chatters (32 mrad RMS above 10 Hz) but
/// follows; `kp_factor` times its proportional gain.
fn thesis_pid_times(kp_factor: f64) -> ControllerSpec {
    let mut spec = match controller_preset("thesis-pid") {
        Some(ControllerSpec::Pid(spec)) => spec,
        other => panic!("thesis-pid is a PID: {other:?}"),
    };
    spec.gains = PidGains { kp: spec.gains.kp * kp_factor, ..spec.gains };
    ControllerSpec::Pid(spec)
}

#[test]
fn an_oscillating_controller_is_stopped_by_the_oscillation_naming_the_joint() {
    // Twice thesis-pid's proportional gain on the angles: the joints swing.
    let bad = thesis_pid_times(2.0);
    let (report, _, _) = run(
        setup_with(bad, 2.0, CommandMode::Setpoint, SafetyLimits::default(), TrackerFault::None, 0.0),
        None,
    );
    assert_eq!(report.stop.code, StopCode::JointOscillation, "{}", report.stop);
    assert_eq!(report.stop.code.number(), 25);
    assert!(report.stop.index.is_some_and(|j| usize::from(j) < LEG_COUNT), "names the joint");
    assert!(report.stop.value > report.motion_limits.oscillation_rad, "{}", report.stop);
    // Without the motion limits it swings on to a later stop, or to the end, well above the limit.
    let off = SafetyLimits {
        max_setpoint_rate_rad_s: MotionLimit::Off,
        max_oscillation_rad: MotionLimit::Off,
        ..SafetyLimits::default()
    };
    let (unchecked, _, _) =
        run(setup_with(bad, 2.0, CommandMode::Setpoint, off, TrackerFault::None, 0.0), None);
    eprintln!("{} | {} {:?}", report.stop, unchecked.stop, unchecked.peak_oscillation);
    assert!(unchecked.stop.tick > report.stop.tick, "{} | {}", unchecked.stop, report.stop);
    assert!(unchecked.peak_oscillation.value > report.motion_limits.oscillation_rad, "{unchecked:?}");
    // thesis-pid itself, chattering, is let through.
    let (report, _, _) = run(
        setup_with(
            thesis_pid_times(1.0),
            2.0,
            CommandMode::Setpoint,
            SafetyLimits::default(),
            TrackerFault::None,
            0.0,
        ),
        None,
    );
    assert_eq!(report.stop.code, StopCode::Finished, "{}", report.stop);
}

#[test]
fn a_jumping_sensor_makes_the_setpoint_jump_and_a_given_rate_limit_stops_it() {
    // thesis-pid's proportional gain (12) on the angles: a reading 0.04 rad off on joint 3 from
    // exchange 100 on steps that joint's setpoint by about 0.5 rad in one tick; the limit given,
    // 100 rad/s, is four times this controller's own peak (26 rad/s).
    let limits =
        SafetyLimits { max_setpoint_rate_rad_s: MotionLimit::Limit(100.0), ..SafetyLimits::default() };
    let mut s =
        setup_with(thesis_pid_times(1.0), 0.5, CommandMode::Setpoint, limits, TrackerFault::None, 0.0);
    s.io.glitch = Some((100, 2, 0.04));
    let (report, _, _) = run(s, None);
    assert_eq!(report.stop.code, StopCode::JointSetpointRate, "{}", report.stop);
    assert_eq!((report.stop.index, report.stop.code.number()), (Some(2), 24));
    assert!(report.stop.tick >= 99 && report.stop.tick <= 101, "{}", report.stop);
    assert!(report.stop.value > 100.0, "{}", report.stop);
    assert_eq!(report.motion_limits.setpoint_rate_rad_s, 100.0);
    // Without the glitch the same run finishes.
    let s = setup_with(thesis_pid_times(1.0), 0.5, CommandMode::Setpoint, limits, TrackerFault::None, 0.0);
    let (report, _, _) = run(s, None);
    assert_eq!(report.stop.code, StopCode::Finished, "{}", report.stop);
}
