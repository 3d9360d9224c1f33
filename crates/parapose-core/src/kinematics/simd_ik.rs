//! Batch inverse kinematics of the RSS legs, [`LANES`] poses per step in vector registers.
//!
//! The poses are taken [`LANES`] at a time into a struct of arrays; the rotation (three
//! [`sin_cos`]) and, per leg, the sphere ∩ circle solution (one [`atan2`], one `sqrt`, one
//! division) are computed for all lanes by the same straight-line code, which the compiler turns
//! into SSE2, AVX2 or AVX-512 instructions in three copies of the kernel; the copy is chosen at run
//! time from the CPU's features ([`SimdLevel::detected`]). The formulas, order of operations and
//! statuses are those of [`solve_leg`](super::solve_leg) (docs/design.md §3): the angles agree with
//! the scalar IK to a few ulp (≤ 1e-14 rad over the workspace; `tests/simd_kinematics.rs`), the
//! statuses exactly away from `|K| = ρ` (where one ulp decides reach), and every kernel gives the
//! same bits (no fused multiply-add is used).
//!
//! A block with a non-finite value or an angle beyond [`SIN_COS_MAX_ABS_RAD`] is solved by the
//! scalar IK instead, pose by pose, so that those poses get the scalar path's statuses; the
//! last, partial block is padded with copies of its last pose. Nothing is allocated.

use super::ik::{solve_leg, IkSolution, LegStatus};
use super::simd_math::{atan2, sin_cos, SIN_COS_MAX_ABS_RAD};
use crate::model::{Leg, LEG_COUNT};
use crate::pose::Pose;

/// Poses per kernel step: one AVX-512 register of `f64`, two AVX2 ones, four SSE2 ones.
pub const LANES: usize = 8;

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

/// Every block of [`LANES`] poses through [`solve_block`] (inlined into each kernel copy).
#[inline(always)]
fn solve_blocks(legs: &[Leg; LEG_COUNT], poses: &[[f64; 6]], solutions: &mut [IkSolution]) {
    let (blocks, rest) = poses.as_chunks::<LANES>();
    let (out_blocks, out_rest) = solutions.as_chunks_mut::<LANES>();
    for (block, out) in blocks.iter().zip(out_blocks) {
        solve_block(legs, block, out);
    }
    if let Some(last) = rest.last() {
        let mut block = [*last; LANES];
        block[..rest.len()].copy_from_slice(rest);
        let mut out = [IkSolution::default(); LANES];
        solve_block(legs, &block, &mut out);
        out_rest.copy_from_slice(&out[..rest.len()]);
    }
}

/// The lane kernel handles the block: every value finite, every angle within the exact reduction.
#[inline(always)]
fn lanes_apply(block: &[[f64; 6]; LANES]) -> bool {
    let mut ok = true;
    for pose in block {
        for (index, value) in pose.iter().enumerate() {
            ok &= value.is_finite() && (index < 3 || value.abs() <= SIN_COS_MAX_ABS_RAD);
        }
    }
    ok
}

/// IK of one block of poses, lane by lane.
#[inline(always)]
fn solve_block(legs: &[Leg; LEG_COUNT], block: &[[f64; 6]; LANES], out: &mut [IkSolution; LANES]) {
    if !lanes_apply(block) {
        for (solution, pose) in out.iter_mut().zip(block) {
            *solution = inverse_kinematics_of_legs(legs, &Pose::from_array(*pose));
        }
        return;
    }
    let column = |c: usize| -> [f64; LANES] { std::array::from_fn(|lane| block[lane][c]) };
    let position = [column(0), column(1), column(2)];
    let rotation = rotations(&column(3), &column(4), &column(5));
    for (index, leg) in legs.iter().enumerate() {
        let mut angle = [0.0; LANES];
        let mut margin = [0.0; LANES];
        let mut status = [0u8; LANES];
        for lane in 0..LANES {
            let r = |row: usize, col: usize| rotation[3 * row + col][lane];
            let a = &leg.platform_joint_m;
            // d = p + R a − crank centre, m.
            let d: [f64; 3] = std::array::from_fn(|row| {
                position[row][lane] + (r(row, 0) * a.x + r(row, 1) * a.y + r(row, 2) * a.z)
                    - leg.crank_centre_m[row]
            });
            let solved = solve_lane(leg, &d);
            angle[lane] = solved.0;
            margin[lane] = solved.1;
            status[lane] = solved.2;
        }
        for (lane, solution) in out.iter_mut().enumerate() {
            solution.angles_rad[index] = angle[lane];
            solution.margins[index] = margin[lane];
            solution.status[index] = STATUS_OF_CODE[usize::from(status[lane] & 7)];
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
fn rotations(alpha: &[f64; LANES], beta: &[f64; LANES], gamma: &[f64; LANES]) -> [[f64; LANES]; 9] {
    let mut rotation = [[0.0; LANES]; 9];
    for lane in 0..LANES {
        let (sa, ca) = sin_cos(alpha[lane]);
        let (sb, cb) = sin_cos(beta[lane]);
        let (sg, cg) = sin_cos(gamma[lane]);
        let entries = [
            cg * cb,
            cg * sb * sa - sg * ca,
            cg * sb * ca + sg * sa,
            sg * cb,
            sg * sb * sa + cg * ca,
            sg * sb * ca - cg * sa,
            -sb,
            cb * sa,
            cb * ca,
        ];
        for (entry, value) in rotation.iter_mut().zip(entries) {
            entry[lane] = value;
        }
    }
    rotation
}

/// One leg for one lane, branch-free: `(angle rad, margin, status code)` as
/// [`solve_leg`](super::solve_leg) gives them, for `d` = platform joint − crank centre (m).
#[inline(always)]
fn solve_lane(leg: &Leg, d: &[f64; 3]) -> (f64, f64, u8) {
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
        LegStatus::NonFinite as u8
    } else if unreachable {
        LegStatus::Unreachable as u8
    } else if other_assembly {
        LegStatus::OtherAssembly as u8
    } else if within {
        LegStatus::Ok as u8
    } else {
        LegStatus::OutsideLimits as u8
    };
    let margin = if non_finite {
        f64::NAN
    } else if rho == 0.0 {
        f64::NEG_INFINITY
    } else {
        1.0 - k_abs / rho
    };
    let angle = if status <= LegStatus::OutsideLimits as u8 { angle } else { f64::NAN };
    (angle, margin, status)
}
