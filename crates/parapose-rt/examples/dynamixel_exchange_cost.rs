//! The cost of one `DynamixelActuators` exchange (Sync Write of six goal positions + Sync Read of six
//! present positions) over a pty against the Dynamixel emulator's six servos (its own thread,
//! `tests/support/dynamixel_bus.rs`), paced at 1 kHz; and the codec's own cost of one exchange's
//! bytes in memory (encode both instructions, decode six status packets). Prints one JSON line:
//! `round_trip_ns` (p50, p99, max: wall time of `exchange`, the emulator's answer included),
//! `driver_cpu_ns` (p50, p99: the calling thread's CPU time in `exchange`, its syscalls included),
//! `codec_ns` (p50, p99), and `wire_bytes` (one exchange on the line).
//!
//! `cargo run --release -p parapose-rt --example dynamixel_exchange_cost [-- EXCHANGES]`
//! (`benches/bench_dynamixel.py` runs it and prints the line time at 4 Mbit/s beside it).

#[path = "../tests/support/dynamixel_bus.rs"]
mod dynamixel_bus;

use parapose_core::protocol::dynamixel::{encode_status, encode_sync_read, encode_sync_write, PacketDecoder};
use parapose_rt::time::clock::monotonic_now_ns;
use parapose_rt::{ActuatorCommand, ActuatorIo, CommandMode};

const WARM_UP: usize = 200;
const PERIOD_NS: u64 = 1_000_000;

fn thread_cpu_ns() -> u64 {
    let mut ts = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: a valid out-pointer for the calling thread's CPU clock.
    unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64
}

fn quantiles(mut values: Vec<u64>) -> String {
    values.sort_unstable();
    let at = |q: f64| values[((values.len() - 1) as f64 * q).round() as usize];
    format!("{{\"p50\": {}, \"p99\": {}, \"max\": {}}}", at(0.5), at(0.99), at(1.0))
}

/// One exchange's bytes through the codec: both instructions encoded, six statuses decoded.
fn codec_once(ids: &[u8; 6], goals: &[i32; 6], statuses: &[u8], out: &mut [u8; 512]) -> usize {
    let write = encode_sync_write(116, 4, ids, goals, out).unwrap();
    let read = encode_sync_read(132, 4, ids, &mut out[write..]).unwrap();
    let mut decoder = PacketDecoder::default();
    let mut answered = 0;
    let mut rest = statuses;
    while !rest.is_empty() {
        let n = decoder.feed(rest);
        rest = &rest[n..];
        while let Some(packet) = decoder.next_packet() {
            let packet = packet.unwrap();
            let status = packet.status().unwrap();
            status.answer(ids[answered], 4).unwrap();
            answered += 1;
        }
    }
    assert_eq!(answered, 6);
    write + read
}

fn main() {
    let exchanges: usize =
        std::env::args().nth(1).map_or(5000, |n| n.parse().expect("EXCHANGES: an integer"));
    let bus = dynamixel_bus::Bus::start();
    let mut io = bus.config().open().expect("the emulated servos");
    let hold = io.read_state(20_000_000).expect("a first state").angles_rad;
    let mut round_trips_ns = Vec::with_capacity(exchanges);
    let mut cpu_ns = Vec::with_capacity(exchanges);
    let mut next_ns = monotonic_now_ns();
    for k in 0..WARM_UP + exchanges {
        let command = ActuatorCommand { sequence: k as u32 + 1, mode: CommandMode::Setpoint, values: hold };
        let (start_ns, start_cpu) = (monotonic_now_ns(), thread_cpu_ns());
        let reply = io.exchange(&command, 900_000);
        let (end_ns, end_cpu) = (monotonic_now_ns(), thread_cpu_ns());
        if k >= WARM_UP && reply.is_ok() {
            round_trips_ns.push(end_ns - start_ns);
            cpu_ns.push(end_cpu - start_cpu);
        }
        next_ns += PERIOD_NS;
        let now = monotonic_now_ns();
        if next_ns > now {
            std::thread::sleep(std::time::Duration::from_nanos(next_ns - now));
        }
    }
    let stats = io.stats();
    drop(io);
    bus.finish();
    // The codec alone, on the same bytes.
    let ids: [u8; 6] = std::array::from_fn(|k| 11 + k as u8);
    let goals: [i32; 6] = [2048, 2100, 1900, 3000, 1000, 2500];
    let mut statuses = Vec::new();
    for (id, goal) in ids.iter().zip(goals) {
        let mut one = [0u8; 32];
        let n = encode_status(*id, 0, &goal.to_le_bytes(), &mut one).unwrap();
        statuses.extend_from_slice(&one[..n]);
    }
    let mut out = [0u8; 512];
    let mut codec_ns = Vec::with_capacity(20_000);
    let mut instruction_bytes = 0;
    for _ in 0..20_000 {
        let start = monotonic_now_ns();
        instruction_bytes = std::hint::black_box(codec_once(&ids, &goals, &statuses, &mut out));
        codec_ns.push(monotonic_now_ns() - start);
    }
    println!(
        "{{\"exchanges\": {exchanges}, \"replied\": {}, \"timeouts\": {}, \"round_trip_ns\": {}, \"driver_cpu_ns\": {}, \"codec_ns\": {}, \"wire_bytes\": {}}}",
        round_trips_ns.len(),
        stats.timeouts,
        quantiles(round_trips_ns),
        quantiles(cpu_ns),
        quantiles(codec_ns),
        instruction_bytes + statuses.len()
    );
}
