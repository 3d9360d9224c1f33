//! Streamed setpoints end to end through a real loopback socket: the receiver
//! (`drivers/setpoint_stream.rs`) and the loop's follower (`control_loop/setpoint_follow.rs`) on
//! the simulated plant. A stream is followed (the platform ends on the sender's last pose);
//! corrupt, duplicated, out-of-order, late datagrams and a jump of the sender's clock are counted
//! and never used; targets out of reach or too fast are refused and held over; a stream that
//! stops holds then stops with `setpoint_stream_lost`; one whose every target is refused stops
//! with `setpoint_refused`.

#[path = "support/stream_run.rs"]
mod stream_run;

use parapose_rt::control_loop::setpoint_follow::FollowLimits;
use parapose_rt::StopCode;
use stream_run::{home, path_script, setpoint, StreamRun, SENDER_CLOCK_AHEAD_NS};

/// x ramps by `amplitude_m` over `ramp_s` from `start_s` (smoothly: a half cosine), then holds.
fn ramp(amplitude_m: f64, start_s: f64, ramp_s: f64) -> impl Fn(f64) -> ([f64; 6], [f64; 6]) {
    move |t| {
        let phase = ((t - start_s) / ramp_s).clamp(0.0, 1.0) * std::f64::consts::PI;
        let mut pose = home();
        pose[0] += amplitude_m * (1.0 - phase.cos()) / 2.0;
        let mut velocity = [0.0; 6];
        if (0.0..1.0).contains(&((t - start_s) / ramp_s)) {
            velocity[0] = amplitude_m * phase.sin() * std::f64::consts::PI / (2.0 * ramp_s);
        }
        (pose, velocity)
    }
}

/// The true x stayed within `[-0.5, 8]` mm of home (a 5 mm path under thesis-pi's overshoot; a
/// 30 mm target would have gone far beyond).
fn assert_x_stayed_near_the_path(poses: &[[f64; 6]]) {
    let x = poses.iter().map(|p| (p[0] - home()[0]) * 1e3);
    let (low, high) = (x.clone().fold(f64::INFINITY, f64::min), x.fold(f64::NEG_INFINITY, f64::max));
    assert!(low > -0.5 && high < 8.0, "x went over [{low}, {high}] mm");
}

/// The last true pose's x is within 1 mm of `x_m` from home (thesis-pi's steady-state error).
fn assert_ended_at_x(poses: &[[f64; 6]], x_m: f64) {
    let x_m_found = poses.last().unwrap()[0] - home()[0];
    assert!((x_m_found - x_m).abs() < 1e-3, "ended at x = {} mm", x_m_found * 1e3);
}

#[test]
fn a_stream_is_followed_to_the_senders_last_pose() {
    let run = StreamRun::new(1.0, FollowLimits::default());
    let (report, stats, poses) =
        run.run(|start_ns| path_script(start_ns, 0.0, 0.9, 200.0, 1, ramp(5e-3, 0.1, 0.4)));
    assert_eq!(report.stop.code, StopCode::Finished, "{}", report.stop);
    let counts = report.stream.unwrap();
    assert!(stats.published >= 170 && counts.accepted >= 170, "{stats:?} {counts:?}");
    assert_eq!((stats.refused, stats.duplicates, stats.out_of_order, stats.clock_jumps), (0, 0, 0, 0));
    assert_eq!((counts.unreachable, counts.too_fast), (0, 0));
    // The sender's clock is 123 s ahead: the offset found is that, within the loopback's latency.
    let offset_error_ns = stats.clock_offset_ns + SENDER_CLOCK_AHEAD_NS as i64;
    assert!((0..20_000_000).contains(&offset_error_ns), "{stats:?}");
    // The true pose under thesis-pi on the nonlinear plant: its overshoot and steady-state error
    // are the controller's (the follower's own setpoints neither overshoot nor miss the end:
    // tests/setpoint_follow.rs).
    assert_ended_at_x(&poses, 5e-3);
    assert_x_stayed_near_the_path(&poses);
}

#[test]
fn bad_datagrams_and_bad_targets_are_counted_and_never_used() {
    let run = StreamRun::new(1.0, FollowLimits::default());
    let (report, stats, poses) = run.run(|start_ns| {
        let mut script = path_script(start_ns, 0.0, 0.9, 200.0, 1, ramp(5e-3, 0.1, 0.3));
        let sender_at = |t: f64| start_ns + (t * 1e9) as u64 + SENDER_CLOCK_AHEAD_NS;
        let far = {
            let mut p = home();
            p[0] += 0.03;
            p
        };
        let mut corrupt = setpoint(1000, sender_at(0.2), far, None);
        corrupt[30] ^= 1;
        let out_of_reach = {
            let mut p = home();
            p[2] += 0.5; // half a metre up: within the plausibility bounds, not the robot's reach
            p
        };
        let bad = vec![
            (0.2, corrupt),
            (0.25, script[50].1.clone()), // a duplicate of sequence 51
            (0.3, setpoint(10, sender_at(0.3), far, None)), // out of order
            (0.35, setpoint(72, sender_at(0.35) - 100_000_000, far, None)), // 100 ms late
            (0.401, setpoint(82, sender_at(0.401), out_of_reach, None)),
            (0.451, setpoint(92, sender_at(0.451), far, None)), // 30 mm in 5 ms: far too fast
        ];
        script.extend(bad);
        script.sort_by(|a, b| a.0.total_cmp(&b.0));
        script
    });
    assert_eq!(report.stop.code, StopCode::Finished, "{}", report.stop);
    let counts = report.stream.unwrap();
    // Duplicates: the one sent, and the path's own 82 and 92, which the bad targets of those
    // numbers went before (passed by the receiver, refused by the follower).
    assert_eq!((stats.refused, stats.duplicates, stats.late), (1, 3, 1), "{stats:?}");
    assert!(stats.out_of_order >= 1, "{stats:?}");
    assert_eq!((counts.unreachable, counts.too_fast), (1, 1), "{counts:?}");
    // The 30 mm pose never reached the platform.
    assert_x_stayed_near_the_path(&poses);
}

#[test]
fn a_jump_of_the_senders_clock_is_counted_and_the_stream_followed_on() {
    let run = StreamRun::new(0.8, FollowLimits::default());
    let (report, stats, poses) = run.run(|start_ns| {
        let mut script = path_script(start_ns, 0.0, 0.3, 200.0, 1, ramp(2e-3, 0.05, 0.2));
        // The sender's clock jumps 10 s ahead; the path goes on.
        let mut after = path_script(start_ns, 0.3, 0.45, 200.0, 61, ramp(2e-3, 0.05, 0.2));
        for (_, bytes) in &mut after {
            let mut datagram =
                parapose_core::protocol::SetpointDatagram::decode(bytes, &Default::default()).unwrap();
            datagram.sender_time_ns += 10_000_000_000;
            *bytes = setpoint(datagram.sequence, datagram.sender_time_ns, datagram.pose, datagram.velocity());
        }
        script.extend(after);
        script
    });
    assert_eq!(report.stop.code, StopCode::Finished, "{}", report.stop);
    assert_eq!(stats.clock_jumps, 1, "{stats:?}");
    assert_eq!(stats.late, 0, "the estimate restarted on the new clock: {stats:?}");
    assert_ended_at_x(&poses, 2e-3);
}

#[test]
fn a_stream_that_stops_holds_then_stops_with_its_code() {
    let limits = FollowLimits { stale_after_s: 0.05, lost_after_s: 0.3, ..FollowLimits::default() };
    let run = StreamRun::new(2.0, limits);
    let (report, stats, _) =
        run.run(|start_ns| path_script(start_ns, 0.0, 0.3, 200.0, 1, ramp(2e-3, 0.0, 0.2)));
    assert_eq!(report.stop.code, StopCode::SetpointStreamLost, "{}", report.stop);
    // The last setpoint at about 0.3 s, the stop 0.3 s later.
    let stop_s = report.stop.time_s;
    assert!((0.55..0.9).contains(&stop_s), "stopped at {stop_s} s");
    assert!(report.stop.value > 0.3, "{}", report.stop);
    let counts = report.stream.unwrap();
    assert!(counts.held_ticks >= 200, "{counts:?}");
    assert_eq!(stats.published, 60);
}

#[test]
fn a_stream_of_refused_targets_stops_with_setpoint_refused() {
    let limits = FollowLimits { lost_after_s: 0.3, ..FollowLimits::default() };
    let run = StreamRun::new(2.0, limits);
    let (report, _, poses) = run.run(|start_ns| {
        let mut script = path_script(start_ns, 0.0, 0.2, 100.0, 1, ramp(1e-3, 0.0, 0.1));
        let unreachable = path_script(start_ns, 0.2, 1.0, 100.0, 21, |_| {
            let mut p = home();
            p[2] += 0.5;
            (p, [0.0; 6])
        });
        script.extend(unreachable);
        script
    });
    assert_eq!(report.stop.code, StopCode::SetpointRefused, "{}", report.stop);
    assert!((0.4..0.8).contains(&report.stop.time_s), "{}", report.stop);
    assert!(report.stream.unwrap().unreachable >= 20);
    let top = poses.iter().map(|p| p[2] - home()[2]).fold(f64::NEG_INFINITY, f64::max);
    assert!(top < 0.3e-3, "z rose {} mm", top * 1e3);
}
