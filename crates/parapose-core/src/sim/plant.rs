//! The plant's six actuators as data: which motor models, servo, sensor and seed.

use rand::RngExt;

use crate::actuator::{
    stream_rng, ActuatorError, ActuatorSet, MotorModel, SensorParams, ServoParams, Transmission,
};
use crate::model::LEG_COUNT;

/// Random stream of the actuator seed that draws the zero offsets (0 is the spread, 1…6 the
/// sensor noise of each actuator).
const ZERO_OFFSET_STREAM: u64 = 7;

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
    /// Seed of the spread, of the sensor noise and of the zero offsets.
    pub seed: u64,
    /// Potentiometer zero offsets are drawn uniformly in `±zero_offset_bound_rad` (rad, >= 0; 0 =
    /// none) from stream 7 of `seed`, one per actuator (the thesis robot's as mounted: up to ±0.5°).
    pub zero_offset_bound_rad: f64,
    /// Between each motor shaft and its joint (a 6-RSS crank: direct; a 6-UPS strut: a screw,
    /// docs/design.md §3b); the plant's joint values are the transmission's output.
    pub transmission: Transmission,
}

impl PlantActuators {
    /// Six copies of `nominal` spread by `fraction` with `seed`, nominal servo, ideal sensor.
    pub fn spread(nominal: MotorModel, fraction: f64, seed: u64) -> Self {
        Self {
            motors: MotorSource::Spread { nominal, fraction },
            servo: ServoParams::NOMINAL,
            sensor: SensorParams::IDEAL,
            seed,
            zero_offset_bound_rad: 0.0,
            transmission: Transmission::Direct,
        }
    }

    /// The six potentiometer zero offsets, rad (see `zero_offset_bound_rad`).
    pub fn zero_offsets_rad(&self) -> Result<[f64; LEG_COUNT], ActuatorError> {
        let bound = self.zero_offset_bound_rad;
        if !(bound.is_finite() && bound >= 0.0) {
            return Err(ActuatorError::Negative { parameter: "zero_offset_bound", value: bound });
        }
        let mut rng = stream_rng(self.seed, ZERO_OFFSET_STREAM);
        Ok(std::array::from_fn(|_| if bound > 0.0 { rng.random_range(-bound..=bound) } else { 0.0 }))
    }

    /// The validated set of six, at rest at angle 0.
    pub fn build(&self) -> Result<ActuatorSet, ActuatorError> {
        let set = match self.motors {
            MotorSource::Spread { nominal, fraction } => {
                ActuatorSet::with_spread(nominal, fraction, self.servo, self.sensor, self.seed)
            }
            MotorSource::PerActuator(models) => ActuatorSet::new(models, self.servo, self.sensor, self.seed),
        }?;
        Ok(set.with_zero_offsets(&self.zero_offsets_rad()?)?.with_transmission(self.transmission))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zero_offsets_are_seeded_bounded_and_read_by_the_potentiometers() {
        let mut actuators = PlantActuators::spread(MotorModel::nominal_linear(), 0.0, 11);
        assert_eq!(actuators.zero_offsets_rad().unwrap(), [0.0; LEG_COUNT]);
        actuators.zero_offset_bound_rad = 0.5_f64.to_radians();
        let offsets = actuators.zero_offsets_rad().unwrap();
        assert_eq!(offsets, actuators.zero_offsets_rad().unwrap(), "deterministic for a seed");
        assert!(offsets.iter().all(|o| o.abs() <= 0.5_f64.to_radians()));
        assert!(offsets.windows(2).all(|pair| pair[0] != pair[1]), "{offsets:?}");
        let set = actuators.build().unwrap();
        for (actuator, offset) in set.actuators().iter().zip(offsets) {
            assert!((actuator.measured_angle_rad() - offset).abs() < 1e-15);
        }
        actuators.zero_offset_bound_rad = -1.0;
        assert_eq!(actuators.zero_offsets_rad().unwrap_err().code(), "negative");
    }
}
