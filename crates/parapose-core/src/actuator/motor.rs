//! One type for both motor models ([`MotorModel`]) over one 3-element state ([`MotorState`]),
//! the RK4 step with the voltage held over the step, and the seeded per-actuator parameter spread.

use rand::Rng;
use rand_distr::{Distribution, StandardNormal};

use super::error::{ActuatorError, ActuatorFault};
use super::linear::LinearMotorParams;
use super::nonlinear::NonlinearMotorParams;
use super::rng::stream_rng;
use super::state::MotorState;
use crate::model::LEG_COUNT;

/// Largest relative spread (one standard deviation) [`MotorModel::spread`] accepts. The factor is
/// clipped to `1 ± 3·fraction`, so the spread parameters stay `>= 0.1×` nominal and positive.
pub const MAX_SPREAD_FRACTION: f64 = 0.3;

/// Clip of the standard normal deviate used by [`MotorModel::spread`], in standard deviations.
pub const SPREAD_CLIP_SIGMA: f64 = 3.0;

/// A motor model: the linear (eq. 3.3–3.4) or the nonlinear friction (eq. 3.21–3.22) one.
/// Build it through [`MotorModel::linear`] / [`MotorModel::nonlinear`] (validated) or the
/// variants directly; every simulator entry point validates the model again.
#[derive(Clone, Copy, Debug, PartialEq, strum::IntoStaticStr)]
#[strum(serialize_all = "snake_case")]
pub enum MotorModel {
    /// The linear model.
    Linear(LinearMotorParams),
    /// The nonlinear friction model.
    Nonlinear(NonlinearMotorParams),
}

impl MotorModel {
    /// The validated linear model of `params`.
    pub fn linear(params: LinearMotorParams) -> Result<Self, ActuatorError> {
        Ok(MotorModel::Linear(params.validate()?))
    }

    /// The validated nonlinear model of `params`.
    pub fn nonlinear(params: NonlinearMotorParams) -> Result<Self, ActuatorError> {
        Ok(MotorModel::Nonlinear(params.validate()?))
    }

    /// The linear model with table 3.1's parameters.
    pub fn nominal_linear() -> Self {
        MotorModel::Linear(LinearMotorParams::NOMINAL)
    }

    /// The nonlinear model with table 3.3 point B and the default ε.
    pub fn nominal_nonlinear() -> Self {
        MotorModel::Nonlinear(NonlinearMotorParams::NOMINAL)
    }

    /// `Ok(*self)` when the parameters are valid (see the params' `validate`).
    pub fn validate(&self) -> Result<Self, ActuatorError> {
        match self {
            MotorModel::Linear(p) => p.validate().map(MotorModel::Linear),
            MotorModel::Nonlinear(p) => p.validate().map(MotorModel::Nonlinear),
        }
    }

    /// Stable name of the model kind: `"linear"` or `"nonlinear"`.
    pub fn kind(&self) -> &'static str {
        self.into()
    }

    /// `dx/dt` at `state` under `voltage_v` (V): `(rad/s, rad/s², A/s)`.
    #[inline]
    pub fn derivative(&self, state: &MotorState, voltage_v: f64) -> MotorState {
        match self {
            MotorModel::Linear(p) => p.derivative(state, voltage_v),
            MotorModel::Nonlinear(p) => p.derivative(state, voltage_v),
        }
    }

    /// One classical RK4 step of `dt_s` (s) with `voltage_v` (V) held over the step (zero-order
    /// hold). No checks: the result may be non-finite if `dt_s` is far too large; see
    /// [`MotorModel::checked_rk4_step`].
    #[inline]
    pub fn rk4_step(&self, state: &MotorState, voltage_v: f64, dt_s: f64) -> MotorState {
        // One dispatch on the model per step, not one per stage.
        match self {
            MotorModel::Linear(p) => rk4(state, dt_s, |x| p.derivative(x, voltage_v)),
            MotorModel::Nonlinear(p) => rk4(state, dt_s, |x| p.derivative(x, voltage_v)),
        }
    }

    /// [`MotorModel::rk4_step`] that refuses a non-finite result (or non-finite inputs) with
    /// [`ActuatorFault::NonFiniteState`] instead of returning it.
    #[inline]
    pub fn checked_rk4_step(
        &self,
        state: &MotorState,
        voltage_v: f64,
        dt_s: f64,
    ) -> Result<MotorState, ActuatorFault> {
        if !(dt_s.is_finite() && dt_s > 0.0) {
            return Err(ActuatorFault::InvalidTimeStep { dt_s });
        }
        let next = self.rk4_step(state, voltage_v, dt_s);
        if next.is_finite() {
            Ok(next)
        } else {
            Err(ActuatorFault::NonFiniteState { actuator: None })
        }
    }

    /// A copy with every physical parameter multiplied by its own factor
    /// `1 + fraction · clamp(z, −3, 3)`, `z ~ N(0, 1)` drawn from `rng` in parameter order
    /// (`[K, J, b, L, R]` for the linear model, `[K1, …, K8]` for the nonlinear one; `ε` is
    /// numerical and is not spread). `fraction` (one standard deviation, relative) must be within
    /// `[0, MAX_SPREAD_FRACTION]`; the factor then lies in `[1 − 3·fraction, 1 + 3·fraction]`, so
    /// a valid model stays valid. Deterministic for a given `rng` state.
    pub fn spread<R: Rng + ?Sized>(&self, rng: &mut R, fraction: f64) -> Result<Self, ActuatorError> {
        if !(fraction.is_finite() && (0.0..=MAX_SPREAD_FRACTION).contains(&fraction)) {
            return Err(ActuatorError::InvalidSpread { fraction, max: MAX_SPREAD_FRACTION });
        }
        let mut factor = || {
            let z: f64 = StandardNormal.sample(rng);
            1.0 + fraction * z.clamp(-SPREAD_CLIP_SIGMA, SPREAD_CLIP_SIGMA)
        };
        Ok(match self {
            MotorModel::Linear(p) => {
                let mut values = p.to_array();
                values.iter_mut().for_each(|value| *value *= factor());
                MotorModel::Linear(LinearMotorParams::from_array(values))
            }
            MotorModel::Nonlinear(p) => {
                let mut spread = *p;
                spread.k.iter_mut().for_each(|value| *value *= factor());
                MotorModel::Nonlinear(spread)
            }
        })
    }

    /// Six spread copies for a robot's six actuators, drawn in actuator order from RNG stream 0
    /// of `seed` (see [`stream_rng`]): the same `(self, fraction, seed)` always gives the same six.
    pub fn spread_six(&self, fraction: f64, seed: u64) -> Result<[Self; LEG_COUNT], ActuatorError> {
        let mut rng = stream_rng(seed, 0);
        let mut models = [*self; LEG_COUNT];
        for model in &mut models {
            *model = self.spread(&mut rng, fraction)?;
        }
        Ok(models)
    }
}

/// One classical RK4 step of `dt_s` (s) of `x' = derivative(x)` from `state`.
#[inline(always)]
fn rk4(state: &MotorState, dt_s: f64, derivative: impl Fn(&MotorState) -> MotorState) -> MotorState {
    let k1 = derivative(state);
    let k2 = derivative(&state.add_scaled(0.5 * dt_s, &k1));
    let k3 = derivative(&state.add_scaled(0.5 * dt_s, &k2));
    let k4 = derivative(&state.add_scaled(dt_s, &k3));
    let h6 = dt_s / 6.0;
    MotorState {
        angle_rad: state.angle_rad
            + h6 * (k1.angle_rad + 2.0 * k2.angle_rad + 2.0 * k3.angle_rad + k4.angle_rad),
        velocity_rad_s: state.velocity_rad_s
            + h6 * (k1.velocity_rad_s
                + 2.0 * k2.velocity_rad_s
                + 2.0 * k3.velocity_rad_s
                + k4.velocity_rad_s),
        current_a: state.current_a
            + h6 * (k1.current_a + 2.0 * k2.current_a + 2.0 * k3.current_a + k4.current_a),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn factors(model: &MotorModel, nominal: &MotorModel) -> Vec<f64> {
        match (model, nominal) {
            (MotorModel::Linear(a), MotorModel::Linear(b)) => {
                a.to_array().iter().zip(b.to_array()).map(|(x, y)| x / y).collect()
            }
            (MotorModel::Nonlinear(a), MotorModel::Nonlinear(b)) => {
                assert_eq!(a.sign_epsilon_rad_s, b.sign_epsilon_rad_s, "ε must not be spread");
                a.k.iter().zip(b.k).map(|(x, y)| x / y).collect()
            }
            _ => panic!("the kind changed"),
        }
    }

    #[test]
    fn spread_is_deterministic_bounded_and_differs_between_actuators() {
        for nominal in [MotorModel::nominal_linear(), MotorModel::nominal_nonlinear()] {
            let six = nominal.spread_six(0.03, 42).unwrap();
            assert_eq!(six, nominal.spread_six(0.03, 42).unwrap(), "same seed, same six");
            assert_ne!(six, nominal.spread_six(0.03, 43).unwrap(), "another seed, other six");
            for (i, model) in six.iter().enumerate() {
                model.validate().unwrap();
                let f = factors(model, &nominal);
                assert!(f.iter().all(|x| (0.91..=1.09).contains(x)), "actuator {i}: {f:?}");
                assert!(f.iter().any(|x| (x - 1.0).abs() > 1e-4), "actuator {i} is nominal: {f:?}");
                for other in &six[..i] {
                    assert_ne!(model, other, "actuators must differ");
                }
            }
            assert_eq!(nominal.spread_six(0.0, 42).unwrap(), [nominal; LEG_COUNT]);
        }
    }

    #[test]
    fn spread_statistics_and_pinned_values() {
        // Over many draws the factors have mean 1 and σ = fraction (the ±3σ clip removes 0.27 %
        // of the mass and shrinks σ by ~1.5 %).
        let nominal = MotorModel::nominal_nonlinear();
        let mut rng = stream_rng(7, 0);
        let mut all = Vec::new();
        for _ in 0..5000 {
            all.extend(factors(&nominal.spread(&mut rng, 0.03).unwrap(), &nominal));
        }
        let n = all.len() as f64;
        let mean = all.iter().sum::<f64>() / n;
        let sigma = (all.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
        assert!((mean - 1.0).abs() < 1e-3, "{mean}");
        assert!((sigma / 0.03 - 1.0).abs() < 0.03, "{sigma}");
        // Reproducible across runs and builds: pinned values for seed 42 (a change here means
        // that seeds no longer reproduce earlier runs: the RNG stream or its use changed).
        let MotorModel::Linear(first) = MotorModel::nominal_linear().spread_six(0.03, 42).unwrap()[0] else {
            unreachable!()
        };
        let pinned = [PINNED_K, PINNED_J];
        assert!((first.k - pinned[0]).abs() < 1e-12 && (first.j - pinned[1]).abs() < 1e-12, "{first:?}");
    }

    const PINNED_K: f64 = 0.962_812_488_472_511_3;
    const PINNED_J: f64 = 0.006_094_371_384_243_047_4;

    #[test]
    fn spread_refuses_bad_fractions() {
        let model = MotorModel::nominal_linear();
        let mut rng = stream_rng(1, 0);
        for fraction in [-0.01, 0.31, f64::NAN, f64::INFINITY] {
            let error = model.spread(&mut rng, fraction).unwrap_err();
            assert_eq!(error.code(), "invalid_spread", "{fraction}");
        }
    }

    #[test]
    fn checked_step_refuses_non_finite_results() {
        let model = MotorModel::nominal_linear();
        let state = MotorState::at_rest(0.0);
        assert!(model.checked_rk4_step(&state, 1.0, 1e-3).is_ok());
        let fault = model.checked_rk4_step(&state, f64::NAN, 1e-3).unwrap_err();
        assert_eq!(fault.code(), "non_finite_state");
        assert_eq!(model.checked_rk4_step(&state, 1.0, 0.0).unwrap_err().code(), "invalid_time_step");
        // A wildly too large step on the nonlinear model overflows to non-finite.
        let model = MotorModel::nominal_nonlinear();
        let mut state = MotorState { angle_rad: 0.0, velocity_rad_s: 1.0, current_a: 0.0 };
        let mut outcome = Ok(state);
        for _ in 0..100 {
            outcome = model.checked_rk4_step(&state, 10.0, 10.0);
            match outcome {
                Ok(next) => state = next,
                Err(_) => break,
            }
        }
        assert!(outcome.is_err(), "dt = 10 s must diverge: {state:?}");
    }
}
