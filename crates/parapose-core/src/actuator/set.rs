//! The six actuators of a robot, stepped together (the plant side of the digital twin).
//!
//! Each actuator has its own motor parameters (a seeded spread around the nominal model, as the
//! real six differ: thesis tables 3.2, 3.4, 3.5) and its own sensor noise stream. Random streams
//! of the set's `seed` (see [`stream_rng`]): 0 for the spread ([`ActuatorSet::with_spread`]),
//! `1 + i` for the sensor of actuator `i`. Stepping allocates nothing; a faulted step changes
//! nothing in any of the six.
//!
//! The six drive their joints through one [`Transmission`] ([`ActuatorSet::with_transmission`],
//! default [`Transmission::Direct`]): the set's setpoints, angles and measurements are joint
//! values (rad for a crank, m for a strut: `joint = gain · motor`, motor angle 0 at joint value
//! 0), while each motor model, servo and sensor works on its shaft in rad. A direct drive maps
//! nothing (the values pass bit for bit).

use super::error::{ActuatorError, ActuatorFault};
use super::motor::MotorModel;
use super::rng::stream_rng;
use super::sensor::SensorParams;
use super::servo::ServoParams;
use super::single::{Actuator, PendingStep};
use super::state::MotorState;
use super::transmission::Transmission;
use crate::model::LEG_COUNT;

/// Six actuators (servo + motor + sensor each).
#[derive(Clone, Debug, PartialEq)]
pub struct ActuatorSet {
    actuators: [Actuator; LEG_COUNT],
    seed: u64,
    transmission: Transmission,
}

impl ActuatorSet {
    /// Six actuators with the given motor models (used as given), one servo and one sensor
    /// description for all, sensor noise from streams `1..=6` of `seed`; at rest at angle 0
    /// (see [`ActuatorSet::reset`]). Validates everything.
    pub fn new(
        models: [MotorModel; LEG_COUNT],
        servo: ServoParams,
        sensor: SensorParams,
        seed: u64,
    ) -> Result<Self, ActuatorError> {
        let mut built: [Option<Actuator>; LEG_COUNT] = Default::default();
        for (index, (slot, model)) in built.iter_mut().zip(models).enumerate() {
            *slot = Some(Actuator::new(model, servo, sensor, stream_rng(seed, 1 + index as u64), 0.0)?);
        }
        Ok(Self {
            actuators: built.map(|slot| slot.expect("every slot was filled above")),
            seed,
            transmission: Transmission::Direct,
        })
    }

    /// The same set driving its joints through `transmission` (at rest at joint value 0).
    pub fn with_transmission(mut self, transmission: Transmission) -> Self {
        self.transmission = transmission;
        self
    }

    /// The transmission between each motor shaft and its joint.
    pub fn transmission(&self) -> Transmission {
        self.transmission
    }

    /// The joint value of motor angle `motor_rad`.
    #[inline(always)]
    fn joint(&self, motor_rad: f64) -> f64 {
        match self.transmission {
            Transmission::Direct => motor_rad,
            transmission => transmission.joint_from_motor(motor_rad, 0.0),
        }
    }

    /// The motor angle of joint value `joint`.
    #[inline(always)]
    fn motor(&self, joint: f64) -> f64 {
        match self.transmission {
            Transmission::Direct => joint,
            transmission => transmission.motor_from_joint(joint, 0.0),
        }
    }

    /// Six actuators whose models are `nominal` spread by `spread_fraction` (one standard
    /// deviation, relative: each parameter × `(1 + spread_fraction · clamp(N(0,1), −3, 3))`, see
    /// [`MotorModel::spread`]), drawn from stream 0 of `seed` ([`MotorModel::spread_six`]).
    /// A few percent (e.g. 0.03) matches the differences between the thesis's six actuators.
    pub fn with_spread(
        nominal: MotorModel,
        spread_fraction: f64,
        servo: ServoParams,
        sensor: SensorParams,
        seed: u64,
    ) -> Result<Self, ActuatorError> {
        let models = nominal.validate()?.spread_six(spread_fraction, seed)?;
        Self::new(models, servo, sensor, seed)
    }

    /// The same set with potentiometer zero offsets `offsets_rad` (rad, finite; reading =
    /// `θ + offset`), e.g. as mounted on a real robot.
    pub fn with_zero_offsets(mut self, offsets_rad: &[f64; LEG_COUNT]) -> Result<Self, ActuatorError> {
        for (actuator, &offset) in self.actuators.iter_mut().zip(offsets_rad) {
            actuator.set_zero_offset(offset)?;
        }
        Ok(self)
    }

    /// The seed of the random streams.
    pub fn seed(&self) -> u64 {
        self.seed
    }

    /// The six actuators.
    pub fn actuators(&self) -> &[Actuator; LEG_COUNT] {
        &self.actuators
    }

    /// The six motor models (each actuator's own parameters).
    pub fn models(&self) -> [MotorModel; LEG_COUNT] {
        std::array::from_fn(|i| *self.actuators[i].model())
    }

    /// Back at rest at `initial_angles_rad` (joint values), servos cleared, sensor streams restarted and
    /// the initial measurements taken: afterwards the set behaves exactly as a new one.
    pub fn reset(&mut self, initial_angles_rad: &[f64; LEG_COUNT]) -> Result<(), ActuatorError> {
        if let Some(&bad) = initial_angles_rad.iter().find(|angle| !angle.is_finite()) {
            return Err(ActuatorError::NonFinite { parameter: "initial_angles", value: bad });
        }
        let motors = initial_angles_rad.map(|joint| self.motor(joint));
        for (actuator, angle) in self.actuators.iter_mut().zip(motors) {
            actuator.reset(angle)?;
        }
        Ok(())
    }

    /// One closed-loop step of `dt_s` (s) of all six towards `setpoints_rad` (joint values);
    /// returns the new measured joint values (see [`Actuator::step`] for the order of events; the
    /// servo acts on the motor angle of the setpoint). On a fault
    /// (the first actuator in index order that faults is reported) nothing changes.
    pub fn step(
        &mut self,
        dt_s: f64,
        setpoints_rad: &[f64; LEG_COUNT],
    ) -> Result<[f64; LEG_COUNT], ActuatorFault> {
        let motor_setpoints = setpoints_rad.map(|joint| self.motor(joint));
        self.step_each(|actuator, index| actuator.prepare_step(dt_s, motor_setpoints[index]))
    }

    /// One open-loop step of `dt_s` (s) with the servos bypassed and `voltages_v` (V, clipped to
    /// `±V_max`) applied; returns the new measured joint values. The servos are reset, so a later
    /// [`ActuatorSet::step`] starts bumpless. On a fault nothing changes.
    pub fn step_voltages(
        &mut self,
        dt_s: f64,
        voltages_v: &[f64; LEG_COUNT],
    ) -> Result<[f64; LEG_COUNT], ActuatorFault> {
        self.step_each(|actuator, index| actuator.prepare_voltage_step(dt_s, voltages_v[index]))
    }

    /// Prepare every actuator's step with `prepare(actuator, index)`; when all six succeed,
    /// commit them and return the new measured angles, rad. On the first fault in index order
    /// (tagged with the actuator's index) nothing changes. Inlined into both steps so that each
    /// keeps its prepare inlined too, as when the loop was written out in each (the simulator's
    /// hot path: callgrind counts the same instructions).
    #[inline(always)]
    fn step_each(
        &mut self,
        prepare: impl Fn(&Actuator, usize) -> Result<PendingStep, ActuatorFault>,
    ) -> Result<[f64; LEG_COUNT], ActuatorFault> {
        let mut pending = [None; LEG_COUNT];
        for (index, (slot, actuator)) in pending.iter_mut().zip(&self.actuators).enumerate() {
            *slot = Some(prepare(actuator, index).map_err(|f| f.at_actuator(index))?);
        }
        Ok(self.commit(pending))
    }

    fn commit(&mut self, pending: [Option<PendingStep>; LEG_COUNT]) -> [f64; LEG_COUNT] {
        let mut measured = [0.0; LEG_COUNT];
        for ((actuator, step), out) in self.actuators.iter_mut().zip(pending).zip(&mut measured) {
            *out = actuator.commit(step.expect("every actuator was prepared"));
        }
        measured.map(|motor_rad| self.joint(motor_rad))
    }

    /// The true joint values (the shaft angles through the transmission).
    pub fn true_angles(&self) -> [f64; LEG_COUNT] {
        std::array::from_fn(|i| self.joint(self.actuators[i].true_angle_rad()))
    }

    /// The latest measured joint values (those the last step returned).
    pub fn measured_angles(&self) -> [f64; LEG_COUNT] {
        std::array::from_fn(|i| self.joint(self.actuators[i].measured_angle_rad()))
    }

    /// The voltages applied over the last step, V.
    pub fn voltages(&self) -> [f64; LEG_COUNT] {
        std::array::from_fn(|i| self.actuators[i].voltage_v())
    }

    /// The true motor states `(rad, rad/s, A)`, on the motor shafts.
    pub fn states(&self) -> [MotorState; LEG_COUNT] {
        std::array::from_fn(|i| *self.actuators[i].state())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const SETPOINTS: [f64; LEG_COUNT] = [0.3, -0.2, 0.5, 0.1, -0.4, 0.25];

    fn noisy_sensor() -> SensorParams {
        SensorParams { quantisation_step_rad: 1.5e-3, noise_sigma_rad: 1e-3 }
    }

    fn run(set: &mut ActuatorSet, steps: usize) -> Vec<[f64; LEG_COUNT]> {
        (0..steps).map(|_| set.step(1e-3, &SETPOINTS).unwrap()).collect()
    }

    #[test]
    fn spread_set_is_deterministic_and_its_actuators_differ() {
        for nominal in [MotorModel::nominal_linear(), MotorModel::nominal_nonlinear()] {
            let make = |seed| {
                ActuatorSet::with_spread(nominal, 0.03, ServoParams::NOMINAL, noisy_sensor(), seed).unwrap()
            };
            let mut a = make(17);
            let mut b = make(17);
            assert_eq!(a.models(), nominal.spread_six(0.03, 17).unwrap());
            assert_eq!(run(&mut a, 500), run(&mut b, 500), "same seed, same run");
            let mut c = make(18);
            assert_ne!(a.models(), c.models());
            assert_ne!(run(&mut a, 10), run(&mut c, 10));
            // Same setpoint for all six: their responses differ (parameters and noise).
            let mut same = make(17);
            same.reset(&[0.0; LEG_COUNT]).unwrap();
            for _ in 0..200 {
                same.step(1e-3, &[0.5; LEG_COUNT]).unwrap();
            }
            let angles = same.true_angles();
            for i in 1..LEG_COUNT {
                assert!((angles[i] - angles[0]).abs() > 1e-6, "{angles:?}");
            }
        }
    }

    #[test]
    fn set_tracks_six_setpoints_and_reset_restarts_it() {
        let mut set = ActuatorSet::with_spread(
            MotorModel::nominal_linear(),
            0.03,
            ServoParams::NOMINAL,
            noisy_sensor(),
            5,
        )
        .unwrap();
        let first = run(&mut set, 3000);
        let last = first.last().unwrap();
        for i in 0..LEG_COUNT {
            // Noise σ = 1 mrad and q = 1.5 mrad on the feedback: within a few mrad after 3 s.
            assert!((set.true_angles()[i] - SETPOINTS[i]).abs() < 5e-3, "{:?}", set.true_angles());
            assert!((last[i] - SETPOINTS[i]).abs() < 1e-2);
            assert_eq!(set.measured_angles()[i], last[i]);
            assert!(set.voltages()[i].abs() <= 10.0);
        }
        set.reset(&[0.0; LEG_COUNT]).unwrap();
        assert_eq!(run(&mut set, 3000), first, "reset must restart the noise streams too");
        set.reset(&[0.1, 0.2, 0.3, -0.1, -0.2, -0.3]).unwrap();
        assert!(set
            .states()
            .iter()
            .zip([0.1, 0.2, 0.3, -0.1, -0.2, -0.3])
            .all(|(s, a)| s.angle_rad == a && s.velocity_rad_s == 0.0 && s.current_a == 0.0));
        assert_eq!(set.reset(&[0.0, 0.0, f64::NAN, 0.0, 0.0, 0.0]).unwrap_err().code(), "non_finite");
    }

    #[test]
    fn non_finite_setpoint_faults_and_changes_nothing() {
        let mut set = ActuatorSet::with_spread(
            MotorModel::nominal_nonlinear(),
            0.03,
            ServoParams::NOMINAL,
            noisy_sensor(),
            8,
        )
        .unwrap();
        run(&mut set, 100);
        let before = set.clone();
        let mut setpoints = SETPOINTS;
        setpoints[4] = f64::NAN;
        let fault = set.step(1e-3, &setpoints).unwrap_err();
        assert!(
            matches!(fault, ActuatorFault::NonFiniteSetpoint { actuator: Some(4), value_rad } if value_rad.is_nan()),
            "{fault:?}"
        );
        assert_eq!(fault.actuator(), Some(4));
        assert_eq!(fault.code(), "non_finite_setpoint");
        assert_eq!(set, before, "a faulted step must change nothing, in any actuator");
        assert!(set.voltages().iter().all(|v| v.is_finite()));
        setpoints[4] = f64::NEG_INFINITY;
        assert_eq!(set.step(1e-3, &setpoints).unwrap_err().actuator(), Some(4));
        assert_eq!(set.step(f64::NAN, &SETPOINTS).unwrap_err().code(), "invalid_time_step");
        let mut voltages = [1.0; LEG_COUNT];
        voltages[0] = f64::NAN;
        assert_eq!(set.step_voltages(1e-3, &voltages).unwrap_err().actuator(), Some(0));
        assert_eq!(set, before);
        // And stepping goes on normally afterwards.
        assert!(set.step(1e-3, &SETPOINTS).unwrap().iter().all(|a| a.is_finite()));
    }

    #[test]
    fn construction_validates_every_model() {
        let mut models = [MotorModel::nominal_linear(); LEG_COUNT];
        if let MotorModel::Linear(p) = &mut models[3] {
            p.j = -1.0;
        }
        let error = ActuatorSet::new(models, ServoParams::NOMINAL, SensorParams::IDEAL, 0).unwrap_err();
        assert_eq!(error.parameter(), Some("J"));
        let mixed = [
            MotorModel::nominal_linear(),
            MotorModel::nominal_nonlinear(),
            MotorModel::nominal_linear(),
            MotorModel::nominal_nonlinear(),
            MotorModel::nominal_linear(),
            MotorModel::nominal_nonlinear(),
        ];
        let set = ActuatorSet::new(mixed, ServoParams::NOMINAL, SensorParams::IDEAL, 0).unwrap();
        assert_eq!(set.models(), mixed);
        assert_eq!(set.true_angles(), [0.0; LEG_COUNT]);
        let error = ActuatorSet::with_spread(
            MotorModel::nominal_linear(),
            0.5,
            ServoParams::NOMINAL,
            SensorParams::IDEAL,
            0,
        )
        .unwrap_err();
        assert_eq!(error.code(), "invalid_spread");
    }
}
