//! Building a [`RobotModel`]: the checks of each leg on its own are `model.rs`'s; the home pose
//! is checked here, with the kinematics it needs: every leg's IK branch (the one closest to zero
//! when the spec leaves it open), reach and limits at home, no two legs alike, and a home away
//! from singularities (serial, and a platform Jacobian condition number below
//! [`SingularityTolerances::parallel_condition`]).

use super::ik::solve_leg;
use super::jacobian::{conditioning, jacobians, SingularityTolerances};
use super::KinematicsError;
use crate::model::{
    check_finite, check_no_repeated_leg, validate_leg, IkBranch, ModelError, ModelField, RobotModel,
    RobotSpec, LEG_COUNT,
};
use crate::pose::Pose;

impl RobotModel {
    /// Validate a description and build the model.
    ///
    /// Checks, per leg: finite values, unit and orthogonal crank frame, positive lengths, ordered
    /// limits within `[-pi, pi]`; then that the home pose is reachable by every leg within its
    /// limits. A leg with `ik_branch = None` gets the branch whose home angle is closest to zero.
    pub fn new(spec: &RobotSpec) -> Result<Self, ModelError> {
        check_finite(&spec.home, None, ModelField::Home)?;
        if let Some(tool) = &spec.tool {
            check_finite(tool, None, ModelField::Tool)?;
        }
        let home = Pose::from_array(spec.home);
        let rotation = home.rotation();
        let mut legs = [validate_leg(0, &spec.legs[0])?; LEG_COUNT];
        for (index, leg_spec) in spec.legs.iter().enumerate() {
            let mut leg = validate_leg(index, leg_spec)?;
            let platform_point = home.position_m + rotation * leg.platform_joint_m;
            let side = (platform_point - leg.crank_centre_m).dot(&leg.crank_axis);
            leg.assembly_side = if side == 0.0 { 0.0 } else { side.signum() };
            let angle_rad = match leg_spec.ik_branch {
                Some(_) => solve_leg(&leg, &platform_point).angle_rad,
                None => {
                    let plus = solve_leg(&leg, &platform_point);
                    leg.ik_branch = IkBranch::Minus;
                    let minus = solve_leg(&leg, &platform_point);
                    if plus.angle_rad.abs() <= minus.angle_rad.abs() {
                        leg.ik_branch = IkBranch::Plus;
                        plus.angle_rad
                    } else {
                        minus.angle_rad
                    }
                }
            };
            if !angle_rad.is_finite() {
                return Err(ModelError::HomeUnreachable { leg: index });
            }
            if !leg.within_limits(angle_rad) {
                return Err(ModelError::HomeOutsideLimits {
                    leg: index,
                    angle_rad,
                    limits_rad: leg.joint_limits_rad,
                });
            }
            legs[index] = leg;
        }
        check_no_repeated_leg(&legs.map(|leg| (leg.base_joint_m, leg.platform_joint_m)))?;
        let model = Self::from_validated_legs(legs, home, spec.tool.map(Pose::from_array));
        model.check_home_conditioning()?;
        Ok(model)
    }

    /// Refuse a home pose at a serial singularity or with a platform Jacobian whose (normalised)
    /// condition number reaches [`SingularityTolerances::parallel_condition`] (1e6).
    fn check_home_conditioning(&self) -> Result<(), ModelError> {
        let limit = SingularityTolerances::default().parallel_condition;
        match jacobians(self, &self.home()) {
            Err(KinematicsError::SerialSingularity { leg }) => Err(ModelError::SingularHome {
                reason: format!("leg {}: crank and coupler aligned", leg + 1),
            }),
            Err(other) => Err(ModelError::SingularHome { reason: other.to_string() }),
            Ok(found) => {
                let condition = conditioning(self, &found).platform;
                if condition < limit {
                    Ok(())
                } else {
                    Err(ModelError::SingularHome {
                        reason: format!("platform Jacobian condition number {condition:.3e} >= {limit:e}"),
                    })
                }
            }
        }
    }
}
