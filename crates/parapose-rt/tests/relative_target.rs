//! The follower with a relative pose (docs/cooperation.md): the streamed pose is the tool's `T_H`,
//! the follower's target `T_H · T_rel` — reached, checked (a tool pose the robot could take
//! itself is refused when its target is out of reach) and reported.

use nalgebra::{Isometry3, Rotation3, Translation3, UnitQuaternion};
use parapose_core::legs::ParallelRobot;
use parapose_core::presets::thesis_spec;
use parapose_core::RobotModel;
use parapose_rt::control_loop::relative_target::RelativeReport;
use parapose_rt::control_loop::setpoint_follow::{FollowLimits, SetpointFollower, TargetRefusal};
use parapose_rt::drivers::setpoint_stream::StreamTarget;

const PERIOD_S: f64 = 1e-3;
const MS: u64 = 1_000_000;
/// The platform 10 mm along the tool's x, 40 mm below it, yawed 0.1 rad and rolled 0.02 rad.
const RELATIVE: [f64; 6] = [0.01, 0.0, -0.04, 0.02, 0.0, 0.1];

fn isometry(pose: &[f64; 6]) -> Isometry3<f64> {
    let rotation = Rotation3::from_euler_angles(pose[3], pose[4], pose[5]);
    Isometry3::from_parts(
        Translation3::new(pose[0], pose[1], pose[2]),
        UnitQuaternion::from_rotation_matrix(&rotation),
    )
}

/// The tool pose whose target is `target`: `T_target · T_rel⁻¹`, m and rad.
fn tool_for(target: &[f64; 6]) -> [f64; 6] {
    let tool = isometry(target) * isometry(&RELATIVE).inverse();
    let (alpha, beta, gamma) = tool.rotation.euler_angles();
    let p = tool.translation.vector;
    [p.x, p.y, p.z, alpha, beta, gamma]
}

fn follower(model: &ParallelRobot) -> SetpointFollower {
    let limits = FollowLimits {
        stale_after_s: 2.0,
        lost_after_s: 3.0,
        relative_pose: Some(RELATIVE),
        ..FollowLimits::default()
    };
    SetpointFollower::new(limits, PERIOD_S, model.home().to_array(), 0)
}

#[test]
fn the_follower_reaches_the_tool_pose_composed_with_the_relative_pose() {
    let model: ParallelRobot = RobotModel::new(&thesis_spec()).unwrap().into();
    let mut target = model.home().to_array();
    target[0] += 2e-3;
    target[5] += 0.01;
    let tool = tool_for(&target);
    let mut follower = follower(&model);
    follower.offer(&model, &StreamTarget { sequence: 1, pose: tool, velocity: None, time_ns: 0 }).unwrap();
    let mut pose = [f64::NAN; 6];
    for tick in 0..1000u64 {
        (pose, _) = follower.step(&model, tick * MS).unwrap();
    }
    for (axis, (got, want)) in pose.iter().zip(&target).enumerate() {
        assert!((got - want).abs() < 1e-9, "axis {axis}: {got} vs {want}");
    }
    let report = follower.relative_report().unwrap();
    assert_eq!(report.relative_pose, RELATIVE);
    assert_eq!(report.tool_pose, Some(tool));
    let reported = report.target_pose.unwrap();
    assert!(reported.iter().zip(&target).all(|(a, b)| (a - b).abs() < 1e-12), "{reported:?}");
}

#[test]
fn a_reachable_tool_pose_with_an_unreachable_target_is_refused() {
    let model: ParallelRobot = RobotModel::new(&thesis_spec()).unwrap().into();
    let mut follower = follower(&model);
    // The home pose itself is reachable, but 0.5 m along the tool's x is not.
    let far = FollowLimits { relative_pose: Some([0.5, 0.0, 0.0, 0.0, 0.0, 0.0]), ..FollowLimits::default() };
    let mut far_follower = SetpointFollower::new(far, PERIOD_S, model.home().to_array(), 0);
    let home = StreamTarget { sequence: 1, pose: model.home().to_array(), velocity: None, time_ns: 0 };
    assert!(matches!(far_follower.offer(&model, &home), Err(TargetRefusal::Unreachable { .. })));
    assert_eq!((far_follower.counts().accepted, far_follower.counts().unreachable), (0, 1));
    let report = far_follower.relative_report().unwrap();
    assert_eq!((report.tool_pose, report.target_pose), (None, None));
    // The same tool pose with the small relative pose is taken.
    follower.offer(&model, &home).unwrap();
    assert_eq!(follower.counts().accepted, 1);
}

#[test]
fn an_absolute_follower_reports_no_relative_poses_and_a_bad_relative_pose_is_named() {
    let model: ParallelRobot = RobotModel::new(&thesis_spec()).unwrap().into();
    let absolute = SetpointFollower::new(FollowLimits::default(), PERIOD_S, model.home().to_array(), 0);
    assert_eq!(absolute.relative_report(), None::<RelativeReport>);
    let bad =
        FollowLimits { relative_pose: Some([0.0, f64::NAN, 0.0, 0.0, 0.0, 0.0]), ..FollowLimits::default() };
    assert_eq!(bad.invalid().map(|(field, _, _)| field), Some("relative_pose"));
    assert_eq!(FollowLimits { relative_pose: Some(RELATIVE), ..FollowLimits::default() }.invalid(), None);
}
