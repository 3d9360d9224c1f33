//! `UdpActuators` against a robot on a loopback UDP socket (`support/udp_robot.rs`): the exchange,
//! stale and corrupt replies, a closed port, and a robot that stops answering mid-run, through
//! the `Runtime` (the run stops with `actuator_missed_reply` within two ticks).

mod support;

use std::net::UdpSocket;

use parapose_core::actuator::MotorModel;
use parapose_core::control::controller_preset;
use parapose_core::presets::thesis_spec;
use parapose_core::sim::{PlantActuators, TrackerParams};
use parapose_core::trajectory::ThesisTrajectory;
use parapose_core::{Pose, RobotModel};
use parapose_rt::drivers::udp_actuators::{UdpActuatorStats, UdpActuators};
use parapose_rt::{
    ActuatorCommand, ActuatorIo, CommandMode, Experiment, IoFault, RealtimeRequest, RunOptions, RunReport,
    Runtime, RuntimeConfig, SafetyLimits, SimulatedPlant, StopCode, TrajectoryClock,
};
use support::udp_robot::{spawn, Behaviour, Echo};

/// The exchange timeout of the tests that expect a reply, ns. Not what they test: long enough that
/// a loaded machine (a CI run, other builds) scheduling the robot thread late is not a missed reply
/// (20 ms failed once under a load of 7 on two cores).
const TIMEOUT_NS: u64 = 500_000_000;

fn command(sequence: u32) -> ActuatorCommand {
    let v = f64::from(sequence) * 1e-3;
    ActuatorCommand { sequence, mode: CommandMode::Setpoint, values: [v, -v, 2.0 * v, 0.1, -0.1, v] }
}

#[test]
fn each_exchange_returns_the_state_that_echoes_its_command() {
    let robot = spawn(Echo::default(), Behaviour::Normal);
    let mut io = UdpActuators::connect("127.0.0.1:0", robot.addr).unwrap();
    assert_eq!(io.read_state(TIMEOUT_NS).unwrap().angles_rad, [0.0; 6]);
    for sequence in 1..=300 {
        let sent = command(sequence);
        let state = io.exchange(&sent, TIMEOUT_NS).unwrap();
        assert_eq!(state.sequence, sequence);
        assert_eq!(state.angles_rad, sent.values);
        assert!(state.voltages_v.iter().all(|v| v.is_nan()), "the state datagram has no voltages");
        assert_eq!(state.flags, 0);
    }
    let expected = UdpActuatorStats { exchanges: 301, replies: 301, ..UdpActuatorStats::default() };
    assert_eq!(io.stats(), expected);
}

#[test]
fn stale_and_corrupt_replies_are_discarded_and_counted() {
    let robot = spawn(Echo::default(), Behaviour::NoiseFirst);
    let mut io = UdpActuators::connect("127.0.0.1:0", robot.addr).unwrap();
    for sequence in 1..=50 {
        let sent = command(sequence);
        assert_eq!(io.exchange(&sent, TIMEOUT_NS).unwrap().angles_rad, sent.values);
    }
    let stats = io.stats();
    assert_eq!((stats.replies, stats.timeouts), (50, 0));
    // Each reply is preceded by a corrupted copy and (from the second on) by the previous reply.
    assert_eq!(stats.corrupt, 50);
    assert_eq!(stats.stale, 49);
}

#[test]
fn only_corrupt_replies_are_a_missed_reply() {
    let robot = spawn(Echo::default(), Behaviour::OnlyCorrupt);
    let mut io = UdpActuators::connect("127.0.0.1:0", robot.addr).unwrap();
    // 200 ms: long enough for the corrupt reply to arrive on a loaded machine (5 ms was not, in
    // CI), and no valid reply ever comes, so the exchange still times out.
    assert_eq!(io.exchange(&command(1), 200_000_000), Err(IoFault::Timeout));
    let stats = io.stats();
    assert_eq!((stats.corrupt, stats.replies, stats.timeouts), (1, 0, 1));
}

#[test]
fn a_closed_port_is_a_missed_reply_and_counted_as_refused() {
    let port = UdpSocket::bind("127.0.0.1:0").unwrap().local_addr().unwrap(); // closed on drop
    let mut io = UdpActuators::connect("127.0.0.1:0", port).unwrap();
    for sequence in 1..=3 {
        assert_eq!(io.exchange(&command(sequence), 2_000_000), Err(IoFault::Timeout));
    }
    let stats = io.stats();
    assert_eq!((stats.timeouts, stats.replies), (3, 0));
    assert!(stats.refused >= 1, "{stats:?}");
}

#[test]
fn an_unresolvable_robot_address_is_a_clear_error() {
    let error = UdpActuators::connect("127.0.0.1:0", "no-such-host.invalid:47000").unwrap_err();
    let message = error.to_string();
    assert!(message.contains("robot address") && message.contains("no-such-host.invalid"), "{message}");
}

/// thesis-pi on thesis-experiment for `duration_s` at 500 Hz, the simulated plant (and its
/// tracker) behind a loopback robot that behaves as `behaviour`, stopping on `max_missed_replies`
/// missed replies in a row.
fn run_through_udp(
    duration_s: f64,
    behaviour: Behaviour,
    max_missed_replies: u32,
) -> (RunReport, UdpActuatorStats) {
    let model = RobotModel::new(&thesis_spec()).unwrap();
    let period_s = 2e-3;
    let samples = (duration_s / period_s).round() as usize + 1;
    let setpoints =
        (0..samples).map(|k| ThesisTrajectory::Experiment.pose_at(k as f64 * period_s).to_array()).collect();
    let experiment = Experiment {
        model: model.clone().into(),
        setpoints,
        controller: controller_preset("thesis-pi").unwrap(),
    };
    // A generous timeout inside the period: this 2-core machine is shared while tests run.
    let config = RuntimeConfig {
        period_s,
        exchange_timeout_s: 1.5e-3,
        realtime: RealtimeRequest::NONE,
        trajectory_clock: TrajectoryClock::Ticks,
        limits: SafetyLimits { max_missed_replies, ..SafetyLimits::default() },
        ..RuntimeConfig::default()
    };
    let runtime = Runtime::new(experiment, config).unwrap();
    let actuators = PlantActuators::spread(MotorModel::nominal_nonlinear(), 0.03, 5);
    let start = Pose::from_array(runtime.experiment().setpoints[0]);
    let plant =
        SimulatedPlant::new(model.into(), &actuators, &runtime.feedforward()[0], &start, period_s).unwrap();
    let (plant, mut tracker) = plant.with_tracker(TrackerParams::THESIS, 3).unwrap();
    let robot = spawn(plant, behaviour);
    let mut io = UdpActuators::connect("127.0.0.1:0", robot.addr).unwrap();
    // The robot's thread is up (the run's own query waits only the exchange timeout).
    io.read_state(200_000_000).unwrap();
    let report = runtime.run(&mut tracker, &mut io, RunOptions::default()).unwrap();
    (report, io.stats())
}

#[test]
fn a_run_through_udp_finishes() {
    // A robot thread late twice in a row on a loaded machine (two misses at tick 56 in a clean-clone
    // run beside other builds) is not what this checks: tolerate up to 50, as emulated runs do.
    let (report, stats) = run_through_udp(0.3, Behaviour::Normal, 50);
    assert_eq!(report.stop.code, StopCode::Finished, "{}", report.stop);
    // Two state queries, every command of the run and of the controlled stop.
    assert_eq!(stats.exchanges, report.commands_sent + 2);
    assert_eq!(stats.replies + stats.timeouts, stats.exchanges);
    assert!(report.missed_replies <= stats.timeouts);
}

#[test]
fn a_robot_that_stops_answering_stops_the_run_within_two_ticks() {
    let (report, stats) = run_through_udp(1.0, Behaviour::StopAfter(100), 2);
    assert_eq!(report.stop.code, StopCode::ActuatorMissedReply, "{}", report.stop);
    // The robot answered two queries and 100 commands; a reply later than the exchange timeout (a
    // loaded machine: 101 timely replies in one run in three there) is read as stale.
    assert_eq!(stats.replies + stats.stale, 102, "two queries and 100 commands: {stats:?}");
    // The first unanswered command is the 101st (tick 100); the second miss in a row stops.
    assert!(report.stop.tick <= 101, "stopped at tick {}", report.stop.tick);
}
