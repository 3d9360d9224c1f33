//! `UdpActuators::exchange` allocates nothing: a counting global allocator over many exchanges
//! with a loopback robot (its own test binary with one test, so nothing else allocates
//! meanwhile; the echo robot's loop allocates nothing either).

mod support;

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicU64, Ordering};

use parapose_rt::udp_actuators::UdpActuators;
use parapose_rt::{ActuatorCommand, ActuatorIo, CommandMode};
use support::udp_robot::{spawn, Behaviour, Echo};

struct Counting;

static ALLOCATIONS: AtomicU64 = AtomicU64::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn exchanges_allocate_nothing() {
    let robot = spawn(Echo::default(), Behaviour::NoiseFirst);
    let mut io = UdpActuators::connect("127.0.0.1:0", robot.addr).unwrap();
    let mut exchange = |sequence: u32| {
        let command = ActuatorCommand { sequence, mode: CommandMode::Setpoint, values: [0.01; 6] };
        io.exchange(&command, 50_000_000).unwrap();
    };
    exchange(1);
    let before = ALLOCATIONS.load(Ordering::SeqCst);
    for sequence in 2..=2000 {
        exchange(sequence);
    }
    let after = ALLOCATIONS.load(Ordering::SeqCst);
    // Corrupt and stale replies were discarded on the way (the refusal path allocates nothing).
    assert!(io.stats().corrupt >= 2000 && io.stats().stale >= 1999, "{:?}", io.stats());
    assert_eq!(after - before, 0, "2000 exchanges allocated {} times", after - before);
}
