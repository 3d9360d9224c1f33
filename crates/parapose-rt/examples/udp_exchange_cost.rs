//! The cost of one `UdpActuators` exchange over loopback: command sent, state received and
//! decoded, against a robot thread that echoes (`tests/support/udp_robot.rs`). Prints the
//! median, p99 and max round trip over `EXCHANGES` exchanges (after a warm-up).
//!
//! `cargo run --release -p parapose-rt --example udp_exchange_cost`

#[path = "../tests/support/udp_robot.rs"]
mod udp_robot;

use parapose_rt::drivers::udp_actuators::UdpActuators;
use parapose_rt::time::clock::monotonic_now_ns;
use parapose_rt::{ActuatorCommand, ActuatorIo, CommandMode};
use udp_robot::{spawn, Behaviour, Echo};

const EXCHANGES: usize = 5000;
const WARM_UP: usize = 200;

fn main() {
    let robot = spawn(Echo::default(), Behaviour::Normal);
    let mut io = UdpActuators::connect("127.0.0.1:0", robot.addr).expect("a loopback socket");
    let mut round_trips_ns = Vec::with_capacity(EXCHANGES);
    for k in 0..WARM_UP + EXCHANGES {
        let command =
            ActuatorCommand { sequence: k as u32 + 1, mode: CommandMode::Setpoint, values: [0.01; 6] };
        let start_ns = monotonic_now_ns();
        let reply = io.exchange(&command, 10_000_000);
        let elapsed_ns = monotonic_now_ns() - start_ns;
        reply.expect("a reply within 10 ms");
        if k >= WARM_UP {
            round_trips_ns.push(elapsed_ns);
        }
    }
    round_trips_ns.sort_unstable();
    let at = |q: f64| round_trips_ns[((round_trips_ns.len() - 1) as f64 * q).round() as usize] as f64 / 1e3;
    println!(
        "UdpActuators exchange over loopback, {EXCHANGES} exchanges: median {:.1} µs, p99 {:.1} µs, max {:.1} µs",
        at(0.5),
        at(0.99),
        at(1.0)
    );
    println!("{:?}", io.stats());
}
