//! Forward kinematics: damped Newton–Raphson on the six closure equations, verified by IK.
//!
//! For fixed actuator angles the crank tips `T_i` are fixed, and the pose solves
//! `f_i(pose) = |p + R a_i − T_i|² − L_AT,i² = 0`. Each iteration solves `J_x Δ = −f` (LU of the
//! analytic 6×6 Jacobian) and halves the step until the residual norm decreases. The result is
//! accepted only when `IK(pose)` reproduces the input angles: that selects the assembly mode the
//! IK branches describe (the thesis's "numerical verification"). Bounded work, no allocation.

use nalgebra::{Vector3, Vector6};

use super::ik::{inverse_kinematics, solve_leg, wrap_angle, IkSolution};
use super::jacobian::ClosureEval;
use crate::model::{RobotModel, LEG_COUNT};
use crate::pose::Pose;

/// Settings of the forward-kinematics solver.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FkOptions {
    /// Newton steps at most.
    pub max_iterations: u32,
    /// Converged when every leg-length error `|f_i| / (2 L_AT,i)` is at most this, m.
    pub tolerance_m: f64,
    /// Step halvings at most per iteration before the solve is declared stalled.
    pub max_step_halvings: u32,
    /// Verification: `|IK(pose) − θ|` per leg at most this, rad. A leg-length error of
    /// `tolerance_m` moves an angle by about `tolerance_m / L_BT` (more near a serial
    /// singularity), so keep this well above `tolerance_m / L_BT`.
    pub verify_tolerance_rad: f64,
    /// Verification of a strut (6-UPS) robot through `ParallelRobot`: `|IK(pose) − q|` per leg
    /// at most this, m (the 6-RSS solver does not read it).
    pub verify_tolerance_m: f64,
}

impl Default for FkOptions {
    fn default() -> Self {
        Self {
            max_iterations: 50,
            tolerance_m: 1e-14,
            max_step_halvings: 30,
            verify_tolerance_rad: 1e-9,
            verify_tolerance_m: 1e-11,
        }
    }
}

/// Outcome code of a forward-kinematics solve; stable numbers for the FFI and logs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, strum::IntoStaticStr, strum::VariantArray)]
#[strum(serialize_all = "snake_case")]
#[repr(u8)]
pub enum FkStatus {
    /// Converged and verified.
    Converged = 0,
    /// An input angle or the guess is NaN or infinite.
    NonFiniteInput = 1,
    /// `max_iterations` reached without convergence.
    NotConverged = 2,
    /// The platform Jacobian is singular at an iterate (parallel singularity).
    Singular = 3,
    /// Converged to a pose whose IK does not give the input angles (another assembly mode or a
    /// pose outside the IK branches).
    VerificationFailed = 4,
    /// No step length reduced the residual (the guess is too far, or no solution exists).
    Stalled = 5,
}

impl FkStatus {
    /// Stable snake-case name.
    pub fn name(self) -> &'static str {
        self.into()
    }
}

/// A verified forward-kinematics solution (angles wrapped to `(−π, π]`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FkSolution {
    /// The platform pose, m and rad.
    pub pose: Pose,
    /// Newton steps taken.
    pub iterations: u32,
    /// Largest leg-length error at the solution, m.
    pub residual_m: f64,
}

/// A failed forward-kinematics solve. It carries no pose: a pose that failed is never returned.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
#[error("forward kinematics failed: {} after {iterations} iterations", status.name())]
pub struct FkFailure {
    /// Why it failed (never `Converged`).
    pub status: FkStatus,
    /// Newton steps taken.
    pub iterations: u32,
}

fn leg_length_error_m(model: &RobotModel, residual: &nalgebra::Vector6<f64>) -> f64 {
    model
        .legs()
        .iter()
        .zip(residual.iter())
        .map(|(leg, f)| (f / (2.0 * leg.l_at_m)).abs())
        .fold(0.0, f64::max)
}

/// Solve the pose for actuator angles `angles_rad`, starting from `guess`.
pub fn forward_kinematics(
    model: &RobotModel,
    angles_rad: &[f64; LEG_COUNT],
    guess: &Pose,
    options: &FkOptions,
) -> Result<FkSolution, FkFailure> {
    forward_kinematics_verified(model, angles_rad, guess, options).map(|(solution, _)| solution)
}

/// [`forward_kinematics`], also returning the IK that verified the solution: bit for bit
/// `inverse_kinematics(model, &solution.pose)` (the same platform joints and legs, see
/// [`verify`]), so a caller that needs the IK of the solved pose on the same robot (the
/// simulator's controller, with ideal feedback) need not compute it again.
pub(crate) fn forward_kinematics_verified(
    model: &RobotModel,
    angles_rad: &[f64; LEG_COUNT],
    guess: &Pose,
    options: &FkOptions,
) -> Result<(FkSolution, IkSolution), FkFailure> {
    let fail = |status, iterations| Err(FkFailure { status, iterations });
    if !(angles_rad.iter().all(|a| a.is_finite()) && guess.is_finite()) {
        return fail(FkStatus::NonFiniteInput, 0);
    }
    let mut tips = [Vector3::zeros(); LEG_COUNT];
    for (index, leg) in model.legs().iter().enumerate() {
        tips[index] = leg.crank_tip(angles_rad[index]);
    }
    let mut pose = *guess;
    let mut iterations = 0;
    // The closure at the current iterate (the accepted line-search candidate's): its residual,
    // then its Jacobian or its platform joints for the verification, from one set of sines and
    // cosines. Each Newton step costs one Jacobian and (normally) one residual evaluation. Two
    // slots, the current iterate's and the candidate's, so that accepting one copies nothing.
    let mut evals = [ClosureEval::new(model, &pose, &tips), ClosureEval::unevaluated()];
    let mut current = 0;
    loop {
        let residual = evals[current].residual;
        let error_m = leg_length_error_m(model, &residual);
        if !error_m.is_finite() {
            return fail(FkStatus::Stalled, iterations);
        }
        if error_m <= options.tolerance_m {
            let wrapped = pose.rpy_rad.map(wrap_angle);
            // Unless wrapping moved an angle, the IK of the result has these platform joints.
            let unchanged = wrapped.iter().zip(pose.rpy_rad.iter()).all(|(a, b)| a.to_bits() == b.to_bits());
            pose.rpy_rad = wrapped;
            let points = if unchanged { Some(&evals[current].points_m) } else { None };
            return verify(model, angles_rad, pose, points, iterations, error_m, options);
        }
        if iterations >= options.max_iterations {
            return fail(FkStatus::NotConverged, iterations);
        }
        let jacobian = evals[current].jacobian_rows(model);
        let Some(step) = lu_solve(&jacobian, &(-residual)) else {
            return fail(FkStatus::Singular, iterations);
        };
        if !step.iter().all(|v| v.is_finite()) {
            return fail(FkStatus::Singular, iterations);
        }
        let norm = residual.norm();
        let start = pose.to_vector();
        let mut scale = 1.0;
        let mut halvings = 0;
        loop {
            let candidate = Pose::from_vector(&(start + scale * step));
            let other = 1 - current;
            evals[other].update(model, &candidate, &tips);
            if evals[other].residual.norm() < norm {
                pose = candidate;
                current = other;
                break;
            }
            if halvings >= options.max_step_halvings {
                return fail(FkStatus::Stalled, iterations);
            }
            halvings += 1;
            scale *= 0.5;
        }
        iterations += 1;
    }
}

/// `x` with `M · x = rhs` for the matrix `M` of `rows`, by LU decomposition with partial
/// pivoting; `None` when a pivot is zero (singular matrix).
///
/// This is nalgebra's `matrix.lu().solve(rhs)` operation for operation (the same pivot choice,
/// the first largest `|a|` of the column; the same multiplications by the pivot's reciprocal and
/// updates `a − l·u` in the same order; the same substitutions), so its result is the same to
/// the bit, but on stack arrays without nalgebra's generic views (4–5× fewer instructions).
/// The test `lu_solve_equals_nalgebra_bit_for_bit` checks it.
#[inline]
pub(crate) fn lu_solve(rows: &[[f64; LU_N]; LU_N], rhs: &Vector6<f64>) -> Option<Vector6<f64>> {
    // m[row][column]; below the diagonal the multipliers of L (unit diagonal), above and on it U.
    let mut m = *rows;
    // One call per column with the column as a constant, so that every loop has constant bounds
    // and unrolls completely.
    let mut pivots = [0; LU_N];
    lu_column::<0>(&mut m, &mut pivots);
    lu_column::<1>(&mut m, &mut pivots);
    lu_column::<2>(&mut m, &mut pivots);
    lu_column::<3>(&mut m, &mut pivots);
    lu_column::<4>(&mut m, &mut pivots);
    lu_column::<5>(&mut m, &mut pivots);
    let mut x = [0.0; LU_N];
    x.copy_from_slice(rhs.as_slice());
    for (i, &pivot) in pivots.iter().enumerate() {
        x.swap(i, pivot);
    }
    forward_substitution::<0>(&m, &mut x);
    forward_substitution::<1>(&m, &mut x);
    forward_substitution::<2>(&m, &mut x);
    forward_substitution::<3>(&m, &mut x);
    forward_substitution::<4>(&m, &mut x);
    let solvable = back_substitution::<5>(&m, &mut x)
        && back_substitution::<4>(&m, &mut x)
        && back_substitution::<3>(&m, &mut x)
        && back_substitution::<2>(&m, &mut x)
        && back_substitution::<1>(&m, &mut x)
        && back_substitution::<0>(&m, &mut x);
    solvable.then(|| Vector6::from(x))
}

/// Order of the systems [`lu_solve`] solves.
const LU_N: usize = 6;

/// Step `I` of the elimination (nalgebra's `gauss_step`/`gauss_step_swap`): the pivot row
/// `pivots[I]` (the first largest `|m[r][I]|`, `r ≥ I`) swapped into row `I`, the multipliers
/// `m[r][I] / pivot` (as `· (1/pivot)`) stored below the diagonal and `m[r][k] −= m[I][k] · l_r`.
/// A zero column is left as it is.
#[inline(always)]
#[allow(clippy::needless_range_loop)] // index loops with constant bounds: they unroll
fn lu_column<const I: usize>(m: &mut [[f64; LU_N]; LU_N], pivots: &mut [usize; LU_N]) {
    let mut pivot = I;
    let mut largest = m[I][I].abs();
    for r in I + 1..LU_N {
        if m[r][I].abs() > largest {
            largest = m[r][I].abs();
            pivot = r;
        }
    }
    pivots[I] = I;
    let diag = m[pivot][I];
    if diag == 0.0 {
        return;
    }
    if pivot != I {
        pivots[I] = pivot;
        m.swap(I, pivot);
    }
    let inverse = 1.0 / diag;
    for r in I + 1..LU_N {
        m[r][I] *= inverse;
        let l = m[r][I];
        for k in I + 1..LU_N {
            m[r][k] += -m[I][k] * l;
        }
    }
}

/// Column `I` of `L y = b` (unit diagonal): `x[r] −= x[I] · m[r][I]` below row `I`.
#[inline(always)]
fn forward_substitution<const I: usize>(m: &[[f64; LU_N]; LU_N], x: &mut [f64; LU_N]) {
    let coefficient = x[I];
    for r in I + 1..LU_N {
        x[r] += -coefficient * m[r][I];
    }
}

/// Row `I` of `U x = y`: `x[I] /= m[I][I]`, then `x[r] −= x[I] · m[r][I]` above it; `false` for
/// a zero pivot.
#[inline(always)]
fn back_substitution<const I: usize>(m: &[[f64; LU_N]; LU_N], x: &mut [f64; LU_N]) -> bool {
    let diag = m[I][I];
    if diag == 0.0 {
        return false;
    }
    let coefficient = x[I] / diag;
    x[I] = coefficient;
    for r in 0..I {
        x[r] += -coefficient * m[r][I];
    }
    true
}

/// Accept `pose` when its IK reproduces `angles_rad`; returns it with that IK. `points_m`, when
/// given, are the platform joints `p + R a_i` of this very pose, computed by the last residual
/// evaluation with the IK's own arithmetic (`pose.position_m + R · a_i` with the same `R`), so
/// the IK need not compute them (nor `R`) again: the legs' solutions are bit for bit those of
/// `inverse_kinematics(model, &pose)`.
fn verify(
    model: &RobotModel,
    angles_rad: &[f64; LEG_COUNT],
    pose: Pose,
    points_m: Option<&[Vector3<f64>; LEG_COUNT]>,
    iterations: u32,
    residual_m: f64,
    options: &FkOptions,
) -> Result<(FkSolution, IkSolution), FkFailure> {
    let ik = match points_m {
        Some(points) if pose.is_finite() => {
            let mut ik = IkSolution::default();
            for (index, (leg, point)) in model.legs().iter().zip(points).enumerate() {
                let solution = solve_leg(leg, point);
                ik.angles_rad[index] = solution.angle_rad;
                ik.margins[index] = solution.margin;
                ik.status[index] = solution.status;
            }
            ik
        }
        _ => inverse_kinematics(model, &pose),
    };
    let reproduced = ik.is_reachable()
        && ik
            .angles_rad
            .iter()
            .zip(angles_rad)
            .all(|(solved, given)| wrap_angle(solved - given).abs() <= options.verify_tolerance_rad);
    if reproduced {
        Ok((FkSolution { pose, iterations, residual_m }, ik))
    } else {
        Err(FkFailure { status: FkStatus::VerificationFailed, iterations })
    }
}

#[cfg(test)]
mod tests {
    use nalgebra::Matrix6;

    use super::*;
    use crate::presets::thesis_spec;

    #[test]
    fn round_trip_from_home() {
        let model = RobotModel::new(&thesis_spec()).unwrap();
        let target = Pose::from_array([0.012, -0.009, 0.127, 0.02, -0.018, 0.045]);
        let angles = inverse_kinematics(&model, &target).angles_rad;
        let solution = forward_kinematics(&model, &angles, &model.home(), &FkOptions::default()).unwrap();
        let error = (solution.pose.to_vector() - target.to_vector()).abs().max();
        assert!(error < 1e-12, "{error}");
        assert!(solution.iterations <= 8);
    }

    #[test]
    fn mirrored_assembly_is_not_returned() {
        // From a guess below the crank planes Newton lands on the mirror image of home, which
        // has the same angles; verification must refuse it.
        let model = RobotModel::new(&thesis_spec()).unwrap();
        let angles = inverse_kinematics(&model, &model.home()).angles_rad;
        let below = Pose::from_array([0.0; 6]);
        let result = forward_kinematics(&model, &angles, &below, &FkOptions::default());
        match result {
            Ok(solution) => {
                assert!((solution.pose.to_vector() - model.home().to_vector()).abs().max() < 1e-12)
            }
            Err(failure) => assert_eq!(failure.status, FkStatus::VerificationFailed),
        }
    }

    /// xorshift64*: deterministic draws for the bit-for-bit checks.
    struct Draws(u64);

    impl Draws {
        fn unit(&mut self) -> f64 {
            self.0 ^= self.0 >> 12;
            self.0 ^= self.0 << 25;
            self.0 ^= self.0 >> 27;
            (self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as f64 / (1u64 << 53) as f64
        }

        fn uniform(&mut self, low: f64, high: f64) -> f64 {
            low + (high - low) * self.unit()
        }
    }

    /// The bits of each component; every NaN alike (IEEE 754 leaves the sign of a NaN result
    /// unspecified, and the FK refuses a non-finite step anyway).
    fn bits(v: &Vector6<f64>) -> [u64; 6] {
        std::array::from_fn(|i| if v[i].is_nan() { f64::NAN.to_bits() } else { v[i].to_bits() })
    }

    #[test]
    fn lu_solve_equals_nalgebra_bit_for_bit() {
        let model = RobotModel::new(&thesis_spec()).unwrap();
        let mut draws = Draws(0x1u64 << 40 | 17);
        let mut matrices = Vec::new();
        // Platform Jacobians of workspace poses (what the FK solves), and of poses far off.
        for _ in 0..2000 {
            let pose = Pose::from_array([
                draws.uniform(-0.03, 0.03),
                draws.uniform(-0.03, 0.03),
                draws.uniform(0.09, 0.15),
                draws.uniform(-0.3, 0.3),
                draws.uniform(-0.3, 0.3),
                draws.uniform(-0.3, 0.3),
            ]);
            let tips = model.legs().map(|leg| leg.crank_tip(draws.uniform(-1.0, 1.0)));
            let eval = ClosureEval::new(&model, &pose, &tips);
            let rows = eval.jacobian_rows(&model);
            assert_eq!(eval.jacobian(&model), Matrix6::from_fn(|r, c| rows[r][c]));
            matrices.push(eval.jacobian(&model));
        }
        // Dense random matrices, and ones with ties in the pivot column, exact zeros, a zero
        // column, rank deficiency and non-finite entries.
        for case in 0..3000 {
            let mut m = Matrix6::from_fn(|_, _| draws.uniform(-1.0, 1.0));
            match case % 6 {
                1 => m.column_mut(case % 6).fill(0.5),
                2 => m.column_mut(2).fill(0.0),
                3 => {
                    let row = m.row(1).into_owned();
                    m.set_row(4, &(row * 3.0));
                }
                4 => m[(case % 6, 3)] = f64::NAN,
                5 => m.fill_lower_triangle(0.0, 1),
                _ => {}
            }
            matrices.push(m);
        }
        matrices.push(Matrix6::zeros());
        matrices.push(Matrix6::identity());
        let mut singular = 0;
        for m in &matrices {
            let rhs = Vector6::from_fn(|_, _| draws.uniform(-1.0, 1.0));
            let expected = m.lu().solve(&rhs);
            let solved = lu_solve(&std::array::from_fn(|r| std::array::from_fn(|c| m[(r, c)])), &rhs);
            match (expected, solved) {
                (Some(e), Some(s)) => assert_eq!(bits(&e), bits(&s), "{m}"),
                (None, None) => singular += 1,
                (e, s) => panic!("nalgebra {e:?}, lu_solve {s:?} for {m}"),
            }
        }
        assert!(singular >= 500, "the singular cases must be exercised ({singular})");
    }

    #[test]
    fn verifying_ik_is_the_ik_of_the_solution_bit_for_bit() {
        let model = RobotModel::new(&thesis_spec()).unwrap();
        let home = model.home();
        let mut draws = Draws(99);
        let mut checked = 0;
        for case in 0..3000 {
            let target = Pose::from_array([
                draws.uniform(-0.025, 0.025),
                draws.uniform(-0.025, 0.025),
                home.position_m.z + draws.uniform(-0.015, 0.015),
                draws.uniform(-0.06, 0.06),
                draws.uniform(-0.06, 0.06),
                draws.uniform(-0.06, 0.06),
            ]);
            let ik = inverse_kinematics(&model, &target);
            if !ik.is_reachable() {
                continue;
            }
            // From home, from nearby, and from a guess a turn away in yaw (its solution's
            // angles are wrapped, so the verification takes the full IK path).
            let mut near = target.to_array();
            near.iter_mut().for_each(|v| *v += draws.uniform(-1e-6, 1e-6));
            let mut turned = near;
            turned[5] += if case % 2 == 0 { std::f64::consts::TAU } else { -std::f64::consts::TAU };
            for guess in [home, Pose::from_array(near), Pose::from_array(turned)] {
                let options = FkOptions::default();
                let Ok((solution, verifying)) =
                    forward_kinematics_verified(&model, &ik.angles_rad, &guess, &options)
                else {
                    continue;
                };
                let direct = inverse_kinematics(&model, &solution.pose);
                for leg in 0..LEG_COUNT {
                    assert_eq!(verifying.angles_rad[leg].to_bits(), direct.angles_rad[leg].to_bits());
                    assert_eq!(verifying.margins[leg].to_bits(), direct.margins[leg].to_bits());
                    assert_eq!(verifying.status[leg], direct.status[leg]);
                }
                assert_eq!(forward_kinematics(&model, &ik.angles_rad, &guess, &options), Ok(solution));
                checked += 1;
            }
        }
        assert!(checked > 6000, "{checked}");
    }

    #[test]
    fn non_finite_input_fails_without_iterating() {
        let model = RobotModel::new(&thesis_spec()).unwrap();
        let mut angles = [0.0; 6];
        angles[3] = f64::INFINITY;
        let failure = forward_kinematics(&model, &angles, &model.home(), &FkOptions::default()).unwrap_err();
        assert_eq!((failure.status, failure.iterations), (FkStatus::NonFiniteInput, 0));
    }

    #[test]
    fn impossible_angles_do_not_converge_and_return_no_pose() {
        // Cranks all pointing outwards by 170 degrees: no platform pose closes the loops.
        let model = RobotModel::new(&thesis_spec()).unwrap();
        let angles = [2.96, -2.96, 2.96, -2.96, 2.96, -2.96];
        let failure = forward_kinematics(&model, &angles, &model.home(), &FkOptions::default()).unwrap_err();
        assert_ne!(failure.status, FkStatus::Converged);
    }
}
