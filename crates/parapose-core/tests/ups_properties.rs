//! Property tests of the 6-UPS kinematics of the `linuxcnc-hexapod` preset, explicit tolerances,
//! fixed seeds (`support/proptest_config.rs`).
//!
//! Workspace poses: `|x|, |y| ≤ 100 mm`, `z` within home ± 60 mm, `|α|, |β|, |γ| ≤ 0.1 rad` (the
//! box of `benches/rust/kinematics_ups.rs`). Arbitrary inputs: any `f64` bit pattern, which the
//! kinematics must answer without a panic and without a non-finite pose.

use proptest::prelude::*;

use parapose_core::kinematics::ups::{
    assess_pose, check_trajectory, forward_kinematics, inverse_kinematics, jacobians, strut_joints_m,
    UpsFeasibilityLimits, UpsFkOptions,
};
use parapose_core::model_ups::UpsModel;
use parapose_core::presets::linuxcnc_hexapod_spec;
use parapose_core::Pose;

#[path = "support/proptest_config.rs"]
mod proptest_config;

use proptest_config::config;

/// FK pose tolerance, m and rad.
const POSE_TOLERANCE: f64 = 1e-12;

fn model() -> UpsModel {
    UpsModel::new(&linuxcnc_hexapod_spec()).unwrap()
}

fn workspace_pose() -> impl Strategy<Value = Pose> {
    (-0.1..0.1f64, -0.1..0.1f64, 0.448..0.568f64, -0.1..0.1f64, -0.1..0.1f64, -0.1..0.1f64)
        .prop_map(|(x, y, z, a, b, g)| Pose::from_array([x, y, z, a, b, g]))
}

fn any_f64() -> impl Strategy<Value = f64> {
    any::<u64>().prop_map(f64::from_bits)
}

proptest! {
    #![proptest_config(config(256, 0x5550_5300_0001))]

    #[test]
    fn fk_from_home_inverts_ik(pose in workspace_pose()) {
        let model = model();
        let joints = strut_joints_m(&model, &pose);
        let solution = forward_kinematics(&model, &joints, &model.home(), &UpsFkOptions::default());
        let solution = solution.map_err(|failure| TestCaseError::fail(format!("{failure}")))?;
        let error = (solution.pose.to_vector() - pose.to_vector()).amax();
        prop_assert!(error <= POSE_TOLERANCE, "{error:e}");
        prop_assert!(solution.iterations <= 8, "{}", solution.iterations);
    }

    #[test]
    fn the_joint_rates_predict_a_small_motion(pose in workspace_pose(), direction in prop::array::uniform6(-1.0..1.0f64)) {
        let model = model();
        let rates = jacobians(&model, &pose).unwrap().joint_rates;
        let step = nalgebra::Vector6::from(direction) * 1e-6;
        let moved = Pose::from_vector(&(pose.to_vector() + step));
        let (before, after) = (strut_joints_m(&model, &pose), strut_joints_m(&model, &moved));
        let predicted = rates * step;
        for leg in 0..6 {
            // Second order in a 1e-6 step over struts of ~0.75 m: below 1e-11 m.
            prop_assert!((after[leg] - before[leg] - predicted[leg]).abs() < 1e-11, "leg {leg}");
        }
    }

    #[test]
    fn any_input_is_answered_without_a_panic(values in prop::array::uniform6(any_f64()), guess in prop::array::uniform6(any_f64())) {
        let model = model();
        let pose = Pose::from_array(values);
        let _ = inverse_kinematics(&model, &pose);
        let _ = jacobians(&model, &pose);
        let check = check_trajectory(&model, &[assess_pose(&model, &pose)], None, &UpsFeasibilityLimits::default());
        prop_assert!(pose.is_finite() || !check.feasible());
        if let Ok(solution) = forward_kinematics(&model, &values, &Pose::from_array(guess), &UpsFkOptions::default()) {
            prop_assert!(solution.pose.is_finite());
        }
    }
}
