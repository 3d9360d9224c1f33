//! Closed-loop and contract tests of the controllers against simple plants simulated here.

use proptest::prelude::*;

use super::*;
use crate::model::LEG_COUNT;

const DT_S: f64 = 1e-3;
const ZERO: [f64; LEG_COUNT] = [0.0; LEG_COUNT];

/// A servo modelled as a first-order lag with DC gain `gain`, exact ZOH at `DT_S`:
/// `θ_{k+1} = a θ_k + (1 − a) gain θ_setpoint,k`, `a = exp(−dt/T)`, rad.
struct LagServo {
    pole: f64,
    gain: f64,
    angle_rad: [f64; LEG_COUNT],
}

impl LagServo {
    fn new(time_constant_s: f64, gain: f64) -> Self {
        LagServo { pole: (-DT_S / time_constant_s).exp(), gain, angle_rad: ZERO }
    }

    fn step(&mut self, setpoint_rad: &[f64; LEG_COUNT]) {
        for (angle, setpoint) in self.angle_rad.iter_mut().zip(setpoint_rad) {
            *angle = self.pole * *angle + (1.0 - self.pole) * self.gain * setpoint;
        }
    }
}

/// Run the cascade `θ_setpoint = θ_ff + C(θ_ff, θ)` for `steps` ticks from rest with a constant
/// `θ_ff` of `target_rad`; returns the angle history of joint 0 and the final angles, rad.
fn run_step(
    controller: &mut impl JointController,
    servo: &mut LagServo,
    target_rad: &[f64; LEG_COUNT],
    steps: usize,
) -> (Vec<f64>, [f64; LEG_COUNT]) {
    controller.reset(&ZERO, &servo.angle_rad, &ZERO).unwrap();
    let mut history = Vec::with_capacity(steps);
    for _ in 0..steps {
        let correction = controller.update(DT_S, target_rad, &servo.angle_rad).unwrap();
        let setpoint: [f64; LEG_COUNT] = std::array::from_fn(|j| target_rad[j] + correction[j]);
        servo.step(&setpoint);
        history.push(servo.angle_rad[0]);
    }
    (history, servo.angle_rad)
}

fn pid(gains: PidGains) -> PidSpec {
    PidSpec::new(gains)
}

#[test]
fn pid_step_response_has_zero_steady_state_error_thanks_to_the_integral() {
    // A servo that reaches only 80 % of its setpoint: feedforward alone leaves 20 % of the step.
    let target = [0.1, -0.05, 0.02, 0.08, -0.1, 0.03];
    let mut servo = LagServo::new(0.05, 0.8);
    let mut controller = Pid::new(&pid(THESIS_PID_GAINS)).unwrap();
    let (_, angles) = run_step(&mut controller, &mut servo, &target, 3000);
    for (angle, target) in angles.iter().zip(&target) {
        assert!((angle - target).abs() < 1e-9, "PID steady-state error {:e} rad", angle - target);
    }

    // Without the integral the error stays at the analytic r (1 − g) / (1 + g Kp).
    let p_only = PidGains { ki: 0.0, ..THESIS_PID_GAINS };
    let mut servo = LagServo::new(0.05, 0.8);
    let (_, angles) = run_step(&mut Pid::new(&pid(p_only)).unwrap(), &mut servo, &target, 3000);
    for (angle, target) in angles.iter().zip(&target) {
        let expected = target * (1.0 - 0.8) / (1.0 + 0.8 * 12.0);
        assert!((target - angle - expected).abs() < 1e-9, "P-only error {:e} rad", target - angle);
        assert!((target - angle).abs() > 1e-4);
    }
}

/// Overshoot (max angle − target, rad) and the integrator history of joint 0 for a step that
/// saturates a ±0.05 rad correction, with the given anti-windup.
fn saturated_step(anti_windup: AntiWindup) -> (f64, Vec<(f64, f64, f64)>) {
    let target_rad = 0.04;
    let spec = PidSpec {
        limits: OutputLimits::symmetric(0.05, f64::INFINITY),
        anti_windup,
        ..pid(THESIS_PID_GAINS)
    };
    let mut controller = Pid::new(&spec).unwrap();
    // The servo reaches half its setpoint: the correction must settle at +0.04 rad (within limits).
    let mut servo = LagServo::new(0.05, 0.5);
    controller.reset(&ZERO, &ZERO, &ZERO).unwrap();
    let mut peak = f64::NEG_INFINITY;
    let mut trace = Vec::new();
    for _ in 0..4000 {
        let error = target_rad - servo.angle_rad[0];
        let correction = controller.update(DT_S, &[target_rad; LEG_COUNT], &servo.angle_rad).unwrap();
        trace.push((error, correction[0], controller.integral_rad()[0]));
        servo.step(&correction.map(|c| target_rad + c));
        peak = peak.max(servo.angle_rad[0]);
    }
    assert!((servo.angle_rad[0] - target_rad).abs() < 1e-6, "{anti_windup:?} did not settle");
    (peak - target_rad, trace)
}

#[test]
fn anti_windup_stops_the_integrator_and_bounds_the_overshoot() {
    let (windup, _) = saturated_step(AntiWindup::None);
    let (clamping, trace) = saturated_step(AntiWindup::Clamping);
    let (back, _) = saturated_step(AntiWindup::BackCalculation { tracking_time_s: 0.01 });
    // While saturated high with a positive error, the clamped integrator does not move.
    let saturated: Vec<_> = trace.windows(2).filter(|w| w[1].1 == 0.05 && w[1].0 > 0.0).collect();
    assert!(saturated.len() > 50, "the test must saturate ({} steps)", saturated.len());
    assert!(saturated.iter().all(|w| w[1].2 == w[0].2));
    // Figures: windup 11.5 % of the step (4.6 mrad), clamping and back-calculation none.
    assert!(windup > 0.1 * 0.04, "windup overshoot {windup:e} rad");
    assert!(clamping < 0.01 * 0.04, "clamping overshoot {clamping:e} rad");
    assert!(back < 0.01 * 0.04, "back-calculation overshoot {back:e} rad");
    assert!(windup > 20.0 * clamping.max(back).max(1e-6));
}

#[test]
fn derivative_filter_attenuates_a_noise_step() {
    let height_rad = 1e-3;
    let derivative_only = PidGains { kp: 0.0, ki: 0.0, kd: 0.2 };
    let response = |tau_s: f64| {
        let spec = PidSpec { derivative_filter_s: tau_s, ..pid(derivative_only) };
        let mut controller = Pid::new(&spec).unwrap();
        controller.reset(&ZERO, &ZERO, &ZERO).unwrap();
        let mut measurement = ZERO;
        measurement[2] = height_rad;
        (0..2000).map(|_| controller.update(DT_S, &ZERO, &measurement).unwrap()[2]).collect::<Vec<_>>()
    };
    let raw = response(0.0);
    let filtered = response(DEFAULT_DERIVATIVE_FILTER_S);
    let peak = |v: &[f64]| v.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
    // Unfiltered: one sample of Kd h / dt; filtered: (1 − exp(−dt/τ)) of it.
    assert!((peak(&raw) - 0.2 * height_rad / DT_S).abs() < 1e-12);
    let attenuation = 1.0 - (-DT_S / DEFAULT_DERIVATIVE_FILTER_S).exp();
    assert!((peak(&filtered) - attenuation * peak(&raw)).abs() < 1e-12);
    assert!(peak(&filtered) < 0.1 * peak(&raw));
    // Both carry the same impulse Kd h: the filter spreads the kick, it does not lose it.
    let area = |v: &[f64]| v.iter().sum::<f64>() * DT_S;
    assert!((area(&raw) + 0.2 * height_rad).abs() < 1e-12);
    assert!((area(&filtered) + 0.2 * height_rad).abs() < 1e-9);
}

#[test]
fn rate_limit_is_respected_exactly_with_a_variable_step() {
    let rate_rad_s = 0.5;
    let spec =
        PidSpec { limits: OutputLimits::symmetric(f64::INFINITY, rate_rad_s), ..pid(THESIS_PID_GAINS) };
    let mut controller = Pid::new(&spec).unwrap();
    controller.reset(&ZERO, &ZERO, &ZERO).unwrap();
    let mut previous = ZERO;
    let mut seed = 12345_u64;
    let mut limited_steps = 0;
    for _ in 0..500 {
        seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        let dt_s = 5e-4 + 1e-3 * ((seed >> 11) as f64 / (1u64 << 53) as f64);
        let output = controller.update(dt_s, &[0.1; LEG_COUNT], &ZERO).unwrap();
        for (now, before) in output.iter().zip(&previous) {
            let step = (now - before).abs();
            assert!(step <= rate_rad_s * dt_s + 1e-16, "step {step:e} > {:e}", rate_rad_s * dt_s);
            if (step - rate_rad_s * dt_s).abs() < 1e-16 {
                limited_steps += 1;
            }
        }
        previous = output;
    }
    assert!(limited_steps >= 6 * 100, "the rate limit must be active ({limited_steps})");
}

#[test]
fn bumpless_start_has_no_derivative_kick_and_continues_the_prior_output() {
    let setpoint = [0.1; LEG_COUNT];
    let measurement = [0.02; LEG_COUNT];
    let e0 = 0.1 - 0.02;
    let mut controller = Pid::new(&pid(THESIS_PID_GAINS)).unwrap();
    controller.reset(&setpoint, &measurement, &ZERO).unwrap();
    let first = controller.update(DT_S, &setpoint, &measurement).unwrap();
    assert!(first.iter().all(|u| u.abs() < 1e-15), "{first:?}");
    let second = controller.update(DT_S, &setpoint, &measurement).unwrap();
    assert!(second.iter().all(|u| (u - 100.0 * e0 * DT_S).abs() < 1e-15), "{second:?}");

    // Bumpless transfer from another controller's output.
    let prior = [0.03, -0.01, 0.0, 0.2, -0.2, 0.005];
    controller.reset(&setpoint, &measurement, &prior).unwrap();
    let first = controller.update(DT_S, &setpoint, &measurement).unwrap();
    assert!(first.iter().zip(&prior).all(|(u, p)| (u - p).abs() < 1e-15), "{first:?}");

    // Cold start: the first output is Kp e0, with no derivative kick (a kick would add
    // Kd (1 − exp(−dt/τ_d)) e0 / dt = 1.5 rad).
    let spec = PidSpec { start: StartMode::Cold, ..pid(THESIS_PID_GAINS) };
    let mut cold = Pid::new(&spec).unwrap();
    cold.reset(&setpoint, &measurement, &prior).unwrap();
    let first = cold.update(DT_S, &setpoint, &measurement).unwrap();
    assert!(first.iter().all(|u| (u - 12.0 * e0).abs() < 1e-14), "{first:?}");
}

#[test]
fn pi_measurement_filter_is_the_exact_discrete_first_order_response() {
    // Proportional only, so the output is −Kp times the filtered measurement.
    let mut spec = FilteredPiSpec::new(THESIS_PI_GAINS.map(|g| PiGains { ki: 0.0, ..g }));
    spec.filter_time_constant_s = std::array::from_fn(|j| 0.01 * (j + 1) as f64);
    let mut controller = FilteredPi::new(&spec).unwrap();
    controller.reset(&ZERO, &ZERO, &ZERO).unwrap();
    let height_rad = 0.01;
    let mut worst = 0.0_f64;
    for n in 1..=300 {
        let output = controller.update(DT_S, &ZERO, &[height_rad; LEG_COUNT]).unwrap();
        for j in 0..LEG_COUNT {
            let tau_s = spec.filter_time_constant_s[j];
            let exact = -THESIS_PI_GAINS[j].kp * height_rad * (1.0 - (-(n as f64) * DT_S / tau_s).exp());
            worst = worst.max((output[j] - exact).abs());
        }
    }
    assert!(worst < 1e-15, "worst deviation {worst:e} rad");
}

#[test]
fn pi_gains_are_per_joint() {
    let mut controller = Controller::from_preset("thesis-pi").unwrap();
    controller.reset(&[0.01; LEG_COUNT], &ZERO, &ZERO).unwrap();
    for _ in 0..1000 {
        controller.update(DT_S, &[0.01; LEG_COUNT], &ZERO).unwrap();
    }
    let Controller::FilteredPi(pi) = &controller else { panic!("thesis-pi is not a filtered PI") };
    let integral = pi.integral_rad();
    // Bumpless start: I_0 = −Kp e0, then 1000 steps of Ki e dt.
    for (j, i) in integral.iter().enumerate() {
        let expected = -THESIS_PI_GAINS[j].kp * 0.01 + THESIS_PI_GAINS[j].ki * 0.01;
        assert!((i - expected).abs() < 1e-12, "joint {j}: {i} vs {expected}");
    }
}

/// Peak |θ_ff − θ| (rad) over the last period of a 1 rad/s sine of amplitude 0.1 rad, tracked by a
/// lag servo (T = 0.05 s) under the controller.
fn sine_tracking_error(controller: &mut impl JointController) -> f64 {
    let mut servo = LagServo::new(0.05, 1.0);
    controller.reset(&ZERO, &ZERO, &ZERO).unwrap();
    let steps = 20_000;
    let mut peak = 0.0_f64;
    for k in 0..steps {
        let target = 0.1 * (k as f64 * DT_S).sin();
        let correction = controller.update(DT_S, &[target; LEG_COUNT], &servo.angle_rad).unwrap();
        servo.step(&correction.map(|c| target + c));
        if k as f64 * DT_S > 20.0 - std::f64::consts::TAU {
            peak = peak.max((0.1 * ((k + 1) as f64 * DT_S).sin() - servo.angle_rad[0]).abs());
        }
    }
    peak
}

#[test]
fn filtering_the_measurement_alone_adds_a_phantom_tracking_error() {
    let open = sine_tracking_error(&mut OpenLoop);
    let mut spec = FilteredPiSpec::new(THESIS_PI_GAINS);
    spec.filter_time_constant_s = [0.1; LEG_COUNT];
    let on_measurement = sine_tracking_error(&mut FilteredPi::new(&spec).unwrap());
    spec.filter_target = FilterTarget::Error;
    let on_error = sine_tracking_error(&mut FilteredPi::new(&spec).unwrap());
    spec.filter_time_constant_s = [DEFAULT_MEASUREMENT_FILTER_S; LEG_COUNT];
    spec.filter_target = FilterTarget::Measurement;
    let default = sine_tracking_error(&mut FilteredPi::new(&spec).unwrap());
    // Open loop lags by ≈ ω T = 5 % of the amplitude. The PI cuts that by |1 + C(j)| ≈ 4.8 when
    // the error is filtered; filtering the moving measurement alone adds ≈ ω τ of it instead.
    assert!((open - 0.005).abs() < 0.0005, "open loop {open:e} rad");
    assert!(on_error < 0.3 * open, "filter on the error {on_error:e} rad");
    assert!(on_measurement > open, "filter on the measurement {on_measurement:e} rad");
    assert!(default < 0.5 * open, "default filter on the measurement {default:e} rad");
}

#[test]
fn non_finite_inputs_and_bad_steps_fault_and_leave_the_state_unchanged() {
    let mut controller = Controller::from_preset("thesis-pi").unwrap();
    controller.reset(&[0.01; LEG_COUNT], &ZERO, &ZERO).unwrap();
    for _ in 0..10 {
        controller.update(DT_S, &[0.01; LEG_COUNT], &[0.002; LEG_COUNT]).unwrap();
    }
    let before = controller.clone();
    let mut nan = [0.01; LEG_COUNT];
    nan[3] = f64::NAN;
    let mut inf = ZERO;
    inf[1] = f64::NEG_INFINITY;
    let faults = [
        controller.update(DT_S, &nan, &ZERO).unwrap_err(),
        controller.update(DT_S, &ZERO, &inf).unwrap_err(),
        controller.update(0.0, &ZERO, &ZERO).unwrap_err(),
        controller.update(-DT_S, &ZERO, &ZERO).unwrap_err(),
        controller.update(f64::NAN, &ZERO, &ZERO).unwrap_err(),
        controller.update(f64::INFINITY, &ZERO, &ZERO).unwrap_err(),
        controller.reset(&ZERO, &ZERO, &inf).unwrap_err(),
    ];
    let codes = faults.map(|f| (f.code(), f.joint()));
    assert_eq!(codes[0], ("non_finite_input", Some(3)));
    assert_eq!(codes[1], ("non_finite_input", Some(1)));
    assert!(codes[2..6].iter().all(|c| *c == ("invalid_time_step", None)), "{codes:?}");
    assert_eq!(codes[6], ("non_finite_input", Some(1)));
    assert!(matches!(faults[0], ControlFault::NonFiniteInput { signal: Signal::Setpoint, .. }));
    assert!(matches!(faults[6], ControlFault::NonFiniteInput { signal: Signal::PriorOutput, .. }));
    assert_eq!(controller, before);

    // An output that would overflow is refused too, and the state kept.
    let huge = PidGains { kp: 1e300, ki: 0.0, kd: 0.0 };
    let mut pid = Pid::new(&PidSpec::new(huge)).unwrap();
    let kept = pid.clone();
    let fault = pid.update(DT_S, &[1e10; LEG_COUNT], &ZERO).unwrap_err();
    assert_eq!((fault.code(), fault.joint()), ("non_finite_output", Some(0)));
    assert_eq!(pid, kept);
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    /// Whatever the inputs and steps, the output is finite, within its limits and its rate.
    #[test]
    fn output_respects_limits(
        seed in any::<u64>(),
        back in any::<bool>(),
        ga in any::<bool>(),
    ) {
        let (limit_rad, rate_rad_s) = (0.2, 5.0);
        let anti_windup =
            if back { AntiWindup::BackCalculation { tracking_time_s: 0.05 } } else { AntiWindup::Clamping };
        let gains = if ga { THESIS_GA_PID_GAINS } else { THESIS_PID_GAINS };
        let limits = OutputLimits::symmetric(limit_rad, rate_rad_s);
        let spec = PidSpec { limits, anti_windup, ..PidSpec::new(gains) };
        let mut controller = Pid::new(&spec).unwrap();
        let mut state = seed;
        let mut uniform = move || {
            state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        controller.reset(&ZERO, &ZERO, &ZERO).unwrap();
        let mut previous = ZERO;
        for _ in 0..300 {
            let dt_s = 1e-4 + 1e-2 * uniform();
            let setpoint: [f64; LEG_COUNT] = std::array::from_fn(|_| 2.0 * uniform() - 1.0);
            let measurement: [f64; LEG_COUNT] = std::array::from_fn(|_| 2.0 * uniform() - 1.0);
            let output = controller.update(dt_s, &setpoint, &measurement).unwrap();
            for (now, before) in output.iter().zip(&previous) {
                prop_assert!(now.is_finite() && now.abs() <= limit_rad);
                prop_assert!((now - before).abs() <= rate_rad_s * dt_s * (1.0 + 1e-12));
            }
            previous = output;
        }
    }
}
