//! `DynamixelActuators::exchange` allocates nothing: a counting global allocator over many
//! exchanges with the Dynamixel emulator on a pty (its own test binary with one test; the
//! emulator's loop in its thread allocates nothing per packet either, so the count is the
//! driver's and the emulator's together).

#[path = "support/dynamixel_bus.rs"]
mod dynamixel_bus;

#[path = "support/counting_allocator.rs"]
mod counting_allocator;

use parapose_rt::{ActuatorCommand, ActuatorIo, CommandMode};

#[test]
fn exchanges_allocate_nothing() {
    let bus = dynamixel_bus::Bus::start();
    let mut io = bus.config().open().unwrap();
    let hold = io.read_state(20_000_000).unwrap().angles_rad;
    let mut exchange = |sequence: u32| {
        let command = ActuatorCommand { sequence, mode: CommandMode::Setpoint, values: hold };
        io.exchange(&command, 20_000_000).unwrap();
    };
    exchange(1);
    let before = counting_allocator::allocations();
    for sequence in 2..=1000 {
        exchange(sequence);
    }
    let after = counting_allocator::allocations();
    assert_eq!(after - before, 0, "999 exchanges allocated {} times", after - before);
    drop(io);
    bus.finish();
}
