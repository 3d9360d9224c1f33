//! Closure equations, Jacobians, conditioning and singularities (docs/design.md §3).
//!
//! Closure of leg `i`: `f_i(pose, θ_i) = |A_i(pose) − T_i(θ_i)|² − L_AT,i² = 0` (m²).
//! The platform Jacobian `J_x = ∂f/∂pose` (6×6; columns x, y, z in m, α, β, γ in rad), the
//! actuator Jacobian `J_θ = diag(∂f_i/∂θ_i)`, and the joint-rate map `dθ/dpose = −J_θ⁻¹ J_x`.
//! Pose derivatives are with respect to the roll/pitch/yaw parameters of [`Pose`], not angular
//! velocity.

use nalgebra::{Matrix3, Matrix6, Vector3, Vector6};

use super::ik::{inverse_kinematics, IkSolution, LegStatus};
use super::KinematicsError;
use crate::model::{RobotModel, LEG_COUNT};
use crate::pose::{AngleTrig, Pose};

/// The closure equations evaluated at one pose for fixed crank tips: everything the FK's Newton
/// iteration needs at an iterate, from one set of sines and cosines (the residual, then the
/// Jacobian if the iterate has not converged, then the IK verification if it has).
#[derive(Clone, Copy, Debug)]
pub(crate) struct ClosureEval {
    /// Sines and cosines of the pose's angles.
    trig: AngleTrig,
    /// `R` of the pose.
    rotation: Matrix3<f64>,
    /// The platform joints `A_i = p + R a_i` (base frame, m).
    pub(crate) points_m: [Vector3<f64>; LEG_COUNT],
    /// `w_i = A_i − T_i`, m.
    w_m: [Vector3<f64>; LEG_COUNT],
    /// `f_i = |w_i|² − L_AT,i²`, m².
    pub(crate) residual: Vector6<f64>,
}

impl ClosureEval {
    /// The closure at `pose` for the crank tips `tips_m` (base frame, m).
    #[inline]
    pub(crate) fn new(model: &RobotModel, pose: &Pose, tips_m: &[Vector3<f64>; LEG_COUNT]) -> Self {
        let mut eval = Self::unevaluated();
        eval.update(model, pose, tips_m);
        eval
    }

    /// A slot for [`ClosureEval::update`]; its values mean nothing until then.
    #[inline]
    pub(crate) fn unevaluated() -> Self {
        Self {
            trig: AngleTrig { sa: 0.0, ca: 1.0, sb: 0.0, cb: 1.0, sg: 0.0, cg: 1.0 },
            rotation: Matrix3::identity(),
            points_m: [Vector3::zeros(); LEG_COUNT],
            w_m: [Vector3::zeros(); LEG_COUNT],
            residual: Vector6::zeros(),
        }
    }

    /// Re-evaluate in place at `pose` (the same tips).
    #[inline]
    pub(crate) fn update(&mut self, model: &RobotModel, pose: &Pose, tips_m: &[Vector3<f64>; LEG_COUNT]) {
        self.trig = pose.angle_trig();
        self.rotation = self.trig.rotation();
        for (index, leg) in model.legs().iter().enumerate() {
            self.points_m[index] = pose.position_m + self.rotation * leg.platform_joint_m;
            let w = self.points_m[index] - tips_m[index];
            self.residual[index] = w.norm_squared() - leg.l_at_m * leg.l_at_m;
            self.w_m[index] = w;
        }
    }

    /// The platform Jacobian `∂f/∂pose` at the pose (m²/m, m²/rad) as rows: row `i`: `2 wᵀ` for
    /// the position, `2 wᵀ (∂R/∂angle) a_i` for the angles.
    #[inline]
    pub(crate) fn jacobian_rows(&self, model: &RobotModel) -> [[f64; 6]; LEG_COUNT] {
        let derivatives = self.trig.derivatives(&self.rotation);
        let mut rows = [[0.0; 6]; LEG_COUNT];
        for ((row, leg), w) in rows.iter_mut().zip(model.legs()).zip(&self.w_m) {
            let a = &leg.platform_joint_m;
            for k in 0..3 {
                row[k] = 2.0 * w[k];
                row[3 + k] = 2.0 * w.dot(&(derivatives[k] * a));
            }
        }
        rows
    }

    /// [`ClosureEval::jacobian_rows`] as a matrix.
    pub(crate) fn jacobian(&self, model: &RobotModel) -> Matrix6<f64> {
        let rows = self.jacobian_rows(model);
        Matrix6::from_fn(|r, c| rows[r][c])
    }
}

/// Closure residuals `f` (m²) and the platform Jacobian `∂f/∂pose` at `pose` for fixed crank
/// tips `tips_m`. Row `i`: `2 wᵀ` for the position, `2 wᵀ (∂R/∂angle) a_i` for the angles,
/// with `w = A_i − T_i`.
pub(crate) fn closure_residual_and_jacobian(
    model: &RobotModel,
    pose: &Pose,
    tips_m: &[Vector3<f64>; LEG_COUNT],
) -> (Vector6<f64>, Matrix6<f64>) {
    let eval = ClosureEval::new(model, pose, tips_m);
    (eval.residual, eval.jacobian(model))
}

/// The Jacobians of the robot at one pose.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Jacobians {
    /// Actuator angles at the pose, rad.
    pub angles_rad: [f64; LEG_COUNT],
    /// `J_x = ∂f/∂pose`, m²/m and m²/rad.
    pub platform: Matrix6<f64>,
    /// Diagonal of `J_θ`: `∂f_i/∂θ_i = −2 (A_i − T_i) · dT_i/dθ_i`, m²/rad.
    pub actuator: Vector6<f64>,
    /// `dθ/dpose = −J_θ⁻¹ J_x`: rad/m for x, y, z columns and rad/rad for α, β, γ columns.
    pub joint_rates: Matrix6<f64>,
}

/// IK of a pose that every leg must reach, and the six crank tips (base frame, m).
fn reachable_tips(
    model: &RobotModel,
    pose: &Pose,
) -> Result<(IkSolution, [Vector3<f64>; LEG_COUNT]), KinematicsError> {
    let ik = inverse_kinematics(model, pose);
    for (leg, status) in ik.status.iter().enumerate() {
        match status {
            LegStatus::NonFinite => return Err(KinematicsError::NonFinite),
            LegStatus::Unreachable | LegStatus::OtherAssembly => {
                return Err(KinematicsError::Unreachable { leg })
            }
            LegStatus::Ok | LegStatus::OutsideLimits => {}
        }
    }
    let mut tips = [Vector3::zeros(); LEG_COUNT];
    for (index, leg) in model.legs().iter().enumerate() {
        tips[index] = leg.crank_tip(ik.angles_rad[index]);
    }
    Ok((ik, tips))
}

/// Compute `J_x`, `J_θ` and `dθ/dpose` at `pose`.
///
/// Fails when the pose is not finite, a leg cannot reach it, or a leg is at a serial singularity
/// (`J_θ,ii = 0`, crank and coupler aligned).
pub fn jacobians(model: &RobotModel, pose: &Pose) -> Result<Jacobians, KinematicsError> {
    let (ik, tips) = reachable_tips(model, pose)?;
    let mut actuator = Vector6::zeros();
    let (_, platform) = closure_residual_and_jacobian(model, pose, &tips);
    let rotation = pose.rotation();
    let mut joint_rates = Matrix6::zeros();
    for (index, leg) in model.legs().iter().enumerate() {
        let w = pose.position_m + rotation * leg.platform_joint_m - tips[index];
        actuator[index] = -2.0 * w.dot(&leg.crank_tip_derivative(ik.angles_rad[index]));
        // Relative to the size of the terms it is made of, |J_θ,ii| below 1e-12 is a singularity.
        if actuator[index].abs() <= 1e-12 * 2.0 * leg.l_at_m * leg.l_bt_m {
            return Err(KinematicsError::SerialSingularity { leg: index });
        }
        for k in 0..6 {
            joint_rates[(index, k)] = -platform[(index, k)] / actuator[index];
        }
    }
    Ok(Jacobians { angles_rad: ik.angles_rad, platform, actuator, joint_rates })
}

/// Ratio of largest to smallest singular value of `matrix` with its rotation columns (3…5)
/// multiplied by `rotation_scale`; infinite when the matrix is singular.
pub(crate) fn scaled_condition(mut matrix: Matrix6<f64>, rotation_scale: f64) -> f64 {
    for k in 3..6 {
        let mut column = matrix.column_mut(k);
        column *= rotation_scale;
    }
    // nalgebra's SVD does not terminate on a NaN (e.g. a zero platform radius's scale of 1/0).
    if !matrix.iter().all(|v| v.is_finite()) {
        return f64::INFINITY;
    }
    let singular = matrix.singular_values();
    let (max, min) = (singular.max(), singular.min());
    if min > 0.0 && max.is_finite() {
        max / min
    } else {
        f64::INFINITY
    }
}

/// Condition numbers of a pose: of `dθ/dpose` (the kinematic conditioning, rotation columns
/// expressed per platform-radius length) and of the normalised platform Jacobian (the distance to
/// a parallel singularity).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Conditioning {
    /// Condition number of `dθ/dpose` with rotations scaled by the platform radius (≥ 1).
    pub joint_rates: f64,
    /// Condition number of `J_x` with each row divided by `2 L_AT,i` and rotations scaled by the
    /// platform radius (≥ 1; infinite at a parallel singularity).
    pub platform: f64,
}

/// Conditioning of the robot at a pose whose Jacobians are known.
pub fn conditioning(model: &RobotModel, jacobians: &Jacobians) -> Conditioning {
    Conditioning {
        joint_rates: scaled_condition(jacobians.joint_rates, 1.0 / model.platform_radius_m()),
        platform: parallel_condition(model, jacobians.platform),
    }
}

/// Condition number of `J_x` with each row divided by `2 L_AT,i` (a unit line direction and its
/// moment) and rotations scaled by the platform radius.
fn parallel_condition(model: &RobotModel, mut platform: Matrix6<f64>) -> f64 {
    for (index, leg) in model.legs().iter().enumerate() {
        let mut row = platform.row_mut(index);
        row /= 2.0 * leg.l_at_m;
    }
    scaled_condition(platform, model.platform_radius_m())
}

/// Condition number of `dθ/dpose` at `pose`, rotations scaled by the platform radius.
pub fn condition_number(model: &RobotModel, pose: &Pose) -> Result<f64, KinematicsError> {
    jacobians(model, pose).map(|j| conditioning(model, &j).joint_rates)
}

/// Thresholds that classify a pose as singular.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SingularityTolerances {
    /// A leg whose IK margin is at or below this is at a serial singularity.
    pub serial_margin: f64,
    /// A normalised platform-Jacobian condition number at or above this is a parallel singularity.
    pub parallel_condition: f64,
}

impl Default for SingularityTolerances {
    fn default() -> Self {
        Self { serial_margin: 1e-6, parallel_condition: 1e6 }
    }
}

/// Kind of singularity of a pose.
#[derive(Clone, Copy, Debug, PartialEq, Eq, strum::IntoStaticStr, strum::VariantArray)]
#[strum(serialize_all = "snake_case")]
#[repr(u8)]
pub enum SingularityKind {
    /// Neither serial nor parallel.
    None = 0,
    /// A leg's crank and coupler are aligned: `J_θ` singular, the platform loses a degree of
    /// freedom of motion in that leg's direction.
    Serial = 1,
    /// `J_x` singular: the platform gains an uncontrolled degree of freedom.
    Parallel = 2,
    /// Both at once.
    Both = 3,
}

impl SingularityKind {
    /// Stable snake-case name.
    pub fn name(self) -> &'static str {
        self.into()
    }
}

/// Singularity classification of one pose.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SingularityReport {
    /// The classification.
    pub kind: SingularityKind,
    /// Per leg: at a serial singularity.
    pub serial_legs: [bool; LEG_COUNT],
    /// Smallest IK margin over the legs.
    pub min_margin: f64,
    /// Condition number of the normalised platform Jacobian.
    pub parallel_condition: f64,
}

/// Classify the singularity of a reachable pose.
pub fn singularity(
    model: &RobotModel,
    pose: &Pose,
    tolerances: &SingularityTolerances,
) -> Result<SingularityReport, KinematicsError> {
    let (ik, tips) = reachable_tips(model, pose)?;
    let serial_legs = ik.margins.map(|m| m <= tolerances.serial_margin);
    let (_, platform) = closure_residual_and_jacobian(model, pose, &tips);
    let parallel_condition = parallel_condition(model, platform);
    let serial = serial_legs.iter().any(|s| *s);
    let parallel = parallel_condition >= tolerances.parallel_condition;
    let kind = match (serial, parallel) {
        (false, false) => SingularityKind::None,
        (true, false) => SingularityKind::Serial,
        (false, true) => SingularityKind::Parallel,
        (true, true) => SingularityKind::Both,
    };
    Ok(SingularityReport { kind, serial_legs, min_margin: ik.min_margin(), parallel_condition })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::presets::thesis_spec;

    fn model() -> RobotModel {
        RobotModel::new(&thesis_spec()).unwrap()
    }

    #[test]
    fn joint_rate_jacobian_matches_central_differences_of_ik() {
        let model = model();
        let pose = Pose::from_array([0.006, -0.011, 0.121, 0.015, -0.01, 0.03]);
        let j = jacobians(&model, &pose).unwrap();
        let h = 1e-7;
        for k in 0..6 {
            let mut plus = pose.to_array();
            let mut minus = pose.to_array();
            plus[k] += h;
            minus[k] -= h;
            let ip = inverse_kinematics(&model, &Pose::from_array(plus));
            let im = inverse_kinematics(&model, &Pose::from_array(minus));
            for leg in 0..6 {
                let fd = (ip.angles_rad[leg] - im.angles_rad[leg]) / (2.0 * h);
                let analytic = j.joint_rates[(leg, k)];
                assert!(
                    (fd - analytic).abs() <= 1e-6 * (1.0 + analytic.abs()),
                    "leg {leg} col {k}: {fd} vs {analytic}"
                );
            }
        }
    }

    #[test]
    fn home_is_well_conditioned_and_not_singular() {
        let model = model();
        let home = model.home();
        let cond = condition_number(&model, &home).unwrap();
        assert!((1.0..5.0).contains(&cond), "{cond}");
        let report = singularity(&model, &home, &SingularityTolerances::default()).unwrap();
        assert_eq!(report.kind, SingularityKind::None);
    }

    #[test]
    fn stretched_leg_is_a_serial_singularity() {
        // Raise the platform until a leg is (almost) straight: the margin goes to zero.
        let model = model();
        let mut low = 0.1185;
        let mut high = 0.3;
        for _ in 0..200 {
            let mid = 0.5 * (low + high);
            let ik = inverse_kinematics(&model, &Pose::from_array([0.0, 0.0, mid, 0.0, 0.0, 0.0]));
            if ik.is_reachable() {
                low = mid;
            } else {
                high = mid;
            }
        }
        let edge = Pose::from_array([0.0, 0.0, low, 0.0, 0.0, 0.0]);
        let tolerances = SingularityTolerances { serial_margin: 1e-6, parallel_condition: 1e6 };
        let report = singularity(&model, &edge, &tolerances).unwrap();
        assert!(matches!(report.kind, SingularityKind::Serial | SingularityKind::Both), "{report:?}");
        assert!(report.min_margin <= 1e-6);
    }
}
