//! [`SimulatedPlant`]: the digital twin's six actuators and plant kinematics behind
//! [`ActuatorIo`], with the twin's tracker model publishing into a [`LatestSample`] slot, so
//! the whole loop runs in one process without I/O.

#![cfg_attr(not(test), deny(clippy::unwrap_used, clippy::expect_used, clippy::panic))]

use std::sync::Arc;

use parapose_core::actuator::{ActuatorError, ActuatorSet};
use parapose_core::kinematics::{FkFailure, FkOptions};
use parapose_core::legs::ParallelRobot;
use parapose_core::sim::{PlantActuators, SimError, Tracker, TrackerParams};
use parapose_core::{Pose, LEG_COUNT};

use crate::drivers::io::{
    ActuatorCommand, ActuatorIo, ActuatorState, CommandMode, IoFault, LatestSample, SlotTracker,
};
use crate::time::clock::monotonic_now_ns;

/// Why a simulated plant could not be built.
#[derive(Debug, thiserror::Error)]
pub enum SimulatedPlantError {
    /// The actuator description is invalid.
    #[error("invalid plant actuators: {0}")]
    Actuators(#[from] ActuatorError),
    /// The tracker parameters or the step are invalid.
    #[error("invalid simulated tracker: {0}")]
    Tracker(#[from] SimError),
    /// The initial angles do not assemble the plant.
    #[error("the initial joint angles do not assemble the plant: {0}")]
    Assembly(#[from] FkFailure),
    /// The step is not finite and > 0.
    #[error("the plant step must be finite and > 0 s, got {0}")]
    Step(f64),
}

struct SimulatedTracker {
    model: Tracker,
    slot: Arc<LatestSample>,
    last_capture_s: f64,
}

/// The twin's plant as actuators behind [`ActuatorIo`].
///
/// Each [`exchange`](ActuatorIo::exchange) advances simulated time by exactly one step `dt`
/// (the loop's period), whatever the wall-clock time: setpoint mode steps the six servo + motor
/// models towards the setpoints (`ActuatorSet::step`), voltage mode applies the voltages
/// (`ActuatorSet::step_voltages`); the plant's pose is then the FK of the true angles on the
/// plant robot (warm-started from the previous pose), and the reply carries the potentiometer
/// readings (noise, quantisation, zero offsets as configured) and the applied voltages.
///
/// With a tracker ([`SimulatedPlant::with_tracker`]), the twin's [`Tracker`] model (rate,
/// latency, noise, dropouts, wire quantisation) is stepped with the true pose after every step
/// and each newly delivered sample is published into the slot at the wall-clock time of that
/// exchange, so its age as the loop sees it is real.
pub struct SimulatedPlant {
    plant: ParallelRobot,
    actuators: ActuatorSet,
    dt_s: f64,
    fk: FkOptions,
    pose: Pose,
    step: usize,
    tracker: Option<SimulatedTracker>,
    fault_after_steps: Option<usize>,
}

impl SimulatedPlant {
    /// The plant robot `plant` (either leg kind) with `actuators` at rest at
    /// `initial_angles_rad` (the joint unit: rad for cranks, m for struts), stepping
    /// `dt_s` (s) per exchange; `start_guess` is the FK's first guess (e.g. the first setpoint).
    pub fn new(
        plant: ParallelRobot,
        actuators: &PlantActuators,
        initial_angles_rad: &[f64; LEG_COUNT],
        start_guess: &Pose,
        dt_s: f64,
    ) -> Result<Self, SimulatedPlantError> {
        if !(dt_s.is_finite() && dt_s > 0.0) {
            return Err(SimulatedPlantError::Step(dt_s));
        }
        let mut set = actuators.build()?;
        set.reset(initial_angles_rad)?;
        let fk = FkOptions::default();
        let pose = plant.forward_kinematics_with(&set.true_angles(), start_guess, &fk)?.pose;
        Ok(Self { plant, actuators: set, dt_s, fk, pose, step: 0, tracker: None, fault_after_steps: None })
    }

    /// Also simulate a tracker of `params` (randomness from `seed`); returns the loop's
    /// [`SlotTracker`]. The robot is taken as at rest at its initial pose before the run.
    pub fn with_tracker(
        mut self,
        params: TrackerParams,
        seed: u64,
    ) -> Result<(Self, SlotTracker), SimulatedPlantError> {
        let mut model = Tracker::new(params, self.dt_s, seed)?;
        let slot = LatestSample::new_shared();
        let first = model.reset(&self.pose.to_array());
        slot.publish(&first, monotonic_now_ns());
        let last_capture_s = model.estimate_capture_time_s();
        self.tracker = Some(SimulatedTracker { model, slot: slot.clone(), last_capture_s });
        Ok((self, SlotTracker::new(slot)))
    }

    /// The true platform pose now, m and rad.
    pub fn true_pose(&self) -> Pose {
        self.pose
    }

    /// The true joint angles now, rad.
    pub fn true_angles(&self) -> [f64; LEG_COUNT] {
        self.actuators.true_angles()
    }

    /// Exchanges done.
    pub fn steps(&self) -> usize {
        self.step
    }

    fn state(&self, sequence: u32) -> ActuatorState {
        ActuatorState {
            sequence,
            angles_rad: self.actuators.measured_angles(),
            voltages_v: self.actuators.voltages(),
            flags: 0,
        }
    }
}

impl ActuatorIo for SimulatedPlant {
    fn read_state(&mut self, _timeout_ns: u64) -> Result<ActuatorState, IoFault> {
        Ok(self.state(0))
    }

    fn exchange(&mut self, command: &ActuatorCommand, _timeout_ns: u64) -> Result<ActuatorState, IoFault> {
        if self.fault_after_steps.is_some_and(|n| self.step >= n) {
            return Err(IoFault::Device);
        }
        let stepped = match command.mode {
            CommandMode::Setpoint => self.actuators.step(self.dt_s, &command.values),
            CommandMode::Voltage => self.actuators.step_voltages(self.dt_s, &command.values),
        };
        if stepped.is_err() {
            return Err(IoFault::Device);
        }
        let previous = self.pose.to_array();
        self.pose =
            match self.plant.forward_kinematics_with(&self.actuators.true_angles(), &self.pose, &self.fk) {
                Ok(solution) => solution.pose,
                Err(_) => return Err(IoFault::Device),
            };
        self.step += 1;
        if let Some(tracker) = &mut self.tracker {
            let estimate = tracker.model.step(self.step, &previous, &self.pose.to_array());
            let capture_s = tracker.model.estimate_capture_time_s();
            if capture_s != tracker.last_capture_s {
                tracker.last_capture_s = capture_s;
                tracker.slot.publish(&estimate, monotonic_now_ns());
            }
        }
        Ok(self.state(command.sequence))
    }
}

impl SimulatedPlant {
    /// Test hook: from exchange `steps` on, every exchange fails with [`IoFault::Device`].
    pub fn fail_after(mut self, steps: usize) -> Self {
        self.fault_after_steps = Some(steps);
        self
    }
}
