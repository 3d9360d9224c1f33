//! Batch inverse kinematics of the RSS legs, several poses per instruction.
//!
//! The poses are taken up to [`LANES`] at a time into a struct of arrays; the rotation (three
//! `sin_cos`) and, per leg, the sphere ∩ circle solution (one `atan2`, two `sqrt`, two divisions)
//! are computed branch-free over the lanes, written once over the lane types of `simd_lanes.rs`
//! and run by the CPU's best kernel ([`SimdLevel::detected`]): AVX2 intrinsics 4 poses per
//! instruction (`__m256d`), SSE2 intrinsics 2 per instruction (`__m128d`, the x86-64 baseline),
//! and lane loops that the compiler vectorises in the AVX-512F copy (8 lanes) and on aarch64
//! (NEON). `cargo bench --bench kinematics -- ik/` runs each kernel.
//!
//! The formulas, order of operations and statuses are those of [`solve_leg`](super::solve_leg)
//! (docs/design.md §3): the angles agree with the scalar IK to a few ulp (≤ 1e-14 rad over the
//! workspace; `tests/simd_kinematics.rs`, every kernel forced), the statuses exactly away from
//! `|K| = ρ` (where one ulp decides reach), and every kernel gives the same bits: no fused
//! multiply-add is used (an FMA rounds once where the scalar IK rounds twice, and the kernel's
//! time goes to its divisions and square roots, which an FMA does not shorten). A partial last
//! vector computes zero poses in its spare lanes, which are not written out.
//!
//! A pose with a non-finite value or an angle beyond [`SIN_COS_MAX_ABS_RAD`] is solved by the
//! scalar IK instead (its lane computes a zero pose, then is overwritten), so that it gets the
//! scalar path's statuses and no pose's result depends on its neighbours. Nothing is allocated.

use super::ik::{solve_leg, IkSolution, LegStatus};
#[cfg(target_arch = "x86_64")]
use super::simd_lanes::{F64x2, F64x4};
use super::simd_lanes::{Lanes, SimdLevel};
use super::simd_math::{atan2_lanes, sin_cos_lanes, SIN_COS_MAX_ABS_RAD};
use crate::model::{Leg, LEG_COUNT};
use crate::pose::Pose;

/// Poses per kernel block (a multiple of every vector width): 8 per AVX-512 instruction, 4 per
/// AVX2 one, 2 per SSE2 one.
pub const LANES: usize = 64;

/// IK of every pose `(x, y, z, alpha, beta, gamma)` (m, rad) of RSS `legs` into `solutions`, with
/// the kernel of `level` ([`SimdLevel::detected`] for the fastest); a level the CPU cannot run
/// falls back to the best one below it that it can. On the calling thread (the caller splits big
/// batches).
///
/// # Panics
/// If `poses` and `solutions` differ in length.
pub fn inverse_kinematics_lanes(
    legs: &[Leg; LEG_COUNT],
    poses: &[[f64; 6]],
    solutions: &mut [IkSolution],
    level: SimdLevel,
) {
    solve_at_level::<RssLegs>(legs, poses, solutions, level);
}

/// The angles (rad) of every pose of RSS `legs` into `angles`, and whether every leg of every
/// pose is [`LegStatus::Ok`]: [`inverse_kinematics_lanes`] for a caller that needs the angles
/// only when all are ok (a strict IK), without the solutions' margins and statuses in memory.
///
/// # Panics
/// If `poses` and `angles` differ in length.
pub fn inverse_kinematics_angles(
    legs: &[Leg; LEG_COUNT],
    poses: &[[f64; 6]],
    angles: &mut [[f64; LEG_COUNT]],
    level: SimdLevel,
) -> bool {
    assert_eq!(poses.len(), angles.len(), "batch input and output lengths differ");
    // The solutions of one block stay on the stack; a few poses (one call from Python) set up a
    // small buffer rather than a block's 6.6 kB.
    if poses.len() <= 4 {
        angles_in_steps::<4>(legs, poses, angles, level)
    } else {
        angles_in_steps::<LANES>(legs, poses, angles, level)
    }
}

/// [`inverse_kinematics_angles`] `STEP` poses at a time.
fn angles_in_steps<const STEP: usize>(
    legs: &[Leg; LEG_COUNT],
    poses: &[[f64; 6]],
    angles: &mut [[f64; LEG_COUNT]],
    level: SimdLevel,
) -> bool {
    let mut solutions = [IkSolution::default(); STEP];
    let mut all_ok = true;
    for (poses, angles) in poses.chunks(STEP).zip(angles.chunks_mut(STEP)) {
        let solutions = &mut solutions[..poses.len()];
        inverse_kinematics_lanes(legs, poses, solutions, level);
        for (angle, solution) in angles.iter_mut().zip(solutions.iter()) {
            *angle = solution.angles_rad;
            all_ok &= solution.is_ok();
        }
    }
    all_ok
}

/// The scalar IK of one pose for these legs ([`inverse_kinematics`](super::inverse_kinematics) over the legs alone): the
/// reference and the fallback.
fn inverse_kinematics_of_legs(legs: &[Leg; LEG_COUNT], pose: &Pose) -> IkSolution {
    let mut solution = IkSolution::default();
    if pose.is_finite() {
        let rotation = pose.rotation();
        for (index, leg) in legs.iter().enumerate() {
            let solved = solve_leg(leg, &(pose.position_m + rotation * leg.platform_joint_m));
            (solution.angles_rad[index], solution.margins[index]) = (solved.angle_rad, solved.margin);
            solution.status[index] = solved.status;
        }
    }
    solution
}

/// The poses of `legs` into `solutions` with `K`'s kernel at `level` (or the best level below it
/// that the CPU runs).
pub(crate) fn solve_at_level<K: LaneKernel>(
    legs: &K::Legs,
    poses: &[[f64; 6]],
    solutions: &mut [K::Solution],
    level: SimdLevel,
) {
    assert_eq!(poses.len(), solutions.len(), "batch input and output lengths differ");
    match level {
        SimdLevel::Scalar => {
            for (solution, pose) in solutions.iter_mut().zip(poses) {
                *solution = K::solve_scalar(legs, &Pose::from_array(*pose));
            }
        }
        #[cfg(target_arch = "x86_64")]
        SimdLevel::Avx512 if K::LOOPS_VECTORISE && level.is_available() => {
            // SAFETY: the CPU has AVX-512F (checked just above).
            unsafe { solve_blocks_avx512::<K>(legs, poses, solutions) }
        }
        #[cfg(target_arch = "x86_64")]
        SimdLevel::Avx2 | SimdLevel::Avx512 if SimdLevel::Avx2.is_available() => {
            // SAFETY: the CPU has AVX2 (checked just above).
            unsafe { solve_blocks_avx2::<K>(legs, poses, solutions) }
        }
        // The baseline: SSE2 intrinsics on x86-64, the lane loops elsewhere (NEON on aarch64).
        #[cfg(target_arch = "x86_64")]
        _ => solve_blocks::<K, F64x2>(legs, poses, solutions),
        #[cfg(not(target_arch = "x86_64"))]
        _ => solve_blocks::<K, f64>(legs, poses, solutions),
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn solve_blocks_avx2<K: LaneKernel>(legs: &K::Legs, poses: &[[f64; 6]], solutions: &mut [K::Solution]) {
    solve_blocks::<K, F64x4>(legs, poses, solutions);
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
fn solve_blocks_avx512<K: LaneKernel>(legs: &K::Legs, poses: &[[f64; 6]], solutions: &mut [K::Solution]) {
    solve_blocks::<K, f64>(legs, poses, solutions);
}

/// One leg kind's lane kernel, called by [`solve_blocks`] (static dispatch: the kernel is inlined
/// into each `#[target_feature]` copy, and so are the intrinsics of its lane type).
pub(crate) trait LaneKernel {
    /// The six legs.
    type Legs;
    /// The IK of one pose.
    type Solution;
    /// The kernel's `f64` lanes (`V::WIDTH == 1`) are loops the compiler vectorises, worth
    /// compiling for AVX-512; else AVX-512 runs the AVX2 kernel.
    const LOOPS_VECTORISE: bool;
    /// IK of the first `count` poses of `columns` (x, y, z, alpha, beta, gamma, each a lane
    /// array; poses that [`lanes_apply`] accepts, zeros past `count`) into `out`, in vectors `V`.
    fn solve_lanes<V: Lanes>(
        legs: &Self::Legs,
        columns: &[[f64; LANES]; 6],
        count: usize,
        out: &mut [Self::Solution],
    );
    /// The scalar IK of one pose (the reference, and the fallback of the poses the lanes refuse).
    fn solve_scalar(legs: &Self::Legs, pose: &Pose) -> Self::Solution;
}

/// The RSS legs' kernel.
struct RssLegs;

impl LaneKernel for RssLegs {
    type Legs = [Leg; LEG_COUNT];
    type Solution = IkSolution;
    const LOOPS_VECTORISE: bool = true;

    #[inline(always)]
    fn solve_lanes<V: Lanes>(
        legs: &Self::Legs,
        columns: &[[f64; LANES]; 6],
        count: usize,
        out: &mut [IkSolution],
    ) {
        // One lane: the loops for the compiler to vectorise; else the intrinsics of `V`.
        if V::WIDTH == 1 {
            solve_lanes_looped(legs, columns, count, out);
        } else {
            solve_lanes_in::<V>(legs, columns, count, out);
        }
    }

    fn solve_scalar(legs: &Self::Legs, pose: &Pose) -> IkSolution {
        inverse_kinematics_of_legs(legs, pose)
    }
}

/// Every block of up to [`LANES`] poses of `legs` through the lane kernel of `K` in vectors `V`;
/// the poses it does not handle are solved by `K`'s scalar IK instead (their lanes computed on a
/// zero pose and overwritten), so that no pose's result depends on the other poses of its block.
#[inline(always)]
pub(crate) fn solve_blocks<K: LaneKernel, V: Lanes>(
    legs: &K::Legs,
    poses: &[[f64; 6]],
    solutions: &mut [K::Solution],
) {
    for (block, out) in poses.chunks(LANES).zip(solutions.chunks_mut(LANES)) {
        let count = block.len().min(out.len()).min(LANES);
        let mut columns = [[0.0; LANES]; 6];
        let mut all_usable = true;
        for (lane, pose) in block[..count].iter().enumerate() {
            let usable = lanes_apply(pose);
            all_usable &= usable;
            for (column, value) in columns.iter_mut().zip(pose) {
                column[lane] = if usable { *value } else { 0.0 };
            }
        }
        K::solve_lanes::<V>(legs, &columns, count, &mut out[..count]);
        if !all_usable {
            for (solution, pose) in out.iter_mut().zip(&block[..count]) {
                if !lanes_apply(pose) {
                    *solution = K::solve_scalar(legs, &Pose::from_array(*pose));
                }
            }
        }
    }
}

/// The lane kernel handles the pose: every value finite, every angle within the exact reduction.
#[inline(always)]
fn lanes_apply(pose: &[f64; 6]) -> bool {
    let mut ok = true;
    for (index, value) in pose.iter().enumerate() {
        ok &= value.is_finite() && (index < 3 || value.abs() <= SIN_COS_MAX_ABS_RAD);
    }
    ok
}

/// The lane kernel over vectors `V`: each step loads `V::WIDTH` poses, keeps their rotation in
/// registers and solves the six legs. The lanes past `count` (zeros, [`LANES`] a multiple of
/// every width) are computed and not written out.
#[inline(always)]
fn solve_lanes_in<V: Lanes>(
    legs: &[Leg; LEG_COUNT],
    columns: &[[f64; LANES]; 6],
    count: usize,
    out: &mut [IkSolution],
) {
    let count = count.min(LANES);
    let mut angle = [[0.0; LANES]; LEG_COUNT];
    let mut margin = [[0.0; LANES]; LEG_COUNT];
    let mut status = [[0.0; LANES]; LEG_COUNT];
    for start in (0..count).step_by(V::WIDTH) {
        let column = |index: usize| V::load(&columns[index][start..]);
        let rotation = rotation_of(column(3), column(4), column(5));
        let position = [column(0), column(1), column(2)];
        for (index, leg) in legs.iter().enumerate() {
            let d = leg_vector(leg, &position, &rotation);
            let (leg_angle, leg_margin, leg_status) = solve_lane(leg, &d);
            leg_angle.store(&mut angle[index][start..]);
            leg_margin.store(&mut margin[index][start..]);
            leg_status.store(&mut status[index][start..]);
        }
    }
    for (lane, solution) in out.iter_mut().enumerate().take(count) {
        for index in 0..LEG_COUNT {
            solution.angles_rad[index] = angle[index][lane];
            solution.margins[index] = margin[index][lane];
            solution.status[index] = status_of_code(status[index][lane]);
        }
    }
}

/// The lane kernel as loops over the lanes of `f64` operations, for the compiler to vectorise
/// (AVX-512 and NEON: 8 and 2 lanes): the rotation loop, then a loop per leg. The lane loops
/// have a run-time trip count (a remainder runs the same operations on scalars, to the same bits).
#[inline(always)]
fn solve_lanes_looped(
    legs: &[Leg; LEG_COUNT],
    columns: &[[f64; LANES]; 6],
    count: usize,
    out: &mut [IkSolution],
) {
    // (Clamped, so that the lane loops carry no bounds check: a check would stop vectorisation.)
    let count = count.min(LANES);
    let mut rotation = [[0.0; LANES]; 9];
    for lane in 0..count {
        let lane_rotation = rotation_of(columns[3][lane], columns[4][lane], columns[5][lane]);
        for (row, value) in rotation.iter_mut().zip(lane_rotation) {
            row[lane] = value;
        }
    }
    for (index, leg) in legs.iter().enumerate() {
        let mut angle = [0.0; LANES];
        let mut margin = [0.0; LANES];
        let mut status = [0.0; LANES];
        for lane in 0..count {
            let position = [columns[0][lane], columns[1][lane], columns[2][lane]];
            let lane_rotation: [f64; 9] = std::array::from_fn(|row| rotation[row][lane]);
            let solved = solve_lane(leg, &leg_vector(leg, &position, &lane_rotation));
            (angle[lane], margin[lane], status[lane]) = solved;
        }
        for (solution, ((angle, margin), status)) in
            out.iter_mut().zip(angle.iter().zip(&margin).zip(&status))
        {
            solution.angles_rad[index] = *angle;
            solution.margins[index] = *margin;
            solution.status[index] = status_of_code(*status);
        }
    }
}

/// The status of its `#[repr(u8)]` code held as an `f64` lane (0–4).
#[inline(always)]
fn status_of_code(code: f64) -> LegStatus {
    STATUS_OF_CODE[(code as usize) & 7]
}

/// The statuses by their `#[repr(u8)]` codes (codes 5–7 never occur).
const STATUS_OF_CODE: [LegStatus; 8] = [
    LegStatus::Ok,
    LegStatus::OutsideLimits,
    LegStatus::Unreachable,
    LegStatus::NonFinite,
    LegStatus::OtherAssembly,
    LegStatus::NonFinite,
    LegStatus::NonFinite,
    LegStatus::NonFinite,
];

/// `R = Rz(gamma) Ry(beta) Rx(alpha)` per lane, row-major (as `AngleTrig::rotation`).
#[inline(always)]
pub(crate) fn rotation_of<V: Lanes>(alpha: V, beta: V, gamma: V) -> [V; 9] {
    let (sa, ca) = sin_cos_lanes(alpha);
    let (sb, cb) = sin_cos_lanes(beta);
    let (sg, cg) = sin_cos_lanes(gamma);
    [
        cg * cb,
        cg * sb * sa - sg * ca,
        cg * sb * ca + sg * sa,
        sg * cb,
        sg * sb * sa + cg * ca,
        sg * sb * ca - cg * sa,
        -sb,
        cb * sa,
        cb * ca,
    ]
}

/// `p + R a − c` per lane (m): `a` the leg's platform joint, `c` its crank centre.
#[inline(always)]
fn leg_vector<V: Lanes>(leg: &Leg, position: &[V; 3], r: &[V; 9]) -> [V; 3] {
    let (a, c) = (&leg.platform_joint_m, &leg.crank_centre_m);
    let (ax, ay, az) = (V::splat(a.x), V::splat(a.y), V::splat(a.z));
    [
        position[0] + (r[0] * ax + r[1] * ay + r[2] * az) - V::splat(c.x),
        position[1] + (r[3] * ax + r[4] * ay + r[5] * az) - V::splat(c.y),
        position[2] + (r[6] * ax + r[7] * ay + r[8] * az) - V::splat(c.z),
    ]
}

/// One leg per lane, branch-free: `(angle rad, margin, status code)` as
/// [`solve_leg`](super::solve_leg) gives them, for `d` = platform joint − crank centre (m).
#[inline(always)]
fn solve_lane<V: Lanes>(leg: &Leg, d: &[V; 3]) -> (V, V, V) {
    let dot = |v: &nalgebra::Vector3<f64>| d[0] * V::splat(v.x) + d[1] * V::splat(v.y) + d[2] * V::splat(v.z);
    let two_l_bt = V::splat(2.0 * leg.l_bt_m);
    let p = two_l_bt * dot(&leg.e1);
    let q = two_l_bt * dot(&leg.e2);
    let lengths = V::splat(leg.l_bt_m * leg.l_bt_m);
    let k = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]) + lengths - V::splat(leg.l_at_m * leg.l_at_m);
    let rho = (p * p + q * q).sqrt();
    let k_abs = k.abs();
    let (zero, infinity) = (V::splat(0.0), V::splat(f64::INFINITY));
    let non_finite = V::not(V::and(rho.abs().lt(infinity), k_abs.lt(infinity)));
    let rho_zero = rho.eq(zero);
    let unreachable = V::or(rho_zero, rho.lt(k_abs));
    let other_assembly = (dot(&leg.crank_axis) * V::splat(leg.assembly_side)).lt(zero);
    // NaN where unreachable: the selects below keep it out of the results.
    let s = V::splat(leg.ik_branch.sign()) * ((rho - k_abs) * (rho + k_abs)).sqrt();
    let cos_phi = p * k - q * s;
    let sin_phi = q * k + p * s;
    let (cos_theta0, sin_theta0) = (V::splat(leg.cos_theta0), V::splat(leg.sin_theta0));
    let angle =
        atan2_lanes(sin_phi * cos_theta0 - cos_phi * sin_theta0, cos_phi * cos_theta0 + sin_phi * sin_theta0);
    let [lower, upper] = leg.joint_limits_rad.map(V::splat);
    let within = V::and(lower.le(angle), angle.le(upper));
    let code = |status: LegStatus| V::splat(f64::from(status as u8));
    let status = V::select(within, code(LegStatus::Ok), code(LegStatus::OutsideLimits));
    let status = V::select(other_assembly, code(LegStatus::OtherAssembly), status);
    let status = V::select(unreachable, code(LegStatus::Unreachable), status);
    let status = V::select(non_finite, code(LegStatus::NonFinite), status);
    let nan = V::splat(f64::NAN);
    let margin = V::select(rho_zero, V::splat(f64::NEG_INFINITY), V::splat(1.0) - k_abs / rho);
    let margin = V::select(non_finite, nan, margin);
    let solved = V::not(V::or(V::or(non_finite, unreachable), other_assembly));
    (V::select(solved, angle, nan), margin, status)
}
