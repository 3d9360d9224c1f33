//! The SIMD batch IK of the 6-UPS legs (`kinematics/simd_ups.rs`) against the scalar UPS IK
//! (`kinematics/ups/ik.rs`): the same statuses, joint values and cone cosines within 1e-14 (m and
//! dimensionless), every kernel forced and bit-identical, special poses solved by the scalar IK
//! without touching their neighbours, and no allocation.

use parapose_core::kinematics::lane_math::SIN_COS_MAX_ABS_RAD;
use parapose_core::kinematics::ups::{
    assess_pose, inverse_kinematics, UpsIkSolution, UpsLegStatus, UpsPoseAssessment,
};
use parapose_core::kinematics::{
    ups_assess_batch, ups_inverse_kinematics_batch, ups_inverse_kinematics_lanes, SimdLevel, LANES,
    PARALLEL_MIN_SAMPLES,
};
use parapose_core::model_ups::UpsModel;
use parapose_core::presets::linuxcnc_hexapod_spec;
use parapose_core::Pose;
use strum::VariantArray;

#[path = "support/counting_allocator.rs"]
mod counting_allocator;

use counting_allocator::allocations_during;

fn model() -> UpsModel {
    UpsModel::new(&linuxcnc_hexapod_spec()).unwrap()
}

/// `count` seeded poses (SplitMix64): `|x|, |y| ≤ xy_m`, `z` home ± `dz_m`, angles ± `angle_rad`.
fn poses(count: usize, xy_m: f64, dz_m: f64, angle_rad: f64, seed: u64) -> Vec<[f64; 6]> {
    let mut state = seed;
    let mut uniform = |lo: f64, hi: f64| {
        state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        lo + (hi - lo) * (((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64)
    };
    let home_z = model().home().position_m.z;
    (0..count)
        .map(|_| {
            let mut pose =
                [uniform(-xy_m, xy_m), uniform(-xy_m, xy_m), home_z + uniform(-dz_m, dz_m), 0.0, 0.0, 0.0];
            for angle in &mut pose[3..] {
                *angle = uniform(-angle_rad, angle_rad);
            }
            pose
        })
        .collect()
}

fn levels() -> impl Iterator<Item = SimdLevel> {
    SimdLevel::VARIANTS.iter().copied().filter(|level| level.is_available())
}

fn solve(level: SimdLevel, poses: &[[f64; 6]]) -> Vec<UpsIkSolution> {
    let mut solutions = vec![UpsIkSolution::default(); poses.len()];
    ups_inverse_kinematics_lanes(model().legs(), poses, &mut solutions, level);
    solutions
}

/// Largest difference from the scalar IK over joint values (m) and cone cosines; panics on a
/// status or NaN-pattern difference.
fn compare_with_scalar(poses: &[[f64; 6]], solutions: &[UpsIkSolution]) -> f64 {
    let model = model();
    let mut worst = 0.0f64;
    for (pose, solution) in poses.iter().zip(solutions) {
        let scalar = inverse_kinematics(&model, &Pose::from_array(*pose));
        assert_eq!(solution.status(), scalar.status(), "pose {pose:?}");
        for (mine, reference) in solution.legs.iter().zip(&scalar.legs) {
            let pairs = [
                (mine.joint_m, reference.joint_m),
                (mine.base_cone_cos, reference.base_cone_cos),
                (mine.platform_cone_cos, reference.platform_cone_cos),
            ];
            for (a, b) in pairs {
                assert_eq!(a.is_nan(), b.is_nan(), "pose {pose:?}");
                if !a.is_nan() {
                    worst = worst.max((a - b).abs());
                }
            }
        }
    }
    worst
}

#[test]
fn batch_ups_ik_equals_the_scalar_ik_over_the_workspace_with_every_kernel() {
    // The workspace box of the properties, a larger one (strokes and cones exceeded) and whole
    // turns of every angle (yaw at ±π).
    let workspace = poses(20_000, 0.1, 0.06, 0.1, 1);
    let large = poses(20_000, 0.4, 0.3, 0.8, 2);
    let turning = poses(20_000, 0.05, 0.05, std::f64::consts::PI, 3);
    for level in levels() {
        for (name, set) in [("workspace", &workspace), ("large", &large), ("turning", &turning)] {
            let worst = compare_with_scalar(set, &solve(level, set));
            println!("{} {name}: max difference {worst:.2e}", level.name());
            assert!(worst <= 1e-14, "{} {name}: {worst:e}", level.name());
        }
    }
    // The larger box exercises every status.
    let statuses: Vec<UpsLegStatus> =
        solve(SimdLevel::detected(), &large).iter().flat_map(|s| s.status()).collect();
    for status in
        [UpsLegStatus::Ok, UpsLegStatus::OutsideStroke, UpsLegStatus::BaseCone, UpsLegStatus::PlatformCone]
    {
        assert!(statuses.contains(&status), "{status:?}");
    }
}

#[test]
fn every_ups_kernel_gives_the_same_bits() {
    let set = poses(4_099, 0.3, 0.2, 0.6, 4);
    let reference = solve(SimdLevel::Baseline, &set);
    for level in levels().filter(|level| *level != SimdLevel::Scalar) {
        for (a, b) in solve(level, &set).iter().zip(&reference) {
            let bits = |s: &UpsIkSolution| {
                s.legs.map(|leg| {
                    (
                        leg.joint_m.to_bits(),
                        leg.base_cone_cos.to_bits(),
                        leg.platform_cone_cos.to_bits(),
                        leg.status,
                    )
                })
            };
            assert_eq!(bits(a), bits(b), "{}", level.name());
        }
    }
}

#[test]
fn special_ups_poses_get_the_scalar_results_and_leave_their_neighbours_alone() {
    let model = model();
    let home = model.home().to_array();
    // A strut on its base joint: leg 1's base joint as the platform joint's place at zero rotation.
    let legs = model.legs();
    let on_base = {
        let (a, b) = (legs[0].platform_joint_m, legs[0].base_joint_m);
        [b.x - a.x, b.y - a.y, b.z - a.z, 0.0, 0.0, 0.0]
    };
    let specials = [
        [f64::NAN, 0.0, 0.5, 0.0, 0.0, 0.0],
        [0.0, f64::INFINITY, 0.5, 0.0, 0.0, 0.0],
        [0.0, 0.0, 0.5, 0.0, f64::NEG_INFINITY, 0.0],
        [0.0, 0.0, 0.5, 0.0, 0.0, 2.0 * SIN_COS_MAX_ABS_RAD],
        [1e200, 0.0, 0.5, 0.0, 0.0, 0.0],
        on_base,
        [0.0, 0.0, 3.0, 0.0, 0.0, 0.0],
    ];
    for level in levels() {
        let alone = solve(level, &[home])[0];
        for special in specials {
            for position in [0, 1, 2, 3, 5, LANES - 1, LANES, LANES + 2] {
                let mut set = vec![home; LANES + 5];
                set[position] = special;
                let solutions = solve(level, &set);
                assert!(compare_with_scalar(&set, &solutions) <= 1e-14);
                for (index, solution) in solutions.iter().enumerate().filter(|(index, _)| *index != position)
                {
                    assert_eq!(
                        solution.joints_m().map(f64::to_bits),
                        alone.joints_m().map(f64::to_bits),
                        "{index}"
                    );
                }
            }
        }
        // Every length of a partial last block, and the empty batch.
        let set = poses(2 * LANES + 3, 0.05, 0.03, 0.05, 5);
        for length in 0..set.len() {
            assert!(compare_with_scalar(&set[..length], &solve(level, &set[..length])) <= 1e-14);
        }
    }
}

#[test]
fn the_ups_lane_kernels_allocate_nothing() {
    let model = model();
    let mut poses = vec![model.home().to_array(); 1001];
    poses[17][0] = f64::NAN;
    poses[500][2] = 3.0;
    let mut solutions = vec![UpsIkSolution::default(); poses.len()];
    for level in levels() {
        let count =
            allocations_during(|| ups_inverse_kinematics_lanes(model.legs(), &poses, &mut solutions, level));
        assert_eq!(count, 0, "{}", level.name());
    }
}

#[test]
fn the_ups_batch_and_its_assessment_run_the_lanes_on_every_core() {
    let model = model();
    let set = poses(PARALLEL_MIN_SAMPLES + 77, 0.3, 0.2, 0.6, 9);
    let mut solutions = vec![UpsIkSolution::default(); set.len()];
    ups_inverse_kinematics_batch(&model, &set, &mut solutions);
    let lanes = solve(SimdLevel::detected(), &set);
    let default = UpsPoseAssessment {
        ik: UpsIkSolution::default(),
        conditioning: assess_pose(&model, &model.home()).conditioning,
    };
    let mut assessments = vec![default; set.len()];
    ups_assess_batch(&model, &set, &mut assessments);
    let joints_bits = |s: &UpsIkSolution| {
        s.legs.map(|leg| (leg.joint_m.to_bits(), leg.platform_cone_cos.to_bits(), leg.status))
    };
    for (((pose, batch), lane), assessment) in set.iter().zip(&solutions).zip(&lanes).zip(&assessments) {
        assert_eq!(joints_bits(batch), joints_bits(lane));
        assert_eq!(joints_bits(&assessment.ik), joints_bits(lane));
        let single = assess_pose(&model, &Pose::from_array(*pose)).conditioning;
        let bits =
            |c: parapose_core::kinematics::Conditioning| (c.joint_rates.to_bits(), c.platform.to_bits());
        assert_eq!(bits(assessment.conditioning), bits(single), "{pose:?}");
    }
}
