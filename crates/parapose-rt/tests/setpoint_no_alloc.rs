//! A streamed run allocates nothing per datagram or per tick: the allocations of a run (the loop
//! thread, the stream's receiver thread and the sender's, all counted by the global counting
//! allocator) do not grow with its length and its number of datagrams — absolute targets, and
//! targets relative to the streamed tool pose (`relative_pose`: composed in every offer). Its own
//! test binary with one test, so nothing else allocates meanwhile.

#[path = "support/counting_allocator.rs"]
mod counting_allocator;
#[path = "support/stream_run.rs"]
mod stream_run;

use parapose_rt::control_loop::setpoint_follow::FollowLimits;
use parapose_rt::StopCode;
use stream_run::{home, path_script, StreamRun};

/// Allocations of a run of `duration_s` following a 1 kHz stream of a slow sine in x and y, with
/// a corrupt datagram and a duplicate every 100 ms, followed within `limits`.
fn allocations_of_a_streamed_run(duration_s: f64, limits: FollowLimits) -> u64 {
    let run = StreamRun::new(duration_s, limits);
    let (report, stats, _, allocations) = run.run_counted(
        |start_ns| {
            let mut script = path_script(start_ns, 0.0, duration_s, 1000.0, 1, |t| {
                let (s, c) = (2.0 * t).sin_cos();
                let mut pose = home();
                pose[0] += 2e-3 * s;
                pose[1] += 2e-3 * (c - 1.0);
                (pose, [4e-3 * c, -4e-3 * s, 0.0, 0.0, 0.0, 0.0])
            });
            for k in (50..script.len()).step_by(100) {
                let duplicate = script[k].clone();
                let mut corrupt = duplicate.clone();
                corrupt.1[40] ^= 0x10;
                script.extend([corrupt, duplicate]);
            }
            script.sort_by(|a, b| a.0.total_cmp(&b.0));
            script
        },
        counting_allocator::allocations,
    );
    assert_eq!(report.stop.code, StopCode::Finished, "{}", report.stop);
    assert!(stats.refused > 0 && stats.duplicates > 0 && stats.published > 100, "{stats:?}");
    allocations
}

#[test]
fn a_streamed_run_allocates_the_same_whatever_its_length() {
    // The platform 1 mm along the tool's x and 2 mm below it, yawed 0.01 rad.
    let relative =
        FollowLimits { relative_pose: Some([1e-3, 0.0, -2e-3, 0.0, 0.0, 0.01]), ..FollowLimits::default() };
    for limits in [FollowLimits::default(), relative] {
        allocations_of_a_streamed_run(0.2, limits);
        let short = allocations_of_a_streamed_run(0.2, limits);
        let long = allocations_of_a_streamed_run(0.6, limits);
        assert!(short > 0, "the counter counts (the loop thread itself allocates)");
        // The start-up of the sender's and the receiver's threads (a few allocations of the OS
        // thread's set-up) may fall on either side of the count's start: within 2. One allocation
        // per datagram or per tick would be 400 more.
        let more = long as i64 - short as i64;
        assert!(
            more.abs() <= 2,
            "400 more ticks and datagrams allocated {more} more times ({short} -> {long}), {limits:?}"
        );
    }
}
