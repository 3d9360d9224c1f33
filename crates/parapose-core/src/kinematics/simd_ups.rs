//! Batch inverse kinematics of the UPS legs (strut lengths, stroke and cone checks), several poses
//! per instruction: the 6-UPS counterpart of `simd_ik.rs`, on the same blocks and lane types.
//!
//! Per step of `V::WIDTH` poses: the rotation (three `sin_cos`, `simd_math.rs`) in registers, then
//! per leg the strut `p + R a − B`, its length (one `sqrt`, one division for its inverse), the
//! joint value, the two cone cosines (the platform axis rotated, `R ν`) and the status, all
//! branch-free and in the order of operations of [`solve_ups_leg`](super::ups::solve_ups_leg).
//! The joint values agree with the scalar IK to an ulp or two of the rotation
//! (`tests/simd_kinematics_ups.rs`), every kernel gives the same bits, and a pose with a
//! non-finite value or an angle beyond the exact reduction is solved by the scalar IK. Nothing is
//! allocated.

use super::simd_ik::{rotation_of, solve_at_level, LaneKernel, LANES};
use super::simd_lanes::{Lanes, SimdLevel};
use super::ups::{inverse_kinematics_of_legs, UpsIkSolution, UpsLegSolution, UpsLegStatus};
use crate::model::LEG_COUNT;
use crate::model_ups::UpsLeg;
use crate::pose::Pose;

/// IK of every pose `(x, y, z, alpha, beta, gamma)` (m, rad) of UPS `legs` into `solutions`,
/// with the kernel of `level` ([`SimdLevel::detected`] for the fastest; AVX-512 runs the AVX2
/// kernel, [`SimdLevel::Scalar`] the scalar IK pose by pose); a level the CPU cannot run falls
/// back to the best one below it that it can. On the calling thread.
///
/// # Panics
/// If `poses` and `solutions` differ in length.
pub fn ups_inverse_kinematics_lanes(
    legs: &[UpsLeg; LEG_COUNT],
    poses: &[[f64; 6]],
    solutions: &mut [UpsIkSolution],
    level: SimdLevel,
) {
    solve_at_level::<UpsLegs>(legs, poses, solutions, level);
}

/// The UPS legs' kernel.
struct UpsLegs;

impl LaneKernel for UpsLegs {
    type Legs = [UpsLeg; LEG_COUNT];
    type Solution = UpsIkSolution;
    const LOOPS_VECTORISE: bool = false;

    #[inline(always)]
    fn solve_lanes<V: Lanes>(
        legs: &Self::Legs,
        columns: &[[f64; LANES]; 6],
        count: usize,
        out: &mut [UpsIkSolution],
    ) {
        solve_lanes_in::<V>(legs, columns, count, out);
    }

    fn solve_scalar(legs: &Self::Legs, pose: &Pose) -> UpsIkSolution {
        inverse_kinematics_of_legs(legs, pose)
    }
}

/// The UPS lane kernel over vectors `V` (the lanes past `count` are computed and not written).
#[inline(always)]
fn solve_lanes_in<V: Lanes>(
    legs: &[UpsLeg; LEG_COUNT],
    columns: &[[f64; LANES]; 6],
    count: usize,
    out: &mut [UpsIkSolution],
) {
    let count = count.min(LANES);
    // Per leg: joint value, base cone cosine, platform cone cosine, status code.
    let mut values = [[[0.0; LANES]; 4]; LEG_COUNT];
    for start in (0..count).step_by(V::WIDTH) {
        let column = |index: usize| V::load(&columns[index][start..]);
        let r = rotation_of(column(3), column(4), column(5));
        let position = [column(0), column(1), column(2)];
        for (leg, leg_values) in legs.iter().zip(values.iter_mut()) {
            let solved = solve_lane(leg, &position, &r);
            for (value, lanes) in solved.into_iter().zip(leg_values.iter_mut()) {
                value.store(&mut lanes[start..]);
            }
        }
    }
    for (lane, solution) in out.iter_mut().enumerate().take(count) {
        for (slot, [joint, base, platform, status]) in solution.legs.iter_mut().zip(&values) {
            *slot = UpsLegSolution {
                joint_m: joint[lane],
                base_cone_cos: base[lane],
                platform_cone_cos: platform[lane],
                status: STATUS_OF_CODE[(status[lane] as usize) & 7],
            };
        }
    }
}

/// The statuses by their `#[repr(u8)]` codes (codes 5–7 never occur).
const STATUS_OF_CODE: [UpsLegStatus; 8] = [
    UpsLegStatus::Ok,
    UpsLegStatus::OutsideStroke,
    UpsLegStatus::BaseCone,
    UpsLegStatus::PlatformCone,
    UpsLegStatus::NonFinite,
    UpsLegStatus::NonFinite,
    UpsLegStatus::NonFinite,
    UpsLegStatus::NonFinite,
];

/// One strut per lane: `[joint m, base cone cosine, platform cone cosine, status code]` as
/// [`solve_ups_leg`](super::ups::solve_ups_leg) gives them, at platform position `position` (m)
/// and rotation `r` (row-major).
#[inline(always)]
fn solve_lane<V: Lanes>(leg: &UpsLeg, position: &[V; 3], r: &[V; 9]) -> [V; 4] {
    let splat3 = |v: &nalgebra::Vector3<f64>| [V::splat(v.x), V::splat(v.y), V::splat(v.z)];
    let times = |v: &[V; 3]| -> [V; 3] {
        std::array::from_fn(|row| r[3 * row] * v[0] + r[3 * row + 1] * v[1] + r[3 * row + 2] * v[2])
    };
    let (a, b) = (splat3(&leg.platform_joint_m), splat3(&leg.base_joint_m));
    let rotated = times(&a);
    // (p + R a) − B, as the scalar IK's `platform_point − base_joint`.
    let strut: [V; 3] = std::array::from_fn(|axis| (position[axis] + rotated[axis]) - b[axis]);
    let dot = |v: &[V; 3]| strut[0] * v[0] + strut[1] * v[1] + strut[2] * v[2];
    let length_m = dot(&strut).sqrt();
    let (zero, infinity, nan) = (V::splat(0.0), V::splat(f64::INFINITY), V::splat(f64::NAN));
    let has_direction = V::and(length_m.lt(infinity), zero.lt(length_m));
    let inverse_length = V::splat(1.0) / length_m;
    let joint_m = length_m + V::splat(leg.strut_offset_m);
    let base_cone_cos = dot(&splat3(&leg.base_neutral_axis)) * inverse_length;
    let platform_cone_cos = dot(&times(&splat3(&leg.platform_neutral_axis))) * inverse_length;
    let [lower, upper] = leg.stroke_m.map(V::splat);
    let within_stroke = V::and(lower.le(joint_m), joint_m.le(upper));
    let code = |status: UpsLegStatus| V::splat(f64::from(status as u8));
    let status = V::select(
        platform_cone_cos.lt(V::splat(leg.cos_platform_cone_limit)),
        code(UpsLegStatus::PlatformCone),
        code(UpsLegStatus::Ok),
    );
    let status =
        V::select(base_cone_cos.lt(V::splat(leg.cos_base_cone_limit)), code(UpsLegStatus::BaseCone), status);
    let status = V::select(within_stroke, status, code(UpsLegStatus::OutsideStroke));
    let status = V::select(has_direction, status, code(UpsLegStatus::NonFinite));
    let values =
        [joint_m, base_cone_cos, platform_cone_cos].map(|value| V::select(has_direction, value, nan));
    [values[0], values[1], values[2], status]
}
