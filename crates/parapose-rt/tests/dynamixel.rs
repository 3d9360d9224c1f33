//! The Dynamixel driver against the Dynamixel emulator over a pty: it sets the servos up (position
//! mode, return delay 0, torque on), follows goal positions through the plant, and refuses or stops
//! on every bad input — a servo that does not answer, a wrong model number, a hardware error at
//! open or during the run, an error status, corrupt CRCs, a mapping of the wrong length — with
//! the servos' torque off afterwards.

#[path = "support/dynamixel_bus.rs"]
mod dynamixel_bus;

use std::sync::atomic::Ordering;

use dynamixel_bus::Bus;
use parapose_rt::drivers::dynamixel::{address, DynamixelJoint};
use parapose_rt::drivers::dynamixel_emulator::DynamixelEmulator;
use parapose_rt::drivers::dynamixel_setup::{DynamixelConfig, DynamixelOpenError};
use parapose_rt::drivers::io::{STATE_FLAG_AT_LIMIT, STATE_FLAG_FAULT};
use parapose_rt::{ActuatorCommand, ActuatorIo, CommandMode, IoFault};

const TIMEOUT_NS: u64 = 20_000_000;

fn torque_off_everywhere(emulator: &DynamixelEmulator) {
    for k in 0..6 {
        assert_eq!(emulator.table(k).unwrap().byte(address::TORQUE_ENABLE), 0, "servo of joint {}", k + 1);
    }
}

fn command(sequence: u32, values: [f64; 6]) -> ActuatorCommand {
    ActuatorCommand { sequence, mode: CommandMode::Setpoint, values }
}

#[test]
fn the_driver_sets_up_the_servos_and_the_plant_follows_the_goals() {
    let bus = Bus::start();
    let mut io = bus.config().open().unwrap();
    let start = io.read_state(TIMEOUT_NS).unwrap();
    assert_eq!(start.flags, 0);
    let goal: [f64; 6] = std::array::from_fn(|k| start.angles_rad[k] + 0.05);
    let mut last = start;
    // Real I/O, not timing, is under test: a loaded machine may starve the emulator's thread past
    // the timeout now and then (a missed reply, as the supervisor would count it).
    let mut missed = 0;
    for sequence in 1..=600 {
        match io.exchange(&command(sequence, goal), TIMEOUT_NS) {
            Ok(state) => {
                assert_eq!(state.sequence, sequence);
                last = state;
            }
            Err(IoFault::Timeout) => missed += 1,
            Err(fault) => panic!("exchange {sequence}: {fault}"),
        }
        std::thread::sleep(std::time::Duration::from_millis(1));
    }
    assert!(missed <= 6, "{missed} of 600 exchanges missed");
    let tick_rad = std::f64::consts::TAU / 4096.0;
    for (k, (angle, goal)) in last.angles_rad.iter().zip(goal).enumerate() {
        // Within a few ticks of the goal after 0.6 s (joint 3's 2:1 transmission halves a tick).
        assert!((angle - goal).abs() < 4.0 * tick_rad, "joint {}: {:?}", k + 1, last.angles_rad);
    }
    let stats = io.stats();
    assert_eq!((stats.replies + stats.timeouts, stats.timeouts), (601, missed));
    drop(io);
    let (emulator_stats, emulator) = bus.finish();
    assert_eq!(emulator_stats.bad_packets, 0);
    torque_off_everywhere(&emulator);
    for k in 0..6 {
        let table = emulator.table(k).unwrap();
        assert_eq!(table.byte(address::OPERATING_MODE), 3);
        assert_eq!(table.byte(address::RETURN_DELAY_TIME), 0);
    }
}

#[test]
fn a_goal_beyond_the_position_limits_is_clamped_and_flagged() {
    let bus = Bus::start();
    let mut io = bus.config().open().unwrap();
    let state = io.exchange(&command(1, [4.0; 6]), TIMEOUT_NS).unwrap();
    assert_ne!(state.flags & STATE_FLAG_AT_LIMIT, 0);
    assert_eq!(io.stats().clamped, 1);
    let voltage = ActuatorCommand { mode: CommandMode::Voltage, ..command(2, [0.0; 6]) };
    assert_eq!(io.exchange(&voltage, TIMEOUT_NS), Err(IoFault::Device));
    drop(io);
    bus.finish();
}

fn open_error(bus: &Bus, joints: Vec<DynamixelJoint>, model_number: u16) -> DynamixelOpenError {
    let config = DynamixelConfig { joints, model_number, ..bus.config() };
    config.open().unwrap_err()
}

#[test]
fn bad_set_ups_are_refused_before_motion_and_leave_the_torque_off() {
    let bus = Bus::start();
    let joints = dynamixel_bus::joints();
    // A servo that does not answer: id 7 is not on the bus.
    let mut wrong_id = joints.clone();
    wrong_id[4].id = 7;
    let error = open_error(&bus, wrong_id, 1020);
    assert_eq!(error.code(), "servo_no_answer", "{error}");
    assert!(error.to_string().contains("servo 7 (joint 5) does not answer Ping"), "{error}");
    // A wrong model number.
    let error = open_error(&bus, joints.clone(), 1060);
    assert_eq!(error.code(), "wrong_model");
    assert!(error.to_string().contains("is model 1020, the run file expects 1060"), "{error}");
    // Five joints.
    let error = open_error(&bus, joints[..5].to_vec(), 1020);
    assert_eq!(error.code(), "joint_count");
    // A duplicate id, a bad direction.
    let mut twice = joints.clone();
    twice[5].id = twice[0].id;
    assert!(open_error(&bus, twice, 1020).to_string().contains("is also joint 1's"));
    let mut sideways = joints.clone();
    sideways[1].direction = 0;
    assert_eq!(open_error(&bus, sideways, 1020).code(), "invalid_joint");
    // An error status on one servo.
    bus.faults.status_error[2].store(1, Ordering::Relaxed);
    let error = open_error(&bus, joints.clone(), 1020);
    assert_eq!(error.code(), "servo_refused", "{error}");
    assert!(error.to_string().contains("status_result_fail"), "{error}");
    bus.faults.status_error[2].store(0, Ordering::Relaxed);
    // Corrupt statuses.
    bus.faults.corrupt_every.store(1, Ordering::Relaxed);
    let error = open_error(&bus, joints.clone(), 1020);
    assert!(error.to_string().contains("crc_mismatch"), "{error}");
    bus.faults.corrupt_every.store(0, Ordering::Relaxed);
    // A hardware error latched.
    bus.faults.hardware_error[3].store(0x04, Ordering::Relaxed);
    std::thread::sleep(std::time::Duration::from_millis(20));
    let error = open_error(&bus, joints, 1020);
    assert_eq!(error.code(), "hardware_error", "{error}");
    assert!(error.to_string().contains("overheating"), "{error}");
    let (_, emulator) = bus.finish();
    torque_off_everywhere(&emulator);
}

#[test]
fn faults_during_the_run_are_missed_replies_or_an_actuator_fault() {
    let bus = Bus::start();
    let mut io = bus.config().open().unwrap();
    let hold = io.read_state(TIMEOUT_NS).unwrap().angles_rad;
    // Every status corrupt: a missed reply.
    bus.faults.corrupt_every.store(1, Ordering::Relaxed);
    assert_eq!(io.exchange(&command(1, hold), TIMEOUT_NS), Err(IoFault::Timeout));
    bus.faults.corrupt_every.store(0, Ordering::Relaxed);
    assert!(io.exchange(&command(2, hold), TIMEOUT_NS).is_ok());
    // A mute servo: a missed reply.
    bus.faults.mute[5].store(true, Ordering::Relaxed);
    assert_eq!(io.exchange(&command(3, hold), 5_000_000), Err(IoFault::Timeout));
    bus.faults.mute[5].store(false, Ordering::Relaxed);
    // An error status: a missed reply.
    bus.faults.status_error[0].store(4, Ordering::Relaxed);
    assert_eq!(io.exchange(&command(4, hold), TIMEOUT_NS), Err(IoFault::Timeout));
    bus.faults.status_error[0].store(0, Ordering::Relaxed);
    // A hardware error: the alert bit → the fault flag.
    bus.faults.hardware_error[1].store(0x20, Ordering::Relaxed);
    std::thread::sleep(std::time::Duration::from_millis(20));
    let state = io.exchange(&command(5, hold), TIMEOUT_NS).unwrap();
    assert_ne!(state.flags & STATE_FLAG_FAULT, 0);
    let stats = io.stats();
    assert_eq!((stats.timeouts, stats.alerts), (3, 1), "{stats:?}");
    assert!(stats.corrupt >= 1 && stats.status_errors >= 1, "{stats:?}");
    drop(io);
    let (_, emulator) = bus.finish();
    torque_off_everywhere(&emulator);
}
