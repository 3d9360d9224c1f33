//! Saturation of a controller's output: magnitude and rate limits ([`OutputLimits`]) and what the
//! integrator does while the output is saturated ([`AntiWindup`]).

use super::error::{ControlField, ControllerSpecError};

/// Limits on the correction `C` of each joint. Default: unlimited, as the thesis's controllers
/// (bounding the commanded joint angles is the safety supervisor's job, docs/design.md §9).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OutputLimits {
    /// Lower bound of the correction, rad (`<= 0`, may be `-inf`).
    pub min_rad: f64,
    /// Upper bound of the correction, rad (`>= 0`, may be `+inf`).
    pub max_rad: f64,
    /// Bound on `|C_k − C_{k−1}| / dt`, rad/s (`> 0`, may be `+inf`): each update moves the output
    /// by at most `max_rate_rad_s · dt_s`.
    pub max_rate_rad_s: f64,
}

impl OutputLimits {
    /// No magnitude and no rate limit.
    pub const UNLIMITED: OutputLimits =
        OutputLimits { min_rad: f64::NEG_INFINITY, max_rad: f64::INFINITY, max_rate_rad_s: f64::INFINITY };

    /// `|C| <= limit_rad` (rad) and `|dC/dt| <= max_rate_rad_s` (rad/s).
    pub fn symmetric(limit_rad: f64, max_rate_rad_s: f64) -> Self {
        OutputLimits { min_rad: -limit_rad, max_rad: limit_rad, max_rate_rad_s }
    }

    /// `Ok` when `min <= 0 <= max`, `min < max`, neither NaN, and the rate is `> 0` (not NaN).
    pub fn validate(&self) -> Result<(), ControllerSpecError> {
        let OutputLimits { min_rad, max_rad, max_rate_rad_s } = *self;
        if min_rad.is_nan() || max_rad.is_nan() || !(min_rad <= 0.0 && 0.0 <= max_rad && min_rad < max_rad) {
            return Err(ControllerSpecError::InvalidOutputLimits { min_rad, max_rad });
        }
        if max_rate_rad_s.is_nan() {
            return Err(ControllerSpecError::NonFinite {
                joint: None,
                field: ControlField::MaxRate,
                value: max_rate_rad_s,
            });
        }
        if max_rate_rad_s <= 0.0 {
            return Err(ControllerSpecError::NonPositive {
                field: ControlField::MaxRate,
                value: max_rate_rad_s,
            });
        }
        Ok(())
    }

    /// `value` (rad) within `[min_rad, max_rad]`.
    pub(crate) fn clamp_magnitude(&self, value_rad: f64) -> f64 {
        clamp(value_rad, self.min_rad, self.max_rad)
    }

    /// The output after `dt_s` (s) that is closest to `raw_rad` (rad) within the magnitude limits and
    /// within `max_rate_rad_s · dt_s` of `previous_rad` (rad, itself within the magnitude limits).
    pub(crate) fn apply(&self, dt_s: f64, previous_rad: f64, raw_rad: f64) -> f64 {
        let bounded = self.clamp_magnitude(raw_rad);
        let step_rad = self.max_rate_rad_s * dt_s;
        clamp(bounded, previous_rad - step_rad, previous_rad + step_rad)
    }
}

impl Default for OutputLimits {
    fn default() -> Self {
        OutputLimits::UNLIMITED
    }
}

/// `value` within `[low, high]` (`low <= high`); never panics, NaN stays NaN.
fn clamp(value: f64, low: f64, high: f64) -> f64 {
    if value < low {
        low
    } else if value > high {
        high
    } else {
        value
    }
}

/// What the integrator does while the output is saturated (by the magnitude or the rate limit).
/// Without limits (the default) it never acts and all three behave alike.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub enum AntiWindup {
    /// The integrator always integrates (windup); for comparison only.
    None,
    /// Conditional integration (clamping): a step's integral increment is skipped when the output
    /// is saturated and the increment has the sign that pushes further into saturation. No
    /// parameter to tune; the default.
    #[default]
    Clamping,
    /// Back-calculation (Åström): the integrator also receives `(C_applied − C_unsaturated) / T_t`,
    /// discretised with the exact gain `1 − exp(−dt/T_t)` per step (≈ `dt/T_t`), so it never
    /// overshoots its correction whatever `dt`. A common choice is `T_t = sqrt(T_i T_d)` for a PID
    /// and `T_t = T_i = Kp/Ki` for a PI.
    BackCalculation {
        /// Tracking time constant `T_t`, s (finite, `> 0`).
        tracking_time_s: f64,
    },
}

impl AntiWindup {
    /// `Ok` unless the back-calculation tracking time is not finite and `> 0`.
    pub fn validate(&self) -> Result<(), ControllerSpecError> {
        match *self {
            AntiWindup::None | AntiWindup::Clamping => Ok(()),
            AntiWindup::BackCalculation { tracking_time_s } if !tracking_time_s.is_finite() => {
                Err(ControllerSpecError::NonFinite {
                    joint: None,
                    field: ControlField::TrackingTime,
                    value: tracking_time_s,
                })
            }
            AntiWindup::BackCalculation { tracking_time_s } if tracking_time_s <= 0.0 => {
                Err(ControllerSpecError::NonPositive {
                    field: ControlField::TrackingTime,
                    value: tracking_time_s,
                })
            }
            AntiWindup::BackCalculation { .. } => Ok(()),
        }
    }

    /// The integrator after one step of `dt_s` (s): `integral_rad` (rad) plus the increment
    /// `increment_rad` (rad, `Ki e dt`), given the unsaturated and applied outputs, rad.
    pub(crate) fn integrate(
        &self,
        dt_s: f64,
        integral_rad: f64,
        increment_rad: f64,
        unsaturated_rad: f64,
        applied_rad: f64,
    ) -> f64 {
        let excess_rad = unsaturated_rad - applied_rad;
        match *self {
            AntiWindup::None => integral_rad + increment_rad,
            AntiWindup::Clamping if excess_rad * increment_rad > 0.0 => integral_rad,
            AntiWindup::Clamping => integral_rad + increment_rad,
            AntiWindup::BackCalculation { tracking_time_s } => {
                if excess_rad == 0.0 {
                    return integral_rad + increment_rad;
                }
                let gain = -(-dt_s / tracking_time_s).exp_m1();
                integral_rad + increment_rad - gain * excess_rad
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rate_limit_bounds_each_step() {
        let limits = OutputLimits::symmetric(1.0, 2.0);
        assert_eq!(limits.apply(1e-3, 0.0, 5.0), 2e-3);
        assert_eq!(limits.apply(1e-3, 0.0, -5.0), -2e-3);
        assert_eq!(limits.apply(1e-3, 0.999, 5.0), 1.0);
        assert_eq!(limits.apply(1e-3, 0.5, 0.5005), 0.5005);
    }

    #[test]
    fn unlimited_passes_through() {
        let limits = OutputLimits::UNLIMITED;
        assert_eq!(limits.apply(1e-3, 0.0, 1e9), 1e9);
        assert_eq!(limits.apply(1e-3, 3.0, -1e9), -1e9);
        assert!(limits.validate().is_ok());
    }

    #[test]
    fn refuses_bad_limits() {
        let code = |l: OutputLimits| l.validate().unwrap_err().code();
        assert_eq!(code(OutputLimits { min_rad: 0.1, ..OutputLimits::UNLIMITED }), "invalid_output_limits");
        assert_eq!(code(OutputLimits { max_rad: -0.1, ..OutputLimits::UNLIMITED }), "invalid_output_limits");
        assert_eq!(code(OutputLimits::symmetric(0.0, 1.0)), "invalid_output_limits");
        assert_eq!(
            code(OutputLimits { min_rad: f64::NAN, ..OutputLimits::UNLIMITED }),
            "invalid_output_limits"
        );
        assert_eq!(code(OutputLimits::symmetric(1.0, 0.0)), "non_positive");
        assert_eq!(code(OutputLimits::symmetric(1.0, f64::NAN)), "non_finite");
        let back = |t: f64| AntiWindup::BackCalculation { tracking_time_s: t }.validate().unwrap_err().code();
        assert_eq!(back(0.0), "non_positive");
        assert_eq!(back(f64::INFINITY), "non_finite");
    }

    #[test]
    fn clamping_skips_only_the_increment_that_pushes_into_saturation() {
        let aw = AntiWindup::Clamping;
        assert_eq!(aw.integrate(1e-3, 0.5, 0.01, 2.0, 1.0), 0.5);
        assert_eq!(aw.integrate(1e-3, 0.5, -0.01, 2.0, 1.0), 0.49);
        assert_eq!(aw.integrate(1e-3, 0.5, 0.01, 0.7, 0.7), 0.51);
    }

    #[test]
    fn back_calculation_removes_the_exact_fraction_of_the_excess() {
        let aw = AntiWindup::BackCalculation { tracking_time_s: 0.01 };
        let next = aw.integrate(1e-3, 0.5, 0.0, 2.0, 1.0);
        let expected = 0.5 - (1.0 - (-0.1_f64).exp());
        assert!((next - expected).abs() < 1e-15);
    }
}
