//! The 6-RSS robot description: a validated, immutable model (docs/design.md §3).
//!
//! Leg `i`: a revolute joint at `B_i` with unit axis `u_i` and reference direction `e1_i ⊥ u_i`
//! (`e2_i = u_i × e1_i`); a crank of length `L_BT,i` in the plane offset `L_z,i` along `u_i`; a
//! coupler of length `L_AT,i` between spherical joints at the crank tip `T_i` and at the platform
//! point `A_i = p + R a_i`. The crank direction at actuator angle `theta_i` is `theta_i + theta0_i`
//! measured from `e1_i` towards `e2_i`.
//!
//! A [`RobotModel`] is built once from a [`RobotSpec`] and never changes; the kinematics functions
//! take it by reference and allocate nothing (the Pinocchio `Model`/`Data` split). This module
//! checks each leg on its own; [`RobotModel::new`] lives in `kinematics/build.rs` because its
//! checks of the home pose (IK branch, reach, limits, conditioning) are kinematics.

use nalgebra::Vector3;

use crate::pose::Pose;

/// Number of legs of a 6-DOF parallel robot.
pub const LEG_COUNT: usize = 6;

/// Tolerance on `|u| = 1`, `|e1| = 1` and `u · e1 = 0` for the crank frame of a leg.
pub const AXIS_TOLERANCE: f64 = 1e-9;

/// Two joints closer than this on every axis are the same joint, m (for [`ModelError::DuplicateLeg`]).
pub const JOINT_TOLERANCE_M: f64 = 1e-9;

/// Which of the two sphere-circle intersections the inverse kinematics of a leg returns.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum IkBranch {
    /// `phi = atan2(Q, P) + acos(K / rho)`.
    Plus,
    /// `phi = atan2(Q, P) - acos(K / rho)`.
    Minus,
}

impl IkBranch {
    /// `+1.0` for [`IkBranch::Plus`], `-1.0` for [`IkBranch::Minus`].
    pub fn sign(self) -> f64 {
        match self {
            IkBranch::Plus => 1.0,
            IkBranch::Minus => -1.0,
        }
    }
}

/// The description of one leg as given by a user, SI units, before validation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LegSpec {
    /// Centre of the base revolute joint `B_i` in the base frame, m.
    pub base_joint_m: [f64; 3],
    /// Unit crank rotation axis `u_i` in the base frame.
    pub crank_axis: [f64; 3],
    /// Unit reference direction `e1_i ⊥ u_i` from which crank angles are measured.
    pub crank_reference: [f64; 3],
    /// Crank direction at zero actuator angle, rad from `e1_i` about `u_i`.
    pub theta0_rad: f64,
    /// Offset of the crank plane along `u_i`, m.
    pub l_z_m: f64,
    /// Crank length `|B_i T_i|` in the crank plane, m.
    pub l_bt_m: f64,
    /// Coupler length `|T_i A_i|`, m.
    pub l_at_m: f64,
    /// Platform joint `a_i` in the platform frame, m.
    pub platform_joint_m: [f64; 3],
    /// Actuator angle limits `(min, max)`, rad.
    pub joint_limits_rad: [f64; 2],
    /// IK branch; `None` picks the branch whose angle at the home pose is closest to zero.
    pub ik_branch: Option<IkBranch>,
}

/// The description of a robot as given by a user, SI units, before validation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RobotSpec {
    /// The six legs, in order 1…6.
    pub legs: [LegSpec; LEG_COUNT],
    /// Home pose `(x, y, z, alpha, beta, gamma)`, m and rad.
    pub home: [f64; 6],
    /// Optional tool frame (e.g. a mandrel pivot) as a pose relative to the platform frame.
    pub tool: Option<[f64; 6]>,
}

/// One validated leg with its derived crank frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Leg {
    /// `B_i` in the base frame, m.
    pub base_joint_m: Vector3<f64>,
    /// Unit crank axis `u_i`.
    pub crank_axis: Vector3<f64>,
    /// Unit reference direction `e1_i`.
    pub e1: Vector3<f64>,
    /// `e2_i = u_i × e1_i`.
    pub e2: Vector3<f64>,
    /// Crank direction at zero actuator angle, rad.
    pub theta0_rad: f64,
    /// Crank plane offset along `u_i`, m.
    pub l_z_m: f64,
    /// Crank length, m.
    pub l_bt_m: f64,
    /// Coupler length, m.
    pub l_at_m: f64,
    /// `a_i` in the platform frame, m.
    pub platform_joint_m: Vector3<f64>,
    /// `(min, max)` actuator angle, rad.
    pub joint_limits_rad: [f64; 2],
    /// The resolved IK branch.
    pub ik_branch: IkBranch,
    /// `B_i + L_z,i u_i`: the centre of the crank circle, m (derived).
    pub crank_centre_m: Vector3<f64>,
    /// `cos(theta0_i)` (derived).
    pub cos_theta0: f64,
    /// `sin(theta0_i)` (derived).
    pub sin_theta0: f64,
    /// Sign of `(A_i − crank centre) · u_i` at home (+1 or −1; 0 when `A_i` lies in the crank
    /// plane at home): the side of the crank plane the platform joint stays on (derived).
    pub assembly_side: f64,
}

impl Leg {
    /// Crank tip `T_i` at actuator angle `theta_rad`, base frame, m.
    pub fn crank_tip(&self, theta_rad: f64) -> Vector3<f64> {
        let (s, c) = (theta_rad + self.theta0_rad).sin_cos();
        self.crank_centre_m + self.l_bt_m * (c * self.e1 + s * self.e2)
    }

    /// `dT_i / dtheta` at actuator angle `theta_rad`, m/rad.
    pub fn crank_tip_derivative(&self, theta_rad: f64) -> Vector3<f64> {
        let (s, c) = (theta_rad + self.theta0_rad).sin_cos();
        self.l_bt_m * (-s * self.e1 + c * self.e2)
    }

    /// True when `theta_rad` lies within the joint limits (inclusive).
    pub fn within_limits(&self, theta_rad: f64) -> bool {
        theta_rad >= self.joint_limits_rad[0] && theta_rad <= self.joint_limits_rad[1]
    }
}

/// The field of a leg or robot description that an error refers to.
#[derive(Clone, Copy, Debug, PartialEq, Eq, strum::IntoStaticStr)]
#[strum(serialize_all = "snake_case")]
pub enum ModelField {
    /// `LegSpec::base_joint_m`.
    BaseJoint,
    /// `LegSpec::crank_axis`.
    CrankAxis,
    /// `LegSpec::crank_reference`.
    CrankReference,
    /// `LegSpec::theta0_rad`.
    Theta0,
    /// `LegSpec::l_z_m`.
    #[strum(serialize = "l_z")]
    LZ,
    /// `LegSpec::l_bt_m`.
    LBt,
    /// `LegSpec::l_at_m`.
    LAt,
    /// `LegSpec::platform_joint_m`.
    PlatformJoint,
    /// `LegSpec::joint_limits_rad`.
    JointLimits,
    /// `RobotSpec::home`.
    Home,
    /// `RobotSpec::tool`.
    Tool,
    /// `UpsLegSpec::stroke_m` (a strut's joint range).
    Stroke,
    /// `UpsLegSpec::strut_offset_m`.
    StrutOffset,
    /// `UpsLegSpec::base_cone_limit_rad`.
    BaseConeLimit,
    /// `UpsLegSpec::platform_cone_limit_rad`.
    PlatformConeLimit,
    /// `UpsLegSpec::base_neutral_axis`.
    BaseNeutralAxis,
    /// `UpsLegSpec::platform_neutral_axis`.
    PlatformNeutralAxis,
}

impl ModelField {
    /// Stable name of the field (the robot file's key without its unit suffix).
    pub fn name(self) -> &'static str {
        self.into()
    }
}

/// Why a [`RobotSpec`] was refused. `leg` is 0-based; every variant names the field to change.
#[derive(Clone, Debug, PartialEq, thiserror::Error, strum::IntoStaticStr)]
#[strum(serialize_all = "snake_case")]
pub enum ModelError {
    /// A value is NaN or infinite.
    #[error("{}: value is not finite; give a finite number", indexed_field_path("legs", *.leg, .field.name()))]
    NonFinite {
        /// Leg index (0-based), `None` for robot-level fields.
        leg: Option<usize>,
        /// The offending field.
        field: ModelField,
    },
    /// An axis is not of unit length.
    #[error("{}: length is {norm:.9}, must be 1 (within {AXIS_TOLERANCE:e}); normalise the vector", indexed_field_path("legs", Some(*.leg), .field.name()))]
    NonUnitAxis {
        /// Leg index (0-based).
        leg: usize,
        /// `CrankAxis` or `CrankReference`.
        field: ModelField,
        /// The norm found.
        norm: f64,
    },
    /// `crank_reference` is not perpendicular to `crank_axis`.
    #[error("{}: crank_reference · crank_axis = {dot:.3e}, must be 0; choose a reference direction perpendicular to the axis", indexed_field_path("legs", Some(*.leg), ModelField::CrankReference.name()))]
    NotOrthogonal {
        /// Leg index (0-based).
        leg: usize,
        /// The dot product found.
        dot: f64,
    },
    /// A length is zero or negative.
    #[error("{}: length is {value_m} m, must be > 0", indexed_field_path("legs", Some(*.leg), .field.name()))]
    NonPositiveLength {
        /// Leg index (0-based).
        leg: usize,
        /// `LBt` or `LAt`.
        field: ModelField,
        /// The value found, m.
        value_m: f64,
    },
    /// Joint limits are not `min < max` within `[-pi, pi]`.
    #[error("{}: limits ({min_rad:.6}, {max_rad:.6}) rad must satisfy -pi <= min < max <= pi", indexed_field_path("legs", Some(*.leg), ModelField::JointLimits.name()))]
    InvalidLimits {
        /// Leg index (0-based).
        leg: usize,
        /// Lower limit, rad.
        min_rad: f64,
        /// Upper limit, rad.
        max_rad: f64,
    },
    /// The home pose cannot be reached by a leg (sphere and circle do not meet).
    #[error("{}: the home pose is unreachable by this leg (crank circle and coupler sphere do not meet); check its lengths and joint positions or move the home pose", indexed_field_path("legs", Some(*.leg), ModelField::Home.name()))]
    HomeUnreachable {
        /// Leg index (0-based).
        leg: usize,
    },
    /// A leg repeats another: the same base joint and the same platform joint (two legs that share
    /// only one joint, as in a 3-6 Stewart platform, are legitimate).
    #[error("{}: leg {} has the same base joint and platform joint as leg {} (within {JOINT_TOLERANCE_M:e} m): it repeats it and adds no constraint; give each leg its own pair of joints", indexed_field_path("legs", Some(*.leg), ModelField::PlatformJoint.name()), .leg + 1, .other + 1)]
    DuplicateLeg {
        /// Leg index (0-based), the later of the two.
        leg: usize,
        /// The leg it repeats (0-based).
        other: usize,
    },
    /// The home pose is at (or next to) a singularity: a leg's crank and coupler aligned, or the
    /// platform Jacobian ill-conditioned.
    #[error("home: the home pose is singular ({}); the platform is not controllable there: move the home pose or change the geometry", .reason)]
    SingularHome {
        /// Why, e.g. "platform Jacobian condition number 3.2e7 >= 1e6".
        reason: String,
    },
    /// The home pose puts a leg outside its joint limits.
    #[error("{}: the home pose needs an actuator angle of {:.3} deg, outside the joint limits [{:.3}, {:.3}] deg; check theta0, ik_branch and joint_limits", indexed_field_path("legs", Some(*.leg), ModelField::Home.name()), .angle_rad.to_degrees(), .limits_rad[0].to_degrees(), .limits_rad[1].to_degrees())]
    HomeOutsideLimits {
        /// Leg index (0-based).
        leg: usize,
        /// Angle required at home, rad.
        angle_rad: f64,
        /// The leg's joint limits `(min, max)`, rad.
        limits_rad: [f64; 2],
    },
    /// A strut's stroke is not `0 < min < max`.
    #[error("{}: stroke ({min_m:.6}, {max_m:.6}) m must satisfy 0 < min < max", indexed_field_path("legs", Some(*.leg), ModelField::Stroke.name()))]
    InvalidStroke {
        /// Leg index (0-based).
        leg: usize,
        /// Shortest joint value, m.
        min_m: f64,
        /// Longest joint value, m.
        max_m: f64,
    },
    /// A passive joint's cone limit is not in `(0, pi/2]`.
    #[error("{}: cone limit {:.3} deg must lie in (0, 90] deg", indexed_field_path("legs", Some(*.leg), .field.name()), .limit_rad.to_degrees())]
    InvalidConeLimit {
        /// Leg index (0-based).
        leg: usize,
        /// `BaseConeLimit` or `PlatformConeLimit`.
        field: ModelField,
        /// The value found, rad.
        limit_rad: f64,
    },
    /// The home pose needs a strut length outside the leg's stroke (the strut cannot reach home).
    #[error("{}: the home pose needs a joint value of {:.3} mm, outside the stroke [{:.3}, {:.3}] mm; check the joints, strut_offset and stroke or move the home pose", indexed_field_path("legs", Some(*.leg), ModelField::Stroke.name()), .joint_m * 1e3, .stroke_m[0] * 1e3, .stroke_m[1] * 1e3)]
    HomeOutsideStroke {
        /// Leg index (0-based).
        leg: usize,
        /// Joint value (strut length plus offset) required at home, m.
        joint_m: f64,
        /// The leg's stroke `(min, max)`, m.
        stroke_m: [f64; 2],
    },
    /// The home pose tilts a passive joint past its cone limit (given neutral axes only: the
    /// default neutral axis is the strut direction at home).
    #[error("{}: the home pose tilts the joint {:.3} deg from its neutral axis, past the cone limit {:.3} deg; check the neutral axis or the limit", indexed_field_path("legs", Some(*.leg), .field.name()), .angle_rad.to_degrees(), .limit_rad.to_degrees())]
    HomeOutsideCone {
        /// Leg index (0-based).
        leg: usize,
        /// `BaseConeLimit` or `PlatformConeLimit`.
        field: ModelField,
        /// Cone angle at home, rad.
        angle_rad: f64,
        /// The limit, rad.
        limit_rad: f64,
    },
}

/// The path of a field in a file's list of per-leg or per-joint tables, for a message:
/// `list[index].field` (`legs[2].l_bt`, `joints[0].kp`), or `field` alone for no entry.
pub fn indexed_field_path(list: &str, index: Option<usize>, field: &str) -> String {
    match index {
        Some(index) => format!("{list}[{index}].{field}"),
        None => field.to_string(),
    }
}

impl ModelError {
    /// Stable machine-readable code of the error kind.
    pub fn code(&self) -> &'static str {
        self.into()
    }

    /// The leg (0-based) the error refers to, if any.
    pub fn leg(&self) -> Option<usize> {
        match self {
            ModelError::NonFinite { leg, .. } => *leg,
            ModelError::NonUnitAxis { leg, .. }
            | ModelError::NotOrthogonal { leg, .. }
            | ModelError::NonPositiveLength { leg, .. }
            | ModelError::InvalidLimits { leg, .. }
            | ModelError::HomeUnreachable { leg }
            | ModelError::HomeOutsideLimits { leg, .. }
            | ModelError::DuplicateLeg { leg, .. }
            | ModelError::InvalidStroke { leg, .. }
            | ModelError::InvalidConeLimit { leg, .. }
            | ModelError::HomeOutsideStroke { leg, .. }
            | ModelError::HomeOutsideCone { leg, .. } => Some(*leg),
            ModelError::SingularHome { .. } => None,
        }
    }

    /// The field the error refers to.
    pub fn field(&self) -> ModelField {
        match self {
            ModelError::NonFinite { field, .. }
            | ModelError::NonUnitAxis { field, .. }
            | ModelError::NonPositiveLength { field, .. }
            | ModelError::InvalidConeLimit { field, .. }
            | ModelError::HomeOutsideCone { field, .. } => *field,
            ModelError::InvalidStroke { .. } | ModelError::HomeOutsideStroke { .. } => ModelField::Stroke,
            ModelError::NotOrthogonal { .. } => ModelField::CrankReference,
            ModelError::InvalidLimits { .. } => ModelField::JointLimits,
            ModelError::DuplicateLeg { .. } => ModelField::PlatformJoint,
            ModelError::HomeUnreachable { .. }
            | ModelError::HomeOutsideLimits { .. }
            | ModelError::SingularHome { .. } => ModelField::Home,
        }
    }
}

/// A validated, immutable 6-RSS robot.
#[derive(Clone, Debug, PartialEq)]
pub struct RobotModel {
    legs: [Leg; LEG_COUNT],
    home: Pose,
    tool: Option<Pose>,
    platform_radius_m: f64,
}

pub(crate) fn check_finite(values: &[f64], leg: Option<usize>, field: ModelField) -> Result<(), ModelError> {
    if values.iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(ModelError::NonFinite { leg, field })
    }
}

/// Refuse a leg whose `(base joint, platform joint)` pair repeats an earlier leg's (within
/// [`JOINT_TOLERANCE_M`] on every axis): [`ModelError::DuplicateLeg`], for either leg kind.
pub(crate) fn check_no_repeated_leg(
    joints_m: &[(Vector3<f64>, Vector3<f64>); LEG_COUNT],
) -> Result<(), ModelError> {
    let same = |a: &Vector3<f64>, b: &Vector3<f64>| (a - b).amax() <= JOINT_TOLERANCE_M;
    for leg in 1..LEG_COUNT {
        if let Some(other) = (0..leg).find(|&other| {
            same(&joints_m[leg].0, &joints_m[other].0) && same(&joints_m[leg].1, &joints_m[other].1)
        }) {
            return Err(ModelError::DuplicateLeg { leg, other });
        }
    }
    Ok(())
}

pub(crate) fn validate_leg(index: usize, spec: &LegSpec) -> Result<Leg, ModelError> {
    check_finite(&spec.base_joint_m, Some(index), ModelField::BaseJoint)?;
    check_finite(&spec.crank_axis, Some(index), ModelField::CrankAxis)?;
    check_finite(&spec.crank_reference, Some(index), ModelField::CrankReference)?;
    check_finite(&[spec.theta0_rad], Some(index), ModelField::Theta0)?;
    check_finite(&[spec.l_z_m], Some(index), ModelField::LZ)?;
    check_finite(&[spec.l_bt_m], Some(index), ModelField::LBt)?;
    check_finite(&[spec.l_at_m], Some(index), ModelField::LAt)?;
    check_finite(&spec.platform_joint_m, Some(index), ModelField::PlatformJoint)?;
    check_finite(&spec.joint_limits_rad, Some(index), ModelField::JointLimits)?;

    let axis = Vector3::from(spec.crank_axis);
    let e1 = Vector3::from(spec.crank_reference);
    for (vector, field) in [(axis, ModelField::CrankAxis), (e1, ModelField::CrankReference)] {
        let norm = vector.norm();
        if (norm - 1.0).abs() > AXIS_TOLERANCE {
            return Err(ModelError::NonUnitAxis { leg: index, field, norm });
        }
    }
    let dot = axis.dot(&e1);
    if dot.abs() > AXIS_TOLERANCE {
        return Err(ModelError::NotOrthogonal { leg: index, dot });
    }
    for (value_m, field) in [(spec.l_bt_m, ModelField::LBt), (spec.l_at_m, ModelField::LAt)] {
        if value_m <= 0.0 {
            return Err(ModelError::NonPositiveLength { leg: index, field, value_m });
        }
    }
    let [min_rad, max_rad] = spec.joint_limits_rad;
    let pi = std::f64::consts::PI;
    if !(min_rad < max_rad && min_rad >= -pi && max_rad <= pi) {
        return Err(ModelError::InvalidLimits { leg: index, min_rad, max_rad });
    }
    let base_joint_m = Vector3::from(spec.base_joint_m);
    Ok(Leg {
        base_joint_m,
        crank_axis: axis,
        e1,
        e2: axis.cross(&e1),
        theta0_rad: spec.theta0_rad,
        l_z_m: spec.l_z_m,
        l_bt_m: spec.l_bt_m,
        l_at_m: spec.l_at_m,
        platform_joint_m: Vector3::from(spec.platform_joint_m),
        joint_limits_rad: spec.joint_limits_rad,
        ik_branch: spec.ik_branch.unwrap_or(IkBranch::Plus),
        crank_centre_m: base_joint_m + spec.l_z_m * axis,
        cos_theta0: spec.theta0_rad.cos(),
        sin_theta0: spec.theta0_rad.sin(),
        assembly_side: 0.0,
    })
}

impl RobotModel {
    /// The model of already validated legs (their IK branches and assembly sides resolved at
    /// home) — what [`RobotModel::new`] (in `kinematics/build.rs`) returns once the home pose passed
    /// its checks.
    pub(crate) fn from_validated_legs(legs: [Leg; LEG_COUNT], home: Pose, tool: Option<Pose>) -> Self {
        let platform_radius_m =
            legs.iter().map(|leg| leg.platform_joint_m.norm()).sum::<f64>() / LEG_COUNT as f64;
        Self { legs, home, tool, platform_radius_m }
    }

    /// The six validated legs.
    pub fn legs(&self) -> &[Leg; LEG_COUNT] {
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
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::presets::thesis_spec;

    #[test]
    fn thesis_preset_validates_and_picks_branches() {
        let model = RobotModel::new(&thesis_spec()).expect("thesis preset is valid");
        assert!((model.platform_radius_m() - 0.220435965).abs() < 1e-9);
    }

    #[test]
    fn a_leg_that_repeats_another_is_refused() {
        let mut spec = thesis_spec();
        spec.legs[4] = spec.legs[1];
        let error = RobotModel::new(&spec).unwrap_err();
        assert_eq!(error, ModelError::DuplicateLeg { leg: 4, other: 1 });
        assert_eq!(
            (error.code(), error.leg(), error.field()),
            ("duplicate_leg", Some(4), ModelField::PlatformJoint)
        );
        assert!(
            error.to_string().contains("leg 5 has the same base joint and platform joint as leg 2"),
            "{error}"
        );
    }

    #[test]
    fn legs_sharing_only_a_joint_are_legitimate() {
        // A 3-6 arrangement: legs 1 and 2 meet at one platform joint, from their own base joints.
        let mut spec = thesis_spec();
        spec.legs[1].platform_joint_m = spec.legs[0].platform_joint_m;
        match RobotModel::new(&spec) {
            Ok(_) => {}
            Err(error) => assert_ne!(error.code(), "duplicate_leg", "{error}"),
        }
        let mut shared_base = thesis_spec();
        shared_base.legs[1].base_joint_m = shared_base.legs[0].base_joint_m;
        if let Err(error) = RobotModel::new(&shared_base) {
            assert_ne!(error.code(), "duplicate_leg", "{error}");
        }
    }

    #[test]
    fn a_singular_home_is_refused() {
        // All six platform joints on one point: the platform can turn about it freely.
        let mut spec = thesis_spec();
        let centre = [0.0, 0.0, 0.0];
        for leg in &mut spec.legs {
            leg.platform_joint_m = centre;
            leg.joint_limits_rad = [-std::f64::consts::PI, std::f64::consts::PI];
        }
        // The base joints differ, so no leg repeats another; the home pose must stay reachable.
        match RobotModel::new(&spec) {
            Err(error @ ModelError::SingularHome { .. }) => {
                assert_eq!(
                    (error.code(), error.leg(), error.field()),
                    ("singular_home", None, ModelField::Home)
                );
                assert!(error.to_string().starts_with("home: the home pose is singular"), "{error}");
            }
            other => panic!("expected a singular home, got {other:?}"),
        }
        assert!(RobotModel::new(&thesis_spec()).is_ok());
    }

    #[test]
    fn non_unit_axis_is_named() {
        let mut spec = thesis_spec();
        spec.legs[2].crank_axis = [0.0, 0.0, 2.0];
        let err = RobotModel::new(&spec).unwrap_err();
        assert_eq!(err.code(), "non_unit_axis");
        assert_eq!(err.leg(), Some(2));
        assert!(err.to_string().contains("legs[2].crank_axis"), "{err}");
    }

    #[test]
    fn non_orthogonal_reference_is_refused() {
        let mut spec = thesis_spec();
        spec.legs[0].crank_reference = [0.0, 0.6, 0.8];
        assert_eq!(RobotModel::new(&spec).unwrap_err().code(), "not_orthogonal");
    }

    #[test]
    fn non_positive_length_and_bad_limits_are_refused() {
        let mut spec = thesis_spec();
        spec.legs[4].l_at_m = 0.0;
        assert_eq!(RobotModel::new(&spec).unwrap_err().code(), "non_positive_length");
        let mut spec = thesis_spec();
        spec.legs[1].joint_limits_rad = [0.5, -0.5];
        assert_eq!(RobotModel::new(&spec).unwrap_err().code(), "invalid_limits");
    }

    #[test]
    fn unreachable_home_and_nan_are_refused() {
        let mut spec = thesis_spec();
        spec.home[2] = 0.5;
        let err = RobotModel::new(&spec).unwrap_err();
        assert_eq!(err.code(), "home_unreachable");
        let mut spec = thesis_spec();
        spec.legs[3].l_z_m = f64::NAN;
        let err = RobotModel::new(&spec).unwrap_err();
        assert_eq!((err.code(), err.leg(), err.field()), ("non_finite", Some(3), ModelField::LZ));
    }

    #[test]
    fn home_outside_limits_is_refused() {
        let mut spec = thesis_spec();
        spec.legs[5].joint_limits_rad = [0.1, 0.2];
        assert_eq!(RobotModel::new(&spec).unwrap_err().code(), "home_outside_limits");
    }
}
