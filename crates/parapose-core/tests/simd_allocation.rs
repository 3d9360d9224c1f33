//! The SIMD batch IK allocates nothing on the calling thread: every kernel, the scalar fallback of
//! special poses and the padded last block work on the stack and the caller's slices.

use parapose_core::kinematics::{inverse_kinematics_angles, inverse_kinematics_lanes, IkSolution, SimdLevel};
use parapose_core::presets::thesis_spec;
use parapose_core::{RobotModel, LEG_COUNT};
use strum::VariantArray;

#[path = "support/counting_allocator.rs"]
mod counting_allocator;

use counting_allocator::allocations_during;

#[test]
fn the_lane_kernels_allocate_nothing() {
    let model = RobotModel::new(&thesis_spec()).unwrap();
    let home = model.home().to_array();
    // 1001 poses: whole blocks, a partial last one, a NaN pose and a far one among them.
    let mut poses = vec![home; 1001];
    poses[17][0] = f64::NAN;
    poses[500][2] = 0.4;
    let mut solutions = vec![IkSolution::default(); poses.len()];
    let mut angles = vec![[0.0; LEG_COUNT]; poses.len()];
    for level in SimdLevel::VARIANTS.iter().filter(|level| level.is_available()) {
        let lanes =
            allocations_during(|| inverse_kinematics_lanes(model.legs(), &poses, &mut solutions, *level));
        let strict = allocations_during(|| {
            assert!(!inverse_kinematics_angles(model.legs(), &poses, &mut angles, *level));
        });
        assert_eq!((lanes, strict), (0, 0), "{}", level.name());
    }
}
