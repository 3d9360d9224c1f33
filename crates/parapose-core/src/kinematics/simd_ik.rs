//! Batch inverse kinematics of the RSS legs, several poses per instruction.
//!
//! The poses are taken up to [`LANES`] at a time into a struct of arrays; the rotation (three
//! [`sin_cos`]) and, per leg, the sphere ∩ circle solution (one [`atan2`], two `sqrt`, two
//! divisions) are computed by branch-free loops over the lanes, compiled in three copies of the
//! kernel (AVX-512F, AVX2, the target's baseline) of which the CPU's best runs
//! ([`SimdLevel::detected`]). LLVM vectorises the loops of the AVX-512 copy 8 lanes wide; in the
//! AVX2 and baseline copies it vectorises the rotation and keeps the leg loop scalar (its cost
//! model, `-C remark=loop-vectorize`: "vectorization is not beneficial"), so on a CPU without
//! AVX-512 the batch runs at about the scalar IK's speed (`cargo bench --bench kinematics -- ik/`).
//! The formulas, order of operations and statuses are those of [`solve_leg`](super::solve_leg)
//! (docs/design.md §3): the angles agree with the scalar IK to a few ulp (≤ 1e-14 rad over the
//! workspace; `tests/simd_kinematics.rs`), the statuses exactly away from `|K| = ρ` (where one ulp
//! decides reach), and every kernel, vector or scalar remainder, gives the same bits (no fused
//! multiply-add is used).
//!
//! A pose with a non-finite value or an angle beyond [`SIN_COS_MAX_ABS_RAD`] is solved by the
//! scalar IK instead (its lane computes a zero pose, then is overwritten), so that it gets the
//! scalar path's statuses and no pose's result depends on its neighbours. Nothing is allocated.

use super::ik::{solve_leg, IkSolution, LegStatus};
use super::simd_math::{atan2, sin_cos, SIN_COS_MAX_ABS_RAD};
use crate::model::{Leg, LEG_COUNT};
use crate::pose::Pose;

/// Poses per kernel block: the lane loops run over up to this many poses, 8 per AVX-512
/// instruction, 4 per AVX2 one, 2 per SSE2 one.
pub const LANES: usize = 64;

/// Which copy of the batch-IK kernel runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, strum::IntoStaticStr, strum::VariantArray)]
#[strum(serialize_all = "snake_case")]
pub enum SimdLevel {
    /// No lanes: the scalar IK ([`solve_leg`] per leg) pose by pose (the reference).
    Scalar,
    /// The lane kernel for the target's baseline (SSE2 on x86-64, NEON on aarch64).
    Baseline,
    /// The lane kernel compiled for AVX2 (x86-64).
    Avx2,
    /// The lane kernel compiled for AVX-512F (x86-64).
    Avx512,
}

impl SimdLevel {
    /// Stable snake-case name.
    pub fn name(self) -> &'static str {
        self.into()
    }

    /// The fastest level this CPU runs (AVX-512F, else AVX2, else the baseline kernel).
    pub fn detected() -> SimdLevel {
        use std::sync::OnceLock;
        static DETECTED: OnceLock<SimdLevel> = OnceLock::new();
        *DETECTED.get_or_init(|| {
            [SimdLevel::Avx512, SimdLevel::Avx2]
                .into_iter()
                .find(|level| level.is_available())
                .unwrap_or(SimdLevel::Baseline)
        })
    }

    /// True when this CPU can run the level.
    pub fn is_available(self) -> bool {
        match self {
            SimdLevel::Scalar | SimdLevel::Baseline => true,
            #[cfg(target_arch = "x86_64")]
            SimdLevel::Avx2 => std::arch::is_x86_feature_detected!("avx2"),
            #[cfg(target_arch = "x86_64")]
            SimdLevel::Avx512 => std::arch::is_x86_feature_detected!("avx512f"),
            #[cfg(not(target_arch = "x86_64"))]
            SimdLevel::Avx2 | SimdLevel::Avx512 => false,
        }
    }
}

/// IK of every pose `(x, y, z, alpha, beta, gamma)` (m, rad) of RSS `legs` into `solutions`, with
/// the kernel of `level` ([`SimdLevel::detected`] for the fastest); a level the CPU cannot run
/// falls back to [`SimdLevel::Baseline`]. On the calling thread (the caller splits big batches).
///
/// # Panics
/// If `poses` and `solutions` differ in length.
pub fn inverse_kinematics_lanes(
    legs: &[Leg; LEG_COUNT],
    poses: &[[f64; 6]],
    solutions: &mut [IkSolution],
    level: SimdLevel,
) {
    assert_eq!(poses.len(), solutions.len(), "batch input and output lengths differ");
    match level {
        SimdLevel::Scalar => {
            for (solution, pose) in solutions.iter_mut().zip(poses) {
                *solution = inverse_kinematics_of_legs(legs, &Pose::from_array(*pose));
            }
        }
        #[cfg(target_arch = "x86_64")]
        SimdLevel::Avx512 if level.is_available() => {
            // SAFETY: the CPU has AVX-512F (checked just above).
            unsafe { solve_blocks_avx512(legs, poses, solutions) }
        }
        #[cfg(target_arch = "x86_64")]
        SimdLevel::Avx2 if level.is_available() => {
            // SAFETY: the CPU has AVX2 (checked just above).
            unsafe { solve_blocks_avx2(legs, poses, solutions) }
        }
        _ => solve_blocks(legs, poses, solutions),
    }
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

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn solve_blocks_avx2(legs: &[Leg; LEG_COUNT], poses: &[[f64; 6]], solutions: &mut [IkSolution]) {
    solve_blocks(legs, poses, solutions);
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
fn solve_blocks_avx512(legs: &[Leg; LEG_COUNT], poses: &[[f64; 6]], solutions: &mut [IkSolution]) {
    solve_blocks(legs, poses, solutions);
}

/// Every block of up to [`LANES`] poses through [`solve_block`] (inlined into each kernel copy).
#[inline(always)]
fn solve_blocks(legs: &[Leg; LEG_COUNT], poses: &[[f64; 6]], solutions: &mut [IkSolution]) {
    for (block, out) in poses.chunks(LANES).zip(solutions.chunks_mut(LANES)) {
        solve_block(legs, block, out);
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

/// IK of one block of at most [`LANES`] poses: the lane kernel, and the scalar IK for the poses
/// it does not handle (their lanes computed on a zero pose and overwritten), so that no pose's
/// result depends on the other poses of its block.
#[inline(always)]
fn solve_block(legs: &[Leg; LEG_COUNT], block: &[[f64; 6]], out: &mut [IkSolution]) {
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
    solve_lanes(legs, &columns, count, &mut out[..count]);
    if !all_usable {
        for (solution, pose) in out.iter_mut().zip(&block[..count]) {
            if !lanes_apply(pose) {
                *solution = inverse_kinematics_of_legs(legs, &Pose::from_array(*pose));
            }
        }
    }
}

/// The lane kernel: IK of the first `count` poses of `columns` (x, y, z, alpha, beta, gamma, each
/// a lane array; poses that [`lanes_apply`] accepts). The lane loops have a run-time trip count,
/// so the compiler vectorises them at the width of the kernel's instruction set (a remainder runs
/// the same operations on scalars, to the same bits).
#[inline(always)]
fn solve_lanes(legs: &[Leg; LEG_COUNT], columns: &[[f64; LANES]; 6], count: usize, out: &mut [IkSolution]) {
    // (Clamped, so that the lane loops carry no bounds check: a check would stop vectorisation.)
    let count = count.min(LANES);
    let rotation = rotations(&columns[3], &columns[4], &columns[5], count);
    for (index, leg) in legs.iter().enumerate() {
        let mut angle = [0.0; LANES];
        let mut margin = [0.0; LANES];
        // Status codes as 64-bit lanes, like the f64 lanes (narrowing to bytes does not vectorise).
        let mut status = [0u64; LANES];
        // Plain locals and constant indices: no bounds check or closure is left in the lane loop.
        let (a, c, r) = (&leg.platform_joint_m, &leg.crank_centre_m, &rotation);
        for lane in 0..count {
            // d = p + R a − crank centre, m.
            let d = [
                columns[0][lane] + (r[0][lane] * a.x + r[1][lane] * a.y + r[2][lane] * a.z) - c.x,
                columns[1][lane] + (r[3][lane] * a.x + r[4][lane] * a.y + r[5][lane] * a.z) - c.y,
                columns[2][lane] + (r[6][lane] * a.x + r[7][lane] * a.y + r[8][lane] * a.z) - c.z,
            ];
            let solved = solve_lane(leg, &d);
            angle[lane] = solved.0;
            margin[lane] = solved.1;
            status[lane] = solved.2;
        }
        for (solution, ((angle, margin), status)) in
            out.iter_mut().zip(angle.iter().zip(&margin).zip(&status))
        {
            solution.angles_rad[index] = *angle;
            solution.margins[index] = *margin;
            solution.status[index] = STATUS_OF_CODE[(status & 7) as usize];
        }
    }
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
fn rotations(
    alpha: &[f64; LANES],
    beta: &[f64; LANES],
    gamma: &[f64; LANES],
    count: usize,
) -> [[f64; LANES]; 9] {
    let mut rotation = [[0.0; LANES]; 9];
    for lane in 0..count.min(LANES) {
        let (sa, ca) = sin_cos(alpha[lane]);
        let (sb, cb) = sin_cos(beta[lane]);
        let (sg, cg) = sin_cos(gamma[lane]);
        let r = &mut rotation;
        r[0][lane] = cg * cb;
        r[1][lane] = cg * sb * sa - sg * ca;
        r[2][lane] = cg * sb * ca + sg * sa;
        r[3][lane] = sg * cb;
        r[4][lane] = sg * sb * sa + cg * ca;
        r[5][lane] = sg * sb * ca - cg * sa;
        r[6][lane] = -sb;
        r[7][lane] = cb * sa;
        r[8][lane] = cb * ca;
    }
    rotation
}

/// One leg for one lane, branch-free: `(angle rad, margin, status code)` as
/// [`solve_leg`](super::solve_leg) gives them, for `d` = platform joint − crank centre (m).
#[inline(always)]
fn solve_lane(leg: &Leg, d: &[f64; 3]) -> (f64, f64, u64) {
    let dot = |v: &nalgebra::Vector3<f64>| d[0] * v.x + d[1] * v.y + d[2] * v.z;
    let p = 2.0 * leg.l_bt_m * dot(&leg.e1);
    let q = 2.0 * leg.l_bt_m * dot(&leg.e2);
    let k = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]) + leg.l_bt_m * leg.l_bt_m - leg.l_at_m * leg.l_at_m;
    let rho = (p * p + q * q).sqrt();
    let k_abs = k.abs();
    let non_finite = !(rho.is_finite() && k.is_finite());
    let unreachable = rho == 0.0 || k_abs > rho;
    let other_assembly = dot(&leg.crank_axis) * leg.assembly_side < 0.0;
    // NaN where unreachable: the selects below keep it out of the results.
    let s = leg.ik_branch.sign() * ((rho - k_abs) * (rho + k_abs)).sqrt();
    let cos_phi = p * k - q * s;
    let sin_phi = q * k + p * s;
    let angle = atan2(
        sin_phi * leg.cos_theta0 - cos_phi * leg.sin_theta0,
        cos_phi * leg.cos_theta0 + sin_phi * leg.sin_theta0,
    );
    let within = angle >= leg.joint_limits_rad[0] && angle <= leg.joint_limits_rad[1];
    let status = if non_finite {
        LegStatus::NonFinite as u64
    } else if unreachable {
        LegStatus::Unreachable as u64
    } else if other_assembly {
        LegStatus::OtherAssembly as u64
    } else if within {
        LegStatus::Ok as u64
    } else {
        LegStatus::OutsideLimits as u64
    };
    let margin = if non_finite {
        f64::NAN
    } else if rho == 0.0 {
        f64::NEG_INFINITY
    } else {
        1.0 - k_abs / rho
    };
    let angle = if status <= LegStatus::OutsideLimits as u64 { angle } else { f64::NAN };
    (angle, margin, status)
}
