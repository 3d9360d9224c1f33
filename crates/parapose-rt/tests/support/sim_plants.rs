//! The simulated plants of the tests that judge the loop by the true pose: the as-built thesis
//! robot, and a [`SimulatedPlant`] that records its true pose after every exchange (what the
//! loop cannot see). Preallocated: recording allocates nothing per exchange.

use parapose_core::presets::thesis_spec;
use parapose_core::RobotModel;
use parapose_rt::{ActuatorCommand, ActuatorIo, ActuatorState, IoFault, SimulatedPlant};

/// The model's robot (thesis) and the as-built plant: couplers 1 and 2 are 1 mm longer and
/// coupler 4 0.5 mm shorter than the model's.
pub fn model_and_as_built() -> (RobotModel, RobotModel) {
    let model = RobotModel::new(&thesis_spec()).unwrap();
    let mut as_built = thesis_spec();
    for (i, leg) in as_built.legs.iter_mut().enumerate() {
        leg.l_at_m += [1e-3, 1e-3, 0.0, -0.5e-3, 0.0, 0.0][i];
    }
    (model, RobotModel::new(&as_built).unwrap())
}

pub struct TruePoseRecorder {
    pub plant: SimulatedPlant,
    /// The true pose after exchange `i` (the plant at step `i + 1`), m and rad.
    pub poses: Vec<[f64; 6]>,
    /// The commands sent, in order.
    #[allow(dead_code)] // not every test reads them
    pub commands: Vec<ActuatorCommand>,
}

impl TruePoseRecorder {
    /// A recorder of up to `capacity` exchanges without reallocating.
    pub fn new(plant: SimulatedPlant, capacity: usize) -> Self {
        Self { plant, poses: Vec::with_capacity(capacity), commands: Vec::with_capacity(capacity) }
    }
}

impl ActuatorIo for TruePoseRecorder {
    fn read_state(&mut self, timeout_ns: u64) -> Result<ActuatorState, IoFault> {
        self.plant.read_state(timeout_ns)
    }
    fn exchange(&mut self, command: &ActuatorCommand, timeout_ns: u64) -> Result<ActuatorState, IoFault> {
        let reply = self.plant.exchange(command, timeout_ns);
        self.commands.push(*command);
        self.poses.push(self.plant.true_pose().to_array());
        reply
    }
}
