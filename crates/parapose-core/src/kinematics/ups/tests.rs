//! Unit tests of the 6-UPS kinematics on the `linuxcnc-hexapod` preset.

use nalgebra::Vector3;

use super::*;
use crate::kinematics::{FkStatus, SingularityKind, SingularityTolerances};
use crate::model::{ModelError, ModelField};
use crate::model_ups::UpsModel;
use crate::pose::Pose;
use crate::presets::linuxcnc_hexapod_spec;

fn model() -> UpsModel {
    UpsModel::new(&linuxcnc_hexapod_spec()).expect("the preset is valid")
}

/// The scenario `linuxcnc-hexapod-circle` of docs/design.md §3b at `t_s`.
fn circle(t_s: f64) -> Pose {
    let s = (t_s / 2.0).sin();
    let c = (t_s / 2.0).cos();
    Pose::from_array([0.05 * s, 0.05 * c, 0.508 + 0.025 * s, 0.035 * s, 0.035 * s, 0.035 * s])
}

#[test]
fn home_struts_are_linuxcncs() {
    let model = model();
    let ik = inverse_kinematics(&model, &model.home());
    assert!(ik.is_ok(), "{ik:?}");
    let joints_mm = ik.joints_m().map(|q| (q * 1e6).round() / 1e3);
    // LinuxCNC's joint HOME = 29.7466 in; the spread comes from the rounded platform joints.
    assert_eq!(joints_mm.iter().copied().fold(f64::INFINITY, f64::min), 755.558, "{joints_mm:?}");
    assert_eq!(joints_mm.iter().copied().fold(0.0, f64::max), 755.567, "{joints_mm:?}");
    for leg in ik.legs {
        assert!(leg.base_cone_rad() < 1e-7 && leg.platform_cone_rad() < 1e-7, "{leg:?}");
    }
    assert_eq!(model.assembly_sign().abs(), 1.0);
}

#[test]
fn joints_are_strut_lengths() {
    let model = model();
    let pose = Pose::from_array([0.03, -0.02, 0.53, 0.02, -0.015, 0.03]);
    let rotation = pose.rotation();
    let ik = inverse_kinematics(&model, &pose);
    for ((solution, leg), fast) in ik.legs.iter().zip(model.legs()).zip(strut_joints_m(&model, &pose)) {
        let length = (pose.position_m + rotation * leg.platform_joint_m - leg.base_joint_m).norm();
        assert_eq!(solution.joint_m, length);
        assert_eq!(fast, length);
    }
}

#[test]
fn fk_round_trip_and_warm_start_along_the_circle() {
    let model = model();
    let options = UpsFkOptions::default();
    let mut previous = circle(0.0);
    let mut worst_iterations = 0;
    for step in 1..=20_000 {
        let target = circle(step as f64 * 1e-3);
        let joints = strut_joints_m(&model, &target);
        let solution = forward_kinematics(&model, &joints, &previous, &options).expect("warm FK converges");
        let error = (solution.pose.to_vector() - target.to_vector()).abs().max();
        assert!(error < 1e-12, "step {step}: {error:e}");
        worst_iterations = worst_iterations.max(solution.iterations);
        previous = solution.pose;
    }
    assert!(worst_iterations <= 3, "{worst_iterations}");
}

#[test]
fn fk_from_home_reaches_far_poses() {
    let model = model();
    let target = Pose::from_array([0.09, -0.07, 0.56, 0.08, -0.06, 0.12]);
    let joints = strut_joints_m(&model, &target);
    let solution = forward_kinematics(&model, &joints, &model.home(), &UpsFkOptions::default()).unwrap();
    assert!((solution.pose.to_vector() - target.to_vector()).abs().max() < 1e-12);
}

#[test]
fn the_mirrored_assembly_fails_verification() {
    // The platform mirrored through the base plane has the same strut lengths.
    let model = model();
    let joints = strut_joints_m(&model, &model.home());
    let mirrored = Pose::from_array([0.0, 0.0, -0.508, 0.0, 0.0, 0.0]);
    assert_eq!(strut_joints_m(&model, &mirrored), joints);
    let guess = Pose::from_array([0.001, 0.0, -0.5, 0.0, 0.0, 0.0]);
    let failure = forward_kinematics(&model, &joints, &guess, &UpsFkOptions::default()).unwrap_err();
    assert_eq!(failure.status, FkStatus::VerificationFailed);
}

#[test]
fn fk_refuses_nan_and_bounds_its_work() {
    let model = model();
    let mut joints = strut_joints_m(&model, &model.home());
    let options = UpsFkOptions { max_iterations: 1, ..UpsFkOptions::default() };
    let far = Pose::from_array([0.1, 0.1, 0.6, 0.1, 0.1, 0.1]);
    assert_eq!(
        forward_kinematics(&model, &joints, &far, &options).unwrap_err().status,
        FkStatus::NotConverged
    );
    joints[2] = f64::NAN;
    let failure = forward_kinematics(&model, &joints, &model.home(), &UpsFkOptions::default()).unwrap_err();
    assert_eq!(failure.status, FkStatus::NonFiniteInput);
}

#[test]
fn jacobians_match_central_differences() {
    let model = model();
    let pose = Pose::from_array([0.02, -0.03, 0.52, 0.03, -0.02, 0.05]);
    let found = jacobians(&model, &pose).unwrap();
    let h = 1e-7;
    for k in 0..6 {
        let mut plus = pose.to_vector();
        let mut minus = pose.to_vector();
        plus[k] += h;
        minus[k] -= h;
        let (qp, qm) = (
            strut_joints_m(&model, &Pose::from_vector(&plus)),
            strut_joints_m(&model, &Pose::from_vector(&minus)),
        );
        for leg in 0..6 {
            let fd = (qp[leg] - qm[leg]) / (2.0 * h);
            assert!((fd - found.joint_rates[(leg, k)]).abs() < 1e-8, "leg {leg} column {k}");
        }
    }
    // The line rows against a small rotation about each base axis (angular velocity).
    let rotation = pose.rotation();
    for axis in 0..3 {
        let mut omega = Vector3::zeros();
        omega[axis] = h;
        let turn = |sign: f64| nalgebra::Rotation3::new(sign * omega).into_inner() * rotation;
        for (leg_index, leg) in model.legs().iter().enumerate() {
            let length = |r: nalgebra::Matrix3<f64>| {
                (pose.position_m + r * leg.platform_joint_m - leg.base_joint_m).norm()
            };
            let fd = (length(turn(1.0)) - length(turn(-1.0))) / (2.0 * h);
            assert!((fd - found.line[(leg_index, 3 + axis)]).abs() < 1e-8, "leg {leg_index} axis {axis}");
        }
    }
}

#[test]
fn conditioning_and_singularity() {
    let model = model();
    let home = model.home();
    let report = singularity(&model, &home, &SingularityTolerances::default()).unwrap();
    assert_eq!(report.kind, SingularityKind::None);
    assert!(report.parallel_condition.is_finite() && report.parallel_condition > 1.0);
    assert!(condition_number(&model, &home).unwrap() >= 1.0);
    // Turning the platform by 90° about z puts the 3-6 platform's lines into a singular set
    // (the classic rotational singularity of the Stewart–Gough platform).
    let turned = Pose::from_array([0.0, 0.0, 0.508, 0.0, 0.0, std::f64::consts::FRAC_PI_2]);
    let turned = singularity(&model, &turned, &SingularityTolerances::default()).unwrap();
    assert!(turned.parallel_condition > 1e6 * report.parallel_condition.min(1.0), "{turned:?}");
}

#[test]
fn limits_are_checked_per_leg() {
    let model = model();
    let low = inverse_kinematics(&model, &Pose::from_array([0.0, 0.0, 0.2, 0.0, 0.0, 0.0]));
    assert!(low.status().iter().all(|s| *s == UpsLegStatus::OutsideStroke), "{low:?}");
    // A yaw of 0.6 rad keeps the struts within the stroke (654–891 mm) but tilts the platform
    // joints of legs 1, 3, 5 by 31.8° (> 30°) and their base joints by 11.5°.
    let yawed = Pose::from_array([0.0, 0.0, 0.508, 0.0, 0.0, 0.6]);
    let expected = |bad| [bad, UpsLegStatus::Ok, bad, UpsLegStatus::Ok, bad, UpsLegStatus::Ok];
    assert_eq!(inverse_kinematics(&model, &yawed).status(), expected(UpsLegStatus::PlatformCone));
    let mut spec = linuxcnc_hexapod_spec();
    for leg in &mut spec.legs {
        leg.base_cone_limit_rad = 10f64.to_radians();
    }
    let narrow = UpsModel::new(&spec).unwrap();
    let ik = inverse_kinematics(&narrow, &yawed);
    assert_eq!(ik.status(), expected(UpsLegStatus::BaseCone));
    assert!((ik.legs[0].base_cone_rad().to_degrees() - 11.465).abs() < 1e-3, "{ik:?}");
    let nan = inverse_kinematics(&model, &Pose::from_array([f64::NAN, 0.0, 0.5, 0.0, 0.0, 0.0]));
    assert!(!nan.is_finite());
}

#[test]
fn the_circle_is_feasible_and_a_stroke_overrun_is_named() {
    let model = model();
    let times: Vec<f64> = (0..=2000).map(|k| k as f64 * 0.01).collect();
    let assessments: Vec<_> = times.iter().map(|t| assess_pose(&model, &circle(*t))).collect();
    let check = check_trajectory(&model, &assessments, Some(&times), &UpsFeasibilityLimits::default());
    assert!(check.feasible(), "{check:?}");
    // §3b: the circle needs at most ±58 mm of stroke and 5° of cone angle, 29 mm/s at most.
    assert!(check.worst_stroke_margin_m.0 > 0.150 - 0.058, "{check:?}");
    assert!(check.worst_base_cone_rad.0 < 5f64.to_radians(), "{check:?}");
    assert!(check.worst_platform_cone_rad.0 < 5f64.to_radians(), "{check:?}");
    assert!(check.max_joint_speed_m_s.0 < 0.030, "{check:?}");
    let limits = UpsFeasibilityLimits { max_joint_speed_m_s: 0.01, ..UpsFeasibilityLimits::default() };
    let slow = check_trajectory(&model, &assessments, Some(&times), &limits);
    let failure = slow.first_failure.unwrap();
    assert_eq!((failure.reason, failure.limit), (UpsTrajectoryFailureReason::JointSpeed, 0.01));
    let mut poses: Vec<_> = assessments.clone();
    poses[7] = assess_pose(&model, &Pose::from_array([0.0, 0.0, 0.2, 0.0, 0.0, 0.0]));
    let failure =
        check_trajectory(&model, &poses, None, &UpsFeasibilityLimits::default()).first_failure.unwrap();
    assert_eq!(
        (failure.sample, failure.leg, failure.reason, failure.limit),
        (7, Some(0), UpsTrajectoryFailureReason::OutsideStroke, 0.60556)
    );
}

#[test]
fn bad_robots_are_refused_naming_leg_and_key() {
    let mut spec = linuxcnc_hexapod_spec();
    spec.legs[3].stroke_m = [0.8, 0.9];
    let error = UpsModel::new(&spec).unwrap_err();
    assert_eq!(
        (error.code(), error.leg(), error.field()),
        ("home_outside_stroke", Some(3), ModelField::Stroke)
    );
    assert!(error.to_string().contains("legs[3].stroke"), "{error}");

    let mut spec = linuxcnc_hexapod_spec();
    spec.legs[4] = spec.legs[1];
    assert_eq!(UpsModel::new(&spec).unwrap_err(), ModelError::DuplicateLeg { leg: 4, other: 1 });

    let mut spec = linuxcnc_hexapod_spec();
    // All six lines through one platform point: the platform turns about it freely. The base
    // joints are made distinct so that no leg repeats another.
    for (index, leg) in spec.legs.iter_mut().enumerate() {
        leg.platform_joint_m = [0.0, 0.0, 0.0];
        leg.base_joint_m[2] = index as f64 * 1e-3;
    }
    assert_eq!(UpsModel::new(&spec).unwrap_err().code(), "singular_home");

    let mut spec = linuxcnc_hexapod_spec();
    spec.legs[2].base_neutral_axis = Some([0.0, 0.0, 1.0]);
    spec.legs[2].base_cone_limit_rad = 10f64.to_radians();
    let error = UpsModel::new(&spec).unwrap_err();
    assert_eq!(
        (error.code(), error.leg(), error.field()),
        ("home_outside_cone", Some(2), ModelField::BaseConeLimit)
    );

    let mut spec = linuxcnc_hexapod_spec();
    spec.legs[0].platform_cone_limit_rad = 0.0;
    assert_eq!(UpsModel::new(&spec).unwrap_err().code(), "invalid_cone_limit");
    let mut spec = linuxcnc_hexapod_spec();
    spec.legs[5].stroke_m = [0.9, 0.6];
    assert_eq!(UpsModel::new(&spec).unwrap_err().code(), "invalid_stroke");
    let mut spec = linuxcnc_hexapod_spec();
    spec.legs[1].platform_neutral_axis = Some([0.0, 0.0, 2.0]);
    assert_eq!(UpsModel::new(&spec).unwrap_err().field(), ModelField::PlatformNeutralAxis);
    let mut spec = linuxcnc_hexapod_spec();
    spec.legs[1].strut_offset_m = f64::NAN;
    assert_eq!(UpsModel::new(&spec).unwrap_err().field(), ModelField::StrutOffset);
}

#[test]
fn strut_offsets_shift_the_joints() {
    let mut spec = linuxcnc_hexapod_spec();
    spec.legs[2].strut_offset_m = 0.001;
    let offset = UpsModel::new(&spec).unwrap();
    let nominal = model();
    let pose = circle(3.0);
    let (a, b) = (strut_joints_m(&offset, &pose), strut_joints_m(&nominal, &pose));
    assert!((a[2] - b[2] - 0.001).abs() < 1e-15);
    let solution = forward_kinematics(&offset, &a, &offset.home(), &UpsFkOptions::default()).unwrap();
    assert!((solution.pose.to_vector() - pose.to_vector()).abs().max() < 1e-12);
}
