//! The robot emulator over loopback UDP: a test socket sends actuator commands and checks the
//! replies (sequence echoed, angles moving towards the setpoint, flags), corrupt datagrams are
//! refused and counted, and the side channel's pose datagrams decode to the plant's FK.

use std::net::{SocketAddr, UdpSocket};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::thread;
use std::time::Duration;

use parapose_core::actuator::MotorModel;
use parapose_core::kinematics::{forward_kinematics, inverse_kinematics, FkOptions};
use parapose_core::presets::thesis_spec;
use parapose_core::protocol::{
    ActuatorCommand, ActuatorState, CommandMode, PoseBounds, PoseDatagram, StateFlags, ACTUATOR_COMMAND_LEN,
};
use parapose_core::sim::PlantActuators;
use parapose_core::{Pose, RobotModel, LEG_COUNT};
use parapose_rt::drivers::emulator::{EmulatorConfig, EmulatorError, EmulatorStats, RobotEmulator};

fn plant() -> RobotModel {
    RobotModel::new(&thesis_spec()).unwrap()
}

fn loopback() -> SocketAddr {
    "127.0.0.1:0".parse().unwrap()
}

/// An emulator running in its own thread; `finish` stops it and returns its stats.
struct Running {
    address: SocketAddr,
    stop: Arc<AtomicBool>,
    handle: thread::JoinHandle<(EmulatorStats, RobotEmulator)>,
}

impl Running {
    fn start(config: EmulatorConfig) -> Self {
        let actuators = PlantActuators::spread(MotorModel::nominal_linear(), 0.0, 3);
        let mut emulator = RobotEmulator::new(plant().into(), &actuators, loopback(), &config).unwrap();
        let address = emulator.address().unwrap();
        let stop = Arc::new(AtomicBool::new(false));
        let flag = stop.clone();
        let handle = thread::spawn(move || (emulator.run(&flag, None), emulator));
        Self { address, stop, handle }
    }

    fn finish(self) -> (EmulatorStats, RobotEmulator) {
        self.stop.store(true, Ordering::Relaxed);
        self.handle.join().unwrap()
    }
}

fn client(to: SocketAddr) -> UdpSocket {
    let socket = UdpSocket::bind(loopback()).unwrap();
    socket.connect(to).unwrap();
    socket.set_read_timeout(Some(Duration::from_secs(1))).unwrap();
    socket
}

fn exchange(socket: &UdpSocket, command: &ActuatorCommand) -> ActuatorState {
    let mut out = [0u8; ACTUATOR_COMMAND_LEN];
    command.encode(&mut out).unwrap();
    socket.send(&out).unwrap();
    let mut buffer = [0u8; 128];
    let length = socket.recv(&mut buffer).expect("a reply within 1 s");
    ActuatorState::decode(&buffer[..length]).unwrap()
}

#[test]
fn replies_echo_the_sequence_and_the_angles_follow_the_setpoint() {
    let running = Running::start(EmulatorConfig { watchdog_s: f64::INFINITY, ..EmulatorConfig::default() });
    let socket = client(running.address);
    let model = plant();
    let home = model.home();
    let rest = inverse_kinematics(&model, &home).angles_rad;
    let mut target_pose = home.to_array();
    target_pose[2] += 0.005; // 5 mm up
    let target = inverse_kinematics(&model, &Pose::from_array(target_pose)).angles_rad;
    let first =
        exchange(&socket, &ActuatorCommand { sequence: 1000, mode: CommandMode::Setpoint, values: rest });
    assert_eq!(first.sequence, 1000);
    for (measured, expected) in first.joint_angles_rad.iter().zip(rest) {
        assert!((measured - expected).abs() < 1e-9, "at rest at home: {measured} vs {expected}");
    }
    let mut last = first;
    for k in 0..400u64 {
        let sequence = 2000 + k;
        let state =
            exchange(&socket, &ActuatorCommand { sequence, mode: CommandMode::Setpoint, values: target });
        assert_eq!(state.sequence, sequence);
        assert_eq!(state.flags, StateFlags::NONE);
        last = state;
        thread::sleep(Duration::from_micros(500));
    }
    let (stats, emulator) = running.finish();
    // ≥ 0.2 s of the nominal servo towards a step of tens of mrad: more than half-way there.
    let start_error: f64 = rest.iter().zip(target).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
    let end_error: f64 =
        last.joint_angles_rad.iter().zip(target).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
    assert!(start_error > 1e-3, "the step is {start_error} rad");
    assert!(end_error < 0.5 * start_error, "{end_error} rad left of {start_error}");
    // The plant's pose is the FK of its true angles, and moved up.
    let fk =
        forward_kinematics(&model, &emulator.plant().true_angles(), &home, &FkOptions::default()).unwrap();
    assert!((fk.pose.to_array()[2] - emulator.plant().true_pose().to_array()[2]).abs() < 1e-9);
    assert!(
        emulator.plant().true_pose().to_array()[2] > home.to_array()[2] + 0.0025,
        "moved up more than half-way"
    );
    assert_eq!(stats.commands, 401);
    assert_eq!(stats.replies, 401);
    assert_eq!(stats.bad_datagrams, 0);
    assert!(stats.timing.ticks + stats.timing.skipped_deadlines >= 200, "0.2 s at least: {stats:?}");
    assert!(emulator.plant().steps() as u64 >= stats.timing.ticks, "one plant step per tick at least");
}

#[test]
fn corrupt_datagrams_are_refused_and_counted_and_voltages_move_the_joints() {
    let running = Running::start(EmulatorConfig::default());
    let socket = client(running.address);
    let command = ActuatorCommand { sequence: 7, mode: CommandMode::Voltage, values: [1.0; LEG_COUNT] };
    let mut good = [0u8; ACTUATOR_COMMAND_LEN];
    command.encode(&mut good).unwrap();
    let mut flipped = good;
    flipped[20] ^= 0x04; // CRC mismatch
    for bad in [&flipped[..], &good[..40], b"hello".as_slice(), &[0u8; 300][..]] {
        socket.send(bad).unwrap();
    }
    let before = exchange(&socket, &command);
    assert_eq!(before.sequence, 7, "the valid command after the bad ones is answered, not the bad ones");
    thread::sleep(Duration::from_millis(50));
    let after = exchange(&socket, &ActuatorCommand { sequence: 8, ..command });
    assert_eq!(after.sequence, 8);
    for (b, a) in before.joint_angles_rad.iter().zip(after.joint_angles_rad) {
        assert!(a > b + 1e-4, "+1 V turns every joint forwards: {b} → {a}");
    }
    let (stats, _) = running.finish();
    let realtime = stats.realtime.expect("a run reports what the OS gave");
    assert_eq!(realtime.fifo.name(), "not_requested");
    assert_eq!(stats.bad_datagrams, 4);
    assert_eq!(stats.commands, 2);
}

#[test]
fn the_watchdog_stops_the_robot_and_a_new_command_resumes_it() {
    let running = Running::start(EmulatorConfig { watchdog_s: 0.02, ..EmulatorConfig::default() });
    let socket = client(running.address);
    let command = ActuatorCommand { sequence: 1, mode: CommandMode::Voltage, values: [0.5; LEG_COUNT] };
    assert_eq!(exchange(&socket, &command).flags, StateFlags::NONE);
    thread::sleep(Duration::from_millis(60));
    let stopped = exchange(&socket, &ActuatorCommand { sequence: 2, ..command });
    assert!(stopped.flags.contains(StateFlags::STOPPED), "{:?}", stopped.flags);
    let resumed = exchange(&socket, &ActuatorCommand { sequence: 3, ..command });
    assert!(!resumed.flags.contains(StateFlags::STOPPED));
    let (stats, _) = running.finish();
    assert_eq!(stats.watchdog_stops, 1);
}

#[test]
fn out_of_limit_setpoints_are_clamped_and_flagged() {
    let running = Running::start(EmulatorConfig::default());
    let socket = client(running.address);
    let state = exchange(
        &socket,
        &ActuatorCommand { sequence: 1, mode: CommandMode::Setpoint, values: [3.0; LEG_COUNT] },
    );
    assert!(state.flags.contains(StateFlags::AT_LIMIT), "{:?}", state.flags);
    let (stats, _) = running.finish();
    assert_eq!(stats.clamped_commands, 1);
}

#[test]
fn the_side_channel_carries_the_true_pose_every_tick() {
    let listener = UdpSocket::bind(loopback()).unwrap();
    listener.set_read_timeout(Some(Duration::from_secs(1))).unwrap();
    let config =
        EmulatorConfig { pose_to: Some(listener.local_addr().unwrap()), ..EmulatorConfig::default() };
    let running = Running::start(config);
    let mut buffer = [0u8; 128];
    let mut received = Vec::new();
    while received.len() < 50 {
        let length = listener.recv(&mut buffer).expect("pose datagrams within 1 s");
        received.push(PoseDatagram::decode(&buffer[..length], &PoseBounds::DEFAULT).unwrap());
    }
    let (stats, emulator) = running.finish();
    let home = plant().home().to_array();
    for pair in received.windows(2) {
        assert_eq!(pair[1].sequence, pair[0].sequence + 1);
        assert!(pair[1].capture_time_ns > pair[0].capture_time_ns);
    }
    for datagram in &received {
        for (value, expected) in datagram.pose.iter().zip(home) {
            assert!((value - expected).abs() < 1e-9, "at rest at home");
        }
    }
    assert!(stats.pose_datagrams >= 50);
    assert!(emulator.plant().steps() as u64 >= stats.timing.ticks);
}

#[test]
fn bad_settings_are_refused() {
    let actuators = PlantActuators::spread(MotorModel::nominal_linear(), 0.0, 3);
    let build =
        |config: EmulatorConfig| RobotEmulator::new(plant().into(), &actuators, loopback(), &config).err();
    assert!(matches!(
        build(EmulatorConfig { rate_hz: 0.0, ..EmulatorConfig::default() }),
        Some(EmulatorError::Rate(_))
    ));
    assert!(matches!(
        build(EmulatorConfig { watchdog_s: -1.0, ..EmulatorConfig::default() }),
        Some(EmulatorError::Watchdog(_))
    ));
    let taken = UdpSocket::bind(loopback()).unwrap();
    let error = RobotEmulator::new(
        plant().into(),
        &actuators,
        taken.local_addr().unwrap(),
        &EmulatorConfig::default(),
    )
    .err()
    .unwrap();
    assert!(error.to_string().contains("cannot bind"), "{error}");
}

#[test]
fn a_state_query_is_answered_and_not_applied() {
    let running = Running::start(EmulatorConfig { watchdog_s: f64::INFINITY, ..EmulatorConfig::default() });
    let socket = client(running.address);
    let model = plant();
    let rest = inverse_kinematics(&model, &model.home()).angles_rad;
    // A query carrying absurd voltages: answered with sequence 0, nothing applied.
    for _ in 0..50 {
        let state =
            exchange(&socket, &ActuatorCommand { sequence: 0, mode: CommandMode::Voltage, values: [9.0; 6] });
        assert_eq!(state.sequence, 0);
        thread::sleep(Duration::from_millis(1));
    }
    let (stats, emulator) = running.finish();
    assert_eq!((stats.queries, stats.commands), (50, 0));
    for (angle, expected) in emulator.plant().true_angles().iter().zip(rest) {
        assert!((angle - expected).abs() < 1e-9, "still at rest: {angle} vs {expected}");
    }
}
