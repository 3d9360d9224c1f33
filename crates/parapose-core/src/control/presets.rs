//! The built-in controllers by name: open loop and the thesis's three tuned controllers.
//!
//! The thesis presets keep its gains and add nothing it did not have: no output or rate limit
//! (so the anti-windup never acts), bumpless start. Their filter time constants are Parapose
//! defaults, as the thesis gives none.

use crate::model::LEG_COUNT;

use super::spec::{ControllerSpec, FeedforwardSpec, FilteredPiSpec, PiGains, PidGains, PidSpec};
use crate::actuator::MotorModel;

/// Table 4.1, "PID tuned by trial and error": `Kp = 12`, `Ki = 100` 1/s, `Kd = 0.2` s.
pub const THESIS_PID_GAINS: PidGains = PidGains { kp: 12.0, ki: 100.0, kd: 0.2 };

/// Table 4.4, "PID tuned by GA" (printed in the column order Kp, Kd, Ki): `Kp = 7.627`,
/// `Ki = 7.692` 1/s, `Kd = 2.561` s.
pub const THESIS_GA_PID_GAINS: PidGains = PidGains { kp: 7.627, ki: 7.692, kd: 2.561 };

/// Table 5.6, "PI tuned by trial and error", actuators one to six: `Kp` (rad/rad), `Ki` (1/s).
pub const THESIS_PI_GAINS: [PiGains; LEG_COUNT] = [
    PiGains { kp: 0.8, ki: 3.75 },
    PiGains { kp: 0.9, ki: 3.75 },
    PiGains { kp: 1.0, ki: 3.75 },
    PiGains { kp: 0.9, ki: 3.8 },
    PiGains { kp: 1.1, ki: 3.9 },
    PiGains { kp: 1.0, ki: 3.75 },
];

/// The names [`controller_preset`] knows.
pub const CONTROLLER_PRESET_NAMES: [&str; 4] = ["open-loop", "thesis-pid", "thesis-ga-pid", "thesis-pi"];

/// The configuration of a preset, `None` when the name is unknown:
/// - `open-loop`: `C = 0`;
/// - `thesis-pid`: [`THESIS_PID_GAINS`], derivative filter
///   [`DEFAULT_DERIVATIVE_FILTER_S`](super::DEFAULT_DERIVATIVE_FILTER_S);
/// - `thesis-ga-pid`: [`THESIS_GA_PID_GAINS`], same filter;
/// - `thesis-pi`: [`THESIS_PI_GAINS`], low-pass filter on the measurement with
///   [`DEFAULT_MEASUREMENT_FILTER_S`](super::DEFAULT_MEASUREMENT_FILTER_S).
pub fn controller_preset(name: &str) -> Option<ControllerSpec> {
    match name {
        "open-loop" => Some(ControllerSpec::OpenLoop),
        "thesis-pid" => Some(ControllerSpec::Pid(PidSpec::new(THESIS_PID_GAINS))),
        "thesis-ga-pid" => Some(ControllerSpec::Pid(PidSpec::new(THESIS_GA_PID_GAINS))),
        "thesis-pi" => Some(ControllerSpec::FilteredPi(FilteredPiSpec::new(THESIS_PI_GAINS))),
        _ => None,
    }
}

/// The presets that need the actuators' model ([`model_based_preset`]).
pub const MODEL_BASED_PRESET_NAMES: [&str; 2] = ["parapose-ff", "parapose-cascade"];

/// The configuration of a preset built on actuator models, `None` when the name is unknown:
/// - `parapose-ff`: [`FeedforwardSpec`] over `models` — the nominal (or identified) models of the
///   six actuators, never the plant's hidden ones — with its default PI feedback and adaptation;
/// - `parapose-cascade`: the same joint controller, run by the simulator (and the runtime) with
///   the pose estimator of
///   [`preset_estimator`](crate::estimator::preset_estimator): it closes on the actuator angles and steers them
///   to `IK(setpoint − b̂)`.
pub fn model_based_preset(name: &str, models: [MotorModel; LEG_COUNT]) -> Option<ControllerSpec> {
    match name {
        "parapose-ff" | "parapose-cascade" => {
            let mut spec = FeedforwardSpec::new(models[0]);
            spec.models = models;
            Some(ControllerSpec::Feedforward(spec))
        }
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::{
        AntiWindup, FilterTarget, OutputLimits, StartMode, DEFAULT_DERIVATIVE_FILTER_S,
        DEFAULT_MEASUREMENT_FILTER_S,
    };

    fn pid(name: &str) -> PidSpec {
        match controller_preset(name) {
            Some(ControllerSpec::Pid(spec)) => spec,
            other => panic!("{name}: {other:?}"),
        }
    }

    #[test]
    fn thesis_pid_has_table_4_1() {
        let spec = pid("thesis-pid");
        assert_eq!((spec.gains.kp, spec.gains.ki, spec.gains.kd), (12.0, 100.0, 0.2));
        assert_eq!(spec.derivative_filter_s, DEFAULT_DERIVATIVE_FILTER_S);
        assert_eq!(spec.limits, OutputLimits::UNLIMITED);
        assert_eq!((spec.anti_windup, spec.start), (AntiWindup::Clamping, StartMode::Bumpless));
    }

    #[test]
    fn thesis_ga_pid_has_table_4_4_in_the_right_columns() {
        // Table 4.4 prints "Kp Kd Ki / 7.627 2.561 7.692".
        let spec = pid("thesis-ga-pid");
        assert_eq!((spec.gains.kp, spec.gains.ki, spec.gains.kd), (7.627, 7.692, 2.561));
    }

    #[test]
    fn thesis_pi_has_table_5_6() {
        let Some(ControllerSpec::FilteredPi(spec)) = controller_preset("thesis-pi") else {
            panic!("thesis-pi is not a filtered PI");
        };
        let kp: Vec<f64> = spec.gains.iter().map(|g| g.kp).collect();
        let ki: Vec<f64> = spec.gains.iter().map(|g| g.ki).collect();
        assert_eq!(kp, [0.8, 0.9, 1.0, 0.9, 1.1, 1.0]);
        assert_eq!(ki, [3.75, 3.75, 3.75, 3.8, 3.9, 3.75]);
        assert_eq!(spec.filter_time_constant_s, [DEFAULT_MEASUREMENT_FILTER_S; LEG_COUNT]);
        assert_eq!(spec.filter_target, FilterTarget::Measurement);
        assert_eq!(spec.limits, OutputLimits::UNLIMITED);
    }

    #[test]
    fn names_are_listed_and_unknown_names_refused() {
        assert_eq!(controller_preset("open-loop"), Some(ControllerSpec::OpenLoop));
        for name in CONTROLLER_PRESET_NAMES {
            let spec = controller_preset(name).unwrap();
            assert!(spec.validate().is_ok(), "{name}");
        }
        assert_eq!(controller_preset("thesis"), None);
        assert_eq!(controller_preset("Thesis-PID"), None);
    }

    #[test]
    fn parapose_ff_is_built_on_the_given_models_and_refuses_invalid_ones() {
        use crate::control::{Controller, ControllerSpecError};
        // `validate` maps the feedforward's own errors into `ControllerSpecError`.
        let models = MotorModel::nominal_nonlinear().spread_six(0.03, 5).unwrap();
        let Some(ControllerSpec::Feedforward(spec)) = model_based_preset("parapose-ff", models) else {
            panic!("parapose-ff is a feedforward preset");
        };
        assert_eq!(spec.models, models);
        assert!(Controller::new(&ControllerSpec::Feedforward(spec)).is_ok());
        assert_eq!(model_based_preset("thesis-pid", models), None);
        let mut bad = spec;
        bad.sign_epsilon_rad_s = -1.0;
        let error = ControllerSpec::Feedforward(bad).validate().unwrap_err();
        assert!(
            matches!(error, ControllerSpecError::Feedforward { setting: "sign_epsilon_rad_s", .. }),
            "{error}"
        );
        let mut bad = spec;
        bad.feedback[2].kp = -1.0;
        let error = ControllerSpec::Feedforward(bad).validate().unwrap_err();
        assert_eq!((error.code(), error.joint()), ("negative", Some(2)));
    }
}
