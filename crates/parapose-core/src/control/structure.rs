//! The control-structure step: what the joint controller closes on, and the joint setpoints it
//! gives — written once, for the simulator's loop (`sim::Simulation`) and the real-time tick
//! (`parapose-rt`), so a controller tuned on the twin acts the same on the robot, bit for bit.
//!
//! Per step `k`, in one of the two [`ControlStructure`]s ([`StructureInput`]):
//! - [`Cascade`](ControlStructure::Cascade): reference `θ_ref,k = IK_model(s_k − b̂_k)`,
//!   measurement the measured actuator angles `θ_k`;
//! - [`TrackerPose`](ControlStructure::TrackerPose): reference `θ_ff,k = IK_model(s_k)`
//!   (precomputed by the caller), measurement `θ_m,k = IK_model(p_k)` of the pose fed back.
//!
//! Then `C_0` is the controller's bumpless output after its reset at these signals (first step),
//! `C_k = C.update(dt, reference, measurement)` afterwards, and `θ_set,k = reference + C_k`.
//! Units: m and rad (poses `[x, y, z, roll, pitch, yaw]`), the robot's joint unit (rad for a
//! crank, m for a strut: [`ParallelRobot::joint_unit`]; the `_rad` of the field names below is a
//! crank's), s. The step does not know the leg kind: it calls the kinematics through
//! [`ParallelRobot`].
//!
//! The step allocates nothing and never panics: an IK that fails or a controller that refuses
//! its update is a [`StepFault`], for the caller to stop with its own code.

use crate::actuator::Transmission;
use crate::control::{ControlFault, Controller, ControllerSpec, ControllerSpecError, JointController};
use crate::legs::{JointIk, ParallelRobot};
use crate::model::LEG_COUNT;
use crate::pose::Pose;

/// What the joint controller closes on: Parapose's cascade or the thesis's.
#[derive(Clone, Copy, Debug, PartialEq, Eq, strum::IntoStaticStr)]
#[strum(serialize_all = "snake_case")]
pub enum ControlStructure {
    /// Parapose's cascade (the `parapose-cascade` preset's; the simulator with an estimator):
    /// the joint loop closes on the measured actuator angles `θ_k` towards
    /// `IK_model(s_k − b̂_k)`; the tracker only sets the offset `b̂` (so its noise, latency and
    /// rate stay out of the joint loop).
    Cascade,
    /// The thesis's cascade (the simulator without estimator): the joint loop closes on
    /// `IK_model(pose fed back)` towards `IK_model(s_k)`. The runtime feeds back the latest
    /// tracker pose, or `a_k + b̂_k` before the first tracker sample and while the tracker is
    /// stale.
    TrackerPose,
}

impl ControlStructure {
    /// Stable snake-case name (the run log's metadata, the run file's `structure`).
    pub fn name(self) -> &'static str {
        self.into()
    }
}

/// The signals of one step, by structure.
#[derive(Clone, Copy, Debug)]
pub enum StructureInput<'a> {
    /// [`ControlStructure::Cascade`].
    Cascade {
        /// Setpoint pose `s_k`, m and rad.
        setpoint: &'a [f64; 6],
        /// The estimated tracker offset `b̂_k` (pose minus the angles' FK pose), m and rad.
        offset: &'a [f64; 6],
        /// The measured actuator angles `θ_k`, rad.
        measured_angles_rad: &'a [f64; LEG_COUNT],
    },
    /// [`ControlStructure::TrackerPose`].
    TrackerPose {
        /// `θ_ff,k = IK_model(s_k)`, rad.
        feedforward_rad: &'a [f64; LEG_COUNT],
        /// The pose fed back `p_k`, m and rad.
        pose: &'a [f64; 6],
        /// `IK_model(pose)` when the caller already has it, bit for bit (the simulator: the
        /// FK's verifying IK when the model is the plant and the pose is exactly the FK pose);
        /// computed here otherwise.
        pose_ik: Option<&'a JointIk>,
    },
}

/// Why a step gave no joint setpoints.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum StepFault {
    /// Cascade: the model's IK of `s_k − b̂_k` fails at this leg (0-based).
    TargetUnreachable {
        /// The first failing leg, 0-based.
        leg: usize,
    },
    /// Tracker pose: the model's IK of the pose fed back fails at this leg (0-based).
    EstimateUnreachable {
        /// The first failing leg, 0-based.
        leg: usize,
    },
    /// The controller refused its reset or update.
    Controller(ControlFault),
}

/// The joint controller inside its structure: one [`ControlStep::step`] per sample.
#[derive(Clone, Debug)]
pub struct ControlStep {
    controller: Controller,
    started: bool,
    /// Motor radians per joint unit (`1 / Transmission::gain`; 1 for a direct drive).
    motor_per_joint: f64,
}

impl ControlStep {
    /// The controller of `spec`, not started (its first step resets it).
    pub fn new(spec: &ControllerSpec) -> Result<Self, ControllerSpecError> {
        Ok(Self { controller: Controller::new(spec)?, started: false, motor_per_joint: 1.0 })
    }

    /// The same step with the controller working on the motor shafts behind `transmission`: its
    /// reference and measurement are the joint values in motor radians (`joint / gain`), its
    /// correction is mapped back (`· gain`). The controllers' gains, limits and actuator models
    /// are the motor's (the thesis's PD servo, the nominal motor of `parapose-ff`), so a strut
    /// behind a screw is controlled as the motor it is; for a direct drive nothing changes.
    pub fn with_transmission(mut self, transmission: Transmission) -> Self {
        self.motor_per_joint = 1.0 / transmission.gain();
        self
    }

    /// One step: the structure's reference and measurement, the controller (reset at the first
    /// step, bumpless; `update` over `dt_s`, s, afterwards) and the joint setpoints
    /// `θ_set = reference + C`, in the joint unit (not yet checked or clamped: the caller's
    /// supervision). Only a leg without a joint value faults the step; one outside its limits
    /// does not (the runtime's setpoint guard clamps, the simulator's plant limits stop).
    #[inline]
    pub fn step(
        &mut self,
        model: &ParallelRobot,
        dt_s: f64,
        input: StructureInput<'_>,
    ) -> Result<[f64; LEG_COUNT], StepFault> {
        let (reference, measurement) = match input {
            StructureInput::Cascade { setpoint, offset, measured_angles_rad } => {
                let target: [f64; 6] = std::array::from_fn(|i| setpoint[i] - offset[i]);
                let ik = model.inverse_kinematics(&Pose::from_array(target));
                if let Some(leg) = ik.first_unreachable() {
                    return Err(StepFault::TargetUnreachable { leg });
                }
                (ik.joints, *measured_angles_rad)
            }
            StructureInput::TrackerPose { feedforward_rad, pose, pose_ik } => {
                let ik = match pose_ik {
                    Some(ik) => *ik,
                    None => model.inverse_kinematics(&Pose::from_array(*pose)),
                };
                if let Some(leg) = ik.first_unreachable() {
                    return Err(StepFault::EstimateUnreachable { leg });
                }
                (*feedforward_rad, ik.joints)
            }
        };
        let direct = self.motor_per_joint == 1.0;
        let scale = self.motor_per_joint;
        let (motor_reference, motor_measurement) = if direct {
            (reference, measurement)
        } else {
            (reference.map(|joint| joint * scale), measurement.map(|joint| joint * scale))
        };
        let correction = if self.started {
            self.controller
                .update(dt_s, &motor_reference, &motor_measurement)
                .map_err(StepFault::Controller)?
        } else {
            self.controller
                .reset(&motor_reference, &motor_measurement, &[0.0; LEG_COUNT])
                .map_err(StepFault::Controller)?;
            self.started = true;
            self.controller.output()
        };
        if direct {
            Ok(std::array::from_fn(|i| reference[i] + correction[i]))
        } else {
            Ok(std::array::from_fn(|i| reference[i] + correction[i] / scale))
        }
    }
}
