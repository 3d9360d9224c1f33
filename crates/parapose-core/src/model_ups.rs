//! The 6-UPS (Stewart–Gough) robot description: a validated, immutable model (docs/design.md §3b).
//!
//! Leg `i`: a universal joint at `B_i` (base frame), a spherical joint at `A_i = p + R a_i`
//! (`a_i` in the platform frame) and a linear strut between them. The joint coordinate is the
//! strut's reading `q_i = |A_i − B_i| + o_i`, m, with `o_i` the strut offset (0 for a nominal
//! robot, LinuxCNC's genhexkins convention: a joint value is a length, not an offset from home).
//!
//! Limits: the stroke `[q_min, q_max]` of each strut, and the cone angle of each passive joint,
//! the angle between the strut direction and the joint's neutral axis (the base joint's in the
//! base frame, the platform joint's in the platform frame; default: the strut direction at home).
//!
//! [`UpsModel::new`] lives in `kinematics/ups/build.rs` (its home checks are kinematics).

use nalgebra::Vector3;

use crate::model::{check_finite, ModelError, ModelField, AXIS_TOLERANCE, LEG_COUNT};
use crate::pose::Pose;

/// The description of one strut leg as given by a user, SI units, before validation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UpsLegSpec {
    /// Centre of the base universal joint `B_i` in the base frame, m.
    pub base_joint_m: [f64; 3],
    /// Centre of the platform spherical joint `a_i` in the platform frame, m.
    pub platform_joint_m: [f64; 3],
    /// The strut reads its length plus this, m (a calibration parameter; 0 nominally).
    pub strut_offset_m: f64,
    /// Joint range `(q_min, q_max)` of the strut, m.
    pub stroke_m: [f64; 2],
    /// Largest angle between the strut and the base joint's neutral axis, rad in `(0, π/2]`.
    pub base_cone_limit_rad: f64,
    /// Largest angle between the strut and the platform joint's neutral axis, rad in `(0, π/2]`.
    pub platform_cone_limit_rad: f64,
    /// Unit neutral axis of the base joint in the base frame; `None`: the strut direction at home.
    pub base_neutral_axis: Option<[f64; 3]>,
    /// Unit neutral axis of the platform joint in the platform frame; `None`: the strut direction
    /// at home.
    pub platform_neutral_axis: Option<[f64; 3]>,
}

/// The description of a 6-UPS robot as given by a user, SI units, before validation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UpsSpec {
    /// The six legs, in order 1…6.
    pub legs: [UpsLegSpec; LEG_COUNT],
    /// Home pose `(x, y, z, alpha, beta, gamma)`, m and rad.
    pub home: [f64; 6],
    /// Optional tool frame as a pose relative to the platform frame.
    pub tool: Option<[f64; 6]>,
}

/// One validated strut leg.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UpsLeg {
    /// `B_i` in the base frame, m.
    pub base_joint_m: Vector3<f64>,
    /// `a_i` in the platform frame, m.
    pub platform_joint_m: Vector3<f64>,
    /// Strut offset `o_i`: the joint value is `|A_i − B_i| + o_i`, m.
    pub strut_offset_m: f64,
    /// `(q_min, q_max)`, m.
    pub stroke_m: [f64; 2],
    /// Base joint cone limit, rad.
    pub base_cone_limit_rad: f64,
    /// Platform joint cone limit, rad.
    pub platform_cone_limit_rad: f64,
    /// Unit neutral axis of the base joint, base frame (resolved at home when not given).
    pub base_neutral_axis: Vector3<f64>,
    /// Unit neutral axis of the platform joint, platform frame (resolved at home when not given).
    pub platform_neutral_axis: Vector3<f64>,
    /// `cos(base_cone_limit_rad)` (derived: the cone test compares cosines, no `acos`).
    pub cos_base_cone_limit: f64,
    /// `cos(platform_cone_limit_rad)` (derived).
    pub cos_platform_cone_limit: f64,
}

impl UpsLeg {
    /// True when the joint value `joint_m` lies within the stroke (inclusive).
    pub fn within_stroke(&self, joint_m: f64) -> bool {
        joint_m >= self.stroke_m[0] && joint_m <= self.stroke_m[1]
    }
}

/// A validated, immutable 6-UPS robot.
#[derive(Clone, Debug, PartialEq)]
pub struct UpsModel {
    legs: [UpsLeg; LEG_COUNT],
    home: Pose,
    tool: Option<Pose>,
    platform_radius_m: f64,
    assembly_sign: f64,
}

fn unit_axis(values: &[f64; 3], leg: usize, field: ModelField) -> Result<Vector3<f64>, ModelError> {
    check_finite(values, Some(leg), field)?;
    let axis = Vector3::from(*values);
    let norm = axis.norm();
    if (norm - 1.0).abs() > AXIS_TOLERANCE {
        return Err(ModelError::NonUnitAxis { leg, field, norm });
    }
    Ok(axis)
}

/// Check one leg on its own (finite values, stroke, cone limits, unit neutral axes). Neutral
/// axes not given are left zero for the home checks to resolve.
pub(crate) fn validate_ups_leg(index: usize, spec: &UpsLegSpec) -> Result<UpsLeg, ModelError> {
    let leg = Some(index);
    check_finite(&spec.base_joint_m, leg, ModelField::BaseJoint)?;
    check_finite(&spec.platform_joint_m, leg, ModelField::PlatformJoint)?;
    check_finite(&[spec.strut_offset_m], leg, ModelField::StrutOffset)?;
    check_finite(&spec.stroke_m, leg, ModelField::Stroke)?;
    check_finite(&[spec.base_cone_limit_rad], leg, ModelField::BaseConeLimit)?;
    check_finite(&[spec.platform_cone_limit_rad], leg, ModelField::PlatformConeLimit)?;
    let [min_m, max_m] = spec.stroke_m;
    if !(min_m > 0.0 && min_m < max_m) {
        return Err(ModelError::InvalidStroke { leg: index, min_m, max_m });
    }
    for (limit_rad, field) in [
        (spec.base_cone_limit_rad, ModelField::BaseConeLimit),
        (spec.platform_cone_limit_rad, ModelField::PlatformConeLimit),
    ] {
        if !(limit_rad > 0.0 && limit_rad <= std::f64::consts::FRAC_PI_2) {
            return Err(ModelError::InvalidConeLimit { leg: index, field, limit_rad });
        }
    }
    let base_neutral_axis = match &spec.base_neutral_axis {
        Some(axis) => unit_axis(axis, index, ModelField::BaseNeutralAxis)?,
        None => Vector3::zeros(),
    };
    let platform_neutral_axis = match &spec.platform_neutral_axis {
        Some(axis) => unit_axis(axis, index, ModelField::PlatformNeutralAxis)?,
        None => Vector3::zeros(),
    };
    Ok(UpsLeg {
        base_joint_m: Vector3::from(spec.base_joint_m),
        platform_joint_m: Vector3::from(spec.platform_joint_m),
        strut_offset_m: spec.strut_offset_m,
        stroke_m: spec.stroke_m,
        base_cone_limit_rad: spec.base_cone_limit_rad,
        platform_cone_limit_rad: spec.platform_cone_limit_rad,
        base_neutral_axis,
        platform_neutral_axis,
        cos_base_cone_limit: spec.base_cone_limit_rad.cos(),
        cos_platform_cone_limit: spec.platform_cone_limit_rad.cos(),
    })
}

impl UpsModel {
    /// The model of legs that passed the home checks; `assembly_sign` is the sign of the line
    /// Jacobian's determinant at home (the assembly mode the forward kinematics keeps).
    pub(crate) fn from_validated_legs(
        legs: [UpsLeg; LEG_COUNT],
        home: Pose,
        tool: Option<Pose>,
        assembly_sign: f64,
    ) -> Self {
        let platform_radius_m =
            legs.iter().map(|leg| leg.platform_joint_m.norm()).sum::<f64>() / LEG_COUNT as f64;
        Self { legs, home, tool, platform_radius_m, assembly_sign }
    }

    /// The six validated legs.
    pub fn legs(&self) -> &[UpsLeg; LEG_COUNT] {
        &self.legs
    }

    /// The home pose (m, rad).
    pub fn home(&self) -> Pose {
        self.home
    }

    /// The tool frame relative to the platform frame, if any.
    pub fn tool(&self) -> Option<Pose> {
        self.tool
    }

    /// Mean distance of the platform joints from the platform origin, m: the length that scales
    /// rotations against translations in condition numbers.
    pub fn platform_radius_m(&self) -> f64 {
        self.platform_radius_m
    }

    /// Sign (+1 or −1) of the determinant of the line Jacobian `[n_i, (R a_i) × n_i]` at home:
    /// the forward kinematics accepts only poses of the same sign (the same assembly mode; the
    /// mirror image of the platform through the base plane has the same strut lengths).
    pub fn assembly_sign(&self) -> f64 {
        self.assembly_sign
    }
}
