//! Building a [`UpsModel`]: each leg's own checks are `model_ups.rs`'s; here the home pose:
//! every strut within its stroke there, the neutral axes resolved (the strut direction at home
//! when not given) or checked against their cone limits, no two legs alike, and a home away from
//! a parallel singularity (scaled line-Jacobian condition number below
//! [`SingularityTolerances::parallel_condition`]), whose determinant's sign is the assembly mode.

use super::ik::solve_ups_leg;
use super::jacobian::{assembly_sign, conditioning, jacobians};
use crate::kinematics::SingularityTolerances;
use crate::model::{check_finite, check_no_repeated_leg, ModelError, ModelField, LEG_COUNT};
use crate::model_ups::{validate_ups_leg, UpsLeg, UpsModel, UpsSpec};
use crate::pose::Pose;

/// Resolve the neutral axes of `leg` at home (`None` in the spec: the strut direction) and check
/// the given ones against their cone limits.
fn resolve_home(index: usize, leg: &mut UpsLeg, home: &Pose) -> Result<(), ModelError> {
    let rotation = home.rotation();
    let point = home.position_m + rotation * leg.platform_joint_m;
    let strut = point - leg.base_joint_m;
    let length_m = strut.norm();
    let joint_m = length_m + leg.strut_offset_m;
    if !(length_m > 0.0 && leg.within_stroke(joint_m)) {
        return Err(ModelError::HomeOutsideStroke { leg: index, joint_m, stroke_m: leg.stroke_m });
    }
    let direction = strut / length_m;
    if leg.base_neutral_axis == nalgebra::Vector3::zeros() {
        leg.base_neutral_axis = direction;
    }
    if leg.platform_neutral_axis == nalgebra::Vector3::zeros() {
        leg.platform_neutral_axis = rotation.transpose() * direction;
    }
    let solution = solve_ups_leg(leg, &point, &rotation);
    for (cos, limit_rad, angle_rad, field) in [
        (
            leg.cos_base_cone_limit,
            leg.base_cone_limit_rad,
            solution.base_cone_rad(),
            ModelField::BaseConeLimit,
        ),
        (
            leg.cos_platform_cone_limit,
            leg.platform_cone_limit_rad,
            solution.platform_cone_rad(),
            ModelField::PlatformConeLimit,
        ),
    ] {
        if angle_rad.cos() < cos {
            return Err(ModelError::HomeOutsideCone { leg: index, field, angle_rad, limit_rad });
        }
    }
    Ok(())
}

impl UpsModel {
    /// Validate a description and build the model.
    ///
    /// Checks, per leg: finite values, `0 < q_min < q_max`, cone limits in `(0, π/2]`, unit
    /// neutral axes; then at home: every joint value within its stroke, every passive joint within
    /// its cone, no leg repeating another, and a home away from a parallel singularity.
    pub fn new(spec: &UpsSpec) -> Result<Self, ModelError> {
        check_finite(&spec.home, None, ModelField::Home)?;
        if let Some(tool) = &spec.tool {
            check_finite(tool, None, ModelField::Tool)?;
        }
        let home = Pose::from_array(spec.home);
        let mut legs = [validate_ups_leg(0, &spec.legs[0])?; LEG_COUNT];
        for (index, leg_spec) in spec.legs.iter().enumerate() {
            let mut leg = validate_ups_leg(index, leg_spec)?;
            resolve_home(index, &mut leg, &home)?;
            legs[index] = leg;
        }
        check_no_repeated_leg(&legs.map(|leg| (leg.base_joint_m, leg.platform_joint_m)))?;
        let provisional = Self::from_validated_legs(legs, home, spec.tool.map(Pose::from_array), 1.0);
        let found = jacobians(&provisional, &home)
            .map_err(|error| ModelError::SingularHome { reason: error.to_string() })?;
        let limit = SingularityTolerances::default().parallel_condition;
        let condition = conditioning(&provisional, &found).platform;
        // A NaN condition number is singular too.
        if condition.is_nan() || condition >= limit {
            return Err(ModelError::SingularHome {
                reason: format!("line Jacobian condition number {condition:.3e} >= {limit:e}"),
            });
        }
        let rows: [[f64; 6]; LEG_COUNT] =
            core::array::from_fn(|r| core::array::from_fn(|c| found.line[(r, c)]));
        Ok(Self::from_validated_legs(legs, home, spec.tool.map(Pose::from_array), assembly_sign(&rows)))
    }
}
