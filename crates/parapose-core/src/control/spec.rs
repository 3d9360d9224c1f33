//! Controller configurations as plain data: gains, filters, limits, anti-windup and start mode.
//!
//! Gains act on the joint error `e = θ_ff − θ_measured` (rad) and give the correction `C` (rad), so
//! `Kp` is rad/rad, `Ki` 1/s and `Kd` s (thesis eq. 4.1: `u = Kp e + Ki ∫e dt + Kd de/dt`).

use crate::actuator::{MotorModel, ServoParams};
use crate::model::LEG_COUNT;

use super::adaptive_correction::AdaptationSpec;
use super::error::{check_non_negative, ControlField, ControllerSpecError, FeedforwardSpecError};
use super::limits::{AntiWindup, OutputLimits};

/// Default time constant of the PID's derivative filter, s: Simulink's default filter coefficient
/// `N = 100` rad/s (`Kd s / (s/N + 1)`), which the thesis's Simulink PID presumably used.
pub const DEFAULT_DERIVATIVE_FILTER_S: f64 = 0.01;

/// Default time constant of the filtered PI's low-pass filter, s (cut-off 32 Hz, about the tracker's
/// rate). The thesis tuned its filters by trial and error and gives no value; so does this, in the
/// loop the filter is for: `thesis-experiment` (nonlinear motors, a 29 Hz tracker 35 ms late, the
/// as-built plant), table 5.6's gains, steady state x / y / z: τ = 0 → 0.64 / 0.74 / 0.91 mm,
/// 5 ms → 0.97 / 0.76 / 1.06 mm, 10 ms → 1.2 / 0.9 / 1.4 mm, 20 ms → a slowly growing oscillation
/// (8.7 / 4.0 / 8.4 mm after 16 s), 40 ms → worse. The lightly damped nonlinear servo leaves little
/// phase for the filter on top of the tracker's delay and hold; 5 ms keeps the thesis's figures
/// (0.75 / 0.25 / 1.1 mm) in range with margin for the runtime's extra latency. A filter on the
/// measurement alone also makes a phantom error of about `ω τ` of the joint motion.
pub const DEFAULT_MEASUREMENT_FILTER_S: f64 = 0.005;

/// PID gains on the joint error, as in thesis eq. 4.1.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PidGains {
    /// Proportional gain `Kp`, rad/rad.
    pub kp: f64,
    /// Integral gain `Ki`, 1/s.
    pub ki: f64,
    /// Derivative gain `Kd`, s.
    pub kd: f64,
}

impl PidGains {
    /// `Ok` when all three are finite and `>= 0`; `joint` (0-based) names the joint in the error.
    pub fn validate(&self, joint: Option<usize>) -> Result<(), ControllerSpecError> {
        check_non_negative(self.kp, joint, ControlField::Kp)?;
        check_non_negative(self.ki, joint, ControlField::Ki)?;
        check_non_negative(self.kd, joint, ControlField::Kd)
    }
}

/// PI gains of one joint on the joint error (thesis table 5.6).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PiGains {
    /// Proportional gain `Kp`, rad/rad.
    pub kp: f64,
    /// Integral gain `Ki`, 1/s.
    pub ki: f64,
}

impl PiGains {
    /// `Ok` when both are finite and `>= 0`; `joint` (0-based) names the joint in the error.
    pub fn validate(&self, joint: Option<usize>) -> Result<(), ControllerSpecError> {
        check_non_negative(self.kp, joint, ControlField::Kp)?;
        check_non_negative(self.ki, joint, ControlField::Ki)
    }
}

/// How `reset` initialises the integrator.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum StartMode {
    /// Bumpless: the integrator is set to `C_prior − Kp e_0` so that, while the error stays at its
    /// reset value `e_0`, the first output equals the prior output `C_prior` (0 rad when starting
    /// from open loop); the output then moves away from it continuously, by `Ki e dt` and the
    /// proportional and derivative responses to the change of the error. Without integral action
    /// (`Ki = 0`) there is no state to absorb the step and the first output is `Kp e_0`. The default.
    #[default]
    Bumpless,
    /// Cold: the integrator starts at 0 (as the thesis's Simulink PID), so the first output is
    /// `Kp e_0` whatever the prior output, except for the rate limit, which starts from it.
    Cold,
}

/// What the filtered PI's low-pass filter acts on.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum FilterTarget {
    /// The measurement only: `e = θ_ff − H θ_measured` (docs/design.md §5); the default.
    #[default]
    Measurement,
    /// The error: `e = H (θ_ff − θ_measured)`. Same loop (stability, noise) as `Measurement`, but
    /// without the phantom error `(1 − H) θ_measured` that filtering the moving measurement alone
    /// adds when tracking.
    Error,
}

/// A PID with the same gains on the six joints (thesis tables 4.1 and 4.4).
///
/// Discrete law, per joint, at update `k` with step `dt`:
/// `d_k = a d_{k−1} + (1 − a) (e_k − e_{k−1})/dt` with `a = exp(−dt/τ_d)` (the backward difference
/// through the first-order filter), `v_k = Kp e_k + I_k + Kd d_k`, `C_k = limits(v_k)`, then
/// `I_{k+1} = I_k + Ki e_k dt` (forward Euler) subject to the anti-windup.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PidSpec {
    /// The gains, shared by the six joints.
    pub gains: PidGains,
    /// Time constant `τ_d` of the first-order filter on the derivative, s (`>= 0`; 0 = unfiltered
    /// backward difference).
    pub derivative_filter_s: f64,
    /// Output magnitude and rate limits.
    pub limits: OutputLimits,
    /// Integrator behaviour under saturation.
    pub anti_windup: AntiWindup,
    /// Integrator initialisation at reset.
    pub start: StartMode,
}

impl PidSpec {
    /// A PID with `gains` and the defaults: `τ_d` = [`DEFAULT_DERIVATIVE_FILTER_S`], unlimited
    /// output, clamping anti-windup, bumpless start.
    pub fn new(gains: PidGains) -> Self {
        PidSpec {
            gains,
            derivative_filter_s: DEFAULT_DERIVATIVE_FILTER_S,
            limits: OutputLimits::UNLIMITED,
            anti_windup: AntiWindup::Clamping,
            start: StartMode::Bumpless,
        }
    }

    /// `Ok` when every field is valid.
    pub fn validate(&self) -> Result<(), ControllerSpecError> {
        self.gains.validate(None)?;
        check_non_negative(self.derivative_filter_s, None, ControlField::DerivativeFilter)?;
        self.limits.validate()?;
        self.anti_windup.validate()
    }
}

/// Six PI controllers, each joint its own gains, with a first-order low-pass filter on each
/// joint's measurement (thesis §5.3, table 5.6).
///
/// Discrete law, per joint: `m_k = a m_{k−1} + (1 − a) θ_measured,k` with `a = exp(−dt/τ)`,
/// `e_k = θ_ff,k − m_k` (or the filtered error, see [`FilterTarget`]), `v_k = Kp e_k + I_k`,
/// `C_k = limits(v_k)`, `I_{k+1} = I_k + Ki e_k dt` subject to the anti-windup.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FilteredPiSpec {
    /// The gains of joints 1…6.
    pub gains: [PiGains; LEG_COUNT],
    /// Time constant `τ` of each joint's low-pass filter, s (`>= 0`; 0 = no filter).
    pub filter_time_constant_s: [f64; LEG_COUNT],
    /// What the filter acts on.
    pub filter_target: FilterTarget,
    /// Output magnitude and rate limits, the same for the six joints.
    pub limits: OutputLimits,
    /// Integrator behaviour under saturation.
    pub anti_windup: AntiWindup,
    /// Integrator initialisation at reset.
    pub start: StartMode,
}

impl FilteredPiSpec {
    /// Six PIs with `gains` and the defaults: `τ` = [`DEFAULT_MEASUREMENT_FILTER_S`] on the
    /// measurement, unlimited output, clamping anti-windup, bumpless start.
    pub fn new(gains: [PiGains; LEG_COUNT]) -> Self {
        FilteredPiSpec {
            gains,
            filter_time_constant_s: [DEFAULT_MEASUREMENT_FILTER_S; LEG_COUNT],
            filter_target: FilterTarget::Measurement,
            limits: OutputLimits::UNLIMITED,
            anti_windup: AntiWindup::Clamping,
            start: StartMode::Bumpless,
        }
    }

    /// `Ok` when every field is valid.
    pub fn validate(&self) -> Result<(), ControllerSpecError> {
        for (joint, (gains, tau_s)) in self.gains.iter().zip(&self.filter_time_constant_s).enumerate() {
            gains.validate(Some(joint))?;
            check_non_negative(*tau_s, Some(joint), ControlField::FilterTimeConstant)?;
        }
        self.limits.validate()?;
        self.anti_windup.validate()
    }
}

/// Any controller of the cascade, as data (what a scenario file or a preset names).
#[derive(Clone, Copy, Debug, PartialEq, strum::IntoStaticStr)]
#[strum(serialize_all = "kebab-case")]
#[allow(clippy::large_enum_variant)] // configuration data, copied once per run
pub enum ControllerSpec {
    /// No feedback, `C = 0` ("without controller").
    OpenLoop,
    /// A PID with the same gains on the six joints.
    Pid(PidSpec),
    /// Six PIs with a low-pass filter on the measurement.
    FilteredPi(FilteredPiSpec),
    /// Model-based feedforward of the servo and motor dynamics with PI feedback (`parapose-ff`).
    Feedforward(FeedforwardSpec),
}

impl ControllerSpec {
    /// Stable name of the controller kind (`open-loop`, `pid`, `filtered-pi`).
    pub fn kind_name(&self) -> &'static str {
        self.into()
    }

    /// `Ok` when every field is valid.
    pub fn validate(&self) -> Result<(), ControllerSpecError> {
        match self {
            ControllerSpec::OpenLoop => Ok(()),
            ControllerSpec::Pid(spec) => spec.validate(),
            ControllerSpec::FilteredPi(spec) => spec.validate(),
            ControllerSpec::Feedforward(spec) => spec.validate().map_err(ControllerSpecError::from),
        }
    }
}

/// Default smoothing `ε_ff` of the friction's `sgn(ω)` in the feedforward, rad/s (see
/// `feedforward.rs`).
pub const DEFAULT_FEEDFORWARD_SIGN_EPSILON_RAD_S: f64 = 0.02;

/// Default feedback PI of every joint: `Kp = 0.5` rad/rad, `Ki = 5` 1/s (see
/// `feedforward.rs`).
pub const DEFAULT_FEEDBACK_GAINS: PiGains = PiGains { kp: 0.5, ki: 5.0 };

/// Default time constant of the low-pass filter on the feedback error, s (0 = none).
pub const DEFAULT_FEEDBACK_FILTER_S: f64 = 0.0;

/// Default learning: `T_a` = 1 s, bounds ±50 % of the nominal coefficients, error clip 0.1 V.
pub const DEFAULT_ADAPTATION: AdaptationSpec =
    AdaptationSpec { time_constant_s: 1.0, bound_fraction: 0.5, error_limit_v: 0.1 };

/// The configuration of a [`Feedforward`](super::Feedforward) controller (`parapose-ff`, see
/// `feedforward.rs` for the law and the defaults' reasons).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FeedforwardSpec {
    /// The nominal (or identified) motor model of each joint, 1…6, that the feedforward inverts.
    /// A nonlinear model's own `ε` is not used (see `sign_epsilon_rad_s`).
    pub models: [MotorModel; LEG_COUNT],
    /// The nominal servo: `Kp` (V/rad, `> 0` to be invertible), `Kd` (V·s/rad), derivative filter
    /// `τ` (s) and saturation `V_max` (V), which also bounds the feedforward voltage.
    pub servo: ServoParams,
    /// Smoothing `ε_ff` of `sgn(ω) ≈ tanh(ω/ε_ff)` in the nonlinear models' friction, rad/s
    /// (finite, `> 0`; unused by linear models).
    pub sign_epsilon_rad_s: f64,
    /// The on-line correction of the feedforward voltage (`bound_fraction` 0 = none).
    pub adaptation: AdaptationSpec,
    /// PI gains on the joint error of joints 1…6: `Kp` rad/rad, `Ki` 1/s (`>= 0`).
    pub feedback: [PiGains; LEG_COUNT],
    /// Time constant of the first-order low-pass filter on the feedback error `θ_ff − θ_m`, s
    /// (finite, `>= 0`; 0 = none). It acts on the error, so it adds no phantom error when tracking.
    pub feedback_filter_s: f64,
    /// Magnitude and rate limits of the feedback correction `C_fb`, rad and rad/s (the feedforward
    /// part is bounded through `V_max`, by `V_max / Kp`).
    pub limits: OutputLimits,
    /// What the feedback integrator does while `C_fb` is limited.
    pub anti_windup: AntiWindup,
    /// How `reset` initialises the feedback integrator.
    pub start: StartMode,
}

impl FeedforwardSpec {
    /// The same nominal `model` on the six joints, the nominal servo of table 3.1 and the defaults:
    /// `ε_ff` = [`DEFAULT_FEEDFORWARD_SIGN_EPSILON_RAD_S`], [`DEFAULT_ADAPTATION`], feedback
    /// [`DEFAULT_FEEDBACK_GAINS`] without filter, unlimited output, clamping anti-windup, bumpless
    /// start.
    pub fn new(model: MotorModel) -> Self {
        FeedforwardSpec {
            models: [model; LEG_COUNT],
            servo: ServoParams::NOMINAL,
            sign_epsilon_rad_s: DEFAULT_FEEDFORWARD_SIGN_EPSILON_RAD_S,
            adaptation: DEFAULT_ADAPTATION,
            feedback: [DEFAULT_FEEDBACK_GAINS; LEG_COUNT],
            feedback_filter_s: DEFAULT_FEEDBACK_FILTER_S,
            limits: OutputLimits::UNLIMITED,
            anti_windup: AntiWindup::Clamping,
            start: StartMode::Bumpless,
        }
    }

    /// The same with the feedback gains `gains` on every joint.
    pub fn with_feedback(self, gains: PiGains) -> Self {
        FeedforwardSpec { feedback: [gains; LEG_COUNT], ..self }
    }

    /// The same without learning (`adaptation.bound_fraction = 0`).
    pub fn without_adaptation(self) -> Self {
        FeedforwardSpec { adaptation: AdaptationSpec { bound_fraction: 0.0, ..self.adaptation }, ..self }
    }

    /// The pure feedforward: no learning and no feedback.
    pub fn feedforward_only(self) -> Self {
        self.without_adaptation().with_feedback(PiGains { kp: 0.0, ki: 0.0 })
    }

    /// `Ok` when every field is valid.
    pub fn validate(&self) -> Result<(), FeedforwardSpecError> {
        for (joint, model) in self.models.iter().enumerate() {
            model.validate().map_err(|source| FeedforwardSpecError::Model { joint, source })?;
        }
        self.servo.validate().map_err(FeedforwardSpecError::Servo)?;
        let invalid =
            |field, value, requirement| Err(FeedforwardSpecError::InvalidValue { field, value, requirement });
        if self.servo.kp_v_per_rad <= 0.0 {
            return invalid("servo.kp", self.servo.kp_v_per_rad, "> 0 V/rad (the servo must be invertible)");
        }
        let epsilon = self.sign_epsilon_rad_s;
        if !(epsilon.is_finite() && epsilon > 0.0) {
            return invalid("sign_epsilon_rad_s", epsilon, "finite and > 0 rad/s (0.01–0.05 is typical)");
        }
        let AdaptationSpec { time_constant_s, bound_fraction, error_limit_v } = self.adaptation;
        if !(time_constant_s.is_finite() && time_constant_s > 0.0) {
            return invalid("adaptation.time_constant_s", time_constant_s, "finite and > 0 s");
        }
        if !(bound_fraction.is_finite() && bound_fraction >= 0.0) {
            return invalid("adaptation.bound_fraction", bound_fraction, "finite and >= 0 (0 = no learning)");
        }
        if !(error_limit_v.is_finite() && error_limit_v > 0.0) {
            return invalid("adaptation.error_limit_v", error_limit_v, "finite and > 0 V");
        }
        let filter_s = self.feedback_filter_s;
        if !(filter_s.is_finite() && filter_s >= 0.0) {
            return invalid("feedback_filter_s", filter_s, "finite and >= 0 s (0 = no filter)");
        }
        for (joint, gains) in self.feedback.iter().enumerate() {
            gains.validate(Some(joint)).map_err(FeedforwardSpecError::Feedback)?;
        }
        self.limits.validate().map_err(FeedforwardSpecError::Feedback)?;
        self.anti_windup.validate().map_err(FeedforwardSpecError::Feedback)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn validation_names_field_and_joint() {
        let mut pi = FilteredPiSpec::new([PiGains { kp: 1.0, ki: 1.0 }; LEG_COUNT]);
        assert!(pi.validate().is_ok());
        pi.gains[4].ki = -1.0;
        let err = pi.validate().unwrap_err();
        assert_eq!((err.code(), err.joint(), err.field()), ("negative", Some(4), ControlField::Ki));
        assert!(err.to_string().contains("joints[4].ki"), "{err}");
        pi.gains[4].ki = 1.0;
        pi.filter_time_constant_s[2] = f64::NAN;
        let err = pi.validate().unwrap_err();
        assert_eq!(
            (err.code(), err.joint(), err.field()),
            ("non_finite", Some(2), ControlField::FilterTimeConstant)
        );

        let mut pid = PidSpec::new(PidGains { kp: 1.0, ki: 0.0, kd: 0.0 });
        assert!(pid.validate().is_ok());
        pid.derivative_filter_s = -1e-3;
        assert_eq!(pid.validate().unwrap_err().field(), ControlField::DerivativeFilter);
        pid.derivative_filter_s = 0.0;
        pid.gains.kd = f64::INFINITY;
        assert_eq!(ControllerSpec::Pid(pid).validate().unwrap_err().field(), ControlField::Kd);
        assert!(ControllerSpec::OpenLoop.validate().is_ok());
    }
}
