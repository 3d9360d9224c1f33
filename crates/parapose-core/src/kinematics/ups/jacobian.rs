//! Jacobians, conditioning and parallel singularities of a 6-UPS robot (docs/design.md §3b).
//!
//! With `r_i = R a_i` and `n_i = (p + r_i − B_i) / |p + r_i − B_i|` (the strut's unit vector),
//! a twist `(v, ω)` of the platform changes strut `i` at the rate `q̇_i = n_i · v + (r_i × n_i) · ω`:
//! the **line Jacobian** rows `[n_i, r_i × n_i]` (the struts' Plücker lines). With the pose's
//! roll/pitch/yaw rates, `ω = E(α, β, γ) (α̇, β̇, γ̇)` for `R = Rz(γ) Ry(β) Rx(α)`, where the columns
//! of `E` are `Rz Ry x̂ = (cγ cβ, sγ cβ, −sβ)`, `Rz ŷ = (−sγ, cγ, 0)` and `ẑ`, so
//! `dq/dpose = [n_i, (r_i × n_i)ᵀ E]`. The actuator Jacobian of a strut is the identity: a 6-UPS
//! has no serial singularity (only a zero-length strut, which no stroke admits); a parallel
//! singularity is a singular line Jacobian.

use nalgebra::{Matrix6, Vector3, Vector6};

use crate::kinematics::jacobian::{scaled_condition, Conditioning, SingularityKind, SingularityTolerances};
use crate::kinematics::KinematicsError;
use crate::model::LEG_COUNT;
use crate::model_ups::UpsModel;
use crate::pose::{AngleTrig, Pose};

/// The struts evaluated at one pose: everything a Newton iterate needs (residual, then the
/// Jacobian), from one set of sines and cosines.
#[derive(Clone, Copy, Debug)]
pub(crate) struct StrutEval {
    /// Sines and cosines of the pose's angles.
    trig: AngleTrig,
    /// `r_i = R a_i`, m.
    lever_m: [Vector3<f64>; LEG_COUNT],
    /// `p + r_i − B_i`, m.
    strut_m: [Vector3<f64>; LEG_COUNT],
    /// `|p + r_i − B_i|`, m.
    length_m: [f64; LEG_COUNT],
    /// `|p + r_i − B_i| + o_i − q_i` for the target joints `q_i`, m.
    pub(crate) residual_m: Vector6<f64>,
}

impl StrutEval {
    /// A slot for [`StrutEval::update`]; its values mean nothing until then.
    pub(crate) fn unevaluated() -> Self {
        Self {
            trig: AngleTrig { sa: 0.0, ca: 1.0, sb: 0.0, cb: 1.0, sg: 0.0, cg: 1.0 },
            lever_m: [Vector3::zeros(); LEG_COUNT],
            strut_m: [Vector3::zeros(); LEG_COUNT],
            length_m: [0.0; LEG_COUNT],
            residual_m: Vector6::zeros(),
        }
    }

    /// Evaluate in place at `pose` against the target joints `joints_m` (m).
    #[inline]
    pub(crate) fn update(&mut self, model: &UpsModel, pose: &Pose, joints_m: &[f64; LEG_COUNT]) {
        self.trig = pose.angle_trig();
        let rotation = self.trig.rotation();
        for (index, leg) in model.legs().iter().enumerate() {
            let lever = rotation * leg.platform_joint_m;
            let strut = pose.position_m + lever - leg.base_joint_m;
            let length = strut.norm();
            self.lever_m[index] = lever;
            self.strut_m[index] = strut;
            self.length_m[index] = length;
            self.residual_m[index] = length + leg.strut_offset_m - joints_m[index];
        }
    }

    /// The line Jacobian rows `[n_i, r_i × n_i]` (dimensionless, m).
    #[inline]
    pub(crate) fn line_rows(&self) -> [[f64; 6]; LEG_COUNT] {
        let mut rows = [[0.0; 6]; LEG_COUNT];
        for (index, row) in rows.iter_mut().enumerate() {
            let direction = self.strut_m[index] / self.length_m[index];
            let moment = self.lever_m[index].cross(&direction);
            row[..3].copy_from_slice(direction.as_slice());
            row[3..].copy_from_slice(moment.as_slice());
        }
        rows
    }

    /// `dq/dpose` rows `[n_i, (r_i × n_i)ᵀ E]` (m/m, m/rad).
    #[inline]
    pub(crate) fn pose_rows(&self) -> [[f64; 6]; LEG_COUNT] {
        let AngleTrig { sb, cb, sg, cg, .. } = self.trig;
        let mut rows = self.line_rows();
        for row in &mut rows {
            let (mx, my, mz) = (row[3], row[4], row[5]);
            row[3] = mx * cg * cb + my * sg * cb - mz * sb;
            row[4] = -mx * sg + my * cg;
            row[5] = mz;
        }
        rows
    }
}

fn to_matrix(rows: &[[f64; 6]; LEG_COUNT]) -> Matrix6<f64> {
    Matrix6::from_fn(|r, c| rows[r][c])
}

/// The Jacobians of a 6-UPS robot at one pose.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UpsJacobians {
    /// Joint values at the pose, m.
    pub joints_m: [f64; LEG_COUNT],
    /// Line Jacobian: row `i` is `[n_i, r_i × n_i]`, `q̇ = L (v, ω)` (m/m, m/rad of angular
    /// velocity).
    pub line: Matrix6<f64>,
    /// `dq/dpose`: m/m for the x, y, z columns, m/rad for the α, β, γ columns.
    pub joint_rates: Matrix6<f64>,
}

fn evaluated(model: &UpsModel, pose: &Pose) -> Result<StrutEval, KinematicsError> {
    if !pose.is_finite() {
        return Err(KinematicsError::NonFinite);
    }
    let mut eval = StrutEval::unevaluated();
    eval.update(model, pose, &[0.0; LEG_COUNT]);
    match eval.length_m.iter().position(|length| !(*length > 0.0 && length.is_finite())) {
        Some(leg) => Err(KinematicsError::Unreachable { leg }),
        None => Ok(eval),
    }
}

/// The Jacobians at `pose`; refused for a non-finite pose or a zero-length strut.
pub fn jacobians(model: &UpsModel, pose: &Pose) -> Result<UpsJacobians, KinematicsError> {
    let eval = evaluated(model, pose)?;
    // Evaluated against zero targets, the residual is the joint value itself.
    let joints_m = core::array::from_fn(|i| eval.residual_m[i]);
    Ok(UpsJacobians {
        joints_m,
        line: to_matrix(&eval.line_rows()),
        joint_rates: to_matrix(&eval.pose_rows()),
    })
}

/// Conditioning at a pose whose Jacobians are known: `joint_rates` is the condition number of
/// `dq/dpose`, `platform` of the line Jacobian (the distance to a parallel singularity,
/// independent of the angle parametrisation), both with the rotation columns divided by the
/// platform radius (so that they are dimensionless).
pub fn conditioning(model: &UpsModel, jacobians: &UpsJacobians) -> Conditioning {
    let scale = 1.0 / model.platform_radius_m();
    Conditioning {
        joint_rates: scaled_condition(jacobians.joint_rates, scale),
        platform: scaled_condition(jacobians.line, scale),
    }
}

/// Condition number of `dq/dpose` at `pose`, rotations scaled by the platform radius.
pub fn condition_number(model: &UpsModel, pose: &Pose) -> Result<f64, KinematicsError> {
    jacobians(model, pose).map(|j| conditioning(model, &j).joint_rates)
}

/// Singularity classification of one 6-UPS pose.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UpsSingularityReport {
    /// `None` or `Parallel` (a strut has no serial singularity).
    pub kind: SingularityKind,
    /// Condition number of the scaled line Jacobian.
    pub parallel_condition: f64,
}

/// Classify the singularity of a pose (`tolerances.serial_margin` does not apply to struts).
pub fn singularity(
    model: &UpsModel,
    pose: &Pose,
    tolerances: &SingularityTolerances,
) -> Result<UpsSingularityReport, KinematicsError> {
    let found = jacobians(model, pose)?;
    let parallel_condition = conditioning(model, &found).platform;
    let kind = if parallel_condition >= tolerances.parallel_condition {
        SingularityKind::Parallel
    } else {
        SingularityKind::None
    };
    Ok(UpsSingularityReport { kind, parallel_condition })
}

/// Sign (+1, −1, or 0 when singular) of the line Jacobian's determinant: the assembly mode.
pub(crate) fn assembly_sign(rows: &[[f64; 6]; LEG_COUNT]) -> f64 {
    let determinant = to_matrix(rows).determinant();
    if determinant > 0.0 {
        1.0
    } else if determinant < 0.0 {
        -1.0
    } else {
        0.0
    }
}
