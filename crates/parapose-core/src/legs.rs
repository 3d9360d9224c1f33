//! The closed set of leg kinds, dispatched once per call: [`ParallelRobot`] holds a 6-RSS
//! [`RobotModel`] (cranks, joint values in rad) or a 6-UPS [`UpsModel`] (struts, joint values in
//! m), and answers the questions every caller asks of a robot — its home, its frames, the joint
//! values of a pose, the pose of joint values — with one `match` and then the kind's own,
//! monomorphic kinematics (no `dyn`, no allocation).
//!
//! Joint values carry their unit ([`JointUnit`]): a caller that holds a `ParallelRobot` reads it
//! from [`ParallelRobot::joint_unit`] (for the columns of logs and reports, `*_rad` or `*_m`).

use nalgebra::Vector3;

use crate::kinematics::ups::{self, UpsFkOptions, UpsIkSolution, UpsLegStatus};
use crate::kinematics::{self, FkFailure, FkOptions, FkSolution, IkSolution, LegStatus};
use crate::model::{RobotModel, LEG_COUNT};
use crate::model_ups::UpsModel;
use crate::pose::Pose;

/// What a joint coordinate is, and so its unit.
#[derive(Clone, Copy, Debug, PartialEq, Eq, strum::IntoStaticStr, strum::VariantArray)]
#[strum(serialize_all = "snake_case")]
#[repr(u8)]
pub enum JointUnit {
    /// An angle, rad (a 6-RSS crank).
    Rad = 0,
    /// A length, m (a 6-UPS strut reading).
    M = 1,
}

impl JointUnit {
    /// Stable name (`"rad"`, `"m"`): the unit suffix of the joint columns of logs and reports.
    pub fn name(self) -> &'static str {
        self.into()
    }
}

/// The kinds of leg a robot file's `[robot] kind` names.
#[derive(Clone, Copy, Debug, PartialEq, Eq, strum::IntoStaticStr, strum::VariantArray)]
#[strum(serialize_all = "snake_case")]
#[repr(u8)]
pub enum LegKind {
    /// Revolute crank, coupler with two spherical joints (docs/design.md §3).
    Rss = 0,
    /// Universal joint, linear strut, spherical joint (docs/design.md §3b).
    Ups = 1,
}

impl LegKind {
    /// Stable name (`"rss"`, `"ups"`), the robot file's `kind`.
    pub fn name(self) -> &'static str {
        self.into()
    }

    /// The unit of this kind's joint values.
    pub fn joint_unit(self) -> JointUnit {
        match self {
            LegKind::Rss => JointUnit::Rad,
            LegKind::Ups => JointUnit::M,
        }
    }
}

/// The inverse-kinematics status of one leg of either kind.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JointStatus {
    /// A crank leg's status.
    Rss(LegStatus),
    /// A strut leg's status.
    Ups(UpsLegStatus),
}

impl JointStatus {
    /// Reachable and within every limit (joint limits; stroke and cones).
    #[inline]
    pub fn is_ok(self) -> bool {
        matches!(self, JointStatus::Rss(LegStatus::Ok) | JointStatus::Ups(UpsLegStatus::Ok))
    }

    /// The joint value exists (a finite number), whether or not it is within the limits: a crank
    /// that reaches the pose outside its joint limits, a strut outside its stroke or cones.
    #[inline]
    pub fn is_reachable(self) -> bool {
        match self {
            JointStatus::Rss(status) => matches!(status, LegStatus::Ok | LegStatus::OutsideLimits),
            JointStatus::Ups(status) => status != UpsLegStatus::NonFinite,
        }
    }

    /// Reachable, but outside a limit (the joint value is meaningful and worth reporting).
    #[inline]
    pub fn is_outside_limits(self) -> bool {
        self.is_reachable() && !self.is_ok()
    }

    /// Stable snake-case name of the kind's status (`outside_limits`, `base_cone`, …).
    pub fn name(self) -> &'static str {
        match self {
            JointStatus::Rss(status) => status.name(),
            JointStatus::Ups(status) => status.name(),
        }
    }
}

/// The inverse kinematics of a pose for a robot of either kind.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointIk {
    /// The joint values, in the robot's [`JointUnit`] (NaN where a leg has none).
    pub joints: [f64; LEG_COUNT],
    /// Per-leg status.
    pub status: [JointStatus; LEG_COUNT],
}

impl JointIk {
    /// True when every leg is reachable and within its limits.
    #[inline]
    pub fn is_ok(&self) -> bool {
        self.status.iter().all(|s| s.is_ok())
    }

    /// The first leg (0-based) that is not [`JointStatus::is_ok`].
    #[inline]
    pub fn first_not_ok(&self) -> Option<usize> {
        self.status.iter().position(|s| !s.is_ok())
    }

    /// The first leg (0-based) that is not [`JointStatus::is_reachable`].
    #[inline]
    pub fn first_unreachable(&self) -> Option<usize> {
        self.status.iter().position(|s| !s.is_reachable())
    }
}

impl From<IkSolution> for JointIk {
    #[inline]
    fn from(ik: IkSolution) -> Self {
        Self { joints: ik.angles_rad, status: ik.status.map(JointStatus::Rss) }
    }
}

impl From<UpsIkSolution> for JointIk {
    #[inline]
    fn from(ik: UpsIkSolution) -> Self {
        Self { joints: ik.joints_m(), status: ik.status().map(JointStatus::Ups) }
    }
}

/// The 6-UPS solver settings of the common [`FkOptions`] (its `verify_tolerance_m`).
#[inline]
fn ups_options(options: &FkOptions) -> UpsFkOptions {
    UpsFkOptions {
        max_iterations: options.max_iterations,
        tolerance_m: options.tolerance_m,
        max_step_halvings: options.max_step_halvings,
        verify_tolerance_m: options.verify_tolerance_m,
    }
}

/// A validated robot of either leg kind.
// The variants are 1.4 and 1.0 kB: a robot is built once and borrowed by every call, so the
// difference costs nothing, while a `Box` would add an indirection to every kinematics call.
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Debug, PartialEq)]
pub enum ParallelRobot {
    /// A 6-RSS robot.
    Rss(RobotModel),
    /// A 6-UPS robot.
    Ups(UpsModel),
}

impl ParallelRobot {
    /// The leg kind.
    pub fn kind(&self) -> LegKind {
        match self {
            ParallelRobot::Rss(_) => LegKind::Rss,
            ParallelRobot::Ups(_) => LegKind::Ups,
        }
    }

    /// The unit of the joint values (rad for cranks, m for struts).
    pub fn joint_unit(&self) -> JointUnit {
        self.kind().joint_unit()
    }

    /// The home pose (m, rad).
    pub fn home(&self) -> Pose {
        match self {
            ParallelRobot::Rss(model) => model.home(),
            ParallelRobot::Ups(model) => model.home(),
        }
    }

    /// The tool frame relative to the platform frame, if any.
    pub fn tool(&self) -> Option<Pose> {
        match self {
            ParallelRobot::Rss(model) => model.tool(),
            ParallelRobot::Ups(model) => model.tool(),
        }
    }

    /// Mean distance of the platform joints from the platform origin, m.
    pub fn platform_radius_m(&self) -> f64 {
        match self {
            ParallelRobot::Rss(model) => model.platform_radius_m(),
            ParallelRobot::Ups(model) => model.platform_radius_m(),
        }
    }

    /// The base joints `B_i` in the base frame, m.
    pub fn base_joints_m(&self) -> [Vector3<f64>; LEG_COUNT] {
        match self {
            ParallelRobot::Rss(model) => model.legs().map(|leg| leg.base_joint_m),
            ParallelRobot::Ups(model) => model.legs().map(|leg| leg.base_joint_m),
        }
    }

    /// The platform joints `a_i` in the platform frame, m.
    pub fn platform_joints_m(&self) -> [Vector3<f64>; LEG_COUNT] {
        match self {
            ParallelRobot::Rss(model) => model.legs().map(|leg| leg.platform_joint_m),
            ParallelRobot::Ups(model) => model.legs().map(|leg| leg.platform_joint_m),
        }
    }

    /// The 6-RSS model, when the robot is one (what only cranks have: the scene's crank tips).
    pub fn as_rss(&self) -> Option<&RobotModel> {
        match self {
            ParallelRobot::Rss(model) => Some(model),
            ParallelRobot::Ups(_) => None,
        }
    }

    /// The joint limits `[min, max]` of each leg: a crank's angle range (rad), a strut's stroke
    /// (m).
    pub fn joint_limits(&self) -> [[f64; 2]; LEG_COUNT] {
        match self {
            ParallelRobot::Rss(model) => model.legs().map(|leg| leg.joint_limits_rad),
            ParallelRobot::Ups(model) => model.legs().map(|leg| leg.stroke_m),
        }
    }

    /// Inverse kinematics of `pose` with every leg's status. Allocates nothing.
    #[inline]
    pub fn inverse_kinematics(&self, pose: &Pose) -> JointIk {
        match self {
            ParallelRobot::Rss(model) => kinematics::inverse_kinematics(model, pose).into(),
            ParallelRobot::Ups(model) => ups::inverse_kinematics(model, pose).into(),
        }
    }

    /// The joint values of `pose` (rad or m, see [`ParallelRobot::joint_unit`]) when every leg
    /// reaches it within its limits (joint limits; strokes and cones), else `None`.
    pub fn joint_values(&self, pose: &Pose) -> Option<[f64; LEG_COUNT]> {
        let ik = self.inverse_kinematics(pose);
        ik.is_ok().then_some(ik.joints)
    }

    /// The verified pose of `joints` (rad or m) from `guess`, with the default solver settings.
    pub fn forward_kinematics(
        &self,
        joints: &[f64; LEG_COUNT],
        guess: &Pose,
    ) -> Result<FkSolution, FkFailure> {
        self.forward_kinematics_with(joints, guess, &FkOptions::default())
    }

    /// The verified pose of `joints` (rad or m) from `guess`, with `options` (a strut robot
    /// verifies with `verify_tolerance_m`, a crank robot with `verify_tolerance_rad`). Bounded
    /// work, no allocation.
    #[inline]
    pub fn forward_kinematics_with(
        &self,
        joints: &[f64; LEG_COUNT],
        guess: &Pose,
        options: &FkOptions,
    ) -> Result<FkSolution, FkFailure> {
        match self {
            ParallelRobot::Rss(model) => kinematics::forward_kinematics(model, joints, guess, options),
            ParallelRobot::Ups(model) => ups::forward_kinematics(model, joints, guess, &ups_options(options)),
        }
    }

    /// [`ParallelRobot::forward_kinematics_with`], also returning the IK of the solved pose (for
    /// a crank robot the IK that verified it, bit for bit, so the simulator need not compute it
    /// again).
    #[inline]
    pub(crate) fn forward_kinematics_verified(
        &self,
        joints: &[f64; LEG_COUNT],
        guess: &Pose,
        options: &FkOptions,
    ) -> Result<(FkSolution, JointIk), FkFailure> {
        match self {
            ParallelRobot::Rss(model) => {
                kinematics::forward_kinematics_verified(model, joints, guess, options)
                    .map(|(solution, ik)| (solution, ik.into()))
            }
            ParallelRobot::Ups(model) => {
                let solution = ups::forward_kinematics(model, joints, guess, &ups_options(options))?;
                Ok((solution, ups::inverse_kinematics(model, &solution.pose).into()))
            }
        }
    }
}

impl From<RobotModel> for ParallelRobot {
    fn from(model: RobotModel) -> Self {
        ParallelRobot::Rss(model)
    }
}

impl From<UpsModel> for ParallelRobot {
    fn from(model: UpsModel) -> Self {
        ParallelRobot::Ups(model)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::presets::{linuxcnc_hexapod_spec, thesis_spec};

    fn both() -> [ParallelRobot; 2] {
        [
            ParallelRobot::Rss(RobotModel::new(&thesis_spec()).unwrap()),
            ParallelRobot::Ups(UpsModel::new(&linuxcnc_hexapod_spec()).unwrap()),
        ]
    }

    #[test]
    fn each_kind_answers_in_its_unit() {
        let [rss, ups] = both();
        assert_eq!((rss.kind().name(), rss.joint_unit().name()), ("rss", "rad"));
        assert_eq!((ups.kind().name(), ups.joint_unit().name()), ("ups", "m"));
        let angles = rss.joint_values(&rss.home()).unwrap();
        assert!(angles.iter().all(|a| a.abs() < 1e-10), "{angles:?}");
        let struts = ups.joint_values(&ups.home()).unwrap();
        assert!(struts.iter().all(|q| (0.7555..0.7557).contains(q)), "{struts:?}");
    }

    #[test]
    fn fk_inverts_the_joint_values_for_both_kinds() {
        for robot in both() {
            let mut pose = robot.home();
            pose.position_m.x += 0.004;
            pose.rpy_rad.z += 0.01;
            let joints = robot.joint_values(&pose).unwrap();
            let solution = robot.forward_kinematics(&joints, &robot.home()).unwrap();
            assert!((solution.pose.to_vector() - pose.to_vector()).amax() < 1e-12, "{:?}", robot.kind());
            let far = Pose::from_array([0.0, 0.0, 5.0, 0.0, 0.0, 0.0]);
            assert!(robot.joint_values(&far).is_none());
            assert!(robot.platform_radius_m() > 0.2);
            let (base, platform) = (robot.base_joints_m(), robot.platform_joints_m());
            assert!(base.iter().zip(&platform).all(|(b, a)| b != a));
        }
    }
}
