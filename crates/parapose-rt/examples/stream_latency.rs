//! The latency a streamed setpoint gets from Parapose (issue 17's bench): over loopback, at a
//! 1 kHz and a 50 Hz stream,
//!
//! - **floor**: a plain `std` UDP socket's send → `recv` return (no Parapose: the physical limit
//!   of the path on this machine);
//! - **visible**: send → the loop's [`SetpointSource`] sees the setpoint (the receiver thread's
//!   decode, checks, clock mapping and publish, and the slot);
//! - **follow**: the tick's work on it, the follower's `offer` (IK and joint-speed checks) and
//!   `step` (extrapolation, the jerk-limited filter), per tick;
//!
//! and the latency **added** by Parapose = visible − floor + follow (medians). The tick's own wait
//! for its deadline (up to one period) is not counted: it is the loop rate's, not the stream's.
//!
//! Then the whole loop (1 kHz, the simulated plant, `tests/support/stream_run.rs`) follows a
//! 1 kHz and a 50 Hz stream for 3 s each, and without a stream: its overruns, skipped deadlines and
//! compute time per tick (without SCHED_FIFO unless granted: on a loaded machine the overruns are
//! the machine's, as the run without a stream shows).
//!
//! `cargo run --release -p parapose-rt --example stream_latency`

#[path = "../tests/support/stream_run.rs"]
#[allow(dead_code)] // the tests' helpers this bench does not use
mod stream_run;

use std::net::UdpSocket;
use std::time::Duration;

use parapose_core::presets::thesis_spec;
use parapose_core::protocol::{PoseBounds, SetpointDatagram, SETPOINT_DATAGRAM_LEN};
use parapose_core::RobotModel;
use parapose_rt::control_loop::setpoint_follow::{FollowLimits, SetpointFollower};
use parapose_rt::drivers::setpoint_stream::{SetpointStream, SetpointStreamTiming};
use parapose_rt::time::clock::monotonic_now_ns;

/// Setpoints per stream measured (after a warm-up of a tenth as many).
const COUNT: [(f64, usize); 2] = [(1000.0, 3000), (50.0, 250)];

fn percentile(values: &mut [u64], q: f64) -> f64 {
    values.sort_unstable();
    values[((values.len() - 1) as f64 * q).round() as usize] as f64 / 1e3
}

/// The pose of setpoint `k`: a slow circle of 2 mm in x, y.
fn pose(home: [f64; 6], k: usize, rate_hz: f64) -> [f64; 6] {
    let (s, c) = (2.0 * k as f64 / rate_hz).sin_cos();
    let mut p = home;
    p[0] += 2e-3 * s;
    p[1] += 2e-3 * (c - 1.0);
    p
}

/// Sends `count` setpoints at `rate_hz` from a thread, each stamped with its send time.
fn send_stream(
    to: std::net::SocketAddr,
    rate_hz: f64,
    count: usize,
    home: [f64; 6],
) -> std::thread::JoinHandle<()> {
    let socket = UdpSocket::bind("127.0.0.1:0").expect("a loopback socket");
    std::thread::spawn(move || {
        let start_ns = monotonic_now_ns();
        for k in 0..count {
            let due_ns = start_ns + (k as f64 / rate_hz * 1e9) as u64;
            let now = monotonic_now_ns();
            if due_ns > now {
                std::thread::sleep(Duration::from_nanos(due_ns - now));
            }
            let mut out = [0u8; SETPOINT_DATAGRAM_LEN];
            let datagram =
                SetpointDatagram::new(k as u64 + 1, monotonic_now_ns(), pose(home, k, rate_hz), None);
            datagram.encode(&mut out).expect("finite");
            socket.send_to(&out, to).expect("sent");
        }
    })
}

/// The floor: send → `recv` of a plain socket, ns per setpoint.
fn floor(rate_hz: f64, count: usize, home: [f64; 6]) -> Vec<u64> {
    let socket = UdpSocket::bind("127.0.0.1:0").expect("a loopback socket");
    let sender = send_stream(socket.local_addr().expect("bound"), rate_hz, count, home);
    let mut buffer = [0u8; 256];
    let mut latencies = Vec::with_capacity(count);
    for _ in 0..count {
        let len = socket.recv(&mut buffer).expect("a datagram");
        let arrival = monotonic_now_ns();
        let datagram = SetpointDatagram::decode(&buffer[..len], &PoseBounds::DEFAULT).expect("valid");
        latencies.push(arrival - datagram.sender_time_ns);
    }
    sender.join().expect("the sender");
    latencies
}

/// Parapose: send → visible in the source, and the follower's work per tick, ns.
fn parapose(rate_hz: f64, count: usize, model: &RobotModel) -> (Vec<u64>, Vec<u64>) {
    let model = &parapose_core::legs::ParallelRobot::Rss(model.clone());
    let home = model.home().to_array();
    let stream = SetpointStream::spawn("127.0.0.1:0", PoseBounds::DEFAULT, SetpointStreamTiming::default())
        .expect("a receiver");
    let mut source = stream.source();
    let limits = FollowLimits { stale_after_s: 1.0, lost_after_s: 2.0, ..FollowLimits::default() };
    let mut follower = SetpointFollower::new(limits, 1e-3, home, monotonic_now_ns());
    let sender = send_stream(stream.local_addr(), rate_hz, count, home);
    let (mut visible, mut follow) = (Vec::with_capacity(count), Vec::with_capacity(count));
    let mut seen = 0;
    while seen < count as u64 {
        let Some(target) = source.latest() else { continue };
        if target.sequence == seen {
            std::hint::spin_loop();
            continue;
        }
        let now = monotonic_now_ns();
        seen = target.sequence;
        // The sender stamped its send time on this machine's clock, which the receiver mapped by
        // its offset (the fastest datagram's latency, here): the send time is the mapped one
        // less the offset.
        let send_ns = target.time_ns.saturating_sub(stream.stats().clock_offset_ns.max(0) as u64);
        visible.push(now.saturating_sub(send_ns));
        let start = monotonic_now_ns();
        let _ = follower.offer(model, &target);
        let _ = follower.step(model, start);
        follow.push(monotonic_now_ns() - start);
    }
    sender.join().expect("the sender");
    (visible, follow)
}

/// The loop following a stream of a slow 2 mm circle at `rate_hz` for 3 s.
fn follow_in_the_loop(rate_hz: f64) {
    let run = stream_run::StreamRun::new(3.0, FollowLimits::default());
    let (report, stats, _) = run.run(|start_ns| {
        stream_run::path_script(start_ns, 0.0, 3.0, rate_hz, 1, |t| {
            let (s, c) = (2.0 * t).sin_cos();
            let mut pose = stream_run::home();
            pose[0] += 2e-3 * s;
            pose[1] += 2e-3 * (c - 1.0);
            (pose, [4e-3 * c, -4e-3 * s, 0.0, 0.0, 0.0, 0.0])
        })
    });
    let t = &report.timing;
    println!(
        "loop at 1 kHz following a {rate_hz:.0} Hz stream, 3 s: stop {}, {} ticks, {} overruns, {} skipped deadlines, \
         compute per tick median {:.1} µs p99 {:.1} µs; {} setpoints published, {} accepted",
        report.stop.code,
        t.ticks,
        t.overruns,
        t.skipped_deadlines,
        t.compute.p50_ns as f64 / 1e3,
        t.compute.p99_ns as f64 / 1e3,
        stats.published,
        report.stream.map_or(0, |c| c.accepted),
    );
}

fn main() {
    let model = RobotModel::new(&thesis_spec()).expect("the thesis robot");
    for (rate_hz, count) in COUNT {
        let warm = count / 10;
        let mut floor_ns = floor(rate_hz, count + warm, model.home().to_array()).split_off(warm);
        let (visible, follow) = parapose(rate_hz, count + warm, &model);
        let (mut visible_ns, mut follow_ns) = (visible[warm..].to_vec(), follow[warm..].to_vec());
        let (floor_median, visible_median, follow_median) = (
            percentile(&mut floor_ns, 0.5),
            percentile(&mut visible_ns, 0.5),
            percentile(&mut follow_ns, 0.5),
        );
        let added = visible_median - floor_median + follow_median;
        println!(
            "{rate_hz:>6.0} Hz, {count} setpoints: floor (plain socket) median {floor_median:.1} µs p99 {:.1}; \
             visible median {visible_median:.1} µs p99 {:.1}; follow per tick median {follow_median:.1} µs p99 {:.1}; \
             added by Parapose {added:.1} µs (target <= 100 µs), visible/floor {:.2}",
            percentile(&mut floor_ns, 0.99),
            percentile(&mut visible_ns, 0.99),
            percentile(&mut follow_ns, 0.99),
            visible_median / floor_median,
        );
    }
    loop_without_a_stream();
    for rate_hz in [1000.0, 50.0] {
        follow_in_the_loop(rate_hz);
    }
}

/// The same loop holding its start pose without a stream: the machine's own overruns beside the
/// streamed runs'.
fn loop_without_a_stream() {
    let mut run = stream_run::StreamRun::new(3.0, FollowLimits::default());
    let options = parapose_rt::RunOptions { initial_state_wait_s: 0.0, ..parapose_rt::RunOptions::default() };
    let report = run.runtime.run(&mut run.tracker, &mut run.io, options).expect("a run");
    let t = &report.timing;
    println!(
        "loop at 1 kHz without a stream, 3 s: {} ticks, {} overruns, {} skipped deadlines, compute per tick \
         median {:.1} µs p99 {:.1} µs",
        t.ticks,
        t.overruns,
        t.skipped_deadlines,
        t.compute.p50_ns as f64 / 1e3,
        t.compute.p99_ns as f64 / 1e3,
    );
}
