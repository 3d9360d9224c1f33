//! The 6-UPS kinematics' hot paths allocate nothing: IK, the strut readings, FK (warm and cold),
//! the Jacobians and the conditioning, over a whole circle.

use parapose_core::kinematics::ups::{
    assess_pose, forward_kinematics, inverse_kinematics, jacobians, strut_joints_m, UpsFkOptions,
};
use parapose_core::model_ups::UpsModel;
use parapose_core::presets::linuxcnc_hexapod_spec;
use parapose_core::Pose;

#[path = "support/counting_allocator.rs"]
mod counting_allocator;

use counting_allocator::allocations_during;

fn circle(t_s: f64) -> Pose {
    let (s, c) = (t_s / 2.0).sin_cos();
    Pose::from_array([0.05 * s, 0.05 * c, 0.508 + 0.025 * s, 0.035 * s, 0.035 * s, 0.035 * s])
}

#[test]
fn the_kinematics_allocate_nothing() {
    let model = UpsModel::new(&linuxcnc_hexapod_spec()).unwrap();
    let options = UpsFkOptions::default();
    let mut checksum = 0.0;
    let count = allocations_during(|| {
        let mut previous = circle(0.0);
        for step in 1..=2000 {
            let pose = circle(step as f64 * 1e-3);
            let ik = inverse_kinematics(&model, &pose);
            let joints = strut_joints_m(&model, &pose);
            let warm = forward_kinematics(&model, &joints, &previous, &options).unwrap();
            let cold = forward_kinematics(&model, &joints, &model.home(), &options).unwrap();
            let found = jacobians(&model, &pose).unwrap();
            let assessment = assess_pose(&model, &pose);
            checksum += ik.joints_m()[0] + warm.pose.position_m.x + cold.pose.position_m.y;
            checksum += found.line[(0, 0)] + assessment.conditioning.joint_rates;
            previous = warm.pose;
        }
    });
    assert!(checksum.is_finite());
    assert_eq!(count, 0, "{count} allocations over 2000 poses");
}
