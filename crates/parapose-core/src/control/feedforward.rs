//! `parapose-ff`: model-based feedforward of the nominal actuator, with an on-line correction of
//! its velocity and acceleration terms, plus a PI per joint — a controller of Parapose's design
//! (docs/design.md §5, "model-based feedforward of the servo dynamics"), not one of the thesis's.
//!
//! **Idea (flatness-based inversion of the nominal actuator).** Without a controller the servo
//! tracks `θ_set = θ_ff` with the lag of its PD loop (65–92 mrad on a 0.3 rad, 2 rad/s sine; several
//! mm on the thesis trajectories). The actuator can be inverted: for the desired joint trajectory
//! `θ_d(t)` (the setpoints `θ_ff`) the nominal motor needs the voltage `V_d(θ_d', θ_d'', θ_d''')`
//! (the angle is a flat output of both motor models), and the servo outputs `V_d` when its error
//! `θ_set − θ` is `e_ff`, the solution of its discrete PD law for that voltage. So the correction
//! `e_ff` makes the nominal actuator follow `θ_ff` with no lag. What the nominal model gets wrong
//! is removed by an adaptive correction of the feedforward voltage (periodic errors) and a PI on
//! `θ_ff − θ_measured` (offsets, disturbances). Per joint, at update `k` with step `dt`:
//!
//! 1. `θ_d', θ_d'', θ_d'''` at `t_k + dt/2` (the middle of the period over which the servo holds
//!    the voltage) from the cubic through the last four setpoints: exact for cubics, no lag
//!    (`setpoint_derivatives.rs`);
//! 2. `V_d = clamp(flat_voltage(model, θ_d', θ_d'', θ_d''') + ĉ_ω θ_d' + ĉ_α θ_d'', ±V_max)`:
//!    the nominal motor model (linear, or nonlinear with the friction's `sgn` smoothed by
//!    [`FeedforwardSpec::sign_epsilon_rad_s`]) plus the learnt correction, `V_max` the servo's
//!    saturation (`servo_inverse.rs`, `adaptive_correction.rs`);
//! 3. `e_ff,k` from the exact discrete inverse of the servo, derivative filter included:
//!    `e_ff,k = (V_d − Kd a d_{k−1} + Kd c e_ff,k−1) / (Kp + Kd c)`, `a = exp(−dt/τ)`,
//!    `c = (1 − a)/dt`; stable (its pole is the servo's zero, 0.9911 at 1 kHz) and bounded by
//!    `V_max / Kp` (`servo_inverse.rs`);
//! 4. `C_fb,k`: the PI of [`FeedforwardSpec::feedback`] on `e_k = θ_ff,k − θ_m,k` (optionally
//!    low-pass filtered), with the output limits, anti-windup and start mode of the thesis
//!    controllers (the law of [`FilteredPi`](super::FilteredPi) filtering the error);
//! 5. output `C_k = e_ff,k + C_fb,k`, rad;
//! 6. learning (unless `V_d` saturated): `ĉ` follows the servo's voltage beyond the feedforward,
//!    `Kp (C_fb,k + e_k)`, high-passed, by a normalised gradient with time constant `T_a`
//!    ([`AdaptationSpec`](super::AdaptationSpec); `adaptive_correction.rs` has the law and its convergence conditions).
//!
//! The servo is linear below saturation, so its voltage is exactly `V_d` plus its response to the
//! tracking error and `C_fb`: the feedforward does not change the feedback loop, whose stability
//! is that of the PI around the servoed joint (as for the thesis PI), and the learning, slower
//! than both, only reshapes `V_d`.
//!
//! **Figures** (the tests below; 1 kHz, ideal sensors, six actuators, `max |θ_d − θ|` over
//! 7.5–10 s of `θ_d = 0.3 sin(2t)` rad). Servo alone: 65.4 mrad (linear), 92.1 mrad (nonlinear).
//! Pure feedforward with the exact nominal model: 5.4 µrad and 0.21 mrad (12 000× and 430×; the
//! nonlinear residual is the smoothed friction at the reversals: 0.09 mrad with `ε_ff` = 0.01,
//! 0.35 with 0.03). The default controller on actuators 3 % off (seed 42): 0.027 mrad and
//! 0.42 mrad (2 400× and 220×; the feedforward alone leaves 3.2 and 5.7 mrad; seeds 7, 1234, 1, 99
//! give 0.025–0.028 and 0.34–0.83 mrad). Through the thesis robot (ideal pose feedback, plant
//! geometry = model), 3 % spread, seed 42: `thesis-nonlinear` 0.005 / 0.007 / 0.006 mm and
//! 0.07 / 0.05 / 0.02 mrad (servo alone 5.2 / 5.0 / 0.4 mm, 6.1 / 6.9 / 14.5 mrad); over seeds
//! 7, 1234, 1, 99 up to 0.017 mm and 0.12 mrad (seed 99, β). `thesis-linear` 0.0007 / 0.0002 /
//! 0.0004 mm (servo alone 1.4 / 1.6 / 0.13 mm).
//!
//! **Defaults and why.** `ε_ff` = 0.02 rad/s ([`DEFAULT_FEEDFORWARD_SIGN_EPSILON_RAD_S`](super::DEFAULT_FEEDFORWARD_SIGN_EPSILON_RAD_S)): a
//! smaller one inverts the nominal friction more sharply (the exact-model residual above) but
//! asks at every reversal for a voltage pulse of about `(K2 + K3) α / (K5 K6 ε_ff)` lasting about
//! `2 ε_ff / α` (0.32 V over 30 ms here; 6.4 V over 2 ms at the plant's 1 mrad/s), whose timing a
//! real joint would not match; with 3 % spread the spread, not `ε_ff`, dominates (0.32–0.75 mrad at
//! 0.01, 0.34–0.83 at 0.02, 0.48–0.95 at 0.03 over five seeds). PI `Kp = 0.5`, `Ki = 5` 1/s
//! ([`DEFAULT_FEEDBACK_GAINS`](super::DEFAULT_FEEDBACK_GAINS)): around the servoed joint of the nominal models (linearised, at
//! 1 kHz) it keeps 86° / 80° of phase margin, 17.6 / 7.3 dB of gain margin and a sensitivity peak
//! of 1.4 / 2.3 (linear / nonlinear); the nonlinear joint's lightly damped servo loop (`|T|` peaks
//! at 1.16 at 10 rad/s) is left with 5° of phase margin by `Kp = 1`, `Ki = 10`. The PI removes
//! offsets and disturbances (slowly: a 35 mrad measurement step is back within 1.2 mrad after
//! 2.0 s on the spread linear joints, 0.7 s with the learning off, because the step teaches the
//! learning a transient error); the tracking is the learning's job. Learning `T_a` = 1 s, bounds
//! ±50 % of the nominal coefficients, error clip 0.1 V ([`DEFAULT_ADAPTATION`](super::DEFAULT_ADAPTATION)): faster learning
//! interacts with the servo loop (0.5 s: up to 1.17 mrad on the nonlinear joints over five seeds,
//! 0.3 s worse still), 2 s has not converged by 7.5 s (linear 0.14 mrad); 0.1 V is about the
//! voltage of a 9 % model error on these motions, so larger errors (the start, a disturbance)
//! teach at a bounded rate.
//!
//! **Assumptions** (the simulator's cascade, docs/design.md §5–§6): the controller runs at the servo's
//! rate and in phase with it (`C_k` is applied by the servo update that holds its voltage over
//! `[t_k, t_k + dt]`), the next step is as long as the last (`dt` of this update), and the
//! measurement is in phase with the joint (ideal or latency-compensated pose feedback: a delayed
//! one is read as lag, by the learning as by the PI). Everything comes from the nominal model of
//! the spec (the actuator's datasheet or identification), never from the plant. With the
//! measurement of a 29 Hz tracker 35 ms late (`θ_d = 0.2 sin t`, 3 % spread) any feedback on it
//! costs accuracy: 2.1 / 1.0 mrad (nonlinear / linear) with [`FeedforwardSpec::feedforward_only`],
//! 11 / 10 mrad with the default PI, learning or not (servo alone 38 / 23 mrad).
//!
//! **Cost.** One update of the six joints: about 0.5 µs (linear) and 0.56 µs (nonlinear, one
//! `tanh` and one `exp` per joint) on the development machine, against 0.13 µs for the PID; no
//! allocation, O(1).
//!
//! **Start.** `reset` leaves the feedforward at `e_ff = 0` with the servo inverse at rest (the
//! state of the servo's own bumpless first update), the setpoint history holding only the current
//! setpoint and nothing learnt; the next three updates bring in the velocity, acceleration and jerk
//! as the history fills. Started at rest (as every simulation run), this is exact. Started
//! mid-motion the feedforward enters within 3 samples, a step of about `V_d / (Kp + Kd c)` (6 mrad
//! at 0.6 rad/s and 1 kHz) that the servo then follows; the PI part is bumpless as in
//! [`StartMode`](super::StartMode), so the output right after `reset` equals the prior output.

use crate::model::LEG_COUNT;

use super::adaptive_correction::{regressors, AdaptiveCorrection, TERMS};
use super::axis::{AxisBank, AxisGains, LawSettings};
use super::contract::{check_update_inputs, JointController};
use super::error::{ControlFault, FeedforwardSpecError};
use super::servo_inverse::{flat_voltage_v, ServoInverse};
use super::setpoint_derivatives::{SetpointHistory, UniformWeights};
use super::spec::{FeedforwardSpec, FilterTarget, DEFAULT_DERIVATIVE_FILTER_S};

/// The feedforward state of one joint.
#[derive(Clone, Copy, Debug, PartialEq)]
struct JointFeedforward {
    history: SetpointHistory,
    inverse: ServoInverse,
    adaptive: AdaptiveCorrection,
    /// `V_d` of the last update (after saturation), V.
    voltage_v: f64,
    /// `e_ff` of the last update, rad.
    correction_rad: f64,
}

/// The `parapose-ff` controller: model-based feedforward of the nominal actuator plus a PI per
/// joint (see the module documentation for the law).
#[derive(Clone, Debug, PartialEq)]
pub struct Feedforward {
    spec: FeedforwardSpec,
    joints: [JointFeedforward; LEG_COUNT],
    feedback: AxisBank,
    /// The derivative weights for the last `dt` (a cache).
    uniform: UniformWeights,
}

impl Feedforward {
    /// The controller of a validated `spec`, in the state of `reset` with all signals zero.
    pub fn new(spec: &FeedforwardSpec) -> Result<Self, FeedforwardSpecError> {
        spec.validate()?;
        let settings = LawSettings {
            limits: spec.limits,
            anti_windup: spec.anti_windup,
            start: spec.start,
            filter_target: FilterTarget::Error,
        };
        let gains = std::array::from_fn(|joint| AxisGains {
            kp: spec.feedback[joint].kp,
            ki: spec.feedback[joint].ki,
            kd: 0.0,
            derivative_filter_s: DEFAULT_DERIVATIVE_FILTER_S,
            input_filter_s: spec.feedback_filter_s,
        });
        let joints = std::array::from_fn(|joint| JointFeedforward {
            history: SetpointHistory::new(0.0),
            inverse: ServoInverse::new(&spec.servo),
            adaptive: AdaptiveCorrection::new(&spec.models[joint], &spec.adaptation),
            voltage_v: 0.0,
            correction_rad: 0.0,
        });
        Ok(Feedforward {
            spec: *spec,
            joints,
            feedback: AxisBank::new(settings, &gains),
            uniform: UniformWeights::NONE,
        })
    }

    /// The configuration.
    pub fn spec(&self) -> &FeedforwardSpec {
        &self.spec
    }

    /// The feedforward voltages `V_d` of joints 1…6 at the last update (saturated), V.
    pub fn feedforward_voltage_v(&self) -> [f64; LEG_COUNT] {
        self.joints.map(|j| j.voltage_v)
    }

    /// The feedforward corrections `e_ff` of joints 1…6 at the last update, rad.
    pub fn feedforward_rad(&self) -> [f64; LEG_COUNT] {
        self.joints.map(|j| j.correction_rad)
    }

    /// The feedback corrections `C_fb` of joints 1…6 at the last update, rad.
    pub fn feedback_rad(&self) -> [f64; LEG_COUNT] {
        self.feedback.output()
    }

    /// The learnt corrections of the feedforward model of joints 1…6: the coefficients of
    /// `[θ_d', θ_d'', θ_d''', sgn(θ_d')]`, V·s/rad, V·s²/rad, V·s³/rad, V.
    pub fn adapted_coefficients(&self) -> [[f64; TERMS]; LEG_COUNT] {
        self.joints.map(|j| j.adaptive.coefficients())
    }

    /// The feedback integrator states of joints 1…6, rad.
    pub fn integral_rad(&self) -> [f64; LEG_COUNT] {
        self.feedback.integral_rad()
    }
}

impl JointController for Feedforward {
    fn reset(
        &mut self,
        setpoint_rad: &[f64; LEG_COUNT],
        measurement_rad: &[f64; LEG_COUNT],
        prior_output_rad: &[f64; LEG_COUNT],
    ) -> Result<(), ControlFault> {
        // The bank checks the three signals and changes nothing on a fault.
        self.feedback.reset(setpoint_rad, measurement_rad, prior_output_rad)?;
        for (joint, state) in self.joints.iter_mut().enumerate() {
            state.history = SetpointHistory::new(setpoint_rad[joint]);
            state.inverse.reset();
            state.adaptive.reset();
            state.voltage_v = 0.0;
            state.correction_rad = 0.0;
        }
        Ok(())
    }

    fn update(
        &mut self,
        dt_s: f64,
        setpoint_rad: &[f64; LEG_COUNT],
        measurement_rad: &[f64; LEG_COUNT],
    ) -> Result<[f64; LEG_COUNT], ControlFault> {
        check_update_inputs(dt_s, setpoint_rad, measurement_rad)?;
        let limit_v = self.spec.servo.voltage_limit_v;
        let uniform = if self.uniform.is_for(dt_s) { self.uniform } else { UniformWeights::new(dt_s) };
        let learning = self.spec.adaptation.bound_fraction > 0.0;
        let mut joints = self.joints;
        let mut psi = [[0.0; TERMS]; LEG_COUNT];
        let mut saturated = [false; LEG_COUNT];
        for (joint, state) in joints.iter_mut().enumerate() {
            state.history.push(dt_s, setpoint_rad[joint]);
            let derivatives = state.history.derivatives_half_step(dt_s, &uniform);
            psi[joint] = regressors(&derivatives);
            let raw_v = flat_voltage_v(&self.spec.models[joint], self.spec.sign_epsilon_rad_s, &derivatives)
                + state.adaptive.voltage_v(&psi[joint]);
            if !(derivatives.is_finite() && raw_v.is_finite()) {
                return Err(ControlFault::NonFiniteOutput { joint });
            }
            saturated[joint] = raw_v.abs() > limit_v;
            state.voltage_v = raw_v.clamp(-limit_v, limit_v);
            state.correction_rad = state.inverse.step(dt_s, state.voltage_v);
        }
        let mut feedback = self.feedback;
        let feedback_rad = feedback.update(dt_s, setpoint_rad, measurement_rad)?;
        let kp_v_per_rad = self.spec.servo.kp_v_per_rad;
        let mut output_rad = [0.0; LEG_COUNT];
        for (joint, state) in joints.iter_mut().enumerate() {
            if learning && !saturated[joint] {
                let error_rad = setpoint_rad[joint] - measurement_rad[joint];
                let error_v = kp_v_per_rad * (feedback_rad[joint] + error_rad);
                state.adaptive.learn(dt_s, &psi[joint], error_v);
            }
            output_rad[joint] = state.correction_rad + feedback_rad[joint];
            if !(output_rad[joint].is_finite() && state.adaptive.is_finite()) {
                return Err(ControlFault::NonFiniteOutput { joint });
            }
        }
        self.joints = joints;
        self.feedback = feedback;
        self.uniform = uniform;
        Ok(output_rad)
    }

    fn output(&self) -> [f64; LEG_COUNT] {
        let feedback = self.feedback.output();
        std::array::from_fn(|joint| self.joints[joint].correction_rad + feedback[joint])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::actuator::{stream_rng, Actuator, MotorModel, SensorParams, ServoParams};
    use crate::control::{OutputLimits, Signal};
    use crate::kinematics::{forward_kinematics, inverse_kinematics, FkOptions};
    use crate::trajectory::ThesisTrajectory;

    const DT_S: f64 = 1e-3;
    const DURATION_S: f64 = 10.0;
    /// Seed of the 3 % parameter spread of the "real" actuators.
    const SPREAD_SEED: u64 = 42;

    /// `θ_d = 0.3 sin(2t)` rad.
    fn desired(t_s: f64) -> f64 {
        0.3 * (2.0 * t_s).sin()
    }

    fn actuator(model: MotorModel, angle_rad: f64) -> Actuator {
        Actuator::new(model, ServoParams::NOMINAL, SensorParams::IDEAL, stream_rng(1, 1), angle_rad).unwrap()
    }

    /// The correction at sample `k` in the simulator's order: reset at `k = 0` (bumpless from open
    /// loop), one update per sample afterwards.
    fn correction(
        controller: Option<&mut Feedforward>,
        k: usize,
        setpoint: &[f64; LEG_COUNT],
        measured: &[f64; LEG_COUNT],
    ) -> [f64; LEG_COUNT] {
        match controller {
            None => [0.0; LEG_COUNT],
            Some(c) if k == 0 => {
                c.reset(setpoint, measured, &[0.0; LEG_COUNT]).unwrap();
                c.output()
            }
            Some(c) => c.update(DT_S, setpoint, measured).unwrap(),
        }
    }

    /// Six actuators with the motors `plants` (nominal servo, ideal sensors) at rest at 0 rad,
    /// driven at 1 kHz along `θ_d` for 10 s, the servo applying `θ_d,k + C_k` over `[t_k, t_{k+1}]`
    /// and the controller (if any) measuring the actuator angles; `max |θ_d − θ|` over the last
    /// 25 % (t ≥ 7.5 s) and over the six joints, rad.
    fn steady_tracking_error(plants: [MotorModel; LEG_COUNT], spec: Option<FeedforwardSpec>) -> f64 {
        let mut actuators = plants.map(|m| actuator(m, 0.0));
        let mut controller = spec.map(|s| Feedforward::new(&s).unwrap());
        let steps = (DURATION_S / DT_S).round() as usize;
        let mut worst = 0.0_f64;
        for k in 0..steps {
            let setpoint = [desired(k as f64 * DT_S); LEG_COUNT];
            let measured = actuators.each_ref().map(|a| a.measured_angle_rad());
            let c = correction(controller.as_mut(), k, &setpoint, &measured);
            let t_next = (k + 1) as f64 * DT_S;
            for (joint, actuator) in actuators.iter_mut().enumerate() {
                actuator.step(DT_S, setpoint[joint] + c[joint]).unwrap();
                if t_next >= 0.75 * DURATION_S {
                    worst = worst.max((desired(t_next) - actuator.true_angle_rad()).abs());
                }
            }
        }
        worst
    }

    /// (a) servo alone, (b) feedforward with the exact nominal model and no feedback, (c) the
    /// default controller on six actuators 3 % off the nominal model, plus the feedforward alone on
    /// them (what the learning and the PI remove).
    fn figures(nominal: MotorModel) -> [f64; 4] {
        let spec = FeedforwardSpec::new(nominal);
        let spread = nominal.spread_six(0.03, SPREAD_SEED).unwrap();
        let a = steady_tracking_error([nominal; LEG_COUNT], None);
        let b = steady_tracking_error([nominal; LEG_COUNT], Some(spec.feedforward_only()));
        let c = steady_tracking_error(spread, Some(spec));
        let c_ff = steady_tracking_error(spread, Some(spec.feedforward_only()));
        eprintln!(
            "{}: (a) servo alone {a:.3e} rad, (b) exact feedforward {b:.3e} rad ({:.0}x), \
             (c) 3 % spread {c:.3e} rad ({:.0}x; feedforward alone {c_ff:.3e} rad)",
            nominal.kind(),
            a / b,
            a / c
        );
        [a, b, c, c_ff]
    }

    #[test]
    fn linear_feedforward_beats_the_servo_alone() {
        let [a, b, c, c_ff] = figures(MotorModel::nominal_linear());
        // Measured: a 6.54e-2, b 5.4e-6 (12 000x), c 2.7e-5 (2 400x), c_ff 3.2e-3 rad.
        assert!((0.06..0.07).contains(&a), "servo alone {a:e} rad");
        assert!(b < a / 100.0 && b < 2e-5, "exact feedforward {b:e} rad");
        assert!(c < a / 20.0 && c < 2e-4, "spread {c:e} rad");
        assert!(c < c_ff / 10.0, "learning and PI must help: {c:e} vs {c_ff:e} rad");
    }

    #[test]
    fn nonlinear_feedforward_beats_the_servo_alone() {
        let [a, b, c, c_ff] = figures(MotorModel::nominal_nonlinear());
        // Measured: a 9.21e-2, b 2.1e-4 (430x), c 4.2e-4 (220x), c_ff 5.7e-3 rad.
        assert!((0.085..0.1).contains(&a), "servo alone {a:e} rad");
        assert!(b < a / 100.0 && b < 4e-4, "exact feedforward {b:e} rad");
        assert!(c < a / 20.0 && c < 1.5e-3, "spread {c:e} rad");
        assert!(c < c_ff / 5.0, "learning and PI must help: {c:e} vs {c_ff:e} rad");
    }

    /// The thesis cascade on the thesis robot (ideal pose feedback, model = plant geometry):
    /// `θ_ff = IK(s_k)`, six actuators 3 % off, `p = FK(θ)`; max |pose error| over 7.5–10 s,
    /// mm for x, y, z and mrad for α, β, γ; with `spec = None` the servo alone.
    fn thesis_pose_error(
        trajectory: ThesisTrajectory,
        nominal: MotorModel,
        spec: Option<FeedforwardSpec>,
    ) -> [f64; 6] {
        let robot = crate::RobotModel::new(&crate::presets::thesis_spec()).unwrap();
        let steps = (DURATION_S / DT_S).round() as usize;
        let pose_at = |k: usize| trajectory.pose_at(k as f64 * DT_S);
        let angles_at = |k: usize| inverse_kinematics(&robot, &pose_at(k)).angles_rad;
        let plants = nominal.spread_six(0.03, SPREAD_SEED).unwrap();
        let start = angles_at(0);
        let mut actuators: [Actuator; LEG_COUNT] = std::array::from_fn(|j| actuator(plants[j], start[j]));
        let mut controller = spec.map(|s| Feedforward::new(&s).unwrap());
        let mut pose = pose_at(0);
        let mut worst = [0.0_f64; 6];
        for k in 0..steps {
            let setpoint = angles_at(k);
            let measured = inverse_kinematics(&robot, &pose).angles_rad;
            let c = correction(controller.as_mut(), k, &setpoint, &measured);
            for (joint, actuator) in actuators.iter_mut().enumerate() {
                actuator.step(DT_S, setpoint[joint] + c[joint]).unwrap();
            }
            let angles = actuators.each_ref().map(|a| a.true_angle_rad());
            pose = forward_kinematics(&robot, &angles, &pose, &FkOptions::default()).unwrap().pose;
            if (k + 1) as f64 * DT_S >= 0.75 * DURATION_S {
                let (target, actual) = (pose_at(k + 1).to_array(), pose.to_array());
                for (w, (s, p)) in worst.iter_mut().zip(target.iter().zip(actual)) {
                    *w = w.max((s - p).abs() * 1e3);
                }
            }
        }
        worst
    }

    #[test]
    fn thesis_trajectories_reach_the_accuracy_targets_with_spread_actuators() {
        // Issue 3: ≤ 0.02 mm and ≤ 0.1 mrad on thesis-nonlinear, ≤ 0.003 mm on thesis-linear.
        for (trajectory, nominal, mm, mrad) in [
            (ThesisTrajectory::Nonlinear, MotorModel::nominal_nonlinear(), 0.02, 0.1),
            (ThesisTrajectory::Linear, MotorModel::nominal_linear(), 0.003, 0.1),
        ] {
            let open = thesis_pose_error(trajectory, nominal, None);
            let ff = thesis_pose_error(trajectory, nominal, Some(FeedforwardSpec::new(nominal)));
            eprintln!(
                "{}: open loop {open:.4?}, parapose-ff {ff:.4?} (mm, mm, mm, mrad, mrad, mrad)",
                trajectory.name()
            );
            // Measured (nonlinear): open 5.2 / 5.0 / 0.42 mm, 6.1 / 6.9 / 14.5 mrad;
            // parapose-ff 0.005 / 0.007 / 0.006 mm, 0.07 / 0.05 / 0.02 mrad. Linear: open
            // 1.4 / 1.6 / 0.13 mm, parapose-ff 0.0007 / 0.0002 / 0.0004 mm.
            assert!(open[..3].iter().any(|e| *e > 1.0), "open loop should lag by mm: {open:?}");
            assert!(ff[..3].iter().all(|e| *e <= mm) && ff[3..].iter().all(|e| *e <= mrad), "{ff:?}");
        }
    }

    /// A controller driven for a while along the sine (joint errors non-zero, things learnt).
    fn warmed_up() -> Feedforward {
        let mut controller =
            Feedforward::new(&FeedforwardSpec::new(MotorModel::nominal_nonlinear())).unwrap();
        controller.reset(&[0.0; LEG_COUNT], &[0.0; LEG_COUNT], &[0.0; LEG_COUNT]).unwrap();
        for k in 1..500 {
            let t = k as f64 * DT_S;
            let setpoint: [f64; LEG_COUNT] = std::array::from_fn(|j| desired(t) + 0.01 * j as f64);
            let measured = setpoint.map(|s| s - 0.002 * (3.0 * t).sin());
            controller.update(DT_S, &setpoint, &measured).unwrap();
        }
        controller
    }

    #[test]
    fn non_finite_inputs_fault_and_change_nothing() {
        let mut controller = warmed_up();
        let before = controller.clone();
        let (sp, meas) = ([0.1; LEG_COUNT], [0.1; LEG_COUNT]);
        let mut bad = sp;
        bad[3] = f64::NAN;
        let fault = controller.update(DT_S, &bad, &meas).unwrap_err();
        assert_eq!(fault, ControlFault::NonFiniteInput { signal: Signal::Setpoint, joint: 3 });
        bad[3] = f64::INFINITY;
        let fault = controller.update(DT_S, &sp, &bad).unwrap_err();
        assert_eq!(fault, ControlFault::NonFiniteInput { signal: Signal::Measurement, joint: 3 });
        for dt in [0.0, -1e-3, f64::NAN, f64::INFINITY] {
            assert_eq!(controller.update(dt, &sp, &meas).unwrap_err().code(), "invalid_time_step");
        }
        assert_eq!(controller.reset(&sp, &meas, &bad).unwrap_err().code(), "non_finite_input");
        // Finite but absurd: a 1e300 rad jump overflows the derivatives; refused, not NaN.
        let fault = controller.update(DT_S, &[1e300; LEG_COUNT], &meas).unwrap_err();
        assert_eq!(fault.code(), "non_finite_output");
        assert_eq!(controller, before, "a refused call must change nothing");
        assert!(controller.output().iter().all(|v| v.is_finite()));
    }

    #[test]
    fn reset_is_bumpless_and_reproducible() {
        let mut controller = warmed_up();
        let prior = controller.output();
        assert!(prior.iter().any(|v| v.abs() > 1e-4), "the warm-up should leave a correction: {prior:?}");
        let (sp, meas) = ([0.2; LEG_COUNT], [0.195; LEG_COUNT]);
        controller.reset(&sp, &meas, &prior).unwrap();
        assert_eq!(controller.output(), prior, "bumpless: the output continues from the prior one");
        assert_eq!(controller.feedforward_rad(), [0.0; LEG_COUNT]);
        assert_eq!(controller.adapted_coefficients(), [[0.0; TERMS]; LEG_COUNT]);
        // With the same signals (the setpoint has not moved, so the feedforward stays 0) the first
        // update repeats the prior output (the integral acts after it), the second moves by
        // `Ki e dt` = 5 · 0.005 · 1e-3 rad.
        let first = controller.update(DT_S, &sp, &meas).unwrap();
        let second = controller.update(DT_S, &sp, &meas).unwrap();
        for ((f, s), p) in first.iter().zip(second).zip(prior) {
            assert!((f - p).abs() < 1e-15 && (s - p - 5.0 * 0.005 * DT_S).abs() < 1e-15, "{f} {s} vs {p}");
        }
        // After a reset at zero signals it behaves exactly as a fresh controller.
        let run = |c: &mut Feedforward| -> Vec<[f64; LEG_COUNT]> {
            (1..300)
                .map(|k| {
                    let t = k as f64 * DT_S;
                    c.update(DT_S, &[desired(t); LEG_COUNT], &[0.9 * desired(t); LEG_COUNT]).unwrap()
                })
                .collect()
        };
        let mut fresh = Feedforward::new(controller.spec()).unwrap();
        controller.reset(&[0.0; LEG_COUNT], &[0.0; LEG_COUNT], &[0.0; LEG_COUNT]).unwrap();
        assert_eq!(run(&mut controller), run(&mut fresh));
    }

    #[test]
    fn step_setpoint_saturates_without_nan() {
        for nominal in [MotorModel::nominal_linear(), MotorModel::nominal_nonlinear()] {
            let spec = FeedforwardSpec::new(nominal);
            let mut controller = Feedforward::new(&spec).unwrap();
            let mut actuators = [nominal; LEG_COUNT].map(|m| actuator(m, 0.0));
            let (mut peak_v, mut peak_ff) = (0.0_f64, 0.0_f64);
            for k in 0..4000 {
                // A 1 rad step at 0.5 s (and −1 rad on the odd joints): the derivatives explode.
                let level = if k >= 500 { 1.0 } else { 0.0 };
                let setpoint: [f64; LEG_COUNT] =
                    std::array::from_fn(|j| if j % 2 == 0 { level } else { -level });
                let measured = actuators.each_ref().map(|a| a.measured_angle_rad());
                let c = correction(Some(&mut controller), k, &setpoint, &measured);
                assert!(c.iter().all(|v| v.is_finite()), "{c:?}");
                peak_v = controller.feedforward_voltage_v().iter().fold(peak_v, |m, v| m.max(v.abs()));
                peak_ff = controller.feedforward_rad().iter().fold(peak_ff, |m, v| m.max(v.abs()));
                for (joint, actuator) in actuators.iter_mut().enumerate() {
                    actuator.step(DT_S, setpoint[joint] + c[joint]).unwrap();
                }
            }
            let kp = spec.servo.kp_v_per_rad;
            assert!((peak_v - 10.0).abs() < 1e-12, "the feedforward saturates at ±10 V: {peak_v}");
            assert!(peak_ff <= 10.0 / kp + 1e-12, "|e_ff| <= V_max/Kp: {peak_ff}");
            // The PI brings the joints to the step (the nonlinear ones through stiction).
            for (joint, a) in actuators.iter().enumerate() {
                let target = if joint % 2 == 0 { 1.0 } else { -1.0 };
                assert!(
                    (a.true_angle_rad() - target).abs() < 2e-3,
                    "{}: joint {joint} at {}",
                    nominal.kind(),
                    a.true_angle_rad()
                );
            }
            assert!(controller.adapted_coefficients().iter().flatten().all(|c| c.is_finite()));
        }
    }

    #[test]
    fn validation_names_the_field() {
        let good = FeedforwardSpec::new(MotorModel::nominal_nonlinear());
        assert!(good.validate().is_ok());
        let check = |spec: FeedforwardSpec, code: &str, field: &str, joint: Option<usize>| {
            let error = Feedforward::new(&spec).unwrap_err();
            assert_eq!((error.code(), error.field(), error.joint()), (code, field, joint), "{error}");
            assert!(error.to_string().contains(field), "{error}");
        };
        let mut spec = good;
        spec.sign_epsilon_rad_s = 0.0;
        check(spec, "invalid_value", "sign_epsilon_rad_s", None);
        let mut spec = good;
        spec.servo.kp_v_per_rad = 0.0;
        check(spec, "invalid_value", "servo.kp", None);
        let mut spec = good;
        spec.servo.voltage_limit_v = f64::NAN;
        check(spec, "non_finite", "servo", None);
        let mut spec = good;
        spec.models[2] = MotorModel::Linear(crate::actuator::LinearMotorParams {
            j: -1.0,
            ..crate::actuator::LinearMotorParams::NOMINAL
        });
        check(spec, "non_positive", "models", Some(2));
        let mut spec = good;
        spec.adaptation.time_constant_s = 0.0;
        check(spec, "invalid_value", "adaptation.time_constant_s", None);
        let mut spec = good;
        spec.adaptation.bound_fraction = f64::INFINITY;
        check(spec, "invalid_value", "adaptation.bound_fraction", None);
        let mut spec = good;
        spec.adaptation.error_limit_v = -0.1;
        check(spec, "invalid_value", "adaptation.error_limit_v", None);
        let mut spec = good;
        spec.feedback_filter_s = -1.0;
        check(spec, "invalid_value", "feedback_filter_s", None);
        let mut spec = good;
        spec.feedback[4].ki = -1.0;
        check(spec, "negative", "feedback", Some(4));
        let mut spec = good;
        spec.limits = OutputLimits::symmetric(0.0, 1.0);
        check(spec, "invalid_output_limits", "feedback", None);
    }
}
