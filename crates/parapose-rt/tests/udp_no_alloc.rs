//! `UdpActuators::exchange` allocates nothing: a counting global allocator over many exchanges
//! with a loopback robot (its own test binary with one test, so nothing else allocates
//! meanwhile; the echo robot's loop allocates nothing either; the harness's thread, which on a
//! loaded machine makes its first allocations only once the test runs, is not counted: see
//! `support/counting_allocator.rs`).

mod support;

use parapose_rt::drivers::udp_actuators::UdpActuators;
use parapose_rt::{ActuatorCommand, ActuatorIo, CommandMode};
use support::udp_robot::{spawn, Behaviour, Echo};

#[path = "support/counting_allocator.rs"]
mod counting_allocator;

#[test]
fn exchanges_allocate_nothing() {
    let robot = spawn(Echo::default(), Behaviour::NoiseFirst);
    let mut io = UdpActuators::connect("127.0.0.1:0", robot.addr).unwrap();
    let mut exchange = |sequence: u32| {
        let command = ActuatorCommand { sequence, mode: CommandMode::Setpoint, values: [0.01; 6] };
        // A wait bound, not a timing check: the echo robot's thread may wait its turn for a CPU.
        io.exchange(&command, 1_000_000_000).unwrap();
    };
    exchange(1);
    let before = counting_allocator::allocations();
    for sequence in 2..=2000 {
        exchange(sequence);
    }
    let after = counting_allocator::allocations();
    // Corrupt and stale replies were discarded on the way (the refusal path allocates nothing).
    assert!(io.stats().corrupt >= 2000 && io.stats().stale >= 1999, "{:?}", io.stats());
    assert_eq!(after - before, 0, "2000 exchanges allocated {} times", after - before);
}
