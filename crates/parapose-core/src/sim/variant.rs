//! What one run of a batch changes in a common simulation ([`Variant`]): below both the
//! simulator, which runs one variant, and the batch, which runs many.

use super::plant::PlantActuators;
use crate::control::ControllerSpec;

/// What one run of a batch changes in the common [`Simulation`]; `None` keeps the common value.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Variant {
    /// Another controller (e.g. PID gains proposed by a tuner).
    pub controller: Option<ControllerSpec>,
    /// Other actuators (e.g. motor parameters proposed by an identification).
    pub actuators: Option<PlantActuators>,
    /// Another simulation seed (tracker and measurement noise), e.g. for Monte Carlo runs.
    pub seed: Option<u64>,
}
