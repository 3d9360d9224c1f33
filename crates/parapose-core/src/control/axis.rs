//! The discrete PID law of one joint and the bank of six that [`Pid`](super::Pid) and
//! [`FilteredPi`](super::FilteredPi) are made of (the laws are documented on
//! [`PidSpec`](super::PidSpec) and [`FilteredPiSpec`](super::FilteredPiSpec)).

use crate::model::LEG_COUNT;

use super::contract::{check_reset_inputs, check_update_inputs};
use super::error::ControlFault;
use super::limits::{AntiWindup, OutputLimits};
use super::lowpass::FirstOrderLowPass;
use super::spec::{FilterTarget, StartMode};

/// Settings shared by the six joints of a bank.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct LawSettings {
    pub limits: OutputLimits,
    pub anti_windup: AntiWindup,
    pub start: StartMode,
    pub filter_target: FilterTarget,
}

/// Gains and filter time constants of one joint, validated by the caller.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct AxisGains {
    /// rad/rad.
    pub kp: f64,
    /// 1/s.
    pub ki: f64,
    /// s.
    pub kd: f64,
    /// Derivative filter time constant, s.
    pub derivative_filter_s: f64,
    /// Input (measurement or error) filter time constant, s; 0 = none.
    pub input_filter_s: f64,
}

/// The state of one joint's law.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Axis {
    kp: f64,
    ki: f64,
    kd: f64,
    /// Filters the backward difference of the error, rad/s.
    derivative: FirstOrderLowPass,
    /// Filters the measurement or the error (per `FilterTarget`), rad.
    input: FirstOrderLowPass,
    /// `I_k`, rad.
    integral_rad: f64,
    /// `e_{k−1}`, rad.
    previous_error_rad: f64,
    /// `C_{k−1}`, rad.
    output_rad: f64,
}

impl Axis {
    fn new(gains: &AxisGains) -> Self {
        Axis {
            kp: gains.kp,
            ki: gains.ki,
            kd: gains.kd,
            derivative: FirstOrderLowPass::new_unchecked(gains.derivative_filter_s),
            input: FirstOrderLowPass::new_unchecked(gains.input_filter_s),
            integral_rad: 0.0,
            previous_error_rad: 0.0,
            output_rad: 0.0,
        }
    }

    /// Re-initialise at the current signals (rad); `false` when the state would not be finite.
    fn reset(&mut self, settings: &LawSettings, setpoint: f64, measurement: f64, prior_output: f64) -> bool {
        let error = setpoint - measurement;
        self.input.reset(match settings.filter_target {
            FilterTarget::Measurement => measurement,
            FilterTarget::Error => error,
        });
        self.derivative.reset(0.0);
        self.previous_error_rad = error;
        self.output_rad = settings.limits.clamp_magnitude(prior_output);
        self.integral_rad = match settings.start {
            StartMode::Bumpless if self.ki != 0.0 => self.output_rad - self.kp * error,
            StartMode::Bumpless | StartMode::Cold => 0.0,
        };
        error.is_finite() && self.integral_rad.is_finite()
    }

    /// One step of `dt_s` (s, checked); the new output, rad, or `None` when anything would not be
    /// finite (the caller then discards this copy).
    fn update(&mut self, settings: &LawSettings, dt_s: f64, setpoint: f64, measurement: f64) -> Option<f64> {
        let error = match settings.filter_target {
            FilterTarget::Measurement => setpoint - self.input.step(dt_s, measurement),
            FilterTarget::Error => self.input.step(dt_s, setpoint - measurement),
        };
        let derivative = self.derivative.step(dt_s, (error - self.previous_error_rad) / dt_s);
        let unsaturated = self.kp * error + self.integral_rad + self.kd * derivative;
        let output = settings.limits.apply(dt_s, self.output_rad, unsaturated);
        let increment = self.ki * error * dt_s;
        self.integral_rad =
            settings.anti_windup.integrate(dt_s, self.integral_rad, increment, unsaturated, output);
        self.previous_error_rad = error;
        self.output_rad = output;
        let finite = error.is_finite()
            && derivative.is_finite()
            && unsaturated.is_finite()
            && output.is_finite()
            && self.integral_rad.is_finite();
        finite.then_some(output)
    }
}

/// Six joint laws with shared settings: the state of a PID or a filtered PI.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct AxisBank {
    settings: LawSettings,
    axes: [Axis; LEG_COUNT],
}

impl AxisBank {
    /// A bank in the state of `reset` with all signals zero.
    pub fn new(settings: LawSettings, gains: &[AxisGains; LEG_COUNT]) -> Self {
        AxisBank { settings, axes: gains.map(|g| Axis::new(&g)) }
    }

    pub fn reset(
        &mut self,
        setpoint_rad: &[f64; LEG_COUNT],
        measurement_rad: &[f64; LEG_COUNT],
        prior_output_rad: &[f64; LEG_COUNT],
    ) -> Result<(), ControlFault> {
        check_reset_inputs(setpoint_rad, measurement_rad, prior_output_rad)?;
        let mut next = self.axes;
        for (joint, axis) in next.iter_mut().enumerate() {
            let settings = &self.settings;
            if !axis.reset(settings, setpoint_rad[joint], measurement_rad[joint], prior_output_rad[joint]) {
                return Err(ControlFault::NonFiniteOutput { joint });
            }
        }
        self.axes = next;
        Ok(())
    }

    pub fn update(
        &mut self,
        dt_s: f64,
        setpoint_rad: &[f64; LEG_COUNT],
        measurement_rad: &[f64; LEG_COUNT],
    ) -> Result<[f64; LEG_COUNT], ControlFault> {
        check_update_inputs(dt_s, setpoint_rad, measurement_rad)?;
        let mut next = self.axes;
        let mut output_rad = [0.0; LEG_COUNT];
        for (joint, axis) in next.iter_mut().enumerate() {
            match axis.update(&self.settings, dt_s, setpoint_rad[joint], measurement_rad[joint]) {
                Some(value) => output_rad[joint] = value,
                None => return Err(ControlFault::NonFiniteOutput { joint }),
            }
        }
        self.axes = next;
        Ok(output_rad)
    }

    pub fn output(&self) -> [f64; LEG_COUNT] {
        self.axes.map(|a| a.output_rad)
    }

    /// The integrator states `I`, rad.
    pub fn integral_rad(&self) -> [f64; LEG_COUNT] {
        self.axes.map(|a| a.integral_rad)
    }

    /// The error the law acts on at the last update (after the input filter), rad.
    pub fn error_rad(&self) -> [f64; LEG_COUNT] {
        self.axes.map(|a| a.previous_error_rad)
    }
}
