//! The closed loop of the digital twin, one fixed step at a time (the cascade of docs/design.md §5–§6).

use super::config::{PoseFeedback, SimConfig};
use super::disturbance::DisturbanceSchedule;
use super::plant::PlantActuators;
use super::signals::{Signals, SignalsMut};
use super::status::{Divergence, RunStatus};
use super::summary::RunSummary;
use super::tracker::Tracker;
use super::variant::Variant;
use crate::actuator::{stream_rng, ActuatorSet};
use crate::control::structure::{ControlStep, StepFault, StructureInput};
use crate::control::{Controller, ControllerSpec};
use crate::estimator::PoseEstimator;
use crate::legs::ParallelRobot;
use crate::metrics::{pose_error, MetricsAccumulator, AXIS_COUNT};
use crate::model::LEG_COUNT;
use crate::pose::Pose;
use crate::ranges::MAX_SIMULATION_SAMPLES;
use crate::sim_error::SimError;

/// Random stream of the simulation seed used by the measurement noise (0 and 1 are the
/// tracker's).
const MEASUREMENT_NOISE_STREAM: u64 = 2;

/// Everything a run needs, as plain data.
#[derive(Clone, Debug, PartialEq)]
pub struct SimSetup {
    /// The robot that moves: its geometry closes the loop (FK every step) and its joint limits
    /// bound the run. Either leg kind; the joint values of the run (setpoints, actuator
    /// positions) are in its joint unit (rad for cranks, m for struts).
    pub plant: ParallelRobot,
    /// The controller's robot: it turns setpoint and estimate poses into joint values (IK). It
    /// may differ from the plant (e.g. plant `thesis-as-built`, model `thesis`), but not in leg
    /// kind.
    pub model: ParallelRobot,
    /// Setpoint pose at every sample `k = 0 … N` (`t_k = k · dt`), m and rad.
    pub setpoints: Vec<[f64; 6]>,
    /// The joint-space controller `C`.
    pub controller: ControllerSpec,
    /// The plant's six actuators.
    pub actuators: PlantActuators,
    /// Step, feedback, noise, disturbances, seed, limits, metrics, FK.
    pub config: SimConfig,
}

/// A validated simulation, ready to run many times (e.g. once per [`Variant`] of a batch): the
/// trajectory has been checked and its feedforward `θ_ff = IK_model(setpoint)` computed once.
///
/// **One run**, for `k = 0 … N` at `t_k = k · dt`:
///
/// 1. *Estimate* `ê_k`: the true pose `p_k`, or the [`Tracker`]'s latest delivered sample; plus
///    the measurement noise.
/// 2. *Controller*: `θ_ff,k = IK_model(s_k)`, `θ_m,k = IK_model(ê_k)` (when the model is the
///    plant and `ê_k` is exactly the FK pose, this is the IK that verified the FK, reused bit for
///    bit rather than computed again); at `k = 0` the controller
///    is reset at these signals and `C_0` is its bumpless output (0 for the built-in
///    controllers), afterwards `C_k = C.update(dt, θ_ff,k, θ_m,k)`; `θ_set,k = θ_ff,k + C_k`.
///    With an estimator ([`SimConfig::estimator`]) the reference and the measurement change:
///    `θ_m,k` is the actuators' measured angles, the [`PoseEstimator`] takes them and the estimate
///    (a new tracker sample, by its capture time) and gives the offset `b̂_k`, and the reference is
///    `θ_ref,k = IK_model(s_k − b̂_k)` in place of `θ_ff,k`.
/// 3. *Metrics and recording* of sample `k` (errors `s_k − p_k` and `s_k − ê_k`).
/// 4. If `k < N`, *actuators*: `ActuatorSet::step(dt, θ_set,k)` (servo on the potentiometer, RK4
///    motor) gives the true angles `θ_{k+1}`; *plant*: `p_{k+1} = FK_plant(θ_{k+1}) + d(t_{k+1})`,
///    the FK warm-started from the quadratic extrapolation of the last three FK poses (one Newton
///    iteration instead of two at 1 kHz) and, should that fail, from the previous FK pose; either
///    way verified by IK.
///
/// At `t = 0` the actuators rest at `θ_0` ([`SimConfig::initial_joint_angles_rad`], default
/// `θ_ff,0`) and `p_0 = FK_plant(θ_0) + d(0)` (FK started from `s_0`); the tracker, if any, has
/// seen the robot at rest there since before `t = −latency`.
///
/// **Stops** ([`RunStatus`]), at the sample `k` where they are detected; samples `0 … k − 1` are
/// complete (recorded, in the metrics), sample `k` is not:
/// - diverged at `k`: the model's IK fails for `ê_k`, or `θ_set,k` is non-finite or larger than
///   [`StopLimits::max_joint_setpoint_rad`](super::StopLimits::max_joint_setpoint_rad);
/// - controller fault at `k`: the controller refuses its update;
/// - actuator fault at `k`: an actuator refuses the step from `t_k` (a state that would overflow);
/// - diverged at `k + 1`: a true angle `θ_{k+1}` beyond the plant's joint limits + margin, or the
///   true pose error at `k + 1` above its bound;
/// - FK failed at `k + 1`: the plant's FK finds no verified pose for `θ_{k+1}`;
/// - at `k = 0`: `θ_0` beyond the limits + margin (diverged) or not assembling the plant (FK
///   failed).
///
/// A run therefore never hangs (bounded work per step: the FK's iterations are bounded) and never
/// records a non-finite value.
///
/// Running allocates only at its start (the controller, actuators, tracker queue); the per-step
/// path allocates nothing. The lag metric is computed after the run, from the recorded signals,
/// when there are any.
#[derive(Clone, Debug, PartialEq)]
pub struct Simulation {
    setup: SimSetup,
    feedforward: Vec<[f64; LEG_COUNT]>,
    disturbance: DisturbanceSchedule,
    window_start_sample: usize,
    /// The controller's model is the plant: the IK of an estimate that is exactly the FK pose is
    /// then the FK's verifying IK, which the loop reuses.
    model_is_plant: bool,
}

impl Simulation {
    /// Validate `setup` and prepare the runs. Refuses (with the first offending sample and leg) a
    /// trajectory that the model robot's IK cannot follow within its joint limits, and any
    /// setting out of range.
    pub fn new(setup: SimSetup) -> Result<Self, SimError> {
        let config = &setup.config;
        config.validate()?;
        let (plant_kind, model_kind) = (setup.plant.kind(), setup.model.kind());
        if plant_kind != model_kind {
            return Err(SimError::MixedLegKinds { plant: plant_kind, model: model_kind });
        }
        let samples = setup.setpoints.len();
        if samples < 2 {
            return Err(SimError::TrajectoryTooShort { samples });
        }
        if samples > MAX_SIMULATION_SAMPLES {
            return Err(SimError::TooManySamples { samples, max: MAX_SIMULATION_SAMPLES });
        }
        let dt_s = config.dt_s;
        let mut feedforward = Vec::with_capacity(samples);
        for (sample, setpoint) in setup.setpoints.iter().enumerate() {
            let time_s = sample as f64 * dt_s;
            if let Some(axis) = setpoint.iter().position(|v| !v.is_finite()) {
                return Err(SimError::NonFiniteSetpoint { sample, time_s, axis });
            }
            let ik = setup.model.inverse_kinematics(&Pose::from_array(*setpoint));
            if let Some(leg) = ik.first_not_ok() {
                let status = ik.status[leg];
                let joint = if status.is_outside_limits() { ik.joints[leg] } else { f64::NAN };
                let unit = setup.model.joint_unit();
                return Err(SimError::InfeasibleSetpoint { sample, time_s, leg, status, joint, unit });
            }
            feedforward.push(ik.joints);
        }
        Controller::new(&setup.controller)?;
        setup.actuators.build()?;
        let last = (samples - 1) as f64;
        let window_start_sample =
            ((1.0 - config.metrics.steady_state_fraction) * last - 1e-9).ceil().max(0.0) as usize;
        let disturbance = DisturbanceSchedule::new(&config.disturbances, dt_s);
        let model_is_plant = setup.model == setup.plant;
        Ok(Self { setup, feedforward, disturbance, window_start_sample, model_is_plant })
    }

    /// The setup it was built from.
    pub fn setup(&self) -> &SimSetup {
        &self.setup
    }

    /// Samples of a complete run, `N + 1`.
    pub fn samples(&self) -> usize {
        self.setup.setpoints.len()
    }

    /// `θ_ff = IK_model(setpoint)` at every sample, in the joint unit.
    pub fn feedforward(&self) -> &[[f64; LEG_COUNT]] {
        &self.feedforward
    }

    /// First sample of the steady-state window.
    pub fn window_start_sample(&self) -> usize {
        self.window_start_sample
    }

    /// One run of the setup's controller and actuators, recording into `signals` when given
    /// (every buffer must have [`Simulation::samples`] rows).
    pub fn run(&self, signals: Option<&mut SignalsMut<'_>>) -> Result<RunSummary, SimError> {
        self.run_variant(&Variant::default(), signals)
    }

    /// One run with the overrides of `variant` (validated here).
    pub fn run_variant(
        &self,
        variant: &Variant,
        signals: Option<&mut SignalsMut<'_>>,
    ) -> Result<RunSummary, SimError> {
        let plant_actuators = variant.actuators.as_ref().unwrap_or(&self.setup.actuators);
        let control = ControlStep::new(variant.controller.as_ref().unwrap_or(&self.setup.controller))?
            .with_transmission(plant_actuators.transmission);
        let actuators = plant_actuators.build()?;
        let seed = variant.seed.unwrap_or(self.setup.config.seed);
        let tracker = match self.setup.config.feedback {
            PoseFeedback::Ideal => None,
            PoseFeedback::Tracker(params) => Some(Tracker::new(params, self.setup.config.dt_s, seed)?),
        };
        let estimator = match self.setup.config.estimator {
            None => None,
            Some(spec) => {
                let dt_s = self.setup.config.dt_s;
                let interval_s = match self.setup.config.feedback {
                    PoseFeedback::Ideal => dt_s,
                    PoseFeedback::Tracker(params) => 1.0 / params.rate_hz,
                };
                let guess = Pose::from_array(self.setup.setpoints[0]);
                Some(PoseEstimator::new(spec, dt_s, interval_s, &guess)?)
            }
        };
        if let Some(buffers) = &signals {
            buffers.check_length(self.samples())?;
        }
        let mut loop_state = Loop { sim: self, control, actuators, tracker, estimator, seed };
        Ok(loop_state.execute(signals))
    }

    /// The plant's joint-limit check: the first joint beyond its limits by more than the margin.
    fn beyond_limits(&self, angles: &[f64; LEG_COUNT]) -> Option<usize> {
        let margin = self.setup.config.stop.joint_limit_margin(self.setup.plant.joint_unit());
        self.setup
            .plant
            .joint_limits()
            .iter()
            .zip(angles)
            .position(|([min, max], angle)| angle.is_nan() || *angle < min - margin || *angle > max + margin)
    }
}

/// The state of one run.
struct Loop<'a> {
    sim: &'a Simulation,
    control: ControlStep,
    actuators: ActuatorSet,
    tracker: Option<Tracker>,
    estimator: Option<PoseEstimator>,
    seed: u64,
}

impl Loop<'_> {
    fn execute(&mut self, mut signals: Option<&mut SignalsMut<'_>>) -> RunSummary {
        let sim = self.sim;
        let setup = &sim.setup;
        let config = &setup.config;
        let dt_s = config.dt_s;
        let last = sim.samples() - 1;
        let window_start_s = sim.window_start_sample as f64 * dt_s;
        let mut metrics_true = MetricsAccumulator::new(window_start_s);
        let mut metrics_estimate = MetricsAccumulator::new(window_start_s);
        let mut noise_rng = stream_rng(self.seed, MEASUREMENT_NOISE_STREAM);
        let mut disturbance = sim.disturbance.cursor();
        let mut max_fk_iterations = 0;
        let mut samples_run = 0;

        let status = 'run: {
            // t = 0: at rest at θ_0, p_0 = FK_plant(θ_0) + d(0).
            let initial = config.initial_joint_angles_rad.unwrap_or(sim.feedforward[0]);
            if let Some(joint) = sim.beyond_limits(&initial) {
                let reason =
                    Divergence::JointAngle { joint, value: initial[joint], unit: setup.plant.joint_unit() };
                break 'run RunStatus::Diverged { sample: 0, reason };
            }
            self.actuators.reset(&initial).expect("initial angles are finite (validated)");
            let start = Pose::from_array(setup.setpoints[0]);
            // `fk_ik`: the IK of `pose_fk` on the plant, which verified the FK.
            let (mut pose_fk, mut fk_ik) =
                match setup.plant.forward_kinematics_verified(&initial, &start, &config.fk) {
                    Ok((solution, ik)) => {
                        max_fk_iterations = solution.iterations;
                        (solution.pose, ik)
                    }
                    Err(failure) => break 'run RunStatus::FkFailed { sample: 0, failure },
                };
            let mut fk_history = [pose_fk.to_array(); 2];
            let mut pose_true = add(&pose_fk.to_array(), &disturbance.offset_at(0));
            let mut previous_true = pose_true;

            for k in 0..=last {
                let t_s = k as f64 * dt_s;
                let setpoint = &setup.setpoints[k];
                // 1. The estimate.
                let mut estimate = match &mut self.tracker {
                    None => pose_true,
                    Some(tracker) if k == 0 => tracker.reset(&pose_true),
                    Some(tracker) => tracker.step(k, &previous_true, &pose_true),
                };
                config.measurement_noise.apply(&mut estimate, &mut noise_rng);
                // 2. The controller: towards θ_ff on IK(estimate), or, with the estimator,
                // towards IK(setpoint − b̂) on the measured angles.
                let measured_angles;
                let offset;
                let reuse_fk_ik;
                let input = match &mut self.estimator {
                    None => {
                        // With the plant as the model and the estimate exactly the FK pose
                        // (ideal feedback, no noise or disturbance at this sample), its IK is
                        // the FK's verifying IK, bit for bit: reuse it.
                        reuse_fk_ik = sim.model_is_plant && same_bits(&estimate, &pose_fk.to_array());
                        StructureInput::TrackerPose {
                            feedforward_rad: &sim.feedforward[k],
                            pose: &estimate,
                            pose_ik: reuse_fk_ik.then_some(&fk_ik),
                        }
                    }
                    Some(estimator) => {
                        measured_angles = self.actuators.measured_angles();
                        if estimator.update_angles(&setup.model, k, &measured_angles, &config.fk).is_err() {
                            break 'run RunStatus::Diverged {
                                sample: k,
                                reason: Divergence::AnglesUnassembled,
                            };
                        }
                        let capture_s = self.tracker.as_ref().map_or(t_s, Tracker::estimate_capture_time_s);
                        estimator.measure(capture_s, &estimate);
                        offset = estimator.step_offset();
                        StructureInput::Cascade {
                            setpoint,
                            offset: &offset,
                            measured_angles_rad: &measured_angles,
                        }
                    }
                };
                let joint_setpoints = match self.control.step(&setup.model, dt_s, input) {
                    Ok(joint_setpoints) => joint_setpoints,
                    Err(StepFault::TargetUnreachable { leg }) => {
                        let reason = Divergence::TargetUnreachable { leg };
                        break 'run RunStatus::Diverged { sample: k, reason };
                    }
                    Err(StepFault::EstimateUnreachable { leg }) => {
                        let reason = Divergence::EstimateUnreachable { leg };
                        break 'run RunStatus::Diverged { sample: k, reason };
                    }
                    Err(StepFault::Controller(fault)) => {
                        break 'run RunStatus::ControllerFault { sample: k, fault }
                    }
                };
                if !joint_setpoints.iter().all(|v| v.is_finite()) {
                    let reason = Divergence::NonFinite { signal: "joint_setpoints" };
                    break 'run RunStatus::Diverged { sample: k, reason };
                }
                let unit = setup.model.joint_unit();
                let max_setpoint = config.stop.max_joint_setpoint(unit);
                if let Some(joint) = joint_setpoints.iter().position(|v| v.abs() > max_setpoint) {
                    let reason = Divergence::JointSetpoint { joint, value: joint_setpoints[joint], unit };
                    break 'run RunStatus::Diverged { sample: k, reason };
                }
                // 3. The actuators (the state at t_k is read before they step).
                let joint_angles = self.actuators.true_angles();
                let joint_measured = self.actuators.measured_angles();
                if k < last {
                    if let Err(fault) = self.actuators.step(dt_s, &joint_setpoints) {
                        break 'run RunStatus::ActuatorFault { sample: k, fault };
                    }
                }
                // 4. Sample k is complete: metrics and recording.
                metrics_true.push(t_s, &pose_error(setpoint, &pose_true));
                metrics_estimate.push(t_s, &pose_error(setpoint, &estimate));
                if let Some(buffers) = signals.as_deref_mut() {
                    let voltages = self.actuators.voltages();
                    buffers.write(
                        k,
                        t_s,
                        setpoint,
                        &pose_true,
                        &estimate,
                        &joint_setpoints,
                        &joint_angles,
                        &joint_measured,
                        &voltages,
                    );
                }
                samples_run = k + 1;
                if k == last {
                    break;
                }
                // 5. The plant at t_{k+1}.
                let next = k + 1;
                let plant = &setup.plant;
                let angles = self.actuators.true_angles();
                if let Some(joint) = sim.beyond_limits(&angles) {
                    let reason =
                        Divergence::JointAngle { joint, value: angles[joint], unit: plant.joint_unit() };
                    break 'run RunStatus::Diverged { sample: next, reason };
                }
                // Warm start: the quadratic extrapolation of the last three FK poses (the angles
                // are smooth, so Newton converges in one iteration), falling back on the previous
                // pose itself.
                let history = [pose_fk.to_array(), fk_history[0], fk_history[1]];
                let guess = match next {
                    1 => history[0],
                    2 => std::array::from_fn(|i| 2.0 * history[0][i] - history[1][i]),
                    _ => std::array::from_fn(|i| 3.0 * (history[0][i] - history[1][i]) + history[2][i]),
                };
                let solved = plant
                    .forward_kinematics_verified(&angles, &Pose::from_array(guess), &config.fk)
                    .or_else(|_| plant.forward_kinematics_verified(&angles, &pose_fk, &config.fk));
                match solved {
                    Ok((solution, ik)) => {
                        max_fk_iterations = max_fk_iterations.max(solution.iterations);
                        fk_history = [history[0], history[1]];
                        pose_fk = solution.pose;
                        fk_ik = ik;
                    }
                    Err(failure) => break 'run RunStatus::FkFailed { sample: next, failure },
                }
                previous_true = pose_true;
                pose_true = add(&pose_fk.to_array(), &disturbance.offset_at(next));
                let error = pose_error(&setup.setpoints[next], &pose_true);
                let stop = &config.stop;
                if let Some(axis) = (0..AXIS_COUNT).find(|&axis| {
                    let bound = if axis < 3 { stop.max_position_error_m } else { stop.max_angle_error_rad };
                    error[axis].is_nan() || error[axis].abs() > bound
                }) {
                    let reason = Divergence::PoseError { axis, error: error[axis] };
                    break 'run RunStatus::Diverged { sample: next, reason };
                }
            }
            RunStatus::Completed
        };

        let mut metrics = metrics_true.finish();
        let mut metrics_measured = metrics_estimate.finish();
        if let Some(buffers) = signals {
            if samples_run >= 2 {
                let n = samples_run;
                let max_lag_s = config.metrics.max_lag_s;
                let reference = &buffers.pose_setpoint[..n];
                crate::metrics::fill_lags(&mut metrics, reference, &buffers.pose_true[..n], dt_s, max_lag_s);
                crate::metrics::fill_lags(
                    &mut metrics_measured,
                    reference,
                    &buffers.pose_estimate[..n],
                    dt_s,
                    max_lag_s,
                );
            }
        }
        RunSummary {
            status,
            samples_run,
            duration_s: samples_run.saturating_sub(1) as f64 * dt_s,
            metrics,
            metrics_measured,
            tracker: self.tracker.as_ref().map(|t| t.stats()),
            max_fk_iterations,
        }
    }
}

/// True when `a` and `b` are the same numbers, bit for bit.
#[inline]
fn same_bits(a: &[f64; 6], b: &[f64; 6]) -> bool {
    a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
}

#[inline]
fn add(a: &[f64; 6], b: &[f64; 6]) -> [f64; 6] {
    std::array::from_fn(|i| a[i] + b[i])
}

/// Validate `setup`, run it once recording every signal, and return the summary with the signals
/// truncated to the samples run.
pub fn simulate(setup: SimSetup) -> Result<(RunSummary, Signals), SimError> {
    let simulation = Simulation::new(setup)?;
    let mut signals = Signals::zeros(simulation.samples());
    let summary = simulation.run(Some(&mut signals.view_mut()))?;
    signals.truncate(summary.samples_run);
    Ok((summary, signals))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::actuator::MotorModel;
    use crate::control::controller_preset;
    use crate::model::RobotModel;
    use crate::presets::thesis_spec;
    use crate::sim::PoseStep;
    use crate::trajectory::ThesisTrajectory;

    /// thesis-nonlinear for 1.5 s with a pose step at 0.7 s, the model `model`.
    fn run(model: RobotModel) -> (RunSummary, Signals) {
        let plant = RobotModel::new(&thesis_spec()).unwrap();
        let setpoints =
            (0..=1500).map(|k| ThesisTrajectory::Nonlinear.pose_at(k as f64 * 1e-3).to_array()).collect();
        let offset = [1e-4, -2e-4, 5e-5, 1e-4, 0.0, -1e-4];
        let setup = SimSetup {
            plant: plant.into(),
            model: model.into(),
            setpoints,
            controller: controller_preset("thesis-ga-pid").unwrap(),
            actuators: PlantActuators::spread(MotorModel::nominal_nonlinear(), 0.03, 7),
            config: SimConfig {
                disturbances: vec![PoseStep { time_s: 0.7, offset }],
                ..SimConfig::default()
            },
        };
        simulate(setup).unwrap()
    }

    #[test]
    fn reusing_the_verifying_ik_changes_no_bit() {
        // The plant as the model: the FK's verifying IK is reused until the step at 0.7 s. A model
        // with the plant's geometry but wider joint limits (which do not change an IK angle) is
        // not the plant: its IK is computed at every sample. The runs must agree to the bit.
        let mut spec = thesis_spec();
        for leg in &mut spec.legs {
            leg.joint_limits_rad = [leg.joint_limits_rad[0] - 1e-3, leg.joint_limits_rad[1] + 1e-3];
        }
        let other = RobotModel::new(&spec).unwrap();
        let plant = RobotModel::new(&thesis_spec()).unwrap();
        assert_ne!(other, plant);
        let (reused, reused_signals) = run(plant);
        let (computed, computed_signals) = run(other);
        assert!(reused.status.is_completed(), "{}", reused.status);
        let bits = |s: &Signals| -> Vec<u64> {
            [&s.pose_true, &s.pose_estimate, &s.joint_setpoints_rad, &s.joint_angles_rad, &s.voltages_v]
                .iter()
                .flat_map(|rows| rows.iter().flatten().map(|v| v.to_bits()))
                .collect()
        };
        assert_eq!(bits(&reused_signals), bits(&computed_signals));
        assert_eq!(format!("{reused:?}"), format!("{computed:?}"));
    }
}
