//! The follower alone, on the loop's clock without I/O: the jerk-limited filter keeps within its
//! velocity, acceleration and jerk limits, reaches a streamed path's end without overshooting
//! it, holds on a stale stream, stops on a lost one, and refuses unreachable and too-fast
//! targets (counted, never used).

use parapose_core::legs::ParallelRobot;
use parapose_core::presets::thesis_spec;
use parapose_core::RobotModel;
use parapose_rt::control_loop::setpoint_follow::{
    FollowLimits, FollowMode, FollowStop, SetpointFollower, TargetRefusal,
};
use parapose_rt::drivers::setpoint_stream::StreamTarget;

const PERIOD_S: f64 = 1e-3;
const MS: u64 = 1_000_000;

fn model() -> ParallelRobot {
    RobotModel::new(&thesis_spec()).unwrap().into()
}

fn at_x(sequence: u64, time_ns: u64, dx_m: f64, vx_m_s: Option<f64>) -> StreamTarget {
    let mut pose = model().home().to_array();
    pose[0] += dx_m;
    let velocity = vx_m_s.map(|v| [v, 0.0, 0.0, 0.0, 0.0, 0.0]);
    StreamTarget { sequence, pose, velocity, time_ns }
}

/// Steps a follower through a 5 mm half-cosine ramp of x over 0.4 s streamed at 200 Hz (each
/// target arriving 1 ms after its time), then 0.6 s of holding; the x setpoints, m from home.
fn follow_ramp(with_velocity: bool) -> (Vec<f64>, SetpointFollower) {
    let model = model();
    let limits = FollowLimits { stale_after_s: 2.0, lost_after_s: 3.0, ..FollowLimits::default() };
    let home = model.home().to_array();
    let mut follower = SetpointFollower::new(limits, PERIOD_S, home, 0);
    let mut xs = Vec::new();
    let (amplitude, ramp_s) = (5e-3, 0.4);
    let mut sequence = 0;
    for tick in 0..1000u64 {
        let now_ns = tick * MS;
        if tick % 5 == 1 {
            let t = (tick - 1) as f64 * 1e-3;
            let phase = (t / ramp_s).min(1.0) * std::f64::consts::PI;
            let x = amplitude * (1.0 - phase.cos()) / 2.0;
            let v = if t < ramp_s {
                amplitude * phase.sin() * std::f64::consts::PI / (2.0 * ramp_s)
            } else {
                0.0
            };
            sequence += 1;
            follower.offer(&model, &at_x(sequence, (tick - 1) * MS, x, with_velocity.then_some(v))).unwrap();
        }
        let (pose, mode) = follower.step(&model, now_ns).unwrap();
        assert_eq!(mode, if sequence == 0 { FollowMode::Holding } else { FollowMode::Following });
        xs.push(pose[0] - home[0]);
    }
    (xs, follower)
}

#[test]
fn a_ramp_is_followed_to_its_end_within_the_limits_without_overshoot() {
    for with_velocity in [true, false] {
        let (xs, _) = follow_ramp(with_velocity);
        let peak = xs.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let last = *xs.last().unwrap();
        assert!((last - 5e-3).abs() < 1e-6, "velocity {with_velocity}: ended at {} mm", last * 1e3);
        assert!(peak < 5e-3 + 0.05e-3, "velocity {with_velocity}: overshot to {} mm", peak * 1e3);
        let limits = FollowLimits::default();
        let speeds: Vec<f64> = xs.windows(2).map(|w| (w[1] - w[0]) / PERIOD_S).collect();
        let accelerations: Vec<f64> = speeds.windows(2).map(|w| (w[1] - w[0]) / PERIOD_S).collect();
        let peak_speed = speeds.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let peak_acceleration = accelerations.iter().fold(0.0f64, |m, a| m.max(a.abs()));
        assert!(peak_speed <= limits.max_velocity[0] * 1.001, "{peak_speed} m/s");
        assert!(peak_acceleration <= limits.max_acceleration[0] * 1.01, "{peak_acceleration} m/s²");
    }
}

#[test]
fn a_stale_stream_holds_and_a_lost_one_stops() {
    let model = model();
    let limits = FollowLimits::default(); // hold after 100 ms, stop after 500 ms
    let home = model.home().to_array();
    let mut follower = SetpointFollower::new(limits, PERIOD_S, home, 0);
    follower.offer(&model, &at_x(1, 0, 1e-3, Some(0.01))).unwrap();
    let mut modes = Vec::new();
    for tick in 0..=500u64 {
        modes.push(follower.step(&model, tick * MS).unwrap().1);
    }
    assert!(modes[..=100].iter().all(|m| *m == FollowMode::Following));
    assert!(modes[101..].iter().all(|m| *m == FollowMode::Holding));
    // Extrapolated by at most the 50 ms horizon: 1 mm + 10 mm/s · 50 ms, then held.
    let (pose, _) = follower.step(&model, 500 * MS).unwrap();
    assert!((pose[0] - home[0] - 1e-3).abs() < 0.6e-3, "{} mm", (pose[0] - home[0]) * 1e3);
    match follower.step(&model, 501 * MS) {
        Err(FollowStop::Lost { age_s }) => assert!(age_s > 0.5),
        other => panic!("{other:?}"),
    }
    assert_eq!(follower.counts().held_ticks, 401);
}

#[test]
fn unreachable_and_too_fast_targets_are_refused_and_not_used() {
    let model = model();
    let home = model.home().to_array();
    let mut follower = SetpointFollower::new(FollowLimits::default(), PERIOD_S, home, 0);
    follower.offer(&model, &at_x(1, 0, 0.0, None)).unwrap();
    let mut up = at_x(2, 5 * MS, 0.0, None);
    up.pose[2] += 0.5;
    assert!(matches!(follower.offer(&model, &up), Err(TargetRefusal::Unreachable { .. })));
    let jump = at_x(3, 10 * MS, 0.03, None);
    assert!(matches!(follower.offer(&model, &jump), Err(TargetRefusal::TooFast { .. })));
    let fast = at_x(4, 15 * MS, 0.0, Some(5.0));
    assert!(matches!(follower.offer(&model, &fast), Err(TargetRefusal::TooFast { .. })));
    for tick in 0..400u64 {
        let (pose, _) = follower.step(&model, tick * MS).unwrap();
        assert!((pose[0] - home[0]).abs() < 1e-9 && (pose[2] - home[2]).abs() < 1e-9, "{pose:?}");
    }
    let counts = follower.counts();
    assert_eq!((counts.accepted, counts.unreachable, counts.too_fast), (1, 1, 2));
    // Only refusals for longer than lost_after_s: the refusal is the stop.
    match follower.step(&model, 600 * MS) {
        Err(FollowStop::Refused(TargetRefusal::TooFast { .. })) => {}
        other => panic!("{other:?}"),
    }
}
