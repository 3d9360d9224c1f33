//! The closed set of leg kinds, dispatched once per call: [`ParallelRobot`] holds a 6-RSS
//! [`RobotModel`] (cranks, joint values in rad) or a 6-UPS [`UpsModel`] (struts, joint values in
//! m), and answers the questions every caller asks of a robot — its home, its frames, the joint
//! values of a pose, the pose of joint values — with one `match` and then the kind's own,
//! monomorphic kinematics (no `dyn`, no allocation).
//!
//! Joint values carry their unit ([`JointUnit`]): a caller that holds a `ParallelRobot` reads it
//! from [`ParallelRobot::joint_unit`] (for the columns of logs and reports, `*_rad` or `*_m`).

use nalgebra::Vector3;

use crate::kinematics::ups::{self, UpsFkOptions};
use crate::kinematics::{self, FkFailure, FkOptions, FkSolution};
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

    /// The joint values of `pose` (rad or m, see [`ParallelRobot::joint_unit`]) when every leg
    /// reaches it within its limits (joint limits; strokes and cones), else `None`.
    pub fn joint_values(&self, pose: &Pose) -> Option<[f64; LEG_COUNT]> {
        match self {
            ParallelRobot::Rss(model) => {
                let ik = kinematics::inverse_kinematics(model, pose);
                ik.is_ok().then_some(ik.angles_rad)
            }
            ParallelRobot::Ups(model) => {
                let ik = ups::inverse_kinematics(model, pose);
                ik.is_ok().then(|| ik.joints_m())
            }
        }
    }

    /// The verified pose of `joints` (rad or m) from `guess`, with each kind's default solver
    /// settings.
    pub fn forward_kinematics(
        &self,
        joints: &[f64; LEG_COUNT],
        guess: &Pose,
    ) -> Result<FkSolution, FkFailure> {
        match self {
            ParallelRobot::Rss(model) => {
                kinematics::forward_kinematics(model, joints, guess, &FkOptions::default())
            }
            ParallelRobot::Ups(model) => {
                ups::forward_kinematics(model, joints, guess, &UpsFkOptions::default())
            }
        }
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
