//! The plant's six actuators as data: which motor models, servo, sensor and seed.

use crate::actuator::{ActuatorError, ActuatorSet, MotorModel, SensorParams, ServoParams};
use crate::model::LEG_COUNT;

/// Where the six motor models come from.
#[derive(Clone, Copy, Debug, PartialEq)]
#[allow(clippy::large_enum_variant)] // configuration data, copied once per run: Copy is worth 480 bytes
pub enum MotorSource {
    /// `nominal` spread by `fraction` (one standard deviation, relative; 0 = six identical
    /// copies), drawn from stream 0 of the actuator seed ([`ActuatorSet::with_spread`]).
    Spread {
        /// The nominal model.
        nominal: MotorModel,
        /// Relative spread, in `[0, MAX_SPREAD_FRACTION]`.
        fraction: f64,
    },
    /// Six given models, in actuator order (e.g. identified ones).
    PerActuator([MotorModel; LEG_COUNT]),
}

/// The plant's actuators: motors, the servo (the same for all six), the angle sensor and the seed
/// of their random streams (parameter spread and sensor noise, see [`ActuatorSet`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlantActuators {
    /// The motor models.
    pub motors: MotorSource,
    /// The built-in PD servo.
    pub servo: ServoParams,
    /// The potentiometer read by the servo.
    pub sensor: SensorParams,
    /// Seed of the spread and of the sensor noise.
    pub seed: u64,
}

impl PlantActuators {
    /// Six copies of `nominal` spread by `fraction` with `seed`, nominal servo, ideal sensor.
    pub fn spread(nominal: MotorModel, fraction: f64, seed: u64) -> Self {
        Self {
            motors: MotorSource::Spread { nominal, fraction },
            servo: ServoParams::NOMINAL,
            sensor: SensorParams::IDEAL,
            seed,
        }
    }

    /// The validated set of six, at rest at angle 0.
    pub fn build(&self) -> Result<ActuatorSet, ActuatorError> {
        match self.motors {
            MotorSource::Spread { nominal, fraction } => {
                ActuatorSet::with_spread(nominal, fraction, self.servo, self.sensor, self.seed)
            }
            MotorSource::PerActuator(models) => ActuatorSet::new(models, self.servo, self.sensor, self.seed),
        }
    }
}
